"""Blade and loads to a parametric second-order system.

The Ritz model of the translating band is

    M(p) q'' + (D(p) + G(p)) q' + K(p) q = B u,     y = C_q q + C_v q'

with every parameter ``p`` (speed, tension, eta, xi, each load's magnitude)
entering through scalar coefficients of matrices assembled once
(MODEL.md section 1):

    M = rho A M0 + sum m_j M_j
    G = 2 rho A c G0                                  (skew)
    D = sum k_d,j D_j
    K = (R0 + (eta - 1) rho A c^2 - xi sum F_j) K0 + E I K2
        + sum k_s,j K_s,j + sum k_f,j (K_f,j + K_ft,j)
        + sum_ends (k_T phi(x_e) phi(x_e)^T + k_R phi'(x_e) phi'(x_e)^T)

End conditions (MODEL.md section 7): pinned ends (the default) and clamped
ends are held exactly by the basis (its functions vanish there, with their
slope when clamped); at an elastic or free end value and slope are free and
the end springs add their energy ``1/2 k_T w(x_e)^2 + 1/2 k_R w_x(x_e)^2``.
With the band's energies unchanged, the natural conditions of Hamilton's
principle at an end ``x_e`` whose value is free are (``+`` at ``x = l``,
``-`` at ``x = 0``; ``R - rho A c^2`` the tension less the transport term)::

    E I w_xxx - (R - rho A c^2) w_x + rho A c w_t = +- k_T w
    E I w_xx = -+ k_R w_x

(at a pinned end only the second, with ``k_R``). The Coriolis matrix stays
``rho A c (G - G^T)``, skew (``G`` itself is not once ``phi`` is free at an
end), so an undamped band with elastic ends is gyroscopic conservative like a
pinned one. ``tests/exact_ends.py`` derives these conditions and solves them.

:class:`ParametricSystem` holds those terms; :meth:`ParametricSystem.at`
combines them into a :class:`SecondOrderSystem` at one parameter point, which
gives eigenvalues, a state-space model and frequency responses.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from . import operators
from .basis import make_basis
from .blade import (OPERATION_RANGE_UNITS, OPERATION_RANGES, Actuator, Blade, Damping, Discretisation, End, Load,
                    Operation, Sensor, check_range, end_kinds)
from .bounds import MAX_TERMS, brief
from .end_springs import end_parameters, sprung_ends, sprung_points, unheld_spring
from .errors import SawbladeWarning, StudyError, warn
from .lti.frequency import check_frequencies

__all__ = ["Term", "ParametricSystem", "SecondOrderSystem", "build_model", "end_terms", "check_part",
           "check_positions"]


@dataclass(frozen=True)
class Term:
    """One affine term ``coefficient(p) * matrix`` of a system matrix.

    Attributes
    ----------
    name : str
        What the term models (``"tension"``, ``"load.0"``...).
    matrix : ndarray
        The matrix for unit coefficient.
    coefficient : callable
        Maps the parameter dictionary to the scalar multiplier.
    """

    name: str
    matrix: np.ndarray
    coefficient: object

    def value(self, p):
        return self.coefficient(p)


def _combine(terms, p, size):
    """``sum_k c_k(p) T_k``; a :class:`StudyError` naming the parameters where a double cannot hold it."""
    out = np.zeros((size, size))
    largest = (0.0, None)
    with np.errstate(over="ignore", invalid="ignore"):
        for term in terms:
            try:
                c = term.coefficient(p)
            except (OverflowError, ZeroDivisionError):
                c = math.inf
            if c != 0.0:
                out += c * term.matrix
            if not abs(c) <= largest[0]:
                largest = (abs(c), term.name)
    if not np.isfinite(out).all():
        values = ", ".join(f"{k} = {v:g}" for k, v in p.items())
        raise StudyError(f"the model overflows double precision in its {largest[1]} term at {values} "
                         "(allowed: magnitudes whose products stay below 1.8e308)")
    return out


@dataclass(frozen=True, eq=False)
class SecondOrderSystem:
    """``M q'' + (D + G) q' + K q = B u``, ``y = C_q q + C_v q'`` at one point.

    Attributes
    ----------
    mass : ndarray
        ``M``, symmetric positive definite [kg-like, in Ritz coordinates].
    damping : ndarray
        ``D``, viscous damping [N s/m-like].
    gyroscopic : ndarray
        ``G``, skew-symmetric Coriolis matrix [N s/m-like].
    stiffness : ndarray
        ``K``; non-symmetric with lateral follower loads.
    input_matrix : ndarray, shape (n, inputs)
        ``B``: column ``a`` is ``phi(x_a)`` for a unit force at actuator a [-].
    position_output : ndarray, shape (outputs, n)
        ``C_q``: rows ``phi(x_s)`` for position sensors, zero for velocity ones.
    velocity_output : ndarray, shape (outputs, n)
        ``C_v``: rows ``phi(x_s)`` for velocity sensors.
    shape_functions : callable
        ``shape_functions(x, derivative)`` gives the trial functions of these
        coordinates at points, shape (len(x), n).
    parameters : dict
        The parameter values of this point.
    """

    mass: np.ndarray
    damping: np.ndarray
    gyroscopic: np.ndarray
    stiffness: np.ndarray
    input_matrix: np.ndarray
    position_output: np.ndarray
    velocity_output: np.ndarray
    shape_functions: object
    parameters: dict = field(default_factory=dict)
    input_names: tuple = ()
    output_names: tuple = ()
    structural_damping: float = 0.0

    @property
    def size(self):
        """Number of generalised coordinates n."""
        return self.mass.shape[0]

    @property
    def velocity_matrix(self):
        """``D + G``, the whole coefficient of ``q'``."""
        return self.damping + self.gyroscopic

    @property
    def is_gyroscopic_conservative(self):
        """True when undamped with symmetric stiffness (no lateral follower)."""
        return not self.damping.any() and np.array_equal(self.stiffness, self.stiffness.T)

    def state_matrices(self):
        """First-order matrices for ``x = [q, q']``.

        Returns
        -------
        A, B, C, D : ndarray
            ``A = [[0, I], [-M^-1 K, -M^-1 (D + G)]]``, ``B = [[0], [M^-1 B]]``,
            ``C = [C_q, C_v]``, ``D = 0``.
        """
        n = self.size
        factor = scipy.linalg.cho_factor(self.mass)
        solved = scipy.linalg.cho_solve(factor, np.hstack([self.stiffness, self.velocity_matrix, self.input_matrix]))
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -solved[:, :n]
        A[n:, n:] = -solved[:, n:2 * n]
        B = np.vstack([np.zeros((n, self.input_matrix.shape[1])), solved[:, 2 * n:]])
        C = np.hstack([self.position_output, self.velocity_output])
        D = np.zeros((C.shape[0], B.shape[1]))
        return A, B, C, D

    def state_space(self):
        """The model as a ``control.StateSpace`` from actuator forces [N] to sensors."""
        import control

        A, B, C, D = self.state_matrices()
        n = self.size
        states = [f"q{i}" for i in range(n)] + [f"dq{i}" for i in range(n)]
        return control.ss(A, B, C, D, inputs=list(self.input_names) or None,
                          outputs=list(self.output_names) or None, states=states)

    def modes(self, count=None, method="auto", with_vectors=True):
        """Eigenvalues and complex mode shapes; see :func:`sawblade.modes.eigenmodes`."""
        from .modes import eigenmodes

        return eigenmodes(self, count=count, method=method, with_vectors=with_vectors)

    def frequency_response(self, omega, inputs=None, outputs=None):
        """Frequency response from actuator forces to sensor outputs.

        Parameters
        ----------
        omega : array_like
            Angular frequencies [rad/s].
        inputs, outputs : sequence of int, optional
            Which actuators and sensors (all by default).

        Returns
        -------
        ndarray, shape (len(omega), outputs, inputs)
            ``H(i omega) = (C_q + i omega C_v) (K (1 + i gamma) - omega^2 M + i omega (D + G))^-1 B``
            [m/N or m/(N s)], with gamma the structural loss factor.
        """
        omega = check_frequencies(omega)
        B = self.input_matrix if inputs is None else self.input_matrix[:, _indices("inputs", inputs,
                                                                                    self.input_matrix.shape[1])]
        rows = slice(None) if outputs is None else _indices("outputs", outputs, self.position_output.shape[0])
        Cq, Cv = self.position_output[rows], self.velocity_output[rows]
        V = self.velocity_matrix
        out = np.empty((omega.size, Cq.shape[0], B.shape[1]), dtype=complex)
        for k, w in enumerate(omega):
            dynamic = (1.0 + 1j * self.structural_damping) * self.stiffness - w**2 * self.mass + 1j * w * V
            out[k] = (Cq + 1j * w * Cv) @ np.linalg.solve(dynamic, B)
        return out


