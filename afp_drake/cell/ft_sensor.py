"""The 6-axis force/torque sensor between flange and AFP head (docs/design.md §2).

The measurement is the reaction wrench of the weld between the sensor body and the head
(`MultibodyPlant.get_reaction_forces_output_port()`): the wrench the sensor applies to the
tool, on the weld's child frame S. At rest, the sensor carries the contact wrench plus the
tool's weight; like a real F/T driver with tool gravity compensation we remove the weight
(mass and COM known from the model), so the output is the wrench the part exerts on the
tool:

    F_contact = −F_reaction − F_gravity(tool),   both about S's origin.

In transients the tool's inertia forces remain in the reading, as on a real sensor.
"""

import os
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from afp_drake.cell import ft_kernel
from afp_drake.errors import AfpInputError

#: The compiled kernel by default unless AFP_DRAKE_KERNELS=0 (see controllers/_common.py).
USE_KERNELS = os.environ.get("AFP_DRAKE_KERNELS", "1") != "0"
#: Noise samples drawn at once (a block of `NOISE_BLOCK` × 6 from the seed and the block
#: index): a draw per block, not per step.
NOISE_BLOCK = 4096


@dataclass
class FtSensorConfig:
    """Sensor non-idealities; all off by default (ideal, instantaneous sensor).

    inertia_compensation: also remove the tool's inertial wrench (from the plant's body
        accelerations), as an F/T driver with tool-dynamics compensation does; without it
        a fast free motion reads several N on the 1 kg head (and looks like contact).
    noise_force_std / noise_torque_std: white Gaussian noise (N, N·m), seeded.
    lowpass_cutoff_hz: first-order low-pass filter on the wrench (0 = off).
    delay_steps: transport delay in sample periods (0 = off).
    period: sample period of the processed measurement (s).
    seed: seed of the noise generator.
    bias_force: offset of the force reading left after taring, [Fx, Fy, Fz] in S, N
        (empty = none); it drifts at bias_drift (N/s, 3 values in S; empty = no drift):
        bias(t) = bias_force + bias_drift · t (a strain-gauge sensor's thermal drift). It
        is in the raw signal: the low-pass filter and the delay see it too.
    """

    inertia_compensation: bool = False
    noise_force_std: float = 0.0
    noise_torque_std: float = 0.0
    lowpass_cutoff_hz: float = 0.0
    delay_steps: int = 0
    period: float = 1e-3
    seed: int = 0
    bias_force: list[float] = field(default_factory=list)  # N, in S
    bias_drift: list[float] = field(default_factory=list)  # N/s, in S

    def has_bias(self) -> bool:
        return any(self.bias_force) or any(self.bias_drift)

    def any_processing(self) -> bool:
        return bool(
            self.noise_force_std > 0
            or self.noise_torque_std > 0
            or self.lowpass_cutoff_hz > 0
            or self.delay_steps > 0
            or self.has_bias()
        )

    def bias_at(self, t: float) -> np.ndarray:
        """The force bias at time t, in S (N)."""
        b = np.zeros(3)
        if self.bias_force:
            b += np.asarray(self.bias_force, dtype=float)
        if self.bias_drift:
            b += np.asarray(self.bias_drift, dtype=float) * t
        return b

    def validate(self) -> None:
        for name in ("noise_force_std", "noise_torque_std", "lowpass_cutoff_hz"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise AfpInputError(f"ft_sensor.{name} = {v!r} must be ≥ 0")
        if self.delay_steps < 0 or int(self.delay_steps) != self.delay_steps:
            raise AfpInputError(
                f"ft_sensor.delay_steps = {self.delay_steps!r} must be an integer ≥ 0"
            )
        if not (np.isfinite(self.period) and self.period > 0):
            raise AfpInputError(f"ft_sensor.period = {self.period!r} must be > 0")
        if (
            not isinstance(self.seed, int | np.integer)
            or isinstance(self.seed, bool)
            or self.seed < 0
        ):
            raise AfpInputError(f"ft_sensor.seed = {self.seed!r} must be an integer ≥ 0")
        for name, top, unit in (("bias_force", 50.0, "N"), ("bias_drift", 1.0, "N/s")):
            v = getattr(self, name)
            if v and (len(v) != 3 or not np.isfinite(v).all() or np.abs(np.asarray(v)).max() > top):
                raise AfpInputError(
                    f"ft_sensor.{name} = {list(v)} must be empty or 3 values (Fx, Fy, Fz in "
                    f"the sensor frame S) within ±{top:g} {unit}"
                )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs ~10 µs on 3-vectors, this ~1 µs)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


