"""The figures' tick labels (plain text, no mathtext) and their one draw per save."""

import numpy as np
import pytest

from sawblade import plots, plots_robust


def _labels(scale, limits, minor=False):
    plt = plots.pyplot()
    fig, ax = plt.subplots()
    ax.plot([1.0, 2.0], [1.0, 2.0])
    ax.set_yscale(scale, **({"linthresh": 1.0} if scale == "symlog" else {}))
    ax.set_ylim(*limits)
    plots.finish(fig)
    fig.canvas.draw()
    low, high = limits
    labels = [t.get_text() for t in ax.get_yticklabels(minor=minor) if low <= t.get_position()[1] <= high]
    plt.close(fig)
    return [s for s in labels if s]


@pytest.mark.parametrize("scale, limits, minor, expected", [
    ("log", (1.0, 2000.0), False, ["1", "10", "100", "1000"]),
    ("log", (20.0, 60.0), True, ["20", "30", "40", "60"]),            # minor ticks labelled as matplotlib does
    ("log", (1e-7, 3e-6), False, ["10⁻⁷", "10⁻⁶"]),
    ("log", (2e-4, 7e-4), True, ["2×10⁻⁴", "3×10⁻⁴", "4×10⁻⁴", "6×10⁻⁴"]),
    ("symlog", (-50.0, 300.0), False, ["\N{MINUS SIGN}10", "\N{MINUS SIGN}1", "0", "1", "10", "100"]),
])
def test_log_tick_labels_are_plain_text(scale, limits, minor, expected):
    assert _labels(scale, limits, minor) == expected


def test_a_saved_figure_is_drawn_once_without_mathtext(tmp_path, monkeypatch):
    import matplotlib.figure
    import matplotlib.mathtext

    calls = {"parse": 0, "draw": 0}
    parse, draw = matplotlib.mathtext.MathTextParser.parse, matplotlib.figure.Figure.draw

    def counted(name, method):
        def inner(*args, **kwargs):
            calls[name] += 1
            return method(*args, **kwargs)
        return inner

    monkeypatch.setattr(matplotlib.mathtext.MathTextParser, "parse", counted("parse", parse))
    monkeypatch.setattr(matplotlib.figure.Figure, "draw", counted("draw", draw))
    omega = np.logspace(0, 4, 200)
    fig = plots.bode(omega, 1.0 / (1j * omega + 10.0), band_hz=300.0)
    assert fig.axes[1].get_xscale() == "log"
    plots.save(fig, tmp_path / "bode.png")
    assert calls == {"parse": 0, "draw": 1} and (tmp_path / "bode.png").stat().st_size > 0


def test_time_histories_flag_a_response_beyond_a_limit_beside_the_data():
    t = np.linspace(0.0, 1.0, 200)
    fig = plots.time_histories([
        {"ylabel": "deflection [m]", "curves": [(t, 0.01 * np.sin(40 * t), "closed loop")],
         "levels": [(0.003, "limit: gap g0 of actuator[0]")],
         "flags": ["beyond: closed loop, 3.33 x the limit"]},
        {"ylabel": "command u [A]", "curves": [(t, 0.5 * np.sin(40 * t), "closed loop")],
         "levels": [(1.0, "limit: bias current i0")]},
    ])
    top, bottom = fig.axes
    flagged = [a for a in top.get_lines() if a.get_gid() == plots.BEYOND_LIMIT]
    assert [a.get_label() for a in flagged] == ["beyond: closed loop, 3.33 x the limit"]
    assert not [a for a in bottom.get_lines() if a.get_gid() == plots.BEYOND_LIMIT]
    texts = top.get_legend().get_texts()
    assert texts[-1].get_text().startswith("beyond") and texts[-1].get_color() == "tab:red"
    assert texts[0].get_color() != "tab:red"
    fig.canvas.draw()
    for ax in (top, bottom):    # each legend beside its axes, not over the curves
        assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
    plots.pyplot().close(fig)


