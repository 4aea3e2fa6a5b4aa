"""The reference's dynamics feed-forward: its torque against Drake's own inverse dynamics,
its first-order hold against the exact torque between samples, and, closed loop on the
arm, the lag it removes from the paper's PID on a fast reference."""

import numpy as np
import pytest
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, Demultiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import nominal_model_plant
from afp_drake.controllers import JointPid
from afp_drake.controllers.dynamics_feedforward import (
    SAMPLE_PERIOD,
    dynamics_feedforward_source,
    inverse_dynamics,
    joint_damping,
    reference_torque,
    sample_times,
)
from afp_drake.errors import AfpInputError

Q0 = np.array([0.2, 0.5, 1.0, 0.1, 0.6, 0.2])
#: the URDF's joint damping, N·m·s/rad (models/lwa4p.urdf)
URDF_DAMPING = [15.7, 13.9, 17.9, 13.6, 4.5, 4.7]


@pytest.fixture(scope="module")
def model():
    return nominal_model_plant(CellConfig())


def _sweep(duration=1.5, amplitude=(0.8, -0.5, 0.6, 0.7, -0.6, 0.9)):
    """A fast joint-space reference from rest to rest: each joint moves `amplitude` rad
    and back (1.5 s: joint 1 peaks near 1.6 rad/s)."""
    T = np.linspace(0.0, duration, 7)
    shape = np.sin(np.pi * T / duration) ** 2
    Q = Q0[:, None] + np.outer(amplitude, shape)
    zero = np.zeros((6, 1))
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(T, Q, zero, zero)


def test_the_damping_is_the_urdf_s(model):
    assert joint_damping(model) == pytest.approx(URDF_DAMPING)


def test_the_torque_is_drake_s_inverse_dynamics_plus_the_damping(model):
    """A second way: MultibodyPlant.CalcInverseDynamics with no applied force is
    M(q)a + C(q, v)v; the damping D v is the block's own term."""
    rng = np.random.default_rng(3)
    context = model.CreateDefaultContext()
    forces = MultibodyForces(model)
    d = joint_damping(model)
    for _ in range(5):
        q, v, a = Q0 + rng.normal(0, 0.5, 6), rng.normal(0, 1, 6), rng.normal(0, 2, 6)
        tau = inverse_dynamics(model, context, q, v, a, d)
        model.SetPositions(context, q)
        model.SetVelocities(context, v)
        drake = model.CalcInverseDynamics(context, a, forces)
        assert tau == pytest.approx(drake + d * v, abs=1e-9)
        assert np.abs(d * v).max() > 1.0  # the damping is a real share of it


def test_the_hold_between_samples_stays_near_the_exact_torque(model):
    q_d = _sweep()
    torque = reference_torque(model, q_d)
    times = sample_times(q_d)
    assert np.diff(times).max() <= SAMPLE_PERIOD + 1e-12
    assert set(np.round(q_d.get_segment_times(), 12)) <= set(np.round(times, 12))
    context, d = model.CreateDefaultContext(), joint_damping(model)
    mid = 0.5 * (times[:-1] + times[1:])
    exact = np.array(
        [
            inverse_dynamics(
                model,
                context,
                q_d.value(t)[:, 0],
                q_d.derivative(1).value(t)[:, 0],
                q_d.derivative(2).value(t)[:, 0],
                d,
            )
            for t in mid
        ]
    )
    held = np.array([torque.value(t)[:, 0] for t in mid])
    scale = np.abs(exact).max(axis=0)
    assert scale.min() > 0.5  # every joint carries a torque worth holding
    assert (np.abs(held - exact).max(axis=0) <= 1e-3 * scale).all()


def _track(q_d, feedforward: bool, duration=2.0):
    """The arm (the model itself as plant) under the paper's PID and g(q), following q_d,
    with or without the feed-forward; the largest joint error over the run (rad)."""
    config = CellConfig()
    builder = DiagramBuilder()
    plant = builder.AddSystem(nominal_model_plant(config))
    model = nominal_model_plant(config)
    pid = builder.AddSystem(JointPid([70, 70, 40, 40, 40, 40], [0.5] * 6, [30] * 6))
    reference = builder.AddSystem(TrajectorySource(q_d, output_derivative_order=1))
    split_d = builder.AddSystem(Demultiplexer([6, 6]))
    split = builder.AddSystem(Demultiplexer([6, 6]))
    builder.Connect(reference.get_output_port(), split_d.get_input_port())
    builder.Connect(plant.get_state_output_port(), split.get_input_port())
    for k, name in enumerate(("q_d", "v_d")):
        builder.Connect(split_d.get_output_port(k), pid.GetInputPort(name))
    for k, name in enumerate(("q", "v")):
        builder.Connect(split.get_output_port(k), pid.GetInputPort(name))
    gravity = builder.AddSystem(
        InverseDynamics(model, InverseDynamics.InverseDynamicsMode.kGravityCompensation)
    )
    builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
    total = builder.AddSystem(Adder(3 if feedforward else 2, 6))
    builder.Connect(pid.GetOutputPort("tau_pid"), total.get_input_port(0))
    builder.Connect(gravity.get_output_port(), total.get_input_port(1))
    if feedforward:
        source = builder.AddSystem(dynamics_feedforward_source(model, q_d))
        builder.Connect(source.get_output_port(), total.get_input_port(2))
    builder.Connect(total.get_output_port(), plant.get_actuation_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), Q0)
    worst = 0.0
    for t in np.arange(0.01, duration, 0.01):
        simulator.AdvanceTo(t)
        q = plant.GetPositions(plant.GetMyContextFromRoot(context))
        worst = max(worst, np.abs(q_d.value(t)[:, 0] - q).max())
    return worst


