"""Controller and robustness numbers of the narrow rig, recomputed by routes that share no code with sawblade's.

The plant is ``examples/narrow_rig_control.toml`` on 8 polynomial terms at 40 m/s (18 states: the blade,
the magnet's current driver and the probe). Every loop here is assembled from the plant's and controller's
matrices in this file, not by :func:`sawblade.lti.lft_matrices`, and every norm comes from SLICOT through
slycot or python-control (AB13DD for H-infinity, AB13BD for H2), from scipy's Riccati solver, or from a
frequency response computed here.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import sawblade as sb
from sawblade.closedloop.h2 import h2_curves
from sawblade.control import hinf, loopshape, lqg, reduce_controller
from sawblade.lti import h2_norm, lower_lft
from sawblade.plant import generalized_plant, plant
from sawblade.robust import directed_gap, gap, loop_margins

ct = pytest.importorskip("control")
slycot = pytest.importorskip("slycot")

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "narrow_rig_control.toml"


@pytest.fixture(scope="module")
def model():
    return sb.load_study(EXAMPLE).model(terms=8)


@pytest.fixture(scope="module")
def rig(model):
    return plant(model, speed=40.0)


@pytest.fixture(scope="module")
def shaped(rig):
    """The example's loop shaping, W1 = 0.03 (s + 100) / (s + 1), on the 8-term plant (20 controller states)."""
    return loopshape(rig, W1=ct.tf([0.03, 3.0], [1.0, 1.0]))


def arrays(sys):
    return tuple(np.array(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))


