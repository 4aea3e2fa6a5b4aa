"""Commissioning in closed loop: a cell whose true tool load, F/T offsets, part pose and
joint friction differ from every default is identified from its own sensors within the
issue's bars (a run that lays with what was found: tests/sim/test_commissioned_run.py)."""

import dataclasses

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.sim.commission import commission
from afp_drake.sim.resolve import resolve_config, with_values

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
    "cell.part.pose_error.dp_W": [-0.003, 0.0025, 0.0015],
    "cell.part.pose_error.drpy_deg": [0.4, -0.3, 0.6],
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


def test_part_registered_within_the_bars(commissioned):
    e = commissioned.report["errors"]
    assert e["part_course_point_m"] <= 1e-4  # 0.1 mm at every course point
    assert e["part_rotation_deg"] <= 0.02
    reg = commissioned.report["part_registration"]
    assert any(name.startswith("face") for name in reg["touches"])  # the span is seen
    assert reg["residual_rms_m"] < 2e-5
    # the registered pose is the one the courses are planned on
    from afp_drake.cell.config import planning_pose

    applied = commissioned.applied(_config(TRUTH))
    X = planning_pose(applied.cell)
    np.testing.assert_allclose(X.translation(), reg["p_WP"], atol=1e-12)


def test_commissioning_fits_in_its_simulated_budget(commissioned):
    assert commissioned.sim_time_s <= 120.0
    assert commissioned.report["steps"] == ["tool_load", "part_registration", "joint_friction"]


def test_commissioning_again_measures_afresh_and_keeps_what_it_does_not_redo():
    """An earlier identification (here a wrong one, loaded as identified.yaml would be)
    does not enter the new measurement; the friction, not redone, is kept."""
    earlier = {
        "cell.identified.tool_mass": 1.5,
        "cell.identified.p_SToolcm": [0.0, 0.0, 0.05],
        "cell.identified.friction_coulomb": [1.0] * 6,
        "cell.identified.friction_static": [1.0] * 6,
        "cell.identified.friction_viscous": [10.0] * 6,
        "cell.identified.friction_stribeck_velocity": [0.05] * 6,
    }
    steps = {"commission.part_registration": False, "commission.joint_friction": False}
    result = commission(_config(earlier | steps | {"cell.payload.mass": 0.1}))
    e = result.report["errors"]
    assert abs(e["tool_mass_kg"]) < 0.002
    assert result.identified.tool_mass == pytest.approx(e["true_tool_mass_kg"], abs=0.002)
    assert result.identified.friction_coulomb == [1.0] * 6


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"commission.load_poses": 3}, "commission.load_poses = 3 must be an integer in"),
        ({"commission.load_wrist": [0.1, 0.8, 1.5]}, "commission.load_wrist.*at least 0.2 rad"),
        ({"commission.friction_speeds": [0.1, 0.2]}, "commission.friction_speeds.*3 or more"),
        (
            {
                "commission.friction_speeds": [0.1, 0.2, 1.0],
                "commission.tool_load": False,
                "commission.part_registration": False,
            },
            "commission.friction_speeds: 1 rad/s leaves 0.1 s at speed",
        ),
        (
            {"cell.part.hydroelastic_modulus": 1e6, "commission.tool_load": False},
            "registration by touch models the roller's compression on a rigid part",
        ),
        ({"cell.identified.tool_mass": 1.0}, "cell.identified.p_SToolcm = \\[\\] needs 3"),
    ],
)
def test_bad_settings_name_the_field(values, message):
    with pytest.raises(AfpInputError, match=message):
        commission(_config(values))


@pytest.mark.parametrize(
    ("values", "message"),
    [
        (
            {"commission.friction_speeds": [0.1, 0.2, 1.0], "commission.tool_load": False},
            "commission.friction_speeds: 1 rad/s leaves 0.1 s at speed",
        ),
        ({"cell.part.hydroelastic_modulus": 1e6}, "on a rigid part"),
    ],
)
def test_settings_refused_before_any_motion_from_a_config_or_a_prepared_run(
    values, message, monkeypatch
):
    """Refused before the run is prepared (a config) or the rig is built (its prepared
    run): neither waits for planning or simulated motion."""
    import afp_drake.sim.commission as module

    prepared = module.prepare_run(_config(values))

    def never(*args, **kwargs):
        raise AssertionError("commissioning went on to build or move the rig")

    monkeypatch.setattr(module, "CommissionCell", never)
    with pytest.raises(AfpInputError, match=message):
        commission(prepared)
    monkeypatch.setattr(module, "prepare_run", never)
    with pytest.raises(AfpInputError, match=message):
        commission(_config(values))
    with pytest.raises(AfpInputError, match="commission.friction_speeds"):
        commission(_config({"commission.friction_speeds": [0.0, 0.2, 0.3]}))  # validated first


def test_a_probe_that_misses_the_part_says_so():
    """The part 25 mm lower than placed: the first touch finds nothing where expected."""
    with pytest.raises(AfpInputError, match="missed the part.*probe_standoff"):
        commission(
            _config(
                {
                    "cell.part.pose_error.dp_W": [0.0, 0.0, -0.025],
                    "commission.tool_load": False,
                    "commission.joint_friction": False,
                }
            )
        )


def test_a_probe_plan_blind_to_the_span_is_refused_naming_it():
    """Touches on the blade's skin alone cannot see a slide along its span (world x)."""
    with pytest.raises(AfpInputError, match="cannot see the part's x.*probes_face"):
        commission(
            _config(
                {
                    "commission.probes_face": 0,
                    "commission.tool_load": False,
                    "commission.joint_friction": False,
                }
            )
        )


@pytest.mark.slow
@pytest.mark.parametrize("seed", [11, 12, 13])
def test_registration_recovers_random_poses(seed):
    """Poses drawn within ±5 mm / ±1° (seeded), the study's F/T noise on."""
    rng = np.random.default_rng(seed)
    values = {
        "cell.part.pose_error.dp_W": rng.uniform(-0.005, 0.005, 3).tolist(),
        "cell.part.pose_error.drpy_deg": rng.uniform(-1.0, 1.0, 3).tolist(),
        "commission.joint_friction": False,
    } | {k: v for k, v in TRUTH.items() if k.startswith("ft_sensor.noise") or "lowpass" in k}
    e = commission(_config(values)).report["errors"]
    assert e["part_course_point_m"] <= 1e-4
    assert e["part_rotation_deg"] <= 0.02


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
    # the identified friction drives the feed-forward, as in the commissioned run
    assert commissioned.friction_feedforward and loaded.controller.friction_feedforward
    assert commissioned.applied(loaded).controller.friction_feedforward
    off = dataclasses.replace(commissioned, friction_feedforward=False)
    assert not off.applied(resolve_config("II", 3, "pid-nn").config).controller.friction_feedforward
    assert "tool" in files["markdown"].read_text()
    import json

    report = json.loads(files["report"].read_text())  # strict JSON: no NaN
    assert report["errors"]["tool_mass_kg"] == pytest.approx(
        commissioned.report["errors"]["tool_mass_kg"]
    )
    # a relative error of a zero truth (no friction on a joint) is written as null
    errors = {**commissioned.report["errors"], "friction_coulomb_rel": [float("nan")] * 6}
    nan_case = dataclasses.replace(commissioned, report={**commissioned.report, "errors": errors})
    files = write_commission(nan_case, tmp_path / "nan", "test")
    text = files["report"].read_text()
    assert "NaN" not in text
    assert json.loads(text)["errors"]["friction_coulomb_rel"] == [None] * 6
