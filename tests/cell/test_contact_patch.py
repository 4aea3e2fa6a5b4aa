"""The contact patch reduced from the plant's ContactResults: a compliant roller (sphere)
pressed on rigid plates placed around it, each contact's force and centroid read back
from the results themselves; the one-contact fast path against the general one; which
contacts count (roller–part only) and the sign of the force on the roller, whichever
body Drake names first."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from sphere_scene import R, add_sphere_and_plates

from afp_drake.cell.contact_patch import ContactPatch

DEPTH = 1e-3
P_WC = np.array([0.3, -0.2, 0.7])  # where the contact frame is said to be


def _cell(plates, roller_set="roller", part_set="plates", normal=(0.0, 0.0, 1.0)):
    """A sphere roller at the origin and rigid boxes at `plates` (centre, size) poses;
    the patch over the given geometry sets ("roller", "plates", "first", "" …)."""
    builder = DiagramBuilder()
    plant, roller_ids, plate_ids, place = add_sphere_and_plates(builder, plates)
    ids = {"roller": roller_ids, "plates": plate_ids}
    ids["first"] = ids["plates"][:1]
    ids["second"] = ids["plates"][1:2]
    ids[""] = []
    patch = builder.AddSystem(ContactPatch(plant, ids[roller_set], ids[part_set]))
    builder.Connect(plant.get_contact_results_output_port(), patch.GetInputPort("contact_results"))
    builder.Connect(
        builder.AddSystem(ConstantVectorSource(P_WC)).get_output_port(),
        patch.GetInputPort("p_WC"),
    )
    if normal is not None:
        builder.Connect(
            builder.AddSystem(ConstantVectorSource(np.asarray(normal))).get_output_port(),
            patch.GetInputPort("normal_W"),
        )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    place(pc)
    results = plant.get_contact_results_output_port().Eval(pc)
    pcx = patch.GetMyContextFromRoot(context)

    def port(name):
        return np.asarray(patch.GetOutputPort(name).Eval(pcx))

    return port, results, ids


BELOW = ((0.0, 0.0, -R + DEPTH - 0.01), (0.1, 0.1, 0.02))  # top face DEPTH into the roller


def _on_roller(results, ids):
    """Each roller contact's force on the roller and its surface's centroid."""
    roller = {int(g.get_value()) for g in ids["roller"]}
    out = []
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        s = info.contact_surface()
        sign = 1.0 if int(s.id_M().get_value()) in roller else -1.0
        out.append((sign * np.asarray(info.F_Ac_W().translational()), s.centroid(), s))
    return out


def test_one_plate_under_the_roller_pushes_it_up_at_the_patch_below_it():
    port, results, ids = _cell([BELOW])
    assert results.num_hydroelastic_contacts() == 1
    ((F, centroid, surface),) = _on_roller(results, ids)
    assert F[2] > 1.0 and abs(F[0]) < 1e-6 * F[2] and abs(F[1]) < 1e-6 * F[2]
    np.testing.assert_allclose(port("contact_force_W"), F, rtol=1e-12)
    assert port("contact_normal_force")[0] == pytest.approx(F[2], rel=1e-12)
    np.testing.assert_allclose(port("p_contact_W"), centroid, rtol=1e-12)
    assert abs(centroid[2] - (-R + DEPTH)) < 1e-9 and np.linalg.norm(centroid[:2]) < 1e-6
    a = np.pi * (R**2 - (R - DEPTH) ** 2)  # the cut circle's area
    assert port("contact_area")[0] == pytest.approx(surface.total_area(), rel=1e-12)
    assert port("contact_area")[0] == pytest.approx(a, rel=0.1)
    packed = port("patch")
    np.testing.assert_allclose(
        packed,
        np.r_[port("p_contact_W"), port("contact_area"), F, port("contact_normal_force")],
        rtol=1e-12,
    )


def test_the_normal_force_is_along_the_normal_given():
    tilted = np.array([0.0, 0.6, 0.8])
    port, results, ids = _cell([BELOW], normal=tilted)
    ((F, _, _),) = _on_roller(results, ids)
    assert port("contact_normal_force")[0] == pytest.approx(tilted @ F, rel=1e-12)
    assert port("patch")[7] == pytest.approx(tilted @ F, rel=1e-12)


def test_the_fast_path_is_the_general_one():
    fast, _, _ = _cell([BELOW])
    general, _, _ = _cell([BELOW], normal=None)  # own normal: the general path
    for name in ("patch", "p_contact_W", "contact_area", "contact_force_W"):
        np.testing.assert_allclose(fast(name), general(name), rtol=1e-12, atol=1e-15)
    assert general("contact_normal_force")[0] == pytest.approx(
        fast("contact_normal_force")[0], rel=1e-9
    )


def test_seen_from_the_plate_the_force_is_the_opposite():
    port, results, ids = _cell([BELOW], roller_set="plates", part_set="roller")
    ((F, _, _),) = _on_roller(results, ids)
    np.testing.assert_allclose(port("contact_force_W"), -F, rtol=1e-12)
    assert port("contact_normal_force")[0] == pytest.approx(-F[2], rel=1e-12)
    general, _, _ = _cell([BELOW], roller_set="plates", part_set="roller", normal=None)
    np.testing.assert_allclose(general("contact_force_W"), -F, rtol=1e-12)
    # the plate's own normal, from the surfaces, points into the "roller": −z here
    assert general("contact_normal_force")[0] == pytest.approx(F[2], rel=1e-9)


SIDES = [
    ((-R + DEPTH - 0.01, 0.0, 0.0), (0.02, 0.1, 0.1)),  # left face DEPTH into the roller
    ((R - 2 * DEPTH + 0.01, 0.0, 0.0), (0.02, 0.1, 0.1)),  # right, twice as deep
]


@pytest.mark.parametrize("normal", [None, (1.0, 0.0, 0.0)])
def test_two_contacts_give_the_force_weighted_centroid_and_the_summed_force(normal):
    port, results, ids = _cell(SIDES, normal=normal)
    contacts = _on_roller(results, ids)
    assert len(contacts) == 2
    F = sum(c[0] for c in contacts)
    w = [np.linalg.norm(c[0]) for c in contacts]
    assert w[1] > 1.5 * w[0]  # the deeper plate presses harder
    centroid = (w[0] * contacts[0][1] + w[1] * contacts[1][1]) / sum(w)
    np.testing.assert_allclose(port("contact_force_W"), F, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(port("p_contact_W"), centroid, rtol=1e-9, atol=1e-12)
    area = sum(c[2].total_area() for c in contacts)
    assert port("contact_area")[0] == pytest.approx(area, rel=1e-12)
    if normal is None:  # the area-weighted normal of two opposite faces: along the deeper
        areas = [c[2].total_area() for c in contacts]
        n = np.array([areas[0] - areas[1], 0.0, 0.0])  # the part's normals: +x and −x
        n /= np.linalg.norm(n)
        assert port("contact_normal_force")[0] == pytest.approx(n @ F, rel=1e-6)
    else:
        assert port("contact_normal_force")[0] == pytest.approx(F[0], rel=1e-9)


def test_only_roller_part_contacts_count():
    port, results, ids = _cell(SIDES, part_set="first")  # the second plate is not the part
    contacts = _on_roller(results, ids)
    first = [c for c in contacts if abs(c[1][0] + R) < 0.01][0]
    np.testing.assert_allclose(port("contact_force_W"), first[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(port("p_contact_W"), first[1], rtol=1e-9, atol=1e-12)
    assert port("contact_area")[0] == pytest.approx(first[2].total_area(), rel=1e-12)
    everything, _, _ = _cell(SIDES, roller_set="", part_set="")  # no sets: every contact
    assert everything("contact_area")[0] == pytest.approx(
        sum(c[2].total_area() for c in contacts), rel=1e-12
    )
    any_part, _, _ = _cell(SIDES, part_set="")  # the roller on anything
    np.testing.assert_allclose(
        any_part("contact_force_W"), sum(c[0] for c in contacts), rtol=1e-9, atol=1e-9
    )


@pytest.mark.parametrize("plates", [[BELOW], SIDES])
def test_a_contact_that_is_not_the_parts_is_left_out(plates):
    """The only contact (or both) between the roller and something else: nothing."""
    port, results, _ = _cell(plates, part_set="roller")  # roller–roller only: none are
    assert results.num_hydroelastic_contacts() == len(plates)
    np.testing.assert_array_equal(port("p_contact_W"), P_WC)
    np.testing.assert_array_equal(port("contact_force_W"), np.zeros(3))
    assert port("contact_area")[0] == 0.0 and port("contact_normal_force")[0] == 0.0


@pytest.mark.parametrize("normal", [None, (0.0, 0.0, 1.0)])
def test_out_of_contact_the_patch_is_the_contact_frame(normal):
    far = ((0.0, 0.0, -R - 0.05), (0.1, 0.1, 0.02))
    port, results, _ = _cell([far], normal=normal)
    assert results.num_hydroelastic_contacts() == 0
    np.testing.assert_array_equal(port("p_contact_W"), P_WC)
    np.testing.assert_array_equal(port("patch"), np.r_[P_WC, np.zeros(5)])


def _side(angle, depth=DEPTH, name_size=(0.02, 0.1, 0.1)):
    """A plate whose face touches the roller from the side, along (cos, sin, 0) of
    `angle` outwards, `depth` into it."""
    d = np.array([np.cos(angle), np.sin(angle), 0.0])
    return (tuple((R - depth + 0.01) * d), name_size, angle)


def test_a_plate_at_an_angle_gives_the_normal_force_along_the_normal_given():
    plate = _side(np.radians(210.0))  # pushes the roller towards +x, +y
    normal = np.array([-np.cos(np.radians(210.0)), -np.sin(np.radians(210.0)), 0.0])
    port, results, ids = _cell([plate], normal=normal)
    ((F, centroid, _),) = _on_roller(results, ids)
    assert F[0] > 0.5 and F[1] > 0.2  # along x and y
    assert port("contact_normal_force")[0] == pytest.approx(normal @ F, rel=1e-12)
    assert port("contact_normal_force")[0] == pytest.approx(np.linalg.norm(F), rel=1e-6)
    general, _, _ = _cell([plate], normal=None)
    assert general("contact_normal_force")[0] == pytest.approx(np.linalg.norm(F), rel=1e-6)


def test_two_faces_at_right_angles_give_the_area_weighted_normal():
    plates = [BELOW, _side(np.pi, depth=2 * DEPTH)]  # under it and to its −x side
    port, results, ids = _cell(plates, normal=None)
    contacts = _on_roller(results, ids)
    F = sum(c[0] for c in contacts)
    n = sum(
        c[2].area(k) * (-c[2].face_normal(k) if _roller_is_n(c[2], ids) else c[2].face_normal(k))
        for c in contacts
        for k in range(c[2].num_faces())
    )
    n /= np.linalg.norm(n)
    assert abs(n[0]) > 0.3 and abs(n[2]) > 0.3  # both faces count
    assert port("contact_normal_force")[0] == pytest.approx(n @ F, rel=1e-9)


def _roller_is_n(surface, ids):
    return int(surface.id_N().get_value()) in {int(g.get_value()) for g in ids["roller"]}


@pytest.mark.parametrize("keep", ["first", "second"])
def test_a_contact_left_out_does_not_end_the_sum(keep):
    port, results, ids = _cell(SIDES, part_set=keep)
    kept = {int(g.get_value()) for g in ids[keep]}
    (F, centroid, surface) = next(
        c
        for c in _on_roller(results, ids)
        if {int(c[2].id_M().get_value()), int(c[2].id_N().get_value())} & kept
    )
    np.testing.assert_allclose(port("contact_force_W"), F, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(port("p_contact_W"), centroid, rtol=1e-9, atol=1e-12)


def test_with_the_roles_swapped_only_the_named_pairs_count():
    """The plates named as the "roller" and the first as the "part": no pair is both."""
    port, results, _ = _cell(SIDES, roller_set="plates", part_set="first")
    assert results.num_hydroelastic_contacts() == 2
    np.testing.assert_array_equal(port("p_contact_W"), P_WC)
    assert port("contact_area")[0] == 0.0


def test_without_sets_every_contact_counts_once_as_it_is():
    port, results, ids = _cell(SIDES, roller_set="", part_set="")
    F_M = sum(
        np.asarray(results.hydroelastic_contact_info(i).F_Ac_W().translational())
        for i in range(results.num_hydroelastic_contacts())
    )
    np.testing.assert_allclose(port("contact_force_W"), F_M, rtol=1e-9, atol=1e-12)


def test_a_light_touch_is_weighted_by_its_force():
    """Two touches under a newton each: the centroid is still force-weighted."""
    light = [
        ((-R + 1e-4 - 0.01, 0.0, 0.0), (0.02, 0.1, 0.1)),
        ((R - 2e-4 + 0.01, 0.0, 0.0), (0.02, 0.1, 0.1)),
    ]
    port, results, ids = _cell(light, normal=(1.0, 0.0, 0.0))
    contacts = _on_roller(results, ids)
    w = [np.linalg.norm(c[0]) for c in contacts]
    assert max(w) < 1.0 and min(w) > 0.0
    centroid = (w[0] * contacts[0][1] + w[1] * contacts[1][1]) / sum(w)
    np.testing.assert_allclose(port("p_contact_W"), centroid, rtol=1e-9, atol=1e-12)
    one, results, ids = _cell(light[:1], normal=None)
    ((F, c, _),) = _on_roller(results, ids)
    np.testing.assert_allclose(one("p_contact_W"), c, rtol=1e-12)  # not p_WC
