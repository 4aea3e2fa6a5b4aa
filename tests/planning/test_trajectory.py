"""Desired trajectories: IK along courses with the tool normal to the surface."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.errors import AfpInputError
from afp_drake.planning.ik import ToolPoseIk
from afp_drake.planning.kinematics import JOINT_LIMIT_MARGIN, Q_SEED_TOOL_DOWN, joint_bounds
from afp_drake.planning.reference import (
    CoursePath,
    CourseSegment,
    HoldSegment,
    Phase,
    quintic,
    tool_rotation,
)
from afp_drake.planning.trajectory import (
    TrajectoryConfig,
    _describe_unreachable,
    _knot_times,
    build_reference,
    initial_configuration,
    plan_afp_trajectory,
)

# Analytic fixture: a cylinder of radius R with its axis along y; courses run around it
# (chordwise, like the blade's), one tow width apart.
R_CYL = 0.30
AXIS_X, AXIS_Z = 0.38, -0.10
FEED = 0.01


def cylinder_course(y: float, th0=0.30, th1=-0.30, n=60) -> CoursePath:
    th = np.linspace(th0, th1, n)
    p = np.c_[AXIS_X + R_CYL * np.sin(th), np.full(n, y), AXIS_Z + R_CYL * np.cos(th)]
    normals = np.c_[np.sin(th), np.zeros(n), np.cos(th)]
    return CoursePath(p, normals, f"y{y * 1e3:+.0f}mm")


def cylinder_normal(p):
    d = np.array([p[0] - AXIS_X, 0.0, p[2] - AXIS_Z])
    return d / np.linalg.norm(d)


@pytest.fixture(scope="module")
def cell():
    return add_afp_cell(DiagramBuilder(), CellConfig())


#: Where the `planned` fixture's approach starts.
X_WC0_PLANNED = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.40, 0.10, 0.35])


def _two_courses():
    return [cylinder_course(0.0), cylinder_course(0.010)]


@pytest.fixture  # function scope: a module fixture maps `make mutate`'s mutants to the
# first test that asks for it only
def planned(cell):
    """Two courses with approach, transfer and retract."""
    return plan_afp_trajectory(
        cell, _two_courses(), X_WC0_PLANNED, TrajectoryConfig(feed_rate=FEED)
    )


def _fk(cell, context, q):
    cell.plant.SetPositions(context, q)
    return cell.plant.CalcRelativeTransform(context, cell.plant.world_frame(), cell.contact_frame)


def test_fk_of_q_d_reproduces_reference_at_1khz(cell, planned):
    context = cell.plant.CreateDefaultContext()
    ref = planned.reference
    times = np.arange(0.0, planned.end_time, 1e-3)
    Q = planned.q_d.vector_values(times)
    worst_p = worst_axis = 0.0
    for k, t in enumerate(times):
        X = _fk(cell, context, Q[:, k])
        X_ref = ref.pose(t)
        worst_p = max(worst_p, np.linalg.norm(X.translation() - X_ref.translation()))
        if ref.phase(t) == Phase.COURSE:
            # tool axis (z_C) against the analytic inward normal at the actual point
            n = cylinder_normal(X.translation())
            cos = np.clip(-X.rotation().matrix()[:, 2] @ n, -1, 1)
            worst_axis = max(worst_axis, np.degrees(np.arccos(cos)))
    assert worst_p < 0.05e-3, f"contact point off the reference by {worst_p * 1e3:.4f} mm"
    assert worst_axis < 0.2, f"tool axis off the normal by {worst_axis:.3f}°"


def test_speed_along_course_is_feed_rate(cell, planned):
    context = cell.plant.CreateDefaultContext()
    for seg in planned.reference.course_segments():
        # the steady part, between the feed ramps
        times = np.arange(seg.t0 + seg.ramp + 0.01, seg.t1 - seg.ramp - 0.01, 1e-3)
        Q = planned.q_d.vector_values(times)
        p = np.array([_fk(cell, context, Q[:, k]).translation() for k in range(len(times))])
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / 1e-3
        assert_allclose(speed, FEED, rtol=0.01)


def test_joint_limits_margin_and_no_branch_flips(cell, planned):
    times = np.arange(0.0, planned.end_time, 1e-3)
    Q = planned.q_d.vector_values(times)
    lower = cell.plant.GetPositionLowerLimits()
    upper = cell.plant.GetPositionUpperLimits()
    margin = TrajectoryConfig().joint_margin
    assert (Q >= lower[:, None] + margin - 1e-6).all()
    assert (Q <= upper[:, None] - margin + 1e-6).all()
    # A branch flip would move some joint by a large step between 1 ms samples.
    assert np.abs(np.diff(Q, axis=1)).max() < 2e-3
    v = planned.v_d.vector_values(times)
    assert np.abs(v).max() < 1.257, "within the drives' 72°/s"


def test_q_d_and_v_d_continuous_at_knots(planned):
    eps = 1e-9
    for t in planned.knot_times[1:-1]:
        assert_allclose(planned.q_d.value(t - eps), planned.q_d.value(t + eps), atol=1e-8)
        assert_allclose(planned.v_d.value(t - eps), planned.v_d.value(t + eps), atol=1e-6)
    # at rest at both ends
    assert_allclose(planned.v_d.value(0.0), 0.0, atol=1e-12)
    assert_allclose(planned.v_d.value(planned.end_time), 0.0, atol=1e-12)


def test_free_motion_keeps_clear_of_the_part(cell, planned):
    """Away from the courses the contact point stays above the surface (no collision)."""
    ref = planned.reference
    for t in np.arange(0.0, planned.end_time, 0.01):
        if ref.phase(t) in (Phase.APPROACH, Phase.TRANSFER):
            p = ref.pose(t).translation()
            clearance = np.hypot(p[0] - AXIS_X, p[2] - AXIS_Z) - R_CYL
            assert clearance > 0.9 * TrajectoryConfig().standoff


def test_sequence_alternates_directions(planned):
    segs = planned.reference.course_segments()
    end_first = segs[0].path.at(segs[0].path.length)[0]
    start_second = segs[1].path.at(0.0)[0]
    assert np.linalg.norm(end_first - start_second) < 0.011


def test_feed_ramp_profile():
    """s(t) ramps from rest with a quintic smooth-step velocity and covers the course."""
    path = cylinder_course(0.0)
    T = CourseSegment.duration_for(path.length, FEED, 0.3)
    seg = CourseSegment(0.0, T, Phase.COURSE, 0, path=path, feed_rate=FEED, ramp=0.3)
    s, sdot = seg.arc_length(np.array([0.0, 0.15, 0.3, T / 2, T - 0.15, T]))
    assert_allclose(s[[0, -1]], [0.0, path.length], atol=1e-12)
    assert_allclose(sdot, FEED * np.array([0, quintic(0.5)[0], 1, 1, quintic(0.5)[0], 0]))


def test_unreachable_course_point_is_named(cell):
    far = cylinder_course(0.0, th0=0.30, th1=-1.2, n=80)  # runs far past the arm's reach
    far.name = "T99"
    with pytest.raises(AfpInputError) as err:
        plan_afp_trajectory(cell, [far], None, TrajectoryConfig())
    msg = str(err.value)
    assert "course T99, point" in msg
    assert "mm out of reach" in msg or "joint limits" in msg
    # the named point is one of the course's own points, and its position is printed
    k = int(msg.split("point ")[1].split(" ")[0])
    assert 0 <= k < len(far.points_W)
    assert str(np.round(far.points_W[k], 4).tolist()) in msg


def test_unreachable_initial_pose_is_named(cell):
    X_far = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [1.5, 0.0, 0.3])
    with pytest.raises(
        AfpInputError, match=r"initial tool pose at \[1\.5, 0\.0, 0\.3\] m .*mm out of reach"
    ):
        plan_afp_trajectory(cell, [cylinder_course(0.0)], X_far, TrajectoryConfig())


def test_bad_trajectory_config_is_named(cell):
    with pytest.raises(AfpInputError, match="trajectory.feed_rate"):
        plan_afp_trajectory(cell, [cylinder_course(0.0)], None, TrajectoryConfig(feed_rate=-1))


def test_vectorised_samples_equal_the_poses(planned):
    """The task-frame source samples each segment vectorised; it must equal pose(t)."""
    for seg in planned.reference.segments:
        times = np.linspace(seg.t0, seg.t1, 7)
        p, R, contact = seg.sample(times)
        for k, t in enumerate(times):
            X = seg.pose(float(t))
            assert_allclose(p[k], X.translation(), atol=1e-12)
            assert_allclose(R[k], X.rotation().matrix(), atol=1e-9)
            assert_allclose(contact[k], seg.contact_point(float(t)), atol=1e-12)


def test_trimmed_course_keeps_the_curve_and_drops_the_ends():
    path = cylinder_course(0.0)
    dut = path.trimmed(0.01)
    assert dut.length == pytest.approx(path.length - 0.02, abs=1e-6)
    for s in np.linspace(0, dut.length, 9):
        p, n, _ = dut.at(s)
        assert np.hypot(p[0] - AXIS_X, p[2] - AXIS_Z) == pytest.approx(R_CYL, abs=1e-6)
        assert_allclose(n, cylinder_normal(p), atol=1e-5)
    with pytest.raises(AfpInputError, match="too short"):
        path.trimmed(path.length)


def test_default_blade_placement_reaches_all_six_courses():
    """The reach check of the scenario placement: T1-T6 with approach, transfers and
    retracts, tool normal to the surface, within the joint limits' margin."""
    from afp_drake.sim.presets import preset
    from afp_drake.sim.scenario import scenario_paths

    config = preset("I", 1, "pid-nn")
    cell = add_afp_cell(DiagramBuilder(), config.cell)
    paths = scenario_paths(config)
    # Named as the plan names them; the paper's T1-T6 are their aliases.
    assert [p.name for p in paths] == ["T36", "T30", "T24", "T18", "T12", "T06"]
    traj = plan_afp_trajectory(cell, paths, None, config.trajectory)
    assert len(traj.reference.course_segments()) == 6
    margin = config.trajectory.joint_margin
    Q = traj.knot_q
    assert (Q >= cell.plant.GetPositionLowerLimits()[:, None] + margin - 1e-6).all()
    assert (Q <= cell.plant.GetPositionUpperLimits()[:, None] - margin + 1e-6).all()


