"""The parts of a study: frozen, validated specifications of what a study file asks for.

Each is built by :mod:`.parse` from its table, with every key checked and SI units.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..blade import BASES, LOAD_UNITS, MAX_LOAD, check_range
from ..bounds import (HIGHEST_HZ, LOWEST_HZ, MAX_COUNT, MAX_FREQUENCIES, MAX_MODES, MAX_RAMP_SECONDS, MAX_RATE, brief,
                      check_bisection_tolerance, check_flag, check_number)
from ..errors import StudyError
from ..units import unit_label

__all__ = ["Analysis", "SweepSpec", "ConvergeSpec", "FrequencyResponseSpec", "load_unit", "integer", "Robustness",
           "Campaign", "GridSpec", "SynthesisSpec", "LimitSpec", "RampSpec", "KEYS", "SECTIONS", "ARRAY_SECTIONS",
           "transducer_unit", "RAMP_DISTURBANCES", "ACTUATOR_MODEL_KEYS", "check_actuator_keys",
           "MAX_SEED", "RAMP_AMOUNTS", "check_limit_over", "check_limit_range", "check_limit_search",
           "check_ramp_amount", "check_ramp_disturbance"]

SECTIONS = ("blade", "material", "operation", "discretisation", "stress", "damping", "load", "guide", "end", "actuator",
            "sensor", "disturbance", "controller", "analysis", "robustness", "placement", "ramp")
ARRAY_SECTIONS = ("load", "guide", "end", "actuator", "sensor", "disturbance")

BLADE_UNITS = {"span": "m", "width": "m", "thickness": "m"}
MATERIAL_UNITS = {"youngs_modulus": "Pa", "density": "kg/m**3", "poisson_ratio": "1"}
OPERATION_UNITS = {"tension": "N", "speed": "m/s", "eta": "1", "xi": "1"}
OPERATION_ALIASES = tuple(OPERATION_UNITS)  # "speed" means "operation.speed"

KEYS = {
    "blade": ("model", "span", "width", "thickness"),
    "material": tuple(MATERIAL_UNITS),
    "operation": tuple(OPERATION_UNITS),
    "discretisation": ("basis", "terms"),
    "load": ("kind", "value", "at", "region", "components", "edge"),
    "stress": ("tilt", "crown", "tensioning", "profile"),
    "damping": ("rayleigh", "modal", "structural"),
    "guide": ("at", "model", "pad", "stiffness", "length", "rotation", "k_R"),
    "end": ("at", "model", "k_T", "k_R"),
    "actuator": ("at", "model", "natural_frequency", "damping_ratio", "force_constant", "bias_current", "gap",
                 "arrangement", "drive", "bandwidth", "inductance", "resistance", "force_limit", "current_limit"),
    "sensor": ("at", "measures", "gain", "bandwidth", "noise", "range"),
    "disturbance": ("at", "kind"),
    "analysis": ("modes", "error_estimate", "mode_shapes", "band_tolerance", "sweep", "converge", "frequency_response"),
    "analysis.sweep": ("over", "start", "stop", "count", "modes"),
    "analysis.converge": ("terms", "bases", "modes"),
    "analysis.frequency_response": ("input", "output", "lowest_hz", "highest_hz", "points", "measured", "fit_modes"),
    "robustness": ("controllers", "margin", "nugap", "peak_gain", "certify", "grid", "synthesis", "limit"),
    "robustness.limit": ("title", "over", "lower", "upper", "tolerance", "samples", "locus", "margin", "convergence"),
    "robustness.grid": ("title", "over"),
    "robustness.synthesis": ("title", "controller", "over", "values"),
    "ramp": ("title", "speed", "hold", "controllers", "disturbance", "intensity", "amplitude", "modes", "seed"),
}

PLATE_EDGES = ("cutting", "back")
GUIDE_MODELS = ("constraint", "springs")
STRESS_KEYS = ("tilt", "crown", "tensioning")
TRANSDUCER_UNITS = {
    "actuator": {"natural_frequency": "rad/s", "damping_ratio": "1", "force_constant": "N*m**2/A**2",
                 "bias_current": "A", "gap": "m", "arrangement": "text", "drive": "text", "bandwidth": "rad/s",
                 "inductance": "H", "resistance": "ohm", "force_limit": "N", "current_limit": "A"},
    "sensor": {"gain": "1", "bandwidth": "rad/s", "noise": "1", "range": "measured"},
}


#: the actuator keys that only some models use: (model, drive) pairs, drive None for any (the README's table)
ACTUATOR_MODEL_KEYS = {
    **dict.fromkeys(("natural_frequency", "damping_ratio"), (("second_order", None),)),
    **dict.fromkeys(("force_constant", "bias_current", "gap", "arrangement", "drive"), (("electromagnet", None),)),
    "bandwidth": (("electromagnet", "current"),),
    **dict.fromkeys(("inductance", "resistance"), (("electromagnet", "voltage"),)),
}


def check_actuator_keys(label, table):
    """Refuse a key of an ``[[actuator]]`` table that its ``model`` (and ``drive``) does not use: a
    ``natural_frequency`` without ``model = "second_order"`` would be ignored, the actuator an ideal force."""
    model, drive = table.get("model", "force"), table.get("drive", "current")
    if model not in ("force", "second_order", "electromagnet") or drive not in ("current", "voltage"):
        return  # refused by name as the actuator is made
    for key in table:
        uses = ACTUATOR_MODEL_KEYS.get(key)
        if uses is None or any(model == m and d in (None, drive) for m, d in uses):
            continue
        wanted = " and ".join(f"model = {m!r}" + ("" if d is None else f" with drive = {d!r}") for m, d in uses)
        this = f"model = {model!r}" + (f", drive = {drive!r}" if model == "electromagnet" else "")
        raise StudyError(f"{label}.{key}: only an actuator with {wanted} has it (this one has {this}; the keys "
                         "of each model: the README's actuator table)")


def transducer_unit(unit, table):
    """The SI unit of a transducer key: ``"measured"`` is the sensor's quantity, m or m/s."""
    if unit != "measured":
        return unit
    return "m/s" if table.get("measures") == "velocity" else "m"

