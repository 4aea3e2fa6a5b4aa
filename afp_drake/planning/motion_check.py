"""The planned motion checked for collision with the part (docs/design.md §5.6).

Every phase of q_d(t) is sampled: the arm and the head must stay clear of the part
everywhere, the roller too wherever it is not meant to touch (the hold, the approach, the
descent above the touch-down stand-off, the transfer; the retract starts in contact and the
course, landing and unload press by design). Two passes:

1. a screen of every sample (every 50 ms of free motion, 5 mm of a course) with spheres
   covering each body's collision geometries against a k-d tree of points on the part's
   surface (`clearance.py`): a lower bound of the clearance, cheap;
2. at each phase's closest sample where the screen's bound is under REFINE_BELOW_M (10 mm),
   and at every sample the screen cannot clear (its bound at or below `min_clearance`),
   Drake's own signed distance from the part's surface points
   to the arm's, head's and roller's geometries (SceneGraph's
   `ComputeSignedDistanceToPoint`, exact for their spheres, cylinders and boxes).

Why points and not SceneGraph's pairwise distance between the part and the links: Drake
measures a non-convex mesh's distance on its convex hull (docs/design.md §5.6), which for
an open skin fills the concave side. The part's surface is sampled every `spacing`
(5 mm): the reported clearance is to that sampling and errs long by at most about
spacing²/(8·clearance) on a smooth surface (0.6 mm at 5 mm from it).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import cKDTree

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import PartMesh
from afp_drake.planning.clearance import (
    GOOD_CLEARANCE_M,
    link_spheres,
    part_points,
    sphere_clearance,
)
from afp_drake.planning.reference import Phase
from afp_drake.planning.trajectory import JointTrajectory

#: Phases where the roller is meant to be clear of the part (it presses in the others).
ROLLER_FREE = (Phase.HOLD, Phase.APPROACH, Phase.DESCENT, Phase.TRANSFER)
#: Sample spacing in time (s) of the free motions (2.5 mm at the 50 mm/s free speed), and
#: in the contact point's travel (m) on a course (at most COURSE_DT_MAX s apart); a hold,
#: where q_d stands still, at its ends and middle.
FREE_DT = 0.05
COURSE_STEP_M = 0.005
COURSE_DT_MAX = 0.25
#: Below this screened clearance (m) the distance is measured exactly (Drake's); above it
#: the screen's lower bound is reported as it is (cheap, and far from any collision).
REFINE_BELOW_M = 0.010


@dataclass(frozen=True)
class MotionClearance:
    """The least clearance of one phase of one course's motion.

    course: the course the phase belongs to (the approach, descent and transfer lead to
    it; the retract leaves it). body: the body nearest the part there. clearance_m: Drake's
    signed distance (negative: inside the part). t_s: when, on q_d(t)."""

    course: str
    phase: str
    t_s: float
    clearance_m: float
    body: str
    roller_checked: bool
    #: the same for the arm and the head alone (the roller left out)
    arm_clearance_m: float = float("nan")
    arm_body: str = ""
    #: Drake's exact distance (True), or the spheres' lower bound (False: past
    #: REFINE_BELOW_M, where the exact distance is larger)
    exact: bool = True

    def line(self) -> str:
        what = "arm, head and roller" if self.roller_checked else "arm and head; the roller presses"
        if self.clearance_m >= GOOD_CLEARANCE_M - 1e-9:
            where = f"≥ {GOOD_CLEARANCE_M * 1e3:.0f} mm from the part"
        elif not self.exact:
            where = f"≥ {self.clearance_m * 1e3:.1f} mm from the part (screened)"
        else:
            where = (
                f"{self.body} {self.clearance_m * 1e3:+.1f} mm from the part "
                f"at t = {self.t_s:.2f} s"
            )
        return f"course {self.course}, {self.phase.lower()} ({what}): {where}"

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


class MotionChecker:
    """The arm, head and roller of `cell_config` (built without the part) and points on
    `part`'s surface placed at X_WP, for clearance queries at the arm's joint positions q."""

    def __init__(
        self, cell_config: CellConfig, part: PartMesh, X_WP: RigidTransform, spacing=0.005
    ):
        config = copy.deepcopy(cell_config)
        config.part = dataclasses.replace(config.part, stl="")
        builder = DiagramBuilder()
        self.cell = add_afp_cell(builder, config)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant = self.cell.plant
        self.plant_context = self.plant.GetMyContextFromRoot(self.context)
        self.sg_context = self.cell.scene_graph.GetMyContextFromRoot(self.context)
        self.points_W = X_WP.multiply(part_points(part, spacing).T).T
        self.tree = cKDTree(self.points_W)
        self.spheres = link_spheres(self.cell)
        inspector = self.cell.scene_graph.model_inspector()
        self._body_of, self._roller_ids = {}, set()
        for body, *_ in self.spheres:
            for gid in self.plant.GetCollisionGeometriesForBody(body):
                self._body_of[gid] = body.name()
                if "roller" in inspector.GetName(gid):
                    self._roller_ids.add(gid)

    def _centres(self, q: np.ndarray, roller: bool) -> tuple[np.ndarray, np.ndarray]:
        self.plant.SetPositions(self.plant_context, self.cell.arm, np.asarray(q, dtype=float))
        centres, radii = [], []
        for body, c_B, r, is_roller in self.spheres:
            keep = np.ones(len(r), bool) if roller else ~is_roller
            if keep.any():
                X_WB = self.plant.EvalBodyPoseInWorld(self.plant_context, body)
                centres.append(X_WB.multiply(c_B[keep].T).T)
                radii.append(r[keep])
        return np.concatenate(centres), np.concatenate(radii)

    def screen(self, q: np.ndarray, roller: bool) -> float:
        """A lower bound of the clearance (m) at q, the roller counted or not: covering
        spheres to the part's points (at most GOOD_CLEARANCE_M: farther counts as far)."""
        return sphere_clearance(self.tree, *self._centres(q, roller))

    def exact(self, q: np.ndarray, roller: bool) -> tuple[float, str]:
        """Drake's signed distance (m) from the part's points to the nearest geometry at q
        (the roller's counted or not) and that geometry's body; at most GOOD_CLEARANCE_M
        (farther counts as far)."""
        c, r = self._centres(q, roller)
        query = self.cell.scene_graph.get_query_output_port().Eval(self.sg_context)
        # The nearest point to any sphere centre is at most its distance d_min from the
        # geometry (every centre lies inside its geometry); a point farther than d_min + r
        # from every centre is farther than that from the geometries: only the rest count.
        d, _ = self.tree.query(c)
        reach = min(float(d.min()), GOOD_CLEARANCE_M + float(r.max()))
        near: set[int] = set()
        for ci, ri in zip(c, r, strict=True):
            near.update(self.tree.query_ball_point(ci, reach + ri))
        best, body = GOOD_CLEARANCE_M, "-"
        for k in sorted(near):
            for hit in query.ComputeSignedDistanceToPoint(self.points_W[k], best):
                if hit.id_G not in self._body_of or (not roller and hit.id_G in self._roller_ids):
                    continue
                if hit.distance < best:
                    best, body = float(hit.distance), self._body_of[hit.id_G]
        return best, body


