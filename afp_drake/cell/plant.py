"""The physical cell: LWA 4P arm, AFP head and a part, in one MultibodyPlant.

`add_afp_cell(builder, config)` adds a discrete `MultibodyPlant` (1 ms, hydroelastic with
fallback) and its `SceneGraph` to a `DiagramBuilder`:

* the arm (`models/lwa4p.urdf`) welded at the world origin,
* the AFP head (`models/afp_head.urdf`) on the arm's `flange` frame, with the compliant
  hydroelastic roller registered from `RollerConfig` and the roller contact frame C,
* a part (the user's STL, converted to OBJ) as a rigid hydroelastic mesh at pose X_WP,

then finalizes the plant and filters self-collision within arm + head. It returns
`CellHandles`: the plant, scene graph, model instances, named frames and the numbers
downstream systems need (tool mass and COM for the F/T gravity compensation).

Frames (monogram notation): W world, F flange, S F/T sensor measurement frame (the
sensor's tool face), H head body, C roller contact frame (on the roller's surface line,
x feed direction, y roller axle, z tool axis into the part), P part.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    CollisionFilterDeclaration,
    Cylinder,
    GeometrySet,
    Mesh,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    BodyIndex,
    FixedOffsetFrame,
    Frame,
    Joint,
    ModelInstanceIndex,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import DiagramBuilder

from afp_drake import MODELS_DIR
from afp_drake.cell.config import (
    CellConfig,
    PartConfig,
    RollerConfig,
    part_stl_path,
    planning_pose,
    validate_cell_config,
)
from afp_drake.cell.disturbances import PayloadConfig
from afp_drake.paths.mesh_io import (
    PartMesh,
    decimated,
    layer_vtk_for_drake,
    load_part_mesh,
    obj_for_drake,
)

ARM_URDF = MODELS_DIR / "lwa4p.urdf"
HEAD_URDF = MODELS_DIR / "afp_head.urdf"

#: Arm joint names, base to flange.
ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 7))
#: The weld whose reaction wrench is the F/T measurement (sensor body → head).
FT_WELD_JOINT = "ft_sensor_weld"
#: Roller centre beyond the sensor face along the tool axis (m), fixed by the head design.
ROLLER_CENTRE_Z = 0.110


@dataclass
class CellHandles:
    """What `add_afp_cell` built, for wiring and measuring."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: ModelInstanceIndex
    head: ModelInstanceIndex | None
    part: ModelInstanceIndex | None
    flange_frame: Frame
    sensor_frame: Frame | None  # S: the F/T measurement frame (the weld's child frame)
    contact_frame: Frame | None  # C: roller contact frame
    ft_weld: Joint | None
    tool_mass: float  # kg distal of the F/T weld (head + roller)
    p_SToolcm: np.ndarray  # tool COM in S (m)
    M_SToolSo_S: np.ndarray  # tool spatial inertia about So in S, 6 × 6 [rot; trans]
    part_mesh: PartMesh | None
    X_WP: RigidTransform  # the part as placed in the plant (nominal + pose_error)
    arm_joints: list[Joint]
    config: CellConfig
    #: The controller's model of arm + head (no payload), for gravity compensation, when
    #: the plant carries a payload it does not know; None: the plant is the model.
    model_plant: MultibodyPlant | None = None
    X_WP_nominal: RigidTransform | None = None  # the part's pose the courses are planned on


