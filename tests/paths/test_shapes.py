"""The analytic parts: each a closed, outward solid whose top is its formula (checked at
the vertices), its size, thickness, units and resolution as asked; the NACA profile
against its published thickness and camber; and the refusals."""

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose

from afp_drake.errors import AfpInputError
from afp_drake.paths import shapes
from afp_drake.paths.mesh_io import load_part_mesh


def loaded(path):
    return trimesh.load_mesh(path, process=True)


def top_vertices(mesh, size):
    """The top surface's vertices: the upper of the two at each (x, y)."""
    v = mesh.vertices
    order = np.lexsort((-v[:, 2], np.round(v[:, 1], 9), np.round(v[:, 0], 9)))
    v = v[order]
    first = np.r_[True, np.any(np.abs(np.diff(v[:, :2], axis=0)) > 1e-9, axis=1)]
    return v[first]


def check_solid(path, size, volume=None):
    mesh = loaded(path)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward
    assert_allclose(
        mesh.bounds[:, :2], [[-size[0] / 2, -size[1] / 2], [size[0] / 2, size[1] / 2]], atol=1e-7
    )
    if volume is not None:
        assert mesh.volume == pytest.approx(volume, rel=1e-3)
    return mesh


def test_heightfield_solid_is_closed_outward_and_has_its_top(tmp_path):
    def top(x, y):
        return 0.01 * x + 0.02 * y * y

    path = shapes.heightfield_solid(tmp_path / "h.stl", top, (0.2, 0.1), 0.01, 0.01)
    mesh = check_solid(path, (0.2, 0.1), volume=0.2 * 0.1 * 0.01)
    t = top_vertices(mesh, (0.2, 0.1))
    assert len(t) == 21 * 11  # ceil(0.2/0.01)+1 by ceil(0.1/0.01)+1
    assert_allclose(t[:, 2], top(t[:, 0], t[:, 1]), atol=1e-8)
    assert_allclose(mesh.bounds[0, 2], top(-0.1, 0.0) - 0.01, atol=1e-8)
    # the binary STL's header names the maker
    assert path.read_bytes()[:15] == b"afp_drake shape"


def test_a_thickness_function_and_its_floor(tmp_path):
    def top(x, y):
        return 0 * x

    path = shapes.heightfield_solid(
        tmp_path / "w.stl", top, (0.2, 0.1), lambda x, y: 0.01 + 0.05 * x, 0.01
    )
    check_solid(path, (0.2, 0.1), volume=0.2 * 0.1 * 0.01)  # the wedge's mean thickness
    # a thickness under 0.1 mm is floored there (a solid needs a bottom apart from its top)
    path = shapes.heightfield_solid(tmp_path / "thin.stl", top, (0.2, 0.1), 0.0, 0.01)
    mesh = check_solid(path, (0.2, 0.1), volume=0.2 * 0.1 * 1e-4)
    assert mesh.bounds[0, 2] == pytest.approx(-1e-4, abs=1e-9)


def test_millimetres_scale_the_file(tmp_path):
    m = loaded(shapes.cylinder_section(tmp_path / "m.stl", units="m"))
    mm = loaded(shapes.cylinder_section(tmp_path / "mm.stl", units="mm"))
    assert_allclose(mm.vertices, m.vertices * 1000.0, rtol=1e-6, atol=1e-3)
    assert load_part_mesh(tmp_path / "mm.stl").units == "mm"


def test_a_coarse_resolution_still_makes_a_grid(tmp_path):
    path = shapes.heightfield_solid(tmp_path / "c.stl", lambda x, y: 0 * x, (0.2, 0.1), 0.01, 0.1)
    mesh = loaded(path)
    assert len(top_vertices(mesh, (0.2, 0.1))) == 3 * 2  # 0.2/0.1 + 1 by 2 (at least 2)


@pytest.mark.parametrize(
    "make, kw, formula",
    [
        (shapes.cylinder_section, {"radius": 0.5}, lambda x, y: np.sqrt(0.25 - x * x) - 0.5),
        (shapes.trough, {"radius": 0.8}, lambda x, y: 0.8 - np.sqrt(0.64 - x * x)),
        (
            shapes.curved_sheet,
            {"amplitude": 0.01, "size": (0.3, 0.26)},
            lambda x, y: 0.01 * np.cos(np.pi * x / 0.3) * np.cos(np.pi * y / 0.26),
        ),
    ],
)
def test_each_part_has_its_formula_on_top(tmp_path, make, kw, formula):
    path = make(tmp_path / "p.stl", **kw)
    mesh = loaded(path)
    assert mesh.is_watertight and mesh.volume > 0
    t = top_vertices(mesh, None)
    assert_allclose(t[:, 2], formula(t[:, 0], t[:, 1]), atol=1e-7)  # float32 STL


