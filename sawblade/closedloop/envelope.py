"""One fixed controller for an operating envelope: designed on points, certified between them.

:func:`design_envelope` minimises the worst closed-loop peak gain (or H2
norm) from the disturbance forces to the deflections over a set of design
points of a :class:`~sawblade.model.ParametricSystem`, subject to stability
at each (:func:`sawblade.control.structured.minimise_worst`: BFGS with a weak
Wolfe line search on the max-function, HIFOO's method), from a given start
and from random perturbations of it. The design set starts as a grid over the
envelope (the corners and middle: 3 x 3 for two axes); then every envelope
axis is certified between its ends (:func:`sawblade.closedloop.certify.certify_stability`)
on each grid line of the other axes, and the middle of every unstable
sub-interval the certificates find joins the design set, until every line is
certified stable (MODEL.md section 7, "Designing for the envelope").

What the certificate covers: each axis on the lines through the grid values
of the other axes (a line per value, ``lines`` values per axis), not the open
cells between lines; :func:`envelope_table` also samples the whole envelope on
a grid (finer than the design grid) with certified norms.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import NumericalError, StudyError

__all__ = ["EnvelopeDesign", "design_envelope", "envelope_grid", "envelope_points", "envelope_loop", "envelope_blocks",
           "starting_points", "evaluate_envelope", "envelope_table", "format_table"]


@dataclass(frozen=True, eq=False)
class EnvelopeDesign:
    """An envelope design (``controller`` for ``u = -K y``).

    Attributes
    ----------
    controller : control.StateSpace
    structure : str
        ``"statespace"``, ``"rate"`` or ``"static"``.
    order : int
    objective : str
        ``"peak_gain"`` [m/N] or ``"h2"`` [m/(N s^1/2)].
    envelope : dict
        ``{parameter: (low, high)}`` [SI].
    worst_value : float
        The objective's worst case over the design points (peak gains by the
        certified :func:`sawblade.lti.hinf_norm`), inf if unstable at one.
    worst_point : dict
        Where it is attained.
    design_points : list of dict
        The final design set (grid first, then the points the certificates added).
    certified : bool
        Every certificate of the last round stable.
    certificates : list of StabilityCertificate
        The last round's, one per axis and line (``.fixed`` in ``lines``).
    lines : list of dict
        The other axes' values of each certificate.
    history : list of tuple
        ``(round, start, iteration, worst value)`` of every BFGS iteration (the
        worst value of the objective, not its logarithm).
    starts : list of dict
        Each start of the first round: ``{"name", "value", "reason"}``.
    timings : dict
        Seconds and counts: ``closed_loops``, ``gradients``, ``certificates``,
        ``total``, ``loops``, ``evaluations``, ``rounds``.
    demand : float or None
        The bound on the peak gain from the disturbances to the commands at
        every design point [command unit / N] (None: unbounded).
    worst_demand : float
        That peak gain's largest value over the design points (certified
        :func:`sawblade.lti.hinf_norm`), inf if unstable at one.
    """

    controller: object
    structure: str
    order: int
    objective: str
    envelope: dict
    worst_value: float
    worst_point: dict
    design_points: list
    certified: bool
    certificates: list
    lines: list
    history: list = field(default_factory=list)
    starts: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    demand: float = None
    worst_demand: float = math.nan

    def summary(self):
        """JSON-ready numbers."""
        return {"structure": self.structure, "order": self.order, "objective": self.objective,
                "envelope": {k: [float(a), float(b)] for k, (a, b) in self.envelope.items()},
                "worst_value": float(self.worst_value), "worst_point": self.worst_point,
                "demand": self.demand, "worst_demand": float(self.worst_demand),
                "design_points": self.design_points, "certified": bool(self.certified),
                "certificates": [dict(c.to_dict(), at=line) for c, line in zip(self.certificates, self.lines)],
                "starts": self.starts, "timings": self.timings}


def envelope_grid(envelope, count=3):
    """``{parameter: values}``: ``count`` (or ``count[parameter]``) equally spaced values over each range,
    ends included."""
    counts = count if isinstance(count, dict) else {k: count for k in envelope}
    return {k: np.linspace(float(a), float(b), int(counts[k])).tolist() for k, (a, b) in envelope.items()}


def envelope_points(envelope, count=3):
    """Every combination of :func:`envelope_grid`'s values, as dicts."""
    grid = envelope_grid(envelope, count)
    keys = list(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


def envelope_loop(model, point, disturbances=None):
    """The :class:`~sawblade.control.structured.LoopPoint` of the disturbance -> deflection loop at a point.

    The deflections are at the sensor points, the forces at ``disturbances``
    (default: the model's, else the actuator points), as in
    :func:`sawblade.plant.generalized_plant`.
    """
    from ..control.structured import loop_point

    return loop_point(*envelope_blocks(model, point, disturbances), point)


def envelope_blocks(model, point, disturbances=None):
    """``(A, B1, B2, C1, C2)`` of :func:`envelope_loop`'s loop, unscaled (no feedthrough: StudyError)."""
    from ..lti.statespace import matrices
    from ..plant import generalized_plant

    GP = generalized_plant(model, disturbances=disturbances, **point)
    A, B, C, D = matrices(GP.system)
    ny, nu = GP.measurements, GP.controls
    forces, deflections = GP.exogenous - ny, GP.performance - nu
    cols = list(range(forces))
    rows = list(range(deflections))
    u_cols = list(range(GP.exogenous, GP.exogenous + nu))
    y_rows = list(range(GP.performance, GP.performance + ny))
    for r, c in ((rows, cols), (rows, u_cols), (y_rows, cols), (y_rows, u_cols)):
        if np.any(D[np.ix_(r, c)]):
            raise StudyError("envelope design needs a plant without feedthrough (disturbance or command straight to "
                             "a deflection or a sensor)")
    return A, B[:, cols], B[:, u_cols], C[rows], C[y_rows]


def _lines(envelope, count):
    """``(axis, fixed)`` for each axis and each combination of the other axes' ``count`` grid values."""
    grid = envelope_grid(envelope, count)
    out = []
    for axis in envelope:
        others = [k for k in envelope if k != axis]
        for values in itertools.product(*(grid[k] for k in others)):
            out.append((axis, dict(zip(others, values))))
    return out


def _certify_round(model, K, envelope, count):
    """Certificates of every line; the middles of their unstable sub-intervals as new points."""
    from .certify import certify_stability
    from .guardian import StabilityCertificate

    certificates, lines, new = [], [], []
    for axis, fixed in _lines(envelope, count):
        a, b = envelope[axis]
        try:
            cert = certify_stability(model, K, axis, (a, b), **fixed)
        except NumericalError as error:      # undecided: not certified; probe the line's middle
            certificates.append(StabilityCertificate(axis, (a, b), False, [], ()))
            lines.append(dict(fixed, undecided=str(error)))
            new.append(dict(fixed, **{axis: 0.5 * (a + b)}))
            continue
        certificates.append(cert)
        lines.append(dict(fixed))
        if cert.stable:
            continue
        edges = [a] + [x for interval in cert.stable_intervals for x in interval] + [b]
        gaps = [(lo, hi) for lo, hi in zip(edges[0::2], edges[1::2]) if hi - lo > 1e-9 * max(b - a, 1.0)]
        for lo, hi in gaps:
            new.append(dict(fixed, **{axis: 0.5 * (lo + hi)}))
        if not gaps:                         # only tangencies or crossings at the ends: those values
            new += [dict(fixed, **{axis: c.value}) for c in cert.crossings + cert.tangencies]
    return certificates, lines, new


def starting_points(model, structure, start, loops, order, starts, perturbation, rng):
    """The parametrisation and the starts of a fixed-order design: ``(structure, [(name, theta), ...])``.

    The first start is ``start`` (reduced or padded to ``order``; a weak random
    controller without one), then ``starts`` more: perturbations of it by
    ``perturbation`` (relative RMS of theta), or fresh random controllers for a
    state-space structure without a start. ``loops``: the design's LoopPoints
    (the first sets the sizes).
    """
    if structure == "rate":
        shape, theta0 = _rate_structure(model, start, rng)
    elif structure in ("statespace", "static"):
        shape, theta0 = _start_theta("static" if order == 0 else structure, start, loops, order, rng)
    else:
        raise StudyError(f"structure = {structure!r}: expected 'statespace', 'rate' or 'static'")
    candidates = [("start" if start is not None else "random 0", theta0)]
    for k in range(int(starts)):
        if start is not None or structure != "statespace":
            scale = perturbation * max(float(np.sqrt(np.mean(theta0**2))), 1e-3)
            candidates.append((f"perturbed {k + 1}", theta0 + scale * rng.standard_normal(theta0.size)))
        else:
            candidates.append((f"random {k + 1}", _start_theta(structure, None, loops, order, rng)[1]))
    return shape, candidates


def _start_theta(structure_name, start, points, order, rng):
    """``(structure, theta)`` of the given start reduced or padded to ``order``; a random one when None."""
    from ..control.reduce import reduce_controller
    from ..control.structured import StateSpaceStructure, StaticStructure
    from ..lti.statespace import matrices, statespace

    first = points[0]
    n, nu, ny = first.sizes
    if structure_name == "static":
        if start is None:
            return StaticStructure(nu, ny, 1.0), np.zeros(nu * ny)
        Dk = np.asarray(matrices(start)[3], dtype=float)
        scale = max(float(np.max(np.abs(Dk))), 1e-300)
        return StaticStructure(nu, ny, scale), Dk.ravel() / scale
    if start is None:
        return _random_start(first, order, rng)
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in matrices(start))
    if Ak.shape[0] > order:
        P = statespace(first.A, first.B2, first.C2, np.zeros((ny, nu)))
        Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in
                          matrices(reduce_controller(P, start, order, method="balanced").K))
    if np.any(Dk):
        # a proper start becomes strictly proper with a fast pole per channel (100 x its fastest mode)
        fast = 100.0 * max(float(np.max(np.abs(np.linalg.eigvals(first.A)))), 1.0)
        extra = min(order - Ak.shape[0], Dk.shape[1])
        if extra > 0:
            Ak = np.block([[Ak, np.zeros((Ak.shape[0], extra))], [np.zeros((extra, Ak.shape[0])), -fast * np.eye(extra)]])
            Bk = np.vstack([Bk, fast * np.eye(extra, Dk.shape[1])])
            Ck = np.hstack([Ck, Dk[:, :extra]])
            Dk = np.zeros_like(Dk)
    if Ak.shape[0] < order:
        # pad with weakly coupled fast stable states (they change K by little)
        extra = order - Ak.shape[0]
        fast = max(float(np.max(np.abs(np.linalg.eigvals(Ak)))) if Ak.size else 1.0, 1.0)
        scale = 1e-3 * (np.sqrt(np.mean(Bk**2)) if Bk.size else 1.0)
        Ak = np.block([[Ak, np.zeros((Ak.shape[0], extra))], [np.zeros((extra, Ak.shape[0])),
                                                                 -fast * np.eye(extra)]])
        Bk = np.vstack([Bk, scale * rng.standard_normal((extra, ny))])
        Ck = np.hstack([Ck, scale * rng.standard_normal((nu, extra))])
    return StateSpaceStructure.around(statespace(Ak, Bk, Ck, 0.0 * Dk))


