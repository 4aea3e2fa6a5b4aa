"""The F/T sensor's compiled kernel (afp_drake/cell/ft_kernel.py) against its numpy
reference: the sensor built with compiled=True and compiled=False, the same random
reaction wrench, pose, velocity and acceleration of the head on its input ports, the same
four outputs to 1e-12; with and without inertia compensation and the normal input, and
the all-zero reaction before the plant's first step."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialAcceleration, SpatialForce, SpatialVelocity
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig, PartConfig
from afp_drake.cell.ft_sensor import ForceTorqueSensor, FtSensorConfig
from afp_drake.cell.plant import add_afp_cell


@pytest.fixture(scope="module")
def cell():
    return add_afp_cell(DiagramBuilder(), CellConfig(part=PartConfig(stl="")))


def _outputs(cell, compiled, inertia, seed, with_normal, zero_reaction=False):
    plant = cell.plant
    sensor = ForceTorqueSensor(
        plant,
        cell.ft_weld,
        cell.tool_mass,
        cell.p_SToolcm,
        FtSensorConfig(inertia_compensation=inertia),
        cell.M_SToolSo_S,
        compiled=compiled,
    )
    assert sensor._compiled == compiled
    rng = np.random.default_rng(seed)
    context = sensor.CreateDefaultContext()
    n_bodies = plant.num_bodies()
    reactions = [
        SpatialForce(rng.normal(0, 2, 3), rng.normal(0, 20, 3)) for _ in range(plant.num_joints())
    ]
    if zero_reaction:
        reactions = [SpatialForce(np.zeros(3), np.zeros(3)) for _ in reactions]
    poses = [
        RigidTransform(RollPitchYaw(rng.uniform(-3, 3, 3)), rng.normal(0, 1, 3))
        for _ in range(n_bodies)
    ]
    sensor.GetInputPort("reaction_forces").FixValue(context, reactions)
    sensor.GetInputPort("body_poses").FixValue(context, poses)
    if inertia:
        velocities = [SpatialVelocity(rng.normal(0, 2, 3), rng.normal(0, 1, 3)) for _ in poses]
        accelerations = [
            SpatialAcceleration(rng.normal(0, 20, 3), rng.normal(0, 5, 3)) for _ in poses
        ]
        sensor.GetInputPort("body_spatial_velocities").FixValue(context, velocities)
        sensor.GetInputPort("body_spatial_accelerations").FixValue(context, accelerations)
    if with_normal:
        normal = rng.normal(0, 1, 3)
        sensor.GetInputPort("normal_W").FixValue(context, normal / np.linalg.norm(normal))
    return {
        name: np.array(sensor.GetOutputPort(name).Eval(context))
        for name in ("wrench_S", "wrench_W", "force_magnitude", "normal_force")
    }


@pytest.mark.parametrize("inertia", [False, True])
@pytest.mark.parametrize("with_normal", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_matches_numpy(cell, inertia, with_normal, seed):
    got = _outputs(cell, True, inertia, seed, with_normal)
    ref = _outputs(cell, False, inertia, seed, with_normal)
    for name in got:
        assert_allclose(got[name], ref[name], rtol=1e-12, atol=1e-12, err_msg=name)
    assert np.abs(got["wrench_S"]).max() > 1.0  # a reading, not the zeros of "no sample"


def test_zero_reaction_reads_no_contact(cell):
    got = _outputs(cell, True, True, 3, True, zero_reaction=True)
    ref = _outputs(cell, False, True, 3, True, zero_reaction=True)
    for name in got:
        assert_allclose(got[name], 0.0, atol=0)
        assert_allclose(ref[name], 0.0, atol=0)


def test_processing_runs_the_numpy_path(cell):
    sensor = ForceTorqueSensor(
        cell.plant,
        cell.ft_weld,
        cell.tool_mass,
        cell.p_SToolcm,
        FtSensorConfig(lowpass_cutoff_hz=50.0),
        compiled=True,
    )
    assert not sensor._compiled
