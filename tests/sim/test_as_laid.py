"""What a run laid, from a synthetic log of a straight course on a flat plate: the pressed
stretch, the band's centre moved to the roller's mid-plane, the stations' spacing, the
compaction profiles turned along n × t, and the course moved with a misplaced part."""

from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from afp_drake.planning.task_frame import TASK_FRAME_SLICES
from afp_drake.sim import as_laid as al
from afp_drake.sim.config import SimulationConfig
from afp_drake.sim.log_signals import DIAGNOSTICS_EVERY

N = 400
DX = 1e-5  # m a sample: 10 mm/s at 1 ms
F_D = 10.0
BINS = SimulationConfig().ply.profile_bins


def _frame(flip_yaw=False):
    frame = np.zeros((N, 19))
    x = np.arange(N) * DX
    frame[:, TASK_FRAME_SLICES["p_WC_desired"]] = np.c_[x, np.zeros(N), np.zeros(N)]
    frame[:, TASK_FRAME_SLICES["normal_W"]] = [0.0, 0.0, 1.0]
    # T = [feed, lateral, into the part]: the feed +x, z_T = −n; y_T = z_T × x_T = −y, which
    # is −(n × t); the wrist turned (flip_yaw) feeds along −x_T, y_T = +y = +(n × t)
    R = np.diag([-1.0, 1.0, -1.0]) if flip_yaw else np.diag([1.0, -1.0, -1.0])
    frame[:, TASK_FRAME_SLICES["R_WT"]] = R.reshape(-1)
    frame[40:380, TASK_FRAME_SLICES["force_armed"]] = 1.0
    return frame


def _log(flip_yaw=False, compaction=True):
    x = np.arange(N) * DX
    force = np.zeros(N)
    force[60:350] = F_D
    force[200:220] = 0.3 * F_D  # a lift-off along the course
    force[20:40] = F_D  # pressed before force control is armed: not laid
    force[385:] = F_D  # and after it
    log = {
        "t": np.arange(N) * 1e-3,
        "task_frame": _frame(flip_yaw),
        "contact_normal_force": force[:, None],
        "p_contact_W": np.c_[x, np.full(N, 0.002), np.zeros(N)],  # 2 mm off the mid-plane
        "p_WC": np.c_[x, np.zeros(N), np.full(N, 0.01)],
    }
    if compaction:
        prof = np.zeros((N, BINS + 5))
        prof[:, :BINS] = np.arange(BINS) + 100.0 * np.arange(N)[:, None]
        prof[:, BINS] = 0.9 * force
        prof[:, BINS + 1 : BINS + 4] = [7.0, 8.0, 9.0]
        prof[:, BINS + 4] = (force > 0).astype(float)
        log["compaction"] = prof
    return log


def _handles(names=("T1",), cell=None, config=None):
    points = np.c_[np.arange(50) * 1e-4, np.zeros(50), np.zeros(50)]
    normals = np.tile([0.0, 0.0, 1.0], (50, 1))
    segments = [
        SimpleNamespace(path=SimpleNamespace(name=n, points_W=points, normals_W=normals))
        for n in names
    ]
    config = config or SimulationConfig()
    return SimpleNamespace(
        config=config,
        cell=cell or SimpleNamespace(X_WP_nominal=None, X_WP=None),
        trajectory=SimpleNamespace(reference=SimpleNamespace(course_segments=lambda: segments)),
    )


