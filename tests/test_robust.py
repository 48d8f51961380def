"""Robustness measures: b(P, K), the nu-gap, H-infinity norms.

Every number is checked by an independent route: published values, closed forms
derived for first-order and static plants, dense frequency grids evaluated here
from the transfer-function coefficients, a winding number counted by tracking a
phase along a shifted contour, and closed-loop poles.
"""

import doctest
import math

import control as ct
import numpy as np
import pytest
import scipy.linalg

import sawblade as sb
from sawblade import robust
from sawblade.lti import norms
from sawblade.lti.frequency import ModalResponse, sweep_grid
from sawblade.lti.loops import loop_matrices
from sawblade.lti.scaling import balance
from sawblade.robust import chordal_distance, nugap, robustly_stable, stability_margin
from sawblade.lti import hinf_norm


def tf(num, den):
    return ct.tf(num, den)


def second_order(wn, zeta, gain=1.0):
    """``gain wn^2 / (s^2 + 2 zeta wn s + wn^2)``."""
    return tf([gain * wn**2], [1.0, 2.0 * zeta * wn, wn**2])


def freqresp(sys, s):
    """``G(s)`` at complex points, shape (N, p, m), from the state space by dense solves."""
    ss = ct.ss(sys)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (ss.A, ss.B, ss.C, ss.D))
    n = A.shape[0]
    s = np.atleast_1d(s)
    if n == 0:
        return np.broadcast_to(D, (s.size,) + D.shape).astype(complex)
    X = np.linalg.solve(s[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (s.size,) + B.shape))
    return C @ X + D


def kappa_explicit(G1, G2):
    """sigma_max((I + G2 G2^*)^-1/2 (G2 - G1) (I + G1^* G1)^-1/2) with Hermitian square roots."""

    def inv_sqrt(M):
        vals, vecs = np.linalg.eigh(M)
        return (vecs / np.sqrt(vals)[..., None, :]) @ np.conj(np.swapaxes(vecs, -1, -2))

    H = lambda X: np.conj(np.swapaxes(X, -1, -2))  # noqa: E731
    p, m = G1.shape[-2:]
    L = inv_sqrt(np.eye(p) + G2 @ H(G2))
    R = inv_sqrt(np.eye(m) + H(G1) @ G1)
    return np.linalg.svd(L @ (G2 - G1) @ R, compute_uv=False)[..., 0]


def kappa_siso(num1, den1, num2, den2, w):
    """SISO chordal distance on a grid from polynomial coefficients."""
    s = 1j * np.asarray(w)
    a = np.polyval(num1, s) / np.polyval(den1, s)
    b = np.polyval(num2, s) / np.polyval(den2, s)
    return np.abs(b - a) / np.sqrt((1 + np.abs(a) ** 2) * (1 + np.abs(b) ** 2))


def closed_loop_stable(P, K, sign=-1):
    cl = ct.feedback(ct.ss(P), ct.ss(K), sign=-1 if sign == -1 else 1)
    return bool(np.all(np.real(cl.poles()) < 0))


def numeric_winding_condition(P1, P2, eps=1e-7, W=1e6):
    """``wno det(I + P2^~ P1) + eta(P1) - eta(P2) - eta0(P2) == 0`` by tracking the phase.

    The contour is the line ``Re s = eps`` (to the right of imaginary-axis poles,
    like the indentation), traversed upwards, closed through infinity where the
    determinant tends to a constant. Going up the line is clockwise about the right
    half plane, so ``wno = (zeros - poles inside) = -(change of arg) / 2 pi``.
    """

    def g(omega):
        s = eps + 1j * omega
        G1 = freqresp(P1, s)
        G2 = np.swapaxes(freqresp(P2, -s), 1, 2)
        return np.linalg.det(np.eye(G1.shape[2]) + G2 @ G1)

    w = np.concatenate([-np.geomspace(W, 1e-6, 4000), [0.0], np.geomspace(1e-6, W, 4000)])
    vals = g(w)
    for _ in range(60):
        d = np.abs(np.angle(vals[1:] / vals[:-1]))
        bad = d > 0.2
        if not np.any(bad):
            break
        mids = 0.5 * (w[:-1][bad] + w[1:][bad])
        w = np.concatenate([w, mids])
        vals = np.concatenate([vals, g(mids)])
        order = np.argsort(w)
        w, vals = w[order], vals[order]
    else:
        raise AssertionError("phase tracking did not resolve")
    change = np.sum(np.angle(vals[1:] / vals[:-1]))
    wno = -change / (2 * np.pi)
    assert abs(wno - round(wno)) < 0.05
    poles1, poles2 = ct.ss(P1).poles(), ct.ss(P2).poles()
    tol = 1e-9
    eta1 = int(np.sum(poles1.real > tol))
    eta2 = int(np.sum(poles2.real > tol))
    eta0_2 = int(np.sum(np.abs(poles2.real) <= tol))
    return round(wno) + eta1 - eta2 - eta0_2 == 0


# ----------------------------------------------------------------------------------------------
# b(P, K)


