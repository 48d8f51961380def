"""Self-checks of the independent finite-element plate model in ``tests/fem_plate.py``.

References used here, none of them from :mod:`sawblade`:

* Leissa's tabulated SS-F-SS-F square-plate parameters (nu = 0.3);
* a Levy-type exact solution written below (``w = sin(m pi x / l) Y(y)``,
  valid for a stationary plate under uniform ``N_x``);
* pinned-beam closed forms (with nu = 0 the y-uniform plate modes *are*
  beam modes, stationary or moving);
* the exact travelling-beam solver and the travelling-string formula of
  ``tests/exact.py``.
"""

import math

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import brentq

try:  # tests/ may or may not become a package
    from . import exact as ex
    from . import fem_plate as fp
except ImportError:
    import exact as ex
    import fem_plate as fp

RHO, E, NU = 7850.0, 200e9, 0.3

# the benchmark band: 1.0 m x 0.25 m x 1.5 mm steel, 40 kN strain, 30 kN/m roll tensioning
SPAN, WIDTH, THICK = 1.0, 0.25, 1.5e-3
R0, TENSIONING = 40e3, 30e3
SPEEDS = (0.0, 30.0, 50.0)
RHO_H = RHO * THICK

LEISSA_SSFSF = np.array([9.631, 16.135, 36.726, 38.945, 46.738, 70.740])


def band_stress():
    return fp.combined_stress(fp.uniform_strain(R0, WIDTH), fp.roll_tensioning(TENSIONING, WIDTH))


def nearest(values, targets):
    """For each target, the value closest to it."""
    values = np.asarray(values)
    return np.array([values[np.argmin(np.abs(values - t))] for t in targets])


# --------------------------------------------------------------------------- Levy exact solution
def _levy_det(omega_sq, k2, width, nu, symmetric):
    """Free-edge determinant at ``y = +- b/2`` for ``Y`` even (or odd) in ``y - b/2``.

    ``Y'''' - 2 k^2 Y'' + k^4 Y = Omega^2 Y`` (``Omega^2 = (rho h w^2 - N_x k^2) / D``)
    has ``Y = exp(r y)`` with ``r^2 = k^2 +- Omega``; the free edge needs
    ``Y'' - nu k^2 Y = 0`` and ``Y''' - (2 - nu) k^2 Y' = 0``.  The columns are
    written so they stay real when ``r`` is imaginary; ``omega_sq`` here is
    ``Omega`` (an array).
    """
    big = np.sqrt(k2 + omega_sq)
    cols = []
    for r2 in (k2 + omega_sq, k2 - omega_sq):
        r = np.sqrt(r2.astype(complex))
        half = 0.5 * width * r
        if symmetric:        # Y = cosh(r eta)
            c1 = (r2 - nu * k2) * np.cosh(half)
            c2 = (r2 - (2.0 - nu) * k2) * r * np.sinh(half)
        else:                # Y = sinh(r eta) / r
            sinhc = np.where(np.abs(r) > 0, np.sinh(half) / np.where(r == 0, 1, r), 0.5 * width)
            c1 = (r2 - nu * k2) * sinhc
            c2 = (r2 - (2.0 - nu) * k2) * np.cosh(half)
        cols.append((c1.real, c2.real))
    (a1, a2), (b1, b2) = cols
    return (a1 * b2 - a2 * b1) / np.cosh(0.5 * width * big) ** 2


def levy_frequencies(span, width, thickness, count, youngs_modulus=E, density=RHO,
                     poisson_ratio=NU, n_x=0.0):
    """Exact lowest ``count`` omega [rad/s] of a stationary SS-F-SS-F plate under uniform ``N_x``."""
    d = fp.flexural_rigidity(youngs_modulus, thickness, poisson_ratio)
    rho_h = density * thickness
    nu = poisson_ratio
    found = []
    m = 0
    while True:
        m += 1
        k2 = (m * math.pi / span) ** 2
        # bending energy density >= (1 - nu^2) D w_xx^2, so this bounds mode m from below
        low = math.sqrt(((1 - nu * nu) * d * k2 * k2 + n_x * k2) / rho_h)
        if len(found) >= count and low > sorted(found)[count - 1]:
            break
        top = k2 + (2.0 * (count + 2) * math.pi / width) ** 2
        grid = np.linspace(1e-4, 1.0, 3000) ** 2 * top
        for symmetric in (True, False):
            vals = _levy_det(grid, k2, width, nu, symmetric)
            for i in np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)[0]:
                root = brentq(lambda s: _levy_det(np.array([s]), k2, width, nu, symmetric)[0],
                              grid[i], grid[i + 1], xtol=1e-14 * grid[i + 1], rtol=1e-15)
                found.append(math.sqrt((d * root * root + n_x * k2) / rho_h))
        # every root beyond the scanned range lies above this frequency
        assert len(found) < count or sorted(found)[count - 1] < math.sqrt((d * top * top + n_x * k2) / rho_h)
        assert m < 200
    return np.sort(found)[:count]


