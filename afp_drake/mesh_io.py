"""Loading a user's part mesh (STL) safely, and converting it for Drake.

Users hand in STL. Drake cannot collide with STL (`drake-notes.md`: rigid hydroelastic
meshes must be `.obj` or `.vtk`), so the project converts to OBJ itself, into a cache
folder keyed by the mesh content.

`load_part_mesh` checks the file before trusting it and repairs what is safe to repair;
each repair is listed in `PartMesh.report` so the caller can write it out (paths.json).
Everything that cannot be used raises `AfpInputError` naming the file and the problem.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from afp_drake.errors import AfpInputError

#: A part whose largest extent exceeds this many "metres" is taken to be in millimetres
#: (the LWA 4P reaches 0.74 m; no part it can lay on is 20 m long).
MM_EXTENT_THRESHOLD = 20.0

UNITS = ("auto", "m", "mm")
_SCALE = {"m": 1.0, "mm": 1e-3}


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
        file_type = "stl"
    else:
        file_type = suffix[1:]
    try:
        loaded = trimesh.load_mesh(path, file_type=file_type, process=False)
    except Exception as e:  # trimesh raises many types on garbage input
        raise AfpInputError(f"{path}: not a readable {file_type.upper()} mesh ({e})") from e
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.geometry.values() if isinstance(g, trimesh.Trimesh)]
        if not geoms:
            raise AfpInputError(f"{path}: holds no triangle mesh")
        loaded = trimesh.util.concatenate(geoms)
    if not isinstance(loaded, trimesh.Trimesh):
        raise AfpInputError(f"{path}: not a triangle mesh (got {type(loaded).__name__})")
    return loaded


def load_part_mesh(path: str | Path, units: str = "auto", repair: bool = True) -> PartMesh:
    """Loads and validates a part mesh; returns it in metres.

    Args:
        path: STL file (binary or ASCII; .obj/.ply/.off also accepted).
        units: "auto" (millimetres if the largest extent exceeds 20), "m" or "mm".
        repair: merge duplicate vertices, drop duplicate and degenerate faces, and make
            the winding consistent with outward normals (each repair is reported).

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
        units_used = units
        report["units"] = units
    if units_used != "m":
        mesh.apply_scale(_SCALE[units_used])

    if repair:
        report.update(_repair(mesh))
    report["faces"] = int(len(mesh.faces))
    report["watertight"] = bool(mesh.is_watertight)
    return PartMesh(mesh=mesh, path=path, units=units_used, report=report)


def _repair(mesh: trimesh.Trimesh) -> dict:
    """In-place repairs; returns what each one changed."""
    out: dict = {}
    n_v = len(mesh.vertices)
    mesh.merge_vertices()
    out["merged_vertices"] = int(n_v - len(mesh.vertices))

    n_f = len(mesh.faces)
    mesh.update_faces(mesh.unique_faces())
    out["removed_duplicate_faces"] = int(n_f - len(mesh.faces))

    n_f = len(mesh.faces)
    mesh.update_faces(mesh.nondegenerate_faces())
    out["removed_degenerate_faces"] = int(n_f - len(mesh.faces))
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise AfpInputError("mesh has no non-degenerate faces after repair")

    # Winding: make it consistent per connected piece, then outward for closed pieces.
    before = mesh.face_normals.copy()
    trimesh.repair.fix_normals(mesh, multibody=True)
    after = mesh.face_normals
    flipped = int(np.count_nonzero(np.einsum("ij,ij->i", before, after) < 0))
    out["flipped_faces"] = flipped
    return out


def obj_for_drake(part: PartMesh, cache_dir: str | Path | None = None) -> Path:
    """Writes the (metre-scaled, repaired) mesh as OBJ for Drake and returns its path.

    The file name is a hash of the geometry, so repeated runs reuse it.
    """
    from afp_drake import PROJECT_ROOT

    cache = Path(cache_dir) if cache_dir is not None else PROJECT_ROOT / "cache" / "meshes"
    cache.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha1(
        np.ascontiguousarray(part.mesh.vertices, dtype=np.float64).tobytes()
        + np.ascontiguousarray(part.mesh.faces, dtype=np.int64).tobytes()
    ).hexdigest()[:16]
    out = cache / f"{part.path.stem}-{digest}.obj"
    if not out.exists():
        tmp = out.with_suffix(".obj.tmp")
        tmp.write_text(trimesh.exchange.obj.export_obj(part.mesh, include_normals=False))
        tmp.replace(out)
    return out