def _random_start(point, order, rng):
    """A weak random controller: poles around the plant's lowest mode, loop gain about 0.1 there."""
    from ..control.structured import StateSpaceStructure
    from ..lti.statespace import statespace

    n, nu, ny = point.sizes
    lam = np.linalg.eigvals(point.A)
    w1 = float(np.min(np.abs(lam[np.abs(lam.imag) > 0]))) if np.any(np.abs(lam.imag) > 0) else 1.0
    Ak = w1 * (rng.standard_normal((order, order)) - 2.0 * np.eye(order))
    Ak -= (max(np.max(np.linalg.eigvals(Ak).real), 0.0) + 0.5 * w1) * np.eye(order)
    G = point.C2 @ np.linalg.solve(1j * w1 * np.eye(n) - point.A, point.B2)
    gain = 0.1 / max(float(np.linalg.norm(G, 2)), 1e-300)
    Bk = rng.standard_normal((order, ny))
    Ck = rng.standard_normal((nu, order))
    Kw = Ck @ np.linalg.solve(1j * w1 * np.eye(order) - Ak, Bk)
    Ck *= gain / max(float(np.linalg.norm(Kw, 2)), 1e-300)
    return StateSpaceStructure.around(statespace(Ak, Bk, Ck, np.zeros((nu, ny))))


