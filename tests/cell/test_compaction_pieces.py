"""The compaction probe's geometry (cell/compaction.py) on made-up surfaces: the band's
centre, the profile with a normal and a lateral not of unit length or not square to each
other, an off-centre patch, a sliver triangle, the band's edges on a triangle's edges; a
contact surface from SceneGraph in both of Drake's representations giving the same
triangles' area and force."""

import numpy as np
import pytest
from matplotlib.tri import LinearTriInterpolator, Triangulation
from pydrake.geometry import (
    AddRigidHydroelasticProperties,
    Box,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    HydroelasticContactRepresentation,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw

from afp_drake.cell.compaction import (
    GRADIENT_EPS,
    _joined,
    band_centre,
    band_profile,
    carries_force,
    sample_offsets,
    surface_triangles,
)
from afp_drake.cell.config import RollerConfig
from afp_drake.cell.plant import roller_contact_properties


def test_the_band_centre_moves_the_centroid_across_to_the_mid_plane():
    np.testing.assert_allclose(band_centre([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0, 1, 0]), [1, 5, 3])
    rows = band_centre([[1, 2, 3], [0, 0, 0]], [[4, 5, 6], [1, 1, 1]], [[0, 1, 0], [1, 0, 0]])
    np.testing.assert_allclose(rows, [[1, 5, 3], [1, 0, 0]])
    tilted = band_centre([0.0, 0.0, 0.0], [3.0, 4.0, 9.0], [0.6, 0.8, 0.0])
    np.testing.assert_allclose(tilted, [3.0, 4.0, 0.0])


SQUARE = np.array([[-0.02, -0.01, 0.0], [0.02, -0.01, 0.0], [0.02, 0.01, 0.0], [-0.02, 0.01, 0.0]])
TRIS = np.array([[0, 1, 2], [0, 2, 3]])


def test_the_directions_need_not_be_unit_or_square():
    values = 1e5 + 2e6 * SQUARE[:, 1]
    offsets = sample_offsets(0.010, 20)
    ref, f_ref, c_ref = band_profile(SQUARE, values, TRIS, [0, 0, 1], [0, 1, 0], offsets)
    scaled, f, c = band_profile(SQUARE, values, TRIS, [0, 0, 3.0], [0, 2.5, 0.7], offsets)
    np.testing.assert_allclose(scaled, ref, rtol=1e-12)
    assert f == pytest.approx(f_ref, rel=1e-12)
    np.testing.assert_allclose(c, c_ref, atol=1e-15)
    flipped, f_down, _ = band_profile(SQUARE, values, TRIS, [0, 0, -1], [0, 1, 0], offsets)
    assert f_down == pytest.approx(f_ref)  # |n_f · n|: the force does not depend on n's sign
    np.testing.assert_allclose(flipped, ref, rtol=1e-12)
    across, _, _ = band_profile(SQUARE, values, TRIS, [0, 0, 1], [0, -1, 0], offsets)
    np.testing.assert_allclose(across, ref[::-1], rtol=1e-12)  # from the other side


def test_an_off_centre_patch_is_sampled_about_its_own_centroid():
    shifted = SQUARE + [0.3, -0.2, 0.05]
    values = 1e5 + 2e6 * SQUARE[:, 1]
    offsets = sample_offsets(0.010, 20)
    profile, force, centre = band_profile(shifted, values, TRIS, [0, 0, 1], [0, 1, 0], offsets)
    np.testing.assert_allclose(centre, [0.3, -0.2, 0.05], atol=1e-12)
    np.testing.assert_allclose(profile, 1e5 + 2e6 * offsets, rtol=1e-9)
    # the area centroid, not the vertices' mean: a big and a small triangle
    v = np.array(
        [[0, 0, 0], [0.04, 0, 0], [0, 0.02, 0], [0.05, 0, 0], [0.05, 0.001, 0], [0.051, 0, 0]],
        dtype=float,
    )
    tris = np.array([[0, 1, 2], [3, 5, 4]])
    _, _, c = band_profile(v, np.ones(6), tris, [0, 0, 1], [0, 1, 0], [0.0])
    a1, a2 = 0.5 * 0.04 * 0.02, 0.5 * 0.001 * 0.001
    expected = (a1 * v[:3].mean(axis=0) + a2 * v[3:].mean(axis=0)) / (a1 + a2)
    np.testing.assert_allclose(c, expected, atol=1e-15)
    assert force == pytest.approx(1e5 * 0.04 * 0.02, rel=1e-9)


def test_a_sliver_triangle_adds_nothing_and_the_band_edges_count_on_an_edge():
    values = np.full(4, 2e5)
    sliver = np.vstack([SQUARE, [[0.0, 0.0, 0.0]]])
    tris = np.vstack([TRIS, [[0, 2, 4]]])  # a triangle of zero area on the diagonal
    profile, force, _ = band_profile(
        sliver, np.r_[values, 9e9], tris, [0, 0, 1], [0, 1, 0], [0.0, 0.005]
    )
    assert force == pytest.approx(2e5 * 0.04 * 0.02)
    np.testing.assert_allclose(profile, 2e5)  # the sliver's huge pressure is never read
    edges, _, _ = band_profile(SQUARE, values, TRIS, [0, 0, 1], [0, 1, 0], [-0.01, 0.01, 0.0101])
    np.testing.assert_allclose(edges, [2e5, 2e5, 0.0])  # on the patch's edges: pressed
    negative, _, _ = band_profile(SQUARE, np.full(4, -1.0), TRIS, [0, 0, 1], [0, 1, 0], [0.0])
    assert negative[0] == 0.0  # never below zero


def _surfaces(representation):
    """The roller pressed 0.6 mm into a rigid box, as SceneGraph's query gives it."""
    roller = RollerConfig()
    sg = SceneGraph()
    source = sg.RegisterSource("test")
    frame = sg.RegisterFrame(source, GeometryFrame("roller"))
    axle = RigidTransform(RollPitchYaw(np.pi / 2, 0, 0), [0, 0, roller.radius - 0.0006])
    rid = sg.RegisterGeometry(
        source, frame, GeometryInstance(axle, Cylinder(roller.radius, roller.width), "r")
    )
    sg.AssignRole(source, rid, roller_contact_properties(roller))
    rigid = ProximityProperties()
    AddRigidHydroelasticProperties(resolution_hint=0.002, properties=rigid)
    pid = sg.RegisterAnchoredGeometry(
        source, GeometryInstance(RigidTransform([0, 0, -0.025]), Box(0.3, 0.3, 0.05), "part")
    )
    sg.AssignRole(source, pid, rigid)
    context = sg.CreateDefaultContext()
    poses = FramePoseVector()
    poses.set_value(frame, RigidTransform())
    sg.get_source_pose_port(source).FixValue(context, poses)
    query = sg.get_query_output_port().Eval(context)
    (surface,) = query.ComputeContactSurfaces(representation)
    return surface


def test_drakes_surfaces_as_triangles_in_both_representations():
    tri = _surfaces(HydroelasticContactRepresentation.kTriangle)
    poly = _surfaces(HydroelasticContactRepresentation.kPolygon)
    assert tri.is_triangle() and not poly.is_triangle()
    results = []
    for surface in (tri, poly):
        v, p, t, carried = surface_triangles(surface)
        assert v.shape[1] == 3 and t.shape[1] == 3 and t.dtype.kind == "i"
        assert carried.dtype == bool and carried.shape == (len(t),)
        assert len(p) == len(v) and t.min() >= 0 and t.max() < len(v)
        cross = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        area = 0.5 * np.linalg.norm(cross, axis=1).sum()
        assert area == pytest.approx(surface.total_area(), rel=1e-9)
        _, force, centre = band_profile(v, p, t, [0, 0, 1], [0, 1, 0], [0.0])
        _, carried_force, _ = band_profile(v, p, t, [0, 0, 1], [0, 1, 0], [0.0], None, carried)
        results.append((force, centre, carried_force))
        if surface is poly:
            mesh = surface.poly_mesh_W()
            fans = sum(mesh.element(i).num_vertices() - 2 for i in range(mesh.num_elements()))
            assert len(t) == fans  # each polygon a fan of n − 2 triangles
    (f_tri, c_tri, fc_tri), (f_poly, c_poly, fc_poly) = results
    assert f_tri == pytest.approx(f_poly, rel=1e-6) and f_tri > 0.5
    # the faces left out only take force away (each representation its own faces)
    assert 0.5 < fc_tri <= f_tri and 0.5 < fc_poly <= f_poly
    np.testing.assert_allclose(c_tri, c_poly, atol=1e-9)


class _FakeSurface:
    """A contact surface's faces as Drake's discrete solver reads them: area, normal (out
    of N, into M) and each body's pressure gradient (None: a rigid body)."""

    def __init__(self, faces, grad_M, grad_N):
        self.faces, self.grad_M, self.grad_N = faces, grad_M, grad_N

    def num_faces(self):
        return len(self.faces)

    def area(self, f):
        return self.faces[f][0]

    def face_normal(self, f):
        return np.asarray(self.faces[f][1], dtype=float)

    def HasGradE_M(self):
        return self.grad_M is not None

    def HasGradE_N(self):
        return self.grad_N is not None

    def EvaluateGradE_M_W(self, f):
        return np.asarray(self.grad_M[f], dtype=float)

    def EvaluateGradE_N_W(self, f):
        return np.asarray(self.grad_N[f], dtype=float)


def test_a_face_carries_force_where_both_gradients_grow_into_their_bodies():
    up = [0.0, 0.0, 1.0]
    faces = [(1e-6, up)] * 5 + [(1e-15, up)]
    # M's field grows along the normal (into M); N's against it (into N)
    grad_M = [[0, 0, 1e8], [0, 0, 1e8], [1e8, 0, 0], [0, 0, 1e8], [0, 0, -1e8], [0, 0, 1e8]]
    grad_N = [[0, 0, -1e8], [0, 0, 1e8], [0, 0, -1e8], [0, 5e7, -1e-15], [0, 0, -1e8], [0, 0, -1]]
    both = carries_force(_FakeSurface(faces, grad_M, grad_N))
    # N's gradient along the normal, M's across it, N's too small, M's the wrong way, and
    # a face too small
    assert both.tolist() == [True, False, False, False, False, False]
    rigid_N = carries_force(_FakeSurface(faces, grad_M, None))
    assert rigid_N.tolist() == [True, True, False, True, False, False]
    rigid_M = carries_force(_FakeSurface(faces, None, grad_N))
    assert rigid_M.tolist() == [True, False, True, False, True, False]
    # the threshold is Drake's: a gradient of 1e-14 Pa/m along the normal is enough
    edge_M = _FakeSurface([(1e-6, up)] * 2, [[0, 0, GRADIENT_EPS], [0, 0, 0.5e-14]], None)
    assert carries_force(edge_M).tolist() == [True, False]
    edge_N = _FakeSurface([(1e-6, up)] * 2, None, [[0, 0, -GRADIENT_EPS], [0, 0, -0.5e-14]])
    assert carries_force(edge_N).tolist() == [True, False]


#: A 40 × 20 mm rectangle in z = 0 as two triangles (the lower-right, the upper-left half).
RECTANGLE = np.array(
    [[-0.02, -0.01, 0.0], [0.02, -0.01, 0.0], [0.02, 0.01, 0.0], [-0.02, 0.01, 0.0]]
)
RECTANGLE_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])


