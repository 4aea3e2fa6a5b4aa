"""Run configuration as data: dataclasses that load from and save to YAML with Drake's
typed YAML (`yaml_load_typed` / `yaml_dump_typed`), the paper's values as defaults, and
one preset per scenario / test / controller (docs/design.md §5).

    config = preset("II", test=3, controller="pid-nn")
    save_config(config, "run/config.yaml")
    config = load_config("run/config.yaml")

`validate_config` checks every field before anything is built; each problem raises one
`AfpInputError` that names the field and what would be valid.
"""

# No `from __future__ import annotations`: Drake's YAML loader reads the field types at
# run time and needs them as types, not strings.
import copy
import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed

from afp_drake.cell.disturbances import TowTensionConfig
from afp_drake.cell.ft_sensor import FtSensorConfig
from afp_drake.cell.plant import (
    PROJECT_ROOT,
    CellConfig,
    PartConfig,
    missing_part_message,
    part_stl_path,
    validate_cell_config,
)
from afp_drake.cell.workpiece import SCENARIO_COURSES
from afp_drake.controllers.neural_net import FORCE_INPUT_SCALE, JOINT_INPUT_SCALE
from afp_drake.errors import AfpInputError
from afp_drake.planning.trajectory import TrajectoryConfig

CONTROLLERS = ("pid", "pid-nn", "pid-tuned", "pid-tuned-nn", "pid-nn-lyapunov")
#: What each controller preset is (`--help`, the README, the run summary).
CONTROLLER_HELP = {
    "pid": "PID/PI, the paper's joint PID gains",
    "pid-nn": "PID/PI + NN compensators, the paper's joint PID gains",
    "pid-tuned": "PID/PI, tuned joint gains (K_p twice the paper's, K_i 5), no NN",
    "pid-tuned-nn": "PID/PI + NN compensators on the tuned joint gains",
    "pid-nn-lyapunov": "PID/PI + NN compensators learning by Theorem 1's Lyapunov law (tuned "
    "constants), the paper's joint PID gains",
}
#: The tuned PID/PI baseline (README "A tuned PID/PI baseline"): the sweep
#: `afp-drake sweep --scenario II --test 3 --controller pid --grid controller.pid.ki=0.5,5,50
#: --grid controller.pid.kp=paper,2×paper`; the best path error with the contact force
#: within 5 % of f_d is K_i = 5, K_p twice the paper's (4.30 mm, 4.23 % against 11.92 mm,
#: 28.0 % with the paper's gains). K_d and the force PI as the paper's preset.
TUNED_PID_GAINS = {"kp": [140.0, 140.0, 80.0, 80.0, 80.0, 80.0], "ki": [5.0] * 6}


#: The Lyapunov law's constants of `pid-nn-lyapunov` per net (NnConfig fields, one value
#: for every channel), README "The Lyapunov rule, tuned": two sweeps on Scenario II Test 3
#: (|s| clipped at Λ·error_clip). Without leakage the force net's weights grow through the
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


