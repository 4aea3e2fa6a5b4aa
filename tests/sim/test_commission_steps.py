"""Commissioning's steps one at a time, on quick settings (sim/commission.py): the tool
load from six poses and the joint friction from three speeds identify a cell unlike the
defaults; the poses and moves planned; the report and what a run takes from it; the
errors against the truth in closed form. The whole routine at its defaults, registration
included, is tests/sim/test_commission.py."""

import numpy as np
import pytest

from afp_drake.cell.config import IdentifiedCell
from afp_drake.errors import AfpInputError
from afp_drake.sim import commission as cm
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values
from afp_drake.sim.scenario import prepare_run

ONLY_LOAD = {
    "commission.part_registration": False,
    "commission.joint_friction": False,
    "commission.load_poses": 6,
}
ONLY_FRICTION = {
    "commission.tool_load": False,
    "commission.part_registration": False,
    "commission.friction_speeds": [0.1, 0.25, 0.4],
}
LOAD = {
    "cell.payload.mass": 0.23,
    "cell.payload.p_HPcm": [-0.015, 0.01, 0.05],
    "ft_sensor.bias_force": [0.12, -0.15, 0.3],
}
FRICTION = {
    "cell.joint_friction.coulomb": [4.0, 6.0, 3.0, 5.0, 1.5, 1.0],
    "cell.joint_damping": [20.0, 10.0, 15.0, 12.0, 5.5, 3.5],
}


def _config(values):
    return with_values(preset("II", 3, "pid-nn"), values, "test")


def test_the_tool_load_from_six_poses():
    result = cm.commission(_config(LOAD | ONLY_LOAD))
    e, ident = result.report["errors"], result.identified
    assert result.steps == result.report["steps"] == ["tool_load"]
    assert abs(e["tool_mass_kg"]) <= 0.005 and e["tool_com_m"] <= 0.005
    assert e["ft_force_offset_n"] <= 0.03
    assert ident.tool_mass == pytest.approx(e["true_tool_mass_kg"], abs=0.005)
    # the head (0.90 kg) and the roller (0.10 kg) beyond the sensor (models/afp_head.urdf)
    assert e["true_tool_mass_kg"] == pytest.approx(0.90 + 0.10 + 0.23)
    np.testing.assert_allclose(ident.ft_force_offset, LOAD["ft_sensor.bias_force"], atol=0.03)
    load = result.report["tool_load"]
    assert load["poses"] == 6 and 1 <= load["condition_number"] < 100
    assert load["residual_rms_force_n"] < 0.05 and load["sigma_mass_kg"] < 0.005
    assert 6 * 2.0 <= load["sim_time_s"] <= 6 * 2.0 + 0.1  # each pose: move 1.2 s, hold 0.8 s
    assert result.sim_time_s == result.report["sim_time_s"] > load["sim_time_s"]
    assert result.wall_time_s == result.report["wall_time_s"] > 0
    assert not ident.friction_coulomb and result.friction_feedforward is False
    assert result.report["identified"]["tool_mass"] == ident.tool_mass
    applied = result.applied(_config(LOAD | ONLY_LOAD))
    assert applied.cell.identified == ident
    assert applied.controller.friction_feedforward is False
    assert "friction_coulomb_nm" not in e


def test_the_joint_friction_from_three_speeds():
    config = _config(FRICTION | ONLY_FRICTION)
    result = cm.commission(config)
    ident, e = result.identified, result.report["errors"]
    assert result.steps == ["joint_friction"]
    np.testing.assert_allclose(
        ident.friction_coulomb, FRICTION["cell.joint_friction.coulomb"], rtol=0.15
    )
    np.testing.assert_allclose(ident.friction_viscous, FRICTION["cell.joint_damping"], rtol=0.15)
    np.testing.assert_allclose(
        e["friction_coulomb_nm"],
        np.subtract(ident.friction_coulomb, FRICTION["cell.joint_friction.coulomb"]),
    )
    assert e["friction_true_viscous"] == FRICTION["cell.joint_damping"]
    friction = result.report["joint_friction"]
    assert friction["speeds_rad_s"] == [0.1, 0.25, 0.4]
    assert len(friction["residual_rms_nm"]) == 6
    assert not IdentifiedCell().has_tool() and ident.tool_mass == 0.0  # not redone
    assert result.friction_feedforward is True
    applied = result.applied(config)
    assert applied.controller.friction_feedforward is True
    off = _config(FRICTION | ONLY_FRICTION | {"commission.friction_feedforward": False})
    assert cm.commission(off).friction_feedforward is False


