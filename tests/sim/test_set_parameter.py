"""A gain changed through the library (`AfpSimulation.set_parameter`) is checked as the CLI's
`--set` checks it and recorded where a run's configuration is: `sim.config` and the
summary's `overrides`."""

import pytest
from numpy.testing import assert_allclose

from afp_drake.errors import AfpInputError
from afp_drake.sim.presets import preset
from afp_drake.sim.simulation import PARAMETER_FIELDS, AfpSimulation


@pytest.fixture(scope="module")
def sim():
    return AfpSimulation(preset("II", 3, "pid-nn"))


def test_a_gain_changed_in_the_library_is_in_the_config_the_context_and_the_summary(sim):
    kp = [90.0, 90.0, 50.0, 50.0, 50.0, 50.0]
    sim.set_parameter("joint_pid", "kp", kp)
    assert sim.config.controller.pid.kp == kp
    assert_allclose(sim.get_parameter("joint_pid", "kp"), kp)
    sim.set_parameter("nn_force", "learning_rate", 0.01)  # a number for every channel
    assert sim.config.controller.nn_force.learning_rate == [0.01]
    result = sim.run(0.01)
    assert f"controller.pid.kp = {kp} (set_parameter)" in result.summary["overrides"]
    assert (
        "controller.nn_force.learning_rate = [0.01] (set_parameter)" in result.summary["overrides"]
    )
    sim.reset()  # parameters survive a reset, and so does the record
    assert sim.config.controller.pid.kp == kp


@pytest.mark.parametrize(
    "system, name, value, field",
    [
        ("joint_pid", "ki", -1.0, "controller.pid.ki"),
        ("force_pi", "kp", [-4.0], "controller.force_pi.kp"),
        ("nn_position", "output_gain", 0.0, "controller.nn_position.output_gain"),
        ("contact_state", "f_off", 5.0, "controller.contact_f_off"),  # above f_on
    ],
)
def test_a_bad_value_is_refused_naming_the_field_and_changes_nothing(
    sim, system, name, value, field
):
    before_context = sim.get_parameter(system, name)
    before_config = sim.config
    with pytest.raises(AfpInputError, match=rf"set_parameter\('{system}', '{name}'\).*{field}"):
        sim.set_parameter(system, name, value)
    assert_allclose(sim.get_parameter(system, name), before_context)
    assert sim.config is before_config


def test_a_scalar_field_takes_a_number_or_a_one_element_vector(sim):
    sim.set_parameter("contact_state", "f_on", [0.6])
    assert sim.config.controller.contact_f_on == 0.6
    sim.set_parameter("contact_state", "dwell", 12)
    assert sim.config.controller.contact_dwell == 12
    with pytest.raises(AfpInputError, match="one number"):
        sim.set_parameter("contact_state", "f_on", [0.6, 0.7])


def test_an_unknown_parameter_names_the_valid_ones(sim):
    with pytest.raises(AfpInputError, match="unknown parameter 'kq'; valid: kp, ki, kd"):
        sim.set_parameter("joint_pid", "kq", 1.0)


def test_every_mapped_parameter_is_a_parameter_of_its_block_and_a_config_field(sim):
    from afp_drake.sim.resolve import field_type

    checked = 0
    for (system, name), key in PARAMETER_FIELDS.items():
        if system in sim.handles.systems and name in sim.system(system).parameter_names():
            field_type(key)  # raises if the key is not a field
            checked += 1
    assert checked >= 20  # PID, PI, both nets (backprop), contact state, perturbation
