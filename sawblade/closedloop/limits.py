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
mode's decay rate falls to ``margin``. (:func:`sawblade.modes.instability_onset`
uses one band for all eigenvalues, ``1e-9`` times the largest ``|lambda|``,
which can put its onset a few parts in a million higher.)

H2 norms
--------
:func:`h2_curves` gives the H2 norm of the deflection at chosen points and
of the energy output of :func:`sawblade.plant.generalized_plant` per unit
disturbance force, open loop (``u = 0``) and closed. ``|z_E|^2 = q^T K q +
q'^T M q'`` is twice the blade's energy, so half the squared H2 norm of
``z_E`` is both the mean energy under a white force of unit intensity and
the time integral of the energy after a unit impulse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import StudyError
from ..lti.statespace import smallest_eigenpairs
from ..modes import eigenmodes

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
    point = {model.parameter_key(parameter): float(value)}
    if K is None and not _coupled_transducers(model):
        modes = eigenmodes(model.at(**point), with_vectors=vectors)
        lam = np.concatenate([modes.eigenvalues, _transducer_poles(model)])
        return (lam, modes.vectors) if vectors else lam
    if (not model.actuators or not model.sensors) and K is not None:
        raise StudyError("a closed loop needs a model with at least one actuator and one sensor")
    A = _state_matrix(model, K, point)
    if not vectors:
        return np.linalg.eigvals(A)
    lam, X = np.linalg.eig(A)
    return lam, X


def _upper_by_magnitude(lam, X):
    """The eigenvalues with ``Im >= 0`` and their vectors, ascending in magnitude."""
    keep = np.flatnonzero(lam.imag >= 0.0)
    keep = keep[np.argsort(np.abs(lam[keep]), kind="stable")]
    return lam[keep], X[:, keep]


def _abscissa(lam):
    """Spectral abscissa [1/s] of a set of eigenvalues."""
    return float(np.max(lam.real)) if lam.size else -math.inf


def _excess(lam, margin):
    """``max_k (Re lam_k + margin - tol_k)`` [1/s]: positive where the loop counts as unstable.

    ``tol_k = ROUNDING |lam_k| + 1e3 eps max |lam|``: each eigenvalue's own
    rounding band, as :func:`sawblade.control.synthesis.closed_loop_poles`'
    stability test uses, so that imaginary-axis eigenvalues of an undamped
    blade count as stable while a damped loop's crossing is not moved.
    """
    if lam.size == 0:
        return -math.inf
    size = np.abs(lam)
    floor = 1e3 * np.finfo(float).eps * float(np.max(size))
    return float(np.max(lam.real + margin - ROUNDING * size)) - floor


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
        Spectra computed (scan and bisection).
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
                    progress=False):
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
        raise ValueError("stability_limit: give the upper end of the range (upper=...)")
    lower, upper = float(lower), float(upper)
    if not upper > lower:
        raise ValueError(f"stability_limit: upper = {upper:g} must exceed lower = {lower:g}")
    if samples < 2:
        raise ValueError("stability_limit: samples must be at least 2")
    key = model.parameter_key(parameter)
    loop = "open" if K is None else "closed"
    margin = float(margin)
    evaluations = 0
    from ..sweep import progress_bar

    bar = progress_bar(progress, f"stability limit over {key}", unit="eig")

    def excess(value):
        """How far the loop is past the threshold at a value [1/s] (see :func:`_excess`), and the spectrum."""
        nonlocal evaluations
        evaluations += 1
        lam = spectrum(model, K, key, value)
        bar.update(1)
        return _excess(lam, margin), lam

    try:
        return _bisect(key, excess, lower, upper, tolerance, samples, margin, loop, lambda: evaluations)
    finally:
        bar.close()


