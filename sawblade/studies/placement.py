"""Actuator and sensor placement: the candidate position whose envelope design certifies best (issue #14 item 4).

For each candidate position of one collocated actuator-sensor pair
(:func:`sawblade.study.placement.placement_settings`), the study is rebuilt
with the pair there and screened first: a candidate on (or near) a node of a
stationary mode below the model's converged band (``|phi_k(x)| / max |phi_k|
< node_tolerance``, :func:`sawblade.studies.designs.nodal_ratios`) leaves that
mode nearly uncontrollable and unobservable, so it is not designed for. Every
other candidate gets the named ``kind = "envelope"`` design
(:func:`sawblade.studies.designs.design`): the certified cutting-load limit
(``objective = "cutting_load"``, larger is better) or the worst-case peak
gain / H2 norm over the envelope (smaller is better; its deflections are at
the sensor points, so they move with the pair). The study's own position (the
thesis's collocated placement) is always designed, as the baseline, even when
it is near a node.

With ``path``, the results are written to a JSON file as each candidate
finishes, and a saved design is reused when its fingerprint (the study with the
pair moved, the controller designed, every controller table, the version) is unchanged and its content
matches the digest saved with it, so editing one candidate designs only that one
again, and a design edited by hand or damaged in the file is designed again.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError, StudyError
from ..files import write_text
from ..units import position_label, unit_label

__all__ = ["PlacementCandidate", "Placement", "choose_placement", "format_placement", "placement_section", "SHAPE_POINTS",
           "PLATE_SHAPE_POINTS"]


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
    smallest_mode : int
        The mode ``k`` (from 1) of that smallest ratio.
    value : float
        The certified limit [SI] (``cutting_load``) or the worst objective
        (``peak_gain`` [m/N], ``h2``); nan when screened or when the design failed.
    certified : bool
    note : str
        A failed design's message, else "".
    controller : control.StateSpace or None
        The candidate's design (``u = -K y``).
    settings : dict or None
        The design's settings (as ``K.json`` holds them).
    near_node : str or None
        The node it is on (within the tolerance), screened or not: the study's
        own position is designed all the same, as the baseline.
    limited_by : dict or None
        What bounds the value: the certificate's crossing at the limit
        (``{"kind", "frequency_rad_s", ...}``; None when stable to the
        range's end) for ``cutting_load``, the envelope's worst point
        (``{parameter: value}``) otherwise.
    """

    at: object
    baseline: bool
    screened: str | None
    smallest_ratio: float
    value: float
    certified: bool
    note: str = ""
    controller: object = None
    settings: dict | None = None
    smallest_mode: int = 0
    limited_by: dict | None = None
    near_node: str | None = None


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
    band_rad_s : float
        The model's converged band's edge [rad/s] (:func:`sawblade.convergence.estimated_band`): the modes
        screened are those below it unless ``[placement] modes`` is given.
    """

    objective: str
    candidates: list
    best: object
    modes: int
    band_rad_s: float

    @property
    def baseline(self):
        """The study's own position's candidate (None until it is evaluated)."""
        return next((c for c in self.candidates if c.baseline), None)

    @property
    def ratio(self):
        """How much better the best is than the study's position: ``best / baseline`` for a certified limit,
        ``baseline / best`` for a worst-case norm (above 1: better); nan where either is not certified."""
        base = self.baseline
        if self.best is None or base is None or not (base.certified and math.isfinite(base.value)) or base.value <= 0.0:
            return math.nan
        return self.best.value / base.value if self.objective == "cutting_load" else base.value / self.best.value

    def summary(self):
        """JSON-ready numbers (nan and inf as null)."""
        def row(c):
            at = list(c.at) if isinstance(c.at, tuple) else c.at
            return {"at": at, "baseline": c.baseline, "screened": c.screened, "smallest_ratio": c.smallest_ratio,
                    "smallest_mode": c.smallest_mode, "value": _number(c.value), "certified": c.certified,
                    "near_node": c.near_node, "note": c.note, "best": c is self.best, "limited_by": c.limited_by}
        return {"objective": self.objective, "modes": self.modes, "band_rad_s": self.band_rad_s,
                "candidates": [row(c) for c in self.candidates], "best": None if self.best is None else row(self.best),
                "ratio_to_baseline": _number(self.ratio)}


def _moved(study, settings, at):
    """The study with actuator ``pair`` and its collocated sensor at ``at`` (the study's own controller tables)."""
    from ..study.parse import parse_study

    data = copy.deepcopy(study.data)
    value = list(at) if isinstance(at, tuple) else at
    for section, index in (("actuator", settings["pair"]), ("sensor", settings["sensor"])):
        tables = data[section] if isinstance(data[section], list) else [data[section]]
        tables[index]["at"] = value
    moved = parse_study(data, source=f"{study.source} (pair at {position_label(at)})")
    return dataclasses.replace(moved, controllers=study.controllers)


def _screen_count(model, modes):
    """How many stationary modes to screen (``modes``, or those below the converged band) and the band's edge
    [rad/s]."""
    from ..convergence import estimated_band

    from ..modes import mode_count

    band = float(estimated_band(model).frequency_rad_s)
    if modes is not None:
        return mode_count(modes, model.size, "placement.modes"), band
    omega = model.stationary_modes(model.size)[0]
    return max(int(np.sum(np.asarray(omega) < band)), 1), band


def _identity(study):
    """What every candidate's design depends on besides the pair's position: the controller tables, the code's version
    (:func:`sawblade.version.code_version`)."""
    from ..grid import canonical
    from ..version import code_version

    return {"controllers": {str(t["name"]): canonical(t) for t in study.controllers}, "version": code_version()}


def _header(study, settings):
    """The saved file's header: the study, the ``[placement]`` settings, the controllers and the version."""
    from ..grid import canonical, fingerprint
    from ..study.parameters import study_identity

    shared = _identity(study)
    header = {"identity": {"study": study_identity(study), "placement": canonical(settings),
                           "controllers": shared["controllers"]}, "version": shared["version"]}
    header["fingerprint"] = fingerprint(header)
    return header


def _design_key(moved, study, name):
    """The fingerprint of one candidate's design: the moved study's identity, the controller designed (``name``),
    the controllers' tables, the version."""
    from ..grid import fingerprint
    from ..study.parameters import study_identity

    return fingerprint({"study": study_identity(moved), "design": name, **_identity(study)})


def _number(value):
    """A JSON number, null for nan or inf."""
    return float(value) if math.isfinite(value) else None


def _plain(value):
    """JSON-ready data with every nan or inf as null (standard JSON)."""
    from ..grid import canonical

    value = canonical(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return _number(value) if isinstance(value, float) else value


def _controller_entry(K):
    """``{"A", "B", "C", "D", "shape"}`` of a controller (``shape``: states, outputs, inputs), exact in JSON."""
    from ..lti.statespace import matrices

    A, B, C, D = (np.asarray(M, dtype=float) for M in matrices(K))
    return {"A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "D": D.tolist(),
            "shape": [A.shape[0], D.shape[0], D.shape[1]]}


def _controller_of(entry):
    """The controller of :func:`_controller_entry`'s entry (None stays None)."""
    from ..lti.statespace import statespace

    if entry is None:
        return None
    n, p, m = entry["shape"]
    shapes = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
    return statespace(*(np.array(entry[k], dtype=float).reshape(shapes[k]) for k in "ABCD"))


def _entry_digest(entry):
    """The fingerprint of a design entry's content as the file holds it (its own ``digest`` left out)."""
    from ..grid import fingerprint

    return fingerprint(_plain({k: v for k, v in entry.items() if k != "digest"}))


def _saved(path):
    """``(header, {design fingerprint: entry}, altered)`` of a saved placement file (``(None, {}, 0)`` when there
    is none); ``altered`` counts the designs whose content differs from the digest saved with it (edited by hand
    or damaged): they are designed again, not shown."""
    if path is None or not path.exists():
        return None, {}, 0
    try:
        data = json.loads(path.read_text())
        designs = [e["design"] for e in data["candidates"] if e.get("design")]
        entries = {d["fingerprint"]: d for d in designs if d.get("digest") == _entry_digest(d)}
        return data.get("header"), entries, len(designs) - len(entries)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):   # damaged or foreign: redone and replaced
        return None, {}, 0


def _row(at, baseline, near, ratio, mode, design):
    """The :class:`PlacementCandidate` of a design entry (``design``: None when screened; ``near``: the node
    it is on, if any)."""
    if design is None:
        return PlacementCandidate(at, baseline, near, ratio, math.nan, False, smallest_mode=mode, near_node=near)
    value = math.nan if design["value"] is None else float(design["value"])
    return PlacementCandidate(at, baseline, None, ratio, value, bool(design["certified"]), design["note"],
                              _controller_of(design["controller"]), design["settings"], mode, design.get("limited_by"),
                              near)


def _design_entry(moved, name, larger, key):
    """Design ``name`` for the moved study: the JSON-ready entry (a failed design is a result too)."""
    from ..grid import canonical
    from .designs import design

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = design(moved, name)
    except (StudyError, NumericalError) as error:     # a failed design is a result of the candidate
        return {"fingerprint": key, "value": None, "certified": False, "note": str(error), "controller": None,
                "settings": None, "limited_by": None}
    if larger:
        value, limited = result.details["limit"], result.details["cutting_load_design"]["crossing"]
    else:
        value, limited = result.details["worst_value"], result.details["envelope_design"]["worst_point"]
    return {"fingerprint": key, "value": _number(value), "certified": bool(result.details["certified"]), "note": "",
            "controller": _controller_entry(result.controller), "settings": canonical(result.settings),
            "limited_by": canonical(limited)}


def _write(path, header, result, designs):
    """The placement file, replaced atomically: the results in standard JSON (nan as null); the header as it is
    fingerprinted (a study's infinite bandwidth stays ``Infinity``)."""
    data = result.summary()
    for row, entry in zip(data["candidates"], designs):
        row["design"] = None if entry is None else dict(entry, digest=_entry_digest(entry))
    text = json.dumps({"header": header, **_plain(data)}, indent=1)
    write_text(path, text)


def choose_placement(study, settings=None, *, path=None, progress=None, log=None):
    """Screen and design every candidate of ``[placement]``; the best certified one.

    Parameters
    ----------
    study : Study
        With a ``[placement]`` table (or give ``settings``).
    settings : dict, optional
        As :func:`sawblade.study.placement.placement_settings` returns.
    path : pathlib.Path, optional
        A JSON file of the results, written as each candidate finishes. A
        design saved there is reused when its fingerprint is this call's: the
        study with the pair at that position
        (:func:`sawblade.study.parameters.study_identity`), the controller
        designed, every ``[[controller]]`` table and the package version; the nodal screening
        is always recomputed (it is cheap).
    progress : bool or str, optional
        A progress bar on standard error, one step per candidate (a string:
        its title; False or None: none).
    log : file, optional
        Where to say what was reused (default: standard error when ``path`` is given).

    Returns
    -------
    Placement
    """
    from ..study.controllers import controller_settings, controller_table
    from ..study.placement import placement_settings
    from ..progress import progress_bar
    from .designs import nodal_ratios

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
    header = _header(study, settings) if path is not None else None
    existed = path is not None and path.exists()
    old, saved, altered = _saved(path)
    rows, designs, reused = [], [], 0
    bar = progress_bar(progress, "placement", total=len(points), unit="candidate")
    for at in points:
        moved = _moved(study, settings, at)
        omega, ratios = nodal_ratios(moved.model(), [at], count)
        ratio = ratios[0]
        baseline = bool(np.allclose(np.atleast_1d(at), np.atleast_1d(own)))
        k = int(np.argmin(ratio))
        entry = near = None
        if ratio[k] < settings["node_tolerance"]:
            near = (f"on a node of stationary mode {k + 1} ({omega[k] / (2 * math.pi):.4g} Hz): |phi(x)| / max "
                    f"|phi| = {ratio[k]:.2g} < {settings['node_tolerance']:g}")
        if near is None or baseline:     # the study's own position is designed all the same: the comparison
            key = _design_key(moved, study, settings["controller"])
            entry = saved.get(key)
            reused += entry is not None
            entry = entry or _design_entry(moved, settings["controller"], larger, key)
        rows.append(_row(at, baseline, near, float(ratio[k]), k + 1, entry))
        designs.append(entry)
        if path is not None:
            _write(path, header, _placement(objective, rows, larger, count, band), designs)
        bar.update()
    bar.close()
    result = _placement(objective, rows, larger, count, band)
    if path is not None:
        _say(log, path, existed, old, header, reused, sum(d is not None for d in designs), len(points), altered)
    return result


def _placement(objective, rows, larger, count, band):
    good = [r for r in rows if r.certified and math.isfinite(r.value)]
    best = (max if larger else min)(good, key=lambda r: r.value) if good else None
    return Placement(objective, list(rows), best, count, band)


def _say(log, path, existed, old, header, reused, designed, total, altered):
    """What was reused of a saved placement file, on ``log`` (standard error by default)."""
    import sys

    from ..grid import describe_changes

    log = sys.stderr if log is None else log
    if altered:
        what = "differs from the digest saved with it" if altered == 1 else "differ from the digests saved with them"
        print(f"{path.name}: {altered} of its saved designs {what} (edited or damaged): designed again", file=log)
    if old is not None and old.get("fingerprint") == header["fingerprint"] and reused == designed:
        print(f"reusing {path.name}: nothing it depends on changed ({total} candidates)", file=log)
        return
    why = (f"{describe_changes(old, header)} since {path.name}" if old is not None else
           f"{path.name} cannot be read or has no fingerprint" if existed else f"{path.name} written")
    print(f"{why}: {designed - reused} of {total} candidates designed, {reused} reused", file=log)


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


#: Grid of the mode shapes drawn with the candidates: along a beam, and ``(x, y)`` on a plate.
SHAPE_POINTS, PLATE_SHAPE_POINTS = 301, (121, 41)

_UNITS = {"peak_gain": "m/N", "h2": "m/(N s^0.5)"}


def _value_title(study, result, name):
    """``certified cutting load (load[0]) limit [N/m]``: what the values are, with their unit."""
    from ..study.controllers import controller_settings, controller_table
    from .summary import parameter_title

    if result.objective == "cutting_load":
        (key, _), = controller_settings(controller_table(study, name), study.source)["envelope"].items()
        unit = unit_label(study.parameter_units(key))
        return f"certified limit of the {parameter_title(study, key)} [{unit}]", unit
    unit = _UNITS[result.objective]
    return f"worst {result.objective.replace('_', ' ')} over the envelope [{unit}]", unit


def _shapes(study, count):
    """The study's lowest ``count`` stationary mode shapes on a grid, for the figure."""
    model = study.model()
    omega, E = model.stationary_modes(count)
    labels = [f"mode {k + 1} ({w / (2 * math.pi):.4g} Hz)" for k, w in enumerate(omega)]
    if not study.is_plate:
        x = np.linspace(0.0, study.blade.span, SHAPE_POINTS)
        return {"x": x, "values": list((model.shape_functions(x) @ E).T), "labels": labels}
    nx, ny = PLATE_SHAPE_POINTS
    # inside the supported ends, where every shape vanishes and a zero contour would only trace the ends
    x, y = np.linspace(0.0, study.blade.span, nx)[1:-1], np.linspace(0.0, study.blade.width, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    w = model.shape_functions(np.column_stack([gx.ravel(), gy.ravel()])) @ E
    return {"x": x, "y": y, "values": [w[:, k].reshape(gx.shape) for k in range(w.shape[1])], "labels": labels}


def _limited_text(c, result):
    """``flutter at 1086 Hz (beyond the converged band)``, or the envelope's worst point, for the table."""
    if c.screened or c.limited_by is None:
        return "-" if c.screened or not c.certified else "stable to the range's end"
    if result.objective != "cutting_load":
        return ", ".join(f"{k} = {v:g}" for k, v in c.limited_by.items())
    w = c.limited_by["frequency_rad_s"]
    beyond = w > result.band_rad_s
    return f"{c.limited_by['kind']} at {w / (2 * math.pi):.4g} Hz" + (" (beyond the converged band)" if beyond else "")


def _band_flag(name, best, result):
    """The flag (text) when the best candidate's limit is a crossing beyond the model's converged band, else None."""
    crossing = best.limited_by if result.objective == "cutting_load" else None
    if crossing is None or crossing["frequency_rad_s"] <= result.band_rad_s:
        return None
    return (f"placement for {name}: the best position's certified limit ends in a {crossing['kind']} at "
            f"{crossing['frequency_rad_s'] / (2 * math.pi):.4g} Hz, beyond the model's converged band "
            f"({result.band_rad_s / (2 * math.pi):.4g} Hz): the ranking rests on modes of the discretisation "
            "there, not of the blade")


def _cell(value):
    return float(value) if math.isfinite(value) else "-"


def placement_section(report, study, out, files, findings=None, progress=None, log=None):
    """The report section of ``[placement]``: every candidate, the best one, the study's own position beside it.

    Parameters
    ----------
    report : Report
    study : Study
        With a ``[placement]`` table.
    out : pathlib.Path
        ``placement.json`` (every candidate, reused where nothing it depends
        on changed: :func:`choose_placement`), ``placement.png`` and
        ``K_placement_<name>.json`` (the best candidate's controller) go here.
    files : list
        Paths written are appended.
    findings : Findings, optional
        The best position and its ratio to the study's go to the summary.
    progress : bool, optional
        False: no progress bar.
    log : file, optional
        Where to say what was reused (default: standard error).

    Returns
    -------
    Placement
    """
    from ..control.discrete import export_json
    from ..placement_plot import placement_map
    from ..study.controllers import controller_file
    from ..study.placement import placement_settings
    from .output import SavedResults, add_figure
    from .stages import bar_title

    settings = placement_settings(study)
    name = settings["controller"]
    path = out / "placement.json"
    saved = SavedResults(log)
    result = choose_placement(study, settings, path=path, log=saved,
                              progress=bar_title(study, "actuator and sensor placement",
                                                 progress=progress))
    files.append(path)
    title, unit = _value_title(study, result, name)
    base = result.baseline
    pair = f"actuator[{settings['pair']}] and sensor[{settings['sensor']}]"
    sec = report.section(f"Placement of the collocated pair ({pair}) for {name}")
    band = ("" if settings["modes"] is not None else
            f", those below the model's converged band ({result.band_rad_s / (2 * math.pi):.4g} Hz)")
    sec.text(f"The study rebuilt with {pair} moved together to each candidate position (the study's own position, "
             f"the thesis's collocated placement, is the baseline). A candidate within |phi(x)| / max |phi| < "
             f"{settings['node_tolerance']:g} of a node (nodal line) of one of the lowest {result.modes} stationary "
             f"modes{band} would leave that mode nearly uncontrollable and unobservable: it is screened out (the "
             "study's own position is designed all the same). Every "
             f"other candidate gets its own {name} design (kind = 'envelope', objective = '{result.objective}'), "
             "certified by the guardian map: " + (
                 "the value is its certified stable range's upper end, larger is better." if result.objective ==
                 "cutting_load" else "the value is the worst case over the envelope, smaller is better; its "
                 "deflections are those at the sensor, which moves with the pair, so a candidate near a support "
                 "also measures less."))
    rows = []
    for c in result.candidates:
        where = position_label(c.at) + (" (the study's)" if c.baseline else "")
        screened = "yes" if c.screened else "near a node; designed as the baseline" if c.near_node else "no"
        note = "best" if c is result.best else c.note or ("" if c.certified or c.screened else "not certified")
        rows.append([where, screened, f"{c.smallest_ratio:.3g} (mode {c.smallest_mode})",
                     _cell(c.value), "yes" if c.certified else "no", _limited_text(c, result), note])
    sec.table(["position", "screened (on a node)", "smallest |phi(x)| / max |phi|", title, "certified",
               "at the limit" if result.objective == "cutting_load" else "worst point", "note"], rows,
              caption="every candidate; the best certified one is marked")
    if result.best is None:
        verdict = f"No candidate's {name} design was certified."
    else:
        best = result.best
        verdict = f"Best: {position_label(best.at)}, {best.value:.6g} {unit}."
        if best is base:
            verdict += " It is the study's own position: no candidate certifies more."
        elif math.isfinite(result.ratio):
            what = "limit" if result.objective == "cutting_load" else "performance (its worst case over the best's)"
            verdict += (f" The study's own position {position_label(base.at)} certifies {base.value:.6g} {unit}: the best "
                        f"gives {result.ratio:.4g} times its {what}.")
        else:
            verdict += (f" The study's own position {position_label(base.at)} has no certified design"
                        + (f" ({base.note})." if base.note else "."))
        if findings is not None:
            findings.remark(f"Placement for {name}: " + verdict)
    sec.text(verdict)
    flag = None if result.best is None else _band_flag(name, result.best, result)
    if flag is not None:
        sec.text("Warning: " + flag, "warning")
        if findings is not None:
            findings.flag(flag)
    shown = [{"at": c.at, "value": c.value if c.certified else math.nan, "screened": bool(c.screened),
              "baseline": c.baseline, "best": c is result.best} for c in result.candidates]
    add_figure(sec, files, out / "placement.png",
               placement_map(shown, study.blade.span, study.blade.width if study.is_plate else None,
                             _shapes(study, result.modes), label=title, title=f"{name}: candidate positions"),
               "Candidate positions coloured by what their designs certify (crosses: screened on a node; red rings: "
               "no certified design; black ring: the study's position; star: the best), with the screened "
               + ("modes' nodal lines" if study.is_plate else "modes' shapes above") + " (the study's own model).")
    listed = [path.name]
    if result.best is not None:
        best = result.best
        K_path = out / controller_file(name, placement=True)
        export_json(best.controller, K_path, "envelope",
                    dict(best.settings, placement={"at": list(best.at) if isinstance(best.at, tuple) else best.at,
                                                   "pair": settings["pair"], "sensor": settings["sensor"]}))
        files.append(K_path)
        listed.append(K_path.name)
    sec.files(listed)
    saved.state(sec, path.name)
    return result
