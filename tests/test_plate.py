"""Translating plates: structure, closed forms, guides, loads."""

import math

import numpy as np
import pytest

import sawblade as sb
from sawblade.plate import PlateSystem

WIDE = sb.Blade(model="plate", span=1.0, width=0.25, thickness=1.5e-3)
RHO_H = 7850.0 * 1.5e-3


def plate(blade=WIDE, tension=40e3, speed=0.0, eta=0.0, terms=(16, 8), loads=(), guides=(), stress=sb.Stress(),
          basis="polynomial", **kw):
    return PlateSystem(blade, sb.Operation(tension=tension, speed=speed, eta=eta), loads,
                       discretisation=sb.Discretisation(basis, terms), guides=guides, stress=stress, **kw)


def test_square_plate_matches_leissa():
    """SS-F-SS-F square plate, nu = 0.3: omega a^2 sqrt(rho h / D) (Leissa 1969)."""
    blade = sb.Blade(model="plate", span=1.0, width=1.0, thickness=0.01)
    m = plate(blade, tension=0.0, terms=(20, 14))
    D = blade.plate_rigidity
    lam = m.modes(6).frequencies_rad_s * np.sqrt(7850.0 * 0.01 / D)
    assert np.allclose(lam, [9.631, 16.135, 36.726, 38.945, 46.738, 70.740], rtol=1e-4)


def test_narrow_plate_with_zero_poisson_ratio_is_the_beam():
    steel0 = sb.Material(poisson_ratio=0.0)
    narrow = sb.Blade(model="plate", span=0.8, width=0.03, thickness=0.9e-3, material=steel0)
    beam = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3, material=steel0)
    op = sb.Operation(tension=300.0, speed=20.0, eta=0.0)
    p = PlateSystem(narrow, op, discretisation=sb.Discretisation(terms=(30, 3)))
    b = sb.build_model(beam, op, discretisation=sb.Discretisation(terms=30))
    assert np.allclose(p.modes(4).frequencies_rad_s, b.modes(4).frequencies_rad_s, rtol=1e-12)


def test_narrow_plate_bending_modes_near_the_beam():
    """With nu = 0.3 the plate is stiffer by about 1 / (1 - nu^2) in bending for
    its y-uniform modes: the plate/beam difference lies between 0 and that."""
    narrow = sb.Blade(model="plate", span=0.8, width=0.03, thickness=0.9e-3)
    beam = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3)
    op = sb.Operation(tension=0.0)
    p = PlateSystem(narrow, op, discretisation=sb.Discretisation(terms=(30, 4))).modes(3).frequencies_rad_s
    b = sb.build_model(beam, op, discretisation=sb.Discretisation(terms=30)).modes(3).frequencies_rad_s
    ratio = p / b
    assert np.all(ratio > 1.0) and np.all(ratio < 1.0 / math.sqrt(1 - 0.3**2) + 1e-9)


def test_structure_and_conservative_spectrum():
    m = plate(speed=30.0, stress=sb.Stress(tensioning=2e4, tilt=3e3, crown=1e3),
              loads=(sb.Load("spring", 1e5, region=(0.2, 0.5), edge="cutting"), sb.Load("mass", 0.05, at=(0.4, 0.1))))
    s = m.at()
    assert np.array_equal(s.mass, s.mass.T) and np.linalg.eigvalsh(s.mass).min() > 0
    assert np.array_equal(s.gyroscopic, -s.gyroscopic.T)
    assert np.array_equal(s.stiffness, s.stiffness.T)
    lam = m.modes(8, method="general").eigenvalues
    assert np.abs(lam.real).max() < 1e-9 * np.abs(lam).max()
    assert np.allclose(m.modes(8).frequencies_rad_s, lam.imag, rtol=1e-10)


def test_divergence_speed_closed_form_with_zero_poisson_ratio():
    """With nu = 0 the y-uniform mode is exact (no anticlastic bending) and
    diverges at c^2 = (R0 / b + D (pi / l)^2) / (rho h)."""
    blade = sb.Blade(model="plate", span=1.0, width=0.25, thickness=1.5e-3, material=sb.Material(poisson_ratio=0.0))
    m = plate(blade, terms=(20, 6))
    expected = math.sqrt((40e3 / 0.25 + blade.plate_rigidity * math.pi**2) / RHO_H)
    assert m.analytic_critical_speed() == pytest.approx(expected, rel=1e-14)
    assert m.critical_speed() == pytest.approx(expected, rel=1e-8)
    # just below, stable; just above, the y-uniform mode diverges
    assert m.modes(4, speed=0.999 * expected).stable
    assert m.modes(4, speed=1.001 * expected).stability[0] == sb.modes.DIVERGENCE


