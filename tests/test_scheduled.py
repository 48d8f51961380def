"""Speed-scheduled controllers (sawblade.control.schedule, sawblade.closedloop.scheduled; issue #14 items 2, 5).

Validated against: the designs made directly at each grid speed (closed-loop
poles), the interpolation's continuity and affinity between grid speeds,
dense eigenvalue sampling (2000 speeds) of the frozen loop against the
piecewise certificate (a schedule with crossings included), the fixed
controller's LTI ramp response at constant speed, export/read round trips
(closed-loop poles, the C header's table and rule), the sampled loop at the
worst frozen speed against the continuous peak gain, and the comparison rows
against independent norms.
"""

import copy
import json
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import sawblade as sb
from sawblade.closedloop.ramp import SpeedRamp, simulate_ramp
from sawblade.closedloop.scheduled import (certify_schedule, compare_controllers, frozen_peak_gains,
                                           sampled_loop_check)
from sawblade.control.discrete import discrete_schedule, discretise, export_c_header, export_json, load_json
from sawblade.control.schedule import RULE, ScheduledController
from sawblade.errors import StudyError
from sawblade.lti.loops import closed_loop_poles
from sawblade.plant import plant
from sawblade.studies.designs import design
from sawblade.study.controllers import controller_settings

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "narrow_rig_scheduled.toml"
AT = [0.0, 20.0, 40.0, 60.0]


def _study(terms=6, controllers=None):
    data = copy.deepcopy(sb.load_study(EXAMPLE).data)
    data["discretisation"]["terms"] = terms
    if controllers is not None:
        data["controller"] = controllers
        data.pop("robustness", None)  # it names the file's controllers
    return sb.parse_study(data, source=f"{EXAMPLE.name}, {terms} terms")


def _lqg_table(**extra):
    return dict({"name": "LQG", "kind": "scheduled", "at": AT, "design": "lqg", "state_weight": 1e8,
                 "sensor_noise": 1e-3}, **extra)


def _quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function(*args, **kwargs)


@pytest.fixture(scope="module")
def rig():
    study = _study()
    tables = [_lqg_table(), _lqg_table(name="H2", design="h2", at=[10.0, 50.0])]
    study = sb.parse_study(dict(study.data, controller=study.data["controller"] + tables), source=study.source)
    designs = {name: _quiet(design, study, name) for name in ("SCHEDULED", "FIXED", "LQG", "H2")}
    return study, designs


def _sorted(poles):
    return poles[np.lexsort((poles.imag, poles.real))]


def _same_poles(p, q, rtol=1e-6):
    """Equal spectra: each pole of ``p`` has one of ``q`` within ``rtol`` of its size (and the counts agree)."""
    assert p.size == q.size
    for z in p:
        assert np.min(np.abs(q - z)) <= rtol * max(abs(z), 1.0), z


@pytest.mark.parametrize("name,kind", [("SCHEDULED", "hinf_loopshaping"), ("LQG", "lqg"), ("H2", "h2")])
def test_grid_speed_controller_is_the_design_made_there(rig, name, kind):
    """At each grid speed K(c_i) closes the loop with the poles of the design of that kind made at c_i."""
    study, designs = rig
    schedule = designs[name].schedule
    table = next(t for t in study.controllers if t["name"] == name)
    direct = {k: v for k, v in table.items() if k not in ("kind", "at", "design", "on", "sample_rate")}
    for c in schedule.speeds:
        if "modes" in direct:   # one modal basis for the whole schedule: the stationary modes at the study's point
            reference = _loopshape_on_basis(direct, study, c)
        else:
            local = study.replace("speed", c)
            alone = {k: v for k, v in local.data.items() if k != "robustness"}  # it names the file's controllers
            reference = _quiet(design, sb.parse_study(dict(alone, controller=[dict(direct, kind=kind)]),
                                                      source="local")).controller
        P = plant(study.model(), speed=c)
        _same_poles(closed_loop_poles(P, schedule(c)), closed_loop_poles(P, reference))
    assert all(g["stable"] for g in designs[name].details["schedule"]["grid"])


