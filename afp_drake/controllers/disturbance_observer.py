"""Generalized-momentum disturbance observer (docs/design.md §3.13): the joint-side
disturbance torque (friction, a damping the model does not know) estimated from the
encoders, the drives' torque and the F/T reading, and cancelled; beside the paper's blocks,
off by default (`controller.disturbance_observer`)."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces
from pydrake.systems.framework import BasicVector, Context, State

from afp_drake.controllers._common import (
    ArrayLike,
    ParameterizedSystem,
    as_time_step,
    as_vector,
    joint_damping,
)
from afp_drake.errors import AfpInputError

_ORIGIN = np.zeros(3)  # S's origin, the wrench's point
_STARTED = np.ones(1)


class DisturbanceObserver(ParameterizedSystem):
    """The momentum observer of De Luca et al. in its sampled form, on the controller's
    model of arm + head (M, C, τ_g, the joints' nominal viscous damping D):

        p = M(q) v,  ṗ = τ + C(q, v)ᵀv + τ_g(q) − D v + τ_ext + τ_dist,
        r = K_O (p(t) − p(0) − ∫ (τ + Cᵀv + τ_g − D v + τ_ext + r) dt)

    so that ṙ = K_O (τ_dist − r): r is τ_dist through a first-order low-pass of bandwidth
    K_O (rad/s) per joint. Sampled at t_s with the plant's discrete step (M, C and τ_g at
    the step's start q_{k−1}, v_{k−1}; the damping implicit at v_k) the momentum balance
    over one step is M(q_{k−1})(v_k − v_{k−1}) = t_s (τ_{k−1} − C v_{k−1} + τ_g − D v_k
    + τ_ext + τ_dist), and the observer is exactly

        d_k = M(q_{k−1})(v_k − v_{k−1})/t_s + C(q_{k−1}, v_{k−1})v_{k−1} − τ_g(q_{k−1})
              + D v_k − τ_{k−1} − J_S(q_{k−1})ᵀ w_W
        r_k = r_{k−1} + a (d_k − r_{k−1}),   a = 1 − exp(−K_O t_s)

    With a constant τ_dist from rest, r_k = τ_dist (1 − (1 − a)^k).

    τ_ext is the contact wrench the F/T sensor reads (its `wrench_W`: force on the tool and
    moment about S, in W), mapped to the joints through the sensor frame's Jacobian: the
    observer then estimates what acts on the arm's side of the sensor, not the
    compaction force the force loop controls. The arm is then driven with −r
    (`tau_comp`, scaled by the parameter `gain`, 0–1).

    Input ports:
        q (n, rad), v (n, rad/s): the encoders.
        tau (n, N·m): the drives' torque command (the mixer's saturated τ).
        wrench_W (6): the F/T sensor's contact wrench [F (N); M (N·m) about S], in W.
        tau_model (n, N·m, optional): the share of τ that cancels a modelled disturbance
            (the friction feed-forward): left out of τ, so that r estimates what that
            model misses (τ_dist + tau_model) and tau_model − r cancels the disturbance
            once, the model's share unfiltered. Unconnected: zero.
    Output ports (from the state only: no direct feedthrough):
        tau_dist (n, N·m): the estimate r.
        tau_comp (n, N·m): −gain · r, to add to the drives' torque.
    State (discrete): r (n), q_{k−1} (n), v_{k−1} (n), τ_{k−1} (n), started (1).
    Numeric parameters: bandwidth K_O (n, rad/s), gain (1).
    """

    def __init__(
        self,
        model: MultibodyPlant,
        sensor_frame,
        bandwidth: ArrayLike = 30.0,
        time_step: float = 1e-3,
        gain: float = 1.0,
    ) -> None:
        """
        Args:
            model: the controller's model of arm + head (finalized; its velocities in the
                plant's order). Its joints' damping is the nominal D.
            sensor_frame: the F/T sensor frame S of `model` (the moments' point).
            bandwidth: K_O per joint (or one value), rad/s, with K_O t_s ≤ 1.
            gain: the share of r cancelled, 0–1.
        """
        super().__init__()
        owner = type(self).__name__
        n = model.num_velocities()
        self._n = n
        self._time_step = as_time_step(owner, time_step)
        bandwidth = as_vector(owner, "bandwidth", bandwidth, n, positive=True)
        if (bandwidth * self._time_step > 1.0).any():
            raise AfpInputError(
                f"{owner}: bandwidth = {bandwidth.tolist()} rad/s is above 1/t_s = "
                f"{1.0 / self._time_step:g} rad/s; the sampled observer needs K_O t_s ≤ 1"
            )
        gain = as_vector(owner, "gain", gain, 1, nonnegative=True)
        if gain[0] > 1.0:
            raise AfpInputError(f"{owner}: gain = {gain[0]} must be in [0, 1]")
        self._model = model
        self._model_context = model.CreateDefaultContext()
        self._frame_S = sensor_frame
        self._damping = joint_damping(model)
        self._no_forces = MultibodyForces(model)
        self._world = model.world_frame()

        self._q = self.DeclareVectorInputPort("q", n)
        self._v = self.DeclareVectorInputPort("v", n)
        self._tau = self.DeclareVectorInputPort("tau", n)
        self._wrench = self.DeclareVectorInputPort("wrench_W", 6)
        self._tau_model = self.DeclareVectorInputPort("tau_model", n)
        self._declare_parameter("bandwidth", bandwidth)
        self._declare_parameter("gain", gain)
        self._declare_parameter_cache()
        self._state = self.DeclareDiscreteState(4 * n + 1)
        ticket = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort(
            "tau_dist", n, self._calc_tau_dist, prerequisites_of_calc=ticket
        )
        self.DeclareVectorOutputPort(
            "tau_comp",
            n,
            self._calc_tau_comp,
            prerequisites_of_calc=ticket | {self.all_parameters_ticket()},
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._time_step, 0.0, self._update)

    @property
    def damping(self) -> np.ndarray:
        """The nominal viscous damping D the model carries, N·m·s/rad per joint."""
        return self._damping.copy()

    def _prepare_parameters(self, p) -> None:
        p.a = 1.0 - np.exp(-p.bandwidth * self._time_step)

    def residual(self, q_prev, v_prev, v, tau_prev, wrench_W) -> np.ndarray:
        """d_k: the disturbance torque one step implies (before the low-pass)."""
        return self._residual(np.concatenate([q_prev, v_prev]), v, tau_prev, wrench_W)

    def _residual(self, x_prev, v, tau_prev, wrench_W) -> np.ndarray:
        """`residual` with [q_{k−1}; v_{k−1}] in one vector (as the state holds them)."""
        model, ctx, n = self._model, self._model_context, self._n
        model.SetPositionsAndVelocities(ctx, x_prev)
        # M(q)(v_k − v_{k−1})/t_s + C(q, v)v: Drake's inverse dynamics with no applied
        # force (gravity is not in it: τ_g is subtracted below).
        inertial = model.CalcInverseDynamics(
            ctx, (v - x_prev[n:]) / self._time_step, self._no_forces
        )
        J = model.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, self._frame_S, _ORIGIN, self._world, self._world
        )
        # Spatial velocity rows are [ω; v]; the wrench is [F; M about S].
        tau_ext = J.T @ np.concatenate([wrench_W[3:], wrench_W[:3]])
        return (
            inertial
            - model.CalcGravityGeneralizedForces(ctx)
            + self._damping * v
            - tau_prev
            - tau_ext
        )

    def _update(self, context: Context, state: State) -> None:
        n = self._n
        x = context.get_discrete_state(self._state).get_value()
        v = self._v.Eval(context)
        tau = self._tau.Eval(context)
        if self._tau_model.HasValue(context):
            tau = tau - self._tau_model.Eval(context)
        r = x[:n]
        if x[4 * n] > 0.5:
            d = self._residual(x[n : 3 * n], v, x[3 * n : 4 * n], self._wrench.Eval(context))
            r = r + self._params(context).a * (d - r)
        state.get_mutable_discrete_state(self._state).set_value(
            np.concatenate([r, self._q.Eval(context), v, tau, _STARTED])
        )

    def _calc_tau_dist(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[: self._n])

    def _calc_tau_comp(self, context: Context, output: BasicVector) -> None:
        r = context.get_discrete_state(self._state).get_value()[: self._n]
        output.SetFromVector(-self._params(context).gain[0] * r)
