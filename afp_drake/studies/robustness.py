"""`afp-drake robustness`: how each controller degrades under what a real cell does to it.

    afp-drake robustness --scenario II --test 3 \\
        --controllers pid,pid-tuned,pid-nn,pid-nn-lyapunov --out results/robustness --workers 2

runs the standard set of disturbance cases (`CASES`, each at a documented magnitude, one
disturbance at a time over the preset) for every controller, on the sweep's Dask machinery
(`runner.run_points`: one folder per run under DIR/runs/, resumed when run again, a failing
run recorded with its error), and writes

* DIR/robustness.csv: one row per case and controller, the metrics and each metric's ratio
  to that controller's nominal run;
* DIR/robustness.md: the same as a table, and the bars of PID+NN (docs/results.md);
* DIR/robustness.png: the degradation (ratio to nominal) per case, controllers side by side.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from afp_drake.controllers.config import CONTROLLERS
from afp_drake.errors import AfpInputError
from afp_drake.sim.presets import REAL_CELL_DISTURBANCES
from afp_drake.sim.resolve import preset_label, resolve_config, with_values
from afp_drake.studies.runner import check_workers, make_executor, make_point, run_points

#: The cases of the standard set: name → (what it is, its magnitude and why, the dotted
#: fields it sets over the preset). One disturbance each; docs/design.md §2.8.
CASES: dict[str, tuple[str, dict]] = {
    "nominal": ("the preset itself", {}),
    "ft_noise": (
        "F/T sensor: white noise σ 0.05 N / 0.002 N·m, 200 Hz low-pass, 1 ms delay (an "
        "Axia80-class sensor on EtherCAT at 1 kHz: its noise and its driver's filter)",
        REAL_CELL_DISTURBANCES["ft_noise"],
    ),
    "ft_bias": (
        "F/T sensor bias: 0.2 N along the tool axis left after taring, drifting 0.005 N/s "
        "(warm-up drift of a strain-gauge sensor, 0.15 N over the pass)",
        REAL_CELL_DISTURBANCES["ft_bias"],
    ),
    "roller_soft": (
        "roller: modulus 1 MPa instead of 2 MPa (a softer or warm elastomer, ~40 Shore A "
        "instead of 55), dissipation 10 s/m instead of 5",
        {"cell.roller.hydroelastic_modulus": 1.0e6, "cell.roller.hunt_crossley_dissipation": 10.0},
    ),
    "part_compliant": (
        "compliant part: a 10 mm layer of modulus 1 MPa under the layup surface (a layup on "
        "a low-density foam core or a soft caul)",
        {"cell.part.hydroelastic_modulus": 1.0e6, "cell.part.compliant_layer_thickness": 0.01},
    ),
    "part_pose": (
        "part off its nominal pose by (2, −2, 1) mm and (0.2, −0.2, 0.3)° (fixturing and "
        "registration error of a mould in a cell without part localisation)",
        REAL_CELL_DISTURBANCES["part_pose"],
    ),
    "payload": (
        "payload: 0.1 kg the model does not know, 20 mm off the tool axis (cables and tow in "
        "the head: 10 % of the 1 kg tool)",
        REAL_CELL_DISTURBANCES["payload"],
    ),
    "joint_friction": (
        "joint friction: the LWA 4P's identified Coulomb friction 7.1/5.1/6.8/6.9/2.1/2.3 N·m "
        "(joint side), breakaway 1.2× that, Stribeck velocity 0.05 rad/s",
        REAL_CELL_DISTURBANCES["joint_friction"],
    ),
    "joint_damping": (
        "joint damping 1.5× the identified 15.7/13.9/17.9/13.6/4.5/4.7 N·m·s/rad (a cold "
        "gearbox; the identified values are of another LWA 4P)",
        {"cell.joint_damping": [23.55, 20.85, 26.85, 20.4, 6.75, 7.05]},
    ),
    "tow_tension": (
        "tow tension 4 N ± 1 N at 0.5 Hz on the head along the course, backwards (a "
        "tensioner's ~1 lbf and a spool's eccentricity)",
        REAL_CELL_DISTURBANCES["tow_tension"],
    ),
    "feed_fast": (
        "feed 15 mm/s instead of 10 mm/s (+50 %, the head run faster than the preset)",
        {"trajectory.feed_rate": 0.015},
    ),
}

#: The cases run again with commissioning first (`afp-drake commission`: the tool load,
#: the F/T offsets, the part's pose by touch and the joints' friction identified from the
#: cell's own sensors, the identified cell in the controller's models and the courses
#: planned on the registered part): the same disturbance, side by side. `nominal+commission`
#: is the undisturbed cell commissioned, the reference of the other commissioned cases
#: (`reference_case`): their ratios then measure the disturbance, not the commissioning's
#: own small errors, which nominal+commission's ratio to nominal shows.
COMMISSIONED = ("nominal", "part_pose", "payload", "ft_bias", "joint_friction")
COMMISSIONED_NOMINAL = "nominal+commission"
for _name in COMMISSIONED:
    _what, _fields = CASES[_name]
    CASES[f"{_name}+commission"] = (
        f"{_what}; commissioned first (docs/commissioning.md)",
        {**_fields, "commission.enabled": True},
    )

#: Simulated seconds of each run of the standard study: the approach, the landing (the
#: course from 3.7 s) and the course's first 6.3 s, 24 % of Test 3's 29 s pass; the 64 runs
#: fit in about 15 min with 2 workers on this 2-core machine (docs/results.md). `--duration 0`
#: runs whole passes.
STUDY_DURATION_S = 10.0
#: The controllers of the study by default.
DEFAULT_CONTROLLERS = ("pid", "pid-tuned", "pid-nn", "pid-nn-lyapunov")
#: The metrics of the table: (summary field, header, scale, unit, has a ratio).
METRICS = (
    ("rmse_xyz_m", "path RMSE", 1e3, "mm", True),
    ("force_rmse_pct", "contact force RMSE", 1.0, "% f_d", True),
    ("phi_rms_deg", "φ RMS", 1.0, "°", True),
    ("force_peak_n", "peak force", 1.0, "N", True),
    ("contact_losses", "contact losses", 1.0, "", False),
    ("nn_diverged", "NN diverged", 1.0, "", False),
)
#: The bar of the issue: PID+NN within this factor of its nominal run (path and force).
BAR_RATIO = 1.5
BAR_CONTROLLER = "pid-nn"


@dataclass
class RobustnessResult:
    rows: list[dict]
    out_dir: Path
    wall_time_s: float
    ran: int


def parse_controllers(text: str) -> list[str]:

    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise AfpInputError("--controllers is empty; give e.g. pid,pid-nn")
    for name in names:
        if name not in CONTROLLERS:
            raise AfpInputError(
                f"--controllers: {name!r} is not a controller; use {', '.join(CONTROLLERS)}"
            )
    if len(set(names)) != len(names):
        raise AfpInputError(f"--controllers {text!r} names a controller twice")
    return names


def parse_cases(text: str | None) -> list[str]:
    if not text:
        return list(CASES)
    names = [c.strip() for c in text.split(",") if c.strip()]
    for name in names:
        if name not in CASES:
            raise AfpInputError(f"--cases: {name!r} is not a case; use {', '.join(CASES)}")
    if any(n.endswith("+commission") for n in names) and COMMISSIONED_NOMINAL not in names:
        names.insert(0, COMMISSIONED_NOMINAL)  # the commissioned cases' ratios need it
    if "nominal" not in names:
        names.insert(0, "nominal")  # the ratios need it
    return list(dict.fromkeys(names))


def reference_case(case: str, cases) -> str:
    """The case a case's ratios are taken to: nominal+commission for another commissioned
    case when the study runs it, else nominal (nominal+commission's own is nominal)."""
    commissioned = case.endswith("+commission") and case != COMMISSIONED_NOMINAL
    if commissioned and COMMISSIONED_NOMINAL in cases:
        return COMMISSIONED_NOMINAL
    return "nominal"


def make_points(scenario, test, controllers, cases, sets=(), duration=None, cell="ideal"):
    """One sweep point per case and controller: the preset (with --set and --duration),
    then the case's fields."""

    flags = {}
    if duration is not None:
        if not (math.isfinite(duration) and duration >= 0):
            raise AfpInputError(f"--duration {duration} must be a number of seconds ≥ 0")
        flags["scenario.duration"] = float(duration)
    points = []
    for controller in controllers:
        base = resolve_config(scenario, test, controller, None, flags, sets, cell=cell).config
        for case in cases:
            config = with_values(base, CASES[case][1], f"case {case}")
            values = {"case": case, "controller": controller}
            points.append(make_point(values, config, f"case {case}, {controller}"))
    return points


def _number(value) -> float:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, int | float):
        return float(value)
    return float("nan")