def ab13dd(A, B, C, D):
    """``||C (sI - A)^-1 B + D||_inf`` by SLICOT AB13DD straight through slycot (tolerance 1e-12)."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    peak, _ = slycot.ab13dd("C", "I", "S", "D", n, m, p, A, np.eye(n), B, C, D, tol=1e-12)
    return float(peak)


def ab13bd(A, B, C, D):
    """H2 norm by SLICOT AB13BD (a Lyapunov equation in Hammarling's factored form).

    On the states scaled by powers of two (scipy's ``matrix_balance``: an exact similarity): on the rig's
    loops as assembled, whose states range from 1e-4 m to 1 A, AB13BD alone is off by 5e-9, where
    balanced it agrees with scipy's Bartels-Stewart solves and with the partial-fraction sum to 1e-12."""
    t = scipy.linalg.matrix_balance(A, permute=False, separate=True)[1][0]
    A, B, C = A / t[:, None] * t[None, :], B / t[:, None], C * t[None, :]
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    return float(slycot.ab13bd("C", "L", n, m, p, A, B, C, D.copy()))


def lower_loop(GP, K):
    """``F_l(GP, -K)``: ``u = -K y`` closed around a generalised plant with ``D22 = 0`` and ``D_K`` of any size."""
    A, B, C, D = arrays(GP.system)
    Ak, Bk, Ck, Dk = arrays(K)
    nw, nz = GP.exogenous, GP.performance
    B1, B2, C1, C2 = B[:, :nw], B[:, nw:], C[:nz], C[nz:]
    D11, D12, D21, D22 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw], D[nz:, nw:]
    assert not D22.any()
    # u = -(Ck xk + Dk y), y = C2 x + D21 w, xk' = Ak xk + Bk y
    Acl = np.block([[A - B2 @ Dk @ C2, -B2 @ Ck], [Bk @ C2, Ak]])
    Bcl = np.vstack([B1 - B2 @ Dk @ D21, Bk @ D21])
    Ccl = np.hstack([C1 - D12 @ Dk @ C2, -D12 @ Ck])
    return Acl, Bcl, Ccl, D11 - D12 @ Dk @ D21


def siso_response(sys, omega):
    """``C (j w I - A)^-1 B + D`` by a dense solve at each frequency (SISO)."""
    A, B, C, D = arrays(sys)
    n = A.shape[0]
    return np.array([(C @ np.linalg.solve(1j * w * np.eye(n) - A, B))[0, 0] for w in np.atleast_1d(omega)]) + D[0, 0]


def modal_response(sys, omega):
    """The same on a dense grid, from one eigendecomposition (partial fractions; SISO)."""
    A, B, C, D = arrays(sys)
    lam, V = np.linalg.eig(A)
    residues = (C @ V)[0] * np.linalg.solve(V, B[:, 0].astype(complex))
    return (1.0 / (1j * np.asarray(omega)[:, None] - lam[None])) @ residues + D[0, 0]


def test_hinf_design_achieved_norm_and_stability_by_ab13dd(model):
    """hinf(): the loop closed here with u = -K y is stable and its AB13DD norm is ``achieved`` (measured: 5e-15).

    The generalised plant weighs the deflection at the sensor in 0.1 mm (as the synthesis tests do), so the
    optimum is of order one; 1e-9 is the relative accuracy AB13DD and sawblade's certified norm both reach
    on this 36-state loop, far below the 2 % bisection tolerance on gamma."""
    GP = generalized_plant(model, noise_weight=1e-2, speed=40.0)
    A, B, C, D = arrays(GP.system)
    C[:1] *= 1e4
    GP = type(GP)(ct.ss(A, B, C, D), GP.exogenous, GP.controls, GP.performance, GP.measurements)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        result = hinf(GP, factor=1.2)
    Acl, Bcl, Ccl, Dcl = lower_loop(GP, result.K)
    poles = np.linalg.eigvals(Acl)
    assert result.stable and np.max(poles.real) < 0
    np.testing.assert_allclose(np.sort_complex(result.closed_loop_poles), np.sort_complex(poles), rtol=1e-9)
    achieved = ab13dd(Acl, Bcl, Ccl, Dcl)
    assert result.achieved == pytest.approx(achieved, rel=1e-9)
    assert achieved <= result.gamma * (1 + 1e-9)
    # python-control's own interconnection (StateSpace.lft, a third assembly) and its AB13DD call agree
    assert ct.linfnorm(GP.system.lft(-result.K, nu=GP.controls, ny=GP.measurements), tol=1e-12)[0] == \
        pytest.approx(achieved, rel=1e-9)


def test_lqg_controller_and_h2_cost_by_scipy_riccati_and_ab13bd(model, rig):
    """lqg() against the observer-based controller from scipy's two CAREs (1e-9 on the response; measured
    2e-11), and h2_norm of its 36-state loop against SLICOT AB13BD on the loop assembled here (1e-10;
    measured 3e-14)."""
    GP = generalized_plant(model, speed=40.0)
    A, B, C, _ = arrays(rig)
    G = np.array(GP.system.B, dtype=float)[:, :1]              # process noise: the disturbance force at mid-span
    Q = 25.0 * C.T @ C + 1e-2 * np.eye(A.shape[0])
    R, W, V = 1.0, 1.0, 1e-6
    K = lqg(rig, Q, R, W, V, noise_input=G)
    X = scipy.linalg.solve_continuous_are(A, B, Q, R * np.eye(1))
    Y = scipy.linalg.solve_continuous_are(A.T, C.T, W * G @ G.T, V * np.eye(1))
    F, L = B.T @ X / R, Y @ C.T / V
    reference = ct.ss(A - B @ F - L @ C, L, F, 0.0)
    omega = np.geomspace(1.0, 1e5, 11)
    np.testing.assert_allclose(siso_response(K, omega), siso_response(reference, omega), rtol=1e-9)
    loop = lower_loop(GP, K)
    assert np.max(np.linalg.eigvals(loop[0]).real) < 0
    assert h2_norm(lower_lft(GP, K)) == pytest.approx(ab13bd(*loop), rel=1e-10)


def test_loop_margins_by_crossover_root_finding_and_ab13dd(rig, shaped):
    """Phase margin from |L(j w)| = 1 solved here (brentq on a dense solve of the response) to 1e-9 degrees
    relative (measured 1e-14, three crossings); the disk margin alpha = 1 / ||S - 1/2||_inf with ``S = (1 + L)^-1`` assembled here and its norm
    by AB13DD (1e-9; measured 7e-15), and the disk gain and phase margins from alpha's formulas."""
    K = shaped.K
    m = loop_margins(rig, K)
    Lss = ct.series(ct.ss(K), rig)                  # L = P K (SISO: the same at input and output)

    def magnitude(w):
        return abs(siso_response(Lss, w)[0]) - 1.0

    omega = np.geomspace(1e-2, 1e6, 40001)
    excess = np.abs(modal_response(Lss, omega)) - 1.0
    brackets = np.flatnonzero(np.sign(excess[:-1]) != np.sign(excess[1:]))
    assert brackets.size >= 1
    crossings = [scipy.optimize.brentq(magnitude, omega[i], omega[i + 1], xtol=1e-14, rtol=1e-15) for i in brackets]
    phase_margin = min(180.0 - abs(np.degrees(np.angle(siso_response(Lss, w)[0]))) for w in crossings)
    assert m["phase_margin_deg"] == pytest.approx(phase_margin, rel=1e-9)
    A, B, C, D = arrays(Lss)
    E = 1.0 / (1.0 + D[0, 0])
    S = (A - B @ C * E, B * E, -C * E, np.array([[E - 0.5]]))
    alpha = 1.0 / ab13dd(*S)
    assert m["disk_margin"] == pytest.approx(alpha, rel=1e-9)
    assert m["disk_gain_margin"] == pytest.approx((2 + alpha) / (2 - alpha), rel=1e-9)
    assert m["disk_phase_margin_deg"] == pytest.approx(np.degrees(2 * np.arctan(alpha / 2)), rel=1e-9)


def normalised_graph(P):
    """``[N; M]`` with ``P = N M^-1`` normalised (``G~ G = I``): ``F = -B^T X`` from scipy's CARE (``D = 0``)."""
    A, B, C, D = arrays(P)
    assert not D.any()
    X = scipy.linalg.solve_continuous_are(A, B, C.T @ C, np.eye(B.shape[1]))
    F = -B.T @ X
    return ct.ss(A + B @ F, B, np.vstack([C, F]), np.vstack([D, np.eye(B.shape[1])]))


def test_directed_gap_is_attained_by_its_q_and_bounded_by_the_swept_nu_gap(model, rig):
    """40 against 39.9 m/s (delta about 0.457): ``||G1 - G2 Q||_inf`` with the graph symbols built here from
    scipy's CARE and the returned stable Q, by AB13DD, is the directed gap (1e-9; measured 1e-12), and the
    gap is at least the chordal distance swept here through every pole (the nu-gap's lower bound, minus the
    gap's own tolerance 1e-8)."""
    other = plant(model, speed=39.9)
    found = directed_gap(rig, other, full_output=True)
    assert found.Q.nstates > 0 and np.max(found.Q.poles().real) < 0
    G1, G2 = normalised_graph(rig), normalised_graph(other)
    for G in (G1, G2):                              # normalised: the graph symbols are isometries
        assert ct.linfnorm(G, tol=1e-12)[0] == pytest.approx(1.0, rel=1e-9)
    assert ab13dd(*arrays(G1 - G2 * found.Q)) == pytest.approx(found.value, rel=1e-9)
    assert found.lower <= found.value
    poles = np.concatenate([rig.poles(), other.poles()])
    omega = np.unique(np.concatenate([np.geomspace(1e-2, 1e6, 20001), np.abs(poles.imag)]))

    def chordal(w, response=siso_response):
        p1, p2 = response(rig, w), response(other, w)
        return np.abs(p1 - p2) / np.sqrt((1 + np.abs(p1) ** 2) * (1 + np.abs(p2) ** 2))

    swept = chordal(omega, modal_response)
    peaks = [i for i in np.argsort(swept)[::-1][:40] if 0 < i < omega.size - 1][:6]
    peak = max(-scipy.optimize.minimize_scalar(lambda w: -chordal(w)[0], bounds=(omega[i - 1], omega[i + 1]),
                                               method="bounded", options={"xatol": 1e-10}).fun for i in peaks)
    assert peak >= swept.max() * (1 - 1e-9)
    assert gap(rig, other) >= found.value * (1 - 1e-12)
    assert found.value >= peak * (1 - 1e-8)
    assert found.value <= peak + 1e-6     # near the nu-gap here: one sharp resonance dominates


def test_balanced_reduction_error_and_bound_by_ab13dd_and_own_gramians(rig, shaped):
    """reduce_controller(): ``error`` is AB13DD's ``||K - K_r||_inf`` to 1e-11 of ``||K||_inf`` (measured
    1.4e-13 of it: AB13DD sees the 30-state difference, in which the 4 poles kept exactly cancel only to
    rounding, where sawblade norms the reduced part alone), below
    ``error_bound``, which is ``2 sum`` of the discarded Hankel singular values of the reduced part: those
    from scipy's gramians of that part, ``K``'s modes less the ones kept exactly (1e-6: the smallest
    discarded values are 1e-6 of the largest); and the loop's b(P, K_r) is AB13DD's on the loop built here."""
    K = shaped.K
    red = reduce_controller(rig, K, 10)
    assert red.stable and red.kept_exactly < red.order
    error = ab13dd(*arrays(ct.ss(K) - ct.ss(red.K)))
    assert red.error == pytest.approx(error, abs=1e-11 * ab13dd(*arrays(K)))
    assert error <= red.error_bound
    # the Hankel singular values of the part that was balanced: K's modes less the lightly damped ones kept
    A, B, C, _ = arrays(K)
    lam, V = np.linalg.eig(A)
    zeta = -lam.real / np.abs(lam)
    kept = np.argsort(zeta)[:red.kept_exactly]
    rest = np.setdiff1d(np.arange(lam.size), kept)
    W = np.linalg.inv(V)
    Ar, Br, Cr = np.diag(lam[rest]), W[rest] @ B, C @ V[:, rest]
    Wc = scipy.linalg.solve_continuous_lyapunov(Ar, -Br @ Br.conj().T)
    Wo = scipy.linalg.solve_continuous_lyapunov(Ar.conj().T, -Cr.conj().T @ Cr)
    hsv = np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wo))))[::-1]
    np.testing.assert_allclose(red.hankel_singular_values[:8], hsv[:8], rtol=1e-6)
    truncated = red.order - red.kept_exactly
    assert red.error_bound == pytest.approx(2 * hsv[truncated:].sum(), rel=1e-6)
    Ap, Bp, Cp, _ = arrays(rig)
    Ak, Bk, Ck, Dk = arrays(red.K)
    ny, nu, nk = Cp.shape[0], Bp.shape[1], Ak.shape[0]
    four = (np.block([[Ap - Bp @ Dk @ Cp, -Bp @ Ck], [Bk @ Cp, Ak]]),
            np.block([[-Bp @ Dk, Bp], [Bk, np.zeros((nk, nu))]]),
            np.block([[Cp, np.zeros((ny, nk))], [-Dk @ Cp, -Ck]]),
            np.block([[np.eye(ny), np.zeros((ny, nu))], [-Dk, np.zeros((nu, nu))]]))
    assert np.max(np.linalg.eigvals(four[0]).real) < 0
    assert red.margin == pytest.approx(1.0 / ab13dd(*four), rel=1e-9)


