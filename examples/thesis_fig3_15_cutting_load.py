"""Root loci of the moving wide blade against the cutting load on part of its cutting edge (thesis chapter 3).

The file keeps its old name; the thesis's own figure 3.15 is the effect of a distributed cutting-edge
stiffness on the frequencies. The cutting (follower) load's effect is the thesis's figure 3.9 (imaginary
parts of the eigenvalues against a full-span cutting load) and, as root loci, figure 5.37 (a full-length
follower load from 0 to 50 kN/m); here the load acts on part of the span.

Physics. While the blade cuts, the timber pushes back on the teeth along the
part of the cutting edge that is in the cut, ``x1 <= x <= x2`` at ``y = 0``,
with ``k_f`` newtons per metre of edge acting against the band's travel. It
is a follower load and it has two parts:

* lateral, ``-k_f w_x`` along the edge: a circulatory (non-symmetric)
  stiffness. On a stationary blade it needs two modes to meet before it can
  cause flutter. On the moving blade the modes are complex (travelling
  waves) and the circulatory term moves each eigenvalue off the imaginary
  axis already at first order in ``k_f``: depending on whether a mode's wave
  runs with or against the load along the cut, it is damped or excited. Some
  modes are excited, so without damping the moving blade flutters under ANY
  lateral cutting load; a little damping turns this into a finite threshold.
* in-line, the plane-stress field of the tangential traction
  (sawblade.stress.cutting_tangential): downstream of the cut the band
  carries the extra force ``k_f (x2 - x1)``, concentrated at the cutting edge,
  with the back edge in compression. The stiffness stays symmetric (the
  system stays gyroscopic conservative) until the back of the blade
  buckles: divergence, at a load that does not depend on damping.

What is computed. The first instability (``sb.instability_onset`` over the
load magnitude, all modes examined) for each part alone and for both, with
two discretisations to show convergence; what the fastest-growing mode does
just past the onset (divergence or flutter) and its frequency; for the
in-line part, the buckling load found directly as the smallest load that
makes the stiffness singular; for the lateral part, the first-order growth
``d sigma / d k_f`` of the most excited mode of the undamped blade. Root loci
(eigenvalues in the complex plane as the load grows to 1.25 times the onset),
frequencies and growth rates against the load.

Figures (``main(out_dir)``): ``fig3_15_cutting_load.png``: one column per
case (lateral, in-line, both); rows: root loci (Re against Im), frequency
and growth rate against k_f.

What to look for. The frequencies hardly move under the lateral part: its
eigenvalues travel sideways in the complex plane, linearly in k_f, rather
than meeting. Lateral part alone: the ninth mode (about 284 Hz, growth
rate -8.4 1/s at zero load from the 0.5 % damping) is excited fastest and
crosses into flutter at about 20.3 kN/m (6.5 kN over the 0.32 m cut); on
the undamped blade it grows at about 1.2e-4 1/s per N/m from zero load
(unstable already at 1 % of the damped onset). In-line part
alone: every frequency falls and the first reaches zero (divergence) at about
117 kN/m, the same number from the eigenvalues and from the singular
stiffness. Both together: the fourth mode (about 149 Hz) flutters at about
9.5 kN/m, less than half the lateral part's threshold: with the in-line
field the lateral part feeds that mode about twice as fast. The two
discretisations agree to about 3e-5.

Pitfall (why the cut is centred). With the cut at x = 0.3..0.7 m of the
0.8 m span the downstream element of the polynomial basis (0.7..0.8 m) gets
only a cubic until 28 terms along the band: 16, 20 and 24 terms then agree
with each other to 1e-5 on the in-line buckling load but are all 4e-3 too
high (sines and 28+ polynomial terms give 99.5 kN/m, not 99.9 kN/m). Check
``model.basis_x.degrees`` when an element is short.

Steel blade between guides 0.8 m apart, 250 mm x 1.5 mm, R0 = 37.5 kN,
roll tensioned to 20 kN/m, 45 m/s, hanging counterweight (eta = 1, xi = 0:
the upstream tension does not change with the cutting load), modal damping
ratio 0.5 % on every stationary mode (air and guides; an assumption: the
lateral-load threshold scales with it), cut over x = 0.3 l .. 0.7 l.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.linalg

import sawblade as sb
from sawblade.plate import PlateSystem

BLADE = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
OPERATION = sb.Operation(tension=37.5e3, speed=45.0, eta=1.0, xi=0.0)
STRESS = sb.Stress(tensioning=20e3)
DAMPING = sb.Damping(modal=0.005)
REGION = (0.3 * BLADE.span, 0.7 * BLADE.span)
KEY = "load.0.value"
CASES = {"lateral": 3e4, "inline": 1.5e5, "both": 1.5e4}   # component: highest k_f searched [N/m]
TERMS = ((20, 10), (24, 12))
TRACKED = 12


def model(components, terms=TERMS[0], damping=DAMPING):
    """The moving blade with a cutting load of (initially) zero on the cutting edge over :data:`REGION`."""
    load = sb.Load("follower", 0.0, region=REGION, edge="cutting", components=components, name="cutting")
    return PlateSystem(BLADE, OPERATION, loads=[load], discretisation=sb.Discretisation("polynomial", terms),
                       stress=STRESS, damping=damping)


def instability_kind(m, onset, step=1e-6):
    """What the fastest-growing mode does a relative ``step`` past the onset, and its frequency [Hz].

    Judged from the eigenvalue itself: "divergence" if it is real, else
    "flutter". (At a divergence onset the stiffness is singular to rounding
    and the other modes' eigenvalues carry rounding noise in their real parts,
    which a fixed tolerance can take for flutter.)
    """
    lam = m.modes(None, **{KEY: onset * (1.0 + step)}).eigenvalues
    fastest = lam[np.argmax(lam.real)]
    return ("divergence" if fastest.imag == 0.0 else "flutter"), float(fastest.imag / (2 * np.pi))


def singular_stiffness_load(m):
    """The smallest k_f > 0 at which ``K = K_0 + k_f K_1`` turns singular [N/m] (in-line part: symmetric K)."""
    k0 = m.at(**{KEY: 0.0}).stiffness
    k1 = m.at(**{KEY: 1.0}).stiffness - k0
    nu = scipy.linalg.eigvalsh(-0.5 * (k1 + k1.T), 0.5 * (k0 + k0.T))
    return float(1.0 / nu.max())


def first_order_growth(m, count=20, step=1.0):
    """Largest ``d sigma / d k_f`` [1/s per N/m] of the lowest ``count`` modes at zero load (undamped model).

    Returns the rate, that mode's frequency [Hz] and its number.
    """
    rest = m.modes(None, method="general", **{KEY: 0.0}).eigenvalues
    loaded = m.modes(None, method="general", **{KEY: step}).eigenvalues
    rest = rest[rest.imag > 0][:count]
    nearest = loaded[np.argmin(np.abs(loaded[None, :] - rest[:, None]), axis=1)]
    slope = (nearest.real - rest.real) / step
    k = int(np.argmax(slope))
    return float(slope[k]), float(rest[k].imag / (2 * np.pi)), k + 1


def main(out_dir=None, points=41, terms=TERMS, samples=9, rtol=1e-7):
    """First instability under the cutting load for each of its parts, converged in the terms.

    Parameters
    ----------
    out_dir : path, optional
        Where to write the figure (none if omitted).
    points : int
        Load values of each root-locus sweep (figure only).
    terms : sequence of (int, int)
        Discretisations compared; the first is the reference.
    samples : int
        Grid points that bracket the first instability before bisection.
    rtol : float
        Relative width of the final bisection bracket.

    Returns
    -------
    dict
        Per case (``lateral``, ``inline``, ``both``): ``onset_N_m`` (first
        discretisation), ``onset_by_terms`` (``"nx x ny"``: onset),
        ``onset_convergence`` (largest relative difference to the first),
        ``kind`` and ``frequency_hz`` (fastest mode just past the onset),
        ``kind_reported`` (``instability_onset``'s own verdict),
        ``total_load_N`` (onset times the cut length). ``inline`` also has
        ``singular_stiffness_N_m``; ``lateral`` has ``undamped_growth_per_N_m``,
        ``undamped_mode`` and ``undamped_mode_hz`` (the most excited of the
        lowest 20 modes of the undamped blade at zero load) and ``undamped_unstable_at_1_percent``.
    """
    result, sweeps = {}, {}
    length = REGION[1] - REGION[0]
    for components, highest in CASES.items():
        onsets, kinds = {}, {}
        for nx_ny in terms:
            m = model(components, nx_ny)
            onset, reported = sb.instability_onset(m, KEY, 0.0, highest, samples=samples, rtol=rtol)
            if onset is None:
                raise RuntimeError(f"{components}: stable up to {highest:g} N/m")
            onsets[nx_ny], kinds[nx_ny] = onset, reported
        reference = model(components, terms[0])
        onset = onsets[terms[0]]
        kind, frequency = instability_kind(reference, onset)
        entry = {
            "onset_N_m": onset,
            "onset_by_terms": {f"{a} x {b}": v for (a, b), v in onsets.items()},
            "onset_convergence": max(abs(v - onset) / onset for v in onsets.values()),
            "kind": kind,
            "kind_reported": kinds[terms[0]],
            "frequency_hz": frequency,
            "total_load_N": onset * length,
        }
        if components == "inline":
            entry["singular_stiffness_N_m"] = singular_stiffness_load(reference)
        if components == "lateral":
            bare = model(components, terms[0], damping=sb.Damping())
            slope, hz, index = first_order_growth(bare)
            entry["undamped_growth_per_N_m"] = slope
            entry["undamped_mode"] = index
            entry["undamped_mode_hz"] = hz
            entry["undamped_unstable_at_1_percent"] = not bare.modes(None, **{KEY: 0.01 * onset}).stable
        result[components] = entry
        if out_dir is not None:
            loads = np.linspace(0.0, 1.25 * onset, points)
            sweeps[components] = reference.sweep(KEY, loads, TRACKED)
    if out_dir is not None:
        _plot(Path(out_dir), sweeps, result)
    return result


def _plot(out, sweeps, result):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    titles = {"lateral": "lateral part", "inline": "in-line part (stress field)", "both": "full cutting load"}
    fig, axes = plt.subplots(3, len(sweeps), figsize=(4.6 * len(sweeps), 10), squeeze=False,
                             gridspec_kw={"height_ratios": [1.4, 1.4, 1]})
    for col, (components, ds) in enumerate(sweeps.items()):
        kf = ds[KEY].values / 1e3
        entry = result[components]
        locus, freq, grow = axes[:, col]
        for k in range(ds.sizes["mode"]):
            sigma, omega = ds["growth_rate"].values[:, k], ds["frequency"].values[:, k]
            locus.plot(sigma, omega / (2 * np.pi), ".-", color=f"C{k % 10}", ms=2.5, lw=0.7)
            freq.plot(kf, omega / (2 * np.pi), color=f"C{k % 10}", lw=1.2)
            grow.plot(kf, sigma, color=f"C{k % 10}", lw=1.0)
        locus.axvline(0.0, color="k", lw=0.6)
        locus.set_xlabel("Re(lambda) [1/s]")
        locus.set_ylabel("Im(lambda) / 2 pi [Hz]")
        locus.set_title(f"{titles[components]}: {entry['kind']} at {entry['onset_N_m'] / 1e3:.2f} kN/m\n"
                        f"({entry['frequency_hz']:.1f} Hz)", fontsize="medium")
        for ax in (freq, grow):
            ax.axvline(entry["onset_N_m"] / 1e3, color="grey", ls=":", lw=0.9)
            ax.set_xlabel("cutting load k_f [kN/m]")
        grow.axhline(0.0, color="k", lw=0.6)
        freq.set_ylabel("frequency [Hz]")
        grow.set_ylabel("growth rate [1/s]")
        for ax in (locus, freq, grow):
            ax.grid(True, alpha=0.3)
    fig.suptitle(f"Cutting load on x = {REGION[0]:.2f}..{REGION[1]:.2f} m of the cutting edge, "
                 f"{OPERATION.speed:g} m/s, modal damping {100 * DAMPING.modal:g} %", fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig3_15_cutting_load.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
