"""Envelope design (sawblade.control.structured, sawblade.closedloop.envelope; issue #14 item 1).

Validated against: a hand-derived multi-model optimum (static gain, two
operating points of one mass-spring-damper), brute-force scans of the best
order-0 and order-1 controller of a single mode with an actuator lag,
finite differences of every gradient, dense eigenvalue sampling of the
certified envelope, and the named designs of the narrow rig (8 beam terms).
"""

import copy
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import sawblade as sb
from sawblade.closedloop.envelope import (design_envelope, envelope_loop, envelope_points, envelope_table,
                                          evaluate_envelope, format_table)
from sawblade.control.structured import (MultiModelObjective, RateStructure, StateSpaceStructure, StaticStructure,
                                         closed_loop, controller_gradient, loop_point, measure, minimise_worst)
from sawblade.errors import StudyError
from sawblade.lti.norms import h2_norm, hinf_norm_matrices
from sawblade.lti.statespace import statespace
from sawblade.study.controllers import controller_settings
from studyfile import to_toml as _toml

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "examples" / "narrow_rig_robustness.toml"
ENVELOPE = {"speed": (0.0, 60.0), "tension": (250.0, 350.0)}


def _mass(c, beta, stiffness=1.0):
    """``x'' + c x' + s x = w + beta u``, ``z = x``, ``y = x'`` (states ``[x, x']``)."""
    A = np.array([[0.0, 1.0], [-stiffness, -c]])
    return loop_point(A, np.array([[0.0], [1.0]]), np.array([[0.0], [beta]]), np.array([[1.0, 0.0]]),
                      np.array([[0.0, 1.0]]))


def test_static_gain_two_points_hand_optimum():
    """Static velocity feedback ``u = -k x'`` on one mass at two operating points whose actuator signs differ.

    Point 1 (``c = 0.1``, ``beta = +1``) has damping ``d_1 = 0.1 + k``, point 2
    (``c = 1``, ``beta = -1``) ``d_2 = 1 - k``. For ``x'' + d x' + x`` the H2
    norm from force to position is ``(2 d)^-1/2`` and, for ``zeta = d / 2 <
    1/sqrt 2``, the peak gain is ``1 / (2 zeta sqrt(1 - zeta^2))``: both fall
    as ``d`` grows, so the worst point is the one with less damping and the
    maximum over the two is least where ``d_1 = d_2``: ``k* = 0.45``,
    ``d = 0.55``, H2 ``= 1.1^-1/2 = 0.953463``, peak gain ``1 / (0.55
    sqrt(1 - 0.275^2)) = 1.891127``. At ``k*`` the max-function has a kink
    (the two points tie), which BFGS must approach from both sides.
    """
    points = [_mass(0.1, 1.0), _mass(1.0, -1.0)]
    zeta = 0.275
    exact = {"peak_gain": 1.0 / (2 * zeta * math.sqrt(1 - zeta**2)), "h2": 1.0 / math.sqrt(1.1)}
    for objective, value in exact.items():
        structure = StaticStructure(1, 1)
        run = minimise_worst(MultiModelObjective(points, structure, objective), np.array([0.0]), 200)
        k = float(run.theta[0])
        assert abs(k - 0.45) <= 1e-5, (objective, k)
        assert abs(math.exp(run.value) - value) <= 1e-6 * value, (objective, math.exp(run.value), value)


@pytest.mark.parametrize("demand", [None, 1.2])
def test_trial_steps_decided_on_the_first_failing_point_change_nothing(monkeypatch, demand):
    """The line search passes its sufficient-decrease level to the max-function, which stops measuring
    points at the first one above it. On four points (one unstable at the start: a stabilising phase first;
    with ``demand``, a bound on the commands that ends at a kink) the
    runs with and without that stop are bitwise equal (theta, value, history), with fewer loops measured."""
    import sawblade.control.structured as structured

    points = [_mass(c, beta, s) for c, beta, s in ((0.1, 1.0, 1.0), (1.0, -1.0, 1.0), (0.3, 0.5, 2.0),
                                                   (-0.05, 1.0, 0.5))]
    runs = {}
    for bounded in (True, False):
        if not bounded:
            real = structured.bfgs_max
            monkeypatch.setattr(structured, "bfgs_max", lambda *a, **k: real(*a, **{**k, "bounded": False}))
        objective = MultiModelObjective(points, StaticStructure(1, 1), demand=demand)
        run = minimise_worst(objective, np.array([0.0]), 200)
        runs[bounded] = (run, objective.loops)
    (fast, fast_loops), (full, full_loops) = runs[True], runs[False]
    assert math.isfinite(full.value) and np.array_equal(fast.theta, full.theta) and fast.value == full.value
    assert fast.history == full.history and fast.reason == full.reason
    assert fast_loops < full_loops


