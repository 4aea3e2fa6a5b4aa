"""The 9-3-1 network and its update laws (neural_net.py) against hand computations and
central finite differences."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake.controllers import neural_net as nn

RNG_SEED = 7
N_CHANNELS = 4


@pytest.fixture
def net():
    """Random weights and scaled inputs for N_CHANNELS channels, inside the sigmoids' range."""
    rng = np.random.default_rng(RNG_SEED)
    weights = rng.uniform(-1.0, 1.0, (N_CHANNELS, nn.N_WEIGHTS))
    x_aug = nn.augment(rng.uniform(-1.0, 1.0, (N_CHANNELS, nn.N_INPUTS)))
    gain = rng.uniform(0.5, 3.0, N_CHANNELS)
    return weights, x_aug, gain


def hand_forward(w, x_aug, gain, activation):
    """Paper eqs. 19–22 written out with loops and math.exp, one channel."""
    h = []
    for j in range(3):
        s_j = sum(w[j * 10 + i] * x_aug[i] for i in range(9)) + w[j * 10 + 9]  # + w_0j
        h.append(1.0 / (1.0 + math.exp(-s_j)))
    r = sum(w[30 + j] * h[j] for j in range(3)) + w[33]  # + v_0
    o = 1.0 / (1.0 + math.exp(-r))
    return h, o, gain * (2.0 * o - 1.0) if activation == "bipolar" else gain * o


@pytest.mark.parametrize("activation", nn.ACTIVATIONS)
def test_forward_pass_equals_hand_computation(net, activation):
    weights, x_aug, gain = net
    h, o, tau = nn.forward(weights, x_aug, gain, activation)
    for c in range(N_CHANNELS):
        h_c, o_c, tau_c = hand_forward(weights[c], x_aug[c], gain[c], activation)
        assert_allclose(h[c], h_c, rtol=1e-14)
        assert o[c] == pytest.approx(o_c, rel=1e-14)
        assert tau[c] == pytest.approx(tau_c, rel=1e-13)


def test_output_ranges():
    weights = np.zeros((2, nn.N_WEIGHTS))
    weights[:, -1] = [-50.0, 50.0]  # v_0 drives the output neuron to saturation
    x_aug = nn.augment(np.zeros((2, nn.N_INPUTS)))
    _, _, sigmoid = nn.forward(weights, x_aug, np.array([3.0, 3.0]), "sigmoid")
    _, _, bipolar = nn.forward(weights, x_aug, np.array([3.0, 3.0]), "bipolar")
    assert_allclose(sigmoid, [0.0, 3.0], atol=1e-12)  # (0, λ): one-signed, paper
    assert_allclose(bipolar, [-3.0, 3.0], atol=1e-12)  # (−λ, λ)


def central_difference(f, weights, step=1e-6):
    """∂f/∂w for every weight of every channel (f maps (n, 34) → (n,) channel-wise)."""
    grad = np.zeros_like(weights)
    for k in range(weights.shape[1]):
        plus, minus = weights.copy(), weights.copy()
        plus[:, k] += step
        minus[:, k] -= step
        grad[:, k] = (f(plus) - f(minus)) / (2.0 * step)
    return grad


def assert_relative_error_below(actual, expected, tolerance):
    relative = np.linalg.norm(actual - expected, axis=1) / np.linalg.norm(expected, axis=1)
    assert relative.max() < tolerance, relative


@pytest.mark.parametrize("activation", nn.ACTIVATIONS)
@pytest.mark.parametrize("plant_sign", [1.0, -1.0])
def test_backprop_increment_is_minus_alpha_times_the_gradient(net, activation, plant_sign):
    """Model: e(W) = e_0 − ĝ τ_nn(W) (the current error responds to the compensation with the
    plant's equivalent gain ĝ); E = ½e². The increment must be −α ∂E/∂W exactly."""
    weights, x_aug, gain = net
    h, o, tau0 = nn.forward(weights, x_aug, gain, activation)
    e0 = np.array([0.3, -0.7, 0.05, 1.2])
    g = np.full(N_CHANNELS, plant_sign)
    alpha = np.array([0.5, 0.1, 0.02, 1.0])

    def cost(w):
        e = e0 - g * (nn.forward(w, x_aug, gain, activation)[2] - tau0)
        return 0.5 * e**2

    expected = -alpha[:, None] * central_difference(cost, weights)
    actual = nn.backprop_increment(weights, x_aug, h, o, e0, g, gain, alpha, activation)
    assert_relative_error_below(actual, expected, 1e-6)
    # And it lowers E (first order) along the model.
    _, _, tau1 = nn.forward(weights + 1e-3 * actual, x_aug, gain, activation)
    assert (0.5 * (e0 - g * (tau1 - tau0)) ** 2 < 0.5 * e0**2).all()