def _bisect(key, excess, lower, upper, tolerance, samples, margin, loop, evaluations):
    """:func:`stability_limit`'s scan and bisection on ``excess(value) -> (excess, spectrum)``."""
    first, lam_lower = excess(lower)
    alpha_lower = _abscissa(lam_lower)
    # on the boundary within rounding at lower (undamped: eigenvalues on the imaginary axis)
    band = 2.0 * ROUNDING * float(np.max(np.abs(lam_lower))) if lam_lower.size else 0.0
    marginal = abs(alpha_lower + margin) <= band
    threshold = f"alpha > {-margin:g} 1/s" if margin else "alpha > 0"

    def result(limit, bracket, status, lam, note):
        kind, z, hz = _crossing(lam) if lam is not None else (None, None, None)
        return StabilityLimit(key, limit, bracket, status, kind, z, hz, evaluations(), alpha_lower, margin, marginal,
                              loop, note.format(kind=kind, hz=hz))

    if first > 0.0:
        return result(lower, (lower, lower), "unstable at lower", lam_lower,
                      f"{loop} loop unstable already at {key} = {lower:g} ({threshold}: alpha = {alpha_lower:.4g} "
                      "1/s, {kind} at {hz:.4g} Hz); an undamped blade under a lateral cutting load is unstable from "
                      "zero load: add damping, or ask for a smaller margin")
    grid = np.linspace(lower, upper, int(samples))
    lo = hi = lam_hi = None
    excess_of_scan = {float(lower): first}
    for a, b in zip(grid[:-1], grid[1:]):
        value, lam = excess(b)
        if value > 0.0:
            lo, hi, lam_hi = float(a), float(b), lam
            break
        excess_of_scan[float(b)] = value
    if hi is None:
        return result(math.inf, (upper, math.inf), "stable over the range", None,
                      f"{loop} loop stable for {key} in [{lower:g}, {upper:g}] ({threshold} nowhere on a scan of "
                      f"{int(samples)} points)")
    lo, hi, lam_hi = _narrow(excess, lo, excess_of_scan[lo], hi, value, lam_hi, tolerance)
    note = f"{loop} loop: {{kind}} at {key} = {hi:.7g} ({{hz:.4g}} Hz; {threshold})"
    if marginal and hi - lower <= NEAR_LOWER * (upper - lower):
        note += (f"; marginally stable at {key} = {lower:g} (eigenvalues on the imaginary axis) and unstable from "
                 "(nearly) the lower end on: the limit is where the growth leaves the rounding band, not a physical "
                 "threshold; an undamped blade under a lateral cutting load flutters at any load, so add damping "
                 "or ask for a margin")
    return result(hi, (lo, hi), "crossing", lam_hi, note)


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


