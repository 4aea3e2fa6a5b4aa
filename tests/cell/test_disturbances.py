"""The disturbance models of the robustness study (issue 17), each against the plant's
ground truth: the friction torque against its analytic model, the F/T bias against the
contact force (ContactResults), the part's pose against the contact patch and the path
metric, tow tension against the F/T reading and the contact force, the payload against
the plant's gravity, the compliant part against the rigid one.

The closed-loop checks run Scenario II Test 3 from 1 mm above the course with the
touch-down stand-off off, so that the roller is in contact from 0.2 s (1 s runs).
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from afp_drake.cell.disturbances import (
    JointFriction,
    JointFrictionConfig,
    PayloadConfig,
    TowTension,
    TowTensionConfig,
)
from afp_drake.errors import AfpInputError
from afp_drake.sim.config import validate_config
from afp_drake.sim.diagram import build_afp_diagram
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import with_values
from afp_drake.sim.simulation import AfpSimulation

SHORT = {
    "scenario.duration": 1.0,
    "trajectory.touchdown_standoff": 0.0,
    "scenario.initial_offset": [0.0, 0.0, 0.001],
}


def short_config(controller="pid-nn", **changes):
    return with_values(preset("II", 3, controller), SHORT | changes)


@pytest.fixture
def short_run():
    """One 1 s run per distinct setting within a test (a function-scoped fixture, not a
    module-level cache: `make mutate` runs each mutant in a process forked from one that
    has imported this module, where a cache would hand it unmutated runs, and maps a
    mutant only to the tests that run it)."""
    runs = {}

    def run(key, controller="pid-nn", **changes):
        if key not in runs:
            runs[key] = AfpSimulation(short_config(controller, **changes)).run()
        return runs[key]

    return run


def settled_contact(log, after_s=0.6):
    """Samples in physical contact after `after_s` (the landing is over)."""
    return (log["contact_area"][:, 0] > 0) & (log["t"] >= after_s)


# --- joint friction -------------------------------------------------------------------


def test_joint_friction_torque_is_coulomb_stribeck_smoothed():
    tau_c = np.array([7.1, 5.1, 6.8, 6.9, 2.1, 2.3])
    tau_s = 1.2 * tau_c
    v_s, v_eps = 0.05, 0.02
    friction = JointFriction(tau_c, tau_s, v_s, v_eps)
    context = friction.CreateDefaultContext()
    for v in (
        np.zeros(6),
        np.array([0.001, -0.001, 0.01, -0.02, 0.05, -0.3]),
        np.array([1.0, -1.0, 2.0, -0.5, 0.2, -0.05]),
    ):
        friction.get_input_port().FixValue(context, v)
        tau = friction.get_output_port().Eval(context)
        for j in range(6):  # the model, written out joint by joint
            level = tau_c[j] + (tau_s[j] - tau_c[j]) * math.exp(-((v[j] / v_s) ** 2))
            assert tau[j] == pytest.approx(-level * math.tanh(v[j] / v_eps), abs=1e-12)
    # It opposes the motion; far from rest it is the Coulomb level, near rest the breakaway.
    friction.get_input_port().FixValue(context, np.full(6, 1.0))
    assert np.allclose(friction.get_output_port().Eval(context), -tau_c, rtol=1e-6)
    friction.get_input_port().FixValue(context, np.full(6, -2 * v_eps))
    tau = friction.get_output_port().Eval(context)
    assert (tau > 0).all() and (tau > 0.9 * tau_c).all()


def test_joint_friction_slows_the_arm_in_the_plant():
    """Through the diagram: the friction torque reaches the plant (the contact force
    falls short of f_d with the PID alone, as the Coulomb torque eats its command)."""
    coulomb = [7.1, 5.1, 6.8, 6.9, 2.1, 2.3]
    config = short_config("pid", **{"cell.joint_friction.coulomb": coulomb})
    diagram, handles = build_afp_diagram(config)
    friction = handles.systems["joint_friction"]
    context = diagram.CreateDefaultContext()
    plant = handles.cell.plant
    pc = plant.GetMyMutableContextFromRoot(context)
    v = np.array([0.3, -0.2, 0.1, -0.1, 0.4, -0.4])
    plant.SetVelocities(pc, v)
    tau = friction.GetOutputPort("tau_friction").Eval(friction.GetMyContextFromRoot(context))
    assert np.allclose(tau, friction.torque(v))
    assert np.sign(tau).tolist() == (-np.sign(v)).tolist()
    port = plant.get_applied_generalized_force_input_port()
    assert np.allclose(port.Eval(pc), tau)  # connected to the plant


def test_new_systems_are_in_the_diagram_only_when_on():
    _, handles = build_afp_diagram(preset("II", 3, "pid-nn"))
    for name in ("joint_friction", "tow_tension", "applied_forces"):
        assert name not in handles.systems
    assert handles.cell.model_plant is None


# --- F/T bias -------------------------------------------------------------------------


def test_ft_bias_shifts_the_measured_force_and_not_the_contact_force(short_run):
    b0, drift = 0.3, 0.2  # N along the sensor's z (the tool axis), N/s
    biased = short_run(
        "bias", **{"ft_sensor.bias_force": [0.0, 0.0, b0], "ft_sensor.bias_drift": [0, 0, drift]}
    ).log
    nominal = short_run("nominal").log
    for log, bias in ((nominal, 0.0), (biased, b0 + drift * biased["t"])):
        k = settled_contact(log)
        # n·(R_WS b): S's z is the tool axis, into the part; n points out of it.
        n = log["task_frame"][:, 3:6]
        along = -np.sum(n * log["z_WC"], axis=1)
        expected = -np.broadcast_to(bias, log["t"].shape) * along
        error = log["normal_force"][:, 0] - log["contact_normal_force"][:, 0]
        assert np.allclose(error[k], expected[k], atol=0.03), np.abs(error[k] - expected[k]).max()
    # The loop holds the reading at f_d: the part feels f_d plus the bias.
    k = settled_contact(biased)
    t_mid = biased["t"][k].mean()
    true_mean = biased["contact_normal_force"][k, 0].mean()
    assert true_mean - biased["normal_force"][k, 0].mean() == pytest.approx(
        b0 + drift * t_mid, abs=0.05
    )


# --- the part off its nominal pose ------------------------------------------------------


def test_part_pose_error_moves_the_part_and_the_contact_but_not_the_plan(short_run):
    dz = -0.0015  # the part 1.5 mm lower than planned
    moved = short_run("lower", **{"cell.part.pose_error.dp_W": [0.0, 0.0, dz]})
    nominal = short_run("nominal")
    h_moved, h_nominal = moved.handles, nominal.handles
    # The plan is the nominal one ...
    assert np.allclose(h_moved.trajectory.q_d.value(0.5), h_nominal.trajectory.q_d.value(0.5))
    # ... the plant's part is where the error puts it.
    plant = h_moved.cell.plant
    body = plant.GetBodyByName("part_body")
    X_WP = plant.EvalBodyPoseInWorld(plant.CreateDefaultContext(), body)
    assert np.allclose(X_WP.translation() - h_nominal.cell.X_WP.translation(), [0, 0, dz])
    # The force loop follows the real surface: the contact point moves along the normal
    # by the normal component of the shift, n_z·dz (it keeps its place in the tangent
    # plane: the position branch follows the planned course).
    k = settled_contact(moved.log) & settled_contact(nominal.log)
    n = nominal.log["task_frame"][k, 3:6].mean(axis=0)
    shift = (moved.log["p_contact_W"][k] - nominal.log["p_contact_W"][k]).mean(axis=0)
    dz_W = np.array([0.0, 0.0, dz])
    assert np.allclose(shift, (dz_W @ n) * n, atol=1.5e-4), shift
    # The path metric is against the course on the part as placed: beyond the nominal
    # run's error, the tow lands off the course by the tangential part of the shift,
    # dz_W − (dz_W·n) n, |dz|·sin θ (0.7 mm here), not the whole 1.5 mm.
    from afp_drake.sim.simulation import as_placed_course

    frame = moved.log["task_frame"][k]
    p_placed, _ = as_placed_course(h_moved, frame[:, 0:3], frame[:, 3:6])
    e_moved = (moved.log["p_contact_W"][k] - p_placed).mean(axis=0)
    e_nominal = (nominal.log["p_contact_W"][k] - nominal.log["task_frame"][k, 0:3]).mean(axis=0)
    tangential = dz_W - (dz_W @ n) * n
    assert np.allclose(e_moved - e_nominal, -tangential, atol=1.5e-4), e_moved - e_nominal
    assert np.linalg.norm(tangential) > 0.5e-3
    assert moved.summary["rmse_xyz_m"] > nominal.summary["rmse_xyz_m"]


def test_part_pose_error_as_placed_course_is_the_rigid_motion():
    from afp_drake.sim.simulation import as_placed_course

    config = short_config(
        **{
            "cell.part.pose_error.dp_W": [0.002, -0.001, 0.0005],
            "cell.part.pose_error.drpy_deg": [0.0, 0.0, 1.0],
        }
    )
    _, handles = build_afp_diagram(config)
    X_nom, X_real = handles.cell.X_WP_nominal, handles.cell.X_WP
    p_P = np.array([[0.01, 0.02, 0.03], [-0.05, 0.1, 0.0]])  # points of the part, in P
    n_P = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    p_nom = p_P @ X_nom.rotation().matrix().T + X_nom.translation()
    n_nom = n_P @ X_nom.rotation().matrix().T
    p, n = as_placed_course(handles, p_nom, n_nom)
    assert np.allclose(p, p_P @ X_real.rotation().matrix().T + X_real.translation())
    assert np.allclose(n, n_P @ X_real.rotation().matrix().T)


# --- tow tension ----------------------------------------------------------------------


def test_tow_tension_system_pulls_against_the_feed():
    tow = TowTension(4.0, 1.0, 0.5, body_index=1, p_BoBq_B=[0, 0, 0.1])
    context = tow.CreateDefaultContext()
    R = np.eye(3)[:, [1, 2, 0]]  # T's x axis along world y
    tow.GetInputPort("R_WT").FixValue(context, R.ravel())
    tow.GetInputPort("enabled").FixValue(context, [1.0])
    tow.GetInputPort("scale").FixValue(context, [1.0])
    context.SetTime(0.5)  # sin(2π·0.5·0.5) = 1
    assert np.allclose(tow.GetOutputPort("f_tow_W").Eval(context), [0.0, -5.0, 0.0])
    tow.GetInputPort("enabled").FixValue(context, [0.0])
    assert np.allclose(tow.GetOutputPort("f_tow_W").Eval(context), 0.0)


def _tow(tension=4.0, amplitude=1.0, frequency=0.5, R=None, enabled=1.0, scale=1.0, t=0.5):
    tow = TowTension(tension, amplitude, frequency, body_index=3, p_BoBq_B=[0, 0.01, 0.1])
    context = tow.CreateDefaultContext()
    R = np.arange(1.0, 10.0) if R is None else R  # row-major: x axis (1, 4, 7)
    tow.GetInputPort("R_WT").FixValue(context, np.asarray(R, dtype=float).ravel())
    tow.GetInputPort("enabled").FixValue(context, [enabled])
    tow.GetInputPort("scale").FixValue(context, [scale])
    context.SetTime(t)
    return tow, context


def test_tow_tension_is_applied_to_the_body_at_the_nip():
    tow, context = _tow()
    (applied,) = tow.GetOutputPort("applied_spatial_force").Eval(context)
    assert int(applied.body_index) == 3
    np.testing.assert_array_equal(applied.p_BoBq_B, [0.0, 0.01, 0.1])
    np.testing.assert_allclose(applied.F_Bq_W.translational(), -5.0 * np.array([1.0, 4.0, 7.0]))
    np.testing.assert_array_equal(applied.F_Bq_W.rotational(), np.zeros(3))
    f = tow.GetOutputPort("f_tow_W").Eval(context)
    np.testing.assert_array_equal(applied.F_Bq_W.translational(), f)
    tow, context = _tow(enabled=0.0)
    (applied,) = tow.GetOutputPort("applied_spatial_force").Eval(context)
    np.testing.assert_array_equal(applied.F_Bq_W.translational(), np.zeros(3))


def test_tow_tension_in_time_enabled_and_scaled():
    tow, _ = _tow(4.0, 1.0, 0.5)
    assert tow.magnitude(0.0) == 4.0
    assert tow.magnitude(0.5) == pytest.approx(5.0)  # sin(π/2)
    assert tow.magnitude(1.5) == pytest.approx(3.0)  # sin(3π/2)
    assert tow.magnitude(0.25) == pytest.approx(4.0 + math.sin(math.pi / 4))
    ripple, _ = _tow(1.0, 3.0, 1.0)
    assert ripple.magnitude(0.75) == 0.0  # 1 − 3 clipped: a tow cannot push
    assert ripple.magnitude(0.25) == pytest.approx(4.0)
    steady = TowTension(2.5, body_index=1, p_BoBq_B=[0, 0, 0])  # no ripple by default
    assert [steady.magnitude(t) for t in (0.0, 0.3, 1.7)] == [2.5, 2.5, 2.5]
    x = np.array([1.0, 4.0, 7.0])
    for enabled, on in ((0.5, False), (0.51, True), (0.0, False)):
        tow, context = _tow(enabled=enabled)
        f = tow.GetOutputPort("f_tow_W").Eval(context)
        np.testing.assert_allclose(f, -5.0 * x if on else np.zeros(3))
    for scale, k in ((0.4, 0.4), (-1.0, 0.0), (3.0, 1.0), (0.0, 0.0), (1.0, 1.0)):
        tow, context = _tow(scale=scale)
        f = tow.GetOutputPort("f_tow_W").Eval(context)
        np.testing.assert_allclose(f, -5.0 * k * x, atol=1e-15)


def test_disturbance_configs_say_when_they_are_on():
    assert not JointFrictionConfig().enabled()
    assert not JointFrictionConfig(coulomb=[0.0] * 6).enabled()
    assert JointFrictionConfig(coulomb=[0.0] * 5 + [0.5]).enabled()
    assert JointFrictionConfig(coulomb=[0.0] * 5 + [1.0]).enabled()
    assert not TowTensionConfig().enabled()
    assert TowTensionConfig(tension=0.5).enabled()
    assert TowTensionConfig(amplitude=0.5).enabled()
    assert TowTensionConfig(tension=1.0, amplitude=0.0).enabled()


def test_payload_limits_are_inclusive_and_name_the_field():
    PayloadConfig(mass=5.0).validate()
    PayloadConfig(mass=0.0).validate()
    for bad in (5.01, -0.01, float("nan")):
        with pytest.raises(AfpInputError, match=r"cell\.payload\.mass = .* must be in \[0, 5\] kg"):
            PayloadConfig(mass=bad).validate()
    with pytest.raises(AfpInputError, match=r"^x\.p_HPcm = \[0\.0, 0\.0\] must be 3 finite"):
        PayloadConfig(p_HPcm=[0.0, 0.0]).validate("x")


def test_joint_friction_static_defaults_to_coulomb_and_must_match_its_length():
    coulomb = [2, 1]  # integers: the model's arrays are floats regardless
    friction = JointFriction(coulomb, stribeck_velocity=0.05, smoothing_velocity=0.02)
    v = np.array([0.01, -0.2])
    level = np.array(coulomb, dtype=float)  # τ_s = τ_c: no Stribeck bump
    np.testing.assert_allclose(friction.torque(v), -level * np.tanh(v / 0.02), rtol=1e-12)
    default = JointFriction([2.0, 1.0])
    np.testing.assert_allclose(default.torque(v), friction.torque(v), rtol=1e-15)
    bumped = JointFriction([2, 1], [3, 1])
    expected = -(level + np.array([1.0, 0.0]) * np.exp(-((v / 0.05) ** 2))) * np.tanh(v / 0.02)
    np.testing.assert_allclose(bumped.torque([1, 0]), -level * np.tanh(np.array([50.0, 0.0])))
    np.testing.assert_allclose(bumped.torque(v), expected, rtol=1e-12)
    assert bumped.torque([0, 0]).dtype == float
    with pytest.raises(AfpInputError, match=r"static needs 2 values, got \[1\.0, 2\.0, 3\.0\]"):
        JointFriction([2.0, 1.0], [1.0, 2.0, 3.0])


def test_tow_tension_shows_in_the_ft_reading_beyond_the_contact_force(short_run):
    """The tow pulls the head (beyond the sensor) back along the course: the F/T sensor
    reads contact + tow, the contact force (ContactResults) is what the part feels; the
    difference along the course is the tow's pull. The roller slides (Coulomb, μ 0.3),
    so the contact force's tangential component stays −μ·f_n with or without the tow:
    the arm carries the tow's pull, not the contact."""
    T = 4.0
    run = short_run("tow", **{"scenario.tow_tension.tension": T})
    nominal = short_run("nominal")
    for r, tension in ((nominal, 0.0), (run, T)):
        log = r.log
        k = settled_contact(log)
        R = log["task_frame"][k, 6:15]
        t_W = R[:, [0, 3, 6]]  # the feed direction
        ft_t = np.sum(log["wrench_W"][k, :3] * t_W, axis=1)
        contact_t = np.sum(log["contact_force_W"][k] * t_W, axis=1)
        # wrench_W is logged every 10 ms and held: compare on the logged samples.
        assert np.median(ft_t - contact_t) == pytest.approx(-tension, abs=0.25)
    k = settled_contact(run.log) & settled_contact(nominal.log)
    t_W = nominal.log["task_frame"][k][:, [6, 9, 12]]
    with_tow = np.sum(run.log["contact_force_W"][k] * t_W, axis=1).mean()
    without = np.sum(nominal.log["contact_force_W"][k] * t_W, axis=1).mean()
    mu = run.handles.config.cell.roller.mu_dynamic
    # each run's own sliding friction, −μ·f_n (the two runs press a little differently)
    for log, tangential in ((run.log, with_tow), (nominal.log, without)):
        f_n = log["contact_normal_force"][k, 0].mean()
        assert tangential == pytest.approx(-mu * f_n, abs=0.3)


