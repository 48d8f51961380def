"""The Ritz model against independent exact solutions (tests/exact.py).

The exact solver uses travelling waves in each piece between load points,
the jump conditions at each point load and a boundary determinant in the
complex eigenvalue; it shares no code with sawblade.
"""

import numpy as np
import pytest

import sawblade as sb

import exact

SPAN, WIDTH, THICK = 0.8, 0.03, 0.9e-3
STEEL = dict(span=SPAN, width=WIDTH, thickness=THICK)


def pair(model_name, tension=300.0, speed=20.0, eta=0.0, xi=0.0):
    blade = sb.Blade(model=model_name, **STEEL)
    band = exact.Band(SPAN, blade.mass_per_length, blade.bending_stiffness, tension, speed, eta, xi)
    return blade, sb.Operation(tension=tension, speed=speed, eta=eta, xi=xi), band


def to_exact(load):
    if load.is_point:
        return exact.PointLoad(load.kind, load.value, load.at, load.components)
    return exact.RegionLoad(load.kind, load.value, load.extent(SPAN), load.components)


def compare(model_name, loads, terms=40, speed=20.0, tension=300.0, xi=0.0, count=6):
    blade, op, band = pair(model_name, tension=tension, speed=speed, xi=xi)
    model = sb.build_model(blade, op, loads, discretisation=sb.Discretisation("polynomial", terms))
    ritz = model.modes(count + 4).eigenvalues
    reference = exact.exact_eigenvalues(band, [to_exact(l) for l in loads], count)
    nearest = ritz[np.argmin(np.abs(ritz[None, :] - reference[:, None]), axis=1)]
    return np.abs(nearest - reference) / np.abs(reference)


def test_moving_pinned_beam_against_characteristic_determinant():
    blade, _, _ = pair("beam")
    c_cr = exact.beam_divergence_speed(300.0, blade.mass_per_length, blade.bending_stiffness, SPAN)
    for speed in (0.0, 15.0, 30.0, 0.98 * c_cr):
        for terms in (30, 40, 60):
            err = compare("beam", (), terms=terms, speed=speed)
            assert err.max() < 1e-10, (speed, terms, err)


def test_divergence_speed_of_beam_to_1e8():
    blade, op, _ = pair("beam")
    model = sb.build_model(blade, op, discretisation=sb.Discretisation("polynomial", 30))
    c_cr = exact.beam_divergence_speed(300.0, blade.mass_per_length, blade.bending_stiffness, SPAN)
    assert model.critical_speed() == pytest.approx(c_cr, rel=1e-8)


POINT = [
    sb.Load("spring", 5e3, at=0.3),
    sb.Load("damper", 8.0, at=0.3),
    sb.Load("mass", 0.05, at=0.5),
    sb.Load("follower", 40.0, at=0.35, components="lateral"),
    sb.Load("follower", 40.0, at=0.35, components="inline"),
    sb.Load("follower", 40.0, at=0.35),
]
REGION = [
    sb.Load("spring", 2e4, region=(0.16, 0.56)),
    sb.Load("damper", 10.0, region=(0.16, 0.56)),
    sb.Load("mass", 0.1, region=(0.16, 0.56)),
    sb.Load("follower", 60.0, region=(0.16, 0.56), components="lateral"),
    sb.Load("spring", 2e4),
    sb.Load("damper", 10.0),
    sb.Load("follower", 60.0, components="lateral"),
]


def _id(load):
    where = f"at{load.at}" if load.is_point else ("span" if load.region is None else "region")
    return f"{load.kind}-{load.components}-{where}"


@pytest.mark.parametrize("model_name", ["string", "beam"])
@pytest.mark.parametrize("load", POINT + REGION, ids=_id)
def test_loaded_band_against_exact(model_name, load):
    err = compare(model_name, (load,), terms=60)
    assert err.max() < 1e-8, err


@pytest.mark.parametrize("model_name", ["string", "beam"])
def test_distributed_inline_follower_against_series_solution(model_name):
    """The in-line part of a distributed follower makes the tension grow
    linearly along the region: the exact solver integrates that piece by power
    series (no closed form), the Ritz model through K_ft."""
    loads = (sb.Load("follower", 80.0, region=(0.16, 0.56), components="inline"),)
    assert compare(model_name, loads, terms=60, xi=0.5).max() < 1e-8


def test_several_loads_together():
    loads = (sb.Load("spring", 3e3, at=0.2), sb.Load("damper", 4.0, at=0.6),
             sb.Load("follower", 30.0, at=0.45), sb.Load("mass", 0.03, region=(0.1, 0.3)))
    for model_name in ("string", "beam"):
        assert compare(model_name, loads, terms=72).max() < 1e-8
