"""The summary at the top of a report: per controller what the sections found, and every flag.

Sections note their findings in a :class:`Findings` as they are made; the
summary section, opened first, is filled at the end by :func:`fill_summary`.
"""

from __future__ import annotations


from ..errors import SawbladeWarning, warn

__all__ = ["Findings", "fill_summary", "parameter_title", "operating_words", "study_name", "unit_suffix", "parameter_range", "controller_name"]

#: The columns of the summary table, after the controller: key and heading.
COLUMNS = (("stable", "stable for (certified where stated)"), ("margin", "min b(P, K)"),
           ("peak", "worst peak gain, closed / open loop [dB] unless stated"), ("limit", "stability limits"),
           ("flags", "flags"))


class Findings:
    """What a study's sections found, per loop (``"open loop"`` or a controller's name).

    Each entry is a short text; :meth:`flag` also warns (once per text).
    ``title_of`` names a parameter in the study's words (:func:`parameter_title`).
    """

    def __init__(self, title_of=None):
        self.loops = {}
        self.flags = []
        self.remarks = []
        self.title_of = title_of or str

    def remark(self, text):
        """A statement about the whole study (not a flag), shown first."""
        if text not in self.remarks:
            self.remarks.append(text)

    def note(self, loop, key, text):
        """Record ``text`` under ``key`` (one of :data:`COLUMNS`) for ``loop``."""
        entries = self.loops.setdefault(str(loop), {k: [] for k, _ in COLUMNS})[key]
        if text not in entries:
            entries.append(text)

    def flag(self, text, loop=None):
        """A finding that can mislead: in the loop's row (or the study's, ``loop=None``), and a warning."""
        target = self.flags if loop is None else self.loops.setdefault(str(loop), {k: [] for k, _ in COLUMNS})["flags"]
        if text in target:
            return
        target.append(text)
        warn(text, SawbladeWarning, stacklevel=2)


def fill_summary(section, findings):
    """Fill the (first) summary section of a report from ``findings``."""
    for text in findings.remarks:
        section.text(text)
    if not findings.loops and not findings.flags:
        section.text("No controller and nothing flagged.")
        return section
    for text in findings.flags:
        section.text("Flag: " + text, "warning")
    rows = [[name] + ["; ".join(entries[key]) or "-" for key, _ in COLUMNS] for name, entries in findings.loops.items()]
    if rows:
        section.table(["loop"] + [heading for _, heading in COLUMNS], rows,
                      caption="per loop: where it is stable, its smallest generalised stability margin b(P, K) "
                              "(0: unstable at a sample; of the plant from commands to sensor outputs in their "
                              "units, so not a loop-shaping design's 1/gamma), its worst sinusoidal amplification "
                              "against the open loop's (or, where stated, its closed-loop peak), its stability limits "
                              "and what the report flags (details in the sections below)")
    return section


_OPERATION_TITLES = {"speed": "speed", "tension": "tension", "eta": "speed-tension factor eta",
                     "xi": "strain response xi"}


def parameter_title(study, path):
    """A parameter in the study's words: ``load.0.value`` of a follower on the cutting edge is the cutting load."""
    name = path.removeprefix("operation.")
    if name in _OPERATION_TITLES:
        return _OPERATION_TITLES[name]
    parts = name.split(".")
    groups = {"load": study.loads, "actuator": study.actuators, "sensor": study.sensors,
              "disturbance": study.disturbances, "guide": study.guides}
    if len(parts) >= 3 and parts[0] in groups and parts[1].isdigit() and int(parts[1]) < len(groups[parts[0]]):
        item = groups[parts[0]][int(parts[1])]
        label = f"{parts[0]}[{parts[1]}]"
        if parts[0] == "load":
            kind = "cutting load" if item.kind == "follower" and getattr(item, "edge", None) == "cutting" \
                else f"{item.kind} load"
            label = f"{kind} ({label})"
        what = {"value": "", "at": "position of ", "region": "region of "}.get(parts[2], f"{parts[2]} of ")
        return f"{what}{label}" + (f" end {parts[3]}" if len(parts) > 3 else "")
    if parts[0] == "blade" and len(parts) == 2:
        return f"blade {parts[1]}"
    if parts[0] == "stress":    # stress.tensioning: the in-plane tensioning stress (edge value)
        from ..sweep import PARAMETER_INFO

        if name in PARAMETER_INFO:
            return PARAMETER_INFO[name][1]
    return path


def study_name(study):
    """``narrow_rig``: the study file's name, as figure titles and progress bars give it."""
    from pathlib import Path

    return Path(str(study.source)).stem


def unit_suffix(study, key):
    """`` m/s``, `` N/m`` (a cutting load per metre of cut): the SI unit of a parameter, with its space; ``""``
    for a dimensionless one."""
    from ..units import unit_label

    unit = unit_label(study.parameter_units(key))
    return "" if unit in ("", "1") else f" {unit}"


def parameter_range(study, key, low, high):
    """``speed 0 to 60 m/s``: a parameter's range in the study's words."""
    return f"{parameter_title(study, key)} {low:g} to {high:g}{unit_suffix(study, key)}"


def operating_words(study, skip=()):
    """``tension 300 N, speed 40 m/s, eta = 1``: the study's operating point in its words (with its follower and
    feed loads), less the parameters ``skip`` names."""
    op = study.operation
    parts = []
    for key, value in (("tension", op.tension), ("speed", op.speed), ("eta", op.eta), ("xi", op.xi)):
        if key in skip or key == "xi" and value == 0.0:     # xi = 0: in-line loads leave the tension alone
            continue
        unit = unit_suffix(study, key)
        parts.append(f"{key} {value:g}{unit}" if unit else f"{key} = {value:g}")
    for k, load in enumerate(study.loads):   # the cutting and feed forces set the operating point too
        key = f"load.{k}.value"
        if load.kind in ("follower", "feed") and key not in skip:
            parts.append(f"{parameter_title(study, key)} {load.value:g}{unit_suffix(study, key)}")
    return ", ".join(parts)


def controller_name(table):
    """The name a controller table goes by: its ``name``, else its ``kind``."""
    return str(table.get("name") or table.get("kind"))
