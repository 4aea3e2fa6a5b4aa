"""Where a part goes in the cell, and whether a course can be laid there.

    choice = choose_placement(cell, part_mesh, courses_P)      # --placement auto
    problems = check_courses(cell, paths_W, part_mesh, X_WP)     # one line per bad course

A course can be laid when the roller contact frame C can follow it with the tool along
the inward normal (either feed yaw), every joint at least `joint_margin` from its limit,
and the arm's links and the head (not the roller, which touches by design) at least
`clearance` from the part. Both functions sample the course and solve the inverse
kinematics by damped least squares on Drake's forward kinematics and Jacobian of C,
seeded along the course: about 0.2 ms a point, against about 7 ms for a Drake
`InverseKinematics` program, so that a search over placements stays within seconds. A
point that the fast solve cannot reach is asked of Drake's `InverseKinematics` (with the
joint limits as bounds) before it is called unreachable, and the planner
(`trajectory.plan_afp_trajectory`) solves the whole reference with it afterwards.

The placement search (`choose_placement`): the part frame P keeps its z axis up (the
tool paths are planned with the tool approaching along −z_P), turned about z by 0°, 90°,
180° or 270°, with the chosen courses' centre at a few distances in front of the robot
(+x_W) and their top at a few heights; each candidate is scored by the number of courses
that can be laid, then by the smallest joint margin and clearance over them (each
relative to a comfortable value: 0.5 rad, 36 mm); the best few are checked again along
the courses at a finer spacing and at the lift-off points 50 mm above their ends, and
the best of those is kept; ties (margin and clearance within a tenth of the comfortable
values) go to the pose where the arm is furthest from a singularity: the largest
smallest singular value of C's translational Jacobian along the courses.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from scipy.spatial import cKDTree

from afp_drake.cell.plant import CellHandles
from afp_drake.cell.workpiece import PartPlacement
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import PartMesh
from afp_drake.planning.clearance import GOOD_CLEARANCE_M, FastIk, part_points
from afp_drake.planning.ik import ToolPoseIk, solve_tool_pose
from afp_drake.planning.kinematics import JOINT_LIMIT_MARGIN, Q_SEED_TOOL_DOWN
from afp_drake.planning.reference import CoursePath, tool_rotation

#: Height above a course's ends (m) that is checked too: the planner's transfer clearance
#: (trajectory.transfer_clearance), where the tool comes down and lifts off.
LIFT_M = 0.05
#: Smallest distance (m) from the arm's links and the head to the part on a course.
#: (Distances are measured up to GOOD_CLEARANCE_M: a reported clearance of 36 mm means
#: "at least 36 mm".)
CLEARANCE_M = 0.010
#: Comfortable joint margin, with clearance.GOOD_CLEARANCE_M the scale of the placement
#: score (the bundled blade's placement keeps 0.5 rad and 36 mm).
GOOD_MARGIN_RAD = 0.5
#: Candidate placements: yaw of P about z_W (deg), distance of the courses' centre in
#: front of the robot (x_W, m), height of their top (z_W, m).
YAWS_DEG = (0.0, 90.0, 180.0, 270.0)
DISTANCES_M = (0.30, 0.375, 0.45)
HEIGHTS_M = (0.10, 0.18, 0.26)
#: Where the controller's gains were tuned: the bundled blade's courses' centre and top
#: (its placement (0.35, 0, 0.18) m, top of the suction skin 0.19 m). Among candidates as
#: good by reach, margin and clearance, the one nearest it is kept: the arm then works
#: where the defaults were measured (a concave mould's force RMSE on one course: 5.37 %
#: kept at (0.45, 0, 0.26) m by dexterity alone, 4.94 % at (0.375, 0, 0.18) m).
HOME_M = (0.35, 0.0, 0.19)
#: Courses the coarse pass of the search follows (evenly picked among the chosen ones).
COARSE_COURSES = 11
#: The robot's base column the part must stay out of: radius about z_W (m) below a height.
BASE_RADIUS_M, BASE_HEIGHT_M = 0.10, 0.28


@dataclass
class CourseProblem:
    """Why a course cannot be laid: where along it (s, m from its start) and the reason."""

    course: str
    s_m: float
    length_m: float
    p_W: np.ndarray
    reason: str
    lifted: bool = False  # the point above the course where the tool lifts off

    def line(self) -> str:
        where = np.round(self.p_W, 4).tolist()
        above = f", {LIFT_M * 1e3:.0f} mm above it (lift-off and transfer)" if self.lifted else ""
        return (
            f"course {self.course}: at s = {self.s_m:.3f} m of {self.length_m:.3f} m{above}, "
            f"{where} m: {self.reason}"
        )


@dataclass
class CourseReach:
    """A course's check: laid or not, its smallest joint margin and clearance."""

    ok: bool
    margin_rad: float
    clearance_m: float
    problem: CourseProblem | None = None
    q_start: np.ndarray | None = None
    dexterity_m: float = 0.0  # smallest σ_min of C's translational Jacobian on the course


