"""Study files: reading, units, every check naming its key, replace()."""

import math
import textwrap

import numpy as np
import pytest

import sawblade as sb
from sawblade.errors import StudyError
from sawblade.study import Analysis, ConvergeSpec, FrequencyResponseSpec, SweepSpec
from sawblade.units import to_si

FULL = """
[blade]
model = "beam"
span = 0.9
width = 0.03
thickness = "0.9 mm"

[material]
youngs_modulus = "200 GPa"
density = 7850.0
poisson_ratio = 0.3

[operation]
tension = "0.3 kN"
speed = "3000 ft/min"
eta = 1.0
xi = 0.0

[discretisation]
basis = "polynomial"
terms = 10

[[load]]
kind = "spring"
value = "1 kN/m"
at = 0.45

[[load]]
kind = "damper"
value = 2.0
region = [0.2, "700 mm"]

[[load]]
kind = "follower"
value = 5.0
components = "lateral"

[[actuator]]
at = 0.3
model = "force"

[[sensor]]
at = "30 cm"
measures = "velocity"

[[disturbance]]
at = 0.6
kind = "sinusoid"

[controller]
kind = "hinf_loopshaping"
gamma_factor = 1.1

[analysis]
modes = 4
error_estimate = false
mode_shapes = 2

[[analysis.sweep]]
over = "speed"
start = 0
stop = "60 m/s"
count = 7

[[analysis.sweep]]
over = "load.0.value"
start = 0
stop = "5 kN/m"
count = 3
modes = 2

[analysis.converge]
terms = [4, 12]
bases = ["sine"]

[analysis.frequency_response]
lowest_hz = 1
highest_hz = "1 kHz"
points = 50
"""

MINIMAL = {"blade": {"span": 0.9, "width": 0.03, "thickness": 0.9e-3}, "operation": {"tension": 300.0}}


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def study(**sections):
    """A minimal study with some sections replaced or added."""
    data = {k: dict(v) for k, v in MINIMAL.items()}
    data.update(sections)
    return sb.parse_study(data, source="study.toml")


@pytest.fixture
def full(tmp_path):
    return sb.load_study(write(tmp_path, FULL))


# -- a whole file ---------------------------------------------------------------
def test_full_file_round_trip(full, tmp_path):
    assert full.source == str(tmp_path / "study.toml")
    assert full.blade == sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3,
                                  material=sb.Material(200e9, 7850.0, 0.3))
    assert full.material is full.blade.material
    assert full.operation == sb.Operation(tension=300.0, speed=15.24, eta=1.0, xi=0.0)
    assert full.discretisation == sb.Discretisation("polynomial", 10)
    assert full.loads == (
        sb.Load("spring", 1000.0, at=0.45, name="load[0]"),
        sb.Load("damper", 2.0, region=(0.2, 0.7), name="load[1]"),
        sb.Load("follower", 5.0, components="lateral", name="load[2]"),
    )
    assert full.actuators == (sb.Actuator(0.3, "force", name="actuator[0]"),)
    assert full.sensors == (sb.Sensor(0.3, "velocity", name="sensor[0]"),)
    assert full.disturbances == (sb.Disturbance(0.6, "sinusoid", name="disturbance[0]"),)
    assert full.guides == ()
    assert full.controller == {"kind": "hinf_loopshaping", "gamma_factor": 1.1}
    assert full.analysis == Analysis(
        modes=4, error_estimate=False, mode_shapes=2,
        sweeps=(SweepSpec("speed", 0.0, 60.0, 7, name="analysis.sweep[0]"),
                SweepSpec("load.0.value", 0.0, 5000.0, 3, modes=2, name="analysis.sweep[1]")),
        converge=ConvergeSpec((4, 12), ("sine",)),
        frequency_response=FrequencyResponseSpec(1.0, 1000.0, input=0, output=0, points=50))
    np.testing.assert_allclose(full.analysis.sweeps[0].values, np.linspace(0.0, 60.0, 7))
    assert list(full.analysis.converge.term_counts) == list(range(4, 13))
    assert full.data["blade"]["thickness"] == "0.9 mm"  # the raw table is kept


