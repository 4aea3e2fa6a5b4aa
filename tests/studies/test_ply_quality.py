"""The ply's figures on courses whose answers are known: straight courses on a flat plate a
known distance apart, a course laid off its plan, an arc of known radius, profiles with a
known under-compacted share."""

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.studies.ply import parse_courses
from afp_drake.studies.ply_quality import (
    Band,
    Compaction,
    adjacent_pairs,
    fibre_angle_deg,
    pair_gaps,
    start_end_errors,
    steering_radius,
)

UP = np.array([0.0, 0.0, 1.0])


def straight(name, y, length=0.2, x0=0.0, n=401, width=0.010, angle_deg=0.0):
    """A straight course on the plate z = 0 along x (turned by angle_deg about z), at y."""
    s = np.linspace(0.0, length, n)
    a = np.radians(angle_deg)
    centre = np.column_stack([x0 + s * np.cos(a), y + s * np.sin(a), np.zeros(n)])
    return Band(name, centre, np.tile(UP, (n, 1)), width)


@pytest.mark.parametrize("spacing_mm", [10.3, 9.6, 10.0, 12.5])
def test_two_straight_courses_a_known_distance_apart(spacing_mm):
    a, b = straight("A", 0.0), straight("B", spacing_mm * 1e-3)
    g = pair_gaps(a, b)
    expected = (spacing_mm - 10.0) * 1e-3  # gap > 0, overlap < 0
    assert np.abs(g.g - expected).max() < 1e-5  # within 0.01 mm everywhere
    stats = g.stats(gap_tolerance=0.76e-3, overlap_tolerance=0.76e-3)
    assert stats["max_gap_m"] == pytest.approx(max(expected, 0.0), abs=1e-5)
    assert stats["max_overlap_m"] == pytest.approx(max(-expected, 0.0), abs=1e-5)
    assert stats["p50_m"] == pytest.approx(expected, abs=1e-5)
    # both courses' stations, each standing for its own length: the side-by-side length
    # is the courses' length (less the ends, where the nearest point is the other's end)
    assert stats["side_by_side_m"] == pytest.approx(0.2, abs=2e-3)
    over = stats["gap_over_tolerance_m"] + stats["overlap_over_tolerance_m"]
    assert over == (pytest.approx(0.2, abs=2e-3) if abs(expected) > 0.76e-3 else 0.0)


def test_gap_is_symmetric_and_only_where_side_by_side():
    a = straight("A", 0.0, length=0.2)
    b = straight("B", 0.0103, length=0.1, x0=0.05)  # half as long, in A's middle
    ab, ba = pair_gaps(a, b), pair_gaps(b, a)
    assert sorted(ab.g) == pytest.approx(sorted(ba.g))
    assert ab.where[:, 0].min() >= 0.05 - 1e-3 and ab.where[:, 0].max() <= 0.15 + 1e-3
    assert ab.stats(1e-3, 1e-3)["side_by_side_m"] == pytest.approx(0.1, abs=2e-3)


def test_a_course_laid_off_its_plan_shows_the_offset():
    planned = straight("A", 0.0)
    laid = straight("A", 0.0004, length=0.198, x0=0.0015)  # 0.4 mm across, 1.5 mm late
    e = start_end_errors(laid, planned)
    # across is along l = n × t: for t = +x and n = +z, l = +y
    assert e["start_across_m"] == pytest.approx(0.0004, abs=1e-9)
    assert e["start_along_m"] == pytest.approx(0.0015, abs=1e-9)
    assert e["end_along_m"] == pytest.approx(-0.0005, abs=1e-9)
    # and against a neighbour: the planned gap is 0, the laid one 0.4 mm narrower
    neighbour = straight("B", 0.010)
    g_planned = pair_gaps(planned, neighbour).g
    g_laid = pair_gaps(laid, neighbour).g
    assert np.abs(g_planned).max() < 1e-6
    assert g_laid.mean() == pytest.approx(-0.0004, abs=1e-6)


