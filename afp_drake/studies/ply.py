"""A whole ply: every course laid, each its own run, and the ply judged (`afp-drake ply`).

    result = lay_ply("results/ply", courses="all", controller="pid-nn", workers=2)

The part is placed once for the whole ply (the placement search over every course asked
for, or the configured placement): a course that cannot be laid there is reported with
why and not run. Each course that can is one run (approach, landing, lay, unload,
lift-off) on the study runner's machinery (`studies/runner.py`: serial, a process pool or
Dask; resumable: a course whose folder holds a complete run of the same configuration and
its `as_laid.npz` is read back), with `ply.log_compaction` on, so that the run writes what
it laid (`sim/as_laid.py`). The courses are independent runs: each starts from the
controller's initial state (the nets' weights at their start); `chained` lays them in the
part's order, one at a time, each course's nets starting from the weights the one before
ended with (its `weights.npz`, `controller.initial_weights`), as a cell runs.

The ply is then judged (`studies/ply_quality.py`), as planned and as laid: the gap and
overlap of each pair of adjacent courses along their length, each course's fibre angle,
steering radius, start and end, and compaction across its band, against `ply`'s
tolerances. Written into the study's folder:

    ply.md            the verdict, per course and per pair of neighbours, and the figures
    ply.csv           one row per course (its run's RMSE beside the ply figures)
    ply_pairs.csv     one row per pair of adjacent courses, planned and as laid
    ply_map.png       the ply to scale, seen along the approach: gaps and overlaps
    compaction.png    the compacted share of the band width along every course
    ply.html          the part and every course's tow as laid, in Meshcat (one page)
    runs/<course>/    each run's folder (config.yaml, summary.json, as_laid.npz)
"""

from __future__ import annotations

import copy
import dataclasses
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from afp_drake.errors import AfpInputError
from afp_drake.sim.as_laid import AS_LAID, load_as_laid
from afp_drake.sim.commission import commission
from afp_drake.sim.config import PlyConfig, SimulationConfig
from afp_drake.sim.outputs import WEIGHTS
from afp_drake.sim.scenario import (
    course_names,
    part_courses,
    prepare_run,
    resolve_placement,
    unreachable_courses,
)
from afp_drake.studies.ply_quality import (
    Band,
    Compaction,
    adjacent_pairs,
    fibre_angle_deg,
    pair_gaps,
    start_end_errors,
    steering_radius,
)
from afp_drake.studies.ply_report import write_ply
from afp_drake.studies.runner import make_executor, make_point, run_points


def parse_courses(text: str, names: list[str]) -> list[str]:
    """The courses a selection names, in the part's order: "all", or comma-separated
    names and ranges ("T01-T05,T09"); an error naming what is not a course."""
    text = (text or "all").strip()
    if text == "all":
        return list(names)
    index = {n: i for i, n in enumerate(names)}
    span = f"{names[0]}-{names[-1]}" if names else "none"
    picked = set()
    for item in (x.strip() for x in text.split(",")):
        m = re.fullmatch(r"(T\d+)-(T\d+)", item)
        ends = [m.group(1), m.group(2)] if m else [item]
        for end in ends:
            if end not in index:
                raise AfpInputError(
                    f"--courses {text}: {end!r} is not a course of the part; its "
                    f"{len(names)} courses are {span} (use all, names or ranges: T01-T05,T09)"
                )
        a, b = index[ends[0]], index[ends[-1]]
        if b < a:
            raise AfpInputError(f"--courses {text}: the range {item} runs backwards")
        picked.update(range(a, b + 1))
    return [names[i] for i in sorted(picked)]


@dataclass
class PlyPlan:
    """Where the part goes and which courses are laid: `config` has the placement fixed."""

    config: SimulationConfig
    courses: list[str]  # laid, in the part's order
    unreachable: dict[str, str] = field(default_factory=dict)  # course → why
    placement_line: str = ""
    #: what commissioning found, once before the ply (commission.enabled, --cell real);
    #: every course is then laid with that identified cell
    commissioning: dict | None = None


