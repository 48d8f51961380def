"""Closed loops from the modal forms of plant and controller (sawblade.modal_loop).

Every structured result is checked against an independent route: LAPACK's
dense eigensolver on the assembled loop, a Lyapunov solve for H2, and a
first-order perturbation formula for a weakly coupled mode (whose shift lies
below what the dense solver resolves).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from sawblade.lti import lft_matrices, matrices
from sawblade.closedloop.modal_loop import closed_loop_spectrum
from sawblade.lti.frequency import ModalResponse
from sawblade.lti.scaling import balance
from sawblade.lti import frequency_model
from sawblade.closedloop.evaluator import ClosedLoopEvaluator, _h2_per_input
from sawblade.closedloop.evaluator import _EVALUATIONS as evaluations

from test_robustness import rig  # noqa: F401  the narrow rig and its two designs (a module fixture)


def lightly_damped(frequencies, damping, rng):
    """Block-diagonal real state matrix of modes ``s^2 + 2 zeta w s + w^2`` (2 states each)."""
    blocks = []
    for w, z in zip(frequencies, damping):
        s, d = -z * w, w * np.sqrt(1 - z * z)
        blocks.append(np.array([[s, d], [-d, s]]))
    A = scipy.linalg.block_diag(*blocks)
    T = np.eye(A.shape[0]) + 0.1 * rng.standard_normal(A.shape)  # not in modal coordinates
    return T @ A @ np.linalg.inv(T)


def loop_plant(rng, modes=10, forces=1, deflections=1, m=1, p=1):
    """A stable plant with inputs [w; u] and outputs [z; y], D_yu = 0."""
    A = lightly_damped(np.geomspace(10.0, 2e3, modes), np.full(modes, 0.01), rng)
    n = A.shape[0]
    B = rng.standard_normal((n, forces + m))
    C = rng.standard_normal((deflections + p, n))
    D = np.zeros((deflections + p, forces + m))
    return A, B, C, D


def controller(rng, order, m=1, p=1):
    import control as ct

    A = lightly_damped(np.geomspace(30.0, 600.0, order // 2), np.full(order // 2, 0.3), rng)
    return ct.ss(A, 0.3 * rng.standard_normal((order, p)), 0.3 * rng.standard_normal((m, order)),
                 0.01 * rng.standard_normal((m, p)))


def dense(plant, K, forces, deflections):
    Acl, Bcl, Ccl, Dcl = lft_matrices(*plant, forces, deflections, K, -1)
    return Acl, Bcl, Ccl, Dcl, scipy.linalg.eigvals(Acl)


def modal(plant):
    A, B, C, D = plant
    return ModalResponse.of(*balance(A, B, C), D)


def matched(a, b):
    """Largest relative distance from any of ``a`` to the nearest of ``b`` and back (same counts)."""
    assert a.size == b.size
    d = np.abs(a[:, None] - b[None, :]) / np.maximum(np.abs(b), 1.0)[None, :]
    return float(max(np.max(np.min(d, axis=1)), np.max(np.min(d, axis=0))))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_siso_spectrum_and_h2_agree_with_dense_and_lyapunov(seed):
    rng = np.random.default_rng(seed)
    P = loop_plant(rng)
    K = controller(rng, 6)
    Acl, Bcl, Ccl, Dcl, lam = dense(P, K, 1, 1)
    loop = closed_loop_spectrum(modal(P), frequency_model(*matrices(K)), 1, 1)
    assert loop is not None
    assert loop.poles.size == Acl.shape[0] == 26
    assert matched(loop.poles, lam) < 1e-10
    assert loop.radius < 1e-8 * np.max(np.abs(lam))
    assert abs(loop.spectral_abscissa - np.max(lam.real)) < 1e-9
    # the eigenvectors in modal coordinates: A_mod X = X diag(mu), mapped back to the loop's states
    if np.max(lam.real) < 0:
        np.testing.assert_allclose(loop.h2_norms(), _h2_per_input(Acl, Bcl, Ccl), rtol=1e-8)


def test_mimo_loop_with_dynamic_controller():
    rng = np.random.default_rng(5)
    P = loop_plant(rng, modes=8, forces=2, deflections=2, m=2, p=2)
    K = controller(rng, 4, m=2, p=2)
    Acl, Bcl, Ccl, Dcl, lam = dense(P, K, 2, 2)
    loop = closed_loop_spectrum(modal(P), frequency_model(*matrices(K)), 2, 2)
    assert loop is not None and loop.poles.size == 20
    assert matched(loop.poles, lam) < 1e-10
    np.testing.assert_allclose(loop.D, Dcl, atol=1e-14)
    if np.max(lam.real) < 0 and not np.any(Dcl):
        np.testing.assert_allclose(loop.h2_norms(), _h2_per_input(Acl, Bcl, Ccl), rtol=1e-8)


def test_static_gain_controller():
    rng = np.random.default_rng(7)
    P = loop_plant(rng)
    import control as ct

    gain = np.array([[0.2]])
    _, _, _, _, lam = dense(P, ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), gain), 1, 1)
    loop = closed_loop_spectrum(modal(P), gain, 1, 1)
    assert loop is not None and loop.poles.size == 20
    assert matched(loop.poles, lam) < 1e-10


def test_weakly_coupled_mode_shift_is_exact_to_rounding():
    """A mode almost on a node: its closed-loop shift is ~1e-13 of the mode's frequency; the structured
    route, which computes the shift itself rather than the difference of two eigenvalues, gets the
    eigenvalue to within an ulp or two of it.

    For ``u = -k y`` the loop's eigenvalues solve ``1 + k P(s) = 0``; near a pole ``lam_j`` whose residue
    ``r_j`` is tiny, ``s - lam_j = -r_j / (1 / k + P_j(lam_j))`` to first order in ``r_j``, ``P_j`` the
    plant without mode ``j``.
    """
    rng = np.random.default_rng(3)
    A, B, C, D = loop_plant(rng, modes=6)
    plant = modal((A, B, C, D))
    # mode j: make it nearly uncontrollable from u in the modal coordinates of this realization
    j = int(np.argmax(np.abs(plant.poles)))
    plant.Bt[j, 1] *= 1e-9
    plant.Bt[np.flatnonzero(np.isclose(plant.poles, plant.poles[j].conj()))[0], 1] = plant.Bt[j, 1].conj()
    k = 0.5
    loop = closed_loop_spectrum(plant, np.array([[k]]), 1, 1)
    assert loop is not None
    lam = plant.poles
    r = plant.Ct[1] * plant.Bt[:, 1]                               # residues of P = y/u
    others = np.arange(lam.size) != j
    P_rest = np.sum(r[others] / (lam[j] - lam[others]))
    expected = -r[j] / (1.0 / k + P_rest)
    got = loop.poles[np.argmin(np.abs(loop.poles - lam[j]))] - lam[j]
    assert abs(expected) < 1e-12 * abs(lam[j])
    ulp = np.spacing(abs(lam[j]))
    assert abs(got - expected) <= 2 * ulp + 1e-6 * abs(expected)  # first-order error ~ |shift|^2, far below


def test_refusals():
    rng = np.random.default_rng(11)
    A, B, C, D = loop_plant(rng)
    D = D.copy()
    D[1, 1] = 0.1                                                   # feedthrough u -> y
    assert closed_loop_spectrum(modal((A, B, C, D)), np.array([[0.1]]), 1, 1) is None


def test_a_pole_shared_by_plant_and_controller_is_separated():
    """A controller pole equal to a plant pole: the pairing of roots to poles would be ambiguous, so one
    copy is moved and the move undone by a rank-one term (separate_repeated); the dense route agrees."""
    import control as ct

    rng = np.random.default_rng(11)
    A, B, C, D = loop_plant(rng)
    plant = modal((A, B, C, D))
    pole = plant.poles[0]
    Kc = ct.ss(np.array([[pole.real, pole.imag], [-pole.imag, pole.real]]), np.ones((2, 1)), np.ones((1, 2)), 0.0)
    loop = closed_loop_spectrum(plant, frequency_model(*matrices(Kc)), 1, 1)
    assert loop is not None
    _, _, _, _, lam = dense((A, B, C, D), Kc, 1, 1)
    assert matched(loop.poles, lam) < 1e-10


def twin_plant(rng, modes=8):
    """Two identical first-order actuators and two identical first-order sensors on a lightly damped
    structure: exactly repeated poles (-a twice, -s twice) in any modal form, as on the wide blade."""
    Ab = lightly_damped(np.geomspace(10.0, 2e3, modes), np.full(modes, 0.01), rng)
    nb = Ab.shape[0]
    a, s = 5e3, 2e4
    Fa = rng.standard_normal((nb, 2))                    # where the actuator forces enter
    Hs = rng.standard_normal((2, nb))                    # what the sensors see
    n = nb + 4
    A = np.zeros((n, n))
    A[:nb, :nb] = Ab
    A[:nb, nb:nb + 2] = Fa
    A[nb:nb + 2, nb:nb + 2] = -a * np.eye(2)
    A[nb + 2:, :nb] = s * Hs
    A[nb + 2:, nb + 2:] = -s * np.eye(2)
    B = np.zeros((n, 1 + 2))
    B[:nb, 0] = rng.standard_normal(nb)                  # the disturbance force
    B[nb:nb + 2, 1:] = a * np.eye(2)                     # the commands
    C = np.zeros((1 + 2, n))
    C[0, :nb] = rng.standard_normal(nb)                  # the deflection
    C[1:, nb + 2:] = np.eye(2)                           # the measurements
    return A, B, C, np.zeros((3, 3))


def twin_rolloff(w=3e3):
    """Two identical second-order roll-off filters from the two measurements to the two commands."""
    import control as ct

    roll = np.array([[0.0, w], [-w, -1.2 * w]])
    return ct.ss(scipy.linalg.block_diag(roll, roll), np.array([[0, 0], [w, 0], [0, 0], [0, w]]) * 1e-2,
                 np.array([[0, 1, 0, 0], [0, 0, 0, 1]]) * 0.5, np.zeros((2, 2)))


def twin_loop(seed):
    """:func:`twin_plant` closed by :func:`twin_rolloff` (``u = -K y``): disturbance to deflection."""
    import control as ct

    A, B, C, D = twin_plant(np.random.default_rng(seed))
    return ct.ss(*lft_matrices(A, B, C, D, 1, 1, twin_rolloff(), -1))


@pytest.mark.parametrize("seed", [0, 1])
def test_exactly_repeated_poles_two_identical_actuators_and_sensors(seed):
    """Two identical actuators and sensors, and a controller with a repeated roll-off (two identical
    second-order filters): the structured route separates the repeated poles and agrees with the
    dense eigensolver (spectrum) and a Lyapunov solve (H2)."""
    rng = np.random.default_rng(seed)
    P = twin_plant(rng)
    plant = modal(P)
    assert plant is not None
    assert np.sum(np.isclose(plant.poles, -5e3, rtol=1e-12, atol=0)) == 2   # exactly repeated
    Kc = twin_rolloff()
    K_modal = frequency_model(*matrices(Kc))
    assert isinstance(K_modal, ModalResponse)
    loop = closed_loop_spectrum(plant, K_modal, 1, 1)
    assert loop is not None
    Acl, Bcl, Ccl, Dcl, lam = dense(P, Kc, 1, 1)
    assert matched(loop.poles, lam) < 1e-10
    assert loop.radius < 1e-8 * np.max(np.abs(lam))
    if np.max(lam.real) < 0:
        np.testing.assert_allclose(loop.h2_norms(), _h2_per_input(Acl, Bcl, Ccl), rtol=1e-8)


def test_separate_repeated_keeps_the_matrix():
    from sawblade.closedloop.modal_loop import separate_repeated

    rng = np.random.default_rng(4)
    delta = np.array([-1.0 + 2j, -1.0 - 2j, -1.0 + 2j, -1.0 - 2j, -3.0, -3.0, -3.0, -7.0 + 1e-9], dtype=complex)
    U = rng.standard_normal((8, 2)) + 0j
    W = rng.standard_normal((2, 8)) + 0j
    d2, U2, W2 = separate_repeated(delta, U, W)
    assert U2.shape == (8, 2 + 4) and W2.shape == (2 + 4, 8)
    gaps = np.abs(d2[:, None] - d2[None, :]) + np.eye(8)
    assert np.min(gaps) > 1e-4
    np.testing.assert_allclose(np.diag(d2) + U2 @ W2, np.diag(delta) + U @ W, rtol=0, atol=1e-14)
    same = separate_repeated(delta[[0, 1, 4, 7]], U[[0, 1, 4, 7]], W[:, [0, 1, 4, 7]])
    assert same[1].shape == (4, 2)                       # nothing repeated: nothing moved


def _summed(step, k):
    """``step`` added to itself ``k`` times, as the move is grown one step at a time (rounding included)."""
    total = step
    for _ in range(k - 1):
        total += step
    return total


def _separate_one_by_one(delta, U, W, repeated=1e-6, shift=1e-3):
    """separate_repeated as first written: every pole after the first checked against all earlier ones."""
    n = delta.size
    size = np.maximum(np.abs(delta), np.finfo(float).tiny)
    poles = [complex(z) for z in delta]
    moved = []
    for i in range(1, n):
        if all(abs(poles[j] - poles[i]) > repeated * size[i] for j in range(i)):
            continue
        step, k = shift * size[i], 1
        # the least multiple of the step that clears every other pole by half a step
        while any(abs(poles[j] - (poles[i] + _summed(step, k))) <= 0.5 * step for j in range(n) if j != i):
            k += 1
        moved.append((i, _summed(step, k)))
        poles[i] += moved[-1][1]
    delta = np.array(poles, dtype=complex)
    Ue, We = np.zeros((n, len(moved)), dtype=complex), np.zeros((len(moved), n), dtype=complex)
    for col, (i, epsilon) in enumerate(moved):
        Ue[i, col], We[col, i] = -epsilon, 1.0
    return delta, np.hstack([U, Ue]), np.vstack([W, We])


def test_separate_repeated_checks_only_the_poles_that_can_be_close_and_moves_the_same():
    """Only poles near an earlier one as given, or near one a move put next to them, are checked: the same
    moves, bit for bit, as checking every pole against all earlier ones; with triples, and a later pole where
    a repeat's first move would land (the move steps past it)."""
    from sawblade.closedloop.modal_loop import separate_repeated

    rng = np.random.default_rng(11)
    for trial in range(40):
        n = int(rng.integers(5, 40))
        delta = rng.uniform(-5, -0.1, n) + 1j * rng.uniform(-50, 50, n)
        for _ in range(int(rng.integers(1, 6))):          # repeats, some of them several times over
            delta[rng.integers(0, n)] = delta[rng.integers(0, n)]
        for _ in range(int(rng.integers(0, 3))):          # near repeats, either side of the 1e-6 threshold
            delta[rng.integers(0, n)] = delta[rng.integers(0, n)] * (1.0 + rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-8, -5))
        if trial % 3 == 0:   # real poles (one imaginary part shared by many)
            delta[rng.integers(0, n, 4)] = -rng.choice([1.0, 2.0, 2.0 * (1 + 1e-7)], 4)
        if trial % 4 == 0:   # a pole where the first move of another's repeat lands (1e-3 of its size along +re)
            delta[-1] = delta[0] + 1e-3 * abs(delta[0])
            delta[1] = delta[0]
        U = rng.standard_normal((n, 3)) + 0j
        W = rng.standard_normal((3, n)) + 0j
        got, expected = separate_repeated(delta, U, W), _separate_one_by_one(delta, U, W)
        for a, b in zip(got, expected):
            assert a.shape == b.shape and np.array_equal(a, b)


