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


_OPEN = threading.local()     # .blocks: the lists of this thread's open collecting() blocks, innermost last


def _blocks():
    if not hasattr(_OPEN, "blocks"):
        _OPEN.blocks = []
    return _OPEN.blocks


def warn(message, category=SawbladeWarning, stacklevel=1):
    """Issue a warning, or keep it in this thread's innermost open :func:`collecting` block.

    Parameters
    ----------
    message : str or Warning
        As for :func:`warnings.warn`.
    category : type, optional
        A subclass of :class:`Warning` (default :class:`SawbladeWarning`).
    stacklevel : int, optional
        As for :func:`warnings.warn`: 1 is the caller of this function.
    """
    blocks = _blocks()
    if blocks:
        blocks[-1].append((message, category))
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
    A block keeps only its own thread's warnings (``catch_warnings`` takes
    every thread's): one that another thread issues meanwhile, a worker's or
    another computation's, is issued as usual, never kept as this block's or
    dropped with it.

    Yields
    ------
    list of (message, category)
        The warnings issued inside the block, in order; :func:`warn` them
        again to issue them from the block's caller, or drop them.
    """
    said = []
    blocks = _blocks()
    blocks.append(said)
    try:
        yield said
    finally:
        for k in range(len(blocks) - 1, -1, -1):
            if blocks[k] is said:
                del blocks[k]
                break
