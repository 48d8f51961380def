"""The gap metric: sawblade.gap and sawblade.robust.directed_gap, and the appendix C example.

Every number is checked by an independent route: the chordal distance of static
gains and the principal angles of static graphs, a closed form derived here for
first-order plants, a direct minimisation of ||G1 - G2 Q|| over a
finite-dimensional family of stable Q (upper bounds that converge to the value),
a maximum-modulus lower bound, the nu-gap (a lower bound), dense frequency grids
evaluated from the transfer-function coefficients, and closed-loop poles.
"""

import math

import control as ct
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import sawblade as sb
from sawblade import robust
from sawblade.robust import DirectedGap, directed_gap, gap, nugap, stability_margin

from example_runner import run
from test_robust import freqresp, numeric_winding_condition


def tf(num, den):
    return ct.tf(num, den)


def second_order(wn, zeta, gain=1.0):
    return tf([gain * wn**2], [1.0, 2.0 * zeta * wn, wn**2])


def chordal(k1, k2):
    return abs(k1 - k2) / math.sqrt((1 + k1**2) * (1 + k2**2))


def closed_loop_stable(P, K):
    """Poles of the loop ``u = -K y`` from the state-space matrices."""
    cl = ct.feedback(ct.ss(P), ct.ss(K), sign=-1)
    return bool(np.all(np.real(cl.poles()) < 0))


# ----------------------------------------------------------------------------------------------
# First-order plants: a closed form and a direct minimisation


def first_order_graph(k, a, s):
    """``[M; N](s)`` of ``k / (s + a)``: ``M = (s + a) / (s + beta)``, ``N = k / (s + beta)``."""
    beta = math.hypot(a, k)
    return np.stack([(s + a) / (s + beta), k / (s + beta) * np.ones_like(s)], -1)


def first_order_directed_gap(k1, a1, k2, a2):
    """``delta(k1 / (s + a1), k2 / (s + a2))``, derived here.

    With ``beta_i = sqrt(a_i^2 + k_i^2)`` the normalised graph symbols are
    ``[(s + a_i); k_i] / (s + beta_i)``. Then ``Psi = M2 N1 - N2 M1 =
    ((k1 - k2) s + c) / ((s + beta1)(s + beta2))``, ``c = k1 a2 - k2 a1``, and
    ``R = M2^~ M1 + N2^~ N1`` has one antistable pole, at ``s = beta2``, with
    residue ``-rho / (beta1 + beta2)``, ``rho = (a2 - beta2)(beta2 + a1) + k1 k2``.
    The outer factor of ``gamma^2 - Psi^~ Psi`` is
    ``Phi = gamma (s + z1)(s + z2) / ((s + beta1)(s + beta2))`` with
    ``z1 z2 = pi = sqrt(beta1^2 beta2^2 - c^2 / gamma^2)`` and
    ``z1 + z2 = sigma = sqrt(beta1^2 + beta2^2 - (k1 - k2)^2 / gamma^2 + 2 pi)``.
    The antistable part of ``R Phi^-1`` is ``r / (s - beta2)``, of Hankel norm
    ``|r| / (2 beta2) = |rho| / (gamma (beta2^2 + beta2 sigma + pi))``, and
    ``gamma`` is achievable iff that is below 1 (and ``gamma > ||Psi||``).
    """
    b1, b2 = math.hypot(a1, k1), math.hypot(a2, k2)
    c, d = k1 * a2 - k2 * a1, (k1 - k2) ** 2
    # ||Psi||^2 = max over x = omega^2 >= 0 of (d x + c^2) / ((x + b1^2)(x + b2^2));
    # stationary points: d x^2 + 2 c^2 x + c^2 (b1^2 + b2^2) - d b1^2 b2^2 = 0
    xs = [0.0] + [x.real for x in np.roots([d, 2 * c * c, c * c * (b1**2 + b2**2) - d * b1**2 * b2**2])
                  if abs(x.imag) < 1e-12 and x.real > 0] if d > 0 else [0.0]
    psi = max(math.sqrt((d * x + c * c) / ((x + b1**2) * (x + b2**2))) for x in xs)
    rho = abs((a2 - b2) * (b2 + a1) + k1 * k2)

    def excess(g):
        pi = math.sqrt(max(b1**2 * b2**2 - c * c / g**2, 0.0))
        sigma = math.sqrt(max(b1**2 + b2**2 - d / g**2 + 2 * pi, 0.0))
        return g * (b2**2 + b2 * sigma + pi) - rho

    if excess(psi) >= 0:
        return psi
    if excess(1.0) <= 0:
        return 1.0
    return scipy.optimize.brentq(excess, psi, 1.0, xtol=1e-15, rtol=1e-15)


