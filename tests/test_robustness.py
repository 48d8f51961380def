"""Robustness studies: fixed controllers over grids, synthesis x analysis, the study sections."""

from __future__ import annotations

import copy
import dataclasses
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import sawblade as sb
from sawblade.studies import analyse, design
from sawblade.lti import h2_norm, lower_lft, statespace, matrices
from sawblade.grid import Grid
from sawblade.plant import generalized_plant, plant
from sawblade.closedloop.evaluator import ClosedLoopEvaluator
from sawblade.studies.grids import robustness_grid, synthesis_analysis

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def rig_data(terms=10):
    """The narrow control rig at ``terms`` terms with two named controllers and a [robustness] table."""
    data = tomllib.loads((EXAMPLES / "narrow_rig_control.toml").read_text())
    data["discretisation"]["terms"] = terms
    data.pop("analysis")
    data["controller"] = [
        {"name": "classical", "kind": "rate", "gain": 2e-4, "rolloff": 5000.0},
        dict(data["controller"], name="HINF1"),
    ]
    data["robustness"] = {
        "grid": [{"title": "Speed", "over": {"speed": "0:60:4", "eta": [1.0, 0.0]}}],
        "synthesis": [{"controller": "HINF1", "over": "speed", "values": [20.0, 40.0]}],
    }
    return data


@pytest.fixture(scope="module")
def rig():
    study = sb.parse_study(rig_data(), source="rig")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        controllers = {t["name"]: design(study, name=t["name"]).controller for t in study.controllers}
    return study, controllers


def test_controller_arrays_and_robustness_tables_parse():
    study = sb.parse_study(rig_data(), source="rig")
    assert [c["name"] for c in study.controllers] == ["classical", "HINF1"]
    assert study.controller["kind"] == "rate"  # the first, as written
    spec = study.robustness
    assert spec.grids[0].names == ("speed", "eta")
    assert spec.grids[0].values[0].tolist() == [0.0, 20.0, 40.0, 60.0]
    assert spec.synthesis[0].controller == "HINF1" and spec.synthesis[0].values == (20.0, 40.0)


@pytest.mark.parametrize("edit, words", [
    (lambda d: d["robustness"].update(gird=[]), "robustness.gird"),
    (lambda d: d["robustness"]["grid"][0]["over"].update(sped="0:1:2"), "'sped': not a numeric parameter"),
    (lambda d: d["robustness"]["grid"][0]["over"].update(eta=[1.0, 2.0]), "operation.eta"),
    (lambda d: d["robustness"]["grid"][0]["over"].update(speed="0:60"), "START:STOP:COUNT"),
    (lambda d: d["robustness"].update(controllers=["HINF9"]), "'HINF9' is not a"),
    (lambda d: d["robustness"]["synthesis"][0].update(controller="LQG7"), "'LQG7': not a"),
    (lambda d: d["controller"][1].update(name="classical"), "another \\[\\[controller\\]\\] has this name"),
    (lambda d: d["robustness"].update(margin="yes"), "robustness.margin"),
])
def test_bad_robustness_input_names_key_and_value(edit, words):
    data = rig_data()
    edit(data)
    with pytest.raises(sb.StudyError, match=words):
        sb.parse_study(data, source="rig")


def test_design_by_name_and_unknown_name(rig):
    study, controllers = rig
    assert controllers["classical"].nstates == 2
    with pytest.raises(sb.StudyError, match="no \\[\\[controller\\]\\] named 'HINF7'"):
        design(study, name="HINF7")


def test_grid_agrees_with_pointwise_analysis_and_an_independent_h2(rig):
    study, controllers = rig
    grid = Grid(("speed",), (np.array([10.0, 40.0]),))
    ds = robustness_grid(study, controllers, grid, progress=False)
    for name, K in controllers.items():
        pointwise = analyse(study, K, "speed", [10.0, 40.0])
        sub = ds.sel(controller=name)
        assert sub["stable"].values.tolist() == pointwise["stable"]
        np.testing.assert_allclose(sub["h2_norm"].values, np.array(pointwise["h2_norm"]), rtol=1e-9)
        # the grid's swept b(P, K) against the certified (Hamiltonian) one of analyse
        np.testing.assert_allclose(sub["stability_margin"].values, pointwise["stability_margin"], rtol=1e-8)
        np.testing.assert_allclose(ds["nugap"].values, pointwise["nugap"], rtol=1e-12)
        # independent route: the lower LFT of the full generalised plant and the two-gramian H2 norm
        model = study.model()
        for k, speed in enumerate([10.0, 40.0]):
            if not pointwise["stable"][k]:
                continue
            GP = generalized_plant(model, disturbances=[d.at for d in study.disturbances], speed=speed)
            A, B, C, D = matrices(lower_lft(GP, K))
            expected = h2_norm(statespace(A, B[:, :1], C[:1], D[:1, :1]))
            assert float(sub["h2_norm"].values[k, 0]) == pytest.approx(expected, rel=1e-8)


