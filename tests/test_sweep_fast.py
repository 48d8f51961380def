"""The speed-sweep fast path: same numbers as point-by-point solves, modes tracked."""

import numpy as np
import pytest

import sawblade as sb
from sawblade.sweep import eigenvalues_of

BEAM = sb.Blade(span=0.8, width=0.03, thickness=0.9e-3)
STRING = sb.Blade(model="string", span=0.8, width=0.03, thickness=0.9e-3)


def beam(eta=0.0, terms=40, loads=()):
    return sb.build_model(BEAM, sb.Operation(tension=300.0, eta=eta), loads,
                          discretisation=sb.Discretisation("polynomial", terms))


def count_at(model, monkeypatch):
    """Count the model's point-by-point recombinations."""
    calls = []
    original = model._at

    def spy(p):
        calls.append(p["speed"])
        return original(p)

    monkeypatch.setattr(model, "_at", spy)
    return calls


@pytest.mark.parametrize("eta, top", [(0.0, None), (1.0, 60.0)])
def test_fast_sweep_equals_pointwise_modes(eta, top, monkeypatch):
    model = beam(eta)
    c_cr = model.critical_speed()
    speeds = np.linspace(0.0, 0.99 * c_cr if top is None else top, 61)
    calls = count_at(model, monkeypatch)
    ds = model.sweep("speed", speeds, count=6, progress=False)
    assert len(calls) <= 1                    # no per-point rebuild: the fast path ran
    monkeypatch.undo()
    f = ds["frequency"].values
    assert np.all(ds["growth_rate"].values == 0.0)   # Hermitian form: exactly real frequencies
    for c, row in zip(speeds, f):
        ref = model.modes(6, speed=c).frequencies_rad_s
        assert np.allclose(row, ref, rtol=1e-12, atol=0.0), c


def test_fast_sweep_equals_generic_sweep_past_critical(monkeypatch):
    """Through and past the critical speed (general solver there), the fast path
    gives the sweep of the point-by-point route, tracking included."""
    model = beam(0.0, terms=24)
    speeds = np.linspace(0.0, 50.0, 101)
    fast = eigenvalues_of(model.sweep("speed", speeds, count=6, progress=False))
    monkeypatch.setattr(model, "speed_parts", lambda **p: None)
    slow = eigenvalues_of(model.sweep("speed", speeds, count=6, progress=False))
    scale = np.abs(slow).max()
    assert np.allclose(fast, slow, rtol=1e-12, atol=1e-12 * scale)
    assert (fast.real > 1e-9 * scale).any()       # it did diverge past critical


def test_speed_parts_recombine_the_terms():
    model = beam(0.3, terms=12, loads=(sb.Load("spring", 2e3, at=0.3), sb.Load("mass", 0.05, at=0.5)))
    k_a, k_b, g_1 = model.speed_parts()
    for c in (0.0, 7.0, 21.0):
        system = model.at(speed=c)
        scale = np.abs(system.stiffness).max()
        assert np.allclose(k_a + c**2 * k_b, system.stiffness, rtol=0.0, atol=1e-14 * scale)
        assert np.array_equal(c * g_1, system.gyroscopic)


def test_damped_speed_sweep_takes_the_general_route(monkeypatch):
    model = beam(0.0, terms=16, loads=(sb.Load("damper", 5.0, at=0.3),))
    speeds = np.linspace(0.0, 30.0, 7)
    calls = count_at(model, monkeypatch)
    ds = model.sweep("speed", speeds, count=3, progress=False)
    assert len(calls) >= speeds.size
    monkeypatch.undo()
    for c, row in zip(speeds, eigenvalues_of(ds)):
        assert np.allclose(row, model.modes(3, speed=c).eigenvalues, rtol=1e-12)


def test_fast_sweep_tracks_modes_through_a_crossing():
    """A very stiff spring splits a string into a left span (0.35 m, with an
    added stationary mass) and a right span (0.45 m). The left fundamental is
    the lower at rest, the higher near the critical speed: the two curves
    cross, and each tracked column must stay on its own span."""
    rho_a = STRING.mass_per_length
    split = 0.35
    loads = (sb.Load("spring", 1e9, at=split), sb.Load("mass", rho_a, region=(0.0, split)))
    model = sb.build_model(STRING, sb.Operation(tension=300.0, eta=0.0), loads, discretisation=sb.Discretisation(terms=30))
    speeds = np.linspace(0.0, 0.95 * model.critical_speed(), 96)
    f = model.sweep("speed", speeds, count=2, progress=False)["frequency"].values

    def span(blade, loads):
        return sb.build_model(blade, sb.Operation(tension=300.0, eta=0.0), loads,
                              discretisation=sb.Discretisation(terms=20))

    left = span(sb.Blade(model="string", span=split, width=0.03, thickness=0.9e-3),
                (sb.Load("mass", rho_a, region=(0.0, split)),))
    right = span(sb.Blade(model="string", span=0.8 - split, width=0.03, thickness=0.9e-3), ())
    f_left = np.array([left.modes(1, speed=c).frequencies_rad_s[0] for c in speeds])
    f_right = np.array([right.modes(1, speed=c).frequencies_rad_s[0] for c in speeds])
    assert f_left[0] < f_right[0] and f_left[-1] > f_right[-1]        # they cross
    assert np.allclose(f[:, 0], f_left, rtol=1e-4)
    assert np.allclose(f[:, 1], f_right, rtol=1e-4)
    # and each column is continuous: steps small against the gap at the ends
    gap = min(abs(f[0, 1] - f[0, 0]), abs(f[-1, 1] - f[-1, 0]))
    assert np.abs(np.diff(np.diff(f, axis=0), axis=0)).max() < 0.05 * gap