def _indices(name, values, count):
    """``values`` as a list of indices in ``[0, count - 1]``, else a one-line StudyError naming ``name``."""
    items = list(values) if hasattr(values, "__iter__") and not isinstance(values, (str, bytes)) else None
    if items is None or not all(isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 0 <= k < count
                                for k in items):
        raise StudyError(f"{name} = {brief(values)}: expected a sequence of indices in [0, {count - 1}]")
    return [int(k) for k in items]


def check_positions(name, points, blade, empty=False, along=False):
    """``points`` as a tuple of positions on ``blade`` [m]: x in ``[0, span]``, ``(x, y)`` on a plate.

    ``along``: x alone on a plate too (breakpoints); None: either form on a plate. StudyError, naming ``name``,
    for no positions (unless ``empty``), or one that is not a number (a pair on a plate) on the blade.
    """
    if isinstance(points, (str, bytes, dict)) or not hasattr(points, "__len__") or (len(points) == 0 and not empty):
        raise StudyError(f"{name} = {brief(points)}: expected a {'' if empty else 'non-empty '}sequence of positions "
                         "on the blade [m]")
    out = []
    for k, at in enumerate(points):
        key = f"{name}[{k}]"
        pair = isinstance(at, (tuple, list, np.ndarray)) and np.shape(at) == (2,)
        pairs = blade.model == "plate" and (pair if along is None else not along)
        if pairs != pair:
            raise StudyError(f"{key} = {brief(at)}: expected " + ("[x, y] on a plate" if pairs else "x [m]"))
        x = check_range(key + ("[0]" if pairs else ""), at[0] if pairs else at, 0.0, blade.span)
        out.append((x, check_range(f"{key}[1]", at[1], 0.0, blade.width)) if pairs else x)
    return tuple(out)