SCENARIOS = ("I", "II")
#: The scenario of a user's part (`afp-drake simulate --part PART.stl`): its own courses,
#: planned as `afp-drake paths` plans them, laid under the paper's controller.
PART_SCENARIO = "part"
#: Every scenario name scenario.name takes.
SCENARIO_NAMES = (*SCENARIOS, PART_SCENARIO)
#: scenario.courses for every course of the part.
ALL_COURSES = "all"
TESTS = (1, 2, 3)
#: The run when nothing names one: the CLI, a config file without a scenario, preset().
DEFAULT_SCENARIO, DEFAULT_TEST, DEFAULT_CONTROLLER = "II", 3, "pid-nn"
#: Longest run planned: the courses are planned (IK) and the log is kept in memory, about
#: 0.8 kB a sample (0.5 GB for 600 s at 1 ms); the paper's runs are 200 s.
MAX_DURATION_S = 600.0
#: Most log samples a run may hold (duration / log_period).
MAX_LOG_SAMPLES = 1e6
#: Scenario II perturbation amplitude per test (docs/design.md §2: A ∈ {0, 1, 5} N).
TEST_AMPLITUDE_N = {1: 0.0, 2: 1.0, 3: 5.0}
#: Where Scenario II's wrench may act (PerturbationConfig.site).
PERTURBATION_SITES = ("arm", "head")
#: The paper's initial tool positions (docs/design.md §5), m.
PAPER_INITIAL_POSITION = {"I": [0.40, 0.20, 0.32], "II": [0.40, 0.10, 0.45]}
#: The same starts relative to T1's start, in world axes (m). Both paper errors hold only
#: if T1 starts 4.357 mm straight below the Scenario I start, i.e. at (0.40, 0.20,
#: 0.315643): then |(0.40, 0.10, 0.45) − start| = 0.167487 m. Our blade cannot sit that
#: high within the arm's reach, so the scenarios keep these offsets from our T1 start
#: (docs/design.md §4), which reproduces the paper's initial errors exactly.
PAPER_INITIAL_OFFSET = {"I": [0.0, 0.0, 0.004357], "II": [0.0, -0.10, 0.134357]}
#: The paper's initial position errors, m (reported against ours).
PAPER_INITIAL_ERROR = {"I": 0.004357, "II": 0.167486}
#: The position nets' input scales: the generic joint scales with e(t) at 3000 /rad.
POSITION_INPUT_SCALE = tuple(float(x) for x in JOINT_INPUT_SCALE[:8]) + (3000.0,)
#: The bundled blade, relative to the project root (so config.yaml is portable).
BLADE_STL_REL = "data/blade_section.stl"
#: Courses of the bundled blade's default plan (T01-T41; tests/test_workpiece.py).
BLADE_COURSES = 41
#: Contact mesh of the bundled blade (see mesh_io.decimated and benchmarks/contact_step.py).
BLADE_COLLISION_FACES = 8000


@dataclass
class PidConfig:
    """Joint PID (docs/design.md §3), paper gains.

    anti_windup: "clamp", "back_calculation" or "none".
    """

    kp: list[float] = field(default_factory=lambda: [70.0, 70.0, 40.0, 40.0, 40.0, 40.0])  # N·m/rad
    ki: list[float] = field(default_factory=lambda: [0.5] * 6)  # N·m/(rad·s)
    kd: list[float] = field(default_factory=lambda: [30.0] * 6)  # N·m·s/rad
    anti_windup: str = "clamp"  # "clamp", "back_calculation" or "none"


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


