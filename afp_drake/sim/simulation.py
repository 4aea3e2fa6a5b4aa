"""Headless (or Meshcat) simulation of one configuration.

    result = run_simulation(preset("II", 3, "pid-nn"), out_dir="results/s2t3")

writes (docs/outputs.md) `config.yaml` (everything needed to rerun), `log.npz` (every logged
signal at the log period), `summary.json`, `figures/*.png` and `replay.html` (a
self-contained Meshcat recording) unless disabled. If the run fails part-way (a solver
error, Ctrl-C), what was logged until then is still written, with the error in the
summary, and the error is raised again.
"""

import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from afp_drake.cell.config import part_stl_path
from afp_drake.errors import AfpInputError
from afp_drake.planning.task_frame import TASK_FRAME_SLICES, in_landing, on_course
from afp_drake.sim.as_laid import as_placed_course
from afp_drake.sim.commission import commission
from afp_drake.sim.config import PART_SCENARIO, SimulationConfig, validate_config
from afp_drake.sim.controller_wiring import NET_NAMES
from afp_drake.sim.diagram import AfpHandles, build_afp_diagram, set_initial_state
from afp_drake.sim.log_signals import DIAGNOSTIC_NAMES, held, rebuild
from afp_drake.sim.metrics import (
    NEAR_BOUND,
    RunSignals,
    contact_phase,
    near_bound_pct,
    summarize,
)
from afp_drake.sim.outputs import Progress, portable_config, start_meshcat, write_run_folder
from afp_drake.sim.resolve import describe_config, dump_with_provenance, field_type, with_values
from afp_drake.sim.sanity import check_run
from afp_drake.sim.scenario import (
    PreparedRun,
    part_courses,
    prepare_run,
    run_end_time,
)


@dataclass
class RunResult:
    summary: dict
    log: dict[str, np.ndarray]
    handles: AfpHandles | None = None
    out_dir: Path | None = None
    files: dict[str, str] = field(default_factory=dict)
    error: BaseException | None = None
    #: the nets' weights at the run's end, by net name (none without nets)
    final_weights: dict[str, np.ndarray] = field(default_factory=dict)


def collect_log(handles: AfpHandles, context) -> dict[str, np.ndarray]:
    """Every logged signal as an array (samples along axis 0), plus "t": the loggers of the
    log period as they are, those of the diagnostics period held on their time grid, and
    the signals that are rebuilt after the run (afp_drake/sim/log_signals.py)."""
    log: dict[str, np.ndarray] = {}
    slow: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, logger in handles.loggers.items():
        data = logger.FindLog(context)
        times, values = np.array(data.sample_times()), np.array(data.data()).T
        if name in DIAGNOSTIC_NAMES:
            slow[name] = times, values
            continue
        if "t" not in log:
            log["t"] = times
        log[name] = values
    n = min(len(v) for v in log.values())
    log = {k: v[:n] for k, v in log.items()}
    for name, (times, values) in slow.items():
        log[name] = held(log["t"], times, values) if len(times) else np.zeros((n, values.shape[1]))
    return rebuild(log, handles, context)


