"""A user's own part: tool paths → placement → the courses laid under the controller.

The parts are made here (afp_drake.paths.shapes): a convex cylinder section in metres, a
gently curved sheet, a concave mould written in millimetres. Short courses and a faster
feed keep each run to a few seconds; the code paths are the full run's.
"""

import json

import numpy as np
import pytest
from part_runs import part_config
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.errors import AfpInputError
from afp_drake.paths import shapes
from afp_drake.paths.mesh_io import load_part_mesh
from afp_drake.paths.toolpaths import plan_courses
from afp_drake.planning.clearance import FastIk
from afp_drake.planning.placement import check_courses, choose_placement
from afp_drake.planning.reference import CoursePath
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import resolve_config
from afp_drake.sim.scenario import course_names, part_courses, resolve_placement
from afp_drake.sim.simulation import AfpSimulation, run_simulation


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    d = tmp_path_factory.mktemp("parts")
    return {
        "cylinder": shapes.cylinder_section(d / "cylinder.stl", radius=0.35, size=(0.08, 0.05)),
        "sheet": shapes.curved_sheet(d / "sheet.stl", amplitude=0.004, size=(0.08, 0.05)),
        "mould_mm": shapes.trough(d / "mould.stl", radius=0.5, size=(0.08, 0.05), units="mm"),
    }


@pytest.mark.parametrize("name", ["cylinder", "sheet", "mould_mm"])
def test_a_part_of_the_tests_is_laid_two_courses_with_the_force_at_f_d(parts, name, tmp_path):
    config = part_config(parts[name])
    result = run_simulation(config, tmp_path, figures=False, progress=False, keep_log=False)
    s = result.summary
    _, courses = part_courses(result.handles.config)
    mid = (len(courses) - 1) // 2
    expected = [courses[mid].name, courses[mid + 1].name]  # the two middle ones
    assert s["courses"] == expected
    rows = {row["course"]: row for row in s["per_course"]}
    assert list(rows) == expected
    for row in rows.values():  # each course: in contact throughout, force at f_d
        assert row["contact"] and row["contact_losses"] == 0, row
        assert abs(row["force_mean_n"] - 10.0) < 0.5, row
        assert row["rmse_xyz_m"] < 1.5e-3, row
    assert not s["nn_diverged"] and s["completed"]
    # The placement was searched, and config.yaml reruns it exactly (auto off, the pose).
    assert s["part"]["placement"] == "auto"
    saved = resolve_config(config_file=tmp_path / "config.yaml").config
    assert not saved.cell.part.placement.auto
    assert saved.cell.part.placement.p_WP == pytest.approx(s["part"]["p_WP"])
    assert json.loads((tmp_path / "summary.json").read_text())["courses"] == expected


def test_a_part_in_millimetres_gives_the_courses_of_the_same_part_in_metres(parts, tmp_path):
    in_m = shapes.trough(tmp_path / "mould_m.stl", radius=0.5, size=(0.08, 0.05))
    a = plan_courses(in_m).courses
    b = plan_courses(parts["mould_mm"]).courses
    assert [c.name for c in a] == [c.name for c in b]
    for ca, cb in zip(a, b, strict=True):
        np.testing.assert_allclose(ca.positions, cb.positions, atol=1e-6)


def test_the_placement_search_keeps_every_course_reachable_clear_of_the_arm(parts):
    part = load_part_mesh(parts["cylinder"])
    paths = [CoursePath(c.positions, c.normals, c.name) for c in plan_courses(part).courses]
    cell = add_afp_cell(DiagramBuilder(), CellConfig())
    choice = choose_placement(cell, part, paths)
    assert choice.courses_ok == len(paths)
    assert choice.margin_rad >= 0.03 and choice.clearance_m >= 0.01
    # An independent check of the pose kept: Drake's IK on each course, every 10 mm.
    X_WP = choice.placement.X_WP()
    R, p = X_WP.rotation().matrix(), X_WP.translation()
    world = [CoursePath(c.points_W @ R.T + p, c.normals_W @ R.T, c.name) for c in paths]
    assert check_courses(cell, world, part, X_WP) == []


