"""Bad input, third round (beside tests/test_bad_input.py and tests/test_bad_input_more.py): each case ends with
exit status 2, one line naming the key or file with the value and the allowed range, and nothing written."""

import json
import math

import pytest

import test_bad_input as bad
from test_bad_input import BASE, PLATE, case

ACTUATOR = '[[actuator]]\nat = 0.3'
SENSOR = '[[sensor]]\nat = 0.3'
#: BASE's [controller] as a schedule on [0, 10] m/s, and a [ramp] through it
SCHEDULED = [('[controller]\nkind = "rate"\ngain = 1.0',
              '[[controller]]\nname = "S"\nkind = "scheduled"\nat = [0.0, 10.0]\ndesign = "lqg"\nmodes = 2')]

CASES = [
    # -- saturation limits and sensor ranges: before, 1e300 N or 1e-300 A accepted (0 and negatives refused without
    # the range); now each within its physical range, or inf (none)
    *[case(f"actuator-{key}-{value}", ["modes", "{study}"], [f"actuator[0].{key} = {shown}", allowed, "or inf: none"],
           replace=[(ACTUATOR, f"{ACTUATOR}\n{key} = {value}")])
      for key, value, shown, allowed in (("force_limit", "1e300", "1e+300", "[1e-12, 1e+12]"),
                                         ("force_limit", "1e-300", "1e-300", "[1e-12, 1e+12]"),
                                         ("force_limit", "0", "0", "[1e-12, 1e+12]"),
                                         ("force_limit", "-5.0", "-5", "[1e-12, 1e+12]"),
                                         ("force_limit", "'1e30 kN'", "1e+33", "[1e-12, 1e+12]"),
                                         ("current_limit", "1e300", "1e+300", "[1e-12, 1e+06]"),
                                         ("current_limit", "-inf", "-inf", "[1e-12, 1e+06]"),
                                         ("current_limit", "nan", "nan", "[1e-12, 1e+06]"),
                                         ("current_limit", "1e7", "1e+07", "[1e-12, 1e+06]"))],
    *[case(f"sensor-range-{measures}-{value}", ["modes", "{study}"], [f"sensor[0].range = {shown}", allowed],
           replace=[(SENSOR, f"{SENSOR}\nmeasures = '{measures}'\nrange = {value}")])
      for measures, value, shown, allowed in (("position", "1e300", "1e+300", "[1e-12, 100000]"),
                                              ("position", "'1e-20 m'", "1e-20", "[1e-12, 100000]"),
                                              ("velocity", "1e6", "1e+06", "[1e-12, 100000]"),
                                              ("velocity", "0.0", "0", "[1e-12, 100000]"))],
    # -- a speed-scheduled controller through a ramp beyond its grid: before, its end designs held there without a
    # word (the study's [ramp] did not even use the schedule: it held the design at the operating speed fixed)
    case("ramp-beyond-the-schedule-grid", ["modes", "{study}"],
         ["ramp.speed = '0:30:1'", "speeds 0 to 30 m/s", "[[controller]] 'S' (0 to 10 m/s)", "within [0, 10] m/s"],
         replace=SCHEDULED, extra="\n[ramp]\nspeed = '0:30:1'\ncontrollers = ['S']\n"),
    case("ramp-down-below-the-schedule-grid", ["modes", "{study}"],
         ["ramp.speed = '12 m/s:8 m/s:1 s'", "speeds 8 to 12 m/s", "(0 to 10 m/s)"],
         replace=SCHEDULED, extra="\n[ramp]\nspeed = '12 m/s:8 m/s:1 s'\ncontrollers = ['S']\n"),
    case("simulate-ramp-beyond-the-K-schedule", ["simulate", "{study}", "--controller", "{K}", "--ramp",
                                                 "speed=0:30:0.1"],
         ["--ramp speed=0:30:0.1", "speeds 0 to 30 m/s", "K.json (0 to 10 m/s)", "within [0, 10] m/s"],
         K=bad._scheduled()),
]


@pytest.mark.parametrize("broken", CASES)
def test_round3_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken):
    bad.test_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken)


