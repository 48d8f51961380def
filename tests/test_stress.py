"""In-plane stress fields: equilibrium, edge tractions, beam theory, convergence, checks."""

import doctest

import numpy as np
import pytest
from scipy.integrate import quad

import sawblade.stress as st
from sawblade.errors import StudyError
from sawblade.plots_stress import plot_fourier_convergence, plot_stress
from sawblade.stress_convergence import fourier_convergence

SPAN, WIDTH = 1.0, 0.25          # a wide blade: l/b = 4
X1, X2 = 0.3, 0.8                # figure 3.11's segment (s_u = 0.3 l, s_l = 0.2 l)
PARTS = {"tangential": st.cutting_tangential, "normal": st.cutting_normal}


def _accumulated(x, x1, x2):
    """Load accumulated upstream of x [per unit traction], and its integral."""
    d = x2 - x1
    c1 = np.clip(x - x1, 0.0, d)
    c2 = np.where(x < x1, 0.0, np.where(x < x2, 0.5 * (x - x1) ** 2, 0.5 * d * d + d * (x - x2)))
    return c1, c2


def _fields(span=SPAN, width=WIDTH, x1=X1, x2=X2, **kwargs):
    return [(name, make(span, width, x1, x2, **kwargs)) for name, make in PARTS.items()]


# -- across-the-width profiles --------------------------------------------------
def test_profiles_have_the_documented_values_and_resultants():
    b = WIDTH
    y = np.array([0.0, 0.5 * b, b])
    assert np.allclose(st.strain(b).profile(y), 1.0 / b)
    assert np.allclose(st.tilt(b).profile(y), [1.0, 0.0, -1.0])
    assert np.allclose(st.crown(b).profile(y), [-2.0, 1.0, -2.0])
    assert np.allclose(st.roll_tensioning(b).profile(y), [1.0, -0.5, 1.0])
    expected = {  # (force [N], moment [N m]) per unit magnitude
        "strain": (1.0, 0.0), "tilt": (0.0, -b**2 / 6.0), "crown": (0.0, 0.0), "roll_tensioning": (0.0, 0.0),
    }
    for name, (force, moment) in expected.items():
        field = getattr(st, name)(b)
        assert field.is_separable
        f = field.profile
        assert quad(f, 0.0, b)[0] == pytest.approx(force, abs=1e-14)
        assert quad(lambda t: f(t) * (t - 0.5 * b), 0.0, b)[0] == pytest.approx(moment, abs=1e-14)
        F, V, M = field.resultants(np.array([0.1, 0.7]))
        assert np.allclose(F, force, atol=1e-14) and np.allclose(V, 0.0) and np.allclose(M, moment, atol=1e-15)
        nx, nxy, ny = field(np.array([[0.0], [0.5]]), y)
        assert nx.shape == (2, 3) and not nxy.any() and not ny.any()
        assert np.allclose(nx, f(y)[None, :])


def test_crown_is_minus_twice_roll_tensioning():
    y = np.linspace(0.0, WIDTH, 7)
    assert np.allclose(st.crown(WIDTH).profile(y), -2.0 * st.roll_tensioning(WIDTH).profile(y))


def test_tensioning_profile_accepts_self_equilibrated_profiles():
    b = WIDTH
    smooth = st.tensioning_profile(b, lambda y: np.cos(2 * np.pi * y / b))
    assert smooth.is_separable
    assert np.allclose(smooth.profile([0.0, b / 2]), [1.0, -1.0])

    def kinked(y):           # scalar-only, with kinks: a heated edge zone, equilibrated by hand
        e = y / b
        if e < 0.1:
            return -(1.0 - e / 0.1)
        return 0.0

    total = quad(kinked, 0, b, points=[0.1 * b])[0]
    first = quad(lambda t: kinked(t) * (t - b / 2), 0, b, points=[0.1 * b])[0]
    field = st.tensioning_profile(b, lambda y: kinked(y) - total / b - 12 * first / b**3 * (y - b / 2))
    assert field.profile(np.array([0.0]))[0] == pytest.approx(-1.0 - total / b + 6 * first / b**2)