REQUIRED = object()


def load_unit(kind, geometry="point", name="load"):
    """SI unit of a load's ``value``.

    Parameters
    ----------
    kind : {"spring", "damper", "follower", "mass", "feed"}
        The load's kind.
    geometry : {"point", "length", "area"}
        A point load, a load per length (a beam's region or whole span, a
        plate's edge) or per area (a plate's region or whole surface).
    name : str
        The load in messages (``"load[0]"``).

    Returns
    -------
    str
        For instance ``"N/m"`` for a point spring, ``"N*s/m**2"`` for a damper
        distributed along a beam.
    """
    try:
        return LOAD_UNITS[geometry][kind]
    except KeyError:
        where = {"point": "at a point", "area": "over an area", "length": "along a length"}.get(geometry, geometry)
        if kind == "feed":
            raise StudyError(f"{name}.kind = 'feed': a feed traction acts on edge = 'cutting' only (this one acts "
                             f"{where})") from None
        raise StudyError(f"{name}.kind = {kind!r}: no such load acts {where}") from None


# -- analysis -----------------------------------------------------------------
def integer(key, value, low=None, high=None):
    """``value`` if it is an integer within ``[low, high]`` (either bound optional), else a StudyError."""
    span = f" (allowed range is [{low}, {high}])" if low is not None and high is not None else ""
    if isinstance(value, bool) or not isinstance(value, int):
        raise StudyError(f"{key} = {brief(value)}: expected an integer{span}")
    if low is not None and value < low:
        raise StudyError(f"{key} = {brief(value)}: must be an integer >= {low}{span}")
    if high is not None and value > high:
        raise StudyError(f"{key} = {brief(value)}: allowed range is [{'-inf' if low is None else low}, {high}]")
    return value


