"""The hybrid controller's part of the diagram (paper Figure 4): the position branch
(JointPid behind the hybrid reference, NN_q), the force branch (f_d, ForcePi, NN_f) and the
selection mixer, each a LeafSystem of `afp_drake.controllers` wired by named ports.

    systems = add_controller(builder, cell, refs, sensing, config.controller, config)
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import (
    Adder,
    AffineSystem,
    MatrixGain,
    TrajectorySource,
)

from afp_drake.cell.plant import FT_WELD_JOINT, CellHandles, nominal_model_plant
from afp_drake.controllers import (
    BackpropCompensator,
    ForcePi,
    HybridPositionReference,
    JointPid,
    SelectionMixer,
)
from afp_drake.controllers._common import joint_damping
from afp_drake.controllers.config import ControllerConfig, NnConfig, uses_nn
from afp_drake.controllers.disturbance_observer import DisturbanceObserver
from afp_drake.controllers.dynamics_feedforward import dynamics_feedforward_source
from afp_drake.controllers.friction_feedforward import from_identified
from afp_drake.controllers.selection_mixer import LWA4P_EFFORT_LIMITS
from afp_drake.errors import AfpInputError
from afp_drake.sim.config import SimulationConfig


@dataclass
class References:
    """The reference and plant-state ports the controller reads."""

    q_d_source: TrajectorySource  # [q_d; v_d]
    frame_source: object  # the packed desired task frame (TASK_FRAME_SLICES)
    q_d: OutputPort
    v_d: OutputPort
    frame: dict[str, OutputPort]  # desired task frame, by TASK_FRAME_SLICES name
    q: OutputPort
    v: OutputPort
    q_d_trajectory: object  # the PiecewisePolynomial q_d(t) behind q_d_source


def add_controller(
    builder: DiagramBuilder,
    cell: CellHandles,
    refs: References,
    sensing: dict,
    c: ControllerConfig,
    config: SimulationConfig,
) -> dict:
    """Position branch (PID, NN_q), force branch (PI, NN_f) and the selection mixer."""
    ts = config.cell.time_step
    in_contact = sensing["contact_state"].GetOutputPort("in_contact")
    f_port = sensing["ft_sensor"].GetOutputPort("normal_force")
    J_C = sensing["contact_kinematics"].GetOutputPort("J_C")
    systems, (q_d, v_d) = _add_joint_pid(builder, refs, J_C, in_contact, c, ts)
    # f_d, ramping down to unload_force in the unload at each course's end.
    f_d = builder.AddNamedSystem(
        "f_d", AffineSystem(D=[[c.unload_force - c.f_d]], y0=[c.f_d], time_period=0.0)
    )
    builder.Connect(refs.frame["unload"], f_d.get_input_port())
    pi = builder.AddNamedSystem(
        "force_pi",
        ForcePi(
            c.force_pi.kp, c.force_pi.ki, time_step=ts, integral_limit=c.force_pi.integral_limit
        ),
    )
    builder.Connect(f_d.get_output_port(), pi.GetInputPort("f_d"))
    builder.Connect(f_port, pi.GetInputPort("f"))
    builder.Connect(in_contact, pi.GetInputPort("in_contact"))
    systems |= {"force_pi": pi, "f_d": f_d}
    tau_q = systems["joint_pid"].GetOutputPort("tau_pid")
    u_f = pi.GetOutputPort("u_f")
    if uses_nn(c.type):
        n = cell.plant.num_positions()
        start = load_initial_weights(c.initial_weights)
        nn_q = builder.AddNamedSystem(
            "nn_position", _compensator(c.nn_position, n, ts, start.get("nn_position"))
        )
        builder.Connect(q_d, nn_q.GetInputPort("x_d"))
        builder.Connect(refs.q, nn_q.GetInputPort("x"))
        builder.Connect(tau_q, nn_q.GetInputPort("u_c"))
        n_force = 1 if c.selection_mode == "task" else n
        nn_f = builder.AddNamedSystem(
            "nn_force", _compensator(c.nn_force, n_force, ts, start.get("nn_force"))
        )
        builder.Connect(
            _fan_out(builder, "f_d", f_d.get_output_port(), n_force), nn_f.GetInputPort("x_d")
        )
        builder.Connect(_fan_out(builder, "f", f_port, n_force), nn_f.GetInputPort("x"))
        builder.Connect(u_f, nn_f.GetInputPort("u_c"))
        builder.Connect(in_contact, nn_f.GetInputPort("learning_enabled"))
        tau_q, u_f = nn_q.GetOutputPort("u"), nn_f.GetOutputPort("u")
        systems.update(nn_position=nn_q, nn_force=nn_f)
    if c.force_feedforward:  # u_f + f_d: the PI and NN_f work on the error only
        total = builder.AddNamedSystem("u_f_feedforward", Adder(2, 1))
        builder.Connect(u_f, total.get_input_port(0))
        builder.Connect(f_d.get_output_port(), total.get_input_port(1))
        u_f = total.get_output_port()
    observer = None
    model = _controller_model(cell) if c.disturbance_observer or c.dynamics_feedforward else None
    if c.disturbance_observer:
        observer = _add_observer(builder, model, refs, sensing["ft_sensor"], c, ts)
        systems["disturbance_observer"] = observer
    systems |= _add_mixer(builder, cell, tau_q, u_f, J_C, in_contact, c, ts, refs, observer, model)
    return systems


def _controller_model(cell: CellHandles):
    """The controller's model of arm + head: the nominal one (the URDF's damping, not the
    plant's), with the tool load commissioning identified."""
    return cell.model_plant if cell.model_plant is not None else nominal_model_plant(cell.config)


