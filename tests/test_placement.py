"""Actuator and sensor placement (sawblade.studies.placement; issue #14 item 4).

The case: the narrow rig's beam (0.9 m, 30 mm x 0.9 mm) nearly untensioned (1 N), stationary, 1 % modal
damping, 6 terms, under a whole-span lateral follower load (it flutters at 135.4 N/m open loop), with a
collocated force actuator and velocity sensor and rate feedback optimised for the largest certified load.
What is known without the design: at mid-span sits the node of stationary mode 2 (screened: a candidate
there cannot act on the mode that joins mode 1 in flutter); the stationary beam is symmetric, and
mirroring it (x -> l - x) turns the follower load p into -p, whose loop has the same eigenvalues
(the load's coupling enters as p^2), so candidates at x and l - x certify the same limit; near a
support every mode's amplitude is small, so that candidate certifies less than one near the antinodes.
Each certified value is checked by the bisection of :func:`sawblade.closedloop.limits.stability_limit`.
"""

import copy
import math
import tomllib
import warnings

import pytest

import sawblade as sb
from sawblade.closedloop.limits import stability_limit
from sawblade.errors import StudyError
from sawblade.study.placement import placement_settings
from sawblade.studies.placement import choose_placement, format_placement

from test_envelope import ROOT

SPAN = 0.9


def _data():
    data = tomllib.loads((ROOT / "examples" / "narrow_rig_control.toml").read_text())
    data.pop("analysis")
    data["discretisation"]["terms"] = 6
    data["operation"] = {"tension": "1 N", "speed": 0.0}
    data["load"] = [{"kind": "follower", "value": "0 N/m", "components": "lateral"}]
    data["damping"] = {"modal": 0.01}
    data["actuator"] = [{"at": 0.3, "model": "force"}]
    data["sensor"] = [{"at": 0.3, "measures": "velocity", "gain": 1.0}]
    data["disturbance"] = [{"at": 0.45, "kind": "impulse"}]
    data["controller"] = [{"name": "rate", "kind": "rate", "gain": 1.0, "rolloff": 4000.0},
                          {"name": "CUT", "kind": "envelope", "objective": "cutting_load", "structure": "rate",
                           "start": "rate", "envelope": {"load.0.value": "0:2000"}, "starts": 0, "grid": 6,
                           "iterations": 15}]
    data["placement"] = {"candidates": [0.45, 0.225, 0.05, 0.675], "controller": "CUT", "modes": 2}
    return data


def place(data, source):
    """The study of ``data`` and its placement (warnings silenced)."""
    study = sb.parse_study(data, source=source)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return study, choose_placement(study)


def check_bisected(result, data, upper, samples):
    """Each designed candidate's certified limit is the first crossing that bisection finds for its controller."""
    for c in result.candidates:
        if c.screened:
            continue
        moved = copy.deepcopy(data)
        moved["actuator"][0]["at"] = moved["sensor"][0]["at"] = list(c.at) if isinstance(c.at, tuple) else c.at
        model = sb.parse_study(moved, source="moved").model()
        found = stability_limit(model, "load.0.value", c.controller, upper=upper, tolerance=1e-9, samples=samples)
        assert abs(found.limit - c.value) <= 1e-6 * c.value, (c.at, found.limit, c.value)
        # the crossing the table reports is the one bisection ends on (its frequency moves by d omega / d p
        # times the limits' difference, far below 1e-5)
        assert c.limited_by["kind"] == found.kind == "flutter", (c.limited_by, found.kind)
        frequency = 2 * math.pi * found.frequency_hz
        assert abs(c.limited_by["frequency_rad_s"] - frequency) <= 1e-5 * frequency, (c.limited_by, frequency)


def by_position(result):
    """``({position: candidate}, the table as text)`` of a placement."""
    return {c.at: c for c in result.candidates}, format_placement(result)


@pytest.fixture(scope="module")
def placed():
    return place(_data(), "placement beam")


def test_node_screened_mirror_equal_support_worse(placed):
    study, result = placed
    rows, text = by_position(result)
    assert set(rows) == {0.45, 0.225, 0.05, 0.675, 0.3} and rows[0.3].baseline
    assert rows[0.45].screened and "stationary mode 2" in rows[0.45].screened and math.isnan(rows[0.45].value)
    assert rows[0.45].smallest_ratio < 1e-9
    kept = [rows[x] for x in (0.225, 0.05, 0.675, 0.3)]
    assert all(c.certified and c.screened is None for c in kept), text
    assert abs(rows[0.225].value - rows[0.675].value) <= 1e-6 * rows[0.225].value, text
    assert rows[0.05].value < 0.9 * rows[0.225].value, text
    open_loop = stability_limit(study.model(), "load.0.value", None, upper=2000.0, samples=41).limit
    assert all(c.value > 1.1 * open_loop for c in kept), (open_loop, text)
    assert result.best is max(kept, key=lambda c: c.value)


