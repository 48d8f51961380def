"""``sawblade sweep`` against the library's own route, in one process (issue 12).

    python benchmarks/bench_cli_sweeps.py [--repeat 5] [--threads 1] [--write benchmarks/RESULTS.md]

Three sweeps, each timed as the command (``sawblade.cli.main``, study file read,
model assembled, sweep, NetCDF written, JSON printed to a discarded stdout)
and as the library's two routes for the same result (``study.model()``, then
``model.sweep`` point by point, or ``sweep_reduced`` -- the reduction and its
checks included --, then ``to_netcdf``), least time of ``repeat`` interleaved
rounds, after one untimed round (imports, caches):

* the 16 x 10 plate of ``examples/wide_blade.toml`` (terms changed) over 61
  speeds 0-60 m/s;
* the 16 x 8 plate of ``examples/wide_blade.toml`` over 2001 speeds;
* the 40-term beam of ``bench_speed_sweep.py`` (eta = 1) over 2001 speeds 0-60 m/s.

Target: the command within 2x of the library's faster route. Python's start-up and the
imports (about 0.3 s here) come on top for a shell user and are not counted.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import io
import tempfile
import time
import warnings
from pathlib import Path

import results  # benchmarks/results.py: machine facts and RESULTS.md sections

HEADING = "## Command-line sweeps against the library route (issue 12)"
ROOT = Path(__file__).resolve().parent.parent

BEAM = """[blade]
model = "beam"
span = "0.8 m"
width = "30 mm"
thickness = "0.9 mm"

[operation]
tension = "300 N"
eta = 1.0

[discretisation]
basis = "polynomial"
terms = 40
"""


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    results.add_common_arguments(ap, threads=1)
    return ap.parse_args(argv)


def cases(folder):
    wide = (ROOT / "examples" / "wide_blade.toml").read_text().split("[[analysis.sweep]]")[0]
    (folder / "plate.toml").write_text(wide.replace("terms = [16, 8]", "terms = [16, 10]"))
    (folder / "plate_16x8.toml").write_text(wide)
    (folder / "beam.toml").write_text(BEAM)
    return [("16 x 10 plate, 61 speeds", folder / "plate.toml", 0.0, 60.0, 61),
            ("16 x 8 plate, 2001 speeds", folder / "plate_16x8.toml", 0.0, 60.0, 2001),
            ("40-term beam, 2001 speeds", folder / "beam.toml", 0.0, 60.0, 2001)]


def main(args):
    import numpy as np

    import sawblade as sb
    from sawblade.cli import main as cli
    from sawblade.sweep import reduces, sweep_reduced

    warnings.simplefilter("ignore", sb.SawbladeWarning)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for label, path, lo, hi, count in cases(folder):
            def command():
                with contextlib.redirect_stdout(io.StringIO()):
                    assert cli(["sweep", str(path), "--over", f"speed={lo:g}:{hi:g}:{count}", "--json",
                                "--out", str(folder / "cli.nc")]) == 0

            def library(reduced):
                model = sb.load_study(path).model()
                values = np.linspace(lo, hi, count)
                if reduced:
                    ds = sweep_reduced(model, "speed", values, 6, progress=False)
                else:
                    ds = model.sweep("speed", values, count=6, progress=False)
                ds.to_netcdf(folder / "lib.nc", engine="h5netcdf")
                return model.size

            size = library(False)
            library(True)
            command()
            jobs = {"command": command, "point by point": lambda: library(False), "reduced": lambda: library(True)}
            best = dict.fromkeys(jobs, float("inf"))
            for _ in range(args.repeat):
                for name, job in jobs.items():
                    t = time.perf_counter()
                    job()
                    best[name] = min(best[name], time.perf_counter() - t)
            rows.append((label, size, reduces(size, count), best["command"], best["point by point"], best["reduced"]))
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    out = [HEADING, "", f"Run {when}:", "", "```", "python benchmarks/bench_cli_sweeps.py --threads 1 --write "
           "benchmarks/RESULTS.md", "```", "", "Least time of %d interleaved rounds, in one process (start-up and "
           "imports not counted). Library routes: `study.model()`, then `model.sweep` point by point or "
           "`sweep_reduced` (the reduction and its checks included), then `to_netcdf`; the command takes the "
           "reduced route where `sawblade.sweep.reduces(coordinates, values)`." % args.repeat, "",
           "| sweep | coordinates | the command's route | `sawblade sweep` [s] | point by point [s] | reduced [s] | "
           "ratio to the faster (target <= 2) |",
           "|---|---:|---|---:|---:|---:|---:|"]
    for label, size, reduced, c, dense, small in rows:
        out.append(f"| {label} | {size} | {'reduced' if reduced else 'point by point'} | {c:.3f} | {dense:.3f} | "
                   f"{small:.3f} | **{c / min(dense, small):.2f}** |")
    out += ["", "Machine:", ""] + [f"- {k}: {v}" for k, v in results.machine().items()]
    text = "\n".join(out) + "\n"
    print(text)
    if args.write:
        results.write_section(args.write, HEADING, text)
    return rows


if __name__ == "__main__":
    ARGS = parse()
    results.set_threads(ARGS.threads)
    main(ARGS)
