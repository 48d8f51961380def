"""The largest certified cutting load: one fixed controller stable on ``[low, p*]``, with ``p*`` maximised.

A load magnitude ``p`` enters the plant affinely (MODEL.md section 7), so for
a fixed controller the closed-loop state matrix is ``Acl(p) = Acl(0) + p
blockdiag(A_1, 0)``. For the parameters ``theta`` of a controller of fixed
order and structure (:mod:`sawblade.control.structured`),

    p*(theta) = the smallest p in (low, upper] with alpha(Acl(theta, p)) >= -decay

(``alpha``: the spectral abscissa; ``upper`` where there is none). At ``p*``
the rightmost eigenvalue ``lambda`` (simple, right and left eigenvectors
``x``, ``y`` with ``y^T x = 1``) lies on ``Re = -decay``, and the implicit
function theorem gives

    d p* / d theta = -(d alpha / d theta) / (d alpha / d p),    d alpha / d p = Re(y^T A_1cl x),

with ``d alpha / d theta`` the pull-back of ``Re(y x^T)``
(:func:`sawblade.control.structured.abscissa_gradient`,
:func:`~sawblade.control.structured.controller_gradient`). BFGS with a weak
Wolfe line search minimises ``F = -log p*`` (:func:`~sawblade.control.structured.bfgs_max`;
``F = inf`` where the loop is not stable at ``low``), which is non-smooth
only where two crossings tie. ``p*`` is found by the spectral abscissa at
the design loads and at multiples of the last ``p*`` (ascending, until the
first load past the threshold), then a safeguarded Newton iteration on
``alpha(p)`` inside that bracket.

Sampling can miss a window of instability below ``p*``; the guardian map
cannot (:func:`sawblade.closedloop.certify.certify_stability`). Each design
is certified on ``[low, 1.25 p*]``; a crossing found below ``p*`` adds its
load and the middle of its unstable window to the design loads, and BFGS
resumes, until the certificate's first crossing is ``p*`` itself. The
certified limit is the upper end of the certified stable interval that
starts at ``low``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..errors import NumericalError, StudyError

__all__ = ["AffineLoop", "affine_loop", "LoadLimit", "load_limit", "LoadLimitObjective", "CuttingLoadDesign",
           "design_cutting_load", "command_peak"]

#: Multiples of the last ``p*`` probed (with the design loads) to bracket the next one.
HINT_STEPS = (0.95, 1.02, 1.1, 1.3, 1.7, 2.5)
#: Half-width of the probes around a tracked local maximum of ``alpha(p)`` (fraction of the range).
PEAK_STEP = 0.02
#: The certificate's interval reaches this far beyond ``p*`` (relative), to locate the crossing itself.
CERTIFY_BEYOND = 0.25


@dataclass(frozen=True)
class AffineLoop:
    """``x' = (A0 + p A1) x + B1 w + B2 u``, ``z = C1 x``, ``y = C2 x``, states scaled once for every ``p``.

    Attributes
    ----------
    point : LoopPoint
        The loop at ``p = 0`` (``A = A0``), for the gradients' pull-back.
    A1 : ndarray
        ``d A / d p`` [1/s per unit of ``p``].
    parameter : str
        The canonical name of ``p``.
    """

    point: object
    A1: np.ndarray
    parameter: str

    def closed(self, Ak, Bk, Ck, Dk):
        """``(Acl(0), A1cl, Bcl, Ccl)`` of ``u = -K y``."""
        from ..control.structured import closed_loop

        Acl, Bcl, Ccl = closed_loop(self.point, Ak, Bk, Ck, Dk)
        A1cl = np.zeros_like(Acl)
        n = self.A1.shape[0]
        A1cl[:n, :n] = self.A1
        return Acl, A1cl, Bcl, Ccl


def affine_loop(model, parameter, interval, disturbances=None, **fixed):
    """The :class:`AffineLoop` of a model's disturbance -> deflection loop in one affine parameter.

    Parameters
    ----------
    model : ParametricSystem
        With actuators and sensors.
    parameter : str
        An affine parameter that enters the stiffness or damping only (a load
        magnitude ``load.K.value`` [N/m], ``tension`` [N]...), with degree 1.
    interval : tuple of float
        Where ``A0, A1`` are interpolated (and checked) [SI].
    disturbances : sequence, optional
        Force points, as :func:`sawblade.closedloop.envelope.envelope_loop`.
    **fixed : float
        The other parameters.
    """
    from ..control.structured import LoopPoint
    from ..lti.scaling import balance
    from .certify import state_polynomial
    from .envelope import envelope_blocks

    key = model.parameter_key(parameter)
    coefficients = state_polynomial(model, None, key, interval, **fixed)
    if len(coefficients) != 2:
        raise StudyError(f"{key}: enters the plant with degree {len(coefficients) - 1}; the load-limit design needs "
                         "degree 1 (a load magnitude, the tension)")
    A, B1, B2, C1, C2 = envelope_blocks(model, dict(fixed, **{key: 0.0}), disturbances)
    A0, A1 = coefficients
    if np.linalg.norm(A - A0, 1) > 1e-10 * max(np.linalg.norm(A0, 1), 1e-300):
        raise NumericalError(f"{key}: the loop's state matrix at 0 differs from the interpolated A0")
    w, m = B1.shape[1], B2.shape[1]
    mid = A0 + 0.5 * (interval[0] + interval[1]) * A1
    _, Bs, Cs, t = balance(mid, np.hstack([B1, B2]), np.vstack([C1, C2]), scaling=True)
    z = C1.shape[0]
    similar = t[None, :] / t[:, None]
    point = LoopPoint(A0 * similar, Bs[:, :w], Bs[:, w:w + m], Cs[:z], Cs[z:], {key: 0.0})
    return AffineLoop(point, A1 * similar, key)


@dataclass(frozen=True)
class LoadLimit:
    """The first load at which ``alpha(Acl(p)) >= -decay`` (see the module notes).

    Attributes
    ----------
    load : float
        ``p*`` [SI]; ``upper`` when the loop stays inside the threshold on the whole range.
    reached : bool
        False when ``load`` is only the end of the range.
    eigenvalue : complex
        The rightmost eigenvalue at ``load`` [1/s].
    slope : float
        ``d alpha / d p`` there [1/s per unit of ``p``].
    dalpha : ndarray
        ``d alpha / d Acl`` there (None when not reached).
    evaluations : int
        Eigendecompositions used.
    """

    load: float
    reached: bool
    eigenvalue: complex
    slope: float
    dalpha: np.ndarray
    evaluations: int


def _rightmost(A, gradient):
    """``(lambda, d Re lambda / d A or None)`` of the rightmost eigenvalue."""
    from ..control.structured import abscissa_gradient
    from ..lti.frequency import MODAL_CONDITION, conditioned_lu

    if not gradient:
        lam = scipy.linalg.eigvals(A, check_finite=False)
        return lam[int(np.argmax(lam.real))], None
    lam, V = scipy.linalg.eig(A, check_finite=False)
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(V))):
        raise NumericalError("the closed loop's eigendecomposition failed (non-finite controller?)")
    k = int(np.argmax(lam.real))
    return lam[k], abscissa_gradient(A, lam, V, k, conditioned_lu(V, MODAL_CONDITION))


def load_limit(Acl, A1cl, upper, low=0.0, decay=0.0, loads=(), hint=None, samples=8, tolerance=1e-12, peaks=()):
    """The first load in ``(low, upper]`` at which ``Acl + p A1cl`` reaches ``Re lambda = -decay``.

    Parameters
    ----------
    Acl, A1cl : ndarray
        ``Acl(p) = Acl + p A1cl``.
    upper, low : float
        The range [SI].
    decay : float
        The decay rate asked for [1/s] (0: plain stability).
    loads : sequence of float
        Loads always probed (the design loads).
    hint : float, optional
        The last limit found: probed at its multiples :data:`HINT_STEPS`; without
        one, ``samples`` equally spaced loads.
    tolerance : float
        Relative step at which Newton's iteration stops.
    peaks : sequence of float
        Loads near which ``alpha(p)`` has a local maximum (windows of
        instability the certificates found): each is probed at ``+-``
        :data:`PEAK_STEP` of the range and at the vertex of the parabola
        through the three, so a window that moves with the controller is
        still seen.

    Returns
    -------
    LoadLimit or None
        None when the loop is past the threshold at ``low`` already.
    """
    count = 0
    values = {}

    def excess(p, gradient=False):
        nonlocal count
        count += 1
        lam, G = _rightmost(Acl + p * A1cl, gradient)
        values[p] = (float(lam.real) + decay, lam)
        return float(lam.real) + decay, lam, G

    def cached(p):
        return values[p] if p in values else excess(p)[:2]

    f_low, lam, _ = excess(low)
    if not f_low < 0.0:
        return None
    if hint is not None and low < hint <= upper:
        probes = [low + (hint - low) * s for s in HINT_STEPS]
    else:
        probes = list(np.linspace(low, upper, int(samples) + 1)[1:])
    reach = min(upper, hint * HINT_STEPS[1]) if hint is not None and low < hint <= upper else upper
    h = PEAK_STEP * (upper - low)
    for p0 in peaks:
        if not low + h < p0 < min(reach, upper - h):
            continue
        probes += _local_maximum(lambda p: cached(p)[0], p0, h, low, upper)
    probes = sorted({float(p) for p in list(loads) + probes + [upper] if low < p <= upper})
    lo, f_lo, hi = low, f_low, None
    for p in probes:
        f, lam = cached(p)
        if f >= 0.0:
            hi, f_hi = p, f
            break
        lo, f_lo = p, f
    if hi is None:
        return LoadLimit(float(upper), False, complex(lam), math.nan, None, count)
    p = lo + (hi - lo) * (-f_lo) / (f_hi - f_lo)          # regula falsi, then Newton
    for _ in range(60):
        f, lam, G = excess(p, gradient=True)
        slope = float(np.sum(G * A1cl))
        if f >= 0.0:
            hi = p
        else:
            lo = p
        step = p - f / slope if slope > 0 else math.nan
        if not lo < step < hi:
            step = 0.5 * (lo + hi)
        if abs(step - p) <= tolerance * max(abs(p), 1.0) or hi - lo <= tolerance * max(abs(hi), 1.0):
            break
        p = step
    return LoadLimit(float(p), True, complex(lam), slope, G, count)


def _local_maximum(f, p0, h, low, upper, steps=5):
    """The loads of successive parabolic interpolation towards a local maximum of ``f`` near ``p0`` (from
    ``p0 - h, p0, p0 + h``; steps of at most ``3 h``, inside ``(low, upper)``); every load it evaluated."""
    points = [p0 - h, p0, p0 + h]
    values = [f(p) for p in points]
    for _ in range(steps):
        (a, b, c), (fa, fb, fc) = points[-3:], values[-3:]
        denominator = (b - a) * (fb - fc) - (b - c) * (fb - fa)
        numerator = (b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)
        if denominator == 0.0:
            break
        vertex = b - 0.5 * numerator / denominator
        best = points[int(np.argmax(values))]
        vertex = min(max(vertex, best - 3.0 * h, low + 1e-9 * h), best + 3.0 * h, upper)
        if min(abs(vertex - p) for p in points) <= 1e-3 * h:
            break
        order = sorted(zip(points + [vertex], values + [f(vertex)]), key=lambda t: -t[1])[:3]
        order.sort()
        points, values = [t[0] for t in order], [t[1] for t in order]
    return points


class LoadLimitObjective:
    """``F(theta) = -log (p*(theta) - low)`` with its gradient (see the module notes), for :func:`bfgs_max`.

    Counts its work; keeps the last ``p*`` as the next evaluation's hint.
    """

    def __init__(self, loop, structure, upper, low=0.0, decay=0.0, loads=(), peaks=()):
        self.loop, self.structure = loop, structure
        self.upper, self.low, self.decay = float(upper), float(low), float(decay)
        self.loads = sorted(float(p) for p in loads)
        self.peaks = sorted(float(p) for p in peaks)
        self.hint, self.evaluations, self.eigendecompositions, self.seconds = None, 0, 0, 0.0

    def limit(self, theta):
        """The :class:`LoadLimit` of ``theta`` (None where unstable at ``low``)."""
        Ak, Bk, Ck, Dk = self.structure.matrices(theta)
        Acl, A1cl, _, _ = self.loop.closed(Ak, Bk, Ck, Dk)
        result = load_limit(Acl, A1cl, self.upper, self.low, self.decay, self.loads, self.hint, peaks=self.peaks)
        if result is not None:
            self.eigendecompositions += result.evaluations
        return result

    def __call__(self, theta):
        """``(F, dF/dtheta, 0)``; ``F = inf`` (gradient None) where the loop is unstable at ``low``."""
        from ..control.structured import controller_gradient

        self.evaluations += 1
        if not np.all(np.isfinite(theta)):
            return math.inf, None, -1
        start = time.perf_counter()
        try:
            result = self.limit(theta)
        except (NumericalError, np.linalg.LinAlgError, ValueError):
            result = None
        self.seconds += time.perf_counter() - start
        if result is None:
            return math.inf, None, -1
        width = result.load - self.low
        if not result.reached:
            return -math.log(width), np.zeros(len(theta)), 0
        if not result.slope > 0:
            return math.inf, None, -1
        self.hint = result.load
        grad = self.structure.pullback(theta, *controller_gradient(self.loop.point, result.dalpha))
        return -math.log(width), grad / (width * result.slope), 0


def command_peak(loop, K, load):
    """Peak gain [command / N] from the disturbance forces to the commands of ``u = -K y`` at one load.

    ``inf`` where the closed loop is unstable there.
    """
    from ..control.structured import command_output
    from ..lti.norms import hinf_norm_matrices
    from ..lti.stability import is_stable
    from ..lti.statespace import matrices

    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in matrices(K))
    Acl, A1cl, Bcl, _ = loop.closed(Ak, Bk, Ck, Dk)
    A = Acl + load * A1cl
    if not is_stable(np.linalg.eigvals(A)):
        return math.inf
    Cu = command_output(loop.point, Ck, Dk)
    return float(hinf_norm_matrices(A, Bcl, Cu, np.zeros((Cu.shape[0], Bcl.shape[1])))[0])


@dataclass(frozen=True, eq=False)
class CuttingLoadDesign:
    """A controller designed for the largest certified load range ``[low, limit]`` (``u = -K y``).

    Attributes
    ----------
    controller : control.StateSpace
    structure : str
    order : int
    parameter : str
        The load maximised (``load.K.value``).
    low, upper : float
        The range searched [SI].
    decay : float
        The decay rate kept on ``[low, optimised]`` [1/s].
    limit : float
        The certified limit [SI]: the upper end of the certified stable
        interval that starts at ``low`` (``upper`` when stable on the whole range).
    optimised : float
        ``p*`` of the final controller (at ``decay``) by sampling and Newton;
        ``limit`` equals it to the certificate's rounding when ``decay = 0``
        and lies beyond it otherwise.
    start_limit : float
        ``p*`` of the start (at ``decay``).
    crossing : Crossing or None
        The certificate's crossing at ``limit`` (kind, frequency).
    certified : bool
        The last certificate found no crossing below ``optimised``.
    certificate : StabilityCertificate
    design_loads : list of float
        The loads always probed (a grid, then the certificates' crossings).
    peaks : list of float
        The middles of the windows of instability the certificates found, tracked by :func:`load_limit`.
    history : list of tuple
        ``(round, start, iteration, p*)``.
    starts : list of dict
        ``{"name", "limit", "reason"}`` of each start.
    timings : dict
    """

    controller: object
    structure: str
    order: int
    parameter: str
    low: float
    upper: float
    decay: float
    limit: float
    optimised: float
    start_limit: float
    crossing: object
    certified: bool
    certificate: object
    design_loads: list
    peaks: list
    history: list = field(default_factory=list)
    starts: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)

    def summary(self):
        """JSON-ready numbers."""
        return {"structure": self.structure, "order": self.order, "parameter": self.parameter,
                "range": [self.low, self.upper], "decay": self.decay, "limit": self.limit, "optimised": self.optimised,
                "start_limit": self.start_limit, "certified": bool(self.certified),
                "crossing": None if self.crossing is None else self.crossing.to_dict(),
                "certificate": self.certificate.to_dict(), "design_loads": self.design_loads,
                "peaks": self.peaks,
                "starts": self.starts, "timings": self.timings}


def _certified_limit(cert, low, upper):
    """The upper end of the certificate's stable interval from ``low`` and the crossing there (or None)."""
    first = cert.stable_intervals[0] if cert.stable_intervals else None
    if first is None or first[0] > low + 1e-12 * max(abs(low), 1.0):
        return low, (cert.crossings[0] if cert.crossings else None)
    end = first[1]
    crossing = min(cert.crossings + cert.tangencies, key=lambda c: abs(c.value - end), default=None)
    if crossing is not None and abs(crossing.value - end) > 1e-9 * max(abs(end), 1.0):
        crossing = None
    return (end if end < upper or crossing is not None else upper), crossing


def design_cutting_load(model, parameter, upper, low=0.0, start=None, structure="statespace", order=4, starts=0,
                        decay=None, loads=8, iterations=60, rounds=4, seed=0, perturbation=0.2, disturbances=None,
                        **fixed):
    """Design one fixed controller whose certified stable range of a load ``[low, limit]`` is largest.

    Parameters
    ----------
    model : ParametricSystem
        The blade with its actuators and sensors.
    parameter : str
        The load magnitude (``load.K.value`` [N/m or N]; any parameter of degree one).
    upper : float
        The largest load searched [SI]; the design stops improving once stable up to it.
    low : float
        Where the range starts (stable there, for the start or after a first phase).
    start : control.StateSpace, optional
        A controller to improve on (``u = -K y``), as :func:`sawblade.closedloop.envelope.design_envelope`.
    structure : {"statespace", "rate", "static"}
    order : int
        Controller states for ``"statespace"``.
    starts : int
        Perturbed (or random) starts besides ``start``.
    decay : float, optional
        The decay rate the optimised range keeps [1/s]; default 5 % of the open
        loop's at ``low`` (0 if that is unstable). A margin ``> 0`` keeps the
        loop's peak gains finite and stops the optimiser from parking other
        eigenvalues (the controller's own) on the axis; the certified limit
        is plain stability, at or beyond the optimised ``p*``.
    loads : int
        Design loads: this many equally spaced in ``(low, upper]`` to begin with.
    iterations : int
        BFGS iterations per start and per round.
    rounds : int
        At most this many certificates.
    seed : int
    perturbation : float
    disturbances : sequence, optional
        Force points of the loop's disturbance input (default: the model's), as
        :func:`sawblade.closedloop.envelope.envelope_loop`; only
        :func:`command_peak` uses them.
    **fixed : float
        The other parameters (default: the model's).

    Returns
    -------
    CuttingLoadDesign
    """
    from ..control.structured import as_controller, bfgs_max
    from .certify import certify_stability
    from .envelope import starting_points

    t_total = time.perf_counter()
    key = model.parameter_key(parameter)
    low, upper = float(low), float(upper)
    if not (math.isfinite(low) and math.isfinite(upper) and low < upper):
        raise StudyError(f"{key} = {low:g}:{upper:g}: need low < upper, both finite")
    loop = affine_loop(model, key, (low, upper), disturbances, **fixed)
    if decay is None:
        open_alpha = float(np.max(np.linalg.eigvals(loop.point.A + low * loop.A1).real))
        decay = 0.05 * -open_alpha if open_alpha < 0 else 0.0
    rng = np.random.default_rng(seed)
    shape, candidates = starting_points(model, structure, start, [loop.point], order, starts, perturbation, rng)
    grid = np.linspace(low, upper, int(loads) + 1)[1:].tolist()
    objective = LoadLimitObjective(loop, shape, upper, low, decay, grid)
    objective.hint = None
    first = objective.limit(candidates[0][1])
    start_limit = first.load if first is not None else low
    history, tried, best = [], [], None
    for name, theta in candidates:
        objective.hint = None
        if not math.isfinite(objective(theta)[0]):
            theta = _stabilise(loop, shape, theta, low, decay)
        objective.hint = None
        run = bfgs_max(objective, theta, iterations)
        history += [(0, name, it, low + math.exp(-v)) for it, v in run.history]
        tried.append({"name": name, "limit": low + math.exp(-run.value) if math.isfinite(run.value) else low,
                      "reason": run.reason})
        if best is None or run.value < best.value:
            best = run
    if best is None or not math.isfinite(best.value):
        raise NumericalError(f"{key}: no start led to a controller stable at {key} = {low:g}")
    theta, t_cert, certified = best.theta, 0.0, False
    for rnd in range(1, int(rounds) + 1):
        objective.hint = None
        result = objective.limit(theta)
        optimised = result.load
        K = as_controller(shape, theta)
        t0 = time.perf_counter()
        reach = upper if not result.reached else min(upper, optimised + CERTIFY_BEYOND * (optimised - low))
        while True:      # the stability limit lies at or beyond p* (decay >= 0): widen until it is inside
            cert = certify_stability(model, K, key, (low, reach), **fixed)
            limit, crossing = _certified_limit(cert, low, reach)
            if crossing is not None or limit < reach or reach >= upper:
                break
            reach = min(upper, low + 2.0 * (reach - low))
        t_cert += time.perf_counter() - t0
        missed = limit < optimised - 1e-6 * max(abs(optimised), 1.0)
        certified = not missed
        if certified or rnd == rounds:
            break
        # a window of instability below p*: its crossing and middle join the design loads
        edges = [low] + [x for interval in cert.stable_intervals for x in interval] + [reach]
        windows = [(a, b) for a, b in zip(edges[0::2], edges[1::2]) if a < optimised and b - a > 1e-9 * (reach - low)]
        objective.loads = sorted(set(objective.loads) | {limit})
        objective.peaks = sorted(set(objective.peaks) | {0.5 * (a + b) for a, b in windows})
        objective.hint = None
        run = bfgs_max(objective, theta, iterations)
        history += [(rnd, "warm", it, low + math.exp(-v)) for it, v in run.history]
        if math.isfinite(run.value):
            theta = run.theta
    timings = {"limits": objective.seconds, "evaluations": objective.evaluations,
               "eigendecompositions": objective.eigendecompositions, "certificates": t_cert, "rounds": rnd,
               "total": time.perf_counter() - t_total}
    return CuttingLoadDesign(K, shape.name, int(shape.order), key, low, upper, float(decay), float(limit),
                             float(optimised), float(start_limit), crossing, bool(certified), cert,
                             list(objective.loads), list(objective.peaks), history, tried, timings)


def _stabilise(loop, shape, theta, low, decay):
    """Minimise the spectral abscissa at ``low`` until it is below ``-decay`` (with a margin)."""
    import dataclasses

    from ..control.structured import MultiModelObjective, bfgs_max

    point = dataclasses.replace(loop.point, A=loop.point.A + low * loop.A1)
    objective = MultiModelObjective([point], shape, "peak_gain", decay)
    margin = max(0.1 * decay, 1e-3)

    def stab(x):
        F, g, i = objective(x, "stabilise")
        return F + margin, g, i

    return bfgs_max(stab, theta, 200, tolerance=0.0, stall=30, target=0.0).theta
