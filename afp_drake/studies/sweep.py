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
import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from afp_drake.errors import AfpInputError
from afp_drake.sim.config import SimulationConfig
from afp_drake.sim.resolve import LABEL_KEYS, parse_set, with_values
from afp_drake.studies.runner import (
    cell_value,
    check_workers,
    make_executor,
    make_point,
    point_label,
    run_points,
)
from afp_drake.studies.sweep_plots import sweep_figures

#: The summary's headline metrics, plotted by the sweep's figures.
PATH_METRIC, FORCE_METRIC = "rmse_xyz_m", "force_rmse_pct"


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


def make_points(base: SimulationConfig, grid: dict[str, list], random: int = 0, seed: int = 0):

    return [
        make_point(
            values, with_values(base, values, "--grid"), f"--grid point {point_label(values)}"
        )
        for values in grid_points(grid, random, seed)
    ]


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
    allow_empty: bool = False,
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
        allow_empty: keep a run that measured nothing it claims (no contact phase, …:
            afp_drake.sim.sanity) as a point instead of recording it as failed.
    """
    check_workers(workers)
    if random < 0:
        raise AfpInputError(f"--random {random} must be ≥ 0 (0: every point of the grid)")
    if duration is not None:
        if not (np.isfinite(duration) and duration >= 0):
            raise AfpInputError(f"--duration {duration} must be a number of seconds ≥ 0")
        base = _with_duration(base, duration)
    points = make_points(base, grid, random, seed)
    out = Path(out)
    with make_executor(workers, scheduler) as executor:
        summaries, ran = run_points(
            points, out, executor, keep_logs, progress, allow_empty=allow_empty
        )
    result = SweepResult(keys=list(grid), out_dir=out, ran=ran)
    for point in points:
        summary = summaries[point.run_id]
        row = {**{k: cell_value(v) for k, v in point.values.items()}, "run": point.run_id}
        row["error"] = summary.get("error", "")
        row |= {k: v for k, v in summary.items() if k != "error"}
        result.rows.append(row)
    write_results(result, out / "results.csv")
    if figures:
        sweep_figures(result, out / "figures")
    return result


def _with_duration(config: SimulationConfig, duration: float) -> SimulationConfig:

    return with_values(config, {"scenario.duration": float(duration)}, "--duration")


def write_results(result: SweepResult, path: Path) -> None:
    """results.csv: the swept keys, run and error, then every summary field."""
    columns = [*result.keys, "run", "error"]
    for row in result.rows:
        columns += [k for k in row if k not in columns]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in result.rows:
            writer.writerow({k: cell_value(row.get(k, "")) for k in columns})
