"""Bad arguments to the public Python API: each ends with a StudyError (a ValueError) of one line naming the
argument, the value and what is allowed, never a raw numpy, scipy or python-control exception, a hang or a
number computed from input that makes no sense."""

import control as ct
import numpy as np
import pytest

import sawblade as sb
from sawblade.errors import StudyError

P1 = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
P2 = ct.ss(np.diag([-2.0, -3.0]), np.eye(2), np.eye(2), np.zeros((2, 2)))
K1 = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.5]])
NAN = ct.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]])
INF = ct.ss([[-1.0]], [[np.inf]], [[1.0]], [[0.0]])
IMPROPER = ct.tf([1.0, 0.0, 0.0], [1.0, 1.0])


def call(id, f, expect):
    return pytest.param(f, expect, id=id)


CASES = [
    # before: a negative or NaN weight entered the generalised plant as given (z = rho u with rho = NaN)
    *[call(f"generalized_plant-{name}-{label}", lambda name=name, value=value: sb.generalized_plant(
        _model(), **{name: value}), [f"{name} = {value!r}", "finite and >= 0"])
      for name in ("control_weight", "noise_weight") for label, value in (("negative", -1.0), ("nan", float("nan")))],
    call("generalized_plant-weights-of-the-wrong-count", lambda: sb.generalized_plant(_model(), control_weight=[1, 2, 3]),
         ["control_weight = [1, 2, 3]", "one number or 1 (one per actuator)"]),
    # before: (None, None), 'stable over the interval', for a reversed interval or a scan of 0 or 1 samples
    call("instability_onset-reversed", lambda: sb.instability_onset(_model(), "speed", 60.0, 0.0),
         ["[60.0, 0.0] of speed", "low < high"]),
    call("instability_onset-one-sample", lambda: sb.instability_onset(_model(), "speed", 0.0, 60.0, samples=1),
         ["samples = 1", "integer >= 2"]),
    # before: ValueError 'P1 is 1x1 and P2 is 2x2: the shapes must agree' (not a StudyError)
    *[call(f"{name}-of-plants-of-other-sizes", lambda f=f: f(P1, P2),
           ["P1 has 1 output(s) and 1 input(s), P2 has 2 and 2", "as many outputs and as many inputs"])
      for name, f in (("nugap", sb.nugap), ("gap", sb.gap), ("directed_gap", sb.directed_gap))],
    call("robustly_stable-of-plants-of-other-sizes", lambda: sb.robustly_stable(P1, P2, K1), ["P2 has 2 and 2"]),
    # before: ValueError 'array must not contain infs or NaNs' or LinAlgError, naming no argument
    *[call(f"{name}-with-a-nan-entry", lambda f=f: f(P1, NAN), ["P2 has a NaN or infinite entry in its A matrix"])
      for name, f in (("nugap", sb.nugap), ("gap", sb.gap), ("directed_gap", sb.directed_gap))],
    # before: nugap hung (an infinite entry in B)
    call("nugap-with-an-infinite-entry", lambda: sb.nugap(P1, INF), ["P2 has a NaN or infinite entry in its B"]),
    # before: LinAlgError 'SVD did not converge' (None read as a gain of NaN)
    call("nugap-of-none", lambda: sb.nugap(P1, None), ["P2 must be a python-control StateSpace", "got NoneType"]),
    call("stability_margin-of-a-nan-controller", lambda: sb.stability_margin(P1, [[np.nan]]),
         ["K has a NaN or infinite entry in its D matrix"]),
    call("certify_stability-of-a-nan-controller", lambda: sb.certify_stability(_model(), [[np.nan]], "speed", (0, 10)),
         ["K has a NaN or infinite entry"]),
    call("closed_loop_poles-of-a-nan-controller", lambda: sb.closed_loop_poles(P1, [[np.nan]]),
         ["K has a NaN or infinite entry"]),
    call("hinf_norm-with-a-nan-entry", lambda: sb.hinf_norm(NAN), ["system has a NaN or infinite entry in its A"]),
    call("h2_norm-with-a-nan-entry", lambda: sb.h2_norm(NAN), ["system has a NaN or infinite entry in its A"]),
    # before: python-control's "transfer function is non-proper; can't convert to StateSpace system"
    *[call(f"{name}-of-an-improper-transfer-function", f, ["is improper: entry (0, 0)", "numerator of degree 2"])
      for name, f in (("nugap", lambda: sb.nugap(P1, IMPROPER)), ("gap", lambda: sb.gap(P1, IMPROPER)),
                      ("hinf_norm", lambda: sb.hinf_norm(IMPROPER)),
                      ("stability_margin", lambda: sb.stability_margin(IMPROPER, K1)))],
    # before: ValueError 'sign must be ...' (not a StudyError); True was taken for +1
    *[call(f"stability_margin-sign-{sign!r}", lambda sign=sign: sb.stability_margin(P1, K1, sign=sign),
           [f"sign = {sign!r}", "must be -1 (u = -K y) or +1 (u = +K y)"]) for sign in (0, 2, "-", True)],
    # before: the poles of the loop with u = 5 K y, and a certificate for the loop with u = 0
    call("closed_loop_poles-sign-5", lambda: sb.closed_loop_poles(P1, K1, sign=5), ["sign = 5"]),
    call("certify_stability-sign-0", lambda: sb.certify_stability(_model(), K1, "speed", (0, 10), sign=0),
         ["sign = 0"]),
    # before: ValueError 'tol must lie in (0, 0.1)'
    # before: count = 0 and -1 gave one mode, 2.5 two and '3' three, without a word
    *[call(f"modes-count-{count!r}", lambda count=count: _model().modes(count=count),
           [f"count = {count!r}", "a whole number of modes >= 1"]) for count in (0, -1, 2.5, "3")],
    # before: AttributeError 'ParametricSystem' object has no attribute 'is_gyroscopic_conservative'
    call("eigenmodes-of-a-parametric-model", lambda: sb.eigenmodes(_model()),
         ["system must be a SecondOrderSystem", "got ParametricSystem"]),
    # before: ValueError 'negative dimensions are not allowed'; count 0 an empty result
    *[call(f"sweep-count-{count}", lambda count=count: _model().sweep("speed", [1.0, 2.0], count=count),
           [f"count = {count}"]) for count in (0, -1)],
    # before: a TypeError (iteration over a 0-d array), ValueError of numpy, or an empty data set
    *[call(f"sweep-values-{name}", lambda values=values: sb.sweep(_model(), "speed", values),
           [f"values = {shown} for speed", "a non-empty sequence of numbers"])
      for name, values, shown in (("scalar", 5.0, "5.0"), ("none", None, "None"), ("empty", [], "[]"),
                                  ("nested", [[1, 2], [3, 4]], "[[1, 2], [3, 4]]"), ("words", ["a"], "['a']"))],
    # before: workers 0 and -1 ran as 1
    call("sweep-workers-0", lambda: _model().sweep("speed", [1.0, 2.0], workers=0), ["workers = 0", ">= 1"]),
    # before: accepted; build_model(Blade(), discretisation=Discretisation(terms=10**6)) then ran for hours
    call("discretisation-terms-beyond-range", lambda: sb.Discretisation(terms=10**6),
         ["discretisation.terms = 1000000", "allowed range is [1, 400]"]),
    call("discretisation-plate-terms-beyond-range", lambda: sb.Discretisation(terms=(100, 100)),
         ["discretisation.terms = (100, 100)", "terms_x * terms_y <= 2500"]),
    call("directed_gap-tol-0", lambda: sb.directed_gap(P1, P1, tol=0.0), ["tol = 0.0", "(0, 0.1)"]),
    # before: AttributeError 'StateSpace' object has no attribute 'system'
    *[call(f"{name}-of-a-bare-statespace", lambda f=f: f(sb.plant(_model())),
           ["GP must be a GeneralizedPlant", "sawblade.generalized_plant(model)", "got StateSpace"])
      for name, f in (("lower_lft", lambda G: sb.lower_lft(G, K1)), ("h2", sb.h2), ("hinf", sb.hinf))],
    call("lower_lft-negative-size", lambda: sb.lower_lft(_negative_size(), K1), ["GP.controls = -1", "integer >= 0"]),
    # before: AttributeError ('StateSpace' object has no attribute 'parameter_key', 'actuators', 'at', ...)
    *[call(f"{name}-of-a-statespace", lambda f=f: f(P1), [f"{arg} must be a ParametricSystem", "sawblade.build_model",
                                                          "got StateSpace"])
      for name, arg, f in (("certify_stability", "system", lambda S: sb.certify_stability(S, K1, "speed", (0, 10))),
                           ("certify_schedule", "system", lambda S: sb.certify_schedule(S, None)),
                           ("plant", "model", sb.plant), ("generalized_plant", "model", sb.generalized_plant),
                           ("critical_speed", "model", sb.critical_speed),
                           ("instability_onset", "model", lambda S: sb.instability_onset(S, "speed", 0.0, 1.0)),
                           ("sweep", "model", lambda S: sb.sweep(S, "speed", [1.0])),
                           ("simulate_ramp", "model", lambda S: sb.simulate_ramp(S, sb.SpeedRamp(0.0, 10.0, 1.0))))],
    call("certify_schedule-of-a-statespace-controller", lambda: sb.certify_schedule(_model(), K1),
         ["K must be a ScheduledController", "got StateSpace"]),
    # before: AttributeError ('dict' object has no attribute 'controller', 'ramp', 'actuators')
    *[call(f"{name}-of-a-dict", lambda f=f: f({"blade": {}}), ["study must be a Study", "sawblade.load_study(path)",
                                                              "got dict"])
      for name, f in (("design", sb.design), ("analyse", lambda s: sb.analyse(s, K1)),
                      ("run_study", lambda s: sb.run_study(s, "out")),
                      ("robustness_grid", lambda s: sb.robustness_grid(s, {"K": K1}, None)))],
    # before: AttributeError 'dict' object has no attribute 'model' ('speed', 'name', 'validate_on')
    *[call(f"build_model-{name}-a-dict", lambda kwargs=kwargs: sb.build_model(**{"blade": sb.Blade(), **kwargs}),
           [expect, "got dict"])
      for name, kwargs, expect in (
          ("blade", {"blade": {"span": 0.8}}, "blade must be a Blade (sawblade.Blade(...))"),
          ("operation", {"operation": {"tension": 300.0}}, "operation must be an Operation"),
          ("actuator", {"actuators": [{"at": 0.3}]}, "actuators[0] must be an Actuator"),
          ("load", {"loads": [{"kind": "spring", "value": 1.0}]}, "loads[0] must be a Load"))],
    call("build_model-one-actuator-not-in-a-sequence",
         lambda: sb.build_model(sb.Blade(), actuators=sb.Actuator(at=0.3)),
         ["actuators must be a sequence of Actuator", "got Actuator"]),
    call("PlateSystem-guide-a-dict", lambda: sb.PlateSystem(sb.Blade("plate", 0.8, 0.25, 1.5e-3), guides=[{"at": 0.1}]),
         ["guides[0] must be a Guide", "got dict"]),
    # before: ValueError 'cannot reshape array of size 9 into shape (8,newaxis)'; a 2 x 8 G was silently reshaped
    # to 8 x 2 (a wrong noise model); a string weight: ValueError 'could not convert string to float'
    *[call(f"lqg-noise_input-{label}", lambda G=G: sb.lqg(_lqg()[0], 1.0, noise_input=G), expect)
      for label, G, expect in (
          ("3x3", np.ones((3, 3)), ["noise_input: shape (3, 3)", "expected (8, q)"]),
          ("2x8", np.ones((2, 8)), ["noise_input: shape (2, 8)", "one row per state of P"]),
          ("word", "x", ["noise_input = 'x'", "matrix of numbers"]),
          ("nan", np.full((8, 1), np.nan), ["noise_input: entries must be finite"]))],
    call("lqg-control_weight-word", lambda: sb.lqg(_lqg()[0], 1.0, control_weight="x"),
         ["control_weight = 'x'", "expected a number"]),
    # before: ValueError "could not convert string to float: 'fast'"; NaN: 'the model overflows double precision in
    # its coriolis term'; a negative speed or eta = 2 (outside Operation's ranges) were computed
    *[call(f"plant-{name}-{label}", lambda name=name, value=value: sb.plant(_model(), **{name: value}), expect)
      for name, label, value, expect in (
          ("speed", "word", "fast", ["speed = 'fast': expected a number"]),
          ("speed", "nan", float("nan"), ["speed = nan: must be a finite number in [0, 100000]"]),
          ("speed", "negative", -1.0, ["speed = -1 m/s: allowed range is [0, 100000] m/s"]),
          ("eta", "2", 2.0, ["eta = 2: allowed range is [0, 1]"]),
          ("tension", "none", None, ["tension = None: expected a number"]))],
    # before: numpy's 'need at least one array to concatenate'; a negative speed was solved, tolerance = 2 kept
    # no vector and then failed in the projection
    *[call(f"reduced-{label}", lambda args=args: _model().reduced(*args[:1], **args[1]), expect)
      for label, args, expect in (
          ("no-samples", ([], {}), ["samples = []", "1 or more values of 'speed'"]),
          ("word", (["x"], {}), ["samples[0] = 'x': expected a number"]),
          ("negative-speed", ([-5.0], {}), ["samples[0] = -5 m/s: allowed range is [0, 100000] m/s"]),
          ("tolerance-2", ([0.0, 30.0], {"tolerance": 2}), ["tolerance = 2", "[0, 1)"]),
          ("count-0", ([0.0], {"count": 0}), ["count = 0", "whole number of modes"]))],
    call("modes-at-an-infinite-tension", lambda: _model().modes(4, tension=float("inf")),
         ["tension = inf: must be a finite number in [-1e+12, 1e+12]"]),
    # before: ValueError 'array must not contain infs or NaNs'; tol = -1 was used as given
    *[call(f"hinf_norm-tol-{tol}", lambda tol=tol: sb.hinf_norm(P1, tol=tol), [f"tol = {shown}", "(0, 0.1)"])
      for tol, shown in ((float("nan"), "nan"), (-1.0, "-1"))],
    # before: ValueError "could not convert string to float: 'x'"; tolerance 0 or NaN was used as given
    *[call(f"hinf-{name}-{value!r}", lambda name=name, value=value: sb.hinf(sb.generalized_plant(_model()),
                                                                           **{name: value}), expect)
      for name, value, expect in (("factor", "x", ["factor = 'x': expected a number"]),
                                  ("gamma", "x", ["gamma = 'x': expected a number"]),
                                  ("tolerance", 0.0, ["tolerance = 0: allowed range is (0, 1)"]),
                                  ("tolerance", float("nan"), ["tolerance = nan", "(0, 1)"]))],
    call("rate_feedback-gain-word", lambda: sb.rate_feedback(_lqg()[0], "x"), ["gain = 'x'", "one number or 1"]),
    # before: TypeError "'<' not supported between instances of 'int' and 'str'"
    call("gap-tol-word", lambda: sb.gap(P1, P1, tol="x"), ["tol = 'x'", "(0, 0.1)"]),
    # before: TypeError 'expected str, bytes or os.PathLike object, not NoneType'
    call("load_json-none", lambda: sb.load_json(None), ["None: expected the path of a controller file"]),
    # before: AttributeError 'numpy.ndarray' object has no attribute 'poles'; TypeError from python-control
    call("loop_margins-of-a-2x2-gain", lambda: sb.loop_margins(P1, np.ones((2, 2))),
         ["the controller has 2 inputs and 2 outputs; the plant has 1 measurements"]),
    call("loop_margins-of-none", lambda: sb.loop_margins(P1, None), ["K must be a python-control StateSpace"]),
    # sizes bounded before anything is allocated or solved (before: each ran for minutes to hours)
    call("sweep-a-million-values", lambda: _model().sweep("speed", np.linspace(0.0, 1.0, 10**6)),
         ["values for speed: 1000000 values", "at most 20001"]),
    call("instability_onset-a-billion-samples", lambda: sb.instability_onset(_model(), "speed", 0.0, 1.0,
                                                                             samples=10**9),
         ["samples = 1000000000", "at most 20001"]),
    call("simulate_ramp-a-billion-frozen-points", lambda: sb.simulate_ramp(_model(), sb.SpeedRamp(0.0, 10.0, 0.01),
                                                                           frozen_points=10**9),
         ["frozen_points = 1000000000: allowed range is [2, 20001]"]),
    call("build_model-degree-a-million", lambda: sb.build_model(sb.Blade(), degrees=[10**6]),
         ["degrees = [1000000]: 999999 terms", "at most 400"]),
    call("frequency_response-ten-million-frequencies", lambda: _model().frequency_response(np.ones(10**7)),
         ["omega: 10000000 frequencies", "at most 100000"]),
    # before: a response of NaN; IndexError 'index 5 is out of bounds'; ValueError 'invalid literal for int()'
    call("frequency_response-nan", lambda: _model().frequency_response([1.0, np.nan]),
         ["omega: frequencies must be finite", "index 1"]),
    call("frequency_response-input-5", lambda: _model().frequency_response([1.0], inputs=[5]),
         ["inputs = [5]", "indices in [0, 0]"]),
    call("build_model-degrees-word", lambda: sb.build_model(sb.Blade(), degrees="x"), ["degrees = 'x'", "whole degrees"]),
    # before: ValueError "could not convert string to float: 'x'", IndexError 'list index out of range'; a point
    # beyond the span (5 m on a 0.8 m blade) or NaN entered the plant's matrices as given
    *[call(f"generalized_plant-{name}-{label}", lambda name=name, value=value: sb.generalized_plant(
        _model(), **{name: value}), expect)
      for name, label, value, expect in (
          ("disturbances", "word", "x", ["disturbances = 'x': expected a non-empty sequence of positions"]),
          ("disturbances", "empty", [], ["disturbances = []"]),
          ("disturbances", "beyond-the-span", [5.0], ["disturbances[0] = 5: allowed range is [0, 0.8]"]),
          ("performance", "nan", [np.nan], ["performance[0] = nan: must be a finite number in [0, 0.8]"]))],
    call("generalized_plant-no-disturbance-points", lambda: sb.generalized_plant(sb.build_model(sb.Blade())),
         ["needs disturbance points", "no disturbances and no actuators"]),
    call("simulate_ramp-performance-beyond-the-span", lambda: sb.simulate_ramp(
        _model(), sb.SpeedRamp(0.0, 10.0, 0.01), performance=[5.0]), ["performance[0] = 5", "[0, 0.8]"]),
    # before: ValueError "could not convert string to float: 'x'", 'too many values to unpack (expected 2)'
    *[call(f"certify_stability-interval-{label}", lambda interval=interval: sb.certify_stability(
        _model(), K1, "speed", interval), [f"interval = {shown} for speed", "expected (start, stop), two numbers"])
      for label, interval, shown in (("word", "x", "'x'"), ("three", (0, 1, 2), "(0, 1, 2)"))],
    # before: ValueError "could not convert string to float"; a NaN amplitude was simulated (NaN responses);
    # TypeError 'SeedSequence expects int or sequence of ints'
    *[call(f"simulate_ramp-{name}-{value!r}", lambda name=name, value=value: sb.simulate_ramp(
        _model(), sb.SpeedRamp(0.0, 10.0, 0.01), **{name: value}), expect)
      for name, value, expect in (("amplitude", float("nan"), ["amplitude = nan: must be a finite number"]),
                                  ("amplitude", "x", ["amplitude = 'x': expected a number"]),
                                  ("seed", "x", ["seed = 'x': must be an integer >= 0"]))],
    # before: ValueError "could not convert string to float: 'x'"; a breakpoint or observed point beyond the span
    # or NaN was taken as given; load_study(None): TypeError 'expected str, bytes or os.PathLike object'
    *[call(f"build_model-{name}-{label}", lambda name=name, value=value: sb.build_model(sb.Blade(), **{name: value}),
           expect)
      for name, label, value, expect in (
          ("breakpoints", "word", "x", ["breakpoints = 'x': expected a sequence of positions"]),
          ("breakpoints", "beyond-the-span", [5.0], ["breakpoints[0] = 5: allowed range is [0, 0.9]"]),
          ("observed", "nan", [np.nan], ["observed[0] = nan: must be a finite number in [0, 0.9]"]))],
    call("load_study-none", lambda: sb.load_study(None), ["None: expected the path of a study file"]),
    # before: a sweep at a negative speed or eta = 2 was computed (model.at refuses them)
    *[call(f"sweep-{key}-out-of-range", lambda key=key, values=values: sb.sweep(_model(), key, values),
           [f"values for {key}: {key} = {shown}: allowed range is {allowed}"])
      for key, values, shown, allowed in (("speed", [-1.0, 1.0], "-1", "[0, 100000]"), ("eta", [0.0, 2.0], "2", "[0, 1]"))],
    # before: order 0 and the full order 8 were accepted, a "reduction" to a static gain or to the controller itself
    *[call(f"reduce_controller-order-{order}", lambda order=order: sb.reduce_controller(*_lqg(), order),
           [f"order = {order}", "must lie in [1, 7] (below the full order 8)"]) for order in (0, 8)],
]