def test_defaults():
    s = study()
    assert s.blade.model == "beam"
    assert s.material == sb.Material()
    assert s.operation == sb.Operation(tension=300.0)
    assert s.discretisation == sb.Discretisation()
    assert s.loads == s.actuators == s.sensors == s.disturbances == s.guides == ()
    assert s.controller is None
    assert s.analysis == Analysis(modes=6, error_estimate=True, mode_shapes=4)
    assert s.source == "study.toml"


def test_model_builds_and_gives_eigenvalues(full):
    model = full.model()
    assert isinstance(model, sb.ParametricSystem)
    assert model.size == 10
    modes = model.modes(count=3, speed=0.0)
    assert len(modes) == 3 and np.all(np.diff(modes.frequencies_rad_s) > 0)
    assert full.model(terms=8).size == 8
    assert full.model(discretisation=sb.Discretisation("sine", 6)).size == 6


def test_model_of_bare_string_matches_exact_frequency():
    s = study(blade={"model": "string", "span": 1.0, "width": 0.03, "thickness": 1e-3},
              discretisation={"terms": 12})
    omega = s.model().modes(count=1).frequencies_rad_s[0]
    exact = math.pi * math.sqrt(300.0 / s.blade.mass_per_length)
    assert omega == pytest.approx(exact, rel=1e-9)


# -- units ------------------------------------------------------------------------
@pytest.mark.parametrize("value, unit, expected", [
    ("0.9 mm", "m", 9e-4),
    ("40 kN", "N", 40e3),
    ("3000 ft/min", "m/s", 15.24),
    ("300 N", "N", 300.0),
    ("2 N s/m", "N*s/m", 2.0),
    ("7.85 g/cm**3", "kg/m**3", 7850.0),
    ("50 %", "1", 0.5),
    (12, "m", 12.0),
    (0.5, "1", 0.5),
])
def test_to_si(value, unit, expected):
    result = to_si(value, unit, "key")
    assert isinstance(result, float)
    assert result == pytest.approx(expected, rel=1e-15)


def test_unit_strings_in_a_file(full):
    assert full.blade.thickness == 9e-4
    assert full.operation.speed == 15.24
    assert study(operation={"tension": "40 kN"}).operation.tension == 40e3


def test_wrong_dimension():
    with pytest.raises(StudyError, match=r"^blade\.thickness = '0\.9 kg': expected a length \(m\)$"):
        to_si("0.9 kg", "m", "blade.thickness")
    with pytest.raises(StudyError, match=r"study\.toml: operation\.speed = '3 N': expected a speed \(m/s\)"):
        study(operation={"speed": "3 N"})


def test_unknown_unit():
    with pytest.raises(StudyError, match=r"study\.toml: blade\.span = '0\.9 furlongz': unknown unit 'furlongz'"):
        study(blade={"span": "0.9 furlongz", "width": 0.03, "thickness": 1e-3})


@pytest.mark.parametrize("value", ["mm", "0.9 mm +", ""])
def test_unparsable_unit_string(value):
    with pytest.raises(StudyError, match=r"^blade\.width = .*: (expected a number|cannot read)"):
        to_si(value, "m", "blade.width")


@pytest.mark.parametrize("value", [True, [1.0], {"a": 1}, None])
def test_not_a_number(value):
    with pytest.raises(StudyError, match=r"^blade\.width = .*: expected a number$"):
        to_si(value, "m", "blade.width")


# -- unknown keys and sections -----------------------------------------------------
@pytest.mark.parametrize("section, key, allowed", [
    ("blade", "thikness", "model, span, width, thickness"),
    ("material", "youngs", "youngs_modulus, density, poisson_ratio"),
    ("operation", "sped", "tension, speed, eta, xi"),
    ("discretisation", "term", "basis, terms"),
    ("analysis", "mode", "modes, error_estimate"),
])
def test_unknown_key_in_a_table(tmp_path, section, key, allowed):
    text = FULL.replace(f"[{section}]\n", f"[{section}]\n{key} = 1\n")
    path = write(tmp_path, text)
    with pytest.raises(StudyError, match=rf"study\.toml: unknown key '{section}\.{key}' \(allowed: {allowed}"):
        sb.load_study(path)


