"""The cell: LWA 4P model, AFP head, part mesh, F/T sensor."""

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose
from pydrake.math import RollPitchYaw
from pydrake.multibody.tree import (
    JointActuatorIndex,
    RevoluteJoint,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from afp_drake.cell.config import CellConfig, PartConfig, RollerConfig
from afp_drake.cell.ft_sensor import (
    NOISE_BLOCK,
    ForceTorqueSensor,
    FtSensorConfig,
    connect_ft_sensor,
)
from afp_drake.cell.plant import add_afp_cell
from afp_drake.cell.press_rig import build_slider_press, roller_compression
from afp_drake.cell.workpiece import PartPlacement
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import load_part_mesh

HALF_PI = np.pi / 2


def _rpy(r, p, y):
    return RollPitchYaw(r, p, y).ToRotationMatrix().matrix()


def _T(R=None, p=(0.0, 0.0, 0.0)):
    M = np.eye(4)
    M[:3, :3] = np.eye(3) if R is None else R
    M[:3, 3] = p
    return M


def _Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def ipa320_flange_pose(q):
    """Independent chain: the ipa320 LWA 4P description (its published kinematics),
    with its own joint frames (rpy offsets), the shoulder at 0.205 and no 0.005263 wrist
    offset; flange 0.085 along its 6_link z. Our model's flange differs by Rz(π) only."""
    rows = [
        ((0, 0, 0.205), (0, 0, 0)),
        ((0, 0, 0), (HALF_PI, 0, 0)),
        ((0, 0.350, 0), (0, np.pi, 0)),
        ((0, 0, 0), (-HALF_PI, np.pi, 0)),
        ((0, 0, 0.305), (HALF_PI, 0, np.pi)),
        ((0, 0, 0), (-HALF_PI, 0, 0)),
    ]
    M = np.eye(4)
    for (xyz, rpy), qi in zip(rows, q, strict=True):
        M = M @ _T(_rpy(*rpy), xyz) @ _T(_Rz(qi))
    return M @ _T(p=(0, 0, 0.085))


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def bare_arm():
    builder = DiagramBuilder()
    cell = add_afp_cell(builder, CellConfig(with_head=False))
    return cell


@pytest.fixture  # function scope (see bare_arm)
def plate_stl(tmp_path_factory):
    """A 300 × 300 × 20 mm plate with its top face at z = 0."""
    plate = trimesh.creation.box((0.3, 0.3, 0.02))
    plate.apply_translation([0, 0, -0.01])
    path = tmp_path_factory.mktemp("parts") / "plate.stl"
    plate.export(path)
    return path


def test_model_has_six_actuated_revolute_joints(bare_arm):
    plant = bare_arm.plant
    assert plant.num_positions() == 6
    assert plant.num_actuators() == 6
    for joint in bare_arm.arm_joints:
        assert isinstance(joint, RevoluteJoint)
    limits = [plant.get_joint_actuator(JointActuatorIndex(i)).effort_limit() for i in range(6)]
    assert_allclose(limits, [64, 64, 64, 64, 19, 19])
    # Reflected rotor inertia (gear 160 / 100) is in the actuators.
    reflected = [
        plant.get_joint_actuator(JointActuatorIndex(i)).default_reflected_inertia()
        for i in range(6)
    ]
    assert_allclose(reflected, [0.6912] * 4 + [0.21] * 2, rtol=1e-9)


def test_arm_mass_is_12_kg(bare_arm):
    plant = bare_arm.plant
    links = [plant.GetBodyByName(f"link{i}", bare_arm.arm) for i in range(1, 7)]
    assert sum(b.default_mass() for b in links) == pytest.approx(12.0, rel=0.01)


def test_flange_height_at_zero(bare_arm):
    plant = bare_arm.plant
    context = plant.CreateDefaultContext()
    p_WF = plant.CalcRelativeTransform(context, plant.world_frame(), bare_arm.flange_frame)
    assert_allclose(p_WF.translation(), [0, 0, 0.945], atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_forward_kinematics_matches_independent_chain(bare_arm, seed):
    plant = bare_arm.plant
    context = plant.CreateDefaultContext()
    q = np.random.default_rng(seed).uniform(-2.5, 2.5, 6) if seed else np.zeros(6)
    plant.SetPositions(context, q)
    X_WF = plant.CalcRelativeTransform(context, plant.world_frame(), bare_arm.flange_frame)
    M = ipa320_flange_pose(q)
    assert_allclose(X_WF.translation(), M[:3, 3], atol=1e-9)
    # Same tool axis; in-plane axes differ by the documented Rz(π).
    assert_allclose(X_WF.rotation().matrix(), M[:3, :3] @ _Rz(np.pi), atol=1e-9)


def test_j2_gravity_torque_horizontal_arm(bare_arm):
    plant = bare_arm.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, [0, HALF_PI, 0, 0, 0, 0])
    p_WF = plant.CalcRelativeTransform(context, plant.world_frame(), bare_arm.flange_frame)
    assert abs(p_WF.translation()[2] - 0.205) < 1e-9, "arm is horizontal"
    tau_g = plant.CalcGravityGeneralizedForces(context)
    assert 30.0 <= abs(tau_g[1]) <= 36.0


def test_cell_with_head_and_part(plate_stl):
    builder = DiagramBuilder()
    cell = add_afp_cell(
        builder,
        CellConfig(
            part=PartConfig(stl=str(plate_stl), placement=PartPlacement(p_WP=[0.4, 0, 0.1]))
        ),
    )
    plant = cell.plant
    assert plant.num_positions() == 6, "head and part add no degrees of freedom"
    assert cell.tool_mass == pytest.approx(1.0)
    context = plant.CreateDefaultContext()
    X_FC = plant.CalcRelativeTransform(context, cell.flange_frame, cell.contact_frame)
    # Roller centre 0.150 m from the flange face, contact line one radius further.
    assert_allclose(X_FC.translation(), [0, 0, 0.150 + 0.025], atol=1e-12)
    assert_allclose(X_FC.rotation().matrix(), np.eye(3), atol=1e-12)
    X_WP = plant.CalcRelativeTransform(
        context, plant.world_frame(), plant.GetBodyByName("part_body").body_frame()
    )
    assert_allclose(X_WP.translation(), [0.4, 0, 0.1])


# ---- F/T sensor ------------------------------------------------------------------------


def build_press_rig(plate_stl, press_force, roller=None, sensor_config=None):
    rig = build_slider_press(plate_stl, press_force, roller, sensor_config)
    return rig.simulator, rig.plant, rig.sensor


def _window_mean(simulator, plant, sensor, t_end, n=200):
    """Mean contact force (ContactResults) and sensor normal force over the last n steps."""
    root = simulator.get_mutable_context()
    pc = plant.GetMyContextFromRoot(root)
    sc = sensor.GetMyContextFromRoot(root)
    contact, measured = [], []
    t0 = t_end - n * 1e-3
    simulator.AdvanceTo(t0)
    for k in range(1, n + 1):
        simulator.AdvanceTo(t0 + k * 1e-3)
        results = plant.get_contact_results_output_port().Eval(pc)
        F = sum(
            results.hydroelastic_contact_info(i).F_Ac_W().translational()
            for i in range(results.num_hydroelastic_contacts())
        )
        contact.append(abs(F[2]))
        measured.append(sensor.GetOutputPort("normal_force").Eval(sc)[0])
    return np.mean(contact), np.mean(measured), np.array(contact), np.array(measured)


def test_roller_pressed_with_10N_settles_and_sensor_agrees(plate_stl):
    simulator, plant, sensor = build_press_rig(plate_stl, press_force=10.0)
    contact, measured, contact_k, measured_k = _window_mean(simulator, plant, sensor, 2.0)
    assert contact == pytest.approx(10.0, rel=0.02)
    assert abs(measured - contact) < 0.05
    # Settled, not just right on average.
    assert np.ptp(contact_k) < 0.2


def test_sensor_reads_zero_in_free_air_at_rest():
    builder = DiagramBuilder()
    cell = add_afp_cell(builder, CellConfig())
    plant = cell.plant
    sensor = builder.AddSystem(
        ForceTorqueSensor(plant, cell.ft_weld, cell.tool_mass, cell.p_SToolcm)
    )
    connect_ft_sensor(builder, plant, sensor)
    builder.ExportInput(plant.get_actuation_input_port(), "tau")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    q = np.array([0.3, 0.6, -1.1, 0.4, 0.9, -0.5])
    plant.SetPositions(pc, q)
    # Hold the arm with exact gravity compensation: it stays at rest.
    tau_hold = -plant.CalcGravityGeneralizedForces(pc)
    diagram.get_input_port(0).FixValue(context, tau_hold)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.05)
    assert np.max(np.abs(plant.GetVelocities(pc))) < 1e-9
    sc = sensor.GetMyContextFromRoot(context)
    wrench = sensor.GetOutputPort("wrench_S").Eval(sc)
    assert np.max(np.abs(wrench[:3])) < 0.01
    assert sensor.GetOutputPort("force_magnitude").Eval(sc)[0] < 0.01
    # Without gravity removal the sensor would read the tool's 9.81 N weight.
    F = plant.get_reaction_forces_output_port().Eval(pc)[cell.ft_weld.index()]
    assert np.linalg.norm(F.translational()) == pytest.approx(9.81, rel=1e-6)


