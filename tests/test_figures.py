"""The figures' tick labels (plain text, no mathtext) and their one draw per save."""

import numpy as np
import pytest

from sawblade import plots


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
