"""Plane slicing against answers known by hand: the cutting planes' offsets, one triangle
cut, a vertex on a plane, a strip of triangles chained in order, a loop round a tube, a
hole that splits a strip, and the smooth normals along a cut."""

import numpy as np
import pytest
import trimesh
from conftest import grid_faces
from numpy.testing import assert_allclose

from afp_drake.paths import surface_normals
from afp_drake.paths.slicing import _chain, plane_offsets, slice_skin

Y = np.array([0.0, 1.0, 0.0])


def cut(vertices, faces, offsets, direction=Y, skin=None, crease_deg=45.0):
    vertices, faces = np.asarray(vertices, float), np.asarray(faces)
    normals = surface_normals.face_normals(vertices, faces)
    skin = np.ones(len(faces), bool) if skin is None else skin
    return slice_skin(vertices, faces, normals, skin, direction, np.asarray(offsets), crease_deg)


# --- plane offsets -------------------------------------------------------------------


def test_planes_fit_the_extent_centred():
    # 0.1 m in 0.03 m steps: 4 planes (3 gaps = 0.09 m), centred: 0.005 ... 0.095
    assert_allclose(plane_offsets(0.0, 0.1, 0.03, 0.0), [0.005, 0.035, 0.065, 0.095])
    # an exact fit puts the end planes on the ends
    assert_allclose(plane_offsets(0.0, 0.1, 0.025, 0.0), [0.0, 0.025, 0.05, 0.075, 0.1])


def test_end_planes_are_moved_inside_by_the_inset():
    got = plane_offsets(0.0, 0.1, 0.025, 0.001)
    assert_allclose(got, [0.001, 0.025, 0.05, 0.075, 0.099])
    # the inset widens the fit: 0.0995 + 2·0.001 holds 5 planes 0.025 apart, clipped
    assert_allclose(
        plane_offsets(0.0, 0.0995, 0.025, 0.001), [0.001, 0.02475, 0.04975, 0.07475, 0.0985]
    )


def test_a_float32_extent_just_short_still_fits():
    # 1e-6 of a spacing absorbs an extent 1e-9 m short of an exact fit
    assert len(plane_offsets(0.0, 0.1 - 1e-9, 0.025, 0.0)) == 5
    assert len(plane_offsets(0.0, 0.1 - 1e-6, 0.025, 0.0)) == 4


def test_one_plane_on_a_narrow_part():
    assert_allclose(plane_offsets(0.2, 0.205, 0.01, 0.0), [0.2025])


# --- one triangle --------------------------------------------------------------------

TRI = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]  # normal +z


def test_one_triangle_cut_by_one_plane():
    [c] = cut(TRI, [[0, 1, 2]], [0.25])
    assert c.plane_index == 0 and not c.closed
    # runs along normal × direction = z × y = −x
    assert_allclose(c.points, [[0.75, 0.25, 0.0], [0.0, 0.25, 0.0]], atol=1e-15)
    assert_allclose(c.normals, [[0, 0, 1], [0, 0, 1]], atol=1e-15)


@pytest.mark.parametrize("winding", [[0, 1, 2], [1, 2, 0], [2, 0, 1]])
def test_the_cut_direction_does_not_depend_on_which_corner_comes_first(winding):
    [c] = cut(TRI, [winding], [0.25])
    assert_allclose(c.points, [[0.75, 0.25, 0.0], [0.0, 0.25, 0.0]], atol=1e-15)


def test_a_face_seen_from_below_runs_the_other_way():
    # wound clockwise from +z: normal −z, so normal × y = +x
    [c] = cut(TRI, [[0, 2, 1]], [0.25])
    assert_allclose(c.points, [[0.0, 0.25, 0.0], [0.75, 0.25, 0.0]], atol=1e-15)
    assert_allclose(c.normals, [[0, 0, -1], [0, 0, -1]], atol=1e-15)


def test_the_lone_vertex_above_or_below_gives_the_same_segment():
    # the plane at 0.75 leaves the vertex (0, 1) alone above; at 0.25, (0, 0) and (1, 0)
    # are below and (0, 1) above: both ways the segment runs along −x
    cuts = cut(TRI, [[0, 1, 2]], [0.25, 0.75])
    assert [c.plane_index for c in cuts] == [0, 1]
    assert_allclose(cuts[1].points, [[0.25, 0.75, 0.0], [0.0, 0.75, 0.0]], atol=1e-15)


