"""Values with units to SI numbers.

A study file holds plain numbers, which are SI, or strings with a unit
(``"0.9 mm"``, ``"40 kN"``, ``"3000 ft/min"``) that :func:`to_si` converts with
pint. Nothing past the study file sees a unit object: the model works in SI
floats, and units are stated in docstrings and data attributes.
"""

from __future__ import annotations

import functools
import math
import re
import sys

from .bounds import MAX_UNIT_TEXT, brief
from .errors import StudyError

__all__ = ["to_si", "to_si_any", "registry", "describe_unit", "unit_label", "position_label"]

_REGISTRY = None

# What a quantity in each SI unit is, for messages; others are "a quantity in UNIT".
_DESCRIPTIONS = {
    "m": "a length",
    "kg": "a mass",
    "s": "a time",
    "N": "a force",
    "Pa": "a pressure",
    "m/s": "a speed",
    "Hz": "a frequency",
    "rad/s": "an angular frequency",
    "kg/m**3": "a density",
    "kg/m": "a mass per length",
    "kg/m**2": "a mass per area",
    "N/m": "a force per length",
    "N/m**2": "a force per area",
    "N/m**3": "a stiffness per area",
    "N*s/m": "a damping coefficient",
    "N*s/m**2": "a damping coefficient per length",
    "N*s/m**3": "a damping coefficient per area",
    "1": "a dimensionless number",
}

# A unit string must start with its number: "0.9 mm", not "mm".
_LEADING_NUMBER = re.compile(r"^\s*[-+]?(\d|\.\d)")
# A unit string is a number and a unit, nothing else: the number (with an exponent of at
# most four digits), then unit names joined by "*", "/" or spaces, each with an optional
# small integer power ("kN/m", "kg/m**3", "N s/m", "kN/m^2", "%"). No arithmetic,
# parentheses or nested powers reach pint ("9**9**9 m" would take it forever).
_WORD = r"(?:[A-Za-z\u00b5\u03bc\u03a9\u00b0_]+|%)(?:(?:\*\*|\^)[-+]?\d{1,2})?"
_QUANTITY = re.compile(r"\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d{1,4})?"
                       rf"(?:\s*{_WORD}(?:\s*[*/]\s*{_WORD}|\s+{_WORD})*)?\s*")


def registry():
    """The module's pint ``UnitRegistry``, created on first use.

    It computes with exact fractions, so that ``"0.9 mm"`` is the float
    nearest 0.9e-3 and ``"3000 ft/min"`` exactly 15.24 m/s. pint keeps its
    parsed definitions in the user's cache folder where it can write one.
    """
    global _REGISTRY
    if _REGISTRY is None:
        from fractions import Fraction

        pint = _import_pint()
        try:  # pint's own cache of its parsed definitions (the user's cache folder): 0.5 s -> 0.1 s
            _REGISTRY = pint.UnitRegistry(non_int_type=Fraction, cache_folder=":auto:")
        except Exception:  # noqa: BLE001 -- no writable cache folder, or a damaged cache: parse the definitions
            _REGISTRY = pint.UnitRegistry(non_int_type=Fraction)
    return _REGISTRY


def _import_pint():
    """``import pint`` without the dask it imports where dask is installed (``dask.base``, 0.2 s).

    pint looks for dask to let quantities wrap dask arrays; here units only
    turn a study file's strings into SI floats (:func:`sawblade.optional.hidden`).
    """
    from .optional import hidden

    pint = sys.modules.get("pint")
    if pint is not None:   # imported already: no look for dask (a scan of sys.modules) per value
        return pint
    with hidden("dask"):
        import pint
    return pint


def unit_label(unit):
    """A unit as labels and files show it: ``"kg/m^3"``, ``"N s/m^2"`` for pint's ``"kg/m**3"``, ``"N*s/m**2"``."""
    return unit.replace("**", "^").replace("*", " ")


def position_label(at):
    """A point on the blade as text shows it: ``"x = 0.3 m"``, or ``"(x, y) = (0.3, 0.02) m"`` on a plate.

    Parameters
    ----------
    at : float or (float, float)
        The position along the span ``x`` [m], or ``(x, y)`` [m] on a plate.

    Returns
    -------
    str

    >>> position_label(0.25), position_label((0.3, 0.02))
    ('x = 0.25 m', '(x, y) = (0.3, 0.02) m')
    """
    if isinstance(at, (int, float)) or getattr(at, "ndim", 1) == 0:
        return f"x = {float(at):g} m"
    return f"(x, y) = ({float(at[0]):g}, {float(at[1]):g}) m"


def describe_unit(unit):
    """A phrase for messages: ``"a length (m)"`` for ``"m"``, ``"a density (kg/m^3)"`` for ``"kg/m**3"``."""
    if unit == "1":
        return _DESCRIPTIONS["1"]
    return f"{_DESCRIPTIONS.get(unit, 'a quantity')} ({unit_label(unit)})"


