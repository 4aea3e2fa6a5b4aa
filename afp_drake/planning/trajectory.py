"""Desired joint trajectories q_d(t) from courses (docs/design.md §4–5).

`plan_afp_trajectory(cell, courses, X_WC_start, config)` builds

1. the timed Cartesian reference of the roller contact frame C (`reference.py`): approach
   from the initial tool pose to a stand-off point above the first course, descent along
   the normal, the course at constant feed rate, retract, transfer at a clearance height
   to the next course, ..., final retract;
2. inverse kinematics with Drake's `InverseKinematics` at knots along it (position and
   orientation constraints, joint limits with a margin), each solve seeded with the
   previous solution so the arm stays on one branch; knots are refined where forward
   kinematics of the interpolated q_d strays from the reference;
3. q_d(t) as a C²-continuous cubic `PiecewisePolynomial` (so q̇_d and q̈_d are
   continuous), ready for a `TrajectorySource`.

Unreachable points fail with one `AfpInputError` naming the course, the point index, its
position and how far it is out of reach.
"""

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.trajectories import PiecewisePolynomial

from afp_drake.cell.plant import CellHandles
from afp_drake.errors import AfpInputError
from afp_drake.planning.ik import ToolPoseIk, solve_tool_pose
from afp_drake.planning.kinematics import (
    JOINT_LIMIT_MARGIN,
    Q_SEED_TOOL_DOWN,
)
from afp_drake.planning.reference import (
    CartesianReference,
    CoursePath,
    CourseSegment,
    FreeMotionSegment,
    HoldSegment,
    Phase,
    Segment,
    free_motion_duration,
    tool_rotation,
)


