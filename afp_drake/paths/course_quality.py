"""How adjacent courses lay side by side: spacing, gap and overlap for the tow width.

A tow of width w laid along a course covers w/2 on either side of it, in the surface. Two
neighbouring courses whose centre lines are d apart leave a gap d - w where d > w and
overlap by w - d where d < w. d is measured from every point of one course to the nearest
point of the other course's centre line (both ways), where that nearest point is not an
end of the other course (past its end there is no neighbour). The 3-D distance is the
in-surface (geodesic) one to within d³κ²/24, nanometres at 10 mm on this blade.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def _distances_to(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance from each point to the polyline `line`, NaN where the nearest of its
    vertices is one of its end points (on a dense course: past its ends)."""
    tree = cKDTree(line)
    _, j = tree.query(points)
    best = np.full(len(points), np.inf)
    for seg in (j - 1, j):
        i = np.clip(seg, 0, len(line) - 2)
        a, ab = line[i], line[i + 1] - line[i]
        t = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
        best = np.minimum(best, np.linalg.norm(points - (a + t[:, None] * ab), axis=1))
    best[(j == 0) | (j == len(line) - 1)] = np.nan
    return best


def spacing_between(a: np.ndarray, b: np.ndarray, tow_width: float) -> dict | None:
    """Spacing figures of two neighbouring courses, given as dense polylines (m).

    Returns:
        min_distance_m, max_distance_m, max_gap_m (≥ 0) and max_overlap_m (≥ 0), or None
        if the courses do not run side by side anywhere.
    """
    d = np.r_[_distances_to(a, b), _distances_to(b, a)]
    d = d[np.isfinite(d)]
    if len(d) == 0:
        return None
    lo, hi = float(d.min()), float(d.max())
    return {
        "min_distance_m": lo,
        "max_distance_m": hi,
        "max_gap_m": max(0.0, hi - tow_width),
        "max_overlap_m": max(0.0, tow_width - lo),
    }
