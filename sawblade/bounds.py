"""Bounds on the sizes a study file or a command may ask for.

Every size that allocates memory or time in proportion (numbers of terms, of
sweep values, grid points, frequencies, modes; file sizes; nesting depth) is
checked against these before anything is allocated, and the message states the
bound. They are generous for real studies (the largest example uses 40 x 8 plate
terms and 121-point sweeps) and small enough that a mistyped value fails at once
instead of exhausting memory.
"""

from __future__ import annotations

import math
import numbers

from .errors import StudyError

__all__ = ["MAX_TERMS", "MAX_PLATE_TERMS", "MAX_MODES", "MAX_COUNT", "MAX_GRID_POINTS", "MAX_FREQUENCIES",
           "MAX_ITEMS", "MAX_LIST", "MAX_TIME_STEPS", "MAX_FILE_BYTES", "MAX_DATA_BYTES", "MAX_DEPTH", "MAX_UNIT_TEXT",
           "MAX_ORDER", "MAX_ENTRY", "MAX_RAMP_SECONDS", "EXTREME_DECADES", "MIN_RATE", "MAX_RATE", "MAX_ACTUATOR_DAMPING",
           "LOWEST_HZ", "HIGHEST_HZ", "check_size", "check_number", "check_kind", "check_flag",
           "check_bisection_tolerance", "check_within_grid", "brief", "read_prefix", "read_bounded",
           "CORES_VARIABLE", "usable_cores", "blas_threads", "limit_blas_threads", "in_threads"]

#: a number farther than this from 1 (decades, either way) is what an overflow of the model is blamed on, and
#: the farthest a gain, noise or actuator constant may lie: products of a few such numbers stay within doubles
EXTREME_DECADES = 100
#: the slowest and fastest rate [rad/s] of an actuator's or sensor's dynamics (natural frequency, bandwidth):
#: 1e10 rad/s lies beyond the fastest sample rate (1e9 Hz) and any blade mode; a pole faster or slower than
#: these sets a stiffness spread in the plant that its Riccati equations and responses cannot resolve
MIN_RATE, MAX_RATE = 1e-3, 1e10
#: the largest damping ratio of a second-order actuator: its poles then lie 4 zeta^2 = 4e6 apart
MAX_ACTUATOR_DAMPING = 1e3
#: the frequency range [Hz] of a frequency response: beyond 1e9 Hz (the fastest sample rate) s^2 of the
#: response's terms overflows near 1e154 Hz and the curve ended there silently
LOWEST_HZ, HIGHEST_HZ = 1e-6, 1e9
#: terms of a string or beam (degrees of freedom of the span)
MAX_TERMS = 400
#: terms_x * terms_y of a plate
MAX_PLATE_TERMS = 2500
#: modes asked for (``--modes``, ``modes = ...``)
MAX_MODES = 1000
#: values of one sweep or grid axis, samples of a search, points of a root locus
MAX_COUNT = 20001
#: points of a Cartesian grid (all axes together)
MAX_GRID_POINTS = 100000
#: frequencies of a frequency response
MAX_FREQUENCIES = 100000
#: time steps of one simulation (a speed ramp's, a sampled loop's fine steps), refused above before anything is
#: allocated
MAX_TIME_STEPS = 1_000_000
#: tables of one array section ([[load]], [[sensor]]...)
MAX_ITEMS = 1000
#: entries of a list in a study file (profiles, modal ratios, weights' coefficients)
MAX_LIST = 10000
#: size of a study file [bytes]
MAX_FILE_BYTES = 1 << 20
#: size of a data file read beside it (K.json, a measured response) [bytes]
MAX_DATA_BYTES = 64 << 20
#: nesting of tables and arrays in a study file
MAX_DEPTH = 16
#: characters of a value with a unit ("0.9 mm")
MAX_UNIT_TEXT = 64
#: states of a controller read from K.json
MAX_ORDER = 5000
#: the longest speed ramp, and hold after it [s] (a study's [ramp], ``simulate --ramp`` and ``--hold``): far beyond
#: any start-up, and beyond what the time step allows (refused as given, not as too many time steps)
MAX_RAMP_SECONDS = 1e4
#: the largest magnitude of an entry of a matrix read from K.json (its schedule's too): beyond it the closed
#: loop's products overflow
MAX_ENTRY = 1e100


