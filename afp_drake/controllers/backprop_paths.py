"""The online compensator's two fast paths beside its numpy reference (one net per channel,
`backprop_compensator.BackpropCompensator`), the same equations and the same state:

* `CompiledPath`: n channels through the compiled kernels (`kernels.nn_forward`,
  `kernels.nn_backprop_update`), held to the reference by tests/controllers/test_kernels.py;
* `OneChannelPath`: one channel on Python floats (the force net in task mode).

Both are mixins of `BackpropCompensator`, which declares the ports, state and parameters
they read; the layout of its "signals" state group is declared here.
"""

from __future__ import annotations

import math
import operator
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np
from pydrake.systems.framework import Context, State

import afp_drake.controllers.kernels as kernels
import afp_drake.controllers.neural_net as nn

UPDATE_RULES = ("backprop", "lyapunov")


# Rows of the "signals" state group, each holding one value per channel.
X_D_PREV, X_PREV, U_C_PREV, U_PREV, U_PREV2, PLANT_SIGN, DIVERGED, PRIMED = range(8)
N_SIGNAL_ROWS = 8
#: |u(t−ts) − u(t−2ts)| below which the plant-sign estimate keeps its last value.
MIN_DELTA_U = 1e-9


class ForwardPass(NamedTuple):
    """One sample's forward pass, cached; the update reuses it."""

    e: np.ndarray
    x_aug: np.ndarray
    h: np.ndarray
    o: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    ok: np.ndarray
    x_d: np.ndarray
    x: np.ndarray
    u_c: np.ndarray
    weights: np.ndarray
    signals: np.ndarray
    primed: bool
    params: SimpleNamespace  # the parameters the pass used (the update reads them here)


class CompiledPath:
    """The n-channel forward pass and learning step as compiled kernels."""

    def _prepare_compiled(self, p: SimpleNamespace) -> None:
        """The kernels' layouts of the parameters (kernels.py)."""
        p.scale_flat = np.ascontiguousarray(p.scale_aug[:, 0])
        p.chan = np.vstack((p.output_gain, p.rate_slope, p.error_clip, p.plant_sign))
        p.bipolar = self._activation == "bipolar"

    def _calc_forward_compiled(self, context: Context, value) -> None:
        p = self._params(context)
        x_d = self._x_d.Eval(context)
        x = self._x.Eval(context)
        u_c = self._u_c.Eval(context)
        weights = context.get_discrete_state(self._weights_index).get_value()
        signals = context.get_discrete_state(self._signals_index).get_value()
        buffer = kernels.nn_forward(weights, signals, x_d, x, u_c, p.scale_flat, p.chan, p.bipolar)
        # weights and signals are views of this sample's state, which the update (same
        # sample, same state) reads too.
        value.set_value((buffer, x_d, x, u_c, p, weights, signals))

    def _calc_tau_nn_compiled(self, context: Context, output) -> None:
        output.SetFromVector(self._forward.Eval(context)[0][:, kernels.FW_TAU])

    def _calc_u_compiled(self, context: Context, output) -> None:
        output.SetFromVector(self._forward.Eval(context)[0][:, kernels.FW_U])

    def _calc_diverged_compiled(self, context: Context, output) -> None:
        output.SetFromVector(1.0 - self._forward.Eval(context)[0][:, kernels.FW_OK])

    def _update_compiled(self, context: Context, state: State) -> None:
        buffer, x_d, x, u_c, p, weights, signals = self._forward.Eval(context)
        learning = not p.frozen and (
            not self._learning_enabled.HasValue(context)
            or self._learning_enabled.Eval(context)[0] > 0.5
        )
        out = kernels.nn_backprop_update(
            weights,
            signals,
            buffer,
            x_d,
            x,
            u_c,
            p.chan,
            p.weight_bound_value,
            learning,
            p.estimating,
        )
        n_weights = self._n * nn.N_WEIGHTS
        if out[-1] > 0.5:
            state.get_mutable_discrete_state(self._weights_index).set_value(out[:n_weights])
        state.get_mutable_discrete_state(self._signals_index).set_value(out[n_weights:-1])


