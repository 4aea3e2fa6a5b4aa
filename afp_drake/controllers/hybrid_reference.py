"""The position branch's reference in contact: the desired joint state with its error
along the force-controlled directions removed (hybrid control, Raibert & Craig 1981).

Why: the mixer removes the position branch's torque along the contact normal
(τ = (I − S)τ_q + S τ_f). An integrator in that branch (the PID's ∫e_q, the NN's online
learning) that still sees the normal part of e_q winds up there, since nothing it does
along the normal is applied; when S(q) turns with the configuration, or when contact
ends, that stored torque leaks into the tangential directions. Selecting the *error* in
the task frame as well keeps both branches on their own subspace:

    e_x = J_C e_q,   e_q' = J_C⁻¹ (I − S_task) e_x,   q_d' = q + e_q'

and the same for velocities. Out of contact (selection disabled) q_d' = q_d.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Context, ValueProducer

import afp_drake.controllers.kernels as kernels
from afp_drake.controllers._common import (
    USE_KERNELS,
    ArrayLike,
    ParameterizedSystem,
    as_selection,
    as_vector,
)
from afp_drake.controllers.selection_mixer import DEFAULT_S_TASK, damped_solve


class HybridPositionReference(ParameterizedSystem):
    """q_d, v_d with the force-controlled task directions of the error removed.

    Input ports:
        q_d, v_d (n): desired joint positions (rad) and velocities (rad/s).
        q, v (n): measured.
        J_C (6·n, row-major 6 × n): contact-frame Jacobian in the task frame, rows
            [v_t, v_b, v_n, ω_t, ω_b, ω_n] (as for SelectionMixer).
        selection_enabled (1, optional): select while > 0.5 (in contact); unconnected
            means enabled.
    Output ports:
        q_d_hybrid, v_d_hybrid (n): the position branch's reference.
    Numeric parameters:
        S_task (6, 0/1): the force-controlled task directions (default the normal).
        damping (1): μ of the damped least-squares solve near singularities.
    No state; direct feedthrough (all inputs are sampled or sources).
    """

    def __init__(
        self,
        n: int = 6,
        S_task: ArrayLike = DEFAULT_S_TASK,
        damping: float = 0.01,
        compiled: bool = USE_KERNELS,
    ) -> None:
        """compiled: compute with the kernel `kernels.hybrid_reference` (default); False
        runs the numpy reference `_selected_numpy`."""
        super().__init__()
        self._compiled = bool(compiled)
        owner = type(self).__name__
        self._n = int(n)
        self._q_d = self.DeclareVectorInputPort("q_d", n)
        self._v_d = self.DeclareVectorInputPort("v_d", n)
        self._q = self.DeclareVectorInputPort("q", n)
        self._v = self.DeclareVectorInputPort("v", n)
        self._J = self.DeclareVectorInputPort("J_C", 6 * n)
        self._enabled = self.DeclareVectorInputPort("selection_enabled", 1)
        self._declare_parameter("S_task", as_selection(owner, "S_task", S_task, 6))
        self._declare_parameter(
            "damping", as_vector(owner, "damping", damping, 1, nonnegative=True)
        )
        self._declare_parameter_cache()
        self._out = self.DeclareCacheEntry(
            description="hybrid reference",
            value_producer=ValueProducer(allocate=lambda: Value[object](None), calc=self._calc),
        )
        ticket = {self._out.ticket()}
        self.DeclareVectorOutputPort(
            "q_d_hybrid",
            n,
            lambda c, o: o.SetFromVector(self._out.Eval(c)[0]),
            prerequisites_of_calc=ticket,
        )
        self.DeclareVectorOutputPort(
            "v_d_hybrid",
            n,
            lambda c, o: o.SetFromVector(self._out.Eval(c)[1]),
            prerequisites_of_calc=ticket,
        )

    def _prepare_parameters(self, p) -> None:
        p.keep = 1.0 - p.S_task  # the position-controlled task directions
        p.mu_sq_eye = float(p.damping[0]) ** 2 * np.eye(self._n)
        p.mu_sq = float(p.damping[0]) ** 2

    def _calc(self, context: Context, value) -> None:
        q_d = self._q_d.Eval(context)
        v_d = self._v_d.Eval(context)
        if self._enabled.HasValue(context) and self._enabled.Eval(context)[0] <= 0.5:
            value.set_value((q_d, v_d))
            return
        p = self._params(context)
        q = self._q.Eval(context)
        v = self._v.Eval(context)
        J = self._J.Eval(context).reshape(6, self._n)
        if self._compiled:
            out, ok = kernels.hybrid_reference(q_d, v_d, q, v, J, p.keep, p.mu_sq)
            if ok:
                value.set_value((out[: self._n], out[self._n :]))
                return
            # not positive definite (μ = 0 at a singularity): the reference's least squares
        value.set_value(self._selected_numpy(q_d, v_d, q, v, J, p))

    @staticmethod
    def _selected_numpy(q_d, v_d, q, v, J, p) -> tuple[np.ndarray, np.ndarray]:
        """The numpy reference of the kernel (damped_solve falls back to least squares)."""
        E = np.column_stack([q_d - q, v_d - v])
        ex = J @ E  # task-frame errors (position, velocity)
        ex *= p.keep[:, None]
        # e_q' = (JᵀJ + μ² I)⁻¹ Jᵀ e_x' (damped least squares; = J⁻¹ e_x' away from singularities)
        e = damped_solve(J.T, p.mu_sq_eye, J.T @ ex)
        return q + e[:, 0], v + e[:, 1]
