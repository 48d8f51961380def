"""examples/certified_envelope.py: the five designs certified over speed and tension, the wide blade's
cutting-load range open loop and controlled (shortened: the rig at 10 terms)."""

import pytest

from example_runner import run

import sawblade as sb


@pytest.fixture(scope="module")
def results():
    return run("certified_envelope", terms=10)


@pytest.mark.slow
def test_every_design_and_range_is_decided(results):
    assert set(results["rig"]) == {"classical", "LQG1", "HINF1", "HINF2", "HINF3"}
    for name, rows in results["rig"].items():
        assert len(rows) == 3
        for entry in rows.values():
            assert set(entry) >= {"parameter", "interval", "stable", "stable_intervals", "crossings"}
            assert entry["stable"] == (entry["stable_intervals"] == [entry["interval"]])


def test_lqg1_is_stable_only_in_a_window_around_its_design_speed(results):
    entry = results["rig"]["LQG1"]["counterweight, speed"]
    assert not entry["stable"]
    window = [iv for iv in entry["stable_intervals"] if iv[0] < 40.0 < iv[1]]
    assert len(window) == 1 and window[0][1] - window[0][0] < 10.0


def test_wide_blade_cutting_limit_rises_with_control(results):
    """The first destabilising crossing over the cutting load is the largest stable cutting load; the
    controller designed for the cut raises it (MODEL.md section 5; the bisection gives 15.5 kN/m open loop)."""
    opened = results["wide_blade"]["open loop"]
    closed = [v for k, v in results["wide_blade"].items() if k != "open loop"][0]
    first_open = opened["stable_intervals"][0][1]
    first_closed = closed["stable_intervals"][0][1]
    assert opened["stable_intervals"][0][0] == 0.0 and closed["stable_intervals"][0][0] == 0.0
    assert first_open == pytest.approx(15.5e3, rel=0.02)
    assert first_closed > first_open


def test_an_undecided_range_is_recorded_not_raised(monkeypatch):
    """A range the certificate cannot decide (here a stand-in refusal): the example records the reason for that
    range, as the report's certified sections do, and goes on with the others."""
    from example_runner import load_example

    example = load_example("certified_envelope")

    def undecided(*args, **kwargs):
        raise sb.NumericalError("undecided: the direction cannot be told")

    monkeypatch.setattr(sb, "certify_stability", undecided)
    entry = example._entry(None, None, "speed", (0.0, 35.0))
    assert entry == {"parameter": "speed", "interval": [0.0, 35.0],
                     "undecided": "undecided: the direction cannot be told"}