def test_each_value_is_the_bisected_limit(placed):
    """Each certified limit is the first crossing that bisection finds for that candidate's controller."""
    check_bisected(placed[1], _data(), 2000.0, 81)


def test_the_study_position_is_designed_even_near_a_node(placed):
    """With a tolerance above every candidate's ratio all are screened but the study's own position, which is
    designed all the same (flagged), so the comparison keeps its baseline."""
    study, result = placed
    settings = dict(placement_settings(study), node_tolerance=0.9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loose = choose_placement(study, settings)
    rows, text = by_position(loose)
    assert all(rows[x].screened and math.isnan(rows[x].value) for x in (0.45, 0.225, 0.05, 0.675)), text
    own = rows[0.3]
    assert own.screened is None and own.near_node and "stationary mode 2" in own.near_node, text
    assert own.smallest_ratio < 0.9 and own.certified and own.value == by_position(result)[0][0.3].value
    assert loose.best is own and loose.ratio == 1.0


@pytest.mark.parametrize("change, message", [
    ({"candidates": []}, "list of 1 to"), ({"candidates": [1.5]}, r"must lie in \[0, 0.9\]"),
    ({"candidates": [[0.1, 0.0]]}, "expected a number"), ({"pair": 3}, "actuator index"),
    ({"controller": "rate"}, "kind = 'envelope'"), ({"controller": "nope"}, "name of a"),
    ({"node_tolerance": 1.5}, r"in \(0, 1\)"), ({"modes": 0}, "integer"), ({"where": 1}, "unknown key"),
])
def test_placement_keys_validated(change, message):
    data = _data()
    data["placement"] = dict(data["placement"], **change)
    if change.get("candidates") == []:
        data["placement"]["candidates"] = []
    with pytest.raises(StudyError, match=message):
        sb.parse_study(data, source="bad")


@pytest.mark.parametrize("name", ["placement_CUT", "placement CUT", "placement!CUT"])
def test_a_controller_named_as_the_placement_file_is_refused(name):
    """Before, a [[controller]] named placement_CUT was saved as K_placement_CUT.json, the file the placement of
    CUT writes its best design to: one overwrote the other without a word."""
    data = _data()
    data["controller"].append({"name": name, "kind": "rate", "gain": 1.0, "rolloff": 4000.0})
    with pytest.raises(StudyError) as info:
        sb.parse_study(data, source="clash.toml")
    assert str(info.value) == (f"clash.toml: placement.controller = 'CUT': its best candidate's design is saved as "
                               f"K_placement_CUT.json, the file of [[controller]] {name!r} too; rename that "
                               "controller")


def test_placement_modes_beyond_the_model_are_refused_before_a_run():
    """Before, placement.modes = 100 of a 6-term model screened the 6 there are without a word."""
    from sawblade.study.controllers import check_mode_counts

    data = _data()
    data["placement"]["modes"] = 100
    with pytest.raises(StudyError, match=r"^many.toml: placement.modes = 100: the model has only 6 degrees of "
                                         r"freedom \(allowed range is \[1, 6\]\)$"):
        check_mode_counts(sb.parse_study(data, source="many.toml"))
    with pytest.raises(StudyError, match=r"^placement.modes = 100: allowed range is \[1, 6\]"):
        choose_placement(sb.parse_study(data, source="many.toml"))


def test_placement_settings_in_si():
    data = _data()
    data["placement"]["candidates"] = ["225 mm", 0.05]
    out = placement_settings(sb.parse_study(data, source="ok"))
    assert out["candidates"] == [0.225, 0.05] and out["pair"] == 0 and out["sensor"] == 0
    assert out["node_tolerance"] == 0.05 and out["modes"] == 2


def _run(capsys, path, out):
    from sawblade.cli import main

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["run", str(path), "--out", str(out)]) == 0
    return capsys.readouterr().err.replace("\r", "\n")


