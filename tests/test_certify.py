"""Certified stability over a parameter interval (sawblade.closedloop.guardian and .certify).

Closed forms: the divergence speed of a damped moving string and pinned
beam (MODEL.md section 1), a two-degree-of-freedom circulatory system and a
lagged position loop whose crossings follow from Routh-Hurwitz, a
constructed instability window narrower than a grid step, a tangency and
a slow crossing of a fast pair (direction from the eigenvalues' own error
bounds, refused where those are too wide).
Refusals: spurious Kronecker roots, an undamped gyroscopic string, a
parameter that multiplies the mass matrix. Independent route: dense
sampling of the closed loop's spectral abscissa by
:func:`sawblade.limits.closed_loop_abscissa`.

Tolerances. A crossing computed from backward-stable eigenvalues moves by
about ``eps kappa |lambda| / |d Re lambda / dp|``; for the small systems here
(kappa ~ 1, |lambda| / (p |d Re lambda / dp|) ~ 10) that is ~1e-14, so
1e-10 relative leaves four digits to spare. The beam models (eigenvalues up
to 1e4-1e5 rad/s, balanced) are held to the 1e-8 the certificate states.
"""

import copy
import json
import math
import warnings

from pathlib import Path

import numpy as np
import pytest

import sawblade as sb
from sawblade.closedloop import certify, guardian, limits
from sawblade.closedloop.certify import certify_polynomial, certify_stability
from sawblade.errors import NumericalError, StudyError

STEEL = dict(youngs_modulus=200e9, density=7850.0)

ROOT = Path(__file__).resolve().parents[1]


def _blade(model):
    return sb.Blade(model, 0.9, 0.03, 0.9e-3)


def _moving(model, basis, terms, damping=0.5, tension=300.0):
    """A band on fixed wheels (eta = 0) with distributed viscous damping ``damping`` [N s/m^2] over the span.

    The damper's matrix is ``k_d int phi_m phi_n``: every mode decays at about
    ``k_d / (2 rho A)`` (1.2 1/s here), so the spectrum is not symmetric about
    the imaginary axis and the Kronecker-sum problem is regular.
    """
    loads = [sb.Load("damper", damping)] if damping else []
    return sb.ParametricSystem(_blade(model), sb.Operation(tension=tension, eta=0.0), loads=loads,
                               discretisation=sb.Discretisation(basis=basis, terms=terms))


def _state(M, D, K):
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ D]])


# ----------------------------------------------------------------------------------------------
# Divergence of the moving string and pinned beam


@pytest.mark.parametrize("terms", [6, 12])
def test_damped_string_diverges_at_wave_speed(terms):
    """With eta = 0 the Ritz string's stiffness is ``(R - rho A c^2) K0``: singular at ``c^2 = R / (rho A)``
    for any basis, and every mode diverges there at once (MODEL.md: ``omega_n = n pi (a^2 - c^2) / (a l)``)."""
    model = _moving("string", "sine", terms)
    a = math.sqrt(300.0 / model.mass_per_length)
    cert = certify_stability(model, None, "speed", (0.5 * a, 1.5 * a))
    first = cert.crossings[0]
    assert first.kind == "divergence" and first.direction == "destabilising"
    assert first.frequency_rad_s == 0.0
    assert abs(first.value - a) <= 1e-8 * a
    assert abs(first.value - model.critical_speed()) <= 1e-8 * a
    assert first.eigenvalues == terms          # all n real parts change sign together
    assert cert.stable_intervals == [(0.5 * a, first.value)]
    assert not cert.stable
    assert cert.degree == 2


@pytest.mark.parametrize("basis, terms", [("sine", 10), ("polynomial", 20)])
def test_damped_pinned_beam_diverges_at_closed_form(basis, terms):
    """Pinned beam, eta = 0: ``c_cr^2 = R / (rho A) + (E I / (rho A)) (pi / l)^2`` (MODEL.md section 1).

    Sines diagonalise ``K0`` and ``K2`` with ``K2 = (pi / l)^2 K0`` on the first
    mode, so their model's divergence is the closed form itself; 20 stable
    polynomials reproduce it to rounding (spectral convergence).
    """
    model = _moving("beam", basis, terms)
    blade = model.blade
    c_cr = math.sqrt((300.0 + blade.bending_stiffness * (math.pi / blade.span) ** 2) / model.mass_per_length)
    cert = certify_stability(model, None, "speed", (0.0, 60.0))
    first = cert.crossings[0]
    assert first.kind == "divergence" and first.direction == "destabilising"
    assert abs(first.value - c_cr) <= 1e-8 * c_cr
    assert abs(first.value - model.critical_speed()) <= 1e-8 * c_cr
    assert cert.stable_intervals == [(0.0, first.value)]
    # every later crossing is the next mode diverging (the count only rises)
    assert all(c.direction == "destabilising" for c in cert.crossings)


def test_counterweight_beam_is_certified_stable():
    """eta = 1: the tension rises with ``rho A c^2`` and cancels the speed term, so a damped beam never
    diverges; A(c) is then linear in c (gyroscopic term only)."""
    model = sb.ParametricSystem(_blade("beam"), sb.Operation(tension=300.0, eta=1.0), loads=[sb.Load("damper", 0.5)],
                                discretisation=sb.Discretisation(basis="polynomial", terms=12))
    cert = certify_stability(model, None, "speed", (0.0, 60.0))
    assert cert.stable and cert.stable_intervals == [(0.0, 60.0)] and cert.crossings == ()
    assert cert.degree == 1


# ----------------------------------------------------------------------------------------------
# Routh-Hurwitz closed forms