@dataclass(frozen=True)
class SweepSpec:
    """One ``[[analysis.sweep]]``: eigenvalues over a parameter.

    Parameters
    ----------
    over : str
        Dotted path of a numeric parameter (:meth:`Study.numeric_parameters`).
    start, stop : float
        Ends of the sweep in the parameter's SI unit (:meth:`Study.parameter_units`).
    count : int
        Number of values, >= 2, evenly spaced.
    modes : int, optional
        Modes to track (the analysis' ``modes`` when omitted).
    name : str
        Key used in messages.
    """

    over: str
    start: float
    stop: float
    count: int = 51
    modes: int | None = None
    name: str = "analysis.sweep"

    def __post_init__(self):
        object.__setattr__(self, "start", check_range(f"{self.name}.start", self.start))
        object.__setattr__(self, "stop", check_range(f"{self.name}.stop", self.stop))
        integer(f"{self.name}.count", self.count, 2, MAX_COUNT)
        if self.modes is not None:
            integer(f"{self.name}.modes", self.modes, 1, MAX_MODES)

    @property
    def values(self):
        """The swept values, ``numpy.linspace(start, stop, count)``."""
        import numpy as np

        return np.linspace(self.start, self.stop, self.count)


@dataclass(frozen=True)
class ConvergeSpec:
    """``[analysis.converge]``: results against the number of terms.

    Parameters
    ----------
    terms : (int, int)
        Smallest and largest number of terms, ``1 <= A < B <= MAX_COMPARED_TERMS`` (267: the reference has
        about 1.5 B terms, at most :data:`~sawblade.bounds.MAX_TERMS`).
    bases : tuple of str
        Basis families to compare (``"polynomial"``, ``"sine"``).
    modes : int, optional
        Modes to compare (the analysis' ``modes`` when omitted).
    """

    terms: tuple[int, int]
    bases: tuple[str, ...] = BASES
    modes: int | None = None

    def __post_init__(self):
        key = "analysis.converge"
        terms = self.terms
        if isinstance(terms, (str, bytes)) or not hasattr(terms, "__len__") or len(terms) != 2:
            raise StudyError(f"{key}.terms = {terms!r}: expected [A, B]")
        from ..convergence import MAX_COMPARED_TERMS   # the reference has about 1.5 B terms, at most MAX_TERMS

        a = integer(f"{key}.terms[0]", terms[0], 1, MAX_COMPARED_TERMS)
        b = integer(f"{key}.terms[1]", terms[1], 1, MAX_COMPARED_TERMS)
        if not a < b:
            raise StudyError(f"{key}.terms = [{a}, {b}]: A must be less than B")
        object.__setattr__(self, "terms", (a, b))
        bases = tuple(self.bases)
        if not bases:
            raise StudyError(f"{key}.bases = []: give at least one of {', '.join(map(repr, BASES))}")
        for k, basis in enumerate(bases):
            if basis not in BASES:
                raise StudyError(f"{key}.bases[{k}] = {basis!r}: allowed values are {', '.join(map(repr, BASES))}")
        if len(set(bases)) != len(bases):
            raise StudyError(f"{key}.bases = {list(bases)!r}: a basis is listed twice")
        object.__setattr__(self, "bases", bases)
        if self.modes is not None:
            integer(f"{key}.modes", self.modes, 1, MAX_MODES)

    @property
    def term_counts(self):
        """``range(A, B + 1)``."""
        return range(self.terms[0], self.terms[1] + 1)