@pytest.mark.parametrize("profile, problem", [
    (lambda y: np.ones_like(y), "net force"),
    (lambda y: y - 0.25 / 2 + 1e-6 * 0.25, "net force"),
    (lambda y: 1.0 - 2.0 * y / 0.25, "moment"),
    (lambda y: (12 * (y / 0.25 - 0.5) ** 2 - 1) / 2 + 1e-6 * (y / 0.25 - 0.5), "moment"),
])
def test_tensioning_profile_rejects_force_or_moment(profile, problem):
    with pytest.raises(StudyError, match=problem):
        st.tensioning_profile(WIDTH, profile)


def test_tensioning_profile_rejects_bad_input():
    with pytest.raises(StudyError, match="callable"):
        st.tensioning_profile(WIDTH, 3.0)
    with pytest.raises(StudyError, match="finite"):
        st.tensioning_profile(WIDTH, lambda y: np.full(np.shape(y), np.nan))
    with pytest.raises(StudyError, match="width"):
        st.roll_tensioning(0.0)


def test_thermal_tensioning_is_self_equilibrated_and_a_hot_edge_loses_tension():
    b, h = WIDTH, 1.1e-3
    hot = st.thermal_tensioning(b, lambda y: np.maximum(0.0, 30.0 * (1.0 - y / (0.1 * b))), h)
    f = hot.profile
    size = quad(lambda t: abs(f(t)), 0, b, points=[0.1 * b])[0]
    assert abs(quad(f, 0, b, points=[0.1 * b])[0]) < 1e-10 * size
    assert abs(quad(lambda t: f(t) * (t - b / 2), 0, b, points=[0.1 * b])[0]) < 1e-10 * size * b
    assert f(np.array([0.0]))[0] < 0.0 < f(np.array([0.15 * b]))[0]
    # a linear temperature only rotates and stretches the section: no stress
    assert np.abs(st.thermal_tensioning(b, lambda y: 5.0 + 40.0 * y, h).profile(np.linspace(0, b, 9))).max() < 1e-6


# -- the field object ----------------------------------------------------------------
def test_fields_add_and_scale_linearly():
    b = WIDTH
    a, c = st.strain(b), st.cutting(SPAN, b, X1, X2, tangential=1.0, normal=0.4)
    x = np.linspace(0.05, 0.95, 7)[:, None]
    y = np.linspace(0.01, b, 5)[None, :]
    combo = 3.0 * a - c * 2.0 + st.roll_tensioning(b)
    expected = [3 * p - 2 * q + r for p, q, r in zip(a(x, y), c(x, y), st.roll_tensioning(b)(x, y))]
    assert all(np.allclose(u, v, rtol=1e-13, atol=1e-13) for u, v in zip(combo(x, y), expected))
    assert not combo.is_separable and combo.span == SPAN
    total = sum([st.tilt(b), st.crown(b)])
    assert total.is_separable and total.span is None
    assert np.allclose(total.profile(y), st.tilt(b).profile(y) + st.crown(b).profile(y))
    with pytest.raises(StudyError, match="varies along the band"):
        c.profile(y)
    with pytest.raises(StudyError, match="widths"):
        st.strain(b) + st.strain(2 * b)
    with pytest.raises(StudyError, match="finite"):
        np.inf * a


def test_beam_field_is_saint_venant():
    b = WIDTH
    field = st.beam_field(b, force=2.0, moment=-0.3, shear=0.5)
    F, V, M = field.resultants(np.array([0.0, 0.4]))
    assert np.allclose(F, 2.0) and np.allclose(V, 0.5) and np.allclose(M, [-0.3, -0.3 + 0.5 * 0.4])
    _, nxy, ny = field(np.array([0.2, 0.6]), np.array([[0.0], [b]]))
    assert not ny.any() and np.abs(nxy).max() < 1e-15
    assert not field.is_separable and st.beam_field(b, force=1.0).is_separable


