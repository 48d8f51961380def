"""Speed sweep of a 40-term beam against the LAPACK floor (issue 2).

    python benchmarks/bench_speed_sweep.py [--points 2001] [--terms 40] [--repeat 3]
                                           [--threads N] [--write benchmarks/RESULTS.md]

A narrow steel band (span 0.8 m, 30 x 0.9 mm, tension 300 N) on a polynomial
basis, 6 tracked modes, two sweeps:

* ``eta = 0`` (fixed wheels), speed 0 to 0.99 c_cr (c_cr about 38 m/s);
* ``eta = 1``, speed 0 to 60 m/s.

Both are gyroscopic conservative at every point, so every point is solved in
the Hermitian form. In one process and run it times

(a) ``model.sweep("speed", values, count=6, progress=False)``;
(b) the floor: the ``scipy.linalg.eigh`` calls alone, on exactly the Hermitian
    matrices the sweep solved, with its arguments (same eigenvalue subset,
    same driver); they are recorded from one untimed sweep;
(b') the same through the LAPACK routine ``zheevr`` directly, workspace
    queried once (no wrapper), for information;
(c) ``numpy.linalg.eigvals`` of the 2n first-order state matrix per point
    (matrices prebuilt: the eigensolver alone);
(d) ``control.ss(A, B, C, D).poles()`` per point on a few hundred points
    (matrices prebuilt; construction and poles).

Each is timed best-of-``repeat`` with ``time.perf_counter``, the repeats
interleaved so that a change in machine load hits all alike.
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import sys
import time

import results  # benchmarks/results.py: machine facts and RESULTS.md sections

HEADING = "## Speed sweep of a 40-term beam (issue 2)"
INTRO = results.INTRO


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2001, help="points per sweep (default 2001)")
    ap.add_argument("--terms", type=int, default=40, help="basis terms (default 40)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs (default 3)")
    ap.add_argument("--control-points", type=int, default=300,
                    help="points for the python-control route (default 300)")
    results.add_common_arguments(ap)
    return ap.parse_args(argv)


ARGS = parse() if __name__ == "__main__" else None
if ARGS is not None:
    results.set_threads(ARGS.threads)

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.linalg  # noqa: E402

import sawblade as sb  # noqa: E402


def build(terms, eta):
    blade = sb.Blade(span=0.8, width=0.03, thickness=0.9e-3)
    return sb.build_model(blade, sb.Operation(tension=300.0, eta=eta),
                          discretisation=sb.Discretisation("polynomial", terms))


def lapack_calls(calls):
    """Direct ``zheevr`` calls equivalent to the recorded eigh calls, workspace fixed once."""
    from scipy.linalg import lapack

    out = []
    sizes = {}
    for a, args, kw in calls:
        if args or kw.get("driver") != "evr" or kw.get("subset_by_index") is None or a.dtype != complex:
            raise RuntimeError(f"unexpected eigh call: args={args}, kwargs={kw}, dtype={a.dtype}")
        n = a.shape[0]
        if n not in sizes:
            lwork, lrwork, liwork, info = lapack.zheevr_lwork(n, lower=1)
            sizes[n] = dict(lwork=int(np.real(lwork)), lrwork=int(lrwork), liwork=int(liwork))
        lo, hi = kw["subset_by_index"]
        out.append((a, dict(compute_v=1, range="I", lower=int(kw.get("lower", True)), il=lo + 1, iu=hi + 1,
                            **sizes[n])))
    return lapack.zheevr, out


def best_of(repeat, jobs):
    """Run each job ``repeat`` times, interleaved; the least time of each [s]."""
    best = {name: math.inf for name in jobs}
    for _ in range(repeat):
        for name, job in jobs.items():
            t0 = time.perf_counter()
            job()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def case(label, model, values, count, repeat, control_points):
    import control as ct

    result, calls = results.record_eigh(lambda: model.sweep("speed", values, count=count, progress=False))
    hermitian = len(calls)
    if not hermitian:
        raise RuntimeError(f"{label}: the sweep made no scipy.linalg.eigh call to record (no point in the "
                           "Hermitian form, or the solver no longer calls scipy.linalg.eigh)")
    eigh = scipy.linalg.eigh
    zheevr, direct = lapack_calls(calls)
    systems = [model.at(speed=float(c)).state_matrices() for c in values]
    states = [s[0] for s in systems]
    stride = max(1, len(values) // control_points)
    few = systems[::stride]

    def sweep():
        model.sweep("speed", values, count=count, progress=False)

    def floor():
        for a, args, kw in calls:
            eigh(a, *args, **kw)

    def floor_lapack():
        for a, kw in direct:
            zheevr(a, **kw)

    def naive():
        for A in states:
            np.linalg.eigvals(A)

    def control_route():
        for A, B, C, D in few:
            ct.ss(A, B, C, D).poles()

    t = best_of(repeat, {"sweep": sweep, "floor": floor, "floor_lapack": floor_lapack, "naive": naive,
                         "control": control_route})
    # Sanity: the sweep against point-by-point modes on a few points.
    frequencies = result["frequency"].values
    worst = 0.0
    for i in np.linspace(0, len(values) - 1, 11).astype(int):
        ref = np.sort(model.modes(count, speed=float(values[i])).frequencies_rad_s)
        worst = max(worst, float(np.max(np.abs(np.sort(frequencies[i]) - ref) / np.abs(ref))))
    points = len(values)
    per = {
        "sweep": t["sweep"] / points,
        "floor": t["floor"] / points,
        "floor_lapack": t["floor_lapack"] / points,
        "naive": t["naive"] / points,
        "control": t["control"] / len(few),
    }
    return dict(label=label, points=points, hermitian=hermitian, control_points=len(few), total=t["sweep"], per=per,
                size=model.size, candidates=calls[0][2].get("subset_by_index") if calls else None,
                worst=worst, vmax=float(values[-1]))


def machine():
    info = results.machine()
    import control

    info["versions"] = f"numpy {np.__version__}, scipy {scipy.__version__}, control {control.__version__}"
    blas = None
    try:
        cfg = np.show_config(mode="dicts")
        dep = cfg["Build Dependencies"]["blas"]
        blas = f"numpy: {dep.get('name')} {dep.get('version')}"
        cfg = scipy.show_config(mode="dicts")
        dep = cfg["Build Dependencies"]["blas"]
        blas += f"; scipy: {dep.get('name')} {dep.get('version')}"
    except Exception:  # noqa: BLE001 - informational only
        pass
    info["BLAS"] = blas or "unknown"
    threads = {var: os.environ[var] for var in results.THREAD_VARIABLES if var in os.environ}
    try:
        from threadpoolctl import threadpool_info

        pools = threadpool_info()
        info["thread pools"] = "; ".join(f"{p.get('internal_api')} {p.get('version')} "
                                         f"({p.get('num_threads')} threads)" for p in pools) or "none"
    except ImportError:
        info["thread pools"] = "threadpoolctl not installed; " + (
            ", ".join(f"{k}={v}" for k, v in threads.items()) or "no thread variables set (library default)")
    return info


def table(cases):
    lines = [
        "| sweep | points | total (a) [s] | (a) sweep [ms/pt] | (b) eigh floor [ms/pt] | (a)/(b) "
        "| (b') zheevr direct [ms/pt] | (a)/(b') | (c) numpy eigvals [ms/pt] | (c)/(b) "
        "| (d) control poles [ms/pt] | (d)/(b) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in cases:
        p = c["per"]
        lines.append(
            f"| {c['label']} | {c['points']} | {c['total']:.3f} | {1e3 * p['sweep']:.3f} | {1e3 * p['floor']:.3f} "
            f"| **{p['sweep'] / p['floor']:.2f}** | {1e3 * p['floor_lapack']:.3f} | {p['sweep'] / p['floor_lapack']:.2f} "
            f"| {1e3 * p['naive']:.3f} | {p['naive'] / p['floor']:.2f} "
            f"| {1e3 * p['control']:.3f} | {p['control'] / p['floor']:.2f} |")
    return "\n".join(lines)


def section(args, cases, info, command):
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    first = cases[0]
    lo, hi = first["candidates"] if first["candidates"] else (None, None)
    out = [HEADING, "", f"Run {now}:", "", "```", command, "```", "",
           f"Steel band, span 0.8 m, 30 x 0.9 mm, tension 300 N, polynomial basis with {args.terms} terms "
           f"(n = {first['size']}, Hermitian matrices {2 * first['size']} x {2 * first['size']}), "
           f"6 tracked modes; each point asks LAPACK for "
           f"{hi - lo + 1 if lo is not None else '?'} eigenpairs (`subset_by_index`, driver `evr`). "
           f"Best of {args.repeat}, runs interleaved.", "",
           table(cases), "",
           "- (a) `model.sweep(\"speed\", values, count=6, progress=False)`, everything included "
           "(the one-off speed split of the model, the Hermitian matrix of each point, mode shapes, "
           "tracking, the xarray result).",
           "- (b) only the `scipy.linalg.eigh` calls, on exactly the Hermitian matrices the sweep solved "
           "(recorded from one untimed sweep), with the same arguments. The target is (a)/(b) <= 1.3.",
           "- (b') the same eigenproblems through `scipy.linalg.lapack.zheevr` directly, workspace queried "
           "once: LAPACK without the wrapper's checks.",
           "- (c) `numpy.linalg.eigvals` of the 2n x 2n first-order state matrix (prebuilt) per point: "
           "the naive route.",
           f"- (d) `control.ss(A, B, C, D).poles()` on prebuilt matrices, {cases[0]['control_points']} points "
           "of each sweep.",
           "- The two sweeps do the same work per point, so the gap between their ratios shows how much "
           "the machine's load moved the timings during the run.", ""]
    for c in cases:
        out.append(f"- {c['label']}: {c['hermitian']} of {c['points']} points solved in the Hermitian form; "
                   f"largest relative difference from point-by-point `model.modes(6, speed=c)` "
                   f"on 11 points: {c['worst']:.1e}.")
    out += ["", "Machine:", ""]
    out += [f"- {k}: {v}" for k, v in info.items()]
    out.append("")
    return "\n".join(out)


def write(path, text):
    """Replace this script's section of ``path`` (or append it), keeping the others."""
    results.write_section(path, HEADING, text)


def main(args):
    command = "python " + " ".join([os.path.relpath(sys.argv[0])] + sys.argv[1:])
    count = 6
    fixed = build(args.terms, 0.0)
    c_cr = fixed.critical_speed()
    rising = build(args.terms, 1.0)
    cases = [
        case(f"eta = 0, 0 to 0.99 c_cr = {0.99 * c_cr:.2f} m/s", fixed,
             np.linspace(0.0, 0.99 * c_cr, args.points), count, args.repeat, args.control_points),
        case("eta = 1, 0 to 60 m/s", rising, np.linspace(0.0, 60.0, args.points), count, args.repeat,
             args.control_points),
    ]
    info = machine()
    text = section(args, cases, info, command)
    print(text)
    if args.write:
        write(args.write, text)
        print(f"written to {args.write}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(ARGS))