def test_the_profile_along_a_lateral_turned_in_the_plane():
    # the rectangle's linear field p = 1e5 + 2e6 y read along (1, 1)/√2 through its centre
    v = RECTANGLE
    values = 1e5 + 2e6 * v[:, 1]
    tris = RECTANGLE_TRIANGLES
    offsets = sample_offsets(0.010, 20)
    profile, force, _ = band_profile(v, values, tris, [0, 0, 1], [1, 1, 0], offsets)
    assert profile == pytest.approx(1e5 + 2e6 * offsets / np.sqrt(2), rel=1e-9)
    assert force == pytest.approx(1e5 * 0.04 * 0.02, rel=1e-9)
    _, half, _ = band_profile(v, values, tris, [0, 0, 1], [1, 1, 0], offsets, None, [True, False])
    assert half == pytest.approx(0.5 * 0.04 * 0.02 * (1e5 - 2e6 * 0.01 / 3), rel=1e-9)


def test_surfaces_are_joined_with_their_vertex_numbers_moved_on():
    meshes = []
    for n, keep in ((3, True), (5, False), (4, True)):
        v = np.arange(3 * n, dtype=float).reshape(n, 3) + 100 * len(meshes)
        t = np.array([[0, 1, 2], [0, n - 1, 1]])
        meshes.append((v, v[:, 0] * 10, t, np.array([keep, not keep])))
    v, p, t, carried = _joined(meshes)
    assert v.shape == (12, 3) and p.shape == (12,)
    np.testing.assert_array_equal(
        t, [[0, 1, 2], [0, 2, 1], [3, 4, 5], [3, 7, 4], [8, 9, 10], [8, 11, 9]]
    )
    np.testing.assert_array_equal(carried, [True, False, False, True, True, False])
    for (mv, mp, mt, _), rows in zip(meshes, ([0, 1], [2, 3], [4, 5]), strict=True):
        np.testing.assert_array_equal(v[t[rows]], mv[mt])  # each triangle its own vertices
        np.testing.assert_array_equal(p[t[rows]], mp[mt])
    assert _joined(meshes[:1]) is meshes[0]


def test_the_profile_of_a_field_linear_only_on_each_triangle():
    # a tent: three corners at 1e5 Pa, the fourth at 3e5; each sample point interpolated in
    # the triangle it lies in (matplotlib's linear interpolator on the same triangles)
    v = RECTANGLE
    values = np.array([1e5, 1e5, 1e5, 3e5])
    tris = RECTANGLE_TRIANGLES
    offsets = sample_offsets(0.016, 16)
    profile, _, _ = band_profile(v, values, tris, [0, 0, 1], [0, 1, 0], offsets)
    expected = LinearTriInterpolator(Triangulation(v[:, 0], v[:, 1], tris), values)
    assert profile == pytest.approx(np.asarray(expected(np.zeros_like(offsets), offsets)), rel=1e-9)
    assert profile[0] == pytest.approx(1e5) and profile[-1] > 1.5e5  # the two halves differ
