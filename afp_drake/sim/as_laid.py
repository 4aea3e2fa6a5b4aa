"""What a run laid, per course: the as-laid centre line, the planned one and the pressure
across the band, saved as `as_laid.npz` in the run's folder (with `ply.log_compaction`).

The tow is laid where the roller presses: from the first to the last log sample, while
force control is armed (the landing, the course and its unload), at which the contact
force the part feels is at least `PRESSED_FRACTION` of f_d. Over that stretch the
centre line is where the tow is: the head feeds it to the roller's middle, so it is the
contact patch's centroid (`p_contact_W`) moved across the feed (along the task frame's
y_T) to the roller's mid-plane, the contact frame C's lateral position (`p_WC`); the two
coincide while the whole roller width presses evenly, and part where the roller
overhangs the part's edge or tilts (`patch_centroid` keeps the centroid). A station is
kept every `STATION_SPACING_M` of travel; the normal at each is the part's outward
normal at the reference's contact point (as placed in the plant). The planned course is
the reference's path (`CoursePath`, as placed). The compaction profiles are the
CompactionProbe's samples (at the diagnostics period) from the first to the last pressed
sample: one where the roller lifts off along the course counts, unpressed.

Arrays (SI units, world frame W):
    name (str), band_width, f_d;
    centre, normal (N×3): the as-laid stations; patch_centroid (N×3): the contact
    patch's centroid there;
    t (N): their times;
    planned_centre, planned_normal (M×3): the planned course, as placed;
    profiles (K×bins, Pa; each row from −l to +l, l = n × t the band's lateral as
    `studies.ply_quality.Band` has it), profile_s (K, m along the as-laid line),
    profile_offsets (bins, m across the band), profile_centre (K×3, m: the band's centre
    the probe sampled about), elastic_force (K, N), contact_force (K, N): the profile samples.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from afp_drake.cell.compaction import band_centre, sample_offsets
from afp_drake.planning.task_frame import TASK_FRAME_SLICES
from afp_drake.sim.log_signals import DIAGNOSTICS_EVERY

#: The file a run writes its course into.
AS_LAID = "as_laid.npz"
#: Pressed: a contact force of at least this share of f_d.
PRESSED_FRACTION = 0.5
#: Stations of the as-laid centre line at least this far apart (m).
STATION_SPACING_M = 0.5e-3


def as_placed_course(
    handles, p_desired_W: np.ndarray, normal_W: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The desired contact points and normals on the part as placed in the plant.

    The reference is planned on the part's nominal (or registered) pose X_WP; with
    `cell.part.pose_error` the plant holds it at X_WPa. What is laid is judged against
    the course on the real part: each point moved by X_WPa · X_WP⁻¹ (a rigid motion of
    the part), each normal rotated with it. Without a pose error (or a registered pose)
    the reference itself is returned."""
    cell = handles.cell
    part = handles.config.cell
    if cell.X_WP_nominal is None or (
        part.part.pose_error.is_zero() and not part.identified.has_part_pose()
    ):
        return p_desired_W, normal_W
    X = cell.X_WP.multiply(cell.X_WP_nominal.inverse())
    R = X.rotation().matrix()
    return p_desired_W @ R.T + X.translation(), normal_W @ R.T


def _thin(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of points at least `spacing` apart along the sequence (first and last kept)."""
    keep = [0]
    for i in range(1, len(points)):
        if np.linalg.norm(points[i] - points[keep[-1]]) >= spacing:
            keep.append(i)
    if keep[-1] != len(points) - 1:
        keep.append(len(points) - 1)
    return np.asarray(keep)


def as_laid(log: dict[str, np.ndarray], handles) -> dict[str, np.ndarray] | None:
    """The as-laid arrays of the run's one course (module doc); None if nothing was
    pressed or the run lays more than one course."""
    config = handles.config
    segments = handles.trajectory.reference.course_segments()
    if len({seg.path.name for seg in segments}) != 1:
        return None
    path = segments[0].path
    frame = log["task_frame"]
    armed = frame[:, TASK_FRAME_SLICES["force_armed"]][:, 0] > 0.5
    f_d = config.controller.f_d
    pressed = armed & (log["contact_normal_force"][:, 0] >= PRESSED_FRACTION * f_d)
    idx = np.flatnonzero(pressed)
    if len(idx) < 2:
        return None
    whole = np.arange(idx[0], idx[-1] + 1)  # first to last pressed sample
    span = whole[pressed[whole]]  # the stations: where it presses
    _, normal = as_placed_course(
        handles,
        frame[:, TASK_FRAME_SLICES["p_WC_desired"]],
        frame[:, TASK_FRAME_SLICES["normal_W"]],
    )
    R = frame[:, TASK_FRAME_SLICES["R_WT"]]
    lateral = R[:, [1, 4, 7]]  # y_T, row-major R_WT's second column
    centre_whole = band_centre(log["p_contact_W"][whole], log["p_WC"][whole], lateral[whole])
    centre_all = centre_whole[pressed[whole]]
    stations = _thin(centre_all, STATION_SPACING_M)
    keep = span[stations]
    planned_centre, planned_normal = as_placed_course(handles, path.points_W, path.normals_W)
    ply = config.ply
    width = ply.band_width(config.scenario.toolpaths.spacing)
    out = {
        "name": np.array(path.name),
        "band_width": np.array(width),
        "f_d": np.array(f_d),
        "t": log["t"][keep],
        "centre": centre_all[stations],
        "patch_centroid": log["p_contact_W"][keep],
        "normal": normal[keep],
        "planned_centre": planned_centre,
        "planned_normal": planned_normal,
        "profile_offsets": sample_offsets(width, ply.profile_bins),
    }
    if "compaction" in log:
        bins = ply.profile_bins
        prof = log["compaction"]
        # the probe's own samples (every diagnostics period; held in between on the log)
        # from the first to the last pressed sample: one that does not press (a lift-off
        # along the course) counts, unpressed
        k = whole[whole % DIAGNOSTICS_EVERY == 0]
        arc = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(centre_whole, axis=0), axis=1))]
        )
        profiles = prof[k, :bins].copy()
        # the probe samples along y_T, which is −(n × t) or, with the wrist turned
        # (flip_yaw), +(n × t): each row put along the band's own lateral n × t
        travel = np.gradient(centre_whole, axis=0)[k - whole[0]]
        n_x_t = np.cross(normal[k], travel)
        turned = np.sum(n_x_t * lateral[k], axis=1) < 0
        profiles[turned] = profiles[turned, ::-1]
        out["profiles"] = profiles
        out["profile_s"] = arc[k - whole[0]]
        out["elastic_force"] = prof[k, bins]
        out["profile_centre"] = np.where(
            prof[k, bins + 4 : bins + 5] > 0.5,
            prof[k, bins + 1 : bins + 4],
            centre_whole[k - whole[0]],
        )
        out["contact_force"] = log["contact_normal_force"][k, 0]
    return out


def write_as_laid(log, handles, out_dir: Path) -> Path | None:
    """`as_laid.npz` in `out_dir` (module doc), if the run laid its course."""
    arrays = as_laid(log, handles)
    if arrays is None:
        return None
    path = Path(out_dir) / AS_LAID
    np.savez_compressed(path, **arrays)
    return path


def load_as_laid(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of an `as_laid.npz`."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
