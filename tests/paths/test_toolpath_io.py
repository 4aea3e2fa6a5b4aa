"""Courses as data and files: the frame and arc length `Course.from_points` derives (a
circle's, in closed form), the names, the text and JSON formats exactly, the round trip,
and every refusal of a bad file."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.interpolate import CubicSpline

from afp_drake.errors import AfpInputError
from afp_drake.paths import toolpath_io as io
from afp_drake.paths.toolpath_io import Course


def circle(n=41, degrees=90.0, radius=0.1):
    t = np.radians(np.linspace(0.0, degrees, n))
    p = np.c_[radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)]
    return t, p, np.tile([0.0, 0.0, 2.0], (n, 1))  # normals not unit: made unit


def test_a_circular_course_has_its_arc_length_and_tangents():
    t, p, n = circle()
    c = Course.from_points("T07", p, n)
    assert c.name == "T07" and c.n_points == 41
    assert_allclose(c.normals, np.tile([0, 0, 1.0], (41, 1)))
    assert_allclose(c.arc_length, 0.1 * t, rtol=2e-6, atol=1e-12)
    assert c.length == pytest.approx(0.1 * np.pi / 2, rel=2e-6)
    assert isinstance(c.length, float)
    assert_allclose(c.tangents, np.c_[-np.sin(t), np.cos(t), 0 * t], atol=2e-5)
    assert_allclose(np.linalg.norm(c.tangents, axis=1), 1.0, atol=1e-15)


def test_the_tangent_is_projected_into_the_normals_plane():
    # a straight course whose normals lean 10° along the feed: t ⟂ n, unit
    x = np.linspace(0.0, 0.1, 11)
    p = np.c_[x, 0 * x, 0 * x]
    lean = np.radians(10.0)
    n = np.tile([np.sin(lean), 0.0, np.cos(lean)], (11, 1))
    c = Course.from_points("T01", p, n)
    assert_allclose(np.einsum("ij,ij->i", c.tangents, c.normals), 0.0, atol=1e-15)
    assert_allclose(c.tangents, np.tile([np.cos(lean), 0.0, -np.sin(lean)], (11, 1)), atol=1e-12)
    assert_allclose(c.arc_length, x, atol=1e-15)


def test_short_courses_use_a_natural_spline_and_loops_a_periodic_one():
    # three points on a line: natural ends, straight
    c = Course.from_points("T01", [[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0]], [[0, 0, 1]] * 3)
    assert_allclose(c.tangents, [[1, 0, 0]] * 3, atol=1e-15)
    assert c.length == pytest.approx(0.02, abs=1e-15)
    # a full circle whose last point repeats the first to within text rounding: closed,
    # with the same tangent at both ends
    t, p, n = circle(73, 360.0)
    p[-1] = p[0] + 4e-10
    c = Course.from_points("T01", p, n)
    assert_allclose(c.positions[-1], c.positions[0], atol=0)
    assert_allclose(c.tangents[-1], c.tangents[0], atol=1e-12)
    assert c.length == pytest.approx(0.2 * np.pi, rel=1e-6)
    assert_allclose(p[-1] - p[0], 4e-10)  # the input is not changed
    # ends 2e-9 apart: not a loop
    p[-1] = p[0] + 2e-9
    assert not np.array_equal(Course.from_points("T01", p, n).positions[-1], p[0])


def test_a_course_needs_two_distinct_points_in_a_row():
    with pytest.raises(AfpInputError) as e:
        Course.from_points("T03", [[0, 0, 0]], [[0, 0, 1]])
    assert str(e.value) == "course T03: needs at least 2 points, got 1"
    with pytest.raises(AfpInputError) as e:
        Course.from_points("T04", [[0, 0, 0], [0, 0, 0], [1, 0, 0]], [[0, 0, 1]] * 3)
    assert str(e.value) == "course T04: repeated consecutive points"
    Course.from_points("T05", [[0, 0, 0], [1e-9, 0, 0]], [[0, 0, 1]] * 2)  # close, distinct


def test_spline_arc_length_is_exact_on_a_cubic():
    # x(u) = u, y(u) = u²: arc length ∫ √(1 + 4u²) du in closed form
    u = np.array([0.0, 0.3, 0.5, 1.0])
    spline = CubicSpline(u, np.c_[u, u * u], axis=0)
    exact = 0.5 * u * np.sqrt(1 + 4 * u * u) + 0.25 * np.arcsinh(2 * u)
    assert_allclose(io.spline_arc_length(spline, u), exact, rtol=1e-6, atol=0)
    # from the first parameter, not from zero
    assert_allclose(io.spline_arc_length(spline, u[1:]), exact[1:] - exact[1], rtol=1e-6)


@pytest.mark.parametrize(
    "index, count, name",
    [
        (0, 41, "T01"),
        (40, 41, "T41"),
        (8, 9, "T09"),
        (0, 100, "T001"),
        (99, 100, "T100"),
        (4, 1000, "T0005"),
    ],
)
def test_course_names(index, count, name):
    assert io.course_name(index, count) == name


# --- files ---------------------------------------------------------------------------


def _plan():
    _, p, n = circle(5, 40.0)
    courses = [Course.from_points("T01", p, n), Course.from_points("T02", p + [0, 0, 0.01], n)]
    entries = [
        {
            "name": c.name,
            "file": f"{c.name}.txt",
            "n_points": c.n_points,
            "plane_offset_m": 0.0125 * k,
        }
        for k, c in enumerate(courses)
    ]
    return courses, {"part": "part.stl", "method": "slice", "courses": entries, "values": [1.5, 2]}


def test_course_file_text_exactly(tmp_path):
    courses, summary = _plan()
    io.write_paths(tmp_path, courses, summary)
    lines = (tmp_path / "T02.txt").read_text().splitlines()
    assert lines[:4] == [
        "# afp_drake course T02 from part.stl (slice)",
        f"# points 5, length {courses[1].length:.6f} m",
        "# plane offset 0.012500 m along the slicing direction",
        "# columns: x y z nx ny nz (m, part frame; n = unit normal towards the tool)",
    ]
    assert lines[4] == "0.100000000 0.000000000 0.010000000 0.000000000 0.000000000 1.000000000"
    assert len(lines) == 4 + 5
    assert (tmp_path / "T02.txt").read_text().endswith("\n")


def test_a_summary_without_part_method_or_plane(tmp_path):
    courses, summary = _plan()
    for e in summary["courses"]:
        del e["plane_offset_m"]
    del summary["part"], summary["method"]
    io.write_paths(tmp_path, courses, summary)
    lines = (tmp_path / "T01.txt").read_text().splitlines()
    assert lines[0] == "# afp_drake course T01 from ? (?)"
    assert lines[2].startswith("# columns")


def test_paths_json_format_exactly(tmp_path):
    courses, summary = _plan()
    path = io.write_paths(tmp_path, courses, summary)
    assert path == tmp_path / "paths.json"
    text = path.read_text()
    assert text.endswith("}\n")
    loaded = json.loads(text)
    assert loaded == {"format": "afp_drake.paths/1", **summary}
    assert list(loaded)[0] == "format"
    # lists of numbers on one line; dicts and lists of dicts indented by structure
    assert text.endswith('  "values": [1.5, 2]\n}\n')
    assert '  "courses": [\n    {\n      "name": "T01",\n' in text
    assert io.load_paths_summary(tmp_path) == loaded


def test_json_text_layout():
    assert io._json_text({}) == "{}"
    assert io._json_text([]) == "[]"
    assert io._json_text({"a": [1, 2], "b": {"c": None}}) == (
        '{\n  "a": [1, 2],\n  "b": {\n    "c": null\n  }\n}'
    )
    assert io._json_text([[1], {"x": 1}]) == '[\n  [1],\n  {\n    "x": 1\n  }\n]'
    with pytest.raises(ValueError):
        io._json_text({"a": float("nan")})  # paths.json is strict JSON


def test_round_trip_and_stale_files_removed(tmp_path):
    courses, summary = _plan()
    (tmp_path / "T09.txt").write_text("old")
    (tmp_path / "notes.txt").write_text("mine")
    io.write_paths(tmp_path, courses, summary)
    assert not (tmp_path / "T09.txt").exists()
    assert (tmp_path / "notes.txt").read_text() == "mine"  # not a course file: kept
    back = io.load_paths(tmp_path)
    assert [c.name for c in back] == ["T01", "T02"]
    for a, b in zip(courses, back, strict=True):
        assert_allclose(b.positions, a.positions, atol=1e-9)
        assert_allclose(b.normals, a.normals, atol=1e-9)
        assert_allclose(b.tangents, a.tangents, atol=1e-6)
        assert_allclose(b.arc_length, a.arc_length, atol=1e-8)


def test_an_output_path_that_is_a_file_is_refused(tmp_path):
    courses, summary = _plan()
    target = tmp_path / "out"
    target.write_text("x")
    with pytest.raises(AfpInputError) as e:
        io.write_paths(target, courses, summary)
    assert str(e.value) == f"{target}: exists and is not a directory"


# --- refusals of bad files -----------------------------------------------------------


def _file(tmp_path, text, name="T01.txt"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_read_course_refusals(tmp_path):
    missing = tmp_path / "T05.txt"
    cases = [
        (missing, f"{missing}: course file not found"),
        (_file(tmp_path, "0 0 0 0 0 1\n0.01 0 0 0 0 1\n", "a.txt"), None),
        (
            _file(tmp_path, "0 0 0 0 0\n1 0 0 0 0\n", "b.txt"),
            "expected 6 columns (x y z nx ny nz), got 5",
        ),
        (_file(tmp_path, "0 0 0 0 0 1\n1 0 nan 0 0 1\n", "c.txt"), "holds non-finite numbers"),
        (
            _file(tmp_path, "0 0 0 0 0 1\n1 0 0 0 0 1.00001\n", "d.txt"),
            "normals (columns 4-6) are not unit vectors",
        ),
    ]
    for path, message in cases:
        if message is None:
            assert io.read_course(path).name == "a"
            continue
        with pytest.raises(AfpInputError) as e:
            io.read_course(path)
        assert str(e.value).endswith(message) and str(path) in str(e.value)
    # within 1e-6 of unit is accepted
    ok = _file(tmp_path, "0 0 0 0 0 1\n1 0 0 0 0 1.0000009\n", "e.txt")
    assert io.read_course(ok, "T09").name == "T09"
    bad = _file(tmp_path, "0 0 0 x 0 1\n", "f.txt")
    with pytest.raises(AfpInputError, match=r"f\.txt: not a course file of numbers \("):
        io.read_course(bad)


def test_load_paths_refusals(tmp_path):
    with pytest.raises(AfpInputError) as e:
        io.load_paths(tmp_path)
    assert str(e.value) == (
        f"{tmp_path / 'paths.json'}: not found (expected a directory from 'afp-drake paths')"
    )
    (tmp_path / "paths.json").write_text("{")
    with pytest.raises(AfpInputError, match=r"paths\.json: not valid JSON \("):
        io.load_paths(tmp_path)
    courses, summary = _plan()
    io.write_paths(tmp_path, courses, summary)
    data = json.loads((tmp_path / "paths.json").read_text())
    data["courses"][1]["n_points"] = 6
    (tmp_path / "paths.json").write_text(json.dumps(data))
    with pytest.raises(AfpInputError) as e:
        io.load_paths(tmp_path)
    assert str(e.value) == f"{tmp_path / 'T02.txt'}: 5 points, paths.json says 6"
    data["courses"] = []
    (tmp_path / "paths.json").write_text(json.dumps(data))
    assert io.load_paths(tmp_path) == []
