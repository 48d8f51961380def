"""Eigen-analysis: eigenvalues, complex modes, stability, critical speed.

A mode is represented by one eigenvalue ``lambda = sigma + i omega`` of its
conjugate pair, the one with ``omega > 0``; a mode that has diverged
(a real pair ``+-sigma``) by the larger of the two.

Gyroscopic conservative systems (no damping, symmetric ``K`` positive
definite) are solved in a Hermitian form, which gives exactly real frequencies
from a symmetric solver: with ``x = [q', q]``,

    [[M, 0], [0, K]] x' + [[G, K], [-K, 0]] x = 0,

and with ``M = L_M L_M^T``, ``K = L_K L_K^T`` the eigenvalues are ``i omega``
with ``1/omega`` the eigenvalues of a Hermitian matrix built from the Cholesky
factors (:func:`hermitian_matrix`; Meirovitch 1974). Otherwise the inverse of
the state matrix is solved by balanced QR (QZ when ``K``, scaled to a unit diagonal, is singular:
:func:`stiffness_solver`). Both solve for ``1/lambda``, so that the lowest modes
are accurate to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .bounds import MAX_COUNT, check_bisection_tolerance, check_flag, check_kind
from .errors import NumericalError, SawbladeWarning, StudyError, warn
from .lti.stability import AXIS_ATOL, axis_band
from .lti.statespace import lu_factor

__all__ = ["hermitian", "Modes", "mode_count", "unresolved_damping", "converged_band", "eigenmodes", "lowest_general", "critical_speed", "instability_onset", "check_model", "STABLE",
           "DIVERGENCE", "FLUTTER", "stiffness_solver", "damping_ratios"]

STABLE, DIVERGENCE, FLUTTER = 0, 1, 2
STABILITY_NAMES = {STABLE: "stable", DIVERGENCE: "divergence", FLUTTER: "flutter"}


@dataclass(frozen=True, eq=False)
class Modes:
    """Eigenvalues and mode shapes of one system, ascending in frequency.

    Attributes
    ----------
    eigenvalues : ndarray of complex
        ``sigma + i omega`` [1/s, rad/s], one per mode.
    vectors : ndarray of complex, shape (n, modes), or None
        Mode shapes in the model's coordinates, unit Euclidean norm (None
        where :func:`eigenmodes` was asked for eigenvalues only).
    shape_functions : callable
        ``shape_functions(x, derivative)`` of the model's coordinates.
    beyond_band : ndarray of bool, optional
        Per mode: True where ``|lambda|`` lies beyond the converged band of
        the model, the lower half of its spectrum (of ``n`` modes, the
        ``ceil(n / 2)`` of smallest ``|lambda|``). Such modes are the
        discretisation's, not the blade's; converge them with more terms.
    rounding_scale : float or ndarray
        Per mode, the 1-norm of a matrix whose rounding the eigenvalue carries
        (:func:`sawblade.lti.stability.axis_band`'s ``scale``): 0 where the
        solver keeps the real parts exact (the Hermitian form) or does not know
        it. A mode whose growth rate lies within that band counts as stable.
    """

    eigenvalues: np.ndarray
    vectors: np.ndarray
    shape_functions: object = None
    beyond_band: np.ndarray | None = None
    rounding_scale: float | np.ndarray = 0.0

    def __len__(self):
        return self.eigenvalues.size

    @property
    def frequencies_rad_s(self):
        """Damped natural frequencies ``omega = Im(lambda)`` [rad/s]."""
        return self.eigenvalues.imag

    @property
    def frequencies_hz(self):
        """``omega / 2 pi`` [Hz]."""
        return self.eigenvalues.imag / (2.0 * math.pi)

    @property
    def growth_rates(self):
        """``sigma = Re(lambda)`` [1/s]; positive is unstable."""
        return self.eigenvalues.real

    @property
    def damping_ratios(self):
        """``zeta = -sigma / |lambda|`` [-] (:func:`damping_ratios`)."""
        return damping_ratios(self.eigenvalues)

    @property
    def stability(self):
        """Per mode: ``STABLE``, ``DIVERGENCE`` (real eigenvalue > 0) or ``FLUTTER`` (complex, growing), each
        beyond the imaginary-axis band of :mod:`sawblade.lti.stability` and its solver's rounding."""
        return classify(self.eigenvalues, self.rounding_scale)

    @property
    def rounding_band(self):
        """Per mode, how far [1/s] rounding may have moved its growth rate: the part of its imaginary-axis band
        that :attr:`rounding_scale` adds (0 where the solver keeps the real parts exact)."""
        return AXIS_ATOL * np.broadcast_to(np.asarray(self.rounding_scale, dtype=float), self.eigenvalues.shape)

    def unresolved_damping(self, ratio=1e-6):
        """A sentence when rounding hides damping ratios above ``ratio`` in some modes (their growth rates
        known only within a band wider than ``ratio |lambda|``), else None (:func:`unresolved_damping`)."""
        return unresolved_damping(self.eigenvalues, self.rounding_band, ratio)

    @property
    def stable(self):
        """True if no mode grows."""
        return bool(np.all(self.stability == STABLE))

    def shapes(self, x, derivative=0):
        """Complex mode shapes ``w(x)`` at points, shape (len(x), modes).

        Each column is scaled so its largest magnitude is 1 and that point is real
        positive; real and imaginary parts are then the two standing components
        90 degrees apart in time.
        """
        w = self.shape_functions(np.asarray(x, dtype=float), derivative) @ self.vectors
        return _normalise_shapes(w, self.shape_functions(np.asarray(x, dtype=float), 0) @ self.vectors)

    def motion(self, x, mode=0, steps=16):
        """Travelling-wave motion ``Re(w(x) exp(i omega t))`` over one period.

        Returns
        -------
        t : ndarray
            Times over one period [s] (phases if the mode does not oscillate).
        w : ndarray, shape (steps, len(x))
            Deflection at each time, peak 1.
        """
        shape = self.shapes(x)[:, mode]
        omega = self.frequencies_rad_s[mode]
        phase = np.linspace(0.0, 2.0 * math.pi, steps, endpoint=False)
        t = phase / omega if omega > 0 else phase
        return t, np.real(shape[None, :] * np.exp(1j * phase)[:, None])


def _normalise_shapes(w, reference):
    idx = np.argmax(np.abs(reference), axis=0)
    peak = reference[idx, np.arange(reference.shape[1])]
    peak = np.where(np.abs(peak) > 0, peak, 1.0)
    return w / peak[None, :]


def unresolved_damping(eigenvalues, band, ratio=1e-6):
    """A sentence when rounding hides damping ratios above ``ratio`` (growth rates known only within a band
    [1/s] wider than ``ratio |lambda|``), else None.

    ``eigenvalues`` and ``band`` (:attr:`Modes.rounding_band`, or a sweep's ``rounding_band``) are per mode,
    or per value and mode (a sweep: the modes named are its tracked columns, the band the widest over the values).
    """
    lam = np.asarray(eigenvalues, dtype=complex)
    band = np.broadcast_to(np.asarray(band, dtype=float), lam.shape)
    worst = band / np.maximum(np.abs(lam), 1.0)
    if not worst.size or not np.max(worst) > ratio:
        return None
    if worst.ndim == 2:
        worst, band = worst.max(axis=0), band.max(axis=0)
    modes = np.flatnonzero(worst > ratio) + 1
    listed = ", ".join(str(k) for k in modes[:8]) + (", ..." if modes.size > 8 else "")
    return (f"mode {listed}: growth rates known only within {float(np.max(band[modes - 1])):.3g} "
            f"1/s of rounding (more than {ratio:g} of |lambda|): the model's matrices span too many orders of "
            "magnitude (a load or support far stiffer, more damped or heavier than the blade); a mode inside "
            "that band is listed as stable")


def classify(eigenvalues, scale=0.0):
    """Stability codes of eigenvalues (see :attr:`Modes.stability`): growing beyond the one imaginary-axis band
    (:func:`sawblade.lti.stability.axis_band`, ``scale`` the 1-norm its rounding comes from, per mode or one
    for all), and real (divergence) where the imaginary part lies within that band too."""
    lam = np.asarray(eigenvalues, dtype=complex)
    band = axis_band(lam, scale)
    codes = np.full(lam.shape, STABLE)
    growing = lam.real > band
    codes[growing & (np.abs(lam.imag) <= band)] = DIVERGENCE
    codes[growing & (np.abs(lam.imag) > band)] = FLUTTER
    return codes


def mode_count(count, size, name="count", clip=False, what="the model's modes", default=None):
    """``count`` modes of a system of ``size`` modes: a whole number in ``[1, size]`` (None: ``default``).

    Parameters
    ----------
    count : int or None
    size : int
        The modes the system has.
    name : str
        The argument in messages.
    clip : bool
        More than ``size`` gives ``size``, where a documented contract says so (the command line's ``--modes``,
        up to :data:`~sawblade.bounds.MAX_MODES` whatever the model). Otherwise such a count is refused: before,
        ``model.modes(10**9)`` gave all the model's modes without a word.
    what : str
        What ``size`` counts, in messages.
    default : int, optional
        The modes a ``count`` of None stands for, all the system has where it has fewer (None: all of them).

    Raises
    ------
    StudyError
        For 0, a negative or fractional number, anything that is not a number, or (unless ``clip``) more than
        ``size``, naming ``name``, the value and the allowed range.
    """
    if count is None:
        return size if default is None else min(default, size)
    whole = isinstance(count, (int, np.integer)) or (isinstance(count, (float, np.floating))
                                                     and math.isfinite(count) and float(count).is_integer())
    if isinstance(count, (bool, np.bool_)) or not whole or count < 1:
        raise StudyError(f"{name} = {count!r}: must be a whole number of modes >= 1 (allowed range is [1, {size}], "
                         f"{what})")
    if count > size and not clip:
        raise StudyError(f"{name} = {count!r}: allowed range is [1, {size}] ({what})")
    return min(int(count), size)


def eigenmodes(system, count=None, method="auto", with_vectors=True):
    """Eigenmodes of a second-order system, ascending in frequency.

    Parameters
    ----------
    system : SecondOrderSystem
        The system at one parameter point.
    count : int, optional
        Number of modes, in ``[1, n]`` (all ``n`` by default; more than ``n`` is refused).
    method : {"auto", "hermitian", "general", "arnoldi"}
        ``"auto"`` uses the Hermitian form when the system is gyroscopic
        conservative with ``K`` positive definite, the general one otherwise;
        ``"arnoldi"`` as ``"auto"``, but the general case solved for the lowest
        ``count`` modes only (:func:`lowest_general`: shift-invert Arnoldi about
        zero; the full general solver where that does not apply).
    with_vectors : bool
        Also return mode shapes. Without them the general solver computes the
        eigenvalues alone (LAPACK's QR without the Schur vectors, about three
        times faster; the same eigenvalues to rounding) and ``vectors`` is None;
        the Hermitian and Arnoldi routes return them anyway.

    Returns
    -------
    Modes
    """
    check_kind("system", system, "a SecondOrderSystem (a model at one parameter point: model.at(...), or use "
               "model.modes())", "is_gyroscopic_conservative")
    n = system.size
    count = mode_count(count, n)
    with_vectors = check_flag("with_vectors", with_vectors)
    if method not in ("auto", "hermitian", "general", "arnoldi"):
        raise StudyError(f"method = {method!r}: use 'auto', 'hermitian', 'general' or 'arnoldi'")
    if method != "general" and system.is_gyroscopic_conservative:
        result = hermitian(system, count)
        if result is not None:
            return result
        if method == "hermitian":
            raise NumericalError("the Hermitian form needs K positive definite (the speed is at or above critical)")
    elif method == "hermitian":
        raise NumericalError("the Hermitian form needs an undamped system with symmetric stiffness")
    if method == "arnoldi":
        result = lowest_general(system, count)
        if result is not None:
            return result
    return _general(system, count, with_vectors)


#: :func:`lowest_general` applies from this many coordinates on (below, the dense solver is as fast)
ARNOLDI_FROM = 60


def lowest_general(system, count):
    """The lowest ``count`` modes of a second-order system by shift-invert Arnoldi, or None.

    ARPACK (``scipy.sparse.linalg.eigs``, a fixed start vector, tolerance at
    rounding) finds the largest ``1/lambda`` of the first-order inverse that
    :func:`eigenmodes` forms, ``[[-K^-1 (D + G), -K^-1 M], [I, 0]]``, applied
    through one LU factorisation of ``K``: ``2 count + 12`` of them, from which
    the lowest ``count`` modes ascending in frequency are taken as
    :func:`select_modes` orders them. For the cost of a few hundred solves with
    that factor instead of a dense eigendecomposition of order ``2 n``.

    None (use the dense solver) for a model of fewer than :data:`ARNOLDI_FROM`
    coordinates, more than a quarter of its modes asked for, ``K`` (nearly)
    singular, a real eigenvalue among those found (over-damped or diverging
    modes: their choice needs the whole spectrum), or no convergence.
    ``beyond_band`` is not known from part of the spectrum: all False.
    """
    import scipy.sparse.linalg

    n = system.size
    count = max(1, int(count))
    k = 2 * count + 12
    if n < ARNOLDI_FROM or 4 * count > n or k >= 2 * n - 2:
        return None
    V, K, M = system.velocity_matrix, system.stiffness, system.mass
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(V)) and np.all(np.isfinite(M))):
        return None
    solve = stiffness_solver(K)
    if solve is None:
        return None
    VM = np.hstack([V, M])

    def matvec(x):
        x = np.asarray(x).ravel()
        return np.concatenate([-solve(VM @ x), x[:n]])

    operator = scipy.sparse.linalg.LinearOperator((2 * n, 2 * n), matvec=matvec, dtype=float)
    try:
        inverse, X = scipy.sparse.linalg.eigs(operator, k=k, which="LM", tol=0.0, v0=np.ones(2 * n),
                                              ncv=min(2 * n - 1, 2 * k + 1))
    except (scipy.sparse.linalg.ArpackError, scipy.sparse.linalg.ArpackNoConvergence, ValueError):
        return None
    if not (np.all(np.isfinite(inverse)) and np.all(inverse != 0)):
        return None
    lam = 1.0 / inverse
    tol = 1e-10 * max(float(np.max(np.abs(lam))), 1.0)
    if np.any(np.abs(lam.imag) <= tol):
        return None
    keep = np.flatnonzero(lam.imag > tol)
    keep = keep[np.argsort(lam[keep].imag, kind="stable")][:count]
    q = X[:n, keep]
    norms = np.linalg.norm(q, axis=0)
    q = q / np.where(norms > 0, norms, 1.0)
    return Modes(lam[keep], q, system.shape_functions, np.zeros(keep.size, dtype=bool))


