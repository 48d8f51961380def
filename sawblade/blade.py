"""The physical description of a blade, its operation and what acts on it.

Everything here is a frozen dataclass in SI units. Field names are the keys of
the study file (``../shared/CONFIG.md``), and each class checks its own ranges
so that a bad value fails where it is made, with the key, the value and the
allowed range in the message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .bounds import EXTREME_DECADES, MAX_ACTUATOR_DAMPING, MAX_PLATE_TERMS, MAX_RATE, MAX_TERMS, MIN_RATE, brief
from .bounds import check_flag
from .bounds import check_number as check_range
from .errors import StudyError
from .transducers import gap_inductance

__all__ = [
    "Material",
    "Blade",
    "Operation",
    "Discretisation",
    "Load",
    "Actuator",
    "Sensor",
    "Disturbance",
    "Guide",
    "End",
    "end_kinds",
    "Stress",
    "Damping",
    "check_range",
    "check_position",
    "position_x",
    "LOAD_UNITS",
    "OPERATION_RANGES", "OPERATION_RANGE_UNITS",
]

BLADE_MODELS = ("string", "beam", "plate")
LOAD_KINDS = ("spring", "damper", "follower", "mass", "feed")
#: SI units of a load's ``value``: at a point, per length (beam regions and spans, plate edges), per area (plate
#: regions and surfaces)
LOAD_UNITS = {
    "point": {"spring": "N/m", "damper": "N*s/m", "follower": "N", "mass": "kg"},
    "length": {"spring": "N/m**2", "damper": "N*s/m**2", "follower": "N/m", "mass": "kg/m", "feed": "N/m"},
    "area": {"spring": "N/m**3", "damper": "N*s/m**3", "follower": "N/m**2", "mass": "kg/m**2"},
}
EDGES = ("cutting", "back")
GUIDE_MODELS = ("constraint", "springs")
GUIDE_ROTATIONS = ("free", "clamped", "elastic")
END_MODELS = ("pinned", "clamped", "elastic", "free")
FOLLOWER_COMPONENTS = ("both", "lateral", "inline")
BASES = ("polynomial", "sine")


#: the stiffest elastic end [N/m, N m/rad] (and rotational guide spring [N m/rad]): far beyond any blade's own stiffness (a penalty this stiff holds
#: the end to rounding); beyond it the stiffness matrix loses the blade's modes in rounding
MAX_END_STIFFNESS = 1e12


#: Upper bounds of the physical inputs, far beyond any band, belt, tape or web (and below the magnitudes
#: at which the model's products leave double precision), so that a mistyped exponent is refused by
#: name instead of computed: span [m], width [m], thickness [m], Young's modulus [Pa] (diamond's is
#: 1.2e12), density [kg/m^3] (osmium's is 2.26e4), |tension| [N] and speed [m/s]
MAX_SPAN, MAX_WIDTH, MAX_THICKNESS = 1e5, 1e3, 10.0
MAX_MODULUS, MAX_DENSITY = 1e13, 1e5
#: Lower bounds on the same footing: width and thickness [m] (a micrometre, below the thinnest foil) and density
#: [kg/m^3] (a hundredth of air's). Below them the mass per length leaves the model's matrices to rounding: a
#: width of 1e-300 m listed every mode at 0 Hz and one growing at 1.8e20 1/s as stable
MIN_WIDTH, MIN_THICKNESS, MIN_DENSITY = 1e-6, 1e-6, 1e-2
MAX_TENSION, MAX_SPEED = 1e12, 1e5
#: the range of each parameter of the operating point, for :class:`Operation` and for a model's parameters
OPERATION_RANGES = {"tension": (-MAX_TENSION, MAX_TENSION), "speed": (0.0, MAX_SPEED), "eta": (0.0, 1.0),
                    "xi": (0.0, 1.0)}
#: the SI units of those ranges, as messages show them (eta and xi are ratios)
OPERATION_RANGE_UNITS = {"tension": "N", "speed": "m/s"}

#: Upper bounds of the exogenous influences, on the same footing: |value| of a spring, damper, follower or
#: feed load (N/m, N s/m, N or per metre or square metre of what they act on) and of an in-plane stress
#: [N/m], a guide's pad pressure per deflection [N/m^3], an added mass [kg, kg/m] (a thousand tonnes),
#: damping ratios and the loss factor [-] (a hundred times critical), and the Rayleigh coefficients alpha
#: [1/s] and beta [s]
MAX_LOAD, MAX_STRESS, MAX_PAD_STIFFNESS, MAX_MASS = 1e12, 1e12, 1e15, 1e6
MAX_DAMPING_RATIO, MAX_RAYLEIGH_MASS, MAX_RAYLEIGH_STIFFNESS = 100.0, 1e12, 1e3
#: Bounds of a saturation limit and a sensor's range, on the same footing: force_limit [N] up to MAX_LOAD,
#: current_limit [A] up to a megaampere, a sensor's range up to MAX_SPAN [m] (position) or MAX_SPEED [m/s]
#: (velocity); none below 1e-12 (a piconewton, picoampere, picometre). ``inf`` means none
MIN_LIMIT, MAX_CURRENT = 1e-12, 1e6


#: why a gain, noise or actuator constant is held within EXTREME_DECADES of 1
_EXTREME_WHY = "products of such numbers overflow or vanish in the model and its designs"
#: why an actuator's or sensor's rates are bounded
_RATE_WHY = "a pole beyond these makes the plant too stiff to resolve"


def _finite_or_inf(key, value, low, high, why, meaning, unit):
    """``float(value)`` in ``[low, high]`` [``unit``] (:func:`check_range`), or ``inf``, which means ``meaning``."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise StudyError(f"{key} = {brief(value)}: must be a positive number (or inf)")
    if value == math.inf:
        return math.inf
    why = f"{why}; or inf: {meaning}"
    if math.isnan(value) or value == -math.inf:
        raise StudyError(f"{key} = {value}: allowed range is [{low:g}, {high:g}] {unit} ({why})")
    return check_range(key, value, low, high, why=why, unit=unit)