def test_every_step_off_is_refused():
    steps = {
        "commission.tool_load": False,
        "commission.part_registration": False,
        "commission.joint_friction": False,
    }
    with pytest.raises(AfpInputError) as e:
        cm.commission(_config(steps))
    assert str(e.value) == (
        "commission: every step is off (commission.tool_load, part_registration, joint_friction)"
    )


def test_the_nominal_cell_has_none_of_the_disturbances():
    config = _config(
        LOAD
        | FRICTION
        | {
            "cell.part.pose_error.dp_W": [0.001, 0.0, 0.0],
            "cell.identified.tool_mass": 1.1,
            "cell.identified.p_SToolcm": [0.0, 0.0, 0.05],
        }
    )
    nominal = cm.nominal_cell(config.cell)
    assert nominal.payload.mass == 0.0 and not nominal.joint_friction.enabled()
    assert nominal.part.pose_error.is_zero() and nominal.identified == IdentifiedCell()
    assert nominal.part.stl == config.cell.part.stl
    assert nominal.joint_damping == config.cell.joint_damping
    assert config.cell.payload.mass == 0.23  # the run's own config is left alone


def test_a_trapezoidal_move_ramps_cruises_and_stops():
    v, cruise = 0.2, 0.5
    t, pos, vel = cm._trapezoid(v, cruise, knots=61)
    T = 2 * cm.RAMP_S + cruise
    assert t[0] == 0.0 and t[-1] == pytest.approx(T) and len(t) == 61
    assert vel[0] == 0.0 and vel[-1] == pytest.approx(0.0, abs=1e-12)
    assert pos[-1] == pytest.approx(v * (cruise + cm.RAMP_S))  # the area under the speed
    mid = np.abs(t - T / 2).argmin()
    assert vel[mid] == v
    k = (t > 0.05) & (t < cm.RAMP_S)
    np.testing.assert_allclose(vel[k], v * t[k] / cm.RAMP_S)
    np.testing.assert_allclose(pos[k], 0.5 * v / cm.RAMP_S * t[k] ** 2)
    np.testing.assert_allclose(np.gradient(pos, t)[5:-5], vel[5:-5], atol=0.02 * v)
    assert len(cm._trapezoid(v, cruise)[0]) == 60


@pytest.fixture
def planner():
    return cm._Planner(prepare_run(preset("II", 3, "pid-nn")))


def test_the_load_poses_turn_the_wrist_in_free_air(planner):
    c = preset().commission
    poses = planner.load_poses(c)
    assert len(poses) == c.load_poses
    np.testing.assert_array_equal(poses[0], poses[-1])
    np.testing.assert_array_equal(poses[0], planner.q_air)
    for q in poses:
        np.testing.assert_array_equal(q[:3], planner.q_air[:3])  # only the wrist turns
        assert planner.clearance(q) >= c.clearance
        assert np.all(q >= planner.lower) and np.all(q <= planner.upper)
    turned = poses[1] - planner.q_air
    assert np.abs(turned[3]) > 0 and np.all(turned[4:] == 0)
    assert len({tuple(np.round(q, 9)) for q in poses}) == c.load_poses - 1
    far = with_values(preset(), {"commission.clearance": 5.0}).commission
    with pytest.raises(
        AfpInputError, match="a load pose keeps less than commission.clearance = 5 m"
    ):
        planner.load_poses(far)


def test_the_air_pose_is_above_the_runs_start(planner):
    plant, ctx = planner.cell.plant, planner.cell.plant.CreateDefaultContext()
    plant.SetPositions(ctx, planner.q_start)
    z0 = planner.cell.contact_frame.CalcPoseInWorld(ctx).translation()
    plant.SetPositions(ctx, planner.q_air)
    z1 = planner.cell.contact_frame.CalcPoseInWorld(ctx).translation()
    np.testing.assert_allclose(z1 - z0, [0.0, 0.0, preset().commission.air_height], atol=1e-6)
    assert planner.clearance(planner.q_air) > planner.clearance(planner.q_start)
    high = with_values(
        preset(), {"commission.air_height": 0.5, "scenario.initial_offset": [0, 0, 0.3]}
    )
    with pytest.raises(AfpInputError, match="commission.air_height = 0.5 m: the tool pose above"):
        cm._Planner(prepare_run(high))