def check_size(key, value, low, high):
    """``value`` if it is an integer in ``[low, high]``, else a :class:`StudyError` stating the range.

    Parameters
    ----------
    key : str
        Name of the size in messages (``"--modes"``, ``"discretisation.terms"``).
    value : int
        The size.
    low, high : int
        The allowed range (inclusive).
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise StudyError(f"{key} = {brief(value)}: expected an integer in [{low}, {high}]")
    if not low <= value <= high:
        raise StudyError(f"{key} = {brief(value)}: allowed range is [{low}, {high}]")
    return value


def check_within_grid(grid, low, high, what, name):
    """Refuse speeds from ``low`` to ``high`` [m/s] that leave a schedule's grid speeds ``grid``.

    Outside its grid a schedule holds its end designs (:data:`sawblade.control.schedule.RULE`, what an
    exported controller does when the measured speed strays), but none was designed or certified there: a
    ramp that runs beyond the grid would judge the loop at speeds the schedule does not cover, without a
    word. ``what`` names the ramp in the message (``"ramp.speed = '0:60:10'"``), ``name`` the schedule
    (``"[[controller]] 'S'"``, ``"controller K.json"``).

    Parameters
    ----------
    grid : sequence of float
        The schedule's grid speeds [m/s], increasing.
    low, high : float
        The ramp's first and last speed [m/s], either way round.
    what, name : str
        The ramp and the schedule, as the message names them.

    Raises
    ------
    StudyError
        One line naming the ramp's speeds, the grid's range and the two ways out.
    """
    first, last = float(grid[0]), float(grid[-1])
    slack = 1e-9 * max(1.0, abs(first), abs(last))
    low, high = min(low, high), max(low, high)
    if low < first - slack or high > last + slack:
        raise StudyError(f"{what}: its speeds {low:g} to {high:g} m/s leave the grid of the speed-scheduled {name} "
                         f"({first:g} to {last:g} m/s), beyond which its gains are held at the end designs, never "
                         f"designed or certified there (allowed: ramp speeds within [{first:g}, {last:g}] m/s; or "
                         "extend the schedule's grid, at = [...])")


def check_number(key, value, low=-math.inf, high=math.inf, *, low_open=False, high_open=False, why=None,
                 unit=None):
    """Return ``float(value)`` if it is finite and within the range, else raise.

    Parameters
    ----------
    key : str
        Dotted name of the quantity, used in the message (``"blade.thickness"``).
    value : float
        The value to check.
    low, high : float
        Bounds of the allowed range.
    low_open, high_open : bool
        Whether the bound itself is excluded.
    why : str, optional
        The reason for the range, added to the message in parentheses.
    unit : str, optional
        The SI unit of ``value`` as messages show it (``"kg/m^3"``), after the value and the range: a value
        given in other units (``"7.85 g/cm^3"``) is checked, and named, in SI.

    Raises
    ------
    StudyError
        If the value is not a real number, is NaN or infinite, or is out of range.

    Notes
    -----
    :func:`sawblade.blade.check_range` is this function.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):   # numpy's bool is not a numbers.Real
        raise StudyError(f"{key} = {brief(value)}: expected a number")
    value = float(value)
    if not math.isfinite(value):
        bounded = f" in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}" \
            if math.isfinite(low) or math.isfinite(high) else ""
        raise StudyError(f"{key} = {value}: must be a finite number{bounded}")
    below = value <= low if low_open else value < low
    above = value >= high if high_open else value > high
    if below or above:
        left = "(" if low_open else "["
        right = ")" if high_open or high == math.inf else "]"
        reason = f" ({why})" if why else ""
        shown = f" {unit}" if unit else ""
        raise StudyError(f"{key} = {value:g}{shown}: allowed range is {left}{low:g}, {high:g}{right}{shown}{reason}")
    return value


