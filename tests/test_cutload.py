"""The largest certified cutting load (sawblade.closedloop.cutload; issue #14 item 3).

Validated against: the closed-form stability limit of a two-degree-of-freedom
circulatory (follower-loaded) system under one velocity-feedback gain and its
closed-form optimum (Routh-Hurwitz), finite differences of the limit's
gradient, a window of instability built by hand, and, on a small wide-blade
plate, the cutting-load bisection of :func:`sawblade.closedloop.limits.stability_limit`
and dense eigenvalue sampling of the certified range.
"""

import copy
import math
import warnings

import numpy as np
import pytest

import sawblade as sb
from sawblade.closedloop.cutload import AffineLoop, LoadLimitObjective, affine_loop, command_peak, load_limit
from sawblade.closedloop.limits import ROUNDING, stability_limit
from sawblade.control.structured import LoopPoint, StateSpaceStructure, StaticStructure, bfgs_max
from sawblade.errors import StudyError
from sawblade.lti.statespace import matrices, statespace
from sawblade.study.controllers import controller_settings

from test_envelope import ROOT

#: two modes (stiffness a, b; damping c1, c2) coupled by a circulatory load p: K(p) = [[a, p], [-p, b]]
A_, B_, C1_, C2_ = 1.0, 4.0, 0.02, 0.3


def _two_dof():
    """``q'' + diag(c1, c2) q' + K(p) q = e_2 u``, ``y = q_1'``: the actuator on dof 2, the sensor on dof 1."""
    K0 = np.diag([A_, B_])
    N = np.array([[0.0, 1.0], [-1.0, 0.0]])
    A0 = np.block([[np.zeros((2, 2)), np.eye(2)], [-K0, -np.diag([C1_, C2_])]])
    A1 = np.zeros((4, 4))
    A1[2:, :2] = -N
    B2 = np.array([[0.0], [0.0], [0.0], [1.0]])
    C2 = np.array([[0.0, 0.0, 1.0, 0.0]])
    return AffineLoop(LoopPoint(A0, B2.copy(), B2, C2.copy(), C2, {}), A1, "p")


def _closed_form_limit(k):
    """The stability limit of ``u = -k y`` by Routh-Hurwitz.

    The characteristic polynomial is ``s^4 + a3 s^3 + a2 s^2 + a1 s + a0`` with
    ``a3 = c1 + c2``, ``a2 = a + b + c1 c2``, ``a1 = c1 b + c2 a - k p``,
    ``a0 = a b + p^2``; it is Hurwitz iff the coefficients are positive and
    ``g = a3 a2 a1 - a1^2 - a3^2 a0 > 0``, a concave quadratic in ``p`` (positive
    at 0), so the limit is its positive root.
    """
    a3, a2, e = C1_ + C2_, A_ + B_ + C1_ * C2_, C1_ * B_ + C2_ * A_
    roots = np.roots([-k * k - a3**2, -a3 * a2 * k + 2 * e * k, a3 * a2 * e - e * e - a3**2 * A_ * B_])
    return float(min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0))


def _optimum():
    """Over ``k``, ``g`` is largest at ``a1 = a3 a2 / 2``; then ``g > 0`` iff ``p^2 < a2^2 / 4 - a b``:
    ``p_max = sqrt(a2^2 / 4 - a b)`` at ``k* = (c1 b + c2 a - a3 a2 / 2) / p_max``."""
    a3, a2, e = C1_ + C2_, A_ + B_ + C1_ * C2_, C1_ * B_ + C2_ * A_
    p = math.sqrt(a2**2 / 4 - A_ * B_)
    return p, (e - a3 * a2 / 2) / p


def test_two_dof_limit_and_optimum_closed_form():
    """The limit of each gain to 1e-10; BFGS from the open loop reaches p_max (1.50499...) and k* to 1e-8."""
    loop = _two_dof()
    structure = StaticStructure(1, 1)
    for k in (0.0, -0.1, -0.5, 0.05):
        Acl, A1cl, _, _ = loop.closed(*structure.matrices(np.array([k])))
        found = load_limit(Acl, A1cl, 10.0)
        assert found.reached and abs(found.load - _closed_form_limit(k)) <= 1e-10 * found.load, (k, found.load)
    p_max, k_star = _optimum()
    assert abs(_closed_form_limit(k_star) - p_max) <= 1e-12 * p_max
    assert p_max > 2.0 * _closed_form_limit(0.0)          # the gain doubles the open loop's 0.731
    run = bfgs_max(LoadLimitObjective(loop, structure, 10.0), np.array([0.0]), 100)
    assert abs(math.exp(-run.value) - p_max) <= 1e-8 * p_max
    assert abs(run.theta[0] - k_star) <= 1e-4 * abs(k_star)


