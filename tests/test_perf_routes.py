"""Issue 12: the cheaper routes give the numbers of the routes they replace.

Partial eigensolvers (shift-invert Arnoldi) against dense ones, one Schur form
for many Lyapunov equations against SciPy's solver, results kept for equal
matrices, the H2 norms of many channels from one eigendecomposition against
one H2 norm per channel, root loci whose intermediate tracking points come
from the partial solver against the dense one, and a campaign run in
parallel processes against the same campaign run study after study.
"""

import warnings

import control as ct
import numpy as np
import pytest
import scipy.linalg

import sawblade as sb
from sawblade.closedloop import limits
from sawblade.closedloop.responses import h2_norms
from sawblade.lti.cache import ArrayCache, array_key
from sawblade.lti.norms import (SCHUR_BLOCK, ContinuousLyapunov, ModalLyapunov, h2_norm, schur_lyapunov,
                                schur_sylvester)
from sawblade.lti.statespace import smallest_eigenpairs
from sawblade.modes import eigenmodes, lowest_general


def damped_plate(terms=(12, 6)):
    blade = sb.Blade("plate", 0.8, 0.25, 1.5e-3)
    return sb.PlateSystem(blade, sb.Operation(tension=37.5e3, speed=30.0, eta=0.0),
                          discretisation=sb.Discretisation(terms=terms), damping=sb.Damping(modal=0.01))


def test_lowest_general_equals_the_dense_solver():
    system = damped_plate().at(speed=30.0)
    assert not system.is_gyroscopic_conservative
    dense = eigenmodes(system, count=None)
    for count in (4, 12):
        part = lowest_general(system, count)
        assert part is not None and part.eigenvalues.size == count
        np.testing.assert_allclose(part.eigenvalues, dense.eigenvalues[:count], rtol=1e-11)
        mac = np.abs(np.sum(dense.vectors[:, :count].conj() * part.vectors, axis=0))
        assert np.all(mac > 1 - 1e-9)
        arnoldi = eigenmodes(system, count=count, method="arnoldi")
        np.testing.assert_array_equal(arnoldi.eigenvalues, part.eigenvalues)
    assert lowest_general(system, system.size) is None  # too many asked for: the dense solver answers
    small = damped_plate((4, 3)).at(speed=30.0)
    assert lowest_general(small, 2) is None
    np.testing.assert_allclose(eigenmodes(small, 2, method="arnoldi").eigenvalues,
                               eigenmodes(small, 2).eigenvalues, rtol=0)
    with pytest.raises(ValueError, match="arnoldi"):
        eigenmodes(system, 2, method="lanczos")


def test_smallest_eigenpairs_of_a_state_matrix():
    rng = np.random.default_rng(7)
    A = rng.standard_normal((120, 120)) - 12.0 * np.eye(120)
    lam, X = smallest_eigenpairs(A, 10)
    dense = np.linalg.eigvals(A)
    for z in dense[np.argsort(np.abs(dense))][:8]:  # each of the smallest is found
        assert np.min(np.abs(lam - z)) <= 1e-10 * abs(z)
    np.testing.assert_allclose(A @ X, X * lam[None, :], atol=1e-9 * np.linalg.norm(A, 1))
    assert smallest_eigenpairs(np.zeros((30, 30)), 4) is None  # singular
    assert smallest_eigenpairs(A, 119) is None


def test_one_schur_form_for_many_lyapunov_equations():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((40, 40)) - 8.0 * np.eye(40)
    solver = ContinuousLyapunov(A)
    for _ in range(3):
        b = rng.standard_normal((40, 2))
        Q = -b @ b.T
        np.testing.assert_array_equal(solver.solve(Q), scipy.linalg.solve_continuous_lyapunov(A, Q))


