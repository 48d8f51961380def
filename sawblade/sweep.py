"""Eigenvalue sweeps over a parameter, with modes tracked through crossings.

Sorting eigenvalues by frequency at each point swaps modes where their
frequency curves cross or coalesce. Instead each tracked mode follows the
eigenvector most correlated with its own at the previous point
(``|v_prev^H v_new| / (|v_prev| |v_new|)``, an optimal assignment), so a mode
keeps its column through the whole sweep.

An affine parameter (speed, tension, eta, xi, a load magnitude) recombines
the model's precomputed matrices at each point; any other parameter rebuilds
the model, and modes are then compared through their shapes on a fixed grid.
"""

from __future__ import annotations

import threading

import numpy as np
import scipy.linalg
import scipy.optimize
import xarray as xr

from .blade import OPERATION_RANGES, check_range
from .bounds import MAX_COUNT, MAX_PLATE_TERMS, check_flag
from .errors import StudyError
from .modes import STABILITY_NAMES, check_model, damping_ratios, eigenmodes, hermitian, mode_count
from .progress import check_progress, progress_bar
from .units import unit_label

__all__ = ["candidate_count", "track", "sweep_model", "sweep_points", "modes_dataset", "sweep_table", "reduces",
           "PARAMETER_INFO", "TRACKED_MODES", "sweep_values"]

#: units and long names of the affine parameters
PARAMETER_INFO = {
    "speed": ("m/s", "band speed"),
    "tension": ("N", "static strain force R0"),
    "eta": ("1", "tension rise with speed"),
    "xi": ("1", "strain response to in-line load"),
    "stress.tilt": ("N/m", "in-plane stress from wheel tilt (cutting-edge value)"),
    "stress.crown": ("N/m", "in-plane stress from wheel crown (mid-width value)"),
    "stress.tensioning": ("N/m", "in-plane tensioning stress (edge value)"),
}

#: number of points from which a sweep shows a progress bar by default
PROGRESS_THRESHOLD = 200


def track(previous, candidates, predicted=None, eigenvalues=None):
    """Match tracked modes to new candidates.

    Parameters
    ----------
    previous : ndarray, shape (n, m)
        Signatures (eigenvectors or sampled shapes) of the tracked modes.
    candidates : ndarray, shape (n, k), k >= m
        Signatures of the modes at the new point.
    predicted : ndarray of complex, shape (m,), optional
        Eigenvalues the tracked modes are expected to have (extrapolated).
    eigenvalues : ndarray of complex, shape (k,), optional
        Eigenvalues of the candidates.

    Returns
    -------
    ndarray of int, shape (m,)
        For each tracked mode, the index of its candidate.

    Notes
    -----
    The cost of pairing tracked mode ``i`` with candidate ``j`` is
    ``(1 - MAC_ij) + |lambda_j - lambda_pred_i| / s_i``, with ``MAC`` the
    normalised eigenvector correlation and ``s_i`` the distance from the
    prediction to its second-nearest candidate. Vectors decide where modes are
    well separated; where they are nearly degenerate (a crossing, whose
    eigenvectors are arbitrary mixtures) or strongly non-normal (damped modes
    past divergence) the extrapolated eigenvalue decides. The optimal
    assignment is found by the Hungarian algorithm.
    """
    return _pairing(previous, candidates, predicted, eigenvalues)[0]


def _pairing(previous, candidates, predicted, eigenvalues):
    """:func:`track`'s assignment with its correlation matrix and eigenvalue distances (None without them)."""
    return _scored_pairing(previous, candidates, predicted, eigenvalues)[:3]


def _scored_pairing(previous, candidates, predicted, eigenvalues):
    """:func:`_pairing` with the assignment's total cost and each row's distance scale (None without distances)."""
    correlation = np.abs(previous.conj().T @ candidates)
    correlation /= np.maximum(np.linalg.norm(previous, axis=0), 1e-300)[:, None]
    correlation /= np.maximum(np.linalg.norm(candidates, axis=0), 1e-300)[None, :]
    cost = 1.0 - correlation
    distance = scale = None
    if predicted is not None and eigenvalues is not None and eigenvalues.size > 1:
        distance = np.abs(np.asarray(eigenvalues)[None, :] - np.asarray(predicted)[:, None])
        second = np.partition(distance, 1, axis=1)[:, 1]
        scale = second + 1e-12 * (np.abs(predicted) + 1.0)
        cost = cost + distance / scale[:, None]
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    out = np.empty(previous.shape[1], dtype=int)
    out[rows] = cols
    return out, correlation, distance, float(np.sum(cost[rows, cols])), scale


