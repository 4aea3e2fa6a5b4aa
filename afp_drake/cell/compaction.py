"""Compaction under the tow: the hydroelastic pressure across the band, from the plant.

Drake's hydroelastic contact between the compliant roller and the rigid part is a contact
surface (polygons, in world) carrying the pressure field e (Pa), linear on each polygon.
Where the tow is compacted is the band: `band_width` wide (the tows of one course side by
side, 10 mm by default: the planner's spacing), running across the feed along the task
frame's y_T (the planned course's lateral direction, T = [feed, lateral, into the part]),
centred where the tow is: the head feeds it to the roller's middle, so the band's centre
is the contact surface's area centroid (the contact patch's) moved across the feed to the
roller's mid-plane, the contact frame C's lateral position. The two coincide while the
whole roller width presses evenly; where the roller overhangs the part's edge, or tilts,
the pressure centroid moves off the tow's centre and the band's far side shows it. The probe samples
the pressure at `bins` points evenly spaced across the band, on the contact surface: each
point is found in the surface's triangle it lies over, seen along the part's normal (each
polygon cut into a fan of triangles, which carries its linear field exactly), and e is
interpolated there; a point over no triangle is not pressed (0 Pa). About 2 ms a sample
on the bundled blade, the vertices' pressures read one by one from Drake.

    probe = CompactionProbe(plant, roller_geometries, part_geometries, band_width=0.010)

It measures only: no controller reads it, and a run logs its output at the diagnostics
period (`SimulationConfig.ply.log_compaction`), so that it is computed only then.

The check beside the profile: the surface's elastic normal force, Σ e̅ A |n_f · n| over
the triangles of the faces that carry force (e̅ the mean of a triangle's vertex
pressures: exact for a linear field). Drake's discrete solver leaves out the faces where
the roller's pressure gradient lies in the surface (`carries_force`): they hold 1.4 % of
the integrated pressure of the roller pressed at rest on a plate, and no force. Over the
others the integral is the plant's contact force at rest within 0.1 %
(tests/cell/test_compaction.py); rolling, the plant adds the Hunt–Crossley dissipation
(with the rate of penetration: the roller's leading half is compressed as it rolls, its
trailing half relaxes) and friction to it.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, LeafSystem

from afp_drake.errors import AfpInputError

#: Pressure samples across the band (0.5 mm apart on a 10 mm band).
DEFAULT_BINS = 20
#: Drake's discrete solver leaves out a face whose pressure gradient into a compliant body
#: is below this (Pa/m): `carries_force`.
GRADIENT_EPS = 1e-14


def profile_size(bins: int) -> int:
    """The probe's output length: [bins pressures (Pa); elastic normal force (N);
    band centre (3, m); in contact (0/1)]."""
    return bins + 5


def sample_offsets(band_width: float, bins: int) -> np.ndarray:
    """Where across the band the probe samples (m from its centre): bin centres."""
    return (np.arange(bins) + 0.5) / bins * band_width - band_width / 2


class CompactionProbe(LeafSystem):
    """The pressure across the tow band (module doc).

    Input ports:
        contact_results (abstract): the plant's ContactResults.
        normal_W (3): the part's outward unit normal at the desired contact point.
        R_WT (9, row-major): the desired task frame T = [feed, lateral, into the part].
        p_WC (3): the roller contact frame C's position (on the roller's mid-plane), m.
    Output ports:
        profile (bins + 5): the pressures at the `bins` sample points across the band
            (Pa, from y_T's negative side to its positive side), the contact surface's
            elastic normal force along normal_W (N), the band's centre (m, W; module
            doc) and 1.0 if the roller touches the part (else 0.0, and the rest zero).
    No state.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        roller_geometries=(),
        part_geometries=(),
        band_width: float = 0.010,
        bins: int = DEFAULT_BINS,
    ):
        super().__init__()
        if not (np.isfinite(band_width) and 0.0 < band_width <= 0.2):
            raise AfpInputError(
                f"CompactionProbe: band_width = {band_width!r} m must be in (0, 0.2]"
            )
        if not (isinstance(bins, int) and 2 <= bins <= 200):
            raise AfpInputError(f"CompactionProbe: bins = {bins!r} must be an integer in [2, 200]")
        self._roller = {int(g.get_value()) for g in roller_geometries}
        self._part = {int(g.get_value()) for g in part_geometries}
        self._offsets = sample_offsets(band_width, bins)
        self._bins = bins
        self._results = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port().Allocate()
        )
        self._normal = self.DeclareVectorInputPort("normal_W", 3)
        self._R_WT = self.DeclareVectorInputPort("R_WT", 9)
        self._p_WC = self.DeclareVectorInputPort("p_WC", 3)
        self.DeclareVectorOutputPort("profile", profile_size(bins), self._calc)

    def _surfaces(self, results):
        """The roller–part contact surfaces."""
        for i in range(results.num_hydroelastic_contacts()):
            surface = results.hydroelastic_contact_info(i).contact_surface()
            m, n = int(surface.id_M().get_value()), int(surface.id_N().get_value())
            pair = {m, n}
            if (not self._roller or pair & self._roller) and (not self._part or pair & self._part):
                yield surface

    def _calc(self, context: Context, output) -> None:
        out = np.zeros(profile_size(self._bins))
        normal = np.asarray(self._normal.Eval(context))
        R = np.asarray(self._R_WT.Eval(context)).reshape(3, 3)  # row-major
        meshes = [surface_triangles(s) for s in self._surfaces(self._results.Eval(context))]
        if meshes:
            vertices, values, triangles, carried = _joined(meshes)
            profile, force, centre = band_profile(
                vertices,
                values,
                triangles,
                normal,
                R[:, 1],
                self._offsets,
                self._p_WC.Eval(context),
                carried,
            )
            out[: self._bins] = profile
            out[self._bins] = force
            out[self._bins + 1 : self._bins + 4] = centre
            out[self._bins + 4] = 1.0
        output.SetFromVector(out)