def minimised_upper_bound(k1, a1, k2, a2, degree, iterations=400, points=512):
    """``max_omega ||G1 - G2 Q||`` for ``Q = sum_k c_k ((alpha - s) / (alpha + s))^k``, ``k <= degree``.

    Every such ``Q`` is stable, so each value bounds the directed gap from above.
    On ``omega = alpha tan(theta / 2)`` the basis is ``exp(-i k theta)``; the real
    ``c_k`` minimise the largest residual on a grid by Lawson's iteratively
    reweighted least squares, and the bound is evaluated on a grid 200 times denser.
    """
    alpha = math.hypot(a1, k1)
    theta = (np.arange(points) + 0.5) * np.pi / points
    s = 1j * alpha * np.tan(theta / 2)
    G1, G2 = first_order_graph(k1, a1, s), first_order_graph(k2, a2, s)
    A = G2[:, :, None] * (np.exp(-1j * theta)[:, None] ** np.arange(degree + 1))[:, None, :]
    Ar, br = np.concatenate([A.real, A.imag], 1), np.concatenate([G1.real, G1.imag], 1)
    weights, best = np.full(points, 1.0 / points), (np.inf, None)
    for _ in range(iterations):
        sw = np.sqrt(weights)
        c = np.linalg.lstsq((Ar * sw[:, None, None]).reshape(-1, degree + 1), (br * sw[:, None]).reshape(-1),
                            rcond=None)[0]
        r = np.linalg.norm(br - Ar @ c, axis=1)
        if r.max() < best[0]:
            best = (r.max(), c)
        weights = weights * r / np.sum(weights * r)
    theta = np.linspace(0.0, np.pi, 200 * points, endpoint=False)
    s = 1j * alpha * np.tan(theta / 2)
    q = (np.exp(-1j * theta)[:, None] ** np.arange(degree + 1)) @ best[1]
    return float(np.linalg.norm(first_order_graph(k1, a1, s) - first_order_graph(k2, a2, s) * q[:, None],
                                axis=1).max())


FIRST_ORDER = [
    (1.0, 1.0, 2.0, 1.0),        # same pole: the gap is the nu-gap
    (1.0, 1.0, 1.0, 2.0),
    (3.0, 0.5, 1.0, 2.0),
    (1.0, 0.1, 3.0, -0.2),       # stable against unstable: the gap exceeds the nu-gap
    (4.0, -0.001, 4.2, -0.002),  # Vinnicombe's unstable example
    (1.0, 0.001, 1.0, -0.001),
    (5.0, 1.0, 1.0, -3.0),       # close to 1
    (1.0, 0.0, 2.0, 0.0),        # integrators
    (0.1, 1.0, 0.1, -1.0),       # the nu-gap is 1: one directed gap is 1, the other is not
]