def test_evaluator_structured_route_matches_the_dense_route(rig, monkeypatch):  # noqa: F811
    """On the narrow rig: the evaluator with the structured route against the same with it switched off."""
    import sawblade.closedloop.modal_loop

    study, controllers = rig
    evaluator = ClosedLoopEvaluator(study, controllers, nugap=False)
    structured = [evaluator.evaluate({"speed": v}) for v in (0.0, 30.0, 40.0, 60.0)]
    monkeypatch.setattr(sawblade.closedloop.modal_loop, "closed_loop_spectrum", lambda *args, **kwargs: None)
    evaluations.clear()    # the points again, not the copies kept of the structured route's measures
    dense_route = [evaluator.evaluate({"speed": v}) for v in (0.0, 30.0, 40.0, 60.0)]
    stable = 0
    for a, b in zip(structured, dense_route):
        assert a["stable"] == b["stable"]
        np.testing.assert_allclose(a["spectral_abscissa"], b["spectral_abscissa"], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(a["h2_norm"], b["h2_norm"], rtol=1e-8)
        np.testing.assert_allclose(a["stability_margin"], b["stability_margin"], rtol=1e-8)
        stable += sum(a["stable"])
    assert stable >= 4


def test_evaluator_measures_a_point_met_again_once(rig, monkeypatch):  # noqa: F811
    """A point whose plant was measured before, by this evaluator or another of the same controllers and
    options (the grids of one study), is a copy of those measures: computed once, equal to measuring it
    afresh, not changed by a caller's edits; other options or controllers are measured anew."""
    study, controllers = rig
    calls = []
    measures = ClosedLoopEvaluator._measures

    def spy(self, *args):
        calls.append(args[-1])
        return measures(self, *args)

    monkeypatch.setattr(ClosedLoopEvaluator, "_measures", spy)
    evaluations.clear()
    first = ClosedLoopEvaluator(study, controllers, peak=True)
    at_design = first.evaluate({"speed": study.operation.speed})
    assert len(calls) == 1
    again = ClosedLoopEvaluator(study, controllers, peak=True).evaluate({})    # the design point: the same plant
    assert len(calls) == 1 and again == at_design
    again["stability_margin"][0] = -1.0                                       # a copy: the kept one is intact
    assert first.evaluate({})["stability_margin"] == at_design["stability_margin"]
    assert len(calls) == 1
    with_poles = first.evaluate({}, poles=True)                               # more asked for: measured
    assert len(calls) == 2 and all(np.all(np.isfinite(p)) for p in with_poles["closed_loop_poles"])
    ClosedLoopEvaluator(study, controllers, peak=False).evaluate({})          # other options: measured
    ClosedLoopEvaluator(study, dict(list(controllers.items())[:1]), peak=True).evaluate({})   # other controllers
    assert len(calls) == 4
    evaluations.clear()
    fresh = first.evaluate({})
    assert len(calls) == 5 and fresh == at_design                             # the same numbers measured afresh


def test_scaled_modal_form_maps_back_to_the_states():
    """scaled_modal_form: ``A (t * V) = (t * V) diag(poles)`` in the given states, the response equals an
    LU solve, and ill-conditioned eigenvectors (a nearly defective pair) are refused."""
    from sawblade.lti.frequency import scaled_modal_form

    rng = np.random.default_rng(8)
    A, B, C, D = loop_plant(rng, modes=5)
    A = A * np.geomspace(1e-3, 1e3, A.shape[0])[:, None] / np.geomspace(1e-3, 1e3, A.shape[0])[None, :]
    form, t = scaled_modal_form(A, B, C, D)
    X = t[:, None] * form.vectors
    np.testing.assert_allclose(A @ X, X * form.poles[None, :], atol=1e-9 * np.linalg.norm(A) * np.abs(X).max())
    w = np.array([30.0, 500.0])
    direct = np.stack([C @ np.linalg.solve(1j * wi * np.eye(A.shape[0]) - A, B) + D for wi in w])
    np.testing.assert_allclose(form.response(w), direct, rtol=1e-9)
    jordan = np.array([[-1.0, 1.0], [0.0, -1.0 - 1e-13]])
    assert scaled_modal_form(jordan, np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)), limit=1e6) is None


