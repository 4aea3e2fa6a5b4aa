"""AFP tool paths from any STL: `plan_courses` and the `afp-drake paths` command.

Pipeline (docs/design.md §4): load and repair the mesh (`mesh_io`), pick the layup
skin, the faces whose normal is within `max_tilt_deg` of the direction towards the tool;
cut it with planes one tow width apart across `direction` (`slicing`); fit and resample
each cut (`course_fit`); measure the spacing of neighbouring courses (`course_quality`);
write `Tnn.txt` and `paths.json` (`toolpath_io`). `method="vertices"` replaces the cut and
fit by the paper's vertex grouping (`vertex_rows`), kept for comparison.

Every repair and every decision that changes the result (units, merged duplicates, flipped
normals, strips split by holes, pieces dropped, inset end planes, N_max reached) is in
the summary that becomes paths.json.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from afp_drake.errors import AfpInputError
from afp_drake.paths import surface_normals
from afp_drake.paths.course_fit import FittedCourse, fit_polyline
from afp_drake.paths.course_quality import spacing_between
from afp_drake.paths.mesh_io import PartMesh, load_part_mesh
from afp_drake.paths.slicing import CutPolyline, plane_offsets, slice_skin
from afp_drake.paths.toolpath_io import Course, course_name, write_paths
from afp_drake.paths.vertex_rows import vertex_row_courses

METHODS = ("slice", "vertices")

#: More planes than this means the units are wrong (a 0.4 m part in mm has 40,001).
MAX_PLANES = 5000


#: The layup side: the part frame's axis the laid skin faces (the tool approaches against it).
SKINS = {"+z": (0.0, 0.0, -1.0), "-z": (0.0, 0.0, 1.0)}
#: A mesh in more pieces than this is refused (a triangle soup, not a part's surface).
MAX_PIECES = 50


def skin_of(approach) -> str:
    """The SKINS name of an approach direction ("" for another one)."""
    a = tuple(float(x) for x in np.asarray(approach, dtype=float) / np.linalg.norm(approach))
    return next((name for name, v in SKINS.items() if np.allclose(v, a)), "")


@dataclass(frozen=True)
class ToolpathParams:
    """How courses are laid out and sampled (lengths in metres, angles in degrees).

    Attributes:
        spacing: tow width: distance between cutting planes, and the width used for the
            gap/overlap report.
        n_max: every course gets N_i < n_max points (paper §4.2).
        method: "slice" (any mesh) or "vertices" (paper Appendix A, for comparison).
        direction: slicing direction in the part frame (courses run across it).
        approach: direction in which the tool moves towards the part; the layup skin
            faces the opposite way.
        max_tilt_deg: faces whose normal is further than this from -approach are not
            laid (over the blade's nose the normal tilts to 90°).
        max_step: largest distance between course points.
        max_normal_turn_deg: largest turn of the normal (and of the feed direction)
            between course points.
        knot_spacing, max_knot_spacing: cut points are thinned to spline knots at
            least `knot_spacing` apart, and up to `max_knot_spacing` apart where the
            normal turns by less than `knot_turn_deg` between knots.
        end_inset: end planes closer than this to the part's ends are moved inside.
        min_length: cut pieces shorter than this are dropped (and reported).
        crease_deg: faces at a vertex further apart than this are not smoothed together.
    """

    spacing: float = 0.010
    n_max: int = 100
    method: str = "slice"
    direction: tuple[float, float, float] = (0.0, 1.0, 0.0)
    approach: tuple[float, float, float] = (0.0, 0.0, -1.0)
    max_tilt_deg: float = 60.0
    max_step: float = 0.005
    max_normal_turn_deg: float = 5.0
    knot_spacing: float = 0.001
    max_knot_spacing: float = 0.004
    knot_turn_deg: float = 3.0
    end_inset: float = 1e-4
    min_length: float = 0.02
    crease_deg: float = surface_normals.DEFAULT_CREASE_DEG

    def validate(self) -> None:
        """Raises AfpInputError naming the first parameter that cannot be used."""
        positive = (
            "spacing",
            "max_step",
            "max_normal_turn_deg",
            "knot_spacing",
            "max_knot_spacing",
            "knot_turn_deg",
        )
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise AfpInputError(f"{name} = {getattr(self, name)} must be > 0")
        if self.max_knot_spacing < self.knot_spacing:
            raise AfpInputError("max_knot_spacing must be at least knot_spacing")
        if self.method not in METHODS:
            raise AfpInputError(f"method {self.method!r} is not one of {', '.join(METHODS)}")
        if self.n_max < 3:
            raise AfpInputError(f"n_max = {self.n_max} must be at least 3")
        if not 0.0 < self.max_tilt_deg < 90.0:
            raise AfpInputError(f"max_tilt_deg = {self.max_tilt_deg} must be in (0, 90)")
        for name in ("direction", "approach"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) == 0.0:
                raise AfpInputError(f"{name} = {getattr(self, name)} must be a non-zero 3-vector")
        d, a = self.unit_direction, self.unit_approach
        if np.linalg.norm(np.cross(a, d)) < 1e-6:
            raise AfpInputError("direction and approach are parallel; courses need both")

    @property
    def unit_direction(self) -> np.ndarray:
        d = np.asarray(self.direction, dtype=float)
        return d / np.linalg.norm(d)

    @property
    def unit_approach(self) -> np.ndarray:
        a = np.asarray(self.approach, dtype=float)
        return a / np.linalg.norm(a)

    @property
    def feed(self) -> np.ndarray:
        """Unit reference feed direction: approach × direction (+x for the defaults).
        Every course runs so that it advances along it."""
        f = np.cross(self.unit_approach, self.unit_direction)
        return f / np.linalg.norm(f)


@dataclass
class CoursePlan:
    """Courses in the part frame and the summary that becomes paths.json.

    `summary["courses"][i]` describes `courses[i]`; `timing_s` splits the run time.
    """

    courses: list[Course]
    summary: dict
    timing_s: dict = field(default_factory=dict)


def plan_courses(
    part: str | Path | PartMesh,
    params: ToolpathParams | None = None,
    units: str = "auto",
) -> CoursePlan:
    """Plans AFP courses on a part mesh.

    Args:
        part: an STL file (any mesh `mesh_io` reads) or an already loaded PartMesh.
        params: layout and sampling; defaults are the blade's (10 mm tows, N_max = 100).
        units: "auto", "m" or "mm" for a file.

    Returns:
        The courses, in plane order and along the feed within a plane, named T01, ….

    Raises:
        AfpInputError: unreadable mesh, bad parameters, nothing to lay, or (method
            "vertices") a mesh that breaks the paper's method's assumptions.
    """
    params = params or ToolpathParams()
    params.validate()
    d, a, feed = params.unit_direction, params.unit_approach, params.feed
    t0 = time.perf_counter()
    if not isinstance(part, PartMesh):
        part = load_part_mesh(part, units=units, facing=-a)
    t_load = time.perf_counter()
    pieces_found = part.report.get("pieces", 1)
    if pieces_found > MAX_PIECES:
        raise AfpInputError(
            f"{part.path}: the mesh is in {pieces_found} separate pieces ({len(part.mesh.faces)} "
            f"faces): a triangle soup, not a surface (faces that share no edges); a part to lay "
            f"tow on is one connected surface, or a few (at most {MAX_PIECES}): export it as "
            "one body, with shared vertices"
        )
    vertices = np.asarray(part.mesh.vertices)
    faces = np.asarray(part.mesh.faces)
    normals = surface_normals.face_normals(vertices, faces)
    skin = normals @ -a >= np.cos(np.radians(params.max_tilt_deg))
    if not skin.any():
        raise AfpInputError(
            f"{part.path}: no face looks towards the tool (approach {a.round(3).tolist()}) "
            f"within {params.max_tilt_deg:g} deg; check the part's orientation"
        )
    height = vertices[np.unique(faces[skin])] @ d
    inset = params.end_inset if params.method == "slice" else 0.0
    offsets = plane_offsets(height.min(), height.max(), params.spacing, inset)
    if len(offsets) > MAX_PLANES:
        raise AfpInputError(
            f"{part.path}: {len(offsets)} planes {params.spacing * 1e3:g} mm apart across "
            f"{np.ptp(height):g} m is more than {MAX_PLANES}; use a larger --spacing (or, if "
            "the part was read in the wrong units, --units mm)"
        )

    if params.method == "slice":
        cuts = slice_skin(vertices, faces, normals, skin, d, offsets, params.crease_deg)
        t_slice = time.perf_counter()
        pieces, dropped = _fit_cuts(cuts, offsets, params)
    else:
        pieces = vertex_row_courses(
            part.mesh,
            part.path,
            offsets,
            d,
            a,
            max_step=params.max_step,
            n_max=params.n_max,
            crease_deg=params.crease_deg,
        )
        t_slice = time.perf_counter()
        dropped = []

    pieces.sort(key=lambda p: (p[0], float(p[1].positions[0] @ feed)))
    courses, entries = [], []
    for i, (plane_index, fit) in enumerate(pieces):
        course = Course.from_points(course_name(i, len(pieces)), fit.positions, fit.normals)
        courses.append(course)
        entries.append(_entry(course, plane_index, fit, offsets))
    t_fit = time.perf_counter()
    adjacent = _adjacent_pairs(pieces, entries, params.spacing)
    t_done = time.perf_counter()

    summary = {
        "part": str(part.path),
        "frame": "part",
        "units": "m",
        "method": params.method,
        "parameters": dataclasses.asdict(params),
        "mesh": part.report,
        "skin": {
            "faces": int(skin.sum()),
            "faces_total": int(len(faces)),
            "max_tilt_deg": params.max_tilt_deg,
        },
        "planes": _planes_report(offsets, height.min(), height.max(), params, inset),
        "split_strips": _split_strips(entries),
        "dropped": dropped,
        "warnings": _warnings(entries, params),
        "courses": entries,
        "adjacent": adjacent,
    }
    timing = {
        "load": t_load - t0,
        "slice": t_slice - t_load,
        "resample": t_fit - t_slice,
        "quality": t_done - t_fit,
        "total": t_done - t0,
    }
    return CoursePlan(courses, summary, timing)


def _in_feed_order(
    points: np.ndarray, normals: np.ndarray, closed: bool, feed: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Orients a cut to advance along `feed`; a loop is opened where it is furthest back
    and runs round the way the cut does (from there both ways advance along feed)."""
    if closed:
        start = int(np.argmin(points @ feed))
        idx = np.r_[np.arange(start, len(points)), np.arange(start + 1)]
        return points[idx], normals[idx]
    if (points[-1] - points[0]) @ feed < 0.0:
        return points[::-1], normals[::-1]
    return points, normals


def _fit_cuts(
    cuts: list[CutPolyline], offsets: np.ndarray, params: ToolpathParams
) -> tuple[list[tuple[int, FittedCourse]], list[dict]]:
    """Fits every cut long enough to be a course; the others are reported as dropped."""
    pieces, dropped = [], []
    for cut in cuts:
        points, normals = _in_feed_order(cut.points, cut.normals, cut.closed, params.feed)
        length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
        if length < params.min_length:
            dropped.append(_dropped(cut.plane_index, offsets, length, "shorter than min_length"))
            continue
        fit = fit_polyline(
            points,
            normals,
            knot_spacing=params.knot_spacing,
            max_knot_spacing=params.max_knot_spacing,
            knot_turn=np.radians(params.knot_turn_deg),
            max_step=params.max_step,
            max_turn=np.radians(params.max_normal_turn_deg),
            n_max=params.n_max,
        )
        if isinstance(fit, str):
            dropped.append(_dropped(cut.plane_index, offsets, length, fit))
        else:
            pieces.append((cut.plane_index, fit))
    return pieces, dropped


def _dropped(plane_index: int, offsets: np.ndarray, length: float, reason: str) -> dict:
    return {
        "plane_index": plane_index,
        "plane_offset_m": float(offsets[plane_index]),
        "length_m": length,
        "reason": reason,
    }


def _entry(course: Course, plane_index: int, fit: FittedCourse, offsets: np.ndarray) -> dict:
    """The paths.json record of one course."""
    turn = np.arctan2(
        np.linalg.norm(np.cross(course.normals[:-1], course.normals[1:]), axis=1),
        np.einsum("ij,ij->i", course.normals[:-1], course.normals[1:]),
    )
    kg = fit.max_geodesic_curvature
    return {
        "name": course.name,
        "file": f"{course.name}.txt",
        "plane_index": plane_index,
        "plane_offset_m": float(offsets[plane_index]),
        "length_m": course.length,
        "n_points": course.n_points,
        "max_curvature_1_per_m": fit.max_curvature,
        # In-surface steering radius the tow must follow; null for a straight course.
        "min_steering_radius_m": 1.0 / kg if kg > 0.0 else None,
        "max_normal_turn_deg": float(np.degrees(turn.max())),
        "max_step_m": float(np.diff(course.arc_length).max()),
        "max_mesh_deviation_m": fit.max_deviation,
        "n_max_reached": fit.capped,
        "start_m": course.positions[0].tolist(),
        "end_m": course.positions[-1].tolist(),
    }


def _adjacent_pairs(
    pieces: list[tuple[int, FittedCourse]], entries: list[dict], tow_width: float
) -> list[dict]:
    """Spacing, gap and overlap of every pair of courses on neighbouring planes that run
    side by side (pieces sorted by plane)."""
    out = []
    # Boxes around each course, grown by two tow widths: only courses whose boxes meet can
    # run side by side (near-linear in the courses of a plane, where a part has many).
    lo = np.array([p.dense_points.min(axis=0) for _, p in pieces]) - 2 * tow_width
    hi = np.array([p.dense_points.max(axis=0) for _, p in pieces]) + 2 * tow_width
    for i, (plane_a, a) in enumerate(pieces):
        for j in range(i + 1, len(pieces)):
            plane_b, b = pieces[j]
            if plane_b > plane_a + 1:
                break
            if plane_b == plane_a + 1 and np.all(lo[i] <= hi[j]) and np.all(lo[j] <= hi[i]):
                figures = spacing_between(a.dense_points, b.dense_points, tow_width)
                if figures is not None:
                    out.append({"courses": [entries[i]["name"], entries[j]["name"]], **figures})
    return out


def _planes_report(
    offsets: np.ndarray, lo: float, hi: float, params: ToolpathParams, inset: float
) -> dict:
    return {
        "count": len(offsets),
        "direction": params.unit_direction.tolist(),
        "spacing_m": params.spacing,
        "skin_extent_m": [float(lo), float(hi)],
        "end_inset_m": inset,
        "first_inset": bool(inset > 0 and np.isclose(offsets[0], lo + inset)),
        "last_inset": bool(inset > 0 and np.isclose(offsets[-1], hi - inset)),
        "offsets_m": offsets.tolist(),
    }


def _split_strips(entries: list[dict]) -> list[dict]:
    """Planes whose strip came out in several courses (a hole or a gap in the skin)."""
    by_plane: dict[int, list[str]] = {}
    for e in entries:
        by_plane.setdefault(e["plane_index"], []).append(e["name"])
    return [{"plane_index": k, "courses": v} for k, v in by_plane.items() if len(v) > 1]


def _warnings(entries: list[dict], params: ToolpathParams) -> list[str]:
    out = []
    for e in entries:
        if e["n_max_reached"]:
            out.append(
                f"{e['name']}: N_max = {params.n_max} allows {params.n_max - 1} points, fewer "
                f"than the {params.max_step * 1e3:g} mm / {params.max_normal_turn_deg:g} deg "
                f"spacing needs: steps up to {e['max_step_m'] * 1e3:.2f} mm, normal turns up "
                f"to {e['max_normal_turn_deg']:.2f} deg"
            )
    return out


def write_plan(plan: CoursePlan, out_dir: str | Path) -> Path:
    """Writes the plan's course files and paths.json into `out_dir`; returns paths.json."""
    return write_paths(out_dir, plan.courses, plan.summary)


#: Mesh repairs worth telling (merging the STL's repeated corners is not a repair).
_REPAIRS = {
    "removed_duplicate_faces": "removed {} duplicate faces",
    "removed_degenerate_faces": "removed {} degenerate faces",
    "flipped_faces": "flipped {} faces to a consistent orientation",
    "winding_fixed_faces": "fixed the winding of {} faces",
    "inverted_closed_pieces": "turned {} closed pieces inside out (normals outward)",
    "open_pieces_turned_to_face_tool": "turned {} open pieces to face the tool",
    "open_pieces_turned_outward": "turned {} open pieces outward",
    "inconsistent_edges_left": "{} edges still join faces of opposite orientation",
}


def plan_lines(plan: CoursePlan) -> list[str]:
    """The console lines of a plan: the side laid, the mesh's units and repairs, its pieces,
    the strips split by holes or gaps, and the plan's warnings."""
    s = plan.summary
    approach = np.asarray(s["parameters"]["approach"], dtype=float)
    skin = skin_of(approach)
    other = next((n for n in SKINS if n != skin), "")
    side = (
        f"the skin facing {skin} of the part frame (the tool approaches along "
        f"{'−' if skin == '+z' else '+'}z; --skin {other} lays the other side)"
        if skin
        else f"the skin facing {(-approach).round(3).tolist()} of the part frame"
    )
    lines = [f"layup side: {side}: {s['skin']['faces']} of {s['skin']['faces_total']} faces"]
    lines += repair_lines(s["mesh"])
    if s["mesh"].get("pieces", 1) > 1:
        lines.append(f"the mesh is in {s['mesh']['pieces']} pieces")
    split = s["split_strips"]
    if split:
        n = sum(len(e["courses"]) for e in split)
        lines.append(
            f"{len(split)} planes cut the skin in more than one course (a hole or a gap), "
            f"{n} courses in all: "
            + "; ".join(f"{'+'.join(e['courses'])}" for e in split[:5])
            + (" …" if len(split) > 5 else "")
        )
    lines += [f"warning: {w}" for w in s["warnings"]]
    return lines


def repair_lines(report: dict) -> list[str]:
    """The console lines for a mesh report: its units and each repair made."""
    lines = [f"units: {report['units']}"] if "units" in report else []
    for key, text in _REPAIRS.items():
        if report.get(key):
            lines.append("repaired: " + text.format(report[key]))
    return lines
