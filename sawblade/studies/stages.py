"""Stage headers on standard error: ``[2/3] wide_blade_cutting_control: cutting-load limit``."""

from __future__ import annotations

from .summary import controller_name, parameter_title, study_name

__all__ = ["Stages", "stage_titles", "bar_title"]


def bar_title(study, *parts, progress=None):
    """A progress bar's title, ``"study: stage: step"``, or False when ``progress`` is False (no bar)."""
    if progress is not None and not progress:
        return False
    return ": ".join([study_name(study), *map(str, parts)])


def stage_titles(study):
    """The stages of :func:`sawblade.studies.run_study` for ``study``, in order."""
    analysis = study.analysis
    titles = ["model and modes"] + (["in-plane stress"] if study.is_plate else [])
    titles += [f"Campbell diagram over the {parameter_title(study, s.over)}" for s in analysis.sweeps]
    titles += ["convergence in the number of terms"] if analysis.converge is not None else []
    has_loop = bool(study.actuators and study.sensors)
    titles += ["frequency response"] if analysis.frequency_response is not None and has_loop else []
    if study.controller is not None and has_loop:
        titles.append(f"control: {controller_name(study.controller)}")
    spec = study.robustness
    if spec is not None:
        titles.append("controllers for the robustness studies")
        names = spec.controllers or [c["name"] for c in study.controllers]
        titles += ["envelope designs"] if any(c.get("kind") == "envelope" and c["name"] in names
                                                for c in study.controllers) else []
        titles += ["speed-scheduled controllers"] if any(c.get("kind") == "scheduled" and c["name"] in names
                                                          for c in study.controllers) else []
        for grid in spec.grids:
            titles.append(grid.title)
            titles += [f"{grid.title}: certified stability"] if spec.certify else []
        titles += [item.title for item in spec.limits] + [item.title for item in spec.synthesis]
    titles += ["actuator and sensor placement"] if "placement" in study.data else []
    titles += [study.ramp.title] if study.ramp is not None else []
    return titles + ["report"]


class Stages:
    """Numbered stage headers written to ``log`` (nothing when ``log`` is None)."""

    def __init__(self, study, log):
        self.name = study_name(study)
        self.titles = stage_titles(study)
        self.log = log
        self.done = 0

    def next(self, title=None):
        """Announce the next stage (its planned title unless ``title`` is given)."""
        self.done += 1
        if self.log is None:
            return
        total = max(len(self.titles), self.done)
        title = title or (self.titles[self.done - 1] if self.done <= len(self.titles) else "")
        print(f"[{self.done}/{total}] {self.name}: {title}", file=self.log, flush=True)
