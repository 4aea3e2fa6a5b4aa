"""The cell's plant piece by piece: the plant's settings, the joints' damping, the tool the
F/T weld carries (against Drake's own spatial inertia of those bodies), a payload the
tool model does not know, a load commissioning identified, the roller's and the part's
contact geometry and properties as SceneGraph holds them, and the self-collision filter."""

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose
from pydrake.geometry import Cylinder, Mesh
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import ContactModel, DiscreteContactApproximation
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import (
    CellConfig,
    IdentifiedCell,
    PartConfig,
    PartPlacement,
    PartPoseError,
    RollerConfig,
)
from afp_drake.cell.disturbances import PayloadConfig
from afp_drake.cell.plant import (
    ARM_JOINTS,
    FT_WELD_JOINT,
    MIN_EXTRA_MASS,
    PAYLOAD_BODY,
    POINT_RADIUS,
    ROLLER_CENTRE_Z,
    add_afp_cell,
    identified_extra_load,
    nominal_model_plant,
    roller_contact_properties,
    tool_mass_properties,
)
from afp_drake.paths import shapes
from afp_drake.paths.mesh_io import load_part_mesh

#: The URDFs' masses: the head body 0.90 kg with its COM 54.4 mm from S, the roller 0.10 kg
#: at its centre 110 mm from S (models/afp_head.urdf).
TOOL_MASS = 1.0
P_S_TOOLCM = np.array([0.0, 0.0, (0.90 * 0.0544 + 0.10 * ROLLER_CENTRE_Z) / TOOL_MASS])
URDF_DAMPING = [15.7, 13.9, 17.9, 13.6, 4.5, 4.7]  # N·m·s/rad, models/lwa4p.urdf


@pytest.fixture
def plate_stl(tmp_path):
    plate = trimesh.creation.box((0.3, 0.3, 0.02))
    plate.apply_translation([0, 0, -0.01])
    path = tmp_path / "plate.stl"
    plate.export(path)
    return path


def _cell(**kw):
    return add_afp_cell(DiagramBuilder(), CellConfig(**kw))


def _tool_inertia(plant, frame_S, bodies):
    context = plant.CreateDefaultContext()
    indices = [plant.GetBodyByName(name).index() for name in bodies]
    return plant.CalcSpatialInertia(context, frame_S, indices).CopyToFullMatrix6()


def test_the_plant_takes_its_step_and_contact_model_from_the_config():
    cell = _cell(
        with_head=False,
        time_step=2e-3,
        contact_model="point",
        discrete_contact_approximation="sap",
    )
    assert cell.plant.time_step() == 2e-3
    assert cell.plant.get_contact_model() == ContactModel.kPoint
    assert cell.plant.get_discrete_contact_approximation() == DiscreteContactApproximation.kSap
    assert cell.plant.is_finalized()
    default = _cell(with_head=False).plant
    assert default.get_contact_model() == ContactModel.kHydroelasticWithFallback
    assert default.get_discrete_contact_approximation() == DiscreteContactApproximation.kLagged


def test_joint_damping_replaces_the_urdf_values_joint_by_joint():
    assert [j.name() for j in _cell(with_head=False).arm_joints] == list(ARM_JOINTS)
    assert [j.default_damping() for j in _cell(with_head=False).arm_joints] == URDF_DAMPING
    damping = [1.0, 2.0, 3.0, 4.0, 0.5, 0.25]
    cell = _cell(with_head=False, joint_damping=damping)
    assert [j.default_damping() for j in cell.arm_joints] == damping
    assert [type(j.default_damping()) for j in cell.arm_joints] == [float] * 6


