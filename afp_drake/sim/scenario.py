"""A scenario's plan: its courses in world, the timed reference, q_d(t) and the start.

    config, choice = resolve_placement(config)   # a part's run: --placement auto
    plan = plan_scenario(cell, config)

Scenario I lays T1–T6, Scenario II T1 (docs/design.md §5), both on the bundled blade,
whose course names T36, T30, … the paper's labels T1–T6 stand for. A part's run
(scenario.name "part") plans the part's courses as `afp-drake paths` does, places the part
(searched, or as configured), checks each chosen course can be laid (reach, joint
limits, clearance) and lays them in the part's course order. The free-motion phase: by
default (`scenario.approach = "paper"`) q_d starts on the first course and the robot
starts at the paper's initial tool pose, so the approach is the closed loop's response to
the initial error; with `"planned"` the reference includes a planned approach from that
pose.
"""

import copy
import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import part_stl_path, planning_pose
from afp_drake.cell.plant import CellHandles, add_afp_cell
from afp_drake.cell.press_rig import roller_compression
from afp_drake.cell.workpiece import BLADE_STL, SCENARIO_COURSES, PartPlacement
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import PartMesh, load_part_mesh
from afp_drake.paths.toolpath_io import Course
from afp_drake.paths.toolpaths import CoursePlan, ToolpathParams, plan_courses
from afp_drake.planning.kinematics import Q_SEED_TOOL_DOWN
from afp_drake.planning.motion_check import MotionChecker, MotionClearance, motion_clearances
from afp_drake.planning.placement import (
    CourseProblem,
    PlacementChoice,
    check_courses,
    choose_placement,
)
from afp_drake.planning.reference import CoursePath, tool_rotation
from afp_drake.planning.trajectory import (
    JointTrajectory,
    choose_flips,
    initial_configuration,
    plan_afp_trajectory,
)
from afp_drake.sim.config import (
    ALL_COURSES,
    MAX_DURATION_S,
    PART_SCENARIO,
    SimulationConfig,
    log_size_message,
    too_many_log_samples,
    validate_config,
)
from afp_drake.sim.resolve import alias_lookalikes


@dataclass
class ScenarioPlan:
    """The courses laid (in world, in order, passes repeated), q_d(t) and the start."""

    paths: list[CoursePath]
    trajectory: JointTrajectory
    q0: np.ndarray  # initial robot configuration
    X_WC0: RigidTransform  # initial pose of the roller contact frame C
    initial_error_m: float  # |p_WC0 − the reference's first contact point|
    #: course name → the paper's label it stands for (the bundled blade's T1–T6)
    aliases: dict[str, str] = field(default_factory=dict)
    #: the courses left out by scenario.skip_unreachable, and why
    skipped: list[CourseProblem] = field(default_factory=list)
    #: the planned motion's least clearance to the part, per course and phase
    motion_clearance: list[MotionClearance] = field(default_factory=list)


def run_end_time(config: SimulationConfig, trajectory: JointTrajectory) -> float:
    """Where a run ends: the end of the planned trajectory, or the configured duration if
    that is shorter (a longer duration plans more passes)."""
    end = trajectory.end_time
    return min(end, config.scenario.duration) if config.scenario.duration > 0 else end


@functools.lru_cache(maxsize=8)
def _planned(path: Path, mtime: float, units: str, params: ToolpathParams):
    part = load_part_mesh(path, units=units, facing=-params.unit_approach)
    return part, plan_courses(part, params)


def part_plan(config: SimulationConfig) -> tuple[PartMesh, CoursePlan]:
    """The part's mesh and its plan (part frame), as `afp-drake paths` plans it: with
    scenario.toolpaths for a part's run, the default plan for Scenarios I and II (the one
    the aliases T1–T6 name). Cached per file, units and parameters."""
    part = config.cell.part
    path = part_stl_path(part)
    if config.scenario.name == PART_SCENARIO:
        params = config.scenario.toolpaths.params()
    else:
        params = ToolpathParams()
    return _planned(path, path.stat().st_mtime, part.units, params)