@dataclass
class NnConfig:
    """One BackpropCompensator (docs/design.md §3): λ (output_gain), α or β (learning_rate).

    Defaults are the position nets' (the force net's are in ControllerConfig). Why they
    differ from the paper's α = β = 0.5 (measured on this plant, see README):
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
    #: Feed-forward gravity compensation g(q) of arm + head (see README: the PID alone
    #: would sag 0.4 rad on J2 under the paper's gains).
    gravity_compensation: bool = True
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


@dataclass
class PerturbationConfig:
    """External wrench at the contact point (docs/design.md §2): F = A·(1 − sin ωt)·direction."""

    amplitude: float = 0.0  # A, N (Scenario II: 0, 1, 5 N for tests 1, 2, 3)
    t_on: float = 0.5  # s, when the wrench starts (it acts only in contact)
    form: str = "one_minus_sin"  # "one_minus_sin": A(1 − sin ωt); "sin": A sin ωt
    omega: float = 0.2  # rad/s
    #: the world axes that f(t) multiplies (the paper: x and z)
    direction_W: list[float] = field(default_factory=lambda: [1.0, 0.0, 1.0])
    #: Where the wrench acts (docs/design.md §2): "arm", the arm side of the F/T sensor
    #: (the sensor's mounting body; the sensor reads the contact force), or "head", beyond
    #: the sensor (it reads contact + disturbance). At the roller contact point either way.
    site: str = "arm"


@dataclass
class ToolpathConfig:
    """How a user's part is cut into courses, as `afp-drake paths` cuts it (its flags:
    --spacing, --n-max, --method, --max-tilt; afp_drake.paths.toolpaths.ToolpathParams)."""

    spacing: float = 0.010  # m, tow width: the distance between courses
    n_max: int = 100  # every course gets fewer points than this
    method: str = "slice"  # "slice" (any mesh) or "vertices" (the paper's vertex rows)
    max_tilt_deg: float = 60.0  # deg: faces tilted further from the tool are not laid

    def params(self):
        from afp_drake.paths.toolpaths import ToolpathParams

        return ToolpathParams(
            spacing=float(self.spacing),
            n_max=int(self.n_max),
            method=self.method,
            max_tilt_deg=float(self.max_tilt_deg),
        )


@dataclass
class ScenarioConfig:
    """What is run: the paper's scenario and test, or a user's part, its courses and its
    start."""

    #: "I" (T1–T6, no perturbation), "II" (T1, tests 1/2/3) or "part" (cell.part.stl's own
    #: courses)
    name: str = "II"
    test: int = 3  # Scenario II: 1, 2, 3 = a 0, 1, 5 N perturbation
    #: The courses laid, named as `afp-drake paths` names them (T01, T02, …). On the
    #: bundled blade the paper's T1–T6 are aliases (workpiece.SCENARIO_COURSES: T1 is
    #: T36, …, T6 is T06). A part's run: ["all"] for every course; [] for the two middle
    #: ones. The courses are laid in the part's course order (Scenario I: as listed).
    courses: list[str] = field(default_factory=lambda: ["T1"])
    #: A part's run: lay the courses that can be laid and list the others in the summary
    #: (skipped_courses) instead of stopping with one line per course that cannot.
    skip_unreachable: bool = False
    #: A part's run: how its courses are planned (ignored by Scenarios I and II, whose
    #: courses are the bundled blade's default plan).
    toolpaths: ToolpathConfig = field(default_factory=ToolpathConfig)
    #: Initial tool position relative to the first course's start, world axes (m); the
    #: orientation is the tool normal at that start.
    initial_offset: list[float] = field(default_factory=lambda: list(PAPER_INITIAL_OFFSET["II"]))
    #: Absolute initial tool position (m); when given, it replaces initial_offset.
    initial_position: list[float] = field(default_factory=list)
    #: "paper": q_d starts on the course and the robot at the initial pose (the free motion
    #: is the response to the initial error); "planned": a smooth approach in q_d.
    approach: str = "paper"
    #: Run length (s). 0: the approach plus one pass of the courses. Longer: the courses
    #: are run back and forth until then (the paper's 200 s).
    duration: float = 0.0
    #: Hold q_d at the start this long (s) before the courses.
    hold_at_start: float = 0.0
    #: Trim this much (m) off both ends of every course: the planner's courses run to the
    #: part's edges (the blade's trailing edge), where the Ø50 mm roller would hang over.
    course_end_margin: float = 0.010
    perturbation: PerturbationConfig = field(
        default_factory=lambda: PerturbationConfig(amplitude=TEST_AMPLITUDE_N[DEFAULT_TEST])
    )
    #: The tow's pull on the head along the course (off: tension and amplitude 0).
    tow_tension: TowTensionConfig = field(default_factory=TowTensionConfig)


@dataclass
class SimulationConfig:
    """Everything needed to rerun a simulation (saved as DIR/config.yaml)."""

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    cell: CellConfig = field(
        default_factory=lambda: CellConfig(
            part=PartConfig(stl=BLADE_STL_REL, collision_faces=BLADE_COLLISION_FACES)
        )
    )
    #: The F/T driver compensates the tool's weight and inertia (see ft_sensor.py).
    ft_sensor: FtSensorConfig = field(
        default_factory=lambda: FtSensorConfig(inertia_compensation=True)
    )
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    log_period: float = 1e-3  # s
    realtime_rate: float = 0.0  # 0: as fast as possible


def preset(
    scenario: str = DEFAULT_SCENARIO, test: int | None = None, controller: str = DEFAULT_CONTROLLER
) -> SimulationConfig:
    """The paper's set-up for a scenario, test and controller (docs/design.md §5).

    test None is the scenario's default: Test 3 (5 N) of Scenario II, 1 of Scenario I.
    """
    if test is None:
        test = DEFAULT_TEST if scenario == "II" else 1
    if scenario not in SCENARIO_NAMES:
        raise AfpInputError(
            f"scenario {scenario!r} is unknown; use one of {', '.join(SCENARIO_NAMES)}"
        )
    if controller not in CONTROLLERS:
        raise AfpInputError(
            f"controller {controller!r} is unknown; use one of {', '.join(CONTROLLERS)}"
        )
    if scenario == "II" and test not in TESTS:
        raise AfpInputError(f"test {test!r} is unknown for Scenario II; use 1, 2 or 3")
    if scenario != "II" and test != 1:
        which = "Scenario I has" if scenario == "I" else "a part's run has"
        raise AfpInputError(
            f"test {test!r}: {which} one test (1); the tests 1/2/3 are Scenario II's"
        )
    config = SimulationConfig()
    config.controller.type = controller
    if controller.startswith("pid-tuned"):
        config.controller.pid.kp = list(TUNED_PID_GAINS["kp"])
        config.controller.pid.ki = list(TUNED_PID_GAINS["ki"])
    if controller == "pid-nn-lyapunov":
        for label, constants in LYAPUNOV_NN.items():
            nn = getattr(config.controller, label)
            nn.update_rule = "lyapunov"
            for name, value in constants.items():
                setattr(nn, name, [float(value)] * len(nn.output_gain))
    s = config.scenario
    s.name = scenario
    s.initial_offset = list(PAPER_INITIAL_OFFSET.get(scenario, PAPER_INITIAL_OFFSET["I"]))
    if scenario == PART_SCENARIO:
        # A user's part: its two middle courses, placed by the search, started as
        # Scenario I starts (4.4 mm above the first course's start), no perturbation.
        s.test = 1
        s.courses = []
        s.initial_offset = list(PAPER_INITIAL_OFFSET["I"])
        s.perturbation.amplitude = 0.0
        config.trajectory.touchdown_hold = 0.5
        config.cell.part = PartConfig(stl="", collision_faces=BLADE_COLLISION_FACES)
        config.cell.part.placement.auto = True
    elif scenario == "I":
        s.test = 1
        s.courses = list(SCENARIO_COURSES)  # T1…T6, no perturbation
        s.perturbation.amplitude = 0.0
        # 4.4 mm from the start, not 0.17 m: a short wait at the touch-down stand-off.
        config.trajectory.touchdown_hold = 0.5
    else:
        s.test = int(test)
        s.courses = ["T1"]
        s.perturbation.amplitude = TEST_AMPLITUDE_N[int(test)]
    return config


#: How a course is named: T and its number (T01, T36) as `afp-drake paths` names it.
COURSE_NAME = re.compile(r"^T\d+$")


def validate_course_names(s: ScenarioConfig, bundled_blade: bool = True) -> None:
    """The form of scenario.courses; on the bundled blade, that it has them (on another
    part that is checked when its courses are planned, afp_drake.runs.scenario)."""
    if s.name != PART_SCENARIO and not s.courses:
        raise AfpInputError(
            "scenario.courses is empty; give at least one course (T1-T6, or a course name "
            "of the bundled blade's plan, T01-T41)"
        )
    for name in s.courses:
        if name == ALL_COURSES:
            if len(s.courses) > 1:
                raise AfpInputError(
                    f"scenario.courses = {s.courses}: 'all' stands alone (every course)"
                )
            if s.name != PART_SCENARIO:
                raise AfpInputError(
                    "scenario.courses = ['all'] is for a part's run; the paper's scenarios "
                    "lay T1-T6 (Scenario I) or T1 (Scenario II)"
                )
            continue
        if not COURSE_NAME.match(name):
            raise AfpInputError(
                f"scenario.courses: {name!r} is not a course name; courses are named T01, "
                "T02, … as `afp-drake paths` writes them (T1-T6 are the bundled blade's "
                "scenario aliases), or 'all'"
            )
        blade_name = f"T{int(name[1:]):02d}" == name and 1 <= int(name[1:]) <= BLADE_COURSES
        if (
            s.name != PART_SCENARIO
            and bundled_blade
            and not (name in SCENARIO_COURSES or blade_name)
        ):
            aliases = ", ".join(f"{k} = {v}" for k, v in SCENARIO_COURSES.items())
            raise AfpInputError(
                f"scenario.courses: {name!r} is not a course of the bundled blade; its "
                f"courses are T01-T{BLADE_COURSES} ({aliases} are the paper's labels of six "
                "of them)"
            )
    if len(set(s.courses)) != len(s.courses):
        raise AfpInputError(f"scenario.courses = {s.courses} names a course twice")


def _vector(name: str, value, n: int | None = None, nonnegative=False, positive=False):
    a = np.asarray(value, dtype=float)
    if a.ndim != 1 or (n is not None and a.size != n):
        want = f"{n} values" if n is not None else "a list of numbers"
        raise AfpInputError(f"{name} = {np.atleast_1d(a).tolist()} must be {want}")
    if not np.isfinite(a).all():
        raise AfpInputError(f"{name} = {a.tolist()} must be finite")
    if nonnegative and (a < 0).any():
        raise AfpInputError(f"{name} = {a.tolist()} must be ≥ 0 (gains cannot be negative)")
    if positive and (a <= 0).any():
        raise AfpInputError(f"{name} = {a.tolist()} must be > 0")
    return a


def _validate_courses_and_part(config: SimulationConfig) -> None:
    """scenario.courses, and the fields of a part's run (its tool paths, the placement)."""
    s = config.scenario
    validate_course_names(
        s, Path(config.cell.part.stl) in (Path(BLADE_STL_REL), PROJECT_ROOT / BLADE_STL_REL)
    )
    if s.name == PART_SCENARIO:
        try:
            s.toolpaths.params().validate()
        except AfpInputError as e:
            raise AfpInputError(f"scenario.toolpaths.{e}") from None
    if s.name != PART_SCENARIO and config.cell.part.placement.auto:
        raise AfpInputError(
            "cell.part.placement.auto = true: the paper's scenarios keep the bundled blade's "
            "placement; a searched placement is for a part's run (scenario.name: part, or "
            "afp-drake simulate --part PART.stl)"
        )


