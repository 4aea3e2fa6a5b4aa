"""The motion check's pieces (planning/motion_check.py) on made-up phases and distances:
the lines a user reads, the sample times of each kind of phase, the screen-then-measure
rule and its refusal word for word, the phases grouped by course and which count the
roller; the checker on a plate is tests/planning/test_motion_check.py."""

from types import SimpleNamespace

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.planning import motion_check as mc
from afp_drake.planning.clearance import GOOD_CLEARANCE_M
from afp_drake.planning.reference import Phase


def _row(**kw):
    base = dict(
        course="T36",
        phase="TRANSFER",
        t_s=3.456,
        clearance_m=0.0123,
        body="link_6",
        roller_checked=True,
    )
    return mc.MotionClearance(**(base | kw))


def test_the_lines_a_user_reads():
    assert _row().line() == (
        "course T36, transfer (arm, head and roller): link_6 +12.3 mm from the part at t = 3.46 s"
    )
    assert _row(clearance_m=-0.0021, roller_checked=False, phase="COURSE").line() == (
        "course T36, course (arm and head; the roller presses): link_6 -2.1 mm from the part "
        "at t = 3.46 s"
    )
    assert _row(clearance_m=0.0251, exact=False).line() == (
        "course T36, transfer (arm, head and roller): ≥ 25.1 mm from the part (screened)"
    )
    far = f"≥ {GOOD_CLEARANCE_M * 1e3:.0f} mm from the part"
    assert _row(clearance_m=GOOD_CLEARANCE_M).line().endswith(far)
    assert _row(clearance_m=GOOD_CLEARANCE_M - 5e-10, exact=False).line().endswith(far)
    assert not _row(clearance_m=GOOD_CLEARANCE_M - 2e-9).line().endswith(far)
    assert _row().as_dict()["arm_clearance_m"] != _row().as_dict()["arm_clearance_m"]  # NaN
    assert _row().as_dict()["exact"] is True


def _segment(phase, t0, t1, feed=None):
    s = SimpleNamespace(phase=phase, t0=t0, t1=t1, duration=t1 - t0, course_index=0)
    if feed is not None:
        s.feed_rate = feed
    return s


def test_each_phase_is_sampled_as_its_motion_needs():
    np.testing.assert_allclose(mc._sample_times(_segment(Phase.HOLD, 1.0, 3.0)), [1.0, 2.0, 3.0])
    free = mc._sample_times(_segment(Phase.TRANSFER, 0.0, 1.0))
    np.testing.assert_allclose(np.diff(free), mc.FREE_DT)
    assert free[0] == 0.0 and free[-1] == 1.0
    # a course every 5 mm of travel: 0.1 s at 50 mm/s; at 10 mm/s the cap of 0.25 s
    course = mc._sample_times(_segment(Phase.COURSE, 2.0, 4.0, feed=0.05))
    np.testing.assert_allclose(np.diff(course), 0.1)
    paper = mc._sample_times(_segment(Phase.COURSE, 2.0, 4.0, feed=0.01))
    np.testing.assert_allclose(np.diff(paper), mc.COURSE_DT_MAX)
    slow = mc._sample_times(_segment(Phase.COURSE, 0.0, 1.0, feed=0.001))
    np.testing.assert_allclose(np.diff(slow), mc.COURSE_DT_MAX)
    fast = mc._sample_times(_segment(Phase.COURSE, 0.0, 0.3, feed=0.1))  # 50 ms a step
    assert len(fast) == 7
    bare = mc._sample_times(_segment(Phase.COURSE, 0.0, 1.0))  # no feed rate: the cap
    np.testing.assert_allclose(np.diff(bare), mc.COURSE_DT_MAX)
    short = mc._sample_times(_segment(Phase.DESCENT, 5.0, 5.01))  # both ends at least
    np.testing.assert_allclose(short, [5.0, 5.01])
    uneven = mc._sample_times(_segment(Phase.APPROACH, 0.0, 0.12))  # ceil(2.4) + 1 = 4
    np.testing.assert_allclose(uneven, np.linspace(0.0, 0.12, 4))


