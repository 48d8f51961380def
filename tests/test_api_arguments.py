"""Flags and counts given to the public Python API: a flag is True or False (numpy's bools too), never any object
read by its truth; a count of modes or points beyond what the model has is refused naming the argument, the value
and the allowed range, never cut to what there is without a word."""

import control as ct
import numpy as np
import pytest

import sawblade as sb
from sawblade.errors import StudyError
from sawblade.closedloop.limits import stability_limit
from sawblade.grid import Grid
from sawblade.control import simulate_sampled
from sawblade.closedloop.limit_convergence import refined_limit
from sawblade.lti import (balance, frequency_model, is_stable, matrices, maximise, modal_balanced, modal_scaled,
                          stability_slack, statespace, sweep_grid)
from sawblade.robust import chordal_distance
from sawblade.studies import parse_range

P1 = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
P2 = ct.ss([[-2.0]], [[1.0]], [[1.0]], [[0.0]])
A, B, C = np.array([[-1.0, 1.0], [0.0, -2.0]]), np.eye(2), np.eye(2)


def _model():
    return sb.build_model(sb.Blade(span=0.8), sb.Operation(tension=300.0, speed=10.0),
                          actuators=[sb.Actuator(at=0.3)], sensors=[sb.Sensor(at=0.3)],
                          discretisation=sb.Discretisation(terms=4))


def _study():
    return sb.load_study("examples/narrow_rig_control.toml")


#: (id, call with the flag set to ``value``, the flag's name); before, each took "no" (any truthy object) as True
FLAGS = [
    ("h2_norm-modal", lambda value: sb.h2_norm(P1, modal=value), "modal"),
    ("nugap-return_frequency", lambda value: sb.nugap(P1, P2, return_frequency=value), "return_frequency"),
    ("directed_gap-full_output", lambda value: sb.directed_gap(P1, P2, full_output=value), "full_output"),
    ("eigenmodes-with_vectors", lambda value: sb.eigenmodes(_model().at(), with_vectors=value), "with_vectors"),
    ("model.modes-with_vectors", lambda value: _model().modes(with_vectors=value), "with_vectors"),
    ("generalized_plant-energy", lambda value: sb.generalized_plant(_model(), energy=value), "energy"),
    ("simulate_ramp-keep_states", lambda value: sb.simulate_ramp(_model(), "speed=10:20:0.1", keep_states=value),
     "keep_states"),
    ("balance-scaling", lambda value: balance(A, B, C, scaling=value), "scaling"),
    ("modal_balanced-blocks", lambda value: modal_balanced(A, B, C, blocks=value), "blocks"),
    ("modal_scaled-transform", lambda value: modal_scaled(A, B, C, transform=value), "transform"),
    ("matrices-continuous", lambda value: matrices(P1, continuous=value), "continuous"),
    ("parse_range-integer", lambda value: parse_range("1:3", integer=value), "integer"),
    ("Load.unit-plate", lambda value: sb.Load(kind="spring", value=1.0, at=0.2).unit(plate=value), "plate"),
    *[(f"robustness_grid-{name}", lambda value, name=name: sb.robustness_grid(
        _study(), {"K": ct.ss([], [], [], [[0.0]])}, Grid(("speed",), ([10.0],)), **{name: value}), name)
      for name in ("margin", "nugap", "peak")],
]

#: (id, call with ``progress`` set to ``value``): a bool, None or a title; before, 0 or [] read as False, 1 as True
PROGRESS = [
    ("sweep", lambda value: sb.sweep(_model(), "speed", [0.0, 10.0], progress=value)),
    ("model.sweep", lambda value: _model().sweep("speed", [0.0, 10.0], progress=value)),
    ("gap", lambda value: sb.gap(P1, P2, progress=value)),
    ("directed_gap", lambda value: sb.directed_gap(P1, P2, progress=value)),
    ("simulate_ramp", lambda value: sb.simulate_ramp(_model(), "speed=10:20:0.1", progress=value)),
    ("run_study", lambda value: sb.run_study(_study(), "/nonexistent-sawblade-out", progress=value)),
]


