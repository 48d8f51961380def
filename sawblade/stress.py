"""In-plane stress fields of the blade: strain, tilt, crown, tensioning, cutting.

The blade is the strip ``0 <= x <= l`` (along the band, which travels in
``+x``), ``0 <= y <= b`` (across; ``y = 0`` is the cutting, tooth edge). A
field gives the stress resultants ``N_x``, ``N_xy``, ``N_y`` [N/m], tensile
positive, positive shear elongating the diagonal from ``(0, 0)`` to
``(l, b)`` (the thesis's convention, MODEL.md section 2). Every part of the
stress is linear in its own magnitude, so each function here returns the
field of a *unit* magnitude; the plate model scales and sums them
(``R0 * strain(b) + k_f * cutting_tangential(...)``).

==========================  =============================================  ============
function                    ``N_x`` across the width (``eta = y / b``)     magnitude
==========================  =============================================  ============
:func:`strain`              ``1 / b``                                      N (force)
:func:`tilt`                ``1 - 2 eta``: +1 cutting edge, -1 back        N/m
:func:`crown`               ``1 - 12 (eta - 1/2)^2``: +1 middle, -2 edges  N/m
:func:`roll_tensioning`     ``(12 (eta - 1/2)^2 - 1) / 2``: +1 edges,      N/m
                            -1/2 middle
:func:`tensioning_profile`  any self-equilibrated ``f(y)``                 N/m
:func:`cutting_tangential`  plane-stress field of an edge traction         N/m
:func:`cutting_normal`      plane-stress field of an edge feed traction    N/m
==========================  =============================================  ============

The first five are uniform along the band (``N_xy = N_y = 0``,
:attr:`StressField.is_separable`), so the plate's stress stiffness is a
Kronecker product; the cutting fields vary in both directions and need 2-D
quadrature. Resultants across a section (:meth:`StressField.resultants`) are
``F = int N_x dy`` [N], ``V = int N_xy dy`` [N] and the moment about the
centre line ``M = int N_x (y - b/2) dy`` [N m], positive when the back edge
carries more tension.

Cutting (thesis section 3.3)
----------------------------
A uniform tangential traction ``q_t`` [N/m] on the cutting edge over
``x1 <= x <= x2`` acts on the band in ``-x`` (against its travel: the wood
resists the teeth), so ``N_xy(x, 0) = q_t``; a uniform feed traction ``q_n``
[N/m] pushes the edge into the blade (``+y``), so ``N_y(x, 0) = -q_n``. The
back edge is free. The band continues beyond the span and the drive wheel
downstream reacts the load: far upstream the stress vanishes; downstream of
the load the accumulated force ``F = q_t (x2 - x1)``, the shear
``V = -q_n (x2 - x1)`` and the moment ``M(x) = -F b/2 - q_n (x2 - x1)(x - x_c)``
(``x_c`` the segment's middle) are carried as in beam theory: the tangential
load raises the downstream tension and shifts it towards the cutting edge, as
``R(x)`` of MODEL.md section 1; the feed load bends the band in its plane like
a cantilever held at the drive wheel. (Other in-plane supports are a
traction-free :func:`beam_field` added to this.)

The plane-stress problem is solved with an Airy stress function ``phi``
(``N_x = phi_yy``, ``N_y = phi_xx``, ``N_xy = -phi_xy``, ``del^4 phi = 0``; the
elastic constants drop out) on the band made periodic with a period ``L``
longer than the span (default ``l + 10 b``), centred on it:

- The mean traction (``n = 0``), which no periodic term can carry, gives the
  polynomial (beam-theory) solution of a uniform edge traction plus a
  Saint-Venant beam field, its constants chosen so that the section
  resultants on the period window equal those of the single load.
- Every Fourier term ``c_n exp(i k_n x)`` of the edge traction,
  ``k_n = 2 pi n / L``, has the exact strip solution
  ``phi = Phi_n(y) exp(i k_n x)``,
  ``Phi = (A + B k y) e^{-k y} + (C + D k (b - y)) e^{-k (b - y)}`` (the
  classical hyperbolic solution, written with decaying exponentials so that it
  stays well conditioned for large ``k``), whose four constants meet the
  tractions on both edges.
- Accelerated summation (the default): the part of each term that the loaded
  edge alone would give (``C = D = 0``, the half-plane solution) is summed
  over all ``n`` in closed form, with ``sum z^n / n = -log(1 - z)`` and
  ``sum z^n = z / (1 - z)``, ``z = exp(i k_1 (x - x_j + i y))``. What is left of
  each term is of order ``exp(-k_n b)``, so the series converges like
  ``exp(-2 pi b N / L)`` everywhere, including the loaded edge, whose
  tractions are then exact. With ``accelerated=False`` the plain truncated
  series is used, as in the thesis: it converges like ``exp(-2 pi y N / L)`` at
  a distance ``y`` from the loaded edge and like ``1/N`` on it, with the Gibbs
  overshoot at ``x1`` and ``x2``.

Every term is an exact solution, so the equilibrium equations and the free
back edge hold to rounding for any number of terms in the plain series (the
accelerated one meets the back edge to its truncation). The load's images one
period away add a field that decays like ``exp(-4.21 d / b)`` (the first
Papkovich-Fadle root) with ``d >= 10 b``: below 1e-15 over the span, and below
1e-9 over the whole period window ``[l/2 - L/2, l/2 + L/2]``, where the field
is valid. On the cutting edge ``N_x`` is logarithmically singular at ``x1`` and
``x2`` (as for any step in an edge traction); there the field is not finite.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .errors import StudyError

__all__ = [
    "StressField",
    "beam_field",
    "strain",
    "tilt",
    "crown",
    "roll_tensioning",
    "tensioning_profile",
    "thermal_tensioning",
    "cutting",
    "cutting_tangential",
    "cutting_normal",
    "default_cutting_terms",
    "series_terms",
]

COMPONENTS = ("N_x", "N_xy", "N_y")
EQUILIBRIUM_TOLERANCE = 1e-9
DEFAULT_PERIOD_PAD = 10.0   # period = span + DEFAULT_PERIOD_PAD * width
ACCELERATED_DECAY = 40.0    # accelerated default terms: k_N b = 40
SERIES_RESOLUTION = 256.0   # plain-series default terms: k_N b = 2 pi 256
_CHUNK = 2_000_000          # complex entries per evaluation block


# -- checks -------------------------------------------------------------------
def _number(key, value, low=-math.inf, high=math.inf, *, low_open=False):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise StudyError(f"{key} = {value!r}: expected a number")
    value = float(value)
    if not math.isfinite(value):
        raise StudyError(f"{key} = {value}: must be a finite number")
    if (value <= low if low_open else value < low) or value > high:
        left = "(" if low_open else "["
        raise StudyError(f"{key} = {value:g}: allowed range is {left}{low:g}, {high:g}]")
    return value


def _width(width):
    return _number("width", width, 0.0, low_open=True)


def series_terms(terms):
    if isinstance(terms, bool) or not isinstance(terms, numbers.Integral) or terms < 1:
        raise StudyError(f"terms = {terms!r}: must be an integer >= 1")
    return int(terms)


# -- components: unit fields ------------------------------------------------------
class _Profile:
    """``N_x = f(y)`` uniform along the band; ``N_xy = N_y = 0``."""

    def __init__(self, width, function, label):
        self.width, self.function, self.label = width, function, label

    def profile(self, y):
        return _call_profile(self.function, np.asarray(y, dtype=float))

    def evaluate(self, x, y):
        nx = np.broadcast_to(self.profile(y), np.broadcast_shapes(np.shape(x), np.shape(y)))
        zero = np.zeros(nx.shape)
        return nx.copy(), zero, zero.copy()

    def __repr__(self):
        return self.label


class _Beam:
    """Saint-Venant field: axial force, moment about the centre line, constant shear."""

    def __init__(self, width, force, moment, shear):
        self.width, self.force, self.moment, self.shear = width, force, moment, shear
        self.separable = shear == 0.0

    def profile(self, y):
        b = self.width
        return self.force / b + 12.0 * self.moment * (np.asarray(y, dtype=float) - 0.5 * b) / b**3

    def evaluate(self, x, y):
        b = self.width
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        eta = y / b
        nx = self.force / b + 12.0 * (self.moment + self.shear * x) * (eta - 0.5) / b**2
        nxy = 6.0 * self.shear * eta * (1.0 - eta) / b
        return nx, nxy, np.zeros(x.shape)

    def __repr__(self):
        return f"beam(force={self.force:g}, moment={self.moment:g}, shear={self.shear:g})"


class _Cutting:
    """Unit edge traction on ``y = 0``, ``x1 <= x <= x2``: part 'tangential' or 'normal'."""

    separable = False

    def __init__(self, span, width, x1, x2, part, terms, period, accelerated):
        self.span, self.width, self.x1, self.x2 = span, width, x1, x2
        self.part, self.terms, self.period, self.accelerated = part, terms, period, accelerated
        b, L = width, period
        length = x2 - x1
        n = np.arange(1, terms + 1)
        k = 2.0 * np.pi * n / L
        self.k = k
        # c_n = (1/L) int_{x1}^{x2} exp(-i k x) dx: the load's Fourier coefficients
        c = (np.exp(-1j * k * x1) - np.exp(-1j * k * x2)) / (1j * k * L)
        beta = k * b
        E = np.exp(-beta)
        one, zero = np.ones_like(beta), np.zeros_like(beta)
        # rows: Phi(0), Phi'(0)/k, Phi(b), Phi'(b)/k; columns: A, B, C, D
        matrix = np.stack([
            np.stack([one, zero, E, beta * E], -1),
            np.stack([-one, one, E, -(1.0 - beta) * E], -1),
            np.stack([E, beta * E, one, zero], -1),
            np.stack([-E, (1.0 - beta) * E, one, -one], -1),
        ], -2).astype(complex)
        rhs = np.zeros((terms, 4), dtype=complex)
        half = np.zeros((terms, 4), dtype=complex)
        if part == "tangential":      # N_xy(x, 0) = -i k Phi'(0) = c
            rhs[:, 1] = 1j * c / k**2
            half[:, 1] = 1j * c
        else:                         # N_y(x, 0) = -k^2 Phi(0) = -c
            rhs[:, 0] = c / k**2
            half[:, 0] = half[:, 1] = c
        # stress amplitudes k^2 (A, B, C, D) of each term, and what is left of them
        # once the half-plane part (the same traction, no back edge) is taken out
        self.coefficients = np.linalg.solve(matrix, rhs[..., None])[..., 0] * (k**2)[:, None]
        self.remainder = self.coefficients - half
        # mean traction: polynomial solution, constants from the window's mean resultants
        xa = -0.5 * (L - span)
        xb = xa + L
        xc = 0.5 * (xa + xb)
        tail = xb - x2
        mean1 = (0.5 * length**2 + length * tail) / L
        mean2 = (length**3 / 6.0 + 0.5 * length**2 * tail + 0.5 * length * tail**2) / L
        self.window = (xa, xb)
        self.mean_load = length / L
        if part == "tangential":
            self.force0 = mean1 - self.mean_load * xc
        else:
            p0 = self.mean_load
            self.shear0 = p0 * xc - mean1
            self.moment0 = p0 * (xc**2 + L**2 / 12.0) / 2.0 - self.shear0 * xc - mean2

    def __repr__(self):
        return (f"cutting_{self.part}(x1={self.x1:g}, x2={self.x2:g}, terms={self.terms}, "
                f"period={self.period:g}, accelerated={self.accelerated})")

    def _polynomial(self, x, y):
        """The n = 0 part: beam theory of the mean traction."""
        b = self.width
        eta = y / b
        if self.part == "tangential":
            t0 = self.mean_load
            nx = (t0 * x + self.force0) * (4.0 - 6.0 * eta) / b
            nxy = t0 * (1.0 - 4.0 * eta + 3.0 * eta**2)
            return nx, nxy, np.zeros(np.shape(nx))
        p0 = self.mean_load
        shear = -p0 * x + self.shear0
        moment = -0.5 * p0 * x**2 + self.shear0 * x + self.moment0
        nx = 12.0 * moment * (eta - 0.5) / b**2 + p0 * (-0.2 + 2.4 * eta - 6.0 * eta**2 + 4.0 * eta**3)
        nxy = 6.0 * shear * eta * (1.0 - eta) / b
        ny = -p0 * (1.0 - 3.0 * eta**2 + 2.0 * eta**3)
        return nx, nxy, ny

    def _half_plane(self, x, y):
        """All terms' half-plane parts summed in closed form (periodic, singular at the segment ends).

        With ``z_j = exp(2 pi i (x - x_j + i y) / L)``: ``sum z^n / n = -log(1 - z)``
        and ``sum z^n = z / (1 - z)``.
        """
        L = self.period
        P = 0.0
        Q = 0.0
        for xj, sign in ((self.x1, 1.0), (self.x2, -1.0)):
            one_minus_z = -np.expm1(2j * np.pi * ((x - xj) + 1j * y) / L)
            P = P - sign * np.log(one_minus_z) / (2j * np.pi)
            Q = Q + sign * (y / (1j * L)) * (1.0 - one_minus_z) / one_minus_z
        if self.part == "tangential":
            return 2.0 * (1j * (Q - 2.0 * P)).real, 2.0 * (P - Q).real, 2.0 * (-1j * Q).real
        return 2.0 * (Q - P).real, 2.0 * (1j * Q).real, -2.0 * (P + Q).real

    def _across(self, y, k, a):
        """Complex amplitudes of N_x, N_xy, N_y of each term at y: three (len(y), terms) arrays."""
        b = self.width
        y = y[:, None]
        t, s = k * y, k * (b - y)
        g, h = np.exp(-t), np.exp(-s)
        a1, a2, a3, a4 = (a[:, j] for j in range(4))
        nx = (a1 + a2 * (t - 2.0)) * g + (a3 + a4 * (s - 2.0)) * h
        nxy = -1j * ((-a1 + a2 * (1.0 - t)) * g + (a3 - a4 * (1.0 - s)) * h)
        ny = -((a1 + a2 * t) * g + (a3 + a4 * s) * h)
        return nx, nxy, ny

    def evaluate(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = x.shape
        x, y = x.ravel(), y.ravel()
        out = [np.array(v, dtype=float) for v in self._polynomial(x, y)]
        if self.accelerated:
            with np.errstate(divide="ignore", invalid="ignore"):
                for j, v in enumerate(self._half_plane(x, y)):
                    out[j] += v
            amplitudes = self.remainder
        else:
            amplitudes = self.coefficients
        ux, ix = np.unique(x, return_inverse=True)
        uy, iy = np.unique(y, return_inverse=True)
        grid = ux.size * uy.size <= 4 * max(x.size, 1)
        block = max(1, _CHUNK // max(ux.size + uy.size if grid else x.size, 1))
        for start in range(0, self.terms, block):
            k = self.k[start:start + block]
            a = amplitudes[start:start + block]
            if grid:
                wave = np.exp(1j * np.outer(ux, k))
                table = (wave @ np.concatenate(self._across(uy, k, a)).T).real
                for j in range(3):
                    out[j] += 2.0 * table[ix, j * uy.size + iy]
            else:
                step = max(1, _CHUNK // k.size)
                for lo in range(0, x.size, step):
                    sl = slice(lo, lo + step)
                    wave = np.exp(1j * np.outer(x[sl], k))
                    for j, amp in enumerate(self._across(y[sl], k, a)):
                        out[j][sl] += 2.0 * np.einsum("pn,pn->p", wave, amp).real
        return tuple(v.reshape(shape) for v in out)


def _call_profile(function, y):
    """``function(y)`` on an array, whether or not it is vectorised."""
    try:
        value = np.asarray(function(y), dtype=float)
        if value.shape != y.shape:
            value = np.broadcast_to(value, y.shape).copy()
    except (TypeError, ValueError):
        value = np.array([float(function(float(v))) for v in y.ravel()]).reshape(y.shape)
    return value


# -- the field ------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class StressField:
    """An in-plane stress field on the strip: a weighted sum of unit fields.

    Build fields with the functions of this module and combine them with
    ``+``, ``-`` and multiplication by a number (each part is linear in its
    magnitude): ``R0 * strain(b) + 2e3 * roll_tensioning(b)``.

    Parameters
    ----------
    width : float
        Blade width b [m].
    span : float or None
        Span l [m] of the fields that depend on x (cutting); None if uniform.
    parts : tuple of (float, component)
        Coefficients and unit fields.

    Notes
    -----
    Call ``field(x, y)`` with positions [m] (numpy arrays, broadcast together)
    for ``(N_x, N_xy, N_y)`` [N/m]. A cutting field is valid over its period
    window, which contains the span with a margin of ``5 b`` on either side.
    """

    width: float
    span: float | None = None
    parts: tuple = ()

    def __call__(self, x, y):
        """Stress resultants at points.

        Parameters
        ----------
        x, y : array_like
            Positions along the band and across the width [m], broadcast together.

        Returns
        -------
        N_x, N_xy, N_y : ndarray
            In-plane stress resultants [N/m], tensile positive, of the broadcast shape.
        """
        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        total = [np.zeros(shape) for _ in COMPONENTS]
        for coef, part in self.parts:
            for j, value in enumerate(part.evaluate(x, y)):
                total[j] += coef * value
        return tuple(total)

    @property
    def is_separable(self):
        """True when ``N_x`` depends on y only and ``N_xy = N_y = 0`` (Kronecker products apply)."""
        return all(getattr(part, "separable", True) for _, part in self.parts)

    def profile(self, y):
        """``N_x(y)`` [N/m] of a separable field at positions y [m] across the width.

        Raises
        ------
        StudyError
            If the field is not separable (:attr:`is_separable`).
        """
        if not self.is_separable:
            raise StudyError("profile: the field varies along the band (cutting); evaluate field(x, y)")
        y = np.asarray(y, dtype=float)
        total = np.zeros(y.shape)
        for coef, part in self.parts:
            total += coef * part.profile(y)
        return total

    def resultants(self, x, points=96):
        """Section resultants at stations along the band.

        Parameters
        ----------
        x : array_like
            Stations [m].
        points : int
            Gauss-Legendre points across the width.

        Returns
        -------
        force, shear, moment : ndarray
            ``F = int N_x dy`` [N], ``V = int N_xy dy`` [N] and
            ``M = int N_x (y - b/2) dy`` [N m] (positive: more tension at the back).
        """
        x = np.asarray(x, dtype=float)
        xi, wi = np.polynomial.legendre.leggauss(points)
        b = self.width
        y, w = 0.5 * b * (1.0 + xi), 0.5 * b * wi
        nx, nxy, _ = self(x[..., None], y)
        return nx @ w, nxy @ w, nx @ (w * (y - 0.5 * b))

    # -- arithmetic ---------------------------------------------------------
    def __add__(self, other):
        if isinstance(other, numbers.Real) and not isinstance(other, bool) and other == 0:
            return self
        if not isinstance(other, StressField):
            return NotImplemented
        if not math.isclose(self.width, other.width, rel_tol=1e-12):
            raise StudyError(f"cannot add stress fields of widths {self.width:g} and {other.width:g} m")
        if self.span is not None and other.span is not None and \
                not math.isclose(self.span, other.span, rel_tol=1e-12):
            raise StudyError(f"cannot add stress fields of spans {self.span:g} and {other.span:g} m")
        span = self.span if self.span is not None else other.span
        return StressField(self.width, span, self.parts + other.parts)

    __radd__ = __add__

    def __mul__(self, scale):
        if isinstance(scale, bool) or not isinstance(scale, numbers.Real):
            return NotImplemented
        scale = float(scale)
        if not math.isfinite(scale):
            raise StudyError(f"stress field scale = {scale}: must be a finite number")
        return StressField(self.width, self.span, tuple((scale * c, p) for c, p in self.parts))

    __rmul__ = __mul__

    def __neg__(self):
        return -1.0 * self

    def __sub__(self, other):
        if not isinstance(other, StressField):
            return NotImplemented
        return self + (-other)


# -- across-the-width profiles -------------------------------------------------------
def beam_field(width, force=0.0, moment=0.0, shear=0.0):
    """The Saint-Venant (beam-theory) field: an exact traction-free plane-stress field.

    Parameters
    ----------
    width : float
        Blade width b [m].
    force : float
        Axial force ``F = int N_x dy`` [N].
    moment : float
        Moment about the centre line at ``x = 0``, ``M = int N_x (y - b/2) dy`` [N m]
        (positive: more tension towards the back edge).
    shear : float
        Shear force ``V = int N_xy dy`` [N]; the moment then grows as ``M + V x``.

    Returns
    -------
    StressField
        ``N_x = F/b + 12 (M + V x)(y - b/2)/b^3``, ``N_xy = 6 V eta (1 - eta)/b``,
        ``N_y = 0`` (``eta = y/b``); separable when ``V = 0``.
    """
    b = _width(width)
    values = [_number(k, v) for k, v in (("force", force), ("moment", moment), ("shear", shear))]
    return StressField(b, None, ((1.0, _Beam(b, *values)),))


def strain(width):
    """Uniform ``N_x`` of a unit strain force.

    Parameters
    ----------
    width : float
        Blade width b [m].

    Returns
    -------
    StressField
        ``N_x = 1/b`` [N/m per N]: scale by the strain force
        ``R0 + eta rho b h c^2`` [N].
    """
    b = _width(width)
    return StressField(b, None, ((1.0, _Profile(b, lambda y: np.full(np.shape(y), 1.0 / b), "strain")),))


def tilt(width):
    """Linear ``N_x`` from wheel tilt: a pure moment, no net force.

    Parameters
    ----------
    width : float
        Blade width b [m].

    Returns
    -------
    StressField
        ``N_x = 1 - 2 y/b``: +1 [N/m] at the cutting edge, -1 at the back; its
        moment about the centre line is ``-b^2/6`` [N m per N/m]. Scale by the
        edge value [N/m]; positive tilt shifts the strain towards the cutting edge.
    """
    b = _width(width)
    return StressField(b, None, ((1.0, _Profile(b, lambda y: 1.0 - 2.0 * np.asarray(y) / b, "tilt")),))


def crown(width):
    """Parabolic ``N_x`` from wheel crown, symmetric, no net force.

    Parameters
    ----------
    width : float
        Blade width b [m].

    Returns
    -------
    StressField
        ``N_x = 1 - 12 (y/b - 1/2)^2``: +1 [N/m] at the middle, -2 at both edges,
        zero net force and moment. Scale by the middle value [N/m]. The same
        shape as :func:`roll_tensioning` (``crown = -2 roll_tensioning``).
    """
    b = _width(width)

    def f(y):
        s = np.asarray(y) / b - 0.5
        return 1.0 - 12.0 * s**2

    return StressField(b, None, ((1.0, _Profile(b, f, "crown")),))


def roll_tensioning(width):
    """Self-equilibrated parabola of roll tensioning: the middle lengthened, the edges tighter.

    Parameters
    ----------
    width : float
        Blade width b [m].

    Returns
    -------
    StressField
        ``N_x = (12 (y/b - 1/2)^2 - 1) / 2``: +1 [N/m] at both edges, -1/2 in the
        middle, zero net force and moment. Scale by the edge value [N/m].
    """
    b = _width(width)

    def f(y):
        s = np.asarray(y) / b - 0.5
        return 0.5 * (12.0 * s**2 - 1.0)

    return StressField(b, None, ((1.0, _Profile(b, f, "roll_tensioning")),))


def _moments(width, function):
    """``int f``, ``int f (y - b/2)`` and ``int |f|`` over the width (adaptive quadrature)."""
    from scipy.integrate import quad

    def f(t):
        value = _call_profile(function, np.array([t]))[0]
        if not math.isfinite(value):
            raise StudyError(f"tensioning profile: f({t:g}) = {value}: must be finite")
        return value

    # tolerances well inside the 1e-9 test, loose enough for QUADPACK not to stop on roundoff; full_output: its
    # IntegrationWarning not issued (silencing it with warnings.catch_warnings would make Python show every
    # warning it has shown again)
    size = quad(lambda t: abs(f(t)), 0.0, width, limit=400, epsabs=0.0, epsrel=1e-10, full_output=1)[0]
    tol = 1e-12 * size
    force = quad(f, 0.0, width, limit=400, epsabs=tol, epsrel=1e-11, full_output=1)[0]
    moment = quad(lambda t: f(t) * (t - 0.5 * width), 0.0, width, limit=400,
                  epsabs=tol * width, epsrel=1e-11, full_output=1)[0]
    return force, moment, size


def tensioning_profile(width, profile, *, label="tensioning"):
    """A self-equilibrated ``N_x(y)`` profile (roll tensioning, a heated cutting edge, ...).

    Parameters
    ----------
    width : float
        Blade width b [m].
    profile : callable
        ``profile(y) -> N_x`` [N/m] at positions y [m] across the width
        (vectorised or scalar).
    label : str
        Name shown in the field's repr.

    Returns
    -------
    StressField
        ``N_x = profile(y)``, ``N_xy = N_y = 0``: separable.

    Raises
    ------
    StudyError
        If the profile carries a net force or a moment: ``|int f dy|`` or
        ``|int f (y - b/2) dy| / (b/2)`` above ``1e-9 int |f| dy`` (adaptive
        quadrature, so kinks are fine), or if it is not callable or not finite.

    Examples
    --------
    >>> import numpy as np, sawblade.stress as st
    >>> field = st.tensioning_profile(0.2, lambda y: np.cos(2 * np.pi * y / 0.2))
    >>> field.is_separable
    True
    """
    return _equilibrated(_width(width), profile, label, 0.0)


def _equilibrated(b, profile, label, reference):
    if not callable(profile):
        raise StudyError(f"tensioning profile = {profile!r}: expected a callable f(y)")
    force, moment, size = _moments(b, profile)
    size = max(size, reference)
    limit = EQUILIBRIUM_TOLERANCE * size
    if abs(force) > limit:
        raise StudyError(f"tensioning profile is not self-equilibrated: net force int N_x dy = {force:.3e} N "
                         f"(allowed {limit:.1e}, 1e-9 of int |N_x| dy = {size:.3e} N)")
    if abs(moment) > 0.5 * b * limit:
        raise StudyError(f"tensioning profile is not self-equilibrated: moment int N_x (y - b/2) dy = "
                         f"{moment:.3e} N m (allowed {0.5 * b * limit:.1e})")
    return StressField(b, None, ((1.0, _Profile(b, profile, label)),))


def thermal_tensioning(width, temperature, thickness, youngs_modulus=200e9, expansion=12e-6):
    """The residual stress of a temperature rise across the width (a heated cutting edge).

    Parameters
    ----------
    width : float
        Blade width b [m].
    temperature : callable
        Temperature rise ``T(y)`` [K] at positions y [m].
    thickness : float
        Blade thickness h [m].
    youngs_modulus : float
        E [Pa].
    expansion : float
        Coefficient of thermal expansion alpha [1/K].

    Returns
    -------
    StressField
        ``N_x = -E h alpha (T(y) - T_1(y))`` [N/m], ``T_1`` the straight line
        fitted to ``T`` by least squares over the width: sections stay plane,
        so only the departure from linear strains the band (Saint-Venant, away
        from the ends). A hot cutting edge loses tension.
    """
    b = _width(width)
    h = _number("thickness", thickness, 0.0, low_open=True)
    E = _number("youngs_modulus", youngs_modulus, 0.0, low_open=True)
    alpha = _number("expansion", expansion, 0.0)
    if not callable(temperature):
        raise StudyError(f"temperature = {temperature!r}: expected a callable T(y)")
    total, first, size = _moments(b, temperature)
    mean, slope = total / b, 12.0 * first / b**3

    def f(y):
        y = np.asarray(y, dtype=float)
        return -E * h * alpha * (_call_profile(temperature, y) - mean - slope * (y - 0.5 * b))

    # a linear temperature leaves rounding only: judge it against the temperature's own size
    return _equilibrated(b, f, "thermal_tensioning", 1e-3 * E * h * alpha * size)


# -- cutting --------------------------------------------------------------------
def default_cutting_terms(span, width, period=None, accelerated=True):
    """Default number of Fourier terms of a cutting field.

    Parameters
    ----------
    span, width : float
        l and b [m].
    period : float, optional
        Period L [m]; ``l + 10 b`` if omitted.
    accelerated : bool
        Whether the half-plane parts are summed in closed form.

    Returns
    -------
    int
        Accelerated: ``ceil(40 L / (2 pi b))``, so that the last term's
        remainder, ``~ exp(-k_N b)``, is below 1e-17. Plain series:
        ``ceil(256 L / b)`` (shortest wavelength ``b / 256``: converged to about
        1e-7 for ``y >= b / 100``, like ``1/N`` on the loaded edge).
    """
    period = span + DEFAULT_PERIOD_PAD * width if period is None else period
    if accelerated:
        return int(math.ceil(ACCELERATED_DECAY * period / (2.0 * np.pi * width)))
    return int(math.ceil(SERIES_RESOLUTION * period / width))


def _segment(span, width, x1, x2):
    l = _number("span", span, 0.0, low_open=True)
    b = _width(width)
    x1 = _number("x1", x1, 0.0, l)
    x2 = _number("x2", x2, 0.0, l)
    if x1 >= x2:
        raise StudyError(f"x1 = {x1:g}, x2 = {x2:g}: the cutting segment needs x1 < x2")
    return l, b, x1, x2


def _cutting_part(part, span, width, x1, x2, terms, period, accelerated):
    l, b, x1, x2 = _segment(span, width, x1, x2)
    if period is None:
        period = l + DEFAULT_PERIOD_PAD * b
    period = _number("period", period, l, low_open=True)
    accelerated = bool(accelerated)
    terms = default_cutting_terms(l, b, period, accelerated) if terms is None else series_terms(terms)
    return StressField(b, l, ((1.0, _Cutting(l, b, x1, x2, part, terms, period, accelerated)),))


def cutting_tangential(span, width, x1, x2, terms=None, period=None, accelerated=True):
    """Plane-stress field of a unit tangential cutting traction on ``x1 <= x <= x2``.

    Parameters
    ----------
    span : float
        Span l [m].
    width : float
        Blade width b [m].
    x1, x2 : float
        The loaded segment of the cutting edge, ``0 <= x1 < x2 <= l`` [m].
    terms : int, optional
        Fourier terms (default :func:`default_cutting_terms`).
    period : float, optional
        Period L > l of the Fourier series [m] (default ``l + 10 b``).
    accelerated : bool
        Sum every term's half-plane part in closed form (default): the loaded
        edge's tractions are then exact (no Gibbs overshoot) and the rest of
        the series converges like ``exp(-2 pi b N / L)``. False: the plain
        truncated series, as in the thesis.

    Returns
    -------
    StressField
        The stress [N/m per N/m] of ``q_t = 1`` acting on the band in ``-x``
        along ``y = 0`` (``N_xy(x, 0) = 1`` on the segment). Downstream it carries
        ``F = x2 - x1`` with ``N_x = F (4 - 6 y/b) / b``: the tension rises by the
        accumulated load, more at the cutting edge.

    Raises
    ------
    StudyError
        If x1 or x2 is outside ``[0, l]`` or ``x1 >= x2`` (the message names
        them), or another argument is out of range.

    Notes
    -----
    For the full span (``x1 = 0, x2 = l``), away from the ends, the field is the
    elementary one: ``N_x = x (4 - 6 y/b) / b``,
    ``N_xy = 1 - 4 y/b + 3 y^2/b^2``, ``N_y = 0``. ``N_x`` is logarithmically
    singular at the segment's ends on the edge. Method: module docstring.

    Examples
    --------
    >>> import sawblade.stress as st
    >>> field = st.cutting_tangential(1.0, 0.05, 0.0, 1.0)
    >>> [round(float(v), 9) + 0.0 for v in field(0.5, 0.0)]
    [40.0, 1.0, 0.0]
    """
    return _cutting_part("tangential", span, width, x1, x2, terms, period, accelerated)


def cutting_normal(span, width, x1, x2, terms=None, period=None, accelerated=True):
    """Plane-stress field of a unit feed traction pushing the cutting edge into the blade.

    Parameters
    ----------
    span : float
        Span l [m].
    width : float
        Blade width b [m].
    x1, x2 : float
        The loaded segment of the cutting edge, ``0 <= x1 < x2 <= l`` [m].
    terms : int, optional
        Fourier terms (default :func:`default_cutting_terms`).
    period : float, optional
        Period L > l of the Fourier series [m] (default ``l + 10 b``).
    accelerated : bool
        Sum every term's half-plane part in closed form (default): the loaded
        edge's tractions are then exact (no Gibbs overshoot) and the rest of
        the series converges like ``exp(-2 pi b N / L)``. False: the plain
        truncated series, as in the thesis.

    Returns
    -------
    StressField
        The stress [N/m per N/m] of ``q_n = 1`` in ``+y`` on ``y = 0``
        (``N_y(x, 0) = -1`` on the segment). Downstream the band carries the
        shear ``V = -(x2 - x1)`` and the moment ``M = -(x2 - x1)(x - x_c)``
        (``x_c = (x1 + x2)/2``): a cantilever held at the drive wheel, the
        cutting edge in tension.

    Raises
    ------
    StudyError
        If x1 or x2 is outside ``[0, l]`` or ``x1 >= x2`` (the message names
        them), or another argument is out of range.

    Notes
    -----
    Other in-plane supports add a traction-free :func:`beam_field`: held in
    the plane at ``x = 0`` and ``x = l`` (moment-free there) instead,
    ``cutting_normal(...) + beam_field(b, shear=(x2 - x1) (l - x_c) / l)``
    over the span.
    """
    return _cutting_part("normal", span, width, x1, x2, terms, period, accelerated)


def cutting(span, width, x1, x2, tangential=1.0, normal=0.0, terms=None, period=None, accelerated=True):
    """The cutting load's field: ``tangential * cutting_tangential + normal * cutting_normal``.

    Parameters
    ----------
    span : float
        Span l [m].
    width : float
        Blade width b [m].
    x1, x2 : float
        The loaded segment of the cutting edge, ``0 <= x1 < x2 <= l`` [m].
    tangential : float
        ``q_t`` [N/m], acting on the band against its travel (``-x``).
    normal : float
        ``q_n`` [N/m], the feed pushing the edge into the blade (``+y``).
    terms : int, optional
        Fourier terms (default :func:`default_cutting_terms`).
    period : float, optional
        Period L > l of the Fourier series [m] (default ``l + 10 b``).
    accelerated : bool
        Sum every term's half-plane part in closed form (default): the loaded
        edge's tractions are then exact (no Gibbs overshoot) and the rest of
        the series converges like ``exp(-2 pi b N / L)``. False: the plain
        truncated series, as in the thesis.

    Returns
    -------
    StressField
        [N/m]. A part whose magnitude is zero is left out.

    Raises
    ------
    StudyError
        If x1 or x2 is outside ``[0, l]`` or ``x1 >= x2`` (the message names
        them), or another argument is out of range.
    """
    l, b, x1, x2 = _segment(span, width, x1, x2)
    q_t = _number("tangential", tangential)
    q_n = _number("normal", normal)
    field = StressField(b, l)
    for q, part in ((q_t, "tangential"), (q_n, "normal")):
        if q != 0.0:
            field = field + q * _cutting_part(part, l, b, x1, x2, terms, period, accelerated)
    return field