def test_sampled_signal_source_is_the_zero_order_hold_of_its_samples():
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from afp_drake.planning.task_frame import SampledSignalSource

    dt = 1e-3
    times = np.arange(0.0, 0.05 + 0.5 * dt, dt)
    values = np.vstack([np.sin(40 * times), times**2, np.round(times * 100)])
    ours = SampledSignalSource(times, values)
    drake = TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, values))
    ours_context, drake_context = ours.CreateDefaultContext(), drake.CreateDefaultContext()
    # Sample times as the simulator makes them (k · dt), between samples, and before.
    for t in [k * dt for k in range(len(times) - 1)] + [0.0123, 0.04999, -1.0]:
        ours_context.SetTime(t)
        drake_context.SetTime(t)
        expected = drake.get_output_port().Eval(drake_context)
        np.testing.assert_array_equal(ours.get_output_port().Eval(ours_context), expected)
    # From the last sample on, the last sample is held (Drake's polynomial holds the one
    # before it: its last break closes a segment).
    for t in (times[-1], 0.2):
        ours_context.SetTime(t)
        np.testing.assert_array_equal(ours.get_output_port().Eval(ours_context), values[:, -1])
    with pytest.raises(ValueError, match="uniformly"):
        SampledSignalSource(np.array([0.0, 1e-3, 3e-3]), np.zeros((1, 3)))


