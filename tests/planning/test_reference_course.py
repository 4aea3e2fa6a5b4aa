"""The course curve, the course and hold segments and the timed reference, from closed
forms: a quarter circle's points, normals and tangents; the feed's smooth-step ramps, whose
distance and speed are integrals of the quintic; a reference's segment look-up at its
boundaries."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw

from afp_drake.errors import AfpInputError
from afp_drake.planning.reference import (
    CartesianReference,
    CoursePath,
    CourseSegment,
    FreeMotionSegment,
    HoldSegment,
    Phase,
    Segment,
    quintic,
    tool_rotation,
)

RADIUS = 0.2  # m


def _arc(n_points: int = 400, name: str = "T07"):
    """A quarter circle of radius 0.2 m in the x-y plane (a cylinder's side), normals out."""
    theta = np.linspace(0.0, np.pi / 2, n_points)
    radial = np.column_stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)])
    return CoursePath(RADIUS * radial, radial, name)


def _line(length: float = 0.1, normal=(0.0, 0.0, 1.0), n_points: int = 11):
    x = np.linspace(0.0, length, n_points)
    points = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    return CoursePath(points, np.tile(normal, (n_points, 1)), "line")


def _on_arc(theta):
    theta = np.atleast_1d(theta)
    radial = np.column_stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)])
    tangent = np.column_stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)])
    return RADIUS * radial, radial, tangent


# --- the course curve -------------------------------------------------------------------


def test_a_course_path_refuses_bad_points_naming_the_course():
    good = np.zeros((3, 3))
    good[:, 0] = [0.0, 0.1, 0.2]
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    shapes = r"\(got \(3, 2\), \(3, 2\)\)$"
    with pytest.raises(
        AfpInputError, match=r"^course T09: points and normals must both be N×3 " + shapes
    ):
        CoursePath(good[:, :2], normals[:, :2], "T09")
    with pytest.raises(AfpInputError, match=r"N×3 \(got \(3, 3\), \(2, 3\)\)"):
        CoursePath(good, normals[:2], "T09")
    with pytest.raises(AfpInputError, match=r"N×3"):
        CoursePath(good.ravel(), normals.ravel(), "T09")
    with pytest.raises(AfpInputError, match=r"^course T09: needs at least 2 points \(got 1\)$"):
        CoursePath(good[:1], normals[:1], "T09")
    for bad in (np.nan, np.inf):
        points = good.copy()
        points[1, 2] = bad
        with pytest.raises(AfpInputError, match="^course T09: non-finite point or normal$"):
            CoursePath(points, normals, "T09")
        tilted = normals.copy()
        tilted[2, 0] = bad
        with pytest.raises(AfpInputError, match="non-finite"):
            CoursePath(good, tilted, "T09")
    CoursePath(good[:2], normals[:2], "T09")  # two points are a course


def test_a_course_path_drops_repeated_points_and_normalises_its_normals():
    points = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0], [0.1 + 5e-10, 0, 0], [0.3, 0, 0.0]])
    normals = np.array([[0, 0, 2.0], [0, 0, 3.0], [0, 0, 3.0], [0, 0, 1.0], [0, 0, 0.5]])
    path = CoursePath(points, normals, "T02")
    assert path.name == "T02"
    assert len(path.points_W) == 3 and len(path.s_knots) == 3
    assert_allclose(path.points_W, points[[0, 1, 4]], atol=0)
    assert_allclose(path.normals_W, np.tile([0.0, 0.0, 1.0], (3, 1)), atol=1e-15)
    assert_allclose(path.s_knots, [0.0, 0.1, 0.3], atol=1e-15)
    assert path.length == pytest.approx(0.3, abs=1e-15)
    assert isinstance(path.length, float)
    assert CoursePath(points[:2], normals[:2]).name == "course"
    # a step of 1e-9 m is a repeated point, anything longer a step of the course
    for step, kept in ((1e-9, 2), (2e-9, 3)):
        points = np.array([[0.0, 0, 0], [step, 0, 0], [0.1, 0, 0]])
        assert len(CoursePath(points, np.tile([0, 0, 1.0], (3, 1))).points_W) == kept


