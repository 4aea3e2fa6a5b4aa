"""HybridPositionReference: the error along the force-controlled task directions is
removed from the position branch's reference; out of contact it passes q_d through."""

import numpy as np
from numpy.testing import assert_allclose

from afp_drake.controllers import HybridPositionReference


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