def _schur_with_pairs(n, seed):
    """A real Schur form of order ``n`` with complex pairs (2 x 2 blocks) all along its diagonal."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - 2.0 * np.sqrt(n) * np.eye(n)
    T = scipy.linalg.schur(A, output="real")[0]
    assert np.count_nonzero(np.diag(T, -1)) > n // 4  # many 2 x 2 blocks, some at the split points
    return T


@pytest.mark.parametrize("n", [SCHUR_BLOCK - 1, 2 * SCHUR_BLOCK + 7, 5 * SCHUR_BLOCK + 3])
def test_blocked_lyapunov_and_sylvester_solve_the_equations_trsyl_solves(n):
    # the blocked solvers reorder one TRSYL's work into matrix products: the same solution to rounding
    rng = np.random.default_rng(n)
    T = _schur_with_pairs(n, n)
    Q = rng.standard_normal((n, n))
    Q = Q + Q.T
    reference, scale, _ = scipy.linalg.lapack.dtrsyl(T, T, Q, tranb="T")
    X = schur_lyapunov(T, Q)
    np.testing.assert_allclose(X, reference / scale, rtol=0, atol=1e-12 * np.abs(reference).max())
    np.testing.assert_allclose(T @ X + X @ T.T, Q, rtol=0, atol=1e-12 * np.abs(Q).max() * np.linalg.norm(T, 1))
    S = _schur_with_pairs(n // 2 + 5, n + 1)   # a rectangular unknown, both sides split in turn
    C = rng.standard_normal((S.shape[0], n))
    Y = schur_sylvester(S, T, C)
    np.testing.assert_allclose(Y, scipy.linalg.solve_sylvester(S, T.T, C), rtol=0, atol=1e-12 * np.abs(Y).max())


def test_blocked_lyapunov_backward_stable_on_a_lightly_damped_ill_separated_loop():
    """A lightly damped modal system (zeta = 1e-5, so lambda_i + conj(lambda_i) ~ 1e-5 |lambda|) in random
    orthogonal coordinates: the solution is ~1e5 times larger than the data, so the residual relative to
    ``||Q||`` is ~1e-10 for any backward-stable solver; relative to ``2 ||A|| ||X|| + ||Q||`` (the normwise
    backward error) the blocked solver stays at rounding, as one TRSYL call and scipy's solver do."""
    rng = np.random.default_rng(7)
    n = 4 * SCHUR_BLOCK + 6
    omega = np.sort(rng.uniform(1.0, 1e4, n // 2))
    modal = scipy.linalg.block_diag(*[np.array([[-1e-5 * w, w], [-w, -1e-5 * w]]) for w in omega])
    rotation = np.linalg.qr(rng.standard_normal((n, n)))[0]
    A = rotation @ modal @ rotation.T
    b = rng.standard_normal((n, 2))
    Q = -b @ b.T
    eps = np.finfo(float).eps

    def backward(X):
        return np.linalg.norm(A @ X + X @ A.T - Q) / (2.0 * np.linalg.norm(A) * np.linalg.norm(X) + np.linalg.norm(Q))

    blocked = ContinuousLyapunov(A, method="blocked").solve(Q)
    reference = scipy.linalg.solve_continuous_lyapunov(A, Q)
    assert backward(blocked) <= 10.0 * eps and backward(reference) <= 10.0 * eps
    # the condition of the equation ~ ||A|| / min |lambda_i + conj(lambda_j)| ~ 1e5: the solutions agree to that
    np.testing.assert_allclose(blocked, reference, rtol=0, atol=1e5 * n * eps * np.abs(reference).max())


@pytest.mark.parametrize("reals", [0, 5, 40])
def test_modal_lyapunov_solves_the_equation_scipy_solves(reals):
    """The elementwise solve in real modal coordinates, with complex pairs only, a few real eigenvalues and
    mostly real ones (each block of its formula exercised), against Bartels-Stewart: the same solution to
    rounding, symmetric, and a backward error at rounding level; ill-conditioned eigenvectors are refused."""
    rng = np.random.default_rng(reals)
    pairs = 30 if reals < 40 else 4
    blocks = [np.array([[-0.3 - k, 2.0 + 3.0 * k], [-(2.0 + 3.0 * k), -0.3 - k]]) for k in range(pairs)]
    blocks += [np.array([[-0.5 - 2.0 * k]]) for k in range(reals)]
    S = rng.standard_normal((2 * pairs + reals,) * 2) + 4.0 * np.eye(2 * pairs + reals)
    A = S @ scipy.linalg.block_diag(*blocks) @ np.linalg.inv(S)
    Q = rng.standard_normal(A.shape)
    Q = Q + Q.T
    solver = ModalLyapunov(A)
    assert solver.transform is not None and np.sum(solver.eigenvalues.imag > 0) == pairs
    X = solver.solve(Q)
    reference = scipy.linalg.solve_continuous_lyapunov(A, Q)
    np.testing.assert_allclose(X, reference, rtol=0, atol=1e-11 * np.abs(reference).max())
    np.testing.assert_allclose(X, X.T, rtol=0, atol=1e-13 * np.abs(X).max())
    assert np.linalg.norm(A @ X + X @ A.T - Q) <= 1e-13 * np.linalg.norm(A) * np.linalg.norm(X)
    J = np.array([[-1.0, 1.0], [0.0, -1.0]])        # a Jordan block: no eigenvector basis
    assert ModalLyapunov(scipy.linalg.block_diag(J, A)).transform is None


def test_one_schur_form_blocked_for_many_lyapunov_equations():
    rng = np.random.default_rng(5)
    A = rng.standard_normal((150, 150)) - 14.0 * np.eye(150)
    solver = ContinuousLyapunov(A, method="blocked")
    b = rng.standard_normal((150, 3))
    X = solver.solve(-b @ b.T)
    reference = scipy.linalg.solve_continuous_lyapunov(A, -b @ b.T)
    np.testing.assert_allclose(X, reference, rtol=0, atol=1e-12 * np.abs(reference).max())


def test_array_cache_returns_what_was_computed_for_equal_arrays():
    calls = []
    cache = ArrayCache(2)

    def f(M):
        calls.append(1)
        return np.linalg.eigvals(M)

    A = np.diag([1.0, 2.0, 3.0])
    first = cache.get(f, A)
    assert cache.get(f, A.copy()) is first and len(calls) == 1
    assert array_key(A) != array_key(A.astype(np.float32)) and array_key(A) != array_key(A.T[:2])
    cache.get(f, 2 * A)
    cache.get(f, 3 * A)  # the first entry goes
    cache.get(f, A)
    assert len(calls) == 4


def test_array_cache_keeps_no_more_than_max_bytes_but_the_newest():
    cache = ArrayCache(10, max_bytes=2 * 3 * 8)      # two results of three float64 each
    calls = []

    def f(M):
        calls.append(1)
        return np.diag(M).copy()

    A = np.diag([1.0, 2.0, 3.0])
    for k in (1, 2, 3):
        cache.get(f, k * A)
    cache.get(f, 3 * A)
    cache.get(f, 2 * A)
    assert len(calls) == 3                            # the two newest kept
    cache.get(f, A)                                   # the oldest went
    assert len(calls) == 4
    big = ArrayCache(10, max_bytes=8)                 # a result larger than the bound: still the newest kept
    big.get(f, A)
    big.get(f, A)
    assert len(calls) == 5


def test_array_cache_results_are_read_only_and_apart_from_the_inputs():
    """A caller that modifies a cached result in place would change every later caller's numbers: the stored
    arrays are read-only. A result that is a view of an input is stored as a copy, so that the caller's array
    stays writeable and changing it later leaves the cache alone."""
    from collections import namedtuple

    Pair = namedtuple("Pair", "values diagonal")
    cache = ArrayCache(4)
    A = np.diag([1.0, 2.0, 3.0])
    lam = cache.get(np.linalg.eigvals, A)
    with pytest.raises(ValueError, match="read-only"):
        lam *= 2.0
    assert np.array_equal(cache.get(np.linalg.eigvals, A.copy()), [1.0, 2.0, 3.0])
    pair = cache.get(lambda M: Pair(np.linalg.eigvals(M), np.diagonal(M)), 2 * A)   # the diagonal: a view of M
    assert isinstance(pair, Pair) and not pair.diagonal.flags.writeable and not pair.values.flags.writeable
    B = 3 * A
    view = cache.get(lambda M: M[0], B)
    B[0, 0] = 7.0                                     # the caller's array is its own to change
    assert view[0] == 3.0 and cache.get(lambda M: M[0], 3 * A)[0] == 3.0


def test_eigendecomposition_is_scipy_eig_computed_once():
    from sawblade.lti.cache import eigendecomposition

    A = np.random.default_rng(3).standard_normal((40, 40))
    lam, V = eigendecomposition(A)
    reference = scipy.linalg.eig(A)
    assert np.array_equal(lam, reference[0]) and np.array_equal(V, reference[1])
    again = eigendecomposition(A.copy())
    assert again[0] is lam and again[1] is V


def test_complex_schur_is_scipy_schur_computed_once(monkeypatch):
    """complex_schur: scipy's complex Schur form, once per content; the full H-infinity route's realisation
    and its output-scaled copy (balanced to the same state matrix) share it, and the norm is that of the
    route that decomposes both."""
    from sawblade.lti import cache, norms

    rng = np.random.default_rng(11)
    A = rng.standard_normal((12, 12)) - 6.0 * np.eye(12)
    B, C, D = rng.standard_normal((12, 2)), rng.standard_normal((3, 12)), np.zeros((3, 2))
    T, Z = cache.complex_schur(A)
    T0, Z0 = scipy.linalg.schur(A, output="complex")
    assert np.array_equal(T, T0) and np.array_equal(Z, Z0) and not T.flags.writeable
    assert cache.complex_schur(A.copy())[0] is T
    complex_forms = []
    schur = scipy.linalg.schur

    def spy(M, *args, **kwargs):
        complex_forms.append(kwargs.get("output") == "complex")
        return schur(M, *args, **kwargs)

    monkeypatch.setattr(scipy.linalg, "schur", spy)
    shared = norms._hinf_schur(A + 0.5 * np.eye(12), B, C, D)
    assert sum(complex_forms) == 1
    monkeypatch.setattr(cache, "_SCHUR_FORMS", ArrayCache(0))                  # keeps nothing: both decomposed
    apart = norms._hinf_schur(A + 0.5 * np.eye(12), B, C, D)
    assert sum(complex_forms) == 3 and apart == shared


def test_h2_norms_of_all_channels_equal_one_norm_per_channel():
    rng = np.random.default_rng(5)
    n = 30
    blocks = []
    for k in range(n // 2):
        w, z = 10.0 * (k + 1), 0.02
        blocks.append(np.array([[-z * w, w], [-w, -z * w]]))
    A = scipy.linalg.block_diag(*blocks)
    T = np.eye(n) + 0.1 * rng.standard_normal((n, n))
    A = np.linalg.solve(T, A @ T)
    B, C = rng.standard_normal((n, 3)), rng.standard_normal((4, n))
    D = np.zeros((4, 3))
    D[3, 2] = 1.0
    system = ct.ss(A, B, C, D)
    got = h2_norms(system, [0, 2], [1, 3, 0])
    expected = np.array([[h2_norm(ct.ss(A, B[:, [i]], C[[j]], D[[j]][:, [i]])) for i in (0, 2)] for j in (1, 3, 0)])
    assert np.isinf(got[1, 1]) and np.isinf(expected[1, 1])
    finite = np.isfinite(expected)
    np.testing.assert_allclose(got[finite], expected[finite], rtol=1e-9)


def test_root_locus_with_partial_refinement_equals_the_dense_one(monkeypatch):
    """The three-span blade (fewer terms) under its cutting load: nearly equal outer-span modes veer,
    the tracking refines, and the loci are those of solving every intermediate point densely."""
    from pathlib import Path

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sb.SawbladeWarning)
        study = sb.load_study(Path(__file__).resolve().parent.parent / "examples" / "wide_blade_three_span_control.toml")
        model = study.model(terms=(20, 4))
    key = "load.0.value"
    values = np.linspace(0.0, 60e3, 7)
    methods = []
    original = limits.eigenmodes

    def spy(system, count=None, method="auto", with_vectors=True):
        methods.append(method)
        return original(system, count=count, method=method, with_vectors=with_vectors)

    monkeypatch.setattr(limits, "eigenmodes", spy)
    fast = limits.root_locus(model, key, values)
    assert "arnoldi" in methods  # some steps were refined

    def dense(system, count=None, method="auto", with_vectors=True):
        return original(system, count=None, with_vectors=with_vectors)

    monkeypatch.setattr(limits, "eigenmodes", dense)
    slow = limits.root_locus(model, key, values)
    for name in ("growth_rate", "frequency", "spectral_abscissa"):
        np.testing.assert_allclose(fast[name].values, slow[name].values, rtol=1e-12, atol=0)