def test_the_course_is_the_pressed_stretch_while_force_control_is_armed():
    log = _log()
    out = al.as_laid(log, _handles())
    t = out["t"]
    assert t[0] == log["t"][60] and t[-1] == log["t"][349]
    assert not np.any((t >= log["t"][200]) & (t < log["t"][220])), "a lift-off is not laid"
    # the band's centre on the roller's mid-plane, the patch's centroid beside it
    np.testing.assert_allclose(out["centre"][:, 1:], 0.0, atol=1e-15)
    np.testing.assert_allclose(out["patch_centroid"][:, 1], 0.002)
    np.testing.assert_allclose(out["centre"][:, 0], out["patch_centroid"][:, 0])
    steps = np.diff(out["centre"][:, 0])
    assert np.all(steps[:-1] >= al.STATION_SPACING_M - 1e-12)
    assert steps[:-1].min() < al.STATION_SPACING_M + DX  # every 0.5 mm, not sparser
    np.testing.assert_allclose(out["normal"], np.tile([0.0, 0.0, 1.0], (len(t), 1)))
    assert str(out["name"]) == "T1" and float(out["f_d"]) == F_D
    spacing = SimulationConfig().scenario.toolpaths.spacing
    assert float(out["band_width"]) == pytest.approx(SimulationConfig().ply.band_width(spacing))
    np.testing.assert_array_equal(out["planned_centre"][:, 0], np.arange(50) * 1e-4)
    np.testing.assert_array_equal(out["planned_normal"], np.tile([0.0, 0.0, 1.0], (50, 1)))


def test_the_compaction_profiles_are_the_probes_samples_over_the_whole_pressed_stretch():
    log = _log()
    out = al.as_laid(log, _handles())
    k = np.arange(60, 350)
    k = k[k % DIAGNOSTICS_EVERY == 0]
    # sampled along y_T = −(n × t): each row put along n × t, reversed
    np.testing.assert_array_equal(out["profiles"], log["compaction"][k, :BINS][:, ::-1])
    assert 200 in k and 210 in k  # the lift-off's samples count, unpressed
    np.testing.assert_allclose(out["contact_force"], log["contact_normal_force"][k, 0])
    np.testing.assert_allclose(out["elastic_force"], 0.9 * log["contact_normal_force"][k, 0])
    np.testing.assert_allclose(out["profile_s"], (k - 60) * DX, atol=1e-12)
    np.testing.assert_allclose(out["profile_centre"], np.tile([7.0, 8.0, 9.0], (len(k), 1)))
    width = float(out["band_width"])
    np.testing.assert_allclose(
        out["profile_offsets"], (np.arange(BINS) + 0.5) / BINS * width - width / 2
    )


def test_with_the_wrist_turned_the_profile_is_already_along_n_x_t():
    log = _log(flip_yaw=True)
    out = al.as_laid(log, _handles())
    k = np.arange(60, 350)
    k = k[k % DIAGNOSTICS_EVERY == 0]
    np.testing.assert_array_equal(out["profiles"], log["compaction"][k, :BINS])
    default = al.as_laid(_log(), _handles())
    np.testing.assert_array_equal(default["profiles"][:, -1], log["compaction"][k, 0])
    np.testing.assert_allclose(out["centre"], default["centre"], atol=1e-15)


def test_where_the_probe_saw_no_contact_the_band_centre_is_the_logs():
    log = _log()
    log["compaction"][:, BINS + 4] = 0.0
    out = al.as_laid(log, _handles())
    k = np.arange(60, 350)
    k = k[k % DIAGNOSTICS_EVERY == 0]
    np.testing.assert_allclose(out["profile_centre"][:, 0], k * DX)
    np.testing.assert_allclose(out["profile_centre"][:, 1:], 0.0, atol=1e-15)


def test_without_a_compaction_log_the_line_is_still_laid():
    out = al.as_laid(_log(compaction=False), _handles())
    assert "profiles" not in out and "centre" in out


def test_nothing_laid_or_more_than_one_course_gives_none():
    log = _log()
    assert al.as_laid(log, _handles(names=("T1", "T2"))) is None
    assert al.as_laid(log, _handles(names=("T1", "T1"))) is not None  # one course, twice
    weak = _log()
    weak["contact_normal_force"][:] = 0.49 * F_D
    assert al.as_laid(weak, _handles()) is None
    half = _log()
    half["contact_normal_force"][:] = 0.0
    half["contact_normal_force"][100] = 0.5 * F_D  # one pressed sample: no line
    assert al.as_laid(half, _handles()) is None
    half["contact_normal_force"][101] = 0.5 * F_D  # at exactly the threshold: pressed
    out = al.as_laid(half, _handles())
    np.testing.assert_array_equal(out["t"], log["t"][[100, 101]])