def _lagged_mode(zeta=0.02, omega=1.0, lag=2.0):
    """A single mode ``1 / (s^2 + 2 zeta omega s + omega^2)`` driven through two lags ``lag / (s + lag)``;
    velocity sensor, velocity as performance (states ``[x, x', f_1, f_2]``)."""
    A = np.array([[0.0, 1.0, 0.0, 0.0], [-omega**2, -2 * zeta * omega, 1.0, 0.0], [0.0, 0.0, -lag, lag],
                  [0.0, 0.0, 0.0, -lag]])
    e = np.eye(4)
    return loop_point(A, e[:, [1]], lag * e[:, [3]], e[[1]], e[[1]])


def _peak_scan(point, controllers, omega):
    """Peak gain of ``z / w`` for each ``(num, den)`` controller response on a frequency grid (vectorised)."""
    s = 1j * omega
    n = point.A.shape[0]
    R = np.linalg.solve(s[:, None, None] * np.eye(n) - point.A, np.concatenate([point.B1, point.B2], 1)[None])
    Pzw, Pzu = (point.C1 @ R)[:, 0, 0], (point.C1 @ R)[:, 0, 1]
    Pyw, Pyu = (point.C2 @ R)[:, 0, 0], (point.C2 @ R)[:, 0, 1]
    K = controllers(s)                              # shape (controllers, frequencies)
    T = Pzw - Pzu * K * Pyw / (1.0 + Pyu * K)
    return np.max(np.abs(T), axis=1)


@pytest.mark.slow
def test_single_mode_best_order_0_and_1_against_brute_force():
    """Best static and first-order velocity feedback of a lagged mode against dense scans of their parameters.

    The mode (``zeta = 0.02``, 1 rad/s; open-loop peak 25) is driven through
    two lags ``2 / (s + 2)``: the peak gain from force to velocity first
    falls with the gain ``k`` (damping) and then rises as the lags' phase
    erodes it, and the loop goes unstable between ``k = 3`` and 4: a finite
    optimum, bracketed here by a scan of 4001 gains (every 1e-3) on a
    frequency grid 5e-4 fine near the resonance. Order 1, ``K = g p / (s + p)``
    (strictly proper, two parameters after the state similarity): a 60 x 60
    scan. BFGS must match the order-0 scan to 1e-4 (no worse than it to
    1e-6) and be no worse than the order-1 scan; the scans also show that a
    first-order lag only adds phase lag (the best order-1 value is the static
    optimum, approached as ``p -> inf``), which BFGS reproduces to 1e-4.
    """
    point = _lagged_mode()
    omega = np.concatenate([np.linspace(0.0, 3.0, 6001), np.geomspace(3.0, 100.0, 100)])
    # order 0
    gains = np.linspace(0.0, 4.0, 4001)
    stable = [np.max(np.linalg.eigvals(closed_loop(point, np.zeros((0, 0)), np.zeros((0, 1)),
                                                   np.zeros((1, 0)), np.array([[k]]))[0]).real) < 0 for k in gains]
    assert stable[3000] and not stable[-1]
    scan = np.where(stable, _peak_scan(point, lambda s: gains[:, None] + 0 * s[None, :], omega), np.inf)
    best0 = float(np.min(scan))
    run = minimise_worst(MultiModelObjective([point], StaticStructure(1, 1)), np.array([0.1]), 200)
    got0 = math.exp(run.value)
    assert got0 <= best0 * (1 + 1e-6) and got0 >= best0 * (1 - 1e-4), (got0, best0)
    assert abs(run.theta[0] - gains[int(np.argmin(scan))]) <= 2e-3
    # order 1: K = g p / (s + p)
    g, p = np.meshgrid(np.linspace(0.5, 2.0, 60), np.geomspace(0.5, 500.0, 60), indexing="ij")
    g, p = g.ravel(), p.ravel()
    peaks = _peak_scan(point, lambda s: (g * p)[:, None] / (s[None, :] + p[:, None]), omega)
    for i in range(g.size):
        Acl = closed_loop(point, np.array([[-p[i]]]), np.array([[p[i]]]), np.array([[g[i]]]), np.zeros((1, 1)))[0]
        if np.max(np.linalg.eigvals(Acl).real) >= 0:
            peaks[i] = np.inf
    j = int(np.argmin(peaks))
    best1 = float(peaks[j])
    assert best1 >= best0 * (1 - 1e-6)
    K = statespace(np.array([[-p[j]]]), np.array([[p[j]]]), np.array([[g[j]]]), np.zeros((1, 1)))
    structure, theta = StateSpaceStructure.around(K)
    run = minimise_worst(MultiModelObjective([point], structure), theta, 300)
    got1 = math.exp(run.value)
    assert got1 <= best1 * (1 + 1e-6), (got1, best1)
    assert abs(got1 - got0) <= 1e-4 * got0, (got1, got0)
    # the design's value is the certified H-infinity norm
    Acl, Bcl, Ccl = closed_loop(point, *structure.matrices(run.theta))
    assert abs(hinf_norm_matrices(Acl, Bcl, Ccl, np.zeros((1, 1)))[0] - got1) <= 1e-8 * got1


