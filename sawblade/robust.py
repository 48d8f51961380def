"""Robustness measures: the nu-gap, the generalised stability margin, H-infinity norms.

Every function takes python-control systems (``StateSpace`` or
``TransferFunction``, continuous time, SISO or MIMO) and returns plain floats.

* :func:`hinf_norm` -- the H-infinity norm of a stable system and the
  frequency of its peak: where the eigenvectors are well conditioned, a modal
  sweep refined around its peaks, certified by one Hamiltonian eigenvalue
  test; otherwise (or if that test finds a higher peak) a Hamiltonian
  iteration of the Boyd-Balakrishnan / Bruinsma-Steinbuch kind on a
  state-scaled realization, checked against a frequency sweep and against
  SLICOT's ``AB13DD`` (through ``control.linfnorm``); every value is confirmed
  by evaluating the frequency response where it is attained.
* :func:`stability_margin` -- the generalised stability margin ``b(P, K)``.
* :func:`nugap` -- the Vinnicombe nu-gap ``delta_nu(P1, P2)``.
* :func:`robustly_stable` -- the robust stability test
  ``delta_nu(P0, P) < b(P0, K)``.
* :func:`chordal_distance` -- the pointwise chordal distance behind the nu-gap.
* :func:`gap` -- the gap metric ``delta_g(P1, P2)`` (Georgiou), and
  :func:`directed_gap` -- ``inf_Q ||G1 - G2 Q||_inf`` over stable ``Q`` for the
  normalised graph symbols, by a bisection on a two-block Nehari problem whose
  optimising ``Q`` is built and checked with :func:`hinf_norm`.

Frequencies are in rad/s throughout.

Notes
-----
Three numerical precautions matter on blade models (natural frequencies of
1e2-1e4 rad/s, compliances of order 1e-4 m/N, very light damping):

* the state is scaled by a diagonal similarity (powers of two, so exactly)
  that balances the rows and columns of ``[[A, B], [C, 0]]`` before any
  eigenvalue problem, and the output is scaled so that the gains are of
  order one before the Hamiltonian iteration;
* frequency responses are evaluated from a complex Schur form of ``A``
  (backward stable); :func:`hinf_norm` sweeps a modal sum only where the
  eigenvector matrix has a condition number below 1e6, and confirms the
  values it keeps by LU solves of ``(j omega I - A) X = B``;
* sweeps contain every pole's and zero's frequency, with points a few
  half-bandwidths either side of each lightly damped one, and are refined
  where the swept quantity changes fast and around each local maximum.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.optimize

from .errors import SawbladeWarning

__all__ = ["hinf_norm", "stability_margin", "frequency_model", "loop_sigma", "nugap", "robustly_stable",
           "chordal_distance", "RobustStability", "gap", "directed_gap", "DirectedGap"]

# An eigenvalue lam counts as on the imaginary axis when
#   |Re lam| <= _AXIS_RTOL * |lam| + _AXIS_ATOL * ||A||,
# with ||A|| the 1-norm of the (state-scaled) matrix it came from.
_AXIS_RTOL = 1e-9
_AXIS_ATOL = 1e3 * np.finfo(float).eps
_CHUNK = 512  # frequencies per block in the vectorised frequency response


# ----------------------------------------------------------------------------------------------
# State-space data


def _matrices(sys, name="system"):
    """``(A, B, C, D)`` as float arrays of a continuous-time LTI system (or a static gain)."""
    import control as ct

    if isinstance(sys, ct.LTI):
        dt = sys.dt
        if dt not in (0, None):
            raise ValueError(f"{name} is a discrete-time system (dt = {dt}); only continuous time is supported")
        ss = sys if isinstance(sys, ct.StateSpace) else ct.ss(sys)
        A, B, C, D = (np.array(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
        n = A.shape[0]
        return (A.reshape(n, n), B.reshape(n, ss.ninputs), C.reshape(ss.noutputs, n),
                D.reshape(ss.noutputs, ss.ninputs))
    D = np.atleast_2d(np.asarray(sys, dtype=float))
    if D.ndim != 2:
        raise ValueError(f"{name} must be a python-control system or a gain matrix")
    p, m = D.shape
    return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D


def _balance(A, B, C):
    """Diagonal state scaling (by powers of two) balancing rows and columns of ``[[A, B], [C, 0]]``.

    Returns ``T^-1 A T, T^-1 B, C T``. The scaling is exact in floating point and
    leaves every transfer function and eigenvalue unchanged.
    """
    n = A.shape[0]
    if n == 0:
        return A, B, C
    p, m = C.shape[0], B.shape[1]
    q = max(p, m)
    # LAPACK's GEBAL (no permutations) on [[A, B], [C, 0]] padded square; the state's scales are kept
    M = np.zeros((n + q, n + q))
    M[:n, :n], M[:n, n:n + m], M[n:n + p, :n] = A, B, C
    _, (scale, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    t = scale[:n]
    return A * (t[None, :] / t[:, None]), B / t[:, None], C * t[None, :]


def _axis_band(eigs, scale):
    """Half-width of the band around the imaginary axis in which eigenvalues count as on it."""
    return _AXIS_RTOL * np.abs(eigs) + _AXIS_ATOL * max(scale, np.finfo(float).tiny)


def _norm1(A):
    return float(np.linalg.norm(A, 1)) if A.size else 0.0


def _axis_poles(poles, scale):
    """The poles a frequency can fall on to rounding (see :func:`_laplace_points`)."""
    return poles[np.abs(poles.real) <= 2e-14 * (np.abs(poles) + scale)]


def _laplace_points(w, poles, scale):
    """``j w``, with a frequency that falls exactly on one of ``poles`` (those on the imaginary axis,
    :func:`_axis_poles`) moved by a relative 1e-10: the chordal distance is continuous there, the
    response itself would be infinite."""
    s = 1j * w
    if poles.size:
        gap = np.min(np.abs(s[:, None] - poles[None, :]), axis=1)
        close = gap <= 1e-14 * (np.abs(w) + scale)
        if np.any(close):
            s[close] = 1j * (w[close] * (1 + 1e-10) + 1e-10 * max(scale, 1.0))
    return s


class _Realization:
    """A state-scaled realization with a complex Schur form for frequency responses."""

    def __init__(self, A, B, C, D):
        self.A, self.B, self.C = _balance(A, B, C)
        self.D = np.asarray(D, dtype=float)
        self.n = self.A.shape[0]
        self.p, self.m = self.D.shape
        self.scale = _norm1(self.A)
        if self.n:
            T, Z = scipy.linalg.schur(self.A, output="complex")
            self._T, self._Bt, self._Ct = T, Z.conj().T @ self.B, self.C @ Z
            self._diag = np.diag(T).copy()
            self.poles = self._diag.copy()
            self._on_axis = _axis_poles(self._diag, self.scale)
        else:
            self.poles = np.zeros(0, dtype=complex)

    def response(self, omega):
        """``G(j omega)``, shape ``(len(omega), p, m)``; ``omega = inf`` gives ``D``.

        A frequency that falls exactly on a pole on the imaginary axis is moved by
        a relative 1e-10 (the chordal distance is continuous there).
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.empty((w.size, self.p, self.m), dtype=complex)
        finite = np.isfinite(w)
        out[~finite] = self.D
        if self.n == 0:
            out[finite] = self.D
            return out
        idx = np.flatnonzero(finite)
        T, Bt, Ct, d = self._T, self._Bt, self._Ct, self._diag
        for start in range(0, idx.size, _CHUNK):
            sel = idx[start:start + _CHUNK]
            s = _laplace_points(w[sel], self._on_axis, self.scale)
            N = sel.size
            X = np.empty((self.n, N, self.m), dtype=complex)
            for i in range(self.n - 1, -1, -1):
                rhs = np.broadcast_to(Bt[i], (N, self.m))
                if i < self.n - 1:
                    rhs = rhs + np.tensordot(T[i, i + 1:], X[i + 1:], axes=(0, 0))
                X[i] = rhs / (s - d[i])[:, None]
            out[sel] = np.einsum("pk,knm->npm", Ct, X) + self.D
        return out

    def sigma_max(self, omega):
        """Largest singular value of ``G(j omega)``."""
        return _sigma_max(self.response(omega))


def _sigma_max(G):
    if G.shape[1] == 1 or G.shape[2] == 1:
        return np.sqrt(np.sum(np.abs(G) ** 2, axis=(1, 2)))
    return np.linalg.svd(G, compute_uv=False)[:, 0]


def _is_stable(poles, scale):
    """All poles in the open left half plane, outside the imaginary-axis band."""
    if poles.size == 0:
        return True
    return bool(np.all(poles.real < -_axis_band(poles, scale)))


# ----------------------------------------------------------------------------------------------
# Frequency sweeps


#: half-bandwidths either side of a lightly damped pole at which sweeps sample
_OFFSETS = (-8, -4, -2, -1, -0.5, -0.25, 0.25, 0.5, 1, 2, 4, 8)


