"""Complex modes and nodal lines of a moving, tensioned wide blade (thesis figures 3.1, 3.2, 3.5, 3.8, 3.13).

Physics. A wide bandmill blade between two guides is a Kirchhoff plate,
simply supported at the guides (x = 0, l) and free along its cutting edge
(y = 0) and back (y = b). At rest its modes are real: every point moves in
phase and the nodal lines stand still. They come in families: bending modes
(nearly uniform across the width, n-1 nodal lines across the band) and
twisting modes (one nodal line along the middle of the blade). Once the band
moves, the Coriolis term 2 rho h c w_xt couples them and the modes become
complex, w(x, y) = w_r + i w_i: the real and imaginary parts are two standing
patterns a quarter period apart, so during a period the nodal lines sweep
across the blade ("modal precession", figure 3.1) and the motion is a wave
that travels against the band (towards -x). Roll tensioning (a
self-equilibrated parabola of N_x, tighter at the edges) stiffens the
twisting modes more than the bending ones. The tangential (in-line) part of a
cutting load along the whole cutting edge adds N_x growing downstream and
concentrated at the cutting edge (figures 3.8 and 3.13; sawblade uses the
plane-stress field of sawblade.stress for both, so the two thesis
formulations are one case here).

What is computed. The first 6 frequencies of the plate at rest and at 45
m/s, untensioned and roll tensioned; the complex mode shapes on a grid and
two measures of how complex they are: ``||Im w|| / ||Re w||`` with each
shape turned by the phase that makes its real part largest (0 for a real,
standing mode, 1 for a pure travelling wave), and the |w|^2-weighted mean phase gradient along the
band, whose sign gives the direction the wave travels (e^{i omega t}
convention: a positive gradient travels towards -x, against the band).

Figures (``main(out_dir)``): ``fig3_1_modal_precession.png`` (nodal lines of
the moving tensioned plate at eight instants of half a period),
``fig3_2_moving_modes.png`` (real and imaginary parts of the moving modes
with their nodal lines), ``fig3_5_tensioned_modes.png`` (the stationary
tensioned plate: real modes), ``fig3_8_cutting_modes.png`` (moving,
tensioned, 15 kN/m tangential cutting load along the whole cutting edge; the
same case as figure 3.13) and ``fig3_travelling_wave.png`` (the first mode
along the cutting edge over a period).

What to look for. At rest the imaginary parts vanish (ratio below 1e-15)
and the nodal lines are the straight lines of the simply supported plate
(across the band for bending, along its middle for twisting). At 45 m/s the
frequencies are 5-7 % lower (the counterweight keeps the stiffness, the
Coriolis coupling softens), the ratio is 0.2 for the first bending and
twisting modes and up to 0.95 for the higher ones (nearly pure travelling
waves), the nodal lines curve and sweep upstream during the period, and the
phase gradient is positive for every mode. Tensioning lifts the twisting
modes (2 and 4) by about 2.3 % at rest and the bending ones by 0.01-0.3 %.
The cutting load is not symmetric across the width (downstream it tightens
the cutting edge and slackens the back): it mixes bending and twisting (each
mode's twisting fraction between 0 and 1), moves the first mode's motion
towards the back edge, lowers modes 1, 3 and 6 by 3-4 % and raises modes 2,
4 and 5 by 5-14 %.

Steel blade between guides 0.8 m apart, 250 mm x 1.5 mm, strained to
R0 = 37.5 kN (100 MPa), roll tensioned to 20 kN/m at the edges, hanging
counterweight (eta = 1), 16 x 8 terms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.plate import PlateSystem

BLADE = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
OPERATION = sb.Operation(tension=37.5e3, speed=0.0, eta=1.0)
SPEED = 45.0            # m/s
TENSIONING = 20e3       # N/m at the edges
CUTTING = 15e3          # N/m, tangential cutting load along the whole cutting edge
MODES = 6
KEY = "load.0.value"
CASES = {               # case: (speed, tensioning, cutting load)
    "stationary": (0.0, 0.0, 0.0),
    "moving": (SPEED, 0.0, 0.0),
    "stationary_tensioned": (0.0, TENSIONING, 0.0),
    "moving_tensioned": (SPEED, TENSIONING, 0.0),
    "moving_tensioned_cutting": (SPEED, TENSIONING, CUTTING),
}


def model(terms=(16, 8)):
    """The plate with speed, roll tensioning and a whole-edge in-line cutting load as affine parameters."""
    load = sb.Load("follower", 0.0, edge="cutting", components="inline", name="cutting")
    return PlateSystem(BLADE, OPERATION, loads=[load], discretisation=sb.Discretisation("polynomial", terms))


def case_modes(m, case, count=MODES):
    """Modes of one case of :data:`CASES`."""
    speed, tensioning, cutting = CASES[case]
    return m.modes(count, speed=speed, **{"stress.tensioning": tensioning, KEY: cutting})


def grid(nx=81, ny=25):
    """Points over the plate: ``(x, y, points)`` [m]."""
    x, y = np.linspace(0.0, BLADE.span, nx), np.linspace(0.0, BLADE.width, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    return x, y, np.column_stack([gx.ravel(), gy.ravel()])


def complexity(modes, points):
    """How complex each mode is on the points: 0 for a real (standing) mode, 1 for a pure travelling wave.

    The ratio ``||Im w|| / ||Re w||`` after turning each shape by the phase
    that makes its real part largest (the square root of the ratio of the
    eigenvalues of the 2 x 2 matrix of inner products of Re w and Im w), so
    that it does not depend on how the shape was normalised.
    """
    w = modes.shapes(points)
    a, b = w.real, w.imag
    rr, ii, ri = (a * a).sum(0), (b * b).sum(0), (a * b).sum(0)
    mean, half = 0.5 * (rr + ii), np.sqrt(0.25 * (rr - ii) ** 2 + ri**2)
    return np.sqrt(np.maximum(mean - half, 0.0) / (mean + half))


def phase_gradient(modes, x, y):
    """|w|^2-weighted mean of d(arg w)/dx over the grid [rad/m]; > 0: the wave travels against the band."""
    gx, gy = np.meshgrid(x, y, indexing="ij")
    w = modes.shapes(np.column_stack([gx.ravel(), gy.ravel()])).reshape(x.size, y.size, -1)
    phase = np.unwrap(np.angle(w), axis=0)
    slope = np.gradient(phase, x, axis=0)
    weight = np.abs(w) ** 2
    return (slope * weight).sum(axis=(0, 1)) / weight.sum(axis=(0, 1))


def twisting_fraction(modes, x, y):
    """Share of each mode's ``int |w|^2`` in its part antisymmetric about the centre line (1: pure twisting)."""
    gx, gy = np.meshgrid(x, y, indexing="ij")
    w = modes.shapes(np.column_stack([gx.ravel(), gy.ravel()])).reshape(x.size, y.size, -1)
    odd = 0.5 * (w - w[:, ::-1])
    return (np.abs(odd) ** 2).sum(axis=(0, 1)) / (np.abs(w) ** 2).sum(axis=(0, 1))


