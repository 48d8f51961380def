"""Actuator and sensor placement: the candidate position whose envelope design certifies best (issue #14 item 4).

For each candidate position of one collocated actuator-sensor pair
(:func:`sawblade.study.placement.placement_settings`), the study is rebuilt
with the pair there and screened first: a candidate on (or near) a node of a
stationary mode below the model's converged band (``|phi_k(x)| / max |phi_k|
< node_tolerance``, :func:`sawblade.studies.design.nodal_ratios`) leaves that
mode nearly uncontrollable and unobservable, so it is not designed for. Every
other candidate gets the named ``kind = "envelope"`` design
(:func:`sawblade.studies.design.design`): the certified cutting-load limit
(``objective = "cutting_load"``, larger is better) or the worst-case peak
gain / H2 norm over the envelope (smaller is better; its deflections are at
the sensor points, so they move with the pair). The study's own position (the
thesis's collocated placement) is always evaluated, as the baseline.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError, StudyError

__all__ = ["PlacementCandidate", "Placement", "choose_placement", "format_placement"]


@dataclass(frozen=True)
class PlacementCandidate:
    """One position and what it gave.

    Attributes
    ----------
    at : float or tuple
        The position [m].
    baseline : bool
        The study's own position.
    screened : str or None
        Why it was not designed for (the mode whose node it sits on), else None.
    smallest_ratio : float
        ``min_k |phi_k(x)| / max |phi_k|`` over the screened modes.
    value : float
        The certified limit [SI] (``cutting_load``) or the worst objective
        (``peak_gain`` [m/N], ``h2``); nan when screened or when the design failed.
    certified : bool
    note : str
        A failed design's message, else "".
    controller : control.StateSpace or None
        The candidate's design (``u = -K y``).
    """

    at: object
    baseline: bool
    screened: str | None
    smallest_ratio: float
    value: float
    certified: bool
    note: str = ""
    controller: object = None


@dataclass(frozen=True)
class Placement:
    """The candidates, the modes screened and the best position.

    Attributes
    ----------
    objective : str
    candidates : list of PlacementCandidate
    best : PlacementCandidate or None
        The best certified one (None if none was).
    modes : int
        Stationary modes screened.
    band_rad_s : float or None
        The converged band's edge used to count them [rad/s] (None when ``modes`` was given).
    """

    objective: str
    candidates: list
    best: object
    modes: int
    band_rad_s: float | None

    def summary(self):
        """JSON-ready numbers."""
        def row(c):
            at = list(c.at) if isinstance(c.at, tuple) else c.at
            return {"at": at, "baseline": c.baseline, "screened": c.screened, "smallest_ratio": c.smallest_ratio,
                    "value": c.value, "certified": c.certified, "note": c.note}
        return {"objective": self.objective, "modes": self.modes, "band_rad_s": self.band_rad_s,
                "candidates": [row(c) for c in self.candidates], "best": None if self.best is None else row(self.best)}


def _moved(study, settings, at):
    """The study with actuator ``pair`` and its collocated sensor at ``at``."""
    from ..study.parse import parse_study

    data = copy.deepcopy(study.data)
    value = list(at) if isinstance(at, tuple) else at
    for section, index in (("actuator", settings["pair"]), ("sensor", settings["sensor"])):
        tables = data[section] if isinstance(data[section], list) else [data[section]]
        tables[index]["at"] = value
    return parse_study(data, source=f"{study.source} (pair at {at!r})")


def _screen_count(model, modes):
    """How many stationary modes to screen: ``modes``, or those below the converged band; and the band edge."""
    if modes is not None:
        return int(modes), None
    from ..convergence import estimated_band

    band = estimated_band(model)
    omega = model.stationary_modes(model.size)[0]
    return max(int(np.sum(np.asarray(omega) < band.frequency_rad_s)), 1), float(band.frequency_rad_s)


def choose_placement(study, settings=None):
    """Screen and design every candidate of ``[placement]``; the best certified one.

    Parameters
    ----------
    study : Study
        With a ``[placement]`` table (or give ``settings``).
    settings : dict, optional
        As :func:`sawblade.study.placement.placement_settings` returns.

    Returns
    -------
    Placement
    """
    from ..study.controllers import controller_settings, controller_table
    from ..study.placement import placement_settings
    from .design import design, nodal_ratios

    settings = settings or placement_settings(study)
    if settings is None:
        raise StudyError(f"{study.source}: no [placement] table (candidates = [...], controller = NAME)")
    objective = controller_settings(controller_table(study, settings["controller"]), study.source)["objective"]
    larger = objective == "cutting_load"
    own = study.actuators[settings["pair"]].at
    points = list(settings["candidates"])
    if not any(np.allclose(np.atleast_1d(p), np.atleast_1d(own)) for p in points):
        points.append(own)
    count, band = _screen_count(study.model(), settings["modes"])
    rows = []
    for at in points:
        moved = _moved(study, settings, at)
        model = moved.model()
        omega, ratios = nodal_ratios(model, [at], count)
        ratio = ratios[0]
        baseline = bool(np.allclose(np.atleast_1d(at), np.atleast_1d(own)))
        k = int(np.argmin(ratio))
        if ratio[k] < settings["node_tolerance"]:
            reason = (f"on a node of stationary mode {k + 1} ({omega[k] / (2 * math.pi):.4g} Hz): |phi(x)| / max "
                      f"|phi| = {ratio[k]:.2g} < {settings['node_tolerance']:g}")
            rows.append(PlacementCandidate(at, baseline, reason, float(ratio[k]), math.nan, False))
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = design(moved, settings["controller"])
        except (StudyError, NumericalError) as error:     # a failed design is a result of the candidate
            rows.append(PlacementCandidate(at, baseline, None, float(ratio[k]), math.nan, False, str(error)))
            continue
        value = result.details["limit"] if larger else result.details["worst_value"]
        rows.append(PlacementCandidate(at, baseline, None, float(ratio[k]), float(value),
                                       bool(result.details["certified"]), "", result.controller))
    good = [r for r in rows if r.certified and math.isfinite(r.value)]
    best = (max if larger else min)(good, key=lambda r: r.value) if good else None
    return Placement(objective, rows, best, count, band)


def format_placement(result):
    """The candidates as fixed-width text."""
    head = f"{'position [m]':<22} {'value':>13} {'certified':>9}  note"
    lines = [head, "-" * len(head)]
    for c in result.candidates:
        at = f"({c.at[0]:g}, {c.at[1]:g})" if isinstance(c.at, tuple) else f"{c.at:g}"
        at += " (study)" if c.baseline else ""
        note = c.screened or c.note or ("best" if c is result.best else "")
        lines.append(f"{at:<22} {c.value:>13.6g} {str(c.certified):>9}  {note}")
    return "\n".join(lines)