def _ziegler(k1=1.0, k2=4.0, d1=0.1, d2=0.3):
    """``q'' + diag(d1, d2) q' + ([[k1, 0], [0, k2]] + p [[0, 1], [-1, 0]]) q = 0``.

    ``det(lambda^2 I + lambda D + K(p)) = (lambda^2 + d1 lambda + k1)(lambda^2 + d2 lambda + k2) + p^2``
    ``= a4 lambda^4 + a3 lambda^3 + a2 lambda^2 + a1 lambda + a0`` with ``a4 = 1``, ``a3 = d1 + d2``,
    ``a2 = k1 + k2 + d1 d2``, ``a1 = d1 k2 + d2 k1``, ``a0 = k1 k2 + p^2``. Routh-Hurwitz for a quartic
    with positive coefficients: stable iff ``H3 = a3 a2 a1 - a1^2 a4 - a3^2 a0 > 0``. ``a0 > 0`` for
    every p (no divergence); ``H3`` falls through 0 at ``p*^2 = (a3 a2 a1 - a1^2) / a3^2 - k1 k2``,
    where ``lambda = i w`` is a root: the real and imaginary parts of the quartic vanish together
    when ``w^2 = a1 / a3``. With the defaults ``p* = 1.3190905958...``, ``w = sqrt(3.5) / sqrt(2)``.
    """
    a3, a2, a1 = d1 + d2, k1 + k2 + d1 * d2, d1 * k2 + d2 * k1
    p_star = math.sqrt((a3 * a2 * a1 - a1**2) / a3**2 - k1 * k2)
    Z, D = np.zeros((2, 2)), np.diag([d1, d2])
    A0 = _state(np.eye(2), D, np.diag([k1, k2]))
    A1 = np.block([[Z, Z], [-np.array([[0.0, 1.0], [-1.0, 0.0]]), Z]])
    return [A0, A1], p_star, math.sqrt(a1 / a3)


def test_circulatory_flutter_matches_routh_hurwitz():
    coefficients, p_star, w = _ziegler()
    cert = certify_polynomial(coefficients, (-3.0, 3.0), "p")
    assert [c.direction for c in cert.crossings] == ["stabilising", "destabilising"]
    for c, sign in zip(cert.crossings, (-1, 1)):
        assert c.kind == "flutter" and c.eigenvalues == 2 * sign
        assert abs(c.value - sign * p_star) <= 1e-10 * p_star
        assert abs(c.frequency_rad_s - w) <= 1e-10 * w
    lo, hi = cert.stable_intervals[0]
    assert len(cert.stable_intervals) == 1 and abs(lo + p_star) <= 1e-10 and abs(hi - p_star) <= 1e-10
    assert not cert.stable
    inside = certify_polynomial(coefficients, (-0.9 * p_star, 0.9 * p_star))
    assert inside.stable and inside.crossings == ()


def test_lagged_position_loop_matches_routh_hurwitz():
    """A mode ``m x'' + c x' + k x = u`` with a first-order actuator ``tau u' + u = -g x``.

    Characteristic cubic ``tau m s^3 + (tau c + m) s^2 + (tau k + c) s + (k + g)``; Routh-Hurwitz:
    stable iff every coefficient is positive and ``(tau c + m)(tau k + c) > tau m (k + g)``. So the
    loop diverges (a real root through 0) at ``g = -k`` and flutters at
    ``g* = (tau c + m)(tau k + c) / (tau m) - k``, where ``s = i w`` with ``w^2 = (tau k + c) / (tau m)``.
    """
    m, c, k, tau = 1.0, 0.2, 4.0, 0.05
    g_star = (tau * c + m) * (tau * k + c) / (tau * m) - k
    w = math.sqrt((tau * k + c) / (tau * m))
    A0 = np.array([[0.0, 1.0, 0.0], [-k / m, -c / m, 1.0 / m], [0.0, 0.0, -1.0 / tau]])
    A1 = np.zeros((3, 3))
    A1[2, 0] = -1.0 / tau
    cert = certify_polynomial([A0, A1], (-2.0 * k, 2.0 * g_star), "gain")
    divergence, flutter = cert.crossings
    assert divergence.kind == "divergence" and divergence.direction == "stabilising"
    assert abs(divergence.value + k) <= 1e-10 * k and divergence.eigenvalues == -1
    assert flutter.kind == "flutter" and flutter.direction == "destabilising"
    assert abs(flutter.value - g_star) <= 1e-10 * g_star
    assert abs(flutter.frequency_rad_s - w) <= 1e-10 * w
    assert len(cert.stable_intervals) == 1


# ----------------------------------------------------------------------------------------------
# Constructed families: a narrow window, a tangency, spurious roots


def _family(window_block, background=9, seed=3):
    """``T diag(window(p), oscillators(p)) T^-1``: a window block and ``background`` damped oscillators
    ``-zeta_i +- i (w_i + 0.02 w_i p)`` (always stable), mixed by a random well-conditioned ``T``."""
    rng = np.random.default_rng(seed)
    blocks = [window_block]
    for i in range(background):
        w_i, zeta = 3.0 + 2.0 * i, 0.05 + 0.01 * i
        blocks.append([np.array([[-zeta, w_i], [-w_i, -zeta]]), np.array([[0.0, 0.02 * w_i], [-0.02 * w_i, 0.0]]),
                       np.zeros((2, 2))])
    coefficients = [np.zeros((2 * len(blocks), 2 * len(blocks))) for _ in range(3)]
    for j, block in enumerate(blocks):
        for k in range(3):
            coefficients[k][2 * j:2 * j + 2, 2 * j:2 * j + 2] = block[k]
    Q, _ = np.linalg.qr(rng.standard_normal((2 * len(blocks),) * 2))
    T = Q @ np.diag(np.linspace(1.0, 3.0, 2 * len(blocks)))
    Tinv = np.linalg.inv(T)
    return [T @ Ak @ Tinv for Ak in coefficients]