@dataclass
class PlacementChoice:
    """The placement kept by `choose_placement`, its score and what was searched."""

    placement: PartPlacement
    courses_ok: int
    courses: int
    margin_rad: float
    clearance_m: float
    dexterity_m: float
    candidates: int
    wall_time_s: float
    problems: list[CourseProblem] = field(default_factory=list)

    def describe(self) -> str:
        p, rpy = self.placement.p_WP, self.placement.rpy_WP_deg
        return (
            f"placement auto: p_WP = {np.round(p, 4).tolist()} m, yaw {rpy[2]:g}° "
            f"({self.courses_ok} of {self.courses} courses can be laid, joint margin "
            f"≥ {self.margin_rad:.2f} rad, clearance ≥ {self.clearance_m * 1e3:.0f} mm, "
            f"dexterity ≥ {self.dexterity_m:.3f} m/rad; "
            f"{self.candidates} candidates in {self.wall_time_s:.1f} s)"
        )


def check_course(
    ik: FastIk,
    path: CoursePath,
    seed: np.ndarray,
    tree: cKDTree,
    X_PW: RigidTransform,
    step: float = 0.01,
    clearance: float = CLEARANCE_M,
    margin: float = JOINT_LIMIT_MARGIN,
    exact_fallback: bool = True,
    both_yaws: bool = True,
    lift: float = LIFT_M,
) -> CourseReach:
    """Follows `path` (world) with C every `step` m from its start, and `lift` above its
    start and its end along the normal (where the tool comes down and lifts off for the
    transfer), with either feed yaw (`both_yaws`) or the one whose start is nearest `seed`
    (as the planner picks it)."""
    n = max(2, int(np.ceil(path.length / step)) + 1)
    s_all = np.linspace(0.0, path.length, n)
    p_all, n_all, t_all = path.at(s_all)
    if lift > 0:  # the lift-off points: above the start first, above the end last
        s_all = np.concatenate([[0.0], s_all, [path.length]])
        p_all = np.concatenate(
            [[p_all[0] + lift * n_all[0]], p_all, [p_all[-1] + lift * n_all[-1]]]
        )
        n_all = np.concatenate([n_all[:1], n_all, n_all[-1:]])
        t_all = np.concatenate([t_all[:1], t_all, t_all[-1:]])
    lifted = np.zeros(len(s_all), dtype=bool)
    if lift > 0:
        lifted[[0, -1]] = True
    flips = (False, True)
    R_all = {flip: _tool_rotations(n_all, t_all, flip) for flip in flips}
    if not both_yaws:
        starts = []
        for flip in flips:
            q, ok = ik.solve_pose(p_all[0], R_all[flip][0], seed)
            if ok:
                starts.append((np.linalg.norm(q - seed), flip))
        flips = (min(starts)[1],) if starts else (False,)
    best: CourseReach | None = None
    for flip in flips:
        q, q_first = np.asarray(seed, dtype=float), None
        low_margin, low_clear, low_dex = np.inf, np.inf, np.inf
        problem = None
        for s, p, R, up in zip(s_all, p_all, R_all[flip], lifted, strict=True):
            q_new, ok = ik.solve_pose(p, R, q)
            if (not ok or ik.joint_margin(q_new) < margin) and exact_fallback:
                q_new, ok = _exact(ik, RigidTransform(RotationMatrix(R), p), q)
            where = (float(s), path.length, p, bool(up))
            if not ok:
                problem = CourseProblem(path.name, *where[:3], "", lifted=where[3])
                break
            q = q_new
            q_first = q if q_first is None else q_first
            low_margin = min(low_margin, ik.joint_margin(q))
            low_clear = min(low_clear, ik.clearance(q, tree, X_PW))
            if not up:
                low_dex = min(low_dex, ik.dexterity(q))
            if low_margin < margin:
                problem = CourseProblem(path.name, *where[:3], "joint limit", lifted=where[3])
                break
            if low_clear < clearance:
                problem = CourseProblem(path.name, *where[:3], "collision", lifted=where[3])
                break
        result = CourseReach(problem is None, low_margin, low_clear, problem, q_first, low_dex)
        if best is None or _better(result, best):
            best = result
    return best


