"""Online neural compensator: one 9-3-1 net per channel, learning at every sample (paper
§3.2–3.4; docs/design.md §3 "NN compensator"). The network and the update laws themselves are in
neural_net.py.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Context, State, ValueProducer

import afp_drake.controllers.neural_net as nn
from afp_drake.controllers._common import (
    USE_KERNELS,
    ArrayLike,
    ParameterizedSystem,
    as_choice,
    as_time_step,
    as_vector,
)
from afp_drake.controllers.backprop_paths import (
    DIVERGED,
    MIN_DELTA_U,
    N_SIGNAL_ROWS,
    PLANT_SIGN,
    PRIMED,
    U_PREV,
    U_PREV2,
    CompiledPath,
    ForwardPass,
    OneChannelPath,
)
from afp_drake.errors import AfpInputError

UPDATE_RULES = ("backprop", "lyapunov")
#: The rows of the "signals" discrete state, in order (`get_signals`).
SIGNAL_NAMES = tuple("x_d_prev x_prev u_c_prev u_prev u_prev2 plant_sign diverged primed".split())


class BackpropCompensator(CompiledPath, OneChannelPath, ParameterizedSystem):
    """Neural compensation τ_nn added to a PID or PI command, learning online.

    One 9-3-1 network per channel (n channels: 6 joints for the position nets, 1 or 6 for
    the force nets), inputs (docs/design.md §3; paper §3.2, Figure 5)

        x = [x_d(t), x_d(t−t_s), x(t), x(t−t_s), u_c(t), u_c(t−t_s), u(t−t_s), u(t−2t_s), e(t)]

    multiplied element-wise by `input_scale`, with e = x_d − x and u = u_c + τ_nn the
    composite command (τ_q or τ_f). The delayed values are state, so the loop is causal.

    Timing. At each sample t_k the output τ_nn(t_k) is a forward pass with the current
    inputs and weights (direct feedthrough of x_d, x, u_c; no algebraic loop with a plant
    whose outputs are sampled). The periodic unrestricted update at t_k then reuses that
    same forward pass (a cache entry: it is not computed twice) to take one learning step
    on e(t_k) and shifts the delayed signals. Under the local model e = e_0 − ĝ·u, the
    backprop step is exactly ΔW = −α ∂(½e²)/∂W at the weights that produced τ_nn(t_k).

    Plant sign ĝ = −∂e/∂u (docs/design.md §3): held at `plant_sign` (default +1), or, with
    estimate_plant_sign = 1, sign((e(t−t_s) − e(t)) (u(t−t_s) − u(t−2t_s))), keeping the last
    estimate when u did not change.

    Guard. A channel whose inputs or forward pass are not finite, or whose weights leave
    ±weight_bound (or become NaN), is marked diverged: from then on its τ_nn is 0, it
    stops learning and its `diverged` flag is 1, until `reset`. Its weights keep the last
    value that passed the check, for inspection. τ_nn is never non-finite.

    Tuning the backprop law. While v̄ is small, learning acts on the loop like an extra
    integral gain K_nn ≈ α (dτ/dr)² (1 + Σ_j h_j²) / t_s ≈ 0.44 α λ² / t_s (bipolar, h ≈ ½),
    in units of u_c per unit of e per second. A joint PID (K_p, K_d) on inertia m stays
    stable while K_nn ≲ K_p K_d / m (Routh, 3rd order): with the paper's K_p = 70, K_d = 30
    on 1 kg·m², α ≲ 0.05 for λ = 10 N·m; the paper's α = 0.5 needs λ ≲ 3 N·m there, and
    with α = 0.5, λ = 10 the loop rings (measured, tests/controllers). Scale α by 1/λ².

    Implementation. The numpy reference is here; with the backprop rule the forward pass
    and the learning step run as two compiled kernels for any n, and for one channel
    (n = 1, the task-mode force net) on Python floats, where numpy's ~1 µs per call would
    dominate (backprop_paths.py: the same equations on the same state).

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
        update_rule "backprop": learning_rate (n): α (position) or β (force), paper 0.5;
            error_clip (n): |e| the step uses is clipped at this (∞: the paper's law).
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
        error_clip: ArrayLike = np.inf,
        compiled: bool = USE_KERNELS,
        initial_weights: ArrayLike | None = None,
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
            error_clip: |e| used by the backprop step is clipped at this, and |s| of the
                Lyapunov step at Λ·error_clip (units of e;
                default ∞, the paper's law). Under a large error (a 0.17 m initial
                offset) the unclipped step drives the nets into saturation, where
                o(1 − o) → 0 and they cannot unlearn; the clip bounds how fast they learn
                without changing the law for small errors.
            compiled: with the "backprop" rule, run the forward pass and the learning
                step as the compiled kernels of kernels.py (the default); False runs the
                numpy reference below (the "lyapunov" rule always does).
            initial_weights: (n, 34) weights to start from instead of the seeded pattern
                (a previous run's, `get_weights`: a cell laying courses in sequence).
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
        self._compiled = bool(compiled) and self._update_rule == "backprop"
        as_choice(owner, "initial_output_layer", initial_output_layer, ("zero", "pattern"))
        parameters = self._checked_parameters(
            owner,
            n,
            input_scale=input_scale,
            output_gain=output_gain,
            plant_sign=plant_sign,
            estimate_plant_sign=estimate_plant_sign,
            learning_frozen=learning_frozen,
            weight_bound=weight_bound,
            error_clip=error_clip,
            learning_rate=learning_rate,
            sliding_gain=sliding_gain,
            gain_output=gain_output,
            gain_hidden=gain_hidden,
            leakage=leakage,
        )
        plant_sign = parameters["plant_sign"]
        for name, value in parameters.items():
            self._declare_parameter(name, value)
        self._declare_parameter_cache()

        self._initial_weights = nn.initial_weights(n, seed, initial_output_layer)
        if initial_weights is not None:
            w = np.asarray(initial_weights, dtype=float)
            if w.shape != (n, nn.N_WEIGHTS) or not np.isfinite(w).all():
                raise AfpInputError(
                    f"{owner}: initial_weights must be {n} × {nn.N_WEIGHTS} finite numbers, "
                    f"got shape {w.shape}"
                )
            self._initial_weights = w.copy()
        self._initial_signals = np.zeros((N_SIGNAL_ROWS, n))
        self._initial_signals[PLANT_SIGN] = plant_sign
        self._weights_index = self.DeclareDiscreteState(self._initial_weights.ravel())
        self._signals_index = self.DeclareDiscreteState(self._initial_signals.ravel())

        self._declare_ports_and_events(n)

    def _checked_parameters(
        self,
        owner: str,
        n: int,
        *,
        input_scale,
        output_gain,
        plant_sign,
        estimate_plant_sign,
        learning_frozen,
        weight_bound,
        error_clip,
        learning_rate,
        sliding_gain,
        gain_output,
        gain_hidden,
        leakage,
    ) -> dict[str, np.ndarray]:
        """The numeric parameters, checked (one line naming a bad one), by name."""
        plant_sign = as_vector(owner, "plant_sign", plant_sign, n)
        if not np.isin(plant_sign, (-1.0, 1.0)).all():
            raise AfpInputError(f"{owner}: plant_sign must be +1 or -1, got {plant_sign.tolist()}")
        parameters = {
            "input_scale": as_vector(
                owner, "input_scale", input_scale, nn.N_INPUTS, nonnegative=True
            ),
            "output_gain": as_vector(owner, "output_gain", output_gain, n, positive=True),
            "plant_sign": plant_sign,
            "estimate_plant_sign": np.array([float(bool(estimate_plant_sign))]),
            "learning_frozen": np.array([float(bool(learning_frozen))]),
            "weight_bound": as_vector(owner, "weight_bound", weight_bound, 1, positive=True),
            "error_clip": as_vector(
                owner, "error_clip", error_clip, n, positive=True, allow_inf=True
            ),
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
        return parameters

    def _declare_ports_and_events(self, n: int) -> None:
        self._x_d = self.DeclareVectorInputPort("x_d", n)
        self._x = self.DeclareVectorInputPort("x", n)
        self._u_c = self.DeclareVectorInputPort("u_c", n)
        self._learning_enabled = self.DeclareVectorInputPort("learning_enabled", 1)

        # The compiled kernels; else numpy, one channel on Python floats (same equations,
        # a fraction of numpy's per-call overhead; neural_net.py, "one channel").
        self._one_channel = n == 1
        one = self._one_channel
        # The same five methods on each path: the compiled one (`_calc_forward_compiled`,
        # …, backprop_paths.CompiledPath), the one-channel one (`…_one`, OneChannelPath)
        # or the numpy reference here.
        suffix = "_compiled" if self._compiled else "_one" if one else ""
        calcs = [
            getattr(self, name + suffix)
            for name in ("_calc_forward", "_calc_tau_nn", "_calc_u", "_calc_diverged", "_update")
        ]
        self._forward = self.DeclareCacheEntry(
            description="forward pass of all channels",
            value_producer=ValueProducer(allocate=lambda: Value[object](None), calc=calcs[0]),
        )
        forward_ticket = {self._forward.ticket()}
        self.DeclareVectorOutputPort("tau_nn", n, calcs[1], prerequisites_of_calc=forward_ticket)
        self.DeclareVectorOutputPort("u", n, calcs[2], prerequisites_of_calc=forward_ticket)
        self.DeclareVectorOutputPort("diverged", n, calcs[3], prerequisites_of_calc=forward_ticket)
        self.DeclareVectorOutputPort(
            "weight_norm",
            n,
            self._calc_weight_norm,
            prerequisites_of_calc={self.discrete_state_ticket(self._weights_index)},
        )
        # Unrestricted update: same batch as the plant's step, inputs evaluated once.
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._time_step, 0.0, calcs[4])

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

    @property
    def compiled(self) -> bool:
        """Whether the forward pass and the learning step run as compiled kernels."""
        return self._compiled

    # --- forward pass (cached: shared by the outputs and the update) -------------------
    def _prepare_parameters(self, p: SimpleNamespace) -> None:
        p.scale_aug = np.append(p.input_scale, 1.0)[:, None]  # the bias input is not scaled
        p.ones = np.ones(self._n)
        p.all_true = np.ones(self._n, dtype=bool)
        p.all_true.flags.writeable = False
        if self._update_rule == "backprop":
            slope = 2.0 if self._activation == "bipolar" else 1.0  # dτ/dr = slope·λ·o(1 − o)
            p.rate_slope = slope * p.learning_rate * p.output_gain
        p.zeros = np.zeros(self._n)
        p.weight_bound_value = float(p.weight_bound[0])
        p.clips_error = bool(np.isfinite(p.error_clip).any())  # skip a clip that cannot bind
        p.frozen = bool(p.learning_frozen[0] > 0.5)
        p.estimating = bool(p.estimate_plant_sign[0] > 0.5)
        self._prepare_one(p)
        if self._compiled:
            self._prepare_compiled(p)

    def _calc_forward(self, context: Context, value) -> None:
        p = self._params(context)
        n = self._n
        weights = context.get_discrete_state(self._weights_index).get_value()
        weights = weights.reshape(n, nn.N_WEIGHTS).copy()
        signals = context.get_discrete_state(self._signals_index).get_value().copy()
        x_d = self._x_d.Eval(context)
        x = self._x.Eval(context)
        u_c = self._u_c.Eval(context)
        e = x_d - x
        primed = signals[PRIMED * n] > 0.5
        # The raw inputs in the paper's order (INPUT_NAMES), then the bias input; before
        # the first update there is no history, and it is taken as steady.
        if primed:
            delayed = signals[: (U_PREV2 + 1) * n]
            pieces = (x_d, delayed[:n], x, delayed[n : 2 * n], u_c, delayed[2 * n :], e, p.ones)
        else:
            pieces = (x_d, x_d, x, x, u_c, u_c, u_c, u_c, e, p.ones)
        x_aug = (np.concatenate(pieces).reshape(nn.N_INPUTS + 1, n) * p.scale_aug).T
        h, o, tau = nn.forward(weights, x_aug, p.output_gain, self._activation)
        # Guard: a non-finite input makes x_aug's row sum non-finite, a NaN weight makes tau
        # NaN (an infinite or too large weight trips the weight bound at the update).
        diverged = signals[DIVERGED * n : (DIVERGED + 1) * n]
        if math.isfinite(x_aug.sum() + tau.sum()) and not diverged.any():
            ok = p.all_true
        else:  # find the channels at fault
            ok = np.isfinite(x_aug.sum(axis=1) + tau) & (diverged < 0.5)
            tau = np.where(ok, tau, 0.0)
        value.set_value(
            ForwardPass(
                e, x_aug, h, o, tau, u_c + tau, ok, x_d, x, u_c, weights, signals, primed, p
            )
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
        p = fw.params
        n = self._n
        signals = fw.signals
        e_prev = signals[:n] - signals[n : 2 * n] if fw.primed else fw.e  # x_d − x at t − t_s
        u_prev = signals[U_PREV * n : (U_PREV + 1) * n] if fw.primed else fw.u_c

        if p.estimating:  # ĝ = sign(−Δe/Δu) (docs/design.md §3), the last value kept when Δu ≈ 0
            delta_u = u_prev - signals[U_PREV2 * n : (U_PREV2 + 1) * n]
            estimate = np.sign(e_prev - fw.e) * np.sign(delta_u)
            held = signals[PLANT_SIGN * n : (PLANT_SIGN + 1) * n]
            plant_sign = np.where(np.abs(delta_u) > MIN_DELTA_U, estimate, held)
        else:
            plant_sign = p.plant_sign

        ok = fw.ok
        learning = not p.frozen and (
            not self._learning_enabled.HasValue(context)
            or self._learning_enabled.Eval(context)[0] > 0.5
        )
        if learning and ok.any():
            if self._update_rule == "backprop":
                # neural_net.backprop_increment with the constants folded: δ_o of eq. (28)
                # times α is rate_slope e ĝ o(1 − o), rate_slope = α (2)λ.
                e_learn = fw.e
                if p.clips_error:
                    e_learn = np.minimum(np.maximum(e_learn, -p.error_clip), p.error_clip)
                delta_out = p.rate_slope * e_learn * plant_sign * fw.o * (1.0 - fw.o)
                increment = nn.layer_increments(fw.weights, fw.x_aug, fw.h, delta_out)
            else:
                s = (fw.e - e_prev) / self._time_step + p.sliding_gain * fw.e
                if p.clips_error:  # |s| at most Λ·error_clip: a bounded learning speed
                    s_max = p.sliding_gain * p.error_clip
                    s = np.minimum(np.maximum(s, -s_max), s_max)
                increment = nn.lyapunov_increment(
                    fw.weights,
                    fw.x_aug,
                    fw.h,
                    s,
                    plant_sign,
                    p.gain_output,
                    p.gain_hidden,
                    p.leakage,
                    self._time_step,
                )
            learned = fw.weights + increment
            if not np.abs(learned).max() <= p.weight_bound_value:  # also catches NaN
                ok = ok & (np.abs(learned).max(axis=1) <= p.weight_bound_value)
            # A channel that fails keeps its last weights that passed, for inspection.
            weights = learned if ok.all() else np.where(ok[:, None], learned, fw.weights)
            state.get_mutable_discrete_state(self._weights_index).set_value(weights.ravel())
        # else: the weights stay (the unrestricted update starts from a copy of the state).

        flags = p.zeros if ok.all() else np.where(ok, 0.0, 1.0)
        new_signals = np.concatenate(
            (fw.x_d, fw.x, fw.u_c, fw.u, u_prev, plant_sign, flags, p.ones)
        )
        state.get_mutable_discrete_state(self._signals_index).set_value(new_signals)

    # --- inspection and reset ----------------------------------------------------------
    def initial_weights(self) -> np.ndarray:
        """The initial weights, (n, 34), layout in neural_net.py: the seeded pattern, or
        the `initial_weights` given."""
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
        rows = (
            own.get_discrete_state(self._signals_index).get_value().reshape(N_SIGNAL_ROWS, self._n)
        )
        return {name: rows[i].copy() for i, name in enumerate(SIGNAL_NAMES)}

    def reset(self, context: Context) -> None:
        """Writes the initial state into `context`: the initial weights, no history,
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