def table_rows(points, summaries) -> list[dict]:
    """One row per point: case, controller, run, error, the metrics and their ratios to
    the same controller's run of the case's reference (`reference_case`, in `ratio_to`)."""
    by = {(p.values["case"], p.values["controller"]): summaries[p.run_id] for p in points}
    cases = {p.values["case"] for p in points}
    rows = []
    for p in points:
        s = summaries[p.run_id]
        row = {**p.values, "run": p.run_id, "error": s.get("error", "")}
        row["ratio_to"] = reference_case(p.values["case"], cases)
        ref = by.get((row["ratio_to"], p.values["controller"]), {})
        for key, _, _, _, has_ratio in METRICS:
            row[key] = s.get(key, "")
            if has_ratio:
                a, b = _number(s.get(key)), _number(ref.get(key))
                row[f"{key}_ratio"] = a / b if b and math.isfinite(a) and math.isfinite(b) else ""
        for key in (
            "force_mean_n",
            "sensor_force_mean_n",
            "pre_course_peak_n",
            "landing_overshoot_max_pct",
            "first_contact_s",
        ):
            row[key] = s.get(key, "")
        row["wall_time_s"] = s.get("wall_time_s", "")
        rows.append(row)
    return rows


def write_csv(rows: list[dict], path: Path) -> None:
    columns = list(rows[0]) if rows else []
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow(row)


