"""The roller's compression table (cell/roller_model.py): the static hydroelastic query
against the press rig at rest, its scaling with the modulus, the front edge as the lowest,
the interpolation between the table's rows, and its refusals."""

import numpy as np
import pytest

from afp_drake.cell import roller_model as rm
from afp_drake.cell.config import RollerConfig
from afp_drake.cell.press_rig import pressed_patch
from afp_drake.errors import AfpInputError


@pytest.fixture(scope="module")
def fresh():
    """The table computed in this session, not remembered from the process `make mutate`
    forks its test runs from (one table, about 5 s, for the tests of this module)."""
    rm._table.cache_clear()
    yield
    rm._table.cache_clear()


def test_the_static_query_sinks_as_deep_as_the_rig_at_rest(fresh):
    roller = RollerConfig()
    model = rm.RollerCompression(roller)
    patch = pressed_patch(roller, 3.0)
    assert model.depth(3.0) == pytest.approx(patch.delta, abs=4e-6)


def test_the_force_is_linear_in_the_modulus():
    base = RollerConfig()
    stiff = RollerConfig(hydroelastic_modulus=2 * base.hydroelastic_modulus)
    np.testing.assert_allclose(
        rm._forces(stiff, 0.0, "bottom"), 2 * rm._forces(base, 0.0, "bottom"), rtol=1e-9
    )


def test_the_table_rises_with_the_depth_from_zero_at_the_touch():
    roller = RollerConfig()
    f = rm._forces(roller, 0.0, "bottom")
    assert f.shape == rm.DEPTHS.shape
    assert np.all(f[rm.DEPTHS <= 0] == 0.0) and np.all(f[rm.DEPTHS > 1e-5] > 0)
    assert np.all(np.diff(f[rm.DEPTHS > 0]) > 0)
    front = rm._forces(roller, 0.0, "front")
    np.testing.assert_allclose(front, f, rtol=1e-6, atol=1e-9)  # the 16-gon's symmetry
    tilted = rm._forces(roller, 0.0, "bottom", np.radians(2.0))
    assert tilted[rm.DEPTHS < 0].max() > 0  # one end of the edge already in
    tilted_front = rm._forces(roller, 0.0, "front", np.radians(2.0))
    np.testing.assert_allclose(tilted_front, tilted, rtol=1e-3, atol=1e-6)
    curved = rm._forces(roller, 1 / 0.12, "bottom")
    k = rm.DEPTHS > 2e-4
    assert np.all(curved[k] < f[k])  # a convex part meets less of the roller


def test_the_table_is_a_grid_of_curvatures_and_tilts(fresh):
    roller = RollerConfig()
    model = rm.RollerCompression(roller)
    flat = model.depth(2.5)
    assert model.depth(2.5, curvature=rm.CURVATURES[1]) > flat
    assert model.depth(2.5, curvature=rm.CURVATURES[2]) > model.depth(2.5, rm.CURVATURES[1])
    # beyond the last row: its value
    assert model.depth(2.5, curvature=50.0) == model.depth(2.5, curvature=rm.CURVATURES[-1])
    assert model.depth(2.5, tilt=-np.radians(1.0)) == model.depth(2.5, tilt=np.radians(1.0))
    assert model.depth(2.5, tilt=np.radians(1.0)) < flat - 2e-5
    assert model.depth(2.5, tilt=rm.TILTS[-1]) < model.depth(2.5, tilt=np.radians(1.0))
    table = rm._table(*model._key)
    assert table.shape == (len(rm.CURVATURES), len(rm.TILTS), len(rm.DEPTHS))
    row = table[0, 0]
    assert flat == pytest.approx(np.interp(2.5, row, rm.DEPTHS), abs=1e-15)


def test_bilinear_interpolation_between_rows():
    grid = np.zeros((len(rm.CURVATURES), len(rm.TILTS)))
    grid += np.arange(len(rm.TILTS))[None, :] * 10.0  # along the tilt
    grid += np.array([0.0, 1.0, 3.0])[:, None]  # along the curvature
    half_tilt = 0.5 * (rm.TILTS[1] + rm.TILTS[2])
    assert rm.RollerCompression._bilinear(grid, 0.0, half_tilt) == pytest.approx(15.0)
    assert rm.RollerCompression._bilinear(grid, 1.0, 0.0) == pytest.approx(0.5)
    mid = 0.5 * (rm.CURVATURES[1] + rm.CURVATURES[2])
    assert rm.RollerCompression._bilinear(grid, mid, rm.TILTS[3]) == pytest.approx(32.0)


def test_out_of_the_table_is_refused_with_what_to_change(fresh):
    model = rm.RollerCompression(RollerConfig())
    for curvature in (-0.1, float("nan"), float("inf")):
        with pytest.raises(AfpInputError, match=r"must be ≥ 0 \(1/m\)"):
            model.depth(2.0, curvature=curvature)
    with pytest.raises(AfpInputError) as e:
        model.depth(2.0, tilt=np.radians(3.5))
    assert str(e.value) == (
        "the roller's axle is 3.5° off the surface at a touch (modelled up to 3°): the part "
        "is further off its placement than registration by touch handles"
    )
    model.depth(2.0, tilt=rm.TILTS[-1])  # the last tilt tabulated: fine
    top = rm._table(*model._key)[..., -1].min()
    for force in (0.0, -1.0, top, 1e4):
        with pytest.raises(
            AfpInputError,
            match=r"tabulated up to .* N; a touch held .* N \(lower commission.probe_force\)",
        ):
            model.depth(force)


def test_each_roller_dimension_changes_the_table():
    base = RollerConfig()
    forces = rm._forces(base, 0.0, "bottom")
    for change in ({"radius": 0.03}, {"width": 0.02}, {"resolution_hint": 0.005}):
        other = RollerConfig(**{**base.__dict__, **change})
        assert not np.allclose(rm._forces(other, 0.0, "bottom"), forces, rtol=1e-3), change
