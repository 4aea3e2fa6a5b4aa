"""What a run's summary may not hide: the sanity guard every command reads.

    warnings, measured = check_run(summary)

Each finding is one line for the summary (`warnings`) and the terminal:

* the roller never touched the part on a course (no contact phase): the contact metrics
  are NaN, the run measured nothing it claims;
* a negative mean contact force (the part pulling the roller: a skin whose normals face
  away from the tool, a contact model turned inside out);
* non-finite results (a diverged simulation);
* a course planned but never reached (the run ended first), or reached without contact;
* a contact phase too short for its figures to mean much: the landing (its overshoot
  and settling take about 1–2 s here) then dominates the force RMSE.

`measured` is False for the first three: `afp-drake simulate` then exits non-zero (unless
`--allow-empty`), and a sweep or study records the point as failed.
"""

from __future__ import annotations

import math

#: A contact phase shorter than this (s) is mostly landing: the figures are said to be so.
SHORT_CONTACT_S = 5.0


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def check_run(summary: dict) -> tuple[list[str], bool]:
    """(warnings, measured) of a run's summary (see the module's docstring)."""
    fatal, notes = [], []
    contact_s = _number(summary.get("contact_phase_s"))
    if not contact_s > 0:
        ended = _number(summary.get("sim_time_s"))
        fatal.append(
            f"no contact phase: the roller never touched the part on a course in the "
            f"{ended:g} s run, so the path and force metrics are NaN (a longer --duration, "
            "or --duration 0 for the approach and one pass)"
        )
    mean = _number(summary.get("force_mean_n"))
    if mean < 0:
        fatal.append(
            f"the mean contact force is {mean:.3g} N, negative: the part pulls the roller "
            "(a skin whose normals face away from the tool?)"
        )
    if summary.get("all_finite") is False:
        fatal.append("the run's signals are not all finite: it diverged")
    for row in summary.get("per_course", []):
        name = row["course"] + (f" ({row['alias']})" if row.get("alias") else "")
        if row.get("reached") is False:
            notes.append(f"course {name} was never reached: the run ended before it")
        elif not row.get("contact", True):
            notes.append(f"course {name} was reached but never touched")
    if contact_s > 0 and contact_s < SHORT_CONTACT_S:
        notes.append(
            f"the contact phase lasted {contact_s:.2g} s, under {SHORT_CONTACT_S:g} s: the "
            "landing dominates its figures (force RMSE above all); run the whole pass "
            "(--duration 0) to judge the controller"
        )
    return fatal + notes, not fatal
