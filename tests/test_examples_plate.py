"""The wide-blade examples in examples/ (thesis chapter 3): each runs and gets its physics right.

Every ``examples/thesis_fig3_*.py`` is imported from its file and its
``main()`` run once with small settings (few points or terms where the key
numbers allow it), and the numbers it returns are checked against physics:
closed forms, equilibrium, symmetry, or convergence between discretisations.
"""

import math

import numpy as np
import pytest

PLATE_EXAMPLES = {"thesis_fig3_modes", "thesis_fig3_9_speed_tension", "thesis_fig3_15_cutting_load",
                  "thesis_fig3_17_cutting_span_length", "thesis_fig3_18_single_vs_three_span",
                  "thesis_fig3_stress_fields"}


from example_runner import EXAMPLES, load_example, run  # noqa: E402,F401


def test_every_plate_example_is_tested():
    assert {p.stem for p in EXAMPLES.glob("thesis_fig3*.py")} == PLATE_EXAMPLES


def test_fig3_modes_moving_modes_are_complex_and_travel_upstream():
    r = run("thesis_fig3_modes", terms=(12, 6), points=(41, 13))
    for case in ("stationary", "stationary_tensioned"):
        assert max(r[case]["imaginary_to_real"]) < 1e-10, case          # real modes at rest
    for case in ("moving", "moving_tensioned", "moving_tensioned_cutting"):
        assert min(r[case]["imaginary_to_real"]) > 0.1, case             # complex once moving
        assert min(r[case]["phase_gradient_rad_m"]) > 0.5, case          # waves travel against the band
        assert max(np.abs(r[case]["growth_rates"])) < 1e-9, case         # gyroscopic conservative: stable
    # eta = 1: K does not depend on speed, only the Coriolis coupling lowers the frequencies
    ratio = np.array(r["frequency_ratio_moving"])
    assert np.all(ratio < 0.97) and np.all(ratio > 0.9)
    # the first mode bends, the second twists; tensioning lifts the twisting modes much more
    twisting = np.array(r["stationary"]["twisting_fraction"]) > 0.5
    assert not twisting[0] and twisting[1]
    rise = np.array(r["tensioning_rise"])
    assert rise[twisting].min() > 1.02 and rise[~twisting].max() < 1.005
    # at rest, the first frequency of the untensioned plate (a converged 16 x 8 model gives 70.747 Hz)
    assert r["stationary"]["frequencies_hz"][0] == pytest.approx(70.747, rel=1e-4)


def test_fig3_9_divergence_speed_and_tensioning():
    r = run("thesis_fig3_9_speed_tension", points=11, terms=(12, 6))
    critical = r["critical_speed_m_s"]
    assert critical == pytest.approx(r["levy_critical_speed_m_s"], rel=1e-10)   # the Levy-based formula
    assert r["onset_speed_m_s"] == pytest.approx(critical, rel=1e-9)            # eigenvalues agree
    assert r["onset_kind"] == "divergence"
    # bending adds a little to the string's wave speed
    assert r["string_wave_speed_m_s"] < critical < 1.01 * r["string_wave_speed_m_s"]
    assert math.isinf(r["critical_speed_eta1_m_s"])
    assert r["max_growth_below_critical"] < 1e-9 and r["max_growth_eta1"] < 1e-9
    assert all(r["frequencies_fall_with_speed"].values())
    fixed, weight = np.array(r["frequency_ratio_45"]["eta=0"]), np.array(r["frequency_ratio_45"]["eta=1"])
    assert np.all(fixed < weight) and np.all(weight < 1.0)   # fixed wheels lose tension too
    # fixed wheels, string-like first mode: omega ~ (1 - c^2 / c_cr^2) roughly
    assert fixed[0] == pytest.approx(1.0 - (45.0 / critical) ** 2, abs=0.02)
    assert r["frequencies_rise_with_tension"]
    assert r["twisting_rise"] > 1.03 and abs(r["bending_rise"] - 1.0) < 0.005
    assert r["critical_speed_tensioned_m_s"] > critical


@pytest.mark.slow
def test_fig3_15_cutting_load_onsets_converge():
    # 20 and 22 terms along the band (fewer leave the ends of the cut under-resolved: 18 is 1e-3 off)
    r = run("thesis_fig3_15_cutting_load", terms=((20, 10), (22, 10)), samples=3, rtol=1e-5)
    lateral, inline, both = r["lateral"], r["inline"], r["both"]
    assert lateral["kind"] == "flutter" and both["kind"] == "flutter"
    assert inline["kind"] == "divergence" and inline["frequency_hz"] == 0.0
    for case in (lateral, inline, both):
        assert case["onset_N_m"] > 0.0
        assert case["onset_convergence"] < 1e-4
        assert case["total_load_N"] == pytest.approx(case["onset_N_m"] * 0.32)
    # the in-line part alone buckles where the symmetric stiffness turns singular
    assert inline["onset_N_m"] == pytest.approx(inline["singular_stiffness_N_m"], rel=2e-5)
    # the full load goes unstable before either part alone
    assert both["onset_N_m"] < lateral["onset_N_m"] < inline["onset_N_m"]
    # without damping the moving blade is destabilised at first order by the lateral part
    assert lateral["undamped_growth_per_N_m"] > 0.0 and lateral["undamped_unstable_at_1_percent"]


