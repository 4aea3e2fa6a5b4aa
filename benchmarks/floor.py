"""The floor of the full diagram's Python systems: the same diagram with each of them
hollow, against the real one and the plant alone, interleaved in one process (CPU time).

    .venv/bin/python benchmarks/floor.py [--start 8] [--window 0.5] [--repeats 5]

1. full: Scenario II Test 3 PID+NN as `afp-drake simulate` builds it, in contact.
2. hollow: the same diagram, built by the same code, with every LeafSystem of this
   package (controller blocks, F/T sensor, contact kinematics, contact patch, contact
   state, perturbation, task-frame source, observer) replaced by a hollow one: the same
   input and output ports and periodic events, every connected input read once a sample
   (one cache entry), each output copying the value the real system's port held at
   `--start`, the update writing its state back; no arithmetic. The plant and every C++
   system (sources, demultiplexers, gravity compensation, loggers) are as in 1. It starts
   from the state of 1 at `--start`, and each of its windows from 1's state at that time
   (its τ is constant, so it drifts: within a window the roller stays on the part; the
   contact surface's faces and the force at the end are printed beside 1's).
3. plant alone: the press demo of benchmarks/realtime.py (C++ systems only).

What 2 costs above 3 is what Drake's framework and the Python↔C++ crossings of this
wiring cost with no work in them: the least a diagram of these Python systems can cost.
"""

import argparse
import statistics
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem, PortDataType, ValueProducer

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from realtime import contact_faces, cpu_us_per_step, plant_alone  # noqa: E402

from afp_drake.sim.diagram import build_afp_diagram  # noqa: E402
from afp_drake.sim.presets import preset  # noqa: E402
from afp_drake.sim.simulation import AfpSimulation  # noqa: E402


class Hollow(LeafSystem):
    """`system`'s ports and events, its outputs held at `outputs` (port name → value)."""

    def __init__(self, system, outputs: dict, period: float | None):
        super().__init__()
        self._original = system  # what the wiring code asks of it (e.g. its options)
        self._inputs = []
        for i in range(system.num_input_ports()):
            port = system.get_input_port(i)
            if port.get_data_type() == PortDataType.kVectorValued:
                self._inputs.append(self.DeclareVectorInputPort(port.get_name(), port.size()))
            else:
                self._inputs.append(self.DeclareAbstractInputPort(port.get_name(), port.Allocate()))
        # The inputs some output depends on (the real system's direct feedthrough), read
        # once a sample into one cache entry; the update reads every input.
        n_in, n_out = system.num_input_ports(), system.num_output_ports()
        feed = {
            j: [i for i in range(n_in) if system.HasDirectFeedthrough(i, j)] for j in range(n_out)
        }
        self._feed_inputs = sorted({i for inputs in feed.values() for i in inputs})
        self._cache = self.DeclareCacheEntry(
            description="inputs read",
            value_producer=ValueProducer(allocate=lambda: Value[object](None), calc=self._read),
            prerequisites_of_calc={self._inputs[i].ticket() for i in self._feed_inputs}
            or {self.nothing_ticket()},
        )
        for j in range(n_out):
            port = system.get_output_port(j)
            value = outputs[port.get_name()]
            read = self._cache.Eval if feed[j] else (lambda context: None)
            ticket = {self._cache.ticket()} if feed[j] else {self.nothing_ticket()}
            if port.get_data_type() == PortDataType.kVectorValued:

                def calc(context, output, value=value, read=read):
                    read(context)
                    output.SetFromVector(value)

                self.DeclareVectorOutputPort(
                    port.get_name(), port.size(), calc, prerequisites_of_calc=ticket
                )
            else:

                def calc_abstract(context, output, value=value, read=read):
                    read(context)
                    output.SetFrom(value)

                self.DeclareAbstractOutputPort(
                    port.get_name(),
                    alloc=lambda value=value: value.Clone(),
                    calc=calc_abstract,
                    prerequisites_of_calc=ticket,
                )
        if period is not None:
            self._state = self.DeclareDiscreteState(1)
            self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def __getattr__(self, name):
        return getattr(self.__dict__["_original"], name)

    def _read(self, context, value) -> None:
        ports = [self._inputs[i] for i in self._feed_inputs]
        value.set_value([port.Eval(context) for port in ports if port.HasValue(context)])

    def _update(self, context, state) -> None:
        self._cache.Eval(context)
        for port in self._inputs:
            if port.HasValue(context):
                port.Eval(context)
        x = context.get_discrete_state(self._state).get_value()
        state.get_mutable_discrete_state(self._state).set_value(x)


