"""A scenario's plan (sim/scenario.py): which courses a run lays and in what order, the
paper's labels, the passes a duration asks for, the run's start and size, and the plan
itself on the bundled blade (planning only, no simulation)."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.plant import add_afp_cell
from afp_drake.cell.press_rig import roller_compression
from afp_drake.errors import AfpInputError
from afp_drake.paths import shapes
from afp_drake.planning.placement import CourseProblem
from afp_drake.planning.reference import CoursePath
from afp_drake.sim import scenario as sn
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values

BLADE = [SimpleNamespace(name=f"T{i:02d}") for i in range(1, 42)]


def _names(config, courses=BLADE):
    return sn.course_names(config, courses)


def test_the_paper_labels_name_the_bundled_blades_courses_in_the_order_given():
    config = preset("I")
    config.scenario.courses = ["T3", "T03", "T1"]
    assert _names(config) == [("T24", "T3"), ("T03", ""), ("T36", "T1")]
    config.scenario.courses = ["T1", "T36"]
    with pytest.raises(AfpInputError) as e:
        _names(config)
    assert str(e.value) == (
        "scenario.courses = ['T1', 'T36'] lays T36 twice (T1-T6 are aliases: T1 is T36, …)"
    )


def test_a_course_the_part_does_not_have_is_named_with_the_ones_it_has():
    config = preset("II")
    config.scenario.courses = ["T42"]
    with pytest.raises(AfpInputError) as e:
        _names(config)
    assert str(e.value) == (
        "scenario.courses: 'T42' is not a course of blade_section.stl; its 41 courses are "
        "T01-T41 (`afp-drake paths` writes them)"
    )


def test_a_paper_label_on_another_part_is_refused_with_why(tmp_path):
    stl = tmp_path / "mine.stl"
    stl.write_text("solid x\nendsolid x\n")
    config = preset("II")
    config.cell.part.stl = str(stl)
    mine = [SimpleNamespace(name=f"T{i:02d}") for i in range(1, 6)]
    with pytest.raises(AfpInputError) as e:
        _names(config, mine)
    assert str(e.value) == (
        "scenario.courses: 'T1' is one of the paper's labels T1-T6 of the bundled blade's "
        f"courses (T1 is T36); {stl} is not the bundled blade: this part's courses are T01-T05"
    )
    part = preset("part")
    part.cell.part.stl = str(stl)
    part.scenario.courses = ["T2"]
    with pytest.raises(AfpInputError, match="T2 is T30\\); a part's run names courses as"):
        _names(part, mine)


def test_a_parts_run_lays_the_middle_two_all_or_those_named_in_its_order():
    part = preset("part")
    five = [SimpleNamespace(name=f"T{i:02d}") for i in range(1, 6)]
    part.scenario.courses = []
    assert _names(part, five) == [("T03", ""), ("T04", "")]
    assert _names(part, five[:4]) == [("T02", ""), ("T03", "")]
    assert _names(part, five[:1]) == [("T01", "")]
    part.scenario.courses = ["all"]
    assert [n for n, _ in _names(part, five)] == ["T01", "T02", "T03", "T04", "T05"]
    part.scenario.courses = ["T05", "T02"]
    assert _names(part, five) == [("T02", ""), ("T05", "")]  # the part's order
    paper = preset("I")
    paper.scenario.courses = ["T05", "T02"]
    assert _names(paper) == [("T05", ""), ("T02", "")]  # as listed


def test_the_message_for_courses_that_cannot_be_laid():
    problems = [
        CourseProblem("T02", 0.1, 0.5, np.array([0.9, 0.0, 0.2]), "out of reach (5.0 mm …)"),
        CourseProblem("T04", 0.0, 0.5, np.array([1.0, 0.0, 0.2]), "collision", lifted=True),
    ]
    text = sn.unreachable_message(problems, 3)
    assert text == (
        "2 of the 3 courses cannot be laid:\n  "
        + problems[0].line()
        + "\n  "
        + problems[1].line()
        + "\n(scenario.skip_unreachable / --skip-unreachable lays the others; --placement "
        "auto or X,Y,Z,YAW_DEG places the part elsewhere)"
    )
    assert "none can be laid at this placement; --placement" in sn.unreachable_message(problems, 2)


def _path(length, name="T01"):
    p = np.c_[np.linspace(0.0, length, 11), np.zeros(11), np.zeros(11)]
    return CoursePath(p, np.tile([0.0, 0.0, 1.0], (11, 1)), name)


def test_a_duration_repeats_the_courses_until_then():
    paths = [_path(0.05, "A"), _path(0.03, "B")]  # 8 s a pass at 10 mm/s
    config = preset()
    config.scenario.duration = 0.0
    assert sn._passes_for_duration(paths, config) is paths
    for duration, passes in ((20.0, 3), (16.0, 2), (16.5, 3), (1.0, 1)):
        config.scenario.duration = duration
        got = sn._passes_for_duration(paths, config)
        assert [p.name for p in got] == ["A", "B"] * passes, duration
    config.trajectory.feed_rate = 0.02  # 4 s a pass
    config.scenario.duration = 16.5
    assert len(sn._passes_for_duration(paths, config)) == 10


def test_where_a_run_ends_and_how_big_it_may_be():
    config = preset()
    traj = SimpleNamespace(end_time=30.0)
    config.scenario.duration = 0.0
    assert sn.run_end_time(config, traj) == 30.0
    config.scenario.duration = 12.0
    assert sn.run_end_time(config, traj) == 12.0
    config.scenario.duration = 40.0
    assert sn.run_end_time(config, traj) == 30.0
    config.scenario.duration = 0.0
    long = SimpleNamespace(end_time=600.4)
    sn._check_run_size(config, SimpleNamespace(end_time=600.0))
    with pytest.raises(AfpInputError) as e:
        sn._check_run_size(config, long)
    assert str(e.value) == (
        "the planned run is 600.4 s, above the 600 s this tool logs in memory; give fewer "
        "courses (scenario.courses) or a shorter duration"
    )
    config.log_period = 2.9e-5
    with pytest.raises(AfpInputError) as e:
        sn._check_run_size(config, traj)
    assert str(e.value).startswith("log_period = 2.9e-05 s over a 30 s run is 1,034,483 log")
    config.log_period = 3e-5
    sn._check_run_size(config, traj)  # 1e6 samples: the most


def test_an_unreachable_start_names_the_course_the_offset_and_the_fix():
    config = preset("II")
    text = sn._start_message(config, "T36", "not reachable (3.0 mm out of reach)")
    assert text == (
        "the run's start, scenario.initial_offset = [0.0, -0.1, 0.134357] m from the start "
        "of course T36: not reachable (3.0 mm out of reach). Start nearer the course (e.g. "
        "--set scenario.initial_offset=[0,0,0.004357], Scenario I's start 4.4 mm above it), "
        "or --set scenario.approach=planned (a planned approach from a reachable start)"
    )
    config.scenario.initial_position = [0.4, 0.1, 0.45]
    config.scenario.courses = ["T03"]
    text = sn._start_message(config, "T03", "why")
    assert text.startswith("the run's start, scenario.initial_position = [0.4, 0.1, 0.45] m: why; ")
    assert "T03 is the bundled blade's course T03, not the paper's T3" in text


def test_a_searched_placement_must_be_resolved_first():
    part = preset("part")
    part.cell.part.stl = "data/blade_section.stl"
    part.cell.part.placement.auto = True
    with pytest.raises(AfpInputError) as e:
        sn.scenario_paths(part)
    assert str(e.value) == (
        "cell.part.placement.auto: the placement is not chosen yet; call "
        "afp_drake.sim.scenario.resolve_placement(config) first"
    )
    fixed = preset("II")
    assert sn.resolve_placement(fixed) == (fixed, None)


def test_a_run_is_prepared_once():
    config = preset("II")
    prepared = sn.prepare_run(config)
    assert prepared.config is config and prepared.placement is None
    assert sn.prepare_run(prepared) is prepared
    assert len(prepared.part_mesh.mesh.faces) > 0
    bad = preset("II")
    bad.controller.f_d = -1.0
    with pytest.raises(AfpInputError, match="controller.f_d"):
        sn.prepare_run(bad)
    assert sn.prepare_run(bad, validated=True).config is bad  # the caller validated


def test_a_part_without_courses_says_where_to_look(monkeypatch):
    config = preset("II")
    monkeypatch.setattr(sn, "part_plan", lambda c: (None, SimpleNamespace(courses=[])))
    with pytest.raises(AfpInputError) as e:
        sn.part_courses(config)
    path = sn.part_stl_path(config.cell.part)
    assert str(e.value) == (
        f"{path}: no course could be laid on this part (see `afp-drake paths {path} --out "
        "DIR` for what was cut and dropped)"
    )


def _cell(config):
    return add_afp_cell(DiagramBuilder(), config.cell)


def test_the_paper_plan_starts_at_its_initial_error_from_the_course():
    config = preset("II", 3, "pid-nn")
    plan = sn.plan_scenario(_cell(config), config)
    assert [p.name for p in plan.paths] == ["T36"] and plan.aliases == {"T36": "T1"}
    assert plan.skipped == [] and plan.motion_clearance
    p0 = plan.paths[0].at(0.0)[0]
    np.testing.assert_allclose(plan.X_WC0.translation(), p0 + [0.0, -0.10, 0.134357])
    assert plan.initial_error_m == pytest.approx(0.167487, abs=2e-6)  # the paper's
    cell = _cell(config)
    plant, ctx = cell.plant, cell.plant.CreateDefaultContext()
    plant.SetPositions(ctx, plan.q0)
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), cell.contact_frame)
    np.testing.assert_allclose(X.translation(), plan.X_WC0.translation(), atol=1e-6)
    course = plan.trajectory.reference.course_segments()[0]
    depth = roller_compression(config.cell.roller, config.controller.f_d)
    assert config.controller.reference_at_compression
    assert course.depth == pytest.approx(depth, rel=1e-9)  # C's reference at f_d's compression


def test_a_planned_approach_starts_on_its_reference():
    config = with_values(
        preset("II", 1, "pid"),
        {"scenario.approach": "planned", "scenario.initial_position": [0.40, 0.10, 0.45]},
    )
    plan = sn.plan_scenario(_cell(config), config)
    np.testing.assert_allclose(plan.X_WC0.translation(), [0.40, 0.10, 0.45])
    np.testing.assert_array_equal(plan.q0, plan.trajectory.q_start)
    assert plan.initial_error_m == pytest.approx(0.0, abs=1e-9)


def test_a_parts_run_skips_the_courses_it_cannot_lay_when_asked(tmp_path):
    stl = shapes.curved_sheet(tmp_path / "strip.stl", amplitude=0.0, size=(0.08, 0.6))
    config = with_values(
        preset("part", controller="pid"),
        {
            "cell.part.stl": str(stl),
            "cell.part.placement.auto": False,
            "cell.part.placement.p_WP": [0.45, 0.0, 0.12],
            "cell.part.placement.rpy_WP_deg": [0.0, 0.0, 90.0],
            "trajectory.feed_rate": 0.025,
            "trajectory.feed_ramp": 0.5,
        },
    )
    _, courses = sn.part_courses(config)
    far, middle = courses[0].name, courses[len(courses) // 2].name
    config.scenario.courses = [far, middle]
    cell = _cell(config)
    with pytest.raises(AfpInputError, match=f"1 of the 2 courses cannot be laid:\n  course {far}"):
        sn.plan_scenario(cell, config)
    config.scenario.skip_unreachable = True
    plan = sn.plan_scenario(cell, config)
    assert [p.name for p in plan.paths] == [middle]
    assert [p.course for p in plan.skipped] == [far]
    config.scenario.courses = [far]
    with pytest.raises(AfpInputError, match="none can be laid at this placement"):
        sn.plan_scenario(cell, config)
    assert dataclasses.is_dataclass(plan)


def test_a_searched_placement_is_put_in_a_copy_of_the_config(tmp_path):
    stl = shapes.curved_sheet(tmp_path / "plate.stl", amplitude=0.0, size=(0.08, 0.05))
    config = with_values(preset("part", controller="pid"), {"cell.part.stl": str(stl)})
    assert config.cell.part.placement.auto
    resolved, choice = sn.resolve_placement(config)
    assert config.cell.part.placement.auto  # the caller's config is left alone
    placement = resolved.cell.part.placement
    assert not placement.auto and choice.courses_ok == choice.courses == 2
    assert placement.p_WP == list(choice.placement.p_WP)
    assert placement.rpy_WP_deg == list(choice.placement.rpy_WP_deg)
    assert all(type(x) is float for x in placement.p_WP + placement.rpy_WP_deg)
    assert [p.name for p in sn.scenario_paths(resolved)] == [
        n for n, _ in sn.course_names(resolved, sn.part_courses(resolved)[1])
    ]
    prepared = sn.prepare_run(config)
    assert prepared.placement.placement == choice.placement


def test_more_of_the_course_rules():
    paper = preset("I")
    paper.scenario.courses = ["T1", "T03"]
    assert _names(paper) == [("T36", "T1"), ("T03", "")]
    part = preset("part")
    five = [SimpleNamespace(name=f"T{i:02d}") for i in range(1, 6)]
    part.scenario.courses = ["all"]
    assert {alias for _, alias in _names(part, five)} == {""}
    unpadded = [SimpleNamespace(name=n) for n in ("T8", "T9", "T10")]  # not in name order
    part.scenario.courses = ["T10", "T8"]
    assert _names(part, unpadded) == [("T8", ""), ("T10", "")]
    paper.scenario.courses = ["T1", "T36", "T2", "T30"]
    with pytest.raises(AfpInputError, match=r"lays T30, T36 twice \(T1-T6 are aliases"):
        _names(paper)
    config = preset()
    config.scenario.duration = 0.5
    assert sn.run_end_time(config, SimpleNamespace(end_time=30.0)) == 0.5


def test_two_lookalikes_in_the_start_message():
    config = preset("II")
    config.scenario.courses = ["T03", "T05"]
    text = sn._start_message(config, "T03", "why")
    notes = sn.alias_lookalikes(config)
    assert len(notes) == 2 and f"why; {notes[0]}; {notes[1]}. Start nearer" in text


def test_an_unreachable_start_is_named_by_the_plan():
    config = with_values(preset("II", 3, "pid"), {"scenario.initial_offset": [0.0, 0.0, 0.6]})
    with pytest.raises(AfpInputError) as e:
        sn.plan_scenario(_cell(config), config)
    text = str(e.value)
    assert text.startswith(
        "the run's start, scenario.initial_offset = [0.0, 0.0, 0.6] m from the start of course "
        "T36: initial tool pose at "
    )
    assert "is not reachable (" in text and "--set scenario.approach=planned" in text


def test_the_plans_reference_by_approach_hold_and_unload():
    from afp_drake.planning.reference import Phase

    config = with_values(preset("II", 1, "pid"), {"scenario.hold_at_start": 3.0})
    plan = sn.plan_scenario(_cell(config), config)
    first = plan.trajectory.reference.segments[0]
    assert first.phase == Phase.HOLD and first.duration == pytest.approx(3.0)
    # the paper's set-up: q_d waits at the course's stand-off, not at the initial pose
    X = first.pose(0.0)
    assert np.linalg.norm(X.translation() - plan.X_WC0.translation()) > 0.1
    unload = [s for s in plan.trajectory.reference.segments if s.phase == Phase.UNLOAD][0]
    c = config.controller
    rise = roller_compression(config.cell.roller, c.f_d) - roller_compression(
        config.cell.roller, c.unload_force
    )
    lift = np.linalg.norm(
        unload.pose(unload.t1).translation() - unload.pose(unload.t0).translation()
    )
    assert c.unload_force > 0 and lift == pytest.approx(rise, rel=1e-9)
    planned = with_values(config, {"scenario.approach": "planned", "scenario.hold_at_start": 1.0})
    p = sn.plan_scenario(_cell(planned), planned)
    head = p.trajectory.reference.segments[0]
    assert head.phase == Phase.HOLD and head.duration == pytest.approx(1.0)
    np.testing.assert_allclose(head.pose(0.0).translation(), p.X_WC0.translation(), atol=1e-12)
    assert p.trajectory.reference.segments[1].phase == Phase.APPROACH


def test_the_motion_check_counts_the_roller_in_the_descent_only_with_a_touch_down():
    config = with_values(
        preset("II", 1, "pid"),
        {"scenario.approach": "planned", "scenario.initial_position": [0.40, 0.10, 0.45]},
    )
    rows = {r.phase: r for r in sn.plan_scenario(_cell(config), config).motion_clearance}
    assert rows["DESCENT"].roller_checked
    flat = with_values(config, {"trajectory.touchdown_standoff": 0.0})
    rows = {r.phase: r for r in sn.plan_scenario(_cell(flat), flat).motion_clearance}
    assert not rows["DESCENT"].roller_checked


def test_two_courses_start_with_the_first_ones_reachable_yaw():
    config = preset("I", 1, "pid")
    config.scenario.courses = ["T1", "T2"]
    plan = sn.plan_scenario(_cell(config), config)
    assert [p.name for p in plan.paths] == ["T36", "T30"]
    z = plan.X_WC0.rotation().matrix()[:, 2]
    n0 = plan.paths[0].at(0.0)[1]
    np.testing.assert_allclose(z, -n0, atol=1e-9)  # the tool along the first course's normal


def test_a_parts_plan_follows_its_tool_paths_and_its_file(tmp_path):
    import os

    stl = shapes.curved_sheet(tmp_path / "p.stl", amplitude=0.0, size=(0.08, 0.05))
    part = with_values(preset("part"), {"cell.part.stl": str(stl)})
    wide = with_values(part, {"scenario.toolpaths.spacing": 0.02})
    n_default = len(sn.part_plan(part)[1].courses)
    assert len(sn.part_plan(wide)[1].courses) < n_default
    blade = with_values(preset("II"), {"scenario.toolpaths.spacing": 0.02})
    assert len(sn.part_plan(blade)[1].courses) == 41  # the paper's plan, whatever is set
    shapes.curved_sheet(stl, amplitude=0.0, size=(0.08, 0.12))  # the file changes
    st = os.stat(stl)
    os.utime(stl, (st.st_atime + 10, st.st_mtime + 10))
    assert len(sn.part_plan(part)[1].courses) > n_default  # planned again, not remembered


def test_courses_out_of_reach_at_a_fixed_placement():
    stl_config = preset("part")
    from afp_drake import PROJECT_ROOT

    config = with_values(
        stl_config,
        {
            "cell.part.stl": str(PROJECT_ROOT / "data" / "blade_section.stl"),
            "cell.part.placement.auto": False,
            "cell.part.placement.p_WP": [0.9, 0.0, 0.18],
            "scenario.courses": ["T20"],
        },
    )
    problems = sn.unreachable_courses(config)  # on the arm and head alone, its own paths
    assert [p.course for p in problems] == ["T20"] and problems[0].reason.startswith("out of reach")
