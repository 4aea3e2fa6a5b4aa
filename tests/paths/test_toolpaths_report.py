"""What `plan_courses` reports besides the courses: its parameters' checks, the summary
that becomes paths.json (planes, skin, every course's record, neighbours, repairs), the
console lines, and its refusals, on parts whose answers are known (a box, a plate)."""

import dataclasses

import numpy as np
import pytest
import trimesh
from conftest import cylinder_patch, save
from numpy.testing import assert_allclose

from afp_drake.errors import AfpInputError
from afp_drake.paths import toolpaths as tp
from afp_drake.paths.mesh_io import load_part_mesh
from afp_drake.paths.toolpaths import CoursePlan, ToolpathParams, plan_courses, plan_lines

# A 0.3 x 0.4 x 0.05 m box, its top at z = 0.025: 41 straight courses 0.3 m long across y.
BOX = (0.3, 0.4, 0.05)


@pytest.fixture(scope="module")
def box_stl(tmp_path_factory):
    return save(trimesh.creation.box(BOX), tmp_path_factory.mktemp("box") / "box.stl")


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def box_plan(box_stl):
    return plan_courses(box_stl)


# --- the parameters' checks ----------------------------------------------------------

POSITIVE = (
    "spacing",
    "max_step",
    "max_normal_turn_deg",
    "knot_spacing",
    "max_knot_spacing",
    "knot_turn_deg",
)


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_lengths_and_angles_must_be_positive(name, value):
    with pytest.raises(AfpInputError) as e:
        ToolpathParams(**{name: value}).validate()
    assert str(e.value) == f"{name} = {value} must be > 0"


def test_the_smallest_positive_values_are_accepted():
    ToolpathParams(
        spacing=1e-9,
        max_step=1e-9,
        max_normal_turn_deg=1e-9,
        knot_spacing=1e-9,
        max_knot_spacing=1e-9,  # equal to knot_spacing: allowed
        knot_turn_deg=1e-9,
        n_max=3,
        max_tilt_deg=89.999,
    ).validate()
    ToolpathParams(max_tilt_deg=0.001).validate()


@pytest.mark.parametrize(
    "fields, message",
    [
        (
            {"knot_spacing": 0.002, "max_knot_spacing": 0.0019},
            "max_knot_spacing must be at least knot_spacing",
        ),
        ({"method": "grid"}, "method 'grid' is not one of slice, vertices"),
        ({"n_max": 2}, "n_max = 2 must be at least 3"),
        ({"max_tilt_deg": 0.0}, "max_tilt_deg = 0.0 must be in (0, 90)"),
        ({"max_tilt_deg": 90.0}, "max_tilt_deg = 90.0 must be in (0, 90)"),
        ({"direction": (0.0, 1.0)}, "direction = (0.0, 1.0) must be a non-zero 3-vector"),
        ({"direction": (0.0, 0.0, 0.0)}, "direction = (0.0, 0.0, 0.0) must be a non-zero 3-vector"),
        (
            {"approach": (0.0, np.nan, -1.0)},
            "approach = (0.0, nan, -1.0) must be a non-zero 3-vector",
        ),
        (
            {"direction": (0.0, 0.0, 2.0)},
            "direction and approach are parallel; courses need both",
        ),
        (
            {"direction": (1e-7, 0.0, 1.0)},
            "direction and approach are parallel; courses need both",
        ),
    ],
)
def test_a_bad_parameter_is_named_with_what_is_valid(fields, message):
    with pytest.raises(AfpInputError) as e:
        ToolpathParams(**fields).validate()
    assert str(e.value) == message


def test_nearly_parallel_direction_and_approach_are_still_accepted():
    ToolpathParams(direction=(1e-5, 0.0, 1.0)).validate()


def test_unit_directions_and_the_feed():
    p = ToolpathParams(direction=(0.0, 3.0, 0.0), approach=(0.0, 0.0, -2.0))
    assert_allclose(p.unit_direction, [0, 1, 0])
    assert_allclose(p.unit_approach, [0, 0, -1])
    assert_allclose(p.feed, [1, 0, 0])  # approach × direction
    q = ToolpathParams(direction=(1.0, 1.0, 0.0), approach=(0.0, 0.0, -1.0))
    assert_allclose(q.feed, np.array([1.0, -1.0, 0.0]) / np.sqrt(2))