# --- payload --------------------------------------------------------------------------


def test_payload_is_in_the_plant_and_not_in_the_controller_models():
    m, p_HPcm = 0.1, [0.02, 0.0, 0.06]
    config = short_config(**{"cell.payload.mass": m, "cell.payload.p_HPcm": p_HPcm})
    diagram, handles = build_afp_diagram(config)
    cell = handles.cell
    nominal = build_afp_diagram(short_config())[1].cell
    # The F/T tool model is the nominal tool.
    assert cell.tool_mass == pytest.approx(nominal.tool_mass)
    assert np.allclose(cell.p_SToolcm, nominal.p_SToolcm)
    # Gravity compensation uses the model: the plant's gravity differs by the payload's
    # J_vᵀ m g.
    plant, model = cell.plant, cell.model_plant
    q = handles.q0
    pc, mc = plant.CreateDefaultContext(), model.CreateDefaultContext()
    plant.SetPositions(pc, q)
    model.SetPositions(mc, q)
    head = plant.GetBodyByName("afp_head").body_frame()
    J = plant.CalcJacobianTranslationalVelocity(
        pc,
        __import__(
            "pydrake.multibody.tree", fromlist=["JacobianWrtVariable"]
        ).JacobianWrtVariable.kV,
        head,
        np.asarray(p_HPcm),
        plant.world_frame(),
        plant.world_frame(),
    )
    g = plant.gravity_field().gravity_vector()
    difference = plant.CalcGravityGeneralizedForces(pc) - model.CalcGravityGeneralizedForces(mc)
    assert np.allclose(difference, J.T @ (m * g), atol=1e-9)
    # At rest, the F/T sensor reads the payload's weight as a force on the tool.
    context = diagram.CreateDefaultContext()
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.002)
    ft = handles.systems["ft_sensor"]
    wrench_W = ft.GetOutputPort("wrench_W").Eval(ft.GetMyContextFromRoot(context))
    assert np.allclose(wrench_W[:3], m * g, atol=0.02)


