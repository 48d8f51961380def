"""The shortcuts of the flagship's speed work (issue 12) give what the direct routes give."""

import numpy as np
import pytest

from sawblade.lti.frequency import SchurResponse


@pytest.mark.parametrize("n", [1, 63, 64, 65, 150])
def test_blocked_schur_response_matches_dense_solves(n):
    # block edges (64 rows) fall inside, on and off the state count; a frequency on no pole
    rng = np.random.default_rng(n)
    A = rng.standard_normal((n, n)) / np.sqrt(n) - 2.0 * np.eye(n)
    B, C, D = rng.standard_normal((n, 3)), rng.standard_normal((2, n)), rng.standard_normal((2, 3))
    w = np.concatenate([np.geomspace(1e-2, 1e2, 600), [np.inf]])  # two chunks of 512 frequencies
    H = SchurResponse(A, B, C, D).response(w)
    direct = np.array([C @ np.linalg.solve(1j * x * np.eye(n) - A, B) + D for x in w[:-1]])
    # backward-stable solves of a well-conditioned (sI - A): agreement to a few hundred eps of |G|
    scale = np.abs(direct).max()
    assert np.max(np.abs(H[:-1] - direct)) <= 500 * np.finfo(float).eps * scale
    assert np.array_equal(H[-1], D)


# ----------------------------------------------------------------------------------------------
# The limits of several loops at once: the same numbers as one loop after another

def example_loop(name, terms):
    """An example's model at fewer terms and its rate feedback design."""
    import tomllib
    import warnings

    import sawblade as sb
    from example_runner import EXAMPLES
    from sawblade.studies import design

    path = EXAMPLES / name
    data = tomllib.loads(path.read_text())
    data["discretisation"]["terms"] = list(terms)
    study = sb.parse_study(data, str(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K = design(study, name="rate").controller
    return study.model(), K


@pytest.fixture(scope="module")
def small_loop():
    """The single-span cutting blade at 8 x 4 terms with its rate feedback (a 70-state loop)."""
    return example_loop("wide_blade_cutting_control.toml", (8, 4))


def test_loop_limits_in_threads_equal_the_loops_one_by_one(small_loop, capsys):
    from sawblade.closedloop import limits

    model, K = small_loop
    key = "load.0.value"
    loops = {"open loop": None, "rate": K}
    values = np.linspace(0.0, 60e3, 5)
    together = limits.loop_limits(model, key, loops, 60e3, tolerance=1e-4, values=values, workers=2,
                                  progress="study: limit")
    bars = capsys.readouterr().err
    for name, K_ in loops.items():
        lim, locus, curves = together[name]
        alone = limits.stability_limit(model, key, K_, upper=60e3, tolerance=1e-4)
        assert lim == alone                                                 # every field, bit for bit
        assert lim.status == "crossing"                                     # a limit inside the range
        locus_alone = limits.root_locus(model, key, values, K_)
        # each locus reuses its H2 curves' decomposition (the closed loops' from the plant's modal form through
        # closed_loop_spectrum): equal to rounding, not bit for bit
        assert locus.attrs == locus_alone.attrs and set(locus.data_vars) == set(locus_alone.data_vars)
        for var in set(locus.data_vars) - {"rounding_band"}:   # (each solver's own; the codes it gives agree)
            a, b = locus[var].values, locus_alone[var].values
            assert np.allclose(a, b, rtol=1e-10, atol=1e-10 * np.nanmax(np.abs(b))), var
        assert curves.identical(limits.h2_curves(model, key, values, K_))
        # each loop's bars name the stage and the loop; one bar counts the H2 norms of all loops, value by value
        for what in ("stability limit", "root locus"):
            assert f"study: limit: {name}: {what}" in bars
    assert "study: limit: H2 norms (open loop, rate)" in bars


# ----------------------------------------------------------------------------------------------
# A design asked for by several sections is made once

def test_a_design_asked_for_twice_is_made_once_and_warns_each_time(small_loop):
    import tomllib
    import warnings

    import sawblade as sb
    from example_runner import EXAMPLES
    from sawblade.studies import design

    path = EXAMPLES / "wide_blade_cutting_control.toml"
    data = tomllib.loads(path.read_text())
    data["discretisation"]["terms"] = [8, 4]
    data["actuator"][0]["at"] = [0.0, 0.02]  # on the support: on a node of every mode, a warning
    study = sb.parse_study(data, str(path))
    said = []
    for _ in range(2):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            said.append((design(study, name="rate"), [str(w.message) for w in caught]))
    (first, w1), (second, w2) = said
    assert second is first
    assert w1 and w2 == w1 and any("node" in text for text in w1)
    # an edited controller table, or an edited blade, is designed anew
    data["controller"][1]["gain"] = 0.02
    edited = design(sb.parse_study(data, str(path)), name="rate")
    assert edited is not first and edited.settings["gain"] == 0.02 and first.settings["gain"] == 0.01
    data["operation"]["tension"] = "30 kN"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert design(sb.parse_study(data, str(path)), name="rate") is not edited


# ----------------------------------------------------------------------------------------------
# The first line of a campaign run comes before the analyses are imported

def test_reading_a_campaign_imports_no_control_toolbox_and_plans_its_line():
    import subprocess
    import sys
    from pathlib import Path

    from example_runner import EXAMPLES

    code = ("import sys; from sawblade.study import load_campaign; "
            "from sawblade.study.campaign import campaign_plan, campaign_workers; "
            f"c = load_campaign({str(EXAMPLES / 'flagship.toml')!r}); "
            "print(campaign_plan(c.source, len(c.studies), 2)); print(campaign_plan(c.source, len(c.studies), 1)); print(campaign_workers(3, 'tcp://x')); "
            "print(sorted(m for m in ('control', 'sawblade.control', 'matplotlib', 'scipy.signal') "
            "if m in sys.modules))")
    root = Path(__file__).resolve().parent.parent
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(root), "PATH": ""}).stdout.splitlines()
    assert out == ["flagship.toml: 3 studies, 2 at a time (one process each, the largest first)", "None", "1", "[]"]