def _loopshape_on_basis(table, study, speed):
    """sb.loopshape at ``speed`` on the modal basis of ``study`` (the one the schedule uses), weights by python-control."""
    import control as ct

    settings = controller_settings(dict(table, kind="hinf_loopshaping"))
    G = plant(study.model().modal(settings["modes"]), speed=speed)
    W1 = ct.ss(ct.tf(settings["W1"]["num"], settings["W1"]["den"]))
    return sb.loopshape(G, W1, None, settings["factor"]).K


def test_the_fixed_design_at_its_speed_is_the_schedule_there(rig):
    """The fixed design at 40 m/s (a grid speed and the study's) and K(40) give one closed loop."""
    study, designs = rig
    _same_poles(designs["SCHEDULED"].closed_loop_poles, designs["FIXED"].closed_loop_poles)


def test_interpolation_is_continuous_and_affine_between_grid_speeds(rig):
    """No jumps: K(c) changes by O(dc) across every grid speed, is affine in the gains on each piece, held outside."""
    schedule = rig[1]["SCHEDULED"].schedule
    c = np.linspace(-5.0, 65.0, 701)
    mats = [np.concatenate([np.ravel(M) for M in schedule.matrices(v)]) for v in c]
    steps = np.array([np.linalg.norm(b - a) for a, b in zip(mats[:-1], mats[1:])])
    scale = np.max([np.linalg.norm(m) for m in mats])
    # largest step over 0.1 m/s is of the order of the slope times 0.1 m/s: a jump would be O(1) of the size
    assert np.max(steps) < 0.05 * scale
    for v in AT:
        left, right = (np.concatenate([np.ravel(M) for M in schedule.matrices(v + d)]) for d in (-1e-7, 1e-7))
        assert np.linalg.norm(right - left) <= 1e-5 * scale
    F, L = schedule.gains(30.0)
    assert np.allclose(F, 0.5 * (schedule.F[1] + schedule.F[2]), rtol=1e-13, atol=0.0)
    assert np.allclose(L, 0.5 * (schedule.L[1] + schedule.L[2]), rtol=1e-13, atol=0.0)
    assert np.array_equal(schedule.gains(-3.0)[0], schedule.F[0])
    assert np.array_equal(schedule.gains(70.0)[1], schedule.L[-1])
    assert schedule.breakpoints((10.0, 50.0)) == [10.0, 20.0, 40.0, 50.0]


def _loop_poles(model, K, c):
    """Eigenvalues of the frozen loop at ``c``, assembled here from the plant's matrices (u = -K(c) y)."""
    from sawblade.plant import plant_matrices

    A, B, C, D, _ = plant_matrices(model.at(speed=c), model.actuators, model.sensors)
    Ak, Bk, Ck, Dk = K.matrices(c)
    return np.linalg.eigvals(np.block([[A - B @ Dk @ C, -B @ Ck], [Bk @ C, Ak]]))


def _spectral_abscissa(model, K, speeds):
    return np.array([float(np.max(_loop_poles(model, K, c).real)) for c in speeds])


def _check_against_samples(certificate, abscissa, speeds):
    """Sampled stability agrees with the certificate away from its crossings (0.05 m/s)."""
    crossings = np.array([c.value for c in certificate.crossings])
    for c, a in zip(speeds, abscissa):
        if crossings.size and np.min(np.abs(crossings - c)) < 0.05:
            continue
        inside = any(lo <= c <= hi for lo, hi in certificate.stable_intervals)
        assert inside == (a < 0.0), (c, a)


