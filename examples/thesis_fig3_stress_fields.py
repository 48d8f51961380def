"""In-plane stress of the cutting load and its Fourier series (thesis figures 3.6, 3.11, 3.12, 3.14).

Physics. The timber resists the teeth with a tangential traction q_t [N/m]
along the cutting edge (y = 0) over the part of the span in the cut,
x1 <= x <= x2, acting on the band against its travel, and the feed pushes
the edge into the blade with a normal traction q_n. The blade is a strip in
plane stress; the band runs on to the drive wheel downstream, which reacts
the load. Equilibrium of the part of the strip upstream of a section fixes
the section resultants exactly, whatever the details of the field:

    force   F(x) = q_t * (length of edge loaded upstream of x),
    shear   V(x) = -q_n * (the same length),
    moment  M(x) = -F(x) b / 2 + (moment of the feed about the section),

so downstream of the cut F = q_t (x2 - x1) (the band's tension rises,
more at the cutting edge) and the feed bends the band in its plane like a
cantilever held at the drive wheel. Along a cut over the whole span the
field is, away from the ends, the elementary one:
``N_x = q_t x (4 - 6 y/b) / b`` and ``N_xy = q_t (1 - 4 y/b + 3 y^2/b^2)``.
sawblade.stress solves the plane-stress problem with an Airy stress function
on a periodic strip: every Fourier term is an exact strip solution, and the
part of each term that the loaded edge alone would give is summed in closed
form ("accelerated"). The plain truncated series (as in the thesis)
converges exponentially inside the strip but only like 1/N on the loaded
edge, with Gibbs overshoot at the ends of the cut.

What is computed. The fields of the thesis's cases on a 0.8 m x 0.25 m span:
the whole cutting edge loaded (figures 3.6 and 3.12) and the cut from
x1 = 0.3 l to x2 = 0.8 l with feed (figure 3.11); their section resultants
against the equilibrium values above at stations from a blade width
upstream of the span to a blade width downstream (the field is valid on its
period window, which reaches 5 b beyond the span); the edge
tractions against the applied load and the free back edge; the elementary
field at mid-span; the convergence of the plain and accelerated series in
the number of terms (figure 3.14, with its fitted rates).

Figures (``main(out_dir)``): ``fig3_6_12_full_span.png`` (N_x, N_xy, N_y,
whole edge loaded), ``fig3_11_partial_span.png`` (cut over 0.3 l..0.8 l with
feed), ``fig3_14_fourier_convergence.png`` (edge traction of the plain
series with 25, 100 and 400 terms; errors against terms).

What to look for. N_x grows downstream along the cut, positive at the
cutting edge and negative at the back (four times and minus twice F/b); the
shear N_xy is largest at the loaded edge and zero at the back; with feed,
N_y is compressive near the cut and N_x gains the in-plane bending of the
cantilever. The resultants equal the equilibrium values to rounding at every
station (upstream of the cut the band carries nothing). Only a section
through an end of the cut is awkward: N_x is logarithmically singular at
that point of the edge, and the Gauss rule across the width then misses
about 4e-5 of q b (so the stations here avoid the ends). The loaded edge's
tractions are exact with the accelerated series; the plain series' edge
error falls like N^-0.8..-1 and its interior error like exp(-2 pi y N / L).

Steel blade 250 mm wide, 0.8 m span; q_t = 2 kN/m, q_n = 1 kN/m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sawblade.stress as st
from sawblade.stress_convergence import fourier_convergence

SPAN, WIDTH = 0.8, 0.25
Q_T, Q_N = 2e3, 1e3                 # N/m
PARTIAL = (0.3 * SPAN, 0.8 * SPAN)  # s_u = 0.3 l, s_l = 0.2 l (thesis figure 3.11)
FOURIER_TERMS = (25, 50, 100, 200, 400, 800)


def expected_resultants(x, x1, x2, q_t, q_n):
    """Section force [N], shear [N] and moment [N m] from equilibrium of the strip upstream of x."""
    x = np.asarray(x, dtype=float)
    loaded = np.clip(x, x1, x2) - x1                  # loaded edge length upstream of x
    centre = x1 + 0.5 * loaded                        # where that part's feed acts on average
    force = q_t * loaded
    shear = -q_n * loaded
    moment = -0.5 * WIDTH * force - q_n * loaded * (x - centre)
    return force, shear, moment


def resultant_errors(field, x1, x2, q_t, q_n, stations):
    """Largest deviation of the resultants from equilibrium: force and shear over q b, moment over q b^2."""
    got = field.resultants(stations)
    want = expected_resultants(stations, x1, x2, q_t, q_n)
    q = max(abs(q_t), abs(q_n))
    return [float(np.abs(g - w).max() / (q * WIDTH ** (1 + (k == 2)))) for k, (g, w) in enumerate(zip(got, want))]


def edge_checks(field, x1, x2, q_t, q_n, gap=0.02 * SPAN, points=801):
    """Loaded-edge traction error and back-edge traction, per unit load, away from the cut's ends."""
    x = np.linspace(0.0, SPAN, points)
    x = x[(np.abs(x - x1) > gap) & (np.abs(x - x2) > gap)]
    on = ((x >= x1) & (x <= x2)).astype(float)
    _, nxy, ny = field(x, 0.0)
    edge = max(np.abs(nxy - q_t * on).max() / abs(q_t) if q_t else 0.0,
               np.abs(-ny - q_n * on).max() / abs(q_n) if q_n else 0.0)
    _, nxy_b, ny_b = field(x, WIDTH)
    back = max(np.abs(nxy_b).max(), np.abs(ny_b).max()) / max(abs(q_t), abs(q_n))
    return float(edge), float(back)