def _pair(sigma, w0):
    """The 2 x 2 coefficient blocks of ``[[s(p), w0], [-w0, s(p)]]`` with ``s(p) = sigma[0] + sigma[1] p + sigma[2] p^2``."""
    return [np.array([[sigma[0], w0], [-w0, sigma[0]]]), sigma[1] * np.eye(2), sigma[2] * np.eye(2)]


def test_window_narrower_than_a_grid_step_is_found():
    """``s(p) = alpha (h^2 - (p - p0)^2)`` is positive only for ``|p - p0| < h``: with p0 = 37.3 and
    h = 0.1 the window (37.2, 37.4) lies between two points of a 61-point grid over [0, 60]. 20 states:
    the Kronecker problem (order 2 * 210) goes through shift-invert Arnoldi."""
    p0, h, alpha, w0 = 37.3, 0.1, 0.5, 7.0
    coefficients = _family(_pair([alpha * (h * h - p0 * p0), 2 * alpha * p0, -alpha], w0))
    grid = np.linspace(0.0, 60.0, 61)
    abscissa = [max(np.linalg.eigvals(sum(p**k * Ak for k, Ak in enumerate(coefficients))).real) for p in grid]
    assert max(abscissa) < 0.0                 # the grid sees a stable loop everywhere
    cert = certify_polynomial(coefficients, (0.0, 60.0), "p")
    assert cert.shifts > 1 and cert.solves > 0
    assert [c.direction for c in cert.crossings] == ["destabilising", "stabilising"]
    for c, edge in zip(cert.crossings, (p0 - h, p0 + h)):
        assert abs(c.value - edge) <= 1e-10 * edge and abs(c.frequency_rad_s - w0) <= 1e-10 * w0
    assert not cert.stable
    assert cert.stable_intervals == [(0.0, cert.crossings[0].value), (cert.crossings[1].value, 60.0)]


def test_tangency_is_reported_and_splits_the_stable_range():
    """``s(p) = -(p - 2)^2``: the pair touches the axis at p = 2 without crossing."""
    coefficients = _family(_pair([-4.0, 4.0, -1.0], 5.0), background=3)
    cert = certify_polynomial(coefficients, (0.0, 5.0), "p")
    assert cert.crossings == ()
    (touch,) = cert.tangencies
    assert touch.direction == "tangent" and abs(touch.value - 2.0) <= 1e-6 and abs(touch.frequency_rad_s - 5.0) < 1e-6
    assert not cert.stable
    assert [lo for lo, _ in cert.stable_intervals] == [0.0, touch.value]


def _slow_fast_pair(slope, scale=1.0, p0=3.7, w0=1e4):
    """A pair ``s(p) +- i w0`` with ``s(p) = slope (p - p0)`` in :func:`_family`'s background, its block
    scaled by ``diag(1, scale)`` (condition number about ``scale / 2`` where ``scale >> 1``)."""
    S, S_inv = np.diag([1.0, scale]), np.diag([1.0, 1.0 / scale])
    return _family([S @ Bk @ S_inv for Bk in _pair([-slope * p0, slope, 0.0], w0)])


@pytest.mark.parametrize("slope", [0.01, -0.01])
def test_slow_crossing_of_a_fast_pair_is_decided_by_its_own_error_bound(slope):
    """A 1e4 rad/s pair crossing at p0 = 3.7 with ``d Re lambda / dp = +-0.01`` 1/s per unit p (the narrow
    rig's classical loop on fixed wheels has a 12461 rad/s pair crossing at 16.49 m/s with -7e-3).

    On [0, 10] the largest side offset (1e-4 of the half interval, 5e-4 in p) moves it by 5e-6 1/s,
    inside the uniform band 1e-9 |lambda| = 1e-5 1/s: the counts either side were undecided
    ("leaves the axis within rounding on both sides"). Its own error bound, kappa 1e3 eps ||A||_F with
    kappa <= 3 and ||A||_F ~ 3e4, is ~2e-8 1/s, so the counts tell. Independent routes: the exact
    crossing (p0, w0) of the construction, and the unstable counts of LAPACK eigenvalues sampled at
    p0 -+ 0.05 (real part -+5e-4 1/s, 50 bands off the axis) and at the ends. The crossing's error is
    about eps kappa |lambda| / |slope| ~ 7e-10 in p (2e-10 relative; measured 3e-12): 1e-8 relative.
    """
    p0, w0, interval = 3.7, 1e4, (0.0, 10.0)
    coefficients = _slow_fast_pair(slope)

    def spectrum(p):
        return np.linalg.eigvals(sum(p**k * Ak for k, Ak in enumerate(coefficients)))
    for p in (p0 - 5e-4, p0 + 5e-4):      # the case the uniform band cannot decide
        lam = spectrum(p)
        pair = lam[np.argmin(np.abs(lam - 1j * w0))]
        assert 0.0 < abs(pair.real) < certify.ROUNDING * abs(pair)
    cert = certify_polynomial(coefficients, interval, "p")
    (crossing,) = cert.crossings
    assert cert.tangencies == ()
    assert abs(crossing.value - p0) <= 1e-8 * p0 and abs(crossing.frequency_rad_s - w0) <= 1e-10 * w0
    assert crossing.kind == "flutter"
    sampled = {p: int(np.sum(spectrum(p).real > 0.0)) for p in (0.0, p0 - 0.05, p0 + 0.05, 10.0)}
    assert crossing.eigenvalues == sampled[p0 + 0.05] - sampled[p0 - 0.05] == (2 if slope > 0 else -2)
    assert crossing.direction == ("destabilising" if slope > 0 else "stabilising")
    assert sampled[0.0] == sampled[p0 - 0.05] and sampled[10.0] == sampled[p0 + 0.05]
    assert cert.stable_intervals == ([(0.0, crossing.value)] if slope > 0 else [(crossing.value, 10.0)])


