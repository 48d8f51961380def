"""Cutting-load limits, root loci, H2 norms and energy of the wide blade under feedback (thesis figs 5.37-5.52).

Physics. While the wide blade cuts, the timber pushes on the teeth along
the part of the cutting edge in the cut: a follower load whose lateral
part is circulatory and whose in-line part is a plane-stress field
(examples/thesis_fig3_15_cutting_load.py). With a little damping the blade
stands a finite cutting load before one of its modes flutters. Feedback
from an electromagnet and a collocated position sensor can add damping to
that mode, and so raise the largest stable cutting load, if it acts where
the mode moves and has loop gain at its frequency.

Two blades (both at 45 m/s, 37.5 kN, roll tensioned to 20 kN/m, 1 % modal
damping):

* ``single``: examples/wide_blade_cutting_control.toml, the 0.8 m span
  between guides with the cut over its middle 40 % and a transducer pair near
  the cutting edge at x = 0.3 m; its own loop-shaping controller (constant
  weight 10, designed at the cutting load of 10 kN/m), the PI-like
  loop-shaping design of examples/wide_blade_control.toml (designed without
  the cut) and rate feedback.
* ``three_span``: examples/wide_blade_three_span_control.toml, 2 m from
  wheel to wheel with the cutting span between guides at 0.6 and 1.4 m and
  the transducers on the two NON-cutting spans; its own 2 x 2 loop-shaping
  controller and rate feedback.

What is computed. For each blade and controller: that the design
stabilises the loop at its design point (closed-loop spectral abscissa,
``b(P, K)``); the largest stable cutting load (``sawblade.closedloop.limits.
stability_limit``: a scan that brackets the first crossing, then
bisection), what goes unstable there and at what frequency; root loci
against the cutting load, open loop and under the study's controller; H2
norms of the deflection at the middle of the cut per unit disturbance force
there, against the cutting load and against the tension, open loop and
closed; the blade's mean vibration energy under a white disturbance force
there (half the squared H2 norm of the energy output of
``generalized_plant(energy=True)``), with and without control.

Runtime: about 30 s of CPU (58 s on a busy two-core machine); ``quick=True``
(the studies' own controllers, 3 points per curve) about a third.

Figures (``main(out_dir)``): ``fig5_cutting_limits.png``: one row per
blade: root loci (open grey, closed coloured), largest stable cutting load
per loop, H2 norm against the cutting load, H2 norm against the tension.

What to look for (the studies' own terms: 12 x 8 on the single span, 44 x 7
on three spans). Single span: the open loop flutters at 15.5 kN/m (the
150 Hz mode, fourth). The study's controller (b(P, K) = 0.15) raises the
limit to 38.1 kN/m (2.5 times), rate feedback (0.01 A s/V, roll-off
4000 rad/s) to 43.2 kN/m (2.8 times) but with b(P, K) = 0.025 only: the
limits of the study's report (38.13 and 43.17 kN/m; both build the same
model). The PI-like design of wide_blade_control.toml, made without the
cut, LOWERS the limit to 13.2 kN/m (0.85 times) and raises the vibration
energy at the design load by 8 %: a controller designed for the idling
blade can make cutting worse. At zero load the study's controller cuts the
H2 norm at the cut by 40 %, but the blade's energy at the design load only
by 9 % (the energy spreads over modes the controller does not reach).

How converged the single span's limits are: the open loop's is (15.50 to
15.51 kN/m with 16 x 8, 20 x 8, 24 x 8, 16 x 10 and 24 x 10 terms, 0.07 %
below 12 x 8), the closed loops' are not: 37.64 to 37.68 kN/m for the
study's controller (also 32 x 8) and 41.23 to 41.40 kN/m for rate feedback,
so 12 x 8 terms put them 1.3 % and 4.5 % high. Rate feedback, with loop
gain up to its 4000 rad/s roll-off, leans most on the modes above the
255 Hz up to which 12 x 8 terms converge. The 37.9 and 42.1 kN/m this
docstring gave before were the same 12 x 8 terms on the basis before
transducer and disturbance points became element ends (commit 8989db4:
x = 0.3 and 0.4 m now end elements, which moves the 12 terms along x), not
a difference between this script and the study; tests/test_limits.py holds
the two at 38.13 kN/m. Three spans: the
open loop flutters at 26.9 kN/m (a 158 Hz cutting-span mode, 44 x 7 terms); neither
controller acting through the non-cutting spans moves that limit by more
than 0.5 % (the loop-shaping design leaves it at 26.94 kN/m, rate feedback
raises it by 0.44 %, to 27.06 kN/m; optimised for the largest load, rate
feedback reaches 27.22 kN/m, examples/wide_blade_largest_cutting_load.py):
the guides pin the blade across its width, so the
cutting span's modes hardly show in the outer spans. The H2 norm at the cut
falls by under 3 %, the energy by 1 %. Worse, the 2 x 2 loop-shaping design
destabilises a 92.3 Hz outer-span mode for tensions from 33.2 to about
34.4 kN (below the 37.5 kN it was designed at) and restabilises it above:
``tension_limits`` finds the first loss, the H2 curve against tension shows
the window (inf).

Pitfalls. Across the width, 5 terms put the single span's limit 6 % low;
for the three-span blade with 6 terms the limit is 30 % low, and with the
cut over 0.7..1.3 m (as in wide_blade_three_span.toml) or with the feed
load, the first modes to flutter are 600-1500 Hz modes that no affordable
model resolves. A larger weight (20 instead of 10) gives a loop that is
stable at the design load but unstable without the cut: the scan reports it
as ``unstable at lower``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.closedloop import limits
from sawblade.studies import design

EXAMPLES = Path(__file__).resolve().parent
KEY = "load.0.value"
BLADES = {
    "single": {
        "study": "wide_blade_cutting_control.toml",
        "upper": 80e3,                                   # highest cutting load searched [N/m]
        "tensions": (25e3, 50e3),                        # H2 against tension [N]
        "controllers": {
            "PI-like loop shaping, no cut": ({"kind": "hinf_loopshaping", "W1": {"num": [0.03, 3.0], "den": [1.0, 1.0]},
                                              "factor": 1.1, "modes": 6}, 0.0),
            "rate feedback": ({"kind": "rate", "gain": 0.01, "rolloff": 4000.0}, None),
        },
    },
    "three_span": {
        "study": "wide_blade_three_span_control.toml",
        "upper": 60e3,
        "tensions": (25e3, 50e3),
        "controllers": {
            "rate feedback": ({"kind": "rate", "gain": 0.01, "rolloff": 4000.0}, None),
        },
    },
}
STUDY_CONTROLLER = "study"


def designs(study, blade, quick=False):
    """The study's controller and the others of :data:`BLADES`, each with its design point.

    Returns
    -------
    dict
        Name: ``(Design, cutting load designed at [N/m])``. The extra
        controllers are left out when ``quick``.
    """
    out = {}
    todo = {STUDY_CONTROLLER: (study.controller, None)}
    if not quick:
        todo.update(BLADES[blade]["controllers"])
    for name, (table, load) in todo.items():
        edited = dataclasses.replace(study, controller=table)
        if load is not None:
            edited = edited.replace(KEY, load)
        result = design(edited)
        out[name] = (result, float(edited.value(KEY)))
    return out


def blade_results(blade, quick=False, points=None):
    """Limits, root loci and H2 norms of one blade (see the module docstring).

    Parameters
    ----------
    blade : {"single", "three_span"}
    quick : bool
        The study's controller only, coarser scans and fewer points.
    points : int, optional
        Points of each H2 curve and root locus (default 7, quick 3).

    Returns
    -------
    dict
        See :func:`main`.
    """
    spec = BLADES[blade]
    study = sb.load_study(EXAMPLES / spec["study"])
    model = study.model()
    points = points or (3 if quick else 7)
    samples, tolerance = (11, 1e-4) if quick else (21, 1e-6)
    at = [d.at for d in study.disturbances]
    cut = [tuple(at[0])]                                  # the deflection at the middle of the cut
    loops = {"open loop": None}
    report = {"model_size": model.size, "design_load_N_m": float(study.value(KEY)), "controllers": {}}
    for name, (result, load) in designs(study, blade, quick).items():
        loops[name] = result.controller
        abscissa = limits.closed_loop_abscissa(model, result.controller, KEY, load)
        report["controllers"][name] = {
            "kind": result.kind, "order": result.order, "designed_at_N_m": load, "stable_at_design": result.stable,
            "abscissa_at_design": abscissa, "stability_margin": result.stability_margin}
    # largest stable cutting load, per loop
    found = {}
    for name, K in loops.items():
        found[name] = limits.stability_limit(model, KEY, K, upper=spec["upper"], samples=samples, tolerance=tolerance)
    report["limits"] = {name: r.summary() for name, r in found.items()}
    open_limit = found["open loop"].limit
    report["limit_ratio"] = {name: r.limit / open_limit for name, r in found.items()}
    # root loci: open loop and the study's controller, to 1.25 times the larger limit
    top = 1.25 * max(r.limit for r in found.values() if math.isfinite(r.limit))
    loads = np.linspace(0.0, min(top, spec["upper"]), 2 * points + 1)
    # closed loop: the controller's own poles are among the smallest too, so track more
    loci = {name: limits.root_locus(model, KEY, loads, loops[name],
                                    count=10 + (0 if loops[name] is None else report["controllers"][name]["order"]))
            for name in ("open loop", STUDY_CONTROLLER)}
    if not quick:
        # a loop may lose stability in a window of tension and regain it: the first loss from the lowest tension
        report["tension_limits"] = {
            name: limits.stability_limit(model, "tension", loops[name], lower=spec["tensions"][0],
                                         upper=spec["tensions"][1], samples=26, tolerance=1e-4).summary()
            for name in ("open loop", STUDY_CONTROLLER)}
    # H2 norms against the cutting load and the tension; energy at the design point
    load_grid = np.linspace(0.0, min(top, spec["upper"]), points)
    tension_grid = np.linspace(*spec["tensions"], points)
    curves = {}
    for name, K in loops.items():
        by_load = limits.h2_curves(model, KEY, load_grid, K, disturbances=at, performance=cut)
        by_tension = limits.h2_curves(model, "tension", tension_grid, K, disturbances=at, performance=cut)
        curves[name] = (by_load, by_tension)
    design_load = float(study.value(KEY))
    energy = {name: float(limits.h2_curves(model, KEY, [design_load], K, disturbances=at,
                                           performance=cut)["mean_energy"].values[0, 0])
              for name, K in loops.items()}
    report["h2_against_load"] = {"values": load_grid.tolist(),
                                 **{name: c[0]["h2_deflection"].values[:, 0].tolist() for name, c in curves.items()}}
    report["h2_against_tension"] = {"values": tension_grid.tolist(),
                                    **{name: c[1]["h2_deflection"].values[:, 0].tolist() for name, c in curves.items()}}
    report["mean_energy_at_design"] = energy
    report["energy_ratio"] = {name: e / energy["open loop"] for name, e in energy.items()}
    report["_plot"] = (found, loci, curves)
    return report


def main(out_dir=None, quick=False, blades=tuple(BLADES), points=None):
    """Run the study for each blade; optionally write the figure.

    Parameters
    ----------
    out_dir : path, optional
        Where to write ``fig5_cutting_limits.png`` (none if omitted).
    quick : bool
        The studies' own controllers only, coarse scans, 3 points per curve
        (for tests).
    blades : sequence of str
        Keys of :data:`BLADES`.
    points : int, optional
        Points per H2 curve (root loci: twice as many plus one).

    Returns
    -------
    dict
        Per blade: ``model_size``; ``design_load_N_m``; ``controllers`` (per
        name: ``kind``, ``order``, ``designed_at_N_m``, ``stable_at_design``,
        ``abscissa_at_design`` [1/s], ``stability_margin``); ``limits`` (per
        loop, :meth:`sawblade.closedloop.limits.StabilityLimit.summary`: ``limit`` [N/m],
        ``kind``, ``frequency_hz``...); ``limit_ratio`` (to the open loop);
        ``h2_against_load`` and ``h2_against_tension`` (``values`` and per loop
        the H2 norm [m / (N s^1/2)] from the disturbance to the deflection at
        the middle of the cut; inf where unstable); ``mean_energy_at_design``
        [J / (N^2 s)] and ``energy_ratio`` (to the open loop);
        ``tension_limits`` (not when ``quick``: the open loop's and the
        study controller's first loss of stability as the tension rises over
        the tension range, as ``limits``); ``seconds``.
    """
    out = {}
    for blade in blades:
        start = time.perf_counter()
        out[blade] = blade_results(blade, quick=quick, points=points)
        out[blade]["seconds"] = time.perf_counter() - start
    if out_dir is not None:
        _plot(Path(out_dir), out)
    for entry in out.values():
        entry.pop("_plot", None)
    return out


def _plot(out, results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(results), 4, figsize=(19, 4.4 * len(results)), squeeze=False)
    for row, (blade, entry) in zip(axes, results.items()):
        found, loci, curves = entry["_plot"]
        locus, bars, by_load, by_tension = row
        for name, ds in loci.items():
            closed = name != "open loop"
            for k in range(ds.sizes["mode"]):
                locus.plot(ds["growth_rate"].values[:, k], ds["frequency_hz"].values[:, k], ".-" if closed else "-",
                           color=f"C{k % 10}" if closed else "0.6", ms=2.5, lw=0.8 if closed else 1.5,
                           label=(name if k == 0 else None))
        locus.axvline(0.0, color="k", lw=0.6)
        locus.set_ylim(0.0, 320.0)
        locus.set_xlabel("Re(lambda) [1/s]")
        locus.set_ylabel("Im(lambda) / 2 pi [Hz]")
        locus.set_title(f"{blade}: root loci, cutting load 0..{ds[KEY].values[-1] / 1e3:.0f} kN/m", fontsize="medium")
        locus.legend(fontsize="small")
        names = list(found)
        values = [found[n].limit / 1e3 for n in names]
        bars.barh(range(len(names)), [v if math.isfinite(v) else 0.0 for v in values], color="C0")
        bars.set_yticks(range(len(names)), names, fontsize="small")
        for i, n in enumerate(names):
            r = found[n]
            text = "stable" if not math.isfinite(r.limit) else f"{r.limit / 1e3:.1f} kN/m, {r.frequency_hz:.0f} Hz"
            bars.text(0.0, i, " " + text, va="center", fontsize="small", color="k",
                      bbox={"facecolor": "w", "alpha": 0.7, "lw": 0})
        bars.set_xlabel("largest stable cutting load [kN/m]")
        for ax, key, index in ((by_load, KEY, 0), (by_tension, "tension", 1)):
            for k, (name, pair) in enumerate(curves.items()):
                ds = pair[index]
                h2 = ds["h2_deflection"].values[:, 0]
                ax.semilogy(ds[key].values / 1e3, np.where(np.isfinite(h2), h2, np.nan), "o-", color=f"C{k}",
                            label=name)
            ax.set_ylabel("H2 norm, force to deflection [m/(N s^0.5)]")
            ax.legend(fontsize="small")
        by_load.set_xlabel("cutting load [kN/m]")
        by_tension.set_xlabel("tension R0 [kN]")
        by_tension.set_title(f"at the design cutting load {entry['design_load_N_m'] / 1e3:g} kN/m", fontsize="medium")
        for ax in row:
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    plots.save(fig, out / "fig5_cutting_limits.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
