"""The compiled kernels (afp_drake/controllers/kernels.py) against the numpy references:
each block built with compiled=True and compiled=False, the same random inputs, state and
time, the same outputs and the same state after its updates, to 1e-12. Edge cases: the
first sample (no history), channels at fault (non-finite input, weights beyond the bound,
diverged before), the error clip, learning off, the plant-sign estimate, saturation of the
mixer, every branch of its handover, a singular Jacobian without damping; the PID's
saturation and its three anti-windup modes."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator

from afp_drake.controllers import (
    FORCE_INPUT_SCALE,
    BackpropCompensator,
    HybridPositionReference,
    JointPid,
    SelectionMixer,
    kernels,
)
from afp_drake.controllers import neural_net as nn
from afp_drake.planning.task_frame import jacobian_in_task_frame

RTOL, ATOL = 1e-12, 1e-12


def _outputs(system, context):
    return {
        system.get_output_port(i).get_name(): np.array(
            system.get_output_port(i).Eval(context), dtype=float
        )
        for i in range(system.num_output_ports())
    }


def _assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for name in a:
        assert_allclose(a[name], b[name], rtol=RTOL, atol=ATOL, err_msg=name)


# --- the NN compensator -------------------------------------------------------------------
def _nn_pair(n, **kwargs):
    return [BackpropCompensator(n, compiled=c, **kwargs) for c in (True, False)]


def _nn_context(dut, rng, n, primed, inputs_nan=False, learning=1.0, weights_scale=1.5):
    context = dut.CreateDefaultContext()
    x_d, x, u_c = rng.normal(0, 1, n), rng.normal(0, 1, n), rng.normal(0, 20, n)
    if inputs_nan:
        x[0] = np.nan
    dut.GetInputPort("x_d").FixValue(context, x_d)
    dut.GetInputPort("x").FixValue(context, x)
    dut.GetInputPort("u_c").FixValue(context, u_c)
    if learning is not None:
        dut.GetInputPort("learning_enabled").FixValue(context, [learning])
    weights = rng.uniform(-weights_scale, weights_scale, (n, nn.N_WEIGHTS))
    dut.set_weights(context, weights)
    signals = np.zeros((8, n))
    signals[:5] = rng.normal(0, 1, (5, n)) * np.array([[1], [1], [20], [20], [20]])
    signals[5] = rng.choice([-1.0, 1.0], n)
    signals[7] = 1.0 if primed else 0.0
    return context, signals


def _run_pair(pair, rng_seed, n, steps=4, signals_edit=None, **context_kwargs):
    results = []
    for dut in pair:
        rng = np.random.default_rng(rng_seed)
        context, signals = _nn_context(dut, rng, n, **context_kwargs)
        if signals_edit is not None:
            signals_edit(signals)
        context.SetDiscreteState(dut.signals_state_index, signals.ravel())
        trace = [_outputs(dut, context)]
        simulator = Simulator(dut, context)
        for k in range(1, steps + 1):
            simulator.AdvanceTo(k * dut.time_step)
            trace.append(
                _outputs(dut, context)
                | {"weights": dut.get_weights(context)}
                | {f"signal {k}": v for k, v in dut.get_signals(context).items()}
            )
        results.append(trace)
    for now, ref in zip(*results, strict=True):
        _assert_same(now, ref)
    return results[0]


@pytest.mark.parametrize("n", [1, 6])
@pytest.mark.parametrize("activation", ["bipolar", "sigmoid"])
@pytest.mark.parametrize("primed", [False, True])
def test_nn_matches_numpy(n, activation, primed):
    pair = _nn_pair(n, activation=activation, learning_rate=0.3, output_gain=np.linspace(2, 10, n))
    assert pair[0].compiled and not pair[1].compiled
    trace = _run_pair(pair, 1, n, primed=primed)
    assert not np.allclose(trace[-1]["weights"], trace[1]["weights"])  # it learned


@pytest.mark.parametrize("n", [1, 6])
def test_nn_error_clip_and_plant_sign_estimate_match(n):
    pair = _nn_pair(
        n,
        learning_rate=0.5,
        error_clip=0.05,
        estimate_plant_sign=True,
        input_scale=FORCE_INPUT_SCALE,
    )

    def some_u_steady(signals):  # Δu below the threshold keeps the held sign
        signals[4, 0] = signals[3, 0] + 1e-12

    _run_pair(pair, 2, n, primed=True, signals_edit=some_u_steady)


@pytest.mark.parametrize("n", [1, 6])
def test_nn_channels_at_fault_match(n):
    # A NaN input, and weights that leave the bound at the first step.
    pair = _nn_pair(n, learning_rate=50.0, weight_bound=2.0)
    trace = _run_pair(pair, 3, n, primed=True, inputs_nan=True, weights_scale=1.99)
    assert trace[0]["diverged"][0] == 1.0 and trace[0]["tau_nn"][0] == 0.0
    assert trace[-1]["diverged"].all()  # every channel tripped the bound


@pytest.mark.parametrize("n", [1, 6])
def test_nn_diverged_before_and_learning_off_match(n):
    def diverged_first(signals):
        signals[6, 0] = 1.0

    for learning in (0.0, None):
        pair = _nn_pair(n, learning_rate=0.2)
        _run_pair(pair, 4, n, primed=True, learning=learning, signals_edit=diverged_first)
    pair = _nn_pair(n, learning_rate=0.2, learning_frozen=True)
    trace = _run_pair(pair, 5, n, primed=False)
    assert_allclose(trace[-1]["weights"], trace[1]["weights"], rtol=0, atol=0)


def test_nn_forward_kernel_is_the_network():
    """Directly against neural_net.forward and backprop_increment, random weights."""
    rng = np.random.default_rng(6)
    n = 6
    weights = rng.uniform(-2, 2, (n, nn.N_WEIGHTS))
    x_d, x, u_c = rng.normal(0, 1, (3, n))
    signals = np.zeros(8 * n)  # not primed: delayed inputs = current ones
    scale = np.append(nn.JOINT_INPUT_SCALE, 1.0)
    gain, rate = np.full(n, 7.0), np.full(n, 0.01)
    chan = np.vstack((gain, 2 * rate * gain, np.full(n, np.inf), np.ones(n)))
    fw = kernels.nn_forward(weights.ravel(), signals, x_d, x, u_c, scale, chan, True)
    raw = np.stack([x_d, x_d, x, x, u_c, u_c, u_c, u_c, x_d - x], axis=1)
    x_aug = nn.augment(raw * nn.JOINT_INPUT_SCALE)
    h, o, tau = nn.forward(weights, x_aug, gain, "bipolar")
    assert_allclose(fw[:, kernels.FW_X : kernels.FW_X + 10], x_aug, rtol=RTOL, atol=ATOL)
    assert_allclose(fw[:, kernels.FW_H : kernels.FW_H + 3], h, rtol=RTOL, atol=ATOL)
    assert_allclose(fw[:, kernels.FW_TAU], tau, rtol=RTOL, atol=ATOL)
    out = kernels.nn_backprop_update(
        weights.ravel(), signals, fw, x_d, x, u_c, chan, 100.0, True, False
    )
    increment = nn.backprop_increment(
        weights, x_aug, h, o, x_d - x, np.ones(n), gain, rate, "bipolar"
    )
    assert_allclose(out[: n * nn.N_WEIGHTS], (weights + increment).ravel(), rtol=RTOL, atol=ATOL)
    assert out[-1] == 1.0


# --- the selection mixer ------------------------------------------------------------------
def _jacobian(seed):
    rng = np.random.default_rng(seed)
    J = rng.uniform(-0.6, 0.6, (6, 6))
    J[3:] = rng.uniform(-1.0, 1.0, (3, 6))
    return J


def _mixer_outputs(compiled, J, tau_q, u_f, h=None, t=0.0, enabled=1.0, ff=None, **kw):
    dut = SelectionMixer(compiled=compiled, **kw)
    context = dut.CreateDefaultContext()
    context.SetTime(t)
    dut.GetInputPort("tau_q").FixValue(context, tau_q)
    dut.GetInputPort("u_f").FixValue(context, [u_f])
    dut.GetInputPort("J_C").FixValue(context, J.ravel())
    dut.GetInputPort("selection_enabled").FixValue(context, [enabled])
    if ff is not None:
        dut.GetInputPort("tau_feedforward").FixValue(context, ff)
    if h is not None:
        context.SetDiscreteState(0, h)
    out = _outputs(dut, context)
    simulator = Simulator(dut, context)
    simulator.AdvanceTo(t + 2e-3)
    return out | {"state": context.get_discrete_state(0).get_value().copy()}


HANDOVER_STATES = {
    "none": None,
    "entering": np.r_[0.0, -1.0, np.zeros(12)],
    "leaving": np.r_[1.0, 0.3, np.linspace(-2, 2, 6), np.linspace(3, -3, 6)],
    "fading": np.r_[1.0, 0.28, np.linspace(-2, 2, 6), np.linspace(3, -3, 6)],
    "faded": np.r_[1.0, 0.1, np.linspace(-2, 2, 6), np.linspace(3, -3, 6)],
}


@pytest.mark.parametrize("state", list(HANDOVER_STATES))
@pytest.mark.parametrize("enabled", [0.0, 1.0])
@pytest.mark.parametrize("damping", [0.0, 0.01])
def test_mixer_matches_numpy(state, enabled, damping):
    rng = np.random.default_rng(7)
    J, tau_q, u_f = _jacobian(8), rng.normal(0, 10, 6), 12.0
    ff = rng.normal(0, 20, 6)
    kw = dict(damping=damping, handover_time=0.05)
    args = (J, tau_q, u_f, HANDOVER_STATES[state], 0.3, enabled, ff)
    _assert_same(_mixer_outputs(True, *args, **kw), _mixer_outputs(False, *args, **kw))


def test_mixer_saturation_and_no_handover_match():
    rng = np.random.default_rng(9)
    J, tau_q = _jacobian(10), rng.normal(0, 60, 6)  # several joints beyond the limits
    kw = dict(effort_limits=[64, 64, 64, 64, 19, 19])
    out = _mixer_outputs(True, J, tau_q, 300.0, **kw)
    _assert_same(out, _mixer_outputs(False, J, tau_q, 300.0, **kw))
    assert out["saturated_joints"][0] >= 2


def test_mixer_singular_jacobian_falls_back():
    J = _jacobian(11)
    J[:, 5] = 0.0  # J Jᵀ singular: no Cholesky without damping
    tau_q = np.linspace(-5, 5, 6)
    solution, ok = kernels.selection_mix(
        tau_q, 10.0, J, 2, 0.0, True, np.zeros(6), np.full(6, 64.0), np.zeros(14), 0.0, 0.0
    )
    assert not ok
    kw = dict(damping=0.0)
    _assert_same(
        _mixer_outputs(True, J, tau_q, 10.0, **kw), _mixer_outputs(False, J, tau_q, 10.0, **kw)
    )


# --- the hybrid reference -----------------------------------------------------------------
def _hybrid_outputs(compiled, J, rng_seed, damping, enabled=1.0):
    rng = np.random.default_rng(rng_seed)
    dut = HybridPositionReference(6, damping=damping, compiled=compiled)
    context = dut.CreateDefaultContext()
    for name in ("q_d", "v_d", "q", "v"):
        dut.GetInputPort(name).FixValue(context, rng.normal(0, 1, 6))
    dut.GetInputPort("J_C").FixValue(context, J.ravel())
    dut.GetInputPort("selection_enabled").FixValue(context, [enabled])
    return _outputs(dut, context)


@pytest.mark.parametrize("damping", [0.0, 0.01, 1.0])
@pytest.mark.parametrize("enabled", [0.0, 1.0])
def test_hybrid_reference_matches_numpy(damping, enabled):
    J = _jacobian(12)
    out = _hybrid_outputs(True, J, 13, damping, enabled)
    _assert_same(out, _hybrid_outputs(False, J, 13, damping, enabled))


def test_hybrid_reference_singular_without_damping_falls_back():
    J = _jacobian(14)
    J[:, 2] = 0.0
    zeros = np.zeros(6)
    _, ok = kernels.hybrid_reference(zeros, zeros, zeros, zeros, J, np.ones(6), 0.0)
    assert not ok
    _assert_same(_hybrid_outputs(True, J, 15, 0.0), _hybrid_outputs(False, J, 15, 0.0))


# --- the joint PID ------------------------------------------------------------------------
@pytest.mark.parametrize("anti_windup", ["clamp", "back_calculation", "none"])
def test_pid_matches_numpy(anti_windup):
    """Large errors: the output saturates and the clamp binds within the steps."""
    traces = []
    for compiled in (True, False):
        rng = np.random.default_rng(16)
        dut = JointPid(
            [70, 70, 40, 40, 40, 40],
            [500, 0.5, 0.5, 0.5, 0.5, 0],
            30,
            anti_windup=anti_windup,
            tau_limit=64.0,
            integral_limit=None if anti_windup != "clamp" else 2e-3,
            compiled=compiled,
        )
        context = dut.CreateDefaultContext()
        for name, scale in (("q_d", 1.0), ("q", 1.0), ("v_d", 1.0), ("v", 2.0)):
            dut.GetInputPort(name).FixValue(context, rng.normal(0, scale, 6))
        dut.set_integral(context, rng.normal(0, 1e-3, 6))
        simulator = Simulator(dut, context)
        trace = []
        for k in range(1, 5):
            simulator.AdvanceTo(k * dut.time_step)
            trace.append(_outputs(dut, context) | {"integral": dut.get_integral(context)})
        traces.append(trace)
    for now, ref in zip(*traces, strict=True):
        _assert_same(now, ref)
    assert np.abs(traces[0][-1]["tau_pid"]).max() == 64.0  # saturated
    if anti_windup == "clamp":
        assert np.abs(traces[0][-1]["integral"]).max() == 2e-3  # clamped


def test_task_frame_jacobian_kernel():
    rng = np.random.default_rng(17)
    J_W = rng.normal(0, 1, (6, 6))
    R_WT = RollPitchYaw(rng.uniform(-3, 3, 3)).ToRotationMatrix().matrix()
    expected = np.vstack([R_WT.T @ J_W[3:], R_WT.T @ J_W[:3]]).ravel()
    assert_allclose(jacobian_in_task_frame(J_W, R_WT.ravel()), expected, rtol=RTOL, atol=ATOL)
