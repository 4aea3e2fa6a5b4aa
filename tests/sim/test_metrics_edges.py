"""Metrics at their edges: empty and tiny runs, flags given as numbers, band boundaries,
non-unit axes, courses without contact, and the fields a summary must carry."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from test_metrics import make_signals

from afp_drake.sim.metrics import (
    count_rising,
    deviation_angle_deg,
    force_peak,
    rmse_axis,
    rmse_xyz,
    settling_time,
    summarize,
)


def signals(n=1000, dt=1e-3, t0=0.0):
    """test_metrics' run, its course named as `paths` names courses."""
    return make_signals(n, dt, t0, course="T01")


def test_rmse_of_one_sample_is_its_distance_and_of_none_is_nan():
    p, p_d = np.array([[3.0, 4.0, 0.0]]), np.zeros((1, 3))
    assert rmse_xyz(p, p_d) == pytest.approx(5.0)
    assert_allclose(rmse_axis(p, p_d), [3.0, 4.0, 0.0])
    assert np.isnan(rmse_xyz(np.zeros((0, 3)), np.zeros((0, 3))))
    empty = rmse_axis(np.zeros((0, 3)), np.zeros((0, 3)))
    assert empty.shape == (3,) and np.isnan(empty).all()


def test_settling_band_is_inclusive_and_counted_from_the_first_sample():
    t = 5.0 + np.arange(6) * 0.1  # a window that does not start at 0
    err = np.array([3.0, 2.0, 1.0, 1.0, 1.0, 1.0])
    assert settling_time(t, err, 1.0) == pytest.approx(0.2)  # |e| = band is within it
    assert settling_time(t, err, 5.0) == 0.0  # within from the start
    assert np.isnan(settling_time(t, err, 0.5))


