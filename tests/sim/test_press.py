"""The press demo (sim/press.py): the arm holds the roller on a part's surface point with
a feed-forward press force; at rest the contact force (ContactResults) and the F/T
reading are that force; where the point is, and what is refused."""

import numpy as np
import pytest

from afp_drake.cell.config import PartConfig
from afp_drake.cell.workpiece import PartPlacement
from afp_drake.errors import AfpInputError
from afp_drake.paths import shapes
from afp_drake.sim import press as pr

PLACED = PartPlacement([0.35, 0.0, 0.15], [0.0, 0.0, 0.0])


@pytest.fixture
def plate(tmp_path):
    return shapes.curved_sheet(tmp_path / "plate.stl", amplitude=0.0, size=(0.08, 0.05))


def test_the_middle_of_the_middle_course_is_pressed(plate):
    point = pr.part_press_point(PartConfig(stl=str(plate)), placement=PLACED)
    assert point.part.placement == PLACED
    np.testing.assert_allclose(point.n_W, [0.0, 0.0, 1.0], atol=1e-9)
    assert abs(point.t_W[2]) < 1e-9 and np.linalg.norm(point.t_W) == pytest.approx(1.0)
    assert point.p_WQ[2] == pytest.approx(0.15, abs=1e-9)  # the plate's top, as placed
    assert np.hypot(*(point.p_WQ[:2] - [0.35, 0.0])) < 0.012  # near the plate's middle
    assert point.where.startswith("pressing at course T0")
    assert ", its middle (s = 0.0" in point.where
    assert point.where.endswith("; placement from --placement")
    assert len(point.part_mesh.mesh.faces) > 0


def test_a_point_given_in_the_parts_frame_is_its_nearest_surface_point(plate):
    point = pr.part_press_point(
        PartConfig(stl=str(plate)), point_P=[0.01, -0.005, 0.01], placement=PLACED
    )
    np.testing.assert_allclose(point.p_WQ, [0.36, -0.005, 0.15], atol=1e-9)
    assert "the surface point [0.01, -0.005, 0.0] m (part frame) nearest --point" in point.where
    with pytest.raises(AfpInputError) as e:
        pr.part_press_point(PartConfig(stl=str(plate)), point_P=[0.0, 0.0, 0.05], placement=PLACED)
    assert str(e.value).startswith(
        "--point [0.0, 0.0, 0.05]: 0.05 m from the part's surface (nearest [0.0, 0.0, 0.0]); "
        "give a point on or near the part, in its frame in metres (the part's extents: "
    )
    within = pr.part_press_point(
        PartConfig(stl=str(plate)), point_P=[0.0, 0.0, 0.0199], placement=PLACED
    )
    assert within.p_WQ[2] == pytest.approx(0.15)


def test_a_point_off_the_layup_skin_is_refused(tmp_path):
    stl = shapes.cylinder_section(tmp_path / "c.stl", radius=0.03, size=(0.04, 0.05))
    with pytest.raises(AfpInputError) as e:
        pr.part_press_point(PartConfig(stl=str(stl)), point_P=[0.0, 0.03, -0.01], placement=PLACED)
    assert "more than 60° from the tool (which comes down along −z of the part)" in str(e.value)


def test_a_course_the_part_does_not_have_names_the_flag(plate):
    with pytest.raises(AfpInputError) as e:
        pr.part_press_point(PartConfig(stl=str(plate)), course="T99", placement=PLACED)
    assert str(e.value).startswith("--course: 'T99' is not a course of plate.stl")


def test_pressing_reaches_the_force_on_the_contact_and_the_sensor(plate):
    point = pr.part_press_point(PartConfig(stl=str(plate)), placement=PLACED)
    demo = pr.build_press_demo(
        point.part, point.p_WQ, point.n_W, point.t_W, 12.0, part_mesh=point.part_mesh
    )
    assert demo.press_force == 12.0 and demo.sensor is not None
    plant = demo.cell.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, demo.q_star)
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), demo.cell.contact_frame)
    np.testing.assert_allclose(X.translation(), point.p_WQ, atol=1e-6)
    np.testing.assert_allclose(X.rotation().matrix()[:, 2], -point.n_W, atol=1e-3)
    out = pr.run_press(demo, 1.0)
    F = np.asarray(out["contact_force_W_N"])
    assert out["contact_force_N"] == pytest.approx(np.linalg.norm(F))
    assert out["contact_force_N"] == pytest.approx(12.0, rel=pr.PRESS_FORCE_TOLERANCE)
    assert F[2] == pytest.approx(out["contact_force_N"], rel=0.01)  # the part pushes the tool up
    assert out["sensor_normal_force_N"] == pytest.approx(12.0, rel=0.05)
    assert out["sensor_force_magnitude_N"] >= out["sensor_normal_force_N"] - 1e-9
    assert out["realtime_factor"] == pytest.approx(1.0 / out["wall_time_s"])
    bare = pr.build_press_demo(
        point.part,
        point.p_WQ,
        point.n_W,
        point.t_W,
        12.0,
        with_sensor=False,
        part_mesh=point.part_mesh,
    )
    assert bare.sensor is None
    assert "sensor_normal_force_N" not in pr.run_press(bare, 0.05)


def test_an_unreachable_press_point_is_refused(plate):
    with pytest.raises(AfpInputError) as e:
        pr.build_press_demo(
            PartConfig(stl=str(plate), placement=PLACED),
            np.array([1.2, 0.0, 0.15]),
            np.array([0.0, 0.0, 1.0]),
            np.array([1.0, 0.0, 0.0]),
        )
    assert str(e.value) == (
        "press point [1.2, 0.0, 0.15] with normal [0.0, 0.0, 1.0] is not reachable with the "
        "tool along the normal"
    )


