"""The springs at the ends of a span and at points inside it, as the basis and the model take them.

An elastic end's springs and a stiff point spring must sit on the basis's last functions alone
(:class:`sawblade.basis.PiecewisePolynomialBasis`): ordered among the rest, their ``k phi_m phi_n`` would enter
every stiffness entry and round the blade's own stiffness away. These say which ends and points those are,
which end springs are the model's affine parameters, and when a spring set on a free end is too stiff for a
basis that keeps the order of degree.
"""

from __future__ import annotations

import math

from .blade import position_x

__all__ = ["end_parameters", "UNHELD_COMPLIANCE", "unheld_spring", "sprung_ends", "sprung_points"]


def end_parameters(ends, continuity):
    """The affine parameters of the end springs: ``{"end.K.k_T": k_T, "end.K.k_R": k_R}``.

    ``k_T`` of each elastic or free end whose value is free (finite ``k_T``),
    ``k_R`` of each elastic or free end of a beam or plate (``continuity`` 1).
    """
    out = {}
    for k, end in enumerate(ends):
        if end.model in ("elastic", "free"):
            if math.isfinite(end.k_T):
                out[f"end.{k}.k_T"] = end.k_T
            if continuity:
                out[f"end.{k}.k_R"] = end.k_R
    return out


#: a free end's spring whose compliance relative to the blade's (:func:`unheld_spring`) is below this
#: rounds the blade's own stiffness away (30 terms of a 0.9 m beam: growth rates of 5e-7 1/s past the
#: critical speed at 1e-8, where the clamped blade's lie on the imaginary axis)
UNHELD_COMPLIANCE = 1e-7


def unheld_spring(ends, key, parameters, bending_stiffness, span):
    """A sentence where an end spring ``key`` (``end.K.k_T`` or ``end.K.k_R``) of a free end is set so stiff
    that the model's rounding hides the blade behind it, else None.

    A free end's basis keeps the order of degree (:func:`sprung_ends`), in which every function has a value
    and slope at the end; a spring there enters every stiffness entry, and rounding of ``k phi_m phi_n`` is
    the blade's own stiffness once the spring's compliance relative to the blade's, ``EI / (k_R l)`` or
    ``(R0 / l + EI / l^3) / k_T``, falls below :data:`UNHELD_COMPLIANCE`.

    Parameters
    ----------
    ends : sequence of End
        The model's ends, indexed as in ``key``.
    key : str
        A parameter key; only ``end.K.k_T`` [N/m] and ``end.K.k_R`` [N m/rad] are judged.
    parameters : dict
        The resolved parameters (``tension`` [N] and the spring's value).
    bending_stiffness : float
        ``EI`` [N m^2].
    span : float
        ``l`` [m].

    Returns
    -------
    str or None
        The warning's text.
    """
    parts = key.split(".")
    if len(parts) != 3 or parts[0] != "end" or parts[2] not in ("k_T", "k_R"):
        return None
    end, stiffness = ends[int(parts[1])], parameters[key]
    if end.model == "elastic" or not stiffness > 0:
        return None
    own = (bending_stiffness / span if parts[2] == "k_R"
           else abs(parameters.get("tension", 0.0)) / span + bending_stiffness / span**3)
    if not own < UNHELD_COMPLIANCE * stiffness:
        return None
    return (f"{key} = {stiffness:g} on {end.name}, a free end: a spring this stiff (compliance "
            f"{own / stiffness:.1g} of the blade's) rounds the blade's own stiffness away in the basis of a free "
            "end, and growth rates past the critical speed may be spurious; give the end model = 'elastic' "
            "(its springs then sit on the basis's last functions alone)")


def sprung_ends(owners):
    """Per side (``x = 0``, ``x = span``), whether springs act on what the end leaves free: an elastic end,
    whose value and slope the basis then carries on its last functions alone
    (:class:`~sawblade.basis.PiecewisePolynomialBasis`).

    Parameters
    ----------
    owners : (End or None, End or None)
        The :class:`~sawblade.blade.End` at each side, or None, as :func:`~sawblade.blade.end_kinds` gives them.

    Returns
    -------
    (bool, bool)
    """
    return tuple(end is not None and end.model == "elastic" for end in owners)


def sprung_points(loads, guides=()):
    """``(x, kind)`` [m] of the point springs, for the basis to carry on its last functions
    (:class:`~sawblade.basis.PiecewisePolynomialBasis`): each point spring's value (kind 0), inside the span or
    at a free end, and, on a plate, each elastic guide's slope (kind 1). A stiff point spring ordered among the
    rest would enter every stiffness entry, and its rounding would hide the blade (the narrow rig past its
    critical speed with 1e12 N/m at 0.3 m: 27 spurious flutter values of up to 2e-6 1/s in a 0-60 m/s sweep;
    at x = 0 of a free end, 53 flutter values where the pinned end has 20).

    Parameters
    ----------
    loads : sequence of Load
        The model's loads; its point springs are taken.
    guides : sequence of Guide
        A plate's guides; those with ``rotation = "elastic"`` are taken.

    Returns
    -------
    tuple of (float, int)
        ``(x [m], kind)``: kind 0 the value, 1 the slope.
    """
    points = [(position_x(load.at), 0) for load in loads if load.kind == "spring" and load.is_point]
    points += [(guide.at, 1) for guide in guides if guide.rotation == "elastic"]
    return tuple(points)
