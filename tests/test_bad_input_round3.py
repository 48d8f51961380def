"""Bad input, third round (beside tests/test_bad_input.py and tests/test_bad_input_more.py): each case ends with
exit status 2, one line naming the key or file with the value and the allowed range, and nothing written."""

import math

import pytest

import test_bad_input as bad
from test_bad_input import BASE, case

ACTUATOR = '[[actuator]]\nat = 0.3'
SENSOR = '[[sensor]]\nat = 0.3'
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