def test_default_sizes_and_thicknesses(tmp_path):
    for make, size, thickness in (
        (shapes.cylinder_section, (0.28, 0.30), 0.01),
        (shapes.curved_sheet, (0.30, 0.26), 0.005),
        (shapes.trough, (0.26, 0.28), 0.01),
    ):
        mesh = check_solid(make(tmp_path / "p.stl"), size)
        # a constant thickness under a curved top: volume = area × thickness
        assert mesh.volume == pytest.approx(size[0] * size[1] * thickness, rel=1e-4)


def test_the_naca_profile(tmp_path):
    chord = 0.3
    path = shapes.airfoil_section(tmp_path / "wing.stl", naca="2412", chord=chord, span=0.2)
    mesh = check_solid(path, (chord, 0.2))
    v = mesh.vertices
    # 12 % thick: the profile's largest thickness, at 30 % of the chord
    x = np.unique(np.round(v[:, 0], 9))
    thick = np.array([np.ptp(v[np.isclose(v[:, 0], xi, atol=1e-9), 2]) for xi in x])
    assert thick.max() == pytest.approx(0.12 * chord, rel=5e-3)
    assert x[np.argmax(thick)] + chord / 2 == pytest.approx(0.3 * chord, abs=0.02 * chord)
    # 2 % camber at 40 %: the mid line's height there
    at = np.isclose(x, -chord / 2 + 0.4 * chord, atol=0.003)
    mid = [
        0.5
        * (
            v[np.isclose(v[:, 0], xi, atol=1e-9), 2].max()
            + v[np.isclose(v[:, 0], xi, atol=1e-9), 2].min()
        )
        for xi in x[at]
    ]
    assert np.max(mid) == pytest.approx(0.02 * chord, rel=0.02)
    # a symmetric profile: no camber
    sym = loaded(shapes.airfoil_section(tmp_path / "sym.stl", naca="0012", chord=chord))
    assert sym.bounds[1, 2] == pytest.approx(-sym.bounds[0, 2], rel=1e-3)


CAMBER = (
    ": a cambered profile needs both its camber (1st digit) and its position (2nd) > 0 (or "
    "both 0), and a thickness (last two) > 0"
)


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda p: shapes.heightfield_solid(p, lambda x, y: 0 * x, units="in"),
            "units = 'in'; use 'm' or 'mm'",
        ),
        (
            lambda p: shapes.heightfield_solid(p, lambda x, y: 0 * x, size=(0.3, 0.0)),
            "size = (0.3, 0.0) must be two lengths > 0 (m)",
        ),
        (
            lambda p: shapes.heightfield_solid(p, lambda x, y: 0 * x, size=(0.3,)),
            "size = (0.3,) must be two lengths > 0 (m)",
        ),
        (
            lambda p: shapes.heightfield_solid(p, lambda x, y: 0 * x, size=(0.3, np.inf)),
            "size = (0.3, inf) must be two lengths > 0 (m)",
        ),
        (
            lambda p: shapes.heightfield_solid(p, lambda x, y: 0 * x, resolution=0.0),
            "resolution = 0.0 must be in (0, 0.3] m",
        ),
        (
            lambda p: shapes.heightfield_solid(p, lambda x, y: 0 * x, resolution=0.31),
            "resolution = 0.31 must be in (0, 0.3] m",
        ),
        (
            lambda p: shapes.cylinder_section(p, radius=0.14),
            "size[0] = 0.28 m must be below the diameter 0.28 m",
        ),
        (
            lambda p: shapes.trough(p, radius=0.1),
            "size[0] = 0.26 m must be below the diameter 0.2 m",
        ),
        (
            lambda p: shapes.airfoil_section(p, naca="241"),
            "naca = '241'; give the 4 digits of a NACA profile, e.g. 2412",
        ),
        (
            lambda p: shapes.airfoil_section(p, naca="24a2"),
            "naca = '24a2'; give the 4 digits of a NACA profile, e.g. 2412",
        ),
        (
            lambda p: shapes.airfoil_section(p, naca="2012"),
            f"naca = '2012'{CAMBER}",
        ),
        (
            lambda p: shapes.airfoil_section(p, naca="0412"),
            f"naca = '0412'{CAMBER}",
        ),
        (
            lambda p: shapes.airfoil_section(p, naca="2400"),
            f"naca = '2400'{CAMBER}",
        ),
    ],
)
def test_refusals(tmp_path, call, message):
    with pytest.raises(AfpInputError) as e:
        call(tmp_path / "x.stl")
    assert str(e.value) == message
    assert not (tmp_path / "x.stl").exists()


def test_resolution_equal_to_the_smaller_side_is_accepted(tmp_path):
    shapes.heightfield_solid(
        tmp_path / "x.stl", lambda x, y: 0 * x, size=(0.3, 0.2), resolution=0.2
    )
