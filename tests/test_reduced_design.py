"""``[controller] order``, ``reduction`` and ``prewarp``: reduced and prewarped controllers from a study file."""

import json
import math
from pathlib import Path

import control as ct
import numpy as np
import pytest

from sawblade.cli import main
from sawblade.control.discrete import load_json
from sawblade.lti.norms import hinf_norm

EXAMPLES = Path(__file__).parent.parent / "examples"


def run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def rig(tmp_path):
    """The example rig (fewer terms, the test's speed) with extra ``[controller]`` lines."""
    base = (EXAMPLES / "narrow_rig_control.toml").read_text().replace("terms = 30", "terms = 14")

    def write(lines, sample_rate=True):
        text = base if sample_rate else base.replace("sample_rate = 50000.0", "")
        text = text.replace("factor = 1.1 ", lines + "\nfactor = 1.1 ")
        path = tmp_path / "rig.toml"
        path.write_text(text)
        return path

    return write


def test_order_six_gives_a_stable_six_state_controller_within_its_bound(capsys, rig, tmp_path):
    out = tmp_path / "K.json"
    status, text, err = run(capsys, "design", rig("order = 6"), "--out", out, "--json")
    assert status == 0, err
    payload = json.loads(text)
    assert payload["order"] == 6 and payload["stable"] is True
    red = payload["reduction_result"]
    assert red["method"] == "balanced" and red["full_order"] == 12 and red["order"] == 6
    hsv = np.array(red["hankel_singular_values"])
    assert np.all(np.isfinite(hsv)) and np.all(np.diff(hsv) <= 0)
    assert red["error_bound"] == pytest.approx(2 * hsv[6:].sum(), rel=1e-12)
    assert 0 < red["error"] <= red["error_bound"]
    assert red["margin_change"] == pytest.approx(red["stability_margin"] - red["stability_margin_full"])
    assert payload["stability_margin"] == pytest.approx(red["stability_margin"], rel=1e-6)
    saved = load_json(out)
    assert saved["order"] == 6 and saved["settings"]["order"] == 6
    assert saved["settings"]["reduction_result"]["error"] == pytest.approx(red["error"])
    # the actual error of the written controller against the full design, recomputed here
    status, text, err = run(capsys, "design", rig(""), "--out", tmp_path / "K12.json", "--json")
    assert status == 0, err
    full = load_json(tmp_path / "K12.json")["K"]
    error, _ = hinf_norm(full - saved["K"])
    assert error == pytest.approx(red["error"], rel=1e-5) and error <= red["error_bound"]
    # the closed loop of the written controller with the full plant is stable
    assert all(re < 0 for re, _ in payload["closed_loop_poles"])


@pytest.mark.parametrize("method", ["modal", "frequency_weighted"])
def test_other_reduction_methods(capsys, rig, method):
    status, text, err = run(capsys, "design", rig(f'order = 6\nreduction = "{method}"'), "--json")
    assert status == 0, err
    red = json.loads(text)["reduction_result"]
    assert red["method"] == method and red["order"] == 6 and red["error"] > 0 and red["error_bound"] is None


@pytest.mark.parametrize("lines, words", [
    ("order = 0", ["controller.order = 0", "[1, 5000]"]),
    ("order = 1.5", ["controller.order = 1.5", "integer"]),
    ("order = 12", ["controller.order = 12", "[1, 11]", "full order 12"]),
    ('order = 6\nreduction = "hankel"', ["controller.reduction = 'hankel'", "'balanced'", "'frequency_weighted'"]),
    ('reduction = "balanced"', ["controller.reduction", "controller.order"]),
    ("order = 6\nreduction = 3", ["controller.reduction = 3", "'modal'"]),
    ('prewarp = "100 kHz"', ["controller.prewarp", "Nyquist", "157080"]),
    ("prewarp = -3.0", ["controller.prewarp = -3 rad/s", "allowed range is (0, inf) rad/s"]),
])
def test_bad_order_method_or_prewarp_is_exit_2_with_one_line(capsys, rig, lines, words):
    status, out, err = run(capsys, "design", rig(lines), "--json")
    assert status == 2 and out == ""
    errors = [line for line in err.splitlines() if not line.startswith("warning: ")]
    assert len(errors) == 1 and errors[0].startswith("sawblade: error: "), err
    message = errors[0]
    for word in words:
        assert word in message, message


def test_prewarp_needs_a_sample_rate(capsys, rig):
    status, out, err = run(capsys, "design", rig('prewarp = "150 Hz"', sample_rate=False), "--json")
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert "controller.prewarp = 942.478 rad/s" in err and "sample_rate" in err


def test_prewarped_discretisation_matches_the_continuous_response_at_the_prewarp_frequency(capsys, rig, tmp_path):
    out = tmp_path / "K.json"
    status, text, err = run(capsys, "design", rig('sample_rate = 2000.0\nprewarp = "150 Hz"', sample_rate=False),
                            "--out", out)
    assert status == 0, err
    data = load_json(out)
    K, Kd = data["K"], data["Kd"]
    w0, T = 2 * math.pi * 150.0, 1 / 2000.0
    assert data["discrete"]["prewarp"] == pytest.approx(w0) and data["settings"]["prewarp"] == pytest.approx(w0)
    continuous = complex(np.squeeze(K(1j * w0)))
    discrete = complex(np.squeeze(Kd(np.exp(1j * w0 * T))))
    assert abs(discrete - continuous) <= 1e-9 * abs(continuous)
    # without prewarping the frequency axis is warped: at 150 Hz of a 2 kHz rate the responses differ
    plain = ct.sample_system(K, T, method="bilinear")
    assert abs(complex(np.squeeze(plain(np.exp(1j * w0 * T)))) - continuous) > 1e-3 * abs(continuous)
