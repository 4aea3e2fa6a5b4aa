"""Inverse kinematics of the contact frame, against forward kinematics: the Drake program
and the damped least squares each reach a pose made by FK from a known q, to their
tolerances and within the limits; out of reach is said, and how far; the fallback; the
rotation's log map against scipy; dexterity and the joint margin in closed form."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial.transform import Rotation

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.planning import ik as ikm
from afp_drake.planning.kinematics import JOINT_LIMIT_MARGIN, Q_SEED_TOOL_DOWN

Q_TRUE = np.array([0.3, 0.6, 1.4, -0.2, 0.9, 0.5])


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def cell():
    return add_afp_cell(DiagramBuilder(), CellConfig())


def fk(cell, q):
    ctx = cell.plant.CreateDefaultContext()
    cell.plant.SetPositions(ctx, q)
    return cell.plant.CalcRelativeTransform(ctx, cell.plant.world_frame(), cell.contact_frame)


def pose_error(X, Y):
    dp = np.linalg.norm(X.translation() - Y.translation())
    dR = X.rotation().matrix().T @ Y.rotation().matrix()
    return dp, float(Rotation.from_matrix(dR).magnitude())  # accurate for small angles


def test_the_drake_program_reaches_a_pose_made_by_fk(cell):
    X = fk(cell, Q_TRUE)
    q, ok = ikm.solve_tool_pose(cell.plant, cell.contact_frame, X, Q_TRUE + 0.05)
    assert ok
    dp, da = pose_error(fk(cell, q), X)
    assert dp < 2e-6 and da < 2e-4  # its tolerances 1e-6 m, 1e-4 rad (a box, a cone)
    lo, hi = cell.plant.GetPositionLowerLimits(), cell.plant.GetPositionUpperLimits()
    assert np.all(q >= lo + JOINT_LIMIT_MARGIN - 1e-9) and np.all(
        q <= hi - JOINT_LIMIT_MARGIN + 1e-9
    )
    assert np.abs(q - Q_TRUE).max() < 5e-3  # the seed's branch (to the angle tolerance)


def test_tool_pose_ik_reuses_its_program_and_counts_solves(cell):
    solver = ikm.ToolPoseIk(cell, margin=0.05)
    lo, hi = cell.plant.GetPositionLowerLimits(), cell.plant.GetPositionUpperLimits()
    assert_allclose(solver.lower, lo + 0.05)
    assert_allclose(solver.upper, hi - 0.05)
    assert (solver.position_tolerance, solver.angle_tolerance) == (1e-7, 1e-6)
    X = fk(cell, Q_TRUE)
    q, ok = solver.solve(X, Q_TRUE - 0.03)
    assert ok and solver.solves == 1
    dp, da = pose_error(solver.fk(q), X)
    assert dp < 2e-7 and da < 1e-5  # the angle to the solver's feasibility on cos θ
    assert_allclose(solver.fk(Q_TRUE).GetAsMatrix4(), X.GetAsMatrix4(), atol=1e-15)
    solver.solve(X, Q_TRUE)
    assert solver.solves == 2


def test_out_of_reach_is_said_and_how_far(cell):
    solver = ikm.ToolPoseIk(cell, margin=JOINT_LIMIT_MARGIN)
    X = fk(cell, Q_TRUE)
    far = RigidTransform(X.rotation(), X.translation() + [2.0, 0.0, 0.0])
    _, ok = solver.solve(far, Q_TRUE)
    assert not ok
    d = solver.distance_out_of_reach(far, Q_TRUE)
    # the arm reaches ~0.8 m from its shoulder: the pose 2 m further out is over 1 m away
    assert 1.0 < d < 2.0
    assert solver.distance_out_of_reach(X, Q_TRUE) < 1e-4  # a reachable pose: 0
    q, ok = ikm.DlsIk(cell).solve(far, Q_TRUE)
    assert not ok and np.isfinite(q).all()


def test_the_fallback_decides_when_the_program_stops_short(cell, monkeypatch):
    class Failed:
        def is_success(self):
            return False

        def GetSolution(self, q):
            return np.full(6, 9.0)

    monkeypatch.setattr(ikm, "Solve", lambda prog: Failed())
    solver = ikm.ToolPoseIk(cell, margin=JOINT_LIMIT_MARGIN)
    X = fk(cell, Q_TRUE)
    q, ok = solver.solve(X, Q_TRUE + 0.02)  # the damped least squares reaches it
    assert ok and pose_error(solver.fk(q), X)[0] < 1e-6
    assert solver._dls() is solver._dls() and solver._dls().margin == 0.0
    # a pose the DLS reaches only outside the planning margin is not taken
    lo = cell.plant.GetPositionLowerLimits()
    q_edge = Q_TRUE.copy()
    q_edge[3] = lo[3] + 0.01  # inside the joint's range, within 0.03 of its limit
    q, ok = solver.solve(fk(cell, q_edge), q_edge)
    assert not ok
    assert_allclose(q, np.full(6, 9.0))  # the program's answer, called a failure


def test_damped_least_squares_to_its_tolerances_and_limits(cell):
    dls = ikm.DlsIk(cell)
    assert dls.margin == JOINT_LIMIT_MARGIN and ikm.DlsIk(cell, 0.2).margin == 0.2
    X = fk(cell, Q_TRUE)
    q, ok = dls.solve(X, Q_TRUE + 0.1)
    assert ok
    dp, da = pose_error(fk(cell, q), X)
    assert dp < 1e-6 and da < 1e-5
    q, ok = dls.solve(X, Q_TRUE + 0.1, position_tolerance=1e-9, angle_tolerance=1e-9)
    assert ok and pose_error(fk(cell, q), X)[0] < 1e-9
    q2, ok2 = dls.solve_pose(X.translation(), X.rotation().matrix(), Q_TRUE + 0.1)
    assert ok2
    assert_allclose(q2, dls.solve(X, Q_TRUE + 0.1)[0], atol=1e-12)
    # a seed outside the limits is clipped in first, and every step stays inside them
    hi = cell.plant.GetPositionUpperLimits()
    seed = Q_TRUE.copy()
    seed[2] = hi[2] + 1.0
    q, _ = dls.solve(X, seed)
    assert np.all(q <= hi + 1e-12)
    # one iteration is not enough from 0.1 rad off
    q, ok = dls.solve(X, Q_TRUE + 0.1, iterations=1)
    assert not ok


def test_dexterity_and_joint_margin_in_closed_form(cell):
    dls = ikm.DlsIk(cell)
    plant = cell.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, Q_SEED_TOOL_DOWN)
    J = plant.CalcJacobianSpatialVelocity(
        ctx,
        JacobianWrtVariable.kV,
        cell.contact_frame,
        np.zeros(3),
        plant.world_frame(),
        plant.world_frame(),
    )
    assert dls.dexterity(Q_SEED_TOOL_DOWN) == pytest.approx(
        np.linalg.svd(J[3:], compute_uv=False).min()
    )
    assert dls.dexterity(Q_SEED_TOOL_DOWN) > 0.05
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    q = (lo + hi) / 2
    q[4] = hi[4] - 0.1
    assert dls.joint_margin(q) == pytest.approx(0.1)
    q[1] = lo[1] + 0.05
    assert dls.joint_margin(q) == pytest.approx(0.05)


@pytest.mark.parametrize("seed", range(6))
def test_rotation_vector_is_the_log_map(seed):
    rng = np.random.default_rng(seed)
    rv = rng.normal(size=3)
    rv *= rng.uniform(0.01, 3.0) / np.linalg.norm(rv)
    R = Rotation.from_rotvec(rv).as_matrix()
    assert_allclose(ikm._rotation_vector(R), rv, atol=1e-9)


@pytest.mark.parametrize("angle", [3e-10, 5e-9, 2e-8, 1e-7, 1e-6, 1e-4])
def test_rotation_vector_keeps_small_angles(angle):
    """Angles at and under the IK's finest tolerance keep their size: the trace alone (an
    arccos) reads any under about 1e-8 rad as no rotation, and a solve asked for 1e-9 rad
    then stops 1e-8 rad off."""
    axis = np.array([0.36, -0.48, 0.8])
    R = Rotation.from_rotvec(angle * axis).as_matrix()
    assert_allclose(ikm._rotation_vector(R), angle * axis, rtol=1e-6, atol=1e-16)


def test_rotation_vector_near_zero_and_at_a_half_turn():
    assert_allclose(ikm._rotation_vector(np.eye(3)), 0.0)
    small = Rotation.from_rotvec([1e-13, -2e-13, 0.0]).as_matrix()
    assert_allclose(ikm._rotation_vector(small), [1e-13, -2e-13, 0.0], atol=1e-20)
    for axis in (np.array([1.0, 0, 0]), np.array([0, 0.6, 0.8]), np.array([0.0, 0.0, 1.0])):
        R = Rotation.from_rotvec(np.pi * axis).as_matrix()
        w = ikm._rotation_vector(R)
        assert np.linalg.norm(w) == pytest.approx(np.pi)
        assert_allclose(Rotation.from_rotvec(w).as_matrix(), R, atol=1e-9)  # ±axis alike
    R = RotationMatrix(RollPitchYaw(np.pi, 0.0, 0.0)).matrix()
    assert_allclose(np.abs(ikm._rotation_vector(R)), [np.pi, 0.0, 0.0], atol=1e-12)


def test_the_position_box_is_centred_on_the_target(cell):
    # seeded at the answer with a loose 1 mm box: the cost keeps q at the seed, on the
    # target itself, not at a corner of the box
    X = fk(cell, Q_TRUE)
    q, ok = ikm.solve_tool_pose(
        cell.plant, cell.contact_frame, X, Q_TRUE, position_tolerance=1e-3, angle_tolerance=1e-2
    )
    assert ok and pose_error(fk(cell, q), X)[0] < 1e-6


def test_the_margin_given_is_the_one_kept(cell):
    q = Q_TRUE.copy()
    q[3] = cell.plant.GetPositionLowerLimits()[3] + 0.2  # J4 0.2 rad from its limit
    X = fk(cell, q)
    assert ikm.solve_tool_pose(cell.plant, cell.contact_frame, X, q, margin=0.03)[1]
    assert not ikm.solve_tool_pose(cell.plant, cell.contact_frame, X, q, margin=0.5)[1]


def test_damped_least_squares_from_far_and_to_both_tolerances(cell):
    dls = ikm.DlsIk(cell)
    assert dls.cell is cell
    X = fk(cell, Q_TRUE)
    # from 0.4–0.6 rad away on every joint: steps limited to 0.3 rad, and it still arrives
    q, ok = dls.solve(X, Q_TRUE + np.array([0.6, -0.4, 0.5, 0.6, -0.5, 0.6]))
    assert ok
    dp, da = pose_error(fk(cell, q), X)
    assert dp < 1e-6 and da < 1e-5
    q, ok = dls.solve(X, Q_TRUE + 0.1, position_tolerance=1e-9, angle_tolerance=1e-9)
    dp, da = pose_error(fk(cell, q), X)
    assert ok and dp < 1e-9 and da < 1e-9


def test_how_far_out_of_reach(cell):
    # the closest pose with the tool's orientation kept (to 1e-3 rad) to one 2 m out:
    # 1.426 m off here (a relaxed orientation would reach closer)
    solver = ikm.ToolPoseIk(cell, margin=JOINT_LIMIT_MARGIN)
    X = fk(cell, Q_TRUE)
    far = RigidTransform(X.rotation(), X.translation() + [2.0, 0.0, 0.0])
    assert solver.distance_out_of_reach(far, Q_TRUE) == pytest.approx(1.4264, abs=2e-3)
