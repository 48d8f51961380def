"""Self-checks of the independent Levy plate reference in ``tests/levy.py``."""

import math
import time

import numpy as np
import pytest
from scipy.linalg import eigh

try:  # tests/ may or may not become a package
    from . import levy as lv
except ImportError:
    import levy as lv

E, RHO = 200e9, 7850.0


def plate_D(h, nu, e=E):
    return e * h ** 3 / (12.0 * (1.0 - nu ** 2))


# ----------------------------------------------------------------------------
# independent route: 1-D Hermite-cubic Ritz model of the strip energy
# ----------------------------------------------------------------------------
def ritz_sigma2(mu, nu, n_el=120, n_eig=12):
    """Eigenvalues ``sigma^2`` of the strip Rayleigh quotient (alpha = 1)::

        int [Y''^2 - 2 nu Y Y'' + 2 (1 - nu) Y'^2 + Y^2] / int Y^2

    on ``-mu <= eta <= mu`` with no essential conditions (free edges are
    natural).  Hermite cubics, 4-point Gauss (exact for these integrands).
    """
    L = 2.0 * mu / n_el
    g, wg = np.polynomial.legendre.leggauss(4)
    xi, wg = (g + 1.0) / 2.0, wg / 2.0
    N = np.array([1 - 3 * xi ** 2 + 2 * xi ** 3, L * (xi - 2 * xi ** 2 + xi ** 3),
                  3 * xi ** 2 - 2 * xi ** 3, L * (-xi ** 2 + xi ** 3)])
    N1 = np.array([-6 * xi + 6 * xi ** 2, L * (1 - 4 * xi + 3 * xi ** 2),
                   6 * xi - 6 * xi ** 2, L * (-2 * xi + 3 * xi ** 2)]) / L
    N2 = np.array([-6 + 12 * xi, L * (-4 + 6 * xi), 6 - 12 * xi,
                   L * (-2 + 6 * xi)]) / L ** 2
    w = wg * L
    me = (N * w) @ N.T
    ke = ((N2 * w) @ N2.T - nu * ((N * w) @ N2.T + (N2 * w) @ N.T)
          + 2 * (1 - nu) * (N1 * w) @ N1.T + me)
    ndof = 2 * (n_el + 1)
    K, M = np.zeros((ndof, ndof)), np.zeros((ndof, ndof))
    for e in range(n_el):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    vals, vecs = eigh(K, M, subset_by_index=[0, n_eig - 1])
    return vals, vecs[0::2]


# ----------------------------------------------------------------------------
# (3) Leissa, SS-F-SS-F, nu = 0.3, a/b = 1
# ----------------------------------------------------------------------------
LEISSA_SQUARE = [9.631, 16.135, 36.726, 38.945, 46.738, 70.740]


def test_leissa_square_ssfssf():
    h = 0.01
    om = lv.levy_frequencies(1.0, 1.0, h, poisson_ratio=0.3, count=6)
    lam = lv.frequency_parameter(om, 1.0, h, poisson_ratio=0.3)
    np.testing.assert_allclose(lam, LEISSA_SQUARE, rtol=0, atol=6e-4)
    # labels: (m, parity, index) of Leissa's six
    labels = [tuple(md)[1:] for md in lv.levy_modes(1.0, 1.0, h, count=6)]
    assert labels == [(1, "symmetric", 1), (1, "antisymmetric", 1),
                      (1, "symmetric", 2), (2, "symmetric", 1),
                      (2, "antisymmetric", 1), (2, "symmetric", 2)]


# ----------------------------------------------------------------------------
# (1) nu = 0: constant-Y mode is an exact pinned Euler-Bernoulli beam
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("width", [0.01, 0.3, 1.0, 5.0])
def test_nu0_lowest_per_m_is_pinned_beam(width):
    l, h = 0.8, 1e-3
    EI, rhoA = E * width * h ** 3 / 12, RHO * width * h
    modes = lv.levy_modes(l, width, h, poisson_ratio=0.0, count=80, m_max=4)
    for m in range(1, 5):
        first = [md for md in modes if md.m == m and md.parity == "symmetric"
                 and md.index == 1]
        assert first, m
        beam = (m * math.pi / l) ** 2 * math.sqrt(EI / rhoA)
        assert first[0].sigma == pytest.approx(1.0, abs=1e-14)
        assert first[0].omega == pytest.approx(beam, rel=1e-13)
        # and it is the lowest of its m
        assert first[0].omega == min(md.omega for md in modes if md.m == m)