def summarize_log(log: dict[str, np.ndarray], handles: AfpHandles) -> dict:
    frame = log["task_frame"]
    nn_flags = np.zeros(len(log["t"]))
    for name in ("nn_position_diverged", "nn_force_diverged"):
        if name in log:
            nn_flags = np.maximum(nn_flags, log[name].max(axis=1))
    p_desired, normal = as_placed_course(
        handles,
        frame[:, TASK_FRAME_SLICES["p_WC_desired"]],
        frame[:, TASK_FRAME_SLICES["normal_W"]],
    )
    signals = RunSignals(
        t=log["t"],
        p_contact=log["p_contact_W"],
        p_desired=p_desired,
        on_course=on_course(frame[:, TASK_FRAME_SLICES["phase"]][:, 0]),
        landing=in_landing(frame[:, TASK_FRAME_SLICES["phase"]][:, 0]),
        in_contact=log["contact_area"][:, 0] > 0.0,  # physical contact, not the detector
        # docs/design.md §2: force metrics from the force the part feels; the F/T reading beside it.
        f_normal=log["contact_normal_force"][:, 0],
        f_sensor=log["normal_force"][:, 0],
        f_desired=handles.config.controller.f_d,
        tool_axis=log["z_WC"],
        normal=normal,
        saturated=log["saturated_joints"][:, 0],
        nn_diverged=nn_flags > 0.5,
        course_index=frame[:, TASK_FRAME_SLICES["course_index"]][:, 0],
        course_names=[seg.path.name for seg in handles.trajectory.reference.course_segments()],
    )
    out = summarize(signals)
    phase = contact_phase(signals.on_course, signals.in_contact)
    for net in ("nn_position", "nn_force"):  # Theorem 1: the weights stay bounded
        if f"{net}_weight_norm" in log:
            out[f"{net}_weight_norm_max"] = float(np.max(log[f"{net}_weight_norm"]))
        if f"{net}_tau" in log and phase.any():
            # Where the net works: the share of the contact phase its output spends within
            # 10 % of its bound λ, where the bipolar sigmoid's gradient has all but gone.
            bound = getattr(handles.config.controller, net).output_gain
            out[f"{net}_near_bound_pct"] = near_bound_pct(
                log[f"{net}_tau"], bound, phase, NEAR_BOUND
            )
    out["log_finite"] = bool(all(np.isfinite(v).all() for v in log.values()))
    out["initial_error_m"] = handles.initial_error_m
    return out


NN_FIELDS = (
    "output_gain",
    "learning_rate",
    "input_scale",
    "error_clip",
    "weight_bound",
    "sliding_gain",
    "gain_output",
    "gain_hidden",
    "leakage",
)
PERTURBATION_FIELDS = ("amplitude", "t_on", "omega", "direction_W")
#: The configuration field behind each block parameter that AfpSimulation.set_parameter
#: changes: (system, parameter) → dotted key.
PARAMETER_FIELDS = (
    {("joint_pid", n): f"controller.pid.{n}" for n in ("kp", "ki", "kd")}
    | {("force_pi", n): f"controller.force_pi.{n}" for n in ("kp", "ki", "integral_limit")}
    | {(net, n): f"controller.{net}.{n}" for net in ("nn_position", "nn_force") for n in NN_FIELDS}
    | {
        ("contact_state", "f_on"): "controller.contact_f_on",
        ("contact_state", "f_off"): "controller.contact_f_off",
        ("contact_state", "dwell"): "controller.contact_dwell",
    }
    | {
        ("perturbation", n): f"scenario.perturbation.{n}"
        for n in ("amplitude", "t_on", "omega", "direction_W")
    }
)


def _as_field_value(key: str, value):
    """A parameter value as the configuration field `key` holds it: a list for a vector
    field, a number for a scalar one (a one-element vector given for it)."""
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if field_type(key) in (float, int):
        if array.size != 1:
            raise AfpInputError(f"set_parameter: {key} is one number, got {array.tolist()}")
        number = float(array[0])
        return int(number) if field_type(key) is int and number.is_integer() else number
    return array.tolist() if np.ndim(value) else float(array[0])


