"""The cell as the commissioning routine drives it (sim/commission_cell.py): the drives'
position loop follows its moves, a guarded move stops at the first touch, the logs are
what a cell's sensors give, and gravity in the sensor frame."""

import numpy as np
import pytest

from afp_drake.planning.kinematics import Q_SEED_TOOL_DOWN
from afp_drake.sim.commission_cell import CommissionCell, Samples
from afp_drake.sim.presets import preset
from afp_drake.sim.scenario import plan_scenario, prepare_run


def test_samples_between_two_times_inclusive():
    t = np.arange(6) * 0.1
    rows = np.arange(6)[:, None] * np.ones((1, 6))
    s = Samples(t, rows, rows + 1, rows + 2, rows + 3)
    part = s.between(0.1, 0.3)
    np.testing.assert_array_equal(part.t, t[1:4])
    np.testing.assert_array_equal(part.q[:, 0], [1, 2, 3])
    np.testing.assert_array_equal(part.v[:, 0], [2, 3, 4])
    np.testing.assert_array_equal(part.tau[:, 0], [3, 4, 5])
    np.testing.assert_array_equal(part.wrench_S[:, 0], [4, 5, 6])
    near = s.between(0.1 + 5e-10, 0.3 - 5e-10)  # within rounding of the times: kept
    assert len(near.t) == 3
    assert len(s.between(0.1 + 1e-8, 0.3 - 1e-8).t) == 1


@pytest.fixture
def rig():
    config = preset("II", 3, "pid")
    run = prepare_run(config)
    return CommissionCell(config, run.part_mesh, Q_SEED_TOOL_DOWN, config.commission), config


def test_a_move_ends_where_it_was_commanded(rig):
    rig, _ = rig
    q_to = Q_SEED_TOOL_DOWN + np.array([0.1, -0.05, 0.05, 0.1, -0.1, 0.2])
    assert rig.time == 0.0
    np.testing.assert_array_equal(rig.q_commanded(), Q_SEED_TOOL_DOWN)
    rig.move_to(q_to, 1.0)
    assert rig.time == pytest.approx(1.0)
    np.testing.assert_array_equal(rig.q_commanded(), q_to)
    rig.hold(0.5)
    assert rig.time == pytest.approx(1.5)
    assert np.abs(rig.q_measured() - q_to).max() < 2e-3  # a stiff drive loop, gravity fed
    s = rig.samples()
    assert len(s.t) == pytest.approx(1.5 / rig.time_step + 1, abs=1)
    assert s.q.shape == s.v.shape == s.tau.shape == s.wrench_S.shape == (len(s.t), 6)
    np.testing.assert_allclose(s.q[0], Q_SEED_TOOL_DOWN, atol=1e-12)
    np.testing.assert_allclose(s.q[-1], rig.q_measured(), atol=1e-6)
    assert np.abs(s.v[-1]).max() < 0.01  # at rest after the hold
    # the path follows a cubic: halfway it is halfway, at rest at both ends
    half = s.between(0.5, 0.5)
    np.testing.assert_allclose(half.q[0], 0.5 * (Q_SEED_TOOL_DOWN + q_to), atol=5e-3)


def test_a_joint_path_is_followed_to_its_end(rig):
    rig, _ = rig
    times = np.array([0.0, 0.5, 1.0])
    q = np.array([Q_SEED_TOOL_DOWN, Q_SEED_TOOL_DOWN + 0.05, Q_SEED_TOOL_DOWN + 0.1])
    v = np.array([np.zeros(6), np.full(6, 0.1), np.zeros(6)])
    rig.follow(times, q, v)
    assert rig.time == pytest.approx(1.0)
    np.testing.assert_array_equal(rig.q_commanded(), q[-1])
    rig.hold(0.3)
    assert np.abs(rig.q_measured() - q[-1]).max() < 2e-3


def test_a_guarded_move_in_free_air_goes_all_the_way(rig):
    rig, _ = rig
    q_to = Q_SEED_TOOL_DOWN + 0.05
    assert rig.guarded_move(q_to, 0.5, threshold=50.0) is False
    assert rig.time == pytest.approx(0.5)
    np.testing.assert_allclose(rig.q_commanded(), q_to, atol=1e-12)