@pytest.mark.parametrize("call, name", [pytest.param(f, n, id=i) for i, f, n in FLAGS])
@pytest.mark.parametrize("value", ["no", 1, 0, None, [True]], ids=["str", "one", "zero", "none", "list"])
def test_a_flag_that_is_not_a_bool_is_refused_naming_it(call, name, value):
    with pytest.raises(StudyError) as info:
        call(value)
    message = str(info.value)
    assert message == f"{name} = {value!r}: expected True or False", message


@pytest.mark.parametrize("call", [pytest.param(f, id=i) for i, f, _ in FLAGS if i in
                                  ("h2_norm-modal", "nugap-return_frequency", "matrices-continuous")])
def test_numpy_bools_are_flags(call):
    assert np.all(np.asarray(call(np.bool_(True)), dtype=object) == np.asarray(call(True), dtype=object))


@pytest.mark.parametrize("call", [pytest.param(f, id=i) for i, f in PROGRESS])
@pytest.mark.parametrize("value", [1, 0, [], 2.5], ids=["one", "zero", "empty-list", "float"])
def test_a_progress_that_is_not_a_bool_none_or_title_is_refused(call, value):
    with pytest.raises(StudyError) as info:
        call(value)
    assert str(info.value) == f"progress = {value!r}: expected True or False, None or a title (a str)"


def test_a_progress_title_is_still_taken():
    assert sb.gap(P1, P2, progress="a title") == sb.gap(P1, P2, progress=False)


def _rig():
    return sb.load_study("examples/narrow_rig.toml").model()


#: (id, call with the count ``value``, the argument's name): before, each cut 10**9 to what the model has
COUNTS = [
    ("model.modes", lambda model, value: model.modes(value), "count"),
    ("eigenmodes", lambda model, value: sb.eigenmodes(model.at(), value), "count"),
    ("model.sweep", lambda model, value: model.sweep("speed", [0.0, 1.0], count=value), "count"),
    ("sweep", lambda model, value: sb.sweep(model, "speed", [0.0, 1.0], count=value), "count"),
    ("model.stationary_modes", lambda model, value: model.stationary_modes(value), "count"),
    ("model.modal", lambda model, value: model.modal(value), "count"),
    ("model.reduced", lambda model, value: model.reduced([0.0], value), "count"),
    ("instability_onset", lambda model, value: sb.instability_onset(model, "speed", 0.0, 10.0, count=value), "count"),
]


@pytest.mark.parametrize("call, name", [pytest.param(f, n, id=i) for i, f, n in COUNTS])
def test_a_count_beyond_the_models_modes_is_refused(call, name):
    model = _rig()
    with pytest.raises(StudyError) as info:
        call(model, 10**9)
    assert str(info.value) == f"{name} = 1000000000: allowed range is [1, {model.size}] (the model's modes)"
    call(model, model.size)   # all of them: still given


def test_a_root_locus_count_beyond_what_there_is_is_refused():
    """Open loop: the model's modes; closed loop: the loop's eigenvalues of frequency >= 0 at the first value.
    Before, both were cut to what there is; a fractional count was cut to a whole one (2.5 tracked 2)."""
    from sawblade.closedloop.limits import root_locus

    model = _model()
    with pytest.raises(StudyError, match=r"^count = 1000000000: allowed range is \[1, 4\] \(the model's modes\)$"):
        root_locus(model, "speed", [0.0, 1.0], count=10**9)
    with pytest.raises(StudyError, match=r"^count = 2.5: must be a whole number of modes >= 1"):
        root_locus(model, "speed", [0.0, 1.0], count=2.5)
    K = ct.ss([[-100.0]], [[1.0]], [[100.0]], [[0.0]])
    with pytest.raises(StudyError, match=r"^count = 1000000000: allowed range is \[1, 5\] \(the loop's eigenvalues "
                                         r"of frequency >= 0 at speed = 0\)$"):
        root_locus(model, "speed", [0.0, 1.0], K, count=10**9)
    assert root_locus(model, "speed", [0.0, 1.0])["growth_rate"].shape == (2, 4)   # default 8: all 4 there are