def hermitian_matrix(mass_factor, gyroscopic, stiffness):
    """The Hermitian matrix whose eigenvalues are the inverse frequencies ``1/omega`` [s/rad].

    Parameters
    ----------
    mass_factor : ndarray
        Lower Cholesky factor ``L_M`` of ``M``.
    gyroscopic, stiffness : ndarray
        ``G`` (skew) and ``K`` (symmetric), real.

    Returns
    -------
    ndarray or None
        ``i [[0, Q^T], [-Q, -L_K^-1 G L_K^-T]]`` with ``Q = L_K^-1 L_M``, in
        Fortran order; None if ``K`` is not positive definite.

    Notes
    -----
    This is the inverse of ``-i L^-1 B L^-T`` (``L = diag(L_M, L_K)``) for the
    pencil of the module docstring. Working with the inverse makes the lowest
    frequencies accurate to rounding relative to themselves, not to the
    highest frequency of the model (which grows like the fourth power of the
    polynomial degree for a beam).

    Any square factor ``K = F F^T`` in place of ``L_K`` gives a unitarily
    similar matrix (``F = L_K U``), so the same eigenvalues and the same
    ``q``; a speed sweep uses one that costs no factorisation per point
    (:func:`sawblade.sweep.sweep_model`).

    The factor and the triangular solves call LAPACK and BLAS directly: the
    checks of the high-level wrappers cost about as much as the arithmetic at
    the sizes of a Ritz model.
    """
    trsm = scipy.linalg.blas.dtrsm
    lk = stiffness_factor(stiffness)
    if lk is None:
        return None
    n = lk.shape[0]
    # L_K^-1 G L_K^-T by a left then a right triangular solve (only the lower
    # triangle of lk is read).
    g_hat = trsm(1.0, lk, trsm(1.0, lk, gyroscopic, lower=1), side=1, lower=1, trans_a=1, overwrite_b=1)
    q = trsm(1.0, lk, mass_factor, lower=1)
    H = np.zeros((2 * n, 2 * n), dtype=complex, order="F")
    imag = H.imag
    imag[:n, n:] = q.T
    np.negative(q, out=imag[n:, :n])
    np.negative(g_hat, out=imag[n:, n:])
    return H


