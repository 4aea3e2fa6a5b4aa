"""The hybrid controller's wiring (sim/controller_wiring.py, paper Figure 4) in the built
diagram: which output feeds each controller block's input, for each controller and
selection mode; the gains each block holds are the configuration's; f_d's unload ramp;
the feed-forward sum; the nets' starting weights."""

import numpy as np
import pytest
from diagram_edges import edges
from diagram_edges import feeds as _feeds

from afp_drake.controllers._common import joint_damping
from afp_drake.controllers.selection_mixer import LWA4P_EFFORT_LIMITS
from afp_drake.errors import AfpInputError
from afp_drake.sim import controller_wiring as cw
from afp_drake.sim.diagram import build_afp_diagram
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values

#: The paper-literal joint-space selection: every force channel its own gains.
JOINT = {
    "controller.selection_mode": "joint",
    "controller.force_pi.kp": [4.0] * 6,
    "controller.force_pi.ki": [10.0] * 6,
    "controller.nn_force.output_gain": [10.0] * 6,
    "controller.nn_force.learning_rate": [0.005] * 6,
    "controller.nn_force.error_clip": [2.0] * 6,
}

IDENTIFIED = {
    "cell.identified.friction_coulomb": [7.1, 5.1, 6.8, 6.9, 2.1, 2.3],
    "cell.identified.friction_static": [8.5, 6.1, 8.2, 8.3, 2.5, 2.8],
    "cell.identified.friction_viscous": [0.5] * 6,
    "cell.identified.friction_stribeck_velocity": [0.05] * 6,
    "controller.friction_feedforward": True,
}


def _build(controller="pid-nn", values=None):
    config = preset("II", 3, controller)
    if values:
        config = with_values(config, values, "test")
    diagram, handles = build_afp_diagram(config)
    return diagram, handles, edges(diagram)


STATE = {"q": ("state_split", "y0"), "v": ("state_split", "y1")}
IN_CONTACT = ("contact_state", "in_contact")
F = ("ft_sensor", "normal_force")
J_C = ("contact_kinematics", "J_C")


def test_the_paper_controller_in_task_mode_with_its_feed_forwards():
    diagram, h, edges = _build()
    hybrid = ("hybrid_reference", "q_d_hybrid"), ("hybrid_reference", "v_d_hybrid")
    assert _feeds(edges, "hybrid_reference") == {
        "q_d": ("q_d_split", "y0"),
        "v_d": ("q_d_split", "y1"),
        **STATE,
        "J_C": J_C,
        "selection_enabled": IN_CONTACT,
    }
    assert _feeds(edges, "joint_pid") == {**STATE, "q_d": hybrid[0], "v_d": hybrid[1]}
    assert _feeds(edges, "f_d") == {"u0": ("task_frame_split", "y6")}  # the unload ramp
    assert _feeds(edges, "force_pi") == {"f_d": ("f_d", "y0"), "f": F, "in_contact": IN_CONTACT}
    assert _feeds(edges, "nn_position") == {
        "x_d": hybrid[0],
        "x": STATE["q"],
        "u_c": ("joint_pid", "tau_pid"),
    }
    assert _feeds(edges, "nn_force") == {
        "x_d": ("f_d", "y0"),
        "x": F,
        "u_c": ("force_pi", "u_f"),
        "learning_enabled": IN_CONTACT,
    }
    assert _feeds(edges, "disturbance_observer") == {
        **STATE,
        "wrench_W": ("ft_sensor", "wrench_W"),
        "tau": ("selection_mixer", "tau"),
    }
    assert _feeds(edges, "tau_feedforward") == {
        "u0": ("dynamics_feedforward", "y0"),
        "u1": ("disturbance_observer", "tau_comp"),
        "u2": ("gravity_compensation", "generalized_force"),
    }
    assert _feeds(edges, "gravity_compensation") == {"estimated_state": ("plant", "state")}
    assert _feeds(edges, "selection_mixer") == {
        "tau_q": ("nn_position", "u"),
        "u_f": ("nn_force", "u"),
        "J_C": J_C,
        "selection_enabled": IN_CONTACT,
        "tau_feedforward": ("tau_feedforward", "sum"),
    }
    assert edges[("plant", "actuation")] == ("selection_mixer", "tau")
    assert {"friction_feedforward", "u_f_feedforward", "f_d_fan_out"}.isdisjoint(h.systems)


