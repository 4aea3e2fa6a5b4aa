"""A cell demo: the arm presses the roller on a part with a known force.

The arm holds a configuration q* (from inverse kinematics: roller contact frame C on the
surface point, tool axis along the inward normal) under a feed-forward torque

    τ = −τ_g(q*) + J_v,C(q*)ᵀ (F_press · z_C) + K_p (q* − q) − K_d v

(gravity compensation of arm and head, the press force mapped through the contact-frame
Jacobian, and a soft joint PD that only keeps the arm from drifting). Everything in the
loop except the F/T sensor is a Drake C++ system, so this also serves to measure the
plant's own step cost (benchmarks/contact_step.py).

Command: `afp-drake press [--part STL [--point X Y Z] [--course T07]] [--force 10]
[--duration 2]`. A part is placed as `afp-drake simulate --part` places it (the same
search, or `--placement`), and pressed at the middle of its middle course, or of
`--course`, or at `--point`, given in the part's frame (the STL's coordinates, metres):
the surface point nearest it, with the tool along that face's normal.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource

from afp_drake.cell.config import CellConfig, PartConfig, planning_pose
from afp_drake.cell.ft_sensor import ForceTorqueSensor, connect_ft_sensor
from afp_drake.cell.plant import CellHandles, add_afp_cell
from afp_drake.cell.workpiece import PartPlacement
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import PartMesh
from afp_drake.planning.ik import solve_tool_pose
from afp_drake.planning.kinematics import Q_SEED_TOOL_DOWN, R_WC_from_normal_tangent
from afp_drake.sim.presets import preset
from afp_drake.sim.scenario import course_names, part_courses, resolve_placement


@dataclass
class PressDemo:
    diagram: Diagram
    cell: CellHandles
    sensor: ForceTorqueSensor | None
    q_star: np.ndarray
    press_force: float


def build_press_demo(
    part: PartConfig,
    p_WQ: np.ndarray,
    n_W: np.ndarray,
    t_W: np.ndarray,
    press_force: float = 10.0,
    cell_config: CellConfig | None = None,
    with_sensor: bool = True,
    kp: float = 30.0,
    kd: float = 5.0,
    part_mesh: PartMesh | None = None,
) -> PressDemo:
    """The cell with the arm pressing the roller on surface point Q (normal n, feed t);
    `part_mesh`: the part as planned (`PressPoint.part_mesh`), else `part.stl` as it is."""
    config = cell_config or CellConfig()
    config.part = part
    builder = DiagramBuilder()
    cell = add_afp_cell(builder, config, part_mesh)
    plant = cell.plant
    for feed in (t_W, -np.asarray(t_W)):  # either roller yaw
        X_WC = RigidTransform(R_WC_from_normal_tangent(n_W, feed), np.asarray(p_WQ, dtype=float))
        q_star, ok = solve_tool_pose(plant, cell.contact_frame, X_WC, Q_SEED_TOOL_DOWN)
        if ok:
            break
    if not ok:
        raise AfpInputError(
            f"press point {np.round(p_WQ, 4).tolist()} with normal {np.round(n_W, 3).tolist()} "
            "is not reachable with the tool along the normal"
        )
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q_star)
    J = plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        cell.contact_frame,
        np.zeros(3),
        plant.world_frame(),
        plant.world_frame(),
    )
    z_C = plant.CalcRelativeTransform(context, plant.world_frame(), cell.contact_frame).rotation()
    tau_ff = -plant.CalcGravityGeneralizedForces(context) + J.T @ (press_force * z_C.matrix()[:, 2])

    n = plant.num_positions()
    feedforward = builder.AddSystem(ConstantVectorSource(tau_ff))
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate([q_star, np.zeros(n)])))
    pd = builder.AddSystem(PidController(np.full(n, kp), np.zeros(n), np.full(n, kd)))
    adder = builder.AddSystem(Adder(2, n))
    builder.Connect(plant.get_state_output_port(), pd.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), pd.get_input_port_desired_state())
    builder.Connect(pd.get_output_port_control(), adder.get_input_port(0))
    builder.Connect(feedforward.get_output_port(), adder.get_input_port(1))
    builder.Connect(adder.get_output_port(), plant.get_actuation_input_port())
    sensor = None
    if with_sensor:
        sensor = builder.AddSystem(
            ForceTorqueSensor(plant, cell.ft_weld, cell.tool_mass, cell.p_SToolcm)
        )
        connect_ft_sensor(builder, plant, sensor)
    diagram = builder.Build()
    return PressDemo(diagram, cell, sensor, q_star, press_force)


def contact_force_W(cell: CellHandles, plant_context) -> np.ndarray:
    """Sum of all contact forces on the tool from ContactResults (N, world)."""
    results = cell.plant.get_contact_results_output_port().Eval(plant_context)
    total = np.zeros(3)
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        total += info.F_Ac_W().translational()
    for i in range(results.num_point_pair_contacts()):
        total += results.point_pair_contact_info(i).contact_force()
    return total


class PressPoint(NamedTuple):
    """Where a part is pressed: the part placed, the point, its normal and feed direction
    (world), a line saying where, and the part's mesh as planned (oriented to the tool)."""

    part: PartConfig
    p_WQ: np.ndarray
    n_W: np.ndarray
    t_W: np.ndarray
    where: str
    part_mesh: PartMesh