def _check_rate(key, value, infinite=False):
    """A rate [rad/s] in [MIN_RATE, MAX_RATE]; ``inf`` too where ``infinite`` (an ideal transducer)."""
    if infinite:
        return _finite_or_inf(key, value, MIN_RATE, MAX_RATE, _RATE_WHY, "ideal", "rad/s")
    return check_range(key, value, MIN_RATE, MAX_RATE, why=_RATE_WHY, unit="rad/s")


#: why a saturation limit or a sensor's range is bounded
_LIMIT_WHY = "beyond these a limit is a mistyped exponent, not a transducer"


def check_interval(key, value, names=("x1", "x2")):
    """An interval ``(a, b)`` of finite numbers with ``a < b`` [m]."""
    pair = tuple(value) if isinstance(value, (list, tuple)) else (value,)
    if len(pair) != 2:
        raise StudyError(f"{key} = {value!r}: expected [{names[0]}, {names[1]}]")
    a = check_range(f"{key}[0]", pair[0])
    b = check_range(f"{key}[1]", pair[1])
    if not a < b:
        raise StudyError(f"{key} = [{a:g}, {b:g}]: {names[0]} must be less than {names[1]}")
    return (a, b)


def check_position(key, value):
    """A position: a number x [m], or a pair (x, y) [m] on a plate."""
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise StudyError(f"{key} = {value!r}: expected x or [x, y]")
        return (check_range(f"{key}[0]", value[0]), check_range(f"{key}[1]", value[1]))
    return check_range(key, value)


def position_x(at):
    """The x coordinate of a position [m]."""
    return at[0] if isinstance(at, tuple) else at


def _check_choice(key, value, choices):
    if value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise StudyError(f"{key} = {value!r}: allowed values are {allowed}")
    return value


@dataclass(frozen=True)
class Material:
    """Isotropic elastic material.

    Parameters
    ----------
    youngs_modulus : float
        Young's modulus E [Pa].
    density : float
        Density rho [kg/m^3], in [1e-2, 1e5].
    poisson_ratio : float
        Poisson's ratio nu [-], in (-1, 0.5).
    """

    youngs_modulus: float = 200e9
    density: float = 7850.0
    poisson_ratio: float = 0.3

    def __post_init__(self):
        _set(self, "youngs_modulus", check_range("material.youngs_modulus", self.youngs_modulus, 0.0, MAX_MODULUS,
                                                 low_open=True, unit="Pa"))
        _set(self, "density", check_range("material.density", self.density, MIN_DENSITY, MAX_DENSITY, unit="kg/m^3"))
        _set(self, "poisson_ratio", check_range("material.poisson_ratio", self.poisson_ratio, -1.0, 0.5, low_open=True, high_open=True))


@dataclass(frozen=True)
class Blade:
    """Geometry of one span of band between its simple supports.

    Parameters
    ----------
    model : {"string", "beam", "plate"}
        ``"string"`` ignores bending stiffness; ``"beam"`` is Euler-Bernoulli.
    span : float
        Length between the supports l [m].
    width : float
        Band width b [m], in [1e-6, 1e3].
    thickness : float
        Band thickness h [m], in [1e-6, 10].
    material : Material
        The band's material.
    """

    model: str = "beam"
    span: float = 0.9
    width: float = 0.03
    thickness: float = 0.9e-3
    material: Material = field(default_factory=Material)

    def __post_init__(self):
        _check_choice("blade.model", self.model, BLADE_MODELS)
        _set(self, "span", check_range("blade.span", self.span, 0.0, MAX_SPAN, low_open=True, unit="m"))
        _set(self, "width", check_range("blade.width", self.width, MIN_WIDTH, MAX_WIDTH, unit="m"))
        _set(self, "thickness", check_range("blade.thickness", self.thickness, MIN_THICKNESS, MAX_THICKNESS, unit="m"))

    @property
    def area(self):
        """Cross-section area A = b h [m^2]."""
        return self.width * self.thickness

    @property
    def mass_per_length(self):
        """Mass per unit length rho A [kg/m]."""
        return self.material.density * self.area

    @property
    def second_moment(self):
        """Second moment of area I = b h^3 / 12 [m^4]."""
        return self.width * self.thickness**3 / 12.0

    @property
    def bending_stiffness(self):
        """Flexural rigidity E I [N m^2]; zero for a string."""
        if self.model == "string":
            return 0.0
        return self.material.youngs_modulus * self.second_moment

    @property
    def plate_rigidity(self):
        """Plate flexural rigidity D = E h^3 / (12 (1 - nu^2)) [N m]."""
        m = self.material
        return m.youngs_modulus * self.thickness**3 / (12.0 * (1.0 - m.poisson_ratio**2))


