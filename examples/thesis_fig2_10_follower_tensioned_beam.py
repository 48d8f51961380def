"""A tensioned beam under a distributed follower load: lateral, in-line and both (thesis figure 2.10).

Physics. A stationary pinned-pinned beam strained to R0 = 150 N carries a
follower (cutting/friction) load of k_f [N/m] along its whole span. Its two
components act differently:

* lateral, -k_f w_x: a circulatory (non-symmetric) stiffness that stiffens
  mode 1 and softens mode 2 until they coalesce in flutter;
* in-line: the load accumulates along the span, R(x) = R0 - xi k_f l + k_f x.
  With xi = 1 (fixed wheels; thesis table 2.1) the drive end keeps
  R(l) = R0 and the upstream tension falls to R0 - k_f l: the band loses
  stiffness (destiffening), the frequencies drop and the first mode
  eventually diverges (buckles) once the upstream part is compressed enough
  to overcome the bending stiffness;
* both together: the destiffening dominates.

What is computed. The first four frequencies against k_f for each case with
12 sines and 12 polynomials (the thesis compared the two bases), and the
first instability (its k_f by bisection and its kind) with 20 and 30
polynomial terms.

What to look for. (a) lateral only: mode 1 rises steeply to meet mode 2
(which hardly moves), flutter at 2.56 kN/m; (b) in-line only: every frequency
falls, mode 1 reaches zero at 259 N/m (the upstream end then in 57 N of
compression); (c) both: divergence at 276 N/m, the lateral part delaying it a
little and causing no flutter first. The two bases agree to 7e-5 (in-line),
1e-5 (both) and 2e-3 (lateral): the loads are smooth along the span.

Steel band, span 0.8 m, 30 mm x 0.9 mm, R0 = 150 N (as in the thesis),
stationary, xi = 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sawblade as sb

BLADE = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3)
OPERATION = sb.Operation(tension=150.0, speed=0.0, xi=1.0)
KEY = "load.0.value"
CASES = {"lateral": 4000.0, "inline": 400.0, "both": 400.0}  # component: highest k_f [N/m] shown
CONVERGENCE_TERMS = (20, 30)


def model(components, basis="polynomial", terms=20):
    """The beam with a whole-span follower load of the given components (magnitude 0 to start)."""
    load = sb.Load("follower", 0.0, components=components)
    return sb.build_model(BLADE, OPERATION, loads=[load], discretisation=sb.Discretisation(basis, terms))


def first_instability(m, high, points=41, rtol=1e-10):
    """The lowest k_f [N/m] at which a mode grows, and whether it flutters or diverges."""
    return sb.instability_onset(m, KEY, 0.0, high, points, count=6, rtol=rtol)


def main(out_dir=None, points=41):
    """Frequencies against k_f for each follower component, and the first instability.

    Returns
    -------
    dict
        Per case (``lateral``, ``inline``, ``both``): ``onset_N_m`` and
        ``kind`` (20 polynomials), ``onset_convergence`` (relative change to
        30 terms), ``f1_ratio_half_onset`` (f_1 at half the onset over f_1
        at rest), ``f2_ratio_half_onset``, ``upstream_tension_at_onset_N``
        (R0 - xi k_f l, for cases with the in-line part), ``basis_difference``
        (largest relative difference of the first four frequencies between 12
        sines and 12 polynomials below the onset).
    """
    result, sweeps = {}, {}
    for components, highest in CASES.items():
        onsets = {t: first_instability(model(components, terms=t), highest) for t in CONVERGENCE_TERMS}
        onset, kind = onsets[CONVERGENCE_TERMS[0]]
        reference = model(components)
        rest = reference.modes(2, **{KEY: 0.0}).frequencies_hz
        half = reference.modes(2, **{KEY: 0.5 * onset}).frequencies_hz
        entry = {
            "onset_N_m": onset,
            "kind": kind,
            "onset_convergence": abs(onsets[CONVERGENCE_TERMS[1]][0] - onset) / onset,
            "f1_ratio_half_onset": float(half[0] / rest[0]),
            "f2_ratio_half_onset": float(half[1] / rest[1]),
        }
        if components != "lateral":
            entry["upstream_tension_at_onset_N"] = OPERATION.tension - OPERATION.xi * onset * BLADE.span
        load = np.linspace(0.0, highest, points)
        below = load[load < onset]
        coarse = {basis: model(components, basis, 12) for basis in ("sine", "polynomial")}
        f_sine, f_poly = (np.array([coarse[basis].modes(4, **{KEY: k}).frequencies_hz for k in below])
                          for basis in ("sine", "polynomial"))
        entry["basis_difference"] = float(np.max(np.abs(f_sine - f_poly) / f_poly))
        result[components] = entry
        if out_dir is not None:
            sweeps[components] = {basis: m.sweep(KEY, load, 4) for basis, m in coarse.items()}
    if out_dir is not None:
        _plot(Path(out_dir), sweeps, result)
    return result


def _plot(out, sweeps, result):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, figsize=(7, 10))
    titles = {"lateral": "(a) lateral component", "inline": "(b) in-line component", "both": "(c) full follower load"}
    for ax, (components, by_basis) in zip(axes, sweeps.items()):
        for basis, (style, width) in zip(("sine", "polynomial"), (("o", 0.0), ("-", 1.4))):
            ds = by_basis[basis]
            kf = ds[KEY].values
            f = ds["frequency_hz"].values
            for k in range(f.shape[1]):
                if width:
                    ax.plot(kf, f[:, k], style, color=f"C{k}", lw=width)
                else:
                    ax.plot(kf, f[:, k], style, color=f"C{k}", ms=3.5, mfc="none")
            ax.plot([], [], style, color="k", mfc="none", label=f"12 {basis}s" if basis == "sine" else "12 polynomials")
        entry = result[components]
        ax.axvline(entry["onset_N_m"], color="grey", ls=":", lw=0.9)
        ax.set_title(f"{titles[components]}: {entry['kind']} at k_f = {entry['onset_N_m']:.1f} N/m", fontsize="medium")
        ax.set_ylabel("frequency [Hz]")
        ax.set_xlabel("follower load k_f [N/m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("Stationary beam, R0 = 150 N, xi = 1: distributed follower load", fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig2_10_follower_tensioned_beam.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
