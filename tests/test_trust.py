"""No silent wrong result: saved grids tied to what made them, disturbance positions that act, journals
that survive damage, and one run at a time per output."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys

import control as ct
import numpy as np
import pytest

from sawblade.cli import main
from sawblade.errors import StudyError
from sawblade.grid import Grid, OutputLock, evaluate_grid, fingerprint, journal_path, lock_path
from sawblade.studies.grids import robustness_grid
from sawblade.study import load_study, parse_study

from test_grid import COORDS, VARIABLES, Interrupting, grid as small_grid, quadratic

STUDY = """
[blade]
model = "beam"
span = 0.9
width = "30 mm"
thickness = "0.9 mm"

[operation]
tension = 300.0
speed = 20.0
eta = 0.5

[discretisation]
terms = 12

[[load]]
kind = "damper"
value = {damper}

[[actuator]]
at = 0.3

[[sensor]]
at = 0.3
measures = "velocity"

[[disturbance]]
at = 0.45

[[controller]]
name = "rate"
kind = "rate"
gain = {gain}
"""

GRID = """
[robustness]
margin = false

[[robustness.grid]]
over = { speed = [10.0, 30.0] }

[analysis]           # what these runs check is the grid and the lock: no error estimate or mode-shape figures
error_estimate = false
mode_shapes = 0
"""


def write(tmp_path, damper=0.5, gain=1.0, extra="", name="s.toml"):
    path = tmp_path / name
    path.write_text(STUDY.format(damper=damper, gain=gain) + extra)
    return path


def static(gain):
    return ct.ss([], [], [], [[gain]])


# -- 1. saved results tied to what made them ------------------------------------------------------------------
def grid_of(study, K, path, values=(10.0, 30.0), **kw):
    log = io.StringIO()
    ds = robustness_grid(study, {"K": K}, Grid(("speed",), (np.array(values),)), path=path, progress=False,
                         margin=False, log=log, **kw)
    return ds, log.getvalue()


@pytest.mark.slow
def test_an_unchanged_rerun_reuses_and_every_edit_recomputes(tmp_path, monkeypatch):
    path = tmp_path / "F.nc"
    study = load_study(write(tmp_path))
    first, said = grid_of(study, static(1.0), path)
    assert said == ""  # nothing saved before
    again, said = grid_of(study, static(1.0), path)
    assert "reusing F.nc" in said and "2 points" in said
    np.testing.assert_array_equal(again["h2_norm"].values, first["h2_norm"].values)
    assert again.attrs["fingerprint"] == first.attrs["fingerprint"]

    def check(edited_study, K, words, values=(10.0, 30.0)):
        ds, said = grid_of(edited_study, K, path, values)
        assert all(w in said for w in words), said
        assert "recomputing 2 points" in said
        fresh, _ = grid_of(edited_study, K, None, values)
        np.testing.assert_allclose(ds["h2_norm"].values, fresh["h2_norm"].values, rtol=1e-12)
        assert not np.allclose(ds["h2_norm"].values, first["h2_norm"].values)
        grid_of(study, static(1.0), path)  # back to the original (recomputed)

    check(study.replace("blade.thickness", 1.0e-3), static(1.0), ["study changed", "blade.thickness", "F.nc"])
    check(study.replace("load.0.value", 2.0), static(1.0), ["study changed", "load.0.value"])
    check(study.replace("disturbance.0.at", 0.2), static(1.0), ["study changed", "disturbance.0.at"])
    # the same name, other matrices
    check(study, static(3.0), ["controller 'K' changed", "matrices"])
    check(study, static(1.0), ["grid changed", "speed"], values=(10.0, 40.0))
    # another version of sawblade: recomputed, the values the same
    monkeypatch.setattr("sawblade.version.__version__", "99.0")
    _, said = grid_of(study, static(1.0), path)
    assert "sawblade version changed since F.nc: recomputing 2 points" in said
    # the same version number, other source files (an edited checkout): recomputed too
    monkeypatch.setattr("sawblade.version.source_digest", lambda: "0123456789abcdef")
    _, said = grid_of(study, static(1.0), path)
    assert "sawblade version changed since F.nc: recomputing 2 points" in said
    # other measures asked for
    _, said = grid_of(study, static(1.0), path, peak=True)
    assert "options changed" in said and "peak" in said


def test_a_journal_of_an_edited_study_is_recomputed_not_resumed(tmp_path, monkeypatch):
    from sawblade.closedloop.evaluator import ClosedLoopEvaluator

    path = tmp_path / "F.nc"
    study = load_study(write(tmp_path))
    grid = Grid(("speed",), (np.array([10.0, 20.0, 30.0]),))
    calls = []
    original = ClosedLoopEvaluator.__call__

    def interrupted(self, point):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(point)
        return original(self, point)

    with monkeypatch.context() as patch:
        patch.setattr(ClosedLoopEvaluator, "__call__", interrupted)
        with pytest.raises(KeyboardInterrupt, match="2 of 3 points saved"):
            robustness_grid(study, {"K": static(1.0)}, grid, path=path, progress=False, margin=False)
    log = io.StringIO()
    edited = study.replace("tension", 320.0)
    ds = robustness_grid(edited, {"K": static(1.0)}, grid, path=path, progress=False, margin=False, log=log)
    assert "study changed (operation.tension) since F.nc.partial.jsonl: recomputing 3 points" in log.getvalue()
    fresh = robustness_grid(edited, {"K": static(1.0)}, grid, progress=False, margin=False)
    np.testing.assert_array_equal(ds["h2_norm"].values, fresh["h2_norm"].values)


def test_resumed_points_are_counted_on_standard_error(tmp_path, capsys):
    path = tmp_path / "grid.nc"
    with pytest.raises(KeyboardInterrupt):
        evaluate_grid(Interrupting(limit=4), small_grid(), variables=VARIABLES, coords=COORDS, path=path,
                      progress=False)
    capsys.readouterr()
    evaluate_grid(Interrupting(), small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert "resumed 4 of 6 points from grid.nc.partial.jsonl" in capsys.readouterr().err


@pytest.mark.slow
def test_run_recomputes_grids_after_a_controller_weight_changes(tmp_path, capsys):
    out = tmp_path / "out"
    path = write(tmp_path, extra=GRID)
    assert main(["run", str(path), "--out", str(out)]) == 0
    first = xr_load(out / "robustness_0.nc")
    capsys.readouterr()
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert "reusing robustness_0.nc" in capsys.readouterr().err
    write(tmp_path, gain=0.5, extra=GRID)  # the controller's weight, same name
    assert main(["run", str(path), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "controller 'rate' changed (matrices, settings.gain) since robustness_0.nc: recomputing 2 points" in err
    second = xr_load(out / "robustness_0.nc")
    from sawblade.studies.grids import design_all

    study = load_study(path)
    fresh = robustness_grid(study, {n: d.controller for n, d in design_all(study).items()},
                            study.robustness.grids[0].grid(), progress=False, margin=False)
    np.testing.assert_allclose(second["h2_norm"].values, fresh["h2_norm"].values, rtol=1e-12)
    assert not np.allclose(second["h2_norm"].values, first["h2_norm"].values)
    assert not (out / ".sawblade.lock").exists()


def xr_load(path):
    import xarray as xr

    return xr.load_dataset(path, engine="h5netcdf")


def test_analyse_grid_recomputes_when_the_controller_file_changes(tmp_path, capsys):
    study = write(tmp_path)
    K = tmp_path / "K.json"
    assert main(["design", str(study), "--out", str(K), "--json"]) == 0
    capsys.readouterr()
    F = tmp_path / "F.nc"
    argv = ["analyse", str(study), "--controller", str(K), "--over", "speed=10:30:3", "--out", str(F), "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert "reusing F.nc" in err and json.loads(out)["h2_norm"] == first["h2_norm"]
    data = json.loads(K.read_text())
    data["C"] = (3.0 * np.asarray(data["C"])).tolist()  # other matrices in the same file
    K.write_text(json.dumps(data))
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert "K.json' changed (matrices) since F.nc: recomputing 3 points" in err
    assert json.loads(out)["h2_norm"] != first["h2_norm"]


def test_fingerprints_are_stable_and_exact():
    assert fingerprint({"a": (1, 2.5), "b": np.float64(0.1)}) == fingerprint({"b": 0.1, "a": [1, 2.5]})
    assert fingerprint({"a": 0.1}) != fingerprint({"a": 0.1 + 1e-17 + 2e-17})
    # the normalised study: unit strings and SI numbers that mean the same have the same identity
    from sawblade.study.parameters import study_identity

    a = parse_study({"blade": {"model": "beam", "span": 0.9, "width": "30 mm", "thickness": "0.9 mm"}})
    b = parse_study({"blade": {"model": "beam", "span": "900 mm", "width": 0.03, "thickness": 0.9e-3}})
    assert fingerprint(study_identity(a)) == fingerprint(study_identity(b))
    assert fingerprint(study_identity(a)) != fingerprint(study_identity(a.replace("blade.width", 0.031)))


# -- 2. disturbance positions act -----------------------------------------------------------------------------
def test_a_grid_over_a_disturbance_position_moves_h2_not_the_plant(tmp_path):
    study = load_study(write(tmp_path))
    positions = [0.05, 0.45, 0.85]
    ds = robustness_grid(study, {"K": static(1.0)}, Grid(("disturbance.0.at",), (np.array(positions),)),
                         progress=False)
    assert list(ds["disturbance"].values) == ["force at disturbance.0.at"]
    h2 = ds["h2_norm"].sel(controller="K").isel(disturbance=0).values
    assert np.unique(h2).size == 3
    for k, at in enumerate(positions):
        edited = study.replace("disturbance.0.at", at)  # what editing the file gives
        alone = robustness_grid(edited, {"K": static(1.0)}, Grid(("speed",), (np.array([20.0]),)), progress=False)
        assert list(alone["disturbance"].values) == [f"force at {at}"]
        assert h2[k] == pytest.approx(float(alone["h2_norm"].values.ravel()[0]), rel=1e-10)
    np.testing.assert_array_equal(ds["nugap"].values, 0.0)
    b = ds["stability_margin"].values
    np.testing.assert_allclose(b, b.ravel()[0], rtol=1e-12)


def test_analyse_over_a_disturbance_position(tmp_path, capsys):
    study = write(tmp_path)
    K = tmp_path / "K.json"
    assert main(["design", str(study), "--out", str(K), "--json"]) == 0
    capsys.readouterr()
    assert main(["analyse", str(study), "--controller", str(K), "--over", "disturbance.0.at=0.1:0.8:3",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len({h[0] for h in data["h2_norm"]}) == 3 and data["nugap"] == [0.0, 0.0, 0.0]
    status = main(["sweep", str(study), "--over", "disturbance.0.at=0.1:0.8:3"])
    err = capsys.readouterr().err
    assert status == 2 and "disturbance.0.at moves the disturbance force" in err and err.count("\n") == 1


# -- 6. faults and concurrency --------------------------------------------------------------------------------
def journal_after(tmp_path, lines):
    """A journal interrupted after 3 points, with ``lines`` appended."""
    path = tmp_path / "grid.nc"
    with pytest.raises(KeyboardInterrupt):
        evaluate_grid(Interrupting(limit=3), small_grid(), variables=VARIABLES, coords=COORDS, path=path,
                      progress=False)
    with open(journal_path(path), "a") as f:
        f.write("".join(lines))
    return path


BAD_LINES = ['garbage\n', '[1, 2, 3]\n', '{"index": 4}\n', '{"index": "4", "result": {"f": 1.0, "g": [1, 2, 3]}}\n',
             '{"index": 4, "result": {"f": 1.0, "g": [1, 2]}}\n',             # wrong length
             '{"index": 4, "result": {"f": "1.0", "g": [1, 2, 3]}}\n',        # a string for a number
             '{"index": 4, "result": {"f": true, "g": [1, 2, 3]}}\n',         # a boolean
             '{"index": 4, "result": {"f": [1.0], "g": [1, 2, 3]}}\n',        # wrong shape
             '{"index": 4, "result": {"f": 1.0, "g": [1, [2], 3]}}\n',        # ragged
             '{"index": 4, "result": {"f": 1.0}}\n',                          # a variable missing
             '{"index": 4, "result": {"f": 1.0, "g": [1, 2, 3], "h": 0}}\n',  # one too many
             '{"index": 99, "result": {"f": 1.0, "g": [1, 2, 3]}}\n',         # outside the grid
             '{"index": -1, "result": {"f": 1.0, "g": [1, 2, 3]}}\n',
             '{"index": 4.0, "result": {"f": 1.0, "g": [1, 2, 3]}}\n',
             '\x00\xff\n', '{"index": 4, "result": {"f": 1.0, "g": [1, 2, 3]}', ]


def test_damaged_journal_lines_are_recomputed_never_a_traceback(tmp_path, capsys):
    path = journal_after(tmp_path, BAD_LINES)
    counter = Interrupting()
    ds = evaluate_grid(counter, small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert counter.calls == 3  # only the three good points were kept
    reference = evaluate_grid(quadratic, small_grid(), variables=VARIABLES, coords=COORDS, progress=False)
    np.testing.assert_array_equal(ds["f"].values, reference["f"].values)
    np.testing.assert_array_equal(ds["g"].values, reference["g"].values)
    assert f"({len(BAD_LINES)} unreadable lines recomputed)" in capsys.readouterr().err


def test_a_line_cut_short_is_ended_before_the_next_is_appended(tmp_path):
    path = journal_after(tmp_path, ['{"index": 3, "result": {"f": 1'])  # a crash in the middle of a write
    with pytest.raises(KeyboardInterrupt):
        evaluate_grid(Interrupting(limit=1), small_grid(), variables=VARIABLES, coords=COORDS, path=path,
                      progress=False)
    lines = journal_path(path).read_text().splitlines()
    assert lines[-2] == '{"index": 3, "result": {"f": 1'
    assert json.loads(lines[-1])["index"] == 3  # the next point, whole, on its own line
    counter = Interrupting()
    evaluate_grid(counter, small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert counter.calls == 2


def test_a_damaged_header_or_file_is_recomputed_where_the_caller_allows(tmp_path):
    path = journal_after(tmp_path, [])
    journal = journal_path(path)
    journal.write_text("not json\n" + "\n".join(journal.read_text().splitlines()[1:]) + "\n")
    with pytest.raises(StudyError, match="not a sawblade grid journal"):
        evaluate_grid(quadratic, small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    log = io.StringIO()
    counter = Interrupting()
    evaluate_grid(counter, small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False,
                  stale="recompute", log=log)
    assert counter.calls == 6 and "header is unreadable: recomputing 6 points" in log.getvalue()
    path.write_bytes(b"\x89HDF damaged")
    log = io.StringIO()
    counter = Interrupting()
    evaluate_grid(counter, small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False, log=log)
    assert counter.calls == 6 and "grid.nc cannot be read or has no fingerprint: recomputing 6 points" in log.getvalue()


HOLDER = """
import sys, time
from sawblade.grid import OutputLock
with OutputLock(sys.argv[1], "a test holds it"):
    print("locked", flush=True)
    time.sleep(120)