def test_each_course_ends_with_an_unload_before_the_retract():
    from afp_drake.planning.task_frame import TASK_FRAME_SLICES, sample_reference

    path = CoursePath(
        np.c_[np.linspace(0, 0.05, 20), np.zeros(20), np.zeros(20)],
        np.tile([0.0, 0.0, 1.0], (20, 1)),
        "flat",
    )
    config = TrajectoryConfig(contact_depth=0.0007, unload_depth=0.0002, unload_time=0.5)
    ref = build_reference([path], [False], config)
    phases = [s.phase for s in ref.segments]
    k = phases.index(Phase.UNLOAD)
    assert phases[k - 1] == Phase.COURSE and phases[k + 1] == Phase.RETRACT
    unload = ref.segments[k]
    assert unload.duration == pytest.approx(0.5)
    # C's reference rises from f_d's compression to the unload force's, along the normal.
    rise = unload.pose(unload.t1).translation() - unload.pose(unload.t0).translation()
    assert_allclose(rise, [0.0, 0.0, 0.0005], atol=1e-12)
    times, values = sample_reference(ref)
    armed = values[TASK_FRAME_SLICES["force_armed"]][0]
    progress = values[TASK_FRAME_SLICES["unload"]][0]
    in_unload = (times > unload.t0) & (times < unload.t1)
    assert (armed[in_unload] == 1.0).all() and (armed[times > unload.t1 + 1e-3] == 0.0).all()
    assert (np.diff(progress[in_unload]) >= 0).all() and progress[in_unload].max() > 0.99
    course = ref.segments[k - 1]
    assert (progress[(times > course.t0) & (times < unload.t0)] == 0.0).all()
    none = build_reference([path], [False], TrajectoryConfig(unload_time=0.0))
    assert Phase.UNLOAD not in [s.phase for s in none.segments]