def test_backprop_increment_matches_the_papers_deltas(net):
    """δ_o = e ĝ λ o(1 − o) (sigmoid, eq. 28), Δv_j = α δ_o h_j, δ_j = δ_o v_j h_j(1 − h_j),
    Δw_ij = α δ_j x_i (eqs. 31–36), for channel 0 by hand."""
    weights, x_aug, gain = net
    h, o, _ = nn.forward(weights, x_aug, gain, "sigmoid")
    e, g, alpha = np.full(N_CHANNELS, 0.4), np.ones(N_CHANNELS), np.full(N_CHANNELS, 0.5)
    increment = nn.backprop_increment(weights, x_aug, h, o, e, g, gain, alpha, "sigmoid")
    delta_o = 0.4 * 1.0 * gain[0] * o[0] * (1.0 - o[0])
    assert_allclose(increment[0, 30:33], 0.5 * delta_o * h[0], rtol=1e-14)
    assert increment[0, 33] == pytest.approx(0.5 * delta_o, rel=1e-14)
    for j in range(3):
        delta_j = delta_o * weights[0, 30 + j] * h[0, j] * (1.0 - h[0, j])
        assert_allclose(increment[0, 10 * j : 10 * j + 10], 0.5 * delta_j * x_aug[0], rtol=1e-13)


def test_lyapunov_increment_without_leakage_descends_half_s_squared(net):
    """Theorem 1's law (κ = 0) is gradient descent on ½s² for the linear-output net
    r(W) = v̄·h̃(W̃ x̃) under s = s_0 − ĝ r, with rate t_s K_W (output) and t_s K_V (hidden)."""
    weights, x_aug, _ = net
    h, _, _ = nn.forward(weights, x_aug, np.ones(N_CHANNELS), "bipolar")
    s0 = np.array([2.0, -0.5, 0.1, 5.0])
    g = np.array([1.0, 1.0, -1.0, 1.0])
    k_w, k_v, t_s = np.array([5.0, 1.0, 2.0, 0.5]), np.array([1.0, 3.0, 0.5, 2.0]), 1e-3

    def r_of(w):
        w_hidden, v_out = nn.split_weights(w)
        hidden = nn.sigmoid((w_hidden @ x_aug[:, :, None])[:, :, 0])
        return (v_out[:, :3] * hidden).sum(axis=1) + v_out[:, 3]

    r0 = r_of(weights)
    gradient = central_difference(lambda w: 0.5 * (s0 - g * (r_of(w) - r0)) ** 2, weights)
    rates = np.hstack([np.repeat(k_v[:, None], 30, axis=1), np.repeat(k_w[:, None], 4, axis=1)])
    expected = -t_s * rates * gradient
    actual = nn.lyapunov_increment(weights, x_aug, h, s0, g, k_w, k_v, np.zeros(4), t_s)
    assert_relative_error_below(actual, expected, 1e-6)


def test_lyapunov_increment_by_hand_with_leakage(net):
    """Δv̄ = t_s K_W (ĝ s h̃ − κ|s| v̄), ΔW̃_j = t_s K_V (ĝ s v_j h_j(1 − h_j) x̃ − κ|s| W̃_j)."""
    weights, x_aug, _ = net
    h, _, _ = nn.forward(weights, x_aug, np.ones(N_CHANNELS), "bipolar")
    s, g = np.full(N_CHANNELS, -3.0), np.ones(N_CHANNELS)
    k_w, k_v, kappa, t_s = np.full(4, 5.0), np.full(4, 2.0), np.full(4, 0.1), 1e-3
    actual = nn.lyapunov_increment(weights, x_aug, h, s, g, k_w, k_v, kappa, t_s)
    w = weights[0]
    h_aug = np.append(h[0], 1.0)
    assert_allclose(actual[0, 30:], t_s * 5.0 * (-3.0 * h_aug - 0.1 * 3.0 * w[30:]), rtol=1e-13)
    for j in range(3):
        hidden = (
            -3.0 * w[30 + j] * h[0, j] * (1 - h[0, j]) * x_aug[0] - 0.3 * w[10 * j : 10 * j + 10]
        )
        assert_allclose(actual[0, 10 * j : 10 * j + 10], t_s * 2.0 * hidden, rtol=1e-12)