"""


def hold(path):
    """A second process holding ``path`` locked."""
    process = subprocess.Popen([sys.executable, "-c", HOLDER, str(path)], stdout=subprocess.PIPE, text=True,
                               cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert process.stdout.readline().strip() == "locked"
    return process


@pytest.mark.slow
def test_a_second_run_into_the_same_output_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    study = write(tmp_path, extra=GRID)
    holder = hold(out / ".sawblade.lock")
    try:
        assert main(["run", str(study), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert ".sawblade.lock is locked" in err and f"process {holder.pid}" in err and err.count("\n") == 1
        assert not (out / "robustness_0.nc.partial.jsonl").exists()
    finally:
        holder.send_signal(signal.SIGKILL)  # a holder that dies without cleaning up
        holder.wait()
    assert (out / ".sawblade.lock").exists()  # left behind by the dead process: it does not block
    assert main(["run", str(study), "--out", str(out)]) == 0
    assert not (out / ".sawblade.lock").exists()


def test_two_processes_on_one_grid_file(tmp_path):
    path = tmp_path / "grid.nc"
    holder = hold(lock_path(path))
    try:
        with pytest.raises(StudyError, match=r"grid\.nc\.lock is locked: another process is computing grid\.nc \(process"):
            evaluate_grid(quadratic, small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
        assert not journal_path(path).exists()
    finally:
        holder.kill()
        holder.wait()
    evaluate_grid(quadratic, small_grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert path.exists() and not lock_path(path).exists()


@pytest.mark.slow
def test_two_real_runs_at_once(tmp_path):
    """Two ``sawblade analyse`` processes into one grid file: one computes, the other exits 2 naming the lock."""
    study = write(tmp_path)
    K = tmp_path / "K.json"
    assert main(["design", str(study), "--out", str(K), "--json"]) == 0
    F = tmp_path / "F.nc"
    argv = [sys.executable, "-m", "sawblade.cli", "analyse", str(study), "--controller", str(K), "--over",
            "speed=0:40:41", "--over", "tension=250:350:2", "--out", str(F), "--json"]
    cwd = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    runs = [subprocess.Popen(argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for _ in range(2)]  # started together: the grid takes seconds, their starts differ by much less
    results = [(run.wait(timeout=300), *run.communicate()) for run in runs]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2], [err[-500:] for _, _, err in results]
    (_, out, _), (_, refused_out, refused_err) = sorted(results, key=lambda r: r[0])
    assert "F.nc.lock is locked: another process is computing F.nc" in refused_err and refused_out == ""
    assert len(json.loads(out)["stable"]) == 82
    # one journal, written by one process: no duplicate points (it is gone once the file is written)
    assert not journal_path(F).exists() and not lock_path(F).exists()


def test_a_run_that_stops_early_leaves_no_report_beside_its_figures(tmp_path, monkeypatch, capsys):
    """The figures of a run that failed half way must not be shown under an earlier run's report."""
    out = tmp_path / "out"
    path = write(tmp_path)
    assert main(["run", str(path), "--out", str(out)]) == 0
    finished = (out / "report.html").read_text()
    assert "Run not finished" not in finished and "Control" in finished
    figure = out / "mode_shapes.png"
    assert figure.exists()
    before = figure.stat().st_mtime_ns

    def fails(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("sawblade.studies.run.control_section", fails)
    capsys.readouterr()
    assert main(["run", str(path), "--out", str(out)]) == 130     # Ctrl-C in the control section
    assert capsys.readouterr().err.splitlines()[-1] == "sawblade: interrupted"
    assert figure.stat().st_mtime_ns > before    # this run rewrote the figures of the sections before it stopped
    page = (out / "report.html").read_text()
    assert "Run not finished" in page and path.name in page and "Control" not in page
    monkeypatch.undo()
    capsys.readouterr()
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert (out / "report.html").read_text().count("Control") == finished.count("Control")
    assert not (out / ".sawblade.lock").exists()


@pytest.mark.parametrize("modal", [0.0, 0.02])
def test_the_report_says_modal_damping_is_built_at_the_operating_point(tmp_path, modal):
    """A sweep over the tension keeps the operating point's modal damping matrix (README: "Every parameter
    acts"): the report says so wherever modal damping is set, and only there."""
    path = tmp_path / "m.toml"
    path.write_text('[blade]\nmodel = "beam"\nspan = 0.9\nwidth = "30 mm"\nthickness = "0.9 mm"\n'
                    "[operation]\ntension = 300.0\nspeed = 20.0\n[discretisation]\nterms = 8\n"
                    f"[damping]\nmodal = {modal}\n[analysis]\nmodes = 3\nmode_shapes = 0\nerror_estimate = false\n"
                    '[[analysis.sweep]]\nover = "tension"\nstart = 200.0\nstop = 400.0\ncount = 3\n')
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    said = "Modal damping: its matrix is built once" in (tmp_path / "out" / "report.html").read_text()
    assert said == (modal > 0)
