"""LQG and H2 synthesis.

*LQG* for ``x' = A x + B u + G w``, ``y = C x + D u + v`` with white ``w``, ``v``
of intensities ``W``, ``V`` minimises ``E[x^T Q x + u^T R u]``: the regulator
``u = -F x_hat``, ``F = R^-1 B^T X`` (:func:`control.lqr`), and the Kalman
filter ``x_hat' = A x_hat + B u + L (y - C x_hat - D u)``, ``L = Pi C^T V^-1``
(:func:`control.lqe`; ``X`` and ``Pi`` the two Riccati solutions), give

    K = [ A - B F - L C + L D F | L ]
        [ F                     | 0 ].

*H2*: the same problem on a generalised plant. With ``z = [Q^1/2 x; R^1/2 u]``
and ``w = [W^1/2 w_1; V^1/2 w_2]`` (:func:`lqg_generalized_plant`) the
H2-optimal controller (SB10HD) *is* the LQG controller and
``||F_l(P, K)||_2^2`` is the LQG cost. Controllers are for ``u = -K y``.
"""

from __future__ import annotations

import numpy as np

from ..bounds import brief
from ..errors import NumericalError, StudyError
from ..lti.loops import lft_matrices
from ..lti.riccati import psd_sqrt, refined_riccati
from ..lti.scaling import modal_balanced
from ..lti.stability import is_stable, pbh_test
from ..lti.statespace import format_eigenvalue, matrices, statespace
from .standard import check_standard, partition, weight_matrix

__all__ = ["lqg", "lqg_gains", "lqg_generalized_plant", "h2"]


def _noise_input(value, n):
    """``G`` as an ``n x q`` finite matrix (a vector of ``n`` entries is one column), else a StudyError."""
    try:
        G = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StudyError(f"noise_input = {brief(value)}: expected a matrix of numbers, {n} x q") from None
    G = G[:, None] if G.shape == (n,) else G
    if G.ndim != 2 or G.shape[0] != n or G.shape[1] == 0:
        raise StudyError(f"noise_input: shape {G.shape}; expected ({n}, q), one row per state of P and one column "
                         "per noise input (q >= 1)")
    if not np.all(np.isfinite(G)):
        raise StudyError("noise_input: entries must be finite")
    return G


def _problem(P, state_weight, control_weight, process_noise, sensor_noise, noise_input):
    """The plant's ``(A, B, C, D, G)`` and the checked weights ``(Q, R, W, V)`` of an LQG problem."""
    A, B, C, D = matrices(P, "P")
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    G = B.copy() if noise_input is None else _noise_input(noise_input, n)
    if np.ndim(state_weight) == 0:
        weight_matrix(state_weight, 1, "state_weight", positive=False)
        Q = float(state_weight) * (C.T @ C)
    else:
        Q = weight_matrix(state_weight, n, "state_weight", positive=False)
    R = weight_matrix(control_weight, m, "control_weight", positive=True)
    W = weight_matrix(process_noise, G.shape[1], "process_noise", positive=False)
    V = weight_matrix(sensor_noise, p, "sensor_noise", positive=True)
    return (A, B, C, D, G), (Q, R, W, V)


def lqg(P, state_weight, control_weight=1.0, process_noise=1.0, sensor_noise=1.0, noise_input=None):
    """LQG controller (LQR regulator and Kalman filter), for ``u = -K y``.

    Parameters
    ----------
    P : control.StateSpace
        Plant ``x' = A x + B u + G w``, ``y = C x + D u + v``.
    state_weight : float or ndarray
        ``Q``: an ``n x n`` positive semidefinite matrix, or a number ``q`` for
        ``Q = q C^T C`` (weighting the measured outputs).
    control_weight : float or ndarray
        ``R``, positive definite (a number is ``R = r I``).
    process_noise : float or ndarray
        ``W``, the intensity of ``w`` (positive semidefinite; a number is ``w I``).
    sensor_noise : float or ndarray
        ``V``, the intensity of ``v`` (positive definite; a number is ``v I``).
    noise_input : ndarray, optional
        ``G`` (``n x q``); by default ``B`` (noise at the actuator inputs).

    Returns
    -------
    control.StateSpace
        ``K = (A - B F - L C + L D F, L, F, 0)`` with ``F = R^-1 B^T X`` and
        ``L = Pi C^T V^-1`` (``X``, ``Pi`` the regulator and filter Riccati solutions).

    Raises
    ------
    NumericalError
        If a mode on or right of the imaginary axis is uncontrollable from ``u``
        or unobservable from ``y``, an imaginary-axis mode is unobservable from
        ``Q`` or unexcited by ``G W``, or a Riccati equation is not solved
        accurately.
    """
    At, Bt, Ct, D, _, F, L = _lqg_modal(P, state_weight, control_weight, process_noise, sensor_noise, noise_input)
    Ak = At - Bt @ F - L @ Ct + L @ D @ F
    return statespace(Ak, L, F, np.zeros((F.shape[0], L.shape[1])))


