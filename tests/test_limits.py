"""Stability limits, root loci and H2 norms in open and closed loop (sawblade.limits).

Closed forms: a two-degree-of-freedom circulatory (Ziegler-type) system
whose flutter load follows from its characteristic polynomial, with and
without damping and under velocity feedback; the divergence speed of a
moving pinned beam; the vibration energy of a stationary beam with
mass-proportional damping. Independent routes: the open-loop onset of
:func:`sawblade.instability_onset`, and a dense sweep of the closed-loop
poles (:func:`sawblade.control.synthesis.closed_loop_poles` on the plant of
:func:`sawblade.plant.plant`) whose crossing is interpolated linearly.
"""

import math
import warnings

import control as ct
import numpy as np
import pytest
import scipy.linalg

from example_runner import EXAMPLES, load_example

import sawblade as sb
from sawblade.closedloop import h2, limits
from sawblade.lti import matrices, closed_loop_poles, h2_norm
from sawblade.studies import design
from sawblade.model import SecondOrderSystem
from sawblade.plant import generalized_plant, plant
from sawblade.plate import PlateSystem

KEY = "load.0.value"


# ----------------------------------------------------------------------------------------------
# A two-degree-of-freedom circulatory system with a closed-form flutter load
#
#   q'' + d q' + [[a, p], [-p, b]] q = u,   det = (mu + a)(mu + b) + p^2,  mu = lambda^2 + d lambda.
#
# Past p0 = |a - b| / 2 the roots mu = -m +- i sqrt(p^2 - p0^2), m = (a + b) / 2, are complex; lambda = i w
# solves lambda^2 + d lambda = mu when w^2 = m and d w = sqrt(p^2 - p0^2), so flutter starts at
#   p_cr = sqrt(p0^2 + d^2 m),  frequency sqrt(m)  (undamped: p_cr = p0, where the two modes coalesce).


class TwoDof:
    """The system above as a model with one affine parameter ``p`` (a duck-typed ParametricSystem)."""

    def __init__(self, a=4.0, b=1.0, d=0.0, sensors=False):
        self.a, self.b, self.d = a, b, d
        self.size = 2
        self.actuators = (sb.Actuator(at=0.0, name="actuator[0]"), sb.Actuator(at=0.0, name="actuator[1]")) \
            if sensors else ()
        self.sensors = (sb.Sensor(at=0.0, measures="velocity", name="sensor[0]"),
                        sb.Sensor(at=0.0, measures="velocity", name="sensor[1]")) if sensors else ()

    def parameter_key(self, name):
        assert name == "p"
        return "p"

    def at(self, p=0.0):
        eye = np.eye(2)
        return SecondOrderSystem(mass=eye, damping=self.d * eye, gyroscopic=np.zeros((2, 2)),
                                 stiffness=np.array([[self.a, p], [-p, self.b]]), input_matrix=eye,
                                 position_output=np.zeros((2, 2)), velocity_output=eye,
                                 shape_functions=None, parameters={"p": p})

    def flutter_load(self, extra_damping=0.0):
        d = self.d + extra_damping
        return math.sqrt(((self.a - self.b) / 2) ** 2 + d * d * (self.a + self.b) / 2)


@pytest.mark.parametrize("d", [0.0, 0.2])
def test_two_dof_flutter_load_matches_the_closed_form(d):
    model = TwoDof(d=d)
    exact = model.flutter_load()
    r = limits.stability_limit(model, "p", upper=3.0, samples=7, tolerance=1e-9)
    assert r.status == "crossing" and r.kind == "flutter" and r.loop == "open"
    assert r.limit == pytest.approx(exact, rel=2e-9)                 # 1.5 undamped, sqrt(2.35) damped
    assert r.bracket[0] < exact * (1 + 1e-8) and exact <= r.bracket[1] * (1 + 1e-12)
    assert r.frequency_hz == pytest.approx(math.sqrt(2.5) / (2 * math.pi), rel=1e-4)
    assert 8 <= r.evaluations <= 40
    assert r.marginal_at_lower == (d == 0.0)                         # on the axis at p = 0 when undamped
    assert "lower end" not in r.note                                 # a coalescence: a physical threshold
    assert r.abscissa_at_lower == pytest.approx(-d / 2 if d else 0.0, abs=1e-12)
    # the limit is the bracket's unstable end: the note gives its stable end too, at which the loop is stable
    assert f", stable at {r.bracket[0]:.7g}" in r.note
    lam = limits.spectrum(model, None, "p", r.bracket[0])
    assert lam.real.max() <= 1e-9 * np.abs(lam).max()