@pytest.mark.slow
def test_fig3_17_cutting_span_length():
    r = run("thesis_fig3_17_cutting_span_length", points=5, terms=(32, 8))
    short, long = "0.6 m", "1 m"
    # the cutting span's first mode falls as it lengthens, the outer spans' rises as they shorten
    assert r["lowest_cutting_hz"][long] < r["lowest_cutting_hz"][short]
    assert r["lowest_outer_hz"][long] > r["lowest_outer_hz"][short]
    assert r["sorted_hz"][short][0] == pytest.approx(r["lowest_outer_hz"][short])   # 0.7 m outer spans lowest
    assert r["sorted_hz"][long][0] == pytest.approx(r["lowest_cutting_hz"][long])   # 1 m cutting span lowest
    # a little above the span alone: the neighbours resist the rotation over the guides
    for s in (short, long):
        single = r["single_span_hz"][s]
        assert 1.0 < r["lowest_cutting_hz"][s] / single["cutting"] < 1.05, s
        assert 1.0 < r["lowest_outer_hz"][s] / single["outer"] < 1.05, s
    share = np.array(r["cutting_share"])
    assert share.min() >= 0.0 and share.max() <= 1.0


def test_fig3_18_three_span_modes_localise():
    r = run("thesis_fig3_18_single_vs_three_span", terms=((40, 8), (48, 8)))
    classes = r["classes"]
    assert "mixed" not in classes
    assert classes.count("cutting") >= 4 and classes.count("outer") >= 6
    shares = {name: np.array(v) for name, v in r["shares"].items()}
    localised = np.where(np.array(classes) == "cutting", shares["cutting"], shares["upstream"] + shares["downstream"])
    assert localised.min() > 0.95
    # equal outer spans: each outer mode is shared equally between them, in close pairs
    assert np.allclose(r["outer_balance"], 0.5, atol=1e-6)
    assert max(r["outer_pair_splitting_hz"]) < 0.5
    # close to the single spans (same shape), and above them: coupled through the slope over the guides
    assert min(r["counterpart_mac"]) > 0.99
    difference = np.array(r["relative_difference"])
    assert np.all(difference > 0.0) and np.all(difference < 0.05)
    assert r["convergence"] < 1e-4


def test_fig3_stress_fields_balance_the_applied_load():
    r = run("thesis_fig3_stress_fields", fourier_terms=(25, 50, 100, 200))
    b = 0.25
    for name in ("full_span", "partial"):
        case = r[name]
        x1, x2 = case["region_m"]
        assert max(case["resultant_error"]) < 1e-10, name             # equilibrium at every station
        assert case["force_N"][0] == pytest.approx(0.0, abs=1e-9)      # nothing upstream of the cut
        assert case["force_N"][1] == pytest.approx(2e3 * (x2 - x1), rel=1e-12)   # load x length downstream
        assert case["force_N"][1] == pytest.approx(case["expected_downstream"][0], rel=1e-12)
        assert case["shear_N"][1] == pytest.approx(case["expected_downstream"][1], abs=1e-9)
        assert case["moment_N_m"][1] == pytest.approx(case["expected_downstream"][2], rel=1e-12)
        assert case["edge_traction_error"] < 1e-12 and case["back_edge_traction"] < 1e-12, name
    assert r["partial"]["shear_N"][1] == pytest.approx(-1e3 * 0.4, rel=1e-12)   # feed x length
    assert r["full_span"]["moment_N_m"][1] == pytest.approx(-2e3 * 0.8 * b / 2, rel=1e-12)
    assert r["full_span"]["elementary_deviation"] < 1e-3
    fourier = r["fourier"]
    assert -1.2 < fourier["plain_edge_rate"] < -0.6                               # like 1/N on the edge
    assert fourier["plain_interior_rate"] == pytest.approx(fourier["expected_interior_rate"], rel=0.05)
    assert fourier["accelerated_interior_error"][2] < 1e-12                      # 100 terms: converged
    assert max(fourier["accelerated_edge_error"]) < 1e-12


@pytest.mark.parametrize("name, kwargs, figures", [
    ("thesis_fig3_stress_fields", {"fourier_terms": (25, 50, 100)},
     ["fig3_6_12_full_span.png", "fig3_11_partial_span.png", "fig3_14_fourier_convergence.png"]),
    ("thesis_fig3_modes", {"terms": (10, 5), "points": (21, 7)},
     ["fig3_1_modal_precession.png", "fig3_2_moving_modes.png", "fig3_5_tensioned_modes.png",
      "fig3_8_cutting_modes.png", "fig3_travelling_wave.png"]),
])
@pytest.mark.slow
def test_plate_examples_write_their_figures(tmp_path, name, kwargs, figures):
    load_example(name).main(tmp_path, **kwargs)
    for figure in figures:
        path = tmp_path / figure
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