def lqg_gains(P, state_weight, control_weight=1.0, process_noise=1.0, sensor_noise=1.0, noise_input=None):
    """The regulator and Kalman gains of :func:`lqg` in the coordinates of ``P`` as given.

    Parameters are those of :func:`lqg`.

    Returns
    -------
    F, L : ndarray
        ``u = -F x_hat`` (``m x n`` [command per state unit]) and the filter
        gain (``n x p``): ``lqg(P, ...)`` is similar to ``(A - B F - L C + L D F,
        L, F, 0)`` with ``P = (A, B, C, D)``.
    """
    _, _, _, _, T, F, L = _lqg_modal(P, state_weight, control_weight, process_noise, sensor_noise, noise_input)
    return np.linalg.solve(T.T, F.T).T, T @ L


def _solved(equation, weights, Q, R, solve):
    """The stabilising solution ``solve()`` of the ``equation``'s Riccati equation, or a NumericalError saying
    which one failed and how far apart its ``weights`` ``Q`` and ``R`` are (the ratio of their norms)."""
    try:
        return solve()
    except Exception as exc:  # slycot and scipy raise their own error types
        ratio = np.linalg.norm(Q, 2) / max(np.linalg.norm(R, 2), np.finfo(float).tiny)
        reason = " ".join(str(exc).split()).rstrip(";.")
        raise NumericalError(f"LQG: the {equation} Riccati equation failed ({reason}); its {weights} are "
                             f"{ratio:.3g} apart (the ratio of their norms, in the plant's balanced modal "
                             "coordinates): bring them closer") from None


def _lqg_modal(P, state_weight, control_weight, process_noise, sensor_noise, noise_input):
    """``(At, Bt, Ct, D, T, F, L)``: the gains of :func:`lqg` in the balanced modal coordinates ``x = T x_t``."""
    import control as ct

    (A, B, C, D, G), (Q, R, W, V) = _problem(P, state_weight, control_weight, process_noise, sensor_noise,
                                             noise_input)
    n, m = A.shape[0], B.shape[1]
    At, BG, Ct, T = modal_balanced(A, np.hstack([B, G]), C)
    Bt, Gt = BG[:, :m], BG[:, m:]
    Qt = T.T @ Q @ T
    Qt = 0.5 * (Qt + Qt.T)
    Qh, Wh = psd_sqrt(Qt), psd_sqrt(W)
    pbh_test(At, Bt, columns=True, region="closed right half plane",
         failure="the plant is not stabilisable: {mode} is uncontrollable from the actuators ({test})")
    pbh_test(At, Ct, columns=False, region="closed right half plane",
         failure="the plant is not detectable: {mode} is unobservable from the sensors ({test})")
    pbh_test(At, Qh, columns=False, region="imaginary axis",
         failure="LQG: {mode} lies on the imaginary axis and is not seen by the state weight ({test})")
    pbh_test(At, Gt @ Wh, columns=True, region="imaginary axis",
         failure="LQG: {mode} lies on the imaginary axis and is not excited by the process noise ({test})")
    # python-control tests symmetry to an absolute eps: pass G W G^T (symmetrised) with G = I
    process = Gt @ W @ Gt.T
    process = 0.5 * (process + process.T)
    X = _solved("regulator", "state and control weights", Qt, R, lambda: ct.lqr(At, Bt, Qt, R)[1])
    Pi = _solved("Kalman filter", "process and sensor noises", process, V,
                 lambda: ct.lqe(At, np.eye(n), Ct, process, V)[1])
    X = refined_riccati(At, Bt @ np.linalg.solve(R, Bt.T), Qt, np.asarray(X, dtype=float), "LQR")
    Pi = refined_riccati(At.T, Ct.T @ np.linalg.solve(V, Ct), Gt @ W @ Gt.T, np.asarray(Pi, dtype=float), "Kalman filter")
    F = np.linalg.solve(R, Bt.T @ X)
    L = Pi @ Ct.T @ np.linalg.inv(V)
    return At, Bt, Ct, D, T, F, L


