"""The command line: JSON contracts, exit codes, files written."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from sawblade.cli import main

STUDY = """
[blade]
model = "beam"
span = 0.8
width = "30 mm"
thickness = "0.9 mm"

[operation]
tension = 300.0
speed = {speed}
eta = 0.0

[discretisation]
terms = 20

[[actuator]]
at = 0.3

[[sensor]]
at = 0.3
"""


@pytest.fixture
def study(tmp_path):
    def write(speed=20.0, extra=""):
        path = tmp_path / f"study_{speed}.toml"
        path.write_text(STUDY.format(speed=speed) + extra)
        return str(path)

    return write


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_modes_say_when_rounding_hides_their_damping(capsys, study):
    """A point damper of 1e12 N s/m on a 0.9 mm blade: the low modes' growth rates are known only within ~30 1/s.
    The table lists them stable (the damper is dissipative) and a warning says how far they are known; an
    ordinary damper says nothing."""
    damper = '\n[[load]]\nkind = "damper"\nvalue = {value}\nat = 0.5\n'
    status, out, err = run(capsys, "modes", study(extra=damper.format(value="1e12")), "--json", "--modes", "4")
    assert status == 0, err
    result = json.loads(out)
    assert result["stability"] == ["stable"] * 4
    said = [w for w in result["warnings"] if "growth rates known only within" in w]
    assert len(said) == 1 and said[0].startswith("mode 1, 2, 3, 4:") and "1/s of rounding" in said[0]
    assert said[0] in err
    status, out, err = run(capsys, "modes", study(extra=damper.format(value="0.5")), "--json", "--modes", "4")
    assert status == 0 and not any("rounding" in w for w in json.loads(out)["warnings"])


def test_modes_json_contract(capsys, study):
    status, out, err = run(capsys, "modes", study(), "--json", "--modes", "4")
    assert status == 0
    data = json.loads(out)
    assert len(data["eigenvalues"]) == 4 and len(data["eigenvalues"][0]) == 2
    f = np.array(data["frequencies_rad_s"])
    assert np.all(np.diff(f) > 0)
    assert np.allclose(np.array(data["frequencies_hz"]) * 2 * math.pi, f)
    assert data["damping_ratios"] == [0.0] * 4
    rho_a, ei = 7850 * 0.03 * 0.9e-3, 200e9 * 0.03 * 0.9e-3**3 / 12
    assert data["critical_speed_m_s"] == pytest.approx(math.sqrt((300 + ei * (math.pi / 0.8) ** 2) / rho_a), rel=1e-8)
    assert data["warnings"] == []


def test_modes_error_estimate(capsys, study):
    status, out, _ = run(capsys, "modes", study(), "--json", "--error-estimate")
    est = json.loads(out)["error_estimate"]
    assert len(est) == 6 and max(est) < 1e-6


def test_speed_above_critical_warns_but_computes(capsys, study):
    status, out, err = run(capsys, "modes", study(speed=45.0), "--json")
    assert status == 0
    data = json.loads(out)
    assert data["warnings"] and "critical" in data["warnings"][0]
    assert "critical" in err
    assert "divergence" in data["stability"] or "flutter" in data["stability"]


def test_sweep_json_netcdf_and_plot(capsys, study, tmp_path):
    nc, png = tmp_path / "s.nc", tmp_path / "s.png"
    status, out, _ = run(capsys, "sweep", study(), "--over", "speed=0:30:7", "--json", "--modes", "3",
                         "--out", str(nc), "--plot", str(png))
    assert status == 0
    data = json.loads(out)
    assert data["parameter"] == "speed" and len(data["values"]) == 7
    assert np.array(data["eigenvalues"]).shape == (7, 3, 2)
    f = np.array(data["frequencies_rad_s"])
    assert np.all(np.diff(f[:, 0]) < 0)  # frequencies fall with speed
    ds = xr.open_dataset(nc, engine="h5netcdf")
    assert ds["speed"].attrs["units"] == "m/s" and ds["frequency"].attrs["units"] == "rad/s"
    assert np.allclose(ds["frequency"].values, f)
    assert png.stat().st_size > 1000


def test_sweep_text_names_the_unstable_modes(capsys, study):
    """Past the critical speed (pinned ends, eta = 0: c_cr = sqrt(T / (rho A)) = 36.9 m/s; then coupled-mode
    flutter) the text table gave only frequencies; it now names each unstable mode, its kind and growth rate, as
    the JSON's instability codes and eigenvalues say."""
    from sawblade.modes import STABILITY_NAMES

    argv = ("sweep", study(), "--over", "speed=30:45:4", "--modes", "3")
    status, out, _ = run(capsys, *argv)
    assert status == 0
    lines = out.strip().splitlines()
    assert lines[0].split()[-2:] == ["unstable", "modes"]
    status, data, _ = run(capsys, *argv, "--json")
    data = json.loads(data)
    assert [any(row) for row in data["instability"]] == [False, False, True, True]
    for line, codes, eigenvalues in zip(lines[1:], data["instability"], data["eigenvalues"]):
        named = line.split("  ")[-1].strip()
        expected = "; ".join(f"{m + 1}: {STABILITY_NAMES[c]} {eigenvalues[m][0]:.3g} 1/s"
                             for m, c in enumerate(codes) if c)
        assert named == (expected or "none")


