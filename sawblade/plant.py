"""State-space plants for control: actuator and sensor dynamics, generalised plants.

The blade's second-order model (state ``[q, q']``, force inputs) is joined to
each actuator's dynamics (command to force, back-EMF for voltage-driven
magnets) and each sensor's filter (measured quantity to output):

    x = [q, q', x_actuators, x_sensors]

The generalised plant for H2 and H-infinity design adds exogenous inputs
(disturbance forces, sensor noise) and performance outputs (deflections,
blade energy, weighted control effort):

    [z]   [P_zw  P_zu] [w]
    [y] = [P_yw  P_yu] [u]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .bounds import check_flag
from .errors import StudyError
from .lti.statespace import block_diagonal
from .model import check_positions
from .modes import check_model
from .transducers import actuator_dynamics, sensor_dynamics

__all__ = ["plant", "plant_matrices", "GeneralizedPlant", "generalized_plant"]


def _blocks(items):
    """Block-diagonal ``(A, B, C, D)`` of single-input single-output blocks."""
    size = sum(b[0].shape[0] for b in items)
    A = block_diagonal(*[b[0] for b in items]) if size else np.zeros((0, 0))
    B = np.zeros((A.shape[0], len(items)))
    C = np.zeros((len(items), A.shape[0]))
    row = 0
    for k, b in enumerate(items):
        size = b[0].shape[0]
        B[row:row + size, k] = b[1][:, 0]
        C[k, row:row + size] = b[2][0, :]
        row += size
    D = np.diag([float(b[3][0, 0]) for b in items]).reshape(len(items), len(items))
    return A, B, C, D


def plant_matrices(system, actuators, sensors):
    """First-order matrices of blade plus transducers.

    Parameters
    ----------
    system : SecondOrderSystem
        The blade at one parameter point (its ``input_matrix`` columns are the
        actuator points, its output rows the sensor points).
    actuators, sensors : sequence
        The transducers, in the order of those columns and rows.

    Returns
    -------
    A, B, C, D : ndarray
        From the actuator commands (N, A or V) to the sensor outputs.
    states : list of str
        State names.
    """
    A_s, B_s, C_s, _ = system.state_matrices()
    n = system.size
    act = [actuator_dynamics(a) for a in actuators]
    sen = [sensor_dynamics(s) for s in sensors]
    A_a, B_a, C_a, D_a = _blocks([a[:4] for a in act])
    E_a = np.zeros((A_a.shape[0], len(actuators)))
    row = 0
    for k, a in enumerate(act):
        size = a[0].shape[0]
        E_a[row:row + size, k] = a[4][:, 0]
        row += size
    A_y, B_y, C_y, D_y = _blocks(sen)
    na, ny_states = A_a.shape[0], A_y.shape[0]
    # blade velocity at each actuator, from q'
    velocity_at = np.hstack([np.zeros((len(actuators), n)), system.input_matrix.T])
    N = 2 * n + na + ny_states
    A = np.zeros((N, N))
    s, a, y = slice(0, 2 * n), slice(2 * n, 2 * n + na), slice(2 * n + na, N)
    A[s, s] = A_s
    A[s, a] = B_s @ C_a
    A[a, s] = E_a @ velocity_at
    A[a, a] = A_a
    A[y, s] = B_y @ C_s
    A[y, y] = A_y
    B = np.zeros((N, len(actuators)))
    B[s] = B_s @ D_a
    B[a] = B_a
    C = np.zeros((len(sensors), N))
    C[:, s] = D_y @ C_s
    C[:, y] = C_y
    D = np.zeros((len(sensors), len(actuators)))
    states = ([f"q{i}" for i in range(n)] + [f"dq{i}" for i in range(n)]
              + [f"actuator{i}" for i in range(na)] + [f"sensor{i}" for i in range(ny_states)])
    return A, B, C, D, states


def _transduced(model):
    """``model`` if it is a parametric model with at least one actuator and one sensor, else a StudyError."""
    if not check_model(model).actuators or not model.sensors:
        raise StudyError("the plant needs at least one actuator and one sensor")
    return model


def plant(model, **parameters):
    """The open-loop plant from actuator commands to sensor outputs.

    Parameters
    ----------
    model : ParametricSystem
        Blade model with actuators and sensors.
    **parameters : float
        Operating point (``speed``, ``tension``...).

    Returns
    -------
    control.StateSpace
        Inputs ``actuator[k]`` (command: N for a force, A for a current-driven
        magnet, V for a voltage-driven one), outputs ``sensor[k]``.
    """
    import control

    A, B, C, D, states = plant_matrices(_transduced(model).at(**parameters), model.actuators, model.sensors)
    return control.ss(A, B, C, D, inputs=[f"actuator[{k}]" for k in range(B.shape[1])],
                      outputs=[f"sensor[{k}]" for k in range(C.shape[0])], states=states)


@dataclass(frozen=True)
class GeneralizedPlant:
    """A generalised plant with its partition.

    Attributes
    ----------
    system : control.StateSpace
        Inputs ``[w; u]``, outputs ``[z; y]``.
    exogenous, controls, performance, measurements : int
        Sizes of ``w``, ``u``, ``z``, ``y``.
    """

    system: object
    exogenous: int
    controls: int
    performance: int
    measurements: int


def _weights(name, value, count, per):
    """``value`` as ``count`` finite, non-negative weights (one, or one per ``per``), else a StudyError."""
    try:
        weights = np.broadcast_to(np.asarray(value, dtype=float), (count,))
    except (TypeError, ValueError):
        raise StudyError(f"{name} = {value!r}: expected one number or {count} (one per {per})") from None
    if not np.all(np.isfinite(weights)) or np.any(weights < 0.0):
        raise StudyError(f"{name} = {value!r}: weights must be finite and >= 0")
    return weights


def generalized_plant(model, disturbances=None, performance=None, control_weight=1.0, noise_weight=None,
                      energy=False, **parameters):
    """The generalised plant for H2 / H-infinity design.

    Parameters
    ----------
    model : ParametricSystem
        Blade model with actuators and sensors (and optionally ``disturbances``).
    disturbances : sequence of positions, optional
        Points of unit disturbance forces [m] (plates: ``(x, y)``); by default the
        model's disturbances, or the actuator points if it has none.
    performance : sequence of positions, optional
        Points whose deflection [m] is a performance output; by default the
        sensor points.
    control_weight : float or sequence
        Weight rho of each control command in ``z`` [1/unit].
    noise_weight : float or sequence, optional
        Weight of the sensor noise inputs (default: the square root of each
        sensor's noise intensity, or 1e-3 of its gain if that is zero).
    energy : bool
        Add ``z_E`` with ``|z_E|^2 = q^T K q + q'^T M q'`` (twice the blade's
        energy) to the performance outputs.
    **parameters : float
        Operating point.

    Returns
    -------
    GeneralizedPlant
    """
    import control

    energy = check_flag("energy", energy)
    system = check_model(model).at(**parameters)
    A0, B0, C0, _, states = plant_matrices(system, model.actuators, model.sensors)
    n = system.size
    N = A0.shape[0]
    points_d = disturbances if disturbances is not None else (
        [d.at for d in getattr(model, "disturbances", ())] or [a.at for a in model.actuators])
    if not len(points_d) and disturbances is None:
        raise StudyError("the generalised plant needs disturbance points: give disturbances (the model has no "
                         "disturbances and no actuators)")
    points_z = performance if performance is not None else [s.at for s in model.sensors]
    phi_d = model.shape_functions(np.array(check_positions("disturbances", points_d, model.blade), dtype=float))
    phi_z = model.shape_functions(np.array(check_positions("performance", points_z, model.blade), dtype=float))
    factor = scipy.linalg.cho_factor(system.mass)
    B_d = np.zeros((N, len(points_d)))
    B_d[n:2 * n] = scipy.linalg.cho_solve(factor, phi_d.T)
    ny, nu = C0.shape[0], B0.shape[1]
    if noise_weight is None:
        noise = [np.sqrt(s.noise) if s.noise > 0 else 1e-3 * abs(s.gain) for s in model.sensors]
    else:
        noise = _weights("noise_weight", noise_weight, ny, "sensor")
    rho = _weights("control_weight", control_weight, nu, "actuator")
    C_z = np.zeros((len(points_z), N))
    C_z[:, :n] = phi_z
    rows = [C_z]
    if energy:
        K = 0.5 * (system.stiffness + system.stiffness.T)
        try:
            Lk = np.linalg.cholesky(K)
        except np.linalg.LinAlgError:
            raise StudyError("energy output: the stiffness is not positive definite at this operating point") from None
        Lm = np.linalg.cholesky(system.mass)
        E = np.zeros((2 * n, N))
        E[:n, :n] = Lk.T
        E[n:, n:2 * n] = Lm.T
        rows.append(E)
    C_z = np.vstack(rows)
    nz_state = C_z.shape[0]
    B = np.hstack([B_d, np.zeros((N, ny)), B0])
    C = np.vstack([C_z, np.zeros((nu, N)), C0])
    D = np.zeros((nz_state + nu + ny, len(points_d) + ny + nu))
    D[nz_state:nz_state + nu, len(points_d) + ny:] = np.diag(rho)
    D[nz_state + nu:, len(points_d):len(points_d) + ny] = np.diag(noise)
    inputs = ([f"disturbance[{k}]" for k in range(len(points_d))] + [f"noise[{k}]" for k in range(ny)]
              + [f"actuator[{k}]" for k in range(nu)])
    outputs = ([f"deflection[{k}]" for k in range(len(points_z))]
               + ([f"energy[{k}]" for k in range(2 * n)] if energy else [])
               + [f"effort[{k}]" for k in range(nu)] + [f"sensor[{k}]" for k in range(ny)])
    P = control.ss(A0, B, C, D, inputs=inputs, outputs=outputs, states=states)
    return GeneralizedPlant(P, len(points_d) + ny, nu, nz_state + nu, ny)
