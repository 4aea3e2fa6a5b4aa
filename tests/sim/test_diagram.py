"""The AFP diagram (sim/diagram.py) as built: the references, the sensing and the
disturbances wired by name, the perturbation at the contact point of the body its site
names, the joint friction in the plant's velocity order, the loggers at their periods, the
replay's courses, the handles and the initial state."""

from types import SimpleNamespace

import numpy as np
import pytest
from diagram_edges import edges, feeds
from pydrake.geometry import Meshcat

from afp_drake.errors import AfpInputError
from afp_drake.sim import diagram as dg
from afp_drake.sim.log_signals import DIAGNOSTICS_EVERY
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values

FRAME = {"normal_W": "y1", "R_WT": "y2", "force_armed": "y5", "unload": "y6"}


def _build(values=None, meshcat=None, controller="pid"):
    config = preset("II", 3, controller)
    if values:
        config = with_values(config, values, "test")
    diagram, h = dg.build_afp_diagram(config, meshcat)
    return diagram, h, edges(diagram)


def test_references_and_sensing():
    diagram, h, e = _build()
    assert diagram.get_name() == "afp_diagram"
    assert feeds(e, "q_d_split") == {"u0": ("q_d_source", "y0")}
    assert feeds(e, "task_frame_split") == {"u0": ("task_frame_source", "y")}
    assert feeds(e, "state_split") == {"u0": ("plant", "state")}
    split = diagram.GetSubsystemByName("task_frame_split")
    assert [split.get_output_port(i).size() for i in range(split.num_output_ports())] == [
        3,
        3,
        9,
        1,
        1,
        1,
        1,
    ]
    assert diagram.GetSubsystemByName("q_d_source").get_output_port().size() == 12
    assert feeds(e, "ft_sensor")["normal_W"] == ("task_frame_split", FRAME["normal_W"])
    assert feeds(e, "contact_kinematics") == {
        "state": ("plant", "state"),
        "R_WT": ("task_frame_split", FRAME["R_WT"]),
    }
    assert feeds(e, "contact_patch") == {
        "contact_results": ("plant", "contact_results"),
        "p_WC": ("contact_kinematics", "p_WC"),
        "normal_W": ("task_frame_split", FRAME["normal_W"]),
    }
    assert feeds(e, "contact_state") == {
        "f_n": ("ft_sensor", "normal_force"),
        "armed": ("task_frame_split", FRAME["force_armed"]),
    }
    c = h.config.controller
    state = h.systems["contact_state"]
    ctx = state.GetMyContextFromRoot(diagram.CreateDefaultContext())
    assert state.get_parameter(ctx, "f_on")[0] == c.contact_f_on
    assert state.get_parameter(ctx, "f_off")[0] == c.contact_f_off
    assert state.get_parameter(ctx, "dwell")[0] == c.contact_dwell
    assert state._time_step == h.config.cell.time_step
    assert "compaction" not in h.systems and "tow_tension" not in h.systems
    assert "joint_friction" not in h.systems


def test_the_patch_counts_the_roller_on_the_part():
    _, h, _ = _build()
    roller, part = dg._roller_and_part_geometries(h.cell)
    plant = h.cell.plant
    assert roller == plant.GetCollisionGeometriesForBody(plant.GetBodyByName("roller", h.cell.head))
    assert len(part) >= 1
    inspector = h.cell.scene_graph.model_inspector()
    for g in part:
        assert plant.GetBodyFromFrameId(inspector.GetFrameId(g)).model_instance() == h.cell.part
    patch = h.systems["contact_patch"]
    assert patch._roller == {int(g.get_value()) for g in roller}
    assert patch._part == {int(g.get_value()) for g in part}
    bare = SimpleNamespace(plant=plant, head=h.cell.head, part=None)
    assert dg._roller_and_part_geometries(bare) == (roller, [])


