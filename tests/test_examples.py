"""The examples in examples/: each thesis chapter-2 study runs and gets its physics right.

Every ``examples/thesis_*.py`` is imported from its file and its ``main()``
run once (with few points; the key numbers do not depend on them), and each
study file in ``examples/`` goes through ``sawblade run`` at a capped size
(``_small``: the run's sections are what is tested here).
"""

import copy
import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from sawblade import SawbladeWarning, cli



from example_runner import EXAMPLES, load_example, run  # noqa: E402,F401


def test_every_example_is_tested():
    tested = {"thesis_fig2_4_string_speed", "thesis_fig2_5_spurious_flutter", "thesis_fig2_6_distributed_damping",
              "thesis_fig2_8_lateral_follower_beam", "thesis_fig2_10_follower_tensioned_beam",
              "thesis_fig2_11_point_spring_damper_string", "thesis_fig2_12_point_follower_string"}
    assert {p.stem for p in EXAMPLES.glob("thesis_fig2*.py")} == tested   # chapter 3: test_examples_plate.py


def test_fig2_4_string_frequencies_against_speed():
    r = run("thesis_fig2_4_string_speed", points=11)
    err = r["max_relative_error"]
    assert err["polynomial-40"] < 1e-10                     # the default model is exact
    assert r["max_relative_error_moving"]["sine-4"] > 1e-6  # few sines are not, once the band moves
    assert err["sine-8"] < err["sine-4"] and err["polynomial-8"] < err["polynomial-4"]
    assert r["max_relative_error_per_mode"]["sine-4"][0] < 1e-2  # the lowest mode is good already
    for name, c in r["critical_speed_m_s"].items():          # all diverge together at a
        assert c == pytest.approx(r["wave_speed_m_s"], rel=1e-9), name


def test_fig2_5_spurious_flutter_moves_to_the_critical_speed():
    r = run("thesis_fig2_5_spurious_flutter", points=31)
    for basis, by_terms in r["flutter_onset_over_a"].items():
        assert all(r["stable_below_a"][basis].values()), basis   # nothing grows below a
        terms = sorted(by_terms)
        onsets = [by_terms[t] for t in terms]
        assert all(v is not None and v > 1.0 for v in onsets), basis
        assert all(hi < lo for lo, hi in zip(onsets, onsets[1:])), (basis, onsets)
        assert onsets[0] > 1.05 and onsets[-1] < 1.02, (basis, onsets)


def test_fig2_6_distributed_damping_against_the_closed_form():
    r = run("thesis_fig2_6_distributed_damping", points=6)
    err = r["max_relative_error"]
    for speed in ("0 m/s", "20 m/s"):
        assert err[speed]["polynomial-40"] < 1e-10
        assert r["max_damping_ratio_error"][speed]["polynomial-40"] < 1e-10
    assert err["0 m/s"]["sine-10"] < 1e-12          # damping proportional to mass: sines exact at rest
    for name in ("sine-10", "polynomial-10"):       # moving: 10 terms make visible, modest errors
        assert 1e-5 < err["20 m/s"][name] < 2e-2
    zeta = r["damping_ratio_mode1_at_max"]          # the damping ratio does not depend on speed
    assert zeta["0 m/s"] == pytest.approx(zeta["20 m/s"], rel=1e-10)
    assert zeta["20 m/s"] == pytest.approx(r["exact_damping_ratio_mode1_at_max"], rel=1e-10)


def test_fig2_8_lateral_follower_flutter_of_the_untensioned_beam():
    r = run("thesis_fig2_8_lateral_follower_beam")
    onset = r["flutter_onset"]
    assert 0.0 < onset < 2000.0
    assert r["onset_convergence"] < 1e-6
    for kf in r["flutter_onset_N_m"]["polynomial"].values():
        assert kf == pytest.approx(onset, rel=1e-6)
    assert r["flutter_onset_N_m"]["sine"][40] == pytest.approx(onset, rel=1e-6)
    # an independent finite-difference model puts k_f l^3 / EI between 343.3 and 343.5
    assert 343.3 < r["flutter_onset_dimensionless"] < 343.5
    assert r["mode1_stiffening"] > 2.0 and r["mode2_softening"] < 1.0
    macs = [r["mac_modes_1_2"][f] for f in sorted(r["mac_modes_1_2"])]
    assert macs[0] < 1e-8 and macs[-1] > 0.99                   # orthogonal at rest, coalescing at onset
    assert all(b > a for a, b in zip(macs, macs[1:]))


def test_fig2_10_follower_components_on_the_tensioned_beam():
    r = run("thesis_fig2_10_follower_tensioned_beam", points=11)
    lateral, inline, both = r["lateral"], r["inline"], r["both"]
    assert lateral["kind"] == "flutter"
    assert inline["kind"] == "divergence" and both["kind"] == "divergence"
    assert inline["onset_N_m"] < both["onset_N_m"] < lateral["onset_N_m"]
    for case in (lateral, inline, both):
        assert case["onset_convergence"] < 1e-6
        assert case["basis_difference"] < 1e-2
    assert lateral["f1_ratio_half_onset"] > 1.0                  # the lateral part stiffens mode 1
    assert inline["f1_ratio_half_onset"] < 1.0 and inline["f2_ratio_half_onset"] < 1.0  # destiffening
    # xi = 1: the upstream tension R0 - k_f l is already compressive when the beam buckles
    assert inline["upstream_tension_at_onset_N"] < 0.0
    assert inline["upstream_tension_at_onset_N"] == pytest.approx(150.0 - 0.8 * inline["onset_N_m"])