def _crossing(lam):
    """What the fastest-growing eigenvalue does: kind, eigenvalue and frequency [Hz].

    Real (divergence) when ``|Im| <= 1e-6`` times the spectral radius: near a
    double root at zero the computed pair may carry an imaginary part of
    order ``sqrt(eps)`` of the spectrum, far below any flutter frequency.
    """
    k = int(np.argmax(lam.real))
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
        Tracked eigenvalues (default 8): open loop, the lowest blade modes by
        frequency, as :func:`sawblade.sweep.sweep_model` tracks them (the
        transducers' own, fixed poles are left out); closed loop (and an open
        loop with voltage-driven magnets), the ``count`` eigenvalues of
        smallest magnitude at the first value, one per conjugate pair,
        including the controller's and the transducers' own poles there.
    progress : bool or str
        A progress bar on stderr over the eigenvalue problems solved (the
        values and the tracking's intermediate ones; a string: its title).
    spectra : dict, optional
        ``{value: (A, eigenvalues, eigenvectors)}`` of the loop's state matrix
        already decomposed (by :func:`h2_curves`; the eigenvectors of the
        eigenvalues with ``Im >= 0`` at least), used at a value whose state
        matrix is ``A`` exactly: a closed loop takes that decomposition; the
        open loop its spectral abscissa, its tracked modes then solved for
        alone (the lowest, as between the values).

    Returns
    -------
    xarray.Dataset
        As :func:`sawblade.sweep.modes_dataset` (``growth_rate`` [1/s],
        ``frequency`` [rad/s]...), with attributes ``loop`` (``"open"`` or
        ``"closed"``), ``controller_order`` and ``spectral_abscissa`` (over
        ``values``, from every eigenvalue, not only the tracked ones).
    """
    from ..sweep import candidate_count, modes_dataset, parameter_info, progress_bar, sweep_points

    values = np.asarray(values, dtype=float)
    key = model.parameter_key(parameter)
    count = 8 if count is None else int(count)
    abscissa = {}  # by value: tracking may solve intermediate values too

    def known(value):
        """The eigendecomposition of ``spectra`` at ``value``, if it is of this loop's state matrix."""
        found = (spectra or {}).get(float(value))
        if found is None:
            return None
        A = _state_matrix(model, K, {key: float(value)})
        return found[1:] if found[0].shape == A.shape and np.array_equal(found[0], A) else None

    if K is None and not _coupled_transducers(model):
        count = min(count, model.size)
        candidates = candidate_count(count, model.size)
        transducers = _transducer_poles(model)

        def refine(value):  # between the values, for the tracking only: the lowest modes suffice
            modes = eigenmodes(model.at(**{key: float(value)}), count=candidates, method="arnoldi")
            return modes.eigenvalues[:candidates], modes.vectors[:, :candidates]

        def solve(value):
            found = known(value)
            if found is not None:   # the plant's whole spectrum known: the tracked modes alone are solved for
                abscissa[float(value)] = _abscissa(found[0])
                return refine(value)
            modes = eigenmodes(model.at(**{key: float(value)}), count=None)
            abscissa[float(value)] = _abscissa(np.concatenate([modes.eigenvalues, transducers]))
            return modes.eigenvalues[:candidates], modes.vectors[:, :candidates]
    else:
        def solve(value):
            lam, X = known(value) or spectrum(model, K, key, value, vectors=True)
            abscissa[float(value)] = _abscissa(lam)
            return _upper_by_magnitude(lam, X)

        first = known(values[0])
        lam0 = first[0] if first is not None else spectrum(model, K, key, values[0])
        count = min(count, int(np.sum(lam0.imag >= 0.0)))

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
        eigenvalues = sweep_points(ticked(solve), values, count, key, progress=False, refine=ticked(refine))
    finally:
        bar.close()
    units, long_name = parameter_info(model, key)
    ds = modes_dataset(key, values, eigenvalues, units, long_name)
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
    solvers release the GIL), and their root loci, from the decompositions
    of the H2 curves. The numbers are those of one loop after another.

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

    spectra = {name: {} for name in names}   # each loop decomposed once at each value, for its H2 norms and locus

    def limit(name):
        return stability_limit(model, parameter, loops[name], upper=upper, lower=lower, tolerance=tolerance,
                               samples=samples, margin=margin, progress=label(name, "stability limit"))

    def locus(name):
        if values is None:
            return None
        return root_locus(model, parameter, values, loops[name], progress=label(name, "root locus"),
                          spectra=spectra[name])

    def curves(pool_map):
        if values is None:
            return {name: None for name in names}
        from ..sweep import progress_bar

        key = model.parameter_key(parameter)
        # one bar: the loops' norms come value by value together
        title = progress and (f"{progress}: H2 norms ({', '.join(names)})" if isinstance(progress, str)
                              else f"H2 norms ({', '.join(names)})")
        bar = progress_bar(title, f"H2 curves over {key}", np.asarray(values).size)
        try:
            return _h2_loops(model, key, values, loops, disturbances, None, True, bar.update, spectra, pool_map)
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


# ----------------------------------------------------------------------------------------------
# H2 norms and vibration energy