@dataclass(frozen=True)
class FrequencyResponseSpec:
    """``[analysis.frequency_response]``: from one actuator to one sensor.

    Parameters
    ----------
    lowest_hz, highest_hz : float
        Frequency range [Hz], ``1e-6 <= lowest < highest <= 1e9``.
    input : int
        Actuator index (``[[actuator]]`` counting from 0).
    output : int
        Sensor index.
    points : int
        Number of frequencies, >= 2 (logarithmically spaced).
    measured : str or None
        A measured response (CSV, see :func:`sawblade.validation.read_frequency_response`),
        relative to the study file: overlaid on the model's Bode plot.
    fit_modes : int
        Fit the damping ratios of this many lowest stationary modes to the
        measurement (:func:`sawblade.validation.fit_modal_damping`); 0: no fit.
    """

    lowest_hz: float
    highest_hz: float
    input: int = 0
    output: int = 0
    points: int = 400
    measured: str | None = None
    fit_modes: int = 0

    def __post_init__(self):
        key = "analysis.frequency_response"
        integer(f"{key}.input", self.input, 0)
        integer(f"{key}.output", self.output, 0)
        integer(f"{key}.points", self.points, 2, MAX_FREQUENCIES)
        integer(f"{key}.fit_modes", self.fit_modes, 0, MAX_MODES)
        if self.fit_modes and self.measured is None:
            raise StudyError(f"{key}.fit_modes = {self.fit_modes}: needs a measured response (measured = \"file.csv\")")
        for name in ("lowest_hz", "highest_hz"):
            object.__setattr__(self, name, check_range(
                f"{key}.{name}", getattr(self, name), LOWEST_HZ, HIGHEST_HZ,
                why="1e9 Hz is the fastest sample rate; a range of 1e300 Hz lost the curve past 1e154 Hz"))
        if not self.lowest_hz < self.highest_hz:
            raise StudyError(f"{key}: lowest_hz = {self.lowest_hz:g} must be less than"
                             f" highest_hz = {self.highest_hz:g}")


@dataclass(frozen=True)
class Analysis:
    """``[analysis]``: what ``sawblade run`` computes.

    Parameters
    ----------
    modes : int
        Modes to report, >= 1.
    error_estimate : bool
        Whether to estimate the discretisation error (a run with more terms).
    mode_shapes : int
        Mode shapes to plot, >= 0.
    sweeps : tuple of SweepSpec
        Parameter sweeps.
    converge : ConvergeSpec, optional
        A convergence study.
    frequency_response : FrequencyResponseSpec, optional
        A frequency response.
    band_tolerance : float
        Relative error estimate below which a mode counts as converged: the
        report's figures shade the frequencies above the band of such modes
        and designs acting there are flagged (default 1e-3).
    """

    modes: int = 6
    error_estimate: bool = True
    mode_shapes: int = 4
    band_tolerance: float = 1e-3
    sweeps: tuple[SweepSpec, ...] = ()
    converge: ConvergeSpec | None = None
    frequency_response: FrequencyResponseSpec | None = None

    def __post_init__(self):
        integer("analysis.modes", self.modes, 1, MAX_MODES)
        integer("analysis.mode_shapes", self.mode_shapes, 0, MAX_MODES)
        if not isinstance(self.error_estimate, bool):
            raise StudyError(f"analysis.error_estimate = {self.error_estimate!r}: expected true or false")
        tol = self.band_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 1e-14 <= tol <= 0.1:
            raise StudyError(f"analysis.band_tolerance = {brief(tol)}: expected a number in [1e-14, 0.1]")
        object.__setattr__(self, "band_tolerance", float(tol))
        object.__setattr__(self, "sweeps", tuple(self.sweeps))


def _text(key, value):
    """``value`` if it is a string, else a :class:`StudyError`."""
    if not isinstance(value, str):
        raise StudyError(f"{key} = {brief(value)}: expected a string")
    return value


def _texts(key, values):
    """``tuple(values)`` if it is a list or tuple of strings, else a :class:`StudyError`."""
    if isinstance(values, (str, dict)) or not isinstance(values, (list, tuple)):
        raise StudyError(f"{key} = {brief(values)}: expected a list of names")
    for k, value in enumerate(values):
        _text(f"{key}[{k}]", value)
    return tuple(values)