def test_piecewise_certificate_agrees_with_dense_sampling(rig):
    """2000 frozen speeds: stable everywhere the certificate says, and at the crossings of a mis-scheduled table."""
    study, designs = rig
    model = study.model()
    schedule = designs["SCHEDULED"].schedule
    speeds = np.linspace(0.0, 60.0, 2000)
    certificate = certify_schedule(model, schedule)
    assert certificate.stable and certificate.stable_intervals == [(0.0, 60.0)]
    abscissa = _spectral_abscissa(model, schedule, speeds)
    assert np.all(abscissa < 0.0)
    assert certificate.to_dict() == designs["SCHEDULED"].details["certified"]
    # the LQG table reversed (its 60 m/s gains at 0 m/s...): a schedule that loses stability inside pieces
    lqg = designs["LQG"].schedule
    wrong = ScheduledController(lqg.speeds, lqg.parts, lqg.B, lqg.C, lqg.F[::-1].copy(), lqg.L[::-1].copy(),
                                design="lqg")
    certificate = certify_schedule(model, wrong, (0.0, 60.0))
    abscissa = _spectral_abscissa(model, wrong, speeds)
    assert certificate.crossings and not certificate.stable
    assert np.any(abscissa > 0.0) and np.any(abscissa < 0.0)
    _check_against_samples(certificate, abscissa, speeds)
    for crossing in certificate.crossings:   # an eigenvalue on the axis there, at the crossing frequency
        poles = _loop_poles(model, wrong, crossing.value)
        z = poles[np.argmin(np.abs(poles - 1j * crossing.frequency_rad_s))]
        assert abs(z.real) <= 1e-7 * abs(z) and abs(z.imag - crossing.frequency_rad_s) <= 1e-7 * abs(z)


def test_ramp_at_constant_speed_is_the_frozen_lti_response(rig):
    """A 'ramp' from 30 to 30 m/s with K(c) interpolated on the speed equals the fixed K(30) and the LTI response."""
    study, designs = rig
    schedule = designs["SCHEDULED"].schedule
    ramp = SpeedRamp(30.0, 30.0, 0.3)
    scheduled = _quiet(simulate_ramp, study, ramp, schedule, keep_states=False)
    fixed = _quiet(simulate_ramp, study, ramp, schedule(30.0), keep_states=False)
    assert scheduled.loop == "scheduled" and fixed.loop == "closed"
    scale = np.max(np.abs(fixed.deflection))
    assert scale > 0
    assert np.max(np.abs(scheduled.deflection - fixed.deflection)) <= 1e-8 * scale
    assert np.allclose(scheduled.peak_deflection, fixed.peak_deflection, rtol=1e-8)
    # and both are python-control's impulse response of the frozen loop (the study's 1 N s impulse at 0.45 m)
    import control as ct

    loop = _disturbance_loop(study.model(), schedule, 30.0, [d.at for d in study.disturbances])
    lti = np.asarray(ct.impulse_response(loop, T=fixed.time).outputs).reshape(-1)
    assert np.max(np.abs(lti - scheduled.deflection[:, 0])) <= 1e-8 * np.max(np.abs(lti))


def test_export_round_trip_and_header(rig, tmp_path):
    """K.json with the schedule read back: the same closed-loop poles at grid and between-grid speeds; the header's
    table is the discretised K(c_i) and states the rule."""
    study, designs = rig
    d = designs["SCHEDULED"]
    path = tmp_path / "K.json"
    export_json(d.controller, path, d.kind, d.settings, sample_rate=5e4, schedule=d.schedule)
    saved = load_json(path)
    back = saved["scheduled"]
    model = study.model()
    for c in (0.0, 13.7, 40.0, 55.0):
        P = plant(model, speed=c)
        _same_poles(closed_loop_poles(P, back(c)), closed_loop_poles(P, d.schedule(c)), rtol=1e-12)
    table = discrete_schedule(d.schedule, 5e4)
    assert len(saved["Kd_schedule"]) == len(AT)
    for Kd, ref in zip(saved["Kd_schedule"], table):
        assert np.allclose(Kd.A, ref.A, rtol=0, atol=1e-12) and Kd.dt == ref.dt
    assert saved["schedule"]["discrete"]["rule"] == RULE
    header = export_c_header(table, tmp_path / "K.h", name="sched", speeds=d.schedule.speeds)
    assert "#define SCHED_NS 4" in header and "piecewise linear in the measured speed" in header
    assert "static inline void sched_step(double *x, const double *y, double speed, double *u)" in header
    assert repr(float(table[1].A[0, 0])) in header
    bad = json.loads(path.read_text())
    bad["schedule"]["F"] = bad["schedule"]["F"][:2]
    path.write_text(json.dumps(bad))
    with pytest.raises(StudyError, match="schedule"):
        load_json(path)


