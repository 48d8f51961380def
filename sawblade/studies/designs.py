"""Designs over a study: the ``[controller]`` of a study file made into a controller, and its analysis.

:func:`design` builds the plant of the study (reduced to the modes the
controller acts on), synthesises the controller its kind names, closes the loop
on the full plant and reports poles, margins and warnings; :func:`analyse`
judges a given controller over a parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control.hinf import hinf
from ..control.loopshape import loopshape
from ..control.lqg import h2, lqg, lqg_gains
from ..control.rate import rate_feedback
from ..control.reduce import reduce_controller
from ..closedloop.evaluator import check_controller
from ..control.standard import partition
from ..errors import NumericalError, SawbladeWarning, StudyError, collecting, warn
from ..lti.loops import closed_loop_poles, lower_lft
from ..lti.norms import h2_norm
from ..lti.scaling import modal_balanced
from ..lti.stability import is_stable, pbh_test
from ..lti.statespace import format_eigenvalue, matrices, statespace
from ..plant import GeneralizedPlant, generalized_plant, plant
from ..robust.margin import stability_margin
from ..study.controllers import controller_settings, controller_table
from ..units import position_label
from ..study.tables import check_study

__all__ = ["NODE_TOLERANCE", "BAND_MODES", "WORST_SPEED_SAMPLES", "nodal_ratios", "nodal_warnings", "Design", "design",
           "analyse"]


#: ``|phi(x)| / max |phi|`` below which a transducer sits on a node of a mode.
NODE_TOLERANCE = 1e-3


#: Stationary modes checked for nodes when ``modes`` is not given.
BAND_MODES = 8


def _modes_and_grid(model, count):
    """Stationary modes and the trial functions on a grid over the blade."""
    omega, E = model.stationary_modes(count)
    if hasattr(model, "grid"):
        points = model.grid()[2]
    else:
        points = np.linspace(0.0, model.blade.span, 601)
    return omega, E, model.shape_functions(points) @ E


def nodal_ratios(model, points, count=BAND_MODES):
    """``|phi_k(x)| / max |phi_k|`` of the lowest ``count`` stationary modes at each point.

    The modal controllability (actuator) or observability (sensor) of each mode
    at ``x``, relative to the mode's largest amplitude on the blade.

    Parameters
    ----------
    model : ParametricSystem
    points : sequence
        Positions [m]: ``x`` values, or ``(x, y)`` on a plate.
    count : int

    Returns
    -------
    omega : ndarray
        The modes' frequencies [rad/s].
    ratios : ndarray
        Shape ``(points, modes)``.
    """
    count = min(int(count), model.size)
    omega, E, on_grid = _modes_and_grid(model, count)
    peak = np.max(np.abs(on_grid), axis=0)
    at = np.array(points, dtype=float).reshape(len(points), -1)
    values = model.shape_functions(at if at.shape[1] == 2 else at[:, 0]) @ E
    return omega, np.abs(values) / np.maximum(peak, np.finfo(float).tiny)


def nodal_warnings(model, count=BAND_MODES, tolerance=NODE_TOLERANCE):
    """Warn for each actuator and sensor on a node (nodal line) of a mode in the design band.

    Parameters
    ----------
    model : ParametricSystem
        The blade with its transducers.
    count : int
        Stationary modes in the design band (the lowest ``count``).
    tolerance : float
        ``|phi_k(x)| / max |phi_k|`` below which ``x`` counts as on a node.

    Returns
    -------
    list of str
        The messages, each also issued as a :class:`~sawblade.errors.SawbladeWarning`.
    """
    messages = []
    for group, items in (("actuator", model.actuators), ("sensor", model.sensors)):
        if not items:
            continue
        omega, ratios = nodal_ratios(model, [item.at for item in items], count)
        for k, item in enumerate(items):
            at, ratio = item.at, ratios[k]
            for mode in np.flatnonzero(ratio < tolerance):
                w = omega[mode]
                frequency = f"{w / (2 * math.pi):.4g} Hz" if np.isfinite(w) else "not oscillatory"
                where = position_label(at)
                role = "uncontrollable from it" if group == "actuator" else "unobservable by it"
                text = (f"{group}[{k}] at {where} sits on a node of stationary mode {mode + 1} ({frequency}): "
                        f"|phi(x)| / max |phi| = {ratio[mode]:.2g}, so the mode is (nearly) {role}")
                messages.append(text)
                warn(text, SawbladeWarning, stacklevel=2)
    return messages


@dataclass(frozen=True, eq=False)
class Design:
    """A controller designed from a study file; ``controller`` is for ``u = -K y``.

    Attributes
    ----------
    kind : str
        ``"rate"``, ``"lqg"``, ``"h2"``, ``"hinf"``, ``"hinf_loopshaping"``, ``"envelope"`` or ``"scheduled"``.
    controller : control.StateSpace
        From the sensor outputs to the actuator commands, for ``u = -K y``.
    order : int
        Number of states of the controller.
    gamma, gamma_min : float or None
        H-infinity methods: the bound designed for and the smallest achievable
        (verified) one.
    stability_margin : float
        ``b(P, K)`` with the full plant ``P`` at the design point (0 if unstable),
        computed when first read (a Hamiltonian-certified H-infinity norm:
        the costliest number of most designs, which a synthesis grid, using
        the controller only, never reads).
    closed_loop_poles : ndarray
        Poles of the loop with the full plant [1/s], by increasing magnitude.
    stable : bool
    settings : dict
        The validated ``[controller]`` settings, with the design point.
    plant : control.StateSpace
        The full plant at the design point.
    details : dict
        Method-specific numbers (``gamma_reported``, ``achieved_gamma``, ``h2_cost``...).
    schedule : ScheduledController or None
        ``kind = "scheduled"``: the controller ``K(c)`` on the measured speed
        (``controller`` is ``K`` at the study's speed).
    """

    kind: str
    controller: object
    order: int
    gamma: float | None
    gamma_min: float | None
    closed_loop_poles: np.ndarray
    stable: bool
    settings: dict
    plant: object = None
    details: dict = field(default_factory=dict)
    schedule: object = None

    @property
    def stability_margin(self):
        """``b(P, K)`` at the design point, 0 if unstable (:func:`sawblade.robust.stability_margin`, once)."""
        value = self.__dict__.get("_stability_margin")
        if value is None:
            value = float(stability_margin(self.plant, self.controller, sign=-1)) if self.stable else 0.0
            object.__setattr__(self, "_stability_margin", value)     # frozen: the one value, kept
        return value

    def summary(self):
        """A JSON-ready dict with the keys of ``sawblade design --json``."""
        out = {"kind": self.kind, "order": int(self.order), "gamma": self.gamma, "gamma_min": self.gamma_min,
               "stability_margin": float(self.stability_margin),
               "closed_loop_poles": [[float(z.real), float(z.imag)] for z in self.closed_loop_poles],
               "stable": bool(self.stable), "settings": self.settings}
        out.update(self.details)
        return out


def _transfer(weight, size):
    """``{"num", "den"}`` as a diagonal ``size x size`` system (None stays None)."""
    import control as ct

    if weight is None:
        return None
    W = ct.ss(ct.tf(weight["num"], weight["den"]))
    if size == 1:
        return W
    return ct.append(*([W] * size))


def _weighted_plant(model, study, settings, **point):
    """The generalised plant of the ``[controller]`` weights (see :func:`controller_settings`) at a point."""

    points = [d.at for d in study.disturbances] or None
    noise = settings.get("sensor_noise")
    noise_weight = None if noise is None else np.sqrt(np.asarray(noise, dtype=float))
    GP = generalized_plant(model, disturbances=points, control_weight=math.sqrt(settings["control_weight"]),
                           noise_weight=noise_weight, **point)
    A, B, C, D = matrices(GP.system)
    ny = GP.measurements
    deflections = GP.performance - GP.controls
    forces = GP.exogenous - ny
    C, D, B = C.copy(), D.copy(), B.copy()
    C[:deflections] *= math.sqrt(settings["state_weight"])
    D[:deflections] *= math.sqrt(settings["state_weight"])
    B[:, :forces] *= math.sqrt(settings["process_noise"])
    D[:, :forces] *= math.sqrt(settings["process_noise"])
    system = statespace(A, B, C, D, inputs=GP.system.input_labels, outputs=GP.system.output_labels)
    return GeneralizedPlant(system, GP.exogenous, GP.controls, GP.performance, GP.measurements)


def _lqg_of(GP, gains=False):
    """The LQG controller (``gains``: its gains ``F``, ``L`` in the plant's coordinates) of the problem a
    generalised plant without cross terms poses."""
    A, B, C, D, nw, nu, nz, ny = partition(GP)
    B1, B2, C1, C2 = B[:, :nw], B[:, nw:], C[:nz], C[nz:]
    D12, D21 = D[:nz, nw:], D[nz:, :nw]
    if np.any(D[:nz, :nw]) or np.any(np.abs(D12.T @ C1) > 0) or np.any(np.abs(B1 @ D21.T) > 0):
        raise StudyError("lqg: the generalised plant has cross terms (D11, D12^T C1 or B1 D21^T non-zero)")
    P = statespace(A, B2, C2, D[nz:, nw:])
    return (lqg_gains if gains else lqg)(P, C1.T @ C1, D12.T @ D12, np.eye(nw), D21 @ D21.T, noise_input=B1)


def _design_envelope(study, settings, seen):
    """``kind = "envelope"``: :func:`sawblade.closedloop.envelope.design_envelope` on the study's full model."""
    from ..closedloop.envelope import design_envelope

    model = study.model()
    start = None
    if settings["start"] is not None:
        if settings["start"] in seen:
            raise StudyError(f"controller.start = {settings['start']!r}: the starts form a cycle "
                             f"({' -> '.join(seen + (settings['start'],))})")
        start = design(study, settings["start"], _seen=seen + (settings["name"],)).controller
    points = [d.at for d in study.disturbances] or None
    if settings["objective"] == "cutting_load":
        return _design_cutting_load(study, model, settings, start, points)
    result = design_envelope(model, settings["envelope"], order=settings["order"], objective=settings["objective"],
                             start=start, structure=settings["structure"], starts=settings["starts"],
                             grid=settings["grid"], disturbances=points, iterations=settings["iterations"],
                             seed=settings["seed"], demand=settings.get("demand"))

    details = {"envelope_design": result.summary(), "worst_value": float(result.worst_value),
               "certified": bool(result.certified),
               "envelope_history": [[r, s, i, v if math.isfinite(v) else None] for r, s, i, v in result.history]}
    return _envelope_design(model, result.controller, settings, details, result.worst_point, points)


def _design_cutting_load(study, model, settings, start, points):
    """``objective = "cutting_load"``: :func:`sawblade.closedloop.cutload.design_cutting_load`."""
    from ..closedloop.cutload import design_cutting_load

    (key, (low, high)), = settings["envelope"].items()
    result = design_cutting_load(model, key, high, low=low, start=start, structure=settings["structure"],
                                 order=settings["order"], starts=settings["starts"], loads=settings["grid"],
                                 iterations=settings["iterations"], seed=settings["seed"], disturbances=points)
    details = {"cutting_load_design": result.summary(), "limit": float(result.limit),
               "certified": bool(result.certified)}
    return _envelope_design(model, result.controller, settings, details)


def _envelope_design(model, K, settings, details, worst_point=None, points=None):
    """The :class:`Design` of a ``kind = "envelope"`` controller, judged on the full plant at the study's point.

    With a ``sample_rate``, the sampled loop is checked at ``worst_point`` (the envelope's worst point; the
    cutting-load objective has none: its worst point is the stability limit itself, where no sampled loop is
    expected to keep the continuous one's margin).
    """
    P0 = plant(model)
    poles = closed_loop_poles(P0, K)
    stable = is_stable(poles)
    full = dict(settings)
    full["envelope"] = {k: list(v) for k, v in settings["envelope"].items()}
    full["design_point"] = {k: float(v) for k, v in model.parameters.items()}
    full["design_states"] = full["plant_states"] = int(P0.nstates)
    if settings["sample_rate"] is not None and worst_point is not None:
        from ..closedloop.scheduled import sampled_loop_check
        from ..control.discrete import discretise

        Kd = discretise(K, settings["sample_rate"], prewarp=settings["prewarp"])
        details["sampled_loop"] = _sampled_warning(sampled_loop_check(model, K, Kd, worst_point, points))
    return Design(kind="envelope", controller=K, order=int(K.nstates), gamma=None, gamma_min=None,
                  closed_loop_poles=poles, stable=stable, settings=full, plant=P0,
                  details=details)


def _scheduled_gains(design_model, study, settings, shaped, speed):
    """``(F, L)`` of the design of ``settings["design"]`` at one speed, in the coordinates of ``shaped(speed)``."""
    import control as ct

    if settings["design"] == "hinf_loopshaping":
        # the shaped plant is given as it is, so loopshape's transform leads back to the common coordinates
        result = loopshape(statespace(*shaped(speed)), None, None, settings["factor"])
        T = result.transform
        Ak, Bk, Ck, _ = matrices(result.K_inf)          # K_inf estimates -x_s: u = F x_hat, gain -B_k
        return -np.linalg.solve(T.T, Ck.T).T, -T @ Bk
    GP = _weighted_plant(design_model, study, settings, speed=speed)
    A, B, C, D = shaped(speed)
    A_gp, B_gp, C_gp, _ = matrices(GP.system)
    nw, nz = GP.exogenous, GP.performance
    # the same realisation, up to the rounding of the speed polynomial's fit
    same = all(np.linalg.norm(X - Y, 1) <= 1e-10 * max(np.linalg.norm(Y, 1), 1e-300)
               for X, Y in ((A_gp, A), (B_gp[:, nw:], B), (C_gp[nz:], C)))
    if not same or isinstance(GP.system, ct.TransferFunction):
        raise NumericalError("scheduled: the generalised plant's realisation differs from the plant's")
    return _lqg_of(GP, gains=True)


#: Frozen speeds per grid interval at which a scheduled design looks for its worst peak gain.
WORST_SPEED_SAMPLES = 8


def _sampled_warning(check):
    """The sampled-loop check, with a SawbladeWarning when it fails."""
    if not check["within"]:
        warn(f"the discretised controller's sampled loop at {check['point']} is "
             f"{'stable' if check['stable'] else 'UNSTABLE'} with peak gain {check['peak_gain']:.4g} m/N "
             f"against {check['continuous_peak_gain']:.4g} m/N continuous (allowed: {check['tolerance']:.0%});"
             f" raise controller.sample_rate", SawbladeWarning, stacklevel=3)
    return check


def _sampled_schedule(model, study, schedule, settings):
    """The Tustin table of a schedule, interpolated as its header does, closed with the ZOH plant at the worst
    frozen speed (largest peak gain disturbance -> deflection on ``WORST_SPEED_SAMPLES`` speeds per interval)."""
    from ..closedloop.scheduled import frozen_peak_gains, sampled_loop_check
    from ..control.discrete import discrete_at, discrete_schedule

    points = [d.at for d in study.disturbances] or None
    c = schedule.speeds
    speeds = np.unique(np.concatenate([np.linspace(a, b, WORST_SPEED_SAMPLES + 1) for a, b in zip(c[:-1], c[1:])]))
    gains = frozen_peak_gains(model, schedule, speeds, points)
    worst = float(speeds[int(np.argmax(gains))])
    table = discrete_schedule(schedule, settings["sample_rate"], prewarp=settings["prewarp"])
    check = sampled_loop_check(model, schedule(worst), discrete_at(table, c, worst), {"speed": worst}, points)
    return _sampled_warning(dict(check, worst_speed=worst, worst_peak_gain=float(np.max(gains))))


def _design_scheduled(study, settings):
    """``kind = "scheduled"``: the gains of ``design`` at each grid speed, interpolated (see the module notes of
    :mod:`sawblade.control.schedule`), judged at every grid speed and certified over the grid's range."""
    from ..closedloop.certify import state_polynomial
    from ..closedloop.scheduled import certify_schedule
    from ..control.loopshape import check_weight
    from ..control.schedule import ScheduledController
    from ..lti.statespace import series_matrices

    model = study.model()
    speeds = [float(c) for c in settings["at"]]
    for k, c in enumerate(speeds):
        try:
            study.replace("speed", c)  # every check of the study file
        except StudyError as err:
            raise StudyError(f"controller.at[{k}] = {c:g}: {err}") from None
    count = settings["modes"]
    if count is not None and count > model.size:
        raise StudyError(f"controller.modes = {count}: the model has only {model.size} degrees of freedom")
    design_model = model.modal(count) if count else model
    _, B, C, D = matrices(plant(design_model, speed=speeds[0]))
    if np.any(D):
        raise StudyError("kind = 'scheduled': needs a strictly proper plant (no feedthrough from the commands to the "
                         "sensors)")
    parts = state_polynomial(design_model, None, "speed", (speeds[0], speeds[-1]))
    m, p = B.shape[1], C.shape[0]
    weights = []
    for key, size, side in (("W1", m, "inputs"), ("W2", p, "outputs")):
        W = settings.get(key)
        weights.append(None if W is None else matrices(check_weight(_transfer(W, size), f"controller.{key}", size,
                                                                    side)))
    W1, W2 = weights
    identity = (np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.eye(m))
    first = series_matrices((parts[0], B, C, D), W1 or identity)
    shaped0 = series_matrices(W2 or (np.zeros((0, 0)), np.zeros((0, p)), np.zeros((p, 0)), np.eye(p)), first)
    offset, n = (0 if W1 is None else W1[0].shape[0]), parts[0].shape[0]
    shaped_parts = [shaped0[0]]
    for Ak in parts[1:]:
        part = np.zeros_like(shaped0[0])
        part[offset:offset + n, offset:offset + n] = Ak
        shaped_parts.append(part)

    def shaped(c):
        return (sum(c ** k * P for k, P in enumerate(shaped_parts)),) + tuple(shaped0[1:])
    gains = [_scheduled_gains(design_model, study, settings, shaped, c) for c in speeds]
    P0 = plant(model)
    schedule = ScheduledController(np.array(speeds), tuple(shaped_parts), shaped0[1], shaped0[2],
                                   np.stack([g[0] for g in gains]), np.stack([g[1] for g in gains]), W1, W2,
                                   settings["design"], tuple(f"sensor[{k}]" for k in range(p)),
                                   tuple(f"actuator[{k}]" for k in range(m)))
    grid = []
    for c in speeds:
        Kc, Pc = schedule(c), plant(model, speed=c)
        poles_c = closed_loop_poles(Pc, Kc)
        stable_c = is_stable(poles_c)
        grid.append({"speed": c, "stable": bool(stable_c),
                     "stability_margin": float(stability_margin(Pc, Kc, sign=-1)) if stable_c else 0.0})
    K = schedule(model.parameters["speed"])
    poles = closed_loop_poles(P0, K)
    stable = is_stable(poles)
    try:
        certificate = certify_schedule(model, schedule).to_dict()
    except NumericalError as err:
        certificate = {"parameter": "speed", "interval": [speeds[0], speeds[-1]], "undecided": str(err)}
    full = dict(settings)
    full["design_point"] = {k: float(v) for k, v in model.parameters.items()}
    full["design_states"] = int(schedule.B.shape[0])
    full["plant_states"] = int(P0.nstates)
    details = {"schedule": {"on": "speed", "at": speeds, "design": settings["design"], "grid": grid},
               "certified": certificate}
    if settings["sample_rate"] is not None:
        details["sampled_loop"] = _sampled_schedule(model, study, schedule, settings)
    return Design(kind="scheduled", controller=K, order=int(K.nstates), gamma=None, gamma_min=None,
                  closed_loop_poles=poles, stable=stable, settings=full, plant=P0,
                  details=details, schedule=schedule)


#: designs already made in this process, by study identity and controller table, with the warnings they gave
_DESIGNS = {}
_DESIGNS_KEPT = 8


def design(study, name=None, _seen=()):
    """Design the study's ``[controller]`` at its operating point.

    Parameters
    ----------
    study : Study
        With at least one actuator and one sensor, and a ``[controller]`` table
        (see :func:`controller_settings` for its keys) or ``[[controller]]`` tables.
    name : str, optional
        Which ``[[controller]]`` (by its ``name``); default: the first.

    Returns
    -------
    Design

    Notes
    -----
    With ``modes = N`` the design model is the Galerkin projection on the
    lowest ``N`` stationary modes (:meth:`ParametricSystem.modal`); the loop
    is always judged with the full plant (a :class:`SawbladeWarning` reports
    spillover: a design-model loop that is stable while the full one is not).
    ``lqg``, ``h2`` and ``hinf`` share the generalised plant of
    :func:`sawblade.plant.generalized_plant` with the disturbances of the
    study (its actuator points if it has none) and the deflection at the
    sensor points as performance, weighted as
    ``z = [state_weight^1/2 w(x_s); control_weight^1/2 u]`` and
    ``w = [process_noise^1/2 f_d; sensor_noise^1/2 n]``; ``lqg`` poses the
    same problem as ``h2`` (``Q = state_weight C_z^T C_z``,
    ``R = control_weight``, ``W = process_noise``, ``V = sensor_noise``) and
    gives the same controller. ``hinf_loopshaping`` shapes the plant with
    ``W1``, ``W2`` (the same SISO weight on every channel) and calls
    :func:`sawblade.loopshape`. ``envelope`` designs one fixed controller for
    the ``envelope`` ranges on the full model
    (:func:`sawblade.closedloop.envelope.design_envelope`), from the design
    named by ``start``; with ``objective = "cutting_load"`` and one range
    ``envelope = { "load.K.value" = "low:high" }`` it maximises the certified
    stable range of that load instead
    (:func:`sawblade.closedloop.cutload.design_cutting_load`, ``grid`` design
    loads; ``details["limit"]`` and ``details["cutting_load_design"]``);
    ``details["envelope_design"]`` has its certificates,
    worst case, the bound ``demand`` on the commands' peak gain (if given)
    and its worst value, and timings. Rate feedback is oriented by the sign of each

    sensor's gain (every actuator pushes towards ``+w`` for a positive
    command).

    With ``order = r`` the synthesised controller is reduced to ``r`` states
    by :func:`sawblade.control.reduce_controller` (``reduction``: its
    method) against the full plant; the design is then the reduced
    controller, its poles and stability those of its loop with the full plant
    (a :class:`SawbladeWarning` when the reduction destabilises it), and
    ``details["reduction_result"]`` (also in ``settings``, hence in
    ``K.json``) holds the method, both orders, the Hankel singular values,
    the a priori bound (balanced truncation), the actual
    ``||K - K_r||_inf`` and ``b(P, K)`` before and after. ``prewarp`` is
    carried in ``settings`` for the Tustin discretisation of ``K.json``.

    Raises
    ------
    StudyError
        For a missing or invalid ``[controller]``, or a study without actuators
        or sensors.
    NumericalError
        When the plant is not stabilisable or detectable or a synthesis fails.
    """

    from ..grid import fingerprint
    from ..study.parameters import study_identity

    table = controller_table(check_study(study), name)
    key = fingerprint([str(study.source), study_identity(study), table, list(_seen)])
    if key not in _DESIGNS:  # a report asks for one design from several sections: made once
        try:  # collecting(), not warnings.catch_warnings, whose exit makes Python show shown warnings again
            with collecting() as said:
                result = _design(study, table, _seen)
        except BaseException:  # a failed design still says what it noticed first (a transducer on a node...)
            for message, category in said:
                warn(message, category, stacklevel=2)
            raise
        _DESIGNS[key] = (result, list(said))
        while len(_DESIGNS) > _DESIGNS_KEPT:
            _DESIGNS.pop(next(iter(_DESIGNS)))
    result, said = _DESIGNS[key]
    for message, category in said:  # as often as the design is asked for, as before
        warn(message, category, stacklevel=2)
    return result


def _design(study, table, _seen):
    """:func:`design` itself (``table``: the controller's table)."""
    settings = controller_settings(table, study.source)
    kind = settings["kind"]
    if not study.actuators or not study.sensors:
        raise StudyError(f"{study.source}: a controller needs at least one [[actuator]] and one [[sensor]]")
    if kind == "envelope":
        return _design_envelope(study, settings, _seen)
    if kind == "scheduled":
        return _design_scheduled(study, settings)
    model = study.model()
    P0 = plant(model)
    count = settings["modes"]
    if count is not None and count > model.size:
        raise StudyError(f"controller.modes = {count}: the model has only {model.size} degrees of freedom")
    notes = nodal_warnings(model, count or BAND_MODES)
    A0, B0, C0, _ = matrices(P0)
    A0, B0, C0, _ = modal_balanced(A0, B0, C0)
    pbh_test(A0, B0, columns=True, region="closed right half plane",
         failure="no controller can stabilise this plant: {mode} is uncontrollable from the actuators ({test})")
    pbh_test(A0, C0, columns=False, region="closed right half plane",
         failure="no controller can stabilise this plant: {mode} is unobservable from the sensors ({test})")
    design_model = model.modal(count) if count else model
    P = plant(design_model)
    details = {}
    gamma = gamma_min = None
    if kind == "rate":
        gains = [settings["gain"] * math.copysign(1.0, s.gain) for s in study.sensors]
        K = rate_feedback(P, gains, settings["rolloff"], settings["damping_ratio"],
                          [s.measures for s in study.sensors])
        if settings["rolloff"] is None:
            details["rolloff"] = float(abs(np.linalg.eigvals(K.A[:2, :2])[0]))
    elif kind in ("lqg", "h2", "hinf"):
        GP = _weighted_plant(design_model, study, settings)
        if kind == "hinf":
            result = hinf(GP, settings["factor"], settings["gamma"])
            K, gamma, gamma_min = result.K, result.gamma, result.gamma_min
            details.update(gamma_reported=result.gamma_reported, achieved_gamma=result.achieved,
                           peak_frequency_rad_s=result.omega)
        else:
            K = h2(GP) if kind == "h2" else _lqg_of(GP)
            details["h2_cost"] = h2_norm(lower_lft(GP, K))
    else:

        m, p = P.ninputs, P.noutputs
        result = loopshape(P, _transfer(settings["W1"], m), _transfer(settings["W2"], p), settings["factor"])
        K, gamma, gamma_min = result.K, float(result.gamma), float(result.gamma_min)
        details["shaped_margin"] = float(result.margin)
    Ak, Bk, Ck, Dk = matrices(K)
    K = statespace(Ak, Bk, Ck, Dk, inputs=[f"sensor[{k}]" for k in range(P0.noutputs)],
            outputs=[f"actuator[{k}]" for k in range(P0.ninputs)])
    poles = closed_loop_poles(P0, K)
    stable = is_stable(poles)
    if count and not stable and is_stable(closed_loop_poles(P, K)):
        warn(f"spillover: the controller stabilises the {count}-mode design model but not the full plant "
             f"(closed-loop pole at {format_eigenvalue(poles[np.argmax(poles.real)])}); keep more modes or roll the "
             f"controller off", SawbladeWarning, stacklevel=2)
    elif not stable:
        warn(f"the controller does not stabilise the plant at the design point (closed-loop pole at "
             f"{format_eigenvalue(poles[np.argmax(poles.real)])})", SawbladeWarning, stacklevel=2)
    if settings["order"] is not None:
        K, poles, stable, details["reduction_result"] = _reduce(P0, K, settings)
    full = dict(settings)
    if "reduction_result" in details:
        full["reduction_result"] = details["reduction_result"]
    full["design_point"] = {k: float(v) for k, v in model.parameters.items()}
    full["design_states"] = int(P.nstates)
    full["plant_states"] = int(P0.nstates)
    if notes:
        details["nodes"] = notes
    return Design(kind=kind, controller=K, order=int(K.nstates), gamma=gamma, gamma_min=gamma_min,
                  closed_loop_poles=poles, stable=stable, settings=full, plant=P0,
                  details=details)


def _reduce(P0, K, settings):
    """``[controller] order``: the controller reduced and its loop with the full plant checked.

    Returns ``(K_r, closed-loop poles, stable, report)``; the report holds the
    method, both orders, the Hankel singular values, the a priori bound
    (balanced truncation) and the actual ``||K - K_r||_inf``, ``b(P, K)`` of
    both loops and its change.
    """
    order, method = settings["order"], settings["reduction"]
    if order >= K.nstates:
        where = f" in [[controller]] {settings['name']!r}" if settings.get("name") else ""
        raise StudyError(f"controller.order = {order}{where}: must lie in [1, {K.nstates - 1}] (below the full order "
                         f"{K.nstates} of the {settings['kind']} controller)")
    try:
        red = reduce_controller(P0, K, order, method=method)
    except StudyError as err:
        raise StudyError(f"controller.order = {order} (reduction = {method!r}): {err}") from None
    Kr = statespace(*matrices(red.K), inputs=list(K.input_labels), outputs=list(K.output_labels))
    poles = closed_loop_poles(P0, Kr)
    stable = is_stable(poles)
    if not stable:
        warn(f"the reduced controller ({method}, order {red.order} of {red.full_order}) does not stabilise "
             f"the plant (closed-loop pole at {format_eigenvalue(poles[np.argmax(poles.real)])}); the full "
             f"one does (b(P, K) = {red.margin_full:.4g})", SawbladeWarning, stacklevel=3)
    hsv = red.hankel_singular_values
    report = {"method": method, "order": int(red.order), "full_order": int(red.full_order),
              "kept_exactly": int(red.kept_exactly),
              "hankel_singular_values": None if hsv is None else [float(v) for v in hsv],
              "error_bound": None if red.error_bound is None else float(red.error_bound),
              "error": float(red.error), "stable": bool(stable),
              "stability_margin_full": float(red.margin_full), "stability_margin": float(red.margin),
              "margin_change": float(red.margin_change), "performance_loss": float(red.performance_loss)}
    return Kr, poles, stable, report


def analyse(study, K, parameter=None, values=None, where="controller"):
    """A fixed controller in closed loop with the study's plant over a parameter.

    Parameters
    ----------
    study : Study
        The plant (actuators, sensors, disturbances) at its operating point.
    K : control.StateSpace
        Controller for ``u = -K y``.
    parameter : str, optional
        A numeric parameter of the study (``speed``, ``tension``, ``load.0.value``,
        ``blade.thickness``...). Default: none, the operating point alone.
    values : sequence of float, optional
        Its values (SI).
    where : str
        Where ``K`` came from, for messages.

    Returns
    -------
    dict
        Lists over the values: ``values``, ``stable``, ``h2_norm`` (for each
        value, one H2 norm per disturbance of the closed loop from that
        disturbance force [N] to the deflection at the sensor points [m]; inf
        when unstable), ``stability_margin`` (``b(P, K)``), ``nugap``
        (``delta_nu(P, P0)`` with ``P0`` the plant of the study as written),
        ``spectral_abscissa`` (largest real part of the closed-loop poles
        [1/s]) and ``closed_loop_poles``; plus ``parameter``.
    """
    from ..closedloop.evaluator import ClosedLoopEvaluator

    from ..study.parameters import check_acting

    check_controller(K, check_study(study), where)
    evaluator = ClosedLoopEvaluator(study, {where: K}, certified=True)
    if parameter is None:
        parameter, values = "speed", [study.operation.speed]
    else:
        check_acting(study, parameter, "loop", where=f"--over {parameter}")
    values = [float(v) for v in values]
    study.check_values(parameter, values)  # every check of the study file
    out = {"parameter": parameter, "values": values, "stable": [], "h2_norm": [], "stability_margin": [],
           "nugap": [], "spectral_abscissa": [], "closed_loop_poles": []}
    for value in values:
        result = evaluator.evaluate({parameter: value}, poles=True)
        for key in ("stable", "h2_norm", "stability_margin", "spectral_abscissa"):
            out[key].append(result[key][0])
        out["nugap"].append(result["nugap"])
        out["closed_loop_poles"].append([[float(z.real), float(z.imag)] for z in result["closed_loop_poles"][0]])
    return out
