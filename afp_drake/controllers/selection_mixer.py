"""Selection-matrix mixing of the position and force branches, then torque saturation
(paper eq. 12; docs/design.md §3 "Selection-matrix mixer")."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Context, ValueProducer
from scipy.linalg import lapack

import afp_drake.controllers.kernels as kernels
from afp_drake.controllers._common import (
    USE_KERNELS,
    ArrayLike,
    ParameterizedSystem,
    as_choice,
    as_selection,
    as_time_step,
    as_vector,
)
from afp_drake.errors import AfpInputError

MODES = ("task", "joint")
#: Task-frame axes, rows of J_C and entries of S_task: translation first, then rotation.
TASK_AXES = ("v_t", "v_b", "v_n", "w_t", "w_b", "w_n")
NORMAL_AXIS = 2
#: LWA 4P effort limits (N·m), docs/design.md §2.
LWA4P_EFFORT_LIMITS = (64.0, 64.0, 64.0, 64.0, 19.0, 19.0)
DEFAULT_S_TASK = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


def _fade(tau: float) -> float:
    """1 → 0 over τ ∈ [0, 1], quintic (zero slope and curvature at both ends)."""
    tau = min(max(tau, 0.0), 1.0)
    return 1.0 - tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)


def damped_solve(J_C: np.ndarray, damping_sq_eye: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """(J_C J_Cᵀ + μ² I)^{-1} rhs (given J_Cᵀ: (J_Cᵀ J_C + μ² I)^{-1} rhs), by one
    Cholesky solve (LAPACK dposv, ~1 µs; numpy's solve costs 4 µs and pinv 20 µs at this
    size). Falls back to least squares when μ = 0 and J_C is singular (the
    matrix is then not positive definite)."""
    A = J_C @ J_C.T + damping_sq_eye
    _, solution, info = lapack.dposv(A, rhs)
    if info != 0:
        solution = np.linalg.lstsq(A, rhs, rcond=None)[0]
    return solution


def selection_projector(
    J_C: np.ndarray, S_task: ArrayLike = DEFAULT_S_TASK, damping: float = 0.01
) -> np.ndarray:
    """The joint-space selection matrix S_joint(q) of the task mode, (n × n).

    docs/design.md §3: S_joint = J_Cᵀ S_task J_C^{+ᵀ}. With J_sel the rows of J_C that
    S_task selects and R the same rows of the damped pseudo-inverse transpose
    (J_C J_Cᵀ + μ² I)^{-1} J_C, this function returns

        S_joint = J_selᵀ (R J_selᵀ)^{-1} R

    For μ = 0 and an invertible J_C, R J_selᵀ = I and this is exactly that formula.
    For μ > 0 the factor (R J_selᵀ)^{-1} (close to I away from singularities) keeps S_joint
    an exact projector, S² = S, whose range is the torques J_selᵀ λ that produce a wrench
    only along the selected axes, so a force command J_Cᵀ [0, 0, f, 0, 0, 0] passes
    through unchanged and (I − S) S = 0 holds near singularities too.

    Args:
        J_C: (6 × n) contact-frame Jacobian in the task frame, rows TASK_AXES.
        S_task: 6 diagonal entries 0/1 (or a diagonal matrix), default diag(0,0,1,0,0,0).
        damping: μ of the damped pseudo-inverse, in the units of J_C's entries.
    """
    J_C = np.asarray(J_C, dtype=float)
    if J_C.ndim != 2 or J_C.shape[0] != 6:
        raise AfpInputError(f"selection_projector: J_C must be 6 x n, got shape {J_C.shape}")
    S_task = as_selection("selection_projector", "S_task", S_task, 6)
    selected = np.flatnonzero(S_task)
    n = J_C.shape[1]
    if selected.size == 0:
        return np.zeros((n, n))
    # One solve gives A^{-1} J_C (whose selected rows are R, A being symmetric) and A^{-1} E.
    E = np.eye(6)[:, selected]
    solution = damped_solve(J_C, float(damping) ** 2 * np.eye(6), np.hstack([J_C, E]))
    R = solution[selected, :n]
    J_sel = J_C[selected]
    M = R @ J_sel.T  # = I − μ² (A^{-1})_sel,sel
    return J_sel.T @ np.linalg.lstsq(M, R, rcond=None)[0]


class SelectionMixer(ParameterizedSystem):
    """Hybrid mixing τ = (I − S) τ_q + S τ_f (paper eq. 12), then saturation at the limits.

    Mode "task" (default, docs/design.md §3): the force branch acts along the contact normal,
    τ_f = J_Cᵀ [0, 0, u_f, 0, 0, 0], and S = S_joint(q) = `selection_projector(J_C, S_task,
    damping)`, recomputed every sample from the J_C input. Computed without forming S:
    τ = τ_q + J_selᵀ (R J_selᵀ)^{-1} R (τ_f − τ_q), one 6 × 6 Cholesky solve per sample.

    Mode "joint" (paper-literal): S = diag(joint_selection), constant 0/1 over joints, and
    u_f is already a torque per joint (ForcePi with 6 channels, K_pf's diagonal).

    Handover (bumpless transfer), both ways, over `handover_time` (quintic fade w(t),
    1 → 0):
    * selection off (contact ends, a planned lift-off): the torque the mix applied beyond
      τ_q at the last selected sample, Δ, keeps being added and fades out, τ = τ_q + w Δ,
      instead of stepping to τ_q. Without it the position branch's torque along the
      normal, which the mix discarded while in contact (the position nets keep there what
      they learned on the approach, ~18 N at the roller), reaches the plant in one sample
      and presses the roller into the part as it lifts;
    * selection on (contact detected): τ = τ_mix + w (τ_q − τ_mix)|first sample, so the
      force branch's command (its P term alone is K_pf·(f_d − f), up to 40 N at a touch)
      takes over gradually from what the position branch applied.
    handover_time = 0 is the paper's switch.

    Direct feedthrough of every input; the handover's state (selected at the last sample,
    time of the last switch, the torque fading out since, the last applied τ − τ_q) is
    updated every `time_step`.

    Input ports:
        tau_q (n, N·m): position branch τ_pid + τ_nn_q.
        u_f: force branch; task mode (1, N): the force along the normal, τ_pi + τ_nn_f;
            joint mode (n, N·m).
        J_C (task mode only, 6·n, row-major 6 × n): Jacobian of the roller contact frame
            expressed in the task frame, rows [v_t, v_b, v_n, ω_t, ω_b, ω_n] (m/rad for the
            translational rows, 1 for the rotational ones).
        tau_feedforward (n, N·m, optional): added after mixing and before saturation, in
            every direction (e.g. gravity compensation g(q)); unconnected means zero.
        selection_enabled (1, optional): S is used while > 0.5 and replaced by 0 (pure
            position control) otherwise, e.g. the contact state, so that in free motion
            the force command does not drive the tool; unconnected means enabled.
    Output ports:
        tau (n, N·m): saturated at ±effort_limits, for the plant's actuation input.
        tau_unsaturated (n, N·m): the mix before saturation.
        saturated_joints (1): number of joints clipped this sample.
    Numeric parameters:
        effort_limits (n, N·m); task mode: S_task (6, 0/1), damping (1, units of J_C);
        joint mode: joint_selection (n, 0/1); handover_time (1, s).
    """

    def __init__(
        self,
        mode: str = "task",
        effort_limits: ArrayLike = LWA4P_EFFORT_LIMITS,
        S_task: ArrayLike = DEFAULT_S_TASK,
        joint_selection: ArrayLike | None = None,
        damping: float = 0.01,
        handover_time: float = 0.0,
        time_step: float = 1e-3,
        compiled: bool = USE_KERNELS,
    ) -> None:
        """
        Args:
            mode: "task" or "joint".
            effort_limits: |τ| limits per joint (N·m); n = len(effort_limits). Default LWA 4P.
            S_task: task mode: the 6 diagonal entries (or a diagonal matrix) of S_task.
            joint_selection: joint mode: the n diagonal entries (0/1) of S; required there.
            damping: task mode: μ of the damped pseudo-inverse.
            handover_time: s over which the selected torque fades out after the selection
                is switched off (0: a step, the paper's switch).
            time_step: period of the handover's state update, s.
            compiled: task mode with one selected axis (the default S_task): mix with the
                compiled kernel `kernels.selection_mix` (default); False, or any other
                selection, runs the numpy reference `_calc_mix_numpy`.
        """
        super().__init__()
        owner = type(self).__name__
        self._mode = as_choice(owner, "mode", mode, MODES)
        self._compiled = bool(compiled)
        effort_limits = as_vector(owner, "effort_limits", effort_limits, positive=True)
        n = effort_limits.size
        self._n = n
        self._tau_q = self.DeclareVectorInputPort("tau_q", n)
        self._declare_parameter("effort_limits", effort_limits)
        if self._mode == "task":
            self._declare_parameter("S_task", as_selection(owner, "S_task", S_task, 6))
            self._declare_parameter(
                "damping", as_vector(owner, "damping", damping, 1, nonnegative=True)
            )
            self._u_f = self.DeclareVectorInputPort("u_f", 1)
            self._J_C = self.DeclareVectorInputPort("J_C", 6 * n)
        else:
            if joint_selection is None:
                raise AfpInputError(
                    f"{owner}: mode='joint' needs joint_selection ({n} entries of 0 or 1)"
                )
            self._declare_parameter(
                "joint_selection", as_selection(owner, "joint_selection", joint_selection, n)
            )
            self._u_f = self.DeclareVectorInputPort("u_f", n)
        self._tau_ff = self.DeclareVectorInputPort("tau_feedforward", n)
        self._enabled = self.DeclareVectorInputPort("selection_enabled", 1)
        self._declare_parameter(
            "handover_time",
            as_vector(owner, "handover_time", handover_time, 1, nonnegative=True),
        )
        self._declare_parameter_cache()
        # [selected at the last sample (0/1), time of the last switch (−1: none),
        #  torque fading out since (n), applied τ − τ_q at the last sample (n)]
        initial = np.zeros(2 + 2 * n)
        initial[1] = -1.0
        self._handover_index = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            as_time_step(owner, time_step), 0.0, self._update_handover
        )

        self._mix = self.DeclareCacheEntry(
            description="mixed torques (tau, tau_unsaturated, saturated_joints)",
            value_producer=ValueProducer(allocate=lambda: Value[object](None), calc=self._calc_mix),
        )
        ticket = {self._mix.ticket()}
        self.DeclareVectorOutputPort("tau", n, self._calc_tau, prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "tau_unsaturated", n, self._calc_tau_unsaturated, prerequisites_of_calc=ticket
        )
        self.DeclareVectorOutputPort(
            "saturated_joints", 1, self._calc_saturated_joints, prerequisites_of_calc=ticket
        )

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def num_joints(self) -> int:
        return self._n

    def _prepare_parameters(self, p) -> None:
        if self._mode == "task":
            p.selected = np.flatnonzero(p.S_task)
            p.damping_value = float(p.damping[0])
            p.damping_sq = p.damping_value**2
            p.damping_sq_eye = p.damping_sq * np.eye(6)
            p.single_axis = int(p.selected[0]) if p.selected.size == 1 else None
            p.rhs_template = np.hstack([np.zeros((6, 1)), np.eye(6)[:, p.selected]])
            p.identity_sel = np.eye(p.selected.size)
            p.use_kernel = self._compiled and p.single_axis is not None
        else:
            p.use_kernel = False
        p.handover_value = float(p.handover_time[0])
        p.zeros = np.zeros(self._n)

    def _calc_mix(self, context: Context, value) -> None:
        p = self._params(context)
        if not p.use_kernel:
            self._calc_mix_numpy(context, value)
            return
        n = self._n
        tau_q = self._tau_q.Eval(context)
        selected = not (self._enabled.HasValue(context) and self._enabled.Eval(context)[0] <= 0.5)
        out, ok = kernels.selection_mix(
            tau_q,
            self._u_f.Eval(context)[0],
            self._J_C.Eval(context).reshape(6, n),
            p.single_axis,
            p.damping_sq,
            selected,
            self._tau_ff.Eval(context) if self._tau_ff.HasValue(context) else p.zeros,
            p.effort_limits,
            context.get_discrete_state(self._handover_index).get_value(),
            context.get_time(),
            p.handover_value,
        )
        if not ok:  # J_C J_Cᵀ + μ²I not positive definite (μ = 0 at a singularity)
            self._calc_mix_numpy(context, value)
            return
        entry = out[3 * n : 4 * n] if out[4 * n] > 0.5 else None
        value.set_value((out[:n], out[n : 2 * n], (selected, out[2 * n : 3 * n], entry)))

    def _calc_mix_numpy(self, context: Context, value) -> None:
        """The mix in numpy: the reference of the compiled kernel, and every other mode."""
        p = self._params(context)
        tau_q = self._tau_q.Eval(context)
        u_f = self._u_f.Eval(context)
        selected = True
        if self._enabled.HasValue(context) and self._enabled.Eval(context)[0] <= 0.5:
            selected = False
            tau = tau_q.copy()
        elif self._mode == "task":
            J_C = self._J_C.Eval(context).reshape(6, self._n)
            tau_f = u_f[0] * J_C[NORMAL_AXIS]  # J_C^T [0, 0, u_f, 0, 0, 0]
            if p.selected.size:
                # S (τ_f − τ_q) = J_selᵀ M^{-1} R (τ_f − τ_q) with R z = (A^{-1} J_C z)_sel and
                # M = I − μ² (A^{-1})_sel,sel: one solve with right-hand sides [J_C z | E].
                rhs = p.rhs_template.copy()
                rhs[:, 0] = J_C @ (tau_f - tau_q)
                solution = damped_solve(J_C, p.damping_sq_eye, rhs)
                if p.single_axis is not None:  # the default S_task: the normal only
                    i = p.single_axis
                    coefficient = solution[i, 0] / (1.0 - p.damping_sq * solution[i, 1])
                    tau = tau_q + coefficient * J_C[i]
                else:
                    M = p.identity_sel - p.damping_sq * solution[p.selected, 1:]
                    coefficient = np.linalg.lstsq(M, solution[p.selected, 0], rcond=None)[0]
                    tau = tau_q + J_C[p.selected].T @ coefficient
            else:
                tau = tau_q.copy()
        else:
            tau = tau_q + p.joint_selection * (u_f - tau_q)
        entry = None  # τ_q − τ_mix at the first selected sample
        T = float(p.handover_time[0])
        if T > 0:
            n = self._n
            h = context.get_discrete_state(self._handover_index).get_value()
            was_selected = h[0] > 0.5
            if selected and not was_selected:
                entry = tau_q - tau
                tau = tau_q.copy()
            elif selected != was_selected:  # the first sample without the selection
                tau = tau_q + h[2 + n :]
            elif h[1] >= 0:
                w = _fade((context.get_time() - h[1]) / T)
                if w > 0:
                    tau = tau + w * h[2 : 2 + n]
        handover = (selected, tau - tau_q, entry)
        if self._tau_ff.HasValue(context):
            tau = tau + self._tau_ff.Eval(context)
        limits = p.effort_limits
        tau_sat = np.minimum(np.maximum(tau, -limits), limits)
        value.set_value((tau_sat, tau, handover))

    def _update_handover(self, context: Context, state) -> None:
        if float(self._params(context).handover_time[0]) <= 0:
            return
        n = self._n
        h = context.get_discrete_state(self._handover_index).get_value().copy()
        selected, applied, entry = self._mix.Eval(context)[2]
        if selected and entry is not None:  # the selection started: fade τ_q − τ_mix out
            h[1], h[2 : 2 + n] = context.get_time(), entry
        elif not selected and h[0] > 0.5:  # it ended: fade the last applied extra out
            h[1], h[2 : 2 + n] = context.get_time(), h[2 + n :]
        h[0] = 1.0 if selected else 0.0
        h[2 + n :] = applied
        state.get_mutable_discrete_state(self._handover_index).set_value(h)

    def _calc_tau(self, context: Context, output) -> None:
        output.SetFromVector(self._mix.Eval(context)[0])

    def _calc_tau_unsaturated(self, context: Context, output) -> None:
        output.SetFromVector(self._mix.Eval(context)[1])

    def _calc_saturated_joints(self, context: Context, output) -> None:
        tau_sat, tau, _ = self._mix.Eval(context)
        output.SetAtIndex(0, float(np.count_nonzero(tau_sat != tau)))