def test_published_stability_margin():
    # Vinnicombe (2001): P = 4 / (s - 0.001), K = 1 and K = 10, negative feedback
    P = tf([4.0], [1.0, -0.001])
    b1 = stability_margin(P, tf([1.0], [1.0]))
    b10 = stability_margin(P, tf([10.0], [1.0]))
    assert f"{b1:.4g}" == "0.7069"
    assert f"{b10:.4g}" == "0.0995"
    # closed forms: the peak of the 4-block map is at omega = 0 for these loops
    assert b1 == pytest.approx(3.999 / (math.sqrt(2) * math.sqrt(16 + 1e-6)), rel=1e-9)
    assert b10 == pytest.approx(1 / math.sqrt(101), rel=1e-9)
    # the same loop written for positive feedback, and as state space
    assert stability_margin(P, tf([-1.0], [1.0]), sign=+1) == pytest.approx(b1, rel=1e-12)
    assert stability_margin(ct.ss(P), 1.0) == pytest.approx(b1, rel=1e-12)


def test_destabilising_controller_gives_zero():
    P = tf([4.0], [1.0, -0.001])
    assert stability_margin(P, tf([-1.0], [1.0])) == 0.0  # positive feedback on an unstable plant
    assert stability_margin(P, tf([1.0], [1.0]), sign=+1) == 0.0
    assert stability_margin(P, tf([1e-4], [1.0])) == 0.0  # too little gain: pole at +0.0006
    # a lightly damped mode that velocity feedback of the wrong sign destabilises
    G = second_order(1e3, 1e-3, 1e-4)
    K = tf([50.0, 0.0], [1e-4, 1.0])
    assert stability_margin(G, K) > 0.0
    assert stability_margin(G, -K) == 0.0
    with pytest.raises(ValueError):
        stability_margin(P, tf([1.0], [1.0]), sign=0)


def test_margin_is_symmetric_and_equals_pointwise_chordal_infimum():
    # b(P, K) = b(K, P), and for SISO b = inf_w kappa(P(jw), -1/K(jw)) (negative feedback)
    P = second_order(1e3, 1e-3) * tf([1.0], [1e-4, 1.0])
    K = tf([1e-4, 0.0], [1.0 / 3e3, 1.0])  # velocity feedback adding 5 % damping, rolled off
    b = stability_margin(P, K)
    assert 0.0 < b < 1.0
    assert stability_margin(K, P) == pytest.approx(b, rel=1e-7)

    def pointwise(w):
        GP, GK = freqresp(P, 1j * w)[:, 0, 0], freqresp(K, 1j * w)[:, 0, 0]
        inv_k = -1.0 / GK
        return np.abs(GP - inv_k) / np.sqrt((1 + np.abs(GP) ** 2) * (1 + np.abs(inv_k) ** 2))

    w = np.geomspace(1.0, 1e6, 20001)
    i = int(np.argmin(pointwise(w)))
    fine = pointwise(np.linspace(w[i - 1], w[i + 1], 20001)).min()
    assert b == pytest.approx(fine, rel=1e-8)
    assert b <= fine * (1 + 1e-10)


def test_mimo_margin_against_four_block_grid():
    P = ct.tf([[[1.0], [0.5]], [[0.2], [2.0]]], [[[1.0, 1.0], [1.0, 2.0]], [[1.0, 3.0], [1.0, 1.0]]])
    K = ct.tf([[[1.0, 1.0], [0.0]], [[0.0], [0.5]]], [[[1.0, 5.0], [1.0]], [[1.0], [1.0, 0.5]]])
    b = stability_margin(P, K)
    w = np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 6001)])
    GP, GK = freqresp(P, 1j * w), freqresp(K, 1j * w)
    inner = np.linalg.inv(np.eye(2) + GP @ GK)
    four = np.concatenate([np.concatenate([inner, inner @ GP], axis=2),
                           np.concatenate([-GK @ inner, -GK @ inner @ GP], axis=2)], axis=1)
    grid_b = 1.0 / np.linalg.svd(four, compute_uv=False)[:, 0].max()
    assert b == pytest.approx(grid_b, rel=1e-5)
    assert b <= grid_b * (1 + 1e-9)
    assert stability_margin(K, P) == pytest.approx(b, rel=1e-7)


# ----------------------------------------------------------------------------------------------
# H-infinity norm


def test_hinf_norm_lightly_damped_mode():
    zeta, wn, gain = 1e-3, 1e3, 1e-4
    norm, omega = hinf_norm(second_order(wn, zeta, gain))
    assert norm == pytest.approx(gain / (2 * zeta * math.sqrt(1 - zeta**2)), rel=1e-9)
    assert omega == pytest.approx(wn * math.sqrt(1 - 2 * zeta**2), rel=1e-8)


