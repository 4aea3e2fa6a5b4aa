"""Reading a user's mesh and writing Drake's: every refusal with its words, the binary STL
reader and writer byte for byte, units, the report, decimation, the OBJ cache and the
compliant layer's tetrahedra (their volume in closed form)."""

import struct

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose

from afp_drake.errors import AfpInputError
from afp_drake.paths import mesh_io
from afp_drake.paths.mesh_io import load_part_mesh, write_binary_stl

# Two triangles sharing an edge: a 0.2 x 0.1 m rectangle in z = 0, normal +z.
SQUARE_V = np.array([[0.0, 0, 0], [0.2, 0, 0], [0.2, 0.1, 0], [0.0, 0.1, 0]])
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


def plate(n=10, size=0.2):
    """A flat n x n grid plate in z = 0 (normal +z), size metres square."""
    u = np.linspace(0.0, size, n + 1)
    x, y = np.meshgrid(u, u, indexing="ij")
    v = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    f = np.r_[np.c_[a, a + n + 1, a + n + 2], np.c_[a, a + n + 2, a + 1]]
    return v, f


def ascii_stl(*facets) -> str:
    """ASCII STL text of the facets given by their corners (any number of them)."""
    body = "".join(
        " facet normal 0 0 1\n  outer loop\n"
        + "".join(f"   vertex {x} {y} {z}\n" for x, y, z in corners)
        + "  endloop\n endfacet\n"
        for corners in facets
    )
    return f"solid s\n{body}endsolid s\n"


def refusal(path, **kw) -> str:
    with pytest.raises(AfpInputError) as e:
        load_part_mesh(path, **kw)
    return str(e.value)


# --- the binary STL writer and reader ------------------------------------------------


def test_binary_stl_bytes_exactly(tmp_path):
    path = write_binary_stl(tmp_path / "sub" / "sq.stl", SQUARE_V, SQUARE_F, header="my part")
    data = path.read_bytes()
    assert data[:80] == b"my part".ljust(80, b" ")
    assert struct.unpack("<I", data[80:84])[0] == 2
    assert len(data) == 84 + 2 * 50
    rec = np.frombuffer(data, dtype=mesh_io._STL_RECORD, offset=84)
    assert_allclose(rec["normal"], [[0, 0, 1], [0, 0, 1]])
    assert_allclose(rec["vertices"][1], SQUARE_V[[0, 2, 3]].astype(np.float32))
    assert (rec["attribute"] == 0).all()
    # equal input, equal bytes (no timestamp)
    again = write_binary_stl(tmp_path / "again.stl", SQUARE_V, SQUARE_F, header="my part")
    assert again.read_bytes() == data


def test_a_header_starting_with_solid_is_marked_binary(tmp_path):
    path = write_binary_stl(
        tmp_path / "s.stl", SQUARE_V, SQUARE_F, header="Solid blade " + "x" * 80
    )
    head = path.read_bytes()[:80]
    assert head.startswith(b"binary Solid blade ") and len(head) == 80


def test_a_degenerate_facet_gets_a_zero_normal(tmp_path):
    v = np.r_[SQUARE_V, [[0.1, 0.0, 0.0]]]
    path = write_binary_stl(tmp_path / "d.stl", v, [[0, 1, 4]])  # three collinear corners
    rec = np.frombuffer(path.read_bytes(), dtype=mesh_io._STL_RECORD, offset=84)
    assert (rec["normal"] == 0).all()


def test_the_reader_merges_bit_identical_corners(tmp_path):
    path = write_binary_stl(tmp_path / "sq.stl", SQUARE_V, SQUARE_F)
    mesh = mesh_io._parse_binary_stl(path.read_bytes())
    assert len(mesh.vertices) == 4 and len(mesh.faces) == 2
    assert_allclose(mesh.vertices[mesh.faces], SQUARE_V[SQUARE_F], atol=1e-8)
    # corners that differ in one bit of one coordinate stay apart
    v = SQUARE_V.copy()
    tris = v[SQUARE_F].astype(np.float32)
    tris[1, 0, 2] = np.nextafter(np.float32(0), np.float32(1))
    path = write_binary_stl(tmp_path / "bit.stl", tris.reshape(-1, 3), np.arange(6).reshape(2, 3))
    assert len(mesh_io._parse_binary_stl(path.read_bytes()).vertices) == 5


# --- refusals ------------------------------------------------------------------------


