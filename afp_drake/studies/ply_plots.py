"""The ply's figures (`afp-drake ply`): the ply map and the compaction along each course.

* `ply_map.png`: the skin seen along the approach (−z of the world, the part's z up), each
  course's band as laid in grey with its planned centre line dotted, where adjacent
  bands leave a gap (reds) or overlap (blues), graded by size up to the tolerance, and
  where a band is under-compacted (orange: each probe sample point under the threshold).
* `compaction.png`: along each course, the band's mean pressure with its spread across the
  band, and the share of the band width compacted with the bar (`ply.band_pct`) dashed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from afp_drake.sim.as_laid import AS_LAID, load_as_laid  # noqa: E402
from afp_drake.studies.ply_quality import Band, Compaction, adjacent_pairs, pair_gaps  # noqa: E402


def _under_compacted(arrays: dict, laid: dict, ply) -> np.ndarray:
    """Where across each band the pressure is under the compaction threshold (N×3, W):
    each such sample point at its place, the probe's band centre plus its offset along
    the band's lateral direction there."""
    points = []
    for name, a in arrays.items():
        if "profiles" not in a or not len(a["profiles"]) or "profile_centre" not in a:
            continue
        comp = Compaction(a["profiles"], a["profile_s"], a["profile_offsets"])
        weak = ~comp.compacted(ply.pressure_fraction, ply.min_pressure)
        if not weak.any():
            continue
        band = laid[name]
        _, k = cKDTree(band.centre).query(a["profile_centre"])
        lateral = band.lateral()[k]
        rows, cols = np.nonzero(weak)
        offsets = np.asarray(a["profile_offsets"])[cols]
        points.append(a["profile_centre"][rows] + offsets[:, None] * lateral[rows])
    return np.vstack(points) if points else np.zeros((0, 3))


def ply_figures(result, out: Path) -> list[str]:
    """ply_map.png and compaction.png (module doc); the names written."""
    runs = out / "runs"
    arrays = {
        r["course"]: load_as_laid(runs / r["course"] / AS_LAID)
        for r in result.courses
        if r["status"] == "laid"
    }
    if not arrays:
        return []
    ply = result.plan.config.ply
    names = []
    fig, ax = plt.subplots(figsize=(12, 6))
    laid = {n: Band(n, a["centre"], a["normal"], float(a["band_width"])) for n, a in arrays.items()}
    order = list(laid)
    for k, (name, band) in enumerate(laid.items()):
        lo, hi = band.edges()
        poly = np.vstack([lo[:, :2], hi[::-1, :2]])
        ax.fill(poly[:, 0] * 1e3, poly[:, 1] * 1e3, color="0.82", lw=0)
        planned = arrays[name]["planned_centre"]
        ax.plot(planned[:, 0] * 1e3, planned[:, 1] * 1e3, "k:", lw=0.4)
        if k % 5 == 0 or k == len(laid) - 1:  # every fifth course named
            end = band.centre[-1]
            ax.annotate(name, end[:2] * 1e3, fontsize=7, ha="center", va="bottom")
    found = {"gap": ([], []), "overlap": ([], [])}
    for i, j in adjacent_pairs([laid[n] for n in order]):
        g = pair_gaps(laid[order[i]], laid[order[j]])
        for key, k in (("gap", g.g > 0), ("overlap", g.g < 0)):
            found[key][0].append(g.between[k])
            found[key][1].append(np.abs(g.g[k]))
    weak = _under_compacted(arrays, laid, ply)
    if len(weak):
        ax.scatter(
            weak[:, 0] * 1e3,
            weak[:, 1] * 1e3,
            s=3,
            marker="s",
            color="orange",
            lw=0,
            label="band under-compacted (below ply.pressure_fraction of its mean)",
        )
        ax.legend(loc="lower left", fontsize=7, markerscale=3)
    vmax = max(ply.gap_tolerance, ply.overlap_tolerance) * 1e3
    for key, cmap in (("gap", "Reds"), ("overlap", "Blues")):
        where, size = found[key]
        if not where or not sum(len(w) for w in where):
            continue
        where, size = np.vstack(where), np.concatenate(size)
        sc = ax.scatter(
            where[:, 0] * 1e3,
            where[:, 1] * 1e3,
            c=size * 1e3,
            cmap=cmap,
            s=2 + 30 * np.minimum(size * 1e3 / vmax, 1.0),
            vmin=0,
            vmax=vmax,
        )
        fig.colorbar(sc, ax=ax, label=f"{key} (mm, up to the tolerance)", shrink=0.5, pad=0.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x_W (mm)")
    ax.set_ylabel("y_W (mm)")
    ax.set_title(
        "The ply as laid, seen along the approach (bands grey, planned centre lines dotted)",
        fontsize=10,
    )
    fig.savefig(out / "ply_map.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    names.append("ply_map.png")
    fig, (top, ax) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, a in arrays.items():
        if "profiles" not in a or not len(a["profiles"]):
            continue
        comp = Compaction(a["profiles"], a["profile_s"], a["profile_offsets"])
        width = comp.width_pct(ply.pressure_fraction, ply.min_pressure)
        p = np.asarray(a["profiles"]) / 1e3
        (line,) = top.plot(a["profile_s"] * 1e3, p.mean(axis=1), lw=0.8, label=name)
        top.fill_between(
            a["profile_s"] * 1e3, p.min(axis=1), p.max(axis=1), color=line.get_color(), alpha=0.2
        )
        ax.plot(a["profile_s"] * 1e3, width, lw=0.8, color=line.get_color())
    top.set_ylabel("band pressure (kPa):\nmean, min–max across")
    ax.axhline(ply.band_pct, color="k", ls="--", lw=0.8)
    ax.set_xlabel("along the course (mm)")
    ax.set_ylabel("band width compacted (%)")
    ax.set_ylim(0, 105)
    if len(arrays) <= 12:
        top.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    fig.savefig(out / "compaction.png", dpi=120)
    plt.close(fig)
    names.append("compaction.png")
    return names
