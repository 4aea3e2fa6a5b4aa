"""Cost of one 1 ms plant step: the arm alone, and the roller in steady contact.

    .venv/bin/python benchmarks/contact_step.py [--quick]

The arm holds a pose with C++ systems only (gravity compensation + press force + soft PD,
see afp_drake/sim/press.py), so the figures are the plant's own cost (MultibodyPlant +
SceneGraph hydroelastic contact + the discrete solver). Each figure is the median of
three runs after a 0.5 s settle. The contact force is compared with a fine-resolution
reference (roller resolution hint 2 mm) to choose a resolution that is both fast and
accurate (issue bar: ≤ 400 µs in contact, force within 1 % of the reference).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from afp_drake.cell.config import CellConfig, PartConfig, RollerConfig, part_stl_path
from afp_drake.cell.press_rig import make_plate  # noqa: E402
from afp_drake.cell.workpiece import (
    PartPlacement,  # noqa: E402
    scenario_courses,  # noqa: E402
)
from afp_drake.sim.presets import preset
from afp_drake.sim.press import build_press_demo, contact_force_W  # noqa: E402


def time_steps(demo, settle=0.5, window=1.0, repeats=3):
    costs, forces, faces = [], [], []
    for _ in range(repeats):
        simulator = Simulator(demo.diagram)
        root = simulator.get_mutable_context()
        pc = demo.cell.plant.GetMyContextFromRoot(root)
        demo.cell.plant.SetPositions(pc, demo.q_star)
        simulator.Initialize()
        simulator.AdvanceTo(settle)
        t0 = time.perf_counter()
        simulator.AdvanceTo(settle + window)
        wall = time.perf_counter() - t0
        costs.append(wall / (window / 1e-3) * 1e6)
        forces.append(float(np.linalg.norm(contact_force_W(demo.cell, pc))))
        results = demo.cell.plant.get_contact_results_output_port().Eval(pc)
        faces.append(
            sum(
                results.hydroelastic_contact_info(i).contact_surface().num_faces()
                for i in range(results.num_hydroelastic_contacts())
            )
        )
    return statistics.median(costs), statistics.median(forces), int(statistics.median(faces))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer resolutions")
    args = parser.parse_args()

    tmp = Path(tempfile.mkdtemp())
    plate = str(make_plate(tmp / "plate.stl"))
    plate_part = PartConfig(stl=plate, placement=PartPlacement(p_WP=[0.45, 0, 0.2]))
    cases = [("plate", plate_part, [0.45, 0, 0.2], [0, 0, 1], [-1, 0, 0])]
    # The bundled blade at the scenarios' placement, pressed at the middle of T1, with the
    # contact mesh the simulations use (decimated) and, for comparison, the full mesh.
    sim_part = preset("II", 1, "pid-nn").cell.part
    course = scenario_courses(sim_part.placement, stl=part_stl_path(sim_part))["T1"]
    k = len(course.positions) // 2
    p_mid, n_mid, t_mid = course.positions[k], course.normals[k], course.tangents[k]
    cases.append((f"blade {sim_part.collision_faces // 1000}k", sim_part, p_mid, n_mid, t_mid))
    full = copy.deepcopy(sim_part)
    full.collision_faces = 0
    cases.append(("blade 65k", full, p_mid, n_mid, t_mid))

    print("plant step cost, 1 ms discrete step, median of 3 (µs/step, realtime factor)")
    alone = build_press_demo(
        PartConfig(), [0.45, 0, 0.2], [0, 0, 1], [-1, 0, 0], 0.0, with_sensor=False
    )
    us, _, _ = time_steps(alone)
    print(f"  arm + head, no part (free air):          {us:7.1f} µs  RTF {1e3 / us:5.2f}")
    hints = [0.010, 0.008, 0.006] if args.quick else [0.015, 0.012, 0.010, 0.008, 0.006, 0.004]
    approximations = ["lagged"] if args.quick else ["lagged", "sap", "similar"]
    for name, part, p, n, t_feed in cases:
        ref = build_press_demo(
            part,
            p,
            n,
            t_feed,
            10.0,
            cell_config=CellConfig(roller=RollerConfig(resolution_hint=0.002)),
            with_sensor=False,
        )
        _, f_ref, faces_ref = time_steps(ref, repeats=1)
        print(f"  {name}: reference force (hint 2 mm, {faces_ref} faces) {f_ref:.4f} N")
        for approx in approximations:
            for hint in hints:
                demo = build_press_demo(
                    part,
                    p,
                    n,
                    t_feed,
                    10.0,
                    cell_config=CellConfig(
                        roller=RollerConfig(resolution_hint=hint),
                        discrete_contact_approximation=approx,
                    ),
                    with_sensor=False,
                )
                us, f, faces = time_steps(demo)
                is_default = (hint, approx) == (
                    RollerConfig().resolution_hint,
                    CellConfig().discrete_contact_approximation,
                )
                default = " (default)" if is_default else ""
                print(
                    f"  {name:5s} {approx:7s} hint {hint * 1e3:4.1f} mm: {us:7.1f} µs  "
                    f"RTF {1e3 / us:5.2f}  faces {faces:4d}  force {f:7.4f} N "
                    f"({100 * (f - f_ref) / f_ref:+.2f} % vs reference){default}"
                )


if __name__ == "__main__":
    main()