def test_the_pressed_point_is_the_middle_courses_middle_and_the_part_keeps_its_contact_mesh(plate):
    from afp_drake.sim.presets import preset
    from afp_drake.sim.scenario import part_courses

    point = pr.part_press_point(PartConfig(stl=str(plate)), placement=PLACED)
    config = preset("part")
    config.cell.part = point.part
    _, courses = part_courses(config)
    middle = courses[(len(courses) - 1) // 2]
    k = np.argmin(np.abs(middle.arc_length - middle.arc_length[-1] / 2))
    X = PLACED.X_WP()
    np.testing.assert_allclose(point.p_WQ, X.multiply(middle.positions[k]), atol=1e-12)
    np.testing.assert_allclose(point.t_W, X.rotation().multiply(middle.tangents[k]), atol=1e-12)
    assert point.where.startswith(f"pressing at course {middle.name}, its middle (s = ")
    assert point.part.collision_faces == preset("part").cell.part.collision_faces
    near = pr.part_press_point(
        PartConfig(stl=str(plate)), point_P=[0.01, -0.005, 0.001], placement=PLACED
    )
    mid_t = middle.tangents[len(middle.tangents) // 2]
    np.testing.assert_allclose(near.t_W, X.rotation().multiply(mid_t), atol=1e-12)


def test_a_searched_placement_is_described(plate):
    point = pr.part_press_point(PartConfig(stl=str(plate)))
    assert "; placement auto: p_WP = " in point.where
    assert not point.part.placement.auto


def test_the_refusals_of_a_point_word_for_word(plate, tmp_path):
    with pytest.raises(AfpInputError) as e:
        pr.part_press_point(
            PartConfig(stl=str(plate)), point_P=[0.0123456, 0.0, 0.0312345], placement=PLACED
        )
    assert str(e.value) == (
        "--point [0.0123456, 0.0, 0.0312345]: 0.0312 m from the part's surface (nearest "
        "[0.0123, 0.0, 0.0]); give a point on or near the part, in its frame in metres (the "
        "part's extents: [[-0.04, -0.025, -0.005], [0.04, 0.025, 0.0]] m)"  # 5 mm thick
    )
    stl = shapes.cylinder_section(tmp_path / "c.stl", radius=0.03, size=(0.04, 0.05))
    with pytest.raises(AfpInputError) as e:
        pr.part_press_point(PartConfig(stl=str(stl)), point_P=[0.0, 0.03, -0.01], placement=PLACED)
    text = str(e.value)
    assert text.startswith("--point [0.0, 0.03, -0.01]: the nearest surface point [")
    assert "(part frame) has the normal [" in text
    assert text.endswith(
        "more than 60° from the tool (which comes down along −z of the part); give a point "
        "near the layup skin"
    )


def test_the_defaults_press_with_10_N_on_a_soft_joint_loop(plate):
    point = pr.part_press_point(PartConfig(stl=str(plate)), placement=PLACED)
    demo = pr.build_press_demo(
        point.part, point.p_WQ, point.n_W, point.t_W, part_mesh=point.part_mesh
    )
    assert demo.press_force == 10.0
    from pydrake.systems.controllers import PidController

    (pd,) = [s for s in demo.diagram.GetSystems() if isinstance(s, PidController)]
    np.testing.assert_array_equal(pd.get_Kp_vector(), [30.0] * 6)
    np.testing.assert_array_equal(pd.get_Kd_vector(), [5.0] * 6)
    np.testing.assert_array_equal(pd.get_Ki_vector(), [0.0] * 6)
    out = pr.run_press(demo, 0.2)
    assert 0.0 < out["wall_time_s"] < 60.0


def test_the_contact_force_sums_every_contact_on_the_tool():
    """Two hydroelastic and two point contacts on a sphere: the sum of all four."""
    from types import SimpleNamespace

    from pydrake.geometry import (
        AddCompliantHydroelasticProperties,
        AddRigidHydroelasticProperties,
        Box,
        ProximityProperties,
        Sphere,
    )
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, ContactModel
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_contact_model(ContactModel.kHydroelasticWithFallback)
    soft = ProximityProperties()
    AddCompliantHydroelasticProperties(
        resolution_hint=0.004, hydroelastic_modulus=2e6, properties=soft
    )
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(1.0, 0.025))
    plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(0.025), "ball", soft)
    boxes = []
    for i, (centre, hydro) in enumerate(
        [
            ((0, 0, -0.034), True),
            ((-0.034, 0, 0), True),
            ((0.0345, 0, 0), False),
            ((0, 0.0345, 0), False),
        ]
    ):
        props = ProximityProperties()
        if hydro:
            AddRigidHydroelasticProperties(properties=props)
        body = plant.AddRigidBody(f"box{i}", SpatialInertia.SolidBoxWithMass(1.0, 0.02, 0.02, 0.02))
        plant.RegisterCollisionGeometry(
            body, RigidTransform(), Box(0.02, 0.02, 0.02), f"b{i}", props
        )
        boxes.append((body, centre))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    plant.SetFreeBodyPose(pc, ball, RigidTransform())
    for body, centre in boxes:
        plant.SetFreeBodyPose(pc, body, RigidTransform(centre))
    results = plant.get_contact_results_output_port().Eval(pc)
    assert results.num_hydroelastic_contacts() == 2 and results.num_point_pair_contacts() == 2
    expected = sum(
        np.asarray(results.hydroelastic_contact_info(i).F_Ac_W().translational()) for i in range(2)
    ) + sum(np.asarray(results.point_pair_contact_info(i).contact_force()) for i in range(2))
    got = pr.contact_force_W(SimpleNamespace(plant=plant), pc)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert np.abs(got).min() > 0.0
