"""Closed loops in the modal coordinates of their plant and controller.

A robustness grid closes the same few controllers around the plant at many
operating points. At each point the plant is diagonalised once (it is needed
for its frequency response anyway) and each controller once for all points.
In those coordinates a closed loop is a diagonal matrix plus a term of rank
``r = m + p`` (controls plus measurements):

    A_mod = diag(delta) + U W,
    U = [[Bu, 0], [0, Bk]],   W = [[Dk Cy, Ck], [Cy, 0]],

with ``delta`` the poles of plant and controller, ``Bu = Vp^-1 B_u``,
``Cy = C_y Vp``, ``Bk = Vk^-1 B_k``, ``Ck = sign C_k Vk`` and ``Dk = sign D_k``.
Its characteristic polynomial factors through an ``r x r`` matrix,

    det(s I - A_mod) = prod_j (s - delta_j) det M(s),   M(s) = I - W (s - delta)^-1 U,

so its ``n`` eigenvalues are found together by the Ehrlich-Aberth iteration
(``O(n^2 r^2)`` per sweep) started from the open-loop poles, and its
eigenvectors follow in closed form, instead of an ``O(n^3)`` dense
eigensolver. Each closed-loop eigenvalue ``mu_i`` is paired with the pole
``delta_i`` it starts from, and its pole's rank-one term is kept apart
(matrix determinant lemma):

    mu - delta_i = U_i M_i(mu)^-1 W_i,   M_i(s) = I - sum_{j != i} W_j U_j / (s - delta_j),
    x_j = U_j M_i(mu)^-1 W_i / (mu - delta_j) (j != i),   x_i = 1,

so the small shift of a weakly coupled mode from its open-loop pole is
computed directly, not as the difference of two large numbers.

The result is certified, not trusted: with ``X`` the unit eigenvectors and
``R = A_mod X - X diag(mu)`` (computed through the structure),
``X^-1 A_mod X = diag(mu) + X^-1 R``, so every eigenvalue of ``A_mod`` lies
within ``rho >= ||X^-1 R||_2`` of some ``mu_i`` (Bauer-Fike), and ``(mu, X)``
is the exact eigendecomposition of ``A_mod - R X^-1``: the backward error a
dense eigensolver also leaves, only measured here. :func:`closed_loop_spectrum`
returns None, for the caller's dense route, whenever the iteration does not
converge, ``X`` is ill conditioned or a residual is large; callers also fall
back where a disc of radius ``rho`` straddles the stability boundary.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["ModalLoop", "closed_loop_spectrum", "separate_repeated", "state_vectors", "gramian_norms",
           "modal_h2_norms"]

#: largest eigenvector condition number (LAPACK's 1-norm estimate) for the modal gramian, whose relative
#: error is about cond(X) n eps where its terms do not cancel: at most ~8 of 16 digits lost
#: (:func:`gramian_norms` also bounds the terms' cancellation near a defective eigenvalue)
MAX_CONDITION = 1e8
EPS = float(np.finfo(float).eps)
#: largest relative error of a squared H2 norm from a modal gramian (:func:`gramian_norms`): what
#: MAX_CONDITION allows where the gramian's terms do not cancel
H2_BUDGET = EPS * MAX_CONDITION
#: Ehrlich-Aberth sweeps before giving up (the benchmark loops converge in 4 to 10)
MAX_SWEEPS = 60
#: relative step below which a root stops (rounding level; the residual check of :func:`_certify` has
#: the last word: a looser stop, 1e-6, left nearly double roots of the benchmark loops at 1e-8)
CONVERGED_STEP = 1e-14
#: poles closer than this (relative to their magnitude) count as repeated (:func:`separate_repeated`)
REPEATED = 1e-6
#: a repeated pole is moved by this fraction of its magnitude (:func:`separate_repeated`)
SEPARATION = 1e-3
#: largest residual ``||A_mod x_i - mu_i x_i|| / |mu_i|`` (unit ``x_i``) accepted; these loops leave 1e-13
MAX_RESIDUAL = 1e-10


@dataclass(frozen=True)
class ModalLoop:
    """A closed loop diagonalised in the modal coordinates of its plant and controller.

    Attributes
    ----------
    poles : ndarray
        Closed-loop eigenvalues [1/s], one per state of plant and controller.
    X : ndarray
        Unit eigenvectors of ``A_mod`` by column.
    lu : tuple
        LU factors of ``X``, as :func:`scipy.linalg.lu_factor` returns them.
    B, C, D : ndarray
        Closed loop from the disturbance forces to the deflections in the
        modal coordinates: ``C X (s - diag(poles))^-1 X^-1 B + D``.
    radius : float
        Every eigenvalue of the loop lies within ``radius`` [1/s] of one of
        ``poles``.
    perturbation : float
        Relative size of the errors in the loop's modal data (for
        :func:`gramian_norms`): ``eps`` times the largest condition number of
        the eigenvectors involved, the plant's, the controller's (the errors
        of the modal data ``X`` was computed from) and ``X``'s own: the
        model ``eps cond(V)`` of one dense eigendecomposition of the loop,
        whose eigenvectors' condition the larger of these stands for (their
        product bounds it, and overstated it 100 to 1000 times on the
        three-span loops, refusing sums that the dense route then accepted).
    """

    poles: np.ndarray
    X: np.ndarray
    lu: tuple
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    radius: float
    perturbation: float

    @property
    def spectral_abscissa(self):
        """Largest real part of the closed-loop eigenvalues [1/s]."""
        return float(np.max(self.poles.real)) if self.poles.size else -math.inf

    def h2_norms(self):
        """H2 norms of the loop from each disturbance force to the deflections (loop stable, ``D = 0``).

        The controllability gramian of column ``b`` in the eigenvector basis is
        ``G_ij = -bt_i conj(bt_j) / (mu_i + conj(mu_j))``, ``bt = X^-1 b``, and
        ``||T||^2 = trace(Ct G Ct^H)`` with ``Ct = C X``. None where that sum may
        lose more than :data:`H2_BUDGET` (:func:`gramian_norms`): the caller then
        takes the dense loop.
        """
        Bt = scipy.linalg.lu_solve(self.lu, self.B.astype(complex), check_finite=False)
        Ct = self.C @ self.X
        return gramian_norms(self.poles, Bt, Ct, perturbation=self.perturbation)


def gramian_norms(lam, Bt, Ct, perturbation=None):
    """``||Ct (s - diag(lam))^-1 bt_k||_2`` for each column ``bt_k`` of ``Bt`` (``lam`` stable).

    ``||.||^2 = -sum_ij G_ij conj(W_ij)`` with ``G_ij = bt_i conj(bt_j) / (lam_i + conj lam_j)`` and
    ``W = Ct^H Ct``, both Hermitian: twice the real part of the sum over the upper triangle, diagonal
    halved, ``W``'s triangle from one ``zherk`` (half a product's flops) and the sum as a product by ``Bt``.

    Parameters
    ----------
    lam : ndarray
        Stable eigenvalues [1/s].
    Bt, Ct : ndarray
        The inputs and outputs in the eigenvector basis (``V^-1 B`` and ``C V``).
    perturbation : float, optional
        Relative size of the errors in ``(lam, Bt, Ct)``: an eigendecomposition's backward error times the
        condition of its eigenvectors (``eps cond(V)`` for one LAPACK eigendecomposition). Given, the
        result is None (the caller then solves a Lyapunov equation) where the sum may lose more than
        :data:`H2_BUDGET` of the squared norm: each term is perturbed relatively, so the error is about
        ``perturbation S`` with ``S = sum_ij |bt_i| |bt_j| (|Ct|^T |Ct|)_ij / |lam_i + conj(lam_j)|``, the
        terms' total size. ``S`` is about ``||.||^2`` where the terms do not cancel, and up to ``cond(V)``
        times larger near a defective eigenvalue, where they are huge and cancel. ``S`` is bounded first by
        Cauchy-Schwarz (``(|Ct|^T |Ct|)_ij <= |ct_i| |ct_j|``, ``O(n^2)``), and formed only where that
        bound fails. The estimate is a worst case: on the narrow rig's LQG1 loops (``cond(V) ~ 1e7``) it
        exceeds the measured error 1e5 times, and such sums are recomputed (the same values to 2e-11).

    Returns
    -------
    ndarray or None
        One norm per column of ``Bt``.
    """
    n = lam.size
    if n == 0:
        return np.zeros(Bt.shape[1])
    from scipy.linalg.blas import zherk

    # conj(W) = Ct^T conj(Ct): the upper triangle of (Ct^T)(Ct^T)^H, Ct^T Fortran-ordered without a copy
    Wc = zherk(1.0, np.asarray(Ct, dtype=complex).T, trans=0, lower=0)
    Wc[np.diag_indices(n)] *= 0.5
    sums = lam[:, None] + lam.conj()[None, :]
    F = Wc / sums                                       # conj(W_ij) / (lam_i + conj lam_j), i <= j
    squares = np.maximum((-2.0 * np.sum(Bt * (F @ Bt.conj()), axis=0)).real, 0.0)
    if perturbation is not None and not _within_budget(np.abs(sums), Bt, Ct, squares, float(perturbation)):
        return None
    return np.sqrt(squares)


def _within_budget(distance, Bt, Ct, squares, perturbation):
    """True if ``perturbation S <= H2_BUDGET ||.||^2`` for every column (:func:`gramian_norms`; ``distance``:
    ``|lam_i + conj(lam_j)|``)."""
    allowed = H2_BUDGET * squares
    Ba = np.abs(Bt)
    weighted = Ba * np.linalg.norm(Ct, axis=0)[:, None]                 # |bt_i| |ct_i|
    if np.all(perturbation * np.sum(weighted * ((1.0 / distance) @ weighted), axis=0) <= allowed):
        return True
    Ca = np.abs(Ct)
    return bool(np.all(perturbation * np.sum(Ba * (((Ca.T @ Ca) / distance) @ Ba), axis=0) <= allowed))


def modal_h2_norms(lam, V, B, C):
    """H2 norms of ``C (sI - A)^-1 b_k`` per column from ``A = V diag(lam) V^-1`` (``A`` stable).

    In modal coordinates the controllability gramian of column ``b`` is
    ``X_ij = -bt_i conj(bt_j) / (lam_i + conj(lam_j))`` with ``bt = V^-1 b``, and
    ``||T||^2 = trace(Ct X Ct^H)``, ``Ct = C V`` (:func:`gramian_norms`). None
    (the caller then solves a Lyapunov equation) when ``V`` is ill conditioned
    (beyond :data:`MAX_CONDITION`) or the sum loses more than :data:`H2_BUDGET`
    (:func:`gramian_norms` with the perturbation ``eps cond(V)``).
    """
    from ..lti.frequency import conditioned_lu

    factored = conditioned_lu(V, MAX_CONDITION)
    if factored is None:
        return None
    Bt = scipy.linalg.lu_solve(factored[0], np.asarray(B).astype(complex), check_finite=False)
    return gramian_norms(lam, Bt, C @ V, perturbation=EPS / factored[1])


def state_vectors(plant, controller, x):
    """Vectors ``x`` in the modal coordinates of a loop's plant and controller, in the loop's states.

    Parameters
    ----------
    plant : tuple
        ``(modal form, t)`` of the plant (:func:`sawblade.lti.frequency.scaled_modal_form`: its
        states are ``t * (V z)``).
    controller : tuple
        The controller's ``(modal form, t)``, or ``(D, None)`` for a static gain.
    x : ndarray, shape (n, k)
        Columns in the coordinates of :func:`closed_loop_spectrum` (plant modes, then controller modes),
        such as :attr:`ModalLoop.X`'s.

    Returns
    -------
    ndarray, shape (n, k)
        The same columns in the states of :func:`sawblade.lti.loops.lft_matrices`'s loop (plant states,
        then controller states).
    """
    n_p = plant[1].size
    out = np.empty(x.shape, dtype=complex)
    out[:n_p] = plant[1][:, None] * (plant[0].vectors @ x[:n_p])
    out[n_p:] = x[n_p:] if controller[1] is None else controller[1][:, None] * (controller[0].vectors @ x[n_p:])
    return out


def _parts(modal, n_inputs, n_outputs):
    """``(poles, Bt, Ct, D)`` of a :class:`~sawblade.robust._Modal`, or of a static gain matrix."""
    if isinstance(modal, np.ndarray):
        D = np.asarray(modal, dtype=float).reshape(n_outputs, n_inputs)
        return (np.zeros(0, dtype=complex), np.zeros((0, n_inputs), dtype=complex),
                np.zeros((n_outputs, 0), dtype=complex), D)
    return modal.poles, modal.Bt, modal.Ct, np.asarray(modal.D, dtype=float)


def closed_loop_spectrum(plant, controller, forces, deflections, sign=-1):
    """The closed loop's eigenvalues and eigenvectors from the modal forms of plant and controller.

    Parameters
    ----------
    plant : sawblade.robust._Modal
        The plant diagonalised, inputs ``[w; u]`` (the ``forces`` disturbance
        inputs first) and outputs ``[z; y]`` (the ``deflections`` performance
        outputs first); no feedthrough from the controls to the measurements
        (``D_yu = 0``).
    controller : sawblade.robust._Modal or ndarray
        The controller from ``y`` to ``u`` diagonalised, or a static gain matrix.
    forces, deflections : int
        Numbers of disturbance inputs and performance outputs.
    sign : {-1, +1}
        ``u = sign K y``.

    Returns
    -------
    ModalLoop or None
        None where the structured route does not certify its result (the
        caller then takes a dense eigensolver): ``D_yu != 0``, a pole shared by
        plant and controller, no convergence, ill-conditioned eigenvectors, a
        residual above :data:`MAX_RESIDUAL`.
    """
    nf, nd = int(forces), int(deflections)
    lp, Bp, Cp, Dp = plant.poles, plant.Bt, plant.Ct, np.asarray(plant.D, dtype=float)
    m, p = Bp.shape[1] - nf, Cp.shape[0] - nd
    if np.any(Dp[nd:, nf:]):
        return None
    lk, Bk, Ck, Dk = _parts(controller, p, m)
    Ck, Dk = sign * Ck, sign * Dk
    n_p, n_k = lp.size, lk.size
    n = n_p + n_k
    Bw, Bu, Cz, Cy = Bp[:, :nf], Bp[:, nf:], Cp[:nd], Cp[nd:]
    D11, D12, D21 = Dp[:nd, :nf], Dp[:nd, nf:], Dp[nd:, :nf]
    delta = np.concatenate([lp, lk]).astype(complex)
    U = np.zeros((n, m + p), dtype=complex)
    U[:n_p, :m], U[n_p:, m:] = Bu, Bk
    W = np.zeros((m + p, n), dtype=complex)
    W[:m, :n_p], W[:m, n_p:], W[m:, :n_p] = Dk @ Cy, Ck, Cy
    delta, U, W = separate_repeated(delta, U, W)
    found = _aberth(delta, U, W)
    if found is None:
        return None
    mu, X = found
    certified = _certify(delta, U, W, mu, X)
    if certified is None:
        return None
    lu, radius, condition = certified
    B = np.vstack([Bw + Bu @ (Dk @ D21), Bk @ D21])
    C = np.hstack([Cz + D12 @ (Dk @ Cy), D12 @ Ck])
    D = D11 + D12 @ Dk @ D21
    forms = max(plant.condition, getattr(controller, "condition", 1.0))   # (a static gain: no decomposition)
    return ModalLoop(poles=mu, X=X, lu=lu, B=B, C=C, D=D, radius=radius, perturbation=EPS * max(forms, condition))


def separate_repeated(delta, U, W, repeated=REPEATED, shift=SEPARATION):
    """The same matrix ``diag(delta) + U W`` with no two of ``delta`` within ``repeated`` of each other.

    A pole within ``repeated`` (relative to its magnitude) of an earlier one
    (two identical actuators or sensors, a controller's repeated roll-off) is
    moved by ``shift`` times its magnitude along the real axis (a conjugate
    pair's members alike), and the move is undone exactly by a rank-one term:
    ``diag(delta) = diag(delta') - sum_k epsilon_k e_k e_k^T``, one column
    ``-epsilon_k e_k`` more in ``U`` and one row ``e_k^T`` more in ``W`` per
    moved pole. The matrix is unchanged; only its split into a diagonal and
    a low-rank part is, so that every root has a pole of its own to start
    from (the Ehrlich-Aberth pairing needs distinct poles).

    Parameters
    ----------
    delta : ndarray of complex, shape (n,)
    U : ndarray, shape (n, r)
    W : ndarray, shape (r, n)
    repeated, shift : float

    Returns
    -------
    delta, U, W : ndarray
        Shapes ``(n,)``, ``(n, r + k)``, ``(r + k, n)`` with ``k`` poles moved
        (the inputs themselves where none is).
    """
    n = delta.size
    if n < 2:
        return delta, U, W
    size = np.maximum(np.abs(delta), np.finfo(float).tiny)
    near = repeated * size
    pending = _near_an_earlier(delta, near)
    if not pending:
        return delta, U, W
    delta = np.array(delta, dtype=complex)
    moved = []
    # in ascending order, each pole within `near` of an earlier one (as moved so far): those close to an earlier
    # pole as given, and those a move brings close (the others keep every earlier pole beyond `near`)
    queued = set(pending)
    while pending:
        i = int(heapq.heappop(pending))
        if np.min(np.abs(delta[:i] - delta[i])) > near[i]:
            continue
        epsilon = shift * size[i]
        # the first move that clears every other pole by half the shift
        while np.min(np.abs(np.delete(delta, i) - (delta[i] + epsilon))) <= 0.5 * shift * size[i]:
            epsilon += shift * size[i]
        delta[i] += epsilon
        moved.append((i, epsilon))
        for j in i + 1 + np.flatnonzero(np.abs(delta[i + 1:] - delta[i]) <= near[i + 1:]):
            if j not in queued:
                queued.add(j)
                heapq.heappush(pending, j)
    k = len(moved)
    Ue, We = np.zeros((n, k), dtype=complex), np.zeros((k, n), dtype=complex)
    for col, (i, epsilon) in enumerate(moved):
        Ue[i, col], We[col, i] = -epsilon, 1.0
    return delta, np.hstack([U, Ue]), np.vstack([W, We])


def _near_an_earlier(delta, near):
    """The indices ``i``, ascending, with some ``j < i`` and ``|delta_i - delta_j| <= near_i``.

    Such a pair's imaginary parts differ by ``near_i`` at most, so only the poles within ``2 max(near)`` of
    each other in imaginary part (sorted by it) are compared: the same pairs as all ``n^2`` distances.
    """
    order = np.argsort(delta.imag, kind="stable")
    im = delta.imag[order]
    reach = np.searchsorted(im, im + 2.0 * np.max(near), side="right")   # sorted positions (a margin over max(near))
    found = set()
    for k in np.flatnonzero(reach > np.arange(im.size) + 1):
        a, others = order[k], order[k + 1:reach[k]]
        distance = np.abs(delta[others] - delta[a])
        later, earlier = np.maximum(others, a), np.minimum(others, a)
        found.update(int(i) for i in later[(distance <= near[later]) & (earlier < later)])
    return sorted(found)


def _rank_one_terms(U, W):
    """``(n, r*r)``: row ``j`` is the rank-one term ``W_j U_j`` (column ``j`` of ``W`` times row ``j`` of ``U``)."""
    r = U.shape[1]
    return (W.T[:, :, None] * U[:, None, :]).reshape(-1, r * r)


def _paired_terms(z, delta, U, W, WU, rows):
    """For roots ``z`` paired with the poles ``delta[rows]``: ``(Z, Minv, q, g)``.

    ``Z[i, j] = 1 / (z_i - delta_j)`` with the paired pole's entry zeroed,
    ``Minv`` the inverses of ``M_i(z_i) = I - sum_j Z_ij W_j U_j``,
    ``q = M_i^-1 W_i`` and ``g = z - delta_i - U_i q`` (zero at an eigenvalue).
    """
    r = U.shape[1]
    Z = z[:, None] - delta[None, :]
    np.reciprocal(Z, out=Z)
    Z[np.arange(rows.size), rows] = 0.0
    Minv = _inverse(np.eye(r)[None] - (Z @ WU).reshape(-1, r, r))
    q = np.einsum("irs,si->ir", Minv, W[:, rows])
    g = z - delta[rows] - np.sum(U[rows] * q, axis=1)
    return Z, Minv, q, g


def _inverse(M):
    """Inverses of a stack of small matrices (2 x 2 in closed form, the SISO loop's case)."""
    if M.shape[1] == 2:
        scale = 1.0 / (M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0])
        out = np.empty_like(M)
        out[:, 0, 0], out[:, 1, 1] = M[:, 1, 1] * scale, M[:, 0, 0] * scale
        out[:, 0, 1], out[:, 1, 0] = -M[:, 0, 1] * scale, -M[:, 1, 0] * scale
        return out
    return np.linalg.inv(M)


def _aberth(delta, U, W):
    """All eigenvalues of ``diag(delta) + U W`` by the Ehrlich-Aberth iteration; ``(mu, X)`` or None.

    Root ``i`` starts one fixed-point step from pole ``delta_i`` (its
    first-order shift) and keeps that pairing. The logarithmic derivative of
    the characteristic polynomial at a root paired with ``delta_i`` is

        sum_{j != i} 1 / (z - delta_j) + trace(M_i^-1 M_i') + g_i' / g_i,
        M_i' = sum_{j != i} W_j U_j / (z - delta_j)^2,   g_i' = 1 + U_i M_i^-1 M_i' M_i^-1 W_i,

    (``r x r`` work per root once ``M_i`` and ``M_i'`` are summed), each root
    moves by ``N / (1 - N sum_{j != i} 1 / (z_i - z_j))``, ``N`` the Newton
    step, and stops once its step, or ``g_i`` (its eigen-residual), is at
    rounding level.
    """
    n, r = delta.size, U.shape[1]
    if n == 0:
        return np.zeros(0, dtype=complex), np.zeros((0, 0), dtype=complex)
    all_rows = np.arange(n)
    WU = _rank_one_terms(U, W)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        _, _, _, g = _paired_terms(delta, delta, U, W, WU, all_rows)  # at z = delta_i, g = -U_i M_i^-1 W_i
        z = delta - g
        if not np.all(np.isfinite(z)):
            return None  # a repeated pole (its pairing is ambiguous) or a singular M_i
        # a strongly moved root starts off its conjugate's mirror image: conjugate-symmetric iterates
        # cannot split onto the real axis but by rounding (a pair bound for two real roots then wanders)
        strong = np.abs(g) > 1e-2 * np.abs(delta)
        z[strong] += 1e-3 * np.abs(z[strong]) * np.exp(2.399963j * np.flatnonzero(strong))
        active = all_rows
        Zs = np.empty((n, n), dtype=complex)          # Z and q at the final z, kept as each root settles
        qs = np.empty((n, r), dtype=complex)
        stale = np.zeros(n, dtype=bool)                # settled by a small step: Z, q not at the final z
        for _ in range(MAX_SWEEPS):
            Z, Minv, q, g = _paired_terms(z[active], delta, U, W, WU, active)
            # g is the root's eigen-residual (A_mod x - z x = -g e_i for the x below): at rounding it is done
            open_ = np.abs(g) > CONVERGED_STEP * np.abs(z[active])
            Zs[active[~open_]], qs[active[~open_]] = Z[~open_], q[~open_]
            stale[active[~open_]] = False
            rows = active[open_]
            if rows.size == 0:
                break
            Z, Minv, q, g = Z[open_], Minv[open_], q[open_], g[open_]
            dM = (Z ** 2 @ WU).reshape(-1, r, r)                        # M_i'
            trace = np.einsum("iab,iba->i", Minv, dM)
            pt = np.einsum("ir,irs->is", U[rows], Minv)               # U_i M_i^-1
            slope = 1.0 + np.einsum("ia,iab,ib->i", pt, dM, q)
            logder = np.sum(Z, axis=1) + trace + slope / g
            newton = 1.0 / logder
            others = z[rows][:, None] - z[None, :]
            others[np.arange(rows.size), rows] = np.inf
            repulsion = np.sum(np.reciprocal(others, out=others), axis=1)
            step = newton / (1.0 - newton * repulsion)
            step[g == 0.0] = 0.0
            if not np.all(np.isfinite(step)):
                return None
            z[rows] -= step
            moving = np.abs(step) > CONVERGED_STEP * np.abs(z[rows])
            stale[rows[~moving]] = True
            active = rows[moving]
            if active.size == 0:
                break
        else:
            return None
        if np.any(stale):
            rows = np.flatnonzero(stale)
            Zs[rows], _, qs[rows], _ = _paired_terms(z[rows], delta, U, W, WU, rows)
        X = Zs.T * (U @ qs.T)                                          # x_j = U_j q / (mu - delta_j), j != i
    X[all_rows, all_rows] = 1.0
    norms = np.linalg.norm(X, axis=0)
    if not np.all(np.isfinite(norms)):
        return None
    return z, X / norms[None, :]


def _certify(delta, U, W, mu, X):
    """``(lu, radius, cond(X))`` if ``(mu, X)`` is certified to be the whole eigendecomposition, else None."""
    n = mu.size
    if n == 0:
        return (np.zeros((0, 0), dtype=complex), np.zeros(0, dtype=np.int32)), 0.0, 1.0
    from ..lti.frequency import conditioned_lu

    factored = conditioned_lu(X, MAX_CONDITION)
    if factored is None:
        return None
    lu, rcond, norm1 = factored
    residual = delta[:, None] * X + U @ (W @ X) - X * mu[None, :]
    columns = np.linalg.norm(residual, axis=0)
    if not np.all(columns <= MAX_RESIDUAL * np.maximum(np.abs(mu), np.finfo(float).tiny)):
        return None
    # ||X^-1 R||_2 <= ||X^-1||_2 ||R||_F <= sqrt(n) ||X^-1||_1 ||R||_F with ||X^-1||_1 ~ 1 / (rcond ||X||_1)
    # (LAPACK's estimate, tripled)
    radius = 3.0 * math.sqrt(n) * float(np.linalg.norm(residual)) / (rcond * norm1)
    if not np.isfinite(radius):
        return None
    return lu, radius, 1.0 / rcond