def part_press_point(
    part: PartConfig,
    point_P=None,
    course: str = "",
    placement: PartPlacement | None = None,
) -> PressPoint:
    """The part placed as a part's simulation places it (searched, unless `placement` is
    given), and the press point: the middle of `course` (default: the part's middle course)
    or the surface point nearest `point_P` (part frame, m)."""

    config = preset("part")
    config.cell.part = dataclasses.replace(
        part,
        placement=config.cell.part.placement,
        collision_faces=config.cell.part.collision_faces,  # the contact mesh simulate uses
    )
    if course:
        config.scenario.courses = [course]
    if placement is not None:  # as given (else searched, as simulate searches)
        config.cell.part.placement = placement
    config, choice = resolve_placement(config)
    X_WP = planning_pose(config.cell)
    R_WP = X_WP.rotation().matrix()
    mesh, courses = part_courses(config)

    try:
        name = course_names(config, courses)[0][0]
    except AfpInputError as e:
        raise AfpInputError(str(e).replace("scenario.courses", "--course", 1)) from None
    chosen = {c.name: c for c in courses}[name]
    if point_P is None:
        k = int(np.argmin(np.abs(chosen.arc_length - chosen.arc_length[-1] / 2)))
        p_P, n_P, t_P = chosen.positions[k], chosen.normals[k], chosen.tangents[k]
        where = f"course {name}, its middle (s = {chosen.arc_length[k]:.3f} m)"
    else:
        closest, distance, face = mesh.mesh.nearest.on_surface(np.atleast_2d(point_P))
        p_P, n_P = closest[0], mesh.mesh.face_normals[face[0]]
        if distance[0] > PRESS_POINT_RANGE_M:
            raise AfpInputError(
                f"--point {list(point_P)}: {distance[0]:.3g} m from the part's surface "
                f"(nearest {np.round(p_P, 4).tolist()}); give a point on or near the part, in "
                f"its frame in metres (the part's extents: "
                f"{np.round(mesh.mesh.bounds, 4).tolist()} m)"
            )
        max_tilt = config.scenario.toolpaths.max_tilt_deg
        if n_P[2] < np.cos(np.radians(max_tilt)):
            raise AfpInputError(
                f"--point {list(point_P)}: the nearest surface point "
                f"{np.round(p_P, 4).tolist()} (part frame) has the normal "
                f"{np.round(n_P, 3).tolist()}, more than {max_tilt:g}° from the tool "
                "(which comes down along −z of the part); give a point near the layup skin"
            )
        t_P = chosen.tangents[len(chosen.tangents) // 2]
        where = f"the surface point {np.round(p_P, 4).tolist()} m (part frame) nearest --point"
    how = choice.describe() if choice is not None else "placement from --placement"
    line = f"pressing at {where}; {how}"
    return PressPoint(config.cell.part, X_WP @ p_P, R_WP @ n_P, R_WP @ t_P, line, mesh)


def run_press(demo: PressDemo, duration: float) -> dict:
    simulator = Simulator(demo.diagram)
    root = simulator.get_mutable_context()
    plant_context = demo.cell.plant.GetMyContextFromRoot(root)
    demo.cell.plant.SetPositions(plant_context, demo.q_star)
    simulator.Initialize()
    t0 = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    F = contact_force_W(demo.cell, plant_context)
    out = {
        "contact_force_W_N": F.tolist(),
        "contact_force_N": float(np.linalg.norm(F)),
        "wall_time_s": wall,
        "realtime_factor": duration / wall,
    }
    if demo.sensor is not None:
        sc = demo.sensor.GetMyContextFromRoot(root)
        out["sensor_normal_force_N"] = float(demo.sensor.GetOutputPort("normal_force").Eval(sc)[0])
        out["sensor_force_magnitude_N"] = float(
            demo.sensor.GetOutputPort("force_magnitude").Eval(sc)[0]
        )
    return out


#: How far (m) `--point` may be from the part's surface.
PRESS_POINT_RANGE_M = 0.02
#: Deviation of the measured from the commanded press force that `press` warns about.
PRESS_FORCE_TOLERANCE = 0.05
