"""Physical modes first: over-damped real eigenvalues of the unconverged top go last."""

import numpy as np

import sawblade as sb

RIG = sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3)
OPERATION = sb.Operation(tension=300.0, speed=40.0, eta=1.0)


def model(**damping):
    return sb.build_model(RIG, OPERATION, discretisation=sb.Discretisation("polynomial", 30),
                          damping=sb.Damping(**damping))


def test_stiffness_proportional_damping_lists_the_oscillatory_modes_first():
    for beta in (2e-5, 1e-4):
        damped = model(rayleigh_stiffness=beta)
        modes = damped.modes(6)
        assert np.all(modes.eigenvalues.imag > 0), modes.eigenvalues
        assert not modes.beyond_band.any()
        # the same frequencies as the lightly damped model's lowest six, in order
        light = model(rayleigh_stiffness=1e-7).modes(6).frequencies_rad_s
        assert np.all(np.diff(modes.frequencies_rad_s) > 0)
        assert np.allclose(modes.frequencies_rad_s, light, rtol=0.02)
        # every mode listed: the over-damped real ones come after the oscillatory ones, beyond the band
        everything = damped.modes()
        real = np.abs(everything.eigenvalues.imag) == 0
        assert real.any() and np.all(np.flatnonzero(real) > np.flatnonzero(~real).max())
        assert everything.beyond_band[real].all()
        assert everything.beyond_band.sum() == damped.size - int(np.ceil(damped.size / 2))


def test_an_overdamped_mode_in_the_band_and_a_divergence_stay_first():
    # a strong distributed damper over-damps the first mode: a real eigenvalue in the converged band
    heavy = sb.build_model(RIG, OPERATION, loads=[sb.Load("damper", 200.0)],
                           discretisation=sb.Discretisation("polynomial", 30)).modes(4)
    assert heavy.eigenvalues[0].imag == 0 and not heavy.beyond_band[0]
    # fixed wheels above the critical speed: the divergence is listed first
    fixed = sb.build_model(RIG, sb.Operation(tension=300.0, speed=45.0, eta=0.0),
                           discretisation=sb.Discretisation("polynomial", 30)).modes(4)
    assert fixed.eigenvalues[0].real > 0 and fixed.eigenvalues[0].imag == 0


def test_hermitian_modes_flag_the_upper_half():
    bare = model()
    assert not bare.modes(6).beyond_band.any()
    flags = bare.modes().beyond_band
    assert flags.sum() == 15 and flags[15:].all()


def test_stability_counts_each_modes_own_rounding():
    """A point damper of 1e9 N s/m on the rig: dissipative, so no mode can grow. Its inverse first-order matrix
    spans ~1e11 of the blade's own scale, and its lowest computed modes carry growth rates of rounding, of
    either sign; each mode's band (eps |lambda|^2 ||A^-1||, with the one axis rule's factor 1e3) holds them,
    where the old band, 1e-9 of the largest |lambda| listed, called such modes flutter (at 1e12 N s/m). A follower load
    beyond the flutter onset still flutters, far outside its band."""
    from sawblade.modes import FLUTTER, STABLE, classify

    for value in (1e9, 1e12):
        stiff = sb.build_model(RIG, OPERATION, loads=[sb.Load("damper", value, at=0.5)],
                               discretisation=sb.Discretisation("polynomial", 12)).modes(6)
        rounding = stiff.rounding_band
        assert np.all(rounding == 1e3 * np.finfo(float).eps * np.asarray(stiff.rounding_scale))
        assert np.all(stiff.stability == STABLE), (stiff.eigenvalues, rounding)
        assert np.all(stiff.growth_rates <= rounding + 1e-9 * np.abs(stiff.eigenvalues))
        # one member of each pair, ascending (before, beside the damper's eigenvalue of ~1e14 1/s, a pair
        # within 1e-10 of that counted as two real eigenvalues and was listed at +f and -f)
        assert np.all(stiff.frequencies_rad_s >= 0) and np.all(np.diff(stiff.frequencies_rad_s) > 0)
        # and the modes table says so
        said = stiff.unresolved_damping()
        assert said and said.startswith("mode 1, 2, 3, 4, 5, 6: growth rates known only within") and "1/s" in said
    # the damper's effect on the lowest mode at an ordinary value is far outside its band; nothing to say
    light = sb.build_model(RIG, OPERATION, loads=[sb.Load("damper", 0.5, at=0.5)],
                           discretisation=sb.Discretisation("polynomial", 12)).modes(6)
    assert np.all(light.growth_rates < -100 * light.rounding_band)
    assert light.unresolved_damping() is None
    # nor on an undamped conservative model (the Hermitian form: exact real parts)
    assert sb.build_model(RIG, OPERATION, discretisation=sb.Discretisation("polynomial", 12)).modes(6) \
        .unresolved_damping() is None
    # a growing complex pair outside the band is flutter, inside it stable
    lam = np.array([0.5 + 100j, 1e-8 + 100j])
    assert list(classify(lam)) == [FLUTTER, STABLE]
    assert list(classify(lam, scale=np.array([1e15, 0.0]))) == [STABLE, STABLE]


