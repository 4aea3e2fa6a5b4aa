"""The paper's tool-path method (Appendix A), kept for comparison: `method="vertices"`.

Algorithm A1 reads the STL's vertices, groups them by their y coordinate, removes
duplicate coordinates, sorts each group by x and interpolates z(x) with a cubic spline,
with N_i < N_max points. It only works on an open skin whose vertices lie on rows of
constant y exactly one tow width apart, with x single-valued along each row
(measured 0.28-13 m off on anything else). So this implementation
checks each of those assumptions and raises `AfpInputError` saying which one fails,
instead of writing garbage:

* a closed mesh (each row holds both skins);
* no vertex row on a strip's plane (rows not one tow width apart, or an unstructured mesh);
* fewer than 4 distinct points in a row (a cubic needs 4);
* x not single-valued: points consecutive in x not joined by a mesh edge (a nose, a fold,
  two skins), or two points at the same x.

The paper gives no normals; the course files (docs/outputs.md) need them, so each point
takes the mesh's smooth normal at its closest point on the mesh (`surface_normals`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from scipy.interpolate import CubicSpline

from afp_drake.errors import AfpInputError
from afp_drake.paths import surface_normals
from afp_drake.paths.course_fit import FittedCourse, quality_of_points

#: Vertices within this distance (m) of a strip plane belong to its row (float32 STL
#: coordinates are good to ~3e-8 m at 0.4 m).
ROW_TOLERANCE = 1e-6


def vertex_row_courses(
    mesh: trimesh.Trimesh,
    path: Path,
    offsets: np.ndarray,
    direction: np.ndarray,
    approach: np.ndarray,
    *,
    max_step: float,
    n_max: int,
    crease_deg: float,
) -> list[tuple[int, FittedCourse]]:
    """Courses from the vertex rows at the plane offsets (paper Appendix A).

    Args:
        mesh: the part in metres (repaired, skin facing the tool).
        path: the file, for error messages.
        offsets: the strip planes (m along `direction`), one tow width apart.
        direction: unit slicing direction (the paper's y).
        approach: unit tool approach direction (the paper's -z); perpendicular to
            `direction`.
        max_step: largest distance between course points (m).
        n_max: each course gets fewer than n_max points.
        crease_deg: crease angle for the smooth normals.

    Returns:
        (plane index, course) per strip, x increasing, with the same quality figures
        as the slice method's (the deviation is the exact distance to the mesh).
    """
    where = f"{path}: method 'vertices' (the paper's Appendix A)"
    if abs(float(direction @ approach)) > 1e-9:
        raise AfpInputError(f"{where} needs the slicing direction perpendicular to the approach")
    if mesh.is_watertight:
        raise AfpInputError(
            f"{where} groups all vertices of a row, but this mesh is closed, so each row "
            "holds both skins and z(x) is not single-valued; use --method slice"
        )
    feed = np.cross(approach, direction)  # the paper's x
    up = -approach  # the paper's z
    v = np.asarray(mesh.vertices)
    h, x, z = v @ direction, v @ feed, v @ up
    edges = np.sort(mesh.edges_unique, axis=1)
    edge_keys = np.sort(edges[:, 0].astype(np.int64) * len(v) + edges[:, 1])
    spacing = float(np.diff(offsets).min()) if len(offsets) > 1 else 0.0

    faces = np.asarray(mesh.faces)
    normals = surface_normals.face_normals(v, faces)
    out = []
    for k, offset in enumerate(offsets):
        row = np.flatnonzero(np.abs(h - offset) <= ROW_TOLERANCE)
        at = f"{where}: strip at {offset:.6f} m"
        if len(row) == 0:
            raise AfpInputError(
                f"{at} has no vertex row (within {ROW_TOLERANCE * 1e6:g} um): the method needs "
                f"rows of vertices of constant y every {spacing * 1e3:g} mm; use --method slice"
            )
        # Remove duplicate coordinates (rounded to a nanometre), then sort by x.
        _, first = np.unique(np.round(np.c_[x[row], z[row]], 9), axis=0, return_index=True)
        row = row[np.sort(first)]
        row = row[np.argsort(x[row], kind="stable")]
        if len(row) < 4:
            raise AfpInputError(
                f"{at} has {len(row)} distinct points; the cubic interpolation needs 4"
            )
        xs, zs = x[row], z[row]
        pair_keys = np.minimum(row[:-1], row[1:]).astype(np.int64) * len(v) + np.maximum(
            row[:-1], row[1:]
        )
        pos = np.clip(np.searchsorted(edge_keys, pair_keys), 0, len(edge_keys) - 1)
        joined = edge_keys[pos] == pair_keys
        bad = np.flatnonzero(~joined | (np.diff(xs) <= 0.0))
        if len(bad):
            i = int(bad[0])
            raise AfpInputError(
                f"{at}: x is not single-valued (points at x = {xs[i]:.6f} and {xs[i + 1]:.6f} m "
                "are consecutive in x but not neighbours on the surface: a nose, a fold or "
                "two skins); use --method slice"
            )
        spline = CubicSpline(xs, zs, bc_type="not-a-knot")
        # N_i < N_max points, equally spaced in arc length, at most max_step apart.
        xd = np.linspace(xs[0], xs[-1], 20 * len(xs))
        sd = np.r_[0.0, np.cumsum(np.hypot(np.diff(xd), np.diff(spline(xd))))]
        wanted = max(4, int(np.ceil(sd[-1] / max_step - 1e-9)) + 1)
        n_points = min(n_max - 1, wanted)
        xq = np.interp(np.linspace(0.0, sd[-1], n_points), sd, xd)
        hq = float(np.mean(h[row]))
        positions = xq[:, None] * feed + hq * direction + spline(xq)[:, None] * up
        closest, distance, face = trimesh.proximity.closest_point(mesh, positions)
        bary = trimesh.triangles.points_to_barycentric(mesh.triangles[face], closest)
        corner = surface_normals.corner_normals(v, faces, normals, face, crease_deg)
        point_normals = surface_normals.interpolate(corner, bary)
        dense, max_curvature, max_geodesic = quality_of_points(positions, point_normals)
        fit = FittedCourse(
            positions=positions,
            normals=point_normals,
            dense_points=dense,
            max_deviation=float(distance.max()),
            max_curvature=max_curvature,
            max_geodesic_curvature=max_geodesic,
            capped=wanted > n_max - 1,
        )
        out.append((k, fit))
    return out
