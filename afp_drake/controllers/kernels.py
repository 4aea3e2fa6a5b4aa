"""Compiled kernels of the controller blocks' per-sample arithmetic (numba, cached on disk).

Each block keeps its ports, state and events; its calc and update callbacks read the
inputs from Drake, call one kernel here, and write the result back. A kernel is the same
equations as the block's plain-numpy reference (neural_net.py for the nets; the numpy
methods kept in each block), written as loops over small arrays, which numba compiles
to machine code: a 6-channel forward pass is then well under a microsecond instead of
~40 numpy calls of ~1 µs each. The tests compare each kernel with its reference on random
inputs, edge cases included (tests/controllers/test_kernels.py).

`cache=True` stores the compiled code next to this file (`__pycache__`), so only the first
run on a machine pays the compilation.

Layouts:

* NN forward buffer, one row per channel (`FW_*` columns): x̃ (10), h (3), o, τ_nn (0 for
  a channel at fault), ok (1/0), e = x_d − x, u = u_c + τ_nn.
* NN channel parameters, rows of a (4, n) array (`P_*`): λ, rate_slope = α·(2)λ
  (dτ/dr = rate_slope·o(1 − o)/α), error clip (inf: none), the held plant sign ĝ.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

N_INPUTS = 9
N_HIDDEN = 3
N_WEIGHTS = N_HIDDEN * (N_INPUTS + 1) + N_HIDDEN + 1
_N_HIDDEN_WEIGHTS = N_HIDDEN * (N_INPUTS + 1)

# Columns of the NN forward buffer.
FW_X = 0
FW_H = 10
FW_O = 13
FW_TAU = 14
FW_OK = 15
FW_E = 16
FW_U = 17
FW_SIZE = 18

# Rows of the NN channel parameters.
P_GAIN, P_RATE_SLOPE, P_ERROR_CLIP, P_PLANT_SIGN = range(4)

# Rows of the NN "signals" state (backprop_compensator.py).
_X_D_PREV, _X_PREV, _U_C_PREV, _U_PREV, _U_PREV2, _PLANT_SIGN, _DIVERGED, _PRIMED = range(8)
_MIN_DELTA_U = 1e-9


@njit(cache=True)
def _clip(x, lo, hi):
    """min(max(x, lo), hi) as Python and numpy compute it: a NaN x stays NaN."""
    y = lo if lo > x else x
    return hi if hi < y else y


@njit(cache=True)
def _expit(z):
    return 1.0 / (1.0 + math.exp(-z))


@njit(cache=True)
def nn_forward(weights, signals, x_d, x, u_c, scale_aug, chan, bipolar):
    """Forward pass of n 9-3-1 nets with the guard of BackpropCompensator (its
    `_calc_forward`): returns the (n, FW_SIZE) buffer. weights (34n), signals (8n) are
    the block's state groups, flat."""
    n = x_d.shape[0]
    out = np.empty((n, FW_SIZE))
    primed = signals[_PRIMED * n] > 0.5
    raw = np.empty(N_INPUTS + 1)
    for i in range(n):
        e = x_d[i] - x[i]
        raw[0] = x_d[i]
        raw[2] = x[i]
        raw[4] = u_c[i]
        if primed:
            raw[1] = signals[_X_D_PREV * n + i]
            raw[3] = signals[_X_PREV * n + i]
            raw[5] = signals[_U_C_PREV * n + i]
            raw[6] = signals[_U_PREV * n + i]
            raw[7] = signals[_U_PREV2 * n + i]
        else:
            raw[1] = x_d[i]
            raw[3] = x[i]
            raw[5] = u_c[i]
            raw[6] = u_c[i]
            raw[7] = u_c[i]
        raw[8] = e
        raw[9] = 1.0
        row_sum = 0.0
        for k in range(N_INPUTS + 1):
            out[i, FW_X + k] = raw[k] * scale_aug[k]
            row_sum += out[i, FW_X + k]
        w = weights[i * N_WEIGHTS : (i + 1) * N_WEIGHTS]
        r = 0.0
        for j in range(N_HIDDEN):
            a = 0.0
            for k in range(N_INPUTS + 1):
                a += w[j * (N_INPUTS + 1) + k] * out[i, FW_X + k]
            h = _expit(a)
            out[i, FW_H + j] = h
            r += w[_N_HIDDEN_WEIGHTS + j] * h
        o = _expit(r + w[N_WEIGHTS - 1])
        gain = chan[P_GAIN, i]
        tau = gain * (2.0 * o - 1.0) if bipolar else gain * o
        ok = math.isfinite(row_sum + tau) and signals[_DIVERGED * n + i] < 0.5
        if not ok:
            tau = 0.0
        out[i, FW_O] = o
        out[i, FW_TAU] = tau
        out[i, FW_OK] = 1.0 if ok else 0.0
        out[i, FW_E] = e
        out[i, FW_U] = u_c[i] + tau
    return out