def ours(system) -> bool:
    return isinstance(system, LeafSystem) and type(system).__module__.startswith("afp_drake")


def snapshot(sim: AfpSimulation) -> dict:
    """name → {port name → value} of every output of this package's systems, now."""
    out = {}
    for system in sim.diagram.GetSystems():
        if not ours(system):
            continue
        context = system.GetMyContextFromRoot(sim.context)
        ports = {}
        for i in range(system.num_output_ports()):
            port = system.get_output_port(i)
            if port.get_data_type() == PortDataType.kVectorValued:
                ports[port.get_name()] = np.array(port.Eval(context))
            else:
                ports[port.get_name()] = port.EvalAbstract(context).Clone()
        out[system.get_name()] = ports
    return out


def hollow_simulator(config, real: AfpSimulation, t_start: float) -> tuple[Simulator, object]:
    """The diagram of `config` with this package's systems hollow, at `real`'s state."""
    values = snapshot(real)
    added = DiagramBuilder.AddNamedSystem

    def add_named(builder, name, system):
        if ours(system):
            period = real.config.cell.time_step
            has_events = system.num_discrete_state_groups() or system.num_abstract_states()
            system = Hollow(system, values[name], period if has_events else None)
        return added(builder, name, system)

    DiagramBuilder.AddNamedSystem = add_named
    try:
        diagram, handles = build_afp_diagram(config)
    finally:
        DiagramBuilder.AddNamedSystem = added
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    context.SetTime(t_start)
    plant = handles.cell.plant
    real_plant_context = plant_context_of(real)
    plant.SetPositionsAndVelocities(
        plant.GetMyMutableContextFromRoot(context),
        real.handles.cell.plant.GetPositionsAndVelocities(real_plant_context),
    )
    simulator.Initialize()
    return simulator, handles


def plant_context_of(sim: AfpSimulation):
    return sim.handles.cell.plant.GetMyContextFromRoot(sim.context)


def force(plant, context) -> float:
    results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(context))
    return sum(
        np.linalg.norm(results.hydroelastic_contact_info(i).F_Ac_W().translational())
        for i in range(results.num_hydroelastic_contacts())
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--start", type=float, default=8.0, help="s into the run")
    parser.add_argument("--window", type=float, default=0.5, help="simulated s per window")
    parser.add_argument("--repeats", type=int, default=5, help="windows per variant")
    args = parser.parse_args()

    config = preset("II", 3, "pid-nn")
    full = AfpSimulation(config)
    full.simulator.AdvanceTo(args.start)
    hollow, hollow_handles = hollow_simulator(config, full, args.start)
    t_mid = args.start + args.window * args.repeats / 2
    variants = {
        "full diagram": full.simulator,
        "hollow": hollow,
        "plant alone": plant_alone(config, full, t_mid),
    }
    samples = {name: [] for name in variants}
    plant, hollow_plant = full.handles.cell.plant, hollow_handles.cell.plant
    for _ in range(args.repeats):
        for name, simulator in variants.items():
            if name == "hollow":  # its τ is constant: start each window where 1 is
                hollow_plant.SetPositionsAndVelocities(
                    hollow_plant.GetMyMutableContextFromRoot(hollow.get_mutable_context()),
                    plant.GetPositionsAndVelocities(plant_context_of(full)),
                )
            samples[name].append(cpu_us_per_step(simulator, args.window))

    print("Scenario II Test 3 PID+NN, 1 ms steps, in contact on the blade (CPU time)")
    print(f"  {args.repeats} interleaved windows of {args.window:g} s from t = {args.start:g} s")
    stats = {k: (min(v), statistics.median(v)) for k, v in samples.items()}
    for name, (lo, med) in stats.items():
        print(f"  {name:13s} min {lo:7.0f}  median {med:7.0f} µs/step")
    plant_med = stats["plant alone"][1]
    for name in ("full diagram", "hollow"):
        print(f"  {name} / plant alone: {stats[name][1] / plant_med:.2f} (medians)")
    hollow_sim = SimpleNamespace(handles=hollow_handles, context=hollow.get_context())
    print(
        f"  at the end: full {contact_faces(full)} faces, {force(plant, full.context):.1f} N; "
        f"hollow {contact_faces(hollow_sim)} faces, "
        f"{force(hollow_plant, hollow.get_context()):.1f} N"
    )


if __name__ == "__main__":
    main()