def stiffness_factor(stiffness):
    """``L_K``, lower triangular with ``K = L_K L_K^T`` (its upper triangle not cleared), or None where the
    symmetric ``K`` is not positive definite (LAPACK's Cholesky meets a pivot that is not positive).

    The one test of a positive definite stiffness: the Hermitian form needs it, and a stiffness that fails
    it is buckled (:func:`critical_speed`). Cholesky's rounding is relative to each entry's own terms, so
    a stiffness that spans many orders (a stiff end spring, an element much shorter than the span) passes
    where its lowest eigenvalues are resolved, where a test against the spectral radius would not.
    """
    lk, info = scipy.linalg.lapack.dpotrf(stiffness, lower=1, clean=0)
    return None if info != 0 else lk


def hermitian(system, count, mass_factor=None, matrix=None):
    """Modes of a gyroscopic conservative system in the Hermitian form, or None.

    ``mass_factor`` is ``L_M`` if already known; ``matrix`` the Hermitian
    matrix if already built (then ``mass_factor`` is needed and only
    ``system.shape_functions`` is read). None when ``K`` is not positive
    definite.
    """
    lm = scipy.linalg.cholesky(system.mass, lower=True, check_finite=False) if mass_factor is None else mass_factor
    H = hermitian_matrix(lm, system.gyroscopic, system.stiffness) if matrix is None else matrix
    if H is None:
        return None
    n = lm.shape[0]
    wanted = min(max(count, 2), n)
    inverse, y = scipy.linalg.eigh(H, subset_by_index=[2 * n - wanted, 2 * n - 1], driver="evr", check_finite=False)
    inverse, y = inverse[::-1][:count], y[:, ::-1][:, :count]
    if wanted > 1 and inverse[0] > 1e6 * abs(_second(H, n, wanted, inverse)):
        return None  # K nearly singular (at a divergence): the huge 1/omega swamps the rest
    # q' = L_M^-T y_1 and q = q' / (i omega): keep the shape, drop the scale.
    q = scipy.linalg.blas.ztrsm(-1j, lm.astype(complex), y[:n], lower=1, trans_a=1, overwrite_b=1)
    q /= np.linalg.norm(q, axis=0, keepdims=True)
    return Modes(1j / inverse, q, system.shape_functions, np.arange(inverse.size) >= _band_count(n))