def test_beyond_flags_sort_the_responses_beyond_a_limit_by_panel():
    from sawblade.closedloop.linear_limits import Limit
    from sawblade.studies.trust import beyond_flags

    gap = Limit("gap g0 of actuator[0]", 0.003, "m")
    current = Limit("bias current i0 of actuator[0]", 1.0, "A")
    rows = [{"loop": "closed loop", "kind": "sinusoid", "output": "deflection at x = 0.3 m", "unit": "m",
             "limit": gap, "peak_ratio": 3.5, "beyond": True},
            {"loop": "closed loop", "kind": "sinusoid", "output": "coil current of actuator[0]", "unit": "A",
             "limit": current, "peak_ratio": 0.62, "beyond": False},
            {"loop": "closed loop", "kind": "random", "output": "coil current of actuator[0]", "unit": "A",
             "limit": current, "peak_ratio": 4.87, "beyond": True}]
    assert beyond_flags(rows, "sinusoid") == {
        "deflection": [("beyond: closed loop, 3.5 x the limit",
                        "closed loop: deflection at x = 0.3 m peaks at 3.5 x the gap g0 of actuator[0]")],
        "command": []}
    assert beyond_flags(rows, "random")["command"][0][1] == \
        "closed loop: coil current of actuator[0] peaks at 4.87 x the bias current i0 of actuator[0]"
    assert beyond_flags(rows, "impulse") == {"deflection": [], "command": []}


def _ramp_dataset(loop, amplitude):
    import xarray as xr

    t = np.linspace(0.0, 1.0, 200)
    tf = np.linspace(0.0, 1.0, 11)
    return xr.Dataset({"deflection": (("time", "point"), amplitude * np.sin(60 * t)[:, None]),
                       "speed": (("time",), 40.0 * t, {"long_name": "band speed", "units": "m/s"}),
                       "frozen_frequency": (("frozen_time", "mode"), 2 * np.pi * np.outer(90 - 10 * tf, [1.0, 2.0]))},
                      coords={"time": t, "frozen_time": tf, "point_x": (("point",), [0.3])}, attrs={"loop": loop})


def test_ramp_response_flags_a_response_beyond_a_limit_beside_the_data():
    fig = plots.ramp_response([_ramp_dataset("open", 0.005), _ramp_dataset("classical", 0.001)],
                              labels=["open loop", "classical"], command=False,
                              flags=["beyond: open loop, deflection at x = 0.3 m 1.67 x the limit"])
    top, speed, freq = fig.axes
    flagged = [a for a in top.get_lines() if a.get_gid() == plots.BEYOND_LIMIT]
    assert [a.get_label() for a in flagged] == ["beyond: open loop, deflection at x = 0.3 m 1.67 x the limit"]
    assert not [a for ax in (speed, freq) for a in ax.get_lines() if a.get_gid() == plots.BEYOND_LIMIT]
    texts = top.get_legend().get_texts()
    assert texts[-1].get_color() == "tab:red" and texts[0].get_color() != "tab:red"
    fig.canvas.draw()
    for ax in (top, freq):      # beside the axes: the frozen modes' legend sat over the top mode
        assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
    plots.pyplot().close(fig)
    plain = plots.ramp_response(_ramp_dataset("open", 0.001), command=False)
    assert not [a for a in plain.axes[0].get_lines() if a.get_gid() == plots.BEYOND_LIMIT]
    plots.pyplot().close(plain)


def _modes_over(name, values, freqs):
    import xarray as xr

    f = np.array([[f0 + 0.1 * v / max(values) for f0 in freqs] for v in values])
    return xr.Dataset({"frequency_hz": (("value", "mode"), f, {"long_name": "frequency", "units": "Hz"}),
                       "frequency": (("value", "mode"), 2 * np.pi * f),
                       "growth_rate": (("value", "mode"), -np.ones_like(f), {"long_name": "growth rate", "units": "1/s"}),
                       "spectral_abscissa": (("value",), -np.ones(len(values))),
                       "instability": (("value", "mode"), np.zeros(f.shape, dtype=int))},
                      coords={"value": ("value", np.asarray(values, float), {"long_name": name, "units": "N/m"}),
                              "mode": np.arange(1, len(freqs) + 1)}, attrs={"parameter": "value"})


