"""The a-posteriori error estimate against the true error (from a much finer model).

The estimate compares with the model refined in every element (each degree
raised by half, plates also across the width), so it follows the error of
short elements and stiff pads too; before, a model with only more terms left
those as coarse and the estimate of the shipped three-span blade was 60 times
too small. Bound asked: true / 3 <= estimate <= 30 true; seen: 0.9 to 1.05.
"""

import numpy as np
import pytest

import sawblade as sb
from sawblade.convergence import error_estimate, refined_model
from sawblade.plate import PlateSystem

THREE_SPAN = sb.load_study("examples/wide_blade_three_span.toml")


def true_error(coarse, reference, count):
    lam = coarse.modes(count).eigenvalues
    nearest = reference[np.argmin(np.abs(reference[None, :] - lam[:, None]), axis=1)]
    return np.abs(lam - nearest) / np.abs(nearest)


def assert_bounds(coarse, reference, count=6):
    est = error_estimate(coarse, count)
    true = true_error(coarse, reference, count)
    ratio = est / true
    assert np.all(ratio >= 1 / 3) and np.all(ratio <= 30), (est, true)


def plate(terms, guides, degrees=None):
    s = THREE_SPAN
    return PlateSystem(s.blade, s.operation, (), (), (), sb.Discretisation("polynomial", terms), (), guides, s.stress,
                       damping=s.damping, degrees=degrees)


def guides(model="constraint", **kw):
    return tuple(sb.Guide(at=g["at"], model=model, name=f"guide[{k}]", **kw) for k, g in enumerate(THREE_SPAN.guides))


@pytest.mark.parametrize("terms", [16, 20, 24])
def test_point_loads_on_a_moving_beam(terms):
    blade = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3)
    op = sb.Operation(tension=300.0, speed=20.0, eta=0.0)
    loads = [sb.Load("spring", 5e3, at=0.3), sb.Load("mass", 0.05, at=0.5), sb.Load("follower", 40.0, at=0.35)]
    reference = sb.build_model(blade, op, loads, discretisation=sb.Discretisation("polynomial", 100)).modes(10)
    coarse = sb.build_model(blade, op, loads, discretisation=sb.Discretisation("polynomial", terms))
    assert_bounds(coarse, reference.eigenvalues)


def test_refined_model_raises_every_element():
    coarse = THREE_SPAN.model()
    fine = refined_model(coarse)
    assert np.all(fine.basis_x.degrees >= 1.5 * coarse.basis_x.degrees)
    assert np.array_equal(fine.basis_x.breakpoints, coarse.basis_x.breakpoints)
    assert fine.basis_y.size == 12


def test_three_span_plate():
    reference = plate((1, 9), guides(), degrees=[22, 22, 22]).modes(10).eigenvalues
    assert_bounds(plate((24, 4), guides()), reference)


@pytest.mark.slow
def test_stiff_guide_pads():
    pads = guides("springs", stiffness=1e13, length=0.02)
    layout = plate((40, 4), pads).basis_x
    reference = plate((1, 9), pads, degrees=[24 if h > 0.3 else 14 for h in layout.lengths]).modes(10).eigenvalues
    assert_bounds(plate((40, 4), pads), reference)


@pytest.mark.slow
def test_shipped_three_span_blade_converged():
    """examples/wide_blade_three_span.toml at its 40 x 8 terms: the first eight
    modes within 1e-4 (measured 2e-5 to 6e-5 against a 120 x 12 model; before
    the degrees were shared by need, 1.0e-3 to 1.5e-3)."""
    model = THREE_SPAN.model()
    assert error_estimate(model, 8).max() < 1e-4