def check_part(name, value, kind, many=False):
    """``value`` if it is a ``kind`` (a :class:`~sawblade.blade.Blade`, ...), or where ``many`` the tuple of its
    items, each a ``kind``; else a one-line StudyError naming the argument (``actuators[0]``) and what it got."""
    noun = f"{'an' if kind.__name__[0] in 'AEIOU' else 'a'} {kind.__name__} (sawblade.{kind.__name__}(...))"
    if not many:
        if not isinstance(value, kind):
            raise StudyError(f"{name} must be {noun}; got {type(value).__name__}")
        return value
    if isinstance(value, (str, bytes, dict, kind)) or not hasattr(value, "__iter__"):
        raise StudyError(f"{name} must be a sequence of {kind.__name__}; got {type(value).__name__}")
    items = tuple(value)
    for k, item in enumerate(items):
        check_part(f"{name}[{k}]", item, kind)
    return items


class ParametricSystem:
    """Affine parametric Ritz model of one translating span.

    Parameters
    ----------
    blade : Blade
        Geometry and material.
    operation : Operation
        Default operating point.
    loads : sequence of Load
        Springs, dampers, followers and masses.
    actuators, sensors : sequence of Actuator, Sensor
        Inputs (forces) and outputs (positions or velocities).
    discretisation : Discretisation
        Basis family and number of terms.
    breakpoints : sequence of float
        Extra points where the polynomial basis should end elements [m].
        Loads end elements anyway; actuators and sensors too when the terms
        allow every element its lowest degree.
    degrees : sequence of int, optional
        Explicit degrees of the polynomial elements (then ``terms`` follows
        from them); by default ``terms`` are shared among the elements, half
        equally and half by (effective) length, see
        :class:`~sawblade.basis.PiecewisePolynomialBasis`.
    observed : sequence of float
        Points where responses are evaluated (disturbances) [m]: element ends
        when the terms allow, as for actuators and sensors.
    ends : sequence of End
        End conditions at ``x = 0`` and ``x = span`` (at most one each); an
        end without one is pinned. Strings take no slope condition.

    Notes
    -----
    The affine parameters are ``speed`` [m/s], ``tension`` [N], ``eta``,
    ``xi``, ``load.K.value`` for each load ``K`` and ``end.K.k_T``,
    ``end.K.k_R`` for each elastic or free end ``K`` whose value (for
    ``k_T``) is free. Everything else (geometry, positions, terms) needs a
    new model.
    """

    def __init__(self, blade: Blade, operation: Operation = Operation(), loads=(), actuators=(), sensors=(),
                 discretisation: Discretisation = Discretisation(), breakpoints=(), damping: Damping = Damping(),
                 degrees=None, observed=(), ends=()):
        if check_part("blade", blade, Blade).model == "plate":
            raise StudyError("blade.model = 'plate': plates are not supported by the string/beam model")
        self.blade = blade
        self.operation = check_part("operation", operation, Operation)
        self.loads = check_part("loads", loads, Load, many=True)
        self.actuators = check_part("actuators", actuators, Actuator, many=True)
        self.sensors = check_part("sensors", sensors, Sensor, many=True)
        self.discretisation = check_part("discretisation", discretisation, Discretisation)
        if isinstance(self.discretisation.terms, tuple):   # a plate's pair: the 1-D basis compared it with an int
            raise StudyError(f"discretisation.terms = {list(self.discretisation.terms)}: a {blade.model} takes one "
                             f"integer in [1, {MAX_TERMS}] ([terms_x, terms_y] is for plates)")
        self.extra_breakpoints = check_positions("breakpoints", breakpoints, blade, empty=True, along=True)
        self.damping = check_part("damping", damping, Damping)
        span = blade.span
        self.ends = check_part("ends", ends, End, many=True)
        self.end_kinds, self.end_owners = end_kinds(self.ends, blade.model, span)
        for item in (*self.loads,):
            item.validate_on(span, ends=self.end_kinds)
        for item in (*self.actuators, *self.sensors):
            from .blade import check_range

            check_range(f"{item.name}.at", item.at, 0.0, span)
        points = [p for load in self.loads for p in (load.extent(span) if load.region or load.is_point else ())]
        points += list(self.extra_breakpoints)
        self.observed = check_positions("observed", observed, blade, empty=True, along=None)
        continuity = 0 if blade.model == "string" else 1
        optional = transducer_points(self.actuators, self.sensors, self.observed, continuity)
        self.basis = make_basis(discretisation.basis, span, discretisation.terms, points, continuity,
                                wavenumbers=self._local_wavenumbers(), degrees=degrees, optional=optional,
                                ends=self.end_kinds, sprung=sprung_ends(self.end_owners),
                                sprung_points=sprung_points(self.loads))
        self.parameters = {"speed": operation.speed, "tension": operation.tension,
                           "eta": operation.eta, "xi": operation.xi}
        for k, load in enumerate(self.loads):
            self.parameters[f"load.{k}.value"] = load.value
        self.parameters.update(end_parameters(self.ends, continuity))
        self._assemble()
        self._add_transducer_terms()
        self._add_damping()

    def _local_wavenumbers(self):
        """``(x1, x2, k)`` [1/m] of each distributed spring: ``(k_s / EI)^(1/4)``, strings ``(k_s / R0)^(1/2)``."""
        blade, span, out = self.blade, self.blade.span, []
        for load in self.loads:
            if load.kind == "spring" and not load.is_point and load.value > 0:
                if blade.bending_stiffness > 0:
                    out.append((*load.extent(span), (load.value / blade.bending_stiffness) ** 0.25))
                elif self.operation.tension > 0:
                    out.append((*load.extent(span), (load.value / self.operation.tension) ** 0.5))
        return out

    # -- assembly ---------------------------------------------------------
    def _assemble(self):
        b, blade = self.basis, self.blade
        rho_a = blade.mass_per_length
        ei = blade.bending_stiffness
        self.mass_per_length = rho_a
        k0 = operators.slope_matrix(b)
        mass = [Term("band", rho_a * operators.mass_matrix(b), lambda p: 1.0)]
        gyro = [Term("coriolis", 2.0 * rho_a * operators.gyroscopic_matrix(b), lambda p: p["speed"])]
        damping = []
        stiffness = [
            Term("tension", k0, lambda p: p["tension"]),
            Term("speed", rho_a * k0, lambda p: (p["eta"] - 1.0) * p["speed"] ** 2),
        ]
        if ei > 0.0:
            stiffness.append(Term("bending", ei * operators.curvature_matrix(b), lambda p: 1.0))
        stiffness += end_terms(b, self.ends, self.parameters)
        for k, load in enumerate(self.loads):
            key = f"load.{k}.value"
            coef = magnitude(key)
            if load.kind == "mass":
                mass.append(Term(f"load.{k}", operators.load_matrix(b, load), coef))
            elif load.kind == "damper":
                damping.append(Term(f"load.{k}", operators.load_matrix(b, load), coef))
            elif load.kind == "spring":
                stiffness.append(Term(f"load.{k}", operators.load_matrix(b, load), coef))
            else:
                if load.lateral:
                    stiffness.append(Term(f"load.{k}.lateral", operators.load_matrix(b, load, 0, 1), coef))
                if load.inline:
                    profile, total = operators.tension_profile_matrix(b, load)
                    stiffness.append(Term(f"load.{k}.inline", profile, coef))
                    stiffness.append(Term(f"load.{k}.strain", -total * k0, strain_response(key)))
        self.mass_terms = tuple(mass)
        self.gyroscopic_terms = tuple(gyro)
        self.damping_terms = tuple(damping)
        self.stiffness_terms = tuple(stiffness)
        n = b.size
        self.input_matrix = (np.column_stack([b.evaluate([a.at])[0] for a in self.actuators])
                             if self.actuators else np.zeros((n, 0)))
        rows_q, rows_v = [], []
        for s in self.sensors:
            phi = b.evaluate([s.at])[0]
            rows_q.append(phi if s.measures == "position" else np.zeros(n))
            rows_v.append(phi if s.measures == "velocity" else np.zeros(n))
        self.position_output = np.array(rows_q).reshape(len(self.sensors), n)
        self.velocity_output = np.array(rows_v).reshape(len(self.sensors), n)
        self.transform = None  # coordinates are the basis coefficients

    def _add_transducer_terms(self):
        """The negative stiffness ``-k_w phi(x_a) phi(x_a)^T`` of each electromagnet."""
        from .transducers import linearise_electromagnet

        extra = []
        for k, a in enumerate(self.actuators):
            if a.model == "electromagnet":
                _, k_w = linearise_electromagnet(a.force_constant, a.bias_current, a.gap, a.arrangement)
                b = self.input_matrix[:, k]
                extra.append(Term(f"{a.name}.negative_stiffness", -k_w * np.outer(b, b), lambda p: 1.0))
        self.stiffness_terms = tuple(self.stiffness_terms) + tuple(extra)

    def _add_damping(self):
        """Rayleigh and modal damping terms (see :class:`~sawblade.blade.Damping`)."""
        d = self.damping
        extra = []
        if d.rayleigh_mass:
            extra += [Term(f"rayleigh.{t.name}", d.rayleigh_mass * t.matrix, t.coefficient) for t in self.mass_terms]
        if d.rayleigh_stiffness:
            extra += [Term(f"rayleigh.{t.name}", d.rayleigh_stiffness * t.matrix, t.coefficient)
                      for t in self.stiffness_terms
                      if t.name != "speed" and np.array_equal(t.matrix, t.matrix.T)]
        ratios = d.modal if isinstance(d.modal, tuple) else (d.modal,) * self.size
        if any(ratios):
            omega, E = self.stationary_modes()
            zeta = np.zeros(self.size)
            zeta[:min(len(ratios), self.size)] = ratios[:self.size]
            M = self.at(speed=0.0).mass
            ME = M @ E
            modal = ME @ np.diag(2.0 * zeta * np.nan_to_num(omega)) @ ME.T
            extra.append(Term("modal", 0.5 * (modal + modal.T), lambda p: 1.0))
        self.damping_terms = tuple(self.damping_terms) + tuple(extra)

    @property
    def size(self):
        """Number of generalised coordinates."""
        return self.mass_terms[0].matrix.shape[0]

    def shape_functions(self, x, derivative=0):
        """Trial functions of this model's coordinates at points, shape (len(x), size)."""
        phi = self.basis.evaluate(x, derivative)
        return phi if self.transform is None else phi @ self.transform

    # -- parameters -------------------------------------------------------
    def resolve(self, **overrides):
        """The full parameter dictionary with ``overrides`` applied.

        Raises
        ------
        StudyError
            For a name that is not an affine parameter of this model, or a value that is not a finite number
            (an operating point's parameter also out of :data:`~sawblade.blade.OPERATION_RANGES`).

        Warns
        -----
        SawbladeWarning
            For a spring of a free end set too stiff for its basis (:func:`~sawblade.end_springs.unheld_spring`):
            once per spring of this model (the study's), at the first value that is, not at every point of a scan
            or grid that sets it.
        """
        p = dict(self.parameters)
        keys = []
        for name, value in overrides.items():
            key = self.parameter_key(name)
            value = value.item() if isinstance(value, np.ndarray) and value.shape == () else value
            p[key] = check_range(key, value, *OPERATION_RANGES.get(key, ()), unit=OPERATION_RANGE_UNITS.get(key))
            keys.append(key)
        warned = self.__dict__.setdefault("_unheld_warned", set())   # the springs this model has warned of
        for key in keys:
            warning = None if key in warned else unheld_spring(self.ends, key, p, self.blade.bending_stiffness,
                                                               self.blade.span)
            if warning:   # once per spring: before, once per point of a scan or grid that set it
                warned.add(key)
                warn(warning, SawbladeWarning, stacklevel=2)
        return p

    def parameter_key(self, name):
        """The canonical name of an affine parameter.

        ``operation.speed`` and ``speed`` are the same; ``load__0__value``
        (usable as a keyword) is ``load.0.value``.

        Raises
        ------
        StudyError
            If the name is not an affine parameter of this model.
        """
        key = name.replace("__", ".")
        if key.startswith("operation."):
            key = key[len("operation."):]
        if key not in self.parameters:
            allowed = ", ".join(self.parameters)
            raise StudyError(f"{name}: not an affine parameter of this model (allowed: {allowed})")
        return key

    def is_affine(self, name):
        """True if ``name`` is a parameter that recombines precomputed matrices."""
        try:
            self.parameter_key(name)
        except StudyError:
            return False
        return True

    def at(self, **overrides):
        """The :class:`SecondOrderSystem` at a parameter point.

        Parameters
        ----------
        **overrides : float
            ``speed`` [m/s], ``tension`` [N], ``eta``, ``xi``; load magnitudes as
            ``load__K__value`` or via ``at(**{"load.K.value": v})``.
        """
        p = self.resolve(**overrides)
        return self._at(p)

    def _at(self, p):
        n = self.size
        return SecondOrderSystem(
            mass=_combine(self.mass_terms, p, n),
            damping=_combine(self.damping_terms, p, n),
            gyroscopic=_combine(self.gyroscopic_terms, p, n),
            stiffness=_combine(self.stiffness_terms, p, n),
            input_matrix=self.input_matrix,
            position_output=self.position_output,
            velocity_output=self.velocity_output,
            shape_functions=self.shape_functions,
            parameters=p,
            input_names=tuple(f"u{k}" for k in range(len(self.actuators))),
            output_names=tuple(f"y{k}" for k in range(len(self.sensors))),
            structural_damping=self.damping.structural,
        )

    def modes(self, count=None, method="auto", with_vectors=True, **overrides):
        """Eigenmodes at a parameter point; see :func:`sawblade.modes.eigenmodes` (``with_vectors=False``:
        the eigenvalues alone where the general solver serves)."""
        return self.at(**overrides).modes(count=count, method=method, with_vectors=with_vectors)

    def state_space(self, **overrides):
        """``control.StateSpace`` at a parameter point (actuator forces to sensors)."""
        return self.at(**overrides).state_space()

    plant = state_space

    def frequency_response(self, omega, inputs=None, outputs=None, **overrides):
        """See :meth:`SecondOrderSystem.frequency_response`."""
        return self.at(**overrides).frequency_response(omega, inputs, outputs)

    def critical_speed(self, **overrides):
        """Divergence speed: see :func:`sawblade.modes.critical_speed`."""
        from .modes import critical_speed

        return critical_speed(self, **overrides)

    def analytic_critical_speed(self, **overrides):
        """Closed-form divergence speed of the bare band [m/s], or None.

        ``c_cr^2 = (R0 + E I (pi/l)^2) / (rho A (1 - eta))`` between pinned
        ends, ``(R0 + 4 E I (pi/l)^2) / (rho A (1 - eta))`` between clamped
        ends (the clamped-clamped column's buckling load); a string diverges
        at ``R0 / (rho A (1 - eta))`` also on elastic ends with ``k_T > 0``.
        It holds when no load adds stiffness (masses and dampers do not change
        ``K``); None for other ends. Infinite for ``eta = 1``.
        """
        if any(load.kind in ("spring", "follower") and load.value != 0.0 for load in self.loads):
            return None
        p = self.resolve(**overrides)
        string = self.blade.model == "string"
        if self.end_kinds == ("clamped", "clamped"):
            factor = 4.0
        elif self.end_kinds == ("pinned", "pinned") and not any(p[k] for k in p if k.endswith(".k_R")):
            factor = 1.0
        elif string and all(p.get(f"end.{k}.k_T", math.inf) > 0 for k in range(len(self.ends))):
            factor = 0.0
        else:
            return None
        stiff = p["tension"] + factor * self.blade.bending_stiffness * (math.pi / self.blade.span) ** 2
        if stiff <= 0.0:  # buckled at rest; with eta = 1 the speed's terms cancel, so at every speed
            return 0.0
        if p["eta"] >= 1.0:
            return math.inf
        return math.sqrt(stiff / (self.mass_per_length * (1.0 - p["eta"])))

    def sweep(self, parameter, values, count=None, progress=None, workers=1):
        """Eigenvalues over one affine parameter, modes tracked; see :func:`sawblade.sweep.sweep_model`."""
        from .sweep import sweep_model

        return sweep_model(self, parameter, values, count=count, progress=progress, workers=workers)

    def with_discretisation(self, basis=None, terms=None, degrees=None):
        """The same band and loads with another basis or number of terms.

        ``degrees`` (polynomial basis) gives each element's degree instead of
        ``terms``. The parameter values of this model (not only its operation)
        carry over.
        """
        d = self.discretisation
        new_d = Discretisation(basis=d.basis if basis is None else basis, terms=d.terms if terms is None else int(terms))
        new = ParametricSystem(self.blade, self.operation, self.loads, self.actuators, self.sensors, new_d,
                               self.extra_breakpoints, self.damping, degrees=degrees, observed=self.observed,
                               ends=self.ends)
        new.parameters = dict(self.parameters)
        return new

    # -- coordinate changes ------------------------------------------------
    def project(self, basis_vectors):
        """A model in the coordinates ``q = V r`` (Galerkin projection ``V^T X V``).

        Parameters
        ----------
        basis_vectors : ndarray, shape (size, r)
            Columns spanning the retained subspace.
        """
        V = np.asarray(basis_vectors, dtype=float)
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        for name in ("mass_terms", "gyroscopic_terms", "damping_terms", "stiffness_terms"):
            terms = getattr(self, name)
            setattr(new, name, tuple(dataclasses.replace(t, matrix=_congruence(V, t.matrix)) for t in terms))
        new.input_matrix = V.T @ self.input_matrix
        new.position_output = self.position_output @ V
        new.velocity_output = self.velocity_output @ V
        new.transform = V if self.transform is None else self.transform @ V
        return new

    def reduced(self, samples, count=None, parameter="speed", tolerance=1e-10, shapes=None, **overrides):
        """A model projected on eigenvectors computed at a few sample values.

        Parameters
        ----------
        samples : sequence of float
            Values of ``parameter`` where the modes are computed (e.g. three
            speeds across the range of a sweep).
        count : int, optional
            Modes kept at each sample (default: twice the 6 usually tracked).
        parameter : str
            The affine parameter the samples vary.
        tolerance : float
            Relative singular-value cut when orthonormalising.
        shapes : dict, optional
            ``{value: mode shapes}`` at samples already solved for with the same
            ``count``, ``parameter`` and ``overrides`` (a basis grown sample by
            sample: each solved once); filled with those solved here.
        **overrides : float
            The other parameters.

        Returns
        -------
        ParametricSystem
            The Galerkin projection on the span of the real and imaginary parts
            of the sampled mode shapes (orthonormalised by SVD): moving-band modes
            are complex, so both parts are needed. With vectors from a few
            speeds it reproduces the full model's low modes over the whole range
            far better than as many stationary modes (MODEL.md section 1).
        """
        from .modes import mode_count

        count = 12 if count is None else mode_count(count, self.size)
        samples = np.atleast_1d(np.asarray(samples, dtype=object))
        if samples.ndim != 1 or not samples.size:
            raise StudyError(f"samples = {brief(samples.tolist())}: expected a sequence of 1 or more values of "
                             f"{parameter!r}")
        samples = [check_range(f"samples[{k}]", value, *OPERATION_RANGES.get(self.parameter_key(parameter), ()),
                               unit=OPERATION_RANGE_UNITS.get(self.parameter_key(parameter)))
                   for k, value in enumerate(samples)]
        if not (isinstance(tolerance, (int, float)) and 0.0 <= tolerance < 1.0):
            raise StudyError(f"tolerance = {brief(tolerance)}: expected a number in [0, 1)")
        columns, shapes = [], {} if shapes is None else shapes
        for value in samples:
            if float(value) not in shapes:
                shapes[float(value)] = self.modes(min(count, self.size), **{**overrides, parameter: value}).vectors
            vectors = shapes[float(value)]
            columns += [vectors.real, vectors.imag]
        S = np.hstack(columns)
        U, sigma, _ = np.linalg.svd(S, full_matrices=False)
        keep = sigma > tolerance * sigma[0]
        return self.project(U[:, keep])

    def stationary_modes(self, count=None, **overrides):
        """Mass-normalised modes of the stationary, undamped, symmetric part.

        Parameters
        ----------
        count : int, optional
            Modes, in ``[1, size]`` (all by default; more are refused, :func:`~sawblade.modes.mode_count`).
        **overrides : float
            Parameter values (the speed is set to 0).

        Returns
        -------
        omega : ndarray
            Stationary natural frequencies [rad/s] (NaN where ``K`` is indefinite).
        E : ndarray, shape (size, count)
            Eigenvectors with ``E^T M E = I``.
        """
        from .modes import mode_count

        count = mode_count(count, self.size)
        p = self.resolve(**overrides)
        p["speed"] = 0.0
        system = self._at(p)
        K = 0.5 * (system.stiffness + system.stiffness.T)
        try:
            # 1/omega^2 from M v = mu K v: the low modes accurate to rounding.
            mu, V = scipy.linalg.eigh(system.mass, K)
            mu, V = mu[::-1][:count], V[:, ::-1][:, :count]
            return 1.0 / np.sqrt(mu), V / np.sqrt(mu)[None, :]
        except np.linalg.LinAlgError:
            lam, E = scipy.linalg.eigh(K, system.mass)
            with np.errstate(invalid="ignore"):
                return np.sqrt(lam[:count]), E[:, :count]

    def modal(self, count=None, **overrides):
        """Modal truncation on the first ``count`` stationary modes (in ``[1, size]``; all by default).

        The transformed model has ``M = I`` at the operating point's loads
        (Damaren & Le-Ngoc 2000); the affine structure is kept.
        """
        _, E = self.stationary_modes(count, **overrides)
        return self.project(E)

    def speed_parts(self, **overrides):
        """The speed dependence split off the system matrices, for speed sweeps.

        With the other parameters at their values (``overrides`` applied),
        ``K(c) = K_a + c^2 K_b`` and ``G(c) = c G_1``, while ``M`` and ``D``
        do not depend on the speed ``c``.

        Returns
        -------
        tuple of ndarray or None
            ``(K_a, K_b, G_1)``; None if a term depends on speed in any other
            way (then combine the terms point by point with :meth:`at`).
        """
        p = self.resolve(**overrides)
        n = self.size
        probes = [dict(p, speed=s) for s in (0.0, 1.0, 2.0, -1.0)]

        def split(terms, power):
            fixed, scaled = np.zeros((n, n)), np.zeros((n, n))
            for term in terms:
                c0, c1, c2, cm = (term.coefficient(q) for q in probes)
                if c0 == c1 == c2 == cm:
                    if c0 != 0.0:
                        fixed += c0 * term.matrix
                elif power and c0 == 0.0 and c2 == 2.0**power * c1 and cm == (-1.0) ** power * c1:
                    scaled += c1 * term.matrix
                else:
                    return None
            return fixed, scaled

        parts = [split(self.mass_terms, 0), split(self.damping_terms, 0),
                 split(self.stiffness_terms, 2), split(self.gyroscopic_terms, 1)]
        if any(part is None for part in parts):
            return None
        (k_a, k_b), (g_0, g_1) = parts[2], parts[3]
        if g_0.any():
            return None
        return k_a, k_b, g_1