@dataclass(frozen=True)
class Operation:
    """Operating point.

    Parameters
    ----------
    tension : float
        Static strain force R0 [N].
    speed : float
        Band speed c [m/s].
    eta : float
        Tension rise with speed, as a fraction of rho A c^2 [-]
        (1: hanging counterweight, 0: fixed wheels).
    xi : float
        Fall of the upstream tension per unit in-line follower load [-]
        (0: hanging weight, 1: fixed wheels).
    """

    tension: float = 0.0
    speed: float = 0.0
    eta: float = 1.0
    xi: float = 0.0

    def __post_init__(self):
        for name, (low, high) in OPERATION_RANGES.items():
            _set(self, name, check_range(f"operation.{name}", getattr(self, name), low, high,
                                         unit=OPERATION_RANGE_UNITS.get(name)))


@dataclass(frozen=True)
class Discretisation:
    """Ritz discretisation.

    Parameters
    ----------
    basis : {"polynomial", "sine"}
        ``"polynomial"``: piecewise Legendre polynomials with breakpoints at
        every point load and region end, and (with enough terms) at
        electromagnets, force actuators, sensors and disturbances (spectral
        elements; one element when nothing breaks the span), converging
        spectrally. ``"sine"``: the
        stationary string's modes, closed-form integrals, algebraic convergence
        once the band moves or a point load acts.
    terms : int
        Degrees of freedom of the whole span.
    """

    basis: str = "polynomial"
    terms: int | tuple[int, int] = 12

    def __post_init__(self):
        _check_choice("discretisation.basis", self.basis, BASES)
        terms = tuple(self.terms) if isinstance(self.terms, (list, tuple)) else (self.terms,)
        if len(terms) not in (1, 2) or any(isinstance(t, bool) or not isinstance(t, int) or t < 1 for t in terms):
            raise StudyError(f"discretisation.terms = {self.terms!r}: must be an integer >= 1 "
                             "(plates: [terms_x, terms_y])")
        if max(terms) > MAX_TERMS or math.prod(terms) > MAX_PLATE_TERMS:
            raise StudyError(f"discretisation.terms = {brief(self.terms)}: allowed range is [1, {MAX_TERMS}] "
                             f"(plates: each in [1, {MAX_TERMS}], terms_x * terms_y <= {MAX_PLATE_TERMS})")
        _set(self, "terms", terms[0] if len(terms) == 1 else terms)


