"""Where a part goes and whether a course can be laid there (planning/placement.py): the
course check on straight courses in and out of the arm's reach, its reasons, the placement
candidates' geometry, the search's ranking, and the lines a user reads."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import cKDTree

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.cell.workpiece import PartPlacement
from afp_drake.errors import AfpInputError
from afp_drake.paths import shapes
from afp_drake.paths.mesh_io import load_part_mesh
from afp_drake.planning import placement as pl
from afp_drake.planning.clearance import GOOD_CLEARANCE_M, FastIk
from afp_drake.planning.kinematics import Q_SEED_TOOL_DOWN
from afp_drake.planning.reference import CoursePath


@pytest.fixture
def cell():
    return add_afp_cell(DiagramBuilder(), CellConfig())


def _line(a, b, name="T01", n=21):
    """A straight course from a to b (world), its normal up."""
    p = np.linspace(a, b, n)
    return CoursePath(p, np.tile([0.0, 0.0, 1.0], (n, 1)), name)


HOME = _line([0.35, -0.04, 0.19], [0.35, 0.04, 0.19])
#: A floor of points under the home course, 10 cm below it: clear of the arm.
FLOOR = np.array(
    [[x, y, 0.09] for x in np.linspace(0.25, 0.45, 9) for y in np.linspace(-0.1, 0.1, 9)]
)


def _check(cell, path, **kw):
    ik = FastIk(cell)
    return pl.check_course(ik, path, Q_SEED_TOOL_DOWN, cKDTree(FLOOR), RigidTransform(), **kw)


def test_a_course_in_reach_is_laid_from_its_first_pose(cell):
    reach = _check(cell, HOME)
    assert reach.ok and reach.problem is None
    assert reach.margin_rad > 0.05
    assert reach.clearance_m == pytest.approx(GOOD_CLEARANCE_M)  # measured up to 36 mm
    assert reach.dexterity_m > 0.05
    ik = FastIk(cell)
    ik.plant.SetPositions(ik.context, reach.q_start)
    X = ik.plant.CalcRelativeTransform(ik.context, ik.plant.world_frame(), ik.frame_C)
    # the first pose is 50 mm above the start, where the tool comes down
    np.testing.assert_allclose(X.translation(), [0.35, -0.04, 0.19 + pl.LIFT_M], atol=1e-5)
    np.testing.assert_allclose(X.rotation().matrix()[:, 2], [0.0, 0.0, -1.0], atol=1e-5)
    on = _check(cell, HOME, lift=0.0)
    ik.plant.SetPositions(ik.context, on.q_start)
    X = ik.plant.CalcRelativeTransform(ik.context, ik.plant.world_frame(), ik.frame_C)
    np.testing.assert_allclose(X.translation(), [0.35, -0.04, 0.19], atol=1e-5)


def test_where_a_course_leaves_the_reach_is_named(cell):
    far = _line([0.45, 0.0, 0.19], [1.05, 0.0, 0.19], n=61)  # out along x_W
    reach = _check(cell, far, lift=0.0, exact_fallback=False)
    assert not reach.ok and reach.problem.reason == "" and not reach.problem.lifted
    assert 0.05 < reach.problem.s_m < 0.55
    assert reach.problem.length_m == pytest.approx(0.6)
    np.testing.assert_allclose(reach.problem.p_W, far.at(reach.problem.s_m)[0], atol=1e-9)
    lifted = _check(cell, _line([0.95, 0.0, 0.19], [1.0, 0.0, 0.19]), exact_fallback=False)
    assert not lifted.ok and lifted.problem.lifted and lifted.problem.s_m == 0.0
    # the one that gets further is the better of two that fail
    a = pl.CourseReach(False, 0.0, 0.0, pl.CourseProblem("a", 0.3, 1.0, np.zeros(3), ""))
    b = pl.CourseReach(False, 0.0, 0.0, pl.CourseProblem("b", 0.2, 1.0, np.zeros(3), ""))
    assert pl._better(a, b) and not pl._better(b, a) and not pl._better(a, a)


def test_a_joint_margin_or_a_clearance_too_small_fails_the_course(cell):
    tight = _check(cell, HOME, margin=2.5, exact_fallback=False)
    assert not tight.ok and tight.problem.reason == "joint limit"
    crowded = _check(cell, HOME, clearance=1.0)
    assert not crowded.ok and crowded.problem.reason == "collision"
    assert crowded.problem.lifted and crowded.problem.s_m == 0.0  # the first point


def test_with_one_yaw_the_planners_is_kept(cell):
    both = _check(cell, HOME)
    one = _check(cell, HOME, both_yaws=False)
    assert one.ok and both.ok
    assert pl._quality(both.margin_rad, both.clearance_m) >= pl._quality(
        one.margin_rad, one.clearance_m
    )


def test_the_lines_a_user_reads():
    p = pl.CourseProblem("T07", 0.12345, 0.5, np.array([0.412345, -0.1, 0.19]), "collision")
    assert p.line() == "course T07: at s = 0.123 m of 0.500 m, [0.4123, -0.1, 0.19] m: collision"
    p.lifted = True
    assert p.line() == (
        "course T07: at s = 0.123 m of 0.500 m, 50 mm above it (lift-off and transfer), "
        "[0.4123, -0.1, 0.19] m: collision"
    )
    choice = pl.PlacementChoice(
        PartPlacement([0.412345, 0.0, 0.2], [0.0, 0.0, 90.0]),
        5,
        6,
        0.4567,
        0.0321,
        0.1234,
        28,
        3.21,
    )
    assert choice.describe() == (
        "placement auto: p_WP = [0.4123, 0.0, 0.2] m, yaw 90° (5 of 6 courses can be laid, "
        "joint margin ≥ 0.46 rad, clearance ≥ 32 mm, dexterity ≥ 0.123 m/rad; 28 candidates "
        "in 3.2 s)"
    )


def test_the_reasons_are_spelled_out(cell):
    ik = FastIk(cell)
    limit = pl.CourseProblem("T01", 0.0, 0.08, np.zeros(3), "joint limit")
    assert pl.describe_problem(ik, limit, HOME, Q_SEED_TOOL_DOWN) == (
        f"joint limit (a joint within {ik.margin:g} rad of its limit)"
    )
    hit = pl.CourseProblem("T01", 0.0, 0.08, np.zeros(3), "collision")
    assert pl.describe_problem(ik, hit, HOME, Q_SEED_TOOL_DOWN) == (
        "collision (the arm within 10 mm of the part)"
    )
    far = _line([1.0, 0.0, 0.19], [1.05, 0.0, 0.19])
    out = pl.CourseProblem("T01", 0.0, 0.05, far.at(0.0)[0], "")
    text = pl.describe_problem(ik, out, far, Q_SEED_TOOL_DOWN)
    assert text.startswith("out of reach (") and text.endswith(
        " mm beyond the arm with the tool along the normal)"
    )
    mm = float(text.split("(")[1].split(" mm")[0])
    assert 50.0 < mm < 600.0
    near = pl.CourseProblem("T01", 0.0, 0.08, HOME.at(0.0)[0], "")  # reachable after all
    assert pl.describe_problem(ik, near, HOME, Q_SEED_TOOL_DOWN).startswith(
        "joint limit (reachable"
    )


def test_ranking_by_courses_then_quality_then_home_then_dexterity():
    assert pl._quality(0.25, GOOD_CLEARANCE_M) == pytest.approx(0.5)
    assert pl._quality(1.0, GOOD_CLEARANCE_M / 4) == pytest.approx(0.25)
    assert pl._quality(5.0, 5.0) == 1.0
    assert pl._key(0, 1.0, 1.0, 1.0, 0.0) == (0, 0.0, 0.0, 0.0)
    assert pl._key(3, 0.25, 1.0, 0.2, 0.01234) == (3, 0.5, -0.012, 0.2)
    more = pl._key(4, 0.01, 0.001, 0.1, 0.5)  # more courses beat everything
    good = pl._key(3, 0.5, 1.0, 0.1, 0.5)
    tie = pl._key(3, 0.48, 1.0, 0.1, 0.5)  # within a tenth of the comfortable margin
    worse = pl._key(3, 0.44, 1.0, 0.9, 0.0)  # a tenth less: behind, however near home
    nearer = pl._key(3, 0.5, 1.0, 0.05, 0.3)  # as good, nearer home
    nimbler = pl._key(3, 0.5, 1.0, 0.3, 0.3)  # as near, more dexterous
    assert more > nimbler > nearer > good == tie > worse
    ok = pl.CourseReach(True, 0.5, 0.04)
    worse = pl.CourseReach(True, 0.1, 0.04)
    failed = pl.CourseReach(False, 1.0, 1.0, pl.CourseProblem("a", 0.9, 1.0, np.zeros(3), ""))
    assert pl._better(ok, failed) and not pl._better(failed, ok)
    assert pl._better(ok, worse) and not pl._better(worse, ok) and not pl._better(ok, ok)


def test_the_part_must_stay_above_the_mount_and_out_of_the_base():
    plate = np.array([[x, y, 0.0] for x in (-0.05, 0.05) for y in (-0.05, 0.05)])
    assert pl.base_overlap(plate, RigidTransform([0.4, 0.0, 0.1])) == ""
    assert pl.base_overlap(plate, RigidTransform([0.4, 0.0, -0.0000009])) == ""  # rounding
    assert pl.base_overlap(plate, RigidTransform([0.4, 0.0, -0.012])) == (
        "the part reaches -12 mm below the robot's mounting surface (z_W = 0)"
    )
    assert pl.base_overlap(plate, RigidTransform([0.1, 0.0, 0.1])) == (
        "the part overlaps the robot's base (within 100 mm of its axis below 280 mm), e.g. at "
        "[0.05, -0.05, 0.1] m"
    )
    assert pl.base_overlap(plate, RigidTransform([0.1, 0.0, 0.28])) == ""  # above the column
    # the nearest corner (x − 0.05, ±0.05): 99.9 mm from the axis at x = 0.1365, 100.2 at 0.1368
    assert pl.base_overlap(plate, RigidTransform([0.1365, 0.0, 0.1])).startswith(
        "the part overlaps"
    )
    assert pl.base_overlap(plate, RigidTransform([0.1368, 0.0, 0.1])) == ""


def _plate_part(tmp_path, size=(0.08, 0.05)):
    return load_part_mesh(shapes.curved_sheet(tmp_path / "plate.stl", amplitude=0.0, size=size))


def test_candidates_put_the_courses_top_centre_at_each_distance_and_height(tmp_path):
    part = _plate_part(tmp_path)
    courses = [
        _line([-0.03, -0.02, 0.0], [0.03, -0.02, 0.0]),
        _line([-0.03, 0.02, 0.0], [0.03, 0.02, 0.0]),
    ]
    found = pl.candidate_placements(part, courses)
    assert len(found) == len(pl.YAWS_DEG) * len(pl.DISTANCES_M) * len(pl.HEIGHTS_M)
    pts = np.concatenate([c.points_W for c in courses])
    seen = set()
    for c in found:
        X = c.X_WP()
        placed = pts @ X.rotation().matrix().T + X.translation()
        lo, hi = placed.min(axis=0), placed.max(axis=0)
        centre = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2])
        assert any(abs(centre[0] - d) < 1e-6 for d in pl.DISTANCES_M)
        assert abs(centre[1]) < 1e-6 and any(abs(centre[2] - h) < 1e-6 for h in pl.HEIGHTS_M)
        assert c.rpy_WP_deg[:2] == [0.0, 0] and not c.auto
        seen.add((round(centre[0], 4), round(centre[2], 4), c.rpy_WP_deg[2]))
    assert len(seen) == len(found)
    down = pl.candidate_placements(part, courses, upside_down=True)
    assert down and all(c.rpy_WP_deg[0] == 180.0 for c in down)
    for c in down:
        X = c.X_WP()
        placed = pts @ X.rotation().matrix().T + X.translation()
        assert any(abs(placed[:, 2].max() - h) < 1e-6 for h in pl.HEIGHTS_M)


def test_a_part_too_big_for_any_candidate_is_refused(tmp_path, cell):
    big = _plate_part(tmp_path, size=(0.92, 0.92))
    courses = [_line([-0.4, 0.0, 0.0], [0.4, 0.0, 0.0])]
    assert pl.candidate_placements(big, courses) == []
    with pytest.raises(
        AfpInputError, match=r"plate\.stl: no candidate placement keeps the part above"
    ):
        pl.choose_placement(cell, big, courses)


def test_home_distance_of_a_placement(tmp_path):
    courses = [
        _line([-0.03, -0.02, 0.0], [0.03, -0.02, 0.0]),
        _line([-0.03, 0.02, 0.0], [0.03, 0.02, 0.0]),
    ]
    at_home = PartPlacement(list(pl.HOME_M), [0.0, 0.0, 90.0])
    assert pl._home_distance(at_home, courses) == pytest.approx(0.0, abs=1e-12)
    off = PartPlacement([0.35, 0.03, 0.15], [0.0, 0.0, 0.0])
    assert pl._home_distance(off, courses) == pytest.approx(np.hypot(0.03, 0.04))
    lifted = [_line([-0.03, 0.0, 0.01], [0.03, 0.0, 0.02])]  # the top is the highest point
    assert pl._home_distance(PartPlacement([0.35, 0.0, 0.17], [0.0, 0.0, 0.0]), lifted) == (
        pytest.approx(0.0, abs=1e-12)
    )
    # upside down: the courses' extent as turned over, its top the lowest point before
    down = PartPlacement([0.35, 0.0, 0.2], [180.0, 0.0, 0.0])
    assert pl._home_distance(down, lifted) == pytest.approx(0.0, abs=1e-12)


def test_courses_into_the_world(tmp_path):
    X = RigidTransform(RollPitchYaw(0.0, 0.0, np.pi / 2), [0.3, 0.1, 0.2])
    (w,) = pl._in_world([_line([0.0, 0.0, 0.0], [0.05, 0.0, 0.0], "T09")], X)
    assert w.name == "T09"
    np.testing.assert_allclose(w.points_W[-1], [0.3, 0.15, 0.2], atol=1e-12)
    np.testing.assert_allclose(w.normals_W[0], [0.0, 0.0, 1.0], atol=1e-12)


def test_check_courses_chains_the_seeds_and_fills_in_the_reasons(cell, tmp_path):
    part = _plate_part(tmp_path)
    X_WP = RigidTransform([0.35, 0.0, 0.09])
    far = _line([0.98, 0.0, 0.19], [1.02, 0.0, 0.19], "T02")
    problems = pl.check_courses(cell, [HOME, far], part, X_WP)
    assert [p.course for p in problems] == ["T02"]
    assert problems[0].reason.startswith("out of reach (")
    assert pl.check_courses(cell, [HOME], part, X_WP) == []
    with pytest.raises(AfpInputError) as e:
        pl.check_courses(cell, [HOME], part, RigidTransform([0.35, 0.0, -0.05]))
    assert str(e.value).startswith(f"{part.path} at p_WP = [0.35, 0.0, -0.05] m: the part reaches")
    assert str(e.value).endswith("; place it elsewhere (--placement X,Y,Z,YAW_DEG, or auto)")


def test_the_search_keeps_a_placement_that_lays_every_course(cell, tmp_path):
    part = _plate_part(tmp_path)
    courses = [
        _line([-0.03, y, 0.0], [0.03, y, 0.0], f"T0{i}")
        for i, y in enumerate((-0.02, 0.0, 0.02), 1)
    ]
    choice = pl.choose_placement(cell, part, courses, finalists=2)
    assert choice.courses_ok == choice.courses == 3 and choice.problems == []
    assert choice.candidates == len(pl.candidate_placements(part, courses))
    assert choice.margin_rad > 0.1 and choice.clearance_m >= pl.CLEARANCE_M
    assert choice.dexterity_m > 0 and choice.wall_time_s > 0
    X = choice.placement.X_WP()
    assert pl.check_courses(cell, pl._in_world(courses, X), part, X) == []
    # among placements as good, the one nearest where the gains were tuned
    assert pl._home_distance(choice.placement, courses) < 0.1


def test_candidates_of_courses_off_the_parts_origin_and_of_a_long_part(tmp_path):
    part = _plate_part(tmp_path)
    off = [
        _line([0.01, 0.005, 0.002], [0.03, 0.005, 0.004]),
        _line([0.01, 0.015, 0.0], [0.03, 0.015, 0.0]),
    ]
    pts = np.concatenate([c.points_W for c in off])
    for upside_down in (False, True):
        for c in pl.candidate_placements(part, off, upside_down=upside_down):
            X = c.X_WP()
            placed = pts @ X.rotation().matrix().T + X.translation()
            lo, hi = placed.min(axis=0), placed.max(axis=0)
            assert any(abs((lo[0] + hi[0]) / 2 - d) < 1e-6 for d in pl.DISTANCES_M)
            assert abs((lo[1] + hi[1]) / 2) < 1e-6
            assert any(abs(hi[2] - h) < 1e-6 for h in pl.HEIGHTS_M)
    # a long part: along x_W (yaw 0, 180) it reaches into the base column at the nearest
    # distance; across (yaw 90, 270) it does not
    long = _plate_part(tmp_path, size=(0.46, 0.04))
    along = [_line([-0.2, 0.0, 0.0], [0.2, 0.0, 0.0])]
    found = pl.candidate_placements(long, along)
    kept = {(c.rpy_WP_deg[2], round(c.X_WP().multiply([0.0, 0.0, 0.0])[0], 3)) for c in found}
    assert len(found) < len(pl.YAWS_DEG) * len(pl.DISTANCES_M) * len(pl.HEIGHTS_M)
    assert all(yaw in (90.0, 270.0) for yaw, x in kept if x < 0.33)
    assert any(yaw == 0.0 for yaw, _ in kept)  # along x further out: clear of the base
    # ±0.23 m along x: at 0.30 m in front it reaches 0.07 m from the axis (inside the
    # column's 0.1 m), at 0.375 m 0.145 m; across, ±0.02 m: clear everywhere
    assert len(found) == 36 - 2 * 1 * len(pl.HEIGHTS_M)


def test_home_distance_of_courses_off_the_parts_origin():
    off = [_line([0.01, 0.005, 0.002], [0.03, 0.025, 0.004])]  # centre (0.02, 0.015), top 0.004
    placement = PartPlacement([0.33, -0.015, 0.186], [0.0, 0.0, 0.0])
    assert pl._home_distance(placement, off) == pytest.approx(0.0, abs=1e-12)
    down = PartPlacement([0.37, 0.02, 0.2], [180.0, 0.0, 0.0])  # turned over about x
    # as placed: x 0.37 + 0.02, y 0.02 − (0.005 … 0.025) centred at 0.005, top 0.2 − 0.002
    expected = np.linalg.norm([0.39 - 0.35, 0.005, 0.198 - 0.19])
    assert pl._home_distance(down, off) == pytest.approx(expected, rel=1e-9)


def test_tool_rotations_from_normals_and_tangents_of_any_length():
    n = np.array([[0.0, 0.0, 2.0], [0.0, 0.6, 0.8]])
    t = np.array([[3.0, 0.0, 0.5], [1.0, 0.0, 0.0]])  # not square to the normal, not unit
    for flip in (False, True):
        R = pl._tool_rotations(n, t, flip)
        for k in range(2):
            np.testing.assert_allclose(R[k].T @ R[k], np.eye(3), atol=1e-12)
            assert np.linalg.det(R[k]) == pytest.approx(1.0)
            z = -n[k] / np.linalg.norm(n[k])
            np.testing.assert_allclose(R[k][:, 2], z, atol=1e-12)
            x = t[k] - (t[k] @ z) * z
            x = (-x if flip else x) / np.linalg.norm(x)
            np.testing.assert_allclose(R[k][:, 0], x, atol=1e-12)


def test_the_course_is_sampled_every_step_from_its_start(cell):
    far = _line([0.45, 0.0, 0.19], [1.05, 0.0, 0.19], n=61)
    reach = _check(cell, far, lift=0.0, exact_fallback=False, step=0.03)
    # evenly spaced samples at most 30 mm apart, as few as that allows: the course's
    # length in m = ceil(L / 30 mm) intervals (L is 0.6 m and a hair: 21 of 28.6 mm)
    L = far.length
    m = int(np.ceil(L / 0.03))
    assert L / m <= 0.03 < L / (m - 1)
    s = reach.problem.s_m
    assert abs(s / (L / m) - round(s / (L / m))) < 1e-9


def test_the_below_the_mount_message_rounds_to_the_millimetre():
    plate = np.array([[x, y, 0.0] for x in (-0.05, 0.05) for y in (-0.05, 0.05)])
    assert pl.base_overlap(plate, RigidTransform([0.4, 0.0, -0.01249])).startswith(
        "the part reaches -12 mm below"
    )
    corner = pl.base_overlap(plate + [0.00012, 0.0, 0.0], RigidTransform([0.1, 0.0, 0.1]))
    assert corner.endswith("e.g. at [0.05, -0.05, 0.1] m")  # to the millimetre


def test_the_search_turns_the_part_over_for_its_other_skin_and_names_what_it_cannot_lay(
    cell, tmp_path
):
    part = _plate_part(tmp_path)
    courses = [
        _line([-0.03, y, 0.0], [0.03, y, 0.0], f"T0{i}") for i, y in enumerate((-0.02, 0.02), 1)
    ]
    underside = [  # the −z skin's courses: their normals down, the part turned over
        CoursePath(c.points_W, -c.normals_W, c.name) for c in courses
    ]
    down = pl.choose_placement(cell, part, underside, finalists=1, upside_down=True)
    assert down.placement.rpy_WP_deg[0] == 180.0 and down.courses_ok == 2
    assert 0.0 < down.wall_time_s < 60.0
    # a strip 0.9 m across its courses: wherever it goes, the far courses are out of reach
    strip = _plate_part(tmp_path, size=(0.06, 0.9))
    wide = [
        _line([-0.02, y, 0.0], [0.02, y, 0.0], f"T{i:02d}")
        for i, y in enumerate(np.linspace(-0.44, 0.44, 5), 1)
    ]
    choice = pl.choose_placement(cell, strip, wide, finalists=1)
    assert 0 < choice.courses_ok < choice.courses == 5
    assert len(choice.problems) == 5 - choice.courses_ok
    assert {p.course for p in choice.problems} <= {"T01", "T02", "T04", "T05"}


def test_no_candidate_says_what_to_do(tmp_path, cell):
    big = _plate_part(tmp_path, size=(0.92, 0.92))
    with pytest.raises(AfpInputError) as e:
        pl.choose_placement(cell, big, [_line([-0.4, 0.0, 0.0], [0.4, 0.0, 0.0])])
    assert str(e.value) == (
        f"{big.path}: no candidate placement keeps the part above the robot's mounting "
        "surface and out of its base; place it with --placement X,Y,Z,YAW_DEG"
    )


def test_with_one_yaw_the_one_whose_start_is_nearest_the_seed_is_followed(cell):
    ik = FastIk(cell)
    seed = np.asarray(Q_SEED_TOOL_DOWN, dtype=float)
    for path in (HOME, _line([0.3, 0.1, 0.2], [0.38, 0.12, 0.2])):
        p, n, t = path.at(np.array([0.0]))
        starts = {}
        for flip in (False, True):
            R = pl._tool_rotations(n, t, flip)[0]
            q, ok = ik.solve_pose(p[0], R, seed)
            if ok:  # only a yaw reachable at the start counts
                starts[flip] = np.linalg.norm(q - seed)
        assert starts
        nearest = min(starts, key=starts.get)
        reach = pl.check_course(
            ik, path, seed, cKDTree(FLOOR), RigidTransform(), lift=0.0, both_yaws=False
        )
        assert reach.ok
        np.testing.assert_allclose(np.linalg.norm(reach.q_start - seed), starts[nearest], rtol=1e-6)
        ik.plant.SetPositions(ik.context, reach.q_start)
        R_q = ik.plant.CalcRelativeTransform(ik.context, ik.plant.world_frame(), ik.frame_C)
        x_feed = R_q.rotation().matrix()[:, 0]
        assert np.sign(x_feed @ t[0]) == (-1.0 if nearest else 1.0)


def test_check_courses_samples_every_10_mm_by_default(cell, tmp_path):
    part = _plate_part(tmp_path)
    far = _line([0.45, 0.0, 0.19], [1.05, 0.0, 0.19], "T09", n=61)
    (problem,) = pl.check_courses(cell, [far], part, RigidTransform([0.35, 0.0, 0.09]))
    m = int(np.ceil(far.length / 0.01))  # intervals of at most 10 mm
    assert problem.s_m > 0.0
    assert abs(problem.s_m / (far.length / m) - round(problem.s_m / (far.length / m))) < 1e-9