@pytest.mark.parametrize("section, key", [
    ("load", "vlaue"), ("actuator", "where"), ("sensor", "measure"), ("disturbance", "amplitude"),
])
def test_unknown_key_in_an_array(section, key):
    items = {"load": {"kind": "spring", "value": 1.0, "at": 0.4}, "actuator": {"at": 0.3},
             "sensor": {"at": 0.3}, "disturbance": {"at": 0.3}}
    with pytest.raises(StudyError, match=rf"^study\.toml: unknown key '{section}\[0\]\.{key}' \(allowed: "):
        study(**{section: [{**items[section], key: 1.0}]})


def test_controller_is_free_form():
    s = study(controller={"kind": "lqg", "anything": [1, 2], "weights": {"q": 1.0}})
    assert s.controller == {"kind": "lqg", "anything": [1, 2], "weights": {"q": 1.0}}


def test_unknown_keys_in_analysis_subtables():
    with pytest.raises(StudyError, match=r"unknown key 'analysis\.sweep\[0\]\.steps'"):
        study(analysis={"sweep": [{"over": "speed", "start": 0, "stop": 1, "count": 2, "steps": 3}]})
    with pytest.raises(StudyError, match=r"unknown key 'analysis\.converge\.term'"):
        study(analysis={"converge": {"term": [2, 4]}})
    with pytest.raises(StudyError, match=r"unknown key 'analysis\.frequency_response\.low'"):
        study(actuator=[{"at": 0.3}], sensor=[{"at": 0.3}], analysis={"frequency_response": {"low": 1}})


def test_unknown_key_suggests_the_nearest():
    with pytest.raises(StudyError, match=r"did you mean 'thickness'\?"):
        study(blade={"span": 0.9, "width": 0.03, "thikness": 1e-3})


def test_unknown_section(tmp_path):
    path = write(tmp_path, FULL + "\n[blades]\nspan = 1.0\n")
    with pytest.raises(StudyError, match=r"study\.toml: unknown section 'blades' \(allowed sections: blade, .*"
                                         r"did you mean 'blade'\?"):
        sb.load_study(path)
    with pytest.raises(StudyError, match=r"unknown top-level key 'speed'.*'speed' belongs in \[operation\]"):
        study(speed=20.0)


def test_missing_required():
    with pytest.raises(StudyError, match=r"study\.toml: missing section \[blade\]"):
        sb.parse_study({"operation": {"tension": 1.0}}, source="study.toml")
    with pytest.raises(StudyError, match=r"blade\.width: missing \(required\)"):
        study(blade={"span": 0.9, "thickness": 1e-3})
    with pytest.raises(StudyError, match=r"load\[0\]\.value: missing \(required, in N/m\)"):
        study(load=[{"kind": "spring", "at": 0.3}])
    with pytest.raises(StudyError, match=r"sensor\[0\]\.at: missing \(required\)"):
        study(sensor=[{"measures": "position"}])


