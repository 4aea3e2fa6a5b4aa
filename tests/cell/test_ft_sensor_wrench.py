"""The F/T sensor's whole wrench, force and moment, in S and in world, against a known
load on the tool: a force of known world components at the roller contact point, the arm
held at rest in a tilted pose (no gravity or inertia of the tool left in the reading)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig
from afp_drake.cell.ft_sensor import (
    ForceTorqueSensor,
    FtSensorConfig,
    _cross,
    connect_ft_sensor,
)
from afp_drake.cell.plant import add_afp_cell
from afp_drake.errors import AfpInputError

#: A pose with every joint off zero, so that S, the head and world share no axis.
Q_TILTED = np.array([0.3, 0.6, -1.1, 0.4, 0.9, -0.5])


def _held(F_W: np.ndarray):
    """(sensor, its context, X_WS, p_WC) after 50 ms at rest under F_W applied at C."""
    builder = DiagramBuilder()
    cell = add_afp_cell(builder, CellConfig())
    plant = cell.plant
    sensor = builder.AddSystem(
        ForceTorqueSensor(plant, cell.ft_weld, cell.tool_mass, cell.p_SToolcm)
    )
    connect_ft_sensor(builder, plant, sensor)
    builder.ExportInput(plant.get_actuation_input_port(), "tau")
    builder.ExportInput(plant.get_applied_spatial_force_input_port(), "f_ext")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    plant.SetPositions(pc, Q_TILTED)
    head = cell.contact_frame.body()
    p_HC = cell.contact_frame.GetFixedPoseInBodyFrame().translation()
    force = ExternallyAppliedSpatialForce()
    force.body_index = head.index()
    force.p_BoBq_B = p_HC
    force.F_Bq_W = SpatialForce(np.zeros(3), F_W)
    diagram.GetInputPort("f_ext").FixValue(context, [force])
    # Hold the arm: gravity and the applied force both balanced, M v̇ = 0.
    J = plant.CalcJacobianTranslationalVelocity(
        pc,
        JacobianWrtVariable.kV,
        cell.contact_frame,
        np.zeros(3),
        plant.world_frame(),
        plant.world_frame(),
    )
    tau = -plant.CalcGravityGeneralizedForces(pc) - J.T @ F_W
    diagram.GetInputPort("tau").FixValue(context, tau)
    Simulator(diagram, context).AdvanceTo(0.05)
    assert np.max(np.abs(plant.GetVelocities(pc))) < 1e-8, "the arm is held at rest"
    X_WS = cell.sensor_frame.CalcPoseInWorld(pc)
    p_WC = cell.contact_frame.CalcPoseInWorld(pc).translation()
    return sensor, sensor.GetMyContextFromRoot(context), X_WS, p_WC


def test_free_air_at_rest_reads_a_zero_wrench_force_and_moment():
    sensor, sc, _, _ = _held(np.zeros(3))
    # The tool's weight acts at its centre of mass: removing it must remove its moment
    # about So too (a moment of r × w, not w × r).
    assert_allclose(sensor.GetOutputPort("wrench_S").Eval(sc), np.zeros(6), atol=2e-3)
    assert_allclose(sensor.GetOutputPort("wrench_W").Eval(sc), np.zeros(6), atol=2e-3)


@pytest.mark.parametrize("F_W", [[3.0, -2.0, 5.0], [0.0, 0.0, -10.0]])
def test_the_wrench_is_the_load_on_the_tool_in_S_and_in_world(F_W):
    F_W = np.asarray(F_W)
    sensor, sc, X_WS, p_WC = _held(F_W)
    M_W = np.cross(p_WC - X_WS.translation(), F_W)  # the load's moment about So
    wrench_W = sensor.GetOutputPort("wrench_W").Eval(sc)
    assert_allclose(wrench_W[:3], F_W, atol=2e-3)
    assert_allclose(wrench_W[3:], M_W, atol=2e-3)
    R_SW = X_WS.rotation().inverse().matrix()
    wrench_S = sensor.GetOutputPort("wrench_S").Eval(sc)
    assert_allclose(wrench_S[:3], R_SW @ F_W, atol=2e-3)
    assert_allclose(wrench_S[3:], R_SW @ M_W, atol=2e-3)


def test_force_magnitude_is_of_the_force_alone_and_normal_force_is_along_normal_W():
    """|F| (paper eq. 9) leaves the moment out; with normal_W connected the normal force
    is n·F in world, and without it the tool axis (−z_S) is the normal."""
    F_W = np.array([3.0, -2.0, 5.0])
    sensor, sc, X_WS, p_WC = _held(F_W)
    assert np.linalg.norm(np.cross(p_WC - X_WS.translation(), F_W)) > 0.1, "a moment about So"
    magnitude = sensor.GetOutputPort("force_magnitude")
    assert magnitude.size() == 1
    assert magnitude.Eval(sc)[0] == pytest.approx(np.linalg.norm(F_W), abs=2e-3)
    normal = sensor.GetOutputPort("normal_force")
    assert normal.size() == 1
    z_S = X_WS.rotation().matrix()[:, 2]
    assert normal.Eval(sc)[0] == pytest.approx(-z_S @ F_W, abs=2e-3)
    n_W = np.array([0.0, 0.6, 0.8])
    sensor.GetInputPort("normal_W").FixValue(sc, n_W)
    assert normal.Eval(sc)[0] == pytest.approx(n_W @ F_W, abs=2e-3)


def test_cross_product_helper_is_the_cross_product():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert_allclose(_cross(a, b), np.cross(a, b), rtol=0, atol=1e-15)


def test_inertia_compensation_without_the_tools_inertia_is_one_clear_error():
    from pydrake.systems.framework import DiagramBuilder

    cell = add_afp_cell(DiagramBuilder(), CellConfig())
    with pytest.raises(
        AfpInputError, match="^inertia_compensation needs the tool's spatial inertia M_SSo_S$"
    ):
        ForceTorqueSensor(
            cell.plant,
            cell.ft_weld,
            cell.tool_mass,
            cell.p_SToolcm,
            FtSensorConfig(inertia_compensation=True),
        )
