"""Classical gain and phase margins and the disk margin of a loop, every crossing counted.

The margins measure how far a *stable* loop is from instability; for an
unstable loop they do not apply, and :func:`loop_margins` reports instead the
gain factors ``k > 0`` for which ``u = -k K y`` would be stable
(:func:`stabilising_gains`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import NumericalError, SawbladeWarning, StudyError, collecting, warn
from ..lti.cache import poles
from ..lti.frequency import frequency_model
from ..lti.loops import closed_loop_poles
from ..lti.norms import hinf_norm
from ..lti.stability import is_stable
from ..lti.statespace import as_statespace, matrices, statespace

__all__ = ["loop_margins", "classical_margins", "disk_margins", "stabilising_gains", "format_gain_ranges"]


def classical_margins(loop, omega):
    """Gain and phase margins of a SISO loop from its crossings, every crossing considered.

    Crossings are bracketed on the grid ``omega`` and bisected on the exact
    response. The phase margin is the smallest angle [deg] between ``L(j w_c)``
    and -1 over the gain crossovers ``|L| = 1`` (angles taken modulo 360
    degrees, so a loop whose phase has wound past -180 degrees several times
    is not reported with a spurious negative margin); the gain margin is the
    smallest factor ``1 / |L(j w_p)| > 1`` over the phase crossovers (``L``
    real and negative), ``w = 0`` and ``w = inf`` (a negative static gain or
    feedthrough) included: there a real pole crosses, through the origin or
    through infinity.
    """
    model = frequency_model(*matrices(loop))

    def L(w):
        return model.response(w)[:, 0, 0]

    Lw = L(omega)
    out = {}
    wc = _crossings(lambda w: np.abs(L(w)) - 1.0, omega, np.abs(Lw) - 1.0)
    if wc.size:
        out["phase_margin_deg"] = float(np.min(180.0 - np.degrees(np.abs(np.angle(L(wc))))))
    else:
        out["phase_margin_deg"] = None
    wp = _crossings(lambda w: L(w).imag, omega, Lw.imag)
    with np.errstate(all="ignore"):
        ends = np.array([L(np.zeros(1))[0], np.asarray(matrices(loop)[3]).item()], dtype=complex)
    values = np.concatenate([L(wp) if wp.size else np.zeros(0, dtype=complex), ends[np.isfinite(ends)]])
    factors = 1.0 / np.abs(values[values.real < 0])
    factors = factors[factors > 1.0]
    out["gain_margin"] = float(np.min(factors)) if factors.size else None
    return out


def _crossings(g, w, values):
    """Zeros of ``g``: grid points where ``values = g(w)`` is exactly zero, and the sign changes of
    ``values`` between grid points, bisected (50 steps)."""
    sign = np.sign(values)
    k = np.flatnonzero(sign[:-1] * sign[1:] < 0)
    lo, hi = w[k], w[k + 1]
    for _ in range(50):
        mid = np.where(lo > 0, np.sqrt(np.abs(lo * hi)), 0.5 * (lo + hi))
        left = np.sign(g(mid)) == np.sign(g(lo))
        lo, hi = np.where(left, mid, lo), np.where(left, hi, mid)
    return np.sort(np.concatenate([0.5 * (lo + hi), w[sign == 0]]))


def _frequency_grid(P, K):
    found = np.abs(np.concatenate([poles(P), poles(K)]))   # (the plant's as its other sections have them)
    found = found[found > 0]
    low, high = (found.min() / 10, found.max() * 10) if found.size else (1e-2, 1e5)
    return np.unique(np.concatenate([np.geomspace(low, high, 3000), found]))


def _scaled(K, k):
    A, B, C, D = matrices(K)
    return statespace(A, B, k * C, k * D)


def stabilising_gains(P, K, omega=None):
    """The gain factors ``k > 0`` for which ``u = -k K y`` stabilises ``P`` (SISO loops).

    As ``k`` grows from 0, a closed-loop pole can cross the imaginary axis only
    where ``1 + k L(j w) = 0`` with ``L = K P``: at a phase crossover ``w_p``
    (``L(j w_p)`` real and negative, crossing at ``k = -1 / L(j w_p)``),
    including ``w = 0``, or, with a negative feedthrough ``L(inf)``, through
    infinity at ``k = -1 / L(inf)``. Between consecutive crossing gains the
    number of unstable closed-loop poles is constant; it is decided by the
    closed-loop poles at one gain inside each interval (the geometric
    midpoint; half the first crossing, twice the last). Adjacent stable
    intervals (a locus that touches the axis without crossing) are merged.

    Parameters
    ----------
    P, K : control.StateSpace
        SISO plant and controller.
    omega : ndarray, optional
        Frequency grid [rad/s] on which phase crossovers are bracketed (then
        bisected on the exact response); default: through the poles of ``P``
        and ``K``.

    Returns
    -------
    ranges : list of (float, float)
        The stabilising intervals ``(low, high)`` of ``k``, ascending, open at
        both ends (``high`` may be ``inf``; ``low`` is 0 when small gains
        stabilise, i.e. when the open loop is stable); empty when no ``k > 0``
        stabilises.
    crossings : ndarray
        The crossing gains, ascending.
    """
    if P.ninputs != 1 or P.noutputs != 1 or K.ninputs != 1 or K.noutputs != 1:
        raise StudyError(f"stabilising_gains: P has {P.noutputs} output(s) and {P.ninputs} input(s), K {K.noutputs} "
                         f"and {K.ninputs}: SISO loops only (loop_margins gives the disk margin of a MIMO loop)")
    if omega is None:
        omega = _frequency_grid(P, K)
    ranges, gains = _gain_ranges(P, K, omega)
    # k = 1, the loop as designed, checked on its own: a verdict that contradicts the ranges means the
    # grid missed a pair of crossings; one retry on a ten times finer grid, then a warning
    if not np.any(np.abs(gains - 1.0) < 1e-9):
        stable = is_stable(closed_loop_poles(P, K))
        if stable != any(lo < 1.0 < hi for lo, hi in ranges):
            fine = np.geomspace(omega[omega > 0].min(), omega.max(), 10 * omega.size)
            ranges, gains = _gain_ranges(P, K, np.unique(np.concatenate([omega, fine])))
            if stable != any(lo < 1.0 < hi for lo, hi in ranges):
                warn("stabilising gain ranges: the loop at k = 1 contradicts them (a crossing of the "
                     "imaginary axis was missed); treat them with care", SawbladeWarning, stacklevel=2)
    return ranges, gains


def _gain_ranges(P, K, omega):
    import control as ct

    loop = ct.series(P, K)
    model = frequency_model(*matrices(loop))

    def L(w):
        return model.response(w)[:, 0, 0]

    with np.errstate(all="ignore"):
        Lw = L(omega)
        wp = _crossings(lambda w: L(w).imag, omega, Lw.imag)
        values = [complex(v) for v in L(wp)] if wp.size else []
        values.append(complex(L(np.array([0.0]))[0]))
        values.append(complex(np.asarray(matrices(loop)[3]).item()))
    gains = [-1.0 / v.real for v in values if np.isfinite(v.real) and v.real < 0]
    gains = np.unique(np.array([g for g in gains if np.isfinite(g) and g > 0]))
    edges = np.concatenate([[0.0], gains, [math.inf]])
    ranges = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        if lo == 0.0 and math.isinf(hi):
            k = 1.0
        elif lo == 0.0:
            k = 0.5 * hi
        elif math.isinf(hi):
            k = 2.0 * lo
        else:
            k = math.sqrt(lo * hi)
        if _stable_with(P, K, k):
            if ranges and ranges[-1][1] == lo:
                ranges[-1] = (ranges[-1][0], float(hi))
            else:
                ranges.append((float(lo), float(hi)))
    return ranges, gains


def _stable_with(P, K, k):
    """Whether ``u = -k K y`` stabilises ``P``; False where ``k K`` is so large that the loop's matrices overflow
    (a factor of 1e200 on a controller of gain 1e-100: no gain anyone applies)."""
    scaled = _scaled(K, k)
    if not (np.all(np.isfinite(scaled.C)) and np.all(np.isfinite(scaled.D))):
        return False  # k K overflowed
    try:
        return is_stable(closed_loop_poles(P, scaled))
    except (np.linalg.LinAlgError, NumericalError):
        return False


def format_gain_ranges(ranges):
    """``stabilising_gain_range`` in words: ``"(0, 0.5037)"``, ``"(0.3, 0.5) or (2, inf)"``, ``"none"``."""
    if ranges is None:
        return "not computed (MIMO loop)"
    if not ranges:
        return "none"
    return " or ".join(f"({lo:.4g}, {hi:.4g})" for lo, hi in ranges)


def loop_margins(P, K):
    """Classical and disk margins of the loop ``L = K P`` broken at the plant input.

    Parameters
    ----------
    P : control.StateSpace or control.TransferFunction
        The plant.
    K : control.StateSpace, control.TransferFunction or array_like
        The controller of ``u = -K y``, or a static gain matrix.

    Returns
    -------
    dict
        ``stable``: whether ``u = -K y`` stabilises ``P`` (closed-loop poles).
        ``stabilising_gain_range`` (SISO loops): the intervals ``[low, high]``
        of gain factors ``k > 0`` for which ``u = -k K y`` is stable (see
        :func:`stabilising_gains`; ``high`` may be ``inf``, empty: none); None
        for MIMO loops. For a stable loop: ``gain_margin`` [-] and
        ``phase_margin_deg`` [deg] (SISO loops, see :func:`classical_margins`;
        None where the loop never crosses), and the balanced disk margin
        ``disk_margin`` with its ``disk_gain_margin`` [-] and
        ``disk_phase_margin_deg`` [deg] (any loop, :func:`disk_margins`). For an
        unstable loop these margins do not apply and are None; ``margins_note``
        says so.
    """
    import control as ct

    loop_poles = closed_loop_poles(P, K)  # first: it refuses a P or K that is not a system, or sizes that differ
    # a static gain (K = [[1.0]], as closed_loop_poles takes it) as a system: before, ct.series failed on it
    P, K = as_statespace(P, "P"), as_statespace(K, "K")
    loop = ct.series(P, K)  # K P: plant input to plant input
    omega = _frequency_grid(P, K)
    out = dict.fromkeys(("gain_margin", "phase_margin_deg", "disk_margin", "disk_gain_margin",
                         "disk_phase_margin_deg", "stabilising_gain_range"))
    stable = bool(is_stable(loop_poles))
    out["stable"] = stable
    siso = loop.ninputs == 1 and loop.noutputs == 1
    if siso:
        with np.errstate(all="ignore"):
            ranges, _ = stabilising_gains(P, K, omega)
        out["stabilising_gain_range"] = [list(r) for r in ranges]
    with np.errstate(all="ignore"), collecting():  # silent, as before: numpy's and sawblade's warnings
        if not stable:
            out["margins_note"] = ("the closed loop is unstable: the classical and disk margins do not apply; "
                                   "stabilising_gain_range gives the gain factors k of u = -k K y that would "
                                   "stabilise it" if siso else "the closed loop is unstable: the margins do not apply")
            return out
        if siso:
            out.update(classical_margins(loop, omega))
        out.update(disk_margins(loop))
    return out


def disk_margins(loop):
    """Balanced (skew 0) disk margin of ``L`` in negative feedback, certified.

    ``alpha = 1 / ||S - I/2||_inf`` with ``S = (I + L)^-1`` (simultaneous
    perturbations at every loop channel for MIMO), the H-infinity norm by
    :func:`sawblade.robust.hinf_norm`; the loop tolerates gains in
    ``[(1 - alpha/2) / (1 + alpha/2), (1 + alpha/2) / (1 - alpha/2)]`` and
    phase changes up to ``2 atan(alpha / 2)``. (python-control's
    ``disk_margins`` samples a frequency grid and can miss the sharp
    resonances of a lightly damped loop: on the narrow rig it reported 1.87
    for a loop that goes unstable at a gain of 1.74.)
    """
    import control as ct


    m = loop.ninputs
    S = ct.feedback(ct.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.eye(m)), loop)
    S = ct.ss(S.A, S.B, S.C, S.D - 0.5 * np.eye(m))
    norm, _ = hinf_norm(S)
    if not np.isfinite(norm) or norm <= 0:
        return {}
    alpha = 1.0 / norm
    gain = (1 + alpha / 2) / (1 - alpha / 2) if alpha < 2 else math.inf
    return {"disk_margin": float(alpha), "disk_gain_margin": float(gain),
            "disk_phase_margin_deg": float(np.degrees(2 * math.atan(alpha / 2)))}