def test_every_landing_ends_with_a_slow_touch_down():
    from afp_drake.planning.task_frame import TASK_FRAME_SLICES, sample_reference

    path = CoursePath(
        np.c_[np.linspace(0, 0.05, 20), np.zeros(20), np.zeros(20)],
        np.tile([0.0, 0.0, 1.0], (20, 1)),
        "flat",
    )
    config = TrajectoryConfig(
        touchdown_standoff=0.005,
        touchdown_time=0.6,
        touchdown_hold=2.0,
        contact_depth=0.0007,
        land_time=0.5,
    )
    # The paper's set-up: q_d waits at the stand-off above the course start, descends,
    # touches down onto the surface and lands (sinks to the compression) at rest.
    ref = build_reference([path], [False], config)
    hold, descent, touch, land, course = ref.segments[:5]
    assert hold.phase == Phase.HOLD and hold.duration == pytest.approx(2.0)
    assert_allclose(hold.pose(0.0).translation(), [0.0, 0.0, config.standoff - 0.0007])
    assert descent.phase == Phase.DESCENT
    assert touch.phase == Phase.TOUCHDOWN and touch.duration == pytest.approx(0.6)
    assert land.phase == Phase.LAND and land.duration == pytest.approx(0.5)
    assert course.phase == Phase.COURSE
    drop = touch.pose(touch.t0).translation() - touch.pose(touch.t1).translation()
    assert_allclose(drop, [0.0, 0.0, 0.005], atol=1e-12)
    assert_allclose(touch.pose(touch.t1).translation(), [0.0, 0.0, 0.0], atol=1e-12)  # surface
    sink = land.pose(land.t0).translation() - land.pose(land.t1).translation()
    assert_allclose(sink, [0.0, 0.0, 0.0007], atol=1e-12)
    assert_allclose(land.pose(land.t1).translation(), course.pose(course.t0).translation())
    # Force-guarded: armed from the touch-down on, f_d at the unload force, then ramping up.
    times, values = sample_reference(ref)
    armed = values[TASK_FRAME_SLICES["force_armed"]][0]
    unload = values[TASK_FRAME_SLICES["unload"]][0]
    in_touch = (times > touch.t0) & (times < touch.t1)
    in_land = (times > land.t0) & (times < land.t1)
    assert (armed[times < touch.t0 - 1e-3] == 0.0).all()
    assert (armed[in_touch | in_land] == 1.0).all()
    assert (unload[in_touch] == 1.0).all()
    assert (np.diff(unload[in_land]) <= 0).all() and unload[in_land].min() < 0.01
    # A planned approach and each transfer: the last 5 mm of the descent in 0.6 s too.
    start = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, 0.1])
    ref = build_reference([path, path.reversed()], [False, False], config, start)
    for k, seg in enumerate(ref.segments):
        if seg.phase == Phase.COURSE:
            touch, land = ref.segments[k - 2 : k]
            assert touch.phase == Phase.TOUCHDOWN and touch.duration == pytest.approx(0.6)
            assert land.phase == Phase.LAND
            drop = touch.pose(touch.t0).translation() - touch.pose(touch.t1).translation()
            assert np.linalg.norm(drop) == pytest.approx(0.005)
    # Without a landing: the touch-down ends at the compression, unguarded.
    ref = build_reference([path], [False], dataclasses.replace(config, land_time=0.0))
    touch, course = ref.segments[2:4]
    assert touch.phase == Phase.DESCENT and course.phase == Phase.COURSE
    assert_allclose(touch.pose(touch.t1).translation(), course.pose(course.t0).translation())
    with pytest.raises(AfpInputError, match="touchdown_standoff"):
        TrajectoryConfig(touchdown_standoff=0.03).validate()