def test_refusals_of_files(tmp_path):
    missing = tmp_path / "none.stl"
    assert refusal(missing) == f"{missing}: file not found"
    assert refusal(tmp_path) == f"{tmp_path}: is a directory, expected an STL file"
    empty = tmp_path / "e.stl"
    empty.write_bytes(b"")
    assert refusal(empty) == f"{empty}: empty file, expected an STL mesh"
    step = tmp_path / "p.step"
    step.write_text("ISO-10303-21;")
    assert refusal(step) == (
        f"{step}: unsupported mesh format '.step'; give an STL (.stl), or .obj/.ply/.off"
    )
    short = tmp_path / "short.stl"
    short.write_bytes(b"\x00" * 83)
    assert refusal(short) == (
        f"{short}: not an STL mesh (83 bytes: too short for a binary STL header and not ASCII STL)"
    )
    good = write_binary_stl(tmp_path / "g.stl", SQUARE_V, SQUARE_F).read_bytes()
    cut = tmp_path / "cut.stl"
    cut.write_bytes(good[:-25])
    assert refusal(cut) == (
        f"{cut}: corrupt or truncated binary STL: header declares 2 triangles (184 bytes) "
        "but the file has 159 bytes (1.5 triangles)"
    )
    zero = tmp_path / "zero.stl"
    zero.write_bytes(b" " * 80 + struct.pack("<I", 0))
    assert refusal(zero) == f"{zero}: mesh has zero faces"


def test_ascii_stl_is_read_and_a_broken_one_named(tmp_path):
    text = ascii_stl(SQUARE_V[[0, 1, 2]])
    ok = tmp_path / "a.stl"
    ok.write_text(text)
    assert len(load_part_mesh(ok).mesh.faces) == 1
    broken = tmp_path / "b.stl"
    broken.write_text(text.replace("   vertex 0.2 0.0 0.0\n", ""))
    message = refusal(broken)
    assert message.startswith(f"{broken}: not a readable STL mesh (")


def test_other_formats_and_what_is_not_a_mesh(tmp_path):
    obj = tmp_path / "sq.obj"
    obj.write_text("v 0 0 0\nv 0.2 0 0\nv 0.2 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n")
    part = load_part_mesh(obj)
    assert len(part.mesh.faces) == 2 and part.report["faces_in_file"] == 2
    points = tmp_path / "pts.obj"
    points.write_text("v 0 0 0\nv 1 0 0\n")
    assert refusal(points) == f"{points}: mesh has zero faces"


def test_refusals_of_content(tmp_path):
    v = SQUARE_V.copy()
    v[2, 1] = np.nan
    nan = write_binary_stl(tmp_path / "nan.stl", v, SQUARE_F)
    message = refusal(nan)
    assert message.startswith(f"{nan}: ")
    assert "vertices have non-finite coordinates (NaN or Inf; first at vertex" in message
    point = write_binary_stl(tmp_path / "pt.stl", np.zeros((3, 3)), [[0, 1, 2]])
    assert refusal(point) == f"{point}: mesh is degenerate (all vertices coincide)"
    sq = write_binary_stl(tmp_path / "sq.stl", SQUARE_V, SQUARE_F)
    assert refusal(sq, units="inch") == "units='inch' is not valid; use one of auto, m, mm"
    assert refusal(sq, units="mm") == (
        f"{sq}: largest extent is 0.2 mm with units mm, which says metres (0.2 m); pass "
        "units='m' (CLI: --units m) or units='auto'"
    )
    big = write_binary_stl(tmp_path / "big.stl", SQUARE_V * 1000, SQUARE_F)
    assert refusal(big, units="m") == (
        f"{big}: largest extent is 200 m, which says millimetres; pass units='mm' (CLI: "
        "--units mm) or units='auto'"
    )


# --- units and the report ------------------------------------------------------------


@pytest.mark.parametrize(
    "scale, units, used, extent",
    [
        (1.0, "auto", "m", 0.2),
        (1000.0, "auto", "mm", 0.2),
        (100.0, "auto", "m", 20.0),
        (1000.0, "mm", "mm", 0.2),
    ],
)
def test_units(tmp_path, scale, units, used, extent):
    path = write_binary_stl(tmp_path / "p.stl", SQUARE_V * scale, SQUARE_F)
    part = load_part_mesh(path, units=units)
    assert part.units == used
    assert float(np.max(part.mesh.extents)) == pytest.approx(extent, rel=1e-6)
    if units == "auto":
        assert part.report["units"] == (
            f"{used} (auto: largest extent {float(np.max(SQUARE_V * scale)):g} in file units)"
        )
    else:
        assert part.report["units"] == units