def test_fast_ik_agrees_with_forward_kinematics():
    cell = add_afp_cell(DiagramBuilder(), CellConfig())
    ik = FastIk(cell)
    q_true = np.array([0.2, 0.6, 1.4, 0.1, 1.0, -0.3])
    ik.plant.SetPositions(ik.context, q_true)
    X = ik.plant.CalcRelativeTransform(ik.context, ik.plant.world_frame(), ik.frame_C)
    q, ok = ik.solve(X, q_true + 0.05)
    assert ok
    ik.plant.SetPositions(ik.context, q)
    X_got = ik.plant.CalcRelativeTransform(ik.context, ik.plant.world_frame(), ik.frame_C)
    assert np.linalg.norm(X_got.translation() - X.translation()) < 1e-6
    angle = X_got.rotation().InvertAndCompose(X.rotation()).ToAngleAxis().angle()
    assert abs(angle) < 1e-5


def test_the_search_tool_rotations_are_the_planners():
    from afp_drake.planning.placement import _tool_rotations
    from afp_drake.planning.reference import tool_rotation

    rng = np.random.default_rng(0)
    n = rng.normal(size=(6, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = rng.normal(size=(6, 3))
    for flip in (False, True):
        R = _tool_rotations(n, t, flip)
        for i in range(6):
            np.testing.assert_allclose(R[i], tool_rotation(n[i], t[i], flip).matrix(), atol=1e-12)


def test_a_course_out_of_reach_is_named_with_where_and_why(parts):
    config = part_config(parts["sheet"], **{"cell.part.placement.auto": False})
    config.cell.part.placement.p_WP = [0.95, 0.0, 0.1]  # beyond the arm
    config.cell.part.placement.rpy_WP_deg = [0.0, 0.0, 0.0]
    with pytest.raises(AfpInputError) as e:
        AfpSimulation(config)
    text = str(e.value)
    _, courses = part_courses(config)
    for name, _ in course_names(config, courses):
        assert f"course {name}: at s = 0.000 m" in text
    assert "out of reach" in text and "none can be laid at this placement" in text


def test_skip_unreachable_lays_the_others_and_lists_the_skipped(tmp_path):
    # A strip 0.6 m across its courses, turned so that they spread along x_W from 0.15 m
    # to 0.75 m in front of the robot: the first course is beyond the arm's reach.
    stl = shapes.curved_sheet(tmp_path / "strip.stl", amplitude=0.0, size=(0.08, 0.6))
    config = part_config(stl, **{"cell.part.placement.auto": False})
    config.cell.part.placement.p_WP = [0.45, 0.0, 0.12]
    config.cell.part.placement.rpy_WP_deg = [0.0, 0.0, 90.0]
    _, courses = part_courses(config)
    far, middle = courses[0].name, courses[len(courses) // 2].name
    config.scenario.courses = [far, middle]
    with pytest.raises(AfpInputError, match=f"course {far}: at s = 0.000 m") as e:
        AfpSimulation(config)
    assert f"course {middle}" not in str(e.value)
    config.scenario.skip_unreachable = True
    sim = AfpSimulation(config)
    assert [p.name for p in sim.handles.paths] == [middle]
    s = sim.run(1.0).summary
    assert s["courses"] == [middle]
    (skipped,) = s["skipped_courses"]
    assert skipped["course"] == far and "out of reach" in skipped["reason"]


def test_course_names_are_the_plans_and_the_aliases_only_the_bundled_blades(parts):
    config = part_config(parts["sheet"], **{"scenario.courses": ["T1"]})
    with pytest.raises(AfpInputError, match="T1 is T36.*this part's courses are T01-T"):
        resolve_placement(config)
    config.scenario.courses = ["T99"]
    with pytest.raises(AfpInputError, match="'T99' is not a course of sheet.stl"):
        resolve_placement(config)
    blade = preset("I", 1, "pid-nn")
    _, courses = part_courses(blade)
    assert course_names(blade, courses)[:2] == [("T36", "T1"), ("T30", "T2")]
    blade.scenario.courses = ["T36", "T2"]  # a name and an alias
    assert course_names(blade, courses) == [("T36", ""), ("T30", "T2")]


def test_all_courses_are_laid_in_the_parts_order(parts):
    config = part_config(parts["sheet"], **{"scenario.courses": ["all"]})
    _, courses = part_courses(config)
    assert [n for n, _ in course_names(config, courses)] == [c.name for c in courses]
    config.scenario.courses = [courses[3].name, courses[1].name]
    assert [n for n, _ in course_names(config, courses)] == [courses[1].name, courses[3].name]


def test_press_part_places_it_as_simulate_does_and_reaches_the_force(parts):
    from afp_drake.cell.config import PartConfig
    from afp_drake.sim.press import build_press_demo, part_press_point, run_press

    part, p_WQ, n_W, t_W, where, mesh = part_press_point(PartConfig(stl=str(parts["cylinder"])))
    config, _ = resolve_placement(part_config(parts["cylinder"]))
    assert part.placement.p_WP == pytest.approx(config.cell.part.placement.p_WP)
    assert "its middle" in where
    out = run_press(build_press_demo(part, p_WQ, n_W, t_W, 10.0, part_mesh=mesh), 2.0)
    assert out["contact_force_N"] == pytest.approx(10.0, rel=0.05)
    # --point is in the part's frame: the top of the cylinder section is its z = 0.
    part, p_WQ, n_W, *_ = part_press_point(
        PartConfig(stl=str(parts["cylinder"])), point_P=[0.0, 0.0, 0.02]
    )
    X_WP = part.placement.X_WP()
    np.testing.assert_allclose(X_WP.inverse() @ p_WQ, [0.0, 0.0, 0.0], atol=2e-3)


@pytest.mark.parametrize(
    "extra, says",
    [
        (["--placement", "0.3,0,0.1"], "give 'auto' or X,Y,Z,YAW_DEG"),
        (["--scenario", "II"], "a part's run is --part alone"),
        (["--test", "2"], "a part's run has one test"),
        (["--courses", "T1"], "T1 is T36"),
        (["--courses", "course7"], "'course7' is not a course name"),
    ],
)
def test_simulate_part_bad_flags_exit_with_one_line(parts, tmp_path, capsys, extra, says):
    from afp_drake.cli import main

    args = ["simulate", "--part", str(parts["sheet"]), "--out", str(tmp_path), "--quiet"]
    code = main(args + extra)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and says in err[0], err


def test_simulate_help_names_the_aliases_and_the_part_flags(capsys):
    from afp_drake.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "T1 = T36" in text and "T6 = T06" in text
    for flag in ("--part", "--courses", "--placement", "--skip-unreachable", "--force", "--feed"):
        assert flag in text


def test_a_placement_into_the_robots_base_is_refused(parts):
    config = part_config(parts["cylinder"], **{"cell.part.placement.auto": False})
    config.cell.part.placement.p_WP = [0.0, 0.0, 0.1]
    with pytest.raises(AfpInputError, match="overlaps the robot's base"):
        AfpSimulation(config)


def test_press_point_far_from_the_part_or_off_the_skin_is_refused(parts):
    from afp_drake.cell.config import PartConfig
    from afp_drake.sim.press import part_press_point

    part = PartConfig(stl=str(parts["cylinder"]))
    with pytest.raises(AfpInputError, match="from the part's surface"):
        part_press_point(part, point_P=[30.0, 20.0, 10.0])  # millimetres, not metres
    with pytest.raises(AfpInputError, match="from the tool"):
        part_press_point(part, point_P=[0.05, 0.0, -0.008])  # beside the side wall
