"""The flagship report's envelope, certified-limit and start-up sections, and the summaries on top (issues 11, 13, 14).

A small campaign of two 8-term narrow rigs on fixed wheels (eta = 0, designed at 20 m/s): the first with the
classical and HINF1 designs and an envelope design (order 2) over speed 0-30 m/s x tension 250-350 N, a
certified speed grid, a speed limit (open-loop divergence, closed form) and a start-up ramp; the second
only its modes. Every number the sections show is checked by another route.
"""

import copy
import html
import json
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import sawblade as sb
from sawblade.errors import StudyError
from studyfile import to_toml as _toml

RIG = Path(__file__).resolve().parents[1] / "examples" / "narrow_rig_robustness.toml"
ENVELOPE = {"speed": (0.0, 30.0), "tension": (250.0, 350.0)}


def _data(terms=8):
    data = copy.deepcopy(sb.load_study(RIG).data)
    data["discretisation"]["terms"] = terms
    data["operation"].update(speed="20 m/s", eta=0.0)
    data["controller"] = [t for t in data["controller"] if t["name"] in ("classical", "HINF1")] + [
        {"name": "ENVELOPE", "kind": "envelope", "order": 2, "objective": "peak_gain",
         "envelope": {"speed": "0:30", "tension": "250 N:350 N"}, "start": "classical", "starts": 0,
         "iterations": 15}]
    data["analysis"] = {"modes": 4, "mode_shapes": 0}
    data["robustness"] = {"peak_gain": True, "certify": True, "nugap": False,
                          "grid": [{"title": "Speed on fixed wheels", "over": {"speed": "0:30:4"}}],
                          "limit": [{"title": "Largest stable speed", "over": "speed", "upper": "60 m/s",
                                     "tolerance": 1e-6, "samples": 7, "locus": 0}]}
    data["ramp"] = {"speed": "0:30:0.5", "controllers": ["classical"], "disturbance": "random",
                    "intensity": 1e-4, "modes": 4}
    return data


def _sections(page):
    """``{title: html}`` of a report's sections."""
    parts = re.split(r'<h2 id="s\d+">', page)[1:]
    return {html.unescape(p.split("</h2>", 1)[0]): p.split("</h2>", 1)[1] for p in parts}