def test_sampled_loop_at_the_worst_frozen_speed(rig):
    """The Tustin table closed with the ZOH plant at the worst frozen speed: stable, peak within 5 %; at 500 Hz not."""
    study, designs = rig
    model = study.model()
    schedule = designs["SCHEDULED"].schedule
    speeds = np.linspace(0.0, 60.0, 13)
    gains = frozen_peak_gains(model, schedule, speeds)
    worst = float(speeds[int(np.argmax(gains))])
    check = sampled_loop_check(model, schedule(worst), discretise(schedule(worst), 5e4), {"speed": worst})
    assert check["stable"] and check["within"], check
    assert math.isclose(check["continuous_peak_gain"], np.max(gains), rel_tol=1e-6)
    assert check["relative_difference"] <= check["hold_phase_rad"]    # first order in the hold's delay
    slow = sampled_loop_check(model, schedule(worst), discretise(schedule(worst), 500.0), {"speed": worst})
    assert not slow["within"]


@pytest.fixture(scope="module")
def envelope(rig):
    """A short envelope design over 0-60 m/s from the fixed design (a few BFGS iterations)."""
    from sawblade.closedloop.envelope import design_envelope

    study, designs = rig
    start = designs["FIXED"].controller
    return _quiet(design_envelope, study.model(), {"speed": (0.0, 60.0)}, order=int(start.nstates), start=start,
                  starts=0, grid=3, iterations=5, disturbances=[d.at for d in study.disturbances])


def test_envelope_design_exports_and_samples_at_its_worst_point(rig, envelope, tmp_path):
    """kind = "envelope": K.json round trip (same poles) and the sampled loop at EnvelopeDesign.worst_point."""
    study = rig[0]
    model = study.model()
    result = envelope
    path = tmp_path / "K.json"
    export_json(result.controller, path, "envelope", {"envelope": {"speed": [0.0, 60.0]}}, sample_rate=5e4)
    saved = load_json(path)
    P = plant(model, **result.worst_point)
    _same_poles(closed_loop_poles(P, saved["K"]), closed_loop_poles(P, result.controller), rtol=1e-12)
    check = sampled_loop_check(model, saved["K"], saved["Kd"], result.worst_point,
                               [d.at for d in study.disturbances])
    assert check["stable"] and check["within"], check
    assert math.isclose(check["continuous_peak_gain"], result.worst_value, rel_tol=1e-4)


def test_compare_rows(rig, envelope):
    """Rows of the scheduled, the best fixed (of its grid designs held fixed) and the envelope design."""
    study, designs = rig
    schedule = designs["SCHEDULED"].schedule
    model = study.model()
    points = [d.at for d in study.disturbances]
    grid = np.linspace(0, 60, 7)
    fixed = {f"K({c:g})": schedule(c) for c in AT}
    best = min(fixed, key=lambda k: np.max(frozen_peak_gains(model, fixed[k], grid, points)))
    ramps = {"startup": SpeedRamp(0.0, 60.0, 0.05), "rundown": SpeedRamp(60.0, 0.0, 0.05)}
    controllers = {"scheduled": schedule, "best fixed": fixed[best], "envelope": envelope.controller}
    rows = _quiet(compare_controllers, study, controllers, (0.0, 60.0), 7, ramps)
    by = {r["name"]: r for r in rows}
    assert [r["name"] for r in rows] == list(controllers)
    assert by["scheduled"]["scheduled"] and not by["best fixed"]["scheduled"]
    for name, K in controllers.items():    # the worst frozen case, by the library's norm on loops built here
        sampled = [sb.hinf_norm(_disturbance_loop(model, K, c, points))[0] for c in grid]
        assert by[name]["worst_peak_gain"] == pytest.approx(max(sampled), rel=1e-6)
        assert by[name]["worst_speed"] == grid[int(np.argmax(sampled))]
    for row in rows:
        for label in ramps:
            assert row[f"{label}_peak_deflection"] >= row[f"{label}_rms_deflection"] > 0


