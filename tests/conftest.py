"""Analytic test parts, built at fine resolution so that the facets are within about a
micrometre of the exact surface (the tolerances in the tests are 5 µm and 0.1°)."""

import numpy as np
import pytest
import trimesh
from scipy.spatial import Delaunay

from afp_drake.paths.mesh_io import write_binary_stl

CYLINDER_R = 0.1
SPHERE_R = 0.12
PLANE_SLOPES = (np.tan(np.radians(20.0)), np.tan(np.radians(10.0)))  # z = a x + b y + c
PLANE_C = 0.01


def grid_faces(n_u: int, n_v: int) -> np.ndarray:
    """Two triangles per quad of an n_u × n_v vertex grid (vertex index i·n_v + j)."""
    i, j = np.meshgrid(np.arange(n_u - 1), np.arange(n_v - 1), indexing="ij")
    a = (i * n_v + j).ravel()
    b, c, d = a + n_v, a + n_v + 1, a + 1
    return np.concatenate([np.c_[a, b, c], np.c_[a, c, d]])


def facing_up(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if mesh.face_normals[:, 2].mean() < 0:
        mesh.invert()
    return mesh


def cylinder_patch(
    half_angle_deg: float = 70.0,
    n_theta: int = 1400,
    y_rows: np.ndarray | None = None,
) -> trimesh.Trimesh:
    """Open patch of a cylinder of radius CYLINDER_R about the y axis, ±half_angle from
    +z. The default rows (17 over 0.1037 m) are not aligned with the 10 mm planes."""
    theta = np.radians(np.linspace(-half_angle_deg, half_angle_deg, n_theta + 1))
    y = np.linspace(0.0, 0.1037, 17) if y_rows is None else np.asarray(y_rows)
    t, yy = np.meshgrid(theta, y, indexing="ij")
    v = np.c_[CYLINDER_R * np.sin(t).ravel(), yy.ravel(), CYLINDER_R * np.cos(t).ravel()]
    mesh = trimesh.Trimesh(v, grid_faces(len(theta), len(y)), process=False)
    if (mesh.face_normals * mesh.triangles_center).sum(axis=1).mean() < 0:
        mesh.invert()  # outward
    return mesh


def tilted_plane(n_points: int = 6000, seed: int = 1) -> trimesh.Trimesh:
    """Unstructured (Delaunay of random points) mesh of the plane z = a x + b y + c."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = -0.1, 0.1, 0.0, 0.0837
    pts = np.c_[rng.uniform(x0, x1, n_points), rng.uniform(y0, y1, n_points)]
    bx, by = np.linspace(x0, x1, 80), np.linspace(y0, y1, 40)
    border = np.r_[
        np.c_[bx, np.full_like(bx, y0)],
        np.c_[bx, np.full_like(bx, y1)],
        np.c_[np.full_like(by, x0), by],
        np.c_[np.full_like(by, x1), by],
    ]
    pts = np.unique(np.r_[pts, border], axis=0)
    a, b = PLANE_SLOPES
    v = np.c_[pts, a * pts[:, 0] + b * pts[:, 1] + PLANE_C]
    return facing_up(v, Delaunay(pts).simplices)


def sphere_cap(cap_deg: float = 50.0, h: float = 0.8e-3) -> trimesh.Trimesh:
    """Cap (polar angle ≤ cap_deg) of a sphere of radius SPHERE_R centred at the origin:
    a hexagonal lattice of spacing h in xy, lifted onto the sphere, Delaunay-triangulated."""
    r_max = SPHERE_R * np.sin(np.radians(cap_deg))
    rows = []
    for k, y in enumerate(np.arange(-r_max, r_max + h, h * np.sqrt(3) / 2)):
        x = np.arange(-r_max, r_max + h, h) + (h / 2 if k % 2 else 0.0)
        rows.append(np.c_[x, np.full_like(x, y)])
    pts = np.vstack(rows)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= r_max]
    v = np.c_[pts, np.sqrt(SPHERE_R**2 - (pts**2).sum(axis=1))]
    return facing_up(v, Delaunay(pts).simplices)


def plate(x: np.ndarray, y: np.ndarray) -> trimesh.Trimesh:
    """Structured open plate z = f(x, y) with vertex rows at the given x and y."""
    xx, yy = np.meshgrid(x, y, indexing="ij")
    z = 0.02 * np.sin(np.pi * xx / 0.25) * (1.0 + yy) + 0.01 * yy
    v = np.c_[xx.ravel(), yy.ravel(), z.ravel()]
    return facing_up(v, grid_faces(len(x), len(y)))


#: Plate rows one tow width apart (0 … 0.2 m) plus margin rows, so the strip planes
#: (centred on the part) fall exactly on rows and no end plane needs an inset.
PLATE_Y = np.r_[-0.003, np.arange(21) * 0.01, 0.203]
PLATE_X = 0.1 * np.sin(np.linspace(-np.pi / 2, np.pi / 2, 121))  # uneven spacing


def save(mesh: trimesh.Trimesh, path) -> str:
    write_binary_stl(path, mesh.vertices, mesh.faces)
    return str(path)


@pytest.fixture(scope="session")
def stl_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("meshes")


@pytest.fixture(scope="session")
def cylinder_stl(stl_dir):
    return save(cylinder_patch(), stl_dir / "cylinder.stl")


@pytest.fixture(scope="session")
def plane_stl(stl_dir):
    return save(tilted_plane(), stl_dir / "plane.stl")


@pytest.fixture(scope="session")
def sphere_stl(stl_dir):
    return save(sphere_cap(), stl_dir / "sphere.stl")


@pytest.fixture(scope="session")
def plate_stl(stl_dir):
    return save(plate(PLATE_X, PLATE_Y), stl_dir / "plate.stl")


@pytest.fixture
def write(tmp_path):
    """write(name, text): a file of that text in the test's folder; its path."""

    def _write(name, text):
        path = tmp_path / name
        path.write_text(text)
        return path

    return _write