def check_bisection_tolerance(name, value):
    """``float(value)`` if it is a bisection's relative tolerance, a number in ``[1e-15, 0.1]``, else a one-line
    :class:`StudyError` naming ``name``: before, NaN or a negative one ended a bisection at once (its result only to
    the scan's spacing) and 0 could bisect for ever once the bracket's ends were neighbouring doubles."""
    return check_number(name, value, 1e-15, 0.1)


def check_kind(name, value, what, *markers):
    """``value`` if it has every attribute in ``markers``, else a :class:`StudyError` naming what was expected.

    The objects of higher layers are recognised by what they carry (a lower module cannot import their
    class), so that a wrong object fails where it enters with one line, not with an ``AttributeError``
    from deep inside.

    Parameters
    ----------
    name : str
        The argument's name in messages (``"model"``).
    value : object
        The argument.
    what : str
        What it must be, with where to get one (``"a ParametricSystem (sawblade.build_model(...))"``).
    *markers : str
        Attributes every such object has.
    """
    if not all(hasattr(value, marker) for marker in markers):
        raise StudyError(f"{name} must be {what}; got {type(value).__name__}")
    return value


def check_flag(name, value, *, none=False, title=False):
    """``value`` if it is a flag: ``True`` or ``False`` (numpy's bools too), else a one-line :class:`StudyError`.

    Before, any object stood for a flag by its truth (``h2_norm(P, modal="no")`` took the modal route): a
    mistyped option acted as True without a word.

    Parameters
    ----------
    name : str
        The argument's name in messages (``"modal"``).
    value : bool
        The argument.
    none : bool
        ``None`` is allowed too (a default decided later: ``progress=None``, a bar for long runs).
    title : bool
        A string is allowed too (a progress bar's title).

    Returns
    -------
    bool, None or str
        ``value``, a numpy bool as a Python one.
    """
    if value is True or value is False or (none and value is None) or (title and isinstance(value, str)):
        return value
    if type(value).__module__ == "numpy" and type(value).__name__ in ("bool_", "bool"):
        return bool(value)
    allowed = "True or False" + (", None" if none else "") + (" or a title (a str)" if title else "")
    raise StudyError(f"{name} = {brief(value)}: expected {allowed}")


def brief(value, limit=60):
    """``repr(value)`` on one line (a system's repr spans several), shortened to about ``limit`` characters."""
    text = repr(value)
    if "\n" in text:
        text = " ".join(text.split())
    if len(text) > limit:
        text = text[:limit - 15] + f"... ({len(text)} characters)"
    return text


def read_prefix(path, limit):
    """The first ``limit + 1`` bytes of a file (so that a longer one shows), never waiting for a writer.

    A named pipe with no writer would block :func:`open` for ever (``sawblade modes FIFO`` hung): it is opened
    without blocking, then read as usual, so that a pipe with a writer (``/dev/stdin`` of ``... < study.toml``)
    gives its text and one without reads as empty. Raises what :func:`open` and reading raise (``OSError``).
    """
    import os

    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        os.set_blocking(fd, True)
    except OSError:  # pragma: no cover - a file that cannot be set blocking is read as it is
        pass
    with os.fdopen(fd, "rb") as stream:
        return stream.read(limit + 1)