def test_hinf_norm_flexible_plant_and_mimo():
    # three modes spread over 1e2..1e4 rad/s, compliance 1e-4, zeta = 1e-3: a blade-like plant
    G = sum((second_order(w, 1e-3, 1e-4 * (-1) ** i) for i, w in enumerate([1.2e2, 1.1e3, 9.7e3])),
            tf([0.0], [1.0]))
    norm, omega = hinf_norm(ct.ss(G))
    w = np.concatenate([np.linspace(omega * (1 - 1e-4), omega * (1 + 1e-4), 200001)])
    dense = np.abs(freqresp(G, 1j * w)[:, 0, 0]).max()
    assert norm == pytest.approx(dense, rel=1e-8)
    assert norm == pytest.approx(ct.linfnorm(G)[0], rel=1e-7)
    # random stable MIMO systems against SLICOT's AB13DD
    rng = np.random.default_rng(3)
    state = np.random.get_state()  # ct.rss draws from numpy's global generator: seeded here, the same five systems
    np.random.seed(3)              # whatever ran before in this process
    try:
        systems = [ct.rss(8, 3, 2) for _ in range(5)]
    finally:
        np.random.set_state(state)
    for sys in systems:
        sys = ct.ss(sys.A, sys.B, sys.C, rng.normal(size=(3, 2)) * rng.integers(0, 2))
        assert hinf_norm(sys)[0] == pytest.approx(ct.linfnorm(sys, tol=1e-12)[0], rel=1e-7)
    # unstable and marginal systems have an infinite norm; a static gain its own
    assert hinf_norm(tf([1.0], [1.0, -1.0]))[0] == math.inf
    assert hinf_norm(tf([1.0], [1.0, 0.0, 1e4]))[0] == math.inf
    assert hinf_norm(tf([3.0], [1.0]))[0] == pytest.approx(3.0)


# ----------------------------------------------------------------------------------------------
# The nu-gap


def test_nugap_published_example():
    # MathWorks' gapmetric example: 1/(s - 0.001) and 1/(s + 0.001), nugap = 0.0020
    gap = nugap(tf([1.0], [1.0, -0.001]), tf([1.0], [1.0, 0.001]))
    assert f"{gap:.2g}" == "0.002"
    assert gap == pytest.approx(0.002 / (1 + 1e-6), rel=1e-9)  # kappa(w) = 0.002 / (w^2 + 1 + 1e-6)


PAIRS = [
    (tf([1.0], [1.0, 1.0]), tf([1.0], [1.0, 2.0])),
    (tf([1.0], [1.0, -1.0]), tf([1.2], [1.0, -1.1])),
    (tf([2.0, 1.0], [1.0, 3.0, 2.0]), tf([1.5], [1.0, 1.0])),
    (second_order(10.0, 0.05), second_order(11.0, 0.02)),
    (tf([1.0], [1.0, 0.0]), tf([1.0], [1.0, 0.01])),
    (tf([1.0, -1.0], [1.0, 2.0, 5.0]), tf([1.0, -1.2], [1.0, 2.5, 5.0])),
]


@pytest.mark.parametrize("P1, P2", PAIRS)
def test_nugap_symmetry_bounds_and_dense_grid(P1, P2):
    gap, omega = nugap(P1, P2, return_frequency=True)
    assert 0.0 <= gap < 1.0
    assert nugap(P2, P1) == pytest.approx(gap, rel=1e-9, abs=1e-14)
    assert nugap(P1, P1) == pytest.approx(0.0, abs=1e-12)
    assert nugap(P2, P2) == pytest.approx(0.0, abs=1e-12)
    assert numeric_winding_condition(P1, P2)
    # independent dense grid (the refined supremum is at least as high, and close)
    num1, den1 = P1.num[0][0], P1.den[0][0]
    num2, den2 = P2.num[0][0], P2.den[0][0]
    w = np.geomspace(1e-4, 1e4, 200001)
    dense = kappa_siso(num1, den1, num2, den2, w)
    assert gap == pytest.approx(dense.max(), rel=1e-6)
    assert gap >= dense.max() * (1 - 1e-12)
    assert chordal_distance(P1, P2, omega) == pytest.approx(gap, rel=1e-12)


def test_nugap_non_minimal_realizations():
    # hidden modes (an uncontrollable undamped mode, an unobservable unstable one) change nothing
    P = ct.ss(tf([1.0], [1.0, 0.2, 1.0]))
    A = scipy.linalg.block_diag(P.A, [[0.0, 5.0], [-5.0, 0.0]], [[0.5, 1.0], [0.0, 0.3]])
    B = np.vstack([P.B, np.zeros((2, 1)), np.ones((2, 1))])
    C = np.hstack([P.C, np.ones((1, 2)), np.zeros((1, 2))])
    hidden = ct.ss(A, B, C, P.D)
    Q = tf([1.2], [1.0, 0.3, 1.1])
    assert nugap(hidden, P) == pytest.approx(0.0, abs=1e-9)
    assert nugap(hidden, Q) == pytest.approx(nugap(P, Q), rel=1e-9)
    assert nugap(Q, hidden) == pytest.approx(nugap(P, Q), rel=1e-9)


