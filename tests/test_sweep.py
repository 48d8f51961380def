"""Sweeps: modes keep their columns through crossings; datasets carry units."""

import math

import numpy as np

import sawblade as sb
from sawblade.sweep import track

BLADE = sb.Blade(model="string", span=0.8, width=0.03, thickness=0.9e-3)


def test_track_follows_vectors_not_order():
    a = np.eye(4)[:, :2]
    b = np.eye(4)[:, [1, 0, 2, 3]] * np.array([1.0, -1j, 1.0, 1.0])
    assert track(a, b).tolist() == [1, 0]


def test_crossing_of_two_span_modes_keeps_columns():
    """A very stiff spring at x_d splits the string into spans x_d and l - x_d
    whose fundamentals pi a / x_d and pi a / (l - x_d) cross at mid-span as the
    spring moves. Sorting by frequency would swap them at the crossing; tracking
    keeps each on its own span."""
    study = sb.parse_study({
        "blade": {"model": "string", "span": 0.8, "width": 0.03, "thickness": 0.9e-3},
        "operation": {"tension": 300.0, "speed": 0.0, "eta": 0.0},
        "discretisation": {"terms": 30},
        "load": [{"kind": "spring", "value": 1e9, "at": 0.3}],
    })
    from sawblade.studies import sweep_study

    positions = np.linspace(0.3, 0.5, 21)
    ds = sweep_study(study, "load.0.at", positions, count=2)
    f = ds["frequency"].values
    a = math.sqrt(300.0 / BLADE.mass_per_length)
    right_span = math.pi * a / (0.8 - positions)   # the lowest mode at x_d = 0.3
    left_span = math.pi * a / positions
    assert np.allclose(f[:, 0], right_span, rtol=1e-4)
    assert np.allclose(f[:, 1], left_span, rtol=1e-4)
    assert f[0, 0] < f[0, 1] and f[-1, 0] > f[-1, 1]     # they did cross
    assert ds["load.0.at"].attrs["units"] == "m"


def test_flutter_coalescence_keeps_both_columns():
    """Lateral follower on the stationary untensioned beam (thesis fig. 2.8):
    modes 1 and 2 coalesce; after it one column grows and the other decays at
    the same frequency."""
    beam = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3)
    loads = (sb.Load("follower", 0.0, components="lateral"),)
    model = sb.build_model(beam, sb.Operation(tension=0.0), loads, discretisation=sb.Discretisation(terms=24))
    ds = model.sweep("load.0.value", np.linspace(0.0, 4000.0, 201), count=3)
    lam = ds["growth_rate"].values + 1j * ds["frequency"].values
    flutter = ds["instability"].values[:, :2] == 2
    assert flutter.any() and not flutter[0].any()
    after = np.flatnonzero(flutter.any(axis=1))
    pair = lam[after][:, :2]
    assert np.allclose(pair[:, 0].imag, pair[:, 1].imag, rtol=1e-8)
    assert np.allclose(pair[:, 0].real, -pair[:, 1].real, atol=1e-6 * np.abs(pair).max())
    # before coalescing the two columns stay ordered and continuous
    before = lam[: after[0], :2].imag
    assert np.all(before[:, 0] < before[:, 1])
    assert np.all(np.diff(before[:, 0]) > 0) and np.all(np.diff(before[:, 1]) < 0)  # they approach


def test_sweep_equals_pointwise_and_flags_instability():
    beam = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3)
    model = sb.build_model(beam, sb.Operation(tension=300.0, eta=0.0), discretisation=sb.Discretisation(terms=24))
    speeds = np.linspace(0.0, 45.0, 46)
    ds = model.sweep("speed", speeds, count=3)
    c_cr = model.critical_speed()
    below = speeds < c_cr
    for c, row in zip(speeds[below][::9], ds["frequency"].values[below][::9]):
        assert np.allclose(row, model.modes(3, speed=c).frequencies_rad_s, rtol=1e-12)
    unstable = ds["instability"].values.any(axis=1)
    assert not unstable[below].any() and unstable[~below][0]
    # undamped below the critical speed: zeta = 0, not the -0 of -sigma / |lambda| (one formula with Modes)
    assert not np.signbit(ds["damping_ratio"].values[below]).any()


def test_a_progress_bar_redraws_itself_while_a_long_step_runs(capsys, monkeypatch):
    """A step longer than the heartbeat (a certificate, a synthesis) is not a silent stretch: the bar redraws
    with its elapsed time until it is closed, and not after."""
    import time

    from sawblade import progress as sw

    monkeypatch.setattr(sw, "HEARTBEAT", 0.1)
    bar = sw.progress_bar("study: a long step", "x", total=2, unit="step")
    time.sleep(0.75)
    drawn = capsys.readouterr().err.count("study: a long step")
    assert drawn >= 5                                  # the first draw and about one redraw per 0.1 s
    bar.update(1)
    bar.close()
    capsys.readouterr()
    time.sleep(0.35)
    assert "study: a long step" not in capsys.readouterr().err   # closed: no more redraws


def test_a_long_sweep_of_a_mid_sized_model_goes_on_the_reduced_basis():
    """The 16 x 8 wide blade (128 coordinates) over 2001 speeds took 16.4 s point by point against 3.1 s on the
    reduced basis (benchmarks/RESULTS.md), and ``sawblade sweep`` took the slow route below 150 coordinates: now
    from 64 coordinates and 50 values, with the same eigenvalues below the critical speed."""
    from pathlib import Path

    from sawblade.studies.run import sweep_study
    from sawblade.sweep import REDUCE_FROM, REDUCE_POINTS, reduces

    assert reduces(151, 2) and reduces(REDUCE_FROM, REDUCE_POINTS)
    assert not reduces(REDUCE_FROM - 1, 10 ** 5) and not reduces(150, REDUCE_POINTS - 1)
    study = sb.load_study(Path(__file__).parent.parent / "examples" / "wide_blade.toml")
    model = study.model()
    assert model.size == 128
    speeds = np.linspace(0.0, 60.0, REDUCE_POINTS)          # below the divergence speed, 116.8 m/s
    long = sweep_study(study, "speed", speeds, 6)
    short = sweep_study(study, "speed", speeds[:REDUCE_POINTS - 1], 6)
    assert "reduced_size" in long.attrs and "reduced_size" not in short.attrs
    dense = model.sweep("speed", speeds, count=6, progress=False)
    for name in ("frequency", "growth_rate"):
        scale = np.abs(dense["frequency"].values).max()
        assert np.max(np.abs(long[name].values - dense[name].values)) <= 1e-10 * scale