def _random_point(rng, n=6, nu=1, ny=1, nw=2, nz=2):
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 1.0) * np.eye(n)
    return loop_point(A, rng.standard_normal((n, nw)), rng.standard_normal((n, nu)), rng.standard_normal((nz, n)),
                      rng.standard_normal((ny, n)))


@pytest.mark.parametrize("objective", ["peak_gain", "h2"])
def test_gradients_against_finite_differences(objective):
    """Peak gain, H2 norm and spectral abscissa gradients (MIMO w -> z, two controls, two sensors) to 1e-5."""
    rng = np.random.default_rng(3)
    point = _random_point(rng, n=6, nu=2, ny=2)
    structure = StateSpaceStructure(3, 2, 2, (1.0, 0.3, 0.3, 0.1), feedthrough=True)
    theta = 0.1 * rng.standard_normal(structure.size)
    theta[:9] = (-2.0 * np.eye(3) + 0.3 * rng.standard_normal((3, 3))).ravel()
    f = MultiModelObjective([point], structure, objective)
    F, g, _ = f(theta)
    assert math.isfinite(F)
    for trial in range(3):
        d = rng.standard_normal(theta.size)
        h = 1e-6
        fd = (f(theta + h * d)[0] - f(theta - h * d)[0]) / (2 * h)
        assert abs(fd - g @ d) <= 1e-5 * max(abs(fd), 1e-3 * np.linalg.norm(g) * np.linalg.norm(d)), (fd, g @ d)
    Fa, ga, _ = f(theta, "stabilise")
    d = rng.standard_normal(theta.size)
    fd = (f(theta + 1e-6 * d, "stabilise")[0] - f(theta - 1e-6 * d, "stabilise")[0]) / 2e-6
    assert abs(fd - ga @ d) <= 1e-5 * abs(fd)


def test_demand_gradient_against_finite_differences():
    """The commands' peak gain ``max_i log(d_i / bound)`` (phase ``"demand"``): its gradient through ``Acl`` and
    through the commands' output ``-[Dk C2, Ck]`` (a controller with feedthrough, two channels) to 1e-5, and its
    value the certified H-infinity norm of ``w -> u``."""
    from sawblade.control.structured import command_output

    rng = np.random.default_rng(8)
    point = _random_point(rng, n=6, nu=2, ny=2)
    structure = StateSpaceStructure(3, 2, 2, (1.0, 0.3, 0.3, 0.1), feedthrough=True)
    theta = 0.1 * rng.standard_normal(structure.size)
    theta[:9] = (-2.0 * np.eye(3) + 0.3 * rng.standard_normal((3, 3))).ravel()
    f = MultiModelObjective([point], structure, "peak_gain", demand=0.5)
    F, g, _ = f(theta, "demand")
    Ak, Bk, Ck, Dk = structure.matrices(theta)
    Acl, Bcl, _ = closed_loop(point, Ak, Bk, Ck, Dk)
    exact = hinf_norm_matrices(Acl, Bcl, command_output(point, Ck, Dk), np.zeros((2, 2)))[0]
    assert abs(math.exp(F) * 0.5 - exact) <= 1e-8 * exact
    for trial in range(3):
        d = rng.standard_normal(theta.size)
        fd = (f(theta + 1e-6 * d, "demand")[0] - f(theta - 1e-6 * d, "demand")[0]) / 2e-6
        assert abs(fd - g @ d) <= 1e-5 * max(abs(fd), 1e-3 * np.linalg.norm(g) * np.linalg.norm(d)), (fd, g @ d)


