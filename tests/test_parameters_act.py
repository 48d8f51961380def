"""Every numeric parameter a study exposes acts on what it should, or is refused where it cannot.

The parameters are enumerated from :meth:`Study.numeric_parameters` of small
studies that between them hold every kind of item (beam, string and plate;
point, region and edge loads of every kind; force and electromagnet
actuators; position and velocity sensors; disturbances; guides; in-plane
stress). For each parameter, changed a little:

* an eigenvalue sweep (:func:`sweep_study`) moves the eigenvalues, or the
  parameter is refused there and the eigenvalues are indeed unchanged;
* the closed-loop evaluator (robustness grids, ``analyse --over``) moves the
  closed loop, or the parameter is refused there and nothing moves;
* disturbance positions move the H2 norms and leave the plant (nu-gap,
  ``b(P, K)``, poles) as it was.
"""

from __future__ import annotations

import copy

import control as ct
import numpy as np
import pytest

from sawblade.closedloop.evaluator import ClosedLoopEvaluator
from sawblade.errors import StudyError
from sawblade.studies.run import sweep_study
from sawblade.study import parse_study
from sawblade.study.parameters import check_acting, inert_reason, parameter_key

ELECTROMAGNET = {"model": "electromagnet", "arrangement": "differential", "force_constant": 3e-6,
                 "bias_current": 1.0, "gap": 3e-3, "drive": "current", "bandwidth": 12566.0}

STUDIES = {
    # lateral follower only: xi has nothing to act on
    "beam": ({"blade": {"model": "beam", "span": 0.9, "width": 0.03, "thickness": 0.9e-3},
              "operation": {"tension": 300.0, "speed": 20.0, "eta": 0.5, "xi": 0.2},
              "discretisation": {"terms": 12},
              "load": [{"kind": "spring", "value": 1e3, "at": 0.6},
                       {"kind": "damper", "value": 0.5, "region": [0.2, 0.7]},
                       {"kind": "follower", "value": 5.0, "at": 0.5, "components": "lateral"},
                       {"kind": "mass", "value": 0.01, "at": 0.7}],
              "actuator": [{"at": 0.3}], "sensor": [{"at": 0.3, "measures": "velocity"}],
              "disturbance": [{"at": 0.45}]}, 1.0),
    # no bending stiffness: Young's modulus and Poisson's ratio have nothing to act on
    "string": ({"blade": {"model": "string", "span": 0.9, "width": 0.03, "thickness": 0.9e-3},
                "operation": {"tension": 300.0, "speed": 10.0},
                "discretisation": {"terms": 8, "basis": "sine"},
                "load": [{"kind": "follower", "value": 20.0, "region": [0.1, 0.4], "components": "inline"},
                         {"kind": "damper", "value": 0.5}],
                "actuator": [{"at": 0.3}], "sensor": [{"at": 0.3, "measures": "velocity"}],
                "disturbance": [{"at": 0.45}]}, 1.0),
    # an electromagnet: its position changes the stiffness, so the eigenvalues
    "plate": ({"blade": {"model": "plate", "span": 0.8, "width": 0.25, "thickness": 1.5e-3},
               "operation": {"tension": 37.5e3, "speed": 30.0, "eta": 0.5, "xi": 0.1},
               "stress": {"tensioning": 2e4, "tilt": 1e3, "crown": 5e2},
               "discretisation": {"terms": [5, 3], "basis": "sine"}, "damping": {"modal": 0.01},
               "load": [{"kind": "follower", "value": 1e4, "edge": "cutting", "region": [0.24, 0.56]},
                        {"kind": "spring", "value": 1e3, "at": [0.5, 0.1]},
                        {"kind": "feed", "value": 5e3, "edge": "cutting", "region": [0.24, 0.56]},
                        {"kind": "spring", "value": 1e5, "region": [0.1, 0.3]}],
               "guide": [{"at": 0.7, "model": "springs", "pad": [0.05, 0.2], "stiffness": 1e9, "length": 0.02}],
               "actuator": [dict(at=[0.3, 0.02], **ELECTROMAGNET)],
               "sensor": [{"at": [0.3, 0.02], "measures": "position"}],
               "disturbance": [{"at": [0.4, 0.0]}]}, 1.0),
}