def check_limit_over(name, over, given=None):
    """``over`` if a stability limit may be searched over it (it enters the model affinely: an operation
    parameter or ``load.K.value``), else a :class:`StudyError` showing ``given`` (``over`` if None)."""
    if not isinstance(over, str) or (over not in OPERATION_ALIASES and not re.fullmatch(r"load\.\d+\.value", over)):
        raise StudyError(f"{name}.over = {(over if given is None else given)!r}: a stability limit is searched over a "
                         f"parameter that enters the model affinely ({', '.join(OPERATION_ALIASES)} or load.K.value)")
    return over


def check_limit_range(name, lower, upper):
    """``(lower, upper)`` as floats if both are finite and ``upper > lower``, else a :class:`StudyError`."""
    lower, upper = check_number(f"{name}.lower", lower), check_number(f"{name}.upper", upper)
    if not upper > lower:
        raise StudyError(f"{name}.upper = {upper:g}: must exceed lower = {lower:g}")
    return lower, upper


def check_limit_search(name, tolerance, samples, locus, margin):
    """``(tolerance, samples, locus, margin)`` of a ``[[robustness.limit]]`` if each is in its range, else a
    :class:`StudyError` naming the key: tolerance in [1e-15, 0.1] (:func:`~sawblade.bounds.check_bisection_tolerance`:
    below, the bracket would reach neighbouring doubles and never narrow further), samples in [2, MAX_COUNT],
    locus 0 or in [2, MAX_COUNT], margin in [0, MAX_RATE] 1/s."""
    tolerance = check_bisection_tolerance(f"{name}.tolerance", tolerance)   # the narrowing's own range
    samples = integer(f"{name}.samples", samples, 2, MAX_COUNT)
    locus = integer(f"{name}.locus", locus, 0, MAX_COUNT)
    if locus == 1:
        raise StudyError(f"{name}.locus = 1: a root locus needs at least 2 points (0 for none)")
    margin = check_number(f"{name}.margin", margin)
    if not 0.0 <= margin <= MAX_RATE:  # a decay faster than the fastest pole a transducer may have: none has it
        raise StudyError(f"{name}.margin = {margin:g}: allowed range is [0, {MAX_RATE:g}] 1/s")
    return float(tolerance), samples, locus, margin


# -- the study ----------------------------------------------------------------
@dataclass(frozen=True)
class GridSpec:
    """One ``[[robustness.grid]]``: closed-loop measures over a Cartesian grid.

    Attributes
    ----------
    title : str
        Section title in the report.
    names : tuple of str
        Parameters (study names; ``speed`` rather than ``operation.speed``).
    values : tuple of numpy.ndarray
        Their values (SI).
    """

    title: str
    names: tuple
    values: tuple

    def __post_init__(self):
        # built directly too (robustness_grid's callers): the Grid's checks, names and values as a Grid holds them
        _text("robustness.grid.title", self.title)
        grid = self.grid()
        object.__setattr__(self, "names", grid.names)
        object.__setattr__(self, "values", grid.values)

    def grid(self):
        """The :class:`~sawblade.grid.Grid`."""
        from ..grid import Grid

        return Grid(self.names, self.values)


@dataclass(frozen=True)
class SynthesisSpec:
    """One ``[[robustness.synthesis]]``: design at each value, analyse at every value."""

    title: str
    controller: str
    over: str
    values: tuple
    name: str = "robustness.synthesis"

    def __post_init__(self):
        from ..grid import parse_axis

        for key in ("title", "controller", "over"):
            _text(f"{self.name}.{key}", getattr(self, key))
        if isinstance(self.values, str):
            raise StudyError(f"{self.name}.values = {brief(self.values)}: expected a list of numbers")
        values = parse_axis(f"{self.name}.values", self.values)   # at most MAX_COUNT
        object.__setattr__(self, "values", tuple(float(v) for v in values))


