"""SelectionMixer and selection_projector: projector algebra, the force branch acting only
along the normal, joint mode, saturation."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake.controllers import LWA4P_EFFORT_LIMITS, SelectionMixer, selection_projector
from afp_drake.errors import AfpInputError

S_NORMAL = (0, 0, 1, 0, 0, 0)


def random_jacobian(seed, singular_value_min=None):
    """A 6 × 6 contact Jacobian (rows v_t, v_b, v_n, ω_t, ω_b, ω_n) of LWA 4P-like size;
    optionally with its smallest singular value set (near a singularity)."""
    rng = np.random.default_rng(seed)
    J = rng.uniform(-0.6, 0.6, (6, 6))
    J[3:] = rng.uniform(-1.0, 1.0, (3, 6))
    if singular_value_min is not None:
        U, s, Vt = np.linalg.svd(J)
        s[-1] = singular_value_min
        J = U @ np.diag(s) @ Vt
    return J


CASES = [
    pytest.param(random_jacobian(0), S_NORMAL, 0.0, id="regular, no damping"),
    pytest.param(random_jacobian(1), S_NORMAL, 0.01, id="regular, damped"),
    pytest.param(random_jacobian(2, 1e-4), S_NORMAL, 0.01, id="near-singular, damped"),
    pytest.param(random_jacobian(3), (0, 0, 1, 1, 1, 0), 0.01, id="normal + tilts"),
]


@pytest.mark.parametrize("J, S_task, damping", CASES)
def test_projector_is_idempotent_and_complementary(J, S_task, damping):
    S = selection_projector(J, S_task, damping)
    identity = np.eye(6)
    assert_allclose(S @ S, S, atol=1e-10)
    assert_allclose((identity - S) @ S, 0.0, atol=1e-10)
    assert np.linalg.matrix_rank(S, tol=1e-8) == int(np.sum(S_task))


def test_projector_is_the_spec_formula_without_damping():
    J = random_jacobian(4)
    S_task = np.diag(S_NORMAL).astype(float)
    expected = J.T @ S_task @ np.linalg.inv(J).T  # J_Cᵀ S_task J_C^{+ᵀ}, J_C^+ = J_C^{-1}
    assert_allclose(selection_projector(J, S_NORMAL, 0.0), expected, atol=1e-12)


def mixer_context(dut, tau_q, u_f, J=None):
    context = dut.CreateDefaultContext()
    dut.GetInputPort("tau_q").FixValue(context, tau_q)
    dut.GetInputPort("u_f").FixValue(context, np.atleast_1d(u_f))
    if J is not None:
        dut.GetInputPort("J_C").FixValue(context, J.ravel())
    return context


@pytest.mark.parametrize("J, S_task, damping", CASES)
def test_task_mode_is_equation_12_with_the_projector(J, S_task, damping):
    dut = SelectionMixer("task", effort_limits=[1e6] * 6, S_task=S_task, damping=damping)
    tau_q = np.array([3.0, -2.0, 1.0, 0.5, -0.2, 0.1])
    context = mixer_context(dut, tau_q, 7.0, J)
    S = selection_projector(J, S_task, damping)
    tau_f = J.T @ np.array([0.0, 0.0, 7.0, 0.0, 0.0, 0.0])
    expected = (np.eye(6) - S) @ tau_q + S @ tau_f
    assert_allclose(dut.GetOutputPort("tau").Eval(context), expected, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("J, S_task, damping", CASES[:3])
def test_task_mode_force_branch_is_a_pure_normal_wrench(J, S_task, damping):
    """The force branch alone (τ_q = 0) produces, through τ = J_Cᵀ F, a wrench F along the
    contact normal only; the position branch alone produces none along it."""
    dut = SelectionMixer("task", effort_limits=[1e6] * 6, damping=damping)
    tau = dut.GetOutputPort("tau").Eval(mixer_context(dut, np.zeros(6), 10.0, J))
    wrench = np.linalg.solve(J.T, tau)
    tangential = np.delete(wrench, 2)
    assert np.abs(tangential).max() < 1e-9 * np.linalg.norm(wrench)
    assert wrench[2] == pytest.approx(10.0, rel=1e-9)
    if damping == 0.0:
        tau_q = np.array([3.0, -2.0, 1.0, 0.5, -0.2, 0.1])
        tau = dut.GetOutputPort("tau").Eval(mixer_context(dut, tau_q, 0.0, J))
        assert abs(np.linalg.solve(J.T, tau)[2]) < 1e-9 * np.linalg.norm(tau)


@pytest.mark.parametrize("selection", [(1, 0, 0, 0, 0, 0), (0, 0, 1, 1, 0, 1), (0,) * 6])
def test_joint_mode_selects_exactly_the_configured_joints(selection):
    dut = SelectionMixer("joint", effort_limits=[1e6] * 6, joint_selection=selection)
    tau_q = np.arange(1.0, 7.0)
    u_f = -np.arange(10.0, 70.0, 10.0)
    tau = dut.GetOutputPort("tau").Eval(mixer_context(dut, tau_q, u_f))
    chosen = np.array(selection, dtype=bool)
    assert_allclose(tau[chosen], u_f[chosen])
    assert_allclose(tau[~chosen], tau_q[~chosen])


@pytest.mark.parametrize("mode", ["task", "joint"])
def test_saturation_clips_at_the_effort_limits_and_counts(mode):
    kwargs = {"joint_selection": (0,) * 6} if mode == "joint" else {"S_task": (0,) * 6}
    dut = SelectionMixer(mode, **kwargs)
    tau_q = np.array([100.0, -70.0, 10.0, 64.0, -25.0, 5.0])
    J = np.eye(6) if mode == "task" else None
    context = mixer_context(dut, tau_q, 0.0 if mode == "task" else np.zeros(6), J)
    assert_allclose(dut.GetOutputPort("tau").Eval(context), [64, -64, 10, 64, -19, 5])
    assert_allclose(dut.GetOutputPort("tau_unsaturated").Eval(context), tau_q)
    assert dut.GetOutputPort("saturated_joints").size() == 1
    assert dut.GetOutputPort("saturated_joints").Eval(context)[0] == 3.0
    # the count is of the clipped joints (not of the others): 1 of 6, then none
    dut.GetInputPort("tau_q").FixValue(context, [10.0, -70.0, 0.0, 0.0, 0.0, 0.0])
    assert dut.GetOutputPort("saturated_joints").Eval(context)[0] == 1.0
    dut.GetInputPort("tau_q").FixValue(context, np.zeros(6))
    assert dut.GetOutputPort("saturated_joints").Eval(context)[0] == 0.0
    assert LWA4P_EFFORT_LIMITS == (64.0, 64.0, 64.0, 64.0, 19.0, 19.0)


def test_selection_is_a_parameter():
    dut = SelectionMixer("joint", effort_limits=[1e6] * 6, joint_selection=(0,) * 6)
    context = mixer_context(dut, np.ones(6), np.full(6, 5.0))
    dut.set_parameter(context, "joint_selection", [0, 1, 0, 0, 0, 0])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), [1, 5, 1, 1, 1, 1])


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(mode="hybrid"), "mode"),
        (dict(effort_limits=[64.0, -1.0]), "effort_limits"),
        (dict(S_task=(0, 0, 0.5, 0, 0, 0)), "S_task"),
        (dict(S_task=(0, 0, 1)), "S_task"),
        (dict(mode="joint"), "mode='joint' needs joint_selection"),
        (dict(mode="joint", joint_selection=(2, 0, 0, 0, 0, 0)), "joint_selection"),
        (dict(damping=-0.1), "damping"),
        (dict(damping=[0.01, 0.02]), "damping"),
        (dict(mode="joint", joint_selection=(0, 1, 1, 0, 1)), "joint_selection"),
        (dict(handover_time=-0.1), "handover_time"),
        (dict(time_step=0.0), "time_step"),
    ],
)
def test_bad_arguments_raise_one_clear_error(kwargs, name):
    with pytest.raises(AfpInputError, match=f"SelectionMixer: {name}"):
        SelectionMixer(**kwargs)


@pytest.mark.parametrize("mode", ["task", "joint"])
def test_feedforward_is_added_in_every_direction_before_saturation(mode):
    """Gravity compensation passes through unprojected, and the sum is what saturates."""
    kwargs = {"joint_selection": (0, 1, 1, 0, 1, 0)} if mode == "joint" else {}
    dut = SelectionMixer(mode, **kwargs)
    tau_q = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    u_f = 0.0 if mode == "task" else np.zeros(6)
    J = np.eye(6) if mode == "task" else None
    context = mixer_context(dut, tau_q, u_f, J)
    without = dut.GetOutputPort("tau_unsaturated").Eval(context).copy()
    tau_ff = np.array([0.5, 70.0, -1.0, 0.0, 15.0, 0.0])
    dut.GetInputPort("tau_feedforward").FixValue(context, tau_ff)
    assert_allclose(dut.GetOutputPort("tau_unsaturated").Eval(context), without + tau_ff)
    expected = np.clip(without + tau_ff, -np.array(LWA4P_EFFORT_LIMITS), LWA4P_EFFORT_LIMITS)
    assert_allclose(dut.GetOutputPort("tau").Eval(context), expected)


@pytest.mark.parametrize("mode", ["task", "joint"])
def test_selection_disabled_is_pure_position_control(mode):
    kwargs = {"joint_selection": (0, 1, 1, 0, 1, 0)} if mode == "joint" else {}
    dut = SelectionMixer(mode, effort_limits=[1e6] * 6, **kwargs)
    tau_q = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    u_f = 7.0 if mode == "task" else np.full(6, 7.0)
    J = np.random.default_rng(3).normal(size=(6, 6)) if mode == "task" else None
    context = mixer_context(dut, tau_q, u_f, J)
    mixed = dut.GetOutputPort("tau").Eval(context).copy()
    assert not np.allclose(mixed, tau_q), "the force branch acts while enabled"
    dut.GetInputPort("selection_enabled").FixValue(context, [0.0])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), tau_q)
    dut.GetInputPort("selection_enabled").FixValue(context, [1.0])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), mixed)


@pytest.mark.parametrize("mode", ["task", "joint"])
def test_handover_is_bumpless_both_ways(mode):
    from pydrake.systems.analysis import Simulator

    kwargs = {"joint_selection": (0, 1, 1, 0, 1, 0)} if mode == "joint" else {}
    T = 0.1
    dut = SelectionMixer(mode, effort_limits=[1e6] * 6, handover_time=T, **kwargs)
    tau_q = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    u_f = 7.0 if mode == "task" else np.full(6, 7.0)
    J = np.random.default_rng(3).normal(size=(6, 6)) if mode == "task" else None
    context = mixer_context(dut, tau_q, u_f, J)
    enabled = dut.GetInputPort("selection_enabled").FixValue(context, [0.0])
    simulator = Simulator(dut, context)
    simulator.AdvanceTo(0.0105)
    assert_allclose(dut.GetOutputPort("tau").Eval(context), tau_q)
    # Contact: the force branch fades in from what the position branch applied.
    enabled.GetMutableData().set_value([1.0])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), tau_q), "no step at the switch"
    t_on = 0.011
    simulator.AdvanceTo(t_on + T / 2)
    dut.set_parameter(context, "handover_time", [0.0])  # the plain mix, to compare with
    mixed = dut.GetOutputPort("tau").Eval(context).copy()
    dut.set_parameter(context, "handover_time", [T])
    halfway = dut.GetOutputPort("tau").Eval(context).copy()
    assert_allclose(halfway, 0.5 * (mixed + tau_q), atol=0.05 * np.abs(mixed - tau_q).max())
    simulator.AdvanceTo(t_on + T + 0.002)
    assert_allclose(dut.GetOutputPort("tau").Eval(context), mixed)
    # Contact ends: the selected torque fades out.
    t_off = 0.2
    simulator.AdvanceTo(t_off - 0.0005)
    enabled.GetMutableData().set_value([0.0])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), mixed), "no step at the switch"
    simulator.AdvanceTo(t_off + T / 2)
    halfway = dut.GetOutputPort("tau").Eval(context).copy()
    assert_allclose(halfway, 0.5 * (mixed + tau_q), atol=0.05 * np.abs(mixed - tau_q).max())
    simulator.AdvanceTo(t_off + T + 0.002)
    assert_allclose(dut.GetOutputPort("tau").Eval(context), tau_q)
    # handover_time 0 is the paper's switch.
    dut.set_parameter(context, "handover_time", [0.0])
    enabled.GetMutableData().set_value([1.0])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), mixed)
    simulator.AdvanceTo(0.4)
    enabled.GetMutableData().set_value([0.0])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), tau_q)


def test_bad_projector_arguments_raise_one_clear_error():
    with pytest.raises(AfpInputError, match=r"selection_projector: J_C must be 6 x n.*\(7, 6\)"):
        selection_projector(np.ones((7, 6)))
    with pytest.raises(AfpInputError, match="selection_projector: S_task"):
        selection_projector(np.eye(6), (0, 0, 1))


def test_projector_takes_any_number_of_joints_and_integer_input():
    """A 7-joint arm (6 × 7 J_C) is a 7 × 7 projector; integers are read as numbers."""
    J = np.random.default_rng(5).uniform(-0.6, 0.6, (6, 7))
    S = selection_projector(J, S_NORMAL, 0.01)
    assert S.shape == (7, 7)
    assert_allclose(S @ S, S, atol=1e-10)
    identity = [[int(i == j) for j in range(6)] for i in range(6)]
    assert_allclose(selection_projector(identity, S_NORMAL, 0.0), np.diag(S_NORMAL), atol=1e-15)
    assert selection_projector(identity, S_NORMAL, 0.0).dtype == np.float64
    # nothing selected: the zero matrix, n × n
    zero = selection_projector(J, (0,) * 6)
    assert zero.shape == (7, 7) and not zero.any()


def test_default_damping_is_a_hundredth():
    """μ = 0.01 by default (in J_C's units), in the function and in the block."""
    J = random_jacobian(2, 1e-4)
    assert_allclose(selection_projector(J), selection_projector(J, S_NORMAL, 0.01), atol=0)
    assert not np.allclose(selection_projector(J), selection_projector(J, S_NORMAL, 0.02))
    tau_q, u_f = np.arange(1.0, 7.0), 3.0
    taus = []
    for kwargs in ({}, {"damping": 0.01}, {"damping": 0.02}):
        dut = SelectionMixer(effort_limits=[1e6] * 6, **kwargs)
        taus.append(dut.GetOutputPort("tau").Eval(mixer_context(dut, tau_q, u_f, J)).copy())
    assert_allclose(taus[0], taus[1], atol=0)
    assert not np.allclose(taus[0], taus[2])


def test_undamped_singular_jacobian_falls_back_to_least_squares():
    """μ = 0 at a singularity (rank 5): the solve is not positive definite; the result is
    the least-squares one, finite, and the mix stays a projection."""
    from afp_drake.controllers.selection_mixer import damped_solve

    J = random_jacobian(6, 0.0)
    rhs = J @ J.T @ np.random.default_rng(1).normal(size=(6, 2))  # in the range of J Jᵀ
    x = damped_solve(J, np.zeros((6, 6)), rhs)
    assert np.isfinite(x).all()
    assert_allclose(J @ J.T @ x, rhs, atol=1e-9)
    # A first row of zeros (a direction the contact Jacobian does not move): LAPACK stops
    # at the first minor (info = 1); the fallback still solves.
    J0 = random_jacobian(8)
    J0[0] = 0.0
    rhs = J0 @ J0.T @ np.random.default_rng(3).normal(size=(6, 2))
    x = damped_solve(J0, np.zeros((6, 6)), rhs)
    assert np.isfinite(x).all()
    assert_allclose(J0 @ J0.T @ x, rhs, atol=1e-9)
    regular = random_jacobian(7)
    rhs = np.random.default_rng(2).normal(size=(6, 3))
    x = damped_solve(regular, np.zeros((6, 6)), rhs)
    assert_allclose(regular @ regular.T @ x, rhs, atol=1e-9)


@pytest.mark.parametrize("enabled, selects", [(0.5, False), (0.5001, True), (1.0, True)])
def test_selection_is_on_strictly_above_one_half(enabled, selects):
    dut = SelectionMixer("joint", effort_limits=[1e6] * 6, joint_selection=(1,) * 6)
    context = mixer_context(dut, np.ones(6), np.full(6, 5.0))
    dut.GetInputPort("selection_enabled").FixValue(context, [enabled])
    assert_allclose(dut.GetOutputPort("tau").Eval(context), 5.0 if selects else 1.0)


def _fade_expected(s):
    s = min(max(s, 0.0), 1.0)
    return 1.0 - (10 * s**3 - 15 * s**4 + 6 * s**5)  # quintic smoothstep, 1 → 0


def test_handover_fade_is_the_quintic_from_the_first_sample_and_ends_at_zero():
    """Selected from t = 0 (contact at the start): the force branch fades in along the
    quintic w(s) = 1 − (10s³ − 15s⁴ + 6s⁵), s = t / T, and is the plain mix from T on."""
    from pydrake.systems.analysis import Simulator

    T = 0.1
    dut = SelectionMixer(
        "joint", effort_limits=[1e6] * 6, joint_selection=(1,) * 6, handover_time=T
    )
    tau_q, u_f = np.ones(6), np.full(6, 5.0)
    context = mixer_context(dut, tau_q, u_f)
    simulator = Simulator(dut, context)
    assert_allclose(dut.GetOutputPort("tau").Eval(context), tau_q)  # t = 0: no step
    for s in (0.25, 0.5, 0.75, 1.0, 1.5, 3.0):
        simulator.AdvanceTo(s * T + 1e-4)
        w = _fade_expected(context.get_time() / T)  # counted from the switch at t = 0
        expected = u_f + w * (tau_q - u_f)
        got = dut.GetOutputPort("tau").Eval(context)
        assert_allclose(got, expected, atol=2e-3 * 4.0, err_msg=f"s = {s}")
    assert_allclose(dut.GetOutputPort("tau").Eval(context), u_f, atol=0)
