"""Rate (velocity) feedback with a second-order roll-off (MODEL.md section 4).

For position sensors

    K(s) = g s w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2),

for velocity sensors ``K(s) = g w_r^2 / (s^2 + 2 zeta_r w_r s + w_r^2)``. With a
collocated pair whose command pushes towards ``+w`` and whose output grows with
``+w``, ``u = -K y`` is a viscous damper of ``g`` (times the transducer gains)
below ``w_r``; the roll-off keeps ``K`` proper and limits the high-frequency
noise gain that pure rate feedback amplifies.
"""

from __future__ import annotations

import math

import numpy as np

from ..bounds import brief
from ..errors import StudyError
from ..lti.statespace import matrices, statespace

__all__ = ["rate_feedback"]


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
    A, B, C, D = matrices(P, "P")
    m, p = B.shape[1], C.shape[0]
    if m != p or m == 0:
        raise StudyError(f"rate feedback pairs actuator k with sensor k: it needs as many sensors as actuators "
                         f"(the plant has {m} inputs and {p} outputs)")
    try:
        gains = np.broadcast_to(np.asarray(gain, dtype=float), (m,))
    except (TypeError, ValueError):
        raise StudyError(f"gain = {brief(gain)}: expected one number or {m} (one per actuator-sensor pair)") from None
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
    return statespace(Ak, Bk, Ck, np.zeros((m, m)))
