"""``[robustness] certify = true``: each grid axis certified between its samples, consistent with the samples."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import sawblade as sb
from sawblade.studies import run_study

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def certified(tmp_path_factory):
    data = tomllib.loads((EXAMPLES / "narrow_rig_robustness.toml").read_text())
    data["discretisation"]["terms"] = 10
    data["analysis"] = {}
    data.pop("ramp")
    data["robustness"] = {"controllers": ["classical", "HINF2"], "certify": True, "nugap": False,
                          "grid": [{"title": "Speed", "over": {"speed": "0:60:7", "eta": [1.0, 0.5, 0.0]}},
                                   {"title": "Configurations", "over": {"speed": "0:60:3", "eta": [1.0, 0.0]}}]}
    study = sb.parse_study(data, source="rig")
    out = tmp_path_factory.mktemp("certified")
    run_study(study, out)
    return json.loads((out / "certified_0.json").read_text()), xr.load_dataset(out / "robustness_0.nc"), out


@pytest.mark.slow
def test_every_axis_and_loop_is_certified(certified):
    entries, ds, out = certified
    loops = {e["controller"] for e in entries}
    assert loops == {"open loop", "classical", "HINF2"}
    assert {e["parameter"] for e in entries} == {"speed", "eta"}
    assert "certified stability" in (out / "report.html").read_text()
    # two values are two configurations, not a range: only speed is certified on the second grid
    second = json.loads((out / "certified_1.json").read_text())
    assert {e["parameter"] for e in second} == {"speed"}


def test_certified_ranges_agree_with_the_samples(certified):
    """At every grid sample the sampled verdict equals membership of a certified stable interval."""
    entries, ds, _ = certified
    for e in entries:
        if e["parameter"] != "speed" or e["controller"] == "open loop":
            continue
        assert "undecided" not in e, e
        samples = ds.sel(controller=e["controller"], eta=e["at"]["eta"])
        for speed, stable in zip(samples["speed"].values, samples["stable"].values):
            inside = any(lo - 1e-9 <= speed <= hi + 1e-9 for lo, hi in e["stable_intervals"])
            near = any(abs(speed - c["value"]) < 1e-6 * max(1.0, speed) for c in e["crossings"])
            assert near or inside == bool(stable), (e["controller"], e["at"], speed)


def test_the_certificates_show_a_progress_bar_and_change_nothing(capsys):
    """The certified-stability stage names the study and the stage on standard error, one step per certificate."""
    from sawblade.studies.certified import certify_grid

    data = tomllib.loads((EXAMPLES / "narrow_rig_robustness.toml").read_text())
    data["discretisation"]["terms"] = 8
    data.pop("ramp")
    data["robustness"] = {"nugap": False, "certify": True, "grid": [{"title": "Speed", "over": {"speed": "0:60:5"}}]}
    study = sb.parse_study(data, source="rig")
    spec = study.robustness.grids[0]
    quiet = certify_grid(study, {}, spec, progress=False)
    assert not capsys.readouterr().err
    shown = certify_grid(study, {}, spec, progress="rig: Speed: certified stability")
    err = capsys.readouterr().err
    assert "rig: Speed: certified stability" in err and "0/1 " in err   # one certificate: the open loop over speed
    assert shown == quiet