def test_demand_bound_hand_optimum_from_inside_and_outside():
    """Static velocity feedback ``u = -k x'`` on ``x'' + 0.1 x' + x = w + u`` with the commands' peak gain bounded.

    The damping is ``d = 0.1 + k``; ``|u / w| = k w / |1 - w^2 + j d w|`` peaks at ``w = 1`` at ``k / d``,
    which rises with ``k``, while the peak gain of ``x / w``, ``1 / (d sqrt(1 - d^2 / 4))``, falls until
    ``d = sqrt 2``. Unbounded, the optimum is 1 (any ``d >= sqrt 2``); with ``k / (0.1 + k) <= 1/2`` it is at the
    bound, ``k* = 0.1``, ``d = 0.2``, peak gain ``1 / (0.2 sqrt 0.99) = 5.025189``. From a start inside the bound
    and one outside it (``k = 0.5``, demand 0.83: brought inside first), BFGS against the barrier must reach it.
    """
    point = _mass(0.1, 1.0)
    free = minimise_worst(MultiModelObjective([point], StaticStructure(1, 1)), np.array([0.05]), 200)
    assert abs(math.exp(free.value) - 1.0) <= 1e-6 and free.theta[0] >= math.sqrt(2) - 0.1 - 1e-6
    for start in (0.02, 0.5):
        objective = MultiModelObjective([point], StaticStructure(1, 1), demand=0.5)
        run = minimise_worst(objective, np.array([start]), 200)
        k = float(run.theta[0])
        assert 0.1 - 1e-5 <= k <= 0.1, (start, k)
        assert abs(math.exp(run.value) - 1.0 / (0.2 * math.sqrt(0.99))) <= 5e-4, (start, math.exp(run.value))
        (m,) = objective.measures(run.theta, gradient=False)
        assert m.demand <= 0.5 and abs(m.demand - k / (0.1 + k)) <= 1e-9


def test_rate_structure_pullback_against_finite_differences():
    """The rate parametrisation's chain rule (gain, log roll-off, log damping) against differences of F."""
    rng = np.random.default_rng(5)
    point = _random_point(rng, n=5, nu=1, ny=1, nw=1, nz=1)
    structure = RateStructure(1, [1.0], "position", gain_scale=0.2, frequency_scale=3.0)
    theta = np.array([0.7, 0.1, math.log(0.5)])
    for objective in ("peak_gain", "h2"):
        f = MultiModelObjective([point], structure, objective)
        F, g, _ = f(theta)
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1e-6
            fd = (f(theta + e)[0] - f(theta - e)[0]) / 2e-6
            assert abs(fd - g[k]) <= 1e-5 * max(abs(fd), 1e-8), (objective, k, fd, g[k])


def test_measure_agrees_with_library_norms():
    """The optimiser's peak gain and H2 norm equal sawblade.lti's certified norms (the objective is the norm)."""
    rng = np.random.default_rng(11)
    point = _random_point(rng, n=8, nu=1, ny=1, nw=1, nz=1)
    Ak, Bk, Ck, Dk = -np.eye(2) * 2.0, 0.2 * rng.standard_normal((2, 1)), 0.2 * rng.standard_normal((1, 2)), \
        np.zeros((1, 1))
    Acl, Bcl, Ccl = closed_loop(point, Ak, Bk, Ck, Dk)
    peak = measure(point, Ak, Bk, Ck, Dk, "peak_gain").value
    h2 = measure(point, Ak, Bk, Ck, Dk, "h2").value
    assert abs(peak - hinf_norm_matrices(Acl, Bcl, Ccl, np.zeros((1, 1)))[0]) <= 1e-8 * peak
    assert abs(h2 - h2_norm(statespace(Acl, Bcl, Ccl, np.zeros((1, 1))))) <= 1e-8 * h2


