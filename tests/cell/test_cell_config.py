"""The cell's settings: every check of `validate_cell_config` and of the identified cell at
its boundary and with its words, the part's pose error and planning pose in closed form,
the F/T tare, and where a part file is looked for."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw

from afp_drake import PROJECT_ROOT
from afp_drake.cell import config as cc
from afp_drake.cell.config import CellConfig, IdentifiedCell, PartConfig, PartPoseError
from afp_drake.errors import AfpInputError


def with_fields(**fields) -> CellConfig:
    """A CellConfig with dotted fields replaced, e.g. roller__radius=0.1."""
    c = CellConfig()
    for key, value in fields.items():
        obj = c
        *path, last = key.split("__")
        for name in path:
            obj = getattr(obj, name)
        setattr(obj, last, value)
    return c


def refused(**fields) -> str:
    with pytest.raises(AfpInputError) as e:
        cc.validate_cell_config(with_fields(**fields))
    return str(e.value)


def test_the_defaults_are_valid():
    cc.validate_cell_config(CellConfig())


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"time_step": 0.0}, "cell.time_step = 0.0 must be a positive finite number"),
        ({"time_step": float("inf")}, "cell.time_step = inf must be a positive finite number"),
        (
            {"contact_model": "soft"},
            "cell.contact_model = 'soft'; use one of hydroelastic_with_fallback, hydroelastic, "
            "point",
        ),
        (
            {"discrete_contact_approximation": "x"},
            "cell.discrete_contact_approximation = 'x'; use one of lagged, sap, similar, tamsi",
        ),
        ({"roller__radius": -0.01}, "cell.roller.radius = -0.01 must be a positive finite number"),
        ({"roller__width": 0.0}, "cell.roller.width = 0.0 must be a positive finite number"),
        (
            {"roller__hydroelastic_modulus": 0.0},
            "cell.roller.hydroelastic_modulus = 0.0 must be a positive finite number",
        ),
        (
            {"roller__resolution_hint": float("nan")},
            "cell.roller.resolution_hint = nan must be a positive finite number",
        ),
        (
            {"roller__hunt_crossley_dissipation": -1.0},
            "cell.roller.hunt_crossley_dissipation = -1.0 must be ≥ 0",
        ),
        ({"roller__mu_static": float("nan")}, "cell.roller.mu_static = nan must be ≥ 0"),
        ({"roller__mu_dynamic": -0.1}, "cell.roller.mu_dynamic = -0.1 must be ≥ 0"),
        ({"roller__mu_dynamic": 0.31}, "cell.roller.mu_dynamic = 0.31 exceeds mu_static = 0.3"),
        (
            {"part__placement__p_WP": [0.0, 0.0]},
            "cell.part.placement: p_WP and rpy_WP_deg need 3 finite values each (got [0.0, 0.0] "
            "and [0.0, 0.0, 90.0])",
        ),
        (
            {"part__placement__rpy_WP_deg": [0.0, float("nan"), 0.0]},
            "cell.part.placement: p_WP and rpy_WP_deg need 3 finite values each",
        ),
        (
            {"part__pose_error__dp_W": [0.0, 0.051, 0.0]},
            "cell.part.pose_error: dp_W needs 3 values",
        ),
        (
            {"part__pose_error__drpy_deg": [-5.1, 0.0, 0.0]},
            "cell.part.pose_error: dp_W needs 3 values",
        ),
        ({"part__pose_error__dp_W": [0.0, 0.0]}, "cell.part.pose_error: dp_W needs 3 values"),
        (
            {"part__pose_error__drpy_deg": [0.0, 0.0, np.inf]},
            "cell.part.pose_error: dp_W needs 3 values",
        ),
        (
            {"part__hydroelastic_modulus": 9e3},
            "cell.part.hydroelastic_modulus = 9000.0 must be 0 (rigid) or in [1e4, 1e11] Pa",
        ),
        ({"part__hydroelastic_modulus": 2e11}, "cell.part.hydroelastic_modulus = 200000000000.0"),
        (
            {"part__hydroelastic_modulus": 1e11 + 0.5},
            "cell.part.hydroelastic_modulus = 100000000000.5",
        ),
        ({"part__hydroelastic_modulus": -1.0}, "cell.part.hydroelastic_modulus = -1.0"),
        (
            {"part__compliant_layer_thickness": 0.0009},
            "cell.part.compliant_layer_thickness = 0.0009 must be in [0.001, 0.05] m",
        ),
        ({"part__compliant_layer_thickness": 0.051}, "cell.part.compliant_layer_thickness = 0.051"),
        (
            {"payload__mass": 0.1, "with_head": False},
            "cell.payload.mass > 0 needs the head (cell.with_head: true)",
        ),
        (
            {"joint_damping": [1.0] * 5},
            "cell.joint_damping = [1.0, 1.0, 1.0, 1.0, 1.0] must be empty or 6 values ≥ 0",
        ),
        (
            {"joint_damping": [1.0] * 5 + [-0.1]},
            "cell.joint_damping = [1.0, 1.0, 1.0, 1.0, 1.0, -0.1]",
        ),
    ],
)
def test_each_check_names_the_field_and_what_is_valid(fields, message):
    assert refused(**fields).startswith(message)


@pytest.mark.parametrize(
    "fields",
    [
        {
            "roller__hunt_crossley_dissipation": 0.0,
            "roller__mu_static": 0.0,
            "roller__mu_dynamic": 0.0,
        },
        {"roller__mu_dynamic": 0.3},  # equal to mu_static
        {
            "part__pose_error__dp_W": [0.05, -0.05, 0.05],
            "part__pose_error__drpy_deg": [5.0, -5.0, 5.0],
        },
        {"part__hydroelastic_modulus": 1e4},
        {"part__hydroelastic_modulus": 1e11},
        {"part__compliant_layer_thickness": 0.001},
        {"part__compliant_layer_thickness": 0.05},
        {"joint_damping": [0.0] * 6},
        {"payload__mass": 0.0, "with_head": False},
    ],
)
def test_the_boundaries_are_accepted(fields):
    cc.validate_cell_config(with_fields(**fields))


def test_the_identified_cell_checks():
    def refused_identified(**fields):
        with pytest.raises(AfpInputError) as e:
            IdentifiedCell(**fields).validate()
        return str(e.value)

    IdentifiedCell().validate()
    IdentifiedCell(tool_mass=10.0, p_SToolcm=[0.0, 0.0, 0.5]).validate()
    assert refused_identified(tool_mass=10.5) == (
        "cell.identified.tool_mass = 10.5 must be in [0, 10] kg (0: nominal)"
    )
    assert refused_identified(tool_mass=-0.1).startswith("cell.identified.tool_mass = -0.1")
    assert refused_identified(tool_mass=1.0) == (
        "cell.identified.p_SToolcm = [] needs 3 values with tool_mass > 0"
    )
    assert refused_identified(part_p_WP=[0.0, 0.0, 0.0]) == (
        "cell.identified.part_p_WP and part_rpy_WP_deg go together (got [0.0, 0.0, 0.0] and [])"
    )
    for name, n, top in (
        ("p_SToolcm", 3, 0.5),
        ("ft_force_offset", 3, 50.0),
        ("ft_force_drift", 3, 1.0),
        ("ft_torque_offset", 3, 5.0),
        ("friction_coulomb", 6, 100.0),
        ("friction_static", 6, 100.0),
        ("friction_viscous", 6, 500.0),
        ("friction_stribeck_velocity", 6, 10.0),
    ):
        ok = [top] * n
        IdentifiedCell(**{name: ok}).validate()
        for bad in ([top * 1.01] + [0.0] * (n - 1), [0.0] * (n - 1), [np.nan] * n):
            assert refused_identified(**{name: bad}) == (
                f"cell.identified.{name} = {list(bad)} must be empty or {n} finite values "
                f"within ±{top:g}"
            )
    IdentifiedCell(part_p_WP=[10.0, 0, 0], part_rpy_WP_deg=[360.0, 0, 0]).validate()
    with pytest.raises(AfpInputError, match=r"part_p_WP = \[10.5, 0, 0\] must be empty or 3"):
        IdentifiedCell(part_p_WP=[10.5, 0, 0], part_rpy_WP_deg=[0.0, 0, 0]).validate()
    with pytest.raises(AfpInputError, match=r"part_rpy_WP_deg = \[361.0, 0, 0\] must be"):
        IdentifiedCell(part_p_WP=[0.0, 0, 0], part_rpy_WP_deg=[361.0, 0, 0]).validate()
    with pytest.raises(AfpInputError, match=r"^x\.tool_mass"):
        IdentifiedCell(tool_mass=11.0).validate("x")


def test_the_tare():
    ident = IdentifiedCell()
    assert not ident.has_tare() and not ident.has_tool() and not ident.has_part_pose()
    assert_allclose(ident.tare_at(3.0), np.zeros(6))
    ident = IdentifiedCell(
        ft_force_offset=[0.1, 0.2, 0.3],
        ft_force_drift=[0.0, 0.0, 0.01],
        ft_torque_offset=[1.0, 2.0, 3.0],
    )
    assert ident.has_tare()
    assert_allclose(ident.tare_at(2.0), [0.1, 0.2, 0.32, 1.0, 2.0, 3.0])
    assert IdentifiedCell(ft_force_drift=[0.0, 0.0, 1e-3]).has_tare()
    assert IdentifiedCell(ft_torque_offset=[0.0, 1e-3, 0.0]).has_tare()
    assert not IdentifiedCell(ft_force_offset=[0.0, 0.0, 0.0]).has_tare()
    assert IdentifiedCell(tool_mass=1.0, p_SToolcm=[0, 0, 0]).has_tool()


def test_the_pose_error_applied_to_the_nominal_pose():
    assert PartPoseError().is_zero()
    assert not PartPoseError(dp_W=[0.0, 0.0, 1e-4]).is_zero()
    assert not PartPoseError(drpy_deg=[0.0, 0.1, 0.0]).is_zero()
    X = RigidTransform(RollPitchYaw(0.1, 0.2, 0.3), [0.5, 0.1, -0.2])
    e = PartPoseError(dp_W=[0.002, -0.002, 0.001], drpy_deg=[0.2, -0.2, 0.3])
    Xa = e.applied_to(X)
    R = RollPitchYaw(np.radians([0.2, -0.2, 0.3])).ToRotationMatrix()
    assert_allclose(Xa.rotation().matrix(), R.matrix() @ X.rotation().matrix(), atol=1e-15)
    assert_allclose(Xa.translation(), X.translation() + [0.002, -0.002, 0.001], atol=1e-15)


def test_the_planning_pose_is_the_registered_one_if_any():
    c = CellConfig()
    assert_allclose(cc.planning_pose(c).GetAsMatrix4(), c.part.placement.X_WP().GetAsMatrix4())
    c = dataclasses.replace(
        c, identified=IdentifiedCell(part_p_WP=[0.6, 0.0, 0.1], part_rpy_WP_deg=[0.0, 0.0, 90.0])
    )
    X = cc.planning_pose(c)
    assert_allclose(X.translation(), [0.6, 0.0, 0.1])
    assert_allclose(X.rotation().matrix(), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_where_a_part_file_is_looked_for(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # elsewhere than the project root
    bundled = PartConfig(stl="data/blade_section.stl")
    assert cc.part_stl_path(bundled) == PROJECT_ROOT / "data" / "blade_section.stl"
    mine = PartConfig(stl="mine.stl")
    assert cc.part_stl_path(mine) == tmp_path / "mine.stl"
    absolute = PartConfig(stl=str(tmp_path / "abs.stl"))
    assert cc.part_stl_path(absolute) == tmp_path / "abs.stl"
    assert (
        cc.missing_part_message(absolute)
        == f"cell.part.stl: {tmp_path / 'abs.stl'}: file not found"
    )
    assert cc.missing_part_message(mine, "--part") == (
        f"--part: mine.stl: file not found (looked in the project root {PROJECT_ROOT} and the "
        f"current directory {tmp_path})"
    )
    home = PartConfig(stl="~/x.stl")
    assert cc.part_stl_path(home) == Path("~/x.stl").expanduser()