def _fmt(value, scale=1.0) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    v = _number(value)
    if not math.isfinite(v):
        return "–"
    return f"{v * scale:.3g}"


def bar_lines(rows: list[dict]) -> list[str]:
    """The bar of PID+NN per case: path and force RMSE ≤ 1.5× its reference run (nominal,
    or nominal+commission for a commissioned case), no contact loss, no divergence. One
    line per case, 'holds' or what breaks it."""
    lines = []
    for row in rows:
        if row["controller"] != BAR_CONTROLLER or row["case"] == "nominal":
            continue
        if row["error"]:
            lines.append(f"- {row['case']}: **failed to run**: {row['error']}")
            continue
        broken = []
        for key, name in (("rmse_xyz_m", "path"), ("force_rmse_pct", "force")):
            r = _number(row.get(f"{key}_ratio"))
            if not math.isfinite(r):
                broken.append(f"{name} RMSE not measured (no contact phase here or nominally)")
            elif r > BAR_RATIO:
                broken.append(f"{name} RMSE {_fmt(r)}× {row.get('ratio_to', 'nominal')}")
        if _number(row.get("contact_losses")) > 0:
            broken.append(f"{int(_number(row['contact_losses']))} contact losses")
        if row.get("nn_diverged") is True:
            broken.append("NN diverged")
        lines.append(
            f"- {row['case']}: " + ("holds" if not broken else "**breaks**: " + ", ".join(broken))
        )
    return lines


def write_markdown(rows: list[dict], path: Path, header: str) -> None:
    cols = " | ".join(
        f"{name} ({unit})" + (" (× reference)" if ratio else "") if unit else name
        for _, name, _, unit, ratio in METRICS
    )
    lines = [header, "", f"| case | controller | {cols} |", "|---" * (2 + len(METRICS)) + "|"]
    for row in rows:
        cells = []
        for key, _, scale, _, has_ratio in METRICS:
            if row["error"]:
                cells.append("error")
                continue
            text = _fmt(row.get(key), scale)
            if has_ratio and row["case"] != "nominal":
                text += f" ({_fmt(row.get(f'{key}_ratio'))}×)"
            cells.append(text)
        lines.append(f"| {row['case']} | {row['controller']} | " + " | ".join(cells) + " |")
    bars = bar_lines(rows)
    if bars:
        lines += [
            "",
            f"Bar ({BAR_CONTROLLER}): path and contact-force RMSE ≤ {BAR_RATIO}× its reference "
            f"run (nominal; {COMMISSIONED_NOMINAL} for the other commissioned cases), no "
            "contact loss, no divergence:",
            "",
            *bars,
        ]
    lines += ["", "Cases:", ""]
    lines += [f"- {name}: {CASES[name][0]}" for name in dict.fromkeys(r["case"] for r in rows)]
    path.write_text("\n".join(lines) + "\n")