# -- wrong types and values -----------------------------------------------------------
@pytest.mark.parametrize("sections, pattern", [
    ({"blade": {"model": 3, "span": 0.9, "width": 0.03, "thickness": 1e-3}}, r"blade\.model = 3: expected a string"),
    ({"blade": {"model": "shell", "span": 0.9, "width": 0.03, "thickness": 1e-3}},
     r"blade\.model = 'shell': allowed values are 'string', 'beam', 'plate'"),
    ({"operation": {"speed": True}}, r"operation\.speed = True: expected a number"),
    ({"operation": {"speed": [1, 2]}}, r"operation\.speed = \[1, 2\]: expected a number"),
    ({"operation": 3}, r"operation: expected a table \[operation\], got int"),
    ({"load": {"kind": "spring", "value": 1.0}}, r"load: expected an array of tables \[\[load\]\]"),
    ({"load": [{"kind": "sprung", "value": 1.0}]}, r"load\[0\]\.kind = 'sprung': allowed values are 'spring'"),
    ({"load": [{"kind": "spring", "value": 1.0, "at": [0.1, 0.2]}]},
     r"load\[0\]\.at = \[0\.1, 0\.2\]: expected a number.*\[x, y\] is for plates"),
    ({"load": [{"kind": "spring", "value": -1.0, "at": 0.4}]}, r"load\[0\]\.value = -1: a spring must be >= 0"),
    ({"load": [{"kind": "spring", "value": 1.0, "at": 0.4, "components": "lateral"}]},
     r"load\[0\]\.components = 'lateral': only follower loads"),
    ({"load": [{"kind": "spring", "value": 1.0, "at": 0.4, "region": [0.1, 0.2]}]},
     r"load\[0\]: give either 'at'.*or 'region'"),
    ({"load": [{"kind": "spring", "value": 1.0, "region": [0.1, 0.2, 0.3]}]},
     r"load\[0\]\.region = \[0\.1, 0\.2, 0\.3\]: expected a pair"),
    ({"load": [{"kind": "spring", "value": 1.0, "region": [0.1, "1 kg"]}]},
     r"load\[0\]\.region\[1\] = '1 kg': expected a length \(m\)"),
    ({"load": [{"kind": "follower", "value": "3 N/m", "at": 0.4}]},
     r"load\[0\]\.value = '3 N/m': expected a force \(N\)"),
    ({"actuator": [{"at": 0.3, "model": "magnet"}]}, r"actuator\[0\]\.model = 'magnet': allowed values"),
    ({"sensor": [{"at": 0.3, "measures": 1}]}, r"sensor\[0\]\.measures = 1: expected a string"),
    ({"controller": "lqg"}, r"controller = 'lqg': expected a table \[controller\]"),
])
def test_wrong_types_and_choices(sections, pattern):
    with pytest.raises(StudyError, match=rf"^study\.toml: {pattern}"):
        study(**sections)


def test_distributed_load_units():
    s = study(load=[{"kind": "follower", "value": "3 N/m"}, {"kind": "mass", "value": "2 g/cm", "region": [0.1, 0.2]},
                    {"kind": "mass", "value": "20 g", "at": 0.3}])
    assert [load.value for load in s.loads] == [3.0, 0.2, 0.02]
    assert [s.parameter_units(f"load.{k}.value") for k in range(3)] == ["N/m", "kg/m", "kg"]


def test_nan_and_inf(tmp_path):
    for value in ("nan", "inf", "-inf"):
        text = FULL.replace('thickness = "0.9 mm"', f"thickness = {value}")
        with pytest.raises(StudyError, match=r"study\.toml: blade\.thickness = -?(nan|inf): must be a finite number"):
            sb.load_study(write(tmp_path, text))
    with pytest.raises(StudyError, match=r"operation\.speed = '1e400 m/s': must be a finite number"):
        study(operation={"speed": "1e400 m/s"})


def test_negative_thickness():
    with pytest.raises(StudyError, match=r"^study\.toml: blade\.thickness = -0\.001 m: allowed range is \[1e-06, 10\] m$"):
        study(blade={"span": 0.9, "width": 0.03, "thickness": "-1 mm"})
    # a value given in other units is checked, and shown, in SI with its unit
    with pytest.raises(StudyError, match=r"material\.density = -1000 kg/m\^3: allowed range is \[0\.01, 100000\] "
                                         r"kg/m\^3$"):
        study(material={"density": "-1 g/cm^3"})


def test_transducer_range_errors_name_their_units():
    """Rates, saturation limits and sensor ranges out of range: before, their values and ranges without a unit
    ('actuator.force_limit = 1e+300: allowed range is [1e-12, 1e+12]')."""
    from sawblade.blade import Actuator, Sensor

    for make, message in (
            (lambda: Actuator(0.3, force_limit=1e300), r"force_limit = 1e\+300 N: allowed range is \[1e-12, 1e\+12\] N "),
            (lambda: Actuator(0.3, current_limit=math.nan), r"current_limit = nan: allowed range is \[1e-12, 1e\+06\] A "),
            (lambda: Sensor(0.3, range=0.0), r"range = 0 m: allowed range is \[1e-12, 100000\] m "),
            (lambda: Sensor(0.3, range=1e9, measures="velocity"), r"range = 1e\+09 m/s: allowed range is .* m/s "),
            (lambda: Sensor(0.3, bandwidth=-1.0), r"bandwidth = -1 rad/s: allowed range is \[0\.001, 1e\+10\] rad/s "),
            (lambda: Actuator(0.3, model="second_order", natural_frequency=1e300), r"natural_frequency = 1e\+300 rad/s")):
        with pytest.raises(StudyError, match=message):
            make()


