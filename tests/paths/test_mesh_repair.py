"""The mesh repairs, each on a mesh whose fault is known: repeated corners, duplicate and
degenerate faces, faces wound against their neighbours, a box inside out, a skin facing
away from the tool, a box with a hole, a Möbius strip, a non-manifold edge, several
pieces; and the counts each one reports."""

import numpy as np
import pytest
import trimesh

from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_repair import orient_faces, repair_mesh

UP = np.array([0.0, 0.0, 1.0])


def plate(n=4, z=0.0, flip=False, shift=0.0):
    """An n x n flat grid in z (normal +z, or −z when flipped); 2n² faces, 4n boundary
    edges."""
    u = np.linspace(0.0, 0.1, n + 1)
    x, y = np.meshgrid(u, u, indexing="ij")
    v = np.c_[x.ravel() + shift, y.ravel(), np.full(x.size, z)]
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    f = np.r_[np.c_[a, a + n + 1, a + n + 2], np.c_[a, a + n + 2, a + 1]]
    return trimesh.Trimesh(v, f[:, ::-1] if flip else f, process=False)


def box():
    return trimesh.creation.box((0.1, 0.2, 0.3))


def normal_z(mesh):
    return mesh.face_normals[:, 2]


def test_a_consistent_outward_box_is_left_alone():
    mesh = box()
    faces = mesh.faces.copy()
    report = orient_faces(mesh, UP)
    assert report == {
        "flipped_faces": 0,
        "winding_fixed_faces": 0,
        "pieces": 1,
        "open_pieces": 0,
        "inverted_closed_pieces": 0,
        "open_pieces_turned_to_face_tool": 0,
        "open_pieces_turned_outward": 0,
        "inconsistent_edges_left": 0,
        "nonmanifold_edges": 0,
        "boundary_edges": 0,
        "watertight": True,
    }
    assert np.array_equal(mesh.faces, faces)


def test_faces_wound_against_their_neighbours_are_rewound():
    mesh = box()
    rng = np.random.default_rng(0)
    bad = rng.choice(12, 4, replace=False)
    faces = mesh.faces.copy()
    faces[bad] = faces[bad][:, ::-1]
    mesh = trimesh.Trimesh(mesh.vertices, faces, process=False)
    report = orient_faces(mesh)
    assert report["flipped_faces"] == 4
    assert report["winding_fixed_faces"] in (4, 8)  # the parity from the root, then turned
    assert report["watertight"] and report["inconsistent_edges_left"] == 0
    assert mesh.volume > 0 and mesh.is_winding_consistent


def test_an_inverted_box_is_turned_outward():
    mesh = box()
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[:, ::-1], process=False)
    assert mesh.volume < 0
    report = orient_faces(mesh, UP)  # facing plays no part for a closed piece
    assert report["inverted_closed_pieces"] == 1 and report["flipped_faces"] == 12
    assert report["open_pieces_turned_to_face_tool"] == 0
    assert mesh.volume == pytest.approx(0.1 * 0.2 * 0.3)


def test_a_skin_facing_away_is_turned_to_the_tool_only_when_asked():
    mesh = plate(flip=True)
    report = orient_faces(mesh)  # no facing: an open piece is left as wound
    assert report["flipped_faces"] == 0 and (normal_z(mesh) < 0).all()
    assert report["open_pieces"] == 1 and report["boundary_edges"] == 16
    assert not report["watertight"]
    report = orient_faces(mesh, UP)
    assert report["open_pieces_turned_to_face_tool"] == 1 and report["flipped_faces"] == 32
    assert (normal_z(mesh) > 0).all()
    report = orient_faces(mesh, -UP)  # and back, for a tool below
    assert (normal_z(mesh) < 0).all() and report["open_pieces_turned_to_face_tool"] == 1


def test_a_skin_seen_edge_on_is_not_turned_by_facing():
    # the tool approaches along the plate (facing ⟂ normal): score 0 < 0.2, so the piece
    # is oriented by its volume, which an open flat skin does not have: left as wound
    mesh = plate(flip=True)
    report = orient_faces(mesh, np.array([1.0, 0.0, 0.0]))
    assert report["open_pieces_turned_to_face_tool"] == 0
    assert (normal_z(mesh) < 0).all()


