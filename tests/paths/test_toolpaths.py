"""Tool paths from STL: accuracy on analytic parts, the bundled blade, the paper's vertex
method, the files, and bad input."""

import json

import numpy as np
import pytest
import trimesh
from conftest import (
    CYLINDER_R,
    PLANE_C,
    PLANE_SLOPES,
    PLATE_X,
    PLATE_Y,
    SPHERE_R,
    cylinder_patch,
    plate,
    save,
    sphere_cap,
)
from numpy.testing import assert_allclose

from afp_drake import DATA_DIR
from afp_drake.cli import main
from afp_drake.errors import AfpInputError
from afp_drake.paths.blade import BladeParams, make_blade_mesh, section_at
from afp_drake.paths.toolpath_io import load_paths, load_paths_summary
from afp_drake.paths.toolpaths import ToolpathParams, plan_courses, write_plan

BLADE_STL = DATA_DIR / "blade_section.stl"
TOW = 0.010


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles between rows of unit vectors (degrees), accurate for small angles."""
    return np.degrees(
        np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
    )


def distance_to_polyline(points: np.ndarray, line: np.ndarray, where: bool = False):
    """Distance from each point to the polyline through `line` (brute force); with
    `where`, also the nearest segment and the fraction along it."""
    a, ab = line[:-1], np.diff(line, axis=0)
    t = np.einsum("pij,ij->pi", points[:, None, :] - a[None], ab) / np.einsum("ij,ij->i", ab, ab)
    t = np.clip(t, 0.0, 1.0)
    d = np.linalg.norm(points[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2)
    seg = d.argmin(axis=1)
    rows = np.arange(len(points))
    return (d[rows, seg], (seg, t[rows, seg])) if where else d[rows, seg]


def all_points(plan) -> tuple[np.ndarray, np.ndarray]:
    return (
        np.vstack([c.positions for c in plan.courses]),
        np.vstack([c.normals for c in plan.courses]),
    )


# Each analytic part: how far a point is from the exact surface, the exact outward normal
# there, and the planning parameters (the sphere cap's tool window is 45°, inside the cap,
# so that course ends are not on the mesh boundary).
def _cylinder(p):
    r = np.hypot(p[:, 0], p[:, 2])
    return np.abs(r - CYLINDER_R), np.c_[p[:, 0], 0 * r, p[:, 2]] / r[:, None]


def _plane(p):
    a, b = PLANE_SLOPES
    n = np.array([-a, -b, 1.0]) / np.sqrt(1 + a * a + b * b)
    return np.abs((p - [0, 0, PLANE_C]) @ n), np.tile(n, (len(p), 1))


def _sphere(p):
    r = np.linalg.norm(p, axis=1)
    return np.abs(r - SPHERE_R), p / r[:, None]


ANALYTIC = {
    "cylinder": (_cylinder, ToolpathParams(), 11),
    "plane": (_plane, ToolpathParams(), 9),
    "sphere": (_sphere, ToolpathParams(max_tilt_deg=45.0), 17),
}


@pytest.fixture(scope="module", params=sorted(ANALYTIC))
def analytic(request):
    stl = request.getfixturevalue(f"{request.param}_stl")
    truth, params, n_courses = ANALYTIC[request.param]
    return request.param, plan_courses(stl, params), truth, n_courses


def test_points_lie_on_the_true_surface(analytic):
    _, dut, truth, _ = analytic
    p, _ = all_points(dut)
    distance, _ = truth(p)
    assert distance.max() <= 5e-6


def test_normals_match_the_analytic_normal(analytic):
    _, dut, truth, _ = analytic
    p, n = all_points(dut)
    _, exact = truth(p)
    assert angle_deg(n, exact).max() <= 0.1


def test_courses_are_one_tow_width_apart(analytic):
    _, dut, _, n_courses = analytic
    assert len(dut.courses) == n_courses
    y = np.array([c.positions[:, 1].mean() for c in dut.courses])
    for c, y_c in zip(dut.courses, y, strict=True):
        assert_allclose(c.positions[:, 1], y_c, atol=1e-9)  # each course in its plane
    assert_allclose(np.diff(y), TOW, atol=1e-4)


def test_points_are_spaced_by_step_and_normal_turn(analytic):
    _, dut, _, _ = analytic
    for c in dut.courses:
        assert c.n_points < 100
        assert np.diff(c.arc_length).max() <= 0.005 + 1e-9
        assert angle_deg(c.normals[:-1], c.normals[1:]).max() <= 5.0 + 1e-6


def test_tangents_are_unit_feed_directions_in_the_tangent_plane(analytic):
    _, dut, _, _ = analytic
    for c in dut.courses:
        assert_allclose(np.linalg.norm(c.tangents, axis=1), 1.0, atol=1e-12)
        assert_allclose(np.einsum("ij,ij->i", c.tangents, c.normals), 0.0, atol=1e-12)
        assert (c.tangents[:, 0] > 0).all()  # courses run along +x (approach × direction)
        chord = np.diff(c.positions, axis=0)
        assert_allclose(np.diff(c.arc_length), np.linalg.norm(chord, axis=1), rtol=1e-3)


def test_cylinder_courses_match_the_circle(cylinder_stl):
    # Planes perpendicular to the axis cut circles of radius R: curvature 1/R, and they
    # are geodesics (no in-surface steering).
    dut = plan_courses(cylinder_stl)
    for c, e in zip(dut.courses, dut.summary["courses"], strict=True):
        assert_allclose(e["max_curvature_1_per_m"], 1 / CYLINDER_R, rtol=0.03)
        assert e["min_steering_radius_m"] is None or e["min_steering_radius_m"] > 100.0
        # The 60° tool window: the arc from -60° to +60°.
        assert_allclose(c.length, CYLINDER_R * np.radians(120.0), rtol=2e-3)


def test_sphere_steering_radius_matches_the_small_circle(sphere_stl):
    # The plane y = c cuts a small circle of radius r = sqrt(R² - c²): curvature 1/r,
    # geodesic curvature |c| / (r R), i.e. steering radius r R / |c|.
    dut = plan_courses(sphere_stl, ToolpathParams(max_tilt_deg=45.0))
    checked = 0
    for c, e in zip(dut.courses, dut.summary["courses"], strict=True):
        y = c.positions[0, 1]
        r = np.sqrt(SPHERE_R**2 - y**2)
        assert_allclose(e["max_curvature_1_per_m"], 1 / r, rtol=0.03)
        if abs(y) > 0.005:
            assert_allclose(e["min_steering_radius_m"], r * SPHERE_R / abs(y), rtol=0.03)
            checked += 1
    assert checked == 16


def test_a_cut_that_closes_on_itself_is_a_closed_course(tmp_path):
    # Planes tilted 30° from horizontal cut a dome near its top in small circles that lie
    # wholly inside the 60° tool window: closed loops, where the tangent turns all the way
    # round while the normal hardly turns.
    stl = save(sphere_cap(cap_deg=70.0, h=1.2e-3), tmp_path / "dome.stl")
    dut = plan_courses(stl, ToolpathParams(direction=(0.0, 0.5, np.sqrt(3) / 2)))
    loops = [c for c in dut.courses if np.array_equal(c.positions[0], c.positions[-1])]
    assert len(loops) == 2
    for c in loops:
        assert _sphere(c.positions)[0].max() <= 5e-6
        # Spaced by the fitted spline's tangent; the course's own tangent (a spline
        # through the sampled points) turns by a few tenths of a degree more or less.
        assert angle_deg(c.tangents[:-1], c.tangents[1:]).max() <= 5.5


def test_gap_report_on_a_tilted_plane_matches_geometry(plane_stl):
    # Planes y = const 10 mm apart cut z = a x + b y + c in parallel lines
    # 10 mm · sqrt(1 + b² / (1 + a²)) apart in the surface: a gap, no overlap.
    a, b = PLANE_SLOPES
    expected = TOW * np.sqrt(1 + b * b / (1 + a * a))
    dut = plan_courses(plane_stl)
    assert len(dut.summary["adjacent"]) == len(dut.courses) - 1
    for pair in dut.summary["adjacent"]:
        assert_allclose([pair["min_distance_m"], pair["max_distance_m"]], expected, atol=1e-6)
        assert_allclose(pair["max_gap_m"], expected - TOW, atol=1e-6)
        assert pair["max_overlap_m"] == 0.0


# --- the bundled blade ---------------------------------------------------------------


@pytest.fixture(scope="module")
def blade_plan():
    return plan_courses(BLADE_STL)


def test_bundled_blade_gives_41_courses_on_the_mesh(blade_plan):
    assert [c.name for c in blade_plan.courses] == [f"T{i:02d}" for i in range(1, 42)]
    mesh = trimesh.load_mesh(BLADE_STL)
    p, _ = all_points(blade_plan)
    _, distance, _ = trimesh.proximity.closest_point(mesh, p)
    assert distance.max() <= 5e-6
    # The reported bound holds (it is a bound: the distance to the cut polyline).
    reported = max(e["max_mesh_deviation_m"] for e in blade_plan.summary["courses"])
    assert distance.max() <= reported + 1e-9
    for c in blade_plan.courses:
        assert c.n_points < 100
        assert np.diff(c.arc_length).max() <= 0.005 + 1e-9
        assert angle_deg(c.normals[:-1], c.normals[1:]).max() <= 5.0 + 1e-9


def exact_upper_skin(y: float, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Dense points and unit outward normals of the exact loft's suction skin (LE → TE)
    at part-frame span position y, from the analytic sections (not the mesh)."""
    params = BladeParams()
    rows = section_at(params, np.linspace(0, 1, params.n_sections), params.points_per_section)
    rows = rows.reshape(-1, 3)
    centre = 0.5 * (rows.min(axis=0) + rows.max(axis=0))  # the part frame's origin
    eta, d_eta = (y + centre[1]) / params.span, 1e-5
    skin = [
        section_at(params, e, n)[: n // 2 + 1] - centre for e in (eta, eta + d_eta, eta - d_eta)
    ]
    along = np.gradient(skin[0], axis=0, edge_order=2)
    spanwise = (skin[1] - skin[2]) / (2 * d_eta)
    normal = np.cross(along, spanwise)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    normal[-1] = normal[-2]  # the one-sided difference at the closed TE point is poor
    return skin[0], normal


def test_blade_courses_follow_the_exact_loft(blade_plan):
    for c in blade_plan.courses:
        points, normals = exact_upper_skin(c.positions[0, 1])
        distance, where = distance_to_polyline(points=c.positions, line=points, where=True)
        assert distance.max() <= 5e-6, c.name
        i, t = where
        exact_n = (1 - t)[:, None] * normals[i] + t[:, None] * normals[i + 1]
        exact_n /= np.linalg.norm(exact_n, axis=1, keepdims=True)
        assert angle_deg(c.normals, exact_n).max() <= 0.1, c.name


def test_blade_normals_point_towards_the_tool(blade_plan):
    _, n = all_points(blade_plan)
    assert (n[:, 2] > 0.45).all()  # within the 60° tool window (+ the last facet)


def test_blade_courses_run_from_leading_to_trailing_edge(blade_plan):
    for c in blade_plan.courses:
        assert c.positions[0, 0] < -0.1 and c.positions[-1, 0] > 0.1


def test_n_max_caps_the_points_and_says_so():
    dut = plan_courses(BLADE_STL, ToolpathParams(n_max=40))
    assert all(c.n_points == 39 for c in dut.courses)
    assert len(dut.summary["warnings"]) == 41
    assert all(e["n_max_reached"] for e in dut.summary["courses"])


# --- the paper's vertex method -------------------------------------------------------


def test_vertices_reproduces_slice_on_a_structured_plate(plate_stl):
    by_slice = plan_courses(plate_stl)
    by_vertices = plan_courses(plate_stl, ToolpathParams(method="vertices"))
    assert len(by_vertices.courses) == len(by_slice.courses) == 21
    for v, s in zip(by_vertices.courses, by_slice.courses, strict=True):
        # The slice course's points are <= 5 mm apart on a 5 1/m curve: the polyline
        # through them is within 16 µm of its spline.
        assert distance_to_polyline(v.positions, s.positions).max() <= 1e-4, v.name
        assert distance_to_polyline(s.positions, v.positions).max() <= 1e-4, v.name
        assert angle_deg(v.normals[[0, -1]], s.normals[[0, -1]]).max() < 0.1
        assert_allclose(v.length, s.length, atol=1e-4)


def test_vertices_refuses_a_closed_mesh():
    with pytest.raises(AfpInputError, match="closed"):
        plan_courses(BLADE_STL, ToolpathParams(method="vertices"))


@pytest.mark.parametrize(
    "name, mesh, message",
    [
        ("rows40mm", lambda: plate(PLATE_X, np.arange(6) * 0.04), "no vertex row"),
        ("three_per_row", lambda: plate(np.array([-0.1, 0.0, 0.1]), PLATE_Y), "3 distinct"),
        (
            "nose",  # a skin that wraps over its edge, like a blade's nose
            lambda: cylinder_patch(100.0, 400, PLATE_Y[1:-1]),
            "not single-valued",
        ),
    ],
)
def test_vertices_says_which_assumption_fails(tmp_path, name, mesh, message):
    stl = save(mesh(), tmp_path / f"{name}.stl")
    with pytest.raises(AfpInputError, match=message) as err:
        plan_courses(stl, ToolpathParams(method="vertices", max_tilt_deg=89.0))
    assert str(stl) in str(err.value)


# --- files ---------------------------------------------------------------------------


def test_files_round_trip(blade_plan, tmp_path):
    write_plan(blade_plan, tmp_path)
    loaded = load_paths(tmp_path)
    assert [c.name for c in loaded] == [c.name for c in blade_plan.courses]
    for a, b in zip(loaded, blade_plan.courses, strict=True):
        assert_allclose(a.positions, b.positions, atol=1e-9)
        assert_allclose(a.normals, b.normals, atol=2e-9)
        assert_allclose(a.tangents, b.tangents, atol=1e-6)
        assert_allclose(a.arc_length, b.arc_length, atol=1e-8)


def test_course_files_are_as_spec(blade_plan, tmp_path):
    write_plan(blade_plan, tmp_path)
    text = (tmp_path / "T01.txt").read_text().splitlines()
    header = [line for line in text if line.startswith("#")]
    body = [line for line in text if not line.startswith("#")]
    assert header and text[: len(header)] == header  # header first
    rows = np.array([line.split() for line in body], dtype=float)
    assert rows.shape == (blade_plan.courses[0].n_points, 6)
    assert_allclose(np.linalg.norm(rows[:, 3:], axis=1), 1.0, atol=1e-8)
    summary = json.loads((tmp_path / "paths.json").read_text())
    for entry in summary["courses"]:
        for key in ("name", "length_m", "n_points", "max_curvature_1_per_m"):
            assert key in entry
        for key in ("min_steering_radius_m", "max_mesh_deviation_m"):
            assert key in entry
    assert {"mesh", "planes", "adjacent", "dropped", "split_strips"} <= summary.keys()


def test_rewriting_a_directory_leaves_only_the_new_courses(blade_plan, tmp_path):
    (tmp_path / "T99.txt").write_text("# stale\n")
    write_plan(blade_plan, tmp_path)
    assert not (tmp_path / "T99.txt").exists()
    assert len(list(tmp_path.glob("T*.txt"))) == 41


def test_cli_writes_the_courses(tmp_path, capsys):
    assert main(["paths", str(BLADE_STL), "--out", str(tmp_path), "--n-max", "90"]) == 0
    assert "41 courses" in capsys.readouterr().out
    assert load_paths_summary(tmp_path)["parameters"]["n_max"] == 90


@pytest.mark.parametrize("command", ["paths", "blade"])
def test_cli_help(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"])
    assert exit_.value.code == 0
    assert "--out" in capsys.readouterr().out


# --- bad input -----------------------------------------------------------------------


def _run_cli_error(tmp_path, capsys, stl, *extra) -> str:
    code = main(["paths", str(stl), "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1
    assert str(stl) in err[0]
    return err[0]


def test_empty_file(tmp_path, capsys):
    stl = tmp_path / "empty.stl"
    stl.write_bytes(b"")
    assert "empty" in _run_cli_error(tmp_path, capsys, stl)


def test_truncated_binary_stl(tmp_path, capsys):
    stl = tmp_path / "cut.stl"
    stl.write_bytes(BLADE_STL.read_bytes()[:100_000])
    assert "truncated" in _run_cli_error(tmp_path, capsys, stl)


def test_garbage_file(tmp_path, capsys):
    stl = tmp_path / "noise.stl"
    stl.write_bytes(np.random.default_rng(0).bytes(999))
    assert "STL" in _run_cli_error(tmp_path, capsys, stl)


def test_missing_file(tmp_path, capsys):
    assert "not found" in _run_cli_error(tmp_path, capsys, tmp_path / "nope.stl")


def test_nan_vertices(tmp_path, capsys):
    mesh = cylinder_patch(n_theta=50)
    v = mesh.vertices.copy()
    v[7] = np.nan
    stl = save(trimesh.Trimesh(v, mesh.faces, process=False), tmp_path / "nan.stl")
    assert "non-finite" in _run_cli_error(tmp_path, capsys, stl)


def test_metres_given_for_a_millimetre_mesh(tmp_path, capsys):
    mesh = make_blade_mesh()
    stl = save(trimesh.Trimesh(mesh.vertices * 1000, mesh.faces), tmp_path / "mm.stl")
    assert "millimetres" in _run_cli_error(tmp_path, capsys, stl, "--units", "m")


def same_courses(a, b, atol=1e-7, normal_deg=1e-4):
    assert [c.name for c in a.courses] == [c.name for c in b.courses]
    for ca, cb in zip(a.courses, b.courses, strict=True):
        assert ca.n_points == cb.n_points
        assert_allclose(ca.positions, cb.positions, atol=atol)
        assert angle_deg(ca.normals, cb.normals).max() <= normal_deg


def test_ascii_stl_gives_the_same_courses(plane_stl, tmp_path):
    mesh = trimesh.load_mesh(plane_stl)
    ascii_stl = tmp_path / "plane_ascii.stl"
    ascii_stl.write_text(trimesh.exchange.stl.export_stl_ascii(mesh))
    same_courses(plan_courses(ascii_stl), plan_courses(plane_stl), atol=1e-6)


def test_millimetre_mesh_is_detected_and_scaled(blade_plan, tmp_path):
    mesh = make_blade_mesh()
    stl = save(trimesh.Trimesh(mesh.vertices * 1000, mesh.faces), tmp_path / "mm.stl")
    dut = plan_courses(stl)
    assert dut.summary["mesh"]["units"].startswith("mm (auto")
    # float32 millimetres round differently from float32 metres: ~1e-8 m on the faces
    # a few µm wide at the trailing edge tilts their normals by a few hundredths of a
    # degree, which moves the normal-turn-spaced points along the course by ~1 µm.
    same_courses(dut, blade_plan, atol=1e-5, normal_deg=0.05)
    same_courses(plan_courses(stl, units="mm"), blade_plan, atol=1e-5, normal_deg=0.05)


def test_inverted_closed_mesh_is_turned_outward(blade_plan, tmp_path):
    mesh = make_blade_mesh()
    stl = save(trimesh.Trimesh(mesh.vertices, mesh.faces[:, ::-1]), tmp_path / "inv.stl")
    dut = plan_courses(stl)
    assert dut.summary["mesh"]["inverted_closed_pieces"] == 1
    same_courses(dut, blade_plan)


def test_randomly_flipped_faces_are_rewound(blade_plan, tmp_path):
    mesh = make_blade_mesh()
    faces = mesh.faces.copy()
    flip = np.random.default_rng(3).random(len(faces)) < 0.1
    faces[flip] = faces[flip, ::-1]
    stl = save(trimesh.Trimesh(mesh.vertices, faces), tmp_path / "flip.stl")
    dut = plan_courses(stl)
    assert dut.summary["mesh"]["flipped_faces"] == flip.sum()
    same_courses(dut, blade_plan)


def test_inverted_open_skin_is_turned_to_face_the_tool(cylinder_stl, tmp_path):
    mesh = trimesh.load_mesh(cylinder_stl)
    stl = save(trimesh.Trimesh(mesh.vertices, mesh.faces[:, ::-1]), tmp_path / "inv_open.stl")
    dut = plan_courses(stl)
    assert dut.summary["mesh"]["open_pieces_turned_to_face_tool"] == 1
    same_courses(dut, plan_courses(cylinder_stl))


def test_duplicated_faces_are_merged(blade_plan, tmp_path):
    mesh = make_blade_mesh()
    faces = np.r_[mesh.faces, mesh.faces[:1000]]
    stl = save(trimesh.Trimesh(mesh.vertices, faces, process=False), tmp_path / "dup.stl")
    dut = plan_courses(stl)
    assert dut.summary["mesh"]["removed_duplicate_faces"] == 1000
    same_courses(dut, blade_plan)


def test_a_hole_splits_strips_into_separate_courses(tmp_path):
    mesh = cylinder_patch()
    c = mesh.triangles_center
    theta = np.degrees(np.arctan2(c[:, 0], c[:, 2]))
    hole = (np.abs(theta) < 15.0) & (c[:, 1] > 0.025) & (c[:, 1] < 0.06)
    holed = trimesh.Trimesh(mesh.vertices, mesh.faces[~hole], process=False)
    dut = plan_courses(save(holed, tmp_path / "hole.stl"))
    # Planes at y = 0.03185, 0.04185, 0.05185 m cross the hole: 11 strips, 14 courses.
    assert len(dut.courses) == 14
    split = dut.summary["split_strips"]
    assert [s["plane_index"] for s in split] == [3, 4, 5]
    assert all(len(s["courses"]) == 2 for s in split)
    p, _ = all_points(dut)
    assert _cylinder(p)[0].max() <= 5e-6
    inside = np.abs(np.degrees(np.arctan2(p[:, 0], p[:, 2]))) < 14.0
    assert not (inside & (p[:, 1] > 0.025) & (p[:, 1] < 0.06)).any()  # no course crosses


@pytest.mark.parametrize("inverted", [False, True])
def test_a_holed_closed_part_keeps_its_outside(blade_plan, tmp_path, inverted):
    # A hole makes the blade an open mesh, but its normals nearly cancel, so it must be
    # oriented by volume, not by its mean normal (which is only the hole's).
    mesh = make_blade_mesh()
    c = mesh.triangles_center
    hole = (np.abs(c[:, 0]) < 0.03) & (np.abs(c[:, 1] - 0.05) < 0.025) & (c[:, 2] > 0)
    faces = mesh.faces[~hole][:, ::-1] if inverted else mesh.faces[~hole]
    dut = plan_courses(save(trimesh.Trimesh(mesh.vertices, faces), tmp_path / "holed.stl"))
    assert dut.summary["mesh"]["open_pieces_turned_outward"] == int(inverted)
    assert [len(s["courses"]) for s in dut.summary["split_strips"]] == [2] * 5
    assert len(dut.courses) == 46
    _, n = all_points(dut)
    assert (n[:, 2] > 0.45).all()  # still the suction skin, normals out of the part
    first, last = dut.courses[0], blade_plan.courses[0]
    assert_allclose(first.positions, last.positions, atol=1e-12)


def test_a_coarse_box_gives_straight_courses_on_its_top(tmp_path):
    # Twelve triangles: each strip is one or two cut segments, split for the spline.
    box = trimesh.creation.box((0.3, 0.4, 0.05))
    dut = plan_courses(save(box, tmp_path / "box.stl"))
    assert len(dut.courses) == 41
    p, n = all_points(dut)
    assert_allclose(p[:, 2], 0.025, atol=1e-9)
    assert_allclose(n, np.tile([0.0, 0.0, 1.0], (len(n), 1)), atol=1e-9)
    assert all(abs(c.length - 0.3) < 1e-6 for c in dut.courses)


def test_short_pieces_are_dropped_and_reported(sphere_stl):
    dut = plan_courses(sphere_stl, ToolpathParams(max_tilt_deg=45.0, min_length=0.07))
    assert len(dut.courses) == 15
    assert [d["plane_index"] for d in dut.summary["dropped"]] == [0, 16]
    assert all(d["length_m"] < 0.07 for d in dut.summary["dropped"])


def test_a_part_facing_away_from_the_tool_is_refused(cylinder_stl):
    # The patch's normals are all 20° or more from -x; an open skin is turned to face the
    # tool, so the tool must come from a side the skin cannot face at all.
    with pytest.raises(AfpInputError, match="no face looks towards the tool"):
        plan_courses(cylinder_stl, ToolpathParams(approach=(1.0, 0.0, 0.0), max_tilt_deg=10.0))