def test_narrow_plate_tends_to_beam_with_E():
    """nu != 0, b << l: anticlastic freedom -> EI = E b h^3 / 12 = D b (1-nu^2),
    i.e. sigma -> sqrt(1 - nu^2), with an O(mu^2) error."""
    nu, l, h = 0.3, 1.0, 1e-4
    errs = []
    for b in (1e-2, 1e-3):
        om = lv.levy_frequencies(l, b, h, poisson_ratio=nu, count=3)
        beam = (math.pi / l) ** 2 * math.sqrt(E * h ** 2 / (12 * RHO))
        errs.append(om[0] / beam - 1.0)
    assert abs(errs[1]) < 1e-5
    assert abs(errs[0] / errs[1]) == pytest.approx(100.0, rel=0.05)  # O(b^2)
    # plate-strip (D b) frequency is higher by 1/sqrt(1 - nu^2)
    assert om[0] < beam / math.sqrt(1 - nu ** 2)


# ----------------------------------------------------------------------------
# (2) tension
# ----------------------------------------------------------------------------
def test_tension_shift_is_exact_and_raises_frequencies():
    l, b, h, N = 1.2, 0.05, 1e-3, 3000.0
    m0 = lv.levy_modes(l, b, h, count=20, m_max=8)
    m1 = lv.levy_modes(l, b, h, tension_per_width=N, count=20, m_max=8)
    by = {tuple(md)[1:]: md.omega for md in m0}
    assert all(tuple(md)[1:] in by for md in m1[:10])
    for md in m1:
        key = tuple(md)[1:]
        if key in by:
            alpha = md.m * math.pi / l
            assert md.omega > by[key]
            assert md.omega == pytest.approx(
                math.sqrt(by[key] ** 2 + N * alpha ** 2 / (RHO * h)), rel=1e-13)
    om0 = lv.levy_frequencies(l, b, h, count=10)
    om1 = lv.levy_frequencies(l, b, h, tension_per_width=N, count=10)
    assert np.all(om1 > om0)


def test_membrane_string_limit_nu0():
    """nu = 0: the constant-Y mode gives omega^2 = (D a^4 + N a^2) / (rho h)
    exactly; as D -> 0 it is the string/membrane value a sqrt(N / (rho h))."""
    l, b, N = 1.0, 0.2, 500.0
    h = 1e-3
    rhoh, D = RHO * h, plate_D(h, 0.0)
    modes = lv.levy_modes(l, b, h, poisson_ratio=0.0, tension_per_width=N,
                          count=40, m_max=3)
    for m in (1, 2, 3):
        a = m * math.pi / l
        fam = [md for md in modes if md.m == m]
        w = fam[0].omega
        assert (fam[0].parity, fam[0].index) == ("symmetric", 1)
        string = a * math.sqrt(N / rhoh)
        assert w == pytest.approx(string * math.sqrt(1 + D * a * a / N), rel=1e-13)
    # D -> 0 (h = 1e-6: D a^2 / N ~ 3e-10): the string value; every
    # y-shape of m = 1 then crowds just above it (free-edge membrane)
    h = 1e-6
    modes = lv.levy_modes(l, b, h, poisson_ratio=0.0, tension_per_width=N,
                          count=5)
    string = math.pi / l * math.sqrt(N / (RHO * h))
    assert (modes[0].m, modes[0].parity, modes[0].index) == (1, "symmetric", 1)
    assert abs(modes[0].omega / string - 1) < 1e-9
    assert all(md.m == 1 for md in modes)
    assert modes[-1].omega / string - 1 < 1e-3


def test_compression_buckled_raises():
    h, l = 1e-3, 1.0
    Ncr = plate_D(h, 0.0) * (math.pi / l) ** 2
    lv.levy_frequencies(l, 0.1, h, poisson_ratio=0.0, tension_per_width=-0.5 * Ncr)
    with pytest.raises(ValueError):
        lv.levy_frequencies(l, 0.1, h, poisson_ratio=0.0,
                            tension_per_width=-1.01 * Ncr)