def test_h2_curves_over_speed_by_ab13bd_on_loops_built_here(model, shaped):
    """h2_curves() with the loop-shaping controller designed at 40 m/s, at 20, 40 and 55 m/s: the deflection
    and energy norms from the disturbance at mid-span equal SLICOT AB13BD's on ``F_l(GP, -K)`` assembled
    here from each speed's generalised plant (1e-10; measured 2e-13), and so do the open loop's."""
    speeds = [20.0, 40.0, 55.0]
    closed = h2_curves(model, "speed", speeds, shaped.K)
    opened = h2_curves(model, "speed", speeds)
    for i, speed in enumerate(speeds):
        GP = generalized_plant(model, energy=True, speed=speed)
        nd, ne = 1, GP.performance - GP.controls - 1        # the deflection at the sensor, then z_E
        Acl, Bcl, Ccl, _ = lower_loop(GP, shaped.K)
        assert np.max(np.linalg.eigvals(Acl).real) < 0
        w = Bcl[:, :1]                                      # the disturbance force (not the sensor noise)
        for name, rows in (("h2_deflection", slice(0, nd)), ("h2_energy", slice(nd, nd + ne))):
            zero = np.zeros((rows.stop - rows.start, 1))
            assert float(closed[name].values[i, 0]) == pytest.approx(ab13bd(Acl, w, Ccl[rows], zero), rel=1e-10)
            A, B, C, _ = arrays(GP.system)
            assert float(opened[name].values[i, 0]) == pytest.approx(ab13bd(A, B[:, :1], C[rows], zero), rel=1e-10)
