"""Joint-space PID position controller (paper eq. 13; docs/design.md §3 "PID")."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Context, State, ValueProducer

import afp_drake.controllers.kernels as kernels
from afp_drake.controllers._common import (
    USE_KERNELS,
    ArrayLike,
    ParameterizedSystem,
    as_choice,
    as_time_step,
    as_vector,
)
from afp_drake.errors import AfpInputError

ANTI_WINDUP = ("clamp", "back_calculation", "none")


class JointPid(ParameterizedSystem):
    """Discrete joint PID: τ_pid = K_p e_q + K_i ∫e_q dt + K_d (v_d − v), e_q = q_d − q.

    Paper eq. (13) with the project's sign (docs/design.md §3: errors are desired − actual).
    With I_k the integral of e_q up to, not including, sample k:

        τ_k     = K_p e_k + K_i I_k + K_d (v_d,k − v_k)
        τ_sat,k = clip(τ_k, −tau_limit, tau_limit)                  (output)
        I_k+1   = I_k + t_s e_k                                      anti_windup="none"
        I_k+1   = clip(I_k + t_s e_k, ±integral_limit)               anti_windup="clamp"
        I_k+1   = I_k + t_s (e_k + (τ_sat,k − τ_k) / (K_i T_t))      anti_windup="back_calculation"

    The output is direct feedthrough of the inputs (a measured q at t_k gives τ at t_k, as
    a real 1 kHz loop does). That makes no algebraic loop with a discrete MultibodyPlant
    whose output ports are sampled (`use_sampled_output_ports=True`).

    Input ports:
        q (n, rad), v (n, rad/s): measured joint positions and velocities.
        q_d (n, rad), v_d (n, rad/s): desired joint positions and velocities.
    Output ports:
        tau_pid (n, N·m): the PID torque, saturated at ±tau_limit.
        e_q (n, rad): the position error q_d − q.
    State (discrete, group "integral"):
        I (n, rad·s): ∫ e_q dt, updated by a periodic unrestricted update every t_s.
    Numeric parameters (change them in a Context with `set_parameter`):
        kp (n, N·m/rad), ki (n, N·m/(rad·s)), kd (n, N·m·s/rad);
        integral_limit (n, rad·s): |I| bound of "clamp";
        tau_limit (n, N·m): output saturation (inf: none), used by "back_calculation";
        tracking_time (n, s): T_t of "back_calculation" (how fast the integral unwinds).
    Constructor-only: time_step t_s (s), anti_windup ("clamp", "back_calculation", "none").
    """

    def __init__(
        self,
        kp: ArrayLike,
        ki: ArrayLike,
        kd: ArrayLike,
        time_step: float = 1e-3,
        anti_windup: str = "clamp",
        integral_limit: ArrayLike | None = None,
        tau_limit: ArrayLike = np.inf,
        tracking_time: ArrayLike = 0.1,
        compiled: bool = USE_KERNELS,
    ) -> None:
        """
        Args:
            kp, ki, kd: per-joint gains (vectors of length n, or diagonal matrices);
                n = len(kp). The paper's: diag(70,70,40,40,40,40), 0.5, 30.
            time_step: sample period t_s in s.
            anti_windup: "clamp" bounds |I| by integral_limit; "back_calculation" bleeds
                the integral while the output saturates (needs a finite tau_limit);
                "none" integrates freely.
            integral_limit: |I| bound in rad·s. Default: tau_limit / ki, i.e. the integral
                term alone never asks for more than the saturation (inf if either is).
            tau_limit: output saturation in N·m (scalar or per joint).
            tracking_time: T_t in s for back-calculation.
            compiled: compute the terms and the next integral with the kernel
                `kernels.pid_terms` (default); False runs the numpy reference.
        """
        super().__init__()
        self._compiled = bool(compiled)
        owner = type(self).__name__
        kp = as_vector(owner, "kp", kp, nonnegative=True)
        n = kp.size
        ki = as_vector(owner, "ki", ki, n, nonnegative=True)
        kd = as_vector(owner, "kd", kd, n, nonnegative=True)
        self._time_step = as_time_step(owner, time_step)
        self._anti_windup = as_choice(owner, "anti_windup", anti_windup, ANTI_WINDUP)
        tau_limit = as_vector(owner, "tau_limit", tau_limit, n, positive=True, allow_inf=True)
        if integral_limit is None:
            with np.errstate(divide="ignore"):
                integral_limit = np.where(ki > 0, tau_limit / np.where(ki > 0, ki, 1.0), np.inf)
        integral_limit = as_vector(
            owner, "integral_limit", integral_limit, n, positive=True, allow_inf=True
        )
        tracking_time = as_vector(owner, "tracking_time", tracking_time, n, positive=True)
        if self._anti_windup == "back_calculation" and not np.isfinite(tau_limit).all():
            raise AfpInputError(
                f"{owner}: anti_windup='back_calculation' needs a finite tau_limit on every "
                f"joint, got {tau_limit.tolist()}"
            )
        self._n = n

        self._q = self.DeclareVectorInputPort("q", n)
        self._v = self.DeclareVectorInputPort("v", n)
        self._q_d = self.DeclareVectorInputPort("q_d", n)
        self._v_d = self.DeclareVectorInputPort("v_d", n)

        for name, value in (
            ("kp", kp),
            ("ki", ki),
            ("kd", kd),
            ("integral_limit", integral_limit),
            ("tau_limit", tau_limit),
            ("tracking_time", tracking_time),
        ):
            self._declare_parameter(name, value)
        self._declare_parameter_cache()

        self._integral_index = self.DeclareDiscreteState(n)
        # One evaluation per step of (e, τ, τ_sat, I), shared by both outputs and the update.
        self._terms = self.DeclareCacheEntry(
            description="PID terms (e, tau, tau_sat, integral)",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](None), calc=self._calc_terms
            ),
        )
        self.DeclareVectorOutputPort(
            "tau_pid", n, self._calc_tau_pid, prerequisites_of_calc={self._terms.ticket()}
        )
        self.DeclareVectorOutputPort(
            "e_q", n, self._calc_e_q, prerequisites_of_calc={self._terms.ticket()}
        )
        # Unrestricted, not discrete, update: it runs in the same batch as the plant's step,
        # so both see the same sampled inputs and nothing is evaluated twice (docs/design.md §3.1).
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._time_step, 0.0, self._update)

    @property
    def num_joints(self) -> int:
        return self._n

    @property
    def time_step(self) -> float:
        return self._time_step

    @property
    def anti_windup(self) -> str:
        return self._anti_windup

    def _prepare_parameters(self, p) -> None:
        # Skip the clips that cannot bind (numpy calls cost ~1 µs each at this size).
        p.saturates = bool(np.isfinite(p.tau_limit).any())
        p.clamps = bool(np.isfinite(p.integral_limit).any())
        # 1 / (K_i T_t) of back-calculation; 0 where K_i = 0 (no integral term to unwind).
        ki_tt = p.ki * p.tracking_time
        p.back_calculation_gain = np.divide(1.0, ki_tt, out=np.zeros_like(ki_tt), where=ki_tt > 0)
        p.mode = {
            "clamp": kernels.PID_CLAMP,
            "back_calculation": kernels.PID_BACK_CALCULATION,
            "none": kernels.PID_NONE,
        }[self._anti_windup]

    def _calc_terms(self, context: Context, value) -> None:
        if not self._compiled:
            self._calc_terms_numpy(context, value)
            return
        p = self._params(context)
        n = self._n
        out = kernels.pid_terms(
            self._q_d.Eval(context),
            self._q.Eval(context),
            self._v_d.Eval(context),
            self._v.Eval(context),
            context.get_discrete_state(self._integral_index).get_value(),
            p.kp,
            p.ki,
            p.kd,
            p.tau_limit,
            p.integral_limit,
            p.back_calculation_gain,
            self._time_step,
            p.mode,
        )
        value.set_value((out[:n], out[n : 2 * n], out[2 * n : 3 * n], out[3 * n :], p))

    def _calc_terms_numpy(self, context: Context, value) -> None:
        """The numpy reference of the kernel; its last item is the integral of this sample
        (the update adds this sample's error and applies the anti-windup)."""
        p = self._params(context)
        integral = context.get_discrete_state(self._integral_index).get_value().copy()
        e = self._q_d.Eval(context) - self._q.Eval(context)
        tau = p.kp * e + p.ki * integral + p.kd * (self._v_d.Eval(context) - self._v.Eval(context))
        if p.saturates:
            tau_sat = np.minimum(np.maximum(tau, -p.tau_limit), p.tau_limit)
        else:
            tau_sat = tau
        value.set_value((e, tau, tau_sat, integral, p))

    def _calc_tau_pid(self, context: Context, output) -> None:
        output.SetFromVector(self._terms.Eval(context)[2])

    def _calc_e_q(self, context: Context, output) -> None:
        output.SetFromVector(self._terms.Eval(context)[0])

    def _update(self, context: Context, state: State) -> None:
        e, tau, tau_sat, integral, p = self._terms.Eval(context)
        if self._compiled:  # the kernel's last item is already the next integral
            state.get_mutable_discrete_state(self._integral_index).set_value(integral)
            return
        integral = integral + self._time_step * e
        if self._anti_windup == "clamp":
            if p.clamps:
                integral = np.minimum(np.maximum(integral, -p.integral_limit), p.integral_limit)
        elif self._anti_windup == "back_calculation":
            integral += self._time_step * p.back_calculation_gain * (tau_sat - tau)
        state.get_mutable_discrete_state(self._integral_index).set_value(integral)

    def get_integral(self, context: Context) -> np.ndarray:
        """∫e_q dt (rad·s) in `context` (this system's or the root's)."""
        own = self._own_context(context)
        return own.get_discrete_state(self._integral_index).get_value().copy()

    def set_integral(self, context: Context, integral: ArrayLike) -> None:
        """Writes ∫e_q dt (rad·s) into `context`, e.g. to reset it to zero."""
        own = self._own_context(context)
        value = as_vector(type(self).__name__, "integral", integral, self._n)
        own.SetDiscreteState(self._integral_index, value)
