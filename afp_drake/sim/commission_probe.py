"""Part registration by touch, run on the commissioning rig (`sim.commission`).

For each probe of `plan` (touches on the courses' skin and on the side faces the skin sees
least), the arm moves above the probe's start in free air, descends to it, and makes a
guarded move along the probe's direction at `commission.probe_speed` that stops when the
F/T force exceeds `probe_force` (the reading with the identified offsets and tool load
taken off). The arm holds PROBE_SETTLE_S, then the force and the encoders' pose are
averaged over PROBE_AVERAGE_S: the touch is that pose, pressing with that force, the
roller's edge δ(F, κ, tilt) deep in the part (`cell.roller_model`). The touches are fitted
by `registration.fit_part_pose` on the part's mesh as the plant collides with it. The
compression is modelled on a rigid part: a compliant one (`cell.part.hydroelastic_modulus`)
is refused.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from afp_drake.cell.config import IdentifiedCell
from afp_drake.cell.roller_model import RollerCompression
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import decimated
from afp_drake.planning.ik import solve_tool_pose
from afp_drake.planning.registration import (
    MIN_SINGULAR_VALUE,
    SCALE,
    RollerProbe,
    TouchModel,
    course_point_error,
    face_probes,
    fit_part_pose,
    pose_jacobian,
    rotation_error_deg,
    side_directions,
    skin_probes,
    unseen_dof_message,
)
from afp_drake.sim.scenario import part_courses

#: m above the part's highest point that transfers between probes keep.
SAFE_HEIGHT = 0.06
#: rad/s and m/s: the transfers' speeds.
TRANSFER_JOINT_SPEED, TRANSFER_SPEED = 0.8, 0.15
#: s: a touch settles this long at rest after the guarded move stops, then its force and
#: pose are averaged over PROBE_AVERAGE_S.
PROBE_SETTLE_S, PROBE_AVERAGE_S = 0.2, 0.2


def roller_probe(cell) -> RollerProbe:
    """The roller as the cell's contact model has it: its hydroelastic mesh's outer
    polygon, in C's x–z (C at its lowest point)."""
    plant, inspector = cell.plant, cell.scene_graph.model_inspector()
    roller = plant.GetBodyByName("roller", cell.head)
    (geometry,) = plant.GetCollisionGeometriesForBody(roller)
    mesh = inspector.maybe_get_hydroelastic_mesh(geometry)
    V_G = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
    context = plant.CreateDefaultContext()
    X_CB = plant.CalcRelativeTransform(context, cell.contact_frame, roller.body_frame())
    V_C = (X_CB @ inspector.GetPoseInFrame(geometry) @ V_G.T).T
    radius = cell.config.roller.radius
    axle = np.array([0.0, -radius])
    xz = V_C[:, [0, 2]]
    r = np.linalg.norm(xz - axle, axis=1)
    outer = np.unique(np.round(xz[r > r.max() - 1e-6], 12), axis=0)
    angle = np.arctan2(outer[:, 0] - axle[0], outer[:, 1] - axle[1])
    return RollerProbe(outer[np.argsort(angle)], float(np.ptp(V_C[:, 1])))


def plan(run, roller: RollerProbe, c, planner, z_safe: float):
    """The probes on the nominal part the arm can make (a face probe the arm cannot make
    facing one way is tried facing the other), the touch model and the probes left out;
    an error naming the DoF a plan cannot see."""
    config = run.config
    X_WP0 = config.cell.part.placement.X_WP()
    _, courses = part_courses(config)
    # The part as the cell has it: the STL, decimated as the plant's contact mesh is
    # (cell.part.collision_faces; the full STL is within 0.07 mm of it on the blade's skin).
    model = TouchModel(decimated(run.part_mesh, config.cell.part.collision_faces).mesh, roller)
    part = model.part
    skipped = []
    probes, out = _reachable(skin_probes(courses, roller, c.probes_skin), planner, X_WP0, c, z_safe)
    skipped += out
    down_P = X_WP0.rotation().inverse() @ np.array([0.0, 0.0, -1.0])
    candidates = side_directions(part, down_P) if c.probes_face else []
    while candidates and _smallest_sv(model, probes, X_WP0) < MIN_SINGULAR_VALUE:
        # greedy: the side faces whose touches raise the smallest singular value most
        best = None
        for d in candidates:
            faces = face_probes(part, d, down_P, roller, c.probes_face)
            kept, out = _reachable(faces, planner, X_WP0, c, z_safe, roller)
            if kept:
                sv = _smallest_sv(model, probes + kept, X_WP0)
                if best is None or sv > best[0]:
                    best = (sv, d, kept, out)
            else:
                skipped += out
        if best is None or best[0] <= _smallest_sv(model, probes, X_WP0) + 1e-6:
            break
        probes += best[2]
        skipped += best[3]
        candidates = [d for d in candidates if abs(d @ best[1]) < 0.95]
    names = [p.name for p in probes]
    message = unseen_dof_message(_nominal_jacobian(model, probes, X_WP0), names)
    if message:
        if skipped:
            message += f" (out of the arm's reach: {', '.join(skipped)})"
        raise AfpInputError(f"part registration ({config.cell.part.stl}): {message}")
    return probes, model, courses, skipped


