"""Gain studies at scale: `afp-drake sweep` and `afp_drake.sweep(...)` on Dask.

    afp-drake sweep --config BASE.yaml --grid controller.force_pi.ki=0.2,2,20 \\
        --grid controller.pid.ki=[0.5,0.5,0.5,0.5,0.5,0.5],[50,50,50,50,50,50] \\
        --duration 10 --out results/sweep --workers 2

Each point of the grid (or `--random N` points drawn from it with `--seed`) is the base
configuration (resolved as `simulate` resolves it) with the swept dotted keys set, run
headless in its own folder `DIR/runs/<hash of its config>/` (`config.yaml`,
`summary.json`, and `log.npz` with `--keep-logs`). The runs go to a Dask cluster: a
`LocalCluster` of N single-threaded worker processes, or an existing scheduler
(`--scheduler tcp://HOST:PORT`) whose workers may be on other machines with the same
project installed. `DIR/results.csv` has one row per point: the swept keys, the run's
folder and error (if any), then every summary field; `DIR/figures/` plots a metric
against one swept key, heat maps for two, and path RMSE against force RMSE with the
Pareto front for any number.

A sweep resumes: a point whose folder holds a complete summary of the same configuration
is not run again. A point that fails is recorded with its error and the others go on.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from afp_drake.errors import AfpInputError
from afp_drake.sim.config import SimulationConfig

#: The summary's headline metrics, plotted by the sweep's figures.
PATH_METRIC, FORCE_METRIC = "rmse_xyz_m", "force_rmse_pct"


@dataclass
class SweepPoint:
    """One point of a sweep: the swept values and the run's configuration."""

    values: dict[str, object]
    config: SimulationConfig
    config_yaml: str = ""
    run_id: str = ""


@dataclass
class SweepResult:
    """The table of a sweep (one dict a point) and where it was written."""

    rows: list[dict] = field(default_factory=list)
    keys: list[str] = field(default_factory=list)
    out_dir: Path | None = None
    ran: int = 0  # points run now (the others were resumed or failed before running)

    def column(self, name: str) -> list:
        return [r.get(name) for r in self.rows]


def parse_grid(items: list[str]) -> dict[str, list]:
    """["KEY=V1,V2,…", …] → {key: [values]} (YAML-typed; vectors as [a, b, c])."""
    from afp_drake.sim.resolve import LABEL_KEYS, parse_set

    grid: dict[str, list] = {}
    for item in items:
        key, _, raw = item.partition("=")
        parse_set(f"{key}=0")  # names an unknown key, and a missing '='
        try:
            values = yaml.safe_load(f"[{raw}]")
        except yaml.YAMLError:
            raise AfpInputError(f"--grid {item!r}: values must be YAML, comma-separated") from None
        if not values:
            raise AfpInputError(f"--grid {item!r}: give at least one value after '='")
        if key.strip() in LABEL_KEYS:
            raise AfpInputError(
                f"--grid {item!r}: {key.strip()} names the preset, which sets other fields too "
                "(a test its perturbation); run one sweep per preset "
                f"({LABEL_KEYS[key.strip()]}), or sweep the field itself (e.g. "
                "scenario.perturbation.amplitude)"
            )
        if key.strip() in grid:
            raise AfpInputError(f"--grid: {key.strip()} is given twice")
        grid[key.strip()] = values
    return grid


def grid_points(grid: dict[str, list], random: int = 0, seed: int = 0) -> list[dict]:
    """Every combination of the grid's values, or `random` of them drawn without
    replacement (all of them if the grid has fewer)."""
    keys = list(grid)
    combos = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]
    if random and random < len(combos):
        rng = np.random.default_rng(seed)
        combos = [combos[i] for i in sorted(rng.choice(len(combos), size=random, replace=False))]
    return combos


def sweep_point(values: dict, config: SimulationConfig, where: str) -> SweepPoint:
    """A validated point, named by the hash of its full config (a bad one raises one
    AfpInputError prefixed with `where`: which grid point or case it is)."""
    from pydrake.common.yaml import yaml_dump_typed

    from afp_drake.sim.config import validate_config

    try:
        validate_config(config)
    except AfpInputError as e:
        raise AfpInputError(f"{where}: {e}") from None
    text = yaml_dump_typed(config)
    run_id = hashlib.sha256(text.encode()).hexdigest()[:12]
    return SweepPoint(values, config, text, run_id)


def make_points(base: SimulationConfig, grid: dict[str, list], random: int = 0, seed: int = 0):
    from afp_drake.sim.resolve import with_values

    return [
        sweep_point(values, with_values(base, values, "--grid"), f"--grid point {_label(values)}")
        for values in grid_points(grid, random, seed)
    ]


def run_point(config_yaml: str, run_dir: str, keep_logs: bool) -> dict:
    """Runs one configuration into `run_dir` (on a Dask worker). Returns its summary, or
    {"error": …} when it fails; never raises."""
    from pydrake.common.yaml import yaml_load_typed

    from afp_drake.sim.simulation import run_simulation

    out = Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(config_yaml)
    try:
        config = yaml_load_typed(schema=SimulationConfig, data=config_yaml)
        result = run_simulation(
            config, out, replay=False, figures=False, progress=False, keep_log=keep_logs
        )
        summary = dict(result.summary)
    except Exception as e:  # recorded, the sweep goes on
        summary = {"error": f"{type(e).__name__}: {e}", "completed": False}
        (out / "error.txt").write_text(traceback.format_exc())
    (out / "config.yaml").write_text(config_yaml)  # the sweep's own text, for resuming
    return summary


