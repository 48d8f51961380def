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

What it gives (2026-12-21, ``OPENBLAS_NUM_THREADS=1 python
examples/wide_blade_largest_cutting_load.py``, each blade on its study's own
terms; 743 s on a loaded two-core machine, 91 s of it the single span):

* Single span, 12 x 8 terms (96 degrees of freedom): rate feedback's certified
  limit 43.17 kN/m; the design (gain 0.0100 -> 0.0105 A s/V, roll-off 4000 ->
  4020 rad/s, damping 0.70 -> 0.68) is certified to 71.70 kN/m, bisection
  71.70 kN/m (relative difference 7e-8). The 159 Hz cutting flutter no longer
  limits it: the crossing at 71.70 kN/m is a 1086 Hz flutter, beyond the
  255 Hz up to which the model's modes are converged: spill-over into modes of
  the discretisation, not a limit of the blade. The actuator demand rises from
  0.80 A/N at no load to 21.9 A/N at 71.56 kN/m (the limit kept with the decay
  margin): the coil current reaches its 1 A bias for a 0.046 N sinusoidal
  force there. (At 16 x 8 terms and more the start's limit is 41.3 kN/m, not
  43.2: see examples/thesis_fig5_cutting_limits.py.)
* Three spans, 44 x 7 terms (294 degrees of freedom, converged to 1e-3 in the
  limit): rate feedback through the non-cutting spans is certified to
  27.06 kN/m (open loop 26.94); the design (gain 0.010 -> 0.028 A s/V,
  roll-off 4000 -> 5360 rad/s, damping 0.70 -> 0.44) to 27.22 kN/m, bisection
  27.22 kN/m (1.7e-7): 0.6 % more, the 158 Hz cutting-span flutter still
  limiting, well inside the converged band (375 Hz). What limits it is the
  blade: the guides hold w = 0 across the width, so the cutting span's
  flutter mode is nearly uncontrollable and unobservable from the outer spans,
  and the 2.8 times higher gain buys 0.6 % at a demand of 55.8 A/N at no load
  (the start: 0.38 A/N), the coil's bias reached at 0.018 N. The 28 x 7 model
  of before gave 29.26 -> 29.53 kN/m: 8 % too high, as its open-loop limit.

tests/test_example_cutload.py runs both blades on small models (6 x 3 and
16 x 4 terms).
"""

import copy
import json
import sys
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
    start = design(study, "rate").controller
    points = [d.at for d in study.disturbances] or None
    result = design_cutting_load(model, LOAD, UPPER, start=start, structure="rate", iterations=iterations,
                                 disturbances=points)
    plain = stability_limit(model, LOAD, start, upper=UPPER, tolerance=1e-8, samples=41)
    check = stability_limit(model, LOAD, result.controller, upper=UPPER, tolerance=1e-8, samples=41)
    loop = affine_loop(model, LOAD, (0.0, UPPER), points)
    demand = {f"{p:.6g}": command_peak(loop, result.controller, p) for p in (0.0, result.optimised)}
    # the start's demand at the same loads (inf where its loop is unstable: it may restabilise past its limit)
    start_demand = {f"{p:.6g}": command_peak(loop, start, p) for p in (0.0, result.optimised)}
    bias = min(x.value for a in model.actuators for x in actuator_limits(a)["coil current"])
    out = {"terms": list(data["discretisation"]["terms"]), "model_size": model.size,
           "start_certified_limit": plain.limit, "start_rate": rate_parameters(start),
           "design": result.summary(), "design_rate": rate_parameters(result.controller), "bisection": check.limit,
           "bisection_crossing_hz": check.frequency_hz, "demand_A_per_N": demand,
           "start_demand_A_per_N": start_demand, "bias_current_A": bias,
           "largest_sinusoid_N": {k: largest_level(v, bias) for k, v in demand.items()}}
    if band and result.crossing is not None:
        edge = estimated_band(model)
        out["band_rad_s"] = edge.frequency_rad_s
        out["crossing_beyond_band"] = bool(edge.beyond(result.crossing.frequency_rad_s))
    return out


def rate_parameters(K):
    """``{"gain", "rolloff_rad_s", "damping_ratio"}`` of the first channel of a rate controller (u = -K y).

    ``K = gain w_r^2 s / (s^2 + 2 zeta_r w_r s + w_r^2)`` per channel (:func:`sawblade.control.rate.rate_feedback`):
    ``A_k = [[0, w_r], [-w_r, -2 zeta_r w_r]]``, ``C_k = [0, gain w_r]``; gain [A / (V/s)].
    """
    from sawblade.lti.statespace import matrices

    Ak, _, Ck, _ = matrices(K)
    wr = float(Ak[0, 1])
    return {"gain": float(Ck[0, 1]) / wr, "rolloff_rad_s": wr, "damping_ratio": float(-Ak[1, 1] / (2.0 * wr))}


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
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    for blade, r in main(sys.argv[1] if len(sys.argv) > 1 else None).items():
        d = r["design"]
        print(f"{blade} ({r['terms'][0]} x {r['terms'][1]} terms): start {r['start_certified_limit']:.6g} N/m -> "
              f"certified {d['limit']:.6g} N/m (bisection {r['bisection']:.6g}); crossing {d['crossing']}; band "
              f"{r.get('band_rad_s', float('nan')):.5g} rad/s, crossing beyond it: {r.get('crossing_beyond_band')}; "
              f"rate {r['start_rate']} -> {r['design_rate']}; demand {r['start_demand_A_per_N']} -> "
              f"{r['demand_A_per_N']} A/N")
