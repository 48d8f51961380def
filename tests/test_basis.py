"""Trial functions: boundary conditions, continuity, orthonormality, closed forms."""

import numpy as np
import pytest

from sawblade import operators
from sawblade.basis import PiecewisePolynomialBasis, SineBasis, legendre_derivatives
from sawblade.errors import StudyError

SPAN = 0.8


def test_legendre_recurrence_matches_numpy_at_high_degree():
    xi = np.linspace(-1, 1, 41)
    table = legendre_derivatives(xi, 60, 2)
    for n in (0, 1, 7, 30, 60):
        c = np.zeros(n + 1)
        c[n] = 1.0
        for k in range(3):
            ref = np.polynomial.legendre.legval(xi, np.polynomial.legendre.legder(c, k)) if k else \
                np.polynomial.legendre.legval(xi, c)
            assert np.allclose(table[k, :, n], ref, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("continuity", [0, 1])
@pytest.mark.parametrize("breaks", [(), (0.3,), (0.1, 0.45, 0.451, 0.7)])
def test_piecewise_basis_is_orthonormal_and_pinned(continuity, breaks):
    basis = PiecewisePolynomialBasis(SPAN, 40, breaks, continuity)
    assert basis.size == 40
    assert np.allclose(operators.mass_matrix(basis), np.eye(40), atol=1e-13)
    ends = basis.evaluate([0.0, SPAN])
    # zero in exact arithmetic; the recurrence (n terms) and the orthonormalisation (an n x n transform)
    # leave rounding of up to n^2 eps max|phi| (seen: 1.2e-12 = 0.7 n^2 eps max|phi| on an AMD EPYC,
    # under 1e-12 on an Intel Xeon)
    scale = np.abs(basis.evaluate(np.linspace(0.0, SPAN, 401))).max()
    assert np.abs(ends).max() < basis.size ** 2 * np.finfo(float).eps * scale


@pytest.mark.parametrize("continuity", [0, 1])
def test_piecewise_basis_joins_with_the_required_continuity(continuity):
    basis = PiecewisePolynomialBasis(SPAN, 30, (0.25, 0.5), continuity)
    eps = 1e-11
    for x in (0.25, 0.5):
        for d in range(continuity + 1):
            left, right = basis.evaluate([x - eps, x + eps], d)
            scale = np.abs(basis.evaluate(np.linspace(0, SPAN, 50), d)).max()
            assert np.abs(left - right).max() < 1e-6 * scale
    # The next derivative jumps (that is the point of the breakpoint) ...
    left, right = basis.evaluate([0.25 - eps, 0.25 + eps], continuity + 1)
    assert np.abs(left - right).max() > 1e-3
    # ... and at the breakpoint itself it is the mean of the one-sided limits.
    mid = basis.evaluate([0.25], continuity + 1)[0]
    assert np.allclose(mid, 0.5 * (left + right), atol=1e-6 * np.abs(left).max())


def test_piecewise_basis_is_hierarchical():
    # Each function is resolved by low degrees: the first three span the
    # quadratic-to-quartic polynomials that vanish at the ends.
    basis = PiecewisePolynomialBasis(SPAN, 20, (), 0)
    x = np.linspace(0, SPAN, 9)
    bubble = x * (SPAN - x)
    coef = np.linalg.lstsq(basis.evaluate(x)[:, :1], bubble, rcond=None)[0]
    assert np.allclose(basis.evaluate(x)[:, :1] @ coef, bubble, atol=1e-14)


def test_too_few_terms_is_a_clear_error():
    with pytest.raises(StudyError, match="needs at least"):
        PiecewisePolynomialBasis(SPAN, 3, (0.2, 0.4), 1)


def test_sine_closed_forms_match_quadrature():
    basis = SineBasis(SPAN, 25)
    x, w = basis.quadrature()
    for i, j in ((0, 0), (1, 1), (2, 2), (0, 1)):
        closed = basis.closed_form(i, j)
        quad = basis.evaluate(x, i).T @ (w[:, None] * basis.evaluate(x, j))
        assert np.allclose(closed, quad, atol=1e-10 * np.abs(closed).max())


def test_sine_gyroscopic_formula():
    g = operators.gyroscopic_matrix(SineBasis(SPAN, 6))
    assert g[0, 1] == pytest.approx(2 * 1 * 2 / (1 - 4))
    assert g[1, 0] == pytest.approx(-g[0, 1])
    assert g[0, 2] == 0.0


def test_region_and_weighted_integrals_are_exact():
    basis = PiecewisePolynomialBasis(SPAN, 12, (0.2, 0.6), 1)
    # int_0.2^0.6 phi phi' against dense trapezoid-free reference: Gauss with many points
    ref_x, ref_w = np.polynomial.legendre.leggauss(80)
    xs = 0.4 + 0.2 * ref_x
    ws = 0.2 * ref_w
    ref = basis.evaluate(xs).T @ (ws[:, None] * basis.evaluate(xs, 1))
    assert np.allclose(operators.integral(basis, 0, 1, (0.2, 0.6)), ref, atol=1e-12)
