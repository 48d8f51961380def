r"""Order reduction of blade plants and of their controllers.

Plants
------
:func:`reduce_plant` offers

* **modal truncation**: the state matrix is brought to a real block-diagonal
  modal form (one ``2 x 2`` block ``[[sigma, omega], [-omega, sigma]]`` per
  complex pair ``sigma +- i omega``, a ``1 x 1`` block per real pole) and the
  modes of lowest natural frequency ``|lambda|`` (or those inside a band) are
  kept. In modal coordinates the plant is the sum of its modes, so the error
  ``P - P_r`` is exactly the sum of the dropped modes, and its H-infinity norm
  is reported.
* **balanced truncation of the well-damped stable part**: the plant is split,
  by an ordered real Schur form and a Sylvester equation, into
  ``P = P_keep + P_rest``, where ``P_keep`` holds the poles on or right of the
  imaginary axis and the lightly damped ones (damping ratio below
  ``damping_threshold``), kept exactly, and ``P_rest`` the well-damped stable
  poles, balanced-truncated with :func:`control.balred` (SLICOT AB09AD). The
  Hankel singular values of ``P_rest`` (from square-root factors of its
  gramians, :func:`hankel_singular_values`) are reported with the bound
  ``||P - P_r||_inf <= 2 sum_{k > r} sigma_k``. Undamped gyroscopic models have
  imaginary-axis poles, for which the Gramians do not exist, so the split is
  what makes balanced truncation possible at all (MODEL.md section 6).

Controllers
-----------
:func:`reduce_controller` reduces ``K`` (for ``u = sign K y``, default
``sign=-1``, i.e. ``u = -K y``) by balanced truncation of its stable part
(unstable and imaginary-axis controller poles kept exactly), by modal
truncation (the most dominant modes kept) or by closed-loop frequency-weighted
balanced truncation (Enns 1984), and **always** closes the loop of the reduced
controller with the full plant: the result carries the closed-loop poles, the
stability verdict, the relative change of the H-infinity norm of the loop map
and of the sensitivity peak, and the change of the generalised stability
margin ``b(P, K)``. A controller reduced by balanced truncation can
destabilise the loop even when its Hankel singular values look harmless
(MODEL.md section 6); nothing here reports a reduced controller as stable
without its closed-loop poles.

Loop map
--------
With loop inputs ``v1`` (added to the plant output) and ``v2`` (added to the
plant input), ``e = y + v1`` and ``u = sign K e``, the loop map is

    [e ]   [ I ]                    [v1]
    [z2] = [ K ] (I - sign P K)^-1 [I  P] [v2],

which for ``sign = -1`` is ``[I; K] (I + P K)^-1 [I P]``; ``b(P, K)`` is the
inverse of its H-infinity norm when the loop is internally stable (else 0),
and the sensitivity ``S = (I - sign P K)^-1`` is its ``v1 -> e`` block.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from ..bounds import brief
from ..errors import NumericalError, StudyError
from ..lti.loops import loop_matrices
from ..lti.norms import hankel_singular_values_matrices, hinf_norm_matrices, lyapunov_factor
from ..lti.stability import on_or_right_of_axis, right_of_axis
from ..lti.statespace import as_statespace, block_diagonal, matrices, statespace
from ..robust.margin import stability_margin

__all__ = ["REDUCTION_METHODS", "PlantReduction", "ControllerReduction", "reduce_plant", "reduce_controller", "modal_form",
           "split_system", "hankel_singular_values", "closed_loop", "loop_hinf_norm"]

#: The methods of :func:`reduce_controller` (and of ``[controller] reduction``).
REDUCTION_METHODS = ("balanced", "modal", "frequency_weighted")
#: Damping ratio below which a stable pole is kept exactly by balanced truncation.
DAMPING_THRESHOLD = 1e-3
#: Largest condition number of an eigenvector matrix accepted for a modal form.
MODAL_CONDITION_LIMIT = 1e10


# ----------------------------------------------------------------------------------------------
# Systems


def _eigvals(A):
    return np.linalg.eigvals(A) if A.shape[0] else np.zeros(0, dtype=complex)


def _damping_ratio(lam):
    lam = np.asarray(lam, dtype=complex)
    size = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(size > 0, -lam.real / np.where(size > 0, size, 1.0), -1.0)
    return zeta


# ----------------------------------------------------------------------------------------------
# Modal form and splitting


@dataclass(frozen=True)
class _Modal:
    T: np.ndarray           # x = T z
    Tinv: np.ndarray
    A: np.ndarray           # block-diagonal, exact blocks
    eigenvalues: np.ndarray  # one per block (the one with Im >= 0)
    slices: tuple           # state slice of each block


def _modal(A) -> _Modal:
    """Real block-diagonal modal form, blocks by ascending ``|lambda|``."""
    n = A.shape[0]
    if n == 0:
        return _Modal(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)), np.zeros(0, dtype=complex), ())
    lam, V = scipy.linalg.eig(A)
    if not np.all(np.isfinite(lam)):
        raise NumericalError("modal form: the state matrix has non-finite eigenvalues")
    # LAPACK returns a complex pair as adjacent conjugates; keep the one with Im > 0.
    blocks = []
    k = 0
    while k < n:
        if lam[k].imag == 0.0:
            v = V[:, k].real
            blocks.append((lam[k], [v / np.linalg.norm(v)]))
            k += 1
            continue
        j = k if lam[k].imag > 0 else k + 1
        if k + 1 >= n or not np.isclose(lam[k], np.conj(lam[k + 1]), rtol=1e-12, atol=0.0):
            raise NumericalError("modal form: complex eigenvalues not in conjugate pairs")
        v = V[:, j]
        a, b = v.real, v.imag
        # rotate the eigenvector's phase so that its real and imaginary parts are orthogonal
        theta = 0.5 * math.atan2(2.0 * (a @ b), b @ b - a @ a)
        v = v * np.exp(1j * theta)
        scale = np.linalg.norm(v)  # one scale for both columns keeps the block [[s, w], [-w, s]]
        blocks.append((lam[j], [v.real / scale, v.imag / scale]))
        k += 2
    blocks.sort(key=lambda item: (abs(item[0]), item[0].real))
    columns, slices, values = [], [], []
    Am = np.zeros((n, n))
    row = 0
    for value, vectors in blocks:
        size = len(vectors)
        sl = slice(row, row + size)
        if size == 1:
            Am[sl, sl] = value.real
        else:
            Am[sl, sl] = [[value.real, value.imag], [-value.imag, value.real]]
        columns += vectors
        slices.append(sl)
        values.append(value)
        row += size
    T = np.column_stack(columns)
    cond = np.linalg.cond(T)
    if not np.isfinite(cond) or cond > MODAL_CONDITION_LIMIT:
        raise NumericalError(f"modal form: eigenvector matrix condition number {cond:.3g} (defective or "
                             "nearly defective state matrix)")
    Tinv = np.linalg.solve(T, np.eye(n))
    return _Modal(T, Tinv, Am, np.array(values, dtype=complex), tuple(slices))


def modal_form(sys):
    """A real block-diagonal modal realisation, modes by ascending natural frequency.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time system with diagonalisable state matrix.

    Returns
    -------
    system : control.StateSpace
        The equivalent system with block-diagonal ``A`` (``2 x 2`` blocks for
        complex pairs, ``1 x 1`` for real poles), ordered by ``|lambda|``.
    eigenvalues : numpy.ndarray
        One eigenvalue per block (the one with non-negative imaginary part).
    slices : tuple of slice
        The states of each block.
    """
    sys = as_statespace(sys, "modal_form")
    A, B, C, D = matrices(sys)
    m = _modal(A)
    return statespace(m.A, m.Tinv @ B, C @ m.T, D, like=sys), m.eigenvalues, m.slices


def _split(A, B, C, keep):
    """Split ``(A, B, C)`` into the part with the selected poles and the rest.

    ``keep(re, im) -> bool`` selects. An ordered real Schur form
    ``Z^T A Z = [[T11, T12], [0, T22]]`` is decoupled by ``X`` solving
    ``T11 X - X T22 + T12 = 0``. Returns ``(A1, B1, C1), (A2, B2, C2)`` with
    ``C (sI - A)^-1 B = C1 (sI - A1)^-1 B1 + C2 (sI - A2)^-1 B2``.
    """
    n = A.shape[0]
    if n == 0:
        empty = (np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)))
        return empty, empty
    lam = _eigvals(A)
    wanted = int(sum(bool(keep(x.real, x.imag)) for x in lam))
    if wanted == 0:
        return (np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0))), (A, B, C)
    if wanted == n:
        return (A, B, C), (np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)))
    T, Z, sdim = scipy.linalg.schur(A, output="real", sort=lambda x, y: bool(keep(x, y)))
    if sdim != wanted:
        raise NumericalError(f"split: the ordered Schur form selected {sdim} poles instead of {wanted} "
                             "(a pole lies on the selection boundary)")
    k = sdim
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    X = scipy.linalg.solve_sylvester(T11, -T22, -T12)
    if not np.all(np.isfinite(X)):
        raise NumericalError("split: the Sylvester equation that decouples the two parts is singular")
    Bz, Cz = Z.T @ B, C @ Z
    B1 = Bz[:k] - X @ Bz[k:]
    C2 = Cz[:, :k] @ X + Cz[:, k:]
    return (T11, B1, Cz[:, :k]), (T22, Bz[k:], C2)


def split_system(sys, keep):
    """Additive split ``sys = kept + rest`` by pole location.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time system.
    keep : callable
        ``keep(real, imag) -> bool`` for a pole ``real + i imag``.

    Returns
    -------
    kept, rest : control.StateSpace
        ``kept`` has the selected poles and zero feedthrough; ``rest`` the
        others and the feedthrough of ``sys``.
    """
    sys = as_statespace(sys, "split_system")
    A, B, C, D = matrices(sys)
    (A1, B1, C1), (A2, B2, C2) = _split(A, B, C, keep)
    return statespace(A1, B1, C1, np.zeros_like(D), like=sys), statespace(A2, B2, C2, D, like=sys)


def _condition(A, B, C):
    """Modal coordinates when well conditioned (better scaled Gramians), else as given."""
    if A.shape[0] == 0:
        return A, B, C
    try:
        m = _modal(A)
    except NumericalError:
        return A, B, C
    return m.A, m.Tinv @ B, C @ m.T


# ----------------------------------------------------------------------------------------------
# Gramians and norms


def hankel_singular_values(sys, method="hammarling"):
    """Hankel singular values of a stable system, descending, never NaN.

    The square roots of the eigenvalues of the product of the gramians,
    computed as the singular values of ``Lo^T Lc`` from square-root (Cholesky)
    factors ``P = Lc Lc^T``, ``Q = Lo Lo^T`` of both gramians
    (:func:`sawblade.lti.norms.hankel_singular_values_matrices`; ``method``
    ``"hammarling"``, SLICOT ``SB03OD``, or ``"eigen"``), in real modal
    coordinates where those are well conditioned. Unlike
    :func:`control.hsvd`, which takes square roots of the computed eigenvalues
    of ``Q P`` and so turns a rounding-level negative value of a non-minimal
    state into a NaN (sorted first, it shifts every truncation bound by one
    order), the values are non-negative by construction. These are the values
    every truncation bound of this module is computed from
    (:class:`PlantReduction`, :class:`ControllerReduction`).

    Raises :class:`StudyError` for poles on or right of the imaginary axis
    (split them off first, see :func:`split_system`).
    """
    sys = as_statespace(sys, "hankel_singular_values")
    A, B, C, D = matrices(sys)
    if A.shape[0] == 0:
        return np.zeros(0)
    if np.any(on_or_right_of_axis(_eigvals(A))):
        raise StudyError("hankel_singular_values: the system has poles on or right of the imaginary axis; "
                         "split them off first (split_system)")
    A, B, C = _condition(A, B, C)
    return hankel_singular_values_matrices(A, B, C, method)


# ----------------------------------------------------------------------------------------------
# Loops


def closed_loop(P, K, sign=-1):
    """The loop map ``[v1; v2] -> [e; z2]`` of ``P`` with ``u = sign K e``.

    Parameters
    ----------
    P : control.StateSpace
        Plant, ``m`` inputs, ``p`` outputs.
    K : control.StateSpace
        Controller, ``p`` inputs, ``m`` outputs.
    sign : {-1, +1}
        ``-1``: ``u = -K y`` (negative feedback); ``+1``: ``u = +K y``.

    Returns
    -------
    control.StateSpace
        States ``[x_P, x_K]``, inputs ``[v1 (p); v2 (m)]`` (at the plant output
        and input), outputs ``[e (p); z2 (m)]`` with ``e = y + v1`` and
        ``z2 = K e``. Its ``v1 -> e`` block is the sensitivity
        ``(I - sign P K)^-1``; its poles are the closed-loop poles. Built by
        :func:`sawblade.lti.loop_matrices` (``z2 = sign u``).
    """
    P = as_statespace(P, "plant")
    K = as_statespace(K, "controller")
    A, B, C, D = loop_matrices(P, K, sign)
    p = P.noutputs
    C, D = C.copy(), D.copy()
    C[p:] *= sign
    D[p:] *= sign
    return statespace(A, B, C, D)


def _loop_numbers(P, K, sign):
    """``(poles, stable, loop norm, sensitivity peak)``; the norms are inf when unstable."""
    L = closed_loop(P, K, sign)
    A, B, C, D = matrices(L)
    poles = _eigvals(A)
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    stable = not np.any(on_or_right_of_axis(poles))
    if not stable:
        return poles, False, math.inf, math.inf
    p = P.noutputs
    norm, _ = hinf_norm_matrices(A, B, C, D)
    peak, _ = hinf_norm_matrices(A, B[:, :p], C[:p], D[:p, :p])
    return poles, True, norm, peak


def loop_hinf_norm(P, K, sign=-1):
    """H-infinity norm of the loop map ``[I; K] (I - sign P K)^-1 [I P]`` (inf if unstable)."""
    return _loop_numbers(P, K, sign)[2]


def _stability_margin(P, K, sign, own_norm, how="auto"):
    """``(b(P, K), source)``: ``1 / norm`` of the loop map for ``how = "sweep"``, else
    :func:`sawblade.robust.stability_margin` (``"auto"``, ``"robust"``)."""
    if how == "sweep":
        return (0.0 if not math.isfinite(own_norm) else 1.0 / own_norm), "loop H-infinity norm"
    return float(stability_margin(P, K, sign=sign)), "sawblade.robust.stability_margin"


# ----------------------------------------------------------------------------------------------
# Plant reduction


@dataclass(frozen=True)
class PlantReduction:
    """A reduced plant and what was dropped.

    Attributes
    ----------
    system : control.StateSpace
        The reduced plant (same inputs, outputs and feedthrough).
    method : str
        ``"modal"`` or ``"balanced"``.
    order, full_order : int
        States of the reduced and of the original plant.
    kept_exactly : int
        States carried over unchanged: for ``"modal"`` all of them; for
        ``"balanced"`` the unstable, imaginary-axis, lightly damped (and
        in-band) part.
    eigenvalues : numpy.ndarray
        Poles of the reduced plant (one per conjugate pair, ``Im >= 0``),
        ascending modulus.
    hankel_singular_values : numpy.ndarray or None
        ``"balanced"``: Hankel singular values of the well-damped stable part,
        descending (the first ``order - kept_exactly`` were kept).
    error_bound : float
        ``"balanced"``: ``2 sum`` of the truncated Hankel singular values, a
        bound on ``||P - P_r||_inf``. ``"modal"``: the H-infinity norm of the
        dropped modes, which *is* ``||P - P_r||_inf`` (inf if one of them is
        unstable or undamped).
    """

    system: object
    method: str
    order: int
    full_order: int
    kept_exactly: int
    eigenvalues: np.ndarray
    hankel_singular_values: np.ndarray | None
    error_bound: float

    @property
    def frequencies(self) -> np.ndarray:
        """Natural frequencies ``|lambda|`` of the reduced plant's modes [rad/s]."""
        return np.abs(self.eigenvalues)

    @property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratios ``-Re(lambda) / |lambda|`` of the reduced plant's modes [-]."""
        return _damping_ratio(self.eigenvalues)


