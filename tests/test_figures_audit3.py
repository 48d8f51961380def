"""The third figure audit: Campbell diagrams, mode shapes, convergence, robustness grids with their certified ranges,
and the envelope design's history, inspected as matplotlib Figures."""

import numpy as np
import pytest
import xarray as xr

from sawblade import plots, plots_robust


def _close(fig):
    plots.pyplot().close(fig)


def _beside(fig, ax):
    """The legend of ``ax`` lies right of it (never over the data)."""
    fig.canvas.draw()
    return ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1


def _grey_scale_styles(lines):
    return {(line.get_linestyle(), line.get_marker()) for line in lines}


def _sweep(modes=6):
    x = np.linspace(160.0, 400.0, 13)
    f = np.array([[20.0 * (m + 1) + 0.1 * v for m in range(modes)] for v in x])
    return xr.Dataset({"frequency_hz": (("tension", "mode"), f, {"long_name": "frequency", "units": "Hz"}),
                       "frequency": (("tension", "mode"), 2 * np.pi * f),
                       "growth_rate": (("tension", "mode"), -np.ones_like(f), {"long_name": "growth rate",
                                                                               "units": "1/s"}),
                       "instability": (("tension", "mode"), np.zeros(f.shape, dtype=int))},
                      coords={"tension": ("tension", x, {"long_name": "static strain force R0", "units": "N"}),
                              "mode": np.arange(1, modes + 1)}, attrs={"parameter": "tension"})


def test_campbell_legend_beside_the_axes_and_modes_told_apart_in_grey_scale():
    fig = plots.campbell(_sweep(), title="narrow_rig: tension 160 to 400 N\nat speed 40 m/s, eta = 1")
    top, bottom = fig.axes
    assert _beside(fig, top)        # the six-entry legend sat over the top mode (mode 6 at 160-250 N)
    assert len(_grey_scale_styles(top.get_lines())) == 6    # before: six solid lines told apart by colour only
    assert len(_grey_scale_styles([line for line in bottom.get_lines() if len(line.get_xdata()) > 2])) == 6
    assert top.get_title() == "narrow_rig: tension 160 to 400 N\nat speed 40 m/s, eta = 1"
    _close(fig)


def test_campbell_growth_rates_of_an_unstable_range_on_a_symmetric_log_axis():
    ds = _sweep(3)
    grow = -np.ones((13, 3))
    grow[:, 0] = -15.0
    grow[5:8, 1] = 0.02      # a slow flutter beside a fast decay: on a linear axis a line on zero
    ds["growth_rate"] = (("tension", "mode"), grow, {"long_name": "growth rate", "units": "1/s"})
    ds["instability"] = (("tension", "mode"), (grow > 0).astype(int))
    fig = plots.campbell(ds)
    assert fig.axes[1].get_yscale() == "symlog"
    assert fig.axes[1].yaxis.get_transform().linthresh == plots.GROWTH_LINTHRESH
    _close(fig)
    stable = plots.campbell(_sweep(3))       # nothing unstable: the growth rates stay linear
    assert stable.axes[1].get_yscale() == "linear"
    _close(stable)


def _convergence(zero=True):
    terms = np.array([4, 10, 20, 40])
    err = np.array([[[1e-2 * 10.0 ** (-4 * j) * (k + 1) for k in range(6)] for j in range(4)],
                    [[1e-2 * 10.0 ** (-j) * (k + 1) for k in range(6)] for j in range(4)]])
    if zero:
        err[0, -1, 0] = 0.0
    return xr.Dataset({"relative_error": (("basis", "terms", "mode"), err,
                                          {"units": "1", "long_name": "relative eigenvalue error"})},
                      coords={"basis": ["polynomial", "sine"],
                              "terms": ("terms", terms, {"units": "1", "long_name": "number of terms"}),
                              "mode": np.arange(1, 7)}, attrs={"reference_terms": 60, "reference_basis": "polynomial"})


def test_convergence_marks_the_band_tolerance_and_the_rounding_and_names_every_mode_beside_the_data():
    fig = plots.convergence_plot(_convergence(), title="narrow_rig: at tension 300 N", tolerance=1e-3,
                                 rounding=1.1e-14)
    (ax,) = fig.axes
    (tol,) = [line for line in ax.get_lines() if line.get_gid() == plots.BAND_TOLERANCE]
    assert tol.get_ydata()[0] == pytest.approx(1e-3)
    (span,) = [p for p in ax.patches if p.get_gid() == plots.ROUNDING]
    assert span.get_y() + span.get_height() == pytest.approx(1.1e-14)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    # before: only the first basis's modes and the sine basis's modes 1-3 were named, over the curves
    assert [f"mode {m}" for m in range(1, 7)] + ["polynomial basis", "sine basis"] == texts[:8]
    assert "0 or below 1e-16: drawn at 1e-16" in texts
    assert _beside(fig, ax)
    opened = [line for line in ax.get_lines() if line.get_markerfacecolor() == "white"]
    assert [float(line.get_ydata()[0]) for line in opened] == [1e-16]     # the error of 0, drawn at the floor
    _close(fig)
    plain = plots.convergence_plot(_convergence(zero=False))
    assert not [t for t in plain.axes[0].get_legend().get_texts() if "drawn at" in t.get_text()]
    _close(plain)