@pytest.mark.parametrize("site", ["arm", "head"])
def test_the_perturbation_acts_at_the_contact_point_of_its_sites_body(site):
    diagram, h, e = _build({"scenario.perturbation.site": site})
    cell = h.cell
    plant = cell.plant
    body, p_BoC_B = dg.perturbation_site(cell, site)
    expected = (
        cell.ft_weld.parent_body() if site == "arm" else plant.GetBodyByName("afp_head", cell.head)
    )
    assert body.index() == expected.index()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, h.q0)
    X_WB = plant.EvalBodyPoseInWorld(ctx, body)
    X_WC = plant.CalcRelativeTransform(ctx, plant.world_frame(), cell.contact_frame)
    np.testing.assert_allclose(X_WB.multiply(p_BoC_B), X_WC.translation(), atol=1e-12)
    pert = h.systems["perturbation"]
    assert pert._body_index == body.index()
    np.testing.assert_allclose(pert._p_BoBq_B, p_BoC_B)
    p = h.config.scenario.perturbation
    pc = pert.GetMyContextFromRoot(diagram.CreateDefaultContext())
    assert pert.get_parameter(pc, "amplitude")[0] == p.amplitude == 5.0
    assert pert.get_parameter(pc, "t_on")[0] == p.t_on
    assert pert.get_parameter(pc, "omega")[0] == p.omega
    np.testing.assert_array_equal(pert.get_parameter(pc, "direction_W"), p.direction_W)
    assert pert.form == p.form
    assert feeds(e, "perturbation") == {
        "enabled": ("contact_state", "in_contact"),
        "scale": ("perturbation_scale", "y0"),
    }
    assert feeds(e, "perturbation_scale") == {"u0": ("task_frame_split", FRAME["unload"])}
    scale = h.systems["perturbation_scale"]
    c = h.config.controller
    assert scale.D()[0, 0] == pytest.approx(c.unload_force / c.f_d - 1.0) and scale.y0()[0] == 1.0
    assert e[("plant", "applied_spatial_force")] == ("perturbation", "applied_spatial_force")


def test_an_unknown_site_is_refused():
    _, h, _ = _build()
    with pytest.raises(AfpInputError, match="scenario.perturbation.site = 'roller'; use 'arm'"):
        dg.perturbation_site(h.cell, "roller")


def test_the_tows_pull_joins_the_perturbation_on_the_plant():
    _, h, e = _build({"scenario.tow_tension.tension": 4.0, "scenario.tow_tension.site": "arm"})
    tow = h.systems["tow_tension"]
    assert feeds(e, "tow_tension") == {
        "R_WT": ("task_frame_split", FRAME["R_WT"]),
        "enabled": ("contact_state", "in_contact"),
        "scale": ("perturbation_scale", "y0"),
    }
    assert feeds(e, "applied_forces") == {
        "u0": ("perturbation", "applied_spatial_force"),
        "u1": ("tow_tension", "applied_spatial_force"),
    }
    assert e[("plant", "applied_spatial_force")] == ("applied_forces", "y0")
    body, p = dg.perturbation_site(h.cell, "arm")
    assert tow._force.body_index == body.index()
    np.testing.assert_allclose(tow._force.p_BoBq_B, p)
    assert tow.magnitude(0.0) == 4.0


def test_joint_friction_is_set_in_the_plants_velocity_order():
    coulomb = [7.1, 5.1, 6.8, 6.9, 2.1, 2.3]
    _, h, e = _build({"cell.joint_friction.coulomb": coulomb})
    friction = h.systems["joint_friction"]
    assert feeds(e, "joint_friction") == {"v": ("state_split", "y1")}
    assert e[("plant", "applied_generalized_force")] == ("joint_friction", "tau_friction")
    order = [j.velocity_start() for j in h.cell.arm_joints]
    np.testing.assert_array_equal(friction._tau_c[order], coulomb)
    np.testing.assert_array_equal(friction._tau_s[order], coulomb)  # no breakaway given
    c = h.config.cell.joint_friction
    assert friction._v_s == c.stribeck_velocity and friction._v_eps == c.smoothing_velocity
    static = [8.5, 6.1, 8.2, 8.3, 2.5, 2.8]
    _, h, _ = _build({"cell.joint_friction.coulomb": coulomb, "cell.joint_friction.static": static})
    np.testing.assert_array_equal(h.systems["joint_friction"]._tau_s[order], static)