def _second(H, n, wanted, top):
    """The second-largest 1/omega (already computed when count >= 2)."""
    if top.size >= 2:
        return top[1]
    return scipy.linalg.eigh(H, subset_by_index=[2 * n - 2, 2 * n - 2], eigvals_only=True, check_finite=False)[0]


def damping_ratios(eigenvalues):
    """``zeta = -Re(lambda) / |lambda|`` [-] of each eigenvalue: 0 (never -0) for an undamped mode or a zero
    eigenvalue.

    Parameters
    ----------
    eigenvalues : array_like of complex
        Eigenvalues ``lambda`` [1/s], any shape.

    Returns
    -------
    numpy.ndarray
        The damping ratios [-], of the same shape.
    """
    lam = np.asarray(eigenvalues)
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        # + 0.0 turns the -0.0 of an undamped mode into 0.0
        return np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0) + 0.0


def stiffness_solver(stiffness):
    """``b -> K^-1 b`` by one LU factorisation (partial pivoting), or None where ``K`` is (nearly) singular.

    ``K`` is scaled to a unit diagonal, ``S K S`` with ``S = diag(|K_ii|)^-1/2``, factored, and judged
    singular where a pivot is below ``1e-13`` of the largest (then ``K`` as it is, by the same test, as
    before the scaling). The scaling keeps apart what the raw pivots mix up: a stiffness whose entries span
    many orders because a few coordinates are held stiffly (end springs of 1e12 N m/rad, which the basis
    puts on its last functions alone, :class:`sawblade.basis.PiecewisePolynomialBasis`) is well
    conditioned once scaled and is solved to rounding relative to each coordinate's own stiffness (k_T =
    1e12 N/m: eigenvalues 1e-9 from the pinned ones' rather than 3e-8), where the raw pivots spanned more
    than 1e13 at k_R = 1e12 N m/rad and sent it to QZ, whose rounding of that scale (a band of 1e8 1/s)
    left no mode resolved; a stiffness singular because the blade diverges stays singular when scaled. The
    one test of both solvers that invert ``K`` (:func:`eigenmodes`' general route and
    :func:`lowest_general`).

    Parameters
    ----------
    stiffness : array_like
        The square stiffness matrix ``K`` of a second-order system, in its generalised coordinates.

    Returns
    -------
    callable or None
        ``solve(b)``: ``K^-1 b`` for a vector or a matrix of columns ``b``; None where ``K`` is judged singular.
    """
    K = np.asarray(stiffness, dtype=float)
    diagonal = np.abs(np.diag(K))
    equilibrated = np.where(diagonal > 0, 1.0 / np.sqrt(np.where(diagonal > 0, diagonal, 1.0)), 1.0)
    for scale in (equilibrated, None):
        # an exactly singular K is expected at the critical speed: the pivot test refuses it
        lu, piv = lu_factor(K if scale is None else scale[:, None] * K * scale[None, :])
        pivots = np.abs(np.diag(lu))
        if np.all(np.isfinite(pivots)) and pivots.min() > 1e-13 * pivots.max():
            return _scaled_solve(lu, piv, scale)
    return None


