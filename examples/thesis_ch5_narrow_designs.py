"""The named controllers of the narrow-rig control chapter (thesis chapter 5), compared.

Physics. The narrow rig of ``examples/narrow_rig_control.toml`` (0.9 m span,
30 mm x 0.9 mm, 300 N on a counterweight, 40 m/s) is fitted with a collocated
differential electromagnet (current driven, 2 kHz driver) and an eddy-current
position sensor at x = 0.3 m, with a disturbance force at mid-span. Every
controller is for negative feedback, u = -K y, and is designed at 40 m/s;
each loop is then judged on the full 30-term plant, at 40 m/s and over the
speeds 0, 10, ..., 60 m/s (the controller held fixed).

The designs.

* ``classical``: rate (velocity) feedback with a second-order roll-off,
  ``K(s) = g s w_r^2 / (s^2 + 2 zeta w_r s + w_r^2)``, g = 2e-4 A/(V/s),
  w_r = 5000 rad/s. Collocated rate feedback is a damper below w_r; a larger
  gain (more than 1.19 times this, 2.4e-4 A/(V/s): the loop's gain margin;
  5e-4 and 1e-3 are unstable) destabilises modes above the roll-off (the
  loop's phase lag there makes the "damper" pump energy in).
* ``LQG1``: LQG on the full plant, state_weight = 1e8 1/m^2 on the squared
  deflection at the sensor, control_weight = 1, process_noise = 1 N^2 s,
  sensor_noise = 1e-3 V^2 s (a deliberately pessimistic sensor: with the
  probe's own 5e-11 V^2 s the Kalman filter is fast and b(P, K) falls from
  0.057 to 1.1e-3).
  LQG on a 4- or 8-mode design model spills over: the full loop is unstable.
* ``HINF1``, ``HINF2``, ``HINF3``: Glover-McFarlane loop shaping
  (``hinf_loopshaping``, gamma = 1.1 gamma_min) with the PI-like
  precompensator W1 = k (s + 100) / (s + 1) at k = 0.03 on 4 modes (the
  study file's own design), k = 0.1 on 4 modes (a higher crossover) and
  k = 0.01 on 6 modes (a lower one).
  The weighted-plant ``hinf`` (SLICOT SB10AD, state_weight 1e8 to 1e10, 4 to
  8 design modes) was tried first: every such controller stabilises its
  design model and destabilises the full plant (spillover into the modes
  between 100 and 1200 Hz), and on the full 62-state plant the gamma
  bisection did not finish within 200 s, so the H-infinity designs here are
  loop-shaping ones.

What is reported. For each design: its order, stability at 40 m/s, the
generalised stability margin b(P, K), gamma (loop shaping), the gain, phase
and disk margins of the loop broken at the plant input
(:func:`sawblade.loop_margins`), the closed-loop H2 norm from the
disturbance force to the deflection at the sensor, and, over the speeds,
closed-loop stability, b and the largest closed-loop growth rate.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.studies import analyse, design
from sawblade.plant import plant
from sawblade.robust import loop_margins

STUDY = Path(__file__).resolve().parent / "narrow_rig_control.toml"


def _precompensator(k):
    return {"num": [k, 100.0 * k], "den": [1.0, 1.0]}


#: The ``[controller]`` table of each named design.
DESIGNS = {
    "classical": {"kind": "rate", "gain": 2e-4, "rolloff": 5000.0},
    "LQG1": {"kind": "lqg", "state_weight": 1e8, "control_weight": 1.0, "process_noise": 1.0,
             "sensor_noise": 1e-3},
    "HINF1": {"kind": "hinf_loopshaping", "W1": _precompensator(0.03), "factor": 1.1, "modes": 4},
    "HINF2": {"kind": "hinf_loopshaping", "W1": _precompensator(0.1), "factor": 1.1, "modes": 4},
    "HINF3": {"kind": "hinf_loopshaping", "W1": _precompensator(0.01), "factor": 1.1, "modes": 6},
}


def study_with(controller, base=None):
    """The narrow-rig control study with its ``[controller]`` table replaced."""
    base = sb.load_study(STUDY) if base is None else base
    data = copy.deepcopy(base.data)
    data["controller"] = dict(controller)
    return sb.parse_study(data, source=f"{base.source} [controller = {controller['kind']}]")


def _finite(x):
    return None if x is None or not math.isfinite(x) else float(x)


def main(out_dir=None, speeds=7, names=None):
    """Design the named controllers at 40 m/s and compare them over speed.

    Parameters
    ----------
    out_dir : path, optional
        Where to write ``ch5_narrow_designs_speed.png`` (b and the largest
        closed-loop growth rate against speed) and ``ch5_narrow_designs_bode.png``
        (controller magnitudes).
    speeds : int
        Speeds from 0 to 60 m/s for the robustness sweep (7: every 10 m/s; 0:
        no sweep, the design point alone).
    names : sequence of str, optional
        A subset of :data:`DESIGNS` (default: all).

    Returns
    -------
    dict
        ``open_loop_growth_rate`` [1/s] (largest real part of the open-loop
        poles at 40 m/s), ``speeds_m_s`` and, under ``designs[name]``:
        ``order``, ``stable``, ``stability_margin``, ``gamma`` (None for rate
        and LQG), ``gain_margin``, ``phase_margin_deg``, ``disk_margin``,
        ``disk_gain_margin``, ``disk_phase_margin_deg``, ``growth_rate``
        [1/s] at 40 m/s, ``h2_norm`` [m / (N s^-1/2)] from the disturbance to
        the sensor-point deflection at 40 m/s, and lists over the speeds
        ``stable_over_speed``, ``margin_over_speed``, ``growth_rate_over_speed``,
        with ``stable_everywhere``.
    """
    base = sb.load_study(STUDY)
    names = list(DESIGNS) if names is None else list(names)
    values = np.linspace(0.0, 60.0, speeds).tolist() if speeds else []
    P0 = plant(base.model())
    out = {"open_loop_growth_rate": float(np.max(P0.poles().real)), "speeds_m_s": values, "designs": {}}
    controllers = {}
    for name in names:
        study = study_with(DESIGNS[name], base)
        result = design(study)   # warns that x = 0.3 m = l / 3 is a node of modes 3 and 6 (the rig as it is)
        K = result.controller
        controllers[name] = K
        row = {"order": result.order, "stable": bool(result.stable),
               "stability_margin": float(result.stability_margin),
               "gamma": None if result.gamma is None else float(result.gamma),
               "growth_rate": float(np.max(result.closed_loop_poles.real))}
        margins = loop_margins(result.plant, K)
        ranges = margins.pop("stabilising_gain_range")
        margins.pop("stable")                  # the design's own verdict is row["stable"]
        margins.pop("margins_note", None)      # an unstable loop: the margins are None
        row.update({k: _finite(v) for k, v in margins.items()})
        row["stabilising_gain_range"] = None if ranges is None else [[_finite(lo), _finite(hi)] for lo, hi in ranges]
        sweep = analyse(study, K, "speed", values) if values else None
        point = analyse(study, K)
        row["h2_norm"] = _finite(point["h2_norm"][0][0])
        if sweep is not None:
            row["stable_over_speed"] = [bool(s) for s in sweep["stable"]]
            row["margin_over_speed"] = [float(b) for b in sweep["stability_margin"]]
            row["growth_rate_over_speed"] = [float(g) for g in sweep["spectral_abscissa"]]
            row["stable_everywhere"] = all(row["stable_over_speed"])
        out["designs"][name] = row
    if out_dir is not None and values:
        _figures(Path(out_dir), out, controllers)
    return out


def _figures(out_dir, out, controllers):
    import control as ct
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    speeds = out["speeds_m_s"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.5, 6.5), sharex=True)
    for name, row in out["designs"].items():
        ax1.plot(speeds, row["margin_over_speed"], "o-", label=name)
        ax2.plot(speeds, row["growth_rate_over_speed"], "o-", label=name)
    ax1.set_ylabel("b(P, K)")
    ax1.legend()
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_ylabel("largest closed-loop growth rate [1/s]")
    ax2.set_xlabel("speed [m/s]")
    ax1.set_title("Narrow rig: designs at 40 m/s, held fixed over speed")
    fig.tight_layout()
    fig.savefig(out_dir / "ch5_narrow_designs_speed.png", dpi=120)
    plt.close(fig)

    omega = np.geomspace(1.0, 1e5, 800)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for name, K in controllers.items():
        response = ct.frequency_response(K, omega)
        ax.loglog(omega, np.abs(response.magnitude).ravel(), label=name)
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("|K(j omega)| [A/V]")
    ax.set_title("Controller magnitudes (u = -K y)")
    ax.legend()
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "ch5_narrow_designs_bode.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import json
    import sys

    result = main(sys.argv[1] if len(sys.argv) > 1 else None)
    print(json.dumps(result, indent=2))
