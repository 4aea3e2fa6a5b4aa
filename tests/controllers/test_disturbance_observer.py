"""The disturbance observer: its estimate of a known joint torque in closed form, the
contact wrench the F/T sensor reads kept out of it, and, in the AFP cell, its estimate
against the true joint friction."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource, Demultiplexer

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import FT_WELD_JOINT, nominal_model_plant
from afp_drake.controllers.disturbance_observer import DisturbanceObserver
from afp_drake.errors import AfpInputError

Q0 = [0.2, 0.5, 1.0, 0.1, 0.6, 0.2]
BANDWIDTH = 50.0  # rad/s
T_S = 1e-3


def _bench(tau_dist, wrench_W=None, measured=True, damping_factor=1.0, tau_model=None):
    """The arm under gravity compensation with a constant joint torque tau_dist and an
    optional wrench wrench_W on the tool at S (force, moment about S, in W); the
    observer reads wrench_W when `measured`, zero otherwise."""
    config = CellConfig()
    builder = DiagramBuilder()
    plant = builder.AddSystem(nominal_model_plant(config))
    model = nominal_model_plant(config)
    S_model = model.GetJointByName(FT_WELD_JOINT).frame_on_child()
    observer = builder.AddSystem(DisturbanceObserver(model, S_model, BANDWIDTH, T_S))
    gravity = builder.AddSystem(
        InverseDynamics(model, InverseDynamics.InverseDynamicsMode.kGravityCompensation)
    )
    builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
    builder.Connect(gravity.get_output_port(), plant.get_actuation_input_port())
    builder.Connect(gravity.get_output_port(), observer.GetInputPort("tau"))
    source = builder.AddSystem(ConstantVectorSource(np.asarray(tau_dist, float)))
    builder.Connect(source.get_output_port(), plant.get_applied_generalized_force_input_port())
    state = builder.AddSystem(Demultiplexer([6, 6]))
    builder.Connect(plant.get_state_output_port(), state.get_input_port())
    builder.Connect(state.get_output_port(0), observer.GetInputPort("q"))
    builder.Connect(state.get_output_port(1), observer.GetInputPort("v"))
    if tau_model is not None:
        model_source = builder.AddSystem(ConstantVectorSource(np.asarray(tau_model, float)))
        builder.Connect(model_source.get_output_port(), observer.GetInputPort("tau_model"))
    w = np.zeros(6) if wrench_W is None else np.asarray(wrench_W, float)
    reading = builder.AddSystem(ConstantVectorSource(w if measured else np.zeros(6)))
    builder.Connect(reading.get_output_port(), observer.GetInputPort("wrench_W"))
    if wrench_W is not None:
        S = plant.GetJointByName(FT_WELD_JOINT).frame_on_child()
        force = ExternallyAppliedSpatialForce()
        force.body_index = S.body().index()
        force.p_BoBq_B = S.GetFixedPoseInBodyFrame().translation()
        force.F_Bq_W = SpatialForce(tau=w[3:], f=w[:3])
        applied = builder.AddSystem(ConstantValueSource(AbstractValue.Make([force])))
        builder.Connect(applied.get_output_port(), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, Q0)
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities():
            joint.SetDampingVector(plant_context, joint.default_damping_vector() * damping_factor)
    return simulator, plant, model, observer


def _estimate(simulator, observer, t):
    simulator.AdvanceTo(t)
    context = observer.GetMyContextFromRoot(simulator.get_context())
    return observer.GetOutputPort("tau_dist").Eval(context)


def test_a_constant_joint_torque_is_estimated_as_the_sampled_low_pass_says():
    tau_dist = np.array([0.0, 2.0, 0.0, -1.0, 1.5, 0.0])
    simulator, plant, _, observer = _bench(tau_dist)
    a = 1.0 - np.exp(-BANDWIDTH * T_S)
    for t in (0.002, 0.01, 0.05, 0.2):
        k = round(t / T_S) - 1  # the first sample only stores q, v and τ
        r = _estimate(simulator, observer, t)
        np.testing.assert_allclose(r, tau_dist * (1.0 - (1.0 - a) ** k), atol=1e-9)
    # the arm moved under it: the estimate is not a rest-only coincidence
    v = plant.GetVelocities(plant.GetMyContextFromRoot(simulator.get_context()))
    assert np.abs(v).max() > 0.1
    context = observer.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_allclose(observer.GetOutputPort("tau_comp").Eval(context), -r, rtol=1e-12)
    observer.set_parameter(context, "gain", 0.5)
    np.testing.assert_allclose(
        observer.GetOutputPort("tau_comp").Eval(context), -0.5 * r, rtol=1e-12
    )


def test_with_a_model_of_the_disturbance_it_estimates_what_the_model_misses():
    tau_dist = np.array([0.0, 2.0, 0.0, -1.0, 1.5, 0.0])
    tau_model = np.array([0.0, -1.5, 0.0, 1.0, -1.5, 0.5])  # the feed-forward's share
    simulator, _, _, observer = _bench(tau_dist, tau_model=tau_model)
    r = _estimate(simulator, observer, 0.3)
    np.testing.assert_allclose(r, tau_dist + tau_model, atol=1e-5)


def test_the_contact_wrench_the_sensor_reads_is_left_to_the_force_loop():
    w = np.array([3.0, -2.0, 10.0, 0.2, -0.3, 0.1])  # N, N·m about S, in W
    simulator, plant, model, observer = _bench(np.zeros(6), wrench_W=w)
    np.testing.assert_allclose(_estimate(simulator, observer, 0.3), 0.0, atol=1e-8)
    # unmeasured, the same wrench is a disturbance: J_Sᵀ w at the pose, low-passed
    simulator, plant, model, observer = _bench(np.zeros(6), wrench_W=w, measured=False)
    simulator.AdvanceTo(0.3)
    r_then = observer.GetOutputPort("tau_dist").Eval(
        observer.GetMyContextFromRoot(simulator.get_context())
    )
    context = model.CreateDefaultContext()
    model.SetPositions(
        context, plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()))
    )
    from pydrake.multibody.tree import JacobianWrtVariable

    S = model.GetJointByName(FT_WELD_JOINT).frame_on_child()
    J = model.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, S, np.zeros(3), model.world_frame(), model.world_frame()
    )
    expected = J[3:].T @ w[:3] + J[:3].T @ w[3:]
    # the pose moves over the low-pass's lag: a few % of the torque
    np.testing.assert_allclose(r_then, expected, atol=0.05 * np.abs(expected).max())


def test_a_damping_the_model_does_not_know_is_estimated():
    """The plant's joints 1.5× as damped as the model's: r → −0.5 D v."""
    simulator, plant, _, observer = _bench(np.array([0, 0, 0, 0, 1.5, 0.0]), damping_factor=1.5)
    r = _estimate(simulator, observer, 0.5)
    v = plant.GetVelocities(plant.GetMyContextFromRoot(simulator.get_context()))
    expected = np.array([0, 0, 0, 0, 1.5, 0]) - 0.5 * observer.damping * v
    np.testing.assert_allclose(r, expected, atol=0.03 * np.abs(expected).max())
    assert abs(expected[4] - 1.5) > 0.1  # the damping's share is measurable


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bandwidth": 2000.0}, "bandwidth = \\[2000.0.*above 1/t_s = 1000 rad/s"),
        ({"bandwidth": 0.0}, "bandwidth must be > 0"),
        ({"gain": 1.5}, "gain = 1.5 must be in \\[0, 1\\]"),
        ({"gain": -0.1}, "gain must be >= 0"),
        ({"time_step": 0.0}, "time_step must be > 0"),
    ],
)
def test_bad_arguments_are_named(kwargs, message):
    model = nominal_model_plant(CellConfig())
    S = model.GetJointByName(FT_WELD_JOINT).frame_on_child()
    with pytest.raises(AfpInputError, match="^DisturbanceObserver: " + message):
        DisturbanceObserver(model, S, **kwargs)


def test_one_steps_residual_is_the_torque_that_explains_the_step():
    """From a moving state (q, v_prev), under a drive torque and a wrench at S, the step to
    the v_k that M (v_k − v_prev)/t_s + C v_prev = τ + τ_g + J_Sᵀ[M_S; F] + τ_d − D v_k
    gives implies exactly τ_d: the model's M, C, τ_g and Jacobian taken from Drake one
    by one, the wrench [F; M about S] onto the Jacobian's [ω; v] rows."""
    model = nominal_model_plant(CellConfig())
    S = model.GetJointByName(FT_WELD_JOINT).frame_on_child()
    observer = DisturbanceObserver(model, S, BANDWIDTH, T_S)
    rng = np.random.default_rng(3)
    q, v_prev = np.asarray(Q0), rng.uniform(-0.5, 0.5, 6)
    tau, tau_d = rng.uniform(-10, 10, 6), np.array([1.5, -2.0, 0.7, 0.3, -0.4, 0.25])
    wrench_W = np.array([3.0, -2.0, 8.0, 0.2, -0.1, 0.05])  # F (N), M about S (N·m), in W
    context = model.CreateDefaultContext()
    model.SetPositions(context, q)
    model.SetVelocities(context, v_prev)
    M = model.CalcMassMatrix(context)
    Cv = model.CalcBiasTerm(context)
    tau_g = model.CalcGravityGeneralizedForces(context)
    J = model.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, S, np.zeros(3), model.world_frame(), model.world_frame()
    )
    tau_ext = J[3:].T @ wrench_W[:3] + J[:3].T @ wrench_W[3:]
    D = np.diag([model.GetJointByName(f"joint{i}").default_damping() for i in range(1, 7)])
    assert np.diag(D).min() > 1.0
    # the implicit step in v_k (the damping acts on v_k)
    v = np.linalg.solve(M / T_S + D, M @ v_prev / T_S - Cv + tau_g + tau + tau_ext + tau_d)
    np.testing.assert_allclose(
        observer.residual(q, v_prev, v, tau, wrench_W), tau_d, rtol=1e-7, atol=1e-7
    )
    # at rest under gravity compensation alone: nothing to explain
    model.SetVelocities(context, np.zeros(6))
    np.testing.assert_allclose(
        observer.residual(q, np.zeros(6), np.zeros(6), -tau_g, np.zeros(6)), 0.0, atol=1e-9
    )
