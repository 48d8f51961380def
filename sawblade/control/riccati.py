"""Continuous algebraic Riccati equations: residuals and Newton refinement.

``A^T X + X A - X G X + Q = 0`` with ``G = B R^-1 B^T``. Schur solvers lose
accuracy on blade models (frequencies of 1e2-1e4 rad/s, small gains), so every
solution is polished by Newton-Kleinman steps and checked: relative residual,
positive semidefiniteness and a stabilising closed loop ``A - G X``.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

__all__ = ["RICCATI_TOLERANCE", "riccati_residual", "refine_riccati"]

#: largest accepted relative residual
RICCATI_TOLERANCE = 1e-8


def riccati_residual(A, G, Q, X):
    """Relative residual ``|A^T X + X A - X G X + Q| / (2|A^T X| + |X G X| + |Q|)``."""
    R = A.T @ X + X @ A - X @ G @ X + Q
    size = 2 * np.linalg.norm(A.T @ X) + np.linalg.norm(X @ G @ X) + np.linalg.norm(Q)
    return float(np.linalg.norm(R) / max(size, np.finfo(float).tiny))


def refine_riccati(A, G, Q, X, steps=4):
    """Newton steps on a Riccati solution, then the checks.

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
        if res < 1e-14:
            break
        R = A.T @ X + X @ A - X @ G @ X + Q
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # a failure shows in the residual
                step = scipy.linalg.solve_continuous_lyapunov((A - G @ X).T, -R)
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