def test_a_bare_arm_carries_no_tool_and_no_part():
    cell = _cell(with_head=False)
    assert cell.head is None and cell.part is None and cell.part_mesh is None
    assert cell.sensor_frame is None and cell.contact_frame is None and cell.ft_weld is None
    assert cell.tool_mass == 0.0
    assert_allclose(cell.p_SToolcm, np.zeros(3), atol=0)
    assert_allclose(cell.M_SToolSo_S, np.zeros((6, 6)), atol=0)
    assert cell.model_plant is None
    assert cell.flange_frame.name() == "flange"
    assert cell.plant.num_model_instances() == 3  # world, default, the arm


def test_the_tool_model_is_what_the_ft_weld_carries():
    cell = _cell()
    assert cell.ft_weld.name() == FT_WELD_JOINT
    assert cell.sensor_frame.index() == cell.ft_weld.frame_on_child().index()
    assert cell.tool_mass == pytest.approx(TOOL_MASS, rel=1e-12)
    assert isinstance(cell.tool_mass, float)
    assert_allclose(cell.p_SToolcm, P_S_TOOLCM, atol=1e-15)
    M = _tool_inertia(cell.plant, cell.sensor_frame, ["afp_head", "roller"])
    assert_allclose(cell.M_SToolSo_S, M, atol=1e-15)
    mass, p = tool_mass_properties(cell.plant)
    assert mass == pytest.approx(TOOL_MASS, rel=1e-12)
    assert_allclose(p, P_S_TOOLCM, atol=1e-15)
    assert cell.model_plant is None  # the plant is the controller's model
    # what a weld carries is weighed as it is: with a 0.5 kg payload on the head
    payload = PayloadConfig(mass=0.5, p_HPcm=[0.0, 0.02, 0.06])
    mass, p = tool_mass_properties(_cell(payload=payload).plant)
    assert mass == pytest.approx(TOOL_MASS + 0.5, rel=1e-12)
    assert_allclose(p, (TOOL_MASS * P_S_TOOLCM + 0.5 * np.array([0.0, 0.02, 0.06])) / mass)


def test_a_payload_rides_on_the_head_but_not_in_the_tool_model():
    payload = PayloadConfig(mass=0.5, p_HPcm=[0.01, -0.02, 0.06], radius=0.02)
    cell = _cell(payload=payload)
    plant = cell.plant
    body = plant.GetBodyByName(PAYLOAD_BODY, cell.head)
    assert body.default_mass() == 0.5
    I = body.default_rotational_inertia().CopyToFullMatrix3()
    assert_allclose(I, np.eye(3) * 0.4 * 0.5 * 0.02**2, atol=1e-15)  # a solid sphere
    context = plant.CreateDefaultContext()
    X_HB = plant.CalcRelativeTransform(
        context, plant.GetBodyByName("afp_head").body_frame(), body.body_frame()
    )
    assert_allclose(X_HB.translation(), [0.01, -0.02, 0.06], atol=1e-15)
    assert_allclose(X_HB.rotation().matrix(), np.eye(3), atol=0)
    # the tool model is the nominal head's
    assert cell.tool_mass == pytest.approx(TOOL_MASS, rel=1e-12)
    assert_allclose(cell.p_SToolcm, P_S_TOOLCM, atol=1e-15)
    assert_allclose(
        cell.M_SToolSo_S,
        _tool_inertia(plant, cell.sensor_frame, ["afp_head", "roller"]),
        atol=1e-15,
    )
    # and so is the controller's plant: arm + head, no payload
    model = cell.model_plant
    assert model is not None and not model.HasBodyNamed(PAYLOAD_BODY)
    assert model.num_positions() == 6
    mass = model.CalcTotalMass(model.CreateDefaultContext())
    assert mass == pytest.approx(plant.CalcTotalMass(context) - 0.5, rel=1e-12)
    assert _cell(payload=PayloadConfig(mass=0.0)).plant.HasBodyNamed(PAYLOAD_BODY) is False