def _add_observer(builder, model, refs: References, ft_sensor, c, ts):
    """The disturbance observer on the controller's model (`_controller_model`)."""
    observer = builder.AddNamedSystem(
        "disturbance_observer",
        DisturbanceObserver(
            model,
            model.GetJointByName(FT_WELD_JOINT).frame_on_child(),
            bandwidth=c.observer_bandwidth,
            time_step=ts,
            gain=c.observer_gain,
        ),
    )
    builder.Connect(refs.q, observer.GetInputPort("q"))
    builder.Connect(refs.v, observer.GetInputPort("v"))
    builder.Connect(ft_sensor.GetOutputPort("wrench_W"), observer.GetInputPort("wrench_W"))
    return observer


def _add_joint_pid(builder, refs: References, J_C, in_contact, c: ControllerConfig, ts: float):
    """JointPid, behind the hybrid reference in task mode. Returns (systems, (q_d, v_d))
    with the reference ports the position branch follows."""
    pid = builder.AddNamedSystem(
        "joint_pid",
        JointPid(
            c.pid.kp,
            c.pid.ki,
            c.pid.kd,
            time_step=ts,
            anti_windup=c.pid.anti_windup,
            tau_limit=max(LWA4P_EFFORT_LIMITS),
        ),
    )
    systems = {"joint_pid": pid}
    q_d, v_d = refs.q_d, refs.v_d
    if c.selection_mode == "task" and c.select_position_error:
        n = refs.q_d_source.get_output_port().size() // 2
        hybrid = builder.AddNamedSystem(
            "hybrid_reference", HybridPositionReference(n, damping=c.mixer_damping)
        )
        for name, port in (("q_d", q_d), ("v_d", v_d), ("q", refs.q), ("v", refs.v)):
            builder.Connect(port, hybrid.GetInputPort(name))
        builder.Connect(J_C, hybrid.GetInputPort("J_C"))
        builder.Connect(in_contact, hybrid.GetInputPort("selection_enabled"))
        q_d, v_d = hybrid.GetOutputPort("q_d_hybrid"), hybrid.GetOutputPort("v_d_hybrid")
    for name, port in (("q", refs.q), ("v", refs.v), ("q_d", q_d), ("v_d", v_d)):
        builder.Connect(port, pid.GetInputPort(name))
    return systems, (q_d, v_d)


def _fan_out(builder: DiagramBuilder, name: str, port: OutputPort, n: int) -> OutputPort:
    """Joint mode: every force channel sees the same scalar force (C++ broadcast)."""
    if n == 1:
        return port
    fan = builder.AddNamedSystem(f"{name}_fan_out", MatrixGain(np.ones((n, 1))))
    builder.Connect(port, fan.get_input_port())
    return fan.get_output_port()


