"""Where a step of the full diagram goes: each Python system's calls per step and their
time, and a sampling profile (py-spy, native frames) of the same window.

    .venv/bin/python benchmarks/profile_step.py [--scenario II --test 3] [--start 8]
        [--steps 1000] [--sampled-steps 3000] [--no-sampling]

1. Every method of this package's LeafSystem classes (and their bases and mixins in the
   package) is wrapped, before the diagram is built, in a timer that counts its calls
   and its exclusive time (its own, less that of the wrapped methods it triggers); the
   run advances `--steps` 1 ms steps in contact. Printed per system (by its name in the
   diagram): calls per step and µs per step, and the ten costliest methods. Output-port
   lambdas declared inside a constructor are not wrapped: their time falls to whatever
   evaluated them (a wrapped method) or to the C++ share, which is the step's CPU time
   less the wrapped methods' time.
2. The same run, unwrapped, in a child process that py-spy samples for 3 s (200 Hz, Python
   and native C++ frames; it slows the child) while it advances `--sampled-steps` steps:
   the share of samples in the plant's own step, in each Python module of this package
   (its innermost frame, with the Drake calls it makes), in the loggers, in the
   witness-function query the simulator makes after every unrestricted update, and in
   the rest of Drake's framework. Needs ptrace (root, or ptrace_scope 0).
"""

import argparse
import collections
import functools
import inspect
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pydrake.systems.framework import LeafSystem

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from afp_drake.sim.presets import preset  # noqa: E402
from afp_drake.sim.simulation import AfpSimulation  # noqa: E402

EXCLUSIVE = collections.Counter()  # (id of the system, method) → s
CALLS = collections.Counter()
_STACK = [0.0]


def _timed(qualname: str, function):
    @functools.wraps(function)
    def timed(self, *args, **kwargs):
        t0 = time.perf_counter()
        _STACK.append(0.0)
        try:
            return function(self, *args, **kwargs)
        finally:
            dt = time.perf_counter() - t0
            children = _STACK.pop()
            key = (id(self), qualname)
            EXCLUSIVE[key] += dt - children
            CALLS[key] += 1
            _STACK[-1] += dt

    return timed


def own_classes() -> set[type]:
    """This package's LeafSystem classes, with their bases and mixins from the package."""
    import afp_drake.cell.contact_patch  # noqa: F401  (the modules that define them)
    import afp_drake.cell.disturbances  # noqa: F401
    import afp_drake.cell.ft_sensor  # noqa: F401
    import afp_drake.controllers  # noqa: F401
    import afp_drake.controllers.disturbance_observer  # noqa: F401
    import afp_drake.controllers.friction_feedforward  # noqa: F401
    import afp_drake.planning.task_frame  # noqa: F401

    found, todo = set(), list(LeafSystem.__subclasses__())
    while todo:
        cls = todo.pop()
        todo += cls.__subclasses__()
        if cls.__module__.startswith("afp_drake"):
            found |= {c for c in cls.__mro__ if c.__module__.startswith("afp_drake")}
    return found