def test_poisson_ratio_half():
    with pytest.raises(StudyError, match=r"material\.poisson_ratio = 0\.5: allowed range is \(-1, 0\.5\)"):
        study(material={"poisson_ratio": 0.5})


@pytest.mark.parametrize("section, item, pattern", [
    ("load", {"kind": "spring", "value": 1.0, "at": 1.2}, r"load\[0\]\.at = 1\.2: allowed range is \(0, 0\.9\)"),
    ("load", {"kind": "spring", "value": 1.0, "at": 0.0}, r"load\[0\]\.at = 0: allowed range is \(0, 0\.9\)"),
    ("load", {"kind": "spring", "value": 1.0, "region": [0.5, 1.0]},
     r"load\[0\]\.region\[1\] = 1: allowed range is \[0, 0\.9\]"),
    ("actuator", {"at": -0.1}, r"actuator\[0\]\.at = -0\.1: allowed range is \[0, 0\.9\]"),
    ("sensor", {"at": 1.2}, r"sensor\[0\]\.at = 1\.2: allowed range is \[0, 0\.9\]"),
    ("disturbance", {"at": "1 m"}, r"disturbance\[0\]\.at = 1: allowed range is \[0, 0\.9\]"),
])
def test_point_outside_the_span(section, item, pattern):
    with pytest.raises(StudyError, match=rf"^study\.toml: {pattern}$"):
        study(**{section: [item]})


def test_region_reversed():
    with pytest.raises(StudyError, match=r"load\[0\]\.region = \[0\.7, 0\.2\]: x1 must be less than x2"):
        study(load=[{"kind": "damper", "value": 1.0, "region": [0.7, 0.2]}])


@pytest.mark.parametrize("terms", [0, 1.5, "12", True, [6, 4]])
def test_bad_terms(terms):
    pattern = r"^study\.toml: discretisation\.terms = .*: (must be|expected) an integer >= 1"
    with pytest.raises(StudyError, match=pattern):
        study(discretisation={"terms": terms})


def test_bad_basis():
    pattern = r"discretisation\.basis = 'fourier': allowed values are 'polynomial', 'sine'"
    with pytest.raises(StudyError, match=pattern):
        study(discretisation={"basis": "fourier"})


# -- reading files ------------------------------------------------------------------
def test_toml_syntax_error(tmp_path):
    path = write(tmp_path, "[blade]\nspan = 0.9\nwidth = \n")
    with pytest.raises(StudyError, match=r"study\.toml: invalid TOML: .*line 3"):
        sb.load_study(path)


def test_missing_file(tmp_path):
    with pytest.raises(StudyError, match=r"nowhere\.toml: no such study file"):
        sb.load_study(tmp_path / "nowhere.toml")


def test_not_utf8(tmp_path):
    path = tmp_path / "study.toml"
    path.write_bytes(b"[blade]\nmodel = \"\xff\"\n")
    with pytest.raises(StudyError, match=r"study\.toml: (invalid TOML|not a UTF-8)"):
        sb.load_study(path)


# -- plates and guides ---------------------------------------------------------------
PLATE = {"blade": {"model": "plate", "span": 0.9, "width": 0.2, "thickness": 1e-3},
         "discretisation": {"terms": [8, 6]},
         "load": [{"kind": "follower", "value": "100 N/m", "edge": "cutting", "region": [0.2, 0.7]},
                  {"kind": "spring", "value": 10.0, "at": [0.3, "5 cm"]}],
         "guide": [{"at": 0.6, "model": "springs", "pad": ["5 cm", 0.2], "stiffness": 1e9}],
         "sensor": [{"at": [0.3, 0.1]}]}


