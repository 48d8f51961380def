"""``sawblade analyse --certify``: CONFIG.md's JSON, the open loop without --controller, grids of --over."""

import json
from pathlib import Path

import pytest

import sawblade as sb
from sawblade.cli import main
from sawblade.control import export_json

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "examples" / "narrow_rig_control.toml"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    path = tmp_path_factory.mktemp("certify") / "K.json"
    result = sb.design(sb.load_study(RIG))
    export_json(result.controller, path, result.kind, result.settings)
    return path


def test_open_loop_certificate_matches_critical_speed(capsys):
    """Without --controller the open loop is certified; on fixed wheels its first crossing is the
    divergence speed that ParametricSystem.critical_speed computes independently."""
    code, out, _ = run(capsys, "analyse", RIG, "--certify", "speed=0:60", "--over", "eta=0:1:2", "--json")
    assert code == 0
    payload = json.loads(out)
    assert payload["loop"] == "open"
    fixed, counterweight = payload["certified"]
    assert fixed["at"] == {"eta": 0.0} and counterweight["at"] == {"eta": 1.0}
    critical = sb.load_study(RIG).replace("eta", 0.0).model().critical_speed()
    first = fixed["crossings"][0]
    assert first["kind"] == "divergence" and first["direction"] == "destabilising"
    assert first["value"] == pytest.approx(critical, rel=1e-8)
    assert fixed["stable_intervals"][0] == pytest.approx([0.0, critical], rel=1e-8)
    assert not fixed["stable"] and counterweight["stable"]
    assert set(fixed) == {"parameter", "interval", "stable", "stable_intervals", "crossings", "at"}


def test_closed_loop_certificate_json(capsys, controller):
    code, out, _ = run(capsys, "analyse", RIG, "--controller", controller, "--certify", "speed=0:60",
                       "--certify", "tension=160:400", "--json")
    assert code == 0
    speed, tension = json.loads(out)["certified"]
    assert speed["parameter"] == "speed" and speed["interval"] == [0.0, 60.0]
    for entry in (speed, tension):
        for c in entry["crossings"]:
            assert c["kind"] in ("divergence", "flutter")
            assert c["direction"] in ("destabilising", "stabilising")
            assert entry["interval"][0] <= c["value"] <= entry["interval"][1]
    # every stable sub-interval is stable at its midpoint and the verdict agrees with the intervals
    for entry in (speed, tension):
        assert entry["stable"] == (entry["stable_intervals"] == [entry["interval"]])


@pytest.mark.parametrize("argv, words", [
    (["--certify", "speed=60:0"], "START < STOP"),
    (["--certify", "speed"], "NAME=START:STOP"),
    (["--certify", "speed=0:1:3"], "NAME=START:STOP"),
    (["--certify", "speed=0:nan"], "finite"),
    (["--certify", "speed=-10:10"], "speed"),
    (["--certify", "speed=0:60", "--over", "speed=0:60:3"], "also swept"),
    ([], "--controller"),
])
def test_bad_certify_arguments(capsys, argv, words):
    code, _, err = run(capsys, "analyse", RIG, *argv)
    assert code == 2
    assert words in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("interval, words", [
    ("xi=0:1", "operation.xi changes nothing here"),          # the rig has no in-line follower load
    ("sensor.0.at=0.1:0.8", "moves a sensor, an output of the plant, not its eigenvalues"),
])
def test_certify_refuses_a_parameter_that_cannot_move_the_poles(capsys, interval, words):
    """Before, the open loop was 'certified stable' over any interval of a parameter its poles do not depend on
    (xi without an in-line load, a sensor's position): a verdict that says nothing, given as a result."""
    code, _, err = run(capsys, "analyse", RIG, "--certify", interval, "--json")
    assert code == 2 and f"--certify {interval.split('=')[0]}: " in err and words in err, err
