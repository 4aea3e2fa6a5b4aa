"""Time to build the desired joint trajectory q_d(t) for T1 and for T1-T6.

    .venv/bin/python benchmarks/trajectories.py

Courses are the scenarios' (bundled blade, default placement, 10 mm trimmed at the ends);
planning is Drake InverseKinematics at knots plus refinement until forward kinematics of
q_d follows the reference within 10 µm (afp_drake/planning/trajectory.py). Target:
≤ 10 s for all six. The figure is the median of three builds.
"""

import statistics
import sys
import time
from pathlib import Path

from pydrake.systems.framework import DiagramBuilder

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from afp_drake.cell.plant import add_afp_cell  # noqa: E402
from afp_drake.planning.trajectory import plan_afp_trajectory  # noqa: E402
from afp_drake.sim.presets import preset
from afp_drake.sim.scenario import scenario_paths  # noqa: E402


def main() -> None:
    config = preset("I", 1, "pid-nn")
    cell = add_afp_cell(DiagramBuilder(), config.cell)
    paths = scenario_paths(config)  # T1…T6 in world
    print("q_d(t) from courses (IK at knots + refinement), median of 3")
    for label, chosen in (("T1", paths[:1]), ("T1-T6", paths)):
        times, stats = [], None
        for _ in range(3):
            t0 = time.perf_counter()
            traj = plan_afp_trajectory(cell, chosen, None, config.trajectory)
            times.append(time.perf_counter() - t0)
            stats = traj.stats
        print(
            f"  {label:6s} {statistics.median(times):6.2f} s   "
            f"({stats['knots']} knots, {stats['ik_solves']} IK solves, "
            f"{traj.end_time:.0f} s of motion)"
        )
    print("  target: ≤ 10 s for T1-T6")


if __name__ == "__main__":
    main()
