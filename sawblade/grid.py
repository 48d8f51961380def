"""Cartesian grids of study parameters, evaluated point by point, saved as they finish.

A :class:`Grid` is the Cartesian product of named value lists (``speed`` x
``eta``, ``tension`` x ``load.0.value``...). :func:`evaluate_grid` calls a
function at every point, in this process or on a dask.distributed cluster,
and appends each finished point to a journal file (one JSON line per point,
flushed and synced) next to the NetCDF file it finally writes. Run the same
grid again after an interruption and only the missing points are computed;
a finished grid is read back from its NetCDF file without recomputing.

Saved points are tied to what made them: the journal's header and the NetCDF
file's attributes hold a fingerprint (:func:`fingerprint`, a sha256 of
canonical JSON) of the grid, the declared results, the settings, an
``identity`` the caller gives (the normalised study, the controllers'
matrices...) and the code's version (:func:`sawblade.version.code_version`: the
package version and a digest of its source files). Anything else is recomputed, and
standard error says what changed. While a grid runs its output is locked
(:class:`OutputLock`, ``fcntl.flock``): a second run into the same file is
refused instead of writing the same journal.

The function is any picklable callable ``evaluate(point) -> {name: array}``
(dask ships it to its workers with cloudpickle once). Its results are
labelled by the grid's dimensions followed by the dimensions it declares.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import itertools
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .bounds import MAX_COUNT, MAX_GRID_POINTS, brief
from .optional import write_netcdf
from .errors import StudyError
from .progress import check_progress

__all__ = ["Grid", "parse_axis", "evaluate_grid", "journal_path", "lock_path", "fingerprint", "array_digest",
           "OutputLock", "describe_changes", "canonical"]

JOURNAL_SUFFIX = ".partial.jsonl"
LOCK_SUFFIX = ".lock"
#: changed keys named in a message, at most
NAMED_CHANGES = 4
#: how long to wait for a dask scheduler to answer
CONNECT_TIMEOUT = "20s"
#: tasks per worker thread when :func:`evaluate_grid` chooses the chunk: enough that the last tasks
#: balance the workers, few enough that dask's per-task cost (scheduling, shipping each result: about
#: 8 ms a task on a 2-core machine running the scheduler too) stays small beside points of tens of ms
TASKS_PER_THREAD = 8


def parse_axis(name, spec):
    """Values of one grid axis.

    Parameters
    ----------
    name : str
        The parameter, for messages.
    spec : str, number or sequence of numbers
        ``"START:STOP:COUNT"`` (equally spaced, both ends included), a list of
        values, or one value.

    Returns
    -------
    numpy.ndarray
        One-dimensional, finite, without repeats.

    Raises
    ------
    StudyError
        Naming the parameter and the value.
    """
    if isinstance(spec, str):
        parts = spec.split(":")
        try:
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        except (ValueError, IndexError):
            raise StudyError(f"{name} = {brief(spec)}: expected 'START:STOP:COUNT' (COUNT an integer >= 1) "
                             "or a list of values") from None
        if len(parts) != 3 or count < 1:
            raise StudyError(f"{name} = {brief(spec)}: expected 'START:STOP:COUNT' with COUNT >= 1")
        if count > MAX_COUNT:
            raise StudyError(f"{name} = {brief(spec)}: COUNT = {count}; allowed range is [1, {MAX_COUNT}]")
        if count == 1 and start != stop:   # linspace would keep START alone, STOP dropped without a word
            raise StudyError(f"{name} = {brief(spec)}: COUNT = 1 keeps START = {start:g} alone and drops "
                             f"STOP = {stop:g} (allowed: COUNT in [2, {MAX_COUNT}], or one value: START:START:1 or "
                             "a number)")
        values = np.linspace(start, stop, count)
    else:
        try:
            values = np.atleast_1d(np.asarray(spec, dtype=float))
        except (TypeError, ValueError):
            raise StudyError(f"{name} = {brief(spec)}: expected 'START:STOP:COUNT' or a list of numbers") from None
        if values.size > MAX_COUNT:   # a list's or an array's
            raise StudyError(f"{name}: {values.size} values; allowed: at most {MAX_COUNT}")
    if values.ndim != 1 or values.size == 0:
        raise StudyError(f"{name} = {brief(spec)}: expected a non-empty list of numbers")
    if not np.all(np.isfinite(values)):
        raise StudyError(f"{name} = {brief(spec)}: values must be finite")
    if np.unique(values).size != values.size:
        raise StudyError(f"{name} = {brief(spec)}: repeated values")
    return values


@dataclass(frozen=True)
class Grid:
    """The Cartesian product of named parameter values.

    Attributes
    ----------
    names : tuple of str
        Parameters in order (study names: ``speed``, ``tension``, ``eta``,
        ``load.0.value``, ``blade.thickness``...).
    values : tuple of numpy.ndarray
        Their values (SI); the last name varies fastest.
    """

    names: tuple
    values: tuple

    def __post_init__(self):
        # built directly too (not only by from_axes): mismatched or repeated names, an empty or NaN axis and
        # a product of millions of points ended in a traceback, a wrong dataset or an allocation far later
        names, values = self.names, self.values
        if isinstance(names, str) or not isinstance(names, (list, tuple)) or not names:
            raise StudyError(f"Grid names = {brief(names)}: expected a non-empty tuple of parameter names "
                             "(('speed', 'tension'))")
        if isinstance(values, (str, dict)) or not isinstance(values, (list, tuple)) or len(values) != len(names):
            raise StudyError(f"Grid values = {brief(values)}: expected a tuple of {len(names)} value list(s), one "
                             f"for each of names = {brief(tuple(names))}")
        for name in names:
            if not isinstance(name, str):
                raise StudyError(f"Grid names = {brief(tuple(names))}: {brief(name)} is not a parameter name (a str)")
        if len(set(names)) != len(names):
            raise StudyError(f"Grid names = {brief(tuple(names))}: a parameter is listed twice")
        for name, axis in zip(names, values):
            if isinstance(axis, str):
                raise StudyError(f"{name} = {brief(axis)}: expected a list of numbers (Grid.from_axes parses "
                                 "'START:STOP:COUNT')")
        arrays = tuple(parse_axis(name, axis) for name, axis in zip(names, values))   # each at most MAX_COUNT
        points = math.prod(axis.size for axis in arrays)
        if points > MAX_GRID_POINTS:
            raise StudyError(f"Grid: {points} points; allowed: at most {MAX_GRID_POINTS}")
        object.__setattr__(self, "names", tuple(names))
        object.__setattr__(self, "values", arrays)

    @classmethod
    def from_axes(cls, axes):
        """A grid from ``{name: spec}`` (see :func:`parse_axis`), in the mapping's order."""
        if not axes:
            raise StudyError("a grid needs at least one parameter")
        names = tuple(axes)
        return cls(names, tuple(parse_axis(n, axes[n]) for n in names))

    @property
    def shape(self):
        return tuple(v.size for v in self.values)

    @property
    def size(self):
        return math.prod(self.shape)

    def point(self, index):
        """``{name: value}`` of the point with flat (C order) ``index``."""
        return {n: float(v[i]) for n, v, i in zip(self.names, self.values, np.unravel_index(index, self.shape))}

    def points(self):
        """Every point in flat order."""
        return [dict(zip(self.names, map(float, p))) for p in itertools.product(*self.values)]

    def describe(self):
        """JSON-ready description: ``{name: [values]}`` (exact floats)."""
        return {n: [float(x) for x in v] for n, v in zip(self.names, self.values)}


