"""Stability of a loop certified over a continuous interval of one parameter.

:func:`state_polynomial` gives the coefficients of the open or closed loop's
state matrix ``A(p)`` of a :class:`~sawblade.model.ParametricSystem` in one
parameter (interpolated at Chebyshev points, checked at one more);
:func:`certify_stability` certifies it by the guardian maps of
:func:`sawblade.closedloop.guardian.certify_polynomial` (MODEL.md section 7),
keeping the certificates already made. :class:`Crossing`,
:class:`StabilityCertificate`, :func:`certify_polynomial` and :data:`ROUNDING`
are importable from here too.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..bounds import brief
from ..errors import NumericalError, StudyError
from ..modes import check_model
from ..lti.cache import ArrayCache
from .guardian import ROUNDING, Crossing, StabilityCertificate, certify_polynomial, recentre

__all__ = ["Crossing", "StabilityCertificate", "certify_polynomial", "certify_stability", "state_polynomial",
           "parameter_interval", "ROUNDING"]


def _state_matrix(system, K, sign, point):
    """The open-loop plant's (K None) or the closed loop's state matrix at a parameter point.

    The only place that builds it: rewire here when the plant and loop helpers move.
    """
    from ..plant import plant_matrices

    second = system.at(**point)
    if K is None and not system.actuators and not system.sensors:
        return second.state_matrices()[0]
    A, B, C, D, _ = plant_matrices(second, system.actuators, system.sensors)
    if K is None:
        return A
    if not system.actuators or not system.sensors:
        raise StudyError("a closed loop needs a model with at least one actuator and one sensor")
    from ..lti.loops import lft_matrices

    return lft_matrices(A, B, C, D, 0, 0, K, sign)[0]


def _degree(system, key, point):
    """Degree of the system's matrices in one parameter, from finite differences of its terms' coefficients.

    StudyError where the parameter multiplies the mass matrix (the state
    matrix is then rational in it) or enters a term other than as a polynomial of degree <= 2.
    """
    probes = [dict(point, **{key: v}) for v in (-1.0, 0.0, 1.0, 2.0, 3.0)]
    degree = 0
    for group in ("mass", "damping", "gyroscopic", "stiffness"):
        for term in getattr(system, f"{group}_terms"):
            c = np.array([float(term.coefficient(p)) for p in probes])
            tol = 1e-12 * max(float(np.max(np.abs(c))), 1e-300)
            term_degree = max([n for n in range(1, 5) if np.any(np.abs(np.diff(c, n)) > tol)], default=0)
            if group == "mass" and term_degree:
                raise StudyError(f"{key}: multiplies the mass matrix (term {term.name!r}), so the state matrix is "
                                 "rational, not polynomial, in it; certify_stability cannot certify it")
            if term_degree > 2:
                raise StudyError(f"{key}: enters the {group} term {term.name!r} other than as a polynomial of degree "
                                 "<= 2; certify_stability cannot certify it")
            degree = max(degree, term_degree)
    return degree


def parameter_interval(interval, key=None):
    """``(a, b)``: ``interval`` as two finite floats with ``a < b`` [SI units of the parameter ``key``].

    Raises
    ------
    StudyError
        For anything else (naming ``key`` where given).
    """
    where = f" for {key}" if key else ""
    try:
        a, b = (float(x) for x in interval)
    except (TypeError, ValueError):
        raise StudyError(f"interval = {brief(interval)}{where}: expected (start, stop), two numbers") from None
    if not (math.isfinite(a) and math.isfinite(b) and a < b):
        raise StudyError(f"interval = ({a:g}, {b:g}){where}: need start < stop, both finite")
    return a, b


def state_polynomial(system, K=None, parameter="speed", interval=(0.0, 60.0), sign=-1, **fixed):
    """Coefficients ``A_0, ..., A_d`` of the open or closed loop's state matrix in one parameter.

    Parameters are those of :func:`certify_stability`; ``K`` may also be a
    :class:`~sawblade.control.schedule.ScheduledController` on an interval
    between two neighbouring grid speeds (there its matrices are polynomial
    in the speed, of degree ``K.degree``). ``A(p)`` is evaluated
    at the ``d + 1`` Chebyshev points of the interval, the Vandermonde system
    is solved there, and a direct evaluation at one more point must match
    the polynomial to 1e-10 of ``||A||``.

    Returns
    -------
    list of ndarray
        ``A(p) = sum_k p^k A_k`` [1/s per unit of ``p^k``].

    Raises
    ------
    StudyError
        For an unknown parameter, one that multiplies the mass matrix or
        enters other than polynomially, or an empty interval.
    NumericalError
        When the interpolation misses the direct evaluation.
    """
    key = check_model(system, "system").parameter_key(parameter)
    a, b = parameter_interval(interval, key)
    degree = _degree(system, key, system.resolve(**fixed))
    scheduled = K is not None and hasattr(K, "breakpoints")
    if scheduled:
        # a scheduled controller K(p) is polynomial (of K.degree) only between its grid values
        if key != system.parameter_key("speed"):
            raise StudyError(f"{key}: a speed-scheduled controller is certified over the speed only")
        if len(K.breakpoints((a, b))) != 2:
            raise StudyError(f"interval = ({a:g}, {b:g}): contains grid speeds of the schedule; certify each piece "
                             "(sawblade.closedloop.scheduled.certify_schedule)")
        degree = max(degree, K.degree)
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    nodes = np.cos(np.pi * np.arange(degree + 1) / max(degree, 1))

    def loop(value):
        return _state_matrix(system, K(value) if scheduled else K, sign, {**fixed, key: value})
    values = [loop(mid + half * t) for t in nodes]
    fit = np.linalg.solve(np.vander(nodes, degree + 1, increasing=True), np.array([A.ravel() for A in values]))
    # from t = (p - mid) / half back to p
    coefficients = recentre([row.reshape(values[0].shape) for row in fit], -mid / half, 1.0 / half)
    check = mid + half * 0.5**0.5
    direct = loop(check)
    error = np.linalg.norm(sum(check**k * Ak for k, Ak in enumerate(coefficients)) - direct, 1)
    if error > 1e-10 * max(np.linalg.norm(direct, 1), 1e-300):
        raise NumericalError(f"{key}: the state matrix is not a polynomial of degree {degree} in it (interpolation "
                             f"misses a direct evaluation by {error / np.linalg.norm(direct, 1):.2e} of ||A||)")
    return coefficients


def certify_stability(system, K=None, parameter="speed", interval=(0.0, 60.0), sign=-1, **fixed):
    """Certify the open or closed loop's stability over a continuous parameter interval.

    Parameters
    ----------
    system : ParametricSystem
        The blade with its actuators and sensors (a plate model too).
    K : control.StateSpace, optional
        Controller from the sensor outputs to the actuator commands; None for
        the open-loop plant (blade with actuator and sensor dynamics).
    parameter : str
        An affine parameter: ``speed`` [m/s] (degree 2 where ``eta < 1``),
        ``tension`` [N], ``eta``, ``xi``, a load magnitude ``load.K.value``
        (not of an added mass).
    interval : tuple of float
        ``(a, b)`` [SI units of the parameter].
    sign : {-1, +1}
        ``u = sign K y``; -1 is the negative feedback of :mod:`sawblade.control`.
    **fixed : float
        The other parameters (default: the model's).

    Returns
    -------
    StabilityCertificate
        From :func:`certify_polynomial` on :func:`state_polynomial`;
        ``to_dict()`` is CONFIG.md's JSON; ``seconds`` includes the assembly.
        A loop certified before over the same interval (equal coefficients:
        a report's sections ask for some twice) gets the certificate already
        made.

    Raises
    ------
    StudyError, NumericalError
        See :func:`state_polynomial` and :func:`certify_polynomial`; a StudyError also for a parameter that
        does not enter the loop's state matrix (``xi`` without an in-line follower load, ``eta`` at rest).

    Examples
    --------
    >>> import sawblade as sb
    >>> from sawblade.studies import design
    >>> study = sb.load_study("examples/narrow_rig_robustness.toml")
    >>> K = design(study, "HINF2").controller
    >>> sb.certify_stability(study.model(), K, "speed", (0.0, 60.0)).stable_intervals  # doctest: +ELLIPSIS
    [(25.9946628..., 41.5219091...)]
    """
    start = time.perf_counter()
    coefficients = state_polynomial(system, K, parameter, interval, sign, **fixed)
    key, interval = system.parameter_key(parameter), tuple(float(x) for x in interval)
    if len(coefficients) == 1:   # certified stable (or not) over any interval: it would say nothing of the value
        raise StudyError(f"{key}: does not enter the {'open' if K is None else 'closed'} loop's state matrix here "
                         "(the parameter acts on nothing that moves its poles), so its stability cannot change "
                         "over the interval; certify a parameter that moves the poles")
    cert = _CERTIFICATES.get(lambda *c: certify_polynomial(c, interval, key), *coefficients, extra=(key, interval))
    return dataclasses.replace(cert, seconds=time.perf_counter() - start)


#: certificates made in this process, by the coefficients of their polynomial, parameter and interval
_CERTIFICATES = ArrayCache(64)