#: Terms per element below which a point that does not kink the modes (a force
#: actuator, a sensor, a disturbance) is not made an element end: splitting a
#: smooth span costs the modes accuracy (a 0.8 m beam at 20 terms: 4e-8 in one
#: element, 8e-5 in two), while the point's frequency responses need the end
#: (the same beam's collocated response: 2.7e-2 off at 20 terms and 5e-4 at 80
#: without it, 2e-13 at 30 with it).
SMOOTH_POINT_TERMS = {0: 8, 1: 12}


def transducer_points(actuators, sensors, observed, continuity):
    """Optional element ends: ``(x, terms per element)`` in order of priority.

    An electromagnet's negative stiffness kinks the modes where it acts: its
    point comes first. Force inputs, sensors and observed points
    (disturbances) kink the forced responses, not the modes: they follow.
    Each is taken where the terms leave :data:`SMOOTH_POINT_TERMS` per
    element (below that, splitting costs more than the kink; a coarse model
    keeps its basis whatever its actuators are). ``x`` of a plate's ``(x, y)``.
    """
    def x_of(at):
        return at[0] if isinstance(at, tuple) else at

    smooth = SMOOTH_POINT_TERMS[continuity]
    stiff = [(x_of(a.at), smooth) for a in actuators if a.model == "electromagnet"]
    rest = [(x_of(a.at), smooth) for a in actuators if a.model != "electromagnet"]
    rest += [(x_of(s.at), smooth) for s in sensors] + [(x_of(x), smooth) for x in observed]
    return stiff + rest