def _rate_structure(model, start, rng):
    """The rate structure and theta (from a rate start, else gain from the study's sensors)."""
    from ..control.structured import RateStructure

    nu, ny = len(model.actuators), len(model.sensors)
    if nu != ny:
        raise StudyError("structure = 'rate' pairs actuator k with sensor k: it needs as many sensors as actuators")
    signs = [math.copysign(1.0, s.gain) for s in model.sensors]
    structure = RateStructure(nu, signs, [s.measures for s in model.sensors], 1.0, 1.0)
    if start is None:
        raise StudyError("structure = 'rate' needs a start (a rate controller: kind = 'rate')")
    from ..lti.statespace import matrices

    Ak, Bk, Ck, _ = matrices(start)
    if Ak.shape != (2 * nu, 2 * nu):
        raise StudyError("structure = 'rate': the start must be a rate controller (two states per channel)")
    wr = float(Ak[0, 1])
    zr = float(-Ak[1, 1] / (2.0 * wr))
    g = float(Ck[0, 1] / wr * signs[0]) if structure.kinds[0] == "position" else float(Ck[0, 0] * signs[0])
    structure = RateStructure(nu, signs, structure.kinds, abs(g), wr)
    return structure, structure.theta_of(g, wr, zr)


def design_envelope(model, envelope, order=6, objective="peak_gain", start=None, structure="statespace",
                    starts=3, grid=3, lines=None, disturbances=None, decay=None, iterations=150,
                    rounds=6, seed=0, perturbation=0.2, demand=None):
    """Design one fixed controller for a continuous operating envelope (see the module notes).

    Parameters
    ----------
    model : ParametricSystem
        The blade with its actuators and sensors.
    envelope : dict
        ``{parameter: (low, high)}`` [SI] of affine parameters (``speed``,
        ``tension``, ``eta``, ``xi``...), certified between the ends.
    order : int
        Controller states (``structure = "statespace"``; 0 means static).
    objective : {"peak_gain", "h2"}
        Worst case over the points of ``||T_zw||_inf`` [m/N] or ``||T_zw||_2``.
    start : control.StateSpace, optional
        A controller to improve on (``u = -K y``), balanced-truncated to
        ``order`` if larger, padded with fast weakly coupled states if smaller.
    structure : {"statespace", "rate", "static"}
        See :mod:`sawblade.control.structured`.
    starts : int
        Random starts besides ``start`` (perturbations of it by ``perturbation``
        relative, or random weak controllers without one).
    grid : int or dict
        Values per axis of the first design set (3: corners and middles), or ``{parameter: count}``.
    lines : int or dict, optional
        Values per axis of the lines certified (default ``grid``).
    disturbances : sequence, optional
        Force points (default: the model's, else the actuator points).
    decay : float, optional
        Required ``-alpha`` [1/s] at each design point; default 5 % of the
        smallest open-loop decay rate over the first grid (0 if that is unstable).
    iterations : int
        BFGS iterations per start (and per round afterwards).
    rounds : int
        At most this many certification rounds.
    seed : int
    perturbation : float
        Relative RMS size of the perturbed starts.
    demand : float, optional
        A bound [command unit / N: A/N for a current-driven magnet] on the
        peak gain from the disturbance forces to the actuator commands at every
        design point (:class:`sawblade.control.structured.MultiModelObjective`):
        it keeps the controller's effort, and with it its loop gain beyond the
        modes it is meant to damp, that of a real actuator. A start above it is
        first brought below it.

    Returns
    -------
    EnvelopeDesign
    """
    from ..control.structured import MultiModelObjective, OBJECTIVES, as_controller, minimise_worst

    t_total = time.perf_counter()
    if objective not in OBJECTIVES:
        raise StudyError(f"objective = {objective!r}: expected one of {', '.join(map(repr, OBJECTIVES))}")
    if not envelope:
        raise StudyError("envelope: give at least one parameter range")
    envelope = {model.parameter_key(k): (float(a), float(b)) for k, (a, b) in envelope.items()}
    for k, (a, b) in envelope.items():
        if not (math.isfinite(a) and math.isfinite(b) and a < b):
            raise StudyError(f"envelope.{k} = {a:g}:{b:g}: need low < high")
    lines = grid if lines is None else lines
    rng = np.random.default_rng(seed)
    points = envelope_points(envelope, grid)
    loops = [envelope_loop(model, p, disturbances) for p in points]
    if decay is None:
        open_alpha = max(float(np.max(np.linalg.eigvals(lp.A).real)) for lp in loops)
        decay = 0.05 * -open_alpha if open_alpha < 0 else 0.0
    shape, candidates = starting_points(model, structure, start, loops, order, starts, perturbation, rng)
    objective_fn = MultiModelObjective(loops, shape, objective, decay, demand)
    history, tried = [], []
    best = None
    for name, theta in candidates:
        if shape.name == "statespace" and name.startswith("random") and theta.size != shape.size:
            continue
        run = minimise_worst(objective_fn, theta, iterations)
        history += [(0, name, it, math.exp(v) if math.isfinite(v) else math.inf) for it, v in run.history]
        tried.append({"name": name, "value": math.exp(run.value) if math.isfinite(run.value) else math.inf,
                      "reason": run.reason})
        if best is None or run.value < best.value:
            best = run
    if best is None or not math.isfinite(best.value):
        raise NumericalError("envelope design: no start led to a controller stabilising every design point"
                             + ("" if demand is None else f" with a command peak gain within demand = {demand:g}"))
    theta = best.theta
    certificates, cert_lines, t_cert = [], [], 0.0
    certified = False
    for rnd in range(1, int(rounds) + 1):
        K = as_controller(shape, theta)
        t0 = time.perf_counter()
        certificates, cert_lines, new = _certify_round(model, K, envelope, lines)
        t_cert += time.perf_counter() - t0
        certified = all(c.stable for c in certificates)
        if certified or rnd == rounds:
            break
        fresh = [p for p in new if not any(all(abs(p[k] - q[k]) <= 1e-9 * max(abs(q[k]), 1.0) for k in p)
                                           for q in points)]
        if not fresh:
            break
        points += fresh
        objective_fn.points += [envelope_loop(model, p, disturbances) for p in fresh]
        run = minimise_worst(objective_fn, theta, iterations)
        history += [(rnd, "warm", it, math.exp(v) if math.isfinite(v) else math.inf) for it, v in run.history]
        if math.isfinite(run.value):
            theta = run.theta
    K = as_controller(shape, theta)
    certified_values = _certified_values(objective_fn.points, shape.matrices(theta), (objective, "demand"))
    values, demands = certified_values[objective], certified_values["demand"]
    i = int(np.argmax(values))
    timings = {"closed_loops": objective_fn.seconds_loops, "gradients": objective_fn.seconds_gradients,
               "certificates": t_cert, "total": time.perf_counter() - t_total, "loops": objective_fn.loops,
               "evaluations": objective_fn.evaluations, "rounds": rnd, "design_points": len(points)}
    return EnvelopeDesign(K, shape.name, int(shape.order), objective, envelope, float(values[i]), dict(points[i]),
                          [dict(p) for p in points], bool(certified), certificates, cert_lines, history, tried,
                          timings, None if demand is None else float(demand), float(np.max(demands)))