def test_evaluator_peaks_from_the_modal_loops_eigenvectors_equal_dense_hinf_norms(rig, monkeypatch):  # noqa: F811
    """The evaluator's peak gains, swept with the certified modal loop's eigenvectors (and the plant's for the
    open loop), against :func:`hinf_norm` of the lower LFT of the full generalised plant, decomposed densely."""
    import sawblade.lti.norms
    from sawblade.lti import hinf_norm, lower_lft, statespace
    from sawblade.plant import generalized_plant

    study, controllers = rig
    given = []
    route = sawblade.lti.norms.hinf_norm_matrices

    def spy(*args, eigenvectors=None, **kwargs):
        given.append(eigenvectors is not None)
        return route(*args, eigenvectors=eigenvectors, **kwargs)

    monkeypatch.setattr(sawblade.lti.norms, "hinf_norm_matrices", spy)
    evaluations.clear()    # every point computed here, none a copy of an earlier test's
    evaluator = ClosedLoopEvaluator(study, controllers, margin=False, nugap=False, peak=True)
    model = study.model()
    compared = 0
    for speed in (0.0, 30.0, 40.0):
        out = evaluator.evaluate({"speed": speed})
        GP = generalized_plant(model, disturbances=[d.at for d in study.disturbances], speed=speed)
        A, B, C, D = matrices(GP.system)
        gain, omega = route(A, B[:, :1], C[:1], D[:1, :1])
        assert out["open_loop_peak_gain"][0] == pytest.approx(gain, rel=1e-9)
        assert out["open_loop_peak_frequency"][0] == pytest.approx(omega, rel=1e-6)
        for k, K in enumerate(controllers.values()):
            if not out["stable"][k]:
                assert out["peak_gain"][k] == [np.inf]
                continue
            A, B, C, D = matrices(lower_lft(GP, K))
            gain, omega = hinf_norm(statespace(A, B[:, :1], C[:1], D[:1, :1]))
            assert out["peak_gain"][k][0] == pytest.approx(gain, rel=1e-9)
            assert out["peak_frequency"][k][0] == pytest.approx(omega, rel=1e-6)
            compared += 1
    assert compared >= 4 and sum(given) >= compared    # every loop swept on known eigenvectors


