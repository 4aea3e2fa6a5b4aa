"""CPU time per 1 ms step of the full AFP diagram, against the plant alone, same run.

    .venv/bin/python benchmarks/realtime.py [--window 0.5] [--repeats 7] [--start 8]

1. The full Scenario II Test 3 PID+NN diagram (no Meshcat), in steady contact on the
   blade (after `--start` s of the run): CPU µs per 1 ms step.
2. The plant alone in the same contact: the arm holding the roller on the same course
   point with 10 N through C++ systems only (afp_drake/sim/press.py), same blade mesh
   and roller: the plant step's own cost.
3. The same full diagram with its loggers sampling once a second: what logging (and the
   outputs only the loggers read) costs.
4. With `--set KEY=VALUE` (repeatable): the full diagram with those config values, beside
   the default one, to measure what a block costs (e.g. `controller.dynamics_feedforward=false`).

The variants are advanced window by window in turn, in one process, so that load from
elsewhere on the machine falls on all of them alike; each window is timed in CPU time of
this process (`time.process_time`), not wall time. Printed: min and median per variant,
and the ratio full / plant (of the medians, and of the minima). The speed bar is on that
ratio: the full step divided by the plant step measured in the same run.
"""

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

from pydrake.systems.analysis import Simulator

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from afp_drake.sim.presets import preset
from afp_drake.sim.press import build_press_demo  # noqa: E402
from afp_drake.sim.resolve import parse_set, with_values
from afp_drake.sim.simulation import AfpSimulation  # noqa: E402


def cpu_us_per_step(simulator, window: float) -> float:
    """Advances `simulator` by `window` s; CPU µs per 1 ms step it took."""
    t = simulator.get_context().get_time()
    t0 = time.process_time()
    simulator.AdvanceTo(t + window)
    return (time.process_time() - t0) / (window / 1e-3) * 1e6


def plant_alone(config, sim: AfpSimulation, t_mid: float) -> Simulator:
    """The press demo (C++ systems only) holding the roller where the run is at `t_mid`."""
    seg = sim.handles.trajectory.reference.segment_at(t_mid)
    R = seg.pose(t_mid).rotation().matrix()
    demo = build_press_demo(
        config.cell.part,
        seg.contact_point(t_mid),
        -R[:, 2],
        R[:, 0],
        config.controller.f_d,
        cell_config=config.cell,
        with_sensor=False,
    )
    simulator = Simulator(demo.diagram)
    pc = demo.cell.plant.GetMyContextFromRoot(simulator.get_mutable_context())
    demo.cell.plant.SetPositions(pc, demo.q_star)
    simulator.Initialize()
    simulator.AdvanceTo(0.5)  # settled on the surface
    return simulator


def contact_faces(sim: AfpSimulation) -> int:
    plant = sim.handles.cell.plant
    results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(sim.context))
    return sum(
        results.hydroelastic_contact_info(i).contact_surface().num_faces()
        for i in range(results.num_hydroelastic_contacts())
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--window", type=float, default=0.5, help="simulated s per window")
    parser.add_argument("--repeats", type=int, default=7, help="windows per variant")
    parser.add_argument("--start", type=float, default=8.0, help="s into the run")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="a variant's config"
    )
    args = parser.parse_args()

    config = preset("II", 3, "pid-nn")
    full = AfpSimulation(config)
    unlogged = AfpSimulation(dataclasses.replace(config, log_period=1.0))
    others = [full, unlogged]
    if args.set:
        variant = AfpSimulation(with_values(config, dict(map(parse_set, args.set))))
        others.append(variant)
    for sim in others:
        sim.simulator.AdvanceTo(args.start)
    t_mid = args.start + args.window * args.repeats / 2
    variants = {
        "full diagram": full.simulator,
        "plant alone": plant_alone(config, full, t_mid),
        "logging at 1 s": unlogged.simulator,
    }
    if args.set:
        variants["with --set"] = variant.simulator
    samples = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, simulator in variants.items():
            samples[name].append(cpu_us_per_step(simulator, args.window))

    print("Scenario II Test 3 PID+NN, 1 ms steps, in contact on the blade (CPU time)")
    print(
        f"  contact surface: {contact_faces(full)} faces, blade collision mesh "
        f"{config.cell.part.collision_faces} triangles, roller hint "
        f"{config.cell.roller.resolution_hint * 1e3:.0f} mm; {args.repeats} interleaved "
        f"windows of {args.window:g} s from t = {args.start:g} s"
    )
    stats = {k: (min(v), statistics.median(v)) for k, v in samples.items()}
    for name, (lo, med) in stats.items():
        print(f"  {name:15s} min {lo:7.0f}  median {med:7.0f} µs/step")
    (full_min, full_med), (plant_min, plant_med) = stats["full diagram"], stats["plant alone"]
    print(
        f"  ratio full / plant: {full_med / plant_med:.2f} (medians), "
        f"{full_min / plant_min:.2f} (minima)"
    )
    print(
        f"  logging at 1 ms and the outputs only loggers read: "
        f"{full_med - stats['logging at 1 s'][1]:.0f} µs/step (medians)"
    )
    if args.set:
        var_min, var_med = stats["with --set"]
        print(
            f"  with --set {' '.join(args.set)}: {var_med / full_med:.3f} of the full diagram "
            f"(medians), {var_min / full_min:.3f} (minima)"
        )


if __name__ == "__main__":
    main()