@dataclass(frozen=True)
class LimitSpec:
    """One ``[[robustness.limit]]``: the largest stable value of a load, open and closed loop.

    Attributes
    ----------
    title : str
    over : str
        An affine parameter (``load.0.value``, ``tension``, ``speed``...).
    lower, upper : float
        Range searched [SI units of the parameter].
    tolerance : float
        Relative width of the bisection's final bracket.
    samples : int
        Points of the scan that brackets the first crossing.
    locus : int
        Points of the root locus drawn and used as an independent check (0: none).
    margin : float
        Decay rate required [1/s] (0: plain stability).
    convergence : bool
        Also find each loop's limit on the model refined everywhere
        (:func:`sawblade.closedloop.limit_convergence.refined_limit`) and flag
        the limits that move by more than
        :data:`~sawblade.closedloop.limit_convergence.LIMIT_CONVERGENCE`.
    """

    title: str
    over: str
    lower: float
    upper: float
    tolerance: float = 1e-4
    samples: int = 21
    locus: int = 41
    margin: float = 0.0
    convergence: bool = True
    name: str = "robustness.limit"

    def __post_init__(self):
        name = self.name
        _text(f"{name}.title", self.title)
        check_limit_over(name, self.over)
        lower, upper = check_limit_range(name, self.lower, self.upper)
        tolerance, samples, locus, margin = check_limit_search(name, self.tolerance, self.samples, self.locus,
                                                               self.margin)
        for key, value in (("lower", lower), ("upper", upper), ("tolerance", tolerance), ("margin", margin),
                           ("convergence", check_flag(f"{name}.convergence", self.convergence))):
            object.__setattr__(self, key, value)


@dataclass(frozen=True)
class Robustness:
    """``[robustness]``: fixed controllers judged over grids of operating points.

    Attributes
    ----------
    controllers : tuple of str or None
        Names of the ``[[controller]]`` tables to judge (default: all).
    margin, nugap : bool
        Compute ``b(P, K)`` and the nu-gap from the design plant.
    peak_gain : bool
        Compute the peak gain from each disturbance to the deflection (the
        worst sinusoidal amplification), open and closed loop.
    certify : bool
        Certify each grid's numeric axes between their samples (MODEL.md section 7).
    grids : tuple of GridSpec
    synthesis : tuple of SynthesisSpec
    limits : tuple of LimitSpec
    """

    controllers: tuple | None = None
    margin: bool = True
    nugap: bool = True
    peak_gain: bool = False
    certify: bool = False
    grids: tuple = ()
    synthesis: tuple = ()
    limits: tuple = ()

    def __post_init__(self):
        key = "robustness"
        if self.controllers is not None:
            object.__setattr__(self, "controllers", _texts(f"{key}.controllers", self.controllers))
        for flag in ("margin", "nugap", "peak_gain", "certify"):
            object.__setattr__(self, flag, check_flag(f"{key}.{flag}", getattr(self, flag)))
        for field, kind in (("grids", GridSpec), ("synthesis", SynthesisSpec), ("limits", LimitSpec)):
            items = getattr(self, field)
            if isinstance(items, (str, dict)) or not isinstance(items, (list, tuple)):
                raise StudyError(f"{key}.{field} = {brief(items)}: expected a tuple of {kind.__name__}")
            for k, item in enumerate(items):
                if not isinstance(item, kind):
                    raise StudyError(f"{key}.{field}[{k}] = {brief(item)}: expected a {kind.__name__}")
            object.__setattr__(self, field, tuple(items))


#: ``[ramp] disturbance``: the force applied at the study's disturbance points through the ramp.
RAMP_DISTURBANCES = ("impulse", "sinusoid", "random")
#: ``[ramp] hold``, ``intensity`` and ``amplitude``: (SI unit, largest value, whether 0 is refused)
RAMP_AMOUNTS = {"hold": ("s", MAX_RAMP_SECONDS, False), "intensity": ("N**2*s", MAX_LOAD**2, True),
                "amplitude": ("N", MAX_LOAD, True)}
