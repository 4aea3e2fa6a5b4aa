"""The paper's claims, one by one, beside what `afp-drake reproduce` measures.

`claims(rows)` turns the reproduce runs' summaries (summaries.json) into one row per
quantitative or checkable statement of the paper: where it says it, its words (short),
its number, ours, the unit, the ratio ours / paper, and a verdict:

* **met**: our number is within the paper's statement, by the rule its row names (an
  achievement: ours at least as good, ≤ for an error, ≥ for a reduction; a figure of the
  PID baseline: within a factor 1.5 either way; a relative change: the same sign and
  within a factor 1.5; a qualitative word: within the reading given in the row);
* **not met**: it is not;
* **not comparable**: the statement gives nothing to compare a number with (or the run
  is missing), said why.

Nothing here is typed in: every "ours" is read from a summary, so the table is the
runs'. `write_claims` writes DIR/claims.md and DIR/claims.csv; `afp-drake claims --from DIR
[--doc docs/results.md]` rewrites them (and the table of docs/results.md) from
DIR/summaries.json.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from afp_drake.studies.claims_table import (
    FIELDS,
    ClaimTable,
    as_number,
    at_least,
    at_most,
    claims_markdown,
    find_run,
    fmt,
    same_change,
    within_factor,
)

#: Readings of the paper's qualitative words (stated in the rows that use them).
MINIMAL_OVERSHOOT_PCT = 5.0  # "minimal overshoot" of the position
SLIGHT_FORCE_OVERSHOOT_PCT = 10.0  # "a slight overshoot" of the force
NEAR_90_DEG = 1.0  # φ "remaining around π/2": RMS deviation within 1°


def _settling_rows(t: ClaimTable, where: str) -> None:
    for controller, start in (
        (
            "pid-nn",
            "our start: q_d holds 20 mm above the course, descends, touches down and lands",
        ),
        ("pid-nn-paper-start", "the paper's start: q_d on the course from t = 0 (T1 only)"),
    ):
        r = find_run(t.runs, "I", 1, controller)
        if r is None:
            continue
        axes = [as_number(x) for x in r.get("settling_axis_s", [math.nan] * 3)]
        worst = max(axes) if all(math.isfinite(a) for a in axes) else math.nan
        t.add(
            f"I.settling.axis.{controller}",
            where,
            "settling time nearly identical for each axis, less than 0.1 s "
            f"(per axis, from t = 0; {start})",
            0.1,
            worst,
            "s",
            at_most(worst, 0.1),
            "the paper's reading: x, y, z each within max(2 % of its initial error, 0.25 mm); "
            f"x, y, z = {', '.join(fmt(a, 3) for a in axes)} s (null: not settled)",
            ours_text=f"{fmt(worst, 3)} (max of x, y, z)",
        )


def _scenario_one(t: ClaimTable) -> None:
    where = "§5.1, Fig. 11"
    _settling_rows(t, where)
    r = find_run(t.runs, "I", 1, "pid-nn")
    if r is None:
        t.missing("I", where, "Scenario I claims", "–", "–", "Scenario I PID+NN")
        return
    ours = as_number(r.get("settling_time_s"))
    t.add(
        "I.settling.norm",
        where,
        "the same, our definition (‖e‖ within max(2 % of ‖e₀‖, 0.25 mm))",
        0.1,
        ours,
        "s",
        at_most(ours, 0.1),
        "the error's norm instead of each axis; same band and window",
    )
    for run, start in (
        (r, "our start"),
        (find_run(t.runs, "I", 1, "pid-nn-paper-start"), "the paper's start, T1"),
    ):
        if run is None:
            continue
        over = [as_number(x) for x in run.get("overshoot_axis_pct", [math.nan] * 3)]
        finite = [o for o in over if math.isfinite(o)]
        worst_over = max(finite) if finite else math.nan
        t.add(
            f"I.overshoot.{run['controller']}",
            where,
            f"minimal overshoot (of the position, per axis; {start})",
            f"minimal (read: ≤ {MINIMAL_OVERSHOOT_PCT:g} %)",
            worst_over,
            "% of the initial error",
            at_most(worst_over, MINIMAL_OVERSHOOT_PCT),
            "axes that start with an error (> 0.25 mm): "
            + ", ".join(
                f"{a} {fmt(o, 3)}" for a, o in zip("xyz", over, strict=True) if math.isfinite(o)
            )
            + (
                "; q_d first goes to the stand-off (20 mm along the normal) "
                "from a start 4.4 mm above along z"
                if run is r
                else ""
            ),
        )
    courses = [c for c in r.get("per_course", []) if c.get("contact")]
    worst_f = max((as_number(c["force_rmse_pct"]) for c in courses), default=math.nan)
    t.add(
        "I.force",
        "abstract, §5.1",
        "force error below 5 % RMSE on T1–T6",
        5.0,
        worst_f,
        "% of f_d",
        at_most(worst_f, 5.0) if len(courses) == 6 else ("not met", "≤ paper"),
        f"worst of the {len(courses)} courses touched (contact force from ContactResults); "
        "per course: "
        + ", ".join(f"{c['course']} {fmt(as_number(c['force_rmse_pct']), 3)}" for c in courses),
    )
    worst_p = max((as_number(c["rmse_xyz_m"]) * 1e3 for c in courses), default=math.nan)
    t.add(
        "I.path",
        "abstract, §5.1",
        "tracking error below 5 % RMSE on T1–T6",
        "5 % (of no stated reference)",
        worst_p,
        "mm",
        "not comparable",
        "the paper does not say 5 % of what for a path error; ours is the worst course's "
        "contact-phase RMSE_xyz (eq. 60) in mm",
    )
    phi = as_number(r.get("phi_rms_deg"))
    t.add(
        "I.phi",
        "§5.1, Fig. 14",
        "φ remains around π/2 throughout the trajectory",
        f"≈ 90° (read: RMS deviation ≤ {NEAR_90_DEG:g}°)",
        phi,
        "° RMS from 90°",
        at_most(phi, NEAR_90_DEG),
        "contact phase, tool axis against the planned surface normal",
    )
    for run, start in (
        (r, "T1–T6, our start"),
        (find_run(t.runs, "I", 1, "pid-nn-paper-start"), "T1, the paper's start"),
    ):
        if run is None:
            continue
        f_over = as_number(run.get("force_overshoot_pct"))
        t.add(
            f"I.force.overshoot.{run['controller']}",
            "§5.1, Fig. 14",
            f"a slight force overshoot at the start, then 10 N held ({start})",
            f"slight (read: ≤ {SLIGHT_FORCE_OVERSHOOT_PCT:g} %)",
            f_over,
            "% of f_d, max(f − f_d)",
            at_most(f_over, SLIGHT_FORCE_OVERSHOOT_PCT),
            "largest contact force over f_d in the contact phase (mean "
            f"{fmt(as_number(run.get('force_mean_n')), 4)} N)"
            + ("; each of the six landings counts" if run is r else ""),
        )


def _pid_baseline(t: ClaimTable) -> None:
    where = "§5.3, Fig. 25"
    r1 = find_run(t.runs, "II", 1, "pid")
    r3 = find_run(t.runs, "II", 3, "pid")
    if r1 is None:
        t.missing("II.pid.t1", where, "PID without perturbation: 2.11 cm", 21.1, "mm", "II T1 PID")
        return
    for key, label, why in (
        (
            "rmse_xyz_all_m",
            "whole run",
            f"eq. 60 over every sample of one pass ({as_number(r1.get('sim_time_s')):.0f} s "
            "simulated; the paper's run is 200 s): the 167 mm initial approach weighs in",
        ),
        (
            "rmse_xyz_m",
            "contact phase",
            "our headline: from the first contact on; the paper's gains on this plant's "
            "soft PID (reflected rotor inertias, gravity compensated)",
        ),
    ):
        ours = as_number(r1.get(key)) * 1e3
        t.add(
            f"II.pid.t1.{label.split()[0]}",
            where,
            f"PID, Test 1 (no perturbation): 2.11 cm off the reference ({label})",
            21.1,
            ours,
            "mm",
            within_factor(ours, 21.1),
            why,
        )
    if r3 is None:
        return
    for key, label in (("rmse_xyz_all_m", "whole run"), ("rmse_xyz_m", "contact phase")):
        ours = 100.0 * (as_number(r3.get(key)) / as_number(r1.get(key)) - 1.0)
        t.add(
            f"II.pid.t3.{label.split()[0]}",
            where,
            f"PID error up to +63 % with the perturbation (Test 3 against Test 1, {label})",
            63.0,
            ours,
            "% change",
            same_change(ours, 63.0),
            "the 5 N wrench pushes the roller along x and z; the paper's PID has no "
            "integral action to speak of (K_i = 0.5), nor has ours",
        )


def _pid_nn(t: ClaimTable) -> None:
    where = "§5.3, Fig. 25"
    r = {k: find_run(t.runs, "II", k, "pid-nn") for k in (1, 2, 3)}
    if r[1] is None:
        t.missing("II.nn.t1", where, "PID+NN without: 0.02573 cm", 0.2573, "mm", "II T1 PID+NN")
        return
    ours = as_number(r[1]["rmse_xyz_m"]) * 1e3
    t.add(
        "II.nn.t1",
        where,
        "PID+NN, Test 1: 0.02573 cm off the reference",
        0.2573,
        ours,
        "mm",
        at_most(ours, 0.2573),
        "contact phase (the paper's figure cannot include the approach: a 167 mm start alone "
        f"would give more); whole run: {fmt(as_number(r[1]['rmse_xyz_all_m']) * 1e3, 4)} mm",
    )
    if r[2] is not None:
        change = 100.0 * (as_number(r[2]["rmse_xyz_m"]) / as_number(r[1]["rmse_xyz_m"]) - 1.0)
        t.add(
            "II.nn.t2",
            where,
            "PID+NN with 1 N: the error about 5 % below its Test 1",
            -5.0,
            change,
            "% change",
            same_change(change, -5.0),
            "the 1 N wrench acts on the arm side of the F/T sensor and the force loop rejects "
            "it; nothing here makes a disturbance lower the path error",
        )
    r3p = find_run(t.runs, "II", 3, "pid")
    if r[3] is not None and r3p is not None:
        cut = 100.0 * (1.0 - as_number(r[3]["rmse_xyz_m"]) / as_number(r3p["rmse_xyz_m"]))
        t.add(
            "II.nn.t3",
            where,
            "PID+NN with 5 N: RMSE up to 96 % below the PID's",
            96.0,
            cut,
            "% below PID",
            at_least(cut, 96.0),
            "contact phase, both with the paper's joint PID gains; against the tuned PID/PI "
            "baseline see the next row",
        )
    tuned, tuned_nn = (
        find_run(t.runs, "II", 3, "pid-tuned"),
        find_run(t.runs, "II", 3, "pid-tuned-nn"),
    )
    if tuned is not None and tuned_nn is not None:
        cut = 100.0 * (1.0 - as_number(tuned_nn["rmse_xyz_m"]) / as_number(tuned["rmse_xyz_m"]))
        t.add(
            "II.nn.t3.tuned",
            "(ours, not the paper's)",
            "the same against a tuned PID/PI (joint K_i 5, K_p twice the paper's), NN on top",
            96.0,
            cut,
            "% below PID",
            at_least(cut, 96.0),
            "the paper compares with its own gains only; this is the baseline a control "
            "engineer would tune",
        )
    touched = [x for x in r.values() if x is not None]
    worst_f = max(as_number(x["force_rmse_pct"]) for x in touched)
    t.add(
        "II.force",
        "abstract, §5.3",
        "force error below 5 % RMSE (PID+NN, Tests 1–3)",
        5.0,
        worst_f,
        "% of f_d",
        at_most(worst_f, 5.0),
        "worst of Tests 1–3, contact force from ContactResults; F/T reading: "
        + ", ".join(fmt(as_number(x.get("sensor_force_rmse_pct")), 3) for x in touched)
        + " %",
    )
    worst_p = max(as_number(x["rmse_xyz_m"]) * 1e3 for x in touched)
    t.add(
        "II.path",
        "abstract, §5.3",
        "tracking error below 5 % RMSE (PID+NN)",
        "5 % (of no stated reference)",
        worst_p,
        "mm",
        "not comparable",
        "no reference for a path error in percent; ours: worst contact-phase RMSE_xyz",
    )


def _more_scenario_two(t: ClaimTable) -> None:
    """The paper's other checkable statements of §5.1–5.3."""
    for scenario, test, paper_mm, where in (
        ("I", 1, 4.357, "§5.1"),
        ("II", 1, 167.486, "§5.2"),
    ):
        r = find_run(t.runs, scenario, test, "pid-nn")
        if r is None:
            continue
        ours = as_number(r.get("initial_error_m")) * 1e3
        t.add(
            f"{scenario}.initial_error",
            where,
            f"Scenario {scenario}: the robot starts with an initial position error of "
            f"{paper_mm:g} mm",
            paper_mm,
            ours,
            "mm",
            ("met" if abs(ours - paper_mm) <= 1e-3 else "not met", "same to 1 µm"),
            "the start is placed at the paper's offset from our T1 (docs/design.md §5.2)",
        )
    pid, nn = find_run(t.runs, "II", 1, "pid"), find_run(t.runs, "II", 1, "pid-nn")
    if pid is not None and nn is not None:
        ours = as_number(nn["force_rmse_pct"]) / as_number(pid["force_rmse_pct"])
        t.add(
            "II.t1.force_regulated",
            "§5.2, Fig. 18",
            "Test 1: the contact force is much better regulated to 10 N by PI+NN than by PI",
            "much better (read: NN's RMSE ≤ ½ the PI's)",
            ours,
            "NN / PI force RMSE",
            ("met" if math.isfinite(ours) and ours <= 0.5 else "not met", "reading"),
            f"{fmt(as_number(nn['force_rmse_pct']), 3)} % against "
            f"{fmt(as_number(pid['force_rmse_pct']), 3)} % of f_d",
        )
    p1, p2 = find_run(t.runs, "II", 1, "pid"), find_run(t.runs, "II", 2, "pid")
    if p1 is not None and p2 is not None:
        ours = 100.0 * (as_number(p2["rmse_xyz_m"]) / as_number(p1["rmse_xyz_m"]) - 1.0)
        t.add(
            "II.t2.pid_deviates",
            "§5.2, Fig. 19",
            "Test 2: with the classical PID the trajectory largely deviates once the 1 N "
            "disturbance occurs",
            "largely (read: ≥ +25 % over Test 1)",
            ours,
            "% change, contact phase",
            ("met" if math.isfinite(ours) and ours >= 25.0 else "not met", "reading"),
            f"{fmt(as_number(p1['rmse_xyz_m']) * 1e3, 4)} → "
            f"{fmt(as_number(p2['rmse_xyz_m']) * 1e3, 4)} mm"
            " (Test 3's 5 N: see the +63 % row)",
        )
    tests = [
        (find_run(t.runs, "II", k, "pid"), find_run(t.runs, "II", k, "pid-nn")) for k in (1, 2, 3)
    ]
    if all(a is not None and b is not None for a, b in tests):
        wins = sum(as_number(b["rmse_xyz_m"]) < as_number(a["rmse_xyz_m"]) for a, b in tests)
        t.add(
            "II.nn_beats_pid",
            "§5.3, Fig. 25",
            "the proposed controller outperforms the PID in each of the three tests",
            "3 of 3",
            float(wins),
            "tests",
            ("met" if wins == 3 else "not met", "≥ paper"),
            "contact-phase RMSE_xyz, PID+NN against PID with the paper's joint gains",
            ours_text=f"{wins} of 3",
        )


