"""Bad input, completely: every broken study file, option, output path and data file
ends with exit status 2, one line on standard error naming the key or file with the
value and the allowed range, nothing on standard output and nothing written."""

import json
import re
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sawblade.cli import main
from sawblade.study import load_study

ROOT = Path(__file__).resolve().parents[1]

BASE = """
[blade]
model = "beam"
span = 0.8
width = "30 mm"
thickness = "0.9 mm"

[operation]
tension = 300.0
speed = 20.0
eta = 1.0

[discretisation]
terms = 12

[[load]]
kind = "damper"
value = 0.5
at = 0.5

[[actuator]]
at = 0.3

[[sensor]]
at = 0.3

[[disturbance]]
at = 0.45

[controller]
kind = "rate"
gain = 1.0
"""

PLATE = """
[blade]
model = "plate"
span = 0.8
width = 0.25
thickness = 1.5e-3

[operation]
tension = 3.0e4
speed = 10.0

[discretisation]
terms = [8, 4]
"""

#: a static controller u = -K y for the one sensor and one actuator of BASE
GOOD_K = {"A": [], "B": [], "C": [], "D": [[0.5]], "sign": "u = -K y"}
#: its discrete form (as ``sawblade design`` writes it with a sample rate)
GOOD_KD = {"A": [], "B": [], "C": [], "D": [[0.5]], "dt": 1e-3, "method": "tustin", "prewarp": None}
#: a speed schedule of one state for BASE's sensor and actuator (the form ``sawblade design`` writes)
SCHEDULE = {"on": "speed", "at": [0.0, 10.0], "design": "lqg", "plant": {"A": [[[-1.0]]], "B": [[1.0]], "C": [[1.0]]},
            "F": [[[0.5]], [[0.6]]], "L": [[[0.5]], [[0.6]]], "W1": None, "W2": None}


def _scheduled(**changes):
    """GOOD_K with SCHEDULE, ``changes`` made to the schedule (a value None removes the key)."""
    schedule = {k: v for k, v in dict(SCHEDULE, **changes).items() if v is not None or k in ("W1", "W2")}
    return dict(GOOD_K, kind="scheduled", schedule=schedule)


def _replace(text, pairs):
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new)
    return text


def _write_inputs(tmp_path, case):
    """The study file, K.json and other inputs of a case; returns the placeholders."""
    text = case.get("text", BASE)
    if not isinstance(text, bytes):
        text = _replace(text, case.get("replace", ())) + case.get("extra", "")
    study = tmp_path / "study.toml"
    if isinstance(text, bytes):
        study.write_bytes(text)
    else:
        study.write_text(text)
    controller = tmp_path / "K.json"
    content = case.get("K", GOOD_K)
    if isinstance(content, bytes):
        controller.write_bytes(content)
    elif isinstance(content, str):
        controller.write_text(content)
    else:
        controller.write_text(json.dumps(content))
    for name, data in case.get("files", {}).items():
        path = tmp_path / name
        path.write_bytes(data) if isinstance(data, bytes) else path.write_text(data)
    (tmp_path / "out").mkdir()
    return {"{study}": str(study), "{K}": str(controller), "{tmp}": str(tmp_path), "{out}": str(tmp_path / "out")}


def _snapshot(folder):
    return {p: p.stat().st_mtime_ns for p in Path(folder).rglob("*")}


def case(id, argv, expect, **kwargs):
    return pytest.param(dict(argv=argv, expect=expect, **kwargs), id=id)


BINARY = bytes(range(256)) * 8
DEEP = "\n[analysis]\nmodes = " + "[" * 5000 + "]" * 5000 + "\n"