def test_sweep_units_are_written_alike_on_both_routes(capsys, study):
    """A sweep that rebuilds the model (density) wrote pint's 'kg/m**3', one that recombines matrices (a damper)
    'N s/m^2': both are labels now, as in the report."""
    damper = '\n[[load]]\nkind = "damper"\nvalue = 1.0\nregion = [0.1, 0.5]\n'
    path = study(extra=damper)
    units = {}
    for over in ("material.density=7000:8000:2", "load.0.value=1:2:2"):
        status, out, err = run(capsys, "sweep", path, "--over", over, "--json", "--modes", "2")
        assert status == 0, err
        units[over.split("=")[0]] = json.loads(out)["units"]
    assert units == {"material.density": "kg/m^3", "load.0.value": "N s/m^2"}


def test_sweep_over_a_non_affine_parameter(capsys, study):
    status, out, _ = run(capsys, "sweep", study(), "--over", "blade.thickness=0.8e-3:1.0e-3:3", "--json")
    assert status == 0
    f = np.array(json.loads(out)["frequencies_rad_s"])
    import sawblade as sb

    for h, row in zip((0.8e-3, 0.9e-3, 1.0e-3), f):
        blade = sb.Blade("beam", 0.8, 0.03, h)
        direct = sb.build_model(blade, sb.Operation(300.0, 20.0, 0.0), discretisation=sb.Discretisation(terms=20))
        assert np.allclose(row, direct.modes(6).frequencies_rad_s, rtol=1e-12)


def test_converge_json(capsys, study):
    status, out, _ = run(capsys, "converge", study(), "--terms", "6:24:6", "--json", "--modes", "3")
    assert status == 0
    data = json.loads(out)
    assert data["terms"] == [6, 12, 18, 24]
    poly = np.array(data["relative_error"]["polynomial"])
    assert poly[-1].max() < 1e-10 < poly[0].max()


def test_converge_text_names_its_reference_and_marks_missing_modes(capsys, study):
    status, out, _ = run(capsys, "converge", study(), "--terms", "2:4", "--modes", "3", "--bases", "polynomial")
    lines = out.splitlines()
    assert status == 0 and lines[0].startswith("relative error of each mode's eigenvalue against the polynomial "
                                               "model with ") and "nan" not in out
    assert lines[2].split()[0] == "2" and lines[2].split()[-1] == "-"  # 2 terms: 2 modes, the third is missing


def test_plant_json(capsys, study):
    status, out, _ = run(capsys, "plant", study(), "--json")
    data = json.loads(out)
    assert np.array(data["A"]).shape == (40, 40) and np.array(data["B"]).shape == (40, 1)
    assert np.array(data["C"]).shape == (1, 40) and data["D"] == [[0.0]]


def test_run_writes_report(capsys, study, tmp_path):
    extra = "\n[analysis]\nmodes = 3\nmode_shapes = 2\n[[analysis.sweep]]\nover = 'speed'\nstart = 0\nstop = 30\ncount = 5\n"
    out_dir = tmp_path / "out"
    status, out, _ = run(capsys, "run", study(extra=extra), "--out", str(out_dir), "--json")
    assert status == 0
    data = json.loads(out)
    report = Path(data["report"])
    assert report.exists() and "Campbell" in report.read_text()
    assert (out_dir / "sweep_0_speed.nc").exists()


@pytest.mark.parametrize("argv, message", [
    (["modes", "missing.toml"], "no such study file"),
    (["sweep", "{study}", "--over", "speed"], "NAME=START:STOP:COUNT"),
    (["sweep", "{study}", "--over", "colour=0:1:3"], "colour"),
    (["converge", "{study}", "--terms", "9:3"], "--terms"),
    (["modes", "{study}", "--modes", "0"], "--modes"),
    (["modes", "{study}", "--bogus"], "unrecognized"),
])
def test_bad_arguments_exit_2_with_one_line(capsys, study, argv, message):
    argv = [a.replace("{study}", study()) for a in argv]
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]


