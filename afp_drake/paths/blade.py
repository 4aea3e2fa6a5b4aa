"""The bundled part: a wind-turbine blade section lofted from NACA 4-digit airfoils.

The paper's blade (SolidWorks) is not public, so the project generates its own, reproducibly
(docs/design.md §4): NACA 4415 at the root (chord 0.30 m,
twist +5°) lofted linearly to NACA 4412 at the tip (chord 0.24 m, twist 0°), closed trailing
edge, span 0.40 m, twist about the quarter-chord line.

Part frame P (metres): x chordwise (leading edge → trailing edge), y spanwise (root → tip),
z through the thickness with the suction skin (the convex layup skin) facing +z. The origin
is the centre of the mesh's axis-aligned bounding box, so a placement X_WP puts the blade's
centre at p_WP.

`afp-drake blade --out data/blade_section.stl` writes the bundled file; the same parameters
always give the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import write_binary_stl


@dataclass(frozen=True)
class BladeParams:
    """Geometry and resolution of the lofted blade section (lengths in metres, angles in
    degrees).

    The loft is linear in the span fraction eta ∈ [0, 1] (root → tip) for the NACA
    parameters (max camber, its position, thickness), the chord and the twist. Positive
    twist turns the leading edge up (+z) about the quarter-chord line, i.e. nose up.

    The default resolution (400 points a section, a station every 5 mm) gives 64,796
    triangles (3.2 MB of binary STL): the benchmark size, and fine enough that the facets
    are within about a micrometre of the exact loft.
    """

    root_naca: str = "4415"
    tip_naca: str = "4412"
    root_chord: float = 0.30
    tip_chord: float = 0.24
    root_twist_deg: float = 5.0
    tip_twist_deg: float = 0.0
    span: float = 0.40
    #: Twist axis position as a fraction of the chord from the leading edge.
    twist_axis_chord_fraction: float = 0.25
    #: Points around each section (even; cosine-spaced, dense at both edges).
    points_per_section: int = 400
    #: Sections along the span (the stations are span / (n_sections - 1) apart).
    n_sections: int = 81

    def validate(self) -> None:
        """Raises AfpInputError naming the first field that cannot be used."""
        for name in ("root_naca", "tip_naca"):
            naca_parameters(getattr(self, name))
        for name in ("root_chord", "tip_chord", "span"):
            if not getattr(self, name) > 0.0:
                raise AfpInputError(f"BladeParams.{name} = {getattr(self, name)} must be > 0")
        if not 0.0 <= self.twist_axis_chord_fraction <= 1.0:
            raise AfpInputError("BladeParams.twist_axis_chord_fraction must be in [0, 1]")
        if self.points_per_section < 8 or self.points_per_section % 2:
            raise AfpInputError(
                f"BladeParams.points_per_section = {self.points_per_section} must be even "
                "and at least 8"
            )
        if self.n_sections < 2:
            raise AfpInputError(f"BladeParams.n_sections = {self.n_sections} must be >= 2")


def naca_parameters(code: str) -> tuple[float, float, float]:
    """Returns (m, p, t) of a NACA 4-digit code: max camber and thickness as fractions of
    the chord, p the chordwise position of the max camber (fraction). "4415" → (0.04, 0.4,
    0.15)."""
    if len(code) != 4 or not code.isdigit():
        raise AfpInputError(f"NACA code {code!r} is not a 4-digit code such as '4415'")
    m, p, t = int(code[0]) / 100.0, int(code[1]) / 10.0, int(code[2:]) / 100.0
    if t <= 0.0:
        raise AfpInputError(f"NACA code {code!r} has zero thickness")
    if (m > 0.0) != (p > 0.0):
        raise AfpInputError(f"NACA code {code!r}: camber and its position must both be set")
    return m, p, t


def naca4_section(m: float, p: float, t: float, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """One closed NACA 4-digit section of unit chord as a loop of `n_points` 2-D points.

    The loop starts at the leading edge (0, 0), runs along the upper (suction) surface to
    the trailing edge (1, 0) and back along the lower surface; neither end point repeats.
    Chordwise stations are cosine-spaced (dense at both edges, where curvature is high).
    The thickness polynomial uses -0.1036 for the last coefficient, which closes the
    trailing edge exactly.

    Returns:
        (x, z), each of shape (n_points,), in chord lengths.
    """
    k = n_points // 2
    xc = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, k + 1)))
    yt = (
        5.0
        * t
        * (0.2969 * np.sqrt(xc) - 0.1260 * xc - 0.3516 * xc**2 + 0.2843 * xc**3 - 0.1036 * xc**4)
    )
    yt[[0, -1]] = 0.0  # exact closure (the polynomial leaves ~1e-17 at x = 1)
    if m > 0.0:
        front = xc < p
        yc = np.where(
            front,
            m / p**2 * (2 * p * xc - xc**2),
            m / (1 - p) ** 2 * ((1 - 2 * p) + 2 * p * xc - xc**2),
        )
        dyc = np.where(front, 2 * m / p**2 * (p - xc), 2 * m / (1 - p) ** 2 * (p - xc))
    else:
        yc = np.zeros_like(xc)
        dyc = np.zeros_like(xc)
    theta = np.arctan(dyc)
    xu, zu = xc - yt * np.sin(theta), yc + yt * np.cos(theta)
    xl, zl = xc + yt * np.sin(theta), yc - yt * np.cos(theta)
    # Upper: LE .. TE (k + 1 points); lower: back from just before TE to just after LE.
    x = np.concatenate([xu, xl[-2:0:-1]])
    z = np.concatenate([zu, zl[-2:0:-1]])
    return x, z


def section_at(params: BladeParams, eta: float | np.ndarray, n_points: int) -> np.ndarray:
    """The lofted section(s) at span fraction(s) `eta`, in the unshifted loft frame.

    The loft frame has the twist axis (the quarter-chord line by default) at x = 0, z = 0
    and the root at y = 0; `make_blade_mesh` then moves the bounding-box centre to the
    origin.

    Returns:
        (len(eta), n_points, 3) points in metres (or (n_points, 3) for a scalar eta).
    """
    etas = np.atleast_1d(np.asarray(eta, dtype=float))
    m0, p0, t0 = naca_parameters(params.root_naca)
    m1, p1, t1 = naca_parameters(params.tip_naca)
    out = np.empty((len(etas), n_points, 3))
    for j, e in enumerate(etas):
        m, p, t = m0 + e * (m1 - m0), p0 + e * (p1 - p0), t0 + e * (t1 - t0)
        x, z = naca4_section(m, p, t, n_points)
        chord = params.root_chord + e * (params.tip_chord - params.root_chord)
        twist = np.radians(
            params.root_twist_deg + e * (params.tip_twist_deg - params.root_twist_deg)
        )
        xs = chord * (x - params.twist_axis_chord_fraction)
        zs = chord * z
        # R_y(twist): a positive twist lifts the leading edge (xs < 0) towards +z.
        c, s = np.cos(twist), np.sin(twist)
        out[j, :, 0] = c * xs + s * zs
        out[j, :, 1] = e * params.span
        out[j, :, 2] = -s * xs + c * zs
    return out if np.ndim(eta) else out[0]


def _cap_triangles(n_points: int) -> np.ndarray:
    """Triangulates one section loop (indices into it) by pairing the upper and lower
    point at each chordwise station: thin, convex quads, so the cap is valid although the
    cambered section is not convex. Returns (n_points - 2, 3) indices of a `naca4_section`
    loop, wound so that the cap's normal points along -y."""
    k = n_points // 2
    upper = np.arange(k + 1)  # u_0 = LE .. u_k = TE
    lower = np.concatenate([[0], np.arange(n_points - 1, k, -1), [k]])  # l_0 = LE .. l_k = TE
    tris = [(upper[0], lower[1], upper[1])]
    for i in range(1, k - 1):
        tris.append((upper[i], lower[i + 1], upper[i + 1]))
        tris.append((upper[i], lower[i], lower[i + 1]))
    tris.append((upper[k - 1], lower[k - 1], upper[k]))
    return np.asarray(tris, dtype=np.int64)