def test_nugap_static_gains():
    for k1, k2 in [(1.0, 2.0), (-0.5, 3.0), (0.0, 1e3), (10.0, 10.5)]:
        expected = abs(k1 - k2) / math.sqrt((1 + k1**2) * (1 + k2**2))
        assert nugap(tf([k1], [1.0]), tf([k2], [1.0])) == pytest.approx(expected, rel=1e-12)
    assert nugap(tf([1.0], [1.0]), tf([-1.0], [1.0])) == 1.0  # 1 + k1 k2 = 0


@pytest.mark.parametrize("k1, k2, a", [(1.0, 2.0, 0.5), (1.0, 1.5, 3.0), (0.2, -0.2, 1.0), (3.0, 5.0, -1.0),
                                       (1.0, -1.0, 0.5)])
def test_nugap_first_order_closed_form(k1, k2, a):
    """``P_i = k_i / (s + a)``: kappa^2 = (k2 - k1)^2 x / ((x + k1^2)(x + k2^2)), x = w^2 + a^2.

    ``d/dx`` vanishes at ``x = |k1 k2|``, so the supremum is ``|k2 - k1| / (|k1| + |k2|)``
    at ``w = sqrt(|k1 k2| - a^2)`` if ``|k1 k2| >= a^2``, else at ``w = 0``:
    ``|k2 - k1| |a| / sqrt((a^2 + k1^2)(a^2 + k2^2))``. The zeros of
    ``1 + k1 k2 / (a^2 - s^2)`` are ``+-sqrt(a^2 + k1 k2)``: one in the right half
    plane (the winding condition holds, for either sign of ``a``) unless
    ``k1 k2 < -a^2``, when they are on the imaginary axis and ``kappa`` reaches 1.
    """
    P1, P2 = tf([k1], [1.0, a]), tf([k2], [1.0, a])
    if abs(k1 * k2) >= a * a:
        expected, w_expected = abs(k2 - k1) / (abs(k1) + abs(k2)), math.sqrt(abs(k1 * k2) - a * a)
    else:
        expected, w_expected = abs(k2 - k1) * abs(a) / math.sqrt((a * a + k1 * k1) * (a * a + k2 * k2)), 0.0
    gap, omega = nugap(P1, P2, return_frequency=True)
    assert gap == pytest.approx(expected, rel=1e-10)
    if expected < 1.0:
        assert omega == pytest.approx(w_expected, rel=1e-4, abs=1e-4)
        assert numeric_winding_condition(P1, P2)


def test_nugap_is_one_when_winding_condition_fails():
    # 0.1/(s+1) and 0.1/(s-1): det(I + P2~ P1) = 1 - 0.01/(s+1)^2 has zeros -0.9, -1.1, none in the
    # RHP, while P2 has McMillan degree 1: wno = 0, eta(P1) = 0, eta(P2) = 1, so the sum is -1 != 0.
    # The chordal distance is only 0.2 / (w^2 + 1.01), at most 0.198.
    P1, P2 = tf([0.1], [1.0, 1.0]), tf([0.1], [1.0, -1.0])
    w = np.geomspace(1e-4, 1e4, 100001)
    assert chordal_distance(P1, P2, w).max() == pytest.approx(0.2 / 1.01, rel=1e-6)
    assert nugap(P1, P2) == 1.0
    assert nugap(P2, P1) == 1.0
    gap, omega = nugap(P1, P2, return_frequency=True)
    assert gap == 1.0 and math.isnan(omega)
    assert not numeric_winding_condition(P1, P2)
    assert not numeric_winding_condition(P2, P1)
    # a controller can tell them apart: K = 0 stabilises P1 but not P2
    assert stability_margin(P1, tf([0.0], [1.0])) > 0 and stability_margin(P2, tf([0.0], [1.0])) == 0


def test_nugap_lightly_damped_pair_needs_refinement():
    # zeta = 1e-3 at 1e3 rad/s and 1.002e3 rad/s: resonances 2 rad/s wide, 2 rad/s apart
    zeta, g = 1e-3, 1e-2
    P1, P2 = second_order(1e3, zeta, g), second_order(1.002e3, zeta, g)
    gap, omega = nugap(P1, P2, return_frequency=True)
    w = np.linspace(990.0, 1015.0, 1_000_001)
    dense = kappa_siso(P1.num[0][0], P1.den[0][0], P2.num[0][0], P2.den[0][0], w)
    assert gap == pytest.approx(dense.max(), rel=1e-7)
    assert omega == pytest.approx(w[np.argmax(dense)], abs=1e-3)
    coarse = chordal_distance(P1, P2, np.geomspace(10.0, 1e5, 200)).max()
    assert coarse < 0.2 * gap  # a fixed coarse grid misses the peak altogether
    assert nugap(P2, P1) == pytest.approx(gap, rel=1e-9)


