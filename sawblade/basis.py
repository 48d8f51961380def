"""One-dimensional Ritz trial functions on a span ``0 <= x <= l``.

By default every function of a basis vanishes at both ends (the geometric
boundary conditions of a simply supported band); the natural conditions
(``w_xx = 0`` for a pinned beam) are left to the variational principle. The
polynomial basis also holds the slope at a clamped end (``w = w_x = 0``) and
leaves value and slope free at an elastic or free end (``ends``), where the
end springs' energy, not the functions, restrains them.

Two families:

* :class:`SineBasis`: ``sin(n pi x / l)``, the stationary string's modes, with
  closed-form integrals. Exact at rest, but converges only algebraically once
  the band moves or a point load kinks the mode.
* :class:`PiecewisePolynomialBasis`: Legendre polynomials on elements between
  breakpoints (load points, region ends, transducers), joined with continuous value
  (strings) or value and slope (beams). Evaluated by the three-term recurrence
  and orthonormalised by an SVD null space of the joining conditions, it stays
  accurate at any number of terms and converges spectrally for point loads.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .bounds import MAX_TERMS, brief
from .errors import StudyError

__all__ = ["Basis", "SineBasis", "PiecewisePolynomialBasis", "legendre_derivatives", "make_basis", "END_KINDS",
           "held_at_end"]

#: What a basis holds at an end: ``"pinned"`` the value (``w = 0``), ``"clamped"`` value and slope,
#: ``"free"`` nothing (an elastic or free end: springs, not the functions, restrain it).
END_KINDS = ("pinned", "clamped", "free")

#: The shortest element, relative to the span: an element of length ``h`` is stiffer than the span by about
#: ``(span / h)^4`` (bending), 1e16 here, the reciprocal of double precision; shorter ones leave the lowest
#: modes to rounding (two plate guides 5e-6 of the span apart: the lowest frequency 0.5 % off, no warning)
MIN_ELEMENT = 1e-4


def held_at_end(kind, continuity):
    """The nodal data a basis holds at an end: ``(value held, slope held)``.

    Parameters
    ----------
    kind : {"pinned", "clamped", "free"}
        The end's kind (:data:`END_KINDS`).
    continuity : {0, 1}
        0 for strings (no slope condition: ``"clamped"`` is refused), 1 for beams.
    """
    if kind not in END_KINDS:
        raise StudyError(f"end kind {kind!r}: allowed values are {', '.join(map(repr, END_KINDS))}")
    if kind == "clamped" and continuity == 0:
        raise StudyError("end model = 'clamped': a string has no slope condition (clamp a beam or a plate)")
    return kind != "free", kind == "clamped"


def legendre_derivatives(xi, degree, derivatives):
    """Legendre polynomials and their derivatives by recurrence.

    Parameters
    ----------
    xi : array_like
        Points in ``[-1, 1]``.
    degree : int
        Highest polynomial degree p.
    derivatives : int
        Highest derivative order d.

    Returns
    -------
    ndarray, shape (d + 1, len(xi), p + 1)
        ``out[k, i, n]`` is the k-th derivative of ``P_n`` at ``xi[i]``.

    Notes
    -----
    ``(n + 1) P_{n+1} = (2n + 1) xi P_n - n P_{n-1}`` for the values and
    ``P^{(k)}_{n+1} = P^{(k)}_{n-1} + (2n + 1) P^{(k-1)}_n`` for derivatives;
    both are stable, unlike power-series coefficients.
    """
    xi = np.asarray(xi, dtype=float)
    out = np.zeros((derivatives + 1, xi.size, degree + 1))
    out[0, :, 0] = 1.0
    if degree >= 1:
        out[0, :, 1] = xi
    for n in range(1, degree):
        out[0, :, n + 1] = ((2 * n + 1) * xi * out[0, :, n] - n * out[0, :, n - 1]) / (n + 1)
    for k in range(1, derivatives + 1):
        for n in range(0, degree):
            previous = out[k, :, n - 1] if n >= 1 else 0.0
            out[k, :, n + 1] = previous + (2 * n + 1) * out[k - 1, :, n]
    return out


class Basis:
    """Trial functions on ``[0, span]`` (vanishing at both ends unless ``ends`` free them).

    Subclasses provide :meth:`evaluate` and the number of Gauss points per
    piece that integrates products of two functions exactly (or to rounding).

    Attributes
    ----------
    span : float
        Length l [m].
    size : int
        Number of functions (the degrees of freedom).
    breakpoints : ndarray
        Sorted points ``0 = x_0 < ... < x_E = l`` where derivatives may jump [m].
    ends : tuple of str
        What the functions hold at ``x = 0`` and ``x = l`` (:data:`END_KINDS`).
    """

    span: float
    size: int
    breakpoints: np.ndarray
    quadrature_points: int
    ends: tuple = ("pinned", "pinned")

    def evaluate(self, x, derivative=0):
        """Values of the functions or a derivative at points.

        Parameters
        ----------
        x : array_like
            Points in ``[0, span]`` [m].
        derivative : int
            Order of the x-derivative.

        Returns
        -------
        ndarray, shape (len(x), size)
            At a breakpoint, a derivative that jumps is the mean of its one-sided
            limits (what a global Galerkin model converges to).
        """
        raise NotImplementedError

    def quadrature(self, x1=0.0, x2=None, splits=()):
        """Gauss-Legendre nodes and weights on ``[x1, x2]``.

        The interval is cut at the basis breakpoints and at ``splits`` (where an
        integrand weight has a kink or a jump), so integrals of products of basis
        functions times piecewise-linear weights are exact.

        Returns
        -------
        nodes, weights : ndarray
        """
        x2 = self.span if x2 is None else x2
        cuts = np.concatenate(([x1, x2], self.breakpoints, np.asarray(splits, dtype=float)))
        cuts = np.unique(cuts[(cuts >= x1) & (cuts <= x2)])
        xi, wi = np.polynomial.legendre.leggauss(self.quadrature_points)
        a, b = cuts[:-1], cuts[1:]
        keep = b - a > 1e-14 * self.span
        a, b = a[keep], b[keep]
        nodes = (0.5 * (a + b))[:, None] + (0.5 * (b - a))[:, None] * xi[None, :]
        weights = (0.5 * (b - a))[:, None] * wi[None, :]
        return nodes.ravel(), weights.ravel()

    def closed_form(self, i, j):
        """The whole-span integral of ``phi^(i) phi^(j)`` in closed form, or None."""
        return None


class SineBasis(Basis):
    """``phi_n(x) = sin(n pi x / l)``, ``n = 1 .. terms``.

    Parameters
    ----------
    span : float
        Length l [m].
    terms : int
        Number of functions.
    """

    def __init__(self, span, terms):
        self.span = float(span)
        self.size = int(terms)
        self.ends = ("pinned", "pinned")
        self.breakpoints = np.array([0.0, self.span])
        self.quadrature_points = 2 * self.size + 24
        self.wavenumbers = np.arange(1, self.size + 1) * np.pi / self.span

    def __repr__(self):
        return f"SineBasis(span={self.span:g}, terms={self.size})"

    def evaluate(self, x, derivative=0):
        x = np.atleast_1d(np.asarray(x, dtype=float))
        k = self.wavenumbers
        return k**derivative * np.sin(np.outer(x, k) + 0.5 * np.pi * derivative)

    def closed_form(self, i, j):
        n = np.arange(1, self.size + 1)
        half = 0.5 * self.span
        if i == j:
            return np.diag(half * self.wavenumbers ** (2 * i))
        if (i, j) in ((0, 1), (1, 0)):
            m, nn = np.meshgrid(n, n, indexing="ij")
            odd = (m + nn) % 2 == 1
            g = np.zeros((self.size, self.size))
            g[odd] = 2.0 * m[odd] * nn[odd] / (m[odd] ** 2 - nn[odd] ** 2)
            return g if (i, j) == (0, 1) else g.T
        return None


class PiecewisePolynomialBasis(Basis):
    """Spectral elements: Legendre polynomials on elements between breakpoints.

    Parameters
    ----------
    span : float
        Length l [m].
    terms : int
        Degrees of freedom of the whole span.
    breakpoints : sequence of float
        Interior points where the true mode may have a kink [m]; elements end
        there. Empty for one global polynomial element.
    continuity : {0, 1}
        0 joins values (strings), 1 joins values and slopes (beams).
    degrees : sequence of int, optional
        Explicit degree of each element (``terms`` then follows from them).
    wavenumbers : sequence of (x1, x2, k)
        Local wavenumbers [1/m] of what acts over ``[x1, x2]`` (a stiff pad,
        ``(k / EI)^(1/4)``): elements there count as longer when the degrees
        are shared out.
    optional : sequence of float or (float, int)
        Element ends taken in order as long as ``terms`` allow (transducer and
        response points) [m]: every element its lowest degree, and with a
        pair ``(x, m)`` at least ``m`` terms per element.
    ends : (str, str)
        What the functions hold at ``x = 0`` and ``x = l``: ``"pinned"``
        (``w = 0``, the default), ``"clamped"`` (``w = w_x = 0``, beams) or
        ``"free"`` (neither: an elastic or free end).
    sprung : (bool, bool)
        Per end, True where springs act on what the end leaves free (an
        elastic end: ``k_T`` on its value, ``k_R`` on its slope). The functions
        that carry them are then orthonormalised after all the others (see
        Notes).
    sprung_points : sequence of (float, int)
        Element ends ``(x, kind)`` [m] where a point spring acts on the value
        (``kind`` 0: a point spring) or the slope (1: a guide's rotational
        spring): that nodal function is orthonormalised last too, at an end
        of the span as well where the end leaves it free (a free end's value).
        An ``x`` that is no element end is ignored.

    Notes
    -----
    On each element functions are combinations of Legendre polynomials,
    evaluated by recurrence. The global functions are hierarchical: nodal
    functions (hats for strings; Hermite cubics for the value and slope of
    beams) and, in each element, interior functions of rising degree that vanish
    at its ends (with their slope, for beams). At the two ends of the span
    the nodal functions of what the end does not hold are kept: the slope at
    a pinned end, value and slope at a free end, none at a clamped one, so a
    clamped end is exact (every function has zero slope there) and an elastic
    end has its value and slope free. Householder QR orthonormalises
    them in order of degree, so the bare band's mass matrix is the identity and
    the lowest modes are resolved by low-degree functions at any number of
    terms. The nodal functions of a sprung end (``sprung``) come last
    instead: orthonormalised in order, every function after them would take
    part of their end value and slope, and a spring would enter every entry of
    the stiffness, ``k_R phi_m'(x_e) phi_n'(x_e)``, rounding the blade's own
    stiffness away (by ``eps k_R |phi'(x_e)|^2``: past 1e8 N m/rad for 30
    terms of a 0.9 m beam) where a stiff spring nearly holds the end. Last,
    they alone have a value and slope there (the others hold both to
    rounding), so the springs sit in their rows and columns, and the model
    tends to the pinned or clamped one as ``1 / k``. The functions span the
    same space either way; free ends keep the order of degree, in which the
    rigid-body modes are exact. The same holds for a stiff point spring
    (``sprung_points``), inside the span or at a free end: its node's value
    (or slope) function comes last, and the spring sits on it alone.

    Degrees are shared out half equally among the elements and half in
    proportion to their (effective) lengths, so that a short element between
    close load points or guides is not left at the lowest degree, where it
    would limit the whole model's accuracy.
    """

    def __init__(self, span, terms, breakpoints=(), continuity=0, degrees=None, wavenumbers=(), optional=(),
                 ends=("pinned", "pinned"), sprung=(False, False), sprung_points=()):
        self.span = float(span)
        self.continuity = int(continuity)
        self.ends = tuple(ends)
        if len(self.ends) != 2:
            raise StudyError(f"ends = {ends!r}: expected the kinds at x = 0 and x = l")
        self.sprung = tuple(bool(side) for side in sprung)
        self.sprung_points = tuple((float(x), int(kind)) for x, kind in sprung_points)
        self._held = [held_at_end(kind, self.continuity) for kind in self.ends]
        merged = self._merge([], breakpoints)
        self._check_lengths(merged)
        # optional element ends (transducer and response points), in the order
        # given, as long as the terms leave every element its lowest degree
        # (with explicit degrees: as long as there are degrees for them) and no element is too short
        for item in optional:
            x, per_element = (item, 0) if np.ndim(item) == 0 else item
            more = self._merge(merged, [x])
            elements = len(more) + 1
            if degrees is None:
                fits = max(2 * elements if self.continuity else elements - 1, per_element * elements) <= terms
            else:
                fits = elements <= len(degrees)
            if fits and (len(more) == len(merged) or self._shortest(more)[0] >= MIN_ELEMENT * self.span * (1.0 - 1e-9)):
                merged = more
        self.breakpoints = np.array([0.0, *merged, self.span])
        lengths = np.diff(self.breakpoints)
        elements = lengths.size
        held = sum(value + (slope if self.continuity else 0) for value, slope in self._held)
        constraints = held + (elements - 1) * (self.continuity + 1)
        minimum_local = 2 * self.continuity + 2
        minimum_terms = elements * minimum_local - constraints
        if degrees is not None:
            try:
                counts = np.asarray(degrees, dtype=float).ravel()
            except (TypeError, ValueError):
                counts = np.array([0.5])   # not numbers: refused below
            if counts.size != elements or not np.all(np.isfinite(counts) & (counts == np.round(counts))) \
                    or counts.min() < minimum_local - 1:
                raise StudyError(f"degrees = {brief(degrees)}: need {elements} whole degrees >= {minimum_local - 1}")
            counts = counts.astype(int) + 1
            terms = int(counts.sum() - constraints)
            if terms > MAX_TERMS:   # before the basis is built: its integrals grow with the square of the degrees
                raise StudyError(f"degrees = {brief(degrees)}: {terms} terms; allowed: at most {MAX_TERMS}")
        elif terms < max(minimum_terms, 1):
            raise StudyError(
                f"discretisation.terms = {terms}: the piecewise polynomial basis with "
                f"{elements} element{'s' if elements != 1 else ''} needs at least {max(minimum_terms, 1)} terms"
            )
        else:
            counts = _share_degrees(self.breakpoints, terms + constraints, minimum_local, wavenumbers)
        self.degrees = counts - 1
        self.constraints = int(constraints)
        self.size = int(terms)
        self.lengths = lengths
        self.offsets = np.concatenate(([0], np.cumsum(counts)))
        self.quadrature_points = int(self.degrees.max()) + 2
        self.transform = self._hierarchical()

    def _shortest(self, interior):
        """``(length, start)`` of the shortest element between ``0``, the sorted ``interior`` points and the span."""
        ends = np.array([0.0, *interior, self.span])
        k = int(np.argmin(np.diff(ends)))
        return float(ends[k + 1] - ends[k]), float(ends[k])

    def _check_lengths(self, interior):
        """Refuse element ends (guides, load points, region ends) closer than :data:`MIN_ELEMENT` of the span."""
        length, start = self._shortest(interior)
        if length < MIN_ELEMENT * self.span * (1.0 - 1e-9):   # (within rounding of the bound: allowed)
            raise StudyError(
                f"element ends at x = {start:.9g} and {start + length:.9g} m (guides, load points or region ends, "
                f"the span's ends) are {length:.3g} m apart: allowed at least {MIN_ELEMENT:g} of the span "
                f"({MIN_ELEMENT * self.span:.3g} m; an element that short is about (span / h)^4 = "
                f"{(self.span / length) ** 4:.1g} times stiffer than the blade, beyond double precision); move them "
                "apart, or make them one point (two guides that close hold the slope: one guide with "
                "rotation = 'clamped')")

    def _merge(self, merged, points):
        """Sorted interior points of ``merged`` and ``points``, closer ones than 1e-9 l merged."""
        interior = np.sort(np.concatenate([np.asarray(merged, dtype=float),
                                           np.asarray(points, dtype=float).ravel()]))
        interior = interior[(interior > 1e-9 * self.span) & (interior < self.span * (1 - 1e-9))]
        out = []
        for x in interior:
            if not out or x - out[-1] > 1e-9 * self.span:
                out.append(float(x))
        return out

    def __repr__(self):
        ends = "" if self.ends == ("pinned", "pinned") else f", ends={self.ends}"
        return (f"PiecewisePolynomialBasis(span={self.span:g}, terms={self.size}, "
                f"elements={self.lengths.size}, degrees={self.degrees.tolist()}{ends})")

    def _local(self, element, xi, derivative):
        """Derivative ``derivative`` of element's orthonormal Legendre functions."""
        p = self.degrees[element]
        h = self.lengths[element]
        table = legendre_derivatives(xi, p, derivative)[derivative]
        scale = np.sqrt((2 * np.arange(p + 1) + 1) / h) * (2.0 / h) ** derivative
        return table * scale

    def _legendre_to_local(self, element, coefficients):
        """Coefficients on ``P_k`` to coefficients on the orthonormal local functions."""
        k = np.arange(coefficients.size)
        return coefficients * np.sqrt(self.lengths[element] / (2 * k + 1))

    def _end_fit(self, element, values):
        """Legendre coefficients of the lowest-degree polynomial with given end data.

        ``values`` lists ``w(-1), w(+1)`` (continuity 0) or
        ``w(-1), w_x(-1), w(+1), w_x(+1)`` (continuity 1, slopes in 1/m).
        """
        d = self.continuity
        order = 2 * d + 2
        h = self.lengths[element]
        ends = legendre_derivatives(np.array([-1.0, 1.0]), order - 1, d)
        rows = [ends[k, side] * (2.0 / h) ** k for side in (0, 1) for k in range(d + 1)]
        return np.linalg.solve(np.array(rows), np.asarray(values, dtype=float))

    def _bubble(self, degree):
        """Legendre coefficients of the interior function of a given degree.

        Continuity 0: ``P_n - P_{n-2}`` (vanishes at both ends). Continuity 1:
        ``int (P_{m+1} - P_{m-1}) = (P_{m+2} - P_m)/(2m+3) - (P_m - P_{m-2})/(2m-1)``
        with ``m = n - 2`` (vanishes with its slope at both ends).
        """
        c = np.zeros(degree + 1)
        if self.continuity == 0:
            c[degree], c[degree - 2] = 1.0, -1.0
        else:
            m = degree - 2
            c[m + 2] += 1.0 / (2 * m + 3)
            c[m] -= 1.0 / (2 * m + 3) + 1.0 / (2 * m - 1)
            c[m - 2] += 1.0 / (2 * m - 1)
        return c

    def _hierarchical(self):
        """Global functions as columns of local coefficients, low degree first.

        Nodal functions (hats, or Hermite cubics for value and slope) come first,
        then the interior functions of each element in rising degree. A
        Householder QR then orthonormalises them in that order, so each function
        keeps a bounded degree and the low modes never rest on cancellations
        between high-degree functions.
        """
        total = self.offsets[-1]
        elements = self.lengths.size
        d = self.continuity
        columns = []

        def put(column, element, legendre):
            local = self._legendre_to_local(element, legendre)
            column[self.offsets[element]:self.offsets[element] + local.size] += local

        # Nodal data: at interior nodes value (and slope); at the two ends what
        # the end does not hold (pinned: the slope only), ordered last at a sprung end.
        for node in range(elements + 1):
            if 0 < node < elements:
                kinds = [0] + ([1] if d == 1 else [])
            else:
                value_held, slope_held = self._held[0 if node == 0 else 1]
                kinds = ([] if value_held else [0]) + ([1] if d == 1 and not slope_held else [])
            at_end = node in (0, elements) and self.sprung[0 if node == 0 else 1]
            x = self.breakpoints[node]
            # a point spring at an end too (one the end leaves free: a free end's value), as an elastic end's
            # springs are: before, ordered by degree there, its rounding hid the blade as a stiff spring inside does
            sprung_here = {kind for at, kind in self.sprung_points if abs(at - x) <= 1e-9 * self.span}
            for kind in kinds:
                last = at_end or kind in sprung_here
                column = np.zeros(total)
                for element, side in ((node - 1, 1), (node, 0)):
                    if 0 <= element < elements:
                        data = np.zeros(2 * d + 2)
                        data[side * (d + 1) + kind] = 1.0
                        put(column, element, self._end_fit(element, data))
                columns.append((np.inf if last else 0, node, column))
        for element in range(elements):
            for degree in range(2 * d + 2, self.degrees[element] + 1):
                column = np.zeros(total)
                put(column, element, self._bubble(degree))
                columns.append((degree, element, column))
        columns.sort(key=lambda item: (item[0], item[1]))
        T = np.column_stack([c for _, _, c in columns])
        Q, R = scipy.linalg.qr(T, mode="economic")
        Q *= np.sign(np.diag(R))[None, :]
        return Q

    def element_of(self, x):
        """Index of the element containing each point (right-continuous)."""
        idx = np.searchsorted(self.breakpoints, x, side="right") - 1
        return np.clip(idx, 0, self.lengths.size - 1)

    def _evaluate_one_sided(self, x, derivative, element):
        out = np.zeros((x.size, self.size))
        for e in np.unique(element):
            mask = element == e
            a, b = self.breakpoints[e], self.breakpoints[e + 1]
            xi = np.clip(2.0 * (x[mask] - a) / (b - a) - 1.0, -1.0, 1.0)
            local = self._local(e, xi, derivative)
            out[mask] = local @ self.transform[self.offsets[e]:self.offsets[e + 1]]
        return out

    def evaluate(self, x, derivative=0):
        x = np.atleast_1d(np.asarray(x, dtype=float))
        right = self.element_of(x)
        values = self._evaluate_one_sided(x, derivative, right)
        if derivative > self.continuity:
            # At an interior breakpoint take the mean of both one-sided limits.
            tol = 1e-12 * self.span
            at_break = np.zeros(x.size, dtype=bool)
            interior = self.breakpoints[1:-1]
            if interior.size:
                at_break = np.min(np.abs(x[:, None] - interior[None, :]), axis=1) < tol
            if at_break.any():
                left = self._evaluate_one_sided(x[at_break], derivative, right[at_break] - 1)
                values[at_break] = 0.5 * (values[at_break] + left)
        return values


def _share_degrees(breakpoints, total, minimum, wavenumbers=()):
    """Local function counts (degree + 1) of the elements between ``breakpoints``.

    Every element gets at least ``minimum``; the rest go one at a time to the
    element with the largest ``(h_eff + h_mean) / count``, so the counts grow
    in proportion to ``h_eff + h_mean``: half of the functions are shared
    equally among the elements and half in proportion to their effective
    lengths. ``h_eff`` is the element length, stretched by ``k / k_ref`` where
    a local wavenumber ``k`` of what acts on the element (``wavenumbers``:
    ``(x1, x2, k)`` triples, e.g. ``(k_s / EI)^(1/4)`` of a stiff pad) exceeds
    the functions per metre of the whole span, ``k_ref = total / l``. The equal
    share keeps short elements (between close load points and guides) from
    being left at the lowest degree, where they would limit the accuracy of
    the whole model; one element takes all the functions. Mirror-image
    elements grow in pairs (a symmetric blade keeps a symmetric basis); a
    last odd function goes to the best unpaired element.
    """
    lengths = np.diff(breakpoints)
    span = breakpoints[-1] - breakpoints[0]
    factor = np.ones(lengths.size)
    middle = 0.5 * (breakpoints[:-1] + breakpoints[1:])
    k_ref = total / span
    for x1, x2, k in wavenumbers:
        inside = (middle > x1) & (middle < x2)
        factor[inside] = np.maximum(factor[inside], float(k) / k_ref)
    effective = lengths * factor
    weight = effective + effective.mean()
    counts = np.full(lengths.size, minimum)
    # mirror images (same weight, mirrored place) grow together, so that a
    # symmetric blade gets a symmetric basis
    last = lengths.size - 1
    mirror = [last - e if e != last - e and abs(middle[e] + middle[last - e] - 2 * breakpoints[0] - span)
              <= 1e-9 * span and abs(weight[e] - weight[last - e]) <= 1e-9 * weight[e] else e
              for e in range(lengths.size)]
    left = int(total - counts.sum())
    while left > 0:
        order = np.argsort(-(weight / counts), kind="stable")
        for e in order:
            group = {e, mirror[e]}
            if len(group) <= left:
                break
        else:
            group = {order[0]}
        for g in group:
            counts[g] += 1
        left -= len(group)
    return counts


def make_basis(kind, span, terms, breakpoints=(), continuity=0, wavenumbers=(), degrees=None, optional=(),
               ends=("pinned", "pinned"), sprung=(False, False), sprung_points=()):
    """Build a basis by name.

    Parameters
    ----------
    kind : {"polynomial", "sine"}
        Basis family (see :class:`~sawblade.blade.Discretisation`).
    span : float
        Length l [m].
    terms : int
        Degrees of freedom.
    breakpoints : sequence of float
        Interior points where a polynomial basis puts element ends [m].
    continuity : {0, 1}
        Joining order for the polynomial basis.
    wavenumbers : sequence of (x1, x2, k)
        Local wavenumbers [1/m] of what acts over ``[x1, x2]`` (stiff pads,
        foundations): elements there get more degrees.
    degrees : sequence of int, optional
        Explicit degrees of the polynomial elements (``terms`` then follows
        from them): a model refined everywhere for error estimates.
    optional : sequence of float or (float, int)
        Further element ends where the true mode may kink or a response is
        evaluated (actuators, sensors, disturbances) [m]: taken in order as
        long as ``terms`` leave every element its lowest degree (and, with a
        pair ``(x, m)``, ``m`` terms per element).
    ends : (str, str)
        What the functions hold at ``x = 0`` and ``x = l`` (:data:`END_KINDS`);
        sines only pinned ends.
    sprung : (bool, bool)
        Per end, whether springs act on what it leaves free: the polynomial
        basis then orders the functions carrying them last
        (:class:`PiecewisePolynomialBasis`); sines hold pinned ends only, and
        every sine has a slope at both.
    sprung_points : sequence of (float, int)
        Interior points ``(x, kind)`` [m] where a point spring acts on the value
        (0) or the slope (1): ordered last likewise (polynomial basis only).
    """
    ends = tuple(ends)
    if kind == "sine":
        if ends != ("pinned", "pinned"):
            raise StudyError(f"discretisation.basis = 'sine': sines vanish with their curvature at both ends, so "
                             f"they hold pinned ends only (ends here: {ends[0]} at x = 0, {ends[1]} at x = l); "
                             "use basis = 'polynomial'")
        return SineBasis(span, terms)
    if kind == "polynomial":
        return PiecewisePolynomialBasis(span, terms, breakpoints, continuity, degrees, wavenumbers, optional, ends,
                                        sprung, sprung_points)
    raise StudyError(f"discretisation.basis = {kind!r}: allowed values are 'polynomial', 'sine'")
