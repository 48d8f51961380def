"""examples/wide_blade_largest_cutting_load.py: the single span's certified cutting-load limit raised by the
design, checked by bisection (shortened: 6 x 3 terms, 10 BFGS iterations)."""

import pytest

from example_runner import run


@pytest.fixture(scope="module")
def results():
    return run("wide_blade_largest_cutting_load", single=(6, 3), blades=("single",), iterations=10)


def test_design_raises_the_certified_limit_and_bisection_agrees(results):
    r = results["single"]
    d = r["design"]
    assert d["certified"] and d["limit"] > 1.1 * r["start_certified_limit"]
    assert r["bisection"] == pytest.approx(d["limit"], rel=1e-6)
    assert d["optimised"] <= d["limit"]


def test_demand_and_band_reported(results):
    r = results["single"]
    demand = list(r["demand_A_per_N"].values())
    assert len(demand) == 2 and 0 < demand[0] < demand[1] < float("inf")   # the demand grows towards p*
    assert r["bias_current_A"] == 1.0
    assert r["largest_sinusoid_N"][list(r["demand_A_per_N"])[1]] == pytest.approx(1.0 / demand[1])
    assert r["band_rad_s"] > 0 and isinstance(r["crossing_beyond_band"], bool)


def test_start_is_the_study_rate_feedback(results):
    """The start's parameters read back from its matrices are the study's ``gain = 0.01``, ``rolloff = 4000``
    and the default damping 0.7; the design's are finite and positive."""
    r = results["single"]
    assert r["start_rate"] == pytest.approx({"gain": 0.01, "rolloff_rad_s": 4000.0, "damping_ratio": 0.7}, rel=1e-12)
    assert all(v > 0 for v in r["design_rate"].values())
    assert r["model_size"] == 18


@pytest.fixture(scope="module")
def three_span():
    return run("wide_blade_largest_cutting_load", three_span=(16, 4), blades=("three_span",), iterations=3)


def test_three_spans_through_the_outer_spans_certified_and_bisected(three_span):
    """The three-span blade controlled through its non-cutting spans (small: 16 x 4 terms): the design's limit
    certified, at or above the start's, equal to the bisection's."""
    r = three_span["three_span"]
    d = r["design"]
    assert r["terms"] == [16, 4] and d["certified"]
    assert d["limit"] >= r["start_certified_limit"] * (1 - 1e-9)
    assert r["bisection"] == pytest.approx(d["limit"], rel=1e-6)
    assert set(r["start_demand_A_per_N"]) == set(r["demand_A_per_N"])