def lqg_generalized_plant(P, state_weight, control_weight=1.0, process_noise=1.0, sensor_noise=1.0,
                          noise_input=None):
    """The generalised plant whose H2 problem is the LQG problem of :func:`lqg`.

    ``z = [Q^1/2 x; R^1/2 u]``, ``w = [w_1; w_2]`` entering as ``G W^1/2 w_1``
    and ``y = C x + D u + V^1/2 w_2``; the parameters are those of :func:`lqg`.
    Then ``||F_l(P, K)||_2^2 = E[x^T Q x + u^T R u]`` for unit white ``w``.

    Returns
    -------
    GeneralizedPlant
    """
    from ..plant import GeneralizedPlant

    (A, B, C, D, G), weights = _problem(P, state_weight, control_weight, process_noise, sensor_noise, noise_input)
    n, m, p, q = A.shape[0], B.shape[1], C.shape[0], G.shape[1]
    Qh, Rh, Wh, Vh = (psd_sqrt(w) for w in weights)
    Bg = np.hstack([G @ Wh, np.zeros((n, p)), B])
    Cg = np.vstack([Qh, np.zeros((m, n)), C])
    Dg = np.zeros((n + m + p, q + p + m))
    Dg[n:n + m, q + p:] = Rh
    Dg[n + m:, q:q + p] = Vh
    Dg[n + m:, q + p:] = D
    return GeneralizedPlant(statespace(A, Bg, Cg, Dg), q + p, m, n + m, p)


def h2(GP):
    """H2-optimal controller of a generalised plant (SLICOT SB10HD via ``control.h2syn``), for ``u = -K y``.

    Parameters
    ----------
    GP : GeneralizedPlant
        With ``D11 = 0`` and ``D22 = 0``, ``D12`` of full column rank and ``D21``
        of full row rank.

    Returns
    -------
    control.StateSpace
        The controller; its closed loop is checked to be stable.

    Raises
    ------
    NumericalError
        If the plant is not stabilisable or detectable, SB10HD fails, or the
        controller does not stabilise the loop.
    """
    import control as ct

    A, B, C, D, nw, nu, nz, ny = partition(GP)
    if np.any(D[:nz, :nw]) or np.any(D[nz:, nw:]):
        raise StudyError("h2: the generalised plant needs D11 = 0 and D22 = 0")
    At, Bt, Ct, _ = modal_balanced(A, B, C)
    check_standard(At, Bt, Ct, D, nw, nu, nz, ny, "h2")
    try:
        Kpos = ct.h2syn(statespace(At, Bt, Ct, D), ny, nu)
    except Exception as exc:  # slycot's error types
        raise NumericalError(f"H2 synthesis (SLICOT SB10HD) failed: {str(exc).strip()}") from None
    Ak, Bk, Ck, Dk = matrices(Kpos)
    K = statespace(Ak, Bk, -Ck, -Dk)
    poles = np.linalg.eigvals(lft_matrices(At, Bt, Ct, D, nw, nz, K, -1)[0])
    if not is_stable(poles):
        raise NumericalError(f"H2 synthesis: the controller does not stabilise the generalised plant (closed-loop "
                             f"pole at {format_eigenvalue(poles[np.argmax(poles.real)])})")
    return K
