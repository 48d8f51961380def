r"""Speed ramps: the band, its transducers and a controller while the band speed changes.

Physics (MODEL.md section 7)
----------------------------
With a time-varying speed ``c(t)`` a material particle's lateral acceleration
gains ``c' w_x`` and the tension follows the speed, ``R0 + eta rho A c(t)^2``;
in Ritz form the new term is ``rho A c'(t) G q``, half the gyroscopic matrix
per unit speed times ``q``. The loop's state matrix is then
``A(c, c') = A_0 + c A_1 + c^2 A_2 + c' A_3``, assembled once from the model's
affine parts (:mod:`sawblade.closedloop.speed_varying`), open loop, with a
fixed controller ``u = -K y`` closed through
:func:`sawblade.lti.loops.lft_matrices`, or with a speed-scheduled one closed
at each step.

Time integration
----------------
The exponential midpoint rule (the second-order Magnus method with the
midpoint for the integral of ``A``): over each step ``[t_k, t_k + h]``

    x_{k+1} = exp(h A(c(t_k + h/2), c'(t_k + h/2))) x_k,

with the disturbance generators appended to the state so that the step stays
one matrix exponential: a sinusoidal force ``a sin(omega t)`` by a two-state
oscillator (exact), a white force of intensity ``W`` [N^2 s] by a force held
constant over each step with variance ``W / h`` (its spectrum is
``W sinc^2(omega h / 2)``, flat to ``(omega h)^2 / 12``), an impulse of 1 N s
at ``t = 0`` by the initial state. The rule is exact at constant speed (frozen
coefficients, whatever the step) and of order 2 in ``h`` when the speed varies
smoothly (``tests/test_ramp.py`` measures orders 2.0). It suits the stiff,
lightly damped loop: no stability limit on the step (each factor is the exact
flow of a frozen loop, so a decaying frozen mode decays and none is damped
artificially), and no phase error at frozen coefficients. The ramp's ends, where ``c'`` jumps, are step boundaries. The step
is ``2 pi / (points_per_period omega_max)``, ``omega_max`` the highest frequency
``|Im lambda|`` of the frozen loop along the ramp: modes that the changing
speed couples are then sampled above their Nyquist rate (a coarser step lets
the discrete coupling alias). The states are balanced once (a diagonal
similarity) so that each exponential is taken of a well-scaled matrix.
Along a speed ramp the step's matrix is a polynomial in the speed, and its
exponential is interpolated in the speed on a few Chebyshev points, exact to
rounding (measured against the exponential itself at eight speeds; each
step's own exponential where the interpolant is not that accurate).

Growth
------
``stable`` means that the blade energy ``E = 1/2 q'^T M q' + 1/2 q^T K(c) q``
(the functional conserved by the undamped band at constant speed) grows by at
most ``growth_limit`` over the record from any initial state of the blade
(the largest ratio, from the transition matrix of the whole record), and that
the loop frozen at the final speed has no pole right of the imaginary axis
(the band keeps running there). The frozen loop's spectral abscissa along the
ramp is reported beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..bounds import MAX_COUNT, MAX_MODES, MAX_RAMP_SECONDS, MAX_TIME_STEPS, brief, check_flag, check_number
from ..errors import SawbladeWarning, StudyError, warn
from ..lti.stability import right_of_axis
from ..modes import check_model
from ..progress import check_progress, progress_bar
from .responses import RESONANCE_DAMPING
from .speed_varying import speed_varying_loop

__all__ = ["SpeedRamp", "parse_ramp", "RampResponse", "simulate_ramp", "MAX_STEPS", "MAX_SAMPLES"]

#: Largest number of time steps of one simulation (refused above, before anything is allocated).
MAX_STEPS = MAX_TIME_STEPS
#: Largest number of recorded samples (the steps between are used for peaks and RMS, not stored).
MAX_SAMPLES = 20001
#: Steps per matrix-exponential batch.
_CHUNK = 128
#: Chebyshev degrees tried for a ramp segment's step exponentials (then each step's own, if none is accurate).
INTERPOLATION_DEGREES = (16, 32, 64)
#: Largest error of an interpolated step exponential accepted, relative to its largest entry (measured).
INTERPOLATION_TOLERANCE = 1e-13


# ----------------------------------------------------------------------------------------------
# Speed profiles


@dataclass(frozen=True)
class SpeedRamp:
    """A linear speed ramp, optionally held at its final speed.

    Parameters
    ----------
    start, stop : float
        Speeds at the beginning and at the end of the ramp [m/s].
    duration : float
        Length of the ramp [s], in (0, :data:`~sawblade.bounds.MAX_RAMP_SECONDS`].
    hold : float
        Time at ``stop`` after the ramp [s], in [0, :data:`~sawblade.bounds.MAX_RAMP_SECONDS`].
    """

    start: float
    stop: float
    duration: float
    hold: float = 0.0

    def __post_init__(self):
        for name in ("start", "stop", "duration", "hold"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise StudyError(f"ramp {name} = {value!r}: expected a finite number")
            object.__setattr__(self, name, float(value))
        if self.start < 0 or self.stop < 0:
            raise StudyError(f"ramp speeds {self.start:g} and {self.stop:g} m/s: must be >= 0 (the band travels in +x)")
        # before, a ramp of 1e300 s was refused only as too many time steps, and the CLI's --ramp and --hold took
        # any length a study file's [ramp] refuses
        check_number("ramp duration", self.duration, 0.0, MAX_RAMP_SECONDS, low_open=True, unit="s")
        check_number("ramp hold", self.hold, 0.0, MAX_RAMP_SECONDS, unit="s")

    @property
    def end(self):
        """Length of the whole record [s]."""
        return self.duration + self.hold

    @property
    def segments(self):
        """``(t0, t1)`` intervals [s] on which the speed is smooth."""
        return [(0.0, self.duration)] + ([(self.duration, self.end)] if self.hold > 0 else [])

    def speed(self, t):
        """``c(t)`` [m/s]."""
        t = np.asarray(t, dtype=float)
        return self.start + (self.stop - self.start) * np.clip(t / self.duration, 0.0, 1.0)

    def acceleration(self, t):
        """``c'(t)`` [m/s^2] (the ramp's slope inside it, zero during the hold)."""
        t = np.asarray(t, dtype=float)
        return np.where(t < self.duration, (self.stop - self.start) / self.duration, 0.0)

    def describe(self):
        """The ramp in words: ``"0 -> 40 m/s in 10 s, then held 2 s"``."""
        text = f"{self.start:g} -> {self.stop:g} m/s in {self.duration:g} s"
        return text + (f", then held {self.hold:g} s" if self.hold else "")


def parse_ramp(text, hold=0.0, option="--ramp"):
    """``speed=START:STOP:SECONDS`` as a :class:`SpeedRamp`.

    Raises
    ------
    StudyError
        With a one-line message naming the option.
    """
    usage = f"{option} {text!r}: expected speed=START:STOP:SECONDS (m/s, m/s, s)"
    if not isinstance(text, str) or "=" not in text:
        raise StudyError(usage)
    name, rng = (part.strip() for part in text.split("=", 1))
    if name not in ("speed", "operation.speed"):
        raise StudyError(f"{option} {text!r}: only the speed can be ramped (speed=START:STOP:SECONDS)")
    parts = rng.split(":")
    if len(parts) != 3:
        raise StudyError(usage)
    try:
        start, stop, seconds = (float(p) for p in parts)
    except ValueError:
        raise StudyError(usage) from None
    if not all(math.isfinite(v) for v in (start, stop, seconds)):
        raise StudyError(f"{option} {text!r}: values must be finite")
    if seconds <= 0:
        raise StudyError(f"{option} {text!r}: SECONDS must be > 0")
    if start < 0 or stop < 0:
        raise StudyError(f"{option} {text!r}: speeds must be >= 0 m/s")
    try:
        return SpeedRamp(start, stop, seconds, hold)
    except StudyError as err:
        raise StudyError(f"{option} {text!r}: {err}") from None


# ----------------------------------------------------------------------------------------------
# The simulation


@dataclass(frozen=True, eq=False)
class RampResponse:
    """A speed-ramp simulation: histories at the recorded samples, and what was judged on every step.

    Attributes
    ----------
    time, speed, acceleration : ndarray, shape (samples,)
        [s], [m/s], [m/s^2] at the recorded samples (the acceleration is the
        one after each sample: 0 at the end of the ramp).
    deflection : ndarray, shape (samples, points)
        Deflection at the performance points [m].
    command, force, actuator_deflection : ndarray, shape (samples, actuators)
        Actuator commands (N, A or V), actuator forces [N] and the deflection at
        each actuator [m].
    energy : ndarray, shape (samples,)
        Blade energy ``1/2 q'^T M q' + 1/2 q^T K(c) q`` [J].
    peak_deflection, rms_deflection : ndarray, shape (points,)
        Largest ``|w|`` and RMS [m] over every time step (not only the samples).
    peak_command, rms_command, peak_force, peak_actuator_deflection : ndarray, shape (actuators,)
        Likewise for the commands, the forces [N] and the deflections at the actuators [m].
    frozen_time, frozen_speed : ndarray, shape (frozen,)
        Where the frozen-speed loop was analysed [s], [m/s].
    frozen_frequency, frozen_growth_rate : ndarray, shape (frozen, modes)
        ``Im lambda`` [rad/s] and ``Re lambda`` [1/s] of the lowest lightly damped
        (damping ratio below 0.3) oscillatory poles of the frozen loop (NaN where fewer).
    spectral_abscissa : ndarray, shape (frozen,)
        Largest ``Re lambda`` of the frozen loop [1/s].
    amplification : float
        Largest ratio of the blade energy at the end to that at the start over
        the blade's initial states (``inf`` if ``K(c)`` is not positive definite at an end).
    stable : bool
        ``amplification <= growth_limit`` and no frozen pole right of the
        imaginary axis at the final speed.
    final_stable : bool
        The loop frozen at the final speed has no pole right of the imaginary axis.
    step : float
        Largest time step [s]; ``steps`` their number.
    highest_frequency : float
        ``omega_max`` [rad/s], the largest ``|Im lambda|`` of the frozen loop along the ramp.
    limits : list of dict
        One per limit an actuator has: ``actuator``, ``quantity``, ``unit``,
        ``peak``, ``limit`` and ``within`` (``peak < limit``). The actuator force
        against its ``force_limit`` [N]; for an electromagnet its control current
        (the command of a current driver, ``F_a / k_i`` for a voltage drive)
        against the bias current (beyond it one magnet's current would reverse)
        and its ``current_limit`` [A], and the deflection at the magnet against
        the gap [m].
    ramp : SpeedRamp
    loop : str
        ``"open"``, ``"closed"`` or ``"scheduled"``.
    performance_points, actuator_points : list
        Positions [m].
    disturbances : list of dict
        ``at``, ``kind`` and the kind's settings (``frequency`` [rad/s] and
        ``amplitude`` [N]; ``intensity`` [N^2 s] and ``seed``).
    command_units : list of str
    modes : int
        Generalised coordinates of the blade simulated.
    states : ndarray or None
        The loop's state at the samples (``keep_states``): ``[q, q', x_actuators,
        x_sensors, x_controller]``.
    """

    time: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    deflection: np.ndarray
    command: np.ndarray
    force: np.ndarray
    actuator_deflection: np.ndarray
    energy: np.ndarray
    peak_deflection: np.ndarray
    rms_deflection: np.ndarray
    peak_command: np.ndarray
    rms_command: np.ndarray
    peak_force: np.ndarray
    peak_actuator_deflection: np.ndarray
    frozen_time: np.ndarray
    frozen_speed: np.ndarray
    frozen_frequency: np.ndarray
    frozen_growth_rate: np.ndarray
    spectral_abscissa: np.ndarray
    amplification: float
    stable: bool
    final_stable: bool
    growth_limit: float
    step: float
    steps: int
    highest_frequency: float
    limits: list
    ramp: SpeedRamp
    loop: str
    performance_points: list
    actuator_points: list
    disturbances: list
    command_units: list
    modes: int
    states: np.ndarray | None = None

    def summary(self):
        """The JSON object of ``sawblade simulate --json`` (CONFIG.md keys first)."""
        def floats(a):
            return [float(v) for v in np.asarray(a).ravel()]

        return {
            "time_s": floats(self.time), "speed_m_s": floats(self.speed),
            "peak_deflection_m": float(np.max(self.peak_deflection)),
            "rms_deflection_m": float(np.max(self.rms_deflection)),
            "peak_command": float(np.max(self.peak_command)) if self.peak_command.size else 0.0,
            "stable": bool(self.stable),
            "loop": self.loop, "ramp": {"start_m_s": self.ramp.start, "stop_m_s": self.ramp.stop,
                                        "duration_s": self.ramp.duration, "hold_s": self.ramp.hold},
            "deflection_m": self.deflection.T.tolist(), "command": self.command.T.tolist(),
            "command_units": list(self.command_units),
            "performance_points_m": list(self.performance_points),
            "peak_deflection_per_point_m": floats(self.peak_deflection),
            "rms_deflection_per_point_m": floats(self.rms_deflection),
            "peak_command_per_actuator": floats(self.peak_command),
            "actuator_limits": self.limits,
            "energy_amplification": float(self.amplification), "growth_limit": float(self.growth_limit),
            "final_stable": bool(self.final_stable),
            "max_frozen_spectral_abscissa": float(np.max(self.spectral_abscissa)),
            "disturbances": self.disturbances,
            "step_s": float(self.step), "steps": int(self.steps),
            "highest_frequency_rad_s": float(self.highest_frequency), "modes": int(self.modes),
        }

    def dataset(self):
        """The histories as an ``xarray.Dataset`` (every variable with ``units`` and ``long_name``)."""
        import xarray as xr

        def var(dims, values, units, name):
            return xr.Variable(dims, np.asarray(values), {"units": units, "long_name": name})

        units = ",".join(self.command_units)
        data = {
            "speed": var("time", self.speed, "m/s", "band speed"),
            "acceleration": var("time", self.acceleration, "m/s^2", "band acceleration"),
            "deflection": var(("time", "point"), self.deflection, "m", "deflection at the performance point"),
            "command": var(("time", "actuator"), self.command, units, "actuator command"),
            "force": var(("time", "actuator"), self.force, "N", "actuator force"),
            "actuator_deflection": var(("time", "actuator"), self.actuator_deflection, "m",
                                       "deflection at the actuator"),
            "energy": var("time", self.energy, "J", "blade energy 1/2 q'^T M q' + 1/2 q^T K(c) q"),
            "peak_deflection": var("point", self.peak_deflection, "m", "peak deflection over every step"),
            "rms_deflection": var("point", self.rms_deflection, "m", "RMS deflection over the record"),
            "peak_command": var("actuator", self.peak_command, units, "peak actuator command"),
            "frozen_speed": var("frozen_time", self.frozen_speed, "m/s", "band speed of the frozen loop"),
            "frozen_frequency": var(("frozen_time", "mode"), self.frozen_frequency, "rad/s",
                                    "frequency of a lightly damped pole of the frozen loop"),
            "frozen_growth_rate": var(("frozen_time", "mode"), self.frozen_growth_rate, "1/s",
                                      "growth rate of a lightly damped pole of the frozen loop"),
            "spectral_abscissa": var("frozen_time", self.spectral_abscissa, "1/s",
                                     "largest real part of the frozen loop's poles"),
        }
        coords = {
            "time": ("time", self.time, {"units": "s", "long_name": "time"}),
            "frozen_time": ("frozen_time", self.frozen_time, {"units": "s", "long_name": "time of the frozen loop"}),
            "point": ("point", np.arange(len(self.performance_points)), {"units": "1", "long_name": "performance point"}),
            "point_x": ("point", np.array([p if np.ndim(p) == 0 else p[0] for p in self.performance_points], float),
                        {"units": "m", "long_name": "x of the performance point"}),
            "actuator": ("actuator", np.arange(len(self.actuator_points)), {"units": "1", "long_name": "actuator"}),
            "mode": ("mode", np.arange(1, self.frozen_frequency.shape[1] + 1), {"units": "1", "long_name": "mode"}),
        }
        attrs = {"ramp": self.ramp.describe(), "loop": self.loop, "step_s": float(self.step),
                 "steps": int(self.steps), "highest_frequency_rad_s": float(self.highest_frequency),
                 "energy_amplification": float(self.amplification), "growth_limit": float(self.growth_limit),
                 "stable": int(self.stable), "final_stable": int(self.final_stable), "modes": int(self.modes),
                 "integrator": "exponential midpoint (Magnus 2), order 2, exact at constant speed",
                 "disturbances": "; ".join(", ".join(f"{k} {v}" for k, v in d.items()) for d in self.disturbances)}
        return xr.Dataset(data, coords=coords, attrs=attrs)


def _disturbance_list(disturbances, model):
    """``(points, kinds)`` from Disturbance-like objects or plain positions (impulses)."""
    if disturbances is None:
        return [a.at for a in model.actuators], ["impulse"] * len(model.actuators)
    points, kinds = [], []
    for item in disturbances:
        if hasattr(item, "at"):
            points.append(item.at)
            kinds.append(getattr(item, "kind", "impulse"))
        else:
            points.append(item)
            kinds.append("impulse")
    for kind in kinds:
        if kind not in ("impulse", "sinusoid", "random"):
            raise StudyError(f"disturbance kind = {kind!r}: allowed values are 'impulse', 'sinusoid', 'random'")
    return points, kinds


def _interpolated_exponentials(matrix, low, high, h):
    """``speeds -> expm(h matrix(speed))`` over ``[low, high]`` by Chebyshev interpolation, or None.

    Along a ramp segment the step's matrix ``Z(c) = Z_0 + c Z_1 + c^2 Z_2 + c' Z_3``
    (``c'`` fixed) is a polynomial in the speed, so ``exp(h Z(c))`` is an entire
    function of it, and over a range whose ``h ||Z(c) - Z(c0)||`` is of order one
    the interpolant on a few Chebyshev points (second kind, barycentric form)
    is exact to rounding: a dozen exponentials then serve the tens of thousands
    of steps, each step's one weighted sum of them. The error is measured, not
    assumed: against the exponential itself at eight speeds spread over the
    range, the ends' neighbourhoods included; the first degree of
    :data:`INTERPOLATION_DEGREES` within :data:`INTERPOLATION_TOLERANCE` of
    the largest entry is taken, and None (each step's own exponential) where
    none is.
    """
    if not high > low:
        return None
    probes = low + (high - low) * np.array([0.0007, 0.013, 0.09, 0.31, 0.5037, 0.77, 0.96, 0.9993])
    exact = scipy.linalg.expm(np.stack([matrix(c) for c in probes]) * h)
    size = float(np.max(np.abs(exact)))
    mid, half = 0.5 * (low + high), 0.5 * (high - low)
    for degree in INTERPOLATION_DEGREES:
        j = np.arange(degree + 1)
        nodes = np.cos(np.pi * j / degree)
        weights = (-1.0) ** j
        weights[[0, -1]] *= 0.5
        values = scipy.linalg.expm(np.stack([matrix(mid + half * x) for x in nodes]) * h)
        flat = values.reshape(degree + 1, -1)

        def at(speeds, nodes=nodes, weights=weights, flat=flat, shape=values.shape[1:]):
            t = (np.asarray(speeds, dtype=float) - mid) / half
            gap = t[:, None] - nodes[None, :]
            hit = gap == 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                basis = weights[None, :] / gap
            rows = np.any(hit, axis=1)
            basis[rows] = hit[rows]
            basis /= np.sum(basis, axis=1, keepdims=True)
            return (basis @ flat).reshape((-1,) + shape)

        if float(np.max(np.abs(at(probes) - exact))) <= INTERPOLATION_TOLERANCE * size:
            return at
    return None


def _light_poles(lam, count):
    """Frequencies and growth rates of the ``count`` lowest lightly damped oscillatory poles (NaN-padded)."""
    light = lam[(lam.imag > 0) & (-lam.real < RESONANCE_DAMPING * np.abs(lam))]
    light = light[np.argsort(light.imag)][:count]
    freq, growth = np.full(count, np.nan), np.full(count, np.nan)
    freq[:light.size], growth[:light.size] = light.imag, light.real
    return freq, growth


def _energy_factor(W):
    try:
        return np.linalg.cholesky(W)
    except np.linalg.LinAlgError:
        return None


def _check_count(name, value, low=1, high=None):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise StudyError(f"{name} = {value!r}: must be an integer >= {low}")
    if high is not None and value > high:   # a count that allocates in proportion: bounded before it does
        raise StudyError(f"{name} = {value}: allowed range is [{low}, {high}]")
    return int(value)


def _check_positive(name, value, allow_zero=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or \
            value < 0 or (value == 0 and not allow_zero):
        raise StudyError(f"{name} = {value!r}: must be a {'non-negative' if allow_zero else 'positive'} finite number")
    return float(value)


def simulate_ramp(model, ramp, controller=None, disturbances=None, performance=None, *, modes=None, step=None,
                  points_per_period=8.0, frequency=None, amplitude=1.0, intensity=1.0, seed=0, growth_limit=10.0,
                  max_steps=MAX_STEPS, max_samples=MAX_SAMPLES, frozen_points=101, frozen_modes=6,
                  keep_states=False, progress=None, **parameters):
    """The band, its transducers and a controller through a speed ramp, under disturbance forces.

    Parameters
    ----------
    model : ParametricSystem or Study
        Blade model with actuators and sensors; a study gives its model and
        (unless ``disturbances`` is given) its ``[[disturbance]]`` entries.
    ramp : SpeedRamp or str
        The speed profile, or ``"speed=START:STOP:SECONDS"``.
    controller : control.StateSpace, callable or None
        ``u = -K y``: fixed, a schedule ``speed -> control.StateSpace`` (one
        order for every speed, a realisation varying smoothly with the speed),
        or None for the open loop (``u = 0``).
    disturbances : sequence, optional
        Disturbance forces: objects with ``at`` [m] and ``kind`` (``"impulse"``:
        1 N s at ``t = 0``; ``"sinusoid"``: ``amplitude sin(frequency t)``;
        ``"random"``: white, intensity ``intensity`` [N^2 s]), or plain positions
        (impulses). Default: an impulse at each actuator.
    performance : sequence of positions, optional
        Points whose deflection is recorded [m]; default the sensor points.
    modes : int, optional
        Keep the lowest ``modes`` stationary modes of the blade
        (:meth:`ParametricSystem.modal`); the transducers and the controller are
        kept whole. Default: every coordinate of the model. The step follows
        the highest frequency kept.
    step : float, optional
        Largest time step [s]; default ``2 pi / (points_per_period omega_max)``.
    points_per_period : float
        Steps per period of the highest frequency ``omega_max`` of the frozen loop.
    frequency : float, optional
        Sinusoidal forcing frequency [rad/s]; default the lowest lightly damped
        open-loop resonance at the final speed.
    amplitude : float
        Sinusoidal force amplitude [N].
    intensity : float
        Two-sided spectral density of each random force [N^2 s].
    seed : int
        Seed of the random forces (the same seed gives the same record).
    growth_limit : float
        Largest blade-energy amplification over the record still called stable.
    max_steps : int
        More steps are refused (StudyError) before anything is allocated.
    max_samples : int
        At most this many samples are recorded (every step counts for the
        peaks and RMS values).
    frozen_points : int
        Times at which the frozen loop is analysed (and ``omega_max`` taken).
    frozen_modes : int
        Lightly damped poles of the frozen loop reported at each of them.
    keep_states : bool
        Record the loop's states too.
    progress : bool or str, optional
        A progress bar of the time steps on standard error (a string: its title).
    **parameters : float
        The other affine parameters (``tension``, ``eta``...).

    Returns
    -------
    RampResponse

    Raises
    ------
    StudyError
        For a bad ramp or option, a model the ramp cannot handle, or too many steps.

    Notes
    -----
    The exponential midpoint rule (second-order Magnus), exact at constant
    speed and of order 2 in the step otherwise; see the module documentation.
    """
    keep_states = check_flag("keep_states", keep_states)
    check_progress(progress)
    if hasattr(model, "model") and hasattr(model, "disturbances") and callable(model.model):
        study = model
        model = study.model()
        if disturbances is None and study.disturbances:
            disturbances = study.disturbances
    check_model(model)
    if isinstance(ramp, str):
        ramp = parse_ramp(ramp, option="ramp")
    if not isinstance(ramp, SpeedRamp):
        raise StudyError(f"ramp = {ramp!r}: expected a SpeedRamp or 'speed=START:STOP:SECONDS'")
    if hasattr(controller, "breakpoints"):  # a ScheduledController: on its grid only
        from ..bounds import check_within_grid

        check_within_grid(controller.speeds, ramp.start, ramp.stop, f"ramp {ramp.describe()}", "controller")
    points_per_period = _check_positive("points_per_period", points_per_period)
    growth_limit = _check_positive("growth_limit", growth_limit)
    frequency = None if frequency is None else _check_positive("frequency", frequency)
    amplitude = check_number("amplitude", amplitude)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise StudyError(f"seed = {brief(seed)}: must be an integer >= 0")
    intensity = _check_positive("intensity", intensity, allow_zero=True)
    max_steps = _check_count("max_steps", max_steps)
    max_samples = _check_count("max_samples", max_samples, 2)
    frozen_points = _check_count("frozen_points", frozen_points, 2, MAX_COUNT)
    frozen_modes = _check_count("frozen_modes", frozen_modes, 1, MAX_MODES)
    if modes is not None:
        modes = _check_count("modes", modes)
        if modes > model.size:
            raise StudyError(f"modes = {modes} (--modes N, ramp.modes): the model has only {model.size} coordinates "
                             f"(allowed range is [1, {model.size}])")
        model = model.modal(modes, **parameters)
    points, kinds = _disturbance_list(disturbances, model)
    loop = speed_varying_loop(model, controller, points, performance, **parameters)
    n = loop.blade

    # -- the frozen loop along the ramp: poles, spectral abscissa, highest frequency
    frozen_time = np.unique(np.concatenate([np.linspace(0.0, ramp.end, frozen_points), [ramp.duration]]))
    frozen_speed = ramp.speed(frozen_time)
    frozen = np.empty((frozen_time.size, 2, frozen_modes))
    abscissa = np.empty(frozen_time.size)
    highest = 0.0
    for k, c in enumerate(frozen_speed):
        lam = np.linalg.eigvals(loop.matrices(c, 0.0)[0])
        abscissa[k] = float(np.max(lam.real))
        highest = max(highest, float(np.max(np.abs(lam.imag))))
        frozen[k] = _light_poles(lam, frozen_modes)
    A_end = loop.matrices(ramp.stop, 0.0)[0]
    final_stable = not np.any(right_of_axis(np.linalg.eigvals(A_end), np.linalg.norm(A_end, 1)))

    # -- the step
    if step is None:
        if highest <= 0.0:
            raise StudyError("the loop has no oscillatory pole to take the time step from: give step")
        h_max = 2 * math.pi / (points_per_period * highest)
    else:
        h_max = _check_positive("step", step)
        if highest > 0 and h_max > math.pi / highest:
            warn(f"step = {h_max:.3g} s is coarser than half the period of the highest frequency kept "
                 f"({highest:.4g} rad/s): the changing speed's coupling of those modes aliases (pass "
                 "modes=... to keep fewer)", SawbladeWarning, stacklevel=2)
    counts = [max(1, int(math.ceil((t1 - t0) / h_max * (1 - 1e-12)))) for t0, t1 in ramp.segments]
    total = sum(counts)
    if total > max_steps:
        raise StudyError(f"the ramp ({ramp.end:g} s) needs {total:.3g} time steps of {h_max:.3g} s "
                         f"({points_per_period:g} per period of the highest frequency kept, {highest:.4g} rad/s), "
                         f"more than {max_steps:g}: keep fewer modes (modes=N, --modes N), give a larger step or "
                         "shorten the ramp")

    # -- disturbance generators
    described = []
    sinusoids = [i for i, k in enumerate(kinds) if k == "sinusoid"]
    randoms = [i for i, k in enumerate(kinds) if k == "random"]
    if sinusoids:
        if frequency is None:
            lam = np.linalg.eigvals(loop.plant_matrix(ramp.stop))
            light = np.sort(lam[(lam.imag > 0) & (-lam.real < RESONANCE_DAMPING * np.abs(lam))].imag)
            if not light.size:
                raise StudyError("sinusoidal disturbance: the open loop has no resonance to force at; give frequency")
            frequency = float(light[0])
    elif frequency is not None:   # before, it was taken (NaN too) and did nothing
        raise StudyError(f"frequency = {frequency:g} rad/s: it forces a sinusoidal disturbance, and this ramp has "
                         "none (allowed: no frequency, or a disturbance of kind 'sinusoid')")
    for i, (at, kind) in enumerate(zip(points, kinds)):
        entry = {"at": at, "kind": kind}
        if kind == "sinusoid":
            entry.update(frequency_rad_s=frequency, amplitude_n=amplitude)
        elif kind == "random":
            entry.update(intensity_n2_s=intensity, seed=seed)
        else:
            entry.update(impulse_n_s=1.0)
        described.append(entry)

    A_ref = loop.matrices(max(ramp.start, ramp.stop), 0.0)[0]
    _, (scale, _) = scipy.linalg.matrix_balance(A_ref, permute=False, separate=True)
    N = A_ref.shape[0]
    ns, nr = len(sinusoids), len(randoms)
    Na = N + 2 * ns
    rng = np.random.default_rng(seed)

    def generator(speed, acceleration):
        """The scaled augmented matrix ``[[A, B_sin, B_rand], [0, Omega, 0], [0, 0, 0]]`` and the scaled ``C``."""
        A, B, C = loop.matrices(speed, acceleration)
        Z = np.zeros((Na + nr, Na + nr))
        Z[:N, :N] = A / scale[:, None] * scale[None, :]
        Bs = B / scale[:, None]
        for j, i in enumerate(sinusoids):
            Z[:N, N + 2 * j] = Bs[:, i]
            Z[N + 2 * j:N + 2 * j + 2, N + 2 * j:N + 2 * j + 2] = [[0.0, frequency], [-frequency, 0.0]]
        for j, i in enumerate(randoms):
            Z[:N, Na + j] = Bs[:, i]
        return Z, Bs, C * scale[None, :]

    Z0, Bs0, Cs0 = generator(ramp.start, float(ramp.acceleration(0.0)))
    xi = np.zeros(Na)
    for i, kind in enumerate(kinds):
        if kind == "impulse":
            xi[:N] += Bs0[:, i]
    for j in range(ns):
        xi[N + 2 * j + 1] = amplitude
    Psi = np.zeros((N, 2 * n))
    Psi[np.arange(2 * n), np.arange(2 * n)] = 1.0 / scale[:2 * n]

    # -- records
    stride = max(1, int(math.ceil(total / (max_samples - 1))))
    recorded = np.unique(np.concatenate([np.arange(0, total + 1, stride), [total]]))
    outputs = Cs0.shape[0]
    rec_y = np.empty((recorded.size, outputs))
    rec_t = np.empty(recorded.size)
    rec_e = np.empty(recorded.size)
    rec_x = np.empty((recorded.size, N)) if keep_states else None
    peak = np.zeros(outputs)
    square = np.zeros(outputs)

    y0 = Cs0 @ xi[:N]
    rec_y[0], rec_t[0], rec_e[0] = y0, 0.0, loop.energy(ramp.start, xi[:N] * scale)
    if keep_states:
        rec_x[0] = xi[:N] * scale
    peak = np.maximum(peak, np.abs(y0))
    slot = 1
    node = 0
    scheduled = loop.schedule is not None
    bar = progress_bar(progress, "speed ramp", total=int(sum(counts)), unit="step")
    for (t0, t1), count in zip(ramp.segments, counts):
        h = (t1 - t0) / count
        constant = ramp.speed(t0) == ramp.speed(t1) and not scheduled
        slope = float(ramp.acceleration(0.5 * (t0 + t1)))
        if constant:
            F_const = scipy.linalg.expm(generator(float(ramp.speed(t0)), slope)[0] * h)
        interpolated = None if constant or scheduled else _interpolated_exponentials(
            lambda c: generator(c, slope)[0], *sorted((float(ramp.speed(t0)), float(ramp.speed(t1)))), h)
        noise_scale = math.sqrt(intensity / h)
        for first in range(0, count, _CHUNK):
            L = min(_CHUNK, count - first)
            index = first + np.arange(L)
            mids = t0 + (index + 0.5) * h
            ends = t0 + (index + 1) * h
            if index[-1] == count - 1:
                ends[-1] = t1
            if constant:
                F = np.broadcast_to(F_const, (L,) + F_const.shape)
            else:
                c_mid, a_mid = ramp.speed(mids), ramp.acceleration(mids)
                if interpolated is not None and np.all(a_mid == slope):
                    F = interpolated(c_mid)
                else:
                    F = scipy.linalg.expm(np.stack([generator(c, a)[0] for c, a in zip(c_mid, a_mid)]) * h)
            forces = rng.standard_normal((L, nr)) * noise_scale if nr else None
            states = np.empty((L, N))
            for j in range(L):
                Phi = F[j, :Na, :Na]
                xi = Phi @ xi
                if nr:
                    xi += F[j, :Na, Na:] @ forces[j]
                Psi = Phi[:N, :N] @ Psi
                states[j] = xi[:N]
            c_end = ramp.speed(ends)
            if scheduled:
                Y = np.stack([generator(c, 0.0)[2] @ x for c, x in zip(c_end, states)])
            else:
                Y = states @ Cs0.T
            peak = np.maximum(peak, np.max(np.abs(Y), axis=0))
            square += h * np.sum(Y ** 2, axis=0)
            nodes = node + 1 + np.arange(L)
            take = np.flatnonzero(np.isin(nodes, recorded))
            if take.size:
                sl = slice(slot, slot + take.size)
                rec_y[sl], rec_t[sl] = Y[take], ends[take]
                physical = states[take] * scale
                rec_e[sl] = loop.energy(c_end[take], physical)
                if keep_states:
                    rec_x[sl] = physical
                slot += take.size
            node += L
            bar.update(L)
    bar.close()
    rms = np.sqrt(square / ramp.end)

    # -- growth of the blade energy over the record
    X = (Psi * scale[:, None])[:2 * n]
    L0, LT = _energy_factor(loop.energy_matrix(ramp.start)), _energy_factor(loop.energy_matrix(ramp.stop))
    if L0 is None or LT is None:
        amplification = math.inf
    else:
        G = LT.T @ scipy.linalg.solve_triangular(L0, X.T, lower=True).T
        amplification = float(np.linalg.norm(G, 2) ** 2)
    stable = bool(amplification <= growth_limit and final_stable)

    ch = loop.channels
    z, u, f, wa = (np.asarray(ch[k]) for k in ("deflections", "commands", "forces", "actuator_deflections"))
    limits = []
    for k, actuator in enumerate(model.actuators):
        def limit(quantity, unit, value, bound):
            limits.append({"actuator": k, "quantity": quantity, "unit": unit, "peak": float(value),
                           "limit": float(bound), "within": bool(value < bound)})

        if math.isfinite(actuator.force_limit):
            limit("actuator force", "N", peak[f[k]], actuator.force_limit)
        if actuator.model == "electromagnet":
            current = peak[u[k]] if actuator.drive == "current" else peak[f[k]] / ch["current_gains"][k]
            limit("control current (against the bias current)", "A", current, actuator.bias_current)
            if math.isfinite(actuator.current_limit):
                limit("control current", "A", current, actuator.current_limit)
            limit("deflection at the magnet (against the gap)", "m", peak[wa[k]], actuator.gap)
    perf = list(performance) if performance is not None else [s.at for s in model.sensors]
    return RampResponse(
        time=rec_t, speed=ramp.speed(rec_t), acceleration=ramp.acceleration(rec_t),
        deflection=rec_y[:, z], command=rec_y[:, u], force=rec_y[:, f], actuator_deflection=rec_y[:, wa],
        energy=rec_e, peak_deflection=peak[z], rms_deflection=rms[z], peak_command=peak[u], rms_command=rms[u],
        peak_force=peak[f], peak_actuator_deflection=peak[wa], frozen_time=frozen_time, frozen_speed=frozen_speed,
        frozen_frequency=frozen[:, 0], frozen_growth_rate=frozen[:, 1], spectral_abscissa=abscissa,
        amplification=amplification, stable=stable, final_stable=bool(final_stable), growth_limit=growth_limit,
        step=max((t1 - t0) / c for (t0, t1), c in zip(ramp.segments, counts)), steps=total, highest_frequency=highest,
        limits=limits, ramp=ramp, loop=loop.kind, performance_points=perf,
        actuator_points=[a.at for a in model.actuators], disturbances=described,
        command_units=list(ch["command_units"]), modes=n, states=rec_x)