# --- the pieces: knots, the description of an unreachable sample, the initial pose -----


def test_knots_are_the_fewest_evenly_spaced_within_their_spacing(planned):
    config = TrajectoryConfig(feed_rate=FEED)
    short = HoldSegment(t0=1.0, t1=1.04, phase=Phase.HOLD, X=RigidTransform())
    for seg in [*planned.reference.segments, short]:
        times = _knot_times(seg, config)
        assert times[0] == seg.t0 and times[-1] == seg.t1
        if not isinstance(seg, CourseSegment):
            # the fewest intervals of at most knot_spacing_free (0.1 s), all equal
            intervals = max(1, int(np.ceil(seg.duration / config.knot_spacing_free)))
            assert len(times) == intervals + 1, seg.phase
            assert_allclose(np.diff(times), seg.duration / intervals, rtol=1e-12)
            continue
        gaps = np.diff(times)
        assert gaps.max() <= config.knot_spacing_course + 1e-12 and gaps.min() > 1e-3
        r = seg.feed_ramp
        for lo, hi in ((seg.t0, seg.t0 + r), (seg.t1 - r, seg.t1)):
            inside = times[(times >= lo - 1e-12) & (times <= hi + 1e-12)]
            # every 0.1 s at most in a feed ramp (a knot of the course's grid within 1 ms
            # of one of the ramp's stands for it)
            n = max(4, int(np.ceil(r / 0.1 - 1e-12)))
            assert len(inside) >= n + 1 and np.diff(inside).max() <= r / n + 1e-3
    # a short ramp, the course's grid outside it: at least four intervals, all equal
    course = CourseSegment(
        t0=0.0, t1=18.2, phase=Phase.COURSE, path=cylinder_course(0.0), feed_rate=FEED, ramp=0.2
    )
    assert course.feed_ramp == pytest.approx(0.2)
    times = _knot_times(course, dataclasses.replace(config, knot_spacing_course=1.0))
    assert_allclose(times[:5], np.linspace(0.0, 0.2, 5), rtol=1e-12)
    assert_allclose(times[-5:], 18.2 - np.linspace(0.2, 0.0, 5), rtol=1e-12)
    # between them the course's grid: ceil(18.2 / 1.0) equal intervals
    assert_allclose(times[5:-5], np.linspace(0.0, 18.2, 20)[1:-1], rtol=1e-12)