@pytest.mark.parametrize("values, start", [
    ([], "values = [] for speed: expected a non-empty sequence"),             # before: ValueError of min()
    ([[0.0, 1.0]], "values = [[0.0, 1.0]] for speed: expected a non-empty"),  # before: TypeError
    (np.zeros(10**6), "values for speed: 1000000 values; allowed: at most 20001"),   # before: all solved
    ([-1.0], "values for speed: speed = -1: allowed range is [0, "),           # as a sweep says
])
def test_a_root_locus_takes_the_values_a_sweep_takes(values, start):
    from sawblade.closedloop.limits import root_locus

    with pytest.raises(StudyError) as info:
        root_locus(_model(), "speed", values)
    assert str(info.value).startswith(start), str(info.value)


def test_sweep_points_bounds_its_count_before_it_allocates():
    """Before: count = 10**9 asked numpy for 30 GB (MemoryError), and a count above what the solver gives an
    IndexError from the tracking."""
    from sawblade.sweep import sweep_points

    def solve(value):
        return np.array([1j, 2j, 3j]) * (1.0 + value), np.eye(3)

    with pytest.raises(StudyError, match=r"^count = 1000000000: allowed range is \[1, 2500\]"):
        sweep_points(solve, [0.0, 1.0], 10**9)
    with pytest.raises(StudyError, match=r"^count = 4: allowed range is \[1, 3\] \(the eigenvalues solve gives"):
        sweep_points(solve, [0.0, 1.0], 4)
    with pytest.raises(StudyError, match=r"^workers = 2.5: must be a whole number >= 1"):
        sweep_points(solve, [0.0, 1.0], 3, workers=2.5)
    assert sweep_points(solve, [0.0, 1.0], 3).shape == (2, 3)


def test_the_command_lines_modes_still_give_all_the_model_has():
    """``--modes`` goes up to MAX_MODES whatever the model (the documented contract of the command line): the
    studies' functions behind it give all the model's modes for more, as before."""
    from sawblade.studies import modes_summary, sweep_study

    study = sb.load_study("examples/narrow_rig.toml")
    size = study.model().size
    assert len(modes_summary(study.model(), 1000)[0]["eigenvalues"]) == size
    assert sweep_study(study, "speed", [0.0, 1.0], 1000)["growth_rate"].shape == (2, size)


def _sampled():
    from sawblade.control import discretise

    return discretise(ct.ss([[-10.0]], [[1.0]], [[10.0]], [[0.0]]), 1000.0)