def test_plate_keeps_pairs_edges_and_guides():
    s = sb.parse_study(PLATE, source="plate.toml")
    assert s.is_plate
    assert s.discretisation.terms == (8, 6)
    assert s.loads[0].edge == "cutting" and s.loads[0].value == 100.0
    assert s.loads[1].at == (0.3, 0.05)
    assert s.sensors[0].at == (0.3, 0.1)
    assert s.guides == ({"at": 0.6, "model": "springs", "pad": (0.05, 0.2), "stiffness": 1e9},)
    assert s.parameter_units("load.0.value") == "N/m"  # edge loads are per length
    assert "sensor.0.at.1" in s.numeric_parameters() and "discretisation.terms" not in s.numeric_parameters()
    assert s.replace("sensor.0.at.1", 0.05).sensors[0].at == (0.3, 0.05)
    with pytest.raises(StudyError, match=r"sensor\[0\]\.at\[1\] = 0\.3: allowed range is \[0, 0\.2\]"):
        s.replace("sensor.0.at.1", 0.3)


def test_edge_and_guides_need_a_plate():
    pattern = r"load\[0\]\.edge = 'cutting': only plates have edges \(blade\.model = 'beam'\)"
    with pytest.raises(StudyError, match=pattern):
        study(load=[{"kind": "follower", "value": 1.0, "edge": "cutting"}])
    with pytest.raises(StudyError, match=r"guide\[0\]: guides need blade\.model = 'plate'"):
        study(guide=[{"at": 0.3}])


# -- analysis -----------------------------------------------------------------------
@pytest.mark.parametrize("analysis, pattern", [
    ({"modes": 0}, r"analysis\.modes = 0: must be an integer >= 1"),
    ({"modes": 2.5}, r"analysis\.modes = 2\.5: expected an integer"),
    ({"mode_shapes": -1}, r"analysis\.mode_shapes = -1: must be an integer >= 0"),
    ({"error_estimate": "yes"}, r"analysis\.error_estimate = 'yes': expected true or false"),
    ({"sweep": [{"over": "sped", "start": 0, "stop": 1, "count": 3}]},
     r"analysis\.sweep\[0\]\.over = 'sped': not a numeric parameter \(allowed: tension, speed,"),
    ({"sweep": [{"over": "speed", "start": -1, "stop": 1, "count": 3}]},
     r"analysis\.sweep\[0\]\.start: operation\.speed = -1 m/s: allowed range is \[0, 100000\] m/s"),
    ({"sweep": [{"over": "speed", "start": 0, "stop": "1 N", "count": 3}]},
     r"analysis\.sweep\[0\]\.stop = '1 N': expected a speed \(m/s\)"),
    ({"sweep": [{"over": "speed", "start": 0, "stop": 1, "count": 1}]},
     r"analysis\.sweep\[0\]\.count = 1: must be an integer >= 2"),
    ({"sweep": [{"over": "speed", "start": 0, "stop": 1}]}, r"analysis\.sweep\[0\]\.count: missing"),
    ({"sweep": {"over": "speed"}}, r"analysis\.sweep = .*: expected an array of tables"),
    ({"converge": {"terms": [5, 5]}}, r"analysis\.converge\.terms = \[5, 5\]: A must be less than B"),
    ({"converge": {"terms": [0, 5]}}, r"analysis\.converge\.terms\[0\] = 0: must be an integer >= 1"),
    ({"converge": {"terms": [2, 5], "bases": ["fourier"]}}, r"analysis\.converge\.bases\[0\] = 'fourier'"),
    ({"frequency_response": {"input": 1, "lowest_hz": 1, "highest_hz": 10}},
     r"analysis\.frequency_response\.input = 1: allowed range is \[0, 0\]"),
    ({"frequency_response": {"lowest_hz": 1}}, r"analysis\.frequency_response\.highest_hz: missing \(required\)"),
    ({"frequency_response": {"lowest_hz": "1 kHz", "highest_hz": "1 kg"}},
     r"analysis\.frequency_response\.highest_hz = '1 kg': expected a frequency \(Hz\)"),
    ({"frequency_response": {"lowest_hz": 10, "highest_hz": 1}},
     r"analysis\.frequency_response: lowest_hz = 10 must be less than highest_hz = 1"),
    ({"frequency_response": {"lowest_hz": 0, "highest_hz": 1}},
     r"analysis\.frequency_response\.lowest_hz = 0: allowed range is \[1e-06, 1e\+09\]"),
    ({"frequency_response": {"points": 1, "lowest_hz": 1, "highest_hz": 10}},
     r"analysis\.frequency_response\.points = 1: must be an integer >= 2"),
])
def test_bad_analysis(analysis, pattern):
    with pytest.raises(StudyError, match=rf"^study\.toml: {pattern}"):
        study(actuator=[{"at": 0.3}], sensor=[{"at": 0.3}], analysis=analysis)