def test_an_identified_tool_replaces_the_nominal_one_as_a_point_mass_in_s():
    """1.4 kg identified with its COM at (0, 10, 70) mm: the tool model and the controller's
    plant both carry 0.4 kg beyond the head where it puts the COM there."""
    p_ident = np.array([0.0, 0.01, 0.07])
    ident = IdentifiedCell(tool_mass=1.4, p_SToolcm=list(p_ident))
    dm, p_S = identified_extra_load(CellConfig(identified=ident), TOOL_MASS, P_S_TOOLCM)
    assert dm == pytest.approx(0.4, rel=1e-12)
    assert_allclose(TOOL_MASS * P_S_TOOLCM + dm * p_S, 1.4 * p_ident, atol=1e-15)
    cell = _cell(identified=ident)
    assert cell.tool_mass == pytest.approx(1.4, rel=1e-12)
    assert_allclose(cell.p_SToolcm, p_ident, atol=1e-15)
    model = cell.model_plant
    load = model.GetBodyByName("identified_load")
    assert load.default_mass() == pytest.approx(0.4, rel=1e-12)
    assert_allclose(
        load.default_rotational_inertia().CopyToFullMatrix3(),
        np.eye(3) * 0.4 * 0.4 * POINT_RADIUS**2,
        rtol=1e-12,
    )
    S = model.GetJointByName(FT_WELD_JOINT).frame_on_child()
    context = model.CreateDefaultContext()
    X_SL = model.CalcRelativeTransform(context, S, load.body_frame())
    assert_allclose(X_SL.translation(), p_S, atol=1e-15)
    # the tool model's inertia is the model plant's, its head, roller and identified load
    M = _tool_inertia(model, S, ["afp_head", "roller", "identified_load"])
    assert_allclose(cell.M_SToolSo_S, M, atol=1e-12)
    assert cell.plant.HasBodyNamed("identified_load") is False  # the plant never reads it


@pytest.mark.parametrize(
    ("tool_mass", "kept"),
    [
        (0.0, False),
        (0.9, False),
        (TOOL_MASS + 0.5 * MIN_EXTRA_MASS, False),
        (TOOL_MASS + 2 * MIN_EXTRA_MASS, True),
    ],
)
def test_an_identified_tool_no_heavier_than_nominal_keeps_the_nominal_model(tool_mass, kept):
    """Up to MIN_EXTRA_MASS (kg) over the nominal tool adds nothing; from it on, a load."""
    ident = IdentifiedCell(tool_mass=MIN_EXTRA_MASS, p_SToolcm=[0.0, 0.0, 0.05])
    dm, _ = identified_extra_load(CellConfig(identified=ident), 0.0, np.zeros(3))
    assert dm == MIN_EXTRA_MASS
    ident = IdentifiedCell(tool_mass=tool_mass, p_SToolcm=[0.0, 0.0, 0.05] if tool_mass else [])
    extra = identified_extra_load(CellConfig(identified=ident), TOOL_MASS, P_S_TOOLCM)
    assert (extra is not None) is kept
    if kept:
        assert extra[0] == pytest.approx(2 * MIN_EXTRA_MASS, rel=1e-9)
    cell = _cell(identified=ident)
    assert (cell.model_plant is not None) is kept
    if not kept:
        assert cell.tool_mass == pytest.approx(TOOL_MASS, rel=1e-12)


def test_the_nominal_model_plant_keeps_or_drops_the_joint_damping():
    config = CellConfig(time_step=2e-3)
    model = nominal_model_plant(config)
    assert model.time_step() == 2e-3 and model.is_finalized()
    joints = [model.GetJointByName(name) for name in ARM_JOINTS]
    assert [j.default_damping() for j in joints] == URDF_DAMPING
    rigid = nominal_model_plant(config, damping=False)
    assert [rigid.GetJointByName(name).default_damping() for name in ARM_JOINTS] == [0.0] * 6
    assert not model.HasBodyNamed("identified_load")
    mass = model.CalcTotalMass(model.CreateDefaultContext())
    plant = _cell().plant
    assert mass == pytest.approx(plant.CalcTotalMass(plant.CreateDefaultContext()), rel=1e-12)


