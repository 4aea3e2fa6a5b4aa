"""The planned motion's clearance to the part (planning/motion_check.py): known distances
to a plate under the roller, the bundled plan's descent at its touch-down stand-off, and a
plan that runs into the part refused with the course named."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pydrake.math import RigidTransform

from afp_drake.cell.config import planning_pose
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import PartMesh
from afp_drake.planning.motion_check import MotionChecker, motion_clearances
from afp_drake.planning.reference import Phase
from afp_drake.planning.trajectory import TrajectoryConfig
from afp_drake.sim.presets import preset
from afp_drake.sim.scenario import _probe_cell, part_courses, plan_scenario


@pytest.fixture  # function scope: a module fixture maps `make mutate`'s mutants to
# the first test that asks for it only
def planned():
    config = preset("II", 3, "pid-nn")
    return config, plan_scenario(_probe_cell(config), config)


def _plate(X_WC: RigidTransform, h: float, half: float = 0.04) -> PartMesh:
    """A square plate h below C along the tool axis (z_C), facing the tool."""
    R = X_WC.rotation().matrix()
    x, y, z = R[:, 0], R[:, 1], R[:, 2]
    c = X_WC.translation() + h * z
    v = np.array(
        [c + a * x + b * y for a, b in ((-half, -half), (half, -half), (half, half), (-half, half))]
    )
    mesh = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
    return PartMesh(mesh=mesh, path=Path("plate"), units="m")


def _course_start(plan):
    course = plan.trajectory.reference.course_segments()[0]
    return plan.trajectory.q_d.value(course.t0).ravel()


@pytest.mark.parametrize("h", [0.004, 0.012])
def test_distance_to_a_plate_under_the_roller(planned, h):
    config, plan = planned
    q = _course_start(plan)
    probe = MotionChecker(config.cell, _plate(RigidTransform(), 1.0), RigidTransform())
    probe.plant.SetPositions(probe.plant_context, probe.cell.arm, q)
    X_WC = probe.cell.contact_frame.CalcPoseInWorld(probe.plant_context)
    checker = MotionChecker(config.cell, _plate(X_WC, h), RigidTransform(), spacing=0.002)
    d, body = checker.exact(q, roller=True)
    # C is the roller's lowest point: the plate h below it along the tool axis is h away.
    assert d == pytest.approx(h, abs=1e-4)
    assert "roller" in body
    # The spheres' screen is a lower bound; without the roller the head is farther.
    assert checker.screen(q, roller=True) <= d + 1e-9
    d_head, body_head = checker.exact(q, roller=False)
    assert d_head > d + 0.01 and "roller" not in body_head
    assert checker.screen(q, roller=False) <= d_head + 1e-9


def test_the_bundled_plan_descends_to_its_touchdown_standoff(planned):
    config, plan = planned
    mesh, _ = part_courses(config)
    checker = MotionChecker(config.cell, mesh, planning_pose(config.cell))
    rows = motion_clearances(checker, plan.trajectory, [p.name for p in plan.paths], 0.002)
    by_phase = {r.phase: r for r in rows}
    standoff = TrajectoryConfig().touchdown_standoff
    # The descent ends the touch-down stand-off above the course's start (sampled surface:
    # within 0.2 mm), the hold is at the 20 mm stand-off, and the arm and head stay clear
    # while the roller presses.
    assert by_phase["DESCENT"].clearance_m == pytest.approx(standoff, abs=2e-4)
    assert by_phase["DESCENT"].body == "roller" or "roller" in by_phase["DESCENT"].body
    assert 0.015 < by_phase["HOLD"].clearance_m <= TrajectoryConfig().standoff + 1e-4
    for phase in ("COURSE", "LAND", "UNLOAD", "RETRACT"):
        assert not by_phase[phase].roller_checked
        assert by_phase[phase].clearance_m > 0.02
    assert {r.course for r in rows} == {"T36"}
    json.dumps([r.as_dict() for r in rows])  # plain types: the summary and a sweep's rows


def test_a_plan_into_the_part_names_the_course(planned):
    config, plan = planned
    mesh, _ = part_courses(config)
    # The part 30 mm nearer the tool than planned: the 20 mm stand-off's hold is inside it.
    X_WP = planning_pose(config.cell)
    first = plan.trajectory.reference.course_segments()[0]
    n = -first.pose(first.t0).rotation().matrix()[:, 2]
    raised = RigidTransform(X_WP.rotation(), X_WP.translation() + 0.03 * n)
    checker = MotionChecker(config.cell, mesh, raised)
    with pytest.raises(AfpInputError, match=r"course T36, hold .*roller -\d+\.\d mm"):
        motion_clearances(checker, plan.trajectory, [p.name for p in plan.paths], 0.002)


def test_min_motion_clearance_is_validated():
    with pytest.raises(AfpInputError, match="min_motion_clearance"):
        TrajectoryConfig(min_motion_clearance=-0.001).validate()
    with pytest.raises(AfpInputError, match="min_motion_clearance"):
        TrajectoryConfig(min_motion_clearance=float("nan")).validate()
    TrajectoryConfig(min_motion_clearance=0.0).validate()


def test_phases_cover_the_plan(planned):
    _, plan = planned
    phases = {s.phase for s in plan.trajectory.reference.segments}
    assert Phase.DESCENT in phases and Phase.COURSE in phases
