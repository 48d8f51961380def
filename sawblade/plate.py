"""Translating Kirchhoff plates: wide bandsaw blades (thesis chapter 3).

The plate ``0 <= x <= l``, ``0 <= y <= b`` is simply supported where it is
held (``x = 0, l``; or clamped, or elastically restrained, along the whole
width: ``ends``) and free along both edges (``y = 0`` cutting edge,
``y = b`` back). The Ritz basis is ``phi_mn = X_m(x) Y_n(y)``: the beam's
basis along the band (sines or C1 spectral elements, pinned at both ends)
times Legendre polynomials across the width, which include the rigid
translation and rotation a free edge allows. Energies (MODEL.md section 2):

    T   = 1/2 rho h int (w_t + c w_x)^2 dA
    V_b = D/2 int [w_xx^2 + w_yy^2 + 2 nu w_xx w_yy + 2 (1 - nu) w_xy^2] dA
    V_s = 1/2 int [N_x w_x^2 + 2 N_xy w_x w_y + N_y w_y^2] dA

Separable terms are Kronecker products of 1-D matrices, ``A_x (x) A_y`` acting
on ``q`` ordered ``q[m * ny + n]``; a general stress field (cutting) is
integrated by vectorised 2-D Gauss quadrature. Guides are either exact
constraints (the SVD null space of ``w = 0`` at pad points) or springs over
the pad. The resulting :class:`PlateSystem` is a
:class:`~sawblade.model.ParametricSystem`: modes, sweeps, convergence, state
space and frequency responses run through the same code as for beams.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from . import operators
from .basis import legendre_derivatives, make_basis
from .blade import (Actuator, Blade, Damping, Discretisation, End, Guide, Load, Operation, Sensor, Stress, check_range,
                    end_kinds)
from .errors import StudyError
from .end_springs import end_parameters, sprung_ends, sprung_points
from .model import (ParametricSystem, Term, check_part, check_positions, end_terms, magnitude, strain_response,
                    transducer_points)

__all__ = ["FreeEdgeBasis", "PlateSystem", "stress_matrix", "kron_terms"]


class FreeEdgeBasis:
    """Legendre polynomials of degree ``0 .. terms - 1`` on ``[0, width]``, L2-orthonormal.

    Parameters
    ----------
    width : float
        Plate width b [m].
    terms : int
        Number of functions (1: rigid translation only, 2: plus rotation).
    """

    def __init__(self, width, terms):
        self.width = float(width)
        self.size = int(terms)
        self.quadrature_points = self.size + 3

    def evaluate(self, y, derivative=0):
        """Functions or a y-derivative at points [m], shape (len(y), size)."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        xi = 2.0 * y / self.width - 1.0
        table = legendre_derivatives(xi, self.size - 1, derivative)[derivative]
        k = np.arange(self.size)
        return table * np.sqrt((2 * k + 1) / self.width) * (2.0 / self.width) ** derivative

    def quadrature(self, y1=0.0, y2=None, points=None):
        """Gauss nodes and weights on ``[y1, y2]`` (whole width by default)."""
        y2 = self.width if y2 is None else y2
        xi, wi = np.polynomial.legendre.leggauss(points or self.quadrature_points)
        return 0.5 * (y1 + y2) + 0.5 * (y2 - y1) * xi, 0.5 * (y2 - y1) * wi

    def integral(self, i, j, weight=None, region=None):
        """``int weight(y) Y^(i) Y^(j)^T dy`` over ``region`` (whole width by default)."""
        y, w = self.quadrature(*(region or (0.0, self.width)), points=self.size + 6)
        if weight is not None:
            w = w * weight(y)
        a = self.evaluate(y, i)
        b = a if i == j else self.evaluate(y, j)
        out = a.T @ (w[:, None] * b)
        return 0.5 * (out + out.T) if i == j else out


def kron_terms(ax, ay):
    """``A_x (x) A_y`` for coordinates ordered ``q[m * ny + n]``."""
    return np.kron(ax, ay)


def _profiles(width):
    """Unit across-width profiles of ``N_x`` [-]: tilt, crown, roll tensioning."""
    def tilt(y):
        return 1.0 - 2.0 * y / width

    def crown(y):
        s = y / width - 0.5
        return 1.0 - 12.0 * s**2

    def tensioning(y):
        s = y / width - 0.5
        return 0.5 * (12.0 * s**2 - 1.0)

    return {"tilt": tilt, "crown": crown, "tensioning": tensioning}