# --- compliant part -------------------------------------------------------------------


def test_compliant_layer_mesh_is_valid_and_on_the_surface(tmp_path):
    import trimesh

    from afp_drake.paths.mesh_io import PartMesh, layer_vtk_for_drake

    box = trimesh.creation.box(extents=[0.1, 0.1, 0.05])
    part = PartMesh(mesh=box, path=tmp_path / "box.stl", report=None, units="m")
    up = int((box.face_normals[:, 2] > 0.3).sum())  # the top's two triangles
    path = layer_vtk_for_drake(part, 0.01, cache_dir=tmp_path)
    lines = path.read_text().splitlines()
    n_points = int(lines[4].split()[1])
    points = np.array([[float(x) for x in line.split()] for line in lines[5 : 5 + n_points]])
    n_cells = int(lines[5 + n_points].split()[1])
    assert n_cells == 6 * up  # two prism layers, three tetrahedra each
    cells = np.array(
        [
            [int(x) for x in line.split()[1:]]
            for line in lines[6 + n_points : 6 + n_points + n_cells]
        ]
    )
    p = points[cells]
    volume = np.einsum(
        "ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]
    )
    assert (volume > 0).all()
    assert volume.sum() / 6 == pytest.approx(0.1 * 0.1 * 0.01, rel=1e-9)
    assert np.allclose(np.unique(points[:, 2]), [0.015, 0.02, 0.025])  # surface, t/2, t


