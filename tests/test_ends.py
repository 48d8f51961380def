"""End conditions: pinned, clamped, elastic and free ends against exact solutions (tests/exact_ends.py).

Clamped ends are held exactly by the basis and elastic ends leave value and
slope free with the springs' energy added, so the default basis converges
spectrally for every end condition, as between pinned ends.
"""

import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import exact_ends as ee
import exact_point as ep
import sawblade as sb
from sawblade import operators
from sawblade.basis import PiecewisePolynomialBasis, make_basis
from sawblade.blade import Blade, Discretisation, End, Guide, Load, Material, Operation
from sawblade.convergence import convergence, error_estimate
from sawblade.errors import StudyError
from sawblade.model import build_model
from sawblade.modes import DIVERGENCE, FLUTTER, instability_onset, unresolved_damping
from sawblade.plate import PlateSystem
from sawblade.studies import templates

SPAN = 0.8
BEAM = Blade("beam", SPAN, 0.03, 1e-3)
STRING = Blade("string", SPAN, 0.03, 1e-3)
EI, RHO_A = BEAM.bending_stiffness, BEAM.mass_per_length
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def beam(terms=30, ends=(), tension=0.0, speed=0.0, eta=0.0, xi=0.0, loads=(), blade=BEAM):
    return build_model(blade, Operation(tension, speed, eta=eta, xi=xi), loads=loads,
                       discretisation=Discretisation(terms=terms), ends=ends)


# -- the basis ----------------------------------------------------------------
@pytest.mark.parametrize("ends", [("clamped", "pinned"), ("free", "clamped"), ("free", "free"), ("pinned", "free")])
def test_basis_holds_what_the_ends_hold_and_frees_the_rest(ends):
    basis = PiecewisePolynomialBasis(SPAN, 24, (0.3,), 1, ends=ends)
    assert basis.size == 24
    assert np.allclose(operators.mass_matrix(basis), np.eye(24), atol=1e-13)
    scale = np.abs(basis.evaluate(np.linspace(0.0, SPAN, 201))).max()
    slope_scale = np.abs(basis.evaluate(np.linspace(0.0, SPAN, 201), 1)).max()
    for x, kind in zip((0.0, SPAN), ends):
        value, slope = np.abs(basis.evaluate([x])).max(), np.abs(basis.evaluate([x], 1)).max()
        assert (value < 1e-12 * scale) == (kind != "free")
        assert (slope < 1e-12 * slope_scale) == (kind == "clamped")
    held = {"pinned": 1, "clamped": 2, "free": 0}
    assert basis.constraints == held[ends[0]] + held[ends[1]] + 2   # plus the joint at 0.3 (value and slope)


def test_strings_take_free_ends_but_no_clamp():
    basis = PiecewisePolynomialBasis(SPAN, 10, (), 0, ends=("free", "pinned"))
    assert abs(basis.evaluate([0.0])).max() > 0.1 and abs(basis.evaluate([SPAN])).max() < 1e-12
    with pytest.raises(StudyError, match="string has no slope"):
        PiecewisePolynomialBasis(SPAN, 10, (), 0, ends=("clamped", "pinned"))


def test_sines_hold_pinned_ends_only():
    with pytest.raises(StudyError, match="sine.*pinned ends only"):
        make_basis("sine", SPAN, 10, ends=("clamped", "pinned"))
    with pytest.raises(StudyError, match="sine"):
        build_model(BEAM, discretisation=Discretisation("sine", 10), ends=(End(0.0, "clamped"),))