def h2_curves(model, parameter, values, K=None, disturbances=None, performance=None, energy=True,
              progress=False, spectra=None):
    """H2 norms of the deflection and of the blade's energy over a parameter, open or closed loop.

    Parameters
    ----------
    model : ParametricSystem
        The blade with its actuators and sensors (a little damping: an
        undamped blade has no finite H2 norm).
    parameter : str
        An affine parameter (``load.0.value``, ``tension``...).
    values : array_like
        Its values [SI units].
    K : control.StateSpace, optional
        Controller for ``u = -K y``; None for the open loop (``u = 0``).
    disturbances : sequence of positions, optional
        Unit disturbance force points (default: the model's, as
        :func:`sawblade.plant.generalized_plant` chooses).
    performance : sequence of positions, optional
        Points whose deflection [m] is measured (default: the sensor points).
    energy : bool
        Also the energy output ``|z_E|^2 = q^T K q + q'^T M q'`` (twice the
        blade's kinetic plus strain energy).
    progress : bool or str
        A progress bar on stderr over the values (a string: its title).
    spectra : dict, optional
        Filled with ``{value: (A, eigenvalues, eigenvectors)}``: the loop's
        state matrix at each value and its eigendecomposition (the one the
        norms come from, its vectors in the states of ``A``; from the modal
        route, only those of the eigenvalues with ``Im >= 0``, the others
        zero), for :func:`root_locus`.

    Returns
    -------
    xarray.Dataset
        Over ``(parameter, disturbance)``: ``h2_deflection`` [m / (N s^1/2)],
        the H2 norm of the map from that disturbance force to the deflections
        at the performance points; with ``energy``, ``h2_energy`` [J^1/2 /
        (N s^1/2)] and ``mean_energy`` ``= h2_energy^2 / 2`` [J / (N^2 s)]:
        the mean blade energy under a white disturbance force of unit
        intensity, which is also the time integral of the energy after a unit
        impulse [J s / (N s)^2]. ``inf`` where the loop is unstable, NaN where
        the symmetric part of the stiffness is not positive definite (no
        energy norm). Attributes ``loop`` and ``stable`` (a list over the values).

    Notes
    -----
    At each value the plant (disturbances and commands to deflections,
    energy and measurements) is decomposed once, state-scaled; the open
    loop's norms come from its modal gramian, a closed loop's spectrum from
    the plant's and the controller's modal forms
    (:func:`sawblade.closedloop.modal_loop.closed_loop_spectrum`: repeated
    poles, such as two identical actuators', are separated there), certified
    by its residuals, and its norms from its modal gramian. Where that route
    does not certify the loop, or cannot decide its stability, the loop is
    assembled and decomposed densely (a Lyapunov solve where its eigenvectors
    are ill conditioned). ``tests/test_fast_paths.py`` compares the routes.
    """
    from ..sweep import progress_bar

    key = model.parameter_key(parameter)
    bar = progress_bar(progress, f"H2 curves over {key}", np.asarray(values).size)
    try:
        return _h2_loops(model, key, values, {"": K}, disturbances, performance, energy, bar.update,
                         {"": spectra})[""]
    finally:
        bar.close()


def _h2_loops(model, key, values, loops, disturbances, performance, energy, tick, spectra, pool_map=map):
    """:func:`h2_curves` of several loops ``{name: K}`` at once: one plant decomposition per value serves them all.

    At each value the plant (inputs ``[w; u]``, outputs ``[z; y]``) is
    decomposed once; its modal form gives the open loop's norms and, through
    :func:`sawblade.closedloop.modal_loop.closed_loop_spectrum` (with the
    controller's modal form, made once), each closed loop's spectrum,
    eigenvectors and norms. A closed loop that route does not certify (or
    whose stability it cannot decide: a pole within its error radius of the
    imaginary axis) is assembled and decomposed densely, as is every loop
    where the plant's eigenvectors are ill conditioned. ``tick(1)`` is
    called after each value; ``spectra``: ``{name: dict or None}``;
    ``pool_map`` maps the values (a thread pool's ``map``: the values are
    independent). Returns ``{name: Dataset}``.
    """
    import xarray as xr

    from ..sweep import parameter_info

    values = np.asarray(values, dtype=float)
    forms = {name: None if K is None else _controller_form(K) for name, K in loops.items()}

    def at(value):
        rows = _h2_point(model, key, float(value), loops, forms, disturbances, performance, energy, spectra)
        tick(1)
        return rows

    points = list(pool_map(at, values))
    units, long_name = parameter_info(model, key)
    dims = (key, "disturbance")
    out = {}
    for name, K in loops.items():
        deflection = [p[name][0] for p in points]
        energies = [p[name][1] for p in points]
        stable = [p[name][2] for p in points]
        coords = {key: (key, values, {"units": units, "long_name": long_name}),
                  "disturbance": ("disturbance", np.arange(len(deflection[0]) if deflection else 0))}
        data = {"h2_deflection": (dims, np.array(deflection, dtype=float),
                                  {"units": "m/(N s^0.5)", "long_name": "H2 norm, disturbance to deflection"})}
        if energy:
            e = np.array(energies, dtype=float)
            data["h2_energy"] = (dims, e, {"units": "J^0.5/(N s^0.5)", "long_name": "H2 norm, disturbance to energy"})
            data["mean_energy"] = (dims, 0.5 * e**2, {"units": "J/(N^2 s)",
                                                      "long_name": "mean energy per unit white-force intensity"})
        out[name] = xr.Dataset(data, coords=coords, attrs={"parameter": key, "loop": "open" if K is None else "closed",
                                                           "stable": [int(s) for s in stable]})
    return out


