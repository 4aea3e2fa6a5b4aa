"""The clearance of the arm's spheres to a part: each primitive's sphere cover encloses it
(checked on its surface), the spheres-to-points distance in closed form, the part's surface
points dense enough, and the links' spheres against Drake's own signed distance."""

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import cKDTree

from afp_drake.cell.config import CellConfig
from afp_drake.cell.plant import add_afp_cell
from afp_drake.paths.mesh_io import PartMesh
from afp_drake.planning import clearance as cl


def _covered(points, centres, radii):
    """Every point inside at least one sphere."""
    d = np.linalg.norm(points[:, None, :] - np.asarray(centres)[None], axis=2)
    return (d <= np.asarray(radii)[None] + 1e-12).any(axis=1).all()


def test_a_sphere_covers_itself():
    c, r = cl._cover(Sphere(0.03))
    assert_allclose(c, [[0, 0, 0]])
    assert r == [0.03]


@pytest.mark.parametrize(
    "radius, length, count", [(0.05, 0.3, 7), (0.05, 0.05, 2), (0.05, 0.01, 2)]
)
def test_a_cylinder_is_covered_along_its_axis(radius, length, count):
    c, r = cl._cover(Cylinder(radius, length))
    assert len(c) == len(r) == count  # ceil(h / r) + 1, at least 2
    c = np.array(c)
    assert_allclose(c[:, :2], 0.0)
    assert_allclose(c[[0, -1], 2], [-length / 2, length / 2])
    half = length / (count - 1) / 2
    assert_allclose(r, np.hypot(radius, half))  # tight: the rim between two centres
    # its surface: rims, caps and the side at many heights, all inside
    a = np.linspace(0, 2 * np.pi, 60)
    z = np.linspace(-length / 2, length / 2, 41)
    side = np.array([[radius * np.cos(t), radius * np.sin(t), zi] for t in a for zi in z])
    assert _covered(side, c, r)
    # and not much more: a point 1 % beyond the largest radius off the middle is outside
    assert not _covered(np.array([[0.0, 0.0, 0.0]]) + [1.01 * r[0], 0, 0], c, r)


def test_a_box_is_covered_by_its_circumscribed_sphere():
    c, r = cl._cover(Box(0.1, 0.2, 0.4))
    assert_allclose(c, [[0, 0, 0]])
    assert r[0] == pytest.approx(np.sqrt(0.01 + 0.04 + 0.16) / 2)
    corners = np.array([[x, y, z] for x in (-0.05, 0.05) for y in (-0.1, 0.1) for z in (-0.2, 0.2)])
    assert _covered(corners, c, r)


def test_other_shapes_are_refused():
    with pytest.raises(TypeError, match="no sphere cover for Capsule"):
        cl._cover(Capsule(0.1, 0.2))


