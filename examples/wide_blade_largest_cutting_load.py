"""The largest certified cutting load of the wide blade (issue 14, item 3; MODEL.md section 7).

Physics. While the wide blade cuts, the lateral part of the cutting (follower)
load is circulatory and one of its modes flutters at a finite load
(examples/thesis_fig5_cutting_limits.py: 15.5 kN/m open loop on the single span).
The load enters the closed loop affinely, ``Acl(p) = Acl(0) + p A_1``, so the
largest load up to which a fixed controller keeps the loop stable has a
gradient with respect to the controller's parameters (the implicit function
theorem on the crossing eigenvalue), and BFGS can maximise it
(:func:`sawblade.closedloop.cutload.design_cutting_load`); the guardian map then
certifies the whole range ``[0, p*]`` (no window of instability between samples).

What is computed, per blade (``single``: examples/wide_blade_cutting_control.toml;
``three_span``: examples/wide_blade_three_span_control.toml, the transducers on
the non-cutting spans): the study's rate feedback as the start (its gain, roll-off
and damping optimised), the start's and the design's certified limits, the
bisection of :func:`sawblade.closedloop.limits.stability_limit` on the design
(the independent check), the crossing that limits the design and whether its
frequency lies beyond the model's converged band
(:func:`sawblade.convergence.estimated_band`: a crossing there is spill-over
into modes the model does not resolve, not a property of the blade), and the
actuator demand: the peak gain from the disturbance force to the coil current
at the decay-limited load ``p*`` against the bias current (the linear limit of
:func:`sawblade.closedloop.linear_limits.actuator_limits`), as the largest
sinusoidal disturbance force the loop takes there linearly.

Run ``python examples/wide_blade_largest_cutting_load.py [OUT]``; writes
``wide_blade_largest_cutting_load.json`` into OUT.
"""

import copy
import json
import sys
import warnings
from pathlib import Path

import sawblade as sb
from sawblade.closedloop.cutload import affine_loop, command_peak, design_cutting_load
from sawblade.closedloop.limits import stability_limit
from sawblade.closedloop.linear_limits import actuator_limits, largest_level
from sawblade.convergence import estimated_band
from sawblade.studies import design

EXAMPLES = Path(__file__).resolve().parent
BLADES = {"single": "wide_blade_cutting_control.toml", "three_span": "wide_blade_three_span_control.toml"}
LOAD = "load.0.value"
UPPER = 100000.0        # N/m searched


def blade_limits(path, terms=None, iterations=20, band=True):
    """The start's and the design's certified cutting-load limits of one study, checked and judged."""
    data = copy.deepcopy(sb.load_study(path).data)
    if terms is not None:
        data["discretisation"]["terms"] = list(terms)
    study = sb.parse_study(data, source=str(path))
    model = study.model()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = design(study, "rate").controller
    points = [d.at for d in study.disturbances] or None
    result = design_cutting_load(model, LOAD, UPPER, start=start, structure="rate", iterations=iterations,
                                 disturbances=points)
    plain = stability_limit(model, LOAD, start, upper=UPPER, tolerance=1e-8, samples=41)
    check = stability_limit(model, LOAD, result.controller, upper=UPPER, tolerance=1e-8, samples=41)
    loop = affine_loop(model, LOAD, (0.0, UPPER), points)
    demand = {f"{p:.6g}": command_peak(loop, result.controller, p) for p in (0.0, result.optimised)}
    bias = min(x.value for a in model.actuators for x in actuator_limits(a)["coil current"])
    out = {"terms": list(data["discretisation"]["terms"]), "start_certified_limit": plain.limit,
           "design": result.summary(), "bisection": check.limit,
           "demand_A_per_N": demand, "bias_current_A": bias,
           "largest_sinusoid_N": {k: largest_level(v, bias) for k, v in demand.items()}}
    if band and result.crossing is not None:
        edge = estimated_band(model)
        out["band_rad_s"] = edge.frequency_rad_s
        out["crossing_beyond_band"] = bool(edge.beyond(result.crossing.frequency_rad_s))
    return out


def main(out_dir=None, single=None, three_span=None, blades=tuple(BLADES), iterations=20, band=True):
    """The limits of each blade; ``single``, ``three_span``: ``(nx, ny)`` terms in place of the study file's."""
    terms = {"single": single, "three_span": three_span}
    results = {name: blade_limits(EXAMPLES / BLADES[name], terms[name], iterations, band) for name in blades}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "wide_blade_largest_cutting_load.json").write_text(json.dumps(results, indent=1, default=str))
    return results


if __name__ == "__main__":
    for blade, r in main(sys.argv[1] if len(sys.argv) > 1 else None).items():
        d = r["design"]
        print(f"{blade}: start {r['start_certified_limit']:.6g} N/m -> certified {d['limit']:.6g} N/m "
              f"(bisection {r['bisection']:.6g}); crossing {d['crossing']}; beyond band: "
              f"{r.get('crossing_beyond_band')}; demand {r['demand_A_per_N']}")
