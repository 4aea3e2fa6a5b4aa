"""The bundled blade in the robot cell: its placement and the scenarios' courses T1–T6.

Frames: W is the world (robot base) frame; P is the part frame of the STL (`blade`:
x chordwise LE → TE, y spanwise root → tip, z out of the suction skin, origin at the
bounding-box centre). The placement X_WP is configuration (a dataclass that loads from
YAML). Its default puts the blade's centre at (0.35, 0, 0.18) m, turned 90° about z
(chord along +y_W, span along −x_W, T1 nearest the robot at x_W = 0.20 m): a search over
placements with inverse kinematics found it the one where all six courses, with their
approach, retract and transfer, are reachable with the tool normal to the surface
(≥ 0.5 rad from every joint limit) and the arm's links stay ≥ 36 mm clear of the blade.
A placement at (0.45, 0, 0.206) m with the axes of W leaves T2-T6's far ends out of reach.

The paper cut 41 courses and ran six of them (T1–T6) without saying which. Ours:

    scenario  T1   T2   T3   T4   T5   T6
    course    T36  T30  T24  T18  T12  T06
    y_P (m)   0.15 0.09 0.03 -0.03 -0.09 -0.15

Six courses 60 mm apart, symmetric about mid-span, so they sample the whole taper (chord
0.2475 → 0.2925 m) and twist (0.625° → 4.375°), and each is 50 mm (five tow widths)
from the ends of the part, so the roller never runs off an edge. T1 is the one nearest
the tip (+y), because the paper's Scenario I starts T1 at y = 0.20 m, the largest y.
"""

# No `from __future__ import annotations`: Drake's yaml_load_typed reads the field types
# of PartPlacement at run time and needs them as types, not strings.
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from afp_drake import DATA_DIR
from afp_drake.errors import AfpInputError
from afp_drake.paths.toolpath_io import Course
from afp_drake.paths.toolpaths import ToolpathParams, plan_courses

#: The bundled part (written by `afp-drake blade`).
BLADE_STL = DATA_DIR / "blade_section.stl"

#: Scenario label (paper's T1–T6) → course name in the plan of the bundled blade.
SCENARIO_COURSES: dict[str, str] = {
    "T1": "T36",
    "T2": "T30",
    "T3": "T24",
    "T4": "T18",
    "T5": "T12",
    "T6": "T06",
}


@dataclass
class PartPlacement:
    """Pose X_WP of the part frame P in the world frame W.

    Attributes:
        p_WP: position of P's origin in W, metres (the bundled blade's P is at its
            bounding-box centre; a user's part keeps its STL's origin).
        rpy_WP_deg: roll, pitch, yaw of P in W (fixed-axis x-y-z), degrees.
        auto: the pose is searched for the courses to lay (p_WP, rpy_WP_deg unused).
    """

    p_WP: list[float] = field(default_factory=lambda: [0.35, 0.0, 0.18])
    rpy_WP_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 90.0])
    #: Search the pose instead (`afp-drake simulate --placement auto`, the default for a
    #: user's part; afp_drake.planning.placement): the run uses, prints and saves the pose
    #: it finds, with `auto: false`.
    auto: bool = False

    def X_WP(self) -> RigidTransform:
        return RigidTransform(RollPitchYaw(np.radians(self.rpy_WP_deg)), np.asarray(self.p_WP))


def course_in_world(course: Course, X_WP: RigidTransform) -> Course:
    """The same course with positions, normals and tangents expressed in W."""
    R_WP = X_WP.rotation().matrix()
    return Course(
        name=course.name,
        positions=course.positions @ R_WP.T + X_WP.translation(),
        normals=course.normals @ R_WP.T,
        tangents=course.tangents @ R_WP.T,
        arc_length=course.arc_length.copy(),
    )


@functools.lru_cache(maxsize=4)
def _bundled_plan(params: ToolpathParams, stl: Path) -> dict[str, Course]:
    return {c.name: c for c in plan_courses(stl, params).courses}


def scenario_courses(
    placement: PartPlacement | None = None,
    params: ToolpathParams | None = None,
    stl: str | Path = BLADE_STL,
) -> dict[str, Course]:
    """The scenarios' courses T1–T6 on the bundled blade, in the world frame.

    Args:
        placement: X_WP (default: `PartPlacement()`).
        params: tool-path parameters (default: `ToolpathParams()`, which gives the 41
            courses `SCENARIO_COURSES` refers to).
        stl: the part (default: the bundled blade).

    Returns:
        {"T1": Course, …, "T6": Course}, each keeping its course name (e.g. "T36").
    """
    X_WP = (placement or PartPlacement()).X_WP()
    plan = _bundled_plan(params or ToolpathParams(), Path(stl))
    missing = [f"{label} ({name})" for label, name in SCENARIO_COURSES.items() if name not in plan]
    if missing:
        raise AfpInputError(
            f"{stl}: the scenarios' courses {', '.join(missing)} are not among the "
            f"{len(plan)} tool paths of this part (T01–T{len(plan):02d}); the paper's "
            "scenarios are defined on the bundled blade section"
        )
    return {label: course_in_world(plan[name], X_WP) for label, name in SCENARIO_COURSES.items()}
