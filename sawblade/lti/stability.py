"""One rule for "is it stable": the band around the imaginary axis in which an eigenvalue counts as on it.

An eigenvalue ``lam`` of a matrix of 1-norm ``scale`` is on the imaginary axis when

    |Re lam| <= AXIS_RTOL max(|lam|, 1 rad/s) + AXIS_ATOL scale,

i.e. damping ratios below 1e-9 count as zero, real parts below 1e-9 1/s too, and
so do real parts at the rounding level of the matrix they came from. Stable
means every eigenvalue strictly left of that band. (This is the strictest of the
rules the package used before it had one; blade models have no eigenvalues below
1 rad/s except rigid-body and integrator modes, which it treats as marginal.)
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..bounds import brief, check_number
from ..errors import NumericalError, StudyError
from .cache import ArrayCache
from .statespace import describe_mode

__all__ = ["AXIS_RTOL", "AXIS_ATOL", "axis_band", "stability_slack", "is_stable", "on_axis", "right_of_axis", "on_or_right_of_axis",
           "pbh_test"]

#: Relative half-width of the imaginary-axis band (a damping ratio).
AXIS_RTOL = 1e-9
#: Absolute half-width of the band, per unit 1-norm of the matrix the eigenvalues came from.
AXIS_ATOL = 1e3 * np.finfo(float).eps
#: Below this modulus [rad/s] the band's relative part stops shrinking.
AXIS_FLOOR = 1.0


def _poles(poles):
    """``poles`` as a complex array, else a one-line :class:`StudyError` (before, a string ended in numpy's
    ``ValueError``: "complex() arg is a malformed string")."""
    try:
        if isinstance(poles, (str, bytes)):
            raise TypeError
        return np.asarray(poles, dtype=complex)
    except (TypeError, ValueError):
        raise StudyError(f"poles = {brief(poles)}: expected eigenvalues, a sequence of (complex) numbers") from None


def _scale(scale):
    """``scale`` as a float array if it is a 1-norm: finite and >= 0 (one number, or one per pole), else a
    one-line :class:`StudyError` (before, NaN made every pole unstable and a negative one narrowed the band
    below the rounding, or past the axis, without a word)."""
    if type(scale) is float and 0.0 <= scale < np.inf:   # the usual case, at once
        return np.asarray(scale)
    if isinstance(scale, (str, bytes)) or np.ndim(scale) == 0:
        value = scale.item() if isinstance(scale, np.ndarray) else scale
        return np.asarray(check_number("scale", value, 0.0, why="the 1-norm of the matrix the poles came from"))
    try:
        values = np.asarray(scale, dtype=float)
    except (TypeError, ValueError):
        raise StudyError(f"scale = {brief(scale)}: expected a 1-norm, a number >= 0 (or one per pole)") from None
    bad = ~(np.isfinite(values) & (values >= 0))
    if np.any(bad):
        raise StudyError(f"scale: {values[bad][0]:g} at index {int(np.argmax(bad))}; allowed range is [0, inf) "
                         "(the 1-norm of the matrix each pole came from)")
    return values


def _band(poles, scale):
    """:func:`axis_band` of poles and a scale already checked (:func:`_poles`, :func:`_scale`)."""
    return AXIS_RTOL * np.maximum(np.abs(poles), AXIS_FLOOR) + AXIS_ATOL * scale


def axis_band(poles, scale=0.0):
    """Half-width [1/s] of the band around the imaginary axis in which each of ``poles`` counts as on it.

    ``scale`` is the 1-norm of the matrix the poles are eigenvalues of (0 when unknown), or one such scale per
    pole (the rounding each carries, where a solver knows it: :attr:`sawblade.modes.Modes.rounding_scale`).

    Raises
    ------
    StudyError
        For poles that are not numbers, or a ``scale`` that is not finite and >= 0 (every function here checks
        its arguments so).
    """
    return _band(_poles(poles), _scale(scale))


def stability_slack(poles, scale=0.0):
    """How far [1/s] each pole lies left of the imaginary-axis band (positive: the stable side)."""
    poles = _poles(poles)
    return -(poles.real + _band(poles, _scale(scale)))


def is_stable(poles, scale=0.0):
    """All poles strictly left of the imaginary-axis band (no poles: stable)."""
    poles, scale = _poles(poles), _scale(scale)
    return bool(poles.size == 0 or np.all(-(poles.real + _band(poles, scale)) > 0))


def on_axis(poles, scale=0.0):
    """Which poles lie in the imaginary-axis band (boolean array)."""
    poles = _poles(poles)
    return np.abs(poles.real) <= _band(poles, _scale(scale))


def right_of_axis(poles, scale=0.0):
    """Which poles lie strictly right of the imaginary-axis band (boolean array)."""
    poles = _poles(poles)
    return poles.real > _band(poles, _scale(scale))


def on_or_right_of_axis(poles, scale=0.0):
    """Which poles are not stable: in the band or right of it (boolean array)."""
    poles = _poles(poles)
    return poles.real >= -_band(poles, _scale(scale))


#: the left and right eigenvectors of the plants tested (a plant is tested from its inputs and its outputs,
#: and again by each design of a study): one decomposition per matrix
_EIGENVECTORS = ArrayCache(4)


def _both_eigenvectors(A):
    return scipy.linalg.eig(A, left=True, right=True)


def pbh_test(A, M, *, columns, region, failure):
    """PBH test of the modes of ``A`` in ``region`` against an input (or output) matrix ``M``.

    ``columns=True`` tests controllability from ``M`` (``w^H M != 0`` for every
    left eigenvector ``w``), else observability (``M v != 0`` for every right
    eigenvector ``v``). A repeated eigenvalue is tested on its whole
    eigenspace: the smallest singular value of ``W^H M`` (``M V``), with ``W``
    (``V``) an orthonormal basis of the eigenvectors, relative to ``||M||``,
    must exceed 1e-10. Raises NumericalError with ``failure`` formatted with
    the mode's description. The eigendecomposition of ``A`` is computed once
    for equal matrices (:class:`sawblade.lti.cache.ArrayCache`): testing a
    plant from both sides, or again, costs one.
    """
    n = A.shape[0]
    if n == 0:
        return
    scale = max(np.linalg.norm(A, 1), np.finfo(float).tiny)
    size = max(np.linalg.norm(M, 2), np.finfo(float).tiny)
    lam, left, right = _EIGENVECTORS.get(_both_eigenvectors, np.asarray(A))   # (read, never modified)
    pick = on_or_right_of_axis(lam, scale) if region == "closed right half plane" else on_axis(lam, scale)
    for i in np.flatnonzero(pick):
        if lam[i].imag < 0:
            continue
        cluster = np.abs(lam - lam[i]) <= 1e-8 * max(abs(lam[i]), 1e-8 * scale)
        basis = scipy.linalg.orth(left[:, cluster] if columns else right[:, cluster])
        X = basis.conj().T @ M if columns else M @ basis
        values = np.linalg.svd(X, compute_uv=False)
        smallest = values[-1] if values.size == basis.shape[1] else 0.0
        if smallest <= 1e-10 * size:
            raise NumericalError(failure.format(mode=describe_mode(lam[i]), test=f"PBH test on its eigenvector: "
                                                f"{smallest / size:.2g} of the matrix norm"))