def test_slow_crossing_of_an_ill_conditioned_pair_stays_undecided():
    """The same crossing with the pair's block scaled by diag(1, 100) (kappa ~ 50): its own error bound
    (~6e-6 1/s) is wider than the 5e-6 1/s it moves at the largest offset, so neither band tells the
    direction and the certificate refuses, naming what it tried."""
    with pytest.raises(NumericalError, match=r"within rounding on both sides \(its own error bound too.*offsets "
                                             r"tried \[t\] 0.0001 \(band 1e-05 1/s\), 0.0001 \(band 6"):
        certify_polynomial(_slow_fast_pair(0.01, scale=100.0), (0.0, 10.0), "p")


def test_own_error_bound_only_for_isolated_eigenvalues():
    """``_Counter.conditioned``: a normal matrix's bands are 1e3 eps ||A||_F (kappa = 1), below the uniform
    band; a nearly defective pair (kappa ~ 1e10) keeps the uniform band."""
    normal = guardian._Counter([np.diag([-1.0, -2.0, -1e4])])
    lam, band = normal.conditioned(0.0)
    assert np.allclose(band, 1e3 * np.finfo(float).eps * np.linalg.norm([1.0, 2.0, 1e4]), rtol=1e-12, atol=0.0)
    jordan = guardian._Counter([np.array([[-1.0, 1e4, 0.0], [0.0, -1.0 - 1e-6, 0.0], [0.0, 0.0, -3.0]])])
    lam, band = jordan.conditioned(0.0)
    assert np.array_equal(band[np.abs(lam + 1.0) < 1e-3], guardian._band(lam)[np.abs(lam + 1.0) < 1e-3])


@pytest.mark.parametrize("end", [1.0, -1.0])
def test_crossing_near_an_end_takes_no_count_beyond_it(end):
    """``s(p) = alpha (p - p1) (p2 - p)`` on [0, 2] (mirrored, p -> -p, on [-2, 0]): a window from
    p1 = 2 - 3e-5, inside, to p2 = 2 + 3e-5, outside (not searched). The crossing moves its pair by
    alpha 6e-5 = 1e-4 1/s per unit p, so the side offset is 8 bands / 1e-4 = 8e-5 (band ~1e-9 1/s)
    and the old count beyond the end, at p1 + 8e-5, fell past p2: both sides stable, a tangency, and
    the unstable sliver (p1, 2] reported stable. Exact: one destabilising pair (+2) at p1 (mirrored:
    stabilising at -p1), stable [0, p1] only; LAPACK's counts inside the sliver (real parts >= 6e-10,
    1e5 times their error ~ eps ||A||) are 2. The crossing's error is about eps ||A|| / 1e-4 (||A|| ~ 7):
    2e-11; 1e-10 allowed."""
    alpha, p1, p2, w0 = 5.0 / 3.0, 2.0 - 3e-5, 2.0 + 3e-5, 1.0
    coefficients = _pair([-alpha * p1 * p2, end * alpha * (p1 + p2), -alpha], w0)
    interval = (0.0, 2.0) if end > 0 else (-2.0, 0.0)
    cert = certify_polynomial(coefficients, interval, "p")
    (crossing,) = cert.crossings
    assert cert.tangencies == () and crossing.kind == "flutter"
    assert abs(crossing.value - end * p1) <= 1e-10 and abs(crossing.frequency_rad_s - w0) <= 1e-12
    assert (crossing.direction, crossing.eigenvalues) == (("destabilising", 2) if end > 0 else ("stabilising", -2))
    assert cert.stable_intervals == ([(0.0, crossing.value)] if end > 0 else [(crossing.value, 0.0)])
    for p in end * np.linspace(p1, 2.0, 5)[1:]:
        assert int(np.sum(np.linalg.eigvals(sum(p**k * Ak for k, Ak in enumerate(coefficients))).real > 0)) == 2


def test_crossing_at_an_end_or_within_rounding_of_it():
    """``s(p) = -(p - 1) (p - 3)``: an interval that starts (or ends) at the crossing p = 1 keeps its
    direction (destabilising, +2, from the count beyond the end) and stable intervals. With the pair
    at 1e4 rad/s on [1 - 1e-9, 2] the end is within the eigenvalue's own error bound of the axis
    (real part -2e-9 1/s, bound 1e3 eps ||A||_F ~ 3e-9): the direction still comes from beyond the
    end, but the sliver [1 - 1e-9, 1] is not reported stable (before, on that outside count alone).
    The crossing's error is about 10 eps ||A|| / |ds/dp| = 1e-11 (measured 1.3e-13)."""
    slow, fast = _pair([-3.0, 4.0, -1.0], 1.0), _pair([-3.0, 4.0, -1.0], 1e4)
    for coefficients, interval, stable_intervals in ((slow, (1.0, 2.0), []), (slow, (0.0, 1.0), [(0.0, 1.0)]),
                                                     (fast, (1.0, 2.0), []), (fast, (1.0 - 1e-9, 2.0), [])):
        cert = certify_polynomial(coefficients, interval, "p")
        (crossing,) = cert.crossings
        assert abs(crossing.value - 1.0) <= 1e-11
        assert (crossing.direction, crossing.eigenvalues) == ("destabilising", 2)
        assert cert.stable_intervals == stable_intervals and not cert.stable