@pytest.mark.slow
def test_placement_through_the_command_line(tmp_path, capsys, monkeypatch, placed):
    """``sawblade run``: the report's placement section, every candidate in placement.json (its values those of
    :func:`choose_placement`), the best controller exported; a second run reuses every design, and a changed
    candidate is the only one designed again."""
    import importlib
    import json

    from sawblade.control.discrete import load_json
    from sawblade.lti.statespace import matrices
    from studyfile import to_toml

    _, expected = placed
    design_module = importlib.import_module("sawblade.studies.designs")
    designed = []
    plain = design_module.design

    def counted(study, name=None, _seen=()):
        if "(pair at" in str(study.source) and not _seen:
            designed.append(study.actuators[0].at)
        return plain(study, name, _seen)

    monkeypatch.setattr(design_module, "design", counted)
    data = _data()
    data["analysis"] = {"modes": 4, "mode_shapes": 0}
    path, out = tmp_path / "beam.toml", tmp_path / "report"
    path.write_text(to_toml(data))
    err = _run(capsys, path, out)
    assert "beam: actuator and sensor placement" in err and "candidate" in err
    assert "placement.json written: 4 of 5 candidates designed, 0 reused" in err, err
    assert sorted(designed) == [0.05, 0.225, 0.3, 0.675]
    html = (out / "report.html").read_text()
    assert "Placement of the collocated pair (actuator[0] and sensor[0]) for CUT" in html
    assert "placement.png" in html and (out / "placement.png").read_bytes()[:4] == b"\x89PNG"
    saved = json.loads((out / "placement.json").read_text())
    rows = {c["at"]: c for c in saved["candidates"]}
    assert set(rows) == {0.45, 0.225, 0.05, 0.675, 0.3} and rows[0.3]["baseline"]
    assert rows[0.45]["screened"] and rows[0.45]["value"] is None and rows[0.45]["design"] is None
    for c in expected.candidates:
        if not c.screened:
            assert rows[c.at]["value"] == pytest.approx(c.value, rel=1e-9) and rows[c.at]["certified"]
    assert saved["best"]["at"] == expected.best.at and rows[expected.best.at]["best"]
    ratio = expected.best.value / expected.baseline.value
    assert saved["ratio_to_baseline"] == pytest.approx(ratio, rel=1e-9)
    assert f"{ratio:.4g} times its limit" in html or expected.best.baseline
    K = load_json(out / "K_placement_CUT.json")["K"]
    for a, b in zip(matrices(K), matrices(expected.best.controller)):
        assert abs(a - b).max() <= 1e-12 * max(abs(b).max(), 1.0)

    designed.clear()
    err = _run(capsys, path, out)
    assert "reusing placement.json: nothing it depends on changed (5 candidates)" in err, err
    assert designed == []
    # the report says so too (before, only standard error did)
    assert ("Saved results: reusing placement.json: nothing it depends on changed (5 candidates)."
            in (out / "report.html").read_text())
    assert json.loads((out / "placement.json").read_text())["candidates"] == saved["candidates"]

    data["placement"]["candidates"][2] = 0.1
    path.write_text(to_toml(data))
    err = _run(capsys, path, out)
    assert "placement changed (candidates.2) since placement.json: 1 of 5 candidates designed, 3 reused" in err, err
    assert designed == [0.1]
    again = {c["at"]: c for c in json.loads((out / "placement.json").read_text())["candidates"]}
    assert set(again) == {0.45, 0.225, 0.1, 0.675, 0.3}
    assert again[0.1]["certified"] and again[0.1]["value"] > 0.0
    assert all(again[x]["value"] == rows[x]["value"] for x in (0.225, 0.675, 0.3))

    # a saved design edited by hand (its fingerprint intact) is designed again, not shown
    edited = json.loads((out / "placement.json").read_text())
    entry = next(c for c in edited["candidates"] if c["at"] == 0.675)
    entry["design"]["value"] *= 2.0
    (out / "placement.json").write_text(json.dumps(edited))
    designed.clear()
    err = _run(capsys, path, out)
    assert "placement.json: 1 of its saved designs differs from the digest saved with it (edited or damaged)" in err, err
    assert designed == [0.675]
    final = {c["at"]: c for c in json.loads((out / "placement.json").read_text())["candidates"]}
    assert final[0.675]["value"] == rows[0.675]["value"]


def test_saved_designs_are_not_reused_for_another_controller(tmp_path, monkeypatch):
    """``[placement] controller`` names which [[controller]] each candidate gets: a design saved for one was
    reused for another (its fingerprint held every controller table, not which one was designed)."""
    import importlib
    import io

    from sawblade.lti.statespace import statespace

    design_module = importlib.import_module("sawblade.studies.designs")

    class Made:   # a design's result as _design_entry reads it; its value tells which controller was designed
        def __init__(self, name):
            self.controller = statespace([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
            self.settings = {"name": name}
            self.details = {"limit": {"CUT": 100.0, "CUT2": 200.0}[name], "certified": True,
                            "cutting_load_design": {"crossing": None}}

    monkeypatch.setattr(design_module, "design", lambda study, name=None, _seen=(): Made(name))
    data = _data()
    data["controller"].append(dict(data["controller"][1], name="CUT2", grid=5))
    path = tmp_path / "placement.json"
    for name, value in (("CUT", 100.0), ("CUT2", 200.0)):
        data["placement"]["controller"] = name
        result = choose_placement(sb.parse_study(data, source="beam"), path=path, log=io.StringIO())
        assert {c.value for c in result.candidates if not c.screened} == {value}, name