def _smallest_sv(model, probes, X_WP0) -> float:
    J = _nominal_jacobian(model, probes, X_WP0) / SCALE
    s = np.linalg.svd(J, compute_uv=False)
    return float(s[-1]) if len(s) == 6 else 0.0


def _flipped(probe, roller: RollerProbe):
    """A face probe with the tool turned 180° about its axis: the roller's back edge
    touches."""
    R = probe.R_PC.matrix() @ np.diag([-1.0, -1.0, 1.0])
    back = roller.polygon_xz[np.argmin(roller.polygon_xz[:, 0])]
    return dataclasses.replace(
        probe,
        name=probe.name + " (turned)",
        R_PC=RotationMatrix(R),
        p_C_contact=np.array([back[0], 0.0, back[1]]),
    )


def _reachable(probes, planner, X_WP0, c, z_safe, roller=None):
    """The probes the arm can make, each with its joint poses above its start, at its
    start and at its end (probe.q), and the names of those it cannot."""
    kept, skipped = [], []
    for probe in probes:
        for candidate in [probe] + ([_flipped(probe, roller)] if roller is not None else []):
            q = _joint_poses(candidate, planner, X_WP0, c, z_safe)
            if q is not None:
                kept.append(dataclasses.replace(candidate, q=q))
                break
        else:
            skipped.append(probe.name)
    return kept, skipped


def _joint_poses(probe, planner, X_WP0, c, z_safe):
    X_touch = X_WP0 @ probe.X_PC_at_touch()
    u_W = X_WP0.rotation() @ probe.u_P
    seed, out = planner.q_air, []
    for X in (
        _raised(_shifted(X_touch, -c.probe_standoff * u_W), z_safe),
        _shifted(X_touch, -c.probe_standoff * u_W),
        _shifted(X_touch, c.probe_standoff * u_W),
    ):
        seed, ok = solve_tool_pose(planner.cell.plant, planner.cell.contact_frame, X, seed)
        if not ok:
            return None
        out.append(seed)
    return out


def _shifted(X: RigidTransform, d: np.ndarray) -> RigidTransform:
    return RigidTransform(X.rotation(), X.translation() + d)


def _nominal_jacobian(model, probes, X_WP0):
    touches = [X_WP0 @ p.X_PC_at_touch() for p in probes]
    lines = [model.contact_line(p.p_C_contact) for p in probes]
    return pose_jacobian(model, touches, X_WP0, np.zeros(6), lines)