def _certified_values(loops, K, objectives, stable=None):
    """``{objective: values}``: each objective (``"peak_gain"``, ``"h2"``, or ``"demand"``: the peak gain from
    the disturbances to the commands) at each loop by the library's certified norms (inf where unstable;
    ``stable``: each loop's stability when already known). Each loop's closed loop is formed, its
    stability decided and its eigenvectors computed once for all the objectives: the peak gains sweep
    its modes (certified on the loop itself, :func:`sawblade.lti.norms.hinf_norm_matrices`), the H2 norm
    is its modal gramian's (a Lyapunov solve, :func:`sawblade.lti.norms.h2_norm`, where the eigenvectors
    are ill conditioned)."""
    from ..control.structured import closed_loop, command_output
    from ..lti.cache import eigendecomposition
    from ..lti.norms import h2_norm, hinf_norm_matrices
    from ..lti.stability import is_stable
    from ..lti.statespace import statespace
    from .modal_loop import MAX_CONDITION, modal_h2_norms

    out = {objective: [] for objective in objectives}
    for k, lp in enumerate(loops):
        Acl, Bcl, Cz = closed_loop(lp, *K)
        if not (is_stable(np.linalg.eigvals(Acl)) if stable is None else stable[k]):
            for objective in objectives:
                out[objective].append(math.inf)
            continue
        lam, V = eigendecomposition(Acl)
        for objective in objectives:
            Ccl = command_output(lp, K[2], K[3]) if objective == "demand" else Cz
            D = np.zeros((Ccl.shape[0], Bcl.shape[1]))
            if objective in ("peak_gain", "demand"):
                value = hinf_norm_matrices(Acl, Bcl, Ccl, D, eigenvectors=(lam, V), condition=MAX_CONDITION)[0]
            else:
                norms = modal_h2_norms(lam, V, Bcl, Ccl)
                value = (h2_norm(statespace(Acl, Bcl, Ccl, D), modal=False) if norms is None
                         else math.sqrt(np.sum(norms**2)))
            out[objective].append(float(value))
    return {objective: np.array(values) for objective, values in out.items()}