def read_bounded(path, what, limit=None):
    """The bytes of a data file, at most ``limit`` (default :data:`MAX_DATA_BYTES`) read.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        The kind of file, for the messages (``"controller file (K.json)"``).

    Raises
    ------
    StudyError
        For a path that is not one, a folder, a missing or unreadable file, or one over the limit (naming it).
    """
    import os

    limit = MAX_DATA_BYTES if limit is None else limit
    try:
        path = os.fspath(path)
    except TypeError:
        raise StudyError(f"{brief(path)}: expected the path of a {what} (a str or os.PathLike)") from None
    try:
        raw = read_prefix(path, limit)
    except IsADirectoryError:
        raise StudyError(f"{path}: is a folder, not a {what}") from None
    except FileNotFoundError:
        raise StudyError(f"{path}: no such {what}") from None
    except OSError as error:
        raise StudyError(f"{path}: cannot read the {what} ({error.strerror or error})") from None
    if len(raw) > limit:
        raise StudyError(f"{path}: too large for a {what} (allowed: at most {limit} bytes)")
    return raw


#: the environment variable that holds a process's threads to fewer cores than it may run on
CORES_VARIABLE = "SAWBLADE_CORES"


def usable_cores():
    """The number of cores this process may run on and spread its threads over.

    Its CPU affinity (all cores where that is not known), or fewer where the
    environment variable ``SAWBLADE_CORES`` says so: a campaign gives each of
    its worker processes its share of the cores this way, since threads beyond
    a process's share only compete with the other workers for the same cores.

    Raises
    ------
    StudyError
        For a ``SAWBLADE_CORES`` that is not an integer of at least 1.
    """
    import os

    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    value = os.environ.get(CORES_VARIABLE)
    if value is None:
        return cores
    try:
        share = int(value)
    except ValueError:
        share = 0
    if share < 1:
        raise StudyError(f"{CORES_VARIABLE} = {value!r}: expected an integer, at least 1")
    return min(share, cores)


def blas_threads():
    """The BLAS thread count in force in this process (the least of its BLAS libraries'; 1 if none is found)."""
    from threadpoolctl import threadpool_info

    counts = [pool["num_threads"] for pool in threadpool_info() if pool.get("user_api") == "blas"]
    return min(counts) if counts else 1


def limit_blas_threads():
    """Limit BLAS to ``SAWBLADE_BLAS_THREADS`` threads (default 1), from now on.

    The matrices here are small (tens to a few hundred states): threads buy
    little and, on a shared machine, cost up to 40x (measured). numpy and
    scipy each bring their own OpenBLAS, and a limit reaches only the libraries
    loaded when it is set, so scipy's is loaded first. The ``sawblade``
    command calls it once the study file is read (a bad file's error does not
    wait for scipy); a script calls it first thing. 0 lifts the limit.

    Returns
    -------
    threadpoolctl.threadpool_limits
        As a context manager it puts the earlier limits back on exit.

    Raises
    ------
    StudyError
        For a ``SAWBLADE_BLAS_THREADS`` that is not an integer.
    """
    import os

    import scipy.linalg  # noqa: F401  (loads scipy's OpenBLAS, so that the limit covers it)
    from threadpoolctl import threadpool_limits

    value = os.environ.get("SAWBLADE_BLAS_THREADS", "1")
    try:
        count = int(value)
    except ValueError:
        count = -1
    if count < 0:   # before, a negative count lifted the limit as 0 does, without a word
        raise StudyError(f"SAWBLADE_BLAS_THREADS = {value!r}: expected an integer, at least 0 (0 lifts the limit)")
    return threadpool_limits(limits=count, user_api="blas") if count > 0 else threadpool_limits(limits=None)


def in_threads(function, items, workers=None):
    """``[function(item) for item in items]``, the items in threads at once, the BLAS threads shared out.

    For independent LAPACK-bound calls (LAPACK releases the GIL): each runs as
    it would alone, so the results are those of one call after another.
    ``workers`` defaults to one per usable core, at most one per item; with one
    worker the items run in turn in this thread.
    """
    items = list(items)
    workers = max(1, min(int(usable_cores() if workers is None else workers), len(items)))
    if workers == 1:
        return [function(item) for item in items]
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import threadpool_limits

    with threadpool_limits(max(1, blas_threads() // workers)), ThreadPoolExecutor(workers) as pool:
        return list(pool.map(function, items))