def test_nugap_undamped_plants():
    # poles on the imaginary axis (undamped modes, integrators)
    P1, P2 = second_order(100.0, 0.0), second_order(101.0, 0.0)
    gap, omega = nugap(P1, P2, return_frequency=True)
    w = np.linspace(0.0, 1000.0, 2_000_001)
    w = w[(np.abs(w - 100) > 1e-9) & (np.abs(w - 101) > 1e-9)]
    dense = kappa_siso(P1.num[0][0], P1.den[0][0], P2.num[0][0], P2.den[0][0], w)
    assert 0.0 < gap < 1.0
    assert gap == pytest.approx(dense.max(), rel=1e-6)
    assert nugap(P2, P1) == pytest.approx(gap, rel=1e-9)
    assert nugap(P1, P1) == pytest.approx(0.0, abs=1e-12)
    assert numeric_winding_condition(P1, P2)
    # a blade-like undamped plant: two modes, low gain; against itself and a lightly damped copy
    B1 = second_order(1.2e2, 0.0, 1e-4) + second_order(1.1e3, 0.0, -1e-4)
    B2 = second_order(1.2e2, 1e-3, 1e-4) + second_order(1.1e3, 1e-3, -1e-4)
    assert nugap(B1, B1) == pytest.approx(0.0, abs=1e-12)
    gap_b = nugap(B1, B2)
    assert 0.0 < gap_b < 1.0
    assert nugap(B2, B1) == pytest.approx(gap_b, rel=1e-9)
    # an integrator is close both to a slightly stable and to a slightly unstable pole
    I0 = tf([1.0], [1.0, 0.0])
    for a in (0.01, -0.01):
        Pa = tf([1.0], [1.0, a])
        assert nugap(I0, Pa) == pytest.approx(1 / math.sqrt(1 + 1e4), rel=1e-6)
        assert nugap(Pa, I0) == pytest.approx(nugap(I0, Pa), rel=1e-9)
        assert numeric_winding_condition(I0, Pa) and numeric_winding_condition(Pa, I0)
    assert nugap(tf([1.0], [1.0, 0.0, 0.0]), tf([1.1], [1.0, 0.0, 0.0])) == pytest.approx(0.1 / 2.1, rel=1e-9)


@pytest.mark.parametrize("P1, P2", [
    (second_order(1.0, 0.0), tf([1.0], [1.0, -0.01, 1.0])),      # undamped vs slightly unstable
    (second_order(1.0, 0.0), second_order(1.0, 0.01)),          # undamped vs slightly damped
    (tf([1.0], [1.0, -1.0]), tf([1.0], [1.0, -3.0, 2.0])),      # one vs two unstable poles
    (tf([1.0, 0.0], [1.0, 0.0, 4.0]), tf([1.0], [1.0, 0.5])),
    (tf([0.1], [1.0, 0.0]), tf([0.1], [1.0, 0.0, 1.0])),
])
def test_winding_condition_against_phase_tracking(P1, P2):
    for A, B in ((P1, P2), (P2, P1)):
        gap = nugap(A, B)
        kappa_sup = chordal_distance(A, B, np.geomspace(1e-3, 1e3, 20001)).max()
        if kappa_sup < 0.999:
            assert (gap < 1.0) == numeric_winding_condition(A, B)


def test_nugap_mimo():
    s = ct.tf("s")
    Pa, Pb, Pc = 1 / (s + 1), 1.3 / (s + 1.5), 2 / (s**2 + 0.4 * s + 4)
    D1 = ct.ss(ct.append(ct.ss(Pa), ct.ss(Pc)))
    D2 = ct.ss(ct.append(ct.ss(Pb), ct.ss(Pc)))
    gap = nugap(D1, D2)
    assert gap == pytest.approx(nugap(Pa, Pb), rel=1e-8)
    assert nugap(D2, D1) == pytest.approx(gap, rel=1e-8)
    assert nugap(D1, D1) == pytest.approx(0.0, abs=1e-12)
    # the winding condition of a diagonal pair fails if it fails in one channel
    Fa, Fb = tf([0.1], [1.0, 1.0]), tf([0.1], [1.0, -1.0])
    assert nugap(ct.append(ct.ss(Fa), ct.ss(Pc)), ct.append(ct.ss(Fb), ct.ss(Pc))) == 1.0
    # a coupled 2x2 pair against the explicit formula on a dense grid
    P1 = ct.ss(ct.tf([[[1.0], [0.5]], [[0.2], [2.0]]], [[[1.0, 1.0], [1.0, 2.0]], [[1.0, 3.0], [1.0, 1.0]]]))
    P2 = ct.ss(ct.tf([[[1.1], [0.4]], [[0.3], [1.8]]], [[[1.0, 1.2], [1.0, 2.0]], [[1.0, 2.5], [1.0, 0.9]]]))
    gap, omega = nugap(P1, P2, return_frequency=True)
    assert 0.0 < gap < 1.0
    assert nugap(P2, P1) == pytest.approx(gap, rel=1e-8)
    w = np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 20001)])
    dense = kappa_explicit(freqresp(P1, 1j * w), freqresp(P2, 1j * w))
    assert gap == pytest.approx(dense.max(), rel=1e-6)
    assert numeric_winding_condition(P1, P2)
    # delta_nu(P1^T, P2^T) = delta_nu(P1, P2); a non-square (2 x 1) pair against the explicit formula
    transpose = lambda P: ct.ss(P.A.T, P.C.T, P.B.T, P.D.T)  # noqa: E731
    assert nugap(transpose(P1), transpose(P2)) == pytest.approx(gap, rel=1e-8)
    T1 = ct.ss(ct.tf([[[1.0]], [[2.0, 1.0]]], [[[1.0, 1.0]], [[1.0, 3.0, 1.0]]]))
    T2 = ct.ss(ct.tf([[[1.1]], [[2.0, 0.8]]], [[[1.0, 1.2]], [[1.0, 3.0, 1.3]]]))
    dense = kappa_explicit(freqresp(T1, 1j * w), freqresp(T2, 1j * w))
    assert nugap(T1, T2) == pytest.approx(dense.max(), rel=1e-6)
    assert nugap(T2, T1) == pytest.approx(nugap(T1, T2), rel=1e-8)
    assert nugap(transpose(T1), transpose(T2)) == pytest.approx(nugap(T1, T2), rel=1e-8)