def evaluate_envelope(model, K, envelope, count=5, disturbances=None, loops=None):
    """Peak gain and H2 norm of ``u = -K y`` on a ``count``-per-axis grid of the envelope.

    Parameters
    ----------
    loops : list of LoopPoint, optional
        :func:`envelope_loop` at each of the grid's points, in
        :func:`envelope_points`' order, when already built (several controllers over one grid:
        :func:`envelope_table`); default: built here.

    Returns
    -------
    dict
        ``points`` (list of dict), ``stable`` (bool per point), ``peak_gain``,
        ``h2`` and ``demand`` (the peak gain from the disturbances to the
        commands [command unit / N]) per point, inf where unstable, computed by
        :func:`sawblade.lti.hinf_norm` and :func:`sawblade.lti.h2_norm`.
    """
    from ..lti.statespace import matrices
    from ..lti.stability import is_stable
    from ..control.structured import closed_loop

    envelope = {model.parameter_key(k): (float(a), float(b)) for k, (a, b) in envelope.items()}
    points = envelope_points(envelope, count)
    if loops is None:
        loops = [envelope_loop(model, p, disturbances) for p in points]
    elif len(loops) != len(points):
        raise StudyError(f"loops: {len(loops)} given for the {len(points)} points of the grid")
    Km = tuple(np.asarray(M, dtype=float) for M in matrices(K))
    stable = [bool(is_stable(np.linalg.eigvals(closed_loop(lp, *Km)[0]))) for lp in loops]
    values = _certified_values(loops, Km, ("peak_gain", "h2", "demand"), stable)
    return {"points": points, "stable": stable, **{key: [float(v) for v in values[key]] for key in values}}