def _joined(meshes):
    """One (vertices, values, triangles, carried) from several."""
    if len(meshes) == 1:
        return meshes[0]
    offset, tris = 0, []
    for v, _, t, _ in meshes:
        tris.append(t + offset)
        offset += len(v)
    return (
        np.vstack([m[0] for m in meshes]),
        np.concatenate([m[1] for m in meshes]),
        np.vstack(tris),
        np.concatenate([m[3] for m in meshes]),
    )


def band_centre(centroid, p_mid_W, lateral_W):
    """The band's centre: `centroid` moved along the unit `lateral_W` to the roller's
    mid-plane through `p_mid_W` (rows of points, or one)."""
    centroid = np.asarray(centroid, dtype=float)
    lateral = np.asarray(lateral_W, dtype=float)
    shift = np.sum((np.asarray(p_mid_W, dtype=float) - centroid) * lateral, axis=-1)
    return centroid + np.asarray(shift)[..., None] * lateral


def surface_triangles(surface):
    """A ContactSurface as triangles: its vertices (V×3, W), the pressure at each (V, Pa),
    triangles (T×3 vertex indices) and which of them carry force (T, bool): a triangle
    mesh as it is, each polygon of a polygon mesh as a fan from its first vertex (the field
    is linear on a polygon, so the fan carries it exactly).

    A face carries force where Drake's discrete solver applies it (`carries_force`); the
    others have a pressure but no force."""
    carried = carries_force(surface)
    if surface.is_triangle():
        mesh, field = surface.tri_mesh_W(), surface.tri_e_MN()
        vertices = np.asarray(mesh.vertices(), dtype=float).reshape(-1, 3)
        tris = np.array([[t.vertex(i) for i in range(3)] for t in mesh.triangles()], dtype=int)
        face = np.arange(len(tris))
    else:
        mesh, field = surface.poly_mesh_W(), surface.poly_e_MN()
        vertices = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())], dtype=float)
        data, tris, face, k = mesh.face_data(), [], [], 0
        for f in range(mesh.num_faces()):  # [n, v_0 … v_{n−1}] per polygon
            n = data[k]
            ids = data[k + 1 : k + 1 + n]
            tris += [(ids[0], ids[i], ids[i + 1]) for i in range(1, n - 1)]
            face += [f] * (n - 2)
            k += n + 1
        tris = np.array(tris, dtype=int).reshape(-1, 3)
        face = np.asarray(face, dtype=int)
    values = np.array([field.EvaluateAtVertex(i) for i in range(len(vertices))], dtype=float)
    return vertices, values, tris, carried[face]