def _scaled_solve(lu, piv, scale):
    """``b -> S (S K S)^-1 S b`` from the LU factors of ``S K S`` (``scale`` the diagonal of ``S``; None: 1)."""
    def solve(b):
        if scale is None:
            return scipy.linalg.lu_solve((lu, piv), b, check_finite=False)
        column = scale.reshape((-1,) + (1,) * (np.ndim(b) - 1))
        return column * scipy.linalg.lu_solve((lu, piv), column * b, check_finite=False)

    return solve


def _general(system, count, with_vectors=True):
    n = system.size
    V, K, M = system.velocity_matrix, system.stiffness, system.mass
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(V)) and np.all(np.isfinite(M))):
        raise NumericalError("the system matrices have non-finite entries")
    # Solve for 1/lambda so that the lowest eigenvalues are the accurate ones:
    # A^-1 = [[-K^-1 (D + G), -K^-1 M], [I, 0]] for x = [q, q'] (balanced QR).
    solve = stiffness_solver(K)
    inverse = None
    if solve is not None:
        solved = solve(np.hstack([V, M]))
        inverse_state = np.block([[-solved[:, :n], -solved[:, n:]], [np.eye(n), np.zeros((n, n))]])
        if with_vectors:
            inverse, X = scipy.linalg.eig(inverse_state, check_finite=False)
        else:
            inverse, X = scipy.linalg.eigvals(inverse_state, check_finite=False), None
        size = np.sort(np.abs(inverse))[::-1]
        # a (near) divergence: 1/lambda so large that rounding swamps the rest
        # (a spurious value or two may sit just below it, so look further down)
        if size.size > 4 and size[0] > 1e6 * size[4]:
            inverse = None
    if inverse is None:
        # K (nearly) singular, at a divergence boundary: its inverse would swamp
        # every other eigenvalue, so solve the forward pencil lambda E x = F x by QZ.
        E = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
        F = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -V]])
        if with_vectors:
            lam, X = scipy.linalg.eig(F, E, check_finite=False)
        else:
            lam, X = scipy.linalg.eigvals(F, E, check_finite=False), None
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = 1.0 / inverse
    lam[~np.isfinite(lam)] = 0.0
    keep = select_modes(lam, n)
    lam = lam[keep]
    beyond = np.abs(lam) > converged_band(lam)
    # the rounding each eigenvalue carries: 1 / lambda of the inverse moves by eps ||A^-1||, so lambda by
    # eps |lambda|^2 ||A^-1||; lambda of the pencil by eps (||F|| + |lambda| ||E||) ||E^-1||
    if inverse is not None:
        rounding = np.abs(lam) ** 2 * np.linalg.norm(inverse_state, 1)
    else:
        least = min(1.0, float(scipy.linalg.eigvalsh(M, subset_by_index=[0, 0])[0]))
        rounding = (np.linalg.norm(F, 1) + np.abs(lam) * np.linalg.norm(E, 1)) / max(least, np.finfo(float).tiny)
    rounding = rounding[:count]
    if X is None:
        return Modes(lam[:count], None, system.shape_functions, beyond[:count], rounding)
    q = X[:n, keep]
    norms = np.linalg.norm(q, axis=0)
    q = q / np.where(norms > 0, norms, 1.0)
    return Modes(lam[:count], q[:, :count], system.shape_functions, beyond[:count], rounding)


