"""Convergence in the number of terms and a-posteriori error estimates.

A Ritz eigenvalue is only as good as its basis: every result should come
with evidence that it has converged. :func:`convergence` tabulates the lowest
eigenvalues against the number of terms for each basis, relative to a finer
reference model; :func:`error_estimate` compares one model with a richer one
of the same basis.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

__all__ = ["convergence", "error_estimate", "match_eigenvalues", "refined_terms"]


def refined_terms(terms):
    """Terms of the richer model used for error estimates: ``max(terms + 8, 1.5 terms)``.

    A plate's ``(nx, ny)`` refines both: ``(max(nx + 8, 1.5 nx), max(ny + 4, 1.5 ny))``.
    """
    if isinstance(terms, (tuple, list)):
        nx, ny = terms
        return (int(max(nx + 8, round(1.5 * nx))), int(max(ny + 4, round(1.5 * ny))))
    return int(max(terms + 8, round(1.5 * terms)))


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
        Already computed modes of ``model`` at ``parameters``.
    **parameters : float
        Parameter values.

    Returns
    -------
    ndarray
        ``|lambda_n - lambda_n'| / |lambda_n'|`` per mode, with ``lambda'``
        from the same basis with :func:`refined_terms` terms. For a spectrally
        converging basis this bounds the error closely; for sines it is of the
        order of the error.
    """
    if modes is None:
        modes = model.modes(count, **parameters)
    fine = model.with_discretisation(terms=refined_terms(model.discretisation.terms))
    reference = fine.modes(min(fine.size, count + 6), **parameters).eigenvalues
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
        Number of modes.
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
    reference_model = model.with_discretisation(basis="polynomial", terms=ref_terms)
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