def test_sampled_plants_inside_the_margin_are_stabilised():
    rng = np.random.default_rng(7)
    # an unstable plant under unit feedback, and a lightly damped mode under velocity feedback
    cases = [
        (tf([4.0], [1.0, -0.001]), tf([1.0], [1.0]),
         lambda: (tf([4.0 * rng.uniform(0.3, 3.0)], [rng.uniform(0.0, 0.6), 1.0])
                  * tf([1.0], [1.0, rng.uniform(-3, 3)]))),
        (second_order(1.0, 0.01), tf([1.0, 0.0], [1.0, 1.0]),
         lambda: second_order(rng.uniform(0.8, 1.25), rng.uniform(-0.01, 0.05), rng.uniform(0.7, 1.4))),
    ]
    for P0, K, draw in cases:
        b = stability_margin(P0, K)
        assert b > 0.0
        inside = outside = 0
        for _ in range(25):
            P = draw()
            result = robustly_stable(P0, P, K)
            assert result.margin == pytest.approx(b)
            assert result.robust == (result.gap < b)
            if result.robust:
                inside += 1
                assert closed_loop_stable(P, K)
                assert stability_margin(P, K) > 0.0
            else:
                outside += 1
        assert inside >= 5 and outside >= 3


def test_docstring_examples():
    import importlib

    for name in ("sawblade.lti.norms", "sawblade.robust.margin", "sawblade.robust.nugap", "sawblade.robust.gap"):
        module = importlib.import_module(name)
        result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert result.failed == 0 and result.attempted > 0, module.__name__


def test_exported():
    assert sb.nugap is nugap
    assert sb.stability_margin is stability_margin


# ----------------------------------------------------------------------------------------------
# The fast (modal) route of the H-infinity norm against the full route


def structure(modes=60, outputs=3, inputs=2, zeta=0.005, seed=5, collocated=False):
    """A lightly damped structure in physical coordinates [q, q'] (non-diagonal mass), 1e2-1e4 rad/s.

    ``collocated``: the outputs are the displacements where the forces act (``outputs = inputs``).
    """
    rng = np.random.default_rng(seed)
    w = np.geomspace(1e2, 1e4, modes)
    P = rng.standard_normal((modes, modes))
    M = np.eye(modes) + 0.1 * P @ P.T / modes
    Lm = np.linalg.cholesky(M)
    Q, _ = np.linalg.qr(rng.standard_normal((modes, modes)))
    K = Lm @ Q @ np.diag(w**2) @ Q.T @ Lm.T
    Cd = Lm @ Q @ np.diag(2 * zeta * w) @ Q.T @ Lm.T
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((modes, modes)), np.eye(modes)], [-Mi @ K, -Mi @ Cd]])
    F = rng.standard_normal((modes, inputs))
    B = np.vstack([np.zeros((modes, inputs)), Mi @ F])
    C = 1e-4 * np.hstack([F.T if collocated else rng.standard_normal((outputs, modes)), np.zeros((outputs, modes))])
    D = 1e-6 * rng.standard_normal((outputs, inputs))
    return A, B, C, D


def dense_sigma_max(A, B, C, D, w, chunk=100):
    """sigma_max(C (j w I - A)^-1 B + D) by stacked LU solves on the realization as given."""
    n = A.shape[0]
    out = []
    for i in range(0, len(w), chunk):
        s = 1j * np.asarray(w[i:i + chunk])
        X = np.linalg.solve(s[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (s.size,) + B.shape))
        out.append(np.linalg.svd(C @ X + D, compute_uv=False)[:, 0])
    return np.concatenate(out)


@pytest.fixture
def full_route_calls(monkeypatch):
    """The starts handed to the full (Schur) route, recorded."""
    calls = []
    original = norms._hinf_schur

    def spy(*args, **kwargs):
        calls.append(kwargs.get("start"))
        return original(*args, **kwargs)

    monkeypatch.setattr(norms, "_hinf_schur", spy)
    return calls