@dataclass(frozen=True)
class Load:
    """An exogenous lateral influence on the band.

    Point loads have ``at``; distributed loads have ``region`` (or neither,
    meaning the whole span).

    Parameters
    ----------
    kind : {"spring", "damper", "follower", "mass"}
        Lateral spring (-k_s w), viscous damper (-k_d w_t), follower force
        (lateral part -k_f w_x, in-line part changing the tension), added mass.
    value : float
        Magnitude: point loads in N/m, N s/m, N, kg; distributed loads per metre.
    at : float, optional
        Position of a point load x_d [m].
    region : tuple of float, optional
        Extent ``(x1, x2)`` of a distributed load [m].
    components : {"both", "lateral", "inline"}
        Which parts of a follower force act.
    edge : {"cutting", "back"}, optional
        Plates: the load acts along the edge ``y = 0`` (cutting) or ``y = b``
        over ``region`` (per metre) instead of over an area (per m^2).
        ``kind = "feed"`` (an in-plane normal traction on the cutting edge,
        N/m) exists only on the cutting edge.
    """

    kind: str
    value: float
    at: float | tuple[float, float] | None = None
    region: tuple[float, float] | None = None
    components: str = "both"
    name: str = "load"
    edge: str | None = None

    def __post_init__(self):
        _check_choice(f"{self.name}.kind", self.kind, LOAD_KINDS)
        value = check_range(f"{self.name}.value", self.value)
        if self.kind in ("spring", "damper", "mass") and value < 0:
            raise StudyError(f"{self.name}.value = {value:g}: a {self.kind} must be >= 0")
        bound = MAX_MASS if self.kind == "mass" else MAX_LOAD
        _set(self, "value", check_range(f"{self.name}.value", value, -bound, bound))
        _check_choice(f"{self.name}.components", self.components, FOLLOWER_COMPONENTS)
        if self.components != "both" and self.kind != "follower":
            raise StudyError(f"{self.name}.components = {self.components!r}: only follower loads have components")
        if self.at is not None and self.region is not None:
            raise StudyError(f"{self.name}: give either 'at' (a point load) or 'region' (distributed), not both")
        if self.region is not None:
            _set(self, "region", check_interval(f"{self.name}.region", self.region))
        if self.at is not None:
            _set(self, "at", check_position(f"{self.name}.at", self.at))
        if self.edge is not None:
            _check_choice(f"{self.name}.edge", self.edge, EDGES)
            if self.at is not None:
                raise StudyError(f"{self.name}: give either 'at' (a point load) or 'edge', not both")
        if self.kind == "feed" and self.edge != "cutting":
            raise StudyError(f"{self.name}.kind = 'feed': a feed traction acts on edge = 'cutting' only")

    @property
    def is_point(self):
        """True for a point load."""
        return self.at is not None

    def unit(self, plate=False):
        """SI unit of ``value`` (:data:`LOAD_UNITS`): per area over a plate's region, per length along an edge or
        a beam (``plate``: the load acts on a plate)."""
        plate = check_flag("plate", plate)
        geometry = "point" if self.is_point else ("length" if not plate or self.edge is not None else "area")
        return LOAD_UNITS[geometry][self.kind]

    def extent(self, span):
        """The interval ``(x1, x2)`` the load covers [m]; a point load gives ``(x_d, x_d)``."""
        if self.at is not None:
            x = position_x(self.at)
            return (x, x)
        if self.region is not None:
            return self.region
        return (0.0, span)

    def validate_on(self, span, width=None, ends=("pinned", "pinned")):
        """Raise :class:`StudyError` if the load lies outside the blade.

        ``width`` [m] is given for plates, whose point loads need ``[x, y]``.
        A point load lies strictly inside the span, or at an end whose kind in
        ``ends`` (at ``x = 0`` and ``x = span``) is ``"free"`` (an elastic or
        free end, where the band moves: Beck's follower at a free tip).
        """
        x1, x2 = self.extent(span)
        if self.is_point and ((x1 == 0.0 and ends[0] == "free") or (x1 == span and ends[1] == "free")):
            if width is not None:
                if not isinstance(self.at, tuple):
                    raise StudyError(f"{self.name}.at = {self.at!r}: a point on a plate needs [x, y]")
                check_range(f"{self.name}.at[1]", self.at[1], 0.0, width)
            return
        key = f"{self.name}.at" if self.is_point else f"{self.name}.region"
        if width is None and (isinstance(self.at, tuple) or self.edge is not None or self.kind == "feed"):
            raise StudyError(f"{self.name}: [x, y] positions, edges and feed loads need blade.model = 'plate'")
        if self.is_point:
            if width is not None:
                if not isinstance(self.at, tuple):
                    raise StudyError(f"{key} = {self.at!r}: a point on a plate needs [x, y]")
                check_range(f"{key}[0]", x1, 0.0, span, low_open=True, high_open=True)
                check_range(f"{key}[1]", self.at[1], 0.0, width)
            else:
                check_range(key, x1, 0.0, span, low_open=True, high_open=True)
        else:
            check_range(f"{key}[0]", x1, 0.0, span)
            check_range(f"{key}[1]", x2, 0.0, span)

    @property
    def inline(self):
        """True if the in-line (tension) part of a follower acts."""
        return self.kind == "follower" and self.components in ("both", "inline")

    @property
    def lateral(self):
        """True if the lateral part of a follower acts."""
        return self.kind == "follower" and self.components in ("both", "lateral")


