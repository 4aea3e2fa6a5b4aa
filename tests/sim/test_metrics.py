"""Metrics of a run (docs/design.md §6) on signals with known answers."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afp_drake.sim.metrics import (
    RunSignals,
    count_rising,
    deviation_angle_deg,
    force_peak,
    rmse_axis,
    rmse_xyz,
    settling_time,
    summarize,
)


def test_rmse_is_paper_eq_60():
    p_d = np.zeros((4, 3))
    p = np.array([[1.0, 0, 0], [0, 2.0, 0], [0, 0, 2.0], [1.0, 1.0, 1.0]])
    # sqrt((1 + 4 + 4 + 3) / 4)
    assert rmse_xyz(p, p_d) == pytest.approx(np.sqrt(3.0))
    assert_allclose(rmse_axis(p, p_d), np.sqrt([2 / 4, 5 / 4, 5 / 4]))


@pytest.mark.parametrize("tilt_deg", [0.0, 1.0, 10.0, 45.0])
def test_deviation_angle_is_90_for_a_normal_tool(tilt_deg):
    n = np.array([[0.0, 0.0, 1.0]])
    a = np.radians(tilt_deg)
    tool_axis = np.array([[np.sin(a), 0.0, -np.cos(a)]])  # into the part, tilted
    assert deviation_angle_deg(tool_axis, n)[0] == pytest.approx(90.0 - tilt_deg)


def test_settling_time_and_rising_edges():
    t = np.arange(0, 1.0, 0.01)
    err = np.exp(-t / 0.1)
    # e^{-t/0.1} ≤ 0.02 from t = 0.1 ln 50 = 0.391 s on
    assert settling_time(t, err, 0.02) == pytest.approx(0.40, abs=0.011)
    assert np.isnan(settling_time(t, np.ones_like(t), 0.5))
    assert count_rising(np.array([0, 1, 1, 0, 1, 0, 0, 1], dtype=bool)) == 3


def make_signals(n=1000, dt=1e-3, t0=0.0, course="T1"):
    """A run of n samples: a course from 0.2 s, touching from 0.3 s at 10.5 N, 1 mm off
    (5 mm before the touch)."""
    t = t0 + np.arange(n) * dt
    on = t >= t0 + 0.2  # course from 0.2 s
    contact = t >= t0 + 0.3  # touching from 0.3 s
    p_d = np.c_[t, np.zeros(n), np.zeros(n)]
    p = p_d + np.where(contact, 1e-3, 5e-3)[:, None] * np.array([0.0, 1.0, 0.0])
    f = np.where(contact, 10.5, 0.0)
    axis = np.tile([0.0, 0.0, -1.0], (n, 1))
    normal = np.tile([0.0, 0.0, 1.0], (n, 1))
    return RunSignals(
        t=t,
        p_contact=p,
        p_desired=p_d,
        on_course=on,
        in_contact=contact,
        f_normal=f,
        f_desired=10.0,
        tool_axis=axis,
        normal=normal,
        saturated=np.zeros(n),
        nn_diverged=np.zeros(n, dtype=bool),
        course_index=np.zeros(n),
        course_names=[course],
    )


def test_summary_uses_the_contact_phase_for_the_headline():
    s = summarize(make_signals())
    assert s["rmse_xyz_m"] == pytest.approx(1e-3)  # only from first contact on
    whole = np.sqrt((300 * 25e-6 + 700 * 1e-6) / 1000)
    assert s["rmse_xyz_all_m"] == pytest.approx(whole)
    assert s["force_rmse_n"] == pytest.approx(0.5)
    assert s["force_rmse_pct"] == pytest.approx(5.0)
    assert s["phi_rms_deg"] == pytest.approx(0.0, abs=1e-9)
    assert s["first_contact_s"] == pytest.approx(0.3)
    assert s["contact_losses"] == 0
    assert s["per_course"][0]["rmse_xyz_m"] == pytest.approx(1e-3)


def test_contact_losses_count_each_lift_off_in_the_contact_phase():
    sig = make_signals()
    contact = sig.in_contact.copy()
    contact[500:520] = False
    contact[700:705] = False
    sig.in_contact = contact
    assert summarize(sig)["contact_losses"] == 2


def test_settling_is_measured_until_the_end_of_the_first_course():
    sig = make_signals()
    on = sig.on_course.copy()
    on[800:900] = False  # a transfer off the path after the first course
    sig.on_course = on
    p = sig.p_contact.copy()
    p[800:900] += [0.0, 0.05, 0.0]
    sig.p_contact = p
    s = summarize(sig)
    # e0 = 5 mm, band max(0.1 mm, 0.25 mm) = 0.25 mm: never within band (1 mm in contact)
    assert np.isnan(s["settling_time_s"])
    sig.p_contact[300:800] = sig.p_desired[300:800]
    assert summarize(sig)["settling_time_s"] == pytest.approx(0.3)


def test_force_peak_window_skips_the_landing_and_includes_lift_off():
    t = np.arange(0, 2.0, 1e-3)
    on = (t >= 0.1) & (t < 1.5)
    contact = (t >= 0.3) & (t < 1.7)  # the roller leaves 0.2 s after the course ends
    f = np.where(contact, 10.0, 0.0)
    f[(t >= 0.3) & (t < 0.45)] = 15.0  # landing transient (< 0.2 s after first contact)
    f[(t >= 1.6) & (t < 1.61)] = 12.0  # at lift-off, after the course
    peak, when = force_peak(t, f, on, contact, after_s=0.2)
    assert peak == pytest.approx(12.0)
    assert when == pytest.approx(1.6, abs=1e-3)
    assert np.isnan(force_peak(t, f, on, np.zeros_like(contact), 0.2)[0])


def test_sensor_force_is_reported_beside_the_contact_force():
    s = make_signals()
    s.f_sensor = np.where(s.in_contact, 11.0, 0.0)
    out = summarize(s)
    assert out["force_rmse_pct"] == pytest.approx(5.0)  # from f_normal, the contact force
    assert out["sensor_force_rmse_pct"] == pytest.approx(10.0)
    assert out["sensor_force_mean_n"] == pytest.approx(11.0)
    assert out["force_mean_n"] == pytest.approx(10.5)
    assert out["force_peak_n"] == pytest.approx(10.5)


def _landed(overshoot_n: float, tau: float = 0.05):
    """Landing (touch-down + press) 0.1–0.3 s, the course from 0.3 s; the roller touches at
    0.15 s, the force rises to f_d = 10 N through a peak of 10 + overshoot_n at 0.35 s and
    settles as exp(−(t − 0.35)/tau); an earlier touch at 0.05 s (1.5 N) before the landing."""
    dt = 1e-3
    t = np.arange(3000) * dt
    on = t >= 0.3
    landing = (t >= 0.1) & (t < 0.3)
    early = (t >= 0.05) & (t < 0.06)
    touching = t >= 0.15
    f = np.where(touching, 10.0 * np.clip((t - 0.15) / 0.2, 0.0, 1.0), 0.0)
    f = f + np.where(t >= 0.35, overshoot_n * np.exp(-(t - 0.35) / tau), 0.0)
    f = np.where(early, 1.5, f)
    n = len(t)
    return RunSignals(
        t=t,
        p_contact=np.zeros((n, 3)),
        p_desired=np.zeros((n, 3)),
        on_course=on,
        in_contact=touching | early,
        f_normal=f,
        f_desired=10.0,
        tool_axis=np.tile([0.0, 0.0, -1.0], (n, 1)),
        normal=np.tile([0.0, 0.0, 1.0], (n, 1)),
        saturated=np.zeros(n),
        nn_diverged=np.zeros(n, dtype=bool),
        course_index=np.zeros(n),
        course_names=["T1"],
        landing=landing,
    )


def test_the_landing_reports_its_overshoot_and_settling_and_the_touch_before_it():
    out = summarize(_landed(overshoot_n=2.0))
    # the 1.5 N touch at 0.05 s is before the landing; the landing's own contact is not
    assert out["pre_course_peak_n"] == pytest.approx(1.5)
    assert out["pre_course_contact_s"] == pytest.approx(0.010, abs=1.5e-3)
    assert out["landing_peak_n"] == pytest.approx(12.0, abs=1e-9)
    assert out["landing_overshoot_pct"] == pytest.approx(20.0, abs=1e-7)
    assert out["landing_overshoot_max_pct"] == pytest.approx(20.0, abs=1e-7)
    # within 5 % (0.5 N) once 2 exp(−x/0.05) ≤ 0.5: x = 0.05 ln 4 = 69 ms after 0.35 s;
    # below it on the rise until 0.15 + 0.2·9.5/10 = 0.34 s: settled from 0.35 + 0.069 s
    assert out["landing_settling_s"] == pytest.approx(0.35 + 0.05 * np.log(4) - 0.15, abs=2e-3)
    row = out["per_course"][0]
    assert row["landing_overshoot_pct"] == pytest.approx(20.0, abs=1e-7)
    # no overshoot: 0, settled when the rise enters the band
    flat = summarize(_landed(overshoot_n=0.0))
    assert flat["landing_overshoot_pct"] == 0.0
    assert flat["landing_settling_s"] == pytest.approx(0.19, abs=2e-3)


def test_near_bound_is_the_share_of_the_phase_within_ten_percent_of_lambda():
    from afp_drake.sim.metrics import near_bound_pct

    tau = np.c_[[9.5, -9.2, 5.0, 0.0], [1.0, 4.6, -4.5, 4.4]]  # λ 10 and 5
    phase = np.array([True, True, True, False])
    assert near_bound_pct(tau, [10.0, 5.0], phase) == pytest.approx([200 / 3, 200 / 3])
    assert near_bound_pct(tau, [10.0, 5.0], ~phase) == [0.0, 0.0]
