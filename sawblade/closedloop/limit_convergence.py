"""Has a stability limit converged in the number of terms? The same loop's limit on the refined model.

A Ritz model's stability limit carries the discretisation error of the modes
that decide it, and with a controller also of the modes it spills over into;
the closed loop's limit can lag the open loop's convergence by percents. The
check here finds the limit of the same loop (the same fixed controller, the
same actuators and sensors) on :func:`sawblade.convergence.refined_model`, the
model refined everywhere that the band's error estimate uses, by the same
scan and bisection (:func:`~sawblade.closedloop.limits.stability_limit`)
started in a window around the model's own limit, and states how far it moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..bounds import check_bisection_tolerance, check_number, in_threads
from ..errors import StudyError
from ..convergence import refined_model
from .limits import stability_limit

__all__ = ["LIMIT_CONVERGENCE", "RefinedLimit", "refined_limit", "refined_limits"]

#: A limit counts as converged when the refined model's moves it by less than this (relative).
LIMIT_CONVERGENCE = 0.01

# The first window around the model's limit (relative half-width), how often it may grow (x 4 each time)
# and the scan points in it; the bisection stops at a twentieth of the convergence threshold.
_WINDOW, _GROWTHS, _SAMPLES = 0.05, 4, 3


@dataclass(frozen=True)
class RefinedLimit:
    """A loop's stability limit on the refined model, against the model's own.

    Attributes
    ----------
    limit : float
        The model's own limit [SI units of the parameter].
    refined : float
        The limit on the refined model; ``inf`` when stable up to the range's
        upper end, the range's lower end when unstable there already; ``nan``
        when the search window stopped growing without a crossing.
    change : float
        ``refined / limit - 1``; ``inf`` when the refined model is stable up
        to the upper end (or, with ``limit = 0``, any move).
    converged : bool
        ``|change| < threshold``.
    threshold : float
        The relative move allowed.
    terms : int or tuple of int
        The refined model's terms.
    kind : str or None
        The refined model's instability: ``"flutter"`` or ``"divergence"``.
    frequency_hz : float or None
        Its frequency [Hz].
    evaluations : int
        Spectra of the refined loop computed.
    """

    limit: float
    refined: float
    change: float
    converged: bool
    threshold: float
    terms: object
    kind: str | None
    frequency_hz: float | None
    evaluations: int

    @property
    def terms_text(self):
        """The refined model's terms in words: ``"24 x 12"``."""
        return " x ".join(str(t) for t in self.terms) if isinstance(self.terms, tuple) else str(self.terms)

    def text(self, units=""):
        """One phrase: ``"37.7 kN/m on the refined model (24 x 12 terms, -1.1 %)"``-like."""
        terms = self.terms_text
        unit = f" {units}" if units else ""
        if math.isnan(self.refined):
            return f"no crossing found near it on the refined model ({terms} terms)"
        if not math.isfinite(self.refined):
            return f"stable up to the range's end on the refined model ({terms} terms)"
        change = f"{100 * self.change:+.2g} %" if math.isfinite(self.change) else "moved"
        return f"{self.refined:.6g}{unit} on the refined model ({terms} terms, {change})"


