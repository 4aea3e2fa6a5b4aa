"""The bundled blade section: geometry, mesh validity and the committed STL."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake import DATA_DIR
from afp_drake.cli import main
from afp_drake.errors import AfpInputError
from afp_drake.paths.blade import BladeParams, make_blade_mesh, naca_parameters
from afp_drake.paths.mesh_io import load_part_mesh

BUNDLED_STL = DATA_DIR / "blade_section.stl"


@pytest.fixture(scope="module")
def dut():
    return make_blade_mesh()


def test_committed_stl_is_what_the_command_writes(tmp_path):
    out = tmp_path / "blade.stl"
    assert main(["blade", "--out", str(out)]) == 0
    assert out.read_bytes() == BUNDLED_STL.read_bytes()


def test_mesh_is_closed_consistent_and_outward(dut):
    assert dut.is_watertight
    assert dut.is_winding_consistent
    assert dut.volume > 0.0
    # The benchmark size (400 points a section, rows every 5 mm).
    assert len(dut.faces) == 64_796


def test_volume_matches_the_naca_thickness_integral():
    # Area of a symmetric NACA 4-digit section = chord² · t · 10 ∫₀¹ (thickness polynomial)
    # dx; integrate it over the linear loft in chord and thickness. (Camber bends the
    # section and adds ~0.3 %, so the check uses the symmetric 0015 → 0012 loft.)
    poly = 10 * (0.2969 * 2 / 3 - 0.1260 / 2 - 0.3516 / 3 + 0.2843 / 4 - 0.1036 / 5)
    p = BladeParams(root_naca="0015", tip_naca="0012")
    eta = np.linspace(0.0, 1.0, 2001)
    chord = p.root_chord + eta * (p.tip_chord - p.root_chord)
    t = 0.15 + eta * (0.12 - 0.15)
    expected = np.trapezoid(poly * t * chord**2, eta) * p.span
    assert_allclose(make_blade_mesh(p).volume, expected, rtol=2e-4)


@pytest.fixture(scope="module")
def symmetric_loft():
    """The default loft with symmetric sections, whose chord line is well defined by its
    points (LE = the point farthest from the sharp TE)."""
    return make_blade_mesh(BladeParams(root_naca="0015", tip_naca="0012"))


@pytest.mark.parametrize(
    "y, chord, twist_deg",
    [(-0.2, 0.30, 5.0), (0.0, 0.27, 2.5), (0.2, 0.24, 0.0)],
)
def test_chord_and_twist_along_the_span(symmetric_loft, y, chord, twist_deg):
    # With a station every 5 mm the mesh has a row of vertices at each of these y.
    v = symmetric_loft.vertices
    row = v[np.abs(v[:, 1] - y) < 1e-9]
    te = row[np.argmax(row[:, 0])]
    le = row[np.argmax(np.linalg.norm(row - te, axis=1))]
    assert_allclose(np.linalg.norm(te - le), chord, atol=1e-9)
    nose_up = np.degrees(np.arctan2(le[2] - te[2], te[0] - le[0]))
    assert_allclose(nose_up, twist_deg, atol=1e-6)


def test_twist_turns_about_the_quarter_chord(symmetric_loft):
    # The quarter-chord points of all sections lie on one straight line along y.
    v = symmetric_loft.vertices
    quarter = []
    for y in np.linspace(-0.2, 0.2, 9):
        row = v[np.abs(v[:, 1] - y) < 1e-9]
        te = row[np.argmax(row[:, 0])]
        le = row[np.argmax(np.linalg.norm(row - te, axis=1))]
        quarter.append(le + 0.25 * (te - le))
    quarter = np.array(quarter)
    assert_allclose(quarter[:, [0, 2]], np.tile(quarter[0, [0, 2]], (9, 1)), atol=1e-9)


def test_suction_skin_faces_plus_z(dut):
    # Every face that looks up (+z) is on the top skin: nothing lies above it.
    import trimesh

    up = np.flatnonzero(dut.face_normals[:, 2] > 0.1)
    sample = up[:: max(1, len(up) // 300)]
    origins = dut.triangles_center[sample] + 1e-6 * dut.face_normals[sample]
    rays = trimesh.ray.ray_triangle.RayMeshIntersector(dut)
    hit = rays.intersects_any(origins, np.tile([0.0, 0.0, 1.0], (len(sample), 1)))
    assert not hit.any()
    assert 0.4 < len(up) / len(dut.faces) < 0.6


def test_part_frame_is_centred_on_the_bounding_box(dut):
    assert_allclose(dut.bounds.sum(axis=0), 0.0, atol=1e-12)
    assert_allclose(dut.extents[1], 0.40, atol=1e-12)


def test_bundled_file_loads_without_repairs():
    part = load_part_mesh(BUNDLED_STL)
    assert part.units == "m"
    assert part.report["watertight"]
    assert part.report["flipped_faces"] == 0
    assert part.report["removed_duplicate_faces"] == 0


@pytest.mark.parametrize("code", ["44150", "44a5", "4400", "0415"])
def test_bad_naca_codes_are_refused(code):
    with pytest.raises(AfpInputError, match="NACA code"):
        naca_parameters(code)


def test_cli_reports_a_bad_parameter_on_one_line(tmp_path, capsys):
    assert main(["blade", "--out", str(tmp_path / "b.stl"), "--points-per-section", "7"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "points_per_section" in err[0]