def test_fig2_11_point_loads_need_the_breakpoint():
    r = run("thesis_fig2_11_point_spring_damper_string", points=6)
    spring, damper = r["spring"], r["damper"]
    assert spring["reference_convergence"] < 1e-10 and damper["reference_convergence"] < 1e-10
    diff = spring["difference_at_max"]
    assert diff["sine-40"] > 1e-3                        # the kink: 40 sines still visibly off
    assert 3.0 < diff["sine-10"] / diff["sine-40"] < 5.5  # error ~ 1/N
    assert spring["two_span_difference"] < 2e-3          # a stiff spring splits the span in two
    assert damper["difference_at_max"]["sine-40"] < damper["difference_at_max"]["sine-10"]
    assert damper["max_damping_ratio_mode1"] == pytest.approx(1.0)  # mode 1 becomes overdamped


def test_fig2_12_point_follower_halves_the_critical_speed():
    r = run("thesis_fig2_12_point_follower_string", points=11)
    a = r["wave_speed_m_s"]
    assert r["critical_speed_bare_m_s"] == pytest.approx(a, rel=1e-9)
    assert r["critical_speed_ratio"] < 0.7
    assert r["critical_speed_ratio"] == pytest.approx(0.5, rel=1e-8)
    assert r["critical_speed_follower_m_s"] == pytest.approx(r["analytic_critical_speed_follower_m_s"], rel=1e-8)
    assert r["critical_speed_follower_sine_m_s"] == pytest.approx(r["analytic_critical_speed_follower_m_s"], rel=1e-8)
    assert r["max_growth_rate_below_critical"] < 1e-9 and r["max_growth_rate_moving"] < 0.0
    assert r["unstable_above_critical"]
    assert r["stationary_frequency_ratio"][2] == pytest.approx(2.0 / 3.0, rel=1e-9)
    assert all(ratio < 0.75 for ratio in r["stationary_frequency_ratio"])


@pytest.mark.parametrize("name, figures", [
    ("thesis_fig2_4_string_speed", ["fig2_4_string_speed.png"]),
    ("thesis_fig2_12_point_follower_string", ["fig2_12_point_follower_string.png"]),
])
def test_examples_write_their_figures(tmp_path, name, figures):
    load_example(name).main(tmp_path, points=6)
    for figure in figures:
        path = tmp_path / figure
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _thinned(study):
    """The study with each [robustness] grid and synthesis list cut to its ends (and the design point), and its
    limits searched coarsely (the full ones are tested in tests/test_limits.py and tests/test_robustness.py);
    its envelope designs (also those of a [placement] table) made with few iterations on a coarse grid, and its
    start-up shortened (tests/test_flagship_sections.py, tests/test_placement.py, tests/test_placement_plate.py)."""
    # an envelope design with few iterations and a start-up of 0.2 s on 4 modes (tests/test_flagship_sections.py)
    controllers = tuple(dict(c, starts=0, iterations=3, grid=2) if c.get("kind") == "envelope" else c
                        for c in study.controllers)
    ramp = study.ramp and dataclasses.replace(study.ramp, duration=0.2, modes=4)
    study = dataclasses.replace(study, controllers=controllers, ramp=ramp)
    spec = study.robustness
    if spec is None:
        return study

    def ends(name, values):
        keep = {float(values[0]), float(values[-1])}
        design = {"speed": study.operation.speed, "tension": study.operation.tension, "eta": study.operation.eta}
        if name in design and design[name] in values:
            keep.add(float(design[name]))
        return np.array(sorted(keep))

    grids = tuple(dataclasses.replace(g, values=tuple(ends(n, v) for n, v in zip(g.names, g.values)))
                  for g in spec.grids)
    synthesis = tuple(dataclasses.replace(s, values=tuple(ends(s.over, np.array(s.values))[:2])) for s in spec.synthesis)
    limits = tuple(dataclasses.replace(m, locus=min(m.locus, 5), samples=min(m.samples, 8), tolerance=1e-2)
                   for m in spec.limits)
    return dataclasses.replace(study, robustness=dataclasses.replace(spec, grids=grids, synthesis=synthesis,
                                                                      limits=limits))


# The study files run at most this size: their tests here are about the pipeline (every section runs and
# writes its files); the converged numbers of the large ones are tested at their own sizes
# (tests/test_limits.py, tests/test_error_estimate.py).
MAX_TERMS, MAX_PLATE_TERMS = 10, (20, 4)
MAX_SWEEP_POINTS = 9


