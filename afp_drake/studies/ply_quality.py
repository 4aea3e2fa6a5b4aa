"""A ply judged as a composites engineer does: gaps, overlaps, steering, start and end,
compaction; as planned and as laid, side by side.

A course is a centre line on the surface with the part's outward normal at each station
(`Band`). Its tow band is `width` wide: its edges are the centre line ± width/2 along the
lateral direction l = n × t (t the unit tangent), in the tangent plane. On the bundled
blade (curvature radius ≥ 0.1 m) the in-surface (geodesic) distance across 10 mm differs
from the straight one by d³κ²/24, nanometres, so distances are straight ones.

* **Gap and overlap** of two adjacent courses A and B, station by station along each: the
  distance d from a station of one to the other's centre line (its nearest point, where
  that point is not an end of the other: past its end there is no neighbour) less the
  half-widths of both, g = d − (w_A + w_B)/2: a gap where g > 0, an overlap of −g where
  g < 0. Both courses' stations count (each covering its own arc length), so that a pair's
  figures do not depend on which is called A.
* **Fibre angle**: the angle between the as-laid tangent and the planned tangent at the
  nearest planned station, in the tangent plane (degrees, signed about the normal), on
  the as-laid line resampled and smoothed as for the steering radius.
* **Steering radius**: 1/κ_g, κ_g = |dt/ds · l| the geodesic curvature of the centre line,
  on the line resampled every `STEP_M` and smoothed over `SMOOTH_M` (the as-laid centroid
  moves by micrometres from one millisecond to the next, which is not steering).
* **Start and end**: where compaction begins and ends (the first and last station pressed
  at ≥ half the desired force) against the planned course's ends, along the planned
  tangent there and across it.
* **Compaction** (from the CompactionProbe's profiles): at each station the pressure at the
  sample points across the band; a point is under-compacted below `pressure_fraction` of
  that station's mean band pressure (or below `min_pressure`); per station the fraction
  of the band width compacted, per course the share of its length where that fraction is
  at least `band_pct` %.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from afp_drake.paths.course_quality import _distances_to

#: Resampling step (m) and smoothing length (m) of a centre line for its tangent and
#: steering.
STEP_M, SMOOTH_M = 1e-3, 10e-3


@dataclass
class Band:
    """One course's tow band: its centre line (N×3, m, W), the part's outward normal at
    each station (N×3) and its width (m)."""

    name: str
    centre: np.ndarray
    normal: np.ndarray
    width: float

    def __post_init__(self) -> None:
        self.centre = np.asarray(self.centre, dtype=float)
        self.normal = np.asarray(self.normal, dtype=float)
        if self.centre.ndim != 2 or self.centre.shape[1] != 3 or len(self.centre) < 2:
            raise ValueError(f"course {self.name}: the centre line needs N ≥ 2 points of 3")
        if self.normal.shape != self.centre.shape:
            raise ValueError(f"course {self.name}: one normal per centre-line point")

    @property
    def s(self) -> np.ndarray:
        """Arc length at each station (m)."""
        step = np.linalg.norm(np.diff(self.centre, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(step)])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def tangent(self) -> np.ndarray:
        """Unit tangents (N×3), in the tangent plane."""
        t = np.gradient(self.centre, axis=0)
        n = _unit(self.normal)
        t = t - np.sum(t * n, axis=1)[:, None] * n
        return _unit(t)

    def lateral(self) -> np.ndarray:
        """Unit lateral directions l = n × t (N×3)."""
        return _unit(np.cross(_unit(self.normal), self.tangent()))

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """The band's two edges (N×3 each): centre ∓ width/2 · l."""
        half = 0.5 * self.width * self.lateral()
        return self.centre - half, self.centre + half

    def resampled(self, step: float = STEP_M, smooth: float = 0.0) -> Band:
        """The same band every `step` of arc length, its centre line optionally smoothed by
        a moving average over `smooth` (m; the ends keep their points)."""
        s = self.s
        keep = np.concatenate([[True], np.diff(s) > 1e-12])
        s, c, n = s[keep], self.centre[keep], self.normal[keep]
        if s[-1] <= step:
            return Band(self.name, c, n, self.width)
        u = np.append(np.arange(0.0, s[-1], step), s[-1])
        centre = np.column_stack([np.interp(u, s, c[:, i]) for i in range(3)])
        normal = _unit(np.column_stack([np.interp(u, s, n[:, i]) for i in range(3)]))
        k = int(round(smooth / step))
        if k >= 2 and len(u) > 2 * k:
            kernel = np.ones(k) / k
            inner = np.column_stack(
                [np.convolve(centre[:, i], kernel, mode="same") for i in range(3)]
            )
            h = k // 2 + 1
            centre[h:-h] = inner[h:-h]
        return Band(self.name, centre, normal, self.width)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)


