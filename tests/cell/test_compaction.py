"""The pressure across the tow band from the hydroelastic contact surface: a known linear
field, and the roller pressed on a flat plate at rest."""

import numpy as np
import pytest
from pydrake.geometry import GeometryId

from afp_drake.cell.compaction import (
    CompactionProbe,
    band_profile,
    carries_force,
    sample_offsets,
    surface_triangles,
)
from afp_drake.cell.press_rig import build_slider_press, make_plate


def test_profile_of_a_known_linear_field():
    # a 40 × 20 mm rectangle in z = 0 (two triangles), p = 1e5 + 2e6 · y Pa
    v = np.array([[-0.02, -0.01, 0.0], [0.02, -0.01, 0.0], [0.02, 0.01, 0.0], [-0.02, 0.01, 0.0]])
    values = 1e5 + 2e6 * v[:, 1]
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    offsets = sample_offsets(0.010, 20)
    profile, force, centre = band_profile(v, values, tris, [0, 0, 1], [0, 1, 0], offsets)
    assert centre == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert profile == pytest.approx(1e5 + 2e6 * offsets, rel=1e-9)
    assert force == pytest.approx(1e5 * 0.04 * 0.02, rel=1e-9)  # ∫p dA: the y term is odd
    # a band wider than the surface: the points past its edges are not pressed
    wide = sample_offsets(0.030, 30)
    p_wide, _, _ = band_profile(v, values, tris, [0, 0, 1], [0, 1, 0], wide)
    assert (p_wide[np.abs(wide) > 0.01] == 0.0).all()
    assert (p_wide[np.abs(wide) < 0.0099] > 0.0).all()


@pytest.fixture(scope="module")
def press(tmp_path_factory):
    plate = make_plate(tmp_path_factory.mktemp("plate") / "plate.stl")
    rig = build_slider_press(plate, press_force=10.0)
    rig.simulator.AdvanceTo(2.0)
    pc = rig.plant.GetMyContextFromRoot(rig.simulator.get_context())
    results = rig.plant.get_contact_results_output_port().Eval(pc)
    assert results.num_hydroelastic_contacts() == 1
    return rig.plant, results


@pytest.fixture(scope="module")
def pressed(press):
    return press[1].hydroelastic_contact_info(0)


def test_pressure_integrates_to_the_contact_force_at_rest(pressed):
    vertices, values, tris, carried = surface_triangles(pressed.contact_surface())
    # the roller's axle is along the rig's y: across the band
    offsets = sample_offsets(0.010, 20)
    profile, force, centre = band_profile(
        vertices, values, tris, [0, 0, 1], [0, 1, 0], offsets, carried=carried
    )
    contact = abs(pressed.F_Ac_W().translational()[2])
    assert contact == pytest.approx(10.0, rel=0.02)
    # over the faces the discrete solver applies: the bar is 1 %; measured 0.02 %
    assert force == pytest.approx(contact, rel=1e-3)
    # the faces it leaves out (the roller's field not growing into it along their normal)
    # hold pressure but no force: counted, the integral is 1.4 % above the contact force
    assert 0 < (~carried).sum() < len(carried)
    _, every_face, _ = band_profile(vertices, values, tris, [0, 0, 1], [0, 1, 0], offsets)
    assert every_face > 1.01 * contact
    surface = pressed.contact_surface()
    for f in np.flatnonzero(~carries_force(surface)):
        assert surface.EvaluateGradE_M_W(f) @ surface.face_normal(f) < 1e-14
    # the band's 10 mm under the 30 mm roller's middle: pressed all across, evenly
    assert (profile > 0).all()
    assert profile.std() / profile.mean() < 0.05
    assert profile == pytest.approx(profile[::-1], rel=0.05)  # symmetric about the centre
    assert abs(centre[0]) < 1e-3 and abs(centre[1]) < 1e-3


def _profile(probe, results):
    """The probe's output on `results`, the band along y across a part facing +z."""
    context = probe.CreateDefaultContext()
    probe.GetInputPort("contact_results").FixValue(context, results)
    for name, value in (("normal_W", [0, 0, 1]), ("R_WT", np.eye(3).ravel()), ("p_WC", [0, 0, 0])):
        probe.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))
    return np.asarray(probe.GetOutputPort("profile").Eval(context))


def test_the_probe_gives_the_force_of_the_faces_that_carry_it(press):
    plant, results = press
    surface = results.hydroelastic_contact_info(0).contact_surface()
    out = _profile(CompactionProbe(plant, [surface.id_M()], [surface.id_N()], 0.010, 20), results)
    contact = abs(results.hydroelastic_contact_info(0).F_Ac_W().translational()[2])
    assert out[20] == pytest.approx(contact, rel=1e-3) and out[-1] == 1.0
    _, every_face, _ = band_profile(*surface_triangles(surface)[:3], [0, 0, 1], [0, 1, 0], [0.0])
    assert every_face > 1.01 * out[20]
    # by default a 10 mm band in 20 bins; a roller that is not in the contact: nothing
    np.testing.assert_array_equal(CompactionProbe(plant)._offsets, sample_offsets(0.010, 20))
    other = CompactionProbe(plant, [GeometryId.get_new_id()], [surface.id_N()], 0.010, 20)
    assert not _profile(other, results).any()


def test_the_band_is_centred_on_the_roller_mid_plane_not_the_pressure_centroid():
    # the part's edge at y = +10 mm: the surface ends there; the roller's middle is 8 mm
    # across, so the band (10 mm) reaches 3 mm past the edge, where nothing is pressed
    v = np.array([[-0.02, -0.01, 0.0], [0.02, -0.01, 0.0], [0.02, 0.01, 0.0], [-0.02, 0.01, 0.0]])
    values = np.full(4, 1e5)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    offsets = sample_offsets(0.010, 20)
    mid = [0.0, 0.008, -0.0005]  # C sits inside the part by the roller's compression
    profile, _, centre = band_profile(v, values, tris, [0, 0, 1], [0, 1, 0], offsets, mid)
    assert centre == pytest.approx([0.0, 0.008, 0.0], abs=1e-12)  # on the surface, moved across
    pressed = 0.008 + offsets <= 0.01
    assert (profile[pressed] == pytest.approx(1e5)) and (profile[~pressed] == 0.0).all()
    assert pressed.sum() == 14  # 7 mm of the 10 mm band on the part
    without, _, at = band_profile(v, values, tris, [0, 0, 1], [0, 1, 0], offsets)
    assert at[1] == pytest.approx(0.0, abs=1e-12) and (without > 0).all()
