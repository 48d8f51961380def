r"""H-infinity loop-shaping design (Glover and McFarlane 1989).

Feedback sign
-------------
Every controller this module returns is for **negative feedback**,
``u = -K y``.  The loop it closes with a plant ``P`` maps the two loop inputs
``(v1, v2)`` (at the plant output and the plant input) to the two loop outputs

    [e ]   [ I ]
    [z2] = [ K ] (I + P K)^-1 [I  P] [v1; v2],

and ``b(P, K)`` is the inverse of the H-infinity norm of that map (0 when
``K`` does not stabilise ``P``).

Method
------
The plant ``G`` (``p`` outputs, ``m`` inputs) is shaped by a precompensator
``W1`` (``m x m``) and a postcompensator ``W2`` (``p x p``), both proper,
stable and minimum phase: ``G_s = W2 G W1 = (A, B, C, D)``.  With

    S = I_m + D^T D,   R = I_p + D D^T,
    A_r = A - B S^-1 D^T C,

the normalised coprime factor Riccati equations are (control, filter)

    A_r^T X + X A_r - X B S^-1 B^T X + C^T R^-1 C = 0,
    A_r Z + Z A_r^T - Z C^T R^-1 C Z + B S^-1 B^T = 0,

which for ``D = 0`` are ``A^T X + X A - X B B^T X + C^T C = 0`` and
``A Z + Z A^T - Z C^T C Z + B B^T = 0``.  Both are solved for their
stabilising solutions as the standard equation ``A^T X + X A - X B_r B_r^T X +
C_r^T C_r = 0`` with ``B_r = B S^-1/2``, ``C_r = R^-1/2 C`` (and its dual).
The best achievable robustness to normalised coprime factor uncertainty is

    gamma_min = sqrt(1 + rho(X Z)) = (1 - ||[N M]||_H^2)^-1/2,

``rho`` the spectral radius and ``||[N M]||_H`` the Hankel norm of the
normalised left coprime factors ``G_s = M^-1 N``.  A design uses
``gamma = factor * gamma_min`` (``factor > 1``) and the central controller
(McFarlane and Glover 1990; Skogestad and Postlethwaite, eq. 9.66)

    F = -S^-1 (D^T C + B^T X),   L = (1 - gamma^2) I + X Z,
    H = gamma^2 (L^T)^-1 Z C^T,

    K_pos = [ A + B F + H (C + D F) | H    ]
            [ B^T X                 | -D^T ],

which satisfies ``||[I; K_pos] (I - G_s K_pos)^-1 M^-1||_inf <= gamma``.

That formula is for **positive** feedback ``u = +K_pos y``.  To see it, let
``gamma -> infinity``: ``gamma^2 (L^T)^-1 -> -I``, so with ``D = 0`` and the
state ``x_hat = -x_k`` the controller becomes

    x_hat' = A x_hat + B (F x_hat) + Z C^T (y - C x_hat),   u = F x_hat,

the observer ``x_hat' = A x_hat + B u + Z C^T (y - C x_hat)`` with state
feedback ``u = F x_hat``: its output is applied to the plant as it is, i.e.
``u = +K_pos y``.  We therefore return ``K_inf = -K_pos`` (output matrix
``-B^T X``, feedthrough ``+D^T``), and ``K = W1 K_inf W2``, both for
``u = -K y``.  The margin ``b(G_s, K_inf)`` lies between ``1/gamma`` and
``1/gamma_min``; it is recomputed independently of the Riccati solutions from
the closed-loop map above by :func:`sawblade.robust.stability_margin` (a
frequency sweep refined at its peaks, certified by a Hamiltonian eigenvalue
test; where that module is missing, a local sweep checked against SLICOT's
AB13DD), and checked against those bounds.

Numerics
--------
Blade plants have lightly damped modes from 1e2 to 1e4 rad/s and gains of
order 1e-4, and the Riccati equations of such realisations are badly scaled
(unscaled Schur solvers give a wrong ``gamma_min``, or none).  Before solving,
the shaped plant is put in real modal form (when its eigenvector matrix is well
conditioned) with each mode scaled so that its rows of ``B`` and columns of
``C`` have equal norms; otherwise its state is balanced by a diagonal
similarity (SLICOT TB01ID) so that the rows of ``[A B]`` and the columns of
``[A; C]`` have comparable norms.  Both Riccati equations are solved from one
eigendecomposition of the control Hamiltonian, whose stable and antistable
invariant subspaces are ``range [I; X]`` and ``range [-Z; I]``
(:func:`~sawblade.control.riccati.stabilising_pair`); each solution gets Newton
steps while its relative residual exceeds ``NEWTON_TARGET`` (1e-12) and is
accepted only with a small relative residual, a symmetric positive
semidefinite solution and a stable closed-loop matrix.  An equation whose
solution fails a check is solved again by scipy's balanced Schur method
(SLICOT's SB02MD through python-control's ``care`` as a fallback), refined and
checked the same way; otherwise :class:`~sawblade.errors.NumericalError` states
which check failed.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg
import scipy.optimize

from .riccati import refine_riccati, stabilising_pair
from ..errors import NumericalError, SawbladeWarning, StudyError

__all__ = ["loopshape", "LoopShapingResult"]

#: Largest eigenvector condition number for which the modal form is used.
MODAL_CONDITION_LIMIT = 1e8
#: Relative Riccati residual below which no Newton step is taken (accepted up to
#: :data:`~sawblade.control.riccati.RICCATI_TOLERANCE`).
NEWTON_TARGET = 1e-12


@dataclass(frozen=True, eq=False)
class LoopShapingResult:
    """A Glover-McFarlane loop-shaping design; controllers are for ``u = -K y``.

    Attributes
    ----------
    K : control.StateSpace
        The controller to implement, ``W1 K_inf W2``, from the plant outputs to
        the plant inputs, for negative feedback ``u = -K y``.
    K_inf : control.StateSpace
        The central controller of the shaped plant, for ``u_s = -K_inf y_s``.
    gamma : float
        The ``gamma`` the controller was designed for, ``factor * gamma_min``.
    gamma_min : float
        ``sqrt(1 + rho(X Z))``, the smallest achievable ``gamma`` for ``Gs``.
    margin : float
        ``b(Gs, K_inf)``, recomputed from the closed loop; in
        ``[1/gamma, 1/gamma_min]``.
    W1, W2 : control.StateSpace
        The pre- and postcompensator (identities where none was given).
    Gs : control.StateSpace
        The shaped plant ``W2 G W1``, in the scaled realisation that was used.
    closed_loop_poles : numpy.ndarray
        Poles of the loop of ``G`` with ``K`` (``u = -K y``), ascending modulus.
    stable : bool
        Whether that loop and the shaped loop are both internally stable.
    X, Z : numpy.ndarray
        Stabilising solutions of the control and filter Riccati equations, in
        the state coordinates of ``Gs``.
    factor : float
        ``gamma / gamma_min``.
    """

    K: ct.StateSpace
    K_inf: ct.StateSpace
    gamma: float
    gamma_min: float
    margin: float
    W1: ct.StateSpace
    W2: ct.StateSpace
    Gs: ct.StateSpace
    closed_loop_poles: np.ndarray
    stable: bool
    X: np.ndarray
    Z: np.ndarray
    factor: float

    @property
    def order(self) -> int:
        """Number of states of ``K``."""
        return int(self.K.nstates)

    def __repr__(self) -> str:
        return (f"LoopShapingResult(order={self.order}, gamma={self.gamma:.6g}, "
                f"gamma_min={self.gamma_min:.6g}, margin={self.margin:.6g}, stable={self.stable})")


# ----------------------------------------------------------------------------------------------
# Systems and weights


def _static(D) -> ct.StateSpace:
    D = np.atleast_2d(np.asarray(D, dtype=float))
    p, m = D.shape
    return ct.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), D, 0)


def _matrices(sys):
    return (np.asarray(sys.A, dtype=float).reshape(sys.nstates, sys.nstates),
            np.asarray(sys.B, dtype=float).reshape(sys.nstates, sys.ninputs),
            np.asarray(sys.C, dtype=float).reshape(sys.noutputs, sys.nstates),
            np.asarray(sys.D, dtype=float).reshape(sys.noutputs, sys.ninputs))


def _as_statespace(value, name: str) -> ct.StateSpace:
    """A continuous-time, proper ``StateSpace`` from a system or a static gain."""
    if isinstance(value, ct.TransferFunction):
        if not ct.isctime(value):
            raise StudyError(f"{name} must be a continuous-time system; it has sample time {value.dt}")
        for i in range(value.noutputs):
            for j in range(value.ninputs):
                num = np.trim_zeros(np.atleast_1d(np.asarray(value.num[i][j], dtype=float)), "f")
                den = np.trim_zeros(np.atleast_1d(np.asarray(value.den[i][j], dtype=float)), "f")
                if den.size == 0:
                    raise StudyError(f"{name} has a zero denominator in entry ({i}, {j})")
                if num.size > den.size:
                    raise StudyError(
                        f"{name} is improper: entry ({i}, {j}) has a numerator of degree {num.size - 1} over a "
                        f"denominator of degree {den.size - 1}; plants and weights must be proper")
        try:
            value = ct.ss(value)
        except Exception as exc:  # pragma: no cover - python-control's own message
            raise StudyError(f"{name} cannot be realised in state space: {exc}") from exc
    elif isinstance(value, ct.StateSpace):
        if not ct.isctime(value):
            raise StudyError(f"{name} must be a continuous-time system; it has sample time {value.dt}")
    elif isinstance(value, (int, float, np.number, np.ndarray, list, tuple)):
        D = np.atleast_2d(np.asarray(value, dtype=float))
        if D.ndim != 2:
            raise StudyError(f"{name} as a static gain must be a matrix; got shape {D.shape}")
        value = _static(D)
    else:
        raise StudyError(f"{name} must be a python-control StateSpace or TransferFunction (or a static gain "
                         f"matrix); got {type(value).__name__}")
    A, B, C, D = _matrices(value)
    if not all(np.all(np.isfinite(M)) for M in (A, B, C, D)):
        raise StudyError(f"{name} has non-finite entries in its state-space matrices")
    return ct.ss(A, B, C, D, 0)


def _on_or_right_of_axis(values) -> np.ndarray:
    values = np.asarray(values, dtype=complex)
    return values.real >= -1e-12 * np.maximum(1.0, np.abs(values))


def _check_weight(W, name: str, size: int, side: str) -> ct.StateSpace:
    if W is None:
        return _static(np.eye(size))
    W = _as_statespace(W, name)
    if W.ninputs != W.noutputs:
        raise StudyError(f"{name} must be square ({size} x {size}); it has {W.noutputs} outputs and "
                         f"{W.ninputs} inputs")
    if W.ninputs != size:
        raise StudyError(f"{name} must be {size} x {size} to match the {size} {side} of G; it is "
                         f"{W.ninputs} x {W.ninputs}")
    A, B, C, D = _matrices(W)
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0)
    bad = poles[_on_or_right_of_axis(poles)]
    if bad.size:
        raise StudyError(
            f"{name} is not stable: pole(s) at {_fmt(bad)}; loop-shaping weights must be stable and minimum "
            f"phase (approximate an integrator 1/s by 1/(s + eps) with eps > 0)")
    # normal rank: W(s0) must be invertible at a generic point
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    s0 = scale * (0.7071 + 0.9173j)
    W0 = _evaluate(A, B, C, D, s0)
    if np.linalg.matrix_rank(W0, tol=1e-12 * max(1.0, np.linalg.norm(W0, 2))) < size:
        raise StudyError(f"{name} is singular (not of full normal rank); loop-shaping weights must be invertible")
    if A.size:
        zeros = np.asarray(W.zeros(), dtype=complex)
        zeros = zeros[np.isfinite(zeros)]
        bad = zeros[_on_or_right_of_axis(zeros)]
        if bad.size:
            raise StudyError(
                f"{name} is not minimum phase: zero(s) at {_fmt(bad)}; loop-shaping weights must be stable and "
                f"minimum phase")
    return W


def _fmt(values) -> str:
    return ", ".join(f"{complex(v).real:.6g}{complex(v).imag:+.6g}j" if complex(v).imag else f"{complex(v).real:.6g}"
                     for v in values)


def _evaluate(A, B, C, D, s):
    if A.shape[0] == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


# ----------------------------------------------------------------------------------------------
# Realisation conditioning


def _real_modal_transform(A):
    """A real transform ``T`` to block-diagonal modal form and its blocks, or None if ill conditioned.

    A complex pair ``lambda = sigma + i omega`` with eigenvector ``v = x + i y``
    gives the columns ``x, y`` and the block ``[[sigma, omega], [-omega, sigma]]``;
    the phase of ``v`` is chosen so that ``x`` and ``y`` are orthogonal.
    """
    n = A.shape[0]
    lam, V = scipy.linalg.eig(A)
    if not np.all(np.isfinite(lam)):
        return None
    order = np.argsort(np.abs(lam), kind="stable")
    columns, blocks = [], []
    for k in order:
        v = V[:, k] / np.linalg.norm(V[:, k])
        if lam[k].imag > 0:
            v = v * np.exp(-0.5j * np.angle(v @ v))
            blocks.append((len(columns), 2))
            columns += [v.real, v.imag]
        elif lam[k].imag == 0:
            blocks.append((len(columns), 1))
            columns.append(v.real)
    if len(columns) != n:
        return None
    T = np.column_stack(columns)
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > MODAL_CONDITION_LIMIT:
        return None
    return T, blocks


def _balance(A, B, C):
    """Diagonal state scaling (SLICOT TB01ID) of ``[A B; C 0]``."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    try:
        from slycot import tb01id
    except ImportError:  # pragma: no cover - slycot is a dependency
        return A, B, C
    if n == 0 or m == 0 or p == 0:
        return A, B, C
    _, As, Bs, Cs, _ = tb01id(n, m, p, 0.0, A.copy(order="F"), B.copy(order="F"), C.copy(order="F"), job="A")
    return As, Bs, Cs


