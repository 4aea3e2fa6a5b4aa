"""Speed-up of `sweep` from one worker to two on this machine.

    .venv/bin/python benchmarks/sweep.py [--runs 8] [--duration 6] [--repeats 2]

The same 8 short runs (Scenario II Test 3 PID+NN, `--duration` simulated seconds each,
eight force gains) on a LocalCluster of 1 and of 2 single-threaded workers, in turns
(1, 2, 1, 2, …), each time into a fresh folder (nothing resumed). Wall time, since the
point is parallelism; cluster start-up is included, as a user pays it. Target: ≥ 1.7×.
"""

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from afp_drake.sim.presets import preset
from afp_drake.studies.sweep import sweep  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--duration", type=float, default=6.0)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    grid = {"controller.force_pi.kp": [[2.0 + 0.5 * k] for k in range(args.runs)]}
    times: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(args.repeats):
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                result = sweep(
                    preset("II", 3, "pid-nn"),
                    grid,
                    out,
                    duration=args.duration,
                    workers=workers,
                    progress=False,
                    figures=False,
                )
                times[workers].append(time.perf_counter() - t0)
                assert not any(r["error"] for r in result.rows), result.rows
    one, two = (statistics.median(times[w]) for w in (1, 2))
    print(f"{args.runs} runs of {args.duration:g} s, Scenario II Test 3 PID+NN")
    for w in (1, 2):
        print(f"  {w} worker(s): " + ", ".join(f"{t:.1f}" for t in times[w]) + " s")
    print(
        f"  speed-up (medians): {one / two:.2f}x  (target >= 1.7: "
        f"{'met' if one / two >= 1.7 else 'NOT met'})"
    )


if __name__ == "__main__":
    main()