def _controller_form(K):
    """``(modal form, t)`` of a controller for :func:`closed_loop_spectrum` (its states ``t * (V z)``); a static
    gain as ``(D, None)``; None where its eigenvectors are ill conditioned (the dense route then)."""
    from ..lti.frequency import scaled_modal_form
    from ..lti.statespace import matrices
    from .modal_loop import MAX_CONDITION

    Ak, Bk, Ck, Dk = matrices(K, "K")
    return (Dk, None) if Ak.shape[0] == 0 else scaled_modal_form(Ak, Bk, Ck, Dk, MAX_CONDITION)


def _h2_point(model, key, value, loops, forms, disturbances, performance, energy, spectra):
    """``{name: (deflection norms, energy norms, stable)}`` of every loop at one value (see :func:`_h2_loops`)."""
    from ..lti.frequency import scaled_modal_form
    from ..lti.loops import lft_matrices
    from ..lti.statespace import matrices
    from ..plant import generalized_plant
    from .modal_loop import MAX_CONDITION, closed_loop_spectrum, gramian_norms

    point = {key: value}
    try:
        GP = generalized_plant(model, disturbances=disturbances, performance=performance, energy=energy, **point)
        with_energy = energy
    except StudyError:
        GP = generalized_plant(model, disturbances=disturbances, performance=performance, **point)
        with_energy = False
    ny, nu = GP.measurements, GP.controls
    nw, nzw = GP.exogenous, GP.performance
    nd = nw - ny
    nz = nzw - nu - (2 * model.size if with_energy else 0)
    edges = [0, nz] + ([nz + 2 * model.size] if with_energy else [])
    A, B, C, D = matrices(GP.system)
    # the plant from [w; u] to [z; y] (noise inputs and weighted commands left out), decomposed once
    cols, rows = np.r_[0:nd, nw:nw + nu], np.r_[0:edges[-1], nzw:nzw + ny]
    plant = scaled_modal_form(A, B[:, cols], C[rows], D[np.ix_(rows, cols)], MAX_CONDITION)
    out = {}

    def norms_of(lam, Bt, CV):
        return [gramian_norms(lam, Bt, CV[edges[j]:edges[j + 1]]) for j in range(len(edges) - 1)]

    def record(name, lam, vectors, state_matrix, norms):
        if spectra.get(name) is not None:
            spectra[name][value] = (state_matrix, lam, vectors)
        stable = bool(lam.size == 0 or np.max(lam.real) < 0.0)
        if stable and norms is None:
            return None
        if stable:
            row_d = list(norms[0])
            row_e = list(norms[1]) if with_energy else [math.nan] * nd
        else:
            row_d = [math.inf] * nd
            row_e = [math.inf if with_energy else math.nan] * nd
        out[name] = (row_d, row_e, stable)
        return out[name]

    for name, K in loops.items():
        if K is None:
            if plant is not None:
                modal, t = plant
                lam = modal.poles
                Bt, CV = modal.Bt[:, :nd], modal.Ct[:edges[-1]]
                if record(name, lam, t[:, None] * modal.vectors, A, norms_of(lam, Bt, CV) if np.max(lam.real) < 0 else []):
                    continue
            Ac, Bc, Cc = A, B, C
        else:
            Acl, Bcl, Ccl, _ = lft_matrices(A, B, C, D, nw, nzw, K, -1)
            form = forms[name]
            loop = None
            if plant is not None and form is not None:
                loop = closed_loop_spectrum(plant[0], form[0], nd, edges[-1], sign=-1)
            if loop is not None and np.all(np.abs(loop.poles.real) > loop.radius):
                lam, X = loop.poles, loop.X
                vectors = None
                if spectra.get(name) is not None:
                    # the eigenvectors in the loop's states, for the root locus: those it tracks (Im >= 0) only
                    n_p, upper = plant[1].size, np.flatnonzero(lam.imag >= 0.0)
                    vectors = np.zeros((lam.size, lam.size), dtype=complex)
                    vectors[:n_p, upper] = plant[1][:, None] * (plant[0].vectors @ X[:n_p, upper])
                    vectors[n_p:, upper] = (X[n_p:, upper] if form[1] is None
                                            else form[1][:, None] * (form[0].vectors @ X[n_p:, upper]))
                norms = []
                if np.max(lam.real) < 0:   # (as on the dense route, of the strictly proper part)
                    import scipy.linalg

                    Bt = scipy.linalg.lu_solve(loop.lu, loop.B.astype(complex), check_finite=False)
                    norms = norms_of(lam, Bt, loop.C @ X)
                record(name, lam, vectors, Acl, norms)
                continue
            Ac, Bc, Cc = Acl, Bcl, Ccl
        # the dense route: one eigendecomposition (of the state-scaled loop) decides stability and gives the norms
        blocks = [Cc[edges[j]:edges[j + 1]] for j in range(len(edges) - 1)]
        modal = _balanced_eig(Ac, Bc[:, :nd], blocks)
        lam = modal[0]
        norms = _h2_by_column(Ac, Bc[:, :nd], blocks, modal) if lam.size == 0 or np.max(lam.real) < 0 else []
        record(name, lam, modal[5][:, None] * modal[1], Ac, norms)
    return out