@pytest.mark.parametrize("activation", nn.ACTIVATIONS)
def test_single_channel_float_path_equals_the_vectorised_one(net, activation):
    weights, x_aug, gain = net
    h, o, tau = nn.forward(weights, x_aug, gain, activation)
    increment = nn.layer_increments(weights, x_aug, h, np.full(N_CHANNELS, 0.37))
    for c in range(N_CHANNELS):
        h_c, o_c, tau_c = nn.forward_one(
            weights[c].tolist(), x_aug[c].tolist(), gain[c], activation
        )
        assert_allclose(h_c, h[c], rtol=1e-14)
        assert (o_c, tau_c) == (pytest.approx(o[c], rel=1e-14), pytest.approx(tau[c], rel=1e-13))
        inc_c = nn.layer_increments_one(weights[c].tolist(), x_aug[c].tolist(), h_c, 0.37)
        assert_allclose(inc_c, increment[c], rtol=1e-12, atol=1e-16)


def test_sigmoid_float_does_not_overflow():
    assert nn.sigmoid_float(-1000.0) == 0.0
    assert nn.sigmoid_float(1000.0) == 1.0
    assert math.isnan(nn.sigmoid_float(math.nan))


def test_initial_weights_are_a_seeded_pattern_over_minus_one_zero_one():
    a = nn.initial_weights(6, seed=3)
    assert a.shape == (6, nn.N_WEIGHTS)
    assert set(np.unique(a[:, :30])) == {-1.0, 0.0, 1.0}
    assert_allclose(a[:, 30:], 0.0)  # neutral output layer: a bipolar net starts at τ = 0
    assert_allclose(nn.initial_weights(6, seed=3), a)
    assert not np.array_equal(nn.initial_weights(6, seed=4), a)
    patterned = nn.initial_weights(6, seed=3, output_layer="pattern")
    assert set(np.unique(patterned)) == {-1.0, 0.0, 1.0}
    assert_allclose(nn.initial_weights(2), nn.initial_weights(2, seed=0, output_layer="zero"))
    with pytest.raises(ValueError, match=r"^output_layer must be 'zero' or 'pattern', got 'x'$"):
        nn.initial_weights(2, output_layer="x")


def test_input_scales_map_each_inputs_range_to_one():
    scale = nn.input_scale(x_range=2.0, u_range=50.0, e_range=0.5)
    assert_allclose(scale, [0.5] * 4 + [0.02] * 4 + [2.0], rtol=1e-15)
    assert_allclose(nn.JOINT_INPUT_SCALE, nn.input_scale(np.pi, 64.0, 0.1), rtol=0)


def test_augment_appends_the_bias_input_along_the_last_axis():
    assert_allclose(nn.augment([0.5, -2.0]), [0.5, -2.0, 1.0], atol=0)
    batch = nn.augment(np.arange(6.0).reshape(3, 2))
    assert batch.shape == (3, 3)
    assert_allclose(batch[:, -1], 1.0, atol=0)
    assert nn.augment([1, 2]).dtype == np.float64


@pytest.mark.parametrize(
    "scale, x_range, u_range, e_range",
    [
        (nn.JOINT_INPUT_SCALE, np.pi, 64.0, 0.1),  # rad, N·m (LWA 4P), rad
        (nn.FORCE_INPUT_SCALE, 20.0, 100.0, 10.0),  # N, N, N
    ],
)
def test_default_input_scales_keep_the_hidden_layer_off_saturation(
    scale, x_range, u_range, e_range
):
    """With the default seeded pattern and inputs anywhere in the documented ranges, the
    hidden neurons work where the sigmoid has slope: 90 % of |a_j| below 3 (σ' > 0.045)
    and under 2 % beyond 4.6 (σ' < 0.01)."""
    rng = np.random.default_rng(0)
    w_hidden, _ = nn.split_weights(nn.initial_weights(6, seed=0))
    n = 2000
    x = rng.uniform(-x_range, x_range, n)
    x_d = x + rng.uniform(-e_range, e_range, n)
    u = rng.uniform(-u_range, u_range, n)
    raw = np.column_stack([x_d, x_d, x, x, u, u, u, u, x_d - x]) * scale
    a = np.abs(np.einsum("cji,ki->kcj", w_hidden, nn.augment(raw)))
    assert np.percentile(a, 90) < 3.0
    assert (a > 4.6).mean() < 0.02
