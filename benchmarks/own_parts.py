"""Benchmark: laying tow on parts the project has not seen, and the placement search.

1. `--placement auto` on the bundled blade's 41 courses: the search's CPU time (target
   ≤ 10 s), min and median of `--repeat` runs, each from the part's mesh and courses in
   memory (the courses are planned once, as `afp-drake paths` plans them).
2. PID+NN on two middle courses of each of three parts made here with shapes and sizes
   the tests do not use, each a full run (no shortened feed): a convex cylinder section in
   metres (R = 0.6 m, 0.25 × 0.22 m), a NACA 2412 wing section in millimetres (chord
   260 mm, span 220 mm) and a concave mould in millimetres (R = 0.6 m, 220 × 180 mm).
   Targets per course: path RMSE ≤ 0.5 mm, contact-force RMSE ≤ 5 % of
   f_d, no contact loss (from ContactResults, the force on the part).

    .venv/bin/python benchmarks/own_parts.py [--repeat 3] [--skip-runs]
"""

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.cell.workpiece import BLADE_STL
from afp_drake.paths import shapes
from afp_drake.paths.mesh_io import load_part_mesh
from afp_drake.paths.toolpaths import plan_courses
from afp_drake.planning.placement import choose_placement
from afp_drake.planning.reference import CoursePath
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values
from afp_drake.sim.simulation import run_simulation


def placement_time(repeat: int) -> None:
    part = load_part_mesh(BLADE_STL, facing=[0, 0, 1])
    courses = [
        CoursePath(c.positions, c.normals, c.name).trimmed(0.01) for c in plan_courses(part).courses
    ]
    cell = add_afp_cell(DiagramBuilder(), CellConfig())
    cpu = []
    for _ in range(repeat):
        t0 = time.process_time()
        choice = choose_placement(cell, part, courses)
        cpu.append(time.process_time() - t0)
    print(f"placement auto, bundled blade, {len(courses)} courses: {choice.describe()}")
    print(
        f"  CPU time min {min(cpu):.2f} s, median {statistics.median(cpu):.2f} s "
        f"over {repeat} (target ≤ 10 s)"
    )


def unseen_parts(out: Path) -> bool:
    parts = {
        "cylinder section, m": shapes.cylinder_section(
            out / "cylinder_r600.stl", radius=0.6, size=(0.25, 0.22)
        ),
        "NACA 2412 wing, mm": shapes.airfoil_section(
            out / "naca2412_mm.stl", naca="2412", chord=0.26, span=0.22, units="mm"
        ),
        # A concave mould (found by a review): the one of the three that misses a bar.
        "concave mould, mm": shapes.trough(
            out / "trough_r600_mm.stl", radius=0.6, size=(0.22, 0.18), units="mm"
        ),
    }
    ok = True
    print("\n| part | course | path RMSE (mm) | force RMSE (% f_d) | contact losses |")
    print("|---|---|---|---|---|")
    for name, stl in parts.items():
        config = with_values(preset("part", controller="pid-nn"), {"cell.part.stl": str(stl)})
        t0 = time.perf_counter()
        s = run_simulation(config, out / stl.stem, figures=False, progress=False).summary
        for row in s["per_course"]:
            good = (
                row["contact"]
                and row["rmse_xyz_m"] <= 0.5e-3
                and row["force_rmse_pct"] <= 5.0
                and row["contact_losses"] == 0
            )
            ok &= bool(good)
            print(
                f"| {name} | {row['course']} | {row['rmse_xyz_m'] * 1e3:.3f} | "
                f"{row['force_rmse_pct']:.2f} | {row['contact_losses']} |"
                + ("" if good else " **missed**")
            )
        print(
            f"|   ({name}: placement {s['part']['p_WP']}, yaw {s['part']['rpy_WP_deg'][2]:g}°, "
            f"{s['sim_time_s']:.0f} s simulated in {time.perf_counter() - t0:.0f} s) | | | | |"
        )
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-runs", action="store_true", help="only the placement timing")
    args = ap.parse_args()
    placement_time(args.repeat)
    if args.skip_runs:
        return 0
    with tempfile.TemporaryDirectory() as d:
        return 0 if unseen_parts(Path(d)) else 1


if __name__ == "__main__":
    sys.exit(main())