def test_reduced_basis_from_sample_speeds_reproduces_the_full_sweep():
    """Eigenvectors at three sample speeds (real and imaginary parts) span the
    low modes over the whole speed range (MODEL.md section 1); stationary modes
    alone do far worse."""
    import sawblade as sb
    from sawblade.plate import PlateSystem

    blade = sb.Blade(model="plate", span=1.0, width=0.25, thickness=1.5e-3)
    m = PlateSystem(blade, sb.Operation(tension=40e3, eta=0.0), discretisation=sb.Discretisation(terms=(16, 6)),
                    stress=sb.Stress(tensioning=2e4))
    speeds = np.linspace(0.0, 60.0, 13)
    full = m.sweep("speed", speeds, 6)["frequency"].values
    reduced = m.reduced([0.0, 30.0, 60.0], 12)
    assert reduced.size < m.size
    fast = reduced.sweep("speed", speeds, 6)["frequency"].values
    assert np.abs(fast / full - 1).max() < 1e-8
    parallel = reduced.sweep("speed", speeds, 6, workers=2)["frequency"].values
    assert np.array_equal(parallel, fast)
    modal = m.modal(reduced.size).sweep("speed", speeds, 6)["frequency"].values
    assert np.abs(modal / full - 1).max() > 100 * np.abs(fast / full - 1).max()


def test_adaptive_reduced_sweep_of_a_circulatory_plate():
    """A cutting-load sweep (non-symmetric, general eigensolver) on the adaptive
    reduced basis agrees with full solves at every point checked."""
    import sawblade as sb
    from sawblade.plate import PlateSystem
    from sawblade.sweep import sweep_reduced

    blade = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
    load = sb.Load("follower", 0.0, region=(0.2, 0.6), edge="cutting", components="lateral")
    m = PlateSystem(blade, sb.Operation(tension=37.5e3, speed=40.0, eta=1.0), (load,),
                    discretisation=sb.Discretisation(terms=(14, 6)))
    values = np.linspace(0.0, 3e4, 16)
    ds = sweep_reduced(m, "load.0.value", values, 4, tolerance=1e-9)
    assert ds.attrs["reduced_size"] < m.size and ds.attrs["reduction_error"] < 1e-9
    lam = ds["growth_rate"].values + 1j * ds["frequency"].values
    for i in (1, 6, 11, 15):
        full = m.modes(10, **{"load.0.value": values[i]}).eigenvalues
        assert max(np.min(np.abs(full - z)) / abs(z) for z in lam[i]) < 1e-8


def test_gil_free_lapack_call_equals_scipy_eigh():
    import scipy.linalg

    from sawblade.sweep import _UnlockedTopEigenpairs

    if not _UnlockedTopEigenpairs.available():
        pytest.skip("scipy's Cython LAPACK API is not reachable here")
    rng = np.random.default_rng(3)
    X = rng.standard_normal((30, 30)) + 1j * rng.standard_normal((30, 30))
    H = X + X.conj().T
    solver = _UnlockedTopEigenpairs(30, 5)
    w, v = solver(np.asfortranarray(H))
    w_ref, v_ref = scipy.linalg.eigh(H, subset_by_index=[25, 29], driver="evr")
    assert np.allclose(w, w_ref, rtol=1e-13)
    assert np.allclose(np.abs(v.conj().T @ v_ref), np.eye(5), atol=1e-10)


def test_reduced_sweep_checks_on_its_samples_read_their_eigenvalues(monkeypatch):
    """Five values: the first round's two checks miss and become samples, so every check of the second round
    falls on a sample; those read the sample's eigenvalues (no solve of their own), and the basis, the sweep and
    the measured error are those of eigenvalue-only solves there, to rounding."""
    import sawblade as sb
    from sawblade import model as model_module
    from sawblade.plate import PlateSystem
    from sawblade.sweep import sweep_reduced

    blade = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
    load = sb.Load("follower", 0.0, region=(0.2, 0.6), edge="cutting", components="lateral")
    m = PlateSystem(blade, sb.Operation(tension=37.5e3, speed=40.0, eta=1.0), (load,),
                    discretisation=sb.Discretisation(terms=(14, 6)))
    values = np.linspace(0.0, 3e4, 5)
    calls = []
    original = model_module.ParametricSystem.modes

    def counted(self, count=None, method="auto", with_vectors=True, **overrides):
        calls.append((float(overrides["load.0.value"]), with_vectors))
        return original(self, count, method, with_vectors, **overrides)

    monkeypatch.setattr(model_module.ParametricSystem, "modes", counted)
    ds = sweep_reduced(m, "load.0.value", values, 4, tolerance=1e-12)
    eigenvalue_only = [v for v, vectors in calls if not vectors]
    assert len(eigenvalue_only) == len(set(eigenvalue_only)) and set(eigenvalue_only) <= {values[1], values[3]}
    assert sorted(v for v, vectors in calls if vectors) == sorted(set(values))   # every value a sample, once
    # the second round's checks are at samples: their error is rounding only
    assert ds.attrs["reduction_error"] < 1e-11
    monkeypatch.setattr(model_module.ParametricSystem, "modes", original)
    for i in range(values.size):
        full = m.modes(10, with_vectors=False, **{"load.0.value": values[i]}).eigenvalues
        lam = ds["growth_rate"].values[i] + 1j * ds["frequency"].values[i]
        assert max(np.min(np.abs(full - z)) / abs(z) for z in lam) < 1e-11
