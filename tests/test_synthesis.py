"""Controller synthesis: rate feedback, LQG = H2, verified H-infinity, designs from study files, the CLI."""

import json
import tomllib
import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest

import sawblade as sb
from sawblade.cli import main
from sawblade.lti import closed_loop_poles, h2_norm, lower_lft
from sawblade.studies import design
from sawblade.control import h2, hinf, lqg, lqg_generalized_plant, rate_feedback
from sawblade.plant import generalized_plant, plant
from sawblade.lti import hinf_norm

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
BEAM = sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3)


def beam_model(speed=20.0, terms=10, at=0.2, modal_damping=0.0, disturbance=0.45):
    damping = sb.Damping(modal=modal_damping) if modal_damping else sb.Damping()
    return sb.build_model(BEAM, sb.Operation(tension=300.0, speed=speed, eta=1.0),
                          loads=[sb.Load("damper", 0.5)], actuators=[sb.Actuator(at)],
                          sensors=[sb.Sensor(at, gain=1e3, noise=1e-8)],
                          discretisation=sb.Discretisation(terms=terms), damping=damping)


def response(sys, omega):
    """Frequency response (len(omega), outputs, inputs) straight from the matrices."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    return np.array([C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D for w in omega])


# ----------------------------------------------------------------------------------------------
# LQG and H2


def test_lqg_equals_h2syn_on_the_same_weights():
    model = beam_model()
    P = plant(model)
    GPd = generalized_plant(model, disturbances=[0.45])
    G = GPd.system.B[:, :1]                                  # process noise: the disturbance force at 0.45 m
    n = P.nstates
    Q = 1e8 * P.C.T @ P.C / 1e6 + 1e-2 * np.eye(n)           # deflection at the sensor plus a little of every state
    R, W, V = 2.0, 3.0, 1e-2
    K_lqg = lqg(P, Q, R, W, V, noise_input=G)
    GP = lqg_generalized_plant(P, Q, R, W, V, noise_input=G)
    K_h2 = h2(GP)
    omega = np.logspace(1, 4.5, 9)
    assert np.allclose(response(K_lqg, omega), response(K_h2, omega), rtol=1e-6, atol=0)
    cost_lqg = h2_norm(lower_lft(GP, K_lqg))
    cost_h2 = h2_norm(lower_lft(GP, K_h2))
    assert cost_lqg == pytest.approx(cost_h2, rel=1e-8)
    # optimality, independently of both solvers: scaling the controller costs more
    for factor in (0.9, 1.1):
        assert h2_norm(lower_lft(GP, factor * K_lqg)) > cost_lqg * (1 + 1e-6)
    # u = -K y: the loop with the plant is stable with the negative sign
    assert np.max(closed_loop_poles(P, K_lqg).real) < 0


@pytest.mark.parametrize("weights, equation", [((1e100, 1.0, 1.0, 1e-2), "regulator"),
                                               ((1.0, 1.0, 1.0, 1e-100), "Kalman filter")])
def test_a_riccati_failure_names_its_equation_and_how_far_apart_the_weights_are(weights, equation):
    """Weights 1e100 apart (allowed by the study file) leave no stabilising solution in double precision: the
    failure says which equation and how far apart, where it was 'a Riccati solver failed' alone."""
    from sawblade.errors import NumericalError

    model = beam_model()
    P = plant(model)
    G = generalized_plant(model, disturbances=[0.45]).system.B[:, :1]
    Q = weights[0] * P.C.T @ P.C + 1e-2 * np.eye(P.nstates)
    with pytest.raises(NumericalError, match=f"LQG: the {equation} Riccati equation failed") as failure:
        lqg(P, Q, *weights[1:], noise_input=G)
    ratio = float(str(failure.value).split(" apart")[0].split(" are ")[-1])
    assert ratio > 1e80                         # a working design's are within about 1e9 (the rig: 2e4, 2e8)


def study_text(kind_block, terms=12, extra=""):
    return f"""
[blade]
model = "beam"
span = 0.9
width = 0.03
thickness = 0.9e-3

[operation]
tension = 300.0
speed = 20.0

[discretisation]
terms = {terms}

[[load]]
kind = "damper"
value = 0.5

[[actuator]]
at = 0.2

