"""The press rig (cell/press_rig.py): the head on a slider pressing a flat plate with a
known force; at rest the contact force (ContactResults) is the press force, the roller's
compression and its patch are measured on it."""

import numpy as np
import pytest
import trimesh

from afp_drake.cell import press_rig as pr
from afp_drake.cell.config import RollerConfig
from afp_drake.cell.roller_model import RollerCompression


@pytest.fixture
def plate(tmp_path):
    return pr.make_plate(tmp_path / "plate.stl")


def test_the_plate_has_its_top_face_at_z_0(tmp_path):
    path = pr.make_plate(tmp_path / "p.stl", size=(0.2, 0.1, 0.04))
    assert path == tmp_path / "p.stl"
    mesh = trimesh.load(path)
    np.testing.assert_allclose(mesh.bounds, [[-0.1, -0.05, -0.04], [0.1, 0.05, 0.0]], atol=1e-12)
    default = trimesh.load(pr.make_plate(tmp_path / "d.stl"))
    np.testing.assert_allclose(default.bounds, [[-0.15, -0.15, -0.02], [0.15, 0.15, 0.0]])


def _contact_force(rig):
    pc = rig.plant.GetMyContextFromRoot(rig.simulator.get_context())
    results = rig.plant.get_contact_results_output_port().Eval(pc)
    return sum(
        (
            results.hydroelastic_contact_info(i).F_Ac_W().translational()
            for i in range(results.num_hydroelastic_contacts())
        ),
        np.zeros(3),
    )


def _z_C(rig):
    pc = rig.plant.GetMyContextFromRoot(rig.simulator.get_context())
    X = rig.plant.CalcRelativeTransform(pc, rig.plant.world_frame(), rig.contact_frame)
    return X.translation()[2], X.rotation().matrix()


@pytest.mark.parametrize("force", [4.0, 15.0])
def test_at_rest_the_contact_force_is_the_press_force(plate, force):
    rig = pr.build_slider_press(plate, force)
    z0, R = _z_C(rig)
    assert z0 == pytest.approx(0.0, abs=1e-12)  # it starts with C on the plate's surface
    np.testing.assert_allclose(R[:, 2], [0.0, 0.0, -1.0], atol=1e-12)  # the tool axis down
    assert rig.slider.name() == "slider"
    rig.simulator.AdvanceTo(1.0)
    assert abs(_contact_force(rig)[2]) == pytest.approx(force, rel=0.01)
    sc = rig.sensor.GetMyContextFromRoot(rig.simulator.get_context())
    assert rig.sensor.GetOutputPort("normal_force").Eval(sc)[0] == pytest.approx(force, rel=0.02)
    z, _ = _z_C(rig)
    # as deep as the roller's static hydroelastic query puts it at that force
    # (within 1 %: the rig is still settling at 1 s, most at the larger force)
    assert -z == pytest.approx(RollerCompression(RollerConfig()).depth(force), rel=0.01)


def test_the_compression_grows_with_the_force_and_with_a_softer_roller():
    pr._compression.cache_clear()  # measured here, not remembered from another test
    roller = RollerConfig()
    d10 = pr.roller_compression(roller, 10.0)
    assert 3e-4 < d10 < 1.5e-3
    assert pr.roller_compression(roller, 20.0) > 1.3 * d10
    soft = RollerConfig(hydroelastic_modulus=roller.hydroelastic_modulus / 2)
    assert pr.roller_compression(soft, 10.0) > 1.3 * d10
    # same geometry: the hydroelastic force is linear in the modulus, so half the modulus
    # at half the force sinks as deep
    assert pr.roller_compression(soft, 5.0) == pytest.approx(d10, rel=0.02)


def test_the_pressed_patch_is_the_plates_cut_through_the_roller():
    roller = RollerConfig()
    patch = pr.pressed_patch(roller, 10.0, samples=41)
    assert patch.force == pytest.approx(10.0, rel=0.01)
    assert patch.delta == pytest.approx(RollerCompression(roller).depth(10.0), abs=5e-6)
    assert patch.contact_width == pytest.approx(roller.width, rel=1e-6)
    # Drake tessellates the Ø50 mm roller at its 10 mm resolution hint as a 16-gon, a
    # vertex lowest: the plate cuts it in a chord of 2δ / tan(π/16), not the circle's
    chord = 2 * patch.delta / np.tan(np.pi / 16)
    assert patch.contact_length == pytest.approx(chord, rel=0.02)
    area = patch.contact_length * patch.contact_width
    assert patch.mean_pressure == pytest.approx(patch.force / area, rel=0.3)
    assert patch.peak_pressure > patch.mean_pressure
    assert patch.x_profile.shape == patch.p_profile.shape == (41,)
    np.testing.assert_allclose(
        patch.x_profile[[0, -1]], [-0.6 * patch.contact_length, 0.6 * patch.contact_length]
    )
    p = patch.p_profile
    assert p[0] == 0.0 and p[-1] == 0.0  # beyond the patch
    assert np.argmax(p) in (19, 20, 21)  # highest under the axle
    assert p.max() == pytest.approx(patch.peak_pressure, rel=0.1)
    np.testing.assert_allclose(p, p[::-1], rtol=0.05, atol=0.02 * p.max())
