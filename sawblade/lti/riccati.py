"""Continuous algebraic Riccati equations: residuals, Newton refinement, a dual pair.

``A^T X + X A - X G X + Q = 0`` with ``G = B R^-1 B^T``. Schur solvers lose
accuracy on blade models (frequencies of 1e2-1e4 rad/s, small gains), so every
solution is polished by Newton-Kleinman steps and checked: relative residual,
positive semidefiniteness and a stabilising closed loop ``A - G X``.
:func:`stabilising_pair` gets an equation and its dual from one eigenvalue
problem (the control and filter equations of loop shaping).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..errors import NumericalError, collecting
from .frequency import conditioned_lu
from .norms import ContinuousLyapunov
from .statespace import format_eigenvalues

__all__ = ["RICCATI_TOLERANCE", "NEWTON_TARGET", "riccati_residual", "refine_riccati", "refined_riccati",
           "stabilising_pair", "solve_are", "check_stabilisable", "ncf_riccati", "inverse_sqrt", "psd_sqrt"]

#: largest accepted relative residual
RICCATI_TOLERANCE = 1e-8
#: relative residual the Newton steps of the normalised-coprime-factor equations aim at
NEWTON_TARGET = 1e-12


def riccati_residual(A, G, Q, X):
    """Relative residual ``|A^T X + X A - X G X + Q| / (2|A^T X| + |X G X| + |Q|)``."""
    R = A.T @ X + X @ A - X @ G @ X + Q
    size = 2 * np.linalg.norm(A.T @ X) + np.linalg.norm(X @ G @ X) + np.linalg.norm(Q)
    return float(np.linalg.norm(R) / max(size, np.finfo(float).tiny))


def refine_riccati(A, G, Q, X, steps=4, target=1e-14):
    """Newton steps on a Riccati solution, then the checks.

    Parameters
    ----------
    A, G, Q : ndarray
        The equation ``A^T X + X A - X G X + Q = 0`` (``G``, ``Q`` symmetric).
    X : ndarray
        The solution to refine.
    steps : int
        Most Newton-Kleinman steps.
    target : float
        No (further) step once the relative residual is below this.

    Returns
    -------
    X : ndarray
        The refined (symmetric) solution.
    reason : str or None
        None if it is accurate, positive semidefinite and stabilising; else why not.
    """
    if not np.all(np.isfinite(X)):
        return X, "the solution is not finite"
    X = 0.5 * (X + X.T)
    res = riccati_residual(A, G, Q, X)
    for _ in range(steps):
        if res < target:
            break
        R = A.T @ X + X @ A - X @ G @ X + Q
        try:
            with np.errstate(all="ignore"), collecting():  # a failure shows in the residual
                step = ContinuousLyapunov((A - G @ X).T).solve(-R)  # solve_continuous_lyapunov's numbers
        except (np.linalg.LinAlgError, ValueError):
            break
        candidate = X + 0.5 * (step + step.T)
        new = riccati_residual(A, G, Q, candidate) if np.all(np.isfinite(candidate)) else np.inf
        if not new < res:
            break
        X, res = candidate, new
    if res > RICCATI_TOLERANCE:
        return X, f"relative residual {res:.3g} exceeds {RICCATI_TOLERANCE:g}"
    ev = np.linalg.eigvalsh(X)
    if ev.size and ev[0] < -1e-8 * max(1.0, abs(ev[-1])):
        return X, f"the solution is not positive semidefinite (eigenvalue {ev[0]:.3g})"
    poles = np.linalg.eigvals(A - G @ X)
    if poles.size and np.max(poles.real) >= -1e-13 * max(1.0, float(np.max(np.abs(poles)))):
        worst = poles[np.argmax(poles.real)]
        return X, f"the solution is not stabilising (closed-loop eigenvalue {worst.real:.4g}{worst.imag:+.4g}j)"
    return X, None


def stabilising_pair(A, G, Q):
    """Candidate stabilising solutions of a Riccati equation and its dual, from one Hamiltonian.

    Parameters
    ----------
    A, G, Q : ndarray
        ``n x n``, ``G`` and ``Q`` symmetric positive semidefinite.

    Returns
    -------
    X, Z : ndarray or None
        ``A^T X + X A - X G X + Q = 0`` with ``A - G X`` stable and
        ``A Z + Z A^T - Z Q Z + G = 0`` with ``A - Z Q`` stable, unchecked
        (pass each through :func:`refine_riccati`); None if the eigenvalues of
        the Hamiltonian do not split ``n`` / ``n`` about the imaginary axis, one
        lies on it to rounding (``|Re| <= sqrt(eps) ||H||_1``), or an eigenvector
        block is singular.

    Notes
    -----
    ``H = [[A, -G], [-Q, -A^T]]`` has the stable invariant subspace
    ``range [I; X]`` and the antistable one ``range [-Z; I]`` (substitute either
    in ``H U = U M``). Both come from one eigendecomposition ``H V = V diag(lam)``:
    ``X = V2s V1s^-1`` and ``Z = -V1a V2a^-1`` for the eigenvectors ``V_s`` (``V_a``)
    of the eigenvalues left (right) of the axis, split into halves 1 and 2.
    The eigenvector bases are less well conditioned than Schur vectors, hence
    the residual check and Newton steps that follow.
    """
    n = A.shape[0]
    H = np.block([[A, -G], [-Q, -A.T]])
    try:
        lam, V = scipy.linalg.eig(H, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None, None
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(V))):
        return None, None
    left = lam.real < 0
    # sqrt(eps): a defective eigenvalue on the axis splits by about that much
    axis = np.abs(lam.real) <= np.sqrt(np.finfo(float).eps) * max(np.linalg.norm(H, 1), np.finfo(float).tiny)
    if np.count_nonzero(left) != n or np.any(axis):
        return None, None
    Vs, Va = V[:, left], V[:, ~left]
    # singular or ill conditioned (rcond below eps, where scipy.linalg.solve would warn): no candidate
    first = conditioned_lu(Vs[:n].T, 1.0 / np.finfo(float).eps)
    second = conditioned_lu(Va[n:].T, 1.0 / np.finfo(float).eps)
    if first is None or second is None:
        return None, None
    X = scipy.linalg.lu_solve(first[0], Vs[n:].T, check_finite=False).T
    Z = -scipy.linalg.lu_solve(second[0], Va[:n].T, check_finite=False).T
    X, Z = X.real, Z.real
    return 0.5 * (X + X.T), 0.5 * (Z + Z.T)


def check_stabilisable(A, B, what: str, words: tuple[str, str]):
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
                f"the shaped plant W2 G W1 is not {what}: its mode at {format_eigenvalues([lam])} is {words[0]} the "
                f"{words[1]} (loop shaping needs a stabilisable and detectable shaped plant)")


def solve_are(A, B, C, name: str):
    """Stabilising solution of ``A^T X + X A - X B B^T X + C^T C = 0``, checked."""
    import control as ct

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


def inverse_sqrt(S):
    """``S^(-1/2)`` of a symmetric positive definite matrix."""
    w, U = np.linalg.eigh(S)
    return (U / np.sqrt(w)) @ U.T


def psd_sqrt(Z, floor=0.0):
    """The principal (symmetric) square root of a symmetric positive semidefinite matrix.

    Its eigenvalues are first lowered by ``floor`` and clipped at zero
    (``floor = 0``: negative rounding clipped). Unique, and continuous in ``Z``.
    """
    if not Z.size:
        return np.zeros_like(Z)
    w, U = np.linalg.eigh(0.5 * (Z + Z.T))
    return (U * np.sqrt(np.clip(w - floor, 0.0, None))) @ U.T


def ncf_riccati(A, B, C, D):
    """The control and filter Riccati solutions ``X``, ``Z`` of a normalised coprime factorisation.

    Of the system ``(A, B, C, D)`` (the shaped plant of loop shaping, or a plant whose graph
    symbol the gap metric needs): both from one eigendecomposition of the control
    Hamiltonian, each refined and checked; Schur solvers for an equation whose candidate fails.
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 0))
    S = np.eye(m) + D.T @ D
    R = np.eye(p) + D @ D.T
    Ar = A - B @ np.linalg.solve(S, D.T @ C)
    Br = B @ inverse_sqrt(S)
    Cr = inverse_sqrt(R) @ C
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
            X = solve_are(Ar, Br, Cr, "control")
        except NumericalError:
            check_stabilisable(Ar, Br, "stabilisable", ("uncontrollable from", "inputs"))
            raise
    if Z is None:
        try:
            Z = solve_are(Ar.T, Cr.T, Br.T, "filter")
        except NumericalError:
            check_stabilisable(Ar.T, Cr.T, "detectable", ("unobservable at", "outputs"))
            raise
    return X, Z


#: Relative Riccati residual below which no Newton step is taken (accepted up to
#: :data:`~sawblade.control.riccati.RICCATI_TOLERANCE`).



def refined_riccati(A, G, Q, X, name):
    """A refined and checked Riccati solution (:func:`refine_riccati`)."""
    X, reason = refine_riccati(A, G, Q, np.asarray(X, dtype=float))
    if reason is not None:
        raise NumericalError(f"the {name} Riccati equation has no accurate stabilising solution: {reason}")
    return X
