"""Actuators and sensors: electromagnets, actuator dynamics, sensor filters (thesis chapter 4).

An attractive E-core electromagnet pulls with ``F = k_m (i / g)^2``. A
differential pair (one magnet each side of the blade, currents ``i0 +- i``,
gaps ``g0 -+ w``) gives the net force

    F(i, w) = k_m [ (i0 + i)^2 / (g0 - w)^2 - (i0 - i)^2 / (g0 + w)^2 ]

which, linearised about ``i = w = 0``, is ``F = k_i i + k_w w`` with
``k_i = 4 k_m i0 / g0^2`` and ``k_w = 4 k_m i0^2 / g0^3``: a current gain and a
*negative* stiffness (the force grows towards the magnet) that must enter the
blade's ``K``. A single magnet gives half of each.

Voltage drive and back-EMF
--------------------------
The force law is that of a co-energy ``W' = k_m i^2 / g``: a coil's flux
linkage is ``lambda = dW'/di = 2 k_m i / g``, so its inductance (that of the
air gap, the same idealisation as the force law: no leakage, no iron
reluctance) is ``L_coil = 2 k_m / g0`` and, linearised, a magnet whose gap
closes with ``w`` induces ``(2 k_m i0 / g0^2) w_t``. The model's circuit is

    L di/dt + R i + k_e w_t = v,    k_e = k_i,

the circuit the command voltage ``v`` drives: **one coil** for a single
magnet (``k_e = 2 k_m i0 / g0^2 = k_i``), and **both coils in series** for a
differential pair (the control current ``+i`` in one, ``-i`` in the other:
``v = v_1 - v_2``, the two back-EMFs add to ``4 k_m i0 / g0^2 = k_i``, and
``L = 2 L_coil``, ``R = 2 R_coil``). ``k_e = k_i`` is energy conservation
(``v i`` contains ``k_i w_t i = F w_t``, the mechanical power). So for a
pair, ``inductance`` and ``resistance`` are those of the series circuit;
entering one coil's values with the same equation would double the back-EMF
relative to that coil's own voltage (``L_coil di/dt + R_coil i +
(k_i / 2) w_t = v / 2``). The default ``inductance`` is the gap inductance
of that circuit, :func:`gap_inductance`: ``2 k_m / g0`` for one magnet,
``4 k_m / g0`` for a pair in series (the rig's ``k_m = 3e-6 N m^2/A^2``,
``g0 = 3 mm``: 2 mH per coil, 4 mH for the pair).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["electromagnet_force", "linearise_electromagnet", "gap_inductance", "actuator_dynamics", "sensor_dynamics",
           "actuator_parameters"]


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
    gains = (factor * force_constant * bias_current / gap**2, factor * force_constant * bias_current**2 / gap**3)
    if not all(math.isfinite(g) for g in gains):
        raise OverflowError("the linearised electromagnet's current gain or stiffness is not finite")
    return gains


def gap_inductance(force_constant, gap, arrangement="differential"):
    """Inductance [H] of the circuit a voltage drives, from the force law ``F = k_m (i / g)^2``.

    ``2 k_m / g0`` per coil (the air gap's: ``lambda = 2 k_m i / g``); a
    differential pair's two coils in series: ``4 k_m / g0``. With this ``L``
    the back-EMF constant of the circuit is ``k_i`` (module notes).
    """
    per_coil = 2.0 * force_constant / gap
    return 2.0 * per_coil if arrangement == "differential" else per_coil


def actuator_parameters(actuator):
    """The actuator model and its parameters as ``(quantity, value)`` rows (SI), for reports.

    An electromagnet's rows include its linearisation (``k_i``, ``k_w``) and,
    voltage-driven, the circuit (``L``, ``R``, ``k_e = k_i``) with what it
    describes (one coil, or a differential pair's two coils in series).
    """
    rows = [("model", actuator.model)]
    if actuator.model == "second_order":
        rows += [("natural frequency [rad/s]", float(actuator.natural_frequency)),
                 ("damping ratio", float(actuator.damping_ratio))]
    if actuator.model != "electromagnet":
        return rows
    k_i, k_w = linearise_electromagnet(actuator.force_constant, actuator.bias_current, actuator.gap,
                                       actuator.arrangement)
    rows += [("arrangement", actuator.arrangement), ("force constant k_m [N m^2/A^2]", float(actuator.force_constant)),
             ("bias current i0 [A]", float(actuator.bias_current)), ("gap g0 [m]", float(actuator.gap)),
             ("current gain k_i [N/A]", float(k_i)), ("negative stiffness k_w [N/m]", float(k_w)),
             ("drive", actuator.drive)]
    if actuator.drive == "current":
        rows.append(("driver bandwidth [rad/s]", float(actuator.bandwidth)))
        return rows
    circuit = "both coils in series" if actuator.arrangement == "differential" else "one coil"
    rows += [(f"inductance L [H] ({circuit})", float(actuator.inductance)),
             (f"resistance R [Ohm] ({circuit})", float(actuator.resistance)),
             ("back-EMF constant k_e = k_i [V s/m]", float(k_i))]
    return rows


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