def validate_config(config: SimulationConfig) -> None:
    """Checks every field; raises one AfpInputError naming the first bad one."""
    s, c = config.scenario, config.controller
    if s.name not in SCENARIO_NAMES:
        raise AfpInputError(f"scenario.name = {s.name!r}; use one of {', '.join(SCENARIO_NAMES)}")
    if s.test not in TESTS:
        raise AfpInputError(f"scenario.test = {s.test!r}; use 1, 2 or 3")
    if s.name != "II" and s.test != 1:
        which = "Scenario I has" if s.name == "I" else "a part's run has"
        raise AfpInputError(
            f"scenario.test = {s.test!r}: {which} one test (1); tests 2 and 3 are Scenario II's"
        )
    _validate_courses_and_part(config)
    _vector("scenario.initial_offset", s.initial_offset, 3)
    if s.initial_position:
        _vector("scenario.initial_position", s.initial_position, 3)
    if s.approach not in ("paper", "planned"):
        raise AfpInputError(f"scenario.approach = {s.approach!r}; use 'paper' or 'planned'")
    if not (np.isfinite(s.course_end_margin) and 0 <= s.course_end_margin < 0.1):
        raise AfpInputError(
            f"scenario.course_end_margin = {s.course_end_margin!r} must be in [0, 0.1) m"
        )
    if not (np.isfinite(s.duration) and s.duration >= 0):
        raise AfpInputError(
            f"scenario.duration = {s.duration!r} must be a finite number of seconds ≥ 0 "
            "(0: the approach and one pass of the courses)"
        )
    if s.duration > MAX_DURATION_S:
        raise AfpInputError(
            f"scenario.duration = {s.duration:g} s is above the {MAX_DURATION_S:g} s this tool "
            "plans and logs in memory (the paper's runs are 200 s); split a longer study into "
            "runs"
        )
    p = s.perturbation
    if p.form not in ("one_minus_sin", "sin"):
        raise AfpInputError(
            f"scenario.perturbation.form = {p.form!r}; use 'one_minus_sin' or 'sin'"
        )
    _vector("scenario.perturbation.direction_W", p.direction_W, 3)
    if p.site not in PERTURBATION_SITES:
        raise AfpInputError(
            f"scenario.perturbation.site = {p.site!r}; use one of {', '.join(PERTURBATION_SITES)}"
        )
    if not (np.isfinite(p.amplitude) and p.amplitude >= 0):
        raise AfpInputError(f"scenario.perturbation.amplitude = {p.amplitude!r} must be ≥ 0 N")
    s.tow_tension.validate()

    if c.type not in CONTROLLERS:
        raise AfpInputError(f"controller.type = {c.type!r}; use one of {', '.join(CONTROLLERS)}")
    if c.selection_mode not in ("task", "joint"):
        raise AfpInputError(
            f"controller.selection_mode = {c.selection_mode!r}; use 'task' or 'joint'"
        )
    if not (np.isfinite(c.f_d) and c.f_d > 0):
        raise AfpInputError(f"controller.f_d = {c.f_d!r} must be > 0 N")
    if not (np.isfinite(c.unload_force) and 0 <= c.unload_force <= c.f_d):
        raise AfpInputError(
            f"controller.unload_force = {c.unload_force!r} must be in [0, f_d = {c.f_d}] N"
        )
    if not (np.isfinite(c.handover_time) and 0 <= c.handover_time <= 10):
        raise AfpInputError(f"controller.handover_time = {c.handover_time!r} must be in [0, 10] s")
    for name in ("kp", "ki", "kd"):
        _vector(f"controller.pid.{name}", getattr(c.pid, name), 6, nonnegative=True)
    n_force = 1 if c.selection_mode == "task" else 6
    for name in ("kp", "ki"):
        _vector(f"controller.force_pi.{name}", getattr(c.force_pi, name), n_force, nonnegative=True)
    _vector("controller.joint_selection", c.joint_selection, 6)
    for label, nn, n in (("nn_position", c.nn_position, 6), ("nn_force", c.nn_force, n_force)):
        _vector(f"controller.{label}.output_gain", nn.output_gain, n, positive=True)
        _vector(f"controller.{label}.learning_rate", nn.learning_rate, n, nonnegative=True)
        _vector(f"controller.{label}.input_scale", nn.input_scale, 9, nonnegative=True)
        if nn.error_clip:
            _vector(f"controller.{label}.error_clip", nn.error_clip, n, positive=True)
        if nn.activation not in ("sigmoid", "bipolar"):
            raise AfpInputError(
                f"controller.{label}.activation = {nn.activation!r}; use 'sigmoid' or 'bipolar'"
            )
        if nn.update_rule not in ("backprop", "lyapunov"):
            raise AfpInputError(
                f"controller.{label}.update_rule = {nn.update_rule!r}; use 'backprop' or 'lyapunov'"
            )
        for name in ("sliding_gain", "gain_output", "gain_hidden", "leakage"):
            if getattr(nn, name):
                _vector(f"controller.{label}.{name}", getattr(nn, name), n, nonnegative=True)
    if int(c.contact_dwell) != c.contact_dwell or c.contact_dwell < 1:
        raise AfpInputError(
            f"controller.contact_dwell = {c.contact_dwell!r} must be an integer ≥ 1"
        )
    if not (0 <= c.contact_f_off < c.contact_f_on):
        raise AfpInputError(
            f"controller.contact_f_off = {c.contact_f_off} must be ≥ 0 and below "
            f"contact_f_on = {c.contact_f_on}"
        )
    validate_cell_config(config.cell)
    config.ft_sensor.validate()
    config.trajectory.validate()
    if not config.cell.part.stl:
        raise AfpInputError(
            "cell.part.stl is empty; give the part's STL file (afp-drake simulate --part "
            "PART.stl, or --set cell.part.stl=PART.stl)"
        )
    if not part_stl_path(config.cell.part).exists():
        raise AfpInputError(missing_part_message(config.cell.part))
    if not (np.isfinite(config.log_period) and config.log_period > 0):
        raise AfpInputError(f"log_period = {config.log_period!r} must be > 0 s")
    if s.duration / config.log_period > MAX_LOG_SAMPLES:
        raise AfpInputError(log_size_message(s.duration, config.log_period))


