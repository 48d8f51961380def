"""A report that cannot mislead (issue #11, items 4, 5, 9): the converged band, the limits of the
linear model, the summary at the top and the stage headers on standard error."""

import math
import html
import re
import tomllib
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import sawblade as sb
import sawblade.studies.run  # noqa: F401  (imported before standard error is redirected: headers still follow it)
from sawblade import plots
from sawblade.closedloop.band import band_check, crossover
from sawblade.closedloop.linear_limits import Limit, judge, largest_level, limit_rows
from sawblade.control.rate import rate_feedback
from sawblade.convergence import estimated_band
from sawblade.errors import StudyError
from sawblade.plant import plant
from studyfile import to_toml as _toml

try:
    from . import exact as ex
except ImportError:
    import exact as ex

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# -- item 4: the converged band ------------------------------------------------------------------
def test_band_of_a_30_term_beam_against_its_exact_spectrum():
    """Pinned stationary beam, 30 terms: inside the band every mode is within the tolerance of the
    closed form; the first mode above it is not; the band stops far below the model's top modes."""
    blade = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3)
    model = sb.build_model(blade, sb.Operation(tension=300.0, speed=0.0), [],
                           discretisation=sb.Discretisation("polynomial", 30))
    band = estimated_band(model, 1e-3)
    exact = ex.pinned_beam_stationary_frequencies(300.0, blade.mass_per_length, blade.bending_stiffness,
                                                  blade.span, band.modes)
    true_error = np.abs(band.magnitudes - exact) / exact
    assert 5 < band.converged < band.modes - 5
    assert np.all(true_error[:band.converged] < 2e-3)
    assert true_error[band.converged] > 1e-3 / 3
    assert band.magnitudes[band.converged - 1] < band.frequency_rad_s < band.magnitudes[band.converged]
    assert band.magnitudes[-1] > 3 * exact[band.converged]  # the top: the discretisation's, far too high
    assert band.beyond(band.magnitudes).sum() == band.modes - band.converged


def test_band_tolerance_is_validated_and_moves_the_band():
    data = tomllib.loads((EXAMPLES / "narrow_rig_control.toml").read_text())
    assert sb.parse_study(data, source="x").analysis.band_tolerance == 1e-3
    data["analysis"]["band_tolerance"] = 1e-6
    study = sb.parse_study(data, source="x")
    assert estimated_band(study.model(), 1e-6).converged < estimated_band(study.model(), 1e-3).converged
    for bad in (0.5, -1e-3, True, "1e-3"):
        data["analysis"]["band_tolerance"] = bad
        with pytest.raises(StudyError, match="band_tolerance"):
            sb.parse_study(data, source="x")


@pytest.fixture(scope="module")
def rig():
    study = sb.load_study(EXAMPLES / "narrow_rig_robustness.toml")
    model = study.model()
    return plant(model), estimated_band(model)


@pytest.mark.parametrize("rolloff, fires", [(300.0, False), (1000.0, False), (5000.0, True)])
def test_band_warning_fires_for_a_roll_off_beyond_the_band(rig, rolloff, fires):
    P, band = rig
    K = rate_feedback(P, [2e-4], rolloff, 0.7, ["position"])
    check = band_check(P, K, band, name="rate")
    assert bool(check["messages"]) == fires
    assert (check["bandwidth_rad_s"] > band.frequency_rad_s) == fires
    if fires:
        assert "beyond the converged band" in check["messages"][0] and check["acted_rad_s"].size


def test_crossover_interpolates_the_last_crossing():
    w = np.array([1.0, 10.0, 100.0, 1000.0])
    assert crossover(w, np.array([10.0, 0.5, 2.0, 0.5])) == pytest.approx(100 * 10 ** (math.log(2) / math.log(4)))
    assert crossover(w, np.full(4, 0.1)) == 0.0


@pytest.mark.parametrize("draw", ["bode", "disturbance", "noise", "sigma"])
def test_figures_shade_beyond_the_band(draw):
    w = 2 * np.pi * np.geomspace(1.0, 1e5, 200)
    g = 1.0 / (1j * w + 1.0)
    fig = {"bode": lambda b: plots.bode(w, g, ["g"], band_hz=b),
           "disturbance": lambda b: plots.disturbance_response(w, g, g / 2, ["g"], band_hz=b),
           "noise": lambda b: plots.noise_sensitivity(w, np.abs(g), np.abs(g), band_hz=b),
           "sigma": lambda b: plots.singular_value_plot(w, [np.abs(g)], ["g"], band_hz=b)}[draw]
    shaded = fig(340.0)
    spans = [p for ax in shaded.axes for p in ax.patches if p.get_gid() == plots.BEYOND_BAND]
    assert spans and all(p.get_window_extent().width > 0 for p in spans)
    assert "beyond the converged band" in shaded.axes[0].get_legend_handles_labels()[1]
    assert not [p for ax in fig(None).axes for p in ax.patches if p.get_gid() == plots.BEYOND_BAND]
    assert not [p for ax in fig(1e6).axes for p in ax.patches if p.get_gid() == plots.BEYOND_BAND]