def test_hinf_fast_route_large_lightly_damped_mimo(full_route_calls):
    """100 states, 3 x 2, 0.5 % damping: the modal route alone, against a dense sweep, AB13DD
    and the full route."""
    A, B, C, D = structure(modes=50)
    norm, omega = hinf_norm(ct.ss(A, B, C, D))
    assert full_route_calls == []  # certified by the modal route
    assert ModalResponse.of(*balance(A, B, C), D) is not None
    # a dense sweep (LU solves) through every resonance: nothing above the norm; attained at omega
    lam = np.linalg.eigvals(A)
    w = np.unique((np.abs(lam.imag)[:, None] + np.abs(lam.real)[:, None] * np.linspace(-3, 3, 13)).ravel())
    assert dense_sigma_max(A, B, C, D, w).max() <= norm * (1 + 1e-12)
    fine = dense_sigma_max(A, B, C, D, np.linspace(omega * (1 - 1e-5), omega * (1 + 1e-5), 401))
    assert norm == pytest.approx(fine.max(), rel=1e-9)
    assert norm <= fine.max() * (1 + 1e-12)
    # SLICOT's AB13DD and the full route (Hamiltonian iteration, Schur sweep, AB13DD)
    assert norm == pytest.approx(ct.linfnorm(ct.ss(A, B, C, D), tol=1e-12)[0], rel=1e-8)
    full, w_full = norms._hinf_schur(A, B, C, D)
    assert norm == pytest.approx(full, rel=1e-9)
    assert omega == pytest.approx(w_full, rel=1e-5)


def test_hinf_norm_on_given_eigenvectors_equals_the_dense_route(full_route_calls):
    """hinf_norm_matrices(eigenvectors=...): eigenvectors of A in its own (unscaled) states, columns of any
    length, give the dense route's norm (certified on A as ever); eigenvectors that are not A's are caught."""
    A, B, C, D = structure(modes=20, seed=4)
    A = A * np.geomspace(1e-2, 1e2, A.shape[0])[None, :] / np.geomspace(1e-2, 1e2, A.shape[0])[:, None]
    dense = norms.hinf_norm_matrices(A, B, C, D)
    lam, V = np.linalg.eig(A)
    V = V * np.geomspace(1.0, 1e3, V.shape[1])[None, :]
    given = norms.hinf_norm_matrices(A, B, C, D, eigenvectors=(lam, V))
    assert full_route_calls == []
    assert given[0] == pytest.approx(dense[0], rel=1e-12) and given[1] == pytest.approx(dense[1], rel=1e-6)
    rng = np.random.default_rng(0)   # eigenvectors of another matrix: the sweep is wrong, the norm is not
    wrong = norms.hinf_norm_matrices(A, B, C, D, eigenvectors=(lam, V + 1e-3 * rng.standard_normal(V.shape)))
    assert wrong[0] == pytest.approx(dense[0], rel=1e-8)


def test_hinf_fast_route_is_certified_not_trusted(monkeypatch, full_route_calls):
    """A sweep that returns a low peak: the Hamiltonian test finds a singular value above it
    and the full route, started from the higher value it found, gets the norm."""
    A, B, C, D = structure(modes=20, seed=2)
    expected = ct.linfnorm(ct.ss(A, B, C, D), tol=1e-12)[0]
    original = norms.maximise

    missed = []

    def low(f, grid, **kwargs):  # the modal route's sweep lands a little off its peak
        value, omega = original(f, grid, **kwargs)
        if not full_route_calls:
            omega *= 1 + 5e-3
            value = float(f(np.array([omega]))[0])
            missed.append(value)
        return value, omega

    monkeypatch.setattr(norms, "maximise", low)
    fast = norms._hinf_modal(A, B, C, D, 1e-8)
    assert fast is not None and fast[0] is False
    assert missed[0] < 0.99 * expected
    assert missed[0] * (1 + 2e-8) < fast[1] <= expected * (1 + 1e-12)  # a higher value, handed on
    assert dense_sigma_max(A, B, C, D, [fast[2]])[0] == pytest.approx(fast[1], rel=1e-10)
    norm, _ = hinf_norm(ct.ss(A, B, C, D))
    assert len(full_route_calls) == 1 and full_route_calls[0] is not None
    assert norm == pytest.approx(expected, rel=1e-8)


def test_hinf_falls_back_on_ill_conditioned_modes(full_route_calls):
    """Three nearly equal lightly damped pairs in series (a near-Jordan chain, eigenvector
    condition number ~1e14): the modal form is refused, the full route answers."""
    w0, zeta, eps = 100.0, 0.02, 1e-7
    block = np.array([[-zeta * w0, w0], [-w0, -zeta * w0]])
    A = np.zeros((6, 6))
    for i in range(3):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = block * (1 + eps * i)
        if i:
            A[2 * i - 2:2 * i, 2 * i:2 * i + 2] = w0 * np.eye(2)
    B = np.vstack([np.zeros((4, 2)), w0 * np.eye(2)])
    C = np.hstack([np.eye(2), np.zeros((2, 4))])
    D = np.zeros((2, 2))
    lam, V = scipy.linalg.eig(balance(A, B, C)[0])
    assert np.linalg.cond(V) > 1e10
    assert ModalResponse.of(*balance(A, B, C), D) is None
    norm, omega = hinf_norm(ct.ss(A, B, C, D))
    assert full_route_calls == [None]
    assert norm == pytest.approx(ct.linfnorm(ct.ss(A, B, C, D), tol=1e-12)[0], rel=1e-8)
    fine = dense_sigma_max(A, B, C, D, np.linspace(omega * (1 - 1e-3), omega * (1 + 1e-3), 2001))
    assert norm == pytest.approx(fine.max(), rel=1e-8)