@pytest.mark.parametrize("delay, cutoff_hz", [(5, 20.0), (1, 0.5)])
def test_sensor_delay_and_lowpass(plate_stl, delay, cutoff_hz):
    """Transport delay shifts the reading by N samples; the low-pass follows
    y_k = y_{k-1} + a (x_k − y_{k-1}), a = 1 − exp(−2π f_c T)."""
    ideal, plant, ideal_sensor = build_press_rig(plate_stl, 10.0)
    delayed, _, delayed_sensor = build_press_rig(
        plate_stl, 10.0, sensor_config=FtSensorConfig(delay_steps=delay)
    )

    def trace(sim, sensor, n=60):
        root = sim.get_mutable_context()
        sc = sensor.GetMyContextFromRoot(root)
        out = []
        for k in range(n):
            sim.AdvanceTo(k * 1e-3)
            out.append(sensor.GetOutputPort("normal_force").Eval(sc)[0])
        return np.array(out)

    x = trace(ideal, ideal_sensor)
    y = trace(delayed, delayed_sensor)
    assert np.ptp(x[10:]) > 0.1, "the test needs a changing force"
    assert_allclose(y[delay + 1 :], x[1:-delay], atol=1e-9)
    # Before the delay line fills (and at t = 0, before the plant's first step) it reads 0.
    assert_allclose(y[: delay + 1], 0.0)

    fc = cutoff_hz
    filtered, _, filtered_sensor = build_press_rig(
        plate_stl, 10.0, sensor_config=FtSensorConfig(lowpass_cutoff_hz=fc)
    )
    z = trace(filtered, filtered_sensor)
    a = 1.0 - np.exp(-2 * np.pi * fc * 1e-3)
    # From the second sample on (the t = 0 event saw no sample yet).
    assert_allclose(z[2:], z[1:-1] + a * (x[2:] - z[1:-1]), atol=1e-9)
    assert np.abs(z - x).max() > 0.1, "the filter smooths"