#: ``[ramp] seed``: the largest seed of the random forces (numpy's seeds are 32-bit)
MAX_SEED = 2**32 - 1


def check_ramp_amount(key, value, given=None):
    """``float(value)`` if it is a finite ``ramp.KEY`` (``hold``, ``intensity``, ``amplitude``) in its range of
    :data:`RAMP_AMOUNTS`, else a :class:`StudyError` showing ``given`` (the value as written; ``value`` if None)."""
    unit, high, open_zero = RAMP_AMOUNTS[key]
    good = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not good or value < 0 or (open_zero and value == 0) or value > high:
        bound = f"{'(' if open_zero else '['}0, {high:g}]"
        raise StudyError(f"ramp.{key} = {brief(value if given is None else given)}: allowed range is {bound} "
                         f"{unit_label(unit)}")
    return float(value)


def check_ramp_disturbance(value):
    """``value`` if it is None or one of :data:`RAMP_DISTURBANCES`, else a :class:`StudyError`."""
    if value is not None and value not in RAMP_DISTURBANCES:
        raise StudyError(f"ramp.disturbance = {value!r}: allowed values are {', '.join(map(repr, RAMP_DISTURBANCES))}")
    return value


@dataclass(frozen=True)
class RampSpec:
    """``[ramp]``: a speed ramp (start-up) simulated open loop and with named controllers (MODEL.md section 7).

    Attributes
    ----------
    title : str
        Section title in the report.
    start, stop : float
        Speeds at the beginning and the end of the ramp [m/s].
    duration, hold : float
        Length of the ramp and time held at ``stop`` afterwards [s].
    controllers : tuple of str
        The ``[[controller]]`` names simulated beside the open loop.
    disturbance : str or None
        ``"impulse"``, ``"sinusoid"`` or ``"random"`` at every ``[[disturbance]]``
        point; None: each disturbance's own kind.
    intensity : float
        Intensity of a random force [N^2 s].
    amplitude : float
        Amplitude of a sinusoidal force [N] (at the open loop's lowest resonance at ``stop``).
    modes : int or None
        Stationary blade modes kept (None: every coordinate of the model).
    seed : int
        Seed of the random forces (the same for every loop).
    """

    title: str
    start: float
    stop: float
    duration: float
    hold: float = 0.0
    controllers: tuple = ()
    disturbance: str | None = None
    intensity: float = 1.0
    amplitude: float = 1.0
    modes: int | None = None
    seed: int = 0

    def __post_init__(self):
        # the file's ramp.speed START:STOP:SECONDS are these three: built directly, each named by its field
        _text("ramp.title", self.title)
        for key in ("start", "stop"):
            object.__setattr__(self, key, check_number(f"ramp.{key}", getattr(self, key), 0.0, unit="m/s",
                                                       why="the band travels in +x"))
        object.__setattr__(self, "duration", check_number("ramp.duration", self.duration, 0.0, MAX_RAMP_SECONDS,
                                                          low_open=True, unit="s"))
        for key in RAMP_AMOUNTS:
            object.__setattr__(self, key, check_ramp_amount(key, getattr(self, key)))
        object.__setattr__(self, "controllers", _texts("ramp.controllers", self.controllers))
        check_ramp_disturbance(self.disturbance)
        if self.modes is not None:
            integer("ramp.modes", self.modes, 1, MAX_MODES)
        integer("ramp.seed", self.seed, 0, MAX_SEED)

    def ramp(self):
        """The :class:`~sawblade.closedloop.ramp.SpeedRamp`."""
        from ..closedloop.ramp import SpeedRamp

        return SpeedRamp(self.start, self.stop, self.duration, self.hold)


@dataclass(frozen=True)
class Campaign:
    """A ``[campaign]`` file: several studies run into one report.

    Attributes
    ----------
    source : str
        The campaign file.
    title : str
        The report's title.
    studies : tuple of Study
        In the order listed.
    """

    source: str
    title: str
    studies: tuple


