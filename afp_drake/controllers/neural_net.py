"""The 9-3-1 compensator network of the paper and its two online update laws, as pure
numpy functions vectorised over channels (one small net per joint or force channel).

`BackpropCompensator` (backprop_compensator.py) holds the weights in Drake state and calls
these functions; they are kept free of Drake so that each equation can be checked on its
own (tests/controllers/test_neural_net.py).

Network, per channel (paper eqs. 15, 19–22; docs/design.md §3):

    x̃   = [x_1 … x_9, 1]                          scaled inputs, then a 1 for the biases
    a_j = Σ_i w_ij x_i + w_0j = (W̃ x̃)_j,  j = 1..3
    h_j = σ(a_j)                                   hidden layer (eqs. 19–20)
    r   = Σ_j v_j h_j + v_0 = v̄ · h̃,  h̃ = [h, 1]
    o   = σ(r)                                     output neuron (eqs. 21–22)
    τ_nn = λ·o             activation "sigmoid" (paper: range (0, λ))
    τ_nn = λ·(2o − 1)      activation "bipolar" (range (−λ, λ), odd in r)

Weight layout of one channel (a row of 34 numbers, `N_WEIGHTS`):

    [ w_11 … w_91, w_01,  w_12 … w_92, w_02,  w_13 … w_93, w_03,  v_1, v_2, v_3, v_0 ]
      └──────── W̃ (3 × 10, row j = hidden neuron j, last column = bias) ───────┘ └─ v̄ ─┘

Update laws (both return the increment ΔW, to be added to the weights):

* `backprop_increment` — paper eqs. 23–36, docs/design.md §3. Gradient descent on E = ½e² with
  rate α, under the local plant model e = e_0 − ĝ·τ_nn (ĝ = −∂e/∂u, the "equivalent gain
  of the unknown plant"): ΔW = −α ∂E/∂W, i.e.

      δ_o = e ĝ dτ/dr,   dτ/dr = λ o(1 − o)  (sigmoid)  or  2λ o(1 − o)  (bipolar)
      Δv̄  = α δ_o h̃                                                  (eqs. 33, 35)
      δ_j = δ_o v_j h_j (1 − h_j)                                    (eq. 31)
      ΔW̃_j = α δ_j x̃                                                 (eqs. 32, 36)

  δ_j uses the output weights before this step's change (a gradient at one point).

* `lyapunov_increment` — the stability-based law of Theorem 1 (paper eqs. 51–52), a
  Lewis-style tuning law Ŵ̇ = K_W σ(x) sᵀ, V̂̇ = K_V x (σ̂'ᵀ Ŵ s)ᵀ (the paper's Ŵ is our
  output layer v̄, its V̂ our hidden layer W̃), discretised by forward Euler over one
  sample t_s, with Lewis's e-modification leakage κ (κ = 0 is the paper's law):

      s   = ė + Λ e           sliding variable of the channel, e = desired − actual
      Δv̄  = t_s K_W (ĝ s h̃ − κ|s| v̄)
      ΔW̃_j = t_s K_V (ĝ s v_j h_j (1 − h_j) x̃ − κ|s| W̃_j)

  With κ = 0 this is gradient descent on ½s² for a linear-output net r(x) under the model
  s = s_0 − ĝ r (Theorem 1 treats the output layer as linear); the output activation is not
  differentiated, so learning does not stall where the output neuron saturates. ĝ = +1 is
  Lewis's case (the torque raises ṡ); it is kept for symmetry with the backprop law.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence

import numpy as np
from scipy.special import expit

N_INPUTS = 9
N_HIDDEN = 3
#: Weights per channel: hidden W̃ (3 × (9 + 1)) then output v̄ (3 + 1).
N_WEIGHTS = N_HIDDEN * (N_INPUTS + 1) + N_HIDDEN + 1
_N_HIDDEN_WEIGHTS = N_HIDDEN * (N_INPUTS + 1)

ACTIVATIONS = ("bipolar", "sigmoid")

#: The paper's input vector (docs/design.md §3), in this order; `input_scale` follows it.
INPUT_NAMES = (
    "x_d(t)",
    "x_d(t-ts)",
    "x(t)",
    "x(t-ts)",
    "u_c(t)",
    "u_c(t-ts)",
    "u(t-ts)",
    "u(t-2ts)",
    "e(t)",
)


def input_scale(x_range: float, u_range: float, e_range: float) -> np.ndarray:
    """Per-input factors that map the typical range of each input to about ±1.

    x_range applies to x_d and x (now and one sample back), u_range to u_c and u, e_range to
    e. With initial weights in {−1, 0, 1} a hidden neuron sums at most four inputs of each
    kind, so inputs of order 1 keep |a_j| ≲ 4, inside the sigmoid's useful range.
    """
    return np.array([1.0 / x_range] * 4 + [1.0 / u_range] * 4 + [1.0 / e_range])


#: Joint position nets: angles up to π rad, torques up to 64 N·m (LWA 4P), errors ~0.1 rad.
JOINT_INPUT_SCALE = input_scale(x_range=np.pi, u_range=64.0, e_range=0.1)
#: Force nets (task mode): forces ~10–20 N, force commands up to ~100 N, errors ~10 N.
FORCE_INPUT_SCALE = input_scale(x_range=20.0, u_range=100.0, e_range=10.0)


def initial_weights(n_channels: int, seed: int = 0, output_layer: str = "zero") -> np.ndarray:
    """The reproducible initial weights, values in {−1, 0, 1} (paper §5.1), shape (n, 34).

    The hidden layer W̃ is drawn uniformly from {−1, 0, 1} with numpy's PCG64 seeded by
    `seed`. output_layer="zero" sets v̄ = 0, so a bipolar net starts with τ_nn = 0 instead of
    a random offset of up to 0.76 λ (a sigmoid net then starts at λ/2); "pattern" draws v̄
    from {−1, 0, 1} as well.
    """
    rng = np.random.default_rng(seed)
    weights = rng.integers(-1, 2, size=(n_channels, N_WEIGHTS)).astype(float)
    if output_layer == "zero":
        weights[:, _N_HIDDEN_WEIGHTS:] = 0.0
    elif output_layer != "pattern":
        raise ValueError(f"output_layer must be 'zero' or 'pattern', got {output_layer!r}")
    return weights


def split_weights(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Views (W̃ of shape (n, 3, 10), v̄ of shape (n, 4)) into a (n, 34) weight array."""
    n = weights.shape[0]
    return weights[:, :_N_HIDDEN_WEIGHTS].reshape(n, N_HIDDEN, N_INPUTS + 1), weights[
        :, _N_HIDDEN_WEIGHTS:
    ]


