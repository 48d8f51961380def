"""Bad input, fourth round (beside tests/test_bad_input.py and its other rounds): each case ends with exit status 2,
one line naming the key, option or file with the value and the allowed range, and nothing written."""

import json
import re

import pytest

import test_bad_input as bad
from test_bad_input import BASE, ROOT, case

#: a sweep over the number of terms in BASE's study file
TERMS_SWEEP = "\n[[analysis.sweep]]\nover = 'discretisation.terms'\nstart = {start}\nstop = 12\ncount = 3\n"

CASES = [
    # -- a sweep over the terms from fewer terms than the modes it tracks: before, the tracking failed with a
    # traceback (IndexError: index 4 is out of bounds for axis 0 with size 4), the run after its first sections
    case("sweep-over-terms-fewer-than-the-modes", ["sweep", "{study}", "--over", "discretisation.terms=4:12:3"],
         ["sweep over discretisation.terms = 4:12", "the model of 4 terms has 4 modes", "fewer than the 6",
          "allowed: at most 4 modes"]),
    case("run-sweep-over-terms-fewer-than-the-modes", ["run", "{study}", "--out", "{tmp}/report"],
         ["study.toml: analysis.sweep[0] (start = 4, stop = 12): the model of 4 terms has 4 modes",
          "fewer than the 6"], extra=TERMS_SWEEP.format(start=4)),
    # -- terms whose refined model (an error estimate's, a convergence table's reference) is beyond the bound of
    # 400: before, refused naming that model's terms (discretisation.terms = 600 for --terms 1:400; 451 for a
    # file's terms = 300), numbers no one gave, and run failed only after its first sections
    case("converge-terms-beyond-the-reference-bound", ["converge", "{study}", "--terms", "4:300"],
         ["--terms '4:300': B = 300", "allowed range is [1, 267]", "1.5 B terms"]),
    case("converge-table-terms-beyond-the-reference-bound", ["modes", "{study}"],
         ["analysis.converge.terms[1] = 300", "allowed range is [1, 267]"],
         extra="\n[analysis.converge]\nterms = [4, 300]\n"),
    case("modes-error-estimate-terms-beyond-the-refined-bound", ["modes", "{study}", "--error-estimate"],
         ["discretisation.terms = 300", "refined everywhere for the error estimate", "at most 400"],
         replace=[("terms = 12", "terms = 300")]),
    # -- ramps longer than a study file's [ramp] may be (1e4 s): before, --ramp and --hold took any length, and
    # 1e300 s was refused as 1.45e+305 time steps, naming neither option
    case("simulate-ramp-beyond-the-longest", ["simulate", "{study}", "--ramp", "speed=0:10:1e300"],
         ["--ramp 'speed=0:10:1e300': ramp duration = 1e+300 s", "allowed range is (0, 10000] s"]),
    case("simulate-hold-beyond-the-longest", ["simulate", "{study}", "--ramp", "speed=0:10:1", "--hold", "1e300"],
         ["--hold = 1e+300 s", "allowed range is [0, 10000] s"]),
    # -- an interval the study refuses: before, named the file's key alone, not the option that gave it
    case("certify-interval-beyond-the-range", ["analyse", "{study}", "--certify", "speed=0:1e300"],
         ["--certify speed=0:1e300: ", "operation.speed = 1e+300 m/s", "[0, 100000] m/s"]),
    # -- NetCDF results under a name of another kind: before, sweep --out x.png wrote NetCDF as x.png
    case("sweep-out-named-as-a-figure", ["sweep", "{study}", "--over", "speed=0:10:3", "--out", "{out}/x.png"],
         ["--out", "x.png': the results are NetCDF, but the name ends '.png'", "give a name ending .nc"]),
    # -- one parameter certified twice: before, both intervals were certified, one after the other
    case("certify-the-same-parameter-twice", ["analyse", "{study}", "--certify", "speed=0:10", "--certify",
                                              "speed=5:15"],
         ["--certify speed=0:10: speed is certified by another --certify too"]),
    # -- sample rates: before, any positive rate (1e-300 Hz) and any sample time (1e308 s) were taken, and a
    # K.json whose dt was not the period of the sample rate its settings record was run at its dt
    case("controller-sample-rate-below-the-slowest", ["design", "{study}"],
         ["controller.sample_rate = 1e-300", "[1e-06, 1e+09] Hz"],
         replace=[("gain = 1.0", "gain = 1.0\nsample_rate = 1e-300")]),
    case("controller-file-dt-beyond-the-slowest", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: discrete.dt = 1e+308 s: allowed range is [1e-09, 1e+06] s"],
         K=dict(bad.GOOD_K, discrete=dict(bad.GOOD_KD, dt=1e308))),
    case("controller-file-dt-not-the-sample-rate", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: discrete.dt = 0.001 s, but settings.sample_rate = 500 Hz (a period of 0.002 s)"],
         K=dict(bad.GOOD_K, settings={"sample_rate": 500.0}, discrete=bad.GOOD_KD)),
    case("controller-file-sample-rate-not-a-number", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: settings.sample_rate = 'fast': expected a positive number of Hz"],
         K=dict(bad.GOOD_K, settings={"sample_rate": "fast"}, discrete=bad.GOOD_KD)),
    # -- a limit's tolerance below rounding: before, taken by the file and refused mid-run as "tolerance = 1e-300",
    # naming no key, after the report's first sections
    case("limit-tolerance-below-rounding", ["run", "{study}", "--out", "{tmp}/report"],
         ["study.toml: robustness.limit[0].tolerance = 1e-300: allowed range is [1e-15, 0.1]"],
         extra="\n[[robustness.limit]]\ntitle = 'x'\nover = 'speed'\nupper = '60 m/s'\ntolerance = 1e-300\n"),
    case("run-terms-beyond-the-refined-bound", ["run", "{study}", "--out", "{tmp}/report"],
         ["study.toml: discretisation.terms = 300", "refined everywhere for the error estimate", "at most 400"],
         replace=[("terms = 12", "terms = 300")]),
]