def make_blade_mesh(params: BladeParams | None = None) -> trimesh.Trimesh:
    """Builds the closed, watertight, outward-wound blade mesh in the part frame (metres).

    Side faces join consecutive sections quad by quad; the root and tip are closed by
    planar caps. Deterministic: the same parameters give bit-identical arrays.
    """
    params = params or BladeParams()
    params.validate()
    n_pts, n_sec = params.points_per_section, params.n_sections
    sections = section_at(params, np.linspace(0.0, 1.0, n_sec), n_pts)
    vertices = sections.reshape(-1, 3)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    vertices = vertices - 0.5 * (lo + hi)

    # Side quads (j, i) → (j, i+1) → (j+1, i+1) → (j+1, i), split along one diagonal.
    j, i = np.meshgrid(np.arange(n_sec - 1), np.arange(n_pts), indexing="ij")
    a = j * n_pts + i
    b = j * n_pts + (i + 1) % n_pts
    c = b + n_pts
    d = a + n_pts
    # The loop runs LE → upper → TE → lower: counter-clockwise seen from +y (the z x
    # plane is right-handed about y), so (a, b, c) with b along the loop and d along +y
    # faces out of the part.
    side = np.concatenate(
        [np.stack([a, b, c], axis=-1).reshape(-1, 3), np.stack([a, c, d], axis=-1).reshape(-1, 3)]
    )
    cap = _cap_triangles(n_pts)
    root_cap = cap  # faces -y at the root
    tip_cap = cap[:, ::-1] + (n_sec - 1) * n_pts  # faces +y at the tip
    faces = np.concatenate([side, root_cap, tip_cap])
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def stl_header(params: BladeParams) -> str:
    """The 80-byte STL header text: what the file is, no timestamp (byte-identical runs)."""
    return (
        f"afp_drake blade NACA{params.root_naca}->{params.tip_naca} "
        f"c{params.root_chord:g}-{params.tip_chord:g} tw{params.root_twist_deg:g}/"
        f"{params.tip_twist_deg:g}deg span{params.span:g} m"
    )


def write_blade_stl(path: str | Path, params: BladeParams | None = None) -> trimesh.Trimesh:
    """Writes the blade as binary STL in metres (`afp-drake blade`); returns its mesh."""
    params = params or BladeParams()
    mesh = make_blade_mesh(params)
    write_binary_stl(path, mesh.vertices, mesh.faces, header=stl_header(params))
    return mesh