# -- item 5: the limits of the linear model ---------------------------------------------------------
def test_sensor_range_has_units_and_is_validated():
    data = tomllib.loads((EXAMPLES / "narrow_rig_control.toml").read_text())
    data["sensor"][0]["range"] = "2 mm"
    assert sb.parse_study(data, source="x").sensors[0].range == pytest.approx(2e-3)
    assert math.isinf(sb.Sensor(at=0.3).range)
    for bad, message in (("2 m/s", "length"), (-1.0, r"range = -1 m: allowed range is \[1e-12, 100000\] m"),
                         (0.0, r"range = 0 m: allowed range is \[1e-12, 100000\] m")):
        data["sensor"][0]["range"] = bad
        with pytest.raises(StudyError, match=message):
            sb.parse_study(data, source="x")
    data["sensor"][0].update(measures="velocity", range="0.5 m/s")
    assert sb.parse_study(data, source="x").sensors[0].range == 0.5


def test_level_at_which_a_limit_is_reached():
    assert largest_level(0.01, 0.003) == pytest.approx(0.3)  # 1 N gives 10 mm: 0.3 N reaches 3 mm
    assert largest_level(-0.01, 0.003, level=2.0) == pytest.approx(0.6)
    assert largest_level(0.006, 0.003, level=2.0, exponent=2) == pytest.approx(0.5)  # RMS ~ sqrt(W)
    assert math.isinf(largest_level(0.0, 1.0))
    tight, ratio, rms_ratio, level = judge(4.0, 1.5, [Limit("a", 2.0, "A"), Limit("b", 1.0, "A"),
                                                      Limit("c", math.inf, "A")])
    assert (tight.what, ratio, rms_ratio, level) == ("b", 4.0, 1.5, 0.25)
    assert judge(1.0, 1.0, [Limit("none", math.inf, "m")]) is None


def _hand_analysis(deflection, current_force, stable=True):
    """A loop's responses by hand: output 0 the deflection at x = 0.3 m, 1 the command, 2 the force."""
    def case(peak, rms):
        return {"peak": np.array(peak), "rms": np.array(rms), "amplitude": np.array(peak)}

    k_i = 4.0 / 3.0
    outputs = [deflection, current_force / k_i, current_force]
    loops = {"open": case([deflection * 5, 0, 0], [deflection, 0, 0]), "closed": case(outputs, [x / 4 for x in outputs])}
    return {"maps": {"deflections": [0], "commands": [1], "forces": [2], "current_gains": [k_i],
                     "command_units": ["A"]},
            "points": [0.3], "open_stable": stable,
            "impulse": loops, "sinusoid": {"frequency": 2 * np.pi * 13.0, **loops},
            "random": {"intensity": 4.0, **loops}}


def _magnet_model():
    actuator = sb.Actuator(at=0.3, model="electromagnet", force_constant=3e-6, bias_current=1.0, gap=3e-3)
    return SimpleNamespace(actuators=(actuator,), sensors=(sb.Sensor(at=0.3, range=2e-3),))


def test_responses_beyond_a_limit_are_flagged_with_their_levels():
    rows = limit_rows(_hand_analysis(deflection=1e-3, current_force=8.0 / 3.0), _magnet_model(), ["x = 0.3 m"])
    closed = {(r["kind"], r["output"]): r for r in rows if r["loop"] == "closed loop"}
    deflection = closed[("sinusoid", "deflection at x = 0.3 m")]
    assert deflection["limit"].what == "range of sensor" and deflection["limit"].value == 2e-3  # tighter than the gap
    assert deflection["level"] == pytest.approx(2.0) and not deflection["beyond"]
    current = closed[("impulse", "coil current of actuator")]
    assert current["peak"] == pytest.approx(2.0) and current["beyond"]  # 2 A of a magnet biased at 1 A
    assert current["level"] == pytest.approx(0.5) and current["rms_ratio"] == pytest.approx(0.5)
    assert closed[("random", "coil current of actuator")]["level"] == pytest.approx(4.0 * 0.5 ** 2)
    opened = [r for r in rows if r["loop"] == "open loop"]
    assert {r["output"] for r in opened} == {"deflection at x = 0.3 m"}  # no command without the loop
    assert all(r["beyond"] for r in opened if r["kind"] != "sinusoid")  # 5 mm in a 2 mm range
    assert not [r for r in limit_rows(_hand_analysis(1e-3, 0.5, stable=False), _magnet_model(), ["x"])
                if r["loop"] == "open loop" or r["beyond"]]