def test_nugap_test_is_sufficient_for_stability(rig):
    """Every plant inside the ball delta_nu(P0, P) < b(P0, K) is stabilised (here: sampled speeds)."""
    study, controllers = rig
    # lightly damped resonances move with speed, so the ball b ~ 0.024 holds only speeds within ~3 mm/s
    grid = Grid(("speed",), (np.array([39.0, 39.997, 39.999, 40.0, 40.001, 40.003, 41.0]),))
    ds = robustness_grid(study, controllers, grid, progress=False)
    b0 = ds["stability_margin"].sel(speed=40.0)
    inside = ds["nugap"] < b0
    assert int(inside.sum()) >= 6 and not bool(inside.sel(speed=39.0).any())
    assert bool(ds["stable"].where(inside, True).all())
    np.testing.assert_allclose(ds["design_margin"].values, b0.values, rtol=1e-12)
    assert bool((ds["robustly_stable"] == inside).all())


def test_nugap_guarantee_uses_the_design_plants_margin_off_the_grid(rig):
    """``robustly_stable`` is ``delta_nu(P0, P) < b(P0, K)`` with ``P0`` the study's plant, also where the
    design point is not a grid point and on another axis value (eta = 0 at the design speed is another plant)."""
    study, controllers = rig
    grid = Grid(("speed", "eta"), (np.array([39.999, 40.0005]), np.array([1.0, 0.0])))
    ds = robustness_grid(study, controllers, grid, progress=False, peak=False)
    P0 = plant(study.model())
    for name, K in controllers.items():
        b0 = sb.stability_margin(P0, K)                     # certified (Hamiltonian) route
        assert float(ds["design_margin"].sel(controller=name)) == pytest.approx(b0, rel=1e-8)
        guaranteed = ds["robustly_stable"].sel(controller=name)
        assert bool((guaranteed == (ds["nugap"] < b0)).all())
        # the theorem's claim, checked on the closed loop's poles
        assert bool(ds["stable"].sel(controller=name).where(guaranteed, True).all())
    # the old rule (b at each point) differs here: eta = 0 at 40 m/s is past divergence, b(P, K) = 0 there
    assert float(ds["stability_margin"].sel(eta=0.0).max()) == 0.0
    assert bool(ds["robustly_stable"].sel(eta=1.0).any()) and not bool(ds["robustly_stable"].sel(eta=0.0).any())


def test_saved_grids_carry_their_units(rig, tmp_path):
    """The NetCDF files on disk name the SI units of their coordinates and measures (before: only the datasets
    returned in memory did; a grid read back from its file was unitless)."""
    import xarray as xr

    study, controllers = rig
    robustness_grid(study, {"classical": controllers["classical"]}, Grid(("speed",), (np.array([10.0, 40.0]),)),
                    path=tmp_path / "grid.nc", progress=False)
    synthesis_analysis(study, "classical", "speed", [20.0, 40.0], path=tmp_path / "synthesis.nc", progress=False)
    with xr.open_dataset(tmp_path / "grid.nc") as saved:
        assert saved["speed"].attrs["units"] == "m/s" and saved["speed"].attrs["long_name"]
        assert saved["h2_norm"].attrs["units"] == "m/(N s^0.5)" and saved["spectral_abscissa"].attrs["units"] == "1/s"
    with xr.open_dataset(tmp_path / "synthesis.nc") as saved:
        assert saved["speed"].attrs["units"] == saved["analysed_at"].attrs["units"] == "m/s"
        assert saved["h2_norm"].attrs["units"] == "m/(N s^0.5)"