def test_the_roller_is_a_compliant_cylinder_across_the_feed_with_its_contact_frame_below():
    roller = RollerConfig(
        radius=0.03,
        width=0.04,
        hydroelastic_modulus=3e6,
        hunt_crossley_dissipation=7.0,
        mu_static=0.5,
        mu_dynamic=0.4,
        resolution_hint=0.005,
    )
    cell = _cell(roller=roller)
    plant, inspector = cell.plant, cell.scene_graph.model_inspector()
    (geometry,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("roller"))
    shape = inspector.GetShape(geometry)
    assert isinstance(shape, Cylinder)
    assert (shape.radius(), shape.length()) == (0.03, 0.04)
    axle = inspector.GetPoseInFrame(geometry).rotation().matrix()[:, 2]
    assert_allclose(np.abs(axle), [0.0, 1.0, 0.0], atol=1e-15)  # the axle along y
    assert inspector.GetName(geometry).endswith("roller_collision")
    props = inspector.GetProximityProperties(geometry)
    assert props.GetProperty("hydroelastic", "hydroelastic_modulus") == 3e6
    assert props.GetProperty("hydroelastic", "resolution_hint") == 0.005
    assert props.GetProperty("material", "hunt_crossley_dissipation") == 7.0
    friction = props.GetProperty("material", "coulomb_friction")
    assert (friction.static_friction(), friction.dynamic_friction()) == (0.5, 0.4)
    standalone = roller_contact_properties(roller)
    assert standalone.GetProperty("hydroelastic", "hydroelastic_modulus") == 3e6
    (visual,) = plant.GetVisualGeometriesForBody(plant.GetBodyByName("roller"))
    assert isinstance(inspector.GetShape(visual), Cylinder)
    assert inspector.GetName(visual) == "afp_head::roller_visual"
    # C on the roller's lowest line: one radius beyond its centre along the tool axis
    context = plant.CreateDefaultContext()
    X_HC = plant.CalcRelativeTransform(
        context, plant.GetBodyByName("afp_head").body_frame(), cell.contact_frame
    )
    assert_allclose(X_HC.translation(), [0.0, 0.0, ROLLER_CENTRE_Z + 0.03], atol=1e-15)
    assert_allclose(X_HC.rotation().matrix(), np.eye(3), atol=0)
    assert cell.contact_frame.name() == "roller_contact"


def _part_geometry(cell, name="part"):
    plant, inspector = cell.plant, cell.scene_graph.model_inspector()
    (geometry,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(f"{name}_body"))
    return inspector, geometry


def test_a_rigid_part_is_welded_where_it_really_is_with_its_friction(plate_stl):
    error = PartPoseError(dp_W=[0.002, -0.001, 0.0005], drpy_deg=[0.5, -0.3, 1.0])
    placement = PartPlacement(p_WP=[0.4, 0.0, 0.1])
    part = PartConfig(
        stl=str(plate_stl),
        placement=placement,
        pose_error=error,
        name="skin",
        mu_static=0.6,
        mu_dynamic=0.45,
        hunt_crossley_dissipation=3.0,
    )
    cell = _cell(part=part)
    plant = cell.plant
    assert cell.part == plant.GetModelInstanceByName("skin")
    context = plant.CreateDefaultContext()
    X_WP = plant.CalcRelativeTransform(
        context, plant.world_frame(), plant.GetBodyByName("skin_body").body_frame()
    )
    expected = error.applied_to(placement.X_WP())
    assert_allclose(X_WP.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-15)
    assert_allclose(cell.X_WP.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-15)
    assert_allclose(cell.X_WP_nominal.GetAsMatrix4(), placement.X_WP().GetAsMatrix4(), atol=0)
    assert plant.num_positions() == 6  # welded
    inspector, geometry = _part_geometry(cell, "skin")
    assert inspector.GetName(geometry).endswith("skin_collision")
    assert isinstance(inspector.GetShape(geometry), Mesh)
    assert str(inspector.GetShape(geometry).source().path()).endswith(".obj")
    props = inspector.GetProximityProperties(geometry)
    assert not props.HasProperty("hydroelastic", "hydroelastic_modulus")  # rigid
    assert props.HasProperty("hydroelastic", "compliance_type")
    friction = props.GetProperty("material", "coulomb_friction")
    assert (friction.static_friction(), friction.dynamic_friction()) == (0.6, 0.45)
    assert props.GetProperty("material", "hunt_crossley_dissipation") == 3.0
    (visual,) = plant.GetVisualGeometriesForBody(plant.GetBodyByName("skin_body"))
    assert inspector.GetName(visual).endswith("skin_visual")
    assert cell.part_mesh is not None and len(cell.part_mesh.mesh.faces) == 12


