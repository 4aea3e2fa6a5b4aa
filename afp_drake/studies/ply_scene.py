"""The as-laid ply in Meshcat: `ply.html`, one static page of the part and every course's tow.

Each course's tow is a ribbon on the part: the as-laid band (`as_laid.npz`: the centre line,
the part's normal at each station, the band's width) as a strip of triangles between its two
edges, lifted `RIBBON_LIFT_M` off the surface along the normal so that it is drawn above the
part. Compacted courses (`ply.*` bars) are teal, two tints alternating so that neighbours
are told apart; an under-compacted one is orange. The planned centre lines are dotted black.
The page is Meshcat's own static HTML: one file, opened in a browser without a server.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, Rgba
from pydrake.perception import PointCloud

from afp_drake.sim.as_laid import AS_LAID, load_as_laid
from afp_drake.studies.ply_quality import Band

#: The ribbon's height above the part's surface (m): above the part's triangles at any
#: zoom, well below anything a ply's figure resolves.
RIBBON_LIFT_M = 5e-4
TEAL = (Rgba(0.05, 0.55, 0.55, 1.0), Rgba(0.25, 0.75, 0.70, 1.0))
ORANGE = Rgba(0.95, 0.55, 0.05, 1.0)
PART_GREY = Rgba(0.78, 0.78, 0.80, 1.0)
PLANNED_DOT_M = 0.0012


def tow_ribbon(band: Band, lift: float = RIBBON_LIFT_M) -> tuple[np.ndarray, np.ndarray]:
    """The band as triangles: vertices (2N × 3: its two edges, lifted along the normal)
    and faces (2(N−1) × 3), wound so that they face along the part's normal."""
    lo, hi = band.edges()
    n = band.normal / np.linalg.norm(band.normal, axis=1, keepdims=True)
    v = np.vstack([lo + lift * n, hi + lift * n])
    N = len(lo)
    i = np.arange(N - 1)
    faces = np.vstack([np.c_[i, i + 1, N + i], np.c_[i + 1, N + i + 1, N + i]])
    # faces along +n: (lo_i, lo_i+1, hi_i) turns counter-clockwise seen from +n when
    # lateral l = n × t points from lo to hi
    return v, faces


def add_tow(meshcat: Meshcat, path: str, band: Band, rgba: Rgba) -> None:
    """One course's as-laid tow as a ribbon at `path` in `meshcat`."""
    v, f = tow_ribbon(band)
    meshcat.SetTriangleMesh(path, v.T, f.T, rgba)


def ply_scene(meshcat: Meshcat, result, part_vertices_W: np.ndarray, part_faces: np.ndarray):
    """The part and every laid course's tow (and its planned centre line) in `meshcat`."""
    meshcat.Delete()
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetTriangleMesh("/part", part_vertices_W.T, part_faces.T, PART_GREY)
    runs = result.out_dir / "runs"
    laid = [r for r in result.courses if r["status"] == "laid"]
    centres = []
    for k, row in enumerate(laid):
        a = load_as_laid(runs / row["course"] / AS_LAID)
        centres.append(a["centre"])
        band = Band(row["course"], a["centre"], a["normal"], float(a["band_width"]))
        rgba = TEAL[k % 2] if row.get("compaction_pass") else ORANGE
        add_tow(meshcat, f"/as_laid/{row['course']}", band, rgba)
        planned = np.asarray(a["planned_centre"], dtype=float).T
        cloud = PointCloud(planned.shape[1])
        cloud.mutable_xyzs()[:] = planned
        meshcat.SetObject(
            f"/planned/{row['course']}", cloud, PLANNED_DOT_M, Rgba(0.0, 0.0, 0.0, 1.0)
        )
    if laid:
        centres = np.vstack(centres)
        middle = centres.mean(axis=0)
        span = float(np.ptp(centres, axis=0).max())
        # seen along the approach axis (from above the skin), a little from the side
        meshcat.SetCameraPose(middle + np.array([0.0, -0.25 * span, 0.8 * span]), middle)
    return len(laid)


def write_ply_scene(result, part_vertices_W: np.ndarray, part_faces: np.ndarray) -> Path:
    """ply.html in the study's folder: `ply_scene` as one static page."""
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)  # Drake's INFO line on the server's port
    try:
        meshcat = Meshcat()
    finally:
        drake_log.setLevel(level)
    try:
        ply_scene(meshcat, result, part_vertices_W, part_faces)
        path = Path(result.out_dir) / "ply.html"
        path.write_text(meshcat.StaticHtml())
    finally:
        del meshcat
    return path