#: (id, call, the message's start): before, each gave a raw exception or a silent number
ARGUMENTS = [
    # before: MemoryError (numpy asked for 7 PiB)
    ("simulate_sampled-a-duration-of-1e12-s", lambda: simulate_sampled(
        _model(), _sampled(), 1e12), "duration = 1e+12 s: 3000000000000000 fine steps of 0.000333333 s (allowed: at "
                                     "most 1000000"),
    # before: TypeError of numpy's SeedSequence
    ("simulate_sampled-a-word-for-a-seed", lambda: simulate_sampled(
        _model(), _sampled(), 0.01, noise_seed="x"), "noise_seed = 'x': expected an integer >= 0"),
    # before: NaN and -1 ended the bisection at once, 0 could bisect for ever
    *[(f"instability_onset-rtol-{value}", lambda value=value: sb.instability_onset(_model(), "speed", 0.0, 10.0,
                                                                                 rtol=value), f"rtol = {value:g}: ")
      for value in (float("nan"), -1.0, 0.0)],
    # before: taken without a word (margin = nan: 'stable over the range'; samples = 2.5 scanned 2 points)
    ("stability_limit-a-tolerance-of-nan", lambda: stability_limit(
        _model(), "speed", upper=60.0, tolerance=float("nan")), "tolerance = nan: must be a finite"),
    ("stability_limit-a-margin-of-nan", lambda: stability_limit(
        _model(), "speed", upper=60.0, margin=float("nan")), "margin = nan: must be a finite"),
    ("stability_limit-2.5-samples", lambda: stability_limit(
        _model(), "speed", upper=60.0, samples=2.5), "samples = 2.5: expected an integer in [2, "),
    # before: taken (NaN too) and left unused: the ramp's disturbance is an impulse
    ("simulate_ramp-a-frequency-of-nan", lambda: sb.simulate_ramp(_model(), "speed=10:20:0.1", frequency=float("nan")),
     "frequency = nan: must be a positive finite number"),
    ("simulate_ramp-a-frequency-without-a-sinusoid", lambda: sb.simulate_ramp(_model(), "speed=10:20:0.1",
                                                                              frequency=100.0),
     "frequency = 100 rad/s: it forces a sinusoidal disturbance, and this ramp has none"),
    # before: a distance of 0 at NaN; a ValueError for a word; an IndexError for a matrix
    ("chordal_distance-at-nan", lambda: chordal_distance(P1, P2, [float("nan")]),
     "omega: frequencies must be finite or +inf"),
    ("chordal_distance-at-a-word", lambda: chordal_distance(P1, P2, "x"), "omega = 'x': expected frequencies"),
    ("chordal_distance-at-a-matrix", lambda: chordal_distance(P1, P2, np.ones((2, 2))), "omega: shape (2, 2)"),
    # before: 0 gave a grid of 3 points, NaN a ValueError, 10**9 a MemoryError
    *[(f"sweep_grid-{value}-points-per-decade", lambda value=value: sweep_grid([-1.0], points_per_decade=value),
       f"points_per_decade = {value!r}: ") for value in (0, float("nan"), 10**9)],
    # before: numpy's broadcasting ValueError or IndexError; a D of another size gave a response of its shape
    ("frequency_model-A-not-square", lambda: frequency_model(np.ones((2, 3)), B, C, np.zeros((2, 2))),
     "frequency_model: A is 2 x 3; expected a square matrix"),
    ("frequency_model-B-of-3-rows", lambda: frequency_model(A, np.ones((3, 2)), C, np.zeros((2, 2))),
     "frequency_model: B is 3 x 2; expected 2 rows"),
    ("frequency_model-a-1-D-B", lambda: frequency_model(A, np.ones(2), C, np.zeros((2, 2))),
     "frequency_model: B is a 1-D array of 2; expected 2 rows"),
    ("frequency_model-C-of-3-columns", lambda: frequency_model(A, B, np.ones((2, 3)), np.zeros((2, 2))),
     "frequency_model: C is 2 x 3; expected 2 columns"),
    ("frequency_model-D-of-another-size", lambda: frequency_model(A, B, C, np.zeros((1, 2))),
     "frequency_model: D is 1 x 2; expected 2 x 2 (p x m"),
    # before: python-control's ControlDimension
    ("statespace-A-not-square", lambda: statespace(np.ones((2, 3)), B, C, np.zeros((2, 2))),
     "statespace: A is 2 x 3; expected a square matrix"),
    ("statespace-D-of-another-size", lambda: statespace(A, B, C, np.zeros((3, 3))),
     "statespace: D is 3 x 3; expected 2 x 2"),
    # before: numpy's ValueError (zero-size array), and (nan, nan) for a NaN
    ("maximise-an-empty-grid", lambda: maximise(np.abs, []), "grid: no frequencies"),
    ("maximise-a-nan-in-the-grid", lambda: maximise(np.abs, [1.0, float("nan")]), "grid: frequencies must be finite"),
    # before: numpy's ValueError (complex() arg is a malformed string)
    ("stability_slack-a-string", lambda: stability_slack("abc"), "poles = 'abc': expected eigenvalues"),
    ("stability_slack-a-string-scale", lambda: stability_slack([-1.0], "x"), "scale = 'x': expected a number"),
    # before: NaN made every pole unstable, a negative scale narrowed the band past the axis (a pole at +1e-14 stable)
    ("is_stable-a-scale-of-nan", lambda: is_stable([-1.0], float("nan")), "scale = nan: must be a finite number"),
    ("is_stable-a-negative-scale", lambda: is_stable([1e-14], -1e6), "scale = -1e+06: allowed range is [0, inf)"),
    ("is_stable-a-nan-among-the-scales", lambda: is_stable([-1.0, -2.0], [1.0, float("nan")]),
     "scale: nan at index 1; allowed range is [0, inf)"),
    # before: a bare ValueError for an infinite limit, NaN or out-of-range arguments taken
    *[(f"refined_limit-{name}-{value}", lambda name=name, value=value: refined_limit(
        _model(), "speed", None, **{**{"limit": 30.0, "lower": 0.0, "upper": 60.0}, name: value}),
       f"{name} = {value:g}") for name, value in (("limit", float("inf")), ("limit", float("nan")), ("limit", 70.0),
                                                 ("tolerance", float("nan")), ("tolerance", 0.0),
                                                 ("margin", -1.0), ("threshold", 0.0), ("upper", float("nan")))],
    ("refined_limit-upper-below-lower", lambda: refined_limit(_model(), "speed", None, 30.0, 60.0, 0.0),
     "refined_limit: upper = 0 must exceed lower = 60"),
]


