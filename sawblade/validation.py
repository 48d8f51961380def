"""Model validation against measured frequency responses (thesis chapter 4).

A measured frequency response (CSV: frequency with magnitude and phase, or
real and imaginary parts) is compared with the model's, and the modal damping
ratios of the stationary modes, which no model predicts well, are fitted by
least squares on the complex response. The damping matrix is affine in the
ratios, ``D = D_0 + sum_k zeta_k 2 omega_k M e_k e_k^T M`` (``E^T M E = I``),
so each residual evaluation only recombines fixed matrices.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.optimize

from .bounds import read_bounded
from .errors import NumericalError, StudyError
from .files import replacing
from .modes import check_model, mode_count

__all__ = ["MeasuredResponse", "read_frequency_response", "write_frequency_response", "DampingFit",
           "FITTED_MODES", "fit_modal_damping"]


@dataclass(frozen=True)
class MeasuredResponse:
    """A measured frequency response of one input-output pair.

    Attributes
    ----------
    omega : ndarray
        Angular frequencies [rad/s].
    response : ndarray of complex
        The response (output per input, e.g. m/N).
    """

    omega: np.ndarray
    response: np.ndarray


def read_frequency_response(path):
    """Read a CSV of a measured frequency response.

    The header names the columns: ``frequency_hz`` (or ``omega_rad_s``) and
    either ``magnitude`` with ``phase_deg`` (or ``phase_rad``), or ``real``
    with ``imag``. Other columns are ignored.

    Raises
    ------
    StudyError
        For a missing file, missing columns or non-numeric values (naming them).
    """
    path = Path(path)
    raw = read_bounded(path, "frequency-response file (CSV)")
    try:
        if b"\0" in raw:
            raise UnicodeDecodeError("utf-8", raw, raw.index(b"\0"), raw.index(b"\0") + 1, "NUL byte")
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise StudyError(f"{path}: not a text file (a measured frequency response is a UTF-8 CSV with a header "
                         "such as frequency_hz,magnitude,phase_deg)") from None
    try:
        rows = list(csv.DictReader(text.splitlines()))
    except csv.Error as error:
        raise StudyError(f"{path}: not a CSV file ({error})") from None
    if not rows:
        raise StudyError(f"{path}: no data rows")
    names = {k.strip().lower(): k for k in rows[0] if isinstance(k, str)}

    def column(name):
        key = names[name]
        try:
            values = np.array([float(r[key]) for r in rows])
        except (TypeError, ValueError):
            raise StudyError(f"{path}: column {name!r} has a non-numeric value") from None
        if not np.all(np.isfinite(values)):
            raise StudyError(f"{path}: column {name!r} has a NaN or infinite value (allowed: finite numbers)")
        return values

    if "frequency_hz" in names:
        omega = 2 * np.pi * column("frequency_hz")
    elif "omega_rad_s" in names:
        omega = column("omega_rad_s")
    else:
        raise StudyError(f"{path}: needs a column 'frequency_hz' or 'omega_rad_s'")
    if {"real", "imag"} <= names.keys():
        response = column("real") + 1j * column("imag")
    elif "magnitude" in names and ("phase_deg" in names or "phase_rad" in names):
        phase = np.radians(column("phase_deg")) if "phase_deg" in names else column("phase_rad")
        response = column("magnitude") * np.exp(1j * phase)
    else:
        raise StudyError(f"{path}: needs columns 'magnitude' and 'phase_deg' (or 'phase_rad'), or 'real' and 'imag'")
    if np.any(omega <= 0):
        raise StudyError(f"{path}: a frequency is <= 0 (allowed: positive frequencies)")
    if "magnitude" in names and not {"real", "imag"} <= names.keys() and np.any(column("magnitude") < 0):
        raise StudyError(f"{path}: column 'magnitude' has a negative value (allowed: magnitudes >= 0; a sign "
                         "belongs in the phase)")
    order = np.argsort(omega, kind="stable")
    repeated = omega[order][1:][np.diff(omega[order]) == 0]
    if repeated.size:
        raise StudyError(f"{path}: the frequency {repeated[0] / (2 * np.pi):g} Hz is given twice (allowed: each "
                         "frequency once)")
    return MeasuredResponse(omega[order], response[order])


def write_frequency_response(path, omega, response):
    """Write a response as CSV (``frequency_hz, magnitude, phase_deg``)."""
    with replacing(path) as temporary, open(temporary, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frequency_hz", "magnitude", "phase_deg"])
        for om, h in zip(omega, response):
            w.writerow([f"{om / (2 * np.pi):.12g}", f"{abs(h):.12g}", f"{np.degrees(np.angle(h)):.12g}"])
    return path


@dataclass(frozen=True)
class DampingFit:
    """Result of :func:`fit_modal_damping`.

    Attributes
    ----------
    damping_ratios : ndarray
        Fitted ratios of the stationary modes [-].
    frequencies_rad_s : ndarray
        The stationary frequencies of those modes [rad/s].
    residual : float
        Root-mean-square relative misfit of the complex response.
    model_response : ndarray of complex
        The fitted model's response at the measured frequencies.
    """

    damping_ratios: np.ndarray
    frequencies_rad_s: np.ndarray
    residual: float
    model_response: np.ndarray


#: the stationary modes whose damping ratios :func:`fit_modal_damping` fits by default (all the model has where fewer)
FITTED_MODES = 4


def fit_modal_damping(model, measured, modes=None, input=0, output=0, initial=0.01, **parameters):
    """Fit the damping ratios of the lowest stationary modes to a measured response.

    Parameters
    ----------
    model : ParametricSystem
        The model (its other damping stays as it is).
    measured : MeasuredResponse
        The measurement, e.g. from :func:`read_frequency_response`.
    modes : int, optional
        Number of stationary modes whose ratios are fitted, in ``[1, size]`` (more are refused); by default
        :data:`FITTED_MODES` (4), or all the model has where it has fewer.
    input, output : int
        Actuator and sensor indices.
    initial : float
        Starting ratio.
    **parameters : float
        Operating point.

    Returns
    -------
    DampingFit

    Notes
    -----
    The residual is ``(H_model - H_measured) / |H_measured|`` at every
    frequency, real and imaginary parts stacked, so each frequency weighs alike
    whatever the response's magnitude; bounds keep ``0 <= zeta <= 1``.
    """
    size = check_model(model).size
    # the default is cut to the model's modes (before, 4 was refused on a model with fewer); a count given is not
    modes = mode_count(modes, size, "modes", default=FITTED_MODES)
    system = model.at(**parameters)
    omega_k, E = model.stationary_modes(modes, **parameters)
    if np.any(~np.isfinite(omega_k)):
        raise NumericalError("modal damping needs the stationary stiffness positive definite")
    ME = system.mass @ E
    shapes = [2.0 * w * np.outer(ME[:, k], ME[:, k]) for k, w in enumerate(omega_k)]
    K, M, V0 = system.stiffness * (1.0 + 1j * system.structural_damping), system.mass, system.velocity_matrix
    b = system.input_matrix[:, input]
    cq, cv = system.position_output[output], system.velocity_output[output]
    w, H = measured.omega, measured.response
    scale = np.maximum(np.abs(H), 1e-300)

    def response(zeta):
        V = V0 + sum(z * s for z, s in zip(zeta, shapes))
        out = np.empty(w.size, dtype=complex)
        for i, om in enumerate(w):
            x = np.linalg.solve(K - om**2 * M + 1j * om * V, b)
            out[i] = (cq + 1j * om * cv) @ x
        return out

    def residual(zeta):
        r = (response(zeta) - H) / scale
        return np.concatenate([r.real, r.imag])

    start = np.full(len(omega_k), float(initial))
    result = scipy.optimize.least_squares(residual, start, bounds=(0.0, 1.0), x_scale=np.maximum(start, 1e-3))
    if not result.success:
        raise NumericalError(f"the damping fit did not converge: {result.message}")
    fitted = response(result.x)
    rms = float(np.sqrt(np.mean(np.abs((fitted - H) / scale) ** 2)))
    return DampingFit(result.x, omega_k, rms, fitted)
