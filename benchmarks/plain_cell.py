"""The full diagram's step against a plain Drake hydroelastic cell, same process.

    .venv/bin/python benchmarks/plain_cell.py [--runs 3]

The plain cell: a compliant hydroelastic cylinder (the roller: 30 mm radius, 30 mm long,
E = 2 MPa, hint 10 mm) on a 1 DoF slider, pressed by gravity and a constant force onto a
rigid box, the discrete plant at 1 ms (`lagged`), C++ systems only: what one contact
step costs Drake without anything around it. The full diagram: Scenario II Test 3
PID+NN, 3 s in contact after its first 3 s. Each run measures both (CPU time); printed:
each run's ratio and the median of the runs (the speed issue's bar: ≤ 3.5).
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    Cylinder,
    ProximityProperties,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from afp_drake.sim.presets import preset  # noqa: E402
from afp_drake.sim.simulation import AfpSimulation  # noqa: E402


def plain_cell_us(steps: int = 4000) -> float:
    """CPU µs per 1 ms step of the plain cell in steady contact."""
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=1e-3, contact_model="hydroelastic", discrete_contact_approximation="lagged"
    )
    plant, _ = AddMultibodyPlant(config, builder)
    rigid = ProximityProperties()
    AddRigidHydroelasticProperties(0.01, rigid)
    AddContactMaterial(friction=CoulombFriction(0.3, 0.3), properties=rigid)
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform([0, 0, -0.05]), Box(1, 1, 0.1), "box", rigid
    )
    roller = plant.AddRigidBody(
        "roller", SpatialInertia.SolidCylinderWithMass(0.5, 0.03, 0.03, [0, 1, 0])
    )
    plant.AddJoint(PrismaticJoint("z", plant.world_frame(), roller.body_frame(), [0, 0, 1]))
    soft = ProximityProperties()
    AddCompliantHydroelasticProperties(0.01, 2e6, soft)
    AddContactMaterial(dissipation=5.0, friction=CoulombFriction(0.3, 0.3), properties=soft)
    plant.RegisterCollisionGeometry(
        roller,
        RigidTransform(RollPitchYaw(np.pi / 2, 0, 0), [0, 0, 0]),
        Cylinder(0.03, 0.03),
        "roller",
        soft,
    )
    plant.Finalize()
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), [0.0295])
    simulator.AdvanceTo(0.5)  # settled on the box
    c0 = time.process_time()
    simulator.AdvanceTo(0.5 + steps * 1e-3)
    return (time.process_time() - c0) / steps * 1e6


def full_diagram_us(seconds: float = 3.0) -> float:
    """CPU µs per 1 ms step of Scenario II Test 3 PID+NN, in contact."""
    sim = AfpSimulation(preset("II", 3, "pid-nn"))
    sim.simulator.AdvanceTo(3.0)  # the approach; first contact at about 1.8 s
    c0 = time.process_time()
    sim.simulator.AdvanceTo(3.0 + seconds)  # the steps only (no log collection, no summary)
    return (time.process_time() - c0) / (seconds / 1e-3) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    ratios = []
    for k in range(args.runs):
        plain, full = plain_cell_us(), full_diagram_us()
        ratios.append(full / plain)
        print(f"  run {k + 1}: full {full:.0f} µs, plain cell {plain:.0f} µs: {ratios[-1]:.2f}")
    print(f"full diagram / plain hydroelastic cell: median {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