def _disturbance_loop(model, K, c, points):
    """Disturbance force -> deflection at the sensor of the frozen loop at ``c`` (sb.lower_lft's loop)."""
    from sawblade.plant import generalized_plant

    GP = generalized_plant(model, disturbances=points, speed=c)
    loop = sb.lower_lft(GP, K(c) if hasattr(K, "breakpoints") else K)
    return loop[list(range(GP.performance - GP.controls)), list(range(GP.exogenous - GP.measurements))]


@pytest.mark.parametrize("extra,message", [
    ({"at": [0.0]}, "controller.at"),
    ({"at": [0.0, 30.0, 20.0]}, r"controller.at\[2\] = 20: the speeds must increase"),
    ({"at": [-1.0, 20.0]}, r"controller.at\[0\] = -1"),
    ({"design": "rate"}, "controller.design = 'rate'"),
    ({"on": "tension"}, "controller.on = 'tension'"),
    ({"W1": {"num": [1.0], "den": [1.0]}}, "controller.W1: not used by design = 'lqg'"),
    ({"order": 4}, "controller.order = 4: not used by kind = 'scheduled'"),
    ({"atx": 1}, "controller.atx: unknown key"),
])
def test_bad_tables(extra, message):
    with pytest.raises(StudyError, match=message):
        controller_settings(_lqg_table(**extra))


