"""Speed-scheduled controllers judged frozen (certified over the speed range) and along speed ramps.

:func:`certify_schedule` certifies the frozen loop of a
:class:`~sawblade.control.schedule.ScheduledController` at every speed of
an interval, piece by piece between the grid speeds (where the loop's state
matrix is polynomial in the speed); :func:`frozen_peak_gains` and
:func:`compare_controllers` set it against fixed controllers (the best
fixed design, an envelope design): worst frozen peak gain over the speed
range and the deflection along start-up and run-down ramps;
:func:`sampled_loop_check` closes a discretised controller with the
discretised plant at one operating point.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..bounds import check_kind
from ..modes import check_model
from .certify import parameter_interval, state_polynomial
from .guardian import StabilityCertificate, certify_polynomial

__all__ = ["certify_schedule", "frozen_controller", "frozen_peak_gains", "compare_controllers",
           "sampled_loop_check", "SAMPLED_TOLERANCE"]

#: Default relative tolerance of the sampled loop's peak gain against the continuous one (see
#: :func:`sampled_loop_check`).
SAMPLED_TOLERANCE = 0.05


def frozen_controller(K, speed):
    """The controller at a frozen speed: ``K(speed)`` for a schedule, ``K`` itself for a fixed one."""
    return K(float(speed)) if hasattr(K, "breakpoints") else K


def certify_schedule(system, K, interval=None, sign=-1, **fixed):
    """Certify the frozen loop of a speed-scheduled controller at every speed of a closed interval.

    Parameters
    ----------
    system : ParametricSystem
        The blade with its actuators and sensors.
    K : ScheduledController
        For ``u = -K(c) y``.
    interval : tuple of float, optional
        ``(a, b)`` [m/s]; default: from the first to the last grid speed.
    sign : {-1, +1}
        ``u = sign K y``.
    **fixed : float
        The other parameters (default: the model's).

    Returns
    -------
    StabilityCertificate
        Over the whole interval; ``stable_intervals`` joined across the grid
        speeds, ``crossings`` of every piece, the counts summed.

    Notes
    -----
    What is guaranteed: on each interval between neighbouring grid speeds
    (and beyond the grid, where the gains are held) the frozen closed loop
    ``A_cl(c)`` is a matrix polynomial in ``c`` of degree at most 2 (the
    plant's degree; the gains are affine in ``c``), checked by
    :func:`~sawblade.closedloop.certify.state_polynomial` against a direct
    evaluation, and each piece is certified by
    :func:`~sawblade.closedloop.guardian.certify_polynomial`, with its
    guarantees. ``A_cl(c)`` is continuous across the grid speeds (the gains
    are), so the pieces' stable intervals join there. "Frozen" means at each
    constant speed: nothing is claimed here about a varying speed (see the
    ramp simulations of :func:`compare_controllers`).
    """
    start = time.perf_counter()
    check_model(system, "system")
    check_kind("K", K, "a ScheduledController (the controller of a [[controller]] of kind = 'scheduled')", "speeds",
               "breakpoints", "degree")
    if interval is None:
        interval = (float(K.speeds[0]), float(K.speeds[-1]))
    a, b = parameter_interval(interval)
    key = system.parameter_key("speed")
    edges = K.breakpoints((a, b))
    pieces = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        coefficients = state_polynomial(system, K, "speed", (lo, hi), sign, **fixed)
        pieces.append(certify_polynomial(coefficients, (lo, hi), key))
    joined = []
    for piece in pieces:
        for lo, hi in piece.stable_intervals:
            if joined and abs(joined[-1][1] - lo) <= 1e-12 * max(abs(lo), 1.0):
                joined[-1] = (joined[-1][0], hi)
            else:
                joined.append((lo, hi))
    crossings = tuple(c for piece in pieces for c in piece.crossings)
    total = {f.name: sum(getattr(p, f.name) for p in pieces)
             for f in dataclasses.fields(StabilityCertificate) if f.name in ("shifts", "solves", "evaluations",
                                                                              "candidates", "rejected")}
    return StabilityCertificate(key, (a, b), all(p.stable for p in pieces), joined, crossings,
                                tuple(c for p in pieces for c in p.tangencies),
                                max(p.degree for p in pieces), seconds=time.perf_counter() - start, **total)


def frozen_peak_gains(model, K, speeds, disturbances=None):
    """Peak gain disturbance force -> deflection at the sensor points of the frozen loop at each speed [m/N].

    ``K`` is fixed (``control.StateSpace``) or scheduled (``K(c)`` at each
    speed); inf where the frozen loop is unstable. The loop and the norm are
    those of :func:`sawblade.closedloop.envelope.evaluate_envelope`.
    """
    from .envelope import evaluate_envelope

    out = []
    for c in speeds:
        ev = evaluate_envelope(model, frozen_controller(K, c), {"speed": (float(c), float(c))}, 1, disturbances)
        out.append(ev["peak_gain"][0])
    return np.array(out, dtype=float)


def compare_controllers(study, controllers, speeds=(0.0, 60.0), count=41, ramps=None, step=None):
    """Rows comparing controllers over a speed range, frozen and along speed ramps.

    Parameters
    ----------
    study : Study
        The plant, its disturbances and operating point (the other parameters).
    controllers : dict
        ``{name: K}``: fixed ``control.StateSpace`` or
        :class:`~sawblade.control.schedule.ScheduledController` (interpolated on
        the instantaneous speed along the ramps), for ``u = -K y``.
    speeds : tuple of float
        ``(low, high)`` [m/s], the range judged frozen.
    count : int
        Frozen speeds sampled over it (ends included).
    ramps : dict, optional
        ``{label: SpeedRamp}``; default a start-up ``low -> high`` and a
        run-down ``high -> low``, each over 10 s.
    step : float, optional
        Largest time step of the simulations [s].

    Returns
    -------
    list of dict
        Per controller: ``name``, ``scheduled``, ``order``,
        ``worst_peak_gain`` [m/N] (inf if the frozen loop is unstable at a
        sampled speed) and ``worst_speed`` [m/s], ``stable_speeds`` /
        ``speeds``; per ramp ``{label}_peak_deflection`` and
        ``{label}_rms_deflection`` [m] (the largest over the performance
        points) and ``{label}_stable``.
    """
    from .ramp import SpeedRamp, simulate_ramp

    low, high = (float(v) for v in speeds)
    grid = np.linspace(low, high, int(count))
    if ramps is None:
        ramps = {"startup": SpeedRamp(low, high, 10.0), "rundown": SpeedRamp(high, low, 10.0)}
    model = study.model()
    points = [d.at for d in study.disturbances] or None
    rows = []
    for name, K in controllers.items():
        gains = frozen_peak_gains(model, K, grid, points)
        worst = int(np.argmax(gains))
        order = K.order if hasattr(K, "breakpoints") else int(K.nstates)
        row = {"name": name, "scheduled": hasattr(K, "breakpoints"), "order": int(order),
               "worst_peak_gain": float(gains[worst]), "worst_speed": float(grid[worst]),
               "stable_speeds": int(np.sum(np.isfinite(gains))), "speeds": int(grid.size)}
        for label, ramp in ramps.items():
            result = simulate_ramp(study, ramp, K, step=step)
            row[f"{label}_peak_deflection"] = float(np.max(result.peak_deflection))
            row[f"{label}_rms_deflection"] = float(np.max(result.rms_deflection))
            row[f"{label}_stable"] = bool(result.stable)
        rows.append(row)
    return rows


def _discrete_peak(A, B, C, D):
    """Peak gain over the unit circle of a stable discrete system, through the bilinear map to continuous time."""
    from ..lti.norms import hinf_norm_matrices

    n = A.shape[0]
    E = np.linalg.inv(A + np.eye(n))
    return float(hinf_norm_matrices(E @ (A - np.eye(n)), math.sqrt(2.0) * E @ B, math.sqrt(2.0) * C @ E,
                                    D - C @ E @ B)[0])


def sampled_loop_check(model, K, Kd, point, disturbances=None, tolerance=SAMPLED_TOLERANCE):
    """The discretised controller closed with the discretised plant at one operating point.

    Parameters
    ----------
    model : ParametricSystem
        The blade with its transducers.
    K : control.StateSpace
        The continuous controller at that point, for ``u = -K y``.
    Kd : control.StateSpace
        Its discrete form (numeric ``dt``), for ``u[k] = -Kd y[k]``.
    point : dict
        The operating point (``{"speed": c}``...).
    disturbances : sequence, optional
        Disturbance points (default: the model's, else the actuator points).
    tolerance : float
        Allowed relative difference of the peak gains.

    Returns
    -------
    dict
        ``stable`` (every pole of the sampled loop inside the unit circle),
        ``spectral_radius``, ``peak_gain`` and ``continuous_peak_gain``
        [m/N] disturbance force -> deflection at the sensor points, the
        continuous peak's ``peak_frequency_rad_s`` and ``hold_phase_rad``
        (``w dt / 2``, the hold's phase lag there), ``relative_difference``, ``tolerance``, ``within`` (stable and the
        difference at most ``tolerance``), ``dt`` [s] and ``point``.

    Notes
    -----
    The plant is discretised by a zero-order hold on the commands and the
    disturbance forces (exact for inputs held over each sample), the loop is
    closed by :func:`sawblade.lti.loops.lft_matrices` (the same algebra in
    discrete time) and its peak gain over the unit circle is the continuous
    peak gain of its bilinear image. The hold delays by half a sample, so
    near the loop's peak frequency ``w`` the sampled loop differs from the
    continuous one by about ``w dt / 2`` in phase, and the peak gains by
    about as much relatively (first order in ``dt``; on the narrow rig
    0.04 % at 50 kHz, 5 % at 500 Hz, for ``w`` about 80 rad/s): the
    default 5 % asks for ``w dt / 2`` of a few hundredths.
    """
    import control as ct

    from ..lti.loops import lft_matrices
    from ..lti.norms import hinf_norm_matrices
    from ..lti.statespace import matrices
    from ..plant import generalized_plant

    dt = float(Kd.dt)
    GP = generalized_plant(model, disturbances=disturbances, **point)
    A, B, C, D = matrices(GP.system)
    forces, deflections = GP.exogenous - GP.measurements, GP.performance - GP.controls
    keep_in = list(range(forces)) + list(range(GP.exogenous, GP.exogenous + GP.controls))
    keep_out = list(range(deflections)) + list(range(GP.performance, GP.performance + GP.measurements))
    B, C, D = B[:, keep_in], C[keep_out], D[np.ix_(keep_out, keep_in)]
    Acl, Bcl, Ccl, Dcl = lft_matrices(A, B, C, D, forces, deflections, K, -1)
    continuous, omega = (float(v) for v in hinf_norm_matrices(Acl, Bcl, Ccl, Dcl))
    Pd = ct.sample_system(ct.ss(A, B, C, D), dt, method="zoh")
    Ad, Bd, Cd, Dd = matrices(Pd, continuous=False)
    Acl, Bcl, Ccl, Dcl = lft_matrices(Ad, Bd, Cd, Dd, forces, deflections, ct.ss(*matrices(Kd, continuous=False)),
                                      -1)
    radius = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    stable = radius < 1.0
    peak = _discrete_peak(Acl, Bcl, Ccl, Dcl) if stable else math.inf
    difference = abs(peak - continuous) / continuous if stable and math.isfinite(continuous) else math.inf
    return {"stable": bool(stable), "spectral_radius": radius, "peak_gain": peak, "continuous_peak_gain": continuous,
            "peak_frequency_rad_s": omega, "hold_phase_rad": 0.5 * omega * dt,
            "relative_difference": float(difference), "tolerance": float(tolerance),
            "within": bool(stable and difference <= tolerance), "dt": dt,
            "point": {k: float(v) for k, v in point.items()}}
