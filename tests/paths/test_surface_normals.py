"""Corner normals honour the crease angle in degrees: a roof of two faces is smoothed across
its ridge below the crease angle and kept sharp above it (analytic answers)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake.paths.surface_normals import (
    DEFAULT_CREASE_DEG,
    corner_normals,
    face_normals,
    interpolate,
)


def roof(dihedral_deg: float):
    """Two unit triangles sharing the ridge along y, their normals `dihedral_deg` apart
    (each tilted half of it from +z, towards −x and +x)."""
    half = np.radians(dihedral_deg) / 2.0
    vertices = np.array(
        [
            [0.0, 0.0, 0.0],  # ridge
            [0.0, 1.0, 0.0],  # ridge
            [-np.cos(half), 0.5, -np.sin(half)],  # left eave
            [np.cos(half), 0.5, -np.sin(half)],  # right eave
        ]
    )
    faces = np.array([[0, 1, 2], [0, 3, 1]])  # both wound to face up
    return vertices, faces, face_normals(vertices, faces)


def test_roof_normals_are_the_analytic_ones():
    _, _, n = roof(50.0)
    half = np.radians(25.0)
    assert_allclose(n[0], [-np.sin(half), 0.0, np.cos(half)], atol=1e-12)
    assert_allclose(n[1], [np.sin(half), 0.0, np.cos(half)], atol=1e-12)


@pytest.mark.parametrize(
    "dihedral_deg, crease_deg, smoothed",
    [
        (30.0, DEFAULT_CREASE_DEG, True),  # 30° < 45°: one smooth surface
        (50.0, DEFAULT_CREASE_DEG, False),  # 50° > 45° (but < 45 rad's 58°): a crease
        (20.0, 10.0, False),  # 20° > 10° (cos 10 rad < 0 would let every face in)
        (20.0, 30.0, True),
    ],
)
def test_ridge_is_smoothed_only_below_the_crease_angle_in_degrees(
    dihedral_deg, crease_deg, smoothed
):
    vertices, faces, normals = roof(dihedral_deg)
    corners = corner_normals(vertices, faces, normals, np.array([0]), crease_deg)
    ridge = corners[0, 0]  # face 0's corner at the ridge vertex 0
    eave = corners[0, 2]  # vertex 2 belongs to face 0 alone
    assert_allclose(eave, normals[0], atol=1e-12)
    if smoothed:  # equal angles at the ridge vertex: the mean of the two normals, +z
        assert_allclose(ridge, [0.0, 0.0, 1.0], atol=1e-12)
    else:
        assert_allclose(ridge, normals[0], atol=1e-12)


def test_phong_interpolation_is_unit_and_exact_at_the_corners():
    vertices, faces, normals = roof(30.0)
    corners = corner_normals(vertices, faces, normals, np.array([0, 1]))
    at_corners = interpolate(np.repeat(corners[:1], 3, axis=0), np.eye(3))
    assert_allclose(at_corners, corners[0], atol=1e-12)
    middle = interpolate(corners, np.full((2, 3), 1.0 / 3.0))
    assert_allclose(np.linalg.norm(middle, axis=1), 1.0, atol=1e-12)