def envelope_table(model, controllers, envelope, count=5, disturbances=None, certify=True, lines=3, progress=None):
    """Side by side: each controller's worst peak gain and H2 norm over the envelope grid (its stable part).

    Parameters
    ----------
    controllers : dict
        ``{name: K}`` for ``u = -K y``.
    count : int
        Grid values per axis of the comparison.
    certify : bool
        Also certify each axis on ``lines`` lines per other axis and report it.
    progress : bool or str, optional
        A progress bar on standard error over the controllers (a string: its title).

    Returns
    -------
    list of dict
        Per controller: ``name``, ``order``, ``stable_points`` / ``points``,
        ``worst_peak_gain`` and ``worst_peak_gain_point``, ``worst_h2`` and
        ``worst_h2_point``, ``worst_demand`` and ``worst_demand_point`` (the
        commands' peak gain; over the stable grid points), ``certified``
        (every line certified stable) and ``certified_stable_intervals``
        (per line: the stable sub-intervals).
    """
    from ..progress import progress_bar

    rows = []
    envelope = {model.parameter_key(k): (float(a), float(b)) for k, (a, b) in envelope.items()}
    bar = progress_bar(progress, "envelope table", total=len(controllers), unit="controller")
    loops = [envelope_loop(model, p, disturbances) for p in envelope_points(envelope, count)]   # one per point
    for name, K in controllers.items():
        ev = evaluate_envelope(model, K, envelope, count, disturbances, loops=loops)
        row = {"name": name, "order": int(K.nstates), "points": len(ev["points"]),
               "stable_points": int(sum(ev["stable"]))}
        for key in ("peak_gain", "h2", "demand"):
            stable_values = [(v, p) for v, p, s in zip(ev[key], ev["points"], ev["stable"]) if s]

            if stable_values:
                v, p = max(stable_values, key=lambda t: t[0])
                row[f"worst_{key}"], row[f"worst_{key}_point"] = v, p
            else:
                row[f"worst_{key}"], row[f"worst_{key}_point"] = math.inf, None
        if certify:
            certs, at, _ = _certify_round(model, K, envelope, lines)
            row["certified"] = all(c.stable for c in certs)
            row["certified_stable_intervals"] = [dict(line, axis=c.parameter, stable=[list(i) for i in
                                                                                     c.stable_intervals])
                                                 for c, line in zip(certs, at)]
        rows.append(row)
        bar.update(1)
    bar.close()
    return rows


def format_table(rows):
    """The rows of :func:`envelope_table` as fixed-width text."""
    head = f"{'controller':<12} {'order':>5} {'stable':>9} {'certified':>9} {'worst peak [m/N]':>17} " \
           f"{'at':<22} {'worst H2':>11} {'worst demand':>12}"
    lines = [head, "-" * len(head)]
    for r in rows:
        at = r.get("worst_peak_gain_point") or {}
        where = ", ".join(f"{k}={v:g}" for k, v in at.items())
        lines.append(f"{r['name']:<12} {r['order']:>5} {r['stable_points']:>4}/{r['points']:<4} "
                     f"{str(r.get('certified', '-')):>9} {r['worst_peak_gain']:>17.5g} {where:<22} "
                     f"{r['worst_h2']:>11.5g} {r['worst_demand']:>12.5g}")

    return "\n".join(lines)
