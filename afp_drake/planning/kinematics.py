"""Tool-pose kinematics: the roller contact frame C against a surface (its inverse
kinematics is `ik.py`).

Convention (docs/design.md §4): C's z axis runs along the tool axis *into* the part, i.e. along the
inward surface normal −n (n points out of the part, towards the tool); C's x axis is the
feed direction (the course tangent, made perpendicular to z), so the roller axle (C's y)
is perpendicular to the feed direction; the deviation angle φ between tool axis and
tangent plane is then π/2.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame

from afp_drake.errors import AfpInputError

#: Planning margin from the joint limits (rad); ipa320 uses 0.02, drivers reject ~0.05.
JOINT_LIMIT_MARGIN = 0.03
#: An elbow-up, tool-down configuration: the IK seed for tool poses in front of the arm.
Q_SEED_TOOL_DOWN = np.array([0.0, 0.5, 1.5, 0.0, 1.0, 0.0])


def R_WC_from_normal_tangent(n_W: np.ndarray, t_W: np.ndarray) -> RotationMatrix:
    """Tool orientation for a surface point: z = −n (into the part), x = feed direction."""
    n = np.asarray(n_W, dtype=float)
    n = n / np.linalg.norm(n)
    z = -n
    x = np.asarray(t_W, dtype=float) - (np.asarray(t_W, dtype=float) @ z) * z
    norm_x = np.linalg.norm(x)
    if norm_x < 1e-9:
        raise AfpInputError("feed direction is parallel to the surface normal")
    x /= norm_x
    y = np.cross(z, x)
    return RotationMatrix(np.column_stack([x, y, z]))


def joint_bounds(plant: MultibodyPlant, margin: float = JOINT_LIMIT_MARGIN):
    """Position limits shrunk by `margin` on each side (rad)."""
    lower = plant.GetPositionLowerLimits() + margin
    upper = plant.GetPositionUpperLimits() - margin
    return lower, upper


def contact_frame_pose(
    plant: MultibodyPlant, context, frame_C: Frame, q: np.ndarray
) -> RigidTransform:
    """X_WC at configuration q (sets q in `context`)."""
    plant.SetPositions(context, q)
    return plant.CalcRelativeTransform(context, plant.world_frame(), frame_C)