def _congruence(V, X):
    out = V.T @ X @ V
    if np.array_equal(X, X.T):
        out = 0.5 * (out + out.T)
    elif np.array_equal(X, -X.T):
        out = 0.5 * (out - out.T)
    return out


def magnitude(key):
    """The coefficient of a term that scales with the parameter ``key``: ``p -> p[key]``."""
    return lambda p: p[key]


def strain_response(key):
    """The coefficient of the strain (tension) response to a load of magnitude ``key``: ``p -> xi p[key]``."""
    return lambda p: p["xi"] * p[key]


def end_terms(basis, ends, parameters, across=None):
    """Stiffness terms of the end springs: ``k_T phi(x_e) phi(x_e)^T`` and ``k_R phi'(x_e) phi'(x_e)^T``.

    Parameters
    ----------
    basis : Basis
        Functions along the band (free where the springs act).
    ends : sequence of End
    parameters : dict
        Holds ``end.K.k_T`` and ``end.K.k_R`` for the springs (:func:`~sawblade.end_springs.end_parameters`).
    across : callable, optional
        Plates: ``across(matrix)`` spreads a 1-D matrix over the width
        (``kron(matrix, M_y) / b``).
    """
    terms = []
    for k, end in enumerate(ends):
        for derivative, key in ((0, f"end.{k}.k_T"), (1, f"end.{k}.k_R")):
            if key not in parameters:
                continue
            matrix = sum(operators.point_matrix(basis, (0.0, basis.span)[side], derivative, derivative)
                         for side in end.sides(basis.span))
            terms.append(Term(key, matrix if across is None else across(matrix), magnitude(key)))
    return terms


def build_model(blade, operation=Operation(), loads=(), actuators=(), sensors=(), discretisation=Discretisation(),
                breakpoints=(), damping=Damping(), degrees=None, observed=(), ends=()):
    """Build a :class:`ParametricSystem` (convenience alias of the constructor)."""
    return ParametricSystem(blade, operation, loads, actuators, sensors, discretisation, breakpoints, damping,
                            degrees=degrees, observed=observed, ends=ends)
