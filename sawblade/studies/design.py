"""Designs over a study: the ``[controller]`` of a study file made into a controller, and its analysis.

:func:`design` builds the plant of the study (reduced to the modes the
controller acts on), synthesises the controller its kind names, closes the loop
on the full plant and reports poles, margins and warnings; :func:`analyse`
judges a given controller over a parameter.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..control.hinf import hinf
from ..control.loopshape import loopshape
from ..control.lqg import h2, lqg
from ..control.rate import rate_feedback
from ..control.reduce import reduce_controller
from ..closedloop.evaluator import check_controller
from ..control.standard import partition
from ..errors import SawbladeWarning, StudyError
from ..lti.loops import closed_loop_poles, lower_lft
from ..lti.norms import h2_norm
from ..lti.scaling import modal_balanced
from ..lti.stability import is_stable, pbh_test
from ..lti.statespace import format_eigenvalue, matrices, statespace
from ..plant import GeneralizedPlant, generalized_plant, plant
from ..robust.margin import stability_margin
from ..study.controllers import controller_settings, controller_table

__all__ = ["NODE_TOLERANCE", "BAND_MODES", "nodal_warnings", "Design", "design", "analyse"]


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
    count = min(int(count), model.size)
    omega, E, on_grid = _modes_and_grid(model, count)
    peak = np.max(np.abs(on_grid), axis=0)
    messages = []
    for group, items in (("actuator", model.actuators), ("sensor", model.sensors)):
        for k, item in enumerate(items):
            at = item.at
            point = np.array([at], dtype=float).reshape(1, -1)
            values = model.shape_functions(point if point.shape[1] == 2 else point[:, 0]) @ E
            ratio = np.abs(values[0]) / np.maximum(peak, np.finfo(float).tiny)
            for mode in np.flatnonzero(ratio < tolerance):
                w = omega[mode]
                frequency = f"{w / (2 * math.pi):.4g} Hz" if np.isfinite(w) else "not oscillatory"
                where = f"x = {at:g} m" if np.ndim(at) == 0 else f"(x, y) = ({at[0]:g}, {at[1]:g}) m"
                role = "uncontrollable from it" if group == "actuator" else "unobservable by it"
                text = (f"{group}[{k}] at {where} sits on a node of stationary mode {mode + 1} ({frequency}): "
                        f"|phi(x)| / max |phi| = {ratio[mode]:.2g}, so the mode is (nearly) {role}")
                messages.append(text)
                warnings.warn(text, SawbladeWarning, stacklevel=2)
    return messages


@dataclass(frozen=True, eq=False)
class Design:
    """A controller designed from a study file; ``controller`` is for ``u = -K y``.

    Attributes
    ----------
    kind : str
        ``"rate"``, ``"lqg"``, ``"h2"``, ``"hinf"``, ``"hinf_loopshaping"`` or ``"envelope"``.
    controller : control.StateSpace
        From the sensor outputs to the actuator commands, for ``u = -K y``.
    order : int
        Number of states of the controller.
    gamma, gamma_min : float or None
        H-infinity methods: the bound designed for and the smallest achievable
        (verified) one.
    stability_margin : float
        ``b(P, K)`` with the full plant ``P`` at the design point (0 if unstable).
    closed_loop_poles : ndarray
        Poles of the loop with the full plant [1/s], by increasing magnitude.
    stable : bool
    settings : dict
        The validated ``[controller]`` settings, with the design point.
    plant : control.StateSpace
        The full plant at the design point.
    details : dict
        Method-specific numbers (``gamma_reported``, ``achieved_gamma``, ``h2_cost``...).
    """

    kind: str
    controller: object
    order: int
    gamma: float | None
    gamma_min: float | None
    stability_margin: float
    closed_loop_poles: np.ndarray
    stable: bool
    settings: dict
    plant: object = None
    details: dict = field(default_factory=dict)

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


def _weighted_plant(model, study, settings):
    """The generalised plant of the ``[controller]`` weights (see :func:`controller_settings`)."""

    points = [d.at for d in study.disturbances] or None
    noise = settings.get("sensor_noise")
    noise_weight = None if noise is None else np.sqrt(np.asarray(noise, dtype=float))
    GP = generalized_plant(model, disturbances=points, control_weight=math.sqrt(settings["control_weight"]),
                           noise_weight=noise_weight)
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


def _lqg_of(GP):
    """The LQG controller of the problem a generalised plant without cross terms poses."""
    A, B, C, D, nw, nu, nz, ny = partition(GP)
    B1, B2, C1, C2 = B[:, :nw], B[:, nw:], C[:nz], C[nz:]
    D12, D21 = D[:nz, nw:], D[nz:, :nw]
    if np.any(D[:nz, :nw]) or np.any(np.abs(D12.T @ C1) > 0) or np.any(np.abs(B1 @ D21.T) > 0):
        raise StudyError("lqg: the generalised plant has cross terms (D11, D12^T C1 or B1 D21^T non-zero)")
    P = statespace(A, B2, C2, D[nz:, nw:])
    return lqg(P, C1.T @ C1, D12.T @ D12, np.eye(nw), D21 @ D21.T, noise_input=B1)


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
    result = design_envelope(model, settings["envelope"], order=settings["order"], objective=settings["objective"],
                             start=start, structure=settings["structure"], starts=settings["starts"],
                             grid=settings["grid"], disturbances=points, iterations=settings["iterations"],
                             seed=settings["seed"])
    P0 = plant(model)
    K = result.controller
    poles = closed_loop_poles(P0, K)
    stable = is_stable(poles)
    margin = stability_margin(P0, K, sign=-1) if stable else 0.0
    full = dict(settings)
    full["envelope"] = {k: list(v) for k, v in settings["envelope"].items()}
    full["design_point"] = {k: float(v) for k, v in model.parameters.items()}
    full["design_states"] = full["plant_states"] = int(P0.nstates)
    details = {"envelope_design": result.summary(), "worst_value": float(result.worst_value),
               "certified": bool(result.certified)}
    return Design(kind="envelope", controller=K, order=int(K.nstates), gamma=None, gamma_min=None,
                  stability_margin=float(margin), closed_loop_poles=poles, stable=stable, settings=full, plant=P0,
                  details=details)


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
    named by ``start``; ``details["envelope_design"]`` has its certificates,
    worst case and timings. Rate feedback is oriented by the sign of each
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

    table = controller_table(study, name)
    key = fingerprint([str(study.source), study_identity(study), table, list(_seen)])
    if key not in _DESIGNS:  # a report asks for one design from several sections: made once
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            result = _design(study, table, _seen)
        _DESIGNS[key] = (result, [(w.message, w.category) for w in said])
        while len(_DESIGNS) > _DESIGNS_KEPT:
            _DESIGNS.pop(next(iter(_DESIGNS)))
    result, said = _DESIGNS[key]
    for message, category in said:  # as often as the design is asked for, as before
        warnings.warn(message, category, stacklevel=2)
    return result


def _design(study, table, _seen):
    """:func:`design` itself (``table``: the controller's table)."""
    settings = controller_settings(table, study.source)
    kind = settings["kind"]
    if not study.actuators or not study.sensors:
        raise StudyError(f"{study.source}: a controller needs at least one [[actuator]] and one [[sensor]]")
    if kind == "envelope":
        return _design_envelope(study, settings, _seen)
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
        warnings.warn(f"spillover: the controller stabilises the {count}-mode design model but not the full plant "
                      f"(closed-loop pole at {format_eigenvalue(poles[np.argmax(poles.real)])}); keep more modes or roll the "
                      f"controller off", SawbladeWarning, stacklevel=2)
    elif not stable:
        warnings.warn(f"the controller does not stabilise the plant at the design point (closed-loop pole at "
                      f"{format_eigenvalue(poles[np.argmax(poles.real)])})", SawbladeWarning, stacklevel=2)
    if settings["order"] is not None:
        K, poles, stable, details["reduction_result"] = _reduce(P0, K, settings)
    margin = stability_margin(P0, K, sign=-1) if stable else 0.0
    full = dict(settings)
    if "reduction_result" in details:
        full["reduction_result"] = details["reduction_result"]
    full["design_point"] = {k: float(v) for k, v in model.parameters.items()}
    full["design_states"] = int(P.nstates)
    full["plant_states"] = int(P0.nstates)
    if notes:
        details["nodes"] = notes
    return Design(kind=kind, controller=K, order=int(K.nstates), gamma=gamma, gamma_min=gamma_min,
                  stability_margin=float(margin), closed_loop_poles=poles, stable=stable, settings=full, plant=P0,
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
        raise StudyError(f"controller.order = {order}: must lie in [1, {K.nstates - 1}] (below the full order "
                         f"{K.nstates} of the {settings['kind']} controller)")
    try:
        red = reduce_controller(P0, K, order, method=method)
    except StudyError as err:
        raise StudyError(f"controller.order = {order} (reduction = {method!r}): {err}") from None
    Kr = statespace(*matrices(red.K), inputs=list(K.input_labels), outputs=list(K.output_labels))
    poles = closed_loop_poles(P0, Kr)
    stable = is_stable(poles)
    if not stable:
        warnings.warn(f"the reduced controller ({method}, order {red.order} of {red.full_order}) does not stabilise "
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

    check_controller(K, study, where)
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