@njit(cache=True)
def nn_backprop_update(weights, signals, fw, x_d, x, u_c, chan, weight_bound, learning, estimating):
    """The backprop learning step and the shift of the delayed signals (BackpropCompensator
    `_update`, rule "backprop"), from the forward buffer `fw` of this sample. Returns
    [weights (34n), signals (8n), 1 if the weights were written else 0]; a channel at fault
    keeps its weights."""
    n = x_d.shape[0]
    out = np.empty(N_WEIGHTS * n + 8 * n + 1)
    new_w = out[: N_WEIGHTS * n]
    new_s = out[N_WEIGHTS * n : N_WEIGHTS * n + 8 * n]
    new_w[:] = weights
    primed = signals[_PRIMED * n] > 0.5
    any_ok = False
    for i in range(n):
        if fw[i, FW_OK] > 0.5:
            any_ok = True
    write = learning and any_ok
    for i in range(n):
        e = fw[i, FW_E]
        if primed:
            e_prev = signals[_X_D_PREV * n + i] - signals[_X_PREV * n + i]
            u_prev = signals[_U_PREV * n + i]
        else:
            e_prev = e
            u_prev = u_c[i]
        if estimating:
            delta_u = u_prev - signals[_U_PREV2 * n + i]
            if abs(delta_u) > _MIN_DELTA_U:
                plant_sign = np.sign(e_prev - e) * np.sign(delta_u)
            else:
                plant_sign = signals[_PLANT_SIGN * n + i]
        else:
            plant_sign = chan[P_PLANT_SIGN, i]
        ok = fw[i, FW_OK] > 0.5
        if write:
            clip = chan[P_ERROR_CLIP, i]
            e_learn = _clip(e, -clip, clip)
            o = fw[i, FW_O]
            delta_out = chan[P_RATE_SLOPE, i] * e_learn * plant_sign * o * (1.0 - o)
            base = i * N_WEIGHTS
            learned = np.empty(N_WEIGHTS)
            within = True
            for j in range(N_HIDDEN):
                h = fw[i, FW_H + j]
                delta_j = delta_out * weights[base + _N_HIDDEN_WEIGHTS + j] * h * (1.0 - h)
                for k in range(N_INPUTS + 1):
                    m = j * (N_INPUTS + 1) + k
                    learned[m] = weights[base + m] + delta_j * fw[i, FW_X + k]
                learned[_N_HIDDEN_WEIGHTS + j] = (
                    weights[base + _N_HIDDEN_WEIGHTS + j] + delta_out * h
                )
            learned[N_WEIGHTS - 1] = weights[base + N_WEIGHTS - 1] + delta_out
            for m in range(N_WEIGHTS):
                if not abs(learned[m]) <= weight_bound:  # also NaN
                    within = False
            ok = ok and within
            if ok:
                new_w[base : base + N_WEIGHTS] = learned
        new_s[_X_D_PREV * n + i] = x_d[i]
        new_s[_X_PREV * n + i] = x[i]
        new_s[_U_C_PREV * n + i] = u_c[i]
        new_s[_U_PREV * n + i] = fw[i, FW_U]
        new_s[_U_PREV2 * n + i] = u_prev
        new_s[_PLANT_SIGN * n + i] = plant_sign
        new_s[_DIVERGED * n + i] = 0.0 if ok else 1.0
        new_s[_PRIMED * n + i] = 1.0
    out[-1] = 1.0 if write else 0.0
    return out


@njit(cache=True)
def _cholesky_solve(A, B):
    """A⁻¹ B for a symmetric positive definite A (m × m), B (m × k); (solution, ok). ok is
    False when A is not positive definite (the caller falls back to least squares)."""
    m = A.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return B.copy(), False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    X = B.copy()
    for c in range(X.shape[1]):
        for i in range(m):
            s = X[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(m - 1, -1, -1):
            s = X[i, c]
            for k in range(i + 1, m):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]
    return X, True


@njit(cache=True)
def hybrid_reference(q_d, v_d, q, v, J, keep, damping_sq):
    """[q_d', v_d'] of HybridPositionReference: q + J⁺(I − S) J (q_d − q), the same for v,
    J⁺ the damped least-squares inverse (JᵀJ + μ²I)⁻¹Jᵀ. Returns (out (2n), ok); ok is
    False when JᵀJ + μ²I is not positive definite (μ = 0 at a singularity)."""
    n = q.shape[0]
    ex = np.zeros((6, 2))
    for r in range(6):
        a = 0.0
        b = 0.0
        for c in range(n):
            a += J[r, c] * (q_d[c] - q[c])
            b += J[r, c] * (v_d[c] - v[c])
        ex[r, 0] = a * keep[r]
        ex[r, 1] = b * keep[r]
    A = np.empty((n, n))
    rhs = np.zeros((n, 2))
    for i in range(n):
        for k in range(n):
            s = 0.0
            for r in range(6):
                s += J[r, i] * J[r, k]
            A[i, k] = s + (damping_sq if i == k else 0.0)
        for r in range(6):
            rhs[i, 0] += J[r, i] * ex[r, 0]
            rhs[i, 1] += J[r, i] * ex[r, 1]
    e, ok = _cholesky_solve(A, rhs)
    out = np.empty(2 * n)
    for i in range(n):
        out[i] = q[i] + e[i, 0]
        out[n + i] = v[i] + e[i, 1]
    return out, ok