def test_bad_study_file_exit_2(capsys, study, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(STUDY.format(speed=10.0).replace("terms = 20", "terms = 20\nterns = 3"))
    status, _, err = run(capsys, "modes", str(path))
    assert status == 2 and "terns" in err and len(err.strip().splitlines()) == 1


def test_campaign_says_what_it_runs_as_its_studies_start(capsys, tmp_path):
    """The plan line comes first (before any study is read), then which studies start and when each finishes,
    so that the seconds a worker spends importing the analyses are not silent (a bar counts those of the
    workers' server)."""
    import sys

    for name, speed in (("a", 10.0), ("b", 20.0), ("c", 30.0)):
        (tmp_path / f"{name}.toml").write_text(STUDY.format(speed=speed))
    (tmp_path / "camp.toml").write_text('[campaign]\nstudies = ["a.toml", "b.toml", "c.toml"]\n')
    status, out, err = run(capsys, "run", str(tmp_path / "camp.toml"), "--out", str(tmp_path / "out"),
                           "--workers", "2")
    assert status == 0, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines[0] == "camp.toml: 3 studies, 2 at a time (one process each, the largest first)"
    assert lines[1].startswith("started: a, b (")
    if sys.platform.startswith("linux"):   # the wait for the fork server's imports is counted
        assert "camp.toml: the analyses imported once, for every study's process" in err
    done = [line.split(":")[0] for line in lines if line.endswith("s into the campaign")]
    assert sorted(done) == ["a", "b", "c"]
    assert "started: c (" in "\n".join(lines[lines.index(next(x for x in lines if x.endswith("into the campaign"))):])


def test_bad_campaign_options_refused_before_the_studies_are_read(capsys, tmp_path):
    (tmp_path / "camp.toml").write_text('[campaign]\nstudies = ["missing.toml"]\n')
    status, _, err = run(capsys, "run", str(tmp_path / "camp.toml"), "--out", str(tmp_path / "out"), "--workers", "0")
    assert status == 2 and "--workers 0: must be at least 1" in err


def test_blas_limit_covers_scipy(study):
    """``SAWBLADE_BLAS_THREADS`` (default 1) holds every BLAS a command uses: numpy's and scipy's own OpenBLAS.

    A limit reaches only the libraries loaded when it is set; with scipy loaded later (a bad study file's error
    does not wait for it) its OpenBLAS kept its default threads, which on a busy shared machine made an envelope
    design about six times slower. The command here loads scipy.linalg itself and reports the thread counts in
    force; OpenBLAS's own default is set to 2, so a library the limit missed shows 2.
    """
    import os
    import subprocess
    import sys

    code = ("import sawblade.cli as cli\n"
            "def probe(args, study):\n"
            "    import scipy.linalg\n"
            "    from threadpoolctl import threadpool_info\n"
            "    counts = sorted({p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'})\n"
            "    print('threads', counts, len([p for p in threadpool_info() if p['user_api'] == 'blas']))\n"
            "    return {}, ''\n"
            "cli.COMMANDS['modes'] = probe\n"
            f"cli.main(['modes', {study()!r}])\n")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="2", OMP_NUM_THREADS="2", SAWBLADE_BLAS_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    line = next(x for x in out.splitlines() if x.startswith("threads"))
    counts, libraries = line.split(" ", 1)[1].rsplit(" ", 1)
    assert counts == "[1]" and int(libraries) >= 2, line


def test_campaign_workers_end_with_a_killed_main_process(tmp_path):
    """A campaign's worker processes end when the main process is killed outright (SIGKILL): they used to wait
    on their pool's pipe forever (they hold its writing end themselves), idle for hours. Each thread of theirs
    is held to its share of the cores (here 1: ``usable_cores`` in the worker). So with the campaign's own
    context (forked from a server that imported the analyses, which then ends with the main process) and
    with spawn."""
    import os
    import signal
    import subprocess
    import sys

    (tmp_path / "probe.py").write_text("import sys\n\ndef loaded():\n"
                                       "    return 'sawblade.studies.run' in sys.modules\n")
    for context in ("worker_context()", "multiprocessing.get_context('spawn')"):
        code = ("import multiprocessing, os, sys, time\n"
                "from concurrent.futures import ProcessPoolExecutor\n"
                "from probe import loaded\n"
                "from sawblade.bounds import usable_cores\n"
                "from sawblade.studies.campaign import start_worker, worker_context\n"
                "if __name__ == '__main__':\n"
                f"    pool = ProcessPoolExecutor(2, mp_context={context},\n"
                "                               initializer=start_worker, initargs=(os.getpid(), 1, 0.2))\n"
                "    print(*{f.result() for f in [pool.submit(usable_cores) for _ in range(4)]}, flush=True)\n"
                "    print(*{f.result() for f in [pool.submit(loaded) for _ in range(4)]}, flush=True)\n"
                "    print(*[f.result() for f in [pool.submit(os.getpid) for _ in range(4)]], flush=True)\n"
                "    time.sleep(600)\n")
        script = tmp_path / "pool.py"
        script.write_text(code)
        parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, cwd=tmp_path)
        assert parent.stdout.readline().split() == ["1"]
        # forked from the campaign's server, a worker has the analyses before it imports anything itself
        forked = context.startswith("worker") and sys.platform.startswith("linux")
        assert parent.stdout.readline().split() == (["True"] if forked else ["False"])
        workers = {int(p) for p in parent.stdout.readline().split()}
        assert workers and parent.pid not in workers
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        _all_end(workers)