@pytest.mark.parametrize("inverted", [False, True])
def test_a_box_with_a_hole_is_oriented_by_its_volume(inverted):
    mesh = trimesh.creation.box((0.1, 0.1, 0.1))
    mesh = mesh.subdivide().subdivide()
    top = np.flatnonzero(mesh.triangles_center[:, 2] > 0.049)[:4]
    keep = np.setdiff1d(np.arange(len(mesh.faces)), top)
    faces = mesh.faces[keep][:, ::-1] if inverted else mesh.faces[keep]
    holed = trimesh.Trimesh(mesh.vertices, faces, process=False)
    report = orient_faces(holed, UP)  # mean normal ≈ the hole's: |score| < 0.2
    assert report["open_pieces"] == 1
    assert report["open_pieces_turned_outward"] == int(inverted)
    assert report["open_pieces_turned_to_face_tool"] == 0
    centre = holed.triangles_center
    assert (np.einsum("ij,ij->i", holed.face_normals, centre) > 0).all()  # outward


def test_pieces_are_oriented_each_on_its_own():
    a, b = plate(flip=True), plate(z=0.05, shift=0.2)
    mesh = trimesh.util.concatenate([a, b, box()])
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    mesh.merge_vertices()
    report = orient_faces(mesh, UP)
    assert report["pieces"] == 3 and report["open_pieces"] == 2
    assert report["open_pieces_turned_to_face_tool"] == 1 and report["flipped_faces"] == 32
    assert report["boundary_edges"] == 32 and report["watertight"] is False


def test_a_moebius_strip_cannot_be_made_consistent_and_says_so():
    n = 24
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    centre = np.c_[np.cos(t), np.sin(t), np.zeros(n)]
    half = t / 2
    across = np.c_[np.cos(half) * np.cos(t), np.cos(half) * np.sin(t), np.sin(half)] * 0.2
    v = np.r_[centre - across, centre + across]  # 0..n-1 one edge, n..2n-1 the other
    f = []
    for k in range(n):
        k1 = (k + 1) % n
        a, b, c, d = k, k1, n + k1, n + k
        if k == n - 1:  # the half twist: the edges swap
            b, c = n, 0
        f += [[a, b, c], [a, c, d]]
    mesh = trimesh.Trimesh(v, np.array(f), process=False)
    report = orient_faces(mesh)
    assert report["inconsistent_edges_left"] >= 1
    assert report["watertight"] is False


def test_a_non_manifold_edge_is_counted():
    # three triangles on one edge (0, 1)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]])
    mesh = trimesh.Trimesh(v, [[0, 1, 2], [1, 0, 3], [0, 1, 4]], process=False)
    report = orient_faces(mesh)
    assert report["nonmanifold_edges"] == 1
    assert report["boundary_edges"] == 6 and report["pieces"] == 3  # no 2-face edge joins them


def test_repair_counts_merged_duplicate_and_degenerate_faces():
    m = plate(2)
    v = np.r_[m.vertices, m.vertices[:1] + 1e-10]  # a corner repeated within 1e-8
    f = np.r_[m.faces, m.faces[:2], [[0, 1, 1]], [[len(v) - 1, 1, 4]]]
    mesh = trimesh.Trimesh(v, f, process=False)
    report = repair_mesh(mesh, UP, n_corners=3 * len(f))
    assert report["merged_vertices"] == 3 * len(f) - 9
    assert report["removed_duplicate_faces"] == 3  # two repeats, and the one on the merged corner
    assert report["removed_degenerate_faces"] == 1
    assert len(mesh.faces) == 8 and len(mesh.vertices) == 9


def test_a_mesh_of_degenerate_faces_only_is_refused():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    mesh = trimesh.Trimesh(v, [[0, 1, 2]], process=False)
    with pytest.raises(AfpInputError) as e:
        repair_mesh(mesh, None, 3)
    assert str(e.value) == "mesh has no non-degenerate faces after repair"


def test_repair_passes_the_facing_on():
    mesh = plate(flip=True)
    report = repair_mesh(mesh, UP, n_corners=3 * len(mesh.faces))
    assert report["open_pieces_turned_to_face_tool"] == 1 and (normal_z(mesh) > 0).all()
    mesh = plate(flip=True)
    assert repair_mesh(mesh, None, 3 * len(mesh.faces))["flipped_faces"] == 0
