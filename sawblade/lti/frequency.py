"""Frequency responses and sweeps: evaluators of ``G(j omega)``, frequency grids, and a peak search.

* :class:`SchurResponse` -- responses from a complex Schur form of a state-scaled
  realization (backward stable, any ``A``);
* :class:`ModalResponse` -- responses summed over the modes where the eigenvector
  matrix is well conditioned (fast), with LU-solve confirmation; also the impulse
  and sine responses from rest, summed over the modes (exact at any time);
* :func:`frequency_model` -- the modal evaluator where it applies, else the Schur one;
* :func:`sweep_grid`, :func:`characteristic_frequencies` -- grids through every pole's
  frequency, dense around lightly damped ones;
* :func:`maximise` -- the supremum of a function of frequency: sweep, refine, polish.

Frequencies are in rad/s.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.linalg

from ..bounds import MAX_FREQUENCIES, brief, check_size
from ..errors import StudyError
from .cache import complex_schur, eigendecomposition
from .scaling import balance
from .statespace import check_realisation, lu_factor, norm1

__all__ = ["check_frequencies", "SchurResponse", "ModalResponse", "frequency_model", "sigma_max", "axis_poles", "laplace_points",
           "OFFSETS", "characteristic_frequencies", "sweep_grid", "maximise", "conditioned_lu", "MODAL_CONDITION",
           "scaled_modal_form"]

_CHUNK = 512  # frequencies per block in the vectorised frequency response
_BLOCK = 64  # rows of the triangular solve per matrix product


def check_frequencies(omega, name="omega", infinite=False, bounded=True):
    """``omega`` [rad/s] as a 1-D float array of finite values, at most :data:`~sawblade.bounds.MAX_FREQUENCIES`
    (``infinite``: ``+inf`` too, where it stands for the direct feedthrough; ``bounded=False``: as many as given,
    where the caller's array is all the evaluation allocates in proportion).

    Raises
    ------
    StudyError
        Naming ``name``: not numbers, more than one dimension, NaN or infinite values, or too many (refused
        before a response is computed at any of them).
    """
    try:
        values = np.atleast_1d(np.asarray(omega, dtype=float))
    except (TypeError, ValueError):
        raise StudyError(f"{name} = {brief(omega)}: expected frequencies [rad/s], a sequence of numbers") from None
    if values.ndim != 1:
        raise StudyError(f"{name}: shape {values.shape}; expected a sequence of frequencies [rad/s]")
    if bounded and values.size > MAX_FREQUENCIES:
        raise StudyError(f"{name}: {values.size} frequencies; allowed: at most {MAX_FREQUENCIES}")
    allowed = np.isfinite(values) | (infinite & np.isposinf(values))
    if not np.all(allowed):
        raise StudyError(f"{name}: frequencies must be finite{' or +inf' if infinite else ''} (a NaN or infinite "
                         f"value at index {int(np.argmin(allowed))})")
    return values


def axis_poles(poles, scale):
    """The poles a frequency can fall on to rounding (see :func:`laplace_points`)."""
    return poles[np.abs(poles.real) <= 2e-14 * (np.abs(poles) + scale)]


def laplace_points(w, poles, scale):
    """``j w``, with a frequency that falls exactly on one of ``poles`` (those on the imaginary axis,
    :func:`axis_poles`) moved by a relative 1e-10: the chordal distance is continuous there, the
    response itself would be infinite."""
    s = 1j * w
    if poles.size:
        gap = np.min(np.abs(s[:, None] - poles[None, :]), axis=1)
        close = gap <= 1e-14 * (np.abs(w) + scale)
        if np.any(close):
            s[close] = 1j * (w[close] * (1 + 1e-10) + 1e-10 * max(scale, 1.0))
    return s


class SchurResponse:
    """A state-scaled realization with a complex Schur form for frequency responses."""

    def __init__(self, A, B, C, D):
        self.A, self.B, self.C = balance(A, B, C)
        self.D = np.asarray(D, dtype=float)
        self.n = self.A.shape[0]
        self.p, self.m = self.D.shape
        self.scale = norm1(self.A)
        if self.n:
            T, Z = complex_schur(self.A)
            self._T, self._Bt, self._Ct = T, Z.conj().T @ self.B, self.C @ Z
            self._diag = np.diag(T).copy()
            self.poles = self._diag.copy()
            self._on_axis = axis_poles(self._diag, self.scale)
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
        n, m = self.n, self.m
        for start in range(0, idx.size, _CHUNK):
            sel = idx[start:start + _CHUNK]
            s = laplace_points(w[sel], self._on_axis, self.scale)
            N = sel.size
            # (s I - T) X = Bt for every s at once, by blocks of rows from the bottom: the rows
            # below a block enter it through one matrix product, the block itself row by row
            X = np.empty((n, N * m), dtype=complex)
            for top in range(((n - 1) // _BLOCK) * _BLOCK, -1, -_BLOCK):
                end = min(top + _BLOCK, n)
                rhs = np.repeat(Bt[top:end, None, :], N, axis=1).reshape(end - top, N * m)
                if end < n:
                    rhs += T[top:end, end:] @ X[end:]
                for i in range(end - 1, top - 1, -1):
                    row = rhs[i - top]
                    if i + 1 < end:
                        row = row + T[i, i + 1:end] @ X[i + 1:end]
                    X[i] = (row.reshape(N, m) / (s - d[i])[:, None]).reshape(N * m)
            out[sel] = np.einsum("pk,knm->npm", Ct, X.reshape(n, N, m)) + self.D
        return out

    def sigma_max(self, omega):
        """Largest singular value of ``G(j omega)``."""
        return sigma_max(self.response(omega))


def sigma_max(G):
    """Largest singular value of each of a stack of matrices, shape ``(N, p, m) -> (N,)``."""
    if G.shape[1] == 1 or G.shape[2] == 1:
        return np.sqrt(np.sum(np.abs(G) ** 2, axis=(1, 2)))
    return np.linalg.svd(G, compute_uv=False)[:, 0]


#: half-bandwidths either side of a lightly damped pole at which sweeps sample
OFFSETS = (-8, -4, -2, -1, -0.5, -0.25, 0.25, 0.5, 1, 2, 4, 8)


def characteristic_frequencies(eigs, offsets=OFFSETS):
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


def sweep_grid(eigs, points_per_decade=30, offsets=OFFSETS):
    """A logarithmic grid over the span of ``eigs`` (two decades either side), plus 0 and the eigs' own
    frequencies with ``offsets`` half-bandwidths either side of the lightly damped ones (``points_per_decade``: a
    whole number in [1, 1000]; before, 0 gave no logarithmic points, NaN a ValueError and 10**9 a MemoryError)."""
    check_size("points_per_decade", points_per_decade, 1, 1000)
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
                           characteristic_frequencies(eigs, offsets)])
    return np.unique(grid)


_FIRST_ZOOM, _ZOOM = np.linspace(0.0, 1.0, 33), np.linspace(0.0, 1.0, 129)   # sample positions in a bracket


def maximise(f, grid, jump=0.02, peaks=12, passes=10, zooms=12, prune=1e-2):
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

    Raises
    ------
    StudyError
        For a ``grid`` that is empty or holds a NaN or infinite frequency (:func:`check_frequencies`); before,
        numpy's ``ValueError`` for an empty one and ``(nan, nan)`` for a NaN, without a word.
    """
    w = np.unique(check_frequencies(grid, "grid", bounded=False))
    if w.size == 0:
        raise StudyError("grid: no frequencies; maximise needs at least one [rad/s]")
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
    samples, fractions = 33, _FIRST_ZOOM
    for zoom in range(zooms):
        if lo.size == 0:
            break
        local = lo[:, None] + (hi - lo)[:, None] * fractions[None, :]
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
            samples, fractions = 129, _ZOOM
        lo, hi = lo[keep], hi[keep]
    return best, wbest


#: Largest eigenvector condition number (LAPACK's 1-norm estimate) for which
#: :func:`hinf_norm` sweeps the frequency response in modal coordinates.
#: Largest eigenvector condition number for which responses are summed over the modes.
MODAL_CONDITION = 1e6


_MODAL_CHUNK = 2 ** 20  # frequencies x states per block of the modal response


def conditioned_lu(V, limit):
    """``(lu, rcond, norm1)`` of an eigenvector matrix whose condition number (LAPACK's 1-norm
    estimate, ``1 / rcond``) is at most ``limit``; None otherwise (a singular ``V`` shows as rcond = 0).
    ``lu`` is as :func:`scipy.linalg.lu_factor` returns it."""
    with np.errstate(all="ignore"):
        lu = lu_factor(V)
        norm1 = float(np.linalg.norm(V, 1))
        rcond, info = scipy.linalg.lapack.zgecon(lu[0], norm1)
    if info != 0 or not rcond * limit >= 1.0:
        return None
    return lu, float(rcond), norm1


class ModalResponse:
    """Frequency responses of a (state-scaled) realization summed over its modes.

    ``A = V diag(lam) V^-1`` with ``V`` well conditioned; :meth:`sigma_max` is
    for sweeps, :meth:`confirm` re-evaluates a few frequencies by LU solves of
    ``(j omega I - A) X = B`` (backward stable, independent of ``V``).
    """

    def __init__(self, A, B, C, D, lam, V, lu, condition):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.poles = lam
        #: the condition number of ``V`` (LAPACK's 1-norm estimate): errors in the modal data are about
        #: ``eps`` times it
        self.condition = float(condition)
        self.n, self.p, self.m = A.shape[0], D.shape[0], D.shape[1]
        self.scale = norm1(A)
        self._on_axis = axis_poles(lam, self.scale)
        self._V, self._lu = V, lu
        #: ``V^-1 B`` and ``C V``: the realization in modal coordinates
        self.Bt = scipy.linalg.lu_solve(lu, B.astype(complex), check_finite=False)
        self.Ct = C @ V

    @functools.cached_property
    def _residues(self):
        """Residues ``(C V)_ik (V^-1 B)_kj``, mode ``k`` by row: ``G(s) = D + sum_k residue_k / (s - lam_k)``
        (formed when a response is first asked for: a modal form for norms or loops alone needs none)."""
        return (self.Ct.T[:, :, None] * self.Bt[:, None, :]).reshape(self.n, self.p * self.m)

    def channel(self, rows, cols):
        """The same modes from the inputs ``cols`` to the outputs ``rows`` (no new eigendecomposition)."""
        rows, cols = np.asarray(rows, dtype=int), np.asarray(cols, dtype=int)
        return ModalResponse(self.A, self.B[:, cols], self.C[rows], self.D[np.ix_(rows, cols)], self.poles, self._V,
                      self._lu, self.condition)

    @property
    def vectors(self):
        """The eigenvectors ``V`` (``A = V diag(poles) V^-1``), by column; not to be modified."""
        return self._V

    @classmethod
    def of(cls, A, B, C, D, limit=MODAL_CONDITION):
        """The modal form, or None if the eigenvectors are ill conditioned (above ``limit``) or defective."""
        return cls.from_eigen(A, B, C, D, *eigendecomposition(A), limit=limit)

    @classmethod
    def from_eigen(cls, A, B, C, D, lam, V, limit=MODAL_CONDITION):
        """The modal form from a known eigendecomposition ``A V = V diag(lam)``, or None where ``V`` is not
        finite or its condition number (LAPACK's 1-norm estimate) is above ``limit``."""
        if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(V))):
            return None
        factored = conditioned_lu(V, limit)
        return None if factored is None else cls(A, B, C, D, lam, V, factored[0], 1.0 / factored[1])

    def response(self, omega):
        """``G(j omega)`` from the modal sum, shape ``(len(omega), p, m)``; ``omega = inf`` gives ``D``
        (a frequency exactly on an imaginary-axis pole is moved as in :class:`SchurResponse`)."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        chunk = max(1, _MODAL_CHUNK // self.n)
        if w.ndim == 1 and w.size <= chunk and np.all(np.isfinite(w)):   # one block (a sweep's refinement, a zoom)
            resolvent = 1.0 / (laplace_points(w, self._on_axis, self.scale)[:, None] - self.poles[None, :])
            return (resolvent @ self._residues).reshape(w.size, self.p, self.m) + self.D
        out = np.empty((w.size, self.p, self.m), dtype=complex)
        finite = np.isfinite(w)
        out[~finite] = self.D
        idx = np.flatnonzero(finite)
        for start in range(0, idx.size, chunk):
            sel = idx[start:start + chunk]
            resolvent = 1.0 / (laplace_points(w[sel], self._on_axis, self.scale)[:, None] - self.poles[None, :])
            out[sel] = (resolvent @ self._residues).reshape(sel.size, self.p, self.m) + self.D
        return out

    def sigma_max(self, omega):
        """Largest singular value of ``G(j omega)`` from the modal sum (finite ``omega`` [rad/s])."""
        return sigma_max(self.response(omega))

    def _modal_sum(self, t, weights):
        """``Re sum_k Ct_k weights_k(t)``: shape ``(len(t), p)`` for ``weights(t_chunk) -> (chunk, n)``."""
        t = np.asarray(t, dtype=float)
        out = np.empty((t.size, self.p))
        chunk = max(1, _MODAL_CHUNK // max(self.n, 1))
        for start in range(0, t.size, chunk):
            out[start:start + chunk] = (weights(t[start:start + chunk]) @ self.Ct.T).real
        return out

    def impulse(self, t, input=0):
        """``C e^{A t} b`` at the times ``t`` [s] for the input ``input``, shape ``(len(t), p)``.

        The response to a unit impulse at that input from rest, summed over the
        modes, ``sum_k (C V)_k e^{lam_k t} (V^-1 b)_k``: exact at any time (no
        time stepping), ``O(n p)`` per time. The impulse's direct part ``D
        delta(t)`` is left out (as :func:`control.impulse_response` leaves it).
        """
        bt = self.Bt[:, input]
        return self._modal_sum(t, lambda s: np.exp(np.outer(s, self.poles)) * bt[None, :])

    def sine(self, t, omega, input=0):
        """The response to ``sin(omega t)`` at the input ``input`` from rest, at the times ``t`` [s], shape ``(len(t), p)``.

        Each mode ``z' = lam z + bt sin(omega t)``, ``z(0) = 0``, is
        ``bt (omega e^{lam t} - lam sin(omega t) - omega cos(omega t)) / (lam^2 + omega^2)``:
        exact at any time, ``O(n p)`` per time; plus ``D`` times the forcing.
        Needs ``omega`` [rad/s] off the poles (``lam^2 + omega^2 != 0``: a pole on the
        imaginary axis at ``omega``).
        """
        w = float(omega)
        lam, bt = self.poles, self.Bt[:, input]
        scale = bt / (lam ** 2 + w ** 2)
        if not np.all(np.isfinite(scale)):
            raise ValueError("ModalResponse.sine: the forcing frequency falls on a pole")

        def weights(s):
            s = s[:, None]
            return (w * np.exp(s * lam[None, :]) - lam[None, :] * np.sin(w * s) - w * np.cos(w * s)) * scale[None, :]

        t = np.asarray(t, dtype=float)
        return self._modal_sum(t, weights) + np.sin(w * t)[:, None] * self.D[:, input][None, :]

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
            out[i] = sigma_max((self.C @ X + self.D)[None])[0]
        return out


def scaled_modal_form(A, B, C, D, limit=MODAL_CONDITION, balanced_rows=None):
    """The modal form of the state-scaled ``(A, B, C, D)`` and its scaling, or None.

    Parameters
    ----------
    A, B, C, D : ndarray
        The realisation.
    limit : float
        Largest accepted condition number of the eigenvectors (LAPACK's 1-norm estimate).
    balanced_rows : array_like of int, optional
        The rows of ``C`` the scaling balances (default: all); the others are
        scaled alike. Outputs a caller adds to a realisation that another also
        decomposes (the H2 curves' energy outputs, to a robustness grid's plant)
        then leave the scaled ``A``, and so its decomposition
        (:func:`eigendecomposition`, computed once for equal matrices), as the
        other's; and the balancing works on the smaller matrix.

    Returns
    -------
    (ModalResponse, t) or None
        The :class:`ModalResponse` of ``T^-1 A T, T^-1 B, C T, D`` (:func:`balance`, ``T =
        diag(t)``): a state ``x`` of ``A`` is ``t * (V z)`` for the modal coordinates ``z``,
        ``V`` its :attr:`~ModalResponse.vectors`. None where the eigenvectors are ill
        conditioned (above ``limit``), defective or not finite.
    """
    A, B, C, D = (np.asarray(M, dtype=float) for M in (A, B, C, D))
    if balanced_rows is None:
        Ab, Bb, Cb, t = balance(A, B, C, scaling=True)
    else:
        Ab, Bb, _, t = balance(A, B, C[np.asarray(balanced_rows, dtype=int)], scaling=True)
        Cb = C * t[None, :]
    modal = ModalResponse.from_eigen(Ab, Bb, Cb, D, *eigendecomposition(Ab), limit=limit)
    return None if modal is None else (modal, t)


def frequency_model(A, B, C, D):
    """An evaluator of ``G(j omega)`` for sweeps: the modal sum when the (state-scaled)
    eigenvectors are well conditioned, else the complex Schur form.

    Returns an object with ``.response(omega)`` (shape ``(len(omega), p, m)``) and
    ``.poles``.

    Raises
    ------
    StudyError
        For matrices whose sizes do not fit together (:func:`~sawblade.lti.statespace.check_realisation`).
    """
    A, B, C, D = check_realisation(A, B, C, D, "frequency_model")
    if A.shape[0]:
        Ab, Bb, Cb = balance(A, B, C)
        modal = ModalResponse.of(Ab, Bb, Cb, D)
        if modal is not None:
            return modal
    return SchurResponse(A, B, C, D)