def test_state_vectors_are_the_dense_loops_eigenvectors():
    """modal_loop.state_vectors: the modal loop's X in the states of lft_matrices' loop solve A V = V diag(mu),
    for a dynamic controller and a static gain."""
    import control as ct

    from sawblade.closedloop.modal_loop import state_vectors
    from sawblade.lti.frequency import scaled_modal_form

    rng = np.random.default_rng(3)
    plant = loop_plant(rng, modes=6)
    plant_form = scaled_modal_form(*plant)
    gain = np.array([[0.2]])
    for K, form in ((controller(rng, 4), None), (ct.ss([], [], [], gain), (gain, None))):
        form = form or scaled_modal_form(*matrices(K))
        loop = closed_loop_spectrum(plant_form[0], form[0], 1, 1, sign=-1)
        V = state_vectors(plant_form, form, loop.X)
        Acl = lft_matrices(*plant, 1, 1, K, -1)[0]
        np.testing.assert_allclose(Acl @ V, V * loop.poles[None, :], atol=1e-9 * np.linalg.norm(Acl) * np.abs(V).max())


@pytest.mark.parametrize("delta", [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7])
def test_modal_h2_near_a_defective_pole_is_refused_or_within_its_budget(delta):
    """``1 / ((s + 1)(s + 1 + delta))`` as ``A = [[-1, 1], [0, -1 - delta]]``: ``cond(V) ~ 2 / delta``, below
    MAX_CONDITION for every delta here, yet the modal gramian's terms (``~ 1 / delta^2``) cancel to
    ``||T||^2 = 1 / (2 (1 + delta) (2 + delta))``. The modal route either refuses (the caller solves a Lyapunov
    equation) or is within the ``MAX_CONDITION eps`` relative budget it claims (it was 2.4e-4 off at 1e-6)."""
    from sawblade.closedloop.modal_loop import MAX_CONDITION, modal_h2_norms

    A = np.array([[-1.0, 1.0], [0.0, -1.0 - delta]])
    lam, V = scipy.linalg.eig(A)
    norms = modal_h2_norms(lam, V, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]))
    exact = 1.0 / math.sqrt(2.0 * (1.0 + delta) * (2.0 + delta))
    assert norms is None or abs(norms[0] - exact) <= MAX_CONDITION * np.finfo(float).eps * exact


