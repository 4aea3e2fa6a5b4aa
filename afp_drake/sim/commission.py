"""Commissioning: the cell identifies itself with its own sensors before a layup.

    result = commission(config)            # a SimulationConfig (or its PreparedRun)
    config = result.applied(config)        # the run's models use what was found

1. **Tool load and F/T offsets.** The arm goes to a pose in free air above the run's
   start and holds `load_poses` wrist orientations (the first visited again last, for
   the drift), the F/T sensor on with its noise, bias and filter; the mean reading of each
   hold and gravity in S (from the encoders' q) give the linear least squares of
   `cell.identification.fit_tool_load`: the tool's mass and centre of mass, the force
   offset and its drift, the torque offset; the regressor's condition number is reported.
2. **The part's pose, by touch** (`sim.commission_probe`, `planning.registration`): guarded
   moves of the roller onto the courses' skin and the part's side faces, fitted on its mesh.
3. **Joint friction.** All six joints run together at `friction_speeds`, each speed out
   and back; per constant-speed window, the drives' mean torque minus the rigid-body
   model's inverse dynamics (with the load of step 1) is the friction torque, fitted per
   joint by `fit_joint_friction` (Coulomb, viscous, breakaway and Stribeck velocity).

Every input is what a real cell's sensors give (`commission_cell.Samples`); the cell's
true values (the plant's payload, the sensor's bias, the joints' friction) are read only
afterwards, by `truth_errors`, to report how far the identification is from them.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from dataclasses import dataclass, field

import numpy as np
import trimesh
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import IdentifiedCell, PartPoseError
from afp_drake.cell.disturbances import JointFrictionConfig, PayloadConfig
from afp_drake.cell.identification import fit_joint_friction, fit_tool_load
from afp_drake.cell.plant import (
    add_afp_cell,
    identified_extra_load,
    nominal_model_plant,
    tool_mass_properties,
)
from afp_drake.errors import AfpInputError
from afp_drake.planning.ik import solve_tool_pose
from afp_drake.planning.kinematics import joint_bounds
from afp_drake.sim.commission_cell import CommissionCell
from afp_drake.sim.commission_probe import check_rigid_part, register, registration_errors
from afp_drake.sim.config import validate_config
from afp_drake.sim.scenario import PreparedRun, plan_scenario, prepare_run

#: The friction moves' acceleration and deceleration time (s) and the settling time
#: after reaching speed that the friction window leaves out (s).
RAMP_S, SETTLE_S = 0.2, 0.15


@dataclass
class CommissionResult:
    identified: IdentifiedCell
    report: dict  # what was found, how well conditioned, and (truth_errors) how far off
    sim_time_s: float
    wall_time_s: float
    steps: list[str] = field(default_factory=list)
    #: The run that follows drives the identified friction as feed-forward
    #: (`commission.friction_feedforward`, with the friction identified).
    friction_feedforward: bool = False

    def applied(self, config):
        """`config` with the identified cell for the controller's models, and the
        identified friction as feed-forward when `friction_feedforward`."""
        cell = dataclasses.replace(config.cell, identified=self.identified)
        controller = config.controller
        if self.friction_feedforward:
            controller = dataclasses.replace(controller, friction_feedforward=True)
        return dataclasses.replace(config, cell=cell, controller=controller)


def nominal_cell(cell_config):
    """The cell as the controller's models know it: none of the disturbances the plant
    carries (for planning the commissioning moves, never for the plant)."""
    part = dataclasses.replace(cell_config.part, pose_error=PartPoseError())
    return dataclasses.replace(
        cell_config,
        part=part,
        payload=PayloadConfig(),
        joint_friction=JointFrictionConfig(),
        identified=IdentifiedCell(),
    )


class _Planner:
    """The commissioning poses, planned on the nominal cell with the run's start."""

    def __init__(self, run: PreparedRun):
        config = run.config
        builder = DiagramBuilder()
        self.cell = add_afp_cell(builder, nominal_cell(config.cell), run.part_mesh)
        plan = plan_scenario(self.cell, config)
        self.q_start = plan.q0
        X = plan.X_WC0
        X_air = RigidTransform(
            X.rotation(), X.translation() + np.array([0.0, 0.0, config.commission.air_height])
        )
        q_air, ok = solve_tool_pose(self.cell.plant, self.cell.contact_frame, X_air, plan.q0)
        if not ok:
            raise AfpInputError(
                f"commission.air_height = {config.commission.air_height:g} m: the tool pose "
                f"above the run's start, {np.round(X_air.translation(), 3).tolist()} m, is out "
                "of reach; lower commission.air_height"
            )
        self.q_air = q_air
        self.lower, self.upper = joint_bounds(self.cell.plant, 0.1)
        self.context = self.cell.plant.CreateDefaultContext()
        mesh = run.part_mesh
        self._part = trimesh.Trimesh(
            (config.cell.part.placement.X_WP() @ np.asarray(mesh.mesh.vertices).T).T,
            np.asarray(mesh.mesh.faces),
            process=False,
        )
        self.roller_radius = config.cell.roller.radius

    def clearance(self, q: np.ndarray) -> float:
        """The roller's distance from the (nominal) part at q, m."""
        plant = self.cell.plant
        plant.SetPositions(self.context, q)
        X_WC = self.cell.contact_frame.CalcPoseInWorld(self.context)
        centre = X_WC.translation() - self.roller_radius * X_WC.rotation().matrix()[:, 2]
        _, d, _ = trimesh.proximity.closest_point(self._part, centre[None, :])
        return float(d[0]) - self.roller_radius

    def load_poses(self, c) -> list[np.ndarray]:
        """The wrist orientations of the load fit: each wrist joint turned both ways, then
        all three together, the first pose last again; each clipped to the joint limits
        and pulled back towards the air pose until the roller keeps `clearance`."""
        a = np.asarray(c.load_wrist, dtype=float)
        pattern = [
            (0, 0, 0),
            (1, 0, 0),
            (-1, 0, 0),
            (0, 1, 0),
            (0, -1, 0),
            (0, 0, 1),
            (0, 0, -1),
            (0.7, 0.7, 0.7),
            (-0.7, -0.7, -0.7),
            (0.7, -0.7, 0.7),
            (-0.7, 0.7, -0.7),
            (0.5, 1, -0.5),
            (-0.5, -1, 0.5),
            (1, -0.5, -1),
            (-1, 0.5, 1),
            (0.3, 0.3, -1),
            (-0.3, -0.3, 1),
            (1, 1, 0),
            (-1, -1, 0),
        ]
        poses = []
        for p in pattern[: c.load_poses - 1]:
            q = self.q_air.copy()
            for scale in (1.0, 0.5, 0.25):
                q = self.q_air.copy()
                q[3:6] += scale * a * np.asarray(p)
                q = np.clip(q, self.lower, self.upper)
                if self.clearance(q) >= c.clearance:
                    break
            else:
                raise AfpInputError(
                    f"commission: a load pose keeps less than commission.clearance = "
                    f"{c.clearance:g} m from the part; raise commission.air_height"
                )
            poses.append(q)
        return poses + [poses[0]]

    def friction_direction(self, travel: float, c) -> np.ndarray:
        """The signs of the joints' first move (out, then back) that keep the roller
        furthest from the part; an error if none keeps `clearance`."""
        best, best_d = None, -np.inf
        for signs in itertools.product((1.0, -1.0), repeat=6):
            s = np.asarray(signs)
            q = self.q_air + travel * s
            if (q < self.lower).any() or (q > self.upper).any():
                continue
            d = min(self.clearance(self.q_air + f * travel * s) for f in (0.5, 1.0))
            if d > best_d:
                best, best_d = s, d
        if best is None:
            raise AfpInputError(
                f"commission: every direction of the friction moves ({travel:g} rad per joint "
                "from the air pose) leaves a joint's limits; lower commission.friction_travel"
            )
        if best_d < c.clearance:
            raise AfpInputError(
                f"commission: the friction moves ({travel:g} rad per joint) come within "
                f"{max(best_d, 0.0) * 1e3:.0f} mm of the part (commission.clearance = "
                f"{c.clearance:g} m); lower commission.friction_travel or raise air_height"
            )
        return best