def stress_matrix(bx, by, field, splits=()):
    """Stiffness of a general in-plane stress field by 2-D Gauss quadrature.

    Parameters
    ----------
    bx : Basis
        Functions along the band.
    by : FreeEdgeBasis
        Functions across the width.
    field : callable
        ``field(x, y) -> (N_x, N_xy, N_y)`` on arrays [N/m].
    splits : sequence of float
        x positions where the field has kinks (cutting segment ends) [m].

    Returns
    -------
    ndarray
        ``int N_x w_x^2 + 2 N_xy w_x w_y + N_y w_y^2`` as a symmetric matrix.
    """
    xs, wx = bx.quadrature(0.0, bx.span, splits)
    ys, wy = by.quadrature(points=by.size + 12)
    X, DX = bx.evaluate(xs, 0), bx.evaluate(xs, 1)
    Y, DY = by.evaluate(ys, 0), by.evaluate(ys, 1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    nx_, nxy, ny_ = (np.broadcast_to(np.asarray(f, dtype=float), gx.shape) for f in field(gx, gy))
    weights = wx[:, None] * wy[None, :]

    def part(values, A, B, C, E):
        # sum_ij W_ij A_im C_ip B_jn E_jq  ->  [m n, p q]
        inner = np.einsum("ij,jn,jq->inq", weights * values, B, E, optimize=True)
        out = np.einsum("im,ip,inq->mnpq", A, C, inner, optimize=True)
        m, n = A.shape[1], B.shape[1]
        return out.reshape(m * n, m * n)

    K = part(nx_, DX, Y, DX, Y) + part(ny_, X, DY, X, DY)
    shear = part(nxy, DX, Y, X, DY)
    K = K + shear + shear.T
    return 0.5 * (K + K.T)


class PlateSystem(ParametricSystem):
    """Affine parametric Ritz model of a translating plate.

    Parameters
    ----------
    blade : Blade
        ``model = "plate"``; span l (support to support, or wheel to wheel for
        a multispan blade), width b, thickness h.
    operation : Operation
        Strain ``R0`` [N] (spread uniformly across the width), speed, eta, xi.
    loads : sequence of Load
        Points ``at = (x, y)``, areas (``region`` in x over the full width, or
        the whole plate; per m^2) and edges (``edge = "cutting"`` or ``"back"``
        over ``region``; per metre). Follower loads on the cutting edge are the
        cutting force: their lateral part is ``-k_f w_x`` along the edge, their
        in-line part the plane-stress field of the tangential traction; ``feed``
        loads add the normal traction's field.
    actuators, sensors : sequence
        At ``(x, y)`` points.
    discretisation : Discretisation
        Basis along the band and ``terms = (nx, ny)``.
    guides : sequence of Guide
        Constraints or pad springs.
    stress : Stress
        Tilt, crown and roll tensioning magnitudes [N/m].
    degrees : sequence of int, optional
        Explicit degrees of the elements along the band (``terms[0]`` then
        follows from them).
    observed : sequence of float
        x of points where responses are evaluated (disturbances) [m]. They,
        and the x of actuators and sensors, end elements when the terms allow.
    ends : sequence of End
        End conditions along the whole width at ``x = 0`` and ``x = span``
        (pinned where none is given); an elastic end's ``k_T`` [N/m] and
        ``k_R`` [N m/rad] are totals over the width, spread evenly:
        ``1/2 (k_T / b) int w(x_e, y)^2 dy + 1/2 (k_R / b) int w_x(x_e, y)^2 dy``.

    Notes
    -----
    Affine parameters: ``speed``, ``tension``, ``eta``, ``xi``,
    ``stress.tilt``, ``stress.crown``, ``stress.tensioning``,
    ``load.K.value`` and the elastic ends' ``end.K.k_T``, ``end.K.k_R``.
    Guides with ``model = "constraint"`` reduce the coordinates to the null
    space ``q = N r`` (with ``rotation = "clamped"`` also ``w_x = 0`` along the
    guide); :meth:`shape_functions` maps back.
    """

    def __init__(self, blade: Blade, operation: Operation = Operation(), loads=(), actuators=(), sensors=(),
                 discretisation: Discretisation = Discretisation(terms=(12, 6)), breakpoints=(), guides=(),
                 stress: Stress = Stress(), cutting_terms=None, damping: Damping = Damping(), degrees=None,
                 observed=(), ends=()):
        if check_part("blade", blade, Blade).model != "plate":
            raise StudyError(f"blade.model = {blade.model!r}: PlateSystem needs a plate")
        terms = check_part("discretisation", discretisation, Discretisation).terms
        if not isinstance(terms, tuple):
            raise StudyError(f"discretisation.terms = {terms!r}: a plate needs [terms_x, terms_y]")
        self.blade, self.operation = blade, check_part("operation", operation, Operation)
        self.discretisation = discretisation
        self.loads = check_part("loads", loads, Load, many=True)
        self.actuators = check_part("actuators", actuators, Actuator, many=True)
        self.sensors = check_part("sensors", sensors, Sensor, many=True)
        self.guides = check_part("guides", guides, Guide, many=True)
        self.stress = check_part("stress", stress, Stress)
        self.extra_breakpoints = check_positions("breakpoints", breakpoints, blade, empty=True, along=True)
        self.cutting_terms = cutting_terms
        self.damping = check_part("damping", damping, Damping)
        span, width = blade.span, blade.width
        self.ends = check_part("ends", ends, End, many=True)
        self.end_kinds, self.end_owners = end_kinds(self.ends, blade.model, span)
        for load in self.loads:
            load.validate_on(span, width, ends=self.end_kinds)
        for guide in self.guides:
            guide.validate_on(span, width)
        if len(self.guides) >= 2:
            # a multispan blade: the cutting span lies between the outermost guides
            first, last = min(g.at for g in self.guides), max(g.at for g in self.guides)
            for load in self.loads:
                x1, x2 = load.extent(span)
                if load.edge == "cutting" and (x1 < first or x2 > last):
                    raise StudyError(f"{load.name}.region = [{x1:g}, {x2:g}]: cutting loads act on the cutting span "
                                     f"between the guides, [{first:g}, {last:g}] m")
        for item in (*self.actuators, *self.sensors):
            if not isinstance(item.at, tuple):
                raise StudyError(f"{item.name}.at = {item.at!r}: a point on a plate needs [x, y]")
            check_range(f"{item.name}.at[0]", item.at[0], 0.0, span)
            check_range(f"{item.name}.at[1]", item.at[1], 0.0, width)
        points = [p for load in self.loads for p in (load.extent(span) if load.region or load.is_point else ())]
        points += [g.at for g in self.guides]
        points += [g.at + s * 0.5 * g.length for g in self.guides if g.model == "springs" for s in (-1, 1)]
        points += list(self.extra_breakpoints)
        self.observed = check_positions("observed", observed, blade, empty=True, along=None)
        optional = transducer_points(self.actuators, self.sensors, self.observed, 1)
        try:
            self.basis_x = make_basis(discretisation.basis, span, terms[0], points, continuity=1,
                                      wavenumbers=self._local_wavenumbers(), degrees=degrees, optional=optional,
                                      ends=self.end_kinds, sprung=sprung_ends(self.end_owners),
                                      sprung_points=sprung_points(self.loads, self.guides))
        except StudyError as error:   # the basis along the band is terms_x's, the first of the pair
            raise StudyError(str(error).replace("discretisation.terms = ", "discretisation.terms[0] = ", 1)
                             + " along the band") from None
        self.basis_y = FreeEdgeBasis(width, terms[1])
        self.basis = self.basis_x
        self.parameters = {"speed": operation.speed, "tension": operation.tension,
                           "eta": operation.eta, "xi": operation.xi,
                           "stress.tilt": stress.tilt, "stress.crown": stress.crown,
                           "stress.tensioning": stress.tensioning}
        for k, load in enumerate(self.loads):
            self.parameters[f"load.{k}.value"] = load.value
        self.parameters.update(end_parameters(self.ends, 1))
        self.mass_per_length = blade.material.density * blade.thickness * width
        self._assemble()
        self._add_transducer_terms()
        self._add_damping()

    def _local_wavenumbers(self):
        """``(x1, x2, k)``: the bending wavenumber ``(k_s / D)^(1/4)`` [1/m] of each spring area and pad."""
        D, span = self.blade.plate_rigidity, self.blade.span
        out = [(g.at - 0.5 * g.length, g.at + 0.5 * g.length, (g.stiffness / D) ** 0.25)
               for g in self.guides if g.model == "springs"]
        out += [(*load.extent(span), (load.value / D) ** 0.25) for load in self.loads
                if load.kind == "spring" and not load.is_point and load.edge is None and load.value > 0]
        return out

    # -- assembly ---------------------------------------------------------
    def _assemble(self):
        bx, by, blade = self.basis_x, self.basis_y, self.blade
        rho_h = blade.material.density * blade.thickness
        D, nu, b = blade.plate_rigidity, blade.material.poisson_ratio, blade.width
        Mx, K1x, K2x = operators.mass_matrix(bx), operators.slope_matrix(bx), operators.curvature_matrix(bx)
        Gx = operators.gyroscopic_matrix(bx)
        Ax = operators.integral(bx, 2, 0)                   # int X'' X
        My, K1y, K2y = by.integral(0, 0), by.integral(1, 1), by.integral(2, 2)
        By = by.integral(0, 2)                               # int Y Y''
        slope_x = kron_terms(K1x, My)
        coupling = kron_terms(Ax, By)
        bending = D * (kron_terms(K2x, My) + kron_terms(Mx, K2y) + nu * (coupling + coupling.T)
                       + 2.0 * (1.0 - nu) * kron_terms(K1x, K1y))
        mass = [Term("plate", rho_h * kron_terms(Mx, My), lambda p: 1.0)]
        gyro = [Term("coriolis", 2.0 * rho_h * kron_terms(Gx, My), lambda p: p["speed"])]
        damping = []
        stiffness = [
            Term("bending", 0.5 * (bending + bending.T), lambda p: 1.0),
            Term("tension", slope_x / b, lambda p: p["tension"]),
            Term("speed", rho_h * slope_x, lambda p: (p["eta"] - 1.0) * p["speed"] ** 2),
        ]
        for name, profile in _profiles(b).items():
            key = f"stress.{name}"
            stiffness.append(Term(key, kron_terms(K1x, by.integral(0, 0, weight=profile)), magnitude(key)))
        measured = self.stress.profile_function()
        if measured is not None:
            from .stress import tensioning_profile

            ys = np.array([y for y, _ in self.stress.profile])
            if ys[0] > 1e-12 * b or ys[-1] < b * (1 - 1e-12):
                raise StudyError(f"stress.profile: must span the width [0, {b:g}] m (it covers [{ys[0]:g}, {ys[-1]:g}])")
            try:
                tensioning_profile(b, measured, label="stress.profile")
            except StudyError as error:
                raise StudyError(f"stress.profile: {error}") from None
            # exact integral of the piecewise-linear weight: Gauss on each linear piece
            weight = sum((by.integral(0, 0, weight=measured, region=(a, c)) for a, c in zip(ys[:-1], ys[1:])),
                         np.zeros((by.size, by.size)))
            stiffness.append(Term("stress.profile", kron_terms(K1x, weight), lambda p: 1.0))
        for k, load in enumerate(self.loads):
            self._load_terms(k, load, mass, damping, stiffness, slope_x)
        stiffness += end_terms(bx, self.ends, self.parameters, across=lambda m: kron_terms(m, My) / b)
        for guide in self.guides:
            if guide.rotation == "elastic" and guide.k_R > 0.0:
                y1, y2 = guide.pad or (0.0, b)
                matrix = kron_terms(operators.point_matrix(bx, guide.at, 1, 1), by.integral(0, 0, region=(y1, y2)))
                stiffness.append(Term(f"{guide.name}.rotation", guide.k_R / (y2 - y1) * matrix, lambda p: 1.0))
            if guide.model == "springs":
                region = (guide.at - 0.5 * guide.length, guide.at + 0.5 * guide.length)
                matrix = kron_terms(operators.mass_matrix(bx, region), by.integral(0, 0, region=guide.pad))
                stiffness.append(Term(guide.name, guide.stiffness * matrix, lambda p: 1.0))
        self.mass_terms, self.gyroscopic_terms = tuple(mass), tuple(gyro)
        self.damping_terms, self.stiffness_terms = tuple(damping), tuple(stiffness)
        n = bx.size * by.size
        self.input_matrix = (np.column_stack([self._point_row(a.at) for a in self.actuators])
                             if self.actuators else np.zeros((n, 0)))
        rows_q = [self._point_row(s.at) if s.measures == "position" else np.zeros(n) for s in self.sensors]
        rows_v = [self._point_row(s.at) if s.measures == "velocity" else np.zeros(n) for s in self.sensors]
        self.position_output = np.array(rows_q).reshape(len(self.sensors), n)
        self.velocity_output = np.array(rows_v).reshape(len(self.sensors), n)
        self.transform = None
        constraints = [g for g in self.guides if g.model == "constraint"]
        if constraints:
            null = self._guide_null_space(constraints)
            reduced = self.project(null)
            self.__dict__.update(reduced.__dict__)

    def _edge_y(self, load):
        return 0.0 if load.edge == "cutting" else self.blade.width

    def _load_terms(self, k, load, mass, damping, stiffness, slope_x):
        bx, by, b = self.basis_x, self.basis_y, self.blade.width
        key = f"load.{k}.value"
        coef = magnitude(key)
        region = load.extent(bx.span)

        def lateral_pattern(i, j):
            """Matrix of ``int phi^(i_x) phi^(j_x)`` over the load's point, edge or area."""
            if load.is_point:
                x, y = load.at
                return np.outer(self._point_row((x, y), 0), self._point_row((x, y), j))
            ax = operators.integral(bx, 0, j, region)
            if load.edge is not None:
                yv = by.evaluate([self._edge_y(load)])[0]
                return kron_terms(ax, np.outer(yv, yv))
            return kron_terms(ax, by.integral(0, 0))

        if load.kind == "mass":
            mass.append(Term(f"load.{k}", lateral_pattern(0, 0), coef))
        elif load.kind == "damper":
            damping.append(Term(f"load.{k}", lateral_pattern(0, 0), coef))
        elif load.kind == "spring":
            stiffness.append(Term(f"load.{k}", lateral_pattern(0, 0), coef))
        elif load.kind == "feed":
            stiffness.append(Term(f"load.{k}.feed", self._cutting_matrix(region, "normal"), coef))
        else:
            if load.lateral:
                stiffness.append(Term(f"load.{k}.lateral", lateral_pattern(0, 1), coef))
            if load.inline:
                if load.edge == "cutting":
                    stiffness.append(Term(f"load.{k}.inline", self._cutting_matrix(region, "tangential"), coef))
                    total = region[1] - region[0]
                else:
                    # a point or area follower: its in-line load spread evenly across the width
                    profile, total = operators.tension_profile_matrix(bx, load)
                    scale = 1.0 / b if load.is_point else 1.0
                    total = total * (1.0 if load.is_point else b)
                    stiffness.append(Term(f"load.{k}.inline", scale * kron_terms(profile, by.integral(0, 0)), coef))
                stiffness.append(Term(f"load.{k}.strain", -total / b * slope_x, strain_response(key)))

    def _cutting_matrix(self, region, part):
        from . import stress as stress_fields

        span, width = self.blade.span, self.blade.width
        kwargs = {} if self.cutting_terms is None else {"terms": self.cutting_terms}
        make = stress_fields.cutting_tangential if part == "tangential" else stress_fields.cutting_normal
        field = make(span, width, region[0], region[1], **kwargs)
        return stress_matrix(self.basis_x, self.basis_y, field, splits=region)

    def _point_row(self, at, x_derivative=0):
        x, y = at
        return np.kron(self.basis_x.evaluate([x], x_derivative)[0], self.basis_y.evaluate([y])[0])

    def _guide_null_space(self, guides):
        by, width = self.basis_y, self.blade.width
        rows = []
        for g in guides:
            y1, y2 = g.pad or (0.0, width)
            if g.pad is None or (y2 - y1) >= width * (1 - 1e-12):
                count = by.size  # the whole line x = x_g: w(x_g, y) = 0 for all y
            else:
                count = max(2, min(by.size - 1, math.ceil(by.size * (y2 - y1) / width)))
            for y in np.linspace(y1, y2, count):
                rows.append(self._point_row((g.at, y)))
                if g.rotation == "clamped":
                    rows.append(self._point_row((g.at, y), 1) * self.blade.span)
        C = np.array(rows)
        C /= np.linalg.norm(C, axis=1, keepdims=True)
        null = scipy.linalg.null_space(C, rcond=1e-10)
        if null.shape[1] == 0:
            raise StudyError("guide: the guide constraints leave no degrees of freedom")
        return null

    def stress_field(self, **overrides):
        """The in-plane stress field at a parameter point, as a :class:`~sawblade.stress.StressField`.

        The strain (with the speed term ``eta rho h c^2``), tilt, crown, roll
        tensioning, a measured profile and the plane-stress fields of the
        cutting (in-line follower) and feed loads on the cutting edge, each at
        its magnitude [N/m]. Follower loads away from the cutting edge and the
        ``xi`` response are uniform across the width and included in the strain.
        """
        from . import stress as st

        p = self.resolve(**overrides)
        b, span = self.blade.width, self.blade.span
        rho_h = self.blade.material.density * self.blade.thickness
        strain = p["tension"] + p["eta"] * rho_h * b * p["speed"] ** 2
        field = strain * st.strain(b)
        for name, unit in (("tilt", st.tilt), ("crown", st.crown), ("tensioning", st.roll_tensioning)):
            if p[f"stress.{name}"]:
                field = field + p[f"stress.{name}"] * unit(b)
        measured = self.stress.profile_function()
        if measured is not None:
            field = field + st.tensioning_profile(b, measured, label="stress.profile")
        kwargs = {} if self.cutting_terms is None else {"terms": self.cutting_terms}
        for k, load in enumerate(self.loads):
            value = p[f"load.{k}.value"]
            x1, x2 = load.extent(span)
            if load.kind == "feed":
                field = field + value * st.cutting_normal(span, b, x1, x2, **kwargs)
            elif load.kind == "follower" and load.inline and load.edge == "cutting":
                field = field + value * st.cutting_tangential(span, b, x1, x2, **kwargs)
                field = field + (-p["xi"] * value * (x2 - x1)) * st.strain(b)
        return field

    # -- what differs from a beam -------------------------------------------
    def shape_functions(self, points, derivative=0):
        """Trial functions at points ``(x, y)`` [m], shape (len(points), size).

        ``derivative`` differentiates along the band (x).
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.shape[-1] != 2:
            raise ValueError("plate shape functions need points as (x, y) pairs")
        X = self.basis_x.evaluate(pts[:, 0], derivative)
        Y = self.basis_y.evaluate(pts[:, 1])
        phi = (X[:, :, None] * Y[:, None, :]).reshape(pts.shape[0], -1)
        return phi if self.transform is None else phi @ self.transform

    def grid(self, nx=61, ny=21):
        """A grid over the plate: ``(x, y, points)`` for contour plots [m]."""
        x = np.linspace(0.0, self.blade.span, nx)
        y = np.linspace(0.0, self.blade.width, ny)
        gx, gy = np.meshgrid(x, y, indexing="ij")
        return x, y, np.column_stack([gx.ravel(), gy.ravel()])

    def analytic_critical_speed(self, **overrides):
        """Closed-form divergence speed [m/s] of the bare, uniformly strained plate, or None.

        At zero frequency the gyroscopic terms vanish; with ``nu = 0`` the
        y-uniform mode is exact and diverges first:
        ``c_cr^2 = (R0 / b + D (pi/l)^2) / (rho h (1 - eta))``. For ``nu != 0``
        free edges curl (anticlastic bending) and the speed is
        ``c_cr^2 = (R0 / (b rho h) + (omega_0 l / pi)^2) / (1 - eta)`` with
        ``omega_0`` the lowest Levy frequency of the untensioned plate: no
        closed form, so None.
        """
        p = self.resolve(**overrides)
        if (self.loads or self.guides or self.end_kinds != ("pinned", "pinned")
                or any(p[k] for k in p if k.endswith(".k_R")) or self.blade.material.poisson_ratio != 0.0
                or any(p[f"stress.{k}"] for k in ("tilt", "crown", "tensioning"))):
            return None
        if p["eta"] >= 1.0:
            return math.inf
        blade = self.blade
        stiff = p["tension"] / blade.width + blade.plate_rigidity * (math.pi / blade.span) ** 2
        rho_h = blade.material.density * blade.thickness
        return math.sqrt(stiff / (rho_h * (1.0 - p["eta"]))) if stiff > 0 else 0.0

    def with_discretisation(self, basis=None, terms=None, degrees=None):
        """The same plate with another basis or terms.

        ``terms`` may be ``(nx, ny)`` or a single number of terms along the band
        (``ny`` then scales in proportion). ``degrees`` (polynomial basis) gives
        each element's degree along the band instead of ``terms[0]``.
        """
        d = self.discretisation
        nx, ny = d.terms
        if terms is None:
            new_terms = (nx, ny)
        elif isinstance(terms, (tuple, list)):
            new_terms = (int(terms[0]), int(terms[1]))
        else:
            new_terms = (int(terms), max(2, int(round(ny * int(terms) / nx))))
        new = PlateSystem(self.blade, self.operation, self.loads, self.actuators, self.sensors,
                          Discretisation(basis=d.basis if basis is None else basis, terms=new_terms),
                          self.extra_breakpoints, self.guides, self.stress, self.cutting_terms, self.damping,
                          degrees=degrees, observed=self.observed, ends=self.ends)
        new.parameters = dict(self.parameters)
        return new
