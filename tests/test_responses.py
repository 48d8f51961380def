"""Closed-loop responses (sawblade.responses): sinusoids, white noise, control effort, noise, singular values."""

import copy
import math
import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest
import scipy.integrate
import scipy.optimize

import sawblade as sb
from sawblade.closedloop import responses as R
from sawblade.studies import design
from sawblade.lti import h2_norm
from sawblade.control import rate_feedback
from sawblade.plant import plant
from sawblade.plate import PlateSystem
from sawblade.studies import run_study

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
RIG = EXAMPLES / "narrow_rig_control.toml"


def rig_study(controller=None, analysis=None):
    """The narrow-rig control study, with its controller or analysis tables replaced."""
    base = sb.load_study(RIG)
    data = copy.deepcopy(base.data)
    if controller is not None:
        data["controller"] = dict(controller)
    if analysis is not None:
        data["analysis"] = dict(analysis)
    return sb.parse_study(data, source=str(RIG))


def quiet_design(study):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return design(study)


@pytest.fixture(scope="module")
def rig():
    """Loop-shaping design of the example (u = -K y) and its loop maps."""
    study = rig_study()
    result = quiet_design(study)
    model = study.model()
    return {"study": study, "model": model, "design": result,
            "maps": R.loop_maps(model, result.controller, [d.at for d in study.disturbances])}


@pytest.fixture(scope="module")
def rate_rig():
    """The chapter-5 classical design: rate feedback, g = 2e-4 A/(V/s), roll-off at 5000 rad/s."""
    study = rig_study({"kind": "rate", "gain": 2e-4, "rolloff": 5000.0})
    result = quiet_design(study)
    return {"design": result, "maps": R.loop_maps(study.model(), result.controller, [0.45])}


def transfer(sys, omega, inputs, outputs):
    """``C (j omega - A)^-1 B + D`` straight from the matrices, shape (len(omega), outputs, inputs)."""
    A, B, C, D = sb.lti.matrices(sys)
    B, D = B[:, inputs], D[:, inputs]
    C, D = C[outputs], D[outputs]
    n = A.shape[0]
    return np.array([C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D for w in np.atleast_1d(omega)])


def channel(sys, i, j):
    A, B, C, D = sb.lti.matrices(sys)
    return ct.ss(A, B[:, [i]], C[[j]], D[[j]][:, [i]])


# ----------------------------------------------------------------------------------------------
# The loop maps


def test_loop_maps_close_the_design_loop(rig):
    maps, result = rig["maps"], rig["design"]
    poles = np.sort_complex(np.linalg.eigvals(sb.lti.matrices(maps["closed"])[0]))
    assert np.allclose(poles, np.sort_complex(result.closed_loop_poles), rtol=1e-8, atol=1e-8)
    assert maps["command_units"] == ["A"]
    k_i = 4 * 3e-6 * 1.0 / 3e-3 ** 2                        # 4 k_m i0 / g0^2 [N/A]
    assert maps["current_gains"][0] == pytest.approx(k_i)
    # u = -K y with y = P u + noise: noise -> u is -K (I + P K)^-1
    w = np.array([50.0, 300.0, 3000.0])
    P = transfer(result.plant, w, [0], [0])[:, 0, 0]
    K = transfer(result.controller, w, [0], [0])[:, 0, 0]
    T = R.frequency_response(maps["closed"], w, maps["noises"], maps["commands"])[:, 0, 0]
    assert np.allclose(T, -K / (1 + P * K), rtol=1e-8)
    # the current driver (2 kHz): force / command = k_i w_c / (s + w_c), open loop and closed
    F = R.frequency_response(maps["closed"], w, maps["disturbances"], maps["forces"])[:, 0, 0]
    U = R.frequency_response(maps["closed"], w, maps["disturbances"], maps["commands"])[:, 0, 0]
    assert np.allclose(F / U, k_i * 12566.0 / (1j * w + 12566.0), rtol=1e-8)
    assert np.allclose(R.frequency_response(maps["open"], w, maps["disturbances"], maps["commands"]), 0.0)


# ----------------------------------------------------------------------------------------------
# Sinusoidal disturbances


def test_sinusoid_settles_to_the_frequency_response(rig):
    maps = rig["maps"]
    first = R.resonances(maps["open"], 1)[0]
    assert first == pytest.approx(81.977, rel=1e-4)          # the first natural frequency at 40 m/s [rad/s]
    for system in (maps["open"], maps["closed"]):
        for w in (first, 2.7 * first):
            s = R.sinusoid_response(system, w, input=0)
            G = np.abs(transfer(system, w, [0], list(range(system.noutputs)))[0, :, 0])
            assert np.allclose(s["amplitude"], G, rtol=1e-10)
            moving = G > 1e-12
            assert np.allclose(s["fitted_amplitude"][moving], G[moving], rtol=1e-3)
            assert np.all(s["settling_time"][moving] < s["time"][-1])
    # at the first resonance the loop settles several times faster than the lightly damped blade
    t = R.time_grid(maps["open"], first, 1e-4)
    so, sc = (R.sinusoid_response(s, first, 0, t=t) for s in (maps["open"], maps["closed"]))
    assert sc["settling_time"][0] < 0.3 * so["settling_time"][0]


