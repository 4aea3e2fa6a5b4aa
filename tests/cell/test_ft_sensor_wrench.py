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
    add_ft_sensor,
    connect_ft_sensor,
)
from afp_drake.cell.plant import add_afp_cell
from afp_drake.errors import AfpInputError

#: A pose with every joint off zero, so that S, the head and world share no axis.
Q_TILTED = np.array([0.3, 0.6, -1.1, 0.4, 0.9, -0.5])


def _held(F_W: np.ndarray, tare=None, config: FtSensorConfig | None = None):
    """(sensor, its context, X_WS, p_WC) after 50 ms at rest under F_W applied at C; with a
    `config`, the sensor as the cell adds it (`add_ft_sensor`)."""
    builder = DiagramBuilder()
    cell = add_afp_cell(builder, CellConfig())
    plant = cell.plant
    if config is None:
        sensor = builder.AddSystem(
            ForceTorqueSensor(plant, cell.ft_weld, cell.tool_mass, cell.p_SToolcm, tare=tare)
        )
        connect_ft_sensor(builder, plant, sensor)
    else:
        sensor = add_ft_sensor(builder, cell, config, tare=tare)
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


def test_the_identified_offsets_are_taken_off_the_reading():
    """Commissioning's F/T offsets (cell.identified): the reading less b_F + d_F t and b_M,
    in every output."""
    from afp_drake.cell.config import IdentifiedCell

    F_W = np.array([3.0, -2.0, 5.0])
    tare = IdentifiedCell(
        ft_force_offset=[0.1, -0.2, 0.3],
        ft_force_drift=[0.01, 0.0, -0.02],
        ft_torque_offset=[0.01, 0.02, -0.03],
    )
    plain, pc, X_WS, _ = _held(F_W)
    tared, tc, _, _ = _held(F_W, tare=tare)
    expected = plain.GetOutputPort("wrench_S").Eval(pc) - tare.tare_at(0.05)
    assert_allclose(tared.GetOutputPort("wrench_S").Eval(tc), expected, atol=1e-9)
    R = X_WS.rotation().matrix()
    assert_allclose(tared.GetOutputPort("wrench_W").Eval(tc)[:3], R @ expected[:3], atol=1e-9)
    assert tared.GetOutputPort("force_magnitude").Eval(tc)[0] == pytest.approx(
        np.linalg.norm(expected[:3]), abs=1e-9
    )
    assert tared.GetOutputPort("normal_force").Eval(tc)[0] == pytest.approx(
        -R[:, 2] @ (R @ expected[:3]), abs=1e-9
    )


def test_an_identified_tool_is_the_sensor_and_gravity_models_tool():
    """A payload the nominal model lacks, identified exactly: the F/T tool model and the
    controller's model carry it (g(q) equal to the plant's)."""
    from afp_drake.cell.config import IdentifiedCell
    from afp_drake.cell.disturbances import PayloadConfig

    nominal = add_afp_cell(DiagramBuilder(), CellConfig())
    m0, c0 = nominal.tool_mass, nominal.p_SToolcm
    p = np.array([0.02, 0.0, 0.06])
    m = m0 + 0.1
    c = (m0 * c0 + 0.1 * p) / m
    config = CellConfig(
        payload=PayloadConfig(mass=0.1, p_HPcm=p.tolist()),
        identified=IdentifiedCell(tool_mass=m, p_SToolcm=c.tolist()),
    )
    cell = add_afp_cell(DiagramBuilder(), config)
    assert cell.tool_mass == pytest.approx(m, abs=1e-12)
    assert_allclose(cell.p_SToolcm, c, atol=1e-12)
    plant, model = cell.plant, cell.model_plant
    pc, mc = plant.CreateDefaultContext(), model.CreateDefaultContext()
    plant.SetPositions(pc, Q_TILTED)
    model.SetPositions(mc, Q_TILTED)
    assert_allclose(
        model.CalcGravityGeneralizedForces(mc), plant.CalcGravityGeneralizedForces(pc), atol=1e-9
    )
    # without the identified tool, the model lacks the payload's weight
    bare = add_afp_cell(DiagramBuilder(), CellConfig(payload=config.payload)).model_plant
    bc = bare.CreateDefaultContext()
    bare.SetPositions(bc, Q_TILTED)
    assert (
        np.abs(bare.CalcGravityGeneralizedForces(bc) - plant.CalcGravityGeneralizedForces(pc)).max()
        > 0.05
    )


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


def test_the_bias_is_its_offset_plus_its_drift_times_the_time():
    assert_allclose(FtSensorConfig().bias_at(3.0), np.zeros(3), atol=0)
    assert_allclose(FtSensorConfig(bias_force=[1.0, 2.0, -3.0]).bias_at(5.0), [1.0, 2.0, -3.0])
    assert_allclose(FtSensorConfig(bias_drift=[1.0, 2.0, -3.0]).bias_at(0.5), [0.5, 1.0, -1.5])
    both = FtSensorConfig(bias_force=[0.5, -0.2, 1.0], bias_drift=[0.0, 2.0, -4.0])
    assert_allclose(both.bias_at(0.25), [0.5, 0.3, 0.0], atol=1e-15)
    assert_allclose(both.bias_at(0.0), [0.5, -0.2, 1.0], atol=0)


def test_a_biased_sensor_reads_its_bias_at_rest_and_its_ideal_wrench_does_not():
    """In free air at rest the reading is the bias at the reading's time, on the force only;
    the ideal (compensated, unprocessed) wrench stays zero. The sensor as the cell adds it:
    named "ft_sensor", carrying the cell's tool."""
    config = FtSensorConfig(bias_force=[0.5, -0.2, 1.0], bias_drift=[0.0, 1.0, -0.8])
    sensor, sc, _, _ = _held(np.zeros(3), config=config)
    assert sensor.get_name() == "ft_sensor"
    t = sc.get_time()
    assert t == pytest.approx(0.05)
    wrench = sensor.GetOutputPort("wrench_S").Eval(sc)
    assert_allclose(wrench[:3], config.bias_at(t), atol=2e-3)
    assert_allclose(wrench[3:], np.zeros(3), atol=2e-3)
    assert np.abs(config.bias_at(t) - config.bias_at(0.0)).max() > 0.04  # it drifted
    assert_allclose(sensor.ideal_wrench_S(sc), np.zeros(6), atol=2e-3)


@pytest.mark.parametrize("F_W", [[3.0, -2.0, 5.0]])
def test_the_ideal_wrench_is_the_reading_of_an_unprocessed_sensor(F_W):
    sensor, sc, _, _ = _held(np.asarray(F_W), config=FtSensorConfig())
    reading = sensor.GetOutputPort("wrench_S").Eval(sc)
    assert np.linalg.norm(reading[:3]) == pytest.approx(np.linalg.norm(F_W), rel=1e-3)
    assert_allclose(sensor.ideal_wrench_S(sc), reading, atol=1e-12)