@pytest.mark.parametrize("order", [0, 2])
def test_limit_gradient_against_finite_differences(order):
    """``d(-log p*)/d theta`` (implicit function theorem) against central differences, static and order 2."""
    loop = _two_dof()
    rng = np.random.default_rng(2)
    if order == 0:
        structure, theta = StaticStructure(1, 1), np.array([-0.2])
    else:
        K = statespace(np.array([[-3.0, 1.0], [-1.0, -2.0]]), np.array([[0.3], [-0.2]]), np.array([[0.4, 0.1]]),
                       np.zeros((1, 1)))
        structure, theta = StateSpaceStructure.around(K)
    f = LoadLimitObjective(loop, structure, 10.0)
    F, g, _ = f(theta)
    assert math.isfinite(F) and np.linalg.norm(g) > 0
    for _ in range(3):
        d = rng.standard_normal(theta.size)
        h = 1e-6
        fd = (f(theta + h * d)[0] - f(theta - h * d)[0]) / (2 * h)
        assert abs(fd - g @ d) <= 1e-6 * max(abs(fd), np.linalg.norm(g) * np.linalg.norm(d)), (fd, g @ d)


def test_window_between_probes_found_by_tracking():
    """``A(p) = [[-1, p - 5 + s], [-(p - 5 - s) / 10, -1]]`` (``s^2 = 15``): eigenvalues
    ``-1 +- sqrt(1.5 - (p - 5)^2 / 10)``, unstable for ``|p - 5| < sqrt 5``. Probes beyond it miss the window; tracking a local maximum near it finds
    ``p* = 5 - sqrt 5``."""
    s = math.sqrt(15.0)
    A0 = np.array([[-1.0, -5.0 + s], [0.1 * (5.0 + s), -1.0]])
    A1 = np.array([[0.0, 1.0], [-0.1, 0.0]])
    for p in (1.0, 4.0, 6.5, 9.0):
        lam = np.linalg.eigvals(A0 + p * A1)
        disc = 1.5 - 0.1 * (p - 5.0) ** 2
        assert abs(np.max(lam.real) - (-1.0 + math.sqrt(max(disc, 0.0)))) <= 1e-12
    missed = load_limit(A0, A1, 20.0, hint=9.0)
    assert missed.load > 8.0                       # the window (2.76, 7.24) lies between 0 and 0.95 x 9
    found = load_limit(A0, A1, 20.0, hint=9.0, peaks=[4.0])
    assert abs(found.load - (5.0 - math.sqrt(5.0))) <= 1e-10


def test_command_peak_against_frequency_sampling():
    """The peak gain disturbance -> command of ``u = -k y`` against a dense frequency scan (to 1e-6)."""
    loop = _two_dof()
    k, p = -0.2, 0.9
    K = statespace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[k]]))
    got = command_peak(loop, K, p)
    Acl, A1cl, Bcl, _ = loop.closed(*(np.asarray(M, dtype=float) for M in matrices(K)))
    A = Acl + p * A1cl
    omega = np.concatenate([np.linspace(0.0, 5.0, 200001), np.geomspace(5.0, 1e3, 2000)])
    T = [abs((-k * loop.point.C2 @ np.linalg.solve(1j * w * np.eye(4) - A, Bcl))[0, 0]) for w in omega[::50]]
    w0 = omega[::50][int(np.argmax(T))]
    fine = np.linspace(w0 - 1e-3, w0 + 1e-3, 2001)
    peak = max(abs((-k * loop.point.C2 @ np.linalg.solve(1j * w * np.eye(4) - A, Bcl))[0, 0]) for w in fine)
    assert abs(got - peak) <= 1e-6 * peak, (got, peak)
    assert command_peak(loop, K, 2.0 * _closed_form_limit(k)) == math.inf


# ----------------------------------------------------------------------------------------------
# A small wide blade (6 x 3 terms), through the study file


WIDE = ROOT / "examples" / "wide_blade_cutting_control.toml"
TABLE = {"name": "CUT", "kind": "envelope", "objective": "cutting_load", "structure": "rate", "start": "rate",
         "envelope": {"load.0.value": "0:100000"}, "starts": 0, "grid": 8, "iterations": 20}


def _small(extra=None):
    data = copy.deepcopy(sb.load_study(WIDE).data)
    data["discretisation"]["terms"] = [6, 3]
    data["controller"] = [t for t in data["controller"] if t["name"] == "rate"] + [dict(TABLE, **(extra or {}))]
    return sb.parse_study(data, source="wide blade, 6 x 3 terms")


