"""The blade in the cell: placement X_WP and the scenario courses T1–T6."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from afp_drake.cell.workpiece import (
    BLADE_STL,
    SCENARIO_COURSES,
    PartPlacement,
    course_in_world,
    scenario_courses,
)
from afp_drake.paths.toolpaths import plan_courses


@pytest.fixture(scope="module")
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