def test_a_course_path_is_a_natural_spline_straight_at_its_ends():
    """Five points of a quarter circle: the natural spline has no curvature at its ends
    (a not-a-knot one would bend there about as the circle does, 1/R = 5 /m); the normals'
    spline is natural too, before it is normalised."""
    path = _arc(n_points=5)
    h = 1e-4
    for s0, sign in ((0.0, 1.0), (path.length, -1.0)):
        p = [path.at(s0 + sign * k * h)[0] for k in range(3)]
        assert np.linalg.norm((p[2] - 2 * p[1] + p[0]) / h**2) < 0.2
        assert_allclose(path._n(s0, 2), 0.0, atol=1e-9)
    p = [path.at(path.length / 2 + k * h)[0] for k in (-1, 0, 1)]
    assert np.linalg.norm((p[2] - 2 * p[1] + p[0]) / h**2) > 3.0  # it bends inside


def test_a_quarter_circle_has_its_points_normals_and_tangents_along_its_arc_length():
    path = _arc()
    assert path.length == pytest.approx(RADIUS * np.pi / 2, rel=1e-5)
    theta = np.linspace(0.0, np.pi / 2, 37)
    p, n, t = path.at(RADIUS * theta * path.length / (RADIUS * np.pi / 2))
    p_ref, n_ref, t_ref = _on_arc(theta)
    assert_allclose(p, p_ref, atol=2e-7)
    assert_allclose(n, n_ref, atol=2e-6)
    assert_allclose(t, t_ref, atol=2e-6)
    assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-12)
    assert_allclose(np.linalg.norm(t, axis=1), 1.0, rtol=1e-12)
    p0, n0, t0 = path.at(0.06)  # a scalar arc length gives one point
    assert p0.shape == n0.shape == t0.shape == (3,)
    assert_allclose(p0, _on_arc(0.06 / RADIUS)[0][0], atol=1e-6)
    # beyond its ends the curve holds its end points
    for s, end in ((-0.05, 0.0), (path.length + 0.05, path.length)):
        for got, expected in zip(path.at(s), path.at(end), strict=True):
            assert_allclose(got, expected, atol=0)


def test_the_feed_tangent_is_made_perpendicular_to_the_normal():
    """A straight course under a tilted normal (0.6, 0, 0.8): its tangent is x made
    perpendicular to n, (0.8, 0, −0.6)."""
    path = _line(normal=(0.6, 0.0, 0.8))
    _, n, t = path.at(np.array([0.0, 0.05, 0.1]))
    assert_allclose(n, np.tile([0.6, 0.0, 0.8], (3, 1)), atol=1e-15)
    assert_allclose(t, np.tile([0.8, 0.0, -0.6], (3, 1)), atol=1e-12)


def test_a_reversed_course_runs_the_other_way_under_the_same_name():
    path = _arc(name="T11")
    back = path.reversed()
    assert back.name == "T11"
    assert back.length == pytest.approx(path.length, rel=1e-12)
    s = np.linspace(0.0, path.length, 9)
    p, n, t = path.at(s)
    pb, nb, tb = back.at(path.length - s)
    assert_allclose(pb, p, atol=1e-12)
    assert_allclose(nb, n, atol=1e-12)
    assert_allclose(tb, -t, atol=1e-9)


def test_a_trimmed_course_loses_the_margin_at_each_end():
    path = _arc(name="T05")
    margin = 0.02
    inner = path.trimmed(margin)
    assert inner.name == "T05"
    assert inner.length == pytest.approx(path.length - 2 * margin, rel=1e-6)
    s = np.linspace(0.0, inner.length, 11)
    assert_allclose(inner.at(s)[0], path.at(s + margin)[0], atol=1e-7)
    # knots inside the kept part are kept; none from the trimmed ends
    kept = path.s_knots[(path.s_knots > margin) & (path.s_knots < path.length - margin)]
    assert len(inner.s_knots) == len(kept) + 2
    assert path.trimmed(0.0) is path and path.trimmed(-0.01) is path


def test_a_course_too_short_to_trim_says_by_how_much():
    path = _line(length=0.03)
    with pytest.raises(
        AfpInputError, match=r"^course line: 30.0 mm long, too short to trim 15.0 mm off each end$"
    ):
        path.trimmed(0.015)  # exactly half: nothing left
    with pytest.raises(AfpInputError, match="too short to trim 20.0 mm"):
        path.trimmed(0.02)
    longer = r"^course line: 100.0 mm long, too short to trim 60.0 mm"
    with pytest.raises(AfpInputError, match=longer):
        _line(length=0.1).trimmed(0.06)
    assert path.trimmed(0.0149).length == pytest.approx(0.0002, abs=1e-12)