def test_velocity_feedback_raises_the_two_dof_flutter_load_as_damping_does():
    model = TwoDof(sensors=True)
    c = 0.3
    K = ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), c * np.eye(2))   # u = -c q'
    r = limits.stability_limit(model, "p", K, upper=3.0, samples=7, tolerance=1e-9)
    assert r.loop == "closed" and r.kind == "flutter"
    assert r.limit == pytest.approx(model.flutter_load(extra_damping=c), rel=2e-9)   # sqrt(2.25 + 0.09 * 2.5)
    assert limits.closed_loop_abscissa(model, K, "p", 0.0) == pytest.approx(-c / 2, rel=1e-12)
    # the open loop of the same model (undamped) flutters at p0
    assert limits.stability_limit(model, "p", upper=3.0, tolerance=1e-9).limit == pytest.approx(1.5, rel=2e-9)


def test_root_locus_of_the_two_dof_system_follows_its_characteristic_polynomial():
    model = TwoDof(d=0.2, sensors=True)
    K = ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), 0.1 * np.eye(2))
    values = np.linspace(0.0, 2.5, 11)
    ds = limits.root_locus(model, "p", values, K, count=2)
    assert ds.attrs["loop"] == "closed" and ds.sizes["mode"] == 2
    lam = ds["growth_rate"].values + 1j * ds["frequency"].values
    for p, row in zip(values, lam):
        d = 0.3   # blade damping plus feedback
        poly = np.polymul([1, d, 4.0], [1, d, 1.0]) + np.array([0, 0, 0, 0, p * p])
        roots = np.roots(poly)
        for z in row:   # (at p = p0 the two pairs coincide: a double root, accurate to sqrt(eps))
            assert np.min(np.abs(roots - z)) < 1e-7 * max(abs(z), 1.0)
        assert np.max(roots.real) == pytest.approx(float(ds["spectral_abscissa"].sel(p=p)), abs=1e-7)
    limit = limits.stability_limit(model, "p", K, upper=2.5, tolerance=1e-9).limit
    unstable = ds["spectral_abscissa"].values > 0
    assert np.all(values[unstable] > limit) and np.all(values[~unstable] < limit)


# ----------------------------------------------------------------------------------------------
# A moving pinned beam: the divergence speed in closed form


def test_divergence_speed_of_a_moving_beam():
    blade = sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3)
    model = sb.build_model(blade, sb.Operation(tension=300.0, speed=0.0, eta=0.0),
                           discretisation=sb.Discretisation("polynomial", 12))
    exact = model.analytic_critical_speed()   # c^2 = (R0 + EI (pi/l)^2) / (rho A)
    r = limits.stability_limit(model, "speed", upper=1.5 * exact, samples=7, tolerance=1e-10)
    assert r.kind == "divergence" and r.frequency_hz == 0.0
    assert r.limit == pytest.approx(exact, rel=1e-8)
    assert r.marginal_at_lower                                     # undamped: imaginary-axis modes below
    assert abs(r.eigenvalue.imag) <= 1e-6 * abs(r.eigenvalue) or r.eigenvalue.imag == 0.0


