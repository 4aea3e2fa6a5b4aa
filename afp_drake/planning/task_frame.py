"""The desired task frame along the reference, and the contact-frame kinematics the
task-space selection needs (docs/design.md §3 "task" mode).

Task frame T (from the reference): x = feed direction, y = roller axle, z = tool axis
into the part (the inward surface normal on a course). The force branch acts along z_T.

* `desired_task_frame_source(reference)`: a `SampledSignalSource` sampled at 1 ms with
  [p_WC_desired (3), normal_W (3, out of the part), R_WT (9, row-major), phase (1),
  course_index (1), force_armed (1), unload (1)]; `TASK_FRAME_SLICES` names the pieces.
* `ContactKinematics`: from the plant state and R_WT, the contact-frame Jacobian J_C
  expressed in T with rows [v_x, v_y, v_z, ω_x, ω_y, ω_z] (translation first, the order
  S_task uses), the contact frame position p_WC and the tool axis z_C.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from afp_drake.planning.reference import CartesianReference, Phase, quintic

TASK_FRAME_SIZE = 19
TASK_FRAME_SLICES = {
    "p_WC_desired": slice(0, 3),  # desired contact point (on the surface on a course)
    "normal_W": slice(3, 6),
    "R_WT": slice(6, 15),
    "phase": slice(15, 16),
    "course_index": slice(16, 17),
    # 1.0 while force control may act: on a course, in the touch-down and landing at its
    # start and in the unload at its end
    "force_armed": slice(17, 18),
    # progress of the unload at a course's end, 0 → 1 (quintic), and of the landing at its
    # start backwards, 1 → 0 (f_d ramps from unload_force to f_d; 1 in the touch-down
    # before it); 0 elsewhere
    "unload": slice(18, 19),
}


#: The phases in which force control may act (contact detection armed).
FORCE_ARMED = (Phase.COURSE, Phase.UNLOAD, Phase.LAND, Phase.TOUCHDOWN)


def sample_reference(
    reference: CartesianReference, dt: float = 1e-3
) -> tuple[np.ndarray, np.ndarray]:
    """The reference at times 0, dt, …, end: (times, values TASK_FRAME_SIZE × n)."""
    times = np.arange(0.0, reference.end_time + 0.5 * dt, dt)
    values = np.zeros((TASK_FRAME_SIZE, len(times)))
    clipped = np.clip(times, reference.start_time, reference.end_time)
    index = reference.segment_indices(clipped)
    for i, seg in enumerate(reference.segments):
        mask = index == i
        if not mask.any():
            continue
        _, R, contact = seg.sample(clipped[mask])
        values[0:3, mask] = contact.T
        values[3:6, mask] = -R[:, :, 2].T
        values[6:15, mask] = R.reshape(-1, 9).T
        values[15, mask] = float(seg.phase)
        values[16, mask] = float(seg.course_index)
        values[17, mask] = 1.0 if seg.phase in FORCE_ARMED else 0.0
        if seg.phase == Phase.TOUCHDOWN:  # f_d at the unload force until the landing
            values[18, mask] = 1.0
        if seg.phase == Phase.UNLOAD and seg.duration > 0:
            values[18, mask] = quintic((clipped[mask] - seg.t0) / seg.duration)[0]
        if seg.phase == Phase.LAND and seg.duration > 0:  # the unload backwards
            values[18, mask] = 1.0 - quintic((clipped[mask] - seg.t0) / seg.duration)[0]
    return times, values


class SampledSignalSource(LeafSystem):
    """Zero-order hold of a signal sampled every dt: values[:, k] on [t_k, t_k+1), the
    first sample before t_0 and the last one after the end.

    The same output as a `TrajectorySource` of `PiecewisePolynomial.ZeroOrderHold`, in
    30× less memory: Drake's polynomial holds ~5 kB a sample of this 18-vector (0.85 GB
    for the paper's 200 s), a numpy table 144 B. One Python callback a step (the output
    depends on time only).

    Output port: y (n).
    """

    def __init__(self, times: np.ndarray, values: np.ndarray):
        super().__init__()
        times = np.asarray(times, dtype=float)
        values = np.asarray(values, dtype=float)
        if values.ndim != 2 or values.shape[1] != times.size or times.size < 1:
            raise ValueError(f"values must be n × {times.size}, got {values.shape}")
        steps = np.diff(times)
        if steps.size and not np.allclose(steps, steps[0], rtol=0, atol=1e-9):
            raise ValueError("times must be uniformly spaced")
        self._t0 = float(times[0])
        self._dt = float(steps[0]) if steps.size else 1.0
        self._last = times.size - 1
        self._rows = np.ascontiguousarray(values.T)  # one row per sample
        self.DeclareVectorOutputPort(
            "y", values.shape[0], self._calc, prerequisites_of_calc={self.time_ticket()}
        )

    def _calc(self, context: Context, output: BasicVector) -> None:
        # The simulator's sample times are k·dt exactly as np.arange makes them; the 1e-9
        # of a sample only guards a time a rounding below t_k.
        k = int((context.get_time() - self._t0) / self._dt + 1e-9)
        output.SetFromVector(self._rows[min(max(k, 0), self._last)])

    def values_at(self, t: np.ndarray) -> np.ndarray:
        """The output at each of the times t, one row per time (all at once, after a run)."""
        k = ((np.asarray(t, dtype=float) - self._t0) / self._dt + 1e-9).astype(int)
        return self._rows[np.clip(k, 0, self._last)]


def desired_task_frame_source(
    reference: CartesianReference, dt: float = 1e-3
) -> tuple[SampledSignalSource, np.ndarray, np.ndarray]:
    """A zero-order-hold source of the sampled reference (held after its end)."""
    times, values = sample_reference(reference, dt)
    return SampledSignalSource(times, values), times, values


def on_course(phase: np.ndarray) -> np.ndarray:
    return np.asarray(phase).round().astype(int) == int(Phase.COURSE)


def in_landing(phase: np.ndarray) -> np.ndarray:
    """The touch-down and the landing at a course's start."""
    k = np.asarray(phase).round().astype(int)
    return (k == int(Phase.LAND)) | (k == int(Phase.TOUCHDOWN))