def log_size_message(run_s: float, log_period: float) -> str:
    return (
        f"log_period = {log_period:g} s over a {run_s:g} s run is "
        f"{run_s / log_period:.3g} log samples, above {MAX_LOG_SAMPLES:.0e}; raise log_period "
        "(e.g. 0.001 s) or shorten the run"
    )


def save_config(config: SimulationConfig, path: str | Path) -> None:
    Path(path).write_text(yaml_dump_typed(config))


def load_config(path: str | Path) -> SimulationConfig:
    """A config file over the preset it names (afp_drake.runs.resolve: the fields the file
    sets override that preset; a saved config.yaml sets them all)."""
    from afp_drake.runs.resolve import resolve_config

    return resolve_config(config_file=path).config


def read_config_mapping(path: str | Path) -> tuple[dict, str]:
    """(mapping, text) of a YAML config file, or one AfpInputError naming the file."""
    path = Path(path)
    if not path.exists():
        raise AfpInputError(f"{path}: config file not found")
    if path.is_dir():
        raise AfpInputError(f"{path}: is a directory, expected a config .yaml file")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise AfpInputError(f"{path}: not a text file; expected a YAML config") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise AfpInputError(f"{path}: not valid YAML: {problem}{where}") from None
    if data is None:
        raise AfpInputError(
            f"{path}: empty config file; write the fields to change (e.g. `controller: "
            "{f_d: 10.0}`) or save a full one with afp_drake.save_config"
        )
    if not isinstance(data, dict):
        raise AfpInputError(
            f"{path}: the top level must be a mapping of fields (scenario:, controller:, …), "
            f"got a {type(data).__name__}"
        )
    return data, text


