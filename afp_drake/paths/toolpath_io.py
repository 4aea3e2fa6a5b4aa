"""Courses (tool paths) as data, and their files (docs/outputs.md).

A course directory holds `T01.txt … Tnn.txt` and `paths.json`:

* `Tnn.txt`: a `#` comment header, then one point a line, `x y z nx ny nz`, metres, in the
  part frame; n is the unit surface normal pointing out of the part (towards the tool).
  Points are in feed order.
* `paths.json`: per course its name, file, length_m, n_points, max_curvature_1_per_m and
  the quality figures; the planes, the parameters and the mesh repair report.

The text files carry exactly the six columns docs/outputs.md names. Tangent and arc length are not
stored: `Course.from_points` derives them from the points, and both the planner and the
loader call it, so a course read back equals the one written (to the 1e-9 m of the text).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from afp_drake.errors import AfpInputError

PATHS_JSON = "paths.json"
FORMAT = "afp_drake.paths/1"
_COURSE_FILE = re.compile(r"^T\d+\.txt$")

# Gauss-Legendre nodes on [0, 1] for arc length along spline pieces.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)
_GL_X, _GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W


@dataclass(frozen=True)
class Course:
    """One AFP course: points in feed order with the surface frame at each.

    Attributes:
        name: "T01", … (the file stem).
        positions: (N, 3) roller contact points, metres.
        normals: (N, 3) unit surface normals, out of the part (towards the tool).
        tangents: (N, 3) unit feed directions, perpendicular to the normals.
        arc_length: (N,) distance along the course from its first point, metres.
    """

    name: str
    positions: np.ndarray
    normals: np.ndarray
    tangents: np.ndarray
    arc_length: np.ndarray

    @property
    def length(self) -> float:
        """Course length in metres."""
        return float(self.arc_length[-1])

    @property
    def n_points(self) -> int:
        return len(self.positions)

    @classmethod
    def from_points(cls, name: str, positions: np.ndarray, normals: np.ndarray) -> Course:
        """Builds a course from points and normals; tangents and arc length come from a
        cubic spline through the points, parametrised by chord length.

        The tangent is the spline's direction projected onto the tangent plane of the
        normal (on the blade it is within 0.3° of that plane, worst at the nose ends of
        the courses), so (t, n × t, n) is an orthonormal frame for the tool.
        """
        p = np.asarray(positions, dtype=float)
        n = np.asarray(normals, dtype=float)
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
        if len(p) < 2:
            raise AfpInputError(f"course {name}: needs at least 2 points, got {len(p)}")
        u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
        if np.any(np.diff(u) <= 0.0):
            raise AfpInputError(f"course {name}: repeated consecutive points")
        if len(p) < 4:
            bc = "natural"
        elif np.allclose(p[0], p[-1], rtol=0.0, atol=1e-9):  # a loop (text rounding)
            p = p.copy()
            p[-1] = p[0]
            bc = "periodic"
        else:
            bc = "not-a-knot"
        spline = CubicSpline(u, p, axis=0, bc_type=bc)
        d = spline(u, 1)
        t = d - np.einsum("ij,ij->i", d, n)[:, None] * n
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        return cls(name, p, n, t, spline_arc_length(spline, u))


def spline_arc_length(spline: CubicSpline, u: np.ndarray) -> np.ndarray:
    """Arc length of a vector-valued spline at the sorted parameters `u` (from u[0]),
    by 5-point Gauss-Legendre quadrature on each interval (exact to ~1e-12 m here)."""
    a, b = u[:-1], u[1:]
    nodes = a[:, None] + (b - a)[:, None] * _GL_X[None, :]
    speed = np.linalg.norm(spline(nodes.ravel(), 1), axis=1).reshape(nodes.shape)
    pieces = (b - a) * (speed @ _GL_W)
    return np.r_[0.0, np.cumsum(pieces)]


def course_name(index: int, count: int) -> str:
    """T01 … Tnn (two digits, more if there are 100 courses or more); index from 0."""
    return f"T{index + 1:0{max(2, len(str(count)))}d}"


def write_course(path: Path, course: Course, header: list[str]) -> None:
    """Writes one course file: `#` header lines, then `x y z nx ny nz` per point."""
    lines = [f"# {h}" for h in header]
    lines.append("# columns: x y z nx ny nz (m, part frame; n = unit normal towards the tool)")
    body = np.hstack([course.positions, course.normals])
    text = "\n".join(lines) + "\n"
    text += "\n".join(" ".join(f"{v:.9f}" for v in row) for row in body) + "\n"
    path.write_text(text)


def write_paths(out_dir: str | Path, courses: list[Course], summary: dict) -> Path:
    """Writes `Tnn.txt` for every course and `paths.json` (`summary` plus a `courses`
    list whose entries must already hold each course's quality figures, in order).

    Course files left from an earlier run in the same directory are removed, so the
    directory always describes one run.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise AfpInputError(f"{out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    names = {c.name for c in courses}
    for old in out.iterdir():
        if _COURSE_FILE.match(old.name) and old.stem not in names:
            old.unlink()
    for course, entry in zip(courses, summary["courses"], strict=True):
        header = [
            f"afp_drake course {course.name} from {summary.get('part', '?')} "
            f"({summary.get('method', '?')})",
            f"points {course.n_points}, length {course.length:.6f} m",
        ]
        if "plane_offset_m" in entry:
            header.append(
                f"plane offset {entry['plane_offset_m']:.6f} m along the slicing direction"
            )
        write_course(out / entry["file"], course, header)
    path = out / PATHS_JSON
    path.write_text(_json_text({"format": FORMAT, **summary}) + "\n")
    return path


def _json_text(value, depth: int = 0) -> str:
    """JSON indented by structure, with lists of numbers on one line (readable diffs)."""
    pad, inner = "  " * depth, "  " * (depth + 1)
    if isinstance(value, dict) and value:
        items = [f"{inner}{json.dumps(k)}: {_json_text(v, depth + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and any(isinstance(v, dict | list) for v in value):
        items = [f"{inner}{_json_text(v, depth + 1)}" for v in value]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(value, allow_nan=False)


def read_course(path: str | Path, name: str | None = None) -> Course:
    """Reads one `Tnn.txt` file into a Course."""
    path = Path(path)
    if not path.is_file():
        raise AfpInputError(f"{path}: course file not found")
    try:
        data = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as e:
        raise AfpInputError(f"{path}: not a course file of numbers ({e})") from None
    if data.shape[1] < 6:
        raise AfpInputError(f"{path}: expected 6 columns (x y z nx ny nz), got {data.shape[1]}")
    if not np.isfinite(data).all():
        raise AfpInputError(f"{path}: holds non-finite numbers")
    length = np.linalg.norm(data[:, 3:6], axis=1)
    if np.any(np.abs(length - 1.0) > 1e-6):
        raise AfpInputError(f"{path}: normals (columns 4-6) are not unit vectors")
    return Course.from_points(name or path.stem, data[:, :3], data[:, 3:6])


def load_paths(directory: str | Path) -> list[Course]:
    """Reads every course of a directory written by `write_paths`, in paths.json order."""
    directory = Path(directory)
    index = directory / PATHS_JSON
    if not index.is_file():
        raise AfpInputError(f"{index}: not found (expected a directory from 'afp-drake paths')")
    try:
        summary = json.loads(index.read_text())
    except json.JSONDecodeError as e:
        raise AfpInputError(f"{index}: not valid JSON ({e})") from None
    courses = []
    for entry in summary.get("courses", []):
        course = read_course(directory / entry["file"], entry["name"])
        if course.n_points != entry["n_points"]:
            raise AfpInputError(
                f"{directory / entry['file']}: {course.n_points} points, paths.json says "
                f"{entry['n_points']}"
            )
        courses.append(course)
    return courses


def load_paths_summary(directory: str | Path) -> dict:
    """The parsed paths.json of a course directory."""
    return json.loads((Path(directory) / PATHS_JSON).read_text())