def test_example_designs_through_the_command_line(tmp_path, capsys):
    """examples/narrow_rig_scheduled.toml: design --out --header, read back by analyse --certify and simulate."""
    from sawblade import cli

    out, header = tmp_path / "K.json", tmp_path / "K.h"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert cli.main(["design", str(EXAMPLE), "--name", "SCHEDULED", "--out", str(out), "--header", str(header),
                         "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["kind"] == "scheduled" and payload["stable"]
    assert payload["certified"]["stable_intervals"] == [[0.0, 60.0]]
    assert "schedule" in json.loads(out.read_text()) and header.read_text().count("SPEEDS") >= 2
    assert cli.main(["analyse", str(EXAMPLE), "--controller", str(out), "--certify", "speed=0:60", "--json"]) == 0
    certified = json.loads(capsys.readouterr().out)["certified"][0]
    assert certified["stable"] and certified["stable_intervals"] == [[0.0, 60.0]]
    assert cli.main(["simulate", str(EXAMPLE), "--controller", str(out), "--ramp", "speed=0:40:0.1",
                     "--json"]) == 0
    ramp = json.loads(capsys.readouterr().out)
    assert ramp["loop"] == "scheduled" and ramp["stable"]
    assert cli.main(["analyse", str(EXAMPLE), "--controller", str(out), "--over", "speed=0:60:3", "--json"]) == 0
    over = json.loads(capsys.readouterr().out)
    assert over["values"] == [0.0, 30.0, 60.0] and all(over["stable"])
    margins = {g["speed"]: g["stability_margin"] for g in payload["schedule"]["grid"]}
    assert over["stability_margin"][0] == pytest.approx(margins[0.0], rel=1e-9)
    assert over["stability_margin"][2] == pytest.approx(margins[60.0], rel=1e-9)
    assert payload["sampled_loop"]["within"] and payload["sampled_loop"]["worst_speed"] == pytest.approx(2.5)


def test_scheduled_c_header_runs_the_interpolated_table(rig, tmp_path):
    """The header compiled by gcc, speed swept 0 -> 70 m/s: its commands are those of discrete_at's controllers."""
    import subprocess

    from sawblade.control.discrete import discrete_at

    schedule = rig[1]["SCHEDULED"].schedule
    table = discrete_schedule(schedule, 5e4)
    export_c_header(table, tmp_path / "sched.h", name="sched", speeds=schedule.speeds)
    steps = 400
    (tmp_path / "main.c").write_text("""#include <stdio.h>
#include <math.h>
#include "sched.h"
int main(void) {
    double x[SCHED_NX] = {0}, y[SCHED_NY], u[SCHED_NU];
    for (int k = 0; k < %d; ++k) {
        y[0] = 1e-3 * sin(0.05 * k);
        sched_step(x, y, 70.0 * k / %d, u);
        printf("%%.17g\\n", u[0]);
    }
    return 0;
}
""" % (steps, steps))
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-O1", "-o", "main", "main.c", "-lm"], check=True,
                   cwd=tmp_path)
    u_c = np.array(subprocess.run([str(tmp_path / "main")], check=True, capture_output=True,
                                  text=True).stdout.split(), float)
    x = np.zeros(table[0].nstates)
    u_py = []
    for k in range(steps):
        Kd = discrete_at(table, schedule.speeds, 70.0 * k / steps)
        y = np.array([1e-3 * np.sin(0.05 * k)])
        u_py.append(-(Kd.C @ x + Kd.D @ y)[0])
        x = Kd.A @ x + Kd.B @ y
    u_py = np.array(u_py)
    assert np.allclose(u_c, u_py, rtol=1e-9, atol=1e-12 * np.abs(u_py).max())
    at = discrete_at(table, schedule.speeds, 20.0)       # a grid speed: the discretised K(20) itself
    assert np.array_equal(at.A, table[1].A) and np.array_equal(at.D, table[1].D)


def test_envelope_design_with_a_sample_rate_checks_its_worst_point(rig):
    """design() of kind = "envelope" with sample_rate: the sampled loop at EnvelopeDesign.worst_point."""
    study = rig[0]
    table = {"name": "ENV", "kind": "envelope", "order": 12, "envelope": {"speed": "0:60"}, "start": "FIXED",
             "starts": 0, "grid": 2, "iterations": 3, "sample_rate": 5e4}
    local = sb.parse_study(dict(study.data, controller=study.data["controller"] + [table]), source=study.source)
    result = _quiet(design, local, "ENV")
    check = result.details["sampled_loop"]
    assert check["point"] == result.details["envelope_design"]["worst_point"]
    assert check["stable"] and check["within"] and check["dt"] == 2e-5


def test_report_section_sets_the_schedule_beside_the_fixed_design(rig, monkeypatch):
    """sawblade.studies.scheduled: both rows, the certificate's verdict, and the worst frozen gain as sampled."""
    from sawblade.report import Report
    from sawblade.studies import scheduled as section_module
    from sawblade.studies.summary import Findings

    study, designs = rig
    monkeypatch.setattr(section_module, "FROZEN_SPEEDS", 7)
    monkeypatch.setattr(section_module, "RAMP_SECONDS", 0.2)
    report, findings = Report(title="t"), Findings()
    chosen = {name: designs[name] for name in ("SCHEDULED", "FIXED")}
    _quiet(section_module.scheduled_section, report, study, chosen, findings)
    (sec,) = report.sections
    text = "".join(sec.parts)
    assert "SCHEDULED" in sec.title and "stable for every frozen speed in [0, 60] m/s" in text
    assert "<td class=\"text\">SCHEDULED</td>" in text and "<td class=\"text\">FIXED</td>" in text
    # the worst frozen gain in the findings equals the largest certified gain over the same 7 speeds
    speeds = np.linspace(0.0, 60.0, 7)
    gains = frozen_peak_gains(study.model(), designs["SCHEDULED"].schedule, speeds, [d.at for d in study.disturbances])
    (peak,) = findings.loops["SCHEDULED"]["peak"]
    assert float(peak.split(" m/N")[0]) == pytest.approx(float(np.max(gains)), rel=5e-3)  # printed to 3 digits
    assert "(certified)" in findings.loops["SCHEDULED"]["stable"][0]
    # a fixed controller's row says where it was found stable, at the samples
    assert re.fullmatch(r"speed 0-60 m/s frozen: stable at \d of 7 samples", findings.loops["FIXED"]["stable"][0])