def part_courses(config: SimulationConfig) -> tuple[PartMesh, list[Course]]:
    """The part's mesh and its courses (part frame), `part_plan`'s."""
    mesh, plan = part_plan(config)
    courses = plan.courses
    path = part_stl_path(config.cell.part)
    if not courses:
        raise AfpInputError(
            f"{path}: no course could be laid on this part (see `afp-drake paths {path} "
            "--out DIR` for what was cut and dropped)"
        )
    return mesh, courses


def _is_bundled_blade(config: SimulationConfig) -> bool:
    return part_stl_path(config.cell.part).resolve() == BLADE_STL.resolve()


def course_names(config: SimulationConfig, courses: list[Course]) -> list[tuple[str, str]]:
    """(course name, alias or "") of each course the run lays, in laying order; one
    AfpInputError naming a course the part does not have and the ones it has."""
    s = config.scenario
    have = {c.name: i for i, c in enumerate(courses)}
    span = f"{courses[0].name}-{courses[-1].name}"
    if s.name == PART_SCENARIO and not s.courses:
        mid = (len(courses) - 1) // 2
        return [(c.name, "") for c in courses[mid : mid + 2]]
    if s.courses == [ALL_COURSES]:
        return [(c.name, "") for c in courses]
    out = []
    bundled = _is_bundled_blade(config)
    for label in s.courses:
        if label in have:
            out.append((label, ""))
        elif label in SCENARIO_COURSES and s.name != PART_SCENARIO and bundled:
            out.append((SCENARIO_COURSES[label], label))
        elif label in SCENARIO_COURSES:
            where = (
                "a part's run names courses as `afp-drake paths` does"
                if s.name == PART_SCENARIO
                else f"{part_stl_path(config.cell.part)} is not the bundled blade"
            )
            raise AfpInputError(
                f"scenario.courses: {label!r} is one of the paper's labels T1-T6 of the "
                f"bundled blade's courses ({label} is {SCENARIO_COURSES[label]}); {where}: "
                f"this part's courses are {span}"
            )
        else:
            raise AfpInputError(
                f"scenario.courses: {label!r} is not a course of "
                f"{part_stl_path(config.cell.part).name}; its {len(courses)} courses are "
                f"{span} (`afp-drake paths` writes them)"
            )
    names = [name for name, _ in out]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise AfpInputError(
            f"scenario.courses = {s.courses} lays {', '.join(twice)} twice (T1-T6 are "
            "aliases: T1 is T36, …)"
        )
    if s.name == PART_SCENARIO:  # the part's course order
        out.sort(key=lambda pair: have[pair[0]])
    return out


def _path_in(course: Course, X_WP: RigidTransform, name: str) -> CoursePath:
    R, p = X_WP.rotation().matrix(), X_WP.translation()
    return CoursePath(course.positions @ R.T + p, course.normals @ R.T, name)


def scenario_paths(config: SimulationConfig) -> list[CoursePath]:
    """The run's courses on the part, in world, as continuous paths, each named by its
    course name (the aliases: `scenario_aliases`)."""
    if config.cell.part.placement.auto:
        raise AfpInputError(
            "cell.part.placement.auto: the placement is not chosen yet; call "
            "afp_drake.sim.scenario.resolve_placement(config) first"
        )
    _, courses = part_courses(config)
    by_name = {c.name: c for c in courses}
    X_WP = planning_pose(config.cell)
    margin = config.scenario.course_end_margin
    return [
        _path_in(by_name[name], X_WP, name).trimmed(margin)
        for name, _ in course_names(config, courses)
    ]


def scenario_aliases(config: SimulationConfig) -> dict[str, str]:
    """course name → the paper's label the run's config gave it (T36 → T1)."""
    _, courses = part_courses(config)
    return {name: alias for name, alias in course_names(config, courses) if alias}


def _probe_cell(config: SimulationConfig) -> CellHandles:
    """The arm and head without the part, for the placement's inverse kinematics."""
    cell_config = copy.deepcopy(config.cell)
    cell_config.part = dataclasses.replace(cell_config.part, stl="")
    return add_afp_cell(DiagramBuilder(), cell_config)