# ----------------------------------------------------------------------------
# (4) aspect ratios, (5) antisymmetric modes
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("ratio", [1, 2, 3, 4])
def test_aspect_ratios(ratio):
    l, h = 1.0, 2e-3
    b = l / ratio
    modes = lv.levy_modes(l, b, h, count=12)
    om = np.array([md.omega for md in modes])
    assert om.shape == (12,) and np.all(np.isfinite(om)) and np.all(om > 0)
    assert np.all(np.diff(om) >= 0)
    np.testing.assert_array_equal(om, lv.levy_frequencies(l, b, h, count=12))
    assert (modes[0].m, modes[0].parity, modes[0].index) == (1, "symmetric", 1)
    assert any(md.parity == "antisymmetric" for md in modes)
    # per (m, parity) indices are 1..k without gaps, frequencies increasing
    for key in {(md.m, md.parity) for md in modes}:
        sub = [md for md in modes if (md.m, md.parity) == key]
        assert [md.index for md in sub] == list(range(1, len(sub) + 1))
        assert all(x.omega < y.omega for x, y in zip(sub, sub[1:]))
    # lowest of each m family rises with m
    firsts = [min(md.omega for md in modes if md.m == m)
              for m in sorted({md.m for md in modes})]
    assert all(x < y for x, y in zip(firsts, firsts[1:]))


def test_antisymmetric_twisting_modes():
    """Twisting modes exist; for a narrow strip the first antisymmetric root
    of each m is St Venant torsion of the Kirchhoff strip, Y ~ eta:
    sigma^2 alpha^4 int eta^2 = 2 (1 - nu) alpha^2 int 1, i.e.
    sigma -> sqrt(24 (1 - nu)) / (alpha b)   (GJ = G b h^3 / 3)."""
    nu, l, b, h = 0.3, 1.0, 0.01, 1e-4
    modes = lv.levy_modes(l, b, h, poisson_ratio=nu, count=30, m_max=3)
    anti = [md for md in modes if md.parity == "antisymmetric" and md.index == 1]
    assert {md.m for md in anti} == {1, 2, 3}
    for md in anti:
        a = md.m * math.pi / l
        est = math.sqrt(24 * (1 - nu)) / (a * b)
        assert md.sigma == pytest.approx(est, rel=2e-3)


# ----------------------------------------------------------------------------
# exactness: edge waves (Konenkov), 4x4 determinant, Ritz, runtime
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("nu", [0.3, 0.45, -0.5, 0.1])
def test_wide_plate_edge_waves(nu):
    """b >> l: lowest symmetric and antisymmetric roots coalesce onto the
    Kirchhoff free-edge flexural wave,
    sigma^2 = (1 - nu) (3 nu - 1 + 2 sqrt(1 - 2 nu + 2 nu^2)),
    the splitting decaying like exp(-2 Q mu), Q = sqrt(1 - sigma)."""
    xi = (1 - nu) * (3 * nu - 1 + 2 * math.sqrt(1 - 2 * nu + 2 * nu * nu))
    Q = math.sqrt(1 - math.sqrt(xi))
    for mu in (20.0 / Q, 200.0 / Q):    # exp(-2 Q mu) <= 4e-18
        s = lv.sigma_roots(mu, nu, "symmetric", 1.0)
        a = lv.sigma_roots(mu, nu, "antisymmetric", 1.0)
        assert len(s) == 1 and len(a) == 1
        assert s[0] == pytest.approx(math.sqrt(xi), rel=1e-14)
        assert a[0] == pytest.approx(math.sqrt(xi), rel=1e-14)
    # whole API on a very wide plate (b / l = 400): no overflow, edge pair
    # lowest, one of each parity
    modes = lv.levy_modes(0.1, 40.0, 1e-3, poisson_ratio=nu, count=8)
    om = [md.omega for md in modes]
    assert np.all(np.isfinite(om)) and np.all(np.diff(om) >= 0)
    assert {modes[0].parity, modes[1].parity} == {"symmetric", "antisymmetric"}
    mu = math.pi * 400 / 2
    tol = 10 * math.exp(-2 * Q * mu) + 1e-14
    assert modes[0].sigma == pytest.approx(math.sqrt(xi), rel=tol)
    assert modes[1].sigma == pytest.approx(math.sqrt(xi), rel=tol)


def _full_matrix(sigma, mu, nu):
    """Unsplit 4x4 free-free matrix on 0 <= y <= 2 mu (alpha = 1), derived
    without the symmetry split: basis exp(-p y), exp(-p (L - y)) (each
    largest at its own edge) and cosh(q y), sinh(q y) / q with complex q
    (cos / sin above sigma = 1); columns scaled to unit max."""
    p = math.sqrt(1 + sigma)
    q = np.sqrt(complex(1 - sigma))
    L = 2 * mu
    cols = []
    for lam2, f, df in (
            (p * p, lambda y: np.exp(-p * y), lambda y: -p * np.exp(-p * y)),
            (p * p, lambda y: np.exp(-p * (L - y)),
             lambda y: p * np.exp(-p * (L - y))),
            (q * q, lambda y: np.cosh(q * y), lambda y: q * np.sinh(q * y)),
            (q * q, lambda y: np.sinh(q * y) / q, lambda y: np.cosh(q * y))):
        col = np.array([(lam2 - nu) * f(0.0), (lam2 - (2 - nu)) * df(0.0),
                        (lam2 - nu) * f(L), (lam2 - (2 - nu)) * df(L)])
        cols.append(col / np.max(np.abs(col)))
    return np.array(cols).T


