"""Rate feedback, the envelope design and the largest certified cutting load, recomputed by routes that share
no code with sawblade's.

As in ``test_independent_routes.py``: every loop is assembled in this file from the (generalised) plant's and
the controller's matrices, stability is read from numpy's eigenvalues of that loop, peak gains come from
SLICOT AB13DD and H2 norms from SLICOT AB13BD, and limits (a gain margin, a cutting load) from a root of the
hand-built loop's spectral abscissa found here by scipy's brentq.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest
import scipy.optimize

import sawblade as sb
from sawblade.closedloop.cutload import affine_loop, command_peak, design_cutting_load
from sawblade.closedloop.envelope import design_envelope
from sawblade.plant import generalized_plant, plant
from sawblade.robust import loop_margins

from test_independent_routes import EXAMPLE, ab13bd, ab13dd, arrays, siso_response

ct = pytest.importorskip("control")
pytest.importorskip("slycot")

WIDE = EXAMPLE.parent / "wide_blade_cutting_control.toml"
GAIN, ROLLOFF, ZETA = 2e-4, 5000.0, 0.7          # the robustness study's "classical" rate controller


@pytest.fixture(scope="module")
def model():
    return sb.load_study(EXAMPLE).model(terms=8)


@pytest.fixture(scope="module")
def rate(model):
    P = plant(model, speed=40.0)
    return P, sb.rate_feedback(P, GAIN, ROLLOFF, ZETA)


def feedback(P, K, k=1.0):
    """The state matrix of ``u = -k K y`` around a plant without feedthrough (a controller of any ``D_K``)."""
    A, B, C, D = arrays(P)
    Ak, Bk, Ck, Dk = arrays(K)
    assert not D.any()
    return np.block([[A - k * B @ Dk @ C, -k * B @ Ck], [Bk @ C, Ak]])


def force_loop(GP, K):
    """``(Acl, B_forces, C_deflections, C_commands)`` of ``u = -K y`` closed around a generalised plant: the
    disturbance forces are its first ``exogenous - measurements`` inputs (then the sensor noise), the
    deflections its first ``performance - controls`` outputs (then the weighted commands)."""
    A, B, C, D = arrays(GP.system)
    Ak, Bk, Ck, Dk = arrays(K)
    nf, nd = GP.exogenous - GP.measurements, GP.performance - GP.controls
    B1, B2 = B[:, :nf], B[:, GP.exogenous:]
    C1, C2 = C[:nd], C[GP.performance:]
    assert not D[:nd, :nf].any() and not D[GP.performance:, :nf].any() and not D[GP.performance:, GP.exogenous:].any()
    nk = Ak.shape[0]
    Acl = np.block([[A - B2 @ Dk @ C2, -B2 @ Ck], [Bk @ C2, Ak]])
    return (Acl, np.vstack([B1, np.zeros((nk, nf))]), np.hstack([C1, np.zeros((nd, nk))]),
            np.hstack([-Dk @ C2, -Ck]))


def abscissa(A):
    return float(np.max(np.linalg.eigvals(A).real))


def first_root(f, grid):
    """The first sign change of ``f`` from negative on ``grid``, refined by brentq (relative 4 eps)."""
    values = [f(x) for x in grid]
    assert values[0] < 0
    i = next(i for i, v in enumerate(values) if v >= 0)
    return scipy.optimize.brentq(f, grid[i - 1], grid[i], xtol=1e-300, rtol=4 * np.finfo(float).eps)


def test_rate_feedback_definition_poles_and_gain_margin_by_hand_loop(rate):
    """rate_feedback(): K(j w) is ``g s w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)`` (MODEL.md section 4; 1e-12,
    measured 5e-16); the poles of the loop built here equal closed_loop_poles (each to 1e-9 of its modulus;
    measured: equal, the same LAPACK call on the same block matrix); and the gain margin (79.96) is the
    factor k at which the hand-built loop of ``u = -k K y`` first reaches the imaginary axis, by brentq on its
    spectral abscissa (1e-9 relative: the margin's phase crossing is bisected 50 times on a grid; measured
    1.2e-13)."""
    P, K = rate
    omega = np.geomspace(1.0, 1e6, 13)
    s = 1j * omega
    np.testing.assert_allclose(siso_response(K, omega), GAIN * s * ROLLOFF**2 / (s**2 + 2 * ZETA * ROLLOFF * s
                                                                                 + ROLLOFF**2), rtol=1e-12)
    poles = np.linalg.eigvals(feedback(P, K))
    assert abscissa(feedback(P, K)) < 0
    reported = sb.closed_loop_poles(P, K)
    assert reported.size == poles.size
    nearest = np.abs(reported[:, None] - poles[None]).min(axis=1)
    assert np.all(nearest <= 1e-9 * np.abs(reported))
    margins = loop_margins(P, K)
    assert margins["stable"]
    crossing = first_root(lambda k: abscissa(feedback(P, K, k)), np.linspace(1.0, 200.0, 400))
    assert margins["gain_margin"] == pytest.approx(crossing, rel=1e-9)
    assert margins["stabilising_gain_range"][0][1] == pytest.approx(crossing, rel=1e-9)


@pytest.mark.parametrize("objective, structure", [("peak_gain", "rate"), ("peak_gain", "statespace"),
                                                  ("h2", "statespace")])
def test_envelope_design_worst_value_by_slicot_on_loops_built_here(model, rate, objective, structure):
    """design_envelope() (from the classical rate controller, kept a rate controller or as 2 free states;
    speed 0-60 m/s x tension 250-350 N, 3 x 3 design points): at every design point the loop built here from
    that point's generalised plant is stable (numpy eigenvalues) and the worst of AB13DD's peak gains
    (AB13BD's H2 norms) over the points is ``worst_value``, attained at ``worst_point`` (1e-8 relative for
    the peak gain, two certified norms, measured 1e-13; 1e-10 for H2, measured 1e-15). The rate loop's
    peak is the static compliance (speed-independent with eta = 1), the state-space loop's a resonance
    (45 rad/s at 60 m/s, 250 N). The certificate's claim, every line stable, is checked on each speed line
    by 241 samples of the loop interpolated here through its matrices at 0, 30 and 60 m/s (quadratic in
    the speed: checked at 45 m/s to 1e-12, measured 3e-16)."""
    _, K0 = rate
    envelope = {"speed": (0.0, 60.0), "tension": (250.0, 350.0)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        result = design_envelope(model, envelope, structure=structure, order=2, start=K0, starts=0,
                                 iterations=10, objective=objective, rounds=1)
    assert result.objective == objective and len(result.design_points) == 9
    norm = ab13dd if objective == "peak_gain" else ab13bd
    values = []
    for point in result.design_points:
        Acl, B1, C1, _ = force_loop(generalized_plant(model, **point), result.controller)
        assert abscissa(Acl) < 0, point
        values.append(norm(Acl, B1, C1, np.zeros((C1.shape[0], B1.shape[1]))))
    rel = 1e-8 if objective == "peak_gain" else 1e-10
    assert result.worst_value == pytest.approx(max(values), rel=rel)
    # (a point that ties to rounding may be named: the rate loop's static compliance is the same at every speed)
    assert values[result.design_points.index(result.worst_point)] == pytest.approx(max(values), rel=rel)
    assert result.certified
    for tension in (250.0, 300.0, 350.0):
        A0, A30, A60, A45 = (force_loop(generalized_plant(model, speed=c, tension=tension), result.controller)[0]
                             for c in (0.0, 30.0, 60.0, 45.0))
        A1, A2 = (4 * A30 - 3 * A0 - A60) / 60.0, (A0 - 2 * A30 + A60) / 1800.0
        assert np.linalg.norm(A0 + 45.0 * A1 + 45.0**2 * A2 - A45) <= 1e-12 * np.linalg.norm(A45)
        assert max(abscissa(A0 + c * A1 + c * c * A2) for c in np.linspace(0.0, 60.0, 241)) < 0


def test_cutting_load_limit_and_command_peak_by_bisection_and_ab13dd():
    """design_cutting_load() on the wide blade (6 x 3 terms, rate structure from the study's rate controller,
    5 iterations): the loop is assembled here from the generalised plants at loads 0 and 100 kN/m (affine:
    checked at 50 kN/m to 1e-12, measured 1e-16), and brentq on its spectral abscissa gives the certified
    ``limit`` (the first zero) and ``optimised`` (the first crossing of ``-decay``), each to 1e-9 relative
    (the guardian map's and Newton's rounding; measured 1.5e-14 and 6e-14); command_peak at half the limit is AB13DD's
    peak gain from the forces to the commands of that loop (1e-8; measured 2e-15), inf just past the limit."""
    data = copy.deepcopy(sb.load_study(WIDE).data)
    data["discretisation"]["terms"] = [6, 3]
    study = sb.parse_study(data, source="wide blade, 6 x 3 terms")
    model = study.model()
    key, upper = "load.0.value", 100000.0
    P = plant(model)
    start = sb.rate_feedback(P, [0.01 * np.sign(s.gain) for s in study.sensors], 4000.0,
                             measures=[s.measures for s in study.sensors])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        design = design_cutting_load(model, key, upper, start=start, structure="rate", iterations=5)
    assert design.certified and design.limit < upper and design.decay > 0
    K = design.controller
    (A0, B1, _, Cu), (Au, _, _, _), (Am, _, _, _) = (force_loop(generalized_plant(model, **{key: p}), K)
                                                     for p in (0.0, upper, 0.5 * upper))
    A1 = (Au - A0) / upper
    assert np.linalg.norm(A0 + 0.5 * upper * A1 - Am) <= 1e-12 * np.linalg.norm(Am)
    grid = np.linspace(0.0, upper, 201)
    limit = first_root(lambda p: abscissa(A0 + p * A1), grid)
    optimised = first_root(lambda p: abscissa(A0 + p * A1) + design.decay, grid)
    assert design.limit == pytest.approx(limit, rel=1e-9)
    assert design.optimised == pytest.approx(optimised, rel=1e-9)
    assert design.optimised <= design.limit
    loop = affine_loop(model, key, (0.0, upper))
    half = 0.5 * design.limit
    peak = ab13dd(A0 + half * A1, B1, Cu, np.zeros((Cu.shape[0], B1.shape[1])))
    assert command_peak(loop, K, half) == pytest.approx(peak, rel=1e-8)
    assert command_peak(loop, K, design.limit * (1 + 1e-6)) == np.inf