def _negative_size():
    """A generalised plant whose sizes add up to its system's inputs and outputs, one of them negative."""
    from sawblade.plant import GeneralizedPlant

    GP = sb.generalized_plant(_model())
    return GeneralizedPlant(GP.system, GP.exogenous + 1, -1, GP.performance, GP.measurements)


def _lqg():
    """The plant of :func:`_model` and an 8-state LQG controller that stabilises it."""
    P = sb.plant(_model())
    return P, sb.lqg(P, 1.0)


def _model():
    blade = sb.Blade(span=0.8)
    return sb.build_model(blade, sb.Operation(tension=300.0, speed=10.0), actuators=[sb.Actuator(at=0.3)],
                          sensors=[sb.Sensor(at=0.3)], discretisation=sb.Discretisation(terms=4))


@pytest.mark.parametrize("f, expect", CASES)
def test_bad_argument_is_a_one_line_study_error(f, expect):
    with pytest.raises(StudyError) as info:
        f()
    message = str(info.value)
    assert "\n" not in message and len(message) < 1000, message
    for text in expect:
        assert text in message, (text, message)


def _a_file(tmp_path):
    (tmp_path / "file").write_text("x")
    return tmp_path / "file"


def _notes(tmp_path, name):
    (tmp_path / name).write_text("my notes")
    return tmp_path / name