def _trapezoid(v: float, cruise: float, knots: int = 60):
    """Times, positions and speeds of a move at speed v: ramp up, cruise, ramp down."""
    T = 2 * RAMP_S + cruise
    t = np.linspace(0.0, T, knots)
    pos, vel = np.empty_like(t), np.empty_like(t)
    for k, tk in enumerate(t):
        if tk < RAMP_S:
            pos[k], vel[k] = 0.5 * v / RAMP_S * tk * tk, v * tk / RAMP_S
        elif tk < RAMP_S + cruise:
            pos[k], vel[k] = 0.5 * v * RAMP_S + v * (tk - RAMP_S), v
        else:
            u = tk - RAMP_S - cruise
            pos[k] = 0.5 * v * RAMP_S + v * cruise + v * u - 0.5 * v / RAMP_S * u * u
            vel[k] = v * (1.0 - u / RAMP_S)
    return t, pos, vel


def _identify_load(rig: CommissionCell, poses, c, nominal_mass, nominal_com):
    g_S, wrench, times = [], [], []
    for q in poses:
        rig.move_to(q, c.move_time)
        t0 = rig.time
        rig.hold(c.hold_time)
        s = rig.samples().between(t0 + c.hold_time - c.average_time, t0 + c.hold_time)
        g_S.append(rig.sensor_gravity_S(s.q.mean(axis=0)))
        wrench.append(s.wrench_S.mean(axis=0))
        times.append(float(s.t.mean()))
    return fit_tool_load(
        np.array(g_S), np.array(wrench), np.array(times), nominal_mass, nominal_com
    )