def test_a_divergence_window_between_scan_points_is_found_from_the_stiffness():
    """Fixed wheels at 12 terms: the stiffness loses its first eigenvalue at the critical speed (37.8996 m/s)
    and its second before 39 m/s, where the undamped blade is gyroscopically stable again (an even count). The
    scan's 21 points (3 m/s apart) saw 36 and 39 m/s stable, and the limit was a flutter at 39.11 m/s (1.7 Hz).
    Now a rise in the count of negative stiffness eigenvalues between stable scan points places the divergence
    at its zero. The same with a damper of 1e12 N s/m, whose rounding band hid the growth up to 40.76 m/s."""
    import scipy.linalg

    blade = sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3)
    fixed = sb.Operation(tension=300.0, speed=0.0, eta=0.0)
    for loads in ([], [sb.Load("damper", 1e12, at=0.5)]):
        model = sb.build_model(blade, fixed, loads=loads, discretisation=sb.Discretisation("polynomial", 12))
        exact = model.analytic_critical_speed()
        r = limits.stability_limit(model, "speed", upper=60.0, tolerance=1e-6)
        assert r.kind == "divergence" and r.frequency_hz == 0.0 and r.status == "crossing", r
        assert r.bracket[0] <= exact <= r.bracket[1] and r.limit == pytest.approx(exact, rel=1e-6)
        assert "between the stable scan values 36 and 39" in r.note
        # an independent route: the first-order matrix just above the limit has a real positive eigenvalue
        system = model.at(speed=r.limit * (1 + 1e-4))
        n = model.size
        M, D, K = system.mass, system.damping + system.gyroscopic, system.stiffness
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-scipy.linalg.solve(M, K), -scipy.linalg.solve(M, D)]])
        lam = scipy.linalg.eigvals(A)
        assert np.any((np.abs(lam.imag) < 1e-6 * np.abs(lam).max()) & (lam.real > 0)), lam
    # and the window is real: at 39 m/s the undamped blade is stable, with two negative stiffness eigenvalues
    model = sb.build_model(blade, fixed, discretisation=sb.Discretisation("polynomial", 12))
    assert np.sum(np.linalg.eigvalsh(model.at(speed=39.0).stiffness) < 0) == 2
    assert limits.stability_limit(model, "speed", lower=39.0, upper=39.05, samples=3).status == "stable over the range"


# ----------------------------------------------------------------------------------------------
# The wide blade under a cutting load


BLADE = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
OPERATION = sb.Operation(tension=37.5e3, speed=45.0, eta=1.0, xi=0.0)
STRESS = sb.Stress(tensioning=20e3)


def cutting_plate(damping=sb.Damping(modal=0.01), components="both", terms=(10, 5)):
    load = sb.Load("follower", 0.0, region=(0.24, 0.56), edge="cutting", components=components, name="cutting")
    return PlateSystem(BLADE, OPERATION, loads=[load], discretisation=sb.Discretisation("polynomial", terms),
                       stress=STRESS, damping=damping)


@pytest.fixture(scope="module")
def plate():
    return cutting_plate()