@pytest.mark.parametrize("gap", [1e-2, 1e-4, 1e-8, 1e-12])
def test_modal_loop_h2_near_a_double_closed_loop_pole_is_refused_or_within_its_budget(gap):
    """Plant ``diag(-1, -2)``, ``u = -k y`` with ``k = 1/4 - gap``: the closed loop ``s^2 + 3 s + 2 + k`` has
    poles ``-1.5 +- sqrt(gap)``, a double pole as ``gap -> 0``. The structured route diagonalises it (its
    eigenvectors' condition ~ 1 / sqrt(gap), accepted), but the modal gramian's terms cancel: without the
    budget its H2 norm was 1.5e-4 off at gap = 1e-12. It is now None there (the callers take the dense loop
    and a Lyapunov solve) or within the budget it claims; every other H2 route shares the guard."""
    from sawblade.closedloop.modal_loop import H2_BUDGET, gramian_norms
    from sawblade.closedloop.h2 import h2_by_column
    from sawblade.closedloop.responses import h2_norms
    from sawblade.lti import statespace

    A = np.diag([-1.0, -2.0])
    B = np.array([[0.0, 1.0], [1.0, 1.0]])          # inputs [w, u]
    C = np.array([[1.0, 0.0], [1.0, -1.0]])         # outputs [z, y]
    k = 0.25 - gap
    Acl = A - k * np.outer(B[:, 1], C[1])
    exact = math.sqrt(C[0] @ scipy.linalg.solve_continuous_lyapunov(Acl, -np.outer(B[:, 0], B[:, 0])) @ C[0])
    loop = closed_loop_spectrum(modal((A, B, C, np.zeros((2, 2)))), np.array([[k]]), 1, 1)
    assert loop is not None
    norms = loop.h2_norms()
    assert norms is None or abs(norms[0] - exact) <= H2_BUDGET * exact
    unguarded = gramian_norms(loop.poles, scipy.linalg.lu_solve(loop.lu, loop.B.astype(complex)), loop.C @ loop.X)
    if gap == 1e-12:     # the case is discriminating: the unguarded sum is far outside the budget
        assert norms is None and abs(unguarded[0] - exact) > 100 * H2_BUDGET * exact
    # the dense routes of the H2 curves and of the closed-loop responses: the same guard, then a Lyapunov solve
    dense = h2_by_column(Acl, B[:, [0]], [C[[0]]])
    assert abs(dense[0, 0] - exact) <= H2_BUDGET * exact
    channel = h2_norms(statespace(Acl, B[:, [0]], C[[0]], np.zeros((1, 1))), [0], [0])
    assert abs(channel[0, 0] - exact) <= H2_BUDGET * exact