def test_frequency_response_needs_transducers():
    with pytest.raises(StudyError, match=r"analysis\.frequency_response needs at least one \[\[actuator\]\]"):
        study(analysis={"frequency_response": {"lowest_hz": 1, "highest_hz": 10}})


def test_sweep_over_an_alias_and_a_path():
    s = study(load=[{"kind": "spring", "value": 1.0, "at": 0.4}],
              analysis={"sweep": [{"over": "operation.tension", "start": "0.1 kN", "stop": 500, "count": 2},
                                  {"over": "load[0].at", "start": "10 cm", "stop": 0.8, "count": 2}]})
    first, second = s.analysis.sweeps
    assert (first.over, first.start, first.stop) == ("tension", 100.0, 500.0)
    assert (second.over, second.start, second.stop) == ("load.0.at", 0.1, 0.8)


# -- replace and parameters -------------------------------------------------------------
def test_replace_speed(full):
    new = full.replace("speed", 30.0)
    assert new.operation.speed == 30.0 and full.operation.speed == 15.24
    assert full.replace("operation.speed", "40 m/s").operation.speed == 40.0
    assert new.loads == full.loads and new.analysis == full.analysis
    with pytest.raises(StudyError, match=r"study\.toml: operation\.speed = -1 m/s: allowed range is \[0, 100000\] m/s"):
        full.replace("speed", -1.0)


def test_replace_load_value(full):
    assert full.replace("load.0.value", 2e3).loads[0].value == 2e3
    assert full.replace("load[1].value", "3 N s/m**2").loads[1].value == 3.0
    assert full.replace("load.1.region.0", 0.1).loads[1].region == (0.1, 0.7)
    with pytest.raises(StudyError, match=r"load\[0\]\.value = -5: a spring must be >= 0"):
        full.replace("load.0.value", -5.0)


def test_replace_blade_thickness(full):
    new = full.replace("blade.thickness", "1.1 mm")
    assert new.blade.thickness == pytest.approx(1.1e-3, rel=1e-15)
    assert new.blade.mass_per_length == pytest.approx(full.blade.mass_per_length * 1.1 / 0.9)
    assert new.model().modes(count=1).frequencies_rad_s[0] != full.model().modes(count=1).frequencies_rad_s[0]
    with pytest.raises(StudyError, match=r"blade\.thickness = 0 m: allowed range is \[1e-06, 10\] m"):
        full.replace("blade.thickness", 0.0)


def test_replace_defaults_and_terms():
    s = study()
    assert s.replace("material.density", 8000.0).material.density == 8000.0
    assert s.replace("eta", 0.5).operation.eta == 0.5
    assert s.replace("discretisation.terms", 8.0).discretisation.terms == 8
    with pytest.raises(StudyError, match=r"discretisation\.terms = 8\.5: must be an integer >= 1"):
        s.replace("discretisation.terms", 8.5)


def test_replace_unknown_path(full):
    pattern = r"unknown parameter 'sped' \(numeric parameters: tension, speed, .*load\.0\.value"
    with pytest.raises(StudyError, match=pattern):
        full.replace("sped", 1.0)
    with pytest.raises(StudyError, match=r"unknown parameter 'load\.3\.value'"):
        full.replace("load.3.value", 1.0)
    with pytest.raises(StudyError, match=r"unknown parameter 'blade\.model'"):
        full.replace("blade.model", 1.0)
    with pytest.raises(StudyError, match=r"operation\.speed = True: expected a number"):
        full.replace("speed", True)