def test_sphere_clearance_in_closed_form():
    tree = cKDTree(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    centres = np.array([[0.0, 0.0, 0.03], [1.0, 0.02, 0.0]])
    radii = np.array([0.01, 0.015])
    # 0.03 − 0.01 = 0.02 and 0.02 − 0.015 = 0.005: the least
    assert cl.sphere_clearance(tree, centres, radii) == pytest.approx(0.005)
    # penetration is negative
    assert cl.sphere_clearance(tree, centres, np.array([0.01, 0.03])) == pytest.approx(-0.01)
    # far spheres read as the comfortable clearance, not their distance
    far = np.array([[0.0, 0.0, 5.0]])
    assert cl.sphere_clearance(tree, far, np.array([0.01])) == pytest.approx(cl.GOOD_CLEARANCE_M)
    # a sphere just inside the bound: its own distance
    near = np.array([[0.0, 0.0, 0.01 + 0.03]])
    assert cl.sphere_clearance(tree, near, np.array([0.01])) == pytest.approx(0.03)


def test_part_points_cover_the_surface_at_the_spacing():
    box = trimesh.creation.box((0.3, 0.2, 0.1))
    part = PartMesh(mesh=box, path=None, units="m")
    pts = cl.part_points(part, spacing=0.005)
    # every point on the surface
    d = np.abs(trimesh.proximity.signed_distance(box, pts))
    assert d.max() < 1e-9
    # no place on the surface farther than a spacing from a point (sampled densely)
    probe, _ = trimesh.sample.sample_surface_even(box, 4000, seed=3)
    gap, _ = cKDTree(pts).query(probe)
    assert gap.max() < 0.005
    # one point per millimetre cell: no two points closer than the cell's diagonal allows
    assert len(np.unique(np.round(pts / 1e-3), axis=0)) == len(pts)
    # the vertices themselves are kept
    assert cKDTree(pts).query(box.vertices)[0].max() < 1e-12
    coarse = cl.part_points(part, spacing=1.0)  # 1 subdivision: the vertices and centroids
    assert len(coarse) == 8


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def cell():
    return add_afp_cell(DiagramBuilder(), CellConfig())


def test_link_spheres_enclose_each_body_and_mark_the_roller(cell):
    spheres = cl.link_spheres(cell)
    names = [body.name() for body, *_ in spheres]
    assert len(names) == len(set(names))  # one entry per body
    rollers = [(body.name(), int(roller.sum())) for body, _, _, roller in spheres if roller.any()]
    assert len(rollers) == 1 and rollers[0][1] >= 2  # the roller's cylinder, along its axis
    for _, centres, radii, roller in spheres:
        assert centres.shape == (len(radii), 3) and roller.shape == radii.shape
        assert (radii > 0).all()
    without = cl._link_spheres(cell)
    assert sum(len(r) for _, _, r in without) == sum(len(r) - m.sum() for _, _, r, m in spheres)
    assert all(len(r) for _, _, r in without)


def test_fast_ik_clearance_by_brute_force(cell):
    # a patch of points 5 cm under the roller at a known pose: the clearance is the least
    # distance of the spheres (placed by Drake's own point kinematics) to the points,
    # brute force, capped at the comfortable clearance
    ik = cl.FastIk(cell)
    q = np.array([0.0, 0.5, 1.5, 0.0, 1.0, 0.0])
    plant = cell.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    p_C = plant.CalcRelativeTransform(ctx, plant.world_frame(), cell.contact_frame).translation()
    g = np.linspace(-0.1, 0.1, 41)
    patch = np.array([[p_C[0] + x, p_C[1] + y, p_C[2] - 0.05] for x in g for y in g])

    def expected(points):
        best = np.inf
        for body, c_B, r in cl._link_spheres(cell):
            c_W = plant.CalcPointsPositions(ctx, body.body_frame(), c_B.T, plant.world_frame()).T
            d = np.linalg.norm(c_W[:, None, :] - points[None], axis=2).min(axis=1) - r
            best = min(best, d.min())
        return min(best, cl.GOOD_CLEARANCE_M)

    c = ik.clearance(q, cKDTree(patch), RigidTransform())
    assert c == pytest.approx(expected(patch), abs=1e-12)
    assert 0.0 < c < cl.GOOD_CLEARANCE_M  # the head, not the roller (left out), is nearest
    near = patch + [0, 0, 0.03]  # 2 cm under the roller: the head is nearer still
    assert ik.clearance(q, cKDTree(near), RigidTransform()) == pytest.approx(expected(near))
    far = patch + [0, 0, -1.0]
    assert ik.clearance(q, cKDTree(far), RigidTransform()) == pytest.approx(cl.GOOD_CLEARANCE_M)
    # the points in a part frame P: X_PW takes the spheres into it
    X_PW = RigidTransform([0.3, -0.2, 0.1])
    moved = ik.clearance(q, cKDTree(patch + [0.3, -0.2, 0.1]), X_PW)
    assert moved == pytest.approx(c, abs=1e-12)


def _cells(points):
    """The points' millimetre cells, deduplicated by rows (an independent dedupe)."""
    return np.unique(np.round(points / 1e-3).astype(np.int64), axis=0)


def test_part_points_of_a_square_are_its_lattice():
    # a 10 mm square in two triangles: diagonals 14.1 mm, so 3 subdivisions at the default
    # 5 mm: the 4 × 4 lattice of thirds
    v = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.01, 0.01, 0], [0.0, 0.01, 0]])
    square = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
    pts = cl.part_points(PartMesh(mesh=square, path=None, units="m"))
    third = 0.01 / 3
    lattice = np.array([[i * third, j * third, 0.0] for i in range(4) for j in range(4)])
    assert len(pts) == 16
    assert cKDTree(lattice).query(pts)[0].max() < 1e-12


