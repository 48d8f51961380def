"""Minimal realisations, checked against the frequency response of the full one."""

from __future__ import annotations


import numpy as np

from ..errors import SawbladeWarning, warn
from .frequency import SchurResponse, characteristic_frequencies

__all__ = ["minimal_realization"]


def minimal_realization(A, B, C, D):
    """A minimal realization (SLICOT TB01PD), kept only if its frequency response agrees."""
    n = A.shape[0]
    if n == 0:
        return A, B, C
    try:
        from slycot import tb01pd
    except ImportError:  # pragma: no cover - slycot is a dependency; without it assume minimality
        return A, B, C
    p, m = C.shape[0], B.shape[1]
    Bw = np.zeros((n, max(m, p, 1)))
    Bw[:, :m] = B
    Cw = np.zeros((max(m, p, 1), n))
    Cw[:p, :] = C
    try:
        Ar, Br, Cr, nr = tb01pd(n, m, p, A.copy(), Bw, Cw, job="M", equil="S", tol=1e-10)
    except Exception:  # pragma: no cover
        return A, B, C
    if nr == n:
        return A, B, C
    Ar, Br, Cr = Ar[:nr, :nr], Br[:nr, :m], Cr[:p, :nr]
    full, reduced = SchurResponse(A, B, C, D), SchurResponse(Ar, Br, Cr, D)
    w = np.unique(np.concatenate([characteristic_frequencies(full.poles), [0.0, 1.0]]))
    G, Gr = full.response(w), reduced.response(w)
    err = np.abs(G - Gr).max(axis=(1, 2))
    ref = 1.0 + np.abs(G).max(axis=(1, 2))
    if np.all(err <= 1e-6 * ref):
        return Ar, Br, Cr
    warn(f"nu-gap: the minimal realization (order {nr} of {n}) does not reproduce the frequency "
         "response; the full realization is used for the winding-number condition",
         SawbladeWarning, stacklevel=4)
    return A, B, C