@pytest.mark.parametrize("k1, a1, k2, a2", FIRST_ORDER)
def test_first_order_closed_form(k1, a1, k2, a2):
    P1, P2 = tf([k1], [1.0, a1]), tf([k2], [1.0, a2])
    for (A, B), (ka, aa, kb, ab) in (((P1, P2), (k1, a1, k2, a2)), ((P2, P1), (k2, a2, k1, a1))):
        exact = first_order_directed_gap(ka, aa, kb, ab)
        res = directed_gap(A, B, full_output=True)
        assert isinstance(res, DirectedGap)
        assert res.value == pytest.approx(exact, rel=2e-7, abs=1e-10)  # bisection to ~1e-8, Q near-optimal
        assert res.lower <= exact * (1 + 1e-12) <= res.value * (1 + 1e-9)
    assert gap(P1, P2) == pytest.approx(max(first_order_directed_gap(k1, a1, k2, a2),
                                            first_order_directed_gap(k2, a2, k1, a1)), rel=2e-7, abs=1e-10)


def test_gap_exceeds_the_nu_gap_on_a_first_order_pair():
    P1, P2 = tf([1.0], [1.0, 0.1]), tf([3.0], [1.0, -0.2])
    assert gap(P1, P2) == pytest.approx(0.5093399751, rel=1e-8)
    assert nugap(P1, P2) == pytest.approx(0.5038235459, rel=1e-8)


@pytest.mark.parametrize("k1, a1, k2, a2", [(1.0, 0.1, 3.0, -0.2), (3.0, 0.5, 1.0, 2.0), (0.1, -1.0, 0.1, 1.0)])
def test_direct_minimisation_converges_to_the_directed_gap(k1, a1, k2, a2):
    value = directed_gap(tf([k1], [1.0, a1]), tf([k2], [1.0, a2]))
    bounds = [minimised_upper_bound(k1, a1, k2, a2, degree) for degree in (0, 1, 2, 4)]
    assert min(bounds) >= value * (1 - 3e-8)       # no stable Q does better
    assert min(bounds) <= value * (1 + 1e-6)       # and a Q of low degree is about as good
    assert bounds[0] >= min(bounds)


def test_returned_q_is_stable_and_attains_the_value():
    w = np.concatenate([[0.0], np.geomspace(1e-4, 1e4, 40001)])
    for k1, a1, k2, a2 in [(1.0, 0.1, 3.0, -0.2), (4.0, -0.001, 4.2, -0.002), (0.1, -1.0, 0.1, 1.0)]:
        res = directed_gap(tf([k1], [1.0, a1]), tf([k2], [1.0, a2]), full_output=True)
        Q = res.Q
        assert Q.ninputs == Q.noutputs == 1
        assert Q.nstates == 0 or np.max(np.real(np.linalg.eigvals(Q.A))) < 0
        q = freqresp(Q, 1j * w)[:, 0, 0]
        err = first_order_graph(k1, a1, 1j * w) - first_order_graph(k2, a2, 1j * w) * q[:, None]
        dense = np.linalg.norm(err, axis=1).max()
        assert dense <= res.value * (1 + 1e-9)
        assert dense >= res.value * (1 - 1e-6)


def test_the_nu_gap_is_one_where_one_directed_gap_is_not():
    P1, P2 = tf([0.1], [1.0, 1.0]), tf([0.1], [1.0, -1.0])
    assert not numeric_winding_condition(P1, P2)
    assert nugap(P1, P2) == 1.0
    # pointwise chordal distance 0.2 / (omega^2 + 1.01), at most 0.2 / 1.01
    w = np.geomspace(1e-6, 1e3, 20001)
    s = 1j * w
    kappa = np.abs(0.1 / (s + 1) - 0.1 / (s - 1)) / np.sqrt((1 + np.abs(0.1 / (s + 1)) ** 2)
                                                           * (1 + np.abs(0.1 / (s - 1)) ** 2))
    assert kappa.max() == pytest.approx(0.2 / 1.01, rel=1e-9)
    # delta(P2, P1) is that supremum (Q = (s - 1) / (s + 1) up to the factor's normalisation);
    # delta(P1, P2) is 1: at s = 1, M2 = 0, so ||G1 - G2 Q|| >= |M1(1)| = 2 / (1 + sqrt(1.01))
    assert directed_gap(P2, P1) == pytest.approx(0.2 / 1.01, rel=5e-8)
    assert directed_gap(P1, P2) >= 2 / (1 + math.sqrt(1.01))
    assert directed_gap(P1, P2) == 1.0
    assert gap(P1, P2) == 1.0