@pytest.mark.parametrize(
    "approach, name",
    [((0.0, 0.0, -1.0), "+z"), ((0.0, 0.0, 3.0), "-z"), ((1.0, 0.0, 0.0), ""), ((0, 0.1, -1), "")],
)
def test_skin_of_names_the_side(approach, name):
    assert tp.skin_of(approach) == name


# --- the summary ---------------------------------------------------------------------


def test_box_summary(box_plan, box_stl):
    s = box_plan.summary
    assert (s["part"], s["frame"], s["units"], s["method"]) == (box_stl, "part", "m", "slice")
    assert s["parameters"] == dataclasses.asdict(ToolpathParams())
    assert s["mesh"]["faces_in_file"] == 12 and s["mesh"]["pieces"] == 1
    assert s["skin"] == {"faces": 2, "faces_total": 12, "max_tilt_deg": 60.0}
    assert (s["split_strips"], s["dropped"], s["warnings"]) == ([], [], [])
    assert set(box_plan.timing_s) == {"load", "slice", "resample", "quality", "total"}
    t = box_plan.timing_s
    assert all(v >= 0 for v in t.values())
    assert t["total"] == pytest.approx(t["load"] + t["slice"] + t["resample"] + t["quality"])


def test_planes_report(box_plan):
    planes = box_plan.summary["planes"]
    half = BOX[1] / 2
    assert planes["count"] == 41 and len(planes["offsets_m"]) == 41
    assert planes["direction"] == [0.0, 1.0, 0.0]
    assert planes["spacing_m"] == 0.01
    assert_allclose(planes["skin_extent_m"], [-half, half], atol=1e-7)
    assert planes["end_inset_m"] == 1e-4
    # the end planes sit on the box's edges, so both are moved 0.1 mm inside
    assert planes["first_inset"] is True and planes["last_inset"] is True
    assert_allclose(planes["offsets_m"][0], -half + 1e-4, atol=1e-7)
    assert_allclose(planes["offsets_m"][-1], half - 1e-4, atol=1e-7)
    assert_allclose(np.diff(planes["offsets_m"][1:-1]), 0.01, atol=1e-9)


def test_planes_report_when_no_plane_is_moved():
    offsets = np.array([0.005, 0.015])
    report = tp._planes_report(offsets, 0.0, 0.02, ToolpathParams(), 1e-4)
    assert (report["first_inset"], report["last_inset"]) == (False, False)
    report = tp._planes_report(np.array([1e-4, 0.015]), 0.0, 0.02, ToolpathParams(), 1e-4)
    assert (report["first_inset"], report["last_inset"]) == (True, False)
    report = tp._planes_report(np.array([0.005, 0.01, 0.0199]), 0.0, 0.02, ToolpathParams(), 1e-4)
    assert (report["first_inset"], report["last_inset"]) == (False, True)
    assert report["count"] == 3
    report = tp._planes_report(np.array([0.0, 0.02]), 0.0, 0.02, ToolpathParams(), 0.0)
    assert (report["first_inset"], report["last_inset"], report["end_inset_m"]) == (
        False,
        False,
        0.0,
    )
    assert report["offsets_m"] == [0.0, 0.02] and report["skin_extent_m"] == [0.0, 0.02]


def test_every_course_record(box_plan):
    offsets = box_plan.summary["planes"]["offsets_m"]
    for i, (course, e) in enumerate(
        zip(box_plan.courses, box_plan.summary["courses"], strict=True)
    ):
        assert e["name"] == course.name == f"T{i + 1:02d}"
        assert e["file"] == f"T{i + 1:02d}.txt"
        assert e["plane_index"] == i and e["plane_offset_m"] == offsets[i]
        assert e["length_m"] == pytest.approx(BOX[0], abs=1e-6)
        assert e["length_m"] == course.length
        assert e["n_points"] == course.n_points == len(course.positions)
        assert e["max_curvature_1_per_m"] == pytest.approx(0.0, abs=1e-9)
        # straight: no steering (a float's noise reads as a radius of a million km)
        assert e["min_steering_radius_m"] is None or e["min_steering_radius_m"] > 1e9
        assert e["max_normal_turn_deg"] == pytest.approx(0.0, abs=1e-9)
        assert e["max_step_m"] == pytest.approx(np.diff(course.arc_length).max())
        assert 0.0 < e["max_step_m"] <= 0.005
        assert e["max_mesh_deviation_m"] == pytest.approx(0.0, abs=1e-9)
        assert e["n_max_reached"] is False
        assert e["start_m"] == course.positions[0].tolist()
        assert e["end_m"] == course.positions[-1].tolist()
        assert_allclose(e["start_m"], [-BOX[0] / 2, offsets[i], BOX[2] / 2], atol=1e-7)
        assert_allclose(e["end_m"], [BOX[0] / 2, offsets[i], BOX[2] / 2], atol=1e-7)
    assert box_plan.summary["courses"][0]["min_steering_radius_m"] is None


