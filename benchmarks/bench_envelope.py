"""One envelope design on the narrow rig: order 6, 20 design points, certified; where the time goes.

    python benchmarks/bench_envelope.py [--terms 10] [--order 6] [--starts 1] [--iterations 80]
                                        [--threads 1] [--write PATH]

The narrow rig of ``examples/narrow_rig_robustness.toml`` (0.9 m span, 30 mm x
0.9 mm, eta = 1, ``--terms`` polynomial terms; the study file has 30) over the
envelope speed 0-60 m/s, tension 250-350 N: a state-space controller of
``--order`` states (u = -K y) minimising the worst peak gain from the
mid-span force to the deflection at the sensor over a 5 x 4 grid (20 design
points), from HINF1 (balanced-truncated) and ``--starts`` perturbations of it
(``sawblade.closedloop.envelope.design_envelope``), then certified on the 9
lines of the grid (speed at 4 tensions, tension at 5 speeds), points added
where a certificate finds a crossing. Printed: the time split (closed loops:
eigendecompositions, peak searches; gradients: pull-backs; certificates), the
LAPACK reference workload (``results.lapack_reference``, the same process) and
the comparison with the five named designs on a 5 x 5 grid of the envelope.
"""

from __future__ import annotations

import argparse
import datetime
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

HEADING = "## Envelope design of the narrow rig (order 6, 20 design points, certified)"
STUDY = ROOT / "examples" / "narrow_rig_robustness.toml"
ENVELOPE = {"speed": (0.0, 60.0), "tension": (250.0, 350.0)}
GRID = {"speed": 5, "tension": 4}


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terms", type=int, default=10, help="beam terms (default 10; the study file has 30)")
    ap.add_argument("--order", type=int, default=6, help="controller states (default 6)")
    ap.add_argument("--starts", type=int, default=1, help="random perturbations of the start (default 1)")
    ap.add_argument("--iterations", type=int, default=80, help="BFGS iterations per start (default 80)")
    ap.add_argument("--no-table", action="store_true", help="skip the comparison with the named designs")
    results.add_common_arguments(ap, threads=1)
    return ap.parse_args(argv)


ARGS = parse() if __name__ == "__main__" else None
if ARGS is not None:
    results.set_threads(ARGS.threads)

import sawblade as sb  # noqa: E402
from sawblade.closedloop.envelope import design_envelope, envelope_table, format_table  # noqa: E402
from sawblade.studies import design  # noqa: E402


def build(terms):
    import copy

    data = copy.deepcopy(sb.load_study(STUDY).data)
    data["discretisation"]["terms"] = int(terms)
    study = sb.parse_study(data, source=f"{STUDY.name}, {terms} terms")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        named = {t["name"]: design(study, t["name"]).controller for t in study.controllers if t["kind"] != "envelope"}
    return study.model(), named


def run(terms=10, order=6, starts=1, iterations=80, table=True):
    """The design, its time split and (with ``table``) the comparison rows."""
    model, named = build(terms)
    reference = results.lapack_reference()
    t0, c0 = time.perf_counter(), time.process_time()
    result = design_envelope(model, ENVELOPE, order=order, start=named["HINF1"], starts=starts, grid=GRID,
                             iterations=iterations)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {"terms": terms, "states": int(result.controller.nstates), "seconds": seconds, "cpu_seconds": cpu,
           "result": result,
           "lapack_reference_s": reference}
    if table:
        t1 = time.perf_counter()
        out["rows"] = envelope_table(model, dict(named, ENVELOPE=result.controller), ENVELOPE, count=5,
                                     certify=True, lines=3)
        out["table_seconds"] = time.perf_counter() - t1
    return out


def report(out):
    r = out["result"]
    t = r.timings
    lines = [HEADING, "", f"{datetime.date.today()}; " + ", ".join(f"{k}: {v}" for k, v in results.machine().items()),
             "", f"{out['terms']} beam terms, order {r.order}, {t['design_points']} design points "
             f"({t['rounds']} certification round(s)), certified: {r.certified}", "",
             "| part | seconds |", "|---|---|",
             f"| closed loops ({t['loops']} eigendecompositions and peak searches, {t['evaluations']} evaluations) "
             f"| {t['closed_loops']:.2f} |",
             f"| gradients (pull-backs of the active point) | {t['gradients']:.3f} |",
             f"| certificates ({len(r.certificates)} lines a round) | {t['certificates']:.2f} |",
             f"| total | {t['total']:.2f} |",
             f"| CPU time of the design (this process, all threads; on a free core it equals the total) "
             f"| {out['cpu_seconds']:.2f} |",
             f"| LAPACK reference (eig of a 400 x 400 matrix) | {out['lapack_reference_s']:.4f} |", "",
             f"Total / reference: {t['total'] / out['lapack_reference_s']:.0f} (target: the design under 60 s on one "
             f"core). Worst peak gain over the design "
             f"points {r.worst_value:.5g} m/N at {r.worst_point}; starts: "
             + ", ".join(f"{s['name']} {s['value']:.5g}" for s in r.starts)]
    if "rows" in out:
        lines += ["", f"Comparison on a 5 x 5 grid ({out['table_seconds']:.1f} s; worst over each design's stable "
                  "points; certified: speed and tension lines through the 3 x 3 grid):", "", "```",
                  format_table(out["rows"]), "```"]
    return "\n".join(lines)


if __name__ == "__main__":
    out = run(ARGS.terms, ARGS.order, ARGS.starts, ARGS.iterations, not ARGS.no_table)
    text = report(out)
    print(text)
    if ARGS.write:
        results.write_section(ARGS.write, HEADING, text)