@pytest.mark.parametrize("call, start", [pytest.param(f, s, id=i) for i, f, s in ARGUMENTS])
def test_bad_arguments_of_control_robust_and_lti_are_one_line_errors(call, start):
    with pytest.raises(StudyError) as info:
        call()
    assert str(info.value).startswith(start) and "\n" not in str(info.value), str(info.value)


def test_chordal_distance_still_takes_infinity_and_scalars():
    both = chordal_distance(P1, P2, [1.0, np.inf])
    assert both[1] == 0.0 and chordal_distance(P1, P2, 1.0) == both[0]


def test_loop_margins_of_a_static_gain_are_those_of_its_system():
    """Before: closed_loop_poles took K = [[1.0]], then ct.series failed on the list (a TypeError)."""
    gain = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    assert sb.loop_margins(P1, [[1.0]]) == sb.loop_margins(P1, gain)
    assert sb.loop_margins(P1, 1.0) == sb.loop_margins(P1, gain)


@pytest.mark.parametrize("call", [
    lambda: balance(A, B, C, method="x"), lambda: balance(A, B, C, method="tb01id", scaling=True),
    lambda: __import__("sawblade.lti.norms", fromlist=["x"]).hinf_norm_matrices(A, B, C, np.zeros((2, 2)), method="x"),
    lambda: __import__("sawblade.lti.norms", fromlist=["x"]).ContinuousLyapunov(A, method="x"),
], ids=["balance-method", "balance-scaling-with-tb01id", "hinf_norm_matrices-method", "ContinuousLyapunov-method"])
def test_a_methods_name_out_of_its_list_is_a_study_error(call):
    """Before, a bare ValueError (the command line's exit 1 and traceback, not its one-line exit 2)."""
    with pytest.raises(StudyError, match="method"):
        call()


def test_stabilising_gains_of_a_mimo_loop_is_a_study_error():
    """Before, a bare ValueError naming no size."""
    from sawblade.robust.margins import stabilising_gains

    plant = ct.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))
    with pytest.raises(StudyError, match=r"^stabilising_gains: P has 2 output\(s\) and 2 input\(s\), K 2 and 2: SISO"):
        stabilising_gains(plant, ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2)))


def test_valid_matrices_and_scales_are_taken_as_before():
    """python-control's leniency stays (a 1-D B or C, a scalar 0 for D); a scale per pole, numpy's too."""
    system = statespace(-np.eye(2), np.ones(2), np.ones(2), 0)
    assert system.B.shape == (2, 1) and system.C.shape == (1, 2) and system.D.shape == (1, 1)
    assert frequency_model(A, B, C, np.zeros((2, 2))).response([1.0]).shape == (1, 2, 2)
    assert maximise(lambda w: 1.0 / (1.0 + (w - 2.0) ** 2), [0.0, 1.0, 3.0, 4.0])[1] == pytest.approx(2.0)
    assert is_stable([-1.0, -2.0], [1.0, 2.0]) and is_stable([-1.0], np.float64(3.0)) and is_stable([], 0)
    assert is_stable([-1.0], np.asarray(2.0)) and not is_stable([0.0])
    assert np.allclose(stability_slack([-1.0, -2.0]), [1.0 - 1e-9, 2.0 - 2e-9])