class _Modes:
    """Four beam modes at 15, 32, 53 and 79 Hz (sine shapes), as Modes gives them to the drawing."""

    frequencies_hz = np.array([14.75, 31.91, 53.19, 79.42])
    growth_rates = -0.5 * np.ones(4)

    def __len__(self):
        return 4

    def shapes(self, x):
        x = np.atleast_2d(np.asarray(x, dtype=float).T).T
        return np.column_stack([np.sin((k + 1) * np.pi * x[:, 0] / 0.9) * (1 + 0.3j) for k in range(4)])


def test_mode_shapes_name_the_quantity_and_shade_the_modes_above_the_converged_band():
    fig = plots.mode_shapes(_Modes(), 0.9, 4, title="narrow_rig at tension 300 N, speed 40 m/s", band_hz=60.0)
    axes = fig.axes
    assert all("w / max|w|" in ax.get_ylabel() for ax in axes)     # before: "mode 1" alone
    assert axes[-1].get_xlabel() == "position along the span x [m]"
    shaded = [k for k, ax in enumerate(axes) if [p for p in ax.patches if p.get_gid() == plots.BEYOND_BAND]]
    assert shaded == [3]
    assert axes[3].title.get_gid() == plots.BEYOND_BAND and "above the converged band" in axes[3].get_title()
    assert fig._suptitle.get_text() == "narrow_rig at tension 300 N, speed 40 m/s"
    assert _beside(fig, axes[0])
    _close(fig)


def test_plate_mode_shapes_have_a_labelled_colour_bar_inside_the_figure():
    fig = plots.plate_mode_shapes(_Modes(), 0.8, 0.25, 2, nx=21, ny=7, band_hz=20.0)
    bar = fig.axes[-1]
    assert bar.get_ylabel() == "w / max|w|"     # before: no colour bar, the colours' meaning unsaid
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = bar.get_tightbbox(renderer)
    assert box.x1 <= fig.bbox.x1 and box.x0 >= 0     # ticks and label not clipped
    assert [ax.title.get_gid() for ax in fig.axes[:4]] == [None, None, plots.BEYOND_BAND, plots.BEYOND_BAND]
    _close(fig)


def test_envelope_history_integer_iterations_styles_the_final_worst_case_and_unstable_iterations():
    history = [(0, "start", 1, 2.1e-4), (0, "start", 2, 2.1e-4), (0, "perturbed 1", 1, None),
               (0, "perturbed 1", 2, 4.1e-4), (0, "perturbed 1", 3, 4.0e-4), (1, "warm", 1, 2.2e-4)]
    fig = plots_robust.envelope_history(history, ylabel="worst peak gain [m/N]", title="wide_blade_envelope",
                                        final=(2.33e-4, "ENVELOPE: 0.000233 over its 9 design points"))
    (ax,) = fig.axes
    fig.canvas.draw()
    ticks = ax.get_xticks()
    assert np.allclose(ticks, np.round(ticks))       # before: 1.25, 1.5, ... iterations
    runs = [line for line in ax.get_lines() if line.get_label() in ("start", "perturbed 1")]
    assert len(_grey_scale_styles(runs)) == 2
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "ENVELOPE: 0.000233 over its 9 design points" in labels
    assert "not finite (a design point's loop unstable)" in labels
    assert _beside(fig, ax)
    _close(fig)
    long = ("narrow_rig_robustness: ENVELOPE, order 4, for speed 0 to 60 m/s x tension 250 to 350 N: worst case "
            "over the design points")
    fig = plots_robust.envelope_history(history, title=long)
    fig.canvas.draw()
    box = fig.axes[0].title.get_window_extent()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.x1     # before: cut at the figure's left edge
    _close(fig)


def _grid():
    x = np.linspace(160.0, 400.0, 7)
    names = ["classical", "LQG1"]
    ones = np.ones((2, 7))
    stable = np.array([[True] * 7, [False, False, False, True, False, False, False]])
    return xr.Dataset({"stable": (("controller", "tension"), stable),
                       "h2_norm": (("controller", "tension", "disturbance"), np.where(stable, 0.02, np.inf)[..., None]),
                       "stability_margin": (("controller", "tension"), 0.02 * stable),
                       "spectral_abscissa": (("controller", "tension"), np.where(stable, -0.5, 3.0)),
                       "open_loop_abscissa": (("tension",), -0.5 * ones[0])},
                      coords={"controller": names, "tension": ("tension", x, {"long_name": "tension", "units": "N"})})


