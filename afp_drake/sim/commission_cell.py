"""The cell as the commissioning routine drives it: a robot program on the real cell.

    rig = CommissionCell(config, part_mesh, q_start)
    rig.move_to(q, duration)                    # a point-to-point joint move
    rig.hold(duration)                          # stay; the sensors keep logging
    touched = rig.guarded_move(q_path, t_path, threshold)   # stop at contact

The plant is the cell as it really is (`cell.add_afp_cell` with every disturbance of the
config: payload, joint friction, the part off its nominal pose), the F/T sensor as
configured (noise, bias, filter, delay; its tool model the nominal one) and a stiff
joint-space position loop, as a robot's drives have, for the commissioning moves: the
project's `JointPid` with `CommissionConfig`'s gains and gravity feed-forward g(q) of the
controller's nominal model. What the routine reads is what a real cell's sensors give
(`Samples`): the joint encoders (q, v), the drives' torque τ (the commanded actuation)
and the F/T wrench. Nothing of the plant's own parameters is read.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import Adder, Demultiplexer, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from afp_drake.cell.disturbances import JointFriction
from afp_drake.cell.ft_sensor import add_ft_sensor
from afp_drake.cell.plant import CellHandles, add_afp_cell, nominal_model_plant
from afp_drake.controllers import JointPid
from afp_drake.controllers.selection_mixer import LWA4P_EFFORT_LIMITS


@dataclass
class Samples:
    """What the sensors gave over an interval, one row per control step."""

    t: np.ndarray  # s
    q: np.ndarray  # rad, (N, 6): encoders
    v: np.ndarray  # rad/s, (N, 6)
    tau: np.ndarray  # N·m, (N, 6): the drives' commanded torque
    wrench_S: np.ndarray  # (N, 6): the F/T reading [F; M] in S, tool weight removed

    def between(self, t0: float, t1: float) -> Samples:
        k = (self.t >= t0 - 1e-9) & (self.t <= t1 + 1e-9)
        return Samples(self.t[k], self.q[k], self.v[k], self.tau[k], self.wrench_S[k])


class CommissionCell:
    """Plant, F/T sensor, the drives' position loop and the sensor logs (module doc)."""

    def __init__(self, config, part_mesh, q_start: np.ndarray, commission) -> None:
        builder = DiagramBuilder()
        cell: CellHandles = add_afp_cell(builder, config.cell, part_mesh)
        plant = cell.plant
        n = plant.num_positions()
        self.cell = cell
        self.time_step = config.cell.time_step
        q_start = np.asarray(q_start, dtype=float)
        self._source = builder.AddNamedSystem(
            "q_d_source",
            TrajectorySource(_constant(q_start, 0.0), output_derivative_order=1),
        )
        ref = builder.AddNamedSystem("q_d_split", Demultiplexer([n, n]))
        state = builder.AddNamedSystem("state_split", Demultiplexer([n, n]))
        builder.Connect(self._source.get_output_port(), ref.get_input_port())
        builder.Connect(plant.get_state_output_port(), state.get_input_port())
        pid = builder.AddNamedSystem(
            "drive_pid",
            JointPid(
                commission.kp,
                commission.ki,
                commission.kd,
                time_step=self.time_step,
                tau_limit=LWA4P_EFFORT_LIMITS,
            ),
        )
        builder.Connect(state.get_output_port(0), pid.GetInputPort("q"))
        builder.Connect(state.get_output_port(1), pid.GetInputPort("v"))
        builder.Connect(ref.get_output_port(0), pid.GetInputPort("q_d"))
        builder.Connect(ref.get_output_port(1), pid.GetInputPort("v_d"))
        self._model = nominal_model_plant(config.cell)
        self._model_context = self._model.CreateDefaultContext()  # for the encoders' FK
        self._model_S = self._model.GetFrameByName(self.cell.sensor_frame.name())
        gravity = builder.AddNamedSystem(
            "gravity_compensation",
            InverseDynamics(self._model, InverseDynamics.InverseDynamicsMode.kGravityCompensation),
        )
        builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
        tau = builder.AddNamedSystem("tau", Adder(2, n))
        builder.Connect(pid.GetOutputPort("tau_pid"), tau.get_input_port(0))
        builder.Connect(gravity.get_output_port_generalized_force(), tau.get_input_port(1))
        builder.Connect(tau.get_output_port(), plant.get_actuation_input_port())
        f = config.cell.joint_friction
        if f.enabled():  # the cell's own friction, which the routine does not read
            friction = builder.AddNamedSystem(
                "joint_friction",
                JointFriction(
                    f.coulomb, f.static or None, f.stribeck_velocity, f.smoothing_velocity
                ),
            )
            builder.Connect(state.get_output_port(1), friction.GetInputPort("v"))
            builder.Connect(
                friction.GetOutputPort("tau_friction"),
                plant.get_applied_generalized_force_input_port(),
            )
        self._ft = add_ft_sensor(builder, cell, config.ft_sensor)
        dt = self.time_step
        self._logs = {
            "x": LogVectorOutput(plant.get_state_output_port(), builder, dt),
            "tau": LogVectorOutput(tau.get_output_port(), builder, dt),
            "wrench_S": LogVectorOutput(self._ft.GetOutputPort("wrench_S"), builder, dt),
        }
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        plant.SetPositions(plant.GetMyMutableContextFromRoot(self.context), q_start)
        self._ft_context = self._ft.GetMyContextFromRoot(self.context)
        self._plant_context = plant.GetMyContextFromRoot(self.context)
        self.simulator.Initialize()
        self._q_d_end = q_start.copy()  # where the last command ends
        self.n = n

    # -- what the program commands ---------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.context.get_time())

    def q_measured(self) -> np.ndarray:
        return self.cell.plant.GetPositions(self._plant_context).copy()

    def q_commanded(self) -> np.ndarray:
        """Where the last command ends (q_d now, once it has)."""
        return self._q_d_end.copy()

    def _command(self, trajectory: PiecewisePolynomial) -> None:
        self._source.UpdateTrajectory(trajectory)

    def move_to(self, q: np.ndarray, duration: float) -> None:
        """A point-to-point joint move (cubic, zero end velocities), then stop there."""
        q = np.asarray(q, dtype=float)
        t0 = self.time
        times = [t0, t0 + duration]
        knots = np.column_stack([self._q_d_end, q])
        zero = np.zeros((self.n, 2))
        self._command(PiecewisePolynomial.CubicHermite(times, knots, zero))
        self.simulator.AdvanceTo(t0 + duration)
        self._q_d_end = q.copy()
        self._command(_constant(q, self.time))

    def follow(self, times: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
        """A joint path q(t), v(t) (Hermite), times from now; it stops at its end."""
        t0 = self.time
        self._command(PiecewisePolynomial.CubicHermite(t0 + np.asarray(times), q.T, v.T))
        self.simulator.AdvanceTo(t0 + float(times[-1]))
        self._q_d_end = q[-1].copy()
        self._command(_constant(self._q_d_end, self.time))

    def hold(self, duration: float) -> None:
        self.simulator.AdvanceTo(self.time + duration)

    def guarded_move(
        self, q_to: np.ndarray, duration: float, threshold: float, force_of=None
    ) -> bool:
        """A straight joint move towards q_to at constant speed that stops where the F/T
        force first exceeds `threshold` (N): q_d freezes there. `force_of(t, q, wrench_S)`
        is the force the program reads (default: |F| of the reading as it is). Returns
        whether it touched."""
        if force_of is None:

            def force_of(t, q, w):
                return float(np.linalg.norm(w[:3]))

        q_to = np.asarray(q_to, dtype=float)
        t0 = self.time
        self._command(
            PiecewisePolynomial.FirstOrderHold(
                [t0, t0 + duration], np.column_stack([self._q_d_end, q_to])
            )
        )

        plant = self.cell.plant

        def monitor(root_context):
            w = self._ft.GetOutputPort("wrench_S").Eval(self._ft.GetMyContextFromRoot(root_context))
            q = plant.GetPositions(plant.GetMyContextFromRoot(root_context))
            if force_of(root_context.get_time(), q, w) > threshold:
                return EventStatus.ReachedTermination(self._ft, "touched")
            return EventStatus.DidNothing()

        self.simulator.set_monitor(monitor)
        try:
            status = self.simulator.AdvanceTo(t0 + duration)
        finally:
            self.simulator.clear_monitor()
        touched = status.reason() == status.ReturnReason.kReachedTerminationCondition
        # Stop where the command is now.
        s = min(max((self.time - t0) / duration, 0.0), 1.0)
        self._q_d_end = (1.0 - s) * self._q_d_end + s * q_to
        self._command(_constant(self._q_d_end, self.time))
        return touched

    # -- what the sensors gave ---------------------------------------------------------
    def samples(self) -> Samples:
        logs = {k: v.FindLog(self.context) for k, v in self._logs.items()}
        t = logs["x"].sample_times()
        x = logs["x"].data().T
        return Samples(
            t=t.copy(),
            q=x[:, : self.n].copy(),
            v=x[:, self.n :].copy(),
            tau=logs["tau"].data().T.copy(),
            wrench_S=logs["wrench_S"].data().T.copy(),
        )

    def sensor_gravity_S(self, q: np.ndarray) -> np.ndarray:
        """Gravity's direction and size in the sensor frame S at q (m/s²), from the
        kinematic model (joint encoders)."""
        plant, ctx = self._model, self._model_context
        plant.SetPositions(ctx, q)
        R_WS = self._model_S.CalcPoseInWorld(ctx).rotation().matrix()
        return R_WS.T @ plant.gravity_field().gravity_vector()


def _constant(q: np.ndarray, t: float) -> PiecewisePolynomial:
    return PiecewisePolynomial.ZeroOrderHold([t, t + 1e6], np.column_stack([q, q]))