def test_no_end_given_is_todays_model():
    """Without [[end]] (or with pinned ends given) the matrices are those of the pinned band, bit for bit."""
    loads = (Load("spring", 500.0, at=0.3), Load("follower", 20.0, region=(0.2, 0.6)))
    plain = beam(24, (), 300.0, 20.0, loads=loads)
    pinned = beam(24, (End("both", "pinned"),), 300.0, 20.0, loads=loads)
    assert plain.basis.ends == ("pinned", "pinned") and plain.parameters == pinned.parameters
    assert not any(k.startswith("end.") for k in plain.parameters)
    a, b = plain.at(), pinned.at()
    for name in ("mass", "stiffness", "gyroscopic", "damping"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


# -- stationary beams: the classical frequency equations ----------------------
@pytest.mark.parametrize("ends, roots", [
    ((End("both", "clamped"),), ee.clamped_clamped_roots(6)),
    ((End(0.0, "clamped"),), ee.clamped_pinned_roots(6)),
    ((End(SPAN, "clamped"),), ee.clamped_pinned_roots(6)),
])
def test_clamped_beams_match_the_frequency_equations(ends, roots):
    exact = ee.stationary_frequencies(roots, RHO_A, EI, SPAN)
    model = beam(30, ends)
    error = np.abs(model.modes(6).frequencies_rad_s / exact - 1.0)
    assert error.max() <= 1e-9
    assert model.stationary_modes(6)[0] == pytest.approx(exact, rel=1e-12)


def test_clamped_beam_converges_spectrally():
    """Errors fall geometrically with the number of terms (a straight line of log error), to rounding at 30."""
    exact = ee.stationary_frequencies(ee.clamped_clamped_roots(4), RHO_A, EI, SPAN)
    terms = np.array([6, 8, 10, 12, 14])
    errors = np.array([np.abs(beam(int(n), (End("both", "clamped"),)).stationary_modes(4)[0] / exact - 1).max()
                       for n in terms])
    assert np.all(np.diff(np.log(errors)) < -2.0)            # each 2 terms gain at least a factor e^2
    rate = -np.polyfit(terms, np.log(errors), 1)[0]
    assert rate > 1.5                                         # error ~ exp(-1.5 N) or faster
    assert np.abs(beam(30, (End("both", "clamped"),)).stationary_modes(4)[0] / exact - 1).max() <= 1e-12


# -- the moving clamped-clamped beam on fixed wheels --------------------------
def test_moving_clamped_beam_diverges_at_the_closed_form_speed():
    tension = 300.0
    exact = ee.clamped_divergence_speed(tension, RHO_A, EI, SPAN)
    model = beam(30, (End("both", "clamped"),), tension, eta=0.0)
    assert model.critical_speed() == pytest.approx(exact, rel=1e-8)
    assert model.analytic_critical_speed() == pytest.approx(exact, rel=1e-14)
    pinned = beam(30, (), tension, eta=0.0)
    assert pinned.critical_speed() < exact                       # pi^2 in place of 4 pi^2

    def lowest(speed):
        lam = model.modes(1, speed=speed).eigenvalues[0]
        return lam
    below, above = lowest(exact * (1 - 1e-7)), lowest(exact * (1 + 1e-7))
    assert abs(below.real) < 1e-9 * abs(below) and below.imag > 0       # a small frequency ...
    assert above.real > 0 and abs(above.imag) < 1e-9 * abs(above)       # ... then a positive real root
    # |lambda| vanishes like sqrt(|c - c_cr|): both sides within a factor of two of each other
    assert 0.5 < abs(below) / abs(above) < 2.0
    assert abs(below) < 1e-2 * model.modes(1, speed=0.0).frequencies_rad_s[0]


@pytest.mark.parametrize("k_R", [1e9, 1e12])
def test_stiff_rotational_springs_diverge_at_the_clamped_speed(k_R):
    """End springs up to the allowed 1e12 N m/rad hold the slope (their penalty moves the speed by about
    EI / (k_R l) < 1e-9); the stiffness then spans about 1e16, and the critical speed and the lowest
    frequency stay within that of the clamped ends' (0.2 and 2 times it; they were 1e-5 and 2e-6 off at 1e12,
    and 0 m/s, called buckled at rest, from 1e9 N m/rad, before the basis carried the springs' slope on its
    last functions alone)."""
    tension = 300.0
    exact = ee.clamped_divergence_speed(tension, RHO_A, EI, SPAN)
    model = beam(30, (End("both", "elastic", k_T=None, k_R=k_R),), tension, eta=0.0)
    tolerance = held_limit_tolerance(EI / (k_R * SPAN))
    assert model.modes(1).frequencies_rad_s[0] == pytest.approx(beam(30, (End("both", "clamped"),), tension)
                                                                 .modes(1).frequencies_rad_s[0], rel=tolerance)
    assert model.critical_speed() == pytest.approx(exact, rel=tolerance)


# -- stiff end springs tend to the held ends, past the critical speed too ----------------------------
RIG = Blade("beam", 0.9, 0.03, 0.9e-3)     # the narrow rig of examples/narrow_rig.toml, undamped


def rig(ends, eta=0.0):
    return build_model(RIG, Operation(300.0, 0.0, eta=eta), discretisation=Discretisation(terms=30), ends=ends)


def held_limit_tolerance(compliance):
    """Relative eigenvalue distance allowed from the held end's model: a spring of relative compliance
    ``EI / (k_R l)`` (``R0 / (k_T l)`` for the value) moves each eigenvalue by that times a factor of the mode
    (3 to 33 seen over the rig's lowest six modes from rest to 55 m/s), so 100 times it, beside the package's
    own relative resolution of an eigenvalue, AXIS_RTOL = 1e-9."""
    return 100.0 * compliance + 1e-9


def in_order(lam):
    """One member of each pair, ordered by frequency then growth rate (a flutter pair's two modes may be
    listed either way round)."""
    lam = np.where(lam.imag < 0, lam.conj(), lam)
    return lam[np.lexsort((lam.real, np.round(lam.imag, 6)))]


def assert_held_limit(modes, held, compliance):
    assert np.array_equal(np.sort(modes.stability), np.sort(held.stability))
    error = np.abs(in_order(modes.eigenvalues) / in_order(held.eigenvalues) - 1.0)
    assert error.max() <= held_limit_tolerance(compliance)
    assert modes.unresolved_damping() is None


@pytest.mark.parametrize("k_R", [1e9, 1e12])
def test_stiff_rotational_springs_below_the_critical_speed_have_the_clamped_frequencies(k_R):
    """A counterweight (eta = 1): the stiffness does not depend on speed and the modes at 40 m/s are
    gyroscopic conservative. 30 terms put the springs' slope on every function, and rounding of
    ``k_R phi_m' phi_n'`` took the blade's own stiffness with it: 1e-7 off the clamped frequencies at 1e9
    N m/rad, 6e-5 at 1e12 (the spring's compliance, EI / (k_R l), is 4e-13 there)."""
    held = rig((End("both", "clamped"),), eta=1.0).modes(6, speed=40.0)
    modes = rig((End("both", "elastic", k_T=None, k_R=k_R),), eta=1.0).modes(6, speed=40.0)
    assert modes.stable and held.stable
    assert_held_limit(modes, held, RIG.bending_stiffness / (k_R * RIG.span))


@pytest.mark.parametrize("speed", [30.0, 45.0, 55.0])
@pytest.mark.parametrize("k_R", [1e9, 1e10, 1e12])
def test_stiff_rotational_springs_past_the_critical_speed_keep_the_clamped_stability(k_R, speed):
    """Fixed wheels (eta = 0): the clamped rig diverges at 38.72 m/s; at 45 m/s its lowest pair flutters
    (a conservative gyroscopic system's coupled-mode flutter, +-17.7 1/s) and at 55 m/s one mode diverges
    beside a fluttering pair, every other mode on the imaginary axis. With the end springs the other modes
    had growth rates of 3e-7 to 3e-4 1/s, far outside their rounding bands (1e-8), listed as flutter; at
    1e12 N m/rad the stiffness's raw pivots spanned more than 1e13 and QZ answered, with frequencies 0 to
    25 % off and a rounding band of 2e8 1/s that called every mode stable."""
    held = rig((End("both", "clamped"),)).modes(6, speed=speed)
    modes = rig((End("both", "elastic", k_T=None, k_R=k_R),)).modes(6, speed=speed)
    assert_held_limit(modes, held, RIG.bending_stiffness / (k_R * RIG.span))


def test_stiff_translational_springs_past_the_critical_speed_keep_the_pinned_stability():
    """The same for the value: k_T = 1e12 N/m against pinned ends at 45 m/s (past their 37.9 m/s), whose
    modes 3 and 6 were listed as flutter."""
    held = rig(()).modes(6, speed=45.0)
    modes = rig((End("both", "elastic", k_T=1e12),)).modes(6, speed=45.0)
    assert_held_limit(modes, held, 300.0 / (1e12 * RIG.span))


def test_a_stiff_point_spring_has_the_exact_frequencies():
    """1e12 N/m at x = 0.3 m of the rig at rest against the exact 4 x 4 determinant (tests/exact_point.py):
    2.7e-12 at every stiffness since the basis carries the point's value on its last function alone; before,
    every function had a value there, and the error grew with the spring (1e-10 at 1e10 N/m, 3.3e-9 at
    1e12)."""
    model = build_model(RIG, Operation(300.0, 0.0), [Load("spring", 1e12, at=0.3)],
                        discretisation=Discretisation(terms=30))
    exact = ep.beam_point_spring_frequencies(300.0, RIG.mass_per_length, RIG.bending_stiffness, RIG.span, 0.3,
                                             1e12, 6)
    assert np.abs(model.modes(6).frequencies_rad_s / exact - 1.0).max() < 1e-10


def test_a_stiff_point_spring_at_a_free_end_tends_to_the_pinned_end():
    """1e12 N/m at x = 0 of a beam free there (clamped at x = l) holds the end's value: the pinned end's
    modes, within the spring's compliance R0 / (k l) = 3.3e-10 (5.4e-10 off at 20 m/s, as an elastic end's
    k_T = 1e12 is), and the pinned end's stability past the critical speed. Before, the basis ordered that
    end's value function by degree (only springs inside the span came last), every function had a value there,
    and rounding of ``k phi_m phi_n`` swamped the blade: 3.4e-8 off at 20 m/s, a fluttering mode at 45 m/s
    that the pinned end does not have, and 53 flutter values in a 0-60 m/s sweep where it has 20."""
    held = rig((End(0.0, "pinned"), End(RIG.span, "clamped")))
    sprung = build_model(RIG, Operation(300.0, 0.0, eta=0.0), [Load("spring", 1e12, at=0.0)],
                         discretisation=Discretisation(terms=30), ends=(End(0.0, "free"), End(RIG.span, "clamped")))
    slow, held_slow = sprung.modes(6, speed=20.0), held.modes(6, speed=20.0)
    assert np.abs(slow.eigenvalues / held_slow.eigenvalues - 1.0).max() < 2e-9
    assert_held_limit(sprung.modes(6, speed=45.0), held.modes(6, speed=45.0), 300.0 / (1e12 * RIG.span))
    speeds = np.linspace(0.0, 60.0, 61)
    codes = [np.sort(m.sweep("speed", speeds, 6)["instability"].values, axis=1) for m in (sprung, held)]
    assert (codes[1] == FLUTTER).sum() == 20 and np.array_equal(*codes)


def test_a_stiff_point_spring_past_the_critical_speed_has_no_spurious_flutter():
    """Fixed wheels, 0 to 60 m/s: a point spring of 1e12 N/m keeps the stability of one of 1e10 N/m (where
    rounding was no issue) at every speed, every growth rate resolved; before, 27 values were listed as
    flutter with growth rates of up to 2e-6 1/s, beyond their rounding bands, on modes that stay on the
    imaginary axis."""
    speeds = np.linspace(0.0, 60.0, 61)
    swept = {k: build_model(RIG, Operation(300.0, 0.0, eta=0.0), [Load("spring", k, at=0.3)],
                            discretisation=Discretisation(terms=30)).sweep("speed", speeds, 6)
             for k in (1e10, 1e12)}
    codes = {k: np.sort(ds["instability"].values, axis=1) for k, ds in swept.items()}
    assert (codes[1e10] == FLUTTER).any() and np.array_equal(codes[1e12], codes[1e10])
    ds = swept[1e12]
    assert unresolved_damping(ds["growth_rate"].values + 1j * ds["frequency"].values,
                              ds["rounding_band"].values) is None


def test_a_stiff_rotational_spring_at_a_guide_tends_to_the_clamped_guide():
    """The three-span plate wheel to wheel (16 x 3 terms), both guides elastic in rotation with k_R = 1e12
    N m/rad against both clamped: 1.5e-8 apart (the spring's slope on the last function along the band;
    the guides' null space still mixes it in), 1.4e-7 before."""
    base = tomllib.loads(templates.template("multispan"))
    base["discretisation"]["terms"] = [16, 3]
    base.pop("load")
    modes = {}
    for rotation in ("clamped", "elastic"):
        data = {**base, "guide": [dict(g, rotation=rotation, **({"k_R": 1e12} if rotation == "elastic" else {}))
                                  for g in base["guide"]]}
        modes[rotation] = sb.parse_study(data, source="three-span").model().modes(6).eigenvalues
    assert np.abs(modes["elastic"] / modes["clamped"] - 1.0).max() < 5e-8


def test_stiff_springs_on_a_free_end_are_flagged():
    """A free end's basis keeps every function's value and slope there (its rigid-body modes exact), so
    springs set on it later enter every stiffness entry: at 45 m/s, k_R = 1e9 N m/rad on a free end left
    growth rates of 2e-5 1/s where the clamped rig has none. Such a spring is named with its compliance;
    an elastic end, or a spring of compliance above 1e-7, is not."""
    ends = (End(0.0, "free"), End(RIG.span, "clamped"))
    model = rig(ends)
    with pytest.warns(sb.SawbladeWarning, match=r"end\.0\.k_R = 1e\+09 on end, a free end.*model = 'elastic'"):
        model.modes(6, speed=45.0, **{"end.0.k_T": 1e3, "end.0.k_R": 1e9})
    with pytest.warns(sb.SawbladeWarning, match=r"end\.0\.k_T = 1e\+12"):
        model.sweep("end.0.k_T", [0.0, 1e12], 2)
    soft = RIG.bending_stiffness / (RIG.span * 1e-6)            # compliance 1e-6
    elastic = rig((End(0.0, "elastic", k_T=1e3, k_R=1.0), End(RIG.span, "clamped")))
    with warnings.catch_warnings():
        warnings.simplefilter("error", sb.SawbladeWarning)
        model.at(**{"end.0.k_R": soft})
        elastic.at(**{"end.0.k_R": 1e12, "end.0.k_T": 1e12})


def test_a_stiff_free_end_spring_is_flagged_once_per_model():
    """A scan over a free end's spring (instability_onset's 11 samples, 1e8 to 1e12 N m/rad) warned at every
    sample, each with its own value (11 warnings, and one more for the modes after it); now once, at the first,
    for that spring of that model. Another spring of the same end, or another model (study), is warned of
    again."""
    model = rig((End(0.0, "free"), End(RIG.span, "clamped")))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", sb.SawbladeWarning)
        instability_onset(model, "end.0.k_R", 1e8, 1e12, samples=11)
        model.modes(2, speed=45.0, **{"end.0.k_R": 1e12})
        model.at(**{"end.0.k_T": 1e12})
        rig((End(0.0, "free"), End(RIG.span, "clamped"))).at(**{"end.0.k_R": 1e12})
    said = [str(w.message) for w in caught if issubclass(w.category, sb.SawbladeWarning)]
    assert [text.split(" on end")[0] for text in said] == ["end.0.k_R = 1e+08", "end.0.k_T = 1e+12",
                                                           "end.0.k_R = 1e+12"], said


def test_a_speed_sweep_with_stiff_end_springs_has_the_clamped_stability():
    """0 to 60 m/s on fixed wheels: the same stable, divergence and flutter modes at every speed as the
    clamped rig (divergence from 38.72 m/s, flutter of the lowest pair beyond), every growth rate resolved."""
    speeds = np.linspace(0.0, 60.0, 61)
    held = rig((End("both", "clamped"),)).sweep("speed", speeds, 6)
    swept = rig((End("both", "elastic", k_T=None, k_R=1e12),)).sweep("speed", speeds, 6)
    codes, held_codes = swept["instability"].values, held["instability"].values
    assert (held_codes == DIVERGENCE).any() and (held_codes == FLUTTER).any()
    assert np.array_equal(np.sort(codes, axis=1), np.sort(held_codes, axis=1))
    lam = swept["growth_rate"].values + 1j * swept["frequency"].values
    assert unresolved_damping(lam, swept["rounding_band"].values) is None


def test_the_stiffness_solver_scales_before_it_judges_singularity():
    """The general route inverts K by LU when its pivots, scaled to a unit diagonal, are not below 1e-13 of
    the largest: stiffly held coordinates are no reason to leave for QZ, a singular K is."""
    from sawblade.modes import stiffness_solver

    rng = np.random.default_rng(0)
    soft = rng.standard_normal((6, 6))
    K = soft @ soft.T + 6.0 * np.eye(6)
    K[-1, -1] += 1e18                                    # one coordinate held by a stiff spring
    b = rng.standard_normal((6, 2))
    x = stiffness_solver(K)(b)
    assert np.abs(K @ x - b).max() <= 1e-12 * np.abs(b).max()
    assert stiffness_solver(np.diag([1.0, 1.0, 0.0])) is None
    singular = K.copy()
    singular[:, 0] = singular[:, 1]
    singular[0, :] = singular[1, :]
    assert stiffness_solver(singular) is None


def test_guides_close_together_keep_the_critical_speed():
    """Two guides 0.4 mm apart on a 2 m plate: an element 2e-4 of the span, whose stiffness spans about
    1e12 of the blade's; the critical speed is the one of guides 1 mm apart (it was 0 m/s). Closer than
    1e-4 of the span, the basis refuses the element (tests/test_bad_input_more.py)."""
    blade = Blade("plate", 2.0, 0.25, 1.5e-3)

    def speed(second):
        guides = (Guide(name="guide[0]", at=0.6, model="constraint"), Guide(name="guide[1]", at=second,
                                                                           model="constraint"))
        return PlateSystem(blade, Operation(37.5e3, 0.0, eta=0.0), (), (), (), Discretisation(terms=(24, 5)),
                           guides=guides).critical_speed()

    assert speed(0.6004) == pytest.approx(speed(0.601), rel=1e-4)


# -- elastically restrained moving beams: the 4 x 4 characteristic determinant
ELASTIC_CASES = [
    (((2e3, 1.0), (math.inf, 0.5)), (End(0.0, "elastic", k_T=2e3, k_R=1.0), End(SPAN, "elastic", k_R=0.5))),
    (((math.inf, math.inf), (500.0, 0.0)), (End(0.0, "clamped"), End(SPAN, "elastic", k_T=500.0))),
    (((0.0, 0.0), (math.inf, math.inf)), (End(0.0, "free"), End(SPAN, "clamped"))),
    (((800.0, 3.0), (800.0, 3.0)), (End("both", "elastic", k_T=800.0, k_R=3.0),)),
]


@pytest.mark.parametrize("springs, ends", ELASTIC_CASES)
def test_elastically_restrained_moving_beam_matches_the_determinant(springs, ends):
    tension, speed = 300.0, 20.0
    exact = ee.elastic_beam_eigenvalues(tension, RHO_A, EI, SPAN, speed, springs, 1300.0, points=1300)
    assert exact.size >= 5
    assert np.abs(exact.real).max() < 1e-10 * np.abs(exact).max()       # gyroscopic conservative
    for lam in exact:   # genuine roots: the determinant vanishes there
        matrix = ee.elastic_beam_matrix(lam, tension, RHO_A, EI, SPAN, speed, springs)
        assert np.linalg.svd(matrix, compute_uv=False)[-1] < 1e-10
    model = beam(30, ends, tension, speed, eta=0.0)
    lam = model.modes(exact.size).eigenvalues
    assert np.abs(lam / exact - 1.0).max() < 1e-10
    assert np.abs(lam.real).max() == 0.0                                  # exactly imaginary (Hermitian form)
    # the springs are affine parameters: a sweep over one recombines the matrices
    key = next((k for k in model.parameters if k.startswith("end.")), None)
    if key is not None:
        value = model.parameters[key]
        rebuilt = beam(30, _with(ends, key, 2.0 * value + 1.0), tension, speed, eta=0.0)
        assert model.modes(4, **{key: 2.0 * value + 1.0}).eigenvalues == pytest.approx(rebuilt.modes(4).eigenvalues,
                                                                                  rel=1e-12)


def _with(ends, key, value):
    """``ends`` with the spring ``key`` (``end.K.k_T``) set to ``value``, built anew."""
    index, name = int(key.split(".")[1]), key.split(".")[2]
    out = list(ends)
    springs = {"k_T": out[index].k_T, "k_R": out[index].k_R, name: value}
    out[index] = End(out[index].at, "elastic", k_T=None if math.isinf(springs["k_T"]) else springs["k_T"],
                     k_R=springs["k_R"])
    return tuple(out)


def test_elastic_ends_tend_to_pinned_and_clamped():
    """Stiff springs approach the exact holds like 1/k (a penalty, hence the exact pinned and clamped ends)."""
    pinned = beam(30, (), 300.0).modes(4).frequencies_rad_s
    errors = [np.abs(beam(30, (End("both", "elastic", k_T=k),), 300.0).modes(4).frequencies_rad_s / pinned - 1).max()
              for k in (1e6, 1e8)]
    assert errors[1] < 2e-5 and 80.0 < errors[0] / errors[1] < 120.0
    clamped = beam(30, (End("both", "clamped"),), 300.0).modes(4).frequencies_rad_s
    held = beam(30, (End("both", "elastic", k_R=1e8),), 300.0).modes(4).frequencies_rad_s
    assert held == pytest.approx(clamped, rel=1e-7)


# -- a string on a spring ----------------------------------------------------
@pytest.mark.parametrize("speed", [0.0, 20.0])
def test_string_with_a_spring_supported_end_matches_the_closed_form(speed):
    tension, k_t = 300.0, 800.0
    exact = ee.spring_end_string_frequencies(tension, RHO_A, SPAN, speed, k_t, 6)
    model = beam(30, (End(SPAN, "elastic", k_T=k_t),), tension, speed, blade=STRING)
    assert np.abs(model.modes(6).frequencies_rad_s / exact - 1).max() < 1e-12
    # the whole string still diverges at the wave speed on fixed wheels
    a = math.sqrt(tension / RHO_A)
    assert model.critical_speed() == pytest.approx(a, rel=1e-9)
    assert model.analytic_critical_speed() == pytest.approx(a, rel=1e-14)


def test_strings_refuse_slope_conditions():
    with pytest.raises(StudyError, match="string has no slope"):
        beam(10, (End(0.0, "clamped"),), 300.0, blade=STRING)
    with pytest.raises(StudyError, match="k_R .*string"):
        beam(10, (End(0.0, "elastic", k_T=10.0, k_R=1.0),), 300.0, blade=STRING)
    free = beam(10, (End(0.0, "free"),), 300.0, blade=STRING)   # free: no slope condition needed
    assert "end.0.k_T" in free.parameters and "end.0.k_R" not in free.parameters


# -- columns: Beck (follower) and Greenhill (self-weight) ---------------------
def test_becks_column_flutters_at_the_classical_load():
    """Clamped at 0, free at l, a tangential follower force at the tip: with xi = 1 the in-line part
    compresses the whole column (R = -P) and the lateral part follows the tip's slope."""
    p_cr, _ = ee.beck_critical_load(EI, SPAN)
    assert p_cr * SPAN**2 / EI == pytest.approx(20.05, abs=0.005)
    ends = (End(0.0, "clamped"), End(SPAN, "free"))
    for terms in (12, 20):
        model = beam(terms, ends, xi=1.0, eta=1.0, loads=(Load("follower", 1.0, at=SPAN),))
        onset, kind = instability_onset(model, "load.0.value", 0.5 * p_cr, 1.5 * p_cr)
        assert kind == "flutter"
        assert onset == pytest.approx(p_cr, rel=1e-8)


def test_greenhills_column_buckles_under_its_own_weight():
    """A distributed in-line (dead, not following) load q over the span, xi = 1: N(x) = q (l - x)."""
    q_cr = ee.greenhill_critical_load(EI, SPAN)
    assert q_cr * SPAN**3 / EI == pytest.approx(7.837, abs=5e-4)
    ends = (End(0.0, "clamped"), End(SPAN, "free"))
    for terms in (10, 20, 30):
        model = beam(terms, ends, xi=1.0, eta=1.0, loads=(Load("follower", 1.0, components="inline"),))
        k_a = model.at(**{"load.0.value": 0.0}).stiffness
        k_b = model.at(**{"load.0.value": 1.0}).stiffness - k_a
        nu = scipy.linalg.eigh(-0.5 * (k_b + k_b.T), k_a, eigvals_only=True)
        assert 1.0 / nu.max() == pytest.approx(q_cr, rel=1e-10)
        onset, kind = instability_onset(model, "load.0.value", 0.5 * q_cr, 1.5 * q_cr)
        assert kind == "divergence" and onset == pytest.approx(q_cr, rel=1e-8)


def test_point_loads_sit_on_free_ends_only():
    with pytest.raises(StudyError, match="load.at"):
        beam(12, (), loads=(Load("spring", 1.0, at=SPAN, name="load"),))
    spring = beam(20, (End(0.0, "clamped"), End(SPAN, "free")), 300.0, loads=(Load("spring", 700.0, at=SPAN),))
    elastic = beam(20, (End(0.0, "clamped"), End(SPAN, "elastic", k_T=700.0, k_R=0.0)), 300.0)
    assert spring.modes(4).frequencies_rad_s == pytest.approx(elastic.modes(4).frequencies_rad_s, rel=1e-12)


# -- plates: ends along the whole width, guides that hold the slope ----------
PLATE = Blade("plate", SPAN, 0.1, 1e-3, Material(poisson_ratio=0.0))
D, RHO_H = PLATE.plate_rigidity, PLATE.material.density * PLATE.thickness


def _contains(values, targets, rel):
    return all(np.min(np.abs(values / t - 1.0)) < rel for t in targets)


def test_plate_with_clamped_and_elastic_ends_has_the_beams_modes():
    """With nu = 0 the y-uniform modes are the beam's (EI = D b, rho A = rho h b, springs the totals)."""
    ends = (End(0.0, "clamped"), End(SPAN, "elastic", k_T=40.0, k_R=0.02))
    plate = PlateSystem(PLATE, Operation(100.0, 10.0, eta=0.0), discretisation=Discretisation(terms=(30, 4)),
                        ends=ends)
    strip = Blade("beam", SPAN, PLATE.width, PLATE.thickness, PLATE.material)
    assert strip.mass_per_length == pytest.approx(RHO_H * PLATE.width)
    beam_model = build_model(Blade("beam", SPAN, PLATE.width, PLATE.thickness, PLATE.material),
                             Operation(100.0, 10.0, eta=0.0), discretisation=Discretisation(terms=30), ends=ends)
    # the beam's E I is E b h^3 / 12 = D b for nu = 0
    assert beam_model.blade.bending_stiffness == pytest.approx(D * PLATE.width)
    assert _contains(plate.modes(8).frequencies_rad_s, beam_model.modes(3).frequencies_rad_s, 1e-10)
    assert "end.1.k_T" in plate.parameters and "end.1.k_R" in plate.parameters
    clamped = PlateSystem(PLATE, discretisation=Discretisation(terms=(30, 3)), ends=(End("both", "clamped"),))
    exact = ee.stationary_frequencies(ee.clamped_clamped_roots(3), RHO_H, D, SPAN)
    assert _contains(clamped.modes(6).frequencies_rad_s, exact, 1e-10)


def test_a_guide_that_holds_the_slope_splits_the_plate_into_clamped_spans():
    """A whole-width guide at x_g with rotation = "clamped": the y-uniform modes are those of a
    pinned-clamped span of length x_g and a clamped-pinned one of length l - x_g."""
    x_g = 0.3
    guide = Guide(at=x_g, rotation="clamped")
    plate = PlateSystem(PLATE, discretisation=Discretisation(terms=(40, 3)), guides=(guide,))
    roots = ee.clamped_pinned_roots(2)
    exact = np.concatenate([ee.stationary_frequencies(roots, RHO_H, D, x_g),
                            ee.stationary_frequencies(roots, RHO_H, D, SPAN - x_g)])
    assert _contains(plate.modes(8).frequencies_rad_s, exact, 1e-9)
    free = PlateSystem(PLATE, discretisation=Discretisation(terms=(40, 3)), guides=(Guide(at=x_g),))
    stiff = PlateSystem(PLATE, discretisation=Discretisation(terms=(40, 3)),
                        guides=(Guide(at=x_g, rotation="elastic", k_R=1e7),))
    soft = PlateSystem(PLATE, discretisation=Discretisation(terms=(40, 3)),
                       guides=(Guide(at=x_g, rotation="elastic", k_R=0.0),))
    # the same space of functions, the elastic guide's slope function orthonormalised last: rounding apart
    assert soft.modes(4).frequencies_rad_s == pytest.approx(free.modes(4).frequencies_rad_s, rel=1e-11)
    assert stiff.modes(4).frequencies_rad_s == pytest.approx(plate.modes(4).frequencies_rad_s, rel=3e-6)
    with pytest.raises(StudyError, match="rotation"):
        Guide(at=x_g, model="springs", rotation="clamped")


# -- study files -------------------------------------------------------------
STUDY = """
[blade]
model = "beam"
span = 0.8
width = 0.03
thickness = 1e-3
[operation]
tension = 300.0
speed = 20.0
eta = 0.0
[discretisation]
terms = 30
"""


def study(text):
    return sb.parse_study(tomllib.loads(STUDY + text))


def test_study_end_tables_build_the_model():
    s = study('[[end]]\nat = 0.0\nmodel = "elastic"\nk_T = "2 kN/m"\nk_R = "1 N*m/rad"\n'
              '[[end]]\nat = "0.8 m"\nmodel = "elastic"\nk_R = 0.5\n')
    model = s.model()
    assert model.end_kinds == ("free", "pinned")
    springs = ELASTIC_CASES[0][0]
    exact = ee.elastic_beam_eigenvalues(300.0, RHO_A, EI, SPAN, 20.0, springs, 700.0, points=700)
    assert np.abs(model.modes(exact.size).eigenvalues / exact - 1).max() < 1e-10
    assert {"end.0.k_T", "end.0.k_R", "end.1.k_R"} <= set(s.numeric_parameters())
    assert "end.1.k_T" not in s.numeric_parameters()          # k_T not given: w held at x = l
    assert s.value("end.0.k_T") == 2000.0 and s.parameter_units("end.0.k_R") == "N*m/rad"
    assert s.replace("end.0.k_T", "3 kN/m").ends[0].k_T == 3000.0
    assert model.is_affine("end.0.k_T")
    from sawblade.study.parameters import study_identity
    assert "end" in study_identity(s) and "end" not in study_identity(study(""))


@pytest.mark.parametrize("text, message", [
    ('[[end]]\nat = 0.4\nmodel = "clamped"\n', r"end\[0\]\.at = 0\.4: an end is at 0\.0 or at the span"),
    ('[[end]]\nat = -1.0\n', r"end\[0\]\.at = -1: allowed range is \[0, 0\.8\]"),
    ('[[end]]\nmodel = "clamped"\n', r"end\[0\]\.at: missing"),
    ('[[end]]\nat = 0.0\nmodel = "welded"\n', r"end\[0\]\.model = 'welded': allowed values"),
    ('[[end]]\nat = 0.0\nmodel = "clamped"\nk_T = 5.0\n', r"end\[0\]\.k_T: only an end with model = 'elastic'"),
    ('[[end]]\nat = 0.0\nmodel = "elastic"\n', r"end\[0\]: model = 'elastic' needs k_T"),
    ('[[end]]\nat = 0.0\nmodel = "elastic"\nk_T = -5.0\n', r"end\[0\]\.k_T = -5: allowed range is \[0, inf\)"),
    ('[[end]]\nat = 0.0\nmodel = "elastic"\nk_R = "inf"\n', r"end\[0\]\.k_R = 'inf'"),
    ('[[end]]\nat = 0.0\nmodel = "elastic"\nk_T = "5 kg"\n', r"end\[0\]\.k_T"),
    ('[[end]]\nat = 0.0\nmodel = "clamped"\nstiffness = 1.0\n', r"unknown key 'end\[0\]\.stiffness'"),
    ('[[end]]\nat = "both"\n[[end]]\nat = 0.8\n', r"end\[1\]\.at = 0\.8: the end at x = 0\.8 m"),
    ('[[end]]\nat = 0.0\nmodel = "clamped"\n[analysis.converge]\nterms = [4, 8]\nbases = ["polynomial", "sine"]\n',
     r"analysis\.converge\.bases.*sines hold pinned ends only"),
])
def test_bad_end_tables_are_refused_in_one_line(text, message):
    with pytest.raises(StudyError, match=message) as error:
        study(text)
    assert "\n" not in str(error.value)


def test_sine_basis_with_a_clamped_end_is_refused_in_one_line():
    data = tomllib.loads(STUDY.replace("terms = 30", 'terms = 30\nbasis = "sine"')
                         + '[[end]]\nat = 0.0\nmodel = "clamped"\n')
    with pytest.raises(StudyError, match="sine.*pinned ends only") as error:
        sb.parse_study(data).model()
    assert "\n" not in str(error.value)


def test_bad_end_tables_on_strings_and_guides():
    string = STUDY.replace('model = "beam"', 'model = "string"')
    with pytest.raises(StudyError, match=r"end\[0\]\.model = 'clamped': a string has no slope"):
        sb.parse_study(tomllib.loads(string + '[[end]]\nat = 0.0\nmodel = "clamped"\n'))
    with pytest.raises(StudyError, match=r"end\[0\]\.k_R = 1: a string has no slope condition"):
        sb.parse_study(tomllib.loads(string + '[[end]]\nat = 0.0\nmodel = "elastic"\nk_T = 1.0\nk_R = 1.0\n'))
    plate = STUDY.replace('model = "beam"', 'model = "plate"').replace("terms = 30", "terms = [12, 3]")
    for guide, message in (('rotation = "hinged"', r"guide\[0\]\.rotation = 'hinged'"),
                           ('rotation = "elastic"', r"guide\[0\]\.k_R: missing"),
                           ('k_R = 1.0', r"guide\[0\]\.k_R: only a guide with rotation = 'elastic'"),
                           ('model = "springs"\nrotation = "clamped"', r"guide\[0\]\.rotation = 'clamped': only")):
        with pytest.raises(StudyError, match=message):
            sb.parse_study(tomllib.loads(plate + f"[[guide]]\nat = 0.4\n{guide}\n"))
    ok = sb.parse_study(tomllib.loads(plate + '[[guide]]\nat = 0.4\nrotation = "elastic"\nk_R = "2 N*m/rad"\n'
                                      '[[end]]\nat = "both"\nmodel = "clamped"\n'))
    assert "guide.0.k_R" in ok.numeric_parameters() and ok.model().end_kinds == ("clamped", "clamped")


def test_convergence_and_error_estimate_with_ends():
    s = study('[[end]]\nat = "both"\nmodel = "clamped"\n[analysis.converge]\nterms = [4, 12]\n')
    assert s.analysis.converge.bases == ("polynomial",)      # sines hold pinned ends only: not by default
    model = s.model()
    ds = convergence(model, [8, 12], ("polynomial", "sine"), 3)
    assert np.all(np.isnan(ds["relative_error"].sel(basis="sine").values))
    assert np.all(ds["relative_error"].sel(basis="polynomial").values[-1] < 1e-6)
    estimate = error_estimate(model, 4)
    assert np.all(estimate < 1e-12)


def test_clamped_guides_example():
    s = sb.load_study(EXAMPLES / "clamped_guides_beam.toml")
    model = s.model()
    b = s.blade
    exact = ee.clamped_divergence_speed(s.operation.tension, b.mass_per_length, b.bending_stiffness, b.span)
    assert model.critical_speed() == pytest.approx(exact, rel=1e-8)
    assert exact == pytest.approx(38.72, abs=0.005)
    assert model.end_kinds == ("clamped", "clamped")


def test_readme_end_table_is_accepted():
    """The README's [[end]] table, with its commented keys switched on, parses as written."""
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = text[text.index("[[end]]                   # end conditions"):]
    block = block[:block.index("\n\n")]
    lines = [line[2:] if line.startswith("# k_") else line for line in block.splitlines()]
    table = "\n".join(lines).replace('model = "clamped"', 'model = "elastic"')
    s = study(table + "\n")
    assert s.ends[0].k_T == 5000.0 and s.ends[0].k_R == 2.0 and s.model().end_kinds == ("free", "pinned")


def test_command_line_converge_and_modes_with_ends(capsys):
    import json

    from sawblade import cli

    path = str(EXAMPLES / "clamped_guides_beam.toml")
    assert cli.main(["converge", path, "--terms", "6:8", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["bases"] == ["polynomial"]
    assert cli.main(["converge", path, "--terms", "6:8", "--bases", "polynomial,sine"]) == 2
    assert "sines hold pinned ends only" in capsys.readouterr().err
    assert cli.main(["sweep", path, "--over", "speed=0:10:3", "--json"]) == 0


def test_speed_ramps_refuse_ends_whose_value_is_free():
    from sawblade.closedloop.speed_varying import speed_varying_loop

    model = build_model(BEAM, Operation(300.0, 0.0), actuators=(sb.Actuator(at=0.3),), sensors=(sb.Sensor(at=0.3),),
                        discretisation=Discretisation(terms=12), ends=(End(0.0, "elastic", k_T=100.0),))
    with pytest.raises(StudyError, match="elastic or free"):
        speed_varying_loop(model)
    clamped = build_model(BEAM, Operation(300.0, 0.0), actuators=(sb.Actuator(at=0.3),), sensors=(sb.Sensor(at=0.3),),
                          discretisation=Discretisation(terms=12), ends=(End("both", "clamped"),))
    assert speed_varying_loop(clamped) is not None


def test_free_free_beam_has_two_rigid_modes_and_the_clamped_frequencies():
    """cos(beta) cosh(beta) = 1 is also the free-free beam's frequency equation (beside two rigid-body modes)."""
    model = beam(30, (End("both", "free"),))
    omega = model.modes(6).frequencies_rad_s
    assert np.all(np.abs(omega[:2]) < 1e-6 * omega[2])
    exact = ee.stationary_frequencies(ee.clamped_clamped_roots(4), RHO_A, EI, SPAN)
    assert np.abs(omega[2:] / exact - 1).max() < 1e-10


def test_end_spring_range_errors_name_their_units():
    # k_T gave its unit and k_R did not ('end.k_R = -1: allowed range is [0, 1e+12]')
    with pytest.raises(StudyError, match=r"^end\.k_R = -1 N m/rad: allowed range is \[0, 1e\+12\] N m/rad$"):
        End(0.0, "elastic", k_R=-1.0)
    with pytest.raises(StudyError, match=r"^end\.k_T = -1 N/m: allowed range is \[0, 1e\+12\] N/m$"):
        End(0.0, "elastic", k_T=-1.0)