def test_closed_loop_analysis_bar_names_its_steps_and_changes_nothing(small_loop, capsys):
    from sawblade.closedloop.responses import closed_loop_analysis

    model, K = small_loop
    quiet = closed_loop_analysis(model, K)
    capsys.readouterr()
    shown = closed_loop_analysis(model, K, progress="study: control: rate")
    err = capsys.readouterr().err
    assert "study: control: rate" in err and "/8" in err
    for key in ("omega", "open_response", "closed_response"):
        assert np.array_equal(quiet[key], shown[key])
    assert np.array_equal(quiet["noise"]["h2_command"], shown["noise"]["h2_command"])
    assert quiet["effort"] == shown["effort"]


# ----------------------------------------------------------------------------------------------
# The H2 curves of closed loops from the plant's modal form, repeated poles included

@pytest.fixture(scope="module")
def twin_loop():
    """The three-span blade at 10 x 3 terms with its two identical actuators and two identical sensors
    (exactly repeated transducer poles) and the rate feedback (a repeated roll-off)."""
    return example_loop("wide_blade_three_span_control.toml", (10, 3))


def test_h2_curves_modal_route_equals_the_dense_route_with_repeated_poles(twin_loop, monkeypatch):
    import sawblade.closedloop.modal_loop as modal_loop
    from sawblade.closedloop import limits

    model, K = twin_loop
    key = "load.0.value"
    values = np.linspace(0.0, 60e3, 7)
    poles = np.linalg.eigvals(K.A)
    assert np.sum(np.isclose(poles, poles[0], rtol=1e-12, atol=0)) == 2     # the roll-off is repeated
    calls = []
    original = modal_loop.closed_loop_spectrum

    def counted(*args, **kwargs):
        found = original(*args, **kwargs)
        calls.append(found is not None)
        return found

    monkeypatch.setattr(modal_loop, "closed_loop_spectrum", counted)
    fast_spectra, dense_spectra = {}, {}
    fast = limits.h2_curves(model, key, values, K, spectra=fast_spectra)
    assert len(calls) == values.size and all(calls)                       # the structured route served every value
    locus_fast = limits.root_locus(model, key, values, K, spectra=fast_spectra)
    monkeypatch.setattr(modal_loop, "closed_loop_spectrum", lambda *args, **kwargs: None)
    dense = limits.h2_curves(model, key, values, K, spectra=dense_spectra)
    locus_dense = limits.root_locus(model, key, values, K, spectra=dense_spectra)
    assert fast.attrs == dense.attrs and 0 < sum(fast.attrs["stable"]) < values.size
    for var in ("h2_deflection", "h2_energy", "mean_energy"):
        np.testing.assert_allclose(fast[var].values, dense[var].values, rtol=1e-8)
    for var in locus_fast.data_vars:
        a, b = locus_fast[var].values, locus_dense[var].values
        assert np.allclose(a, b, rtol=1e-10, atol=1e-10 * np.nanmax(np.abs(b))), var
    # and the open loop: its norms from the same modal form of the plant, against the Lyapunov route
    import control as ct

    from sawblade.lti.norms import h2_norm
    from sawblade.plant import generalized_plant

    open_loop = limits.h2_curves(model, key, values[:2], None)
    GP = generalized_plant(model, disturbances=None, performance=None, energy=True, **{key: 0.0})
    A, B, C, _ = (np.asarray(M) for M in (GP.system.A, GP.system.B, GP.system.C, GP.system.D))
    nd = GP.exogenous - GP.measurements
    nz = GP.performance - GP.controls - 2 * model.size
    for k in range(nd):
        expected = h2_norm(ct.ss(A, B[:, [k]], C[:nz], np.zeros((nz, 1))))
        np.testing.assert_allclose(open_loop["h2_deflection"].values[0, k], expected, rtol=1e-8)