def test_a_curved_course_records_its_curvature_and_turn(tmp_path):
    # The cylinder patch (radius 0.1 m, axis y) is cut across y: each course an arc of
    # curvature 10 1/m, no steering in the surface, its normal turning along it.
    dut = plan_courses(save(cylinder_patch(), tmp_path / "cyl.stl"))
    for course, e in zip(dut.courses, dut.summary["courses"], strict=True):
        assert e["max_curvature_1_per_m"] == pytest.approx(10.0, rel=0.02)
        n = course.normals
        turn = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[:-1], n[1:]), -1, 1)))
        assert e["max_normal_turn_deg"] == pytest.approx(turn.max(), abs=1e-6)
        assert 0.5 < e["max_normal_turn_deg"] <= 5.0
        kg = e["min_steering_radius_m"]
        assert kg is None or kg > 10.0  # a geodesic: straight in the surface


def test_neighbours_on_the_box(box_plan):
    adjacent = box_plan.summary["adjacent"]
    assert [a["courses"] for a in adjacent] == [
        [f"T{i:02d}", f"T{i + 1:02d}"] for i in range(1, 41)
    ]
    # the inner planes are one tow width apart: no gap, no overlap; the moved end planes
    # 0.1 mm closer to their neighbour: 0.1 mm overlap there
    inner = adjacent[1:-1]
    assert all(a["min_distance_m"] == pytest.approx(0.01, abs=1e-7) for a in inner)
    assert all(a["max_gap_m"] == pytest.approx(0.0, abs=1e-7) for a in adjacent)
    assert adjacent[0]["max_overlap_m"] == pytest.approx(1e-4, abs=1e-7)
    assert adjacent[-1]["max_overlap_m"] == pytest.approx(1e-4, abs=1e-7)


def test_courses_on_planes_two_apart_are_not_neighbours(box_plan):
    entries = box_plan.summary["courses"][:2]
    assert tp._adjacent_pairs(_fits(box_plan, [0, 2]), entries, 0.01) == []
    assert len(tp._adjacent_pairs(_fits(box_plan, [0, 1]), entries, 0.01)) == 1


def test_courses_of_one_plane_far_apart_are_not_compared(box_plan):
    # two pieces on neighbouring planes whose boxes (grown by two tow widths) do not meet
    fits = _fits(box_plan, [0, 1])
    far = dataclasses.replace(fits[1][1], dense_points=fits[1][1].dense_points + [1.0, 0, 0])
    entries = box_plan.summary["courses"][:2]
    assert tp._adjacent_pairs([fits[0], (1, far)], entries, 0.01) == []
    near = dataclasses.replace(fits[1][1], dense_points=fits[1][1].dense_points + [0.0, 0, 0.005])
    [pair] = tp._adjacent_pairs([fits[0], (1, near)], entries, 0.01)
    assert pair["courses"] == ["T01", "T02"]


def _fits(plan, planes):
    """Stand-ins for the fitted pieces of `plan`'s first courses, on the given planes."""
    out = []
    for k, plane in enumerate(planes):
        c = plan.courses[k]
        out.append((plane, _Fit(np.asarray(c.positions))))
    return out


@dataclasses.dataclass
class _Fit:
    dense_points: np.ndarray


# --- refusals ------------------------------------------------------------------------


def test_a_mesh_in_too_many_pieces_is_refused_and_one_piece_fewer_is_not(box_stl):
    part = load_part_mesh(box_stl, facing=np.array([0.0, 0.0, 1.0]))
    part.report["pieces"] = tp.MAX_PIECES
    assert len(plan_courses(part).courses) == 41
    part.report["pieces"] = tp.MAX_PIECES + 1
    with pytest.raises(AfpInputError) as e:
        plan_courses(part)
    assert str(e.value) == (
        f"{box_stl}: the mesh is in 51 separate pieces (12 faces): a triangle soup, not a "
        "surface (faces that share no edges); a part to lay tow on is one connected surface, "
        "or a few (at most 50): export it as one body, with shared vertices"
    )