def test_a_part_in_millimetres_between_1_and_20_is_read_as_asked(tmp_path):
    path = write_binary_stl(tmp_path / "p.stl", SQUARE_V * 10, SQUARE_F)  # 2 "units"
    assert load_part_mesh(path, units="mm").units == "mm"
    assert load_part_mesh(path, units="m").units == "m"


def test_report_of_a_clean_and_of_an_unrepaired_mesh(tmp_path):
    path = write_binary_stl(tmp_path / "p.stl", SQUARE_V, SQUARE_F)
    report = load_part_mesh(path).report
    assert report["file"] == str(path)
    assert report["faces_in_file"] == 2 and report["faces"] == 2
    assert report["merged_vertices"] == 2  # 6 corners, 4 vertices
    assert report["watertight"] is False
    raw = load_part_mesh(path, repair=False)
    assert set(raw.report) == {"file", "faces_in_file", "units", "faces", "watertight"}
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    closed = write_binary_stl(tmp_path / "box.stl", box.vertices, box.faces)
    assert load_part_mesh(closed, repair=False).report["watertight"] is True


# --- decimation, OBJ, compliant layer ------------------------------------------------


def test_decimation(tmp_path):
    v, f = plate(20)  # 800 faces
    part = load_part_mesh(write_binary_stl(tmp_path / "p.stl", v, f))
    assert mesh_io.decimated(part, 0) is part
    assert mesh_io.decimated(part, 800) is part
    with pytest.raises(AfpInputError) as e:
        mesh_io.decimated(part, 99)
    assert str(e.value) == "collision_faces = 99 is too few (use 0 or ≥ 100)"
    small = mesh_io.decimated(part, 100)
    assert len(small.mesh.faces) <= 100
    assert small.report["collision_faces"] == len(small.mesh.faces)
    assert small.report["faces"] == 800 and small.path == part.path and small.units == "m"
    assert_allclose(small.mesh.vertices[:, 2], 0.0, atol=1e-9)  # still the plate


def test_obj_for_drake_is_cached_by_content(tmp_path):
    part = load_part_mesh(write_binary_stl(tmp_path / "sq.stl", SQUARE_V, SQUARE_F))
    out = mesh_io.obj_for_drake(part, tmp_path / "cache")
    assert out.parent == tmp_path / "cache" and out.name.startswith("sq-")
    assert len(out.stem) == len("sq-") + 16 and out.suffix == ".obj"
    back = trimesh.load_mesh(out, process=False)
    assert_allclose(np.sort(back.vertices, axis=0), np.sort(part.mesh.vertices, axis=0))
    stamp = out.stat().st_mtime_ns
    assert mesh_io.obj_for_drake(part, tmp_path / "cache") == out
    assert out.stat().st_mtime_ns == stamp  # reused, not rewritten
    moved = load_part_mesh(write_binary_stl(tmp_path / "sq.stl", SQUARE_V + 0.01, SQUARE_F))
    assert mesh_io.obj_for_drake(moved, tmp_path / "cache") != out
    assert not list((tmp_path / "cache").glob("*.tmp"))


def test_the_compliant_layer_fills_the_thickness_under_the_upper_faces(tmp_path):
    v, f = plate(4, 0.2)
    part = load_part_mesh(write_binary_stl(tmp_path / "p.stl", v, f))
    out = mesh_io.layer_vtk_for_drake(part, 0.01, cache_dir=tmp_path)
    lines = out.read_text().splitlines()
    assert lines[:4] == [
        "# vtk DataFile Version 3.0",
        "compliant layer",
        "ASCII",
        "DATASET UNSTRUCTURED_GRID",
    ]
    n_v, n_f = len(part.mesh.vertices), len(part.mesh.faces)
    assert lines[4] == f"POINTS {3 * n_v} double"
    points = np.array([[float(x) for x in s.split()] for s in lines[5 : 5 + 3 * n_v]])
    cells_at = 5 + 3 * n_v
    assert lines[cells_at] == f"CELLS {6 * n_f} {30 * n_f}"
    tets = np.array(
        [[int(x) for x in s.split()] for s in lines[cells_at + 1 : cells_at + 1 + 6 * n_f]]
    )
    assert (tets[:, 0] == 4).all()
    assert lines[cells_at + 1 + 6 * n_f] == f"CELL_TYPES {6 * n_f}"
    assert lines[cells_at + 2 + 6 * n_f :] == ["10"] * (6 * n_f)
    p = points[tets[:, 1:]]
    volume = (
        np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6
    )
    assert (volume > 0).all()  # every tetrahedron positively oriented
    # area × thickness (to the float32 corners of the STL and the file's 9 digits)
    assert volume.sum() == pytest.approx(0.2 * 0.2 * 0.01, rel=1e-6)
    assert_allclose(sorted(set(np.round(points[:, 2], 12))), [-0.01, -0.005, 0.0])
    assert mesh_io.layer_vtk_for_drake(part, 0.01, cache_dir=tmp_path) == out
    assert mesh_io.layer_vtk_for_drake(part, 0.02, cache_dir=tmp_path) != out


