"""How far the arm's links and the head are from a part: spheres covering each body's
collision geometries (the roller left out: it touches the part by design) against a k-d
tree of points on the part's surface, on the damped-least-squares IK of `ik.py`."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder, Sphere
from pydrake.math import RigidTransform
from scipy.spatial import cKDTree

from afp_drake.cell.plant import CellHandles
from afp_drake.paths.mesh_io import PartMesh
from afp_drake.planning.ik import DlsIk
from afp_drake.planning.kinematics import JOINT_LIMIT_MARGIN

#: A comfortable clearance (m): farther counts as far, which bounds the k-d tree queries
#: (a reported clearance of 36 mm means "at least 36 mm").
GOOD_CLEARANCE_M = 0.036


class FastIk(DlsIk):
    """`DlsIk` that also measures the clearance of the arm's links and the head to a part."""

    def __init__(self, cell: CellHandles, margin: float = JOINT_LIMIT_MARGIN):
        super().__init__(cell, margin)
        spheres = _link_spheres(cell)
        self.sphere_centres = [(body, c.T) for body, c, _ in spheres]
        self.radii = np.concatenate([r for _, _, r in spheres])

    def clearance(self, q: np.ndarray, tree: cKDTree, X_PW: RigidTransform) -> float:
        """Smallest distance (m) from the links' and head's spheres to the part's points."""
        self.plant.SetPositions(self.context, q)
        centres = [
            (X_PW @ self.plant.EvalBodyPoseInWorld(self.context, body)).multiply(c_B)
            for body, c_B in self.sphere_centres
        ]
        return sphere_clearance(tree, np.concatenate(centres, axis=1).T, self.radii)


def sphere_clearance(tree: cKDTree, centres: np.ndarray, radii: np.ndarray) -> float:
    """Smallest distance (m) from spheres (centres k × 3, radii k) to the points of `tree`,
    at most GOOD_CLEARANCE_M: farther than a comfortable clearance is as good as far, and
    the bound makes the query cheap for the spheres away from the part."""
    bound = GOOD_CLEARANCE_M + float(radii.max())
    d, _ = tree.query(centres, distance_upper_bound=bound)
    return float(np.min(np.minimum(d, bound) - radii))


def _link_spheres(cell: CellHandles) -> list[tuple[object, np.ndarray, np.ndarray]]:
    """Per arm / head body, spheres covering its collision geometries (the roller left
    out: it touches the part by design), in the body frame."""
    out = []
    for body, centres, radii, roller in link_spheres(cell):
        if (~roller).any():
            out.append((body, centres[~roller], radii[~roller]))
    return out


def link_spheres(cell: CellHandles) -> list[tuple[object, np.ndarray, np.ndarray, np.ndarray]]:
    """Per arm / head body, spheres covering each of its collision geometries, in the body
    frame: (body, centres (k × 3), radii (k), which cover the roller (k, bool))."""
    plant = cell.plant
    inspector = cell.scene_graph.model_inspector()
    out = []
    instances = [m for m in (cell.arm, cell.head) if m is not None]
    for instance in instances:
        for index in plant.GetBodyIndices(instance):
            body = plant.get_body(index)
            centres, radii, roller = [], [], []
            for gid in plant.GetCollisionGeometriesForBody(body):
                shape = inspector.GetShape(gid)
                X_BG = inspector.GetPoseInFrame(gid)
                c, r = _cover(shape)
                centres += [X_BG.multiply(p) for p in c]
                radii += r
                roller += ["roller" in inspector.GetName(gid)] * len(r)
            if centres:
                out.append((body, np.array(centres), np.array(radii), np.array(roller, bool)))
    return out


def _cover(shape) -> tuple[list[np.ndarray], list[float]]:
    """Sphere centres and radii (geometry frame) enclosing a primitive."""
    if isinstance(shape, Sphere):
        return [np.zeros(3)], [shape.radius()]
    if isinstance(shape, Cylinder):
        r, h = shape.radius(), shape.length()
        n = max(2, int(np.ceil(h / r)) + 1)
        z = np.linspace(-h / 2, h / 2, n)
        half = h / (n - 1) / 2
        return [np.array([0, 0, zi]) for zi in z], [float(np.hypot(r, half))] * n
    if isinstance(shape, Box):
        size = np.array([shape.width(), shape.depth(), shape.height()])
        return [np.zeros(3)], [float(np.linalg.norm(size) / 2)]
    raise TypeError(f"no sphere cover for {type(shape).__name__}")


def part_points(part: PartMesh, spacing: float = 0.005) -> np.ndarray:
    """Points on the part's surface (part frame) no further apart than about `spacing`."""
    mesh = part.mesh
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    tri = v[f]
    edge = np.max(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2), axis=1)
    k = np.maximum(1, np.ceil(edge / spacing)).astype(int)
    points = [v]
    for n in np.unique(k):
        sel = tri[k == n]
        # barycentric grid of n subdivisions
        ij = [(i, j) for i in range(n + 1) for j in range(n + 1 - i)]
        w = np.array([(i / n, j / n, 1 - (i + j) / n) for i, j in ij])
        points.append(np.einsum("kc,fcd->fkd", w, sel).reshape(-1, 3))
    points = np.concatenate(points)
    # Shared corners repeat (six times on a fine mesh): keep one point per millimetre cell,
    # found by a 1-D key (np.unique over rows sorts lexicographically, ~10× slower).
    cells = np.round(points / 1e-3).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    key = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]
    _, first = np.unique(key, return_index=True)
    return points[np.sort(first)]