def _paper_literal(t: ClaimTable) -> None:
    r = find_run(t.runs, "II", 1, "pid-nn-paper-literal")
    if r is None:
        t.missing("II.literal", "§3.1, §5.1", "the paper's controller", "–", "mm", "paper-literal")
        return
    ours = as_number(r["rmse_xyz_m"]) * 1e3
    t.add(
        "II.literal.path",
        "§3.1, §5.1 (gains), §5.3",
        "the paper's controller as written (selection over joints, PI 90/60 and 0.2, "
        "α = β = 0.5; our touch-down, NN output gain 10 and error clip kept), Test 1: "
        "0.02573 cm",
        0.2573,
        ours,
        "mm",
        at_most(ours, 0.2573),
        f"force RMSE {fmt(as_number(r['force_rmse_pct']), 3)} % of f_d, peak "
        f"{fmt(as_number(r.get('force_peak_n')), 3)} N, contact losses {r.get('contact_losses')}, "
        f"NN diverged: {r.get('nn_diverged')}; docs/design.md §3 says why we use the task-"
        "frame selection and other gains",
    )
    force = as_number(r["force_rmse_pct"])
    t.add(
        "II.literal.force",
        "§3.1, §5.1, §5.3",
        "the same controller: force error below 5 % RMSE",
        5.0,
        force,
        "% of f_d",
        at_most(force, 5.0),
        "the paper's K_pf, K_if act per joint on the force error (joint-mode selection); "
        "docs/design.md §3 says why the default is the task-frame selection",
    )