def test_limits_of_inf_are_none(tmp_path):
    """``force_limit = inf`` (TOML's infinity, the documented default 'none', as ``"inf"`` is): before, refused as
    not finite."""
    from sawblade.study import load_study

    text = bad._replace(BASE, [(ACTUATOR, f"{ACTUATOR}\nforce_limit = inf\ncurrent_limit = inf"),
                               (SENSOR, f"{SENSOR}\nrange = inf")])
    (tmp_path / "s.toml").write_text(text)
    study = load_study(tmp_path / "s.toml")
    assert study.actuators[0].force_limit == math.inf == study.actuators[0].current_limit == study.sensors[0].range


def test_simulate_ramp_refuses_a_schedule_beyond_its_grid(tmp_path):
    """The library's own route (:func:`sawblade.simulate_ramp` with a ScheduledController) refuses it too."""
    from sawblade.closedloop.ramp import simulate_ramp
    from sawblade.control.discrete import load_json
    from sawblade.errors import StudyError
    from sawblade.study import load_study

    names = bad._write_inputs(tmp_path, {"K": bad._scheduled()})
    schedule = load_json(names["{K}"])["scheduled"]
    with pytest.raises(StudyError, match=r"ramp 0 -> 30 m/s in 0.1 s: its speeds 0 to 30 m/s leave the grid .* "
                                         r"\(0 to 10 m/s\)"):
        simulate_ramp(load_study(names["{study}"]), "speed=0:30:0.1", schedule)


def test_study_ramp_interpolates_a_scheduled_controller(capsys, tmp_path):
    """A [[controller]] of kind = "scheduled" named in [ramp]: before, the design at the operating speed held fixed
    through the ramp (the saved history's loop 'closed'); now the schedule on the instantaneous speed."""
    import xarray as xr

    from sawblade.cli import main

    text = bad._replace(BASE, SCHEDULED + [("terms = 12", "terms = 6"), ("speed = 20.0", "speed = 5.0")])
    text += ("\n[analysis]\nerror_estimate = false\nmode_shapes = 0\n"
             "\n[ramp]\nspeed = '0:10:0.1'\ncontrollers = ['S']\nmodes = 4\n")
    (tmp_path / "s.toml").write_text(text)
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--json"]) == 0, \
        capsys.readouterr().err
    json.loads(capsys.readouterr().out)
    with xr.open_dataset(tmp_path / "out" / "startup_S.nc") as ds:
        assert ds.attrs["loop"] == "scheduled"
    assert "S interpolated on the instantaneous speed" in (tmp_path / "out" / "report.html").read_text()


CASES_PARSE = [
    # -- values between a sweep's ends and grids that drop a value: before, accepted as read --------------------
    # a sweep over the terms whose steps are fractional: before, accepted, and the run failed at its sweep
    # (discretisation.terms = 7.5) after its first sections, the folder's report replaced by the not-finished page
    case("analysis-sweep-fractional-terms", ["modes", "{study}"],
         ["analysis.sweep[0] = 6:9:3", "discretisation.terms takes whole numbers", "[1, 400]"],
         extra="\n[[analysis.sweep]]\nover = 'discretisation.terms'\nstart = 6\nstop = 9\ncount = 3\n"),
    # '0:10:1' kept 0 alone: the stop, 10, dropped without a word
    case("grid-axis-count-one-drops-stop", ["modes", "{study}"],
         ["robustness.grid[0].over.speed = '0:10:1'", "drops STOP = 10", "COUNT in [2, 20001]"],
         extra="\n[robustness]\n[[robustness.grid]]\nover = { speed = '0:10:1' }\n"),
    case("synthesis-values-count-one-drops-stop", ["modes", "{study}"],
         ["robustness.synthesis[0].values = '1:5:1'", "drops STOP = 5"],
         extra="\n[robustness]\n[[robustness.synthesis]]\ncontroller = 'rate'\nover = 'speed'\nvalues = '1:5:1'\n"),
    # a decay rate of 1e300 1/s no loop has: before, accepted and every loop reported unstable at every value
    case("limit-margin-beyond-range", ["modes", "{study}"], ["robustness.limit[0].margin = 1e+300", "[0, 1e+10] 1/s"],
         extra="\n[robustness]\n[[robustness.limit]]\nover = 'speed'\nupper = 10\nmargin = 1e300\n"),
]