def _band_count(n):
    """Modes of an ``n``-mode model counted as converged: the lower half."""
    return max(1, math.ceil(n / 2))


def converged_band(modes_eigenvalues):
    """The converged band [rad/s or 1/s] of a model from one eigenvalue per mode.

    ``|lambda|`` of the ``ceil(n / 2)``-th mode in ascending ``|lambda|``: a Ritz
    model of ``n`` terms resolves about the lower half of its spectrum; the top
    (over-damped by stiffness-proportional damping, for instance) is the
    discretisation's.
    """
    size = np.sort(np.abs(np.asarray(modes_eigenvalues)))
    return float(size[_band_count(size.size) - 1]) if size.size else math.inf


def select_modes(eigenvalues, n):
    """Indices of one eigenvalue per mode, physical modes first.

    Complex pairs give their member with positive imaginary part; the real
    eigenvalues left (diverged or over-damped modes) are taken largest first,
    one per mode, so that a divergence ``+sigma`` is always reported. Real
    eigenvalues that grow, or lie in the :func:`converged_band`, come first
    (frequency 0), then the oscillatory modes ascending in frequency, then the
    decaying real eigenvalues beyond the band (the over-damped unconverged top
    of a model with stiffness-proportional damping) ascending in ``|lambda|``.
    """
    lam = np.asarray(eigenvalues)
    # real within 1e-10 of its own modulus (a pair of a low mode is not taken for two real eigenvalues
    # beside a stiff load's eigenvalue ten orders of magnitude larger)
    tol = 1e-10 * np.maximum(np.abs(lam), 1.0)
    positive = np.flatnonzero(lam.imag > tol)
    real = np.flatnonzero(np.abs(lam.imag) <= tol)
    real = real[np.argsort(-lam[real].real)][: max(n - positive.size, 0)]
    chosen = np.concatenate([real, positive])
    band = converged_band(lam[chosen])
    values, tol = lam[chosen], tol[chosen]
    is_real = np.abs(values.imag) <= tol
    late = is_real & (values.real <= tol) & (np.abs(values) > band * (1 + 1e-12))
    frequency = np.where(is_real, 0.0, values.imag)
    order = np.lexsort((-values.real, np.where(late, np.abs(values), frequency), late))
    return chosen[order][:n]