def _check_order(order, full, name="order", below_full=False):
    """``order`` as an int in ``[0, full]``, or ``[1, full - 1]`` where ``below_full`` (a reduction proper)."""
    low, high = (1, full - 1) if below_full else (0, full)
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise StudyError(f"{name} = {brief(order)}: must be an integer in [{low}, {high}]")
    order = int(order)
    if below_full and full < 2:
        raise StudyError(f"{name} = {order}: the controller has {full} state(s); a reduction needs at least 2")
    if not low <= order <= high:
        raise StudyError(f"{name} = {order}: must lie in [{low}, {high}] "
                         + (f"(below the full order {full})" if below_full else "(the full order)"))
    return order


def _check_band(keep_band):
    if keep_band is None:
        return None
    try:
        lo, hi = (float(v) for v in keep_band)
    except (TypeError, ValueError):
        raise StudyError(f"keep_band = {keep_band!r}: must be (low, high) in rad/s") from None
    if not (0.0 <= lo < hi):
        raise StudyError(f"keep_band = {keep_band!r}: need 0 <= low < high [rad/s]")
    return lo, hi


def _check_threshold(value):
    value = float(value)
    if not 0.0 <= value < 1.0:
        raise StudyError(f"damping_threshold = {value!r}: must lie in [0, 1)")
    return value