def test_the_friction_moves_keep_away_from_the_part(planner):
    c = preset().commission
    signs = planner.friction_direction(c.friction_travel, c)
    assert set(np.abs(signs)) == {1.0}
    best = min(planner.clearance(planner.q_air + f * c.friction_travel * signs) for f in (0.5, 1.0))
    assert best >= c.clearance
    for flipped in (signs * np.array([-1, 1, 1, 1, 1, 1]), -signs):
        q = planner.q_air + c.friction_travel * flipped
        if np.all(q >= planner.lower) and np.all(q <= planner.upper):
            other = min(
                planner.clearance(planner.q_air + f * c.friction_travel * flipped)
                for f in (0.5, 1.0)
            )
            assert other <= best
    with pytest.raises(
        AfpInputError, match="leaves a joint's limits; lower commission.friction_travel"
    ):
        planner.friction_direction(10.0, c)
    tight = with_values(preset(), {"commission.clearance": 2.0}).commission
    with pytest.raises(
        AfpInputError, match=r"come within \d+ mm of the part \(commission.clearance = 2 m\)"
    ):
        planner.friction_direction(c.friction_travel, tight)


def test_the_errors_against_the_truth_in_closed_form():
    config = _config(LOAD | FRICTION | {"ft_sensor.bias_drift": [0.002, 0.0, -0.004]})
    run = prepare_run(config)
    from pydrake.systems.framework import DiagramBuilder

    from afp_drake.cell.plant import add_afp_cell

    cell = add_afp_cell(DiagramBuilder(), config.cell, run.part_mesh)
    m0, c0 = cm._nominal_tool(cell)
    true_mass = m0 + 0.23
    true_com = (m0 * c0 + 0.23 * np.array([-0.015, 0.01, 0.05])) / true_mass
    ident = IdentifiedCell(
        tool_mass=true_mass + 0.004,
        p_SToolcm=(true_com + [0.0, 0.003, 0.004]).tolist(),
        ft_force_offset=[0.12, -0.15, 0.25],
        ft_force_drift=[0.002, 0.001, -0.004],
        ft_torque_offset=[0.0, -0.02, 0.01],
        friction_coulomb=[4.4, 6.0, 3.0, 5.0, 1.5, 0.9],
        friction_viscous=[22.0, 10.0, 15.0, 12.0, 5.5, 3.5],
        friction_static=[4.4, 6.0, 3.0, 5.0, 1.5, 0.9],
        friction_stribeck_velocity=[0.05] * 6,
    )
    e = cm.truth_errors(config, cell, ident)
    assert e["tool_mass_kg"] == pytest.approx(0.004)
    assert e["tool_com_m"] == pytest.approx(0.005)
    assert e["ft_force_offset_n"] == pytest.approx(0.05)
    assert e["ft_force_drift_n_s"] == pytest.approx(0.001)
    assert e["ft_torque_offset_nm"] == pytest.approx(0.02)
    np.testing.assert_allclose(e["friction_coulomb_nm"], [0.4, 0, 0, 0, 0, -0.1], atol=1e-12)
    np.testing.assert_allclose(e["friction_coulomb_rel"], [0.1, 0, 0, 0, 0, 0.1], atol=1e-12)
    np.testing.assert_allclose(e["friction_viscous_rel"], [0.1, 0, 0, 0, 0, 0], atol=1e-12)
    assert e["true_tool_mass_kg"] == pytest.approx(true_mass)
    np.testing.assert_allclose(e["true_tool_com_m"], true_com)
    plain = preset()
    cell = add_afp_cell(DiagramBuilder(), plain.cell, prepare_run(plain).part_mesh)
    none = cm.truth_errors(plain, cell, IdentifiedCell())
    assert set(none) == {"true_tool_mass_kg", "true_tool_com_m"}
    assert none["true_tool_mass_kg"] == pytest.approx(m0)
    frictionless = cm.truth_errors(
        plain, cell, IdentifiedCell(friction_coulomb=[1.0] * 6, friction_viscous=[1.0] * 6)
    )
    assert np.isnan(frictionless["friction_coulomb_rel"]).all()  # no true Coulomb friction
    # the URDF's joint damping (models/lwa4p.urdf), the cell's viscous friction
    assert frictionless["friction_true_viscous"] == [15.7, 13.9, 17.9, 13.6, 4.5, 4.7]