# -- cutting: the plane-stress problem -------------------------------------------------
@pytest.mark.parametrize("accelerated", [True, False])
@pytest.mark.parametrize("segment", [(X1, X2), (0.0, SPAN)])
def test_cutting_fields_are_in_equilibrium(accelerated, segment):
    """dN_x/dx + dN_xy/dy = 0 and dN_xy/dx + dN_y/dy = 0 by 4th-order differences.

    Every term is an exact solution, so the residual is the stencil's own
    error: it falls like h^4 (16 times per halving) and is ~1e-8 at h = b/1000.
    """
    b = WIDTH
    x = np.linspace(0.02, 0.98, 25)[:, None]
    y = np.linspace(0.1 * b, 0.95 * b, 9)[None, :]

    def residuals(field, h):
        def derivative(shift):       # of (N_x, N_xy, N_y), 4th-order central
            a, b_, c, d = (np.array(shift(s * h)) for s in (-2, -1, 1, 2))
            return (8 * (c - b_) - (d - a)) / (12 * h)

        dx = derivative(lambda e: field(x + e, y))
        dy = derivative(lambda e: field(x, y + e))
        return np.abs(dx[0] + dy[1]).max(), np.abs(dx[1] + dy[2]).max()

    for name, field in _fields(x1=segment[0], x2=segment[1], terms=200, accelerated=accelerated):
        scale = np.abs(np.array(field(x, y))).max() / b
        coarse = residuals(field, 2e-3 * b)
        fine = residuals(field, 1e-3 * b)
        for r_coarse, r_fine in zip(coarse, fine):
            assert r_fine < 5e-8 * scale, name
            assert r_fine < 1e-12 * scale or r_coarse > 10 * r_fine, name


@pytest.mark.parametrize("name, field", _fields())
def test_accelerated_cutting_meets_the_edge_tractions(name, field):
    x = np.linspace(0.0, SPAN, 2001)
    x = x[(np.abs(x - X1) > 1e-9) & (np.abs(x - X2) > 1e-9)]
    load = ((x >= X1) & (x <= X2)).astype(float)
    _, nxy, ny = field(x, 0.0)
    applied, other = (nxy, ny) if name == "tangential" else (-ny, nxy)
    assert np.abs(applied - load).max() < 1e-12
    assert np.abs(other).max() < 1e-12
    _, nxy, ny = field(x, WIDTH)
    assert max(np.abs(nxy).max(), np.abs(ny).max()) < 1e-12
    # right next to the segment's ends as well: no Gibbs overshoot
    near = np.array([X1 - 1e-6, X1 + 1e-6, X2 - 1e-6, X2 + 1e-6])
    _, nxy, ny = field(near, 0.0)
    assert np.allclose(nxy if name == "tangential" else -ny, [0, 1, 1, 0], atol=1e-9)


@pytest.mark.parametrize("name, field", _fields(terms=1000, accelerated=False))
def test_plain_series_meets_the_edge_tractions_away_from_the_gibbs_zones(name, field):
    gap = 0.05 * SPAN
    x = np.linspace(0.0, SPAN, 801)
    x = x[(np.abs(x - X1) >= gap) & (np.abs(x - X2) >= gap)]
    load = ((x >= X1) & (x <= X2)).astype(float)
    _, nxy, ny = field(x, 0.0)
    applied, other = (nxy, ny) if name == "tangential" else (-ny, nxy)
    # the truncated series of a step: error ~ L / (2 pi^2 N gap)
    assert np.abs(applied - load).max() < 0.01
    assert np.abs(other).max() < 1e-13
    _, nxy, ny = field(x, WIDTH)                 # every term meets the free back edge exactly
    assert max(np.abs(nxy).max(), np.abs(ny).max()) < 1e-13


@pytest.mark.parametrize("accelerated, tol", [(True, 1e-12), (False, 1e-9)])
def test_full_span_cutting_is_the_elementary_solution_in_the_interior(accelerated, tol):
    b = 0.05                                      # l/b = 20: end effects ~ exp(-4.21 * 6) at 0.3 l
    field = st.cutting_tangential(SPAN, b, 0.0, SPAN, accelerated=accelerated,
                                  terms=None if accelerated else 2000)
    x = np.linspace(0.3, 0.7, 21)[:, None]
    y = np.linspace(0.0 if accelerated else 0.05 * b, b, 21)[None, :]
    nx, nxy, ny = field(x, y)
    eta = y / b
    scale = SPAN / b
    assert np.abs(nx - x * (4 - 6 * eta) / b).max() < tol * scale
    assert np.abs(nxy - (1 - 4 * eta + 3 * eta**2)).max() < tol * scale
    assert np.abs(ny).max() < tol * scale


