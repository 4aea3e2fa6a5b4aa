"""Repairs of a loaded part mesh that are safe to make, each counted in the load report:
merge duplicate vertices, drop duplicate and degenerate faces, then `orient_faces`:
consistent winding per connected piece, closed pieces outward, and open pieces (skins)
turned towards the tool when the caller says where it is."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from afp_drake.errors import AfpInputError

#: An open piece whose area-weighted mean normal, as a fraction of its area, points
#: along ±facing by at least this much is a skin; below it (a closed part with a hole,
#: whose normals nearly cancel) it is oriented by its enclosed volume instead.
OPEN_SKIN_MIN_FACING = 0.2


def repair_mesh(mesh: trimesh.Trimesh, facing: np.ndarray | None, n_corners: int) -> dict:
    """In-place repairs; returns what each one changed.

    `n_corners` is how many vertices the file held before any merging (3 per STL facet),
    so `merged_vertices` counts the STL reader's exact merge too.
    """
    out: dict = {}
    mesh.merge_vertices()  # also merges corners that differ by less than 1e-8
    out["merged_vertices"] = int(n_corners - len(mesh.vertices))

    n_f = len(mesh.faces)
    mesh.update_faces(mesh.unique_faces())
    out["removed_duplicate_faces"] = int(n_f - len(mesh.faces))

    n_f = len(mesh.faces)
    mesh.update_faces(mesh.nondegenerate_faces())
    out["removed_degenerate_faces"] = int(n_f - len(mesh.faces))
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise AfpInputError("mesh has no non-degenerate faces after repair")
    out.update(orient_faces(mesh, facing))
    return out


@dataclass
class _EdgeUse:
    """The faces' directed edges grouped by undirected edge.

    `directed[i]` is edge i % 3 of face i // 3; `order` sorts the directed edges by
    undirected edge, `starts` marks where each undirected edge's run begins and `counts`
    how many faces use it (1 = boundary, 2 = manifold, > 2 = non-manifold).
    """

    directed: np.ndarray
    order: np.ndarray
    starts: np.ndarray
    counts: np.ndarray

    @classmethod
    def of(cls, faces: np.ndarray, n_vertices: int) -> _EdgeUse:
        directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64)
        key = directed.min(axis=1) * n_vertices + directed.max(axis=1)
        order = np.argsort(key, kind="stable")
        sorted_key = key[order]
        starts = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
        counts = np.diff(np.r_[starts, len(sorted_key)])
        return cls(directed, order, starts, counts)

    def manifold_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The two directed uses (indices into `directed`) of every 2-face edge."""
        first = self.starts[self.counts == 2]
        return self.order[first], self.order[first + 1]

    def unlike(self, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        """True where two faces run their shared edge the same way (wound unlike)."""
        return self.directed[e1, 0] == self.directed[e2, 0]

    def faces_on_open_edges(self, n_faces: int) -> np.ndarray:
        """Mask of faces with a boundary or non-manifold edge."""
        mask = np.zeros(n_faces, dtype=bool)
        mask[self.order[np.repeat(self.counts != 2, self.counts)] // 3] = True
        return mask


def orient_faces(mesh: trimesh.Trimesh, facing: np.ndarray | None = None) -> dict:
    """Makes the winding consistent within each connected piece, then orients each piece.

    Closed pieces are turned outward (positive enclosed volume). An open piece (a skin
    with a boundary) has no inside, so trimesh's volume test says nothing about it; if
    `facing` is given, an open piece is turned so that its area-weighted mean normal
    points along `facing` (for tool paths: towards the tool), otherwise it is left as
    wound. An open piece whose normals nearly cancel (a closed part with a hole: its
    mean normal is only the hole's) is turned outward by its volume instead, taken
    about its own centroid, which the hole changes only by the thin cone over it.

    Vectorised (a breadth-first spanning forest of the face graph and pointer
    jumping for the flip parity), so a 1M-triangle mesh takes well under a second; it
    also needs no networkx, which trimesh's `fix_winding` imports.

    Returns:
        counts for the report: faces flipped for consistency, closed pieces inverted, open
        pieces turned towards `facing` or outward, edges still run alike by both faces
        (non-orientable pieces), non-manifold and boundary edges, and whether the result
        is watertight (every edge shared by two consistently wound faces).
    """

    faces = np.asarray(mesh.faces, dtype=np.int64).copy()
    n_f = len(faces)
    edges = _EdgeUse.of(faces, len(mesh.vertices))
    e1, e2 = edges.manifold_pairs()
    f1, f2 = e1 // 3, e2 // 3
    # Two faces are wound alike when they run their shared edge in opposite directions.
    unlike = edges.unlike(e1, e2)
    graph = coo_matrix((np.ones(len(f1)), (f1, f2)), shape=(n_f, n_f)).tocsr()
    n_pieces, piece = connected_components(graph, directed=False)

    flip = np.zeros(n_f, dtype=bool)
    if unlike.any():
        # Spanning forest: one BFS from a virtual node joined to one face of each piece.
        roots = np.unique(piece, return_index=True)[1]
        virtual = n_f
        rows = np.r_[f1, np.full(len(roots), virtual)]
        cols = np.r_[f2, roots]
        forest = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_f + 1, n_f + 1))
        _, pred = breadth_first_order(forest.tocsr(), virtual, directed=False)
        parent = pred[:n_f].astype(np.int64)
        parent[roots] = roots
        # Parity of each tree edge (face, parent): look the pair up among the shared edges.
        pair_key = np.minimum(f1, f2) * n_f + np.maximum(f1, f2)
        order = np.argsort(pair_key)
        query = np.minimum(np.arange(n_f), parent) * n_f + np.maximum(np.arange(n_f), parent)
        pos = np.clip(np.searchsorted(pair_key[order], query), 0, len(order) - 1)
        parity = unlike[order[pos]] & (parent != np.arange(n_f))
        # Pointer jumping: parity to the root = XOR of the tree-edge parities on the way.
        while True:
            parity = parity ^ parity[parent]
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
        flip = parity.copy()
        faces[flip] = faces[flip][:, ::-1]
    winding_flips = int(flip.sum())

    # Per piece: closed (every edge used twice)? Signed volume and mean normal.
    tri = np.asarray(mesh.vertices)[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # 2 · area · normal
    face_area = np.linalg.norm(cross, axis=1)
    area = np.bincount(piece, face_area, n_pieces)
    centre = tri.mean(axis=1)
    centroid = (
        np.stack([np.bincount(piece, face_area * centre[:, k], n_pieces) for k in range(3)], axis=1)
        / area[:, None]
    )
    volume = np.bincount(piece, np.einsum("ij,ij->i", tri[:, 0] - centroid[piece], cross), n_pieces)
    is_open = np.bincount(piece, edges.faces_on_open_edges(n_f), n_pieces) > 0
    area_normal = np.stack([np.bincount(piece, cross[:, k], n_pieces) for k in range(3)], 1)
    facing_score = (
        area_normal @ np.asarray(facing, dtype=float) / area
        if facing is not None
        else np.zeros(n_pieces)
    )
    # An open piece that clearly faces one way (a skin) is turned towards the tool; one
    # that faces no way in particular (a closed part with a hole) is treated as closed.
    by_facing = is_open & (np.abs(facing_score) >= OPEN_SKIN_MIN_FACING)
    by_volume = ~by_facing & (~is_open | (facing is not None))
    turn = (by_volume & (volume < 0.0)) | (by_facing & (facing_score < 0.0))
    n_inverted = int((turn & ~is_open).sum())
    n_turned_open = int((turn & by_facing).sum())
    n_holed = int((turn & is_open & by_volume).sum())
    turn_face = turn[piece]
    faces[turn_face] = faces[turn_face][:, ::-1]
    flip ^= turn_face

    # What is left: edges run the same way by both faces (a Moebius-like piece).
    if flip.any():
        after = _EdgeUse.of(faces, len(mesh.vertices))
        still_unlike = int(np.count_nonzero(after.unlike(*after.manifold_pairs())))
        mesh.faces = faces
    else:
        still_unlike = int(np.count_nonzero(unlike))
    return {
        "flipped_faces": int(flip.sum()),
        "winding_fixed_faces": winding_flips,
        "pieces": int(n_pieces),
        "open_pieces": int(is_open.sum()),
        "inverted_closed_pieces": n_inverted,
        "open_pieces_turned_to_face_tool": n_turned_open,
        "open_pieces_turned_outward": n_holed,
        "inconsistent_edges_left": still_unlike,
        "nonmanifold_edges": int(np.count_nonzero(edges.counts > 2)),
        "boundary_edges": int(np.count_nonzero(edges.counts == 1)),
        "watertight": bool(np.all(edges.counts == 2) and still_unlike == 0),
    }
