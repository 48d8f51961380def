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
``W1`` (``m x m``) and a postcompensator ``W2`` (``p x p``), both proper and
minimum phase, with poles in the closed left half plane (an integrator ``k (s + a) / s``
gives integral action): ``G_s = W2 G W1 = (A, B, C, D)``.  With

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
from dataclasses import dataclass

import control as ct
import numpy as np

from ..errors import NumericalError, SawbladeWarning, StudyError, warn
from ..lti.loops import loop_matrices
from ..lti.riccati import ncf_riccati, psd_sqrt
from ..lti.scaling import modal_scaled
from ..lti.stability import is_stable, on_or_right_of_axis, right_of_axis
from ..lti.statespace import as_statespace, evaluate, format_eigenvalues, matrices, norm1, static_gain
from ..robust.margin import stability_margin

__all__ = ["loopshape", "LoopShapingResult", "check_weight"]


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
    transform : numpy.ndarray
        ``T`` with ``x = T x_s``: from the coordinates of ``Gs`` (and of
        ``K_inf``, whose state estimates ``-x_s``) to those of the realisation
        ``W2 G W1`` as given.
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
    transform: np.ndarray = None

    @property
    def order(self) -> int:
        """Number of states of ``K``."""
        return int(self.K.nstates)

    def __repr__(self) -> str:
        return (f"LoopShapingResult(order={self.order}, gamma={self.gamma:.6g}, "
                f"gamma_min={self.gamma_min:.6g}, margin={self.margin:.6g}, stable={self.stable})")


# ----------------------------------------------------------------------------------------------
# Systems and weights


def check_weight(W, name: str, size: int, side: str) -> ct.StateSpace:
    """A loop-shaping weight as a ``size x size`` system (None: the identity), or StudyError.

    It must be square, proper, of full normal rank, with no pole right of the
    imaginary axis and minimum phase; ``side`` names what it multiplies
    (``"inputs"`` or ``"outputs"``) in messages.
    """
    if W is None:
        return static_gain(np.eye(size))
    W = as_statespace(W, name)
    if W.ninputs != W.noutputs:
        raise StudyError(f"{name} must be square ({size} x {size}); it has {W.noutputs} outputs and "
                         f"{W.ninputs} inputs")
    if W.ninputs != size:
        raise StudyError(f"{name} must be {size} x {size} to match the {size} {side} of G; it is "
                         f"{W.ninputs} x {W.ninputs}")
    A, B, C, D = matrices(W)
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0)
    bad = poles[right_of_axis(poles, norm1(A))]
    if bad.size:
        raise StudyError(
            f"{name} has unstable pole(s) at {format_eigenvalues(bad)}; loop-shaping weights may have poles on the "
            f"imaginary axis (integral action, k (s + a) / s) but none in the right half plane")
    # normal rank: W(s0) must be invertible at a generic point
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    s0 = scale * (0.7071 + 0.9173j)
    W0 = evaluate(A, B, C, D, s0)
    if np.linalg.matrix_rank(W0, tol=1e-12 * max(1.0, np.linalg.norm(W0, 2))) < size:
        raise StudyError(f"{name} is singular (not of full normal rank); loop-shaping weights must be invertible")
    if A.size:
        zeros = np.asarray(W.zeros(), dtype=complex)
        zeros = zeros[np.isfinite(zeros)]
        bad = zeros[on_or_right_of_axis(zeros)]
        if bad.size:
            raise StudyError(
                f"{name} is not minimum phase: zero(s) at {format_eigenvalues(bad)}; loop-shaping weights must be stable and "
                f"minimum phase")
    return W


# ----------------------------------------------------------------------------------------------
# Realisation conditioning


# ----------------------------------------------------------------------------------------------
# Riccati equations


def _spectral_radius_xz(X, Z) -> float:
    if X.size == 0:
        return 0.0
    Zh = psd_sqrt(Z)
    ev = np.linalg.eigvalsh(Zh @ (0.5 * (X + X.T)) @ Zh)
    return float(max(ev[-1], 0.0))


# ----------------------------------------------------------------------------------------------
# Closed loops and norms


def _margin_and_poles(P, K):
    """``b(P, K)`` for ``u = -K y`` (0 if unstable), the closed-loop poles (None when stable) and stability.

    The margin is :func:`sawblade.robust.stability_margin`, which reads internal
    stability from the poles itself; they are only computed here when it returns 0.
    """
    margin = float(stability_margin(P, K, sign=-1))
    if margin > 0:
        return margin, None, True
    Acl = loop_matrices(P, K, -1)[0]
    poles = np.linalg.eigvals(Acl) if Acl.size else np.zeros(0, dtype=complex)
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    return 0.0, poles, is_stable(poles)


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
        Both weights must be proper and minimum phase, with no pole in the open right half plane:
        poles on the imaginary axis (integral action, ``k (s + a) / s``) are accepted where the
        shaped plant stays stabilisable and detectable, and the controller then holds them.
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

    G = as_statespace(G, "G")
    p, m = G.noutputs, G.ninputs
    if p == 0 or m == 0:
        raise StudyError(f"G must have at least one input and one output; it is {p} x {m}")
    W1 = check_weight(W1, "W1", m, "inputs")
    W2 = check_weight(W2, "W2", p, "outputs")

    A, B, C, D = matrices(W2 * G * W1)
    A, B, C, T = modal_scaled(A, B, C, transform=True)
    Gs = ct.ss(A, B, C, D, 0)
    n = A.shape[0]

    X, Z = ncf_riccati(A, B, C, D)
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
            f"{format_eigenvalues([shaped_poles[np.argmax(shaped_poles.real)]])}); the Riccati solutions are inaccurate")
    if margin < (1.0 - 1e-6) / gamma:
        raise NumericalError(
            f"the central controller achieves b(Gs, K_inf) = {margin:.6g}, below 1/gamma = {1 / gamma:.6g}; the "
            f"Riccati solutions are inaccurate")
    if margin > (1.0 + 1e-6) / gamma_min:
        raise NumericalError(
            f"b(Gs, K_inf) = {margin:.6g} exceeds the optimum 1/gamma_min = {1 / gamma_min:.6g}: gamma_min is wrong")

    K = W1 * K_inf * W2
    Ak, Bk, Ck, Dk = matrices(K)
    K = ct.ss(Ak, Bk, Ck, Dk, 0)
    Acl = loop_matrices(G, K, -1)[0]
    poles = np.linalg.eigvals(Acl) if Acl.size else np.zeros(0, dtype=complex)
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    stable = bool(poles.size == 0 or np.max(poles.real) < 0)
    if not stable:
        warn("the loop of G with K = W1 K_inf W2 is not stable although the shaped loop is; check the "
             "weights for pole-zero cancellations with G", SawbladeWarning, stacklevel=2)
    return LoopShapingResult(K=K, K_inf=K_inf, gamma=gamma, gamma_min=gamma_min, margin=float(margin), W1=W1,
                             W2=W2, Gs=Gs, closed_loop_poles=poles, stable=stable, X=X, Z=Z, factor=factor, transform=T)
