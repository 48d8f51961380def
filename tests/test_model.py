"""Structure of the Ritz model and its closed-form checks."""

import math

import numpy as np
import pytest

import sawblade as sb
from sawblade.modes import DIVERGENCE, FLUTTER, STABLE

SPAN, WIDTH, THICK = 0.8, 0.03, 0.9e-3
STRING = sb.Blade(model="string", span=SPAN, width=WIDTH, thickness=THICK)
BEAM = sb.Blade(model="beam", span=SPAN, width=WIDTH, thickness=THICK)
RHO_A = STRING.mass_per_length


def model(blade=BEAM, tension=300.0, speed=0.0, eta=0.0, xi=0.0, loads=(), basis="polynomial", terms=30, **kw):
    return sb.build_model(blade, sb.Operation(tension=tension, speed=speed, eta=eta, xi=xi), loads,
                          discretisation=sb.Discretisation(basis, terms), **kw)


LOADED = (
    sb.Load("spring", 2e3, at=0.3),
    sb.Load("damper", 5.0, region=(0.1, 0.5)),
    sb.Load("mass", 0.02, at=0.6),
    sb.Load("follower", 40.0, at=0.45),
)


@pytest.mark.parametrize("blade", [STRING, BEAM])
@pytest.mark.parametrize("basis", ["polynomial", "sine"])
def test_structural_properties(blade, basis):
    m = model(blade, speed=15.0, loads=LOADED, basis=basis, terms=24)
    s = m.at()
    assert np.array_equal(s.mass, s.mass.T)
    assert np.linalg.eigvalsh(s.mass).min() > 0
    assert np.array_equal(s.gyroscopic, -s.gyroscopic.T)
    k0 = m.stiffness_terms[0].matrix
    assert np.array_equal(k0, k0.T) and np.linalg.eigvalsh(k0).min() > 0
    if blade is BEAM:
        k2 = [t.matrix for t in m.stiffness_terms if t.name == "bending"][0]
        assert np.linalg.eigvalsh(k2).min() > 0
    # the lateral follower makes K non-symmetric (circulatory)
    assert not np.allclose(s.stiffness, s.stiffness.T)
    lateral = [t.matrix for t in m.stiffness_terms if t.name.endswith("lateral")][0]
    assert np.abs(lateral - lateral.T).max() > 1e-3 * np.abs(lateral).max()


@pytest.mark.parametrize("blade", [STRING, BEAM])
def test_conservative_eigenvalues_are_purely_imaginary(blade):
    loads = (sb.Load("spring", 5e3, at=0.3), sb.Load("mass", 0.05, region=(0.2, 0.4)),
             sb.Load("follower", 30.0, at=0.5, components="inline"))
    m = model(blade, speed=20.0, loads=loads, terms=30)
    assert m.at().is_gyroscopic_conservative
    general = m.modes(8, method="general")
    assert np.abs(general.growth_rates).max() < 1e-9 * np.abs(general.eigenvalues).max()
    hermitian = m.modes(8, method="hermitian")
    assert np.array_equal(hermitian.growth_rates, np.zeros(8))
    assert np.allclose(hermitian.frequencies_rad_s, general.frequencies_rad_s, rtol=1e-11)
    # zero damping is +0, never the -0 of -sigma / |lambda| (shown as "-0" in tables and JSON)
    assert all(math.copysign(1.0, z) > 0 for z in hermitian.damping_ratios)


def test_string_frequencies_exact_with_polynomials_at_40_terms():
    a = math.sqrt(300.0 / RHO_A)
    for c in (0.0, 10.0, 25.0, 35.0):
        lam = model(STRING, speed=c, terms=40).modes(6).frequencies_rad_s
        exact = np.arange(1, 7) * math.pi * (a**2 - c**2) / (a * SPAN)
        assert np.abs(lam / exact - 1).max() < 1e-10


