"""ForcePi: the PI law per channel, integral frozen out of contact, anti-windup clamp."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator

from afp_drake.controllers import ForcePi
from afp_drake.errors import AfpInputError

TIME_STEP = 1e-3


def harness(dut, f_d, f, in_contact):
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    for name, value in (("f_d", f_d), ("f", f), ("in_contact", in_contact)):
        dut.GetInputPort(name).FixValue(context, [value])
    return simulator, context


@pytest.mark.parametrize(
    "kp, ki",
    [
        ([90, 90, 60, 60, 60, 60], [0.2] * 6),  # the paper's joint-mode gains
        ([4.0], [10.0]),  # task mode: one channel (its own float code path)
        ([4.0, 2.0], [10.0, 1.0]),  # two channels (the vector path, as any n > 1)
    ],
)
def test_output_is_the_pi_law_per_channel(kp, ki):
    dut = ForcePi(kp, ki)
    _, context = harness(dut, f_d=10.0, f=7.5, in_contact=1.0)
    dut.set_integral(context, 3.0)
    assert_allclose(
        dut.GetOutputPort("u_f").Eval(context), np.multiply(kp, 2.5) + np.multiply(ki, 3.0)
    )
    assert dut.GetOutputPort("e_f").Eval(context).tolist() == [pytest.approx(2.5)]


@pytest.mark.parametrize("in_contact, expected", [(1.0, 2.5 * 0.2), (0.0, 0.0)])
def test_integral_integrates_in_contact_and_freezes_out_of_it(in_contact, expected):
    dut = ForcePi([1.0], [1.0])
    simulator, context = harness(dut, f_d=10.0, f=7.5, in_contact=in_contact)
    simulator.AdvanceTo(0.2)  # 200 samples at 1 ms
    assert dut.get_integral(context) == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_integral_resumes_from_its_frozen_value():
    dut = ForcePi([1.0], [1.0])
    simulator, context = harness(dut, f_d=10.0, f=9.0, in_contact=1.0)
    simulator.AdvanceTo(0.1)
    dut.GetInputPort("in_contact").FixValue(context, [0.0])
    dut.GetInputPort("f").FixValue(context, [0.0])  # lift-off: the error jumps, I holds
    simulator.AdvanceTo(0.3)
    assert dut.get_integral(context) == pytest.approx(0.1, rel=1e-9)
    dut.GetInputPort("in_contact").FixValue(context, [1.0])
    simulator.AdvanceTo(0.4)
    assert dut.get_integral(context) == pytest.approx(0.1 + 10.0 * 0.1, rel=1e-9)


@pytest.mark.parametrize("f, bound", [(0.0, 0.05), (20.0, -0.05)])  # pressing too little, too hard
def test_integral_limit_clamps_on_both_sides(f, bound):
    dut = ForcePi([1.0], [1.0], integral_limit=0.05)
    simulator, context = harness(dut, f_d=10.0, f=f, in_contact=1.0)
    simulator.AdvanceTo(0.5)
    assert dut.get_integral(context) == pytest.approx(bound)
    # and it leaves the bound as soon as the error turns: no wind-up was stored
    dut.GetInputPort("f").FixValue(context, [20.0 - f])
    simulator.AdvanceTo(0.51)
    assert dut.get_integral(context) == pytest.approx(bound - np.sign(bound) * 10 * 0.01)


def test_gains_are_parameters():
    dut = ForcePi([2.0], [0.0])
    _, context = harness(dut, f_d=10.0, f=8.0, in_contact=1.0)
    assert dut.GetOutputPort("u_f").Eval(context)[0] == pytest.approx(4.0)
    dut.set_parameter(context, "kp", 5.0)
    assert dut.GetOutputPort("u_f").Eval(context)[0] == pytest.approx(10.0)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(kp=[1.0, 2.0], ki=[1.0]), "ki"),
        (dict(kp=[-1.0], ki=[1.0]), "kp"),
        (dict(kp=[1.0], ki=[1.0], time_step=-1e-3), "time_step"),
        (dict(kp=[1.0], ki=[1.0], integral_limit=0.0), "integral_limit"),
    ],
)
def test_bad_arguments_raise_one_clear_error(kwargs, name):
    with pytest.raises(AfpInputError, match=f"ForcePi: {name}"):
        ForcePi(**kwargs)
