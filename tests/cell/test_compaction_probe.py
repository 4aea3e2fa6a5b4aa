"""The compaction probe as a system (cell/compaction.py, CompactionProbe): a sphere roller
pressed on rigid plates; its output is the band profile of the roller–part contact
surfaces as the plant reports them, its lateral the task frame's y_T read row-major, the
surfaces of several contacts joined, other contacts left out, zeros out of contact."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from sphere_scene import R, add_sphere_and_plates

from afp_drake.cell.compaction import (
    CompactionProbe,
    band_profile,
    profile_size,
    sample_offsets,
    surface_triangles,
)
from afp_drake.errors import AfpInputError

#: A task frame whose rows differ from its columns: y_T (the second column) is −x_W.
R_WT = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
NORMAL = np.array([0.0, 0.0, 1.0])
P_WC = np.array([0.001, 0.002, -0.024])


def _probe(plates, part="plates", band_width=0.010, bins=12):
    builder = DiagramBuilder()
    plant, roller, ids, place = add_sphere_and_plates(builder, plates)
    sets = {"plates": ids, "first": ids[:1], "second": ids[1:2], "none": []}
    probe = builder.AddSystem(CompactionProbe(plant, roller, sets[part], band_width, bins))
    builder.Connect(plant.get_contact_results_output_port(), probe.GetInputPort("contact_results"))
    for name, value in (("normal_W", NORMAL), ("R_WT", R_WT.reshape(-1)), ("p_WC", P_WC)):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), probe.GetInputPort(name))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    place(pc)
    results = plant.get_contact_results_output_port().Eval(pc)
    out = probe.GetOutputPort("profile").Eval(probe.GetMyContextFromRoot(context))
    return np.asarray(out), results, set(int(g.get_value()) for g in ids), probe


BELOW = ((0.0, 0.0, -R + 0.001 - 0.01), (0.1, 0.1, 0.02))
SIDE = ((0.0, -R + 0.001 - 0.01, 0.0), (0.1, 0.02, 0.1))


def _expected(results, keep, bins=12, band_width=0.010):
    meshes = []
    for i in range(results.num_hydroelastic_contacts()):
        s = results.hydroelastic_contact_info(i).contact_surface()
        if {int(s.id_M().get_value()), int(s.id_N().get_value())} & keep:
            meshes.append(surface_triangles(s))
    v = np.vstack([m[0] for m in meshes])
    offsets = np.cumsum([0] + [len(m[0]) for m in meshes[:-1]])
    t = np.vstack([m[2] + o for m, o in zip(meshes, offsets, strict=True)])
    p = np.concatenate([m[1] for m in meshes])
    carried = np.concatenate([m[3] for m in meshes])
    lateral = R_WT[:, 1]
    offsets = sample_offsets(band_width, bins)
    return band_profile(v, p, t, NORMAL, lateral, offsets, P_WC, carried)


def test_one_contact_gives_its_surfaces_band_profile():
    out, results, ids, _ = _probe([BELOW])
    profile, force, centre = _expected(results, ids)
    assert out.shape == (profile_size(12),) == (17,)
    np.testing.assert_allclose(out[:12], profile, rtol=1e-12)
    assert out[12] == pytest.approx(force, rel=1e-12) and force > 0.5
    np.testing.assert_allclose(out[13:16], centre, atol=1e-15)
    assert out[16] == 1.0
    assert np.all(out[:12] > 0)  # the 10 mm band across the middle of a 14 mm patch
    # y_T is −x_W: the band lies along x, centred where C's mid-plane puts it
    assert centre[0] == pytest.approx(P_WC[0], abs=1e-12)


def test_two_contacts_are_joined_and_a_contact_not_the_parts_is_left_out():
    both, results, ids, _ = _probe([BELOW, SIDE])
    assert results.num_hydroelastic_contacts() == 2
    profile, force, _ = _expected(results, ids)
    np.testing.assert_allclose(both[:12], profile, rtol=1e-12)
    assert both[12] == pytest.approx(force, rel=1e-12)
    first, results, ids, _ = _probe([BELOW, SIDE], part="first")
    only = {min(ids)}
    profile, force, _ = _expected(results, only)
    np.testing.assert_allclose(first[:12], profile, rtol=1e-12)
    assert first[12] == pytest.approx(force, rel=1e-12)
    assert first[12] < both[12]
    anything, _, _, _ = _probe([BELOW, SIDE], part="none")  # no part set: every contact
    np.testing.assert_allclose(anything, both, rtol=1e-12)


def test_out_of_contact_everything_is_zero():
    far = ((0.0, 0.0, -R - 0.05), (0.1, 0.1, 0.02))
    out, results, _, _ = _probe([far])
    assert results.num_hydroelastic_contacts() == 0
    np.testing.assert_array_equal(out, np.zeros(17))
    other, results, _, _ = _probe([BELOW, far], part="second")  # touching, not the part
    assert results.num_hydroelastic_contacts() == 1
    np.testing.assert_array_equal(other, np.zeros(17))


def test_the_band_and_its_bins():
    out, results, ids, probe = _probe([BELOW], band_width=0.004, bins=5)
    np.testing.assert_allclose(probe._offsets, sample_offsets(0.004, 5))
    profile, _, _ = _expected(results, ids, bins=5, band_width=0.004)
    np.testing.assert_allclose(out[:5], profile, rtol=1e-12)
    assert out.shape == (10,)
    for bad, words in (
        (0.0, "band_width = 0.0 m must be in (0, 0.2]"),
        (0.21, "band_width = 0.21 m must be in (0, 0.2]"),
        (float("nan"), "band_width = nan m"),
    ):
        with pytest.raises(AfpInputError) as e:
            _probe([BELOW], band_width=bad)
        assert str(e.value).startswith("CompactionProbe: " + words)
    for bad in (1, 201, 5.0):
        with pytest.raises(AfpInputError) as e:
            _probe([BELOW], bins=bad)
        assert str(e.value) == f"CompactionProbe: bins = {bad!r} must be an integer in [2, 200]"
    _probe([BELOW], band_width=0.2, bins=2)
    _probe([BELOW], bins=200)