#: a point whose signatures are built on demand gives first those of this many candidates per tracked mode
#: (:func:`_prefix_pairing`; doubled while a left-out candidate might win)
PREFIX_PER_MODE = 3
#: a left-out candidate's lower bound on cost must beat the assignment's total by this (rounding of the costs:
#: a correlation may exceed 1 by a few ulps)
PREFIX_SLACK = 1e-9


def _columns(signatures, columns):
    """Those columns of a point's signatures: an array's, or what a callable builds for them."""
    return signatures(np.asarray(columns)) if callable(signatures) else signatures[:, columns]


def _prefix_pairing(previous, signatures, predicted, lam, count):
    """:func:`_pairing` over all candidates, from the signatures of the first ``k`` only where that is the same.

    ``signatures`` is an array (every candidate's; :func:`_pairing` itself)
    or a callable building the columns asked for (an eigenvector basis
    change costs ``O(n^2)`` a column). Then ``k`` starts at
    ``PREFIX_PER_MODE * count`` (and covers :func:`_lowest_set`) and is
    doubled until every left-out candidate provably loses: each is at least
    ``gap_i = min_{j >= k} |lam_j| - |predicted_i|`` from row ``i``'s
    prediction, so with ``second_i <= gap_i`` (the prefix's second-nearest
    distance, then the whole set's: the distances and their scale are
    those of all candidates) its cost is at least ``gap_i / scale_i`` (a
    correlation is at most 1), and an assignment using it costs more than
    the prefix's optimum when ``gap_i / scale_i`` exceeds that optimum's total
    (with :data:`PREFIX_SLACK`). The assignment, correlations and distances
    returned are then the whole set's (its optimum unique, as it is but for
    exact ties), restricted to the prefix; they cover the columns the caller
    reads (the assignment and :func:`_lowest`). Effective where the candidates
    ascend in magnitude (the first ``k`` nearest the tracked ones).

    Returns
    -------
    tuple
        As :func:`_pairing` (correlations and distances over the first ``k`` candidates).
    """
    if not callable(signatures):
        return _pairing(previous, signatures, predicted, lam)
    n = lam.size
    k = min(n, max(PREFIX_PER_MODE * count, max(_lowest_set(lam, count)) + 1, 2))
    while True:
        order, correlation, distance, total, scale = _scored_pairing(previous, signatures(np.arange(k)),
                                                                      predicted, lam[:k])
        if k == n:
            return order, correlation, distance
        if distance is not None:
            gap = float(np.min(np.abs(lam[k:]))) - np.abs(np.asarray(predicted))
            second = np.partition(distance, 1, axis=1)[:, 1]
            if np.all(second <= gap) and np.all(gap / scale > total + PREFIX_SLACK):
                return order, correlation, distance
        k = min(n, 2 * k)


