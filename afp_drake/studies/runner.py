"""The one batch runner of every study: a list of runs, each its own folder, on an executor.

    points = [make_point({"case": "nominal"}, config, "case nominal"), …]
    with make_executor(workers=2) as executor:           # or scheduler="tcp://HOST:PORT"
        summaries, ran = run_points(points, out, executor)

A point is a validated configuration named by the hash of its YAML (or by a name the study
gives it). `run_points` runs every point that is not already complete in `out/runs/<id>/`
(`resume`: a folder holding a complete summary of the same configuration is read back),
records a failing run with its error (`error.txt` in its folder) and goes on with the
others. The executor is an argument: `SerialExecutor` (in this process), `LocalExecutor`
(a pool of spawned processes) or `DaskExecutor` (a Dask `LocalCluster` of single-threaded
workers, or a running scheduler whose workers may be on other machines with the same
project installed); `make_executor` picks one. The summaries are the same whichever runs
them: each run is the same configuration text loaded the same way.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import json
import multiprocessing
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from afp_drake.errors import AfpInputError
from afp_drake.sim.config import SimulationConfig, validate_config
from afp_drake.sim.simulation import run_simulation


@dataclass
class RunPoint:
    """One run of a study: its values (what the study varies), its configuration, that
    configuration's YAML text and the name of its folder under `out/runs/`."""

    values: dict[str, object]
    config: SimulationConfig
    config_yaml: str = ""
    run_id: str = ""


def make_point(
    values: dict, config: SimulationConfig, where: str, run_id: str | None = None
) -> RunPoint:
    """A validated point, named `run_id` or by the hash of its full config (a bad one
    raises one AfpInputError prefixed with `where`: which grid point or case it is)."""
    try:
        validate_config(config)
    except AfpInputError as e:
        raise AfpInputError(f"{where}: {e}") from None
    text = yaml_dump_typed(config)
    return RunPoint(values, config, text, run_id or hashlib.sha256(text.encode()).hexdigest()[:12])


def run_point(config_yaml: str, run_dir: str, keep_logs: bool, figures: bool = False) -> dict:
    """Runs one configuration into `run_dir` (in a worker). Returns its summary, or
    {"error": …} when it fails; never raises."""
    out = Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "as_laid.npz"):  # an earlier run's, of another config
        (out / stale).unlink(missing_ok=True)
    (out / "config.yaml").write_text(config_yaml)
    t0 = time.perf_counter()
    try:
        config = yaml_load_typed(schema=SimulationConfig, data=config_yaml)
        result = run_simulation(
            config, out, replay=False, figures=figures, progress=False, keep_log=keep_logs
        )
        summary = dict(result.summary)
    except Exception as e:  # recorded, the study goes on
        summary = {"error": f"{type(e).__name__}: {e}", "completed": False}
        summary["wall_time_s"] = time.perf_counter() - t0
        (out / "error.txt").write_text(traceback.format_exc())
    (out / "config.yaml").write_text(config_yaml)  # the study's own text, for resuming
    return summary


def _finished(
    run_dir: Path, config_yaml: str, keep_logs: bool = False, needs: tuple[str, ...] = ()
) -> dict | None:
    """The summary of a complete earlier run of the same configuration (with its log if
    `keep_logs`, and every file of `needs`), else None."""
    try:
        if (run_dir / "config.yaml").read_text() != config_yaml:
            return None
        if keep_logs and not (run_dir / "log.npz").exists():
            return None
        if not all((run_dir / name).exists() for name in needs):
            return None
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not summary.get("completed"):
        return None
    # summary.json writes NaN as null: the same row whether run now or resumed.
    return {k: float("nan") if v is None else v for k, v in summary.items()}


class SerialExecutor:
    """Runs each submitted call at once, in this process."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def submit(self, fn, *args) -> concurrent.futures.Future:
        future: concurrent.futures.Future = concurrent.futures.Future()
        try:
            future.set_result(fn(*args))
        except Exception as e:  # as a pool would: the caller reads it from the future
            future.set_exception(e)
        return future

    def as_completed(self, futures):
        return iter(futures)


class LocalExecutor:
    """A pool of `workers` spawned processes on this machine (one run each at a time)."""

    def __init__(self, workers: int):
        self.pool = concurrent.futures.ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn")
        )

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.pool.shutdown()

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def as_completed(self, futures):
        return concurrent.futures.as_completed(futures)


class DaskExecutor:
    """A Dask `LocalCluster` of `workers` single-threaded worker processes, or the running
    scheduler at `scheduler` (tcp://HOST:PORT)."""

    def __init__(self, workers: int = 2, scheduler: str | None = None):
        self.workers, self.scheduler = workers, scheduler
        self.client = self.cluster = None  # started at the first run: a resumed study needs none

    def _start(self) -> None:
        # Dask's distributed is heavy (a second or more to import): only a study loads it.
        from distributed import Client, LocalCluster, as_completed

        self._as_completed = as_completed
        if self.scheduler:
            self.client = Client(self.scheduler, timeout="30s")
        else:
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=40,  # errors only: a run's own failure is in its row
            )
            self.client = Client(self.cluster)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def submit(self, fn, *args):
        if self.client is None:
            self._start()
        return self.client.submit(fn, *args, pure=False)

    def as_completed(self, futures):
        return self._as_completed(futures) if futures else iter(())


