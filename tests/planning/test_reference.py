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


def test_quintic_derivatives_are_those_of_s_and_it_holds_outside_0_1():
    """ds and dds against central differences of s and ds; 0 before τ = 0 and 1 after τ = 1,
    at rest there."""
    tau = np.linspace(0.02, 0.98, 49)
    h = 1e-6
    s_plus, ds_plus, _ = quintic(tau + h)
    s_minus, ds_minus, _ = quintic(tau - h)
    _, ds, dds = quintic(tau)
    assert_allclose(ds, (s_plus - s_minus) / (2 * h), rtol=1e-6, atol=1e-8)
    assert_allclose(dds, (ds_plus - ds_minus) / (2 * h), rtol=1e-6, atol=1e-6)
    assert np.abs(dds).max() > 5.0  # 10/√3 ≈ 5.77 at its peaks
    for value, expected in ((-0.5, 0.0), (0.0, 0.0), (1.0, 1.0), (1.5, 1.0), (3.0, 1.0)):
        s, ds, dds = quintic(value)
        assert (s, ds, dds) == (expected, 0.0, 0.0)


def test_a_free_motion_samples_its_poses_from_its_own_start_and_holds_its_ends():
    """A segment that starts at t0 = 2 s: sample() gives pose() at every time, the start pose
    before t0 and the end pose after it ends; a zero-duration segment is its end pose."""
    X_a = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.3, 0.0, 0.2])
    X_b = RigidTransform(RollPitchYaw(-0.4, 0.5, 1.0), [0.5, 0.1, 0.25])
    seg = FreeMotionSegment(2.0, 2.6, Phase.APPROACH, X_a=X_a, X_b=X_b)  # [t0, t1]
    t = np.array([1.0, 2.0, 2.15, 2.3, 2.45, 2.6, 3.5])
    p, R, contact = seg.sample(t)
    for k, t_k in enumerate(t):
        X = seg.pose(t_k)
        assert_allclose(p[k], X.translation(), atol=1e-12)
        assert_allclose(R[k], X.rotation().matrix(), atol=1e-9)
    assert_allclose(contact, p, atol=0)
    assert_allclose(p[0], X_a.translation(), atol=1e-15)
    assert_allclose(p[-1], X_b.translation(), atol=1e-15)
    assert_allclose(p[3], (X_a.translation() + X_b.translation()) / 2, atol=1e-12)  # s(½) = ½
    assert np.linalg.norm(seg.velocity(2.3)) == pytest.approx(
        1.875 * np.linalg.norm(X_b.translation() - X_a.translation()) / 0.6, rel=1e-12
    )
    instant = FreeMotionSegment(2.0, 2.0, Phase.APPROACH, X_a=X_a, X_b=X_b)
    p, R, _ = instant.sample(np.array([1.0, 2.0, 3.0]))
    assert_allclose(p, np.tile(X_b.translation(), (3, 1)), atol=1e-15)
    assert_allclose(R[1], X_b.rotation().matrix(), atol=1e-12)
    assert_allclose(instant.pose(2.0).translation(), X_b.translation(), atol=1e-15)
