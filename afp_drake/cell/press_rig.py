"""A test rig: the AFP head on a vertical slider pressing on a flat plate with a known force.

The slider's drive carries the moving weight and adds a known press force, so at rest the
contact force equals it exactly. Used to check the F/T sensor against ContactResults, and
to calibrate the roller's compression at the desired force (the contact frame C sits on the
undeformed roller surface, so pressing at f_d it sits this deep inside the part).
"""

import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    Frame,
    PrismaticJoint,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from afp_drake.cell.compaction import band_profile, surface_triangles
from afp_drake.cell.config import PartConfig, RollerConfig
from afp_drake.cell.ft_sensor import ForceTorqueSensor, FtSensorConfig, connect_ft_sensor
from afp_drake.cell.plant import _distal_mass_properties, add_afp_head, add_rigid_part
from afp_drake.paths.mesh_io import load_part_mesh

CARRIAGE_MASS = 0.5  # kg
#: Carriage origin to the contact frame C along the tool axis (m), for the head model.
ADAPTER_SENSOR_ROLLER_CENTRE = 0.040 + 0.110


@dataclass
class PressRig:
    simulator: Simulator
    plant: MultibodyPlant
    sensor: ForceTorqueSensor
    slider: PrismaticJoint
    contact_frame: Frame


def make_plate(path: str | Path, size=(0.30, 0.30, 0.02)) -> Path:
    """A flat plate with its top face at z = 0 of its own frame."""

    plate = trimesh.creation.box(size)
    plate.apply_translation([0.0, 0.0, -size[2] / 2])
    plate.export(path)
    return Path(path)


def build_slider_press(
    plate_stl: str | Path,
    press_force: float,
    roller: RollerConfig | None = None,
    sensor_config: FtSensorConfig | None = None,
    time_step: float = 1e-3,
) -> PressRig:
    roller = roller or RollerConfig()
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=time_step, contact_model="hydroelastic_with_fallback"),
        builder,
    )
    carriage = plant.AddRigidBody(
        "carriage", SpatialInertia(CARRIAGE_MASS, np.zeros(3), UnitInertia(0.01, 0.01, 0.01))
    )
    slider = plant.AddJoint(
        PrismaticJoint("slider", plant.world_frame(), carriage.body_frame(), [0, 0, 1])
    )
    plant.AddJointActuator("slider_drive", slider)
    X_CarriageMount = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0, 0, 0])  # tool down
    mount = plant.AddFrame(FixedOffsetFrame("mount", carriage.body_frame(), X_CarriageMount))
    head, contact_frame = add_afp_head(plant, mount, roller)
    add_rigid_part(plant, load_part_mesh(plate_stl), RigidTransform(), PartConfig())
    plant.Finalize()
    weld = plant.GetJointByName("ft_sensor_weld", head)
    tool_mass, p_SCm, M_tool = _distal_mass_properties(plant, weld)
    sensor = builder.AddSystem(
        ForceTorqueSensor(plant, weld, tool_mass, p_SCm, sensor_config, M_tool)
    )
    connect_ft_sensor(builder, plant, sensor)
    g = -plant.gravity_field().gravity_vector()[2]
    moving_mass = CARRIAGE_MASS + sum(
        plant.get_body(i).default_mass() for i in plant.GetBodyIndices(head)
    )
    drive = builder.AddSystem(ConstantVectorSource([moving_mass * g - press_force]))
    builder.Connect(drive.get_output_port(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    # Contact frame just at the plate's surface.
    slider.set_translation(plant_context, ADAPTER_SENSOR_ROLLER_CENTRE + roller.radius)
    return PressRig(simulator, plant, sensor, slider, contact_frame)


@lru_cache(maxsize=16)
def _compression(radius, width, modulus, dissipation, mu_s, mu_d, hint, force) -> float:
    roller = RollerConfig(radius, width, modulus, dissipation, mu_s, mu_d, hint)
    _, z_C, _ = _settled(roller, force)
    return float(-z_C)


def _settled(roller: RollerConfig, force: float):
    """The rig pressing `roller` with `force` (N) on a flat plate for 1 s: its plant, the
    contact frame C's height over the plate (m) and the ContactResults there."""
    with tempfile.TemporaryDirectory() as tmp:
        rig = build_slider_press(make_plate(Path(tmp) / "plate.stl"), force, roller)
        rig.simulator.AdvanceTo(1.0)
        pc = rig.plant.GetMyContextFromRoot(rig.simulator.get_context())
        X_WC = rig.plant.CalcRelativeTransform(pc, rig.plant.world_frame(), rig.contact_frame)
        results = rig.plant.get_contact_results_output_port().Eval(pc)
    return rig.plant, float(X_WC.translation()[2]), results


def roller_compression(roller: RollerConfig, force: float) -> float:
    """How deep (m) the roller's contact frame C sits inside a flat part when pressing with
    `force` (N) at rest: the roller model's own compression, measured on the rig."""
    return _compression(
        roller.radius,
        roller.width,
        roller.hydroelastic_modulus,
        roller.hunt_crossley_dissipation,
        roller.mu_static,
        roller.mu_dynamic,
        roller.resolution_hint,
        float(force),
    )


@dataclass
class PressedPatch:
    """The roller pressed on the rig's flat plate at rest (SI units): how deep C sits,
    the contact surface's extent along the rolling direction (length) and the axle
    (width), its pressure's peak and mean (force / area), and the pressure along the
    rolling direction through the patch's centre (x, p)."""

    force: float
    delta: float
    contact_length: float
    contact_width: float
    peak_pressure: float
    mean_pressure: float
    x_profile: np.ndarray
    p_profile: np.ndarray


def pressed_patch(roller: RollerConfig, force: float, samples: int = 81) -> PressedPatch:
    """The rig pressing `roller` with `force` (N) for 1 s, measured on Drake's contact
    surface (ContactResults)."""
    _, z_C, results = _settled(roller, force)
    info = results.hydroelastic_contact_info(0)
    surface = info.contact_surface()
    vertices, values, triangles, _ = surface_triangles(surface)
    extent = np.ptp(vertices, axis=0)
    half = 0.6 * extent[0]
    x = np.linspace(-half, half, samples)
    # along the rolling direction (world x here), through the patch's area centroid
    p, *_ = band_profile(vertices, values, triangles, [0, 0, 1], [1, 0, 0], x)
    f = abs(float(info.F_Ac_W().translational()[2]))
    return PressedPatch(
        force=f,
        delta=-z_C,
        contact_length=float(extent[0]),
        contact_width=float(extent[1]),
        peak_pressure=float(values.max()),
        mean_pressure=f / surface.total_area(),
        x_profile=x,
        p_profile=np.asarray(p, dtype=float),
    )