def test_sensor_noise_is_seeded_gaussian(plate_stl):
    def run(seed):
        sim, _, sensor = build_press_rig(
            plate_stl, 10.0, sensor_config=FtSensorConfig(noise_force_std=0.2, seed=seed)
        )
        root = sim.get_mutable_context()
        sc = sensor.GetMyContextFromRoot(root)
        out = []
        for k in range(1, 400):
            sim.AdvanceTo(1.0 + k * 1e-3)
            out.append(sensor.GetOutputPort("wrench_S").Eval(sc)[:3])
        return np.array(out)

    a, b, c = run(1), run(1), run(2)
    assert_allclose(a, b)
    assert not np.allclose(a, c)
    # x and y are pure noise here (no tangential force): std close to 0.2 N, zero mean,
    # and each axis its own draw.
    assert np.std(a[:, 0]) == pytest.approx(0.2, rel=0.15)
    assert np.std(a[:, 1]) == pytest.approx(0.2, rel=0.15)
    assert abs(np.mean(a[:, 0])) < 4 * 0.2 / np.sqrt(len(a))
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.2


def test_sensor_torque_noise_is_zero_mean_gaussian_on_the_moment_only(plate_stl):
    def run(config):
        sim, _, sensor = build_press_rig(plate_stl, 10.0, sensor_config=config)
        sc = sensor.GetMyContextFromRoot(sim.get_mutable_context())
        out = []
        for k in range(1, 400):
            sim.AdvanceTo(1.0 + (k + 0.5) * 1e-3)  # mid-period: the sample of t_k = k ms
            out.append(sensor.GetOutputPort("wrench_S").Eval(sc).copy())
        return np.array(out)

    clean = run(None)
    config = FtSensorConfig(noise_torque_std=0.05, seed=3)
    noisy = run(config)
    noise = noisy - clean
    # a reading in (t_k, t_k+1) holds the draw of sample k: the update at t_k draws it
    sensor = build_press_rig(plate_stl, 10.0, sensor_config=config)[2]
    drawn = np.array([sensor.noise_at(1000 + k) for k in range(1, 400)])
    assert_allclose(noise[:, 3:], drawn[:, 3:], atol=1e-9)
    assert_allclose(drawn[:, :3], 0.0)
    assert_allclose(noise[:, :3], 0.0, atol=1e-9)  # the force channels are untouched
    for axis in range(3, 6):
        assert np.std(noise[:, axis]) == pytest.approx(0.05, rel=0.15)
        assert abs(np.mean(noise[:, axis])) < 4 * 0.05 / np.sqrt(len(noise))
    assert abs(np.corrcoef(noise[:, 3], noise[:, 4])[0, 1]) < 0.2  # independent axes