# ----------------------------------------------------------------------------------------------
# The narrow rig, 8 beam terms


def _rig(terms=8, extra=None):
    data = copy.deepcopy(sb.load_study(RIG).data)
    data["discretisation"]["terms"] = terms
    if extra:
        data["controller"] = data.get("controller", []) + [extra]
    return sb.parse_study(data, source=f"{RIG.name}, {terms} terms")


@pytest.fixture(scope="module")
def rig():
    from sawblade.studies import design

    study = _rig()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        named = {t["name"]: design(study, t["name"]).controller for t in study.controllers if t["kind"] != "envelope"}
    model = study.model()
    result = design_envelope(model, ENVELOPE, order=4, start=named["HINF1"], starts=1, iterations=50)
    return model, named, result


def test_rig_envelope_certified_and_dense_sampling(rig):
    """Certified on every line; 200 samples per line and a 30 x 30 grid inside: every eigenvalue stable."""
    model, _, result = rig
    assert result.certified
    assert len(result.certificates) == 6 and all(c.stable for c in result.certificates)
    from sawblade.control.structured import closed_loop as loop
    from sawblade.lti.statespace import matrices

    K = tuple(np.asarray(M, dtype=float) for M in matrices(result.controller))
    worst = -math.inf
    samples = [dict(line, **{c.parameter: v}) for c, line in zip(result.certificates, result.lines)
               for v in np.linspace(*c.interval, 200)]
    samples += envelope_points(ENVELOPE, 30)
    for point in samples:
        lp = envelope_loop(model, point)
        worst = max(worst, float(np.max(np.linalg.eigvals(loop(lp, *K)[0]).real)))
    assert worst < 0.0, worst
    assert result.timings["closed_loops"] > 0 and result.timings["certificates"] > 0
    assert result.history and result.history[-1][3] <= result.history[0][3]


def test_rig_envelope_beats_the_named_designs(rig):
    """Worst peak gain and H2 norm over a 5 x 5 grid below each named design's worst over its stable points."""
    model, named, result = rig
    rows = envelope_table(model, dict(named, ENVELOPE=result.controller), ENVELOPE, count=5, certify=False)
    text = format_table(rows)
    by = {r["name"]: r for r in rows}
    env = by["ENVELOPE"]
    assert env["stable_points"] == env["points"] == 25
    for name in named:
        r = by[name]
        if r["stable_points"]:
            assert env["worst_peak_gain"] < r["worst_peak_gain"], text
            assert env["worst_h2"] < r["worst_h2"], text
    assert by["classical"]["stable_points"] == 25 and by["LQG1"]["stable_points"] < 25