class _Reading:
    """The F/T reading as commissioning corrects it: the identified offsets and the
    identified tool load beyond the nominal taken off."""

    def __init__(self, rig, identified: IdentifiedCell, nominal_mass: float):
        self.rig = rig
        self.identified = identified
        # the weight beyond the nominal tool's (which the sensor's tool model takes off);
        # its moment is not needed: a touch is judged by |F|
        self.dm = identified.tool_mass - nominal_mass if identified.has_tool() else 0.0

    def force(self, t: np.ndarray, q: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        return np.array([self.one(t[i], q[i], wrench[i]) for i in range(len(t))])

    def one(self, t: float, q: np.ndarray, wrench: np.ndarray) -> float:
        """|F| of one reading, corrected."""
        w = wrench[:3] - self.identified.tare_at(t)[:3]
        if self.dm:
            w = w - self.dm * self.rig.sensor_gravity_S(q)
        return float(np.linalg.norm(w))


def _fk(rig, q):
    plant = rig.cell.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return rig.cell.contact_frame.CalcPoseInWorld(context)


def _ik(planner, X_WC: RigidTransform, seed, what: str):
    q, ok = solve_tool_pose(planner.cell.plant, planner.cell.contact_frame, X_WC, seed)
    if not ok:
        raise AfpInputError(
            f"part registration: {what} at {np.round(X_WC.translation(), 3).tolist()} m is "
            "out of the arm's reach; commission.probes_skin / probes_face choose fewer, or "
            "place the part elsewhere"
        )
    return q


def _raised(X: RigidTransform, z: float) -> RigidTransform:
    p = X.translation().copy()
    p[2] = max(p[2], z)
    return RigidTransform(X.rotation(), p)


def _move(rig, q_to):
    q_from = rig.q_commanded()
    dq = float(np.abs(q_to - q_from).max())
    dp = float(np.linalg.norm(_fk(rig, q_to).translation() - _fk(rig, q_from).translation()))
    rig.move_to(q_to, max(0.4, dq / TRANSFER_JOINT_SPEED, dp / TRANSFER_SPEED))


def check_rigid_part(config) -> None:
    """Registration by touch models the roller's compression on a rigid part only."""
    if config.cell.part.hydroelastic_modulus > 0:
        raise AfpInputError(
            "part registration by touch models the roller's compression on a rigid part; "
            f"cell.part.hydroelastic_modulus = {config.cell.part.hydroelastic_modulus:g} Pa "
            "would sink the touches deeper (set commission.part_registration: false)"
        )


def register(rig, planner, run, identified, nominal_tool, c, progress=False):
    """Probes the part and fits its pose; returns (fit, report)."""
    config = run.config
    X_WP0 = config.cell.part.placement.X_WP()
    check_rigid_part(config)
    roller = roller_probe(rig.cell)
    part_W = (X_WP0 @ np.asarray(run.part_mesh.mesh.vertices).T).T
    z_safe = float(part_W[:, 2].max()) + SAFE_HEIGHT
    probes, model, courses, skipped = plan(run, roller, c, planner, z_safe)
    reading = _Reading(rig, identified, nominal_tool[0])
    compression = RollerCompression(config.cell.roller)
    t_start = rig.time
    touches, contacts, names, forces, curvatures = [], [], [], [], []
    last_start = None
    for probe in probes:
        q_above, q_begin, q_end = probe.q
        if last_start is not None:  # back off along the last probe's direction, then up
            _move(rig, last_start)
            _move(rig, _ik(planner, _raised(_fk(rig, last_start), z_safe), last_start, "a lift"))
        _move(rig, q_above)
        _move(rig, q_begin)
        touched = rig.guarded_move(
            q_end, 2 * c.probe_standoff / c.probe_speed, c.probe_force, reading.one
        )
        if not touched:
            raise AfpInputError(
                f"part registration: probe {probe.name} missed the part (no contact within "
                f"{c.probe_standoff * 1e3:.0f} mm of where it was expected): the part is "
                "further off its placement than commission.probe_standoff, or not there"
            )
        rig.hold(PROBE_SETTLE_S)
        t0 = rig.time
        rig.hold(PROBE_AVERAGE_S)
        s = rig.samples().between(t0, rig.time)
        held = float(reading.force(s.t, s.q, s.wrench_S).mean())
        if held < 0.5 * c.probe_force:
            raise AfpInputError(
                f"part registration: probe {probe.name} stopped at {c.probe_force:g} N but "
                f"held {held:.3g} N at rest: the reading moved without a contact (an F/T "
                "offset or tool load not identified: commission.tool_load)"
            )
        forces.append(held)
        touches.append(_fk(rig, s.q.mean(axis=0)))
        curvatures.append(probe.curvature)
        contacts.append(probe.p_C_contact)
        names.append(probe.name)
        last_start = q_begin
    _move(rig, last_start)
    _move(rig, _ik(planner, _raised(_fk(rig, last_start), z_safe), last_start, "a lift"))
    fit = fit_part_pose(
        model,
        touches,
        contacts,
        lambda i, tilt: compression.depth(forces[i], curvatures[i], tilt),
        X_WP0,
        names,
    )
    if progress:
        print(
            f"commission: part registered from {len(touches)} touches ({rig.time:.1f} s simulated)",
            flush=True,
        )
    rpy = np.degrees(RollPitchYaw(fit.X_WP.rotation()).vector())
    report = {
        "touches": names,
        "forces_n": forces,
        "out_of_reach": skipped,
        "residual_rms_m": fit.residual_rms,
        "residuals_m": fit.residuals.tolist(),
        "sigma": dict(
            zip(("x_m", "y_m", "z_m", "roll_deg", "pitch_deg", "yaw_deg"), _sigma(fit), strict=True)
        ),
        "iterations": fit.iterations,
        "sim_time_s": rig.time - t_start,
        "p_WP": fit.X_WP.translation().tolist(),
        "rpy_WP_deg": rpy.tolist(),
    }
    return fit, report, courses


def _sigma(fit) -> list[float]:
    s = fit.sigma
    return [float(s[0]), float(s[1]), float(s[2])] + [float(np.degrees(v)) for v in s[3:]]


def registration_errors(config, fit, courses) -> dict:
    """The registered pose against the part's true pose (the simulation's truth; for the
    report only)."""
    X_true = config.cell.part.pose_error.applied_to(config.cell.part.placement.X_WP())
    return {
        "part_course_point_m": course_point_error(courses, fit.X_WP, X_true),
        "part_rotation_deg": rotation_error_deg(fit.X_WP, X_true),
        "part_translation_m": float(np.linalg.norm(fit.X_WP.translation() - X_true.translation())),
    }