@njit(cache=True)
def jacobian_in_task_frame(J_W: np.ndarray, R_WT: np.ndarray) -> np.ndarray:
    """J_C of ContactKinematics, row-major (6n): the world Jacobian J_W (rows [ω; v]) with
    its rows reordered [v; ω] and expressed in T, R_WT given row-major (9)."""
    n = J_W.shape[1]
    out = np.empty(6 * n)
    for block, rows in ((0, 3), (3, 0)):  # v rows first, then ω
        for i in range(3):
            for c in range(n):
                out[(block + i) * n + c] = (
                    R_WT[i] * J_W[rows, c]
                    + R_WT[3 + i] * J_W[rows + 1, c]
                    + R_WT[6 + i] * J_W[rows + 2, c]
                )
    return out


class ContactKinematics(LeafSystem):
    """Contact-frame kinematics at the measured configuration.

    Inputs:
        state (2n): plant state [q; v].
        R_WT (9): task frame orientation, row-major.
    Outputs:
        J_C (36): 6 × n Jacobian of C's spatial velocity (about C's origin), expressed in
            T, rows [v_x, v_y, v_z, ω_x, ω_y, ω_z], row-major.
        p_WC (3): contact frame position, m.
        z_WC (3): tool axis (C's z) in world.
    J_C is computed once per context change (the output port's own cache; the rotation
    into T a compiled kernel); p_WC and z_WC, which the controller does not read, only
    when evaluated.
    """

    def __init__(self, plant: MultibodyPlant, frame_C: Frame):
        super().__init__()
        self._plant = plant
        self._frame_C = frame_C
        self._plant_context = plant.CreateDefaultContext()
        self._n = plant.num_positions()
        self._state_port = self.DeclareVectorInputPort("state", 2 * self._n)
        self._R_port = self.DeclareVectorInputPort("R_WT", 9)
        self._pose = self.DeclareCacheEntry(
            "pose",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(6)), calc=self._calc_pose),
            {self.input_port_ticket(self._state_port.get_index())},
        )
        self._origin = np.zeros(3)
        self._world = plant.world_frame()
        # J_C straight into its output (an output port caches its value itself).
        self.DeclareVectorOutputPort(
            "J_C", 36, self._calc_J, prerequisites_of_calc={self.all_input_ports_ticket()}
        )
        self.DeclareVectorOutputPort("p_WC", 3, self._calc_p)
        self.DeclareVectorOutputPort("z_WC", 3, self._calc_z)

    def _calc_pose(self, context: Context, value: AbstractValue) -> None:
        plant, pc = self._plant, self._plant_context
        plant.SetPositions(pc, self._state_port.Eval(context)[: self._n])
        X_WC = plant.CalcRelativeTransform(pc, self._world, self._frame_C)
        out = value.get_mutable_value()
        out[0:3] = X_WC.translation()
        out[3:6] = X_WC.rotation().matrix()[:, 2]

    def position_and_axis(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The outputs p_WC and z_WC at each configuration (rows of q), after a run."""
        plant, pc, W = self._plant, self._plant.CreateDefaultContext(), self._plant.world_frame()
        p, z = np.empty((len(q), 3)), np.empty((len(q), 3))
        for k, q_k in enumerate(np.asarray(q)):
            plant.SetPositions(pc, q_k)
            X_WC = plant.CalcRelativeTransform(pc, W, self._frame_C)
            p[k] = X_WC.translation()
            z[k] = X_WC.rotation().matrix()[:, 2]
        return p, z

    def _calc_J(self, context: Context, output: BasicVector) -> None:
        x = self._state_port.Eval(context)
        plant, pc, W = self._plant, self._plant_context, self._world
        plant.SetPositions(pc, x[: self._n])
        J_W = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, self._frame_C, self._origin, W, W
        )  # rows [ω; v] in world
        output.SetFromVector(jacobian_in_task_frame(J_W, self._R_port.Eval(context)))

    def _calc_p(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._pose.Eval(context)[0:3])

    def _calc_z(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._pose.Eval(context)[3:6])
