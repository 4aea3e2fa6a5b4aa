"""Loading a user's part mesh (STL) safely, and converting it for Drake.

Users hand in STL. Drake cannot collide with STL (docs/design.md §4.6: rigid hydroelastic
meshes must be `.obj` or `.vtk`), so the project converts to OBJ itself, into a cache
folder keyed by the mesh content.

`load_part_mesh` checks the file before trusting it and repairs what is safe to repair;
each repair is listed in `PartMesh.report` so the caller can write it out (paths.json).
Everything that cannot be used raises `AfpInputError` naming the file and the problem.

Repairs: merge duplicate vertices, drop duplicate and degenerate faces, then
`mesh_repair.orient_faces`: consistent winding per connected piece, closed pieces outward, and open
pieces (skins) turned towards the tool when the caller says where it is.
`write_binary_stl` writes deterministic binary STL (the bundled blade).
"""

from __future__ import annotations

import hashlib
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from afp_drake import PROJECT_ROOT
from afp_drake.errors import AfpInputError
from afp_drake.paths.mesh_repair import repair_mesh

#: A part whose largest extent exceeds this many "metres" is taken to be in millimetres
#: (the LWA 4P reaches 0.74 m; no part it can lay on is 20 m long).
MM_EXTENT_THRESHOLD = 20.0

UNITS = ("auto", "m", "mm")
_SCALE = {"m": 1.0, "mm": 1e-3}

#: One binary STL facet: normal, three corners (float32, little-endian), attribute bytes.
_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


@dataclass
class PartMesh:
    """A validated, repaired triangle mesh in metres.

    Attributes:
        mesh: the trimesh in metres (part frame).
        path: the file it came from.
        units: the units of the file ("m" or "mm"), after auto-detection.
        report: what was detected and repaired, e.g. {"units": "mm (auto)",
            "merged_vertices": 1234, "removed_duplicate_faces": 2, ...}.
    """

    mesh: trimesh.Trimesh
    path: Path
    units: str
    report: dict = field(default_factory=dict)


def _read_stl(path: Path) -> trimesh.Trimesh:
    """Reads binary or ASCII STL with structural checks trimesh does not make."""
    if not path.exists():
        raise AfpInputError(f"{path}: file not found")
    if path.is_dir():
        raise AfpInputError(f"{path}: is a directory, expected an STL file")
    data = path.read_bytes()
    if len(data) == 0:
        raise AfpInputError(f"{path}: empty file, expected an STL mesh")
    suffix = path.suffix.lower()
    if suffix not in (".stl", ".obj", ".ply", ".off"):
        raise AfpInputError(
            f"{path}: unsupported mesh format '{suffix}'; give an STL (.stl), or .obj/.ply/.off"
        )
    if suffix == ".stl":
        is_binary_size = len(data) >= 84 and (
            len(data) == 84 + 50 * struct.unpack("<I", data[80:84])[0]
        )
        head = data[:1024].lstrip()
        looks_ascii = head[:5].lower() == b"solid" and b"facet" in data[:4096].lower()
        if not is_binary_size and not looks_ascii:
            if len(data) < 84:
                raise AfpInputError(
                    f"{path}: not an STL mesh ({len(data)} bytes: too short for a binary STL "
                    "header and not ASCII STL)"
                )
            n_declared = struct.unpack("<I", data[80:84])[0]
            n_held = (len(data) - 84) / 50
            raise AfpInputError(
                f"{path}: corrupt or truncated binary STL: header declares {n_declared} "
                f"triangles ({84 + 50 * n_declared} bytes) but the file has {len(data)} bytes "
                f"({n_held:g} triangles)"
            )
        if is_binary_size:
            if struct.unpack("<I", data[80:84])[0] == 0:
                raise AfpInputError(f"{path}: mesh has zero faces")
            return _parse_binary_stl(data)
        file_type = "stl"
    else:
        file_type = suffix[1:]
    try:
        loaded = trimesh.load_mesh(path, file_type=file_type, process=False)
    except Exception as e:  # trimesh raises many types on garbage input
        why = str(e)
        if file_type == "stl" and "reshape" in why:  # numpy's words for a short facet
            why = f"a facet without exactly 3 vertices, or a truncated file: {why}"
        raise AfpInputError(f"{path}: not a readable {file_type.upper()} mesh ({why})") from e
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.geometry.values() if isinstance(g, trimesh.Trimesh)]
        if not geoms:
            raise AfpInputError(f"{path}: holds no triangle mesh")
        loaded = trimesh.util.concatenate(geoms)
    if not isinstance(loaded, trimesh.Trimesh):
        raise AfpInputError(f"{path}: not a triangle mesh (got {type(loaded).__name__})")
    return loaded


