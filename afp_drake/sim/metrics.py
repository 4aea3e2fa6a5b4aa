"""What a run is judged by (docs/design.md §6): path RMSE (paper eq. 60), force error, tool
orientation, settling, saturation and contact losses — from the logged signals.

All functions take plain arrays (samples along axis 0), so they work on `log.npz` files
as well as on a live run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def rmse_xyz(p: np.ndarray, p_d: np.ndarray) -> float:
    """sqrt(1/n Σ [(x−x̂)² + (y−ŷ)² + (z−ẑ)²]) (paper eq. 60), m."""
    if len(p) == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum((p - p_d) ** 2, axis=1))))


def rmse_axis(p: np.ndarray, p_d: np.ndarray) -> np.ndarray:
    """Per-axis RMS error (x, y, z), m."""
    if len(p) == 0:
        return np.full(3, np.nan)
    return np.sqrt(np.mean((p - p_d) ** 2, axis=0))


def deviation_angle_deg(tool_axis_W: np.ndarray, normal_W: np.ndarray) -> np.ndarray:
    """φ: angle between the tool axis and the tangent plane, degrees (90° = normal).

    tool_axis_W points into the part (z_C); normal_W points out of it.
    """
    a = tool_axis_W / np.linalg.norm(tool_axis_W, axis=1, keepdims=True)
    n = normal_W / np.linalg.norm(normal_W, axis=1, keepdims=True)
    # angle to the plane = 90° − angle to the (inward) normal
    cos_to_normal = np.clip(np.sum(-a * n, axis=1), -1.0, 1.0)
    return 90.0 - np.degrees(np.arccos(cos_to_normal))


def settling_time(t: np.ndarray, err: np.ndarray, band: float) -> float:
    """Time after which |err| stays within `band` for the rest of the window (s from t[0])."""
    outside = np.flatnonzero(err > band)
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(err) - 1:
        return float("nan")  # never settled
    return float(t[outside[-1] + 1] - t[0])


#: |τ_nn| ≥ this share of λ counts as at the net's bound (`*_near_bound_pct`, nn.png).
NEAR_BOUND = 0.9


def near_bound_pct(tau_nn: np.ndarray, bound, phase: np.ndarray, share: float = NEAR_BOUND) -> list:
    """Per channel, the % of the `phase` samples where a net's output |τ_nn| (rows of
    samples) is at least `share` of its bound λ (where the bipolar sigmoid's gradient has
    all but gone)."""
    near = np.abs(np.asarray(tau_nn)[phase]) >= share * np.asarray(bound, dtype=float)
    return (100.0 * near.mean(axis=0)).tolist()


def count_rising(flags: np.ndarray) -> int:
    """Number of False→True transitions."""
    f = np.asarray(flags, dtype=bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]))


@dataclass
class RunSignals:
    """The logged signals metrics need (n samples)."""

    t: np.ndarray  # (n,)
    p_contact: np.ndarray  # (n, 3) actual contact point, m
    p_desired: np.ndarray  # (n, 3) desired contact point on the course, m
    on_course: np.ndarray  # (n,) bool: the reference is on a course (contact phase)
    in_contact: np.ndarray  # (n,) bool: the roller touches the part (contact patch)
    f_normal: (
        np.ndarray
    )  # (n,) N, the contact force on the part (ContactResults, docs/design.md §2)
    f_desired: float  # N
    tool_axis: np.ndarray  # (n, 3) z_C in world
    normal: np.ndarray  # (n, 3) desired surface normal (out of the part)
    saturated: np.ndarray  # (n,) joints saturated this step
    nn_diverged: np.ndarray  # (n,) any NN channel diverged
    course_index: np.ndarray | None = None  # (n,) index of the reference's course
    course_names: list[str] | None = None  # name per course index
    f_sensor: np.ndarray | None = None  # (n,) N, the F/T sensor's normal force (reported beside)
    #: Seconds after the first contact before `force_peak_n` counts (the landing transient).
    peak_after_s: float = 0.2
    #: (n,) bool: the reference is in a landing (planning.reference.Phase.TOUCHDOWN or
    #: LAND, onto and at rest on a course's start); None: no landings (older logs).
    landing: np.ndarray | None = None


#: The landing's window: its LAND segment and the course's first seconds.
LANDING_WINDOW_S = 2.0
#: The landing has settled when the contact force stays within this share of f_d.
LANDING_BAND = 0.05


def landing_metrics(s: RunSignals, own: np.ndarray) -> dict:
    """The landing of the course whose samples (descent, landing, course, …) are `own`:
    its peak contact force from the landing's start to LANDING_WINDOW_S into the course,
    the overshoot above f_d (%, 0 without one) and the settling time from the first
    contact until the force stays within LANDING_BAND of f_d (NaN: not in the window)."""
    t = np.asarray(s.t)
    on = np.asarray(s.on_course, dtype=bool) & own
    land = np.asarray(s.landing, dtype=bool) if s.landing is not None else np.zeros(len(t), bool)
    land &= own
    if not on.any():
        return {}
    t_feed = t[np.flatnonzero(on)[0]]
    window = (land | on) & (t <= t_feed + LANDING_WINDOW_S)
    f = np.asarray(s.f_normal)
    contact = np.asarray(s.in_contact, dtype=bool) & window
    if not contact.any():
        return {"landing_peak_n": 0.0, "landing_overshoot_pct": 0.0, "landing_settling_s": np.nan}
    peak = float(np.max(f[window]))
    first = int(np.flatnonzero(contact)[0])
    k = np.flatnonzero(window)
    k = k[k >= first]
    return {
        "landing_peak_n": peak,
        "landing_overshoot_pct": float(100.0 * max(peak - s.f_desired, 0.0) / s.f_desired),
        "landing_settling_s": settling_time(
            t[k], np.abs(f[k] - s.f_desired), LANDING_BAND * s.f_desired
        ),
    }


def contact_phase(on: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """From the first contact during a course to the end of the courses, on course."""
    phase = np.zeros(len(on), dtype=bool)
    first = np.flatnonzero(on & contact)
    if len(first):
        last_on = np.flatnonzero(on)[-1]
        phase[first[0] : last_on + 1] = True
        phase &= on
    return phase


def summarize(s: RunSignals, settle_fraction: float = 0.02, settle_floor: float = 2.5e-4) -> dict:
    """The summary fields of docs/outputs.md (except timing, added by the caller).

    Contact phase (the headline, docs/design.md §6): from the first contact during a
    course to the end of the courses.  Settling: the time after which the position error
    stays within max(2 % of the initial error, 0.25 mm).
    """
    n = len(s.t)
    on = np.asarray(s.on_course, dtype=bool)
    contact = np.asarray(s.in_contact, dtype=bool)
    first = np.flatnonzero(on & contact)
    phase = contact_phase(on, contact)
    err = np.linalg.norm(s.p_contact - s.p_desired, axis=1)
    # Settling is the response to the initial error: measured until the end of the first
    # course (later retracts and transfers leave the path on purpose).
    end_of_first = n
    if on.any():
        start = int(np.flatnonzero(on)[0])
        off_after = np.flatnonzero(~on[start:])
        end_of_first = start + int(off_after[0]) if len(off_after) else n
    f_err = s.f_normal - s.f_desired
    phi = deviation_angle_deg(s.tool_axis, s.normal)
    finite = all(
        np.isfinite(a).all() for a in (s.p_contact, s.p_desired, s.f_normal, s.tool_axis, s.normal)
    )
    out = {
        "rmse_xyz_m": rmse_xyz(s.p_contact[phase], s.p_desired[phase]),
        "rmse_axis_m": rmse_axis(s.p_contact[phase], s.p_desired[phase]).tolist(),
        "rmse_xyz_all_m": rmse_xyz(s.p_contact, s.p_desired),
        "force_rmse_n": float(np.sqrt(np.mean(f_err[phase] ** 2))) if phase.any() else np.nan,
        "force_mean_n": float(np.mean(s.f_normal[phase])) if phase.any() else np.nan,
        "force_overshoot_n": float(np.max(f_err[phase])) if phase.any() else np.nan,
        "phi_rms_deg": float(np.sqrt(np.mean((phi[phase] - 90.0) ** 2))) if phase.any() else np.nan,
        "settling_time_s": settling_time(
            s.t[:end_of_first],
            err[:end_of_first],
            max(settle_fraction * err[0], settle_floor),
        )
        if n
        else np.nan,
        # The paper's way (its Figure 11): per axis x, y, z, from the start, each within
        # max(2 % of that axis's initial error, 0.25 mm); same window as settling_time_s.
        "settling_axis_s": [
            settling_time(
                s.t[:end_of_first],
                np.abs(e_axis[:end_of_first]),
                max(settle_fraction * abs(e_axis[0]), settle_floor),
            )
            for e_axis in (s.p_contact - s.p_desired).T
        ]
        if n
        else [np.nan] * 3,
        # Per axis: how far the error went past zero, opposite its initial sign, in % of
        # that initial error (axes that start within the 0.25 mm floor: null).
        "overshoot_axis_pct": [
            float(
                100.0
                * max(0.0, np.max(-np.sign(e_axis[0]) * e_axis[:end_of_first]))
                / abs(e_axis[0])
            )
            if n and abs(e_axis[0]) > settle_floor
            else np.nan
            for e_axis in (s.p_contact - s.p_desired).T
        ],
        "torque_saturation_steps": int(np.count_nonzero(np.asarray(s.saturated) > 0)),
        # in the contact phase, each time contact is lost
        "contact_losses": count_rising(phase & ~contact),
        "nn_diverged": bool(np.any(s.nn_diverged)),
        "contact_phase_s": float(np.count_nonzero(phase) * (s.t[1] - s.t[0])) if n > 1 else 0.0,
        "first_contact_s": float(s.t[first[0]]) if len(first) else np.nan,
        "initial_error_m": float(err[0]) if n else np.nan,
        "all_finite": bool(finite),
    }
    out["force_rmse_pct"] = 100.0 * out["force_rmse_n"] / s.f_desired
    out["force_overshoot_pct"] = 100.0 * out["force_overshoot_n"] / s.f_desired
    out["force_peak_n"], out["force_peak_s"] = force_peak(
        s.t, s.f_normal, on, contact, s.peak_after_s
    )
    # Contact before the first landing, or the first course without one (an approach that
    # overshoots its stand-off and touches the part): outside the contact phase, so
    # reported on its own.
    landing = np.asarray(s.landing, dtype=bool) if s.landing is not None else np.zeros(n, bool)
    starts = np.flatnonzero(on | landing)
    before = contact & (np.arange(n) < (starts[0] if len(starts) else n))
    out["pre_course_contact_s"] = (
        float(np.count_nonzero(before) * (s.t[1] - s.t[0])) if n > 1 else 0.0
    )
    out["pre_course_peak_n"] = (
        float(np.max(np.asarray(s.f_normal)[before])) if before.any() else 0.0
    )
    if s.f_sensor is not None:
        fs_err = np.asarray(s.f_sensor) - s.f_desired
        out["sensor_force_rmse_n"] = (
            float(np.sqrt(np.mean(fs_err[phase] ** 2))) if phase.any() else np.nan
        )
        out["sensor_force_rmse_pct"] = 100.0 * out["sensor_force_rmse_n"] / s.f_desired
        out["sensor_force_mean_n"] = (
            float(np.mean(np.asarray(s.f_sensor)[phase])) if phase.any() else np.nan
        )
    if s.course_index is not None:
        out["per_course"] = _per_course(s, err, f_err, phi)
        first_course = np.asarray(s.course_index).round().astype(int) == (
            int(np.asarray(s.course_index)[starts[0]].round()) if len(starts) else 0
        )
        out |= landing_metrics(s, first_course)
        rows = [r for r in out["per_course"] if "landing_overshoot_pct" in r]
        if rows:
            out["landing_overshoot_max_pct"] = max(r["landing_overshoot_pct"] for r in rows)
    return out


def force_peak(
    t: np.ndarray, f: np.ndarray, on: np.ndarray, contact: np.ndarray, after_s: float = 0.2
) -> tuple[float, float]:
    """(largest contact force, its time) from `after_s` after the first contact on a
    course until the roller has left the part for the last time (lift-off included: the
    window runs past the end of the courses while the roller still touches)."""
    on = np.asarray(on, dtype=bool)
    contact = np.asarray(contact, dtype=bool)
    first = np.flatnonzero(on & contact)
    if not len(first):
        return float("nan"), float("nan")
    last = int(np.flatnonzero(contact)[-1])
    window = np.zeros(len(t), dtype=bool)
    window[first[0] : last + 1] = True
    window &= np.asarray(t) >= t[first[0]] + after_s
    if not window.any():
        return float("nan"), float("nan")
    k = int(np.flatnonzero(window)[np.argmax(np.asarray(f)[window])])
    return float(f[k]), float(t[k])


def _per_course(s: RunSignals, err, f_err, phi) -> list[dict]:
    """The contact-phase metrics of each course of the run (each from its own first
    contact to its end)."""
    index = np.asarray(s.course_index).round().astype(int)
    on = np.asarray(s.on_course, dtype=bool)
    contact = np.asarray(s.in_contact, dtype=bool)
    rows = []
    # Every planned course, those the run ended before included ("reached": False).
    planned = sorted(set(range(len(s.course_names or []))) | set(index[on].tolist()))
    for k in planned:
        phase = contact_phase(on & (index == k), contact)
        own = index == k  # its descent, course, unload and retract
        name = s.course_names[k] if s.course_names and k < len(s.course_names) else str(k)
        reached = bool((on & own).any())
        if not phase.any():
            rows.append({"course": name, "index": k, "reached": reached, "contact": False})
            continue
        rows.append(
            {
                "course": name,
                "index": k,
                "reached": True,
                "contact": True,
                "rmse_xyz_m": float(np.sqrt(np.mean(err[phase] ** 2))),
                "force_rmse_n": float(np.sqrt(np.mean(f_err[phase] ** 2))),
                "force_rmse_pct": float(100 * np.sqrt(np.mean(f_err[phase] ** 2)) / s.f_desired),
                "force_mean_n": float(np.mean(s.f_normal[phase])),
                "force_overshoot_pct": float(100 * np.max(f_err[phase]) / s.f_desired),
                "force_peak_n": force_peak(
                    s.t[own], np.asarray(s.f_normal)[own], on[own], contact[own], s.peak_after_s
                )[0],
                "phi_rms_deg": float(np.sqrt(np.mean((phi[phase] - 90.0) ** 2))),
                "contact_losses": count_rising(phase & ~contact),
                **landing_metrics(s, own),
            }
        )
    return rows
