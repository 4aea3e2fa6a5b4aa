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


def _expected_corner(vertices, faces, normals, f, c, crease_deg):
    """Angle-weighted mean of the normals of the faces around corner c of face f that are
    within the crease angle of f's normal: the definition, one face at a time."""
    v = faces[f, c]
    total = np.zeros(3)
    for g, face in enumerate(faces):
        if v not in face or normals[g] @ normals[f] < np.cos(np.radians(crease_deg)):
            continue
        k = list(face).index(v)
        e1 = vertices[face[(k + 1) % 3]] - vertices[v]
        e2 = vertices[face[(k + 2) % 3]] - vertices[v]
        total += np.arccos(e1 @ e2 / np.linalg.norm(e1) / np.linalg.norm(e2)) * normals[g]
    return total / np.linalg.norm(total)


def fan(offset=(0.3, -0.2, 0.1)):
    """Four faces around vertex 0, away from the origin, with unequal angles at it: two
    nearly coplanar (10° apart), one 30° off them and one folded 80° (beyond 45°)."""
    ring = [
        [1.0, 0.0, 0.0],
        [0.2, 1.0, 0.0],
        [-1.0, 0.3, 0.1],
        [-0.4, -1.0, 0.6],
        [0.7, -0.6, -0.9],
    ]
    vertices = np.array([[0.0, 0.0, 0.0], *ring]) + offset
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    return vertices, faces, face_normals(vertices, faces)


def test_corner_normals_are_the_angle_weighted_means_within_the_crease():
    vertices, faces, normals = fan()
    face_ids = np.array([0, 2, 3])  # several faces at once: each its own corners
    corners = corner_normals(vertices, faces, normals, face_ids, DEFAULT_CREASE_DEG)
    for i, f in enumerate(face_ids):
        for c in range(3):
            expected = _expected_corner(vertices, faces, normals, f, c, DEFAULT_CREASE_DEG)
            assert_allclose(corners[i, c], expected, atol=1e-12)
    # the fan's centre takes some faces but not all (the check above would pass trivially
    # if every face, or none but its own, were taken)
    taken = [normals[g] @ normals[0] >= np.cos(np.radians(45.0)) for g in range(4)]
    assert 1 < sum(taken) < 4


def test_a_sliver_corner_whose_angles_sum_below_a_radian_is_still_smoothed():
    """The weighted sum of normals is shorter than 1 where the angles are small: it is
    normalised, not replaced by the face's own normal."""
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.1, 0.02], [1.0, 0.2, 0.0]]) + [
        0.5,
        0.5,
        0.5,
    ]
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    normals = face_normals(vertices, faces)
    corners = corner_normals(vertices, faces, normals, np.array([0]))
    expected = _expected_corner(vertices, faces, normals, 0, 0, DEFAULT_CREASE_DEG)
    assert not np.allclose(expected, normals[0])  # smoothing changes it
    assert_allclose(corners[0, 0], expected, atol=1e-12)


def test_a_degenerate_face_has_a_zero_normal_and_a_right_hand_face_its_normal():
    vertices = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    faces = np.array([[0, 1, 2], [0, 1, 3]])  # collinear, then a unit right triangle
    with np.errstate(all="raise"):  # no division by zero on the way
        n = face_normals(vertices, faces)
    assert_allclose(n, [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-15)