#: relative change below which an output counts as unchanged (the inert ones change by exactly 0)
STILL = 1e-12
#: relative change above which it counts as moved
MOVED = 1e-7


def _perturbed(study, name):
    """A nearby value the study file accepts."""
    key = parameter_key(name)
    value = study.value(key)
    if key == "discretisation.terms":
        return value + 2
    if key.endswith(".at") or ".at." in key or ".region." in key or ".pad." in key:
        return value + 0.03 if value < 0.5 * study.blade.width or not key.endswith(".1") else value - 0.03
    if key == "operation.eta":
        return 0.8
    if key == "operation.xi":
        return value + 0.2
    if key == "material.poisson_ratio":
        return 0.25
    return value * 1.1 if value else 0.1


def _relative(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)))


def _eigen_change(study, name, value):
    lam0 = study.model().modes(4).eigenvalues
    lam1 = study.replace(name, value).model().modes(4).eigenvalues
    return _relative(lam0, lam1)


@pytest.fixture(scope="module", params=sorted(STUDIES))
def case(request):
    data, gain = STUDIES[request.param]
    study = parse_study(data, request.param)
    evaluator = ClosedLoopEvaluator(study, {"K": ct.ss([], [], [], [[gain]])})
    return study, evaluator, evaluator.evaluate({})


def test_every_numeric_parameter_acts_or_is_refused(case):
    study, evaluator, base = case
    assert base["stable"] == [True]
    names = study.numeric_parameters()
    assert len(names) > 20
    refused = {"modes": [], "loop": []}
    for name in names:
        value = _perturbed(study, name)
        # -- eigenvalue sweeps
        reason = inert_reason(study, name, "modes")
        if reason is None:
            ds = sweep_study(study, name, [study.value(name), value], count=4)
            lam = ds["growth_rate"].values + 1j * ds["frequency"].values
            assert _relative(lam[0], lam[1]) > MOVED, f"{study.source}: sweep over {name} is flat"
        else:
            refused["modes"].append(name)
            assert "\n" not in reason and name.split(".")[-1] in reason
            with pytest.raises(StudyError, match="changes nothing|not its eigenvalues"):
                sweep_study(study, name, [study.value(name), value], count=4)
            assert _eigen_change(study, name, value) < STILL, f"{study.source}: {name} refused but moves modes"
        # -- closed loops (grids, analyse --over)
        reason = inert_reason(study, name, "loop")
        if reason is not None:
            refused["loop"].append(name)
            with pytest.raises(StudyError, match="changes nothing"):
                check_acting(study, name, "loop")
        moved = evaluator.evaluate({name: value})
        h2 = _relative(base["h2_norm"], moved["h2_norm"])
        plant = abs(moved["nugap"] - base["nugap"]) + _relative(base["stability_margin"], moved["stability_margin"])
        poles = _relative(base["spectral_abscissa"], moved["spectral_abscissa"])
        key = parameter_key(name)
        if reason is not None:
            assert max(h2, plant, poles) < STILL, f"{study.source}: {name} refused but moves the loop"
        elif key.startswith("disturbance."):
            # the disturbance input moves; the plant and the loop's poles do not
            assert h2 > MOVED, f"{study.source}: {name} does not move the H2 norm"
            assert moved["nugap"] == 0.0 and plant < STILL and poles < STILL
        else:
            assert h2 > MOVED and plant > MOVED, f"{study.source}: {name} does not move the closed loop"
    # what is refused, and only that
    model = study.blade.model
    expected_loop = {"beam": ["xi", "operation.xi", "material.poisson_ratio"],
                     "string": ["material.youngs_modulus", "material.poisson_ratio"], "plate": []}[model]
    assert sorted(refused["loop"]) == sorted(expected_loop)
    positions = [n for n in names if n.startswith(("disturbance.", "sensor."))
                 or (n.startswith("actuator.") and model != "plate")]
    assert sorted(refused["modes"]) == sorted(expected_loop + positions)