def test_an_unreachable_sample_is_described_word_for_word(cell):
    ik = ToolPoseIk(cell, JOINT_LIMIT_MARGIN)
    X_far = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [1.2, 0.1, 0.3])
    hold = HoldSegment(t0=1.0, t1=2.0, phase=Phase.HOLD, X=X_far)
    dist = ik.distance_out_of_reach(X_far, Q_SEED_TOOL_DOWN)
    assert 0.3 < dist < 1.0
    assert _describe_unreachable(ik, hold, 1.23456, X_far, Q_SEED_TOOL_DOWN) == (
        "at t = 1.235 s (hold) at [1.2, 0.1, 0.3] m is not reachable: "
        f"{dist * 1e3:.1f} mm out of reach with the tool along the normal"
    )
    # on a course: the course's own point nearest the sample, and how far along it is
    far = cylinder_course(0.0, th0=0.30, th1=-1.2, n=80)
    far.name = "T99"
    seg = CourseSegment(t0=0.0, t1=150.0, phase=Phase.COURSE, path=far, feed_rate=FEED)
    X = RigidTransform(RotationMatrix.MakeXRotation(np.pi), far.points_W[70] + [0, 0, 1e-4])
    dist = ik.distance_out_of_reach(X, Q_SEED_TOOL_DOWN)
    s = float(seg.arc_length(100.0)[0])
    assert _describe_unreachable(ik, seg, 100.0, X, Q_SEED_TOOL_DOWN) == (
        f"course T99, point 70 (s = {s:.4f} m along the course) at "
        f"{np.round(far.points_W[70], 4).tolist()} m is not reachable: "
        f"{dist * 1e3:.1f} mm out of reach with the tool along the normal"
    )
    # within reach (its orientation too), only not within the limits or from this seed
    q = np.array([0.3, 0.6, 1.4, 0.2, 0.9, -0.4])
    X_in = ik.fk(q)
    assert ik.distance_out_of_reach(X_in, q) < 1e-5
    p = np.round(X_in.translation(), 4).tolist()
    assert _describe_unreachable(ik, hold, 0.5, X_in, q) == (
        f"at t = 0.500 s (hold) at {p} m is not reachable: reachable only outside the "
        "joint limits (margin included) or on another branch"
    )


def test_the_initial_configuration_holds_its_tolerances_and_margin(cell):
    ik = ToolPoseIk(cell, 0.0)
    q_true = np.array([0.3, 0.6, 1.4, 0.2, 0.9, -0.4])
    X = ik.fk(q_true)
    # a seed far off: the least-change solution sits on the tolerances' boundary
    seed = q_true + np.array([0.3, -0.3, 0.3, -0.3, 0.3, -0.3])
    q = initial_configuration(cell, X, seed, JOINT_LIMIT_MARGIN)
    X_q = ik.fk(q)
    # (the solver meets a bound to within its own feasibility tolerance: 1.003e-7 m seen)
    assert np.abs(X_q.translation() - X.translation()).max() <= 1.05e-7
    # Drake's orientation constraint bounds the rotation's trace, 3 − tr = 2 (1 − cos θ),
    # which the solver meets to its feasibility tolerance: 1e-6 rad asked, 2.3e-5 rad seen
    angle = (X_q.rotation().inverse() @ X.rotation()).ToAngleAxis().angle()
    assert angle <= 1e-4
    # joint 3 0.1 rad inside its limit: a 0.2 rad margin does not take that solution
    lower, upper = joint_bounds(cell.plant, 0.0)
    q_edge = q_true.copy()
    q_edge[2] = upper[2] - 0.1
    X_edge = ik.fk(q_edge)
    assert np.allclose(initial_configuration(cell, X_edge, q_edge, JOINT_LIMIT_MARGIN), q_edge)
    try:
        q = initial_configuration(cell, X_edge, q_edge, 0.2)
    except AfpInputError:
        pass
    else:
        assert np.all(q >= lower + 0.2 - 1e-9) and np.all(q <= upper - 0.2 + 1e-9)