def test_stability_margin_of_a_large_loop_by_both_routes(full_route_calls):
    """b(P, K) of a collocated 60-mode structure (unit static gain) under rolled-off velocity
    feedback, a 121-state loop: modal route vs full route and AB13DD."""
    A, B, C, D = structure(modes=60, outputs=1, inputs=1, seed=11, collocated=True)
    P = ct.ss(A, B, C, 0 * D)
    P = ct.ss(A, B, C / abs(complex(P(0))), 0 * D)
    K = ct.ss(ct.tf([1e-3, 0.0], [1.0 / 3e3, 1.0]))
    b = stability_margin(P, K)
    assert full_route_calls == []
    assert 0.05 < b < 1.0
    loop = loop_matrices(P, K, -1)
    full, _ = norms._hinf_schur(*loop)
    assert b == pytest.approx(1.0 / full, rel=1e-9)
    assert b == pytest.approx(1.0 / ct.linfnorm(ct.ss(*loop), tol=1e-12)[0], rel=1e-8)


def test_maximise_keeps_the_highest_of_close_and_narrow_peaks():
    """The pruned polishing: a narrow resonance beside broader, nearly as high ones, and a flat tail.

    ``f`` is a sum of resonance magnitudes ``h / sqrt(1 + ((w - w0) / s)^2)``; the highest peak (h = 3,
    half-width 1e-3 at w0 = 50) stands next to one of h = 2.9 at 50.01 and a broad one of h = 2.95. The
    grid knows the resonances only as poles, as the library's sweeps do.
    """
    peaks = [(3.0, 50.0, 1e-3), (2.9, 50.01, 1e-3), (2.95, 7.0, 1.0)]

    def f(w):
        w = np.asarray(w, dtype=float)
        return sum(h / np.sqrt(1.0 + ((w - w0) / s) ** 2) for h, w0, s in peaks)

    poles = np.array([complex(-s, w0) for _, w0, s in peaks])
    value, omega = norms.maximise(f, sweep_grid(poles, points_per_decade=20, offsets=(-2, -0.5, 0.5, 2)))
    dense = np.linspace(49.99, 50.02, 3_000_001)
    best = float(np.max(f(dense)))
    assert value >= best * (1 - 1e-12)
    assert abs(omega - dense[np.argmax(f(dense))]) < 1e-6


def lossless(modes=20, gain=0.7, seed=3, zeta=(3e-7, 9e-7)):
    """``gain (1 - B^T (sI - A)^-1 B)`` with ``A + A^T = -B B^T``: all-pass, lightly damped pairs."""
    rng = np.random.default_rng(seed)
    w = np.geomspace(300.0, 3000.0, modes)
    z = rng.uniform(*zeta, modes)
    n = 2 * modes
    A, B = np.zeros((n, n)), np.zeros((n, 1))
    for k in range(modes):
        A[2 * k, 2 * k + 1], A[2 * k + 1, 2 * k] = w[k], -w[k]
        B[2 * k, 0] = math.sqrt(4 * z[k] * w[k])  # the pair's real part is -|B_k|^2 / 4
    return A - 0.5 * B @ B.T, B, -gain * B.T, gain * np.eye(1)


def test_hinf_of_an_all_pass_system():
    """Flat at 0.7 to rounding, with 40 Hamiltonian eigenvalues near the axis: every method agrees."""
    A, B, C, D = lossless()
    w = np.geomspace(10.0, 1e5, 2001)
    assert np.allclose(dense_sigma_max(A, B, C, D, w), 0.7, rtol=1e-9)
    for method in ("auto", "full"):
        assert norms.hinf_norm_matrices(A, B, C, D, method=method)[0] == pytest.approx(0.7, rel=2e-8)


def test_hinf_methods(full_route_calls):
    A, B, C, D = structure(modes=10, seed=4)
    auto = norms.hinf_norm_matrices(A, B, C, D)
    assert norms.hinf_norm_matrices(A, B, C, D, method="modal") == auto and not full_route_calls
    assert norms.hinf_norm_matrices(A, B, C, D, method="full")[0] == pytest.approx(auto[0], rel=2e-8)
    assert len(full_route_calls) == 1
    with pytest.raises(sb.NumericalError, match="modal route"):
        norms.hinf_norm_matrices(-A, B, C, D, method="modal")  # unstable
    with pytest.raises(ValueError, match="method"):
        norms.hinf_norm_matrices(A, B, C, D, method="dense")
