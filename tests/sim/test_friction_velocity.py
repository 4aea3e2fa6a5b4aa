"""`controller.friction_velocity`: the identified friction model evaluated at the desired
joint velocity (q̇_d, the default) or at the encoders' q̇, in the built diagram."""

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values
from afp_drake.sim.simulation import AfpSimulation

IDENTIFIED = {
    "cell.identified.friction_coulomb": [7.1, 5.1, 6.8, 6.9, 2.1, 2.3],
    "cell.identified.friction_static": [8.5, 6.1, 8.2, 8.3, 2.5, 2.8],
    "cell.identified.friction_viscous": [0.0] * 6,
    "cell.identified.friction_stribeck_velocity": [0.05] * 6,
    "controller.friction_feedforward": True,
    "scenario.duration": 1.0,
}


@pytest.mark.parametrize("velocity", ["desired", "measured"])
def test_the_friction_model_reads_the_velocity_asked_for(velocity):
    config = with_values(
        preset("II", 3, "pid-nn"), {**IDENTIFIED, "controller.friction_velocity": velocity}, "t"
    )
    sim = AfpSimulation(config)
    sim.simulator.AdvanceTo(0.3)  # in the approach: q̇ and q̇_d both non-zero, not equal
    h = sim.handles
    ff = h.systems["friction_feedforward"]
    context = ff.GetMyContextFromRoot(sim.context)
    plant = h.cell.plant
    v = plant.GetVelocities(plant.GetMyContextFromRoot(sim.context))
    v_d = h.trajectory.q_d.derivative(1).value(sim.context.get_time()).ravel()
    assert np.abs(v - v_d).max() > 1e-4  # the two differ, so the test can tell them apart
    read = ff.GetInputPort("v").Eval(context)
    np.testing.assert_allclose(read, v if velocity == "measured" else v_d, atol=1e-12)
    np.testing.assert_allclose(
        ff.GetOutputPort("tau_ff").Eval(context), ff.torque(read), atol=1e-12
    )


def test_an_unknown_friction_velocity_is_refused():
    config = with_values(preset("II", 3, "pid-nn"), {"controller.friction_velocity": "q"}, "t")
    with pytest.raises(
        AfpInputError, match="controller.friction_velocity = 'q' must be one of desired, measured"
    ):
        config.controller.validate()
