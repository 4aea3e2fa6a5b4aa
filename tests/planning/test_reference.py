"""The free-motion timing keeps a quintic move under both its speed limits, the translational
and the rotational one, each reached exactly when it binds (closed form: the quintic's
peak rate is 15/8 of its mean)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from afp_drake.planning.reference import FreeMotionSegment, Phase, free_motion_duration, quintic

V_MAX, W_MAX, T_MIN = 0.1, 0.5, 0.2  # m/s, rad/s, s


def _peak_rates(X_a: RigidTransform, X_b: RigidTransform, duration: float):
    """Peak translational and angular speed of the segment, by finite differences."""
    seg = FreeMotionSegment(0.0, duration, Phase.APPROACH, X_a=X_a, X_b=X_b)
    t = np.linspace(0.0, duration, 4001)
    p, R, _ = seg.sample(t)
    dt = t[1] - t[0]
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    dR = np.einsum("nji,njk->nik", R[:-1], R[1:])  # R_k^T R_k+1
    angle = np.arccos(np.clip((np.trace(dR, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    return v.max(), (angle / dt).max()


def test_quintic_peak_rate_is_15_8_of_the_mean():
    _, ds, _ = quintic(np.linspace(0.0, 1.0, 100001))
    assert ds.max() == pytest.approx(1.875, rel=1e-9)


def test_a_pure_translation_is_timed_by_the_speed_limit():
    X_a, X_b = RigidTransform([0.3, 0.0, 0.2]), RigidTransform([0.3, 0.2, 0.2])
    duration = free_motion_duration(X_a, X_b, V_MAX, W_MAX, T_MIN)
    assert duration == pytest.approx(1.875 * 0.2 / V_MAX, rel=1e-12)
    v, w = _peak_rates(X_a, X_b, duration)
    assert v == pytest.approx(V_MAX, rel=1e-4)
    assert w == pytest.approx(0.0, abs=1e-9)


def test_a_pure_rotation_is_timed_by_the_angular_speed_limit():
    """No bundled scenario turns the tool enough for this limit to bind: only this test
    holds its factor."""
    X_a = RigidTransform([0.3, 0.0, 0.2])
    X_b = RigidTransform(RotationMatrix(RollPitchYaw(0.0, 0.0, 1.2)), [0.3, 0.0, 0.2])
    duration = free_motion_duration(X_a, X_b, V_MAX, W_MAX, T_MIN)
    assert duration == pytest.approx(1.875 * 1.2 / W_MAX, rel=1e-12)
    v, w = _peak_rates(X_a, X_b, duration)
    assert v == pytest.approx(0.0, abs=1e-12)
    assert w == pytest.approx(W_MAX, rel=1e-4)


def test_the_binding_limit_wins_and_a_short_move_takes_the_minimum():
    X_a = RigidTransform([0.3, 0.0, 0.2])
    X_b = RigidTransform(RotationMatrix(RollPitchYaw(0.3, 0.0, 0.0)), [0.3, 0.05, 0.2])
    duration = free_motion_duration(X_a, X_b, V_MAX, W_MAX, T_MIN)
    assert duration == pytest.approx(max(1.875 * 0.05 / V_MAX, 1.875 * 0.3 / W_MAX))
    v, w = _peak_rates(X_a, X_b, duration)
    assert v <= V_MAX * (1 + 1e-4) and w <= W_MAX * (1 + 1e-4)
    assert max(v / V_MAX, w / W_MAX) == pytest.approx(1.0, rel=1e-4)
    tiny = RigidTransform([0.3, 0.001, 0.2])
    assert free_motion_duration(X_a, tiny, V_MAX, W_MAX, T_MIN) == T_MIN
    assert_allclose(free_motion_duration(X_a, X_a, V_MAX, W_MAX, T_MIN), T_MIN)
