"""The wide blade's envelope study (examples/wide_blade_envelope.toml; issue 14 item 1) on a small plate.

The study's blade at 6 x 3 terms, with its named designs, its envelope design over speed x cutting load (few
iterations, the demand bound kept) and a cutting-load design beside them, through ``run_study``: the envelope
section is written for the envelope design only, with every fixed controller a row, its axes in the study's
words and units, and its numbers checked by other routes (the worst command peak gain by dense frequency
sampling of the closed loop built from the generalised plant with the commands as outputs; the demand bound
held at the design points by the certified norm).
"""

import copy
import html
import math
import re
import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest

import sawblade as sb
from studyfile import to_toml

STUDY = Path(__file__).resolve().parents[1] / "examples" / "wide_blade_envelope.toml"
CUT = {"name": "CUT", "kind": "envelope", "objective": "cutting_load", "structure": "rate", "start": "rate",
       "envelope": {"load.0.value": "0:60000"}, "starts": 0, "grid": 3, "iterations": 2}


def _data():
    data = copy.deepcopy(sb.load_study(STUDY).data)
    data["discretisation"]["terms"] = [6, 3]
    for table in data["controller"]:
        if table["name"] == "ENVELOPE":
            table.update(starts=0, iterations=4, grid=2)
    data["controller"].append(dict(CUT))
    return data


def _sections(page):
    parts = re.split(r'<h2 id="s\d+">', page)[1:]
    return {html.unescape(p.split("</h2>", 1)[0]): p.split("</h2>", 1)[1] for p in parts}


def _table(part):
    (table,) = re.findall(r"<table>(.*?)</table>", part, re.S)
    rows = re.findall(r"<tr>(.*?)</tr>", table, re.S)
    return [[html.unescape(c) for c in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", r, re.S)] for r in rows]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from sawblade.studies import run_study

    folder = tmp_path_factory.mktemp("wide_envelope")
    path = folder / "wide.toml"
    path.write_text(to_toml(_data()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_study(sb.load_study(path), folder / "out", progress=False)
    return path, folder / "out", _sections(Path(result["report"]).read_text())


def test_one_section_for_the_envelope_design_with_every_fixed_controller(report):
    _, out, sections = report
    titles = [t for t in sections if t.startswith("Envelope design")]
    assert titles == ["Envelope design ENVELOPE: one controller for speed 0 to 45 m/s x cutting load (load[0]) "
                      "0 to 11000 N/m"]
    part = html.unescape(sections[titles[0]])
    assert "ENVELOPE is a fixed state-space controller of order 4 (u = -K y)" in part
    assert "on the lines cutting load (load[0]) = 0, 11000 N/m" in part and "demand = 1 A/N" in part
    table = _table(sections[titles[0]])
    assert table[0][-1] == "worst command peak gain [A/N] (stable samples)"
    rows = {r[0]: r for r in table[1:]}
    assert set(rows) == {"HINF", "rate", "ENVELOPE", "CUT"}
    assert rows["CUT"][1] == "envelope (cutting_load)" and rows["ENVELOPE"][1] == "envelope (peak_gain)"
    assert (out / "envelope_ENVELOPE_history.png").is_file()


def test_worst_command_peak_by_dense_sampling_and_the_bound_at_the_design_points(report):
    """The table's worst command peak of ENVELOPE against a dense frequency scan of ``w -> u`` on every point of
    the comparison grid, from the generalised plant with the commands as outputs (``control_weight = 1``); over
    the design points the certified command peak is within ``demand``."""
    import json

    from sawblade.lti.loops import lower_lft
    from sawblade.plant import generalized_plant

    path, out, sections = report
    title = next(t for t in sections if t.startswith("Envelope design"))
    table = _table(sections[title])
    header, rows = table[0], {r[0]: r for r in table[1:]}
    env = rows["ENVELOPE"]
    assert env[3] == "25 of 25"
    where = header.index("where")
    worst_peak, worst_demand = float(env[where - 1]), float(env[-1])
    assert math.isfinite(worst_peak) and worst_demand > 0
    # the worst command peak is on the comparison grid: scan every grid point, keep the largest
    saved = json.loads((out / "K_ENVELOPE.json").read_text())
    K = ct.ss(*(np.array(saved[k], dtype=float).reshape(np.shape(saved[k])) for k in "ABCD"))
    study = sb.load_study(path)
    model = study.model()
    from sawblade.closedloop.envelope import envelope_points

    sampled = 0.0
    for point in envelope_points({"speed": (0.0, 45.0), "load.0.value": (0.0, 11000.0)}, 5):
        GP = generalized_plant(model, disturbances=[d.at for d in study.disturbances], control_weight=1.0, **point)
        loop = lower_lft(GP, K)
        nw = GP.exogenous - GP.measurements
        nz = GP.performance - GP.controls
        T = loop[nz:nz + GP.controls, :nw]                   # disturbance force -> command u
        poles = np.linalg.eigvals(T.A)
        around = [np.linspace(p.imag - 20 * abs(p.real), p.imag + 20 * abs(p.real), 201) for p in poles
                  if 0 < p.imag < 1e5]
        omega = np.unique(np.concatenate([np.geomspace(1e-2, 1e6, 4001)] + around))
        sampled = max(sampled, float(np.max(np.abs(ct.frequency_response(T, omega).frdata))))
    # sampling finds at most the peak, and within the grid's resolution of it
    assert worst_demand * (1 - 1e-3) <= sampled <= worst_demand * (1 + 1e-6), (sampled, worst_demand)
    assert json.loads((out / "K_ENVELOPE.json").read_text())["settings"]["demand"] == 1.0
    reached = float(re.search(r"ENVELOPE reaches ([0-9.e+-]+) A/N there", html.unescape(sections[title])).group(1))
    assert reached <= 1.0 * (1 + 1e-9)