def test_part_points_keep_one_point_per_millimetre_cell():
    box = trimesh.creation.box((0.03, 0.02, 0.01))
    box.apply_translation([0.2, -0.1, 0.05])  # away from the origin, all octants' signs
    pts = cl.part_points(PartMesh(mesh=box, path=None, units="m"), spacing=0.002)
    # as many points as distinct cells, found by a row-wise dedupe of all the candidates
    assert len(pts) == len(_cells(pts))
    tri = np.asarray(box.vertices)[np.asarray(box.faces)]
    edge = np.max(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2), axis=1)
    candidates = [box.vertices]
    for t, e in zip(tri, edge, strict=True):
        n = int(max(1, np.ceil(e / 0.002)))
        w = np.array(
            [(i / n, j / n, 1 - (i + j) / n) for i in range(n + 1) for j in range(n + 1 - i)]
        )
        candidates.append(w @ t)
    assert len(pts) == len(_cells(np.concatenate(candidates)))


def test_every_geometry_of_a_body_gets_its_spheres(cell):
    inspector = cell.scene_graph.model_inspector()
    plant = cell.plant
    for body, centres, radii, roller in cl.link_spheres(cell):
        ids = plant.GetCollisionGeometriesForBody(body)
        expected = sum(len(cl._cover(inspector.GetShape(g))[1]) for g in ids)
        assert len(radii) == len(centres) == len(roller) == expected, body.name()
        n_roller = sum(
            len(cl._cover(inspector.GetShape(g))[1])
            for g in ids
            if "roller" in inspector.GetName(g)
        )
        assert int(roller.sum()) == n_roller


def test_a_body_of_several_geometries_gets_the_spheres_of_each():
    from types import SimpleNamespace

    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
    from pydrake.multibody.tree import SpatialInertia

    plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.001)
    arm = plant.AddModelInstance("arm")
    body = plant.AddRigidBody("link", arm, SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    friction = CoulombFriction(0.5, 0.5)
    plant.RegisterCollisionGeometry(body, RigidTransform([0, 0, 0.0]), Sphere(0.02), "a", friction)
    plant.RegisterCollisionGeometry(
        body, RigidTransform([0.1, 0, 0]), Box(0.1, 0.1, 0.1), "b", friction
    )
    plant.RegisterCollisionGeometry(
        body, RigidTransform([0, 0.2, 0]), Cylinder(0.05, 0.3), "roller", friction
    )
    plant.Finalize()
    cell = SimpleNamespace(plant=plant, scene_graph=scene_graph, arm=arm, head=None)
    [(got, centres, radii, roller)] = cl.link_spheres(cell)
    assert got.name() == "link"
    assert len(radii) == 1 + 1 + 7 and list(roller) == [False, False] + [True] * 7
    assert_allclose(centres[:2], [[0, 0, 0], [0.1, 0, 0]])
    assert_allclose(radii[:2], [0.02, np.sqrt(3) * 0.05])
    assert_allclose(centres[2:, 1], 0.2)  # the cylinder's, placed by its pose
    [(_, kept, kept_radii)] = cl._link_spheres(cell)
    assert_allclose(kept, centres[:2])
    assert_allclose(kept_radii, radii[:2])


def test_fast_ik_keeps_its_joint_margin(cell):
    assert cl.FastIk(cell).margin == cl.JOINT_LIMIT_MARGIN
    assert cl.FastIk(cell, margin=0.1).margin == 0.1