@pytest.mark.parametrize("delta", [1e-2, 1e-3, 1e-5])
def test_modal_loop_h2_near_a_double_plant_pole_the_controller_leaves_is_refused_or_within_its_budget(delta):
    """The plant's own near-double pole ``[[-1, 1], [0, -1 - delta]]`` (the disturbance in, the deflection out),
    beside a mode ``-3`` that the loop ``u = -y`` moves alone: the loop's eigenvectors are well conditioned in
    the plant's modal coordinates, but the plant's are not (``cond ~ 2 / delta``) and the modal gramian's terms
    cancel as in the open loop: the sum is refused or within its budget; unguarded, the norm was 1.8e-6 off at
    delta = 1e-5 (80 times the budget)."""
    from sawblade.closedloop.modal_loop import H2_BUDGET, gramian_norms

    A = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0 - delta, 0.0], [0.0, 0.0, -3.0]])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])        # inputs [w, u]
    C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])          # outputs [z, y]
    exact = 1.0 / math.sqrt(2.0 * (1.0 + delta) * (2.0 + delta))
    loop = closed_loop_spectrum(modal((A, B, C, np.zeros((2, 2)))), np.array([[1.0]]), 1, 1)
    assert loop is not None
    norms = loop.h2_norms()
    assert norms is None or abs(norms[0] - exact) <= H2_BUDGET * exact
    if delta == 1e-5:
        unguarded = gramian_norms(loop.poles, scipy.linalg.lu_solve(loop.lu, loop.B.astype(complex)),
                                  loop.C @ loop.X)
        assert norms is None and abs(unguarded[0] - exact) > 10 * H2_BUDGET * exact


@pytest.mark.parametrize("gap", [1e-10, 1e-12])
def test_h2_norm_near_a_double_pole_recomputes_on_the_states_as_given(gap):
    """``h2_norm`` solves on the real modal form; near a double pole (the loop of the tests above) its two
    gramians disagree there (the modal transform lost 4e-7 and 1e-4 of the norm, with a warning); it now
    solves again on the balanced states as given, where both agree, and returns the norm without a warning."""
    import warnings

    from sawblade.errors import SawbladeWarning
    from sawblade.lti import statespace
    from sawblade.lti.norms import h2_norm

    A = np.diag([-1.0, -2.0])
    B = np.array([[0.0, 1.0], [1.0, 1.0]])
    C = np.array([[1.0, 0.0], [1.0, -1.0]])
    Acl = A - (0.25 - gap) * np.outer(B[:, 1], C[1])
    exact = math.sqrt(C[0] @ scipy.linalg.solve_continuous_lyapunov(Acl, -np.outer(B[:, 0], B[:, 0])) @ C[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", SawbladeWarning)
        value = h2_norm(statespace(Acl, B[:, [0]], C[[0]], np.zeros((1, 1))))
    assert abs(value - exact) <= 1e-12 * exact
