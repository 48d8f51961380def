"""Independent finite-element reference model of a translating Kirchhoff plate.

Used only by the test-suite and the benchmarks; it imports nothing from
:mod:`sawblade`.  It is built on scikit-fem with C1-conforming quintic
Argyris triangles (``ElementTriArgyris``).

Model (SI units)
----------------
A plate ``0 <= x <= l`` (along the band), ``0 <= y <= b`` (across), of
thickness ``h``, density ``rho``, Young's modulus ``E`` and Poisson's ratio
``nu`` (``D = E h^3 / (12 (1 - nu^2))``) travels in +x at speed ``c``.  With
transverse deflection ``w(x, y, t)``::

    T   = 1/2 rho h  int (w_t + c w_x)^2 dA
    V_b = D/2        int [w_xx^2 + w_yy^2 + 2 nu w_xx w_yy + 2 (1 - nu) w_xy^2] dA
    V_s = 1/2        int [N_x w_x^2 + 2 N_xy w_x w_y + N_y w_y^2] dA

with given membrane stress resultants ``N_x, N_xy, N_y`` [N/m] (tension
positive).  The edges ``x = 0`` and ``x = l`` are simply supported (``w = 0``
imposed; the zero bending moment is natural), the edges ``y = 0`` and
``y = b`` are free (all natural).

Discretisation ``w = phi(x, y)^T q``.  Writing ``A_ij = int phi_i d(phi_j)/dx``,
``T = rho h / 2 [q'^T M0 q' + 2 c q'^T A q + c^2 q^T Kxx q]``, and Lagrange's
equations ``d/dt dT/dq' - dT/dq + dV/dq = 0`` give::

    M q'' + G q' + K q = 0,
    M = rho h M0,     G = rho h c (A - A^T),
    K = K_b + K_s - rho h c^2 Kxx,

where ``M0 = int phi phi^T`` and ``Kxx = int phi_x phi_x^T``.  ``M`` and ``K``
are symmetric, ``G`` is skew (with ``w = 0`` on ``x = 0, l`` the matrix ``A``
is itself skew, so ``G = 2 rho h c A`` there).  The speed enters only through
``-rho h c^2 Kxx`` (the transport term of fixed, non-reacting wheels); it is
never part of the supplied stress.

Eigenproblem
------------
With ``q = Q exp(lam t)``: ``(lam^2 M + lam G + K) Q = 0``.  Below the first
critical speed ``K`` is positive definite, the system is gyroscopic and
conservative and every ``lam = +- i omega`` is purely imaginary.  It is
linearised in the symmetric/skew (Hamiltonian) form::

    lam [M 0; 0 K] z + [G K; -K 0] z = 0,     z = [lam Q; Q],

i.e. ``lam P z + S z = 0`` with ``P`` symmetric positive definite and ``S``
skew.  Shift-invert about 0 needs only a factorisation of ``K``::

    S^{-1} P [z1; z2] = [-z2; K^{-1} (M z1 + G z2)] = theta [z1; z2],
    theta = -1 / lam = +- i / omega,

so ARPACK (``scipy.sparse.linalg.eigs``, largest ``|theta|``) returns the
lowest modes first, in complex-conjugate pairs.  Each frequency is then
polished with the Rayleigh quotient of the (Hermitian at ``lam = i omega``)
quadratic problem, which recovers the digits ARPACK loses to the
non-normality of ``S^{-1} P``.  The stationary case
(``c = 0``) is the symmetric generalised problem ``K Q = omega^2 M Q``
solved with ``eigsh`` in shift-invert mode.

Essential conditions on the Argyris space: on ``x = 0`` and ``x = l`` the
trace of ``w`` is a quintic along the edge fixed by ``w, w_y, w_yy`` at the two
end vertices, so those vertex degrees of freedom are removed; ``w_x``,
``w_xx``, ``w_xy`` and the edge normal derivative stay free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, BilinearForm, ElementTriArgyris, MeshTri
from skfem.element import DiscreteField

__all__ = [
    "CentredArgyris",
    "PlateSystem",
    "assemble_plate",
    "combined_stress",
    "flexural_rigidity",
    "gyroscopic_frequencies",
    "moving_plate_frequencies",
    "moving_plate_frequency_sweep",
    "plate_mesh",
    "roll_tensioning",
    "stationary_plate_frequencies",
    "symmetric_frequencies",
    "uniform_strain",
]

#: Default number of rectangular cells across the width (each cut in two
#: triangles), with ``nx`` chosen so the cells are close to square.  See
#: :func:`plate_mesh`.
DEFAULT_CELLS_ACROSS = 6

#: Quadrature order: exact for the quintic mass matrix and for stress
#: resultants up to quadratic in ``x, y``.
DEFAULT_INTORDER = 10

# --------------------------------------------------------------------------- material / stress
def flexural_rigidity(youngs_modulus, thickness, poisson_ratio):
    """``D = E h^3 / (12 (1 - nu^2))`` [N m]."""
    return youngs_modulus * thickness ** 3 / (12.0 * (1.0 - poisson_ratio ** 2))


def uniform_strain(tension, width):
    """Uniform straining ``N_x = R0 / b`` of total force ``R0`` [N].

    Returns
    -------
    callable
        ``stress(x, y) -> (N_x, N_xy, N_y)`` [N/m].
    """
    nx = float(tension) / float(width)

    def stress(x, y):
        z = np.zeros(np.shape(x))
        return nx + z, z, z

    return stress


def roll_tensioning(edge_stress, width):
    """Parabolic roll-tensioning profile ``N_x = T (12 (y/b - 1/2)^2 - 1) / 2``.

    Self-equilibrated (zero net force and zero net moment about ``y = b/2``);
    ``T`` [N/m] is the value at both edges, ``-T/2`` in the middle.

    Returns
    -------
    callable
        ``stress(x, y) -> (N_x, N_xy, N_y)`` [N/m].
    """
    t = float(edge_stress)
    b = float(width)

    def stress(x, y):
        eta = np.asarray(y, dtype=float) / b - 0.5
        z = np.zeros(np.shape(x))
        return 0.5 * t * (12.0 * eta ** 2 - 1.0) + z, z, z

    return stress


def combined_stress(*profiles):
    """Sum of stress profiles (each ``stress(x, y) -> (N_x, N_xy, N_y)``)."""

    def stress(x, y):
        total = [np.zeros(np.shape(x)) for _ in range(3)]
        for p in profiles:
            for k, part in enumerate(p(x, y)):
                total[k] = total[k] + part
        return tuple(total)

    return stress


# --------------------------------------------------------------------------- mesh / assembly
def plate_mesh(span, width, nx=None, ny=None, refine=0):
    """Structured triangulation of ``[0, span] x [0, width]``.

    ``nx x ny`` rectangles, each cut in two triangles along the same
    diagonal, then ``refine`` uniform refinements (each splits every triangle
    in four, halving the mesh size).  By default ``ny = DEFAULT_CELLS_ACROSS``
    and ``nx = ceil(ny * span / width)`` (near-square cells); given only
    ``nx``, ``ny = ceil(nx * width / span)``.

    The default resolves the lowest six modes of a band of aspect ratio
    about 4 (``span / width``) to ~1e-7 relative; a plate whose low modes have
    more waves across (e.g. a square plate) needs a finer ``ny``.
    """
    if ny is None:
        if nx is not None:
            ny = max(1, int(math.ceil(nx * width / span)))
        else:
            ny = DEFAULT_CELLS_ACROSS
    if nx is None:
        nx = max(1, int(math.ceil(ny * span / width)))
    mesh = MeshTri.init_tensor(np.linspace(0.0, span, nx + 1), np.linspace(0.0, width, ny + 1))
    if refine:
        mesh = mesh.refined(int(refine))
    return mesh


class CentredArgyris(ElementTriArgyris):
    """Argyris triangle with per-cell centred and scaled monomials.

    scikit-fem's ``ElementGlobal`` builds each cell's basis by inverting the
    Vandermonde matrix of the degree-of-freedom functionals applied to the
    *global* monomials ``x^i y^j``.  For small cells away from the origin
    that matrix is badly conditioned (roughly ``(|x| / h)^5``), which puts a
    round-off floor of ~1e-8 on the eigenvalues of fine meshes.  Here the
    monomials are ``((x - x_c) / s)^i ((y - y_c) / s)^j`` with the cell
    centroid ``x_c, y_c`` and diameter ``s``, so every cell sees a unit-size,
    origin-centred basis; the spanned space, the degrees of freedom and so
    the assembled matrices are the same up to round-off.

    An instance is bound to one mesh (the inverse Vandermonde matrices are
    cached on it, as in scikit-fem).
    """

    def __init__(self, mesh):
        super().__init__()
        self._mesh = mesh
        corners = mesh.p[:, mesh.t]                     # (2, 3, ncells)
        self._centre = corners.mean(axis=1)             # (2, ncells)
        edges = corners - np.roll(corners, 1, axis=1)
        self._size = np.sqrt((edges ** 2).sum(axis=0)).max(axis=0)
        self._cells = slice(None)
        self._cache = None

    def _frame(self, x):
        xc, yc = self._centre[0][self._cells], self._centre[1][self._cells]
        s = self._size[self._cells]
        shape = (-1,) + (1,) * (np.ndim(x) - 1)
        return xc.reshape(shape), yc.reshape(shape), s.reshape(shape)

    def _pbasis_create(self, i, j=None, k=None, dx=0, dy=0, dz=0):
        if j is None or k is not None:
            raise NotImplementedError("two-dimensional element only")
        coef = math.perm(i, dx) * math.perm(j, dy)    # falling factorials
        a, b, order = i - dx, j - dy, dx + dy

        def monomial(x, y):
            x = np.asarray(x, dtype=float)
            if coef == 0:
                return np.zeros_like(x)
            xc, yc, s = self._frame(x)
            return coef * s ** (-order) * ((x - xc) / s) ** a * ((y - yc) / s) ** b

        return monomial

    def _eval_dofs(self, mesh, tind=None):
        saved = self._cells
        self._cells = slice(None) if tind is None else tind
        try:
            return super()._eval_dofs(mesh, tind)
        finally:
            self._cells = saved

    def gbasis(self, mapping, X, i, tind=None):
        # Same result as ElementGlobal.gbasis, but the monomials (and their
        # first and second derivatives) at the points are evaluated once and
        # reused for all 21 basis functions, which scikit-fem requests one at
        # a time.
        if mapping.mesh is not self._mesh:
            raise ValueError("CentredArgyris instance used on a mesh it was not built for")
        if self.V is None:
            self._pbasis_init(self.maxdeg, self.dim, self.derivatives, self.tensorial_basis)
            self.V = np.linalg.inv(self._eval_dofs(mapping.mesh))
        cached = self._cache
        if cached is None or cached[0] is not X or cached[1] is not tind or cached[2] is not mapping:
            saved = self._cells
            self._cells = slice(None) if tind is None else tind
            try:
                x = mapping.F(X, tind=tind)
                values = {diff: np.array([f(*x) for f in funcs])
                          for diff, funcs in self._pbasis.items()}
            finally:
                self._cells = saved
            cached = self._cache = (X, tind, mapping, values)
        values = cached[3]
        coef = self.V[slice(None) if tind is None else tind][:, :, i]     # (ncells, N)
        comb = {diff: np.einsum("en,ne...->e...", coef, val) for diff, val in values.items()}
        grad = np.array([comb[(0,)], comb[(1,)]])
        hess = np.array([[comb[(0, 0)], comb[(0, 1)]], [comb[(1, 0)], comb[(1, 1)]]])
        return (DiscreteField(value=comb[()], grad=grad, hess=hess),)


@dataclass
class PlateSystem:
    """Reduced (supports imposed) matrices of ``M q'' + G q' + K q = 0``.

    Attributes
    ----------
    M, G, K : scipy.sparse.csr_matrix
        Mass, gyroscopic (skew) and total stiffness matrices on the free
        degrees of freedom.
    Kb, Ks, Kxx : scipy.sparse.csr_matrix
        Bending, stress and ``int phi_x phi_x^T`` parts
        (``K = Kb + Ks - rho h c^2 Kxx``).
    A : scipy.sparse.csr_matrix
        ``int phi phi_x^T`` (``G = rho h c (A - A^T)``).
    basis : skfem.Basis
        The Argyris basis (all degrees of freedom).
    free : ndarray of int
        Indices of the kept degrees of freedom in ``basis``.
    rho_h, speed : float
        Mass per area [kg/m^2] and transport speed [m/s].
    """

    M: sp.csr_matrix
    G: sp.csr_matrix
    K: sp.csr_matrix
    Kb: sp.csr_matrix
    Ks: sp.csr_matrix
    Kxx: sp.csr_matrix
    A: sp.csr_matrix
    basis: Basis
    free: np.ndarray
    rho_h: float
    speed: float

    def at_speed(self, speed):
        """``(M, G, K)`` at another transport speed (same mesh, stress and material)."""
        g = sp.csr_matrix(self.rho_h * speed * (self.A - self.A.T))
        k = self.Kb + self.Ks - self.rho_h * speed ** 2 * self.Kxx
        return self.M, g, sp.csr_matrix(0.5 * (k + k.T))

    def expand(self, q):
        """Full Argyris coefficient vector(s) from reduced ``q`` (zeros on the supports)."""
        q = np.asarray(q)
        out = np.zeros((self.basis.N,) + q.shape[1:], dtype=q.dtype)
        out[self.free] = q
        return out


def _stress_fields(stress, x, y):
    if stress is None:
        z = np.zeros(x.shape)
        return z, z, z
    parts = stress(x, y)
    if len(parts) != 3:
        raise ValueError("stress(x, y) must return (N_x, N_xy, N_y)")
    return tuple(np.broadcast_to(np.asarray(p, dtype=float), x.shape) for p in parts)


@BilinearForm
def _mass_form(u, v, w):
    return u * v


@BilinearForm
def _drift_form(u, v, w):
    # A_ij = int phi_i d(phi_j)/dx: rows are test functions (v), columns trial (u).
    return v * u.grad[0]


@BilinearForm
def _xx_form(u, v, w):
    return u.grad[0] * v.grad[0]


@BilinearForm
def _bending_form(u, v, w):
    # Unit-D bending; Poisson's ratio passed as w.nu.
    nu = w.nu
    uxx, uxy, uyy = u.hess[0, 0], u.hess[0, 1], u.hess[1, 1]
    vxx, vxy, vyy = v.hess[0, 0], v.hess[0, 1], v.hess[1, 1]
    return (uxx * vxx + uyy * vyy + nu * (uxx * vyy + uyy * vxx)
            + 2.0 * (1.0 - nu) * uxy * vxy)


@BilinearForm
def _stress_form(u, v, w):
    ux, uy = u.grad[0], u.grad[1]
    vx, vy = v.grad[0], v.grad[1]
    return w.nx * ux * vx + w.nxy * (ux * vy + uy * vx) + w.ny * uy * vy


def assemble_plate(span, width, thickness, speed, stress, youngs_modulus=200e9,
                   density=7850.0, poisson_ratio=0.3, refine=0, nx=None, ny=None,
                   intorder=DEFAULT_INTORDER, centred=True):
    """Assemble the reduced matrices of the translating plate.

    Parameters are as :func:`moving_plate_frequencies`; ``stress`` may be
    ``None`` (no membrane stress).

    Returns
    -------
    PlateSystem
    """
    mesh = plate_mesh(span, width, nx=nx, ny=ny, refine=refine)
    element = CentredArgyris(mesh) if centred else ElementTriArgyris()
    basis = Basis(mesh, element, intorder=intorder)
    if centred:
        element._cache = None       # the basis keeps its own evaluated fields

    rho_h = density * thickness
    d = flexural_rigidity(youngs_modulus, thickness, poisson_ratio)

    x, y = np.asarray(basis.global_coordinates())
    n_x, n_xy, n_y = _stress_fields(stress, x, y)

    m0 = _mass_form.assemble(basis)
    a = _drift_form.assemble(basis)
    kxx = _xx_form.assemble(basis)
    kb = d * _bending_form.assemble(basis, nu=poisson_ratio)
    ks = _stress_form.assemble(basis, nx=n_x, nxy=n_xy, ny=n_y)

    tol = 1e-9 * max(span, width)
    supports = basis.get_dofs(
        lambda p: (np.abs(p[0]) < tol) | (np.abs(p[0] - span) < tol)
    ).all(["u", "u_y", "u_yy"])
    free = basis.complement_dofs(supports)

    def reduce(mat):
        return sp.csr_matrix(mat[free][:, free])

    m0, a, kxx, kb, ks = (reduce(t) for t in (m0, a, kxx, kb, ks))
    # Remove round-off asymmetry so the solvers see exactly symmetric/skew data.
    m = sp.csr_matrix(0.5 * rho_h * (m0 + m0.T))
    out = PlateSystem(M=m, G=None, K=None, Kb=kb, Ks=ks, Kxx=kxx, A=a,
                      basis=basis, free=free, rho_h=rho_h, speed=float(speed))
    _, out.G, out.K = out.at_speed(speed)
    return out


# --------------------------------------------------------------------------- eigen-solvers
def symmetric_frequencies(M, K, count, return_modes=False):
    """Lowest ``count`` ``omega`` of ``K Q = omega^2 M Q`` (shift-invert about 0)."""
    k = min(count, M.shape[0] - 2)
    v0 = np.random.default_rng(0).standard_normal(M.shape[0])    # reproducible runs
    vals, vecs = spla.eigsh(K.tocsc(), k=k, M=M.tocsc(), sigma=0.0, which="LM", tol=0.0, v0=v0)
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    if np.any(vals <= 0.0):
        raise ValueError("stiffness matrix is not positive definite (buckled or unsupported plate)")
    omega = np.sqrt(vals)
    return (omega, vecs) if return_modes else omega


def gyroscopic_frequencies(M, G, K, count, return_modes=False, imag_tol=1e-8):
    """Lowest ``count`` frequencies of ``(lam^2 M + lam G + K) Q = 0``, ``lam = i omega``.

    Uses the symmetric/skew linearisation described in the module docstring
    and ARPACK on ``S^{-1} P`` (only ``K`` is factorised).

    Parameters
    ----------
    M, G, K : sparse matrices
        Symmetric positive definite ``M``, skew ``G``, symmetric ``K``.
    count : int
    return_modes : bool
        Also return the complex mode shapes ``Q`` (columns, unit 2-norm).
    imag_tol : float
        Largest ``|Re lam| / |lam|`` accepted; a larger one means the
        system is past a critical speed (divergence or flutter).

    Returns
    -------
    ndarray
        ``omega`` [rad/s], ascending.
    """
    n = M.shape[0]
    M = sp.csr_matrix(M)
    G = sp.csr_matrix(G)
    lu = spla.splu(sp.csc_matrix(K))

    def matvec(z):
        z = np.asarray(z).ravel()
        z1, z2 = z[:n], z[n:]
        return np.concatenate([-z2, lu.solve(M @ z1 + G @ z2)])

    op = spla.LinearOperator((2 * n, 2 * n), matvec=matvec, dtype=float)
    k = min(2 * count + 2, 2 * n - 2)
    ncv = min(2 * n, max(2 * k + 1, 40))
    v0 = np.random.default_rng(0).standard_normal(2 * n)         # reproducible runs
    theta, vecs = spla.eigs(op, k=k, which="LM", tol=0.0, ncv=ncv, v0=v0)
    lam = -1.0 / theta
    if np.any(np.abs(lam.real) > imag_tol * np.abs(lam)):
        raise ValueError("eigenvalues off the imaginary axis: speed at or above a critical speed")
    keep = lam.imag > 0.0
    lam, vecs = lam[keep], vecs[:, keep]
    order = np.argsort(lam.imag)[:count]
    if order.size < count:
        raise RuntimeError("ARPACK returned fewer modes than requested")
    q = vecs[n:, order]
    q = q / np.linalg.norm(q, axis=0)
    # Rayleigh-quotient polish: the quadratic problem is Hermitian at lam = i omega
    # (-omega^2 M + omega (i G) + K, with i G Hermitian), so for each ARPACK
    # vector the scalar equation -omega^2 m + omega g + k = 0 gives omega with
    # an error quadratic in that of the vector.  ARPACK's own values lose some
    # digits to the non-normality of S^{-1} P (M and K have very different scales).
    omega = lam.imag[order]
    m = np.real(np.einsum("ij,ij->j", q.conj(), M @ q))
    g = np.real(np.einsum("ij,ij->j", q.conj(), 1j * (G @ q)))
    kq = np.real(np.einsum("ij,ij->j", q.conj(), K @ q))
    disc = np.sqrt(np.maximum(g * g + 4.0 * m * kq, 0.0))
    roots = np.array([(g + disc) / (2.0 * m), (g - disc) / (2.0 * m)])
    pick = np.argmin(np.abs(roots - omega), axis=0)
    polished = roots[pick, np.arange(omega.size)]
    omega = np.where(np.abs(polished - omega) <= 1e-6 * omega, polished, omega)
    order = np.argsort(omega)
    omega, q = omega[order], q[:, order]
    return (omega, q) if return_modes else omega


def moving_plate_frequencies(span, width, thickness, speed, stress, count=6,
                             youngs_modulus=200e9, density=7850.0, poisson_ratio=0.3,
                             refine=0, nx=None, ny=None):
    """Lowest ``count`` natural frequencies of the translating plate.

    Parameters
    ----------
    span, width, thickness : float
        ``l`` (along the travel, supported ends), ``b`` (free edges), ``h`` [m].
    speed : float
        Transport speed ``c`` [m/s] (enters as ``-rho h c^2 Kxx`` and ``G``).
    stress : callable or None
        ``stress(x, y) -> (N_x, N_xy, N_y)`` [N/m] on arrays of equal shape.
    count : int
    youngs_modulus, density, poisson_ratio : float
        ``E`` [Pa], ``rho`` [kg/m^3], ``nu``.
    refine, nx, ny : int
        Mesh, see :func:`plate_mesh`.

    Returns
    -------
    ndarray
        ``omega`` [rad/s], ascending (eigenvalues ``lam = +- i omega``).
    """
    sys_ = assemble_plate(span, width, thickness, speed, stress, youngs_modulus, density,
                          poisson_ratio, refine=refine, nx=nx, ny=ny)
    if speed == 0.0:
        return symmetric_frequencies(sys_.M, sys_.K, count)
    return gyroscopic_frequencies(sys_.M, sys_.G, sys_.K, count)


def moving_plate_frequency_sweep(span, width, thickness, speeds, stress, count=6,
                                 youngs_modulus=200e9, density=7850.0, poisson_ratio=0.3,
                                 refine=0, nx=None, ny=None):
    """:func:`moving_plate_frequencies` at several speeds, assembling once.

    Returns
    -------
    ndarray, shape (len(speeds), count)
        ``omega`` [rad/s]; row ``i`` agrees (to round-off) with
        ``moving_plate_frequencies(..., speeds[i], ...)``.
    """
    sys_ = assemble_plate(span, width, thickness, 0.0, stress, youngs_modulus, density,
                          poisson_ratio, refine=refine, nx=nx, ny=ny)
    rows = []
    for c in speeds:
        m, g, k = sys_.at_speed(c)
        rows.append(symmetric_frequencies(m, k, count) if c == 0.0
                    else gyroscopic_frequencies(m, g, k, count))
    return np.array(rows)


def stationary_plate_frequencies(span, width, thickness, stress=None, count=6,
                                 youngs_modulus=200e9, density=7850.0, poisson_ratio=0.3,
                                 refine=0, nx=None, ny=None):
    """Lowest ``count`` natural frequencies [rad/s] of the plate at rest (``c = 0``)."""
    sys_ = assemble_plate(span, width, thickness, 0.0, stress, youngs_modulus, density,
                          poisson_ratio, refine=refine, nx=nx, ny=ny)
    return symmetric_frequencies(sys_.M, sys_.K, count)