def plan_ply(base: SimulationConfig, selection: str = "all") -> PlyPlan:
    """The ply's courses and one placement for all of them (module doc)."""
    if base.scenario.name != "part":
        raise AfpInputError(
            f"scenario.name = {base.scenario.name!r}: a ply lays a part's own courses "
            "(scenario part; the bundled blade by default)"
        )
    _, courses = part_courses(base)
    names = parse_courses(selection, [c.name for c in courses])
    config = copy.deepcopy(base)
    config.scenario.courses = names
    config, choice = resolve_placement(config)
    report = None
    if config.commission.enabled:  # a real cell commissions once, before the ply
        done = commission(prepare_run(config), progress=False)
        config = done.applied(config)
        config.commission = dataclasses.replace(config.commission, enabled=False)
        report = dict(done.report)
    if choice is not None:
        problems = choice.problems
        line = choice.describe()
    else:
        problems = unreachable_courses(config)
        p = config.cell.part.placement
        line = f"placement: p_WP = {p.p_WP} m, rpy {p.rpy_WP_deg}° (as configured)"
    unreachable = {p.course: p.line() for p in problems}
    laid = [n for n, _ in course_names(config, courses) if n not in unreachable]
    return PlyPlan(config, laid, unreachable, line, report)


def course_config(plan: PlyPlan, name: str) -> SimulationConfig:
    """One course's run: the ply's config laying `name` alone, with the probe on."""
    config = copy.deepcopy(plan.config)
    config.scenario.courses = [name]
    config.scenario.duration = 0.0
    config.scenario.skip_unreachable = False
    config.ply.log_compaction = True
    return config


@dataclass
class PlyResult:
    """The ply's tables and where they were written."""

    courses: list[dict] = field(default_factory=list)
    pairs: list[dict] = field(default_factory=list)
    out_dir: Path | None = None
    ran: int = 0
    wall_time_s: float = 0.0
    chained: bool = False  # the nets' weights carried from course to course
    cpu_time_s: float = 0.0  # the runs' own CPU time, summed
    plan: PlyPlan | None = None
    verdict: dict = field(default_factory=dict)


def lay_ply(
    out: str | Path,
    base: SimulationConfig,
    courses: str = "all",
    workers: int = 2,
    scheduler: str | None = None,
    executor: str = "dask",
    progress: bool = True,
    keep_logs: bool = False,
    chained: bool = False,
) -> PlyResult:
    """Lays the ply's courses (module doc) and writes its report into `out` (each run's
    log.npz too with `keep_logs`). `chained`: in the part's order, one at a time, each
    course's nets starting from the weights the course before ended with."""
    t0 = time.perf_counter()
    out = Path(out)
    plan = plan_ply(base, courses)
    if progress:
        print(f"ply: {plan.placement_line}", file=sys.stderr)
        for name, why in plan.unreachable.items():
            print(f"ply: {name} cannot be laid: {why}", file=sys.stderr)
    if not plan.courses:
        raise AfpInputError("ply: none of the courses asked for can be laid at this placement")
    with make_executor(workers, scheduler, kind=executor) as ex:
        if chained:
            summaries, ran = _lay_chained(plan, out, ex, keep_logs, progress)
        else:
            points = [
                make_point({"course": name}, course_config(plan, name), f"course {name}", name)
                for name in plan.courses
            ]
            summaries, ran = run_points(
                points, out, ex, keep_logs, progress=progress, name="ply", needs=(AS_LAID,)
            )
    result = judge_ply(out, plan, summaries)
    result.chained = chained
    result.ran = ran
    result.wall_time_s = time.perf_counter() - t0
    write_ply(result)
    return result


def _lay_chained(plan: PlyPlan, out: Path, ex, keep_logs: bool, progress: bool):
    """The courses in order, each a run whose nets start from the weights the run before
    ended with (its weights.npz; after a failed course, from the seeded pattern again)."""
    summaries: dict[str, dict] = {}
    ran, previous = 0, ""
    for name in plan.courses:
        config = course_config(plan, name)
        config.controller.initial_weights = previous
        point = make_point({"course": name}, config, f"course {name}", run_id=name)
        done, n = run_points(
            [point], out, ex, keep_logs, progress=progress, name="ply", needs=(AS_LAID,)
        )
        summaries |= done
        ran += n
        weights = out / "runs" / name / WEIGHTS
        ok = not done[name].get("error") and weights.exists()
        previous = str(weights.resolve()) if ok else ""
    return summaries, ran