def test_a_vertex_on_the_plane_counts_as_above():
    # the plane y = 1 touches the top vertex only: it counts as above, so the face is
    # crossed there in a segment of no length; the plane y = 0 holds the bottom edge, all
    # three vertices count as above: no crossing
    [c] = cut(TRI, [[0, 1, 2]], [1.0])
    assert_allclose(c.points, [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]], atol=1e-15)
    assert cut(TRI, [[0, 1, 2]], [0.0]) == []
    # a plane through a vertex and the opposite edge: the vertex (1, 0.5) on the plane
    [c] = cut([[0, 0, 0], [1, 0.5, 0], [0, 1, 0]], [[0, 1, 2]], [0.5])
    assert_allclose(c.points, [[1.0, 0.5, 0.0], [0.0, 0.5, 0.0]], atol=1e-15)


def test_only_skin_faces_are_cut():
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [3, 0, 0], [2, 1, 0]]
    faces = [[0, 1, 2], [3, 4, 5]]
    cuts = cut(vertices, faces, [0.5], skin=np.array([False, True]))
    assert len(cuts) == 1
    assert_allclose(cuts[0].points[:, 0], [2.5, 2.0])


def test_no_plane_crosses_the_skin():
    assert cut(TRI, [[0, 1, 2]], [2.0, 3.0]) == []


# --- strips, loops and holes ---------------------------------------------------------


def strip(n_u=8, n_v=4, size=(0.8, 0.4)):
    """A flat grid in z = 0, normal +z: n_u x n_v cells over size (m)."""
    u, v = np.meshgrid(np.linspace(0, size[0], n_u + 1), np.linspace(0, size[1], n_v + 1))
    vertices = np.c_[u.ravel(), v.ravel(), np.zeros(u.size)]
    faces = grid_faces(n_v + 1, n_u + 1)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if mesh.face_normals[:, 2].mean() < 0:
        faces = faces[:, ::-1]
    return vertices, faces


def test_a_strip_is_chained_into_one_polyline_in_order():
    vertices, faces = strip()
    cuts = cut(vertices, faces, [0.05, 0.15, 0.25, 0.35])
    assert [c.plane_index for c in cuts] == [0, 1, 2, 3]
    for k, c in enumerate(cuts):
        assert not c.closed
        assert_allclose(c.points[:, 1], 0.05 + 0.1 * k, atol=1e-15)
        assert_allclose(c.points[:, 2], 0.0, atol=1e-15)
        x = c.points[:, 0]
        assert x[0] == pytest.approx(0.8) and x[-1] == pytest.approx(0.0)
        assert (np.diff(x) < 0).all()  # one chain, in order along −x
        # 8 cells, 2 triangles each: the plane crosses every triangle once, and the
        # diagonals add a point in each cell
        assert len(c.points) == 17
        assert_allclose(c.normals, np.tile([0, 0, 1.0], (17, 1)), atol=1e-12)


def test_a_hole_splits_a_strip():
    vertices, faces = strip()
    centres = vertices[faces].mean(axis=1)
    # the three cells x 0.2–0.5, y 0.1–0.2 taken out
    hole = (np.abs(centres[:, 0] - 0.35) < 0.15) & (np.abs(centres[:, 1] - 0.15) < 0.05)
    cuts = cut(vertices, faces[~hole], [0.15, 0.35])
    assert [c.plane_index for c in cuts] == [0, 0, 1]
    xs = sorted((c.points[:, 0].min(), c.points[:, 0].max()) for c in cuts[:2])
    assert_allclose(xs, [(0.0, 0.2), (0.5, 0.8)], atol=1e-12)
    assert_allclose(cuts[2].points[[0, -1], 0], [0.8, 0.0], atol=1e-12)