def test_sweeps_and_root_loci_count_each_modes_own_rounding():
    """The same damper of 1e12 N s/m swept over speed (0-60 m/s, tension held: no divergence) and over its own
    value: dissipative at every point, so nothing grows. The sweep classified without the solver's rounding and
    flagged modes 1 to 6 as diverging or fluttering at 9 of 13 speeds (and at 4 of 5 damper values); now each
    growth rate lies within its ``rounding_band`` and counts as stable. The root locus uses the band its
    stability limit decides by, which holds each mode's rounding too. A follower load past its flutter onset
    still flutters on all three."""
    from sawblade.closedloop.limits import root_locus, stability_limit
    from sawblade.modes import FLUTTER

    stiff = sb.build_model(RIG, OPERATION, loads=[sb.Load("damper", 1e12, at=0.5)],
                           discretisation=sb.Discretisation("polynomial", 12))
    for parameter, values in (("speed", np.linspace(0.0, 60.0, 13)), ("load.0.value", np.linspace(0.0, 1e12, 5))):
        ds = stiff.sweep(parameter, values, count=6)
        assert not ds["instability"].values.any(), (parameter, ds["growth_rate"].values)
        assert np.all(ds["growth_rate"].values <= ds["rounding_band"].values + 1e-9 * np.abs(ds["frequency"].values))
        assert ds["rounding_band"].attrs["units"] == "1/s" and ds["rounding_band"].values.max() > 1e-9
    locus = root_locus(stiff, "speed", np.linspace(0.0, 60.0, 7), count=4)
    assert not locus["instability"].values.any()
    # the stability limits too: they said "unstable already at speed = 0" (flutter at 141 Hz, alpha = 1e-3 1/s)
    # and flutter at a damper of 2.3e9 N s/m
    for parameter, upper in (("speed", 60.0), ("load.0.value", 1e12)):
        assert stability_limit(stiff, parameter, upper=upper).status == "stable over the range", parameter
    # a follower beyond its onset: flutter outside any band, on the sweep, the locus and the limit alike
    follower = sb.build_model(RIG, OPERATION, loads=[sb.Load("follower", 0.0, at=0.8)],
                              discretisation=sb.Discretisation("polynomial", 12), damping=sb.Damping(modal=0.01))
    onset = stability_limit(follower, "load.0.value", upper=2000.0, tolerance=1e-6).limit
    assert 0.0 < onset < 2000.0
    past = [0.5 * onset, 1.5 * onset]
    every = follower.size   # (the first to flutter, at 12 terms, is the top mode)
    for ds in (follower.sweep("load.0.value", past, count=every), root_locus(follower, "load.0.value", past, count=every)):
        codes = ds["instability"].values
        assert not codes[0].any() and (codes[1] == FLUTTER).any(), codes


def test_a_campbell_section_says_when_rounding_hides_the_growth_rates(tmp_path, capsys):
    """The report's sweep section says what the modes table says: with the damper of 1e12 N s/m the tracked
    modes' growth rates are known only within about 29 1/s of rounding (the plot shows their noise, the
    stability codes count them stable); without it, nothing is said."""
    from sawblade.cli import main

    study = ('[blade]\nmodel = "beam"\nspan = 0.8\nwidth = "30 mm"\nthickness = "0.9 mm"\n'
             '[operation]\ntension = 300.0\nspeed = 20.0\neta = 1.0\n[discretisation]\nterms = 12\n'
             '[analysis]\nmodes = 4\nerror_estimate = false\n'
             '[[analysis.sweep]]\nover = "speed"\nstart = 0.0\nstop = 60.0\ncount = 5\n')
    damper = '[[load]]\nkind = "damper"\nvalue = 1e12\nat = 0.5\n'
    for name, text, said in (("stiff", study + damper, True), ("plain", study, False)):
        (tmp_path / f"{name}.toml").write_text(text)
        assert main(["run", str(tmp_path / f"{name}.toml"), "--out", str(tmp_path / name)]) == 0
        html = (tmp_path / name / "report.html").read_text()
        assert ("Rounding: mode 1, 2, 3, 4: growth rates known only within" in html) == said
        assert ("warning: speed sweep: mode 1, 2, 3, 4" in capsys.readouterr().err) == said