def judge_ply(out: Path, plan: PlyPlan, summaries: dict[str, dict]) -> PlyResult:
    """The ply's figures from each course's `as_laid.npz` (module doc)."""
    ply: PlyConfig = plan.config.ply
    laid: dict[str, Band] = {}
    planned: dict[str, Band] = {}
    rows = []
    for name in plan.courses:
        summary = summaries.get(name, {})
        row = {"course": name, "status": "laid"}
        row["path_rmse_mm"] = 1e3 * float(summary.get("rmse_xyz_m", np.nan))
        row["force_rmse_pct"] = float(summary.get("force_rmse_pct", np.nan))
        row["sensor_force_rmse_pct"] = float(summary.get("sensor_force_rmse_pct", np.nan))
        row["landing_overshoot_pct"] = float(summary.get("landing_overshoot_max_pct", np.nan))
        row["motion_clearance_mm"] = 1e3 * float(summary.get("motion_clearance_m", np.nan))
        row["arm_clearance_mm"] = 1e3 * float(summary.get("arm_clearance_m", np.nan))
        row["arm_clearance_where"] = _least_clearance_where(summary)
        row["cpu_time_s"] = float(summary.get("cpu_time_s", np.nan))
        f = out / "runs" / name / AS_LAID
        if summary.get("error") or not f.exists():
            row["status"] = "failed: " + str(summary.get("error", "nothing was pressed"))
            rows.append(row)
            continue
        a = load_as_laid(f)
        width = float(a["band_width"])
        laid[name] = Band(name, a["centre"], a["normal"], width)
        planned[name] = Band(name, a["planned_centre"], a["planned_normal"], width)
        row |= _course_figures(laid[name], planned[name], a, ply)
        rows.append(row)
    for name, why in plan.unreachable.items():
        rows.append({"course": name, "status": "unreachable: " + why})
    order = {n: i for i, n in enumerate(plan.courses + list(plan.unreachable))}
    rows.sort(key=lambda r: order[r["course"]])
    pairs = _pair_rows(planned, laid, ply) + _missing_pairs(plan, laid)
    result = PlyResult(rows, pairs, out, plan=plan)
    result.cpu_time_s = float(np.nansum([r.get("cpu_time_s", np.nan) for r in rows]))
    result.verdict = _verdict(rows, pairs, ply)
    return result


def _least_clearance_where(summary: dict) -> str:
    """Where a course's arm and head came nearest the part: the phase and the body."""
    rows = summary.get("motion_clearance") or []
    if not rows:
        return ""
    least = min(rows, key=lambda r: r["arm_clearance_m"])
    return f"{least['phase'].lower()}, {least['arm_body']}"


def _course_figures(laid: Band, planned: Band, a: dict, ply: PlyConfig) -> dict:
    """A course's own figures: start/end, fibre angle, steering, compaction (SI → mm/°)."""
    out = {"length_m": laid.length, "planned_length_m": planned.length}
    for k, v in start_end_errors(laid, planned).items():
        out[k.replace("_m", "_mm")] = 1e3 * v
    angle = fibre_angle_deg(laid, planned)
    finite = np.isfinite(angle).any()
    out["fibre_angle_max_deg"] = float(np.nanmax(np.abs(angle))) if finite else np.nan
    out["fibre_angle_rms_deg"] = float(np.sqrt(np.nanmean(angle**2))) if finite else np.nan
    for which, band in (("planned", planned), ("laid", laid)):
        r = steering_radius(band)
        # NaN: too short to measure; inf: measured straight
        out[f"steering_radius_min_{which}_m"] = (
            float(np.nanmin(r)) if not np.isnan(r).all() else np.nan
        )
    if "profiles" in a and len(a["profiles"]):
        comp = Compaction(a["profiles"], a["profile_s"], a["profile_offsets"])
        out |= comp.stats(ply.pressure_fraction, ply.min_pressure, ply.band_pct, ply.length_pct)
        force = np.asarray(a["contact_force"], float)
        ok = force > 0
        out["elastic_force_error_pct"] = (
            float(np.median(np.abs(a["elastic_force"][ok] / force[ok] - 1.0)) * 100)
            if ok.any()
            else np.nan
        )
    else:
        out["compaction_stations"] = 0
        out["compaction_pass"] = False
    tol = ply.start_end_tolerance
    out["start_end_pass"] = bool(
        all(
            abs(out[f"{e}_{d}_mm"]) <= 1e3 * tol
            for e in ("start", "end")
            for d in ("along", "across")
        )
    )
    return out