class AfpSimulation:
    """A built AFP diagram with its Simulator, to run, change gains and run again.

        sim = AfpSimulation(preset("II", 3, "pid-nn"))
        first = sim.run(5.0)
        sim.set_parameter("joint_pid", "kp", [90, 90, 50, 50, 50, 50])  # no rebuild
        second = sim.run(5.0)          # from the initial state again, same diagram

    Parameters set in the Context (gains, learning rates) survive `reset`; state (robot,
    integrators, NN weights, delayed signals) and time go back to the start.
    """

    def __init__(self, config: SimulationConfig | PreparedRun, meshcat=None):
        t0 = time.perf_counter()
        self.diagram, self.handles = build_afp_diagram(config, meshcat=meshcat)
        self.config = self.handles.config  # validated, with a searched placement filled in
        self.build_time_s = time.perf_counter() - t0
        self.simulator = Simulator(self.diagram)
        if self.config.realtime_rate > 0:
            self.simulator.set_target_realtime_rate(self.config.realtime_rate)
        self.context = self.simulator.get_mutable_context()
        self._set_keys: set[str] = set()  # config fields changed by set_parameter
        self._default_state = self.diagram.CreateDefaultContext()
        self.reset()

    @property
    def end_time(self) -> float:
        """The reference's end, or the configured duration if shorter."""
        return run_end_time(self.config, self.handles.trajectory)

    def system(self, name: str):
        return self.handles.systems[name]

    def set_parameter(self, system: str, name: str, value) -> None:
        """A numeric parameter of a controller block, in this simulation's Context.

        A parameter that is a configuration field (PARAMETER_FIELDS: the gains, learning
        rates, contact thresholds, the perturbation) is checked as `--set` checks it (one
        AfpInputError naming the field) and recorded: `sim.config` holds it, and the run's
        summary lists it in `overrides`, marked "(set_parameter)".
        """
        block = self.system(system)
        if name not in block.parameter_names():
            block.get_parameter(self.context, name)  # raises: unknown, and the valid names
        key = PARAMETER_FIELDS.get((system, name))
        if key is not None:
            where = f"set_parameter({system!r}, {name!r})"
            config = with_values(self.config, {key: _as_field_value(key, value)}, where)
            try:
                validate_config(config)
            except AfpInputError as e:
                raise AfpInputError(f"{where}: {e}") from None
            self.config = self.handles.config = config
            self._set_keys.add(key)
        block.set_parameter(self.context, name, value)

    def get_parameter(self, system: str, name: str):
        return self.system(system).get_parameter(self.context, name)

    def reset(self) -> None:
        """Time, state and logs back to the start; parameters are kept."""
        self.context.SetTime(0.0)
        self.context.SetDiscreteState(self._default_state.get_discrete_state())
        abstract = self._default_state.get_abstract_state()
        for i in range(abstract.size()):
            self.context.get_mutable_abstract_state(i).SetFrom(abstract.get_value(i))
        set_initial_state(self.diagram, self.context, self.handles)
        for logger in self.handles.loggers.values():
            logger.FindMutableLog(self.context).Clear()
        self.simulator.Initialize()

    def run(
        self, duration: float | None = None, progress: bool = False, replay: bool = False
    ) -> RunResult:
        """Runs from the current state for `duration` s (default: to the end); a failure
        part-way keeps what was logged (in the summary's "error") and is raised again."""
        end = self.end_time if duration is None else self.context.get_time() + duration
        visualizer = self.handles.visualizer
        if visualizer is not None and replay:
            visualizer.StartRecording(set_transforms_while_recording=False)
        bar = Progress(end, progress)
        error: BaseException | None = None
        t_wall, t_cpu = time.perf_counter(), time.process_time()
        t_start = self.context.get_time()
        try:
            t = t_start
            while t < end - 1e-12:
                t = min(t + 0.25, end)
                self.simulator.AdvanceTo(t)
                bar.update(t)
        except (Exception, KeyboardInterrupt) as e:  # keep what was logged, then re-raise
            error = e
        wall, cpu = time.perf_counter() - t_wall, time.process_time() - t_cpu
        bar.close()
        if visualizer is not None and replay:
            visualizer.StopRecording()
            visualizer.PublishRecording()
        log = collect_log(self.handles, self.context)
        summary = summarize_log(log, self.handles) if len(log["t"]) > 1 else {}
        simulated = self.context.get_time() - t_start
        c = self.config
        described = describe_config(c)
        summary.update(
            preset=described.label,
            overrides=[
                f"{line} (set_parameter)" if line.split(" ")[0] in self._set_keys else line
                for line in described.overrides
            ],
            scenario=c.scenario.name,
            test=c.scenario.test,
            controller=c.controller.type,
            sim_time_s=self.context.get_time(),
            wall_time_s=wall,
            cpu_time_s=cpu,
            realtime_factor=simulated / wall if wall > 0 else float("nan"),
            build_time_s=self.build_time_s,
            completed=error is None,
        )
        summary.update(course_summary(self.handles))
        for row in summary.get("per_course", []):
            if row["course"] in self.handles.aliases:
                row["alias"] = self.handles.aliases[row["course"]]
        if len(log["t"]) > 1:
            summary["warnings"], summary["measured"] = check_run(summary)
        result = RunResult(summary=summary, log=log, handles=self.handles)
        result.final_weights = {
            name: self.system(name).get_weights(self.context)
            for name in NET_NAMES
            if name in self.handles.systems
        }
        if error is not None:
            summary["error"] = f"{type(error).__name__}: {error}"
            result.error = error
        return result