# ----------------------------------------------------------------------------------------------
# The tracker builds the vectors of the candidates it can pick only; the limits reuse certified spectra

def test_tracking_from_a_prefix_of_lazy_vectors_pairs_as_from_all_of_them():
    import importlib

    sweep = importlib.import_module("sawblade.sweep")
    rng = np.random.default_rng(3)
    n, count = 60, 4
    for trial in range(20):
        lam = np.sort_complex(rng.uniform(-1, 0, n) + 1j * np.cumsum(rng.uniform(0.5, 1.5, n)))
        lam = lam[np.argsort(np.abs(lam), kind="stable")]
        X = rng.standard_normal((30, n)) + 1j * rng.standard_normal((30, n))
        previous = X[:, :count] + 0.3 * (rng.standard_normal((30, count)) + 1j * rng.standard_normal((30, count)))
        predicted = lam[:count] + 0.4 * rng.standard_normal(count)
        if trial == 0:   # a prediction far out: the first prefix cannot decide, the whole set does
            predicted[-1] = lam[40]
        built = []
        lazy = lambda columns: built.append(columns.size) or X[:, columns]  # noqa: E731
        full = sweep._pairing(previous, X, predicted, lam)
        part = sweep._prefix_pairing(previous, lazy, predicted, lam, count)
        k = part[1].shape[1]
        assert np.array_equal(part[0], full[0]) and np.all(part[0] < k)
        # (the correlations of fewer columns by one product: equal to rounding)
        assert np.allclose(part[1], full[1][:, :k], rtol=1e-13, atol=0) and np.array_equal(part[2], full[2][:, :k])
        assert built[0] == sweep.PREFIX_PER_MODE * count and (trial != 0 or built[-1] > built[0])


def test_loop_limits_reuse_the_certified_spectra_of_their_h2_curves(small_loop, monkeypatch):
    from sawblade.closedloop import limits

    model, K = small_loop
    key = "load.0.value"
    alone = limits.stability_limit(model, key, K, upper=60e3, tolerance=1e-4)
    computed = []
    original = limits._spectrum

    def counted(*args, **kwargs):
        computed.append(args[3])
        return original(*args, **kwargs)

    monkeypatch.setattr(limits, "_spectrum", counted)
    # the H2 values 0, 6, ..., 60 kN/m coincide with every other value of the scan's 21
    found = limits.loop_limits(model, key, {"rate": K}, 60e3, tolerance=1e-4, values=np.linspace(0.0, 60e3, 11),
                               workers=1)["rate"][0]
    assert found == alone                                  # every field, bit for bit, evaluations included
    scan = np.linspace(0.0, 60e3, 21)
    reused = [v for v in scan[1:] if v < found.bracket[0] and v % 6e3 == 0.0 and v not in computed]
    assert reused and len(computed) == alone.evaluations - len(reused)