def journal_path(path):
    """The journal kept next to the NetCDF file ``path`` while its grid is computed."""
    path = Path(path)
    return path.with_name(path.name + JOURNAL_SUFFIX)


def lock_path(path):
    """The lock file held next to the NetCDF file ``path`` while its grid is computed."""
    path = Path(path)
    return path.with_name(path.name + LOCK_SUFFIX)


def canonical(value):
    """``value`` as JSON-ready data: tuples as lists, numpy scalars and arrays as numbers and lists."""
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, np.ndarray):
        return canonical(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, complex):
        return [value.real, value.imag]
    return str(value)


def fingerprint(value):
    """A stable hash of JSON-ready data: the sha256 of its canonical JSON (sorted keys, exact floats).

    Tuples count as lists and numpy values as plain numbers, so equal data
    gives the same fingerprint in any process and session.
    """
    text = json.dumps(canonical(value), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def array_digest(*arrays):
    """The sha256 of arrays' shapes and float64 bytes (a controller's ``A, B, C, D``...)."""
    digest = hashlib.sha256()
    for array in arrays:
        a = np.ascontiguousarray(np.asarray(array, dtype=float))
        digest.update(json.dumps(list(a.shape)).encode())
        digest.update(a.astype("<f8", copy=False).tobytes())
    return digest.hexdigest()


class OutputLock:
    """An exclusive lock on a file for as long as a run writes its output (``with OutputLock(path, what):``).

    ``fcntl.flock`` on ``path`` (created, holding the holder's process id), not
    waiting: when another process holds it, :class:`StudyError` names the lock
    file and ``what``. The operating system releases the lock when its holder
    exits, however it ends, so a lock left by a dead process never blocks; the
    file itself is removed on a normal release. Where ``fcntl`` does not exist
    (Windows) nothing is locked.
    """

    def __init__(self, path, what="another sawblade run is writing this output"):
        self.path, self.what = Path(path), what
        self._fd = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as error:  # a folder of that name, no permission
                raise StudyError(f"{self.path}: cannot be made this output's lock file ({error.strerror or error}); "
                                 "remove it or choose another output") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 64).decode(errors="replace").strip()
                os.close(fd)
                raise StudyError(f"{self.path} is locked: {self.what}"
                                 + (f" (process {holder})" if holder else "")
                                 + "; wait for it to finish, or choose another output") from None
            try:  # the file may have been removed by its last holder between open and flock: lock the new one
                if os.fstat(fd).st_ino == os.stat(self.path).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd
        return self

    def __exit__(self, *exc):
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.path)  # still held: nobody else has it open locked
            os.close(self._fd)
            self._fd = None
        return False


