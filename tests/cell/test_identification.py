"""The identification fits on data of known truth: exact without noise, within their own
σ with it, and a clear refusal where the data cannot tell the unknowns apart."""

import numpy as np
import pytest

from afp_drake.cell.identification import (
    condition_number,
    fit_joint_friction,
    fit_tool_load,
    tool_load_regressor,
)
from afp_drake.errors import AfpInputError

NOMINAL_MASS, NOMINAL_COM = 1.0, np.array([0.0, 0.0, 0.06])


def _gravity_directions(k, seed=0):
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(k, 3))
    return 9.81 * g / np.linalg.norm(g, axis=1, keepdims=True)


def _readings(g_S, t, dm, dh, b_F, d_F, b_M):
    F = dm * g_S + b_F + np.outer(t, d_F)
    M = np.cross(dh, g_S) + b_M
    return np.hstack([F, M])


def test_tool_load_fit_is_exact_on_noise_free_readings():
    g_S, t = _gravity_directions(8), np.linspace(0.0, 20.0, 8)
    dm, dh = 0.13, np.array([0.004, -0.002, 0.009])
    b_F, d_F, b_M = (
        np.array([0.1, -0.2, 0.3]),
        np.array([0.002, 0.0, -0.004]),
        np.array([0.01, 0.02, -0.005]),
    )
    fit = fit_tool_load(g_S, _readings(g_S, t, dm, dh, b_F, d_F, b_M), t, NOMINAL_MASS, NOMINAL_COM)
    assert fit.mass == pytest.approx(NOMINAL_MASS + dm, abs=1e-12)
    expected_com = (NOMINAL_MASS * NOMINAL_COM + dh) / (NOMINAL_MASS + dm)
    np.testing.assert_allclose(fit.p_SToolcm, expected_com, atol=1e-12)
    np.testing.assert_allclose(fit.force_offset, b_F, atol=1e-10)
    np.testing.assert_allclose(fit.force_drift, d_F, atol=1e-12)
    np.testing.assert_allclose(fit.torque_offset, b_M, atol=1e-12)
    assert fit.residual_rms.max() < 1e-10