def test_stiff_full_width_guide_splits_into_spans():
    """A constraint guide across the whole width holds w = 0 on the line x = x_g;
    the band stays continuous over it (slope and moment carry across). With the
    guide at mid-span, every mode of a single simply supported span of length
    l/2 is a mode of the guided plate (antisymmetric about the guide, so the
    moment there vanishes); the others are those with zero slope at the guide.
    """
    guided = plate(tension=20e3, terms=(40, 6), guides=(sb.Guide(0.5),))
    f = guided.modes(12).frequencies_rad_s
    half = plate(sb.Blade("plate", 0.5, 0.25, 1.5e-3), tension=20e3, terms=(20, 6)).modes(4).frequencies_rad_s
    nearest = f[np.argmin(np.abs(f[None, :] - half[:, None]), axis=1)]
    assert np.allclose(nearest, half, rtol=1e-9)
    # the guide really holds the line: the shapes vanish along it
    modes = guided.modes(6)
    on_line = guided.shape_functions(np.column_stack([np.full(9, 0.5), np.linspace(0, 0.25, 9)])) @ modes.vectors
    _, _, grid = guided.grid()
    everywhere = guided.shape_functions(grid) @ modes.vectors
    assert np.abs(on_line).max() < 1e-12 * np.abs(everywhere).max()
    # The pad-spring model converges as the pad stiffens, to a limit above the
    # line constraint: a stiff pad of finite length also holds the slope.
    springs = [plate(tension=20e3, terms=(40, 6), guides=(sb.Guide(0.5, "springs", stiffness=k, length=0.01),))
               .modes(2).frequencies_rad_s for k in (1e9, 1e10, 1e11, 1e12)]
    steps = [np.abs(b / a - 1).max() for a, b in zip(springs, springs[1:])]
    assert steps[2] < steps[1] < steps[0]
    assert np.all(springs[-1] > f[:2])


def test_guide_constraints_that_remove_everything_are_an_error():
    with pytest.raises(sb.StudyError, match="no degrees of freedom"):
        plate(terms=(3, 2), basis="sine", guides=(sb.Guide(0.2), sb.Guide(0.5), sb.Guide(0.7), sb.Guide(0.9)))


def test_tensioning_parameter_is_affine_and_raises_torsion():
    """Roll tensioning puts more tension at the edges, which stiffens the
    twisting mode (the rotation across the width) more than the bending one."""
    m = plate(terms=(16, 8))
    ds = m.sweep("stress.tensioning", np.linspace(0.0, 4e4, 5), count=2)
    f = ds["frequency"].values
    direct = plate(terms=(16, 8), stress=sb.Stress(tensioning=4e4)).modes(2).frequencies_rad_s
    assert np.allclose(f[-1], direct, rtol=1e-12)
    rise = f[-1] / f[0]
    assert rise[1] > rise[0] > 0.99


def test_cutting_edge_follower_is_circulatory():
    load = sb.Load("follower", 200.0, region=(0.3, 0.7), edge="cutting", components="lateral")
    m = plate(loads=(load,), terms=(12, 6))
    K = m.at().stiffness
    assert np.abs(K - K.T).max() > 1e-6 * np.abs(K).max()


def test_plate_points_need_pairs():
    with pytest.raises(sb.StudyError, match=r"needs \[x, y\]"):
        plate(loads=(sb.Load("spring", 1.0, at=0.3),))
    with pytest.raises(sb.StudyError, match=r"load.at\[1\] = 0.3"):
        plate(loads=(sb.Load("spring", 1.0, at=(0.3, 0.3)),))


@pytest.mark.parametrize("aspect", [1.0, 2.0, 3.0, 4.0])
@pytest.mark.parametrize("tension_per_width", [0.0, 1.6e5])
def test_stationary_plate_against_levy(aspect, tension_per_width):
    """SS-F-SS-F plates, l / b = 1..4, untensioned and under uniform N_x: the
    first 6 frequencies against the exact Levy solution (tests/levy.py)."""
    import levy

    span, width, h = 1.0, 1.0 / aspect, 1.5e-3
    blade = sb.Blade(model="plate", span=span, width=width, thickness=h)
    m = plate(blade, tension=tension_per_width * width, terms=(30, 16))
    exact = levy.levy_frequencies(span, width, h, tension_per_width=tension_per_width, count=6)
    assert np.abs(m.modes(6).frequencies_rad_s / exact - 1).max() < 1e-5