def sigmoid(z: np.ndarray) -> np.ndarray:
    """σ(z) = 1 / (1 + e^(−z)) (scipy's expit: one ufunc call, no overflow)."""
    return expit(z)


def forward(
    weights: np.ndarray, x_aug: np.ndarray, output_gain: np.ndarray, activation: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward pass of n channels (paper eqs. 19–22).

    Args:
        weights: (n, 34), layout in the module docstring.
        x_aug: (n, 10) scaled inputs x̃ = [x_1 … x_9, 1].
        output_gain: λ, (n,).
        activation: "sigmoid" (τ = λσ(r)) or "bipolar" (τ = λ(2σ(r) − 1)).
    Returns:
        h (n, 3) hidden activations, o (n,) output neuron σ(r), tau (n,) the compensation.
    """
    w_hidden, v_out = split_weights(weights)
    h = expit((w_hidden @ x_aug[:, :, None])[:, :, 0])
    o = expit((v_out[:, :N_HIDDEN] * h).sum(axis=1) + v_out[:, N_HIDDEN])
    tau = output_gain * (2.0 * o - 1.0) if activation == "bipolar" else output_gain * o
    return h, o, tau


def output_slope(o: np.ndarray, output_gain: np.ndarray, activation: str) -> np.ndarray:
    """dτ_nn/dr: λ o(1 − o) for "sigmoid", 2λ o(1 − o) for "bipolar" (paper eq. 27)."""
    slope = output_gain * o * (1.0 - o)
    return 2.0 * slope if activation == "bipolar" else slope


def layer_increments(
    weights: np.ndarray, x_aug: np.ndarray, h: np.ndarray, delta_out: np.ndarray
) -> np.ndarray:
    """[δ_j x̃ for each j, δ_o h̃] for output deltas δ_o (n,): the chain rule through r,
    δ_j = δ_o v_j h_j (1 − h_j). Shape (n, 34), the weight layout."""
    n = weights.shape[0]
    delta_out = delta_out[:, None]
    delta_hidden = delta_out * weights[:, _N_HIDDEN_WEIGHTS:-1] * h * (1.0 - h)  # eq. (31)
    hidden = (delta_hidden[:, :, None] * x_aug[:, None, :]).reshape(n, _N_HIDDEN_WEIGHTS)
    return np.concatenate((hidden, delta_out * h, delta_out), axis=1)


def backprop_increment(
    weights: np.ndarray,
    x_aug: np.ndarray,
    h: np.ndarray,
    o: np.ndarray,
    e: np.ndarray,
    plant_sign: np.ndarray,
    output_gain: np.ndarray,
    learning_rate: np.ndarray,
    activation: str,
) -> np.ndarray:
    """ΔW = −α ∂(½e²)/∂W under e = e_0 − ĝ τ_nn(W) (paper eqs. 23–36), shape (n, 34).

    h and o are the forward pass at `weights` and `x_aug` (`forward`); e (n,) the current
    error, plant_sign ĝ (n,), learning_rate α (n,).
    """
    # eq. (28); α is folded into δ_o (every increment is linear in δ_o).
    delta_out = learning_rate * e * plant_sign * output_slope(o, output_gain, activation)
    return layer_increments(weights, x_aug, h, delta_out)


def lyapunov_increment(
    weights: np.ndarray,
    x_aug: np.ndarray,
    h: np.ndarray,
    s: np.ndarray,
    plant_sign: np.ndarray,
    gain_output: np.ndarray,
    gain_hidden: np.ndarray,
    leakage: np.ndarray,
    time_step: float,
) -> np.ndarray:
    """One forward-Euler step of Theorem 1's law (paper eqs. 51–52), shape (n, 34).

    s (n,) is the sliding variable ė + Λe; gain_output K_W and gain_hidden K_V (n,) in 1/s
    per unit of s; leakage κ (n,) Lewis's e-modification (0: the paper's law).
    """
    increment = layer_increments(weights, x_aug, h, plant_sign * s)
    if leakage.any():
        increment -= (leakage * np.abs(s))[:, None] * weights
    gains = np.concatenate(
        (
            np.repeat(gain_hidden[:, None], _N_HIDDEN_WEIGHTS, axis=1),
            np.repeat(gain_output[:, None], N_HIDDEN + 1, axis=1),
        ),
        axis=1,
    )
    return time_step * gains * increment


def augment(x: np.ndarray | Sequence[float]) -> np.ndarray:
    """[x, 1] along the last axis: the bias input of x̃."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([x, np.ones(x.shape[:-1] + (1,))], axis=-1)


