"""Exceptions that separate bad input from numerical failure.

The command line maps :class:`StudyError` to exit status 2 and
:class:`NumericalError` to exit status 1. Every warning sawblade issues goes
through :func:`warn`, so that :func:`collecting` can keep them without
touching the warning filters.
"""

import contextlib
import threading
import warnings

__all__ = ["StudyError", "NumericalError", "SawbladeWarning", "warn", "collecting"]


class StudyError(ValueError):
    """A study file, a parameter or an argument is invalid.

    The message names the key, the offending value and the allowed range.
    """


class NumericalError(RuntimeError):
    """A computation failed for a numerical reason, stated in the message."""


class SawbladeWarning(UserWarning):
    """A result was computed but needs care (e.g. a speed above critical)."""


_COLLECTING = []             # the lists of the open collecting() blocks, innermost last (all threads)
_COLLECTING_LOCK = threading.Lock()


def warn(message, category=SawbladeWarning, stacklevel=1):
    """Issue a warning, or keep it in the innermost open :func:`collecting` block.

    Parameters
    ----------
    message : str or Warning
        As for :func:`warnings.warn`.
    category : type, optional
        A subclass of :class:`Warning` (default :class:`SawbladeWarning`).
    stacklevel : int, optional
        As for :func:`warnings.warn`: 1 is the caller of this function.
    """
    with _COLLECTING_LOCK:
        if _COLLECTING:
            _COLLECTING[-1].append((message, category))
            return
    warnings.warn(message, category, stacklevel=stacklevel + 1)


@contextlib.contextmanager
def collecting():
    """Keep the warnings :func:`warn` issues inside the block, instead of issuing them.

    Unlike :class:`warnings.catch_warnings`, this leaves the warning filters
    alone: leaving a ``catch_warnings`` block tells Python the filters
    changed, and that empties every module's record of the warnings it has
    shown, so that the next one is shown again although the default filter
    promises each once per location. Warnings issued by other libraries are
    not kept; numpy's floating-point ones are held by :func:`numpy.errstate`.
    The blocks are process-wide, as ``catch_warnings`` is: a warning issued
    by another thread while one is open goes to the innermost.

    Yields
    ------
    list of (message, category)
        The warnings issued inside the block, in order; :func:`warn` them
        again to issue them from the block's caller, or drop them.
    """
    said = []
    with _COLLECTING_LOCK:
        _COLLECTING.append(said)
    try:
        yield said
    finally:
        with _COLLECTING_LOCK:
            for k in range(len(_COLLECTING) - 1, -1, -1):
                if _COLLECTING[k] is said:
                    del _COLLECTING[k]
                    break
