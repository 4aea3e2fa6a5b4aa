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
    ff.GetInputPort("v").FixValue(context, v)
    out = ff.GetOutputPort("tau_ff").Eval(context)
    level = np.array([2.0, 1.0]) + np.array([1.0, 0.0]) * np.exp(-((v / [0.05, 0.1]) ** 2))
    np.testing.assert_allclose(out, [10.0, 5.0] * v + level * np.tanh(v / 0.02), rtol=1e-12)
    ff.GetInputPort("v").FixValue(context, np.zeros(2))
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
    dynamics = handles.systems["dynamics_feedforward"]
    observer = handles.systems["disturbance_observer"]
    np.testing.assert_allclose(
        total.get_output_port().Eval(total.GetMyContextFromRoot(context)),
        ff.GetOutputPort("tau_ff").Eval(ff_context)
        + gravity.get_output_port_generalized_force().Eval(gravity.GetMyContextFromRoot(context))
        + dynamics.get_output_port().Eval(dynamics.GetMyContextFromRoot(context))
        + observer.GetOutputPort("tau_comp").Eval(observer.GetMyContextFromRoot(context)),
        rtol=1e-12,
    )
    # The dynamics feed-forward supplies the model's damping D q̇_d: the friction
    # feed-forward's viscous term is what the identification found beyond it, once.
    v = np.full(6, 0.5)  # rad/s, where the Coulomb level is its sliding value
    urdf_damping = np.array([15.7, 13.9, 17.9, 13.6, 4.5, 4.7])
    level = np.array(identified.friction_coulomb)
    expected = (np.array(identified.friction_viscous) - urdf_damping) * v + level
    np.testing.assert_allclose(ff.torque(v), expected, rtol=1e-9)
    alone = build_afp_diagram(
        with_values(config, {"controller.dynamics_feedforward": False}, "test")
    )[1].systems["friction_feedforward"]
    np.testing.assert_allclose(
        alone.torque(v), np.array(identified.friction_viscous) * v + level, rtol=1e-9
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


def _track_sine(friction: bool, feedforward: bool) -> float:
    """RMS error (m) of a PD-held slider following 0.05 sin(2π·0.5 t) m for 4 s, against
    Coulomb + Stribeck friction on its joint, with the feed-forward of that very model."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import (
        Adder,
        ConstantVectorSource,
        Demultiplexer,
        Multiplexer,
        Sine,
        VectorLogSink,
    )

    from afp_drake.cell.disturbances import JointFriction
    from afp_drake.controllers import JointPid
    from tests.controllers.one_dof import SLIDER_URDF, TIME_STEP

    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(TIME_STEP))
    Parser(plant).AddModelsFromString(SLIDER_URDF, "urdf")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    state = builder.AddSystem(Demultiplexer([1, 1]))
    builder.Connect(plant.get_state_output_port(), state.get_input_port())
    coulomb, static, v_s = [2.0], [2.4], [0.05]
    tau_f = builder.AddSystem(
        JointFriction(coulomb if friction else [0.0], static if friction else [0.0], v_s[0], 0.02)
    )
    builder.Connect(state.get_output_port(1), tau_f.GetInputPort("v"))
    builder.Connect(tau_f.get_output_port(), plant.get_applied_generalized_force_input_port())
    sine = builder.AddSystem(Sine(0.05, 2 * np.pi * 0.5, 0.0, 1))
    pid = builder.AddSystem(JointPid([100.0], [0.0], [20.0], time_step=TIME_STEP))
    for name, port in (
        ("q", state.get_output_port(0)),
        ("v", state.get_output_port(1)),
        ("q_d", sine.get_output_port(0)),
        ("v_d", sine.get_output_port(1)),
    ):
        builder.Connect(port, pid.GetInputPort(name))
    total = builder.AddSystem(Adder(2, 1))
    builder.Connect(pid.GetOutputPort("tau_pid"), total.get_input_port(0))
    ff = builder.AddSystem(FrictionFeedforward(coulomb, static, [0.0], v_s, 0.02))
    builder.Connect(sine.get_output_port(1), ff.GetInputPort("v"))
    if feedforward:
        builder.Connect(ff.GetOutputPort("tau_ff"), total.get_input_port(1))
    else:
        zero = builder.AddSystem(ConstantVectorSource([0.0]))
        builder.Connect(zero.get_output_port(), total.get_input_port(1))
    builder.Connect(total.get_output_port(), plant.get_actuation_input_port())
    log = builder.AddSystem(VectorLogSink(2))
    both = builder.AddSystem(Multiplexer([1, 1]))
    builder.Connect(state.get_output_port(0), both.get_input_port(0))
    builder.Connect(sine.get_output_port(0), both.get_input_port(1))
    builder.Connect(both.get_output_port(), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(4.0)
    data = log.FindLog(simulator.get_context()).data()
    return float(np.sqrt(np.mean((data[0] - data[1]) ** 2)))


def test_on_a_single_joint_it_cancels_the_friction_it_models():
    ideal = _track_sine(friction=False, feedforward=False)
    rough = _track_sine(friction=True, feedforward=False)
    compensated = _track_sine(friction=True, feedforward=True)
    # measured: 3.25, 14.6 and 3.06 mm
    assert rough > 3.0 * ideal  # the friction costs the tracking
    assert compensated < 1.2 * ideal, (ideal, rough, compensated)


def test_the_force_feedforward_adds_f_d_to_the_force_branch():
    from afp_drake.sim.diagram import build_afp_diagram
    from afp_drake.sim.resolve import resolve_config, with_values

    base = resolve_config("II", 3, "pid-nn", None, {}, ()).config
    diagram, handles = build_afp_diagram(
        with_values(base, {"controller.force_feedforward": True}, "test")
    )
    context = diagram.CreateDefaultContext()
    total = diagram.GetSubsystemByName("u_f_feedforward")
    nn_f = handles.systems["nn_force"]
    f_d = handles.systems["f_d"]
    u = nn_f.GetOutputPort("u").Eval(nn_f.GetMyContextFromRoot(context))
    f = f_d.get_output_port().Eval(f_d.GetMyContextFromRoot(context))
    np.testing.assert_allclose(
        total.get_output_port().Eval(total.GetMyContextFromRoot(context)), u + f, rtol=1e-12
    )
    assert f[0] == base.controller.f_d
    joint = with_values(
        base, {"controller.selection_mode": "joint", "controller.force_feedforward": True}, "t"
    )
    with pytest.raises(AfpInputError, match="force_feedforward adds f_d along the contact"):
        joint.controller.validate()