def test_fibre_angle_of_a_turned_course():
    planned = straight("A", 0.0)
    laid = straight("A", 0.0, angle_deg=2.0)
    angle = fibre_angle_deg(laid, planned)
    inner = angle[np.isfinite(angle)]
    assert len(inner) > 100
    assert inner == pytest.approx(2.0, abs=1e-6)  # positive: towards +l
    assert np.isnan(angle[:5]).all()  # the ends, landing and lift-off, are left out
    assert fibre_angle_deg(straight("A", 0.0, angle_deg=-3.0), planned)[50] == pytest.approx(-3.0)


def test_steering_radius_of_an_arc():
    R = 0.5
    phi = np.linspace(0.0, 0.4, 2001)  # 0.2 m of arc
    centre = np.column_stack([R * np.sin(phi), R * (1 - np.cos(phi)), np.zeros_like(phi)])
    band = Band("arc", centre, np.tile(UP, (len(phi), 1)), 0.010)
    r = steering_radius(band)
    assert np.nanmedian(r) == pytest.approx(R, rel=0.01)
    assert np.nanmin(r) == pytest.approx(R, rel=0.02)
    assert np.isinf(np.nanmin(steering_radius(straight("A", 0.0))))


def test_adjacent_pairs_are_the_neighbours_only():
    bands = [straight(f"T{k}", 0.010 * k) for k in range(4)]
    assert adjacent_pairs(bands) == [(0, 1), (1, 2), (2, 3)]
    far = [straight("A", 0.0), straight("B", 0.030)]
    assert adjacent_pairs(far) == []


def test_compaction_of_known_profiles():
    bins = 20
    good = np.full(bins, 1.0e5)
    edge_low = good.copy()
    edge_low[:2] = 0.3e5  # two of 20 sample points under half the mean
    profiles = np.vstack([good] * 90 + [edge_low] * 10)
    s = np.linspace(0.0, 0.099, 100)  # 1 mm per station
    c = Compaction(profiles, s)
    width = c.width_pct(0.5, 0.0)
    assert width[:90] == pytest.approx(100.0)
    assert width[90:] == pytest.approx(90.0)
    stats = c.stats(pressure_fraction=0.5, min_pressure=0.0, band_pct=95.0, length_pct=95.0)
    assert stats["compacted_width_min_pct"] == pytest.approx(90.0)
    # stations 90-99 weak: 9.5 of the 99 mm (the last station stands for half a step)
    assert stats["compacted_length_pct"] == pytest.approx(100 * 89.5 / 99, abs=1e-9)
    assert stats["compaction_pass"] is False
    assert c.stats(0.5, 0.0, band_pct=90.0, length_pct=95.0)["compaction_pass"] is True
    # an absolute floor: 0.9e5 Pa fails the whole width of the good stations too
    assert c.stats(0.5, 1.1e5, 95.0, 95.0)["compacted_width_median_pct"] == 0.0
    # nothing pressed is never compacted
    none = Compaction(np.zeros((3, bins)), np.array([0.0, 1e-3, 2e-3]))
    assert none.stats(0.5, 0.0, 95.0, 95.0)["compacted_length_pct"] == 0.0


def test_course_selection():
    names = [f"T{k:02d}" for k in range(1, 42)]
    assert parse_courses("all", names) == names
    assert parse_courses("T03-T05,T09", names) == ["T03", "T04", "T05", "T09"]
    assert parse_courses("T09,T03", names) == ["T03", "T09"]  # the part's order
    with pytest.raises(AfpInputError, match=r"'T3' is not a course.*T01-T41"):
        parse_courses("T3", names)
    with pytest.raises(AfpInputError, match="runs backwards"):
        parse_courses("T05-T03", names)


def test_a_pair_not_side_by_side_as_laid_does_not_pass():
    from afp_drake.sim.config import PlyConfig
    from afp_drake.studies.ply import _pair_rows

    planned = {"A": straight("A", 0.0), "B": straight("B", 0.010)}
    laid = {"A": straight("A", 0.0), "B": straight("B", 0.010, x0=0.5)}  # laid elsewhere
    (row,) = _pair_rows(planned, laid, PlyConfig())
    assert row["laid_side_by_side_m"] == 0.0 and row["planned_side_by_side_m"] > 0.19
    assert row["pass"] is False
    (ok,) = _pair_rows(planned, planned, PlyConfig())
    assert ok["pass"] is True