def test_each_block_holds_the_configurations_gains():
    diagram, h, _ = _build()
    c = h.config.controller
    context = diagram.CreateDefaultContext()

    def param(name, key):
        system = diagram.GetSubsystemByName(name)
        return system.get_parameter(system.GetMyContextFromRoot(context), key)

    np.testing.assert_array_equal(param("joint_pid", "kp"), c.pid.kp)
    np.testing.assert_array_equal(param("joint_pid", "ki"), c.pid.ki)
    np.testing.assert_array_equal(param("joint_pid", "kd"), c.pid.kd)
    np.testing.assert_array_equal(param("joint_pid", "tau_limit"), [max(LWA4P_EFFORT_LIMITS)] * 6)
    assert h.systems["joint_pid"]._anti_windup == c.pid.anti_windup
    np.testing.assert_array_equal(param("force_pi", "kp"), c.force_pi.kp)
    np.testing.assert_array_equal(param("force_pi", "ki"), c.force_pi.ki)
    np.testing.assert_array_equal(param("force_pi", "integral_limit"), [c.force_pi.integral_limit])
    for net, nn in (("nn_position", c.nn_position), ("nn_force", c.nn_force)):
        n = 6 if net == "nn_position" else 1
        np.testing.assert_array_equal(param(net, "output_gain"), nn.output_gain[:n])
        np.testing.assert_array_equal(param(net, "learning_rate"), nn.learning_rate[:n])
        np.testing.assert_array_equal(param(net, "input_scale").ravel(), np.ravel(nn.input_scale))
        np.testing.assert_array_equal(param(net, "weight_bound"), [nn.weight_bound] * 1)
        np.testing.assert_array_equal(param(net, "error_clip"), nn.error_clip[:n])
        system = h.systems[net]
        assert system._activation == nn.activation and system._update_rule == nn.update_rule
        assert system._time_step == h.config.cell.time_step
    np.testing.assert_array_equal(param("selection_mixer", "damping"), [c.mixer_damping])
    np.testing.assert_array_equal(param("selection_mixer", "handover_time"), [c.handover_time])
    np.testing.assert_array_equal(param("hybrid_reference", "damping"), [c.mixer_damping])
    for name in ("joint_pid", "force_pi"):
        assert h.systems[name]._time_step == h.config.cell.time_step
    f_d = h.systems["f_d"]
    assert f_d.D()[0, 0] == c.unload_force - c.f_d and f_d.y0()[0] == c.f_d
    assert f_d.time_period() == 0.0


def test_the_paper_pid_without_nets():
    _, h, edges = _build("pid")
    assert {"nn_position", "nn_force"}.isdisjoint(h.systems)
    mixer = _feeds(edges, "selection_mixer")
    assert mixer["tau_q"] == ("joint_pid", "tau_pid") and mixer["u_f"] == ("force_pi", "u_f")


def test_joint_mode_fans_the_force_out_to_every_joint():
    diagram, h, edges = _build("pid-nn", JOINT)
    assert "hybrid_reference" not in {s.get_name() for s in diagram.GetSystems()}
    pid = _feeds(edges, "joint_pid")
    assert pid["q_d"] == ("q_d_split", "y0") and pid["v_d"] == ("q_d_split", "y1")
    assert _feeds(edges, "nn_force")["x_d"] == ("f_d_fan_out", "y0")
    assert _feeds(edges, "nn_force")["x"] == ("f_fan_out", "y0")
    assert _feeds(edges, "f_d_fan_out") == {"u0": ("f_d", "y0")}
    assert _feeds(edges, "f_fan_out") == {"u0": F}
    for fan in ("f_d_fan_out", "f_fan_out"):
        np.testing.assert_array_equal(diagram.GetSubsystemByName(fan).D(), np.ones((6, 1)))
    assert h.systems["nn_force"].get_output_port(0).size() == 6
    assert "J_C" not in _feeds(edges, "selection_mixer")
    assert _feeds(edges, "nn_position")["x_d"] == ("q_d_split", "y0")


def test_task_mode_without_the_position_selection_has_no_hybrid_reference():
    diagram, h, edges = _build("pid-nn", {"controller.select_position_error": False})
    assert "hybrid_reference" not in {s.get_name() for s in diagram.GetSystems()}
    assert _feeds(edges, "joint_pid")["q_d"] == ("q_d_split", "y0")


def test_the_force_feedforward_adds_f_d_to_the_force_command():
    _, h, edges = _build("pid-nn", {"controller.force_feedforward": True})
    assert _feeds(edges, "u_f_feedforward") == {"u0": ("nn_force", "u"), "u1": ("f_d", "y0")}
    assert _feeds(edges, "selection_mixer")["u_f"] == ("u_f_feedforward", "sum")