def test_spurious_kronecker_roots_are_rejected():
    """``A(p) = diag(2 + p, -4) (+) pair``: at p = 2 the eigenvalues +-4 make ``A (+) A`` singular, off the
    axis. The pair's ``s(p) = p - 3.5`` crosses at 3.5; nothing is stable (2 + p > 0 throughout)."""
    pair = _pair([-3.5, 1.0, 0.0], 2.0)
    coefficients = [np.zeros((4, 4)) for _ in range(2)]
    coefficients[0][:2, :2] = np.diag([2.0, -4.0])
    coefficients[1][:2, :2] = np.diag([1.0, 0.0])
    for k in range(2):
        coefficients[k][2:, 2:] = pair[k]
    cert = certify_polynomial(coefficients, (0.0, 5.0), "p")
    (crossing,) = cert.crossings
    assert crossing.kind == "flutter" and abs(crossing.value - 3.5) <= 1e-12 and crossing.direction == "destabilising"
    assert cert.rejected >= 1
    assert cert.stable_intervals == [] and not cert.stable


@pytest.mark.parametrize("modal", [True, False])
@pytest.mark.parametrize("degree", [1, 2])
@pytest.mark.parametrize("varying", [5, 3])
def test_shift_inverted_operator_is_the_kronecker_pencils(degree, varying, modal):
    """The operator on the rows that vary (all 5, or 3 of 5 as a blade's velocity rows) against the
    Kronecker pencil ``K(t) = sum t^k (B_k (+) B_k)`` formed on a random 5 x 5 polynomial: its
    nonzero eigenvalues are ``1 / (t - s)`` of the pencil's finite roots ``t``, every one of them
    (each root has a symmetric eigenvector ``x_i x_j^T + x_j x_i^T``), in the modal coordinates of
    ``A(s)`` and in its Schur coordinates."""
    import scipy.linalg

    rng = np.random.default_rng(7)
    n = 5
    B = [rng.standard_normal((n, n)) - 3.0 * np.eye(n) * (k == 0) for k in range(degree + 1)]
    for Bk in B[1:]:
        Bk[varying:] = 0.0
    shift = 0.3
    op = guardian._ShiftInverted(B, shift, modal=modal)
    assert op.r == varying and op.size == degree * varying * n and op.route == ("modal" if modal else "schur")
    lam = np.linalg.eigvals(B[0] + shift * B[1] + (shift**2 * B[2] if degree == 2 else 0.0))
    separation = np.min(np.abs(lam[:, None] + lam[None, :])) / np.max(np.abs(lam))   # both members of each pair
    assert op.separation == pytest.approx(separation, rel=1e-8)
    eye = np.eye(n)
    ksum = [np.kron(Bk, eye) + np.kron(eye, Bk) for Bk in B]
    N = n * n
    if degree == 1:
        L, M = -ksum[0], ksum[1]                                      # -(K0) x = t K1 x
    else:                                                             # [x; t x]
        Z, I = np.zeros((N, N)), np.eye(N)
        L = np.block([[Z, I], [-ksum[0], -ksum[1]]])
        M = np.block([[I, Z], [Z, ksum[2]]])
    roots = scipy.linalg.eigvals(L, M)
    roots = roots[np.isfinite(roots) & (np.abs(roots) < 1e6)]
    theta = np.linalg.eigvals(np.column_stack([op.matvec(e) for e in np.eye(op.size)]))
    found = shift + 1.0 / theta[np.abs(theta) > 1e-6]   # 0 (a Jordan block where B_2 is singular) is infinity
    for t in found:                      # every root of the operator is a root of the pencil
        assert np.min(np.abs(roots - t)) <= 1e-8 * max(1.0, abs(t))
    for t in roots:                      # and every root of the pencil is found
        assert np.min(np.abs(found - t)) <= 1e-8 * max(1.0, abs(t))


def test_discs_cover_without_a_gap_only():
    """``_reached`` chains discs ``(shift, radius)`` rightwards from a covered point and stops at a gap."""
    assert guardian._reached([(0.0, 0.5)], -1.0) == -1.0                       # the centre alone: a gap at -1
    assert guardian._reached([(0.0, 0.5), (-1.0, 0.6)], -1.0) == 0.5            # -1 reaches the centre's disc
    assert guardian._reached([(0.0, 0.5), (-1.0, 0.6), (0.9, 0.3)], -1.0) == 0.5   # (0.5, 0.6) uncovered
    assert guardian._reached([(0.0, 0.5), (-1.0, 0.6), (0.9, 0.3), (0.6, 0.2)], -1.0) == 1.2


def test_a_missed_crossing_is_an_error_not_an_answer(monkeypatch):
    """With the flutter roots withheld, the Ziegler system's counts (2 unstable at the ends of
    [-3, 3], 0 in the middle) contradict "no crossing": the certificate must refuse."""
    coefficients, _, _ = _ziegler()
    monkeypatch.setattr(guardian, "_flutter_roots", lambda B, stats: np.zeros(0, dtype=complex))
    with pytest.raises(NumericalError, match="a crossing was missed"):
        certify_polynomial(coefficients, (-3.0, 3.0))


def test_undamped_gyroscopic_string_is_refused():
    """Undamped and follower-free, the moving string's spectrum is symmetric about the imaginary axis
    at every speed (gyroscopic conservative), so ``det(A (+) A) = 0`` for every c: undecidable."""
    model = _moving("string", "sine", 8, damping=0.0)
    with pytest.raises(NumericalError, match="symmetric about the imaginary axis"):
        certify_stability(model, None, "speed", (0.0, 20.0))


def test_eigenvalue_fixed_at_zero_is_refused():
    A0 = np.diag([0.0, -1.0])
    with pytest.raises(NumericalError, match="eigenvalue within rounding of 0 at every probe point"):
        certify_polynomial([A0, np.diag([0.0, 1.0])], (0.0, 0.5))


# ----------------------------------------------------------------------------------------------
# Adapter