def _all_end(workers):
    """Wait up to 10 s for the processes ``workers`` to end; assert that they did."""
    import os
    import time

    def alive(pid):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return os.path.exists(f"/proc/{pid}") and open(f"/proc/{pid}/stat").read().split()[2] != "Z"

    deadline = time.monotonic() + 10.0
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in workers)


def test_workers_refused_for_one_study_and_capped_at_the_campaigns_studies(capsys, study, tmp_path):
    """``--workers`` acts on a campaign only: given with one study it is an error, not silently ignored; more
    workers than studies run one per study, and the plan line says so."""
    status, out, err = run(capsys, "run", study(), "--out", str(tmp_path / "one"), "--workers", "2")
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "--workers 2:" in err and "one study" in err
    for name, speed in (("a", 10.0), ("b", 20.0)):
        (tmp_path / f"{name}.toml").write_text(STUDY.format(speed=speed))
    (tmp_path / "camp.toml").write_text('[campaign]\nstudies = ["a.toml", "b.toml"]\n')
    status, _, err = run(capsys, "run", str(tmp_path / "camp.toml"), "--out", str(tmp_path / "out"),
                         "--workers", "64")
    assert status == 0, err
    assert err.splitlines()[0] == "camp.toml: 2 studies, 2 at a time (one process each, the largest first)"


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_run_campaign_refuses_bad_worker_counts(tmp_path, workers):
    from sawblade.errors import StudyError
    from sawblade.studies.campaign import run_campaign

    with pytest.raises(StudyError, match=r"workers = .*: expected an integer, at least 1"):
        run_campaign(None, tmp_path / "out", workers=workers)


@pytest.mark.parametrize("value, expected", [("1", 1), ("64", None), (None, None)])
def test_sawblade_cores_holds_a_process_to_its_share(monkeypatch, value, expected):
    """``SAWBLADE_CORES`` (what a campaign sets in its workers) caps the cores a process threads over, never
    above its CPU affinity."""
    import os

    from sawblade.bounds import CORES_VARIABLE, usable_cores

    monkeypatch.delenv(CORES_VARIABLE, raising=False)
    affinity = usable_cores()
    if value is not None:
        monkeypatch.setenv(CORES_VARIABLE, value)
    assert usable_cores() == (affinity if expected is None else expected) == min(affinity, int(value or affinity))
    assert len(os.sched_getaffinity(0)) == affinity


@pytest.mark.parametrize("value", ["0", "-2", "two", "1.5", ""])
@pytest.mark.parametrize("campaign", [True, False])
def test_bad_sawblade_cores_is_one_line_before_anything_runs(capsys, study, tmp_path, monkeypatch, value, campaign):
    for name, speed in (("a", 10.0), ("b", 20.0)):
        (tmp_path / f"{name}.toml").write_text(STUDY.format(speed=speed))
    (tmp_path / "camp.toml").write_text('[campaign]\nstudies = ["a.toml", "b.toml"]\n')
    monkeypatch.setenv("SAWBLADE_CORES", value)
    path = str(tmp_path / "camp.toml") if campaign else study()
    status, out, err = run(capsys, "run", path, "--out", str(tmp_path / "out"))
    assert status == 2 and out == ""
    assert err.strip() == f"sawblade: error: SAWBLADE_CORES = {value!r}: expected an integer, at least 1"
    assert not (tmp_path / "out").exists()


