"""Eigenvalue sweeps over a parameter, with modes tracked through crossings.

Sorting eigenvalues by frequency at each point swaps modes where their
frequency curves cross or coalesce. Instead each tracked mode follows the
eigenvector most correlated with its own at the previous point
(``|v_prev^H v_new| / (|v_prev| |v_new|)``, an optimal assignment), so a mode
keeps its column through the whole sweep.

An affine parameter (speed, tension, eta, xi, a load magnitude) recombines
the model's precomputed matrices at each point; any other parameter rebuilds
the model, and modes are then compared through their shapes on a fixed grid.
"""

from __future__ import annotations

import sys

import numpy as np
import scipy.optimize
import xarray as xr

from .modes import STABILITY_NAMES, eigenmodes

__all__ = ["track", "sweep_model", "sweep_points", "modes_dataset", "PARAMETER_INFO"]

#: units and long names of the affine parameters
PARAMETER_INFO = {
    "speed": ("m/s", "band speed"),
    "tension": ("N", "static strain force R0"),
    "eta": ("1", "tension rise with speed"),
    "xi": ("1", "strain response to in-line load"),
}

#: number of points from which a sweep shows a progress bar by default
PROGRESS_THRESHOLD = 200


def track(previous, candidates, count=None):
    """Match tracked modes to new candidates by eigenvector correlation.

    Parameters
    ----------
    previous : ndarray, shape (n, m)
        Signatures (eigenvectors or sampled shapes) of the tracked modes.
    candidates : ndarray, shape (n, k), k >= m
        Signatures of the modes at the new point.

    Returns
    -------
    ndarray of int, shape (m,)
        For each tracked mode, the index of its candidate.
    """
    a = previous / np.maximum(np.linalg.norm(previous, axis=0, keepdims=True), 1e-300)
    b = candidates / np.maximum(np.linalg.norm(candidates, axis=0, keepdims=True), 1e-300)
    correlation = np.abs(a.conj().T @ b)
    rows, cols = scipy.optimize.linear_sum_assignment(-correlation)
    out = np.empty(previous.shape[1], dtype=int)
    out[rows] = cols
    return out


def _candidates(count, size):
    return min(size, count + max(4, count // 2))


def sweep_points(solve, values, count, parameter="parameter", progress=None):
    """Tracked eigenvalues from a function that solves each point.

    Parameters
    ----------
    solve : callable
        ``solve(value, candidates)`` returns ``(eigenvalues, signatures)`` for
        at least ``candidates`` modes, ascending in frequency.
    values : array_like
        Parameter values.
    count : int
        Number of tracked modes (the lowest ``count`` at the first point).
    parameter : str
        Name shown on the progress bar.
    progress : bool, optional
        Show a progress bar on standard error (default: for long sweeps).

    Returns
    -------
    ndarray of complex, shape (len(values), count)
    """
    values = np.asarray(values, dtype=float)
    if progress is None:
        progress = values.size >= PROGRESS_THRESHOLD
    iterator = values
    if progress:
        from tqdm.auto import tqdm

        iterator = tqdm(values, desc=f"sweep {parameter}", file=sys.stderr, unit="pt", leave=False)
    out = np.empty((values.size, count), dtype=complex)
    previous = None
    for i, v in enumerate(iterator):
        lam, signatures = solve(v)
        if previous is None:
            order = np.arange(count)
        else:
            order = track(previous, signatures)
        out[i] = lam[order]
        previous = signatures[:, order]
    return out


def sweep_model(model, parameter, values, count=None, progress=None):
    """Sweep one affine parameter of a :class:`~sawblade.model.ParametricSystem`.

    Parameters
    ----------
    model : ParametricSystem
        The model; the other parameters stay at their values.
    parameter : str
        ``"speed"``, ``"tension"``, ``"eta"``, ``"xi"`` or ``"load.K.value"``.
    values : array_like
        The values [SI units of the parameter].
    count : int, optional
        Modes to track (default 6).
    progress : bool, optional
        Progress bar on standard error.

    Returns
    -------
    xarray.Dataset
        See :func:`modes_dataset`.
    """
    count = min(6 if count is None else int(count), model.size)
    p = model.resolve()
    key = model.parameter_key(parameter)
    candidates = _candidates(count, model.size)

    def solve(value):
        p[key] = float(value)
        modes = eigenmodes(model._at(p), count=candidates)
        return modes.eigenvalues, modes.vectors

    eigenvalues = sweep_points(solve, values, count, key, progress)
    units, long_name = parameter_info(model, key)
    return modes_dataset(key, values, eigenvalues, units, long_name)


def parameter_info(model, key):
    """Units and long name of an affine parameter of ``model``."""
    if key in PARAMETER_INFO:
        return PARAMETER_INFO[key]
    if key.startswith("load."):
        k = int(key.split(".")[1])
        load = model.loads[k]
        return load_units(load), f"{load.kind} magnitude (load {k})"
    return "1", key


def load_units(load):
    """SI unit of a load's magnitude."""
    point = {"spring": "N/m", "damper": "N s/m", "follower": "N", "mass": "kg"}
    distributed = {"spring": "N/m^2", "damper": "N s/m^2", "follower": "N/m", "mass": "kg/m"}
    return (point if load.is_point else distributed)[load.kind]


def modes_dataset(parameter, values, eigenvalues, units="1", long_name=None):
    """Label tracked eigenvalues as an ``xarray.Dataset``.

    Parameters
    ----------
    parameter : str
        Name of the swept parameter (the first dimension).
    values : array_like
        Its values.
    eigenvalues : ndarray of complex, shape (len(values), modes)
        Tracked eigenvalues ``sigma + i omega``.
    units, long_name : str
        Attributes of the parameter coordinate.

    Returns
    -------
    xarray.Dataset
        ``growth_rate`` [1/s], ``frequency`` [rad/s], ``frequency_hz`` [Hz],
        ``damping_ratio`` [1], ``instability`` (0 stable, 1 divergence, 2 flutter).
    """
    from .modes import classify

    lam = np.asarray(eigenvalues)
    dims = (parameter, "mode")
    coords = {
        parameter: (parameter, np.asarray(values, dtype=float), {"units": units, "long_name": long_name or parameter}),
        "mode": ("mode", np.arange(1, lam.shape[1] + 1), {"units": "1", "long_name": "tracked mode"}),
    }
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    codes = np.stack([classify(row) for row in lam]) if lam.size else np.zeros(lam.shape, int)
    data = {
        "growth_rate": (dims, lam.real, {"units": "1/s", "long_name": "growth rate Re(lambda)"}),
        "frequency": (dims, lam.imag, {"units": "rad/s", "long_name": "frequency Im(lambda)"}),
        "frequency_hz": (dims, lam.imag / (2 * np.pi), {"units": "Hz", "long_name": "frequency"}),
        "damping_ratio": (dims, zeta, {"units": "1", "long_name": "damping ratio"}),
        "instability": (dims, codes.astype(np.int8), {
            "units": "1", "long_name": "instability",
            "flag_values": np.array(sorted(STABILITY_NAMES), dtype=np.int8),
            "flag_meanings": " ".join(STABILITY_NAMES[k] for k in sorted(STABILITY_NAMES))}),
    }
    return xr.Dataset(data, coords=coords, attrs={"parameter": parameter})


def eigenvalues_of(dataset):
    """Complex tracked eigenvalues from a sweep dataset, shape (values, modes)."""
    return dataset["growth_rate"].values + 1j * dataset["frequency"].values