def test_synthesis_analysis_diagonal_is_the_design_loop(rig):
    study, controllers = rig
    ds = synthesis_analysis(study, "HINF1", "speed", [20.0, 40.0], progress=False)
    assert ds["h2_norm"].dims == ("designed_at", "analysed_at", "disturbance")
    own = analyse(study, controllers["HINF1"], "speed", [40.0])
    assert float(ds["h2_norm"].sel(designed_at=40.0, analysed_at=40.0, disturbance=0)) == pytest.approx(
        own["h2_norm"][0][0], rel=1e-10)
    edited = study.replace("speed", 20.0)
    K20 = design(edited, name="HINF1").controller
    at20 = analyse(edited, K20, "speed", [20.0])
    assert float(ds["h2_norm"].sel(designed_at=20.0, analysed_at=20.0, disturbance=0)) == pytest.approx(
        at20["h2_norm"][0][0], rel=1e-10)


@pytest.mark.slow
@pytest.mark.dask
def test_robustness_grid_on_a_local_cluster_equals_local(rig, tmp_path):
    distributed = pytest.importorskip("distributed")
    study, controllers = rig
    grid = Grid(("speed", "eta"), (np.array([20.0, 40.0]), np.array([1.0, 0.0])))
    local = robustness_grid(study, controllers, grid, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        remote = robustness_grid(study, controllers, grid, scheduler=cluster.scheduler_address,
                                 path=tmp_path / "r.nc", progress=False)
    for name in ("stable", "h2_norm", "stability_margin", "nugap", "spectral_abscissa"):
        np.testing.assert_array_equal(remote[name].values, local[name].values)


@pytest.mark.slow
def test_run_writes_the_robustness_sections_and_resumes(tmp_path):
    from sawblade.studies import run_study

    data = rig_data(terms=8)
    data["robustness"]["grid"][0]["over"] = {"speed": "0:60:3", "eta": [1.0, 0.0]}
    study = sb.parse_study(data, source=str(tmp_path / "rig.toml"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        result = run_study(study, tmp_path / "out", progress=False)
    html = Path(result["report"]).read_text()
    for words in ("Controllers for the robustness studies", "Speed", "min b(P, K)", "guaranteed by delta_nu",
                  "Synthesis x analysis over speed (HINF1)", "robustness_0.png"):
        assert words in html
    assert "max H2 norm [m/(N s^0.5)] (stable points)" in html
    # a stable range read at the samples names the range sampled: "0 to 30" alone hid whether 60 was looked at
    assert re.search(r"speed \[m/s\]: [^<]* \(at the 3 samples over 0 to 60\)", html)
    assert (tmp_path / "out" / "robustness_0.nc").exists() and (tmp_path / "out" / "synthesis_0.nc").exists()
    for stem in ("robustness_0", "synthesis_0"):
        assert f"Saved results: none for {stem}.nc in the output folder; every point was computed by this run." in html
    stamp = (tmp_path / "out" / "robustness_0.nc").stat().st_mtime_ns
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        run_study(study, tmp_path / "out", progress=False)
    assert (tmp_path / "out" / "robustness_0.nc").stat().st_mtime_ns == stamp  # read back, not recomputed
    # the report says which results were reused (before, only standard error did)
    html = Path(result["report"]).read_text()
    assert "Saved results: reusing robustness_0.nc: nothing it depends on changed (6 points)." in html
    assert "Saved results: reusing synthesis_0.nc: nothing it depends on changed (2 points)." in html
    study = sb.parse_study(dict(data, operation=dict(data["operation"], tension=310.0)), source=study.source)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        run_study(study, tmp_path / "out", progress=False)
    html = Path(result["report"]).read_text()
    assert "Saved results: study changed (operation.tension) since synthesis_0.nc: recomputing 2 points." in html


def _toml(data):
    """A minimal TOML writer for the study tables used here (tables, arrays of tables, inline tables)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace('"', '\\"') + '"'
        if isinstance(v, dict):
            return "{ " + ", ".join(f'"{k}" = {value(x)}' for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = []

    def emit(prefix, table):
        plain = {k: v for k, v in table.items()
                 if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict))}
        for k, v in plain.items():
            lines.append(f'"{k}" = {value(v)}')
        for k, v in table.items():
            if k in plain:
                continue
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                lines.append(f"[{name}]")
                emit(name, v)
            else:
                for item in v:
                    lines.append(f"[[{name}]]")
                    emit(name, item)

    emit("", data)
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_campaign_runs_every_study_into_one_report(tmp_path):
    from sawblade.cli import main

    data = rig_data(terms=8)
    data["robustness"] = {"margin": False, "nugap": False,
                          "grid": [{"title": "Speed", "over": {"speed": [20.0, 40.0]}}]}
    (tmp_path / "rig.toml").write_text(_toml(data))
    plain = tomllib.loads((EXAMPLES / "narrow_rig.toml").read_text())
    plain["discretisation"]["terms"] = 8
    plain.pop("analysis", None)
    (tmp_path / "plain.toml").write_text(_toml(plain))
    (tmp_path / "all.toml").write_text('[campaign]\ntitle = "Both"\nstudies = ["rig.toml", "plain.toml"]\n')
    assert sb.parse_study(tomllib.loads((tmp_path / "rig.toml").read_text())).controllers  # the writer round-trips
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        assert main(["run", str(tmp_path / "all.toml"), "--out", str(tmp_path / "out")]) == 0
    html = (tmp_path / "out" / "report.html").read_text()
    assert "<h1>Both</h1>" in html and "rig: Speed" in html and "plain: Model and modes" in html
    assert 'src="rig/robustness_0.png"' in html and (tmp_path / "out" / "rig" / "robustness_0.png").exists()
    assert 'src="plain/mode_shapes.png"' in html and (tmp_path / "out" / "plain" / "mode_shapes.png").exists()
    (tmp_path / "bad.toml").write_text('[campaign]\nstudies = ["rig.toml", "missing.toml"]\n')
    assert main(["run", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o2")]) == 2
    assert main(["modes", str(tmp_path / "all.toml")]) == 2


@pytest.mark.slow
def test_limit_section_agrees_with_its_root_locus_and_with_stability_limit(tmp_path):
    """The cutting-load limits of the report: bisection within a locus step of the root-locus crossing."""
    from sawblade.closedloop.limits import stability_limit
    from sawblade.report import Report
    from sawblade.studies.sections import limit_section

    data = tomllib.loads((EXAMPLES / "wide_blade_cutting_control.toml").read_text())
    data["discretisation"]["terms"] = [8, 5]
    data.pop("analysis")
    data["robustness"] = {"nugap": False, "limit": [{"over": "load.0.value", "upper": "40 kN/m", "locus": 9,
                                                     "tolerance": 1e-5, "samples": 9}]}
    study = sb.parse_study(data, source="cut")
    spec = study.robustness.limits[0]
    assert (spec.upper, spec.locus, spec.title) == (40e3, 9, "Largest stable load.0.value")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        controllers = {t["name"]: design(study, name=t["name"]).controller for t in study.controllers}
    report, files = Report("t"), []
    limit_section(report, study, controllers, spec, tmp_path, "limit_0", files)
    import xarray as xr

    ds = xr.load_dataset(tmp_path / "limit_0.nc", engine="h5netcdf")
    assert list(ds["loop"].values) == ["open loop", "HINF", "rate"]
    open_limit = stability_limit(study.model(), "load.0.value", None, upper=40e3, tolerance=1e-5, samples=9)
    assert float(ds["limit"].sel(loop="open loop")) == pytest.approx(open_limit.limit, rel=1e-12)
    html = "".join(report.sections[0].parts)
    assert "root-locus crossing" in html and "limit_0.png" in html
    # every finite limit lies within one locus step (5 kN/m) of the root-locus crossing (the table's last number)
    import re

    steps = [float(x) for x in re.findall(r"<td>([0-9.e+-]+)</td><td class=\"text\">(?:open|closed) loop", html)]
    assert len(steps) == 3 and max(steps) < 1.0
    assert float(ds["limit"].sel(loop="HINF")) > open_limit.limit  # the controller raises the cutting-load limit
    # each limit also on the refined model: the open loop's equals that model's own, and the moves are flagged
    from sawblade.convergence import refined_model

    fine = refined_model(study.model())
    refined = stability_limit(fine, "load.0.value", None, upper=40e3, tolerance=1e-5, samples=9)
    assert "on the refined model" in html and f"({fine.discretisation.terms[0]} x " in html
    row = re.search(r'<td class="text">open loop</td>(.*?)</tr>', html, re.S).group(1)
    cells = re.findall(r"<td[^>]*>(.*?)</td>", row)
    assert float(cells[4]) == pytest.approx(refined.limit, rel=5e-4)
    assert float(cells[5]) == pytest.approx(100 * (refined.limit / open_limit.limit - 1), abs=0.06)
    assert cells[6] == ("yes" if abs(refined.limit / open_limit.limit - 1) < 0.01 else "NO")
    assert html.count("not converged in the number of terms; raise") == sum(
        c == "NO" for c in re.findall(r'<td class="text">(yes|NO)</td>', html))
    off = dataclasses.replace(spec, convergence=False)
    report = Report("t")
    limit_section(report, study, controllers, off, tmp_path, "limit_1", [])
    html = "".join(report.sections[0].parts)
    assert "convergence = false" in html and "on the refined model" not in html


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.update(upper=-1.0), "must exceed lower"),
    (lambda t: t.update(tolerance=0.5), "tolerance"),
    (lambda t: t.update(locus=1), "at least 2 points"),
    (lambda t: t.update(over="load.5.value"), "not a numeric parameter"),
    (lambda t: t.pop("upper"), "needs over"),
    (lambda t: t.update(over="blade.thickness", upper=1e-3), "enters the model affinely"),
    (lambda t: t.update(convergence="yes"), r"robustness.limit\[0\].convergence = 'yes': expected true or false"),
])
def test_bad_limit_tables_are_named(edit, words):
    data = rig_data()
    table = {"over": "load.0.value", "upper": 10.0}
    edit(table)
    data["robustness"]["limit"] = [table]
    with pytest.raises(sb.StudyError, match=words):
        sb.parse_study(data, source="rig")


def test_swept_margin_and_modal_h2_agree_with_the_certified_routes(rig):
    """The grid's fast b(P, K) (loop sweep) and H2 (modal gramian) against Hamiltonian and Lyapunov routes."""
    from sawblade.lti import lft_matrices
    from sawblade.closedloop.evaluator import _h2_per_input
    from sawblade.closedloop.modal_loop import modal_h2_norms as _modal_h2

    study, controllers = rig
    fast = ClosedLoopEvaluator(study, controllers)
    slow = ClosedLoopEvaluator(study, controllers, certified=True)
    checked = 0
    for speed in (0.0, 25.0, 40.0, 55.0):
        a, b = fast.evaluate({"speed": speed}), slow.evaluate({"speed": speed})
        assert a["stable"] == b["stable"]
        np.testing.assert_allclose(a["stability_margin"], b["stability_margin"], rtol=1e-8, atol=0)
        checked += sum(a["stable"])
    assert checked >= 6
    # modal H2 against the Lyapunov route on a closed loop
    GP = generalized_plant(study.model(), disturbances=[d.at for d in study.disturbances], speed=30.0)
    A, B, C, D = matrices(GP.system)
    nw, nz = GP.exogenous, GP.performance
    Acl, Bcl, Ccl, _ = lft_matrices(A, B[:, np.r_[0, nw:B.shape[1]]], C[np.r_[0, nz:C.shape[0]]],
                             D[np.ix_(np.r_[0, nz:C.shape[0]], np.r_[0, nw:B.shape[1]])], 1, 1,
                             controllers["HINF1"], -1)
    from sawblade.lti.scaling import balance

    Ab, Bb, Cb = balance(Acl, Bcl, Ccl)
    lam, V = scipy.linalg.eig(Ab)
    modal = _modal_h2(lam, V, Bb, Cb)
    assert modal is not None  # the scaled eigenvectors are well conditioned
    np.testing.assert_allclose(modal, _h2_per_input(Acl, Bcl, Ccl), rtol=1e-8)  # cond(V) ~ 3e6


def test_analyse_over_a_grid_from_the_command_line(tmp_path, capsys, monkeypatch):
    import json

    from sawblade.cli import main

    data = rig_data(terms=8)
    data.pop("robustness")
    data["controller"] = data["controller"][1]  # a single [controller]
    path = tmp_path / "rig.toml"
    path.write_text(_toml(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        assert main(["design", str(path), "--out", str(tmp_path / "K.json")]) == 0
        capsys.readouterr()
        out = tmp_path / "grid.nc"
        assert main(["analyse", str(path), "--controller", str(tmp_path / "K.json"), "--over", "speed=20:40:2",
                     "--over", "eta=0:1:2", "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["parameters"] == ["speed", "eta"] and len(payload["values"]) == 4
    assert payload["values"][3] == [40.0, 1.0] and payload["stable"][3] is True
    assert payload["nugap"][3] == pytest.approx(0.0, abs=1e-9)  # the design plant itself
    import xarray as xr

    assert xr.load_dataset(out, engine="h5netcdf")["h2_norm"].dims == ("speed", "eta", "controller", "disturbance")
    monkeypatch.setattr("sawblade.grid.CONNECT_TIMEOUT", "1s")
    assert main(["analyse", str(path), "--controller", str(tmp_path / "K.json"), "--over", "speed=20:40:2",
                 "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "cannot connect" in capsys.readouterr().err
    assert main(["analyse", str(path), "--controller", str(tmp_path / "K.json"), "--over", "speed=20:40:2",
                 "--over", "speed=0:1:2"]) == 2


def test_classical_and_disk_margins_are_confirmed_by_scaling_the_loop():
    """Every crossing counts: the loop is stable just below the gain margin and unstable just above it."""
    import sys

    sys.path.insert(0, str(EXAMPLES))
    from thesis_ch5_narrow_designs import DESIGNS, study_with

    from sawblade.lti import closed_loop_poles
    from sawblade.robust import loop_margins

    for name in ("classical", "HINF2"):  # HINF2's phase winds past -180 degrees: a spurious -62 degrees before
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sb.SawbladeWarning)
            d = design(study_with(DESIGNS[name]))
        m = loop_margins(d.plant, d.controller)
        gm = m["gain_margin"]
        assert max(closed_loop_poles(d.plant, 0.999 * gm * d.controller).real) < 0
        assert max(closed_loop_poles(d.plant, 1.001 * gm * d.controller).real) > 0
        assert 0 < m["phase_margin_deg"] <= 180
        assert 1 < m["disk_gain_margin"] <= gm and m["disk_phase_margin_deg"] <= m["phase_margin_deg"]


def test_siso_loop_gain_equals_the_general_four_block_gain():
    """The grid margin's direct modal sums against loop_sigma of the systems' own frequency responses."""
    import control as ct

    from sawblade.lti import frequency_model
    from sawblade.robust import loop_sigma
    from sawblade.closedloop.evaluator import _siso_loop_gain

    P = frequency_model(*matrices(ct.tf([2.0, 3.0], [1.0, 0.4, 900.0]) * ct.tf([1.0], [1.0, 30.0])))
    for K in (ct.tf([0.5, 1.0], [1.0, 50.0]), ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), 0.7)):
        Km = frequency_model(*matrices(ct.ss(K)))
        gain = _siso_loop_gain(P, Km, -1)
        w = np.concatenate([np.geomspace(1e-2, 1e4, 400), [30.0, np.inf]])
        np.testing.assert_allclose(gain(w), loop_sigma(P.response(w), Km.response(w), -1), rtol=1e-12)


def test_synthesis_points_are_recomputed_when_a_design_they_start_from_changes(tmp_path, monkeypatch):
    """An envelope design starts from another [[controller]]: a change of that one changes every design, so the
    saved synthesis points are recomputed (before, its table was not part of their fingerprint and they were
    reused)."""
    import io

    from sawblade.studies import grids

    def fake(self, point):   # the designs themselves are not what is tested: the reuse of saved points is
        n = len(self.values)
        return {"stable": [1.0] * n, "h2_norm": [[1.0]] * n, "spectral_abscissa": [-1.0] * n}

    monkeypatch.setattr(grids._SynthesisEvaluator, "__call__", fake)
    data = rig_data()
    data["controller"].append({"name": "ENV", "kind": "envelope", "order": 2, "envelope": {"speed": "30:40"},
                               "start": "classical"})
    path = tmp_path / "synthesis.nc"

    def run(data):
        log = io.StringIO()
        synthesis_analysis(sb.parse_study(data, source="rig"), "ENV", "speed", [30.0, 40.0], path=path,
                           progress=False, log=log)
        return log.getvalue()

    run(data)
    assert run(data).startswith("reusing synthesis.nc")
    data["controller"][0]["gain"] = 5e-3
    said = run(data)
    assert "controller 'classical' changed (gain)" in said and "recomputing 2 points" in said
