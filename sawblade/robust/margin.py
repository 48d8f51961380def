"""The generalised stability margin ``b(P, K)`` and the robust stability test ``delta_nu(P0, P) < b(P0, K)``.

Plants and controllers are python-control systems (continuous time); frequencies in rad/s.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import NumericalError
from ..lti.frequency import sigma_max
from ..lti.loops import loop_matrices
from ..lti.norms import hinf_norm_matrices
from .nugap import nugap

__all__ = ["loop_sigma", "stability_margin", "RobustStability", "robustly_stable"]


def loop_sigma(Pw, Kw, sign=-1):
    """``sigma_max`` of the map ``[w1; w2] -> [y; u]`` of :func:`stability_margin` at each frequency.

    Parameters
    ----------
    Pw : ndarray, shape (N, p, m)
        Plant frequency response.
    Kw : ndarray, shape (N, m, p)
        Controller frequency response.
    sign : {-1, +1}
        ``u = sign K y``.

    Returns
    -------
    ndarray, shape (N,)
        ``sigma_max([P; I] (I - sign K P)^-1 [sign K, I])`` in the loop
        ``y = P (u + w2) + w1``; SISO: ``sqrt((1 + |P|^2)(1 + |K|^2)) / |1 - sign K P|``.
    """
    Pw, Kw = np.asarray(Pw), np.asarray(Kw)
    N, p, m = Pw.shape
    if p == 1 and m == 1:
        P, K = Pw[:, 0, 0], Kw[:, 0, 0]
        return np.sqrt((1.0 + np.abs(P) ** 2) * (1.0 + np.abs(K) ** 2)) / np.abs(1.0 - sign * K * P)
    # y = (I - sign P K)^-1 (w1 + P w2), u = sign K y
    S = np.linalg.inv(np.eye(p)[None] - sign * Pw @ Kw)
    Y = np.concatenate([S, S @ Pw], axis=2)                 # (N, p, p + m)
    U = sign * Kw @ Y                                       # (N, m, p + m)
    return sigma_max(np.concatenate([Y, U], axis=1))


def stability_margin(P, K, sign=-1):
    """Generalised stability margin ``b(P, K)`` of a feedback loop, in ``[0, 1]``.

    Parameters
    ----------
    P : control.StateSpace or control.TransferFunction
        Plant, ``m`` inputs (actuator commands) and ``p`` outputs (measurements).
    K : control.StateSpace or control.TransferFunction
        Controller, ``p`` inputs and ``m`` outputs.
    sign : {-1, +1}
        Feedback sign: ``-1`` (default) is negative feedback ``u = -K y``, the
        convention of every controller in :mod:`sawblade.control`; ``+1`` is
        ``u = +K y``.

    Returns
    -------
    float
        ``b(P, K) = 1 / || [I; K] (I - sign P K)^-1 [I, P] ||_inf`` if the loop is
        internally stable, else 0.0 (also for an ill-posed loop, ``I - sign D_P D_K``
        singular).

    Notes
    -----
    With loop inputs ``w1`` (added to the measurement) and ``w2`` (added to the
    plant input), ``y = P (u + w2) + w1`` and ``u = sign K y`` give

        [y; u] = [I; sign K] (I - sign P K)^-1 [I, P] [w1; w2],

    whose norm is that of ``[I; K] (I - sign P K)^-1 [I, P]`` (flipping the sign
    of an output is unitary). Internal stability is read from the poles of this
    map's realization with the states of both ``P`` and ``K`` (so hidden unstable
    modes count), and the norm is computed by :func:`hinf_norm`. For SISO loops
    ``b(P, K) = inf_omega kappa(P(j omega), -sign/K(j omega))`` with ``kappa``
    the chordal distance, and ``b(P, K) = b(K, P)``. A controller stabilises every
    plant ``P1`` with ``delta_nu(P, P1) < b(P, K)`` (Vinnicombe 2001, see
    :func:`nugap`); ``b(P, K) <= 1 / gamma`` is what Glover-McFarlane loop shaping
    guarantees (McFarlane & Glover 1990).

    Examples
    --------
    Vinnicombe's example: ``P = 4 / (s - 0.001)`` with ``K = 1`` and ``K = 10``.

    >>> import control as ct, sawblade as sb
    >>> P = ct.tf([4.0], [1.0, -0.001])
    >>> round(sb.stability_margin(P, ct.tf(1.0, 1.0)), 4), round(sb.stability_margin(P, ct.tf(10.0, 1.0)), 4)
    (0.7069, 0.0995)
    """
    try:
        loop = loop_matrices(P, K, sign)
    except NumericalError:  # ill posed: I - sign D_P D_K singular
        return 0.0
    norm, _ = hinf_norm_matrices(*loop)
    if not np.isfinite(norm) or norm <= 0:
        return 0.0
    return float(min(1.0, 1.0 / norm))


class RobustStability(NamedTuple):
    """Outcome of :func:`robustly_stable`."""

    robust: bool
    """``gap < margin``: ``K`` is guaranteed to stabilise ``P``."""
    gap: float
    """``delta_nu(P0, P)``."""
    margin: float
    """``b(P0, K)``."""


def robustly_stable(P0, P, K, sign=-1):
    """The nu-gap robust stability test ``delta_nu(P0, P) < b(P0, K)``.

    Parameters
    ----------
    P0 : control.StateSpace or control.TransferFunction
        Nominal plant (the design model).
    P : control.StateSpace or control.TransferFunction
        Perturbed plant (another operating point, a refined model).
    K : control.StateSpace or control.TransferFunction
        Controller.
    sign : {-1, +1}
        Feedback sign, ``-1`` for ``u = -K y`` (default), ``+1`` for ``u = +K y``.

    Returns
    -------
    RobustStability
        A named tuple ``(robust, gap, margin)``: ``robust`` is ``gap < margin`` with
        ``gap = delta_nu(P0, P)`` (:func:`nugap`) and ``margin = b(P0, K)``
        (:func:`stability_margin`). ``robust`` True guarantees that ``K`` stabilises
        ``P`` (Vinnicombe 2001); False guarantees nothing either way.

    Examples
    --------
    >>> import control as ct
    >>> from sawblade.robust import robustly_stable
    >>> res = robustly_stable(ct.tf(4, [1, -0.001]), ct.tf(4.2, [1, -0.002]), ct.tf(1, 1))
    >>> res.robust, round(res.gap, 4), round(res.margin, 4)
    (True, 0.0244, 0.7069)
    """
    margin = stability_margin(P0, K, sign=sign)
    gap = nugap(P0, P)
    return RobustStability(bool(gap < margin), gap, margin)
