"""Commissioning in closed loop: a cell whose true tool load, F/T offsets and joint
friction differ from every default is identified from its own sensors within the issue's
bars, and a run that lays with what was found holds its nominal force."""

import dataclasses

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.sim.commission import commission
from afp_drake.sim.resolve import resolve_config, with_values
from afp_drake.sim.simulation import run_simulation

#: The study's F/T sensor (robustness case ft_noise) and a cell unlike any default.
TRUTH = {
    "ft_sensor.noise_force_std": 0.05,
    "ft_sensor.noise_torque_std": 0.002,
    "ft_sensor.lowpass_cutoff_hz": 200.0,
    "ft_sensor.delay_steps": 1,
    "ft_sensor.bias_force": [0.12, -0.15, 0.3],
    "ft_sensor.bias_drift": [0.002, 0.0, -0.004],
    "cell.payload.mass": 0.23,
    "cell.payload.p_HPcm": [-0.015, 0.01, 0.05],
    "cell.joint_friction.coulomb": [4.0, 6.0, 3.0, 5.0, 1.5, 1.0],
    "cell.joint_friction.static": [4.8, 7.2, 3.6, 6.0, 1.8, 1.2],
    "cell.joint_damping": [20.0, 10.0, 15.0, 12.0, 5.5, 3.5],
}


def _config(values=(), **sets):
    base = resolve_config("II", 3, "pid-nn", None, {}, ()).config
    return with_values(base, dict(values) | sets, "test")


@pytest.fixture(scope="module")
def commissioned():
    return commission(_config(TRUTH))


def test_tool_load_and_offsets_within_the_bars(commissioned):
    e = commissioned.report["errors"]
    assert abs(e["tool_mass_kg"]) <= 0.002  # 2 g
    assert e["tool_com_m"] <= 0.002  # 2 mm
    assert e["ft_force_offset_n"] <= 0.02
    ident = commissioned.identified
    # it follows the truth, not a default: 0.23 kg more than the nominal head, its offsets
    nominal_mass = e["true_tool_mass_kg"] - TRUTH["cell.payload.mass"]
    assert ident.tool_mass - nominal_mass == pytest.approx(0.23, abs=0.002)
    np.testing.assert_allclose(ident.ft_force_offset, TRUTH["ft_sensor.bias_force"], atol=0.02)
    np.testing.assert_allclose(ident.ft_force_drift, TRUTH["ft_sensor.bias_drift"], atol=1e-3)
    assert commissioned.report["tool_load"]["condition_number"] < 20


def test_joint_friction_within_ten_percent(commissioned):
    ident = commissioned.identified
    np.testing.assert_allclose(
        ident.friction_coulomb, TRUTH["cell.joint_friction.coulomb"], rtol=0.1
    )
    np.testing.assert_allclose(ident.friction_viscous, TRUTH["cell.joint_damping"], rtol=0.1)
    assert (np.asarray(ident.friction_static) >= np.asarray(ident.friction_coulomb)).all()


def test_commissioning_fits_in_its_simulated_budget(commissioned):
    assert commissioned.sim_time_s <= 120.0
    assert commissioned.report["steps"] == ["tool_load", "joint_friction"]


def test_a_run_laid_with_the_identified_cell_holds_its_nominal_force():
    """Payload and F/T bias at once: uncommissioned the force is off by the payload's
    weight and the bias; commissioned it is within 1.5× the nominal run's."""
    short = {"scenario.duration": 8.0}
    disturbed = {
        "cell.payload.mass": 0.1,
        "cell.payload.p_HPcm": [0.02, 0.0, 0.06],
        "ft_sensor.bias_force": [0.0, 0.0, 0.2],
        "ft_sensor.bias_drift": [0.0, 0.0, 0.005],
    }
    fast = {"commission.friction_speeds": [0.1, 0.25, 0.5], "commission.load_poses": 7}
    runs = {
        name: run_simulation(_config(short | values), figures=False, progress=False).summary
        for name, values in (
            ("nominal", {}),
            ("disturbed", disturbed),
            ("commissioned", disturbed | fast | {"commission.enabled": True}),
        )
    }
    nominal = runs["nominal"]["force_rmse_pct"]
    assert runs["disturbed"]["force_rmse_pct"] > 2.0 * nominal
    assert runs["commissioned"]["force_rmse_pct"] <= 1.5 * nominal
    assert runs["commissioned"]["rmse_xyz_m"] <= 1.5 * runs["nominal"]["rmse_xyz_m"]
    assert runs["commissioned"]["contact_losses"] == 0
    c = runs["commissioned"]["commissioning"]
    assert abs(c["errors"]["tool_mass_kg"]) < 0.002 and c["sim_time_s"] > 0


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"commission.load_poses": 3}, "commission.load_poses = 3 must be an integer in"),
        ({"commission.load_wrist": [0.1, 0.8, 1.5]}, "commission.load_wrist.*at least 0.2 rad"),
        ({"commission.friction_speeds": [0.1, 0.2]}, "commission.friction_speeds.*3 or more"),
        ({"cell.identified.tool_mass": 1.0}, "cell.identified.p_SToolcm = \\[\\] needs 3"),
    ],
)
def test_bad_settings_name_the_field(values, message):
    with pytest.raises(AfpInputError, match=message):
        commission(_config(values))


def test_poses_too_close_to_the_part_are_refused():
    with pytest.raises(AfpInputError, match="commission.clearance.*raise commission.air_height"):
        commission(_config({"commission.air_height": 0.02, "commission.clearance": 0.2}))


def test_the_identified_yaml_loads_as_a_config(tmp_path, commissioned):
    from afp_drake.cli.commission import write_commission

    files = write_commission(commissioned, tmp_path, "test")
    loaded = resolve_config("II", 3, "pid-nn", str(files["identified"]), {}, ()).config
    got, want = (
        dataclasses.asdict(loaded.cell.identified),
        dataclasses.asdict(commissioned.identified),
    )
    assert got.keys() == want.keys()
    for key, value in want.items():
        np.testing.assert_allclose(got[key], value, rtol=1e-12, err_msg=key)
    assert "tool" in files["markdown"].read_text()