@pytest.fixture(scope="module")
def controlled():
    """The study file's single-span blade and its loop-shaping controller."""
    study = sb.load_study(EXAMPLES / "wide_blade_cutting_control.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = design(study)
    return study.model(), result


def test_open_loop_limit_equals_the_instability_onset(plate):
    r = limits.stability_limit(plate, KEY, upper=40e3, tolerance=1e-7)
    onset, kind = sb.instability_onset(plate, KEY, 0.0, 40e3, samples=21, rtol=1e-7)
    assert r.status == "crossing" and r.kind == kind == "flutter"
    # the onset's single rounding band (1e-9 of the largest |lambda|) sits a little higher
    assert r.limit == pytest.approx(onset, rel=1e-5)
    assert 1e4 < r.limit < 2e4 and 140.0 < r.frequency_hz < 160.0      # the fourth mode, about 150 Hz
    assert r.bracket[1] - r.bracket[0] <= 1e-7 * r.limit
    # the abscissa changes sign there (at the limit itself it is within the rounding band, about 1e-6 1/s)
    assert abs(limits.closed_loop_abscissa(plate, None, KEY, r.limit)) < 1e-5
    assert limits.closed_loop_abscissa(plate, None, KEY, 0.999 * r.limit) < 0.0
    assert limits.closed_loop_abscissa(plate, None, KEY, 1.001 * r.limit) > 0.0


def test_closed_loop_limit_matches_a_dense_sweep_of_the_loop_poles(controlled):
    model, result = controlled
    K = result.controller
    assert result.stable and result.stability_margin > 0.1               # stabilising at the design point
    r = limits.stability_limit(model, KEY, K, upper=80e3, tolerance=1e-7)
    assert r.loop == "closed" and r.kind == "flutter"
    # independent: python-control plant and closed_loop_poles on a dense grid, crossing interpolated linearly
    grid = np.linspace(0.97 * r.limit, 1.03 * r.limit, 25)
    alpha = np.array([np.max(closed_loop_poles(plant(model, **{KEY: v}), K).real) for v in grid])
    i = int(np.argmax(alpha > 0))
    assert i > 0 and np.all(alpha[:i] < 0)
    crossing = grid[i - 1] - alpha[i - 1] * (grid[i] - grid[i - 1]) / (alpha[i] - alpha[i - 1])
    assert r.limit == pytest.approx(crossing, rel=1e-5)
    # the controller at least doubles the open loop's limit (15.5 kN/m at 12 x 8 terms)
    open_loop = limits.stability_limit(model, KEY, upper=80e3, tolerance=1e-4)
    assert open_loop.limit == pytest.approx(15.51e3, rel=2e-3)
    assert r.limit > 2.0 * open_loop.limit


def test_root_locus_tracks_the_fluttering_mode(controlled):
    model, result = controlled
    K = result.controller
    values = np.linspace(0.0, 45e3, 10)
    ds = limits.root_locus(model, KEY, values, K, count=10 + result.order)
    assert ds.attrs["loop"] == "closed" and ds.attrs["controller_order"] == result.order
    alpha = np.array([np.max(closed_loop_poles(plant(model, **{KEY: v}), K).real) for v in values])
    np.testing.assert_allclose(ds["spectral_abscissa"].values, alpha, rtol=1e-8, atol=1e-9)
    # past the limit the tracked modes contain the growing one
    assert ds["growth_rate"].values[-1].max() == pytest.approx(alpha[-1], rel=1e-8)
    assert alpha[-1] > 0 > alpha[0]
    # open loop: the blade modes over the same values, the same onset in the abscissa
    open_ds = limits.root_locus(model, KEY, values)
    assert open_ds.attrs["loop"] == "open" and open_ds.sizes["mode"] == 8
    assert np.all(np.diff(open_ds["frequency"].values[0]) >= 0)


def test_stable_over_the_range(plate):
    r = limits.stability_limit(plate, KEY, upper=5e3, samples=6)
    assert r.status == "stable over the range" and r.stable_over_range
    assert math.isinf(r.limit) and r.bracket == (5e3, math.inf) and r.kind is None and r.eigenvalue is None
    assert r.evaluations == 6 and "stable" in r.note


def test_undamped_blade_under_a_lateral_cutting_load_is_unstable_from_zero_load():
    bare = cutting_plate(damping=sb.Damping(), components="lateral")
    # from zero load: on the imaginary axis at 0, flutter at once above
    r = limits.stability_limit(bare, KEY, upper=30e3, samples=11)
    assert r.marginal_at_lower and r.status == "crossing" and r.kind == "flutter"
    assert r.limit < limits.NEAR_LOWER * 30e3 and "lower end" in r.note
    # from a small positive load: unstable already there
    r = limits.stability_limit(bare, KEY, lower=300.0, upper=30e3)
    assert r.status == "unstable at lower" and r.limit == 300.0 and r.bracket == (300.0, 300.0)
    assert r.kind == "flutter" and r.abscissa_at_lower > 0.0 and r.evaluations == 1


def test_a_margin_moves_the_threshold_to_a_decay_rate(plate):
    alpha0 = limits.closed_loop_abscissa(plate, None, KEY, 0.0)
    assert -10.0 < alpha0 < -1.0
    # asking for more decay than the blade has at zero load: unstable at lower
    r = limits.stability_limit(plate, KEY, upper=40e3, margin=-2.0 * alpha0)
    assert r.status == "unstable at lower" and r.margin == -2.0 * alpha0
    # a decay rate of 0.5 1/s is lost before the blade flutters
    plain = limits.stability_limit(plate, KEY, upper=40e3, tolerance=1e-6)
    r = limits.stability_limit(plate, KEY, upper=40e3, margin=0.5, tolerance=1e-6)
    assert r.limit < plain.limit
    assert limits.closed_loop_abscissa(plate, None, KEY, r.limit) == pytest.approx(-0.5, abs=1e-3)


def test_bad_ranges_are_refused(plate):
    with pytest.raises(ValueError, match="upper"):
        limits.stability_limit(plate, KEY)
    with pytest.raises(ValueError, match="must exceed"):
        limits.stability_limit(plate, KEY, upper=0.0)
    with pytest.raises(sb.StudyError, match="not an affine parameter"):
        limits.stability_limit(plate, "blade.width", upper=1.0)


# ----------------------------------------------------------------------------------------------
# H2 norms and energy


def test_energy_of_a_stationary_beam_with_mass_proportional_damping():
    # D = alpha M: every mode decays at alpha / 2 and, after a unit impulse, int |z_E|^2 dt = phi^T M^-1 phi / alpha
    alpha = 3.0
    blade = sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3)
    model = sb.build_model(blade, sb.Operation(tension=300.0, speed=0.0), actuators=[sb.Actuator(at=0.3)],
                           sensors=[sb.Sensor(at=0.3)], discretisation=sb.Discretisation("polynomial", 12),
                           damping=sb.Damping(rayleigh_mass=alpha))
    ds = limits.h2_curves(model, "tension", [300.0], disturbances=[0.45], performance=[0.3])
    phi = model.shape_functions(np.array([0.45]))[0]
    exact = phi @ np.linalg.solve(model.at().mass, phi) / alpha
    assert float(ds["h2_energy"].values[0, 0]) ** 2 == pytest.approx(exact, rel=1e-8)
    assert float(ds["mean_energy"].values[0, 0]) == pytest.approx(exact / 2, rel=1e-8)
    # the deflection norm agrees with sawblade.control.synthesis.h2_norm
    GP = generalized_plant(model, disturbances=[0.45], performance=[0.3])
    A, B, C, _ = matrices(GP.system)
    assert float(ds["h2_deflection"].values[0, 0]) == pytest.approx(
        h2_norm(ct.ss(A, B[:, :1], C[:1], 0.0)), rel=1e-8)