def _tool_rotations(n: np.ndarray, t: np.ndarray, flip: bool) -> np.ndarray:
    """R_WC at each point, as reference.tool_rotation: z = −n, x the feed (−t if flip)."""
    z = -n / np.linalg.norm(n, axis=1, keepdims=True)
    feed = -t if flip else t
    x = feed - np.sum(feed * z, axis=1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)  # columns x, y, z


def _better(a: CourseReach, b: CourseReach) -> bool:
    if a.ok != b.ok:
        return a.ok
    if not a.ok:  # the one that gets further
        return a.problem.s_m > b.problem.s_m
    return _quality(a.margin_rad, a.clearance_m) > _quality(b.margin_rad, b.clearance_m)


def _quality(margin: float, clearance: float) -> float:
    return min(margin / GOOD_MARGIN_RAD, clearance / GOOD_CLEARANCE_M, 1.0)


def _key(n_ok: int, margin: float, clearance: float, dexterity: float, home_m: float) -> tuple:
    """A candidate's rank: courses laid, then joint margin and clearance (in steps of a
    tenth of the comfortable values: closer is a tie), then nearness to HOME_M (to the
    millimetre), then dexterity."""
    if n_ok == 0:
        return (0, 0.0, 0.0, 0.0)
    return (n_ok, round(_quality(margin, clearance), 1), -round(home_m, 3), dexterity)


def _home_distance(placement: PartPlacement, courses_P: list[CoursePath]) -> float:
    """How far (m) the courses' centre, as `candidate_placements` puts it, is from HOME_M."""
    pts = np.concatenate([c.points_W for c in courses_P])
    if placement.rpy_WP_deg[0] != 0.0:  # upside down: the extent as placed
        placed = pts @ placement.X_WP().rotation().matrix().T + placement.X_WP().translation()
        lo, hi = placed.min(axis=0), placed.max(axis=0)
        centre_W = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])
    else:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre_P = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])
        centre_W = placement.X_WP().multiply(centre_P)
    return float(np.linalg.norm(centre_W - np.asarray(HOME_M)))


def _exact(ik: FastIk, X: RigidTransform, seed: np.ndarray):
    """Drake's InverseKinematics with the joint limits (margin included) as bounds."""
    return solve_tool_pose(ik.plant, ik.frame_C, X, seed, 1e-6, 1e-4, ik.margin)


def describe_problem(ik: FastIk, problem: CourseProblem, path: CoursePath, seed) -> str:
    """Fills in why a point is out of reach: how far, or the joint limits."""
    if problem.reason:
        what = {
            "joint limit": f"a joint within {ik.margin:g} rad of its limit",
            "collision": f"the arm within {CLEARANCE_M * 1e3:.0f} mm of the part",
        }[problem.reason]
        return f"{problem.reason} ({what})"
    _, nn, tt = path.at(problem.s_m)
    p = np.asarray(problem.p_W)  # the failing point: on the course, or lifted above it
    planner_ik = ToolPoseIk(ik.cell, ik.margin)  # the planner's measure of how far out of reach
    dist = min(
        planner_ik.distance_out_of_reach(RigidTransform(tool_rotation(nn, tt, f), p), seed)
        for f in (False, True)
    )
    if dist > 1e-4:
        return f"out of reach ({dist * 1e3:.1f} mm beyond the arm with the tool along the normal)"
    return "joint limit (reachable only outside the joint limits, margin included)"