def test_levy_reference_reproduces_leissa():
    d = fp.flexural_rigidity(E, 0.01, NU)
    lam = levy_frequencies(1.0, 1.0, 0.01, 6) * math.sqrt(RHO * 0.01 / d)
    # Leissa's values are rounded to three decimals
    np.testing.assert_allclose(lam, LEISSA_SSFSF, rtol=0, atol=6e-4)


# --------------------------------------------------------------------------- stationary checks
def test_square_plate_against_leissa_and_levy():
    h = 0.01
    d = fp.flexural_rigidity(E, h, NU)
    omega = fp.stationary_plate_frequencies(1.0, 1.0, h, None, count=6, nx=12, ny=12)
    lam = omega * math.sqrt(RHO * h / d)
    np.testing.assert_allclose(lam, LEISSA_SSFSF, rtol=1e-4)
    np.testing.assert_allclose(omega, levy_frequencies(1.0, 1.0, h, 6), rtol=1e-7)


def test_tensioned_band_at_rest_against_levy():
    """The benchmark band under its uniform strain only, default mesh."""
    n_x = R0 / WIDTH
    omega = fp.stationary_plate_frequencies(SPAN, WIDTH, THICK, fp.uniform_strain(R0, WIDTH))
    ref = levy_frequencies(SPAN, WIDTH, THICK, 6, n_x=n_x)
    np.testing.assert_allclose(omega, ref, rtol=1e-7)


def test_narrow_plate_against_pinned_beam():
    b = 0.02
    n = np.arange(1, 7)
    beam = (n * math.pi / SPAN) ** 2 * math.sqrt(E * THICK ** 2 / (12 * RHO))   # EI / rhoA
    # nu = 0: the y-uniform plate modes are exactly the beam's
    omega = fp.stationary_plate_frequencies(SPAN, b, THICK, None, count=6, poisson_ratio=0.0,
                                            nx=16, ny=1)
    np.testing.assert_allclose(omega, beam, rtol=1e-6)
    # nu = 0.3: a narrow strip bends like a beam (EI = E h^3 b / 12), a little stiffer
    omega = fp.stationary_plate_frequencies(SPAN, b, THICK, None, count=6, nx=16, ny=1)
    ratio = omega / beam
    assert np.all(ratio > 1.0) and np.all(ratio < 1.002)
    assert np.all(np.diff(ratio) > 0)      # anticlastic stiffening grows with mode number


# --------------------------------------------------------------------------- assembly checks
def test_stress_profiles():
    y, wq = np.polynomial.legendre.leggauss(8)
    y = 0.5 * WIDTH * (y + 1.0)
    wq = 0.5 * WIDTH * wq
    x = np.full_like(y, 0.3)
    nx, nxy, ny = fp.roll_tensioning(TENSIONING, WIDTH)(x, y)
    assert np.allclose(nxy, 0) and np.allclose(ny, 0) and nx.shape == y.shape
    assert abs(wq @ nx) < 1e-9 * TENSIONING * WIDTH                       # no net force
    assert abs(wq @ (nx * (y - WIDTH / 2))) < 1e-9 * TENSIONING * WIDTH ** 2   # no net moment
    edge = fp.roll_tensioning(TENSIONING, WIDTH)(np.zeros(3), np.array([0.0, WIDTH / 2, WIDTH]))[0]
    np.testing.assert_allclose(edge, [TENSIONING, -TENSIONING / 2, TENSIONING])
    assert math.isclose(wq @ fp.uniform_strain(R0, WIDTH)(x, y)[0], R0)
    total = band_stress()(x, y)[0]
    np.testing.assert_allclose(total, R0 / WIDTH + nx)
    grid = np.zeros((3, 4))
    assert all(p.shape == grid.shape for p in band_stress()(grid, grid))


