"""The sanity guard: a run that measured nothing it claims says so (summary, terminal, exit
status, a study's failed point), and a short or incomplete one says what it lacks."""

import math

import pytest

from afp_drake.cli import main
from afp_drake.sim.presets import preset
from afp_drake.sim.sanity import SHORT_CONTACT_S, check_run
from afp_drake.studies.runner import SerialExecutor, make_point, run_points, with_verdict

GOOD = {
    "contact_phase_s": 20.0,
    "sim_time_s": 30.0,
    "force_mean_n": 10.0,
    "all_finite": True,
    "per_course": [{"course": "T36", "alias": "T1", "reached": True, "contact": True}],
}


def test_a_sound_run_has_no_warning():
    assert check_run(GOOD) == ([], True)


@pytest.mark.parametrize(
    "change, words",
    [
        ({"contact_phase_s": 0.0, "force_mean_n": math.nan}, "no contact phase"),
        ({"force_mean_n": -46.8}, "mean contact force is -46.8 N, negative"),
        ({"all_finite": False}, "not all finite"),
    ],
)
def test_a_run_that_measured_nothing_is_not_measured(change, words):
    warnings, measured = check_run({**GOOD, **change})
    assert not measured and any(words in w for w in warnings), warnings


@pytest.mark.parametrize(
    "change, words",
    [
        (
            {"per_course": [*GOOD["per_course"], {"course": "T30", "reached": False}]},
            "course T30 was never reached",
        ),
        ({"per_course": [{"course": "T24", "reached": True, "contact": False}]}, "never touched"),
        ({"contact_phase_s": SHORT_CONTACT_S - 0.5}, "the landing dominates"),
    ],
)
def test_an_incomplete_or_short_run_is_measured_with_a_warning(change, words):
    warnings, measured = check_run({**GOOD, **change})
    assert measured and len(warnings) == 1 and words in warnings[0], warnings


def test_the_cli_exits_non_zero_on_a_run_that_never_touched_unless_allowed(tmp_path, capsys):
    args = ["simulate", "--duration", "0.5", "--no-replay", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 3
    err = capsys.readouterr().err
    assert "warning: no contact phase" in err and "measured nothing" in err
    assert (tmp_path / "a" / "summary.json").exists()  # what it has is still written
    assert main([*args, "--out", str(tmp_path / "b"), "--allow-empty"]) == 0
    assert "warning: no contact phase" in capsys.readouterr().err


def test_a_study_point_that_measured_nothing_is_a_failed_point(tmp_path):
    config = preset("II", 3, "pid-nn")
    config.scenario.duration = 0.5  # the approach only: no contact phase
    point = make_point({"scenario.duration": 0.5}, config, "short")
    with SerialExecutor() as executor:
        summaries, ran = run_points([point], tmp_path, executor, progress=False)
    assert ran == 1
    row = summaries[point.run_id]
    assert row["completed"] and row["error"].startswith("measured nothing: no contact phase")
    # resumed, the same verdict
    with SerialExecutor() as executor:
        again, ran = run_points([point], tmp_path, executor, progress=False)
    assert ran == 0 and again[point.run_id]["error"] == row["error"]
    assert with_verdict({"measured": True, "warnings": []}) == {"measured": True, "warnings": []}


def test_the_warnings_say_exactly_what_was_found():
    none = {**GOOD, "contact_phase_s": 0.0, "force_mean_n": math.nan, "sim_time_s": 1.5}
    assert check_run(none)[0] == [
        "no contact phase: the roller never touched the part on a course in the 1.5 s run, so "
        "the path and force metrics are NaN (a longer --duration, or --duration 0 for the "
        "approach and one pass)"
    ]
    assert check_run({**GOOD, "force_mean_n": -2.0})[0] == [
        "the mean contact force is -2 N, negative: the part pulls the roller (a skin whose "
        "normals face away from the tool?)"
    ]
    assert check_run({**GOOD, "all_finite": False})[0] == [
        "the run's signals are not all finite: it diverged"
    ]
    rows = [{"course": "T30", "alias": "T2", "reached": False}, {"course": "T24", "contact": False}]
    assert check_run({**GOOD, "per_course": rows})[0] == [
        "course T30 (T2) was never reached: the run ended before it",
        "course T24 was reached but never touched",
    ]
    assert check_run({**GOOD, "contact_phase_s": 0.5})[0] == [
        "the contact phase lasted 0.5 s, under 5 s: the landing dominates its figures (force "
        "RMSE above all); run the whole pass (--duration 0) to judge the controller"
    ]


@pytest.mark.parametrize(
    "change, warned, measured",
    [
        ({"force_mean_n": 0.0}, False, True),  # not negative
        ({"force_mean_n": 0.5}, False, True),
        ({"contact_phase_s": 0.5}, True, True),  # short, but a contact phase
        ({"contact_phase_s": SHORT_CONTACT_S}, False, True),  # not under the bar
        ({"per_course": [{"course": "T36"}]}, False, True),  # a row without the flags
        ({"per_course": []}, False, True),
    ],
)
def test_the_guards_boundaries(change, warned, measured):
    summary = {**GOOD, **change}
    warnings, ok = check_run(summary)
    assert ok is measured and bool(warnings) is warned
    summary.pop("per_course")
    assert check_run(summary)[1] is measured  # a summary without per_course