def test_parameter_that_multiplies_the_mass_is_refused():
    model = sb.ParametricSystem(_blade("beam"), sb.Operation(tension=300.0),
                                loads=[sb.Load("damper", 0.5), sb.Load("mass", 0.01, at=0.3)],
                                discretisation=sb.Discretisation(terms=6))
    with pytest.raises(StudyError, match=r"load\.1\.value: multiplies the mass matrix"):
        certify_stability(model, None, "load.1.value", (0.0, 1.0))
    with pytest.raises(StudyError, match="not an affine parameter"):
        certify_stability(model, None, "width", (0.0, 1.0))
    with pytest.raises(StudyError, match="start < stop"):
        certify_stability(model, None, "tension", (300.0, 200.0))


def test_non_polynomial_state_matrix_is_refused(monkeypatch):
    model = _moving("beam", "sine", 6)
    original = certify._state_matrix

    def cubic(system, K, sign, point):
        return original(system, K, sign, point) + 1e-3 * point["speed"] ** 3

    monkeypatch.setattr(certify, "_state_matrix", cubic)
    with pytest.raises(NumericalError, match="not a polynomial of degree 2"):
        certify_stability(model, None, "speed", (0.0, 10.0))


def test_tension_is_affine_and_certificate_json_shape():
    """Degree 1 in the tension; a pinned beam at 30 m/s on fixed wheels diverges where
    ``R = rho A c^2 - E I (pi / l)^2`` (the closed form solved for R); the JSON is CONFIG.md's."""
    model = _moving("beam", "sine", 8)
    blade = model.blade
    r_cr = model.mass_per_length * 30.0**2 - blade.bending_stiffness * (math.pi / blade.span) ** 2
    cert = certify_stability(model, None, "tension", (50.0, 400.0), speed=30.0)
    assert cert.degree == 1
    assert abs(cert.crossings[-1].value - r_cr) <= 1e-8 * r_cr
    assert cert.crossings[-1].direction == "stabilising"
    out = json.loads(json.dumps(cert.to_dict()))
    assert list(out) == ["parameter", "interval", "stable", "stable_intervals", "crossings"]
    assert out["parameter"] == "tension" and out["interval"] == [50.0, 400.0]
    assert set(out["crossings"][0]) == {"value", "frequency_rad_s", "kind", "direction"}
    assert out["stable_intervals"][-1] == [cert.crossings[-1].value, 400.0]
    assert set(cert.diagnostics()) >= {"shifts", "solves", "seconds"}