@pytest.fixture(scope="module")
def small():
    from sawblade.studies import design

    study = _small()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rate = design(study, "rate").controller
        cut = design(study, "CUT")
    return study.model(), rate, cut


def test_small_blade_limit_certified_bisection_and_sampling(small):
    """The certified limit rises above the start's and agrees with bisection and with dense sampling.

    Bisection (:func:`stability_limit`, relative bracket 1e-9) counts an
    eigenvalue unstable past ``1e-9 |lambda| + 1e3 eps max |lambda|`` (its
    rounding band), which moves its limit by that over ``d alpha / d p``
    (plus the bracket): that is the tolerance.
    """
    model, rate, cut = small
    summary = cut.details["cutting_load_design"]
    limit, decay = cut.details["limit"], summary["decay"]
    assert cut.details["certified"] and summary["crossing"]["kind"] == "flutter"
    assert decay > 0.0 and summary["optimised"] <= limit
    start = stability_limit(model, "load.0.value", rate, upper=100000.0, tolerance=1e-9, samples=41,
                            margin=decay).limit
    assert abs(summary["start_limit"] - start) <= 1e-6 * start
    plain = stability_limit(model, "load.0.value", rate, upper=100000.0, tolerance=1e-9, samples=41).limit
    assert limit > 1.05 * plain, (limit, plain)
    kept = stability_limit(model, "load.0.value", cut.controller, upper=100000.0, tolerance=1e-9, samples=41,
                           margin=decay).limit
    assert abs(kept - summary["optimised"]) <= 1e-6 * kept
    bisection = stability_limit(model, "load.0.value", cut.controller, upper=100000.0, tolerance=1e-9, samples=41)
    loop = affine_loop(model, "load.0.value", (0.0, 100000.0))
    Km = tuple(np.asarray(M, dtype=float) for M in matrices(cut.controller))
    Acl, A1cl, _, _ = loop.closed(*Km)
    found = load_limit(Acl, A1cl, 100000.0)
    band = ROUNDING * abs(found.eigenvalue) + 1e3 * np.finfo(float).eps * np.max(np.abs(np.linalg.eigvals(
        Acl + limit * A1cl)))
    tolerance = band / found.slope + 2e-9 * limit
    assert abs(bisection.limit - limit) <= tolerance, (bisection.limit, limit, tolerance)
    alphas = [np.max(np.linalg.eigvals(Acl + p * A1cl).real) for p in np.linspace(0.0, limit * (1 - 1e-6), 400)]
    assert max(alphas) < 0.0
    kept = [np.max(np.linalg.eigvals(Acl + p * A1cl).real) for p in np.linspace(0.0, summary["optimised"] * (1 - 1e-6),
                                                                                     200)]
    assert max(kept) < -decay
    assert np.max(np.linalg.eigvals(Acl + limit * (1 + 1e-6) * A1cl).real) > 0.0


@pytest.mark.parametrize("bad, message", [
    ({"envelope": {"speed": "0:60"}}, "load magnitude"),
    ({"envelope": {"load.0.value": "0:60000", "tension": "300:400"}}, "one range"),
    ({"objective": "cut"}, "allowed values"),
])
def test_cutting_load_keys_validated(bad, message):
    with pytest.raises(StudyError, match=message):
        controller_settings(dict(TABLE, **bad))


def test_cutting_load_settings():
    out = controller_settings(TABLE)
    assert out["objective"] == "cutting_load" and out["envelope"] == {"load.0.value": (0.0, 100000.0)}


def test_cutting_load_design_through_the_command_line(tmp_path):
    """``sawblade design --name CUT --out K.json``: the limit and its certificate saved with the controller."""
    import json

    from sawblade.cli import main
    from studyfile import to_toml as _toml

    data = copy.deepcopy(sb.load_study(WIDE).data)
    data["discretisation"]["terms"] = [6, 3]
    data.pop("robustness", None)
    data.pop("analysis", None)
    data["controller"] = [t for t in data["controller"] if t["name"] == "rate"] + [dict(TABLE, iterations=3)]
    path = tmp_path / "cut.toml"
    path.write_text(_toml(data))
    out = tmp_path / "K.json"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["design", str(path), "--name", "CUT", "--out", str(out)]) == 0
    saved = json.loads(out.read_text())
    assert saved["kind"] == "envelope" and saved["settings"]["objective"] == "cutting_load"
    assert saved["settings"]["envelope"] == {"load.0.value": [0.0, 100000.0]}