def _changes(old, new, path=()):
    """Dotted paths at which two JSON-ready values differ (a list, at most the leaves that differ)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in list(old) + [k for k in new if k not in old]:
            if key not in old or key not in new:
                out.append(path + (key,))
            else:
                out += _changes(old[key], new[key], path + (key,))
        return out
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        out = []
        for k, (a, b) in enumerate(zip(old, new)):
            out += _changes(a, b, path + (str(k),))
        return out
    return [] if canonical(old) == canonical(new) else [path]


def describe_changes(old, new):
    """``"study changed (blade.thickness)"``: what differs between two grid headers, for messages."""
    if not isinstance(old, dict):
        return "the saved header is unreadable"
    groups = {}
    for path in _changes(old, new):
        if not path or path[0] == "fingerprint":
            continue
        if path[0] == "identity" and len(path) > 1:
            if path[1] == "controllers" and len(path) > 2:
                what, rest = f"controller {path[2]!r}", path[3:]
            else:
                what, rest = path[1], path[2:]
        elif path[0] == "version":
            what, rest = "sawblade version", ()
        elif path[0] == "grid":
            what, rest = "grid", path[1:2]
        else:
            what, rest = "options", path[:2]
        detail = ".".join(rest)
        groups.setdefault(what, [])
        if detail and detail not in groups[what]:
            groups[what].append(detail)
    if not groups:
        return "the saved header differs"
    details = []
    for what, keys in groups.items():
        if keys:
            shown = ", ".join(keys[:NAMED_CHANGES]) + (", ..." if len(keys) > NAMED_CHANGES else "")
            details.append(f"{what}: {shown}" if len(groups) > 1 else shown)
    return " and ".join(groups) + " changed" + (f" ({'; '.join(details)})" if details else "")


def _entry_shapes(variables, coords):
    """The shape of each result beyond the grid's dimensions, where the coordinates give it (else None)."""
    coords = coords or {}
    out = {}
    for name, dims in variables.items():
        out[name] = tuple(len(coords[d]) for d in dims) if all(d in coords for d in dims) else None
    return out


