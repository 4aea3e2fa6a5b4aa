"""The ply's report (`studies/ply.py`): ply.csv, ply_pairs.csv, ply.md, the two figures
(`ply_plots.py`) and the Meshcat page (`ply_scene.py`) into the study's folder."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from afp_drake.planning.clearance import GOOD_CLEARANCE_M
from afp_drake.sim.config import SimulationConfig
from afp_drake.sim.outputs import commission_lines
from afp_drake.sim.scenario import part_courses
from afp_drake.studies.ply_plots import ply_figures
from afp_drake.studies.ply_scene import write_ply_scene


def _write_csv(rows: list[dict], path: Path) -> None:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k, "")) for k in keys})


def _cell(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def _f(v, digits=3) -> str:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    if np.isinf(v):
        return "∞" if v > 0 else "−∞"
    return "n/a" if np.isnan(v) else f"{v:.{digits}g}"


def write_ply(result) -> None:
    """ply.csv, ply_pairs.csv, ply.md and the two figures into the study's folder."""
    out = result.out_dir
    _write_csv(result.courses, out / "ply.csv")
    _write_csv(result.pairs, out / "ply_pairs.csv")
    figures = ply_figures(result, out)
    if any(r["status"] == "laid" for r in result.courses):
        write_ply_scene(result, *part_in_world(result.plan.config))
    (out / "ply.md").write_text(ply_markdown(result, figures))


def part_in_world(config: SimulationConfig) -> tuple[np.ndarray, np.ndarray]:
    """The part's triangles where the plant has it (its placement and any pose error):
    vertices (N × 3, m, W) and faces (M × 3)."""
    mesh, _ = part_courses(config)
    part = config.cell.part
    X_WP = part.pose_error.applied_to(part.placement.X_WP())
    vertices = X_WP.multiply(np.asarray(mesh.mesh.vertices, dtype=float).T).T
    return vertices, np.asarray(mesh.mesh.faces, dtype=np.int32)


def ply_markdown(result, figures: list[str]) -> str:
    ply = result.plan.config.ply
    v = result.verdict
    tol = (
        f"gap ≤ {ply.gap_tolerance * 1e3:g} mm, overlap ≤ {ply.overlap_tolerance * 1e3:g} mm, "
        f"start/end within {ply.start_end_tolerance * 1e3:g} mm, compaction: ≥ {ply.band_pct:g} % "
        f"of the band width at ≥ {ply.pressure_fraction:g} × its mean pressure along ≥ "
        f"{ply.length_pct:g} % of the course"
    )
    lines = [
        "# Ply",
        "",
        f"{result.plan.placement_line}",
        "",
    ]
    if result.plan.commissioning:
        lines += ["Commissioned once before the ply; every course laid with what it found:", ""]
        lines += ["    " + line for line in commission_lines(result.plan.commissioning)]
        lines += [""]
    lines += [
        (
            "Chained: the courses laid in order, each one's nets starting from the weights "
            "the course before ended with."
            if result.chained
            else "Each course its own run from the nets' seeded initial weights."
        ),
        "",
        f"Courses: {v['courses_laid']} laid of {v['courses_asked']} asked "
        f"({v['courses_unreachable']} unreachable, {v['courses_failed']} failed). "
        f"Tolerances: {tol}.",
        "",
        f"- adjacent pairs within the gap and overlap tolerances: {v['pairs_pass']} of "
        f"{v['pairs']}",
        f"- courses starting and ending within tolerance: {v['start_end_pass']} of "
        f"{v['courses_laid']}",
        f"- courses compacted: {v['compaction_pass']} of {v['courses_laid']}",
        "- as-laid gap against as-planned, largest difference: "
        f"{_f(v['laid_minus_planned_max_mm'])} mm",
        "- planned motions (approach, descent, lay, unload, retract) clear of the part: the "
        f"roller, where it does not press, by at least {_f(v['motion_clearance_min_mm'])} mm; "
        f"the arm and head everywhere by at least {_f(v['arm_clearance_min_mm'])} mm "
        f"(distances past {GOOD_CLEARANCE_M * 1e3:.0f} mm count as {GOOD_CLEARANCE_M * 1e3:.0f})",
        f"- wall time {result.wall_time_s / 60:.1f} min ({result.ran} runs now), the runs' CPU "
        f"{result.cpu_time_s / 60:.1f} min",
        "",
        "## Adjacent courses (mm; gap > 0, overlap < 0)",
        "",
        "| pair | planned max gap | planned max overlap | laid max gap | laid max overlap | "
        "laid p05 / p50 / p95 | laid over tolerance (m) | laid − planned max | pass |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p in result.pairs:
        if "not_laid" in p:
            cells = [p["pair"]] + [""] * 7 + [f"**no** ({p['not_laid']} not laid)"]
            lines.append("| " + " | ".join(cells) + " |")
            continue
        over = p["laid_gap_over_tolerance_m"] + p["laid_overlap_over_tolerance_m"]
        cells = [
            p["pair"],
            _f(p["planned_max_gap_mm"]),
            _f(p["planned_max_overlap_mm"]),
            _f(p["laid_max_gap_mm"]),
            _f(p["laid_max_overlap_mm"]),
            f"{_f(p['laid_p05_mm'])} / {_f(p['laid_p50_mm'])} / {_f(p['laid_p95_mm'])}",
            _f(over),
            _f(p["laid_minus_planned_max_mm"]),
            "yes"
            if p["pass"]
            else "**no**"
            if p["laid_side_by_side_m"] >= 0.5 * p["planned_side_by_side_m"]
            else "**no** (not side by side as laid)",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Courses",
        "",
        "| course | status | path RMSE mm | force RMSE % (F/T) | start along / across mm | "
        "end along / across mm | fibre angle max ° | steering radius min m (planned / laid) | "
        "compacted width min / median % | compacted length % | arm and head least clearance mm "
        "| pass |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result.courses:
        if r["status"] != "laid":
            lines.append(f"| {r['course']} | {r['status']} |  |  |  |  |  |  |  |  |  | **no** |")
            continue
        ok = r.get("start_end_pass") and r.get("compaction_pass")
        cells = [
            r["course"],
            "laid",
            _f(r["path_rmse_mm"]),
            f"{_f(r['force_rmse_pct'])} ({_f(r.get('sensor_force_rmse_pct'))})",
            f"{_f(r['start_along_mm'])} / {_f(r['start_across_mm'])}",
            f"{_f(r['end_along_mm'])} / {_f(r['end_across_mm'])}",
            _f(r["fibre_angle_max_deg"]),
            f"{_f(r['steering_radius_min_planned_m'])} / {_f(r['steering_radius_min_laid_m'])}",
            f"{_f(r.get('compacted_width_min_pct'))} / {_f(r.get('compacted_width_median_pct'))}",
            _f(r.get("compacted_length_pct")),
            f"{_f(r.get('arm_clearance_mm'), 2)} ({r.get('arm_clearance_where', '')})",
            "yes" if ok else "**no**",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + [f"![{name}]({name})" for name in figures]
    lines += ["", "The ply as laid in 3-D (Meshcat, one page): [ply.html](ply.html)", ""]
    return "\n".join(lines)
