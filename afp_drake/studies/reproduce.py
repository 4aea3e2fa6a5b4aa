"""`afp-drake reproduce`: the paper's experiments end to end (docs/design.md §5–7).

Scenario II, tests 1-3, PID/PI against PID/PI + NN with the same gains, the paper's and
the tuned baseline's (controller presets pid, pid-nn, pid-tuned, pid-tuned-nn), and Scenario I
(T1-T6 in one run) for both controllers. Each run writes its own folder under
DIR/runs/; DIR gets table.md, table.csv, claims.md and claims.csv (each claim of the
paper beside our figure, afp_drake.studies.claims), rmse_bars.png (paper Figure 25) and
compare_test1…3.png (PID/PI and PID/PI + NN on the same axes, Figures 19–24). Five runs
are variants (VARIANTS, and the preset pid-nn-lyapunov for Theorem 1's rule): the paper's
Scenario I start, the paper's controller as written, Theorem 1's rule, PID+NN without the
disturbance observer and without the dynamics feed-forward.
`--jobs N` runs the independent simulations in N processes.
"""

import csv
import json
import sys
from pathlib import Path

from afp_drake.sim.presets import cell_fields, preset
from afp_drake.sim.resolve import with_values
from afp_drake.studies.claims import write_claims
from afp_drake.studies.paper_figures import comparison_figures, rmse_bars
from afp_drake.studies.runner import RunPoint, check_workers, make_executor, make_point, run_points

#: Runs that are not presets, for the paper's claims (claims.md): name → (the preset
#: controller it starts from, the fields it changes).
VARIANTS = {
    # The controller as the paper gives it (docs/design.md §3): the selection over joints,
    # the force PI's diag(90, 90, 60, 60, 60, 60) / 0.2 per joint, α = β = 0.5.
    "pid-nn-paper-literal": (
        "pid-nn",
        {
            "controller.selection_mode": "joint",
            "controller.force_pi.kp": [90.0, 90.0, 60.0, 60.0, 60.0, 60.0],
            "controller.force_pi.ki": [0.2] * 6,
            "controller.nn_position.learning_rate": 0.5,
            "controller.nn_force.learning_rate": [0.5] * 6,
            "controller.nn_force.output_gain": [10.0] * 6,
            "controller.nn_force.error_clip": [2.0] * 6,
            "controller.disturbance_observer": False,
            "controller.dynamics_feedforward": False,
        },
    ),
    # pid-nn without the disturbance observer (docs/design.md §3.13): what the observer adds.
    "pid-nn-no-observer": ("pid-nn", {"controller.disturbance_observer": False}),
    # pid-nn without the dynamics feed-forward (docs/design.md §3.13): what it adds.
    "pid-nn-no-feedforward": ("pid-nn", {"controller.dynamics_feedforward": False}),
    # Scenario I with the paper's start: q_d on the course from t = 0 (no touch-down from a
    # stand-off), first course only (its settling is the claim).
    "pid-nn-paper-start": (
        "pid-nn",
        {"trajectory.touchdown_standoff": 0.0, "scenario.courses": ["T1"]},
    ),
}
# Theorem 1's update law (docs/design.md §3.7) in both nets, the rest as pid-nn, is the
# controller preset `pid-nn-lyapunov` (its tuned constants: config.LYAPUNOV_NN).

#: (scenario, test, controller or variant) of every run, in table order.
RUNS = tuple(
    [
        ("II", test, ctrl)
        for test in (1, 2, 3)
        for ctrl in ("pid", "pid-nn", "pid-tuned", "pid-tuned-nn")
    ]
    + [("I", 1, ctrl) for ctrl in ("pid", "pid-nn")]
    + [("I", 1, "pid-nn-paper-start")]
    + [("II", 1, "pid-nn-paper-literal"), ("II", 3, "pid-nn-lyapunov")]
    + [("II", 3, "pid-nn-no-observer"), ("II", 3, "pid-nn-no-feedforward")]
)


def run_config(scenario: str, test: int, controller: str, cell: str = "ideal"):
    """The configuration of one reproduce run: a preset, or a VARIANTS entry over one, on
    the cell `cell` (sim.presets.CELLS)."""
    config = preset(
        scenario, test, VARIANTS[controller][0] if controller in VARIANTS else controller
    )
    config = with_values(config, cell_fields(cell), f"--cell {cell}")
    if controller not in VARIANTS:
        return config
    return with_values(config, VARIANTS[controller][1], f"reproduce {controller}")


def run_name(scenario: str, test: int, controller: str) -> str:
    return (
        f"scenario{scenario}_test{test}_{controller}"
        if scenario == "II"
        else (f"scenario{scenario}_{controller}")
    )


def make_points(duration: float = 0.0, cell: str = "ideal") -> list[RunPoint]:
    """One point per run of RUNS, its folder named after it (`run_name`)."""
    points = []
    for scenario, test, controller in RUNS:
        config = run_config(scenario, test, controller, cell)
        if duration:
            config.scenario.duration = duration
        name = run_name(scenario, test, controller)
        points.append(make_point({"run": name}, config, f"reproduce {name}", run_id=name))
    return points


