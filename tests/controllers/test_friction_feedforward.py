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