def _segment_lengths(s: np.ndarray) -> np.ndarray:
    """The arc length each station stands for (half its two neighbouring steps)."""
    ds = np.diff(s)
    return 0.5 * (np.concatenate([[0.0], ds]) + np.concatenate([ds, [0.0]]))


@dataclass
class PairGaps:
    """Gap (> 0) or overlap (< 0) between two adjacent bands, station by station."""

    a: str
    b: str
    g: np.ndarray  # m, signed: gap > 0, overlap < 0
    length: np.ndarray  # m of course each value stands for
    where: np.ndarray  # N×3, the stations (W)
    between: np.ndarray  # N×3, midway from each station to the other's centre line (W)

    def stats(self, gap_tolerance: float, overlap_tolerance: float) -> dict:
        """max gap and overlap (≥ 0), percentiles of the signed value, side-by-side
        length and the length over each tolerance (m)."""
        if len(self.g) == 0:
            return {"pair": f"{self.a}-{self.b}", "side_by_side_m": 0.0}
        g, w = self.g, self.length
        return {
            "pair": f"{self.a}-{self.b}",
            "side_by_side_m": float(w.sum() / 2),  # both courses' stations count
            "max_gap_m": float(max(0.0, g.max())),
            "max_overlap_m": float(max(0.0, -g.min())),
            "p05_m": float(np.percentile(g, 5)),
            "p50_m": float(np.percentile(g, 50)),
            "p95_m": float(np.percentile(g, 95)),
            "gap_over_tolerance_m": float(w[g > gap_tolerance].sum() / 2),
            "overlap_over_tolerance_m": float(w[-g > overlap_tolerance].sum() / 2),
        }


def pair_gaps(a: Band, b: Band) -> PairGaps:
    """The signed gap between two adjacent bands at every station of both (module doc)."""
    half = 0.5 * (a.width + b.width)
    g, length, where, between = [], [], [], []
    for one, other in ((a, b), (b, a)):
        d = _distances_to(one.centre, other.centre)
        ok = np.isfinite(d)
        g.append(d[ok] - half)
        length.append(_segment_lengths(one.s)[ok])
        where.append(one.centre[ok])
        dense = other.resampled(1e-4).centre  # the nearest point, to 0.1 mm, for the map
        _, k = cKDTree(dense).query(one.centre[ok])
        between.append(0.5 * (one.centre[ok] + dense[k]))
    return PairGaps(
        a.name,
        b.name,
        np.concatenate(g),
        np.concatenate(length),
        np.vstack(where),
        np.vstack(between),
    )


def adjacent_pairs(bands: list[Band], reach: float = 1.5) -> list[tuple[int, int]]:
    """Index pairs of bands that run side by side: centre lines within `reach` band
    widths of each other somewhere away from their ends (neighbours in a ply)."""
    pairs = []
    for i in range(len(bands)):
        for j in range(i + 1, len(bands)):
            limit = reach * 0.5 * (bands[i].width + bands[j].width)
            d = _distances_to(bands[i].centre, bands[j].centre)
            if np.isfinite(d).any() and np.nanmin(d) < limit:
                pairs.append((i, j))
    return pairs


def fibre_angle_deg(
    laid: Band, planned: Band, step: float = STEP_M, smooth: float = SMOOTH_M
) -> np.ndarray:
    """Signed angle (deg, about the normal) of the as-laid tangent from the planned one at
    the nearest planned station, at each station of the as-laid band resampled every
    `step` and smoothed over `smooth` (as `steering_radius`; the `smooth` length at
    either end, the landing and the lift-off, is NaN)."""
    r = laid.resampled(step, smooth)
    _, j = cKDTree(planned.centre).query(r.centre)
    t_p, l_p = planned.tangent()[j], planned.lateral()[j]
    t = r.tangent()
    angle = np.degrees(np.arctan2(np.sum(t * l_p, axis=1), np.sum(t * t_p, axis=1)))
    edge = int(round(smooth / step)) + 1 if smooth > 0 else 0
    if edge:
        angle[:edge] = np.nan
        angle[-edge:] = np.nan
    return angle


