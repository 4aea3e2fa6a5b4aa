"""A 1-DoF test bench: a unit mass on a prismatic joint, simulated by a discrete
MultibodyPlant (time step 1 ms, sampled output ports, as the project's cell), with an
optional unknown constant disturbance force on the joint.

Under these settings and without contact, the plant's step is exactly semi-implicit Euler
v ← v + t_s (τ + d)/m, q ← q + t_s v (checked in test_joint_pid.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, VectorLogSink

TIME_STEP = 1e-3
MASS = 1.0  # kg

SLIDER_URDF = f"""<?xml version="1.0"?>
<robot name="slider">
  <link name="slider">
    <inertial>
      <mass value="{MASS}"/>
      <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/><child link="slider"/><axis xyz="1 0 0"/>
  </joint>
  <transmission type="SimpleTransmission">
    <joint name="x"/><actuator name="x_motor"/>
  </transmission>
</robot>
"""


def add_slider(builder: DiagramBuilder, disturbance: float = 0.0):
    """Adds the 1-DoF plant; returns (plant, q port, v port)."""
    plant = builder.AddSystem(MultibodyPlant(TIME_STEP))
    Parser(plant).AddModelsFromString(SLIDER_URDF, "urdf")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    demux = builder.AddSystem(Demultiplexer([1, 1]))
    builder.Connect(plant.get_state_output_port(), demux.get_input_port())
    force = builder.AddSystem(ConstantVectorSource([disturbance]))
    builder.Connect(force.get_output_port(), plant.get_applied_generalized_force_input_port())
    return plant, demux.get_output_port(0), demux.get_output_port(1)


@dataclass
class Bench:
    diagram: Diagram
    plant: MultibodyPlant
    state_log: VectorLogSink
    pid: object
    nn: object | None


def build_pid_bench(
    pid, q_d, v_d, nn=None, disturbance: float = 0.0, builder: DiagramBuilder | None = None
) -> Bench:
    """PID (+ optional NN) around the slider. q_d, v_d: output ports (of systems already in
    `builder`) or constant floats."""
    builder = builder or DiagramBuilder()
    plant, q, v = add_slider(builder, disturbance)
    builder.AddSystem(pid)
    builder.Connect(q, pid.GetInputPort("q"))
    builder.Connect(v, pid.GetInputPort("v"))
    for name, source in (("q_d", q_d), ("v_d", v_d)):
        if not hasattr(source, "get_data_type"):
            source = builder.AddSystem(ConstantVectorSource([float(source)])).get_output_port()
        builder.Connect(source, pid.GetInputPort(name))
        if nn is not None and name == "q_d":
            builder.AddSystem(nn)
            builder.Connect(source, nn.GetInputPort("x_d"))
    if nn is None:
        builder.Connect(pid.GetOutputPort("tau_pid"), plant.get_actuation_input_port())
    else:
        builder.Connect(q, nn.GetInputPort("x"))
        builder.Connect(pid.GetOutputPort("tau_pid"), nn.GetInputPort("u_c"))
        builder.Connect(nn.GetOutputPort("u"), plant.get_actuation_input_port())
    log = builder.AddSystem(VectorLogSink(2, TIME_STEP))
    builder.Connect(plant.get_state_output_port(), log.get_input_port())
    return Bench(builder.Build(), plant, log, pid, nn)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))
