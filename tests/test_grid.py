"""Cartesian grids: values, the on-disk journal, resuming, dask.distributed."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sawblade.errors import StudyError
from sawblade.grid import Grid, evaluate_grid, journal_path, parse_axis


def quadratic(point):
    """A picklable test function with a scalar and a vector result."""
    x, y = point["x"], point["y"]
    return {"f": x * x + y, "g": [x, y, x * y]}


VARIABLES = {"f": (), "g": ("component",)}
COORDS = {"component": ["x", "y", "xy"]}


class Interrupting:
    """Evaluates ``quadratic`` and interrupts after ``limit`` calls, counting its calls."""

    def __init__(self, limit=math.inf):
        self.limit, self.calls = limit, 0

    def __call__(self, point):
        if self.calls >= self.limit:
            raise KeyboardInterrupt
        self.calls += 1
        return quadratic(point)


def grid():
    return Grid.from_axes({"x": "0:2:3", "y": [10.0, 20.0]})


def test_parse_axis_forms_and_errors():
    assert parse_axis("speed", "0:60:7").tolist() == [0, 10, 20, 30, 40, 50, 60]
    assert parse_axis("eta", [1, 0]).tolist() == [1.0, 0.0]
    assert parse_axis("tension", 300.0).tolist() == [300.0]
    for bad, words in (("0:60", "START:STOP:COUNT"), ("a:b:c", "START:STOP:COUNT"), ("0:1:0", "COUNT >= 1"),
                       ([1, 1], "repeated"), ([], "non-empty"), ([1, float("nan")], "finite")):
        with pytest.raises(StudyError, match=words):
            parse_axis("speed", bad)


def test_grid_points_are_the_cartesian_product_in_c_order():
    g = grid()
    assert g.shape == (3, 2) and g.size == 6
    assert g.points() == [{"x": x, "y": y} for x in (0.0, 1.0, 2.0) for y in (10.0, 20.0)]
    assert all(g.point(i) == p for i, p in enumerate(g.points()))


def test_evaluate_grid_labels_results_by_grid_and_extra_dims():
    ds = evaluate_grid(quadratic, grid(), variables=VARIABLES, coords=COORDS, progress=False)
    assert ds["f"].dims == ("x", "y") and ds["g"].dims == ("x", "y", "component")
    x, y = np.meshgrid(ds["x"].values, ds["y"].values, indexing="ij")
    np.testing.assert_array_equal(ds["f"].values, x * x + y)
    np.testing.assert_array_equal(ds["g"].sel(component="xy").values, x * y)


def test_interrupted_grid_resumes_without_recomputing(tmp_path):
    path = tmp_path / "grid.nc"
    first = Interrupting(limit=4)
    with pytest.raises(KeyboardInterrupt, match="4 of 6 points saved"):
        evaluate_grid(first, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert not path.exists() and journal_path(path).exists()
    assert len(journal_path(path).read_text().splitlines()) == 1 + 4  # header + one line per finished point
    second = Interrupting()
    ds = evaluate_grid(second, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert second.calls == 2  # only the missing points
    reference = evaluate_grid(quadratic, grid(), variables=VARIABLES, coords=COORDS, progress=False)
    np.testing.assert_array_equal(ds["f"].values, reference["f"].values)
    np.testing.assert_array_equal(ds["g"].values, reference["g"].values)
    assert path.exists() and not journal_path(path).exists()
    third = Interrupting()
    again = evaluate_grid(third, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert third.calls == 0  # a finished grid is read back
    np.testing.assert_array_equal(again["f"].values, reference["f"].values)


@pytest.mark.parametrize("damage", ["drop a variable", "fewer points"])
def test_finished_grid_cut_down_by_hand_is_recomputed(tmp_path, capsys, damage):
    """A finished grid file of this fingerprint without one of its variables, or with fewer points, is computed
    again: before, the first ended the run in a traceback (KeyError) and the second was shown as the grid."""
    import xarray as xr

    path = tmp_path / "grid.nc"
    reference = evaluate_grid(quadratic, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    saved = xr.load_dataset(path, engine="h5netcdf")
    saved = saved.drop_vars("g") if damage == "drop a variable" else saved.isel(x=slice(0, 2))
    path.unlink()
    saved.to_netcdf(path, engine="h5netcdf")
    capsys.readouterr()
    counted = Interrupting()
    ds = evaluate_grid(counted, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert counted.calls == 6 and "grid.nc lacks variables or points: recomputing 6 points" in capsys.readouterr().err
    for name in VARIABLES:
        np.testing.assert_array_equal(ds[name].values, reference[name].values)
        np.testing.assert_array_equal(xr.load_dataset(path, engine="h5netcdf")[name].values, reference[name].values)


def test_finished_grid_whose_values_were_edited_is_recomputed(tmp_path, capsys):
    """A finished grid file of this fingerprint, complete, whose values were changed afterwards (by hand, or
    damaged): the fingerprint covers what determines the values, not the values, so it was reused and shown.
    The digest of the values saved beside them tells; an untouched file is still reused."""
    import xarray as xr

    path = tmp_path / "grid.nc"
    reference = evaluate_grid(quadratic, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    capsys.readouterr()
    counted = Interrupting()
    evaluate_grid(counted, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert counted.calls == 0 and "reusing grid.nc" in capsys.readouterr().err
    saved = xr.load_dataset(path, engine="h5netcdf")
    saved["f"].values[1, 0] += 1.0
    path.unlink()
    saved.to_netcdf(path, engine="h5netcdf")
    counted = Interrupting()
    ds = evaluate_grid(counted, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert counted.calls == 6
    assert "grid.nc's values differ from the digest saved with them (edited or damaged): recomputing 6 points" \
        in capsys.readouterr().err
    for name in VARIABLES:
        np.testing.assert_array_equal(ds[name].values, reference[name].values)
    # NaN values (an unstable point's norm) of any bits are reused too
    odd_nan = np.frombuffer(np.array([0xFFF8000000000001], dtype="<u8").tobytes(), dtype="<f8")[0]

    def with_nan(point):
        return {"f": odd_nan if point["x"] == 1.0 else 1.0, "g": [math.nan, 0.0, -0.0]}

    other = tmp_path / "nan.nc"
    evaluate_grid(with_nan, grid(), variables=VARIABLES, coords=COORDS, path=other, progress=False)
    counted = Interrupting()
    again = evaluate_grid(counted, grid(), variables=VARIABLES, coords=COORDS, path=other, progress=False)
    assert counted.calls == 0 and np.isnan(again["f"].values[1]).all()


def test_grid_file_that_is_a_folder_is_refused_before_computing(tmp_path):
    path = tmp_path / "grid.nc"
    path.mkdir()
    counted = Interrupting()
    with pytest.raises(StudyError, match="grid.nc: is a folder, where this grid's results are to be saved"):
        evaluate_grid(counted, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert counted.calls == 0 and path.is_dir() and not list(path.iterdir())


def test_a_line_cut_short_is_recomputed_and_a_foreign_journal_refused(tmp_path):
    path = tmp_path / "grid.nc"
    with pytest.raises(KeyboardInterrupt):
        evaluate_grid(Interrupting(limit=3), grid(), variables=VARIABLES, path=path, coords=COORDS, progress=False)
    with open(journal_path(path), "a") as f:
        f.write('{"index": 5, "result": {"f": 1')  # a crash in the middle of a write
    counter = Interrupting()
    evaluate_grid(counter, grid(), variables=VARIABLES, coords=COORDS, path=path, progress=False)
    assert counter.calls == 3
    with pytest.raises(KeyboardInterrupt):
        evaluate_grid(Interrupting(limit=1), grid(), variables=VARIABLES, coords=COORDS, path=tmp_path / "b.nc",
                      progress=False)
    other = Grid.from_axes({"x": "0:2:3", "y": [10.0, 30.0]})
    with pytest.raises(StudyError, match="different grid"):
        evaluate_grid(quadratic, other, variables=VARIABLES, coords=COORDS, path=tmp_path / "b.nc", progress=False)
    header = json.loads(journal_path(tmp_path / "b.nc").read_text().splitlines()[0])["header"]
    assert header["grid"] == {"x": [0.0, 1.0, 2.0], "y": [10.0, 20.0]}


@pytest.mark.dask
def test_dask_local_cluster_gives_the_same_grid(tmp_path):
    distributed = pytest.importorskip("distributed")
    reference = evaluate_grid(quadratic, grid(), variables=VARIABLES, coords=COORDS, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        ds = evaluate_grid(quadratic, grid(), variables=VARIABLES, coords=COORDS, scheduler=cluster.scheduler_address,
                           path=tmp_path / "grid.nc", progress=False, chunk=2)
    np.testing.assert_array_equal(ds["f"].values, reference["f"].values)
    np.testing.assert_array_equal(ds["g"].values, reference["g"].values)


def test_unreachable_scheduler_is_a_clear_error(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("sawblade.grid.CONNECT_TIMEOUT", "1s")
    with pytest.raises(StudyError, match="cannot connect"):
        evaluate_grid(quadratic, grid(), variables=VARIABLES, coords=COORDS, scheduler="tcp://127.0.0.1:9",
                      progress=False)


def test_reusable_heap_raises_and_restores_glibc_thresholds(monkeypatch):
    """On a dask worker (MALLOC_TRIM_THRESHOLD_ set by the nanny) a chunk runs with glibc's roomy
    thresholds, and the worker's own are put back after it, also when the chunk fails."""
    import sawblade.grid as grid_module

    calls = []

    class FakeLibc:
        def mallopt(self, parameter, value):
            calls.append(("mallopt", parameter, value))
            return 1

        def malloc_trim(self, pad):
            calls.append(("malloc_trim", pad))
            return 1

    monkeypatch.setattr(grid_module.sys, "platform", "linux")
    monkeypatch.setattr(grid_module.ctypes, "CDLL", lambda name: FakeLibc())
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    monkeypatch.delenv("MALLOC_MMAP_THRESHOLD_", raising=False)
    with pytest.raises(RuntimeError):
        with grid_module._reusable_heap():
            assert calls == [("mallopt", -3, 32 * 2 ** 20), ("mallopt", -1, 64 * 2 ** 20)]
            raise RuntimeError("a failing point")
    assert calls[2:] == [("mallopt", -1, 65536), ("mallopt", -3, 128 * 1024), ("malloc_trim", 0)]
    # a plain process (no such variable) is left alone
    calls.clear()
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_")
    with grid_module._reusable_heap():
        pass
    assert calls == []