def test_the_feed_forward_removes_the_pid_s_lag_on_a_fast_reference():
    """The paper's PID alone lags a fast reference by tens of mrad (the joints' damping
    and the reference's inertia torque are made up from the error); with the model's
    inverse dynamics fed forward the model-exact arm follows within a fraction of it."""
    q_d = _sweep()
    without, with_ff = _track(q_d, False), _track(q_d, True)
    assert without > 0.02
    assert with_ff < 0.1 * without


def test_past_the_end_it_holds_the_reference_at_rest(model):
    """The q_d source holds q_d past its end with q̇_d = 0 (TrajectorySource zeroes the
    derivatives there), so the torque that holds it is zero, even after a reference that
    ends moving."""
    T = np.array([0.0, 0.5, 1.0])
    moving = PiecewisePolynomial.FirstOrderHold(T, Q0[:, None] + np.outer([0.5] * 6, T))
    torque = reference_torque(model, moving)
    assert np.abs(torque.value(0.9)).max() > 1.0  # D q̇_d while it moves
    np.testing.assert_array_equal(torque.value(1.0 + SAMPLE_PERIOD), np.zeros((6, 1)))
    np.testing.assert_array_equal(torque.value(5.0), np.zeros((6, 1)))


def test_sample_times_cut_each_interval_to_the_period():
    """Every knot is a sample; an interval longer than the period is cut into equal parts
    of at most the period (an interval of exactly two periods into two)."""
    knots = np.array([0.0, 0.003, 0.013, 0.023])
    q_d = PiecewisePolynomial.FirstOrderHold(knots, np.outer(np.ones(6), knots))
    np.testing.assert_allclose(
        sample_times(q_d), [0.0, 0.003, 0.008, 0.013, 0.018, 0.023], rtol=0, atol=1e-15
    )
    np.testing.assert_allclose(sample_times(q_d, 0.02), knots, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        sample_times(q_d, 0.004),
        [
            0.0,
            0.003,
            0.003 + 0.01 / 3,
            0.003 + 0.02 / 3,
            0.013,
            0.013 + 0.01 / 3,
            0.013 + 0.02 / 3,
            0.023,
        ],
        rtol=0,
        atol=1e-15,
    )


def test_the_period_given_is_the_one_sampled(model):
    """reference_torque and the block sample at the period they are given, not the
    default: the torque's breaks are sample_times at that period (and one period past
    the end), and the block plays that torque back."""
    q_d = _sweep()
    torque = reference_torque(model, q_d, 0.02)
    breaks = np.append(sample_times(q_d, 0.02), q_d.end_time() + 0.02)
    np.testing.assert_allclose(torque.get_segment_times(), breaks, rtol=0, atol=1e-12)
    source = dynamics_feedforward_source(model, q_d, 0.02)
    context = source.CreateDefaultContext()
    for t in (0.11, 0.37, 0.74, 1.21):
        context.SetTime(t)
        np.testing.assert_allclose(
            source.get_output_port().Eval(context), torque.value(t)[:, 0], rtol=1e-12
        )
    # the default period's hold differs there (τ_ff is not linear between 20 ms samples)
    fine = reference_torque(model, q_d)
    assert max(np.abs(fine.value(t) - torque.value(t)).max() for t in (0.11, 0.37)) > 1e-3


def test_bad_input_names_what_is_wrong(model):
    T = np.array([0.0, 1.0])
    wrong = PiecewisePolynomial.FirstOrderHold(T, np.zeros((3, 2)))
    with pytest.raises(AfpInputError, match="3 rows"):
        reference_torque(model, wrong)
    # a matrix-valued q_d (6 × 2) is refused too, with the whole message
    matrix = PiecewisePolynomial(np.zeros((6, 2)))
    with pytest.raises(
        AfpInputError,
        match=r"^dynamics feed-forward: q_d has 6 rows; the model has 6 positions and 6 "
        r"velocities \(a joint-space model needs them equal\)$",
    ):
        reference_torque(model, matrix)
    with pytest.raises(AfpInputError, match="sample period"):
        sample_times(_sweep(), 0.0)
    with pytest.raises(
        AfpInputError,
        match=r"^dynamics feed-forward: q_d needs finite segment times \(a planned "
        r"trajectory, not a constant\)$",
    ):
        reference_torque(model, PiecewisePolynomial(np.zeros((6, 1))))
    nan = PiecewisePolynomial.FirstOrderHold(T, np.full((6, 2), np.nan))
    with pytest.raises(
        AfpInputError, match=r"^dynamics feed-forward: q_d or its derivatives are not finite"
    ):
        reference_torque(model, nan)
    # finite but beyond what the model's torque can hold (C(q, v)v overflows)
    huge = PiecewisePolynomial.FirstOrderHold(T, np.outer(np.ones(6), [0.0, 1e200]))
    with pytest.raises(
        AfpInputError,
        match=r"^dynamics feed-forward: the model gave a non-finite torque on q_d$",
    ):
        reference_torque(model, huge)