PATH_CASES = [
    # before: IsADirectoryError from os.replace, after the controller was serialised
    (lambda d: sb.export_json(K1, d, "lqg", {}), ["path = ", "is a folder; expected a file name"]),
    (lambda d: sb.export_json(K1, d / "missing" / "K.json", "lqg", {}), ["no such folder", "missing"]),
    (lambda d: sb.export_json(K1, _a_file(d) / "K.json", "lqg", {}), ["is a file, not a folder"]),
    # before: ValueError 'dictionary update sequence element #0 ...', AttributeError 'StateSpace' ... 'to_dict'
    (lambda d: sb.export_json(K1, d / "K.json", "lqg", "x"), ["settings = 'x'", "expected a dict"]),
    (lambda d: sb.export_json(K1, d / "K.json", "lqg", {}, schedule=K1), ["schedule = ", "ScheduledController"]),
    # before: a user's notes under the name were replaced by the controller (the command refused, the library not)
    (lambda d: sb.export_json(K1, _notes(d, "notes"), "lqg", {}),
     ["path = ", "notes'", "exists and is not a controller file"]),
    # before: FileExistsError (a file where the folder goes) and NotADirectoryError (a folder below a file)
    (lambda d: sb.run_study(sb.load_study("examples/narrow_rig.toml"), _a_file(d)),
     ["out_dir = ", "file'", "is a file, or lies in one; expected a folder"]),
    (lambda d: sb.run_study(sb.load_study("examples/narrow_rig.toml"), _a_file(d) / "out"),
     ["out_dir = ", "is a file, or lies in one"]),
]


@pytest.mark.parametrize("f, expect", PATH_CASES)
def test_bad_output_path_is_a_one_line_study_error(f, expect, tmp_path):
    with pytest.raises(StudyError) as info:
        f(tmp_path)
    message = str(info.value)
    assert "\n" not in message, message
    for text in expect:
        assert text in message, (text, message)
    assert not any(p.name.endswith((".json", ".partial")) for p in tmp_path.rglob("*")), list(tmp_path.rglob("*"))
