"""Robustness studies: fixed controllers judged over grids of operating points.

The thesis's robustness results (sections 5.5-5.8) ask one question many
times: a controller designed at one speed, tension and cutting load, how
does its loop fare at another? This module answers it over Cartesian grids
of study parameters.

* :class:`ClosedLoopEvaluator` -- at one parameter point: closed-loop
  stability and spectral abscissa, the H2 norm from each disturbance force to
  the deflection at the performance points, ``b(P, K)`` of every controller,
  and the nu-gap from the design plant. Picklable, so dask ships it to
  workers once; the blade model is assembled once and parameters enter
  affinely.
* :func:`robustness_grid` -- that evaluator over a :class:`~sawblade.grid.Grid`,
  saved point by point (resumable), locally or on dask.distributed.
* :func:`synthesis_analysis` -- a controller designed at each value of one
  parameter and analysed at every value (thesis tables 5.8 and 5.9).
* :func:`robustness_section`, :func:`synthesis_section` -- the report sections
  ``sawblade run`` writes.

Conventions: every controller is for negative feedback, ``u = -K y``, from the
sensor outputs to the actuator commands. The robust stability test is
``delta_nu(P0, P) < b(P0, K)`` with ``P0`` the plant of the study as written.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from .errors import StudyError

__all__ = ["ClosedLoopEvaluator", "robustness_grid", "synthesis_analysis", "design_all", "robustness_section",
           "synthesis_section", "robustness_sections", "limit_section"]


def _h2_per_input(A, B, C):
    """H2 norms of ``C (sI - A)^-1 b_k`` for each column ``b_k`` of ``B`` (``A`` stable).

    One observability gramian serves every column: ``||T_k||^2 = b_k^T W_o b_k``
    with ``A^T W_o + W_o A + C^T C = 0``, solved on a balanced realisation.
    """
    from .control.synthesis import _conditioned

    A, B, C, _ = _conditioned(A, B, C)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    Wo = 0.5 * (Wo + Wo.T)
    return np.sqrt(np.maximum(np.einsum("ik,ij,jk->k", B, Wo, B), 0.0))


def _peak(A, B, C, stable, D=None):
    """``(||C (sI - A)^-1 B + D||_inf, frequency)``; ``(inf, inf)`` when unstable."""
    import control as ct

    from .robust import hinf_norm

    if not stable:
        return math.inf, math.inf
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else D
    gain, omega = hinf_norm(ct.ss(A, B, C, D))
    return float(gain), float(omega)


def _modal_h2(lam, V, B, C):
    """H2 norms of ``C (sI - A)^-1 b_k`` per column from ``A = V diag(lam) V^-1`` (``A`` stable).

    In modal coordinates the controllability gramian of column ``b`` is
    ``X_ij = -bt_i conj(bt_j) / (lam_i + conj(lam_j))`` with ``bt = V^-1 b``, and
    ``||T||^2 = trace(Ct X Ct^H)``, ``Ct = C V``. Returns None when ``V`` is
    ill conditioned (the caller then solves a Lyapunov equation).
    """
    from .modal_loop import MAX_CONDITION, _gramian_norms
    from .robust import _conditioned_lu

    factored = _conditioned_lu(V, MAX_CONDITION)
    if factored is None:
        return None
    Bt = scipy.linalg.lu_solve(factored[0], B.astype(complex), check_finite=False)
    return _gramian_norms(lam, Bt, C @ V)


def _grid_margin(plant, controller, closed_poles, sign=-1):
    """``b(P, K)`` from a frequency sweep of the loop (:func:`sawblade.robust.loop_sigma`).

    The sweep passes through the frequency of every plant, controller and
    closed-loop pole (with points a few half-bandwidths either side of the
    lightly damped closed-loop ones: the supremum of a lightly damped loop sits
    at a closed-loop resonance) and polished around its highest local maxima.
    Not certified by a Hamiltonian test: use
    :func:`sawblade.robust.stability_margin` for that (the tests compare the two).
    """
    from .robust import _maximise, _sweep_grid, loop_sigma

    gain = _siso_loop_gain(plant, controller, sign)
    if gain is None:
        def gain(w):
            return loop_sigma(plant.response(w), controller.response(w), sign)

    open_poles = np.concatenate([plant.poles, controller.poles])
    # the resonance at a lightly damped closed-loop pole is bracketed by the points half a bandwidth and
    # two bandwidths either side of it (finer offsets only add cost: the polishing resolves the peak)
    grid = np.unique(np.concatenate([_sweep_grid(closed_poles, points_per_decade=20, offsets=(-2, -0.5, 0.5, 2)),
                                     np.abs(open_poles), np.abs(open_poles.imag)]))
    # no refinement passes: every resonance is sampled at its centre and bracketed, which is all the
    # polishing of the highest local maxima needs (refining the slopes only repeated it, 5 calls a loop)
    peak, _ = _maximise(gain, grid, passes=0)
    at_infinity = float(gain(np.array([np.inf]))[0])
    return 1.0 / max(peak, at_infinity, 1.0)


#: frequencies per block of :func:`_siso_loop_gain`'s modal sums (128 x 100 modes: 200 KiB of complex)
_GAIN_BLOCK = 128


def _siso_loop_gain(plant, controller, sign):
    """``omega -> sigma_max`` of the four-block map of a SISO loop from modal sums, or None.

    ``sqrt((1 + |P|^2)(1 + |K|^2)) / |1 - sign K P|`` with ``P`` and ``K`` summed
    over their modes directly: the polishing calls it several times on small
    sets of frequencies, where the general response's bookkeeping would cost
    more than the sums.
    """
    from .robust import _Modal

    parts = []
    for system in (plant, controller):
        D = np.asarray(system.D, dtype=float)
        if D.shape != (1, 1):
            return None
        if isinstance(system, _Modal):
            parts.append((system.poles, system._residues[:, 0], float(D[0, 0])))
        elif getattr(system, "n", None) == 0:
            parts.append((np.zeros(0, dtype=complex), np.zeros(0, dtype=complex), float(D[0, 0])))
        else:
            return None
    (pp, pr, pd), (kp, kr, kd) = parts

    def modal_sum(s, poles, residues, feedthrough):
        out = np.empty(s.shape[0], dtype=complex)
        for start in range(0, s.shape[0], _GAIN_BLOCK):       # blocks that stay in a core's cache
            resolvent = s[start:start + _GAIN_BLOCK] - poles[None, :]
            np.reciprocal(resolvent, out=resolvent)
            out[start:start + _GAIN_BLOCK] = resolvent @ residues
        return out + feedthrough

    def gain(omega):
        w = np.asarray(omega, dtype=float)
        finite = np.isfinite(w)
        s = 1j * np.where(finite, w, 0.0)[:, None]
        P = np.where(finite, modal_sum(s, pp, pr, pd), pd)
        K = np.where(finite, modal_sum(s, kp, kr, kd), kd)
        return np.sqrt((1.0 + np.abs(P) ** 2) * (1.0 + np.abs(K) ** 2)) / np.abs(1.0 - sign * K * P)

    return gain


def _dense_loop(loop, K):
    """The closed loop ``u = -K y`` of ``loop = (A, B, C, D, forces, deflections)``, state-scaled."""
    from .control.synthesis import _loop
    from .robust import _balance

    Acl, Bcl, Ccl, Dcl = _loop(*loop, K, -1)
    return (*_balance(Acl, Bcl, Ccl), Dcl)


def _closed_loop(loop, loop_plant, K, K_modal):
    """``(poles, stable, [H2 per force])`` of the loop ``u = -K y`` (H2 ``inf`` where unstable).

    The structured route (:func:`sawblade.modal_loop.closed_loop_spectrum`,
    from the modal forms of plant and controller) when it certifies the
    spectrum and the stability decision (no eigenvalue disc straddles the
    stability boundary); else a dense eigensolver on the assembled loop, with a
    Lyapunov solve where its eigenvectors are ill conditioned.
    """
    from .control.synthesis import _stability_slack, _stable
    from .modal_loop import closed_loop_spectrum

    forces = loop[4]
    spectrum = None
    if loop_plant is not None and K_modal is not None:
        spectrum = closed_loop_spectrum(loop_plant, K_modal, forces, loop[5], sign=-1)
    if spectrum is not None:
        lam = spectrum.poles
        if np.all(np.abs(_stability_slack(lam)) > spectrum.radius):
            stable = _stable(lam)
            if stable and not np.any(spectrum.D):
                return lam, stable, spectrum.h2_norms().tolist()
            return lam, stable, [math.inf] * forces
    Acl, Bcl, Ccl, Dcl = _dense_loop(loop, K)
    lam, V = scipy.linalg.eig(Acl, check_finite=False)
    stable = _stable(lam)
    if not stable or np.any(Dcl):
        return lam, stable, [math.inf] * forces
    norms = _modal_h2(lam, V, Bcl, Ccl)
    return lam, stable, (_h2_per_input(Acl, Bcl, Ccl) if norms is None else norms).tolist()


class ClosedLoopEvaluator:
    """Closed-loop measures of fixed controllers at any operating point of a study.

    Parameters
    ----------
    study : Study
        Blade, actuators, sensors and disturbances; its operating point is the
        design point ``P0`` of the nu-gap.
    controllers : dict
        ``{name: K}``, python-control systems for ``u = -K y``.
    margin : bool
        Compute ``b(P, K)`` (the costliest measure).
    nugap : bool
        Compute ``delta_nu(P0, P)``.
    peak : bool
        Compute the peak gain ``||T_k||_inf`` from each disturbance force to the
        deflection (the worst steady-state sinusoidal amplification [m/N]) and
        its frequency, open and closed loop.
    certified : bool
        Compute ``b(P, K)`` with :func:`sawblade.robust.stability_margin` (a
        Hamiltonian certificate, several times slower) instead of the sweep of
        the loop's frequency response through every pole's frequency (agrees
        to ~1e-11 on the shipped examples; tests/test_robustness.py compares them).

    Notes
    -----
    A point is ``{parameter: value}`` with study names (``speed``,
    ``tension``, ``eta``, ``load.0.value``, ``blade.thickness``...). Affine
    parameters recombine the matrices assembled once; any other parameter
    rebuilds the model through :meth:`Study.replace` (with every check of the
    study file).

    At each point the plant is diagonalised once; the controllers were
    diagonalised when the evaluator was made. Each closed loop's eigenvalues
    and eigenvectors then come from its diagonal-plus-low-rank form in those
    coordinates (:func:`sawblade.modal_loop.closed_loop_spectrum`, certified
    by residuals and an eigenvalue disc radius), its H2 norms from the modal
    gramian and ``b(P, K)`` from a sweep of the loop's gain summed over the
    modes of plant and controller. Where the structured route does not
    certify its result, the loop is assembled and solved densely.
    """

    def __init__(self, study, controllers, margin=True, nugap=True, peak=False, certified=False):
        import control as ct

        from .control.synthesis import _check_controller, _matrices
        from .plant import plant
        from .robust import _Modal, frequency_model

        if not study.actuators or not study.sensors:
            raise StudyError(f"{study.source}: closing a loop needs at least one [[actuator]] and one [[sensor]]")
        self.study = study
        self.model = study.model()
        self.names = tuple(controllers)
        for name, K in controllers.items():
            _check_controller(K, study, f"controller {name!r}")
        self.controllers = tuple(_matrices(K) for K in controllers.values())
        self._responses = tuple(frequency_model(*K) for K in self.controllers)
        # the modal forms closed_loop_spectrum takes (a static gain as its matrix; None: dense route only)
        self._modal = tuple(r if isinstance(r, _Modal) else (K[3] if K[0].shape[0] == 0 else None)
                            for r, K in zip(self._responses, self.controllers))
        self._systems = tuple(ct.ss(*K) for K in self.controllers)
        self.certified = bool(certified)
        self.margin, self.with_nugap, self.peak = bool(margin), bool(nugap), bool(peak)
        self.disturbances = [d.at for d in study.disturbances] or None
        self.reference = plant(self.model)

    @property
    def disturbance_names(self):
        points = self.disturbances or [a.at for a in self.study.actuators]
        return [f"force at {p}" for p in points]

    def variables(self):
        """``{name: extra dims}`` of the results (see :func:`sawblade.grid.evaluate_grid`)."""
        out = {"stable": ("controller",), "spectral_abscissa": ("controller",),
               "h2_norm": ("controller", "disturbance"), "open_loop_abscissa": ()}
        if self.margin:
            out["stability_margin"] = ("controller",)
        if self.with_nugap:
            out["nugap"] = ()
        if self.peak:
            out.update(peak_gain=("controller", "disturbance"), peak_frequency=("controller", "disturbance"),
                       open_loop_peak_gain=("disturbance",), open_loop_peak_frequency=("disturbance",))
        return out

    def coords(self):
        return {"controller": list(self.names), "disturbance": self.disturbance_names}

    def _model_at(self, point):
        affine = {k: v for k, v in point.items() if self.model.is_affine(k)}
        other = {k: v for k, v in point.items() if k not in affine}
        model = self.model
        if other:
            study = self.study
            for key, value in other.items():
                study = study.replace(key, value)
            model = study.model()
        return model, {model.parameter_key(k): v for k, v in affine.items()}

    def evaluate(self, point, poles=False):
        """Every measure at one point.

        Parameters
        ----------
        point : dict
            ``{parameter: value}`` (SI).
        poles : bool
            Also return ``closed_loop_poles`` (a list over the controllers of
            complex arrays [1/s]).

        Returns
        -------
        dict
            ``stable`` (per controller), ``spectral_abscissa`` [1/s],
            ``h2_norm`` (per controller and disturbance [m/(N s^1/2)], ``inf``
            when unstable), ``stability_margin`` (``b(P, K)``, 0 when unstable),
            ``open_loop_abscissa`` [1/s] and ``nugap``; with ``peak``:
            ``peak_gain`` [m/N] and ``peak_frequency`` [rad/s] per controller and
            disturbance, and ``open_loop_peak_gain``, ``open_loop_peak_frequency``
            (``inf`` where the loop is unstable).
        """
        import control as ct

        from .control.synthesis import _matrices, _stable
        from .plant import generalized_plant
        from .robust import _balance, _Modal, frequency_model, nugap, stability_margin

        model, kw = self._model_at(point)
        GP = generalized_plant(model, disturbances=self.disturbances, **kw)
        A, B, C, D = _matrices(GP.system)
        nw, nz = GP.exogenous, GP.performance
        forces, deflections = nw - GP.measurements, nz - GP.controls
        ny = GP.measurements
        P = ct.ss(A, B[:, nw:], C[nz:], D[nz:, nw:])
        # only the disturbance -> deflection channels are kept in the loop
        rows = np.r_[0:deflections, nz:nz + ny]
        cols = np.r_[0:forces, nw:B.shape[1]]
        loop = (A, B[:, cols], C[rows], D[np.ix_(rows, cols)], forces, deflections)
        # one eigendecomposition of the plant serves its frequency response and every closed loop
        loop_plant = _Modal.of(*_balance(*loop[:3]), loop[3])
        if loop_plant is not None:
            plant_response = loop_plant.channel(np.arange(deflections, deflections + ny),
                                                np.arange(forces, forces + B.shape[1] - nw))
        else:
            plant_response = frequency_model(A, B[:, nw:], C[nz:], D[nz:, nw:])
        open_poles = plant_response.poles
        out = {"stable": [], "spectral_abscissa": [], "h2_norm": [], "open_loop_abscissa": float(np.max(open_poles.real))}
        if self.margin:
            out["stability_margin"] = []
        if poles:
            out["closed_loop_poles"] = []
        if self.peak:
            out.update(peak_gain=[], peak_frequency=[])
            stable_open = _stable(open_poles)
            peaks = [_peak(A, loop[1][:, [k]], loop[2][:deflections], stable_open) for k in range(forces)]
            out["open_loop_peak_gain"] = [g for g, _ in peaks]
            out["open_loop_peak_frequency"] = [w for _, w in peaks]
        for Kss, K_response, K_modal in zip(self._systems, self._responses, self._modal):
            lam, stable, h2 = _closed_loop(loop, loop_plant, Kss, K_modal)
            out["stable"].append(stable)
            out["spectral_abscissa"].append(float(np.max(lam.real)))
            out["h2_norm"].append(h2)
            if self.margin:
                if not stable:
                    b = 0.0
                elif self.certified:
                    b = stability_margin(P, Kss, sign=-1)
                else:
                    b = _grid_margin(plant_response, K_response, lam)
                out["stability_margin"].append(float(b))
            if self.peak:
                Acl, Bcl, Ccl, Dcl = _dense_loop(loop, Kss)
                peaks = [_peak(Acl, Bcl[:, [k]], Ccl, stable, Dcl[:, [k]]) for k in range(forces)]
                out["peak_gain"].append([g for g, _ in peaks])
                out["peak_frequency"].append([w for _, w in peaks])
            if poles:
                out["closed_loop_poles"].append(lam[np.argsort(np.abs(lam), kind="stable")])
        if self.with_nugap:
            out["nugap"] = float(nugap(P, self.reference))
        return out

    def __call__(self, point):
        return self.evaluate(point)


def robustness_grid(study, controllers, grid, *, path=None, scheduler=None, progress=None, margin=True, nugap=True,
                    peak=False):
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

    Returns
    -------
    xarray.Dataset
        Dimensions: the grid's, then ``controller`` and ``disturbance``.
        Variables as :meth:`ClosedLoopEvaluator.evaluate`, plus
        ``robustly_stable`` (``nugap < stability_margin``: stability guaranteed
        by the nu-gap test) when both are computed.
    """
    import json

    from .grid import evaluate_grid

    evaluator = ClosedLoopEvaluator(study, controllers, margin=margin, nugap=nugap, peak=peak)
    attrs = {"study": str(study.source), "design_point": json.dumps(_design_point(study)), "feedback": "u = -K y",
             "controllers": list(controllers), "controller_orders": [int(K.nstates) for K in controllers.values()]}
    ds = evaluate_grid(evaluator, grid, variables=evaluator.variables(), coords=evaluator.coords(), path=path,
                       scheduler=scheduler, progress=progress, attrs=attrs, description="robustness")
    ds["stable"] = ds["stable"].astype(bool)
    _label_units(ds, study, grid.names)
    if "nugap" in ds and "stability_margin" in ds:
        ds["robustly_stable"] = ds["nugap"] < ds["stability_margin"]
    return ds