def test_numeric_parameters(full):
    names = full.numeric_parameters()
    assert names[:4] == ["tension", "speed", "eta", "xi"]
    expected = {
        "operation.speed", "blade.span", "blade.width", "blade.thickness", "material.youngs_modulus",
        "material.density", "material.poisson_ratio", "discretisation.terms",
        "load.0.value", "load.0.at", "load.1.value", "load.1.region.0", "load.1.region.1", "load.2.value",
        "actuator.0.at", "sensor.0.at", "disturbance.0.at",
    }
    assert expected <= set(names)
    assert "load.2.at" not in names and "load.0.region.0" not in names and "blade.model" not in names
    assert len(names) == len(set(names))
    for name in names:  # every listed path is accepted, and has a unit and a value
        assert isinstance(full.parameter_units(name), str)
        assert full.replace(name, full.value(name)).value(name) == pytest.approx(full.value(name))


def test_parameter_units(full):
    units = {name: full.parameter_units(name) for name in full.numeric_parameters()}
    assert units["speed"] == "m/s" and units["tension"] == "N" and units["eta"] == "1"
    assert units["blade.span"] == "m" and units["material.density"] == "kg/m**3"
    assert units["material.youngs_modulus"] == "Pa"
    assert units["load.0.value"] == "N/m"          # point spring
    assert units["load.1.value"] == "N*s/m**2"     # distributed damper
    assert units["load.2.value"] == "N/m"          # distributed follower
    assert units["load.0.at"] == units["sensor.0.at"] == "m"
    assert full.parameter_units("load[0].value") == "N/m"
    with pytest.raises(StudyError, match=r"unknown parameter 'blade\.colour'"):
        full.parameter_units("blade.colour")


def test_angular_frequencies_given_in_hertz_get_two_pi():
    from sawblade.units import to_si

    assert to_si("2 kHz", "rad/s", "actuator[0].bandwidth") == pytest.approx(2 * math.pi * 2000.0)
    assert to_si("60 rpm", "rad/s", "x") == pytest.approx(2 * math.pi)
    assert to_si("100 rad/s", "rad/s", "x") == 100.0


def test_controller_names_that_name_the_same_file_are_refused():
    """'HINF 1' and 'HINF_1' both write K_HINF_1.json (a run's report links each design's file): before, the
    second design's file replaced the first's without a word."""
    import tomllib

    from sawblade.studies.templates import template

    data = tomllib.loads(template("narrow"))
    table = data.pop("controller")
    data["controller"] = [dict(table, name="HINF 1"), dict(table, name="HINF_1")]
    with pytest.raises(StudyError, match=r"^s\.toml: controller\[1\]\.name = 'HINF_1': names the same file as "
                                         r"'HINF 1' \(K_HINF_1\.json"):
        sb.parse_study(data, source="s.toml")
    data["controller"] = [dict(table, name="HINF 1"), dict(table, name="HINF-1")]
    assert [c["name"] for c in sb.parse_study(data, source="s.toml").controllers] == ["HINF 1", "HINF-1"]


def test_a_controller_named_the_open_loop_is_refused():
    """'open loop' (or 'open_loop', its file name): before accepted, and a [ramp] listing it replaced the open
    loop's simulation with the controller's under the open loop's name (startup_open_loop.nc), its summary row
    merged with the open loop's."""
    import tomllib

    from sawblade.studies.templates import template

    data = tomllib.loads(template("narrow"))
    table = data.pop("controller")
    for name in ("open loop", "open_loop"):
        data["controller"] = [dict(table, name=name)]
        with pytest.raises(StudyError, match=rf"^s\.toml: controller\[0\]\.name = '{name}': names the open loop"):
            sb.parse_study(data, source="s.toml")
    data["controller"] = [dict(table, name="open-loop shaping")]
    assert sb.parse_study(data, source="s.toml").controllers[0]["name"] == "open-loop shaping"