def _theorem_one(t: ClaimTable) -> None:
    """Theorem 1 covers its own adaptation law (eqs. 51–52, update_rule: lyapunov); the BP
    law the paper simulates is reported beside it, not judged by the theorem."""
    for controller, rule in (("pid-nn", "backprop"), ("pid-nn-lyapunov", "Lyapunov")):
        theorems_law = rule == "Lyapunov"
        runs = [
            x for x in (find_run(t.runs, "II", k, controller) for k in (1, 2, 3)) if x is not None
        ]
        if not runs:
            continue
        norms = [
            as_number(x.get(f"{net}_weight_norm_max"))
            for x in runs
            for net in ("nn_position", "nn_force")
        ]
        diverged = any(bool(x.get("nn_diverged")) for x in runs)
        worst = max(norms) if norms else math.nan
        tests = ", ".join(str(x["test"]) for x in runs)
        t.add(
            f"thm1.bounded.{rule.lower()}",
            "§3.4, Theorem 1",
            f"the weights stay bounded ({rule} rule, Scenario II Test {tests})",
            "bounded",
            worst,
            "largest ‖W‖ over the run",
            (
                ("met" if math.isfinite(worst) and not diverged else "not met"),
                "reading: no guard trip",
            )
            if theorems_law
            else "not comparable",
            (
                "NN divergence guard tripped"
                if diverged
                else "no channel tripped its divergence guard (‖w‖ ≤ 100)"
            )
            + ("" if theorems_law else "; the theorem is about eqs. 51–52, not this BP law"),
        )
        settled = [as_number(x.get("settling_time_s")) for x in runs]
        ratio = [as_number(x["rmse_xyz_m"]) / as_number(x["initial_error_m"]) for x in runs]
        ok = all(math.isfinite(s) for s in settled) and not diverged
        t.add(
            f"thm1.decay.{rule.lower()}",
            "§3.4, Theorem 1",
            f"the closed loop's error converges ({rule} rule)",
            "→ 0",
            max(ratio),
            "contact RMSE / initial error",
            (("met" if ok else "not met"), "reading: settles, no divergence")
            if theorems_law
            else "not comparable",
            "settled (s): "
            + ", ".join(fmt(s, 3) for s in settled)
            + ("" if theorems_law else "; the theorem is about eqs. 51–52, not this BP law"),
        )


def claims(rows: list[dict]) -> list[dict]:
    """One row per claim of the paper, from the reproduce runs' summaries."""
    t = ClaimTable(rows)
    _scenario_one(t)
    _pid_baseline(t)
    _pid_nn(t)
    _more_scenario_two(t)
    _paper_literal(t)
    _theorem_one(t)
    return t.out


def write_claims(rows: list[dict], out: str | Path) -> list[dict]:
    out = Path(out)
    table = claims(rows)
    (out / "claims.md").write_text(claims_markdown(table))
    with open(out / "claims.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=[*FIELDS, "ours_value"], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(table)
    return table