def wrap_methods() -> None:
    for cls in own_classes():
        for name, value in list(vars(cls).items()):
            if inspect.isfunction(value) and name != "__init__":
                setattr(cls, name, _timed(f"{cls.__name__}.{name}", value))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="II")
    parser.add_argument("--test", type=int, default=3)
    parser.add_argument("--controller", default="pid-nn")
    parser.add_argument("--start", type=float, default=8.0, help="s into the run")
    parser.add_argument("--steps", type=int, default=1000, help="1 ms steps timed")
    parser.add_argument("--sampled-steps", type=int, default=3000, help="steps py-spy samples")
    parser.add_argument("--no-sampling", action="store_true", help="skip py-spy")
    parser.add_argument("--target", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    config = preset(args.scenario, args.test, args.controller)
    if args.target:
        target(config, args)
        return

    window = args.steps * config.cell.time_step
    wrap_methods()
    sim = AfpSimulation(config)
    names = {id(s): s.get_name() for s in sim.diagram.GetSystems()}
    sim.simulator.AdvanceTo(args.start)
    EXCLUSIVE.clear()
    CALLS.clear()
    c0 = time.process_time()
    sim.simulator.AdvanceTo(args.start + window)
    step_us = (time.process_time() - c0) / args.steps * 1e6

    per_system, per_method = collections.Counter(), collections.Counter()
    calls = collections.Counter()
    for (system, method), seconds in EXCLUSIVE.items():
        name = names.get(system, "?")
        per_system[name] += seconds
        per_method[f"{name}: {method}"] += seconds
        calls[name] += CALLS[(system, method)]
    python_us = sum(per_system.values()) / args.steps * 1e6
    print(
        f"Scenario {args.scenario} Test {args.test} {args.controller}, {args.steps} steps from "
        f"t = {args.start:g} s: {step_us:.0f} µs CPU a step with the timers on"
    )
    print(
        f"  Python systems' methods {python_us:.0f} µs a step, the C++ share "
        f"{step_us - python_us:.0f} µs"
    )
    print(f"  {'system':24s} {'calls/step':>10s} {'µs/step':>8s}")
    for name, seconds in per_system.most_common():
        print(f"  {name:24s} {calls[name] / args.steps:10.1f} {seconds / args.steps * 1e6:8.1f}")
    print("  costliest methods (µs/step):")
    for name, seconds in per_method.most_common(10):
        print(f"    {seconds / args.steps * 1e6:6.1f}  {name}")

    if not args.no_sampling:
        print_sampled(args)


def target(config, args) -> None:
    """The sampled child: builds and advances to --start, then one window on request."""
    sim = AfpSimulation(config)
    sim.simulator.AdvanceTo(args.start)
    print("ready", flush=True)
    sys.stdin.readline()
    sim.simulator.AdvanceTo(args.start + args.sampled_steps * config.cell.time_step)
    print("done", flush=True)
    sys.stdin.readline()


#: Where a native or Python frame puts a sample (the first match from the innermost out).
CATEGORIES = (
    ("plant step", re.compile(r"MultibodyPlant<double>::CalcStepUnrestricted")),
    ("witness-function query", re.compile(r"DoGetWitnessFunctions")),
    ("loggers (C++)", re.compile(r"VectorLogSink<double>::WriteToLog")),
)


def category(frames: list[str]) -> str:
    """The Python system (innermost frame of this package) or a C++ category."""
    for frame in reversed(frames):
        match = re.search(r"\((afp_drake/[\w/]+)\.py:\d+\)", frame)
        if match:
            return "Python: " + match.group(1).rsplit("/", 1)[-1]
    for name, pattern in CATEGORIES:
        if any(pattern.search(frame) for frame in frames):
            return name
    return "rest of Drake's framework"


def print_sampled(args) -> None:
    spy = Path(sys.executable).with_name("py-spy")
    cmd = [sys.executable, __file__, "--target", "--start", str(args.start)]
    cmd += ["--scenario", args.scenario, "--test", str(args.test)]
    cmd += ["--controller", args.controller, "--sampled-steps", str(args.sampled_steps)]
    child = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "ready"
    child.stdin.write("go\n")
    child.stdin.flush()
    time.sleep(0.3)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "samples.txt"
        record = [str(spy), "record", "--native", "--rate", "200", "--format", "raw"]
        record += ["--duration", "3", "--output", str(out), "--pid", str(child.pid)]
        try:
            subprocess.run(record, capture_output=True, timeout=300, check=True)
        except (subprocess.SubprocessError, OSError) as error:
            child.kill()
            print(f"\npy-spy did not sample ({error}); run as root or allow ptrace")
            return
        child.stdout.readline()  # done
        child.stdin.write("end\n")
        child.stdin.flush()
        child.wait()
        shares, total = collections.Counter(), 0
        for line in out.read_text().splitlines():
            stack, count = line.rsplit(" ", 1)
            frames = stack.split(";")
            if not any("AdvanceTo" in f for f in frames):
                continue  # the waits before and after the window
            shares[category(frames)] += int(count)
            total += int(count)
    print(f"\npy-spy, {total} samples in {args.sampled_steps} steps (share of the step):")
    for name, count in shares.most_common():
        print(f"  {100 * count / total:5.1f} %  {name}")


if __name__ == "__main__":
    main()
