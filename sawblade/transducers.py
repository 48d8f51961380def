"""Actuators and sensors: electromagnets, actuator dynamics, sensor filters (thesis chapter 4).

An attractive E-core electromagnet pulls with ``F = k_m (i / g)^2``. A
differential pair (one magnet each side of the blade, currents ``i0 +- i``,
gaps ``g0 -+ w``) gives the net force

    F(i, w) = k_m [ (i0 + i)^2 / (g0 - w)^2 - (i0 - i)^2 / (g0 + w)^2 ]

which, linearised about ``i = w = 0``, is ``F = k_i i + k_w w`` with
``k_i = 4 k_m i0 / g0^2`` and ``k_w = 4 k_m i0^2 / g0^3``: a current gain and a
*negative* stiffness (the force grows towards the magnet) that must enter the
blade's ``K``. A single magnet gives half of each. A coil driven by a voltage
obeys ``L di/dt + R i + k_i w_t = v`` (the back-EMF constant equals the force
constant by energy conservation).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["electromagnet_force", "linearise_electromagnet", "actuator_dynamics", "sensor_dynamics"]


def electromagnet_force(current, deflection, force_constant, bias_current, gap, arrangement="differential"):
    """Nonlinear magnet force on the blade [N], positive towards ``+w``.

    Parameters
    ----------
    current : float or ndarray
        Control current i about the bias [A].
    deflection : float or ndarray
        Blade deflection w at the magnet [m] (towards the ``+w`` magnet).
    force_constant : float
        k_m [N m^2 / A^2].
    bias_current : float
        i0 [A].
    gap : float
        g0 [m].
    arrangement : {"differential", "single"}
        A pair of opposed magnets or one magnet on the ``+w`` side (whose bias
        force ``k_m i0^2 / g0^2`` is included).
    """
    i = np.asarray(current, dtype=float)
    w = np.asarray(deflection, dtype=float)
    pull = force_constant * (bias_current + i) ** 2 / (gap - w) ** 2
    if arrangement == "single":
        return pull
    return pull - force_constant * (bias_current - i) ** 2 / (gap + w) ** 2


def linearise_electromagnet(force_constant, bias_current, gap, arrangement="differential"):
    """Current gain and negative stiffness of the linearised magnet.

    Returns
    -------
    current_gain : float
        ``k_i = dF/di`` [N/A]: ``4 k_m i0 / g0^2`` (differential), half for one magnet.
    negative_stiffness : float
        ``k_w = dF/dw`` [N/m]: ``4 k_m i0^2 / g0^3`` (differential), half for one
        magnet. It enters the stiffness matrix as ``-k_w phi(x_a) phi(x_a)^T``.
    """
    factor = 4.0 if arrangement == "differential" else 2.0
    return (factor * force_constant * bias_current / gap**2,
            factor * force_constant * bias_current**2 / gap**3)


def actuator_dynamics(actuator):
    """State-space matrices of an actuator's electrical or mechanical dynamics.

    Parameters
    ----------
    actuator : Actuator
        The actuator.

    Returns
    -------
    A, B, C, D, E : ndarray
        ``x_a' = A x_a + B u + E v_a``, ``F = C x_a + D u`` with ``u`` the command
        (N, A or V) and ``v_a`` the blade velocity at the actuator [m/s] (only a
        voltage-driven magnet has ``E != 0``: its back-EMF). Zero-state blocks
        for an ideal force or an ideal current driver.
    """
    empty = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)))
    if actuator.model == "force":
        return (*empty, np.ones((1, 1)), np.zeros((0, 1)))
    if actuator.model == "second_order":
        w, z = actuator.natural_frequency, actuator.damping_ratio
        A = np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]])
        return A, np.array([[0.0], [w * w]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)), np.zeros((2, 1))
    k_i, _ = linearise_electromagnet(actuator.force_constant, actuator.bias_current, actuator.gap,
                                     actuator.arrangement)
    if actuator.drive == "voltage":
        L, R = actuator.inductance, actuator.resistance
        return (np.array([[-R / L]]), np.array([[1.0 / L]]), np.array([[k_i]]), np.zeros((1, 1)),
                np.array([[-k_i / L]]))
    if math.isinf(actuator.bandwidth):
        return (*empty, np.array([[k_i]]), np.zeros((0, 1)))
    wc = actuator.bandwidth
    return np.array([[-wc]]), np.array([[wc]]), np.array([[k_i]]), np.zeros((1, 1)), np.zeros((1, 1))


def sensor_dynamics(sensor):
    """First-order sensor filter ``gain * w_s / (s + w_s)`` as ``(A, B, C, D)``.

    An infinite bandwidth gives the static gain (no state).
    """
    if math.isinf(sensor.bandwidth):
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[sensor.gain]])
    ws = sensor.bandwidth
    return np.array([[-ws]]), np.array([[ws]]), np.array([[sensor.gain]]), np.zeros((1, 1))