def test_open_loop_locus_takes_its_blade_modes_from_the_h2_curves_plant_decomposition(small_loop, monkeypatch):
    """At the H2 curves' values the open loop's tracked modes are the plant's eigenvalues less the transducers'
    poles (no eigenvalue problem solved there): the blade's modes, as eigenmodes gives them, to rounding."""
    from sawblade.closedloop import limits
    from sawblade.modes import eigenmodes

    model, _ = small_loop
    key = "load.0.value"
    values = np.linspace(0.0, 40e3, 5)
    spectra = {}
    limits.h2_curves(model, key, values, None, spectra=spectra)
    transducers = limits._transducer_poles(model)
    for value in values:
        A, lam, vectors, _ = spectra[value]
        found = limits._blade_modes(lam, vectors, transducers, model.size, 12)
        modes = eigenmodes(model.at(**{key: value}), count=12)
        np.testing.assert_allclose(found[0], modes.eigenvalues, rtol=1e-10)
        # the same unit shapes up to each column's phase
        overlap = np.abs(np.sum(found[1].conj() * modes.vectors, axis=0))
        np.testing.assert_allclose(overlap, 1.0, rtol=1e-8)
    alone = limits.root_locus(model, key, values, None)
    solved = []
    monkeypatch.setattr(limits, "eigenmodes", lambda *a, **k: solved.append(1) or eigenmodes(*a, **k))
    reused = limits.root_locus(model, key, values, None, spectra=spectra)
    assert len(solved) < values.size                     # the tracking's intermediate values only, if any
    for var in set(reused.data_vars) - {"rounding_band"}:   # (each solver's own; the codes it gives agree)
        a, b = reused[var].values, alone[var].values
        assert np.allclose(a, b, rtol=1e-10, atol=1e-10 * np.nanmax(np.abs(b))), var


def test_loop_limits_own_spectra_hold_each_loops_state_matrix_exactly(small_loop):
    """What _OwnSpectra takes on trust: the H2 curves of loop_limits record, at each value, the very state matrix
    (bit for bit) that the loop's limit and locus would build there, open loop and closed."""
    from sawblade.closedloop import limits

    model, K = small_loop
    key = "load.0.value"
    loops = {"open loop": None, "rate": K}
    values = np.linspace(0.0, 60e3, 4)
    spectra = {name: limits._OwnSpectra() for name in loops}
    limits.h2_loops(model, key, values, loops, None, None, True, lambda _: None, spectra)
    for name, K_ in loops.items():
        assert sorted(spectra[name]) == list(values)
        for value, entry in spectra[name].items():
            assert np.array_equal(entry[0], limits._state_matrix(model, K_, {key: value}))
            assert limits._known(spectra[name], model, K_, key, value) is entry
            assert limits._known(dict(spectra[name]), model, K_, key, value) is entry   # the check agrees


def test_h2_curves_plant_is_scaled_as_the_robustness_grids_plant(small_loop):
    """The H2 curves balance their plant on the deflection and measurement rows alone (the energy rows scaled
    alike): the scaled state matrix is then the one ClosedLoopEvaluator decomposes at the same point, so the
    decomposition is shared, and the energy norms still equal the Lyapunov route's."""
    import control as ct

    from sawblade.closedloop import limits
    from sawblade.lti.frequency import scaled_modal_form
    from sawblade.lti.norms import h2_norm
    from sawblade.lti.statespace import matrices
    from sawblade.plant import generalized_plant

    model, _ = small_loop
    key, value = "load.0.value", 20e3
    GP = generalized_plant(model, energy=True, **{key: value})
    A, B, C, D = matrices(GP.system)
    nw, nzw, ny, nu = GP.exogenous, GP.performance, GP.measurements, GP.controls
    nd, nz = nw - ny, nzw - nu - 2 * model.size
    edges = nz + 2 * model.size
    cols, rows = np.r_[0:nd, nw:nw + nu], np.r_[0:edges, nzw:nzw + ny]
    form, t = scaled_modal_form(A, B[:, cols], C[rows], D[np.ix_(rows, cols)],
                                balanced_rows=np.r_[0:nz, edges:edges + ny])
    grid = generalized_plant(model, **{key: value})           # a robustness grid point's plant
    Ag, Bg, Cg, Dg = matrices(grid.system)
    g_rows, g_cols = np.r_[0:nz, grid.performance:grid.performance + ny], np.r_[0:nd, grid.exogenous:Bg.shape[1]]
    grid_form, grid_t = scaled_modal_form(Ag, Bg[:, g_cols], Cg[g_rows], Dg[np.ix_(g_rows, g_cols)])
    assert np.array_equal(form.A, grid_form.A) and np.array_equal(t, grid_t)
    assert form.vectors is grid_form.vectors                   # one decomposition (kept for equal matrices)
    energy = limits.h2_curves(model, key, [value], None)["h2_energy"].values[0]
    for k in range(nd):
        expected = h2_norm(ct.ss(A, B[:, [k]], C[nz:edges], np.zeros((edges - nz, 1))))
        np.testing.assert_allclose(energy[k], expected, rtol=1e-8)