def _add_mixer(
    builder,
    cell: CellHandles,
    tau_q,
    u_f,
    J_C,
    in_contact,
    c: ControllerConfig,
    ts,
    refs: References,
    observer=None,
    model=None,
):
    """τ = (I − S)τ_q + S τ_f (+ g(q), + the friction feed-forward on v_d, + the
    reference's dynamics, + the observer's cancellation), saturated, to the plant's
    actuation."""
    plant = cell.plant
    task_mode = c.selection_mode == "task"
    mixer = builder.AddNamedSystem(
        "selection_mixer",
        SelectionMixer(
            c.selection_mode,
            joint_selection=None if task_mode else c.joint_selection,
            damping=c.mixer_damping,
            handover_time=c.handover_time,
            time_step=ts,
        ),
    )
    builder.Connect(tau_q, mixer.GetInputPort("tau_q"))
    builder.Connect(u_f, mixer.GetInputPort("u_f"))
    if task_mode:
        builder.Connect(J_C, mixer.GetInputPort("J_C"))
    builder.Connect(in_contact, mixer.GetInputPort("selection_enabled"))
    systems = {}
    feedforward = []
    if c.friction_feedforward:
        ff = builder.AddNamedSystem(
            "friction_feedforward",
            from_identified(
                cell.config.identified,
                c.friction_smoothing_velocity,
                cell.arm_joints,
                # the dynamics feed-forward already supplies the model's D q̇_d
                joint_damping(model) if c.dynamics_feedforward else None,
            ),
        )
        measured = c.friction_velocity == "measured"
        builder.Connect(refs.v if measured else refs.v_d, ff.GetInputPort("v"))
        feedforward.append(ff.GetOutputPort("tau_ff"))
        if observer is not None:  # the observer corrects what the friction model misses
            builder.Connect(ff.GetOutputPort("tau_ff"), observer.GetInputPort("tau_model"))
        systems["friction_feedforward"] = ff
    if c.dynamics_feedforward:
        source = builder.AddNamedSystem(
            "dynamics_feedforward",
            dynamics_feedforward_source(model, refs.q_d_trajectory),
        )
        feedforward.append(source.get_output_port())
        systems["dynamics_feedforward"] = source
    if observer is not None:
        feedforward.append(observer.GetOutputPort("tau_comp"))
    if c.gravity_compensation:
        # The controller's model of arm + head: the plant itself, unless the plant carries
        # a payload the model does not know (cell.payload).
        gravity_model = cell.model_plant if cell.model_plant is not None else plant
        gravity = builder.AddNamedSystem(
            "gravity_compensation",
            InverseDynamics(
                gravity_model, InverseDynamics.InverseDynamicsMode.kGravityCompensation
            ),
        )
        builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
        feedforward.append(gravity.get_output_port_generalized_force())
        systems["gravity_compensation"] = gravity
    if len(feedforward) == 1:
        builder.Connect(feedforward[0], mixer.GetInputPort("tau_feedforward"))
    elif feedforward:
        total = builder.AddNamedSystem(
            "tau_feedforward", Adder(len(feedforward), plant.num_velocities())
        )
        for k, port in enumerate(feedforward):
            builder.Connect(port, total.get_input_port(k))
        builder.Connect(total.get_output_port(), mixer.GetInputPort("tau_feedforward"))
    builder.Connect(mixer.GetOutputPort("tau"), plant.get_actuation_input_port())
    if observer is not None:
        builder.Connect(mixer.GetOutputPort("tau"), observer.GetInputPort("tau"))
    systems["selection_mixer"] = mixer
    return systems


#: The nets whose weights a run saves (`weights.npz`) and a later one can start from.
NET_NAMES = ("nn_position", "nn_force")


def load_initial_weights(path: str) -> dict:
    """The nets' weights in `path` (`controller.initial_weights`: a run's weights.npz),
    by net name; {} for no file (the seeded pattern)."""
    if not path:
        return {}
    try:
        with np.load(path) as data:
            found = {name: np.array(data[name]) for name in NET_NAMES if name in data}
    except (OSError, ValueError) as e:
        raise AfpInputError(
            f"controller.initial_weights = {path!r}: cannot read it as a run's weights.npz ({e})"
        ) from None
    if len(found) != len(NET_NAMES):
        raise AfpInputError(
            f"controller.initial_weights = {path!r}: needs the arrays {', '.join(NET_NAMES)} "
            "(a run's weights.npz)"
        )
    return found


def _compensator(
    nn: NnConfig, n_channels: int, time_step: float, initial_weights=None
) -> BackpropCompensator:
    return BackpropCompensator(
        n_channels,
        time_step=time_step,
        output_gain=nn.output_gain,
        learning_rate=nn.learning_rate,
        input_scale=nn.input_scale,
        activation=nn.activation,
        update_rule=nn.update_rule,
        estimate_plant_sign=nn.estimate_plant_sign,
        weight_bound=nn.weight_bound,
        seed=nn.seed,
        error_clip=nn.error_clip if nn.error_clip else np.inf,
        initial_weights=initial_weights,
        **{
            name: getattr(nn, name)
            for name in ("sliding_gain", "gain_output", "gain_hidden", "leakage")
            if getattr(nn, name)
        },
    )