def refined_limit(model, parameter, K, limit, lower, upper, tolerance=1e-4, margin=0.0,
                  threshold=LIMIT_CONVERGENCE, fine=None, progress=False):
    """The same loop's stability limit on the model refined everywhere.

    Parameters
    ----------
    model : ParametricSystem
        The model whose limit ``limit`` is (with its actuators and sensors
        when ``K`` is given).
    parameter : str
        The affine parameter of the limit (``load.0.value`` [N/m], ``tension``
        [N]...).
    K : control.StateSpace or None
        The fixed controller (``u = -K y``); None for the open loop.
    limit : float
        The model's limit (:attr:`StabilityLimit.limit`), finite, in ``[lower, upper]``.
    lower, upper : float
        The range searched [SI units of the parameter].
    tolerance : float
        The model's bisection tolerance (relative); the refined limit is found
        to the larger of it and ``threshold / 20``.
    margin : float
        Decay rate required [1/s], as for the model's limit.
    threshold : float
        Relative move below which the limit counts as converged, in ``(0, 1]``.
    fine : ParametricSystem, optional
        The refined model, if already built (:func:`sawblade.convergence.refined_model`).
    progress : bool or str
        Progress bars on stderr (a string: their title).

    Returns
    -------
    RefinedLimit

    Raises
    ------
    StudyError
        For a ``limit`` that is not finite or leaves ``[lower, upper]``, ``upper`` not above ``lower``, or a
        ``tolerance``, ``margin`` or ``threshold`` out of its range (NaN included), naming the argument, the value
        and the range, as :func:`~sawblade.closedloop.limits.stability_limit` does.

    Notes
    -----
    The search starts in ``limit (1 -/+ 0.05)`` (within ``[lower, upper]``)
    and moves the window outwards, four times wider each time, while the
    refined loop is stable (or unstable) over all of it. A crossing of the
    refined loop far below the model's limit, behind a stable stretch, is
    not looked for: the check measures how far this limit moves.
    """
    # before, a bare ValueError for an infinite limit, and NaN or out-of-range arguments taken (as in stability_limit)
    lower, upper = check_number("lower", lower), check_number("upper", upper)
    if not upper > lower:
        raise StudyError(f"refined_limit: upper = {upper:g} must exceed lower = {lower:g}")
    limit = check_number("limit", limit, lower, upper, why="the model's limit: a crossing in the range searched")
    tolerance = check_bisection_tolerance("tolerance", tolerance)
    margin = check_number("margin", margin, 0.0, unit="1/s")
    threshold = check_number("threshold", threshold, 0.0, 1.0, low_open=True, why="a relative move")
    fine = refined_model(model) if fine is None else fine
    width = _WINDOW * max(abs(limit), (upper - lower) * 1e-3)
    lo, hi = max(lower, limit - width), min(upper, limit + width)
    tol = max(tolerance, threshold / 20.0)
    evaluations, found = 0, None
    for _ in range(_GROWTHS + 1):
        found = stability_limit(fine, parameter, K, upper=hi, lower=lo, tolerance=tol, samples=_SAMPLES,
                                margin=margin, progress=progress)
        evaluations += found.evaluations
        width *= 4.0
        if found.status == "crossing" or (found.status == "unstable at lower" and lo <= lower) or \
                (found.status == "stable over the range" and hi >= upper):
            break
        if found.status == "unstable at lower":
            lo, hi = max(lower, limit - width), lo
        else:
            lo, hi = hi, min(upper, limit + width)
    settled = found.status == "crossing" or (found.status == "unstable at lower" and lo <= lower)
    if settled:
        refined = found.limit
    elif found.status == "stable over the range" and hi >= upper:
        refined = math.inf
    else:
        refined = math.nan        # the window grew four times and still holds no crossing
    if limit != 0.0 and math.isfinite(refined):
        change = refined / limit - 1.0
    else:
        change = 0.0 if refined == limit else math.inf
    return RefinedLimit(limit, refined, change, abs(change) < threshold, float(threshold), fine.discretisation.terms,
                        found.kind if settled else None, found.frequency_hz if settled else None, evaluations)


def refined_limits(model, parameter, loops, lower, upper, tolerance=1e-4, margin=0.0, threshold=LIMIT_CONVERGENCE,
                   progress=False):
    """:func:`refined_limit` of several loops on one refined model, in threads.

    Parameters
    ----------
    model, parameter, lower, upper, tolerance, margin, threshold
        As :func:`refined_limit`.
    loops : dict
        ``{name: (K, limit)}``: each loop's controller (None: open loop) and
        its limit on ``model``; loops whose limit is not finite are skipped.
    progress : bool or str
        Progress bars on stderr, one per loop (a string: the title they start with).

    Returns
    -------
    dict
        ``{name: RefinedLimit or None}`` in the order of ``loops`` (None: skipped).
    """
    fine = refined_model(model)
    names = [name for name, (_, limit) in loops.items() if math.isfinite(limit)]

    def one(name):
        K, limit = loops[name]
        label = f"{progress}: {name}: refined model" if isinstance(progress, str) else bool(progress)
        return refined_limit(model, parameter, K, limit, lower, upper, tolerance, margin, threshold, fine, label)

    found = dict(zip(names, in_threads(one, names)))
    return {name: found.get(name) for name in loops}