def test_the_tool_rotation_points_z_into_the_part_and_x_along_the_feed_or_against_it():
    n, t = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    R = tool_rotation(n, t, flip_yaw=False).matrix()
    assert_allclose(R, np.column_stack([[0, 1, 0], [1, 0, 0], [0, 0, -1]]), atol=1e-15)
    R = tool_rotation(n, t, flip_yaw=True).matrix()
    assert_allclose(R, np.column_stack([[0, -1, 0], [-1, 0, 0], [0, 0, -1]]), atol=1e-15)


# --- segments ---------------------------------------------------------------------------


def test_a_hold_is_its_pose_at_rest_at_every_time():
    X = RigidTransform(RollPitchYaw(0.2, -0.1, 0.4), [0.4, 0.1, 0.3])
    hold = HoldSegment(1.0, 3.5, Phase.HOLD, X=X)
    assert hold.duration == 2.5
    assert hold.course_index == -1
    assert hold.pose(0.0) is X and hold.pose(9.0) is X
    assert_allclose(hold.velocity(2.0), np.zeros(3), atol=0)
    assert_allclose(hold.contact_point(2.0), X.translation(), atol=0)
    p, R, contact = hold.sample(np.array([1.0, 2.0, 3.0, 4.0]))
    assert p.shape == (4, 3) and R.shape == (4, 3, 3)
    assert_allclose(p, np.tile(X.translation(), (4, 1)), atol=0)
    assert_allclose(R, np.tile(X.rotation().matrix(), (4, 1, 1)), atol=0)
    assert_allclose(contact, p, atol=0)
    contact[0] += 1.0
    assert_allclose(p[0], X.translation(), atol=0)  # the contact points are a copy


FEED, RAMP = 0.02, 0.5  # m/s, s


def _course(path=None, t0=1.0, **kw):
    path = path or _line()
    duration = CourseSegment.duration_for(path.length, FEED, RAMP)
    return CourseSegment(
        t0,
        t0 + duration,
        Phase.COURSE,
        course_index=4,
        path=path,
        feed_rate=FEED,
        ramp=RAMP,
        **kw,
    )


def test_a_course_lasts_its_length_at_the_feed_rate_plus_one_ramp():
    assert CourseSegment.duration_for(0.1, 0.02, 0.5) == pytest.approx(5.5, rel=1e-15)
    assert CourseSegment.duration_for(0.3, 0.1, 0.2) == pytest.approx(3.2, rel=1e-15)
    seg = _course()
    assert seg.duration == pytest.approx(5.5, rel=1e-15)
    assert seg.course_index == 4 and seg.phase is Phase.COURSE
    assert CourseSegment(0.0, 1.0, Phase.COURSE).feed_rate == 0.01  # the paper's 10 mm/s


def test_the_feed_ramps_in_and_out_as_integrals_of_the_quintic():
    """At rest at both ends; half a ramp's distance covered over each ramp; the feed rate
    in between; the speed the derivative of the distance; the curve's ends held."""
    seg = _course()  # t0 = 1 s, 5.5 s, 0.1 m
    L, T = seg.path.length, seg.duration
    s, sdot = seg.arc_length(np.array([1.0, 1.0 + RAMP, 1.0 + T / 2, 1.0 + T - RAMP, 1.0 + T]))
    assert_allclose(s, [0.0, FEED * RAMP / 2, L / 2, L - FEED * RAMP / 2, L], atol=1e-15)
    assert_allclose(sdot, [0.0, FEED, FEED, FEED, 0.0], atol=1e-15)
    # within the ramps: ∫ v·smoothstep and v·smoothstep
    u = np.linspace(0.0, 1.0, 11)
    s_in, sdot_in = seg.arc_length(1.0 + u * RAMP)
    assert_allclose(s_in, FEED * RAMP * (u**6 - 3 * u**5 + 2.5 * u**4), atol=1e-15)
    assert_allclose(sdot_in, FEED * quintic(u)[0], atol=1e-15)
    s_out, sdot_out = seg.arc_length(1.0 + T - u * RAMP)
    assert_allclose(s_out, L - FEED * RAMP * (u**6 - 3 * u**5 + 2.5 * u**4), atol=1e-15)
    assert_allclose(sdot_out, FEED * quintic(u)[0], atol=1e-15)
    # the speed is the derivative of the distance everywhere on the course
    t = np.linspace(1.0 + 1e-3, 1.0 + T - 1e-3, 301)
    h = 1e-6
    s_plus, _ = seg.arc_length(t + h)
    s_minus, _ = seg.arc_length(t - h)
    assert_allclose(seg.arc_length(t)[1], (s_plus - s_minus) / (2 * h), atol=1e-8)
    # before the start and after the end: at the curve's ends, at rest
    s, sdot = seg.arc_length(np.array([0.0, 0.5, 1.0 + T + 0.5, 1.0 + T + 3.0]))
    assert_allclose(s, [0.0, 0.0, L, L], atol=1e-15)
    assert_allclose(sdot, 0.0, atol=0)