def test_a_compliant_part_collides_through_its_layer_volume(tmp_path):
    sheet = shapes.curved_sheet(tmp_path / "sheet.stl", amplitude=0.0, size=(0.08, 0.05))
    part = PartConfig(stl=str(sheet), hydroelastic_modulus=5e7, compliant_layer_thickness=0.004)
    inspector, geometry = _part_geometry(_cell(part=part))
    shape = inspector.GetShape(geometry)
    assert isinstance(shape, Mesh) and str(shape.source().path()).endswith(".vtk")
    props = inspector.GetProximityProperties(geometry)
    assert props.GetProperty("hydroelastic", "hydroelastic_modulus") == 5e7
    assert props.GetProperty("hydroelastic", "resolution_hint") == 0.004


def test_the_part_given_is_the_part_the_plant_holds(plate_stl):
    """A part mesh handed in (as the planner laid it out) is used as it is, not reloaded."""
    mesh = load_part_mesh(plate_stl, units="m")
    cell = add_afp_cell(DiagramBuilder(), CellConfig(part=PartConfig(stl="")), part_mesh=mesh)
    assert cell.part_mesh is mesh and cell.part is not None
    config = CellConfig()
    assert add_afp_cell(DiagramBuilder(), config).config is config


def test_the_part_is_loaded_in_the_units_its_config_names(tmp_path):
    """A 15 × 15 × 2 plate said to be in mm is 15 mm across (read as metres, the default
    guess for so small a number, it would be 15 m)."""
    plate = trimesh.creation.box((15.0, 15.0, 2.0))
    path = tmp_path / "small.stl"
    plate.export(path)
    cell = _cell(with_head=False, part=PartConfig(stl=str(path), units="mm"))
    assert_allclose(cell.part_mesh.mesh.extents, [0.015, 0.015, 0.002], rtol=1e-9)
    assert add_afp_cell(DiagramBuilder(), CellConfig()).part is None  # no STL, no part


def test_a_registered_part_pose_is_the_one_the_courses_are_planned_on():
    ident = IdentifiedCell(part_p_WP=[0.41, 0.01, 0.1], part_rpy_WP_deg=[0.0, 0.0, 2.0])
    cell = _cell(with_head=False, identified=ident)
    expected = RigidTransform(RollPitchYaw(np.radians([0.0, 0.0, 2.0])), [0.41, 0.01, 0.1])
    assert_allclose(cell.X_WP_nominal.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-15)


def test_arm_and_head_never_collide_with_themselves_but_do_with_the_part(plate_stl):
    cell = _cell(part=PartConfig(stl=str(plate_stl)))
    plant, inspector = cell.plant, cell.scene_graph.model_inspector()

    def geometries(instance):
        return [
            g
            for i in plant.GetBodyIndices(instance)
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(i))
        ]

    own = geometries(cell.arm) + geometries(cell.head)
    assert len(own) >= 8
    for k, a in enumerate(own):
        for b in own[k + 1 :]:
            assert inspector.CollisionFiltered(a, b)
    (part,) = geometries(cell.part)
    for a in own:
        assert not inspector.CollisionFiltered(a, part)