def _pick_blocks(sizes, ranked, budget, forced, prefix=True):
    """Blocks to keep: the ``forced`` ones, then ``ranked`` ones until ``budget`` states.

    ``prefix``: stop at the first ranked block that does not fit (the kept
    ones are then a leading part of the ranking); otherwise skip it and go on.
    Returns ``(chosen, used, next_size)``, ``next_size`` the size of the first
    block left out (0 if none).
    """
    chosen = list(forced)
    used = sum(sizes[i] for i in chosen)
    next_size = 0
    for i in ranked:
        if i in chosen:
            continue
        if used + sizes[i] <= budget:
            chosen.append(i)
            used += sizes[i]
            continue
        next_size = next_size or sizes[i]
        if prefix:
            break
    return sorted(chosen), used, next_size


def reduce_plant(P, order=None, method="modal", keep_band=None, damping_threshold=DAMPING_THRESHOLD):
    """Reduce a plant by modal or by balanced truncation.

    Parameters
    ----------
    P : control.StateSpace or control.TransferFunction
        Continuous-time plant (e.g. :func:`sawblade.plant.plant`).
    order : int, optional
        States of the reduced plant. ``"modal"``: the modes of lowest natural
        frequency are kept (a complex pair counts two; an order that would
        split a pair is an error); with ``keep_band`` and no ``order`` all the
        modes in the band are kept. ``"balanced"``: required.
    method : {"modal", "balanced"}
        Modal truncation, or balanced truncation of the well-damped stable part.
    keep_band : (float, float), optional
        ``(low, high)`` [rad/s]. ``"modal"``: only modes with ``low <= |lambda|
        <= high`` are candidates (lowest first). ``"balanced"``: modes in the
        band are kept exactly, like the lightly damped ones. Modal truncation
        always keeps unstable modes (right of the imaginary axis); undamped
        ones are treated like the others.
    damping_threshold : float
        ``"balanced"``: stable poles with damping ratio below this [-] are kept
        exactly (default ``1e-3``), as are poles on or right of the imaginary axis.

    Returns
    -------
    PlantReduction

    Notes
    -----
    Balanced truncation bound (Enns 1984; Glover 1984): with ``sigma_k`` the
    Hankel singular values of the balanced part ``P_rest``,
    ``||P - P_r||_inf <= 2 sum_{k > r} sigma_k``. Modal truncation has no a priori
    bound; in modal coordinates ``P - P_r`` is the sum of the dropped modes, and
    its norm is computed.
    """
    P = as_statespace(P, "reduce_plant")
    if method not in ("modal", "balanced"):
        raise StudyError(f"method = {method!r}: must be 'modal' or 'balanced'")
    band = _check_band(keep_band)
    threshold = _check_threshold(damping_threshold)
    A, B, C, D = matrices(P)
    full = A.shape[0]
    if order is None and not (method == "modal" and band is not None):
        raise StudyError(f"reduce_plant: give the order (method {method!r})")
    if order is not None:
        order = _check_order(order, full)

    if method == "modal":
        m = _modal(A)
        sizes = [sl.stop - sl.start for sl in m.slices]
        forced = [i for i, lam in enumerate(m.eigenvalues) if right_of_axis([lam])[0]]
        candidates = list(range(len(sizes)))
        if band is not None:
            candidates = [i for i in candidates if band[0] <= abs(m.eigenvalues[i]) <= band[1]]
        if order is None:
            order = sum(sizes[i] for i in set(candidates) | set(forced))
        forced_states = sum(sizes[i] for i in forced)
        if forced_states > order:
            raise StudyError(f"order = {order}: the plant has {forced_states} states of unstable modes, "
                             "which modal truncation always keeps")
        chosen, used, next_size = _pick_blocks(sizes, candidates, order, forced)
        if used != order:
            options = f"{used}" + (f" or {used + next_size}" if next_size else "")
            raise StudyError(f"order = {order}: not reachable without splitting a complex pair"
                             + (" or leaving the band" if band else "") + f"; try {options}")
        idx = np.concatenate([np.arange(m.slices[i].start, m.slices[i].stop) for i in chosen]).astype(int) \
            if chosen else np.zeros(0, dtype=int)
        rest = np.setdiff1d(np.arange(full), idx)
        Bm, Cm = m.Tinv @ B, C @ m.T
        Ar, Br, Cr = m.A[np.ix_(idx, idx)], Bm[idx], Cm[:, idx]
        if rest.size == 0:
            bound = 0.0
        elif np.any(on_or_right_of_axis(_eigvals(m.A[np.ix_(rest, rest)]))):
            bound = math.inf
        else:
            bound, _ = hinf_norm_matrices(m.A[np.ix_(rest, rest)], Bm[rest], Cm[:, rest], np.zeros_like(D))
        system = statespace(Ar, Br, Cr, D, like=P)
        return PlantReduction(system, "modal", idx.size, full, idx.size, _upper(_eigvals(Ar)), None, float(bound))

    def keep(x, y):
        lam = complex(x, y)
        if on_or_right_of_axis([lam])[0] or _damping_ratio(lam) < threshold:
            return True
        return band is not None and band[0] <= abs(lam) <= band[1]

    (A1, B1, C1), (A2, B2, C2) = _split(A, B, C, keep)
    kept = A1.shape[0]
    if order < kept:
        raise StudyError(f"order = {order}: the plant has {kept} states in poles that balanced truncation keeps "
                         f"exactly (unstable, on the imaginary axis, damping ratio < {threshold:g}"
                         + (", or in keep_band" if band else "") + f"); choose order >= {kept}")
    A1, B1, C1 = _condition(A1, B1, C1)
    A2, B2, C2 = _condition(A2, B2, C2)
    Ar2, Br2, Cr2, hsv = _balanced_truncation(A2, B2, C2, order - kept)
    bound = 2.0 * float(np.sum(hsv[Ar2.shape[0]:]))
    Ar = block_diagonal(A1, Ar2)
    Br, Cr = np.vstack([B1, Br2]), np.hstack([C1, Cr2])
    system = statespace(Ar, Br, Cr, D, like=P)
    return PlantReduction(system, "balanced", Ar.shape[0], full, kept, _upper(_eigvals(Ar)), hsv, bound)