def check_model(model, name="model"):
    """``model`` if it is a parametric model (a ParametricSystem or PlateSystem), else a one-line StudyError."""
    return check_kind(name, model, "a ParametricSystem (sawblade.build_model(...), or study.model() of a Study)",
                      "parameter_key", "resolve", "at")


def critical_speed(model, **overrides):
    """The lowest speed at which the stiffness becomes singular (divergence) [m/s].

    Parameters
    ----------
    model : ParametricSystem
        The model; the other parameters are held at their values.
    **overrides : float
        Parameter values (``tension``, ``eta``...).

    Returns
    -------
    float
        0 if ``K`` is singular or indefinite at rest (a compressive tension
        beyond buckling); else ``inf`` if ``K`` does not depend on speed
        (``eta = 1``) or never turns singular.

    Notes
    -----
    At zero frequency the gyroscopic terms vanish, so divergence is
    ``det(K_a + c^2 K_b) = 0``: the smallest positive real ``mu = c^2`` of the
    generalised problem ``K_a v = mu (-K_b) v``, found as the largest
    ``nu = 1 / mu`` of ``-K_b v = nu K_a v``, accurate relative to itself.
    ``K_a`` and ``K_b`` are the stiffness's own terms
    (:meth:`~sawblade.model.ParametricSystem.speed_parts`), not the difference
    of two stiffnesses, in which a stiff end spring cancels. Without follower
    loads both are symmetric: ``K_a`` is buckled when Cholesky fails
    (:func:`stiffness_factor`), and ``nu`` comes from the symmetric-definite
    solver, which keeps it to rounding where ``K_a`` spans many orders: with
    end springs of 1e12 N m/rad, 1e-5 off the clamped ends' speed, where the
    general solver was 4 to 12 % off and a test of the squared frequencies at
    rest against their spectral radius found the blade buckled from 1e9 N m/rad.
    """
    p = check_model(model).resolve(**overrides)
    p0 = dict(p, speed=0.0)
    parts = model.speed_parts(**overrides)
    if parts is not None:
        Ka, Kb = parts[0], parts[1]
    else:
        Ka = model._at(p0).stiffness
        Kb = model._at(dict(p, speed=1.0)).stiffness - Ka
    # buckled at rest: with eta = 1, where K does not depend on speed, at every speed
    if np.array_equal(Ka, Ka.T) and np.array_equal(Kb, Kb.T):
        if stiffness_factor(Ka) is None:
            return 0.0
        if not np.any(Kb):
            return math.inf
        n = Ka.shape[0]
        top = float(scipy.linalg.eigh(-Kb, Ka, eigvals_only=True, subset_by_index=[n - 1, n - 1],
                                      check_finite=False)[0])
        return float(1.0 / math.sqrt(top)) if top > 0.0 else math.inf
    # circulatory (follower loads): buckled where a squared frequency at rest, relative to the mass, is real
    # and not positive
    at_rest = scipy.linalg.eigvals(Ka, model._at(p0).mass)
    rest_scale = max(np.max(np.abs(at_rest)), 1e-300)
    if np.any((np.abs(at_rest.imag) <= 1e-9 * rest_scale) & (at_rest.real <= 1e-12 * rest_scale)):
        return 0.0
    if not np.any(Kb):
        return math.inf
    nu = scipy.linalg.eigvals(-Kb, Ka)
    nu = nu[np.isfinite(nu)]
    scale = np.max(np.abs(nu)) if nu.size else 0.0
    real = nu[np.abs(nu.imag) <= 1e-9 * scale].real if scale > 0 else np.array([])
    positive = real[real > 0.0]
    if not positive.size:
        return math.inf
    return float(1.0 / math.sqrt(np.max(positive)))


