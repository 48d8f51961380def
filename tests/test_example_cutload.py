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