def test_a_guarded_move_stops_where_the_force_read_first_exceeds_the_threshold(rig):
    rig, _ = rig
    q_to = Q_SEED_TOOL_DOWN + 0.1
    seen = []

    def force_of(t, q, w):  # a reading that crosses 1 N at t = 0.3 s
        seen.append((t, q.copy(), w.copy()))
        return t / 0.3

    assert rig.guarded_move(q_to, 1.0, threshold=1.0, force_of=force_of) is True
    assert rig.time == pytest.approx(0.3, abs=2 * rig.time_step)
    s = min(max(rig.time / 1.0, 0.0), 1.0)
    np.testing.assert_allclose(rig.q_commanded(), Q_SEED_TOOL_DOWN + s * 0.1, atol=1e-12)
    assert len(seen[-1][1]) == 6 and len(seen[-1][2]) == 6
    rig.hold(0.3)  # stopped: q_d holds there
    assert np.abs(rig.q_measured() - rig.q_commanded()).max() < 3e-3
    assert rig.guarded_move(rig.q_commanded(), 0.2, threshold=1e9) is False  # no monitor left


def test_a_guarded_move_onto_the_part_stops_at_the_touch():
    config = preset("II", 3, "pid")
    run = prepare_run(config)
    from pydrake.systems.framework import DiagramBuilder

    from afp_drake.cell.plant import add_afp_cell

    plan = plan_scenario(add_afp_cell(DiagramBuilder(), config.cell, run.part_mesh), config)
    traj = plan.trajectory
    course = traj.reference.course_segments()[0]
    q_on = traj.q_d.value(course.t0).ravel()  # on the course, at the compression
    q_above = traj.q_d.value(course.t0 - 1.2).ravel()  # in the touch-down, above it
    rig = CommissionCell(config, run.part_mesh, q_above, config.commission)
    rig.hold(0.3)
    bias = np.linalg.norm(rig.samples().wrench_S[-1, :3])
    touched = rig.guarded_move(q_on + (q_on - q_above), 3.0, threshold=bias + 3.0)
    assert touched and rig.time < 0.3 + 3.0
    w = rig.samples().wrench_S[-1, :3]
    assert np.linalg.norm(w) > bias + 3.0


def test_gravity_in_the_sensor_frame_from_the_encoders(rig):
    rig, _ = rig
    g = rig.sensor_gravity_S(Q_SEED_TOOL_DOWN)
    assert np.linalg.norm(g) == pytest.approx(9.81, abs=1e-6)
    plant = rig.cell.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, Q_SEED_TOOL_DOWN)
    R_WS = rig.cell.sensor_frame.CalcPoseInWorld(ctx).rotation().matrix()
    np.testing.assert_allclose(g, R_WS.T @ [0.0, 0.0, -9.81], atol=1e-9)
    other = rig.sensor_gravity_S(Q_SEED_TOOL_DOWN + 0.3)
    assert not np.allclose(other, g)


def test_the_cells_own_friction_is_in_the_plant_only_when_on():
    config = preset("II", 3, "pid")
    run = prepare_run(config)
    plain = CommissionCell(config, run.part_mesh, Q_SEED_TOOL_DOWN, config.commission)
    names = {s.get_name() for s in plain.diagram.GetSystems()}
    assert "joint_friction" not in names and {"drive_pid", "gravity_compensation"} <= names
    config.cell.joint_friction.coulomb = [3.0] * 6
    rough = CommissionCell(config, run.part_mesh, Q_SEED_TOOL_DOWN, config.commission)
    assert "joint_friction" in {s.get_name() for s in rough.diagram.GetSystems()}
    q_to = Q_SEED_TOOL_DOWN + 0.1
    plain.move_to(q_to, 0.5)
    rough.move_to(q_to, 0.5)
    # the drives push against the friction: more torque on the same move
    tau_plain = np.abs(plain.samples().between(0.1, 0.4).tau - 0).mean()
    tau_rough = np.abs(rough.samples().between(0.1, 0.4).tau).mean()
    assert tau_rough > tau_plain + 0.5
