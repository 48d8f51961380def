"""Output files are replaced whole or not at all: a writer that fails half way leaves the old file's bytes and no
temporary file behind (``sawblade.files.replacing``)."""

import errno
import os
from pathlib import Path

import numpy as np
import pytest

from sawblade import files
from sawblade.cli import main

from test_bad_input import BASE

OLD = b"the old file, which a failed write must leave as it is\n"


def _full_disk():
    return OSError(errno.ENOSPC, "No space left on device")


def _old_file(folder, name):
    path = Path(folder) / name
    path.write_bytes(OLD)
    return path


def _assert_untouched(path):
    assert path.read_bytes() == OLD


def _no_partial(folder):
    return [p.name for p in Path(folder).rglob("*") if files.PARTIAL_MARK in p.name] == []


class _Half:
    """A text file that takes half of what it is given, then finds the disk full."""

    def __init__(self, *args, **kwargs):
        self.stream = open(*args, **kwargs)

    def write(self, text):
        self.stream.write(text[: len(text) // 2])
        self.stream.flush()
        raise _full_disk()

    def read(self, *args):   # reading works: an output's check reads what it would replace
        return self.stream.read(*args)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stream.close()


@pytest.fixture
def half_text(monkeypatch):
    """Text files written through ``sawblade.files`` fail half way."""
    monkeypatch.setattr(files, "open", _Half, raising=False)


def _half_then_fail(path, *args, **kwargs):
    with open(path, "wb") as stream:
        stream.write(b"half of a new file")
    raise _full_disk()


def test_replacing_keeps_the_old_file_when_the_writer_fails(tmp_path):
    path = _old_file(tmp_path, "data.bin")
    with pytest.raises(OSError), files.replacing(path) as temporary:
        _half_then_fail(temporary)
    _assert_untouched(path)
    assert _no_partial(tmp_path)


def test_replacing_writes_a_new_file_with_the_usual_permissions_and_keeps_a_link(tmp_path):
    fresh = tmp_path / "new.txt"
    files.write_text(fresh, "new\n")
    assert fresh.read_text() == "new\n"
    umask = os.umask(0)
    os.umask(umask)
    assert fresh.stat().st_mode & 0o777 == 0o666 & ~umask
    target = _old_file(tmp_path, "target.txt")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    files.write_text(link, "through the link\n")
    assert link.is_symlink() and target.read_text() == "through the link\n"
    assert _no_partial(tmp_path)


def test_export_json_and_header_keep_the_old_file(tmp_path, half_text):
    import control

    from sawblade.control.discrete import discretise, export_c_header, export_json

    K = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    out = _old_file(tmp_path, "K.json")
    with pytest.raises(OSError):
        export_json(K, out, "rate", {})
    _assert_untouched(out)
    header = _old_file(tmp_path, "K.h")
    with pytest.raises(OSError):
        export_c_header(discretise(K, 1000.0), header)
    _assert_untouched(header)
    assert _no_partial(tmp_path)


def test_report_keeps_the_old_page(tmp_path, half_text):
    from sawblade.report import Report

    page = _old_file(tmp_path, "report.html")
    report = Report("a study")
    report.section("one").text("some text")
    with pytest.raises(OSError):
        report.write(page)
    _assert_untouched(page)
    assert _no_partial(tmp_path)


def test_figure_keeps_the_old_file_and_a_name_without_suffix_is_png(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure

    from sawblade.plots import save

    plain = tmp_path / "figure"
    save(matplotlib.figure.Figure(), plain)
    assert plain.read_bytes().startswith(b"\x89PNG")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, path, **kw: _half_then_fail(path))
    figure = _old_file(tmp_path, "campbell.png")
    with pytest.raises(OSError):
        save(matplotlib.figure.Figure(), figure)
    _assert_untouched(figure)
    assert _no_partial(tmp_path)


def test_netcdf_keeps_the_old_file(tmp_path, monkeypatch):
    import xarray as xr

    from sawblade.optional import write_netcdf

    ds = xr.Dataset({"x": ("i", np.arange(3.0))})
    good = tmp_path / "good.nc"
    write_netcdf(ds, good)
    assert xr.open_dataset(good, engine="h5netcdf")["x"].values.tolist() == [0.0, 1.0, 2.0]
    monkeypatch.setattr(xr.Dataset, "to_netcdf", lambda self, path, **kw: _half_then_fail(path))
    data = _old_file(tmp_path, "sweep.nc")
    with pytest.raises(OSError):
        write_netcdf(ds, data)
    _assert_untouched(data)
    assert _no_partial(tmp_path)


def test_command_with_a_full_disk_keeps_the_old_outputs(tmp_path, monkeypatch, capsys):
    """``sweep --out --plot`` and ``design --out``: one line naming the option, the old files as they were."""
    import matplotlib.figure
    import xarray as xr

    study = tmp_path / "study.toml"
    study.write_text(BASE)
    nc, png = tmp_path / "sweep.nc", tmp_path / "sweep.png"
    assert main(["sweep", str(study), "--over", "speed=0:10:3", "--out", str(nc), "--plot", str(png)]) == 0
    before = {p: p.read_bytes() for p in (nc, png)}
    monkeypatch.setattr(xr.Dataset, "to_netcdf", lambda self, path, **kw: _half_then_fail(path))
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, path, **kw: _half_then_fail(path))
    capsys.readouterr()
    assert main(["sweep", str(study), "--over", "speed=0:10:3", "--out", str(nc), "--plot", str(png)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--out" in err and "No space left" in err, err
    assert {p: p.read_bytes() for p in (nc, png)} == before
    K = _old_file(tmp_path, "K.json")
    monkeypatch.setattr(files, "open", _Half, raising=False)
    assert main(["design", str(study), "--out", str(K)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--out" in err, err
    _assert_untouched(K)
    assert _no_partial(tmp_path)
