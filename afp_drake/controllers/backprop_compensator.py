"""Online neural compensator: one 9-3-1 net per channel, learning at every sample (paper
§3.2–3.4; SPEC §3 "NN compensator"). The network and the update laws themselves are in
neural_net.py.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Context, State, ValueProducer

from afp_drake.controllers import neural_net as nn
from afp_drake.controllers._common import (
    ArrayLike,
    ParameterizedSystem,
    as_choice,
    as_time_step,
    as_vector,
)
from afp_drake.errors import AfpInputError

UPDATE_RULES = ("backprop", "lyapunov")

# Rows of the "signals" state group, each holding one value per channel.
_X_D_PREV, _X_PREV, _U_C_PREV, _U_PREV, _U_PREV2, _PLANT_SIGN, _DIVERGED, _PRIMED = range(8)
_N_SIGNAL_ROWS = 8
#: |u(t−ts) − u(t−2ts)| below which the plant-sign estimate keeps its last value.
_MIN_DELTA_U = 1e-9


class BackpropCompensator(ParameterizedSystem):
    """Neural compensation τ_nn added to a PID or PI command, learning online.

    One 9-3-1 network per channel (n channels: 6 joints for the position nets, 1 or 6 for
    the force nets), inputs (SPEC §3; paper §3.2, Figure 5)

        x = [x_d(t), x_d(t−t_s), x(t), x(t−t_s), u_c(t), u_c(t−t_s), u(t−t_s), u(t−2t_s), e(t)]

    multiplied element-wise by `input_scale`, with e = x_d − x and u = u_c + τ_nn the
    composite command (τ_q or τ_f). The delayed values are state, so the loop is causal.

    Timing. At each sample t_k the output τ_nn(t_k) is a forward pass with the current
    inputs and weights (direct feedthrough of x_d, x, u_c; no algebraic loop with a plant
    whose outputs are sampled). The periodic unrestricted update at t_k then reuses that
    same forward pass (a cache entry: it is not computed twice) to take one learning step
    on e(t_k) and shifts the delayed signals. Under the local model e = e_0 − ĝ·u, the
    backprop step is exactly ΔW = −α ∂(½e²)/∂W at the weights that produced τ_nn(t_k).

    Plant sign ĝ = −∂e/∂u (SPEC §3): held at `plant_sign` (default +1), or, with
    estimate_plant_sign = 1, sign((e(t−t_s) − e(t)) (u(t−t_s) − u(t−2t_s))), keeping the last
    estimate when u did not change.

    Guard. A channel whose inputs or forward pass are not finite, or whose weights leave
    ±weight_bound (or become NaN), is marked diverged: from then on its τ_nn is 0, it
    stops learning and its `diverged` flag is 1, until `reset`. Its weights keep the last
    value that passed the check, for inspection. τ_nn is never non-finite.

    Input ports:
        x_d (n): desired signal (rad for joints, N for force).
        x (n): measured signal, same units.
        u_c (n): the conventional controller's command (τ_pid in N·m, or the PI output).
        learning_enabled (1, optional): learning happens while > 0.5 (the force nets get
            `in_contact`); unconnected means enabled.
    Output ports:
        tau_nn (n): the compensation, units of u_c.
        u (n): the composite command u_c + τ_nn (τ_q or τ_f of paper eq. 12).
        diverged (n): 1.0 where the channel's guard tripped, else 0.0.
        weight_norm (n): Euclidean norm of each channel's 34 weights (for logging).
    State (discrete):
        group "weights" (n × 34, channel-major): layout in neural_net.py.
        group "signals" (8 × n, row-major): x_d(t−t_s), x(t−t_s), u_c(t−t_s), u(t−t_s),
            u(t−2t_s), ĝ (last plant-sign estimate), diverged flag, primed flag (0 before
            the first update: the delayed signals then read as the current ones).
    Numeric parameters (change with `set_parameter`):
        input_scale (9): factors on x, order as above (neural_net.INPUT_NAMES).
        output_gain (n): λ, units of u_c.
        plant_sign (n): ĝ held (and the estimate's initial value), ±1.
        estimate_plant_sign (1): 1.0 estimates ĝ online, 0.0 holds plant_sign.
        learning_frozen (1): 1.0 freezes the weights (the delayed signals still shift).
        weight_bound (1): the guard's |w| limit.
        update_rule "backprop": learning_rate (n): α (position) or β (force), paper 0.5.
        update_rule "lyapunov": sliding_gain (n, 1/s): Λ in s = ė + Λe;
            gain_output, gain_hidden (n, per s per unit of s): K_W, K_V;
            leakage (n, dimensionless): Lewis's e-modification κ (0: the paper's law).
        For "lyapunov", ė is the backward difference (e(t) − e(t−t_s)) / t_s.
    """

    def __init__(
        self,
        n_channels: int,
        *,
        time_step: float = 1e-3,
        output_gain: ArrayLike = 1.0,
        learning_rate: ArrayLike = 0.5,
        input_scale: ArrayLike = nn.JOINT_INPUT_SCALE,
        activation: str = "bipolar",
        update_rule: str = "backprop",
        plant_sign: ArrayLike = 1.0,
        estimate_plant_sign: bool = False,
        learning_frozen: bool = False,
        weight_bound: float = 100.0,
        seed: int = 0,
        initial_output_layer: str = "zero",
        sliding_gain: ArrayLike = 5.0,
        gain_output: ArrayLike = 5.0,
        gain_hidden: ArrayLike = 1.0,
        leakage: ArrayLike = 0.0,
    ) -> None:
        """
        Args:
            n_channels: number of independent nets (joints or force channels).
            time_step: sample period t_s in s.
            output_gain: λ (scalar or per channel), units of u_c.
            learning_rate: α or β of the backprop law (paper: 0.5).
            input_scale: 9 factors; `neural_net.JOINT_INPUT_SCALE` (default) or
                `neural_net.FORCE_INPUT_SCALE`, or `neural_net.input_scale(...)`.
            activation: "bipolar" (τ = λ(2σ − 1), default) or "sigmoid" (paper, τ = λσ).
            update_rule: "backprop" (paper eqs. 23–36) or "lyapunov" (Theorem 1).
            plant_sign: ĝ, +1 or −1 per channel.
            estimate_plant_sign: estimate sign(−∂e/∂u) online instead of holding it.
            learning_frozen: start with learning frozen.
            weight_bound: |w| above which a channel is declared diverged.
            seed: seed of the initial {−1, 0, 1} weight pattern.
            initial_output_layer: "zero" (v̄ = 0, default) or "pattern" (see
                `neural_net.initial_weights`).
            sliding_gain, gain_output, gain_hidden, leakage: Λ, K_W, K_V, κ of "lyapunov".
        """
        super().__init__()
        owner = type(self).__name__
        if isinstance(n_channels, bool) or not isinstance(n_channels, int | np.integer):
            raise AfpInputError(f"{owner}: n_channels must be a positive int, got {n_channels!r}")
        if n_channels < 1:
            raise AfpInputError(f"{owner}: n_channels must be >= 1, got {n_channels}")
        n = int(n_channels)
        self._n = n
        self._time_step = as_time_step(owner, time_step)
        self._activation = as_choice(owner, "activation", activation, nn.ACTIVATIONS)
        self._update_rule = as_choice(owner, "update_rule", update_rule, UPDATE_RULES)
        as_choice(owner, "initial_output_layer", initial_output_layer, ("zero", "pattern"))
        plant_sign = as_vector(owner, "plant_sign", plant_sign, n)
        if not np.isin(plant_sign, (-1.0, 1.0)).all():
            raise AfpInputError(f"{owner}: plant_sign must be +1 or -1, got {plant_sign.tolist()}")
        parameters = {
            "input_scale": as_vector(owner, "input_scale", input_scale, nn.N_INPUTS,
                                     nonnegative=True),
            "output_gain": as_vector(owner, "output_gain", output_gain, n, positive=True),
            "plant_sign": plant_sign,
            "estimate_plant_sign": np.array([float(bool(estimate_plant_sign))]),
            "learning_frozen": np.array([float(bool(learning_frozen))]),
            "weight_bound": as_vector(owner, "weight_bound", weight_bound, 1, positive=True),
        }
        if self._update_rule == "backprop":
            parameters["learning_rate"] = as_vector(
                owner, "learning_rate", learning_rate, n, nonnegative=True
            )
        else:
            parameters["sliding_gain"] = as_vector(
                owner, "sliding_gain", sliding_gain, n, nonnegative=True
            )
            parameters["gain_output"] = as_vector(
                owner, "gain_output", gain_output, n, nonnegative=True
            )
            parameters["gain_hidden"] = as_vector(
                owner, "gain_hidden", gain_hidden, n, nonnegative=True
            )
            parameters["leakage"] = as_vector(owner, "leakage", leakage, n, nonnegative=True)
        for name, value in parameters.items():
            self._declare_parameter(name, value)
        self._declare_parameter_cache()

        self._initial_weights = nn.initial_weights(n, seed, initial_output_layer)
        self._initial_signals = np.zeros((_N_SIGNAL_ROWS, n))
        self._initial_signals[_PLANT_SIGN] = plant_sign
        self._weights_index = self.DeclareDiscreteState(self._initial_weights.ravel())
        self._signals_index = self.DeclareDiscreteState(self._initial_signals.ravel())

        self._x_d = self.DeclareVectorInputPort("x_d", n)
        self._x = self.DeclareVectorInputPort("x", n)
        self._u_c = self.DeclareVectorInputPort("u_c", n)
        self._learning_enabled = self.DeclareVectorInputPort("learning_enabled", 1)

        self._forward = self.DeclareCacheEntry(
            description="forward pass of all channels",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](None), calc=self._calc_forward
            ),
        )
        forward_ticket = {self._forward.ticket()}
        self.DeclareVectorOutputPort(
            "tau_nn", n, self._calc_tau_nn, prerequisites_of_calc=forward_ticket
        )
        self.DeclareVectorOutputPort("u", n, self._calc_u, prerequisites_of_calc=forward_ticket)
        self.DeclareVectorOutputPort(
            "diverged", n, self._calc_diverged, prerequisites_of_calc=forward_ticket
        )
        self.DeclareVectorOutputPort(
            "weight_norm",
            n,
            self._calc_weight_norm,
            prerequisites_of_calc={self.discrete_state_ticket(self._weights_index)},
        )
        # Unrestricted update: same batch as the plant's step, inputs evaluated once.
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._time_step, 0.0, self._update)

    # --- properties ------------------------------------------------------------------
    @property
    def num_channels(self) -> int:
        return self._n

    @property
    def time_step(self) -> float:
        return self._time_step

    @property
    def activation(self) -> str:
        return self._activation

    @property
    def update_rule(self) -> str:
        return self._update_rule

    # --- forward pass (cached: shared by the outputs and the update) -------------------
    def _prepare_parameters(self, p: SimpleNamespace) -> None:
        p.scale_aug = np.append(p.input_scale, 1.0)[:, None]  # the bias input is not scaled
        p.weight_bound_value = float(p.weight_bound[0])
        p.frozen = bool(p.learning_frozen[0] > 0.5)
        p.estimating = bool(p.estimate_plant_sign[0] > 0.5)

    def _calc_forward(self, context: Context, value) -> None:
        p = self._params(context)
        n = self._n
        weights = context.get_discrete_state(self._weights_index).get_value().reshape(n, -1)
        signals = context.get_discrete_state(self._signals_index).get_value().reshape(
            _N_SIGNAL_ROWS, n
        )
        x_d = self._x_d.Eval(context)
        x = self._x.Eval(context)
        u_c = self._u_c.Eval(context)
        e = x_d - x
        # Raw input rows in the paper's order (INPUT_NAMES), then the bias row.
        raw = np.empty((nn.N_INPUTS + 1, n))
        raw[0] = x_d
        raw[2] = x
        raw[4] = u_c
        raw[8] = e
        raw[9] = 1.0
        if signals[_PRIMED, 0] > 0.5:
            raw[1] = signals[_X_D_PREV]
            raw[3] = signals[_X_PREV]
            raw[5:8] = signals[_U_C_PREV:_U_PREV2 + 1]
        else:  # first sample: no history yet, take it as steady
            raw[1] = x_d
            raw[3] = x
            raw[5:8] = u_c
        ok = (signals[_DIVERGED] < 0.5) & (np.abs(weights).max(axis=1) <= p.weight_bound_value)
        finite_inputs = np.isfinite(raw).all(axis=0)
        if not finite_inputs.all() or not ok.all():
            # Compute the healthy channels only; the others get zeros and are flagged.
            ok &= finite_inputs
            raw = np.where(ok, raw, 0.0)
            weights = np.where(ok[:, None], weights, 0.0)
        x_aug = (raw * p.scale_aug).T
        h, o, tau = nn.forward(weights, x_aug, p.output_gain, self._activation)
        ok &= np.isfinite(tau)
        if not ok.all():
            tau = np.where(ok, tau, 0.0)
        value.set_value(
            SimpleNamespace(e=e, x_aug=x_aug, h=h, o=o, tau=tau, u=u_c + tau, ok=ok,
                            x_d=x_d, x=x, u_c=u_c, weights=weights.copy(), signals=signals.copy())
        )

    def _calc_tau_nn(self, context: Context, output) -> None:
        output.SetFromVector(self._forward.Eval(context).tau)

    def _calc_u(self, context: Context, output) -> None:
        output.SetFromVector(self._forward.Eval(context).u)

    def _calc_diverged(self, context: Context, output) -> None:
        output.SetFromVector(np.where(self._forward.Eval(context).ok, 0.0, 1.0))

    def _calc_weight_norm(self, context: Context, output) -> None:
        weights = context.get_discrete_state(self._weights_index).get_value()
        output.SetFromVector(np.sqrt((weights.reshape(self._n, -1) ** 2).sum(axis=1)))

    # --- learning step ---------------------------------------------------------------
    def _update(self, context: Context, state: State) -> None:
        fw = self._forward.Eval(context)
        p = self._params(context)
        signals = fw.signals
        primed = signals[_PRIMED, 0] > 0.5
        e_prev = signals[_X_D_PREV] - signals[_X_PREV] if primed else fw.e

        plant_sign = signals[_PLANT_SIGN]
        if p.estimating:
            delta_u = signals[_U_PREV] - signals[_U_PREV2]
            estimate = np.sign(e_prev - fw.e) * np.sign(delta_u)
            plant_sign = np.where(np.abs(delta_u) > _MIN_DELTA_U, estimate, plant_sign)
        else:
            plant_sign = p.plant_sign

        weights = fw.weights
        ok = fw.ok
        enabled = not p.frozen and (
            not self._learning_enabled.HasValue(context)
            or self._learning_enabled.Eval(context)[0] > 0.5
        )
        if enabled and ok.any():
            if self._update_rule == "backprop":
                increment = nn.backprop_increment(
                    weights, fw.x_aug, fw.h, fw.o, fw.e, plant_sign, p.output_gain,
                    p.learning_rate, self._activation,
                )
            else:
                s = (fw.e - e_prev) / self._time_step + p.sliding_gain * fw.e
                increment = nn.lyapunov_increment(
                    weights, fw.x_aug, fw.h, s, plant_sign, p.gain_output, p.gain_hidden,
                    p.leakage, self._time_step,
                )
            learned = weights + increment
            in_bounds = np.abs(learned).max(axis=1) <= p.weight_bound_value
            ok = ok & in_bounds
            weights = np.where(ok[:, None], learned, weights)
        if not fw.ok.all():  # keep the offending weights as they were, for inspection
            original = context.get_discrete_state(self._weights_index).get_value()
            weights = np.where(fw.ok[:, None], weights, original.reshape(self._n, -1))

        new_signals = np.empty_like(signals)
        new_signals[_X_D_PREV] = fw.x_d
        new_signals[_X_PREV] = fw.x
        new_signals[_U_C_PREV] = fw.u_c
        new_signals[_U_PREV] = fw.u
        new_signals[_U_PREV2] = signals[_U_PREV] if primed else fw.u_c
        new_signals[_PLANT_SIGN] = plant_sign
        new_signals[_DIVERGED] = np.where(ok, 0.0, 1.0)
        new_signals[_PRIMED] = 1.0
        state.get_mutable_discrete_state(self._weights_index).set_value(weights.ravel())
        state.get_mutable_discrete_state(self._signals_index).set_value(new_signals.ravel())

    # --- inspection and reset ----------------------------------------------------------
    def initial_weights(self) -> np.ndarray:
        """The seeded initial weight pattern, (n, 34), layout in neural_net.py."""
        return self._initial_weights.copy()

    def get_weights(self, context: Context) -> np.ndarray:
        """The current weights (n, 34) in `context` (this system's or the root's)."""
        own = self._own_context(context)
        return own.get_discrete_state(self._weights_index).get_value().reshape(self._n, -1).copy()

    def set_weights(self, context: Context, weights: np.ndarray) -> None:
        """Writes weights (n, 34) into `context`."""
        weights = np.asarray(weights, dtype=float)
        if weights.shape != (self._n, nn.N_WEIGHTS):
            raise AfpInputError(
                f"{type(self).__name__}: weights must have shape ({self._n}, {nn.N_WEIGHTS}), "
                f"got {weights.shape}"
            )
        self._own_context(context).SetDiscreteState(self._weights_index, weights.ravel())

    def get_signals(self, context: Context) -> dict[str, np.ndarray]:
        """The delayed signals and flags in `context`, by name (each (n,))."""
        own = self._own_context(context)
        rows = own.get_discrete_state(self._signals_index).get_value().reshape(
            _N_SIGNAL_ROWS, self._n
        )
        names = ("x_d_prev", "x_prev", "u_c_prev", "u_prev", "u_prev2", "plant_sign",
                 "diverged", "primed")
        return {name: rows[i].copy() for i, name in enumerate(names)}

    def reset(self, context: Context) -> None:
        """Writes the initial state into `context`: the seeded weight pattern, no history,
        ĝ = plant_sign (as constructed), guard cleared."""
        own = self._own_context(context)
        own.SetDiscreteState(self._weights_index, self._initial_weights.ravel())
        own.SetDiscreteState(self._signals_index, self._initial_signals.ravel())

    @property
    def weights_state_index(self) -> int:
        """Index of the "weights" discrete state group (for loggers)."""
        return self._weights_index

    @property
    def signals_state_index(self) -> int:
        """Index of the "signals" discrete state group."""
        return self._signals_index
