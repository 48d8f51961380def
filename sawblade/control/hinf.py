"""H-infinity synthesis (SLICOT SB10AD) with every candidate checked independently.

As MODEL.md section 6 warns, SB10AD can report a ``gamma`` below what its own
controller achieves, and near-optimal controllers can destabilise lightly damped
plants. So the lower LFT is formed here, its poles are computed, and its
H-infinity norm comes from :func:`sawblade.lti.hinf_norm`. A ``gamma`` counts as
*verified* when the central controller SB10AD builds for it (``job = 4``)
stabilises the loop and achieves at most ``gamma``. ``gamma_min`` is the smallest
verified ``gamma``, found by bisection between SLICOT's own estimate
(``gamma_reported``) and the first verified value above it, and the design uses
``gamma = factor * gamma_min`` (backed off in steps of 10 % until verified).
Controllers are for ``u = -K y``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..bounds import check_number
from ..errors import NumericalError, SawbladeWarning, warn
from ..lti.loops import lft_matrices
from ..lti.norms import hinf_norm
from ..lti.scaling import modal_balanced
from ..lti.stability import is_stable
from ..lti.statespace import statespace
from .standard import check_standard, partition

__all__ = ["HinfResult", "hinf"]


@dataclass(frozen=True, eq=False)
class HinfResult:
    """An H-infinity design, checked independently of SLICOT.

    Attributes
    ----------
    K : control.StateSpace
        Controller for ``u = -K y``.
    gamma : float
        The bound the controller was built for (``factor * gamma_min``, or the
        ``gamma`` asked for, backed off until verified).
    gamma_min : float
        The smallest verified ``gamma`` (within ``tolerance``).
    gamma_reported : float
        SLICOT SB10AD's estimate of the optimum; it may lie below anything
        achievable.
    achieved : float
        ``||F_l(P, K)||_inf`` recomputed by :func:`sawblade.lti.hinf_norm`.
    omega : float
        Frequency of that peak [rad/s].
    closed_loop_poles : ndarray
    stable : bool
    attempts : tuple of (float, float or None)
        Every ``gamma`` tried and the norm its controller achieved (None: SB10AD
        found no controller, inf: unstable loop).
    """

    K: object
    gamma: float
    gamma_min: float
    gamma_reported: float
    achieved: float
    omega: float
    closed_loop_poles: np.ndarray
    stable: bool
    attempts: tuple = ()


def hinf(GP, factor=1.1, gamma=None, tolerance=0.02):
    """H-infinity controller of a generalised plant (SLICOT SB10AD), verified, for ``u = -K y``.

    Parameters
    ----------
    GP : GeneralizedPlant
        With ``D12`` of full column rank and ``D21`` of full row rank.
    factor : float
        ``gamma / gamma_min`` of the design, >= 1.
    gamma : float, optional
        A bound to design for instead of ``factor * gamma_min``; backed off
        (with a :class:`~sawblade.errors.SawbladeWarning`) if it cannot be verified.
    tolerance : float
        Relative accuracy of the bisection for ``gamma_min``, in ``(0, 1)``.

    Returns
    -------
    HinfResult

    Notes
    -----
    A ``gamma`` is verified when SB10AD's central controller for it
    (``job = 4``) stabilises the loop (poles of the lower LFT formed here)
    and ``hinf_norm(F_l(P, K)) <= gamma (1 + 1e-6)``. Bisection (on a
    logarithmic scale) between SB10AD's optimum estimate and the first
    verified ``gamma`` above it (``1.5``-fold steps) gives ``gamma_min``.

    Raises
    ------
    NumericalError
        If the plant is not stabilisable or detectable, or no ``gamma`` up to
        ``1e6`` times SLICOT's estimate can be verified.
    """
    from slycot import sb10ad


    factor = check_number("factor", factor, 1.0)
    tolerance = check_number("tolerance", tolerance, 0.0, 1.0, low_open=True, high_open=True)
    if gamma is not None:
        check_number("gamma", gamma, 0.0, low_open=True)
    A, B, C, D, nw, nu, nz, ny = partition(GP)
    n = A.shape[0]
    At, Bt, Ct, _ = modal_balanced(A, B, C)
    check_standard(At, Bt, Ct, D, nw, nu, nz, ny, "hinf")
    args = (n, nw + nu, nz + ny, nu, ny)
    attempts = []

    def attempt(g):
        try:
            out = sb10ad(*args, float(g), At.copy(order="F"), Bt.copy(order="F"), Ct.copy(order="F"),
                         D.copy(order="F"), job=4)
        except Exception:  # SB10AD: no stabilising controller for this gamma
            attempts.append((float(g), None))
            return None
        K = statespace(out[1], out[2], -np.asarray(out[3]), -np.asarray(out[4]))
        Acl, Bcl, Ccl, Dcl = lft_matrices(At, Bt, Ct, D, nw, nz, K, -1)
        poles = np.linalg.eigvals(Acl)
        if not is_stable(poles):
            attempts.append((float(g), math.inf))
            return None
        norm, omega = hinf_norm(statespace(Acl, Bcl, Ccl, Dcl))
        attempts.append((float(g), float(norm)))
        if not norm <= g * (1.0 + 1e-6):
            return None
        return K, float(norm), float(omega), poles

    try:
        out = sb10ad(*args, 1e8, At.copy(order="F"), Bt.copy(order="F"), Ct.copy(order="F"), D.copy(order="F"),
                     job=1)
        reported = float(out[0])
    except Exception as exc:
        raise NumericalError(f"H-infinity synthesis (SLICOT SB10AD) found no controller: {str(exc).strip()}") from None

    def first_verified(start, step=1.5):
        g = start
        while g <= 1e6 * max(reported, 1e-12):
            found = attempt(g)
            if found is not None:
                return g, found
            g *= step
        tried = ", ".join(f"{a:.4g}" + ("" if b is None else f" -> {b:.4g}") for a, b in attempts[-6:])
        raise NumericalError(f"H-infinity synthesis: no gamma between {start:.4g} and {g / step:.4g} gives a "
                             f"controller that stabilises the loop and achieves its bound (SLICOT reported "
                             f"gamma = {reported:.4g}; tried {tried})")

    low = reported
    high, best = first_verified(max(reported, 1e-12) * (1.0 + 1e-3))
    for _ in range(40):
        if high / low <= 1.0 + tolerance:
            break
        middle = math.sqrt(low * high)
        found = attempt(middle)
        if found is None:
            low = middle
        else:
            high, best = middle, found
    gamma_min = high
    target = factor * gamma_min if gamma is None else float(gamma)
    if math.isclose(target, gamma_min):
        chosen, result = gamma_min, best
    else:
        result = attempt(target)
        chosen = target
        if result is None:
            chosen, result = first_verified(target * 1.1, step=1.1)
            warn(f"H-infinity: gamma = {target:.6g} could not be verified (its controller does not "
                 f"stabilise the loop or exceeds the bound); backed off to {chosen:.6g}",
                 SawbladeWarning, stacklevel=2)
    gamma_min = min(gamma_min, chosen)
    K, achieved, omega, _ = result
    if reported < (1.0 - tolerance) * gamma_min:
        warn(f"H-infinity: SLICOT reported an optimal gamma of {reported:.6g}, but its controllers only "
             f"verify from gamma = {gamma_min:.6g} (MODEL.md section 6); using the verified values",
             SawbladeWarning, stacklevel=2)
    poles = np.linalg.eigvals(lft_matrices(At, Bt, Ct, D, nw, nz, K, -1)[0])
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    return HinfResult(K=K, gamma=float(chosen), gamma_min=float(gamma_min), gamma_reported=reported,
                      achieved=achieved, omega=omega, closed_loop_poles=poles, stable=is_stable(poles),
                      attempts=tuple(attempts))
