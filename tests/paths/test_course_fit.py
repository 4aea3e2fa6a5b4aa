"""From a cut polyline to a course, against closed forms: knot thinning on a line and an
arc, subdivision, the spline's end condition, the resampling's point count and spacing,
curvature and geodesic curvature (a circle, a circle steered on a plane, a helix on a
cylinder), the distance to the polyline, and what cannot make a course."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake.paths import course_fit as cf

Z = np.array([0.0, 0.0, 1.0])


def straight(length=0.3, n=301):
    x = np.linspace(0.0, length, n)
    return np.c_[x, np.zeros(n), np.zeros(n)], np.tile(Z, (n, 1))


def arc(radius=0.1, degrees=60.0, n=601):
    """A chordwise cut over a cylinder (axis y): an arc in the x-z plane, normals radial."""
    t = np.radians(np.linspace(-degrees / 2, degrees / 2, n))
    p = np.c_[radius * np.sin(t), np.zeros(n), radius * np.cos(t)]
    return p, p / radius


FIT = {
    "knot_spacing": 0.001,
    "max_knot_spacing": 0.004,
    "knot_turn": np.radians(3.0),
    "max_step": 0.005,
    "max_turn": np.radians(5.0),
    "n_max": 100,
}


# --- knots ---------------------------------------------------------------------------


# Lengths in powers of two, so that the thinning's sums are exact: points 2^-13 m
# (0.12 mm) apart, knots 2^-10 (0.98 mm) to 2^-8 m (3.9 mm) apart.
STEP, LEAST, MOST = 2.0**-13, 2.0**-10, 2.0**-8


def binary_line(n_steps):
    x = np.arange(n_steps + 1) * STEP
    return np.c_[x, np.zeros_like(x), np.zeros_like(x)], np.tile(Z, (n_steps + 1, 1))


def test_knots_on_a_flat_line_are_the_largest_spacing_apart():
    p, n = binary_line(32 * 25)
    k = cf.thin_nodes(p, n, LEAST, MOST, np.radians(3.0))
    assert list(k) == list(range(0, 32 * 25 + 1, 32))


def test_knots_where_the_normal_turns_are_closer():
    # an arc of radius 0.02 m: the normal turns 3° every 1.05 mm, so the knots are the
    # turn apart (between the 1 and 4 mm bounds), to one 0.01° step of the input
    p, n = arc(0.02, 60.0, 6001)
    k = cf.thin_nodes(p, n, 0.001, 0.004, np.radians(3.0))
    gap = np.degrees(np.diff(np.arctan2(p[k, 0], p[k, 2])))
    assert_allclose(gap[:-1], 3.0, atol=0.011)
    assert 0 < gap[-1] <= 3.0 + 0.011
    # a tighter bend than the least spacing allows: 1 mm of arc apart, however much the
    # normal turns
    p, n = arc(0.005, 60.0, 6001)
    k = cf.thin_nodes(p, n, 0.001, 0.004, np.radians(3.0))
    along = 0.005 * np.diff(np.arctan2(p[k, 0], p[k, 2]))
    assert along[:-1].min() >= 0.001 - 1e-12 and along[:-1].max() < 0.001 + 1e-5


def test_the_last_point_is_a_knot_and_replaces_one_too_close():
    p, n = binary_line(32 * 2 + 20)  # the end 20 steps (2.4 mm) past the second knot
    assert list(cf.thin_nodes(p, n, LEAST, MOST, np.radians(3.0))) == [0, 32, 64, 84]
    p, n = binary_line(32 * 2 + 4)  # the end 0.5 mm past it, under LEAST: it replaces it
    assert list(cf.thin_nodes(p, n, LEAST, MOST, np.radians(3.0))) == [0, 32, 68]
    p, n = binary_line(8)  # exactly LEAST long: the end is the next knot
    assert list(cf.thin_nodes(p, n, LEAST, MOST, np.radians(3.0))) == [0, 8]
    p, n = binary_line(4)  # shorter than LEAST: both ends
    assert list(cf.thin_nodes(p, n, LEAST, MOST, np.radians(3.0))) == [0, 4]


def test_subdivide_splits_long_segments_equally():
    p = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.012, 0, 0]])
    n = np.array([[0.0, 0, 1], [1.0, 0, 0], [1.0, 0, 0]])
    sp, sn = cf.subdivide(p, n, 0.004)
    # 10 mm in 3 parts (ceil 2.5), 2 mm whole
    assert_allclose(sp[:, 0], [0, 0.01 / 3, 0.02 / 3, 0.01, 0.012], atol=1e-15)
    assert_allclose(np.linalg.norm(sn, axis=1), 1.0)
    # the blend of +z and +x a third of the way, made unit
    assert_allclose(sn[1], np.array([1.0, 0, 2.0]) / np.sqrt(5.0))
    assert_allclose(sn[2], np.array([2.0, 0, 1.0]) / np.sqrt(5.0))
    assert_allclose(sn[3:], n[1:])
    # a segment exactly max_length long is not split: the input comes back
    q, qn = np.array([[0.0, 0, 0], [0.004, 0, 0]]), n[:2]
    same_p, same_n = cf.subdivide(q, qn, 0.004)
    assert same_p is q and same_n is qn
    assert len(cf.subdivide(np.array([[0.0, 0, 0], [0.00401, 0, 0]]), n[:2], 0.004)[0]) == 3


def test_the_spline_end_condition():
    p, _ = straight()
    assert cf._end_condition(p) == "not-a-knot"
    loop = np.vstack([p, p[:1]])
    assert cf._end_condition(loop) == "periodic"


# --- the fitted course ---------------------------------------------------------------


def test_a_straight_cut_gives_points_one_step_apart():
    p, n = straight(0.3, 301)
    fit = cf.fit_polyline(p, n, **FIT)
    # 0.3 m / 5 mm: 60 steps, 61 points, ends kept exactly
    assert len(fit.positions) == 61 and not fit.capped
    assert_allclose(fit.positions[[0, -1]], p[[0, -1]], atol=1e-15)
    assert_allclose(np.diff(fit.positions[:, 0]), 0.005, atol=1e-12)
    assert_allclose(fit.normals, np.tile(Z, (61, 1)), atol=1e-15)
    assert fit.max_deviation == pytest.approx(0.0, abs=1e-12)
    assert fit.max_curvature == pytest.approx(0.0, abs=1e-9)
    assert fit.max_geodesic_curvature == pytest.approx(0.0, abs=1e-9)
    # the dense points: the knots and three between each pair. The knots are 4 mm apart,
    # or one input step (1 mm) more where the thinning's running sum rounds just under
    # a whole step (see the exact sums of test_knots_on_a_flat_line_...)
    assert (len(fit.dense_points) - 1) % cf.DENSE_PER_INTERVAL == 0
    gaps = np.diff(fit.dense_points[:, 0])
    assert gaps.max() <= 0.005 / 4 + 1e-12 and gaps.min() >= 0.004 / 4 - 1e-12
    assert_allclose(fit.dense_points[[0, -1]], p[[0, -1]], atol=1e-15)


def test_an_arc_resampled_by_the_normal_turn():
    # R = 0.05 m: 5 mm is 5.7° of turn, so the 5° turn sets the spacing: 60° in 12
    # steps, 13 with the spline tangent's own small turning added
    p, n = arc(0.05, 60.0, 601)
    fit = cf.fit_polyline(p, n, **FIT)
    assert len(fit.positions) in (13, 14)
    angle = np.degrees(np.arctan2(fit.positions[:, 0], fit.positions[:, 2]))
    assert_allclose(np.diff(angle), 60.0 / (len(angle) - 1), atol=0.01)  # even in the turn
    assert_allclose(np.linalg.norm(fit.positions, axis=1), 0.05, atol=1e-7)
    assert fit.max_curvature == pytest.approx(20.0, rel=3e-3)  # 0.2 % at the spline's ends
    assert fit.max_geodesic_curvature == pytest.approx(0.0, abs=1e-3)  # chordwise: none
    # normals from the cut: radial
    assert_allclose(fit.normals, fit.positions / 0.05, atol=1e-6)
    # the points' distance from the cut polyline is below the polyline's own sagitta
    # (0.1° chords: R (1 − cos 0.05°) = 19 nm)
    assert 0.0 <= fit.max_deviation < 2e-8


def test_a_circle_steered_in_a_plane_has_geodesic_curvature():
    # a circle of radius 0.2 m lying in the plane z = 0 (normal +z): the tow steers
    # round it, curvature and geodesic curvature 5 1/m
    t = np.radians(np.linspace(0.0, 90.0, 901))
    p = np.c_[0.2 * np.cos(t), 0.2 * np.sin(t), np.zeros_like(t)]
    n = np.tile(Z, (len(t), 1))
    fit = cf.fit_polyline(p, n, **FIT)
    assert fit.max_curvature == pytest.approx(5.0, rel=1e-3)
    assert fit.max_geodesic_curvature == pytest.approx(5.0, rel=1e-3)
    # 0.314 m at ≤ 5 mm; the tangent turns 1.43° a step, under the 5° bound
    assert len(fit.positions) == int(np.ceil(0.1 * np.pi / 0.005 - 1e-9)) + 1


def test_the_tangent_turn_also_bounds_the_spacing():
    # a tight circle (R 0.02 m) in a plane: the normal does not turn, the tangent does,
    # 14.3° per 5 mm: the 5° bound gives 90° / 5° = 18 steps (19 with the cut polyline's
    # own 0.1° kinks)
    t = np.radians(np.linspace(0.0, 90.0, 901))
    p = np.c_[0.02 * np.cos(t), 0.02 * np.sin(t), np.zeros_like(t)]
    fit = cf.fit_polyline(p, np.tile(Z, (len(t), 1)), **FIT)
    assert len(fit.positions) in (19, 20)
    tangent = np.diff(fit.positions, axis=0)
    turn = np.degrees(cf._angles(cf._unit(tangent[:-1]), cf._unit(tangent[1:])))
    assert turn.max() <= 5.0 + 0.01


def test_n_max_caps_the_points_and_says_so():
    p, n = straight(0.3, 301)
    fit = cf.fit_polyline(p, n, **{**FIT, "n_max": 40})
    assert len(fit.positions) == 39 and fit.capped
    fit = cf.fit_polyline(p, n, **{**FIT, "n_max": 62})  # 61 points < 62: not capped
    assert len(fit.positions) == 61 and not fit.capped
    fit = cf.fit_polyline(p, n, **{**FIT, "n_max": 61})
    assert len(fit.positions) == 60 and fit.capped


def test_too_short_a_cut_is_refused_with_the_reason():
    p, n = straight(0.0025, 26)  # knots at 0 and the end only
    assert cf.fit_polyline(p, n, **FIT) == "2 knots after thinning to 1 mm (need 4)"
    p, n = binary_line(8 * 3)  # 4 knots LEAST apart: enough for a cubic
    fit = cf.fit_polyline(p, n, **{**FIT, "knot_spacing": LEAST, "max_knot_spacing": LEAST})
    assert not isinstance(fit, str)
    p, n = binary_line(8 * 2)  # 3 knots
    got = cf.fit_polyline(p, n, **{**FIT, "knot_spacing": LEAST, "max_knot_spacing": LEAST})
    assert got == "3 knots after thinning to 0.976562 mm (need 4)"


def test_a_closed_cut_is_fitted_periodic():
    # a full circle opened where it closes: the spline's ends meet with the same tangent
    t = np.radians(np.linspace(0.0, 360.0, 721))
    p = np.c_[0.1 * np.cos(t), 0.1 * np.sin(t), np.zeros_like(t)]
    p[-1] = p[0]
    fit = cf.fit_polyline(p, np.tile(Z, (len(t), 1)), **FIT)
    assert fit.max_curvature == pytest.approx(10.0, rel=1e-3)  # no end effects
    assert_allclose(fit.positions[0], fit.positions[-1], atol=1e-15)


# --- quality figures -----------------------------------------------------------------


def test_helix_on_a_cylinder_curvature_and_geodesic_curvature():
    # a helix of radius a, pitch 2πb round the z axis on the cylinder of radius a:
    # κ = a / (a² + b²), and it is a geodesic of the cylinder (κ_g = 0)
    a, b = 0.1, 0.05
    t = np.linspace(0.0, np.pi, 400)
    p = np.c_[a * np.cos(t), a * np.sin(t), b * t]
    n = np.c_[np.cos(t), np.sin(t), np.zeros_like(t)]
    _, kappa, kg = cf.quality_of_points(p, n)
    assert kappa == pytest.approx(a / (a * a + b * b), rel=1e-4)
    assert kg == pytest.approx(0.0, abs=1e-3)
    # the same helix with the surface's normal along z (a helical ramp seen from above):
    # the tow steers with the whole curvature's horizontal part
    _, _, kg = cf.quality_of_points(p, np.tile(Z, (len(t), 1)))
    speed = np.hypot(a, b)
    assert kg == pytest.approx(a / (a * a + b * b) * a / speed, rel=1e-3)


def test_normals_between_cut_points_are_blended_and_unit():
    u_poly = np.array([0.0, 1.0])
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    got = cf._normals_at(np.array([0.0, 0.5, 1.0, 2.0]), u_poly, normals)
    assert_allclose(got, [[0, 0, 1], [np.sqrt(0.5), 0, np.sqrt(0.5)], [1, 0, 0], [1, 0, 0]])


def test_distance_to_the_polyline_near_tiny_segments():
    # a polyline with two segments nanometres long in it: a point past them is measured
    # to the segments on either side, not only the tiny one its parameter falls in
    points = np.array(
        [[0.0, 0, 0], [0.01, 0, 0], [0.01 + 1e-9, 0, 0], [0.01 + 2e-9, 0, 0], [0.02, 0.01, 0]]
    )
    u_poly = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    positions = np.array([[0.005, 0.001, 0.0], [0.015, 0.005, 0.001], [0.02, 0.01, 0.0]])
    d = cf._distance_to_polyline(
        positions, np.array([0.005, 0.01 + 1.5e-9, u_poly[-1]]), u_poly, points
    )
    assert d[0] == pytest.approx(0.001, abs=1e-15)
    assert d[1] == pytest.approx(0.001, abs=1e-12)  # on the last segment's line, 1 mm off z
    assert d[2] == pytest.approx(0.0, abs=1e-15)
    # a zero-length segment does not divide by zero
    points = np.array([[0.0, 0, 0], [0.0, 0, 0], [0.01, 0, 0]])
    d = cf._distance_to_polyline(
        np.array([[0.0, 0.002, 0]]), np.array([0.0]), np.array([0.0, 0.0, 0.01]), points
    )
    assert d[0] == pytest.approx(0.002, abs=1e-15)


def test_curve_quality_of_a_spline_not_in_arc_length():
    # the helix parametrised by its angle t (speed √(a² + b²), not 1): the curvature and
    # the geodesic curvature do not depend on the parametrisation
    from scipy.interpolate import CubicSpline

    a, b = 0.1, 0.05
    t = np.linspace(0.0, np.pi, 200)
    spline = CubicSpline(t, np.c_[a * np.cos(t), a * np.sin(t), b * t], axis=0)
    radial = np.c_[np.cos(t), np.sin(t), np.zeros_like(t)]
    dense, kappa, kg = cf.curve_quality(spline, t, t, radial)
    assert kappa == pytest.approx(a / (a * a + b * b), rel=1e-3)  # 0.02 % at the ends
    assert kg == pytest.approx(0.0, abs=1e-3)
    assert len(dense) == (len(t) - 1) * cf.DENSE_PER_INTERVAL + 1
    _, _, kg = cf.curve_quality(spline, t, t, np.tile(Z, (len(t), 1)))
    assert kg == pytest.approx(a / (a * a + b * b) * a / np.hypot(a, b), rel=1e-3)


def test_the_point_count_follows_the_whole_metric():
    # 0.3005 m in 300 input steps: 60.1 steps of 5 mm, so 62 points (the metric without
    # its last input step, 59.9, would give 61)
    p, n = straight(0.3005, 301)
    fit = cf.fit_polyline(p, n, **FIT)
    assert len(fit.positions) == 62
    assert np.diff(fit.positions[:, 0]).max() <= 0.005


def test_a_course_shorter_than_a_step_has_its_two_ends():
    p, n = binary_line(8 * 3)  # 2.9 mm: 4 knots, one step
    fit = cf.fit_polyline(p, n, **{**FIT, "knot_spacing": LEAST, "max_knot_spacing": LEAST})
    assert len(fit.positions) == 2
    assert_allclose(fit.positions, p[[0, -1]], atol=1e-15)


def test_the_end_replaces_the_only_knot_after_the_start():
    p, n = binary_line(32 + 4)  # the end 0.49 mm past the first knot after the start
    assert list(cf.thin_nodes(p, n, LEAST, MOST, np.radians(3.0))) == [0, 36]
    p, n = binary_line(32 + 8)  # exactly LEAST past it: kept, the end added
    assert list(cf.thin_nodes(p, n, LEAST, MOST, np.radians(3.0))) == [0, 32, 40]


def test_subdivide_blends_from_each_segments_own_ends():
    p = np.array([[0.1, 0, 0], [0.11, 0, 0], [0.12, 0.01, 0]])
    n = np.array([[0.0, 0, 1], [1.0, 0, 0], [0.0, 1, 0]])
    sp, sn = cf.subdivide(p, n, 0.0075)  # 10 and 14.1 mm: two parts each
    assert_allclose(sp, [[0.1, 0, 0], [0.105, 0, 0], [0.11, 0, 0], [0.115, 0.005, 0], p[2]])
    s = np.sqrt(0.5)
    assert_allclose(sn, [[0, 0, 1], [s, 0, s], [1, 0, 0], [s, s, 0], [0, 1, 0]], atol=1e-15)


# A zigzag polyline (1 mm steps along x, 1 mm up and down in y): every segment its own
# line, so a point on one segment is off every other.
ZIGZAG = np.c_[np.arange(9) * 1e-3, (np.arange(9) % 2) * 1e-3, np.zeros(9)]
U_ZIGZAG = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(ZIGZAG, axis=0), axis=1))]


@pytest.mark.parametrize(
    "segment, shift",
    [(s, k) for s in (0, 3, 7) for k in (-2, -1, 0, 1, 2) if 0 <= s - k < len(ZIGZAG) - 1],
)
def test_distance_searches_two_segments_either_side(segment, shift):
    # a point on `segment`, its parameter in the segment `shift` away: found (distance 0)
    # within the ±2 segments searched, clipped at the polyline's ends
    at = segment - shift
    point = 0.5 * (ZIGZAG[segment] + ZIGZAG[segment + 1])
    u = 0.5 * (U_ZIGZAG[at] + U_ZIGZAG[at + 1])
    d = cf._distance_to_polyline(point[None], np.array([u]), U_ZIGZAG, ZIGZAG)
    assert d[0] == pytest.approx(0.0, abs=1e-15)


def test_distance_beyond_the_window_is_not_searched():
    # three segments away, or the parameter exactly at the start of the segment three
    # away: the point's own segment is outside the window
    point = 0.5 * (ZIGZAG[2] + ZIGZAG[3])
    for u in (0.5 * (U_ZIGZAG[5] + U_ZIGZAG[6]), U_ZIGZAG[5]):
        d = cf._distance_to_polyline(point[None], np.array([u]), U_ZIGZAG, ZIGZAG)
        assert d[0] > 1e-4
    # at the start of the segment two away it is found
    d = cf._distance_to_polyline(point[None], np.array([U_ZIGZAG[4]]), U_ZIGZAG, ZIGZAG)
    assert d[0] == pytest.approx(0.0, abs=1e-15)
