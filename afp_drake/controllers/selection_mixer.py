"""Selection-matrix mixing of the position and force branches, then torque saturation
(paper eq. 12; SPEC §3 "Selection-matrix mixer")."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Context, ValueProducer

from afp_drake.controllers._common import (
    ArrayLike,
    ParameterizedSystem,
    as_choice,
    as_selection,
    as_vector,
)
from afp_drake.errors import AfpInputError

MODES = ("task", "joint")
#: Task-frame axes, rows of J_C and entries of S_task: translation first, then rotation.
TASK_AXES = ("v_t", "v_b", "v_n", "w_t", "w_b", "w_n")
NORMAL_AXIS = 2
#: LWA 4P effort limits (N·m), SPEC §2 / lwa4p-parameters.md.
LWA4P_EFFORT_LIMITS = (64.0, 64.0, 64.0, 64.0, 19.0, 19.0)
DEFAULT_S_TASK = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


def _selected_rows(J_C: np.ndarray, selected: np.ndarray, damping: float):
    """(J_sel, M^{-1} R) of the projector S_joint = J_selᵀ M^{-1} R (see selection_projector)."""
    A = J_C @ J_C.T
    A.flat[:: A.shape[0] + 1] += damping * damping
    # Rows `selected` of the damped (J J^T + μ² I)^{-1} J; A is symmetric.
    R = np.linalg.solve(A, np.eye(A.shape[0])[:, selected]).T @ J_C
    J_sel = J_C[selected]
    M = R @ J_sel.T
    try:
        return J_sel, np.linalg.solve(M, R)
    except np.linalg.LinAlgError:  # a selected task direction the arm cannot act on
        return J_sel, np.linalg.pinv(M) @ R


def selection_projector(
    J_C: np.ndarray, S_task: ArrayLike = DEFAULT_S_TASK, damping: float = 0.01
) -> np.ndarray:
    """The joint-space selection matrix S_joint(q) of the task mode (SPEC §3), (n × n).

    SPEC: S_joint = J_Cᵀ S_task J_C^{+ᵀ}. With J_sel the rows of J_C that S_task selects
    and R the same rows of the damped pseudo-inverse transpose (J_C J_Cᵀ + μ² I)^{-1} J_C,
    this function returns

        S_joint = J_selᵀ (R J_selᵀ)^{-1} R

    For μ = 0 and an invertible J_C, R J_selᵀ = I and this is exactly the SPEC formula.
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
    if selected.size == 0:
        return np.zeros((J_C.shape[1], J_C.shape[1]))
    J_sel, MinvR = _selected_rows(J_C, selected, float(damping))
    return J_sel.T @ MinvR


class SelectionMixer(ParameterizedSystem):
    """Hybrid mixing τ = (I − S) τ_q + S τ_f (paper eq. 12), then saturation at the limits.

    Mode "task" (default, SPEC §3 Decision): the force branch acts along the contact normal,
    τ_f = J_Cᵀ [0, 0, u_f, 0, 0, 0], and S = S_joint(q) = `selection_projector(J_C, S_task,
    damping)`, recomputed every sample from the J_C input. Computed without forming S:
    τ = τ_q + J_selᵀ (R J_selᵀ)^{-1} R (τ_f − τ_q), one 6 × 6 solve per sample.

    Mode "joint" (paper-literal): S = diag(joint_selection), constant 0/1 over joints, and
    u_f is already a torque per joint (ForcePi with 6 channels, K_pf's diagonal).

    Direct feedthrough of every input (no state, no update event).

    Input ports:
        tau_q (n, N·m): position branch τ_pid + τ_nn_q.
        u_f: force branch; task mode (1, N): the force along the normal, τ_pi + τ_nn_f;
            joint mode (n, N·m).
        J_C (task mode only, 6·n, row-major 6 × n): Jacobian of the roller contact frame
            expressed in the task frame, rows [v_t, v_b, v_n, ω_t, ω_b, ω_n] (m/rad for the
            translational rows, 1 for the rotational ones).
    Output ports:
        tau (n, N·m): saturated at ±effort_limits, for the plant's actuation input.
        tau_unsaturated (n, N·m): the mix before saturation.
        saturated_joints (1): number of joints clipped this sample.
    Numeric parameters:
        effort_limits (n, N·m); task mode: S_task (6, 0/1), damping (1, units of J_C);
        joint mode: joint_selection (n, 0/1).
    """

    def __init__(
        self,
        mode: str = "task",
        effort_limits: ArrayLike = LWA4P_EFFORT_LIMITS,
        S_task: ArrayLike = DEFAULT_S_TASK,
        joint_selection: ArrayLike | None = None,
        damping: float = 0.01,
    ) -> None:
        """
        Args:
            mode: "task" or "joint".
            effort_limits: |τ| limits per joint (N·m); n = len(effort_limits). Default LWA 4P.
            S_task: task mode: the 6 diagonal entries (or a diagonal matrix) of S_task.
            joint_selection: joint mode: the n diagonal entries (0/1) of S; required there.
            damping: task mode: μ of the damped pseudo-inverse.
        """
        super().__init__()
        owner = type(self).__name__
        self._mode = as_choice(owner, "mode", mode, MODES)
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
        self._declare_parameter_cache()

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

    def _calc_mix(self, context: Context, value) -> None:
        p = self._params(context)
        tau_q = self._tau_q.Eval(context)
        u_f = self._u_f.Eval(context)
        if self._mode == "task":
            J_C = self._J_C.Eval(context).reshape(6, self._n)
            tau_f = u_f[0] * J_C[NORMAL_AXIS]  # J_C^T [0, 0, u_f, 0, 0, 0]
            if p.selected.size:
                J_sel, MinvR = _selected_rows(J_C, p.selected, p.damping_value)
                tau = tau_q + J_sel.T @ (MinvR @ (tau_f - tau_q))
            else:
                tau = tau_q.copy()
        else:
            tau = tau_q + p.joint_selection * (u_f - tau_q)
        limits = p.effort_limits
        tau_sat = np.minimum(np.maximum(tau, -limits), limits)
        value.set_value((tau_sat, tau, float(np.count_nonzero(tau_sat != tau))))

    def _calc_tau(self, context: Context, output) -> None:
        output.SetFromVector(self._mix.Eval(context)[0])

    def _calc_tau_unsaturated(self, context: Context, output) -> None:
        output.SetFromVector(self._mix.Eval(context)[1])

    def _calc_saturated_joints(self, context: Context, output) -> None:
        output.SetAtIndex(0, self._mix.Eval(context)[2])