def candidate_count(count, size):
    return min(size, count + max(4, count // 2))


def sweep_points(solve, values, count, parameter="parameter", progress=None, workers=1, refine=None,
                 with_rounding=False):
    """Tracked eigenvalues from a function that solves each point.

    Parameters
    ----------
    solve : callable
        ``solve(value)`` returns ``(eigenvalues, signatures)`` for at least
        ``count`` modes (a few more let tracking pick up a mode crossing in
        from above), ascending in frequency. With ``workers > 1``, a factory
        ``solve()`` returning such a function instead (one per worker, so
        that each may keep its own buffers). Where a step is ambiguous it is also
        called at intermediate values (:func:`_track_sweep`), so it must not
        record anything by call order. ``signatures`` may be a callable
        building the columns of an index array, for candidates ascending in
        magnitude: only those the tracking can pick are built
        (:func:`_prefix_pairing`). A third item, where the solver knows it:
        each eigenvalue's rounding scale (as :attr:`sawblade.modes.Modes.rounding_scale`:
        the 1-norm its growth rate's rounding comes from; a number for all).
    values : array_like
        Parameter values.
    count : int
        Number of tracked modes (the lowest ``count`` at the first point).
    parameter : str
        Name shown on the progress bar.
    progress : bool, optional
        Show a progress bar on standard error (default: for long sweeps).
    workers : int
        Threads solving contiguous chunks of the sweep at once; tracking then
        runs through the points in order. They run in parallel only where the
        solver releases the GIL: the fast speed path does
        (:func:`_speed_solver`), ``scipy.linalg`` calls do not.
    refine : callable, optional
        Solves the intermediate values of ambiguous steps instead of ``solve``
        (same returns, for the lowest candidates at least): these only steer the
        tracking, so a cheaper partial solver may serve there.
    with_rounding : bool
        Also return the tracked eigenvalues' rounding scales (0 where ``solve``
        gives none), for :func:`modes_dataset`.

    Returns
    -------
    ndarray of complex, shape (len(values), count)
        With ``with_rounding``, a pair: that and the rounding scales, of the same shape.
    """
    check_progress(progress)
    with_rounding = check_flag("with_rounding", with_rounding)
    # bounded before the tracked arrays are made (count = 10**9 asked numpy for 30 GB)
    count = mode_count(count, MAX_PLATE_TERMS, what="the most coordinates of a model, sawblade.bounds.MAX_PLATE_TERMS")
    values = np.asarray(values, dtype=float)
    if progress is None:
        progress = values.size >= PROGRESS_THRESHOLD
    bar = progress_bar(progress, f"sweep {parameter}", values.size) if progress else None
    workers = max(1, min(_check_workers(workers), values.size))
    if workers == 1:
        solved = _solve_chunk(solve, values, bar)
    else:
        from concurrent.futures import ThreadPoolExecutor

        def work(chunk):
            _worker.active = True  # solvers made here may release the GIL (see _speed_solver)
            try:
                return _solve_chunk(solve(), chunk, bar)
            finally:
                _worker.active = False

        chunks = np.array_split(values, workers)
        with ThreadPoolExecutor(workers) as pool:
            parts = list(pool.map(work, chunks))
        solved = [item for part in parts for item in part]
    if bar is not None:
        bar.close()
    given = min(np.size(item[0]) for item in solved)
    if count > given:   # before, an IndexError from the tracking
        raise StudyError(f"count = {count}: allowed range is [1, {given}] (the eigenvalues solve gives at each value)")
    single = solve() if workers > 1 else solve
    eigenvalues, rounding = _track_sweep(refine or single, values, solved, count)
    return (eigenvalues, rounding) if with_rounding else eigenvalues


#: bisections of one step at most when tracking is ambiguous there (:func:`_track_sweep`)
MAX_REFINEMENTS = 10
#: a pairing is confident when its eigenvector correlation is at least this ...
CONFIDENT_CORRELATION = 0.9
#: ... or when its eigenvalue is this much closer to the prediction than the next candidate
CONFIDENT_SEPARATION = 0.25


def _assignment(previous, signatures, predicted, lam, count):
    """Tracked order at a new point and whether it is unambiguous.

    Ambiguous: some pairing is confident neither by its eigenvector correlation
    nor by its eigenvalue (much nearer the prediction than the next candidate), or
    the tracked modes are not the lowest ``count`` of the candidates while some
    pairing is not confident by its correlation. (Every mode recognised by its
    shape, one that has risen above the lowest ``count`` is simply followed:
    :func:`_lowest` gives its column to the mode that entered at the next
    requested point, and bisecting towards the crossing would not change that.)
    """
    order, correlation, distance = _prefix_pairing(previous, signatures, predicted, lam, count)
    rows = np.arange(order.size)
    correlation = correlation[rows, order]
    if len(set(order.tolist()) - _lowest_set(lam, count)):
        return order, bool(np.all(correlation >= CONFIDENT_CORRELATION))
    if distance is None:  # a single candidate
        distance = np.abs(lam[None, :] - predicted[:, None])
    chosen = distance[rows, order]
    distance[rows, order] = np.inf
    nearest_other = np.min(distance, axis=1) if lam.size > 1 else np.full(order.size, np.inf)
    confident = (correlation >= CONFIDENT_CORRELATION) | (chosen <= CONFIDENT_SEPARATION * nearest_other)
    return order, bool(np.all(confident))


def _track_sweep(solve, values, solved, count):
    """Track the lowest ``count`` modes through the solved points, refining ambiguous steps.

    A step whose pairing is ambiguous (:func:`_assignment`) is bisected, the
    intermediate points solved and tracked through (at most ``MAX_REFINEMENTS``
    levels, and at most ``8 (len(values) + 10)`` extra solves in all); only the
    requested points are returned. A mode that has left the lowest ``count`` at
    a requested point gives its column to the one that entered, so that every
    row holds the lowest modes whatever the spacing. Returns the tracked
    eigenvalues and their rounding scales (see :func:`sweep_points`).
    """
    out = np.empty((values.size, count), dtype=complex)
    rounding = np.zeros((values.size, count))
    history = []  # (value, tracked eigenvalues) of the last two tracked points, refinements included
    budget = [8 * (values.size + 10)]

    def predict(value):
        if len(history) < 2 or history[-1][0] == history[-2][0]:
            return history[-1][1]
        (v0, l0), (v1, l1) = history[-2], history[-1]
        return l1 + (value - v1) / (v1 - v0) * (l1 - l0)

    def advance(previous, value, point, depth):
        lam, signatures = point[:2]
        order, confident = _assignment(previous, signatures, predict(value), lam, count)
        start = history[-1][0]
        middle = 0.5 * (start + value)
        if not confident and depth < MAX_REFINEMENTS and budget[0] > 0 and min(start, value) < middle < max(start, value):
            budget[0] -= 1
            previous, _ = advance(previous, middle, solve(middle), depth + 1)
            return advance(previous, value, point, depth + 1)
        history.append((value, lam[order]))
        del history[:-2]
        return _columns(signatures, order), order

    previous = None
    for i, point in enumerate(solved):
        lam, signatures = point[:2]
        if previous is None:
            order = np.arange(count)
            history.append((values[i], lam[order]))
        else:
            _, order = advance(previous, values[i], (lam, signatures), 0)
        order = _lowest(order, count, lam)
        out[i] = lam[order]
        if len(point) > 2:
            rounding[i] = np.broadcast_to(np.asarray(point[2], dtype=float), lam.shape)[order]
        previous = _columns(signatures, order)
        history[-1] = (values[i], lam[order])
    return out, rounding


def _lowest_set(lam, count):
    """Indices of the candidates among the lowest ``count`` (ascending in frequency); candidates tied in
    frequency with the ``count``-th (a coalesced flutter pair, to rounding) count among them too."""
    if lam.size <= count:
        return set(range(lam.size))
    frequency = np.abs(np.asarray(lam).imag)
    top = frequency[count - 1]
    tied = np.flatnonzero(np.abs(frequency - top) <= 1e-9 * max(top, 1e-300) + 1e-300)
    return set(range(count)) | set(tied.tolist())


def _lowest(order, count, lam):
    """``order`` with any mode beyond the lowest ``count`` replaced by the lowest ones left out."""
    lowest = _lowest_set(lam, count)
    outside = [k for k, j in enumerate(order) if j not in lowest]
    if not outside:
        return order
    order = order.copy()
    missing = sorted(lowest - set(order.tolist()))
    for k, j in zip(outside, missing):
        order[k] = j
    return order


#: ``_worker.active`` is true in a worker thread of :func:`sweep_points`
_worker = threading.local()


#: modes a sweep tracks by default (all the model has where fewer)
TRACKED_MODES = 6


def _check_workers(workers):
    """``workers`` if it is a whole number >= 1, else a one-line StudyError (before, ``int(workers)`` took 2.5 as
    2 and failed on ``"x"`` with a ValueError)."""
    if isinstance(workers, (bool, np.bool_)) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise StudyError(f"workers = {workers!r}: must be a whole number >= 1 (threads solving the points)")
    return int(workers)


def _solve_chunk(solve, values, bar):
    out = []
    for v in values:
        out.append(solve(v))
        if bar is not None:
            bar.update(1)
    return out


def sweep_values(values, key):
    """The values of a sweep of ``key`` (a model's, or a root locus's) as a 1-D float array of at least one value,
    at most :data:`~sawblade.bounds.MAX_COUNT`, each within the range the model takes for ``key``, else a one-line
    StudyError."""
    try:
        array = None if values is None or isinstance(values, (str, bytes)) else np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        array = None
    if array is None or array.ndim != 1 or array.size == 0:
        shown = repr(values)
        raise StudyError(f"values = {shown if len(shown) <= 60 else shown[:57] + '...'} for {key}: expected a "
                         "non-empty sequence of numbers")
    if array.size > MAX_COUNT:   # before any is solved
        raise StudyError(f"values for {key}: {array.size} values; allowed: at most {MAX_COUNT}")
    for value in (array.min(), array.max()):   # the values ParametricSystem.resolve takes for the same key
        check_range(f"values for {key}: {key}", float(value), *OPERATION_RANGES.get(key, ()))
    return array


def sweep_model(model, parameter, values, count=None, progress=None, workers=1):
    """Sweep one affine parameter of a :class:`~sawblade.model.ParametricSystem`.

    Parameters
    ----------
    model : ParametricSystem
        The model; the other parameters stay at their values.
    parameter : str
        ``"speed"``, ``"tension"``, ``"eta"``, ``"xi"`` or ``"load.K.value"``.
    values : array_like
        The values [SI units of the parameter].
    count : int, optional
        Modes to track (:func:`~sawblade.modes.mode_count`: default :data:`TRACKED_MODES`, 6, or all the model
        has where fewer; more than it has are refused).
    progress : bool, optional
        Progress bar on standard error.
    workers : int
        Threads solving parts of the sweep at once.

    Returns
    -------
    xarray.Dataset
        See :func:`modes_dataset`.
    """
    check_progress(progress)
    count = mode_count(count, check_model(model).size, default=TRACKED_MODES)
    key = model.parameter_key(parameter)
    values = sweep_values(values, key)
    _check_workers(workers)
    candidates = candidate_count(count, model.size)
    if key.startswith("end."):   # a free end's spring too stiff for its basis, at the stiffest value swept
        model.resolve(**{key: float(np.max(values))})

    def make_solver():
        p = model.resolve()

        def solve_each(value):
            p[key] = float(value)
            modes = eigenmodes(model._at(p), count=candidates)
            return modes.eigenvalues, modes.vectors, modes.rounding_scale

        return (_speed_solver(model, p, candidates) if key == "speed" else None) or solve_each

    solve = make_solver if workers > 1 else make_solver()
    eigenvalues, rounding = sweep_points(solve, values, count, key, progress, workers, with_rounding=True)
    units, long_name = parameter_info(model, key)
    return modes_dataset(key, values, eigenvalues, units, long_name, rounding)


class _UnlockedTopEigenpairs:
    """The ``count`` largest eigenpairs of ``size x size`` Hermitian matrices, without the GIL.

    The same LAPACK routine (``zheevr``, lower triangle, ``range = "I"``,
    ``abstol = 0``) with the same workspace as ``scipy.linalg.eigh(H,
    subset_by_index=[size - count, size - 1], driver="evr")``, so the same
    numbers to the bit; but called through scipy's Cython LAPACK API by
    ``ctypes``, which releases the GIL (scipy's own wrappers hold it), so that
    the worker threads of :func:`sweep_points` run at once. Each instance owns
    its buffers: one per thread.
    """

    _routine = None

    @classmethod
    def available(cls):
        """True if scipy's Cython LAPACK API could be reached (else use ``scipy.linalg.eigh``)."""
        if cls._routine is None:
            try:
                import ctypes

                from scipy.linalg import cython_lapack

                capsule = cython_lapack.__pyx_capi__["zheevr"]
                api = ctypes.pythonapi
                get_name = ctypes.PYFUNCTYPE(ctypes.c_char_p, ctypes.py_object)(("PyCapsule_GetName", api))
                get_pointer = ctypes.PYFUNCTYPE(ctypes.c_void_p, ctypes.py_object, ctypes.c_char_p)(
                    ("PyCapsule_GetPointer", api))
                # every argument of a Fortran routine is a pointer; CFUNCTYPE calls release the GIL
                cls._routine = ctypes.CFUNCTYPE(None, *[ctypes.c_void_p] * 23)(
                    get_pointer(capsule, get_name(capsule)))
            except Exception:  # noqa: BLE001 - any failure: fall back to scipy.linalg.eigh
                cls._routine = False
        return cls._routine is not False

    def __init__(self, size, count):
        from scipy.linalg import lapack

        if not self.available():
            raise RuntimeError("scipy's Cython LAPACK API is not reachable")
        lwork, lrwork, liwork, info = lapack.zheevr_lwork(size, lower=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"zheevr workspace query failed (info = {info})")
        lwork, lrwork, liwork = int(np.real(lwork)), int(lrwork), int(liwork)
        self.a = np.zeros((size, size), dtype=complex, order="F")
        self.w = np.zeros(size)
        self.z = np.zeros((size, count), dtype=complex, order="F")
        self._buffers = (np.zeros(2 * count, dtype=np.intc), np.zeros(lwork, dtype=complex), np.zeros(lrwork),
                         np.zeros(liwork, dtype=np.intc))
        # n, lda, il, iu, m (out), ldz, lwork, lrwork, liwork, info (out)
        self.ints = np.array([size, size, size - count + 1, size, 0, size, lwork, lrwork, liwork, 0], dtype=np.intc)
        self.reals = np.zeros(3)  # vl, vu (not read for range "I"), abstol
        self.chars = np.frombuffer(b"VIL", dtype=np.uint8).copy()  # jobz, range, uplo
        c, i, r, s = self.chars.ctypes.data, self.ints.ctypes.data, self.reals.ctypes.data, self.ints.itemsize
        isuppz, work, rwork, iwork = (b.ctypes.data for b in self._buffers)
        self._arguments = (c, c + 1, c + 2, i, self.a.ctypes.data, i + s, r, r + 8, i + 2 * s, i + 3 * s,
                           r + 16, i + 4 * s, self.w.ctypes.data, self.z.ctypes.data, i + 5 * s, isuppz, work,
                           i + 6 * s, rwork, i + 7 * s, iwork, i + 8 * s, i + 9 * s)

    def __call__(self, matrix):
        """Eigenvalues ascending and eigenvectors, as ``scipy.linalg.eigh`` returns them."""
        self.a[...] = matrix
        self._routine(*self._arguments)
        if self.ints[9] != 0:
            raise np.linalg.LinAlgError("Internal Error.")
        m = int(self.ints[4])
        return self.w[:m].copy(), self.z[:, :m].copy()


def _speed_solver(model, p, candidates):
    """A fast ``solve(speed)`` for speed sweeps of gyroscopic conservative models, or None.

    Notes
    -----
    A speed sweep of a gyroscopic conservative model: M, D, K_a, K_b, G_1
    are fixed (K = K_a + c^2 K_b, G = c G_1). With K_a positive definite,
    Phi^T K_a Phi = I and Phi^T K_b Phi = diag(beta) once for the sweep
    give the factor K = F F^T, F = Phi^-T diag(1 + c^2 beta)^(1/2), whose
    Hermitian matrix (see hermitian_matrix) needs no factorisation per point:
    Q = F^-1 L_M = diag(s) Phi^T L_M, F^-1 G F^-T = c diag(s) Phi^T G_1 Phi
    diag(s), s = (1 + c^2 beta)^(-1/2). It is unitarily similar to the
    Cholesky-based one, so eigenvalues and mode shapes are the same to
    rounding. Where K is not positive definite (some 1 + c^2 beta <= 0, at
    or past the critical speed) the point goes to the general solver, as in
    eigenmodes.

    Made in a worker thread of :func:`sweep_points`, the solver calls LAPACK
    without holding the GIL (:class:`_UnlockedTopEigenpairs`), with the same
    numbers to the bit as the single-threaded one.
    """
    parts = model.speed_parts(**p)
    rest = model._at(p) if parts is not None else None
    if rest is not None and not rest.damping.any() and all(np.array_equal(k, k.T) for k in parts[:2]):
        k_a, k_b, g_1 = parts
        try:
            beta, phi = scipy.linalg.eigh(k_b, k_a, check_finite=False)
        except np.linalg.LinAlgError:  # K_a not positive definite: point by point
            beta = None
    else:
        beta = None
    if beta is not None:
        n = model.size
        mass_factor = scipy.linalg.cholesky(rest.mass, lower=True, check_finite=False)
        minus_p = np.asfortranarray(-(phi.T @ mass_factor))
        gamma = phi.T @ g_1 @ phi
        minus_gamma = np.asfortranarray(0.5 * (gamma.T - gamma))
        matrix = np.zeros((2 * n, 2 * n), dtype=complex, order="F")
        upper, lower, corner = matrix.imag[:n, n:], matrix.imag[n:, :n], matrix.imag[n:, n:]
        d = np.empty(n)
        unlocked = None
        if getattr(_worker, "active", False) and _UnlockedTopEigenpairs.available():
            unlocked = _UnlockedTopEigenpairs(2 * n, candidates)
            complex_factor = mass_factor.astype(complex)
            ztrsm = scipy.linalg.blas.ztrsm

        def unlocked_modes():
            # hermitian's steps, with the eigenproblem solved without the GIL
            inverse, y = unlocked(matrix)
            inverse, y = inverse[::-1], y[:, ::-1]
            q = ztrsm(-1j, complex_factor, y[:n], lower=1, trans_a=1, overwrite_b=1)
            q /= np.linalg.norm(q, axis=0, keepdims=True)
            return 1j / inverse, q

        def solve(value):
            c = float(value)
            np.multiply(beta, c * c, out=d)
            np.add(d, 1.0, out=d)
            if d.min() > 1e-10:  # else K is (nearly) singular: a divergence
                s = 1.0 / np.sqrt(d)
                np.multiply(minus_p, s[:, None], out=lower)
                np.negative(lower.T, out=upper)
                np.multiply(minus_gamma, np.multiply.outer(c * s, s), out=corner)
                if unlocked is not None:
                    return unlocked_modes()
                modes = hermitian(rest, candidates, mass_factor=mass_factor, matrix=matrix)
            else:
                p["speed"] = c
                modes = eigenmodes(model._at(p), count=candidates, method="general")
            return modes.eigenvalues, modes.vectors, modes.rounding_scale

        return solve
    return None


def parameter_info(model, key):
    """Units and long name of an affine parameter of ``model``."""
    if key in PARAMETER_INFO:
        return PARAMETER_INFO[key]
    if key.startswith("load."):
        k = int(key.split(".")[1])
        load = model.loads[k]
        unit = unit_label(load.unit(model.blade.model == "plate"))
        return unit, f"{load.kind} magnitude (load {k})"
    if key.startswith("end."):
        k, name = key.split(".")[1:]
        units, what = {"k_T": ("N/m", "translational"), "k_R": ("N m/rad", "rotational")}[name]
        return units, f"{what} stiffness of end {k}"
    return "1", key


def modes_dataset(parameter, values, eigenvalues, units="1", long_name=None, rounding=None):
    """Label tracked eigenvalues as an ``xarray.Dataset``.

    Parameters
    ----------
    parameter : str
        Name of the swept parameter (the first dimension).
    values : array_like
        Its values.
    eigenvalues : ndarray of complex, shape (len(values), modes)
        Tracked eigenvalues ``sigma + i omega``.
    units, long_name : str
        Attributes of the parameter coordinate.
    rounding : ndarray, optional
        Each eigenvalue's rounding scale (:func:`sweep_points` ``with_rounding``):
        a growth rate inside the band it gives counts as stable (the stability
        codes of :attr:`sawblade.modes.Modes.stability`).

    Returns
    -------
    xarray.Dataset
        ``growth_rate`` [1/s], ``frequency`` [rad/s], ``frequency_hz`` [Hz],
        ``damping_ratio`` [1], ``instability`` (0 stable, 1 divergence, 2 flutter);
        with ``rounding``, ``rounding_band`` [1/s]: how far rounding may have
        moved each growth rate.
    """
    from .lti.stability import AXIS_ATOL
    from .modes import classify

    lam = np.asarray(eigenvalues)
    dims = (parameter, "mode")
    coords = {
        parameter: (parameter, np.asarray(values, dtype=float), {"units": units, "long_name": long_name or parameter}),
        "mode": ("mode", np.arange(1, lam.shape[1] + 1), {"units": "1", "long_name": "tracked mode"}),
    }
    zeta = damping_ratios(lam)
    scale = np.zeros(lam.shape) if rounding is None else np.broadcast_to(np.asarray(rounding, dtype=float), lam.shape)
    codes = np.stack([classify(row, s) for row, s in zip(lam, scale)]) if lam.size else np.zeros(lam.shape, int)
    data = {
        "growth_rate": (dims, lam.real, {"units": "1/s", "long_name": "growth rate Re(lambda)"}),
        "frequency": (dims, lam.imag, {"units": "rad/s", "long_name": "frequency Im(lambda)"}),
        "frequency_hz": (dims, lam.imag / (2 * np.pi), {"units": "Hz", "long_name": "frequency"}),
        "damping_ratio": (dims, zeta, {"units": "1", "long_name": "damping ratio"}),
        "instability": (dims, codes.astype(np.int8), {
            "units": "1", "long_name": "instability",
            "flag_values": np.array(sorted(STABILITY_NAMES), dtype=np.int8),
            "flag_meanings": " ".join(STABILITY_NAMES[k] for k in sorted(STABILITY_NAMES))}),
    }
    if rounding is not None:
        data["rounding_band"] = (dims, AXIS_ATOL * scale, {"units": "1/s", "long_name": "rounding band of the growth rate"})
    return xr.Dataset(data, coords=coords, attrs={"parameter": parameter})


def eigenvalues_of(dataset):
    """Complex tracked eigenvalues from a sweep dataset, shape (values, modes)."""
    return dataset["growth_rate"].values + 1j * dataset["frequency"].values


def sweep_table(dataset, name):
    """A sweep as fixed-width text: each value of the parameter (``name``), the tracked modes' frequencies [Hz]
    and the unstable ones (mode, divergence or flutter, growth rate [1/s]; ``none`` where all are stable)."""
    lam = eigenvalues_of(dataset)
    codes = dataset["instability"].values
    modes = dataset["mode"].values
    rows = [f"{name:>14} " + " ".join(f"{'mode ' + str(m) + ' [Hz]':>13}" for m in modes) + "  unstable modes"]
    for v, row, code in zip(dataset[dataset.attrs["parameter"]].values, lam, codes):
        unstable = "; ".join(f"{m}: {STABILITY_NAMES[int(c)]} {z.real:.3g} 1/s" for m, z, c in zip(modes, row, code) if c)
        rows.append(f"{v:14.6g} " + " ".join(f"{z.imag / (2 * np.pi):13.6g}" for z in row) + f"  {unstable or 'none'}")
    return "\n".join(rows)


#: models with more coordinates than this are swept on an adaptive reduced basis by default
REDUCE_ABOVE = 150
#: ... and models from this many coordinates when the sweep has at least ``REDUCE_POINTS`` values
REDUCE_FROM, REDUCE_POINTS = 64, 50


def reduces(size, points):
    """Whether a sweep of a model of ``size`` coordinates over ``points`` values goes on a reduced basis
    (:func:`sweep_reduced`) rather than point by point on the whole model.

    Above :data:`REDUCE_ABOVE` coordinates always; from :data:`REDUCE_FROM` with at least
    :data:`REDUCE_POINTS` values, where the one-off reduction (decompositions with vectors at three values and
    the checks half-way between) is paid back: on plates of 64 to 128 coordinates and damped beams of 80,
    61 to 2001 speeds, the reduced sweep took 1.2 to 6 times less time, with the same eigenvalues to 1e-14
    relative below the critical speed (past it, where modes coalesce into flutter, the same spectrum and the
    same stability, but the tracking may keep the modes in other slots); below about 21 values or 48
    coordinates it took up to twice as long.
    """
    return size > REDUCE_ABOVE or (size >= REDUCE_FROM and points >= REDUCE_POINTS)


def sweep_reduced(model, parameter, values, count=None, tolerance=1e-8, progress=None, workers=1, max_rounds=4):
    """Sweep an affine parameter on a reduced basis grown until it is accurate.

    The model is projected on the real and imaginary parts of its mode shapes
    at the two ends and the middle of the range
    (:meth:`~sawblade.model.ParametricSystem.reduced`); the reduced sweep is
    then checked against full solves (the eigenvalues alone) half-way between
    samples, and every point that misses ``tolerance`` becomes a sample of the
    next round (the modes of the earlier samples are kept, not solved again: a
    later round's check that falls on a sample reads that sample's eigenvalues).

    Parameters
    ----------
    model : ParametricSystem
        The full model.
    parameter : str
        Affine parameter.
    values : array_like
        Its values.
    count : int, optional
        Tracked modes, as for :func:`sweep_model`.
    tolerance : float
        Largest relative eigenvalue error accepted at the check points.
    progress, workers
        As for :func:`sweep_model`.
    max_rounds : int
        Most enrichment rounds before giving up (the last result is returned
        with its measured error).

    Returns
    -------
    xarray.Dataset
        As :func:`sweep_model`, with attributes ``reduced_size`` and
        ``reduction_error`` (the largest relative error found at the checks).
    """
    count = mode_count(count, check_model(model).size, default=TRACKED_MODES)
    values = np.asarray(values, dtype=float)
    key = model.parameter_key(parameter)
    keep = min(model.size, max(12, 2 * count))
    grid = np.unique(np.round(np.linspace(0, values.size - 1, 3)).astype(int))
    samples = list(values[grid])
    solved, checked = {}, {}    # each sample's modes and each check's eigenvalues solved once over the rounds
    check_count = min(model.size, count + 6)
    for _ in range(max_rounds):
        for value in samples:   # (the solve reduced() makes; its eigenvalues serve a check there too)
            if float(value) not in solved:
                solved[float(value)] = model.modes(keep, **{key: value})
        reduced = model.reduced(samples, keep, parameter=key, shapes={v: m.vectors for v, m in solved.items()})
        ds = sweep_model(reduced, key, values, count, progress, workers)
        lam = ds["growth_rate"].values + 1j * ds["frequency"].values
        # check half-way between neighbouring samples
        order = np.sort(np.searchsorted(values, samples))
        checks = np.unique(((order[:-1] + order[1:]) // 2))
        worst, misses = 0.0, []
        for i in checks:
            if i not in checked:   # a sample's own eigenvalues where the check falls on one (a later round's)
                sample = solved.get(float(values[i]))
                checked[i] = (sample.eigenvalues[:check_count] if sample is not None else
                              model.modes(check_count, with_vectors=False, **{key: values[i]}).eigenvalues)
            full = checked[i]
            scale = np.maximum(np.abs(full), 1e-300)
            err = np.array([np.min(np.abs(full - z) / scale) for z in lam[i]])
            worst = max(worst, float(err.max()))
            if err.max() > tolerance:
                misses.append(values[i])
        if not misses:
            break
        samples = sorted(set(samples) | set(misses))
    ds.attrs["reduced_size"] = reduced.size
    ds.attrs["reduction_error"] = worst
    return ds
