"""The roller's compression from its own contact model: how deep the middle of its edge
sits in a part pressing with a force, on a flat part or a convex cylinder of radius ρ
(curved along the rolling direction), the axle tilted against the surface or not.

    depth = RollerCompression(roller).depth(force, curvature=1 / 0.2, tilt=np.radians(0.5))

The roller's lowest and front edges are alike (the 16-gon is symmetric; checked by a
test), so one table serves both.

Computed by SceneGraph's hydroelastic query on the roller's compliant cylinder (the same
geometry and properties as `plant.add_afp_head` registers) against a rigid part at a set
of penetrations, the elastic force Σ p·A over the contact surface (at rest the
Hunt–Crossley factor is 1), tabulated and inverted. No dynamics: the same contact model
as the plant, at rest.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import (
    AddContactMaterial,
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
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import CoulombFriction

from afp_drake.cell.config import RollerConfig
from afp_drake.cell.plant import X_RG, roller_contact_properties
from afp_drake.errors import AfpInputError

#: Curvatures (1/m) of the table: flat, then cylinders of radius 0.5 and 0.12 m.
CURVATURES = (0.0, 2.0, 1.0 / 0.12)
#: Tilts (rad) of the axle against the surface, about the rolling direction.
TILTS = tuple(np.radians([0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0]))
#: Penetrations of the edge's middle in the table, m (negative: tilted, only an end of
#: the edge is in).
DEPTHS = np.linspace(-0.8e-3, 1.2e-3, 81)
#: m: the rigid cylinders' tessellation (their own facets must not show).
PART_RESOLUTION = 5e-4
#: The tool orientation for each side: R_WC with that edge of the roller pointing down.
SIDES = {
    "bottom": RotationMatrix(RollPitchYaw(np.pi, 0.0, 0.0)),  # z_C down
    "front": RotationMatrix(np.array([[0.0, 0.0, -1.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0]])),
}


def _forces(roller: RollerConfig, curvature: float, side: str, tilt: float = 0.0) -> np.ndarray:
    """The elastic force (N) at each of DEPTHS, the axle tilted by `tilt` (rad)."""
    return _forces_over_tilts(roller, curvature, side, [tilt])[0]


def _forces_over_tilts(roller: RollerConfig, curvature: float, side: str, tilts) -> np.ndarray:
    """The elastic force (N) over [tilt, depth]: one scene of the roller and the part, the
    roller posed at each tilt and depth."""
    scene_graph = SceneGraph()
    source = scene_graph.RegisterSource("roller_model")
    frame = scene_graph.RegisterFrame(source, GeometryFrame("C"))
    props = roller_contact_properties(roller)
    # As add_afp_head registers it: C at the roller's lowest point, the roller body R at
    # its axle, R above C by the radius.
    X_CG = RigidTransform([0.0, 0.0, -roller.radius]) @ X_RG
    roller_id = scene_graph.RegisterGeometry(
        source, frame, GeometryInstance(X_CG, Cylinder(roller.radius, roller.width), "roller")
    )
    scene_graph.AssignRole(source, roller_id, props)
    rigid = ProximityProperties()
    AddRigidHydroelasticProperties(resolution_hint=PART_RESOLUTION, properties=rigid)
    AddContactMaterial(friction=CoulombFriction(0.3, 0.3), properties=rigid)
    if curvature > 0:  # a convex cylinder, axis along y, its top at z = 0
        rho = 1.0 / curvature
        shape = Cylinder(rho, 0.2)
        X_WP = RigidTransform(RollPitchYaw(np.pi / 2, 0.0, 0.0), [0.0, 0.0, -rho])
    else:
        shape = Box(0.3, 0.3, 0.05)
        X_WP = RigidTransform([0.0, 0.0, -0.025])
    part_id = scene_graph.RegisterAnchoredGeometry(source, GeometryInstance(X_WP, shape, "part"))
    scene_graph.AssignRole(source, part_id, rigid)
    context = scene_graph.CreateDefaultContext()
    # the tilt: about the rolling direction (x_C for the lowest edge, z_C for the front)
    axis = np.array([1.0, 0.0, 0.0]) if side == "bottom" else np.array([0.0, 0.0, 1.0])
    edge_C = (
        np.array([0.0, 0.0, 0.0])
        if side == "bottom"
        else np.array([roller.radius, 0.0, -roller.radius])
    )
    poses = FramePoseVector()
    port = scene_graph.get_source_pose_port(source)
    forces = np.zeros((len(tilts), len(DEPTHS)))
    for i, tilt in enumerate(tilts):
        R_WC = SIDES[side] @ RotationMatrix(AngleAxis(tilt, axis))
        for j, depth in enumerate(DEPTHS):
            # the edge `depth` below the part's top
            p = np.array([0.0, 0.0, -depth]) - R_WC.matrix() @ edge_C
            poses.set_value(frame, RigidTransform(R_WC, p))
            port.FixValue(context, poses)
            query = scene_graph.get_query_output_port().Eval(context)
            surfaces = query.ComputeContactSurfaces(HydroelasticContactRepresentation.kTriangle)
            forces[i, j] = sum(_normal_force(s.tri_mesh_W(), s.tri_e_MN()) for s in surfaces)
    return forces


def _normal_force(mesh, field) -> float:
    """Σ p·A·|n_z| over a contact surface: each triangle's mean vertex pressure times its
    area projected on the part's top (½ |(b − a) × (c − a)|_z)."""
    v = np.array(mesh.vertices())
    tri = np.array([[t.vertex(0), t.vertex(1), t.vertex(2)] for t in mesh.triangles()])
    pressure = np.array([field.EvaluateAtVertex(i) for i in range(len(v))])
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    projected = 0.5 * np.abs(
        (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    )
    return float(pressure[tri].mean(axis=1) @ projected)


@lru_cache(maxsize=8)
def _table(radius, width, modulus, dissipation, mu_s, mu_d, hint):
    """Force (N) over [curvature, tilt, depth]."""
    roller = RollerConfig(radius, width, modulus, dissipation, mu_s, mu_d, hint)
    return np.array([_forces_over_tilts(roller, k, "bottom", TILTS) for k in CURVATURES])


class RollerCompression:
    """δ(F, κ, tilt): the roller's compression at a force on a part of curvature κ along
    the rolling direction, its axle tilted against the surface (module doc)."""

    def __init__(self, roller: RollerConfig):
        r = roller
        self._key = (
            r.radius,
            r.width,
            r.hydroelastic_modulus,
            r.hunt_crossley_dissipation,
            r.mu_static,
            r.mu_dynamic,
            r.resolution_hint,
        )

    def depth(self, force: float, curvature: float = 0.0, tilt: float = 0.0) -> float:
        """The penetration (m) of the edge's middle at a force (N), on a part of that
        curvature (1/m; above the table's last, its value), the axle tilted by `tilt`
        (rad) against the surface."""
        if not (np.isfinite(curvature) and curvature >= 0.0):
            raise AfpInputError(f"curvature {curvature!r} must be ≥ 0 (1/m)")
        curvature = min(curvature, CURVATURES[-1])  # tighter curves: the last row's value
        tilt = abs(tilt)
        if tilt > TILTS[-1]:
            raise AfpInputError(
                f"the roller's axle is {np.degrees(tilt):.2g}° off the surface at a touch "
                f"(modelled up to {np.degrees(TILTS[-1]):g}°): the part is further off its "
                "placement than registration by touch handles"
            )
        table = _table(*self._key)
        grid = np.zeros(table.shape[:2])
        for i, rows in enumerate(table):
            for j, row in enumerate(rows):
                if not (0.0 < force < row[-1]):
                    raise AfpInputError(
                        f"the roller's compression is tabulated up to {row[-1]:.3g} N; a "
                        f"touch held {force:.3g} N (lower commission.probe_force)"
                    )
                grid[i, j] = np.interp(force, row, DEPTHS)
        return self._bilinear(grid, curvature, tilt)

    @staticmethod
    def _bilinear(grid: np.ndarray, curvature: float, tilt: float) -> float:
        along_tilt = [np.interp(tilt, TILTS, row) for row in grid]
        return float(np.interp(curvature, CURVATURES, along_tilt))