def test_tool_load_fit_error_is_within_its_own_sigma_with_noise():
    rng = np.random.default_rng(3)
    g_S, t = _gravity_directions(10, seed=4), np.linspace(0.0, 25.0, 10)
    dm = 0.1
    clean = _readings(g_S, t, dm, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    errors = []
    for _ in range(20):
        noisy = clean + rng.normal(0.0, [0.003] * 3 + [1e-4] * 3, size=clean.shape)
        fit = fit_tool_load(g_S, noisy, t, NOMINAL_MASS, NOMINAL_COM)
        errors.append((fit.mass - NOMINAL_MASS - dm) / fit.sigma[0])
    # 20 draws of a unit normal: |mean| well under 1, spread about 1.
    assert abs(np.mean(errors)) < 1.0 and 0.4 < np.std(errors) < 1.8


def test_tool_load_fit_refuses_poses_that_cannot_tell_the_unknowns_apart():
    g_S, t = _gravity_directions(3), np.arange(3.0)
    with pytest.raises(AfpInputError, match="3 poses.*at least 4"):
        fit_tool_load(g_S, np.zeros((3, 6)), t, NOMINAL_MASS, NOMINAL_COM)
    same = np.tile([0.0, 0.0, -9.81], (6, 1))  # the tool never turned
    with pytest.raises(AfpInputError, match="condition number.*load_wrist"):
        fit_tool_load(same, np.zeros((6, 6)), np.arange(6.0), NOMINAL_MASS, NOMINAL_COM)
    assert np.isinf(condition_number(np.zeros((6, 2))))


def test_the_regressor_columns_are_the_model_derivatives():
    """Each column of the regressor is ∂reading/∂θ_i, checked by finite differences."""
    g_S, t = _gravity_directions(5, seed=7), np.linspace(1.0, 9.0, 5)
    A = tool_load_regressor(g_S, t)
    theta = np.random.default_rng(1).normal(size=13)

    def readings(th):
        return _readings(g_S, t, th[0], th[1:4], th[4:7], th[7:10], th[10:13]).reshape(-1)

    for i in range(13):
        e = np.zeros(13)
        e[i] = 1e-6
        np.testing.assert_allclose(
            (readings(theta + e) - readings(theta - e)) / 2e-6, A[:, i], atol=1e-6
        )


def _friction(v, fc, fs, fv, vs):
    return fv * v + (fc + (fs - fc) * np.exp(-((v / vs) ** 2))) * np.sign(v)


def test_friction_fit_recovers_each_joint():
    speeds = np.array([0.04, 0.07, 0.1, 0.15, 0.25, 0.4, 0.55])
    v1 = np.concatenate([speeds, -speeds])
    fc = np.array([7.1, 5.1, 6.8, 6.9, 2.1, 2.3])
    fs, fv = 1.2 * fc, np.array([15.7, 13.9, 17.9, 13.6, 4.5, 4.7])
    vs = np.array([0.05, 0.03, 0.08, 0.05, 0.035, 0.1])  # each seen by 0.04 rad/s
    v = np.column_stack([v1 * (1 + 0.01 * j) for j in range(6)])
    r = np.column_stack([_friction(v[:, j], fc[j], fs[j], fv[j], vs[j]) for j in range(6)])
    fit = fit_joint_friction(v, r)
    np.testing.assert_allclose(fit.coulomb, fc, rtol=0.02)
    np.testing.assert_allclose(fit.viscous, fv, rtol=0.01)
    np.testing.assert_allclose(fit.static, fs, rtol=0.05)
    # without breakaway, F_s = F_c
    r0 = np.column_stack([_friction(v[:, j], fc[j], fc[j], fv[j], 0.05) for j in range(6)])
    fit0 = fit_joint_friction(v, r0)
    np.testing.assert_allclose(fit0.static, fc, rtol=0.01)


def test_friction_fit_needs_speeds_both_ways():
    v = np.array([[0.1] * 6, [0.2] * 6, [0.3] * 6, [-0.1] * 6, [-0.2] * 6])
    with pytest.raises(AfpInputError, match="joint 1 ran at fewer than 3 negative speeds"):
        fit_joint_friction(v, np.zeros_like(v))


def test_condition_number_scales_each_column_to_unit_norm():
    A = np.array([[1.0, 0.0], [0.0, 1000.0]])
    assert condition_number(A) == pytest.approx(1.0)  # unscaled: 1000
    B = np.array([[1.0, 1.0], [0.0, 1e-3]])
    assert condition_number(B) == pytest.approx(np.linalg.cond(B / np.linalg.norm(B, axis=0)))


def test_regressor_needs_a_time_per_reading():
    with pytest.raises(AfpInputError, match="3 gravity vectors, 2 times"):
        tool_load_regressor(_gravity_directions(3), [0.0, 1.0])


def test_tool_load_fit_reports_its_residuals_and_sigma():
    rng = np.random.default_rng(5)
    g_S, t = _gravity_directions(7, seed=2), np.linspace(0.0, 12.0, 7)
    clean = _readings(
        g_S, t, 0.05, np.array([0.001, 0.0, 0.002]), np.zeros(3), np.zeros(3), np.zeros(3)
    )
    noisy = clean + rng.normal(0.0, [0.01] * 3 + [5e-4] * 3, size=clean.shape)
    fit = fit_tool_load(g_S, noisy, t, NOMINAL_MASS, NOMINAL_COM)
    A = tool_load_regressor(g_S, t)
    theta = np.linalg.lstsq(A, noisy.ravel(), None)[0]
    res = (noisy.ravel() - A @ theta).reshape(7, 6)
    assert fit.residual_rms[0] == pytest.approx(np.sqrt(np.mean(res[:, :3] ** 2)), rel=1e-9)
    assert fit.residual_rms[1] == pytest.approx(np.sqrt(np.mean(res[:, 3:] ** 2)), rel=1e-9)
    s2 = float(res.ravel() @ res.ravel()) / (42 - 13)
    np.testing.assert_allclose(fit.sigma, np.sqrt(np.diag(s2 * np.linalg.inv(A.T @ A))), rtol=1e-9)
    assert fit.condition == pytest.approx(condition_number(A))
    np.testing.assert_allclose(fit.torque_offset, theta[10:], rtol=1e-9)


def test_four_poses_are_enough_and_the_condition_bar_is_inclusive():
    g_S = 9.81 * np.array([[0, 0, -1.0], [1.0, 0, 0], [0, 1.0, 0], [-0.6, -0.6, 0.53]])
    g_S /= np.linalg.norm(g_S, axis=1, keepdims=True) / 9.81
    t = np.array([0.0, 3.0, 7.0, 12.0])
    readings = _readings(g_S, t, 0.1, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    cond = condition_number(tool_load_regressor(g_S, t))
    fit = fit_tool_load(g_S, readings, t, NOMINAL_MASS, NOMINAL_COM, max_condition=cond)
    assert fit.mass == pytest.approx(NOMINAL_MASS + 0.1, abs=1e-9)
    with pytest.raises(AfpInputError, match="^tool-load identification: the poses' regressor"):
        fit_tool_load(g_S, readings, t, NOMINAL_MASS, NOMINAL_COM, max_condition=cond * 0.999)


def test_nearly_one_orientation_is_refused_with_the_setting_to_change():
    g = np.array([0.0, 0.0, -9.81])
    g_S = np.array([g + 1e-4 * k * np.array([1.0, -1.0, 0.5]) for k in range(6)])
    cond = condition_number(tool_load_regressor(g_S, np.arange(6.0)))
    assert np.isfinite(cond) and cond > 100
    with pytest.raises(AfpInputError) as info:
        fit_tool_load(g_S, np.zeros((6, 6)), np.arange(6.0), NOMINAL_MASS, NOMINAL_COM)
    assert str(info.value) == (
        f"tool-load identification: the poses' regressor has condition number {cond:.3g} "
        "(> 100): the tool orientations do not tell load and offsets apart; turn the wrist "
        "further between poses (commission.load_wrist)"
    )
    with pytest.raises(AfpInputError) as info:
        fit_tool_load(g_S[:3], np.zeros((3, 6)), np.arange(3.0), NOMINAL_MASS, NOMINAL_COM)
    assert str(info.value) == (
        "tool-load identification: 3 poses; it needs at least 4 tool orientations "
        "(13 unknowns, 6 readings a pose; commission.load_poses)"
    )


def test_friction_fit_reports_the_stribeck_velocity_and_residuals():
    speeds = np.array([0.04, 0.07, 0.1, 0.15, 0.25, 0.4, 0.55])
    v = np.column_stack([np.concatenate([speeds, -speeds])] * 2)
    r = np.column_stack(
        [_friction(v[:, 0], 5.0, 6.0, 12.0, 0.06), _friction(v[:, 1], 2.0, 3.0, 4.0, 0.1)]
    )
    fit = fit_joint_friction(v, r)
    from afp_drake.cell.identification import STRIBECK_GRID

    for j, vs in enumerate((0.06, 0.1)):
        nearest = STRIBECK_GRID[np.argmin(np.abs(np.log(STRIBECK_GRID / vs)))]
        assert fit.stribeck_velocity[j] == pytest.approx(nearest, rel=0.11)
    assert (fit.residual_rms < 0.02).all() and (fit.residual_rms > 0).all()
    noisy = r + np.random.default_rng(0).normal(0.0, 0.05, r.shape)
    assert (fit_joint_friction(v, noisy).residual_rms > 0.02).all()


def test_friction_rising_with_speed_falls_back_to_coulomb_and_viscous():
    """Sliding friction above the breakaway (F_s < F_c) has no Stribeck dip: the fit is
    Coulomb + viscous, F_s = F_c, at the grid's first v_s."""
    from afp_drake.cell.identification import STRIBECK_GRID

    speeds = np.array([0.04, 0.07, 0.1, 0.15, 0.25, 0.4, 0.55])
    v = np.column_stack([np.concatenate([speeds, -speeds])])
    r = _friction(v, 5.0, 3.0, 10.0, 0.08)  # dips below F_c at low speed
    fit = fit_joint_friction(v, r)
    assert fit.static[0] == fit.coulomb[0]
    assert fit.stribeck_velocity[0] == STRIBECK_GRID[0]
    A = np.column_stack([v[:, 0], np.sign(v[:, 0])])
    x = np.linalg.lstsq(A, r[:, 0], None)[0]
    assert fit.viscous[0] == pytest.approx(x[0]) and fit.coulomb[0] == pytest.approx(x[1])
    assert fit.residual_rms[0] == pytest.approx(np.sqrt(np.mean((r[:, 0] - A @ x) ** 2)))


def test_a_standing_joint_is_no_speed():
    speeds = np.array([0.1, 0.2, 0.3])
    v = np.column_stack([np.concatenate([speeds, -speeds[:2], [0.0]])])
    with pytest.raises(AfpInputError) as info:
        fit_joint_friction(v, np.zeros_like(v))
    assert str(info.value) == (
        "friction identification: joint 1 ran at fewer than 3 negative speeds; it needs 3 "
        "or more each way (commission.friction_speeds)"
    )
