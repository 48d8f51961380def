"""A point spring, and a point damper, on a moving string (thesis figure 2.11).

Physics. A string (fixed wheels, eta = 0) moving at c = 20 m/s is restrained
at x_d = 0.3 l, off mid-span, by a lateral spring k_s [N/m] or a viscous
damper k_d [N s/m]. The point force puts a kink in every mode: the slope
jumps by Z w(x_d) / (R - rho A c^2) with Z = k_s or k_d lambda. A global
basis (the sines the thesis used) cannot follow the kink and converges only
like 1/N; a stiff spring is the worst case, because as k_s -> infinity the
string splits into two independent spans, x_d and l - x_d long, with
frequencies n pi (a^2 - c^2) / (a l_i). sawblade's default basis puts an
element boundary at x_d (spectral elements, continuous value, free slope),
so it represents the kink exactly and converges spectrally to the exact
solution (Lengoc & McCallion 1999, whose points the thesis plotted).

What is computed. The first four eigenvalues against k_s (10 N/m to 1 MN/m,
logarithmic) and against k_d (0 to 50 N s/m) with 10 and 40 sines and with
40 spectral-element polynomials (checked against 50), and the two-span limit.

What to look for. The sine models lie above the converged frequencies, more
so the stiffer the spring (Ritz is an upper bound for a conservative system);
at 1 MN/m 10 sines are 4 % off and 40 sines still 1 %: the error falls only
like 1/N. The polynomial model meets the two-span limit at high stiffness.
The damper first damps the modes, then (near 2 sqrt(R rho A) ~ 16 N s/m)
mode 1 is overdamped, and a large damper pins the string like a stiff spring
(the frequencies tend to the two-span ones and the damping falls again).

Steel band, span 0.8 m, 30 mm x 0.9 mm, R = 300 N, eta = 0, c = 20 m/s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.convergence import match_eigenvalues

BLADE = sb.Blade(model="string", span=0.8, width=0.03, thickness=0.9e-3)
OPERATION = sb.Operation(tension=300.0, speed=20.0, eta=0.0)
POSITION = 0.3 * BLADE.span
KEY = "load.0.value"
MODES = 4
MODELS = (("sine", 10), ("sine", 40), ("polynomial", 40))
REFERENCE = "polynomial-40"
CHECK_TERMS = 50
STIFFNESS = (1e1, 1e6)   # N/m, logarithmic
DAMPING = (0.0, 50.0)    # N s/m


def wave_speed():
    """a = sqrt(R / (rho A)) [m/s]."""
    return math.sqrt(OPERATION.tension / BLADE.mass_per_length)


def two_span_limit(count=MODES):
    """Frequencies [rad/s] of the two spans a rigid support at x_d leaves (k_s -> infinity)."""
    a, c = wave_speed(), OPERATION.speed
    values = [n * math.pi * (a**2 - c**2) / (a * span)
              for span in (POSITION, BLADE.span - POSITION) for n in range(1, count + 1)]
    return np.sort(values)[:count]


def model(kind, basis, terms):
    """The moving string with a point ``kind`` ("spring" or "damper") of magnitude 0 at x_d."""
    return sb.build_model(BLADE, OPERATION, loads=[sb.Load(kind, 0.0, at=POSITION)],
                          discretisation=sb.Discretisation(basis, terms))


def _sweep(m, values):
    return np.array([m.modes(MODES + 6, **{KEY: v}).eigenvalues for v in values])


def main(out_dir=None, points=21):
    """Spring and damper sweeps for each basis against the converged spectral-element model.

    Returns
    -------
    dict
        For ``spring`` and ``damper``: ``difference_at_max[basis-terms]`` (largest
        relative eigenvalue difference from the converged model over the first
        four modes at the highest k), ``max_difference[...]`` over the sweep,
        ``reference_convergence`` (40 against 50 polynomial terms, whole sweep).
        ``spring`` also: ``two_span_difference`` (converged model at 1 MN/m
        against the two-span limit). ``damper`` also: ``max_damping_ratio_mode1``
        and the ``k_d`` where it occurs.
    """
    sweeps = {"spring": np.geomspace(*STIFFNESS, points), "damper": np.linspace(*DAMPING, points)}
    result, curves = {}, {}
    for kind, values in sweeps.items():
        lam = {f"{b}-{t}": _sweep(model(kind, b, t), values) for b, t in MODELS}
        ref = lam[REFERENCE][:, :MODES]
        check = _sweep(model(kind, "polynomial", CHECK_TERMS), values)

        def difference(candidates):
            matched = np.array([match_eigenvalues(c, r) for c, r in zip(candidates, ref)])
            return np.abs(matched - ref) / np.abs(ref)

        entry = {
            "difference_at_max": {name: float(difference(x)[-1].max()) for name, x in lam.items() if name != REFERENCE},
            "max_difference": {name: float(difference(x).max()) for name, x in lam.items() if name != REFERENCE},
            "reference_convergence": float(difference(check).max()),
        }
        if kind == "spring":
            entry["two_span_difference"] = float(np.max(np.abs(ref[-1].imag - two_span_limit()) / two_span_limit()))
        else:
            zeta = -ref[:, 0].real / np.abs(ref[:, 0])
            entry["max_damping_ratio_mode1"] = float(zeta.max())
            entry["k_d_at_max_damping_ratio"] = float(values[np.argmax(zeta)])
        result[kind] = entry
        curves[kind] = (values, {name: x[:, :MODES] for name, x in lam.items()})
    if out_dir is not None:
        _plot(Path(out_dir), curves)
    return result


def _plot(out, curves):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    styles = {"sine-10": ("tab:red", "o", "10 sines"), "sine-40": ("tab:blue", "s", "40 sines"),
              "polynomial-40": ("k", "-", "40 spectral-element terms")}
    fig, axes = plt.subplots(3, 1, figsize=(7, 10))
    values, lam = curves["spring"]
    ax = axes[0]
    for name, (colour, marker, label) in styles.items():
        f = lam[name].imag / (2 * math.pi)
        kwargs = {"lw": 1.2} if marker == "-" else {"ms": 3.5, "mfc": "none", "ls": "none"}
        ax.semilogx(values, f, marker, color=colour, **kwargs)
        ax.plot([], [], marker, color=colour, label=label, **kwargs)
    for f in two_span_limit() / (2 * math.pi):
        ax.axhline(f, color="grey", ls=":", lw=0.8)
    ax.plot([], [], ":", color="grey", label="two separate spans")
    ax.set_xlabel("point spring k_s [N/m]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"(a) point spring at x_d = {POSITION / BLADE.span:g} l", fontsize="medium")
    ax.set_ylim(top=1.3 * ax.get_ylim()[1])
    ax.legend(fontsize="x-small", ncol=2, loc="upper left")
    values, lam = curves["damper"]
    for ax, part in zip(axes[1:], ("frequency", "damping ratio")):
        for name, (colour, marker, label) in styles.items():
            z = lam[name]
            y = z.imag / (2 * math.pi) if part == "frequency" else -z.real / np.abs(z)
            # points, not lines: overdamped (real) roots reorder the modes
            marker = "." if marker == "-" else marker
            kwargs = {"ms": 5, "ls": "none"} if marker == "." else {"ms": 3.5, "mfc": "none", "ls": "none"}
            ax.plot(values, y, marker, color=colour, **kwargs)
            ax.plot([], [], marker, color=colour, label=label, **kwargs)
        ax.set_xlabel("point damper k_d [N s/m]")
        ax.set_ylabel("frequency [Hz]" if part == "frequency" else "damping ratio")
    axes[1].set_title("(b) point damper at the same place", fontsize="medium")
    axes[1].legend(fontsize="x-small")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Moving string (c = {OPERATION.speed:g} m/s), first {MODES} modes", fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig2_11_point_spring_damper_string.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
