"""Margins of unstable loops: none apply; the stabilising gain factors instead (Routh-Hurwitz, pole scans)."""

import json
import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest

from sawblade.cli import main
from sawblade.lti import closed_loop_poles
from sawblade.robust.margins import loop_margins, stabilising_gains

EXAMPLES = Path(__file__).parent.parent / "examples"


def stable_at(P, K, k):
    return bool(np.max(closed_loop_poles(P, k * K).real) < 0)


def agrees_with_a_scan(P, K, ranges, gains):
    """Closed-loop poles on a dense grid of k against membership of the reported ranges."""
    for k in np.geomspace(1e-4, 1e4, 801):
        if len(gains) and np.any(np.abs(k / np.asarray(gains, float) - 1) < 1e-6):
            continue  # on a crossing
        inside = any(lo < k < hi for lo, hi in ranges)
        assert stable_at(P, K, k) == inside, k


def test_unstable_plant_with_a_bounded_stabilising_window():
    # P = 1 / ((s - 1)(s + 2)), K = 20 / (s + 3): characteristic polynomial s^3 + 4 s^2 + s + (20 k - 6);
    # Routh-Hurwitz: 20 k - 6 > 0 and 4 * 1 > 20 k - 6, so 0.3 < k < 0.5, and k = 1 is unstable
    P = ct.ss(ct.tf([1.0], [1.0, 1.0, -2.0]))
    K = ct.ss(ct.tf([20.0], [1.0, 3.0]))
    m = loop_margins(P, K)
    assert m["stable"] is False
    for key in ("gain_margin", "phase_margin_deg", "disk_margin", "disk_gain_margin", "disk_phase_margin_deg"):
        assert m[key] is None
    assert "do not apply" in m["margins_note"]
    (lo, hi), = m["stabilising_gain_range"]
    assert lo == pytest.approx(0.3, rel=1e-10) and hi == pytest.approx(0.5, rel=1e-10)
    ranges, gains = stabilising_gains(P, K)
    agrees_with_a_scan(P, K, ranges, gains)


def test_stable_open_loop_destabilised_by_too_much_gain():
    # (s + 1)(s + 2)(s + 3) + 100 k: Routh 6 * 11 > 6 + 100 k, so 0 < k < 0.6 (the loop at k = 1 is unstable)
    P = ct.ss(ct.tf([1.0], [1.0, 3.0, 2.0]))
    K = ct.ss(ct.tf([100.0], [1.0, 3.0]))
    m = loop_margins(P, K)
    assert m["stable"] is False and m["gain_margin"] is None and m["phase_margin_deg"] is None
    (lo, hi), = m["stabilising_gain_range"]
    assert lo == 0.0 and hi == pytest.approx(0.6, rel=1e-10)


def test_no_positive_gain_stabilises():
    # P = 1 / (s - 1), K = -1 (positive feedback on an unstable pole): s - 1 - k, unstable for every k > 0
    P = ct.ss(ct.tf([1.0], [1.0, -1.0]))
    K = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[-1.0]])
    m = loop_margins(P, K)
    assert m["stable"] is False and m["stabilising_gain_range"] == []


def test_stable_loop_keeps_its_margins_and_its_range_contains_one():
    # L = 2 / (s + 1)^3: stable for 0 < 2 k < 8, gain margin 4
    P = ct.ss(ct.tf([2.0], [1.0, 3.0, 3.0, 1.0]))
    K = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    m = loop_margins(P, K)
    assert m["stable"] is True and "margins_note" not in m
    (lo, hi), = m["stabilising_gain_range"]
    assert lo == 0.0 and hi == pytest.approx(4.0, rel=1e-10) == m["gain_margin"]


def test_a_negative_static_loop_gain_is_a_phase_crossover_of_the_gain_margin():
    # L = 5 (s - 1) / ((s + 5)(s + 1)(s + 2)(s + 3)): L(0) = -1/6, so a real pole crosses the origin at k = 6;
    # the phase also crosses -180 degrees at a finite frequency, with a factor near 98 (reported before)
    P = ct.ss(ct.tf([1.0], np.polymul([1.0, 1.0], np.polymul([1.0, 2.0], [1.0, 3.0]))))
    K = ct.ss(ct.tf([5.0, -5.0], [1.0, 5.0]))
    m = loop_margins(P, K)
    assert m["stable"] is True
    assert m["gain_margin"] == pytest.approx(6.0, rel=1e-10)
    (lo, hi), = m["stabilising_gain_range"]
    assert hi == pytest.approx(m["gain_margin"], rel=1e-10)
    assert stable_at(P, K, 0.999 * m["gain_margin"]) and not stable_at(P, K, 1.001 * m["gain_margin"])


