"""Closed loops: one builder for every interconnection of a plant and a controller.

Sign convention: ``u = sign K y``; ``sign = -1`` (the default everywhere) is
negative feedback, ``u = -K y``.
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalError, StudyError
from .cache import eigenvalues
from .statespace import block_diagonal, matrices, statespace

__all__ = ["feedback_sign", "partition", "lft_matrices", "lower_lft", "closed_loop_poles", "loop_matrices"]

#: what a generalised plant carries beside its system: the sizes of ``w``, ``u``, ``z`` and ``y``
_SIZES = ("exogenous", "controls", "performance", "measurements")


def feedback_sign(sign):
    """``sign`` as a float, if it is -1 (``u = -K y``) or +1 (``u = +K y``).

    Raises
    ------
    StudyError
        For any other value (``True``, ``0``, ``2``, ``'-'``, NaN), naming it.
    """
    if isinstance(sign, (bool, np.bool_)) or not isinstance(sign, (int, float, np.integer, np.floating)) \
            or sign not in (-1, 1):
        raise StudyError(f"sign = {sign!r}: must be -1 (u = -K y) or +1 (u = +K y)")
    return float(sign)


def lft_matrices(A, B, C, D, nw, nz, K, sign):
    """Matrices of the lower LFT of ``(A, B, C, D)`` (inputs ``[w; u]``, outputs ``[z; y]``) with ``u = sign K y``.

    The one loop builder: every closed loop in sawblade is made here. ``nw`` and
    ``nz`` are the numbers of exogenous inputs and performance outputs; the
    closed loop's states are the plant's followed by the controller's.

    Raises
    ------
    StudyError
        If ``sign`` is not -1 or +1 (:func:`feedback_sign`), or ``K``'s size does not match the measurements and
        controls.
    NumericalError
        If the loop is ill posed (``I - sign D_K D_22`` singular).
    """
    feedback_sign(sign)
    Ak, Bk, Ck, Dk = matrices(K, "K")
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
    Acl = block_diagonal(A, Ak) + np.vstack([B2 @ Ux, Bk @ Yx])
    Bcl = np.vstack([B1 + B2 @ Uw, Bk @ Yw])
    Ccl = np.hstack([C1, np.zeros((nz, nk))]) + D12 @ Ux
    Dcl = D11 + D12 @ Uw
    return Acl, Bcl, Ccl, Dcl


def partition(GP, name="GP"):
    """``(A, B, C, D, nw, nu, nz, ny)`` of a generalised plant: its matrices and the sizes of ``w, u, z, y``.

    Parameters
    ----------
    GP : sawblade.plant.GeneralizedPlant
        Its ``system`` has inputs ``[w; u]`` and outputs ``[z; y]``.
    name : str
        The argument's name in messages.

    Raises
    ------
    StudyError
        For anything without the sizes of a generalised plant (a bare ``StateSpace``: which inputs are
        controls is not known), sizes that are not non-negative integers, or sizes that do not add up to the
        system's inputs and outputs.
    """
    if not all(hasattr(GP, key) for key in ("system", *_SIZES)):
        raise StudyError(f"{name} must be a GeneralizedPlant (sawblade.generalized_plant(model), or "
                         f"sawblade.plant.GeneralizedPlant(system, exogenous, controls, performance, measurements) "
                         f"for a system with inputs [w; u] and outputs [z; y]); got {type(GP).__name__}")
    sizes = [getattr(GP, key) for key in _SIZES]
    for key, size in zip(_SIZES, sizes):
        if isinstance(size, (bool, np.bool_)) or not isinstance(size, (int, np.integer)) or size < 0:
            raise StudyError(f"{name}.{key} = {size!r}: must be an integer >= 0")
    A, B, C, D = matrices(GP.system, "the generalised plant")
    nw, nu, nz, ny = (int(size) for size in sizes)
    if B.shape[1] != nw + nu or C.shape[0] != nz + ny:
        raise StudyError(f"the generalised plant has {B.shape[1]} inputs and {C.shape[0]} outputs, not "
                         f"{nw} + {nu} and {nz} + {ny}")
    return A, B, C, D, nw, nu, nz, ny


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
    A, B, C, D, nw, _, nz, _ = partition(GP)
    return statespace(*lft_matrices(A, B, C, D, nw, nz, K, sign))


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
    A, B, C, D = matrices(P, "P")
    Acl = lft_matrices(A, B, C, D, 0, 0, K, sign)[0]
    poles = eigenvalues(Acl)     # (computed once for a loop asked about again: its design, then its margins)
    return poles[np.argsort(np.abs(poles), kind="stable")]


def loop_matrices(P, K, sign=-1):
    """State space of the four-block loop ``[w1; w2] -> [y; u]`` for ``y = P (u + w2) + w1``, ``u = sign K y``.

    Its H-infinity norm is ``1 / b(P, K)``; built by :func:`lft_matrices`.

    Raises
    ------
    StudyError
        If ``K`` is not ``m x p`` for a ``p x m`` plant.
    NumericalError
        If the loop is ill posed.
    """
    Ap, Bp, Cp, Dp = matrices(P, "P")
    Dk = matrices(K, "K")[3]
    p, m = Dp.shape
    if Dk.shape != (m, p):
        raise StudyError(f"K must have {p} inputs and {m} outputs for a plant with {m} inputs and {p} outputs; "
                         f"it has {Dk.shape[1]} and {Dk.shape[0]}")
    n = Ap.shape[0]
    # exogenous [w1; w2], control u; performance [y; u], measurement y
    B = np.hstack([np.zeros((n, p)), Bp, Bp])
    C = np.vstack([Cp, np.zeros((m, n)), Cp])
    D = np.block([[np.eye(p), Dp, Dp], [np.zeros((m, p + m)), np.eye(m)], [np.eye(p), Dp, Dp]])
    return lft_matrices(Ap, B, C, D, p + m, p + m, K, sign)
