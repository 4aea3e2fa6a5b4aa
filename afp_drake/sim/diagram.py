"""The AFP diagram: plant, references, sensors and the hybrid controller.

    diagram, handles = build_afp_diagram(config, meshcat=None)

wires (docs/design.md §2–3, paper Figure 4)

    q_d, v_d ─► JointPid ─► τ_pid ─► NN_q ─► τ_q ──────────┐
    f_d, f_n ─► ForcePi  ─► u_pi  ─► NN_f ─► u_f ──────────┼─► SelectionMixer ─► τ ─► plant
    J_C (ContactKinematics, desired task frame) ────────────┤   (+ g(q), saturation)
    ContactState(f_n) ─► PI integral, NN_f learning, S ─────┘
    PerturbationSource ─► external wrench at the roller contact point

(q, v from the plant state; f_n from the F/T sensor on the weld reaction, along the
desired normal) and logs what the metrics need (docs/design.md §6). With
controller.type "pid" or "pid-tuned" the two NN compensators are left out (the PID/PI
baseline with the same gains). Each stage is one helper below; each returns the ports the
next one needs.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Rgba
from pydrake.math import RigidTransform
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.perception import PointCloud
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    AffineSystem,
    Demultiplexer,
    LogVectorOutput,
    TrajectorySource,
    VectorLogSink,
)

from afp_drake.cell.compaction import CompactionProbe
from afp_drake.cell.contact_patch import ContactPatch
from afp_drake.cell.disturbances import JointFriction, TowTension
from afp_drake.cell.ft_sensor import add_ft_sensor
from afp_drake.cell.plant import CellHandles, add_afp_cell
from afp_drake.controllers import (
    ContactState,
    PerturbationSource,
)
from afp_drake.errors import AfpInputError
from afp_drake.planning.reference import CoursePath
from afp_drake.planning.task_frame import (
    TASK_FRAME_SIZE,
    TASK_FRAME_SLICES,
    ContactKinematics,
    desired_task_frame_source,
)
from afp_drake.planning.trajectory import JointTrajectory
from afp_drake.sim.config import SimulationConfig
from afp_drake.sim.controller_wiring import References, add_controller
from afp_drake.sim.log_signals import DIAGNOSTIC_LOGS, DIAGNOSTICS_EVERY, METRIC_LOGS
from afp_drake.sim.scenario import PreparedRun, plan_scenario, prepare_run


@dataclass
class AfpHandles:
    """What a caller needs after `build_afp_diagram`: the cell, the plan, the systems by
    name (to change gains in a Context) and the loggers by signal name."""

    config: SimulationConfig
    cell: CellHandles
    trajectory: JointTrajectory
    paths: list[CoursePath]
    q0: np.ndarray  # initial robot configuration
    X_WC0: RigidTransform  # initial tool pose
    initial_error_m: float
    #: course name → the paper's label (the bundled blade's T1–T6), e.g. {"T36": "T1"}
    aliases: dict = field(default_factory=dict)
    #: courses left out by scenario.skip_unreachable (placement.CourseProblem)
    skipped: list = field(default_factory=list)
    #: the planned motion's least clearance per course and phase (MotionClearance)
    motion_clearance: list = field(default_factory=list)
    #: the searched placement (placement.PlacementChoice) when cell.part.placement.auto
    placement: object = None
    systems: dict = field(default_factory=dict)
    loggers: dict = field(default_factory=dict)
    visualizer: MeshcatVisualizer | None = None
    meshcat: Meshcat | None = None

    @property
    def end_time(self) -> float:
        return self.trajectory.end_time


def build_afp_diagram(
    config: SimulationConfig | PreparedRun, meshcat: Meshcat | None = None
) -> tuple[Diagram, AfpHandles]:
    """Builds the whole AFP diagram for `config` (validated and its placement resolved
    first, unless it is a `PreparedRun`).

    Args:
        config: the run (a preset, a loaded YAML file, or one built in code), or its
            `scenario.prepare_run`.
        meshcat: a Meshcat to draw the cell and the desired courses in (and to record a
            replay), or None for a headless run.
    Returns:
        (diagram, handles): `handles.systems["joint_pid"]` etc. give each block (gains are
        Context parameters), `handles.loggers[name]` each logged signal, `handles.q0` the
        initial configuration that `set_initial_state` puts in a Context.
    """
    run = prepare_run(config)
    config, placement = run.config, run.placement
    builder = DiagramBuilder()
    cell = add_afp_cell(builder, config.cell, run.part_mesh)
    plan = plan_scenario(cell, config)
    # The plant's default state is the run's start: a plain Simulator(diagram) runs as
    # `afp-drake simulate` does (every other state's default is already its start).
    cell.plant.SetDefaultPositions(plan.q0)
    refs = _add_references(builder, cell, plan.trajectory, config)
    systems = _add_sensing(builder, cell, refs, config)
    systems |= add_controller(builder, cell, refs, systems, config.controller, config)
    systems |= _add_perturbation(builder, cell, refs, systems["contact_state"], config)
    systems |= _add_joint_friction(builder, cell, refs, config)
    loggers = _add_loggers(builder, cell, refs, systems, config)
    visualizer = _add_visualization(builder, cell, plan.trajectory, meshcat)
    diagram = builder.Build()
    diagram.set_name("afp_diagram")
    return diagram, AfpHandles(
        config=config,
        cell=cell,
        trajectory=plan.trajectory,
        paths=plan.paths,
        q0=plan.q0,
        X_WC0=plan.X_WC0,
        initial_error_m=plan.initial_error_m,
        aliases=plan.aliases,
        skipped=plan.skipped,
        motion_clearance=plan.motion_clearance,
        placement=placement,
        systems=systems,
        loggers=loggers,
        visualizer=visualizer,
        meshcat=meshcat,
    )


def _add_references(
    builder: DiagramBuilder, cell: CellHandles, traj: JointTrajectory, config: SimulationConfig
) -> References:
    """q_d(t), v_d(t) and the desired task frame; the plant state split into q and v."""
    n = cell.plant.num_positions()
    q_d_source = builder.AddNamedSystem(
        "q_d_source", TrajectorySource(traj.q_d, output_derivative_order=1)
    )
    q_d_split = builder.AddNamedSystem("q_d_split", Demultiplexer([n, n]))
    builder.Connect(q_d_source.get_output_port(), q_d_split.get_input_port())
    frame_source, _, _ = desired_task_frame_source(traj.reference, config.cell.time_step)
    frame_source = builder.AddNamedSystem("task_frame_source", frame_source)
    sizes = [s.stop - s.start for s in TASK_FRAME_SLICES.values()]
    assert sum(sizes) == TASK_FRAME_SIZE
    frame_split = builder.AddNamedSystem("task_frame_split", Demultiplexer(sizes))
    builder.Connect(frame_source.get_output_port(), frame_split.get_input_port())
    state_split = builder.AddNamedSystem("state_split", Demultiplexer([n, n]))
    builder.Connect(cell.plant.get_state_output_port(), state_split.get_input_port())
    return References(
        q_d_source=q_d_source,
        frame_source=frame_source,
        q_d=q_d_split.get_output_port(0),
        v_d=q_d_split.get_output_port(1),
        frame={name: frame_split.get_output_port(i) for i, name in enumerate(TASK_FRAME_SLICES)},
        q=state_split.get_output_port(0),
        v=state_split.get_output_port(1),
        q_d_trajectory=traj.q_d,
    )


def _add_sensing(
    builder: DiagramBuilder, cell: CellHandles, refs: References, config: SimulationConfig
) -> dict:
    """F/T sensor, contact-frame kinematics (J_C), contact patch and contact state."""
    plant, c = cell.plant, config.controller
    ft = add_ft_sensor(builder, cell, config.ft_sensor, tare=config.cell.identified)
    builder.Connect(refs.frame["normal_W"], ft.GetInputPort("normal_W"))
    kin = builder.AddNamedSystem("contact_kinematics", ContactKinematics(plant, cell.contact_frame))
    builder.Connect(plant.get_state_output_port(), kin.GetInputPort("state"))
    builder.Connect(refs.frame["R_WT"], kin.GetInputPort("R_WT"))
    patch = builder.AddNamedSystem(
        "contact_patch", ContactPatch(plant, *_roller_and_part_geometries(cell))
    )
    builder.Connect(plant.get_contact_results_output_port(), patch.GetInputPort("contact_results"))
    builder.Connect(kin.GetOutputPort("p_WC"), patch.GetInputPort("p_WC"))
    builder.Connect(refs.frame["normal_W"], patch.GetInputPort("normal_W"))
    contact = builder.AddNamedSystem(
        "contact_state",
        ContactState(
            f_on=c.contact_f_on,
            f_off=c.contact_f_off,
            time_step=config.cell.time_step,
            dwell=c.contact_dwell,
        ),
    )
    builder.Connect(ft.GetOutputPort("normal_force"), contact.GetInputPort("f_n"))
    # Force control only on a course (and its unload): lifting off at a retract is
    # planned, not a loss.
    builder.Connect(refs.frame["force_armed"], contact.GetInputPort("armed"))
    systems = {
        "ft_sensor": ft,
        "contact_kinematics": kin,
        "contact_patch": patch,
        "contact_state": contact,
    }
    if config.ply.log_compaction:  # measurement only: evaluated when its logger publishes
        probe = builder.AddNamedSystem(
            "compaction",
            CompactionProbe(
                plant,
                *_roller_and_part_geometries(cell),
                band_width=config.ply.band_width(config.scenario.toolpaths.spacing),
                bins=config.ply.profile_bins,
            ),
        )
        builder.Connect(
            plant.get_contact_results_output_port(), probe.GetInputPort("contact_results")
        )
        builder.Connect(refs.frame["normal_W"], probe.GetInputPort("normal_W"))
        builder.Connect(refs.frame["R_WT"], probe.GetInputPort("R_WT"))
        builder.Connect(kin.GetOutputPort("p_WC"), probe.GetInputPort("p_WC"))
        systems["compaction"] = probe
    return systems


def _add_perturbation(
    builder: DiagramBuilder,
    cell: CellHandles,
    refs: References,
    contact: ContactState,
    config: SimulationConfig,
) -> dict:
    """Scenario II's external wrench at the roller contact point, while in contact, on the
    body that `scenario.perturbation.site` names; it fades with f_d in the unload."""
    plant, c = cell.plant, config.controller
    p = config.scenario.perturbation
    site_body, p_BoC_B = perturbation_site(cell, p.site)
    pert = builder.AddNamedSystem(
        "perturbation",
        PerturbationSource(
            p.amplitude,
            t_on=p.t_on,
            form=p.form,
            omega=p.omega,
            body_index=site_body.index(),
            p_BoBq_B=p_BoC_B,
            direction_W=p.direction_W,
        ),
    )
    # The paper's disturbance acts at the contact point: only while in contact ...
    builder.Connect(contact.GetOutputPort("in_contact"), pert.GetInputPort("enabled"))
    # ... and it fades with the compaction force in the unload (f_d(t) / f_d).
    scale = builder.AddNamedSystem(
        "perturbation_scale",
        AffineSystem(D=[[c.unload_force / c.f_d - 1.0]], y0=[1.0], time_period=0.0),
    )
    builder.Connect(refs.frame["unload"], scale.get_input_port())
    builder.Connect(scale.get_output_port(), pert.GetInputPort("scale"))
    systems = {"perturbation": pert, "perturbation_scale": scale}
    forces = pert.GetOutputPort("applied_spatial_force")
    tow = config.scenario.tow_tension
    if tow.enabled():  # only then: the default diagram is the paper's
        tow_body, p_BoC_B = perturbation_site(cell, tow.site)
        tension = builder.AddNamedSystem(
            "tow_tension",
            TowTension(
                tow.tension,
                tow.amplitude,
                tow.frequency,
                body_index=tow_body.index(),
                p_BoBq_B=p_BoC_B,
            ),
        )
        builder.Connect(refs.frame["R_WT"], tension.GetInputPort("R_WT"))
        builder.Connect(contact.GetOutputPort("in_contact"), tension.GetInputPort("enabled"))
        builder.Connect(scale.get_output_port(), tension.GetInputPort("scale"))
        both = builder.AddNamedSystem("applied_forces", ExternallyAppliedSpatialForceMultiplexer(2))
        builder.Connect(forces, both.get_input_port(0))
        builder.Connect(tension.GetOutputPort("applied_spatial_force"), both.get_input_port(1))
        forces = both.get_output_port()
        systems["tow_tension"] = tension
    builder.Connect(forces, plant.get_applied_spatial_force_input_port())
    return systems


def _add_joint_friction(
    builder: DiagramBuilder, cell: CellHandles, refs: References, config: SimulationConfig
) -> dict:
    """Coulomb + Stribeck joint friction (cell.joint_friction) as joint torques, only when
    it is on."""
    f = config.cell.joint_friction
    if not f.enabled():
        return {}
    plant = cell.plant
    n = plant.num_velocities()
    tau_c, tau_s = np.zeros(n), np.zeros(n)
    for k, joint in enumerate(cell.arm_joints):  # in the plant's velocity order
        tau_c[joint.velocity_start()] = f.coulomb[k]
        tau_s[joint.velocity_start()] = f.static[k] if f.static else f.coulomb[k]
    friction = builder.AddNamedSystem(
        "joint_friction",
        JointFriction(tau_c, tau_s, f.stribeck_velocity, f.smoothing_velocity),
    )
    builder.Connect(refs.v, friction.GetInputPort("v"))
    builder.Connect(
        friction.GetOutputPort("tau_friction"), plant.get_applied_generalized_force_input_port()
    )
    return {"joint_friction": friction}


def perturbation_site(cell: CellHandles, site: str):
    """(body, p_BoC_B): where Scenario II's wrench acts, at the roller contact point C.

    docs/design.md §2.7: "arm" is the arm side of the F/T sensor, the body the sensor is
    mounted on (the parent of the sensor → head weld), so that the sensor reads the
    contact force and a controller holding it at f_d holds the part at f_d; "head" is the
    head body beyond the sensor (the sensor reads contact + disturbance). Everything from
    that body to the roller is welded, so C is a fixed point of it."""
    plant = cell.plant
    if site == "arm":
        body = cell.ft_weld.parent_body()
    elif site == "head":  # also the tow's pull (scenario.tow_tension.site)
        body = plant.GetBodyByName("afp_head", cell.head)
    else:  # validate_config names the field first
        raise AfpInputError(f"scenario.perturbation.site = {site!r}; use 'arm' or 'head'")
    X_BC = plant.CalcRelativeTransform(
        plant.CreateDefaultContext(), body.body_frame(), cell.contact_frame
    )
    return body, X_BC.translation()


def _roller_and_part_geometries(cell: CellHandles):
    """The collision geometries of the roller and of the part (for ContactPatch)."""
    plant = cell.plant
    roller = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("roller", cell.head))
    part = []
    if cell.part is not None:
        for i in plant.GetBodyIndices(cell.part):
            part += plant.GetCollisionGeometriesForBody(plant.get_body(i))
    return roller, part


def _add_loggers(
    builder: DiagramBuilder,
    cell: CellHandles,
    refs: References,
    systems: dict,
    config: SimulationConfig,
) -> dict[str, VectorLogSink]:
    """One VectorLogSink per logged signal, by signal name: the plant state and
    `METRIC_LOGS` at `config.log_period`, `DIAGNOSTIC_LOGS` at `DIAGNOSTICS_EVERY` log
    periods; the rest of the log is rebuilt after the run (afp_drake/sim/log_signals.py)."""
    systems["task_frame_source"] = refs.frame_source
    loggers = {}
    for table, period in (
        ((("plant", (("state", None),)),) + METRIC_LOGS, config.log_period),
        (DIAGNOSTIC_LOGS, DIAGNOSTICS_EVERY * config.log_period),
    ):
        for system, names in table:
            if system != "plant" and system not in systems:
                continue
            for log_name, port_name in names:
                port = (
                    cell.plant.get_state_output_port()
                    if port_name is None
                    else systems[system].GetOutputPort(port_name)
                )
                loggers[log_name] = LogVectorOutput(port, builder, publish_period=period)
                loggers[log_name].set_name(f"log_{log_name}")
    return loggers


#: The replay's first view (world, m): close enough that the arm and the part fill the
#: frame, from the front-left above the blade (the course side).
CAMERA_POSITION_W, CAMERA_TARGET_W = (0.45, 0.38, 0.34), (0.20, 0.0, 0.28)
#: The desired courses: dots every 1 mm, 4 mm wide (WebGL draws lines one pixel wide).
COURSE_POINT_SPACING_M, COURSE_POINT_SIZE_M = 1e-3, 4e-3


def _add_visualization(
    builder: DiagramBuilder, cell: CellHandles, traj: JointTrajectory, meshcat: Meshcat | None
) -> MeshcatVisualizer | None:
    """Meshcat: the cell, contact forces (100 N/m) and the desired courses in red."""
    if meshcat is None:
        return None
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, cell.scene_graph, meshcat, MeshcatVisualizerParams()
    )
    ContactVisualizer.AddToBuilder(
        builder, cell.plant, meshcat, ContactVisualizerParams(newtons_per_meter=100.0)
    )
    meshcat.SetCameraPose(np.asarray(CAMERA_POSITION_W), np.asarray(CAMERA_TARGET_W))
    meshcat.SetProperty("/Axes", "visible", False)  # the world triad only hides the cell
    red = Rgba(0.85, 0.1, 0.1, 1.0)
    for k, segment in enumerate(traj.reference.course_segments()):
        points = segment.path.points_W  # (N, 3) along the course, 1 mm apart below
        arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
        s = np.arange(0.0, arc[-1], COURSE_POINT_SPACING_M)
        dots = np.stack([np.interp(s, arc, points[:, i]) for i in range(3)])
        cloud = PointCloud(dots.shape[1])
        cloud.mutable_xyzs()[:] = dots
        name = f"/desired_courses/{k:02d}_{segment.path.name}"
        meshcat.SetObject(name, cloud, COURSE_POINT_SIZE_M, red)
    return visualizer


def set_initial_state(diagram: Diagram, context, handles: AfpHandles) -> None:
    """The robot at rest at its initial configuration."""
    plant = handles.cell.plant
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(pc, handles.q0)
    plant.SetVelocities(pc, np.zeros(plant.num_velocities()))