@dataclass(frozen=True)
class Actuator:
    """A lateral force input acting at ``at``.

    Parameters
    ----------
    at : float or (float, float)
        Position x_a [m] (plates: ``(x, y)``).
    model : {"force", "second_order", "electromagnet"}
        ``"force"``: the command is the force [N]. ``"second_order"``: the force
        follows the command through ``w_a^2 / (s^2 + 2 zeta_a w_a s + w_a^2)``.
        ``"electromagnet"``: an E-core magnet (or differential pair) with force
        law ``F = k_m (i / g)^2``, linearised about ``bias_current`` and ``gap``;
        its negative stiffness enters ``K``; the command is a current [A]
        (current driver of finite ``bandwidth``) or a voltage [V] (coil with
        ``inductance`` and ``resistance``, back-EMF included).
    natural_frequency : float
        w_a [rad/s] of the second-order model.
    damping_ratio : float
        zeta_a [-] of the second-order model.
    force_constant : float
        k_m [N m^2 / A^2].
    bias_current : float
        i0 [A].
    gap : float
        Nominal air gap g0 [m].
    arrangement : {"differential", "single"}
        A pair of opposed magnets (biased at ``i0 +- i``) or one magnet.
    drive : {"current", "voltage"}
        What the command is.
    bandwidth : float
        Current-driver bandwidth [rad/s] (``inf``: ideal).
    inductance, resistance : float
        Voltage drive: L [H] and R [Ohm] of the circuit the command voltage
        drives, in ``L di/dt + R i + k_i w_t = v`` (back-EMF constant equal to
        the current gain ``k_i``): one coil (``"single"``) or, for a
        ``"differential"`` pair, **both coils in series** (twice one coil's
        values). Default inductance: the gap inductance of that circuit from the
        force law, ``2 k_m / g0`` per coil (:func:`sawblade.transducers.gap_inductance`:
        ``2 k_m / g0`` single, ``4 k_m / g0`` differential); default resistance
        2 Ohm.
    force_limit, current_limit : float
        Saturation used in time simulations [N], [A] (``inf``: none), in
        [1e-12, 1e12] N and [1e-12, 1e6] A.
    """

    at: float | tuple[float, float]
    model: str = "force"
    name: str = "actuator"
    natural_frequency: float = 2 * math.pi * 1000.0
    damping_ratio: float = 0.7
    force_constant: float = 1e-5
    bias_current: float = 1.0
    gap: float = 1e-3
    arrangement: str = "differential"
    drive: str = "current"
    bandwidth: float = math.inf
    inductance: float | None = None
    resistance: float = 2.0
    force_limit: float = math.inf
    current_limit: float = math.inf

    def __post_init__(self):
        _set(self, "at", check_position(f"{self.name}.at", self.at))
        _check_choice(f"{self.name}.model", self.model, ("force", "second_order", "electromagnet"))
        _check_choice(f"{self.name}.arrangement", self.arrangement, ("differential", "single"))
        _check_choice(f"{self.name}.drive", self.drive, ("current", "voltage"))
        # a natural frequency of 1e300 ended the design in a traceback (infs in the plant), a damping ratio
        # of 1e50 in an "uncontrollable mode" far from its cause
        _set(self, "natural_frequency", _check_rate(f"{self.name}.natural_frequency", self.natural_frequency))
        _set(self, "bandwidth", _check_rate(f"{self.name}.bandwidth", self.bandwidth, infinite=True))
        extreme = (10.0 ** -EXTREME_DECADES, 10.0 ** EXTREME_DECADES)
        for key in ("force_constant", "bias_current", "gap", "resistance"):
            _set(self, key, check_range(f"{self.name}.{key}", getattr(self, key), *extreme, why=_EXTREME_WHY))
        if self.inductance is None:  # the gap inductance of the driven circuit (sawblade.transducers)
            _set(self, "inductance", check_range(f"{self.name}.inductance", gap_inductance(
                self.force_constant, self.gap, self.arrangement), 0.0, low_open=True))
        else:
            _set(self, "inductance", check_range(f"{self.name}.inductance", self.inductance, *extreme,
                                                 why=_EXTREME_WHY))
        _set(self, "damping_ratio", check_range(
            f"{self.name}.damping_ratio", self.damping_ratio, 0.0, MAX_ACTUATOR_DAMPING,
            why="beyond it the two real poles lie more than 4e6 apart"))
        for key, high, unit in (("force_limit", MAX_LOAD, "N"), ("current_limit", MAX_CURRENT, "A")):
            _set(self, key, _finite_or_inf(f"{self.name}.{key}", getattr(self, key), MIN_LIMIT, high, _LIMIT_WHY,
                                           "none", unit))


@dataclass(frozen=True)
class Sensor:
    """A non-contacting sensor of lateral position [m] or velocity [m/s] at ``at``.

    Parameters
    ----------
    at : float or (float, float)
        Position [m] (plates: ``(x, y)``).
    measures : {"position", "velocity"}
        The measured quantity.
    gain : float
        Output per measured unit (e.g. V/m) [-].
    bandwidth : float
        First-order bandwidth [rad/s] (``inf``: ideal).
    noise : float
        Intensity of white measurement noise, two-sided spectral density of the
        output [unit^2 s] (used by LQG and by time simulations).
    range : float
        The largest measured magnitude [m] or [m/s] (``inf``: none), in
        [1e-12, 1e5] m or m/s; the report flags responses beyond it.
    """

    at: float | tuple[float, float]
    measures: str = "position"
    name: str = "sensor"
    gain: float = 1.0
    bandwidth: float = math.inf
    noise: float = 0.0
    range: float = math.inf

    def __post_init__(self):
        _set(self, "at", check_position(f"{self.name}.at", self.at))
        _check_choice(f"{self.name}.measures", self.measures, ("position", "velocity"))
        _set(self, "gain", check_range(f"{self.name}.gain", self.gain))
        if self.gain == 0.0:
            raise StudyError(f"{self.name}.gain = 0: a sensor needs a non-zero gain")
        # a gain of 1e300 ended the design in LAPACK's messages on standard output and infs in the plant
        if not 10.0 ** -EXTREME_DECADES <= abs(self.gain) <= 10.0 ** EXTREME_DECADES:
            raise StudyError(f"{self.name}.gain = {self.gain:g}: its magnitude must lie in [1e-{EXTREME_DECADES}, "
                             f"1e+{EXTREME_DECADES}] ({_EXTREME_WHY})")
        _set(self, "bandwidth", _check_rate(f"{self.name}.bandwidth", self.bandwidth, infinite=True))
        _set(self, "noise", check_range(f"{self.name}.noise", self.noise, 0.0, 10.0 ** EXTREME_DECADES,
                                        why=_EXTREME_WHY))
        velocity = self.measures == "velocity"
        _set(self, "range", _finite_or_inf(f"{self.name}.range", self.range, MIN_LIMIT,
                                           MAX_SPEED if velocity else MAX_SPAN, _LIMIT_WHY, "none",
                                           "m/s" if velocity else "m"))


