r"""White noise through a linear system, sampled exactly and drawn in the input's coordinates.

For ``x' = A x + B w`` with ``w`` white of unit intensity
(``E[w(t) w(s)^T] = I delta(t - s)``; scale ``B`` by ``W^1/2`` for an intensity
``W``), the state moves over one sample step ``h`` by
``x_{k+1} = Phi x_k + eta_k`` with ``Phi = e^{A h}`` and

    eta_k = int_0^h e^{A (h - s)} B w(t_k + s) ds,
    cov(eta_k) = Q_d = int_0^h e^{A s} B B^T e^{A^T s} ds.

:class:`SampledNoise` draws ``eta_k`` from the input itself rather than from a
factor of ``Q_d``: the step is cut into ``m`` equal sub-intervals of length
``d = h / m`` and ``w`` is projected on the orthonormal Legendre polynomials
of degree ``0 .. p`` on each. The ``m (p + 1)`` projections of each input are
independent standard normals ``xi`` (the projection of white noise on an
orthonormal set), and they move the state by ``G xi``, with the column of
sub-interval ``i`` and degree ``j`` equal to
``e^{A (h - (i + 1) d)} int_0^d e^{A (d - s)} B phi_j(s) ds``. The part of ``w``
orthogonal to those polynomials is independent of them and moves the state by
a Gaussian vector of covariance ``R = Q_d - G G^T`` (positive semidefinite:
Bessel's inequality); it is drawn as ``S zeta`` with ``n`` standard normals
``zeta`` and ``S`` the principal (symmetric) square root of ``R``, which is
unique and continuous in ``R``. So ``G xi + S zeta`` has exactly the
distribution of ``eta``, and:

* ``G xi`` does not depend on the state coordinates (for ``x = T x'`` the
  columns become ``T^-1 G``, the outputs ``C G`` stay), and is continuous in
  ``(A, B)``;
* only ``S zeta`` does, and it is small: the kernel ``e^{A (h - s)} B`` is
  entire, so its error from degree ``p`` polynomials on intervals of length
  ``d`` falls like ``(rho d / 2)^{p + 1} / (p + 1)!`` (``rho`` the spectral
  radius of ``A``); ``m`` (a power of two) is the smallest for which the
  residual's share of every output's stationary variance is below a
  tolerance.

``R`` is the difference of two nearly equal matrices, so it is known to about
``1e-12 ||Q_d||`` only; its eigenvalues are lowered by that floor (and clipped
at zero) before the square root, which removes the rounding directions (whose
square roots would be ``1e-6`` of ``Q_d``'s and not continuous). The variance
so dropped is at most the floor in every direction; :attr:`SampledNoise.dropped_share`
bounds its share of each output's variance.

``Q_d`` itself is accumulated without cancellation: Van Loan's exponential on
an interval with ``rho d_0 <= 1/2``, then doubled,
``Q_{2t} = Q_t + e^{A t} Q_t e^{A^T t}``.

Where the eigenvectors of ``A`` are well conditioned (a real modal form, as
:func:`sawblade.lti.scaling.modal_balanced` leaves a loop), the same
quantities come from its eigendecomposition ``A = W diag(lam) W^-1`` in closed
form, entry by entry in the eigen-coordinates: ``e^{A h} = W diag(e^{lam h}) W^-1``,
``Q_d = W Qt W^H`` with ``Qt_ij = b_i conj(b_j) h phi_1((lam_i + conj(lam_j)) h)``
(``b = W^-1 B``, ``phi_1(z) = (e^z - 1) / z``, no cancellation), the
stationary covariance of a Stein equation ``X = Phi X Phi^T + M`` as
``Mt_ij / (1 - e^{(lam_i + conj(lam_j)) h})``, and each projection's increment
as ``b_i`` times a function of ``lam_i d`` alone (:func:`legendre_kernels`, in
closed form); the residual is ``Q_d - G G^T`` on the whole
step. The modal route (``modal=True``) is one eigendecomposition and a few
products with ``W`` where the dense one is some twenty ``O(n^3)``
exponentials, doublings and Schur forms of order ``n`` to ``2 n``: ``Phi``
and ``Q_d`` the same to rounding, ``G`` to about 1e-8 (the error of the dense
route's exponential, whose ``e^D`` block has large entries; the kernels are
exact to rounding), so the same record from the same draws to about that.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

__all__ = ["SampledNoise", "Modes", "legendre_derivative", "legendre_kernels", "stationary_start",
           "stationary_statistics"]

#: Degree of the Legendre polynomials on each sub-interval.
DEGREE = 11
#: Relative floor of the residual covariance (its rounding, from ``Q_d - G G^T``).
FLOOR = 1e-12
#: Steps taken at once by :meth:`SampledNoise.outputs`.
BLOCK = 32
#: Largest condition number of the eigenvectors of ``A`` (LAPACK's 1-norm estimate) for the modal route: its
#: products with them lose about ``eps`` times it.
MODAL_CONDITION = 1e4


def legendre_derivative(p):
    """``(D, phi(0))``: ``phi' = D phi`` for the orthonormal Legendre polynomials ``phi_0 .. phi_p`` on ``[0, 1]``.

    ``phi_j(u) = sqrt(2 j + 1) P_j(2 u - 1)``; from ``P_j' = sum (2 i + 1) P_i``
    over ``i < j`` with ``j - i`` odd, ``D[j, i] = 2 sqrt((2 i + 1)(2 j + 1))``
    there (strictly lower triangular), and ``phi_j(0) = (-1)^j sqrt(2 j + 1)``.
    """
    k = np.arange(p + 1)
    root = np.sqrt(2 * k + 1.0)
    D = np.where((k[:, None] > k[None, :]) & ((k[:, None] - k[None, :]) % 2 == 1), 2 * np.outer(root, root), 0.0)
    return D, (-1.0) ** k * root


def _principal_factor(M, floor):
    """``(V, s)`` with ``(V * s) @ V.T`` the principal square root :func:`sawblade.lti.riccati.psd_sqrt`
    of ``M`` lowered by ``floor``: the eigenvectors whose lowered eigenvalues are positive and those
    eigenvalues' roots (the others add 0), for products with it at the cost of its rank."""
    w, U = np.linalg.eigh(0.5 * (M + M.T))
    keep = w > floor
    return U[:, keep], np.sqrt(w[keep] - floor)