def test_sensor_noise_is_a_pure_function_of_the_seed_and_the_sample(plate_stl):
    """noise_at(k) draws a block of NOISE_BLOCK samples at a time: the same k gives the
    same draw whenever it is asked and in a new sensor; blocks do not repeat."""
    config = FtSensorConfig(noise_force_std=0.2, noise_torque_std=0.01, seed=7)
    sensor = build_press_rig(plate_stl, 10.0, sensor_config=config)[2]
    ks = [0, 5, NOISE_BLOCK - 1, NOISE_BLOCK, 3 * NOISE_BLOCK + 2]
    first = [sensor.noise_at(k).copy() for k in ks]
    again = [sensor.noise_at(k).copy() for k in reversed(ks)][::-1]
    other = build_press_rig(plate_stl, 10.0, sensor_config=config)[2]
    assert_allclose(again, first, rtol=0, atol=0)
    assert_allclose([other.noise_at(k) for k in ks], first, rtol=0, atol=0)
    block0 = np.array([sensor.noise_at(k) for k in range(NOISE_BLOCK)])
    block1 = np.array([sensor.noise_at(NOISE_BLOCK + k) for k in range(NOISE_BLOCK)])
    assert np.abs(block0 - block1).min() > 0.0  # the next block is a new draw
    for block in (block0, block1):
        assert_allclose(block.std(axis=0), [0.2] * 3 + [0.01] * 3, rtol=0.05)
    reseeded = build_press_rig(
        plate_stl, 10.0, sensor_config=FtSensorConfig(noise_force_std=0.2, seed=8)
    )[2]
    assert not np.allclose(reseeded.noise_at(5)[:3], first[1][:3])


@pytest.mark.parametrize(
    "field, value",
    [
        ("delay_steps", -1),
        ("delay_steps", 1.5),
        ("noise_force_std", -0.1),
        ("noise_torque_std", -0.1),
        ("lowpass_cutoff_hz", np.nan),
        ("period", 0.0),
        ("period", np.inf),
        ("seed", -1),
        ("seed", 1.5),
        ("seed", True),
    ],
)
def test_sensor_config_rejects_bad_values(field, value):
    with pytest.raises(AfpInputError, match=f"^ft_sensor.{field} = "):
        FtSensorConfig(**{field: value}).validate()


# ---- bad input -------------------------------------------------------------------------


def test_missing_part_file_is_named(tmp_path):
    missing = tmp_path / "nope.stl"
    with pytest.raises(AfpInputError, match=r"nope\.stl: file not found"):
        add_afp_cell(DiagramBuilder(), CellConfig(part=PartConfig(stl=str(missing))))


def test_not_a_mesh(tmp_path):
    bogus = tmp_path / "bogus.stl"
    bogus.write_bytes(b"this is not an STL file, just some text that is long enough" * 3)
    with pytest.raises(AfpInputError, match=r"bogus\.stl: (not an STL|corrupt)"):
        load_part_mesh(bogus)


def test_zero_faces(tmp_path):
    empty = tmp_path / "empty_solid.stl"
    empty.write_bytes(b"\0" * 80 + (0).to_bytes(4, "little"))
    with pytest.raises(AfpInputError, match=r"empty_solid\.stl: mesh has zero faces"):
        load_part_mesh(empty)


def test_non_finite_vertices(tmp_path):
    mesh = trimesh.creation.box((0.1, 0.1, 0.1))
    vertices = mesh.vertices.copy()
    vertices[3, 1] = np.nan
    path = tmp_path / "nan.stl"
    trimesh.Trimesh(vertices, mesh.faces, process=False).export(path)
    with pytest.raises(AfpInputError, match=r"nan\.stl: .*non-finite"):
        load_part_mesh(path)