# ----------------------------------------------------------------------------------------------
# Static gains, identity, symmetry, bounds


@pytest.mark.parametrize("k1, k2", [(2.0, 3.0), (0.0, 1.0), (-1.0, 1.0), (0.5, -2.0), (10.0, 11.0), (1e-3, 0.0)])
def test_static_gains_are_at_the_chordal_distance(k1, k2):
    expected = chordal(k1, k2)
    assert gap(k1, k2) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert directed_gap(k1, k2) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert gap(tf([k1], [1.0]), tf([k2], [1.0])) == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_static_mimo_gains_are_at_the_largest_principal_angle():
    rng = np.random.default_rng(3)
    for _ in range(3):
        K1, K2 = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
        angle = scipy.linalg.subspace_angles(np.vstack([np.eye(3), K1]), np.vstack([np.eye(3), K2])).max()
        assert gap(K1, K2) == pytest.approx(math.sin(angle), rel=1e-9)


def mimo_plant(seed, unstable=False, perturbation=0.0):
    """A 2 x 2 plant of order 3 with a feedthrough; ``perturbation`` scales random changes of its matrices."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(3, 3)) - (0.0 if unstable else 3.0) * np.eye(3)
    B, C, D = rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), 0.3 * rng.normal(size=(2, 2))
    if perturbation:
        rng = np.random.default_rng(seed + 100)
        A, B, C, D = (M + perturbation * rng.normal(size=M.shape) for M in (A, B, C, D))
    return ct.ss(A, B, C, D)


PLANTS = [
    tf([1.0], [1.0, 1.0]),
    tf([4.0], [1.0, -0.001]),
    tf([1.0, 2.0], [1.0, 0.0, 0.0]),                      # double integrator with a zero
    second_order(1.0, 0.01),
    second_order(100.0, 0.001, 1e-4),                      # a blade-like mode: 100 rad/s, compliance 1e-4
    tf([1.0, -1.0], [1.0, 3.0, 2.0]),                      # non-minimum phase
    mimo_plant(1),
    mimo_plant(2, unstable=True),
]


@pytest.mark.parametrize("P", PLANTS)
def test_gap_of_a_plant_with_itself_is_zero(P):
    assert 0.0 <= gap(P, P) < 1e-8


def test_gap_ignores_hidden_modes():
    P = tf([1.0], [1.0, 1.0])
    hidden = ct.ss(np.diag([-1.0, -5.0]), [[1.0], [0.0]], [[1.0, 1.0]], [[0.0]])  # mode -5 uncontrollable
    assert gap(P, hidden) < 1e-8


PAIRS = [
    (second_order(1.0, 0.01), second_order(1.05, 0.01)),             # lightly damped, shifted
    (second_order(1.0, 0.01), second_order(1.0, 0.02, 1.2)),
    (second_order(100.0, 0.002, 1e-4), second_order(102.0, 0.002, 1.1e-4)),
    (tf([4.0], [1.0, -0.001]), tf([4.2], [1.0, -0.002])),
    (tf([1.0], [1.0, 0.0]), tf([1.0], [1.0, 0.5])),                 # integrator
    (tf([1.0, -1.0], [1.0, 3.0, 2.0]), tf([1.0, -1.2], [1.0, 2.5, 2.0])),
    (mimo_plant(1), mimo_plant(1, perturbation=0.2)),
    (mimo_plant(2, unstable=True), mimo_plant(2, unstable=True, perturbation=0.1)),
    (mimo_plant(6, unstable=True), mimo_plant(6, unstable=True, perturbation=0.3)),
]


@pytest.mark.parametrize("P1, P2", PAIRS)
def test_symmetric_bounded_and_above_the_nu_gap(P1, P2):
    g12 = directed_gap(P1, P2)
    g21 = directed_gap(P2, P1)
    g = gap(P1, P2)
    assert 0.0 <= g <= 1.0
    assert g == pytest.approx(max(g12, g21), rel=1e-12)
    assert gap(P2, P1) == pytest.approx(g, rel=1e-7)
    assert nugap(P1, P2) <= g * (1 + 1e-7)
    if g < 1.0:  # Georgiou and Smith: below 1 the two directed gaps coincide
        assert g12 == pytest.approx(g21, rel=1e-6)


def test_mimo_diagonal_pair_rotated():
    """``gap(U diag(p, q) V, U diag(p', q') V)`` with rotations U, V is the larger channel gap."""

    def rotation(t):
        return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])

    U, V = rotation(0.7), rotation(-1.1)

    def plant(p, q):
        d = ct.ss(ct.append(ct.ss(p), ct.ss(q)))
        return ct.ss(d.A, d.B @ V, U @ d.C, U @ d.D @ V)

    P1 = plant(tf([3.0], [1.0, 0.5]), tf([1.0], [1.0, 0.1]))
    P2 = plant(tf([1.0], [1.0, 2.0]), tf([3.0], [1.0, -0.2]))
    channels = [first_order_directed_gap(3.0, 0.5, 1.0, 2.0), first_order_directed_gap(1.0, 0.1, 3.0, -0.2)]
    assert directed_gap(P1, P2) == pytest.approx(max(channels), rel=5e-8)


def test_input_checks():
    with pytest.raises(ValueError, match="as many outputs and as many inputs"):
        gap(tf([1.0], [1.0, 1.0]), mimo_plant(1))
    with pytest.raises(ValueError, match="tol"):
        directed_gap(1.0, 2.0, tol=0.0)
    with pytest.raises(ValueError, match="discrete-time"):
        gap(ct.tf([1.0], [1.0, 0.5], 0.1), ct.tf([1.0], [1.0, 0.4], 0.1))


# ----------------------------------------------------------------------------------------------
# Robust stability in the gap


def test_controllers_with_margin_above_the_gap_stabilise():
    """Any ``K`` with ``b(P1, K) > gap(P1, P2)`` stabilises ``P2`` (Georgiou and Smith 1990)."""
    rng = np.random.default_rng(11)
    cases = [
        (tf([4.0], [1.0, -0.001]), tf([1.0], [1.0]),
         lambda: (tf([4.0 * rng.uniform(0.2, 5.0)], [rng.uniform(0.0, 1.0), 1.0])
                  * tf([1.0], [1.0, rng.uniform(-4.0, 4.0)]))),
        (second_order(1.0, 0.01), tf([1.0, 0.0], [1.0, 1.0]),
         lambda: second_order(rng.uniform(0.8, 1.25), rng.uniform(-0.01, 0.05), rng.uniform(0.7, 1.4))),
    ]
    for P1, K, draw in cases:
        b = stability_margin(P1, K)
        assert b > 0.0
        inside = outside = 0
        for _ in range(12):
            P2 = draw()
            g = gap(P1, P2)
            if g < b:
                inside += 1
                assert closed_loop_stable(P2, K)
                assert nugap(P1, P2) < b  # the nu-gap test, weaker in its hypothesis, agrees
            else:
                outside += 1
        assert inside >= 3 and outside >= 2


# ----------------------------------------------------------------------------------------------
# Appendix C: the two-cart benchmark


def cart_response(w, k=1.0, m1=1.0, m2=1.0):
    s = 1j * np.asarray(w)
    return k / (s**2 * (m1 * m2 * s**2 + k * (m1 + m2)))


def dense_chordal_sup(p1, p2):
    """Largest chordal distance on a dense grid through 0.3-3 rad/s (where the modes are)."""
    w = np.linspace(0.3, 3.0, 2_000_001)
    a, b = cart_response(w, **p1), cart_response(w, **p2)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.abs(a - b) / np.sqrt((1 + np.abs(a) ** 2) * (1 + np.abs(b) ** 2))
    return float(np.nanmax(kappa))


@pytest.fixture(scope="module")
def carts():
    return run("appendix_c_two_carts")


def test_two_cart_tables_structure(carts):
    assert set(carts) == {"I", "II", "III"}
    for name, r in carts.items():
        nu, g, b = (np.array(r[key]) for key in ("nugap", "gap", "margin"))
        stable, predicted = np.array(r["stable"]), np.array(r["predicted"])
        n = len(r["labels"])
        assert nu.shape == g.shape == b.shape == (n, n), name
        assert np.allclose(nu, nu.T) and np.allclose(g, g.T, rtol=0, atol=1e-7), name
        assert np.all(np.diag(nu) == 0) and np.all(np.diag(g) < 1e-8), name
        assert np.all((0 <= nu) & (nu <= 1) & (g <= 1)), name
        assert np.all(nu <= g + 1e-7), name
        assert np.all(np.diag(stable)) and np.all(np.diag(predicted)), name  # K_j stabilises G_j
        assert np.all(stable[predicted]), name                               # the guarantee
        assert not np.any(np.array(r["predicted_by_gap"]) & ~predicted), name
        assert np.all(b[predicted] >= np.array(r["margin_bound"])[predicted] - 1e-6), name
        assert np.all((b > 0) == stable), name
        assert all(0.15 < x < 0.35 for x in r["design_margin"]), name
        assert r["nugap_asymmetry"] < 1e-3, name


def test_two_cart_specific_numbers(carts):
    one = {"k": 1.0, "m1": 1.0, "m2": 1.0}
    I, II = carts["I"], carts["II"]
    # Example I, k = 1 against k = 1.25: the winding condition holds, the nu-gap is the chordal supremum
    i, j = I["labels"].index("k=1"), I["labels"].index("k=1.25")
    dense = dense_chordal_sup(one, {**one, "k": 1.25})
    assert I["nugap"][i][j] == pytest.approx(dense, rel=1e-7)
    assert I["nugap"][i][j] == pytest.approx(0.8210258, abs=1e-7)
    assert I["gap"][i][j] >= dense * (1 - 1e-9)
    assert numeric_winding_condition(ct.tf([1.0], [1.0, 0.0, 2.0, 0.0, 0.0]), ct.tf([1.25], [1.0, 0.0, 2.5, 0.0, 0.0]))
    # k = 0.5 against k = 1: P1 P2 = -1 at a frequency between the two modes, where the graphs are
    # orthogonal (kappa = 1)
    i, j = I["labels"].index("k=0.5"), I["labels"].index("k=1")
    assert dense_chordal_sup({**one, "k": 0.5}, one) > 1 - 1e-9
    assert I["nugap"][i][j] == 1.0 and I["gap"][i][j] == 1.0
    # Example II, m2 = 1 against m2 = 1.1
    i, j = II["labels"].index("m2=1"), II["labels"].index("m2=1.1")
    dense = dense_chordal_sup(one, {**one, "m2": 1.1})
    assert II["nugap"][i][j] == pytest.approx(dense, rel=1e-7)
    assert II["nugap"][i][j] == pytest.approx(0.2068496, abs=1e-7)
    assert II["gap"][i][j] >= dense * (1 - 1e-9)
    # the nominal controller: b(G, K) = 0.2405 (gamma = 1.1 gamma_min), and it stabilises m2 = 1.1 and 0.9
    assert II["margin"][i][i] == pytest.approx(0.2405, abs=1e-4)
    assert II["predicted"][j][i] and II["margin"][j][i] == pytest.approx(0.1852, abs=1e-4)


def test_exported():
    assert sb.gap is gap is robust.gap
    assert "gap" in sb.__all__
    assert {"gap", "directed_gap", "DirectedGap"} <= set(robust.__all__)


def test_nugap_is_symmetric_between_close_undamped_resonances():
    """Two-cart plants: the peak of kappa sits between the two resonances, off the sweep's bracket."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))
    from appendix_c_two_carts import two_carts

    from sawblade.robust import chordal_distance

    for (k1, m1), (k2, m2) in (((1.0, 1.0), (0.8, 1.0)), ((1.0, 1.0), (1.0, 1.1))):
        P1, P2 = two_carts(k1, m2=m1), two_carts(k2, m2=m2)
        forward, backward = sb.nugap(P1, P2), sb.nugap(P2, P1)
        omega = np.linspace(0.05, 4.0, 200001)
        dense = float(np.max(chordal_distance(P1, P2, omega)))
        assert forward == pytest.approx(backward, rel=1e-10)
        assert dense <= forward + 1e-9 and forward == pytest.approx(dense, rel=1e-6)