@njit(cache=True)
def _fade(s):
    s = _clip(s, 0.0, 1.0)
    return 1.0 - s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


@njit(cache=True)
def selection_mix(tau_q, u_f, J, axis, damping_sq, selected, tau_ff, limits, h, t, T):
    """SelectionMixer in task mode with one force-controlled axis (`axis`, the default
    S_task): τ = τ_q + J_axisᵀ c, c the damped selection of J_C(τ_f − τ_q), then the
    handover fade (T > 0), the feed-forward and the saturation. `selected`: the selection
    input is on. Returns (out, ok) with out = [τ_sat (n), τ (n), applied τ − τ_q (n),
    entry τ_q − τ_mix (n), has entry, selected]; ok is False when J J ᵀ + μ²I is not
    positive definite (the caller falls back to least squares)."""
    n = tau_q.shape[0]
    out = np.zeros(4 * n + 2)
    tau = out[n : 2 * n]
    tau[:] = tau_q
    ok = True
    if selected:
        # rhs = [J (τ_f − τ_q) | e_axis], τ_f = u_f J[axis]
        rhs = np.zeros((6, 2))
        for r in range(6):
            s = 0.0
            for c in range(n):
                s += J[r, c] * (u_f * J[axis, c] - tau_q[c])
            rhs[r, 0] = s
        rhs[axis, 1] = 1.0
        A = np.empty((6, 6))
        for i in range(6):
            for k in range(6):
                s = 0.0
                for c in range(n):
                    s += J[i, c] * J[k, c]
                A[i, k] = s + (damping_sq if i == k else 0.0)
        solution, ok = _cholesky_solve(A, rhs)
        if not ok:
            return out, False
        coefficient = solution[axis, 0] / (1.0 - damping_sq * solution[axis, 1])
        for c in range(n):
            tau[c] = tau_q[c] + coefficient * J[axis, c]
    has_entry = False
    if T > 0.0:
        was_selected = h[0] > 0.5
        if selected and not was_selected:
            has_entry = True
            for c in range(n):
                out[3 * n + c] = tau_q[c] - tau[c]
                tau[c] = tau_q[c]
        elif selected != was_selected:
            for c in range(n):
                tau[c] = tau_q[c] + h[2 + n + c]
        elif h[1] >= 0.0:
            w = _fade((t - h[1]) / T)
            if w > 0.0:
                for c in range(n):
                    tau[c] = tau[c] + w * h[2 + c]
    for c in range(n):
        out[2 * n + c] = tau[c] - tau_q[c]
        tau[c] = tau[c] + tau_ff[c]
        out[c] = _clip(tau[c], -limits[c], limits[c])
    out[4 * n] = 1.0 if has_entry else 0.0
    out[4 * n + 1] = 1.0 if selected else 0.0
    return out, ok


#: JointPid's anti-windup modes, as the kernel's `mode` argument.
PID_CLAMP, PID_BACK_CALCULATION, PID_NONE = 0, 1, 2


@njit(cache=True)
def pid_terms(q_d, q, v_d, v, integral, kp, ki, kd, tau_limit, integral_limit, bc_gain, dt, mode):
    """JointPid's sample: returns [e (n), τ (n), τ_sat (n), next integral (n)] with
    τ = K_p e + K_i I + K_d (v_d − v), τ_sat = clip(τ, ±τ_lim) and the integral the update
    stores: I + t_s e, clamped at ±I_lim ("clamp"), plus t_s (τ_sat − τ)/(K_i T_t)
    ("back_calculation"), or neither ("none")."""
    n = q.shape[0]
    out = np.empty(4 * n)
    for i in range(n):
        e = q_d[i] - q[i]
        tau = kp[i] * e + ki[i] * integral[i] + kd[i] * (v_d[i] - v[i])
        tau_sat = _clip(tau, -tau_limit[i], tau_limit[i])
        nxt = integral[i] + dt * e
        if mode == PID_CLAMP:
            nxt = _clip(nxt, -integral_limit[i], integral_limit[i])
        elif mode == PID_BACK_CALCULATION:
            nxt += dt * bc_gain[i] * (tau_sat - tau)
        out[i] = e
        out[n + i] = tau
        out[2 * n + i] = tau_sat
        out[3 * n + i] = nxt
    return out