def test_fit_modal_damping_fits_all_the_modes_of_a_model_with_fewer_than_its_default():
    """Before, the default of 4 modes was refused on a model of 2 (modes = 4: allowed range is [1, 2])."""
    from sawblade.validation import FITTED_MODES, MeasuredResponse, fit_modal_damping

    model = sb.build_model(sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3),
                           sb.Operation(tension=300.0, speed=0.0), actuators=[sb.Actuator(0.3)],
                           sensors=[sb.Sensor(0.3)], discretisation=sb.Discretisation(terms=2),
                           damping=sb.Damping(modal=(0.01, 0.02)))
    assert model.size == 2 < FITTED_MODES
    poles = model.modes(2).frequencies_rad_s
    omega = np.sort(np.concatenate([np.linspace(0.9 * p, 1.1 * p, 30) for p in poles]))
    measured = MeasuredResponse(omega, model.frequency_response(omega)[:, 0, 0])
    bare = sb.build_model(sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3),
                          sb.Operation(tension=300.0, speed=0.0), actuators=[sb.Actuator(0.3)],
                          sensors=[sb.Sensor(0.3)], discretisation=sb.Discretisation(terms=2))
    fit = fit_modal_damping(bare, measured)
    assert np.allclose(fit.damping_ratios, (0.01, 0.02), rtol=1e-3)
    with pytest.raises(StudyError, match=r"^modes = 4: allowed range is \[1, 2\]"):
        fit_modal_damping(bare, measured, modes=4)


def _rig_study():
    return sb.load_study("examples/narrow_rig_control.toml")


#: (id, call, what the message starts with, what it names): the studies layer called directly, not through a file;
#: before, each ended in a raw TypeError, AttributeError or OSError deep inside (or, for the grids, a wrong result)
STUDY_CALLS = [
    ("model-beam-terms-pair", lambda: _rig_study().model(terms=(3, 4)), None, "a beam takes one integer"),
    ("build_model-beam-terms-pair", lambda: sb.build_model(sb.Blade(span=0.8), sb.Operation(tension=300.0),
                                                           discretisation=sb.Discretisation(terms=(3, 4))),
     "discretisation.terms = [3, 4]", "[terms_x, terms_y] is for plates"),
    ("Grid-mismatched", lambda: Grid(("speed", "tension"), ([1.0],)), "Grid values = ", "one for each of names"),
    ("Grid-empty-axis", lambda: Grid(("speed",), ([],)), "speed = []", "non-empty"),
    ("Grid-nan", lambda: Grid(("speed",), ([float("nan")],)), "speed = [nan]", "finite"),
    ("Grid-no-names", lambda: Grid((), ()), "Grid names = ()", "non-empty"),
    ("Grid-str-names", lambda: Grid("speed", ([1.0],)), "Grid names = 'speed'", "tuple of parameter names"),
    ("Grid-int-name", lambda: Grid((3,), ([1.0],)), "Grid names = (3,)", "not a parameter name"),
    ("Grid-repeated-name", lambda: Grid(("speed", "speed"), ([1.0], [2.0])), "Grid names = ", "listed twice"),
    ("Grid-too-many-points", lambda: Grid(("speed", "tension"), (np.arange(1000.0), np.arange(1000.0))),
     "Grid: 1000000 points", "at most 100000"),
    ("Grid-axis-too-long", lambda: Grid(("speed",), (np.arange(30000.0),)), "speed: 30000 values", "at most 20001"),
    ("Grid-text-axis", lambda: Grid(("speed",), ("1:2:3",)), "speed = '1:2:3'", "Grid.from_axes"),
    ("robustness_grid-K-list", lambda: sb.robustness_grid(_rig_study(), [ct.ss([], [], [], [[0.0]])],
                                                          Grid(("speed",), ([10.0],))), "controllers = ", "dict"),
    ("robustness_grid-K-empty", lambda: sb.robustness_grid(_rig_study(), {}, Grid(("speed",), ([10.0],))),
     "controllers = {}", "non-empty dict"),
    ("robustness_grid-K-text", lambda: sb.robustness_grid(_rig_study(), {"K": "x"}, Grid(("speed",), ([10.0],))),
     "controller 'K' must be a state-space controller", "got str"),
    ("robustness_grid-path-int", lambda: sb.robustness_grid(_rig_study(), {"K": ct.ss([], [], [], [[0.0]])},
                                                            Grid(("speed",), ([10.0],)), path=3),
     "path = 3", "a str or os.PathLike"),
    ("run_study-out-int", lambda: sb.run_study(_rig_study(), 3), "out_dir = 3", "a str or os.PathLike"),
    ("run_study-out-empty", lambda: sb.run_study(_rig_study(), ""), "out_dir = ''", "expected a folder name"),
]


