"""PerturbationSource: the Scenario II wrench, and that a MultibodyPlant applies it."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from afp_drake.controllers import PerturbationSource
from afp_drake.errors import AfpInputError


@pytest.mark.parametrize(
    "form, t, expected",
    [
        ("one_minus_sin", 0.4, 0.0),  # before t_on
        ("one_minus_sin", 0.5, 5.0 * (1.0 - math.sin(0.1))),
        ("one_minus_sin", 20.0, 5.0 * (1.0 - math.sin(4.0))),
        ("sin", 0.4, 0.0),
        ("sin", 10.0, 5.0 * math.sin(2.0)),
    ],
)
def test_magnitude_and_direction(form, t, expected):
    dut = PerturbationSource(5.0, body_index=1, form=form)
    context = dut.CreateDefaultContext()
    context.SetTime(t)
    assert dut.magnitude(context) == pytest.approx(expected, rel=1e-14)
    assert_allclose(dut.GetOutputPort("f_pert_W").Eval(context), [expected, 0.0, expected])
    (force,) = dut.GetOutputPort("applied_spatial_force").Eval(context)
    assert int(force.body_index) == 1
    assert_allclose(force.F_Bq_W.translational(), [expected, 0.0, expected])
    assert_allclose(force.F_Bq_W.rotational(), 0.0)


BOX_SDF = """<?xml version="1.0"?>
<sdf version="1.9"><model name="box"><link name="box">
  <inertial><mass>2.0</mass>
    <inertia><ixx>0.01</ixx><iyy>0.01</iyy><izz>0.01</izz>
             <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>
</link></model></sdf>"""


def test_plant_applies_it_at_the_given_point():
    """A free 2 kg box, no gravity, 1 N along +x from t_on = 0.1 s (ω = 0: f = A(1 − sin 0)),
    applied 0.1 m above the centre of mass: it accelerates as F/m and spins about +y."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(1e-3))
    Parser(plant).AddModelsFromString(BOX_SDF, "sdf")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    box = plant.GetBodyByName("box")
    dut = builder.AddSystem(
        PerturbationSource(
            1.0,
            body_index=box.index(),
            p_BoBq_B=(0.0, 0.0, 0.1),
            t_on=0.1,
            omega=0.0,
            direction_W=(1.0, 0.0, 0.0),
        )
    )
    builder.Connect(
        dut.GetOutputPort("applied_spatial_force"), plant.get_applied_spatial_force_input_port()
    )
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    simulator.AdvanceTo(0.1)
    assert_allclose(box.EvalSpatialVelocityInWorld(plant_context).translational(), 0.0)
    simulator.AdvanceTo(0.2)
    v = box.EvalSpatialVelocityInWorld(plant_context)
    assert v.translational()[0] == pytest.approx(1.0 / 2.0 * 0.1, rel=1e-6)  # a = F/m
    assert v.rotational()[1] > 0.0  # τ = p × F = (0, 0, 0.1) × (1, 0, 0) = (0, 0.1, 0)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(form="cos"), "form"),
        (dict(t_on=-1.0), "t_on"),
        (dict(p_BoBq_B=(0.0, 0.0)), "p_BoBq_B"),
        (dict(body_index="roller"), "body_index"),
        (dict(body_index=0.5), "body_index"),
        (dict(amplitude=np.nan), "amplitude"),
    ],
)
def test_bad_arguments_raise_one_clear_error(kwargs, name):
    kwargs = {"amplitude": 1.0, "body_index": 1, **kwargs}
    with pytest.raises(AfpInputError, match=f"PerturbationSource: {name}"):
        PerturbationSource(**kwargs)


def test_enabled_input_gates_the_force():
    dut = PerturbationSource(5.0, body_index=1)
    context = dut.CreateDefaultContext()
    context.SetTime(2.0)
    on = dut.GetOutputPort("f_pert_W").Eval(context).copy()
    assert np.linalg.norm(on) > 0
    dut.GetInputPort("enabled").FixValue(context, [0.0])
    np.testing.assert_allclose(dut.GetOutputPort("f_pert_W").Eval(context), 0.0)
    forces = dut.GetOutputPort("applied_spatial_force").Eval(context)
    np.testing.assert_allclose(forces[0].F_Bq_W.translational(), 0.0)
    dut.GetInputPort("enabled").FixValue(context, [1.0])
    np.testing.assert_allclose(dut.GetOutputPort("f_pert_W").Eval(context), on)


def test_scale_input_multiplies_the_force_within_0_and_1():
    dut = PerturbationSource(5.0, body_index=1)
    context = dut.CreateDefaultContext()
    context.SetTime(2.0)
    full = dut.GetOutputPort("f_pert_W").Eval(context).copy()
    for scale, expected in ((0.25, 0.25), (-1.0, 0.0), (3.0, 1.0)):
        dut.GetInputPort("scale").FixValue(context, [scale])
        np.testing.assert_allclose(dut.GetOutputPort("f_pert_W").Eval(context), expected * full)


@pytest.mark.parametrize("form", ["one_minus_sin", "sin"])
def test_the_series_after_a_run_is_the_output_at_each_time(form):
    """force_W_series gives, row by row, what f_pert_W gives with the same time and inputs:
    zero before t_on and where disabled (enabled ≤ 0.5), the scale clipped to [0, 1]."""
    dut = PerturbationSource(
        3.0, t_on=0.7, form=form, omega=1.3, body_index=1, direction_W=[0.0, 1.0, -2.0]
    )
    assert dut.form == form
    context = dut.CreateDefaultContext()
    t = np.array([0.0, 0.5, 0.7, 0.9, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0])
    enabled = np.array([1.0, 1.0, 1.0, 0.5, 0.51, 1.0, 0.0, 1.0, 1.0, 1.0])
    scale = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.3, 1.0, -0.2, 1.7, 0.0])
    series = dut.force_W_series(context, t, enabled, scale)
    assert series.shape == (10, 3)
    for k in range(len(t)):
        context.SetTime(t[k])
        dut.GetInputPort("enabled").FixValue(context, [enabled[k]])
        dut.GetInputPort("scale").FixValue(context, [scale[k]])
        assert_allclose(series[k], dut.GetOutputPort("f_pert_W").Eval(context), atol=1e-15)
    wave = np.sin(1.3 * 2.0)
    f = 3.0 * (1.0 - wave) if form == "one_minus_sin" else 3.0 * wave
    assert_allclose(series[5], 0.3 * f * np.array([0.0, 1.0, -2.0]), rtol=1e-14)
    assert_allclose(series[[0, 1, 3, 6, 9]], 0.0, atol=0)  # before t_on, disabled, scale 0
    assert np.abs(series[[2, 4, 8]]).max() > 0
