"""The FE roller's pieces (cell/roller_fe.py) on coarse meshes: the annulus mesh, the
press's scaling (force linear in the width and in the modulus), its curve's figures, and
the interpolation of a curve; the Hertz check on a fine mesh is tests/cell/test_roller_fe.py."""

import numpy as np
import pytest

from afp_drake.cell import roller_fe as fe
from afp_drake.errors import AfpInputError

ROLLER = fe.FeRoller(0.025, 0.0125, 0.03, 2e6)


def test_the_annulus_mesh_is_refined_outwards_and_towards_the_bottom():
    mesh = fe._annulus(25.0, 12.5, 4, 16)
    assert mesh.cells.shape == (4 * 16, 4) and mesh.npoints == 5 * 16
    r = np.hypot(*mesh.points.T).reshape(5, 16)
    np.testing.assert_allclose(r[0], 12.5)
    np.testing.assert_allclose(r[-1], 25.0)
    rings = r[:, 0]
    assert np.all(np.diff(np.diff(rings)) < 0)  # thinner towards the outer surface
    theta = np.arctan2(mesh.points[:16, 1], mesh.points[:16, 0])
    assert theta[8] == pytest.approx(-np.pi / 2)  # a node at the bottom
    gaps = np.diff(np.unwrap(theta))
    assert gaps[8] < gaps[0] and gaps[7] < gaps[1]  # finer near the bottom
    p0, p1, p2, p3 = (mesh.points[mesh.cells[:, k]] for k in range(4))
    u, v = p2 - p0, p3 - p1  # the diagonals: the shoelace area is half their cross product
    area = 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    assert np.all(area > 0)  # counter-clockwise
    assert np.unique(mesh.cells).size == mesh.npoints  # every node in a cell


@pytest.fixture  # function scope (make mutate maps mutants through the tests that run them)
def coarse():
    return fe.press_fe(ROLLER, 2e-4, increments=2, n_r=4, n_t=96)


def test_a_coarse_press_gives_an_increasing_curve_and_its_figures(coarse):
    c = coarse
    assert c.delta.tolist() == pytest.approx([0.0, 1e-4, 2e-4])
    assert c.force[0] == pytest.approx(0.0, abs=1e-9) and np.all(np.diff(c.force) > 0)
    assert c.contact_length[0] == 0.0 and np.all(c.contact_length[1:] > 0)
    assert np.all(np.diff(c.contact_length) > 0)
    np.testing.assert_allclose(
        c.mean_pressure[1:], c.force[1:] / (c.contact_length[1:] * ROLLER.width), rtol=1e-12
    )
    assert c.mean_pressure[0] == 0.0
    assert len(c.profiles) == 3
    x, p = c.profiles[-1]
    assert p.max() == pytest.approx(c.peak_pressure[-1])
    assert abs(x[np.argmax(p)]) < 0.5 * c.contact_length[-1]  # under the axle
    assert x.max() - x.min() < c.contact_length[-1]  # the pressed nodes, inside the edges
    assert 0 <= c.max_penetration < 0.05 * c.delta[-1]
    # Hertz (a cylinder on a rigid plane) within the coarse mesh's error
    E_star = ROLLER.youngs_modulus / (1 - ROLLER.poisson_ratio**2)
    a = np.sqrt(4 * (c.force[-1] / ROLLER.width) * ROLLER.radius / (np.pi * E_star))
    assert c.contact_length[-1] == pytest.approx(2 * a, rel=0.35)


def test_the_force_is_linear_in_the_width_and_in_the_modulus(coarse):
    wide = fe.press_fe(fe.FeRoller(0.025, 0.0125, 0.06, 2e6), 2e-4, increments=2, n_r=4, n_t=96)
    np.testing.assert_allclose(wide.force, 2 * coarse.force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(wide.contact_length, coarse.contact_length, rtol=1e-9)
    stiff = fe.press_fe(fe.FeRoller(0.025, 0.0125, 0.03, 4e6), 2e-4, increments=2, n_r=4, n_t=96)
    np.testing.assert_allclose(stiff.force, 2 * coarse.force, rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(stiff.peak_pressure, 2 * coarse.peak_pressure, rtol=1e-5)


def test_a_curve_interpolated_at_a_force():
    curve = fe.FeCurve(
        delta=np.array([0.0, 1e-4, 3e-4]),
        force=np.array([0.0, 2.0, 10.0]),
        contact_length=np.array([0.0, 0.004, 0.008]),
        peak_pressure=np.array([0.0, 1e5, 3e5]),
        mean_pressure=np.array([0.0, 5e4, 1e5]),
        profiles=[],
        max_penetration=0.0,
    )
    got = curve.at_force(6.0)
    assert got == {
        "delta": pytest.approx(2e-4),
        "contact_length": pytest.approx(0.006),
        "peak_pressure": pytest.approx(2e5),
        "mean_pressure": pytest.approx(7.5e4),
        "force": 6.0,
    }
    assert curve.at_force(10.0)["delta"] == pytest.approx(3e-4)  # the end is on the curve
    assert curve.at_force(0.0)["delta"] == 0.0
    with pytest.raises(AfpInputError) as e:
        curve.at_force(10.5)
    assert str(e.value) == "the FE press reached 10 N; 10.5 N is past it (a larger delta_max)"
    with pytest.raises(AfpInputError):
        curve.at_force(-0.1)
    # dF/dδ, second order between unequal steps h1 = 1e-4, h2 = 2e-4 m at the middle
    # knot, (h1² F2 − h2² F0 + (h2² − h1²) F1) / (h1 h2 (h1 + h2)) = 8e4/3 N/m; one-sided
    # at the end, (10 − 2) / 2e-4 = 4e4 N/m
    assert curve.stiffness_at(2.0) == pytest.approx(8e4 / 3)
    assert curve.stiffness_at(10.0) == pytest.approx(4e4)
    assert curve.stiffness_at(6.0) == pytest.approx(0.5 * (8e4 / 3 + 4e4))


@pytest.mark.parametrize(
    "roller, words",
    [
        (fe.FeRoller(0.025, 0.025, 0.03, 2e6), "need 0 < core_radius (0.025) < radius (0.025)"),
        (fe.FeRoller(0.025, 0.0, 0.03, 2e6), "core_radius (0.0)"),
        (fe.FeRoller(0.025, 0.01, 0.0, 2e6), "and width (0.0) > 0 m"),
        (fe.FeRoller(0.025, 0.01, 0.03, 0.0), "need E > 0 (got 0.0 Pa)"),
        (fe.FeRoller(0.025, 0.01, 0.03, 2e6, -0.1), "0 ≤ ν < 0.5 (got -0.1)"),
        (fe.FeRoller(0.025, 0.01, 0.03, 2e6, 0.5), "(got 0.5)"),
    ],
)
def test_a_roller_the_model_cannot_take_is_refused(roller, words):
    with pytest.raises(AfpInputError) as e:
        roller.validate()
    assert words in str(e.value) and str(e.value).startswith("FE roller: need")


def test_the_limits_of_a_roller_are_valid():
    fe.FeRoller(0.025, 1e-6, 1e-6, 1.0, 0.0).validate()
    fe.FeRoller(0.025, 0.0249, 0.03, 2e6, 0.4999).validate()