@dataclass(frozen=True)
class Disturbance:
    """A lateral disturbance force [N] at ``at`` [m]."""

    at: float | tuple[float, float]
    kind: str = "impulse"
    name: str = "disturbance"

    def __post_init__(self):
        _set(self, "at", check_position(f"{self.name}.at", self.at))
        _check_choice(f"{self.name}.kind", self.kind, ("impulse", "sinusoid", "random"))


@dataclass(frozen=True)
class Guide:
    """A guide holding a plate laterally across (part of) its width at ``at``.

    Parameters
    ----------
    at : float
        Position along the band x_g [m].
    model : {"constraint", "springs"}
        ``"constraint"``: ``w = 0`` at points across the pad (exact, removes
        degrees of freedom by an SVD null space); ``"springs"``: a restoring
        pressure ``stiffness * w`` over the pad area.
    pad : tuple of float, optional
        Extent ``(y1, y2)`` across the width [m]; the whole width if omitted.
    stiffness : float
        Pad pressure per deflection for ``"springs"`` [N/m^3].
    length : float
        Pad length along the band for ``"springs"`` [m].
    rotation : {"free", "clamped", "elastic"}
        ``"constraint"`` guides: what the guide does to the slope ``w_x`` along
        its line. ``"free"``: nothing (the default); ``"clamped"``: ``w_x = 0``
        at the same points as ``w = 0`` (a guide with long pads that hold the
        slope too), by the same null space; ``"elastic"``: a rotational spring
        ``k_R`` [N m/rad] spread evenly over the pad, energy
        ``1/2 (k_R / pad width) int_pad w_x(x_g, y)^2 dy``. (A ``"springs"``
        pad restrains the slope through its length already.)
    k_R : float
        Rotational stiffness of an ``"elastic"`` rotation, all of the pad
        together [N m/rad], >= 0.
    """

    at: float
    model: str = "constraint"
    pad: tuple[float, float] | None = None
    stiffness: float = 1e9
    length: float = 0.02
    name: str = "guide"
    rotation: str = "free"
    k_R: float = 0.0

    def __post_init__(self):
        _set(self, "at", check_range(f"{self.name}.at", self.at))
        _check_choice(f"{self.name}.model", self.model, GUIDE_MODELS)
        _set(self, "stiffness", check_range(f"{self.name}.stiffness", self.stiffness, 0.0, MAX_PAD_STIFFNESS,
                                                    low_open=True))
        _set(self, "length", check_range(f"{self.name}.length", self.length, 0.0, low_open=True))
        if self.pad is not None:
            _set(self, "pad", check_interval(f"{self.name}.pad", self.pad, ("y1", "y2")))
        _check_choice(f"{self.name}.rotation", self.rotation, GUIDE_ROTATIONS)
        _set(self, "k_R", check_range(f"{self.name}.k_R", self.k_R, 0.0, MAX_END_STIFFNESS, unit="N m/rad"))
        if self.rotation != "free" and self.model != "constraint":
            raise StudyError(f"{self.name}.rotation = {self.rotation!r}: only guides with model = 'constraint' "
                             "restrain the slope (a 'springs' pad does so through its length)")
        if self.k_R and self.rotation != "elastic":
            raise StudyError(f"{self.name}.k_R = {self.k_R:g}: only a guide with rotation = 'elastic' has a "
                             "rotational stiffness")

    def validate_on(self, span, width):
        """Raise :class:`StudyError` if the guide lies outside the blade."""
        check_range(f"{self.name}.at", self.at, 0.0, span, low_open=True, high_open=True)
        if self.pad is not None:
            check_range(f"{self.name}.pad[0]", self.pad[0], 0.0, width)
            check_range(f"{self.name}.pad[1]", self.pad[1], 0.0, width)
        if self.model == "springs":
            check_range(f"{self.name}.length", self.length, 0.0, 2 * min(self.at, span - self.at), low_open=True)


