r"""Controller synthesis: rate feedback, LQG, H2, H-infinity, and designs from study files.

Feedback sign
-------------
Every controller here is for **negative feedback**, ``u = -K y``: from the
sensor outputs ``y`` to the actuator commands ``u``. python-control's
``h2syn`` and ``hinfsyn`` (SLICOT SB10HD and SB10AD) return controllers for
``u = +K y``; they are negated before being returned.

Methods
-------
*Rate feedback* (MODEL.md section 4) pairs actuator ``k`` with sensor ``k`` and feeds
back the rolled-off velocity: for position sensors

    K(s) = g s w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2),

for velocity sensors ``K(s) = g w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)``. With
a collocated pair whose command pushes towards ``+w`` and whose output grows
with ``+w``, ``u = -K y`` is a viscous damper of ``g`` (times the transducer
gains) below ``w_r``; the roll-off keeps ``K`` proper and limits the
high-frequency noise gain that pure rate feedback amplifies.

*LQG* for ``x' = A x + B u + G w``, ``y = C x + D u + v`` with
white ``w``, ``v`` of intensities ``W``, ``V`` minimises
``E[x^T Q x + u^T R u]``: the regulator ``u = -F x_hat``,
``F = R^-1 B^T X`` (:func:`control.lqr`), and the Kalman filter
``x_hat' = A x_hat + B u + L (y - C x_hat - D u)``, ``L = Pi C^T V^-1``
(:func:`control.lqe`; ``X`` and ``Pi`` the two Riccati solutions), give

    K = [ A - B F - L C + L D F | L ]
        [ F                     | 0 ].

*H2*: the same problem on a generalised plant. With
``z = [Q^1/2 x; R^1/2 u]`` and ``w = [W^1/2 w_1; V^1/2 w_2]``
(:func:`lqg_generalized_plant`) the H2-optimal controller (SB10HD) *is* the
LQG controller and ``||F_l(P, K)||_2^2`` is the LQG cost.

*H-infinity*: SLICOT SB10AD on the generalised plant. As MODEL.md section 6
warns, SB10AD can report a ``gamma`` below what its own controller achieves,
and near-optimal controllers can destabilise lightly damped plants. So every
candidate controller is checked independently: the lower LFT is formed here,
its poles are computed, and its H-infinity norm comes from
:func:`sawblade.robust.hinf_norm`. A ``gamma`` counts as *verified* when the
central controller SB10AD builds for it (``job = 4``, no optimisation)
stabilises the loop and achieves at most ``gamma``. ``gamma_min`` is the
smallest verified ``gamma``, found by bisection between SLICOT's own estimate
(``gamma_reported``) and the first verified value above it, and the design
uses ``gamma = factor * gamma_min`` (backed off in steps of 10 % until verified).

Numerics
--------
Blade plants have states of order 1e-4 m and lightly damped modes from 1e2 to
1e4 rad/s. Before any Riccati solver, the realisation is put in real modal
form (when its eigenvector matrix is well conditioned) and balanced by a
diagonal similarity (SLICOT TB01ID); the controller's input-output map does
not depend on the plant's state coordinates. Before solving, the modes on or
right of the imaginary axis are PBH-tested for controllability from the
actuators and observability from the sensors; a failure is a
:class:`~sawblade.errors.NumericalError` naming the mode. Riccati solutions
are accepted only with a small relative residual (after Newton refinement).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .riccati import refine_riccati
from ..errors import NumericalError, SawbladeWarning, StudyError

__all__ = [
    "Design", "HinfResult", "rate_feedback", "lqg", "lqg_generalized_plant", "h2", "hinf", "lower_lft",
    "closed_loop_poles", "h2_norm", "nodal_warnings", "controller_settings", "design", "analyse", "CONTROLLER_KEYS",
]

#: Keys of ``[controller]`` for each ``kind`` (besides ``kind``, ``modes`` and ``sample_rate``).
CONTROLLER_KEYS = {
    "rate": ("gain", "rolloff", "damping_ratio"),
    "lqg": ("state_weight", "control_weight", "process_noise", "sensor_noise"),
    "h2": ("state_weight", "control_weight", "process_noise", "sensor_noise"),
    "hinf": ("state_weight", "control_weight", "process_noise", "sensor_noise", "factor", "gamma"),
    "hinf_loopshaping": ("W1", "W2", "factor"),
}
_COMMON_KEYS = ("kind", "name", "modes", "sample_rate")
_UNITS = {"gain": "1", "rolloff": "rad/s", "damping_ratio": "1", "state_weight": "1/m**2", "control_weight": "1",
          "process_noise": "N**2*s", "sensor_noise": "1", "factor": "1", "gamma": "1", "sample_rate": "Hz"}
_DEFAULTS = {"damping_ratio": 0.7, "state_weight": 1e8, "control_weight": 1.0, "process_noise": 1.0,
             "factor": 1.1}

#: Relative residual above which a Riccati solution is rejected.
#: Largest condition number of the eigenvector matrix for which the real modal form is used.
MODAL_CONDITION_LIMIT = 1e7
#: ``|phi(x)| / max |phi|`` below which a transducer sits on a node of a mode.
NODE_TOLERANCE = 1e-3
#: Stationary modes checked for nodes when ``modes`` is not given.
BAND_MODES = 8


# ----------------------------------------------------------------------------------------------
# State-space helpers


def _matrices(sys, name="system"):
    import control as ct

    if isinstance(sys, ct.TransferFunction):
        sys = ct.ss(sys)
    if not isinstance(sys, ct.StateSpace):
        raise StudyError(f"{name} must be a python-control StateSpace or TransferFunction; got {type(sys).__name__}")
    n, m, p = sys.nstates, sys.ninputs, sys.noutputs
    return (np.asarray(sys.A, dtype=float).reshape(n, n), np.asarray(sys.B, dtype=float).reshape(n, m),
            np.asarray(sys.C, dtype=float).reshape(p, n), np.asarray(sys.D, dtype=float).reshape(p, m))


def _ss(A, B, C, D, **names):
    import control as ct

    return ct.ss(A, B, C, D, **names)


def _fmt(lam):
    lam = complex(lam)
    return f"{lam.real:.4g}{lam.imag:+.4g}j" if lam.imag else f"{lam.real:.4g}"


def _describe(lam):
    """A mode in words: eigenvalue, frequency and growth rate."""
    lam = complex(lam)
    return (f"the mode at s = {_fmt(lam)} ({abs(lam.imag) / (2 * math.pi):.4g} Hz, growth rate "
            f"{lam.real:.3g} 1/s)")


def _real_modal_transform(A):
    """``T`` with ``T^-1 A T`` block diagonal (real 2x2 blocks), or None if badly conditioned."""
    n = A.shape[0]
    try:
        lam, V = scipy.linalg.eig(A)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(lam)):
        return None
    columns = []
    for k in np.argsort(np.abs(lam), kind="stable"):
        if lam[k].imag > 0:
            columns += [V[:, k].real, V[:, k].imag]
        elif lam[k].imag == 0:
            columns.append(V[:, k].real)
    if len(columns) != n:
        return None
    T = np.column_stack(columns)
    T = T / np.linalg.norm(T, axis=0)
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > MODAL_CONDITION_LIMIT:
        return None
    return T


def _conditioned(A, B, C):
    """An equivalent, better scaled realisation and its transform ``x = T x_new``.

    Real modal form when the eigenvectors are well conditioned, then SLICOT
    TB01ID's diagonal balancing of ``[A B; C 0]``.
    """
    n = A.shape[0]
    if n == 0:
        return A, B, C, np.eye(0)
    T = _real_modal_transform(A)
    if T is None:
        T = np.eye(n)
    else:
        A, B, C = np.linalg.solve(T, A @ T), np.linalg.solve(T, B), C @ T
    try:
        from slycot import tb01id

        _, A, B, C, scale = tb01id(n, B.shape[1], C.shape[0], 0.0, A.copy(order="F"), B.copy(order="F"),
                                   C.copy(order="F"), job="A")
        T = T * np.asarray(scale)[None, :]
    except ImportError:  # pragma: no cover - slycot is a dependency
        pass
    return A, B, C, T


def _on_or_right_of_axis(lam, scale):
    return lam.real >= -1e-9 * np.abs(lam) - 1e-13 * scale


def _on_axis(lam, scale):
    return np.abs(lam.real) <= 1e-9 * np.abs(lam) + 1e-13 * scale


def _pbh(A, M, *, columns, region, failure):
    """PBH test of the modes of ``A`` in ``region`` against an input (or output) matrix ``M``.

    ``columns=True`` tests controllability from ``M`` (``w^H M != 0`` for every
    left eigenvector ``w``), else observability (``M v != 0`` for every right
    eigenvector ``v``). A repeated eigenvalue is tested on its whole
    eigenspace: the smallest singular value of ``W^H M`` (``M V``), with ``W``
    (``V``) an orthonormal basis of the eigenvectors, relative to ``||M||``,
    must exceed 1e-10. Raises NumericalError with ``failure`` formatted with
    the mode's description.
    """
    n = A.shape[0]
    if n == 0:
        return
    scale = max(np.linalg.norm(A, 1), np.finfo(float).tiny)
    size = max(np.linalg.norm(M, 2), np.finfo(float).tiny)
    lam, left, right = scipy.linalg.eig(A, left=True, right=True)
    pick = _on_or_right_of_axis(lam, scale) if region == "closed right half plane" else _on_axis(lam, scale)
    for i in np.flatnonzero(pick):
        if lam[i].imag < 0:
            continue
        cluster = np.abs(lam - lam[i]) <= 1e-8 * max(abs(lam[i]), 1e-8 * scale)
        basis = scipy.linalg.orth(left[:, cluster] if columns else right[:, cluster])
        X = basis.conj().T @ M if columns else M @ basis
        values = np.linalg.svd(X, compute_uv=False)
        smallest = values[-1] if values.size == basis.shape[1] else 0.0
        if smallest <= 1e-10 * size:
            raise NumericalError(failure.format(mode=_describe(lam[i]), test=f"PBH test on its eigenvector: "
                                                f"{smallest / size:.2g} of the matrix norm"))


def _refined(A, G, Q, X, name):
    """A refined and checked Riccati solution (:func:`~sawblade.control.riccati.refine_riccati`)."""
    X, reason = refine_riccati(A, G, Q, np.asarray(X, dtype=float))
    if reason is not None:
        raise NumericalError(f"the {name} Riccati equation has no accurate stabilising solution: {reason}")
    return X


def _weight(value, size, name, positive):
    """A scalar, vector (diagonal) or matrix weight as a symmetric ``size x size`` matrix."""
    M = np.asarray(value, dtype=float)
    if M.ndim == 0:
        M = float(M) * np.eye(size)
    elif M.ndim == 1:
        if M.size != size:
            raise StudyError(f"{name}: expected {size} diagonal entries, got {M.size}")
        M = np.diag(M)
    if M.shape != (size, size):
        raise StudyError(f"{name}: expected a {size} x {size} matrix, got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise StudyError(f"{name}: entries must be finite")
    if not np.allclose(M, M.T, rtol=1e-10, atol=1e-300):
        raise StudyError(f"{name}: must be symmetric")
    M = 0.5 * (M + M.T)
    ev = np.linalg.eigvalsh(M) if size else np.zeros(0)
    top = max(float(np.max(np.abs(ev))) if ev.size else 0.0, np.finfo(float).tiny)
    if positive and ev.size and ev[0] <= 1e-12 * top:
        raise StudyError(f"{name}: must be positive definite (smallest eigenvalue {ev[0]:.3g})")
    if not positive and ev.size and ev[0] < -1e-12 * top:
        raise StudyError(f"{name}: must be positive semidefinite (smallest eigenvalue {ev[0]:.3g})")
    return M


def _sqrt_psd(M):
    w, U = np.linalg.eigh(0.5 * (M + M.T))
    return (U * np.sqrt(np.clip(w, 0.0, None))) @ U.T


# ----------------------------------------------------------------------------------------------
# Closed loops


def _loop(A, B, C, D, nw, nz, K, sign):
    """Matrices of the lower LFT of ``(A, B, C, D)`` (inputs ``[w; u]``, outputs ``[z; y]``) with ``u = sign K y``."""
    Ak, Bk, Ck, Dk = _matrices(K, "K")
    nu, ny = B.shape[1] - nw, C.shape[0] - nz
    if Dk.shape != (nu, ny):
        raise StudyError(f"the controller has {Dk.shape[1]} inputs and {Dk.shape[0]} outputs; the plant has "
                         f"{ny} measurements and {nu} controls (K maps the sensor outputs to the actuator commands)")
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz], C[nz:]
    D11, D12, D21, D22 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw], D[nz:, nw:]
    Ck, Dk = sign * Ck, sign * Dk
    E = np.eye(nu) - Dk @ D22
    if np.linalg.cond(E) > 1e12:
        raise NumericalError("the loop is ill posed: I - D_K D_22 is singular")
    nk = Ak.shape[0]
    # u = Ux [x; xk] + Uw w,  y = Yx [x; xk] + Yw w
    Ux = np.linalg.solve(E, np.hstack([Dk @ C2, Ck]))
    Uw = np.linalg.solve(E, Dk @ D21)
    Yx = np.hstack([C2, np.zeros((ny, nk))]) + D22 @ Ux
    Yw = D21 + D22 @ Uw
    Acl = scipy.linalg.block_diag(A, Ak) + np.vstack([B2 @ Ux, Bk @ Yx])
    Bcl = np.vstack([B1 + B2 @ Uw, Bk @ Yw])
    Ccl = np.hstack([C1, np.zeros((nz, nk))]) + D12 @ Ux
    Dcl = D11 + D12 @ Uw
    return Acl, Bcl, Ccl, Dcl


def lower_lft(GP, K, sign=-1):
    """The closed loop ``w -> z`` of a generalised plant with a controller.

    Parameters
    ----------
    GP : GeneralizedPlant
        Inputs ``[w; u]``, outputs ``[z; y]``.
    K : control.StateSpace or control.TransferFunction
        Controller from ``y`` to ``u``.
    sign : {-1, +1}
        ``-1``: ``u = -K y`` (the convention of :mod:`sawblade.control`).

    Returns
    -------
    control.StateSpace
        ``F_l(P, sign K)``, with the states of the plant followed by those of ``K``.
    """
    A, B, C, D = _matrices(GP.system, "the generalised plant")
    return _ss(*_loop(A, B, C, D, GP.exogenous, GP.performance, K, sign))


def closed_loop_poles(P, K, sign=-1):
    """Poles of the feedback loop of a plant and a controller (states of both).

    Parameters
    ----------
    P : control.StateSpace
        Plant from actuator commands to sensor outputs.
    K : control.StateSpace
        Controller from sensor outputs to actuator commands.
    sign : {-1, +1}
        ``-1``: ``u = -K y``.

    Returns
    -------
    ndarray of complex
        Sorted by increasing magnitude.
    """
    A, B, C, D = _matrices(P, "P")
    Acl = _loop(A, B, C, D, 0, 0, K, sign)[0]
    poles = np.linalg.eigvals(Acl) if Acl.size else np.zeros(0, dtype=complex)
    return poles[np.argsort(np.abs(poles), kind="stable")]


def _stability_slack(poles):
    """How far each pole lies left of the imaginary-axis band ``|Re| <= 1e-9 |lam|`` (positive: stable side)."""
    poles = np.asarray(poles, dtype=complex)
    return -(poles.real + 1e-9 * np.abs(poles) + 1e-13)


def _stable(poles):
    """All poles left of the imaginary-axis band ``|Re| <= 1e-9 |lam|`` (damping ratios below 1e-9 count as zero)."""
    return bool(np.all(_stability_slack(poles) > 0))


def h2_norm(sys):
    """H2 norm of a continuous-time system.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction

    Returns
    -------
    float
        ``sqrt(trace(C W_c C^T))`` with ``A W_c + W_c A^T + B B^T = 0``; ``inf``
        for an unstable system or a non-zero feedthrough ``D``.

    Notes
    -----
    The Lyapunov equation is solved on a balanced (TB01ID) realisation; the
    observability-gramian route ``sqrt(trace(B^T W_o B))`` is computed too; if
    the two differ by more than 1e-6 (relative), a :class:`SawbladeWarning` says
    so and the larger is returned.
    """
    A, B, C, D = _matrices(sys)
    if A.shape[0] == 0:
        return 0.0 if not np.any(D) else math.inf
    if np.any(D != 0.0):
        return math.inf
    poles = np.linalg.eigvals(A)
    if not _stable(poles):
        return math.inf
    A, B, C, _ = _conditioned(A, B, C)
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    first = float(np.trace(C @ Wc @ C.T))
    second = float(np.trace(B.T @ Wo @ B))
    if abs(first - second) > 1e-6 * max(abs(first), abs(second), np.finfo(float).tiny):
        warnings.warn(f"H2 norm: the controllability and observability gramians disagree "
                      f"({math.sqrt(max(first, 0)):.6g} vs {math.sqrt(max(second, 0)):.6g}); the larger is returned",
                      SawbladeWarning, stacklevel=2)
        return math.sqrt(max(first, second, 0.0))
    return math.sqrt(max(0.5 * (first + second), 0.0))


# ----------------------------------------------------------------------------------------------
# Rate feedback


def rate_feedback(P, gain, rolloff=None, damping_ratio=0.7, measures="position"):
    """Decentralised rate (velocity) feedback with a second-order roll-off, for ``u = -K y``.

    Parameters
    ----------
    P : control.StateSpace
        Square plant: actuator ``k`` is paired with sensor ``k``.
    gain : float or sequence of float
        ``g``, per channel [command / (sensor unit / s)] for position sensors,
        [command / sensor unit] for velocity sensors. Positive ``g`` damps a
        collocated pair whose command and output have the same sign.
    rolloff : float, optional
        ``w_r`` of the low-pass [rad/s]. Default: ten times the lowest natural
        frequency among the plant's oscillatory poles.
    damping_ratio : float
        ``zeta_r`` of the low-pass [-].
    measures : {"position", "velocity"} or sequence of them
        What each sensor measures (position: the controller differentiates).

    Returns
    -------
    control.StateSpace
        ``K = diag(g_k F_k(s))`` with ``F_k = s w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)``
        (position) or ``w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)`` (velocity).
    """
    A, B, C, D = _matrices(P, "P")
    m, p = B.shape[1], C.shape[0]
    if m != p or m == 0:
        raise StudyError(f"rate feedback pairs actuator k with sensor k: it needs as many sensors as actuators "
                         f"(the plant has {m} inputs and {p} outputs)")
    gains = np.broadcast_to(np.asarray(gain, dtype=float), (m,))
    if not np.all(np.isfinite(gains)):
        raise StudyError(f"gain = {gain!r}: must be finite")
    kinds = [measures] * m if isinstance(measures, str) else list(measures)
    if len(kinds) != m or any(k not in ("position", "velocity") for k in kinds):
        raise StudyError(f"measures = {measures!r}: expected 'position' or 'velocity' for each of {m} sensors")
    if rolloff is None:
        poles = np.linalg.eigvals(A) if A.size else np.zeros(0)
        oscillatory = np.abs(poles[np.abs(poles.imag) > 1e-9 * np.maximum(np.abs(poles), 1.0)])
        if not oscillatory.size:
            raise StudyError("rolloff: the plant has no oscillatory poles to take a default from; give rolloff")
        rolloff = 10.0 * float(np.min(oscillatory))
    wr, zr = float(rolloff), float(damping_ratio)
    if not (math.isfinite(wr) and wr > 0):
        raise StudyError(f"rolloff = {rolloff!r}: must be a positive frequency [rad/s]")
    if not (math.isfinite(zr) and zr > 0):
        raise StudyError(f"damping_ratio = {damping_ratio!r}: must be positive")
    Ak = np.zeros((2 * m, 2 * m))
    Bk = np.zeros((2 * m, m))
    Ck = np.zeros((m, 2 * m))
    for k in range(m):
        # z1 = F(s) y (the low-passed measurement), z2 = s z1 / w_r: entries of order w_r
        i = 2 * k
        Ak[i:i + 2, i:i + 2] = [[0.0, wr], [-wr, -2.0 * zr * wr]]
        Bk[i + 1, k] = wr
        if kinds[k] == "position":
            Ck[k, i + 1] = gains[k] * wr      # g s z1
        else:
            Ck[k, i] = gains[k]               # g z1
    return _ss(Ak, Bk, Ck, np.zeros((m, m)))


# ----------------------------------------------------------------------------------------------
# LQG and H2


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
    import control as ct

    A, B, C, D = _matrices(P, "P")
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    G = B.copy() if noise_input is None else np.asarray(noise_input, dtype=float).reshape(n, -1)
    q = G.shape[1]
    if np.ndim(state_weight) == 0:
        Q = float(state_weight) * (C.T @ C)
        _weight(state_weight, 1, "state_weight", positive=False)
    else:
        Q = _weight(state_weight, n, "state_weight", positive=False)
    R = _weight(control_weight, m, "control_weight", positive=True)
    W = _weight(process_noise, q, "process_noise", positive=False)
    V = _weight(sensor_noise, p, "sensor_noise", positive=True)

    At, BG, Ct, T = _conditioned(A, np.hstack([B, G]), C)
    Bt, Gt = BG[:, :m], BG[:, m:]
    Qt = T.T @ Q @ T
    Qt = 0.5 * (Qt + Qt.T)
    Qh, Wh = _sqrt_psd(Qt), _sqrt_psd(W)
    _pbh(At, Bt, columns=True, region="closed right half plane",
         failure="the plant is not stabilisable: {mode} is uncontrollable from the actuators ({test})")
    _pbh(At, Ct, columns=False, region="closed right half plane",
         failure="the plant is not detectable: {mode} is unobservable from the sensors ({test})")
    _pbh(At, Qh, columns=False, region="imaginary axis",
         failure="LQG: {mode} lies on the imaginary axis and is not seen by the state weight ({test})")
    _pbh(At, Gt @ Wh, columns=True, region="imaginary axis",
         failure="LQG: {mode} lies on the imaginary axis and is not excited by the process noise ({test})")
    try:
        F, X, _ = ct.lqr(At, Bt, Qt, R)
        # python-control tests symmetry to an absolute eps: pass G W G^T (symmetrised) with G = I
        process = Gt @ W @ Gt.T
        L, Pi, _ = ct.lqe(At, np.eye(n), Ct, 0.5 * (process + process.T), V)
    except Exception as exc:  # slycot and scipy raise their own error types
        raise NumericalError(f"LQG: a Riccati solver failed: {exc}") from None
    X = _refined(At, Bt @ np.linalg.solve(R, Bt.T), Qt, np.asarray(X, dtype=float), "LQR")
    Pi = _refined(At.T, Ct.T @ np.linalg.solve(V, Ct), Gt @ W @ Gt.T, np.asarray(Pi, dtype=float), "Kalman filter")
    F = np.linalg.solve(R, Bt.T @ X)
    L = Pi @ Ct.T @ np.linalg.inv(V)
    Ak = At - Bt @ F - L @ Ct + L @ D @ F
    return _ss(Ak, L, F, np.zeros((m, p)))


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

    A, B, C, D = _matrices(P, "P")
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    G = B.copy() if noise_input is None else np.asarray(noise_input, dtype=float).reshape(n, -1)
    q = G.shape[1]
    if np.ndim(state_weight) == 0:
        Q = float(state_weight) * (C.T @ C)
    else:
        Q = _weight(state_weight, n, "state_weight", positive=False)
    Qh = _sqrt_psd(Q)
    Rh = _sqrt_psd(_weight(control_weight, m, "control_weight", positive=True))
    Wh = _sqrt_psd(_weight(process_noise, q, "process_noise", positive=False))
    Vh = _sqrt_psd(_weight(sensor_noise, p, "sensor_noise", positive=True))
    Bg = np.hstack([G @ Wh, np.zeros((n, p)), B])
    Cg = np.vstack([Qh, np.zeros((m, n)), C])
    Dg = np.zeros((n + m + p, q + p + m))
    Dg[n:n + m, q + p:] = Rh
    Dg[n + m:, q:q + p] = Vh
    Dg[n + m:, q + p:] = D
    return GeneralizedPlant(_ss(A, Bg, Cg, Dg), q + p, m, n + m, p)


def _partition(GP):
    A, B, C, D = _matrices(GP.system, "the generalised plant")
    nw, nu, nz, ny = GP.exogenous, GP.controls, GP.performance, GP.measurements
    if B.shape[1] != nw + nu or C.shape[0] != nz + ny:
        raise StudyError(f"the generalised plant has {B.shape[1]} inputs and {C.shape[0]} outputs, not "
                         f"{nw} + {nu} and {nz} + {ny}")
    return A, B, C, D, nw, nu, nz, ny


def _check_standard(A, B, C, D, nw, nu, nz, ny, what):
    """Rank conditions on D12, D21 and PBH on (A, B2), (C2, A)."""
    D12, D21 = D[:nz, nw:], D[nz:, :nw]
    if np.linalg.matrix_rank(D12) < nu:
        raise StudyError(f"{what}: D12 must have full column rank (every control command needs a weight in z: "
                         f"give a positive control_weight)")
    if np.linalg.matrix_rank(D21) < ny:
        raise StudyError(f"{what}: D21 must have full row rank (every measurement needs noise in w: give a "
                         f"positive sensor_noise)")
    _pbh(A, B[:, nw:], columns=True, region="closed right half plane",
         failure="the plant is not stabilisable: {mode} is uncontrollable from the actuators ({test})")
    _pbh(A, C[nz:], columns=False, region="closed right half plane",
         failure="the plant is not detectable: {mode} is unobservable from the sensors ({test})")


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

    A, B, C, D, nw, nu, nz, ny = _partition(GP)
    if np.any(D[:nz, :nw]) or np.any(D[nz:, nw:]):
        raise StudyError("h2: the generalised plant needs D11 = 0 and D22 = 0")
    At, Bt, Ct, _ = _conditioned(A, B, C)
    _check_standard(At, Bt, Ct, D, nw, nu, nz, ny, "h2")
    try:
        Kpos = ct.h2syn(_ss(At, Bt, Ct, D), ny, nu)
    except Exception as exc:  # slycot's error types
        raise NumericalError(f"H2 synthesis (SLICOT SB10HD) failed: {str(exc).strip()}") from None
    Ak, Bk, Ck, Dk = _matrices(Kpos)
    K = _ss(Ak, Bk, -Ck, -Dk)
    poles = np.linalg.eigvals(_loop(At, Bt, Ct, D, nw, nz, K, -1)[0])
    if not _stable(poles):
        raise NumericalError(f"H2 synthesis: the controller does not stabilise the generalised plant (closed-loop "
                             f"pole at {_fmt(poles[np.argmax(poles.real)])})")
    return K


# ----------------------------------------------------------------------------------------------
# H-infinity


@dataclass(frozen=True, eq=False)
class HinfResult:
    """An H-infinity design, checked independently of SLICOT.

    Attributes
    ----------
    K : control.StateSpace
        Controller for ``u = -K y``.
    gamma : float
        The bound the controller was built for (``factor * gamma_min``, or the
        ``gamma`` asked for, backed off until verified).
    gamma_min : float
        The smallest verified ``gamma`` (within ``tolerance``).
    gamma_reported : float
        SLICOT SB10AD's estimate of the optimum; it may lie below anything
        achievable.
    achieved : float
        ``||F_l(P, K)||_inf`` recomputed by :func:`sawblade.robust.hinf_norm`.
    omega : float
        Frequency of that peak [rad/s].
    closed_loop_poles : ndarray
    stable : bool
    attempts : tuple of (float, float or None)
        Every ``gamma`` tried and the norm its controller achieved (None: SB10AD
        found no controller, inf: unstable loop).
    """

    K: object
    gamma: float
    gamma_min: float
    gamma_reported: float
    achieved: float
    omega: float
    closed_loop_poles: np.ndarray
    stable: bool
    attempts: tuple = ()


def hinf(GP, factor=1.1, gamma=None, tolerance=0.02):
    """H-infinity controller of a generalised plant (SLICOT SB10AD), verified, for ``u = -K y``.

    Parameters
    ----------
    GP : GeneralizedPlant
        With ``D12`` of full column rank and ``D21`` of full row rank.
    factor : float
        ``gamma / gamma_min`` of the design, >= 1.
    gamma : float, optional
        A bound to design for instead of ``factor * gamma_min``; backed off
        (with a :class:`~sawblade.errors.SawbladeWarning`) if it cannot be verified.
    tolerance : float
        Relative accuracy of the bisection for ``gamma_min``.

    Returns
    -------
    HinfResult

    Notes
    -----
    A ``gamma`` is verified when SB10AD's central controller for it
    (``job = 4``) stabilises the loop (poles of the lower LFT formed here)
    and ``hinf_norm(F_l(P, K)) <= gamma (1 + 1e-6)``. Bisection (on a
    logarithmic scale) between SB10AD's optimum estimate and the first
    verified ``gamma`` above it (``1.5``-fold steps) gives ``gamma_min``.

    Raises
    ------
    NumericalError
        If the plant is not stabilisable or detectable, or no ``gamma`` up to
        ``1e6`` times SLICOT's estimate can be verified.
    """
    from slycot import sb10ad

    from ..robust import hinf_norm

    factor = float(factor)
    if not (math.isfinite(factor) and factor >= 1.0):
        raise StudyError(f"factor = {factor!r}: must be a number >= 1")
    A, B, C, D, nw, nu, nz, ny = _partition(GP)
    n = A.shape[0]
    At, Bt, Ct, _ = _conditioned(A, B, C)
    _check_standard(At, Bt, Ct, D, nw, nu, nz, ny, "hinf")
    args = (n, nw + nu, nz + ny, nu, ny)
    attempts = []

    def attempt(g):
        try:
            out = sb10ad(*args, float(g), At.copy(order="F"), Bt.copy(order="F"), Ct.copy(order="F"),
                         D.copy(order="F"), job=4)
        except Exception:  # SB10AD: no stabilising controller for this gamma
            attempts.append((float(g), None))
            return None
        K = _ss(out[1], out[2], -np.asarray(out[3]), -np.asarray(out[4]))
        Acl, Bcl, Ccl, Dcl = _loop(At, Bt, Ct, D, nw, nz, K, -1)
        poles = np.linalg.eigvals(Acl)
        if not _stable(poles):
            attempts.append((float(g), math.inf))
            return None
        norm, omega = hinf_norm(_ss(Acl, Bcl, Ccl, Dcl))
        attempts.append((float(g), float(norm)))
        if not norm <= g * (1.0 + 1e-6):
            return None
        return K, float(norm), float(omega), poles

    try:
        out = sb10ad(*args, 1e8, At.copy(order="F"), Bt.copy(order="F"), Ct.copy(order="F"), D.copy(order="F"),
                     job=1)
        reported = float(out[0])
    except Exception as exc:
        raise NumericalError(f"H-infinity synthesis (SLICOT SB10AD) found no controller: {str(exc).strip()}") from None

    def first_verified(start, step=1.5):
        g = start
        while g <= 1e6 * max(reported, 1e-12):
            found = attempt(g)
            if found is not None:
                return g, found
            g *= step
        tried = ", ".join(f"{a:.4g}" + ("" if b is None else f" -> {b:.4g}") for a, b in attempts[-6:])
        raise NumericalError(f"H-infinity synthesis: no gamma between {start:.4g} and {g / step:.4g} gives a "
                             f"controller that stabilises the loop and achieves its bound (SLICOT reported "
                             f"gamma = {reported:.4g}; tried {tried})")

    low = reported
    high, best = first_verified(max(reported, 1e-12) * (1.0 + 1e-3))
    for _ in range(40):
        if high / low <= 1.0 + tolerance:
            break
        middle = math.sqrt(low * high)
        found = attempt(middle)
        if found is None:
            low = middle
        else:
            high, best = middle, found
    gamma_min = high
    target = factor * gamma_min if gamma is None else float(gamma)
    if gamma is not None and not (math.isfinite(target) and target > 0):
        raise StudyError(f"gamma = {gamma!r}: must be a positive number")
    if math.isclose(target, gamma_min):
        chosen, result = gamma_min, best
    else:
        result = attempt(target)
        chosen = target
        if result is None:
            chosen, result = first_verified(target * 1.1, step=1.1)
            warnings.warn(f"H-infinity: gamma = {target:.6g} could not be verified (its controller does not "
                          f"stabilise the loop or exceeds the bound); backed off to {chosen:.6g}",
                          SawbladeWarning, stacklevel=2)
    gamma_min = min(gamma_min, chosen)
    K, achieved, omega, _ = result
    if reported < (1.0 - tolerance) * gamma_min:
        warnings.warn(f"H-infinity: SLICOT reported an optimal gamma of {reported:.6g}, but its controllers only "
                      f"verify from gamma = {gamma_min:.6g} (MODEL.md section 6); using the verified values",
                      SawbladeWarning, stacklevel=2)
    poles = np.linalg.eigvals(_loop(At, Bt, Ct, D, nw, nz, K, -1)[0])
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    return HinfResult(K=K, gamma=float(chosen), gamma_min=float(gamma_min), gamma_reported=reported,
                      achieved=achieved, omega=omega, closed_loop_poles=poles, stable=_stable(poles),
                      attempts=tuple(attempts))


# ----------------------------------------------------------------------------------------------
# Study files: settings, nodes, designs, analyses


def _number(table, key, low=None, *, low_open=False, required=False, kind=None):
    from ..units import to_si

    name = f"controller.{key}"
    if key not in table:
        if required:
            raise StudyError(f"{name}: missing (required for kind = {kind!r})")
        return None
    value = table[key]
    if isinstance(value, bool):
        raise StudyError(f"{name} = {value!r}: expected a number")
    value = to_si(value, _UNITS[key], name)
    if low is not None and (value < low or (low_open and value == low)):
        bound = f"> {low:g}" if low_open else f">= {low:g}"
        raise StudyError(f"{name} = {value:g}: must be {bound}")
    return value


def _weight_table(table, key):
    name = f"controller.{key}"
    value = table[key]
    if not isinstance(value, dict) or set(value) - {"num", "den"} or not {"num", "den"} <= set(value):
        raise StudyError(f"{name} = {value!r}: expected a transfer function {{ num = [...], den = [...] }} "
                         f"(coefficients in descending powers of s)")
    out = {}
    for part in ("num", "den"):
        coefficients = value[part]
        if not isinstance(coefficients, list) or not coefficients or not all(
                isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in coefficients):
            raise StudyError(f"{name}.{part} = {coefficients!r}: expected a non-empty list of finite numbers")
        out[part] = [float(c) for c in coefficients]
    den = np.trim_zeros(np.array(out["den"]), "f")
    num = np.trim_zeros(np.array(out["num"]), "f")
    if den.size == 0:
        raise StudyError(f"{name}.den = {out['den']!r}: the denominator is zero")
    if num.size == 0:
        raise StudyError(f"{name}.num = {out['num']!r}: the weight is zero")
    if num.size > den.size:
        raise StudyError(f"{name}: improper (numerator degree {num.size - 1} > denominator degree {den.size - 1})")
    return out


def controller_settings(table, source="<study>"):
    """Validate a ``[controller]`` table and fill in the defaults.

    Parameters
    ----------
    table : dict or None
        The table as written (``Study.controller``).
    source : str
        The file it came from, for messages.

    Returns
    -------
    dict
        ``kind`` and every setting of that kind, in SI units: ``gain``
        [command / (sensor unit / s)], ``rolloff`` [rad/s], ``damping_ratio``;
        ``state_weight`` [1/m^2] (on the squared deflection at the sensor points),
        ``control_weight`` [1/command^2], ``process_noise`` [N^2 s] (intensity of
        each disturbance force), ``sensor_noise`` [output^2 s] (``None``: each
        sensor's ``noise``); ``factor``, ``gamma``; ``W1``, ``W2``
        (``{"num", "den"}``); ``modes`` and ``sample_rate`` [Hz] (``None`` when
        not given).

    Raises
    ------
    StudyError
        Naming an unknown key, a key the kind does not use, or a value out of range.
    """
    import difflib

    if table is None:
        raise StudyError(f"{source}: no [controller] table (add one with kind = "
                         f"{' | '.join(map(repr, CONTROLLER_KEYS))})")
    if not isinstance(table, dict):
        raise StudyError(f"{source}: controller = {table!r}: expected a table [controller]")
    if "kind" not in table:
        raise StudyError(f"controller.kind: missing in {source} (required: {', '.join(map(repr, CONTROLLER_KEYS))})")
    kind = table["kind"]
    if kind not in CONTROLLER_KEYS:
        raise StudyError(f"controller.kind = {kind!r} in {source}: allowed values are "
                         f"{', '.join(map(repr, CONTROLLER_KEYS))}")
    allowed = _COMMON_KEYS + CONTROLLER_KEYS[kind]
    every = set(_COMMON_KEYS).union(*CONTROLLER_KEYS.values())
    for key in table:
        if key not in every:
            close = difflib.get_close_matches(str(key), sorted(every), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise StudyError(f"controller.{key}: unknown key in {source} (allowed for kind = {kind!r}: "
                             f"{', '.join(allowed)}){hint}")
        if key not in allowed:
            raise StudyError(f"controller.{key}: not used by kind = {kind!r} in {source} (its keys: "
                             f"{', '.join(allowed)})")
    out = {"kind": kind, "name": str(table.get("name", kind))}
    if "modes" in table:
        modes = table["modes"]
        if isinstance(modes, bool) or not isinstance(modes, int) or modes < 1:
            raise StudyError(f"controller.modes = {modes!r}: must be an integer >= 1")
        out["modes"] = modes
    else:
        out["modes"] = None
    out["sample_rate"] = _number(table, "sample_rate", 0.0, low_open=True)
    if kind == "rate":
        gain = _number(table, "gain", required=True, kind=kind)
        if gain == 0.0:
            raise StudyError("controller.gain = 0: rate feedback needs a non-zero gain")
        out["gain"] = gain
        out["rolloff"] = _number(table, "rolloff", 0.0, low_open=True)
        value = _number(table, "damping_ratio", 0.0, low_open=True)
        out["damping_ratio"] = _DEFAULTS["damping_ratio"] if value is None else value
    elif kind in ("lqg", "h2", "hinf"):
        for key, low, strict in (("state_weight", 0.0, True), ("control_weight", 0.0, True),
                                 ("process_noise", 0.0, True)):
            value = _number(table, key, low, low_open=strict)
            out[key] = _DEFAULTS[key] if value is None else value
        if "sensor_noise" in table and isinstance(table["sensor_noise"], list):
            values = table["sensor_noise"]
            out["sensor_noise"] = [_number({"sensor_noise": v}, "sensor_noise", 0.0, low_open=True) for v in values]
        else:
            out["sensor_noise"] = _number(table, "sensor_noise", 0.0, low_open=True)
        if kind == "hinf":
            value = _number(table, "factor", 1.0)
            out["factor"] = _DEFAULTS["factor"] if value is None else value
            out["gamma"] = _number(table, "gamma", 0.0, low_open=True)
    else:
        value = _number(table, "factor", 1.0, low_open=True)
        out["factor"] = _DEFAULTS["factor"] if value is None else value
        for key in ("W1", "W2"):
            out[key] = _weight_table(table, key) if key in table else None
    return out


def controller_table(study, name=None):
    """The ``[controller]`` table of a study, or its ``[[controller]]`` of that ``name``.

    Raises
    ------
    StudyError
        When there is no such table.
    """
    if name is None:
        return study.controller
    for table in study.controllers:
        if table.get("name") == name:
            return table
    names = ", ".join(repr(t.get("name")) for t in study.controllers) or "none"
    raise StudyError(f"{study.source}: no [[controller]] named {name!r} (names: {names})")


def _modes_and_grid(model, count):
    """Stationary modes and the trial functions on a grid over the blade."""
    omega, E = model.stationary_modes(count)
    if hasattr(model, "grid"):
        points = model.grid()[2]
    else:
        points = np.linspace(0.0, model.blade.span, 601)
    return omega, E, model.shape_functions(points) @ E


def nodal_warnings(model, count=BAND_MODES, tolerance=NODE_TOLERANCE):
    """Warn for each actuator and sensor on a node (nodal line) of a mode in the design band.

    Parameters
    ----------
    model : ParametricSystem
        The blade with its transducers.
    count : int
        Stationary modes in the design band (the lowest ``count``).
    tolerance : float
        ``|phi_k(x)| / max |phi_k|`` below which ``x`` counts as on a node.

    Returns
    -------
    list of str
        The messages, each also issued as a :class:`~sawblade.errors.SawbladeWarning`.
    """
    count = min(int(count), model.size)
    omega, E, on_grid = _modes_and_grid(model, count)
    peak = np.max(np.abs(on_grid), axis=0)
    messages = []
    for group, items in (("actuator", model.actuators), ("sensor", model.sensors)):
        for k, item in enumerate(items):
            at = item.at
            point = np.array([at], dtype=float).reshape(1, -1)
            values = model.shape_functions(point if point.shape[1] == 2 else point[:, 0]) @ E
            ratio = np.abs(values[0]) / np.maximum(peak, np.finfo(float).tiny)
            for mode in np.flatnonzero(ratio < tolerance):
                w = omega[mode]
                frequency = f"{w / (2 * math.pi):.4g} Hz" if np.isfinite(w) else "not oscillatory"
                where = f"x = {at:g} m" if np.ndim(at) == 0 else f"(x, y) = ({at[0]:g}, {at[1]:g}) m"
                role = "uncontrollable from it" if group == "actuator" else "unobservable by it"
                text = (f"{group}[{k}] at {where} sits on a node of stationary mode {mode + 1} ({frequency}): "
                        f"|phi(x)| / max |phi| = {ratio[mode]:.2g}, so the mode is (nearly) {role}")
                messages.append(text)
                warnings.warn(text, SawbladeWarning, stacklevel=2)
    return messages


@dataclass(frozen=True, eq=False)
class Design:
    """A controller designed from a study file; ``controller`` is for ``u = -K y``.

    Attributes
    ----------
    kind : str
        ``"rate"``, ``"lqg"``, ``"h2"``, ``"hinf"`` or ``"hinf_loopshaping"``.
    controller : control.StateSpace
        From the sensor outputs to the actuator commands, for ``u = -K y``.
    order : int
        Number of states of the controller.
    gamma, gamma_min : float or None
        H-infinity methods: the bound designed for and the smallest achievable
        (verified) one.
    stability_margin : float
        ``b(P, K)`` with the full plant ``P`` at the design point (0 if unstable).
    closed_loop_poles : ndarray
        Poles of the loop with the full plant [1/s], by increasing magnitude.
    stable : bool
    settings : dict
        The validated ``[controller]`` settings, with the design point.
    plant : control.StateSpace
        The full plant at the design point.
    details : dict
        Method-specific numbers (``gamma_reported``, ``achieved_gamma``, ``h2_cost``...).
    """

    kind: str
    controller: object
    order: int
    gamma: float | None
    gamma_min: float | None
    stability_margin: float
    closed_loop_poles: np.ndarray
    stable: bool
    settings: dict
    plant: object = None
    details: dict = field(default_factory=dict)

    def summary(self):
        """A JSON-ready dict with the keys of ``sawblade design --json``."""
        out = {"kind": self.kind, "order": int(self.order), "gamma": self.gamma, "gamma_min": self.gamma_min,
               "stability_margin": float(self.stability_margin),
               "closed_loop_poles": [[float(z.real), float(z.imag)] for z in self.closed_loop_poles],
               "stable": bool(self.stable), "settings": self.settings}
        out.update(self.details)
        return out


def _transfer(weight, size):
    """``{"num", "den"}`` as a diagonal ``size x size`` system (None stays None)."""
    import control as ct

    if weight is None:
        return None
    W = ct.ss(ct.tf(weight["num"], weight["den"]))
    if size == 1:
        return W
    return ct.append(*([W] * size))


def _weighted_plant(model, study, settings):
    """The generalised plant of the ``[controller]`` weights (see :func:`controller_settings`)."""
    from ..plant import GeneralizedPlant, generalized_plant

    points = [d.at for d in study.disturbances] or None
    noise = settings.get("sensor_noise")
    noise_weight = None if noise is None else np.sqrt(np.asarray(noise, dtype=float))
    GP = generalized_plant(model, disturbances=points, control_weight=math.sqrt(settings["control_weight"]),
                           noise_weight=noise_weight)
    A, B, C, D = _matrices(GP.system)
    ny = GP.measurements
    deflections = GP.performance - GP.controls
    forces = GP.exogenous - ny
    C, D, B = C.copy(), D.copy(), B.copy()
    C[:deflections] *= math.sqrt(settings["state_weight"])
    D[:deflections] *= math.sqrt(settings["state_weight"])
    B[:, :forces] *= math.sqrt(settings["process_noise"])
    D[:, :forces] *= math.sqrt(settings["process_noise"])
    system = _ss(A, B, C, D, inputs=GP.system.input_labels, outputs=GP.system.output_labels)
    return GeneralizedPlant(system, GP.exogenous, GP.controls, GP.performance, GP.measurements)


def _lqg_of(GP):
    """The LQG controller of the problem a generalised plant without cross terms poses."""
    A, B, C, D, nw, nu, nz, ny = _partition(GP)
    B1, B2, C1, C2 = B[:, :nw], B[:, nw:], C[:nz], C[nz:]
    D12, D21 = D[:nz, nw:], D[nz:, :nw]
    if np.any(D[:nz, :nw]) or np.any(np.abs(D12.T @ C1) > 0) or np.any(np.abs(B1 @ D21.T) > 0):
        raise StudyError("lqg: the generalised plant has cross terms (D11, D12^T C1 or B1 D21^T non-zero)")
    P = _ss(A, B2, C2, D[nz:, nw:])
    return lqg(P, C1.T @ C1, D12.T @ D12, np.eye(nw), D21 @ D21.T, noise_input=B1)


def design(study, name=None):
    """Design the study's ``[controller]`` at its operating point.

    Parameters
    ----------
    study : Study
        With at least one actuator and one sensor, and a ``[controller]`` table
        (see :func:`controller_settings` for its keys) or ``[[controller]]`` tables.
    name : str, optional
        Which ``[[controller]]`` (by its ``name``); default: the first.

    Returns
    -------
    Design

    Notes
    -----
    With ``modes = N`` the design model is the Galerkin projection on the
    lowest ``N`` stationary modes (:meth:`ParametricSystem.modal`); the loop
    is always judged with the full plant (a :class:`SawbladeWarning` reports
    spillover: a design-model loop that is stable while the full one is not).
    ``lqg``, ``h2`` and ``hinf`` share the generalised plant of
    :func:`sawblade.plant.generalized_plant` with the disturbances of the
    study (its actuator points if it has none) and the deflection at the
    sensor points as performance, weighted as
    ``z = [state_weight^1/2 w(x_s); control_weight^1/2 u]`` and
    ``w = [process_noise^1/2 f_d; sensor_noise^1/2 n]``; ``lqg`` poses the
    same problem as ``h2`` (``Q = state_weight C_z^T C_z``,
    ``R = control_weight``, ``W = process_noise``, ``V = sensor_noise``) and
    gives the same controller. ``hinf_loopshaping`` shapes the plant with
    ``W1``, ``W2`` (the same SISO weight on every channel) and calls
    :func:`sawblade.loopshape`. Rate feedback is oriented by the sign of each
    sensor's gain (every actuator pushes towards ``+w`` for a positive
    command).

    Raises
    ------
    StudyError
        For a missing or invalid ``[controller]``, or a study without actuators
        or sensors.
    NumericalError
        When the plant is not stabilisable or detectable or a synthesis fails.
    """
    from ..plant import plant
    from ..robust import stability_margin

    settings = controller_settings(controller_table(study, name), study.source)
    kind = settings["kind"]
    if not study.actuators or not study.sensors:
        raise StudyError(f"{study.source}: a controller needs at least one [[actuator]] and one [[sensor]]")
    model = study.model()
    P0 = plant(model)
    count = settings["modes"]
    if count is not None and count > model.size:
        raise StudyError(f"controller.modes = {count}: the model has only {model.size} degrees of freedom")
    notes = nodal_warnings(model, count or BAND_MODES)
    A0, B0, C0, _ = _matrices(P0)
    A0, B0, C0, _ = _conditioned(A0, B0, C0)
    _pbh(A0, B0, columns=True, region="closed right half plane",
         failure="no controller can stabilise this plant: {mode} is uncontrollable from the actuators ({test})")
    _pbh(A0, C0, columns=False, region="closed right half plane",
         failure="no controller can stabilise this plant: {mode} is unobservable from the sensors ({test})")
    design_model = model.modal(count) if count else model
    P = plant(design_model)
    details = {}
    gamma = gamma_min = None
    if kind == "rate":
        gains = [settings["gain"] * math.copysign(1.0, s.gain) for s in study.sensors]
        K = rate_feedback(P, gains, settings["rolloff"], settings["damping_ratio"],
                          [s.measures for s in study.sensors])
        if settings["rolloff"] is None:
            details["rolloff"] = float(abs(np.linalg.eigvals(K.A[:2, :2])[0]))
    elif kind in ("lqg", "h2", "hinf"):
        GP = _weighted_plant(design_model, study, settings)
        if kind == "hinf":
            result = hinf(GP, settings["factor"], settings["gamma"])
            K, gamma, gamma_min = result.K, result.gamma, result.gamma_min
            details.update(gamma_reported=result.gamma_reported, achieved_gamma=result.achieved,
                           peak_frequency_rad_s=result.omega)
        else:
            K = h2(GP) if kind == "h2" else _lqg_of(GP)
            details["h2_cost"] = h2_norm(lower_lft(GP, K))
    else:
        from .loopshape import loopshape

        m, p = P.ninputs, P.noutputs
        result = loopshape(P, _transfer(settings["W1"], m), _transfer(settings["W2"], p), settings["factor"])
        K, gamma, gamma_min = result.K, float(result.gamma), float(result.gamma_min)
        details["shaped_margin"] = float(result.margin)
    Ak, Bk, Ck, Dk = _matrices(K)
    K = _ss(Ak, Bk, Ck, Dk, inputs=[f"sensor[{k}]" for k in range(P0.noutputs)],
            outputs=[f"actuator[{k}]" for k in range(P0.ninputs)])
    poles = closed_loop_poles(P0, K)
    stable = _stable(poles)
    if count and not stable and _stable(closed_loop_poles(P, K)):
        warnings.warn(f"spillover: the controller stabilises the {count}-mode design model but not the full plant "
                      f"(closed-loop pole at {_fmt(poles[np.argmax(poles.real)])}); keep more modes or roll the "
                      f"controller off", SawbladeWarning, stacklevel=2)
    elif not stable:
        warnings.warn(f"the controller does not stabilise the plant at the design point (closed-loop pole at "
                      f"{_fmt(poles[np.argmax(poles.real)])})", SawbladeWarning, stacklevel=2)
    margin = stability_margin(P0, K, sign=-1) if stable else 0.0
    full = dict(settings)
    full["design_point"] = {k: float(v) for k, v in model.parameters.items()}
    full["design_states"] = int(P.nstates)
    full["plant_states"] = int(P0.nstates)
    if notes:
        details["nodes"] = notes
    return Design(kind=kind, controller=K, order=int(K.nstates), gamma=gamma, gamma_min=gamma_min,
                  stability_margin=float(margin), closed_loop_poles=poles, stable=stable, settings=full, plant=P0,
                  details=details)


def _check_controller(K, study, where):
    m, p = len(study.actuators), len(study.sensors)
    if K.ninputs != p or K.noutputs != m:
        raise StudyError(f"{where}: the controller has {K.ninputs} input(s) and {K.noutputs} output(s), but "
                         f"{study.source} has {p} sensor(s) and {m} actuator(s) (K maps the sensor outputs to the "
                         f"actuator commands)")
    if K.dt not in (0, None):
        raise StudyError(f"{where}: the controller must be continuous time (it has dt = {K.dt})")


def analyse(study, K, parameter=None, values=None, where="controller"):
    """A fixed controller in closed loop with the study's plant over a parameter.

    Parameters
    ----------
    study : Study
        The plant (actuators, sensors, disturbances) at its operating point.
    K : control.StateSpace
        Controller for ``u = -K y``.
    parameter : str, optional
        A numeric parameter of the study (``speed``, ``tension``, ``load.0.value``,
        ``blade.thickness``...). Default: none, the operating point alone.
    values : sequence of float, optional
        Its values (SI).
    where : str
        Where ``K`` came from, for messages.

    Returns
    -------
    dict
        Lists over the values: ``values``, ``stable``, ``h2_norm`` (for each
        value, one H2 norm per disturbance of the closed loop from that
        disturbance force [N] to the deflection at the sensor points [m]; inf
        when unstable), ``stability_margin`` (``b(P, K)``), ``nugap``
        (``delta_nu(P, P0)`` with ``P0`` the plant of the study as written),
        ``spectral_abscissa`` (largest real part of the closed-loop poles
        [1/s]) and ``closed_loop_poles``; plus ``parameter``.
    """
    from ..robustness import ClosedLoopEvaluator

    _check_controller(K, study, where)
    evaluator = ClosedLoopEvaluator(study, {where: K}, certified=True)
    if parameter is None:
        parameter, values = "speed", [study.operation.speed]
    values = [float(v) for v in values]
    out = {"parameter": parameter, "values": values, "stable": [], "h2_norm": [], "stability_margin": [],
           "nugap": [], "spectral_abscissa": [], "closed_loop_poles": []}
    for value in values:
        study.replace(parameter, value)  # every check of the study file
        result = evaluator.evaluate({parameter: value}, poles=True)
        for key in ("stable", "h2_norm", "stability_margin", "spectral_abscissa"):
            out[key].append(result[key][0])
        out["nugap"].append(result["nugap"])
        out["closed_loop_poles"].append([[float(z.real), float(z.imag)] for z in result["closed_loop_poles"][0]])
    return out