def test_two_stabilising_windows_against_a_pole_scan():
    # two lightly damped modes (3 and 5 rad/s) under a low-pass controller: stable for small k, unstable,
    # stable again, unstable; the three crossing gains come from three phase crossovers, checked by a scan
    den = np.polymul([1.0, 0.12, 9.0], [1.0, 0.2, 25.0])
    P = ct.ss(ct.tf([-0.3, -0.1, -2.9], den))
    K = ct.ss(ct.tf([1.0], [0.02, 1.0]))
    ranges, gains = stabilising_gains(P, K)
    assert len(ranges) == 2 and len(gains) == 3
    assert ranges[0][0] == 0.0 and ranges[0][1] < ranges[1][0] < ranges[1][1] < np.inf
    agrees_with_a_scan(P, K, ranges, gains)
    # the last crossing is the static one: 1 + k L(0) = 0, L(0) = -2.9 / 225
    assert gains[-1] == pytest.approx(225 / 2.9, rel=1e-12)


@pytest.fixture(scope="module")
def rate_rig(tmp_path_factory):
    """The rig with a rate loop of gain 1e-3 and roll-off 300 rad/s: unstable at the design point."""
    text = (EXAMPLES / "narrow_rig_control.toml").read_text()
    start, stop = text.index("[controller]"), text.index("[analysis]")
    text = text[:start] + '[controller]\nkind = "rate"\ngain = 1e-3\nrolloff = 300.0\n\n' + text[stop:]
    path = tmp_path_factory.mktemp("rate") / "rate.toml"
    path.write_text(text)
    return path


def test_rig_rate_loop_reports_the_stabilising_range_not_margins(capsys, rate_rig):
    import sawblade as sb
    from sawblade.studies.designs import design

    assert main(["design", str(rate_rig), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["stable"] is False
    assert payload["gain_margin"] is None and payload["phase_margin_deg"] is None  # were 1.78 and 17 deg
    assert payload["disk_margin"] is None and "do not apply" in payload["margins_note"]
    (lo, hi), = payload["stabilising_gain_range"]
    assert lo == 0.0 and 0.4 < hi < 0.6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = design(sb.load_study(rate_rig))
    P, K = d.plant, d.controller
    assert stable_at(P, K, 0.5 * hi) and stable_at(P, K, 0.999 * hi) and not stable_at(P, K, 1.001 * hi)
    assert not stable_at(P, K, 1.0)
    ranges, gains = stabilising_gains(P, K)
    for k in np.geomspace(1e-3, 1e2, 61):  # a coarser scan of the 64-state loop
        if not np.any(np.abs(k / gains - 1) < 1e-6):
            assert stable_at(P, K, k) == any(a < k < b for a, b in ranges), k
    assert main(["design", str(rate_rig)]) == 0
    text = capsys.readouterr().out
    assert "do not apply" in text and f"({lo:.4g}, {hi:.4g})" in text


def test_gain_factors_whose_loop_overflows_are_not_stabilising(tmp_path, capsys):
    """A rate controller of gain 1e-100 rolled off at 1e-100 rad/s (allowed values): the gain factors that would
    stabilise it reach 1e200 and more, where the loop's matrices overflow; the design ended in 'numerical
    failure: SVD did not converge'. Such factors are no gain anyone applies: not stabilising."""
    study = tmp_path / "s.toml"
    study.write_text('[blade]\nmodel = "beam"\nspan = 0.9\nwidth = "30 mm"\nthickness = "0.9 mm"\n'
                     "[operation]\ntension = 300.0\nspeed = 20.0\neta = 0.5\n[discretisation]\nterms = 8\n"
                     "[damping]\nmodal = 0.01\n[[actuator]]\nat = 0.3\n[[sensor]]\nat = 0.3\n"
                     '[controller]\nkind = "rate"\ngain = 1e-100\nrolloff = 1e-100\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["design", str(study), "--out", str(tmp_path / "K.json"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    # the controller's own poles at -1e-100 rad/s lie on the imaginary axis to rounding: not stable, at any factor
    assert report["stable"] is False and report["stabilising_gain_range"] == []
    assert "do not apply" in report["margins_note"]
