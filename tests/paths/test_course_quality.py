"""Spacing, gap and overlap of two neighbouring courses against their closed forms:
parallel and converging straight lines, courses that overhang each other's ends, coarse
polylines whose nearest place is inside a segment, and courses that never run side by
side."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake.paths.course_quality import _distances_to, spacing_between

W = 0.010  # tow width


def line(x0, x1, y0, y1=None, n=101):
    """A straight course from (x0, y0) to (x1, y1) in z = 0, n points."""
    x = np.linspace(x0, x1, n)
    y = np.linspace(y0, y0 if y1 is None else y1, n)
    return np.c_[x, y, np.zeros(n)]


@pytest.mark.parametrize(
    "d, gap, overlap", [(0.010, 0.0, 0.0), (0.0123, 0.0023, 0.0), (0.0081, 0.0, 0.0019)]
)
def test_parallel_courses_a_known_distance_apart(d, gap, overlap):
    figures = spacing_between(line(0, 0.3, 0.0), line(0, 0.3, d), W)
    assert figures == pytest.approx(
        {"min_distance_m": d, "max_distance_m": d, "max_gap_m": gap, "max_overlap_m": overlap},
        abs=1e-12,
    )


def test_converging_courses_give_both_a_gap_and_an_overlap():
    # 12 mm apart at x = 0, 8 mm at x = 0.3, points 3 mm apart, the end points not
    # measured: b's second point is 11.96 mm from a (square to a); a's last but one is
    # 8.04 mm · cos(0.76°) from b (square to b)
    figures = spacing_between(line(0, 0.3, 0.0), line(0, 0.3, 0.012, 0.008), W)
    c = np.cos(np.arctan(0.004 / 0.3))
    assert figures["max_distance_m"] == pytest.approx(0.01196, abs=1e-12)
    assert figures["min_distance_m"] == pytest.approx(0.00804 * c, abs=1e-12)
    assert figures["max_gap_m"] == pytest.approx(0.01196 - W, abs=1e-12)
    assert figures["max_overlap_m"] == pytest.approx(W - 0.00804 * c, abs=1e-12)
    assert figures["max_gap_m"] > 0 and figures["max_overlap_m"] > 0


def test_overhanging_ends_are_not_measured():
    # The second course starts 50 mm later and ends 50 mm later: past each one's end the
    # other has no neighbour, and there the distance to its end point (up to 51 mm) would
    # read as a huge gap.
    a, b = line(0.0, 0.3, 0.0), line(0.05, 0.35, 0.011)
    figures = spacing_between(a, b, W)
    assert figures["max_distance_m"] == pytest.approx(0.011, abs=1e-12)
    assert figures["max_gap_m"] == pytest.approx(0.001, abs=1e-12)
    d = _distances_to(a, b)
    x = a[:, 0]
    assert np.isnan(d[x < 0.05 - 1e-9]).all()
    assert_allclose(d[(x > 0.05 + 0.003) & (x < 0.3)], 0.011, atol=1e-12)


def test_the_nearest_place_inside_a_coarse_segment():
    # b has only 3 points (segments 0.161 m long): a point of a is nearest to b inside a
    # segment, on either side of b's nearest vertex. Where b's nearest vertex is an end,
    # the point is not measured (dense courses: past b's end).
    a, b = line(0.0, 0.3, 0.0, n=31), line(-0.011, 0.311, 0.0095, n=3)
    d = _distances_to(a, b)
    middle = np.abs(a[:, 0] - 0.15) < 0.0805  # nearer b's middle vertex than its ends
    assert_allclose(d[middle], 0.0095, atol=1e-12)
    assert np.isnan(d[~middle]).all() and middle.sum() == 17
    # a kinked b: the nearest place of a point lies on the segment before or after the
    # nearest vertex, whichever is nearer
    kink = np.array([[-0.011, 0.02, 0.0], [0.15, 0.01, 0.0], [0.311, 0.02, 0.0]])
    d = _distances_to(a, kink)
    slope = 0.01 / 0.161
    for x, got in zip(a[middle, 0], d[middle], strict=True):
        y = 0.01 + slope * abs(x - 0.15)  # the kinked line's height above a's point
        expected = 0.01 if np.isclose(x, 0.15) else y / np.sqrt(1 + slope**2)  # the kink
        assert got == pytest.approx(expected, rel=1e-9)


def test_distance_nan_only_where_the_nearest_point_is_an_end():
    b = line(0.0, 0.1, 0.0, n=11)
    points = np.array(
        [[-0.05, 0.01, 0], [0.0, 0.01, 0], [0.05, 0.01, 0], [0.1, 0.01, 0], [0.2, 0, 0]]
    )
    d = _distances_to(points, b)
    assert np.isnan(d[[0, 1, 3, 4]]).all()
    assert d[2] == pytest.approx(0.01, abs=1e-15)


def test_courses_that_never_run_side_by_side():
    # end to end along one line: every point's nearest place is the other's end
    assert spacing_between(line(0.0, 0.1, 0.0), line(0.2, 0.3, 0.0), W) is None