def test_thin_keeps_the_first_the_last_and_points_a_spacing_apart():
    pts = np.c_[[0.0, 0.2, 0.5, 0.6, 1.1, 1.2], np.zeros(6), np.zeros(6)]
    np.testing.assert_array_equal(al._thin(pts, 0.5), [0, 2, 4, 5])
    np.testing.assert_array_equal(al._thin(pts[:5], 0.5), [0, 2, 4])
    np.testing.assert_array_equal(al._thin(pts[:1], 0.5), [0])
    second = np.c_[[0.0, 0.6, 0.7, 1.2], np.zeros(4), np.zeros(4)]
    np.testing.assert_array_equal(al._thin(second, 0.5), [0, 1, 3])  # the second kept


def _misplaced_cell(config):
    X_nominal = RigidTransform(RollPitchYaw(0, 0, 0.3), [0.5, 0.1, 0.2])
    error = RigidTransform(
        RollPitchYaw(np.radians(1.0), 0.0, np.radians(2.0)), [0.003, -0.002, 0.001]
    )
    X_placed = RigidTransform(
        error.rotation() @ X_nominal.rotation(), X_nominal.translation() + error.translation()
    )
    return SimpleNamespace(X_WP_nominal=X_nominal, X_WP=X_placed), X_placed, X_nominal


@pytest.mark.parametrize("how", ["pose_error", "registered"])
def test_on_a_misplaced_part_the_course_moves_with_it(how):
    config = SimulationConfig()
    if how == "pose_error":
        config.cell.part.pose_error.dp_W = [0.003, -0.002, 0.001]
    else:
        config.cell.identified.part_p_WP = [0.5, 0.1, 0.2]
    cell, X_placed, X_nominal = _misplaced_cell(config)
    handles = _handles(cell=cell, config=config)
    p = np.array([[0.6, 0.1, 0.2], [0.5, 0.3, 0.25]])
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    moved_p, moved_n = al.as_placed_course(handles, p, n)
    for i in range(2):
        p_P = X_nominal.inverse().multiply(p[i])
        np.testing.assert_allclose(moved_p[i], X_placed.multiply(p_P), atol=1e-12)
        n_P = X_nominal.rotation().inverse().multiply(n[i])
        np.testing.assert_allclose(moved_n[i], X_placed.rotation().multiply(n_P), atol=1e-12)
    out = al.as_laid(_log(), handles)
    np.testing.assert_allclose(
        out["planned_centre"], al.as_placed_course(handles, *_plan())[0], atol=1e-15
    )
    assert not np.allclose(out["planned_centre"], _plan()[0])
    assert not np.allclose(out["normal"], [0.0, 0.0, 1.0])  # the normals turned too


def _plan():
    points = np.c_[np.arange(50) * 1e-4, np.zeros(50), np.zeros(50)]
    return points, np.tile([0.0, 0.0, 1.0], (50, 1))


def test_on_the_nominal_part_the_reference_is_returned_as_it_is():
    config = SimulationConfig()
    cell, _, _ = _misplaced_cell(config)  # a nominal pose known, but no error, none found
    p, n = _plan()
    moved_p, moved_n = al.as_placed_course(_handles(cell=cell, config=config), p, n)
    assert moved_p is p and moved_n is n


def test_written_and_read_back(tmp_path):
    path = al.write_as_laid(_log(), _handles(), tmp_path)
    assert path == tmp_path / al.AS_LAID
    back = al.load_as_laid(path)
    ref = al.as_laid(_log(), _handles())
    assert back.keys() == ref.keys()
    for key, value in ref.items():
        np.testing.assert_array_equal(back[key], value)
    assert al.write_as_laid(_log(), _handles(names=("T1", "T2")), tmp_path / "no") is None