def test_a_tube_cut_across_its_axis_is_one_closed_loop():
    tube = trimesh.creation.cylinder(radius=0.1, height=0.4, sections=24)
    # the side wall only (the caps' normals are along the axis), axis turned onto y
    tube.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    side = np.abs(tube.face_normals[:, 1]) < 0.5
    cuts = cut(tube.vertices, tube.faces, [0.05], skin=side)
    [c] = cuts
    # two triangles a section: a point on each of the 24 edges along the axis, one on
    # each diagonal between them, inside the circle
    assert c.closed and len(c.points) == 48
    r = np.hypot(c.points[:, 0], c.points[:, 2])
    assert np.isclose(r, 0.1, rtol=1e-9).sum() == 24 and (r < 0.1 + 1e-12).all()
    assert r.min() > 0.1 * np.cos(np.pi / 24) - 1e-12
    assert_allclose(c.points[:, 1], 0.05, atol=1e-12)
    # in chain order: the angle round the axis turns one way, once
    angle = np.unwrap(np.arctan2(c.points[:, 0], c.points[:, 2]))
    assert np.all(np.diff(angle) > 0) or np.all(np.diff(angle) < 0)
    assert 2 * np.pi * 23 / 24 < abs(angle[-1] - angle[0]) < 2 * np.pi  # once round


def test_smooth_normals_along_a_cut_of_a_curved_part():
    # a cylinder patch (axis y) meshed coarsely: the cut's normals are the interpolated
    # vertex normals, radial on the mesh's inner edges along y (the mean of the two faces
    # 10° apart), the face's own on the patch's boundary, unit length everywhere
    theta = np.radians(np.linspace(-30, 30, 7))
    y = np.array([0.0, 0.1])
    t, yy = np.meshgrid(theta, y)
    vertices = np.c_[0.1 * np.sin(t).ravel(), yy.ravel(), 0.1 * np.cos(t).ravel()]
    faces = grid_faces(2, 7)
    if trimesh.Trimesh(vertices, faces, process=False).face_normals[:, 2].mean() < 0:
        faces = faces[:, ::-1]
    [c] = cut(vertices, faces, [0.05])
    assert_allclose(np.linalg.norm(c.normals, axis=1), 1.0, atol=1e-12)
    # on the mesh's edges along y (the polygon's corners) the smooth normal is radial
    on_edge = np.isclose(np.hypot(c.points[:, 0], c.points[:, 2]), 0.1, rtol=1e-12)
    assert on_edge.sum() == 7
    radial = c.points[on_edge] * [1, 0, 1] / 0.1
    assert_allclose(c.normals[on_edge][1:-1], radial[1:-1], atol=1e-12)
    edge = np.radians(25.0)  # the boundary faces' normals, 25° from +z
    assert_allclose(np.abs(c.normals[on_edge][[0, -1], 0]), np.sin(edge), atol=1e-12)
    assert_allclose(c.normals[on_edge][[0, -1], 2], np.cos(edge), atol=1e-12)
    # with a crease angle below the faces' 10° the normals are the faces' own
    [flat] = cut(vertices, faces, [0.05], crease_deg=5.0)
    n_faces = surface_normals.face_normals(vertices, faces)
    assert min(np.abs(flat.normals @ n_faces.T).max(axis=1)) == pytest.approx(1.0, abs=1e-12)


# --- chaining ------------------------------------------------------------------------


def test_chain_orders_shuffled_segments_and_finds_loops():
    # segments given by (start key, end key): an open chain 10→11→12→13 shuffled, a loop
    # 20→21→22→20 and a lone segment 30→31
    start = np.array([12, 20, 10, 30, 22, 11, 21])
    end = np.array([13, 21, 11, 31, 20, 12, 22])
    chains = _chain(start, end)
    got = sorted((tuple(start[segs]), closed) for segs, closed in chains)
    assert got == [((10, 11, 12), False), ((20, 21, 22), True), ((30,), False)]


def test_chain_of_a_long_strip_is_ranked_in_order():
    n = 1000
    rng = np.random.default_rng(3)
    perm = rng.permutation(n)
    start, end = perm.astype(np.int64), perm.astype(np.int64) + 1
    [(segs, closed)] = _chain(start, end)
    assert not closed
    assert_allclose(start[segs], np.arange(n))
