"""Inverse kinematics of the roller contact frame C: the one module that solves it.

* `solve_tool_pose`: one Drake `InverseKinematics` program for C's pose (position and
  orientation constraints to tolerances, joint limits shrunk by a margin as bounds, the
  cost ‖q − q_seed‖² that keeps consecutive solves on one branch).
* `ToolPoseIk`: the same program for a sequence of solves (the planner's knots), with a
  damped-least-squares fallback near the J1 ∥ J6 singularity, forward kinematics and the
  distance a pose is out of reach.
* `DlsIk`: damped least squares on Drake's forward kinematics and Jacobian of C, about
  0.2 ms a point against about 7 ms for an `InverseKinematics` program, so that the
  placement search (`placement.py`) stays within seconds.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable
from pydrake.solvers import Solve

from afp_drake.cell.plant import CellHandles
from afp_drake.planning.kinematics import JOINT_LIMIT_MARGIN, joint_bounds


def _pose_program(
    plant, frame_C, X_WC, lower, upper, seed, position_tolerance, angle_tolerance, context=None
):
    """The IK program of C at X_WC: (program, its decision variables q)."""
    if context is None:
        ik = InverseKinematics(plant, with_joint_limits=False)
    else:
        ik = InverseKinematics(plant, context, with_joint_limits=False)
    q = ik.q()
    prog = ik.get_mutable_prog()
    prog.AddBoundingBoxConstraint(lower, upper, q)
    p = X_WC.translation()
    ik.AddPositionConstraint(
        frame_C, np.zeros(3), plant.world_frame(), p - position_tolerance, p + position_tolerance
    )
    ik.AddOrientationConstraint(
        frame_C, RotationMatrix(), plant.world_frame(), X_WC.rotation(), angle_tolerance
    )
    seed = np.clip(np.asarray(seed, dtype=float), lower, upper)
    prog.AddQuadraticErrorCost(np.eye(len(seed)), seed, q)
    prog.SetInitialGuess(q, seed)
    return prog, q


def solve_tool_pose(
    plant: MultibodyPlant,
    frame_C: Frame,
    X_WC: RigidTransform,
    q_seed: np.ndarray,
    position_tolerance: float = 1e-6,
    angle_tolerance: float = 1e-4,
    margin: float = JOINT_LIMIT_MARGIN,
) -> tuple[np.ndarray, bool]:
    """One IK solve for the pose X_WC of frame C, staying near `q_seed`.

    Returns (q, success). The cost ‖q − q_seed‖² keeps consecutive solves on one branch.
    """
    lower, upper = joint_bounds(plant, margin)
    prog, q = _pose_program(
        plant, frame_C, X_WC, lower, upper, q_seed, position_tolerance, angle_tolerance
    )
    result = Solve(prog)
    return result.GetSolution(q), bool(result.is_success())


class ToolPoseIk:
    """Drake InverseKinematics for C's pose, reused across solves (only bounds and the
    seed change), with joint limits shrunk by the margin."""

    def __init__(
        self, cell: CellHandles, margin: float, position_tolerance=1e-7, angle_tolerance=1e-6
    ):
        self.plant = cell.plant
        self.frame_C = cell.contact_frame
        self.lower, self.upper = joint_bounds(self.plant, margin)
        self.position_tolerance = position_tolerance
        self.angle_tolerance = angle_tolerance
        self.context = self.plant.CreateDefaultContext()
        self.solves = 0
        self.cell = cell
        self._fast = None

    def solve(self, X_WC: RigidTransform, seed: np.ndarray) -> tuple[np.ndarray, bool]:
        prog, q = _pose_program(
            self.plant,
            self.frame_C,
            X_WC,
            self.lower,
            self.upper,
            seed,
            self.position_tolerance,
            self.angle_tolerance,
            self.context,
        )
        result = Solve(prog)
        self.solves += 1
        if result.is_success():
            return result.GetSolution(q), True
        # Near a singular configuration (J1 and J6 parallel with the forearm roll J4 at
        # zero, as over a concave mould in front of the robot) the solver can stop short
        # from a seed a knot away; a damped-least-squares solve from the same seed, to
        # the same tolerances and within the margin, decides before a point is called
        # unreachable.
        q_dls, ok = self._dls().solve(X_WC, seed, 60, self.position_tolerance, self.angle_tolerance)
        ok = ok and bool(np.all(q_dls >= self.lower - 1e-9) and np.all(q_dls <= self.upper + 1e-9))
        return (q_dls, True) if ok else (result.GetSolution(q), False)

    def _dls(self) -> DlsIk:
        if self._fast is None:
            self._fast = DlsIk(self.cell, 0.0)
        return self._fast

    def distance_out_of_reach(self, X_WC: RigidTransform, seed: np.ndarray) -> float:
        """How far (m) the closest pose with the same tool orientation is from X_WC."""
        ik = InverseKinematics(self.plant, with_joint_limits=False)
        q = ik.q()
        prog = ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(self.lower, self.upper, q)
        ik.AddOrientationConstraint(
            self.frame_C, RotationMatrix(), self.plant.world_frame(), X_WC.rotation(), 1e-3
        )
        ik.AddPositionCost(
            self.frame_C, np.zeros(3), self.plant.world_frame(), X_WC.translation(), np.eye(3)
        )
        prog.SetInitialGuess(q, np.clip(seed, self.lower, self.upper))
        # The relaxed problem has no hard position constraint: its best point is the answer
        # whether or not the solver calls the orientation tolerance met.
        result = Solve(prog)
        p = self.fk(result.GetSolution(q)).translation()
        return float(np.linalg.norm(p - X_WC.translation()))

    def fk(self, q: np.ndarray) -> RigidTransform:
        self.plant.SetPositions(self.context, q)
        return self.plant.CalcRelativeTransform(
            self.context, self.plant.world_frame(), self.frame_C
        )


class DlsIk:
    """Damped-least-squares IK of the contact frame C on the plant's kinematics."""

    def __init__(self, cell: CellHandles, margin: float = JOINT_LIMIT_MARGIN):
        self.cell = cell
        self.plant = cell.plant
        self.frame_C = cell.contact_frame
        self.world = self.plant.world_frame()
        self.context = self.plant.CreateDefaultContext()
        self.lower = self.plant.GetPositionLowerLimits()
        self.upper = self.plant.GetPositionUpperLimits()
        self.margin = margin

    def solve(
        self,
        X_WC: RigidTransform,
        seed: np.ndarray,
        iterations: int = 40,
        position_tolerance: float = 1e-6,
        angle_tolerance: float = 1e-5,
    ):
        """(q, converged): C at X_WC within the tolerances (m, rad), q within the limits."""
        return self.solve_pose(
            X_WC.translation(),
            X_WC.rotation().matrix(),
            seed,
            iterations,
            position_tolerance,
            angle_tolerance,
        )

    def solve_pose(
        self,
        p_t: np.ndarray,
        R_t: np.ndarray,
        seed: np.ndarray,
        iterations: int = 40,
        position_tolerance: float = 1e-6,
        angle_tolerance: float = 1e-5,
    ):
        """`solve` for C's position p_t and rotation matrix R_t in world."""
        lower, upper = self.lower, self.upper
        q = np.minimum(np.maximum(np.asarray(seed, dtype=float), lower), upper)
        damped = 1e-4 * np.eye(6)
        zero = np.zeros(3)
        for k in range(iterations):
            self.plant.SetPositions(self.context, q)
            X = self.plant.CalcRelativeTransform(self.context, self.world, self.frame_C)
            e_p = p_t - X.translation()
            e_w = _rotation_vector(R_t @ X.rotation().matrix().T)
            err_p, err_w = e_p @ e_p, e_w @ e_w
            if err_p < position_tolerance**2 and err_w < angle_tolerance**2:
                return q, True
            if k >= 12 and err_p + 0.01 * err_w > 1e-6:
                return q, False  # still a millimetre off after 12 steps: out of reach
            J = self.plant.CalcJacobianSpatialVelocity(
                self.context, JacobianWrtVariable.kV, self.frame_C, zero, self.world, self.world
            )
            dq = J.T @ np.linalg.solve(J @ J.T + damped, np.concatenate([e_w, e_p]))
            step = np.abs(dq).max()
            if step > 0.3:
                dq *= 0.3 / step
            q = np.minimum(np.maximum(q + dq, lower), upper)
        return q, False

    def dexterity(self, q: np.ndarray) -> float:
        """Smallest singular value of C's translational Jacobian at q (m/rad): how well
        the arm can move, and press, along its worst direction (0 at a singularity)."""
        self.plant.SetPositions(self.context, q)
        J = self.plant.CalcJacobianSpatialVelocity(
            self.context, JacobianWrtVariable.kV, self.frame_C, np.zeros(3), self.world, self.world
        )
        return float(np.linalg.svd(J[3:], compute_uv=False)[-1])

    def joint_margin(self, q: np.ndarray) -> float:
        return float(np.min(np.minimum(q - self.lower, self.upper - q)))


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    """The axis × angle of a rotation matrix (the log map), robust near 0: the angle is
    atan2(sin, cos), sin from the skew part (an arccos of the trace alone reads every
    angle under about 1e-8 rad as 0)."""
    c = (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    s = float(np.sqrt(w @ w))
    angle = math.atan2(s, c)
    if s < 1e-12:
        if c > 0:
            return w
        # a half turn: the axis from the symmetric part
        axis = np.sqrt(np.maximum((np.diag(R) + 1.0) / 2.0, 0.0))
        return np.pi * axis
    return w * (angle / s)
