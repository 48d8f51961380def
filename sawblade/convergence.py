"""Convergence in the number of terms and a-posteriori error estimates.

A Ritz eigenvalue is only as good as its basis: every result should come
with evidence that it has converged. :func:`convergence` tabulates the lowest
eigenvalues against the number of terms for each basis, relative to a finer
reference model; :func:`error_estimate` compares one model with a richer one
of the same basis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .bounds import MAX_PLATE_TERMS, MAX_TERMS, brief
from .errors import StudyError
from .modes import mode_count

__all__ = ["BAND_TOLERANCE", "ROUNDING_ERROR", "ConvergedBand", "estimated_band", "convergence", "error_estimate", "match_eigenvalues", "refined_degrees", "refined_model", "refined_discretisation", "refined_terms", "MAX_COMPARED_TERMS", "check_refined"]


def refined_terms(terms):
    """Terms of the richer model used for error estimates: ``max(terms + 8, 1.5 terms)``.

    A plate's ``(nx, ny)`` refines both: ``(max(nx + 8, 1.5 nx), max(ny + 4, 1.5 ny))``.
    """
    if isinstance(terms, (tuple, list)):
        nx, ny = terms
        return (int(max(nx + 8, round(1.5 * nx))), int(max(ny + 4, round(1.5 * ny))))
    return int(max(terms + 8, round(1.5 * terms)))


#: the most terms whose refined model (:func:`refined_terms`) a model may still have (at most
#: :data:`~sawblade.bounds.MAX_TERMS`): the largest B of a convergence table, whose reference has refined_terms(B)
MAX_COMPARED_TERMS = max(n for n in range(1, MAX_TERMS + 1) if refined_terms(n) <= MAX_TERMS)


def check_refined(terms, refined, what):
    """Refuse a refined model of more terms than a model may have, naming the terms it was refined from.

    Before, the refined model's own check named its terms (``discretisation.terms = 451``), a number no study
    file or option gave, for a model of 300 terms, within the allowed range.

    Parameters
    ----------
    terms : int or (int, int)
        The terms of the model refined (a plate's ``(terms_x, terms_y)``).
    refined : int or (int, int)
        The refined model's.
    what : str
        The refined model in messages (``"the model refined everywhere for the error estimate"``).

    Raises
    ------
    StudyError
        One line naming ``discretisation.terms``, its value, the refined terms and the bounds.
    """
    sizes = tuple(refined) if isinstance(refined, (tuple, list)) else (refined,)
    plate = len(sizes) == 2
    if max(sizes) <= MAX_TERMS and (not plate or sizes[0] * sizes[1] <= MAX_PLATE_TERMS):
        return
    shown = list(terms) if isinstance(terms, (tuple, list)) else terms
    limit = f"each at most {MAX_TERMS}, terms_x * terms_y at most {MAX_PLATE_TERMS}" if plate else \
        f"at most {MAX_TERMS} there, so about {MAX_COMPARED_TERMS} at most in the model"
    raise StudyError(f"discretisation.terms = {brief(shown)}: {what} would have {brief(list(sizes) if plate else sizes[0])} "
                     f"terms (allowed: {limit})")


def refined_degrees(degrees):
    """Element degrees of the model refined everywhere: ``max(p + 4, ceil(1.5 p))``."""
    return [int(max(p + 4, math.ceil(1.5 * p))) for p in degrees]


def refined_model(model):
    """The same model refined everywhere, for error estimates.

    A piecewise polynomial basis gets :func:`refined_degrees` in every element
    (with more terms alone the allocation could leave a short or stiff element
    as coarse as before, and the estimate would miss its error); plates also
    get :func:`refined_terms` across the width. Sines get :func:`refined_terms`.
    """
    return model.with_discretisation(**refined_discretisation(model))


def refined_discretisation(model):
    """What :func:`refined_model` changes, ``{"terms": ..., "degrees": ...}`` (no degrees for sines), checked by
    :func:`check_refined` and nothing built: a run refuses a model too large to refine before it starts."""
    terms = refined_terms(model.discretisation.terms)
    basis = getattr(model, "basis_x", model.basis)
    degrees = getattr(basis, "degrees", None)
    out = {"terms": terms}
    if degrees is not None:
        fine = refined_degrees(degrees)
        elements, d = len(fine), basis.continuity
        size = int(sum(p + 1 for p in fine) - getattr(basis, "constraints", 2 + (elements - 1) * (d + 1)))
        out = {"terms": (size, terms[1]) if isinstance(terms, tuple) else size, "degrees": fine}
    check_refined(model.discretisation.terms, out["terms"], "the model refined everywhere for the error estimate")
    return out


def match_eigenvalues(eigenvalues, reference):
    """For each reference eigenvalue, the nearest of ``eigenvalues``.

    Returns
    -------
    ndarray of complex
        Same shape as ``reference``.
    """
    lam = np.asarray(eigenvalues)
    ref = np.asarray(reference)
    idx = np.argmin(np.abs(lam[None, :] - ref[:, None]), axis=1)
    return lam[idx]


def _relative(a, b):
    scale = np.maximum(np.abs(b), 1e-300)
    return np.abs(a - b) / scale


def error_estimate(model, count=6, modes=None, **parameters):
    """Relative error estimate of the lowest eigenvalues of ``model``.

    Parameters
    ----------
    model : ParametricSystem
        The model whose eigenvalues are judged.
    count : int
        Number of modes.
    modes : Modes, optional
        Already computed modes of ``model`` at ``parameters`` (their eigenvalues
        are read; the ones solved for here are eigenvalues alone, no mode shapes).
    **parameters : float
        Parameter values.

    Returns
    -------
    ndarray
        ``|lambda_n - lambda_n'| / |lambda_n'|`` per mode, with ``lambda'``
        from :func:`refined_model`, the same basis refined everywhere (every
        element's degree raised by half). For a spectrally converging basis
        the refined model's error is of the order of the error to the power
        1.5, so the estimate is the error to within a few per cent once the
        error is small; for sines it is of the order of the error.
    """
    if modes is None:
        modes = model.modes(count, with_vectors=False, **parameters)
    fine = refined_model(model)
    reference = fine.modes(min(fine.size, count + 6), with_vectors=False, **parameters).eigenvalues
    lam = modes.eigenvalues[:count]
    return _relative(lam, match_eigenvalues(reference, lam))


def convergence(model, terms, bases=("polynomial", "sine"), count=6, reference_terms=None, **parameters):
    """Lowest eigenvalues against the number of terms for each basis.

    Parameters
    ----------
    model : ParametricSystem
        Supplies band, loads and parameters.
    terms : sequence of int
        Numbers of terms to try.
    bases : sequence of str
        Basis families.
    count : int
        Number of modes (at most those of the reference model: the ``mode`` dimension has that many).
    reference_terms : int, optional
        Terms of the polynomial reference (default ``refined_terms(max(terms))``).
    **parameters : float
        Parameter values.

    Returns
    -------
    xarray.Dataset
        Dimensions ``(basis, terms, mode)``: ``growth_rate`` [1/s], ``frequency``
        [rad/s] and ``relative_error`` [1] against the reference, whose values are
        kept as ``reference_frequency`` and ``reference_growth_rate``.
    """
    terms = np.asarray(sorted(set(int(t) for t in terms)))
    ref_terms = refined_terms(terms.max()) if reference_terms is None else int(reference_terms)
    if reference_terms is None:
        check_refined(int(terms.max()), ref_terms, "the reference of a convergence table up to these terms")
    reference_model = model.with_discretisation(basis="polynomial", terms=ref_terms)
    count = mode_count(count, reference_model.size, clip=True)   # at most the reference model's modes, as documented
    reference = reference_model.modes(count, **parameters).eigenvalues
    lam = np.full((len(bases), terms.size, count), np.nan + 1j * np.nan)
    for i, basis in enumerate(bases):
        for j, n in enumerate(terms):
            try:
                coarse = model.with_discretisation(basis=basis, terms=n)
            except ValueError:
                continue  # too few terms for this basis' elements
            found = coarse.modes(min(coarse.size, count + 4), **parameters).eigenvalues
            resolved = min(count, found.size)  # a model of n terms has n modes
            lam[i, j, :resolved] = match_eigenvalues(found, reference[:resolved])
    error = _relative(lam, reference[None, None, :])
    dims = ("basis", "terms", "mode")
    coords = {"basis": list(bases), "terms": ("terms", terms, {"units": "1", "long_name": "number of terms"}),
              "mode": ("mode", np.arange(1, count + 1), {"units": "1", "long_name": "mode"})}
    return xr.Dataset({
        "frequency": (dims, lam.imag, {"units": "rad/s", "long_name": "frequency"}),
        "growth_rate": (dims, lam.real, {"units": "1/s", "long_name": "growth rate"}),
        "relative_error": (dims, error, {"units": "1", "long_name": "relative eigenvalue error"}),
        "reference_frequency": ("mode", reference.imag, {"units": "rad/s", "long_name": "reference frequency"}),
        "reference_growth_rate": ("mode", reference.real, {"units": "1/s", "long_name": "reference growth rate"}),
    }, coords=coords, attrs={"reference_terms": ref_terms, "reference_basis": "polynomial"})


#: Relative eigenvalue error below which a difference between two models is the eigen-solver's rounding (50 times
#: the machine epsilon: the lowest modes of the 0.9 m rig scatter between 1e-16 and 2e-15 once converged), not
#: the discretisation's.
ROUNDING_ERROR = 50 * float(np.finfo(float).eps)

#: Relative error estimate below which a mode counts as converged (``[analysis] band_tolerance``).
BAND_TOLERANCE = 1e-3


@dataclass(frozen=True)
class ConvergedBand:
    """The frequencies up to which a model's modes are converged, from :func:`error_estimate`.

    Attributes
    ----------
    frequency_rad_s : float
        The upper edge [rad/s], halfway on a log scale between ``|lambda|`` of
        the last converged mode (ascending, before the first whose relative
        error estimate reaches ``tolerance``) and that first one: the response
        through the last converged resonance belongs to the band. 0 when the
        first mode is not converged; the top of the spectrum when every mode is.
    tolerance : float
        The relative error estimate asked for.
    converged : int
        How many modes lie in the band.
    magnitudes : ndarray
        ``|lambda|`` [rad/s] of every mode of the model, ascending.
    errors : ndarray
        Their relative error estimates.
    """

    frequency_rad_s: float
    tolerance: float
    converged: int
    magnitudes: np.ndarray
    errors: np.ndarray

    @property
    def frequency_hz(self):
        """The upper edge [Hz]."""
        return self.frequency_rad_s / (2.0 * math.pi)

    @property
    def modes(self):
        """How many modes the model has."""
        return int(self.magnitudes.size)

    def beyond(self, omega):
        """True where an angular frequency [rad/s] lies above the band."""
        return np.asarray(omega, dtype=float) > self.frequency_rad_s * (1.0 + 1e-9)


def estimated_band(model, tolerance=BAND_TOLERANCE, **parameters):
    """The converged band of ``model``: its modes whose error estimate stays below ``tolerance``.

    Every mode of the model is compared with the model refined everywhere
    (:func:`error_estimate`); the band ends between the last mode, in ascending
    ``|lambda|``, before the first with an estimate of ``tolerance`` or more,
    and that first one (:attr:`ConvergedBand.frequency_rad_s`).
    Modes above can match a refined mode by chance (the refined spectrum is
    denser there), so the first failure ends the band.

    Returns
    -------
    ConvergedBand
    """
    if not (isinstance(tolerance, (int, float)) and 0.0 < tolerance < 1.0):
        raise ValueError(f"tolerance = {tolerance!r}: expected a number in (0, 1)")
    modes = model.modes(model.size, with_vectors=False, **parameters)   # (the eigenvalues alone are compared)
    order = np.argsort(np.abs(modes.eigenvalues))
    magnitudes = np.abs(modes.eigenvalues)[order]
    errors = error_estimate(model, model.size, modes=modes, **parameters)[order]
    failed = np.flatnonzero(~(errors < tolerance))
    converged = int(failed[0]) if failed.size else magnitudes.size
    if converged == 0:
        edge = 0.0
    elif converged == magnitudes.size:
        edge = float(magnitudes[-1])
    else:
        edge = float(math.sqrt(magnitudes[converged - 1] * magnitudes[converged]))
    return ConvergedBand(edge, float(tolerance), converged, magnitudes, errors)
