"""The operating envelope, certified (MODEL.md section 7): where each controller is stable for *every*
speed, tension and cutting load of a range, not only at the samples of a grid.

Physics. The narrow rig of ``examples/narrow_rig_robustness.toml`` (0.9 m, 30 mm x 0.9 mm, 300 N) with
its five named designs (classical rate feedback, LQG1, HINF1-3), each designed at 40 m/s and held
fixed: certified over 0-60 m/s on a counterweight (``eta = 1``), 0-35 m/s on fixed wheels (``eta = 0``)
and over tension 160-400 N at 40 m/s. Then the wide blade of ``examples/wide_blade_cutting_control.toml``:
the certified range of cutting load from 0 to 60 kN/m, open loop and with its loop-shaping controller.
Each certificate solves the exact crossing conditions of the closed loop's eigenvalues (guardian map):
the stable sub-intervals, and every divergence or flutter crossing with its frequency.

Run ``python examples/certified_envelope.py [OUT]``; writes ``certified_envelope.json`` into OUT.
"""

import json
import sys
import warnings
from pathlib import Path

import sawblade as sb
from sawblade.studies import design_all

EXAMPLES = Path(__file__).resolve().parent

#: (label, parameter, interval, fixed parameters) of the narrow rig's certificates
RIG_RANGES = (("counterweight, speed", "speed", (0.0, 60.0), {"eta": 1.0}),
              ("fixed wheels, speed", "speed", (0.0, 35.0), {"eta": 0.0}),
              ("tension at 40 m/s", "tension", (160.0, 400.0), {}))


def _entry(certificate):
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
        certificate dict}`` over the cutting load.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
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
                certificate = sb.certify_stability(local.model(), K, parameter, interval)
                results["rig"][name][label] = _entry(certificate)
        wide = sb.load_study(EXAMPLES / "wide_blade_cutting_control.toml")
        model = wide.model()
        controlled = sb.design(wide)
        for name, K in (("open loop", None), (controlled.kind, controlled.controller)):
            results["wide_blade"][name] = _entry(sb.certify_stability(model, K, "load.0.value", (0.0, 60e3)))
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
            print(f"{name:10s} {label:22s} stable for {_ranges(entry)}")
    for name, entry in results["wide_blade"].items():
        print(f"wide blade {name:16s} cutting load stable for {_ranges(entry)} N/m")
