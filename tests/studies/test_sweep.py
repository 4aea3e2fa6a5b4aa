"""`afp-drake sweep`: grid points on Dask workers, a table of results, resuming, failures
recorded, and a real scheduler with workers in separate processes."""

import csv
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from afp_drake import PROJECT_ROOT
from afp_drake.errors import AfpInputError
from afp_drake.sim.presets import preset
from afp_drake.studies.sweep import grid_points, parse_grid, sweep
from afp_drake.studies.sweep_plots import pareto_front

#: s simulated per run: the approach only, enough to test the machinery (allow_empty keeps
#: such a run, which measures no contact, as a point; tests/sim/test_sanity.py checks that
#: without it the point is failed)
DURATION = 1.0


def _base():
    return preset("II", 1, "pid")


def test_parse_grid_reads_yaml_values_and_vectors():
    grid = parse_grid(["controller.f_d=9,10.5", "controller.pid.ki=[1,1,1,1,1,1],[2,2,2,2,2,2]"])
    assert grid == {
        "controller.f_d": [9, 10.5],
        "controller.pid.ki": [[1] * 6, [2] * 6],
    }
    with pytest.raises(AfpInputError, match="'fd' is not a field"):
        parse_grid(["controller.fd=1,2"])
    with pytest.raises(AfpInputError, match="names the preset"):
        parse_grid(["scenario.test=1,2,3"])  # a test is also its perturbation: not a label
    with pytest.raises(AfpInputError, match="--random -1"):
        sweep(_base(), {"controller.f_d": [9.0]}, "/nonexistent", random=-1, progress=False)


def test_random_points_are_drawn_from_the_grid_reproducibly():
    grid = {"a": [1, 2, 3], "b": [4, 5, 6]}
    assert len(grid_points(grid)) == 9
    drawn = grid_points(grid, random=4, seed=3)
    assert len(drawn) == 4 and drawn == grid_points(grid, random=4, seed=3)
    assert all(p in grid_points(grid) for p in drawn)


def test_pareto_front_keeps_the_points_nothing_beats_in_both():
    import numpy as np

    x = np.array([1.0, 2.0, 3.0, 2.5, np.nan])
    y = np.array([3.0, 1.0, 0.5, 2.0, 0.1])
    assert pareto_front(x, y).tolist() == [0, 1, 2]  # (2.5, 2) is beaten by (2, 1)


@pytest.fixture(scope="module")
def four_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    grid = {"controller.f_d": [9.0, 10.0], "controller.force_pi.kp": [[2.0], [4.0]]}
    result = sweep(
        _base(), grid, out, duration=DURATION, workers=2, progress=False, allow_empty=True
    )
    return out, grid, result


def test_a_sweep_of_four_runs_writes_one_row_each(four_runs):
    out, grid, result = four_runs
    assert result.ran == 4 and len(result.rows) == 4
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    assert list(rows[0])[:4] == ["controller.f_d", "controller.force_pi.kp", "run", "error"]
    assert {"rmse_xyz_all_m", "sim_time_s", "completed"} <= set(rows[0])
    for row in rows:
        assert row["error"] == "" and row["completed"] == "True"
        assert float(row["sim_time_s"]) == pytest.approx(DURATION)
        run = out / "runs" / row["run"]
        saved = json.loads((run / "summary.json").read_text())
        assert saved["sim_time_s"] == pytest.approx(DURATION)
        config = (run / "config.yaml").read_text()
        assert f"f_d: {float(row['controller.f_d'])}" in config
        assert not (run / "log.npz").exists()  # logs only with keep_logs
    assert (out / "figures" / "heat_maps.png").exists()


def test_resuming_runs_nothing(four_runs):
    out, grid, first = four_runs
    again = sweep(
        _base(), grid, out, duration=DURATION, workers=2, progress=False, allow_empty=True
    )
    assert again.ran == 0
    # Asking for the logs now reruns the points that were run without them.
    one = {"controller.f_d": [9.0], "controller.force_pi.kp": [[2.0]]}
    with_logs = sweep(
        _base(),
        one,
        out,
        duration=DURATION,
        workers=1,
        keep_logs=True,
        progress=False,
        allow_empty=True,
        figures=False,
    )
    assert with_logs.ran == 1 and (out / "runs" / with_logs.rows[0]["run"] / "log.npz").exists()
    assert again.column("rmse_xyz_all_m") == first.column("rmse_xyz_all_m")


def test_a_failing_run_is_recorded_and_the_others_complete(tmp_path):
    grid = {"scenario.initial_position": [[], [5.0, 5.0, 5.0]]}  # the second: out of reach
    result = sweep(
        _base(), grid, tmp_path, duration=DURATION, workers=2, progress=False, allow_empty=True
    )
    good, bad = result.rows
    assert good["error"] == "" and good["completed"]
    assert bad["error"] and not bad["completed"]
    assert (tmp_path / "runs" / bad["run"] / "error.txt").exists()
    # A failed run is not "finished": resuming runs it again.
    assert (
        sweep(
            _base(), grid, tmp_path, duration=DURATION, workers=1, progress=False, allow_empty=True
        ).ran
        == 1
    )


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_sweep_on_a_scheduler_with_two_separate_workers(tmp_path):
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command is not installed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=str(PROJECT_ROOT))
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            **quiet,
        )
    ]
    try:
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [dask, "worker", address, "--nthreads", "1", "--no-dashboard"], **quiet
                )
            )
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            workers = client.scheduler_info()["workers"]
        grid = {"controller.f_d": [9.0, 11.0]}
        result = sweep(
            _base(),
            grid,
            tmp_path,
            duration=DURATION,
            scheduler=address,
            progress=False,
            allow_empty=True,
        )
        assert [r["error"] for r in result.rows] == ["", ""]
        assert len(workers) == 2
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
    time.sleep(0.1)


def test_a_resumed_row_reads_as_a_fresh_one(four_runs):
    import math

    out, grid, first = four_runs
    again = sweep(
        _base(), grid, out, duration=DURATION, workers=1, progress=False, allow_empty=True
    )
    for a, b in zip(first.rows, again.rows, strict=True):
        for key, value in a.items():
            if isinstance(value, float) and math.isnan(value):
                assert isinstance(b[key], float) and math.isnan(b[key]), key