def _balanced_eig(A, B, blocks):
    """``(lam, V, Ab, Bb, Cb, t)``: eigenvalues and vectors of the state-scaled ``(A, B, [blocks])``
    (``Ab = T^-1 A T``, ``t`` the diagonal of ``T``)."""
    import scipy.linalg

    from ..lti.scaling import balance

    Ab, Bb, Cb, t = balance(A, B, np.vstack(blocks), scaling=True)
    lam, V = scipy.linalg.eig(Ab, check_finite=False)
    return lam, V, Ab, Bb, Cb, t


def _h2_by_column(A, B, blocks, modal=None):
    """H2 norms of ``(A, b_k, C_j)`` for every column ``b_k`` of ``B`` and output block ``C_j`` (stable ``A``).

    From the modal gramian of one eigendecomposition of the (state-scaled)
    loop where its eigenvectors are well conditioned (one factorisation of
    them serves every block); else one controllability gramian
    per column serves every output block
    (``||C_j (sI - A)^-1 b_k||_2^2 = trace(C_j W_k C_j^T)``), computed, as
    :func:`sawblade.control.synthesis.h2_norm` does, on a real modal,
    balanced realisation. The tests check both against ``h2_norm``.

    Returns
    -------
    ndarray, shape (len(blocks), columns)
    """
    import scipy.linalg

    from ..lti.scaling import modal_balanced
    from ..closedloop.modal_loop import MAX_CONDITION, gramian_norms
    from ..lti.frequency import conditioned_lu

    C = np.vstack(blocks)
    edges = np.cumsum([0] + [block.shape[0] for block in blocks])
    lam, V, Ab, Bb, Cb = (_balanced_eig(A, B, blocks) if modal is None else modal)[:5]
    factored = conditioned_lu(V, MAX_CONDITION)
    if factored is not None:
        Bt = scipy.linalg.lu_solve(factored[0], Bb.astype(complex), check_finite=False)
        CV = Cb @ V
        return np.array([gramian_norms(lam, Bt, CV[edges[j]:edges[j + 1]]) for j in range(len(blocks))])
    A, B, C, _ = modal_balanced(A, B, C)
    out = np.empty((len(blocks), B.shape[1]))
    for k in range(B.shape[1]):
        W = scipy.linalg.solve_continuous_lyapunov(A, -np.outer(B[:, k], B[:, k]))
        W = 0.5 * (W + W.T)
        row = 0
        for j, block in enumerate(blocks):
            Cj = C[row:row + block.shape[0]]
            row += block.shape[0]
            out[j, k] = math.sqrt(max(float(np.einsum("ij,jk,ik->", Cj, W, Cj)), 0.0))
    return out