@pytest.mark.parametrize("mu", [0.3, math.pi / 2, 3.0])
def test_roots_null_the_unsplit_determinant(mu):
    nu = 0.3
    for parity in lv.PARITIES:
        for s in lv.sigma_roots(mu, nu, parity, 40.0):
            sv = np.linalg.svd(_full_matrix(s, mu, nu), compute_uv=False)
            assert sv[-1] / sv[0] < 1e-14
            sv2 = np.linalg.svd(_full_matrix(s * (1 + 1e-6), mu, nu),
                                compute_uv=False)
            assert sv2[-1] / sv2[0] > 1e-8   # so sigma is good to ~1e-14


@pytest.mark.parametrize("mu,nu,n_el,n_eig,rtol,slack", [
    # element count kept modest: the Ritz pencil loses ~eps * 720 / L^4
    (0.05, 0.3, 8, 4, 1e-3, 1e-5),
    (math.pi / 2, 0.3, 52, 10, 1e-4, 1e-7),
    (math.pi, 0.0, 60, 10, 1e-4, 1e-7),
    (4.0, 0.45, 130, 10, 1e-4, 1e-7),
    (12.0, 0.3, 200, 10, 1e-4, 1e-7),
    (1.0, -0.4, 34, 10, 1e-3, 1e-7)])
def test_no_root_missed_vs_ritz(mu, nu, n_el, n_eig, rtol, slack):
    """All roots of both parities, merged and sorted, equal the Ritz
    eigenvalues one for one (so none is missed and none is spurious)."""
    ritz, vecs = ritz_sigma2(mu, nu, n_el=n_el, n_eig=n_eig)
    ritz = np.sqrt(ritz)
    roots = sorted((s, par) for par in lv.PARITIES
                   for s in lv.sigma_roots(mu, nu, par, ritz[-1] * (1 + 10 * rtol)))
    exact = np.array([s for s, _ in roots])
    assert len(exact) == len(ritz)
    np.testing.assert_allclose(ritz, exact, rtol=rtol)
    assert np.all(np.diff(exact) > 10 * rtol * exact[1:])   # match is one-to-one
    assert np.all(ritz >= exact * (1 - slack))   # Ritz: upper bounds (+ round-off)
    # mode shapes agree with the Ritz eigenvectors (nodal values)
    eta = np.linspace(-mu, mu, vecs.shape[0])
    for j, (s, par) in enumerate(roots[:6]):
        y = lv.mode_shape_y(s, mu, nu, par, eta)
        v = vecs[:, j]
        mac = (y @ v) ** 2 / ((y @ y) * (v @ v))
        assert mac > 1 - 10 * rtol


def test_sigma_accuracy_and_lower_bound():
    for mu, nu in ((0.2, 0.3), (2.0, 0.3), (30.0, 0.49), (1.0, -0.9)):
        for par in lv.PARITIES:
            roots = lv.sigma_roots(mu, nu, par, 30.0)
            assert len(roots) > 0 and roots[0] >= math.sqrt(1 - abs(nu))
            for s in roots:
                f = lambda x: lv.characteristic(x, mu, nu, par)   # noqa: E731
                d = 1e-12 * s
                assert f(s - d) * f(s + d) <= 0


def test_runtime():
    t = time.process_time()   # CPU time: the budget holds on a loaded machine too (wall 2.3 s seen at load 10)
    for ratio in (0.1, 0.5, 1, 2, 3, 4, 10, 50):
        lv.levy_frequencies(1.0, 1.0 / ratio, 1e-3, count=20)
    assert time.process_time() - t < 2.0


def test_mode_records_and_m_max():
    modes = lv.levy_modes(1.0, 0.5, 1e-3, count=6, m_max=1)
    assert all(md.m == 1 for md in modes)
    omega, m, parity, index = modes[0]
    assert modes[0] == (omega, m, parity, index) and len(modes[0]) == 4
    assert isinstance(modes[0].sigma, float)
    om_all = lv.levy_frequencies(1.0, 0.5, 1e-3, count=6)
    assert om_all[0] == omega and np.all(om_all <= [md.omega for md in modes])
    assert lv.levy_frequencies(1.0, 0.5, 1e-3, count=0).shape == (0,)