@dataclass(frozen=True)
class End:
    """What holds the band at an end of its span (``x = 0`` or ``x = span``).

    Parameters
    ----------
    at : float or "both"
        ``0.0`` (the upstream end), the span (downstream) [m], or ``"both"``.
    model : {"pinned", "clamped", "elastic", "free"}
        ``"pinned"``: ``w = 0`` with the slope free (the default when no end is
        given); ``"clamped"``: ``w = w_x = 0`` (beams and plates); ``"elastic"``:
        a translational spring ``k_T`` and a rotational spring ``k_R``, energy
        ``1/2 k_T w(x_e)^2 + 1/2 k_R w_x(x_e)^2``; ``"free"``: ``k_T = k_R = 0``.
    k_T : float, optional
        ``"elastic"``: translational stiffness [N/m], >= 0 or ``inf`` (``w = 0``
        held exactly, the default when only ``k_R`` is given).
    k_R : float, optional
        ``"elastic"``: rotational stiffness [N m/rad], >= 0 (default 0).
        Strings take neither ``"clamped"`` nor ``k_R``: a string has no slope
        condition.
    name : str
        Key used in messages (``end[0]``).

    Notes
    -----
    After construction ``k_T`` and ``k_R`` hold the end's stiffnesses for
    every model (pinned: ``inf, 0``; clamped: ``inf, inf``; free: ``0, 0``).
    Plates: the end holds the whole width, and ``k_T``, ``k_R`` are totals
    over the width, spread evenly (``k_T / b`` per metre of edge).
    """

    at: float | str
    model: str = "pinned"
    k_T: float | None = None
    k_R: float | None = None
    name: str = "end"

    def __post_init__(self):
        _check_choice(f"{self.name}.model", self.model, END_MODELS)
        if self.at != "both":
            if isinstance(self.at, str):
                raise StudyError(f"{self.name}.at = {self.at!r}: expected 0.0, the span or \"both\"")
            _set(self, "at", check_range(f"{self.name}.at", self.at, 0.0))
        given = [key for key in ("k_T", "k_R") if getattr(self, key) is not None]
        if self.model != "elastic" and given:
            raise StudyError(f"{self.name}.{given[0]}: only an end with model = 'elastic' has a stiffness "
                             f"(this one is {self.model!r})")
        if self.model == "elastic":
            if not given:
                raise StudyError(f"{self.name}: model = 'elastic' needs k_T [N/m] and/or k_R [N m/rad]")
            k_t = math.inf if self.k_T is None else self.k_T
            if not (isinstance(k_t, (int, float)) and not isinstance(k_t, bool) and k_t == math.inf):
                k_t = check_range(f"{self.name}.k_T", k_t, 0.0, MAX_END_STIFFNESS, unit="N/m")
            _set(self, "k_T", float(k_t))
            _set(self, "k_R", 0.0 if self.k_R is None else check_range(f"{self.name}.k_R", self.k_R, 0.0,
                                                                        MAX_END_STIFFNESS, unit="N m/rad"))
        else:
            stiff = {"pinned": (math.inf, 0.0), "clamped": (math.inf, math.inf), "free": (0.0, 0.0)}[self.model]
            _set(self, "k_T", stiff[0])
            _set(self, "k_R", stiff[1])

    def sides(self, span):
        """The ends this applies to: ``(0,)`` for ``x = 0``, ``(1,)`` for ``x = span``, or both.

        Raises
        ------
        StudyError
            If ``at`` is neither 0 nor the span.
        """
        if self.at == "both":
            return (0, 1)
        if abs(self.at) <= 1e-9 * span:
            return (0,)
        if abs(self.at - span) <= 1e-9 * span:
            return (1,)
        raise StudyError(f"{self.name}.at = {self.at:g}: an end is at 0 or at the span ({span:g} m), or \"both\"")

    @property
    def kind(self):
        """What the basis holds here: ``"pinned"``, ``"clamped"`` or ``"free"`` (see :mod:`sawblade.basis`)."""
        if self.k_T == math.inf:
            return "clamped" if self.k_R == math.inf else "pinned"
        return "free"

    def validate_on(self, blade_model, span):
        """Raise :class:`StudyError` if this end does not fit the blade (position; strings: no slope)."""
        self.sides(span)
        if blade_model == "string":
            if self.model == "clamped":
                raise StudyError(f"{self.name}.model = 'clamped': a string has no slope condition (only beams "
                                 "and plates can be clamped); use 'pinned' or 'elastic' with k_T")
            if self.k_R:
                raise StudyError(f"{self.name}.k_R = {self.k_R:g}: a string has no slope condition, so no "
                                 "rotational spring (k_T only)")


