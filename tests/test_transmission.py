"""Compliant ball-screw transmissions: the motor side is a state, the spring carries the force."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pusupu.actuators import Transmission, TransmissionSpec
from pusupu.description.robot import Robot
from pusupu.simulation import SimulationSettings, build_scenario, simulate
from pusupu.simulation.engines.python import ClosedLoop


def _stiff(robot, stiffness: float, damping: float = 0.0) -> Robot:
    p = robot.params
    motor = dataclasses.replace(p.motor, screw_stiffness=stiffness, screw_damping=damping)
    return Robot.from_params(dataclasses.replace(p, motor=motor))


def test_slider_gain_tends_to_the_rigid_drive(robot):
    """For k -> infinity the slider's G_s is m_r / dt + G: the rotor back in the armature."""
    m_r, dt = robot.params.motor.reflected_inertia, 1e-3
    gain = np.array([2.4e5, 2.4e5, 2.4e5, 2.4e5, 2.4e5, 10.0])
    rigid = m_r / dt + gain
    errors = []
    for k in (1e9, 1e12, 1e15):
        g_s = TransmissionSpec(k, 0.0, m_r, dt).slider_gain(gain)
        errors.append(np.abs(g_s / rigid - 1.0).max())
        # G_s = rigid h / (rigid + h), h = k dt: the relative gap is rigid / (rigid + h).
        assert g_s == pytest.approx(rigid * (k * dt) / (rigid + k * dt), rel=1e-12)
    assert errors[0] > 0.1 and errors[1] < 1e-3 and errors[2] < 1e-6  # 1e3 per 1e3 in k


def test_step_equations_hold(robot):
    """After a step, F_s = k (x_m+ - s+) + c (u+ - v+) and m_r (u+ - u)/dt = F_em - F_s."""
    spec = TransmissionSpec(6e7, 2.4e3, robot.params.motor.reflected_inertia, 1e-3)
    rng = np.random.default_rng(0)
    s0, forces = rng.normal(size=6) * 1e-3, rng.normal(size=6) * 100
    tr = Transmission(spec, s0, forces)
    tr.rate = rng.normal(size=6) * 1e-2
    x0, u0 = tr.position.copy(), tr.rate.copy()
    f0, gain = rng.normal(size=6) * 200, np.full(6, 2.4e5)
    f0_s, g_s = tr.prepare(f0, gain, s0)
    v_new = rng.normal(size=6) * 1e-2
    u_new, screw = tr.commit(v_new)
    s_new = s0 + spec.dt * v_new
    assert screw == pytest.approx(f0_s - g_s * v_new, rel=1e-12, abs=1e-9)
    spring = spec.stiffness * (tr.position - s_new) + spec.damping * (u_new - v_new)
    assert screw == pytest.approx(spring, rel=1e-9, abs=1e-6)
    f_em = f0 - gain * u_new
    assert spec.rotor_mass * (u_new - u0) / spec.dt == pytest.approx(f_em - screw, abs=1e-6)
    assert tr.position == pytest.approx(x0 + spec.dt * u_new, abs=1e-15)


def test_stiff_transmission_reproduces_the_rigid_run(robot):
    """With k = 1e12 N/m the compliant loop gives the rigid loop's forces to 1e-3 N."""
    s = SimulationSettings(controller="force-pi", duration=0.5)
    rigid = simulate(robot, s, engine="python")
    stiff = simulate(robot, dataclasses.replace(s, compliance=True),
                     plant_robot=_stiff(robot, 1e12))
    assert np.abs(stiff.forces_actual - rigid.forces_actual).max() < 1e-3
    assert np.abs(stiff.sliders - rigid.sliders).max() < 1e-8


def test_held_springs_deflect_by_force_over_stiffness(robot):
    """Holding at rest, each motor side sits F / k above its slider (the semi-closed loop)."""
    sc = build_scenario(robot, SimulationSettings(controller="force-pi", trajectory="hold",
                                                  duration=0.5, compliance=True))
    loop = ClosedLoop(sc)
    while loop.k < sc.n_steps:
        loop.step()
    out = loop.output()
    k = robot.params.motor.screw_stiffness
    deflection = loop._tr.position - loop.plant.sliders()
    assert deflection == pytest.approx(out.forces[-1] / k, rel=1e-3)
    assert np.abs(deflection).max() > 1e-6  # micrometres: the effect is resolved


def test_compliance_changes_the_nominal_run_little(robot):
    """On the nominal plant the 6e7 N/m screws move E by < 2 % and the sliders by < 10 um."""
    s = SimulationSettings(controller="force-pi", duration=2.0)
    rigid = simulate(robot, s, engine="python")
    soft = simulate(robot, dataclasses.replace(s, compliance=True))
    e_rigid = np.abs(rigid.forces_actual - rigid.forces_theory).mean(axis=0)
    e_soft = np.abs(soft.forces_actual - soft.forces_theory).mean(axis=0)
    assert e_soft == pytest.approx(e_rigid, rel=0.02)
    assert 0.0 < np.abs(soft.sliders - rigid.sliders).max() < 1e-5