def _is_number(value) -> bool:
    """What Drake's loader reads as a number: a YAML number, or text float() reads (YAML
    1.1, which PyYAML follows, reads `1e-3` as text; Drake reads it as 0.001)."""
    if isinstance(value, bool):
        return False
    if isinstance(value, int | float):
        return True
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return False
        return True
    return False


def check_field_types(schema, data: dict, path: str | Path, prefix: str) -> None:
    """Names the field of a wrong-typed value (`f_d: ten`, `courses: T1`). Lenient where
    Drake's loader is (numbers as text, 10.0 for an integer)."""
    hints = {f.name: f.type for f in dataclasses.fields(schema)}
    for key, value in data.items():
        if key not in hints:
            continue  # Drake's loader names unknown fields itself
        kind, name = hints[key], f"{prefix}{key}"
        origin = getattr(kind, "__origin__", None)
        if dataclasses.is_dataclass(kind):
            if not isinstance(value, dict):
                raise AfpInputError(f"{path}: {name} must be a mapping of fields, got {value!r}")
            check_field_types(kind, value, path, f"{name}.")
        elif kind in (float, int):
            if not _is_number(value):
                raise AfpInputError(f"{path}: {name} = {value!r} must be a number")
            if kind is int and not float(value).is_integer():
                raise AfpInputError(f"{path}: {name} = {value!r} must be an integer")
        elif kind is bool:
            if not isinstance(value, bool):
                raise AfpInputError(f"{path}: {name} = {value!r} must be true or false")
        elif kind is str:
            if not isinstance(value, str):
                raise AfpInputError(f"{path}: {name} = {value!r} must be text")
        elif origin is list and getattr(kind, "__args__", None) == (float,):
            if not isinstance(value, list) or not all(_is_number(v) for v in value):
                raise AfpInputError(f"{path}: {name} = {value!r} must be a list of numbers")
        elif origin is list and getattr(kind, "__args__", None) == (str,):
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise AfpInputError(f"{path}: {name} = {value!r} must be a list of names")


def with_overrides(config: SimulationConfig, **changes) -> SimulationConfig:
    """A copy with top-level fields replaced (for sweeps in notebooks)."""
    out = copy.deepcopy(config)
    for name, value in changes.items():
        if not any(f.name == name for f in dataclasses.fields(out)):
            raise AfpInputError(f"{name} is not a SimulationConfig field")
        setattr(out, name, value)
    return out