def test_h2_norms_open_and_closed_loop(controlled):
    model, result = controlled
    K = result.controller
    values = [0.0, 10e3, 25e3]                  # below the open-loop limit, at the design load, between the limits
    at, cut = [(0.4, 0.0)], [(0.4, 0.0)]
    opened = limits.h2_curves(model, KEY, values, disturbances=at, performance=cut)
    closed = limits.h2_curves(model, KEY, values, K, disturbances=at, performance=cut)
    h_open, h_closed = opened["h2_deflection"].values[:, 0], closed["h2_deflection"].values[:, 0]
    assert opened.attrs["stable"] == [1, 1, 0] and closed.attrs["stable"] == [1, 1, 1]
    assert math.isinf(h_open[2]) and math.isinf(opened["mean_energy"].values[2, 0])
    assert np.all(np.isfinite(h_closed)) and np.all(h_closed[:2] < 0.8 * h_open[:2])   # the cut moves less
    e_open, e_closed = opened["mean_energy"].values[:2, 0], closed["mean_energy"].values[:2, 0]
    assert np.all(e_closed < e_open) and np.all(e_closed > 0.5 * e_open)
    # against the controller's closed loop computed by h2_norm directly
    from sawblade.lti import lower_lft

    GP = generalized_plant(model, disturbances=at, performance=cut, **{KEY: 10e3})
    Ac, Bc, Cc, _ = matrices(lower_lft(GP, K))
    assert h_closed[1] == pytest.approx(h2_norm(ct.ss(Ac, Bc[:, :1], Cc[:1], 0.0)), rel=1e-7)


# ----------------------------------------------------------------------------------------------
# The example script and its study files


def test_cutting_limits_example_quick_single_span(tmp_path):
    r = load_example("thesis_fig5_cutting_limits").main(tmp_path, quick=True, blades=("single",))["single"]
    figure = tmp_path / "fig5_cutting_limits.png"
    assert figure.is_file() and figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    design_entry = r["controllers"]["study"]
    assert design_entry["stable_at_design"] and design_entry["abscissa_at_design"] < -1.0
    assert design_entry["stability_margin"] > 0.1
    limits_ = r["limits"]
    assert limits_["open loop"]["limit"] == pytest.approx(15.51e3, rel=1e-3)
    assert limits_["study"]["limit"] > 2.0 * limits_["open loop"]["limit"]
    assert limits_["study"]["kind"] == "flutter"
    # the limit the study's report gives (examples/wide_blade_cutting_control.toml, the same 12 x 8 model):
    # 38.13 kN/m. The script's docstring once said 37.9 kN/m, measured on the basis before transducer and
    # disturbance points became element ends; 16 x 8 to 32 x 8 terms give 37.64-37.68 kN/m (12 x 8: 1.3 % high)
    assert limits_["study"]["limit"] == pytest.approx(38.13e3, rel=1e-3)
    h2 = r["h2_against_load"]
    assert h2["study"][0] < h2["open loop"][0]
    assert 0.0 < r["energy_ratio"]["study"] < 1.0


