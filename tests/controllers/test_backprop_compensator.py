"""BackpropCompensator: forward pass and delayed signals, weights as Drake state, the two
learning rules, the guard, and the payoff on a 1-DoF plant with an unknown disturbance."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from one_dof import TIME_STEP, build_pid_bench, rms
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Sine

from afp_drake.controllers import BackpropCompensator, JointPid
from afp_drake.controllers import neural_net as nn
from afp_drake.errors import AfpInputError

SCALE = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.15, 0.05, 0.25, 2.0])


def make(n, **kwargs):
    kwargs.setdefault("input_scale", SCALE)
    kwargs.setdefault("output_gain", 2.5)
    return BackpropCompensator(n, **kwargs)


class Harness:
    """The compensator alone in a Simulator with fixed inputs, stepped one sample at a time."""

    def __init__(self, dut, learning_enabled=None):
        self.dut = dut
        self.simulator = Simulator(dut)
        self.context = self.simulator.get_mutable_context()
        if learning_enabled is not None:
            dut.GetInputPort("learning_enabled").FixValue(self.context, [learning_enabled])

    def set_inputs(self, x_d, x, u_c):
        for name, value in (("x_d", x_d), ("x", x), ("u_c", u_c)):
            self.dut.GetInputPort(name).FixValue(self.context, np.atleast_1d(value))

    def out(self, name):
        return self.dut.GetOutputPort(name).Eval(self.context).copy()

    def step(self):
        """Runs the update of the current sample; time moves to the next sample."""
        self.simulator.AdvanceTo(self.context.get_time() + TIME_STEP)


def hand_tau(weights, raw, scale, gain, activation="bipolar"):
    x_aug = nn.augment(np.asarray(raw) * scale)
    return nn.forward(weights[None, :], x_aug[None, :], np.array([gain]), activation)[2][0]


def random_weights(n, seed=1):
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, nn.N_WEIGHTS))


@pytest.mark.parametrize("n", [1, 3])  # 1: the float path, 3: numpy
@pytest.mark.parametrize("activation", nn.ACTIVATIONS)
def test_output_is_the_forward_pass_of_the_papers_input_vector(n, activation):
    dut = make(n, activation=activation, learning_frozen=True)
    h = Harness(dut)
    weights = random_weights(n)
    dut.set_weights(h.context, weights)
    a = dict(x_d=np.linspace(0.1, 0.3, n), x=np.linspace(0.0, 0.1, n), u_c=np.linspace(1, 2, n))
    b = dict(x_d=np.linspace(0.2, 0.5, n), x=np.linspace(0.05, 0.2, n), u_c=np.linspace(3, 1, n))
    h.set_inputs(**a)
    # Before the first update there is no history: the delayed signals read as the current.
    tau_a = h.out("tau_nn")
    for c in range(n):
        raw = [a["x_d"][c]] * 2 + [a["x"][c]] * 2 + [a["u_c"][c]] * 4 + [a["x_d"][c] - a["x"][c]]
        assert tau_a[c] == pytest.approx(hand_tau(weights[c], raw, SCALE, 2.5, activation))
    assert_allclose(h.out("u"), a["u_c"] + tau_a, rtol=1e-15)
    h.step()
    h.set_inputs(**b)
    tau_b = h.out("tau_nn")
    for c in range(n):
        u_a = a["u_c"][c] + tau_a[c]  # u(t − t_s): the composite command of the last sample
        raw = [
            b["x_d"][c],
            a["x_d"][c],
            b["x"][c],
            a["x"][c],
            b["u_c"][c],
            a["u_c"][c],
            u_a,
            a["u_c"][c],
            b["x_d"][c] - b["x"][c],
        ]  # u(t − 2t_s): no older history yet
        assert tau_b[c] == pytest.approx(hand_tau(weights[c], raw, SCALE, 2.5, activation))
    signals = dut.get_signals(h.context)
    assert_allclose(signals["u_prev"], a["u_c"] + tau_a)
    assert_allclose(signals["x_d_prev"], a["x_d"])


@pytest.mark.parametrize("n", [1, 2])
def test_weights_are_state_editing_changes_output_and_reset_restores(n):
    dut = make(n, initial_output_layer="pattern", seed=5)
    h = Harness(dut, learning_enabled=1.0)
    h.set_inputs(np.full(n, 0.3), np.zeros(n), np.ones(n))
    initial = h.out("tau_nn")
    assert_allclose(dut.get_weights(h.context), dut.initial_weights())
    assert_allclose(dut.get_weights(h.context), nn.initial_weights(n, 5, "pattern"))
    edited = dut.get_weights(h.context)
    edited[:, -1] += 1.0  # the output bias
    dut.set_weights(h.context, edited)
    assert (np.abs(h.out("tau_nn") - initial) > 1e-3).all()
    assert_allclose(h.out("weight_norm"), np.linalg.norm(edited, axis=1))
    for _ in range(20):
        h.step()
    assert not np.allclose(dut.get_weights(h.context), dut.initial_weights())  # learned
    dut.reset(h.context)
    assert_allclose(dut.get_weights(h.context), dut.initial_weights())
    assert dut.get_signals(h.context)["primed"].max() == 0.0
    assert_allclose(h.out("tau_nn"), initial)


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("activation", nn.ACTIVATIONS)
def test_one_update_is_the_backprop_increment(n, activation):
    dut = make(n, activation=activation, learning_rate=0.3, plant_sign=-1.0)
    h = Harness(dut, learning_enabled=1.0)
    weights = random_weights(n, seed=2)
    dut.set_weights(h.context, weights)
    x_d, x, u_c = np.linspace(0.4, 0.6, n), np.linspace(0.1, -0.1, n), np.linspace(-1, 1, n)
    h.set_inputs(x_d, x, u_c)
    raw = np.column_stack([x_d, x_d, x, x, u_c, u_c, u_c, u_c, x_d - x])
    x_aug = nn.augment(raw * SCALE)
    gain = np.full(n, 2.5)
    hidden, o, _ = nn.forward(weights, x_aug, gain, activation)
    expected = weights + nn.backprop_increment(
        weights, x_aug, hidden, o, x_d - x, np.full(n, -1.0), gain, np.full(n, 0.3), activation
    )
    h.step()
    assert_allclose(dut.get_weights(h.context), expected, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("n", [1, 2])
def test_error_clip_bounds_the_learning_signal_only(n):
    """With error_clip c, a step under a large error is the step at e = ±c; the forward
    pass (whose input vector holds the true e) is unchanged."""
    clip = 0.05
    dut = make(n, learning_rate=0.3, error_clip=clip)
    h = Harness(dut, learning_enabled=1.0)
    weights = random_weights(n, seed=4)
    dut.set_weights(h.context, weights)
    x_d, x, u_c = np.linspace(0.4, 0.6, n), np.linspace(-0.3, -0.2, n), np.linspace(-1, 1, n)
    h.set_inputs(x_d, x, u_c)
    raw = np.column_stack([x_d, x_d, x, x, u_c, u_c, u_c, u_c, x_d - x])
    x_aug = nn.augment(raw * SCALE)
    gain = np.full(n, 2.5)
    hidden, o, tau = nn.forward(weights, x_aug, gain, "bipolar")
    assert_allclose(h.out("tau_nn"), tau, rtol=1e-13)
    e_clipped = np.clip(x_d - x, -clip, clip)
    assert (np.abs(x_d - x) > clip).all(), "the test needs errors over the clip"
    expected = weights + nn.backprop_increment(
        weights, x_aug, hidden, o, e_clipped, np.ones(n), gain, np.full(n, 0.3), "bipolar"
    )
    h.step()
    assert_allclose(dut.get_weights(h.context), expected, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("learning_enabled, frozen", [(0.0, False), (1.0, True), (None, True)])
def test_learning_is_gated_and_can_be_frozen(n, learning_enabled, frozen):
    dut = make(n, learning_frozen=frozen)
    h = Harness(dut, learning_enabled=learning_enabled)
    h.set_inputs(np.full(n, 0.5), np.zeros(n), np.ones(n))
    for _ in range(5):
        h.step()
    assert_allclose(dut.get_weights(h.context), dut.initial_weights())
    assert dut.get_signals(h.context)["primed"].min() == 1.0  # the delays still shift
    dut.set_parameter(h.context, "learning_frozen", 0.0)
    if learning_enabled is not None:
        dut.GetInputPort("learning_enabled").FixValue(h.context, [1.0])
    h.step()
    assert not np.allclose(dut.get_weights(h.context), dut.initial_weights())


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("error_clip", [np.inf, 0.05])
def test_lyapunov_update_is_theorem_1_discretised(n, error_clip):
    """With an error clip, |s| is clipped at Λ·error_clip (here s = 10.56 /s, the clip
    4 · 0.05 = 0.2 /s binds); without one, the law as written."""
    dut = make(
        n,
        update_rule="lyapunov",
        sliding_gain=4.0,
        gain_output=6.0,
        gain_hidden=2.0,
        leakage=0.05,
        error_clip=error_clip,
    )
    h = Harness(dut)
    weights = random_weights(n, seed=3)
    dut.set_weights(h.context, weights)
    first = dict(x_d=np.full(n, 0.2), x=np.full(n, 0.1), u_c=np.full(n, 1.0))
    h.set_inputs(**first)
    h.step()  # primes the history (ė = 0 on the first sample)
    weights = dut.get_weights(h.context)
    second = dict(x_d=np.full(n, 0.25), x=np.full(n, 0.11), u_c=np.full(n, 1.5))
    h.set_inputs(**second)
    tau_first = dut.get_signals(h.context)["u_prev"] - first["u_c"]
    raw = np.column_stack(
        [
            second["x_d"],
            first["x_d"],
            second["x"],
            first["x"],
            second["u_c"],
            first["u_c"],
            first["u_c"] + tau_first,
            first["u_c"],
            second["x_d"] - second["x"],
        ]
    )
    x_aug = nn.augment(raw * SCALE)
    hidden, _, _ = nn.forward(weights, x_aug, np.full(n, 2.5), "bipolar")
    e, e_prev = 0.25 - 0.11, 0.2 - 0.1
    s = np.full(n, (e - e_prev) / TIME_STEP + 4.0 * e)  # s = ė + Λe
    s = np.minimum(s, 4.0 * error_clip)
    expected = weights + nn.lyapunov_increment(
        weights,
        x_aug,
        hidden,
        s,
        np.ones(n),
        np.full(n, 6.0),
        np.full(n, 2.0),
        np.full(n, 0.05),
        TIME_STEP,
    )
    h.step()
    assert_allclose(dut.get_weights(h.context), expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("e_after, expected", [(0.5, 1.0), (1.5, -1.0)])
def test_plant_sign_estimate(n, e_after, expected):
    """ĝ = sign((e(t−t_s) − e(t)) (u(t−t_s) − u(t−2t_s))), held while u does not change.
    Frozen with v̄ = 0, τ_nn = 0 and u = u_c."""
    dut = make(n, estimate_plant_sign=True, learning_frozen=True)
    h = Harness(dut)
    # (e, u) per sample: u steps up at sample 1, e answers at sample 2.
    for e, u in ((1.0, 0.0), (1.0, 2.0), (e_after, 2.0)):
        h.set_inputs(np.full(n, e), np.zeros(n), np.full(n, u))
        h.step()
    assert_allclose(dut.get_signals(h.context)["plant_sign"], expected)
    h.set_inputs(np.full(n, 3.0), np.zeros(n), np.full(n, 2.0))  # u unchanged: held
    h.step()
    assert_allclose(dut.get_signals(h.context)["plant_sign"], expected)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("n", [1, 6])
@pytest.mark.parametrize("where", ["x", "u_c", "weight", "big_weight"])
def test_guard_never_lets_a_non_finite_or_diverged_channel_through(n, where):
    dut = make(n)
    h = Harness(dut, learning_enabled=1.0)
    bad = n - 1  # the channel we break
    x_d, x, u_c = np.full(n, 0.5), np.zeros(n), np.ones(n)
    if where == "x":
        x[bad] = np.nan
    elif where == "u_c":
        u_c[bad] = np.inf
    h.set_inputs(x_d, x, u_c)
    weights = dut.initial_weights()
    weights[:, 30:] = 0.5  # a live output layer, so τ_nn ≠ 0 on healthy channels
    if where == "weight":
        weights[bad, 3] = np.nan
    elif where == "big_weight":
        weights[bad, 3] = 1e6
    dut.set_weights(h.context, weights)
    for _ in range(3):
        tau = h.out("tau_nn")
        assert np.isfinite(tau).all()
        h.step()
    flags = h.out("diverged")
    assert flags[bad] == 1.0
    assert (flags[:bad] == 0.0).all()
    tau = h.out("tau_nn")
    assert tau[bad] == 0.0
    assert (tau[:bad] != 0.0).all()
    # Learning stopped on the bad channel: its weights are the ones it was given.
    assert_allclose(dut.get_weights(h.context)[bad], weights[bad], equal_nan=True)
    if bad > 0:  # the healthy channels went on learning
        assert not np.allclose(dut.get_weights(h.context)[:bad], weights[:bad])
    # Latched until reset, even with good inputs again.
    h.set_inputs(np.full(n, 0.5), np.zeros(n), np.ones(n))
    h.step()
    assert h.out("diverged")[bad] == 1.0
    dut.reset(h.context)
    assert h.out("diverged").max() == 0.0


def test_float_path_equals_numpy_path_over_a_run():
    """n = 1 runs on floats; the same net as channel 0 of n = 2 runs on numpy."""
    one, two = make(1, seed=9), make(2, seed=9)
    h1, h2 = Harness(one, 1.0), Harness(two, 1.0)
    two.set_weights(h2.context, np.vstack([one.initial_weights()] * 2))
    rng = np.random.default_rng(0)
    for _ in range(300):
        x_d, x, u_c = rng.normal(size=3)
        h1.set_inputs(x_d, x, u_c)
        h2.set_inputs([x_d, x_d], [x, x], [u_c, u_c])
        assert h1.out("tau_nn")[0] == pytest.approx(h2.out("tau_nn")[0], rel=1e-12, abs=1e-14)
        h1.step()
        h2.step()
    assert_allclose(one.get_weights(h1.context)[0], two.get_weights(h2.context)[0], rtol=1e-10)


# --- the payoff: a 1-DoF plant with an unknown constant disturbance -------------------------
DISTURBANCE = 5.0  # N, unknown to the controller
DURATION = 5.0
NN_SETTINGS = dict(output_gain=10.0, learning_rate=0.02)  # see run_one_dof below


def run_one_dof(nn_kwargs=None):
    """RMS of q_d − q over the run: PID (paper gains) alone or with the position NN.

    Reference q_d = 0.1 sin(2t). The NN gets λ = 10 N (twice the disturbance) and α = 0.02:
    the backprop law acts like an extra integral gain ≈ α λ² (1 + Σh²)/(4 t_s) ≈ 900 N/(m·s),
    which these PID gains on a 1 kg mass tolerate (the paper's α = 0.5 would be ≈ 22000 and
    makes the loop ring).
    """
    pid = JointPid([70.0], [0.5], [30.0])
    dut = None if nn_kwargs is None else BackpropCompensator(1, **nn_kwargs)
    builder = DiagramBuilder()
    sine = builder.AddSystem(Sine([0.1], [2.0], [0.0]))  # outputs q_d, v_d, a_d
    bench = build_pid_bench(
        pid,
        sine.get_output_port(0),
        sine.get_output_port(1),
        dut,
        disturbance=DISTURBANCE,
        builder=builder,
    )
    simulator = Simulator(bench.diagram)
    simulator.AdvanceTo(DURATION)
    log = bench.state_log.FindLog(simulator.get_context())
    error = 0.1 * np.sin(2.0 * log.sample_times()) - log.data()[0]
    result = {"rms": rms(error), "final": np.abs(error[-1000:]).max()}
    if dut is not None:
        dut_context = dut.GetMyContextFromRoot(simulator.get_context())
        result["diverged"] = dut.GetOutputPort("diverged").Eval(dut_context)[0]
    return result


@pytest.fixture(scope="module")
def pid_alone():
    return run_one_dof()


def test_pid_plus_nn_beats_pid_alone_five_times(pid_alone):
    with_nn = run_one_dof(dict(NN_SETTINGS))
    assert with_nn["diverged"] == 0.0
    assert with_nn["rms"] * 5.0 <= pid_alone["rms"], (with_nn, pid_alone)


def test_with_learning_frozen_the_nn_does_not_help(pid_alone):
    frozen = run_one_dof(dict(NN_SETTINGS, learning_frozen=True))
    # v̄ = 0 at start: a frozen bipolar net outputs 0, the loop is the PID's.
    assert frozen["rms"] == pytest.approx(pid_alone["rms"], rel=1e-9)


def test_lyapunov_rule_also_compensates_the_disturbance(pid_alone):
    # The rule's defaults: Λ = 5 /s, K_W = 5, K_V = 1, κ = 0 (the paper's law).
    lyapunov = run_one_dof(dict(output_gain=10.0, update_rule="lyapunov"))
    assert lyapunov["diverged"] == 0.0
    assert lyapunov["rms"] * 5.0 <= pid_alone["rms"], (lyapunov, pid_alone)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(n_channels=0), "n_channels"),
        (dict(n_channels=2.0), "n_channels"),
        (dict(n_channels=2, activation="relu"), "activation"),
        (dict(n_channels=2, update_rule="adam"), "update_rule"),
        (dict(n_channels=2, input_scale=[1.0] * 8), "input_scale"),
        (dict(n_channels=2, output_gain=[1.0, -1.0]), "output_gain"),
        (dict(n_channels=2, learning_rate=-0.5), "learning_rate"),
        (dict(n_channels=2, plant_sign=0.5), "plant_sign"),
        (dict(n_channels=2, weight_bound=0.0), "weight_bound"),
        (dict(n_channels=2, initial_output_layer="random"), "initial_output_layer"),
        (dict(n_channels=2, update_rule="lyapunov", leakage=-1.0), "leakage"),
    ],
)
def test_bad_arguments_raise_one_clear_error(kwargs, name):
    n = kwargs.pop("n_channels")
    with pytest.raises(AfpInputError, match=f"BackpropCompensator: {name}"):
        BackpropCompensator(n, **kwargs)


def test_set_weights_checks_the_shape():
    dut = make(2)
    with pytest.raises(AfpInputError, match="weights must have shape"):
        dut.set_weights(dut.CreateDefaultContext(), np.zeros((3, nn.N_WEIGHTS)))


def test_given_initial_weights_are_the_start_and_what_reset_restores():
    start = nn.initial_weights(2, 7, "pattern") + 0.25
    dut = make(2, initial_weights=start, seed=5)
    h = Harness(dut, learning_enabled=1.0)
    assert_allclose(dut.get_weights(h.context), start)  # not the seed's pattern
    assert_allclose(dut.initial_weights(), start)
    assert not np.allclose(start, nn.initial_weights(2, 5, "zero"))
    h.set_inputs(np.full(2, 0.3), np.zeros(2), np.ones(2))
    for _ in range(10):
        h.step()
    dut.reset(h.context)
    assert_allclose(dut.get_weights(h.context), start)
    start[0, 0] = 99.0  # the block keeps its own copy
    assert dut.initial_weights()[0, 0] != 99.0


@pytest.mark.parametrize("bad", [np.zeros((3, nn.N_WEIGHTS)), np.full((2, nn.N_WEIGHTS), np.nan)])
def test_initial_weights_must_be_n_by_34_finite(bad):
    with pytest.raises(AfpInputError, match="initial_weights must be 2 × 34 finite"):
        make(2, initial_weights=bad)