def _upper(lam):
    lam = lam[lam.imag >= 0]
    return lam[np.argsort(np.abs(lam), kind="stable")]


def _balanced_truncation(A, B, C, order):
    """Balanced truncation of a stable ``(A, B, C)`` with :func:`control.balred`; also its HSVs.

    The HSVs are those of :func:`hankel_singular_values` (square-root factors of
    the gramians, never NaN), so that ``2 sum`` of the discarded ones is the
    bound for the order actually returned.
    """
    import control as ct

    n = A.shape[0]
    if n == 0:
        return A, B, C, np.zeros(0)
    sys = ct.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
    hsv = hankel_singular_values_matrices(A, B, C)
    if order >= n:
        return A, B, C, hsv
    if order == 0:
        return np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), hsv
    red = ct.balred(sys, order, method="truncate")
    return matrices(red)[:3] + (hsv,)


# ----------------------------------------------------------------------------------------------
# Controller reduction


@dataclass(frozen=True)
class ControllerReduction:
    """A reduced controller and the check of its loop with the full plant.

    Attributes
    ----------
    K : control.StateSpace
        The reduced controller, for ``u = sign K y`` like the original.
    method : str
        ``"balanced"``, ``"modal"`` or ``"frequency_weighted"``.
    sign : int
        The feedback sign (``-1``: ``u = -K y``).
    order, full_order : int
        States of the reduced and of the original controller.
    kept_exactly : int
        States carried over unchanged (unstable, imaginary-axis, lightly damped
        controller poles).
    hankel_singular_values : numpy.ndarray or None
        Hankel singular values (frequency-weighted ones for
        ``"frequency_weighted"``) of the reduced part, descending.
    error_bound : float or None
        ``"balanced"``: ``2 sum`` of the truncated Hankel singular values, a
        bound on ``||K - K_r||_inf``; None for the other methods.
    error : float
        ``||K - K_r||_inf``, computed from the part that was reduced (the
        dropped modes, or the stable part and its truncation), so that the
        exactly kept poles cancel exactly; ``error <= error_bound``.
    stable : bool
        Whether the loop of the **full** plant with the reduced controller is
        internally stable (from its closed-loop poles).
    closed_loop_poles : numpy.ndarray
        Those poles, ascending modulus.
    loop_norm_full, loop_norm : float
        H-infinity norm of the loop map ``[I; K] (I - sign P K)^-1 [I P]``
        with the full and with the reduced controller (inf if unstable).
    performance_loss : float
        ``loop_norm / loop_norm_full - 1`` (inf if unstable).
    sensitivity_peak_full, sensitivity_peak : float
        ``||(I - sign P K)^-1||_inf`` with the full and reduced controller.
    sensitivity_loss : float
        ``sensitivity_peak / sensitivity_peak_full - 1``.
    margin_full, margin : float
        ``b(P, K)`` with the full and reduced controller (0 if unstable).
    margin_change : float
        ``margin - margin_full``.
    margin_source : str
        ``"sawblade.robust.stability_margin"`` or ``"frequency sweep"``
        (``1 / loop norm``).
    """

    K: object
    method: str
    sign: int
    order: int
    full_order: int
    kept_exactly: int
    hankel_singular_values: np.ndarray | None
    error_bound: float | None
    error: float
    stable: bool
    closed_loop_poles: np.ndarray
    loop_norm_full: float
    loop_norm: float
    performance_loss: float
    sensitivity_peak_full: float
    sensitivity_peak: float
    sensitivity_loss: float
    margin_full: float
    margin: float
    margin_change: float
    margin_source: str

    def __repr__(self) -> str:
        return (f"ControllerReduction(method={self.method!r}, order={self.order}/{self.full_order}, "
                f"stable={self.stable}, performance_loss={self.performance_loss:.3g}, "
                f"margin={self.margin:.4g} (full {self.margin_full:.4g}))")