def test_far_field_is_beam_theory_upstream_zero_downstream_carried():
    span, b, x1, x2 = 3.0, 0.05, 1.0, 2.0
    y = np.linspace(0.0, b, 11)
    eta = y / b
    d = x2 - x1
    for name, field in _fields(span, b, x1, x2):
        xd = 0.5 * (x2 + span)
        nx, nxy, ny = field(xd, y)
        if name == "tangential":     # force d at the cutting edge: eccentricity b/2
            ref_nx, ref_nxy = d * (4 - 6 * eta) / b, 0 * y
        else:                        # cantilever: shear -d, moment -d (x - x_c)
            ref_nx = 12 * (-d * (xd - 0.5 * (x1 + x2))) * (eta - 0.5) / b**2
            ref_nxy = -6 * d * eta * (1 - eta) / b
        scale = np.abs(ref_nx).max()
        assert np.abs(nx - ref_nx).max() < 1e-11 * scale, name
        assert np.abs(nxy - ref_nxy).max() < 1e-11 * scale, name
        assert np.abs(ny).max() < 1e-11 * scale, name
        assert np.abs(np.array(field(0.5 * x1, y))).max() < 1e-12 * scale, name


@pytest.mark.parametrize("accelerated", [True, False])
def test_section_resultants_accumulate_the_load(accelerated):
    x = np.linspace(0.0, SPAN, 101)
    x = x[(np.abs(x - X1) > 0.03) & (np.abs(x - X2) > 0.03)]
    c1, c2 = _accumulated(x, X1, X2)
    b = WIDTH
    tol = 1e-10 if accelerated else 4e-3
    (_, t), (_, n) = _fields(terms=None if accelerated else 1000, accelerated=accelerated)
    F, V, M = t.resultants(x, points=200)
    assert np.abs(F - c1).max() < tol and np.abs(V).max() < tol and np.abs(M + 0.5 * b * c1).max() < tol * b
    F, V, M = n.resultants(x, points=200)
    assert np.abs(F).max() < tol and np.abs(V + c1).max() < tol and np.abs(M + c2).max() < tol


def test_cutting_is_linear_in_its_magnitudes():
    x = np.linspace(0.0, SPAN, 13)[:, None]
    y = np.linspace(0.02, WIDTH, 4)[None, :]
    (_, t), (_, n) = _fields()
    both = st.cutting(SPAN, WIDTH, X1, X2, tangential=2.5, normal=-0.7)
    expected = [2.5 * p - 0.7 * q for p, q in zip(t(x, y), n(x, y))]
    assert all(np.allclose(u, v, rtol=1e-13, atol=1e-12) for u, v in zip(both(x, y), expected))
    assert len(st.cutting(SPAN, WIDTH, X1, X2).parts) == 1
    zero = st.cutting(SPAN, WIDTH, X1, X2, tangential=0.0)
    assert all(not v.any() for v in zero(x, y))


def test_cutting_does_not_depend_on_the_period():
    x = np.linspace(-0.5 * 10 * WIDTH + 0.5, SPAN, 41)[:, None]
    y = np.linspace(0.0, WIDTH, 7)[None, :]
    for name, field in _fields():
        longer = PARTS[name](SPAN, WIDTH, X1, X2, period=SPAN + 25 * WIDTH)
        scale = np.abs(np.array(field(x, y))).max()
        inside = x[:, 0] >= 0.0
        diff = np.abs(np.array(field(x, y)) - np.array(longer(x, y)))
        assert diff[:, inside].max() < 1e-13 * scale, name
        assert diff.max() < 1e-9 * scale, name     # from 3 b before the span


def test_grid_and_scattered_evaluation_agree():
    field = st.cutting(SPAN, WIDTH, X1, X2, tangential=1.0, normal=1.0, terms=300)
    xs, ys = np.linspace(0, SPAN, 17), np.linspace(0.001, WIDTH, 6)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    grid = np.array(field(gx, gy))
    rng = np.random.default_rng(0)
    order = rng.permutation(gx.size)
    scattered = np.array(field(gx.ravel()[order], gy.ravel()[order]))
    assert np.allclose(scattered, grid.reshape(3, -1)[:, order], rtol=1e-12, atol=1e-12)