def _parse_binary_stl(data: bytes) -> trimesh.Trimesh:
    """Parses a size-checked binary STL with numpy and merges bit-identical corners.

    STL stores every triangle's corners separately; shared corners are exact copies, so
    merging them by their float32 bits is exact and fast (trimesh's general loader and
    its tolerance-based merge take about 0.2 s on the 65k-triangle blade, this 20 ms).
    """
    n = struct.unpack("<I", data[80:84])[0]
    records = np.frombuffer(data, dtype=_STL_RECORD, count=n, offset=84)
    corners = np.ascontiguousarray(records["vertices"].reshape(-1, 3))
    bits = corners.view(np.uint32).astype(np.uint64)
    key_xy = (bits[:, 0] << np.uint64(32)) | bits[:, 1]
    order = np.lexsort((bits[:, 2], key_xy))
    sorted_xy, sorted_z = key_xy[order], bits[order, 2]
    new = np.r_[True, (sorted_xy[1:] != sorted_xy[:-1]) | (sorted_z[1:] != sorted_z[:-1])]
    inverse = np.empty(len(corners), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    vertices = corners[order[new]].astype(np.float64)
    return trimesh.Trimesh(vertices=vertices, faces=inverse.reshape(-1, 3), process=False)


def load_part_mesh(
    path: str | Path,
    units: str = "auto",
    repair: bool = True,
    facing: np.ndarray | None = None,
) -> PartMesh:
    """Loads and validates a part mesh; returns it in metres.

    Args:
        path: STL file (binary or ASCII; .obj/.ply/.off also accepted).
        units: "auto" (millimetres if the largest extent exceeds 20), "m" or "mm".
        repair: merge duplicate vertices, drop duplicate and degenerate faces, make the
            winding consistent and closed pieces outward (each repair is reported).
        facing: optional unit vector towards the tool; open pieces (skins with a
            boundary, which have no outside) are turned to face it (see `orient_faces`).

    Raises:
        AfpInputError: missing/empty/corrupt file, zero faces, non-finite vertices, or
            extents that contradict the given units.
    """
    path = Path(path)
    if units not in UNITS:
        raise AfpInputError(f"units={units!r} is not valid; use one of {', '.join(UNITS)}")
    mesh = _read_stl(path)
    if len(mesh.faces) == 0:
        raise AfpInputError(f"{path}: mesh has zero faces")
    vertices = np.asarray(mesh.vertices, dtype=float)
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise AfpInputError(
            f"{path}: {int(bad.sum())} vertices have non-finite coordinates "
            f"(NaN or Inf; first at vertex {first}: {vertices[first].tolist()})"
        )
    report: dict = {"file": str(path), "faces_in_file": int(len(mesh.faces))}
    # STL repeats every shared corner; other formats index shared vertices.
    n_corners = 3 * len(mesh.faces) if path.suffix.lower() == ".stl" else len(mesh.vertices)

    extent = float(np.max(mesh.extents))
    if extent <= 0.0:
        raise AfpInputError(f"{path}: mesh is degenerate (all vertices coincide)")
    if units == "auto":
        units_used = "mm" if extent > MM_EXTENT_THRESHOLD else "m"
        report["units"] = f"{units_used} (auto: largest extent {extent:g} in file units)"
    else:
        if units == "m" and extent > MM_EXTENT_THRESHOLD:
            raise AfpInputError(
                f"{path}: largest extent is {extent:g} m, which says millimetres; "
                "pass units='mm' (CLI: --units mm) or units='auto'"
            )
        if units == "mm" and extent < 1.0:
            raise AfpInputError(
                f"{path}: largest extent is {extent:g} mm with units mm, which says metres "
                f"({extent:g} m); pass units='m' (CLI: --units m) or units='auto'"
            )
        units_used = units
        report["units"] = units
    if units_used != "m":
        mesh.apply_scale(_SCALE[units_used])

    if repair:
        try:
            report.update(repair_mesh(mesh, facing, n_corners))
        except AfpInputError as e:
            raise AfpInputError(f"{path}: {e}") from None
    report["faces"] = int(len(mesh.faces))
    if "watertight" not in report:
        report["watertight"] = bool(mesh.is_watertight)
    return PartMesh(mesh=mesh, path=path, units=units_used, report=report)


def decimated(part: PartMesh, max_faces: int) -> PartMesh:
    """The part with at most `max_faces` triangles, by quadric-error decimation
    (fast-simplification through trimesh), for a cheaper contact geometry.

    The hydroelastic contact cost grows with the part's triangles under the roller
    (benchmarks/contact_step.py); on the bundled blade 8,000 faces keep the surface within
    0.1 mm of the 65k-face original at the course points (0.015 mm on average).
    Returns `part` unchanged when it already has few enough faces.
    """
    if max_faces <= 0 or len(part.mesh.faces) <= max_faces:
        return part
    if max_faces < 100:
        raise AfpInputError(f"collision_faces = {max_faces} is too few (use 0 or ≥ 100)")
    mesh = part.mesh.simplify_quadric_decimation(face_count=int(max_faces))
    report = dict(part.report, collision_faces=int(len(mesh.faces)))
    return PartMesh(mesh=mesh, path=part.path, units=part.units, report=report)


def obj_for_drake(part: PartMesh, cache_dir: str | Path | None = None) -> Path:
    """Writes the (metre-scaled, repaired) mesh as OBJ for Drake and returns its path.

    The file name is a hash of the geometry, so repeated runs reuse it.
    """

    cache = Path(cache_dir) if cache_dir is not None else PROJECT_ROOT / "cache" / "meshes"
    cache.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha1(
        np.ascontiguousarray(part.mesh.vertices, dtype=np.float64).tobytes()
        + np.ascontiguousarray(part.mesh.faces, dtype=np.int64).tobytes()
    ).hexdigest()[:16]
    out = cache / f"{part.path.stem}-{digest}.obj"
    if not out.exists():
        # A private temporary name: parallel runs (reproduce --jobs) may write the same file.
        tmp = out.with_suffix(f".obj.{os.getpid()}.tmp")
        tmp.write_text(trimesh.exchange.obj.export_obj(part.mesh, include_normals=False))
        tmp.replace(out)
    return out


def write_binary_stl(
    path: str | Path, vertices: np.ndarray, faces: np.ndarray, header: str = ""
) -> Path:
    """Writes a binary STL (float32, the file's units are the caller's: metres here).

    Deterministic: the 80-byte header is `header` padded with spaces (no timestamp), and
    the facet normals are computed from the float32 corners, so equal input gives equal
    bytes. Returns the path.
    """
    path = Path(path)
    text = header.encode("ascii", "replace")[:80]
    if text[:5].lower() == b"solid":
        # A binary file starting with "solid" is mistaken for ASCII by some readers.
        text = (b"binary " + text)[:80]
    tris = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    records = np.zeros(len(tris), dtype=_STL_RECORD)
    records["vertices"] = tris
    corners = records["vertices"].astype(np.float64)
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    records["normal"] = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:
        f.write(text.ljust(80, b" "))
        f.write(struct.pack("<I", len(records)))
        f.write(records.tobytes())
    return path


def layer_vtk_for_drake(
    part: PartMesh,
    thickness: float,
    min_cos_z: float = 0.3,
    cache_dir: str | Path | None = None,
) -> Path:
    """A tetrahedral layer of `thickness` (m) under the part's faces that look up (outward
    normal · z_P ≥ min_cos_z: the layup side), as a VTK volume mesh for Drake's compliant
    hydroelastic geometry; returns its path (a hash of the input names it).

    Every face is extruded along the vertex normals into the part: two prism layers
    (surface → depth t/2 → depth t), three tetrahedra each, split by the global vertex
    order so that neighbouring prisms share their faces. The outer face is the part's own
    surface; the middle vertices are the layer's interior, where Drake's pressure field
    (E times the distance to the boundary over its largest value) reaches E.
    """

    mesh = part.mesh
    up = np.flatnonzero(mesh.face_normals[:, 2] >= min_cos_z)
    if not len(up):
        raise AfpInputError(f"{part.path.name}: no face looks up (+z); no layer to make compliant")
    faces = mesh.faces[up]
    used, inverse = np.unique(faces.ravel(), return_inverse=True)
    faces = inverse.reshape(-1, 3)
    vertices = mesh.vertices[used]
    normals = np.zeros_like(vertices)
    np.add.at(
        normals, faces.ravel(), np.repeat(mesh.face_normals[up] * mesh.area_faces[up, None], 3, 0)
    )
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    n = len(vertices)
    points = np.vstack(
        [vertices, vertices - 0.5 * thickness * normals, vertices - thickness * normals]
    )
    tets = []
    f = np.sort(faces, axis=1)
    for layer in (0, 1):
        a, b, c = (f[:, k] + layer * n for k in range(3))
        A, B, C = a + n, b + n, c + n
        tets += [np.stack(t, axis=1) for t in ((a, b, c, C), (a, b, B, C), (a, A, B, C))]
    tets = np.vstack(tets)
    p = points[tets]
    volume = np.einsum(
        "ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]
    )
    flip = volume < 0
    tets[flip, 0], tets[flip, 1] = tets[flip, 1].copy(), tets[flip, 0].copy()
    cache = Path(cache_dir) if cache_dir is not None else PROJECT_ROOT / "cache" / "meshes"
    cache.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha1(
        points.tobytes() + tets.astype(np.int64).tobytes() + repr(thickness).encode()
    ).hexdigest()[:16]
    out = cache / f"{part.path.stem}-layer-{digest}.vtk"
    if not out.exists():
        lines = [
            "# vtk DataFile Version 3.0",
            "compliant layer",
            "ASCII",
            "DATASET UNSTRUCTURED_GRID",
        ]
        lines.append(f"POINTS {len(points)} double")
        lines += [f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in points]
        lines.append(f"CELLS {len(tets)} {5 * len(tets)}")
        lines += [f"4 {i} {j} {k} {m}" for i, j, k, m in tets]
        lines.append(f"CELL_TYPES {len(tets)}")
        lines += ["10"] * len(tets)
        tmp = out.with_suffix(f".vtk.{os.getpid()}.tmp")
        tmp.write_text("\n".join(lines) + "\n")
        tmp.replace(out)
    return out
