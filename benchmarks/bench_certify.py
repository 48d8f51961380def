"""Certified 0-60 m/s stability of the narrow rig's named designs against dense sampling.

    python benchmarks/bench_certify.py [--terms 30] [--names LQG1 HINF2 ...] [--repeat 3]
                                       [--threads 1] [--write PATH]

The narrow rig of ``examples/narrow_rig_robustness.toml`` (0.9 m span,
30 mm x 0.9 mm, 300 N on a counterweight, eta = 1, 30 polynomial terms, a
collocated current-driven magnet and eddy-current probe at 0.3 m) with its
five named designs (``sawblade.studies.design``, u = -K y, designed
at 40 m/s and held fixed). For each design, in one process and run:

(a) ``sawblade.closedloop.certify.certify_stability(model, K, "speed", (0, 60))``, best
    of ``repeat``, everything included (the closed loops assembled at the
    Vandermonde and check points, the certificate);
(b) the LAPACK floor of sampling: ``numpy.linalg.eigvals`` of the prebuilt
    ``A(c) = sum c^k A_k`` (the same polynomial), per speed, mean over 200
    speeds;
(c) a 61-point grid (every 1 m/s) and bisection, on the number of unstable
    eigenvalues, of every grid step whose ends differ, each to 1e-8 of the
    speed: the usual sampling route with crossings resolved to 1e-8 (timed);
    it cannot see two crossings within one grid step;
(d) the same with the grid step set to half the smallest gap between the
    certificate's consecutive crossings (knowing the answer: the coarsest
    uniform grid that sees every crossing), timed, once;
(e) uniform sampling at 1e-8 relative resolution without bisection:
    ``60 / (1e-8 * 60) + 1`` speeds at (b)'s cost per speed (extrapolated,
    not run).

Checks: (d) brackets every crossing of (a), and the two agree to the
bisection's 1e-8; (c) is shown with what it misses.
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import sys
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
for _p in (str(HERE), str(ROOT)):     # this checkout's sawblade, not an installed one
    if _p not in sys.path:
        sys.path.insert(0, _p)

import results  # noqa: E402  benchmarks/results.py: machine facts and RESULTS.md sections

HEADING = "## Certified speed range of the narrow rig's designs against dense sampling"
STUDY = ROOT / "examples" / "narrow_rig_robustness.toml"
RESOLUTION = 1e-8


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terms", type=int, default=30, help="beam terms (default 30, as the study file)")
    ap.add_argument("--names", nargs="*", default=None, help="designs (default: all five)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many certificates (default 3)")
    results.add_common_arguments(ap, threads=1)
    return ap.parse_args(argv)


ARGS = parse() if __name__ == "__main__" else None
if ARGS is not None:
    results.set_threads(ARGS.threads)

import numpy as np  # noqa: E402
import scipy  # noqa: E402

import control as ct  # noqa: E402

import sawblade as sb  # noqa: E402
from sawblade.closedloop.certify import certify_stability, state_polynomial  # noqa: E402
from sawblade.studies import design  # noqa: E402


def build(terms):
    """The study with ``terms`` Ritz terms and its designs."""
    import copy

    base = sb.load_study(STUDY)
    data = copy.deepcopy(base.data)
    data["discretisation"]["terms"] = int(terms)
    study = sb.parse_study(data, source=f"{STUDY.name}, {terms} terms")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # node warnings of modes near the actuator point
        controllers = {t["name"]: design(study, t["name"]).controller for t in study.controllers
                       if t["kind"] != "envelope"}
    return study.model(), controllers


class Sampler:
    """Unstable-eigenvalue counts of ``A(c) = sum c^k A_k`` by LAPACK, counted."""

    def __init__(self, coefficients):
        self.coefficients, self.calls = coefficients, 0

    def unstable(self, c):
        self.calls += 1
        A = sum(c**k * Ak for k, Ak in enumerate(self.coefficients))
        return int(np.sum(np.linalg.eigvals(A).real > 0.0))


def grid_and_bisect(sampler, lo, hi, step):
    """Crossings of a grid of about ``step`` refined by bisection to ``RESOLUTION`` relative."""
    grid = np.linspace(lo, hi, int(math.ceil((hi - lo) / step)) + 1)
    counts = [sampler.unstable(c) for c in grid]
    found = []
    for a, b, ca, cb in zip(grid[:-1], grid[1:], counts[:-1], counts[1:]):
        if ca == cb:
            continue
        while b - a > RESOLUTION * max(abs(a), abs(b)):
            mid = 0.5 * (a + b)
            if sampler.unstable(mid) == ca:
                a = mid
            else:
                b = mid
        found.append(0.5 * (a + b))
    stable = [float(c) for c, n in zip(grid, counts) if n == 0]
    return found, stable, len(grid)


def run_design(model, K, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        cert = certify_stability(model, K, "speed", (0.0, 60.0))
        times.append(time.perf_counter() - t0)
    coefficients = state_polynomial(model, K, "speed", (0.0, 60.0))
    sampler = Sampler(coefficients)
    speeds = np.linspace(0.0, 60.0, 200)
    t0 = time.perf_counter()
    for c in speeds:
        sampler.unstable(c)
    floor = (time.perf_counter() - t0) / speeds.size
    row = {"states": coefficients[0].shape[0], "cert": min(times), "cert_runs": times, "floor": floor, "cert_obj": cert}
    values = [c.value for c in cert.crossings]
    for key, step in (("grid61", 1.0), ("dense", 0.5 * min(np.diff(values), default=60.0))):
        sampler.calls = 0
        t0 = time.perf_counter()
        found, stable, points = grid_and_bisect(sampler, 0.0, 60.0, min(step, 1.0))
        row[key] = {"seconds": time.perf_counter() - t0, "evaluations": sampler.calls, "grid": points,
                    "found": found, "stable_samples": stable}
    dense = row["dense"]["found"]
    row["dense_agrees"] = (len(dense) == len(values)
                           and max((abs(a - b) / b for a, b in zip(dense, values)), default=0.0) <= 2 * RESOLUTION)
    row["dense_max_rel"] = max((abs(a - b) / b for a, b in zip(dense, values)), default=0.0) \
        if len(dense) == len(values) else math.nan
    row["uniform_samples"] = 60.0 / (RESOLUTION * 60.0) + 1
    return row


def fmt(t):
    return f"{t:.3g}" if t < 1 else f"{t:.2f}"


def report(rows, args, command, started):
    lines = [HEADING, "", f"Run {started}:", "", "```", command, "```", "",
             "The narrow rig (examples/narrow_rig_robustness.toml, "
             f"{args.terms} polynomial terms, eta = 1), each named design held fixed over 0-60 m/s. "
             "(a) the certificate; (b) LAPACK eigenvalues of the prebuilt A(c) per speed; (c) 61-point grid plus "
             "bisection of each changed step to 1e-8; (d) a grid at half the smallest gap between certified "
             "crossings plus bisection; (e) a uniform grid at 1e-8 resolution, extrapolated from (b). "
             "Ratios are against (a), in the same run.", "",
             "| design | states | crossings | (a) certificate [s] | shifts | solves | (b) eigvals [ms/pt] "
             "| (c) grid61+bisect [s] | crossings seen by (c) | (d) dense+bisect [s] | (d)/(a) | (d) agrees "
             "| (e) uniform 1e-8 [s] | (e)/(a) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|"]
    for name, r in rows.items():
        c = r["cert_obj"]
        uniform = r["uniform_samples"] * r["floor"]
        lines.append(f"| {name} | {r['states']} | {len(c.crossings)} | {fmt(r['cert'])} | {c.shifts} | {c.solves} "
                     f"| {1e3 * r['floor']:.2f} | {fmt(r['grid61']['seconds'])} | {len(r['grid61']['found'])} "
                     f"| {fmt(r['dense']['seconds'])} | {r['dense']['seconds'] / r['cert']:.1f} "
                     f"| {'yes' if r['dense_agrees'] else 'NO'} ({r['dense_max_rel']:.1e}) "
                     f"| {uniform:.3g} | {uniform / r['cert']:.2g} |")
    lines.append("")
    for name, r in rows.items():
        c = r["cert_obj"]
        windows = ", ".join(f"[{lo:.10f}, {hi:.10f}]" for lo, hi in c.stable_intervals) or "none"
        lines.append(f"- {name}: stable on {windows} m/s; certificate runs {', '.join(fmt(t) for t in r['cert_runs'])} s; "
                     f"(d) grid of {r['dense']['grid']} speeds, {r['dense']['evaluations']} eigenvalue evaluations; "
                     f"(c) stable grid speeds {r['grid61']['stable_samples'][:8]}"
                     f"{' ...' if len(r['grid61']['stable_samples']) > 8 else ''}.")
    info = results.machine()
    info["versions"] = f"numpy {np.__version__}, scipy {scipy.__version__}, control {ct.__version__}"
    threads = {v: os.environ[v] for v in results.THREAD_VARIABLES if v in os.environ}
    info["threads"] = ", ".join(f"{k}={v}" for k, v in threads.items()) or "library default"
    lines += ["", "Machine:", ""] + [f"- {k}: {v}" for k, v in info.items()]
    return "\n".join(lines)


def main(args):
    command = "python " + " ".join([os.path.relpath(sys.argv[0])] + sys.argv[1:])
    started = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    model, controllers = build(args.terms)
    names = args.names or list(controllers)
    rows = {}
    for name in names:
        rows[name] = run_design(model, controllers[name], args.repeat)
        print(f"{name}: certificate {rows[name]['cert']:.2f} s", file=sys.stderr)
    text = report(rows, args, command, started)
    print(text)
    if args.write:
        results.write_section(args.write, HEADING, text)


if __name__ == "__main__":
    main(ARGS)