def _cruise(v: float, travel: float) -> float:
    """How long (s) a friction move at v rad/s cruises within `travel` rad (at most 1 s)."""
    return min(1.0, travel / v - RAMP_S)


def _check_friction_moves(c) -> None:
    """Each friction speed must cruise 0.2 s or more within friction_travel."""
    for v in c.friction_speeds:
        cruise = _cruise(v, c.friction_travel)
        if cruise < 0.2:
            raise AfpInputError(
                f"commission.friction_speeds: {v:g} rad/s leaves {max(cruise, 0.0):.2g} s at "
                f"speed within commission.friction_travel = {c.friction_travel:g} rad (0.2 s "
                "needed); lower the speed or raise friction_travel"
            )


def _identify_friction(rig: CommissionCell, planner: _Planner, model, c):
    travel = c.friction_travel
    signs = planner.friction_direction(travel, c)
    rig.move_to(planner.q_air, c.move_time)
    windows = []
    for v in c.friction_speeds:
        cruise = _cruise(v, travel)
        t, pos, vel = _trapezoid(v, cruise)
        for direction in (1.0, -1.0):
            t0 = rig.time
            q = rig.q_commanded() + direction * np.outer(pos, signs)
            rig.follow(t, q, direction * np.outer(vel, signs))
            windows.append((t0 + RAMP_S + SETTLE_S, t0 + RAMP_S + cruise))
            rig.hold(0.1)
    s = rig.samples()
    ctx = model.CreateDefaultContext()
    forces = MultibodyForces(model)
    v_mean, r_mean = [], []
    for a, b in windows:
        k = np.nonzero((s.t >= a) & (s.t <= b))[0][:-1]
        r = []
        for i in k:
            model.SetPositions(ctx, s.q[i])
            model.SetVelocities(ctx, s.v[i])
            vdot = (s.v[i + 1] - s.v[i]) / rig.time_step
            model.CalcForceElementsContribution(ctx, forces)  # gravity
            r.append(s.tau[i] - model.CalcInverseDynamics(ctx, vdot, forces))
        v_mean.append(s.v[k].mean(axis=0))
        r_mean.append(np.mean(r, axis=0))
    return fit_joint_friction(np.array(v_mean), np.array(r_mean))