def _weighted_truncation(A, B, C, order, Wi=None, Wo=None):
    """Enns' frequency-weighted balanced truncation of a stable ``(A, B, C)``.

    ``Wi`` (input weight, into the system) and ``Wo`` (output weight) are
    stable ``(A, B, C, D)`` tuples or None. The weighted controllability Gramian
    is the ``(1, 1)`` block of that of ``G Wi``, the weighted observability
    Gramian the ``(2, 2)`` block of that of ``Wo G``; both are balanced by the
    square-root method and truncated.
    """
    n = A.shape[0]
    if Wi is not None:
        Aw, Bw, Cw, Dw = Wi
        nw = Aw.shape[0]
        Aa = np.block([[A, B @ Cw], [np.zeros((nw, n)), Aw]])
        Ba = np.vstack([B @ Dw, Bw])
        Lc = lyapunov_factor(Aa, Ba)[:n]          # (1, 1) block of the gramian: Lc[:n] Lc[:n]^T
    else:
        Lc = lyapunov_factor(A, B)
    if Wo is not None:
        Ao, Bo, Co, Do = Wo
        no = Ao.shape[0]
        Aa = np.block([[Ao, Bo @ C], [np.zeros((n, no)), A]])
        Ca = np.hstack([Co, Do @ C])
        Lo = lyapunov_factor(Aa.T, Ca.T)[no:]     # (2, 2) block
    else:
        Lo = lyapunov_factor(A.T, C.T)
    U, sigma, Vt = np.linalg.svd(Lo.T @ Lc, full_matrices=False)
    sigma = sigma[:n]  # the factors may have more columns than states; the rest are zero
    if order == 0:
        return np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)), sigma
    if sigma[order - 1] <= 1e-14 * sigma[0]:
        raise NumericalError(f"frequency-weighted truncation: weighted Hankel singular value {order} is "
                             f"{sigma[order - 1]:.3g} (relative {sigma[order - 1] / sigma[0]:.3g}); "
                             "the weighted system has fewer than order observable and controllable states")
    scale = 1.0 / np.sqrt(sigma[:order])
    Tr = Lc @ Vt[:order].T * scale
    Tl = (scale[:, None] * U[:, :order].T) @ Lo.T
    return Tl @ A @ Tr, Tl @ B, C @ Tr, sigma


