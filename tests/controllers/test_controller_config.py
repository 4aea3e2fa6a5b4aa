"""The controller's settings: each check of `ControllerConfig.validate` and of its PID, PI
and net blocks at its boundary and with its words, for the task and joint modes."""

import dataclasses

import numpy as np
import pytest

from afp_drake.controllers.config import (
    CONTROLLERS,
    ControllerConfig,
    ForcePiConfig,
    NnConfig,
    PidConfig,
    uses_nn,
)
from afp_drake.errors import AfpInputError


def refused(config) -> str:
    with pytest.raises(AfpInputError) as e:
        config.validate()
    return str(e.value)


def c(**fields) -> ControllerConfig:
    return dataclasses.replace(ControllerConfig(), **fields)


def test_the_defaults_and_every_controller_are_valid():
    for name in CONTROLLERS:
        c(type=name).validate()
    # joint mode: the force PI and net have 6 channels
    ControllerConfig(
        selection_mode="joint",
        force_pi=ForcePiConfig(kp=[1.0] * 6, ki=[1.0] * 6),
        nn_force=NnConfig(output_gain=[1.0] * 6, learning_rate=[0.1] * 6, error_clip=[1.0] * 6),
    ).validate()


@pytest.mark.parametrize(
    "fields, message",
    [
        (
            {"initial_weights": "/no/such/weights.npz"},
            "controller.initial_weights = '/no/such/weights.npz': no such file (a run's "
            "weights.npz, or empty for the seeded pattern)",
        ),
        (
            {"friction_smoothing_velocity": 9e-5},
            "controller.friction_smoothing_velocity = 9e-05 must be in [1e-4, 1] rad/s",
        ),
        (
            {"friction_smoothing_velocity": 1.01},
            "controller.friction_smoothing_velocity = 1.01 must be in [1e-4, 1] rad/s",
        ),
        (
            {"friction_velocity": "v"},
            "controller.friction_velocity = 'v' must be one of desired, measured",
        ),
        (
            {"observer_bandwidth": 0.0},
            "controller.observer_bandwidth = 0.0 must be in (0, 500] rad/s",
        ),
        (
            {"observer_bandwidth": 500.1},
            "controller.observer_bandwidth = 500.1 must be in (0, 500]",
        ),
        ({"observer_bandwidth": np.nan}, "controller.observer_bandwidth = nan must be in (0, 500]"),
        ({"observer_gain": -0.01}, "controller.observer_gain = -0.01 must be in [0, 1]"),
        ({"observer_gain": 1.01}, "controller.observer_gain = 1.01 must be in [0, 1]"),
        (
            {"force_feedforward": True, "selection_mode": "joint"},
            "controller.force_feedforward adds f_d along the contact normal: it needs "
            "controller.selection_mode = 'task'",
        ),
        ({"type": "pd"}, f"controller.type = 'pd'; use one of {', '.join(CONTROLLERS)}"),
        ({"selection_mode": "cart"}, "controller.selection_mode = 'cart'; use 'task' or 'joint'"),
        ({"f_d": 0.0}, "controller.f_d = 0.0 must be > 0 N"),
        ({"f_d": np.inf}, "controller.f_d = inf must be > 0 N"),
        ({"unload_force": -0.1}, "controller.unload_force = -0.1 must be in [0, f_d = 10.0] N"),
        ({"unload_force": 10.5}, "controller.unload_force = 10.5 must be in [0, f_d = 10.0] N"),
        ({"handover_time": -1.0}, "controller.handover_time = -1.0 must be in [0, 10] s"),
        ({"handover_time": 10.5}, "controller.handover_time = 10.5 must be in [0, 10] s"),
        ({"mixer_damping": 0.0}, "controller.mixer_damping = 0.0 must be > 0"),
        ({"mixer_damping": np.nan}, "controller.mixer_damping = nan must be > 0"),
        (
            {"joint_selection": [1.0] * 5},
            "controller.joint_selection = [1.0, 1.0, 1.0, 1.0, 1.0] must be 6 values",
        ),
        ({"contact_dwell": 0}, "controller.contact_dwell = 0 must be an integer ≥ 1"),
        ({"contact_dwell": 2.5}, "controller.contact_dwell = 2.5 must be an integer ≥ 1"),
        (
            {"contact_f_off": 0.5},
            "controller.contact_f_off = 0.5 must be ≥ 0 and below contact_f_on = 0.5",
        ),
        ({"contact_f_off": -0.1}, "controller.contact_f_off = -0.1 must be ≥ 0 and below"),
    ],
)
def test_each_check_names_the_field(fields, message):
    assert refused(c(**fields)).startswith(message)


@pytest.mark.parametrize(
    "fields",
    [
        {"friction_smoothing_velocity": 1e-4},
        {"friction_smoothing_velocity": 1.0},
        {"friction_velocity": "measured"},
        {"observer_bandwidth": 500.0},
        {"observer_gain": 0.0},
        {"observer_gain": 1.0},
        {"force_feedforward": True},
        {"unload_force": 0.0},
        {"unload_force": 10.0},
        {"handover_time": 0.0},
        {"handover_time": 10.0},
        {"contact_dwell": 1},
        {"contact_f_off": 0.0},
    ],
)
def test_the_boundaries_are_accepted(fields):
    c(**fields).validate()


def test_the_initial_weights_file_given_exists(tmp_path):
    path = tmp_path / "weights.npz"
    np.savez(path, a=np.zeros(1))
    c(initial_weights=str(path)).validate()


