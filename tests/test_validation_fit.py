"""Fitting modal damping to a measured frequency response."""

import numpy as np
import pytest

import sawblade as sb
from sawblade.validation import fit_modal_damping, read_frequency_response, write_frequency_response

BEAM = sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3)


def rig(ratios=(), speed=20.0):
    return sb.build_model(BEAM, sb.Operation(tension=300.0, speed=speed, eta=1.0),
                          actuators=[sb.Actuator(0.3)], sensors=[sb.Sensor(0.3)],
                          discretisation=sb.Discretisation(terms=16), damping=sb.Damping(modal=tuple(ratios)))


def test_fit_recovers_damping_ratios_from_noisy_synthetic_data(tmp_path):
    truth = (0.012, 0.02, 0.008, 0.015)
    measured_model = rig(truth)
    poles = rig().modes(4, speed=0.0).frequencies_rad_s
    omega = np.sort(np.concatenate([np.linspace(0.8 * p, 1.2 * p, 60) for p in poles]))
    H = measured_model.frequency_response(omega)[:, 0, 0]
    rng = np.random.default_rng(7)
    noisy = H * (1 + 0.02 * (rng.standard_normal(H.size) + 1j * rng.standard_normal(H.size)))
    path = write_frequency_response(tmp_path / "measured.csv", omega, noisy)
    measured = read_frequency_response(path)
    assert np.allclose(measured.omega, omega)
    fit = fit_modal_damping(rig(), measured, modes=4)
    assert np.allclose(fit.damping_ratios, truth, rtol=0.05)
    assert fit.residual < 0.05


def test_bad_measurement_files(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("f,mag\n1,2\n")
    with pytest.raises(sb.StudyError, match="frequency_hz"):
        read_frequency_response(bad)
    with pytest.raises(sb.StudyError, match="no such"):
        read_frequency_response(tmp_path / "missing.csv")
    realimag = tmp_path / "ri.csv"
    realimag.write_text("omega_rad_s,real,imag\n10,1,0\n20,0,1\n")
    m = read_frequency_response(realimag)
    assert np.allclose(m.response, [1, 1j])


def test_report_overlays_a_measurement_and_fits_its_damping(tmp_path):
    """[analysis.frequency_response] measured = ...: the Bode plot overlays it; fit_modes fits the ratios."""
    from sawblade.studies import run_study

    truth = (0.012, 0.02)
    poles = rig().modes(2, speed=20.0).frequencies_rad_s
    omega = np.sort(np.concatenate([np.linspace(0.85 * p, 1.15 * p, 50) for p in poles]))
    H = rig(truth).frequency_response(omega, speed=20.0)[:, 0, 0]
    write_frequency_response(tmp_path / "rig.csv", omega, H)
    data = {"blade": {"model": "beam", "span": 0.9, "width": 0.03, "thickness": 0.9e-3},
            "operation": {"tension": 300.0, "speed": 20.0, "eta": 1.0}, "discretisation": {"terms": 16},
            "actuator": [{"at": 0.3}], "sensor": [{"at": 0.3}],
            "analysis": {"mode_shapes": 0, "frequency_response": {"lowest_hz": 5.0, "highest_hz": 50.0,
                                                                  "measured": "rig.csv", "fit_modes": 2}}}
    study = sb.parse_study(data, source=str(tmp_path / "rig.toml"))
    html = open(run_study(study, tmp_path / "out", progress=False)["report"]).read()
    assert "rig.csv" in html and "fitted damping ratio" in html
    import re

    fitted = [float(x) for x in re.findall(r"<tr><td>\d</td><td>[0-9.e+-]+</td><td>([0-9.e+-]+)</td></tr>", html)]
    assert np.allclose(fitted, truth, rtol=1e-3)  # noise-free synthetic data
    data["analysis"]["frequency_response"]["measured"] = "missing.csv"
    with pytest.raises(sb.StudyError, match="measured = 'missing.csv': no such file"):
        sb.parse_study(data, source=str(tmp_path / "rig.toml"))
    data["analysis"]["frequency_response"].pop("measured")
    with pytest.raises(sb.StudyError, match="fit_modes = 2: needs a measured response"):
        sb.parse_study(data, source=str(tmp_path / "rig.toml"))
