"""Hankel singular values from square-root factors of the gramians, against values known exactly."""

import warnings

import control as ct
import numpy as np
import pytest

from sawblade.control.reduce import hankel_singular_values, reduce_controller, reduce_plant
from sawblade.lti.norms import hankel_singular_values_matrices, hinf_norm, lyapunov_factor


def balanced_siso(sigma, b):
    """A SISO realisation whose gramians are both ``diag(sigma)`` by construction.

    With ``B = b``, ``C = b^T`` and ``A_ij = -b_i b_j / (sigma_i + sigma_j)``,
    ``A S + S A^T = -b b^T`` and ``A^T S + S A = -b b^T`` hold entry by entry
    (``S = diag(sigma)``); ``A`` is minus a Cauchy-type Hadamard product of
    positive definite matrices, so it is stable.
    """
    sigma, b = np.asarray(sigma, float), np.asarray(b, float)
    A = -np.outer(b, b) / (sigma[:, None] + sigma[None, :])
    return A, b[:, None], b[None, :]


def similar(A, B, C, seed=0, condition=1e3):
    """The same system in coordinates ``x = T z`` with ``cond(T) = condition``."""
    rng = np.random.default_rng(seed)
    n = A.shape[0]
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    T = U @ np.diag(np.geomspace(1.0, condition, n)) @ V
    Ti = np.linalg.inv(T)
    return Ti @ A @ T, Ti @ B, C @ T


def test_decoupled_diagonal_system_gives_b_c_over_2a():
    # x_i' = -a_i x_i + b_i u_i, y_i = c_i x_i: gramians b_i^2 / 2a_i and c_i^2 / 2a_i, HSV |b_i c_i| / 2a_i
    a = np.array([0.5, 3.0, 40.0, 700.0, 9e3])
    b = np.array([1.0, -2.0, 0.3, 5.0, 1e-3])
    c = np.array([2.0, 1.0, -7.0, 0.01, 4.0])
    exact = np.sort(np.abs(b * c) / (2 * a))[::-1]
    for method in ("hammarling", "eigen"):
        got = hankel_singular_values_matrices(np.diag(-a), np.diag(b), np.diag(c), method)
        np.testing.assert_allclose(got, exact, rtol=1e-13)
    got = hankel_singular_values(ct.ss(np.diag(-a), np.diag(b), np.diag(c), np.zeros((5, 5))))
    np.testing.assert_allclose(got, exact, rtol=1e-13)


@pytest.mark.parametrize("seed", [0, 1])
def test_balanced_realisation_by_construction(seed):
    sigma = np.array([2.0, 0.7, 0.1, 3e-2, 4e-3, 1e-4, 2e-6])
    b = np.array([1.0, 0.8, 1.5, 0.4, 0.9, 0.2, 0.05])
    A, B, C = balanced_siso(sigma, b)
    S = np.diag(sigma)
    assert np.allclose(A @ S + S @ A.T, -B @ B.T, atol=1e-15) and np.allclose(A.T @ S + S @ A, -C.T @ C, atol=1e-15)
    A2, B2, C2 = similar(A, B, C, seed)   # cond(T) = 1e3: rounding grows by up to cond(T)^2
    # Hammarling's factors keep the relative accuracy of the small values (measured: <= 1.3e-9 relative
    # for all seven, against 1.9 relative for the smallest with control.hsvd); the eigen route has an
    # absolute accuracy of about eps cond(T)^2 sigma_1
    got = hankel_singular_values_matrices(A2, B2, C2, "hammarling")
    np.testing.assert_allclose(got, sigma, rtol=1e-8)
    got = hankel_singular_values_matrices(A2, B2, C2, "eigen")
    np.testing.assert_allclose(got, sigma, rtol=1e-8, atol=1e-11 * sigma[0])
    np.testing.assert_allclose(hankel_singular_values(ct.ss(A2, B2, C2, 0.0)), sigma, rtol=1e-8)


def test_non_minimal_state_gives_an_exact_zero_never_nan():
    sigma = np.array([1.0, 0.25, 1e-2, 1e-3])
    b = np.array([1.0, 0.5, 0.7, 0.1])
    A, B, C = balanced_siso(sigma, b)
    # a fifth state, driven by none of the inputs but seen by the output: uncontrollable, HSV exactly 0
    A = np.block([[A, np.zeros((4, 1))], [np.zeros((1, 4)), -np.ones((1, 1)) * 5.0]])
    B = np.vstack([B, [[0.0]]])
    C = np.hstack([C, [[3.0]]])
    A2, B2, C2 = similar(A, B, C, seed=3, condition=1e2)
    for method in ("hammarling", "eigen"):
        got = hankel_singular_values_matrices(A2, B2, C2, method)
        assert np.all(np.isfinite(got)) and np.all(got >= 0) and np.all(np.diff(got) <= 0)
        np.testing.assert_allclose(got[:4], sigma, rtol=1e-9)
        assert got[4] <= 1e-12 * sigma[0]
    # and the truncation bound of the four-state model is 2 x that (numerically) zero value
    red = reduce_plant(ct.ss(A2, B2, C2, 0.0), order=4, method="balanced", damping_threshold=0.0)
    assert np.all(np.isfinite(red.hankel_singular_values)) and red.error_bound <= 1e-11
    error, _ = hinf_norm(ct.ss(A2, B2, C2, 0.0) - red.system)
    assert error <= 1e-8


def test_factor_reproduces_the_gramian():
    rng = np.random.default_rng(5)
    A = rng.standard_normal((6, 6)) - 4 * np.eye(6)
    B = rng.standard_normal((6, 2))
    L = lyapunov_factor(A, B)
    assert np.allclose(A @ L @ L.T + L @ L.T @ A.T, -B @ B.T, atol=1e-12)


def test_rig_controller_hsvs_and_order_six_bound(rig_design):
    P, K = rig_design.plant, rig_design.controller
    hsv = hankel_singular_values(K)
    assert hsv.size == 12 and np.all(np.isfinite(hsv)) and np.all(np.diff(hsv) <= 0) and hsv[-1] >= 0
    # the largest (1.00350 on the plant with its transducer point as an element end; 1.00347 on the
    # 30-term plant before, 4.7e-5 off its exact poles) and the two methods of factorisation agree
    assert hsv[0] == pytest.approx(1.003503, rel=1e-5)
    np.testing.assert_allclose(hankel_singular_values(K, "eigen")[:10], hsv[:10], rtol=1e-8)
    red = reduce_controller(P, K, 6)
    assert red.order == 6 and red.stable
    np.testing.assert_allclose(red.hankel_singular_values, hsv, rtol=1e-8, atol=1e-12)
    assert red.error_bound == pytest.approx(2 * hsv[6:].sum(), rel=1e-12)
    assert red.error_bound == pytest.approx(8.853e-4, rel=1e-3)       # not 0.01085 (a NaN shifting it one order)
    error, _ = hinf_norm(K - red.K)
    assert error <= red.error_bound


@pytest.fixture(scope="module")
def rig_design():
    from pathlib import Path

    import sawblade as sb
    from sawblade.studies.designs import design

    study = sb.load_study(Path(__file__).parent.parent / "examples" / "narrow_rig_control.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return design(study)
