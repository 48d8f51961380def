"""Stability limits, root loci and H2 norms of the blade in open and closed loop.

The thesis (chapter 5, figures 5.37-5.52) asks, for the wide blade, how
large a cutting load the blade bears before it flutters or diverges, with
and without feedback;
how the eigenvalues move as the load grows (root loci); and how the
vibration (the H2 norm of the deflection, the blade's energy) grows with the
cutting load and with the tension. Each question is answered here over one
affine parameter of a model (``load.K.value``, ``tension``, ``speed``...): the
model's matrices are recombined at each value (:meth:`ParametricSystem.at`),
never rebuilt.

Open and closed loop
--------------------
``K = None`` is the open loop: the blade's own eigenvalues (the solver of
:func:`sawblade.modes.eigenmodes`, as :func:`sawblade.modes.instability_onset`
uses, so the two agree), with the negative stiffness of its electromagnets
(part of the model's stiffness) and, where the model has actuators and
sensors, the poles of their own dynamics. Those filters are driven by the
blade but do not act back on it, so they simply join the blade's eigenvalues;
a voltage-driven magnet's back-EMF does couple its coil to the blade, and
then the eigenvalues of the whole plant's state matrix
(:func:`sawblade.plant.plant_matrices`) are used instead.

With a controller ``K`` (from the sensor outputs to the actuator commands,
for ``u = -K y``) the closed-loop state matrix of the plant and ``K`` is formed
at each value, as :func:`sawblade.control.synthesis.closed_loop_poles` does.

Stability threshold
-------------------
The spectral abscissa ``alpha = max Re(lambda)`` [1/s] decides. The loop
counts as unstable where some eigenvalue has ``Re(lambda) > -margin +
tol(lambda)``, with ``tol(lambda) = 1e-9 |lambda|`` plus ``1e3 eps max
|lambda|`` (the rounding band that
:func:`sawblade.control.synthesis.closed_loop_poles`' stability test uses):
an undamped, gyroscopic conservative blade with its eigenvalues on the
imaginary axis counts as stable, and the crossing of a damped loop is
moved by less than ``1e-9 |lambda| / (d sigma / d p)``. A positive
``margin`` asks for a decay rate: the "limit" is then where the slowest
mode's decay rate falls to ``margin``. Where the blade's solver knows an
eigenvalue's rounding to be larger (:attr:`sawblade.modes.Modes.rounding_scale`:
a load or support far stiffer or more damped than the blade), its band
grows to hold it. (:func:`sawblade.modes.instability_onset` uses the axis
band of :mod:`sawblade.lti.stability`, ``1e-9 max(|lambda|, 1)`` plus each
mode's rounding, which can put its onset a few parts in a million away.)

H2 norms
--------
:func:`h2_curves` (:mod:`sawblade.closedloop.h2`) gives the H2 norms of the
deflection and of the blade's energy over the same parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..bounds import MAX_COUNT, check_bisection_tolerance, check_number, check_size
from ..errors import StudyError
from ..lti.stability import AXIS_ATOL
from ..lti.statespace import smallest_eigenpairs
from ..modes import eigenmodes, mode_count
from .h2 import h2_curves, h2_loops

__all__ = ["StabilityLimit", "spectrum", "closed_loop_abscissa", "stability_limit", "root_locus", "h2_curves",
           "loop_limits", "ROUNDING", "NEAR_LOWER"]

#: Relative rounding band of each eigenvalue's real part (times its ``|lambda|``).
ROUNDING = 1e-9
#: A crossing this close above a marginally stable ``lower`` (fraction of the range) is flagged as first-order growth.
NEAR_LOWER = 1e-3


# ----------------------------------------------------------------------------------------------
# Spectra


def _coupled_transducers(model):
    """True if an actuator's dynamics act back on the blade (a voltage-driven magnet's back-EMF)."""
    return any(getattr(a, "model", None) == "electromagnet" and getattr(a, "drive", "current") == "voltage"
               for a in model.actuators)


def _transducer_poles(model):
    """Poles of the actuators' and sensors' own dynamics [1/s] (uncoupled ones only)."""
    from ..transducers import actuator_dynamics, sensor_dynamics

    blocks = [actuator_dynamics(a)[0] for a in model.actuators] + [sensor_dynamics(s)[0] for s in model.sensors]
    poles = [np.linalg.eigvals(A) for A in blocks if A.size]
    return np.concatenate(poles) if poles else np.zeros(0, dtype=complex)


def _state_matrix(model, K, point):
    """Open-loop plant or closed-loop state matrix at a parameter point."""
    from ..plant import plant_matrices

    system = model.at(**point)
    A, B, C, D, _ = plant_matrices(system, model.actuators, model.sensors)
    if K is None:
        return A
    from ..lti.loops import lft_matrices

    return lft_matrices(A, B, C, D, 0, 0, K, -1)[0]


def spectrum(model, K, parameter, value, vectors=False):
    """Eigenvalues of the open or closed loop at one parameter value.

    Parameters
    ----------
    model : ParametricSystem
        The blade (with its actuators and sensors when ``K`` is given).
    K : control.StateSpace or None
        Controller for ``u = -K y``; None for the open loop (see the module notes).
    parameter : str
        An affine parameter of the model (``load.0.value``, ``tension``...).
    value : float
        Its value [SI units of the parameter].
    vectors : bool
        Also return eigenvectors (open loop: blade mode shapes in the model's
        coordinates; closed loop: state vectors).

    Returns
    -------
    eigenvalues : ndarray of complex
        Open loop without coupled transducers: one per blade mode (the member
        of each pair with ``Im > 0``) followed by the transducer poles; otherwise
        every eigenvalue of the state matrix. [1/s]
    vectors : ndarray, optional
        Columns matching ``eigenvalues`` (open loop: the blade modes only).
    """
    lam, X, _ = _spectrum(model, K, model.parameter_key(parameter), value, vectors)
    return (lam, X) if vectors else lam


def _spectrum(model, K, key, value, vectors=False):
    """:func:`spectrum`'s ``(eigenvalues, vectors or None, rounding scales or None)``: the scales those of
    :attr:`sawblade.modes.Modes.rounding_scale` for the blade's modes (0 for the transducers' poles), None where
    the whole state matrix was decomposed (see :func:`_rounding_scale`)."""
    point = {key: float(value)}
    if K is None and not _coupled_transducers(model):
        modes = eigenmodes(model.at(**point), with_vectors=vectors)
        transducers = _transducer_poles(model)
        lam = np.concatenate([modes.eigenvalues, transducers])
        blade = np.broadcast_to(np.asarray(modes.rounding_scale, dtype=float), modes.eigenvalues.shape)
        return lam, modes.vectors, np.concatenate([blade, np.zeros(transducers.size)])
    if (not model.actuators or not model.sensors) and K is not None:
        raise StudyError("a closed loop needs a model with at least one actuator and one sensor")
    A = _state_matrix(model, K, point)
    if not vectors:
        return np.linalg.eigvals(A), None, None
    lam, X = np.linalg.eig(A)
    return lam, X, None


def _blade_modes(lam, vectors, transducers, n, count):
    """The lowest ``count`` blade modes ``(eigenvalues, unit mode shapes)`` of an uncoupled plant decomposed whole,
    or None.

    ``lam`` and ``vectors(columns)`` are the plant's eigenvalues and eigenvectors in its states (the blade's
    ``[q, q']`` first), as :func:`h2_curves` records them. The plant is block triangular (no transducer acts
    back on the blade), so its spectrum is the blade's and the transducers' poles: the eigenvalue nearest each
    of ``transducers`` is set aside, the rest ordered as :func:`sawblade.modes.eigenmodes` orders the blade's
    (:func:`sawblade.modes.select_modes`), and each mode's shape is the ``q`` part of its vector, made unit as
    there. None where the eigenvalues left are not the blade's ``2 n``.
    """
    from ..modes import select_modes

    rest = np.ones(lam.size, dtype=bool)
    for pole in transducers:
        left = np.flatnonzero(rest)
        rest[left[np.argmin(np.abs(lam[left] - pole))]] = False
    blade = np.flatnonzero(rest)
    if blade.size != 2 * n:
        return None
    chosen = blade[select_modes(lam[blade], n)[:count]]
    q = vectors(chosen)[:n]
    norms = np.linalg.norm(q, axis=0)
    return lam[chosen], q / np.where(norms > 0, norms, 1.0)


def _upper_by_magnitude(lam, X):
    """The eigenvalues with ``Im >= 0``, ascending in magnitude, and a function building their vectors' columns
    (``X`` an array, or a function of the columns of ``lam``: those the tracking asks for only, see
    :func:`sawblade.sweep.sweep_points`)."""
    keep = np.flatnonzero(lam.imag >= 0.0)
    keep = keep[np.argsort(np.abs(lam[keep]), kind="stable")]
    if callable(X):
        return lam[keep], lambda columns: X(keep[columns])
    return lam[keep], lambda columns: X[:, keep[columns]]


class _OwnSpectra(dict):
    """``{value: (A, eigenvalues, vectors, radius)}`` that :func:`loop_limits` has its H2 curves fill for one
    loop and hands to that loop's limit and locus: each entry's ``A`` is that loop's state matrix by construction,
    so :func:`_known` takes it without building the matrix again to compare."""


def _known(spectra, model, K, key, value):
    """The entry of ``spectra`` (as :func:`h2_curves` fills it) at ``value``, if of this loop's state matrix
    exactly; else None (a :class:`_OwnSpectra` entry is taken as it is)."""
    found = (spectra or {}).get(float(value))
    if found is None or isinstance(spectra, _OwnSpectra):
        return found
    A = _state_matrix(model, K, {key: float(value)})
    return found if found[0].shape == A.shape and np.array_equal(found[0], A) else None


def _rounding_scale(lam, scale=None):
    """Each eigenvalue's rounding scale [1/s] in :func:`_excess` (times ``1e3 eps``, its band's absolute part):
    the spectral radius of the whole spectrum ``lam``, or the solver's own scale of that eigenvalue
    (``scale``, as :attr:`sawblade.modes.Modes.rounding_scale`) where larger. A root locus's stability codes
    use the same (:func:`sawblade.sweep.modes_dataset`'s ``rounding``: ``AXIS_RTOL = ROUNDING``,
    ``AXIS_ATOL = 1e3 eps``)."""
    radius = float(np.max(np.abs(lam))) if lam.size else 0.0
    return np.full(lam.shape, radius) if scale is None else np.maximum(radius, scale)


def _abscissa(lam):
    """Spectral abscissa [1/s] of a set of eigenvalues."""
    return float(np.max(lam.real)) if lam.size else -math.inf


def _excess(lam, margin, scale=None):
    """``max_k (Re lam_k + margin - tol_k)`` [1/s]: positive where the loop counts as unstable.

    ``tol_k = ROUNDING |lam_k| + 1e3 eps s_k``, ``s_k`` the spectral radius
    (or, where larger, the solver's own rounding scale of ``lam_k``,
    ``scale``: :func:`_rounding_scale`): each eigenvalue's own rounding band,
    as :func:`sawblade.control.synthesis.closed_loop_poles`' stability test
    uses, so that imaginary-axis eigenvalues of an undamped blade count as
    stable while a damped loop's crossing is not moved. (A damper of 1e12
    N s/m leaves the blade's lowest modes growth rates of rounding, of either
    sign, up to 26 1/s: within their scale, far beyond the radius's band.)
    """
    if lam.size == 0:
        return -math.inf
    return float(np.max(_past_band(lam, margin, scale)))


def _past_band(lam, margin, scale=None):
    """Per eigenvalue, ``Re lam_k + margin - tol_k`` [1/s] (:func:`_excess`'s terms)."""
    return lam.real + margin - ROUNDING * np.abs(lam) - AXIS_ATOL * _rounding_scale(lam, scale)


def closed_loop_abscissa(model, K, parameter, value):
    """Largest real part of the loop's eigenvalues at one parameter value.

    Parameters
    ----------
    model : ParametricSystem
        The blade with its actuators and sensors.
    K : control.StateSpace or None
        Controller for ``u = -K y``; None for the open loop (the blade's own
        eigenvalues with its transducers' poles: see the module notes).
    parameter : str
        An affine parameter (``load.0.value`` [N, N/m], ``tension`` [N],
        ``speed`` [m/s]...).
    value : float
        Its value.

    Returns
    -------
    float
        ``max Re(lambda)`` [1/s]; negative when the loop is stable.
    """
    return _abscissa(spectrum(model, K, parameter, value))


# ----------------------------------------------------------------------------------------------
# Stability limits


@dataclass(frozen=True)
class StabilityLimit:
    """The smallest parameter value at which a loop loses stability.

    Attributes
    ----------
    parameter : str
        The canonical parameter name (``load.0.value``...).
    limit : float
        The first unstable value found (the upper end of the final bracket)
        [SI units of the parameter]; ``lower`` if unstable there already;
        ``inf`` if stable over the whole range.
    bracket : tuple of float
        ``(stable, unstable)`` values around the limit, ``tolerance`` apart
        (relative); ``(lower, lower)`` or ``(upper, inf)`` in the two edge cases.
    status : str
        ``"crossing"``, ``"stable over the range"`` or ``"unstable at lower"``.
    kind : str or None
        ``"flutter"`` (a complex pair crosses) or ``"divergence"`` (a real
        eigenvalue crosses through zero); None when stable over the range.
    eigenvalue : complex or None
        The eigenvalue with the largest real part at ``limit`` [1/s].
    frequency_hz : float or None
        ``|Im(eigenvalue)| / 2 pi`` [Hz] (0 for divergence).
    evaluations : int
        Values whose stability was judged (scan and narrowing; a spectrum
        computed there, or a certified one reused: see :func:`stability_limit`).
    abscissa_at_lower : float
        The spectral abscissa at ``lower`` [1/s].
    margin : float
        The decay rate asked for [1/s] (see :func:`stability_limit`).
    marginal_at_lower : bool
        True when the loop sits on the stability boundary at ``lower`` (within
        the rounding band: an undamped blade, eigenvalues on the imaginary
        axis). A crossing found above it is then where the growth first
        exceeds the rounding band, not a physical threshold.
    loop : str
        ``"open"`` or ``"closed"``.
    note : str
        What the result means, in words.
    """

    parameter: str
    limit: float
    bracket: tuple
    status: str
    kind: str | None
    eigenvalue: complex | None
    frequency_hz: float | None
    evaluations: int
    abscissa_at_lower: float
    margin: float
    marginal_at_lower: bool
    loop: str
    note: str

    @property
    def stable_over_range(self):
        """True if the loop stayed stable over the whole range searched."""
        return self.status == "stable over the range"

    def summary(self):
        """A JSON-ready dict of the result."""
        lam = self.eigenvalue
        return {"parameter": self.parameter, "limit": self.limit, "bracket": list(self.bracket),
                "status": self.status, "kind": self.kind,
                "eigenvalue": None if lam is None else [lam.real, lam.imag],
                "frequency_hz": self.frequency_hz, "evaluations": self.evaluations,
                "abscissa_at_lower": self.abscissa_at_lower, "margin": self.margin,
                "marginal_at_lower": self.marginal_at_lower, "loop": self.loop,
                "note": self.note}


def stability_limit(model, parameter, K=None, upper=None, lower=0.0, tolerance=1e-6, samples=21, margin=0.0,
                    progress=False, spectra=None):
    """The smallest value of a parameter in ``[lower, upper]`` at which the loop is unstable.

    Parameters
    ----------
    model : ParametricSystem
        The blade (with actuators and sensors when ``K`` is given).
    parameter : str
        An affine parameter: a cutting load ``load.K.value`` [N or N/m],
        ``tension`` [N], ``speed`` [m/s]...
    K : control.StateSpace, optional
        Controller for ``u = -K y``; None for the open loop.
    upper : float
        Upper end of the range searched (required).
    lower : float
        Lower end.
    tolerance : float
        Relative width of the final bracket.
    samples : int
        Points of the scan over ``[lower, upper]`` that brackets the FIRST
        crossing (a loop may restabilise further on, and a narrow unstable
        window between two scan points is missed: raise ``samples`` then).
    margin : float
        Decay rate required [1/s]: unstable means ``alpha > -margin + tol``
        (see the module notes). 0 asks for plain stability.
    progress : bool or str
        A progress bar on stderr over the spectra (a string: its title).
    spectra : dict, optional
        As :func:`h2_curves` fills it: at a scan value between ``lower`` and
        the bracket, a spectrum of this loop's state matrix exactly, certified
        (its ``radius``) below the threshold by more than its error
        (:func:`_certified_stable`), decides that value stable without a
        spectrum (the open loop's own spectrum is the blade's: none is taken).
        The result is the same, bit for bit.

    Returns
    -------
    StabilityLimit

    Notes
    -----
    After the scan, the bracket ``(last stable, first unstable)`` is narrowed
    on the sign of ``alpha + margin - tol`` (:func:`_narrow`: the ITP method,
    regula falsi held to bisection's count of steps). An undamped blade under a
    lateral (circulatory) cutting load is unstable from zero load on (the
    moving blade's complex modes are excited at first order in the load).
    Two results say so: ``status = "unstable at lower"`` when the growth at
    ``lower`` is above the rounding band already (``lower > 0``, or any
    ``margin > 0``); and, from a marginally stable ``lower`` (eigenvalues on
    the imaginary axis), a crossing with ``marginal_at_lower = True`` at the
    load where the growth leaves the rounding band, within
    :data:`NEAR_LOWER` of the range above ``lower``, with a note saying so.
    A little damping gives a finite, physical threshold. (An undamped
    system can also have a physical threshold above a marginal ``lower``:
    two modes that coalesce into flutter, or a divergence; then the crossing
    lies well inside the range and no note is added.)
    """
    if upper is None:
        raise StudyError("stability_limit: give the upper end of the range (upper=...)")
    # before, ValueErrors, and NaN or fractional values taken (margin = nan: every loop 'stable over the range')
    lower, upper = check_number("lower", lower), check_number("upper", upper)
    if not upper > lower:
        raise StudyError(f"stability_limit: upper = {upper:g} must exceed lower = {lower:g}")
    samples = check_size("samples", samples, 2, MAX_COUNT)
    tolerance = check_bisection_tolerance("tolerance", tolerance)
    margin = check_number("margin", margin, 0.0, unit="1/s")
    key = model.parameter_key(parameter)
    loop = "open" if K is None else "closed"
    judged = set()   # the values whose stability was decided (a spectrum computed or a certified one reused)
    from ..progress import progress_bar

    bar = progress_bar(progress, f"stability limit over {key}", unit="eig")

    def excess(value):
        """How far the loop is past the threshold at a value [1/s] (see :func:`_excess`), and the spectrum."""
        judged.add(float(value))
        lam, _, scale = _spectrum(model, K, key, value)
        bar.update(1)
        return _excess(lam, margin, scale), (lam, scale)

    def known_stable(value):
        found = None if spectrum_is_blades else _known(spectra, model, K, key, value)
        if found is None or not _certified_stable(found[1], found[3], margin):
            return False
        judged.add(float(value))
        bar.update(1)
        return True

    spectrum_is_blades = K is None and not _coupled_transducers(model)

    def stiffness(value):
        judged.add(float(value))
        return _symmetric_stiffness_eigenvalues(model, key, value)

    try:
        return _scan_and_narrow(key, excess, lower, upper, tolerance, samples, margin, loop, lambda: len(judged),
                                known_stable if spectra else None,
                                stiffness if spectrum_is_blades and margin == 0.0 else None)
    finally:
        bar.close()


def _certified_stable(lam, radius, margin):
    """True if every eigenvalue within ``radius`` of one of ``lam`` is below :func:`_excess`'s threshold, by
    more than ``radius`` again plus the threshold's rounding band (so that a dense solver decides the same).

    The excess moves by at most ``radius (1 + ROUNDING + 1e3 eps)`` when each eigenvalue moves by
    ``radius``; the band ``ROUNDING max |lam|`` also covers the rounding of the plant's decomposition, which
    ``radius`` (of the loop in its modal coordinates) leaves out. None (no certified radius) is never stable here.
    """
    if radius is None or lam.size == 0:
        return False
    moved = radius * (1.0 + ROUNDING + 1e3 * np.finfo(float).eps)
    return _excess(lam, margin) < -(2.0 * moved + ROUNDING * float(np.max(np.abs(lam))))


def _symmetric_stiffness_eigenvalues(model, key, value):
    """The eigenvalues of the blade's stiffness at a value [N/m per unit coordinate], ascending, where it is
    symmetric (no follower load), else None."""
    import scipy.linalg

    stiffness = model.at(**{key: float(value)}).stiffness
    if not np.array_equal(stiffness, stiffness.T):
        return None
    return scipy.linalg.eigvalsh(stiffness, check_finite=False)


def _negative_count(eigenvalues):
    """How many of a symmetric stiffness's ``eigenvalues`` are negative beyond their rounding (None for None)."""
    if eigenvalues is None:
        return None
    return int(np.sum(eigenvalues < -AXIS_ATOL * float(np.max(np.abs(eigenvalues)))))


def _scan_and_narrow(key, excess, lower, upper, tolerance, samples, margin, loop, evaluations, known_stable=None,
                     stiffness=None):
    """:func:`stability_limit`'s scan and the narrowing of its bracket (:func:`_narrow`) on
    ``excess(value) -> (excess, (eigenvalues, rounding scales or None))``; ``known_stable(value)``, True where a
    scan value is decided stable without ``excess`` (computed there after all if it ends the scan's stable run:
    the narrowing starts from its excess).

    ``stiffness(value)``: the ascending eigenvalues of the blade's stiffness where it is symmetric (else None),
    for an open loop asked for plain stability. Where more of them are negative at a stable scan value than at
    the one before, a stiffness eigenvalue passed zero in between: the loop diverges from there (an odd count of
    negative stiffness eigenvalues leaves ``det(lambda^2 M + lambda (D + G) + K)`` negative at ``lambda = 0``
    and positive for large real ``lambda``, so a real eigenvalue is positive, whatever the gyroscopic coupling
    and damping), although the count is even again at the scan value (gyroscopic stabilisation) or the growth
    lies within the rounding band there. The limit is then that zero of the stiffness eigenvalue, narrowed on
    its sign.
    """
    first, lowest = excess(lower)
    lam_lower = lowest[0]
    alpha_lower = _abscissa(lam_lower)
    # on the boundary within rounding at lower (undamped: eigenvalues on the imaginary axis)
    band = 2.0 * ROUNDING * float(np.max(np.abs(lam_lower))) if lam_lower.size else 0.0
    marginal = abs(alpha_lower + margin) <= band
    threshold = f"alpha > {-margin:g} 1/s" if margin else "alpha > 0"

    def result(limit, bracket, status, lam, note):
        kind, z, hz = _crossing(*lam) if lam is not None else (None, None, None)
        return StabilityLimit(key, limit, bracket, status, kind, z, hz, evaluations(), alpha_lower, margin, marginal,
                              loop, note.format(kind=kind, hz=hz))

    if first > 0.0:
        return result(lower, (lower, lower), "unstable at lower", lowest,
                      f"{loop} loop unstable already at {key} = {lower:g} ({threshold}: alpha = {alpha_lower:.4g} "
                      "1/s, {kind} at {hz:.4g} Hz); an undamped blade under a lateral cutting load is unstable from "
                      "zero load: add damping, or ask for a smaller margin")
    grid = np.linspace(lower, upper, int(samples))
    lo = hi = lam_hi = None
    excess_of_scan = {float(lower): first}
    negative = _negative_count(stiffness(lower)) if stiffness is not None else None
    for a, b in zip(grid[:-1], grid[1:]):
        if known_stable is not None and known_stable(float(b)):
            excess_of_scan[float(b)] = None
            continue
        value, lam = excess(b)
        if value > 0.0:
            lo, hi, lam_hi = float(a), float(b), lam
            break
        excess_of_scan[float(b)] = value
        if negative is not None:
            now = _negative_count(stiffness(b))
            if now is not None and now > negative:
                return _stiffness_crossing(stiffness, negative, now, float(a), float(b), tolerance, result, key,
                                           loop)
            negative = now
    if hi is None:
        return result(math.inf, (upper, math.inf), "stable over the range", None,
                      f"{loop} loop stable for {key} in [{lower:g}, {upper:g}] ({threshold} nowhere on a scan of "
                      f"{int(samples)} points)")
    f_lo = excess_of_scan[lo] if excess_of_scan[lo] is not None else excess(lo)[0]
    lo, hi, lam_hi = _narrow(excess, lo, f_lo, hi, value, lam_hi, tolerance)
    note = f"{loop} loop: {{kind}} at {key} = {hi:.7g} ({{hz:.4g}} Hz; {threshold}), stable at {lo:.7g}"
    if marginal and hi - lower <= NEAR_LOWER * (upper - lower):
        note += (f"; marginally stable at {key} = {lower:g} (eigenvalues on the imaginary axis) and unstable from "
                 "(nearly) the lower end on: the limit is where the growth leaves the rounding band, not a physical "
                 "threshold; an undamped blade under a lateral cutting load flutters at any load, so add damping "
                 "or ask for a margin")
    return result(hi, (lo, hi), "crossing", lam_hi, note)


def _stiffness_crossing(stiffness, index, count, a, b, tolerance, result, key, loop):
    """:func:`_scan_and_narrow`'s divergence where the ``index``-th stiffness eigenvalue (ascending) passes zero
    between the stable scan values ``a`` and ``b`` (``count`` negative at ``b``)."""
    def negative(value):   # positive where that eigenvalue is negative: the loop diverges
        eigenvalues = stiffness(value)
        return (-float(eigenvalues[index]) if eigenvalues is not None else math.inf), (np.zeros(1, complex), None)

    f_a = min(negative(a)[0], 0.0)
    f_b = negative(b)[0]
    lo, hi, _ = _narrow(negative, a, f_a, b, f_b, None, tolerance)
    return result(hi, (lo, hi), "crossing", (np.zeros(1, complex), None),
                  f"{loop} loop: divergence at {key} = {hi:.7g} (0 Hz; alpha > 0), stable at {lo:.7g}: a stiffness "
                  "eigenvalue passes "
                  f"zero there, between the stable scan values {a:.7g} and {b:.7g} ({count} negative at {b:.7g}, "
                  "where the gyroscopic coupling or the rounding band hides the divergence)")


def _narrow(excess, lo, f_lo, hi, f_hi, lam_hi, tolerance):
    """Shrink a bracket ``(lo, hi)`` with ``excess(lo) <= 0 < excess(hi)`` to a relative width ``tolerance``.

    The ITP method (interpolate, truncate, project; Oliveira and Takahashi,
    ACM TOMS 47, 2020): a regula-falsi point, moved towards the midpoint by
    ``0.2 w^2 / w_0`` (``w`` the bracket's width, ``w_0`` the first), then
    projected into the interval around the midpoint that keeps the count of
    evaluations within one of bisection's. The same guarantee as bisection:
    ``lo`` stable, ``hi`` unstable, ``hi - lo <= tolerance max(|lo|, |hi|)``;
    near a simple crossing the excess is smooth and the bracket closes in a
    few evaluations instead of ``log2(w_0 / (tolerance |hi|))``.

    Returns
    -------
    tuple
        ``(lo, hi, spectrum at hi)``.
    """
    tiny = np.finfo(float).tiny
    half_width = 0.5 * tolerance * max(abs(hi), abs(lo), tiny)      # the final bracket's half width
    kappa = 0.2 / (hi - lo)
    most = max(math.ceil(math.log2((hi - lo) / (2.0 * half_width))), 0) + 1
    j = 0
    while hi - lo > tolerance * max(abs(hi), abs(lo), tiny):
        mid = 0.5 * (lo + hi)
        falsi = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if math.isfinite(f_lo) else mid
        side = math.copysign(1.0, mid - falsi)
        shift = kappa * (hi - lo) ** 2
        x = falsi + side * shift if shift <= abs(mid - falsi) else mid
        radius = max(half_width * 2.0 ** (most - j) - 0.5 * (hi - lo), 0.0)
        if abs(x - mid) > radius:
            x = mid - side * radius
        value, lam = excess(x)
        if value > 0.0:
            hi, f_hi, lam_hi = x, value, lam
        else:
            lo, f_lo = x, value
        j += 1
    return lo, hi, lam_hi


def _crossing(lam, scale=None):
    """What the fastest-growing eigenvalue does: kind, eigenvalue and frequency [Hz].

    The fastest-growing is the one with the largest real part or, given the
    solver's rounding ``scale``, the one furthest past its band in :func:`_excess`:
    near a divergence the inverse route can give a far larger mode a larger real
    part, still within its band.

    Real (divergence) when ``|Im| <= 1e-6`` times the spectral radius: near a
    double root at zero the computed pair may carry an imaginary part of
    order ``sqrt(eps)`` of the spectrum, far below any flutter frequency.
    """
    k = int(np.argmax(lam.real if scale is None else _past_band(lam, 0.0, scale)))
    z = complex(lam[k])
    radius = float(np.max(np.abs(lam)))
    kind = "divergence" if abs(z.imag) <= 1e-6 * max(radius, 1.0) else "flutter"
    hz = 0.0 if kind == "divergence" else abs(z.imag) / (2.0 * math.pi)
    if z.imag < 0:
        z = z.conjugate()
    return kind, z, hz


# ----------------------------------------------------------------------------------------------
# Root loci


def root_locus(model, parameter, values, K=None, count=None, progress=False, spectra=None):
    """Eigenvalues of the open or closed loop over a parameter, modes tracked.

    Parameters
    ----------
    model : ParametricSystem
        The blade (with actuators and sensors when ``K`` is given).
    parameter : str
        An affine parameter (``load.0.value``...).
    values : array_like
        Its values [SI units].
    K : control.StateSpace, optional
        Controller for ``u = -K y``; None for the open loop.
    count : int, optional
        Tracked eigenvalues (default 8, or all there are where fewer; more than there are is refused): open
        loop, the lowest blade modes by
        frequency, as :func:`sawblade.sweep.sweep_model` tracks them (the
        transducers' own, fixed poles are left out); closed loop (and an open
        loop with voltage-driven magnets), the ``count`` eigenvalues of
        smallest magnitude at the first value, one per conjugate pair,
        including the controller's and the transducers' own poles there.
    progress : bool or str
        A progress bar on stderr over the eigenvalue problems solved (the
        values and the tracking's intermediate ones; a string: its title).
    spectra : dict, optional
        ``{value: (A, eigenvalues, vectors, radius)}`` of the loop's state
        matrix already decomposed, as :func:`h2_curves` fills it (``vectors``
        building the eigenvectors' columns asked for), used at a value whose state
        matrix is ``A`` exactly: a closed loop takes that decomposition; the
        open loop its spectral abscissa and its blade modes (the plant's
        eigenvalues less the transducers' poles, :func:`_blade_modes`), no
        eigenvalue problem solved there.

    Returns
    -------
    xarray.Dataset
        As :func:`sawblade.sweep.modes_dataset` (``growth_rate`` [1/s],
        ``frequency`` [rad/s]...), with attributes ``loop`` (``"open"`` or
        ``"closed"``), ``controller_order`` and ``spectral_abscissa`` (over
        ``values``, from every eigenvalue, not only the tracked ones).
    """
    from ..progress import progress_bar
    from ..sweep import candidate_count, modes_dataset, parameter_info, sweep_points, sweep_values

    key = model.parameter_key(parameter)
    # before, no values failed in min() (a ValueError), a matrix of them in a conversion (a TypeError), and a
    # million were solved
    values = sweep_values(values, key)
    abscissa = {}  # by value: tracking may solve intermediate values too

    def known(value):
        """``(eigenvalues, vectors)`` of ``spectra`` at ``value``, if of this loop's state matrix."""
        found = _known(spectra, model, K, key, value)
        return None if found is None else found[1:3]

    if K is None and not _coupled_transducers(model):
        count = mode_count(count, model.size, default=8)   # None: 8, or all there are
        candidates = candidate_count(count, model.size)
        transducers = _transducer_poles(model)

        def refine(value):  # between the values, for the tracking only: the lowest modes suffice
            modes = eigenmodes(model.at(**{key: float(value)}), count=candidates, method="arnoldi")
            return modes.eigenvalues[:candidates], modes.vectors[:, :candidates]

        def solve(value):
            found = known(value)
            if found is not None:   # the plant's whole spectrum known: its blade modes are the tracked ones
                abscissa[float(value)] = _abscissa(found[0])
                blade = _blade_modes(*found, transducers, model.size, candidates)
                return refine(value) if blade is None else (*blade, _rounding_scale(found[0])[:candidates])
            lam, X, scale = _spectrum(model, None, key, value, vectors=True)
            abscissa[float(value)] = _abscissa(lam)
            return lam[:candidates], X[:, :candidates], _rounding_scale(lam, scale)[:candidates]
    else:
        def solve(value):
            lam, X = known(value) or spectrum(model, K, key, value, vectors=True)
            abscissa[float(value)] = _abscissa(lam)
            return (*_upper_by_magnitude(lam, X), _rounding_scale(lam).max(initial=0.0))

        first = known(values[0])
        lam0 = first[0] if first is not None else spectrum(model, K, key, values[0])
        upper = int(np.sum(lam0.imag >= 0.0))
        count = mode_count(count, upper, what=f"the loop's eigenvalues of frequency >= 0 at {key} = {values[0]:g}",
                           default=8)

        def refine(value):  # between the values, for the tracking only: the smallest eigenvalues suffice
            A = _state_matrix(model, K, {key: float(value)})
            found = smallest_eigenpairs(A, 4 * count + 16)
            if found is None:
                lam, X = np.linalg.eig(A)
            else:
                lam, X = found
            return _upper_by_magnitude(lam, X)
    bar = progress_bar(progress, f"root locus over {key}", unit="eig")

    def ticked(function):
        def solved(value):
            out = function(value)
            bar.update(1)
            return out
        return solved

    try:
        eigenvalues, rounding = sweep_points(ticked(solve), values, count, key, progress=False,
                                             refine=ticked(refine), with_rounding=True)
    finally:
        bar.close()
    units, long_name = parameter_info(model, key)
    ds = modes_dataset(key, values, eigenvalues, units, long_name, rounding)
    ds.attrs["loop"] = "open" if K is None else "closed"
    if K is None:
        order = 0
    else:
        from ..lti.statespace import matrices

        order = int(matrices(K, "K")[0].shape[0])
    ds.attrs["controller_order"] = order
    ds["spectral_abscissa"] = ((key,), np.array([abscissa[float(v)] for v in values]), {"units": "1/s", "long_name": "spectral abscissa"})
    return ds


# ----------------------------------------------------------------------------------------------
# Several loops at once


def loop_limits(model, parameter, loops, upper, lower=0.0, tolerance=1e-6, samples=21, margin=0.0, values=None,
                disturbances=None, workers=None, progress=False):
    """:func:`stability_limit`, and on ``values`` :func:`root_locus` and :func:`h2_curves`, of several loops.

    The H2 curves of every loop are computed first, value by value, the
    values in threads, one decomposition of the plant at each value serving
    every loop (:func:`h2_curves` of one loop does the same at each value);
    then the loops' stability limits, in threads at once (the eigenvalue
    solvers release the GIL; a closed loop's scan decided stable by a
    certified spectrum of its H2 curves where their values coincide), and
    their root loci, from the decompositions of the H2 curves. The numbers
    are those of one loop after another.

    Parameters
    ----------
    model, parameter, upper, lower, tolerance, samples, margin
        As :func:`stability_limit`.
    loops : dict
        ``{name: K}``; ``K`` None for the open loop.
    values : array_like, optional
        Values [SI units] of the root loci and H2 curves (None: limits only).
    disturbances : sequence of positions, optional
        As :func:`h2_curves`.
    workers : int, optional
        Loops (values, for the H2 curves) at once (default: one per usable
        core, at most one per loop); the BLAS threads are shared out between them.
    progress : bool or str
        Progress bars on stderr, one per loop and step, one for the H2 norms
        of all loops (a string: the title they start with, e.g. the study and
        its stage).

    Returns
    -------
    dict
        ``{name: (StabilityLimit, root locus or None, H2 curves or None)}`` in the order of ``loops``.
    """
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import threadpool_limits

    from ..bounds import blas_threads, usable_cores

    names = list(loops)

    def label(name, what):
        if not progress:
            return False
        return f"{progress}: {name}: {what}" if isinstance(progress, str) else f"{name}: {what}"

    # each loop decomposed once at each value, for its H2 norms, limit and locus
    spectra = {name: _OwnSpectra() for name in names}

    def limit(name):
        return stability_limit(model, parameter, loops[name], upper=upper, lower=lower, tolerance=tolerance,
                               samples=samples, margin=margin, progress=label(name, "stability limit"),
                               spectra=spectra[name])

    def locus(name):
        if values is None:
            return None
        return root_locus(model, parameter, values, loops[name], progress=label(name, "root locus"),
                          spectra=spectra[name])

    def curves(pool_map):
        if values is None:
            return {name: None for name in names}
        from ..progress import progress_bar

        key = model.parameter_key(parameter)
        # one bar: the loops' norms come value by value together
        title = progress and (f"{progress}: H2 norms ({', '.join(names)})" if isinstance(progress, str)
                              else f"H2 norms ({', '.join(names)})")
        bar = progress_bar(title, f"H2 curves over {key}", np.asarray(values).size)
        try:
            return h2_loops(model, key, values, loops, disturbances, None, True, bar.update, spectra, pool_map)
        finally:
            bar.close()

    workers = max(1, min(int(usable_cores() if workers is None else workers), len(names)))
    if workers == 1:
        h2 = curves(map)
        limits = {name: limit(name) for name in names}
    else:
        with threadpool_limits(max(1, blas_threads() // workers)), ThreadPoolExecutor(workers) as pool:
            # the H2 curves value by value (one plant decomposition per value for every loop), then the limits
            h2 = curves(pool.map)
            limits = dict(zip(names, pool.map(limit, names)))
    # the root loci from the decompositions of the H2 curves, one after another (cheap; their bars then
    # end the stage in order)
    return {name: (limits[name], locus(name), h2[name]) for name in names}
