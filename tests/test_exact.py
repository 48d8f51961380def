"""Self-checks of the independent exact reference solver in ``tests/exact.py``."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import j0, y0

try:  # tests/ may or may not become a package
    from . import exact as ex
except ImportError:
    import exact as ex

Band, PointLoad, RegionLoad = ex.Band, ex.PointLoad, ex.RegionLoad

# steel blade: 0.8 m span, 30 mm x 0.9 mm, 300 N
RHO, E = 7850.0, 200e9
SPAN, WIDTH, THICK = 0.8, 0.03, 0.9e-3
RHOA = RHO * WIDTH * THICK
EI = E * WIDTH * THICK ** 3 / 12
R0 = 300.0
C_STRING = math.sqrt(R0 / RHOA)      # ~37.6 m/s


def string(c=20.0, **kw):
    return Band(SPAN, RHOA, 0.0, R0, c, **kw)


def beam(c=20.0, **kw):
    return Band(SPAN, RHOA, EI, R0, c, **kw)


def rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(abs(a - b) / abs(b))


# ----------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("c", [0.0, 15.0, 30.0, 37.0])
def test_string_reproduces_closed_form(c):
    lam = ex.exact_eigenvalues(string(c), [], 6)
    w = ex.string_frequencies(R0, RHOA, SPAN, c, 6)
    assert rel(lam.imag, w) < 1e-12
    assert np.all(abs(lam.real) < 1e-12 * abs(lam))


def test_string_eta_raises_tension():
    c, eta = 20.0, 0.5
    lam = ex.exact_eigenvalues(string(c, eta=eta), [], 4)
    w = ex.string_frequencies(R0 + eta * RHOA * c * c, RHOA, SPAN, c, 4)
    assert rel(lam.imag, w) < 1e-12


def test_stationary_beam_reproduces_closed_form():
    lam = ex.exact_eigenvalues(beam(0.0), [], 6)
    w = ex.pinned_beam_stationary_frequencies(R0, RHOA, EI, SPAN, 6)
    assert rel(lam.imag, w) < 1e-12
    assert rel(ex.collocation_eigenvalues(beam(0.0), [], 6).imag, w) < 1e-12


def test_moving_beam_first_eigenvalue_vanishes_at_divergence_speed():
    ccr = ex.beam_divergence_speed(R0, RHOA, EI, SPAN)
    assert ccr > C_STRING
    w1 = []
    for eps in (1e-2, 1e-4, 1e-5, 1e-6):
        c = ccr * (1.0 - eps)
        lam = ex.exact_eigenvalues(beam(c), [], 2)
        assert abs(lam[0].real) < 1e-12 * abs(lam[1])
        w1.append(lam[0].imag / math.sqrt(ccr ** 2 - c ** 2))
        last = lam[0].imag
    # omega_1 ~ C sqrt(c_cr^2 - c^2): the ratio converges, so omega_1 -> 0
    assert abs(w1[-1] - w1[-2]) < 1e-3 * w1[-1] < abs(w1[0] - w1[1])
    assert last < 1e-3 * ex.pinned_beam_stationary_frequencies(R0, RHOA, EI, SPAN, 1)[0]
    # just above c_cr a real positive eigenvalue (divergence) appears
    lam = ex.exact_eigenvalues(beam(ccr * 1.01), [], 3)
    assert np.any((abs(lam.imag) < 1e-12 * abs(lam)) & (lam.real > 0))
    assert rel(ex.collocation_eigenvalues(beam(ccr * 1.01), [], 3), lam) < 1e-10


# ----------------------------------------------------------------------------- both routes agree
X1, X2 = 0.2 * SPAN, 0.7 * SPAN
LOADS = {
    "point spring": [PointLoad("spring", 2e4, 0.3 * SPAN)],
    "point damper": [PointLoad("damper", 10.0, 0.3 * SPAN)],
    "point mass": [PointLoad("mass", 0.05, 0.6 * SPAN)],
    "point follower lateral": [PointLoad("follower", 50.0, 0.4 * SPAN, "lateral")],
    "point follower inline": [PointLoad("follower", 50.0, 0.4 * SPAN, "inline")],
    "point follower both": [PointLoad("follower", 50.0, 0.4 * SPAN, "both")],
    "region spring": [RegionLoad("spring", 2e4, (X1, X2))],
    "region damper": [RegionLoad("damper", 10.0, (X1, X2))],
    "region mass": [RegionLoad("mass", 0.05, (X1, X2))],
    "region follower lateral": [RegionLoad("follower", 50.0, (X1, X2), "lateral")],
    "region follower inline": [RegionLoad("follower", 50.0, (X1, X2), "inline")],
    "region follower both": [RegionLoad("follower", 50.0, (X1, X2), "both")],
    "span spring": [RegionLoad("spring", 2e4, (0.0, SPAN))],
    "span damper": [RegionLoad("damper", 10.0, (0.0, SPAN))],
    "span mass": [RegionLoad("mass", 0.05, (0.0, SPAN))],
    "span follower lateral": [RegionLoad("follower", 50.0, (0.0, SPAN), "lateral")],
    "span follower inline": [RegionLoad("follower", 50.0, (0.0, SPAN), "inline")],
    "combined": [PointLoad("spring", 1e4, 0.25 * SPAN), PointLoad("damper", 5.0, 0.25 * SPAN),
                 PointLoad("mass", 0.02, 0.55 * SPAN), RegionLoad("damper", 5.0, (0.1 * SPAN, 0.5 * SPAN)),
                 PointLoad("follower", 30.0, 0.8 * SPAN, "both")],
}


@pytest.mark.parametrize("make", [string, beam], ids=["string", "beam"])
@pytest.mark.parametrize("name", list(LOADS))
def test_determinant_and_collocation_agree(make, name):
    band = make(20.0, xi=0.5)
    lam_c = ex.collocation_eigenvalues(band, LOADS[name], 5)
    lam_e = ex.exact_eigenvalues(band, LOADS[name], 5)
    assert rel(lam_c, lam_e) < 1e-10
    assert np.all(lam_e.imag > 0)


@pytest.mark.parametrize("points", [60, 100])
@pytest.mark.parametrize("make", [string, beam], ids=["string", "beam"])
def test_fixed_degree_collocation_is_accurate(make, points):
    loads = [PointLoad("mass", 0.05, 0.6 * SPAN), PointLoad("follower", 50.0, 0.6 * SPAN, "both")]
    lam_c = ex.collocation_eigenvalues(make(30.0), loads, 6, points_per_piece=points)
    assert rel(lam_c, ex.exact_eigenvalues(make(30.0), loads, 6)) < 1e-10


@pytest.mark.parametrize("make", [string, beam], ids=["string", "beam"])
@pytest.mark.parametrize("name", ["point spring", "point follower both", "region damper", "combined"])
def test_series_route_matches_exponentials(make, name):
    band = make(25.0)
    lam = ex.exact_eigenvalues(band, LOADS[name], 4)
    lam_s = [ex.refine_eigenvalue(band, LOADS[name], v, series=True) for v in lam]
    assert rel(lam_s, lam) < 1e-12


def test_linear_tension_matches_bessel_solution():
    """c = 0 string, in-line follower over the span: R = R0 + f x, W = J0/Y0 of 2 w sqrt(rhoA R)/f."""
    f = 2000.0
    band = string(0.0)
    lam = ex.exact_eigenvalues(band, [RegionLoad("follower", f, (0.0, SPAN), "inline")], 4)
    z = lambda w, r: 2.0 * w * math.sqrt(RHOA * r) / f
    char = lambda w: j0(z(w, R0)) * y0(z(w, R0 + f * SPAN)) - j0(z(w, R0 + f * SPAN)) * y0(z(w, R0))
    w = [brentq(char, v * (1 - 1e-6), v * (1 + 1e-6), xtol=1e-14, rtol=1e-15) for v in lam.imag]
    assert rel(lam.imag, w) < 1e-12
    assert np.all(abs(lam.real) < 1e-12 * abs(lam))


# ----------------------------------------------------------------------------- limits and structure
def test_stiff_point_spring_splits_string():
    c, xd = 20.0, 0.3 * SPAN
    ref = np.sort(np.concatenate([ex.string_frequencies(R0, RHOA, xd, c, 6),
                                  ex.string_frequencies(R0, RHOA, SPAN - xd, c, 6)]))[:6]
    errs = [rel(ex.exact_eigenvalues(string(c), [PointLoad("spring", ks, xd)], 6).imag, ref)
            for ks in (1e7, 1e9)]
    assert errs[1] < 1e-6 and errs[1] < 0.03 * errs[0]


@pytest.mark.parametrize("make", [string, beam], ids=["string", "beam"])
@pytest.mark.parametrize("kind,value", [("spring", 2e4), ("damper", 10.0), ("mass", 0.05),
                                        ("follower", 50.0)])
def test_point_load_is_limit_of_narrow_region(make, kind, value):
    """A load smeared over [x_d - e, x_d + e] tends to the point load (lateral follower: beam only)."""
    band, xd = make(20.0, xi=0.3), 0.37 * SPAN
    comps = ["inline", "both"] + (["lateral"] if make is beam else []) if kind == "follower" else ["both"]
    for comp in comps:
        lam_p = ex.exact_eigenvalues(band, [PointLoad(kind, value, xd, comp)], 4)
        e = 1e-4 * SPAN
        lam_r = ex.exact_eigenvalues(band, [RegionLoad(kind, value / (2 * e), (xd - e, xd + e), comp)], 4)
        assert rel(lam_r, lam_p) < (1e-6 if make is beam else 3e-4)


@pytest.mark.parametrize("make", [string, beam], ids=["string", "beam"])
def test_conservative_cases_are_purely_imaginary(make):
    cases = [[PointLoad("spring", 5e4, 0.3 * SPAN), PointLoad("mass", 0.1, 0.6 * SPAN)],
             [RegionLoad("spring", 1e5, (X1, X2)), RegionLoad("mass", 0.1, (0.0, SPAN))],
             [PointLoad("follower", 80.0, 0.5 * SPAN, "inline"),
              RegionLoad("follower", 100.0, (X1, X2), "inline")]]
    for loads in cases:
        lam = ex.exact_eigenvalues(make(25.0, xi=0.5), loads, 5)
        assert np.all(abs(lam.real) < 1e-12 * abs(lam))


def test_damping_and_lateral_follower_make_eigenvalues_complex():
    lam = ex.exact_eigenvalues(beam(20.0), [PointLoad("damper", 20.0, 0.3 * SPAN)], 3)
    assert np.all(lam.real < -1e-3 * abs(lam))
    lam = ex.exact_eigenvalues(string(20.0), [PointLoad("follower", 100.0, 0.3 * SPAN, "lateral")], 3)
    assert np.max(abs(lam.real)) > 1e-3 * abs(lam[0])


def test_determinant_vanishes_only_at_eigenvalues_and_never_overflows():
    band, loads = beam(30.0), [PointLoad("spring", 1e4, 0.3 * SPAN), PointLoad("damper", 5.0, 0.6 * SPAN)]
    lam = ex.exact_eigenvalues(band, loads, 3)
    for v in lam:
        assert abs(ex.characteristic_determinant(band, loads, v)) < 1e-10
        assert abs(ex.characteristic_determinant(band, loads, v * (1 + 1e-3))) > 1e-6
    for v in (1e5j, 1e7j, -1e4 + 1e6j, 1e3):
        d = ex.characteristic_determinant(band, loads, v)
        assert np.isfinite(d) and abs(d) > 1e-8


def test_refine_raises_when_not_converged():
    with pytest.raises(ex.RefinementError):
        ex.refine_eigenvalue(string(20.0), [], 100j, maxiter=1)
    root = ex.refine_eigenvalue(string(20.0), [], 100j)
    assert abs(root.imag - ex.string_frequencies(R0, RHOA, SPAN, 20.0, 1)[0]) < 1e-12 * abs(root)


def test_tension_model():
    band = string(20.0, eta=0.5, xi=0.5)
    loads = [PointLoad("follower", 40.0, 0.25 * SPAN, "inline"),
             RegionLoad("follower", 100.0, (0.5 * SPAN, 0.75 * SPAN), "both"),
             PointLoad("follower", 99.0, 0.1 * SPAN, "lateral")]
    f_total = 40.0 + 100.0 * 0.25 * SPAN
    base = R0 + 0.5 * RHOA * 400.0 - 0.5 * f_total
    x = np.array([0.1, 0.3, 0.55, 0.7, 0.79]) * SPAN
    f = np.array([0.0, 40.0, 40.0 + 100.0 * 0.05 * SPAN, 40.0 + 100.0 * 0.2 * SPAN, 40.0 + 100.0 * 0.25 * SPAN])
    assert np.allclose(ex.tension_profile(band, loads, x), base + f, rtol=1e-14)


def test_invalid_input():
    with pytest.raises(ValueError):
        PointLoad("magnet", 1.0, 0.1)
    with pytest.raises(ValueError):
        PointLoad("follower", 1.0, 0.1, "sideways")
    with pytest.raises(ValueError):
        ex.exact_eigenvalues(string(20.0), [PointLoad("spring", 1.0, 0.0)], 2)
    with pytest.raises(ValueError):   # supercritical string
        ex.exact_eigenvalues(string(40.0), [], 2)