def _characteristic_frequencies(eigs, offsets=_OFFSETS):
    """Frequencies at and around a set of poles/zeros: |lam|, |Im lam| and ``offsets`` half-bandwidths."""
    eigs = np.asarray(eigs, dtype=complex).ravel()
    eigs = eigs[np.isfinite(eigs)]
    out = [np.abs(eigs), np.abs(eigs.imag)]
    light = (eigs.imag != 0) & (np.abs(eigs.real) < 0.5 * np.abs(eigs.imag))
    if np.any(light) and len(offsets):
        offsets = np.asarray(offsets, dtype=float)
        out.append((np.abs(eigs[light].imag)[:, None] + np.abs(eigs[light].real)[:, None] * offsets).ravel())
    w = np.concatenate(out) if out else np.zeros(0)
    return w[np.isfinite(w) & (w >= 0)]


def _sweep_grid(eigs, points_per_decade=30, offsets=_OFFSETS):
    """A logarithmic grid over the span of ``eigs`` (two decades either side), plus 0 and the eigs' own
    frequencies with ``offsets`` half-bandwidths either side of the lightly damped ones."""
    eigs = np.asarray(eigs, dtype=complex).ravel()
    eigs = eigs[np.isfinite(eigs)]
    mags = np.abs(eigs)
    mags = mags[mags > 0]
    if mags.size:
        lo, hi = mags.min() / 100.0, mags.max() * 100.0
    else:
        lo, hi = 1e-3, 1e3
    decades = max(math.log10(hi / lo), 1.0)
    grid = np.concatenate([[0.0], np.geomspace(lo, hi, int(points_per_decade * decades) + 1),
                           _characteristic_frequencies(eigs, offsets)])
    return np.unique(grid)


def _maximise(f, grid, jump=0.02, peaks=12, passes=10, zooms=12, prune=1e-2):
    """Supremum over ``omega >= 0`` of ``f`` (vectorised in omega): sweep, refine, polish.

    The sweep is refined (geometric midpoints) wherever neighbouring values
    differ by more than ``jump`` times the largest value (at most ``passes``
    times), then the ``peaks``
    highest local maxima are polished together: each bracket (two grid points
    either side) is sampled at 33 points and narrowed to the best sample's
    neighbours (a factor 16). Brackets whose best sample is then more than
    ``prune`` below the best of all are dropped -- the 33 samples resolve a
    resonance far below that, so no higher peak hides between them -- and the
    rest are narrowed at 129 points a step (a factor 64), up to ``zooms``
    steps or ~1e-12 relative width. Returns ``(value, omega)``.
    """
    w = np.unique(np.asarray(grid, dtype=float))
    v = np.asarray(f(w), dtype=float)
    for _ in range(passes):
        top = max(float(np.max(v)), 1e-300)
        steep = np.abs(np.diff(v)) > jump * top
        if not np.any(steep):
            break
        lo, hi = w[:-1][steep], w[1:][steep]
        new = np.where(lo > 0, np.sqrt(lo * np.maximum(hi, lo)), 0.5 * (lo + hi))
        new = new[(new > lo) & (new < hi)]
        if new.size == 0:
            break
        w = np.concatenate([w, new])
        v = np.concatenate([v, f(new)])
        order = np.argsort(w, kind="stable")
        w, v = w[order], v[order]
    k = np.argmax(v)
    best, wbest = float(v[k]), float(w[k])
    if w.size < 3:
        return best, wbest
    inner = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
    candidates = np.concatenate([inner, [0, w.size - 1]])
    candidates = candidates[np.argsort(-v[candidates], kind="stable")][:peaks]
    # polish every candidate at once: sample its bracket, keep the best sample's neighbours, repeat
    lo = w[np.maximum(candidates - 2, 0)]
    hi = w[np.minimum(candidates + 2, w.size - 1)]
    keep = hi > lo
    lo, hi = lo[keep], hi[keep]
    samples = 33
    for zoom in range(zooms):
        if lo.size == 0:
            break
        local = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, samples)[None, :]
        values = np.asarray(f(local.ravel()), dtype=float).reshape(local.shape)
        j = np.argmax(values, axis=1)
        rows = np.arange(lo.size)
        top = int(np.argmax(values[rows, j]))
        if values[top, j[top]] > best:
            best, wbest = float(values[top, j[top]]), float(local[top, j[top]])
        lo = local[rows, np.maximum(j - 1, 0)]
        hi = local[rows, np.minimum(j + 1, samples - 1)]
        keep = hi - lo > 1e-12 * np.maximum(hi, 1e-300)
        if zoom == 0:
            keep &= values[rows, j] >= (1.0 - prune) * best
            samples = 129
        lo, hi = lo[keep], hi[keep]
    return best, wbest


# ----------------------------------------------------------------------------------------------
# H-infinity norm


def _imaginary_crossings(A, B, C, D, gamma):
    """Frequencies ``omega >= 0`` at which ``gamma`` is a singular value of ``G(j omega)``.

    They are the imaginary-axis eigenvalues ``j omega`` of the Hamiltonian (``gamma``
    above the largest singular value of ``D``)

        H = [[A - B R^-1 D^T C,    -gamma B R^-1 B^T      ],
             [gamma C^T S^-1 C,    -A^T + C^T D R^-1 B^T  ]],
        R = D^T D - gamma^2 I,  S = D D^T - gamma^2 I.
    """
    m, p = B.shape[1], C.shape[0]
    R = D.T @ D - gamma ** 2 * np.eye(m)
    S = D @ D.T - gamma ** 2 * np.eye(p)
    RiDtC = np.linalg.solve(R, D.T @ C)
    RiBt = np.linalg.solve(R, B.T)
    H = np.block([[A - B @ RiDtC, -gamma * B @ RiBt],
                  [gamma * C.T @ np.linalg.solve(S, C), -A.T + (C.T @ D) @ RiBt]])
    ev = scipy.linalg.eigvals(H)
    ev = ev[np.isfinite(ev)]
    on_axis = np.abs(ev.real) <= 1e-6 * np.abs(ev) + 1e-11 * max(_norm1(H), 1e-300)
    w = np.sort(np.abs(ev[on_axis & (ev.imag >= 0)].imag))
    if w.size > 1:  # merge duplicates
        keep = np.concatenate([[True], np.diff(w) > 1e-12 * np.maximum(w[1:], 1e-300)])
        w = w[keep]
    return w


def _hinf_hamiltonian(real, gamma_lb, w_lb, tol, max_iter=60):
    """Bruinsma-Steinbuch iteration from a lower bound; returns ``(lower, omega, upper)``."""
    A, B, C, D = real.A, real.B, real.C, real.D
    for _ in range(max_iter):
        gamma = (1.0 + 2.0 * tol) * gamma_lb
        w = _imaginary_crossings(A, B, C, D, gamma)
        if w.size == 0:
            return gamma_lb, w_lb, gamma
        mids = [w]
        if w.size > 1:
            lo, hi = w[:-1], w[1:]
            mids.append(0.5 * (lo + hi))
            pos = lo > 0
            mids.append(np.sqrt(lo[pos] * hi[pos]))
        mids = np.concatenate(mids)
        s = real.sigma_max(mids)
        k = int(np.argmax(s))
        if s[k] <= gamma:
            # the candidate eigenvalues were not genuine crossings of a peak above gamma
            return gamma_lb, w_lb, gamma
        gamma_lb, w_lb = float(s[k]), float(mids[k])
    warnings.warn("the Hamiltonian iteration for the H-infinity norm did not converge; using its lower bound",
                  SawbladeWarning, stacklevel=3)
    return gamma_lb, w_lb, math.inf


#: Largest eigenvector condition number (LAPACK's 1-norm estimate) for which
#: :func:`hinf_norm` sweeps the frequency response in modal coordinates.
_MODAL_COND = 1e6
_MODAL_CHUNK = 2 ** 20  # frequencies x states per block of the modal response