@pytest.mark.parametrize("broken", CASES_PARSE)
def test_round3_values_refused_as_read(capsys, tmp_path, broken):
    bad.test_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken)


@pytest.mark.parametrize("change, expect", [
    ("terms = 2", "discretisation.terms = 2: the piecewise polynomial basis with 2 elements needs at least 4 terms"),
    ("terms = 12\n[[analysis.sweep]]\nover = 'discretisation.terms'\nstart = 2\nstop = 6\ncount = 5",
     "analysis.sweep[0] (start = 2, stop = 6): discretisation.terms = 2: the piecewise polynomial basis")])
def test_run_refuses_a_model_its_file_cannot_make_before_the_folder_is_touched(capsys, tmp_path, change, expect):
    """Too few terms for the element ends of the file's point loads: before, ``run`` put its not-finished page in
    place of the folder's report, then failed (the earlier report lost); now refused with the folder untouched."""
    from sawblade.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("<p>an earlier report, generated by sawblade.</p>")
    (tmp_path / "s.toml").write_text(bad._replace(BASE, [("terms = 12", change)]))
    status = main(["run", str(tmp_path / "s.toml"), "--out", str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and expect in lines[0], lines
    assert (out / "report.html").read_text() == "<p>an earlier report, generated by sawblade.</p>" and sorted(p.name for p in out.iterdir()) == [
        "report.html"]


CASES_K = [
    # -- K.json: before, a schedule's own checks named no file, a negative grid speed was accepted, and a sample
    # time of 1e-300 s (a rate of 1e300 Hz, which no study file may ask for) too
    *[case(f"K-schedule-at-{what}", ["analyse", "{study}", "--controller", "{K}"],
           ["K.json: schedule.at = ", shown, "strictly increasing speeds in [0, 100000] m/s"], K=bad._scheduled(at=at))
      for what, at, shown in (("one-speed", [0.0], "[0.0]"), ("negative", [-10.0, 0.0], "[-10.0, 0.0]"),
                              ("beyond-range", [0.0, 1e50], "1e+50"), ("decreasing", [10.0, 0.0], "[10.0, 0.0]"))],
    case("K-schedule-gains-of-another-size", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule: gains of (1, 1, 1)", "do not fit 2 speeds"], K=bad._scheduled(F=[[[0.5]]])),
    case("K-discrete-dt-below-a-nanosecond", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: discrete.dt = 1e-300 s", "allowed range is [1e-09, 1e+06] s"], K=dict(bad.GOOD_K, discrete=dict(bad.GOOD_KD, dt=1e-300))),
]


CASES_K += [
    # design --out over a file that is not a controller file (a user's notes): before, replaced without a word
    *[case(f"design-out-replaces-{what}", ["design", "{study}", "--out", "{tmp}/" + name],
           ["--out", name, "exists and is not a controller file (K.json"], files={name: text})
      for what, name, text in (("json-notes", "notes.json", '{"my": "notes"}'), ("text", "notes.txt", "my notes"))],
    case("design-header-replaces-a-c-file", ["design", "{study}", "--header", "{tmp}/main.h"],
         ["--header", "main.h", "exists and is not a C header written by sawblade"], files={"main.h": "int main();\n"},
         replace=[("gain = 1.0", "gain = 1.0\nsample_rate = 1000.0")]),
]


@pytest.mark.parametrize("broken", CASES_K)
def test_round3_controller_files(capsys, tmp_path, broken):
    bad.test_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken)


@pytest.mark.parametrize("listed, other, expect", [
    # before: "c.toml: a [campaign] file lists studies ...; use 'sawblade run' on it", said to 'sawblade run' itself
    ("'c.toml'", None, "campaign.studies[0] = 'c.toml': is a campaign file (this one), not a study"),
    ("'inner.toml'", "[campaign]\nstudies = ['a.toml']\n", "campaign.studies[0] = 'inner.toml': is a campaign file,"),
    # before: "two studies share a file name", naming neither
    ("'a.toml', 'sub/a.toml'", None, "campaign.studies[1] = 'sub/a.toml': campaign.studies[0] = 'a.toml' has the same "
                                     "file name")])
def test_campaign_listing_itself_a_campaign_or_one_name_twice(capsys, tmp_path, listed, other, expect):
    from sawblade.cli import main

    (tmp_path / "a.toml").write_text(BASE)
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.toml").write_text(BASE)
    if other:
        (tmp_path / "inner.toml").write_text(other)
    (tmp_path / "c.toml").write_text(f"[campaign]\nstudies = [{listed}]\n")
    status = main(["run", str(tmp_path / "c.toml"), "--out", str(tmp_path / "out")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and f"c.toml: {expect}" in lines[0], lines
    assert not (tmp_path / "out").exists()


CASES_TABLES = [
    # a profile point beyond the width: before, refused as 'not self-equilibrated' (the part beyond the width
    # dropped), naming neither the point nor the width
    case("stress-profile-beyond-the-width", ["modes", "{study}"], ["stress.profile[1][0] = 5", "[0, 0.25]"],
         text=PLATE, extra="\n[stress]\nprofile = [[0.0, 1.0], [5.0, -1.0]]\n"),
    # an end 1e-7 of the span short of it: before, 'end[0].at = 0.8: an end is at ... the span (0.8 m)'
    case("end-just-short-of-the-span", ["modes", "{study}"], ["end[0].at = 0.7999999", "(0.8 m, to 1e-9 of it)"],
         extra="\n[[end]]\nat = '79.99999 cm'\nmodel = 'clamped'\n"),
]


CASES_TABLES += [
    # a controller's name with a line break: before, accepted, and every message listing the names (ramp.controllers,
    # robustness.controllers) ran over two lines; a name of 5000 characters likewise spelled out in full
    *[case(f"controller-name-{what}", ["modes", "{study}"], ["controller[0].name = ", shown,
                                                             "expected a name of 1 to 64 printable characters"],
           replace=[('[controller]\nkind = "rate"', f'[[controller]]\nname = "{name}"\nkind = "rate"')],
           extra="\n[ramp]\nspeed = '0:10:1'\ncontrollers = ['x']\n")
      for what, name, shown in (("line-break", "a\\nb", "'a\\nb'"), ("long", "n" * 5000, "(5002 characters)"))],
    # a value quoted as written with a line break in it (an option): before, the message ran over two lines
    case("over-with-a-line-break", ["sweep", "{study}", "--over", "spe\ned=0:1:3"],
         ["--over spe\\ned=0:1:3: unknown parameter 'spe\\ned'"]),
]


@pytest.mark.parametrize("broken", CASES_TABLES)
def test_round3_tables(capsys, tmp_path, broken):
    bad.test_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken)


@pytest.mark.parametrize("written, hz", [("'6283.185307 rad/s'", 1000.0), ("'60 rpm'", 1.0), ("'360 deg/s'", 1.0)])
def test_a_frequency_in_hz_given_as_an_angle_per_time(tmp_path, written, hz):
    """A key in Hz given in rad/s (or rpm, deg/s): before, taken as that many Hz (pint's radian is dimensionless),
    a sample rate 2 pi times too high without a word; now divided by 2 pi radians per cycle (the converse of
    '1 kHz' for a key in rad/s)."""
    from sawblade.study import load_study
    from sawblade.study.controllers import controller_settings

    text = bad._replace(BASE, [("gain = 1.0", f"gain = 1.0\nsample_rate = {written}")])
    text += f"\n[analysis.frequency_response]\nlowest_hz = {written}\nhighest_hz = 1e4\n"
    (tmp_path / "s.toml").write_text(text)
    study = load_study(tmp_path / "s.toml")
    assert controller_settings(study.controllers[0], study.source)["sample_rate"] == pytest.approx(hz, rel=1e-9)
    assert study.analysis.frequency_response.lowest_hz == pytest.approx(hz, rel=1e-9)


@pytest.mark.parametrize("what", ["study", "K.json"])
def test_a_named_pipe_without_a_writer_is_read_as_empty(tmp_path, what):
    """A study file, or a controller file read by the library, that is a named pipe no one writes to: before, the
    reader waited for a writer for ever; now it reads as empty and is refused in one line."""
    import os
    import subprocess
    import sys

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    code = ("import sys\nfrom sawblade.cli import main\nsys.exit(main(sys.argv[1:]))\n" if what == "study" else
            "import sys\nfrom sawblade.control.discrete import load_json\nfrom sawblade.errors import StudyError\n"
            "try:\n    load_json(sys.argv[2])\nexcept StudyError as error:\n    sys.exit(f'sawblade: error: {error}')\n")
    done = subprocess.run([sys.executable, "-c", code, "modes", str(fifo)], capture_output=True, text=True,
                          timeout=120, cwd=bad.ROOT)
    lines = done.stderr.strip().splitlines()
    assert done.returncode in (1, 2) and len(lines) == 1 and str(fifo) in lines[0], done.stderr


def test_run_into_a_folder_whose_report_is_not_sawblades(capsys, tmp_path):
    """run --out DIR where DIR holds a report.html of the user's: before, replaced by the run's (first by its
    not-finished page); now refused, the file untouched."""
    from sawblade.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("<html>my own report</html>")
    (tmp_path / "s.toml").write_text(BASE)
    status = main(["run", str(tmp_path / "s.toml"), "--out", str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and "report.html" in lines[0], lines
    assert "exists and is not a report sawblade wrote" in lines[0]
    assert (out / "report.html").read_text() == "<html>my own report</html>"


def test_negative_blas_threads_refused(monkeypatch):
    """SAWBLADE_BLAS_THREADS = -1: before, the limit lifted as 0 lifts it, without a word; now refused."""
    from sawblade.bounds import limit_blas_threads
    from sawblade.errors import StudyError

    monkeypatch.setenv("SAWBLADE_BLAS_THREADS", "-1")
    with pytest.raises(StudyError, match=r"SAWBLADE_BLAS_THREADS = '-1': expected an integer, at least 0"):
        limit_blas_threads()


@pytest.mark.parametrize("command", [["analyse", "{study}"], ["simulate", "{study}", "--ramp", "speed=0:1:0.01"]])
def test_controller_that_is_a_named_pipe(capsys, tmp_path, command):
    """--controller PIPE: before, 'no such file' (it is there); now named for what it is."""
    import os

    from sawblade.cli import main

    names = bad._write_inputs(tmp_path, {})
    os.mkfifo(tmp_path / "K.pipe")
    status = main([names.get(a, a) for a in command] + ["--controller", str(tmp_path / "K.pipe")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and "K.pipe': is not a regular file (a device, pipe or socket)" in lines[0]


def test_simulate_into_a_folder_holds_its_own_file_not_runs_report(capsys, tmp_path):
    """simulate --out DIR writes DIR/ramp.nc and DIR/ramp.png: before, a report.html of the user's there was
    refused (the check of run's folder) while a ramp.nc of the user's was replaced without a word; now ramp.nc
    replaces only NetCDF, and the report is left alone."""
    from sawblade.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("<html>my own report</html>")
    (out / "ramp.nc").write_text("my notes")
    (tmp_path / "s.toml").write_text(BASE)
    argv = ["simulate", str(tmp_path / "s.toml"), "--ramp", "speed=0:5:0.05", "--out", str(out)]
    status = main(argv)
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and "ramp.nc" in lines[0] and "is not a NetCDF file" in lines[0], lines
    assert (out / "ramp.nc").read_text() == "my notes"
    (out / "ramp.nc").unlink()
    assert main(argv) == 0
    assert (out / "report.html").read_text() == "<html>my own report</html>"
    assert {p.name for p in out.iterdir()} == {"report.html", "ramp.nc", "ramp.png"}


def test_a_stress_profile_point_beyond_the_width_names_its_unit():
    """Before: 'stress.profile[1][0] = 5: allowed range is [0, 0.25]', the point's unit unsaid (given as '5 m'
    or '500 cm', it is checked in metres)."""
    import tomllib

    import sawblade as sb
    from sawblade.errors import StudyError

    data = tomllib.loads(PLATE + "\n[stress]\nprofile = [[0.0, 1.0], ['500 cm', -1.0]]\n")
    with pytest.raises(StudyError, match=r"stress\.profile\[1\]\[0\] = 5 m: allowed range is \[0, 0\.25\] m$"):
        sb.parse_study(data)
