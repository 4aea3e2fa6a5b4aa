"""The summary of a run of two courses, on signals built so that each figure has one
right answer and each phase a different value: the approach, each course in contact, the
lift-off, the transfer. A metric over the wrong window, a mean instead of an RMS, a missing
square root or a swapped sign each gives another number."""

import numpy as np
import pytest

from afp_drake.sim.metrics import RunSignals, summarize

DT = 1e-3
F_D = 10.0


def _tilted(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([np.sin(a), 0.0, -np.cos(a)])  # into the part, tilted about y


@pytest.fixture  # function scope: mutmut maps tests to code through the fixture calls
def two_courses():
    t = np.arange(2000) * DT
    c0 = (t >= 0.2) & (t < 0.9)  # course T1 (index 0)
    c1 = (t >= 1.1) & (t < 1.9)  # course T2 (index 1)
    on = c0 | c1
    index = np.where(t < 1.0, 0, 1)  # the transfer's second half already belongs to T2
    contact = ((t >= 0.3) & (t < 0.95)) | c1  # T1 lands at 0.3 s and lifts off at 0.95 s
    in_c0, in_c1 = c0 & contact, c1 & contact
    n = len(t)
    # Path error: 5 mm on the approach, 1 mm (y) on T1, 2 mm (x) on T2, 4 mm elsewhere.
    err = np.zeros((n, 3))
    err[:, 2] = 4e-3
    err[t < 0.3] = [0.0, 5e-3, 0.0]
    err[in_c0] = [0.0, 1e-3, 0.0]
    err[in_c1] = [2e-3, 0.0, 0.0]
    # Force: T1 presses 12 N (a 20 N landing spike at 0.35 s), T2 9 / 11 N alternately,
    # 12.5 N during the lift-off after T1, 0 out of contact.
    f = np.zeros(n)
    f[in_c0] = 12.0
    f[np.argmin(np.abs(t - 0.35))] = 20.0
    f[in_c1] = np.where(np.arange(in_c1.sum()) % 2 == 0, 9.0, 11.0)
    f[contact & ~on] = 12.5
    # Tool: 10° off in free motion, 1° on T1, 2° on T2.
    axis = np.tile(_tilted(10.0), (n, 1))
    axis[in_c0] = _tilted(1.0)
    axis[in_c1] = _tilted(2.0)
    p_d = np.c_[t, np.zeros(n), np.zeros(n)]
    signals = RunSignals(
        t=t,
        p_contact=p_d + err,
        p_desired=p_d,
        on_course=on,
        in_contact=contact,
        f_normal=f,
        f_sensor=f + 0.5,
        f_desired=F_D,
        tool_axis=axis,
        normal=np.tile([0.0, 0.0, 1.0], (n, 1)),
        saturated=np.where(t < 0.1, 1.0, 0.0),
        nn_diverged=np.zeros(n, dtype=bool),
        course_index=index,
        course_names=["T1", "T2"],
    )
    return summarize(signals)


N0, N1 = 600, 800  # samples of T1 (0.3–0.9 s) and T2 (1.1–1.9 s) in contact


def test_the_headline_is_the_contact_phase_of_both_courses(two_courses):
    s = two_courses
    assert s["rmse_xyz_m"] == pytest.approx(np.sqrt((N0 * 1e-6 + N1 * 4e-6) / (N0 + N1)))
    assert s["rmse_axis_m"] == pytest.approx(
        [np.sqrt(N1 * 4e-6 / (N0 + N1)), np.sqrt(N0 * 1e-6 / (N0 + N1)), 0.0]
    )
    assert s["contact_phase_s"] == pytest.approx((N0 + N1) * DT)
    assert s["first_contact_s"] == pytest.approx(0.3)
    assert s["contact_losses"] == 0  # the lift-off between the courses is planned


def test_force_figures_are_rms_and_mean_over_the_contact_phase(two_courses):
    s = two_courses
    sum_sq = (N0 - 1) * 2.0**2 + 10.0**2 + N1 * 1.0**2  # T1 +2 N (the spike +10), T2 ±1 N
    assert s["force_rmse_n"] == pytest.approx(np.sqrt(sum_sq / (N0 + N1)))
    assert s["force_rmse_pct"] == pytest.approx(100 * s["force_rmse_n"] / F_D)
    assert s["force_mean_n"] == pytest.approx(((N0 - 1) * 12.0 + 20.0 + N1 * 10.0) / (N0 + N1))
    assert s["force_overshoot_pct"] == pytest.approx(100.0)  # the landing spike, 20 − 10 N
    # The peak leaves the landing's first 0.2 s out and includes the lift-off (12.5 N).
    assert s["force_peak_n"] == pytest.approx(12.5)
    # The sensor's figures beside them, from its own signal (0.5 N above here).
    assert s["sensor_force_mean_n"] == pytest.approx(s["force_mean_n"] + 0.5)
    assert s["sensor_force_rmse_pct"] > s["force_rmse_pct"]


def test_orientation_is_rms_over_the_contact_phase(two_courses):
    phi_sq = (N0 * 1.0**2 + N1 * 2.0**2) / (N0 + N1)
    assert two_courses["phi_rms_deg"] == pytest.approx(np.sqrt(phi_sq), rel=1e-6)


def test_each_course_has_its_own_figures(two_courses):
    t1, t2 = two_courses["per_course"]
    assert (t1["course"], t2["course"]) == ("T1", "T2") and t1["contact"] and t2["contact"]
    assert t1["rmse_xyz_m"] == pytest.approx(1e-3)
    assert t2["rmse_xyz_m"] == pytest.approx(2e-3)
    assert t1["force_rmse_n"] == pytest.approx(np.sqrt(((N0 - 1) * 4.0 + 100.0) / N0))
    assert t2["force_rmse_n"] == pytest.approx(1.0)  # an RMS, not a mean square or a mean
    assert t2["force_rmse_pct"] == pytest.approx(10.0)
    assert t2["force_mean_n"] == pytest.approx(10.0)
    assert t1["force_overshoot_pct"] == pytest.approx(100.0)
    assert t2["force_overshoot_pct"] == pytest.approx(10.0)
    assert t1["phi_rms_deg"] == pytest.approx(1.0, rel=1e-6)
    assert t2["phi_rms_deg"] == pytest.approx(2.0, rel=1e-6)
    assert t1["force_peak_n"] == pytest.approx(12.5)  # its lift-off
    assert t2["force_peak_n"] == pytest.approx(11.0)
    assert t1["contact_losses"] == t2["contact_losses"] == 0


def test_settling_saturation_and_flags(two_courses):
    s = two_courses
    # Settling over the first course: the error is within max(2 % of 5 mm, 0.25 mm) = 0.25
    # mm nowhere, and it ends above the band, so the run never settles.
    assert np.isnan(s["settling_time_s"])
    assert s["torque_saturation_steps"] == 100
    assert s["nn_diverged"] is False and s["all_finite"] is True
    assert s["initial_error_m"] == pytest.approx(5e-3)
    assert s["pre_course_contact_s"] == 0.0 and s["pre_course_peak_n"] == 0.0


def test_a_touch_before_the_first_course_is_reported_on_its_own():
    t = np.arange(1000) * DT
    on = t >= 0.5
    contact = ((t >= 0.2) & (t < 0.3)) | on  # the approach touches at 0.2 s, 15 N
    f = np.where(contact, 10.0, 0.0)
    f[(t >= 0.2) & (t < 0.3)] = 15.0
    n = len(t)
    s = summarize(
        RunSignals(
            t=t,
            p_contact=np.zeros((n, 3)),
            p_desired=np.zeros((n, 3)),
            on_course=on,
            in_contact=contact,
            f_normal=f,
            f_desired=F_D,
            tool_axis=np.tile([0.0, 0.0, -1.0], (n, 1)),
            normal=np.tile([0.0, 0.0, 1.0], (n, 1)),
            saturated=np.zeros(n),
            nn_diverged=np.zeros(n, dtype=bool),
        )
    )
    assert s["pre_course_contact_s"] == pytest.approx(0.1)
    assert s["pre_course_peak_n"] == pytest.approx(15.0)
    assert s["force_overshoot_pct"] == pytest.approx(0.0)  # the contact phase starts at 0.5 s
