"""Controller synthesis on a 200-state plate plant (issue 4).

    python benchmarks/bench_control.py [--terms 20 5] [--repeat 3] [--no-hinf]
                                       [--hinfsyn-timeout 120] [--threads N]
                                       [--write benchmarks/RESULTS.md]

Steel plate 0.8 m x 0.25 m x 1.5 mm, tension 37.5 kN, 40 m/s, eta = 1, 1 %
modal damping, one force actuator and one position sensor at (0.3, 0) (on
the cutting edge), 20 x 5 Ritz terms: n = 100 coordinates, 200 states.
In one process and run it times, best of ``repeat``, interleaved:

(a) ``sawblade.loopshape(G, W1)`` on the plant ``G = plant(model)`` with
    ``W1 = k (s + a) / (s + b)``, ``k = 1 / |G(0)|``, ``a`` a fifth of the
    first natural frequency, ``b = a / 100`` (more gain at low frequency);
(b) ``sawblade.control.h2`` on the generalised plant
    ``generalized_plant(model)`` (SLICOT SB10HD on a conditioned realisation,
    with checks), and (b') ``control.h2syn`` on the same plant as it is;
(c) ``control.hinfsyn`` on the same generalised plant (same size), once, in a
    subprocess killed after ``--hinfsyn-timeout`` seconds (default 120): a
    call that has not returned by then is recorded as taking longer, a lower
    bound that still bounds the ratios;
(d) once (not best of): ``sawblade.control.hinf`` (bisection on
    gamma, every candidate verified), unless ``--no-hinf``.

Every controller is checked on the plant: the poles of its loop with ``G``
(and of the lower LFT with the generalised plant for (b)-(d)).
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import subprocess
import sys
import tempfile
import time
import traceback
import warnings

import results  # benchmarks/results.py: machine facts and RESULTS.md sections

HEADING = "## Controller synthesis on a 200-state plate plant (issue 4)"
INTRO = results.INTRO


def parse(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terms", type=int, nargs=2, default=(20, 5), metavar=("NX", "NY"),
                    help="Ritz terms along and across the band (default 20 5: 200 states)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs (default 3)")
    ap.add_argument("--no-hinf", action="store_true", help="skip (d), sawblade's verified H-infinity design")
    ap.add_argument("--no-hinfsyn", action="store_true", help="skip (c), control.hinfsyn (recorded as not run)")
    ap.add_argument("--hinfsyn-timeout", type=float, default=120.0, metavar="SECONDS",
                    help="kill (c) after this long and record it as a lower bound (default 120)")
    ap.add_argument("--child-hinfsyn", metavar="PATH", default=None, help=argparse.SUPPRESS)
    results.add_common_arguments(ap)
    return ap.parse_args(argv)


ARGS = parse() if __name__ == "__main__" else None
if ARGS is not None:
    results.set_threads(ARGS.threads)

import numpy as np  # noqa: E402
import scipy  # noqa: E402

import control as ct  # noqa: E402

import sawblade as sb  # noqa: E402
from sawblade import control as syn, lti  # noqa: E402
from sawblade.plant import generalized_plant, plant  # noqa: E402


def build(terms):
    blade = sb.Blade("plate", 0.8, 0.25, 1.5e-3)
    return sb.PlateSystem(blade, sb.Operation(tension=37.5e3, speed=40.0, eta=1.0),
                          actuators=[sb.Actuator((0.3, 0.0))], sensors=[sb.Sensor((0.3, 0.0))],
                          discretisation=sb.Discretisation(terms=tuple(terms)), damping=sb.Damping(modal=0.01))


def weight(G):
    poles = np.linalg.eigvals(np.asarray(G.A))
    w1 = float(np.min(np.abs(poles[np.abs(poles.imag) > 0])))
    k = 1.0 / abs(complex(G(0)))
    a = w1 / 5.0
    b = a / 100.0
    return ct.tf([k, k * a], [1.0, b]), dict(k=k, a=a, b=b, w1=w1)


def crossover(L, w1):
    """First frequency where |L(jw)| falls through 1, on a fine grid (nan if none)."""
    w = np.geomspace(w1 / 100.0, w1 * 100.0, 4001)
    mag = np.abs(np.asarray(L(1j * w)).ravel())
    down = np.flatnonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))
    return float(w[down[0]]) if down.size else math.nan


def best_of(repeat, jobs):
    """Run each job ``repeat`` times, interleaved; least time and last outcome of each."""
    best = {name: math.inf for name in jobs}
    out = {}
    for _ in range(repeat):
        for name, job in jobs.items():
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    value = job()
                out[name] = ("ok", value, [str(w.message) for w in caught])
            except Exception as exc:  # noqa: BLE001 - reported in the table
                out[name] = ("failed", f"{type(exc).__name__}: {str(exc).strip()}", traceback.format_exc())
                best[name] = min(best[name], time.perf_counter() - t0)
                continue
            best[name] = min(best[name], time.perf_counter() - t0)
    return best, out


def max_real(poles):
    poles = np.asarray(poles, dtype=complex)
    return float(np.max(poles.real)) if poles.size else -math.inf


def check(G, GP, K, sign):
    """(stable on G, largest Re of those poles, stable on GP or None, largest Re of those)."""
    p = lti.closed_loop_poles(G, K, sign=sign)
    cl = lti.lower_lft(GP, K, sign=sign)
    q = np.linalg.eigvals(np.asarray(cl.A))
    return lti.is_stable(p), max_real(p), lti.is_stable(q), max_real(q), K.nstates


class Timer:
    """Accumulates the time spent in a few named functions (wrapped in place)."""

    def __init__(self):
        self.spent = {}
        self.labels = []
        self.undo = []

    def wrap(self, owner, name, label):
        original = getattr(owner, name)
        self.labels.append(label)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.spent[label] = self.spent.get(label, 0.0) + time.perf_counter() - t0

        setattr(owner, name, timed)
        self.undo.append((owner, name, original))

    def restore(self):
        for owner, name, original in reversed(self.undo):
            setattr(owner, name, original)
        self.undo.clear()


def child_hinfsyn(args):
    """Subprocess body of (c): time one ``control.hinfsyn`` call, save the controller to ``args.child_hinfsyn``."""
    GP = generalized_plant(build(args.terms))
    t0 = time.perf_counter()
    K, _, gam, _ = ct.hinfsyn(GP.system, GP.measurements, GP.controls)
    elapsed = time.perf_counter() - t0
    np.savez(args.child_hinfsyn, A=np.asarray(K.A), B=np.asarray(K.B), C=np.asarray(K.C), D=np.asarray(K.D),
             gamma=float(gam), seconds=elapsed)
    return 0


def run_hinfsyn(args):
    """(c) in a subprocess: ``(status, value, more, seconds)`` with status ok, timeout or failed.

    The time is the one the child measured around the call (model set-up and
    imports excluded); on a timeout it is the limit, a lower bound.
    """
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "hinfsyn.npz")
        cmd = [sys.executable, os.path.abspath(__file__), "--child-hinfsyn", path,
               "--terms", *(str(t) for t in args.terms)]
        if args.threads is not None:
            cmd += ["--threads", str(args.threads)]
        try:
            proc = subprocess.run(cmd, timeout=args.hinfsyn_timeout, capture_output=True, text=True)
        except subprocess.TimeoutExpired:  # subprocess.run has killed the child
            return "timeout", f"killed after {args.hinfsyn_timeout:g} s", "", args.hinfsyn_timeout
        if proc.returncode != 0 or not os.path.exists(path):
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
            return "failed", f"exit status {proc.returncode}: {tail[0]}", proc.stderr, math.inf
        data = np.load(path)
        K = ct.ss(data["A"], data["B"], data["C"], data["D"])
        return "ok", (K, float(data["gamma"])), [], float(data["seconds"])


def loopshape_breakdown(G, W1):
    """One extra, untimed-in-the-table loop-shaping run with its parts timed."""
    import control.statesp

    import importlib

    from sawblade.lti import norms, riccati

    lsmod = importlib.import_module("sawblade.control.loopshape")

    timer = Timer()
    timer.wrap(lsmod, "modal_scaled", "realisation conditioning (modal form)")
    timer.wrap(lsmod, "ncf_riccati", "the two Riccati equations (one Hamiltonian eigendecomposition, checks)")
    timer.wrap(riccati, "stabilising_pair", "of which the eigendecomposition of the 402 x 402 Hamiltonian")
    timer.wrap(riccati, "refine_riccati", "of which the checks (and Newton steps where the residual > 1e-12)")
    timer.wrap(riccati, "solve_are", "of which Schur solvers (only for a refused candidate)")
    timer.wrap(lsmod, "_margin_and_poles", "margin b(Gs, K_inf) (sawblade.robust.stability_margin)")
    timer.wrap(norms, "_hinf_modal", "of which the modal route (sweep + certificate)")
    timer.wrap(norms, "imaginary_crossings", "of which Hamiltonian eigenvalue tests (804 x 804), all calls")
    timer.wrap(norms, "_hinf_schur", "of which the full route (only if the certificate fails)")
    timer.wrap(control.statesp, "ab13dd", "of which SLICOT AB13DD (control.linfnorm), all calls")
    try:
        t0 = time.perf_counter()
        sb.loopshape(G, W1)
        total = time.perf_counter() - t0
    finally:
        timer.restore()
    return total, {label: timer.spent.get(label) for label in timer.labels}


def machine():
    info = results.machine()
    import slycot

    info["versions"] = (f"numpy {np.__version__}, scipy {scipy.__version__}, control {ct.__version__}, "
                        f"slycot {getattr(slycot, '__version__', '?')}")
    threads = {var: os.environ[var] for var in results.THREAD_VARIABLES if var in os.environ}
    info["threads"] = ", ".join(f"{k}={v}" for k, v in threads.items()) or "no thread variables set (library default)"
    return info


def fmt_time(t):
    return "—" if not math.isfinite(t) else (f"{t:.3f}" if t >= 0.01 else f"{t:.4f}")


def main(args):
    command = "python " + " ".join([os.path.relpath(sys.argv[0])] + sys.argv[1:])
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    load_start = "%.2f %.2f %.2f" % os.getloadavg()
    model = build(args.terms)
    G = plant(model)
    GP = generalized_plant(model)
    W1, wp = weight(G)
    open_poles = np.linalg.eigvals(np.asarray(G.A))
    Gs = G * W1
    wc = crossover(Gs, wp["w1"])

    def job_loopshape():
        return sb.loopshape(G, W1)

    def job_h2():
        return syn.h2(GP)

    def job_h2syn():
        return ct.h2syn(GP.system, GP.measurements, GP.controls)

    jobs = {"loopshape": job_loopshape, "h2": job_h2, "h2syn": job_h2syn}
    t, out = best_of(args.repeat, jobs)
    if args.no_hinfsyn:
        t["hinfsyn"] = math.inf
        out["hinfsyn"] = ("failed", "not run (--no-hinfsyn)", "")
    else:
        status, value, more, seconds = run_hinfsyn(args)
        t["hinfsyn"] = seconds
        out["hinfsyn"] = (status, value, more)
    if not args.no_hinf:
        t1, o1 = best_of(1, {"hinf": lambda: syn.hinf(GP)})
        t.update(t1)
        out.update(o1)

    # checks
    rows = []
    notes = []

    def row(key, label, K_of, sign, extra=""):
        status, value, more = out[key]
        if status == "timeout":
            rows.append((label, f"> {t[key]:g}", f"**not finished** ({value})", "", "", extra))
            notes.append(f"- {label}: {value}; its time is a lower bound")
            return
        if status != "ok":
            rows.append((label, t[key], f"**failed** ({value})", "", "", extra))
            notes.append(f"- {label} failed: `{value}`")
            return
        K = K_of(value)
        sG, rG, sP, rP, order = check(G, GP, K, sign)
        verdict = ("yes" if sG and sP else "**no**") + f" (max Re: {rG:.3g} with G, {rP:.3g} with P)"
        rows.append((label, t[key], verdict, order, "", extra))
        for m in dict.fromkeys(more):
            notes.append(f"- {label} warned: {m}")

    ls = out["loopshape"]
    ls_extra = (f"gamma_min = {ls[1].gamma_min:.4g}, gamma = {ls[1].gamma:.4g}, b = {ls[1].margin:.4g}, "
                f"own check stable = {ls[1].stable}") if ls[0] == "ok" else ""
    row("loopshape", "(a) `sawblade.loopshape(G, W1)`", lambda r: r.K, -1, ls_extra)
    row("h2", "(b) `sawblade.control.h2(GP)`", lambda K: K, -1)
    row("h2syn", "(b') `control.h2syn(P, 1, 1)`", lambda K: K, +1)
    hs = out["hinfsyn"]
    row("hinfsyn", "(c) `control.hinfsyn(P, 1, 1)` (one run, subprocess)", lambda v: v[0], +1,
        f"gamma = {hs[1][1]:.4g}" if hs[0] == "ok" else "")
    if "hinf" in out:
        hh = out["hinf"]
        row("hinf", "(d) `sawblade.control.hinf(GP)` (one run)", lambda r: r.K, -1,
            (f"gamma_min = {hh[1].gamma_min:.4g}, gamma = {hh[1].gamma:.4g}, achieved {hh[1].achieved:.4g}, "
             f"SB10AD estimate {hh[1].gamma_reported:.4g}, {len(hh[1].attempts)} SB10AD designs")
            if hh[0] == "ok" else "")

    load_b = os.getloadavg()[0]
    total_b, parts = loopshape_breakdown(G, W1)

    ratios = []  # (what, value, "" or ">" / "<" for a bound from a timed-out hinfsyn)
    for num, den, what in (("hinfsyn", "loopshape", "(c)/(a) hinfsyn / loopshape"),
                           ("hinfsyn", "h2", "(c)/(b) hinfsyn / sawblade h2"),
                           ("hinfsyn", "h2syn", "(c)/(b') hinfsyn / control.h2syn"),
                           ("loopshape", "h2", "(a)/(b) loopshape / sawblade h2"),
                           ("hinf", "hinfsyn", "(d)/(c) sawblade hinf / hinfsyn")):
        if num in t and den in t and out[num][0] in ("ok", "timeout") and out[den][0] in ("ok", "timeout"):
            bound = {(True, False): "> ", (False, True): "< "}.get((out[num][0] == "timeout",
                                                                     out[den][0] == "timeout"), "")
            if out[num][0] == "timeout" and out[den][0] == "timeout":
                continue
            ratios.append((what, t[num] / t[den], bound))

    ls_ok = ls[0] == "ok"
    target_time = ls_ok and t["loopshape"] < 1.0
    target_ratio = ls_ok and hs[0] in ("ok", "timeout") and t["loopshape"] < t["hinfsyn"]

    lines = [HEADING, "", f"Run {now}:", "", "```", command, "```", "",
             f"Steel plate 0.8 m x 0.25 m x 1.5 mm, tension 37.5 kN, 40 m/s, eta = 1, 1 % modal damping, "
             f"{args.terms[0]} x {args.terms[1]} Ritz terms: plant `G = plant(model)` with {G.nstates} states, "
             f"one force actuator and one position sensor at (0.3, 0); open loop stable "
             f"(max Re of its poles {max_real(open_poles):.3g}), first mode {wp['w1']:.1f} rad/s, "
             f"|G(0)| = {1 / wp['k']:.3g} m/N. Generalised plant `generalized_plant(model)` (defaults: "
             f"disturbance at the actuator, deflection at the sensor as performance, control weight 1, "
             f"sensor noise 1e-3): {GP.system.nstates} states, w {GP.exogenous}, u {GP.controls}, "
             f"z {GP.performance}, y {GP.measurements}. Weight W1 = k (s + a)/(s + b) with k = 1/|G(0)| = "
             f"{wp['k']:.4g}, a = {wp['a']:.4g}, b = {wp['b']:.4g} rad/s; first crossover of |G W1| at "
             f"{wc:.1f} rad/s. Best of {args.repeat}, runs interleaved; (d) once.", "",
             "| design | time [s] | stabilises the plant (closed-loop poles) | controller states | notes |",
             "|---|---:|---|---:|---|"]
    for label, sec, verdict, order, _, extra in rows:
        lines.append(f"| {label} | {sec if isinstance(sec, str) else fmt_time(sec)} | {verdict} | {order} | {extra} |")
    lines += ["", "| ratio | value |", "|---|---:|"]
    lines += [f"| {what} | **{bound}{value:.2f}** |" if what.startswith("(c)/(a)") or what.startswith("(c)/(b) ")
              else f"| {what} | {bound}{value:.2f} |" for what, value, bound in ratios]
    lines += ["", f"Where (a)'s time goes (one more run, one-minute load average {load_b:.2f} as it started; the parts "
              "wrapped with timers; they nest, so they do not add up):", "", "| part | time [s] |", "|---|---:|", f"| whole `loopshape` | {total_b:.3f} |"]
    lines += [f"| {k} | {v:.3f} |" if v is not None else f"| {k} | not called |" for k, v in parts.items()]
    lines += ["", "Targets: loop shaping under 1 s: " + ("**met**" if target_time else "**not met**")
              + "; loop shaping faster than `hinfsyn`: " + ("**met**" if target_ratio else "**not met**") + ".", ""]
    lines += ["Notes:", "",
              "- Stability: the poles of the feedback loop of `G` with each controller "
              "(`synthesis.closed_loop_poles`, `u = -K y` for sawblade's controllers, `u = +K y` for "
              "python-control's) and of the lower LFT with the generalised plant P (`synthesis.lower_lft`); "
              "stable means every pole has Re < -1e-9 |pole|.",
              "- (a) includes the design's own checks: the Riccati residuals, definiteness and closed-loop "
              "stability, and the margin b(Gs, K_inf) recomputed from the 402-state closed loop by "
              "`sawblade.robust.stability_margin` (a modal frequency sweep, its peak re-evaluated by an LU "
              "solve and certified by one eigenvalue problem of the 804 x 804 Hamiltonian at (1 + 2e-8) times "
              "it), checked against 1/gamma and 1/gamma_min, and the poles of the loop of G with K; (b) includes "
              "the PBH tests and the modal conditioning; (b') and (c) are SLICOT alone on the plant as it is.",
              f"- (c) runs once in a subprocess (timed inside it, around the call) and is killed after "
              f"{args.hinfsyn_timeout:g} s; a ratio with `>` is a lower bound from that limit."]
    lines += notes
    lines += ["", "Machine:", ""]
    info = machine()
    info["load average (1, 5, 15 min) at the start"] = load_start
    lines += [f"- {k}: {v}" for k, v in info.items()]
    lines.append("")
    text = "\n".join(lines)
    print(text)
    for key, (status, value, more) in out.items():
        if status == "failed" and more:
            print(f"\n{key} traceback:\n{more}", file=sys.stderr)
    if args.write:
        write(args.write, text)
        print(f"written to {args.write}", file=sys.stderr)
    return 0


def write(path, text):
    """Replace this script's section of ``path`` (or append it), keeping the others."""
    results.write_section(path, HEADING, text)


if __name__ == "__main__":
    sys.exit(child_hinfsyn(ARGS) if ARGS.child_hinfsyn else main(ARGS))