def _conditioned(A, B, C):
    """An equivalent, better scaled realisation.

    Real modal form when the eigenvectors are well conditioned, each mode's
    block scaled by one factor so that its rows of ``B`` and its columns of
    ``C`` have equal norms (which leaves the block of ``A`` unchanged); else a
    diagonal balancing of ``[A B; C 0]``.
    """
    if A.shape[0] == 0:
        return A, B, C
    modal = _real_modal_transform(A)
    if modal is None:
        return _balance(A, B, C)
    T, blocks = modal
    A = np.linalg.solve(T, A @ T)
    B = np.linalg.solve(T, B)
    C = C @ T
    d = np.ones(A.shape[0])
    for start, size in blocks:
        nb, nc = np.linalg.norm(B[start:start + size]), np.linalg.norm(C[:, start:start + size])
        if nb > 0 and nc > 0:
            d[start:start + size] = math.sqrt(nb / nc)
    return A * d[None, :] / d[:, None], B / d[:, None], C * d[None, :]


# ----------------------------------------------------------------------------------------------
# Riccati equations


def _check_stabilisable(A, B, what: str, words: tuple[str, str]):
    """PBH test on the modes on or right of the imaginary axis (diagnosis of a failed Riccati solve)."""
    n = A.shape[0]
    if n == 0:
        return
    scale = max(np.linalg.norm(np.hstack([A, B]), 2), np.finfo(float).tiny)
    for lam in np.linalg.eigvals(A):
        if lam.real < -1e-9 * max(1.0, abs(lam)):
            continue
        smin = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)[-1]
        if smin <= 1e-11 * scale:
            raise NumericalError(
                f"the shaped plant W2 G W1 is not {what}: its mode at {_fmt([lam])} is {words[0]} the "
                f"{words[1]} (loop shaping needs a stabilisable and detectable shaped plant)")


