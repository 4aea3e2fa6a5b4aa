"""The blade in the cell: placement X_WP and the scenario courses T1–T6."""

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RollPitchYaw

from afp_drake.cell.workpiece import (
    BLADE_STL,
    SCENARIO_COURSES,
    PartPlacement,
    course_in_world,
    scenario_courses,
)
from afp_drake.errors import AfpInputError
from afp_drake.paths.toolpaths import plan_courses


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def part_courses():
    return {c.name: c for c in plan_courses(BLADE_STL).courses}


def test_the_bundled_blade_has_the_courses_the_config_check_names(part_courses):
    from afp_drake.sim.config import BLADE_COURSES

    assert sorted(part_courses) == [f"T{i:02d}" for i in range(1, BLADE_COURSES + 1)]


def test_scenario_courses_are_six_distinct_courses_of_the_plan(part_courses):
    assert list(SCENARIO_COURSES) == ["T1", "T2", "T3", "T4", "T5", "T6"]
    names = list(SCENARIO_COURSES.values())
    assert len(set(names)) == 6
    assert set(names) <= part_courses.keys()


def test_scenario_courses_spread_across_the_span_away_from_the_ends(part_courses):
    y = [part_courses[name].positions[0, 1] for name in SCENARIO_COURSES.values()]
    assert_allclose(y, [0.15, 0.09, 0.03, -0.03, -0.09, -0.15], atol=1e-9)


def test_default_placement_puts_the_blade_centre_in_reach(part_courses):
    """Default X_WP: centre at (0.35, 0, 0.18) m, chord along +y_W, span along −x_W."""
    dut = scenario_courses()
    R_WP = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # yaw 90°
    for label, name in SCENARIO_COURSES.items():
        assert_allclose(
            dut[label].positions,
            part_courses[name].positions @ R_WP.T + [0.35, 0.0, 0.18],
            atol=1e-12,
        )
        assert_allclose(dut[label].normals, part_courses[name].normals @ R_WP.T, atol=1e-12)
        assert dut[label].name == name


def test_placement_rotates_positions_normals_and_tangents(part_courses):
    placement = PartPlacement(p_WP=[0.5, 0.1, 0.2], rpy_WP_deg=[0.0, 0.0, 90.0])
    dut = course_in_world(part_courses["T21"], placement.X_WP())
    source = part_courses["T21"]
    # Yaw 90°: x_W = -y_P, y_W = x_P.
    expected = np.c_[-source.positions[:, 1], source.positions[:, 0], source.positions[:, 2]]
    assert_allclose(dut.positions, expected + [0.5, 0.1, 0.2], atol=1e-12)
    assert_allclose(dut.normals[:, 1], source.normals[:, 0], atol=1e-12)
    assert_allclose(dut.tangents[:, 0], -source.tangents[:, 1], atol=1e-12)
    assert_allclose(dut.arc_length, source.arc_length)


def test_placement_is_yaml_configuration():
    text = yaml_dump_typed(PartPlacement(p_WP=[0.4, 0.0, 0.25]))
    loaded = yaml_load_typed(schema=PartPlacement, data=text)
    assert loaded.p_WP == [0.4, 0.0, 0.25]
    assert loaded.rpy_WP_deg == [0.0, 0.0, 90.0]  # the default


def test_a_general_placement_in_closed_form(part_courses):
    source = part_courses["T05"]
    placement = PartPlacement(p_WP=[0.3, -0.1, 0.25], rpy_WP_deg=[10.0, -20.0, 30.0])
    X = placement.X_WP()
    R = RollPitchYaw(np.radians([10.0, -20.0, 30.0])).ToRotationMatrix().matrix()
    assert_allclose(X.rotation().matrix(), R, atol=1e-15)
    assert_allclose(X.translation(), [0.3, -0.1, 0.25])
    dut = course_in_world(source, X)
    assert dut.name == "T05"
    assert_allclose(dut.positions, source.positions @ R.T + [0.3, -0.1, 0.25], atol=1e-15)
    assert_allclose(dut.normals, source.normals @ R.T, atol=1e-15)
    assert_allclose(dut.tangents, source.tangents @ R.T, atol=1e-15)
    assert dut.arc_length is not source.arc_length  # a copy, not the plan's own array
    assert PartPlacement().auto is False


def test_scenario_courses_default_placement_and_a_part_without_them(tmp_path):
    got = scenario_courses()
    X = PartPlacement().X_WP()
    plan = {c.name: c for c in plan_courses(BLADE_STL).courses}
    assert list(got) == ["T1", "T2", "T3", "T4", "T5", "T6"]
    for label, name in SCENARIO_COURSES.items():
        assert got[label].name == name
        assert_allclose(got[label].positions, course_in_world(plan[name], X).positions)
    placed = scenario_courses(PartPlacement(p_WP=[0.4, 0.0, 0.2]))
    assert_allclose(
        placed["T1"].positions - got["T1"].positions,
        [[0.05, 0.0, 0.02]] * len(got["T1"].positions),
        atol=1e-12,
    )
    box = tmp_path / "box.stl"
    trimesh.creation.box((0.3, 0.1, 0.05)).export(box)  # 11 courses only
    with pytest.raises(AfpInputError) as e:
        scenario_courses(stl=box)
    assert str(e.value) == (
        f"{box}: the scenarios' courses T1 (T36), T2 (T30), T3 (T24), T4 (T18), T5 (T12) are "
        "not among the 11 tool paths of this part (T01–T11); the paper's scenarios are "
        "defined on the bundled blade section"
    )


def test_scenario_courses_plan_with_the_parameters_given():
    # 20 mm tows: 21 courses, and T24, T30, T36 are no longer among them
    from afp_drake.paths.toolpaths import ToolpathParams

    with pytest.raises(
        AfpInputError, match=r"T1 \(T36\), T2 \(T30\), T3 \(T24\) are not among the 21"
    ):
        scenario_courses(params=ToolpathParams(spacing=0.02))