def _small(study):
    """``study`` with its terms, sweep points and placement candidates capped (MAX_TERMS or MAX_PLATE_TERMS,
    MAX_SWEEP_POINTS, two)."""
    from sawblade.study import parse_study

    data = copy.deepcopy(study.data)
    terms = study.discretisation.terms
    data.setdefault("discretisation", {})["terms"] = (
        [min(t, c) for t, c in zip(terms, MAX_PLATE_TERMS)] if study.is_plate else min(terms, MAX_TERMS))
    for sweep in data.get("analysis", {}).get("sweep", []):
        sweep["count"] = min(sweep["count"], MAX_SWEEP_POINTS)
    if "placement" in data:   # two candidates besides the study's own position: every step of the section runs
        data["placement"]["candidates"] = data["placement"]["candidates"][:2]
    return parse_study(data, study.source)


@pytest.mark.slow
@pytest.mark.parametrize("study", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_study_files_run(tmp_path, monkeypatch, study):
    """Every study file runs, small (``_small``; its robustness grids thinned to their ends, ``_thinned``; a
    speed-scheduled controller compared at 7 frozen speeds and along ramps of 0.2 s, as the section's own test in
    tests/test_scheduled.py does; an envelope's controllers compared on 3 values per axis, the section's full
    grid being tested in tests/test_wide_envelope.py); every campaign lists runnable studies. narrow_rig.toml,
    which has neither robustness nor placement, is run through the command line at full size instead
    (``test_study_file_through_the_command_line``, the same checks)."""
    from sawblade.studies import envelope as envelope_section
    from sawblade.studies import run_study
    from sawblade.studies import scheduled as scheduled_section

    monkeypatch.setattr(scheduled_section, "FROZEN_SPEEDS", 7)
    monkeypatch.setattr(scheduled_section, "RAMP_SECONDS", 0.2)
    monkeypatch.setattr(envelope_section, "COMPARISON_GRID", 3)
    from sawblade.study import is_campaign, load_campaign, load_study

    path = EXAMPLES / study
    if is_campaign(path):
        campaign = load_campaign(path)
        assert all(Path(s.source).resolve().parent == EXAMPLES for s in campaign.studies)
        return
    loaded = load_study(path)
    if study == "narrow_rig.toml":   # run at full size, with these checks, by test_study_file_through_the_command_line
        assert loaded.robustness is None and "placement" not in loaded.data and loaded.analysis.sweeps
        return
    small = _small(loaded)
    assert small.controllers == loaded.controllers and small.loads == loaded.loads   # the same study, smaller
    out = tmp_path / "report"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SawbladeWarning)
        run_study(_thinned(small), out, progress=False)
    assert (out / "report.html").is_file()
    if loaded.analysis.sweeps:
        assert any(out.glob("sweep_*.png"))
    if loaded.robustness is not None and (loaded.robustness.grids or loaded.robustness.synthesis):
        assert any(out.glob("robustness_*.nc")) or any(out.glob("synthesis_*.nc"))
    if loaded.robustness is not None and any(c["kind"] == "scheduled" for c in loaded.controllers):
        assert "Speed-scheduled controller" in (out / "report.html").read_text()
    if "placement" in loaded.data:
        assert "Placement of the collocated pair" in (out / "report.html").read_text()
        assert (out / "placement.json").is_file() and (out / "placement.png").is_file()


def test_study_file_through_the_command_line(tmp_path):
    """``sawblade run`` on examples/narrow_rig.toml at full size: the report and its sweeps (the run of that study
    file in ``test_study_files_run``)."""
    out = tmp_path / "report"
    assert cli.main(["run", str(EXAMPLES / "narrow_rig.toml"), "--out", str(out)]) == 0
    assert (out / "report.html").is_file() and any(out.glob("sweep_*.png"))


def test_every_script_limits_blas_threads_as_the_command_does():
    """Run as a script, an example holds BLAS to SAWBLADE_BLAS_THREADS first thing (on a busy machine its
    eigenproblems ran up to 15 times slower with OpenBLAS's default threads)."""
    import ast

    scripts = [p for p in EXAMPLES.glob("*.py") if "__main__" in p.read_text()]
    assert len(scripts) >= 19
    for path in scripts:
        tree = ast.parse(path.read_text())
        block = next(node for node in tree.body if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test))
        calls = [ast.unparse(n.value) for n in block.body if isinstance(n, ast.Expr) and isinstance(n.value, ast.Call)]
        assert calls and calls[0].endswith("limit_blas_threads()"), path.name


def test_limit_blas_threads_holds_numpy_and_scipy(monkeypatch):
    """The limit covers numpy's and scipy's own OpenBLAS, and a context manager puts them back."""
    from threadpoolctl import threadpool_info

    import sawblade as sb

    def counts():
        return sorted({p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"})

    monkeypatch.setenv("SAWBLADE_BLAS_THREADS", "1")
    before = counts()
    with sb.limit_blas_threads():
        assert counts() == [1]
    assert counts() == before
    monkeypatch.setenv("SAWBLADE_BLAS_THREADS", "two")
    with pytest.raises(sb.StudyError, match="SAWBLADE_BLAS_THREADS = 'two': expected an integer"):
        sb.limit_blas_threads()