def resolve_placement(config: SimulationConfig) -> tuple[SimulationConfig, PlacementChoice | None]:
    """With cell.part.placement.auto: a copy of `config` with the placement searched
    (afp_drake.planning.placement.choose_placement) and `auto` off, and the choice;
    otherwise `config` unchanged and None."""
    if not config.cell.part.placement.auto:
        return config, None
    mesh, courses = part_courses(config)
    by_name = {c.name: c for c in courses}
    identity = RigidTransform()
    margin = config.scenario.course_end_margin
    paths_P = [
        _path_in(by_name[name], identity, name).trimmed(margin)
        for name, _ in course_names(config, courses)
    ]
    choice = choose_placement(
        _probe_cell(config),
        mesh,
        paths_P,
        margin=config.trajectory.joint_margin,
        upside_down=config.scenario.toolpaths.skin == "-z",
    )
    if choice.courses_ok == 0:
        raise AfpInputError(
            f"{part_stl_path(config.cell.part)}: no candidate placement lets any of the "
            f"courses be laid; at the best of the {choice.candidates}:\n  "
            + "\n  ".join(p.line() for p in choice.problems)
            + "\n(a smaller part, other courses, or --placement X,Y,Z,YAW_DEG)"
        )
    out = copy.deepcopy(config)
    out.cell.part.placement = PartPlacement(
        p_WP=[float(x) for x in choice.placement.p_WP],
        rpy_WP_deg=[float(x) for x in choice.placement.rpy_WP_deg],
        auto=False,
    )
    return out, choice


@dataclass
class PreparedRun:
    """A run's configuration once validated, its placement resolved and its part loaded:
    what the diagram is built from (`prepare_run`, once per run)."""

    config: SimulationConfig
    placement: PlacementChoice | None  # the searched placement (None: as configured)
    part_mesh: PartMesh  # the part the courses are planned on, which the plant collides with


def prepare_run(config: SimulationConfig | PreparedRun, validated: bool = False) -> PreparedRun:
    """Validates `config` (unless `validated`: `resolve.resolve_config` has), resolves its
    placement and loads its part, once (a PreparedRun is returned as it is)."""
    if isinstance(config, PreparedRun):
        return config
    if not validated:
        validate_config(config)
    config, choice = resolve_placement(config)
    mesh, _ = part_courses(config)
    return PreparedRun(config, choice, mesh)


def unreachable_message(problems: list[CourseProblem], total: int) -> str:
    lines = [p.line() for p in problems]
    hint = (
        "scenario.skip_unreachable / --skip-unreachable lays the others; "
        if len(problems) < total
        else "none can be laid at this placement; "
    )
    return (
        f"{len(problems)} of the {total} courses cannot be laid:\n  "
        + "\n  ".join(lines)
        + f"\n({hint}--placement auto or X,Y,Z,YAW_DEG places the part elsewhere)"
    )


def _passes_for_duration(paths: list[CoursePath], config: SimulationConfig) -> list[CoursePath]:
    """A longer `duration` runs the courses again until then (docs/design.md §5)."""
    if config.scenario.duration <= 0:
        return paths
    per_pass = sum(p.length / config.trajectory.feed_rate for p in paths)
    n_passes = max(1, int(np.ceil(config.scenario.duration / per_pass)))
    return [p for _ in range(n_passes) for p in paths]


def unreachable_courses(
    config: SimulationConfig,
    cell: CellHandles | None = None,
    paths: list[CoursePath] | None = None,
) -> list[CourseProblem]:
    """The run's courses that cannot be laid at its (fixed) placement, each with where and
    why (`placement.check_courses`), on `cell` (default: the arm and head alone)."""
    mesh, _ = part_courses(config)
    return check_courses(
        cell if cell is not None else _probe_cell(config),
        paths if paths is not None else scenario_paths(config),
        mesh,
        planning_pose(config.cell),
        margin=config.trajectory.joint_margin,
    )