@pytest.mark.parametrize("call, start, names", [pytest.param(f, s, n, id=i) for i, f, s, n in STUDY_CALLS])
def test_the_studies_layer_called_directly_refuses_bad_arguments_in_one_line(call, start, names):
    with pytest.raises(StudyError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    if start is not None:
        assert message.startswith(start), message
    assert names in message, message


def test_a_grid_built_directly_holds_arrays_and_still_runs():
    """Lists were kept as they were given, and ``Grid.shape`` failed on them (``'list' has no attribute 'size'``)."""
    grid = Grid(["speed"], ([10.0, 20.0],))
    assert grid.names == ("speed",) and isinstance(grid.values[0], np.ndarray) and grid.shape == (2,)
    ds = sb.robustness_grid(_rig_study(), {"K": ct.ss([], [], [], [[0.0]])}, grid, progress=False)
    assert ds["stable"].shape[0] == 2


def _limit(**fields):
    from sawblade.study.spec import LimitSpec

    return LimitSpec(**{"title": "t", "over": "load.0.value", "lower": 0.0, "upper": 10.0, **fields})


def _ramp(**fields):
    from sawblade.study.spec import RampSpec

    return RampSpec(**{"title": "t", "start": 0.0, "stop": 40.0, "duration": 10.0, **fields})


def _grid(**fields):
    from sawblade.study.spec import GridSpec

    return GridSpec(**{"title": "t", "names": ("speed",), "values": ([0.0, 10.0],), **fields})


def _synthesis(**fields):
    from sawblade.study.spec import SynthesisSpec

    return SynthesisSpec(**{"title": "t", "controller": "lqg", "over": "speed", "values": (0.0, 10.0), **fields})


def _robustness(**fields):
    from sawblade.study.spec import Robustness

    return Robustness(**fields)


#: (id, a spec built directly with one nonsense field, words the message holds); before, each was taken as given
#: and ended in a traceback deep inside robustness_grid, limit_section or simulate_ramp, or a silent wrong result
SPEC_FIELDS = [
    ("limit-tolerance-0", lambda: _limit(tolerance=0.0), "robustness.limit.tolerance = 0: allowed range is [1e-15, 0.1]"),
    # below 1e-15 the narrowed bracket reaches neighbouring doubles and never meets its width: before, accepted
    ("limit-tolerance-below-rounding", lambda: _limit(tolerance=1e-300),
     "robustness.limit.tolerance = 1e-300: allowed range is [1e-15, 0.1]"),
    ("limit-tolerance-2", lambda: _limit(tolerance=2.0), "robustness.limit.tolerance = 2: allowed range"),
    ("limit-tolerance-nan", lambda: _limit(tolerance=float("nan")), "robustness.limit.tolerance = nan"),
    ("limit-samples-0", lambda: _limit(samples=0), "robustness.limit.samples = 0"),
    ("limit-samples-float", lambda: _limit(samples=2.5), "robustness.limit.samples = 2.5: expected an integer"),
    ("limit-locus-1", lambda: _limit(locus=1), "robustness.limit.locus = 1: a root locus needs at least 2"),
    ("limit-locus-negative", lambda: _limit(locus=-3), "robustness.limit.locus = -3"),
    ("limit-upper-below", lambda: _limit(upper=-1.0), "robustness.limit.upper = -1: must exceed lower = 0"),
    ("limit-upper-nan", lambda: _limit(upper=float("nan")), "robustness.limit.upper = nan"),
    ("limit-lower-text", lambda: _limit(lower="0"), "robustness.limit.lower = '0': expected a number"),
    ("limit-margin-negative", lambda: _limit(margin=-1.0), "robustness.limit.margin = -1: allowed range is [0,"),
    ("limit-over-unknown", lambda: _limit(over="blade.width"), "robustness.limit.over = 'blade.width'"),
    ("limit-convergence-text", lambda: _limit(convergence="no"), "robustness.limit.convergence"),
    ("limit-name", lambda: _limit(samples=1, name="robustness.limit[2]"), "robustness.limit[2].samples = 1"),
    ("ramp-duration-0", lambda: _ramp(duration=0.0), "ramp.duration = 0"),
    ("ramp-duration-nan", lambda: _ramp(duration=float("nan")), "ramp.duration = nan"),
    ("ramp-start-negative", lambda: _ramp(start=-5.0), "ramp.start = -5"),
    ("ramp-hold-negative", lambda: _ramp(hold=-1.0), "ramp.hold = -1.0: allowed range is [0, 10000] s"),
    ("ramp-intensity-0", lambda: _ramp(intensity=0.0), "ramp.intensity = 0.0: allowed range is (0,"),
    ("ramp-amplitude-nan", lambda: _ramp(amplitude=float("nan")), "ramp.amplitude = nan"),
    ("ramp-disturbance", lambda: _ramp(disturbance="noise"), "ramp.disturbance = 'noise': allowed values are"),
    ("ramp-modes-0", lambda: _ramp(modes=0), "ramp.modes = 0"),
    ("ramp-seed-negative", lambda: _ramp(seed=-1), "ramp.seed = -1"),
    ("ramp-controllers-text", lambda: _ramp(controllers="lqg"), "ramp.controllers = 'lqg': expected a list"),
    ("grid-empty", lambda: _grid(values=([],)), "speed"),
    ("grid-nan", lambda: _grid(values=([0.0, float("nan")],)), "speed"),
    ("grid-mismatch", lambda: _grid(names=("speed", "tension")), "Grid values"),
    ("grid-title", lambda: _grid(title=None), "robustness.grid.title = None: expected a string"),
    ("synthesis-nan", lambda: _synthesis(values=(float("nan"),)), "robustness.synthesis.values"),
    ("synthesis-empty", lambda: _synthesis(values=()), "robustness.synthesis.values"),
    ("synthesis-over", lambda: _synthesis(over=3), "robustness.synthesis.over = 3: expected a string"),
    ("robustness-flag", lambda: _robustness(margin="no"), "robustness.margin"),
    ("robustness-controllers", lambda: _robustness(controllers="lqg"), "robustness.controllers = 'lqg'"),
    ("robustness-limits", lambda: _robustness(limits=({"over": "speed"},)), "robustness.limits[0]"),
    ("robustness-grids", lambda: _robustness(grids="speed"), "robustness.grids = 'speed'"),
]


@pytest.mark.parametrize("build, words", [case[1:] for case in SPEC_FIELDS], ids=[case[0] for case in SPEC_FIELDS])
def test_study_specs_built_directly_refuse_nonsense_fields(build, words):
    with pytest.raises(StudyError) as error:
        build()
    message = str(error.value)
    assert words in message and "\n" not in message


def test_study_specs_built_directly_keep_good_fields():
    limit = _limit(tolerance=1e-3, samples=5, locus=0, margin=0.5, lower=1, upper=2)
    assert (limit.lower, limit.upper, limit.tolerance, limit.margin) == (1.0, 2.0, 1e-3, 0.5)
    ramp = _ramp(hold=1, controllers=["lqg"], disturbance="random", modes=4, seed=7)
    assert ramp.controllers == ("lqg",) and ramp.hold == 1.0 and ramp.ramp().duration == 10.0
    assert _grid().grid().names == ("speed",) and _synthesis().values == (0.0, 10.0)
    assert _robustness(limits=[limit], controllers=["lqg"]).limits == (limit,)
