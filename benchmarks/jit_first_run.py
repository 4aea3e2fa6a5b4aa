"""What the compiled kernels add to a first run: numba's import and the kernels' compile
(cold cache) or load (warm cache), each in a fresh process.

    .venv/bin/python benchmarks/jit_first_run.py [--repeats 3]

For each case a fresh interpreter builds the Scenario II Test 3 PID+NN simulation and runs
its first 20 ms (every kernel is called), once with the kernels' on-disk cache removed
(cold: numba compiles them all) and once with it in place (warm: the usual first run on a
machine after the very first). Printed: the wall time of that first run in each case,
and the time of the first call of every kernel on tiny inputs (compile or cache load)
with numba's import. Removing the cache touches only numba's files (*.nbi, *.nbc) in the
package's __pycache__ folders.
"""

import argparse
import json
import statistics
import subprocess
import sys

from afp_drake import PROJECT_ROOT

ROOT = PROJECT_ROOT

FIRST_RUN = """
import time, json, dataclasses
t0 = time.perf_counter()
from afp_drake.sim.presets import preset
from afp_drake.sim.simulation import AfpSimulation
config = preset("II", 3, "pid-nn")
sim = AfpSimulation(config)
sim.simulator.AdvanceTo(0.02)
t1 = time.perf_counter()
print(json.dumps({"first_run_s": t1 - t0}))
"""

KERNELS_ONLY = """
import time, json
import numpy as np
t0 = time.perf_counter()
import numba  # noqa: F401
t1 = time.perf_counter()
from afp_drake.controllers import kernels as k
from afp_drake.cell import ft_kernel
from afp_drake.planning.task_frame import jacobian_in_task_frame
n, z6, z = 6, np.zeros(6), np.zeros((6, 6))
chan = np.ones((4, n))
fw = k.nn_forward(np.zeros(34 * n), np.zeros(8 * n), z6, z6, z6, np.ones(10), chan, True)
k.nn_backprop_update(np.zeros(34 * n), np.zeros(8 * n), fw, z6, z6, z6, chan, 1.0, True, False)
k.hybrid_reference(z6, z6, z6, z6, np.eye(6), np.ones(6), 1e-4)
k.selection_mix(z6, 1.0, np.eye(6), 2, 1e-4, True, z6, z6 + 1, np.zeros(14), 0.0, 0.1)
k.pid_terms(z6, z6, z6, z6, z6, z6, z6, z6, z6, z6, z6, 1e-3, 0)
ft_kernel.ft_measurement(z6, np.eye(3), np.eye(3), np.ones(3), np.ones(3), True, np.ones(3),
                         z6, np.eye(6), np.ones(3), np.ones(3), True)
jacobian_in_task_frame(z, np.eye(3).ravel())
t2 = time.perf_counter()
print(json.dumps({"numba_import_s": t1 - t0, "kernels_first_call_s": t2 - t1}))
"""


def clear_cache() -> int:
    files = [
        p
        for folder in (ROOT / "afp_drake").rglob("__pycache__")
        for p in folder.iterdir()
        if p.suffix in (".nbi", ".nbc")
    ]
    for p in files:
        p.unlink()
    return len(files)


def fresh(code: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    results = {"cold": [], "warm": []}
    for _ in range(args.repeats):
        clear_cache()
        results["cold"].append(fresh(KERNELS_ONLY) | fresh(FIRST_RUN))  # compile, then load
        results["warm"].append(fresh(KERNELS_ONLY) | fresh(FIRST_RUN))
    # The cold first run above found the cache the kernel script had just written: time
    # a first run that compiles everything itself too.
    clear_cache()
    cold_run = [fresh(FIRST_RUN)["first_run_s"]]
    fresh(KERNELS_ONLY)
    for case, rows in results.items():
        imp = statistics.median(r["numba_import_s"] for r in rows)
        call = statistics.median(r["kernels_first_call_s"] for r in rows)
        print(f"{case} cache: numba import {imp:.2f} s, first call of the kernels {call:.2f} s")
    warm_run = statistics.median(r["first_run_s"] for r in results["warm"])
    print(
        f"first run (build + 20 ms simulated), fresh process: warm cache {warm_run:.2f} s, "
        f"cold cache {cold_run[0]:.2f} s"
    )


if __name__ == "__main__":
    main()