def instability_onset(model, parameter, low, high, samples=41, kind="any", count=None, rtol=1e-10):
    """The lowest value of a parameter at which the model turns unstable.

    Parameters
    ----------
    model : ParametricSystem
        The model; other parameters stay at their values.
    parameter : str
        An affine parameter (``speed``, ``tension``, ``load.K.value``...).
    low, high : float
        The interval searched [SI units of the parameter].
    samples : int
        Points of the grid that brackets the first instability (so that a
        stable window between two unstable ranges is not jumped over).
    kind : {"any", "flutter", "divergence"}
        Which instability counts.
    count : int, optional
        Modes examined (all by default).
    rtol : float
        Relative width of the final bisection bracket, in ``[1e-15, 0.1]`` (below, the bracket's ends would be
        neighbouring doubles before it is reached).

    Returns
    -------
    onset : float or None
        The first unstable value (the upper end of the final bracket), ``low``
        if already unstable there, None if stable over the whole interval.
    found : str or None
        ``"flutter"`` or ``"divergence"``: what happens at the onset.
    """
    check_model(model)
    wanted = {"any": (DIVERGENCE, FLUTTER), "flutter": (FLUTTER,), "divergence": (DIVERGENCE,)}
    if kind not in wanted:
        raise StudyError(f"kind = {kind!r}: use 'any', 'flutter' or 'divergence'")
    try:
        low, high = float(low), float(high)
    except (TypeError, ValueError):
        raise StudyError(f"instability_onset: the interval [{low!r}, {high!r}] of {parameter}: expected two numbers")\
            from None
    if not (math.isfinite(low) and math.isfinite(high) and high > low):
        raise StudyError(f"instability_onset: the interval [{low!r}, {high!r}] of {parameter}: expected finite "
                         "ends, low < high")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 2 <= samples <= MAX_COUNT:
        raise StudyError(f"instability_onset: samples = {samples!r}: expected an integer >= 2 (at most {MAX_COUNT})")
    rtol = check_bisection_tolerance("rtol", rtol)

    def unstable(value):   # the eigenvalues alone (no mode shapes): about three times faster
        modes = eigenmodes(model.at(**{parameter: value}), count, with_vectors=False)
        return np.isin(modes.stability, wanted[kind]).any()

    grid = np.linspace(low, high, samples)
    hits = [i for i, value in enumerate(grid) if unstable(value)]
    divergence = None
    if kind != "flutter" and model.parameter_key(parameter) == "speed":
        # a divergence window narrower than the grid would be jumped over: the
        # stiffness's singular speed bounds the onset
        c = critical_speed(model)
        if low < c <= high and (not hits or c < grid[hits[0]]):
            divergence = c
    if divergence is not None and (not hits or divergence <= grid[max(hits[0] - 1, 0)]):
        return float(divergence), STABILITY_NAMES[DIVERGENCE]
    if not hits:
        return None, None
    first = hits[0]
    if first == 0:
        lo = hi = float(grid[0])
    else:
        lo, hi = float(grid[first - 1]), float(grid[first])
    while hi - lo > rtol * max(abs(hi), abs(lo), 1e-300):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    if hi - low <= 1e-6 * (high - low):
        warn(f"{parameter}: unstable from (nearly) the lower end {low:g} of the range; an undamped "
             "gyroscopic system under a circulatory load flutters at any load, so add damping "
             "or widen the range", SawbladeWarning, stacklevel=2)
    # judge the kind just past the onset, where the growing eigenvalue has left the double root
    probe = model.modes(count, **{parameter: hi + rtol * max(abs(hi), 1.0) * 100}).eigenvalues
    growing = probe[probe.real > 0]
    fastest = growing[np.argmax(growing.real)] if growing.size else probe[np.argmax(probe.real)]
    is_flutter = abs(fastest.imag) > 1e-6 * abs(fastest)
    return hi, STABILITY_NAMES[FLUTTER if is_flutter else DIVERGENCE]
