"""Speed sweep of a moving tensioned plate: reduced Ritz basis against LAPACK and finite elements.

    python benchmarks/bench_plate_sweep.py [--points 61] [--vmax 60] [--workers 2] [--repeat 5]
                                           [--tolerance 1e-6] [--fine 40 16] [--terms NX NY]
                                           [--count K] [--cut C] [--fe-mesh NX NY] [--fe-reference 32 8]
                                           [--threads N] [--write benchmarks/RESULTS.md]

A steel plate 1.0 m x 0.25 m x 1.5 mm (E 200 GPa, rho 7850 kg/m^3, nu 0.3),
simply supported at x = 0 and x = l, free edges, strained by R0 = 40 kN,
fixed wheels (eta = 0; the divergence speed is about 117 m/s), 6 tracked
modes over 61 speeds 0 to 60 m/s. In one process and run:

(1) the Ritz terms: the smallest (nx, ny) whose first 6 frequencies at 0,
    vmax/2 and vmax are within tolerance / 2 of a much finer Ritz model
    (``--fine``, 40 x 16 terms), the other half of the budget being left to
    the reduced basis;
(2) assembly: ``PlateSystem(...)`` of that model, and of a 12 x 8 plate with a
    general (non-separable) stress field, a cutting-edge follower load and a
    feed load over 0.3 to 0.7 m (plane-stress fields from ``sawblade.stress``,
    integrated by 2-D quadrature): first call in the process and least time;
(3) the full dense sweep ``model.sweep("speed", speeds, 6)``;
(4) the reduced sweep: ``r = model.reduced([0, vmax/2, vmax], k,
    tolerance=cut)``, with the count k and the SVD cut that give the fewest
    vectors within tolerance / 10 of the full sweep at every point, then
    ``r.sweep("speed", speeds, 6, workers=2)``; the reduction timed apart;
(5) the LAPACK floor: only the ``scipy.linalg.eigh`` calls of the reduced
    sweep, on exactly its Hermitian matrices and with its arguments
    (recorded from one untimed single-worker sweep; the matrices do not
    depend on the number of workers), in sequence on one thread; and, for
    information, the same eigenproblems split over the workers through
    ``zheevr`` without the GIL (the floor that two cores allow);
(6) the finite-element sweep of the validation tests (``tests/fem_plate.py``:
    Argyris triangles, ARPACK shift-invert about 0 on the sparse matrices for
    the lowest modes, as a careful user of scikit-fem would), on the mesh
    with fewest unknowns within tolerance of its own finer mesh
    (``--fe-reference``): ``moving_plate_frequency_sweep`` over the same
    speeds (assembly included), and that function's per-speed solves alone
    on a prebuilt assembly.

Each job is timed with ``time.perf_counter``: the least time over ``repeat``
interleaved rounds (a change in machine load hits all alike), short jobs run
several times in each round.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import math
import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import results  # benchmarks/results.py: machine facts and RESULTS.md sections

HEADING = "## Speed sweep of a moving tensioned plate (reduced basis, LAPACK, finite elements)"
COUNT = 6


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=61, help="speeds in the sweep (default 61)")
    ap.add_argument("--vmax", type=float, default=60.0, help="highest speed [m/s] (default 60)")
    ap.add_argument("--workers", type=int, default=2, help="threads of the reduced sweep (default 2)")
    ap.add_argument("--repeat", type=int, default=5, help="least time of this many interleaved rounds (default 5)")
    ap.add_argument("--tolerance", type=float, default=1e-6,
                    help="relative accuracy of the 6 frequencies against the finer models (default 1e-6)")
    ap.add_argument("--fine", type=int, nargs=2, default=(40, 16), metavar=("NX", "NY"),
                    help="terms of the fine Ritz reference (default 40 16)")
    ap.add_argument("--terms", type=int, nargs=2, default=None, metavar=("NX", "NY"),
                    help="Ritz terms of the swept model (default: the least that meet tolerance / 2)")
    ap.add_argument("--count", type=int, default=None,
                    help="modes per sample speed of the reduced basis (default: chosen with --cut for the "
                         "fewest vectors within tolerance / 10)")
    ap.add_argument("--cut", type=float, default=None,
                    help="relative singular-value cut of the reduced basis (default: chosen with --count)")
    ap.add_argument("--fe-mesh", type=int, nargs=2, default=None, metavar=("NX", "NY"),
                    help="finite-element mesh, rectangles along and across (default: the coarsest within "
                         "tolerance of --fe-reference)")
    ap.add_argument("--fe-reference", type=int, nargs=2, default=(32, 8), metavar=("NX", "NY"),
                    help="finer finite-element mesh the FE mesh is checked against (default 32 8)")
    results.add_common_arguments(ap)
    return ap.parse_args(argv)


ARGS = parse() if __name__ == "__main__" else None
if ARGS is not None:
    results.set_threads(ARGS.threads)

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

import sawblade as sb  # noqa: E402
sweep_module = importlib.import_module("sawblade.sweep")  # (sawblade.sweep is the function)  # noqa: E402
from sawblade.plate import PlateSystem  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))
sys.path.insert(0, HERE)
import fem_plate as fp  # noqa: E402
from bench_speed_sweep import machine  # noqa: E402

SPAN, WIDTH, THICKNESS, TENSION = 1.0, 0.25, 1.5e-3, 40e3
MATERIAL = sb.Material(youngs_modulus=200e9, density=7850.0, poisson_ratio=0.3)
BLADE = sb.Blade(model="plate", span=SPAN, width=WIDTH, thickness=THICKNESS, material=MATERIAL)
OPERATION = sb.Operation(tension=TENSION, eta=0.0)
CUTTING = (sb.Load("follower", 2e3, region=(0.3, 0.7), edge="cutting"),
           sb.Load("feed", 1e3, region=(0.3, 0.7), edge="cutting"))
FE_STRESS = fp.uniform_strain(TENSION, WIDTH)


def plate(terms, loads=()):
    return PlateSystem(BLADE, OPERATION, loads=loads, discretisation=sb.Discretisation(terms=tuple(terms)))


def ritz_frequencies(model, speeds):
    return np.array([model.modes(COUNT, speed=float(c)).frequencies_rad_s for c in speeds])


def fe_sweep(mesh, speeds):
    return fp.moving_plate_frequency_sweep(SPAN, WIDTH, THICKNESS, speeds, FE_STRESS, count=COUNT,
                                           youngs_modulus=MATERIAL.youngs_modulus, density=MATERIAL.density,
                                           poisson_ratio=MATERIAL.poisson_ratio, nx=mesh[0], ny=mesh[1])


def fe_assemble(mesh):
    return fp.assemble_plate(SPAN, WIDTH, THICKNESS, 0.0, FE_STRESS, youngs_modulus=MATERIAL.youngs_modulus,
                             density=MATERIAL.density, poisson_ratio=MATERIAL.poisson_ratio, nx=mesh[0], ny=mesh[1])


def fe_solves(system, speeds):
    """The per-speed loop of ``moving_plate_frequency_sweep`` on a prebuilt assembly."""
    rows = []
    for c in speeds:
        m, g, k = system.at_speed(c)
        rows.append(fp.symmetric_frequencies(m, k, COUNT) if c == 0.0 else fp.gyroscopic_frequencies(m, g, k, COUNT))
    return np.array(rows)


def worst(a, b):
    return float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0)))


def per_speed(a, b):
    return np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0), axis=1)


# -- (1) Ritz terms ---------------------------------------------------------
def choose_terms(reference, check, budget, fixed=None):
    """The least (nx, ny) (by size) within ``budget`` of the fine model at the check speeds, and a table."""
    cache = {}

    def error(terms):
        if terms not in cache:
            cache[terms] = per_speed(ritz_frequencies(plate(terms), check), reference)
        return cache[terms]

    if fixed is not None:
        chosen = tuple(fixed)
    else:
        candidates = sorted(((nx, ny) for nx in range(6, 33, 2) for ny in range(3, 15)),
                            key=lambda t: (t[0] * t[1], t[0]))
        chosen = next((t for t in candidates if error(t).max() <= budget), None)
        if chosen is None:
            raise RuntimeError("no Ritz terms up to 32 x 14 meet the tolerance")
    nx, ny = chosen
    rows = []
    for t in [(nx - 2, ny), (nx, ny - 1), (nx, ny), (nx + 2, ny), (nx, ny + 1)]:
        if min(t) >= 2:
            rows.append((t, t[0] * t[1], error(t)))
    return chosen, rows


# -- (4) reduced basis --------------------------------------------------------
CUTS = (1e-10, 1e-8, 1e-6, 1e-5, 1e-4, 1e-3)


def choose_basis(model, samples, speeds, full, budget, count=None, cut=None):
    """The (modes per sample, SVD cut) giving the smallest reduced basis within ``budget`` of the full sweep.

    For each relative singular-value cut, the least count that meets the
    budget at every point of the sweep; then the cut with the fewest vectors.
    Returns the choice and, per cut, ``(cut, k, r, error, error at k - 1)``.
    """
    rows = []
    for c in ([cut] if cut is not None else CUTS):
        previous = math.nan
        for k in ([count] if count is not None else range(2, 25)):
            r = model.reduced(samples, k, tolerance=c)
            err = worst(r.sweep("speed", speeds, COUNT, progress=False)["frequency"].values, full)
            if count is not None or err <= budget:
                rows.append((c, k, r.size, err, previous))
                break
            previous = err
    if not rows:
        raise RuntimeError("no reduced basis up to 24 modes per sample meets the tolerance")
    best = min(rows, key=lambda row: (row[2], -row[0]))
    return (best[1], best[0]), rows


# -- (6) finite-element mesh --------------------------------------------------
def choose_mesh(reference, check, tolerance, fixed=None):
    """The FE mesh with fewest unknowns within ``tolerance`` of the reference mesh, and a table."""
    candidates = [fixed] if fixed is not None else [(4 * ny, ny) for ny in range(2, 7)] + [(3 * ny, ny) for ny in
                                                                                           range(3, 7)]
    rows = []
    for mesh in candidates:
        system = fe_assemble(mesh)
        rows.append((tuple(mesh), system.M.shape[0], per_speed(fe_sweep(mesh, check), reference)))
    rows.sort(key=lambda row: row[1])
    if fixed is not None:
        return tuple(fixed), rows
    chosen = next((row[0] for row in rows if row[2].max() <= tolerance), None)
    if chosen is None:
        raise RuntimeError("no finite-element mesh up to 24 x 6 meets the tolerance")
    return chosen, rows


# -- spies --------------------------------------------------------------------


def solver_paths(run):
    """How many points ``run()`` solved on the fast Hermitian speed path, and how many otherwise."""
    counts = {"fast": 0, "other": 0, "unlocked": 0}
    hermitian, general = sweep_module.hermitian, sweep_module.eigenmodes
    unlocked = getattr(sweep_module, "_UnlockedTopEigenpairs", None)
    lock = threading.Lock()

    def add(key):
        with lock:
            counts[key] += 1

    def fast(system, count, mass_factor=None, matrix=None):
        add("fast" if matrix is not None else "other")
        return hermitian(system, count, mass_factor=mass_factor, matrix=matrix)

    def other(*args, **kwargs):
        add("other")
        return general(*args, **kwargs)

    sweep_module.hermitian, sweep_module.eigenmodes = fast, other
    if unlocked is not None:
        solve = unlocked.__call__

        def spy(self, matrix):
            add("fast")
            add("unlocked")
            return solve(self, matrix)

        unlocked.__call__ = spy
    try:
        run()
    finally:
        sweep_module.hermitian, sweep_module.eigenmodes = hermitian, general
        if unlocked is not None:
            unlocked.__call__ = solve
    return counts


def unlocked_floor(calls, workers):
    """The recorded eigenproblems on ``workers`` threads by LAPACK without the GIL, or None if unavailable."""
    unlocked = getattr(sweep_module, "_UnlockedTopEigenpairs", None)
    if unlocked is None or not unlocked.available():
        return None
    size = calls[0][0].shape[0]
    lo, hi = calls[0][2]["subset_by_index"]
    if hi != size - 1 or any(a.shape[0] != size or kw["subset_by_index"] != [lo, hi] for a, _, kw in calls):
        return None
    matrices = [a for a, _, _ in calls]
    chunks = [matrices[i::workers] for i in range(workers)]
    solvers = [unlocked(size, hi - lo + 1) for _ in range(workers)]

    def run():
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(lambda i: [solvers[i](a) for a in chunks[i]], range(workers)))

    return run


def best_of(repeat, jobs, least=0.2):
    """Least time of each job [s]: ``repeat`` interleaved rounds, each running a job for at least ``least`` s."""
    estimate = {}
    for name, job in jobs.items():  # warm-up and an estimate of each job's time
        t0 = time.perf_counter()
        job()
        estimate[name] = time.perf_counter() - t0
    best = {name: math.inf for name in jobs}
    for _ in range(repeat):
        for name, job in jobs.items():
            for _ in range(max(1, math.ceil(least / max(estimate[name], 1e-9)))):
                t0 = time.perf_counter()
                job()
                best[name] = min(best[name], time.perf_counter() - t0)
    return best


# -- report -------------------------------------------------------------------
def fmt_errors(errors):
    return " / ".join(f"{e:.1e}" for e in errors)


def section(args, res, info, command):
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    t, n = res["t"], res["points"]
    per = {key: value / n for key, value in t.items()}
    check = " / ".join(f"{c:g}" for c in res["check"])
    samples = ", ".join(f"{c:g}" for c in res["samples"])
    nx, ny = res["terms"]
    fnx, fny = args.fine
    w = args.workers
    ritz_total = t["assembly"] + t["reduce"] + t["reduced"]
    speedup = t["fe"] / ritz_total
    cut = res["cut"]
    floor2 = [[], []]
    if "floor_parallel" in t:
        floor2 = [[f"| (5') | the same eigenproblems, `zheevr` without the GIL on {w} threads "
                   f"| {t['floor_parallel']:.4f} | {1e3 * per['floor_parallel']:.3f} |"],
                  [f"| (4)/(5') reduced sweep / LAPACK floor on {w} threads "
                   f"| {t['reduced'] / t['floor_parallel']:.2f} |"]]
    out = [HEADING, "", f"Run {now}:", "", "```", command, "```", "",
           f"Steel plate {SPAN:g} m x {WIDTH:g} m x {1e3 * THICKNESS:g} mm, R0 = {TENSION / 1e3:g} kN, "
           f"eta = 0 (divergence at {res['critical']:.1f} m/s), {n} speeds 0 to {args.vmax:g} m/s, "
           f"{COUNT} tracked modes, tolerance {args.tolerance:g} on the frequencies against much finer models. "
           f"Least time of {args.repeat} interleaved rounds (short jobs repeated within each round for 0.2 s).", "",
           "| step | what | total [s] | per point [ms] |",
           "|---|---|---:|---:|",
           f"| (2) | assembly, {nx} x {ny} terms (n = {res['size']}) | {t['assembly']:.4f} | |",
           f"| (2) | assembly, 12 x 8 terms, cutting follower + feed (general stress field), first call "
           f"in the process | {res['cutting_cold']:.4f} | |",
           f"| (2) | the same, least time | {t['assembly_cutting']:.4f} | |",
           f"| (3) | full dense sweep `model.sweep(\"speed\", speeds, 6)` | {t['full']:.3f} "
           f"| {1e3 * per['full']:.3f} |",
           f"| (4) | reduction `model.reduced([{samples}], {res['k']}, tolerance={cut:g})` (r = {res['reduced_size']}) "
           f"| {t['reduce']:.4f} | {1e3 * per['reduce']:.3f} |",
           f"| (4) | reduced sweep `r.sweep(\"speed\", speeds, 6, workers={w})` | {t['reduced']:.4f} "
           f"| **{1e3 * per['reduced']:.3f}** |",
           f"| (4') | the same, `workers=1` | {t['reduced1']:.4f} | {1e3 * per['reduced1']:.3f} |",
           *([f"| (4'') | the same, `workers={w}` on `scipy.linalg.eigh` (holds the GIL: the route before this "
              f"benchmark) | {t['reduced_locked']:.4f} | {1e3 * per['reduced_locked']:.3f} |"]
             if "reduced_locked" in t else []),
           f"| (5) | LAPACK floor: the {res['floor_calls']} `scipy.linalg.eigh` calls of (4) alone, in sequence "
           f"| {t['floor']:.4f} | **{1e3 * per['floor']:.3f}** |",
           *floor2[0],
           f"| (6) | FE sweep `moving_plate_frequency_sweep`, mesh {res['fe_mesh'][0]} x {res['fe_mesh'][1]} "
           f"({res['fe_size']} unknowns), assembly included | {t['fe']:.3f} | {1e3 * per['fe']:.3f} |",
           f"| (6) | the same, its per-speed solves alone (prebuilt assembly) | {t['fe_solve']:.3f} "
           f"| **{1e3 * per['fe_solve']:.3f}** |",
           f"| (6) | FE assembly alone | {t['fe_assembly']:.3f} | |",
           "",
           "| ratio | value |",
           "|---|---:|",
           f"| (4)/(5) reduced sweep / LAPACK floor | **{t['reduced'] / t['floor']:.2f}** |",
           f"| (4')/(5) the same, one worker | {t['reduced1'] / t['floor']:.2f} |",
           *floor2[1],
           f"| (6)/(4) FE solves / reduced sweep | **{t['fe_solve'] / t['reduced']:.1f}** |",
           f"| (6)/(4') the same, both on one thread | {t['fe_solve'] / t['reduced1']:.1f} |",
           f"| (6)/(4) end to end: FE sweep with assembly / Ritz assembly + reduction + reduced sweep "
           f"| **{speedup:.1f}** |",
           f"| (3)/(4) full dense sweep / reduced sweep | {t['full'] / t['reduced']:.1f} |",
           f"| (3)/(4) end to end: assembly + full sweep / assembly + reduction + reduced sweep "
           f"| {(t['assembly'] + t['full']) / ritz_total:.1f} |",
           f"| (6)/(3) FE solves / full dense sweep | {t['fe_solve'] / t['full']:.1f} |",
           "",
           f"(1) Ritz terms: the least (nx, ny) whose first 6 frequencies at {check} m/s are within "
           f"{0.5 * args.tolerance:g} (half the tolerance) of {fnx} x {fny} terms (n = {fnx * fny}); "
           f"relative errors at {check} m/s:", "",
           "| terms | n | error |", "|---|---:|---|"]
    for terms, size, errors in res["term_rows"]:
        mark = " **(chosen)**" if tuple(terms) == tuple(res["terms"]) else ""
        out.append(f"| {terms[0]} x {terms[1]}{mark} | {size} | {fmt_errors(errors)} |")
    out += ["", f"(4) Reduced basis: real and imaginary parts of the mode shapes at [{samples}] m/s, "
                "orthonormalised by SVD and cut at a relative singular value; for each cut the least modes per "
                f"sample whose sweep is within {0.1 * args.tolerance:g} (a tenth of the tolerance) of the full "
                "sweep (3) at every point, and the cut that leaves the fewest vectors:", "",
            "| SVD cut | modes per sample | r | largest relative difference from (3) | the same, one mode fewer |",
            "|---:|---:|---:|---:|---:|"]
    for c, k, size, err, previous in res["basis_rows"]:
        mark = " **(chosen)**" if (k, c) == (res["k"], cut) else ""
        out.append(f"| {c:g}{mark} | {k} | {size} | {err:.1e} | {previous:.1e} |")
    out += ["", f"The same number of stationary modes (`model.modal({res['reduced_size']})`): "
                f"{res['modal_error']:.1e} from (3).",
            "", f"(6) Finite-element mesh (rectangles along x, across; two triangles each): the one with fewest "
                f"unknowns within {args.tolerance:g} of the {args.fe_reference[0]} x {args.fe_reference[1]} mesh "
                f"({res['fe_reference_size']} unknowns) at {check} m/s:", "",
            "| mesh | unknowns | error against the finer mesh |", "|---|---:|---|"]
    for mesh, size, errors in res["mesh_rows"]:
        mark = " **(chosen)**" if tuple(mesh) == tuple(res["fe_mesh"]) else ""
        out.append(f"| {mesh[0]} x {mesh[1]}{mark} | {size} | {fmt_errors(errors)} |")
    pf, pr = res["paths_full"], res["paths_reduced"]
    threads = ("BLAS on one thread (`--threads 1`): the parallelism is the sweep's own worker threads, each "
               "with single-threaded LAPACK, rather than OpenBLAS threads inside each small eigenproblem"
               if args.threads == 1 else f"BLAS threads: {args.threads or 'library default'}")
    out += ["", "Notes:", "",
            f"- {threads}; the FE sweep runs as in the validation tests (SuperLU and ARPACK, one point after "
            "another), so (6)/(4') is the one-core comparison and (6)/(4) the one with both cores on the Ritz side.",
            "- `scipy.linalg.eigh` holds the GIL, so worker threads calling it ran one at a time ((4'') is no "
            "faster than (4')). Solvers made in a worker thread of `sweep_points` now call the same LAPACK routine "
            "(`zheevr`, same arguments and workspace) through scipy's Cython LAPACK API by `ctypes`, which "
            "releases the GIL (`sawblade.sweep._UnlockedTopEigenpairs`): the same numbers to the bit, in parallel. "
            "A single-worker sweep still calls `scipy.linalg.eigh`, which is what (5) records.",
            "- The machine is shared: the load averages below show other jobs running during the run; the least "
            "times are kept, and the ratios come from the same interleaved rounds.",
            ]
    out += ["", "Checks:", "",
            f"- Fast Hermitian speed path: full sweep {pf['fast']} of {n} points, reduced sweep with {w} workers "
            f"{pr['fast']} of {n} ({pr['unlocked']} of them by `zheevr` without the GIL); other routes: "
            f"{pf['other']} and {pr['other']}.",
            f"- Each point asks LAPACK for {res['subset']} eigenpairs (`subset_by_index`, driver `evr`) of a "
            f"{res['hermitian_size']} x {res['hermitian_size']} Hermitian matrix (full model: "
            f"{2 * res['size']} x {2 * res['size']}).",
            f"- Reduced sweep (4) against the full sweep (3), all {n} points: {res['reduced_vs_full']:.1e}; "
            f"with {w} workers the same numbers to the bit as with one: {res['parallel_identical']}.",
            f"- Reduced sweep (4) against the fine Ritz model at {res['final_speeds']} m/s: "
            f"**{res['reduced_vs_fine']:.1e}** (target {args.tolerance:g}); the FE reference mesh against the fine "
            f"Ritz model: {res['fe_reference_vs_fine']:.1e}.",
            f"- FE sweep (6) against the reduced Ritz sweep (4), all {n} points: {res['fe_vs_reduced']:.1e}; "
            f"against the fine Ritz model at {res['final_speeds']} m/s: {res['fe_vs_fine']:.1e}.",
            f"- Assembly target (12 x 8 terms with a general stress field under 1 s): "
            f"{'met' if max(res['cutting_cold'], t['assembly_cutting']) < 1.0 else 'missed'}; speed target "
            f"((6)/(4) at least 10, both ratios): "
            f"{'met' if min(t['fe_solve'] / t['reduced'], speedup) >= 10 else 'missed'}.",
            "", "Machine:", ""]
    out += [f"- {k}: {v}" for k, v in info.items()]
    out.append("")
    return "\n".join(out)


def write(path, text):
    """Replace this script's section of ``path`` (or append it), keeping the others."""
    results.write_section(path, HEADING, text)