class OneChannelPath:
    """The forward pass and learning step of one channel, on Python floats."""

    def _prepare_one(self, p: SimpleNamespace) -> None:
        """The parameters of channel 0 as floats."""
        p.scale_list = p.scale_aug[:, 0].tolist()
        p.gain_float = float(p.output_gain[0])
        p.plant_sign_float = float(p.plant_sign[0])
        p.error_clip_float = float(p.error_clip[0])
        if self._update_rule == "backprop":
            p.rate_slope_float = float(p.rate_slope[0])
        else:
            p.sliding_gain_float = float(p.sliding_gain[0])
            p.gain_hidden_float = float(p.gain_hidden[0])
            p.gain_output_float = float(p.gain_output[0])
            p.leakage_float = float(p.leakage[0])

    def _calc_forward_one(self, context: Context, value) -> None:
        p = self._params(context)
        weights = context.get_discrete_state(self._weights_index).get_value().tolist()
        signals = context.get_discrete_state(self._signals_index).get_value().tolist()
        x_d = self._x_d.Eval(context)[0]
        x = self._x.Eval(context)[0]
        u_c = self._u_c.Eval(context)[0]
        e = x_d - x
        primed = signals[PRIMED] > 0.5
        if primed:
            raw = (
                x_d,
                signals[X_D_PREV],
                x,
                signals[X_PREV],
                u_c,
                signals[U_C_PREV],
                signals[U_PREV],
                signals[U_PREV2],
                e,
                1.0,
            )
        else:
            raw = (x_d, x_d, x, x, u_c, u_c, u_c, u_c, e, 1.0)
        x_aug = list(map(operator.mul, raw, p.scale_list))
        h, o, tau = nn.forward_one(weights, x_aug, p.gain_float, self._activation)
        ok = math.isfinite(sum(x_aug) + tau) and signals[DIVERGED] < 0.5
        if not ok:
            tau = 0.0
        value.set_value(
            ForwardPass(
                e, x_aug, h, o, tau, u_c + tau, ok, x_d, x, u_c, weights, signals, primed, p
            )
        )

    def _calc_tau_nn_one(self, context: Context, output) -> None:
        output.SetAtIndex(0, self._forward.Eval(context).tau)

    def _calc_u_one(self, context: Context, output) -> None:
        output.SetAtIndex(0, self._forward.Eval(context).u)

    def _calc_diverged_one(self, context: Context, output) -> None:
        output.SetAtIndex(0, 0.0 if self._forward.Eval(context).ok else 1.0)

    def _update_one(self, context: Context, state: State) -> None:
        fw = self._forward.Eval(context)
        p = fw.params
        signals = fw.signals
        e_prev = signals[X_D_PREV] - signals[X_PREV] if fw.primed else fw.e
        u_prev = signals[U_PREV] if fw.primed else fw.u_c
        plant_sign = p.plant_sign_float
        if p.estimating:
            delta_u = u_prev - signals[U_PREV2]
            if abs(delta_u) > MIN_DELTA_U:
                plant_sign = float(np.sign(e_prev - fw.e) * np.sign(delta_u))
            else:
                plant_sign = signals[PLANT_SIGN]
        ok = fw.ok
        learning = not p.frozen and (
            not self._learning_enabled.HasValue(context)
            or self._learning_enabled.Eval(context)[0] > 0.5
        )
        if learning and ok:
            w = fw.weights
            if self._update_rule == "backprop":
                # δ_o of eq. (28) with α folded in, as in neural_net.backprop_increment.
                e_learn = min(max(fw.e, -p.error_clip_float), p.error_clip_float)
                delta_out = p.rate_slope_float * e_learn * plant_sign * fw.o * (1.0 - fw.o)
                increment = nn.layer_increments_one(w, fw.x_aug, fw.h, delta_out)
                learned = list(map(operator.add, w, increment))
            else:
                s = (fw.e - e_prev) / self._time_step + p.sliding_gain_float * fw.e
                if p.clips_error:
                    s_max = p.sliding_gain_float * p.error_clip_float
                    s = min(max(s, -s_max), s_max)
                increment = nn.layer_increments_one(w, fw.x_aug, fw.h, plant_sign * s)
                leak = p.leakage_float * abs(s)
                k_hidden = self._time_step * p.gain_hidden_float
                k_output = self._time_step * p.gain_output_float
                cut = nn.N_WEIGHTS - nn.N_HIDDEN - 1
                learned = [
                    wi + k_hidden * (di - leak * wi)
                    for wi, di in zip(w[:cut], increment[:cut], strict=True)
                ]
                learned += [
                    wi + k_output * (di - leak * wi)
                    for wi, di in zip(w[cut:], increment[cut:], strict=True)
                ]
            ok = math.isfinite(sum(learned)) and max(map(abs, learned)) <= p.weight_bound_value
            if ok:
                state.get_mutable_discrete_state(self._weights_index).set_value(learned)
        state.get_mutable_discrete_state(self._signals_index).set_value(
            [fw.x_d, fw.x, fw.u_c, fw.u, u_prev, plant_sign, 0.0 if ok else 1.0, 1.0]
        )