# -- item 9: the summary and the stage headers ------------------------------------------------------
@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """Two controllers at 10 terms, a speed grid with certify = true and a speed limit, from the command line."""
    import contextlib
    import io

    from sawblade.cli import main

    data = tomllib.loads((EXAMPLES / "narrow_rig_robustness.toml").read_text())
    data["discretisation"]["terms"] = 10
    data["controller"] = [c for c in data["controller"] if c["name"] in ("classical", "HINF1")]
    data.pop("ramp")
    data["analysis"] = {"modes": 4, "mode_shapes": 0, "error_estimate": False}
    data["robustness"] = {"controllers": ["classical", "HINF1"], "certify": True, "nugap": False, "peak_gain": True,
                          "grid": [{"title": "Speed robustness", "over": {"speed": "0:60:4"}}],
                          "limit": [{"title": "Largest stable speed", "over": "speed", "upper": "80 m/s",
                                     "tolerance": 1e-3, "samples": 9}]}
    folder = tmp_path_factory.mktemp("small")
    (folder / "small_rig.toml").write_text(_toml(data))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), warnings.catch_warnings():
        status = main(["run", str(folder / "small_rig.toml"), "--out", str(folder / "out")])
    assert status == 0, err.getvalue()
    return folder / "out", (folder / "out" / "report.html").read_text(), err.getvalue()


def _summary(page):
    start = page.index('<h2 id="s0">')
    return page[start:page.index('<h2 id="s1">')]


@pytest.mark.slow
def test_summary_comes_first_with_every_controller(small_run):
    out, page, _ = small_run
    summary = _summary(page)
    assert summary.startswith('<h2 id="s0">Summary</h2>')
    assert "converged up to" in summary
    rows = {name: re.search(f"<tr><td class=\"text\">{name}</td>(.*?)</tr>", summary).group(1)
            for name in ("classical", "HINF1", "open loop")}
    for name in ("classical", "HINF1", "open loop"):
        assert "(certified over " in rows[name] and "speed" in rows[name]  # what was certified
        assert "largest stable speed" in rows[name]
    for name in ("classical", "HINF1"):
        assert re.search(r"\d\.\d+ over Speed robustness", rows[name])  # min b(P, K) over the grid
        assert " dB over Speed robustness" in rows[name]  # worst peak gain against the open loop
    assert "beyond the converged band" in rows["classical"]  # its 5000 rad/s roll-off
    assert "converged band" not in rows["HINF1"]
    assert "x the gap g0" in rows["classical"] or "x the bias current" in rows["classical"]  # linear limits


def test_titles_links_exports_and_footer(small_run):
    out, page, _ = small_run
    assert "Control: classical (rate)" in page
    assert "plus a stated model of the rest" in page
    for name in ("K_classical.json", "K_HINF1.json", "controller.json", "robustness_0.nc", "certified_0.json"):
        assert f'href="{name}"' in page and (out / name).is_file()
    footer = page[page.index("<footer>"):]
    assert "run time" in footer and "sawblade 0.1" in footer and "git commit" in footer
    assert "b(P, K) of each controller on a log axis" in page


def test_each_margin_says_which_plant_it_is_of(small_run):
    """A loop-shaping design's b(P, K) (the plant from commands to sensor outputs, in their units) is far below its
    own 1/gamma (the shaped design plant's): the control section gives both and says why they differ; the
    summary and the grid section say that b(P, K) is 0 where the loop is unstable and is not 1/gamma."""
    _, page, _ = small_run
    text = html.unescape(page)
    section = re.search(r'<h2 id="s\d+">Controllers for the robustness studies.*?(?=<h2)', text, flags=re.S).group(0)
    header = re.search(r"<tr>(<th>name</th>.*?)</tr>", section).group(1)
    assert "<th>b(W2 Pd W1, K_inf), shaped design plant</th>" in header
    row = re.findall(r"<td[^>]*>([^<]*)</td>", re.search(r'<tr><td class="text">HINF1</td>.*?</tr>', section).group(0))
    gamma, shaped = float(row[3]), float(row[5])
    assert shaped >= 1 / gamma * (1 - 1e-6) and float(row[4]) < shaped
    assert "does not by itself mean a fragile loop" in section
    assert re.search(r'<tr><td class="text">classical</td>(<td[^>]*>[^<]*</td>){4}<td class="text"></td>', section)
    assert "not a loop-shaping design's 1/gamma" in _summary(text)
    assert "(0 where the loop is unstable)" in text and "min b(P, K) (0: unstable)" in text
    assert "closed / open loop [dB] unless stated" in _summary(text)