def course_summary(handles: AfpHandles) -> dict:
    """What the run laid: its courses (with the paper's alias of each, on the bundled
    blade), the ones skipped and why, and for a part's run the part and its placement."""
    c = handles.config
    laid = list(dict.fromkeys(p.name for p in handles.paths))
    out: dict = {"courses": laid}
    if handles.aliases:
        out["course_aliases"] = dict(handles.aliases)
    if handles.motion_clearance:
        rows = handles.motion_clearance
        out["motion_clearance_m"] = min(r.clearance_m for r in rows)
        out["arm_clearance_m"] = min(r.arm_clearance_m for r in rows)
        out["motion_clearance"] = [r.as_dict() for r in rows]
    if c.scenario.name == PART_SCENARIO:
        placement = c.cell.part.placement

        out["part"] = {
            "stl": str(part_stl_path(c.cell.part)),
            "units": c.cell.part.units,
            "units_read": part_courses(c)[0].units,
            "p_WP": list(placement.p_WP),
            "rpy_WP_deg": list(placement.rpy_WP_deg),
            "placement": "auto" if handles.placement is not None else "config",
        }
        choice = handles.placement
        if choice is not None:
            out["part"]["placement_search"] = {
                "candidates": choice.candidates,
                "courses_ok": choice.courses_ok,
                "joint_margin_rad": choice.margin_rad,
                "clearance_m": choice.clearance_m,
                "wall_time_s": choice.wall_time_s,
            }
        out["skipped_courses"] = [
            {"course": p.course, "s_m": p.s_m, "reason": p.reason, "message": p.line()}
            for p in handles.skipped
        ]
    return out


def run_simulation(
    config: SimulationConfig,
    out_dir: str | Path | None = None,
    replay: bool = False,
    figures: bool = True,
    progress: bool = True,
    meshcat=None,
    resolved=None,
    keep_log: bool = True,
) -> RunResult:
    """Builds, runs and (with `out_dir`) saves one simulation. Returns its summary and log."""
    # Bad input fails before anything starts: the config, then the output folder.
    # resolve_config validated what it resolved: validate, plan and build once each.
    run = prepare_run(config, validated=resolved is not None and resolved.config is config)
    config, choice = run.config, run.placement
    if choice is not None and progress:
        print(choice.describe(), file=sys.stderr)
    commissioned = None
    if config.commission.enabled:  # the cell identifies itself first; the run uses it
        commissioned = commission(run, progress=progress)
        config = commissioned.applied(config)
        run = PreparedRun(config, choice, run.part_mesh)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    if replay and meshcat is None:
        meshcat = start_meshcat(progress)
    sim = AfpSimulation(run, meshcat=meshcat)
    if resolved is not None and choice is not None:  # the search's pose is an override
        found = [
            f"{line} (--placement auto)"
            for line in describe_config(config).overrides
            if line.startswith("cell.part.placement.")
        ]
        kept = [line for line in resolved.overrides if not line.startswith("cell.part.placement.")]
        resolved = dataclasses.replace(resolved, config=config, overrides=kept + found)
    resolved = resolved or describe_config(config)
    if out is not None:
        resolved_portable = dataclasses.replace(resolved, config=portable_config(config))
        (out / "config.yaml").write_text(dump_with_provenance(resolved_portable))
    result = sim.run(progress=progress, replay=replay)
    if out is not None:
        result.files["config"] = str(out / "config.yaml")
    result.summary.update(preset=resolved.label, overrides=list(resolved.overrides))
    if commissioned is not None:
        result.summary["commissioning"] = dict(commissioned.report)
    result.out_dir = out
    if out is not None:
        write_run_folder(result, out, keep_log, figures, meshcat if replay else None)
    if result.error is not None:
        raise result.error
    return result
