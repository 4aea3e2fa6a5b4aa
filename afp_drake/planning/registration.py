"""Part registration by touch: where to probe, and the part's pose from the touches.

    plan = plan_probes(part, courses_P, X_WP_nominal, roller, n_skin=9)
    fit = fit_part_pose(touches, part, roller, X_WP_nominal)

A probe is a slow guarded move of the roller towards the part that stops at contact
(`sim.commission_probe`); its touch is the roller's pose X_WC at rest, pressing with the
force it stopped at. The roller is the compliant cylinder as the cell's contact model has
it: a prism on its hydroelastic mesh's 16-gon (`RollerProbe`, axle along y_C), whose
lowest edge (along z_C) and front edge (along x_C) are vertex lines. At a touch, the
middle of that edge sits the roller's compression δ(F, κ, tilt) deep in the part
(`cell.roller_model`). The fit finds the pose X_WP = [R(δθ) R_WP0, p_WP0 + δp] (δθ
roll-pitch-yaw about P's origin, in W) that makes the residuals (the edge's mean signed
distance to the part's mesh + δ) least in the square sense (Gauss–Newton, numerical
Jacobian).

Probes:
* **skin**: on the courses, the tool normal to the surface (as it lays), moving along −n;
* **face**: on a face of the part whose normal is along the direction the skin probes see
  least (on a nearly cylindrical skin, its axis: the end faces of the blade's span), the
  tool pointing down, the roller's front (x_C) moving onto the face.
A plan whose Jacobian cannot see a DoF (smallest singular value below a bound) is an error
that names the DoF.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from scipy.spatial import cKDTree

from afp_drake.errors import AfpInputError

#: Rotations are scaled by this length (m) in the observability check and the report.
ROTATION_LENGTH = 0.1
#: The smallest singular value (m of gap per m or per ROTATION_LENGTH·rad of pose) a
#: probe plan must have in every direction.
MIN_SINGULAR_VALUE = 0.05
#: m: the part's triangles within this of a touch's roller points are searched for the
#: closest point (the pose can be this far off its start within an iteration).
LOCAL_MARGIN = 0.015
#: Each pose parameter's scale in the observability check (m, and rad × ROTATION_LENGTH).
SCALE = np.array([1.0, 1.0, 1.0, ROTATION_LENGTH, ROTATION_LENGTH, ROTATION_LENGTH])
#: Names of the six pose parameters, in the fit's order.
POSE_PARAMETERS = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass
class RollerProbe:
    """The roller as a probe: its cross-section polygon (x, z) in C (vertices in order),
    its width along y_C, sampled every `spacing` along the axle."""

    polygon_xz: np.ndarray  # (N, 2), m, in C
    width: float
    spacing: float = 0.001

    @staticmethod
    def cylinder(radius: float, width: float, sides: int = 16, phase: float = 0.0):
        """A regular polygon of `sides` around the axle through (0, −radius) in C's x–z
        (C is at the roller's lowest point), a vertex at `phase` from straight down."""
        a = phase + np.arange(sides) * 2 * np.pi / sides
        poly = np.column_stack([radius * np.sin(a), -radius + radius * np.cos(a)])
        return RollerProbe(poly, width)

    def feature_points_C(self, vertices) -> np.ndarray:
        """Points on the prism's vertex lines of `vertices` (polygon indices), sampled
        every `spacing` along the axle."""
        ys = np.linspace(-self.width / 2, self.width / 2, int(self.width / self.spacing) + 1)
        poly = self.polygon_xz[list(vertices)]
        px, pz = poly[:, 0], poly[:, 1]
        return np.stack(
            [np.repeat(px, len(ys)), np.tile(ys, len(px)), np.repeat(pz, len(ys))], axis=1
        )

    def nearest_vertex(self, p_C: np.ndarray) -> int:
        """The polygon vertex nearest a roller point (in C)."""
        return int(np.argmin(np.linalg.norm(self.polygon_xz - p_C[[0, 2]], axis=1)))


@dataclass
class Probe:
    """One touch to make: where (on the nominal part, in P), how the tool is held and the
    direction of the guarded move (in P)."""

    name: str
    kind: str  # "skin" or "face"
    p_P: np.ndarray  # the point aimed at, on the part, m
    n_P: np.ndarray  # the part's outward normal there
    R_PC: RotationMatrix  # the tool's orientation, in P
    u_P: np.ndarray  # the guarded move's direction (into the part), unit
    p_C_contact: np.ndarray = field(default_factory=lambda: np.zeros(3))  # roller point, in C
    q: list = field(default_factory=list)  # joint poses above, at and past its start (plan)
    curvature: float = 0.0  # 1/m, of the part along the roller's rolling direction there

    def X_PC_at_touch(self) -> RigidTransform:
        """The tool pose at which the roller's contact point reaches p_P."""
        R = self.R_PC
        return RigidTransform(R, self.p_P - R.matrix() @ self.p_C_contact)


def _tool_rotation(z: np.ndarray, x_hint: np.ndarray) -> RotationMatrix:
    z = z / np.linalg.norm(z)
    x = x_hint - (x_hint @ z) * z
    x /= np.linalg.norm(x)
    return RotationMatrix(np.column_stack([x, np.cross(z, x), z]))


#: 1/m: skin touches go where the course bends less than this (the roller's compression is
#: modelled on parts of radius 0.12 m and more, `cell.roller_model`, and changes by 4 µm
#: from a flat part to that; tighter curves take the 0.12 m value).
MAX_PROBE_CURVATURE = 1.0 / 0.05


def skin_probes(courses_P, roller: RollerProbe, n: int) -> list[Probe]:
    """`n` touches spread over the courses (in P: positions, normals, tangents), the tool
    as it lays there, where the course bends less than MAX_PROBE_CURVATURE; the roller's
    lowest vertex line touches."""
    if n < 3:
        raise AfpInputError(f"commission.probes_skin = {n}: at least 3 touches on the skin")
    k_rows = int(np.ceil(np.sqrt(n)))
    rows = np.unique(np.linspace(0, len(courses_P) - 1, k_rows + 2)[1:-1].round().astype(int))
    probes = []
    lowest = roller.polygon_xz[np.argmax(roller.polygon_xz[:, 1])]  # z_C points into the part
    per_row = int(np.ceil(n / len(rows)))
    for r in rows:
        c = courses_P[r]
        pos, nrm_all = np.asarray(c.positions), np.asarray(c.normals)
        s_arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
        kappa = np.linalg.norm(np.gradient(nrm_all, s_arc, axis=0), axis=1)
        flat = np.nonzero(
            (kappa < MAX_PROBE_CURVATURE) & (s_arc > 0.02) & (s_arc < s_arc[-1] - 0.02)
        )[0]
        if len(flat) == 0:
            continue
        for f in np.linspace(0.15, 0.85, per_row):
            if len(probes) == n:
                break
            target = f * s_arc[-1]  # that far along the course, or the nearest allowed
            i = int(flat[np.argmin(np.abs(s_arc[flat] - target))])
            p, nrm, t = pos[i], nrm_all[i], c.tangents[i]
            probes.append(
                Probe(
                    name=f"skin {c.name} at {s_arc[i] * 1e3:.0f} mm",
                    kind="skin",
                    p_P=np.asarray(p, dtype=float),
                    n_P=np.asarray(nrm, dtype=float),
                    R_PC=_tool_rotation(-np.asarray(nrm), np.asarray(t, dtype=float)),
                    u_P=-np.asarray(nrm, dtype=float),
                    p_C_contact=np.array([lowest[0], 0.0, lowest[1]]),
                    curvature=float(kappa[i]),
                )
            )
    if len(probes) < 3:
        raise AfpInputError(
            f"part registration: {len(probes)} places on the courses bend less than "
            f"{1 / MAX_PROBE_CURVATURE:g} m in radius; the skin cannot be probed"
        )
    return probes


def face_probes(
    part: trimesh.Trimesh, direction_P: np.ndarray, down_P: np.ndarray, roller, n: int = 2
) -> list[Probe]:
    """Touches on the part's faces whose outward normal is along ±`direction_P`, the
    tool pointing along `down_P` (the world's down, in P) and its front (x_C) onto the
    face: on the flattest and largest patch, `n` touches across it. Empty where the part
    has no such face (an open sheet: its edges are not probed)."""
    d = np.asarray(direction_P, dtype=float)
    d /= np.linalg.norm(d)
    front = roller.polygon_xz[np.argmax(roller.polygon_xz[:, 0])]
    out = []
    for sign in (1.0, -1.0):
        normals = part.face_normals
        faces = np.nonzero(normals @ (sign * d) > 0.95)[0]
        if len(faces) == 0:
            continue
        centres = part.triangles_center
        # the farthest such face's plane: the faces coplanar with it
        f0 = faces[np.argmax(centres[faces] @ (sign * d))]
        n0 = normals[f0]
        on = faces[
            (normals[faces] @ n0 > 0.9999) & (np.abs((centres[faces] - centres[f0]) @ n0) < 1e-4)
        ]
        z = -np.asarray(down_P, dtype=float)
        z -= (z @ n0) * n0  # tool axis ⊥ the face
        if np.linalg.norm(z) < 0.5:
            continue
        z /= np.linalg.norm(z)
        across = np.cross(n0, z)
        tri_2d = np.stack([part.triangles[on] @ z, part.triangles[on] @ across], axis=2)
        h, w = tri_2d[:, :, 0].ravel(), tri_2d[:, :, 1].ravel()
        height = h.max() - h.min()
        if height < 0.006:
            continue
        # candidate touch points where the roller's front line (its width across, 5 mm
        # above and below) lies on the face
        hs = np.linspace(h.min(), h.max(), 13)[1:-1]
        ws = np.linspace(w.min(), w.max(), 41)[1:-1]
        grid = np.array([(a, b) for a in hs for b in ws])
        offsets = np.array(
            [(dh, dw) for dh in (-1.0, 0.0, 1.0) for dw in np.linspace(-0.5, 0.5, 5)]
        ) * np.array([min(0.005, 0.3 * height), roller.width + 0.004])
        inside = _inside_triangles(
            (grid[:, None, :] + offsets[None, :, :]).reshape(-1, 2), tri_2d
        ).reshape(len(grid), len(offsets))
        ok = grid[inside.all(axis=1)]
        if len(ok) == 0:
            continue
        # the n touches spread across: quantiles of the across coordinate, each at the
        # height nearest the middle of where the face is that wide
        picks = []
        for f in np.linspace(0.2, 0.8, n) if n > 1 else [0.5]:
            target = np.quantile(ok[:, 1], f)
            col = ok[np.abs(ok[:, 1] - target) <= np.abs(ok[:, 1] - target).min() + 1e-12]
            picks.append((float(np.median(col[:, 0])), float(col[0, 1])))
        plane = float(centres[f0] @ n0)
        for k, (ph, pw) in enumerate(picks):
            p = ph * z + pw * across
            p += (plane - p @ n0) * n0  # on the face's plane
            R = _tool_rotation(-z, -n0)  # z_C down, x_C onto the face
            out.append(
                Probe(
                    name=f"face {'+' if sign > 0 else '−'}{k + 1}",
                    kind="face",
                    p_P=p,
                    n_P=n0.copy(),
                    R_PC=R,
                    u_P=-n0,
                    p_C_contact=np.array([front[0], 0.0, front[1]]),
                )
            )
    return out


def _inside_triangles(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Whether each 2-D point lies in any of the 2-D triangles (M × 3 × 2)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    v0, v1 = b - a, c - a
    d = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    good = np.abs(d) > 1e-15
    a, v0, v1, d = a[good], v0[good], v1[good], d[good]
    r = points[:, None, :] - a[None, :, :]
    u = (r[..., 0] * v1[:, 1] - r[..., 1] * v1[:, 0]) / d
    v = (v0[:, 0] * r[..., 1] - v0[:, 1] * r[..., 0]) / d
    return ((u >= 0) & (v >= 0) & (u + v <= 1)).any(axis=1)


def side_directions(part: trimesh.Trimesh, down_P: np.ndarray, min_area: float = 2e-4):
    """The normals (in P, one of each ± pair) of the part's planar side faces: patches of
    coplanar triangles of at least `min_area` (m²) whose normal is within 45° of
    horizontal (down_P: the world's down, in P)."""
    normals, areas = part.face_normals, part.area_faces
    down = np.asarray(down_P, dtype=float) / np.linalg.norm(down_P)
    side = np.abs(normals @ down) < np.sqrt(0.5)
    out: list[np.ndarray] = []
    order = np.argsort(-areas)
    for f in order[side[order]]:
        n = normals[f]
        if any(abs(n @ d) > 0.95 for d in out):
            continue
        same = side & (normals @ n > 0.9999)
        if areas[same].sum() >= min_area:
            out.append(n.copy())
    return out


def pose_perturbed(X_WP0: RigidTransform, x: np.ndarray) -> RigidTransform:
    """[R(δθ) R_WP0, p_WP0 + δp] for x = (δp, δθ) (m, rad roll-pitch-yaw in W)."""
    R = RollPitchYaw(x[3:6]).ToRotationMatrix()
    return RigidTransform(R @ X_WP0.rotation(), X_WP0.translation() + np.asarray(x[:3]))


class TouchModel:
    """The roller at a touch pose against the part at a pose: the signed distances of the
    roller's contact line (a vertex line of its polygon, sampled along the axle) to the
    part's surface (its triangles near the line, exact closest points)."""

    def __init__(self, part: trimesh.Trimesh, roller: RollerProbe):
        self.part = part
        self.roller = roller
        self._triangles = np.asarray(part.triangles)
        self._normals = np.asarray(part.face_normals)
        centres = self._triangles.mean(axis=1)
        self._radii = np.linalg.norm(self._triangles - centres[:, None, :], axis=2).max(axis=1)
        self._centres = cKDTree(centres)

    def contact_line(self, p_C_contact: np.ndarray) -> np.ndarray:
        """The vertex line (roller points in C) through the polygon vertex nearest
        `p_C_contact`."""
        return self.roller.feature_points_C([self.roller.nearest_vertex(p_C_contact)])

    def line_gap(self, X_WP: RigidTransform, X_WC: RigidTransform, line_C: np.ndarray) -> float:
        """The mean signed distance (m) of a roller line (in C, the roller at X_WC) to the
        part at X_WP: the gap at the line's middle where the part is flat along it."""
        return float(self.feature_gaps(X_WP, X_WC, line_C).mean())

    def tilt(self, X_WP: RigidTransform, X_WC: RigidTransform, line_C: np.ndarray) -> float:
        """The angle (rad) between a roller line (its direction, in C) and the part's
        surface at the line's middle: how far the roller's edge is off lying flat."""
        # from the gaps at the line's two ends (their last fifth each): the surface as the
        # line sees it, not one facet's normal
        g = self.feature_gaps(X_WP, X_WC, line_C)
        k = max(1, len(g) // 5)
        # the two ends' mean points are this far apart along the line
        width = float(np.linalg.norm(line_C[-k:].mean(axis=0) - line_C[:k].mean(axis=0)))
        return float(np.arcsin(min(1.0, abs(g[:k].mean() - g[-k:].mean()) / width)))

    def feature_gaps(self, X_WP: RigidTransform, X_WC: RigidTransform, f_C: np.ndarray):
        """Signed distances (m, > 0 outside the part) of roller points f_C (in C, the
        roller at X_WC) to the part at X_WP."""
        X_PC = X_WP.inverse() @ X_WC
        feat_P = (X_PC.rotation().matrix() @ f_C.T).T + X_PC.translation()
        centre = feat_P.mean(axis=0)
        reach = float(np.linalg.norm(feat_P - centre, axis=1).max()) + LOCAL_MARGIN
        near = np.asarray(
            self._centres.query_ball_point(centre, reach + self._radii.max()), dtype=int
        )
        near = near[
            np.linalg.norm(self._triangles[near].mean(axis=1) - centre, axis=1) - self._radii[near]
            <= reach
        ]
        if len(near) == 0:
            return np.full(len(feat_P), np.inf)
        P, T = len(feat_P), len(near)
        closest = trimesh.triangles.closest_point(
            np.tile(self._triangles[near], (P, 1, 1)), np.repeat(feat_P, T, axis=0)
        ).reshape(P, T, 3)
        d = np.linalg.norm(closest - feat_P[:, None, :], axis=2)
        k = np.argmin(d, axis=1)
        rows = np.arange(P)
        # outside where the point lies on the outer side of its closest face
        side = ((feat_P - closest[rows, k]) * self._normals[near[k]]).sum(axis=1)
        return np.where(side < 0.0, -d[rows, k], d[rows, k])


@dataclass
class PoseFit:
    X_WP: RigidTransform
    x: np.ndarray  # (δp m, δθ rad) against the starting pose
    sigma: np.ndarray  # 1σ per parameter (m, rad) from the residuals
    residual_rms: float  # m
    residuals: np.ndarray  # per touch, m
    iterations: int
    singular_values: np.ndarray


def pose_jacobian(model: TouchModel, touches_W, X_WP0: RigidTransform, x, lines, step=1e-5):
    """∂(line gap)_i/∂x_j by central differences (rotations in rad), on each touch's
    contact line `lines[i]` (roller points in C)."""
    J = np.zeros((len(touches_W), 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = step
        Xp, Xm = pose_perturbed(X_WP0, x + e), pose_perturbed(X_WP0, x - e)
        J[:, j] = [
            (model.line_gap(Xp, X, w) - model.line_gap(Xm, X, w)) / (2 * step)
            for X, w in zip(touches_W, lines, strict=True)
        ]
    return J


def unseen_dof_message(J: np.ndarray, names) -> str | None:
    """None if every DoF is seen; else which combination of the pose parameters the
    touches cannot see."""
    Js = J / SCALE  # gap per m, and per ROTATION_LENGTH of arc
    _, s, vt = np.linalg.svd(Js)
    if len(s) == 6 and s[-1] >= MIN_SINGULAR_VALUE:
        return None
    v = vt[-1] / np.abs(vt[-1]).max()
    parts = [f"{POSE_PARAMETERS[k]}" for k in np.argsort(-np.abs(v)) if abs(v[k]) > 0.2]
    return (
        f"the probe plan cannot see the part's {' with '.join(parts)} (in the world frame; "
        f"smallest singular value {s[-1] if len(s) == 6 else 0.0:.3g} < "
        f"{MIN_SINGULAR_VALUE:g}; touches: {', '.join(names)}); add touches on faces that "
        "face that way (commission.probes_face) or more skin touches (commission.probes_skin)"
    )


def fit_part_pose(
    model: TouchModel,
    touches_W,
    contacts_C,
    depth_at,
    X_WP0: RigidTransform,
    names,
    iterations: int = 20,
    outer: int = 3,
) -> PoseFit:
    """Gauss–Newton from the starting pose X_WP0 (module doc) on the residuals

        r_i(X_WP) = mean signed distance of the touch's contact line to the part + d_i

    touches_W: the roller's pose X_WC at each touch (pressing, at rest); contacts_C: the
    roller point (in C) each touch was planned to touch with (its lowest or its front
    vertex line); depth_at(i, tilt): d_i, how deep that line's middle sits in the part at
    the touch's force with the axle tilted by `tilt` (rad) against the surface (the
    roller's compression, `cell.roller_model`). The tilts come from the pose found, so
    the fit is run `outer` times, each from the last one's tilts."""
    lines = [model.contact_line(p) for p in contacts_C]
    d = np.array([depth_at(i, 0.0) for i in range(len(touches_W))])

    def residuals(X):
        gaps = [model.line_gap(X, T, w) for T, w in zip(touches_W, lines, strict=True)]
        return np.array(gaps) + d

    x = np.zeros(6)
    it = 0
    for k in range(outer):
        for it in range(1, iterations + 1):
            r = residuals(pose_perturbed(X_WP0, x))
            J = pose_jacobian(model, touches_W, X_WP0, x, lines)
            if it == 1 and k == 0:
                message = unseen_dof_message(J, names)
                if message:
                    raise AfpInputError("part registration: " + message)
            dx, *_ = np.linalg.lstsq(J, -r, rcond=None)
            x = x + dx
            if np.abs(dx[:3]).max() < 1e-9 and np.abs(dx[3:]).max() < 1e-9:
                break
        X = pose_perturbed(X_WP0, x)
        tilts = [model.tilt(X, T, w) for T, w in zip(touches_W, lines, strict=True)]
        d = np.array([depth_at(i, a) for i, a in enumerate(tilts)])
    X = pose_perturbed(X_WP0, x)
    r = residuals(X)
    J = pose_jacobian(model, touches_W, X_WP0, x, lines)
    dof = max(1, len(r) - 6)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    return PoseFit(
        X_WP=X,
        x=x,
        sigma=np.sqrt(np.clip(np.diag(cov), 0.0, None)),
        residual_rms=float(np.sqrt(np.mean(r**2))),
        residuals=r,
        iterations=it,
        singular_values=np.linalg.svd(J, compute_uv=False),
    )


def course_point_error(courses_P, X_a: RigidTransform, X_b: RigidTransform) -> float:
    """The largest distance (m) between the course points placed at X_a and at X_b."""
    pts = np.concatenate([np.asarray(c.positions) for c in courses_P])
    return float(np.linalg.norm((X_a @ pts.T - X_b @ pts.T), axis=0).max())


def rotation_error_deg(X_a: RigidTransform, X_b: RigidTransform) -> float:
    R = X_a.rotation().inverse() @ X_b.rotation()
    return float(np.degrees(R.ToAngleAxis().angle()))
