"""The Vinnicombe nu-gap and the chordal distance behind it.

Plants are python-control systems (continuous time); frequencies in rad/s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg

from ..bounds import check_flag
from ..lti.cache import ArrayCache
from ..lti.frequency import SchurResponse, check_frequencies, frequency_model, maximise, sweep_grid
from ..lti.scaling import balance
from ..lti.stability import axis_band
from ..lti.minimal import minimal_realization
from ..lti.statespace import block_diagonal, norm1, same_shape

__all__ = ["chordal_distance", "nugap"]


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
    R1, R2 = (SchurResponse(*M) for M in same_shape(P1, P2))
    w = check_frequencies(omega, infinite=True, bounded=False)   # before, NaN gave 0 and a word a ValueError
    return _kappa(R1.response(w), R2.response(w)).reshape(np.shape(omega))


class _Winding(NamedTuple):
    holds: bool          # the winding-number condition (given no zero of det on the axis)
    axis_zero: float     # frequency where det(I + P2^* P1) vanishes on the axis (nan: none)
    zeros: np.ndarray    # zeros of det(I + P2^~ P1), for the sweep


class _Side(NamedTuple):
    response: object     # frequency_model of the realization (modal sums where the eigenvectors allow)
    minimal: tuple       # (A, B, C) minimal (TB01PD) and balanced
    poles: np.ndarray    # eigenvalues of the minimal A
    zeros: np.ndarray    # invariant zeros (for the sweep)


def _side(A, B, C, D):
    """What :func:`nugap` needs of one plant alone (a grid's reference plant is the same at every point)."""
    Am, Bm, Cm = balance(*minimal_realization(A, B, C, D))
    poles = np.linalg.eigvals(Am) if Am.shape[0] else np.zeros(0, dtype=complex)
    R = frequency_model(A, B, C, D)
    return _Side(R, (Am, Bm, Cm), poles, _system_zeros(R.A, R.B, R.C, R.D))


#: each plant's side of the nu-gap, by the contents of its realization
_SIDES = ArrayCache(8)


def _winding_condition(M1, M2, S1, S2):
    """Vinnicombe's winding-number condition for ``(P1, P2)`` from their realizations (``S1``, ``S2``: their
    :func:`_side`).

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
    D1, D2 = M1[3], M2[3]
    (A1, B1, C1), (A2, B2, C2) = S1.minimal, S2.minimal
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
    poles = np.concatenate([S1.poles, -S2.poles])
    scale = max(norm1(Az), norm1(Ag), 1e-300)
    band_z = axis_band(z, scale)
    on_axis = np.abs(z.real) <= band_z
    rhp = int(np.count_nonzero(z.real > band_z))
    axis_zero = math.nan
    if np.any(on_axis):
        pool = list(poles[np.abs(poles.real) <= axis_band(poles, scale)])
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
    pencil_b = block_diagonal(np.eye(n), np.zeros((p, m)))
    try:
        z = scipy.linalg.eigvals(pencil_a, pencil_b)
    except (np.linalg.LinAlgError, ValueError):  # pragma: no cover
        return np.zeros(0, dtype=complex)
    z = z[np.isfinite(z)]
    return z[np.abs(z) < 1e12 * max(norm1(A), 1.0)]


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
    return_frequency = check_flag("return_frequency", return_frequency)
    M1, M2 = same_shape(P1, P2)
    S1, S2 = (_SIDES.get(_side, *M) for M in (M1, M2))
    R1, R2 = S1.response, S2.response
    winding = _winding_condition(M1, M2, S1, S2)

    def kappa(w):
        return _kappa(R1.response(w), R2.response(w))

    if not math.isnan(winding.axis_zero):
        gap, omega = 1.0, winding.axis_zero
    else:
        eigs = np.concatenate([R1.poles, R2.poles, S1.zeros, S2.zeros, winding.zeros])
        gap, omega = maximise(kappa, sweep_grid(eigs, points_per_decade=40), jump=0.01)
        at_inf = float(kappa([math.inf])[0])
        if at_inf > gap:
            gap, omega = at_inf, math.inf
        if gap >= 1.0 - 1e-10:  # det(I + P2^* P1) vanishes on the axis to rounding
            gap = 1.0
        elif not winding.holds:
            gap, omega = 1.0, math.nan
    gap = float(min(max(gap, 0.0), 1.0))
    return (gap, float(omega)) if return_frequency else gap