# ----------------------------------------------------------------------------------------------
# The narrow-rig plants (issue 12): the same answers as before, certified on the modal route

#: ``gap(plant(m), plant(m, speed=c))`` for the narrow rig at ``terms`` terms, from the previous
#: implementation (every Schur form recomputed at each bisection step, the error norm on the
#: minimal realization by the full route of ``hinf_norm``)
PREVIOUS_RIG_GAPS = {(6, 30.0): 0.9962492167062817, (6, 44.0): 0.9427867703468361,
                     (10, 30.0): 0.9894005925941619, (10, 44.0): 0.9619944098725521}
#: ``directed_gap(plant(m), plant(m, tension=250 N))`` at 10 terms, from the previous implementation
PREVIOUS_RIG_TENSION = 0.998205160371768


@pytest.fixture(scope="module")
def rig_models():  # the sensor sits at a node of two stationary modes: the study warns
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        return _rig_models()


def _rig_models():
    study = sb.load_study(sb_examples() / "narrow_rig_control.toml")
    return {terms: study.model(terms=terms) for terms in (6, 10)}


def sb_examples():
    from pathlib import Path

    return Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize("terms, speed", sorted(PREVIOUS_RIG_GAPS))
def test_rig_gaps_equal_the_previous_implementation(rig_models, monkeypatch, terms, speed):
    from sawblade.lti import norms
    from sawblade.plant import plant

    full = []
    original = norms._hinf_schur
    monkeypatch.setattr(norms, "_hinf_schur", lambda *a, **k: full.append(a[0].shape) or original(*a, **k))
    m = rig_models[terms]
    P1, P2 = plant(m), plant(m, speed=speed)
    value = gap(P1, P2, progress=False)
    assert value == pytest.approx(PREVIOUS_RIG_GAPS[terms, speed], rel=1e-8)
    assert gap(P2, P1, progress=False) == pytest.approx(value, rel=1e-8)
    assert nugap(P1, P2) <= value * (1 + 1e-8)
    assert not full  # every H-infinity norm was certified on the modal route


def test_rig_directed_gap_in_tension_equals_the_previous_implementation(rig_models):
    from sawblade.plant import plant

    m = rig_models[10]
    P1, P2 = plant(m), plant(m, tension=250.0)
    res = directed_gap(P1, P2, full_output=True)
    assert res.value == pytest.approx(PREVIOUS_RIG_TENSION, rel=1e-8)
    assert res.lower <= res.value and np.max(np.linalg.eigvals(res.Q.A).real) < 0


def test_gap_progress_on_stderr(capsys):
    P1, P2 = second_order(1.0, 0.01), second_order(1.2, 0.02)
    value = gap(P1, P2, progress=True)
    err = capsys.readouterr().err
    assert "gap (4 states)" in err
    assert gap(P1, P2, progress=False) == value
    assert capsys.readouterr().err == ""
