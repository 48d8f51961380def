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