def test_convergence_in_the_number_of_terms():
    b, L = WIDTH, SPAN + 10 * WIDTH
    fast = fourier_convergence(SPAN, b, X1, X2, terms=(10, 20, 30, 40), accelerated=True, points=(41, 11))
    # accelerated: exponential everywhere, error ~ exp(-2 pi b N / L)
    assert fast.exponential_rate("interior") == pytest.approx(-2 * np.pi * b / L, rel=0.1)
    assert fast.exponential_rate("back") == pytest.approx(-2 * np.pi * b / L, rel=0.1)
    assert fast.edge.max() < 1e-13 and fast.interior[-1] < 1e-8
    plain = fourier_convergence(SPAN, b, X1, X2, terms=(50, 100, 200, 400), points=(41, 11))
    # plain series: exponential at y >= b/10 (~ exp(-2 pi (b/10) N / L)), like 1/N on the loaded edge
    assert plain.exponential_rate("interior") == pytest.approx(-2 * np.pi * 0.1 * b / L, rel=0.2)
    assert -1.3 < plain.rate("edge") < -0.7
    assert -1.3 < plain.rate("force") < -0.7
    assert plain.back.max() < 1e-13
    assert np.all(np.diff(np.log(plain.interior)) < 0)


def test_default_terms_are_converged():
    for name, field in _fields():
        part = field.parts[0][1]
        assert part.terms == st.default_cutting_terms(SPAN, WIDTH)
        fewer = PARTS[name](SPAN, WIDTH, X1, X2, terms=int(0.8 * part.terms))
        x = np.linspace(0.0, SPAN, 23)[:, None]
        y = np.linspace(0.0, WIDTH, 9)[None, :]
        a, c = np.array(field(x, y)), np.array(fewer(x, y))
        assert np.abs(a - c).max() < 1e-13 * np.abs(a).max()


@pytest.mark.parametrize("kwargs, key", [
    ({"x1": 0.5, "x2": 0.5}, "x1 = 0.5, x2 = 0.5"),
    ({"x1": 0.6, "x2": 0.4}, "x1 = 0.6, x2 = 0.4"),
    ({"x1": -0.1, "x2": 0.4}, "x1 = -0.1"),
    ({"x1": 0.1, "x2": 1.2}, "x2 = 1.2"),
    ({"x1": float("nan"), "x2": 0.4}, "x1"),
    ({"x1": 0.1, "x2": 0.4, "terms": 0}, "terms"),
    ({"x1": 0.1, "x2": 0.4, "period": 0.9}, "period"),
])
def test_bad_cutting_arguments_raise_study_errors(kwargs, key):
    for make in (st.cutting_tangential, st.cutting_normal, st.cutting):
        with pytest.raises(StudyError, match=key.replace(".", r"\.")):
            make(SPAN, WIDTH, **kwargs)


# -- figures and docs --------------------------------------------------------------
def test_plots_return_figures():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    field = st.cutting(SPAN, WIDTH, X1, X2, tangential=1.0, normal=0.5)
    fig = plot_stress(field, SPAN, WIDTH, points=(41, 11), title="figure 3.11")
    assert len([ax for ax in fig.axes if ax.get_title() in st.COMPONENTS]) == 3
    fig2 = plot_stress(st.roll_tensioning(WIDTH), SPAN, WIDTH, components=("N_x", "N_y"), points=(21, 9))
    fig3 = plot_fourier_convergence(SPAN, WIDTH, X1, X2, terms=(20, 40, 80), shown=(20, 80))
    assert len(fig3.axes) == 2
    for f in (fig, fig2, fig3):
        plt.close(f)
    with pytest.raises(StudyError, match="N_z"):
        plot_stress(field, SPAN, WIDTH, components=("N_z",))


def test_docstring_examples_run():
    import matplotlib

    matplotlib.use("Agg")
    result = doctest.testmod(st, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0