def commission(config, progress: bool = False) -> CommissionResult:
    """Commissions the cell of `config` (module doc); the run's config is not changed."""
    wall0 = time.perf_counter()
    if isinstance(config, PreparedRun):
        asked = config.config
    else:
        validate_config(config)
        asked = config
    c = asked.commission
    if not (c.tool_load or c.joint_friction or c.part_registration):
        raise AfpInputError(
            "commission: every step is off (commission.tool_load, part_registration, "
            "joint_friction)"
        )
    # what would be refused only after minutes of motion is refused before any
    if c.part_registration:
        check_rigid_part(asked)
    if c.joint_friction:
        _check_friction_moves(c)
    run = prepare_run(config, validated=True)
    cfg = run.config
    c = cfg.commission
    planner = _Planner(run)
    # The rig's sensor and models are the nominal ones (an earlier identification does
    # not enter what is measured now); a step switched off keeps its earlier values.
    bare = dataclasses.replace(cfg, cell=dataclasses.replace(cfg.cell, identified=IdentifiedCell()))
    rig = CommissionCell(bare, run.part_mesh, planner.q_start, c)
    cell = rig.cell
    nominal_mass, nominal_com = _nominal_tool(cell)
    identified = cfg.cell.identified
    report: dict = {"steps": []}
    rig.move_to(planner.q_air, max(2.0, c.move_time))
    if c.tool_load:
        t0 = rig.time
        fit = _identify_load(rig, planner.load_poses(c), c, nominal_mass, nominal_com)
        identified = dataclasses.replace(
            identified,
            tool_mass=fit.mass,
            p_SToolcm=fit.p_SToolcm.tolist(),
            ft_force_offset=fit.force_offset.tolist(),
            ft_force_drift=fit.force_drift.tolist(),
            ft_torque_offset=fit.torque_offset.tolist(),
        )
        report["tool_load"] = {
            "poses": c.load_poses,
            "condition_number": fit.condition,
            "residual_rms_force_n": float(fit.residual_rms[0]),
            "residual_rms_torque_nm": float(fit.residual_rms[1]),
            "sigma_mass_kg": float(fit.sigma[0]),
            "sim_time_s": rig.time - t0,
        }
        report["steps"].append("tool_load")
        if progress:
            print(f"commission: tool load identified ({rig.time:.1f} s simulated)", flush=True)
    if c.part_registration:
        fit, reg_report, courses = register(
            rig, planner, run, identified, (nominal_mass, nominal_com), c, progress
        )
        rpy = np.degrees(RollPitchYaw(fit.X_WP.rotation()).vector())
        identified = dataclasses.replace(
            identified,
            part_p_WP=fit.X_WP.translation().tolist(),
            part_rpy_WP_deg=rpy.tolist(),
        )
        report["part_registration"] = reg_report
        report["steps"].append("part_registration")
        registration_truth = registration_errors(cfg, fit, courses)
    if c.joint_friction:
        t0 = rig.time
        model_cell = dataclasses.replace(cfg.cell, identified=identified)
        extra = identified_extra_load(model_cell, nominal_mass, nominal_com)
        model = nominal_model_plant(model_cell, extra, damping=False)
        ffit = _identify_friction(rig, planner, model, c)
        identified = dataclasses.replace(
            identified,
            friction_coulomb=ffit.coulomb.tolist(),
            friction_static=ffit.static.tolist(),
            friction_viscous=ffit.viscous.tolist(),
            friction_stribeck_velocity=ffit.stribeck_velocity.tolist(),
        )
        report["joint_friction"] = {
            "speeds_rad_s": list(c.friction_speeds),
            "residual_rms_nm": ffit.residual_rms.tolist(),
            "sim_time_s": rig.time - t0,
        }
        report["steps"].append("joint_friction")
        if progress:
            print(f"commission: joint friction identified ({rig.time:.1f} s simulated)", flush=True)
    rig.move_to(planner.q_start, max(2.0, c.move_time))
    report["identified"] = dataclasses.asdict(identified)
    report["errors"] = truth_errors(cfg, cell, identified)
    if c.part_registration:
        report["errors"] |= registration_truth
    sim = rig.time
    wall = time.perf_counter() - wall0
    report["sim_time_s"], report["wall_time_s"] = sim, wall
    feedforward = cfg.commission.friction_feedforward and bool(identified.friction_coulomb)
    return CommissionResult(identified, report, sim, wall, report["steps"], feedforward)


def _nominal_tool(cell):
    """The nominal tool's mass and COM in S, as the controller's models know it."""
    return tool_mass_properties(nominal_model_plant(nominal_cell(cell.config)))


def truth_errors(cfg, cell, identified: IdentifiedCell) -> dict:
    """How far the identified values are from the cell's truth (which only the simulation
    knows; read here, after the identification, for the report)."""
    out: dict = {}
    nominal_mass, nominal_com = _nominal_tool(cell)
    p = cfg.cell.payload
    true_mass = nominal_mass + p.mass
    true_com = (nominal_mass * nominal_com + p.mass * np.asarray(p.p_HPcm)) / true_mass
    if identified.has_tool():
        out["tool_mass_kg"] = identified.tool_mass - true_mass
        out["tool_com_m"] = float(np.linalg.norm(np.asarray(identified.p_SToolcm) - true_com))
        f = cfg.ft_sensor
        true_offset = np.asarray(f.bias_force or [0.0] * 3, dtype=float)
        true_drift = np.asarray(f.bias_drift or [0.0] * 3, dtype=float)
        out["ft_force_offset_n"] = float(
            np.abs(np.asarray(identified.ft_force_offset) - true_offset).max()
        )
        out["ft_force_drift_n_s"] = float(
            np.abs(np.asarray(identified.ft_force_drift) - true_drift).max()
        )
        out["ft_torque_offset_nm"] = float(np.abs(identified.ft_torque_offset).max())
    if identified.friction_coulomb:
        jf = cfg.cell.joint_friction
        true_c = np.asarray(jf.coulomb or [0.0] * 6, dtype=float)
        damping = cfg.cell.joint_damping or [j.default_damping() for j in cell.arm_joints]
        true_v = np.asarray(damping, dtype=float)
        ident_c = np.asarray(identified.friction_coulomb)
        ident_v = np.asarray(identified.friction_viscous)
        out["friction_coulomb_nm"] = (ident_c - true_c).tolist()
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(true_c > 0, np.abs(ident_c - true_c) / true_c, np.nan)
        out["friction_coulomb_rel"] = rel.tolist()
        out["friction_viscous_rel"] = (np.abs(ident_v - true_v) / true_v).tolist()
        out["friction_true_coulomb_nm"] = true_c.tolist()
        out["friction_true_viscous"] = true_v.tolist()
    out["true_tool_mass_kg"] = true_mass
    out["true_tool_com_m"] = true_com.tolist()
    return out
