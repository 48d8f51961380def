"""The operating envelope, certified (MODEL.md section 7): where each controller is stable for *every*
speed, tension and cutting load of a range, not only at the samples of a grid.

Physics. The narrow rig of ``examples/narrow_rig_robustness.toml`` (0.9 m, 30 mm x 0.9 mm, 300 N) with
its five named designs (classical rate feedback, LQG1, HINF1-3), each designed at 40 m/s and held
fixed: certified over 0-60 m/s on a counterweight (``eta = 1``), 0-35 m/s on fixed wheels (``eta = 0``)
and over tension 160-400 N at 40 m/s. Then the wide blade of ``examples/wide_blade_cutting_control.toml``:
the certified range of cutting load from 0 to 60 kN/m, open loop and with its loop-shaping controller.
Each certificate solves the exact crossing conditions of the closed loop's eigenvalues (guardian map):
the stable sub-intervals, and every divergence or flutter crossing with its frequency.

Run ``python examples/certified_envelope.py [OUT]``; writes ``certified_envelope.json`` into OUT
(about 25 s). It warns once that the transducers at x = 0.3 m = l / 3 sit on nodes of the stationary
modes 3 and 6 (66.8 and 155.3 Hz), which they can hardly control or observe.

What it gives (30 terms). Counterweight, 0-60 m/s: HINF1 and HINF3 stable throughout, classical from
33.45 m/s up, HINF2 from 25.99 to 41.52 m/s, LQG1 from 38.78 to 40.83 m/s. Fixed wheels, 0-35 m/s:
HINF1 to 26.66 m/s, HINF3 to 30.27 m/s, HINF2 from 15.13 to 21.09 m/s, LQG1 and classical nowhere
(classical: a 1.06 kHz mode stays unstable throughout, its growth rate falling from 0.51 1/s at rest
to 0.006 1/s at 35 m/s; a 1.98 kHz spill-over mode turns stable at 16.49 m/s so slowly, -7e-3 1/s per
m/s, that its direction is told by its own error bound rather than the uniform rounding band; a
divergence at 32.71 m/s). Tension 160-400 N at 40 m/s: classical and HINF3 throughout, HINF1 from 176.4 N, HINF2 from
292.3 to 377.9 N, LQG1 from 296.6 to 322.8 N. The wide blade's cutting load, 0-60 kN/m: open loop to
15.52 kN/m, with its loop-shaping controller to 38.13 kN/m (and again from 59.69 kN/m).
"""

import json
import sys
from pathlib import Path

import sawblade as sb
from sawblade.studies import design_all

EXAMPLES = Path(__file__).resolve().parent

#: (label, parameter, interval, fixed parameters) of the narrow rig's certificates
RIG_RANGES = (("counterweight, speed", "speed", (0.0, 60.0), {"eta": 1.0}),
              ("fixed wheels, speed", "speed", (0.0, 35.0), {"eta": 0.0}),
              ("tension at 40 m/s", "tension", (160.0, 400.0), {}))


def _entry(system, K, parameter, interval):
    """The certificate as CONFIG.md's dict with its run time, or ``{"undecided": reason}`` where the
    guardian map cannot decide it (as the report's certified sections record it)."""
    try:
        certificate = sb.certify_stability(system, K, parameter, interval)
    except sb.NumericalError as exc:
        return {"parameter": parameter, "interval": list(interval), "undecided": str(exc)}
    out = certificate.to_dict()
    out["seconds"] = round(float(certificate.seconds), 3)
    return out


def main(out_dir=None, terms=None):
    """Certificates of the narrow rig's five designs and of the wide blade's cutting-load range.

    Parameters
    ----------
    out_dir : path, optional
        Where ``certified_envelope.json`` goes (nothing written when None).
    terms : int, optional
        Beam terms of the rig (default: the study file's 30); the wide blade keeps its own.

    Returns
    -------
    dict
        ``rig``: ``{design: {label: certificate dict}}``; ``wide_blade``: ``{"open loop" | name:
        certificate dict}`` over the cutting load. A range the certificate cannot decide gives
        ``{"parameter", "interval", "undecided": reason}`` instead.
    """
    rig = sb.load_study(EXAMPLES / "narrow_rig_robustness.toml")
    if terms is not None:
        rig = rig.replace("discretisation.terms", terms)
    named = [t["name"] for t in rig.controllers if t["kind"] != "envelope"]  # the five of the thesis
    designs = {name: d.controller for name, d in design_all(rig, named).items()}
    results = {"rig": {}, "wide_blade": {}}
    for name, K in designs.items():
        results["rig"][name] = {}
        for label, parameter, interval, fixed in RIG_RANGES:
            local = rig
            for key, value in fixed.items():
                local = local.replace(key, value)
            results["rig"][name][label] = _entry(local.model(), K, parameter, interval)
    wide = sb.load_study(EXAMPLES / "wide_blade_cutting_control.toml")
    model = wide.model()
    controlled = sb.design(wide)
    for name, K in (("open loop", None), (controlled.kind, controlled.controller)):
        results["wide_blade"][name] = _entry(model, K, "load.0.value", (0.0, 60e3))
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "certified_envelope.json").write_text(json.dumps(results, indent=1))
    return results


def _ranges(entry):
    return ", ".join(f"{lo:.6g} to {hi:.6g}" for lo, hi in entry["stable_intervals"]) or "none"


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    results = main(sys.argv[1] if len(sys.argv) > 1 else ".")
    for name, rows in results["rig"].items():
        for label, entry in rows.items():
            print(f"{name:10s} {label:22s} {entry.get('undecided') or 'stable for ' + _ranges(entry)}")
    for name, entry in results["wide_blade"].items():
        print(f"wide blade {name:16s} cutting load "
              f"{entry.get('undecided') or 'stable for ' + _ranges(entry) + ' N/m'}")