def check_courses(
    cell: CellHandles,
    paths: list[CoursePath],
    part: PartMesh,
    X_WP: RigidTransform,
    q_seed: np.ndarray = Q_SEED_TOOL_DOWN,
    margin: float = JOINT_LIMIT_MARGIN,
    step: float = 0.01,
) -> list[CourseProblem]:
    """Each course in world that cannot be laid, with where along it and why (the
    reason filled in: how far out of reach, joint limit, collision)."""
    points = part_points(part)
    overlap = base_overlap(points, X_WP)
    if overlap:
        raise AfpInputError(
            f"{part.path} at p_WP = {np.round(X_WP.translation(), 4).tolist()} m: {overlap}; "
            "place it elsewhere (--placement X,Y,Z,YAW_DEG, or auto)"
        )
    ik = FastIk(cell, margin)
    tree = cKDTree(points)
    X_PW = X_WP.inverse()
    problems = []
    seed = np.asarray(q_seed, dtype=float)
    for path in paths:
        reach = check_course(ik, path, seed, tree, X_PW, step=step, margin=margin)
        if reach.ok:
            seed = reach.q_start
            continue
        problem = reach.problem
        problem.reason = describe_problem(ik, problem, path, seed)
        problems.append(problem)
    return problems


def base_overlap(points_P: np.ndarray, X_WP: RigidTransform) -> str:
    """Why the part at X_WP cannot be there, or "": below the robot's mounting surface
    (z_W < 0), or into its base column (within BASE_RADIUS_M of z_W below BASE_HEIGHT_M),
    judged on points of the part's surface (part_points: no triangle straddles unseen)."""
    v_W = points_P @ X_WP.rotation().matrix().T + X_WP.translation()
    if v_W[:, 2].min() < -1e-6:
        return (
            f"the part reaches {v_W[:, 2].min() * 1e3:.0f} mm below the robot's mounting "
            "surface (z_W = 0)"
        )
    inside = (np.hypot(v_W[:, 0], v_W[:, 1]) < BASE_RADIUS_M) & (v_W[:, 2] < BASE_HEIGHT_M)
    if inside.any():
        return (
            f"the part overlaps the robot's base (within {BASE_RADIUS_M * 1e3:.0f} mm of its "
            f"axis below {BASE_HEIGHT_M * 1e3:.0f} mm), e.g. at "
            f"{np.round(v_W[inside][0], 3).tolist()} m"
        )
    return ""


def candidate_placements(
    part: PartMesh,
    courses_P: list[CoursePath],
    points_P: np.ndarray | None = None,
    upside_down: bool = False,
) -> list[PartPlacement]:
    """The poses searched: z_P up (down with `upside_down`: the part's −z skin laid), four
    yaws, the courses' centre at DISTANCES_M in front of the robot and their top at
    HEIGHTS_M; poses below the robot's mounting surface or into its base are left out
    (`base_overlap`)."""
    pts = np.concatenate([c.points_W for c in courses_P])
    points_P = part_points(part) if points_P is None else points_P
    roll = 180.0 if upside_down else 0.0
    out = []
    for yaw in YAWS_DEG:
        R = RollPitchYaw(np.radians(roll), 0.0, np.radians(yaw)).ToRotationMatrix()
        if upside_down:  # the courses' extent as turned over
            turned = pts @ R.matrix().T
            lo, hi = turned.min(axis=0), turned.max(axis=0)
            centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])
        else:
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            centre = R.matrix() @ np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])
        for x in DISTANCES_M:
            for z in HEIGHTS_M:
                p_WP = np.array([x, 0.0, z]) - centre
                if base_overlap(points_P, RigidTransform(R, p_WP)):
                    continue
                out.append(PartPlacement(p_WP=p_WP.round(6).tolist(), rpy_WP_deg=[roll, 0, yaw]))
    return out


