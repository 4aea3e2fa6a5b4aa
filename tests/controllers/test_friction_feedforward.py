"""The friction feed-forward block: its torque against the model, its wiring from the
identified cell, and a clear word when nothing was identified."""

import dataclasses

import numpy as np
import pytest

from afp_drake.cell.config import IdentifiedCell
from afp_drake.controllers.friction_feedforward import FrictionFeedforward, from_identified
from afp_drake.errors import AfpInputError


def test_torque_is_the_identified_model_at_the_desired_speed():
    ff = FrictionFeedforward([2.0, 1.0], [3.0, 1.0], [10.0, 5.0], [0.05, 0.1], 0.02)
    context = ff.CreateDefaultContext()
    v = np.array([0.2, -0.01])
    ff.GetInputPort("v_d").FixValue(context, v)
    out = ff.GetOutputPort("tau_ff").Eval(context)
    level = np.array([2.0, 1.0]) + np.array([1.0, 0.0]) * np.exp(-((v / [0.05, 0.1]) ** 2))
    np.testing.assert_allclose(out, [10.0, 5.0] * v + level * np.tanh(v / 0.02), rtol=1e-12)
    ff.GetInputPort("v_d").FixValue(context, np.zeros(2))
    np.testing.assert_array_equal(ff.GetOutputPort("tau_ff").Eval(context), np.zeros(2))
    # odd in v: it opposes friction both ways
    np.testing.assert_allclose(ff.torque(-v), -ff.torque(v), rtol=1e-12)


def test_without_identified_friction_it_says_what_to_run():
    with pytest.raises(AfpInputError, match="afp-drake commission, or simulate --commission"):
        from_identified(IdentifiedCell(), 0.02, [])


def test_the_run_adds_it_to_gravity_compensation():
    from afp_drake.sim.diagram import build_afp_diagram
    from afp_drake.sim.resolve import resolve_config, with_values

    base = resolve_config("II", 3, "pid", None, {}, ()).config
    identified = IdentifiedCell(
        friction_coulomb=[7.0, 5.0, 6.0, 6.0, 2.0, 2.0],
        friction_static=[8.0, 6.0, 7.0, 7.0, 2.5, 2.5],
        friction_viscous=[15.0, 14.0, 18.0, 13.0, 4.5, 4.5],
        friction_stribeck_velocity=[0.05] * 6,
    )
    config = with_values(base, {"controller.friction_feedforward": True}, "test")
    config = dataclasses.replace(
        config, cell=dataclasses.replace(config.cell, identified=identified)
    )
    diagram, handles = build_afp_diagram(config)
    ff = handles.systems["friction_feedforward"]
    context = diagram.CreateDefaultContext()
    ff_context = ff.GetMyContextFromRoot(context)
    total = diagram.GetSubsystemByName("tau_feedforward")
    gravity = handles.systems["gravity_compensation"]
    np.testing.assert_allclose(
        total.get_output_port().Eval(total.GetMyContextFromRoot(context)),
        ff.GetOutputPort("tau_ff").Eval(ff_context)
        + gravity.get_output_port_generalized_force().Eval(gravity.GetMyContextFromRoot(context)),
        rtol=1e-12,
    )
    with pytest.raises(AfpInputError, match="friction_feedforward needs the identified"):
        build_afp_diagram(with_values(base, {"controller.friction_feedforward": True}, "test"))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ([1.0, 1.0], [1.0], [1.0, 1.0], [0.1, 0.1]),
            "FrictionFeedforward: static needs 2 finite values",
        ),
        (
            ([1.0, 1.0], [1.0, 1.0], [1.0, np.nan], [0.1, 0.1]),
            "FrictionFeedforward: viscous needs 2 finite values",
        ),
        (
            ([1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [0.1]),
            "FrictionFeedforward: stribeck_velocity needs 2 finite values",
        ),
        (
            ([1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [0.1, 0.0]),
            "FrictionFeedforward: the velocities v_s and v_ε must be > 0",
        ),
    ],
)
def test_bad_parameters_are_named(args, message):
    with pytest.raises(AfpInputError) as info:
        FrictionFeedforward(*args)
    assert str(info.value) == message


def test_a_zero_smoothing_velocity_is_refused():
    with pytest.raises(AfpInputError, match="^FrictionFeedforward: the velocities"):
        FrictionFeedforward([1.0], [1.0], [1.0], [0.1], 0.0)
    default = FrictionFeedforward([1.0], [1.0], [0.0], [0.1])
    assert default.torque(np.array([0.02]))[0] == pytest.approx(np.tanh(1.0))  # v_ε 0.02


class _Joint:
    def __init__(self, k):
        self.k = k

    def velocity_start(self):
        return self.k


def test_from_identified_puts_each_joint_at_its_velocity_index_and_smooths_as_asked():
    identified = IdentifiedCell(
        friction_coulomb=[1.0, 2.0, 3.0],
        friction_static=[1.0, 2.0, 3.0],
        friction_viscous=[10.0, 20.0, 30.0],
        friction_stribeck_velocity=[0.1, 0.1, 0.1],
    )
    ff = from_identified(identified, 0.05, [_Joint(2), _Joint(0), _Joint(1)])
    v = np.array([0.05, 0.05, 0.05])
    expected = np.array([20.0, 30.0, 10.0]) * v + np.array([2.0, 3.0, 1.0]) * np.tanh(1.0)
    np.testing.assert_allclose(ff.torque(v), expected, rtol=1e-12)
    with pytest.raises(AfpInputError) as info:
        from_identified(IdentifiedCell(), 0.02, [])
    assert str(info.value) == (
        "controller.friction_feedforward needs the identified friction "
        "(cell.identified.friction_*: afp-drake commission, or simulate --commission)"
    )