def test_no_upper_face_no_layer(tmp_path):
    v, f = plate(2)
    part = load_part_mesh(write_binary_stl(tmp_path / "down.stl", v, f[:, ::-1]), repair=False)
    with pytest.raises(AfpInputError) as e:
        mesh_io.layer_vtk_for_drake(part, 0.01, cache_dir=tmp_path)
    assert str(e.value) == "down.stl: no face looks up (+z); no layer to make compliant"
    # faces looking down are taken with min_cos_z = -1 (every face)
    assert mesh_io.layer_vtk_for_drake(part, 0.01, min_cos_z=-1.0, cache_dir=tmp_path).exists()


# --- what the first tests left open (mutation testing) --------------------------------


def test_writer_header_default_non_ascii_and_long(tmp_path):
    data = write_binary_stl(tmp_path / "a" / "b" / "d.stl", SQUARE_V, SQUARE_F).read_bytes()
    assert data[:80] == b" " * 80  # no header: spaces, and the folders made
    data = write_binary_stl(tmp_path / "e.stl", SQUARE_V, SQUARE_F, header="pièce").read_bytes()
    assert data[:80] == b"pi?ce".ljust(80, b" ")
    for header in ("p" * 100, "solid " + "x" * 100):
        data = write_binary_stl(tmp_path / "l.stl", SQUARE_V, SQUARE_F, header=header).read_bytes()
        assert len(data) == 84 + 2 * 50  # the header cut to 80 bytes
        assert len(mesh_io._parse_binary_stl(data).faces) == 2


def test_writer_normals_of_a_square_away_from_the_origin(tmp_path):
    v = SQUARE_V + [0.5, -0.3, 0.2]
    rec = np.frombuffer(
        write_binary_stl(tmp_path / "m.stl", v, SQUARE_F[:, ::-1]).read_bytes(),
        dtype=mesh_io._STL_RECORD,
        offset=84,
    )
    assert_allclose(rec["normal"], [[0, 0, -1], [0, 0, -1]], atol=1e-7)


def test_reader_detection_at_its_edges(tmp_path):
    # ASCII STL after leading blank lines
    text = "\n  " + ascii_stl(SQUARE_V[[0, 1, 2]])
    lead = tmp_path / "lead.stl"
    lead.write_text(text)
    assert len(load_part_mesh(lead).mesh.faces) == 1
    # a truncated binary STL whose header starts with "solid" is still a truncated binary
    good = write_binary_stl(tmp_path / "g.stl", SQUARE_V, SQUARE_F, header="x").read_bytes()
    cut = tmp_path / "cut.stl"
    cut.write_bytes(b"solid name".ljust(80, b" ") + good[80:-25])
    assert "corrupt or truncated binary STL" in refusal(cut)
    # exactly a header and a count, declaring 5 triangles
    short = tmp_path / "h.stl"
    short.write_bytes(b" " * 80 + struct.pack("<I", 5))
    assert refusal(short) == (
        f"{short}: corrupt or truncated binary STL: header declares 5 triangles (334 bytes) "
        "but the file has 84 bytes (0 triangles)"
    )


def test_a_facet_with_two_vertices_is_named(tmp_path):
    text = ascii_stl(SQUARE_V[[0, 1, 2]], SQUARE_V[[0, 2]])
    bad = tmp_path / "two.stl"
    bad.write_text(text)
    message = refusal(bad)
    assert message.startswith(f"{bad}: not a readable STL mesh (")
    assert "a facet without exactly 3 vertices, or a truncated file: " in message


def test_ply_and_off_files_and_a_point_cloud(tmp_path):
    square = trimesh.Trimesh(SQUARE_V, SQUARE_F, process=False)
    for suffix in (".ply", ".off"):
        path = tmp_path / f"sq{suffix}"
        square.export(path)
        part = load_part_mesh(path)
        assert len(part.mesh.faces) == 2
        assert part.report["merged_vertices"] == 0  # indexed vertices: nothing repeated
    cloud = tmp_path / "cloud.ply"
    trimesh.PointCloud(SQUARE_V).export(cloud)
    assert refusal(cloud) == f"{cloud}: mesh has zero faces"  # read as a mesh without faces