def _band_spans(ax):
    return [p for p in ax.patches if p.get_gid() == plots.BEYOND_BAND]


def test_campbell_shades_the_frequencies_above_the_converged_band():
    ds = _modes_over("cutting load", [0.0, 1e4, 2e4], [60.0, 140.0, 260.0])
    fig = plots.campbell(ds, band_hz=200.0)
    top, bottom = fig.axes
    (span,) = _band_spans(top)
    low, high = top.get_ylim()
    assert span.get_y() == pytest.approx(200.0) and span.get_y() + span.get_height() == pytest.approx(high)
    assert not _band_spans(bottom)
    assert "beyond the converged band" in [t.get_text() for t in top.get_legend().get_texts()]
    plots.pyplot().close(fig)
    within = plots.campbell(ds, band_hz=300.0)     # every mode drawn within the band: nothing shaded
    assert not _band_spans(within.axes[0])
    plots.pyplot().close(within)


def test_root_locus_shades_the_frequencies_above_the_converged_band():
    loci = {"open loop": _modes_over("cutting load", [0.0, 1e4], [60.0, 260.0]),
            "HINF": _modes_over("cutting load", [0.0, 1e4], [70.0, 250.0])}
    fig = plots_robust.stability_limits(loci, limits={"open loop": 5e3, "HINF": np.inf}, band_hz=200.0)
    locus, abscissa = fig.axes
    (span,) = _band_spans(locus)
    assert span.get_y() == pytest.approx(200.0)
    assert not _band_spans(abscissa)
    # one dotted limit per loop with a finite limit, in its colour
    assert [line.get_xdata()[0] for line in abscissa.get_lines() if line.get_linestyle() == ":"] == [5e3]
    plots.pyplot().close(fig)


def test_band_shading_names_the_band_only_where_modes_above_it_are_drawn():
    from types import SimpleNamespace

    from sawblade.studies.trust import band_shading

    band = SimpleNamespace(frequency_hz=254.3)
    assert band_shading(None, 500.0) == (None, "")
    assert band_shading(band, 246.0) == (None, "")
    band_hz, text = band_shading(band, 300.0)
    assert band_hz == 254.3 and "above the converged band at the operating point (254.3 Hz)" in text


def _grid(nugap):
    import xarray as xr

    x = np.linspace(0.05, 0.85, 5)
    names = ["classical", "HINF"]
    ones = np.ones((2, 5))
    return xr.Dataset({"stable": (("controller", "position"), ones.astype(bool)),
                       "h2_norm": (("controller", "position", "disturbance"), 0.01 * ones[..., None]),
                       "stability_margin": (("controller", "position"), 0.05 * ones),
                       "spectral_abscissa": (("controller", "position"), -ones),
                       "open_loop_abscissa": (("position",), -0.5 * ones[0]),
                       **({"nugap": (("position",), nugap)} if nugap is not None else {})},
                      coords={"controller": names, "position": ("position", x, {"long_name": "position",
                                                                                  "units": "m"})})


def test_robustness_legends_beside_the_axes_and_the_margin_axis_names_only_what_it_draws():
    fig = plots_robust.robustness(_grid(None))
    h2, b, abscissa = fig.axes
    assert b.get_ylabel() == "b(P, K) (log)"
    fig.canvas.draw()
    for ax in (h2, abscissa):   # the twelve-entry legend sat over the H2 curves
        assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
    plots.pyplot().close(fig)
    fig = plots_robust.robustness(_grid(np.zeros(5)))     # the plant does not change: a nu-gap of 0 is off the log axis
    b = fig.axes[1]
    assert b.get_ylabel() == "b(P, K), nu-gap (log)"
    assert [t.get_text() for t in b.get_legend().get_texts()] == [
        "nu-gap from design plant (0 at every point: below the log axis)"]
    plots.pyplot().close(fig)
    fig = plots_robust.robustness(_grid(np.array([1.0, 0.4, 0.0, 0.4, 1.0])))
    assert [t.get_text() for t in fig.axes[1].get_legend().get_texts()] == ["nu-gap from design plant"]
    plots.pyplot().close(fig)