class FakeChecker:
    """Screen bounds and exact distances by sample (q holds the sample's time), the roller
    adding `roller_gap` closer."""

    def __init__(self, bounds, exact, roller_gap=0.0):
        self.bounds, self.exact_d, self.gap, self.calls = bounds, exact, roller_gap, []

    def screen(self, q, roller):
        return self.bounds(q[0]) - (self.gap if roller else 0.0)

    def exact(self, q, roller):
        self.calls.append((round(float(q[0]), 6), roller))
        return self.exact_d(q[0]) - (self.gap if roller else 0.0), "roller" if roller else "link_5"


def _trajectory(segments):
    return SimpleNamespace(
        reference=SimpleNamespace(segments=segments),
        q_d=SimpleNamespace(vector_values=lambda t: np.vstack([t] * 6)),
    )


def test_the_least_is_screened_everywhere_and_measured_where_it_is_small():
    checker = FakeChecker(lambda t: 0.004 + abs(t - 0.5), lambda t: 0.005 + abs(t - 0.5))
    times = np.linspace(0.0, 1.0, 11)
    q = np.vstack([times] * 6)
    row = mc._least(checker, "T01", Phase.TRANSFER, times, q, False, 0.0)
    assert (row.course, row.phase, row.t_s) == ("T01", "TRANSFER", 0.5)
    assert row.clearance_m == pytest.approx(0.005) and row.body == "link_5" and row.exact
    assert checker.calls == [(0.5, False)]  # only where the screen was least
    far = FakeChecker(lambda t: 0.02 + t, lambda t: 0.021 + t)
    row = mc._least(far, "T01", Phase.TRANSFER, times, q, True, 0.0)
    assert not row.exact and row.body == "(screened)" and row.clearance_m == pytest.approx(0.02)
    assert far.calls == []
    farther = FakeChecker(lambda t: 1.0, lambda t: 1.0)
    assert (
        mc._least(farther, "T01", Phase.HOLD, times, q, True, 0.0).clearance_m == GOOD_CLEARANCE_M
    )
    edge = FakeChecker(lambda t: mc.REFINE_BELOW_M, lambda t: 0.5)
    assert not mc._least(edge, "T01", Phase.HOLD, times, q, True, 0.0).exact


def test_every_sample_the_screen_cannot_clear_is_measured():
    bounds = lambda t: 0.001 if t in (0.2, 0.7) else (0.0005 if t == 0.9 else 0.03)  # noqa: E731
    checker = FakeChecker(bounds, lambda t: 0.003 if t != 0.7 else 0.0025)
    times = np.round(np.linspace(0.0, 1.0, 11), 6)
    q = np.vstack([times] * 6)
    row = mc._least(checker, "T02", Phase.APPROACH, times, q, True, 0.001)
    assert sorted(checker.calls) == [(0.2, True), (0.7, True), (0.9, True)]
    assert row.t_s == 0.7 and row.clearance_m == pytest.approx(0.0025)
    tie = FakeChecker(lambda t: 0.001, lambda t: 0.003)  # equal everywhere: the first kept
    assert mc._least(tie, "T02", Phase.APPROACH, times, q, True, 0.001).t_s == 0.0


def test_a_motion_into_the_part_is_refused_naming_it():
    checker = FakeChecker(lambda t: 0.0, lambda t: -0.0021 if t == 0.3 else 0.004)
    times = np.round(np.linspace(0.0, 1.0, 11), 6)
    with pytest.raises(AfpInputError) as e:
        mc._least(checker, "T36", Phase.HOLD, times, np.vstack([times] * 6), True, 0.002)
    assert str(e.value) == (
        "the planned motion collides with the part: course T36, hold (arm, head and roller): "
        "roller -2.1 mm from the part at t = 0.30 s; the least allowed is 2.0 mm "
        "(trajectory.min_motion_clearance). Raise trajectory.transfer_clearance or "
        "trajectory.standoff, or move the part (cell.part.placement)"
    )
    at_limit = FakeChecker(lambda t: 0.0, lambda t: 0.002)
    row = mc._least(at_limit, "T36", Phase.HOLD, times, np.vstack([times] * 6), True, 0.002)
    assert row.clearance_m == 0.002  # the least allowed itself is allowed