@pytest.mark.slow
def test_three_span_control_through_the_outer_spans_hardly_moves_the_limit():
    example = load_example("thesis_fig5_cutting_limits")
    study = sb.load_study(EXAMPLES / "wide_blade_three_span_control.toml")
    spans = [(g["at"] if isinstance(g, dict) else g.at) for g in study.guides]
    assert all(not (min(spans) <= a.at[0] <= max(spans)) for a in study.actuators)   # off the cutting span
    assert all(not (min(spans) <= s.at[0] <= max(spans)) for s in study.sensors)
    result, _ = example.designs(study, "three_span", quick=True)["study"]
    assert result.stable and result.stability_margin > 0.1
    model = study.model()
    opened = limits.stability_limit(model, KEY, upper=60e3, samples=7, tolerance=1e-4)
    closed = limits.stability_limit(model, KEY, result.controller, upper=60e3, samples=7, tolerance=1e-4)
    # 44 x 7 terms: 26.94 kN/m (26.92 with 60 x 7 and 80 x 7: converged to 1e-3)
    assert opened.limit == pytest.approx(26.94e3, rel=2e-3) and 150.0 < opened.frequency_hz < 165.0
    assert closed.limit == pytest.approx(opened.limit, rel=5e-3)


def test_h2_by_column_modal_and_lyapunov_routes_agree(controlled, monkeypatch):
    """The modal gramian (default) against the Lyapunov fallback on the controlled plate's closed loop."""
    import sawblade.robust
    from sawblade.lti import lower_lft

    model, result = controlled
    GP = generalized_plant(model, disturbances=[(0.4, 0.0), (0.6, 0.0)], performance=[(0.4, 0.0)], **{KEY: 10e3})
    A, B, C, _ = matrices(lower_lft(GP, result.controller))
    blocks = [C[:1], C[1:]]
    modal = h2.h2_by_column(A, B[:, :2], blocks)
    monkeypatch.setattr(sawblade.lti.frequency, "conditioned_lu", lambda *args: None)  # as if ill conditioned
    schur, forms = scipy.linalg.schur, []
    monkeypatch.setattr(scipy.linalg, "schur", lambda *args, **kwargs: forms.append(1) or schur(*args, **kwargs))
    lyapunov = h2.h2_by_column(A, B[:, :2], blocks)
    assert modal.shape == (2, 2) and np.all(modal > 0)
    np.testing.assert_allclose(modal, lyapunov, rtol=1e-8)
    assert len(forms) == 1      # one Schur form serves both columns


@pytest.mark.parametrize("shape, most", [
    (lambda p: 0.3 * (p - 1.234567) + 0.2 * (p - 1.234567) ** 2, 8),                # smooth: superlinear
    (lambda p: math.copysign(abs(p - 1.234567) ** 0.5, p - 1.234567), 31),          # coalescence: sqrt(p - p0)
    (lambda p: -1.0 if p < 1.234567 else 1e-3 * (p - 1.234567) + 1e-12, 31),       # another mode holds the abscissa
])
def test_the_bracket_closes_on_the_crossing_whatever_the_shape(shape, most):
    """The narrowing keeps ``lo`` stable and ``hi`` unstable and stops at the relative width; a smooth excess
    takes a few evaluations where bisection takes log2(0.5 / 1.5e-9) = 29, the others at most one more (ITP)."""
    seen = []

    def excess(p):
        seen.append(p)
        return shape(p), np.array([complex(shape(p), 1.0)])

    lo, hi, lam = limits._narrow(excess, 1.0, shape(1.0), 1.5, shape(1.5), None, 1e-9)
    assert shape(lo) <= 0.0 < shape(hi) and lam[0].real == shape(hi)
    assert hi - lo <= 1e-9 * hi and lo <= 1.234567 <= hi
    assert len(seen) <= most
    assert all(1.0 < p < 1.5 for p in seen)