def test_stage_headers_and_each_warning_once(small_run):
    _, _, err = small_run
    err = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", err).replace("\r", "\n")  # progress bars redraw with \r and escapes
    headers = re.findall(r"^\[(\d+)/(\d+)\] small_rig: (.*)$", err, flags=re.M)
    assert [int(k) for k, _, _ in headers] == list(range(1, len(headers) + 1))
    assert {int(n) for _, n, _ in headers} == {len(headers)}
    titles = [t for _, _, t in headers]
    assert titles[0] == "model and modes" and titles[-1] == "report"
    assert "Largest stable speed" in titles and "Speed robustness: certified stability" in titles
    assert "control: classical" in titles
    said = [line for line in err.splitlines() if line.startswith("warning:")]
    assert said and len(said) == len(set(said))


def test_time_response_captions_name_the_responses_beyond_the_limits(small_run):
    """The sinusoid and random figures' captions name what the limits table marks BEYOND; the impulse
    caption gives the impulse's size and unit and says where the limits are judged."""
    out, page, _ = small_run
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", page)
    beyond = [c for c in captions if "red !: beyond the linear model" in c]
    assert beyond and all("peaks at" in c and " x the " in c for c in beyond)
    assert "BEYOND" in page
    impulse = [c for c in captions if c.startswith("Impulse response from actuator 0")]
    assert impulse and all("1 A s of its command" in c and "judged on the disturbance responses" in c
                           for c in impulse)
    # the study does not know the unit of the sensor's output: "2000 per m" named no unit
    assert all("gain 2000 output units per m)" in c for c in impulse)


def test_a_controller_that_barely_acts_is_flagged(tmp_path):
    """The starting narrow study with a sensor gain of 1 per metre: its loop-shaping weights, sized for a
    2000 V/m probe, give a stable controller with b(P, K) near 1 that moves no peak (by about 1e-10 dB);
    the report says so in its section and in the summary's flags."""
    import contextlib
    import io

    from sawblade.cli import main
    from sawblade.studies.templates import template

    data = tomllib.loads(template("narrow"))
    data["sensor"][0].pop("gain")
    data["discretisation"]["terms"] = 12
    data["analysis"] = {"modes": 4, "mode_shapes": 0, "error_estimate": False}
    (tmp_path / "idle.toml").write_text(_toml(data))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), warnings.catch_warnings():
        assert main(["run", str(tmp_path / "idle.toml"), "--out", str(tmp_path / "out")]) == 0, err.getvalue()
    page = (tmp_path / "out" / "report.html").read_text()
    assert "barely acts on the blade" in _summary(page)
    assert re.search(r"Warning: The loop changes no resonant peak of the deflection by as much as 0.1 dB "
                     r"\(at most [0-9.e-]+ dB\)", page)
    assert "warning: the loop changes no resonant peak" in err.getvalue()
    # its b(P, K) near 1 is of the plant in its units: the section says so beside the shaped plant's margin
    text = html.unescape(page)
    assert "b(W2 Pd W1, K_inf) of the shaped design plant</td>" in text
    assert "nor a large one a robust loop" in text and "at least 1/gamma = " in text


def test_a_report_without_the_error_estimate_says_convergence_is_unchecked(tmp_path):
    """With analysis.error_estimate = false and nothing else needing the band, the report says no band is
    known (in its summary and its model section) instead of saying nothing about convergence."""
    import contextlib
    import io

    from sawblade.cli import main
    from sawblade.studies.templates import template

    data = tomllib.loads(template("wide"))
    data["discretisation"]["terms"] = [6, 3]
    data["analysis"] = {"modes": 3, "mode_shapes": 0, "error_estimate": False}
    (tmp_path / "wide.toml").write_text(_toml(data))
    with contextlib.redirect_stderr(io.StringIO()), warnings.catch_warnings():
        assert main(["run", str(tmp_path / "wide.toml"), "--out", str(tmp_path / "out")]) == 0
    page = (tmp_path / "out" / "report.html").read_text()
    said = "not checked for convergence in the number of terms (analysis.error_estimate = false)"
    assert said in _summary(page) and page.count(said) == 2 and "converged up to" not in page


def test_no_certified_stable_range_reads_stable_nowhere():
    """Before, "speed (eta = 0): none (certified)" read as "no certificate", not "certified unstable throughout"."""
    from sawblade.studies.certified import stable_ranges_text

    assert stable_ranges_text([]) == "stable nowhere"
    assert stable_ranges_text([(0.0, 33.4527), (40.0, 60.0)]) == "0 to 33.4527, 40 to 60"