def test_docstring_example_runs(monkeypatch):
    """certify_stability's example (HINF2 on the 30-term rig, counterweight speed range) holds to its
    printed digits (3e-9 relative, within the certificate's 1e-8): its edges are the dense scans' of
    the flagship report (certified_0.json)."""
    import doctest

    monkeypatch.chdir(ROOT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = doctest.testmod(certify, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0


def test_rounding_band_is_the_projects():
    assert certify.ROUNDING == limits.ROUNDING


# ----------------------------------------------------------------------------------------------
# Against dense sampling of a damped beam's closed loop


def _narrow_rig(terms):
    base = sb.load_study("examples/narrow_rig_robustness.toml")
    data = copy.deepcopy(base.data)
    data["discretisation"]["terms"] = terms
    return sb.parse_study(data, source=f"narrow rig, {terms} terms")


@pytest.mark.parametrize("name, eta, interval", [("LQG1", 1.0, (0.0, 60.0)), ("HINF2", 0.0, (35.0, 45.0))])
def test_closed_loop_agrees_with_dense_sampling(name, eta, interval):
    """The narrow rig on 8 polynomial terms (38-state closed loop with LQG1, 31 with HINF2), u = -K y.

    2001 samples of the spectral abscissa (sawblade.limits: its own closed-loop assembly) must agree
    with the certificate at every sample farther than one step from a crossing, and every sign change
    of the samples must lie within a step of a certified crossing.
    """
    from sawblade.studies import design

    study = _narrow_rig(8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K = design(study, name).controller
    model = study.model()
    cert = certify_stability(model, K, "speed", interval, eta=eta)
    assert cert.crossings
    values = np.linspace(*interval, 2001)
    step = values[1] - values[0]
    model_eta = model.with_discretisation()
    model_eta.parameters["eta"] = eta
    sampled = np.array([limits.closed_loop_abscissa(model_eta, K, "speed", v) < 0.0 for v in values])
    certified = np.array([any(lo <= v <= hi for lo, hi in cert.stable_intervals) for v in values])
    edges = np.array([c.value for c in cert.crossings])
    far = np.array([np.min(np.abs(edges - v)) > step for v in values])
    assert np.array_equal(sampled[far], certified[far])
    for i in np.flatnonzero(sampled[1:] != sampled[:-1]):
        assert np.any((edges >= values[i] - 1e-12) & (edges <= values[i + 1] + 1e-12))


# ---------------------------------------------------------------------------------------------
# against dense sampling on the rig's five named designs, and against the cutting-load bisection


@pytest.fixture(scope="module")
def rig_designs():
    """The five named designs of the narrow rig at 10 terms (designed at 40 m/s, u = -K y)."""
    import tomllib

    from sawblade.studies import design_all

    data = tomllib.loads((ROOT / "examples" / "narrow_rig_robustness.toml").read_text())
    data["discretisation"]["terms"] = 10
    data["controller"] = [t for t in data["controller"] if t["kind"] != "envelope"]
    study = sb.parse_study(data, source="rig")
    return study, {name: d.controller for name, d in design_all(study).items()}


def _abscissae(model, K, speeds):
    """The loop's spectral abscissa at each speed, its state matrix assembled (plant, then loop) apart from the
    certificate's polynomial: a quadratic in the speed (gyroscopic terms ~ c, axial stiffness ~ c^2), so three
    assemblies give it exactly, a fourth checks that, and the samples' eigenvalues are one batched call."""
    from sawblade.lti.loops import lft_matrices
    from sawblade.plant import plant_matrices

    def assembled(c):
        A, B, C, D, _ = plant_matrices(model.at(speed=c), model.actuators, model.sensors)
        return lft_matrices(A, B, C, D, 0, 0, K, -1)[0]

    nodes = np.array([0.0, 30.0, 60.0])
    coefficients = np.linalg.solve(np.vander(nodes, 3, increasing=True), np.stack([assembled(c).ravel() for c in nodes]))
    check = 17.3
    quadratic = (np.array([1.0, check, check**2]) @ coefficients).reshape(assembled(0.0).shape)
    assert np.max(np.abs(quadratic - assembled(check))) <= 1e-11 * np.max(np.abs(assembled(check)))
    n = quadratic.shape[0]
    alpha = np.empty(len(speeds))
    for start in range(0, len(speeds), 1000):
        c = np.asarray(speeds[start:start + 1000], dtype=float)
        stack = (np.vander(c, 3, increasing=True) @ coefficients).reshape(-1, n, n)
        alpha[start:start + c.size] = np.max(np.linalg.eigvals(stack).real, axis=1)
    return alpha


@pytest.mark.slow
@pytest.mark.parametrize("name", ["classical", "LQG1", "HINF1", "HINF2", "HINF3"])
def test_named_designs_agree_with_ten_thousand_samples(rig_designs, name):
    """10^4 speeds from 0 to 60 m/s: every sample's verdict is the certificate's, and every sign change
    of the sampled spectral abscissa lies in one grid step around a certified crossing (and the reverse)."""
    study, designs = rig_designs
    model = study.model()
    cert = certify_stability(model, designs[name], "speed", (0.0, 60.0))
    assert not cert.discs or guardian._reached(cert.discs, -1.0) > 1.0     # Arnoldi discs cover [-1, 1]
    speeds = np.linspace(0.0, 60.0, 10_001)
    step = speeds[1] - speeds[0]
    alpha = _abscissae(model, designs[name], speeds)
    band = 1e-9 * np.maximum(1.0, np.abs(alpha)) + 1e-7
    decided = np.abs(alpha) > band
    inside = np.array([any(lo <= c <= hi for lo, hi in cert.stable_intervals) for c in speeds])
    assert np.all((alpha[decided] < 0) == inside[decided])
    changes = speeds[1:][np.diff(np.sign(alpha)) != 0]
    values = np.array([c.value for c in cert.crossings])
    for c in changes:
        assert values.size and np.min(np.abs(values - c)) <= 1.01 * step
    # each crossing moves the count of right-half-plane eigenvalues as its kind and direction say
    for c in cert.crossings:
        delta = 1e-6 * max(1.0, c.value)
        counts = [int(np.sum(limits.spectrum(model, designs[name], "speed", v).real > 0))
                  for v in (c.value - delta, c.value + delta)]
        change = (1 if c.kind == "divergence" else 2) * (1 if c.direction == "destabilising" else -1)
        assert counts[1] - counts[0] == change, (c, counts)


@pytest.mark.parametrize("name", ["LQG1", "HINF2"])
def test_modal_and_schur_coordinates_give_one_certificate(rig_designs, monkeypatch, name):
    """The rig's speed certificates with the flutter operator in the modal coordinates of each shift
    (where accepted) and in its Schur coordinates only (MODAL_CONDITION = 0 refuses every modal form):
    the same crossings, kinds and directions, their values equal to 1e-9 relative (both are Newton
    refinements on A(p) from Ritz values that differ at the Arnoldi tolerance)."""
    study, designs = rig_designs
    model = study.replace("operation.eta", 0.0).model()
    coefficients = certify.state_polynomial(model, designs[name], "speed", (0.0, 60.0))
    routes = []
    original = guardian._ShiftInverted.__init__

    def recording(self, *args, **kwargs):
        original(self, *args, **kwargs)
        routes.append(self.route)
    monkeypatch.setattr(guardian._ShiftInverted, "__init__", recording)
    modal = certify_polynomial(coefficients, (0.0, 60.0), "speed")
    used = set(routes)
    monkeypatch.setattr(guardian, "MODAL_CONDITION", 0.0)
    routes.clear()
    schur = certify_polynomial(coefficients, (0.0, 60.0), "speed")
    assert "modal" in used and set(routes) == {"schur"}
    assert len(modal.crossings) == len(schur.crossings) >= 2
    for a, b in zip(modal.crossings, schur.crossings):
        assert (a.kind, a.direction, a.eigenvalues) == (b.kind, b.direction, b.eigenvalues)
        assert a.value == pytest.approx(b.value, rel=1e-9, abs=1e-9)
    assert len(modal.stable_intervals) == len(schur.stable_intervals)


def test_lqg1_window_edges_to_1e8(rig_designs):
    """LQG1 (an observer on the design plant) is stable only in a window around its design speed; the
    certificate's edges equal a bisection of the sampled spectral abscissa to 1e-8 relative."""
    import scipy.optimize

    study, designs = rig_designs
    model, K = study.model(), designs["LQG1"]
    cert = certify_stability(model, K, "speed", (0.0, 60.0))
    window = [iv for iv in cert.stable_intervals if iv[0] < 40.0 < iv[1]]
    assert len(window) == 1
    lo, hi = window[0]
    assert hi - lo < 10.0

    def alpha(c):
        return limits.closed_loop_abscissa(model, K, "speed", c)

    for edge in (lo, hi):
        if edge in (0.0, 60.0):
            continue
        delta = 1e-5 * edge
        assert alpha(edge - delta) * alpha(edge + delta) < 0
        root = scipy.optimize.brentq(alpha, edge - delta, edge + delta, xtol=1e-13, rtol=1e-15)
        assert root == pytest.approx(edge, rel=1e-8)


@pytest.mark.slow
def test_rig_classical_on_fixed_wheels_slow_spill_over_crossing():
    """The narrow rig at its 30 terms, classical design, fixed wheels, 0-35 m/s (was undecided: a 12461 rad/s
    pair crosses at 16.49 m/s with d Re lambda / dc = -6.9e-3 1/s per m/s, 1.2e-5 1/s at the largest side
    offset against a band of 1.25e-5; kappa = 2.5, its own bound 2e-7 1/s). Independent route: the loop's
    eigenvalues by sawblade.limits (its own assembly): the pair's real part bisected (brentq) on
    c -+ 0.05 m/s, and the unstable counts there. Location error ~ eps kappa ||A||_F / |d Re lambda / dc|
    = 2.2e-16 * 2.5 * 3.9e5 / 6.9e-3 ~ 3e-8 m/s (2e-9 relative; measured 2e-11): 1e-8 relative."""
    import scipy.optimize

    from sawblade.studies import design

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)     # transducers on nodes of modes 3 and 6
        study = sb.load_study(ROOT / "examples" / "narrow_rig_robustness.toml").replace("operation.eta", 0.0)
        K = design(study, name="classical").controller
    model = study.model()
    cert = certify_stability(model, K, "speed", (0.0, 35.0))
    flutter, divergence = cert.crossings
    assert (flutter.kind, flutter.direction, flutter.eigenvalues) == ("flutter", "stabilising", -2)
    assert (divergence.kind, divergence.direction, divergence.eigenvalues) == ("divergence", "destabilising", 1)
    assert cert.stable_intervals == [] and cert.tangencies == ()

    def pair(c):
        lam = limits.spectrum(model, K, "speed", c)
        return lam[np.argmin(np.abs(lam - 1j * flutter.frequency_rad_s))]
    root = scipy.optimize.brentq(lambda c: pair(c).real, flutter.value - 0.05, flutter.value + 0.05, xtol=1e-13)
    assert abs(root - flutter.value) <= 1e-8 * root
    assert abs(abs(pair(root).imag) - flutter.frequency_rad_s) <= 1e-8 * flutter.frequency_rad_s
    for crossing in cert.crossings:
        counts = [int(np.sum(limits.spectrum(model, K, "speed", crossing.value + d).real > 0.0)) for d in (-0.05, 0.05)]
        assert counts[1] - counts[0] == crossing.eigenvalues


def test_cutting_load_limit_equals_the_bisection():
    """The wide blade's largest stable cutting load, open loop: the certificate's first destabilising
    crossing equals :func:`sawblade.closedloop.limits.stability_limit`'s bracket (tolerance 1e-6)."""
    study = sb.load_study(ROOT / "examples" / "wide_blade_cutting_control.toml")
    model = study.model()
    limit = limits.stability_limit(model, "load.0.value", upper=60e3, tolerance=1e-6)
    cert = certify_stability(model, None, "load.0.value", (0.0, 60e3))
    first = cert.crossings[0]
    assert first.direction == "destabilising"
    stable, unstable = limit.bracket
    assert stable - 1e-6 * 60e3 <= first.value <= unstable + 1e-6 * 60e3
    assert cert.stable_intervals[0][1] == pytest.approx(first.value)


def test_a_sub_interval_read_off_equals_its_own_certificate():
    """The window of ``test_window_narrower_than_a_grid_step_is_found`` certified over [0, 60] and read
    off on [0, 37.3] (one crossing inside, one outside), [37.5, 50] (none) and [37.25, 37.35] (inside
    the window): the same crossings (1e-10 relative, as there), intervals and verdicts as certifying
    each anew."""
    p0, h, alpha, w0 = 37.3, 0.1, 0.5, 7.0
    coefficients = _family(_pair([alpha * (h * h - p0 * p0), 2 * alpha * p0, -alpha], w0))
    wide = certify_polynomial(coefficients, (0.0, 60.0), "p")
    for sub in ((0.0, 37.3), (37.5, 50.0), (37.25, 37.35)):
        read, own = wide.restricted(sub), certify_polynomial(coefficients, sub, "p")
        assert read.interval == own.interval == sub and read.stable == own.stable
        assert [c.direction for c in read.crossings] == [c.direction for c in own.crossings]
        for a, b in zip(read.crossings, own.crossings):
            assert a.value == pytest.approx(b.value, rel=1e-10)
        assert len(read.stable_intervals) == len(own.stable_intervals)
        for a, b in zip(read.stable_intervals, own.stable_intervals):
            assert a == pytest.approx(b, rel=1e-10)
    assert wide.restricted((37.5, 50.0)).stable and not wide.restricted((37.25, 37.35)).stable_intervals
    with pytest.raises(StudyError):
        wide.restricted((-1.0, 10.0))


def test_design_point_certificates_certify_the_widest_interval_once(monkeypatch):
    """A grid's 0-30 kN/m and a limit's 0-60 kN/m of one loop: one certificate, over 0-60 kN/m."""
    from sawblade.studies.certified import DesignPointCertificates

    study = sb.load_study(ROOT / "examples" / "wide_blade_cutting_control.toml")
    asked = []
    real = certify.certify_stability

    def counted(system, K, parameter, interval, *args, **kwargs):
        asked.append(tuple(interval))
        return real(system, K, parameter, interval, *args, **kwargs)

    monkeypatch.setattr(certify, "certify_stability", counted)
    store = DesignPointCertificates(study.model().with_discretisation(terms=(6, 4)))
    store.plan("load.0.value", (0.0, 60e3))
    narrow = store.certify("open loop", None, "load.0.value", (0.0, 30e3))
    wide = store.certify("open loop", None, "load.0.value", (0.0, 60e3))
    assert asked == [(0.0, 60e3)]
    assert narrow.to_dict() == wide.restricted((0.0, 30e3)).to_dict() and narrow.interval == (0.0, 30e3)