def end_kinds(ends, blade_model, span):
    """The kinds the basis holds at ``x = 0`` and ``x = span`` and the :class:`End` (or None) at each.

    Parameters
    ----------
    ends : sequence of End
        At most one per side; sides without one are pinned.
    blade_model : str
        ``"string"``, ``"beam"`` or ``"plate"``.
    span : float
        Length l [m].

    Returns
    -------
    kinds : (str, str)
        ``"pinned"``, ``"clamped"`` or ``"free"`` at each end.
    owners : (End or None, End or None)
    """
    owners = [None, None]
    for end in ends:
        end.validate_on(blade_model, span)
        for side in end.sides(span):
            if owners[side] is not None:
                where = "x = 0" if side == 0 else f"x = {span:g} m"
                raise StudyError(f"{end.name}.at: the end at {where} is given twice ({owners[side].name} "
                                 f"and {end.name})")
            owners[side] = end
    kinds = tuple("pinned" if end is None else end.kind for end in owners)
    return kinds, tuple(owners)


@dataclass(frozen=True)
class Stress:
    """Plates: in-plane stress beyond the uniform strain, each part linear in its magnitude.

    Parameters
    ----------
    tilt : float
        Wheel tilt: linear ``N_x`` across the width with zero net force,
        ``+tilt`` at the cutting edge and ``-tilt`` at the back [N/m].
    crown : float
        Wheel crown: parabolic ``N_x`` across the width with zero net force,
        ``+crown`` at the middle [N/m].
    tensioning : float
        Roll tensioning: the self-equilibrated parabola (zero net force and
        moment) with ``+tensioning`` at both edges and ``-tensioning/2`` in the
        middle [N/m].
    profile : tuple of (float, float)
        A measured or designed tensioning profile: points ``(y, N_x)``
        [m, N/m] joined linearly across the width. It must be
        self-equilibrated (zero net force and moment: tensioning only
        redistributes the strain); the model checks it.
    """

    tilt: float = 0.0
    crown: float = 0.0
    tensioning: float = 0.0
    profile: tuple = ()

    def __post_init__(self):
        for name in ("tilt", "crown", "tensioning"):
            _set(self, name, check_range(f"stress.{name}", getattr(self, name), -MAX_STRESS, MAX_STRESS))
        points = tuple((check_range(f"stress.profile[{k}][0]", y),
                        check_range(f"stress.profile[{k}][1]", n, -MAX_STRESS, MAX_STRESS))
                       for k, (y, n) in enumerate(self.profile))
        if points and (len(points) < 2 or any(b[0] <= a[0] for a, b in zip(points, points[1:]))):
            raise StudyError("stress.profile: needs at least two points [y, N_x] with increasing y")
        _set(self, "profile", points)

    def profile_function(self):
        """The piecewise-linear tensioning profile ``N_x(y)`` [N/m], or None."""
        if not self.profile:
            return None
        y, n = np.array(self.profile).T
        return lambda at: np.interp(at, y, n)


@dataclass(frozen=True)
class Damping:
    """Damping beyond discrete and distributed dampers (thesis 3.6).

    Parameters
    ----------
    rayleigh_mass : float
        alpha in ``D = alpha M + beta K`` [1/s].
    rayleigh_stiffness : float
        beta [s]; multiplies the stiffness at rest (bending, tension, springs,
        stress fields; not the speed term or the circulatory follower part).
    modal : float or tuple of float
        Damping ratios of the stationary modes [-], lowest first; one number
        damps every mode alike. ``D = M E diag(2 zeta_k omega_k) E^T M`` with
        ``E^T M E = I`` at the operating point, built once: a parameter varied
        from there (tension, a load's magnitude, ...) keeps this ``D``, so the
        ratios hold at the operating point only.
    structural : float
        Loss factor gamma of complex stiffness ``K (1 + i gamma)`` [-]; used in
        frequency responses only (it has no time-domain meaning).
    """

    rayleigh_mass: float = 0.0
    rayleigh_stiffness: float = 0.0
    modal: float | tuple = 0.0
    structural: float = 0.0

    def __post_init__(self):
        _set(self, "rayleigh_mass", check_range("damping.rayleigh[0]", self.rayleigh_mass, 0.0, MAX_RAYLEIGH_MASS))
        _set(self, "rayleigh_stiffness", check_range("damping.rayleigh[1]", self.rayleigh_stiffness, 0.0,
                                                     MAX_RAYLEIGH_STIFFNESS))
        _set(self, "structural", check_range("damping.structural", self.structural, 0.0, MAX_DAMPING_RATIO))
        if isinstance(self.modal, (list, tuple)):
            _set(self, "modal", tuple(check_range(f"damping.modal[{k}]", z, 0.0, MAX_DAMPING_RATIO)
                                      for k, z in enumerate(self.modal)))
        else:
            _set(self, "modal", check_range("damping.modal", self.modal, 0.0, MAX_DAMPING_RATIO))

    @property
    def any(self):
        """True if any damping is set."""
        modal = any(self.modal) if isinstance(self.modal, tuple) else self.modal > 0
        return bool(self.rayleigh_mass or self.rayleigh_stiffness or modal or self.structural)


def _set(obj, name, value):
    object.__setattr__(obj, name, value)