def _solve_are(A, B, C, name: str):
    """Stabilising solution of ``A^T X + X A - X B B^T X + C^T C = 0``, checked."""
    m = B.shape[1]
    G, Q = B @ B.T, C.T @ C
    solvers = (
        ("Schur method", lambda: scipy.linalg.solve_continuous_are(A, B, Q, np.eye(m), balanced=True)),
        ("SLICOT SB02MD", lambda: np.asarray(ct.care(A, B, Q, np.eye(m))[0], dtype=float)),
    )
    reasons = []
    for label, solve in solvers:
        try:
            X = solve()
        except Exception as exc:  # scipy's LinAlgError/ValueError, slycot's own error types
            reasons.append(f"{label}: {exc}")
            continue
        X, reason = refine_riccati(A, G, Q, X)
        if reason is None:
            return X
        reasons.append(f"{label}: {reason}")
    H = np.block([[A, -G], [-Q, -A.T]])
    hev = np.linalg.eigvals(H)
    hscale = max(np.linalg.norm(H, 2), np.finfo(float).tiny)
    if np.min(np.abs(hev.real)) <= 1e-10 * hscale:
        reasons.insert(0, "its Hamiltonian has eigenvalues on the imaginary axis (a mode of the shaped plant on "
                          "or near the imaginary axis is uncontrollable or unobservable, or nearly so)")
    raise NumericalError(f"the {name} Riccati equation of the shaped plant has no accurate stabilising solution: "
                         + "; ".join(reasons))