def _finished(run_dir: Path, config_yaml: str, keep_logs: bool = False) -> dict | None:
    """The summary of a complete earlier run of the same configuration (with its log if
    `keep_logs`), else None."""
    try:
        if (run_dir / "config.yaml").read_text() != config_yaml:
            return None
        if keep_logs and not (run_dir / "log.npz").exists():
            return None
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not summary.get("completed"):
        return None
    # summary.json writes NaN as null: the same row whether run now or resumed.
    return {k: float("nan") if v is None else v for k, v in summary.items()}


def sweep(
    base: SimulationConfig,
    grid: dict[str, list],
    out: str | Path,
    *,
    random: int = 0,
    seed: int = 0,
    duration: float | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    keep_logs: bool = False,
    progress: bool = True,
    figures: bool = True,
) -> SweepResult:
    """Runs `base` at every point of `grid` on Dask; writes and returns the table.

    Args:
        base: the configuration every point starts from.
        grid: dotted key → values, e.g. {"controller.force_pi.kp": [2.0, 4.0, 8.0]}.
        out: the sweep's folder (results.csv, runs/, figures/).
        random, seed: run only `random` points drawn from the grid.
        duration: simulated seconds of every run (None: the base's).
        workers: LocalCluster worker processes (one thread each) when no scheduler.
        scheduler: address of a running Dask scheduler (tcp://HOST:PORT) to use instead.
        keep_logs: keep each run's log.npz.
    """
    if workers < 1:
        raise AfpInputError(f"--workers {workers} must be ≥ 1")
    if random < 0:
        raise AfpInputError(f"--random {random} must be ≥ 0 (0: every point of the grid)")
    if duration is not None:
        if not (np.isfinite(duration) and duration >= 0):
            raise AfpInputError(f"--duration {duration} must be a number of seconds ≥ 0")
        base = _with_duration(base, duration)
    points = make_points(base, grid, random, seed)
    out = Path(out)
    summaries, ran = run_points(points, out, workers, scheduler, keep_logs, progress)
    result = SweepResult(keys=list(grid), out_dir=out, ran=ran)
    for point in points:
        summary = summaries[point.run_id]
        row = {**{k: _cell(v) for k, v in point.values.items()}, "run": point.run_id}
        row["error"] = summary.get("error", "")
        row |= {k: v for k, v in summary.items() if k != "error"}
        result.rows.append(row)
    write_results(result, out / "results.csv")
    if figures:
        from afp_drake.studies.sweep_plots import sweep_figures

        sweep_figures(result, out / "figures")
    return result


def run_points(
    points: list[SweepPoint],
    out: Path,
    workers: int = 2,
    scheduler: str | None = None,
    keep_logs: bool = False,
    progress: bool = True,
    name: str = "sweep",
) -> tuple[dict[str, dict], int]:
    """Runs every point not already complete in `out/runs/<run_id>/` on Dask (resumed
    points are read back; a failing point is recorded with its error). Returns
    ({run_id: summary}, the number of points run now)."""
    (out / "runs").mkdir(parents=True, exist_ok=True)
    summaries: dict[str, dict] = {}
    todo = []
    for point in points:
        done = _finished(out / "runs" / point.run_id, point.config_yaml, keep_logs)
        if done is not None:
            summaries[point.run_id] = done
        elif point.run_id not in {p.run_id for p in todo}:
            todo.append(point)
    if progress:
        print(
            f"{name}: {len(points)} points, {len(points) - len(todo)} already done, "
            f"{len(todo)} to run",
            file=sys.stderr,
        )
    if todo:
        summaries |= _run_on_dask(todo, out, workers, scheduler, keep_logs, progress, name)
    return summaries, len(todo)


def _with_duration(config: SimulationConfig, duration: float) -> SimulationConfig:
    from afp_drake.sim.resolve import with_values

    return with_values(config, {"scenario.duration": float(duration)}, "--duration")


def _run_on_dask(
    todo, out: Path, workers: int, scheduler, keep_logs: bool, progress: bool, name="sweep"
):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler, timeout="30s")
    else:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,  # errors only: a run's own failure is in its row
        )
        client = Client(cluster)
    summaries = {}
    t0 = time.perf_counter()
    try:
        futures = {
            client.submit(
                run_point, p.config_yaml, str(out / "runs" / p.run_id), keep_logs, pure=False
            ): p
            for p in todo
        }
        for k, future in enumerate(as_completed(futures), start=1):
            point = futures[future]
            try:
                summary = future.result()
            except Exception as e:  # a worker that died, not a run that failed
                summary = {"error": f"{type(e).__name__}: {e}", "completed": False}
            summaries[point.run_id] = summary
            if progress:
                elapsed = time.perf_counter() - t0
                left = elapsed / k * (len(todo) - k)
                status = "failed: " + summary["error"] if summary.get("error") else "done"
                print(
                    f"{name}: {k}/{len(todo)} {_label(point.values)} {status} "
                    f"(elapsed {elapsed:.0f} s, about {left:.0f} s left)",
                    file=sys.stderr,
                )
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return summaries


def _label(values: dict) -> str:
    return ", ".join(
        f"{k.split('.')[-1] if len(values) == 1 else k}={_cell(v)}" for k, v in values.items()
    )


def _cell(value):
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return value


def write_results(result: SweepResult, path: Path) -> None:
    """results.csv: the swept keys, run and error, then every summary field."""
    columns = [*result.keys, "run", "error"]
    for row in result.rows:
        columns += [k for k in row if k not in columns]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in result.rows:
            writer.writerow({k: _cell(row.get(k, "")) for k in columns})