class ForceTorqueSensor(LeafSystem):
    """Contact wrench on the tool from the F/T weld's reaction force.

    Wrench vectors are in sensor order [Fx, Fy, Fz, Mx, My, Mz] (N, N·m), moments about
    the sensor frame origin S.

    Inputs:
        reaction_forces: the plant's reaction forces (abstract, per joint).
        body_poses: the plant's body poses (abstract), for R_WS.
        body_spatial_velocities, body_spatial_accelerations (abstract; with
            inertia_compensation only): the plant's, for the tool's inertial wrench.
        normal_W (3, optional): unit surface normal out of the part, in world. When not
            connected, the tool axis −z_C (= −z_S) is used.
    Outputs:
        wrench_S (6): contact wrench on the tool, expressed in S.
        wrench_W (6): the same, expressed in world (moment still about S's origin).
        force_magnitude (1): |F| = sqrt(Fx² + Fy² + Fz²) (paper eq. 9), N.
        normal_force (1): n·F, N (positive when the tool presses on the part).
    State (only with noise / low-pass / delay / bias): the processed wrench_S, the delay
        line and the noise sample held over the period; updated every `period` seconds.
    Parameters: the tool's mass (kg), COM in S (m) and, for inertia compensation, its
        spatial inertia about S, fixed at construction.
    Everything is computed once per step in a cache entry the four outputs share.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        weld_joint,
        tool_mass: float,
        p_SToolcm: np.ndarray,
        config: FtSensorConfig | None = None,
        M_SSo_S: np.ndarray | None = None,
        compiled: bool = USE_KERNELS,
        tare=None,
    ):
        """compiled: an ideal sensor (no noise, filter or delay) computes its reading and
        outputs with the kernel `ft_kernel.ft_measurement` (default); False, or any
        processing, runs the numpy reference. tare: the offsets commissioning identified
        (`cell.config.IdentifiedCell`, its `tare_at(t)`), taken off the reading."""
        super().__init__()
        self._config = config or FtSensorConfig()
        self._config.validate()
        self._joint_index = int(weld_joint.index())
        self._body_index = int(weld_joint.child_body().index())
        # S is the weld's child frame; the reaction force is given at S, expressed in S.
        self._R_BS = weld_joint.frame_on_child().GetFixedPoseInBodyFrame().rotation().matrix()
        g_W = plant.gravity_field().gravity_vector()
        self._weight_W = tool_mass * np.asarray(g_W)  # N
        self._p_SCm = np.asarray(p_SToolcm, dtype=float)

        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port().Allocate()
        )
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self._normal_port = self.DeclareVectorInputPort("normal_W", 3)
        if self._config.inertia_compensation:
            if M_SSo_S is None:
                raise AfpInputError("inertia_compensation needs the tool's spatial inertia M_SSo_S")
            M = np.asarray(M_SSo_S, dtype=float)  # rows/cols [rotational; translational]
            self._M = M
            self._I_S = M[:3, :3]
            self._velocities_port = self.DeclareAbstractInputPort(
                "body_spatial_velocities",
                plant.get_body_spatial_velocities_output_port().Allocate(),
            )
            self._accelerations_port = self.DeclareAbstractInputPort(
                "body_spatial_accelerations",
                plant.get_body_spatial_accelerations_output_port().Allocate(),
            )
        self._tool_mass = float(tool_mass)
        self._has_bias = self._config.has_bias()
        self._mc = self._tool_mass * self._p_SCm  # the tool's first moment of mass, kg·m
        self._tare = tare if tare is not None and tare.has_tare() else None
        self._compiled = bool(compiled) and not self._config.any_processing() and self._tare is None
        if self._compiled:
            self._kernel_constants = (
                np.ascontiguousarray(self._R_BS),
                np.asarray(self._weight_W, dtype=float),
                self._p_SCm,
                self._config.inertia_compensation,
                np.ascontiguousarray(self._M) if self._config.inertia_compensation else np.eye(6),
                self._mc,
            )
        size = ft_kernel.SIZE if self._compiled else 15
        self._measurement = self.DeclareCacheEntry(
            description="measurement",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(size)),
                calc=self._calc_cache_compiled if self._compiled else self._calc_cache,
            ),
            prerequisites_of_calc={self.all_sources_ticket()},
        )

        if self._config.any_processing():
            c = self._config
            self._alpha = (
                1.0 - np.exp(-2.0 * np.pi * c.lowpass_cutoff_hz * c.period)
                if c.lowpass_cutoff_hz > 0
                else 1.0
            )
            # y_{k-1} of the filter, the noise sample held over this period, and the
            # delay line of processed samples (oldest first; the output is the oldest).
            self._filtered = self.DeclareDiscreteState(6)
            self._noise = self.DeclareDiscreteState(6)
            self._delay = (
                self.DeclareDiscreteState(int(c.delay_steps) * 6) if c.delay_steps > 0 else None
            )
            # The noise is a pure function of (seed, sample index), drawn a block at a time:
            # a numpy Generator held as abstract state is deep-copied by Drake at every
            # update, which doubled the step's cost.
            self._noise_std = np.repeat([c.noise_force_std, c.noise_torque_std], 3)
            self._noise_block: tuple[int, np.ndarray] = (-1, np.zeros((0, 6)))
            # This sample's processed reading, shared by the outputs and the update.
            self._processed = self.DeclareCacheEntry(
                description="processed",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(np.zeros(6)),
                    calc=lambda context, value: value.set_value(self._processed_now(context)),
                ),
                prerequisites_of_calc={self.all_sources_ticket()},
            )
            self.DeclarePeriodicUnrestrictedUpdateEvent(c.period, 0.0, self._update)
        if self._compiled:
            m = self._measurement
            self.DeclareVectorOutputPort(
                "wrench_S", 6, lambda c, o: o.SetFromVector(m.Eval(c)[ft_kernel.WRENCH_S])
            )
            self.DeclareVectorOutputPort(
                "wrench_W", 6, lambda c, o: o.SetFromVector(m.Eval(c)[ft_kernel.WRENCH_W])
            )
            self.DeclareVectorOutputPort(
                "force_magnitude", 1, lambda c, o: o.SetAtIndex(0, m.Eval(c)[ft_kernel.MAGNITUDE])
            )
            self.DeclareVectorOutputPort(
                "normal_force", 1, lambda c, o: o.SetAtIndex(0, m.Eval(c)[ft_kernel.NORMAL])
            )
        else:
            self.DeclareVectorOutputPort("wrench_S", 6, self._calc_wrench_S)
            self.DeclareVectorOutputPort("wrench_W", 6, self._calc_wrench_W)
            self.DeclareVectorOutputPort("force_magnitude", 1, self._calc_magnitude)
            self.DeclareVectorOutputPort("normal_force", 1, self._calc_normal)

    @property
    def inertia_compensation(self) -> bool:
        return self._config.inertia_compensation

    # -- the ideal measurement ---------------------------------------------------------
    def _R_WS(self, context: Context) -> np.ndarray:
        X_WB = self._poses_port.Eval(context)[self._body_index]
        return X_WB.rotation().matrix() @ self._R_BS

    def ideal_wrench_S(self, context: Context) -> np.ndarray:
        """Gravity- (and optionally inertia-) compensated contact wrench on the tool in S,
        [F; M], before noise, filter and delay."""
        return self._ideal(context, self._R_WS(context))

    def _ideal(self, context: Context, R_WS: np.ndarray) -> np.ndarray:
        F = self._reaction_port.Eval(context)[self._joint_index]
        coeffs = F.get_coeffs()  # [M; F] on the tool at So, in S
        if not coeffs.any():
            # The plant's sampled reaction forces are all zero until its first step
            # (events at t = 0 see them so). A weld carrying the tool's weight is never
            # exactly unloaded, so this is "no sample yet": report no contact.
            return np.zeros(6)
        R_SW = R_WS.T
        w_S = R_SW @ self._weight_W  # tool weight in S
        out = np.empty(6)
        out[:3] = -coeffs[3:] - w_S
        out[3:] = -coeffs[:3] - _cross(self._p_SCm, w_S)
        if self._config.inertia_compensation:
            # Newton-Euler of the rigid tool about So: F_contact = −F_r − W + M A + bias.
            V = self._velocities_port.Eval(context)[self._body_index]
            A = self._accelerations_port.Eval(context)[self._body_index]
            w = R_SW @ V.rotational()
            A_S = np.empty(6)
            A_S[:3] = R_SW @ A.rotational()
            A_S[3:] = R_SW @ A.translational()
            MA = self._M @ A_S  # [I α + c × a; m a + α × c] with c = m p_SCm
            out[:3] += MA[3:] + _cross(w, _cross(w, self._mc))
            out[3:] += MA[:3] + _cross(w, self._I_S @ w)
        return out

    def _calc_cache_compiled(self, context: Context, value) -> None:
        R_BS, weight_W, p_SCm, inertia, M, mc = self._kernel_constants
        body = self._body_index
        if inertia:
            w_W = self._velocities_port.Eval(context)[body].rotational()
            A_W = self._accelerations_port.Eval(context)[body].get_coeffs()
        else:
            w_W = A_W = np.zeros(6)
        has_normal = self._normal_port.HasValue(context)
        value.set_value(
            ft_kernel.ft_measurement(
                self._reaction_port.Eval(context)[self._joint_index].get_coeffs(),
                self._poses_port.Eval(context)[body].rotation().matrix(),
                R_BS,
                weight_W,
                p_SCm,
                inertia,
                w_W,
                A_W,
                M,
                mc,
                self._normal_port.Eval(context) if has_normal else weight_W,
                has_normal,
            )
        )

    def _calc_cache(self, context: Context, value) -> None:
        out = value.get_mutable_value()
        R_WS = self._R_WS(context)
        out[:6] = self._measured_S(context, R_WS)
        if self._tare is not None:
            out[:6] -= self._tare.tare_at(context.get_time())
        out[6:] = R_WS.ravel()

    def _processed_now(self, context: Context) -> np.ndarray:
        """Noise + low-pass applied to the current ideal reading (before the delay)."""
        x = (
            self._ideal(context, self._R_WS(context))
            + context.get_discrete_state(self._noise).get_value()
        )
        if self._has_bias:
            x[:3] += self._config.bias_at(context.get_time())
        y_prev = context.get_discrete_state(self._filtered).get_value()
        return y_prev + self._alpha * (x - y_prev)

    def _measured_S(self, context: Context, R_WS: np.ndarray) -> np.ndarray:
        if not self._config.any_processing():
            return self._ideal(context, R_WS)
        if self._delay is not None:
            return context.get_discrete_state(self._delay).get_value()[:6].copy()
        return self._processed.Eval(context).copy()

    def noise_at(self, k: int) -> np.ndarray:
        """The noise of sample k (held from t = k · period on), [F; M] in S: N(0, σ²) per
        axis, a pure function of the seed and k (the same draw however often it is asked)."""
        block, row = divmod(int(k), NOISE_BLOCK)
        if self._noise_block[0] != block:
            draw = np.random.default_rng([self._config.seed, block]).standard_normal
            self._noise_block = (block, draw((NOISE_BLOCK, 6)) * self._noise_std)
        return self._noise_block[1][row]

    def _update(self, context: Context, state) -> None:
        y = self._processed.Eval(context)
        state.get_mutable_discrete_state(int(self._filtered)).set_value(y)
        if self._delay is not None:
            d = state.get_mutable_discrete_state(int(self._delay))
            buf = d.get_value().copy()
            buf[:-6] = buf[6:]
            buf[-6:] = y
            d.set_value(buf)
        k = round(context.get_time() / self._config.period)
        state.get_mutable_discrete_state(int(self._noise)).set_value(self.noise_at(k))

    # -- outputs -----------------------------------------------------------------------
    def _calc_wrench_S(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._measurement.Eval(context)[:6])

    def _calc_wrench_W(self, context: Context, output: BasicVector) -> None:
        m = self._measurement.Eval(context)
        R = m[6:].reshape(3, 3)
        output.SetFromVector(np.concatenate([R @ m[:3], R @ m[3:6]]))

    def _calc_magnitude(self, context: Context, output: BasicVector) -> None:
        f = self._measurement.Eval(context)[:3]
        output.SetAtIndex(0, float(np.sqrt(f @ f)))

    def _calc_normal(self, context: Context, output: BasicVector) -> None:
        m = self._measurement.Eval(context)
        R = m[6:].reshape(3, 3)
        if self._normal_port.HasValue(context):
            n_W = self._normal_port.Eval(context)
        else:
            n_W = -R[:, 2]  # out of the part = against the tool axis
        output.SetAtIndex(0, float(n_W @ (R @ m[:3])))


def connect_ft_sensor(builder, plant: MultibodyPlant, sensor: ForceTorqueSensor) -> None:
    """Connects the sensor's plant inputs (reaction forces, body poses and, with inertia
    compensation, body velocities and accelerations)."""
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    if sensor.inertia_compensation:
        builder.Connect(
            plant.get_body_spatial_velocities_output_port(),
            sensor.GetInputPort("body_spatial_velocities"),
        )
        builder.Connect(
            plant.get_body_spatial_accelerations_output_port(),
            sensor.GetInputPort("body_spatial_accelerations"),
        )


def add_ft_sensor(builder, cell, config: FtSensorConfig, tare=None) -> ForceTorqueSensor:
    """The cell's F/T sensor (its tool model `cell.tool_mass`, `p_SToolcm`, `M_SToolSo_S`)
    added to `builder` as "ft_sensor" and connected to the plant."""
    sensor = builder.AddNamedSystem(
        "ft_sensor",
        ForceTorqueSensor(
            cell.plant,
            cell.ft_weld,
            cell.tool_mass,
            cell.p_SToolcm,
            config,
            cell.M_SToolSo_S,
            tare=tare,
        ),
    )
    connect_ft_sensor(builder, cell.plant, sensor)
    return sensor