def test_matrices_on_exact_polynomial():
    """Energies of w = x (l - x), which lies in the quintic space and meets the supports."""
    c = 40.0
    sys_ = fp.assemble_plate(SPAN, WIDTH, THICK, c, band_stress(), nx=8, ny=2)
    full = sys_.basis.project(lambda p: p[0] * (SPAN - p[0]))
    q = full[sys_.free]
    np.testing.assert_allclose(sys_.expand(q), full, atol=1e-9)
    d = fp.flexural_rigidity(E, THICK, NU)
    l, b = SPAN, WIDTH
    assert math.isclose(q @ sys_.M @ q, RHO_H * b * l ** 5 / 30, rel_tol=1e-10)
    assert math.isclose(q @ sys_.Kxx @ q, b * l ** 3 / 3, rel_tol=1e-10)
    assert math.isclose(q @ sys_.Kb @ q, 4 * d * l * b, rel_tol=1e-10)
    # the roll-tensioning part carries no net force: only the uniform strain is felt
    assert math.isclose(q @ sys_.Ks @ q, R0 * l ** 3 / 3, rel_tol=1e-10)
    assert abs(q @ sys_.G @ q) < 1e-12 * abs(q @ sys_.K @ q)
    # structure
    for mat in (sys_.M, sys_.K, sys_.Kb, sys_.Ks, sys_.Kxx):
        assert abs(mat - mat.T).max() <= 1e-12 * abs(mat).max()
    assert abs(sys_.G + sys_.G.T).max() == 0.0
    resid = sys_.K - (sys_.Kb + sys_.Ks - RHO_H * c ** 2 * sys_.Kxx)
    assert abs(resid).max() <= 1e-12 * abs(sys_.K).max()
    half = fp.assemble_plate(SPAN, WIDTH, THICK, c / 2, band_stress(), nx=8, ny=2)
    assert abs(sys_.G - 2 * half.G).max() <= 1e-12 * abs(sys_.G).max()


def test_centred_element_matches_scikit_fem_argyris():
    args = (SPAN, WIDTH, THICK, 50.0, band_stress())
    a = fp.assemble_plate(*args, nx=4, ny=1, centred=True)
    b = fp.assemble_plate(*args, nx=4, ny=1, centred=False)
    for name in ("M", "G", "K"):
        x, y = getattr(a, name), getattr(b, name)
        assert abs(x - y).max() <= 1e-9 * abs(y).max()


# --------------------------------------------------------------------------- eigen-solver checks
def test_sparse_solver_matches_dense_quadratic_eigenproblem():
    sys_ = fp.assemble_plate(SPAN, WIDTH, THICK, 50.0, band_stress(), nx=8, ny=2)
    M, G, K = (m.toarray() for m in (sys_.M, sys_.G, sys_.K))
    n = M.shape[0]
    eye, zero = np.eye(n), np.zeros((n, n))
    # first companion form: lam [I 0; 0 M] [Q; lam Q] = [0 I; -K -G] [Q; lam Q]
    lam = sla.eigvals(np.block([[zero, eye], [-K, -G]]), np.block([[eye, zero], [zero, M]]))
    lam = lam[np.isfinite(lam)]
    assert np.all(np.abs(lam.real) < 1e-6 * np.abs(lam))
    dense = np.sort(lam.imag[lam.imag > 0])[:6]
    omega, modes = fp.gyroscopic_frequencies(sys_.M, sys_.G, sys_.K, 6, return_modes=True)
    np.testing.assert_allclose(omega, dense, rtol=1e-11)
    for w, q in zip(omega, modes.T):
        r = (-w * w) * (sys_.M @ q) + 1j * w * (sys_.G @ q) + sys_.K @ q
        assert np.linalg.norm(r) < 1e-9 * np.linalg.norm(sys_.K @ q)
    # at rest the gyroscopic route and the symmetric route agree
    rest = fp.assemble_plate(SPAN, WIDTH, THICK, 0.0, band_stress(), nx=8, ny=2)
    np.testing.assert_allclose(fp.gyroscopic_frequencies(rest.M, rest.G, rest.K, 6),
                               fp.symmetric_frequencies(rest.M, rest.K, 6), rtol=1e-11)


def test_above_critical_speed_is_refused():
    with pytest.raises(ValueError, match="critical"):
        fp.moving_plate_frequencies(SPAN, WIDTH, THICK, 200.0, band_stress(), nx=8, ny=2)


# --------------------------------------------------------------------------- moving checks
def test_moving_band_with_nu0_matches_exact_travelling_beam():
    """With nu = 0 and uniform N_x the y-uniform modes are those of a travelling beam."""
    b, c, n_x = 0.05, 50.0, R0 / WIDTH
    d = fp.flexural_rigidity(E, THICK, 0.0)
    band = ex.Band(SPAN, RHO_H * b, d * b, n_x * b, c)
    beam = ex.exact_eigenvalues(band, [], 4).imag
    omega = fp.moving_plate_frequencies(SPAN, b, THICK, c, fp.uniform_strain(n_x * b, b),
                                        count=8, poisson_ratio=0.0, nx=32, ny=1)
    np.testing.assert_allclose(nearest(omega, beam), beam, rtol=1e-8)