def test_compliant_part_gives_under_the_roller(short_run):
    """At the same force the roller sinks into a compliant part: the contact patch lies
    below the surface the rigid part has there."""
    soft = short_run("soft", **{"cell.part.hydroelastic_modulus": 1.0e6})
    rigid = short_run("nominal")
    k = settled_contact(soft.log) & settled_contact(rigid.log)
    n = rigid.log["task_frame"][k, 3:6]
    depth = lambda log: np.sum((log["p_contact_W"][k] - log["task_frame"][k, 0:3]) * n, axis=1)  # noqa: E731
    assert np.mean(depth(rigid.log)) - np.mean(depth(soft.log)) > 5e-5
    assert soft.summary["force_mean_n"] == pytest.approx(rigid.summary["force_mean_n"], abs=1.0)


# --- validation -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "key, value, names",
    [
        ("ft_sensor.bias_force", [0.0, 1.0], "ft_sensor.bias_force"),
        ("ft_sensor.bias_drift", [0.0, 0.0, 5.0], "ft_sensor.bias_drift"),
        ("cell.joint_friction.coulomb", [1.0, 2.0], "cell.joint_friction.coulomb"),
        ("cell.joint_friction.coulomb", [-1.0] * 6, "cell.joint_friction.coulomb"),
        ("cell.joint_friction.static", [1.0] * 6, "cell.joint_friction.static"),
        ("cell.joint_friction.smoothing_velocity", 0.0, "smoothing_velocity"),
        ("cell.payload.mass", 9.0, "cell.payload.mass"),
        ("cell.payload.p_HPcm", [1.0, 0.0, 0.0], "cell.payload.p_HPcm"),
        ("cell.part.pose_error.dp_W", [0.2, 0.0, 0.0], "cell.part.pose_error"),
        ("cell.part.pose_error.drpy_deg", [0.0, 10.0, 0.0], "cell.part.pose_error"),
        ("cell.part.hydroelastic_modulus", 5.0, "cell.part.hydroelastic_modulus"),
        ("cell.part.compliant_layer_thickness", 0.5, "compliant_layer_thickness"),
        ("scenario.tow_tension.tension", -1.0, "scenario.tow_tension.tension"),
        ("scenario.tow_tension.site", "roller", "scenario.tow_tension.site"),
        ("controller.nn_position.leakage", [1.0, 1.0], "controller.nn_position.leakage"),
    ],
)
def test_bad_disturbance_fields_are_named(key, value, names):
    config = preset("II", 3, "pid-nn")
    if key == "cell.joint_friction.static":
        config = with_values(config, {"cell.joint_friction.coulomb": [2.0] * 6})
    config = with_values(config, {key: value})
    with pytest.raises(AfpInputError, match=names.replace(".", r"\.")):
        validate_config(config)