def test_string_sines_exact_at_rest_and_converge_like_inverse_cube_when_moving():
    a = math.sqrt(300.0 / RHO_A)
    exact = np.arange(1, 7) * math.pi * a / SPAN
    assert np.allclose(model(STRING, basis="sine", terms=6).modes(6).frequencies_rad_s, exact, rtol=1e-13)
    c = 20.0
    exact = math.pi * (a**2 - c**2) / (a * SPAN)
    errors = [abs(model(STRING, speed=c, basis="sine", terms=n).modes(1).frequencies_rad_s[0] / exact - 1)
              for n in (20, 40, 80)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((rates > 2.5) & (rates < 3.5)), rates


def test_beam_stationary_and_divergence_closed_forms():
    ei = BEAM.bending_stiffness
    n = np.arange(1, 7)
    exact = (n * math.pi / SPAN) ** 2 * math.sqrt(ei / RHO_A) * np.sqrt(1 + 300.0 * SPAN**2 / (ei * n**2 * math.pi**2))
    for terms in (30, 40, 60):
        m = model(BEAM, terms=terms)
        assert np.abs(m.modes(6).frequencies_rad_s / exact - 1).max() < 1e-10
        c_cr = math.sqrt(300.0 / RHO_A + ei / RHO_A * (math.pi / SPAN) ** 2)
        assert m.critical_speed() == pytest.approx(c_cr, rel=1e-8)
        assert m.analytic_critical_speed() == pytest.approx(c_cr, rel=1e-14)


def test_critical_speed_with_eta():
    m = model(STRING, eta=0.5, terms=20)
    assert m.critical_speed() == pytest.approx(math.sqrt(300.0 / (RHO_A * 0.5)), rel=1e-10)
    assert model(STRING, eta=1.0).critical_speed() == math.inf
    assert model(STRING, tension=-1.0).critical_speed() == 0.0


@pytest.mark.parametrize("eta", [0.0, 1.0])
def test_compressed_beam_buckled_at_rest_has_critical_speed_zero(eta):
    # Euler load of the pinned beam: R0 = -E I (pi / l)^2. With eta = 1 the speed
    # terms cancel, so a band buckled at rest is unstable at every speed (not "never").
    euler = BEAM.bending_stiffness * (math.pi / BEAM.span) ** 2
    buckled = model(BEAM, tension=-1.05 * euler, eta=eta)
    assert buckled.critical_speed() == 0.0
    assert buckled.analytic_critical_speed() == 0.0
    assert np.max(buckled.modes(2, speed=10.0).growth_rates) > 0
    below = model(BEAM, tension=-0.5 * euler, eta=1.0)
    assert below.critical_speed() == math.inf and below.analytic_critical_speed() == math.inf
    assert below.modes(1, speed=10.0).growth_rates[0] <= 1e-9 * abs(below.modes(1, speed=10.0).frequencies_rad_s[0])


def test_divergence_above_critical_is_classified():
    # just above the critical speed (37.97 m/s) the first mode diverges; further
    # on it couples with the second and flutters (Wickert & Mote 1990)
    modes = model(BEAM, speed=38.2, terms=30).modes(4)
    assert modes.stability[0] == DIVERGENCE
    assert modes.growth_rates[0] > 0 and modes.frequencies_rad_s[0] == 0.0
    assert np.all(modes.stability[1:] == STABLE)
    assert np.any(model(BEAM, speed=45.0, terms=30).modes(4).stability == FLUTTER)


def test_string_above_critical_spurious_flutter_vanishes_with_more_terms():
    """Thesis figure 2.5: few terms show flutter above the wave speed; with more
    terms the Ritz model converges to the (gyroscopically stable) exact roots
    lambda = i n pi (c^2 - a^2) / (a l) of the moving string."""
    a = math.sqrt(300.0 / RHO_A)
    c = 40.0
    few = model(STRING, speed=c, terms=6).modes(6)
    assert np.any(few.stability == FLUTTER)
    many = model(STRING, speed=c, terms=40).modes(4)
    assert np.all(many.stability == STABLE)
    exact = np.arange(1, 5) * math.pi * (c**2 - a**2) / (a * SPAN)
    assert np.abs(many.frequencies_rad_s / exact - 1).max() < 1e-9


def test_state_space_poles_equal_second_order_eigenvalues():
    loads = (sb.Load("damper", 3.0, at=0.2), sb.Load("follower", 20.0, at=0.55))
    m = model(BEAM, speed=25.0, loads=loads, terms=16, actuators=[sb.Actuator(0.3)],
              sensors=[sb.Sensor(0.3), sb.Sensor(0.5, "velocity")])
    P = m.state_space()
    assert P.nstates == 32 and P.ninputs == 1 and P.noutputs == 2
    poles = P.poles()
    lam = m.modes().eigenvalues
    for z in lam:
        assert np.min(np.abs(poles - z)) < 1e-8 * abs(z)


def test_frequency_response_matches_state_space():
    import control as ct

    m = model(BEAM, speed=10.0, loads=(sb.Load("damper", 2.0),), terms=12,
              actuators=[sb.Actuator(0.3)], sensors=[sb.Sensor(0.5), sb.Sensor(0.5, "velocity")])
    omega = np.array([50.0, 300.0, 1000.0])
    H = m.frequency_response(omega)
    P = m.state_space()
    ref = np.stack([ct.evalfr(P, 1j * w) for w in omega])
    assert np.allclose(H, ref, rtol=1e-9)


def test_modal_truncation_keeps_low_frequencies():
    m = model(BEAM, speed=20.0, terms=40)
    full = m.modes(4).frequencies_rad_s
    omega0, E = m.stationary_modes(20)
    s0 = m.at(speed=0.0)
    assert np.allclose(E.T @ s0.mass @ E, np.eye(20), atol=1e-12)
    reduced = m.modal(20)
    assert reduced.size == 20
    red = reduced.modes(4).frequencies_rad_s
    assert np.abs(red / full - 1).max() < 1e-4
    assert np.allclose(reduced.modes(4, speed=0.0).frequencies_rad_s, omega0[:4], rtol=1e-12)


def test_lateral_follower_on_untensioned_stationary_beam_flutters():
    """Thesis figure 2.8: the first two modes coalesce and flutter."""

    def eig(kf, terms=30):
        loads = (sb.Load("follower", kf, components="lateral"),)
        return model(BEAM, tension=0.0, loads=loads, terms=terms).modes(4)

    stable = eig(100.0)
    assert np.all(stable.stability == STABLE)
    # bisection for the flutter onset
    lo, hi = 100.0, 1e5
    assert np.any(eig(hi).stability == FLUTTER)
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if np.any(eig(mid).stability == FLUTTER) else (mid, hi)
    onset = hi
    assert np.any(eig(1.01 * onset).stability[:2] == FLUTTER)
    # converged in the number of terms
    lo2, hi2 = 100.0, 1e5
    for _ in range(40):
        mid = math.sqrt(lo2 * hi2)
        lo2, hi2 = (lo2, mid) if np.any(eig(mid, 40).stability == FLUTTER) else (mid, hi2)
    assert hi2 == pytest.approx(onset, rel=1e-6)
    # the first frequency rises with the load before coalescing (stiffening)
    assert eig(0.5 * onset).frequencies_rad_s[0] > eig(1.0).frequencies_rad_s[0]


def test_positions_outside_the_span_are_rejected():
    with pytest.raises(sb.StudyError, match=r"load.at = 0.9"):
        model(BEAM, loads=(sb.Load("spring", 1.0, at=0.9),))


def test_beam_sines_converge_like_inverse_fifth_power_when_moving():
    """Sines are exact for the stationary pinned beam but only algebraic once it
    moves (about 5e-6 at 40 terms at 30 m/s on a 0.8 m blade); the default
    polynomial basis is at rounding there."""
    reference = model(BEAM, speed=30.0, terms=40).modes(6).eigenvalues
    errors = []
    for n in (20, 40, 80):
        lam = model(BEAM, speed=30.0, basis="sine", terms=n).modes(6).eigenvalues
        errors.append(np.abs(lam / reference - 1).max())
    assert 1e-6 < errors[1] < 1e-5
    rate = np.log2(errors[1] / errors[2])
    assert 4.5 < rate < 5.5, rate
    stationary = model(BEAM, basis="sine", terms=6).modes(6).eigenvalues
    assert np.allclose(stationary, model(BEAM, terms=40).modes(6).eigenvalues, rtol=1e-13)


def test_rayleigh_modal_and_structural_damping():
    """Rayleigh damping gives zeta = alpha / (2 omega) + beta omega / 2 at rest;
    modal damping gives the asked ratios exactly at rest; the structural loss
    factor scales the stiffness in the frequency response only."""
    alpha, beta = 2.0, 1e-5
    m = model(BEAM, terms=20, damping=sb.Damping(rayleigh_mass=alpha, rayleigh_stiffness=beta))
    lam = m.modes(4).eigenvalues
    w = np.abs(lam)
    assert np.allclose(-lam.real / w, alpha / (2 * w) + beta * w / 2, rtol=1e-10)
    ratios = (0.01, 0.02, 0.03)
    m = model(BEAM, terms=20, damping=sb.Damping(modal=ratios))
    assert np.allclose(m.modes(3).damping_ratios, ratios, rtol=1e-10)
    assert m.modes(5).damping_ratios[4] == pytest.approx(0.0, abs=1e-12)
    # moving: the modal damping matrix is fixed, the gyroscopic coupling mixes it
    assert np.all(m.modes(3, speed=20.0).damping_ratios > 0)
    gamma = 0.02
    m = model(BEAM, terms=20, damping=sb.Damping(structural=gamma), actuators=[sb.Actuator(0.3)],
              sensors=[sb.Sensor(0.3)])
    w1 = m.modes(1).frequencies_rad_s[0]
    peak = abs(m.frequency_response([w1])[0, 0, 0])
    static = abs(m.frequency_response([0.0])[0, 0, 0])
    # at resonance |H| = (mode 1's share of the static compliance) / gamma
    share = 1.0
    assert 0.5 * share / gamma < peak / static < 1.05 * share / gamma
    assert m.modes(2).stable  # no effect on the eigenvalues
    with pytest.raises(sb.StudyError, match="damping.modal"):
        sb.Damping(modal=-0.1)