def log(message):
    print(message, file=sys.stderr, flush=True)


def main(args):
    command = "python " + " ".join([os.path.relpath(sys.argv[0])] + sys.argv[1:])
    load_start = "%.2f %.2f %.2f" % os.getloadavg()
    res = {"points": args.points}
    # (2) first, so that nothing earlier warms it up
    t0 = time.perf_counter()
    plate((12, 8), CUTTING)
    res["cutting_cold"] = time.perf_counter() - t0

    speeds = np.linspace(0.0, args.vmax, args.points)
    check = [0.0, 0.5 * args.vmax, args.vmax]
    final_idx = np.unique(np.round(np.linspace(0, args.points - 1, 5)).astype(int))
    final_speeds = speeds[final_idx]
    res["check"], res["final_speeds"] = check, ", ".join(f"{c:g}" for c in final_speeds)
    samples = check

    log(f"fine Ritz model {args.fine[0]} x {args.fine[1]} at {len(final_speeds)} speeds")
    fine = plate(args.fine)
    fine_final = ritz_frequencies(fine, final_speeds)
    fine_check = ritz_frequencies(fine, check)

    # (1)
    terms, res["term_rows"] = choose_terms(fine_check, check, 0.5 * args.tolerance, args.terms)
    res["terms"] = terms
    model = plate(terms)
    res["size"] = model.size
    res["critical"] = model.critical_speed()
    log(f"Ritz terms {terms} (n = {model.size})")

    # (3) and (4): choices and checks, untimed
    full = model.sweep("speed", speeds, COUNT, progress=False)["frequency"].values
    (k, cut), res["basis_rows"] = choose_basis(model, samples, speeds, full, 0.1 * args.tolerance,
                                               args.count, args.cut)
    res["k"], res["cut"], res["samples"] = k, cut, samples
    r = model.reduced(samples, k, tolerance=cut)
    res["reduced_size"] = r.size
    res["modal_error"] = worst(model.modal(r.size).sweep("speed", speeds, COUNT, progress=False)["frequency"].values,
                               full)
    log(f"reduced basis: {k} modes per sample, cut {cut:g}, r = {r.size}")
    reduced, calls = results.record_eigh(lambda: r.sweep("speed", speeds, COUNT, progress=False)["frequency"].values)
    if not calls:
        raise RuntimeError("the reduced sweep made no scipy.linalg.eigh call to record")
    parallel = r.sweep("speed", speeds, COUNT, progress=False, workers=args.workers)["frequency"].values
    res["parallel_identical"] = "yes" if np.array_equal(parallel, reduced) else (
        f"no (largest relative difference {worst(parallel, reduced):.1e})")
    res["floor_calls"] = len(calls)
    lo, hi = calls[0][2]["subset_by_index"]
    res["subset"], res["hermitian_size"] = hi - lo + 1, calls[0][0].shape[0]
    res["reduced_vs_full"] = worst(reduced, full)
    res["reduced_vs_fine"] = worst(np.sort(reduced[final_idx], axis=1), fine_final)
    res["paths_full"] = solver_paths(lambda: model.sweep("speed", speeds, COUNT, progress=False))
    res["paths_reduced"] = solver_paths(
        lambda: r.sweep("speed", speeds, COUNT, progress=False, workers=args.workers))

    # (6)
    log(f"finite-element reference mesh {args.fe_reference[0]} x {args.fe_reference[1]}")
    fe_reference = fe_sweep(args.fe_reference, check)
    res["fe_reference_size"] = fe_assemble(args.fe_reference).M.shape[0]
    res["fe_reference_vs_fine"] = worst(fe_reference, fine_check)
    mesh, res["mesh_rows"] = choose_mesh(fe_reference, check, args.tolerance, args.fe_mesh)
    res["fe_mesh"] = mesh
    system = fe_assemble(mesh)
    res["fe_size"] = system.M.shape[0]
    log(f"finite-element mesh {mesh} ({res['fe_size']} unknowns): sweep")
    fe = fe_sweep(mesh, speeds)
    res["fe_vs_reduced"] = worst(np.sort(fe, axis=1), np.sort(reduced, axis=1))
    res["fe_vs_fine"] = worst(fe[final_idx], fine_final)

    eigh = scipy.linalg.eigh

    def floor():
        for a, a_args, kw in calls:
            eigh(a, *a_args, **kw)

    jobs = {
        "assembly": lambda: plate(terms),
        "assembly_cutting": lambda: plate((12, 8), CUTTING),
        "full": lambda: model.sweep("speed", speeds, COUNT, progress=False),
        "reduce": lambda: model.reduced(samples, k, tolerance=cut),
        "reduced": lambda: r.sweep("speed", speeds, COUNT, progress=False, workers=args.workers),
        "reduced1": lambda: r.sweep("speed", speeds, COUNT, progress=False),
        "floor": floor,
        "fe": lambda: fe_sweep(mesh, speeds),
        "fe_assembly": lambda: fe_assemble(mesh),
        "fe_solve": lambda: fe_solves(system, speeds),
    }
    parallel_floor = unlocked_floor(calls, args.workers) if args.workers > 1 else None
    if parallel_floor is not None:
        jobs["floor_parallel"] = parallel_floor
        unlocked = sweep_module._UnlockedTopEigenpairs

        def locked():
            # the workers on scipy.linalg.eigh, which holds the GIL (the sweep before the unlocked route)
            saved, unlocked._routine = unlocked._routine, False
            try:
                r.sweep("speed", speeds, COUNT, progress=False, workers=args.workers)
            finally:
                unlocked._routine = saved

        jobs["reduced_locked"] = locked
    log(f"timing, least of {args.repeat} rounds")
    res["t"] = best_of(args.repeat, jobs)
    info = machine()
    info["load average (1, 5, 15 min) at the start"] = load_start
    info["reduced-sweep workers"] = args.workers
    text = section(args, res, info, command)
    print(text)
    if args.write:
        write(args.write, text)
        log(f"written to {args.write}")
    return 0


if __name__ == "__main__":
    sys.exit(main(ARGS))
