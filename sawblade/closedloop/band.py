"""Where a loop acts against the model's converged band: crossover, controller bandwidth, resonances.

A Ritz model resolves its lower modes only (:func:`sawblade.convergence.estimated_band`);
above the band its modes are the discretisation's. A loop whose crossover or
bandwidth lies there, or whose gain reaches 1 at a mode there, is judged on
modes the model does not have: :func:`band_check` says so.
"""

from __future__ import annotations

import math

import numpy as np

from .responses import frequency_grid, frequency_response, singular_values

__all__ = ["loop_gain", "crossover", "controller_bandwidth", "band_check"]


def loop_gain(P, K, omega, K_response=None):
    """Largest singular value of the loop ``P K``, broken at the sensors, at ``omega`` [rad/s].

    ``K_response``: ``K(j omega)`` where the caller has it already.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if K_response is None:
        K_response = frequency_response(K, omega)
    L = np.einsum("nij,njk->nik", frequency_response(P, omega), K_response)
    return singular_values(L)[:, 0]


def crossover(omega, gain):
    """The highest frequency [rad/s] at which ``gain`` crosses 1 (0 dB), log-interpolated; 0: never.

    A gain above 1 at the top of the grid gives the grid's last frequency.
    """
    omega, gain = np.asarray(omega, dtype=float), np.asarray(gain, dtype=float)
    above = gain >= 1.0
    if not above.any():
        return 0.0
    k = int(np.flatnonzero(above)[-1])
    if k == omega.size - 1:
        return float(omega[-1])
    g0, g1 = math.log(max(gain[k], 1e-300)), math.log(max(gain[k + 1], 1e-300))
    t = g0 / (g0 - g1) if g0 != g1 else 0.0
    return float(math.exp(math.log(omega[k]) + t * (math.log(omega[k + 1]) - math.log(omega[k]))))


def controller_bandwidth(omega, gain):
    """The highest frequency [rad/s] at which the controller's gain is within 3 dB of its peak."""
    gain = np.asarray(gain, dtype=float)
    return float(np.asarray(omega, dtype=float)[np.flatnonzero(gain >= gain.max() / math.sqrt(2.0))[-1]])


def band_check(P, K, band, name="the controller", points_per_decade=100):
    """Crossover, bandwidth and resonances of a loop ``u = -K y`` against a converged band.

    Parameters
    ----------
    P, K : control.StateSpace
        The full plant and the controller.
    band : ConvergedBand
        From :func:`sawblade.convergence.estimated_band` for the plant's model.
    name : str
        How messages name the controller.

    Returns
    -------
    dict
        ``crossover_rad_s`` (highest 0 dB crossing of the loop gain),
        ``bandwidth_rad_s`` (:func:`controller_bandwidth`), ``acted_rad_s``
        (the model's modes beyond the band at which the loop gain is 1 or more)
        and ``messages``: one sentence for each that lies beyond the band
        (empty when none does).
    """
    omega = frequency_grid(P, K, points_per_decade=points_per_decade)
    K_response = frequency_response(K, omega)
    crossing = crossover(omega, loop_gain(P, K, omega, K_response))
    width = controller_bandwidth(omega, singular_values(K_response)[:, 0])
    outside = np.sort(band.magnitudes[band.beyond(band.magnitudes)])
    acted = outside[loop_gain(P, K, outside) >= 1.0] if outside.size else outside
    edge = f"the converged band ({band.frequency_hz:.4g} Hz: modes with a relative error estimate below " \
           f"{band.tolerance:g})"
    found = []
    if band.beyond(crossing):
        found.append(f"its loop crossover ({crossing / (2 * math.pi):.4g} Hz)")
    if band.beyond(width):
        found.append(f"its bandwidth (|K| within 3 dB of its peak up to {width / (2 * math.pi):.4g} Hz)")
    if acted.size:
        found.append("a loop gain of 1 or more at the model's modes at "
                     + ", ".join(f"{w / (2 * math.pi):.4g}" for w in acted[:4]) + (" ..." if acted.size > 4 else "")
                     + " Hz")
    messages = [f"{name}: " + "; ".join(found) + f" beyond {edge}: the loop is judged there on modes of the "
                "discretisation, not of the blade; use more terms or roll the controller off below the band"] \
        if found else []
    return {"crossover_rad_s": crossing, "bandwidth_rad_s": width, "acted_rad_s": acted, "messages": messages}