[[sensor]]
at = 0.2
gain = 1000.0
noise = 1e-6

[[disturbance]]
at = 0.45
{extra}
[controller]
{kind_block}
"""


def parse(kind_block):
    return sb.parse_study(tomllib.loads(study_text(kind_block)))


def test_design_lqg_and_h2_agree_on_a_study():
    designs = {}
    for kind in ("lqg", "h2"):
        designs[kind] = design(parse(f'kind = "{kind}"\nstate_weight = 1e8\ncontrol_weight = 0.5\nprocess_noise = 2.0'))
    a, b = designs["lqg"], designs["h2"]
    assert a.order == b.order and a.stable and b.stable
    assert a.details["h2_cost"] == pytest.approx(b.details["h2_cost"], rel=1e-8)
    assert a.stability_margin == pytest.approx(b.stability_margin, rel=1e-5)
    omega = np.logspace(1, 4, 7)
    assert np.allclose(response(a.controller, omega), response(b.controller, omega), rtol=1e-5, atol=0)


def test_design_hinf_on_a_study_reports_both_gammas():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = design(parse('kind = "hinf"\nstate_weight = 1e8\nfactor = 1.2'))
    assert result.stable and result.stability_margin > 0
    summary = result.summary()
    assert summary["gamma"] >= 1.2 * summary["gamma_min"] * (1 - 1e-9)
    assert summary["achieved_gamma"] <= summary["gamma"] * (1 + 1e-6)
    assert summary["gamma_reported"] <= summary["gamma_min"]
    assert summary["settings"]["design_point"]["speed"] == 20.0


# ----------------------------------------------------------------------------------------------
# Closed-loop poles and time responses


def test_closed_loop_poles_agree_with_the_decay_of_the_impulse_response():
    model = beam_model(speed=10.0, terms=8, modal_damping=0.01).modal(3)
    P = plant(model)
    GP = generalized_plant(model, disturbances=[0.45], control_weight=1.0)
    K = lqg(P, 1e10 * P.C.T @ P.C / 1e6, 1.0, 1.0, 1e-4, noise_input=GP.system.B[:, :1])
    CL = lower_lft(GP, K)
    poles = closed_loop_poles(P, K)
    sigma = float(np.max(poles.real))
    slowest = poles[np.argmax(poles.real)]
    assert sigma < 0
    # the loop's A (lower_lft) has the same poles
    assert np.allclose(np.sort_complex(CL.poles()), np.sort_complex(poles), rtol=1e-8)
    duration = 8.0 / abs(sigma)
    t = np.linspace(0.0, duration, 40001)
    y = ct.impulse_response(CL[0, 0], T=t).outputs
    period = 2 * np.pi / max(abs(slowest.imag), 1e-9) if abs(slowest.imag) > 1e-9 else duration / 50
    window = max(int(np.ceil(period / (t[1] - t[0]))), 1)
    starts = np.arange(len(t) // 2, len(t) - window, window)
    envelope = np.array([np.max(np.abs(y[i:i + window])) for i in starts])
    slope = np.polyfit(t[starts], np.log(envelope), 1)[0]
    assert slope == pytest.approx(sigma, rel=0.01)


# ----------------------------------------------------------------------------------------------
# H-infinity


def test_hinf_norm_recomputed_independently_and_stable():
    model = beam_model(speed=20.0, terms=8, modal_damping=0.01)
    GP = generalized_plant(model, disturbances=[0.45], control_weight=1.0, noise_weight=1e-2)
    A, B, C, D = (np.array(M) for M in (GP.system.A, GP.system.B, GP.system.C, GP.system.D))
    C[:1] *= 1e4  # deflection in 0.1 mm
    GP = type(GP)(ct.ss(A, B, C, D), GP.exogenous, GP.controls, GP.performance, GP.measurements)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = hinf(GP, factor=1.2)
    assert result.stable
    if result.gamma_reported < 0.98 * result.gamma_min:   # MODEL.md section 6: SLICOT's gamma is not achieved
        assert any("only verify from gamma" in str(w.message) for w in caught)
    CL = lower_lft(GP, result.K)
    assert np.max(CL.poles().real) < 0
    norm, omega = hinf_norm(CL)
    assert norm == pytest.approx(result.achieved, rel=1e-6)
    assert result.achieved <= result.gamma * (1 + 1e-6)
    assert result.gamma_reported <= result.gamma_min <= result.gamma
    assert result.gamma == pytest.approx(1.2 * result.gamma_min, rel=1e-9) or result.gamma > 1.2 * result.gamma_min
    # a frequency sweep of the closed loop never exceeds the norm and comes close to it at its peak
    poles = CL.poles()
    grid = np.unique(np.concatenate([np.logspace(0, 6, 600), np.abs(poles.imag[poles.imag > 0]), [omega]]))
    sweep = np.array([np.linalg.svd(H, compute_uv=False)[0] for H in response(CL, grid)])
    assert np.max(sweep) <= norm * (1 + 1e-6)
    assert np.max(sweep) >= norm * (1 - 1e-3)
    # every controller tried was judged on its own closed loop: the unverified ones exceed their gamma
    for gamma, achieved in result.attempts:
        assert achieved is None or achieved > gamma * (1 + 1e-6) or gamma >= result.gamma_min * (1 - 1e-9)


# ----------------------------------------------------------------------------------------------
# Rate feedback


def damping_of(poles, frequencies):
    """Damping ratio of the pole nearest each frequency [rad/s]."""
    upper = poles[poles.imag > 0]
    out = []
    for w in frequencies:
        lam = upper[np.argmin(np.abs(upper.imag - w))]
        out.append(-lam.real / abs(lam))
    return np.array(out)


def test_rate_feedback_adds_damping_to_the_collocated_modes():
    model = beam_model(speed=0.0, terms=10, at=0.2, modal_damping=0.002)
    P = plant(model)
    open_loop = model.modes(4)
    omega = open_loop.frequencies_rad_s
    K = rate_feedback(P, gain=5e-3, rolloff=1e7)
    assert K.nstates == 2
    w = 50.0
    assert abs(response(K, [w])[0, 0, 0] - 5e-3 * 1j * w) < 1e-4 * 5e-3 * w   # a differentiator well below w_r
    closed = closed_loop_poles(P, K)
    assert np.max(closed.real) < 0
    before = damping_of(P.poles(), omega)
    after = damping_of(closed, omega)
    assert np.all(after > 2 * before)
    # velocity sensors: no differentiation, K = g below the roll-off
    Kv = rate_feedback(P, gain=2.0, rolloff=1e6, measures="velocity")
    assert response(Kv, [10.0])[0, 0, 0] == pytest.approx(2.0, rel=1e-4)
    # the wrong sign (u = +K y) removes damping and destabilises
    assert np.max(closed_loop_poles(P, K, sign=+1).real) > 0


# ----------------------------------------------------------------------------------------------
# Studies and the command line


def run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def rig(tmp_path):
    """The example rig with fewer terms (the test's speed)."""
    text = (EXAMPLES / "narrow_rig_control.toml").read_text().replace("terms = 30", "terms = 14")
    path = tmp_path / "rig.toml"
    path.write_text(text)
    return path


def test_design_json_and_controller_round_trip_through_analyse(capsys, rig, tmp_path):
    out = tmp_path / "K.json"
    status, text, err = run(capsys, "design", rig, "--out", out, "--json")
    assert status == 0, err
    payload = json.loads(text)
    for key in ("kind", "order", "gamma", "gamma_min", "stability_margin", "closed_loop_poles", "stable"):
        assert key in payload
    assert payload["kind"] == "hinf_loopshaping" and payload["stable"] is True
    assert payload["gamma"] == pytest.approx(1.1 * payload["gamma_min"])
    assert 0 < payload["stability_margin"] <= 1
    assert all(re < 0 for re, _ in payload["closed_loop_poles"])
    saved = json.loads(out.read_text())
    assert {"A", "B", "C", "D", "kind", "settings", "discrete"} <= set(saved)
    assert saved["kind"] == "hinf_loopshaping" and len(saved["A"]) == payload["order"]
    assert saved["discrete"]["dt"] == pytest.approx(1 / 50000.0)

    status, text, err = run(capsys, "analyse", rig, "--controller", out, "--over", "speed=0:60:7", "--json")
    assert status == 0, err
    result = json.loads(text)
    assert result["values"] == pytest.approx([0, 10, 20, 30, 40, 50, 60])
    for key in ("stable", "h2_norm", "stability_margin", "nugap"):
        assert len(result[key]) == 7
    assert all(result["stable"])
    assert all(0.0 <= g <= 1.0 for g in result["nugap"])
    design_point = result["values"].index(40.0)
    assert result["nugap"][design_point] == pytest.approx(0.0, abs=1e-6)
    assert result["stability_margin"][design_point] == pytest.approx(payload["stability_margin"], rel=1e-6)
    assert result["stability_margin"][design_point] > 0
    assert all(len(h) == 1 and h[0] > 0 for h in result["h2_norm"])


def test_bad_controller_settings_exit_2(capsys, tmp_path):
    cases = {
        'kind = "lqg"\nstate_wieght = 1.0': "controller.state_wieght",
        'kind = "lqg"\ngain = 1.0': "controller.gain",
        'kind = "pid"': "controller.kind",
        'kind = "rate"': "controller.gain",
        'kind = "hinf_loopshaping"\nW1 = { num = [1.0, 2.0, 3.0], den = [1.0, 1.0] }': "improper",
        'kind = "lqg"\ncontrol_weight = -1.0': "controller.control_weight",
    }
    for k, (block, needle) in enumerate(cases.items()):
        path = tmp_path / f"bad{k}.toml"
        path.write_text(study_text(block))
        status, out, err = run(capsys, "design", path, "--json")
        assert status == 2, (block, err)
        assert needle in err and out == ""
        assert len(err.strip().splitlines()) == 1


def test_controller_of_the_wrong_size_exits_2(capsys, tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(study_text('kind = "rate"\ngain = 1e-3'))
    bad = tmp_path / "K.json"
    bad.write_text(json.dumps({"A": [[-1.0]], "B": [[1.0, 1.0]], "C": [[1.0]], "D": [[0.0, 0.0]], "kind": "lqg",
                               "settings": {}}))
    status, out, err = run(capsys, "analyse", path, "--controller", bad)
    assert status == 2 and "2 input(s)" in err and "1 sensor(s)" in err
    status, out, err = run(capsys, "analyse", path, "--controller", tmp_path / "missing.json")
    assert status == 2 and "no such file" in err


def test_study_without_controller_exits_2(capsys, tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(study_text("").replace("[controller]\n", ""))
    status, out, err = run(capsys, "design", path)
    assert status == 2 and "[controller]" in err


UNSTABILISABLE = """
[blade]
model = "beam"
span = 0.9
width = 0.03
thickness = 0.9e-3

[operation]               # compressed beyond the second Euler load (17.8 N): two buckling modes
tension = -25.0
speed = 0.0

[discretisation]
terms = 12

[[load]]
kind = "damper"
value = 0.5

[[actuator]]              # at mid-span: on the node of the antisymmetric buckling mode
at = 0.45

[[sensor]]
at = 0.45

[controller]
kind = "{kind}"
{extra}
"""


@pytest.mark.parametrize("kind, extra", [("lqg", ""), ("hinf", ""), ("rate", "gain = 1e-3")])
def test_unstabilisable_plant_exits_1_with_its_reason(capsys, tmp_path, kind, extra):
    path = tmp_path / "buckled.toml"
    path.write_text(UNSTABILISABLE.format(kind=kind, extra=extra))
    status, out, err = run(capsys, "design", path, "--json")
    assert status == 1
    assert "uncontrollable from the actuators" in err and "growth rate" in err
    assert "sits on a node" in err          # the nodal warning names the mode first
    assert out == ""


def test_loop_margins_of_a_known_loop():
    """L = 2 / (s + 1)^3: gain margin 4 at omega = sqrt(3); the disk margin is
    positive and below the classical margins."""
    import control as ct

    from sawblade.robust import loop_margins

    P = ct.ss(ct.tf([2.0], [1.0, 3.0, 3.0, 1.0]))
    K = ct.ss([], [], [], [[1.0]])
    m = loop_margins(P, K)
    assert m["gain_margin"] == pytest.approx(4.0, rel=1e-6)
    assert 0 < m["disk_gain_margin"] < m["gain_margin"]
    assert 0 < m["disk_phase_margin_deg"] < m["phase_margin_deg"]
