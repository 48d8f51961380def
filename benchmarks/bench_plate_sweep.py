"""Speed sweep of a moving tensioned plate: reduced Ritz basis against LAPACK and finite elements.

    python benchmarks/bench_plate_sweep.py [--points 61] [--vmax 60] [--workers 2] [--repeat 3]
                                           [--tolerance 1e-6] [--fine 40 16] [--terms NX NY] [--count K]
                                           [--fe-mesh NX NY] [--fe-reference 32 8]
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
    integrated by 2-D quadrature): first call in the process and best of;
(3) the full dense sweep ``model.sweep("speed", speeds, 6)``;
(4) the reduced sweep: ``r = model.reduced([0, vmax/2, vmax], k)`` (k the
    least count whose sweep is within tolerance / 10 of the full one) and
    ``r.sweep("speed", speeds, 6, workers=2)``, the reduction timed apart;
(5) the LAPACK floor: only the ``scipy.linalg.eigh`` calls the reduced sweep
    made, on exactly its Hermitian matrices and with its arguments (recorded
    from one untimed single-worker sweep; the matrices do not depend on the
    number of workers), in sequence on one thread;
(6) the finite-element sweep of the validation tests (``tests/fem_plate.py``:
    Argyris triangles, ARPACK shift-invert about 0 on the sparse matrices for
    the lowest modes, as a careful user of scikit-fem would), on the coarsest
    mesh within tolerance of its own finer mesh (``--fe-reference``):
    ``moving_plate_frequency_sweep`` over the same speeds (assembly included),
    and the per-speed solves of that function alone on a prebuilt assembly.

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

HEADING = "## Speed sweep of a moving tensioned plate (reduced basis, LAPACK, finite elements)"
COUNT = 6


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=61, help="speeds in the sweep (default 61)")
    ap.add_argument("--vmax", type=float, default=60.0, help="highest speed [m/s] (default 60)")
    ap.add_argument("--workers", type=int, default=2, help="threads of the reduced sweep (default 2)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs (default 3)")
    ap.add_argument("--tolerance", type=float, default=1e-6,
                    help="relative accuracy of the 6 frequencies against the finer models (default 1e-6)")
    ap.add_argument("--fine", type=int, nargs=2, default=(40, 16), metavar=("NX", "NY"),
                    help="terms of the fine Ritz reference (default 40 16)")
    ap.add_argument("--terms", type=int, nargs=2, default=None, metavar=("NX", "NY"),
                    help="Ritz terms of the swept model (default: the least that meet tolerance / 2)")
    ap.add_argument("--count", type=int, default=None,
                    help="modes per sample speed of the reduced basis (default: the least within tolerance / 10)")
    ap.add_argument("--fe-mesh", type=int, nargs=2, default=None, metavar=("NX", "NY"),
                    help="finite-element mesh, rectangles along and across (default: the coarsest within "
                         "tolerance of --fe-reference)")
    ap.add_argument("--fe-reference", type=int, nargs=2, default=(32, 8), metavar=("NX", "NY"),
                    help="finer finite-element mesh the FE mesh is checked against (default 32 8)")
    ap.add_argument("--threads", type=int, default=None,
                    help="set OPENBLAS/OMP/MKL_NUM_THREADS before numpy loads (default: leave as is)")
    ap.add_argument("--write", metavar="PATH", default=None, help="write the results section into this markdown file")
    return ap.parse_args(argv)


ARGS = parse() if __name__ == "__main__" else None
if ARGS is not None and ARGS.threads is not None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(ARGS.threads)

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

import sawblade as sb  # noqa: E402
import sawblade.sweep as sweep_module  # noqa: E402
from sawblade.plate import PlateSystem  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))
sys.path.insert(0, HERE)
import fem_plate as fp  # noqa: E402
from bench_speed_sweep import best_of, machine  # noqa: E402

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
def choose_count(model, samples, speeds, full, budget, fixed=None):
    """The least modes-per-sample whose reduced sweep is within ``budget`` of the full one, and a table."""
    rows = []
    for k in ([fixed] if fixed is not None else range(2, 25)):
        r = model.reduced(samples, k)
        err = worst(r.sweep("speed", speeds, COUNT, progress=False)["frequency"].values, full)
        rows.append((k, r.size, err))
        if fixed is not None or err <= budget:
            return k, rows
    raise RuntimeError("no count up to 24 meets the tolerance")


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
def record_eigh(run):
    """What ``run()`` returns and the (matrix, args, kwargs) of every per-point eigh call it made."""
    calls = []
    original = scipy.linalg.eigh

    def spy(a, *args, **kwargs):
        # the per-point solves ask for a subset; the one-off set-up of a speed
        # sweep (a generalised problem for the speed split) is not the floor
        if not args and kwargs.get("subset_by_index") is not None:
            calls.append((np.array(a, order="K", copy=True), args, dict(kwargs)))
        return original(a, *args, **kwargs)

    scipy.linalg.eigh = spy
    try:
        result = run()
    finally:
        scipy.linalg.eigh = original
    return result, calls


def solver_paths(run):
    """How many points ``run()`` solved on the fast Hermitian speed path, and how many otherwise."""
    counts = {"fast": 0, "other": 0}
    hermitian, general = sweep_module._hermitian, sweep_module.eigenmodes

    def fast(system, count, mass_factor=None, matrix=None):
        counts["fast" if matrix is not None else "other"] += 1
        return hermitian(system, count, mass_factor=mass_factor, matrix=matrix)

    def other(*args, **kwargs):
        counts["other"] += 1
        return general(*args, **kwargs)

    sweep_module._hermitian, sweep_module.eigenmodes = fast, other
    try:
        run()
    finally:
        sweep_module._hermitian, sweep_module.eigenmodes = hermitian, general
    return counts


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
    ritz_total = t["assembly"] + t["reduce"] + t["reduced"]
    fe_total = t["fe"]
    out = [HEADING, "", f"Run {now}:", "", "```", command, "```", "",
           f"Steel plate {SPAN:g} m x {WIDTH:g} m x {1e3 * THICKNESS:g} mm, R0 = {TENSION / 1e3:g} kN, "
           f"eta = 0 (divergence at {res['critical']:.1f} m/s), {n} speeds 0 to {args.vmax:g} m/s, "
           f"{COUNT} tracked modes, tolerance {args.tolerance:g} on the frequencies. "
           f"Best of {args.repeat}, runs interleaved; {args.workers} workers for the reduced sweep.", "",
           "| step | what | total [s] | per point [ms] |",
           "|---|---|---:|---:|",
           f"| (2) | assembly, {nx} x {ny} terms (n = {res['size']}) | {t['assembly']:.4f} | |",
           f"| (2) | assembly, 12 x 8 terms, cutting follower + feed (general stress field), first call "
           f"in the process | {res['cutting_cold']:.4f} | |",
           f"| (2) | the same, best of {args.repeat} | {t['assembly_cutting']:.4f} | |",
           f"| (3) | full dense sweep `model.sweep(\"speed\", speeds, 6)` | {t['full']:.3f} "
           f"| {1e3 * per['full']:.3f} |",
           f"| (4) | reduction `model.reduced([{samples}], {res['k']})` (r = {res['reduced_size']}) "
           f"| {t['reduce']:.4f} | {1e3 * per['reduce']:.3f} |",
           f"| (4) | reduced sweep `r.sweep(\"speed\", speeds, 6, workers={args.workers})` | {t['reduced']:.4f} "
           f"| **{1e3 * per['reduced']:.3f}** |",
           f"| (4') | the same, `workers=1` | {t['reduced1']:.4f} | {1e3 * per['reduced1']:.3f} |",
           f"| (5) | LAPACK floor: its {res['floor_calls']} `scipy.linalg.eigh` calls alone, one thread "
           f"| {t['floor']:.4f} | **{1e3 * per['floor']:.3f}** |",
           f"| (6) | FE sweep `moving_plate_frequency_sweep`, mesh {res['fe_mesh'][0]} x {res['fe_mesh'][1]} "
           f"({res['fe_size']} unknowns), assembly included | {t['fe']:.3f} | {1e3 * per['fe']:.3f} |",
           f"| (6) | the same, solves alone (prebuilt assembly) | {t['fe_solve']:.3f} "
           f"| **{1e3 * per['fe_solve']:.3f}** |",
           f"| (6) | FE assembly alone | {t['fe_assembly']:.3f} | |",
           "",
           "| ratio | value |",
           "|---|---:|",
           f"| (4)/(5) reduced sweep / LAPACK floor | **{t['reduced'] / t['floor']:.2f}** |",
           f"| (4')/(5) the same with one worker | {t['reduced1'] / t['floor']:.2f} |",
           f"| (6)/(4) FE solves / reduced sweep | **{t['fe_solve'] / t['reduced']:.1f}** |",
           f"| (6)/(4) end to end: FE with assembly / Ritz assembly + reduction + reduced sweep "
           f"| **{fe_total / ritz_total:.1f}** |",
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
    out += ["", f"(4) Reduced basis: vectors at [{samples}] m/s (real and imaginary parts, SVD-orthonormalised, "
                f"cut at 1e-10), the least modes per sample whose sweep is within {0.1 * args.tolerance:g} "
                "of the full sweep at every point:", "",
            "| modes per sample | r | largest relative difference from (3) over the sweep |", "|---:|---:|---:|"]
    for k, size, err in res["count_rows"]:
        mark = " **(chosen)**" if k == res["k"] else ""
        out.append(f"| {k}{mark} | {size} | {err:.1e} |")
    fe_check = " / ".join(f"{c:g}" for c in res["check"])
    out += ["", f"(6) Finite-element mesh (rectangles along x across, two triangles each): the one with fewest "
                f"unknowns within {args.tolerance:g} of the {args.fe_reference[0]} x {args.fe_reference[1]} mesh "
                f"({res['fe_reference_size']} unknowns) at {fe_check} m/s:", "",
            "| mesh | unknowns | error against the finer mesh |", "|---|---:|---|"]
    for mesh, size, errors in res["mesh_rows"]:
        mark = " **(chosen)**" if tuple(mesh) == tuple(res["fe_mesh"]) else ""
        out.append(f"| {mesh[0]} x {mesh[1]}{mark} | {size} | {fmt_errors(errors)} |")
    out += ["", "Checks:", "",
            f"- Fast Hermitian speed path: full sweep {res['paths_full']['fast']} of {n} points, reduced sweep "
            f"{res['paths_reduced']['fast']} of {n} (other routes: {res['paths_full']['other']} and "
            f"{res['paths_reduced']['other']}).",
            f"- Each point asks LAPACK for {res['subset']} eigenpairs (`subset_by_index`, driver `evr`) of a "
            f"{res['hermitian_size']} x {res['hermitian_size']} Hermitian matrix (full model: "
            f"{2 * res['size']} x {2 * res['size']}).",
            f"- Reduced sweep (4) against the full sweep (3), all {n} points: {res['reduced_vs_full']:.1e}; "
            f"with {args.workers} workers identical to one worker: {res['parallel_identical']}.",
            f"- Reduced sweep (4) against the fine Ritz model at {res['final_speeds']} m/s: "
            f"{res['reduced_vs_fine']:.1e} (target {args.tolerance:g}); the FE reference mesh against the fine "
            f"Ritz model: {res['fe_reference_vs_fine']:.1e}.",
            f"- FE sweep (6) against the reduced Ritz sweep (4), all {n} points: {res['fe_vs_reduced']:.1e}; "
            f"against the fine Ritz model at {res['final_speeds']} m/s: {res['fe_vs_fine']:.1e}.",
            "", "Machine:", ""]
    out += [f"- {k}: {v}" for k, v in info.items()]
    out.append("")
    return "\n".join(out)


def write(path, text):
    """Replace this script's section of ``path`` (or append it), keeping the others."""
    from bench_speed_sweep import INTRO

    try:
        with open(path) as fh:
            old = fh.read()
    except FileNotFoundError:
        old = INTRO
    lines = old.splitlines()
    start = next((i for i, line in enumerate(lines) if line.strip() == HEADING), None)
    if start is None:
        body = old.rstrip("\n") + "\n\n" + text
    else:
        end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
        before = "\n".join(lines[:start]).rstrip("\n")
        after = "\n".join(lines[end:]).strip("\n")
        body = (before + "\n\n" if before else "") + text + ("\n\n" + after if after else "")
    with open(path, "w") as fh:
        fh.write(body.rstrip("\n") + "\n")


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
    k, res["count_rows"] = choose_count(model, samples, speeds, full, 0.1 * args.tolerance, args.count)
    res["k"], res["samples"] = k, samples
    r = model.reduced(samples, k)
    res["reduced_size"] = r.size
    log(f"reduced basis: {k} modes per sample, r = {r.size}")
    reduced, calls = record_eigh(lambda: r.sweep("speed", speeds, COUNT, progress=False)["frequency"].values)
    if not calls:
        raise RuntimeError("the reduced sweep made no scipy.linalg.eigh call to record")
    parallel = r.sweep("speed", speeds, COUNT, progress=False, workers=args.workers)["frequency"].values
    res["parallel_identical"] = "yes" if np.array_equal(parallel, reduced) else (
        f"no (largest relative difference {worst(parallel, reduced):.1e})")
    res["floor_calls"] = len(calls)
    lo, hi = calls[0][2]["subset_by_index"]
    res["subset"], res["hermitian_size"] = hi - lo + 1, calls[0][0].shape[0]
    res["reduced_vs_full"] = worst(reduced, full)
    res["reduced_vs_fine"] = worst(reduced[final_idx], fine_final)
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
        "reduce": lambda: model.reduced(samples, k),
        "reduced": lambda: r.sweep("speed", speeds, COUNT, progress=False, workers=args.workers),
        "reduced1": lambda: r.sweep("speed", speeds, COUNT, progress=False),
        "floor": floor,
        "fe": lambda: fe_sweep(mesh, speeds),
        "fe_assembly": lambda: fe_assemble(mesh),
        "fe_solve": lambda: fe_solves(system, speeds),
    }
    log(f"timing, best of {args.repeat}")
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