def test_a_course_pose_sits_its_depth_inside_the_part_and_its_contact_point_on_it():
    depth = 0.0015
    for flip in (False, True):
        seg = _course(_arc(), depth=depth, flip_yaw=flip)
        for t in (1.0, 1.3, 3.0, seg.t1 - 0.2, seg.t1):
            s, sdot = seg.arc_length(t)
            theta = float(s) / RADIUS
            p, n, tan = (x[0] for x in _on_arc(theta))
            X = seg.pose(t)
            assert_allclose(X.translation(), p - depth * n, atol=2e-6)
            R = X.rotation().matrix()
            assert_allclose(R[:, 2], -n, atol=2e-6)
            assert_allclose(R[:, 0], -tan if flip else tan, atol=2e-6)
            assert_allclose(seg.contact_point(t), p, atol=2e-6)
            assert_allclose(seg.velocity(t), tan * float(sdot), atol=1e-7)


def test_a_course_samples_the_poses_it_gives_one_at_a_time():
    for flip in (False, True):
        seg = _course(_arc(), depth=0.002, flip_yaw=flip)
        times = np.linspace(seg.t0 - 0.5, seg.t1 + 0.5, 23)
        p, R, contact = seg.sample(times)
        assert p.shape == contact.shape == (23, 3) and R.shape == (23, 3, 3)
        for k, t in enumerate(times):
            X = seg.pose(t)
            assert_allclose(p[k], X.translation(), atol=1e-12)
            assert_allclose(R[k], X.rotation().matrix(), atol=1e-9)
            assert_allclose(contact[k], seg.contact_point(t), atol=1e-12)


def test_a_segment_contact_point_off_the_course_is_where_the_contact_frame_should_be():
    X_a = RigidTransform([0.3, 0.0, 0.2])
    X_b = RigidTransform([0.3, 0.2, 0.4])
    seg = FreeMotionSegment(0.0, 2.0, Phase.TRANSFER, X_a=X_a, X_b=X_b)
    assert_allclose(seg.contact_point(1.0), [0.3, 0.1, 0.3], atol=1e-15)
    assert Segment(0.5, 2.0, Phase.HOLD).duration == 1.5


# --- the timed reference ----------------------------------------------------------------


def _reference():
    X_0 = RigidTransform([0.3, 0.0, 0.3])
    course = _course(t0=2.0)
    X_start = course.pose(course.t0)
    X_end = course.pose(course.t1)
    return CartesianReference(
        [
            HoldSegment(0.0, 0.5, Phase.HOLD, X=X_0),
            FreeMotionSegment(0.5, 2.0, Phase.APPROACH, X_a=X_0, X_b=X_start),
            course,
            FreeMotionSegment(course.t1, course.t1 + 1.0, Phase.RETRACT, X_a=X_end, X_b=X_0),
        ]
    )


