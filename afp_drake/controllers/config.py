"""The controller's configuration as data (docs/design.md §3): the joint PID, the force PI,
the two NN compensators and how they are mixed, with the paper's values as defaults, the
controller presets' names and gains, and each config's own `validate()`."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from afp_drake.controllers.joint_pid import ANTI_WINDUP
from afp_drake.controllers.neural_net import FORCE_INPUT_SCALE, JOINT_INPUT_SCALE
from afp_drake.errors import AfpInputError, check_vector

CONTROLLERS = ("pid", "pid-nn", "pid-tuned", "pid-tuned-nn", "pid-nn-lyapunov")


#: What each controller preset is (`--help`, docs/cli.md, the run summary).
#: controller.friction_velocity: the velocity the friction model is evaluated at.
FRICTION_VELOCITIES = ("desired", "measured")
CONTROLLER_HELP = {
    "pid": "PID/PI, the paper's joint PID gains",
    "pid-nn": "PID/PI + NN compensators, the paper's joint PID gains",
    "pid-tuned": "PID/PI, tuned joint gains (K_p twice the paper's, K_i 5), no NN",
    "pid-tuned-nn": "PID/PI + NN compensators on the tuned joint gains",
    "pid-nn-lyapunov": "PID/PI + NN compensators learning by Theorem 1's Lyapunov law (tuned "
    "constants), the paper's joint PID gains",
}


#: The tuned PID/PI baseline (docs/results.md "A tuned PID/PI baseline"): the sweep
#: `afp-drake sweep --scenario II --test 3 --controller pid --grid controller.pid.ki=0.5,5,50
#: --grid controller.pid.kp=paper,2×paper`; the best path error with the contact force
#: within 5 % of f_d is K_i = 5, K_p twice the paper's (4.30 mm, 4.23 % against 11.92 mm,
#: 28.0 % with the paper's gains). K_d and the force PI as the paper's preset.
TUNED_PID_GAINS = {"kp": [140.0, 140.0, 80.0, 80.0, 80.0, 80.0], "ki": [5.0] * 6}


#: The Lyapunov law's constants of `pid-nn-lyapunov` per net (NnConfig fields, one value
#: for every channel), docs/results.md "The Lyapunov rule, tuned": two sweeps on Scenario II
#: Test 3 (|s| clipped at Λ·error_clip). Without leakage the force net's weights grow through the
#: pass (‖W‖ 17-36) and, unclipped, the law tripped the divergence guard (‖W‖ 198); with
#: κ = 1 in both nets no weight grows. Then, as for pid-tuned, the best path with the
#: contact force within 5 % of f_d: K_W 20 (K_W 5: 0.7 mm, 1.2 %; 50: 0.12 mm, 4.6 %),
#: K_V 1. The force net keeps its initial weights (its leakage outweighs its learning).
LYAPUNOV_NN = {
    "nn_position": {"sliding_gain": 5.0, "gain_output": 20.0, "gain_hidden": 1.0, "leakage": 1.0},
    "nn_force": {"sliding_gain": 5.0, "gain_output": 5.0, "gain_hidden": 1.0, "leakage": 1.0},
}


def uses_nn(controller: str) -> bool:
    """Whether a controller preset has the two NN compensators."""
    return controller.endswith("-nn") or controller.endswith("-nn-lyapunov")


#: The position nets' input scales: the generic joint scales with e(t) at 3000 /rad.
POSITION_INPUT_SCALE = tuple(float(x) for x in JOINT_INPUT_SCALE[:8]) + (3000.0,)


@dataclass
class PidConfig:
    """Joint PID (docs/design.md §3), paper gains.

    anti_windup: "clamp", "back_calculation" or "none".
    """

    kp: list[float] = field(default_factory=lambda: [70.0, 70.0, 40.0, 40.0, 40.0, 40.0])  # N·m/rad
    ki: list[float] = field(default_factory=lambda: [0.5] * 6)  # N·m/(rad·s)
    kd: list[float] = field(default_factory=lambda: [30.0] * 6)  # N·m·s/rad
    anti_windup: str = "clamp"  # "clamp", "back_calculation" or "none"

    def validate(self, prefix: str = "controller.pid") -> None:
        """Checks every field; one AfpInputError naming `prefix`.field."""
        for name in ("kp", "ki", "kd"):
            check_vector(f"{prefix}.{name}", getattr(self, name), 6, nonnegative=True)
        if self.anti_windup not in ANTI_WINDUP:
            raise AfpInputError(
                f"{prefix}.anti_windup = {self.anti_windup!r}; use {', '.join(ANTI_WINDUP)}"
            )


@dataclass
class ForcePiConfig:
    """Force PI (docs/design.md §3). In task mode (the default) one channel: a force along the
    normal, N per N. The paper's diag(90, 90, 60, 60, 60, 60) are N·m per N on joints
    (joint mode); as a force-to-force gain 90 rings the compliant contact (the loop
    closes at ~900 rad/s through a 1 ms sample). K_pf = 4 settles the normal force
    without overshoot on this roller (a sweep of 1, 2, 4 gave force RMSE 5.7, 4.5, 3.4 %
    in Scenario II Test 1).

    K_if = 10 (the paper's 0.2 until the disturbance moved to the arm side of the sensor,
    docs/design.md §2): the force loop must now reject Scenario II's wrench, up to ~10 N
    along the normal, which it does not measure; with K_if = 0.2 (an integral time of
    K_pf/K_if = 20 s against a 31 s period) the contact force sagged to 8.7 N. Sweep,
    Scenario II Test 3 PID+NN, touch-down on, contact force RMSE: K_if 0.2 → 8.28 %,
    3 → 2.22 %, 10 → 1.12 % (with the old fast landing: 0.2 → 8.60, 1 → 5.33,
    3 → 3.77, 10 → 3.12 %). PID and PID+NN use the same gains."""

    kp: list[float] = field(default_factory=lambda: [4.0])  # N/N (joint mode: N·m/N, 6 values)
    ki: list[float] = field(default_factory=lambda: [10.0])  # N/(N·s) (joint mode: 6 values)
    integral_limit: float = 100.0  # N·s

    def validate(self, prefix: str = "controller.force_pi", n: int = 1) -> None:
        """Checks every field for `n` channels; one AfpInputError naming `prefix`.field."""
        for name in ("kp", "ki"):
            check_vector(f"{prefix}.{name}", getattr(self, name), n, nonnegative=True)
        if not self.integral_limit > 0:  # inf (no clamp) is allowed, NaN is not
            raise AfpInputError(
                f"{prefix}.integral_limit = {self.integral_limit!r} must be > 0 N·s (inf: none)"
            )


@dataclass
class NnConfig:
    """One BackpropCompensator (docs/design.md §3): λ (output_gain), α or β (learning_rate).

    Defaults are the position nets' (the force net's are in ControllerConfig). Why they
    differ from the paper's α = β = 0.5 (measured on this plant, see docs/results.md):
    * the backprop step acts like an integral gain ≈ 0.44·α·λ²/t_s: at α = 0.5, λ = 10 that
      is ~22,000 N·m/(rad·s), and with the paper's PID gains and the LWA 4P's reflected
      rotor inertias the loop chatters at ±10 N·m and the nets saturate, where
      o(1 − o) → 0 and they never unlearn. α = 0.03 (J1-J4) and 0.15 (J5, J6) keep the
      loop damped and learn the roller's sliding friction (μ·f_d = 3 N) quickly after
      touch-down: the roller lands with J5 ~15 mrad past its target (the nets' wind-up
      over the approach) and the soft PID cannot pull it back against the friction
      alone (Scenario II Test 1, one pass, contact RMSE: α ×1 0.312 mm, ×2 0.258 mm,
      ×3 0.239 mm);
    * the error input e(t) is scaled by 3000 /rad (1 mrad → 3), so the hidden layer sees
      the small in-contact errors; with the 0.1 rad of the generic scale the nets barely
      react to them (a sweep of 10, 100, 300, 1000, 3000 gave contact RMSE 1.9, 1.4,
      0.89, 0.58, 0.46 mm in Scenario II Test 1);
    * error_clip bounds the learning speed under the 0.17 m initial error.
    """

    #: λ per channel, units of the branch's command (N·m position, N force)
    output_gain: list[float] = field(default_factory=lambda: [10.0] * 4 + [5.0] * 2)
    #: α (position) or β (force) per channel of the backprop law (paper: 0.5)
    learning_rate: list[float] = field(default_factory=lambda: [0.03] * 4 + [0.15] * 2)
    activation: str = "bipolar"  # "bipolar" λ(2σ − 1) or "sigmoid" λσ (the paper's)
    update_rule: str = "backprop"  # "backprop" (paper eqs. 23–36) or "lyapunov" (Theorem 1)
    #: factors of the 9 inputs [x_d, x_d⁻, x, x⁻, u_c, u_c⁻, u⁻, u⁻⁻, e] (1/unit)
    input_scale: list[float] = field(default_factory=lambda: list(POSITION_INPUT_SCALE))
    estimate_plant_sign: bool = False  # estimate ĝ = sign(−Δe/Δu) online instead of +1
    weight_bound: float = 100.0  # |w| above which a channel is declared diverged
    seed: int = 0  # seed of the initial {−1, 0, 1} weight pattern
    #: |e| the learning step uses is clipped here (units of e; [] means no clip: the
    #: paper's law). See BackpropCompensator.
    error_clip: list[float] = field(default_factory=lambda: [0.01] * 6)
    #: update_rule "lyapunov" only (Theorem 1, docs/design.md §3.7), per channel: Λ of the
    #: sliding error s = ė + Λe (1/s), K_W and K_V (1/s per unit of s) and Lewis's
    #: e-modification leakage κ (dimensionless; 0 is the paper's law). Empty: the block's
    #: defaults (Λ 5, K_W 5, K_V 1, κ 0). The preset `pid-nn-lyapunov` sets tuned values
    #: (LYAPUNOV_NN).
    sliding_gain: list[float] = field(default_factory=list)  # Λ, 1/s ("lyapunov")
    gain_output: list[float] = field(default_factory=list)  # K_W, 1/s per unit of s
    gain_hidden: list[float] = field(default_factory=list)  # K_V, 1/s per unit of s
    leakage: list[float] = field(default_factory=list)  # κ, e-modification (0: paper's)

    def validate(self, prefix: str, n: int) -> None:
        """Checks every field for `n` channels; one AfpInputError naming `prefix`.field."""
        check_vector(f"{prefix}.output_gain", self.output_gain, n, positive=True)
        check_vector(f"{prefix}.learning_rate", self.learning_rate, n, nonnegative=True)
        check_vector(f"{prefix}.input_scale", self.input_scale, 9, nonnegative=True)
        if self.error_clip:
            check_vector(f"{prefix}.error_clip", self.error_clip, n, positive=True)
        if self.activation not in ("sigmoid", "bipolar"):
            raise AfpInputError(
                f"{prefix}.activation = {self.activation!r}; use 'sigmoid' or 'bipolar'"
            )
        if self.update_rule not in ("backprop", "lyapunov"):
            raise AfpInputError(
                f"{prefix}.update_rule = {self.update_rule!r}; use 'backprop' or 'lyapunov'"
            )
        for name in ("sliding_gain", "gain_output", "gain_hidden", "leakage"):
            if getattr(self, name):
                check_vector(f"{prefix}.{name}", getattr(self, name), n, nonnegative=True)


@dataclass
class ControllerConfig:
    """The hybrid controller: PID (+ NN) on joints, PI (+ NN) on force, mixed by S."""

    #: "pid", "pid-nn", "pid-tuned", "pid-tuned-nn" or "pid-nn-lyapunov" (CONTROLLER_HELP);
    #: names the preset
    type: str = "pid-nn"
    f_d: float = 10.0  # N, desired normal force
    selection_mode: str = "task"  # "task" or "joint" (paper-literal)
    #: joint mode only: 1 for the joints under force control.
    joint_selection: list[float] = field(default_factory=lambda: [0.0, 1.0, 1.0, 0.0, 1.0, 0.0])
    mixer_damping: float = 0.01  # μ of the damped pseudo-inverse of J_C (m, rad)
    #: Feed-forward gravity compensation g(q) of arm + head (docs/design.md §3.11: the PID
    #: alone would sag 0.44 rad on J2 under the paper's gains).
    gravity_compensation: bool = True
    #: Feed-forward of the identified joint friction on q̇_d (FrictionFeedforward; needs
    #: cell.identified.friction_*: afp-drake commission or simulate --commission).
    friction_feedforward: bool = False
    friction_smoothing_velocity: float = 0.02  # rad/s, v_ε of the feed-forward's tanh
    #: The joint velocity the friction model is evaluated at: "desired" (q̇_d, a pure
    #: feed-forward, zero while the reference rests) or "measured" (the encoders' q̇, as
    #: the PID's derivative reads it: model-based friction compensation, which also acts
    #: while a joint creeps against the reference at rest).
    friction_velocity: str = "desired"
    #: The nets' weights to start from: a run's weights.npz (its nets' weights at its end),
    #: as a cell laying courses in sequence carries them (`afp-drake ply --chained`);
    #: empty: the seeded initial pattern (`nn_*.seed`).
    initial_weights: str = ""
    #: Feed-forward of the reference's rigid-body dynamics on the controller's model,
    #: M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + D q̇_d (controllers.dynamics_feedforward), computed
    #: before the run from the planned q_d(t); not in the paper (docs/design.md §3.13).
    dynamics_feedforward: bool = True
    #: The generalized-momentum disturbance observer (DisturbanceObserver): the joint-side
    #: disturbance torque estimated on the controller's model and the F/T reading, and
    #: cancelled.
    disturbance_observer: bool = True
    observer_bandwidth: float = 30.0  # rad/s, K_O of every joint (its low-pass)
    observer_gain: float = 1.0  # the share of the estimate cancelled, 0–1
    #: Task mode: add f_d itself to the force branch's command (u_f = f_d + PI (+ NN)), the
    #: force that holds the roller at f_d, so that the PI and the force net work on the
    #: error only (without it the force net's output learns f_d and sits at its bound).
    force_feedforward: bool = False
    contact_f_on: float = 0.5  # N, contact detected above
    contact_f_off: float = 0.2  # N, contact lost below
    #: samples the force must call for a switch (the F/T reading carries the tool's
    #: inertia in fast free motion: several N for the 1 kg head)
    contact_dwell: int = 10
    #: N, the force set-point at the end of the controlled unload at each course's end
    #: (trajectory.unload_time): f_d ramps down to it before the retract begins, above
    #: contact_f_off so that the roller still presses when force control hands over.
    unload_force: float = 1.0
    #: s, the mixer's bumpless handover when force control ends (SelectionMixer): the
    #: torque along the normal fades out instead of stepping (0: the paper's switch).
    handover_time: float = 0.3
    #: Put C's course reference at the roller's compression under f_d (calibrated on the
    #: press rig), so the position branch does not fight the force branch along the normal.
    reference_at_compression: bool = True
    #: Task mode: remove the error along the force-controlled directions from the
    #: position branch's reference (no wind-up of its integrators along the normal).
    select_position_error: bool = True
    pid: PidConfig = field(default_factory=PidConfig)
    force_pi: ForcePiConfig = field(default_factory=ForcePiConfig)
    nn_position: NnConfig = field(default_factory=NnConfig)
    nn_force: NnConfig = field(
        default_factory=lambda: NnConfig(
            output_gain=[10.0],
            learning_rate=[0.005],
            input_scale=[float(x) for x in FORCE_INPUT_SCALE],
            error_clip=[2.0],
        )
    )

    def validate(self) -> None:
        """Checks every field; raises one AfpInputError naming the first bad one."""
        if self.initial_weights and not Path(self.initial_weights).is_file():
            raise AfpInputError(
                f"controller.initial_weights = {self.initial_weights!r}: no such file (a "
                "run's weights.npz, or empty for the seeded pattern)"
            )
        v = self.friction_smoothing_velocity
        if not (np.isfinite(v) and 1e-4 <= v <= 1.0):
            raise AfpInputError(
                f"controller.friction_smoothing_velocity = {v!r} must be in [1e-4, 1] rad/s"
            )
        if self.friction_velocity not in FRICTION_VELOCITIES:
            raise AfpInputError(
                f"controller.friction_velocity = {self.friction_velocity!r} must be one of "
                f"{', '.join(FRICTION_VELOCITIES)}"
            )
        w = self.observer_bandwidth
        if not (np.isfinite(w) and 0 < w <= 500.0):
            raise AfpInputError(f"controller.observer_bandwidth = {w!r} must be in (0, 500] rad/s")
        g = self.observer_gain
        if not (np.isfinite(g) and 0 <= g <= 1):
            raise AfpInputError(f"controller.observer_gain = {g!r} must be in [0, 1]")
        if self.force_feedforward and self.selection_mode != "task":
            raise AfpInputError(
                "controller.force_feedforward adds f_d along the contact normal: it needs "
                "controller.selection_mode = 'task'"
            )
        if self.type not in CONTROLLERS:
            raise AfpInputError(
                f"controller.type = {self.type!r}; use one of {', '.join(CONTROLLERS)}"
            )
        if self.selection_mode not in ("task", "joint"):
            raise AfpInputError(
                f"controller.selection_mode = {self.selection_mode!r}; use 'task' or 'joint'"
            )
        if not (np.isfinite(self.f_d) and self.f_d > 0):
            raise AfpInputError(f"controller.f_d = {self.f_d!r} must be > 0 N")
        if not (np.isfinite(self.unload_force) and 0 <= self.unload_force <= self.f_d):
            raise AfpInputError(
                f"controller.unload_force = {self.unload_force!r} must be in "
                f"[0, f_d = {self.f_d}] N"
            )
        if not (np.isfinite(self.handover_time) and 0 <= self.handover_time <= 10):
            raise AfpInputError(
                f"controller.handover_time = {self.handover_time!r} must be in [0, 10] s"
            )
        self.pid.validate("controller.pid")
        n_force = 1 if self.selection_mode == "task" else 6
        self.force_pi.validate("controller.force_pi", n_force)
        if not (np.isfinite(self.mixer_damping) and self.mixer_damping > 0):
            raise AfpInputError(f"controller.mixer_damping = {self.mixer_damping!r} must be > 0")
        check_vector("controller.joint_selection", self.joint_selection, 6)
        self.nn_position.validate("controller.nn_position", 6)
        self.nn_force.validate("controller.nn_force", n_force)
        if int(self.contact_dwell) != self.contact_dwell or self.contact_dwell < 1:
            raise AfpInputError(
                f"controller.contact_dwell = {self.contact_dwell!r} must be an integer ≥ 1"
            )
        if not (0 <= self.contact_f_off < self.contact_f_on):
            raise AfpInputError(
                f"controller.contact_f_off = {self.contact_f_off} must be ≥ 0 and below "
                f"contact_f_on = {self.contact_f_on}"
            )
