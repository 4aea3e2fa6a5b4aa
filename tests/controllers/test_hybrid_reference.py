"""HybridPositionReference: the error along the force-controlled task directions is
removed from the position branch's reference; out of contact it passes q_d through."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake.controllers import HybridPositionReference
from afp_drake.errors import AfpInputError


def make_context(dut, q_d, v_d, q, v, J, enabled=None):
    context = dut.CreateDefaultContext()
    for name, value in (("q_d", q_d), ("v_d", v_d), ("q", q), ("v", v), ("J_C", J.ravel())):
        dut.GetInputPort(name).FixValue(context, value)
    if enabled is not None:
        dut.GetInputPort("selection_enabled").FixValue(context, [enabled])
    return context


def test_normal_error_is_removed_and_the_rest_kept():
    rng = np.random.default_rng(7)
    J = rng.normal(size=(6, 6))
    q, v = rng.normal(size=6), rng.normal(size=6)
    q_d, v_d = q + 0.01 * rng.normal(size=6), v + 0.1 * rng.normal(size=6)
    dut = HybridPositionReference(6, damping=0.0)
    context = make_context(dut, q_d, v_d, q, v, J)
    e_q = dut.GetOutputPort("q_d_hybrid").Eval(context) - q
    e_v = dut.GetOutputPort("v_d_hybrid").Eval(context) - v
    # In the task frame: the normal row (v_n, index 2) is zero, the others unchanged.
    expected = J @ (q_d - q)
    expected[2] = 0.0
    assert_allclose(J @ e_q, expected, atol=1e-12)
    expected_v = J @ (v_d - v)
    expected_v[2] = 0.0
    assert_allclose(J @ e_v, expected_v, atol=1e-11)


def test_out_of_contact_the_reference_passes_through():
    rng = np.random.default_rng(8)
    J = rng.normal(size=(6, 6))
    q_d, v_d, q, v = (rng.normal(size=6) for _ in range(4))
    dut = HybridPositionReference(6)
    context = make_context(dut, q_d, v_d, q, v, J, enabled=0.0)
    assert_allclose(dut.GetOutputPort("q_d_hybrid").Eval(context), q_d)
    assert_allclose(dut.GetOutputPort("v_d_hybrid").Eval(context), v_d)


@pytest.mark.parametrize("enabled, selects", [(0.5, False), (0.5001, True), (1.0, True)])
def test_selection_is_on_strictly_above_one_half(enabled, selects):
    rng = np.random.default_rng(9)
    J = rng.normal(size=(6, 6))
    q_d, v_d, q, v = (rng.normal(size=6) for _ in range(4))
    dut = HybridPositionReference(6, damping=0.0)
    context = make_context(dut, q_d, v_d, q, v, J, enabled=enabled)
    e_x = J @ (dut.GetOutputPort("q_d_hybrid").Eval(context) - q)
    assert bool(abs(e_x[2]) < 1e-12) is selects
    assert_allclose(e_x[[0, 1, 3, 4, 5]], (J @ (q_d - q))[[0, 1, 3, 4, 5]], atol=1e-12)


def test_default_is_six_joints_the_normal_and_damping_of_a_hundredth():
    rng = np.random.default_rng(10)
    U, _, Vt = np.linalg.svd(rng.normal(size=(6, 6)))
    J = U @ np.diag([1.0, 0.8, 0.5, 0.3, 0.1, 0.02]) @ Vt  # damping matters at 0.02
    q_d, v_d, q, v = (rng.normal(size=6) for _ in range(4))
    outputs = []
    for dut in (HybridPositionReference(), HybridPositionReference(6, (0, 0, 1, 0, 0, 0), 0.01)):
        context = make_context(dut, q_d, v_d, q, v, J)
        outputs.append(dut.GetOutputPort("q_d_hybrid").Eval(context).copy())
    assert_allclose(outputs[0], outputs[1], atol=0)


def test_damped_least_squares_with_mu_squared():
    """e_q' = (JᵀJ + μ² I)⁻¹ Jᵀ (I − S_task) J e_q: the damping enters squared."""
    rng = np.random.default_rng(11)
    J = rng.normal(size=(6, 6))
    q_d, v_d, q, v = (rng.normal(size=6) for _ in range(4))
    mu = 0.3
    dut = HybridPositionReference(6, damping=mu)
    context = make_context(dut, q_d, v_d, q, v, J)
    keep = np.diag([1.0, 1.0, 0.0, 1.0, 1.0, 1.0])
    A = J.T @ J + mu**2 * np.eye(6)
    expected = q + np.linalg.solve(A, J.T @ keep @ J @ (q_d - q))
    assert_allclose(dut.GetOutputPort("q_d_hybrid").Eval(context), expected, atol=1e-12)
    expected_v = v + np.linalg.solve(A, J.T @ keep @ J @ (v_d - v))
    assert_allclose(dut.GetOutputPort("v_d_hybrid").Eval(context), expected_v, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(S_task=(0, 0, 1)), "S_task must be 6 values"),
        (dict(S_task=(0, 0, 1, 0, 0, 0, 0)), "S_task must be 6 values"),
        (dict(S_task=(0, 0, 0.5, 0, 0, 0)), "S_task entries must be 0 or 1"),
        (dict(damping=-0.01), "damping must be >= 0"),
        (dict(damping=[0.01, 0.01]), "damping must be 1 values"),
    ],
)
def test_bad_arguments_raise_one_clear_error(kwargs, name):
    with pytest.raises(AfpInputError, match=f"^HybridPositionReference: {name}"):
        HybridPositionReference(**kwargs)
