"""Speed ramps (MODEL.md section 7): the speed-varying loop, its integrator, and ``sawblade simulate``."""

import json
import math

import numpy as np
import pytest
import scipy.integrate

import sawblade as sb
from sawblade import operators
from sawblade.cli import main
from sawblade.plant import plant
from sawblade.closedloop.ramp import SpeedRamp, parse_ramp, simulate_ramp
from sawblade.closedloop.responses import impulse_response, loop_maps, response_plant, sinusoid_response
from sawblade.closedloop.speed_varying import speed_varying_loop
from sawblade.errors import StudyError

from example_runner import EXAMPLES, run

RIG = EXAMPLES / "narrow_rig_control.toml"
TENSION = 200.0


@pytest.fixture(scope="module")
def rig():
    """The narrow rig's first 8 stationary modes, with its magnet, probe and a rate-feedback controller."""
    model = sb.load_study(RIG).model().modal(8)
    K = sb.rate_feedback(plant(model, speed=40.0), 2e-4, rolloff=5000.0)
    return model, K


def string(eta, terms=14):
    """An undamped string (1 m, 30 mm x 1 mm, 200 N), no transducers."""
    blade = sb.Blade(model="string", span=1.0, width=0.03, thickness=1e-3)
    return sb.build_model(blade, sb.Operation(tension=TENSION, speed=0.0, eta=eta),
                          discretisation=sb.Discretisation("polynomial", terms))


# ------------------------------------------------------------------------------------------
# The loop's matrices


def test_the_speed_parts_reassemble_the_plant_at_every_speed(rig):
    model, _ = rig
    loop = speed_varying_loop(model, None, [0.45])
    for c in (0.0, 13.0, 40.0, 61.0):
        A = response_plant(model, [0.45], None, speed=c)[0].system.A
        assert np.max(np.abs(loop.plant_matrix(c) - A)) <= 1e-13 * np.max(np.abs(A))
    # the acceleration term is rho A c' G q: half the gyroscopic matrix per unit speed, on q
    n = model.size
    M = model.at().mass
    G1 = model.speed_parts()[2]
    A3 = loop.plant_parts[3]
    assert np.allclose(-M @ A3[n:2 * n, :n], 0.5 * G1, rtol=0, atol=1e-12 * np.abs(G1).max())
    assert not A3[:, n:].any() and not A3[:n].any()


def test_a_fixed_controller_keeps_the_polynomial_form(rig):
    model, K = rig
    loop = speed_varying_loop(model, K, [0.45])
    for c in (0.0, 25.0, 40.0):
        closed = loop_maps(model, K, [0.45], speed=c)["closed"]
        A, B, C = loop.matrices(c)
        assert np.allclose(A, closed.A, rtol=0, atol=1e-12 * np.abs(closed.A).max())
        assert np.allclose(B, closed.B[:, :1]) and np.allclose(C[:3], closed.C)


# ------------------------------------------------------------------------------------------
# (1) constant speed: the time-invariant responses


def test_at_constant_speed_the_ramp_is_the_impulse_response(rig):
    """The exponential midpoint rule is exact with frozen coefficients: equal to python-control's impulse response."""
    model, K = rig
    for controller, key in ((None, "open"), (K, "closed")):
        r = simulate_ramp(model, SpeedRamp(40.0, 40.0, 0.3), controller, [0.45])
        maps = loop_maps(model, K, [0.45], speed=40.0)
        ref = impulse_response(maps[key], 0, t=r.time)["outputs"]
        for ours, row in ((r.deflection[:, 0], 0), (r.command[:, 0], 1), (r.force[:, 0], 2)):
            scale = np.max(np.abs(ref[:, row]))
            if scale:
                assert np.max(np.abs(ours - ref[:, row])) <= 1e-9 * scale, (key, row)
        assert r.stable and r.amplification < 1.0