def test_membrane_limit_approaches_travelling_string():
    """Bending switched (almost) off: omega_n -> n pi (a^2 - c^2) / (a l)."""
    b, c, n_x = 0.05, 50.0, R0 / WIDTH
    string = ex.string_frequencies(n_x * b, RHO_H * b, SPAN, c, 2)
    gaps = []
    for modulus in (2e9, 2e7):
        sys_ = fp.assemble_plate(SPAN, b, THICK, c, fp.uniform_strain(n_x * b, b),
                                 youngs_modulus=modulus, nx=16, ny=1)
        omega, modes = fp.gyroscopic_frequencies(sys_.M, sys_.G, sys_.K, 8, return_modes=True)
        close = nearest(omega, string)
        gaps.append(close / string - 1.0)
    gaps = np.array(gaps)
    assert np.all(gaps > 0)                                   # bending only stiffens
    np.testing.assert_allclose(gaps[0] / gaps[1], 100.0, rtol=0.05)   # gap ~ D ~ E
    assert np.all(gaps[1] < 1e-5)
    # the fundamental travels with the band: its phase grows along +x at
    # omega c / (a^2 - c^2) (string: W = sin(pi x / l) exp(i omega c x / (a^2 - c^2)))
    a2 = n_x / RHO_H
    q = sys_.expand(modes[:, 0])
    vertex = sys_.basis.nodal_dofs[0]                         # the 'u' dofs
    p = sys_.basis.mesh.p
    on_edge = np.nonzero((np.abs(p[1]) < 1e-12) & (p[0] > 0.05) & (p[0] < SPAN - 0.05))[0]
    on_edge = on_edge[np.argsort(p[0, on_edge])]
    phase = np.unwrap(np.angle(q[vertex[on_edge]]))
    slope = np.polyfit(p[0, on_edge], phase, 1)[0]
    assert math.isclose(slope, omega[0] * c / (a2 - c * c), rel_tol=1e-3)


@pytest.mark.slow
def test_moving_tensioned_band_converges_under_refinement():
    """Mesh convergence of the benchmark band (strain + roll tensioning) at 0, 30, 50 m/s."""
    levels = (2, 3, 4, fp.DEFAULT_CELLS_ACROSS)
    finest = 10
    report = []
    previous = None
    for c in SPEEDS:
        omega = {ny: fp.moving_plate_frequencies(SPAN, WIDTH, THICK, c, band_stress(), ny=ny)
                 for ny in levels + (finest,)}
        ref = omega[finest]
        err = {ny: np.max(np.abs(omega[ny] / ref - 1.0)) for ny in levels}
        rate = math.log(err[2] / err[4]) / math.log(2.0)
        report.append((c, rate, err[fp.DEFAULT_CELLS_ACROSS]))
        assert all(err[i] > err[j] for i, j in zip(levels, levels[1:]))   # monotone
        assert rate > 5.0                         # observed ~6-7 (quintic C1 elements)
        assert err[fp.DEFAULT_CELLS_ACROSS] < 2e-7     # default mesh, target 1e-6
        # the default call is the default mesh
        np.testing.assert_allclose(
            fp.moving_plate_frequencies(SPAN, WIDTH, THICK, c, band_stress()),
            omega[fp.DEFAULT_CELLS_ACROSS], rtol=1e-12)
        np.testing.assert_allclose(
            fp.moving_plate_frequency_sweep(SPAN, WIDTH, THICK, [c], band_stress())[0],
            omega[fp.DEFAULT_CELLS_ACROSS], rtol=1e-12)
        if previous is not None:
            assert np.all(ref < previous)         # frequencies fall with speed
        previous = ref
    print("\nspeed, observed rate (ny 2 -> 4), default-mesh max rel. error:",
          *(f"{c:.0f} m/s: {r:.2f}, {e:.1e}" for c, r, e in report), sep="\n  ")


@pytest.mark.slow
def test_moving_tensioned_band_fine_mesh_agreement():
    """Fine meshes agree to ~1e-9: no round-off floor from the element's Vandermonde matrices."""
    for c in (0.0, 50.0):
        a = fp.moving_plate_frequencies(SPAN, WIDTH, THICK, c, band_stress(), ny=10)
        b = fp.moving_plate_frequencies(SPAN, WIDTH, THICK, c, band_stress(), ny=16)
        np.testing.assert_allclose(a, b, rtol=5e-9)
