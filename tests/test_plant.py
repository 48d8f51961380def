"""Actuators, sensors and plants."""

import math

import control as ct
import numpy as np
import pytest

import sawblade as sb
from sawblade.plant import generalized_plant, plant
from sawblade.transducers import electromagnet_force, linearise_electromagnet

BEAM = sb.Blade(model="beam", span=0.9, width=0.03, thickness=0.9e-3)
OP = sb.Operation(tension=300.0, speed=20.0, eta=1.0)


@pytest.mark.parametrize("arrangement", ["differential", "single"])
def test_electromagnet_linearisation_against_finite_differences(arrangement):
    km, i0, g0 = 2e-5, 1.5, 1.2e-3
    k_i, k_w = linearise_electromagnet(km, i0, g0, arrangement)
    h_i, h_w = 1e-6, 1e-9
    fd_i = (electromagnet_force(h_i, 0.0, km, i0, g0, arrangement)
            - electromagnet_force(-h_i, 0.0, km, i0, g0, arrangement)) / (2 * h_i)
    fd_w = (electromagnet_force(0.0, h_w, km, i0, g0, arrangement)
            - electromagnet_force(0.0, -h_w, km, i0, g0, arrangement)) / (2 * h_w)
    assert k_i == pytest.approx(fd_i, rel=1e-7)
    assert k_w == pytest.approx(fd_w, rel=1e-7)
    if arrangement == "differential":
        assert k_i == pytest.approx(4 * km * i0 / g0**2) and k_w == pytest.approx(4 * km * i0**2 / g0**3)
        assert electromagnet_force(0.0, 0.0, km, i0, g0) == 0.0


def model(actuator, sensor=None, speed=20.0):
    return sb.build_model(BEAM, sb.Operation(tension=300.0, speed=speed, eta=1.0),
                          actuators=[actuator], sensors=[sensor or sb.Sensor(0.3)],
                          discretisation=sb.Discretisation(terms=16))


def test_force_plant_equals_the_structure():
    m = model(sb.Actuator(0.3))
    P = plant(m)
    assert np.allclose(P.A, m.state_space().A) and P.nstates == 32


def test_electromagnet_negative_stiffness_lowers_frequencies_and_can_diverge():
    weak = sb.Actuator(0.3, "electromagnet", force_constant=1e-6, bias_current=1.0, gap=1e-3)
    strong = sb.Actuator(0.3, "electromagnet", force_constant=1e-4, bias_current=2.0, gap=1e-3)
    f0 = model(sb.Actuator(0.3)).modes(1).frequencies_rad_s[0]
    f1 = model(weak).modes(1).frequencies_rad_s[0]
    assert f1 < f0
    assert not model(strong).modes(2).stable  # open-loop unstable: needs feedback
    _, k_w = linearise_electromagnet(1e-6, 1.0, 1e-3)
    K = model(weak).at().stiffness - model(sb.Actuator(0.3)).at().stiffness
    b = model(weak).input_matrix[:, 0]
    assert np.allclose(K, -k_w * np.outer(b, b))


def test_current_driver_and_sensor_bandwidths():
    act = sb.Actuator(0.3, "electromagnet", force_constant=1e-6, bias_current=1.0, gap=1e-3, bandwidth=2e4)
    sen = sb.Sensor(0.3, gain=100.0, bandwidth=3e4)
    m = model(act, sen)
    P = plant(m)
    assert P.nstates == 34
    k_i, _ = linearise_electromagnet(1e-6, 1.0, 1e-3)
    # DC gain: force k_i per ampere, through the structure's static compliance, times the sensor gain
    static = m.frequency_response([0.0])[0, 0, 0].real
    assert ct.dcgain(P) == pytest.approx(k_i * static * 100.0, rel=1e-9)
    poles = P.poles()
    assert np.min(np.abs(poles + 2e4)) < 1e-6 * 2e4 and np.min(np.abs(poles + 3e4)) < 1e-6 * 3e4


def test_voltage_driven_coil_has_back_emf():
    act = sb.Actuator(0.3, "electromagnet", force_constant=1e-7, bias_current=1.0, gap=1e-3, drive="voltage",
                      inductance=5e-3, resistance=2.0)
    P = plant(model(act))
    assert P.nstates == 33
    # the coil couples to the blade velocity: electrical (back-EMF) damping
    poles = P.poles()
    assert np.all(poles.real < 1e-9 * np.abs(poles))
    undamped = plant(model(sb.Actuator(0.3))).poles()
    assert np.sum(poles.real < -1e-3) > np.sum(undamped.real < -1e-3)


def test_second_order_actuator_matches_its_transfer_function():
    act = sb.Actuator(0.3, "second_order", natural_frequency=2000.0, damping_ratio=0.5)
    m = model(act)
    P = plant(m)
    w = np.array([50.0, 500.0, 5000.0])
    structure = m.frequency_response(w)[:, 0, 0]
    actuator = 2000.0**2 / (-(w**2) + 2j * 0.5 * 2000.0 * w + 2000.0**2)
    assert np.allclose([P(1j * x) for x in w], structure * actuator, rtol=1e-9)


def test_generalized_plant_partition_and_energy():
    m = model(sb.Actuator(0.3), sb.Sensor(0.3, noise=1e-12))
    G = generalized_plant(m, disturbances=[0.45], performance=[0.1, 0.45], control_weight=1e-3, energy=True)
    P = G.system
    assert G.exogenous == 2 and G.controls == 1 and G.measurements == 1
    assert G.performance == 2 + 32 + 1
    assert P.ninputs == 3 and P.noutputs == G.performance + 1
    # from the control input, the measurement channel is the plant itself
    assert np.allclose(P(300j)[-1, -1], plant(m)(300j))
    assert P.D[-1, 1] == pytest.approx(1e-6)  # sqrt of the noise intensity