def test_at_constant_speed_the_ramp_is_the_sinusoid_response(rig):
    model, K = rig
    f0 = 90.0
    r = simulate_ramp(model, SpeedRamp(25.0, 25.0, 0.2), K, [sb.Disturbance(at=0.45, kind="sinusoid")], frequency=f0)
    closed = loop_maps(model, K, [0.45], speed=25.0)["closed"]
    ref = sinusoid_response(closed, f0, 0, t=r.time)["outputs"][:, 0]
    assert np.max(np.abs(r.deflection[:, 0] - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert r.disturbances[0]["frequency_rad_s"] == f0


def test_a_schedule_plugs_in_like_the_fixed_controller(rig):
    """A speed-scheduled controller (here one that returns the same K at every speed) gives the same record."""
    model, K = rig
    ramp = SpeedRamp(10.0, 30.0, 0.1)
    fixed = simulate_ramp(model, ramp, K, [0.45])
    scheduled = simulate_ramp(model, ramp, lambda speed: K, [0.45])
    assert scheduled.loop == "scheduled" and fixed.loop == "closed"
    assert np.allclose(scheduled.deflection, fixed.deflection, rtol=0, atol=1e-12 * fixed.peak_deflection.max())
    assert np.allclose(scheduled.command, fixed.command, rtol=0, atol=1e-12 * fixed.peak_command.max())


def test_interpolated_step_exponentials_give_each_steps_own(rig, monkeypatch):
    """Along the ramp the step exponentials come from a Chebyshev interpolant in the speed; with none
    (no degree tried) each step takes its own: the records agree to rounding (1e-11 of their peaks)."""
    from sawblade.closedloop import ramp as ramps

    model, K = rig
    ramp = SpeedRamp(0.0, 40.0, 0.2, hold=0.02)
    forces = [sb.Disturbance(at=0.45, kind="random"), sb.Disturbance(at=0.3, kind="sinusoid")]
    found = []
    real = ramps._interpolated_exponentials
    monkeypatch.setattr(ramps, "_interpolated_exponentials", lambda *args: found.append(real(*args)) or found[-1])
    fast = simulate_ramp(model, ramp, K, forces, seed=5)
    assert len(found) == 1 and found[0] is not None      # the ramp interpolated, the hold at constant speed
    monkeypatch.setattr(ramps, "INTERPOLATION_DEGREES", ())
    own = simulate_ramp(model, ramp, K, forces, seed=5)
    assert fast.steps == own.steps > 900
    for name in ("deflection", "command", "energy"):
        a, b = getattr(fast, name), getattr(own, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * np.max(np.abs(b)))
    assert fast.amplification == pytest.approx(own.amplification, rel=1e-10)


def test_random_forces_are_seeded_and_scale_with_the_intensity(rig):
    model, _ = rig
    force = [sb.Disturbance(at=0.45, kind="random")]
    ramp = SpeedRamp(0.0, 20.0, 0.2)
    a = simulate_ramp(model, ramp, None, force, seed=3)
    b = simulate_ramp(model, ramp, None, force, seed=3, intensity=4.0)
    c = simulate_ramp(model, ramp, None, force, seed=4)
    assert np.allclose(b.deflection, 2.0 * a.deflection, rtol=1e-12, atol=0)
    assert not np.allclose(a.deflection, c.deflection)


def test_a_progress_bar_names_the_ramp_and_changes_nothing(rig, capsys):
    model, K = rig
    ramp = SpeedRamp(0.0, 20.0, 0.1)
    quiet = simulate_ramp(model, ramp, K)
    shown = simulate_ramp(model, ramp, K, progress="rig: start-up: classical")
    assert "rig: start-up: classical" in capsys.readouterr().err
    assert np.array_equal(quiet.deflection, shown.deflection)


# ------------------------------------------------------------------------------------------
# (2) adiabatic: a slow ramp follows the frozen eigenvalues


def _instantaneous_frequency(model, duration, modes=12):
    """The first mode's instantaneous frequency through a ramp 0 -> 0.6 a, its frozen value, and the exact one."""
    rho_a = model.mass_per_length
    wave = math.sqrt(TENSION / rho_a)
    ramp = SpeedRamp(0.0, 0.6 * wave, duration)
    r = simulate_ramp(model, ramp, None, [0.37], performance=[0.5], modes=modes, keep_states=True, max_samples=3001)
    loop = speed_varying_loop(model.modal(modes), None, [0.37], performance=[0.5])
    phase, previous = np.empty(r.time.size), None
    for k, (c, x) in enumerate(zip(r.speed, r.states)):
        lam, left = np.linalg.eig(loop.matrices(c)[0].T)  # left eigenvectors: eigenvectors of A^T
        upper = np.flatnonzero(lam.imag > 0)
        w = left[:, upper[np.argmin(lam.imag[upper])]]
        if previous is not None:  # continuous along the ramp
            w = w * np.exp(-1j * np.angle(np.vdot(previous, w)))
        previous = w
        phase[k] = np.angle(w @ x)
    mid = 0.5 * (r.time[1:] + r.time[:-1])
    turned = np.diff(np.unwrap(phase)) / np.diff(r.time)
    c = ramp.speed(mid)
    frozen = np.array([_first_frequency(loop, s) for s in c])
    a2 = (TENSION + model.operation.eta * rho_a * c ** 2) / rho_a
    exact = math.pi * (a2 - c ** 2) / np.sqrt(a2)
    inner = (mid > 0.2) & (mid < duration - 0.2)
    return turned[inner], frozen[inner], exact[inner]


def _first_frequency(loop, speed):
    lam = np.linalg.eigvals(loop.matrices(speed)[0])
    return float(np.min(lam.imag[lam.imag > 0]))


def test_a_slow_ramp_follows_the_frozen_frequencies():
    """Free response of the string (eta = 0.5) from an impulse, through ramps 0 -> 0.6 a in 2 s and 4 s.

    The modal amplitude of the first mode, ``a_1(t) = w_1(c(t))^H x(t)`` with ``w_1`` the left eigenvector
    of the frozen state matrix (its phase continued along the ramp), turns at the instantaneous frequency
    ``d arg a_1 / dt``. Adiabatically that is the frozen ``omega_1(c(t))``, which for the string is
    ``pi (a^2 - c^2) / (a l)``, ``a^2 = (R0 + eta rho A c^2) / (rho A)`` (MODEL.md section 1); the
    departure is the first-order adiabatic correction, proportional to the acceleration ``c'``.
    Measured: 1.1e-3 (2 s) and 5.4e-4 (4 s) on average, 2.3e-3 and 1.2e-3 at most; 2.8e-5 between the
    frozen frequencies of the 12-mode model and the exact ones.
    """
    model = string(eta=0.5)
    fast, slow = (_instantaneous_frequency(model, T) for T in (2.0, 4.0))
    for turned, frozen, exact in (fast, slow):
        assert np.max(np.abs(frozen - exact) / exact) < 1e-4  # the frozen modes against the exact string
        assert exact[-1] / exact[0] < 0.85  # the frequency did move (by a fifth)
    deviation = [np.abs(turned - frozen) / frozen for turned, frozen, _ in (fast, slow)]
    assert np.max(deviation[1]) < 2e-3 and np.mean(deviation[1]) < 1e-3
    ratio = np.mean(deviation[0]) / np.mean(deviation[1])
    assert 1.7 < ratio < 2.3  # halving the acceleration halves the departure: the adiabatic limit


# ------------------------------------------------------------------------------------------
# (3) the energy balance of the undamped string


@pytest.mark.parametrize("eta", [0.0, 1.0])
def test_the_string_energy_changes_at_its_closed_form_rate(eta):
    r"""The energy balance of the translating string with fixed ends under a varying speed.

    Equation of motion (MODEL.md section 7), uniform tension ``R = R0 + eta rho A c^2``, ``P = R - rho A c^2``:

        rho A (w_tt + 2 c w_xt + c' w_x) - P w_xx = 0,    w(0) = w(l) = 0.

    The lateral energy in the laboratory frame (the functional conserved at constant speed)

        E = 1/2 int (rho A w_t^2 + P w_x^2) dx

    changes at ``dE/dt = int (rho A w_t w_tt + P w_x w_xt) dx + 1/2 P' int w_x^2 dx``. With the
    equation of motion ``rho A w_t w_tt = -rho A c (w_t^2)_x - rho A c' w_t w_x + P w_t w_xx``; the
    first term integrates to ``-rho A c [w_t^2]_0^l = 0`` and ``int P (w_t w_xx + w_x w_xt) dx =
    P [w_t w_x]_0^l = 0`` (``w_t = 0`` at fixed ends), so with ``P' = 2 (eta - 1) rho A c c'``

        dE/dt = -rho A c' int w_t w_x dx + (eta - 1) rho A c c' int w_x^2 dx.

    The Coriolis force does no work; the acceleration term does, and so does the tension's change
    with speed. In Ritz coordinates ``int w_t w_x = q'^T G q`` and ``int w_x^2 = q^T K0 q``. The
    rate, evaluated on the simulated states and integrated in time (Simpson), equals the simulated
    change of ``E`` (computed here from the states, and by the library).
    """
    model = string(eta).modal(8)
    rho_a = model.mass_per_length
    wave = math.sqrt(TENSION / rho_a)
    ramp = SpeedRamp(0.0, 0.7 * wave, 0.05)  # c' = 400 m/s^2: both terms matter
    r = simulate_ramp(model, ramp, None, [0.3], performance=[0.5], keep_states=True, points_per_period=32,
                      max_samples=10 ** 6)
    T = model.transform
    n = model.size
    G = T.T @ operators.gyroscopic_matrix(model.basis) @ T
    K0 = T.T @ operators.slope_matrix(model.basis) @ T
    M0 = T.T @ operators.mass_matrix(model.basis) @ T
    q, v = r.states[:, :n], r.states[:, n:2 * n]
    c = r.speed
    dc = np.where(r.time <= ramp.duration, ramp.stop / ramp.duration, 0.0)  # c' left of the ramp's end
    slope2 = np.einsum("ti,ij,tj->t", q, K0, q)
    energy = 0.5 * rho_a * np.einsum("ti,ij,tj->t", v, M0, v) + 0.5 * (TENSION + (eta - 1) * rho_a * c ** 2) * slope2
    acceleration_term = -rho_a * dc * np.einsum("ti,ij,tj->t", v, G, q)
    tension_term = (eta - 1) * rho_a * c * dc * slope2
    inside = r.time <= ramp.duration
    change = scipy.integrate.simpson(acceleration_term + tension_term, x=r.time)
    assert np.allclose(r.energy, energy, rtol=1e-12, atol=0)
    # measured: 6e-5 (eta = 0) and 2e-4 (eta = 1) of the change, the error of Simpson's rule on 32 steps per
    # period of the highest mode (the integrator's own error is about 1e-6 there)
    assert abs(change - (energy[-1] - energy[0])) < 1e-3 * abs(energy[-1] - energy[0])
    assert abs(energy[-1] - energy[0]) > 0.05 * energy[0]
    assert abs(scipy.integrate.simpson(acceleration_term[inside], x=r.time[inside])) > 0.02 * energy[0]
    if eta == 1.0:
        assert not tension_term.any()
    else:
        assert abs(scipy.integrate.simpson(tension_term, x=r.time)) > 0.1 * energy[0]


# ------------------------------------------------------------------------------------------
# (4) convergence in the time step


def test_the_integrator_converges_at_second_order(rig):
    """A fast ramp (0 -> 40 m/s in 0.2 s) at 2, 4 and 8 steps per period of the highest frequency against 64."""
    model, K = rig
    ramp = SpeedRamp(0.0, 40.0, 0.2)
    runs = {p: simulate_ramp(model, ramp, K, [0.45], points_per_period=p) for p in (2, 4, 8, 64)}
    ref = runs[64]
    errors = [abs(runs[p].deflection[-1, 0] - ref.deflection[-1, 0]) / ref.peak_deflection[0] for p in (2, 4, 8)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.8) & (orders < 2.3)), (errors, orders)
    assert errors[-1] < 1e-5
    assert runs[8].steps == 2 * runs[4].steps or abs(runs[8].steps - 2 * runs[4].steps) <= 1


# ------------------------------------------------------------------------------------------
# Growth, limits, bounds


def test_a_ramp_beyond_the_divergence_speed_is_not_stable():
    model = string(eta=0.0)  # fixed wheels: diverges at the wave speed
    wave = math.sqrt(TENSION / model.mass_per_length)
    r = simulate_ramp(model, SpeedRamp(0.0, 1.2 * wave, 0.2), None, [0.3], performance=[0.5], modes=6)
    assert not r.stable and not r.final_stable
    assert r.spectral_abscissa[-1] > 0 and r.spectral_abscissa[0] <= 1e-9
    ok = simulate_ramp(model, SpeedRamp(0.0, 0.8 * wave, 0.2), None, [0.3], performance=[0.5], modes=6)
    assert ok.stable and ok.final_stable


def test_magnet_limits_are_reported(rig):
    model, K = rig
    r = simulate_ramp(model, SpeedRamp(0.0, 10.0, 0.05), K, [0.45])
    quantities = [item["quantity"] for item in r.limits]
    assert any("bias current" in q for q in quantities) and any("gap" in q for q in quantities)
    gap = [item for item in r.limits if "gap" in item["quantity"]][0]
    assert gap["limit"] == pytest.approx(3e-3) and gap["peak"] == pytest.approx(r.peak_actuator_deflection[0])
    assert r.peak_command[0] == pytest.approx(np.max(np.abs(r.command)), rel=1e-12) or \
        r.peak_command[0] >= np.max(np.abs(r.command))


def test_too_many_steps_are_refused_before_allocating():
    model = sb.load_study(RIG).model()  # every coordinate: 3e5 rad/s kept
    with pytest.raises(StudyError, match="time steps"):
        simulate_ramp(model, SpeedRamp(0.0, 40.0, 10.0), None, [0.45])


def test_dataset_has_units_and_long_names(rig):
    model, K = rig
    ds = simulate_ramp(model, SpeedRamp(0.0, 10.0, 0.05), K, [0.45]).dataset()
    for name in list(ds.data_vars) + list(ds.coords):
        assert "units" in ds[name].attrs and "long_name" in ds[name].attrs, name
    assert ds.attrs["loop"] == "closed"


# ------------------------------------------------------------------------------------------
# (5) the command line


def cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("ramp", ["speed=0:40", "speed=a:b:c", "tension=0:40:1", "speed=0:40:0", "speed=-1:40:1",
                                  "speed=0:40:inf", "0:40:10", "speed=0:40:10:3"])
def test_bad_ramp_strings_exit_2_with_one_line(capsys, ramp):
    status, out, err = cli(capsys, "simulate", str(RIG), "--ramp", ramp, "--json")
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and "--ramp" in err


def test_bad_options_exit_2(capsys, tmp_path):
    for extra in (["--hold", "-1"], ["--modes", "0"], ["--step", "0"], ["--controller", str(tmp_path / "none.json")]):
        status, out, err = cli(capsys, "simulate", str(RIG), "--ramp", "speed=0:40:1", *extra)
        assert status == 2 and err.count("\n") == 1, extra
    status, _, err = cli(capsys, "simulate", str(RIG), "--ramp", "speed=0:40:10")
    assert status == 2 and "time steps" in err and "--modes" in err


def test_simulate_json_and_files(capsys, tmp_path):
    import xarray as xr

    status, out, err = cli(capsys, "design", str(RIG), "--out", str(tmp_path / "K.json"), "--json")
    assert status == 0
    status, out, err = cli(capsys, "simulate", str(RIG), "--ramp", "speed=0:40:0.2", "--hold", "0.05", "--modes", "6",
                           "--controller", str(tmp_path / "K.json"), "--out", str(tmp_path / "ramp"), "--json")
    assert status == 0, err
    payload = json.loads(out)
    for key in ("time_s", "speed_m_s", "peak_deflection_m", "rms_deflection_m", "peak_command", "stable"):
        assert key in payload
    assert payload["time_s"][0] == 0.0 and payload["time_s"][-1] == pytest.approx(0.25)
    assert payload["speed_m_s"][-1] == pytest.approx(40.0) and payload["speed_m_s"][0] == 0.0
    assert payload["peak_command"] > 0 and payload["loop"] == "closed"
    assert (tmp_path / "ramp" / "ramp.png").stat().st_size > 0
    ds = xr.open_dataset(tmp_path / "ramp" / "ramp.nc", engine="h5netcdf")
    assert float(ds["deflection"].max()) <= payload["peak_deflection_m"]
    ds.close()
    status, out, err = cli(capsys, "simulate", str(RIG), "--ramp", "speed=0:40:0.2", "--modes", "6")
    assert status == 0 and "  deflection at x = 0.3 m: peak " in out  # the point with its unit, as the report has it


def test_parse_ramp():
    assert parse_ramp("speed=0:40:10", hold=2.0) == SpeedRamp(0.0, 40.0, 10.0, 2.0)
    assert SpeedRamp(0.0, 40.0, 10.0, 2.0).end == 12.0


# ------------------------------------------------------------------------------------------
# The example


def test_the_narrow_rig_start_up_example(tmp_path):
    """``examples/narrow_rig_startup.py``, shortened: 0 -> 40 m/s in 1 s (not 10 s) on 8 modes (not 16)."""
    out = run("narrow_rig_startup", out_dir=str(tmp_path), duration=1.0, modes=8)
    assert out["figure"].stat().st_size > 0
    open_loop, rate = out["open"], out["rate"]
    assert open_loop.stable and rate.stable
    assert rate.rms_deflection[0] < open_loop.rms_deflection[0]  # the rate feedback damps the start-up
    assert open_loop.peak_command[0] == 0.0 and rate.peak_command[0] > 0.0
    assert rate.frozen_frequency[0, 0] / (2 * np.pi) == pytest.approx(18.6, abs=0.1)
    assert rate.speed[-1] == pytest.approx(40.0)