# --- The same equations for one channel, on Python floats --------------------------------
# numpy costs about 1 µs a call whatever the size; for a single channel (the force net of
# the task mode) the ~40 array calls of a step cost several times the arithmetic, and
# floats are cheaper (benchmarks/controllers.py). BackpropCompensator's numpy reference
# (compiled=False) uses these when n = 1; the tests check them against the vectorised
# functions above.


def sigmoid_float(z: float) -> float:
    """σ(z) for one float, without overflow for large |z|."""
    if z >= 0.0:
        return 1.0 / (1.0 + math.exp(-z))
    ez = math.exp(z)  # also NaN for NaN
    return ez / (1.0 + ez)


def forward_one(
    w: Sequence[float], x_aug: Sequence[float], output_gain: float, activation: str
) -> tuple[tuple[float, float, float], float, float]:
    """`forward` of one channel: w (34 floats), x_aug (10) → ((h1, h2, h3), o, τ_nn)."""
    h1 = sigmoid_float(sum(map(operator.mul, w[0:10], x_aug)))
    h2 = sigmoid_float(sum(map(operator.mul, w[10:20], x_aug)))
    h3 = sigmoid_float(sum(map(operator.mul, w[20:30], x_aug)))
    o = sigmoid_float(w[30] * h1 + w[31] * h2 + w[32] * h3 + w[33])
    tau = output_gain * (2.0 * o - 1.0) if activation == "bipolar" else output_gain * o
    return (h1, h2, h3), o, tau


def layer_increments_one(
    w: Sequence[float], x_aug: Sequence[float], h: Sequence[float], delta_out: float
) -> list[float]:
    """`layer_increments` of one channel: [δ_1 x̃, δ_2 x̃, δ_3 x̃, δ_o h̃] (34 floats)."""
    h1, h2, h3 = h
    d1 = delta_out * w[30] * h1 * (1.0 - h1)  # eq. (31)
    d2 = delta_out * w[31] * h2 * (1.0 - h2)
    d3 = delta_out * w[32] * h3 * (1.0 - h3)
    return (
        [d1 * xi for xi in x_aug]
        + [d2 * xi for xi in x_aug]
        + [d3 * xi for xi in x_aug]
        + [delta_out * h1, delta_out * h2, delta_out * h3, delta_out]
    )