def _in_world(paths_P: list[CoursePath], X_WP: RigidTransform) -> list[CoursePath]:
    R, p = X_WP.rotation().matrix(), X_WP.translation()
    return [CoursePath(c.points_W @ R.T + p, c.normals_W @ R.T, c.name) for c in paths_P]


def _score(ik, paths_W, tree, X_PW, step, margin, both_yaws, lift=LIFT_M):
    """(courses laid, smallest margin, clearance and dexterity over them, each reach)."""
    seed = Q_SEED_TOOL_DOWN
    n_ok, low_margin, low_clear, low_dex, reaches = 0, np.inf, np.inf, np.inf, []
    for path in paths_W:
        reach = check_course(
            ik,
            path,
            seed,
            tree,
            X_PW,
            step=step,
            margin=margin,
            exact_fallback=False,
            both_yaws=both_yaws,
            lift=lift,
        )
        reaches.append(reach)
        if reach.ok:
            n_ok += 1
            low_margin = min(low_margin, reach.margin_rad)
            low_clear = min(low_clear, reach.clearance_m)
            low_dex = min(low_dex, reach.dexterity_m)
            seed = reach.q_start
    return n_ok, low_margin, low_clear, low_dex, reaches


def choose_placement(
    cell: CellHandles,
    part: PartMesh,
    courses_P: list[CoursePath],
    margin: float = JOINT_LIMIT_MARGIN,
    finalists: int = 3,
    upside_down: bool = False,
) -> PlacementChoice:
    """The best candidate placement for laying `courses_P` (part frame), the part turned
    upside down if its −z skin is laid; see the module."""
    t0 = time.perf_counter()
    ik = FastIk(cell, margin)
    points = part_points(part)
    tree = cKDTree(points)
    candidates = candidate_placements(part, courses_P, points, upside_down)
    if not candidates:
        raise AfpInputError(
            f"{part.path}: no candidate placement keeps the part above the robot's mounting "
            "surface and out of its base; place it with --placement X,Y,Z,YAW_DEG"
        )
    # Coarse: every course up to COARSE_COURSES of them, evenly picked, at its start,
    # middle and end, the yaw the planner would pick (the lift-off points left to the finalists).
    pick = np.unique(np.linspace(0, len(courses_P) - 1, min(COARSE_COURSES, len(courses_P))))
    few = [courses_P[int(i)] for i in pick]
    coarse = []
    for placement in candidates:
        X_WP = placement.X_WP()
        step = max(c.length for c in few) / 2
        n_ok, m, c, d, _ = _score(
            ik, _in_world(few, X_WP), tree, X_WP.inverse(), step, margin, False, lift=0.0
        )
        coarse.append((_key(n_ok, m, c, d, _home_distance(placement, courses_P)), placement))
    coarse.sort(key=lambda r: r[0], reverse=True)
    best = None
    for _, placement in coarse[:finalists]:
        X_WP = placement.X_WP()
        n_ok, m, c, d, reaches = _score(
            ik, _in_world(courses_P, X_WP), tree, X_WP.inverse(), 0.02, margin, both_yaws=False
        )
        key = _key(n_ok, m, c, d, _home_distance(placement, courses_P))
        if best is None or key > best[0]:
            best = (key, placement, m, c, d, reaches)
    key, placement, m, c, d, reaches = best
    n_ok = key[0]
    problems = [r.problem for r in reaches if not r.ok]
    return PlacementChoice(
        placement=placement,
        courses_ok=n_ok,
        courses=len(courses_P),
        margin_rad=float(m),
        clearance_m=float(c),
        dexterity_m=float(d),
        candidates=len(candidates),
        wall_time_s=time.perf_counter() - t0,
        problems=problems,
    )