def _label_units(ds, study, names):
    """SI units of the grid coordinates and the measures, as ``units`` attributes."""
    for name in names:
        ds[name].attrs["units"] = study.parameter_units(name).replace("**", "^")
    for name, unit in (("h2_norm", "m/(N s^0.5)"), ("spectral_abscissa", "1/s"), ("open_loop_abscissa", "1/s"),
                       ("peak_gain", "m/N"), ("peak_frequency", "rad/s"), ("open_loop_peak_gain", "m/N"),
                       ("open_loop_peak_frequency", "rad/s")):
        if name in ds:
            ds[name].attrs["units"] = unit


def _design_point(study):
    op = study.operation
    return {"speed": op.speed, "tension": op.tension, "eta": op.eta, "xi": op.xi}


def design_all(study, names=None):
    """Design every ``[[controller]]`` of a study (or those named).

    Returns
    -------
    dict
        ``{name: Design}`` in file order.
    """
    from .control.synthesis import design

    tables = study.controllers
    if names is not None:
        known = [t["name"] for t in tables]
        for n in names:
            if n not in known:
                raise StudyError(f"controller {n!r}: no [[controller]] of that name in {study.source} "
                                 f"(names: {', '.join(known)})")
        tables = [t for t in tables if t["name"] in names]
    return {t["name"]: design(study, name=t["name"]) for t in tables}