def to_si(value, unit, key):
    """Convert a study-file value to a float in the SI unit ``unit``.

    Parameters
    ----------
    value : int, float or str
        A plain number (taken as already SI) or a string with a unit such as
        ``"0.9 mm"``.
    unit : str
        The SI unit to convert to, in pint's syntax (``"m"``, ``"N*s/m"``,
        ``"kg/m**3"``; ``"1"`` for a dimensionless number).
    key : str
        Dotted name of the value, used in messages (``"blade.thickness"``).

    Returns
    -------
    float
        The value in ``unit``.

    Raises
    ------
    StudyError
        For a value that is not a number or a string, a string that is not a
        number with a unit, an unknown unit, a quantity of another dimension,
        or a result that is NaN or infinite.

    Examples
    --------
    >>> from sawblade.units import to_si
    >>> to_si("0.9 mm", "m", "blade.thickness")
    0.0009
    >>> to_si(300, "N", "operation.tension")
    300.0

    An angular frequency given in cycles gets its factor 2 pi:

    >>> round(to_si("1 kHz", "rad/s", "actuator[0].bandwidth"), 3)
    6283.185

    and a frequency given as an angle per time loses it:

    >>> round(to_si("6283.185 rad/s", "Hz", "controller.sample_rate"), 3)
    1000.0
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise StudyError(f"{key} = {brief(value)}: expected a number")
    if isinstance(value, str):
        result = _convert(value, unit, key)
        if unit == "rad/s" and re.search(r"hz|hertz", value, re.IGNORECASE):
            # pint takes the radian as dimensionless, so "2 kHz" would become 2000 rad/s:
            # a frequency in cycles is 2 pi radians per cycle
            result *= 2.0 * math.pi
        elif unit == "Hz" and re.search(r"rad|rpm|rev|turn|cycle|deg", value, re.IGNORECASE):
            # likewise "1000 rad/s" would become 1000 Hz and "60 rpm" 6.28 Hz: an angle per time is in cycles
            # once divided by 2 pi radians per cycle
            result /= 2.0 * math.pi
    else:
        try:
            result = float(value)
        except OverflowError:  # an integer beyond 1.8e308 (10**400 written out)
            raise StudyError(f"{key} = {brief(value)}: must be a finite number (an integer beyond 1.8e308 is "
                             "not)") from None
    if not math.isfinite(result):
        raise StudyError(f"{key} = {value!r}: must be a finite number")
    return result


def to_si_any(value, units, key):
    """Convert a value to the first of several SI units whose dimension it has.

    Parameters
    ----------
    value : int, float or str
        As for :func:`to_si`; a plain number is taken in ``units[0]``.
    units : sequence of str
        The SI units allowed, in order of preference (``("N", "Pa")``).
    key : str
        Dotted name of the value, used in messages.

    Returns
    -------
    (float, str)
        The value and the unit it is in.

    Raises
    ------
    StudyError
        As :func:`to_si`; a quantity of none of the dimensions names them all.

    Examples
    --------
    >>> from sawblade.units import to_si_any
    >>> to_si_any("100 MPa", ("N", "Pa"), "operation.tension")
    (100000000.0, 'Pa')
    """
    if not isinstance(value, str):
        return to_si(value, units[0], key), units[0]
    errors = []
    for unit in units:
        try:
            return to_si(value, unit, key), unit
        except StudyError as error:
            errors.append(error)
    if all(str(e) == f"{key} = {value!r}: expected {describe_unit(u)}" for e, u in zip(errors, units)):
        raise StudyError(f"{key} = {value!r}: expected " + " or ".join(describe_unit(u) for u in units))
    raise errors[0]


@functools.lru_cache(maxsize=4096)   # a study edited point by point (a grid's disturbance position) repeats its values
def _convert(text, unit, key):
    if len(text) > MAX_UNIT_TEXT:
        raise StudyError(f"{key} = {brief(text)}: too long for a number with a unit (at most {MAX_UNIT_TEXT} "
                         "characters, such as '0.9 mm')")
    if not _LEADING_NUMBER.match(text):
        raise StudyError(f"{key} = {text!r}: expected a number, or a number with a unit such as '0.9 mm'")
    if not _QUANTITY.fullmatch(text):
        raise StudyError(f"{key} = {text!r}: cannot read this as a number with a unit (a number, then a unit "
                         "such as '0.9 mm', '40 kN/m', '7850 kg/m**3' or '3 N s/m')")
    ureg, pint = registry(), _import_pint()
    try:
        quantity = ureg.Quantity(text)
    except pint.UndefinedUnitError as error:
        names = ", ".join(repr(n) for n in getattr(error, "unit_names", ()) or ())
        raise StudyError(f"{key} = {text!r}: unknown unit {names}".rstrip()) from None
    except Exception:  # pint's parser raises assorted errors on malformed text
        raise StudyError(f"{key} = {text!r}: cannot read this as a number with a unit") from None
    target = ureg.dimensionless if unit == "1" else ureg.Unit(unit)
    if not isinstance(quantity, ureg.Quantity):  # a bare number
        quantity = ureg.Quantity(quantity)
    try:
        magnitude = quantity.to(target).magnitude
    except pint.DimensionalityError:
        raise StudyError(f"{key} = {text!r}: expected {describe_unit(unit)}") from None
    except Exception:  # offset units (degC) and the like
        raise StudyError(f"{key} = {text!r}: cannot convert this to {unit}") from None
    try:
        return float(magnitude)
    except OverflowError:
        raise StudyError(f"{key} = {text!r}: must be a finite number") from None
    except (TypeError, ValueError):
        raise StudyError(f"{key} = {text!r}: expected a number") from None