def write_figure(rows: list[dict], path: Path, title: str) -> None:
    """Ratio to its reference (nominal; nominal+commission for a commissioned case) of
    path and contact-force RMSE per case, controllers side by side (log scale; the 1.5×
    bar dashed)."""

    matplotlib.use("Agg")

    cases = [c for c in dict.fromkeys(r["case"] for r in rows) if c != "nominal"]
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    by = {(r["case"], r["controller"]): r for r in rows}
    fig, axes = plt.subplots(2, 1, figsize=(max(8, 1.0 * len(cases) + 3), 7), sharex=True)
    width = 0.8 / max(1, len(controllers))
    x = np.arange(len(cases))
    for ax, (key, label) in zip(
        axes, (("rmse_xyz_m", "path RMSE"), ("force_rmse_pct", "contact force RMSE")), strict=True
    ):
        for k, controller in enumerate(controllers):
            values = [_number(by.get((c, controller), {}).get(f"{key}_ratio", "")) for c in cases]
            at = x + (k - (len(controllers) - 1) / 2) * width
            ax.bar(at, values, width, label=controller)
            for xi, v in zip(at, values, strict=True):  # a run without a contact phase
                if not np.isfinite(v):
                    ax.text(
                        xi, 1.0, "no contact", rotation=90, ha="center", va="bottom", fontsize=7
                    )
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhline(BAR_RATIO, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_ylabel(f"{label}\n× reference")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(ncol=len(controllers), fontsize=8, loc="upper left")
    axes[0].set_title(title)
    axes[1].set_xticks(x, cases, rotation=30, ha="right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robustness(
    out: str | Path,
    scenario: str | None = "II",
    test: int | None = 3,
    controllers=DEFAULT_CONTROLLERS,
    cases=None,
    sets=(),
    duration: float | None = STUDY_DURATION_S,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
    allow_empty: bool = False,
    cell: str = "ideal",
) -> RobustnessResult:
    """Runs the study and writes robustness.csv, robustness.md and robustness.png; `cell`
    "real" runs every case on the real cell (sim.presets.CELLS)."""

    check_workers(workers)
    cases = list(cases) if cases else list(CASES)
    points = make_points(scenario, test, list(controllers), cases, sets, duration, cell)
    out = Path(out)
    t0 = time.perf_counter()
    with make_executor(workers, scheduler) as executor:
        summaries, ran = run_points(
            points,
            out,
            executor,
            keep_logs=False,
            progress=progress,
            name="robustness",
            allow_empty=allow_empty,
        )
    wall = time.perf_counter() - t0
    rows = table_rows(points, summaries)
    write_csv(rows, out / "robustness.csv")
    c = points[0].config.scenario
    label = preset_label(c.name, c.test, "").rstrip(", ")
    length = (
        f"{c.duration:g} s simulated each" if c.duration > 0 else "the approach and one pass each"
    )
    header = (
        f"# Robustness study: {label}\n\n{len(points)} runs ({length}; {ran} run now, "
        f"{wall / 60:.1f} min wall). Each value, in brackets its ratio to the same "
        f"controller's nominal run ({COMMISSIONED_NOMINAL}'s for another commissioned case)."
    )
    if sets:
        header += " Overrides of every run: " + ", ".join(f"`{s}`" for s in sets) + "."
    write_markdown(rows, out / "robustness.md", header)
    write_figure(rows, out / "robustness.png", f"Robustness, {label}: degradation per case")
    (out / "robustness_meta.json").write_text(
        json.dumps({"wall_time_s": wall, "runs": len(points), "ran": ran}, indent=2) + "\n"
    )
    return RobustnessResult(rows=rows, out_dir=out, wall_time_s=wall, ran=ran)
