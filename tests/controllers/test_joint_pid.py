"""JointPid: closed-loop response on a 1-DoF double integrator, gains in the Context,
anti-windup."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from one_dof import MASS, TIME_STEP, build_pid_bench
from pydrake.systems.analysis import Simulator
from scipy.linalg import expm

from afp_drake.controllers import JointPid
from afp_drake.errors import AfpInputError

KP, KI, KD = 70.0, 0.5, 30.0  # the paper's joint-1 gains
Q_STEP = 0.1  # m, step of the reference from rest at 0
DURATION = 2.0


def discrete_closed_loop(n_steps: int) -> np.ndarray:
    """q at t_k = k t_s from the closed form x_k = A^k x_0 of the sampled loop.

    State x = [q, v, I]. At sample k the PID gives τ = K_p(q_d − q) + K_i I − K_d v, the
    integral becomes I + t_s (q_d − q), and the plant (semi-implicit Euler, as a discrete
    MultibodyPlant without contact) v ← v + t_s τ/m, q ← q + t_s v.
    """
    h, m = TIME_STEP, MASS
    # Affine map x ← A x + b, written homogeneous in [q, v, I, 1].
    A = np.zeros((4, 4))
    A[2] = [-h, 0.0, 1.0, h * Q_STEP]  # I
    A[1] = [-h * KP / m, 1.0 - h * KD / m, h * KI / m, h * KP * Q_STEP / m]  # v
    A[0] = A[1] * h + np.array([1.0, 0.0, 0.0, 0.0])  # q ← q + h v_new
    A[3, 3] = 1.0
    x0 = np.array([0.0, 0.0, 0.0, 1.0])
    powers = [x0]
    for _ in range(n_steps - 1):
        powers.append(A @ powers[-1])
    return np.array(powers)[:, 0]


def continuous_closed_loop(times: np.ndarray) -> np.ndarray:
    """q(t) of m q̈ = K_p(q_d − q) + K_i ∫(q_d − q) − K_d q̇, by the matrix exponential."""
    # x = [q − q_d, v, I], ẋ = F x.
    F = np.array([[0.0, 1.0, 0.0], [-KP / MASS, -KD / MASS, KI / MASS], [-1.0, 0.0, 0.0]])
    x0 = np.array([-Q_STEP, 0.0, 0.0])
    return np.array([(expm(F * t) @ x0)[0] for t in times]) + Q_STEP


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def step_response():
    bench = build_pid_bench(JointPid([KP], [KI], [KD], time_step=TIME_STEP), Q_STEP, 0.0)
    simulator = Simulator(bench.diagram)
    simulator.AdvanceTo(DURATION)
    log = bench.state_log.FindLog(simulator.get_context())
    return log.sample_times(), log.data()[0]


def test_step_response_matches_the_sampled_closed_form(step_response):
    times, q = step_response
    expected = discrete_closed_loop(len(times))
    # Same arithmetic in a different order: agreement to rounding.
    assert_allclose(q, expected, rtol=0, atol=1e-12)


def test_step_response_matches_the_continuous_closed_form(step_response):
    times, q = step_response
    # Sampling at 1 ms with these gains shifts the response by O(t_s): allow 1 % of the step.
    assert_allclose(q, continuous_closed_loop(times), rtol=0, atol=0.01 * Q_STEP)
    assert q[-1] == pytest.approx(Q_STEP, abs=0.02 * Q_STEP)


def fixed_context(dut: JointPid, q, v, q_d, v_d):
    context = dut.CreateDefaultContext()
    for name, value in (("q", q), ("v", v), ("q_d", q_d), ("v_d", v_d)):
        dut.GetInputPort(name).FixValue(context, value)
    return context


def test_output_is_the_pid_law():
    dut = JointPid([70, 40], [0.5, 0.2], [30, 10])
    context = fixed_context(dut, q=[0.1, -0.2], v=[0.3, 0.0], q_d=[0.2, 0.1], v_d=[0.0, 0.5])
    dut.set_integral(context, [2.0, -1.0])
    e = np.array([0.1, 0.3])
    expected = (
        np.array([70, 40]) * e
        + np.array([0.5, 0.2]) * [2.0, -1.0]
        + np.array([30, 10]) * np.array([-0.3, 0.5])
    )
    assert_allclose(dut.GetOutputPort("tau_pid").Eval(context), expected, rtol=1e-14)
    assert_allclose(dut.GetOutputPort("e_q").Eval(context), e, rtol=1e-14)


@pytest.mark.parametrize(
    "name, value, expected",
    [
        ("kp", [100.0], 100.0 * 0.2),
        ("ki", [3.0], 70.0 * 0.2 + 3.0 * 1.5),
        ("kd", [10.0], 70.0 * 0.2 + 10.0 * -1.0),
        ("tau_limit", [5.0], 5.0),
    ],
)
def test_gains_changed_in_the_context_change_the_output(name, value, expected):
    dut = JointPid([70.0], [0.0], [0.0], anti_windup="none")
    context = fixed_context(dut, q=[0.0], v=[1.0 if name == "kd" else 0.0], q_d=[0.2], v_d=[0.0])
    dut.set_integral(context, [1.5])
    before = dut.GetOutputPort("tau_pid").Eval(context).copy()
    dut.set_parameter(context, name, value)
    after = dut.GetOutputPort("tau_pid").Eval(context)
    assert after[0] == pytest.approx(expected, rel=1e-12)
    assert after[0] != pytest.approx(before[0])
    assert_allclose(dut.get_parameter(context, name), value)


def run_saturated(anti_windup: str, seconds: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """A constant error of 1 rad that the saturated output cannot remove; returns (I, τ)."""
    dut = JointPid([70.0], [5.0], [0.0], anti_windup=anti_windup, tau_limit=10.0)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    for name, value in (("q", 0.0), ("v", 0.0), ("q_d", 1.0), ("v_d", 0.0)):
        dut.GetInputPort(name).FixValue(context, [value])
    integrals = []
    for t in np.arange(1, int(seconds / TIME_STEP) + 1) * TIME_STEP:
        simulator.AdvanceTo(t)
        integrals.append(dut.get_integral(context)[0])
    return np.array(integrals), dut.GetOutputPort("tau_pid").Eval(context)


def test_without_anti_windup_the_integral_grows_under_saturation():
    integrals, tau = run_saturated("none")
    assert_allclose(integrals[-1], 2.0, rtol=1e-9)  # ∫ 1 rad dt over 2 s
    assert tau[0] == pytest.approx(10.0)  # saturated


@pytest.mark.parametrize("anti_windup", ["clamp", "back_calculation"])
def test_anti_windup_bounds_the_integral_under_saturation(anti_windup):
    integrals, tau = run_saturated(anti_windup)
    assert tau[0] == pytest.approx(10.0)
    if anti_windup == "clamp":
        # Default limit tau_limit / K_i = 2 rad·s: the integral term alone stays within it.
        assert np.abs(integrals).max() <= 2.0 + 1e-12
        assert integrals[-1] == pytest.approx(2.0)
    else:
        # dI/dt = e + (τ_sat − τ)/(K_i T_t) = 0 at K_i I = tau_limit − K_p e + K_i T_t e:
        # the integral unwinds to where the P term alone is just saturated.
        assert integrals[-1] == pytest.approx((10.0 - 70.0 + 5.0 * 0.1) / 5.0, rel=1e-6)
        assert np.abs(integrals).max() <= abs(integrals[-1]) + 1e-9


def test_clamp_holds_the_integral_at_its_limit_and_unwinds_from_there():
    """Saturated three times longer than the limit allows, the clamped integral stays at
    the limit (2 rad·s), not at ∫e dt = 6 rad·s; when the error reverses it unwinds from
    the limit, so the output leaves saturation as soon as the P term allows."""
    dut = JointPid([70.0], [5.0], [0.0], anti_windup="clamp", tau_limit=10.0)
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    for name, value in (("q", 0.0), ("v", 0.0), ("q_d", 1.0), ("v_d", 0.0)):
        dut.GetInputPort(name).FixValue(context, [value])
    simulator.AdvanceTo(6.0)
    assert dut.get_integral(context)[0] == pytest.approx(2.0, rel=1e-12)
    dut.GetInputPort("q_d").FixValue(context, [-1.0])  # the error reverses: e = −1 rad
    simulator.AdvanceTo(7.0)
    assert dut.get_integral(context)[0] == pytest.approx(1.0, abs=2e-3)  # 2 − 1 s × 1 rad


def test_default_integral_limit_is_tau_limit_over_ki():
    dut = JointPid([70.0, 70.0], [0.5, 0.0], [30.0, 30.0], tau_limit=64.0)
    context = dut.CreateDefaultContext()
    assert_allclose(dut.get_parameter(context, "integral_limit"), [128.0, np.inf])


@pytest.mark.parametrize(
    "kwargs, names",
    [
        (dict(kp=[1.0, 2.0], ki=[1.0], kd=[1.0, 1.0]), "ki"),
        (dict(kp=[-1.0], ki=[0.0], kd=[0.0]), "kp"),
        (dict(kp=[1.0], ki=[0.0], kd=[np.nan]), "kd"),
        (dict(kp=[1.0], ki=[0.0], kd=[0.0], anti_windup="clip"), "anti_windup"),
        (dict(kp=[1.0], ki=[0.0], kd=[0.0], time_step=0.0), "time_step"),
        (dict(kp=[1.0], ki=[1.0], kd=[0.0], anti_windup="back_calculation"), "anti_windup"),
        (dict(kp=[1.0], ki=[1.0], kd=[0.0], tau_limit=[-5.0]), "tau_limit"),
        (dict(kp=[[1.0, 2.0], [3.0, 4.0]], ki=[1.0, 1.0], kd=[0.0, 0.0]), "kp"),
        (dict(kp=[1.0], ki=[-0.5], kd=[0.0]), "ki must be >= 0"),
        (dict(kp=[1.0], ki=[0.0], kd=[-30.0]), "kd must be >= 0"),
        (dict(kp=[1.0, 2.0], ki=[0.0, 0.0], kd=[1.0, 1.0, 1.0]), "kd must be 2 values"),
        (dict(kp=[1.0], ki=[1.0], kd=[0.0], integral_limit=[0.0]), "integral_limit must be > 0"),
        (dict(kp=[1.0], ki=[1.0], kd=[0.0], integral_limit=[1.0, 2.0]), "integral_limit must be 1"),
        (dict(kp=[1.0], ki=[1.0], kd=[0.0], tracking_time=[0.0]), "tracking_time must be > 0"),
        (dict(kp=[1.0], ki=[1.0], kd=[0.0], tracking_time=[1.0, 1.0]), "tracking_time must be 1"),
    ],
)
def test_bad_arguments_raise_one_clear_error(kwargs, names):
    with pytest.raises(AfpInputError, match=f"JointPid: {names}"):
        JointPid(**kwargs)


def test_diagonal_gain_matrices_are_accepted():
    dut = JointPid(np.diag([70.0, 40.0]), np.diag([0.5, 0.5]), np.diag([30.0, 30.0]))
    assert dut.num_joints == 2
    assert_allclose(dut.get_parameter(dut.CreateDefaultContext(), "kp"), [70.0, 40.0])


def test_set_integral_checks_its_size_and_round_trips():
    dut = JointPid([70.0, 40.0], [0.5, 0.5], [30.0, 30.0])
    context = dut.CreateDefaultContext()
    dut.set_integral(context, [0.25, -0.5])
    assert_allclose(dut.get_integral(context), [0.25, -0.5])
    with pytest.raises(AfpInputError, match="^JointPid: integral must be 2 values"):
        dut.set_integral(context, [1.0, 2.0, 3.0])


def test_output_saturates_symmetrically_at_both_limits():
    """τ_sat = clip(τ, −tau_limit, tau_limit): above, below and inside the band."""
    dut = JointPid([100.0] * 3, [0.0] * 3, [0.0] * 3, tau_limit=[10.0, 20.0, 30.0])
    context = fixed_context(dut, q=[0.0] * 3, v=[0.0] * 3, q_d=[1.0, -1.0, 0.1], v_d=[0.0] * 3)
    assert_allclose(dut.GetOutputPort("tau_pid").Eval(context), [10.0, -20.0, 10.0])


def test_back_calculation_leaves_a_joint_without_integral_gain_alone():
    """K_i = 0 on joint 2: nothing to unwind there (1/(K_i T_t) is taken as 0), so its
    integral is the plain ∫e dt while joint 1's unwinds under saturation."""
    dut = JointPid(
        [70.0, 70.0], [5.0, 0.0], [0.0, 0.0], anti_windup="back_calculation", tau_limit=10.0
    )
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    for name, value in (("q", 0.0), ("v", 0.0), ("q_d", 1.0), ("v_d", 0.0)):
        dut.GetInputPort(name).FixValue(context, [value, value])
    simulator.AdvanceTo(2.0)
    integral = dut.get_integral(context)
    assert np.isfinite(integral).all()
    assert integral[1] == pytest.approx(2.0, rel=1e-9)  # ∫ 1 rad dt over 2 s, not unwound
    assert integral[0] == pytest.approx((10.0 - 70.0 + 5.0 * 0.1) / 5.0, rel=1e-6)