def _inverse_sqrt(S):
    w, U = np.linalg.eigh(S)
    return (U / np.sqrt(w)) @ U.T


def _psd_sqrt(Z):
    w, U = np.linalg.eigh(0.5 * (Z + Z.T))
    return (U * np.sqrt(np.clip(w, 0.0, None))) @ U.T


def _ncf_riccati(A, B, C, D):
    """The control and filter Riccati solutions ``X``, ``Z`` of the shaped plant."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 0))
    S = np.eye(m) + D.T @ D
    R = np.eye(p) + D @ D.T
    Ar = A - B @ np.linalg.solve(S, D.T @ C)
    Br = B @ _inverse_sqrt(S)
    Cr = _inverse_sqrt(R) @ C
    # both from one eigendecomposition of the control Hamiltonian, each checked; the
    # Schur solvers only for an equation whose candidate fails its checks
    G, Q = Br @ Br.T, Cr.T @ Cr
    X, Z = stabilising_pair(Ar, G, Q)
    if X is not None:
        X, reason = refine_riccati(Ar, G, Q, X, target=NEWTON_TARGET)
        X = X if reason is None else None
    if Z is not None:
        Z, reason = refine_riccati(Ar.T, Q, G, Z, target=NEWTON_TARGET)
        Z = Z if reason is None else None
    if X is None:
        try:
            X = _solve_are(Ar, Br, Cr, "control")
        except NumericalError:
            _check_stabilisable(Ar, Br, "stabilisable", ("uncontrollable from", "inputs"))
            raise
    if Z is None:
        try:
            Z = _solve_are(Ar.T, Cr.T, Br.T, "filter")
        except NumericalError:
            _check_stabilisable(Ar.T, Cr.T, "detectable", ("unobservable at", "outputs"))
            raise
    return X, Z


def _spectral_radius_xz(X, Z) -> float:
    if X.size == 0:
        return 0.0
    Zh = _psd_sqrt(Z)
    ev = np.linalg.eigvalsh(Zh @ (0.5 * (X + X.T)) @ Zh)
    return float(max(ev[-1], 0.0))


# ----------------------------------------------------------------------------------------------
# Closed loops and norms


def _loop_matrices(P, K):
    """State-space matrices of ``[I; K] (I + P K)^-1 [I, P]`` (negative feedback)."""
    Ap, Bp, Cp, Dp = _matrices(P)
    Ak, Bk, Ck, Dk = _matrices(K)
    n, p, m = Ap.shape[0], Cp.shape[0], Bp.shape[1]
    if K.ninputs != p or K.noutputs != m:
        raise StudyError(f"the controller must be {m} x {p} (inputs x outputs of the plant); it is "
                         f"{K.noutputs} x {K.ninputs}")
    Wp = np.eye(p) + Dp @ Dk
    if np.linalg.cond(Wp) > 1e12:
        raise NumericalError("the loop is ill posed: I + D_P D_K is singular")
    Qi = np.linalg.inv(Wp)
    Ex = Qi @ np.hstack([Cp, -Dp @ Ck])
    Ev = Qi @ np.hstack([np.eye(p), Dp])
    Zx = np.hstack([np.zeros((m, n)), Ck]) + Dk @ Ex
    Zv = Dk @ Ev
    Ux = -Zx
    Uv = np.hstack([np.zeros((m, p)), np.eye(m)]) - Zv
    Acl = scipy.linalg.block_diag(Ap, Ak) + np.vstack([Bp @ Ux, Bk @ Ex])
    Bcl = np.vstack([Bp @ Uv, Bk @ Ev])
    Ccl = np.vstack([Ex, Zx])
    Dcl = np.vstack([Ev, Zv])
    return Acl, Bcl, Ccl, Dcl


def _sigma_max(A, B, C, D, w, modal=None):
    """Largest singular value of ``C (j w I - A)^-1 B + D`` at each frequency.

    With ``modal = (lam, CV, VinvB)`` from a well-conditioned eigendecomposition
    the response is summed over the modes; otherwise it is solved per frequency.
    """
    w = np.atleast_1d(np.asarray(w, dtype=float))
    n = A.shape[0]
    if n == 0:
        return np.full(w.shape, np.linalg.norm(D, 2) if D.size else 0.0)
    out = np.empty(w.shape)
    if modal is not None:
        lam, CV, VinvB = modal
        chunk = max(1, int(2e6 // (n * max(CV.shape[0], VinvB.shape[1]))))
        for start in range(0, w.size, chunk):
            ws = w[start:start + chunk]
            resolvent = 1.0 / (1j * ws[:, None] - lam[None, :])
            G = np.einsum("pk,fk,km->fpm", CV, resolvent, VinvB) + D[None]
            out[start:start + ws.size] = np.linalg.svd(G, compute_uv=False)[:, 0]
        return out
    chunk = max(1, int(4e6 // (n * n)))
    eye = np.eye(n)
    for start in range(0, w.size, chunk):
        ws = w[start:start + chunk]
        M = 1j * ws[:, None, None] * eye[None] - A[None]
        G = C[None] @ np.linalg.solve(M, np.broadcast_to(B, (ws.size,) + B.shape)) + D[None]
        out[start:start + ws.size] = np.linalg.svd(G, compute_uv=False)[:, 0]
    return out


def _modal_data(A, B, C):
    """``(eigenvalues, C V, V^-1 B)`` if the eigenvectors are well conditioned, else None."""
    if A.shape[0] == 0:
        return None
    lam, V = scipy.linalg.eig(A)
    if not np.all(np.isfinite(lam)) or np.linalg.cond(V) > 1e6:
        return None
    return lam, C @ V, np.linalg.solve(V, B)


def _frequency_grid(poles):
    chars = np.abs(poles)
    chars = chars[chars > 0]
    if chars.size == 0:
        lo, hi = 1e-3, 1e3
    else:
        lo, hi = chars.min() / 100.0, chars.max() * 100.0
    decades = max(np.log10(hi / lo), 1.0)
    grid = [np.geomspace(lo, hi, int(40 * decades) + 1), [0.0], chars, np.abs(poles.imag)]
    for lam in poles:
        if lam.imag != 0 and abs(lam.real) < 0.2 * abs(lam.imag):
            grid.append(abs(lam.imag) + abs(lam.real) * np.array([-3, -1, -0.3, 0.3, 1, 3]))
    grid = np.concatenate([np.asarray(g, dtype=float).ravel() for g in grid])
    return np.unique(grid[grid >= 0])


def _hinf_norm(A, B, C, D) -> tuple[float, float]:
    """H-infinity norm of a stable system and its peak frequency (inf: at infinity).

    A frequency sweep (dense around lightly damped poles) with local refinement
    of the highest peaks, cross-checked against SLICOT's AB13DD through
    ``control.linfnorm``; a value that routine reports is only used when the
    frequency response at its peak frequency confirms it.
    """
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0, dtype=complex)
    w = _frequency_grid(poles)
    modal = _modal_data(A, B, C)
    s = _sigma_max(A, B, C, D, w, modal)
    best, wbest = float(np.max(s)), float(w[np.argmax(s)])
    at_inf = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if at_inf > best:
        best, wbest = at_inf, math.inf
    # local maxima of the sweep, highest first, refined on the modal response
    interior = np.flatnonzero((s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:])) + 1
    peaks = sorted(interior.tolist() + [0, len(w) - 1], key=lambda i: -s[i])[:6]
    for i in peaks:
        a, b = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
        if not b > a:
            continue
        r = scipy.optimize.minimize_scalar(lambda x: -_sigma_max(A, B, C, D, [x], modal)[0], bounds=(a, b),
                                           method="bounded", options={"xatol": 1e-10 * b})
        value = float(_sigma_max(A, B, C, D, [r.x])[0])  # confirmed by a direct solve
        if value > best:
            best, wbest = value, float(r.x)
    try:
        peak, fpeak = ct.linfnorm(ct.ss(A, B, C, D), tol=1e-10)
        peak, fpeak = float(peak), float(fpeak)
    except Exception:  # pragma: no cover - AB13DD failure leaves the sweep
        return best, wbest
    if peak > best * (1.0 + 1e-9):
        check = at_inf if not np.isfinite(fpeak) else float(_sigma_max(A, B, C, D, [fpeak])[0])
        if check >= peak * (1.0 - 1e-6):
            return max(check, best), fpeak
        warnings.warn(f"AB13DD reports an H-infinity norm {peak:.6g} at {fpeak:.6g} rad/s that the frequency "
                      f"response there ({check:.6g}) does not confirm; using the sweep's {best:.6g}",
                      SawbladeWarning, stacklevel=3)
    return best, wbest


def _margin_and_poles(P, K):
    """``b(P, K)`` for ``u = -K y`` (0 if unstable) and the closed-loop poles.

    The margin comes from :func:`sawblade.robust.stability_margin` where that
    module exists (one independent evaluation, not two), else from the local
    H-infinity norm. That function reads internal stability from the poles
    itself, so they are only computed here (None otherwise) when it returns 0.
    """
    Acl, Bcl, Ccl, Dcl = _loop_matrices(P, K)
    external = _external_stability_margin()
    if external is not None:
        margin = float(external(P, K, sign=-1))
        if margin > 0:
            return margin, None, True
    poles = np.linalg.eigvals(Acl) if Acl.size else np.zeros(0, dtype=complex)
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    if poles.size and np.max(poles.real) >= 0:
        return 0.0, poles, False
    if external is not None:
        return margin, poles, True
    norm, _ = _hinf_norm(*_conditioned(Acl, Bcl, Ccl), Dcl)
    return 1.0 / norm, poles, True


def _external_stability_margin():
    """:func:`sawblade.robust.stability_margin` where that module exists, else None."""
    try:
        from ..robust import stability_margin
    except ImportError:
        return None
    return stability_margin


# ----------------------------------------------------------------------------------------------
# The design


def loopshape(G, W1=None, W2=None, factor: float = 1.1) -> LoopShapingResult:
    """Glover-McFarlane H-infinity loop-shaping design, for negative feedback ``u = -K y``.

    Parameters
    ----------
    G : control.StateSpace or control.TransferFunction
        The plant, continuous time and proper, from its ``m`` inputs (actuator
        commands) to its ``p`` outputs (measurements). It may be unstable.
    W1 : system or static gain, optional
        The ``m x m`` precompensator (input weight); None is the identity.
    W2 : system or static gain, optional
        The ``p x p`` postcompensator (output weight); None is the identity.
        Both weights must be proper, stable and minimum phase.
    factor : float
        ``gamma / gamma_min`` of the near-optimal design; greater than 1.

    Returns
    -------
    LoopShapingResult
        ``K = W1 K_inf W2`` for ``u = -K y``, ``gamma``, ``gamma_min``,
        ``margin = b(W2 G W1, K_inf)`` and the closed loop of ``G`` with ``K``.

    Raises
    ------
    StudyError
        For an improper, non-square, mis-sized, unstable or non-minimum-phase
        weight, a discrete-time or improper plant, or ``factor <= 1``.
    NumericalError
        When the shaped plant is not stabilisable or detectable, a Riccati
        equation has no accurate stabilising solution, or the controller fails
        the independent check of closed-loop stability and ``b >= 1/gamma``.
    """
    try:
        factor = float(factor)
    except (TypeError, ValueError):
        raise StudyError(f"factor must be a number greater than 1; got {factor!r}") from None
    if not (math.isfinite(factor) and factor > 1.0):
        raise StudyError(f"factor = {factor!r} is out of range: the near-optimal gamma needs 1 < factor < inf")

    G = _as_statespace(G, "G")
    p, m = G.noutputs, G.ninputs
    if p == 0 or m == 0:
        raise StudyError(f"G must have at least one input and one output; it is {p} x {m}")
    W1 = _check_weight(W1, "W1", m, "inputs")
    W2 = _check_weight(W2, "W2", p, "outputs")

    A, B, C, D = _matrices(W2 * G * W1)
    A, B, C = _conditioned(A, B, C)
    Gs = ct.ss(A, B, C, D, 0)
    n = A.shape[0]

    X, Z = _ncf_riccati(A, B, C, D)
    gamma_min = math.sqrt(1.0 + _spectral_radius_xz(X, Z))
    gamma = factor * gamma_min

    # central controller, positive-feedback form (see the module docstring), then its negative
    S = np.eye(m) + D.T @ D
    F = -np.linalg.solve(S, D.T @ C + B.T @ X)
    L = (1.0 - gamma ** 2) * np.eye(n) + X @ Z
    H = gamma ** 2 * np.linalg.solve(L.T, Z @ C.T)
    Ak = A + B @ F + H @ (C + D @ F)
    K_inf = ct.ss(Ak, H, -(B.T @ X), D.T.copy(), 0)

    margin, shaped_poles, shaped_stable = _margin_and_poles(Gs, K_inf)
    if not shaped_stable:
        raise NumericalError(
            f"the central controller does not stabilise the shaped plant (closed-loop pole at "
            f"{_fmt([shaped_poles[np.argmax(shaped_poles.real)]])}); the Riccati solutions are inaccurate")
    if margin < (1.0 - 1e-6) / gamma:
        raise NumericalError(
            f"the central controller achieves b(Gs, K_inf) = {margin:.6g}, below 1/gamma = {1 / gamma:.6g}; the "
            f"Riccati solutions are inaccurate")
    if margin > (1.0 + 1e-6) / gamma_min:
        raise NumericalError(
            f"b(Gs, K_inf) = {margin:.6g} exceeds the optimum 1/gamma_min = {1 / gamma_min:.6g}: gamma_min is wrong")

    K = W1 * K_inf * W2
    Ak, Bk, Ck, Dk = _matrices(K)
    K = ct.ss(Ak, Bk, Ck, Dk, 0)
    Acl = _loop_matrices(G, K)[0]
    poles = np.linalg.eigvals(Acl) if Acl.size else np.zeros(0, dtype=complex)
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    stable = bool(poles.size == 0 or np.max(poles.real) < 0)
    if not stable:
        warnings.warn("the loop of G with K = W1 K_inf W2 is not stable although the shaped loop is; check the "
                      "weights for pole-zero cancellations with G", SawbladeWarning, stacklevel=2)
    return LoopShapingResult(K=K, K_inf=K_inf, gamma=gamma, gamma_min=gamma_min, margin=float(margin), W1=W1,
                             W2=W2, Gs=Gs, closed_loop_poles=poles, stable=stable, X=X, Z=Z, factor=factor)