def plan_scenario(cell: CellHandles, config: SimulationConfig) -> ScenarioPlan:
    """Plans the scenario's courses and start on `cell`; the run's size is checked."""
    paths = scenario_paths(config)
    skipped: list[CourseProblem] = []
    if config.scenario.name == PART_SCENARIO:
        problems = unreachable_courses(config, cell, paths)
        if problems and (not config.scenario.skip_unreachable or len(problems) == len(paths)):
            raise AfpInputError(unreachable_message(problems, len(paths)))
        skipped = problems
        bad = {p.course for p in problems}
        paths = [p for p in paths if p.name not in bad]
    paths = _passes_for_duration(paths, config)
    s = config.scenario
    tc = config.trajectory
    if config.controller.reference_at_compression:  # the reference at f_d's compression
        roller, c = config.cell.roller, config.controller
        tc = dataclasses.replace(
            tc,
            contact_depth=roller_compression(roller, c.f_d),
            # the unload ends at the unload force's compression
            unload_depth=roller_compression(roller, c.unload_force) if c.unload_force > 0 else 0.0,
        )
    # The yaw the arm can reach at the first course start fixes the initial orientation.
    (flip,), _ = choose_flips(cell, paths[:1], Q_SEED_TOOL_DOWN, tc.joint_margin)
    p0, n0, t0 = paths[0].at(0.0)
    p_init = (
        np.asarray(s.initial_position, dtype=float)
        if s.initial_position
        else p0 + np.asarray(s.initial_offset, dtype=float)
    )
    X_WC0 = RigidTransform(tool_rotation(n0, t0, flip), p_init)
    if s.approach == "paper":
        traj = plan_afp_trajectory(cell, paths, None, tc, hold_at_start=s.hold_at_start)
        try:
            q0 = initial_configuration(cell, X_WC0, traj.q_start, tc.joint_margin)
        except AfpInputError as e:
            raise AfpInputError(_start_message(config, paths[0].name, str(e))) from None
    else:
        traj = plan_afp_trajectory(cell, paths, X_WC0, tc, hold_at_start=s.hold_at_start)
        q0 = traj.q_start
    # The paper's initial error: to the first course's start (a touch-down stand-off, where
    # q_d may wait first, is 5 mm above it).
    first_course = traj.reference.course_segments()[0]
    target = first_course.contact_point(first_course.t0) if s.approach == "paper" else None
    if target is None:
        target = traj.reference.segments[0].contact_point(0.0)
    error = float(np.linalg.norm(p_init - target))
    _check_run_size(config, traj)
    motion = check_motion(config, traj, paths)
    return ScenarioPlan(paths, traj, q0, X_WC0, error, scenario_aliases(config), skipped, motion)


def check_motion(
    config: SimulationConfig, trajectory: JointTrajectory, paths: list[CoursePath]
) -> list[MotionClearance]:
    """The planned motion's least clearance to the part as planned on (its planning pose),
    per course and phase (planning/motion_check.py); an AfpInputError naming the course
    where it comes nearer than trajectory.min_motion_clearance."""
    mesh, _ = part_courses(config)
    tc = config.trajectory
    checker = MotionChecker(config.cell, mesh, planning_pose(config.cell))
    return motion_clearances(
        checker,
        trajectory,
        [p.name for p in paths],
        tc.min_motion_clearance,
        touchdown=tc.touchdown_standoff > 0,
    )


def _start_message(config: SimulationConfig, course: str, why: str) -> str:
    """The unreachable start said with its course, its offset and what to change."""
    s = config.scenario
    where = (
        f"scenario.initial_position = {list(s.initial_position)} m"
        if s.initial_position
        else f"scenario.initial_offset = {list(s.initial_offset)} m from the start of course "
        f"{course}"
    )
    lookalike = "".join(f"; {note}" for note in alias_lookalikes(config))
    return (
        f"the run's start, {where}: {why}{lookalike}. Start nearer the course (e.g. --set "
        f"scenario.initial_offset=[0,0,0.004357], Scenario I's start 4.4 mm above it), or "
        f"--set scenario.approach=planned (a planned approach from a reachable start)"
    )


def _check_run_size(config: SimulationConfig, trajectory: JointTrajectory) -> None:
    run_s = run_end_time(config, trajectory)  # a one-pass run is as long as its courses
    if run_s > MAX_DURATION_S:
        raise AfpInputError(
            f"the planned run is {run_s:.1f} s, above the {MAX_DURATION_S:g} s this tool logs "
            "in memory; give fewer courses (scenario.courses) or a shorter duration"
        )
    if too_many_log_samples(run_s, config.log_period):
        raise AfpInputError(log_size_message(run_s, config.log_period))