def test_too_many_planes_are_refused_with_the_units_hint(box_stl):
    # 0.4 m across y and the 0.1 mm insets: floor(0.4002 / 0.08e-3) + 1 = 5003 planes
    with pytest.raises(AfpInputError) as e:
        plan_courses(box_stl, ToolpathParams(spacing=0.4 / 5000, knot_spacing=1e-5))
    assert str(e.value) == (
        f"{box_stl}: 5003 planes 0.08 mm apart across 0.4 m is more than 5000; use a larger "
        "--spacing (or, if the part was read in the wrong units, --units mm)"
    )


def test_no_face_towards_the_tool_is_refused_with_the_approach(box_stl):
    # the box's faces are all 90° or 0° from the approach; 30° tilt keeps only the top,
    # and an approach along +y finds only a side face within 60°, none within 30°
    with pytest.raises(AfpInputError) as e:
        plan_courses(box_stl, ToolpathParams(approach=(0.6, 0.0, -0.8), max_tilt_deg=30.0))
    assert str(e.value) == (
        f"{box_stl}: no face looks towards the tool (approach [0.6, 0.0, -0.8]) within 30 deg; "
        "check the part's orientation"
    )


# --- the console lines ---------------------------------------------------------------


def _plan(approach=(0.0, 0.0, -1.0), mesh=None, split=(), warnings=()):
    summary = {
        "parameters": {"approach": list(approach)},
        "skin": {"faces": 7, "faces_total": 20},
        "mesh": mesh or {},
        "split_strips": list(split),
        "warnings": list(warnings),
    }
    return CoursePlan([], summary)


def test_plan_lines_name_the_side_laid():
    assert plan_lines(_plan()) == [
        "layup side: the skin facing +z of the part frame (the tool approaches along −z; "
        "--skin -z lays the other side): 7 of 20 faces"
    ]
    assert plan_lines(_plan((0.0, 0.0, 1.0))) == [
        "layup side: the skin facing -z of the part frame (the tool approaches along +z; "
        "--skin +z lays the other side): 7 of 20 faces"
    ]
    assert plan_lines(_plan((0.0, 1.0, 0.0))) == [
        "layup side: the skin facing [-0.0, -1.0, -0.0] of the part frame: 7 of 20 faces"
    ]


def test_plan_lines_tell_pieces_split_strips_and_warnings():
    split = [
        {"plane_index": k, "courses": [f"T{2 * k:02d}", f"T{2 * k + 1:02d}"]} for k in range(6)
    ]
    lines = plan_lines(_plan(mesh={"pieces": 3}, split=split, warnings=["T01: capped"]))
    assert lines[1:] == [
        "the mesh is in 3 pieces",
        "6 planes cut the skin in more than one course (a hole or a gap), 12 courses in all: "
        "T00+T01; T02+T03; T04+T05; T06+T07; T08+T09 …",
        "warning: T01: capped",
    ]
    lines = plan_lines(_plan(mesh={"pieces": 1}, split=split[:5]))
    assert lines[1:] == [
        "5 planes cut the skin in more than one course (a hole or a gap), 10 courses in all: "
        "T00+T01; T02+T03; T04+T05; T06+T07; T08+T09"
    ]


def test_repair_lines_tell_each_repair_and_only_repairs():
    report = {key: 0 for key in tp._REPAIRS}
    report["units"] = "mm (auto)"
    report["merged_vertices"] = 28
    assert tp.repair_lines(report) == ["units: mm (auto)"]
    report.update({key: k + 2 for k, key in enumerate(tp._REPAIRS)})
    assert tp.repair_lines(report) == [
        "units: mm (auto)",
        "repaired: removed 2 duplicate faces",
        "repaired: removed 3 degenerate faces",
        "repaired: flipped 4 faces to a consistent orientation",
        "repaired: fixed the winding of 5 faces",
        "repaired: turned 6 closed pieces inside out (normals outward)",
        "repaired: turned 7 open pieces to face the tool",
        "repaired: turned 8 open pieces outward",
        "repaired: 9 edges still join faces of opposite orientation",
    ]
    assert tp.repair_lines({}) == []


def test_the_n_max_warning_says_what_the_spacing_needed():
    entry = {
        "name": "T07",
        "n_max_reached": True,
        "max_step_m": 0.0061234,
        "max_normal_turn_deg": 2.345,
    }
    assert tp._warnings([entry, {**entry, "n_max_reached": False}], ToolpathParams(n_max=40)) == [
        "T07: N_max = 40 allows 39 points, fewer than the 5 mm / 5 deg spacing needs: steps "
        "up to 6.12 mm, normal turns up to 2.35 deg"
    ]