def main(out_dir=None, terms=(16, 8), points=(81, 25)):
    """Frequencies and complex mode shapes of the five cases.

    Parameters
    ----------
    out_dir : path, optional
        Where to write the figures (none if omitted).
    terms : (int, int)
        Terms along and across the band.
    points : (int, int)
        Grid along and across for the shape measures.

    Returns
    -------
    dict
        Per case of :data:`CASES`: ``frequencies_hz`` (first 6),
        ``imaginary_to_real`` (per mode), ``phase_gradient_rad_m`` (per
        mode), ``twisting_fraction`` (per mode). Also ``speed_m_s``,
        ``frequency_ratio_moving`` (45 m/s over rest, tensioned),
        ``tensioning_rise`` (tensioned over untensioned at rest, per mode) and
        ``cutting_shift`` (cutting over not, moving tensioned, per mode).
    """
    m = model(terms)
    x, y, pts = grid(*points)
    result, modes = {}, {}
    for case in CASES:
        md = case_modes(m, case)
        modes[case] = md
        result[case] = {
            "frequencies_hz": md.frequencies_hz.tolist(),
            "growth_rates": md.growth_rates.tolist(),
            "imaginary_to_real": complexity(md, pts).tolist(),
            "phase_gradient_rad_m": phase_gradient(md, x, y).tolist(),
            "twisting_fraction": twisting_fraction(md, x, y).tolist(),
        }

    def ratio(a, b):
        return (np.array(result[a]["frequencies_hz"]) / np.array(result[b]["frequencies_hz"])).tolist()

    result["speed_m_s"] = SPEED
    result["frequency_ratio_moving"] = ratio("moving_tensioned", "stationary_tensioned")
    result["tensioning_rise"] = ratio("stationary_tensioned", "stationary")
    result["cutting_shift"] = ratio("moving_tensioned_cutting", "moving_tensioned")
    if out_dir is not None:
        _plot(Path(out_dir), modes)
    return result


def _plot(out, modes):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    l, b = BLADE.span, BLADE.width
    speed_text = f"{SPEED:g} m/s"

    # figure 3.1: nodal lines of Re(w e^{i phi}) at instants over half a period
    count = 4
    x, y, pts = grid(121, 41)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    moving = modes["moving_tensioned"]
    w = moving.shapes(pts).reshape(x.size, y.size, -1)
    phases = np.linspace(0.0, np.pi, 8, endpoint=False)
    colours = plt.cm.viridis(np.linspace(0.0, 1.0, phases.size))
    fig, axes = plt.subplots(count, 1, figsize=(7.5, 1.6 * count + 0.8), sharex=True)
    for k, ax in enumerate(axes):
        for phase, colour in zip(phases, colours):
            ax.contour(gx, gy, np.real(w[:, :, k] * np.exp(1j * phase)), levels=[0.0], colors=[colour],
                       linewidths=1.1)
        ax.set_aspect("equal")
        ax.set_ylabel("y [m]")
        ax.set_title(f"mode {k + 1}, {moving.frequencies_hz[k]:.2f} Hz", fontsize="small", loc="right")
    axes[-1].set_xlabel("x [m] (band travels to the right)")
    fig.suptitle(f"Nodal lines over half a period (dark to light), {speed_text}, tensioned", fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig3_1_modal_precession.png")

    plots.save(plots.plate_mode_shapes(moving, l, b, count, title=f"Moving tensioned plate, {speed_text}"),
               out / "fig3_2_moving_modes.png")
    plots.save(plots.plate_mode_shapes(modes["stationary_tensioned"], l, b, count,
                                       title="Stationary tensioned plate: real modes"),
               out / "fig3_5_tensioned_modes.png")
    plots.save(plots.plate_mode_shapes(modes["moving_tensioned_cutting"], l, b, count,
                                       title=f"{CUTTING / 1e3:g} kN/m tangential cutting load, whole edge, "
                                             f"{speed_text}"),
               out / "fig3_8_cutting_modes.png")
    plots.save(plots.travelling_wave(moving, l, 0, edge_y=0.0), out / "fig3_travelling_wave.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