CASES = [
    # -- output paths -------------------------------------------------------------------------------------------
    case("sweep-out-missing-folder", ["sweep", "{study}", "--over", "speed=0:10:3", "--out", "{out}/no/x.nc"],
         ["--out", "no such folder", "must exist"]),
    case("sweep-plot-missing-folder", ["sweep", "{study}", "--over", "speed=0:10:3", "--plot", "{out}/no/x.png"],
         ["--plot", "no such folder"]),
    case("sweep-out-is-a-folder", ["sweep", "{study}", "--over", "speed=0:10:3", "--out", "{out}"],
         ["--out", "is a folder"]),
    case("sweep-out-under-a-file", ["sweep", "{study}", "--over", "speed=0:10:3", "--out", "{study}/x.nc"],
         ["--out", "is a file, not a folder"]),
    case("converge-out-missing-folder", ["converge", "{study}", "--terms", "4:6", "--out", "{out}/no/c.nc"],
         ["--out", "no such folder"]),
    case("converge-plot-is-a-folder", ["converge", "{study}", "--terms", "4:6", "--plot", "{out}"],
         ["--plot", "is a folder"]),
    case("design-out-missing-folder", ["design", "{study}", "--out", "{out}/no/K.json"], ["--out", "no such folder"]),
    case("design-out-is-a-folder", ["design", "{study}", "--out", "{out}"], ["--out", "is a folder"]),
    case("run-out-is-a-file", ["run", "{study}", "--out", "{study}"], ["--out", "is a file", "expected a folder"]),
    case("run-out-missing-parent", ["run", "{study}", "--out", "{out}/no/report"], ["--out", "no such folder"]),
    case("analyse-out-missing-folder", ["analyse", "{study}", "--controller", "{K}", "--out", "{out}/no/a.nc"],
         ["--out", "no such folder"]),
    case("analyse-out-is-a-folder", ["analyse", "{study}", "--controller", "{K}", "--out", "{out}"],
         ["--out", "is a folder"]),
    case("plot-not-a-figure-format", ["sweep", "{study}", "--over", "speed=0:10:3", "--plot", "{K}"],
         ["--plot", ".json is not a figure format", "png"]),
    case("converge-plot-text-suffix", ["converge", "{study}", "--terms", "4:6", "--plot", "{out}/c.txt"],
         ["--plot", ".txt is not a figure format"]),
    case("out-is-a-device", ["sweep", "{study}", "--over", "speed=0:10:3", "--out", "/dev/null"],
         ["--out", "'/dev/null'", "not a regular file"]),
    case("header-is-a-device", ["design", "{study}", "--header", "/dev/null"], ["--header", "not a regular file"],
         replace=[("gain = 1.0", "gain = 1.0\nsample_rate = 1000.0")]),
    case("header-without-sample-rate", ["design", "{study}", "--out", "{out}/K.json", "--header", "{out}/K.h"],
         ["--header", "needs controller.sample_rate"]),
    case("header-empty", ["design", "{study}", "--header", ""], ["--header ''", "expected a file name"],
         replace=[("gain = 1.0", "gain = 1.0\nsample_rate = 1000.0")]),
    # 1e300 Hz exported a discrete A = I (the Tustin step T A_K below rounding), with exit 0
    case("sample-rate-beyond-a-gigahertz", ["design", "{study}", "--out", "{out}/K.json"],
         ["controller.sample_rate = 1e+300 Hz", "allowed range is [1e-06, 1e+09] Hz"],
         replace=[("gain = 1.0", "gain = 1.0\nsample_rate = 1e300")]),
    # weights, noises and gains far beyond any design: 1e300 ended in a Riccati failure or an overflow
    case("state-weight-1e300", ["design", "{study}", "--out", "{out}/K.json"],
         ["controller.state_weight = 1e+300", "[1e-100, 1e+100]"],
         replace=[('kind = "rate"', 'kind = "lqg"\nstate_weight = 1e300'), ("gain = 1.0", "")]),
    case("sensor-noise-1e-300", ["design", "{study}", "--out", "{out}/K.json"],
         ["controller.sensor_noise = 1e-300", "[1e-100, 1e+100]"],
         replace=[('kind = "rate"', 'kind = "lqg"\nsensor_noise = [1e-300]'), ("gain = 1.0", "")]),
    case("rate-gain-1e300", ["design", "{study}", "--out", "{out}/K.json"],
         ["controller.gain = 1e+300", "[1e-100, 1e+100]"], replace=[("gain = 1.0", "gain = 1e300")]),
    case("simulate-out-empty", ["simulate", "{study}", "--ramp", "speed=0:1:0.01", "--out", ""],
         ["--out ''", "expected a folder name"]),
    case("run-out-empty", ["run", "{study}", "--out", ""], ["--out ''", "expected a folder name"]),
    # -- controller files ---------------------------------------------------------------------------------------
    case("K-not-an-object", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "expected a JSON object"],
         K=[1, 2, 3]),
    case("K-binary", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "not a text file"], K=BINARY),
    case("K-empty", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "not valid JSON"], K=""),
    case("K-nan", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "NaN", "finite"],
         K='{"A": [], "B": [], "C": [], "D": [[NaN]]}'),
    case("K-infinity", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "Infinity", "finite"],
         K='{"A": [[-1.0]], "B": [[1.0]], "C": [[Infinity]], "D": [[0.0]]}'),
    case("K-inconsistent-sizes", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "B is 3 x 1", "2 x 1"],
         K={"A": [[-1, 0], [0, -2]], "B": [[1], [1], [1]], "C": [[1, 1]], "D": [[0]]}),
    case("K-ragged", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "A must be a matrix"],
         K={"A": [[-1, 0], [0]], "B": [[1], [1]], "C": [[1, 1]], "D": [[0]]}),
    case("K-text-entry", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "not a number"],
         K={"A": [["-1"]], "B": [[1]], "C": [[1]], "D": [[0]]}),
    case("K-missing-D", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "D missing"],
         K={"A": [[-1]], "B": [[1]], "C": [[1]]}),
    case("K-wrong-sign", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "sign", "u = -K y"],
         K=dict(GOOD_K, sign="u = +K y")),
    case("K-against-the-study", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "1 sensor", "1 actuator"],
         K={"A": [], "B": [], "C": [], "D": [[1.0], [2.0]]}),
    case("K-empty-B-with-states", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "B is 0 x 0", "1 x 1"],
         K={"A": [[-1.0]], "B": [], "C": [[1.0]], "D": [[0.0]]}),
    case("K-no-columns-C", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "C is 1 x 0", "1 x 1"],
         K={"A": [[-1.0]], "B": [[1.0]], "C": [[]], "D": [[0.0]]}),
    case("K-entry-overflows", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "B has an entry 1e+308",
                                                                              "at most 1e+100"],
         K={"A": [[-1.0]], "B": [[1e308]], "C": [[1.0]], "D": [[0.0]]}),
    case("K-entry-huge-integer", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "D has an entry", "1e+100"],
         K='{"A": [], "B": [], "C": [], "D": [[' + "9" * 400 + "]]}"),
    case("K-key-twice", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "'D' given twice"],
         K='{"A": [], "B": [], "C": [], "D": [[0.5]], "D": [[5.0]]}'),
    case("K-kind-a-number", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "kind = 3", "a string"],
         K=dict(GOOD_K, kind=3)),
    case("K-dt-boolean", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "discrete.dt = True", "seconds"],
         K=dict(GOOD_K, discrete=dict(GOOD_KD, dt=True))),
    case("K-dt-text", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "discrete.dt = '1e-3'"],
         K=dict(GOOD_K, discrete=dict(GOOD_KD, dt="1e-3"))),
    case("K-discrete-unknown-key", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json", "discrete: unknown key 'rate'"], K=dict(GOOD_K, discrete=dict(GOOD_KD, rate=1e3))),
    case("K-discrete-method", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json", "discrete.method = 'euler'", "'tustin', 'zoh'"],
         K=dict(GOOD_K, discrete=dict(GOOD_KD, method="euler"))),
    # a schedule is read as strictly as the matrices beside it: before, an entry of 1e308 ended in a traceback
    # (ValueError: array must not contain infs or NaNs), and text, true, unknown keys or another rule were read
    case("K-schedule-entry-overflows", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.F", "an entry 1e+308", "at most 1e+100"], K=_scheduled(F=[[[0.5]], [[1e308]]])),
    case("K-schedule-plant-entry-overflows", ["simulate", "{study}", "--controller", "{K}", "--ramp", "speed=0:1:1"],
         ["K.json: schedule.plant.A", "at most 1e+100"], K=_scheduled(plant=dict(SCHEDULE["plant"], A=[[[1e300]]]))),
    case("K-schedule-text-entry", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.L", "array of numbers"], K=_scheduled(L=[[["0.5"]], [[0.6]]])),
    case("K-schedule-boolean-entry", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.plant.B", "array of numbers"], K=_scheduled(plant=dict(SCHEDULE["plant"], B=[[True]]))),
    case("K-schedule-unknown-key", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule: unknown key 'gain'", "allowed: on, at"], K=_scheduled(gain=2.0)),
    case("K-schedule-plant-unknown-key", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.plant: unknown key 'D'"], K=_scheduled(plant=dict(SCHEDULE["plant"], D=[[0.0]]))),
    case("K-schedule-another-rule", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.rule = 'nearest'", "the rule sawblade writes"], K=_scheduled(rule="nearest")),
    case("K-schedule-design-a-number", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.design = 3", "a string"], K=_scheduled(design=3)),
    case("K-schedule-discrete-method", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.discrete.method = 'euler'", "'tustin', 'zoh'"],
         K=_scheduled(discrete={"A": [[], []], "B": [[], []], "C": [[], []], "D": [[[0.5]], [[0.6]]], "at": [0.0, 10.0],
                                "dt": 1e-3, "method": "euler"})),
    case("K-schedule-discrete-other-speeds", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: schedule.discrete", "the schedule's own"],
         K=_scheduled(discrete={"A": [[], []], "B": [[], []], "C": [[], []], "D": [[[0.5]], [[0.6]]], "at": [0.0, 20.0],
                                "dt": 1e-3, "method": "tustin"})),
    case("K-is-a-folder", ["analyse", "{study}", "--controller", "{out}"], ["--controller", "is a folder"]),
    case("K-missing", ["analyse", "{study}", "--controller", "{tmp}/none.json"], ["--controller", "no such file"]),
    # -- sizes --------------------------------------------------------------------------------------------------
    case("modes-too-many", ["modes", "{study}", "--modes", "100000000"], ["--modes", "[1, 1000]"]),
    case("modes-negative", ["modes", "{study}", "--modes", "-3"], ["--modes", ">= 1"]),
    case("sweep-count-huge", ["sweep", "{study}", "--over", "speed=0:10:1000000000"], ["--over", "COUNT", "20001"]),
    case("converge-terms-huge", ["converge", "{study}", "--terms", "2:100000"], ["--terms", "[1, 267]"]),
    case("terms-huge", ["modes", "{study}"], ["discretisation.terms", "100000000", "[1, 400]"],
         replace=[("terms = 12", "terms = 100000000")]),
    case("plate-terms-huge", ["modes", "{study}"], ["discretisation.terms", "2500"], text=PLATE,
         replace=[("terms = [8, 4]", "terms = [400, 400]")]),
    # the basis along the band needs 2 terms here: the message named 'terms = 1', not which of the pair
    case("plate-terms-x-too-few", ["modes", "{study}"],
         ["discretisation.terms[0] = 1", "1 element needs at least 2 terms along the band"], text=PLATE,
         replace=[("terms = [8, 4]", "terms = [1, 4]")]),
    case("analysis-sweep-count-huge", ["modes", "{study}"], ["analysis.sweep[0].count", "[2, 20001]"],
         extra="\n[[analysis.sweep]]\nover = 'speed'\nstart = 0\nstop = 10\ncount = 1000000000\n"),
    case("analysis-modes-huge", ["modes", "{study}"], ["analysis.modes", "[1, 1000]"],
         extra="\n[analysis]\nmodes = 1000000000\n"),
    case("frequency-points-huge", ["modes", "{study}"], ["analysis.frequency_response.points", "100000"],
         extra="\n[analysis.frequency_response]\nlowest_hz = 1\nhighest_hz = 100\npoints = 1000000000\n"),
    case("converge-table-terms-huge", ["modes", "{study}"], ["analysis.converge.terms[1]", "[1, 267]"],
         extra="\n[analysis.converge]\nterms = [2, 100000]\n"),
    case("grid-axis-huge", ["modes", "{study}"], ["robustness.grid[0].over.speed", "20001"],
         extra="\n[robustness]\n[[robustness.grid]]\nover = { speed = '0:10:100000000' }\n"),
    case("grid-points-huge", ["modes", "{study}"], ["robustness.grid[0].over", "100000"],
         extra="\n[robustness]\n[[robustness.grid]]\nover = { speed = '0:10:1000', tension = '100:300:1000' }\n"),
    case("limit-samples-huge", ["modes", "{study}"], ["robustness.limit[0].samples", "20001"],
         extra="\n[robustness]\n[[robustness.limit]]\nover = 'speed'\nupper = 10\nsamples = 100000000\n"),
    case("analyse-grid-huge", ["analyse", "{study}", "--controller", "{K}", "--over", "speed=0:10:1000",
                               "--over", "tension=100:300:1000"], ["--over", "grid points", "100000"]),
    case("controller-modes-huge", ["modes", "{study}"], ["controller.modes", "[1, 1000]"],
         replace=[("gain = 1.0", "gain = 1.0\nmodes = 1000000000")]),
    # -- unit strings -------------------------------------------------------------------------------------------
    case("unit-power-tower", ["modes", "{study}"], ["operation.speed", "9**9**9", "cannot read", "0.9 mm"],
         replace=[("speed = 20.0", 'speed = "9**9**9 m/s"')]),
    case("unit-arithmetic", ["modes", "{study}"], ["operation.speed", "cannot read"],
         replace=[("speed = 20.0", 'speed = "20 m/s + 3 m/s"')]),
    case("unit-parentheses", ["modes", "{study}"], ["operation.speed", "cannot read"],
         replace=[("speed = 20.0", 'speed = "20 (m/s)"')]),
    case("unit-nested-power", ["modes", "{study}"], ["blade.span", "cannot read"],
         replace=[("span = 0.8", 'span = "0.8 m**2**3"')]),
    case("unit-too-long", ["modes", "{study}"], ["operation.speed", "at most 64 characters"],
         replace=[("speed = 20.0", 'speed = "' + "1" * 5000 + ' m/s"')]),
    case("unit-nan", ["modes", "{study}"], ["operation.speed", "expected a number"],
         replace=[("speed = 20.0", 'speed = "nan m/s"')]),
    case("unit-wrong-dimension", ["modes", "{study}"], ["operation.tension", "a force (N)"],
         replace=[("tension = 300.0", 'tension = "3 m"')]),
    case("unit-unknown", ["modes", "{study}"], ["blade.width", "unknown unit"],
         replace=[('width = "30 mm"', 'width = "30 furlongz"')]),
    # -- the study file as a file --------------------------------------------------------------------------------
    case("toml-deeply-nested", ["modes", "{study}"], ["study.toml", "nested too deeply", "16"], extra=DEEP),
    case("toml-deep-dotted-keys", ["modes", "{study}"], ["study.toml", "nested too deeply", "16"],
         extra="\nx" + ".a" * 3000 + " = 1\n"),
    case("toml-deep-multiline", ["modes", "{study}"], ["study.toml", "nested too deeply"],
         extra="\n[analysis]\nmodes = " + "[\n" * 3000 + "]\n" * 3000),
    case("toml-key-twice", ["modes", "{study}"], ["study.toml", "line 5", "key 'blade.span' given twice"],
         replace=[("span = 0.8", "span = 0.8\nspan = 0.9")]),
    case("toml-key-twice-in-array-table", ["sweep", "{study}", "--over", "speed=0:1:2"],
         ["study.toml", "line 24", "key 'load[1].value' given twice"],
         replace=[("[[actuator]]", '[[load]]\nkind = "spring"\nvalue = 1.0\n  value =  2.0 # again\n\n[[actuator]]')]),
    case("toml-dotted-key-twice", ["modes", "{study}"], ["study.toml", "key 'controller.W1.num' given twice"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nW1.num = [1.0]\nW1 . num = [2.0]')]),
    case("toml-huge", ["modes", "{study}"], ["study.toml", "too large", "1024 KiB"],
         extra="\n# " + "x" * (2 << 20) + "\n"),
    case("toml-binary", ["modes", "{study}"], ["study.toml", "not a UTF-8 text file"], text=BINARY),
    case("toml-empty", ["modes", "{study}"], ["study.toml", "missing section [blade]"], text=""),
    case("toml-is-a-folder", ["modes", "{out}"], ["out", "is a folder"]),
    # -- values through --over and grids -------------------------------------------------------------------------
    case("over-negative-speed", ["sweep", "{study}", "--over", "speed=-20:10:3"],
         ["--over speed=-20:10:3", "operation.speed = -20", "[0, 100000]"]),
    case("over-eta-above-one", ["sweep", "{study}", "--over", "eta=0:2:3"], ["operation.eta = 2", "[0, 1]"]),
    case("over-negative-damper", ["sweep", "{study}", "--over", "load.0.value=-10:10:3"],
         ["load[0].value = -10", ">= 0"]),
    case("over-position-off-the-span", ["sweep", "{study}", "--over", "load.0.at=0.1:0.9:3"],
         ["load[0].at = 0.9", "(0, 0.8)"]),
    case("over-fractional-terms", ["sweep", "{study}", "--over", "discretisation.terms=10:20:4"],
         ["discretisation.terms", "whole numbers"]),
    case("over-terms-too-many", ["sweep", "{study}", "--over", "discretisation.terms=10:1000:3"],
         ["discretisation.terms", "[1, 400]"]),
    # magnitudes beyond any band (a mistyped exponent) are refused by name, in the file as in a sweep
    case("over-speed-beyond-range", ["sweep", "{study}", "--over", "speed=0:1e300:3"],
         ["--over speed=0:1e300:3", "operation.speed = ", "[0, 100000]"]),
    case("speed-beyond-range-in-file", ["modes", "{study}"], ["operation.speed = 1e+300", "[0, 100000]"],
         replace=[("speed = 20.0", "speed = 1e300")]),
    case("certify-speed-beyond-range", ["analyse", "{study}", "--certify", "speed=0:1e300"],
         ["operation.speed = 1e+300", "[0, 100000]"]),
    case("tension-beyond-range-in-file", ["modes", "{study}"], ["operation.tension = 1e+300", "[-1e+12, 1e+12]"],
         replace=[("tension = ", "tension = 1e300 # ")]),
    case("over-tension-beyond-range", ["sweep", "{study}", "--over", "tension=1e200:1e201:3"],
         ["operation.tension = ", "[-1e+12, 1e+12]"]),
    case("span-beyond-range-in-file", ["modes", "{study}"], ["blade.span = 1e+300", "(0, 100000]"],
         replace=[("span = ", "span = 1e300 # ")]),
    # loads, stresses and damping far beyond any band: before, a spring, follower or stress of 1e300 ran and
    # reported divergence at 1e289 1/s, a damping ratio of 1e300 reported every mode at 0 Hz and stable, an
    # added mass of 1e300 ended in an unnamed 'not positive definite'
    case("over-load-beyond-range", ["sweep", "{study}", "--over", "load.0.value=0:1e308:3"],
         ["--over load.0.value=0:1e308:3", "load[0].value = 1e+308", "[-1e+12, 1e+12]"]),
    case("over-damper-negative-beyond-range", ["sweep", "{study}", "--over", "load.0.value=-2e12:0:3"],
         ["--over load.0.value=-2e12:0:3", "load[0].value = -2e+12", "a damper must be >= 0"]),
    *[case(f"load-{kind}-beyond-range", ["modes", "{study}"], [f"load[0].value = {value}", allowed],
           replace=[('kind = "damper"\nvalue = 0.5', f'kind = "{kind}"\nvalue = {value}')])
      for kind, value, allowed in (("spring", "1e+300", "[-1e+12, 1e+12]"), ("follower", "-1e+300", "[-1e+12, 1e+12]"),
                                   ("mass", "1e+300", "[-1e+06, 1e+06]"))],
    *[case(f"damping-{key}-beyond-range", ["modes", "{study}"], [f"damping.{key}", allowed],
           extra=f"\n[damping]\n{text}\n")
      for key, text, allowed in (("modal", "modal = 1e300", "[0, 100]"), ("structural", "structural = 1e3", "[0, 100]"),
                                 ("rayleigh[0]", "rayleigh = [1e300, 0.0]", "[0, 1e+12]"),
                                 ("rayleigh[1]", "rayleigh = [0.0, 1e300]", "[0, 1000]"))],
    # an actuator constant that overflows the model is refused before it is built (before: named only by the
    # overflow it caused, below)
    *[case(f"model-overflows-{key}", ["modes", "{study}"],
           [f"actuator[0].{key} = {value}", "allowed range is [1e-100, 1e+100]"], absent=["blade.span"],
           replace=[("[[actuator]]\nat = 0.3", f'[[actuator]]\nat = 0.3\nmodel = "electromagnet"\n{key} = {value}')])
      for key, value in (("gap", "1e+300"), ("gap", "1e-300"), ("force_constant", "1e+300"),
                         ("bias_current", "1e+300"))],
    case("model-overflows-no-extreme-input", ["modes", "{study}"],
         ["overflows double precision", "the most extreme: actuator[0].", "1.8e308"], absent=["blade.span ="],
         replace=[("[[actuator]]\nat = 0.3", '[[actuator]]\nat = 0.3\nmodel = "electromagnet"\n'
                   'force_constant = 1e90\nbias_current = 1e90\ngap = 1e-90')]),
    case("over-nonfinite", ["sweep", "{study}", "--over", "speed=0:inf:3"], ["--over", "finite"]),
    case("over-nan", ["sweep", "{study}", "--over", "speed=nan:1:3"], ["--over", "finite"]),
    case("over-start-equals-stop", ["sweep", "{study}", "--over", "speed=5:5:3"], ["--over", "START and STOP"]),
    case("over-unknown-name", ["sweep", "{study}", "--over", "colour=0:1:3"], ["colour", "numeric parameters"]),
    case("analyse-over-negative-speed", ["analyse", "{study}", "--controller", "{K}", "--over", "speed=-20:10:3"],
         ["operation.speed = -20", "[0, 100000]"]),
    case("analyse-grid-negative-speed", ["analyse", "{study}", "--controller", "{K}", "--over", "speed=-20:10:3",
                                         "--over", "eta=0:1:2"], ["operation.speed = -20", "[0, 100000]"]),
    case("grid-eta-above-one", ["modes", "{study}"], ["robustness.grid[0].over.eta", "[0, 1]"],
         extra="\n[robustness]\n[[robustness.grid]]\nover = { eta = [0.0, 2.0] }\n"),
    case("sweep-table-negative-speed", ["modes", "{study}"], ["analysis.sweep[0].start", "[0, 100000]"],
         extra="\n[[analysis.sweep]]\nover = 'speed'\nstart = -5\nstop = 10\ncount = 3\n"),
    # -- the same parameter twice --------------------------------------------------------------------------------
    case("analyse-alias-twice", ["analyse", "{study}", "--controller", "{K}", "--over", "speed=0:10:2",
                                 "--over", "operation.speed=0:20:2"], ["operation.speed", "given twice"]),
    case("analyse-index-alias-twice", ["analyse", "{study}", "--controller", "{K}", "--over", "load[0].value=0:1:2",
                                       "--over", "load.0.value=0:2:2"], ["load.0.value", "given twice"]),
    case("grid-alias-twice", ["modes", "{study}"], ["robustness.grid[0].over", "given twice"],
         extra="\n[robustness]\n[[robustness.grid]]\nover = { speed = '0:10:3', 'operation.speed' = [1.0] }\n"),
    # -- [controller] checked by every command -------------------------------------------------------------------
    *[case(f"controller-typo-{command}", [command, "{study}", *more], ["controller.gian", "did you mean 'gain'"],
           replace=[("gain = 1.0", "gian = 1.0")])
      for command, more in (("modes", []), ("sweep", ["--over", "speed=0:1:2"]), ("converge", ["--terms", "4:5"]),
                            ("plant", []), ("run", ["--out", "{out}/r"]), ("design", []),
                            ("analyse", ["--controller", "{K}"]))],
    case("controller-unknown-kind", ["plant", "{study}"], ["controller.kind", "'pid'", "allowed values"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "pid"')]),
    case("controller-negative-factor", ["modes", "{study}"], ["controller.factor", "allowed range is (1, 100]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nfactor = -1')]),
    case("controller-empty-weight", ["modes", "{study}"], ["controller.W1.num", "non-empty list"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nW1 = { num = [], den = [1.0] }')]),
    # a weight's coefficient far from 1: before, a leading 1e-320 put a zero at -3e320 and every command ended in
    # a numerical failure 'Array must not contain infs or NaNs' after a raw numpy warning
    case("controller-weight-tiny-coefficient", ["modes", "{study}"],
         ["controller.W1.num = [1e-320, 3.0]", "each 0 or of magnitude in [1e-100, 1e+100]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nW1 = { num = [1e-320, 3.0], den = [1.0, 1.0] }')]),
    case("controller-weight-huge-coefficient", ["plant", "{study}"], ["controller.W2.den = [1.0, 1e+300]", "1e+100]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nW2 = { num = [1.0], den = [1.0, 1e300] }')]),
    case("controller-weight-unstable-pole", ["run", "{study}", "--out", "{out}/r"],
         ["controller.W1.den", "right half plane", "Re <= 0"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nW1 = { num = [1.0, 1.0], den = [1.0, -2.0] }')]),
    case("controller-weight-not-minimum-phase", ["design", "{study}"], ["controller.W1.num", "minimum phase", "Re < 0"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nW1 = { num = [1.0, -3.0], den = [1.0, 1.0] }')]),
    case("controller-factor-too-large", ["design", "{study}"], ["controller.factor", "1e+300", "(1, 100]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\nfactor = 1e300')]),
    case("controller-order-too-large", ["run", "{study}", "--out", "{out}/r"], ["controller.order", "[1, 5000]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "hinf_loopshaping"\norder = 100000')]),
    case("controller-start-unknown", ["modes", "{study}"], ["controller[1].start", "'R2'", "names: R, E"],
         replace=[('[controller]\nkind = "rate"\ngain = 1.0', '[[controller]]\nname = "R"\nkind = "rate"\ngain = 1.0\n\n'
                   '[[controller]]\nname = "E"\nkind = "envelope"\norder = 2\nenvelope = { speed = "0:30" }\n'
                   'start = "R2"')]),
    case("controller-sensor-noise-empty", ["design", "{study}"], ["controller.sensor_noise = []", "one per sensor"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "lqg"\nsensor_noise = []')]),
    *[case(f"controller-sensor-noise-{kind}-wrong-length", [command, "{study}"],
           [f"{label}.sensor_noise = [1.0, 2.0]", "2 entries for 1 sensor", "one per sensor"],
           replace=[('[controller]\nkind = "rate"\ngain = 1.0', table + "\nsensor_noise = [1.0, 2.0]")])
      for kind, command, label, table in (
          ("lqg", "modes", "controller", '[controller]\nkind = "lqg"'),
          ("hinf", "plant", "controller", '[controller]\nkind = "hinf"'),
          ("scheduled", "modes", "controller[1]", '[[controller]]\nkind = "rate"\n\n[[controller]]\nkind = "scheduled"'
                                                  '\non = "speed"\nat = [5.0, 20.0]\ndesign = "lqg"'))],
    # operating points of envelopes, schedules and ramps are held to the file's ranges as it is read: before, an
    # envelope over eta = 0:2 was designed, one over speed = 0:1e300 ended in an overflow naming no key, a load.5
    # of a study with one load was refused only by `design`, and --ramp speed=0:1e300:1 was a numerical failure
    case("envelope-speed-beyond-range", ["modes", "{study}"],
         ["controller.envelope.speed = '0:1e300'", "operation.speed = 1e+300", "[0, 100000]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "envelope"\norder = 2\nenvelope = { speed = "0:1e300" }')]),
    case("envelope-eta-above-one", ["plant", "{study}"], ["controller.envelope.eta = '0:2'", "operation.eta = 2", "[0, 1]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "envelope"\norder = 2\nenvelope = { eta = "0:2" }')]),
    case("envelope-negative-damper", ["modes", "{study}"],
         ["controller.envelope.load.0.value = '-5:1'", "load[0].value = -5", "a damper must be >= 0"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "envelope"\norder = 2\nenvelope = { "load.0.value" = "-5:1" }')]),
    case("envelope-load-not-in-study", ["modes", "{study}"],
         ["controller.envelope.load.3.value", "not a load of this study", "allowed: load.0.value)"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "envelope"\norder = 2\nenvelope = { "load.3.value" = "0:1" }')]),
    case("scheduled-speed-beyond-range", ["modes", "{study}"],
         ["controller.at = [0.0, 1e+300]", "operation.speed = 1e+300", "[0, 100000]"],
         replace=[('kind = "rate"\ngain = 1.0', 'kind = "scheduled"\nat = [0.0, 1e300]\ndesign = "lqg"')]),
    case("ramp-speed-beyond-range", ["modes", "{study}"], ["ramp.speed = '0:1e6:1'", "operation.speed = 1e+06",
                                                           "[0, 100000]"], extra="\n[ramp]\nspeed = '0:1e6:1'\n"),
    case("simulate-ramp-beyond-range", ["simulate", "{study}", "--ramp", "speed=0:1e300:1"],
         ["--ramp speed=0:1e300:1", "operation.speed = 1e+300", "[0, 100000]"]),
    case("ramp-modes-beyond-the-model", ["run", "{study}", "--out", "{out}/r"], ["ramp.modes = 40", "[1, 12]"],
         extra="\n[ramp]\nspeed = '0:10:1'\nmodes = 40\n"),
    case("controller-modes-beyond-the-model", ["run", "{study}", "--out", "{out}/r"], ["controller.modes = 40",
                                                                                      "[1, 12]"],
         replace=[("gain = 1.0", "gain = 1.0\nmodes = 40")]),
    case("controller-kind-empty", ["modes", "{study}"], ["controller.kind = ''", "allowed values are 'rate'"],
         replace=[('kind = "rate"', 'kind = ""')], absent=["controller.name"]),
    case("controllers-kind-empty", ["modes", "{study}"], ["controller[1].kind = ''", "allowed values are 'rate'"],
         replace=[('[controller]\nkind = "rate"\ngain = 1.0', '[[controller]]\nkind = "rate"\ngain = 1.0\n\n'
                   '[[controller]]\nkind = ""')], absent=["name"]),
    case("controller-kind-not-a-string", ["modes", "{study}"], ["controller.kind", "expected a string"],
         replace=[('kind = "rate"', 'kind = 3')]),
    case("design-unknown-name", ["design", "{study}", "--name", "LQG9"], ["LQG9", "names"]),
    # -- options ------------------------------------------------------------------------------------------------
    case("end-stiffness-overflows", ["modes", "{study}"], ["end[0].k_T", "1e+300", "[0, 1e+12]"],
         replace=[("[[actuator]]", '[[end]]\nat = 0.0\nmodel = "elastic"\nk_T = 1e300\n\n[[actuator]]')]),
    case("plate-terms-an-integer", ["modes", "{study}"], ["discretisation.terms = 8", "a plate needs"], text=PLATE,
         replace=[("terms = [8, 4]", "terms = 8")], absent=["overflows"]),
    case("plate-guides-coincide", ["modes", "{study}"], ["guide[1].at = 0.3", "guide[0] is already there"],
         text=PLATE, extra="\n[[guide]]\nat = 0.3\n\n[[guide]]\nat = 0.3\n"),
    case("out-is-the-controller", ["analyse", "{study}", "--controller", "{K}", "--out", "{K}"],
         ["--out", "is --controller of this command", "destroy"]),
    case("out-is-the-study", ["design", "{study}", "--out", "{study}"], ["--out", "is the study file", "destroy"]),
    case("plot-is-the-study", ["sweep", "{study}", "--over", "speed=0:10:3", "--plot", "{study}"],
         ["--plot", "is the study file"]),
    # two outputs of one command on one file, or the header on the study: before, the header replaced the study
    # file and --plot the NetCDF file --out had just written
    case("header-is-the-study", ["design", "{study}", "--out", "{out}/K.json", "--header", "{study}"],
         ["--header", "is the study file of this command", "destroy"],
         replace=[("gain = 1.0", "gain = 1.0\nsample_rate = 1000.0")]),
    case("header-is-out", ["design", "{study}", "--out", "{out}/K.h", "--header", "{out}/K.h"],
         ["--header", "K.h", "is --out of this command"], replace=[("gain = 1.0", "gain = 1.0\nsample_rate = 1000.0")]),
    case("plot-is-out", ["sweep", "{study}", "--over", "speed=0:10:3", "--out", "{out}/x.png", "--plot", "{out}/x.png"],
         ["--plot", "x.png", "is --out of this command"]),
    case("out-nc-not-netcdf", ["analyse", "{study}", "--controller", "{K}", "--out", "{tmp}/notes.nc"],
         ["--out", "exists and is not a NetCDF file"], files={"notes.nc": "my notes"}),
    case("sweep-out-replaces-the-controller", ["sweep", "{study}", "--over", "speed=0:10:3", "--out", "{K}"],
         ["--out", "K.json", "exists and is not a NetCDF file"]),
    case("converge-out-replaces-notes", ["converge", "{study}", "--terms", "4:6", "--out", "{tmp}/notes.txt"],
         ["--out", "notes.txt", "exists and is not a NetCDF file"], files={"notes.txt": "my notes"}),
    # a figure name without a suffix is written as PNG: before, over the user's notes
    case("sweep-plot-replaces-notes", ["sweep", "{study}", "--over", "speed=0:10:3", "--plot", "{tmp}/notes"],
         ["--plot", "notes", "exists and is not a figure (an image file)"], files={"notes": "my notes"}),
    case("controller-unknown-key", ["analyse", "{study}", "--controller", "{K}"], ["K.json", "unknown key 'gain'"],
         K=dict(GOOD_K, gain=3.0)),
    case("controller-order-mismatch", ["analyse", "{study}", "--controller", "{K}"], ["order = 4", "A is 0 x 0"],
         K=dict(GOOD_K, order=4)),
    case("option-given-twice", ["sweep", "{study}", "--over", "speed=0:10:5", "--over", "eta=0:1:2"],
         ["--over given twice", "'speed=0:10:5'", "'eta=0:1:2'"]),
    case("bases-empty", ["converge", "{study}", "--terms", "4:6", "--bases", ""], ["--bases", "polynomial, sine"]),
    case("bases-commas", ["converge", "{study}", "--terms", "4:6", "--bases", ",,"], ["--bases", "at least one"]),
    case("bases-twice", ["converge", "{study}", "--terms", "4:6", "--bases", "sine,sine"], ["--bases", "twice"]),
    case("bases-unknown", ["converge", "{study}", "--terms", "4:6", "--bases", "cosine"], ["'cosine'", "sine"]),
    case("terms-reversed", ["converge", "{study}", "--terms", "9:3"], ["--terms", "1 <= A <= B"]),
    case("scheduler-malformed", ["run", "{study}", "--out", "{out}/r", "--scheduler", "not an address"],
         ["--scheduler", "tcp://host:8786"]),
    case("scheduler-bad-port", ["analyse", "{study}", "--controller", "{K}", "--scheduler", "tcp://host:99999"],
         ["--scheduler", "[1, 65535]"]),
    case("plant-without-actuators", ["plant", "{study}"], ["needs at least one [[actuator]]"],
         replace=[("[[actuator]]\nat = 0.3\n", "")]),
    # -- measured responses --------------------------------------------------------------------------------------
    case("measured-binary", ["modes", "{study}"], ["analysis.frequency_response.measured", "not a text file"],
         extra="\n[analysis.frequency_response]\nlowest_hz = 1\nhighest_hz = 100\nmeasured = 'm.csv'\n",
         files={"m.csv": BINARY}),
    case("measured-nan", ["modes", "{study}"], ["analysis.frequency_response.measured", "NaN", "finite"],
         extra="\n[analysis.frequency_response]\nlowest_hz = 1\nhighest_hz = 100\nmeasured = 'm.csv'\n",
         files={"m.csv": "frequency_hz,magnitude,phase_deg\n1,nan,0\n2,1,0\n"}),
    case("measured-missing-columns", ["modes", "{study}"], ["measured", "frequency_hz"],
         extra="\n[analysis.frequency_response]\nlowest_hz = 1\nhighest_hz = 100\nmeasured = 'm.csv'\n",
         files={"m.csv": "f,m\n1,2\n"}),
    case("measured-missing", ["modes", "{study}"], ["analysis.frequency_response.measured", "no such file"],
         extra="\n[analysis.frequency_response]\nlowest_hz = 1\nhighest_hz = 100\nmeasured = 'none.csv'\n"),
    # -- more broken values: types, empty tables, signs, non-finite, positions, lengths ---------------------------
    case("span-boolean", ["modes", "{study}"], ["blade.span = True", "expected a number"],
         replace=[("span = 0.8", "span = true")]),
    case("span-nan", ["modes", "{study}"], ["blade.span = nan", "finite"], replace=[("span = 0.8", "span = nan")]),
    case("span-inf", ["modes", "{study}"], ["blade.span = inf", "finite"], replace=[("span = 0.8", "span = inf")]),
    case("span-zero", ["modes", "{study}"], ["blade.span = 0", "(0, 100000]"], replace=[("span = 0.8", "span = 0")]),
    case("thickness-negative", ["modes", "{study}"], ["blade.thickness", "[1e-06, 10]"],
         replace=[('thickness = "0.9 mm"', 'thickness = "-0.9 mm"')]),
    case("span-a-list", ["modes", "{study}"], ["blade.span", "expected a number"],
         replace=[("span = 0.8", "span = [0.8]")]),
    case("blade-empty", ["modes", "{study}"], ["blade.span", "missing"],
         replace=[('model = "beam"\nspan = 0.8\nwidth = "30 mm"\nthickness = "0.9 mm"\n', "")]),
    case("blade-not-a-table", ["modes", "{study}"], ["blade", "expected a table"],
         text="blade = 3\n"),
    case("poisson-half", ["modes", "{study}"], ["material.poisson_ratio = 0.5", "(-1, 0.5)"],
         extra="\n[material]\npoisson_ratio = 0.5\n"),
    case("density-zero", ["modes", "{study}"], ["material.density", "[0.01, 100000]"], extra="\n[material]\ndensity = 0\n"),
    # widths, thicknesses and densities far below any band: before, a width of 1e-300 m listed every mode at
    # 0 Hz and one growing at 1.8e20 1/s as stable
    case("width-below-range", ["modes", "{study}"], ["blade.width = 1e-300", "[1e-06, 1000]"],
         replace=[('width = "30 mm"', "width = 1e-300")]),
    case("thickness-below-range", ["modes", "{study}"], ["blade.thickness = 1e-30", "[1e-06, 10]"],
         replace=[('thickness = "0.9 mm"', "thickness = 1e-30")]),
    case("density-below-range", ["modes", "{study}"], ["material.density = 1e-300", "[0.01, 100000]"],
         extra="\n[material]\ndensity = 1e-300\n"),
    case("over-thickness-below-range", ["sweep", "{study}", "--over", "blade.thickness=1e-9:1e-3:3"],
         ["--over blade.thickness=1e-9:1e-3:3", "blade.thickness = 1e-09", "[1e-06, 10]"]),
    case("eta-in-file", ["modes", "{study}"], ["operation.eta = 1.5", "[0, 1]"],
         replace=[("eta = 1.0", "eta = 1.5")]),
    case("speed-negative-in-file", ["modes", "{study}"], ["operation.speed = -1", "[0, 100000]"],
         replace=[("speed = 20.0", "speed = -1.0")]),
    case("terms-zero", ["modes", "{study}"], ["discretisation.terms = 0", ">= 1"],
         replace=[("terms = 12", "terms = 0")]),
    case("terms-float", ["modes", "{study}"], ["discretisation.terms = 12.0", "integer"],
         replace=[("terms = 12", "terms = 12.0")]),
    case("terms-boolean", ["modes", "{study}"], ["discretisation.terms = True", "integer"],
         replace=[("terms = 12", "terms = true")]),
    case("basis-unknown", ["modes", "{study}"], ["discretisation.basis", "'chebyshev'", "polynomial"],
         replace=[("terms = 12", "terms = 12\nbasis = 'chebyshev'")]),
    case("load-off-the-span", ["modes", "{study}"], ["load[0].at = 0.9", "(0, 0.8)"],
         replace=[("at = 0.5", "at = 0.9")]),
    case("load-point-as-pair-on-beam", ["modes", "{study}"], ["load[0].at", "[x, y] is for plates"],
         replace=[("at = 0.5", "at = [0.5, 0.1]")]),
    case("load-kind-unknown", ["modes", "{study}"], ["load[0].kind = 'gravity'", "allowed values"],
         replace=[('kind = "damper"', 'kind = "gravity"')]),
    case("load-value-missing", ["modes", "{study}"], ["load[0].value", "missing", "in N s/m)"],
         replace=[("value = 0.5\n", "")]),
    case("load-value-wrong-unit", ["modes", "{study}"], ["load[1].value = '1 kg'", "(N/m^2)"],
         extra="\n[[load]]\nkind = 'spring'\nvalue = '1 kg'\n"),
    case("load-region-reversed", ["modes", "{study}"], ["load[1].region", "x1 must be less than x2"],
         extra="\n[[load]]\nkind = 'spring'\nvalue = 1\nregion = [0.5, 0.2]\n"),
    case("load-region-three", ["modes", "{study}"], ["load[1].region", "pair"],
         extra="\n[[load]]\nkind = 'spring'\nvalue = 1\nregion = [0.1, 0.2, 0.3]\n"),
    case("load-at-and-region", ["modes", "{study}"], ["load[1]", "not both"],
         extra="\n[[load]]\nkind = 'spring'\nvalue = 1\nat = 0.3\nregion = [0.1, 0.2]\n"),
    case("load-a-string", ["modes", "{study}"], ["load = 'damper'", "array of tables"],
         text='load = "damper"\n' + BASE.replace('[[load]]\nkind = "damper"\nvalue = 0.5\nat = 0.5\n', "")),
    case("disturbance-off-the-blade", ["modes", "{study}"], ["disturbance[0].at = -0.1", "[0, 0.8]"],
         replace=[("at = 0.45", "at = -0.1")]),
    case("sensor-bandwidth-nan", ["modes", "{study}"], ["sensor[0].bandwidth", "nan"],
         replace=[("[[sensor]]\nat = 0.3", "[[sensor]]\nat = 0.3\nbandwidth = nan")]),
    case("sensor-bandwidth-boolean", ["modes", "{study}"], ["sensor[0].bandwidth = True"],
         replace=[("[[sensor]]\nat = 0.3", "[[sensor]]\nat = 0.3\nbandwidth = true")]),
    case("sensor-noise-negative", ["modes", "{study}"], ["sensor[0].noise = -1", "[0, 1e+100]"],
         replace=[("[[sensor]]\nat = 0.3", "[[sensor]]\nat = 0.3\nnoise = -1")]),
    case("sensor-gain-zero", ["modes", "{study}"], ["sensor[0].gain = 0", "non-zero"],
         replace=[("[[sensor]]\nat = 0.3", "[[sensor]]\nat = 0.3\ngain = 0")]),
    case("actuator-force-limit-nan", ["modes", "{study}"], ["actuator[0].force_limit", "nan"],
         replace=[("[[actuator]]\nat = 0.3", "[[actuator]]\nat = 0.3\nforce_limit = nan")]),
    case("actuator-model-unknown", ["modes", "{study}"], ["actuator[0].model", "'piezo'"],
         replace=[("[[actuator]]\nat = 0.3", "[[actuator]]\nat = 0.3\nmodel = 'piezo'")]),
    case("damping-modal-negative", ["modes", "{study}"], ["damping.modal[1] = -0.1", "[0, 100]"],
         extra="\n[damping]\nmodal = [0.01, -0.1]\n"),
    case("damping-rayleigh-short", ["modes", "{study}"], ["damping.rayleigh", "alpha"],
         extra="\n[damping]\nrayleigh = [0.01]\n"),
    case("damping-structural-negative", ["modes", "{study}"], ["damping.structural = -1", "[0, 100]"],
         extra="\n[damping]\nstructural = -1.0\n"),
    case("plate-stress-beyond-range", ["modes", "{study}"], ["stress.tensioning = 1e+300", "[-1e+12, 1e+12]"],
         text=PLATE, extra="\n[stress]\ntensioning = 1e300\n"),
    case("plate-guide-pad-beyond-range", ["modes", "{study}"], ["guide[0].stiffness = 1e+300", "(0, 1e+15]"],
         text=PLATE, extra='\n[[guide]]\nat = 0.4\nmodel = "springs"\nstiffness = 1e300\n'),
    case("stress-on-a-beam", ["modes", "{study}"], ["[stress]", "plate"], extra="\n[stress]\ntilt = 1.0\n"),
    case("guide-on-a-beam", ["modes", "{study}"], ["guide[0]", "plate"], extra="\n[[guide]]\nat = 0.4\n"),
    case("plate-point-needs-y", ["modes", "{study}"], ["load[0].at", "[x, y]"], text=PLATE,
         extra="\n[[load]]\nkind = 'spring'\nvalue = 1.0\nat = 0.3\n"),
    case("plate-point-off-the-width", ["modes", "{study}"], ["load[0].at[1] = 0.3", "[0, 0.25]"], text=PLATE,
         extra="\n[[load]]\nkind = 'spring'\nvalue = 1.0\nat = [0.3, 0.3]\n"),
    case("plate-terms-three", ["modes", "{study}"], ["discretisation.terms", "[terms_x, terms_y]"], text=PLATE,
         replace=[("terms = [8, 4]", "terms = [8, 4, 2]")]),
    case("analysis-modes-boolean", ["modes", "{study}"], ["analysis.modes = True", "integer"],
         extra="\n[analysis]\nmodes = true\n"),
    case("analysis-error-estimate-number", ["modes", "{study}"], ["analysis.error_estimate = 1", "true or false"],
         extra="\n[analysis]\nerror_estimate = 1\n"),
    case("analysis-converge-reversed", ["modes", "{study}"], ["analysis.converge.terms", "less than"],
         extra="\n[analysis.converge]\nterms = [9, 3]\n"),
    case("analysis-unknown-key", ["modes", "{study}"], ["analysis.mode", "did you mean"],
         extra="\n[analysis]\nmode = 3\n"),
    case("unknown-section", ["modes", "{study}"], ["'operations'", "did you mean 'operation'"],
         extra="\n[operations]\nspeed = 1\n"),
]


@pytest.mark.parametrize("broken", CASES)
def test_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken):
    names = _write_inputs(tmp_path, broken)
    argv = []
    for arg in broken["argv"]:
        for key, value in names.items():
            arg = arg.replace(key, value)
        argv.append(arg)
    before = _snapshot(tmp_path)
    start = time.perf_counter()
    status = main(argv)
    elapsed = time.perf_counter() - start
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == 2, err
    assert out == ""
    assert len(lines) == 1, err
    assert lines[0].startswith("sawblade: error: ")
    for text in broken["expect"]:
        assert text in lines[0], (text, lines[0])
    for text in broken.get("absent", ()):
        assert text not in lines[0], (text, lines[0])
    assert len(lines[0]) < 1000
    assert _snapshot(tmp_path) == before  # nothing written, nothing touched
    assert elapsed < 30  # refused before anything is computed


@pytest.mark.parametrize("order, extra, expect", [
    ("a, b", "\n[ramp]\nspeed = '0:10:1'\nmodes = 40\n", "b.toml: ramp.modes = 40: the model has only 12"),
    ("b, a", "", "b.toml: controller.modes = 40: the model has only 12")])
def test_campaign_mode_counts_refused_before_the_folder_is_made(capsys, tmp_path, order, extra, expect):
    """Every study of a campaign has its ``ramp.modes`` and controllers' ``modes`` checked against its model before
    the output folder is made or any study runs (the command, and :func:`sawblade.studies.run_campaign` itself)."""
    from sawblade.errors import StudyError
    from sawblade.study import load_campaign
    from sawblade.studies.campaign import run_campaign

    (tmp_path / "a.toml").write_text(BASE)
    (tmp_path / "b.toml").write_text(BASE.replace("gain = 1.0", "gain = 1.0\nmodes = 40" if not extra else "gain = 1.0")
                                     + extra)
    names = [f'"{name.strip()}.toml"' for name in order.split(",")]
    (tmp_path / "camp.toml").write_text(f"[campaign]\nstudies = [{', '.join(names)}]\n")
    files = {p: p.read_bytes() for p in tmp_path.iterdir()}
    status = main(["run", str(tmp_path / "camp.toml"), "--out", str(tmp_path / "out"), "--workers", "1"])
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert expect in err and "(allowed range is [1, 12])" in err, err
    with pytest.raises(StudyError, match=expect.replace(".", r"\.")):
        run_campaign(load_campaign(tmp_path / "camp.toml"), tmp_path / "out")
    assert {p: p.read_bytes() for p in tmp_path.iterdir()} == files  # no folder made, nothing written


def test_schedule_of_the_bad_input_cases_is_read(tmp_path):
    """The schedule the K.json cases above break is read as it is (empty matrices of a static controller too)."""
    from sawblade.control.discrete import load_json

    path = tmp_path / "K.json"
    path.write_text(json.dumps(_scheduled(discrete={"A": [[], []], "B": [[], []], "C": [[], []], "D": [[[0.5]], [[0.6]]],
                                                    "at": [0.0, 10.0], "dt": 1e-3, "method": "tustin"})))
    saved = load_json(path)
    assert saved["scheduled"].gains(5.0)[0].ravel().tolist() == pytest.approx([0.55])
    assert len(saved["Kd_schedule"]) == 2


@pytest.mark.parametrize("name", ["..toml", "...toml", ".sawblade.lock.toml", "report.html.toml"])
def test_campaign_study_whose_folder_is_not_its_own(capsys, tmp_path, name):
    """A study of a campaign writes into the folder of its file's stem: '..toml' would write into the output folder
    itself (and found its own lock held), '...toml' into the folder above it, 'report.html.toml' where the report
    goes (a traceback, IsADirectoryError, after every study had run). Refused before anything is made."""
    (tmp_path / name).write_text(BASE)
    (tmp_path / "camp.toml").write_text(f"[campaign]\nstudies = ['{name}']\n")
    before = _snapshot(tmp_path)
    status = main(["run", str(tmp_path / "camp.toml"), "--out", str(tmp_path / "out"), "--workers", "1"])
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert f"campaign.studies[0] = {name!r}: its output folder would be" in err and "does not start with '.'" in err
    assert _snapshot(tmp_path) == before


def test_run_out_a_link_to_nothing(capsys, tmp_path):
    """--out a symbolic link to nothing: before, a traceback (FileExistsError) when the folder was made."""
    names = _write_inputs(tmp_path, {})
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "nowhere")
    status = main(["run", names["{study}"], "--out", str(link)])
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert f"--out {str(link)!r}: is a file; expected a folder" in err
    assert not (tmp_path / "nowhere").exists()


def test_sensor_noise_list_of_one_per_sensor_is_read(tmp_path):
    """The length check refuses only lists of the wrong length: one entry per sensor is read as it is."""
    from sawblade.study import controller_settings

    path = tmp_path / "study.toml"
    path.write_text(BASE.replace("[[sensor]]\nat = 0.3", "[[sensor]]\nat = 0.3\n\n[[sensor]]\nat = 0.6")
                    .replace('kind = "rate"\ngain = 1.0', 'kind = "lqg"\nsensor_noise = [1.0, 2.0]'))
    study = load_study(path)
    assert controller_settings(study.controllers[0], study.source)["sensor_noise"] == [1.0, 2.0]


@pytest.mark.parametrize("argv, writer", [
    (["sweep", "{study}", "--over", "speed=0:1:2", "--out", "{out}/s.nc"], "write_netcdf"),
    (["design", "{study}", "--out", "{out}/K.json"], "export_json")])
def test_full_disk_while_writing_is_one_line(capsys, tmp_path, monkeypatch, argv, writer):
    """An error of the file system while the results are written (a full disk) names the option and the file."""
    import sawblade.cli
    import sawblade.control.discrete

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device\n(file write failed)")

    names = _write_inputs(tmp_path, {})
    monkeypatch.setattr(sawblade.cli if writer == "write_netcdf" else sawblade.control.discrete, writer, full)
    status = main([names.get(a, a.replace("{out}", names["{out}"])) for a in argv])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == 2 and out == "" and len(lines) == 1, err
    assert "--out" in lines[0] and "cannot write there (No space left on device (file write failed))" in lines[0]


def test_solver_message_of_several_lines_is_one_line(capsys, tmp_path, monkeypatch):
    """A Riccati solver's own message spans lines (LQG with state_weight = 1e300): the failure is still one line."""
    import sawblade.studies.designs
    from sawblade.errors import NumericalError

    def fail(*args, **kwargs):
        raise NumericalError("LQG: a Riccati solver failed: \nThe Hamiltonian or symplectic matrix H has less\n"
                             "than n stable eigenvalues;\n")

    names = _write_inputs(tmp_path, {})
    monkeypatch.setattr(sawblade.studies.designs, "design", fail)
    status = main(["design", names["{study}"]])
    out, err = capsys.readouterr()
    assert status == 1 and out == "" and err == ("sawblade: numerical failure: LQG: a Riccati solver failed: The "
                                                 "Hamiltonian or symplectic matrix H has less than n stable "
                                                 "eigenvalues;\n")


def test_overflow_in_the_loop_is_a_one_line_numerical_failure(capsys, tmp_path, monkeypatch):
    """An overflow deep in the numerics (a damper of 1e300 N s/m: the loop's frequency grid of infinite
    frequencies, int(inf) in sweep_grid) is a numerical failure, not a traceback."""
    import sawblade.studies.designs

    def overflow(*args, **kwargs):
        raise OverflowError("cannot convert float infinity to integer")

    names = _write_inputs(tmp_path, {})
    monkeypatch.setattr(sawblade.studies.designs, "analyse", overflow)
    status = main(["analyse", names["{study}"], "--controller", names["{K}"]])
    out, err = capsys.readouterr()
    assert status == 1 and out == "" and err == "sawblade: numerical failure: cannot convert float infinity to integer\n"


@pytest.mark.skipif(os.access("/sys", os.W_OK) is False or not Path("/sys").is_dir(), reason="needs Linux /sys")
def test_unwritable_location_is_refused(capsys, tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(BASE)
    for argv in (["sweep", str(study), "--over", "speed=0:1:2", "--out", "/sys/sawblade-test.nc"],
                 ["sweep", str(study), "--over", "speed=0:1:2", "--plot", "/sys/sawblade-test.png"],
                 ["design", str(study), "--out", "/sys/sawblade-K.json"],
                 ["run", str(study), "--out", "/sys/sawblade-report"]):
        status = main(argv)
        _, err = capsys.readouterr()
        assert status == 2 and "cannot write there" in err and len(err.strip().splitlines()) == 1


def test_unwritable_folder_is_refused_whoever_runs(capsys, tmp_path, monkeypatch):
    """A folder where a file cannot be created (simulated: root may write anywhere)."""
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    study = tmp_path / "study.toml"
    study.write_text(BASE)
    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    status = main(["sweep", str(study), "--over", "speed=0:1:2", "--out", str(tmp_path / "x.nc")])
    _, err = capsys.readouterr()
    assert status == 2 and "--out" in err and "Permission denied" in err
    assert not (tmp_path / "x.nc").exists()


@pytest.mark.parametrize("argv", [["run", "{study}", "--out", "{out}/r", "--scheduler", "tcp://127.0.0.1:8786"],
                                  ["analyse", "{study}", "--controller", "{K}", "--scheduler", "tcp://127.0.0.1:8786"]])
def test_scheduler_without_dask(capsys, tmp_path, monkeypatch, argv):
    names = _write_inputs(tmp_path, {})
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    before = _snapshot(tmp_path)
    status = main([names.get(a, a) if a in names else a.replace("{out}", names["{out}"]) for a in argv])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "dask.distributed" in err and "pip install" in err
    assert _snapshot(tmp_path) == before


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["init", "narrow"], ["sweep", "{study}", "--over", "speed=0:10:200", "--json"],
                                  ["modes", "{study}"]])
def test_closed_standard_output_ends_quietly(tmp_path, argv):
    names = _write_inputs(tmp_path, {})
    argv = [names.get(a, a) for a in argv]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    process = subprocess.Popen([sys.executable, "-m", "sawblade.cli", *argv], cwd=ROOT, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.read(1)
    process.stdout.close()  # the reader goes away, as `| head -c 1` does
    err = process.stderr.read().decode()
    status = process.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err
    assert status == 0


# -- tension as a stress --------------------------------------------------------------------------------------------
def test_tension_as_a_stress_uses_the_cross_section(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace("tension = 300.0", 'tension = "10 MPa"'))
    study = load_study(path)
    assert study.operation.tension == pytest.approx(10e6 * 0.03 * 0.9e-3, rel=1e-14)  # 270 N
    path.write_text(BASE.replace("tension = 300.0", "tension = 270.0"))
    same = load_study(path)
    assert study.model().modes(4).eigenvalues == pytest.approx(same.model().modes(4).eigenvalues, rel=1e-12)


def test_tension_as_a_stress_in_sweeps_and_grids(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE + "\n[[analysis.sweep]]\nover = 'tension'\nstart = '5 MPa'\nstop = '10 MPa'\ncount = 3\n"
                    "\n[robustness]\n[[robustness.grid]]\nover = { tension = ['5 MPa', '300 N'] }\n")
    study = load_study(path)
    area = 0.03 * 0.9e-3
    sweep = study.analysis.sweeps[0]
    assert (sweep.start, sweep.stop) == pytest.approx((5e6 * area, 10e6 * area))
    assert list(study.robustness.grids[0].values[0]) == pytest.approx([5e6 * area, 300.0])


def test_tension_of_another_dimension_names_both(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace("tension = 300.0", 'tension = "3 kg"'))
    with pytest.raises(Exception, match=r"operation\.tension = '3 kg': expected a force \(N\) or a pressure \(Pa\)"):
        load_study(path)


# -- sawblade init ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["narrow", "wide", "multispan"])
def test_init_templates_load_and_run_modes(capsys, tmp_path, name):
    path = tmp_path / f"{name}.toml"
    assert main(["init", name, "--out", str(path)]) == 0
    capsys.readouterr()
    text = path.read_text()
    assert text.startswith("#") and text.count("#") > 10  # commented
    study = load_study(path)
    assert study.blade.model == ("beam" if name == "narrow" else "plate")
    if name != "narrow":
        assert study.operation.tension == pytest.approx(100e6 * 0.25 * 1.5e-3)  # "100 MPa" x the cross-section
    assert main(["modes", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["frequencies_hz"]) == 6 and all(f > 0 for f in data["frequencies_hz"])


@pytest.mark.slow
def test_init_narrow_is_a_study_run_accepts(capsys, tmp_path):
    path = tmp_path / "narrow.toml"
    assert main(["init", "narrow", "--out", str(path)]) == 0
    assert main(["run", str(path), "--out", str(tmp_path / "report"), "--json"]) == 0
    captured = capsys.readouterr()
    page = Path(json.loads(captured.out.strip().splitlines()[-1])["report"]).read_text()
    # the starting controller acts (its weights match the sensor's scale) and no transducer sits on a node
    assert "warning:" not in captured.err and "barely acts" not in page
    reduction = float(re.search(r"changes the first resonant peak .*? by ([-+0-9.e]+) dB", page).group(1))
    assert reduction < -3.0


def test_init_refuses_to_overwrite(capsys, tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("# my study\n")
    status = main(["init", "wide", "--out", str(path)])
    _, err = capsys.readouterr()
    assert status == 2 and "already exists" in err and str(path) in err and len(err.strip().splitlines()) == 1
    assert path.read_text() == "# my study\n"


def test_init_to_standard_output_and_bad_template(capsys):
    assert main(["init", "multispan"]) == 0
    assert "[[guide]]" in capsys.readouterr().out
    assert main(["init", "medium"]) == 2
    assert "medium" in capsys.readouterr().err


def test_readme_documents_init_stress_tension_and_the_cutting_edge():
    readme = (ROOT / "README.md").read_text()
    assert "sawblade init" in readme
    assert "MPa" in readme and "width x thickness" in readme
    assert "y = 0" in readme and "cutting edge" in readme
