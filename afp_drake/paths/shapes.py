"""Analytic parts to try the tool on without an STL of your own: closed solids whose top
is a height field z = f(x, y) (the layup skin, facing +z) over a rectangle, with a flat
or following bottom, written as binary STL in metres or millimetres.

    cylinder_section("cyl.stl", radius=0.5)        # a convex cylinder section, m
    curved_sheet("sheet.stl", amplitude=0.01)      # a gently curved sheet
    trough("mould.stl", radius=0.8, units="mm")    # a concave mould, mm
    airfoil_section("wing.stl", naca="2412")       # an airfoil's suction skin

The tests make their parts with these; `benchmarks/own_parts.py` uses them with other
sizes for parts the tests have not seen.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_io import write_binary_stl

_SCALE = {"m": 1.0, "mm": 1000.0}


def heightfield_solid(
    path: str | Path,
    top: Callable[[np.ndarray, np.ndarray], np.ndarray],
    size: tuple[float, float] = (0.30, 0.30),
    thickness: float | Callable[[np.ndarray, np.ndarray], np.ndarray] = 0.01,
    resolution: float = 0.005,
    units: str = "m",
) -> Path:
    """A closed solid: top z = top(x, y), bottom top − thickness, over |x| ≤ size[0]/2,
    |y| ≤ size[1]/2 (metres), side walls between them; written in `units`."""
    if units not in _SCALE:
        raise AfpInputError(f"units = {units!r}; use 'm' or 'mm'")
    if not (len(size) == 2 and all(np.isfinite(size)) and min(size) > 0):
        raise AfpInputError(f"size = {size} must be two lengths > 0 (m)")
    if not (np.isfinite(resolution) and 0 < resolution <= min(size)):
        raise AfpInputError(f"resolution = {resolution} must be in (0, {min(size)}] m")
    nx = max(2, int(np.ceil(size[0] / resolution)) + 1)
    ny = max(2, int(np.ceil(size[1] / resolution)) + 1)
    x, y = np.meshgrid(
        np.linspace(-size[0] / 2, size[0] / 2, nx),
        np.linspace(-size[1] / 2, size[1] / 2, ny),
        indexing="ij",
    )
    zt = top(x, y)
    h = thickness(x, y) if callable(thickness) else np.full_like(x, thickness)
    zb = zt - np.maximum(h, 1e-4)
    top_v = np.stack([x, y, zt], axis=-1).reshape(-1, 3)
    bot_v = np.stack([x, y, zb], axis=-1).reshape(-1, 3)
    vertices = np.concatenate([top_v, bot_v])
    n = nx * ny
    idx = np.arange(n).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    quads = np.stack([a, b, c, d], axis=-1).reshape(-1, 4)
    top_f = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])  # +z outward
    bot_f = top_f[:, ::-1] + n
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])
    r0, r1 = ring, np.roll(ring, -1)
    side = np.concatenate(
        [np.stack([r0, r0 + n, r1], axis=1), np.stack([r1, r0 + n, r1 + n], axis=1)]
    )
    faces = np.concatenate([top_f, bot_f, side])
    # The ring runs counter-clockwise seen from +z, so the side faces point outward.
    return write_binary_stl(path, vertices * _SCALE[units], faces, header="afp_drake shape")


def _cylinder(radius, size, sign, thickness, resolution, units, path) -> Path:
    """A cylinder's outside (sign +1) or inside (−1) with its axis along y, top at z = 0
    (outside) or its lowest line at z = 0 (inside)."""
    if size[0] / 2 >= radius:
        raise AfpInputError(f"size[0] = {size[0]} m must be below the diameter {2 * radius} m")
    return heightfield_solid(
        path,
        lambda x, y: (
            np.sqrt(radius**2 - x**2) - radius if sign > 0 else radius - np.sqrt(radius**2 - x**2)
        ),
        size,
        thickness,
        resolution,
        units,
    )


def cylinder_section(
    path: str | Path,
    radius: float = 0.5,
    size: tuple[float, float] = (0.28, 0.30),
    thickness: float = 0.01,
    units: str = "m",
    resolution: float = 0.005,
) -> Path:
    """A convex cylinder section, axis along y: z = √(R² − x²) − R (top at z = 0)."""
    return _cylinder(radius, size, 1.0, thickness, resolution, units, path)


def curved_sheet(
    path: str | Path,
    amplitude: float = 0.01,
    size: tuple[float, float] = (0.30, 0.26),
    thickness: float = 0.005,
    units: str = "m",
    resolution: float = 0.005,
) -> Path:
    """A gently doubly curved sheet: z = a·cos(πx/L_x)·cos(πy/L_y) (a low dome)."""
    lx, ly = size
    return heightfield_solid(
        path,
        lambda x, y: amplitude * np.cos(np.pi * x / lx) * np.cos(np.pi * y / ly),
        size,
        thickness,
        resolution,
        units,
    )


def trough(
    path: str | Path,
    radius: float = 0.8,
    size: tuple[float, float] = (0.26, 0.28),
    thickness: float = 0.01,
    units: str = "m",
    resolution: float = 0.005,
) -> Path:
    """A concave mould, a cylinder's inside with its axis along y: z = R − √(R² − x²)."""
    return _cylinder(radius, size, -1.0, thickness, resolution, units, path)


def airfoil_section(
    path: str | Path,
    naca: str = "2412",
    chord: float = 0.30,
    span: float = 0.30,
    resolution: float = 0.004,
    units: str = "m",
) -> Path:
    """A straight wing section: the NACA 4-digit profile's upper and lower skins over the
    chord (x from −chord/2 at the leading edge), extruded along y."""
    if len(naca) != 4 or not naca.isdigit():
        raise AfpInputError(f"naca = {naca!r}; give the 4 digits of a NACA profile, e.g. 2412")
    m, p, t = int(naca[0]) / 100, int(naca[1]) / 10, int(naca[2:]) / 100
    if (m > 0) != (p > 0) or t <= 0:
        raise AfpInputError(
            f"naca = {naca!r}: a cambered profile needs both its camber (1st digit) and its "
            "position (2nd) > 0 (or both 0), and a thickness (last two) > 0"
        )

    def skins(x):
        u = np.clip(x / chord + 0.5, 0.0, 1.0)
        yt = (
            5
            * t
            * (0.2969 * np.sqrt(u) - 0.1260 * u - 0.3516 * u**2 + 0.2843 * u**3 - 0.1036 * u**4)
        )
        if m > 0 and p > 0:
            yc = np.where(
                u < p,
                m / p**2 * (2 * p * u - u**2),
                m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * u - u**2),
            )
        else:
            yc = np.zeros_like(u)
        return chord * (yc + yt), chord * (yc - yt)

    return heightfield_solid(
        path,
        lambda x, y: skins(x)[0],
        (chord, span),
        lambda x, y: skins(x)[0] - skins(x)[1],
        resolution,
        units,
    )