def test_loop_shaping_lowers_the_first_resonant_peak(rig):
    maps = rig["maps"]
    omega = R.frequency_grid(maps["open"], maps["closed"])
    found = R.resonances(maps["open"], 6)
    Ho = R.frequency_response(maps["open"], omega, [0], [0])[:, 0, 0]
    Hc = R.frequency_response(maps["closed"], omega, [0], [0])[:, 0, 0]
    peaks = R.peak_reduction(omega, Ho, Hc, found)
    assert peaks["reduction_db"][0] > 10.0                    # 13.6 dB at 13.05 Hz
    assert peaks["reduction_db"][0] == pytest.approx(20 * np.log10(peaks["open_peak"][0] / peaks["closed_peak"][0]))
    # the open-loop peak sits on the resonance, and is the gain there
    assert peaks["open_peak_frequency"][0] == pytest.approx(found[0], rel=1e-3)
    assert peaks["open_peak"][0] == pytest.approx(abs(transfer(maps["open"], found[0], [0], [0])[0, 0, 0]),
                                                  rel=1e-3)


def test_resonant_peaks_are_each_resonances_own_polished_on_the_response():
    # three modes at 8, 20 and 30 rad/s, the last seen ten times more strongly; two reported. The second
    # resonance's band ends midway to the third (cut at two, it reached 31.6 rad/s and took in the third's
    # peak), and every peak is polished on the response, not read off a coarse grid
    def response(modes, zeta=0.01):
        def gain(w):
            s = 1j * np.asarray(w, dtype=float)
            return sum(r / (s ** 2 + 2 * zeta * wk * s + wk ** 2) for wk, r in modes)
        return gain

    gain = response(((8.0, 1.0), (20.0, 1.0), (30.0, 10.0)))
    omega = np.geomspace(1.0, 100.0, 41)       # 20 points per decade: far coarser than the resonances
    peaks = R.peak_reduction(omega, np.abs(gain(omega)), np.abs(gain(omega)) / 2, np.array([8.0, 20.0, 30.0]), 2,
                             (gain, lambda w: gain(w) / 2))
    assert peaks["frequency"].tolist() == [8.0, 20.0]
    for k, (lo, hi) in enumerate([(8.0 / math.sqrt(2.5), math.sqrt(160.0)), (math.sqrt(160.0), math.sqrt(600.0))]):
        fine = np.linspace(lo, hi, 20001)
        j = int(np.argmax(np.abs(gain(fine))))
        assert 0 < j < fine.size - 1
        reference = -scipy.optimize.minimize_scalar(lambda x: -abs(gain(x)), bounds=(fine[j - 1], fine[j + 1]),
                                                    method="bounded", options={"xatol": 1e-13}).fun
        assert peaks["open_peak"][k] == pytest.approx(reference, rel=1e-9)
        assert peaks["closed_peak"][k] == pytest.approx(reference / 2, rel=1e-9)
        assert peaks["reduction_db"][k] == pytest.approx(20 * math.log10(2.0), rel=1e-9)
    # a mode the response barely sees between two strong ones (an antiresonance in its band): no peak of its own
    gain = response(((20.0, 1.0), (21.0, 1e-3), (22.0, 1.0)))
    weak = R.peak_reduction(omega, np.abs(gain(omega)), np.abs(gain(omega)), np.array([20.0, 21.0, 22.0]), None,
                            (gain, gain))
    assert np.isnan(weak["open_peak"][1]) and np.isnan(weak["reduction_db"][1])
    assert np.isfinite(weak["open_peak"][[0, 2]]).all()


# ----------------------------------------------------------------------------------------------
# White disturbances