def _conditioned_lu(V, limit):
    """``(lu, rcond, norm1)`` of an eigenvector matrix whose condition number (LAPACK's 1-norm
    estimate, ``1 / rcond``) is at most ``limit``; None otherwise (a singular ``V`` shows as rcond = 0).
    ``lu`` is as :func:`scipy.linalg.lu_factor` returns it."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        lu = scipy.linalg.lu_factor(V, check_finite=False)
        norm1 = float(np.linalg.norm(V, 1))
        rcond, info = scipy.linalg.lapack.zgecon(lu[0], norm1)
    if info != 0 or not rcond * limit >= 1.0:
        return None
    return lu, float(rcond), norm1


class _Modal:
    """Frequency responses of a (state-scaled) realization summed over its modes.

    ``A = V diag(lam) V^-1`` with ``V`` well conditioned; :meth:`sigma_max` is
    for sweeps, :meth:`confirm` re-evaluates a few frequencies by LU solves of
    ``(j omega I - A) X = B`` (backward stable, independent of ``V``).
    """

    def __init__(self, A, B, C, D, lam, V, lu):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.poles = lam
        self.n, self.p, self.m = A.shape[0], D.shape[0], D.shape[1]
        self.scale = _norm1(A)
        self._on_axis = _axis_poles(lam, self.scale)
        self._V, self._lu = V, lu
        #: ``V^-1 B`` and ``C V``: the realization in modal coordinates
        self.Bt = scipy.linalg.lu_solve(lu, B.astype(complex), check_finite=False)
        self.Ct = C @ V
        # residues (C V)_ik (V^-1 B)_kj, mode k by row: G(s) = D + sum_k residue_k / (s - lam_k)
        self._residues = (self.Ct.T[:, :, None] * self.Bt[:, None, :]).reshape(self.n, self.p * self.m)

    def channel(self, rows, cols):
        """The same modes from the inputs ``cols`` to the outputs ``rows`` (no new eigendecomposition)."""
        rows, cols = np.asarray(rows, dtype=int), np.asarray(cols, dtype=int)
        return _Modal(self.A, self.B[:, cols], self.C[rows], self.D[np.ix_(rows, cols)], self.poles, self._V,
                      self._lu)

    @classmethod
    def of(cls, A, B, C, D):
        """The modal form, or None if the eigenvectors are ill conditioned (or defective)."""
        lam, V = scipy.linalg.eig(A, check_finite=False)
        if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(V))):
            return None
        factored = _conditioned_lu(V, _MODAL_COND)
        return None if factored is None else cls(A, B, C, D, lam, V, factored[0])

    def response(self, omega):
        """``G(j omega)`` from the modal sum, shape ``(len(omega), p, m)``; ``omega = inf`` gives ``D``
        (a frequency exactly on an imaginary-axis pole is moved as in :class:`_Realization`)."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.empty((w.size, self.p, self.m), dtype=complex)
        finite = np.isfinite(w)
        out[~finite] = self.D
        idx = np.flatnonzero(finite)
        chunk = max(1, _MODAL_CHUNK // self.n)
        for start in range(0, idx.size, chunk):
            sel = idx[start:start + chunk]
            resolvent = 1.0 / (_laplace_points(w[sel], self._on_axis, self.scale)[:, None] - self.poles[None, :])
            out[sel] = (resolvent @ self._residues).reshape(sel.size, self.p, self.m) + self.D
        return out

    def sigma_max(self, omega):
        """Largest singular value of ``G(j omega)`` from the modal sum (finite ``omega`` [rad/s])."""
        return _sigma_max(self.response(omega))

    def confirm(self, omega):
        """``sigma_max(G(j omega))`` by one LU solve per frequency ``omega`` [rad/s] (``inf`` gives ``D``)."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.empty(w.size)
        eye = np.eye(self.n)
        for i, wi in enumerate(w):
            if not np.isfinite(wi):
                out[i] = float(np.linalg.norm(self.D, 2)) if self.D.size else 0.0
                continue
            X = scipy.linalg.solve(1j * wi * eye - self.A, self.B, check_finite=False)
            out[i] = _sigma_max((self.C @ X + self.D)[None])[0]
        return out


def _hinf_modal(A, B, C, D, tol):
    """The fast route of :func:`_hinf`: a modal sweep certified by one Hamiltonian test.

    Returns None where it does not apply (no states, eigenvectors ill conditioned,
    not stable), else ``(certified, value, omega)``: with ``certified`` the norm
    and its frequency; otherwise ``sigma_max(G(j omega)) = value`` (confirmed by
    an LU solve) is a lower bound for the full route to start from.
    """
    if A.shape[0] == 0:
        return None
    A, B, C = _balance(A, B, C)
    modal = _Modal.of(A, B, C, D)
    if modal is None or not _is_stable(modal.poles, _norm1(A)):
        return None
    d_norm = float(np.linalg.norm(D, 2)) if D.size else 0.0
    value, omega = _maximise(modal.sigma_max, _sweep_grid(modal.poles), jump=0.05)
    confirmed = float(modal.confirm([omega])[0])
    if not abs(confirmed - value) <= 1e-6 * value:  # the modal sum is not accurate here
        return None
    value = confirmed
    if d_norm >= value:
        value, omega = d_norm, math.inf
    if not value > 0:
        return None
    # gamma = (1 + 2 tol) value is an upper bound iff no singular value of G reaches it: no
    # imaginary-axis eigenvalue of the Hamiltonian, or none that bounds an interval above gamma
    gamma = 1.0 + 2.0 * tol
    w = _imaginary_crossings(A, B, C / value, D / value, gamma)
    if w.size:
        mids = [w]
        if w.size > 1:
            lo, hi = w[:-1], w[1:]
            mids += [0.5 * (lo + hi), np.sqrt(lo[lo > 0] * hi[lo > 0])]
        mids = np.concatenate(mids)
        # screened by the modal sum (a wide margin for its rounding), confirmed by LU solves
        near = mids[modal.sigma_max(mids) > (1.0 - 1e-3) * gamma * value]
        if near.size > 32:
            return False, value, omega
        if near.size:
            s = modal.confirm(near)
            k = int(np.argmax(s))
            if s[k] > gamma * value:  # a genuine crossing: the sweep missed a higher peak
                return False, float(s[k]), float(near[k])
    return True, value, omega


def _hinf(A, B, C, D, tol=1e-8):
    """H-infinity norm of ``(A, B, C, D)``; ``(inf, omega)`` if unstable. See :func:`hinf_norm`."""
    fast = _hinf_modal(A, B, C, D, tol)
    if fast is not None and fast[0]:
        return fast[1], fast[2]
    return _hinf_schur(A, B, C, D, tol, start=None if fast is None else fast[1:])


def _hinf_schur(A, B, C, D, tol=1e-8, start=None):
    """The full route of :func:`_hinf`: Hamiltonian iteration, Schur-form sweep and AB13DD.

    ``start``, a confirmed ``(sigma_max(G(j omega)), omega)``, is where the
    Hamiltonian iteration starts if it exceeds the first lower bound.
    """
    import control as ct

    real = _Realization(A, B, C, D)
    d_norm = float(np.linalg.norm(real.D, 2)) if real.D.size else 0.0
    if real.n == 0:
        return d_norm, 0.0
    poles = real.poles
    if not _is_stable(poles, real.scale):
        k = int(np.argmax(poles.real))
        return math.inf, float(abs(poles[k].imag))

    # lower bound: omega = 0, infinity and the poles' frequencies
    w0 = np.unique(np.concatenate([[0.0], np.abs(poles), np.abs(poles.imag)]))
    s0 = real.sigma_max(w0)
    k = int(np.argmax(s0))
    gamma0, wgamma0 = float(s0[k]), float(w0[k])
    if d_norm >= gamma0:
        gamma0, wgamma0 = d_norm, math.inf
    if start is not None and start[0] > gamma0:
        gamma0, wgamma0 = float(start[0]), float(start[1])
    scale = gamma0 if gamma0 > 0 else 1.0
    scaled = _Realization(A, B, C / scale, D / scale)  # gains of order one, state scaling redone
    candidates = [(gamma0 / scale, wgamma0)]  # (value, omega): confirmed sigma_max(G(j omega)), scaled

    # 1. Hamiltonian iteration
    if gamma0 > 0:
        h_lb, h_w, h_ub = _hinf_hamiltonian(scaled, 1.0, wgamma0, tol)
        candidates.append((h_lb, h_w))
    else:
        h_ub = math.inf

    # 2. sweep, refined around its peaks
    grid = _sweep_grid(poles)
    sweep_value, sweep_w = _maximise(scaled.sigma_max, grid, jump=0.05)
    candidates.append((sweep_value, sweep_w))

    # 3. SLICOT AB13DD through python-control, confirmed by the frequency response
    try:
        peak, fpeak = ct.linfnorm(ct.ss(scaled.A, scaled.B, scaled.C, scaled.D), tol=min(1e-10, tol))
        fpeak = float(fpeak)
        if np.isfinite(peak):
            check = float(scaled.sigma_max([fpeak])[0]) if np.isfinite(fpeak) else d_norm / scale
            candidates.append((check, fpeak))
    except Exception:  # slycot missing or AB13DD failure: the two routes above remain
        pass

    # polish the best one locally
    value, omega = max(candidates, key=lambda c: c[0])
    if np.isfinite(omega) and omega > 0:
        a, b = omega * (1 - 1e-3), omega * (1 + 1e-3)
        res = scipy.optimize.minimize_scalar(lambda x: -float(scaled.sigma_max([x])[0]), bounds=(a, b),
                                             method="bounded", options={"xatol": 1e-12 * b})
        if -res.fun > value:
            value, omega = float(-res.fun), float(res.x)
    if value > h_ub * (1.0 + 1e-6):
        warnings.warn(f"H-infinity norm: the frequency response reaches {value * scale:.9g} at {omega:.6g} rad/s, "
                      f"above the Hamiltonian bound {h_ub * scale:.9g}; using the larger value",
                      SawbladeWarning, stacklevel=3)
    return value * scale, omega


def hinf_norm(sys, tol=1e-8):
    """H-infinity norm of a stable continuous-time system and the frequency of its peak.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time system, SISO or MIMO.
    tol : float
        Relative accuracy of the Hamiltonian iteration: the true norm is at most
        ``(1 + 2 tol)`` times the value returned (barring a peak the iteration and
        both cross-checks miss).

    Returns
    -------
    norm : float
        ``sup_omega sigma_max(G(j omega))``; ``inf`` if ``sys`` has a pole in the
        closed right half plane (the imaginary axis included, within a relative
        1e-9 of the pole's magnitude).
    omega : float
        Frequency [rad/s] of the peak (``inf`` for a peak at infinite frequency,
        0 for a static gain); for an unstable system, ``|Im|`` of its rightmost pole.

    Notes
    -----
    ``gamma`` is a singular value of ``G(j omega)`` iff ``j omega`` is an
    eigenvalue of the Hamiltonian

        H(gamma) = [[A - B R^-1 D^T C, -gamma B R^-1 B^T], [gamma C^T S^-1 C, -A^T + C^T D R^-1 B^T]],

    ``R = D^T D - gamma^2 I``, ``S = D D^T - gamma^2 I`` (Boyd, Balakrishnan & Kabamba
    1989), on a state-scaled realization (a diagonal similarity) with the output
    normalised by a lower bound.

    *Fast route* (stable systems whose eigenvector matrix ``V`` has a condition
    number below 1e6, e.g. lightly damped structures): ``G(j omega) = D + C V
    (j omega I - Lambda)^-1 V^-1 B`` is swept through every pole's frequency
    (with points either side of lightly damped poles), refined where it changes
    fast and polished around its highest peaks; the peak is re-evaluated by an
    LU solve of ``(j omega I - A) X = B``, and this confirmed value ``g`` is
    certified by one eigenvalue problem: if ``H((1 + 2 tol) g)`` has no
    imaginary-axis eigenvalue, or none bounding an interval on which a singular
    value exceeds ``(1 + 2 tol) g`` (checked at the crossings and between them, as
    in the iteration below), ``g`` is returned. A sweep that missed a higher peak
    hands the higher value it found there to the full route.

    *Full route*: the lower bound is the largest singular value at 0, at
    infinity and at the poles' frequencies (or the fast route's). The iteration
    of Bruinsma & Steinbuch (1990) tests ``gamma = (1 + 2 tol)`` times the lower
    bound; if ``H`` has imaginary-axis eigenvalues, the largest singular value at
    the midpoints between them is the new lower bound, else ``gamma`` is an upper
    bound. Independently, a sweep (frequency responses from a complex Schur form
    of ``A``) refined around its peaks and SLICOT's AB13DD (``control.linfnorm``)
    give more candidates; each is confirmed by evaluating the frequency response
    at its frequency, and the largest is returned. A warning
    (:class:`sawblade.SawbladeWarning`) says so if it exceeds the Hamiltonian
    upper bound.

    References: S. Boyd, V. Balakrishnan, P. Kabamba, Math. Control Signals Systems
    2 (1989) 207-219; N. A. Bruinsma, M. Steinbuch, Systems Control Lett. 14 (1990)
    287-293.

    Examples
    --------
    >>> import control as ct
    >>> from sawblade.robust import hinf_norm
    >>> zeta, wn = 1e-3, 1e3
    >>> norm, omega = hinf_norm(ct.tf([wn**2], [1, 2 * zeta * wn, wn**2]))
    >>> round(norm, 3), round(omega, 3)
    (500.0, 999.999)
    """
    return _hinf(*_matrices(sys), tol=tol)


# ----------------------------------------------------------------------------------------------
# Generalised stability margin


def _loop_matrices(P, K, sign):
    """State space of ``[w1; w2] -> [y; u]`` for ``y = P (u + w2) + w1``, ``u = sign K y``."""
    Ap, Bp, Cp, Dp = _matrices(P, "P")
    Ak, Bk, Ck, Dk = _matrices(K, "K")
    p, m = Dp.shape
    if Dk.shape != (m, p):
        raise ValueError(f"K must have {p} inputs and {m} outputs for a plant with {m} inputs and {p} outputs; "
                         f"it has {Dk.shape[1]} and {Dk.shape[0]}")
    npl = Ap.shape[0]
    s = float(sign)
    Ew = np.eye(p) - s * Dp @ Dk
    if np.linalg.cond(Ew) > 1e12:
        return None  # ill-posed loop: I - sign Dp Dk singular
    Yx = np.linalg.solve(Ew, np.hstack([Cp, s * Dp @ Ck]))
    Yw = np.linalg.solve(Ew, np.hstack([np.eye(p), Dp]))
    Ux = np.hstack([np.zeros((m, npl)), s * Ck]) + s * Dk @ Yx
    Uw = s * Dk @ Yw
    A = scipy.linalg.block_diag(Ap, Ak) + np.vstack([Bp @ Ux, Bk @ Yx])
    B = np.vstack([Bp @ Uw + np.hstack([np.zeros((npl, p)), Bp]), Bk @ Yw])
    C = np.vstack([Yx, Ux])
    D = np.vstack([Yw, Uw])
    return A, B, C, D


def frequency_model(A, B, C, D):
    """An evaluator of ``G(j omega)`` for sweeps: the modal sum when the (state-scaled)
    eigenvectors are well conditioned, else the complex Schur form.

    Returns an object with ``.response(omega)`` (shape ``(len(omega), p, m)``) and
    ``.poles``.
    """
    A, B, C, D = (np.asarray(M, dtype=float) for M in (A, B, C, D))
    if A.shape[0]:
        Ab, Bb, Cb = _balance(A, B, C)
        modal = _Modal.of(Ab, Bb, Cb, D)
        if modal is not None:
            return modal
    return _Realization(A, B, C, D)


def loop_sigma(Pw, Kw, sign=-1):
    """``sigma_max`` of the map ``[w1; w2] -> [y; u]`` of :func:`stability_margin` at each frequency.

    Parameters
    ----------
    Pw : ndarray, shape (N, p, m)
        Plant frequency response.
    Kw : ndarray, shape (N, m, p)
        Controller frequency response.
    sign : {-1, +1}
        ``u = sign K y``.

    Returns
    -------
    ndarray, shape (N,)
        ``sigma_max([P; I] (I - sign K P)^-1 [sign K, I])`` in the loop
        ``y = P (u + w2) + w1``; SISO: ``sqrt((1 + |P|^2)(1 + |K|^2)) / |1 - sign K P|``.
    """
    Pw, Kw = np.asarray(Pw), np.asarray(Kw)
    N, p, m = Pw.shape
    if p == 1 and m == 1:
        P, K = Pw[:, 0, 0], Kw[:, 0, 0]
        return np.sqrt((1.0 + np.abs(P) ** 2) * (1.0 + np.abs(K) ** 2)) / np.abs(1.0 - sign * K * P)
    # y = (I - sign P K)^-1 (w1 + P w2), u = sign K y
    S = np.linalg.inv(np.eye(p)[None] - sign * Pw @ Kw)
    Y = np.concatenate([S, S @ Pw], axis=2)                 # (N, p, p + m)
    U = sign * Kw @ Y                                       # (N, m, p + m)
    return _sigma_max(np.concatenate([Y, U], axis=1))


def stability_margin(P, K, sign=-1):
    """Generalised stability margin ``b(P, K)`` of a feedback loop, in ``[0, 1]``.

    Parameters
    ----------
    P : control.StateSpace or control.TransferFunction
        Plant, ``m`` inputs (actuator commands) and ``p`` outputs (measurements).
    K : control.StateSpace or control.TransferFunction
        Controller, ``p`` inputs and ``m`` outputs.
    sign : {-1, +1}
        Feedback sign: ``-1`` (default) is negative feedback ``u = -K y``, the
        convention of every controller in :mod:`sawblade.control`; ``+1`` is
        ``u = +K y``.

    Returns
    -------
    float
        ``b(P, K) = 1 / || [I; K] (I - sign P K)^-1 [I, P] ||_inf`` if the loop is
        internally stable, else 0.0 (also for an ill-posed loop, ``I - sign D_P D_K``
        singular).

    Notes
    -----
    With loop inputs ``w1`` (added to the measurement) and ``w2`` (added to the
    plant input), ``y = P (u + w2) + w1`` and ``u = sign K y`` give

        [y; u] = [I; sign K] (I - sign P K)^-1 [I, P] [w1; w2],

    whose norm is that of ``[I; K] (I - sign P K)^-1 [I, P]`` (flipping the sign
    of an output is unitary). Internal stability is read from the poles of this
    map's realization with the states of both ``P`` and ``K`` (so hidden unstable
    modes count), and the norm is computed by :func:`hinf_norm`. For SISO loops
    ``b(P, K) = inf_omega kappa(P(j omega), -sign/K(j omega))`` with ``kappa``
    the chordal distance, and ``b(P, K) = b(K, P)``. A controller stabilises every
    plant ``P1`` with ``delta_nu(P, P1) < b(P, K)`` (Vinnicombe 2001, see
    :func:`nugap`); ``b(P, K) <= 1 / gamma`` is what Glover-McFarlane loop shaping
    guarantees (McFarlane & Glover 1990).

    Examples
    --------
    Vinnicombe's example: ``P = 4 / (s - 0.001)`` with ``K = 1`` and ``K = 10``.

    >>> import control as ct, sawblade as sb
    >>> P = ct.tf([4.0], [1.0, -0.001])
    >>> round(sb.stability_margin(P, ct.tf(1.0, 1.0)), 4), round(sb.stability_margin(P, ct.tf(10.0, 1.0)), 4)
    (0.7069, 0.0995)
    """
    if sign not in (-1, 1):
        raise ValueError(f"sign must be -1 (u = -K y) or +1 (u = +K y), not {sign!r}")
    loop = _loop_matrices(P, K, sign)
    if loop is None:
        return 0.0
    norm, _ = _hinf(*loop)
    if not np.isfinite(norm) or norm <= 0:
        return 0.0
    return float(min(1.0, 1.0 / norm))


# ----------------------------------------------------------------------------------------------
# Chordal distance and the nu-gap


def _kappa(G1, G2):
    """Chordal distance for stacked frequency responses ``(N, p, m)``."""
    if G1.shape[1] == 1 and G1.shape[2] == 1:
        a, b = G1[:, 0, 0], G2[:, 0, 0]
        with np.errstate(invalid="ignore", over="ignore"):
            k = np.abs(b - a) / (np.sqrt(1.0 + np.abs(a) ** 2) * np.sqrt(1.0 + np.abs(b) ** 2))
        return np.clip(np.nan_to_num(k, nan=1.0), 0.0, 1.0)
    N, p, m = G1.shape
    # sine of the largest principal angle between the graphs range[P1; I] and range[P2; I]:
    # sigma_max of (orthonormal basis of the complement of graph 2)^H (orthonormal basis of graph 1)
    X1 = np.concatenate([G1, np.broadcast_to(np.eye(m), (N, m, m))], axis=1)
    Y2 = np.concatenate([np.broadcast_to(np.eye(p), (N, p, p)), -np.conj(np.swapaxes(G2, 1, 2))], axis=1)
    Q1 = np.linalg.qr(X1)[0]
    Q2 = np.linalg.qr(Y2)[0]
    k = np.linalg.svd(np.conj(np.swapaxes(Q2, 1, 2)) @ Q1, compute_uv=False)[:, 0]
    return np.clip(k, 0.0, 1.0)


def chordal_distance(P1, P2, omega):
    """Pointwise chordal distance ``kappa(P1(j omega), P2(j omega))``, in ``[0, 1]``.

    Parameters
    ----------
    P1, P2 : control.StateSpace or control.TransferFunction
        Continuous-time systems of the same shape.
    omega : float or array_like
        Frequencies [rad/s]; ``inf`` evaluates the direct feedthrough.

    Returns
    -------
    ndarray
        ``sigma_max((I + P2 P2^*)^-1/2 (P2 - P1) (I + P1^* P1)^-1/2)`` at each frequency,
        the sine of the largest principal angle between the graphs of ``P1(j omega)``
        and ``P2(j omega)`` (for SISO, ``|P2 - P1| / sqrt((1 + |P1|^2)(1 + |P2|^2))``).
    """
    R1, R2 = _Realization(*_matrices(P1, "P1")), _Realization(*_matrices(P2, "P2"))
    if R1.D.shape != R2.D.shape:
        raise ValueError(f"P1 is {R1.p}x{R1.m} and P2 is {R2.p}x{R2.m}: the shapes must agree")
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    return _kappa(R1.response(w), R2.response(w)).reshape(np.shape(omega))


def _minimal(A, B, C, D):
    """A minimal realization (SLICOT TB01PD), kept only if its frequency response agrees."""
    n = A.shape[0]
    if n == 0:
        return A, B, C
    try:
        from slycot import tb01pd
    except ImportError:  # pragma: no cover - slycot is a dependency; without it assume minimality
        return A, B, C
    p, m = C.shape[0], B.shape[1]
    Bw = np.zeros((n, max(m, p, 1)))
    Bw[:, :m] = B
    Cw = np.zeros((max(m, p, 1), n))
    Cw[:p, :] = C
    try:
        Ar, Br, Cr, nr = tb01pd(n, m, p, A.copy(), Bw, Cw, job="M", equil="S", tol=1e-10)
    except Exception:  # pragma: no cover
        return A, B, C
    if nr == n:
        return A, B, C
    Ar, Br, Cr = Ar[:nr, :nr], Br[:nr, :m], Cr[:p, :nr]
    full, reduced = _Realization(A, B, C, D), _Realization(Ar, Br, Cr, D)
    w = np.unique(np.concatenate([_characteristic_frequencies(full.poles), [0.0, 1.0]]))
    G, Gr = full.response(w), reduced.response(w)
    err = np.abs(G - Gr).max(axis=(1, 2))
    ref = 1.0 + np.abs(G).max(axis=(1, 2))
    if np.all(err <= 1e-6 * ref):
        return Ar, Br, Cr
    warnings.warn(f"nu-gap: the minimal realization (order {nr} of {n}) does not reproduce the frequency "
                  "response; the full realization is used for the winding-number condition",
                  SawbladeWarning, stacklevel=4)
    return A, B, C


class _Winding(NamedTuple):
    holds: bool          # the winding-number condition (given no zero of det on the axis)
    axis_zero: float     # frequency where det(I + P2^* P1) vanishes on the axis (nan: none)
    zeros: np.ndarray    # zeros of det(I + P2^~ P1), for the sweep


def _winding_condition(M1, M2):
    """Vinnicombe's winding-number condition for ``(P1, P2)`` from their realizations.

    ``g(s) = det(I + P2^~(s) P1(s))``, ``P2^~(s) = P2(-s)^T``. With ``(A1, B1, C1, D1)``
    and ``(A2, B2, C2, D2)`` minimal, ``P2^~ P1`` is realized by

        Ag = [[A1, 0], [C2^T C1, -A2^T]],  Bg = [B1; C2^T D1],  Cg = [D2^T C1, -B2^T],
        Dg = I + D2^T D1,

    and ``g(s) = det(Dg) det(sI - Az) / det(sI - Ag)`` with ``Az = Ag - Bg Dg^-1 Cg``.
    On the contour indented to the right of imaginary-axis poles, the argument
    principle gives ``wno g = Z - P`` (zeros minus poles of ``g`` in the open right half
    plane), and the poles there are ``eig(A1)`` in the RHP and the mirror images of
    the LHP ``eig(A2)``: ``P = eta(P1) + n2 - eta(P2) - eta0(P2)``. So
    ``wno g + eta(P1) - eta(P2) - eta0(P2) = 0`` iff ``Z = n2``, the McMillan degree
    of ``P2`` -- the count of eigenvalues of ``Az`` in the open RHP (those on the axis,
    cancelling poles on it, excluded). An eigenvalue of ``Az`` on the axis that no
    eigenvalue of ``Ag`` cancels is a zero of ``g`` on the axis.
    """
    A1, B1, C1, D1 = M1
    A2, B2, C2, D2 = M2
    A1, B1, C1 = _minimal(A1, B1, C1, D1)
    A2, B2, C2 = _minimal(A2, B2, C2, D2)
    A1, B1, C1 = _balance(A1, B1, C1)
    A2, B2, C2 = _balance(A2, B2, C2)
    n1, n2, m = A1.shape[0], A2.shape[0], D1.shape[1]
    Dg = np.eye(m) + D2.T @ D1
    if np.linalg.cond(Dg) > 1e12:  # det(I + P2^* P1) vanishes at infinite frequency
        return _Winding(False, math.inf, np.zeros(0, dtype=complex))
    if n1 + n2 == 0:
        return _Winding(True, math.nan, np.zeros(0, dtype=complex))
    Ag = np.block([[A1, np.zeros((n1, n2))], [C2.T @ C1, -A2.T]])
    Bg = np.vstack([B1, C2.T @ D1])
    Cg = np.hstack([D2.T @ C1, -B2.T])
    Az = Ag - Bg @ np.linalg.solve(Dg, Cg)
    z = scipy.linalg.eigvals(Az)
    poles = np.concatenate([np.linalg.eigvals(A1) if n1 else [], -np.linalg.eigvals(A2) if n2 else []])
    scale = max(_norm1(Az), _norm1(Ag), 1e-300)
    band_z = _axis_band(z, scale)
    on_axis = np.abs(z.real) <= band_z
    rhp = int(np.count_nonzero(z.real > band_z))
    axis_zero = math.nan
    if np.any(on_axis):
        pool = list(poles[np.abs(poles.real) <= _axis_band(poles, scale)])
        for zi in z[on_axis]:
            if pool:
                d = np.abs(np.asarray(pool) - zi)
                j = int(np.argmin(d))
                if d[j] <= 1e-6 * (abs(zi) + 1e-6 * scale):
                    pool.pop(j)
                    continue
            axis_zero = float(abs(zi.imag))
            break
    return _Winding(rhp == n2, axis_zero, z)


def _system_zeros(A, B, C, D):
    """Invariant zeros of a realization (for the sweep only; empty if they cannot be computed)."""
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    p, m = D.shape
    if p != m:
        return np.zeros(0, dtype=complex)
    pencil_a = np.block([[A, B], [C, D]])
    pencil_b = scipy.linalg.block_diag(np.eye(n), np.zeros((p, m)))
    try:
        z = scipy.linalg.eigvals(pencil_a, pencil_b)
    except (np.linalg.LinAlgError, ValueError):  # pragma: no cover
        return np.zeros(0, dtype=complex)
    z = z[np.isfinite(z)]
    return z[np.abs(z) < 1e12 * max(_norm1(A), 1.0)]


def nugap(P1, P2, return_frequency=False):
    """Vinnicombe nu-gap ``delta_nu(P1, P2)`` between two plants, in ``[0, 1]``.

    Parameters
    ----------
    P1, P2 : control.StateSpace or control.TransferFunction
        Continuous-time plants of the same shape (SISO or MIMO); poles on the
        imaginary axis (undamped modes, integrators) are allowed.
    return_frequency : bool
        Also return the frequency at which the supremum is attained.

    Returns
    -------
    gap : float
        The nu-gap.
    omega : float
        Only with ``return_frequency``: the frequency [rad/s] of the supremum of the
        chordal distance (``inf`` at infinite frequency); where the gap is 1 because
        the winding-number condition fails, ``nan``.

    Notes
    -----
    Vinnicombe (2001, chapter 3; 1993) defines

        delta_nu(P1, P2) = sup_omega kappa(P1(j omega), P2(j omega))
                           if det(I + P2^* P1)(j omega) != 0 for all omega (infinity included)
                           and wno det(I + P2^~ P1) + eta(P1) - eta(P2) - eta0(P2) = 0,
        delta_nu(P1, P2) = 1 otherwise,

    with the chordal distance ``kappa(P1, P2) = sigma_max((I + P2 P2^*)^-1/2 (P2 - P1)
    (I + P1^* P1)^-1/2)``, ``P2^~(s) = P2(-s)^T``, ``eta(P)`` the number of open
    right-half-plane poles of ``P``, ``eta0(P)`` the number of its imaginary-axis
    poles, and ``wno g`` the winding number about the origin of ``g(s)`` as ``s``
    follows the Nyquist contour, indented into the right half plane around the
    imaginary-axis poles of ``P1`` and ``P2`` -- by the argument principle, the number
    of zeros minus the number of poles of ``g`` inside it. For minimal realizations
    the condition is equivalent to: ``g`` has as many zeros in the open right half
    plane as ``P2`` has states (its McMillan degree), and it is counted that way,
    exactly, from the eigenvalues of a realization of ``(I + P2^~ P1)^-1``, without
    tracking a phase (hidden modes are removed first with SLICOT's TB01PD). The supremum is attained on a sweep
    through every pole's and zero's frequency of ``P1``, ``P2`` and of
    ``det(I + P2^~ P1)``, refined where ``kappa`` changes fast and polished around
    each local maximum. ``kappa`` is computed as the sine of the largest principal
    angle between the two graph subspaces, which stays accurate near poles. A
    supremum within 1e-10 of 1 is reported as 1: ``det(I + P2^* P1)`` then vanishes
    on the axis to rounding, and the winding number cannot be trusted.

    The nu-gap is symmetric, ``delta_nu(k1, k2) = |k1 - k2| / sqrt((1 + k1^2)(1 + k2^2))``
    for static gains, and a controller ``K`` that stabilises ``P1`` stabilises every
    ``P2`` with ``delta_nu(P1, P2) < b(P1, K)`` (:func:`stability_margin`).

    References: G. Vinnicombe, *Uncertainty and Feedback: H-infinity loop-shaping
    and the nu-gap metric*, Imperial College Press, 2001; G. Vinnicombe, Frequency
    domain uncertainty and the graph topology, IEEE Trans. Automat. Control 38
    (1993) 1371-1383.

    Examples
    --------
    A stable and an unstable plant that are close (MATLAB's ``gapmetric`` example),
    and a low-gain pair that is not:

    >>> import control as ct, sawblade as sb
    >>> round(sb.nugap(ct.tf(1, [1, -0.001]), ct.tf(1, [1, 0.001])), 6)
    0.002
    >>> sb.nugap(ct.tf(0.1, [1, 1]), ct.tf(0.1, [1, -1]))
    1.0
    """
    M1, M2 = _matrices(P1, "P1"), _matrices(P2, "P2")
    if M1[3].shape != M2[3].shape:
        raise ValueError(f"P1 is {M1[3].shape[0]}x{M1[3].shape[1]} and P2 is {M2[3].shape[0]}x{M2[3].shape[1]}: "
                         "the shapes must agree")
    R1, R2 = frequency_model(*M1), frequency_model(*M2)   # modal sums where the eigenvectors allow
    winding = _winding_condition(M1, M2)

    def kappa(w):
        return _kappa(R1.response(w), R2.response(w))

    if not math.isnan(winding.axis_zero):
        gap, omega = 1.0, winding.axis_zero
    else:
        eigs = np.concatenate([R1.poles, R2.poles, _system_zeros(R1.A, R1.B, R1.C, R1.D),
                               _system_zeros(R2.A, R2.B, R2.C, R2.D), winding.zeros])
        gap, omega = _maximise(kappa, _sweep_grid(eigs, points_per_decade=40), jump=0.01)
        at_inf = float(kappa([math.inf])[0])
        if at_inf > gap:
            gap, omega = at_inf, math.inf
        if gap >= 1.0 - 1e-10:  # det(I + P2^* P1) vanishes on the axis to rounding
            gap = 1.0
        elif not winding.holds:
            gap, omega = 1.0, math.nan
    gap = float(min(max(gap, 0.0), 1.0))
    return (gap, float(omega)) if return_frequency else gap


# ----------------------------------------------------------------------------------------------
# Robust stability


class RobustStability(NamedTuple):
    """Outcome of :func:`robustly_stable`."""

    robust: bool
    """``gap < margin``: ``K`` is guaranteed to stabilise ``P``."""
    gap: float
    """``delta_nu(P0, P)``."""
    margin: float
    """``b(P0, K)``."""


def robustly_stable(P0, P, K, sign=-1):
    """The nu-gap robust stability test ``delta_nu(P0, P) < b(P0, K)``.

    Parameters
    ----------
    P0 : control.StateSpace or control.TransferFunction
        Nominal plant (the design model).
    P : control.StateSpace or control.TransferFunction
        Perturbed plant (another operating point, a refined model).
    K : control.StateSpace or control.TransferFunction
        Controller.
    sign : {-1, +1}
        Feedback sign, ``-1`` for ``u = -K y`` (default), ``+1`` for ``u = +K y``.

    Returns
    -------
    RobustStability
        A named tuple ``(robust, gap, margin)``: ``robust`` is ``gap < margin`` with
        ``gap = delta_nu(P0, P)`` (:func:`nugap`) and ``margin = b(P0, K)``
        (:func:`stability_margin`). ``robust`` True guarantees that ``K`` stabilises
        ``P`` (Vinnicombe 2001); False guarantees nothing either way.

    Examples
    --------
    >>> import control as ct
    >>> from sawblade.robust import robustly_stable
    >>> res = robustly_stable(ct.tf(4, [1, -0.001]), ct.tf(4.2, [1, -0.002]), ct.tf(1, 1))
    >>> res.robust, round(res.gap, 4), round(res.margin, 4)
    (True, 0.0244, 0.7069)
    """
    margin = stability_margin(P0, K, sign=sign)
    gap = nugap(P0, P)
    return RobustStability(bool(gap < margin), gap, margin)


# ----------------------------------------------------------------------------------------------
# The gap metric


class DirectedGap(NamedTuple):
    """Outcome of :func:`directed_gap` with ``full_output=True``."""

    value: float
    """``||G1 - G2 Q||_inf`` for the ``Q`` below, recomputed by :func:`hinf_norm`: the directed gap."""
    lower: float
    """A lower bound: ``||Psi||_inf``, or the largest ``gamma`` the bisection found infeasible."""
    Q: object
    """The stable ``m x m`` parameter (a ``control.StateSpace``) that attains ``value``."""


def _ss_series(S2, S1):
    """``(A, B, C, D)`` of the product ``S2 S1`` (``S1`` acts first)."""
    A1, B1, C1, D1 = S1
    A2, B2, C2, D2 = S2
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.block([[A1, np.zeros((n1, n2))], [B2 @ C1, A2]])
    return A, np.vstack([B1, B2 @ D1]), np.hstack([D2 @ C1, C2]), D2 @ D1


def _ss_sum(S1, S2, sign=1.0):
    """``(A, B, C, D)`` of ``S1 + sign S2``."""
    A1, B1, C1, D1 = S1
    A2, B2, C2, D2 = S2
    return scipy.linalg.block_diag(A1, A2), np.vstack([B1, B2]), np.hstack([C1, sign * C2]), D1 + sign * D2


def _graph_symbols(P, name):
    """Normalised right graph symbol ``[M; N]`` of ``P`` and its complement ``[-Nt, Mt]``.

    ``P = N M^-1 = Mt^-1 Nt`` are the normalised right and left coprime
    factorisations, built from the control and filter Riccati solutions ``X, Z``
    that :mod:`sawblade.control.loopshape` computes (``S = I + D^T D``,
    ``R = I + D D^T``):

        F = -S^-1 (D^T C + B^T X),  [M; N] = (A + B F, B S^-1/2, [F; C + D F], [I; D] S^-1/2),
        L = -(B D^T + Z C^T) R^-1,  [-Nt, Mt] = (A + L C, [-(B + L D), L], R^-1/2 C, R^-1/2 [-D, I]).

    On the imaginary axis ``[M; N]`` is an isometry and ``[-Nt, Mt]`` a
    co-isometry annihilating it. Both are returned as ``(A, B, C, D)``.
    """
    from .control.loopshape import _conditioned, _inverse_sqrt, _ncf_riccati
    from .errors import NumericalError

    A, B, C, D = _matrices(P, name)
    p, m = D.shape
    S, R = np.eye(m) + D.T @ D, np.eye(p) + D @ D.T
    X = Z = np.zeros((0, 0))
    if A.shape[0]:
        try:
            A, B, C = _conditioned(A, B, C)
            X, Z = _ncf_riccati(A, B, C, D)
        except NumericalError:  # hidden modes the Riccati equations cannot cope with: drop them
            A, B, C = _minimal(A, B, C, D)
            A, B, C = _conditioned(A, B, C)
            X, Z = _ncf_riccati(A, B, C, D)
    Si, Ri = _inverse_sqrt(S), _inverse_sqrt(R)
    F = -np.linalg.solve(S, D.T @ C + B.T @ X)
    L = -np.linalg.solve(R, D @ B.T + C @ Z).T
    right = (A + B @ F, B @ Si, np.vstack([F, C + D @ F]), np.vstack([np.eye(m), D]) @ Si)
    left = (A + L @ C, np.hstack([-(B + L @ D), L]), Ri @ C, Ri @ np.hstack([-D, np.eye(p)]))
    return right, left


def _sym_sqrt(M):
    """Symmetric square root of a symmetric positive semidefinite matrix."""
    w, U = np.linalg.eigh(0.5 * (M + M.T))
    return (U * np.sqrt(np.clip(w, 0.0, None))) @ U.T


def _truncate(A, B, C, D, atol=1e-12):
    """Balanced truncation of a stable ``(A, B, C, D)`` to its Hankel singular values above ``atol``.

    Removes the (near-)cancellations of series connections; the error in the
    H-infinity norm is at most twice the sum of the discarded values.
    """
    if A.shape[0] == 0:
        return A, B, C, D
    Lc = _sym_sqrt(scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T))
    Lo = _sym_sqrt(scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C))
    U, sv, Vt = np.linalg.svd(Lo @ Lc)
    r = int(np.count_nonzero(sv > atol))
    if r == A.shape[0]:
        return A, B, C, D
    if r == 0:
        return np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), D
    d = 1.0 / np.sqrt(sv[:r])
    T = Lc @ Vt[:r].T * d            # right projector
    Ti = (d[:, None] * U[:, :r].T) @ Lo  # left projector, Ti T = I
    return Ti @ A @ T, Ti @ B, C @ T, D


class _ModelMatching:
    """``inf_Q ||G1 - G2 Q||_inf`` over stable ``Q`` as a two-block Nehari problem.

    With ``[G2, G2c]`` unitary on the axis (``G2c^~ = [-Nt2, Mt2]``),
    ``||G1 - G2 Q|| = ||[R - Q; Psi]||`` with ``R = G2^~ G1`` and ``Psi = G2c^~ G1``
    (stable). For ``gamma > ||Psi||_inf`` let ``Phi`` be the outer spectral factor
    of ``gamma^2 I - Psi^~ Psi = Phi^~ Phi``; then some ``Q`` achieves
    ``||[R - Q; Psi]|| <= gamma`` iff ``||(R - Q) Phi^-1|| <= 1``, i.e. (Nehari) iff
    the Hankel norm of the antistable part of ``R Phi^-1`` is below 1.
    """

    def __init__(self, P1, P2):
        (self.G1, _), (self.G2, G2c) = _graph_symbols(P1, "P1"), _graph_symbols(P2, "P2")
        A1, B1, C1, D1 = self.G1
        A2, B2, C2, D2 = self.G2
        self.m = B1.shape[1]
        self.Psi = _truncate(*_ss_series(G2c, self.G1))
        self.psi = float(hinf_norm(_statespace(*self.Psi))[0])
        # R = G2^~ G1, G2^~ = (-A2^T, -C2^T, B2^T, D2^T); split by W solving A2^T W + W A1 = C2^T C1
        n1, n2 = A1.shape[0], A2.shape[0]
        W = scipy.linalg.solve_sylvester(A2.T, A1, C2.T @ C1) if n1 and n2 else np.zeros((n2, n1))
        self.Ra = (-A2.T, W @ B1 - C2.T @ D1, B2.T)                    # antistable, strictly proper
        self.Rs = (A1, B1, D2.T @ C1 - B2.T @ W, D2.T @ D1)            # stable
        Aa, Ca = self.Ra[0], self.Ra[2]
        # observability Gramian of the mirror image (-Aa, ., Ca): it does not depend on gamma
        self.Qo = (scipy.linalg.solve_continuous_lyapunov(-Aa.T, -Ca.T @ Ca) if n2 else np.zeros((0, 0)))

    def factor(self, gamma):
        """``(Phi, Phi^-1)`` as ``(A, B, C, D)``, or None if the Riccati solution is not accurate."""
        from .control.riccati import refine_riccati

        Ap, Bp, Cp, Dp = self.Psi
        Rg = gamma ** 2 * np.eye(self.m) - Dp.T @ Dp
        if np.min(np.linalg.eigvalsh(Rg)) <= 1e-14 * gamma ** 2:
            return None
        if Ap.shape[0]:
            # bounded-real equation A^T X + X A + (X B + C^T D) Rg^-1 (B^T X + D^T C) + C^T C = 0
            try:
                X = scipy.linalg.solve_continuous_are(Ap, Bp, Cp.T @ Cp, -Rg, s=Cp.T @ Dp)
            except (np.linalg.LinAlgError, ValueError):
                return None
            # accepted only if accurate, positive semidefinite and stabilising (checked as
            # Ar^T X + X Ar - X G X + Qr = 0 with G = -B Rg^-1 B^T)
            Ar = Ap + Bp @ np.linalg.solve(Rg, Dp.T @ Cp)
            Qr = Cp.T @ (np.eye(Dp.shape[0]) + Dp @ np.linalg.solve(Rg, Dp.T)) @ Cp
            X, reason = refine_riccati(Ar, -Bp @ np.linalg.solve(Rg, Bp.T), Qr, X)
            if reason is not None:
                return None
        else:
            X = np.zeros((0, 0))
        K = np.linalg.solve(Rg, Bp.T @ X + Dp.T @ Cp)
        Rh = _sym_sqrt(Rg)
        Rhi = np.linalg.inv(Rh)
        return (Ap, Bp, -Rh @ K, Rh), (Ap + Bp @ K, Bp @ Rhi, K, Rhi)

    def hankel(self, gamma):
        """Hankel norm of the antistable part of ``R Phi^-1`` (inf where ``Phi`` fails) and its data."""
        Aa, Ba, Ca = self.Ra
        fac = self.factor(gamma)
        if fac is None:
            return math.inf, None, None
        if Aa.shape[0] == 0:  # R is stable
            return 0.0, fac, None
        Af, Bf, Cf, Df = fac[1]
        # antistable part of Ra Phi^-1: (Aa, Ba Df + Y Bf, Ca, 0) with Aa Y - Y Af = Ba Cf
        Y = scipy.linalg.solve_sylvester(Aa, -Af, Ba @ Cf) if Af.shape[0] else np.zeros((Aa.shape[0], 0))
        Bx = Ba @ Df + Y @ Bf
        Pc = scipy.linalg.solve_continuous_lyapunov(-Aa, -Bx @ Bx.T)
        Lc = _sym_sqrt(Pc)
        h = math.sqrt(max(float(np.max(np.linalg.eigvalsh(Lc @ self.Qo @ Lc))), 0.0))
        return h, fac, (Y, Bx, Pc)

    def parameter(self, gamma):
        """A stable ``Q`` with ``||G1 - G2 Q||_inf <= gamma`` (``gamma`` feasible), as ``(A, B, C, D)``.

        ``Q = Rs + [(Af, Bf, -Ca Y, 0) + Q''] Phi``, where ``Q''`` is the stable
        suboptimal Nehari approximant of the antistable part ``Xa`` of
        ``R Phi^-1`` with ``Xa - Q''`` all-pass of norm 1, from Glover's (1984)
        all-pass dilation applied to the mirror image ``Xa(-s)``.
        """
        h, fac, data = self.hankel(gamma)
        if not h < 1.0:
            return None
        Phi, (Af, Bf, Cf, Df) = fac
        m = self.m
        if data is None:  # R is stable: Q = R
            return self.Rs
        Aa, Ba, Ca = self.Ra
        Y, Bx, Pc = data
        # Glover's dilation of Y(s) = Xa(-s) = (-Aa, Bx, -Ca, 0) with rho = 1, U = I
        E = self.Qo @ Pc - np.eye(Aa.shape[0])
        Ah = np.linalg.solve(E, -Aa.T - self.Qo @ Aa @ Pc + Ca.T @ Bx.T)
        Bh = np.linalg.solve(E, self.Qo @ Bx - Ca.T)
        Ch = -Ca @ Pc + Bx.T
        nehari = (-Ah, Bh, -Ch, -np.eye(m))                                 # Yhat(-s), stable
        stable_part = (Af, Bf, -Ca @ Y, np.zeros((m, m)))                   # stable part of Ra Phi^-1
        return _ss_sum(self.Rs, _ss_series(_ss_sum(stable_part, nehari), Phi))  # Phi acts first

    def error_norm(self, Q):
        """``||G1 - G2 Q||_inf`` by :func:`hinf_norm` (``inf`` if ``Q`` is not stable).

        The realization of ``G1 - G2 Q`` repeats the modes of ``G1`` and of
        ``Psi``; its minimal part (SLICOT TB01PD, kept only where its frequency
        response agrees with the full one) is what :func:`hinf_norm` sees.
        """
        A, B, C, D = _ss_sum(self.G1, _ss_series(self.G2, Q), -1.0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SawbladeWarning)
            A, B, C = _minimal(A, B, C, D)  # falls back to the full realization itself
            caught.clear()
            value = float(hinf_norm(_statespace(A, B, C, D))[0])
        if value > 1e-8:  # below, the norm's own cross-checks disagree at rounding level only
            for w in caught:
                warnings.warn(w.message, w.category, stacklevel=3)
        return value


def _statespace(A, B, C, D):
    import control as ct

    return ct.ss(A, B, C, D)


def directed_gap(P1, P2, tol=1e-8, full_output=False):
    """Directed gap ``delta(P1, P2) = inf_Q ||G1 - G2 Q||_inf`` over stable ``Q``, in ``[0, 1]``.

    Parameters
    ----------
    P1, P2 : control.StateSpace or control.TransferFunction
        Continuous-time plants of the same shape (SISO or MIMO, proper, possibly
        unstable, poles on the imaginary axis allowed).
    tol : float
        Relative width of the final bisection bracket on ``gamma``.
    full_output : bool
        Return a :class:`DirectedGap` ``(value, lower, Q)`` instead of a float.

    Returns
    -------
    float or DirectedGap
        ``||G1 - G2 Q||_inf`` for the stable ``Q`` constructed, recomputed by
        :func:`hinf_norm` (an upper bound on the directed gap, within about
        ``tol`` of it); with ``full_output`` also the lower bound and ``Q``.

    Notes
    -----
    ``G_i = [M_i; N_i]`` is the normalised right graph symbol of ``P_i``
    (``P_i = N_i M_i^-1``, ``G_i^~ G_i = I``), from the Riccati solutions of
    :mod:`sawblade.control.loopshape`. With the complementary co-inner
    ``[-Nt2, Mt2]`` (normalised left coprime factors of ``P2``), ``[G2, G2c]``
    is unitary on the axis and the model-matching problem is the two-block
    Nehari problem

        inf_Q ||[R - Q; Psi]||_inf,   R = G2^~ G1,   Psi = [-Nt2, Mt2] G1 (stable).

    For ``gamma > ||Psi||_inf`` let ``Phi`` be the outer spectral factor of
    ``gamma^2 I - Psi^~ Psi`` (a bounded-real Riccati equation); ``gamma`` is
    achievable iff the Hankel norm of the antistable part of ``R Phi^-1`` is below
    1 (Nehari's theorem; Georgiou 1988). So ``delta = max(||Psi||_inf, gamma_*)``
    with ``gamma_*`` found by bisection on ``[||Psi||_inf, 1]``. At the upper end of
    the bracket a stable ``Q`` is built (the suboptimal Nehari solution from
    Glover's 1984 all-pass dilation, for which ``G1 - G2 Q`` is ``gamma`` times
    an inner function), and ``||G1 - G2 Q||_inf`` is recomputed by
    :func:`hinf_norm`; that is the value returned. No H-infinity synthesis
    routine is used: on this problem SLICOT's SB10AD (``control.hinfsyn``)
    was seen to return a ``gamma`` below ``||Psi||_inf``, a lower bound, when the
    optimum is ``||Psi||_inf`` (as it often is). ``||Psi(j omega)||`` is the
    pointwise chordal distance ``kappa(P1(j omega), P2(j omega))``, so the directed
    gap is at least its supremum, the nu-gap where the winding condition holds.

    Cost and size: each bisection step (about ``log2(1 / tol)``, so ~27) solves a
    Riccati equation of order ``n1 + n2``, a Sylvester equation and a Lyapunov
    equation of order ``n2`` (``n_i`` the McMillan degrees), ``O((n1 + n2)^3)``;
    ``Q`` has order ``3 (n1 + n2)`` and the final H-infinity norm is of
    ``G1 - G2 Q``, of order ``4 (n1 + n2)`` before its hidden modes are removed;
    that norm dominates. First-order plants take about 0.05 s, the two-cart
    plants (4 states) 0.1 s, a 16-state reduced blade plant 1 s, the 62-state
    narrow-rig plant (two speeds) about 18 s, against 1 s for its nu-gap: reduce
    models of more than some tens of states first. Near the optimum ``Q`` has
    poles close to the imaginary axis; if it cannot be certified at the
    bracket's upper end, ``gamma`` is raised by relative steps of 1e-9 up to 1e-3.

    References: T. T. Georgiou, On the computation of the gap metric, Systems
    Control Lett. 11 (1988) 253-257; T. T. Georgiou, M. C. Smith, Optimal
    robustness in the gap metric, IEEE Trans. Automat. Control 35 (1990) 673-686;
    K. Glover, Int. J. Control 39 (1984) 1115-1193.

    Examples
    --------
    The directed gaps differ when the gap is 1:

    >>> import control as ct
    >>> from sawblade.robust import directed_gap
    >>> P1, P2 = ct.tf(0.1, [1, 1]), ct.tf(0.1, [1, -1])
    >>> round(directed_gap(P1, P2), 6), round(directed_gap(P2, P1), 6)
    (1.0, 0.19802)
    """
    if not (0 < tol < 0.1):
        raise ValueError(f"tol must lie in (0, 0.1); got {tol!r}")
    M1, M2 = _matrices(P1, "P1"), _matrices(P2, "P2")
    if M1[3].shape != M2[3].shape:
        raise ValueError(f"P1 is {M1[3].shape[0]}x{M1[3].shape[1]} and P2 is {M2[3].shape[0]}x{M2[3].shape[1]}: "
                         "the shapes must agree")
    mm = _ModelMatching(P1, P2)
    m = mm.m
    lower = mm.psi
    upper = 1.0
    if lower < 1.0 - 1e-12:
        start = max(lower * (1.0 + tol), 1e-10)
        if mm.hankel(start)[0] < 1.0:
            upper = start
        else:
            lower = start
            for _ in range(200):
                if upper - lower <= tol * upper:
                    break
                mid = 0.5 * (lower + upper)
                if mm.hankel(mid)[0] < 1.0:
                    upper = mid
                else:
                    lower = mid
    zero = (np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.zeros((m, m)))
    best, Q = 1.0, zero  # Q = 0 attains ||G1||_inf = 1 (G1 is inner)
    if upper < 1.0:
        for step in (0.0, 1e-9, 1e-7, 1e-5, 1e-3):
            g = min(upper * (1.0 + step), 1.0)
            candidate = mm.parameter(g)
            if candidate is None:
                continue
            poles = np.linalg.eigvals(candidate[0]) if candidate[0].size else np.zeros(0)
            if poles.size and np.max(poles.real) >= 0:
                continue
            value = mm.error_norm(candidate)
            if value < best:
                best, Q = value, candidate
            if value <= g * (1.0 + 1e-6) + 1e-9:
                break
        if best > upper * (1.0 + 1e-3) + 1e-9:
            warnings.warn(f"directed gap: no stable Q was certified near gamma = {upper:.9g}; returning the "
                          f"value {best:.9g} that was", SawbladeWarning, stacklevel=2)
    if best < lower * (1.0 - 1e-6):
        warnings.warn(f"directed gap: ||G1 - G2 Q|| = {best:.9g} is below the lower bound {lower:.9g}",
                      SawbladeWarning, stacklevel=2)
    best = float(min(max(best, 0.0), 1.0))
    if not full_output:
        return best
    return DirectedGap(best, float(min(lower, best)), _statespace(*Q))


def gap(P1, P2, tol=1e-8):
    """The gap metric ``delta_g(P1, P2) = max(delta(P1, P2), delta(P2, P1))``, in ``[0, 1]``.

    Parameters
    ----------
    P1, P2 : control.StateSpace or control.TransferFunction
        Continuous-time plants of the same shape (SISO or MIMO).
    tol : float
        Relative accuracy of each directed gap (see :func:`directed_gap`).

    Returns
    -------
    float
        The larger of the two directed gaps (:func:`directed_gap`); each is the
        recomputed ``||G_i - G_j Q||_inf`` of a stable ``Q``.

    Notes
    -----
    Both directed gaps are computed: they are equal when the gap is below 1
    (Georgiou and Smith 1990) but not in general otherwise. The gap is a metric
    on plants, ``delta_nu(P1, P2) <= delta_g(P1, P2)`` (:func:`nugap`), static
    gains are at the chordal distance ``|k1 - k2| / sqrt((1 + k1^2)(1 + k2^2))``,
    and a controller ``K`` stabilising ``P1`` with ``b(P1, K) > delta_g(P1, P2)``
    (:func:`stability_margin`) stabilises ``P2``. Costs twice
    :func:`directed_gap`.

    Examples
    --------
    >>> import control as ct, sawblade as sb
    >>> round(sb.gap(ct.tf(1, [1, 1]), ct.tf(2, [1, 1])), 6), round(sb.gap(2.0, 3.0), 6)
    (0.333333, 0.141421)
    """
    return max(directed_gap(P1, P2, tol=tol), directed_gap(P2, P1, tol=tol))