def add_afp_cell(
    builder: DiagramBuilder, config: CellConfig | None = None, part_mesh: PartMesh | None = None
) -> CellHandles:
    """Adds the plant and scene graph with arm, head and part; finalizes the plant.

    `part_mesh` is the part as the tool paths were planned on (loaded and oriented towards
    the tool, `sim.scenario.part_courses`), so that the plant collides with the very
    surface the courses lie on; None loads `config.part.stl` as it is.
    """
    config = config or CellConfig()
    validate_cell_config(config)
    if part_mesh is None and config.part.stl:
        # Load and check the part before building anything: bad input fails first.
        part_mesh = load_part_mesh(part_stl_path(config.part), units=config.part.units)

    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=config.time_step,
            contact_model=config.contact_model,
            discrete_contact_approximation=config.discrete_contact_approximation,
        ),
        builder,
    )
    parser = Parser(plant)
    (arm,) = parser.AddModels(str(ARM_URDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", arm))
    arm_joints = [plant.GetJointByName(name, arm) for name in ARM_JOINTS]
    if config.joint_damping:
        for joint, damping in zip(arm_joints, config.joint_damping, strict=True):
            joint.set_default_damping(float(damping))
    flange = plant.GetFrameByName("flange", arm)

    head = sensor_frame = contact_frame = ft_weld = None
    tool_mass, p_SToolcm, M_tool = 0.0, np.zeros(3), np.zeros((6, 6))
    if config.with_head:
        head, contact_frame = add_afp_head(plant, flange, config.roller)
        ft_weld = plant.GetJointByName(FT_WELD_JOINT, head)
        sensor_frame = ft_weld.frame_on_child()

    payload = None
    if head is not None and config.payload.mass > 0:
        payload = _add_payload(plant, head, config.payload)

    # The part where it really is (its placement and pose error), and the pose the courses
    # are planned on (the placement, or the pose registered by touch).
    X_WP = config.part.pose_error.applied_to(config.part.placement.X_WP())
    X_WP_nominal = planning_pose(config)
    part = None
    if part_mesh is not None:
        part = add_rigid_part(plant, part_mesh, X_WP, config.part)

    plant.Finalize()
    _filter_self_collisions(plant, scene_graph, [m for m in (arm, head) if m is not None])
    extra = None
    if head is not None:
        # The F/T tool model: the nominal tool, without a payload the model does not know,
        # or the tool as commissioning identified it.
        tool_mass, p_SToolcm, M_tool = _distal_mass_properties(plant, ft_weld, exclude=payload)
        extra = identified_extra_load(config, tool_mass, p_SToolcm)
        if extra is not None:
            tool_mass, p_SToolcm, M_tool = _with_point_mass(tool_mass, p_SToolcm, M_tool, *extra)
    return CellHandles(
        plant=plant,
        scene_graph=scene_graph,
        arm=arm,
        head=head,
        part=part,
        flange_frame=flange,
        sensor_frame=sensor_frame,
        contact_frame=contact_frame,
        ft_weld=ft_weld,
        tool_mass=tool_mass,
        p_SToolcm=p_SToolcm,
        M_SToolSo_S=M_tool,
        part_mesh=part_mesh,
        X_WP=X_WP,
        arm_joints=arm_joints,
        config=config,
        model_plant=(
            nominal_model_plant(config, extra) if payload is not None or extra is not None else None
        ),
        X_WP_nominal=X_WP_nominal,
    )


#: The payload body's name (welded to the head's `afp_head` body).
PAYLOAD_BODY = "unmodelled_payload"


def _add_payload(plant: MultibodyPlant, head: ModelInstanceIndex, payload: PayloadConfig):
    """A solid sphere of the payload's mass welded to the head at p_HPcm."""
    body = plant.AddRigidBody(
        PAYLOAD_BODY,
        head,
        SpatialInertia.SolidSphereWithMass(float(payload.mass), float(payload.radius)),
    )
    head_body = plant.GetBodyByName("afp_head", head)
    plant.WeldFrames(
        head_body.body_frame(), body.body_frame(), RigidTransform(np.asarray(payload.p_HPcm))
    )
    return body


def nominal_model_plant(config: CellConfig, extra=None, damping: bool = True) -> MultibodyPlant:
    """The controller's model: arm + nominal head (no payload, no geometry, no part),
    the same joints in the same order as the plant's; `extra` = (mass, p_S) adds the
    load commissioning identified beyond the nominal head, a point mass at p_S in S.
    damping=False leaves the joints' viscous damping out (a rigid-body model only)."""
    model = MultibodyPlant(config.time_step)
    parser = Parser(model)
    (arm,) = parser.AddModels(str(ARM_URDF))
    if not damping:
        for name in ARM_JOINTS:
            model.GetJointByName(name, arm).set_default_damping(0.0)
    model.WeldFrames(model.world_frame(), model.GetFrameByName("base_link", arm))
    (head,) = parser.AddModels(str(HEAD_URDF))
    model.WeldFrames(model.GetFrameByName("flange", arm), model.GetFrameByName("afp_adapter", head))
    if extra is not None:
        mass, p_S = extra
        body = model.AddRigidBody(
            "identified_load", head, SpatialInertia.SolidSphereWithMass(float(mass), POINT_RADIUS)
        )
        S = model.GetJointByName(FT_WELD_JOINT, head).frame_on_child()
        model.WeldFrames(S, body.body_frame(), RigidTransform(np.asarray(p_S, dtype=float)))
    model.Finalize()
    return model


def tool_mass_properties(plant: MultibodyPlant) -> tuple[float, np.ndarray]:
    """Mass (kg) and COM in S (m) of what the F/T weld of `plant` carries."""
    mass, p_SCm, _ = _distal_mass_properties(plant, plant.GetJointByName(FT_WELD_JOINT))
    return mass, p_SCm


#: The identified load is a small solid sphere of this radius (m) at its centre of mass.
POINT_RADIUS = 1e-3
#: Below this difference from the nominal tool mass (kg) the identified load adds nothing.
MIN_EXTRA_MASS = 1e-4


def identified_extra_load(config: CellConfig, nominal_mass: float, nominal_com: np.ndarray):
    """(mass, p_S) of the load commissioning found beyond the nominal tool (a point mass in
    S), or None: none identified, or within MIN_EXTRA_MASS of the nominal mass (a
    lighter tool than nominal cannot be a point mass; the nominal model is kept)."""
    ident = config.identified
    if not ident.has_tool():
        return None
    dm = ident.tool_mass - nominal_mass
    if dm < MIN_EXTRA_MASS:
        return None
    dh = ident.tool_mass * np.asarray(ident.p_SToolcm, dtype=float) - nominal_mass * nominal_com
    return dm, dh / dm


def _with_point_mass(mass, p_SCm, M_SSo_S, dm, p_S):
    """The tool's mass, COM and spatial inertia about So in S with a point mass dm at p_S."""
    M = M_SSo_S.copy()
    point = SpatialInertia.SolidSphereWithMass(float(dm), POINT_RADIUS)
    M += point.Shift(-np.asarray(p_S, dtype=float)).CopyToFullMatrix6()
    total = mass + dm
    return total, (mass * np.asarray(p_SCm) + dm * np.asarray(p_S)) / total, M


#: The roller's cylinder in its body frame: its axle (the cylinder's z) along y.
X_RG = RigidTransform(RollPitchYaw(np.pi / 2, 0.0, 0.0), np.zeros(3))


def roller_contact_properties(roller: RollerConfig) -> ProximityProperties:
    """The roller's compliant hydroelastic and contact-material properties."""
    props = ProximityProperties()
    AddCompliantHydroelasticProperties(
        resolution_hint=roller.resolution_hint,
        hydroelastic_modulus=roller.hydroelastic_modulus,
        properties=props,
    )
    AddContactMaterial(
        dissipation=roller.hunt_crossley_dissipation,
        friction=CoulombFriction(roller.mu_static, roller.mu_dynamic),
        properties=props,
    )
    return props


def add_afp_head(
    plant: MultibodyPlant, parent_frame: Frame, roller: RollerConfig
) -> tuple[ModelInstanceIndex, Frame]:
    """Adds the head model welded to `parent_frame` (the flange), registers the roller's
    compliant hydroelastic cylinder and adds the contact frame C. Returns (head, C)."""
    (head,) = Parser(plant).AddModels(str(HEAD_URDF))
    plant.WeldFrames(parent_frame, plant.GetFrameByName("afp_adapter", head))
    roller_body = plant.GetBodyByName("roller", head)
    shape = Cylinder(roller.radius, roller.width)
    props = roller_contact_properties(roller)
    plant.RegisterCollisionGeometry(roller_body, X_RG, shape, "roller_collision", props)
    plant.RegisterVisualGeometry(
        roller_body, X_RG, shape, "roller_visual", np.array([0.15, 0.15, 0.15, 1.0])
    )
    head_body = plant.GetBodyByName("afp_head", head)
    contact_frame = plant.AddFrame(
        FixedOffsetFrame(
            "roller_contact",
            head_body.body_frame(),
            RigidTransform([0.0, 0.0, ROLLER_CENTRE_Z + roller.radius]),
        )
    )
    return head, contact_frame


def add_rigid_part(
    plant: MultibodyPlant, part_mesh: PartMesh, X_WP: RigidTransform, part: PartConfig
) -> ModelInstanceIndex:
    """Adds the part as a rigid hydroelastic mesh on a body welded to the world at X_WP."""
    obj = obj_for_drake(decimated(part_mesh, part.collision_faces))
    instance = plant.AddModelInstance(part.name)
    # Welded to the world, so its inertia never enters the dynamics; it must be valid.
    body = plant.AddRigidBody(
        f"{part.name}_body", instance, SpatialInertia(1.0, np.zeros(3), UnitInertia(1, 1, 1))
    )
    plant.WeldFrames(plant.world_frame(), body.body_frame(), X_WP)
    props = ProximityProperties()
    if part.hydroelastic_modulus > 0:
        AddCompliantHydroelasticProperties(
            resolution_hint=part.compliant_layer_thickness,
            hydroelastic_modulus=part.hydroelastic_modulus,
            properties=props,
        )
    else:
        AddRigidHydroelasticProperties(properties=props)
    AddContactMaterial(
        dissipation=part.hunt_crossley_dissipation,
        friction=CoulombFriction(part.mu_static, part.mu_dynamic),
        properties=props,
    )
    shape = Mesh(str(obj))
    collision = shape
    if part.hydroelastic_modulus > 0:
        # A part that gives: its layup side as a compliant layer (a tetrahedral volume mesh
        # under the surface), which replaces the rigid surface in contact.
        collision = Mesh(
            str(
                layer_vtk_for_drake(
                    decimated(part_mesh, part.collision_faces), part.compliant_layer_thickness
                )
            )
        )
    plant.RegisterCollisionGeometry(
        body, RigidTransform(), collision, f"{part.name}_collision", props
    )
    plant.RegisterVisualGeometry(
        body, RigidTransform(), shape, f"{part.name}_visual", np.array([0.86, 0.84, 0.78, 1.0])
    )
    return instance


def _filter_self_collisions(
    plant: MultibodyPlant, scene_graph: SceneGraph, instances: list[ModelInstanceIndex]
) -> None:
    """Arm and head never collide with themselves (adjacent balls overlap by design);
    they still collide with the part."""
    bodies = [plant.get_body(i) for m in instances for i in plant.GetBodyIndices(m)]
    geometries: GeometrySet = plant.CollectRegisteredGeometries(bodies)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )


def _distal_mass_properties(
    plant: MultibodyPlant, weld: Joint, exclude=None
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM (in the weld's child frame S) and spatial inertia about So in S of the
    bodies the F/T weld carries: the subtree rooted at the weld's child body (without the
    body `exclude`, a payload the tool model does not know)."""
    context = plant.CreateDefaultContext()
    S = weld.frame_on_child()
    children: dict[BodyIndex, list[BodyIndex]] = {}
    for i in plant.GetJointIndices():
        j = plant.get_joint(i)
        children.setdefault(j.parent_body().index(), []).append(j.child_body().index())
    distal, stack = [], [weld.child_body().index()]
    while stack:
        b = stack.pop()
        if exclude is None or b != exclude.index():
            distal.append(plant.get_body(b))
        stack.extend(children.get(b, []))
    mass = sum(b.default_mass() for b in distal)
    p = np.zeros(3)
    M = np.zeros((6, 6))
    for b in distal:
        X_SB = plant.CalcRelativeTransform(context, S, b.body_frame())
        p += b.default_mass() * (X_SB @ b.default_com())
        M_BSo_S = b.default_spatial_inertia().ReExpress(X_SB.rotation()).Shift(-X_SB.translation())
        M += M_BSo_S.CopyToFullMatrix6()
    return float(mass), p / mass, M