@pytest.mark.parametrize("broken", CASES)
def test_round4_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken):
    bad.test_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken)


def test_sweep_over_terms_solves_whole_numbers_of_terms_between_its_points(capsys):
    """The tracking solves between two points where a step is ambiguous: over the terms, at a whole number of
    them. Before, 6:30:3 was refused at 7.5 terms (``discretisation.terms = 7.5: must be an integer``), a value
    between 6 and 18 that no one gave."""
    from sawblade.cli import main

    status = main(["sweep", str(ROOT / "examples" / "narrow_rig.toml"), "--over", "discretisation.terms=6:30:3",
                   "--json"])
    out, err = capsys.readouterr()
    assert status == 0, err
    payload = json.loads(out)
    assert payload["values"] == [6.0, 18.0, 30.0]
    assert len(payload["frequencies_rad_s"][0]) == 6


@pytest.mark.parametrize("duration, hold, expect", [
    (1e300, 0.0, "ramp duration = 1e+300 s: allowed range is (0, 10000] s"),
    (1.0, 2e4, "ramp hold = 20000 s: allowed range is [0, 10000] s")])
def test_speed_ramp_longer_than_the_longest_refused(duration, hold, expect):
    """The library's ramp holds the bound a study file's [ramp] has (before, only the file's parser did)."""
    import sawblade as sb
    from sawblade.errors import StudyError

    with pytest.raises(StudyError, match=re.escape(expect)):
        sb.SpeedRamp(0.0, 10.0, duration, hold)


@pytest.mark.parametrize("parameter, fixed", [("xi", {}), ("eta", {"speed": 0.0})])
def test_certifying_a_parameter_that_moves_no_pole_is_refused(parameter, fixed):
    """The library's certificate, as analyse --certify: over xi without an in-line follower load, or eta at rest,
    the loop's state matrix is the same at every value, and "certified stable on [0, 1]" said nothing of it
    (before, it was returned as a certificate)."""
    import sawblade as sb
    from sawblade.errors import StudyError

    model = sb.load_study(ROOT / "examples" / "narrow_rig.toml").model(terms=6)
    with pytest.raises(StudyError, match=f"{parameter}: does not enter the open loop's state matrix here"):
        sb.certify_stability(model, None, parameter, (0.0, 1.0), **fixed)
    assert sb.certify_stability(model, None, "speed", (0.0, 10.0)).stable   # one that acts is certified


def test_discretise_refuses_a_sample_rate_beyond_the_study_range():
    import control as ct

    import sawblade as sb
    from sawblade.errors import StudyError

    K = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(StudyError, match=re.escape("sample_rate = 1e-300 Hz: allowed range is [1e-06, 1e+09] Hz")):
        sb.discretise(K, 1e-300)
    assert sb.discretise(K, 1e3).dt == pytest.approx(1e-3)