def _numbers(value):
    """True for a number or nested lists of numbers (JSON's NaN and Infinity included; no bool, no string)."""
    if isinstance(value, list):
        return all(_numbers(v) for v in value)
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _valid_result(result, shapes):
    """A journal line's result, checked against the declared variables and shapes; None when it does not fit."""
    if not isinstance(result, dict) or set(result) != set(shapes):
        return None
    for name, shape in shapes.items():
        value = result[name]
        if not _numbers(value):
            return None
        try:
            array = np.asarray(value, dtype=float)
        except ValueError:  # ragged lists
            return None
        if shape is not None and array.shape != shape:
            return None
    return result


class _Journal:
    """Append-only record of finished points: a header line, then one line per point.

    Lines that cannot be read (cut short by a crash, garbage, a result of the
    wrong shape or type, an index outside the grid) are skipped, so their
    points are computed again; a last line cut short is ended before the next
    line is appended.
    """

    def __init__(self, path, header, size, shapes, stale="refuse"):
        self.path = Path(path)
        self.header = header
        self.done = {}
        self.skipped = 0
        self.discarded = None  # why an existing journal was not resumed
        fresh = True
        if self.path.exists() and not self.path.is_file():
            raise StudyError(f"{self.path}: is not a file, where this grid's journal is kept (a folder, device or "
                             "pipe); remove it or choose another output")
        if self.path.exists():
            fresh = not self._read(size, shapes, stale)
        if fresh:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w") as f:
                f.write(json.dumps({"header": header}) + "\n")
                f.flush()
                os.fsync(f.fileno())
        else:
            self._terminate_last_line()
        self._file = open(self.path, "a")

    def _read(self, size, shapes, stale):
        """Read an existing journal; True when it is resumed."""
        with open(self.path, "rb") as f:
            lines = f.read().decode("utf-8", errors="replace").splitlines()
        try:
            header = json.loads(lines[0])["header"]
            if not isinstance(header, dict):
                raise TypeError
        except (IndexError, ValueError, KeyError, TypeError):
            if stale == "refuse":
                raise StudyError(f"{self.path}: not a sawblade grid journal (delete it to start afresh)") from None
            self.discarded = f"{self.path.name}: its header is unreadable"
            return False
        if header.get("fingerprint") != self.header["fingerprint"]:
            changes = describe_changes(header, self.header)
            if stale == "refuse":
                raise StudyError(f"{self.path}: this journal belongs to a different grid or study ({changes}); "
                                 "delete it or choose another output to start afresh")
            self.discarded = f"{changes} since {self.path.name}"
            return False
        for line in lines[1:]:
            try:
                entry = json.loads(line)
                index = entry["index"]
                if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < size:
                    raise TypeError
                result = _valid_result(entry["result"], shapes)
                if result is None:
                    raise TypeError
            except (ValueError, KeyError, TypeError, RecursionError):
                self.skipped += 1  # that point is computed again
                continue
            self.done[index] = result
        return True

    def _terminate_last_line(self):
        """End a last line cut short by a crash, so that the next line starts on its own."""
        with open(self.path, "rb+") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return
            f.seek(-1, os.SEEK_END)
            if f.read(1) != b"\n":
                f.write(b"\n")
                f.flush()
                os.fsync(f.fileno())

    def write(self, index, result):
        self._file.write(json.dumps({"index": int(index), "result": result}) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.done[int(index)] = result

    def close(self):
        self._file.close()


def _plain(result):
    """``{name: nested lists}`` of floats (inf and nan allowed)."""
    return {k: np.asarray(v, dtype=float).tolist() for k, v in result.items()}


def _evaluate_chunk(evaluate, chunk):
    """Runs on a dask worker: one BLAS thread per worker process (workers are the parallelism), and a
    heap that keeps the per-point temporaries (:func:`_reusable_heap`)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"), _reusable_heap():
        return [(index, _plain(evaluate(point))) for index, point in chunk]


#: glibc's ``mallopt`` parameters
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: the thresholds glibc's own adjustment reaches on 64-bit Linux (mmap threshold at most 32 MiB, trim
#: threshold twice that)
_ROOMY_MMAP, _ROOMY_TRIM = 32 * 2 ** 20, 64 * 2 ** 20


@contextlib.contextmanager
def _reusable_heap():
    """Let glibc reuse freed temporaries while a chunk of grid points runs on a dask worker.

    dask's nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``.
    Setting any such parameter also freezes glibc's mmap threshold at
    128 KiB, so every temporary array above that size (a 200 x 200 complex
    array is 625 KiB) is mapped and unmapped anew, its pages faulted in each
    time: the robustness grid ran 2.5 times slower on such a worker than in a
    plain process, mostly in system time. For the chunk the thresholds are set
    to what glibc's dynamic adjustment would reach; afterwards the worker's
    own values are restored and the heap trimmed. Nothing changes where that
    variable is not set or the C library is not glibc.
    """
    mallopt = None
    if sys.platform.startswith("linux") and "MALLOC_TRIM_THRESHOLD_" in os.environ:
        try:
            libc = ctypes.CDLL("libc.so.6")
            mallopt, trim = libc.mallopt, libc.malloc_trim
            before = (int(os.environ["MALLOC_TRIM_THRESHOLD_"]),
                      int(os.environ.get("MALLOC_MMAP_THRESHOLD_", 128 * 1024)))
        except (OSError, AttributeError, ValueError):
            mallopt = None
    if mallopt is None:
        yield
        return
    mallopt(_M_MMAP_THRESHOLD, _ROOMY_MMAP)
    mallopt(_M_TRIM_THRESHOLD, _ROOMY_TRIM)
    try:
        yield
    finally:
        mallopt(_M_TRIM_THRESHOLD, before[0])
        mallopt(_M_MMAP_THRESHOLD, before[1])
        trim(0)


def _client(scheduler):
    try:
        import distributed
    except ImportError:
        raise StudyError("--scheduler needs dask.distributed: pip install 'sawblade[dask]'") from None
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    try:
        return distributed.Client(scheduler, timeout=CONNECT_TIMEOUT), True
    except (OSError, TimeoutError) as exc:
        raise StudyError(f"--scheduler {scheduler!r}: cannot connect to a dask scheduler there ({exc})") from None
    except Exception as exc:  # a server that is not a dask scheduler: its reply decoded as dask's protocol fails
        raise StudyError(f"--scheduler {scheduler!r}: the server there did not answer as a dask scheduler "
                         f"({type(exc).__name__} reading its reply); expected the address of a running "
                         "dask scheduler") from None


def evaluate_grid(evaluate, grid, *, variables, coords=None, path=None, scheduler=None, progress=None,
                  chunk=None, attrs=None, description="grid", identity=None, info=None, stale="refuse", log=None,
                  labels=None):
    """Evaluate ``evaluate`` at every point of ``grid``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(point) -> {name: array_like}`` with ``point = {parameter: value}``.
        Picklable (cloudpickle) when a scheduler is given.
    grid : Grid
    variables : dict
        ``{name: dims}``: the dimensions each result has beyond the grid's
        (``()`` for a scalar per point).
    coords : dict, optional
        Coordinates of those extra dimensions, ``{dim: values}``.
    path : path, optional
        NetCDF file for the result. While the grid runs, finished points are
        kept in ``journal_path(path)`` and ``lock_path(path)`` is locked (a
        second run into the same file is refused); an existing journal for
        the same grid is resumed, an existing finished file is read back, in
        both cases only when its fingerprint is this call's.
    scheduler : str or distributed.Client, optional
        A dask.distributed scheduler address (``tcp://host:8786``) or client;
        default: this process.
    progress : bool, optional
        A progress bar on standard error (default: when standard error is a
        terminal or ``path`` is given).
    chunk : int, optional
        Points per dask task; default: about :data:`TASKS_PER_THREAD` tasks
        per worker thread (balance against dask's per-task cost).
    attrs : dict, optional
        Attributes of the dataset (settings); they are part of the fingerprint,
        so a journal made with other settings is not resumed.
    description : str
        Label of the progress bar.
    identity : dict, optional
        JSON-ready data of whatever else determines the results (the
        normalised study, controllers' settings and matrix digests...): part
        of the fingerprint, and named in the message when it changes.
    info : dict, optional
        Attributes of the dataset that do not determine it (where the study
        was read from): not part of the fingerprint.
    stale : {"refuse", "recompute"}
        What to do with an existing journal of another fingerprint: refuse
        (:class:`StudyError`, the journal kept) or start afresh. A finished
        file of another fingerprint is always recomputed (and replaced when
        the grid is done).
    log : file, optional
        Where the messages about reused, resumed and recomputed points go
        (default: standard error).
    labels : dict, optional
        ``{name: attributes}`` of coordinates and variables (``units``,
        ``long_name``), saved with them in the file; like ``info``, not part
        of the fingerprint.

    Returns
    -------
    xarray.Dataset
        One variable per result, dimensions ``grid.names + variables[name]``.
    """
    check_progress(progress)
    if path is None:
        return _evaluate(evaluate, grid, variables, coords, None, scheduler, progress, chunk, attrs, description,
                         identity, info, stale, log, labels)
    if Path(path).is_dir():  # refused now: the results would be computed, then fail to replace it
        raise StudyError(f"{path}: is a folder, where this grid's results are to be saved (remove it or choose "
                         "another output)")
    with OutputLock(lock_path(path), f"another process is computing {Path(path).name}"):
        return _evaluate(evaluate, grid, variables, coords, Path(path), scheduler, progress, chunk, attrs,
                         description, identity, info, stale, log, labels)


def _header(grid, variables, coords, attrs, identity):
    from . import version

    header = {"grid": grid.describe(), "variables": {k: list(v) for k, v in variables.items()},
              "coords": canonical(coords or {}), "attrs": canonical(attrs), "identity": canonical(identity or {}),
              "version": version.code_version()}
    header["fingerprint"] = fingerprint(header)
    return header


def _saved_header(path):
    """``(dataset, header)`` of a finished grid file; the header is None when it has none or cannot be read."""
    import xarray as xr

    try:
        ds = xr.load_dataset(path, engine="h5netcdf")
    except Exception:  # a damaged or foreign file: recomputed and replaced  # noqa: BLE001
        return None, None
    try:
        header = json.loads(ds.attrs.get("grid_header", "null"))
    except (TypeError, ValueError):
        header = None
    return ds, header if isinstance(header, dict) else None


def _complete(ds, grid, variables, coords):
    """True when a saved grid file holds every variable with the dimensions and sizes this grid gives it (a file
    of this fingerprint cut down or with a variable removed by hand is recomputed, not shown or failed on)."""
    sizes = dict(zip(grid.names, grid.shape), **{k: len(v) for k, v in (coords or {}).items()})
    for name, dims in variables.items():
        wanted = tuple(grid.names) + tuple(dims)
        if name not in ds or ds[name].dims != wanted or any(ds.sizes[d] != sizes.get(d, ds.sizes[d]) for d in wanted):
            return False
    return True


def _data_digest(ds, variables):
    """The sha256 of a grid dataset's values (:func:`array_digest` of its variables, in order): saved beside
    them, so that a file whose values were edited or damaged is recomputed, not shown. NaN counts as one value
    whatever its bits (the file's fill value may come back as another NaN)."""
    parts = []
    for name in variables:
        values = np.asarray(ds[name].values, dtype=float)
        missing = np.isnan(values)
        parts += [np.where(missing, 0.0, values), missing]
    return array_digest(*parts)


def _evaluate(evaluate, grid, variables, coords, path, scheduler, progress, chunk, attrs, description, identity,
              info, stale, log, labels=None):
    import xarray as xr

    if stale not in ("refuse", "recompute"):
        raise ValueError(f"stale = {stale!r}: expected 'refuse' or 'recompute'")
    log = sys.stderr if log is None else log
    attrs = dict(attrs or {})
    header = _header(grid, variables, coords, attrs, identity)
    journal, changed = None, None
    if path is not None:
        if path.exists():
            ds, saved = _saved_header(path)
            same = saved is not None and saved.get("fingerprint") == header["fingerprint"]
            complete = same and _complete(ds, grid, variables, coords)
            if complete and ds.attrs.get("data_digest") == _data_digest(ds, variables):
                print(f"reusing {path.name}: nothing it depends on changed ({grid.size} points)", file=log)
                return _labelled(ds, labels)   # (a file saved before its labels were)
            changed = (f"{path.name} cannot be read or has no fingerprint" if saved is None else
                       f"{path.name}'s values differ from the digest saved with them (edited or damaged)" if complete
                       else f"{path.name} lacks variables or points" if same
                       else f"{describe_changes(saved, header)} since {path.name}")
        journal = _Journal(journal_path(path), header, grid.size, _entry_shapes(variables, coords), stale)
        done_before = len(journal.done)
        if journal.discarded is not None:
            print(f"{journal.discarded}: recomputing {grid.size} points", file=log)
        elif done_before or journal.skipped:
            print(f"resumed {done_before} of {grid.size} points from {journal.path.name}"
                  + (f" ({journal.skipped} unreadable lines recomputed)" if journal.skipped else "")
                  + (f"; {changed}" if changed else ""), file=log)
        elif changed:
            print(f"{changed}: recomputing {grid.size} points", file=log)
    done = dict(journal.done) if journal else {}
    todo = [i for i in range(grid.size) if i not in done]
    if progress is None:
        progress = path is not None or sys.stderr.isatty()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=grid.size, initial=len(done), desc=description, unit="pt", file=sys.stderr,
                   disable=not todo)

    def record(index, result):
        done[index] = result
        if journal:
            journal.write(index, result)
        if bar is not None:
            bar.update(1)

    try:
        if scheduler is None:
            for index in todo:
                record(index, _plain(evaluate(grid.point(index))))
        else:
            _run_distributed(evaluate, grid, todo, scheduler, chunk, record)
    except KeyboardInterrupt:
        if journal:
            raise KeyboardInterrupt(f"interrupted: {len(done)} of {grid.size} points saved in {journal.path}; "
                                    "run again to resume") from None
        raise
    finally:
        if bar is not None:
            bar.close()
        if journal:
            journal.close()

    data = {}
    for name, dims in variables.items():
        stacked = np.array([done[i][name] for i in range(grid.size)], dtype=float)
        data[name] = (grid.names + tuple(dims), stacked.reshape(grid.shape + stacked.shape[1:]))
    all_coords = dict(zip(grid.names, grid.values))
    all_coords.update(coords or {})
    ds = xr.Dataset(data, coords=all_coords, attrs={k: _attr(v) for k, v in {**attrs, **(info or {})}.items()})
    _labelled(ds, labels)
    if path is not None:
        ds.attrs["grid_header"] = json.dumps(header)
        ds.attrs["fingerprint"] = header["fingerprint"]
        ds.attrs["data_digest"] = _data_digest(ds, variables)
        write_netcdf(ds, path)
        journal_path(path).unlink()
    return ds


def _labelled(ds, labels):
    """``ds`` with the attributes ``labels`` (``{name: attributes}``) on those of its variables it has."""
    for name, attributes in (labels or {}).items():
        if name in ds.variables:
            ds[name].attrs.update(attributes)
    return ds


def _attr(value):
    """A NetCDF-storable attribute."""
    if isinstance(value, (str, int, float, np.integer, np.floating)):
        return value
    return json.dumps(value, default=str)


def _run_distributed(evaluate, grid, todo, scheduler, chunk, record):
    import distributed

    client, owned = _client(scheduler)
    try:
        if chunk is None:
            threads = max(1, sum(client.nthreads().values()))
            chunk = math.ceil(len(todo) / (TASKS_PER_THREAD * threads))
        chunk = max(1, int(chunk))
        [remote] = client.scatter([evaluate], broadcast=True, hash=False)  # no tokenising of a large object
        batches = [[(i, grid.point(i)) for i in todo[k:k + chunk]] for k in range(0, len(todo), chunk)]
        futures = [client.submit(_evaluate_chunk, remote, batch, pure=False) for batch in batches]
        try:
            for future in distributed.as_completed(futures):
                for index, result in future.result():
                    record(index, result)
        finally:
            client.cancel(futures)
    finally:
        if owned:
            client.close()
