"""Robustness studies over grids: fixed controllers judged at many operating points.

The thesis's robustness results (sections 5.5-5.8) ask one question many times:
a controller designed at one speed, tension and cutting load, how does its loop
fare at another?

* :func:`robustness_grid` -- :class:`~sawblade.closedloop.evaluator.ClosedLoopEvaluator`
  over a :class:`~sawblade.grid.Grid`, saved point by point (resumable), locally
  or on dask.distributed;
* :func:`synthesis_analysis` -- a controller designed at each value of one
  parameter and analysed at every value (thesis tables 5.8 and 5.9);
* :func:`design_all` -- every named ``[[controller]]`` of a study.

Every controller is for negative feedback, ``u = -K y``. The robust stability
test is ``delta_nu(P0, P) < b(P0, K)`` with ``P0`` the plant of the study as written.
"""

from __future__ import annotations

import numpy as np

from ..closedloop.evaluator import ClosedLoopEvaluator
from ..bounds import check_flag, check_kind
from ..progress import check_progress
from ..errors import StudyError
from ..files import path_text
from ..study.tables import check_study
from ..units import unit_label

__all__ = ["robustness_grid", "design_all", "synthesis_analysis"]


def robustness_grid(study, controllers, grid, *, path=None, scheduler=None, progress=None, margin=True, nugap=True,
                    peak=False, settings=None, log=None, description="robustness"):
    """Closed-loop measures of fixed controllers over a Cartesian grid.

    Parameters
    ----------
    study : Study
        The design point and the plant (actuators, sensors, disturbances).
    controllers : dict
        ``{name: K}`` for ``u = -K y``.
    grid : Grid
        Parameters and values (study names, SI).
    path : path, optional
        NetCDF output, written point by point through a journal and resumed
        after an interruption (:func:`sawblade.grid.evaluate_grid`).
    scheduler : str or distributed.Client, optional
        dask.distributed scheduler; default: this process.
    progress : bool, optional
        Progress bar on standard error.
    margin, nugap, peak : bool
        Compute ``b(P, K)``, ``delta_nu(P0, P)`` and the peak gains (see
        :class:`ClosedLoopEvaluator`).
    settings : dict, optional
        ``{name: settings}`` each controller was designed with (JSON-ready),
        recorded with its matrices.
    log : file, optional
        Where to say whether saved points were reused, resumed or recomputed
        (default: standard error).
    description : str
        The progress bar's label (the grid's title in a report).

    Returns
    -------
    xarray.Dataset
        Dimensions: the grid's, then ``controller`` and ``disturbance``.
        Variables as :meth:`ClosedLoopEvaluator.evaluate`, plus, when both
        are computed, ``design_margin`` (``b(P0, K)`` of each controller at the
        study's operating point, 0 where it does not stabilise ``P0``) and
        ``robustly_stable`` (``nugap < design_margin``: stability guaranteed by
        the nu-gap test).

    Notes
    -----
    Saved points (``path``) are reused only when their fingerprint is this
    call's: the normalised study (:func:`sawblade.study.parameters.study_identity`),
    each controller's settings and the digest of its ``A, B, C, D``, the grid,
    the measures asked for and the package version. Anything else is
    recomputed, and standard error says what changed.
    """
    import json

    from ..grid import evaluate_grid
    from ..study.parameters import check_acting, study_identity

    check_study(study)
    margin, nugap, peak = (check_flag(name, flag) for name, flag in (("margin", margin), ("nugap", nugap),
                                                                    ("peak", peak)))
    check_progress(progress)
    check_kind("grid", grid, "a Grid (sawblade.grid.Grid(names, values) or Grid.from_axes(axes))", "names", "values")
    for name in grid.names:
        check_acting(study, name, "loop", grid.names, where=f"grid over {name}")
    if path is not None:
        path_text("path =", path, "file")   # an int failed in pathlib
    evaluator = ClosedLoopEvaluator(study, controllers, margin=margin, nugap=nugap, peak=peak)
    # derived from the identity: stored, not fingerprinted twice
    info = {"study": str(study.source), "design_point": json.dumps(_design_point(study)), "feedback": "u = -K y",
            "controllers": list(controllers), "controller_orders": [int(K.nstates) for K in controllers.values()]}
    identity = {"study": study_identity(study), "controllers": _controller_identity(controllers, settings),
                "options": {"margin": evaluator.margin, "nugap": evaluator.with_nugap, "peak": evaluator.peak,
                            "certified": evaluator.certified}}
    labels = _unit_labels(study, grid.names)
    ds = evaluate_grid(evaluator, grid, variables=evaluator.variables(), coords=evaluator.coords(grid.names),
                       path=path, scheduler=scheduler, progress=progress, description=description,
                       identity=identity, info=info, stale="recompute", log=log, labels=labels)
    ds["stable"] = ds["stable"].astype(bool)
    if "nugap" in ds and "stability_margin" in ds:
        # the nu-gap theorem's ball is b(P0, K) of the design plant, not b(P, K) at each point (which is
        # positive only where K already stabilises P) nor at the grid point nearest the design point
        design_margin = evaluator.evaluate({})["stability_margin"]
        ds["design_margin"] = ("controller", np.asarray(design_margin, dtype=float))
        ds["robustly_stable"] = ds["nugap"] < ds["design_margin"]
    return ds


def _controller_identity(controllers, settings=None):
    """``{name: {"matrices": digest of A, B, C, D, "settings": ...}}`` of fixed controllers."""
    from ..grid import array_digest
    from ..lti.statespace import matrices

    settings = settings or {}
    return {name: {"matrices": array_digest(*matrices(K)), "settings": settings.get(name)}
            for name, K in controllers.items()}