def _tables(part):
    """The tables of a section as lists of rows of cell texts (header first)."""
    out = []
    for table in re.findall(r"<table>(.*?)</table>", part, re.S):
        rows = re.findall(r"<tr>(.*?)</tr>", table, re.S)
        out.append([[html.unescape(c) for c in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", r, re.S)] for r in rows])
    return out


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    from sawblade.studies import run_campaign
    from sawblade.study import load_campaign

    folder = tmp_path_factory.mktemp("campaign")
    (folder / "rig_a.toml").write_text(_toml(_data()))
    small = {k: v for k, v in _data().items() if k not in ("robustness", "ramp")}
    (folder / "rig_b.toml").write_text(_toml(small))
    (folder / "flag.toml").write_text('[campaign]\ntitle = "test"\nstudies = ["rig_a.toml", "rig_b.toml"]\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_campaign(load_campaign(folder / "flag.toml"), folder / "out", workers=1)
    page = Path(result["report"]).read_text()
    return folder / "out", _sections(page), list(_sections(page))


def test_summaries_on_top_then_each_study_in_order(campaign):
    _, _, titles = campaign
    assert titles[:3] == ["Contents", "rig_a: Summary", "rig_b: Summary"]
    assert titles.index("rig_a: Model and modes at the operating point") < titles.index(
        "rig_b: Model and modes at the operating point")
    assert titles[-1] == "Settings and software"


def test_summary_states_certified_ranges_and_limits(campaign):
    _, sections, _ = campaign
    (summary,) = _tables(sections["rig_a: Summary"])
    by = {row[0]: row for row in summary[1:]}
    assert set(by) >= {"open loop", "classical", "HINF1", "ENVELOPE"}
    assert "(certified over " in by["classical"][1] and "envelope speed 0 to 30 m/s" in by["ENVELOPE"][1]
    assert "largest stable speed" in by["open loop"][4]


def test_envelope_section_beats_the_named_designs_checked_by_dense_sampling(campaign):
    """The envelope design's worst peak gain over the 5 x 5 grid, below the named designs' worst (stable samples),
    and equal to the largest closed-loop gain found by dense frequency sampling at the worst point."""
    import control as ct

    from sawblade.lti.loops import lower_lft
    from sawblade.plant import generalized_plant

    out, sections, _ = campaign
    title = next(t for t in sections if t.startswith("rig_a: Envelope design ENVELOPE"))
    part = sections[title]
    assert "speed over its whole range on the lines tension = 250, 300, 350 N" in html.unescape(part)
    assert "not certified" in html.unescape(part) and (out / "rig_a" / "envelope_ENVELOPE_history.png").is_file()
    (table,) = _tables(part)
    rows = {r[0]: r for r in table[1:]}
    assert set(rows) == {"classical", "HINF1", "ENVELOPE"}
    env = rows["ENVELOPE"]
    assert env[3] == "25 of 25" and env[4].startswith("yes, on all 6 lines")
    for name in ("classical", "HINF1"):
        if rows[name][5] != "unstable everywhere":
            assert float(env[5]) < float(rows[name][5])
    # dense sampling at the worst point
    at = dict(item.split(" = ") for item in env[6].split(", "))
    saved = json.loads((out / "rig_a" / "K_ENVELOPE.json").read_text())
    K = ct.ss(*(np.array(saved[k], dtype=float).reshape(np.shape(saved[k])) for k in "ABCD"))
    study = sb.load_study(out.parent / "rig_a.toml")
    GP = generalized_plant(study.model(), disturbances=[d.at for d in study.disturbances],
                           **{k: float(v) for k, v in at.items()})
    loop = lower_lft(GP, K)
    nw, nz = GP.exogenous - GP.measurements, GP.performance - GP.controls
    T = loop[:nz, :nw]
    # a log grid, and around every closed-loop pole a grid finer than its half-power width 2 |Re lambda|
    poles = np.linalg.eigvals(T.A)
    around = [np.linspace(p.imag - 20 * abs(p.real), p.imag + 20 * abs(p.real), 401) for p in poles if p.imag > 0]
    omega = np.unique(np.concatenate([np.geomspace(1e-3, 1e5, 20001)] + around))
    sampled = float(np.max(np.abs(ct.frequency_response(T, omega[omega > 0]).frdata)))
    worst = float(env[5])
    assert worst * (1 - 1e-4) <= sampled <= worst * (1 + 1e-5), (sampled, worst)


def test_certified_limit_agrees_with_bisection_below_the_one_mode_bound(campaign):
    """Open loop on fixed wheels: the certificate's end and the bisection agree (to the bisection's 1e-6), below
    the one-mode Galerkin (Rayleigh) bound, an upper bound of the symmetric divergence problem K0 q = rho A c^2 K2 q:
    (rho A c^2 - R0) (pi/l)^2 l/2 = E I (pi/l)^4 l/2 - k_w sin^2(pi x_a/l), k_w = 4 k_m i0^2/g0^3 the magnets'
    negative stiffness (which lowers it 13 % below the bare band's 37.9 m/s)."""
    _, sections, _ = campaign
    limits = _tables(sections["rig_a: Largest stable speed"])[0]
    header, rows = limits[0], {r[0]: r for r in limits[1:]}
    assert header[1] == "largest stable speed"
    study = sb.load_study(RIG)
    b, a = study.blade, study.actuators[0]
    rho_a = b.material.density * b.width * b.thickness
    k = math.pi / b.span
    k_w = 4 * a.force_constant * a.bias_current**2 / a.gap**3
    one_mode = math.sqrt((study.operation.tension + b.bending_stiffness * k**2
                          - 2 * k_w * math.sin(k * a.at) ** 2 / (b.span * k**2)) / rho_a)
    opened = rows["open loop"]
    bisection = float(opened[1])
    column = next(k for k, h in enumerate(header) if h.startswith("certified stable for speed in [0, 60]"))
    low, high = (float(v) for v in opened[column].split(" to "))
    assert low == 0.0 and abs(high - bisection) <= 1e-5 * bisection
    assert 0.95 * one_mode < high < one_mode


def test_startup_section_peaks_against_the_saved_histories_and_the_gap(campaign):
    import xarray as xr

    out, sections, _ = campaign
    title = "rig_a: Start-up: 0 to 30 m/s in 0.5 s"
    part = sections[title]
    assert (out / "rig_a" / "startup.png").is_file()
    table, stability = _tables(part)
    rows = [r for r in table[1:] if r[1].startswith("deflection")]
    assert [r[0] for r in rows] == ["open loop", "classical"]
    for row, stem in zip(rows, ("open_loop", "classical")):
        ds = xr.open_dataset(out / "rig_a" / f"startup_{stem}.nc", engine="h5netcdf")
        w = ds["deflection"].isel(point=0).values
        t = ds["time"].values
        assert ds.attrs["steps"] < 20001  # every step recorded: the recorded peak is the peak
        assert float(row[3]) == pytest.approx(float(np.max(np.abs(w))), rel=1e-5)
        rms = math.sqrt(np.trapezoid(w**2, t) / t[-1])
        assert float(row[4]) == pytest.approx(rms, rel=0.05)
        assert row[5] == "gap g0 of actuator[0]" and float(row[7]) == pytest.approx(float(row[3]) / 3e-3, rel=1e-5)
    command = next(r for r in table[1:] if r[0] == "classical" and r[1].startswith("command"))
    assert command[2] == "A" and command[5].startswith("bias current i0")
    assert [r[2] for r in stability[1:]] == ["yes", "yes"]


def test_startup_figure_has_three_panels():
    from sawblade.closedloop.ramp import simulate_ramp
    from sawblade.plots import pyplot, ramp_response

    study = sb.parse_study(_data(6), "rig.toml")
    result = simulate_ramp(study.model(), "speed=0:10:0.05", None, study.disturbances, modes=3)
    fig = ramp_response([result.dataset()], labels=["open loop"], command=False)
    assert len(fig.axes) == 3
    pyplot().close(fig)


@pytest.mark.parametrize("bad, message", [
    ({"speed": "0:40"}, r"ramp.speed = '0:40': expected \"START:STOP:SECONDS\""),
    ({"speed": "0:40:0"}, r"SECONDS = 0: allowed range is \(0, 10000\] s"),
    # far beyond any start-up: before, refused by the time step only when the ramp's section was reached
    ({"speed": "0:40:1e300"}, r"SECONDS = 1e\+300: allowed range is \(0, 10000\] s"),
    ({"hold": 1e300}, r"ramp.hold = 1e\+300: allowed range is \[0, 10000\] s"),
    ({"amplitude": 1e300}, r"ramp.amplitude = 1e\+300: allowed range is \(0, 1e\+12\] N"),
    ({"intensity": 1e300}, r"ramp.intensity = 1e\+300: allowed range is \(0, 1e\+24\] N\^2 s"),
    ({"speed": "-5:40:10"}, r"speeds must lie in \[0, inf\) m/s"),
    ({"speed": "0:40:10 N"}, "ramp.speed SECONDS"),
    ({"controllers": ["LQG9"]}, "'LQG9' is not a \\[\\[controller\\]\\] name"),
    ({"disturbance": "step"}, "ramp.disturbance = 'step': allowed values"),
    ({"intensity": 0.0}, r"ramp.intensity = 0.0: allowed range is \(0, 1e\+24\] N\^2 s"),
    ({"hold": -1.0}, r"ramp.hold = -1.0: allowed range is \[0, 10000\] s"),
    ({"modes": 0}, r"ramp.modes = 0"),
    ({"contollers": []}, "unknown key 'ramp.contollers'.*did you mean 'controllers'"),
])
def test_ramp_table_bad_input_is_one_line_naming_key_value_range(bad, message):
    data = _data()
    data["ramp"] = dict(data["ramp"], **bad)
    with pytest.raises(StudyError, match=message) as error:
        sb.parse_study(data, "rig.toml")
    assert "\n" not in str(error.value)


def test_startup_figure_shades_the_frozen_modes_above_the_converged_band(tmp_path, monkeypatch):
    """The start-up figure's frozen-mode frequencies were drawn unshaded above the model's converged band (the
    section was not given the band); now shaded and said in the caption, as every other frequency axis is."""
    import types

    from sawblade import plots
    from sawblade.report import Report
    from sawblade.studies.startup import startup_section

    drawn = []
    monkeypatch.setattr(plots, "save", lambda fig, path: drawn.append(fig))
    data = _data(6)
    data["ramp"].update(controllers=[], speed="0:10:0.05", modes=3)
    study = sb.parse_study(data, "rig.toml")
    report = Report("rig")
    band = types.SimpleNamespace(frequency_hz=30.0)   # below the highest frozen mode drawn
    startup_section(report, study, {}, tmp_path, [], band=band)
    frequencies = drawn[0].axes[-1]
    assert [p for p in frequencies.patches if p.get_gid() == plots.BEYOND_BAND]
    assert "grey: above the converged band at the operating point (30 Hz)" in report.write(tmp_path / "r.html").read_text()


def test_the_model_line_says_the_tension_is_r0_and_gives_the_running_tension(campaign):
    """The study's tension is the static strain force R0 (MODEL.md section 1); on a counterweight (eta = 1) the
    band runs at R0 + eta rho A c^2, 639 N for the rig's 300 N at 40 m/s. Before, "tension 300 N" alone."""
    from sawblade.studies.run import _running_tension

    _, sections, _ = campaign
    text = html.unescape(sections["rig_a: Model and modes at the operating point"])
    assert "tension (the static strain force R0) 300 N" in text and "running tension" not in text   # eta = 0
    rig = sb.load_study(RIG)
    rho_a = 7850.0 * 0.03 * 0.9e-3
    expected = 300.0 + rho_a * 40.0 ** 2
    assert _running_tension(rig.blade, rig.operation) == f" (running tension R0 + eta rho A c^2 = {expected:.6g} N)"