def _weights(P, K, sign, weighting):
    """Closed-loop weights ``(Wi, Wo)`` as matrix tuples, in modal coordinates where possible."""
    L = closed_loop(P, K, sign)
    A, B, C, D = matrices(L)
    p, m = P.noutputs, P.ninputs
    A, B, C = _condition(A, B, C)
    if weighting == "stability":
        # v2 -> e is (I - sign P K)^-1 P: what an additive controller error sees (up to sign)
        return (A, B[:, p:], C[:p], D[:p, p:]), None
    # performance: K_r (I - s P K_r)^-1 - K (I - s P K)^-1 ~ (I - s K P)^-1 (K_r - K) (I - s P K)^-1
    Wi = (A, B[:, :p], C[:p], D[:p, :p])                  # v1 -> e: (I - sign P K)^-1
    # (I - sign K P)^-1 = I + sign K (I - sign P K)^-1 P: v2 -> z2 is K (I - sign P K)^-1 P
    Wo = (A, B[:, p:], sign * C[p:], np.eye(m) + sign * D[p:, p:])
    return Wi, Wo


def _norm_of(A, B, C):
    """``||C (sI - A)^-1 B||_inf`` of a stable strictly proper part (0 without states)."""
    if A.shape[0] == 0:
        return 0.0
    return float(hinf_norm_matrices(A, B, C, np.zeros((C.shape[0], B.shape[1])))[0])