def test_the_blocks_checks():
    with pytest.raises(AfpInputError) as e:
        PidConfig(kp=[1.0] * 5).validate()
    assert str(e.value) == "controller.pid.kp = [1.0, 1.0, 1.0, 1.0, 1.0] must be 6 values"
    with pytest.raises(AfpInputError) as e:
        PidConfig(kd=[-1.0] + [0.0] * 5).validate("x")
    assert str(e.value) == (
        "x.kd = [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0] must be ≥ 0 (gains cannot be negative)"
    )
    PidConfig(kp=[0.0] * 6, ki=[0.0] * 6, kd=[0.0] * 6).validate()
    with pytest.raises(AfpInputError) as e:
        PidConfig(anti_windup="reset").validate()
    assert str(e.value) == (
        "controller.pid.anti_windup = 'reset'; use clamp, back_calculation, none"
    )
    for mode in ("clamp", "back_calculation", "none"):
        PidConfig(anti_windup=mode).validate()
    with pytest.raises(AfpInputError) as e:
        ForcePiConfig(ki=[-1.0]).validate()
    assert str(e.value).startswith("controller.force_pi.ki = [-1.0] must be ≥ 0")
    with pytest.raises(AfpInputError) as e:
        ForcePiConfig().validate(n=6)
    assert str(e.value) == "controller.force_pi.kp = [4.0] must be 6 values"
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(AfpInputError) as e:
            ForcePiConfig(integral_limit=bad).validate()
        assert str(e.value) == (
            f"controller.force_pi.integral_limit = {bad!r} must be > 0 N·s (inf: none)"
        )
    ForcePiConfig(integral_limit=float("inf")).validate()


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"output_gain": [0.0] * 6}, "n.output_gain = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] must be > 0"),
        ({"output_gain": [1.0] * 5}, "n.output_gain = [1.0, 1.0, 1.0, 1.0, 1.0] must be 6 values"),
        (
            {"learning_rate": [-0.1] + [0.0] * 5},
            "n.learning_rate = [-0.1, 0.0, 0.0, 0.0, 0.0, 0.0] must be ≥ 0",
        ),
        (
            {"input_scale": [1.0] * 8},
            "n.input_scale = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0] must be 9 values",
        ),
        ({"error_clip": [0.0] * 6}, "n.error_clip = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] must be > 0"),
        ({"activation": "tanh"}, "n.activation = 'tanh'; use 'sigmoid' or 'bipolar'"),
        ({"update_rule": "adam"}, "n.update_rule = 'adam'; use 'backprop' or 'lyapunov'"),
        (
            {"sliding_gain": [1.0] * 5},
            "n.sliding_gain = [1.0, 1.0, 1.0, 1.0, 1.0] must be 6 values",
        ),
        (
            {"gain_output": [-1.0] * 6},
            "n.gain_output = [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0] must be ≥ 0",
        ),
        (
            {"gain_hidden": [np.nan] * 6},
            "n.gain_hidden = [nan, nan, nan, nan, nan, nan] must be finite",
        ),
        ({"leakage": [1.0]}, "n.leakage = [1.0] must be 6 values"),
    ],
)
def test_the_nets_checks(fields, message):
    with pytest.raises(AfpInputError) as e:
        dataclasses.replace(NnConfig(), **fields).validate("n", 6)
    assert str(e.value).startswith(message)


def test_the_nets_accept_what_they_document():
    NnConfig(error_clip=[]).validate("n", 6)  # no clip: the paper's law
    NnConfig(learning_rate=[0.0] * 6, activation="sigmoid", update_rule="lyapunov").validate("n", 6)
    NnConfig(
        sliding_gain=[0.0] * 6, gain_output=[0.0] * 6, gain_hidden=[0.0] * 6, leakage=[0.0] * 6
    ).validate("n", 6)
    # the force net has one channel in task mode: its defaults
    ControllerConfig().nn_force.validate("controller.nn_force", 1)
    with pytest.raises(
        AfpInputError, match=r"^controller\.nn_force\.output_gain = \[10\.0\] must be 6"
    ):
        c(selection_mode="joint", force_pi=ForcePiConfig(kp=[1.0] * 6, ki=[1.0] * 6)).validate()


def test_the_blocks_are_checked_within_the_controller_with_their_names():
    cases = [
        (c(pid=PidConfig(kp=[-1.0] * 6)), "controller.pid.kp = [-1.0"),
        (
            c(force_pi=ForcePiConfig(kp=[1.0] * 6)),
            "controller.force_pi.kp = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0] must be 1 values",
        ),
        (
            c(nn_position=NnConfig(output_gain=[1.0] * 5)),
            "controller.nn_position.output_gain = [1.0, 1.0, 1.0, 1.0, 1.0] must be 6 values",
        ),
        (
            c(nn_position=NnConfig(learning_rate=[0.1] * 5)),
            "controller.nn_position.learning_rate = [0.1, 0.1, 0.1, 0.1, 0.1] must be 6 values",
        ),
        (
            c(nn_position=NnConfig(input_scale=[-1.0] * 9)),
            "controller.nn_position.input_scale = [-1.0",
        ),
        (
            c(nn_position=NnConfig(error_clip=[0.1] * 5)),
            "controller.nn_position.error_clip = [0.1, 0.1, 0.1, 0.1, 0.1] must be 6 values",
        ),
    ]
    for config, message in cases:
        assert refused(config).startswith(message)


def test_small_positive_values_are_accepted():
    c(observer_bandwidth=0.5, f_d=0.5, unload_force=0.5).validate()
    ForcePiConfig(integral_limit=0.5).validate()


def test_which_presets_have_the_nn_compensators():
    assert {c: uses_nn(c) for c in CONTROLLERS} == {
        "pid": False,
        "pid-nn": True,
        "pid-tuned": False,
        "pid-tuned-nn": True,
        "pid-nn-lyapunov": True,
    }