class _SynthesisEvaluator:
    """Design at one value of a parameter, analyse at every value (picklable)."""

    def __init__(self, study, name, parameter, values):
        self.study, self.name, self.parameter = study, name, parameter
        self.values = [float(v) for v in values]

    def __call__(self, point):
        from .control.synthesis import design

        value = point[self.parameter]
        edited = self.study.replace(self.parameter, value)
        K = design(edited, name=self.name).controller
        evaluator = ClosedLoopEvaluator(self.study, {self.name: K}, margin=False, nugap=False)
        rows = [evaluator.evaluate({self.parameter: v}) for v in self.values]
        return {"stable": [r["stable"][0] for r in rows], "h2_norm": [r["h2_norm"][0] for r in rows],
                "spectral_abscissa": [r["spectral_abscissa"][0] for r in rows]}


def synthesis_analysis(study, name, parameter, values, *, path=None, scheduler=None, progress=None):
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
    path, scheduler, progress
        As :func:`robustness_grid`.

    Returns
    -------
    xarray.Dataset
        ``h2_norm`` (dims ``designed_at``, ``analysed_at``, ``disturbance``),
        ``stable`` and ``spectral_abscissa`` (``designed_at``, ``analysed_at``).
    """
    from .grid import Grid, evaluate_grid

    values = [float(v) for v in values]
    evaluator = _SynthesisEvaluator(study, name, parameter, values)
    forces = len(study.disturbances) or len(study.actuators)
    ds = evaluate_grid(evaluator, Grid((parameter,), (np.asarray(values),)),
                       variables={"stable": ("analysed_at",), "h2_norm": ("analysed_at", "disturbance"),
                                  "spectral_abscissa": ("analysed_at",)},
                       coords={"analysed_at": values, "disturbance": list(range(forces))}, path=path,
                       scheduler=scheduler, progress=progress,
                       attrs={"study": str(study.source), "controller": name, "parameter": parameter},
                       description=f"synthesis x analysis ({name})")
    ds = ds.rename({parameter: "designed_at"})
    ds["stable"] = ds["stable"].astype(bool)
    unit = study.parameter_units(parameter).replace("**", "^")
    ds["designed_at"].attrs["units"] = ds["analysed_at"].attrs["units"] = unit
    ds["h2_norm"].attrs["units"] = "m/(N s^0.5)"
    return ds


# ----------------------------------------------------------------------------------------------
# Report sections


def _stable_ranges(x, stable):
    """``"a to b, c to d"``: the ranges of ``x`` where ``stable`` holds."""
    parts, start = [], None
    for k, s in enumerate(stable):
        if s and start is None:
            start = k
        if start is not None and (not s or k == len(stable) - 1):
            stop = k if s else k - 1
            parts.append(f"{x[start]:g}" if start == stop else f"{x[start]:g} to {x[stop]:g}")
            start = None
    return ", ".join(parts) if parts else "nowhere"


def robustness_section(report, ds, title, out, stem, files):
    """Add a robustness-grid section (figure, tables) to a report."""
    from . import plots
    from .studies import _figure

    sec = report.section(title)
    dims = [d for d in ds["stable"].dims if d != "controller"]
    sec.text(f"Controllers designed at {_describe_point(_design_point_of(ds))} and held fixed, in closed loop "
             f"(u = -K y) with the full plant over {' x '.join(f'{d} ({ds.sizes[d]} values)' for d in dims)}."
             + (" b(P, K) is the generalised stability margin at each point." if "stability_margin" in ds else "")
             + (" The nu-gap is measured from the design plant; where it is below the design margin b(P0, K), "
                "stability is guaranteed by the nu-gap test." if "robustly_stable" in ds else ""))
    name = _figure(out / f"{stem}.png", plots.robustness(ds, title=title))
    files.append(out / name)
    panels = ["closed-loop H2 norm from the (first) disturbance force to the deflection"]
    if "stability_margin" in ds:
        panels.append("b(P, K) of each controller" + (" with the nu-gap from the design plant (black)"
                                                       if "nugap" in ds else ""))
    if "peak_gain" in ds:
        panels.append("peak gain from the disturbance to the deflection, the worst sinusoidal amplification "
                      "(grey: open loop)")
    panels.append("largest real part of the closed-loop poles (grey: open loop)")
    sec.figure(name, "From the top: " + "; ".join(panels) + ".")
    x_dim = max(dims, key=lambda d: ds.sizes[d])
    others = [d for d in dims if d != x_dim]
    x = ds[x_dim].values
    rows = []
    for combo in _combinations(ds, others):
        sub = ds.sel(combo)
        for c in ds["controller"].values:
            s = sub.sel(controller=c)
            label = ", ".join(f"{k} = {v:g}" for k, v in combo.items())
            row = [str(c)] + ([label] if others else [])
            row.append(_stable_ranges(x, s["stable"].values))
            if "stability_margin" in s:
                b = s["stability_margin"].values
                row.append(float(np.min(b)))
                if "robustly_stable" in s:
                    guaranteed = _nugap_guaranteed(ds, combo, c, x_dim)
                    row.append(_stable_ranges(x, guaranteed))
            h2 = s["h2_norm"].isel(disturbance=0).values
            finite = h2[np.isfinite(h2)]
            row.append(float(np.max(finite)) if finite.size else math.inf)
            if "peak_gain" in s:
                with np.errstate(invalid="ignore", divide="ignore"):  # unstable open or closed loop: inf
                    ratio = (s["peak_gain"].isel(disturbance=0).values
                             / sub["open_loop_peak_gain"].isel(disturbance=0).values)
                finite = ratio[np.isfinite(ratio)]
                row.append(float(20 * np.log10(np.max(finite))) if finite.size else math.inf)
            rows.append(row)
    header = ["controller"] + (["fixed"] if others else []) + [f"stable for {x_dim}"]
    if "stability_margin" in ds:
        header.append("min b(P, K)")
        if "robustly_stable" in ds:
            header.append(f"guaranteed by delta_nu(P0, P) < b(P0, K) for {x_dim}")
    header.append("max H2 norm (stable points)")
    if "peak_gain" in ds:
        header.append("worst peak gain, closed / open loop [dB]")
    sec.table(header, rows)
    sec.text(f"Data: {stem}.nc")
    return sec


def _combinations(ds, dims):
    import itertools

    for values in itertools.product(*(ds[d].values for d in dims)):
        yield {d: float(v) for d, v in zip(dims, values)}


def _nugap_guaranteed(ds, combo, controller, x_dim):
    """Where ``delta_nu(P0, P) < b(P0, K)``, with ``b(P0, K)`` at the grid point nearest the design point."""
    sub = ds.sel(combo).sel(controller=controller)
    design = _design_point_of(ds)
    distance = np.abs(ds[x_dim].values - design[x_dim]) if x_dim in design else np.zeros(ds.sizes[x_dim])
    b0 = float(sub["stability_margin"].values[int(np.argmin(distance))])
    return sub["nugap"].values < b0


def _design_point_of(ds):
    """The design point a robustness dataset records, ``{parameter: value}``."""
    import json

    value = ds.attrs.get("design_point", "{}")
    return json.loads(value) if isinstance(value, str) else dict(value)


def _describe_point(point):
    """``speed = 40 m/s, tension = 300 N, ...``."""
    units = {"speed": " m/s", "tension": " N"}
    return ", ".join(f"{k} = {v:g}{units.get(k, '')}" for k, v in point.items())


def synthesis_section(report, ds, title, out, stem, files):
    """Add a synthesis x analysis table (thesis tables 5.8, 5.9) to a report."""
    sec = report.section(title)
    parameter = ds.attrs.get("parameter", "parameter")
    sec.text(f"The controller {ds.attrs.get('controller')!r} designed at each {parameter} (rows) and analysed at "
             f"each {parameter} (columns): closed-loop H2 norm from the first disturbance force to the deflection, "
             "x 1e3; 'unstable' where the loop is unstable.")
    analysed = ds["analysed_at"].values
    rows = []
    for d in ds["designed_at"].values:
        row = [f"{d:g}"]
        for a in analysed:
            s = ds.sel(designed_at=d, analysed_at=a)
            row.append(float(s["h2_norm"].isel(disturbance=0)) * 1e3 if bool(s["stable"]) else "unstable")
        rows.append(row)
    sec.table([f"designed at {parameter} \\ analysed at"] + [f"{a:g}" for a in analysed], rows)
    sec.text(f"Data: {stem}.nc")
    return sec


def robustness_sections(report, study, out, files, scheduler=None, progress=None):
    """Design every named controller and add the ``[robustness]`` studies to a report.

    Parameters
    ----------
    report : Report
    study : Study
        With ``[robustness]`` and ``[[controller]]`` tables.
    out : pathlib.Path
        Output folder: ``robustness_K.nc`` and ``synthesis_K.nc`` (each written
        point by point and resumed after an interruption) and figures.
    files : list
        Paths written are appended.
    scheduler, progress
        As :func:`robustness_grid`.
    """
    spec = study.robustness
    designs = design_all(study, spec.controllers)
    sec = report.section("Controllers for the robustness studies")
    sec.text("Each [[controller]] designed at the study's operating point (u = -K y) and checked on the full "
             "plant there.")
    rows = [[name, d.kind, int(d.order), "" if d.gamma is None else float(d.gamma), float(d.stability_margin),
             "stable" if d.stable else "UNSTABLE"] for name, d in designs.items()]
    sec.table(["name", "kind", "order", "gamma", "b(P0, K)", "loop at the design point"], rows)
    controllers = {name: d.controller for name, d in designs.items()}
    for k, grid_spec in enumerate(spec.grids):
        stem = f"robustness_{k}"
        ds = robustness_grid(study, controllers, grid_spec.grid(), path=out / f"{stem}.nc", scheduler=scheduler,
                             progress=progress, margin=spec.margin, nugap=spec.nugap, peak=spec.peak_gain)
        files.append(out / f"{stem}.nc")
        robustness_section(report, ds, grid_spec.title, out, stem, files)
    for k, item in enumerate(spec.limits):
        limit_section(report, study, controllers, item, out, f"limit_{k}", files)
    for k, item in enumerate(spec.synthesis):
        stem = f"synthesis_{k}"
        ds = synthesis_analysis(study, item.controller, item.over, item.values, path=out / f"{stem}.nc",
                                scheduler=scheduler, progress=progress)
        files.append(out / f"{stem}.nc")
        synthesis_section(report, ds, item.title, out, stem, files)


def _locus_crossing(x, abscissa, margin):
    """First crossing of ``abscissa + margin`` through zero along ``x``, linearly interpolated (``inf``: none)."""
    g = np.asarray(abscissa, dtype=float) + margin
    above = np.flatnonzero(g > 0.0)
    if above.size == 0:
        return math.inf
    k = int(above[0])
    if k == 0:
        return float(x[0])
    return float(x[k - 1] + (x[k] - x[k - 1]) * (-g[k - 1]) / (g[k] - g[k - 1]))


def limit_section(report, study, controllers, spec, out, stem, files):
    """The largest stable value of a load, open loop and with each controller (thesis 5.8).

    Each limit is found by :func:`sawblade.limits.stability_limit` (a scan
    for the first crossing, then bisection on the spectral abscissa) and
    checked against the crossing of a root locus on an even grid (linear
    interpolation: they agree to within one grid step); H2 norms of the
    deflection and the mean vibration energy over the same range come from
    :func:`sawblade.limits.h2_curves`.
    """
    from . import plots
    from .limits import h2_curves, root_locus, stability_limit
    from .studies import _figure

    model = study.model()
    if not model.is_affine(spec.over):
        raise StudyError(f"{study.source}: [[robustness.limit]] over {spec.over!r}: needs a parameter that enters "
                         "the model affinely (a load value, speed, tension, eta, xi)")
    disturbances = [d.at for d in study.disturbances] or None
    loops = {"open loop": None}
    loops.update(controllers)
    sec = report.section(spec.title)
    sec.text(f"The largest {spec.over} in [{spec.lower:g}, {spec.upper:g}] {study.parameter_units(spec.over)} "
             "at which the blade stays stable, open loop and with each controller held fixed (u = -K y): a scan "
             f"of {spec.samples} points brackets the first loss of stability, then bisection on the closed-loop "
             f"spectral abscissa narrows it to a relative {spec.tolerance:g}"
             + (f", with a decay rate of at least {spec.margin:g} 1/s required" if spec.margin else "")
             + ". The root locus on an even grid is the independent check.")
    rows, loci, curves, limits, data = [], {}, {}, {}, {}
    values = np.linspace(spec.lower, spec.upper, spec.locus) if spec.locus else None
    open_limit = None
    for name, K in loops.items():
        lim = stability_limit(model, spec.over, K, upper=spec.upper, lower=spec.lower, tolerance=spec.tolerance,
                              samples=spec.samples, margin=spec.margin)
        limits[name] = lim.limit
        if open_limit is None:
            open_limit = lim.limit
        row = [name, lim.limit if math.isfinite(lim.limit) else "stable over the range", lim.kind or "",
               "" if lim.frequency_hz is None else float(lim.frequency_hz),
               (lim.limit / open_limit) if math.isfinite(lim.limit) and math.isfinite(open_limit) and open_limit else ""]
        if values is not None:
            locus = root_locus(model, spec.over, values, K)
            loci[name] = locus
            crossing = _locus_crossing(values, locus["spectral_abscissa"].values, spec.margin)
            step = values[1] - values[0]
            row += [crossing if math.isfinite(crossing) else "none",
                    abs(crossing - lim.limit) / step if math.isfinite(crossing) and math.isfinite(lim.limit) else ""]
            curves[name] = h2_curves(model, spec.over, values, K, disturbances=disturbances)
            data[name] = curves[name]
        rows.append(row + [lim.note])
    header = ["loop", f"largest stable {spec.over}", "instability", "frequency [Hz]", "ratio to open loop"]
    if values is not None:
        header += ["root-locus crossing", "difference / locus step"]
    sec.table(header + ["note"], rows)
    if loci:
        name = _figure(out / f"{stem}.png", plots.stability_limits(loci, curves, limits, title=spec.title))
        files.append(out / name)
        sec.figure(name, "Root loci (frequency against growth rate) and the spectral abscissa against the load, "
                         "open loop (grey) and with each controller; below: the H2 norm from the (first) "
                         "disturbance force to the deflection at the sensors and the mean blade energy under a "
                         "white disturbance force of unit intensity. Dotted: the limits found by bisection.")
        import xarray as xr

        ds = xr.concat([curves[n].expand_dims(loop=[n]) for n in curves], dim="loop")
        ds["limit"] = (("loop",), np.array([limits[n] for n in curves]))
        ds.attrs.update(study=str(study.source), feedback="u = -K y", parameter=spec.over)
        ds.to_netcdf(out / f"{stem}.nc", engine="h5netcdf")
        files.append(out / f"{stem}.nc")
        sec.text(f"Data: {stem}.nc")
        energy_rows = []
        for n, c in curves.items():
            e = c["mean_energy"].isel(disturbance=0).values
            energy_rows.append([n, float(e[0]), float(e[len(e) // 2]) if np.isfinite(e[len(e) // 2]) else "unstable"])
        sec.table(["loop", f"mean energy at {spec.over} = {values[0]:g} [J/(N^2 s)]",
                   f"at {values[len(values) // 2]:g}"], energy_rows,
                  caption="vibration energy with and without control")
    return sec
