"""The tow ribbon of the Meshcat ply scene (studies/ply_scene.py): a straight band on a flat
plate gives the band's rectangle, lifted off the surface, facing along the normal."""

import numpy as np
import pytest

from afp_drake.studies.ply_quality import Band
from afp_drake.studies.ply_scene import RIBBON_LIFT_M, tow_ribbon


def test_a_straight_band_is_its_rectangle_facing_the_normal():
    x = np.linspace(0.0, 0.2, 41)
    centre = np.c_[x, np.full_like(x, 0.05), np.zeros_like(x)]
    normal = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    v, f = tow_ribbon(Band("T01", centre, normal, 0.01))
    assert v.shape == (82, 3) and f.shape == (80, 3)
    # the two edges 5 mm either side of the centre line (l = n × t = +y), lifted along n
    assert np.allclose(v[:41, 1], 0.045) and np.allclose(v[41:, 1], 0.055)
    assert np.allclose(v[:, 2], RIBBON_LIFT_M)
    tri = v[f]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (cross[:, 2] > 0).all()  # every face wound towards +n
    assert 0.5 * np.linalg.norm(cross, axis=1).sum() == pytest.approx(0.2 * 0.01, rel=1e-9)