def _sample_times(segment) -> np.ndarray:
    """Times on one segment of the reference: every FREE_DT in free motion; on a course,
    every COURSE_STEP_M of the contact point's travel (at most COURSE_DT_MAX apart); a
    hold's ends and middle."""
    T = segment.duration
    if segment.phase == Phase.HOLD:
        return np.linspace(segment.t0, segment.t1, 3)
    if segment.phase == Phase.COURSE:
        speed = max(getattr(segment, "feed_rate", 0.0), 1e-6)
        dt = min(COURSE_DT_MAX, COURSE_STEP_M / speed)
    else:
        dt = FREE_DT
    n = max(2, int(np.ceil(T / dt)) + 1)
    return np.linspace(segment.t0, segment.t1, n)


def motion_clearances(
    checker: MotionChecker,
    trajectory: JointTrajectory,
    course_names: list[str],
    min_clearance: float = 0.0,
    touchdown: bool = True,
) -> list[MotionClearance]:
    """The least clearance of each phase of each course on q_d(t), screened on every
    sample and measured with Drake's distance where it is least; an AfpInputError naming
    the course, the phase, the time and the body where the plan comes within
    `min_clearance` of the part (below 0: into it). touchdown: the descent ends above the
    part (trajectory.touchdown_standoff > 0), so the roller counts there too. Each row
    also gives the arm's and head's own least clearance."""
    rows: list[MotionClearance] = []
    groups: dict[tuple[int, Phase], list] = {}
    for seg in trajectory.reference.segments:
        groups.setdefault((seg.course_index, seg.phase), []).append(seg)
    for (i, phase), segs in groups.items():
        roller = phase in ROLLER_FREE and (touchdown or phase != Phase.DESCENT)
        times = np.concatenate([_sample_times(s) for s in segs])
        q = trajectory.q_d.vector_values(times)
        if i < 0:
            name = "the start"
        else:
            name = course_names[i] if i < len(course_names) else f"#{i + 1}"
        row = _least(checker, name, phase, times, q, roller, min_clearance)
        arm = _least(checker, name, phase, times, q, False, min_clearance) if roller else row
        rows.append(dataclasses.replace(row, arm_clearance_m=arm.clearance_m, arm_body=arm.body))
    return rows


def _least(checker, name, phase, times, q, roller, min_clearance) -> MotionClearance:
    """One phase's least clearance: screened at every sample, Drake's distance where the
    screen is least and wherever it cannot clear; an error where it is below the least
    allowed."""
    bounds = np.array([checker.screen(q[:, k], roller) for k in range(len(times))])
    ks = {int(np.argmin(bounds))} | set(np.flatnonzero(bounds <= min_clearance).tolist())
    least = None
    for k in sorted(ks):
        exact = bool(bounds[k] < REFINE_BELOW_M)
        if exact:
            d, body = checker.exact(q[:, k], roller)
        else:  # far: the screen's lower bound is the figure (the exact one is larger)
            d, body = min(float(bounds[k]), GOOD_CLEARANCE_M), "(screened)"
        row = MotionClearance(name, phase.name, float(times[k]), d, body, roller, exact=exact)
        if d < min_clearance:
            raise AfpInputError(
                f"the planned motion collides with the part: {row.line()}; the least "
                f"allowed is {min_clearance * 1e3:.1f} mm (trajectory.min_motion_clearance). "
                "Raise trajectory.transfer_clearance or trajectory.standoff, or move the part "
                "(cell.part.placement)"
            )
        if least is None or d < least.clearance_m:
            least = row
    return least