def test_divergence_speed_against_levy():
    """With free edges (nu = 0.3) the divergence speed is
    c_cr^2 = N_x / (rho h) + (omega_0 l / pi)^2, omega_0 the lowest Levy
    frequency (m = 1) of the untensioned plate: at zero frequency the
    gyroscopic terms vanish and speed only lowers the tension."""
    import levy

    omega0 = min(mode.omega for mode in levy.levy_modes(1.0, 0.25, 1.5e-3, count=6) if mode.m == 1)
    expected = math.sqrt(40e3 / 0.25 / RHO_H + (omega0 * 1.0 / math.pi) ** 2)
    assert plate(terms=(20, 10)).critical_speed() == pytest.approx(expected, rel=1e-8)


def test_moving_tensioned_plate_against_finite_elements():
    """A moving plate with a parabolic roll-tensioning profile (no closed form)
    against the independent Argyris finite-element model (tests/fem_plate.py):
    first 6 frequencies at 0, 30 and 50 m/s, fixed wheels."""
    import fem_plate

    tension, tensioning = 40e3, 3e4
    m = plate(tension=tension, terms=(24, 10), stress=sb.Stress(tensioning=tensioning))
    stress = fem_plate.combined_stress(fem_plate.uniform_strain(tension, 0.25),
                                       fem_plate.roll_tensioning(tensioning, 0.25))
    speeds = [0.0, 30.0, 50.0]
    fe = fem_plate.moving_plate_frequency_sweep(1.0, 0.25, 1.5e-3, speeds=speeds, stress=stress, count=6)
    for c, reference in zip(speeds, fe):
        ritz = m.modes(6, speed=c).frequencies_rad_s
        assert np.abs(ritz / reference - 1).max() < 1e-6, c


def test_measured_tensioning_profile_must_be_self_equilibrated(tmp_path):
    from sawblade.cli import main

    base = {"blade": {"model": "plate", "span": 1.0, "width": 0.25, "thickness": 1.5e-3},
            "operation": {"tension": 40e3}, "discretisation": {"terms": [12, 6]}}
    # zero net force and moment: a symmetric profile with a + 2 c + d = 0
    good = [[0.0, 2e4], [0.0625, -5e3], [0.125, -1e4], [0.1875, -5e3], [0.25, 2e4]]
    m = sb.parse_study(dict(base, stress={"profile": good})).model()
    bare = sb.parse_study(base).model()
    rise = m.modes(2).frequencies_rad_s / bare.modes(2).frequencies_rad_s
    assert rise[1] > rise[0]  # edge tension stiffens the twisting mode most
    bad = tmp_path / "bad.toml"
    bad.write_text("""
[blade]
model = "plate"
span = 1.0
width = 0.25
thickness = 1.5e-3
[operation]
tension = 40e3
[discretisation]
terms = [12, 6]
[stress]
profile = [[0.0, 2e4], [0.25, 1e4]]
""")
    assert main(["modes", str(bad)]) == 2


def test_multispan_cutting_loads_stay_on_the_cutting_span():
    blade = sb.Blade(model="plate", span=2.0, width=0.25, thickness=1.5e-3)
    guides = (sb.Guide(0.6), sb.Guide(1.4))
    with pytest.raises(sb.StudyError, match=r"cutting span between the guides, \[0.6, 1.4\]"):
        PlateSystem(blade, sb.Operation(tension=37.5e3), (sb.Load("follower", 1e3, region=(0.5, 1.0), edge="cutting"),),
                    discretisation=sb.Discretisation(terms=(20, 4)), guides=guides)


def test_plate_through_the_command_line(tmp_path, capsys):
    import json

    from sawblade.cli import main

    path = tmp_path / "plate.toml"
    path.write_text("""
[blade]
model = "plate"
span = 0.8
width = "250 mm"
thickness = "1.5 mm"
[operation]
tension = "37.5 kN"
speed = 40.0
eta = 0.0
[stress]
tensioning = 2e4
[discretisation]
terms = [12, 6]
[[load]]
kind = "follower"
value = 500.0
edge = "cutting"
region = [0.2, 0.6]
[[actuator]]
at = [0.3, 0.0]
[[sensor]]
at = [0.3, 0.0]
""")
    assert main(["modes", str(path), "--json", "--error-estimate"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["frequencies_hz"]) == 6 and max(data["error_estimate"]) < 1e-2
    assert main(["sweep", str(path), "--over", "stress.tensioning=0:4e4:5", "--json"]) == 0
    sweep = json.loads(capsys.readouterr().out)
    assert np.array(sweep["frequencies_rad_s"]).shape == (5, 6)
    assert main(["converge", str(path), "--terms", "6:12:6", "--json", "--modes", "3"]) == 0
    assert main(["plant", str(path), "--json"]) == 0
    plant = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert np.array(plant["A"]).shape == (144, 144)