def test_angle_is_independent_of_the_vectors_lengths_and_finite_at_the_poles():
    tilt = np.radians(20.0)
    axis = 2.0 * np.array([[np.sin(tilt), 0.0, -np.cos(tilt)]])
    normal = np.array([[0.0, 0.0, 3.0]])
    assert deviation_angle_deg(axis, normal)[0] == pytest.approx(70.0)
    # Unit vectors whose rounded dot product leaves [−1, 1]: φ is still ±90°, not NaN.
    rng = np.random.default_rng(0)
    v = rng.normal(size=(20000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    over = np.sum(v * v, axis=1) > 1.0
    assert over.any(), "the test needs vectors whose squared norm rounds above 1"
    assert_allclose(deviation_angle_deg(-v[over], v[over]), 90.0)
    assert_allclose(deviation_angle_deg(v[over], v[over]), -90.0)


def test_flags_given_as_numbers_are_flags():
    """Logs store on_course / in_contact as 0.0 / 1.0: the same summary as booleans."""
    as_bool = summarize(signals())
    s = signals()
    s.on_course = s.on_course.astype(float)
    s.in_contact = s.in_contact.astype(float)
    as_float = summarize(s)
    for key, value in as_bool.items():
        if key != "per_course":
            assert as_float[key] == pytest.approx(value, nan_ok=True), key
    assert as_float["per_course"] == as_bool["per_course"]
    assert count_rising(np.array([0.0, 1.0, 1.0, 0.0, 1.0])) == 2
    t = np.arange(100) * 0.01
    f = np.full(100, 10.0)
    f[60] = 12.0
    on, contact = (t > 0.1).astype(float), (t > 0.2).astype(float)
    assert force_peak(t, f, on, contact) == pytest.approx((12.0, 0.6))


def test_a_run_without_contact_gives_nan_figures_and_no_warning():
    s = signals()
    s.in_contact = np.zeros(len(s.t), dtype=bool)
    s.f_normal = np.zeros(len(s.t))
    s.f_sensor = np.zeros(len(s.t))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mean of an empty slice
        out = summarize(s)
    for key in (
        "rmse_xyz_m",
        "force_rmse_n",
        "force_mean_n",
        "force_overshoot_n",
        "phi_rms_deg",
        "first_contact_s",
        "force_peak_n",
        "force_peak_s",
        "sensor_force_rmse_n",
        "sensor_force_mean_n",
    ):
        assert np.isnan(out[key]), key
    assert out["contact_phase_s"] == 0.0 and out["pre_course_contact_s"] == 0.0
    assert out["per_course"] == [{"course": "T01", "index": 0, "reached": True, "contact": False}]


@pytest.mark.parametrize("n", [0, 1, 2])
def test_tiny_runs_are_summarised_without_error(n):
    s = signals(n)
    if n == 2:  # both samples on the course and touching
        s.on_course[:] = True
        s.in_contact[:] = True
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = summarize(s)
    assert len(out["settling_axis_s"]) == 3 and len(out["overshoot_axis_pct"]) == 3
    if n == 0:
        assert np.isnan(out["settling_time_s"]) and np.isnan(out["initial_error_m"])
    else:
        assert out["initial_error_m"] == pytest.approx(5e-3)
    assert out["contact_phase_s"] == pytest.approx(2e-3 if n == 2 else 0.0)
    assert out["pre_course_contact_s"] == 0.0


def test_settling_band_is_from_the_initial_error_and_the_window_from_the_first_course():
    """Band max(2 % of |e(t₀)|, 0.25 mm), e(t₀) the first sample's error; the window runs
    from the start to the end of the first course, whatever comes later."""
    s = signals(1500)
    err_y = np.full(1500, 1e-4)
    err_y[0] = 0.05  # 50 mm at t₀: band 1 mm
    err_y[1:100] = 0.01  # outside it until 0.1 s
    err_y[1:2] = 2e-4  # the second sample is small: the band is not from it
    on = np.zeros(1500, dtype=bool)
    on[20:900] = True  # the first course
    on[1000:1200] = True  # a second course, after a transfer
    err_y[900:1000] = 0.03  # the transfer leaves the path on purpose
    s.on_course = on
    s.p_contact = s.p_desired + err_y[:, None] * np.array([0.0, 1.0, 0.0])
    out = summarize(s)
    assert out["initial_error_m"] == pytest.approx(0.05)
    assert out["settling_time_s"] == pytest.approx(0.1)
    err_y[700] = 0.01  # a blip late in the first course: settled only after it
    s.p_contact = s.p_desired + err_y[:, None] * np.array([0.0, 1.0, 0.0])
    assert summarize(s)["settling_time_s"] == pytest.approx(0.701)


def test_diverged_network_and_saturation_are_reported():
    s = signals()
    assert summarize(s)["nn_diverged"] is False
    s.nn_diverged = s.nn_diverged.copy()
    s.nn_diverged[700] = True
    s.saturated = s.saturated.copy()
    s.saturated[[10, 11, 500]] = [1, 2, 1]
    out = summarize(s)
    assert out["nn_diverged"] is True and out["torque_saturation_steps"] == 3


def test_force_peak_window_its_edges_and_its_time():
    """The window opens after_s after the first contact (inclusive), covers the last
    contact sample, and nothing after the roller has left or before the first contact."""
    t = np.arange(0, 1.0, 0.01)
    on = (t >= 0.1) & (t < 0.8)
    contact = (t >= 0.2) & (t < 0.9)
    f = np.where(contact, 10.0, 0.0)
    f[5] = 30.0  # before the first contact
    f[90] = 40.0  # the first sample after the roller left (a reading that is not contact)
    f[89] = 13.0  # the last contact sample
    assert force_peak(t, f, on, contact) == pytest.approx((13.0, 0.89))
    f[40] = 14.0  # exactly after_s = 0.2 s after the first contact (0.2 s)
    assert force_peak(t, f, on, contact) == pytest.approx((14.0, 0.4))
    f[39] = 15.0  # just before the window opens: not counted
    assert force_peak(t, f, on, contact)[0] == pytest.approx(14.0)
    assert force_peak(t, f, on, contact, after_s=0.1)[0] == pytest.approx(15.0)
    # the default after_s is 0.2 s
    f2 = np.where(contact, 10.0, 0.0)
    f2[int(round((0.2 + 0.15) / 0.01))] = 16.0
    assert force_peak(t, f2, on, contact)[0] == pytest.approx(10.0)
    # with no landing skipped, the very first contact sample counts
    f4 = np.where(contact, 10.0, 0.0)
    f4[20] = 17.0
    assert force_peak(t, f4, on, contact, after_s=0.0) == pytest.approx((17.0, 0.2))
    # first contact late in the window: the landing is skipped from that contact
    late = contact & (t >= 0.5)
    f3 = np.where(late, 10.0, 0.0)
    f3[55] = 20.0  # 0.05 s after the (late) first contact
    assert force_peak(t, f3, on, late)[0] == pytest.approx(10.0)


def test_summary_peak_fields_use_the_signals_landing_time():
    s = signals()
    s.f_normal = s.f_normal.copy()
    s.f_normal[650] = 13.0  # 0.35 s after the first contact
    s.peak_after_s = 0.5
    out = summarize(s)
    assert out["force_peak_n"] == pytest.approx(10.5)
    assert out["per_course"][0]["force_peak_n"] == pytest.approx(10.5)
    s.peak_after_s = 0.3
    out = summarize(s)
    assert (out["force_peak_n"], out["force_peak_s"]) == pytest.approx((13.0, 0.65))
    assert out["per_course"][0]["force_peak_n"] == pytest.approx(13.0)


def test_sensor_force_rmse_is_a_root_mean_square():
    s = signals()
    phase = s.in_contact
    f = np.zeros(len(s.t))
    f[phase] = np.where(np.arange(phase.sum()) % 2 == 0, 12.0, 7.0)  # errors +2, −3 N
    s.f_sensor = f
    out = summarize(s)
    expected = np.sqrt((4.0 + 9.0) / 2)
    assert out["sensor_force_rmse_n"] == pytest.approx(expected, rel=1e-3)
    assert out["sensor_force_rmse_pct"] == pytest.approx(10 * expected, rel=1e-3)


def test_per_course_rows_name_each_course_and_go_on_past_one_without_contact():
    """Three courses; the second is never touched; names fall back to the index when
    the list is short."""
    s = signals(3000)
    index = np.repeat([0.0, 1.0, 2.0], 1000)
    on = np.zeros(3000, dtype=bool)
    contact = np.zeros(3000, dtype=bool)
    for k in (0, 1, 2):
        on[k * 1000 + 100 : k * 1000 + 900] = True
        if k != 1:
            contact[k * 1000 + 200 : k * 1000 + 900] = True
    s.on_course, s.in_contact, s.course_index = on, contact, index
    s.f_normal = np.where(contact, np.where(index == 2, 13.0, 10.5), 0.0)
    s.course_names = ["T01", "T02"]
    rows = summarize(s)["per_course"]
    assert [r["course"] for r in rows] == ["T01", "T02", "2"]
    assert [r["index"] for r in rows] == [0, 1, 2]
    assert rows[1] == {"course": "T02", "index": 1, "reached": True, "contact": False}
    assert rows[0]["contact"] is True and rows[2]["contact"] is True
    assert rows[0]["force_rmse_pct"] == pytest.approx(5.0)
    assert rows[2]["force_rmse_pct"] == pytest.approx(30.0)
    s.course_names = None
    assert [r["course"] for r in summarize(s)["per_course"]] == ["0", "1", "2"]


def test_a_planned_course_the_run_ended_before_is_listed_as_not_reached():
    s = signals(2000)
    index = np.repeat([0.0, 1.0], 1000)  # the run ends during course 1's descent
    on = np.zeros(2000, dtype=bool)
    on[100:900] = True
    s.on_course, s.in_contact, s.course_index = on, on.copy(), index
    s.f_normal = np.where(on, 10.0, 0.0)
    s.course_names = ["T01", "T02", "T03"]
    rows = summarize(s)["per_course"]
    assert [(r["course"], r["reached"], r["contact"]) for r in rows] == [
        ("T01", True, True),
        ("T02", False, False),
        ("T03", False, False),
    ]


def test_settling_per_axis_is_each_axis_within_its_own_band_from_the_start():
    """The paper's Figure 11 reading: x, y, z each within max(2 % of its own initial
    error, 0.25 mm); an axis that starts without error is settled while it stays in the
    floor band."""
    s = signals(1000)
    e = np.zeros((1000, 3))
    t = s.t
    e[:, 0] = 0.02 * np.exp(-t / 0.05)  # 20 mm → band 0.4 mm: ln(50) · 0.05 = 0.196 s
    e[:, 1] = np.where(t < 0.5, 1e-4, 4e-4)  # starts at 0.1 mm, leaves the 0.25 mm floor
    e[:, 2] = -0.01 * np.exp(-t / 0.01)  # 10 mm, negative → band 0.2 → floor 0.25 mm
    s.p_contact = s.p_desired + e
    out = summarize(s)
    x, y, z = out["settling_axis_s"]
    assert x == pytest.approx(0.05 * np.log(0.02 / 0.0004), abs=1.5e-3)
    assert np.isnan(y)  # outside its band at the end of the window
    assert z == pytest.approx(0.01 * np.log(0.01 / 0.00025), abs=1.5e-3)


def test_position_overshoot_per_axis_is_past_zero_against_the_initial_error():
    s = signals(1000)
    t = s.t
    e = np.zeros((1000, 3))
    e[:, 0] = 0.01 * np.exp(-t / 0.05) * np.cos(t / 0.05)  # rings past zero
    e[:, 2] = -0.004 * np.exp(-t / 0.02)  # no overshoot
    s.p_contact = s.p_desired + e
    x, y, z = summarize(s)["overshoot_axis_pct"]
    expected = 100.0 * np.max(-e[:, 0]) / 0.01
    assert expected > 1.0
    assert x == pytest.approx(expected)
    assert np.isnan(y)  # starts within the floor: no initial error to overshoot
    assert z == 0.0
    e[0, 1] = 2.5e-4  # exactly at the floor: still no initial error to speak of
    s.p_contact = s.p_desired + e
    assert np.isnan(summarize(s)["overshoot_axis_pct"][1])


def test_durations_are_counted_in_samples_times_the_period_from_any_start_time():
    s = signals(1000, t0=50.0)
    s.in_contact = s.in_contact.copy()
    s.in_contact[100:150] = True  # a touch before the course (starts at 0.2 s)
    out = summarize(s)
    assert out["contact_phase_s"] == pytest.approx(0.7)  # 0.3 s → 1.0 s
    assert out["pre_course_contact_s"] == pytest.approx(0.05)
    assert out["first_contact_s"] == pytest.approx(50.3)


def test_a_course_of_one_sample_is_summarised():
    """The first course's window is found from its first sample, even when it is the only
    one on the course."""
    s = signals(100)
    s.on_course = np.zeros(100, dtype=bool)
    s.on_course[40] = True
    s.in_contact = np.zeros(100, dtype=bool)
    s.in_contact[40] = True
    out = summarize(s)
    assert out["first_contact_s"] == pytest.approx(0.04)
    assert out["contact_phase_s"] == pytest.approx(1e-3)