def reproduce(
    out_dir: str | Path,
    jobs: int = 1,
    duration: float = 0.0,
    scheduler: str | None = None,
    cell: str = "ideal",
) -> list[dict]:
    """Runs RUNS (in `jobs` local processes, or on the Dask `scheduler`) into out_dir/runs/
    and writes the tables, the claims and the paper's figures. Returns one row (the run's
    summary) per run."""
    check_workers(jobs, "--jobs")
    out = Path(out_dir)
    points = make_points(duration, cell)
    where = f"on {scheduler}" if scheduler else f"with {jobs} process(es)"
    print(f"reproduce: {len(points)} runs {where}", file=sys.stderr)
    with make_executor(jobs, scheduler, kind="local") as executor:
        summaries, _ = run_points(
            points, out, executor, keep_logs=True, name="reproduce", figures=True, resume=False
        )
    rows = []
    for (scenario, test, controller), point in zip(RUNS, points, strict=True):
        row = summaries[point.run_id]
        row.update(
            scenario=scenario,
            test=test,
            controller=controller,
            folder=str(out / "runs" / point.run_id),
        )
        rows.append(row)
    write_tables(rows, out)
    write_claims(rows, out)
    rmse_bars([r for r in rows if "rmse_xyz_m" in r], out / "rmse_bars.png")
    comparison_figures(rows, out)
    return rows


COLUMNS = (
    ("rmse_xyz_m", "RMSE_xyz contact (mm)", 1e3),
    ("rmse_xyz_all_m", "RMSE_xyz whole run (mm)", 1e3),
    ("force_rmse_pct", "contact force RMSE (% f_d)", 1.0),
    ("force_mean_n", "mean contact force (N)", 1.0),
    ("force_peak_n", "peak contact force (N)", 1.0),
    ("force_overshoot_pct", "overshoot max(f − f_d) (% f_d)", 1.0),
    ("pre_course_peak_n", "peak force before the landing (N)", 1.0),
    ("landing_overshoot_max_pct", "landing overshoot, largest (% f_d)", 1.0),
    ("sensor_force_rmse_pct", "F/T force RMSE (% f_d)", 1.0),
    ("phi_rms_deg", "φ deviation from 90°, RMS (°)", 1.0),
    ("settling_time_s", "settling (s)", 1.0),
    ("torque_saturation_steps", "saturated steps", 1.0),
    ("contact_losses", "contact losses", 1.0),
    ("nn_diverged", "NN diverged", None),
    ("realtime_factor", "realtime factor", 1.0),
)


def _cell(value, scale):
    if value is None:
        return "–"
    if scale is None or isinstance(value, bool):
        return str(value)
    if isinstance(value, float) and value != value:  # NaN
        return "–"
    return f"{value * scale:.4g}"


def write_tables(rows: list[dict], out: Path) -> None:
    header = ["run", *[label for _, label, _ in COLUMNS]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    csv_rows = []
    for r in rows:
        name = (
            f"Scenario II test {r['test']} {r['controller']}"
            if r["scenario"] == "II"
            else f"Scenario I {r['controller']}"
        )
        if r.get("error"):  # did not complete, or measured nothing (sim/sanity.py)
            lines.append(f"| {name} | failed: {r['error']} |" + " |" * (len(COLUMNS) - 1))
            csv_rows.append({"run": name, "error": r["error"]})
            continue
        cells = [_cell(r.get(k), s) for k, _, s in COLUMNS]
        lines.append("| " + " | ".join([name, *cells]) + " |")
        csv_rows.append({"run": name, **{k: r.get(k) for k, _, _ in COLUMNS}})
        for course in r.get("per_course", []) if r["scenario"] == "I" else []:
            if course.get("alias"):  # the paper's label, then the course's name
                course = {**course, "course": f"{course['alias']} ({course['course']})"}
            if not course.get("contact"):
                lines.append(
                    f"| &nbsp;&nbsp;{course['course']} | no contact |" + " |" * (len(COLUMNS) - 1)
                )
                continue
            sub = {
                "rmse_xyz_m": course["rmse_xyz_m"],
                "force_rmse_pct": course["force_rmse_pct"],
                "force_mean_n": course.get("force_mean_n"),
                "force_peak_n": course.get("force_peak_n"),
                "force_overshoot_pct": course.get("force_overshoot_pct"),
                "phi_rms_deg": course["phi_rms_deg"],
                "contact_losses": course["contact_losses"],
            }
            cells = [_cell(sub.get(k), s) if k in sub else "" for k, _, s in COLUMNS]
            lines.append("| " + " | ".join([f"&nbsp;&nbsp;{course['course']}", *cells]) + " |")
            csv_rows.append({"run": f"{name} {course['course']}", **sub})
    (out / "table.md").write_text("\n".join(lines) + "\n")
    keys = ["run", *[k for k, _, _ in COLUMNS], "error"]
    with open(out / "table.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(csv_rows)
    (out / "summaries.json").write_text(json.dumps(rows, indent=2, default=str) + "\n")
