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
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from afp_drake import PROJECT_ROOT
from afp_drake.cell.config import (
    CellConfig,
    PartConfig,
    missing_part_message,
    part_stl_path,
    validate_cell_config,
)
from afp_drake.cell.disturbances import TowTensionConfig
from afp_drake.cell.ft_sensor import FtSensorConfig
from afp_drake.cell.workpiece import SCENARIO_COURSES
from afp_drake.controllers.config import ControllerConfig
from afp_drake.errors import AfpInputError, check_vector
from afp_drake.paths.toolpaths import SKINS, ToolpathParams
from afp_drake.planning.trajectory import TrajectoryConfig
from afp_drake.sim.commission_config import CommissionConfig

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
#: The bundled blade, relative to the project root (so config.yaml is portable).
BLADE_STL_REL = "data/blade_section.stl"
#: Courses of the bundled blade's default plan (T01-T41; tests/cell/test_workpiece.py).
BLADE_COURSES = 41
#: Contact mesh of the bundled blade (see mesh_io.decimated and benchmarks/contact_step.py).
BLADE_COLLISION_FACES = 8000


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
    #: the layup side: "+z", the skin facing +z of the STL's frame (the tool approaches
    #: along −z), or "-z" (the part is then placed upside down) (--skin)
    skin: str = "+z"

    def params(self):
        if self.skin not in SKINS:
            raise AfpInputError(f"skin = {self.skin!r}; use {' or '.join(SKINS)}")
        return ToolpathParams(
            spacing=float(self.spacing),
            n_max=int(self.n_max),
            method=self.method,
            max_tilt_deg=float(self.max_tilt_deg),
            approach=SKINS[self.skin],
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
class PlyConfig:
    """The tow a course lays and how a ply is judged (`afp-drake ply`, docs/ply.md).

    The band a course lays is `tows_per_band` tows of `tow_width` side by side; its edges
    are the as-laid centre line ± half the band, in the surface. The default band is the
    planner's spacing (`scenario.toolpaths.spacing`, 10 mm): courses planned edge to edge.
    The tolerances are those a ply is passed or failed on: the gap and the overlap between
    adjacent courses, a course's start and end (along or across it), and compaction: a
    sample point across the band is under-compacted where its pressure is below
    `pressure_fraction` of the band's mean pressure there (or below `min_pressure`); a
    course passes where at least `band_pct` % of its band width is compacted along at least
    `length_pct` % of its length.
    """

    tow_width: float = 0.0  # m, one tow; 0: the planner's spacing over tows_per_band
    tows_per_band: int = 1  # tows side by side in one course's band
    #: Log the pressure across the band (CompactionProbe) at the diagnostics period.
    log_compaction: bool = False
    profile_bins: int = 20  # pressure samples across the band
    gap_tolerance: float = 0.76e-3  # m (0.030 in), between adjacent courses' bands
    overlap_tolerance: float = 0.76e-3  # m (0.030 in), between adjacent courses' bands
    start_end_tolerance: float = 1.27e-3  # m (0.050 in), along and across
    pressure_fraction: float = 0.5  # of the band's mean pressure at that station
    min_pressure: float = 0.0  # Pa, an absolute floor beside it
    band_pct: float = 95.0  # % of the band width compacted ...
    length_pct: float = 95.0  # ... along this % of the course's length

    def band_width(self, spacing: float) -> float:
        """The band's width (m) for the planner's `spacing`."""
        tow = self.tow_width if self.tow_width > 0 else spacing / self.tows_per_band
        return tow * self.tows_per_band


def validate_ply(p: PlyConfig, prefix: str = "ply") -> None:
    """Each field of PlyConfig in its range (one AfpInputError naming the first bad one)."""
    if not (np.isfinite(p.tow_width) and 0.0 <= p.tow_width <= 0.1):
        raise AfpInputError(
            f"{prefix}.tow_width = {p.tow_width!r} must be in [0, 0.1] m (0: the planner's spacing)"
        )
    if not (isinstance(p.tows_per_band, int) and 1 <= p.tows_per_band <= 64):
        raise AfpInputError(
            f"{prefix}.tows_per_band = {p.tows_per_band!r} must be an integer in [1, 64]"
        )
    if not (isinstance(p.profile_bins, int) and 2 <= p.profile_bins <= 200):
        raise AfpInputError(
            f"{prefix}.profile_bins = {p.profile_bins!r} must be an integer in [2, 200]"
        )
    for name in ("gap_tolerance", "overlap_tolerance", "start_end_tolerance"):
        v = getattr(p, name)
        if not (np.isfinite(v) and 0.0 <= v <= 0.05):
            raise AfpInputError(f"{prefix}.{name} = {v!r} must be in [0, 0.05] m")
    if not (np.isfinite(p.pressure_fraction) and 0.0 <= p.pressure_fraction <= 1.0):
        raise AfpInputError(
            f"{prefix}.pressure_fraction = {p.pressure_fraction!r} must be in [0, 1]"
        )
    if not (np.isfinite(p.min_pressure) and p.min_pressure >= 0.0):
        raise AfpInputError(f"{prefix}.min_pressure = {p.min_pressure!r} must be ≥ 0 Pa")
    for name in ("band_pct", "length_pct"):
        v = getattr(p, name)
        if not (np.isfinite(v) and 0.0 <= v <= 100.0):
            raise AfpInputError(f"{prefix}.{name} = {v!r} must be in [0, 100] %")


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
    #: Commissioning: identify the tool load, the F/T offsets and the joints' friction.
    commission: CommissionConfig = field(default_factory=CommissionConfig)
    #: The tow band and the ply's tolerances (afp-drake ply).
    ply: PlyConfig = field(default_factory=PlyConfig)
    log_period: float = 1e-3  # s
    realtime_rate: float = 0.0  # 0: as fast as possible


#: How a course is named: T and its number (T01, T36) as `afp-drake paths` names it.
COURSE_NAME = re.compile(r"^T\d+$")


def validate_course_names(s: ScenarioConfig, bundled_blade: bool = True) -> None:
    """The form of scenario.courses; on the bundled blade, that it has them (on another
    part that is checked when its courses are planned, afp_drake.sim.scenario)."""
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
    check_vector("scenario.initial_offset", s.initial_offset, 3)
    if s.initial_position:
        check_vector("scenario.initial_position", s.initial_position, 3)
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
    check_vector("scenario.perturbation.direction_W", p.direction_W, 3)
    if p.site not in PERTURBATION_SITES:
        raise AfpInputError(
            f"scenario.perturbation.site = {p.site!r}; use one of {', '.join(PERTURBATION_SITES)}"
        )
    if not (np.isfinite(p.amplitude) and p.amplitude >= 0):
        raise AfpInputError(f"scenario.perturbation.amplitude = {p.amplitude!r} must be ≥ 0 N")
    if not np.isfinite(p.omega):
        raise AfpInputError(f"scenario.perturbation.omega = {p.omega!r} must be finite (rad/s)")
    if not (np.isfinite(p.t_on) and p.t_on >= 0):
        raise AfpInputError(f"scenario.perturbation.t_on = {p.t_on!r} must be ≥ 0 s")
    s.tow_tension.validate()

    c.validate()
    validate_cell_config(config.cell)
    config.ft_sensor.validate()
    config.trajectory.validate()
    config.commission.validate()
    if not config.cell.part.stl:
        raise AfpInputError(
            "cell.part.stl is empty; give the part's STL file (afp-drake simulate --part "
            "PART.stl, or --set cell.part.stl=PART.stl)"
        )
    if not part_stl_path(config.cell.part).exists():
        raise AfpInputError(missing_part_message(config.cell.part))
    validate_ply(config.ply)
    if not (np.isfinite(config.log_period) and config.log_period > 0):
        raise AfpInputError(f"log_period = {config.log_period!r} must be > 0 s")
    if too_many_log_samples(s.duration, config.log_period):
        raise AfpInputError(log_size_message(s.duration, config.log_period))


def too_many_log_samples(run_s: float, log_period: float) -> bool:
    """More than MAX_LOG_SAMPLES samples (a whole number: 600 s at 0.6 ms is 1e6, whatever
    the division rounds to)."""
    return run_s / log_period > MAX_LOG_SAMPLES * (1 + 1e-9)


def log_size_message(run_s: float, log_period: float) -> str:
    return (
        f"log_period = {log_period:g} s over a {run_s:g} s run is "
        f"{run_s / log_period:,.0f} log samples, above {MAX_LOG_SAMPLES:,.0f}; raise "
        "log_period (e.g. 0.001 s) or shorten the run"
    )
