r"""A plant and controller whose matrices follow a time-varying band speed (MODEL.md section 7).

With ``c = c(t)`` the Ritz model of the band is

    M q'' + (D + c G_1) q' + (K_a + c^2 K_b + c' G_1 / 2) q = B F + Phi_d^T f_d

(``K(c) = K_a + c^2 K_b`` and ``G(c) = c G_1`` from
:meth:`sawblade.model.ParametricSystem.speed_parts`; the acceleration term
``rho A c' G q`` is half the gyroscopic matrix per unit speed, ``G_1 = 2 rho A G``,
times ``q``). Joined to the actuator and sensor dynamics the plant's state matrix
is ``A_p(c, c') = A_0 + c A_1 + c^2 A_2 + c' A_3``, assembled once; a fixed
controller closed by :func:`sawblade.lti.loops.lft_matrices` keeps that form
(the loop builder is affine in the plant's state matrix), a speed-scheduled one
is closed at each speed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..errors import StudyError
from ..lti.loops import lft_matrices
from ..lti.statespace import block_diagonal, matrices
from .responses import response_plant

__all__ = ["SpeedVaryingLoop", "speed_varying_loop"]


@dataclass(frozen=True, eq=False)
class SpeedVaryingLoop:
    """A plant and controller whose state matrix depends on the speed and its rate.

    ``x' = A(c, c') x + B f_d`` and outputs ``[w; u; F_a; w(x_a)] = C(c) x``,
    with ``A(c, c') = A_0 + c A_1 + c^2 A_2 + c' A_3`` (fixed or no controller),
    or the plant's parts closed at each speed with ``controller(c)``.

    Attributes
    ----------
    plant_parts : tuple of ndarray
        ``(A_0, A_1, A_2, A_3)`` of the plant (states ``[q, q', x_a, x_s]``).
    plant : tuple of ndarray
        ``(B, C, D)`` of the plant with inputs ``[f_d; n; u]`` and outputs
        ``[w; u; F_a; y]`` (:func:`sawblade.closedloop.responses.response_plant`).
    exogenous, performance : int
        Sizes of ``[f_d; n]`` and of ``[w; u; F_a]``.
    parts : tuple of ndarray or None
        ``(A_0, A_1, A_2, A_3)`` of the closed loop (None when scheduled).
    B, C : ndarray or None
        The closed loop's disturbance-force columns and output rows (None when scheduled).
    schedule : callable or None
        ``speed -> controller`` (``control.StateSpace`` for ``u = -K y``, of one order).
    blade : int
        Generalised coordinates ``n`` of the blade (the first ``2 n`` states are ``[q, q']``).
    mass, stiffness_parts : ndarray
        ``M`` and ``(K_a, K_b)`` (symmetric parts) for the blade energy.
    channels : dict
        Index arrays (``deflections``, ``commands``, ``forces``, ``actuator_deflections``)
        into the outputs; ``command_units`` and ``current_gains`` per actuator.
    disturbances : int
        Number of disturbance forces ``f_d``.
    kind : str
        ``"open"`` (no controller), ``"closed"`` (fixed controller) or ``"scheduled"``.
    actuator_rows : ndarray
        ``phi(x_a)^T`` on the plant states: the deflection at each actuator [m].
    """

    plant_parts: tuple
    plant: tuple
    exogenous: int
    performance: int
    parts: tuple | None
    B: np.ndarray | None
    C: np.ndarray | None
    schedule: object
    blade: int
    mass: np.ndarray
    stiffness_parts: tuple
    channels: dict
    disturbances: int
    kind: str
    actuator_rows: np.ndarray = field(repr=False, default=None)

    def plant_matrix(self, speed, acceleration=0.0):
        """The plant's state matrix ``A_p(c, c')``."""
        A0, A1, A2, A3 = self.plant_parts
        return A0 + speed * A1 + speed ** 2 * A2 + acceleration * A3

    def matrices(self, speed, acceleration=0.0):
        """``(A, B, C)`` of the loop at a speed [m/s] and acceleration [m/s^2].

        ``B`` has the disturbance-force columns, ``C`` the output rows
        ``[w; u; F_a; w(x_a)]``.
        """
        if self.schedule is None:
            A0, A1, A2, A3 = self.parts
            return A0 + speed * A1 + speed ** 2 * A2 + acceleration * A3, self.B, self.C
        B, C, D = self.plant
        K = self.schedule(float(speed))
        A, Bcl, Ccl, _ = lft_matrices(self.plant_matrix(speed, acceleration), B, C, D, self.exogenous,
                                      self.performance, K, -1)
        rows = np.zeros((self.actuator_rows.shape[0], A.shape[0]))
        rows[:, :self.actuator_rows.shape[1]] = self.actuator_rows
        return A, Bcl[:, :self.disturbances], np.vstack([Ccl, rows])

    def energy(self, speed, states):
        """Blade energy ``1/2 q'^T M q' + 1/2 q^T K(c) q`` [J] of states (rows, or one state)."""
        n = self.blade
        X = np.atleast_2d(states)
        q, v = X[:, :n], X[:, n:2 * n]
        Ka, Kb = self.stiffness_parts
        c2 = np.broadcast_to(np.asarray(speed, dtype=float) ** 2, (X.shape[0],))
        out = 0.5 * (np.einsum("ij,jk,ik->i", v, self.mass, v) + np.einsum("ij,jk,ik->i", q, Ka, q)
                     + c2 * np.einsum("ij,jk,ik->i", q, Kb, q))
        return out if np.ndim(states) > 1 else float(out[0])

    def energy_matrix(self, speed):
        """``W`` with ``E = x_b^T W x_b`` on the blade states ``x_b = [q, q']``."""
        Ka, Kb = self.stiffness_parts
        return 0.5 * block_diagonal(Ka + speed ** 2 * Kb, self.mass)


def speed_varying_loop(model, controller=None, disturbances=None, performance=None, **parameters):
    """The loop of a model (with its transducers) and a controller as a function of speed.

    Parameters
    ----------
    model : ParametricSystem
        Blade model, with the actuators and sensors a controller needs (without
        them: the blade alone, open loop).
    controller : control.StateSpace, callable or None
        ``u = -K y``: a fixed controller (``StateSpace``, ``TransferFunction`` or
        gain matrix), a schedule ``speed -> StateSpace`` (one order for every
        speed, in a realisation that varies smoothly with it), or None (open loop).
    disturbances : sequence of positions, optional
        Disturbance points [m]; default the actuator points.
    performance : sequence of positions, optional
        Points whose deflection is an output [m]; default the sensor points.
    **parameters : float
        The other affine parameters (tension, eta, load magnitudes); not speed.

    Raises
    ------
    StudyError
        If the speed enters the model other than through ``K_a + c^2 K_b`` and
        ``c G_1``, or ``G_1`` is not skew (trial functions not vanishing at the supports).
    """
    import control as ct

    if "speed" in parameters or "operation.speed" in parameters:
        raise StudyError("speed_varying_loop: the speed is the ramp's, not a fixed parameter")
    if "free" in getattr(model, "end_kinds", ()):
        # there the acceleration term rho A c' G q has the non-skew part rho A c' [phi phi^T]_0^l / 2 as well
        raise StudyError("a speed ramp needs trial functions vanishing at both supports: an elastic or free "
                         "[[end]] (w free at the end) is not supported in ramps; pinned and clamped ends are")
    parts = model.speed_parts(**parameters)
    if parts is None:
        raise StudyError("a speed ramp needs the speed to enter only as K_a + c^2 K_b and c G_1 (a term of this model "
                         "depends on it otherwise)")
    K_a, K_b, G_1 = parts
    scale = max(float(np.max(np.abs(G_1))), np.finfo(float).tiny)
    if np.max(np.abs(G_1 + G_1.T)) > 1e-10 * scale:
        raise StudyError("a speed ramp needs a skew gyroscopic matrix (trial functions vanishing at both supports): "
                         "the acceleration term rho A c' G q is then half of it")
    at_rest = {**parameters, "speed": 0.0}
    system = model.at(**at_rest)
    n = system.size
    if disturbances is None:
        disturbances = [a.at for a in model.actuators]
    if controller is not None and (not model.actuators or not model.sensors):
        raise StudyError("a controller needs at least one actuator and one sensor on the blade")
    if not disturbances:
        raise StudyError("a speed ramp simulation needs at least one disturbance force")
    if performance is None and not model.sensors:
        raise StudyError("a speed ramp simulation needs performance points (or a sensor) to record the deflection at")
    augmented, channels = response_plant(model, disturbances, performance, **at_rest)
    A0, B, C, D = matrices(augmented.system)
    N = A0.shape[0]
    factor = scipy.linalg.cho_factor(system.mass)
    blade_parts = []
    for block, column in ((G_1, slice(n, 2 * n)), (K_b, slice(0, n)), (0.5 * G_1, slice(0, n))):
        part = np.zeros((N, N))
        part[n:2 * n, column] = -scipy.linalg.cho_solve(factor, block)
        blade_parts.append(part)
    plant_parts = (A0, *blade_parts)
    nw, nz = augmented.exogenous, augmented.performance
    nu, ny = augmented.controls, augmented.measurements
    nd = len(disturbances)
    actuator_rows = np.hstack([system.input_matrix.T, np.zeros((nu, N - n))])
    channels = dict(channels, actuator_deflections=np.arange(nz, nz + nu))
    common = dict(plant=(B, C, D), exogenous=nw, performance=nz, blade=n, mass=0.5 * (system.mass + system.mass.T),
                  stiffness_parts=(0.5 * (K_a + K_a.T), 0.5 * (K_b + K_b.T)), channels=channels, disturbances=nd,
                  actuator_rows=actuator_rows)
    if controller is not None and callable(controller) and not isinstance(controller, ct.LTI):
        probe = controller(0.0)
        matrices(probe, "the scheduled controller")
        return SpeedVaryingLoop(plant_parts=plant_parts, parts=None, B=None, C=None, schedule=controller,
                                kind="scheduled", **common)
    K = controller if controller is not None else np.zeros((nu, ny))
    if nu == 0:  # the blade alone: nothing to close
        Acl, Bcl, Ccl = A0, B[:, :nw], C[:nz]
    else:
        Acl, Bcl, Ccl, _ = lft_matrices(A0, B, C, D, nw, nz, K, -1)
    M = Acl.shape[0]
    padded = []
    for part in blade_parts:
        big = np.zeros((M, M))
        big[:N, :N] = part
        padded.append(big)
    rows = np.zeros((nu, M))
    rows[:, :N] = actuator_rows
    return SpeedVaryingLoop(plant_parts=plant_parts, parts=(Acl, *padded), B=Bcl[:, :nd], C=np.vstack([Ccl, rows]),
                            schedule=None, kind="open" if controller is None else "closed", **common)