def oscillator(w0=50.0, zeta=0.05):
    """x'' + 2 zeta w0 x' + w0^2 x = f, output x."""
    return ct.ss([[0.0, 1.0], [-w0 ** 2, -2 * zeta * w0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])


def test_stationary_statistics_of_an_oscillator_match_closed_forms():
    w0, zeta, W = 50.0, 0.05, 3.0
    stats = R.stationary_statistics(oscillator(w0, zeta), W)
    R0 = W / (4 * zeta * w0 ** 3)                             # variance of x
    assert stats["predicted_rms"][0] == pytest.approx(math.sqrt(R0), rel=1e-10)
    assert stats["rice_frequency"][0] == pytest.approx(w0, rel=1e-10)   # E[x'^2] / E[x^2] = w0^2
    wd, s = w0 * math.sqrt(1 - zeta ** 2), zeta * w0

    tau = np.linspace(0.0, 40.0 / s, 400001)                 # 800 points per period, e^-80 left at the end
    R_tau = R0 * np.exp(-s * tau) * (np.cos(wd * tau) + s / wd * np.sin(wd * tau))
    integral = scipy.integrate.simpson(R_tau ** 2, x=tau)
    assert stats["correlation_time"][0] == pytest.approx(2 * integral / R0 ** 2, rel=1e-8)
    assert stats["correlation_time"][0] == pytest.approx(1 / (2 * s), rel=0.02)   # light damping: 1 / (2 zeta w0)


def test_rms_scatter_over_seeds_matches_the_derived_tolerance():
    sys, W = oscillator(), 2.0
    runs = [R.random_response(sys, W, seed=seed, correlation_times=100) for seed in range(40)]
    rms = np.array([r["rms"][0] for r in runs])
    predicted, rel = runs[0]["predicted_rms"][0], runs[0]["relative_std"][0]
    assert rel == pytest.approx(math.sqrt(1 / (2 * 100)), rel=1e-6)       # sqrt(tau_c / 2T) with T = 100 tau_c
    assert np.mean(rms) == pytest.approx(predicted, abs=4 * rel * predicted / math.sqrt(40))
    # the sample standard deviation of 40 values is within ~35 % of the true one (3 sigma of a chi law)
    assert np.std(rms, ddof=1) / predicted == pytest.approx(rel, rel=0.35)


def test_random_rms_matches_the_h2_prediction(rig):
    maps, W = rig["maps"], 1.0
    for system in (maps["open"], maps["closed"]):
        r = R.random_response(system, W, inputs=maps["disturbances"], seed=3)
        assert r["relative_std"][0] < 0.06                                 # >= 140 correlation times
        for j in (int(maps["deflections"][0]), int(maps["commands"][0])):
            norm = h2_norm(channel(system, 0, j))
            assert r["predicted_rms"][j] == pytest.approx(math.sqrt(W) * norm, rel=1e-6)
            if norm > 0:
                assert abs(r["rms"][j] / (math.sqrt(W) * norm) - 1) < 4 * r["relative_std"][j]
    again = R.random_response(maps["closed"], W, inputs=maps["disturbances"], seed=3)
    other = R.random_response(maps["closed"], W, inputs=maps["disturbances"], seed=4)
    assert np.array_equal(again["outputs"], r["outputs"])
    assert not np.allclose(other["outputs"], r["outputs"])


def _realisation_records(system, **options):
    """The record of ``system`` at seed 3 (disturbance 0 white, unit intensity) and its conditioned realisation."""
    stats = R.stationary_statistics(system, 1.0, [0])
    return R.random_response(system, 1.0, [0], seed=3, statistics=stats, **options), stats


def _record_change(a, b):
    """Largest change of each output over the record, relative to its predicted RMS."""
    return np.max(np.abs(a["outputs"] - b["outputs"]), axis=0) / a["predicted_rms"]


def test_random_record_does_not_depend_on_the_state_coordinates(rig):
    """The same loop in other state coordinates gives the same record.

    Two records of equivalent realisations differ only by their residuals, by
    their burn-in's starts (each a Gaussian of relative standard deviation
    ``sqrt(share)``; their difference is at most twice that, and its largest
    value over ``N`` samples at most ``sqrt(2 ln(2 N / 1e-6)) < 7`` standard
    deviations but with probability 1e-6) and by rounding: the recomputed
    realisation's poles move by about ``u ||A||`` (``u`` the unit roundoff),
    a relative change of about ``u ||A|| T`` over the record; 100 times that.
    """
    base = rig["maps"]["closed"]
    ref, stats = _realisation_records(base)
    A, B, C = stats["A"], stats["B"], stats["C"]
    D = np.zeros((C.shape[0], B.shape[1]))
    n = A.shape[0]
    rng = np.random.default_rng(11)
    orthogonal = np.linalg.qr(rng.standard_normal((n, n)))[0]
    flip = np.diag(np.where(rng.random(n) < 0.5, -1.0, 1.0))
    permutation = np.eye(n)[rng.permutation(n)]
    balanced = _realisation_records(ct.ss(A, B, C, D))[0]
    rounding = 100 * np.finfo(float).eps * np.linalg.norm(A, 2) * ref["duration"]
    assert rounding < 1e-7
    for T in (orthogonal, flip, permutation):
        other = _realisation_records(ct.ss(T.T @ A @ T, T.T @ B, C @ T, D))[0]
        assert other["subintervals"] == balanced["subintervals"] and other["burn_in"] == balanced["burn_in"]
        shares = np.maximum(other["residual_share"], balanced["residual_share"])
        starts = np.maximum(other["start_share"], balanced["start_share"])
        bound = 2 * 7 * (np.sqrt(shares) + np.sqrt(starts)) + rounding
        assert np.all(bound < 1e-6)                                   # the records agree to 1e-6 or better
        assert np.all(_record_change(balanced, other) <= bound)
    # the system as built (badly scaled, ||A|| ~ 1e10) reaches the same conditioned realisation
    assert np.all(_record_change(balanced, ref) <= 1e-6)


def test_random_record_is_continuous_in_the_system(rig):
    """Relative changes of the entries of A change the record in proportion: no jump.

    A relative 1e-12 moves the record by about the rounding of a recomputed
    realisation (~1e-8, as between the coordinates above); 1e-10 and 1e-9,
    well above that floor, move it linearly (ten times as much for ten times
    the change). The old factorisation (rank cut-off, eigenvector signs)
    could jump by 3-25 % under rounding-level changes.
    """
    _, stats = _realisation_records(rig["maps"]["closed"])
    A, B, C = stats["A"], stats["B"], stats["C"]
    D = np.zeros((C.shape[0], B.shape[1]))
    E = np.random.default_rng(5).standard_normal(A.shape)
    ref = _realisation_records(ct.ss(A, B, C, D))[0]

    def change(relative):
        return np.max(_record_change(ref, _realisation_records(ct.ss(A * (1 + relative * E), B, C, D))[0]))

    assert change(1e-12) <= 1e-7
    d1, d2 = change(1e-10), change(1e-9)
    assert 8 < d2 / d1 < 12.5                                     # linear in the change


@pytest.mark.parametrize("most", [1, 256])
def test_sampled_noise_has_the_exact_step_covariance(most):
    """``G xi + S zeta`` has the covariance ``Q_d = X - Phi X Phi^T`` of the exact discretisation.

    A coarse step (w0 h = 25, four periods): with one sub-interval the residual
    ``S`` carries a fifth of ``Q_d``; with up to 256 its share falls below the
    tolerance. Both are exact: ``G G^T + S S^T = Q_d`` up to the floor
    ``1e-12 ||Q_d||`` under each of the residual's two eigenvalues (and the
    rounding of ``Q_d``, ~1e-14), and the sample covariance of 200000 draws is
    within 5 standard errors ``sqrt((Q_ii Q_jj + Q_ij^2) / N)`` of ``Q_d`` in
    every entry.
    """
    import scipy.linalg

    from sawblade.lti.noise import SampledNoise

    w0, zeta, W, h = 50.0, 0.05, 3.0, 0.5
    A, B, C, _ = (np.asarray(M, dtype=float) for M in ct.ssdata(oscillator(w0, zeta)))
    X = scipy.linalg.solve_continuous_lyapunov(A, -W * B @ B.T)
    assert X[0, 0] == pytest.approx(W / (4 * zeta * w0 ** 3), rel=1e-12)
    noise = SampledNoise(A, B * math.sqrt(W), h, C, X, tolerance=1e-12, max_subintervals=most)
    Phi = scipy.linalg.expm(A * h)
    Q = X - Phi @ X @ Phi.T
    size = np.linalg.norm(Q)
    assert np.linalg.norm(noise.Phi - Phi) <= 1e-13 * np.linalg.norm(Phi)
    assert np.linalg.norm(noise.Q - Q) <= 1e-13 * size
    assert np.linalg.norm(noise.G @ noise.G.T + noise.S @ noise.S - Q) <= (2 * 1e-12 + 1e-13) * size
    if most == 1:
        assert noise.subintervals == 1 and np.linalg.norm(noise.S @ noise.S) > 0.1 * size
        assert noise.residual_share[0] > 0.01
    else:
        assert noise.subintervals > 1 and noise.residual_share[0] <= 1e-12
    rng = np.random.default_rng(2)
    N = 200000
    eta = noise.increments(rng.standard_normal((N, noise.inputs)), rng.standard_normal((N, 2)))
    sample = eta.T @ eta / N
    stderr = np.sqrt((np.outer(np.diag(Q), np.diag(Q)) + Q ** 2) / N)
    assert np.all(np.abs(sample - Q) <= 5 * stderr)


def test_stein_equations_in_the_schur_form_of_a_equal_their_own():
    """``X = Phi X Phi^T + M`` for ``Phi = e^{A h}`` solved in a real Schur form of ``A`` (complex pairs and real
    poles: 2 x 2 and 1 x 1 blocks) equals the solve on the Cayley transform's own Schur form to rounding and
    satisfies the equation; a ``Phi`` that is not a function of ``A`` is decomposed on its own instead."""
    import scipy.linalg

    from sawblade.lti.noise import _Stein

    rng = np.random.default_rng(4)
    n = 40
    A = rng.standard_normal((n, n)) - 7.0 * np.eye(n)
    T, U = scipy.linalg.schur(A, output="real")
    assert np.count_nonzero(np.diag(T, -1)) >= 4 and np.sum(np.diag(T, -1) == 0.0) >= 4
    Phi = scipy.linalg.expm(0.05 * A)
    M = rng.standard_normal((n, n))
    M = M @ M.T
    shared, own = _Stein(Phi, (T, U)), _Stein(Phi)
    assert shared.lyapunov.schur[1] is U and own.lyapunov.schur[1] is not U
    X = shared.solve(M)
    np.testing.assert_allclose(X, own.solve(M), rtol=0, atol=1e-12 * np.abs(X).max())
    assert np.linalg.norm(Phi @ X @ Phi.T + M - X) <= 1e-12 * np.linalg.norm(X)
    other = scipy.linalg.expm(0.05 * (A + rng.standard_normal((n, n))))
    assert _Stein(other, (T, U)).lyapunov.schur[1] is not U


@pytest.mark.parametrize("loop", ["open", "closed"])
def test_modal_route_of_the_sampled_noise_equals_the_dense_one(rig, loop):
    """On the conditioned (modal) realisation of a loop, the modal route of :class:`SampledNoise` (its
    eigendecomposition, closed forms) gives the dense route's ``Phi`` and ``Q_d`` to rounding, its projections
    ``G``, sub-intervals, burn-in and record (the same draws) to 1e-6 (the dense route's exponential of
    ``[[A d, B phi(0)^T d], [0, D^T]]`` loses ~1e-8 of ``G`` to the large entries of ``e^D``; the modal
    kernels are exact to rounding, checked below); ``G G^T + S S^T = Q_d`` on both up to the floor. A defective
    ``A`` asked for the modal route takes the dense one."""
    from sawblade.lti.noise import SampledNoise, stationary_start

    system = rig["maps"][loop]
    stats = R.stationary_statistics(system, 1.0, rig["maps"]["disturbances"], modal=False)   # with its Schur form
    assert stats["modal"] and stats["schur"] is not None
    A, B, C, X = stats["A"], stats["B"], stats["C"], stats["X"]
    h = 2 * math.pi / (20 * float(np.max(stats["rice_frequency"])))
    dense = SampledNoise(A, B, h, C, X, schur=stats["schur"])
    modal = SampledNoise(A, B, h, C, X, modal=True)
    assert modal.modal and not dense.modal
    change = 1e-6
    for name, tolerance in (("Phi", 1e-11), ("Q", 1e-11), ("G", change)):
        a, b = getattr(modal, name), getattr(dense, name)
        assert np.linalg.norm(a - b) <= tolerance * np.linalg.norm(b), name
    assert modal.subintervals == dense.subintervals
    for noise in (modal, dense):
        assert np.linalg.norm(noise.G @ noise.G.T + noise.S @ noise.S - noise.Q) <= 1e-10 * np.linalg.norm(noise.Q)
    steps = 3000
    starts = [stationary_start(dense.Phi, X, C, steps, 1e-16),
              stationary_start(modal.Phi, X, C, steps, 1e-16, power=modal.power)]
    assert starts[0][0] == starts[1][0]
    x0 = np.random.default_rng(0).standard_normal(A.shape[0])
    y = [noise.outputs(C, x0, steps, np.random.default_rng(1), np.random.default_rng(2)) for noise in (dense, modal)]
    assert np.max(np.abs(y[1] - y[0])) <= change * np.max(np.abs(y[0]))
    np.testing.assert_allclose(modal.power(C, 700), dense.power(C, 700), rtol=0,
                               atol=change * np.max(np.abs(dense.power(C, 700))))
    jordan = -6.0 * np.eye(8) + np.eye(8, k=1)
    assert not SampledNoise(jordan, B[:8], h, C[:, :8], np.eye(8), modal=True).modal


@pytest.mark.parametrize("loop", ["open", "closed"])
def test_modal_route_of_the_stationary_statistics_equals_the_dense_one(rig, loop):
    """On a loop's real modal realisation, the closed forms in its eigen-coordinates (no Schur form) give the
    dense route's covariance, RMS, correlation times and Rice frequencies to rounding (measured: at most 3e-13
    relative on the three-span study's loops of 592 and 628 states, 1e-13 here; checked to 1e-10), and a record
    from either's statistics is the same to 1e-9 of each output's RMS (measured 4e-12). A defective ``A`` takes
    the dense route."""
    maps = rig["maps"]
    system, d = maps[loop], maps["disturbances"]
    modal, dense = (R.stationary_statistics(system, 2.0, d, modal=route) for route in (True, False))
    assert modal["schur"] is None and dense["schur"] is not None      # the routes taken
    for key in ("predicted_rms", "correlation_time", "rice_frequency"):
        assert modal[key][0] > 0 and np.all(np.isfinite(modal[key]))     # (the open loop has no command)
        np.testing.assert_allclose(modal[key], dense[key], rtol=1e-10, atol=0, err_msg=key)
    assert np.linalg.norm(modal["X"] - dense["X"]) <= 1e-10 * np.linalg.norm(dense["X"])
    records = [R.random_response(system, 2.0, d, seed=3, statistics=stats) for stats in (modal, dense)]
    moving = modal["predicted_rms"] > 0
    assert np.all(_record_change(*records)[moving] <= 1e-9)      # both modal noise: X's rounding only (4e-12)
    jordan = ct.ss(-6.0 * np.eye(6) + np.eye(6, k=1), np.ones((6, 1)), np.ones((1, 6)), 0.0)
    found = R.stationary_statistics(jordan, 1.0)
    assert found["schur"] is not None
    assert found["predicted_rms"][0] == pytest.approx(h2_norm(jordan), rel=1e-10)


def test_legendre_kernels_equal_their_integrals():
    """The closed-form kernels ``int_0^1 e^{z (1 - u)} phi_j(u) du`` equal a 400-point Gauss-Legendre quadrature
    (exact for these to rounding) from ``|z|`` 1e-9 to 200, lightly damped and real, and ``(e^z - 1) / z`` for
    ``j = 0``; a ``z`` off the left half-plane is refused."""
    from numpy.polynomial.legendre import leggauss, legval

    from sawblade.lti.noise import legendre_kernels

    p = 11
    x, w = leggauss(400)
    u, w = 0.5 * (x + 1), 0.5 * w
    phi = np.array([math.sqrt(2 * j + 1) * legval(x, np.eye(p + 1)[j]) for j in range(p + 1)])
    z = np.array([-1e-9 + 1e-6j, -1e-3 + 1.0j, -0.01 + 0.5j, -1.0 + 40.0j, -30.0 + 0.1j, -30.0, -1e-3, -200.0 + 5.0j])
    reference = (np.exp(z[:, None] * (1 - u[None, :])) * w[None, :]) @ phi.T
    kernels = legendre_kernels(z, p)
    assert np.all(np.abs(kernels - reference) <= 1e-11 * np.abs(reference).max(axis=1)[:, None])
    np.testing.assert_allclose(kernels[:, 0], np.expm1(z) / z, rtol=1e-13)
    with pytest.raises(ValueError):
        legendre_kernels(np.array([0.5 + 1.0j]), p)


@pytest.mark.parametrize("block, chunk", [(32, 2 ** 21), (7, 400), (1, 2 ** 21)])
def test_sampled_outputs_equal_the_step_by_step_recursion(block, chunk):
    """The blocked outputs equal ``C x_k`` of ``x_{k+1} = Phi x_k + G xi_k + S zeta_k`` stepped one by one with
    the same normals (drawn by rows, so the chunks do not change them), to rounding; with a remainder after the
    last block and several chunks."""
    import scipy.linalg

    from sawblade.lti.noise import SampledNoise

    rng = np.random.default_rng(7)
    n, steps = 6, 203
    A = 10.0 * rng.standard_normal((n, n)) - 40.0 * np.eye(n)     # rho h ~ 20: a residual with one sub-interval
    B, C = rng.standard_normal((n, 2)), rng.standard_normal((3, n))
    X = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    noise = SampledNoise(A, B, 0.4, C, X, tolerance=1e-12, max_subintervals=1)
    assert np.linalg.matrix_rank(noise.S) >= 2 and np.max(noise.residual_share) > 1e-6
    x0 = rng.standard_normal(n)
    y = noise.outputs(C, x0, steps, np.random.default_rng(1), np.random.default_rng(2), chunk=chunk, block=block)
    xi = np.random.default_rng(1).standard_normal((steps, noise.inputs))
    eta = noise.increments(xi, np.random.default_rng(2).standard_normal((steps, n)))
    x, reference = x0.copy(), [C @ x0]
    for k in range(steps):
        x = noise.Phi @ x + eta[k]
        reference.append(C @ x)
    reference = np.array(reference)
    assert y.shape == (steps + 1, 3)
    assert np.max(np.abs(y - reference)) <= 1e-12 * np.max(np.abs(reference))


# ----------------------------------------------------------------------------------------------
# Control effort and noise


def test_control_effort_of_the_loop_shaping_design(rig):
    a = R.closed_loop_analysis(rig["model"], rig["design"].controller, [0.45], intensity=1.0)
    maps = a["maps"]
    f0 = a["sinusoid"]["frequency"]
    rows = {(case.split()[0], quantity): (peak, rms) for case, _, quantity, _, peak, rms in a["effort"]}
    assert set(rows) == {(c, q) for c in ("impulse", "sinusoid", "random")
                         for q in ("command u", "control force k_i i", "coil current")}
    U = abs(transfer(maps["closed"], f0, [0], [int(maps["commands"][0])])[0, 0, 0])
    assert rows["sinusoid", "command u"][1] == pytest.approx(U / math.sqrt(2), rel=1e-10)
    assert rows["sinusoid", "command u"][0] == pytest.approx(U, rel=1e-10)  # the steady-state amplitude
    k_i = maps["current_gains"][0]
    for case in ("impulse", "sinusoid", "random"):
        assert rows[case, "coil current"][1] == pytest.approx(rows[case, "control force k_i i"][1] / k_i)
    random = a["random"]["closed"]
    c = int(maps["commands"][0])
    assert abs(random["rms"][c] / random["predicted_rms"][c] - 1) < 4 * random["relative_std"][c]
    assert rows["impulse", "command u"][0] > 1.0                              # a 1 N s kick needs amperes
    assert a["noise"]["rms_command"][0] == pytest.approx(math.sqrt(5e-11) * a["noise"]["h2_command"][0, 0])


def test_sinusoid_effort_is_the_steady_state_off_resonance(rig):
    # at three times the first natural frequency the record from rest is dominated by the free vibration of
    # the first mode (its peak was 37 times the steady amplitude, shown under "sinusoid: steady state")
    model, K = rig["model"], rig["design"].controller
    f0 = 3 * R.resonances(rig["maps"]["open"], 1)[0]
    a = R.closed_loop_analysis(model, K, [0.45], frequency=f0)
    maps = a["maps"]
    rows = {(case.split()[0], quantity): (peak, rms) for case, _, quantity, _, peak, rms in a["effort"]}
    U = abs(transfer(maps["closed"], f0, [0], [int(maps["commands"][0])])[0, 0, 0])
    F = abs(transfer(maps["closed"], f0, [0], [int(maps["forces"][0])])[0, 0, 0])
    assert rows["sinusoid", "command u"] == pytest.approx((U, U / math.sqrt(2)), rel=1e-10)
    assert rows["sinusoid", "control force k_i i"] == pytest.approx((F, F / math.sqrt(2)), rel=1e-10)
    assert rows["sinusoid", "coil current"][0] == pytest.approx(F / maps["current_gains"][0], rel=1e-10)


def octave_gain(sys, maps, w):
    """Geometric-mean noise -> command gain over the octave around w [rad/s]."""
    omega = np.geomspace(w / math.sqrt(2), w * math.sqrt(2), 41)
    H = R.frequency_response(sys, omega, maps["noises"], maps["commands"])[:, 0, 0]
    return float(np.exp(np.mean(np.log(np.abs(H)))))


def test_rate_feedback_amplifies_high_frequency_noise(rig, rate_rig):
    rate, shaped = rate_rig["maps"], rig["maps"]
    low, high = 300.0, 3000.0                                 # between the first mode and the 5000 rad/s roll-off
    rate_low, rate_high = octave_gain(rate["closed"], rate, low), octave_gain(rate["closed"], rate, high)
    shaped_low, shaped_high = (octave_gain(shaped["closed"], shaped, w) for w in (low, high))
    # rate feedback differentiates the noise: about +20 dB per decade up to its roll-off
    assert 0.8 < math.log10(rate_high / rate_low) < 1.2
    assert rate_high == pytest.approx(2e-4 * high, rel=0.2)   # |K| = g w there
    # loop shaping rolls the noise off instead
    assert shaped_high < shaped_low
    assert rate_high > 100 * shaped_high
    h2_rate = R.h2_norms(rate["closed"], rate["noises"], rate["commands"])[0, 0]
    h2_shaped = R.h2_norms(shaped["closed"], shaped["noises"], shaped["commands"])[0, 0]
    assert h2_rate > 20 * h2_shaped                           # 42 against 0.62 A / (V s^-1/2)
    # and above the roll-off the rate controller's gain falls again
    assert octave_gain(rate["closed"], rate, 50000.0) < rate_high


# ----------------------------------------------------------------------------------------------
# Several actuators and sensors


def plate_with_two_pairs():
    blade = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
    points = [(0.3, 0.02), (0.55, 0.2)]
    return PlateSystem(blade, sb.Operation(tension=37.5e3, speed=30.0, eta=1.0),
                       actuators=[sb.Actuator(p) for p in points],
                       sensors=[sb.Sensor(p, gain=1e3, noise=1e-8) for p in points],
                       discretisation=sb.Discretisation(terms=(6, 3)), damping=sb.Damping(modal=0.01))


def test_singular_values_of_a_two_by_two_plate_loop():
    model = plate_with_two_pairs()
    P = plant(model)
    K = rate_feedback(P, 1e-3)
    omega = R.frequency_grid(P, K)
    sample = omega[::97]
    for sys in (P, K):
        sigma = R.singular_values(R.frequency_response(sys, sample))
        direct = np.linalg.svd(transfer(sys, sample, [0, 1], [0, 1]), compute_uv=False)
        assert sigma.shape == (sample.size, 2)
        assert np.allclose(sigma, direct, rtol=1e-8)
        assert np.all(sigma[:, 0] >= sigma[:, 1])
    # a single channel: sigma is the gain
    H = R.frequency_response(P, sample, [0], [1])
    assert np.allclose(R.singular_values(H)[:, 0], np.abs(H[:, 0, 0]))
    a = R.closed_loop_analysis(model, K, [(0.4, 0.0)], modes=4)
    assert a["closed_stable"] and a["open_stable"]
    assert a["closed_response"].shape == (a["omega"].size, 2 + 2 + 2, 1 + 2)
    assert a["noise"]["h2_command"].shape == (2, 2)
    assert len([row for row in a["effort"] if row[0].startswith("random")]) == 2     # a command per actuator
    r = a["random"]["closed"]
    assert np.all(np.abs(r["rms"][:2] / r["predicted_rms"][:2] - 1) < 4 * r["relative_std"][:2])


# ----------------------------------------------------------------------------------------------
# The report


NEW_FIGURES = ("control_disturbance.png", "control_sinusoid.png", "control_random.png", "control_noise.png",
               "control_sigma.png")


@pytest.mark.slow
def test_report_has_the_closed_loop_figures_and_tables(tmp_path):
    study = rig_study(analysis={"modes": 4, "mode_shapes": 0})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                       # the probe sits on a node of a stationary mode
        out = run_study(study, tmp_path)
    page = Path(out["report"]).read_text()
    for name in NEW_FIGURES:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f'src="{name}"' in page
    for words in ("peak reduction [dB]", "resonant peaks", "RMS under white disturbance forces",
                  "closed-loop control effort", "coil current", "closed-loop H2 norms from sensor noise",
                  "singular values of the plant", "first resonant peak"):
        assert words in page, words


PLATE_STUDY = """
[blade]
model = "plate"
span = 0.8
width = 0.25
thickness = 1.5e-3

[operation]
tension = 37.5e3
speed = 30.0
eta = 1.0

[discretisation]
terms = [6, 3]

[damping]
modal = 0.01

[[actuator]]
at = [0.3, 0.02]

[[actuator]]
at = [0.55, 0.2]

[[sensor]]
at = [0.3, 0.02]
gain = 1000.0
noise = 1e-8

[[sensor]]
at = [0.55, 0.2]
gain = 1000.0
noise = 1e-8

[[disturbance]]
at = [0.4, 0.0]

[controller]
kind = "rate"
gain = 1e-3

[analysis]
modes = 4
mode_shapes = 0
"""


@pytest.mark.slow
def test_report_of_a_two_by_two_plate_loop(tmp_path):
    path = tmp_path / "plate.toml"
    path.write_text(PLATE_STUDY)
    out = run_study(sb.load_study(path), tmp_path / "report")
    page = Path(out["report"]).read_text()
    for name in NEW_FIGURES:
        assert f'src="{name}"' in page
    assert "command u[1]" in page and "(0.55, 0.2) m" in page


def test_frequency_response_from_the_modal_form_equals_lu_solves_with_repeated_poles():
    """Two identical actuators and sensors (exactly repeated poles) closed by two identical roll-off
    filters: the responses (from the whole loop's modal form, made once; a single channel and frequency
    from the same) equal LU solves of ``(j omega - A) X = B`` on a grid through every pole."""
    from sawblade.lti.frequency import ModalResponse, frequency_model
    from test_modal_loop import twin_loop

    loop = twin_loop(6)
    assert isinstance(frequency_model(*sb.lti.matrices(loop)), ModalResponse)    # the modal route
    omega = R.frequency_grid(loop, points_per_decade=20)
    G = R.frequency_response(loop, omega)
    direct = transfer(loop, omega, [0], [0])
    np.testing.assert_allclose(G, direct, rtol=1e-8, atol=1e-10 * np.abs(direct).max())
    one = R.frequency_response(loop, omega[[7]], inputs=[0], outputs=[0])
    assert one.shape == (1, 1, 1) and abs(one[0, 0, 0] - G[7, 0, 0]) <= 1e-14 * abs(G[7, 0, 0])


def test_impulse_and_sinusoid_summed_over_the_modes_equal_the_time_stepped_responses(monkeypatch):
    """The modal impulse and sine responses (twin actuators and sensors: exactly repeated poles) against
    python-control's exact discretisation, on the same samples."""
    from test_modal_loop import twin_loop

    loop = twin_loop(9)
    f = float(R.resonances(loop)[0])
    t = R.time_grid(loop, f, 1e-3, points_per_period=20)
    modal = {"impulse": R.impulse_response(loop, 0, t=t), "sinusoid": R.sinusoid_response(loop, f, 0, t=t)}
    monkeypatch.setattr(R, "_modal_response", lambda system: None)      # the time-stepped route
    stepped = {"impulse": R.impulse_response(loop, 0, t=t), "sinusoid": R.sinusoid_response(loop, f, 0, t=t)}
    for key in modal:
        a, b = modal[key]["outputs"], stepped[key]["outputs"]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())
        np.testing.assert_allclose(modal[key]["peak"], stepped[key]["peak"], rtol=1e-8)
    np.testing.assert_allclose(modal["impulse"]["rms"], stepped["impulse"]["rms"], rtol=1e-8)
    np.testing.assert_allclose(modal["sinusoid"]["input"], stepped["sinusoid"]["input"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(modal["sinusoid"]["settling_time"], stepped["sinusoid"]["settling_time"])