def test_the_loggers_and_their_periods():
    diagram, h, e = _build()
    metric = {"state", "contact_patch", "normal_force", "tau", "in_contact"}
    assert metric <= h.loggers.keys()
    for name, logger in h.loggers.items():
        assert logger.get_name() == f"log_{name}"
    assert e[("log_state", "data")] == ("plant", "state")
    assert e[("log_contact_patch", "data")] == ("contact_patch", "patch")
    assert e[("log_normal_force", "data")] == ("ft_sensor", "normal_force")
    assert e[("log_tau", "data")] == ("selection_mixer", "tau")
    assert e[("log_in_contact", "data")] == ("contact_state", "in_contact")
    assert e[("log_wrench_W", "data")] == ("ft_sensor", "wrench_W")
    assert e[("log_tau_pid", "data")] == ("joint_pid", "tau_pid")
    assert e[("log_u_pi", "data")] == ("force_pi", "u_f")
    assert "nn_position_tau" not in h.loggers and "compaction" not in h.loggers
    assert h.systems["task_frame_source"].get_name() == "task_frame_source"
    # the metrics' signals every log period, the diagnostics every DIAGNOSTICS_EVERY
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.0505)
    context = simulator.get_context()
    period = h.config.log_period
    for name, logger in h.loggers.items():
        t = logger.FindLog(context).sample_times()
        step = period if name in metric else DIAGNOSTICS_EVERY * period
        np.testing.assert_allclose(np.diff(t), step, atol=1e-9, err_msg=name)


def test_with_nets_and_compaction_their_signals_are_logged():
    _, h, e = _build({"ply.log_compaction": True}, controller="pid-nn")
    for name in ("nn_position_tau", "nn_force_weight_norm", "nn_force_diverged", "compaction"):
        assert name in h.loggers
    assert e[("log_nn_force_diverged", "data")] == ("nn_force", "diverged")
    assert e[("log_compaction", "data")] == ("compaction", "profile")
    assert feeds(e, "compaction") == {
        "contact_results": ("plant", "contact_results"),
        "normal_W": ("task_frame_split", FRAME["normal_W"]),
        "R_WT": ("task_frame_split", FRAME["R_WT"]),
        "p_WC": ("contact_kinematics", "p_WC"),
    }
    probe = h.systems["compaction"]
    ply = h.config.ply
    assert probe.get_output_port(0).size() == ply.profile_bins + 5
    width = ply.band_width(h.config.scenario.toolpaths.spacing)
    half = width / 2 - width / (2 * ply.profile_bins)  # the outer bins' centres
    np.testing.assert_allclose(probe._offsets[[0, -1]], [-half, half])
    assert probe._roller == h.systems["contact_patch"]._roller


def test_the_handles_are_the_plans():
    diagram, h, _ = _build()
    assert h.end_time == h.trajectory.end_time > 10.0
    assert [p.name for p in h.paths] == ["T36"] and h.aliases == {"T36": "T1"}
    assert h.initial_error_m == pytest.approx(0.167487, abs=2e-6)
    assert h.placement is None and h.skipped == [] and h.motion_clearance
    assert h.visualizer is None and h.meshcat is None
    plant = h.cell.plant
    # the plant's default state is the run's start
    np.testing.assert_array_equal(plant.GetDefaultPositions(), h.q0)
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(pc, np.zeros(6))
    plant.SetVelocities(pc, np.ones(6))
    dg.set_initial_state(diagram, context, h)
    np.testing.assert_array_equal(plant.GetPositions(pc), h.q0)
    np.testing.assert_array_equal(plant.GetVelocities(pc), np.zeros(6))
    X = plant.CalcRelativeTransform(pc, plant.world_frame(), h.cell.contact_frame)
    np.testing.assert_allclose(X.translation(), h.X_WC0.translation(), atol=1e-6)


def test_the_replay_draws_the_desired_courses():
    meshcat = Meshcat()
    _, h, _ = _build(meshcat=meshcat)
    assert h.visualizer is not None and h.meshcat is meshcat
    (segment,) = h.trajectory.reference.course_segments()
    name = f"/desired_courses/00_{segment.path.name}"
    assert meshcat.HasPath(name)
    assert not meshcat.HasPath("/desired_courses/01_T36")
