"""Stability of a matrix polynomial certified over a continuous interval (guardian maps).

A state matrix polynomial in one parameter, ``A(p) = A_0 + p A_1 + p^2 A_2``,
changes its number of right-half-plane eigenvalues only where an eigenvalue
lies on the imaginary axis (MODEL.md section 7). Those values are the real
roots of two polynomial eigenvalue problems in ``p``:

    det A(p) = 0                           a real eigenvalue through 0 (divergence)
    det (A(p) (x) I + I (x) A(p)) = 0      a pair +-i w (flutter; also 0)

The first is solved by QZ on a companion pencil of order ``d n``. The second,
of order ``d n^2``, is never formed: ``A(s) X + X A(s)^T = Y`` is solved
entry by entry in the real modal coordinates of ``A(s)`` (or, where its
eigenvectors are ill conditioned, by Bartels-Stewart on its real Schur form),
one decomposition per shift ``s``, and shift-invert Arnoldi finds the roots
nearest each shift until the discs in which every root was found cover the
interval. Real candidates are checked
and refined on the eigenvalues of ``A(p)``; eigenvalue counts between the
crossings give the stable sub-intervals, and the counts just either side of
a crossing (inside the interval) its direction (against the rounding band, or where a crossing is
too slow for it, each eigenvalue's own first-order error bound).
:func:`certify_polynomial` takes the coefficients alone (numpy, scipy,
:mod:`sawblade.errors`, the Lyapunov solvers of :mod:`sawblade.lti.norms`);
:mod:`sawblade.closedloop.certify` builds them for a
:class:`~sawblade.model.ParametricSystem`'s loop.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from ..errors import NumericalError, StudyError
from ..lti.norms import ModalLyapunov, schur_lyapunov

__all__ = ["Crossing", "StabilityCertificate", "certify_polynomial", "recentre", "ROUNDING"]

#: Relative rounding band of an eigenvalue's real part (times ``|lambda|``), as :data:`sawblade.limits.ROUNDING`.
ROUNDING = 1e-9
_EPS = np.finfo(float).eps
#: Candidates: polynomial-eigenvalue roots with ``|Im t|`` below this (``t``: the parameter mapped onto [-1, 1]).
CANDIDATE_BAND = 1e-3
#: Up to this order ``d r n`` (``r`` of the ``n`` rows of ``A(t)`` vary) the flutter operator is applied to a basis.
DENSE_ORDER = 400
_FIRST_ARNOLDI, _MAX_ARNOLDI = 16, 96     # roots asked of one Arnoldi run: at first, at most
_LEAD = 0.8                  # the next shift this many last radii right of the covered part
_SMALL_DISC = 0.1            # a disc radius [t] below which the roots asked per shift double
_ARNOLDI_TOL = 1e-8          # ARPACK's relative residual (the roots are refined on A(p) afterwards)
_PROBE_POINTS = (-0.7306, 0.1932, 0.8571)   # where "singular for every p" is tested
_SIDE_CAP = 1e-4             # largest offset [t] at which the counts either side of a crossing are taken
#: The flutter operator's modal coordinates: largest condition number of the eigenvector transform, and largest
#: relative backward error of its test Lyapunov solve (else the Schur coordinates)
MODAL_CONDITION, MODAL_BACKWARD = 1e6, 1e-11


@dataclass(frozen=True)
class Crossing:
    """One value at which an eigenvalue lies on the imaginary axis.

    Attributes
    ----------
    value : float
        The parameter value [SI units of the parameter].
    frequency_rad_s : float
        ``|Im lambda|`` there [rad/s]; 0 for divergence.
    kind : str
        ``"divergence"`` (a real eigenvalue through 0) or ``"flutter"`` (a pair ``+-i w``).
    direction : str
        ``"destabilising"`` or ``"stabilising"`` as the parameter increases;
        ``"tangent"`` for an eigenvalue that touches the axis without crossing.
    eigenvalues : int
        Eigenvalues that change half-plane there (signed: + destabilising).
    """

    value: float
    frequency_rad_s: float
    kind: str
    direction: str
    eigenvalues: int = 0

    def to_dict(self):
        """``{"value", "frequency_rad_s", "kind", "direction"}`` (CONFIG.md)."""
        return {"value": self.value, "frequency_rad_s": self.frequency_rad_s, "kind": self.kind,
                "direction": self.direction}


@dataclass(frozen=True)
class StabilityCertificate:
    """Where ``A(p)`` is Hurwitz on a closed interval, decided between the samples.

    Attributes
    ----------
    parameter : str
        The parameter's name.
    interval : tuple of float
        ``(a, b)`` [SI units].
    stable : bool
        True when every eigenvalue has ``Re lambda < 0`` at every value of the
        closed interval (no crossing and no tangency in it, stable at ``a``).
    stable_intervals : list of tuple
        Closed sub-intervals ``(lo, hi)`` with every eigenvalue in the open
        left half-plane inside them; an end that is a crossing or a tangency
        is itself marginal (an eigenvalue on the axis).
    crossings : tuple of Crossing
        Ordered axis crossings in ``[a, b]``.
    tangencies : tuple of Crossing
        Values where an eigenvalue touches the axis (within rounding) without
        crossing; they split the stable intervals.
    degree : int
        Degree of ``A(p)`` used (trailing coefficients at rounding level dropped).
    shifts, solves, evaluations : int
        Arnoldi shifts, Sylvester solves, LAPACK eigenvalue evaluations of ``A(p)``.
    candidates, rejected : int
        Near-real roots examined, and those rejected (off the axis, e.g. ``+-r`` real pairs).
    seconds : float
        Wall time [s].
    discs : tuple of (float, float)
        ``(shift, radius)`` of each Arnoldi disc in the normalised parameter
        ``t = (p - (a + b) / 2) / ((b - a) / 2)``; empty for small problems
        (every root found at once).

    Notes
    -----
    What is guaranteed, up to rounding: every value in ``[a, b]`` at which an
    eigenvalue of ``A(p)`` crosses the imaginary axis is reported, with
    ``|Re lambda| <= 1e-9 |lambda| + 1e3 eps max |lambda|`` there (the band
    of :data:`ROUNDING`); the values are refined by Newton's method on
    ``Re lambda(p)`` to about ``eps`` times the eigenvalue's condition over
    its speed across the axis (1e-8 relative or better unless the crossing
    is nearly tangent); and the count of unstable eigenvalues (LAPACK) in
    the middle of every sub-interval, at ``a`` and ``b``, must equal the
    counts just either side of the neighbouring crossings (at most 1e-4 of
    the half interval away, never beyond ``a`` or ``b``; judged against that band or, where it cannot
    tell, each eigenvalue's own first-order error bound). "Up to rounding"
    means: the polynomial eigenvalue problems are solved by backward-stable
    methods (QZ; Lyapunov solves with a backward error at rounding level,
    checked on each shift's modal form, ARPACK residuals below 1e-8), so a
    root moves by about its condition number times the backward error; a
    real root whose computed imaginary part exceeds :data:`CANDIDATE_BAND`
    (of the half interval) would not be examined. A crossing is "divergence"
    when ``|Im lambda| <= 1e-8`` times the spectral radius.

    Not guaranteed: crossings closer together than the rounding resolution
    (they may merge, reported with the net count); an eigenvalue whose real
    part stays within the rounding band of the axis without crossing (it is
    a tangency here); Krylov methods can in principle miss a root whose
    eigenvector is deficient in the random start vector (the count checks
    catch missed crossings whose count changes do not cancel, not a missed
    pair that leaves and re-enters); and nothing about the model itself
    (Ritz truncation, parameters held fixed).
    """

    parameter: str
    interval: tuple
    stable: bool
    stable_intervals: list
    crossings: tuple
    tangencies: tuple = ()
    degree: int = 0
    shifts: int = 0
    solves: int = 0
    evaluations: int = 0
    candidates: int = 0
    rejected: int = 0
    seconds: float = 0.0
    discs: tuple = ()

    def to_dict(self):
        """The JSON shape of CONFIG.md ("The operating envelope")."""
        return {"parameter": self.parameter, "interval": [float(x) for x in self.interval],
                "stable": bool(self.stable),
                "stable_intervals": [[float(lo), float(hi)] for lo, hi in self.stable_intervals],
                "crossings": [c.to_dict() for c in self.crossings]}

    def restricted(self, interval):
        """The certificate of a sub-interval ``(lo, hi)`` of :attr:`interval`, read off this one.

        Every crossing and tangency of ``[lo, hi]`` is one of ``[a, b]``, so the
        crossings, tangencies and stable intervals inside ``[lo, hi]`` are those
        of this certificate there: the same statement as certifying ``[lo, hi]``
        anew (whose crossings would agree to their refinement, ~1e-12
        relative), without its Arnoldi runs. The work counts and discs stay
        those of ``[a, b]``.

        Raises
        ------
        StudyError
            When ``(lo, hi)`` is not inside :attr:`interval`.
        """
        lo, hi = (float(x) for x in interval)
        a, b = self.interval
        if not a <= lo < hi <= b:
            raise StudyError(f"interval = ({lo:g}, {hi:g}): not a sub-interval of the certified ({a:g}, {b:g})")
        inside = [c for c in self.crossings if lo <= c.value <= hi]
        touching = [c for c in self.tangencies if lo <= c.value <= hi]
        stable_intervals = [(max(x, lo), min(y, hi)) for x, y in self.stable_intervals if max(x, lo) < min(y, hi)]
        stable = not inside and not touching and stable_intervals == [(lo, hi)]
        return dataclasses.replace(self, interval=(lo, hi), stable=stable, stable_intervals=stable_intervals,
                                   crossings=tuple(inside), tangencies=tuple(touching))

    def diagnostics(self):
        """Work done and tangencies, for reports and benchmarks."""
        return {"degree": self.degree, "shifts": self.shifts, "solves": self.solves,
                "evaluations": self.evaluations, "candidates": self.candidates, "rejected": self.rejected,
                "seconds": self.seconds, "tangencies": [c.to_dict() for c in self.tangencies]}


# ----------------------------------------------------------------------------------------------
# Matrix polynomials on the normalised parameter t in [-1, 1], p = mid + half t


def _value(B, t):
    return sum(t**k * Bk for k, Bk in enumerate(B))


def _derivative(B, t):
    return sum((k * t ** (k - 1) * B[k] for k in range(1, len(B))), np.zeros_like(B[0]))


def recentre(coefficients, mid, half):
    """Coefficients of ``A(mid + half t)`` in ``t`` (binomial expansion).

    Parameters
    ----------
    coefficients : sequence of ndarray
        ``A_0, ..., A_d`` of ``A(p) = sum_k p^k A_k``.
    mid, half : float
        The substitution ``p = mid + half t``.

    Returns
    -------
    list of ndarray
        ``B_0, ..., B_d`` with ``A(mid + half t) = sum_j t^j B_j``.
    """
    d = len(coefficients) - 1
    return [half**j * sum(math.comb(k, j) * mid ** (k - j) * coefficients[k] for k in range(j, d + 1))
            for j in range(d + 1)]


def _prepare(B):
    """Drop trailing coefficients at rounding level and balance all by one diagonal similarity."""
    B = [np.array(Bk, dtype=float) for Bk in B]
    size = max(np.linalg.norm(Bk, 1) for Bk in B)
    while len(B) > 1 and np.linalg.norm(B[-1], 1) <= 1e-13 * size:
        B.pop()
    _, (scale, _) = scipy.linalg.matrix_balance(sum(np.abs(Bk) for Bk in B), permute=False, separate=True)
    return [Bk * scale[None, :] / scale[:, None] for Bk in B]


def _band(lam):
    """The rounding band of each eigenvalue's real part [1/s] (as sawblade.limits' stability test)."""
    size = np.abs(lam)
    return ROUNDING * size + 1e3 * _EPS * (float(np.max(size)) if size.size else 0.0)


class _Counter:
    """Eigenvalues of ``A(t)`` by LAPACK, counted, each ``t`` once (the probes, sides and refinements share them)."""

    def __init__(self, B):
        self.B, self.evaluations, self._seen, self._bounded = B, 0, {}, {}
        self.radius = float(np.max(np.abs(self.eigenvalues(0.0))))     # spectral radius, a scale for the bands

    def eigenvalues(self, t):
        t = float(t)
        if t not in self._seen:
            self.evaluations += 1
            self._seen[t] = np.linalg.eigvals(_value(self.B, t))
        return self._seen[t]

    def unstable(self, t, conditioned=False):
        """Number of eigenvalues right of the axis, or None when one lies in its band (:func:`_band`, or
        with ``conditioned`` those of :meth:`conditioned`)."""
        lam, band = self.conditioned(t) if conditioned else (self.eigenvalues(t), None)
        band = _band(lam) if band is None else band
        strict, loose = int(np.sum(lam.real > band)), int(np.sum(lam.real > -band))
        return strict if strict == loose else None

    def conditioned(self, t):
        """Eigenvalues of ``A(t)`` and bands: the smaller of :func:`_band` and the own error bound.

        The own bound of eigenvalue ``j``: ``kappa_j = 1 / |y_j^H x_j|``
        (unit eigenvectors) times ``1e3 eps ||A(t)||_F``, for an eigenvalue
        whose disc of that radius meets no other's (see :func:`certify_polynomial`).
        """
        t = float(t)
        if t not in self._bounded:
            self.evaluations += 1
            A = _value(self.B, t)
            lam, left, right = scipy.linalg.eig(A, left=True, right=True)
            with np.errstate(divide="ignore"):
                bound = 1e3 * _EPS * np.linalg.norm(A) / np.abs(np.sum(left.conj() * right, axis=0))
            apart = np.abs(lam[:, None] - lam[None, :]) > bound[:, None] + bound[None, :]
            np.fill_diagonal(apart, True)
            isolated = np.all(apart, axis=1)
            self._bounded[t] = lam, np.where(isolated, np.minimum(bound, _band(lam)), _band(lam))
        return self._bounded[t]


def _refuse_degenerate(B, counter):
    """NumericalError when A(t) or its Kronecker sum is singular at every t (tested at three points)."""
    zero, pairs, floor = True, True, 0.0
    for t in _PROBE_POINTS:
        lam = counter.eigenvalues(t)
        band = _band(lam)
        zero &= bool(np.any(np.abs(lam) <= band))
        floor = max(floor, float(np.min(band)) if band.size else 0.0)
        sums = np.abs(lam[:, None] + lam[None, :])
        pairs &= bool(np.any(sums <= band[:, None] + band[None, :]))
    if zero:
        raise NumericalError("undecidable: A(p) has an eigenvalue within rounding of 0 at every probe point of the "
                             f"interval (|lambda| <= {floor:.3g} 1/s there): an integrator or rigid-body mode that "
                             "stays on the axis (remove it or add a restoring term), or an interval so wide that "
                             "the largest eigenvalues swamp the smallest in double precision (narrow it)")
    if pairs:
        raise NumericalError("undecidable: the spectrum of A(p) is symmetric about the imaginary axis for every p "
                             "(undamped gyroscopic/Hamiltonian, or eigenvalues that stay on the axis), so "
                             "det(A(p) (+) A(p)) = 0 everywhere; add damping")


# ----------------------------------------------------------------------------------------------
# Divergence: det A(t) = 0 by QZ on a companion pencil


def _divergence_roots(B):
    n, d = B[0].shape[0], len(B) - 1
    if d == 0:
        return np.zeros(0, dtype=complex)
    X, Y = -B[0], B[1]
    if d == 2:   # [x; t x], the identity blocks scaled like the rest
        I, Z = max(np.linalg.norm(Bk, 1) for Bk in B) * np.eye(n), np.zeros((n, n))
        X, Y = np.block([[Z, I], [-B[0], -B[1]]]), np.block([[I, Z], [Z, B[2]]])
    alpha, beta = scipy.linalg.eigvals(X, Y, homogeneous_eigvals=True)
    if np.any((np.abs(alpha) <= 1e-12 * np.linalg.norm(X, 1)) & (np.abs(beta) <= 1e-12 * np.linalg.norm(Y, 1))):
        raise NumericalError("undecidable: the divergence pencil det A(p) is singular (A(p) singular for every p)")
    finite = np.abs(beta) > 1e-14 * np.abs(alpha)
    return alpha[finite] / beta[finite]


# ----------------------------------------------------------------------------------------------
# Flutter: det(A(t) (x) I + I (x) A(t)) = 0 by shift-invert Arnoldi with Bartels-Stewart solves


class _ShiftInverted:
    """``(L - s M)^-1 M`` of the companion linearisation of ``K(t) = sum t^k (B_k (+) B_k)``, on the rows that vary.

    Its nonzero eigenvalues are ``1 / (t - s)``, each root once. Only the
    rows ``S`` of ``A(t)`` that depend on ``t`` enter (``r`` of ``n``; the
    velocity rows of a blade): with ``E`` those columns of the identity,
    ``B_k = E G_k`` for ``k >= 1`` and ``B_k (+) B_k`` maps ``X`` to
    ``P(G_k X)``, ``P(Z) = E Z + Z^T E^T``. A root ``t = s + 1/theta`` with
    ``K(t) X = 0`` and ``W = K(s)^-1 P(U)`` then solves

        degree 1:  theta Z = -G_1 W,                    U = Z = G_1 X
        degree 2:  theta [U; V] = [V - G' W; -G_2 W],   U = G' X + (t - s) V, V = G_2 X

    with ``G' = G_1 + 2 s G_2`` (the rows of ``A'(s)``): ``r x n`` blocks
    instead of the ``n (n + 1) / 2`` of symmetric ``X``, and ``X = -(t - s) W``
    symmetric, so the skew solutions (the same roots again) never appear;
    the kernel of ``P`` adds zero eigenvalues only. Everything is in one set
    of coordinates ``A(s) = Z L Z^-1`` (the blocks times ``Z`` on the right,
    ``E`` as ``Z^-1 E``): the real modal form of ``A(s)``, where a solve is
    elementwise (:class:`sawblade.lti.norms.ModalLyapunov`; ``modal``), or,
    where its eigenvectors are ill conditioned or its test solve misses,
    the real Schur form, where a solve is one triangular Lyapunov equation
    (:func:`sawblade.lti.norms.schur_lyapunov`, blocked). The operator's
    eigenvalues do not depend on the coordinates.
    """

    def __init__(self, B, shift, modal=True):
        self.shift, self.n, self.d = shift, B[0].shape[0], len(B) - 1
        rows = self.varying(B)
        self.r = rows.size
        A = _value(B, shift)
        lyapunov = ModalLyapunov(A, MODAL_CONDITION) if modal else None
        if lyapunov is not None and lyapunov.transform is not None and _solves_accurately(A, lyapunov):
            Z, lam, self.route = lyapunov.transform, lyapunov.eigenvalues, "modal"
            lam = np.concatenate([lam, lam[lam.imag > 0].conj()])                          # each pair's both members
            self.E = np.ascontiguousarray(np.linalg.solve(Z, np.eye(self.n)[:, rows]))     # Z^-1 E, n x r
            self._lyapunov = lyapunov.solve_modal
        else:
            T, Z = scipy.linalg.schur(A, output="real")
            lam, self.route = np.linalg.eigvals(T), "schur"
            self.E = np.ascontiguousarray(Z[rows].T)                                      # Z^T E, n x r
            self._lyapunov = lambda R: schur_lyapunov(T, R)
        G = [Bk[rows] @ Z for Bk in B[1:]]
        self.G = G[0] if self.d == 1 else np.vstack([G[0] + 2.0 * shift * G[1], G[1]])
        self.separation = float(np.min(np.abs(lam[:, None] + lam[None, :])) / max(np.max(np.abs(lam)), 1e-300))
        self.block = self.r * self.n
        self.size = self.d * self.block
        self.solves = 0

    @staticmethod
    def varying(B):
        """The rows ``S`` of ``A(t)`` that depend on ``t`` (a nonzero entry in some ``B_k``, ``k >= 1``)."""
        return np.flatnonzero(np.any([np.any(Bk != 0.0, axis=1) for Bk in B[1:]], axis=0))

    def _solve(self, U):
        """``G W`` (both blocks' ``G``) with ``A(s) W + W A(s)^T = P(U)``, in the operator's coordinates."""
        self.solves += 1
        Y = self.E @ U.reshape(self.r, self.n)
        return self.G @ self._lyapunov(Y + Y.T)

    def matvec(self, v):
        if self.d == 1:
            return -self._solve(v).ravel()
        GW, m = self._solve(v[:self.block]), self.block
        out = np.empty(self.size)
        out[:m] = v[m:] - GW[:self.r].ravel()
        out[m:] = -GW[self.r:].ravel()
        return out


def _solves_accurately(A, lyapunov):
    """Whether the modal route's backward error on one random symmetric right-hand side is at rounding level."""
    Q = np.random.default_rng(5).standard_normal(A.shape)
    Q += Q.T
    X = lyapunov.solve(Q)
    residual = np.linalg.norm(A @ X + X @ A.T - Q)
    return bool(residual <= MODAL_BACKWARD * np.linalg.norm(A) * np.linalg.norm(X))


def _operator(B, shift):
    """A shift-inverted operator at ``shift``, moved slightly where ``A(s) (+) A(s)`` is near singular."""
    for attempt in range(6):
        op = _ShiftInverted(B, shift)
        if op.separation > 1e-10:
            return op
        shift -= 1e-6 * 4.0**attempt
    raise NumericalError(f"A(t) (+) A(t) is singular near t = {shift:.6g} however the shift is moved")


def _reached(discs, covered):
    """How far right of ``covered`` the discs ``(shift, radius)`` cover the real axis without a gap."""
    moved = True
    while moved:
        moved = False
        for shift, radius in discs:
            if shift - radius <= covered < shift + radius:
                covered, moved = shift + radius, True
    return covered


def _flutter_roots(B, stats):
    """Roots ``t`` of the Kronecker-sum problem in discs that cover [-1, 1] (see the module notes)."""
    n, d = B[0].shape[0], len(B) - 1
    if d == 0:
        return np.zeros(0, dtype=complex)
    order = d * _ShiftInverted.varying(B).size * n
    if order <= DENSE_ORDER:
        # small: the Krylov space would be the whole space; apply the operator to a basis
        op = _operator(B, 0.1234567)
        M = np.column_stack([op.matvec(e) for e in np.eye(order)])
        stats["shifts"] += 1
        stats["solves"] += op.solves
        theta = np.linalg.eigvals(M)
        theta = theta[np.abs(theta) > 1e-12 * max(np.max(np.abs(theta)), 1e-300)]
        return op.shift + 1.0 / theta
    # the centre first: where the roots are sparse one disc covers [-1, 1]; else discs from -1 on, each
    # placed to reach back to the covered part if its radius is as the last one's (at it, after a gap)
    roots, covered, shift, k, rng = [], -1.0, 0.0, _FIRST_ARNOLDI, np.random.default_rng(20250101)
    aimed = False                                    # placed right of the covered part, to reach back to it
    while covered <= 1.0:
        op = _operator(B, shift)
        v0 = rng.standard_normal(order)
        linear = scipy.sparse.linalg.LinearOperator((order, order), matvec=op.matvec, dtype=float)
        try:
            basis = (6 if not stats["discs"] else 3) * k   # the centre's disc must reach +-1: a richer space
            theta = scipy.sparse.linalg.eigs(linear, k=k, which="LM", v0=v0, ncv=min(order - 1, basis),
                                             tol=_ARNOLDI_TOL, maxiter=50 * order, return_eigenvectors=False)
        except scipy.sparse.linalg.ArpackNoConvergence:
            raise NumericalError(f"undecided: Arnoldi did not converge at shift t = {op.shift:.6g} "
                                 f"({k} roots asked)") from None
        stats["shifts"] += 1
        stats["solves"] += op.solves
        t = op.shift + 1.0 / theta
        roots.append(t)
        # every root with |t - s| < radius is among these k (less the Ritz values' own tolerance)
        radius = float(np.max(np.abs(t - op.shift))) * (1.0 - 100.0 * _ARNOLDI_TOL)
        stats["discs"].append((op.shift, radius))
        reached = _reached(stats["discs"], covered)
        stuck = not aimed and shift <= covered and reached <= covered
        if stuck or radius < _SMALL_DISC:
            if k >= _MAX_ARNOLDI and stuck:
                raise NumericalError(f"undecided: the roots near t = {covered:.6g} are too dense to cover "
                                     f"with {k} per shift")
            k = min(2 * k, _MAX_ARNOLDI)
        retry = aimed and reached <= covered         # it fell short: the next one at the covered part's end
        covered = reached
        shift, aimed = (covered, False) if retry else (min(covered + _LEAD * radius, 1.0), True)
    return np.concatenate(roots)


# ----------------------------------------------------------------------------------------------
# Verification on A(t) itself


def _eigentriple(B, t, mu):
    """Eigenvalue of ``A(t)`` nearest ``mu`` with ``d lambda / dt`` (inverse iteration, two-sided)."""
    A = _value(B, t)
    n = A.shape[0]
    shift = mu + 1e-12 * (1.0 + abs(mu)) * (1 + 1j)
    lu = scipy.linalg.lu_factor(A - shift * np.eye(n), check_finite=False)
    x = y = np.full(n, 1.0 + 0.5j)              # both rebound, never changed in place
    for _ in range(3):
        x = scipy.linalg.lu_solve(lu, x, check_finite=False)
        y = scipy.linalg.lu_solve(lu, y, trans=2, check_finite=False)
        x, y = x / np.linalg.norm(x), y / np.linalg.norm(y)
    yx = np.vdot(y, x)
    lam = np.vdot(y, A @ x) / yx
    if not np.isfinite(lam) or np.linalg.norm(A @ x - lam * x) > 1e-8 * np.linalg.norm(A, 1):
        # inverse iteration did not settle (a cluster): full decomposition
        w, vl, vr = scipy.linalg.eig(A, left=True, right=True)
        j = int(np.argmin(np.abs(w - mu)))
        x, y, lam = vr[:, j], vl[:, j], w[j]
        yx = np.vdot(y, x)
    return complex(lam), complex(np.vdot(y, _derivative(B, t) @ x) / yx)


def _refine(B, counter, t0):
    """Newton on ``Re lambda(t)`` from a candidate: ``(t, lambda, d Re lambda / dt)`` on the axis, or None."""
    lam = counter.eigenvalues(t0)
    upper = lam[lam.imag >= 0.0]
    floor = 1e3 * _EPS * float(np.max(np.abs(lam)))
    mu = upper[int(np.argmin(np.abs(upper.real)))]
    t, best, converged = t0, (math.inf, t0, mu, 0.0), False
    for _ in range(13):
        lam_t, slope = _eigentriple(B, t, mu)
        best = min(best, (abs(lam_t.real), t, lam_t, slope.real), key=lambda b: b[0])
        step = -lam_t.real / slope.real if slope.real else math.inf
        if converged or abs(step) > 0.05:          # done, or heading off (no real root nearby)
            break
        t, mu, converged = t + step, lam_t + step * slope, abs(step) <= 1e-12
    value, t_best, lam_best, slope = best
    if value > ROUNDING * abs(lam_best) + floor:      # not on the axis within rounding: a spurious root
        return None
    if not -1.0 - 1e-10 <= t_best <= 1.0 + 1e-10:
        return None
    return min(max(t_best, -1.0), 1.0), lam_best, slope


def _side_counts(counter, t, lam, slope, limit, clip=True):
    """Unstable counts at ``t -+ delta`` from the first delta (x4 steps) at which both are unambiguous.

    The first delta moves the crossing eigenvalue eight rounding bands off
    the axis (:func:`_band`); where none up to ``limit`` decides, again with
    the bands of :meth:`_Counter.conditioned` (eight of the eigenvalue's own).
    With ``clip``, none beyond -1 or 1 for ``t`` in (-1, 1) (at the end instead). Returns
    ``(left, right, delta)``, or ``(None, None, tried)``: what was tried.
    """
    inside = (lambda x: min(max(x, -1.0), 1.0)) if clip and abs(t) < 1.0 else (lambda x: x)
    def own_bound():                 # the crossing eigenvalue's own band at t (only where the uniform one fails)
        lam_t, band_t = counter.conditioned(t)
        return float(band_t[int(np.argmin(np.abs(lam_t - lam)))])
    tried = []
    for bound, count in ((lambda: ROUNDING * abs(lam) + 1e3 * _EPS * counter.radius, counter.unstable),
                         (own_bound, lambda at: counter.unstable(at, conditioned=True))):
        band = bound()
        delta = min(max(8.0 * band / max(abs(slope), 1e-300), 1e-10), limit)
        while delta <= limit:
            left, right = count(inside(t - delta)), count(inside(t + delta))
            if left is not None and right is not None:
                return left, right, delta
            tried.append((delta, band))
            delta *= 4.0
    offsets = ", ".join(f"{d:.3g} (band {b:.3g} 1/s)" for d, b in tried)
    return None, None, (f"offsets tried [t] {offsets}, where the eigenvalue moves by about "
                        f"|d Re lambda / dt| = {abs(slope):.3g} 1/s per unit t")


# ----------------------------------------------------------------------------------------------
# The certificate


def certify_polynomial(coefficients, interval, parameter="p"):
    """Certify where ``A(p) = sum_k p^k A_k`` is Hurwitz on a closed interval.

    Parameters
    ----------
    coefficients : sequence of ndarray
        ``A_0, A_1[, A_2]``, real n x n [1/s per unit of ``p^k``].
    interval : tuple of float
        ``(a, b)`` with ``a < b`` [units of ``p``].
    parameter : str
        The parameter's name, for the result.

    Returns
    -------
    StabilityCertificate
        Its notes say what is guaranteed.

    Raises
    ------
    NumericalError
        When the method cannot decide (it never answers then): ``A(p)`` or
        ``A(p) (+) A(p)`` singular for every ``p`` (an undamped gyroscopic
        or Hamiltonian system, an eigenvalue that stays on the axis), an
        eigenvalue on the axis within rounding where no crossing was found,
        a crossing whose direction neither the rounding band nor the
        eigenvalues' own error bounds tell (the message names the offsets
        and bands tried), eigenvalue counts that disagree with the crossings
        (a crossing missed), or Arnoldi not converging.
    StudyError
        For an empty interval or a degree above 2.

    Notes
    -----
    The parameter is mapped onto ``t in [-1, 1]`` and the coefficients are
    balanced by one diagonal similarity (the same for all ``t``). Divergence
    roots come from QZ on the companion pencil, flutter roots from
    shift-invert Arnoldi on the Kronecker-sum problem (MODEL.md section 7;
    Saydy, Tits and Abed 1990; Elman, Meerbergen, Spence and Wu 2012).
    The first shift is the centre ``t = 0`` (where the roots are sparse its
    disc covers the whole interval; its Arnoldi basis holds ``6 k`` vectors,
    the others' ``3 k``); each Arnoldi run of ``k`` roots certifies
    the disc up to its farthest root, and the next shifts run from ``t = -1``
    rightwards: each 0.8 of the last radius right of the part the discs cover
    without a gap (so that a disc as large as the last reaches back to it;
    one that falls short is followed by a shift at the covered part's end),
    with ``k`` doubling where the discs stay small. The operator acts on the rows of
    ``A(t)`` that depend on ``t`` only (``r x n`` blocks, ``r`` of ``n`` rows). A candidate (near-real
    root in the interval) is kept when Newton's method on the real part of
    the eigenvalue nearest the axis, with ``d lambda / dt = y^H A'(t) x /
    y^H x``, converges to a point where that real part is within the
    rounding band; the counts of unstable eigenvalues either side give its
    direction and multiplicity (0: a tangency). Each sub-interval's count in
    its middle (and at ``a``, ``b``) must equal the counts beside its ends.

    The counts either side are taken at offsets growing x4 (at most 1e-4 and
    0.4 of the gap to the next crossing) from the one that moves the crossing
    eigenvalue eight bands off the axis. The uniform band ``1e-9 |lambda|``
    is wide for a high-frequency pair (at 1.2e4 rad/s moving 0.12 1/s per
    unit ``t``: 1.2e-5 1/s at the largest offset, its band 1.25e-5); where it
    decides no offset, each eigenvalue's own error bound is used instead:
    LAPACK's eigenvalues are exact for ``A + E``, ``||E||_F`` a modest
    multiple of ``eps ||A||_F`` (1e3 allowed, as in the band's floor), and a
    simple eigenvalue moves by at most ``kappa ||E||`` to first order
    (``kappa = 1 / |y^H x|``, unit eigenvectors), so a real part beyond
    ``kappa 1e3 eps ||A||_F`` has its computed sign (2e-7 1/s for that pair).
    Only for eigenvalues whose discs of that radius are disjoint (a cluster
    keeps the uniform band), never wider than the uniform band; a crossing
    neither decides is refused. No side count is taken beyond ``a`` or ``b`` (a crossing
    there, not searched for, would change it): nearer an end than the offset, at the end; where the
    end is within rounding of the axis too, as at the end (the direction from beyond it), the sliver unjudged.
    """
    start = time.perf_counter()
    a, b = (float(x) for x in interval)
    if not (math.isfinite(a) and math.isfinite(b) and a < b):
        raise StudyError(f"interval = ({a:g}, {b:g}): need a < b, both finite")
    coefficients = [np.asarray(Ak, dtype=float) for Ak in coefficients]
    if not 1 <= len(coefficients) <= 3:
        raise StudyError(f"coefficients: degree {len(coefficients) - 1} in {parameter}; 0 to 2 are supported")
    n = coefficients[0].shape[0]
    if any(Ak.shape != (n, n) or not np.all(np.isfinite(Ak)) for Ak in coefficients):
        raise StudyError("coefficients: need finite square matrices of one size")
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    B = _prepare(recentre(coefficients, mid, half))
    counter = _Counter(B)
    stats = {"shifts": 0, "solves": 0, "discs": []}

    def value(t):                                    # back to p, ends exact
        return a if t <= -1.0 else b if t >= 1.0 else mid + half * t
    if len(B) > 1:
        _refuse_degenerate(B, counter)
    roots = np.concatenate([_divergence_roots(B), _flutter_roots(B, stats)])
    near = roots[(np.abs(roots.imag) <= CANDIDATE_BAND) & (np.abs(roots.real) <= 1.0 + 1e-6)]
    near = np.unique(np.round(near.real, 12))
    points, rejected = [], 0                         # (t, lambda, slope) on the axis
    for t0 in near:
        if any(abs(t0 - p[0]) <= 1e-9 for p in points):
            continue
        found = _refine(B, counter, float(np.clip(t0, -1.0, 1.0)))
        rejected += found is None
        if found is not None and not any(abs(found[0] - p[0]) <= 1e-9 for p in points):
            points.append(found)
    points.sort(key=lambda p: p[0])

    # direction and multiplicity of each point from the counts just either side
    crossings, tangencies, changes, offsets, unjudged = [], [], [], [], set()
    for i, (t, lam, slope) in enumerate(points):
        gaps = [abs(t - points[j][0]) for j in (i - 1, i + 1) if 0 <= j < len(points)]
        limit = min([_SIDE_CAP] + [0.4 * g for g in gaps])
        left, right, delta = _side_counts(counter, t, lam, slope, limit)
        if left is None and 1.0 - abs(t) < limit:     # the end within rounding too: the sliver is not judged
            left, right, delta = _side_counts(counter, t, lam, slope, limit, clip=False)
            unjudged.add(i if t < 0.0 else i + 1)
        if left is None:
            raise NumericalError(f"undecided: at {parameter} = {value(t):.10g} the eigenvalue {lam:.6g} leaves the "
                                 "axis within rounding on both sides (its own error bound too, or an eigenvalue "
                                 f"near the axis is not isolated); the direction cannot be told ({delta})")
        change = right - left
        divergence = abs(lam.imag) <= 1e-8 * counter.radius
        kind = "divergence" if divergence else "flutter"
        direction = "destabilising" if change > 0 else "stabilising" if change < 0 else "tangent"
        item = Crossing(value(t), 0.0 if divergence else abs(lam.imag), kind, direction, change)
        (crossings if change else tangencies).append(item)
        changes.append((left, right))
        offsets.append(delta)

    # every sub-interval: the count in its middle (and at a or b) must match those next to its crossings
    edges = [-1.0] + [p[0] for p in points] + [1.0]
    offsets = [0.0] + offsets + [0.0]
    stable_intervals = []
    for i in range(len(edges) - 1):
        lo, hi = edges[i], edges[i + 1]
        if hi - lo <= 1e-12 or i in unjudged:
            continue
        probes = []
        if hi - lo > 2.0 * (offsets[i] + offsets[i + 1]):      # wider than the side offsets: look inside
            probes.append(0.5 * (lo + hi))
            probes += [e for e, at_end in ((lo, i == 0), (hi, i == len(points))) if at_end]
        counts = {counter.unstable(t) for t in probes}
        if i > 0:
            counts.add(changes[i - 1][1])
        if i < len(points):
            counts.add(changes[i][0])
        if None in counts or len(counts) != 1:
            raise NumericalError(f"undecided: eigenvalue counts in {parameter} = [{value(lo):.10g}, "
                                 f"{value(hi):.10g}] disagree with the crossings found ({sorted(counts, key=str)}):"
                                 " a crossing was missed or an eigenvalue stays on the axis")
        if counts == {0}:
            stable_intervals.append((value(lo), value(hi)))
    stable = not points and stable_intervals == [(a, b)]
    return StabilityCertificate(parameter, (a, b), stable, stable_intervals, tuple(crossings), tuple(tangencies),
                                len(B) - 1, stats["shifts"], stats["solves"], counter.evaluations, len(near),
                                rejected, time.perf_counter() - start, tuple(stats["discs"]))
