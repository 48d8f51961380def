"""The standard problem: its checks and weight matrices.

The partition of a generalised plant is :func:`sawblade.lti.loops.partition`, here too.
"""

from __future__ import annotations

import numpy as np

from ..bounds import brief
from ..errors import StudyError
from ..lti.loops import partition
from ..lti.stability import pbh_test

__all__ = ["weight_matrix", "partition", "check_standard"]


def weight_matrix(value, size, name, positive):
    """A scalar, vector (diagonal) or matrix weight as a symmetric ``size x size`` matrix."""
    try:
        M = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StudyError(f"{name} = {brief(value)}: expected a number, {size} diagonal entries or a {size} x {size} "
                         "matrix") from None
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


def check_standard(A, B, C, D, nw, nu, nz, ny, what):
    """Rank conditions on D12, D21 and PBH on (A, B2), (C2, A)."""
    D12, D21 = D[:nz, nw:], D[nz:, :nw]
    if np.linalg.matrix_rank(D12) < nu:
        raise StudyError(f"{what}: D12 must have full column rank (every control command needs a weight in z: "
                         f"give a positive control_weight)")
    if np.linalg.matrix_rank(D21) < ny:
        raise StudyError(f"{what}: D21 must have full row rank (every measurement needs noise in w: give a "
                         f"positive sensor_noise)")
    pbh_test(A, B[:, nw:], columns=True, region="closed right half plane",
         failure="the plant is not stabilisable: {mode} is uncontrollable from the actuators ({test})")
    pbh_test(A, C[nz:], columns=False, region="closed right half plane",
         failure="the plant is not detectable: {mode} is unobservable from the sensors ({test})")
