"""CPU time per 1 ms step of the full AFP diagram at two commits, interleaved in one run.

    .venv/bin/python benchmarks/before_after.py [--before REF] [--after REF]
        [--scenario II --test 3 --controller pid-nn] [--start 8] [--window 0.5] [--repeats 7]
        [--set KEY=VALUE ...]

Each commit is checked out in a temporary git worktree (`--after` defaults to the working
tree itself) and runs in its own worker process: it builds the run, advances it to
`--start` s, then advances one window of `--window` s at each request and reports the CPU
time of that window (`time.process_time` of its own process). The two workers are
asked in turn, window by window, so that load from elsewhere on the machine falls on both
alike. Printed: min and median µs/step of each and the ratio after / before. Both workers
run the same Python (this venv); each imports the package of its own checkout. `--set`
(repeatable) changes the preset in both alike, e.g. the real cell's F/T sensor:
`--set ft_sensor.noise_force_std=0.05 --set ft_sensor.lowpass_cutoff_hz=200`.

The default `--before` is 991d1a3, the last commit before the speed work of
docs/benchmarks.md ("Where a step's time goes").
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEFORE = "991d1a3"


def worker(repo: str, scenario: str, test: int, controller: str, start: float, sets) -> None:
    """Builds the run from `repo`'s package, then times windows on request (stdin lines
    holding a window length in s; answers one JSON line each)."""
    sys.path.insert(0, repo)
    from afp_drake.sim.presets import preset
    from afp_drake.sim.resolve import parse_set, with_values
    from afp_drake.sim.simulation import AfpSimulation

    values = dict(parse_set(item) for item in sets)
    sim = AfpSimulation(with_values(preset(scenario, test, controller), values, "--set"))
    sim.simulator.AdvanceTo(start)
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        window = float(line)
        t = sim.simulator.get_context().get_time()
        c0 = time.process_time()
        sim.simulator.AdvanceTo(t + window)
        us = (time.process_time() - c0) / (window / 1e-3) * 1e6
        print(json.dumps({"us_per_step": us}), flush=True)


def start_worker(repo: Path, args) -> subprocess.Popen:
    cmd = [
        sys.executable,
        __file__,
        "--worker",
        str(repo),
        "--scenario",
        args.scenario,
        "--test",
        str(args.test),
        "--controller",
        args.controller,
        "--start",
        str(args.start),
    ]
    for item in args.set:
        cmd += ["--set", item]
    process = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    return process


def ask(process: subprocess.Popen, window: float) -> float:
    process.stdin.write(f"{window}\n")
    process.stdin.flush()
    return json.loads(process.stdout.readline())["us_per_step"]


def checkout(ref: str, into: Path) -> Path:
    done = subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", "--force", str(into), ref],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise SystemExit(
            f"before_after.py: cannot check out {ref!r} ({done.stderr.strip()}); give a commit "
            "of this clone's history with --before/--after (a shallow clone lacks old ones)"
        )
    return into


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", default=BEFORE, help="git ref of the baseline")
    parser.add_argument("--after", default=None, help="git ref (default: this working tree)")
    parser.add_argument("--scenario", default="II")
    parser.add_argument("--test", type=int, default=3)
    parser.add_argument("--controller", default="pid-nn")
    parser.add_argument("--start", type=float, default=8.0, help="s into the run")
    parser.add_argument("--window", type=float, default=0.5, help="simulated s per window")
    parser.add_argument("--repeats", type=int, default=7, help="windows per commit")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="a config value, both"
    )
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.scenario, args.test, args.controller, args.start, args.set)
        return

    with tempfile.TemporaryDirectory(prefix="afp-before-after-") as tmp:
        trees = {"before": checkout(args.before, Path(tmp) / "before")}
        trees["after"] = checkout(args.after, Path(tmp) / "after") if args.after else ROOT
        try:
            workers = {name: start_worker(tree, args) for name, tree in trees.items()}
            for process in workers.values():
                json.loads(process.stdout.readline())  # built and at --start
            samples = {name: [] for name in workers}
            for _ in range(args.repeats):
                for name, process in workers.items():
                    samples[name].append(ask(process, args.window))
            for process in workers.values():
                process.stdin.close()
                process.wait()
        finally:
            for tree in trees.values():
                if tree != ROOT:
                    subprocess.run(
                        ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                        capture_output=True,
                    )
    label = {"before": args.before, "after": args.after or "working tree"}
    print(
        f"Scenario {args.scenario} Test {args.test} {args.controller}, CPU µs per 1 ms step, "
        f"{args.repeats} interleaved windows of {args.window:g} s from t = {args.start:g} s"
        + (f", with {', '.join(args.set)}" if args.set else "")
    )
    stats = {name: (min(v), statistics.median(v)) for name, v in samples.items()}
    for name, (lo, med) in stats.items():
        print(f"  {name:6s} {label[name]:14s} min {lo:7.0f}  median {med:7.0f}")
    (b_min, b_med), (a_min, a_med) = stats["before"], stats["after"]
    print(f"  after / before: {a_med / b_med:.3f} (medians), {a_min / b_min:.3f} (minima)")


if __name__ == "__main__":
    main()