def test_millimetre_mesh(tmp_path):
    mesh = trimesh.creation.box((300.0, 200.0, 20.0))  # a plate drawn in millimetres
    path = tmp_path / "plate_mm.stl"
    mesh.export(path)
    with pytest.raises(AfpInputError, match=r"plate_mm\.stl: .*millimetres"):
        load_part_mesh(path, units="m")
    for units in ("mm", "auto"):
        part = load_part_mesh(path, units=units)
        assert part.units == "mm"
        assert_allclose(sorted(part.mesh.extents), [0.02, 0.2, 0.3])


def test_bad_cell_config_is_named():
    with pytest.raises(AfpInputError, match="cell.roller.radius"):
        add_afp_cell(DiagramBuilder(), CellConfig(roller=RollerConfig(radius=-0.01)))
    with pytest.raises(AfpInputError, match="discrete_contact_approximation"):
        add_afp_cell(DiagramBuilder(), CellConfig(discrete_contact_approximation="magic"))
    with pytest.raises(AfpInputError, match="joint_damping"):
        add_afp_cell(DiagramBuilder(), CellConfig(joint_damping=[1.0, 2.0]))


def test_inertia_compensation_reads_zero_in_fast_free_motion():
    """Accelerating the arm in free air, the weight-only sensor reads the tool's inertia
    (several N); with tool-dynamics compensation it reads ~0."""
    builder = DiagramBuilder()
    cell = add_afp_cell(builder, CellConfig())
    plant = cell.plant
    sensors = {}
    for name, compensate in (("weight_only", False), ("dynamics", True)):
        s = builder.AddSystem(
            ForceTorqueSensor(
                plant,
                cell.ft_weld,
                cell.tool_mass,
                cell.p_SToolcm,
                FtSensorConfig(inertia_compensation=compensate),
                cell.M_SToolSo_S,
            )
        )
        connect_ft_sensor(builder, plant, s)
        sensors[name] = s
    builder.ExportInput(plant.get_actuation_input_port(), "tau")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    q = np.array([0.3, 0.6, -1.1, 0.4, 0.9, -0.5])
    plant.SetPositions(pc, q)
    tau = -plant.CalcGravityGeneralizedForces(pc) + np.array([30, -20, 20, 5, 8, 8])
    diagram.get_input_port(0).FixValue(context, tau)
    simulator = Simulator(diagram, context)
    worst = {name: np.zeros(2) for name in sensors}  # largest |F| (N) and |M| (N·m)
    for k in range(1, 200):
        simulator.AdvanceTo(k * 1e-3)
        for name, s in sensors.items():
            wrench = s.GetOutputPort("wrench_S").Eval(s.GetMyContextFromRoot(context))
            assert np.isfinite(wrench).all(), f"{name} at step {k}: {wrench}"
            size = [np.linalg.norm(wrench[:3]), np.linalg.norm(wrench[3:])]
            worst[name] = np.maximum(worst[name], size)
    assert np.max(np.abs(plant.GetVelocities(pc))) > 0.5, "the arm moves fast"
    assert worst["weight_only"][0] > 2.0 and worst["weight_only"][1] > 0.05
    # Measured 0.047 N: the plant's sampled accelerations and reaction forces agree to
    # within about 1 % of the inertial load, far below contact detection's 2 N.
    assert worst["dynamics"][0] < 0.1
    # The moment about So: the rotational Newton-Euler terms (I α + c × a + ω × I ω)
    # removed too, to the same ~2 % of the weight-only reading.
    assert worst["dynamics"][1] < 0.05 * worst["weight_only"][1]


def test_roller_compression_at_10N_matches_hertzian_line_contact_scale():
    """The calibrated compression is the roller model's: about (F / K)^(2/3) with
    K = (4/3) E w sqrt(2/r) for a cylinder's hydroelastic field (0.58 mm at 10 N); the
    discretized pressure field makes it deeper, never shallower or 2× deeper."""
    roller = RollerConfig()
    depth = roller_compression(roller, 10.0)
    K = 4 / 3 * roller.hydroelastic_modulus * roller.width * np.sqrt(2 / roller.radius)
    analytic = (10.0 / K) ** (2 / 3)
    assert analytic <= depth <= 1.5 * analytic
    assert roller_compression(roller, 20.0) > depth