@pytest.mark.parametrize("velocity", ["desired", "measured"])
def test_the_friction_feedforward_and_the_observer_it_informs(velocity):
    _, h, edges = _build("pid", {**IDENTIFIED, "controller.friction_velocity": velocity})
    ff = _feeds(edges, "friction_feedforward")
    assert ff == {"v": STATE["v"] if velocity == "measured" else ("q_d_split", "y1")}
    assert edges[("disturbance_observer", "tau_model")] == ("friction_feedforward", "tau_ff")
    assert _feeds(edges, "tau_feedforward") == {
        "u0": ("friction_feedforward", "tau_ff"),
        "u1": ("dynamics_feedforward", "y0"),
        "u2": ("disturbance_observer", "tau_comp"),
        "u3": ("gravity_compensation", "generalized_force"),
    }
    # the dynamics feed-forward supplies the model's viscous D q̇_d: the friction model's
    # own viscous term is left out
    ffs = h.systems["friction_feedforward"]
    alone = _build(
        "pid",
        {
            **IDENTIFIED,
            "controller.dynamics_feedforward": False,
            "controller.disturbance_observer": False,
        },
    )[1].systems["friction_feedforward"]
    v = np.full(6, 2.0)
    damping = joint_damping(cw._controller_model(h.cell))
    assert np.all(damping > 0)
    np.testing.assert_allclose(alone.torque(v) - ffs.torque(v), damping * v, rtol=1e-9)


def test_one_feedforward_goes_straight_to_the_mixer_and_none_leaves_it_open():
    off = {"controller.dynamics_feedforward": False, "controller.disturbance_observer": False}
    _, h, edges = _build("pid", off)
    assert "tau_feedforward" not in h.systems
    assert _feeds(edges, "selection_mixer")["tau_feedforward"] == (
        "gravity_compensation",
        "generalized_force",
    )
    _, h, edges = _build("pid", {**off, "controller.gravity_compensation": False})
    assert "gravity_compensation" not in h.systems
    assert "tau_feedforward" not in _feeds(edges, "selection_mixer")


def test_with_an_unknown_payload_gravity_is_compensated_with_the_nominal_model():
    diagram, h, _ = _build("pid", {"cell.payload.mass": 1.0})
    assert h.cell.model_plant is not None
    context = diagram.CreateDefaultContext()
    gravity = h.systems["gravity_compensation"]
    q = np.array([0.3, 0.6, -1.1, 0.4, 0.9, -0.5])
    plant = h.cell.plant
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q)
    tau = gravity.get_output_port_generalized_force().Eval(gravity.GetMyContextFromRoot(context))
    model = h.cell.model_plant
    mc = model.CreateDefaultContext()
    model.SetPositions(mc, q)
    np.testing.assert_allclose(tau, -model.CalcGravityGeneralizedForces(mc), rtol=1e-9)
    pc = plant.GetMyContextFromRoot(context)
    assert not np.allclose(tau, -plant.CalcGravityGeneralizedForces(pc), rtol=1e-3)


def test_the_nets_start_from_a_runs_weights(tmp_path):
    _, h, _ = _build()
    context = h.systems["nn_position"].CreateDefaultContext()
    w_q = h.systems["nn_position"].get_weights(context) + 0.25
    w_f = h.systems["nn_force"].get_weights(h.systems["nn_force"].CreateDefaultContext()) - 0.5
    path = tmp_path / "weights.npz"
    np.savez(path, nn_position=w_q, nn_force=w_f)
    assert cw.load_initial_weights("") == {}
    loaded = cw.load_initial_weights(str(path))
    np.testing.assert_array_equal(loaded["nn_position"], w_q)
    np.testing.assert_array_equal(loaded["nn_force"], w_f)
    _, started, _ = _build("pid-nn", {"controller.initial_weights": str(path)})
    for net, w in (("nn_position", w_q), ("nn_force", w_f)):
        system = started.systems[net]
        np.testing.assert_array_equal(system.get_weights(system.CreateDefaultContext()), w)


def test_weights_that_are_not_a_runs_are_refused(tmp_path):
    one = tmp_path / "one.npz"
    np.savez(one, nn_position=np.zeros(3))
    with pytest.raises(AfpInputError) as e:
        cw.load_initial_weights(str(one))
    assert str(e.value) == (
        f"controller.initial_weights = {str(one)!r}: needs the arrays nn_position, nn_force "
        "(a run's weights.npz)"
    )
    text = tmp_path / "w.npz"
    text.write_text("not numpy")
    with pytest.raises(AfpInputError, match=r"cannot read it as a run's weights\.npz \("):
        cw.load_initial_weights(str(text))