def steering_radius(band: Band, step: float = STEP_M, smooth: float = SMOOTH_M) -> np.ndarray:
    """1/κ_g at each station of the band resampled every `step` and smoothed over
    `smooth` (m; inf where straight). The `smooth` length at either end is left out
    (NaN): the moving average does not reach there."""
    r = band.resampled(step, smooth)
    if len(r.centre) < 5:
        return np.full(len(r.centre), np.nan)
    t = r.tangent()
    dt = np.gradient(t, step, axis=0)
    kappa = np.abs(np.sum(dt * r.lateral(), axis=1))
    with np.errstate(divide="ignore"):
        radius = np.where(kappa > 0, 1.0 / np.maximum(kappa, 1e-300), np.inf)
    edge = int(round(smooth / step)) + 1
    radius[:edge] = np.nan
    radius[-edge:] = np.nan
    return radius


def start_end_errors(laid: Band, planned: Band) -> dict:
    """The as-laid start and end against the planned ones: along the planned tangent (+
    past the planned point in the feed direction) and across it (along l), m."""
    t_p, l_p = planned.tangent(), planned.lateral()
    out = {}
    for key, i in (("start", 0), ("end", -1)):
        d = laid.centre[i] - planned.centre[i]
        out[f"{key}_along_m"] = float(d @ t_p[i])
        out[f"{key}_across_m"] = float(d @ l_p[i])
    return out


@dataclass
class Compaction:
    """Pressure profiles across a band: one row per station (M×bins, Pa), the stations'
    arc length along the course (m) and the sample points' offsets across it (m)."""

    profiles: np.ndarray
    s: np.ndarray
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def compacted(self, pressure_fraction: float, min_pressure: float) -> np.ndarray:
        """Which sample points are compacted (M×bins, bool): pressed, at or above
        `pressure_fraction` of their station's mean band pressure and `min_pressure`."""
        p = np.asarray(self.profiles, dtype=float)
        threshold = np.maximum(pressure_fraction * p.mean(axis=1), min_pressure)
        return (p >= threshold[:, None]) & (p > 0)

    def width_pct(self, pressure_fraction: float, min_pressure: float) -> np.ndarray:
        """The share of the band width compacted at each station (%)."""
        return 100.0 * self.compacted(pressure_fraction, min_pressure).mean(axis=1)

    def stats(
        self, pressure_fraction: float, min_pressure: float, band_pct: float, length_pct: float
    ) -> dict:
        """Per course: mean, min and max pressure (Pa) and the coefficient of variation
        across the band (median over stations), the compacted width's smallest and median
        share (%), the share of the course's length with ≥ band_pct % of the width
        compacted, and whether that share is ≥ length_pct."""
        p = np.asarray(self.profiles, dtype=float)
        if p.size == 0:
            return {"compaction_stations": 0, "compaction_pass": False}
        mean = p.mean(axis=1)
        width_pct = self.width_pct(pressure_fraction, min_pressure)
        with np.errstate(invalid="ignore", divide="ignore"):
            cv = np.where(mean > 0, p.std(axis=1) / mean, np.inf)
        length = _segment_lengths(np.asarray(self.s, dtype=float))
        ok = width_pct >= band_pct
        share = 100.0 * float(length[ok].sum() / length.sum()) if length.sum() > 0 else 0.0
        return {
            "compaction_stations": int(len(p)),
            "pressure_mean_pa": float(mean.mean()),
            "pressure_min_pa": float(p.min()),
            "pressure_max_pa": float(p.max()),
            "pressure_cv_median": float(np.median(cv)),
            "compacted_width_min_pct": float(width_pct.min()),
            "compacted_width_median_pct": float(np.median(width_pct)),
            "compacted_length_pct": share,
            "compaction_pass": bool(share >= length_pct),
        }