@dataclass
class TrajectoryConfig:
    """How courses become a timed reference and q_d (paper values where it has them)."""

    feed_rate: float = 0.01  # m/s (paper)
    #: s, smooth ramp from rest to the feed rate and back (2 s: the first and last 10 mm of a
    #: course at 0.01 m/s). A gentle start matters: the roller lands while the reference
    #: already feeds, and a 0.3 s ramp left Scenario I T1 at 0.54 mm / 5.3 % (2 s: 0.42 mm /
    #: 4.7 %). A course shorter than feed_rate × feed_ramp ramps over L / feed_rate
    #: instead: its two ramps meet at mid-course (`CourseSegment.ramp_for`).
    feed_ramp: float = 2.0
    standoff: float = 0.02  # m above the surface before descent / after retract
    transfer_clearance: float = 0.05  # m above the surface while moving between courses
    #: The planned motion's least clearance to the part (m; planning/motion_check.py): the
    #: arm and head everywhere, the roller wherever it does not press (hold, approach,
    #: descent, transfer). A plan that comes nearer is an error naming the course.
    min_motion_clearance: float = 0.002
    free_speed: float = 0.05  # m/s, peak Cartesian speed on free-motion segments
    free_angular_speed: float = 0.5  # rad/s, peak tool rotation rate on free motion
    min_free_duration: float = 0.5  # s
    knot_spacing_course: float = 0.2  # s between IK knots on a course
    knot_spacing_free: float = 0.1  # s between IK knots on free motion
    fk_tolerance: float = 1e-5  # m, refine knots until FK of q_d is this close
    max_refinements: int = 5  # rounds of knot refinement at most
    joint_margin: float = JOINT_LIMIT_MARGIN  # rad from the joint limits
    alternate_directions: bool = True  # lay course i+1 from the end near course i's end
    #: C's reference this far inside the part on courses (m): the roller's compression at
    #: the desired force (see reference.CourseSegment).
    contact_depth: float = 0.0
    #: s at rest at the end of each course, still under force control, while the force
    #: set-point ramps down to controller.unload_force (the controlled unload; 0: none,
    #: the retract starts under the full force).
    unload_time: float = 0.5
    #: C's reference depth (m) at the end of the unload: it rises along the normal from
    #: contact_depth to this one (the roller's compression at the unload force), so that
    #: the position branch takes over where the roller is.
    unload_depth: float = 0.0
    #: The touch-down: every landing ends with a descent along the normal from this far
    #: above the course start (m) in `touchdown_time` (quintic), so that the roller meets
    #: the part slowly (0: off; the paper's set-up then puts q_d on the course from t = 0
    #: and the roller lands at the approach's speed, ~50 mm/s in Scenario II).
    #: Scenario II Test 3 PID+NN: off, 35 % landing overshoot (a 50 mm/s impact);
    #: 5 mm in 0.6 s (~9 mm/s at contact): 1.8 %.
    touchdown_standoff: float = 0.005
    touchdown_time: float = 0.6  # s
    #: In the paper's set-up (no planned approach), q_d holds at `standoff` this long
    #: first (s), then descends and touches down: the free motion is the response to the
    #: initial error, and its overshoot (6 mm in Scenario II) stays clear of the part.
    touchdown_hold: float = 2.0
    #: The landing: the touch-down, force-guarded (contact detection armed, the force
    #: set-point at controller.unload_force), ends on the surface (C at zero compression)
    #: at the course's start, then this long at rest there (s), under force control, while C's
    #: reference sinks to contact_depth and the force set-point ramps from
    #: controller.unload_force to f_d (the unload backwards); then the feed. The roller
    #: first touches the part at the course's start, and the course begins at f_d.
    #: 0: no landing (the touch-down ends at contact_depth, the course begins at once).
    land_time: float = 0.5

    def validate(self) -> None:
        for name in (
            "feed_rate",
            "feed_ramp",
            "standoff",
            "transfer_clearance",
            "free_speed",
            "free_angular_speed",
            "min_free_duration",
            "knot_spacing_course",
            "knot_spacing_free",
            "fk_tolerance",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise AfpInputError(f"trajectory.{name} = {v!r} must be a positive number")
        if not (np.isfinite(self.contact_depth) and 0 <= self.contact_depth < 0.01):
            raise AfpInputError(
                f"trajectory.contact_depth = {self.contact_depth!r} must be in [0, 0.01) m"
            )
        for name in ("touchdown_standoff", "touchdown_time", "touchdown_hold", "land_time"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0 <= v <= 10):
                raise AfpInputError(f"trajectory.{name} = {v!r} must be in [0, 10]")
        if self.touchdown_standoff >= self.standoff:
            raise AfpInputError(
                f"trajectory.touchdown_standoff = {self.touchdown_standoff} must be below "
                f"standoff = {self.standoff} m"
            )
        if not (np.isfinite(self.unload_time) and 0 <= self.unload_time <= 10):
            raise AfpInputError(
                f"trajectory.unload_time = {self.unload_time!r} must be in [0, 10] s"
            )
        if not (np.isfinite(self.unload_depth) and 0 <= self.unload_depth <= self.contact_depth):
            raise AfpInputError(
                f"trajectory.unload_depth = {self.unload_depth!r} must be in "
                f"[0, contact_depth = {self.contact_depth}] m"
            )
        if self.joint_margin < 0:
            raise AfpInputError(f"trajectory.joint_margin = {self.joint_margin} must be ≥ 0")
        m = self.min_motion_clearance
        if not (np.isfinite(m) and 0 <= m <= 0.05):
            raise AfpInputError(f"trajectory.min_motion_clearance = {m!r} must be in [0, 0.05] m")


@dataclass
class JointTrajectory:
    """q_d(t) and what produced it."""

    q_d: PiecewisePolynomial
    reference: CartesianReference
    knot_times: np.ndarray
    knot_q: np.ndarray  # 6 × K
    q_start: np.ndarray
    flips: list[bool] = field(default_factory=list)
    stats: dict = field(default_factory=dict)

    @property
    def v_d(self) -> PiecewisePolynomial:
        return self.q_d.derivative(1)

    @property
    def end_time(self) -> float:
        return self.q_d.end_time()


def _X_above(X_WC: RigidTransform, height: float) -> RigidTransform:
    """The same pose moved `height` back along the tool axis (away from the part)."""
    z = X_WC.rotation().matrix()[:, 2]
    return RigidTransform(X_WC.rotation(), X_WC.translation() - height * z)


def build_reference(
    paths: list[CoursePath],
    flips: list[bool],
    config: TrajectoryConfig,
    X_WC_start: RigidTransform | None = None,
    hold_at_start: float = 0.0,
) -> CartesianReference:
    """Approach (if X_WC_start is given) → [descent, course, retract, transfer]…"""
    c = config
    segs: list[Segment] = []
    t = 0.0

    def add(seg: Segment):
        nonlocal t
        segs.append(seg)
        t = seg.t1

    def free(X_a, X_b, phase, course_index, min_d=c.min_free_duration):
        T = free_motion_duration(X_a, X_b, c.free_speed, c.free_angular_speed, min_d)
        add(FreeMotionSegment(t, t + T, phase, course_index, X_a=X_a, X_b=X_b))

    def descend(X_pre, X_start, course_index):
        """Stand-off → course start; the last touchdown_standoff in touchdown_time."""
        if c.touchdown_standoff <= 0:
            free(X_pre, X_start, Phase.DESCENT, course_index)
            return
        X_td = touchdown_start(X_start)
        free(X_pre, X_td, Phase.DESCENT, course_index)
        touch_down(X_td, X_start, course_index)

    def touchdown_start(X_start):
        """touchdown_standoff above the surface (with a landing) or the compression."""
        above = c.touchdown_standoff + (c.contact_depth if c.land_time > 0 else 0.0)
        return _X_above(X_start, above)

    def touch_down(X_td, X_start, course_index):
        """The last touchdown_standoff in touchdown_time, onto the surface, then the
        landing (land_time) to the compression; without a landing, to the compression."""
        T = max(c.touchdown_time, 1e-3)
        if c.land_time <= 0:
            add(FreeMotionSegment(t, t + T, Phase.DESCENT, course_index, X_a=X_td, X_b=X_start))
            return
        X_surface = _X_above(X_start, c.contact_depth)
        add(FreeMotionSegment(t, t + T, Phase.TOUCHDOWN, course_index, X_a=X_td, X_b=X_surface))
        add(
            FreeMotionSegment(
                t, t + c.land_time, Phase.LAND, course_index, X_a=X_surface, X_b=X_start
            )
        )

    for i, (path, flip) in enumerate(zip(paths, flips, strict=True)):
        p0, n0, t0 = path.at(0.0)
        X_start = RigidTransform(tool_rotation(n0, t0, flip), p0 - c.contact_depth * n0)
        X_pre = _X_above(X_start, c.standoff)
        if i == 0:
            if X_WC_start is not None:
                if hold_at_start > 0:
                    add(HoldSegment(t, t + hold_at_start, Phase.HOLD, 0, X=X_WC_start))
                free(X_WC_start, X_pre, Phase.APPROACH, 0)
                descend(X_pre, X_start, 0)
            elif c.touchdown_standoff > 0:  # the paper's set-up, landing slowly
                # q_d waits at the stand-off (the free motion is the response to the
                # initial error there, its overshoot clear of the part), then descends
                # and touches down.
                hold = max(hold_at_start, c.touchdown_hold)
                if hold > 0:
                    add(HoldSegment(t, t + hold, Phase.HOLD, 0, X=X_pre))
                descend(X_pre, X_start, 0)
            elif hold_at_start > 0:
                add(HoldSegment(t, t + hold_at_start, Phase.HOLD, 0, X=X_start))
        else:
            prev = segs[-1].pose(segs[-1].t1)  # retract pose above the previous course
            X_high_prev = _X_above(prev, c.transfer_clearance - c.standoff)
            X_high_next = _X_above(X_start, c.transfer_clearance)
            free(prev, X_high_prev, Phase.RETRACT, i - 1)
            free(X_high_prev, X_high_next, Phase.TRANSFER, i)
            free(X_high_next, X_pre, Phase.DESCENT, i)
            descend(X_pre, X_start, i)
        T = CourseSegment.duration_for(path.length, c.feed_rate, c.feed_ramp)
        add(
            CourseSegment(
                t,
                t + T,
                Phase.COURSE,
                i,
                path=path,
                feed_rate=c.feed_rate,
                ramp=c.feed_ramp,
                depth=c.contact_depth,
                flip_yaw=flip,
            )
        )
        X_end = segs[-1].pose(segs[-1].t1)
        if c.unload_time > 0:  # at rest on the course's end while the force ramps down
            X_unloaded = _X_above(X_end, c.contact_depth - c.unload_depth)
            add(FreeMotionSegment(t, t + c.unload_time, Phase.UNLOAD, i, X_a=X_end, X_b=X_unloaded))
            X_end = X_unloaded
        free(X_end, _X_above(X_end, c.standoff), Phase.RETRACT, i)
    return CartesianReference(segs)


def _describe_unreachable(ik: ToolPoseIk, seg: Segment, t: float, X: RigidTransform, seed) -> str:
    p = X.translation()
    dist = ik.distance_out_of_reach(X, seed)
    where = f"at t = {t:.3f} s ({seg.phase.name.lower()})"
    if isinstance(seg, CourseSegment):
        # Name the course's own point nearest to the failing sample.
        k = int(np.argmin(np.linalg.norm(seg.path.points_W - p, axis=1)))
        s, _ = seg.arc_length(t)
        where = f"course {seg.path.name}, point {k} (s = {float(s):.4f} m along the course)"
        p = seg.path.points_W[k]
    reach = (
        f"{dist * 1e3:.1f} mm out of reach with the tool along the normal"
        if dist > 1e-5
        else "reachable only outside the joint limits (margin included) or on another branch"
    )
    return f"{where} at {np.round(p, 4).tolist()} m is not reachable: {reach}"


def _knot_times(seg: Segment, config: TrajectoryConfig) -> np.ndarray:
    spacing = (
        config.knot_spacing_course if isinstance(seg, CourseSegment) else config.knot_spacing_free
    )
    n = max(2, int(np.ceil(seg.duration / spacing)) + 1)
    times = np.linspace(seg.t0, seg.t1, n)
    if isinstance(seg, CourseSegment):
        # Denser knots inside the feed ramps, where ṡ changes fast.
        # (every 0.1 s: the spline's velocity must follow ṡ there, not only its position).
        r = seg.feed_ramp  # at most half the course's duration
        k = max(5, int(np.ceil(r / 0.1)) + 1)
        extra = np.concatenate([seg.t0 + np.linspace(0, r, k), seg.t1 - np.linspace(0, r, k)])
        times = np.unique(np.concatenate([times, extra]))
        # Near-coincident knots (grids that meet up to rounding) make the C² spline ring:
        # drop interior knots closer than 1 ms to the knot before, keep both ends.
        keep = np.concatenate([[True], np.diff(times) > 1e-3])
        keep[-1] = True  # the segment's end stays…
        if len(times) > 2 and times[-1] - times[-2] <= 1e-3:
            keep[-2] = False  # …and its too-close predecessor goes
        times = times[keep]
    return times


def plan_joint_trajectory(
    cell: CellHandles,
    reference: CartesianReference,
    q_start: np.ndarray,
    config: TrajectoryConfig,
) -> JointTrajectory:
    """IK along the reference at knots, refined until FK(q_d) follows within tolerance."""
    t_wall = time.perf_counter()
    ik = ToolPoseIk(cell, config.joint_margin)
    times: list[float] = []
    qs: list[np.ndarray] = []
    seed = np.asarray(q_start, dtype=float)
    for seg in reference.segments:
        for t in _knot_times(seg, config):
            if times and t <= times[-1] + 1e-12:
                continue
            X = seg.pose(float(t))
            q, ok = ik.solve(X, seed)
            if not ok:
                raise AfpInputError(_describe_unreachable(ik, seg, float(t), X, seed))
            times.append(float(t))
            qs.append(q)
            seed = q
    T = np.array(times)
    Q = np.array(qs).T
    refinements = 0
    for _ in range(config.max_refinements):
        q_d = _fit(T, Q)
        mids = 0.5 * (T[:-1] + T[1:])
        bad = []
        for k, t in enumerate(mids):
            X_ref = reference.pose(float(t))
            err = np.linalg.norm(ik.fk(q_d.value(t).ravel()).translation() - X_ref.translation())
            if err > config.fk_tolerance:
                bad.append(k)
        if not bad:
            break
        refinements += 1
        new_t, new_q = [], []
        for k in bad:
            t = float(mids[k])
            X = reference.pose(t)
            q, ok = ik.solve(X, 0.5 * (Q[:, k] + Q[:, k + 1]))
            if not ok:
                raise AfpInputError(
                    _describe_unreachable(ik, reference.segment_at(t), t, X, Q[:, k])
                )
            new_t.append(t)
            new_q.append(q)
        T = np.concatenate([T, new_t])
        Q = np.concatenate([Q, np.array(new_q).T], axis=1)
        order = np.argsort(T)
        T, Q = T[order], Q[:, order]
    q_d = _fit(T, Q)
    return JointTrajectory(
        q_d=q_d,
        reference=reference,
        knot_times=T,
        knot_q=Q,
        q_start=np.asarray(q_start, dtype=float),
        stats={
            "ik_solves": ik.solves,
            "knots": len(T),
            "refinements": refinements,
            "wall_time_s": time.perf_counter() - t_wall,
        },
    )


def _fit(T: np.ndarray, Q: np.ndarray) -> PiecewisePolynomial:
    """C² cubic spline through the knots, at rest at both ends."""
    zero = np.zeros((Q.shape[0], 1))
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(T, Q, zero, zero)


def choose_flips(
    cell: CellHandles, paths: list[CoursePath], q_seed: np.ndarray, margin: float
) -> tuple[list[bool], np.ndarray]:
    """Per course, the tool yaw (feed along +x_C or −x_C) reachable at its start nearest to
    the running seed; returns the flips and the IK solution at the first course start."""
    ik = ToolPoseIk(cell, margin)
    flips, q_first = [], None
    seed = np.asarray(q_seed, dtype=float)
    for path in paths:
        p0, n0, t0 = path.at(0.0)
        options = []
        for flip in (False, True):
            X = RigidTransform(tool_rotation(n0, t0, flip), p0)
            q, ok = ik.solve(X, seed)
            if ok:
                options.append((np.linalg.norm(q - seed), flip, q))
        if not options:
            X = RigidTransform(tool_rotation(n0, t0, False), p0)
            dist = min(
                ik.distance_out_of_reach(RigidTransform(tool_rotation(n0, t0, f), p0), seed)
                for f in (False, True)
            )
            raise AfpInputError(
                f"course {path.name}, point 0 at {np.round(p0, 4).tolist()} m is not reachable "
                f"with the tool along the normal ({dist * 1e3:.1f} mm out of reach)"
                if dist > 1e-5
                else f"course {path.name}, point 0 at {np.round(X.translation(), 4).tolist()} m "
                "is reachable only outside the joint limits (margin included)"
            )
        _, flip, q = min(options, key=lambda o: o[0])
        flips.append(flip)
        if q_first is None:
            q_first = q
        seed = q
    return flips, q_first


def order_courses(paths: list[CoursePath], alternate: bool) -> list[CoursePath]:
    """Boustrophedon: each next course starts at its end nearest the previous end."""
    if not alternate:
        return list(paths)
    out = [paths[0]]
    for path in paths[1:]:
        end = out[-1].at(out[-1].length)[0]
        start, finish = path.at(0.0)[0], path.at(path.length)[0]
        out.append(
            path if np.linalg.norm(start - end) <= np.linalg.norm(finish - end) else path.reversed()
        )
    return out


def initial_configuration(
    cell: CellHandles, X_WC: RigidTransform, q_seed: np.ndarray, margin: float
) -> np.ndarray:
    """The robot configuration for an initial tool pose (same IK); clear error if none."""
    q, ok = solve_tool_pose(cell.plant, cell.contact_frame, X_WC, q_seed, 1e-7, 1e-6, margin)
    if not ok:
        ik = ToolPoseIk(cell, margin)
        dist = ik.distance_out_of_reach(X_WC, q_seed)
        raise AfpInputError(
            f"initial tool pose at {np.round(X_WC.translation(), 4).tolist()} m is not "
            f"reachable ({dist * 1e3:.1f} mm out of reach with that orientation)"
        )
    return q


def plan_afp_trajectory(
    cell: CellHandles,
    paths: list[CoursePath],
    X_WC_start: RigidTransform | None,
    config: TrajectoryConfig | None = None,
    q_seed: np.ndarray | None = None,
    hold_at_start: float = 0.0,
) -> JointTrajectory:
    """Courses → timed reference → q_d. With X_WC_start=None the reference starts on the
    first course (the paper's scenario set-up); otherwise it plans a smooth approach."""
    config = config or TrajectoryConfig()
    config.validate()
    if not paths:
        raise AfpInputError("no courses to plan")
    seed = Q_SEED_TOOL_DOWN if q_seed is None else np.asarray(q_seed, dtype=float)
    if X_WC_start is not None:
        seed = initial_configuration(cell, X_WC_start, seed, config.joint_margin)
    ordered = order_courses(paths, config.alternate_directions)
    flips, q_first = choose_flips(cell, ordered, seed, config.joint_margin)
    reference = build_reference(ordered, flips, config, X_WC_start, hold_at_start)
    q_start = seed if X_WC_start is not None else q_first
    traj = plan_joint_trajectory(cell, reference, q_start, config)
    traj.flips = flips
    return traj