def test_the_phases_are_grouped_by_course_and_the_roller_counted_where_it_is_free():
    segments = [
        _segment(Phase.HOLD, 0.0, 1.0),
        _segment(Phase.APPROACH, 1.0, 1.5),
        _segment(Phase.DESCENT, 1.5, 2.0),
        _segment(Phase.COURSE, 2.0, 3.0, feed=0.01),
        _segment(Phase.RETRACT, 3.0, 3.5),
        _segment(Phase.TRANSFER, 3.5, 4.0),
        _segment(Phase.DESCENT, 4.0, 4.5),
        _segment(Phase.COURSE, 4.5, 5.0, feed=0.01),
    ]
    for s, i in zip(segments, (0, 0, 0, 0, 0, 1, 1, 1), strict=True):
        s.course_index = i
    segments[0].course_index = -1  # before any course
    checker = FakeChecker(lambda t: 0.003 + 0.0005 * t, lambda t: 0.003 + 0.0005 * t, 0.002)
    rows = mc.motion_clearances(checker, _trajectory(segments), ["T01", "T02"], 0.0)
    keys = [(r.course, r.phase, r.roller_checked) for r in rows]
    assert keys == [
        ("the start", "HOLD", True),
        ("T01", "APPROACH", True),
        ("T01", "DESCENT", True),
        ("T01", "COURSE", False),
        ("T01", "RETRACT", False),
        ("T02", "TRANSFER", True),
        ("T02", "DESCENT", True),
        ("T02", "COURSE", False),
    ]
    for r in rows:
        if r.roller_checked:  # the arm and head alone: the roller's gap left out
            assert r.arm_clearance_m == pytest.approx(r.clearance_m + 0.002)
            assert r.arm_body == "link_5" and r.body == "roller"
        else:
            assert r.arm_clearance_m == r.clearance_m and r.arm_body == r.body == "link_5"
    without = mc.motion_clearances(checker, _trajectory(segments), ["T01", "T02"], touchdown=False)
    assert [r.roller_checked for r in without if r.phase == "DESCENT"] == [False, False]
    assert [r.roller_checked for r in without if r.phase == "APPROACH"] == [True]
    beyond = mc.motion_clearances(checker, _trajectory(segments), ["T01"], 0.0)
    assert [r.course for r in beyond][-3:] == ["#2"] * 3  # no name for course 1: its number


def test_the_checker_samples_the_part_at_its_spacing_and_leaves_the_config_alone():
    import trimesh
    from pydrake.math import RigidTransform

    from afp_drake.paths.mesh_io import PartMesh
    from afp_drake.sim.presets import preset

    v = [[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]]
    plate = PartMesh(trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False), "plate", "m")
    cell = preset().cell
    coarse = mc.MotionChecker(cell, plate, RigidTransform([0.3, 0.0, 0.1]), spacing=0.01)
    fine = mc.MotionChecker(cell, plate, RigidTransform([0.3, 0.0, 0.1]))
    assert len(fine.points_W) > 3 * len(coarse.points_W)
    assert 0.5 * 0.01 / 0.005**2 < len(fine.points_W) < 4 * 0.01 / 0.005**2
    np.testing.assert_allclose(fine.points_W[:, 2], 0.1)
    assert fine.points_W[:, 0].min() >= 0.3 - 1e-12 and fine.points_W[:, 0].max() <= 0.4 + 1e-12
    assert cell.part.stl == preset().cell.part.stl  # the run's config keeps its part
    assert fine.cell.part is None  # the checker's cell has none: the points are the part
    assert fine._roller_ids and all("roller" in fine._body_of[g] for g in fine._roller_ids)
