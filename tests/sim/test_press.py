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