def carries_force(surface) -> np.ndarray:
    """Which faces of a ContactSurface Drake's discrete solver applies a force on (F, bool):
    an area above 1e-14 m² and a pressure gradient into each compliant body along the
    face's normal of at least GRADIENT_EPS (a rigid body's counts as infinite). On a face
    where the gradient lies in the surface (a tetrahedron of the roller whose field does
    not grow into it) the solver has no stiffness and leaves the face out, so its pressure
    carries no force (the same tests as the solver's, which builds its contact pairs face
    by face)."""
    faces = range(surface.num_faces())
    out = np.fromiter((surface.area(f) > 1e-14 for f in faces), dtype=bool, count=len(faces))
    n = np.array([surface.face_normal(f) for f in faces]).reshape(-1, 3)
    for has, grad, sign in (
        (surface.HasGradE_M(), surface.EvaluateGradE_M_W, 1.0),
        (surface.HasGradE_N(), surface.EvaluateGradE_N_W, -1.0),
    ):
        if has:  # a rigid body's gradient is infinite
            g = np.array([grad(f) for f in faces]).reshape(-1, 3)
            out &= sign * np.einsum("ij,ij->i", g, n) >= GRADIENT_EPS
    return out


def band_profile(
    vertices, values, triangles, normal_W, lateral_W, offsets, p_mid_W=None, carried=None
):
    """The pressure at the sample points across the band, the elastic normal force and
    the band centre, from a contact surface as triangles (`surface_triangles`).

    normal_W: the part's outward normal (the force is taken along it, positive pressing);
    lateral_W: the band's across direction (projected onto the tangent plane here);
    offsets: the sample points' distances from the centre along it (m);
    p_mid_W: a point of the roller's mid-plane (C): the band's centre is the surface's
        area centroid moved along the lateral direction to its plane (None: the centroid);
    carried: which triangles carry force (`surface_triangles`; None: all). The force is
        the pressure integrated over those; the profile reads the whole field.

    Each sample point is found in the triangle it lies over, seen along the normal (the
    contact surface is a graph over the tangent plane: a patch a few millimetres long on a
    part curved over decimetres), and the pressure interpolated linearly in it."""
    n = np.asarray(normal_W, float)
    n = n / np.linalg.norm(n)
    lat = np.asarray(lateral_W, float) - (np.asarray(lateral_W, float) @ n) * n
    lat /= np.linalg.norm(lat)
    feed = np.cross(lat, n)
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    cross = np.cross(b - a, c - a)
    area2 = np.linalg.norm(cross, axis=1)  # twice each triangle's area
    mean_p = values[triangles].mean(axis=1)
    weight = np.abs(cross @ n) if carried is None else np.abs(cross @ n) * carried
    force = float(0.5 * np.sum(mean_p * weight))
    centroids = (a + b + c) / 3.0
    centre = (area2 @ centroids) / area2.sum()
    if p_mid_W is not None:
        centre = band_centre(centre, p_mid_W, lat)
    # the triangles in the tangent plane's coordinates (feed, lateral) about the centre
    basis = np.column_stack([feed, lat])
    A, B, C = ((x - centre) @ basis for x in (a, b, c))
    pts = np.column_stack([np.zeros(len(offsets)), offsets])  # (S, 2)
    # barycentric coordinates of every sample point in every triangle (T, S)
    v0, v1 = B - A, C - A
    det = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    ok = np.abs(det) > 1e-18
    det = np.where(ok, det, 1.0)
    d = pts[None, :, :] - A[:, None, :]
    l1 = (d[..., 0] * v1[:, None, 1] - d[..., 1] * v1[:, None, 0]) / det[:, None]
    l2 = (v0[:, None, 0] * d[..., 1] - v0[:, None, 1] * d[..., 0]) / det[:, None]
    l0 = 1.0 - l1 - l2
    eps = -1e-9
    inside = ok[:, None] & (l0 >= eps) & (l1 >= eps) & (l2 >= eps)
    p = values[triangles]
    interp = l0 * p[:, 0, None] + l1 * p[:, 1, None] + l2 * p[:, 2, None]
    found = inside.any(axis=0)
    first = np.argmax(inside, axis=0)
    profile = np.where(found, interp[first, np.arange(len(offsets))], 0.0)
    return np.maximum(profile, 0.0), force, centre
