"""Exceptions that separate bad input from numerical failure.

The command line maps :class:`StudyError` to exit status 2 and
:class:`NumericalError` to exit status 1.
"""

__all__ = ["StudyError", "NumericalError", "SawbladeWarning"]


class StudyError(ValueError):
    """A study file, a parameter or an argument is invalid.

    The message names the key, the offending value and the allowed range.
    """


class NumericalError(RuntimeError):
    """A computation failed for a numerical reason, stated in the message."""


class SawbladeWarning(UserWarning):
    """A result was computed but needs care (e.g. a speed above critical)."""