def test_a_reference_refuses_no_segments_and_a_gap_in_time():
    with pytest.raises(AfpInputError, match="^a reference needs at least one segment$"):
        CartesianReference([])
    X = RigidTransform()
    with pytest.raises(AfpInputError, match="^reference segments must be contiguous in time$"):
        CartesianReference(
            [HoldSegment(0.0, 1.0, Phase.HOLD, X=X), HoldSegment(1.0 + 2e-9, 2.0, Phase.HOLD, X=X)]
        )
    with pytest.raises(AfpInputError, match="contiguous"):  # an overlap is a gap too
        CartesianReference(
            [HoldSegment(0.0, 1.0, Phase.HOLD, X=X), HoldSegment(1.0 - 2e-9, 2.0, Phase.HOLD, X=X)]
        )
    CartesianReference(
        [HoldSegment(0.0, 1.0, Phase.HOLD, X=X), HoldSegment(1.0 + 5e-10, 2.0, Phase.HOLD, X=X)]
    )
    # up to 1e-9 is contiguous, exactly (0 and 1e-9 differ by 1e-9 in floating point)
    CartesianReference(
        [HoldSegment(-1.0, 0.0, Phase.HOLD, X=X), HoldSegment(1e-9, 2.0, Phase.HOLD, X=X)]
    )
    with pytest.raises(AfpInputError, match="contiguous"):  # a gap after the second one
        CartesianReference(
            [
                HoldSegment(0.0, 1.0, Phase.HOLD, X=X),
                HoldSegment(1.0, 2.0, Phase.HOLD, X=X),
                HoldSegment(2.1, 3.0, Phase.HOLD, X=X),
            ]
        )


def test_a_reference_finds_the_segment_of_each_time_and_holds_its_ends():
    ref = _reference()
    course = ref.segments[2]
    assert ref.start_time == 0.0 and ref.end_time == pytest.approx(course.t1 + 1.0)
    times = np.array([-1.0, 0.0, 0.49, 0.5, 1.9, 2.0, 5.0, course.t1, ref.end_time, 99.0])
    assert ref.segment_indices(times).tolist() == [0, 0, 0, 1, 1, 2, 2, 3, 3, 3]
    assert ref.segment_at(3.0) is course
    assert [ref.phase(t) for t in (0.2, 1.0, 3.0, course.t1 + 0.5)] == [
        Phase.HOLD,
        Phase.APPROACH,
        Phase.COURSE,
        Phase.RETRACT,
    ]
    assert ref.course_segments() == [course]
    # poses and velocities inside, and held at the ends outside the reference's time
    for t in (1.2, 3.0, course.t1 + 0.3):
        assert_allclose(ref.pose(t).GetAsMatrix4(), ref.segment_at(t).pose(t).GetAsMatrix4())
        assert_allclose(ref.velocity(t), ref.segment_at(t).velocity(t))
    assert_allclose(ref.pose(-5.0).translation(), [0.3, 0.0, 0.3], atol=0)
    after = ref.segments[3].pose(ref.end_time).translation()
    assert_allclose(ref.pose(50.0).translation(), after, atol=0)
    assert_allclose(ref.velocity(-5.0), 0.0, atol=0)
    retract = ref.segments[3]
    assert np.linalg.norm(retract.velocity(ref.end_time - 1e-3)) > 0  # moving just before
    assert_allclose(ref.velocity(50.0), retract.velocity(ref.end_time), atol=0)
    assert_allclose(ref.velocity(50.0), 0.0, atol=1e-12)  # at rest at its end


def test_a_course_shorter_than_its_ramps_meets_the_feed_rate_at_mid_course():
    """100 mm at 0.1 m/s under a 2 s ramp (which would cover 200 mm): the ramps shrink to
    L/v = 1 s and meet at mid-course; s(t) runs on without a jump back, ṡ is its derivative
    and peaks at the feed rate there."""
    path = _line(length=0.1)
    assert CourseSegment.ramp_for(0.1, 0.1, 2.0) == pytest.approx(1.0, rel=1e-15)
    assert CourseSegment.ramp_for(0.1, 0.01, 2.0) == 2.0  # long enough: the ramp asked for
    duration = CourseSegment.duration_for(0.1, 0.1, 2.0)
    assert duration == pytest.approx(2.0, rel=1e-15)
    seg = CourseSegment(0.0, duration, Phase.COURSE, path=path, feed_rate=0.1, ramp=2.0)
    assert seg.feed_ramp == pytest.approx(1.0, rel=1e-15)
    t = np.linspace(0.0, duration, 4001)
    s, sdot = seg.arc_length(t)
    assert np.all(np.diff(s) >= 0)
    assert np.abs(np.diff(s)).max() < 0.1 * 2 * (t[1] - t[0])  # no jump
    assert_allclose(s[[0, 2000, -1]], [0.0, 0.05, 0.1], atol=1e-15)
    assert sdot.max() == pytest.approx(0.1, rel=1e-12) and sdot[2000] == pytest.approx(0.1)
    assert_allclose(np.gradient(s, t)[5:-5], sdot[5:-5], atol=2e-5)