def test_friction_and_payload_limits_word_for_word():
    JointFrictionConfig(coulomb=[0.0] * 5 + [0.5]).validate()  # zero is a value
    JointFrictionConfig(coulomb=[0.5] * 6, static=[0.5] * 6).validate()
    with pytest.raises(AfpInputError) as e:
        JointFrictionConfig(coulomb=[1.0] * 5 + [-0.1]).validate()
    assert str(e.value) == (
        "cell.joint_friction.coulomb = [1.0, 1.0, 1.0, 1.0, 1.0, -0.1] must be 6 finite values ≥ 0"
    )
    with pytest.raises(AfpInputError) as e:
        PayloadConfig(p_HPcm=[0.0, float("nan"), 0.0]).validate()
    assert str(e.value).endswith("must be 3 finite values")  # no sign asked of a position
    PayloadConfig(p_HPcm=[0.3, 0.0, 0.0]).validate()  # at the limit
    with pytest.raises(AfpInputError) as e:
        PayloadConfig(p_HPcm=[0.3, 0.01, 0.0]).validate()
    assert str(e.value) == (
        "cell.payload.p_HPcm = [0.3, 0.01, 0.0] is 0.3 m from the sensor face; a payload on "
        "the head is within 0.3 m of it"
    )
    PayloadConfig(radius=0.1).validate()
    for bad in (0.0, 0.1001, float("nan")):
        with pytest.raises(AfpInputError) as e:
            PayloadConfig(radius=bad).validate()
        assert str(e.value) == f"cell.payload.radius = {bad!r} must be in (0, 0.1] m"


