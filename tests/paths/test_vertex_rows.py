"""The paper's vertex method called directly on structured plates: courses on the plate's
formula, their point count and spacing, the normals, duplicates removed, and each
assumption that fails named in full."""

import numpy as np
import pytest
import trimesh
from conftest import facing_up, grid_faces
from numpy.testing import assert_allclose

from afp_drake.errors import AfpInputError
from afp_drake.paths.vertex_rows import vertex_row_courses

Y, Z = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
DOWN = -Z
OPTS = {"max_step": 0.005, "n_max": 100, "crease_deg": 45.0}


def surface(x, y):
    return 0.02 * np.sin(np.pi * x / 0.25)


def grid(x, y, z=surface):
    xx, yy = np.meshgrid(x, y, indexing="ij")
    v = np.c_[xx.ravel(), yy.ravel(), z(xx, yy).ravel()]
    return facing_up(v, grid_faces(len(x), len(y)))


X = np.linspace(-0.1, 0.1, 81)
ROWS = np.arange(5) * 0.01


def courses(mesh, offsets=ROWS, direction=Y, approach=DOWN, **kw):
    return vertex_row_courses(
        mesh, "part.stl", np.asarray(offsets), direction, approach, **{**OPTS, **kw}
    )


def test_each_row_becomes_a_course_on_the_surface():
    out = courses(grid(X, ROWS))
    assert [k for k, _ in out] == [0, 1, 2, 3, 4]
    for k, fit in out:
        p = fit.positions
        assert_allclose(p[:, 1], ROWS[k], atol=1e-12)
        assert_allclose(p[:, 2], surface(p[:, 0], 0), atol=2e-7)  # the spline on the rows
        assert p[0, 0] == pytest.approx(-0.1) and p[-1, 0] == pytest.approx(0.1)
        assert (np.diff(p[:, 0]) > 0).all()
        step = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert step.max() <= 0.005 + 1e-9
        assert_allclose(step, step.mean(), rtol=1e-3)  # equal in arc length
        assert not fit.capped
        assert 0.0 <= fit.max_deviation < 1e-5  # the mesh's facets under the spline
        # the normals: the mesh's smooth normal, within 0.01° of the surface's inside the
        # plate, 0.25° at its corners (the boundary vertices' one-sided normals)
        slope = 0.02 * np.pi / 0.25 * np.cos(np.pi * p[:, 0] / 0.25)
        exact = np.c_[-slope, 0 * slope, np.ones_like(slope)] / np.hypot(slope, 1)[:, None]
        cos = np.clip(np.einsum("ij,ij->i", fit.normals, exact), -1, 1)
        error = np.degrees(np.arccos(cos))
        assert error.max() < 0.25 and error[1:-1].max() < 0.01
        # the sine's largest curvature on |x| ≤ 0.1 m, at the ends
        k = np.pi / 0.25
        z1, z2 = 0.02 * k * np.cos(k * 0.1), 0.02 * k * k * np.sin(k * 0.1)
        assert fit.max_curvature == pytest.approx(z2 / (1 + z1 * z1) ** 1.5, rel=0.01)


def test_the_point_count():
    mesh = grid(X, ROWS)
    # the sine's arc over the 0.2 m: 0.2039 m, 41 steps of ≤ 5 mm, 42 points
    [(_, fit)] = courses(mesh, offsets=[0.0])
    arc = np.linalg.norm(np.diff(fit.positions, axis=0), axis=1).sum()
    x = np.linspace(-0.1, 0.1, 100001)
    exact = np.hypot(np.diff(x), np.diff(surface(x, 0))).sum()
    assert arc == pytest.approx(exact, rel=1e-4)
    assert len(fit.positions) == int(np.ceil(arc / 0.005)) + 1 == 42
    [(_, fit)] = courses(mesh, offsets=[0.0], n_max=40)
    assert len(fit.positions) == 39 and fit.capped
    [(_, fit)] = courses(mesh, offsets=[0.0], n_max=43)
    assert len(fit.positions) == 42 and not fit.capped
    [(_, fit)] = courses(mesh, offsets=[0.0], n_max=42)
    assert len(fit.positions) == 41 and fit.capped
    # at least 4 points however long the step
    [(_, fit)] = courses(mesh, offsets=[0.0], max_step=1.0)
    assert len(fit.positions) == 4


def test_duplicate_vertices_in_a_row_are_merged():
    mesh = grid(X, ROWS)
    v = np.r_[mesh.vertices, mesh.vertices[:5]]  # five corners repeated, unreferenced
    doubled = trimesh.Trimesh(v, mesh.faces, process=False)
    a = courses(mesh, offsets=[0.0])[0][1].positions
    b = courses(doubled, offsets=[0.0])[0][1].positions
    assert_allclose(a, b, atol=1e-12)


def test_rows_found_within_the_tolerance_only():
    mesh = grid(X, ROWS + np.array([0, 5e-7, 0, 0, 0]))  # row 1 half a micron off
    assert len(courses(mesh)) == 5
    mesh = grid(X, ROWS + np.array([0, 2e-6, 0, 0, 0]))  # two microns: no row
    with pytest.raises(AfpInputError) as e:
        courses(mesh)
    assert str(e.value) == (
        "part.stl: method 'vertices' (the paper's Appendix A): strip at 0.010000 m has no vertex "
        "row (within 1 um): the method needs rows of vertices of constant y every 10 mm; use "
        "--method slice"
    )


def test_refusals_name_the_assumption():
    where = "part.stl: method 'vertices' (the paper's Appendix A)"
    with pytest.raises(AfpInputError) as e:
        courses(grid(X, ROWS), direction=np.array([0.0, 0.6, 0.8]))
    assert str(e.value) == f"{where} needs the slicing direction perpendicular to the approach"
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    with pytest.raises(AfpInputError) as e:
        courses(box, offsets=[0.0])
    assert str(e.value) == (
        f"{where} groups all vertices of a row, but this mesh is closed, so each row holds both "
        "skins and z(x) is not single-valued; use --method slice"
    )
    with pytest.raises(AfpInputError) as e:
        courses(grid(np.array([-0.1, 0.0, 0.1]), ROWS), offsets=[0.02])
    assert str(e.value) == (
        f"{where}: strip at 0.020000 m has 3 distinct points; the cubic interpolation needs 4"
    )
    courses(grid(np.array([-0.1, 0.0, 0.05, 0.1]), ROWS), offsets=[0.02])  # 4 will do


def test_x_not_single_valued_is_named_with_where():
    # two plates side by side in x with a gap: the row's points at x = 0 and 0.05 are
    # consecutive in x but no edge joins them
    a = grid(np.linspace(-0.1, 0.0, 11), ROWS)
    b = grid(np.linspace(0.05, 0.15, 11), ROWS)
    both = trimesh.util.concatenate([a, b])
    with pytest.raises(AfpInputError) as e:
        courses(both, offsets=[0.01])
    assert str(e.value) == (
        "part.stl: method 'vertices' (the paper's Appendix A): strip at 0.010000 m: x is not "
        "single-valued (points at x = 0.000000 and 0.050000 m are consecutive in x but not "
        "neighbours on the surface: a nose, a fold or two skins); use --method slice"
    )


def test_a_single_strip_reports_no_spacing():
    mesh = grid(X, ROWS)
    with pytest.raises(AfpInputError, match="every 0 mm"):
        courses(mesh, offsets=[0.005])