def _pair_rows(planned: dict[str, Band], laid: dict[str, Band], ply: PlyConfig) -> list[dict]:
    """One row per pair of adjacent courses (adjacent as planned), planned and as laid."""
    names = list(planned)
    rows = []
    for i, j in adjacent_pairs([planned[n] for n in names]):
        a, b = names[i], names[j]
        row = {"pair": f"{a}-{b}"}
        gp, gl = pair_gaps(planned[a], planned[b]), pair_gaps(laid[a], laid[b])
        for which, g in (("planned", gp), ("laid", gl)):
            stats = g.stats(ply.gap_tolerance, ply.overlap_tolerance)
            for k in ("max_gap", "max_overlap", "p05", "p50", "p95"):
                row[f"{which}_{k}_mm"] = 1e3 * stats.get(f"{k}_m", np.nan)
            for k in ("side_by_side", "gap_over_tolerance", "overlap_over_tolerance"):
                row[f"{which}_{k}_m"] = stats.get(f"{k}_m", 0.0)
        # as laid against as planned, where both were measured: the planned value at
        # the nearest planned station
        if len(gl.g) and len(gp.g):
            _, k = cKDTree(gp.where).query(gl.where)
            row["laid_minus_planned_max_mm"] = float(1e3 * np.max(np.abs(gl.g - gp.g[k])))
        else:
            row["laid_minus_planned_max_mm"] = np.nan
        # side by side as planned but not as laid (a band short or off its neighbour's
        # side) is not a pass: the gap there was never measured
        beside = row["laid_side_by_side_m"] >= 0.5 * row["planned_side_by_side_m"]
        row["pass"] = bool(
            beside
            and row["laid_gap_over_tolerance_m"] == 0.0
            and row["laid_overlap_over_tolerance_m"] == 0.0
        )
        rows.append(row)
    return rows


def _missing_pairs(plan: PlyPlan, laid: dict[str, Band]) -> list[dict]:
    """The neighbours in the part's course order of which one was not laid (failed or out
    of reach): failed pairs, named."""
    names = course_order(plan)
    rows = []
    for a, b in zip(names[:-1], names[1:], strict=True):
        missing = [n for n in (a, b) if n not in laid]
        if missing:
            rows.append({"pair": f"{a}-{b}", "pass": False, "not_laid": ",".join(missing)})
    return rows


def course_order(plan: PlyPlan) -> list[str]:
    """Every course asked for, laid or not, in the part's order."""
    _, courses = part_courses(plan.config)
    asked = set(plan.courses) | set(plan.unreachable)
    return [c.name for c in courses if c.name in asked]


def _verdict(rows: list[dict], pairs: list[dict], ply: PlyConfig) -> dict:
    laid = [r for r in rows if r["status"] == "laid"]
    measured = np.array([p.get("laid_minus_planned_max_mm", np.nan) for p in pairs], dtype=float)
    return {
        "courses_asked": len(rows),
        "courses_laid": len(laid),
        "courses_unreachable": sum(r["status"].startswith("unreachable") for r in rows),
        "courses_failed": sum(r["status"].startswith("failed") for r in rows),
        "pairs": len(pairs),
        "pairs_pass": sum(p["pass"] for p in pairs),
        "start_end_pass": sum(bool(r.get("start_end_pass")) for r in laid),
        "compaction_pass": sum(bool(r.get("compaction_pass")) for r in laid),
        "laid_minus_planned_max_mm": float(
            np.nanmax(measured) if np.isfinite(measured).any() else np.nan
        ),
        "motion_clearance_min_mm": _nanmin([r.get("motion_clearance_mm", np.nan) for r in rows]),
        "arm_clearance_min_mm": _nanmin([r.get("arm_clearance_mm", np.nan) for r in rows]),
    }


def _nanmin(values) -> float:
    a = np.array(values, dtype=float)
    return float(np.nanmin(a)) if np.isfinite(a).any() else float("nan")