def test_envelope_table_shares_its_loops_and_equals_each_evaluation(rig):
    """The table builds the grid's loops once for every controller; each row's numbers are those of
    evaluate_envelope building them itself, and a sample's norms those of the closed loop formed directly
    by the certified hinf_norm and h2_norm to their tolerances (the table forms one closed loop per sample
    and sweeps its eigendecomposition for the three norms: the H2 norm from its modal gramian)."""
    from sawblade.control.structured import command_output
    from sawblade.lti.statespace import matrices

    model, named, _ = rig
    picked = {k: named[k] for k in ("classical", "HINF1")}
    rows = {r["name"]: r for r in envelope_table(model, picked, ENVELOPE, count=3, certify=False)}
    for name, K in picked.items():
        ev = evaluate_envelope(model, K, ENVELOPE, count=3)
        stable = [(v, p) for v, p, s in zip(ev["peak_gain"], ev["points"], ev["stable"]) if s]
        assert rows[name]["stable_points"] == sum(ev["stable"])
        if stable:
            assert (rows[name]["worst_peak_gain"], rows[name]["worst_peak_gain_point"]) == max(stable,
                                                                                              key=lambda t: t[0])
        Km = tuple(np.asarray(M, dtype=float) for M in matrices(K))
        point = ev["points"][4]
        lp = envelope_loop(model, point)
        Acl, Bcl, Ccl = closed_loop(lp, *Km)
        assert ev["stable"][4] == bool(np.max(np.linalg.eigvals(Acl).real) < 0.0)
        if ev["stable"][4]:
            D = np.zeros((Ccl.shape[0], Bcl.shape[1]))
            assert ev["peak_gain"][4] == pytest.approx(float(hinf_norm_matrices(Acl, Bcl, Ccl, D)[0]), rel=2e-8)
            assert ev["h2"][4] == pytest.approx(float(h2_norm(statespace(Acl, Bcl, Ccl, D))), rel=1e-9)
            Cu = command_output(lp, Km[2], Km[3])
            demand = hinf_norm_matrices(Acl, Bcl, Cu, np.zeros((Cu.shape[0], Bcl.shape[1])))[0]
            assert ev["demand"][4] == pytest.approx(float(demand), rel=2e-8)
    with pytest.raises(StudyError, match="loops"):
        evaluate_envelope(model, picked["classical"], ENVELOPE, count=3, loops=[envelope_loop(model, ENVELOPE_MID)])


ENVELOPE_MID = {"speed": 30.0, "tension": 300.0}


# ----------------------------------------------------------------------------------------------
# Study file and command line


ENVELOPE_TABLE = {"name": "ENVELOPE", "kind": "envelope", "order": 2, "objective": "peak_gain",
                  "envelope": {"speed": "0:60", "tension": "250 N:350 N"}, "start": "classical", "starts": 0,
                  "iterations": 15}


@pytest.mark.parametrize("bad, message", [
    ({"order": 13}, "between 1 and 12"), ({"order": 0}, "between 1 and 12"), ({"objective": "hinf"}, "allowed"),
    ({"envelope": {"speed": "60:0"}}, "low < high"), ({"envelope": {"sped": "0:60"}}, "did you mean 'speed'"),
    ({"envelope": {"speed": "0 N:60"}}, "speed"), ({"envelope": "0:60"}, "table of ranges"),
    ({"start": "ENVELOPE"}, "itself"), ({"structure": "pid"}, "allowed"), ({"gain": 1.0}, "not used"),
    ({"starts": -1}, "integer"),
])
def test_envelope_keys_validated(bad, message):
    table = dict(ENVELOPE_TABLE, **bad)
    with pytest.raises(StudyError, match=message):
        controller_settings(table)


def test_envelope_settings_in_si():
    out = controller_settings(dict(ENVELOPE_TABLE, envelope={"speed": "0 km/h:36 km/h", "tension": [250, 350]}))
    assert out["envelope"] == {"speed": (0.0, 10.0), "tension": (250.0, 350.0)}
    assert out["order"] == 2 and out["start"] == "classical" and out["structure"] == "statespace"


def test_design_envelope_through_the_command_line(tmp_path):
    """``sawblade design --name ENVELOPE --out K.json`` on an 8-term rig: certified, a start named by the file."""
    import tomllib

    from sawblade.cli import main

    data = tomllib.loads(RIG.read_text())
    data["discretisation"]["terms"] = 8
    data.pop("robustness", None)
    data.pop("ramp", None)
    data["controller"] = [t for t in data["controller"] if t["name"] == "classical"] + [ENVELOPE_TABLE]
    path = tmp_path / "rig.toml"
    path.write_text(_toml(data))
    out = tmp_path / "K.json"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["design", str(path), "--name", "ENVELOPE", "--out", str(out)]) == 0
    saved = json.loads(out.read_text())
    assert saved["kind"] == "envelope"
    from sawblade.studies import design

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = design(sb.load_study(path), "ENVELOPE")
    assert d.kind == "envelope" and d.order == 2 and d.stable
    assert d.details["certified"]
    cycle = dict(ENVELOPE_TABLE, name="A", start="B"), dict(ENVELOPE_TABLE, name="B", start="A")
    data["controller"] = list(cycle)
    path.write_text(_toml(data))
    with pytest.raises(StudyError, match="cycle"):
        design(sb.load_study(path), "A")