def test_robustness_draws_the_certified_ranges_and_an_isolated_stable_sample():
    rows = [{"loop": "open loop", "label": "open loop", "stable": [[160.0, 400.0]]},
            {"loop": "classical", "label": "classical", "stable": [[160.0, 400.0]]},
            {"loop": "LQG1", "label": "LQG1", "stable": [[296.6, 322.8]]},
            {"loop": "HINF9", "label": "HINF9", "stable": []},
            {"loop": "HINF8", "label": "HINF8", "stable": None}]
    fig = plots_robust.robustness(_grid(), title="Tension robustness\ntension 160 to 400 N", certified=rows)
    h2, b, abscissa, bars = fig.axes
    spans = [c for c in bars.collections if c.get_gid() == plots_robust.CERTIFIED]
    assert len(spans) == 4    # one per decided row (the row stable nowhere draws none)
    (lqg,) = [c for c in spans if len(c.get_paths()) == 1 and c.get_paths()[0].get_extents().x0 > 200]
    extent = lqg.get_paths()[0].get_extents()
    assert (extent.x0, extent.x1) == pytest.approx((296.6, 322.8))
    assert [t.get_text() for t in bars.get_yticklabels()] == ["HINF8", "HINF9", "LQG1", "classical", "open loop"]
    words = [t.get_text() for t in bars.texts]
    assert "stable nowhere" in words and "undecided" in words
    assert bars.get_xlabel() == "tension [N]" and abscissa.get_xlabel() == ""
    # LQG1 is stable at one sample only: a line alone drew nothing there, a marker does
    (lqg_h2,) = [line for line in h2.get_lines() if line.get_label() == "LQG1"]
    assert lqg_h2.get_marker() not in (None, "None", "")
    assert len(_grey_scale_styles(h2.get_lines())) == 2
    _close(fig)
    plain = plots_robust.robustness(_grid())
    assert len(plain.axes) == 3
    _close(plain)


def test_a_robustness_title_stays_within_the_figure_beside_a_wide_legend():
    grid = _grid().assign(nugap=(("tension",), np.zeros(7)))    # the wide 'nu-gap ... below the log axis' entry
    fig = plots_robust.robustness(grid, title="Disturbance position (impulsive, random and sinusoidal disturbances)\n"
                                              "position of disturbance[0] 0.05 to 0.85 m; designed at speed = 40 m/s, "
                                              "tension = 300 N, eta = 1, xi = 0")
    fig.canvas.draw()
    box = fig.axes[0].title.get_window_extent()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.x1     # before: cut at the figure's left edge
    _close(fig)


def test_certified_rows_take_the_abscissa_only_with_their_fixed_values():
    from sawblade.studies.sections import _certified_rows

    entries = [{"controller": "classical", "parameter": "speed", "at": {"eta": 0.0}, "stable_intervals": [[0, 20]],
                "crossings": []},
               {"controller": "HINF1", "parameter": "speed", "at": {"eta": 1.0}, "undecided": "too close"},
               {"controller": "HINF1", "parameter": "tension", "at": {}, "stable_intervals": [], "crossings": []}]
    assert _certified_rows(entries, "speed") == [
        {"loop": "classical", "label": "classical, eta = 0", "stable": [[0, 20]]},
        {"loop": "HINF1", "label": "HINF1, eta = 1", "stable": None}]


def test_titles_name_parameters_in_the_study_words():
    from types import SimpleNamespace

    from sawblade.studies.summary import operating_words, parameter_range, parameter_title

    units = {"tension": "N", "speed": "m/s", "eta": "1", "xi": "1", "stress.tensioning": "N/m"}
    study = SimpleNamespace(operation=SimpleNamespace(tension=300.0, speed=40.0, eta=1.0, xi=0.0),
                            loads=(), actuators=(), sensors=(), disturbances=(), guides=(),
                            parameter_units=units.get)
    # before: the heading and title said 'stress.tensioning sweep (stress.tensioning)'
    assert parameter_title(study, "stress.tensioning") == "in-plane tensioning stress (edge value)"
    assert parameter_range(study, "stress.tensioning", 0.0, 4e4) == \
        "in-plane tensioning stress (edge value) 0 to 40000 N/m"
    assert operating_words(study) == "tension 300 N, speed 40 m/s, eta = 1"
    assert operating_words(study, skip={"speed"}) == "tension 300 N, eta = 1"
    cutting = SimpleNamespace(kind="follower", value=1e4, edge="cutting")
    units["load.0.value"] = "N/m"
    study.loads = (cutting, SimpleNamespace(kind="damper", value=0.5, edge=None))
    assert operating_words(study) == "tension 300 N, speed 40 m/s, eta = 1, cutting load (load[0]) 10000 N/m"
    assert operating_words(study, skip={"load.0.value"}) == "tension 300 N, speed 40 m/s, eta = 1"