def _dominance(A, B, C, sl, lam):
    """Peak gain of one modal block, ``sigma_max(C_i (i w_i - A_i)^-1 B_i)`` at ``w_i = Im lambda``."""
    Ai, Bi, Ci = A[sl, sl], B[sl], C[:, sl]
    G = Ci @ np.linalg.solve(1j * abs(lam.imag) * np.eye(Ai.shape[0]) - Ai, Bi)
    return float(np.linalg.norm(G, 2))


def reduce_controller(P, K, order, method="balanced", sign=-1, damping_threshold=DAMPING_THRESHOLD,
                      weighting="stability", margin="auto"):
    """Reduce a controller and check the reduced loop with the full plant.

    Parameters
    ----------
    P : control.StateSpace or control.TransferFunction
        The full plant the controller is for.
    K : control.StateSpace or control.TransferFunction
        The controller, stabilising ``P`` for ``u = sign K y``.
    order : int
        States of the reduced controller (those kept exactly included), in
        ``[1, full order - 1]``.
    method : {"balanced", "modal", "frequency_weighted"}
        ``"balanced"``: balanced truncation of the stable part (SLICOT through
        :func:`control.balred`). ``"modal"``: the stable modes of largest peak
        gain are kept. ``"frequency_weighted"``: Enns' balanced truncation of
        the stable part with closed-loop weights (see ``weighting``).
    sign : {-1, +1}
        ``-1`` (default): ``u = -K y``; ``+1``: ``u = +K y``.
    damping_threshold : float
        ``"balanced"`` and ``"frequency_weighted"``: stable controller poles of
        damping ratio below this [-] are kept exactly, as are those on or right
        of the imaginary axis (all methods).
    weighting : {"stability", "performance"}
        ``"frequency_weighted"`` only. ``"stability"``: input weight
        ``(I - sign P K)^-1 P``, the map an additive controller error ``K - K_r``
        closes a loop around (small-gain: the loop stays stable while
        ``||(K - K_r) (I - sign P K)^-1 P||_inf < 1``). ``"performance"``:
        output weight ``(I - sign K P)^-1`` and input weight
        ``(I - sign P K)^-1``, the first-order change of the closed-loop map
        ``K (I - sign P K)^-1``.
    margin : {"auto", "robust", "sweep"}
        How ``b(P, K)`` is computed: :func:`sawblade.robust.stability_margin`
        (``"robust"``; ``"auto"`` uses it where that module exists) or the
        inverse of this module's own frequency-sweep loop norm (``"sweep"``,
        also the fallback of ``"auto"``).

    Returns
    -------
    ControllerReduction
        With ``stable`` from the closed-loop poles of ``P`` with the reduced
        controller, and the performance and margin changes against the full one.

    Raises
    ------
    StudyError
        If ``K`` does not stabilise ``P``, or ``order`` is not an integer in
        ``[1, full order - 1]`` or is below the number of states that must be
        kept exactly.
    """
    P = as_statespace(P, "plant")
    K = as_statespace(K, "controller")
    if method not in REDUCTION_METHODS:
        raise StudyError(f"method = {method!r}: must be 'balanced', 'modal' or 'frequency_weighted'")
    if weighting not in ("stability", "performance"):
        raise StudyError(f"weighting = {weighting!r}: must be 'stability' or 'performance'")
    if margin not in ("auto", "robust", "sweep"):
        raise StudyError(f"margin = {margin!r}: must be 'auto', 'robust' or 'sweep'")
    threshold = _check_threshold(damping_threshold)
    Ak, Bk, Ck, Dk = matrices(K)
    full = Ak.shape[0]
    order = _check_order(order, full, below_full=True)
    poles_full, stable_full, norm_full, peak_full = _loop_numbers(P, K, sign)
    if not stable_full:
        worst = poles_full[np.argmax(poles_full.real)]
        raise StudyError(f"the controller does not stabilise the plant (closed-loop pole {worst:.6g}); "
                         "nothing to reduce")

    hsv, bound = None, None
    if method == "modal":
        m = _modal(Ak)
        sizes = [sl.stop - sl.start for sl in m.slices]
        Bm, Cm = m.Tinv @ Bk, Ck @ m.T
        forced = [i for i, lam in enumerate(m.eigenvalues) if on_or_right_of_axis([lam])[0]]
        ranked = sorted((i for i in range(len(sizes)) if i not in forced),
                        key=lambda i: -_dominance(m.A, Bm, Cm, m.slices[i], m.eigenvalues[i]))
        kept = sum(sizes[i] for i in forced)
        if order < kept:
            raise StudyError(f"order = {order}: the controller has {kept} states in unstable or imaginary-axis "
                             f"poles, which are kept exactly; choose order >= {kept}")
        chosen, used, next_size = _pick_blocks(sizes, ranked, order, forced, prefix=False)
        if used != order:
            options = f"{used}" + (f" or {used + next_size}" if next_size else "")
            raise StudyError(f"order = {order}: not reachable without splitting a complex pair; try {options}")
        idx = np.concatenate([np.arange(m.slices[i].start, m.slices[i].stop) for i in chosen]).astype(int) \
            if chosen else np.zeros(0, dtype=int)
        Ar, Br, Cr = m.A[np.ix_(idx, idx)], Bm[idx], Cm[:, idx]
        rest = np.setdiff1d(np.arange(full), idx)   # K - K_r: the dropped (stable) modes
        error = _norm_of(m.A[np.ix_(rest, rest)], Bm[rest], Cm[:, rest])
    else:
        def keep(x, y):
            lam = complex(x, y)
            return bool(on_or_right_of_axis([lam])[0] or _damping_ratio(lam) < threshold)

        (A1, B1, C1), (A2, B2, C2) = _split(Ak, Bk, Ck, keep)
        kept = A1.shape[0]
        if order < kept:
            raise StudyError(f"order = {order}: the controller has {kept} states in poles kept exactly (unstable, "
                             f"imaginary-axis, damping ratio < {threshold:g}); choose order >= {kept}")
        A1, B1, C1 = _condition(A1, B1, C1)
        A2, B2, C2 = _condition(A2, B2, C2)
        if method == "balanced":
            Ar2, Br2, Cr2, hsv = _balanced_truncation(A2, B2, C2, order - kept)
            bound = 2.0 * float(np.sum(hsv[Ar2.shape[0]:]))
        else:
            Wi, Wo = _weights(P, K, sign, weighting)
            if order - kept >= A2.shape[0]:
                Ar2, Br2, Cr2 = A2, B2, C2
                hsv = _weighted_truncation(A2, B2, C2, 0, Wi, Wo)[3] if A2.shape[0] else np.zeros(0)
            else:
                Ar2, Br2, Cr2, hsv = _weighted_truncation(A2, B2, C2, order - kept, Wi, Wo)
        Ar = block_diagonal(A1, Ar2)
        Br, Cr = np.vstack([B1, Br2]), np.hstack([C1, Cr2])
        # K - K_r = K_2 - K_r2: the stable part and its truncation
        error = _norm_of(block_diagonal(A2, Ar2), np.vstack([B2, Br2]), np.hstack([C2, -Cr2]))
    Kr = statespace(Ar, Br, Cr, Dk, like=K)

    poles, stable, norm, peak = _loop_numbers(P, Kr, sign)
    margin_full, source = _stability_margin(P, K, sign, norm_full, margin)
    b, _ = _stability_margin(P, Kr, sign, norm, margin) if stable else (0.0, source)
    return ControllerReduction(
        K=Kr, method=method, sign=sign, order=Ar.shape[0], full_order=full, kept_exactly=kept,
        hankel_singular_values=hsv, error_bound=bound, error=error, stable=stable, closed_loop_poles=poles,
        loop_norm_full=norm_full, loop_norm=norm, performance_loss=norm / norm_full - 1.0,
        sensitivity_peak_full=peak_full, sensitivity_peak=peak, sensitivity_loss=peak / peak_full - 1.0,
        margin_full=margin_full, margin=b, margin_change=b - margin_full, margin_source=source)
