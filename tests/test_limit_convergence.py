"""A stability limit's convergence in the number of terms (sawblade.closedloop.limit_convergence).

The check's answer is the refined model's own limit: it must equal a full
scan and bisection of the refined model over the whole range (the direct
route), however far the model's limit is from it, and its verdict must
follow from the two numbers. The plate is small (6 x 4 terms, refined
18 x 8) and cut: the refinement moves the open loop's flutter load from 28.0
to 15.1 kN/m (a 160 Hz mode gives way to the 150 Hz one) and the rate
loop's from 30.0 to 23.9 kN/m.
"""

import math

import numpy as np
import pytest

import sawblade as sb
from sawblade.closedloop.limit_convergence import LIMIT_CONVERGENCE, refined_limit, refined_limits
from sawblade.closedloop.limits import stability_limit
from sawblade.control import rate_feedback
from sawblade.convergence import refined_model
from sawblade.plant import plant
from sawblade.plate import PlateSystem

KEY = "load.0.value"
BLADE = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
OPERATION = sb.Operation(tension=37.5e3, speed=45.0, eta=1.0)
UPPER = 80e3


def cutting_plate(terms=(6, 4)):
    load = sb.Load("follower", 0.0, region=(0.24, 0.56), edge="cutting", name="cutting")
    return PlateSystem(BLADE, OPERATION, loads=[load], discretisation=sb.Discretisation("polynomial", terms),
                       stress=sb.Stress(tensioning=20e3), damping=sb.Damping(modal=0.01),
                       actuators=[sb.Actuator(at=(0.3, 0.02), name="actuator[0]")],
                       sensors=[sb.Sensor(at=(0.3, 0.02), measures="position", name="sensor[0]")])


@pytest.fixture(scope="module")
def case():
    model = cutting_plate()
    fine = refined_model(model)
    loops = {"open loop": None, "rate": rate_feedback(plant(model), 10.0, rolloff=4000.0)}
    direct = {name: stability_limit(fine, KEY, K, upper=UPPER, tolerance=1e-5) for name, K in loops.items()}
    own = {name: stability_limit(model, KEY, K, upper=UPPER, tolerance=1e-6) for name, K in loops.items()}
    return model, fine, loops, direct, own


def test_the_refined_limit_is_the_refined_models_own(case):
    model, fine, loops, direct, own = case
    for name, K in loops.items():
        assert own[name].status == direct[name].status == "crossing"
        r = refined_limit(model, KEY, K, own[name].limit, 0.0, UPPER, tolerance=1e-6, fine=fine)
        # the bisection stops at the larger of the tolerance and a twentieth of the threshold
        assert r.refined == pytest.approx(direct[name].limit, rel=LIMIT_CONVERGENCE / 20)
        assert r.kind == direct[name].kind
        assert r.frequency_hz == pytest.approx(direct[name].frequency_hz, rel=1e-2)
        assert r.change == pytest.approx(r.refined / own[name].limit - 1.0, rel=1e-12)
        assert r.change < -0.1 and not r.converged
        assert r.terms == fine.discretisation.terms and r.evaluations < 20
        # the verdict is the change against the threshold
        loose = refined_limit(model, KEY, K, own[name].limit, 0.0, UPPER, tolerance=1e-6, fine=fine, threshold=0.5)
        assert loose.converged and loose.threshold == 0.5


@pytest.mark.parametrize("start", [0.4, 1.7])
def test_a_start_far_from_the_refined_limit_moves_the_window(case, start):
    model, fine, loops, direct, own = case
    r = refined_limit(model, KEY, None, start * direct["open loop"].limit, 0.0, UPPER, fine=fine)
    assert r.refined == pytest.approx(direct["open loop"].limit, rel=LIMIT_CONVERGENCE / 20)
    assert abs(r.change) > LIMIT_CONVERGENCE and not r.converged


def test_stable_up_to_the_end_and_unstable_at_the_start(case):
    model, fine, loops, direct, own = case
    limit = direct["open loop"].limit
    above = refined_limit(model, KEY, None, 0.5 * limit, 0.0, 0.9 * limit, fine=fine)
    assert above.refined == math.inf and above.change == math.inf and not above.converged
    assert "stable up to the range's end" in above.text()
    below = refined_limit(model, KEY, None, 1.2 * limit, 1.1 * limit, UPPER, fine=fine)
    assert below.refined == pytest.approx(1.1 * limit) and not below.converged


def test_several_loops_at_once_equal_one_by_one(case):
    model, fine, loops, direct, own = case
    together = refined_limits(model, KEY, {n: (K, own[n].limit) for n, K in loops.items()} | {"none": (None, np.inf)},
                              0.0, UPPER, tolerance=1e-6)
    assert together["none"] is None
    for name, K in loops.items():
        alone = refined_limit(model, KEY, K, own[name].limit, 0.0, UPPER, tolerance=1e-6, fine=fine)
        assert together[name] == alone


def test_an_infinite_limit_is_refused(case):
    model, fine, *_ = case
    with pytest.raises(ValueError, match="finite"):
        refined_limit(model, KEY, None, math.inf, 0.0, UPPER, fine=fine)