def elementary_deviation(field, q_t, ny=41):
    """Largest difference from the elementary full-span field at mid-span, over the largest |N| there."""
    y = np.linspace(0.0, WIDTH, ny)
    x = np.full_like(y, 0.5 * SPAN)
    nx, nxy, _ = field(x, y)
    eta = y / WIDTH
    nx0 = q_t * x * (4.0 - 6.0 * eta) / WIDTH
    nxy0 = q_t * (1.0 - 4.0 * eta + 3.0 * eta**2)
    return float(max(np.abs(nx - nx0).max(), np.abs(nxy - nxy0).max()) / np.abs(nx0).max())


def main(out_dir=None, fourier_terms=FOURIER_TERMS, stations=33):
    """Cutting stress fields, their resultants and the Fourier-term convergence.

    Parameters
    ----------
    out_dir : path, optional
        Where to write the figures (none if omitted).
    fourier_terms : sequence of int
        Numbers of terms of the convergence study.
    stations : int
        Sections along the span where resultants are checked.

    Returns
    -------
    dict
        ``full_span`` and ``partial`` (with feed): ``force_N``, ``shear_N``,
        ``moment_N_m`` a blade width upstream and downstream of the span,
        ``expected_downstream`` (the same from equilibrium),
        ``resultant_error`` ([force, shear, moment], normalised, largest over
        the stations), ``edge_traction_error`` and
        ``back_edge_traction`` (per unit load); ``full_span`` also
        ``elementary_deviation`` (mid-span); ``fourier``: ``plain_edge_rate``
        (slope of log error against log terms), ``plain_interior_rate``
        (slope of ln error against terms) with ``expected_interior_rate``
        (-2 pi y_min / L), ``plain_edge_error`` and ``accelerated_interior_error``
        (per number of terms).
    """
    # stations from b upstream of the span to b downstream (the field holds over its period window),
    # at cell centres: never on an end of a cut, where N_x is logarithmically singular on the edge
    ends = (-WIDTH, SPAN + WIDTH)
    x = ends[0] + (np.arange(stations) + 0.5) * (ends[1] - ends[0]) / stations
    cases = {
        "full_span": ((0.0, SPAN), Q_T, 0.0),
        "partial": (PARTIAL, Q_T, Q_N),
    }
    result, fields = {}, {}
    for name, ((x1, x2), q_t, q_n) in cases.items():
        field = st.cutting(SPAN, WIDTH, x1, x2, tangential=q_t, normal=q_n)
        fields[name] = field
        force, shear, moment = field.resultants(ends)
        edge, back = edge_checks(field, x1, x2, q_t, q_n)
        result[name] = {
            "region_m": [x1, x2],
            "force_N": force.tolist(),
            "shear_N": shear.tolist(),
            "moment_N_m": moment.tolist(),
            "expected_downstream": [float(v[0]) for v in expected_resultants([ends[1]], x1, x2, q_t, q_n)],
            "resultant_error": resultant_errors(field, x1, x2, q_t, q_n, x),
            "edge_traction_error": edge,
            "back_edge_traction": back,
        }
    result["full_span"]["elementary_deviation"] = elementary_deviation(fields["full_span"], Q_T)
    plain = fourier_convergence(SPAN, WIDTH, *PARTIAL, terms=fourier_terms)
    fast = fourier_convergence(SPAN, WIDTH, *PARTIAL, terms=fourier_terms, accelerated=True)
    period = SPAN + st.DEFAULT_PERIOD_PAD * WIDTH
    result["fourier"] = {
        "terms": plain.terms.tolist(),
        "plain_edge_rate": plain.rate("edge"),
        "plain_interior_rate": plain.exponential_rate("interior"),
        "expected_interior_rate": -2.0 * np.pi * 0.1 * WIDTH / period,
        "plain_edge_error": plain.edge.tolist(),
        "plain_interior_error": plain.interior.tolist(),
        "accelerated_interior_error": fast.interior.tolist(),
        "accelerated_edge_error": fast.edge.tolist(),
    }
    if out_dir is not None:
        _plot(Path(out_dir), fields, fourier_terms)
    return result


def _plot(out, fields, fourier_terms):
    from sawblade import plots, plots_stress

    out.mkdir(parents=True, exist_ok=True)
    plots.save(plots_stress.plot_stress(fields["full_span"], SPAN, WIDTH,
                              title=f"Cutting load q_t = {Q_T / 1e3:g} kN/m along the whole cutting edge"),
               out / "fig3_6_12_full_span.png")
    plots.save(plots_stress.plot_stress(fields["partial"], SPAN, WIDTH,
                              title=f"Cut over x = {PARTIAL[0]:.2f}..{PARTIAL[1]:.2f} m: q_t = {Q_T / 1e3:g} kN/m, "
                                    f"feed q_n = {Q_N / 1e3:g} kN/m"),
               out / "fig3_11_partial_span.png")
    shown = tuple(n for n in (25, 100, 400) if n <= max(fourier_terms))
    plots.save(plots_stress.plot_fourier_convergence(SPAN, WIDTH, *PARTIAL, terms=fourier_terms, shown=shown,
                                           title="Fourier representation of the partial cutting load"),
               out / "fig3_14_fourier_convergence.png")


if __name__ == "__main__":
    from sawblade import limit_blas_threads

    limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