def test_split_strips_group_the_courses_of_a_plane():
    entries = [
        {"plane_index": 0, "name": "T01"},
        {"plane_index": 1, "name": "T02"},
        {"plane_index": 1, "name": "T03"},
        {"plane_index": 2, "name": "T04"},
        {"plane_index": 3, "name": "T05"},
        {"plane_index": 3, "name": "T06"},
        {"plane_index": 3, "name": "T07"},
    ]
    assert tp._split_strips(entries) == [
        {"plane_index": 1, "courses": ["T02", "T03"]},
        {"plane_index": 3, "courses": ["T05", "T06", "T07"]},
    ]


def test_dropped_piece_record():
    offsets = np.array([0.0, 0.01, 0.02])
    assert tp._dropped(2, offsets, 0.015, "shorter than min_length") == {
        "plane_index": 2,
        "plane_offset_m": 0.02,
        "length_m": 0.015,
        "reason": "shorter than min_length",
    }


# --- feed order ----------------------------------------------------------------------


def test_an_open_cut_runs_along_the_feed():
    points = np.c_[np.linspace(0.1, -0.1, 5), np.zeros(5), np.zeros(5)]
    normals = np.c_[np.zeros(5), np.arange(5.0), np.ones(5)]
    feed = np.array([1.0, 0.0, 0.0])
    p, n = tp._in_feed_order(points, normals, False, feed)
    assert_allclose(p, points[::-1])
    assert_allclose(n, normals[::-1])
    p, n = tp._in_feed_order(points[::-1], normals[::-1], False, feed)
    assert_allclose(p, points[::-1])


def test_a_closed_cut_opens_furthest_back_and_turns_forward():
    # a loop of 8 points round the y axis, listed from its top, clockwise seen from +y
    angle = np.radians(np.arange(8) * 45.0)
    points = np.c_[np.sin(angle), np.zeros(8), np.cos(angle)]
    normals = points.copy()
    feed = np.array([1.0, 0.0, 0.0])
    for order in (slice(None), slice(None, None, -1)):
        given = points[order]
        p, n = tp._in_feed_order(given, normals[order], True, feed)
        assert len(p) == 9  # closed: the start repeated at the end
        assert_allclose(p[0], [-1.0, 0.0, 0.0], atol=1e-12)  # furthest back
        assert_allclose(p[-1], p[0])
        assert (p[1] - p[0]) @ feed > 0  # the first step advances
        k = int(np.argmin(given @ feed))  # and runs round the way the cut does
        assert_allclose(p[1], given[(k + 1) % 8])
        assert_allclose(n, p)


def test_an_open_cut_is_turned_by_its_ends_only():
    feed = np.array([1.0, 0.0, 0.0])
    # a hook: the end is ahead of the start, the points between are not
    x = np.array([0.0, 0.1, 0.2, -0.05, 0.01])
    points = np.c_[x, np.arange(5.0), np.zeros(5)]
    p, _ = tp._in_feed_order(points, points, False, feed)
    assert_allclose(p, points)
    p, _ = tp._in_feed_order(points[::-1], points[::-1], False, feed)
    assert_allclose(p, points)
    # the end level with the start along the feed: kept as given
    level = np.c_[[0.0, 0.1, 0.0], [0.0, 1.0, 2.0], [0.0, 0.0, 0.0]]
    p, _ = tp._in_feed_order(level, level, False, feed)
    assert_allclose(p, level)


# --- which pieces are compared as neighbours ------------------------------------------


def _line(y, x0=0.0, x1=0.3, n=61):
    x = np.linspace(x0, x1, n)
    return _Fit(np.c_[x, np.full(n, y), np.zeros(n)])


def _entries(n):
    return [{"name": f"T{k + 1:02d}"} for k in range(n)]