def _van_loan(A, BB, t):
    """``(e^{A t}, int_0^t e^{A s} BB e^{A^T s} ds)`` for ``||A t||`` of order one."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A * t, BB * t, A.T * t
    E = scipy.linalg.expm(M)
    Phi = E[n:, n:].T
    Q = Phi @ E[:n, n:]
    return Phi, 0.5 * (Q + Q.T)


def _doubled(Phi, Q):
    """The pair ``(e^{A t}, Q_t)`` for twice the interval."""
    Q = Q + Phi @ Q @ Phi.T
    return Phi @ Phi, 0.5 * (Q + Q.T)


class _Stein:
    """``X = sum_k Phi^k M Phi^kT`` (``X = Phi X Phi^T + M``) for one ``Phi`` and many ``M``.

    The bilinear map to ``b^T X + X b = -c`` that ``scipy.linalg.solve_discrete_lyapunov``
    takes, with the inverses and the Schur form of ``b^T = (Phi + I)^-1 (Phi - I)`` computed
    once and the triangular equations solved blocked (equal to rounding). With ``schur``,
    ``(T, U)`` a real Schur form of ``A`` where ``Phi = e^{A h}``, that of ``b^T`` is read
    off it: ``U^T Phi U = e^{T h}`` and its Cayley transform are quasi-triangular with the
    blocks of ``T`` (equal diagonal entries and opposite-signed off-diagonal ones in each
    2 x 2 block, as a function of such a block has), so ``U`` serves and only their
    rounding below those blocks is dropped; where that is not at rounding level (``Phi``
    not a function of ``A``), ``b^T`` is decomposed as without.
    """

    def __init__(self, Phi, schur=None):
        from .norms import ContinuousLyapunov

        eye = np.eye(Phi.shape[0])
        self.left, self.right = np.linalg.inv(Phi + eye), np.linalg.inv(Phi.T + eye)
        cayley = np.dot(Phi.T - eye, self.right).T                  # (Phi + I)^-1 (Phi - I)
        form = None if schur is None else _shared_schur(cayley, *schur)
        self.lyapunov = ContinuousLyapunov(cayley, method="blocked", schur=form)

    def solve(self, M):
        X = self.lyapunov.solve(-2.0 * np.dot(np.dot(self.left, M), self.right))
        return 0.5 * (X + X.T)


def _shared_schur(F, T, U):
    """``(U^T F U, U)`` as a real Schur form of ``F``, its part below the blocks of ``T`` dropped; None where
    that part exceeds rounding (``F`` is not a function of the matrix ``U T U^T``)."""
    S = U.T @ F @ U
    keep = np.triu(np.ones(S.shape, dtype=bool))
    blocks = np.flatnonzero(np.diag(T, -1) != 0.0)
    keep[blocks + 1, blocks] = True
    if not np.linalg.norm(np.where(keep, 0.0, S)) <= 1e3 * np.finfo(float).eps * max(np.linalg.norm(S), 1e-300):
        return None
    return np.where(keep, S, 0.0), U


def legendre_kernels(z, p):
    """``int_0^1 e^{z (1 - u)} phi_j(u) du`` for the orthonormal Legendre polynomials ``phi_0 .. phi_p`` on
    ``[0, 1]`` (:func:`legendre_derivative`), shape ``(len(z), p + 1)``, for ``Re z < 0``.

    In closed form: with ``x = 2 u - 1`` the integral is the Legendre
    coefficient of an exponential, ``(-1)^j sqrt(2 j + 1) e^{z/2} i_j(z/2)``
    (``i_j`` the modified spherical Bessel function of the first kind),
    evaluated as ``sqrt(2 j + 1) e^{-i Im b} sqrt(pi / (2 b)) ive(j + 1/2, b)``
    with ``b = -z/2`` in the right half-plane (``ive`` exponentially scaled:
    no overflow, and relative accuracy for small ``|z|``, where the
    exponential of ``[[z, phi(0)^T], [0, D^T]]`` loses digits to the large
    entries of ``e^{D}``).
    """
    import scipy.special

    z = np.atleast_1d(np.asarray(z, dtype=complex))
    if not np.all(z.real < 0):
        raise ValueError("legendre_kernels: Re z < 0 only")
    j = np.arange(p + 1)
    b = -0.5 * z[:, None]
    return (np.sqrt(2 * j + 1.0)[None, :] * np.exp(-1j * b.imag) * np.sqrt(np.pi / (2 * b))
            * scipy.special.ive(j[None, :] + 0.5, b))


def _phi1(z):
    """``(e^z - 1) / z`` entry by entry, without cancellation (``z != 0``)."""
    return np.expm1(z) / z


class Modes:
    """``A = W diag(poles) W^-1``: the eigendecomposition of the modal routes, ``W`` factored once.

    Products with ``W`` or ``W^-1`` of a matrix with ``k`` columns cost
    ``O(n^2 k)``: the routes keep their ``O(n^3)`` work to a few of them. The
    eigendecomposition is :func:`sawblade.lti.cache.eigendecomposition`'s (one
    per matrix, shared by :class:`SampledNoise` and :func:`stationary_statistics`).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Real state matrix [1/s].

    Attributes
    ----------
    poles : ndarray
        The eigenvalues ``lam`` [1/s].
    W : ndarray
        The right eigenvectors, by columns.
    usable : bool
        Whether the routes may be taken: ``W`` finite and conditioned below
        ``MODAL_CONDITION`` (LAPACK's 1-norm estimate), every pole in the open
        left half-plane.
    """

    def __init__(self, A):
        from .cache import eigendecomposition
        from .frequency import conditioned_lu

        self.poles, W = eigendecomposition(A)
        finite = bool(np.all(np.isfinite(self.poles)) and np.all(np.isfinite(W)))
        factored = conditioned_lu(W, MODAL_CONDITION) if finite else None
        self.usable = factored is not None and bool(np.all(self.poles.real < 0))
        self.W, self._lu = W, (factored[0] if factored is not None else None)

    def into(self, M):
        """``W^-1 M``: a state-space matrix (by rows) in the eigen-coordinates."""
        return scipy.linalg.lu_solve(self._lu, np.asarray(M, dtype=complex), check_finite=False)

    def out(self, M):
        """``W M``: back from the eigen-coordinates."""
        return self.W @ M

    def rows(self, C):
        """``C W``: an output matrix in the eigen-coordinates."""
        return np.asarray(C) @ self.W

    def rows_back(self, C):
        """``C W^-1``."""
        return scipy.linalg.lu_solve(self._lu, np.asarray(C, dtype=complex).T, trans=1, check_finite=False).T

    def real(self, M):
        """``Re(W M W^H)``: a covariance back in the real coordinates."""
        return self.out(self.out(M).conj().T).conj().T.real

    def matrix(self, values):
        """``Re(W diag(values) W^-1)`` (a function of ``A``, such as ``e^{A h}``)."""
        return self.rows_back(self.W * values[None, :]).real


class SampledNoise:
    """The exact sampled response of ``x' = A x + B w`` to unit white ``w``, drawn from the input's projections.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Stable state matrix [1/s].
    B : ndarray, shape (n, r)
        Input matrix, scaled by the square root of each input's intensity.
    h : float
        Sample step [s].
    C : ndarray, shape (p, n)
        Outputs whose variance judges the residual.
    X : ndarray, shape (n, n)
        Stationary covariance (``A X + X A^T + B B^T = 0``).
    tolerance : float
        Largest share of the residual in an output's stationary variance.
    max_subintervals : int
        Most sub-intervals per step (a power of two); the residual's share may
        stay above ``tolerance`` there, :attr:`residual_share` says how much.
    degree : int
        Degree of the Legendre polynomials on each sub-interval.
    radius : float, optional
        The spectral radius of ``A`` [1/s] where its eigenvalues are known (it
        only sets the shortest interval of the exponentials); else computed.
    schur : tuple, optional
        ``(T, U)``, a real Schur form of ``A`` (``A = U T U^T``) where one is at
        hand (the stationary covariance's): the discrete Lyapunov equations of
        ``Phi`` are solved in it, without decomposing again.
    modal : bool
        Take the modal route where the eigenvectors of ``A`` are well
        conditioned (below ``MODAL_CONDITION``; a real modal form, as
        :func:`sawblade.lti.scaling.modal_balanced` leaves a loop, has about 1):
        everything in its eigen-coordinates (:attr:`modal`), the same
        quantities to rounding at a fraction of the cost.

    Attributes
    ----------
    Phi : ndarray
        ``e^{A h}``.
    G : ndarray, shape (n, m (degree + 1) r)
        The state increment of each projection; columns by sub-interval, then
        degree, then input.
    S : ndarray, shape (n, n)
        Principal square root of the residual covariance.
    subintervals : int
        ``m``.
    residual_share : ndarray
        ``c X_R c^T / c X c^T`` per output, ``X_R`` the stationary covariance
        the residual alone drives (0 for an output that does not move).
    dropped_share : ndarray
        Bound on the share of the variance lost to the floor under ``R``.
    Q : ndarray
        ``Q_d`` (``G G^T + S S^T`` up to the floor).
    """

    def __init__(self, A, B, h, C, X, tolerance=1e-12, max_subintervals=256, degree=DEGREE, radius=None,
                 schur=None, modal=False):
        A, B, C = np.asarray(A, dtype=float), np.asarray(B, dtype=float), np.asarray(C, dtype=float)
        n = A.shape[0]
        self.degree, self.step = int(degree), float(h)
        variance = np.einsum("ji,ik,jk->j", C, X, C)
        levels = max(int(round(math.log2(max_subintervals))), 0)
        modes = Modes(A) if n and modal else None
        self._modes = modes if modes is not None and modes.usable else None
        if self._modes is not None:
            pieces, shares = self._modal(B, C)
        else:
            pieces, shares = self._dense(A, B, C, levels, radius, schur)
        self.floor = FLOOR * float(np.max(np.abs(np.linalg.eigvalsh(self.Q)))) if n else 0.0
        scale = np.divide(1.0, variance, out=np.zeros_like(variance), where=variance > 0)
        self.dropped_share = (shares(None) if n else np.zeros(C.shape[0])) * self.floor * scale
        for level in range(levels + 1):
            self.G, R = pieces(level)
            self._factor = _principal_factor(R, self.floor) if n else (np.zeros((0, 0)), np.zeros(0))
            self.residual_share = np.clip(shares(self._factor), 0.0, None) * scale if n else np.zeros(C.shape[0])
            self.subintervals = 2 ** level
            if not self.residual_share.size or np.max(self.residual_share) <= tolerance:
                break

    @property
    def modal(self):
        """Whether the modal route was taken."""
        return self._modes is not None

    def _dense(self, A, B, C, levels, radius, schur):
        """``Phi``, ``Q`` and the level search's functions on the dense ``A``: Van Loan, doubling, Schur.

        ``shares(factor)`` is ``c X c^T`` per output for the stationary covariance
        ``X = Phi X Phi^T + V diag(s)^2 V^T`` of a factor ``(V, s)`` (None: ``M = I``).
        """
        n = A.shape[0]
        rho = (float(radius) if radius is not None else float(np.max(np.abs(np.linalg.eigvals(A))))) if n else 0.0
        # (e^{A t}, Q_t) for t = h / 2^l, from an interval short enough for Van Loan, doubled up to h
        base = max(levels, math.ceil(math.log2(max(2 * rho * self.step, 1.0))))
        chain = [_van_loan(A, B @ B.T, self.step / 2 ** base)]
        for _ in range(base):
            chain.append(_doubled(*chain[-1]))
        chain = chain[::-1]          # chain[l]: the interval h / 2^l
        self.Phi, self.Q = chain[0]
        stein = _Stein(self.Phi, schur) if n else None

        def shares(factor):
            X = stein.solve(np.eye(n) if factor is None else (factor[0] * factor[1] ** 2) @ factor[0].T)
            return np.einsum("ji,ik,jk->j", C, X, C)

        return (lambda level: self._pieces(A, B, chain, level)), shares

    def _modal(self, B, C):
        """:meth:`_dense`'s ``Phi``, ``Q`` and functions in the eigen-coordinates of ``A``, entry by entry."""
        modes, h = self._modes, self.step
        lam, n, r = modes.poles, B.shape[0], B.shape[1]
        Bt, Ct = modes.into(B), modes.rows(C)
        plus = lam[:, None] + lam.conj()[None, :]
        # Q_d = int_0^h e^{A s} B B^T e^{A^T s} ds, in the eigen-coordinates entry by entry
        Q = modes.real((Bt @ Bt.conj().T) * (h * _phi1(plus * h)))
        self.Phi, self.Q = modes.matrix(np.exp(lam * h)), 0.5 * (Q + Q.T)
        gap = -np.expm1(plus * h)     # 1 - e^{(lam_i + conj(lam_j)) h}: X = Phi X Phi^T + M entry by entry

        def shares(factor):
            F = modes.into(np.eye(n)) if factor is None else modes.into(factor[0]) * factor[1][None, :]
            Xt = (F @ F.conj().T) / gap
            return np.einsum("ji,ik,jk->j", Ct, Xt, Ct.conj()).real

        def pieces(level):      # G and the residual Q_d - G G^T for 2^level sub-intervals (as _pieces)
            d = h / 2 ** level
            kernels = math.sqrt(d) * legendre_kernels(lam * d, self.degree)
            G = (kernels[:, :, None] * Bt[:, None, :]).reshape(n, (self.degree + 1) * r)
            # sub-interval i (the earlier first) enters through e^{A (h - (i + 1) d)}
            G = np.hstack([np.exp(lam * (h - (i + 1) * d))[:, None] * G for i in range(2 ** level)])
            G = modes.out(G).real
            R = self.Q - G @ G.T
            return G, 0.5 * (R + R.T)

        return pieces, shares

    def power(self, C, K):
        """``C Phi^K``: in closed form on the modal route (``C W e^{Lam h K} W^-1``), else by squaring ``Phi``."""
        if self._modes is None:
            return np.atleast_2d(C) @ np.linalg.matrix_power(self.Phi, int(K))
        modes = self._modes
        return modes.rows_back(modes.rows(np.atleast_2d(C)) * np.exp(modes.poles * (self.step * K))[None, :]).real

    def _pieces(self, A, B, chain, level):
        """``G`` and the residual covariance ``Q_d - G G^T`` for ``2^level`` sub-intervals."""
        n, r = B.shape
        p, d = self.degree, self.step / 2 ** level
        # int_0^1 e^{A d (1 - u)} B d phi_j(u) du, j = 0 .. p, from one exponential: phi(u) = e^{D u} phi(0)
        D, start = legendre_derivative(p)
        size = n + (p + 1) * r
        M = np.zeros((size, size))
        M[:n, :n] = A * d
        M[:n, n:] = np.kron(start[None, :], B * d)
        M[n:, n:] = np.kron(D.T, np.eye(r))
        G = scipy.linalg.expm(M)[:n, n:] / math.sqrt(d)
        R = chain[level][1] - G @ G.T
        for l in range(level, 0, -1):      # two adjacent intervals of length h / 2^l, the earlier one first
            Phi_t = chain[l][0]
            G = np.hstack([Phi_t @ G, G])
            R = Phi_t @ R @ Phi_t.T + R
        return G, 0.5 * (R + R.T)

    @property
    def S(self):
        """Principal square root of the residual covariance, shape ``(n, n)``."""
        V, s = self._factor
        return (V * s) @ V.T

    @property
    def inputs(self):
        """Standard normals per step for ``G``."""
        return self.G.shape[1]

    @property
    def E(self):
        """``[G, V]``: the increments' input matrix for the step's normals ``nu_k`` (:meth:`normals`)."""
        return np.hstack([self.G, self._factor[0]])

    def normals(self, xi, zeta):
        """``nu_k = [xi_k; s V^T zeta_k]`` by rows (``S = V diag(s) V^T``), so that ``eta_k = E nu_k``: the
        residual ``S zeta_k`` through its factors, ``2 n r`` flops instead of ``n^2`` per step."""
        V, s = self._factor
        return np.hstack([xi, (zeta @ V) * s])

    def increments(self, xi, zeta):
        """State increments ``eta_k = G xi_k + S zeta_k``, shape ``(steps, n)``, from standard normals by rows."""
        return self.normals(xi, zeta) @ self.E.T

    def outputs(self, C, x0, steps, inputs, residual, chunk=2 ** 21, block=BLOCK):
        """Outputs ``C x_0 .. C x_steps`` of ``x_{k+1} = Phi x_k + G xi_k + S zeta_k``, shape ``(steps + 1, p)``.

        ``xi_k`` (:attr:`inputs` each) are drawn by rows from the generator
        ``inputs``, ``zeta_k`` (``n`` each, whatever the residual's rank) from
        ``residual``, a block of rows at a time (the same numbers as one draw).

        The states are never formed step by step: with ``E = [G, V]`` and the
        step's normals ``nu_k = [xi_k; s V^T zeta_k]`` (``S = V diag(s) V^T``), a
        block of ``b`` steps moves the state by ``Phi^b x + H nu`` (``H`` the
        columns ``Phi^(b-1-j) E``) and its outputs are ``C Phi^j x`` plus a
        block lower-triangular Toeplitz map of ``nu`` (blocks ``C Phi^(j-1-i) E``):
        matrix products over all blocks at once, and a loop over the blocks'
        first states only. The same outputs as the step-by-step recursion, to
        rounding, at ``n (q + p) / b`` of its ``n^2`` flops per step (``q`` the
        normals per step, ``p`` the outputs).
        """
        C = np.atleast_2d(np.asarray(C, dtype=float))
        Phi = self.Phi
        n, p, b = Phi.shape[0], C.shape[0], max(int(block), 1)
        E = self.E
        q = E.shape[1]
        powers_E, powers_C = [E], [C]                     # Phi^j E and C Phi^j, j = 0 .. b - 1
        for _ in range(b - 1):
            powers_E.append(Phi @ powers_E[-1])
            powers_C.append(powers_C[-1] @ Phi)
        Phi_b = np.linalg.matrix_power(Phi, b)
        H = np.hstack(powers_E[::-1])                     # (n, b q): step j of a block enters as Phi^(b-1-j) E
        P = np.vstack(powers_C)                           # (b p, n)
        CE = [Cj @ E for Cj in powers_C[:-1]]             # C Phi^j E, j = 0 .. b - 2
        L = np.zeros((b * p, b * q))
        for j in range(1, b):
            for i in range(j):
                L[j * p:(j + 1) * p, i * q:(i + 1) * q] = CE[j - 1 - i]
        y = np.empty((steps + 1, p))
        x = np.array(x0, dtype=float)
        rows = max(b, chunk // max(self.inputs + n, 1) // b * b)
        for first in range(0, steps, rows):
            count = min(rows, steps - first)
            nu = self.normals(inputs.standard_normal((count, self.inputs)), residual.standard_normal((count, n)))
            blocks = count // b
            if blocks:
                Nu = nu[:blocks * b].reshape(blocks, b * q)
                forcing = Nu @ H.T
                starts = np.empty((blocks + 1, n))
                starts[0] = x
                for k in range(blocks):
                    np.dot(Phi_b, starts[k], out=starts[k + 1])
                    starts[k + 1] += forcing[k]
                y[first:first + blocks * b] = (starts[:blocks] @ P.T + Nu @ L.T).reshape(blocks * b, p)
                x = starts[blocks]
            for k in range(first + blocks * b, first + count):
                y[k] = C @ x
                x = Phi @ x + E @ nu[k - first]
        y[steps] = C @ x
        return y


def stationary_start(Phi, X, C, steps, tolerance=1e-12, unit=1024, power=None):
    """Burn-in steps ``K`` (at most ``steps``) and the share of a start ``N(0, X)`` left after them, per output.

    A record started at ``x_{-K} ~ N(0, X)`` and run ``K`` steps is stationary
    at ``x_0``; the start's share of each output's variance there is
    ``c Phi^K X Phi^KT c^T / c X c^T``. ``K`` is the least multiple of ``unit``
    (or power of two below it) bringing it below ``tolerance``, else ``steps``.
    ``power(C, K)``, where given, is ``C Phi^K`` (:meth:`SampledNoise.power`, in
    closed form on the modal route); else it comes from repeated squares of ``Phi``.
    """
    variance = np.einsum("ji,ik,jk->j", C, X, C)
    scale = np.divide(1.0, variance, out=np.zeros_like(variance), where=variance > 0)
    squares = [np.asarray(Phi, dtype=float)]           # Phi^(2^j), squared as far as asked

    def share(K):
        if power is not None:
            CP = power(C, K)
            return np.clip(np.einsum("ji,ik,jk->j", CP, X, CP), 0.0, None) * scale
        CP, j = np.asarray(C, dtype=float), 0
        while K:                                      # C Phi^K from the binary digits of K: p x n products only
            if j == len(squares):
                squares.append(squares[-1] @ squares[-1])
            if K & 1:
                CP = CP @ squares[j]
            K, j = K >> 1, j + 1
        return np.clip(np.einsum("ji,ik,jk->j", CP, X, CP), 0.0, None) * scale

    def small(found):
        return not found.size or np.max(found) <= tolerance

    K = 1
    while K < steps and not small(share(K)):
        K *= 2
    K = min(K, steps)
    if K > unit and small(share(K)):            # the least multiple of unit between K / 2 and K
        low, high = K // 2 // unit, -(-K // unit)
        while high - low > 1:
            mid = (low + high) // 2
            low, high = (low, mid) if small(share(mid * unit)) else (mid, high)
        K = min(high * unit, steps)
    return K, share(K)


def stationary_statistics(system, intensity, inputs=None, correlation=True, modal=True):
    """Variance, correlation time and Rice frequency of each output under independent white inputs.

    On the realisation of :func:`sawblade.lti.scaling.modal_balanced`. Where
    that is a real modal form whose eigenvectors pass :class:`Modes` (and
    ``modal``), in its eigen-coordinates ``A = W diag(lam) W^-1``, entry by
    entry: with ``b = W^-1 B W^1/2`` and ``c_j W`` the output rows there,
    ``X = W Xt W^H`` with ``Xt_ik = -b_i conj(b_k) / (lam_i + conj(lam_k))``,
    and the autocovariance ``R(tau) = sum_i a_i e^{lam_i tau}`` with
    ``a = (c W) (Xt (c W)^H)`` entry by entry, so that
    ``int_0^inf R^2 dtau = -sum_ik a_i conj(a_k) / (lam_i + conj(lam_k))``: one
    (cached) eigendecomposition and two products with ``W`` where the dense
    route is a real Schur form and ``1 + p`` Lyapunov solves in it (the same
    numbers to rounding; ``tests/test_responses.py`` checks them against it).
    Else the dense route: ``A X + X A^T + B W B^T = 0`` and, per output,
    ``A Y + Y A^T + (X c^T)(X c^T)^T = 0`` with ``int_0^inf R^2 dtau = c Y c^T``,
    on one Schur form (:class:`sawblade.lti.norms.ContinuousLyapunov`, blocked).

    Parameters
    ----------
    system : control.StateSpace
        Stable, with no feedthrough from the chosen inputs.
    intensity : float or sequence
        Two-sided spectral density ``W`` of each chosen input [unit^2 s].
    inputs : sequence of int, optional
        The white inputs (default all).
    correlation : bool
        Compute the correlation times.
    modal : bool
        Take the modal route where it applies (False: the dense one always).

    Returns
    -------
    dict
        ``predicted_rms`` (``sqrt(sum_i W_i ||T_ji||_2^2)`` per output),
        ``correlation_time`` ``tau_c = 2 int_0^inf R^2 dtau / R(0)^2`` [s] (NaN
        unless ``correlation``),
        ``rice_frequency`` ``sqrt(E[y'^2] / E[y^2])`` [rad/s] (0 for an output
        that does not move), and the conditioned realisation ``A``, ``B``,
        ``C`` with the stationary state covariance ``X`` it was computed on,
        ``schur``, the real Schur form ``(T, U)`` of that ``A`` (None on the
        modal route, which forms none), and ``modal`` (whether that
        realisation is a real modal form).

    Raises
    ------
    StudyError
        For an unstable system or a feedthrough (infinite variance).
    """
    from ..errors import StudyError
    from .cache import eigenvalues
    from .norms import ContinuousLyapunov
    from .scaling import modal_balanced
    from .statespace import matrices

    A, B, C, D = matrices(system)
    cols = list(range(B.shape[1])) if inputs is None else list(inputs)
    B, D = B[:, cols], D[:, cols]
    W = np.broadcast_to(np.asarray(intensity, dtype=float), (len(cols),))
    if np.any(D[:, W > 0]):
        raise StudyError("random response: a white input passes straight through to an output (infinite variance)")
    if not np.all(eigenvalues(A).real < 0):
        raise StudyError("random response: the system is not stable (no stationary response)")
    A, B, C, _, blocks = modal_balanced(A, B, C, blocks=True)
    modes = Modes(A) if modal and blocks is not None and A.shape[0] else None
    p = C.shape[0]
    tau, rice = np.zeros(p) if correlation else np.full(p, np.nan), np.zeros(p)
    if modes is not None and modes.usable:
        lam, schur = modes.poles, None
        Bt, Ct = modes.into(B * np.sqrt(W)), modes.rows(C)
        plus = lam[:, None] + lam.conj()[None, :]
        inverse = 1.0 / plus
        Xt = -(Bt @ Bt.conj().T) * inverse
        X = modes.real(Xt)

        def square_integral(j):      # int_0^inf R^2 dtau, R(tau) = sum_i a_i e^{lam_i tau}
            a = Ct[j] * (Xt @ Ct[j].conj())
            return -float(np.real(a @ (inverse @ a.conj())))
    else:
        # one Schur form for X and every correlation time; the symmetric equations by the blocked solver
        lyapunov = ContinuousLyapunov(A, method="blocked")
        X, schur = lyapunov.solve(-(B * W) @ B.T), lyapunov.schur

        def square_integral(j):      # c Y c^T with A Y + Y A^T + (X c^T)(X c^T)^T = 0
            v = X @ C[j]
            return float(C[j] @ lyapunov.solve(-np.outer(v, v)) @ C[j])
    X = 0.5 * (X + X.T)
    variance = np.clip(np.einsum("ji,ik,jk->j", C, X, C), 0.0, None)
    for j in np.flatnonzero(variance > 0):
        if correlation:
            tau[j] = 2 * square_integral(j) / variance[j] ** 2
        ca = C[j] @ A  # y' = c A x (no white part: c B = 0 for these outputs)
        rice[j] = math.sqrt(max(float(ca @ X @ ca), 0.0) / variance[j])
    return {"predicted_rms": np.sqrt(variance), "correlation_time": tau, "rice_frequency": rice,
            "A": A, "B": B, "C": C, "X": X, "schur": schur, "modal": blocks is not None}
