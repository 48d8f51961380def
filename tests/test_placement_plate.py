"""Actuator and sensor placement on the wide blade, a plate (sawblade.studies.placement; issue #14 item 4).

The case: the wide blade of examples/wide_blade_cutting_control.toml at 6 x 3 terms, with no cutting load at
the study's point (the load is the design's range, 0 to 100 kN/m), and a second-order state-space
controller designed for the largest certified cutting load. At rest and without the cut the plate is
symmetric about its centre line y = b / 2 and about mid-span x = l / 2 (pinned ends, uniform tension and a
tensioning profile symmetric across the width; the electromagnet's negative stiffness sits at the candidate,
so the mirrored candidate's model is the mirror image). What follows without the design:

* the stationary modes screened are the two below the converged band (100 Hz at 6 x 3 terms), the first
  bending mode and the first torsional one, which is antisymmetric across the width: a pair on the centre
  line sits on its nodal line, |phi| = 0 up to rounding, and is screened;
* the mirror images (l - x, y) and (x, b - y) of a position have the same nodal ratios, to rounding;
* the screening reads the plate's shapes at (x, y): the centre-line candidate is screened while the
  candidate at the same x near the edge is not.

Each certified value is checked by the bisection of :func:`sawblade.closedloop.limits.stability_limit`.
"""

import copy
import math
import warnings

import pytest

import sawblade as sb
from sawblade.errors import StudyError
from sawblade.study.placement import placement_settings

from test_envelope import ROOT
from test_placement import by_position, check_bisected, place

SPAN, WIDTH = 0.8, 0.25
UPPER = 100000.0
CUT = {"name": "CUT", "kind": "envelope", "objective": "cutting_load", "structure": "statespace", "order": 2,
       "start": "rate", "envelope": {"load.0.value": f"0:{UPPER:g}"}, "starts": 0, "grid": 8, "iterations": 20}


def _data():
    data = copy.deepcopy(sb.load_study(ROOT / "examples" / "wide_blade_cutting_control.toml").data)
    data["discretisation"]["terms"] = [6, 3]
    data.pop("robustness")
    data.pop("analysis")
    data["load"][0]["value"] = "0 N/m"
    data["controller"] = [t for t in data["controller"] if t["name"] == "rate"] + [CUT]
    data["placement"] = {"candidates": [[0.3, WIDTH / 2], [SPAN - 0.3, 0.02], [0.3, WIDTH - 0.02]],
                         "controller": "CUT"}
    return data


@pytest.fixture(scope="module")
def placed():
    return place(_data(), "placement plate")


def test_plate_centre_line_screened_mirrors_equal(placed):
    rows, text = by_position(placed[1])
    result = placed[1]
    centre, mirror_x, mirror_y, own = (0.3, WIDTH / 2), (SPAN - 0.3, 0.02), (0.3, WIDTH - 0.02), (0.3, 0.02)
    assert set(rows) == {centre, mirror_x, mirror_y, own} and rows[own].baseline, text
    assert result.modes == 2 and result.band_rad_s / (2 * math.pi) < 150.0, result.band_rad_s
    c = rows[centre]
    assert c.screened and "stationary mode 2" in c.screened and c.smallest_mode == 2, text
    assert c.smallest_ratio < 1e-9 and math.isnan(c.value) and c.controller is None, text
    for other in (mirror_x, mirror_y):
        assert rows[other].screened is None and rows[other].smallest_ratio > 0.05, text
        assert rows[other].smallest_mode == rows[own].smallest_mode
        assert abs(rows[other].smallest_ratio - rows[own].smallest_ratio) <= 1e-8 * rows[own].smallest_ratio, text
    kept = [rows[p] for p in (mirror_x, mirror_y, own)]
    assert all(k.certified and 0.0 < k.value < UPPER for k in kept), text
    assert result.best is max(kept, key=lambda k: k.value)
    assert result.ratio == pytest.approx(result.best.value / rows[own].value, rel=1e-12)


def test_plate_values_are_the_bisected_limits(placed):
    """Each certified limit is the first crossing that bisection finds for that candidate's controller; the
    baseline's is the study's own design."""
    from sawblade.studies.designs import design

    study, result = placed
    check_bisected(result, _data(), UPPER, 41)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        own = design(study, "CUT").details["limit"]
    assert result.baseline.value == own


@pytest.mark.parametrize("candidates, message", [
    ([0.3], r"plates take a point as \[x, y\]"), ([[0.3]], r"plates take a point as \[x, y\]"),
    ([[0.3, 0.02, 0.0]], r"plates take a point as \[x, y\]"), ([[0.9, 0.02]], r"x in \[0, 0.8\] m"),
    ([[0.3, 0.3]], r"y in \[0, 0.25\] m"), ([[0.3, "20 kg"]], r"candidates\[0\]\[1\]"),
    ([[0.3, -0.01]], "must lie on the blade"),
])
def test_plate_candidates_validated(candidates, message):
    data = _data()
    data["placement"]["candidates"] = candidates
    with pytest.raises(StudyError, match=message):
        sb.parse_study(data, source="bad")


def test_plate_candidates_in_si():
    data = _data()
    data["placement"]["candidates"] = [["300 mm", "20 mm"], [0.5, 0.125]]
    out = placement_settings(sb.parse_study(data, source="ok"))
    assert out["candidates"] == [(0.3, 0.02), (0.5, 0.125)]


def test_plate_report_section(placed, tmp_path):
    """The report's placement section on a plate: every candidate as (x, y), the screened one, the best and its
    ratio to the study's position; the figure and placement.json."""
    import json

    from sawblade.report import Report
    from sawblade.studies.placement import placement_section
    from sawblade.studies.summary import Findings

    study, result = placed
    report, files, log, findings = Report("plate"), [], tmp_path / "log.txt", Findings()
    with warnings.catch_warnings(), log.open("w") as said:
        warnings.simplefilter("ignore")
        placement_section(report, study, tmp_path, files, findings, progress=False, log=said)
    html = report.write(tmp_path / "report.html").read_text()
    assert "placement.json written: 3 of 4 candidates designed" in log.read_text()
    for at in ("(0.3, 0.125)", "(0.5, 0.02)", "(0.3, 0.23)", "(0.3, 0.02) m (the study&#x27;s)"):
        assert f"(x, y) = {at}" in html, at
    best, base = result.best, result.baseline
    assert f"Best: (x, y) = ({best.at[0]:g}, {best.at[1]:g}) m, {best.value:.6g} N/m" in html
    assert f"{result.ratio:.4g} times its limit" in html
    saved = json.loads((tmp_path / "placement.json").read_text())
    assert [c["at"] for c in saved["candidates"]] == [list(c.at) for c in result.candidates]
    assert [c["value"] for c in saved["candidates"]] == [None if math.isnan(c.value) else c.value
                                                         for c in result.candidates]
    assert saved["ratio_to_baseline"] == result.ratio and base.value > 0.0
    assert {p.name for p in files} == {"placement.json", "placement.png", "K_placement_CUT.json"}
    # at 6 x 3 terms the converged band ends below 100 Hz and every limit is a flutter near 160 Hz: flagged
    flutter = best.limited_by["frequency_rad_s"] / (2 * math.pi)
    assert 100.0 < flutter < 200.0 and result.band_rad_s / (2 * math.pi) < 100.0
    assert html.count("(beyond the converged band)") == 3
    assert any(f"flutter at {flutter:.4g} Hz, beyond the model's converged band" in t for t in findings.flags)
    assert any(t.startswith("Placement for CUT: Best: (x, y)") for t in findings.remarks)