def test_a_command_without_scheduler_imports_no_dask(tmp_path):
    """pint and xarray look for dask (0.5-1 s to import); a command run in this process keeps it out and
    writes its NetCDF all the same, and a later import in the same process finds dask as usual."""
    import subprocess
    import sys

    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(speed=20.0))
    out = tmp_path / "sweep.nc"
    code = ("import sys\nfrom sawblade.cli import main\n"
            f"status = main(['sweep', {str(path)!r}, '--over', 'speed=0:30:4', '--modes', '2', '--out', {str(out)!r}])\n"
            "print(status, sorted({m.split('.')[0] for m, v in sys.modules.items() if v is not None "
            "and m.split('.')[0] in ('dask', 'distributed')}))\n"
            "import dask.array\nprint(dask.array.__name__)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.split()[-3:] == ["0", "[]", "dask.array"], run.stdout + run.stderr
    import xarray as xr

    assert xr.load_dataset(out, engine="h5netcdf").sizes["speed"] == 4


def test_a_campaign_from_a_script_on_standard_input_runs_its_studies_one_by_one(tmp_path, monkeypatch):
    """A worker process (fork server or spawn) runs the main script again from its file: from ``python -`` that
    file is ``<stdin>``, and every worker died on it (BrokenProcessPool). There the studies run in the main
    process, one after another; from a script file (or ``python -m``), at once."""
    import subprocess
    import sys
    import types

    from sawblade.study.campaign import campaign_workers

    code = "from sawblade.study.campaign import campaign_workers\nprint(campaign_workers(3, requested=2))\n"
    piped = subprocess.run([sys.executable, "-"], input=code, capture_output=True, text=True, cwd=tmp_path)
    assert piped.stdout.split() == ["1"], piped.stderr
    (tmp_path / "script.py").write_text(code)
    main = types.ModuleType("__main__")
    main.__file__ = str(tmp_path / "script.py")
    monkeypatch.setitem(sys.modules, "__main__", main)
    assert campaign_workers(3, requested=2) == 2
    main.__file__ = str(tmp_path / "<stdin>")
    assert campaign_workers(3, requested=2) == 1


def test_a_campaign_that_stops_early_leaves_no_report_beside_its_figures(capsys, tmp_path, monkeypatch):
    """As a single study's run (tests/test_trust.py): a campaign's report says the run has not finished until its
    last study is in, so an earlier campaign's report never stands beside figures this one has rewritten."""
    for name, speed in (("a", 10.0), ("b", 20.0)):
        (tmp_path / f"{name}.toml").write_text(STUDY.format(speed=speed))
    (tmp_path / "camp.toml").write_text('[campaign]\nstudies = ["a.toml", "b.toml"]\n')
    argv = ("run", str(tmp_path / "camp.toml"), "--out", str(tmp_path / "out"), "--workers", "1")
    status, _, err = run(capsys, *argv)
    assert status == 0, err
    assert "Run not finished" not in (tmp_path / "out" / "report.html").read_text()
    import sawblade.studies.run as study_run

    plain, seen = study_run.run_study, []

    def second_fails(study, *args, **kwargs):
        if seen:
            raise KeyboardInterrupt
        seen.append(study)
        return plain(study, *args, **kwargs)

    monkeypatch.setattr(study_run, "run_study", second_fails)
    status, _, err = run(capsys, *argv)
    assert status == 130 and err.splitlines()[-1] == "sawblade: interrupted"
    page = (tmp_path / "out" / "report.html").read_text()
    assert "Run not finished" in page and "camp.toml" in page


def test_sweep_and_converge_plots_show_the_converged_band(capsys, study, tmp_path, monkeypatch):
    """``sweep --plot`` drew its Campbell diagram unshaded and ``converge --plot`` its errors without the band
    tolerance, though the report's figures have both: a mode above the converged band looked like the blade's."""
    from sawblade import plots
    from sawblade.convergence import estimated_band
    from sawblade.study import load_study

    drawn = []
    monkeypatch.setattr(plots, "save", lambda fig, path: drawn.append(fig))
    path = study()
    band = estimated_band(load_study(path).model())
    assert run(capsys, "sweep", path, "--over", "speed=0:30:3", "--modes", "14", "--plot",
               str(tmp_path / "s.png"))[0] == 0
    spans = [p for ax in drawn[0].axes for p in ax.patches if p.get_gid() == plots.BEYOND_BAND]
    assert spans and spans[0].get_y() == pytest.approx(band.frequency_hz)
    assert run(capsys, "converge", path, "--terms", "8:12", "--plot", str(tmp_path / "c.png"))[0] == 0
    assert any("band tolerance 0.001" in t.get_text() for ax in drawn[1].axes if ax.get_legend()
               for t in ax.get_legend().get_texts())