def check_workers(workers: int, flag: str = "--workers") -> None:
    """A study's worker count, checked before anything runs."""
    if not workers >= 1:
        raise AfpInputError(f"{flag} {workers} must be ≥ 1")


def make_executor(workers: int = 2, scheduler: str | None = None, kind: str = "dask"):
    """The executor of a study: Dask (`kind` "dask", the default of sweep and robustness,
    or any `scheduler`), a local process pool ("local") or this process ("serial"; also
    "local" with one worker)."""
    check_workers(workers)
    if scheduler or kind == "dask":
        return DaskExecutor(workers, scheduler)
    if kind == "local" and workers > 1:
        return LocalExecutor(workers)
    if kind in ("local", "serial"):
        return SerialExecutor()
    raise AfpInputError(f"executor {kind!r}: use 'dask', 'local' or 'serial'")


def run_points(
    points: list[RunPoint],
    out: Path,
    executor,
    keep_logs: bool = False,
    progress: bool = True,
    name: str = "sweep",
    figures: bool = False,
    resume: bool = True,
    allow_empty: bool = False,
    needs: tuple[str, ...] = (),
) -> tuple[dict[str, dict], int]:
    """Runs every point not already complete in `out/runs/<run_id>/` on `executor`
    (with `resume`, complete points are read back: a summary of the same configuration
    and every file of `needs`; a failing point is recorded with its error; one that
    measured nothing is failed too unless `allow_empty`, `with_verdict`).
    Returns ({run_id: summary}, the number of points run now)."""
    verdict = (lambda s: s) if allow_empty else with_verdict
    (out / "runs").mkdir(parents=True, exist_ok=True)
    summaries: dict[str, dict] = {}
    todo = []
    for point in points:
        done = _finished(out / "runs" / point.run_id, point.config_yaml, keep_logs, needs)
        if resume and done is not None:
            summaries[point.run_id] = verdict(done)
        elif point.run_id not in {p.run_id for p in todo}:
            todo.append(point)
    if progress:
        print(
            f"{name}: {len(points)} points, {len(points) - len(todo)} already done, "
            f"{len(todo)} to run",
            file=sys.stderr,
        )
    t0 = time.perf_counter()
    futures = {
        executor.submit(
            run_point, p.config_yaml, str(out / "runs" / p.run_id), keep_logs, figures
        ): p
        for p in todo
    }
    for k, future in enumerate(executor.as_completed(futures), start=1):
        point = futures[future]
        try:
            summary = future.result()
        except Exception as e:  # a worker that died, not a run that failed
            summary = {"error": f"{type(e).__name__}: {e}", "completed": False}
        summaries[point.run_id] = summary = verdict(summary)
        if progress:
            elapsed = time.perf_counter() - t0
            left = elapsed / k * (len(todo) - k)
            status = "failed: " + summary["error"] if summary.get("error") else "done"
            print(
                f"{name}: {k}/{len(todo)} {point_label(point.values)} {status} "
                f"(elapsed {elapsed:.0f} s, about {left:.0f} s left)",
                file=sys.stderr,
            )
            for line in summary.get("warnings", [])[0 if summary.get("measured", True) else 1 :]:
                print(f"{name}:   warning: {line}", file=sys.stderr)  # the guard's, as simulate
    return summaries, len(todo)


def with_verdict(summary: dict) -> dict:
    """A run that completed but measured nothing it claims (sim.sanity: no contact phase,
    a negative contact force, non-finite results) is a failed point: its error says why."""
    if not summary.get("error") and summary.get("measured") is False:
        summary = {**summary, "error": "measured nothing: " + summary["warnings"][0]}
    return summary


def point_label(values: dict) -> str:
    """`key=value, …` of a point's values (the last part of a dotted key when only one)."""
    return ", ".join(
        f"{k.split('.')[-1] if len(values) == 1 else k}={cell_value(v)}" for k, v in values.items()
    )


def cell_value(value):
    """A value as a table cell holds it: a vector or mapping as its JSON text."""
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return value