def test_an_unreachable_initial_pose_is_said_to_the_tenth_of_a_millimetre(cell):
    X_far = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [1.50004, 0.0, 0.3])
    dist = ToolPoseIk(cell, JOINT_LIMIT_MARGIN).distance_out_of_reach(X_far, Q_SEED_TOOL_DOWN)
    with pytest.raises(AfpInputError) as e:
        initial_configuration(cell, X_far, Q_SEED_TOOL_DOWN, JOINT_LIMIT_MARGIN)
    assert str(e.value) == (
        "initial tool pose at [1.5, 0.0, 0.3] m is not reachable "
        f"({dist * 1e3:.1f} mm out of reach with that orientation)"
    )


def test_the_knots_are_refined_until_fk_follows_at_every_midpoint(cell, planned):
    config = TrajectoryConfig(feed_rate=FEED)
    T = planned.knot_times
    assert np.all(np.diff(T) > 0)
    # every knot of every segment's grid is a knot of q_d (a shared end once)
    grid = np.concatenate([_knot_times(s, config) for s in planned.reference.segments])
    assert np.abs(grid[:, None] - T[None, :]).min(axis=1).max() <= 1e-12
    rounds = planned.stats["refinements"]
    assert 1 <= rounds < config.max_refinements
    assert planned.stats["knots"] == len(T) > len(np.unique(grid))
    # refined to the end: FK of q_d follows the reference within fk_tolerance at every
    # midpoint of the final knots
    ik = ToolPoseIk(cell, 0.0)

    def worst_midpoint(traj):
        mids = 0.5 * (traj.knot_times[:-1] + traj.knot_times[1:])
        return max(
            np.linalg.norm(
                ik.fk(traj.q_d.value(t).ravel()).translation()
                - traj.reference.pose(float(t)).translation()
            )
            for t in mids
        )

    assert worst_midpoint(planned) <= config.fk_tolerance
    # the count is the rounds it took: as many allowed give the same knots, one fewer not
    for allowed, same in ((rounds, True), (rounds - 1, False)):
        c = dataclasses.replace(config, max_refinements=allowed)
        again = plan_afp_trajectory(cell, _two_courses(), X_WC0_PLANNED, c)
        assert np.array_equal(again.knot_times, T) == same, allowed
        assert again.stats["refinements"] == allowed
    assert worst_midpoint(again) > config.fk_tolerance  # one round short: it strays


def test_the_plan_says_where_it_started_and_what_it_took(cell, planned):
    q0 = initial_configuration(cell, X_WC0_PLANNED, Q_SEED_TOOL_DOWN, JOINT_LIMIT_MARGIN)
    assert planned.q_start.dtype == float and np.array_equal(planned.q_start, q0)
    # one IK solve a knot, none refused; the planning's own wall time
    assert planned.stats["ik_solves"] == planned.stats["knots"] == len(planned.knot_times)
    assert 0.0 < planned.stats["wall_time_s"] < 120.0


def test_a_first_course_point_out_of_reach_is_named_with_its_distance(cell):
    far = cylinder_course(0.0, th0=-1.5, th1=-1.2, n=20)  # starts beyond the arm's reach
    far.name = "T98"
    p0, n0, t0 = far.at(0.0)
    ik = ToolPoseIk(cell, JOINT_LIMIT_MARGIN)
    dist = min(
        ik.distance_out_of_reach(RigidTransform(tool_rotation(n0, t0, f), p0), Q_SEED_TOOL_DOWN)
        for f in (False, True)
    )
    assert dist > 1e-3
    with pytest.raises(AfpInputError) as e:
        plan_afp_trajectory(cell, [far], None, TrajectoryConfig())
    assert str(e.value) == (
        f"course T98, point 0 at {np.round(p0, 4).tolist()} m is not reachable with the tool "
        f"along the normal ({dist * 1e3:.1f} mm out of reach)"
    )