def _unit_labels(study, names):
    """``{name: attributes}``: SI units of the grid coordinates ``names`` and the measures; the coordinates'
    ``long_name`` in the study's words (``position of disturbance[0]``)."""
    from .summary import parameter_title

    labels = {name: {"units": unit_label(study.parameter_units(name)), "long_name": parameter_title(study, name)}
              for name in names}
    for name, unit in (("h2_norm", "m/(N s^0.5)"), ("spectral_abscissa", "1/s"), ("open_loop_abscissa", "1/s"),
                       ("peak_gain", "m/N"), ("peak_frequency", "rad/s"), ("open_loop_peak_gain", "m/N"),
                       ("open_loop_peak_frequency", "rad/s")):
        labels[name] = {"units": unit}
    return labels


def _design_point(study):
    op = study.operation
    return {"speed": op.speed, "tension": op.tension, "eta": op.eta, "xi": op.xi}


def design_all(study, names=None, progress=None):
    """Design every ``[[controller]]`` of a study (or those named).

    ``progress``: a progress bar on standard error over the designs (a string: its title).

    Returns
    -------
    dict
        ``{name: Design}`` in file order.
    """
    from ..studies.designs import design
    from ..progress import progress_bar

    tables = study.controllers
    if names is not None:
        known = [t["name"] for t in tables]
        for n in names:
            if n not in known:
                raise StudyError(f"controller {n!r}: no [[controller]] of that name in {study.source} "
                                 f"(names: {', '.join(known)})")
        tables = [t for t in tables if t["name"] in names]
    bar = progress_bar(progress, "controllers", total=len(tables), unit="design")
    designs = {}
    for t in tables:
        designs[t["name"]] = design(study, name=t["name"])
        bar.update(1)
    bar.close()
    return designs


def _design_identity(study, name):
    """What a design of the ``[[controller]]`` ``name`` depends on besides the study's physical tables: its
    settings (``{"controller": ...}``), and those of each design it starts from, in order
    (``{"controllers": {name: settings, ...}}``, present only where it has a ``start``: a change there is
    named as that controller's)."""
    from ..study.controllers import controller_settings, controller_table

    settings = controller_settings(controller_table(study, name), study.source)
    identity, starts = {"controller": settings}, {}
    start = settings.get("start")
    while start is not None and start not in starts and start != name:   # (a cycle is refused by the design)
        starts[start] = controller_settings(controller_table(study, start), study.source)
        start = starts[start].get("start")
    if starts:
        identity["controllers"] = starts
    return identity


class _SynthesisEvaluator:
    """Design at one value of a parameter, analyse at every value (picklable)."""

    def __init__(self, study, name, parameter, values):
        self.study, self.name, self.parameter = study, name, parameter
        self.values = [float(v) for v in values]

    def __call__(self, point):
        from ..studies.designs import design

        value = point[self.parameter]
        edited = self.study.replace(self.parameter, value)
        K = design(edited, name=self.name).controller
        evaluator = ClosedLoopEvaluator(self.study, {self.name: K}, margin=False, nugap=False)
        rows = [evaluator.evaluate({self.parameter: v}) for v in self.values]
        return {"stable": [r["stable"][0] for r in rows], "h2_norm": [r["h2_norm"][0] for r in rows],
                "spectral_abscissa": [r["spectral_abscissa"][0] for r in rows]}


def synthesis_analysis(study, name, parameter, values, *, path=None, scheduler=None, progress=None, log=None):
    """A controller designed at each value of a parameter, analysed at every value.

    Parameters
    ----------
    study : Study
    name : str
        The ``[[controller]]`` to design.
    parameter : str
        Study name of the parameter (``speed``, ``tension``...).
    values : sequence of float
        Its values (SI): design and analysis values alike.
    path, scheduler, progress, log
        As :func:`robustness_grid`; the saved points are tied to the
        normalised study, the ``[[controller]]`` table and those of the
        designs it starts from (``start``), the values and the package version.

    Returns
    -------
    xarray.Dataset
        ``h2_norm`` (dims ``designed_at``, ``analysed_at``, ``disturbance``),
        ``stable`` and ``spectral_abscissa`` (``designed_at``, ``analysed_at``).
    """
    from ..grid import Grid, evaluate_grid
    from ..study.parameters import check_acting, study_identity

    check_acting(study, parameter, "loop", where=f"synthesis over {parameter}")
    values = [float(v) for v in values]
    evaluator = _SynthesisEvaluator(study, name, parameter, values)
    identity = {"study": study_identity(study), **_design_identity(study, name)}
    forces = len(study.disturbances) or len(study.actuators)
    unit = unit_label(study.parameter_units(parameter))
    labels = {parameter: {"units": unit}, "analysed_at": {"units": unit}, "h2_norm": {"units": "m/(N s^0.5)"},
              "spectral_abscissa": {"units": "1/s"}}
    ds = evaluate_grid(evaluator, Grid((parameter,), (np.asarray(values),)),
                       variables={"stable": ("analysed_at",), "h2_norm": ("analysed_at", "disturbance"),
                                  "spectral_abscissa": ("analysed_at",)},
                       coords={"analysed_at": values, "disturbance": list(range(forces))}, path=path,
                       scheduler=scheduler, progress=progress,
                       attrs={"controller": name, "parameter": parameter}, info={"study": str(study.source)},
                       description=f"synthesis x analysis ({name})", identity=identity, stale="recompute", log=log,
                       labels=labels)
    ds = ds.rename({parameter: "designed_at"})   # (its units kept)
    ds["stable"] = ds["stable"].astype(bool)
    return ds
