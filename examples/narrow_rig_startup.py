"""Start-up of the narrow rig: from rest to 40 m/s in 10 s, open loop and with rate feedback.

Physics. The narrow rig of ``examples/narrow_rig_control.toml`` (0.9 m span,
30 mm x 0.9 mm, 300 N on a counterweight, eta = 1, so the tension rises with
rho A c^2) is run up from rest to its cutting speed of 40 m/s at a constant
acceleration of 4 m/s^2 (MODEL.md section 7): the frozen frequencies fall as
the speed rises (the first from 18.62 Hz at rest to 13.05 Hz at 40 m/s), and the
acceleration adds the term rho A c' G q to the equations of motion. A white
force of intensity 1e-4 N^2 s at mid-span stands for the wheel and cutting
excitation (the response is linear in it). The loop is simulated open (u = 0)
and closed by the thesis's classical design, collocated rate feedback with a
second-order roll-off, K(s) = g s w_r^2 / (s^2 + 2 zeta w_r s + w_r^2) with
g = 2e-4 A/(V/s), w_r = 5000 rad/s, zeta = 0.7 (``examples/thesis_ch5_narrow_designs.py``),
held fixed over the ramp. The blade keeps its 16 lowest stationary modes (to
about 0.9 kHz at rest), the magnet's current driver and the probe's filter are
kept whole, and the time step (about 0.1 ms) follows the highest frequency kept.

Run ``python examples/narrow_rig_startup.py [OUT_DIR]``: it writes
``narrow_rig_startup.png`` (deflection at the sensor, command, speed and the
frozen loop's frequencies against time) and prints the RMS deflections.
"""

from __future__ import annotations

import sys
from pathlib import Path

import sawblade as sb
from sawblade.plant import plant
from sawblade.closedloop.ramp import SpeedRamp, simulate_ramp

STUDY = Path(__file__).resolve().parent / "narrow_rig_control.toml"

#: The classical design of the chapter-5 comparison.
GAIN, ROLLOFF, DAMPING = 2e-4, 5000.0, 0.7


def main(out_dir=None, duration=10.0, stop=40.0, modes=16, intensity=1e-4, seed=0):
    """Simulate the start-up open loop and with rate feedback.

    Parameters
    ----------
    out_dir : path, optional
        Where to write ``narrow_rig_startup.png`` and ``narrow_rig_startup_{open,rate}.nc``.
    duration : float
        Length of the ramp [s].
    stop : float
        Final speed [m/s].
    modes : int
        Stationary modes of the blade kept.
    intensity : float
        Intensity of the white force at mid-span [N^2 s].
    seed : int
        Seed of the random force (the same for both loops).

    Returns
    -------
    dict
        ``open`` and ``rate`` (the :class:`~sawblade.closedloop.ramp.RampResponse`
        of each loop), ``controller`` and, with ``out_dir``, ``figure``.
    """
    study = sb.load_study(STUDY)
    model = study.model()
    K = sb.rate_feedback(plant(model), GAIN, rolloff=ROLLOFF, damping_ratio=DAMPING)
    ramp = SpeedRamp(0.0, stop, duration)
    force = [sb.Disturbance(at=0.45, kind="random")]
    runs = {name: simulate_ramp(model, ramp, controller, force, modes=modes, intensity=intensity, seed=seed)
            for name, controller in (("open", None), ("rate", K))}
    out = {**runs, "controller": K}
    if out_dir is not None:
        from sawblade.plots import ramp_response, save

        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        sets = [runs[name].dataset() for name in ("open", "rate")]
        for name, ds in zip(("open", "rate"), sets):
            ds.to_netcdf(folder / f"narrow_rig_startup_{name}.nc", engine="h5netcdf")
        figure = folder / "narrow_rig_startup.png"
        save(ramp_response(sets, labels=["open loop", "rate feedback"], modes=4,
                           title=f"narrow rig start-up, speed {ramp.describe()}"), figure)
        out["figure"] = figure
    return out


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    result = main(sys.argv[1] if len(sys.argv) > 1 else ".")
    for name in ("open", "rate"):
        r = result[name]
        print(f"{name:>5}: RMS deflection at the sensor {r.rms_deflection[0]:.3g} m, peak {r.peak_deflection[0]:.3g} m, "
              f"peak command {r.peak_command[0]:.3g} A, stable {r.stable} ({r.steps} steps)")
    print(f"figure: {result['figure']}")
