"""ContactState: hysteresis between approach, in contact and lost."""

import math

import pytest
from pydrake.systems.analysis import Simulator

from afp_drake.controllers import ContactState
from afp_drake.controllers.contact_state import APPROACH, IN_CONTACT, LOST, next_phase
from afp_drake.errors import AfpInputError

F_ON, F_OFF = 1.0, 0.5


@pytest.mark.parametrize(
    "phase, f_n, expected",
    [
        (APPROACH, 0.9, APPROACH),
        (APPROACH, 1.0, IN_CONTACT),  # at f_on
        (IN_CONTACT, 0.6, IN_CONTACT),  # inside the band: stays
        (IN_CONTACT, 0.5, IN_CONTACT),  # at f_off: not below it
        (IN_CONTACT, 0.49, LOST),
        (LOST, 0.9, LOST),  # inside the band: stays lost
        (LOST, 1.2, IN_CONTACT),
        (IN_CONTACT, math.nan, IN_CONTACT),  # a NaN sample changes nothing
        (APPROACH, math.nan, APPROACH),
    ],
)
def test_transition_table(phase, f_n, expected):
    assert next_phase(phase, f_n, F_ON, F_OFF) == expected


def test_a_run_through_the_phases_counts_losses():
    dut = ContactState(F_ON, F_OFF)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    forces = [0.0, 0.7, 1.1, 0.8, 0.6, 0.4, 0.8, 1.5, 0.3, 2.0]
    phases = [
        APPROACH,
        APPROACH,
        IN_CONTACT,
        IN_CONTACT,
        IN_CONTACT,
        LOST,
        LOST,
        IN_CONTACT,
        LOST,
        IN_CONTACT,
    ]
    for k, (f_n, expected) in enumerate(zip(forces, phases, strict=True)):
        dut.GetInputPort("f_n").FixValue(context, [f_n])
        # The outputs follow the sample's force at once (feedthrough of f_n).
        assert dut.GetOutputPort("contact_state").Eval(context)[0] == expected, k
        assert dut.GetOutputPort("in_contact").Eval(context)[0] == float(expected == IN_CONTACT)
        simulator.AdvanceTo((k + 1) * 1e-3)
    assert dut.GetOutputPort("contact_losses").Eval(context)[0] == 2.0


def test_thresholds_are_parameters():
    dut = ContactState(F_ON, F_OFF)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("f_n").FixValue(context, [3.0])
    assert dut.GetOutputPort("in_contact").Eval(context)[0] == 1.0
    dut.set_parameter(context, "f_on", 5.0)
    assert dut.GetOutputPort("in_contact").Eval(context)[0] == 0.0


@pytest.mark.parametrize(
    "kwargs, name",
    [(dict(f_on=1.0, f_off=1.0), "f_off"), (dict(f_on=-1.0), "f_on"), (dict(f_off=-0.1), "f_off")],
)
def test_bad_arguments_raise_one_clear_error(kwargs, name):
    with pytest.raises(AfpInputError, match=f"ContactState: {name}"):
        ContactState(**kwargs)


def test_dwell_ignores_short_spikes_and_switches_after_the_dwell():
    """With dwell = 3 a 2-sample spike over f_on (the tool's inertia in free motion) is not
    contact; three samples are, and losing contact needs three samples under f_off."""
    dut = ContactState(F_ON, F_OFF, dwell=3)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    forces = [0.0, 2.0, 2.0, 0.0, 2.0, 2.0, 2.0, 0.1, 0.1, 2.0, 0.1, 0.1, 0.1]
    phases = [
        APPROACH,
        APPROACH,
        APPROACH,
        APPROACH,
        APPROACH,
        APPROACH,
        IN_CONTACT,
        IN_CONTACT,
        IN_CONTACT,
        IN_CONTACT,
        IN_CONTACT,
        IN_CONTACT,
        LOST,
    ]
    for k, (f_n, expected) in enumerate(zip(forces, phases, strict=True)):
        dut.GetInputPort("f_n").FixValue(context, [f_n])
        assert dut.GetOutputPort("contact_state").Eval(context)[0] == expected, k
        simulator.AdvanceTo((k + 1) * 1e-3)
    assert dut.GetOutputPort("contact_losses").Eval(context)[0] == 1.0


@pytest.mark.parametrize("dwell", [0, 1.5, -2])
def test_bad_dwell_is_named(dwell):
    with pytest.raises(AfpInputError, match="dwell"):
        ContactState(F_ON, F_OFF, dwell=dwell)


def test_disarmed_is_approach_and_a_planned_lift_off_is_not_a_loss():
    dut = ContactState(F_ON, F_OFF)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    dut.GetInputPort("armed").FixValue(context, [1.0])
    for k, (f_n, armed, expected) in enumerate(
        [(2.0, 1.0, IN_CONTACT), (2.0, 0.0, APPROACH), (0.0, 0.0, APPROACH), (2.0, 1.0, IN_CONTACT)]
    ):
        dut.GetInputPort("f_n").FixValue(context, [f_n])
        dut.GetInputPort("armed").FixValue(context, [armed])
        assert dut.GetOutputPort("contact_state").Eval(context)[0] == expected, k
        simulator.AdvanceTo((k + 1) * 1e-3)
    assert dut.GetOutputPort("contact_losses").Eval(context)[0] == 0.0