def test_neighbours_only_on_neighbouring_planes_and_near_enough():
    w = 0.25  # a tow width in binary, so that the boxes' edges compare exactly
    # neighbouring planes 4.5 w apart: the boxes (grown by 2 w each) do not meet
    assert tp._adjacent_pairs([(0, _line(0.0)), (1, _line(4.5 * w))], _entries(2), w) == []
    # exactly 4 w apart: the grown boxes touch, and the pair is measured
    [pair] = tp._adjacent_pairs([(0, _line(0.0)), (1, _line(4 * w))], _entries(2), w)
    assert pair["min_distance_m"] == pytest.approx(4 * w)
    # 1.2 w apart on the same plane (a split strip's pieces): not neighbours
    assert tp._adjacent_pairs([(0, _line(0.0)), (0, _line(1.2 * w))], _entries(2), w) == []
    # a piece two planes on is not either, whatever its distance
    assert tp._adjacent_pairs([(0, _line(0.0)), (2, _line(1.0 * w))], _entries(2), w) == []
    # three planes: each pair of neighbours, named in order
    pieces = [(0, _line(0.0)), (1, _line(w)), (2, _line(2 * w))]
    pairs = tp._adjacent_pairs(pieces, _entries(3), w)
    assert [p["courses"] for p in pairs] == [["T01", "T02"], ["T02", "T03"]]
    assert all(p["max_gap_m"] == pytest.approx(0.0) for p in pairs)


# --- cuts fitted or dropped ----------------------------------------------------------


def _cut(plane, length, n=None):
    from afp_drake.paths.slicing import CutPolyline

    n = n or max(2, int(length / 0.001) + 1)
    x = np.linspace(0.0, length, n)
    p = np.c_[x, np.zeros(n), np.zeros(n)]
    return CutPolyline(plane, p, np.tile([0.0, 0.0, 1.0], (n, 1)), False)


def test_cuts_too_short_or_unfittable_are_dropped_with_the_reason():
    offsets = np.array([0.0, 0.01, 0.02])
    params = ToolpathParams(min_length=0.02)
    pieces, dropped = tp._fit_cuts([_cut(0, 0.0199), _cut(1, 0.02), _cut(2, 0.05)], offsets, params)
    assert [k for k, _ in pieces] == [1, 2]  # exactly min_length is kept
    assert dropped == [
        {
            "plane_index": 0,
            "plane_offset_m": 0.0,
            "length_m": pytest.approx(0.0199),
            "reason": "shorter than min_length",
        }
    ]
    # long enough, but too few knots for a cubic (2.5 mm: its two ends)
    pieces, dropped = tp._fit_cuts([_cut(2, 0.0025)], offsets, ToolpathParams(min_length=0.001))
    assert pieces == []
    assert dropped == [
        {
            "plane_index": 2,
            "plane_offset_m": 0.02,
            "length_m": pytest.approx(0.0025),
            "reason": "2 knots after thinning to 1 mm (need 4)",
        }
    ]


def test_the_vertices_method_drops_nothing_and_a_report_without_pieces(box_stl):
    from conftest import PLATE_X, PLATE_Y, plate, save

    # a PartMesh whose report does not count its pieces is one piece
    part = load_part_mesh(box_stl, facing=np.array([0.0, 0.0, 1.0]))
    del part.report["pieces"]
    assert len(plan_courses(part).courses) == 41
    import tempfile

    stl = save(plate(PLATE_X, PLATE_Y), tempfile.mkdtemp() + "/plate.stl")
    plan = plan_courses(stl, ToolpathParams(method="vertices"))
    assert plan.summary["dropped"] == [] and plan.summary["method"] == "vertices"
    assert plan.summary["planes"]["end_inset_m"] == 0.0


def test_the_crease_angle_reaches_the_normals(tmp_path):
    stl = save(cylinder_patch(), tmp_path / "cyl.stl")
    smooth = plan_courses(stl)
    faceted = plan_courses(stl, ToolpathParams(crease_deg=0.1))
    assert smooth.summary["parameters"]["crease_deg"] != 0.1
    # faceted normals (every face its own) turn in steps at the facets' edges, and the
    # resampling by normal turn places more points
    a = sum(c.n_points for c in smooth.courses)
    b = sum(c.n_points for c in faceted.courses)
    assert b > a


def test_approach_and_side_printed_to_three_decimals(box_stl):
    with pytest.raises(AfpInputError) as e:
        plan_courses(box_stl, ToolpathParams(approach=(0.61234, 0.0, -0.79063), max_tilt_deg=30.0))
    assert "(approach [0.612, 0.0, -0.791])" in str(e.value)
    lines = plan_lines(_plan((0.12345, 0.99235, 0.0), mesh={"pieces": 2}))
    assert lines == [
        "layup side: the skin facing [-0.123, -0.992, -0.0] of the part frame: 7 of 20 faces",
        "the mesh is in 2 pieces",
    ]