def test_eta_at_rest_is_refused_unless_speed_varies_with_it():
    data = {"blade": {"model": "beam", "span": 0.9, "width": 0.03, "thickness": 9e-4}, "operation": {"speed": 0.0, "eta": 0.5}, "discretisation": {"terms": 10}}
    study = parse_study(data)
    with pytest.raises(StudyError, match="speed = 0"):
        check_acting(study, "eta", "modes")
    check_acting(study, "eta", "loop", others=("speed",))


def test_study_files_refuse_inert_parameters_with_one_line():
    base = {"blade": {"model": "beam", "span": 0.9, "width": 0.03, "thickness": 9e-4}, "operation": {"speed": 20.0}, "discretisation": {"terms": 10},
            "actuator": [{"at": 0.3}], "sensor": [{"at": 0.3}], "disturbance": [{"at": 0.45}],
            "controller": {"kind": "rate", "gain": 1.0}}
    cases = [({"analysis": {"sweep": [{"over": "disturbance.0.at", "start": 0.1, "stop": 0.8, "count": 3}]}},
              "analysis.sweep[0].over: disturbance.0.at moves the disturbance force"),
             ({"analysis": {"sweep": [{"over": "sensor.0.at", "start": 0.1, "stop": 0.8, "count": 3}]}},
              "sensor.0.at moves a sensor"),
             ({"robustness": {"grid": [{"over": {"material.poisson_ratio": [0.2, 0.3]}}]}},
              "robustness.grid[0].over: material.poisson_ratio changes nothing for blade.model = 'beam'"),
             ({"robustness": {"grid": [{"over": {"xi": [0.0, 0.5]}}]}}, "operation.xi changes nothing here"),
             ({"robustness": {"synthesis": [{"over": "material.poisson_ratio", "values": [0.2, 0.3]}]}},
              "poisson_ratio changes nothing")]
    for extra, words in cases:
        with pytest.raises(StudyError) as error:
            parse_study({**base, **extra}, "s.toml")
        assert words in str(error.value) and "\n" not in str(error.value)
    # a grid over a disturbance position is accepted (it acts on the closed loop)
    parse_study({**base, "robustness": {"grid": [{"over": {"disturbance.0.at": "0.1:0.8:3"}}]}})


def _edited_by_hand(data, name, value):
    """The study table with one value replaced (without :meth:`Study.replace`)."""
    data = copy.deepcopy(data)
    parts = parameter_key(name).split(".")
    node = data
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
    node[int(parts[-1]) if isinstance(node, list) else parts[-1]] = value
    return data


@pytest.mark.parametrize("label", sorted(STUDIES))
def test_a_sweep_is_the_study_file_edited_to_each_value(label):
    """At two values of every parameter a sweep accepts, its eigenvalues are those of the file edited to the
    value (the same basis and matrices: to rounding), and its unit is the file's. Without modal damping,
    whose matrix is the operating point's (README)."""
    data = copy.deepcopy(STUDIES[label][0])
    data.pop("damping", None)
    study = parse_study(data, label)
    for name in study.numeric_parameters():
        if inert_reason(study, name, "modes") is not None or name == "discretisation.terms":
            continue
        value = _perturbed(study, name)
        values = [value, 0.5 * (value + study.value(name))]
        ds = sweep_study(study, name, values, count=4)
        def plain(unit):
            return unit.replace("**", "^").replace("*", " ")
        assert plain(ds[ds.attrs["parameter"]].attrs["units"]) == plain(study.parameter_units(name)), name
        lam = ds["growth_rate"].values + 1j * ds["frequency"].values
        for v, row in zip(values, lam):
            edited = parse_study(_edited_by_hand(data, name, v), label).model()
            reference = edited.modes(min(edited.size, 10)).eigenvalues
            gap = max(np.min(np.abs(reference - z)) / abs(z) for z in row)
            assert gap < 1e-9, f"{label}: sweep over {name} at {v} is not the edited file's ({gap:.1e})"