def test_friction_settings_each_limit_and_message():
    for name in ("stribeck_velocity", "smoothing_velocity"):
        for ok in (1e-4, 10.0):
            JointFrictionConfig(**{name: ok}).validate()
        for bad in (0.99e-4, 10.01, float("inf")):
            with pytest.raises(AfpInputError) as e:
                JointFrictionConfig(**{name: bad}).validate()
            assert (
                str(e.value) == f"cell.joint_friction.{name} = {bad!r} must be in [1e-4, 10] rad/s"
            )
    with pytest.raises(AfpInputError) as e:
        JointFrictionConfig(static=[1.0] * 6).validate("f")
    assert str(e.value) == "f.static is set but f.coulomb is empty"
    with pytest.raises(AfpInputError) as e:
        JointFrictionConfig(coulomb=[1.0] * 6, static=[1.0] * 5).validate()
    assert (
        str(e.value)
        == "cell.joint_friction.static = [1.0, 1.0, 1.0, 1.0, 1.0] must be 6 finite values ≥ 0"
    )
    with pytest.raises(AfpInputError, match=r"static = \[-1\.0, .* must be 6 finite values ≥ 0"):
        JointFrictionConfig(coulomb=[0.0] * 6, static=[-1.0] + [1.0] * 5).validate()
    JointFrictionConfig(coulomb=[1.0] * 6, static=[1.0] * 6).validate()  # equal: allowed
    with pytest.raises(AfpInputError) as e:
        JointFrictionConfig(coulomb=[1.0] * 6, static=[1.0] * 5 + [0.9]).validate()
    assert str(e.value) == (
        "cell.joint_friction.static = [1.0, 1.0, 1.0, 1.0, 1.0, 0.9] must be ≥ coulomb = "
        "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0] joint by joint (breakaway friction is at least the "
        "sliding friction)"
    )


def test_tow_settings_each_limit_and_message():
    for name, unit in (("tension", "N"), ("amplitude", "N"), ("frequency", "Hz")):
        TowTensionConfig(**{name: 100.0}).validate()
        TowTensionConfig(**{name: 0.0}).validate()
        for bad in (100.5, -0.1, float("nan")):
            with pytest.raises(AfpInputError) as e:
                TowTensionConfig(**{name: bad}).validate()
            assert (
                str(e.value) == f"scenario.tow_tension.{name} = {bad!r} must be in [0, 100] {unit}"
            )
    with pytest.raises(AfpInputError) as e:
        TowTensionConfig(site="roller").validate("t")
    assert str(e.value) == "t.site = 'roller'; use 'head' or 'arm'"
    TowTensionConfig(site="arm").validate()