def test_the_whole_non_finite_message_and_a_mesh_of_slivers(tmp_path):
    v = SQUARE_V.copy()
    v[2, 1] = np.nan  # a corner of both triangles
    nan = write_binary_stl(tmp_path / "nan.stl", v, SQUARE_F)
    raw = mesh_io._parse_binary_stl(nan.read_bytes()).vertices
    bad = np.flatnonzero(~np.isfinite(raw).all(axis=1))
    assert len(bad) >= 1
    assert refusal(nan) == (
        f"{nan}: {len(bad)} vertices have non-finite coordinates (NaN or Inf; first at "
        f"vertex {bad[0]}: {raw[bad[0]].tolist()})"
    )
    line = write_binary_stl(tmp_path / "line.stl", [[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]])
    assert refusal(line) == f"{line}: mesh has no non-degenerate faces after repair"


def test_units_at_their_thresholds(tmp_path):
    twenty = write_binary_stl(tmp_path / "t.stl", SQUARE_V * 100, SQUARE_F)  # 20 units
    assert load_part_mesh(twenty, units="m").units == "m"
    assert load_part_mesh(twenty).units == "m"  # auto: mm only above 20
    for scale in (5.0, 7.5):  # 1 and 1.5 units read as mm
        path = write_binary_stl(tmp_path / f"s{scale}.stl", SQUARE_V * scale, SQUARE_F)
        assert load_part_mesh(path, units="mm").units == "mm"


def test_the_facing_reaches_the_repair(tmp_path):
    down = write_binary_stl(tmp_path / "down.stl", SQUARE_V, SQUARE_F[:, ::-1])
    part = load_part_mesh(down, facing=np.array([0.0, 0.0, 1.0]))
    assert part.report["open_pieces_turned_to_face_tool"] == 1
    assert (part.mesh.face_normals[:, 2] > 0).all()


def test_decimation_refuses_one_face(tmp_path):
    v, f = plate(20)
    part = load_part_mesh(write_binary_stl(tmp_path / "p.stl", v, f))
    with pytest.raises(AfpInputError, match="collision_faces = 1 is too few"):
        mesh_io.decimated(part, 1)


def test_default_caches_and_the_obj_without_normals(tmp_path):
    from afp_drake import PROJECT_ROOT

    part = load_part_mesh(write_binary_stl(tmp_path / "cache_probe.stl", SQUARE_V, SQUARE_F))
    out = mesh_io.obj_for_drake(part)
    try:
        assert out.parent == PROJECT_ROOT / "cache" / "meshes"
        assert not any(line.startswith("vn") for line in out.read_text().splitlines())
    finally:
        out.unlink()
    v, f = plate(2)
    flat = load_part_mesh(write_binary_stl(tmp_path / "cache_probe_plate.stl", v, f))
    vtk = mesh_io.layer_vtk_for_drake(flat, 0.01)
    try:
        assert vtk.parent == PROJECT_ROOT / "cache" / "meshes"
        assert len(vtk.stem) == len("cache_probe_plate-layer-") + 16
    finally:
        vtk.unlink()


def test_the_layer_orients_every_tetrahedron_and_uses_every_point(tmp_path):
    v, f = plate(4, 0.2)
    rng = np.random.default_rng(5)
    perm = rng.permutation(len(v))  # vertex numbers shuffled: sorted faces turn both ways
    inverse = np.argsort(perm)
    part = load_part_mesh(write_binary_stl(tmp_path / "p.stl", v[perm], inverse[f]))
    lines = mesh_io.layer_vtk_for_drake(part, 0.01, cache_dir=tmp_path).read_text().splitlines()
    n_p = int(lines[4].split()[1])
    points = np.array([[float(x) for x in s.split()] for s in lines[5 : 5 + n_p]])
    n_t = int(lines[5 + n_p].split()[1])
    tets = np.array([[int(x) for x in s.split()[1:]] for s in lines[6 + n_p : 6 + n_p + n_t]])
    p = points[tets]
    volume = np.einsum(
        "ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]
    )
    assert (volume > 0).all()
    assert volume.sum() / 6 == pytest.approx(0.2 * 0.2 * 0.01, rel=1e-6)
    assert set(tets.ravel()) == set(range(n_p))  # all three layers of points in tetrahedra
