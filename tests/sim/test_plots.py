"""One run's figures (sim/plots.py) drawn from a synthetic log of known signals: what
each axis plots, in which units, its limits and labels, the contact phase shaded once in
the legend, and the title naming the run."""

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from afp_drake.planning.reference import Phase
from afp_drake.planning.task_frame import TASK_FRAME_SLICES
from afp_drake.sim import plots as pl
from afp_drake.sim.config import SimulationConfig
from afp_drake.sim.metrics import NEAR_BOUND, deviation_angle_deg

N = 200
T = np.arange(N) * 1e-3


def _log(nets=True):
    rng = np.random.default_rng(0)
    frame = np.zeros((N, 19))
    x = np.linspace(0.30, 0.31, N)
    frame[:, TASK_FRAME_SLICES["p_WC_desired"]] = np.c_[x, np.full(N, 0.02), np.full(N, 0.19)]
    frame[:, TASK_FRAME_SLICES["normal_W"]] = [0.0, 0.0, 1.0]
    frame[:, TASK_FRAME_SLICES["phase"]] = int(Phase.HOLD)
    frame[50:180, TASK_FRAME_SLICES["phase"]] = int(Phase.COURSE)
    area = np.zeros((N, 1))
    area[40:170] = 1e-4  # touching from 40 to 169
    p = frame[:, 0:3] + rng.normal(0, 1e-4, (N, 3))
    log = {
        "t": T,
        "task_frame": frame,
        "contact_area": area,
        "p_contact_W": p,
        "state": np.c_[np.outer(T, np.arange(1, 7)), np.zeros((N, 6))],
        "q_d": np.c_[np.outer(T, np.arange(1, 7)) + 0.01, np.zeros((N, 6))],
        "p_WC": np.c_[x, np.full(N, 0.02), np.full(N, 0.19)],
        "z_WC": np.tile([0.0, np.sin(0.02), -np.cos(0.02)], (N, 1)),
        "contact_normal_force": np.full((N, 1), 9.5),
        "normal_force": np.full((N, 1), 9.7),
        "force_magnitude": np.full((N, 1), 10.2),
        "f_d": np.full((N, 1), 10.0),
        "tau": np.outer(np.ones(N), np.arange(6)) + 1.0,
    }
    if nets:
        log |= {
            "nn_position_weight_norm": np.full((N, 6), 3.0),
            "nn_position_tau": np.outer(np.ones(N), [1.0, 2, 3, 4, 2.5, 5.0]),
            "nn_force_weight_norm": np.full((N, 1), 2.0),
            "nn_force_tau": np.full((N, 1), 9.5),
        }
    return log


def _handles(name="II", paths=()):
    config = SimulationConfig()
    config.scenario.name = name
    config.cell.part.stl = "/some/where/mould.stl"
    return SimpleNamespace(
        config=config,
        cell=SimpleNamespace(plant=SimpleNamespace(num_positions=lambda: 6)),
        paths=[SimpleNamespace(name=n) for n in paths],
    )


@pytest.fixture
def figures(monkeypatch, tmp_path):
    """Draws every figure of a run, keeping each figure (by file name) instead of saving."""
    kept = {}

    def keep(fig, path):
        kept[path.name] = fig

    monkeypatch.setattr(pl, "save_figure", keep)

    def draw(log=None, handles=None):
        kept.clear()
        out = pl.run_figures(log or _log(), handles or _handles(), tmp_path / "figures")
        assert out == tmp_path / "figures" and out.is_dir()
        return kept

    yield draw
    plt.close("all")


def _line(ax, label):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return line


def test_the_figures_of_a_run(figures):
    kept = figures()
    assert set(kept) == {
        "path_3d.png",
        "tracking_xyz.png",
        "joints.png",
        "tool_speed.png",
        "phi_force.png",
        "torques.png",
        "nn.png",
    }
    assert kept["joints.png"]._suptitle.get_text() == "Scenario II, test 3, pid-nn"
    without = figures(_log(nets=False))
    assert "nn.png" not in without


def test_tracking_per_axis_in_mm_and_the_contact_zoom(figures):
    fig = figures()["tracking_xyz.png"]
    axes = np.array(fig.axes[:9]).reshape(3, 3)
    log = _log()
    p_d, p = log["task_frame"][:, 0:3], log["p_contact_W"]
    for i, name in enumerate("xyz"):
        np.testing.assert_allclose(_line(axes[i, 0], "desired").get_ydata(), p_d[:, i] * 1e3)
        np.testing.assert_allclose(_line(axes[i, 0], "real").get_ydata(), p[:, i] * 1e3)
        e = (p_d[:, i] - p[:, i]) * 1e3
        np.testing.assert_allclose(axes[i, 1].get_lines()[0].get_ydata(), e)
        zoom = axes[i, 2].get_lines()[0]
        k = np.arange(50, 170)  # touching and on the course
        np.testing.assert_allclose(zoom.get_xdata(), T[k])
        np.testing.assert_allclose(zoom.get_ydata(), e[k])
        lo, hi = axes[i, 2].get_ylim()
        span = e[k].max() - e[k].min()
        assert lo == pytest.approx(e[k].min() - 0.15 * span) and hi == pytest.approx(
            e[k].max() + 0.15 * span
        )
        assert axes[i, 0].get_ylabel() == f"{name} (mm)"
        assert axes[i, 1].get_ylabel() == f"e_{name} (mm)"
        assert axes[i, 2].get_ylabel() == f"e_{name} in contact (mm)"
    assert axes[2, 0].get_xlabel() == "time (s)"
    assert [a.get_title() for a in axes[0]] == [
        "contact point",
        "error, desired − actual",
        "error in contact (zoom)",
    ]


def test_the_contact_phase_is_shaded_once_in_the_legend(figures):
    fig = figures()["tracking_xyz.png"]
    ax = fig.axes[0]
    (span,) = ax.patches
    assert span.get_x() == pytest.approx(T[40])
    assert span.get_x() + span.get_width() == pytest.approx(T[169])
    assert span.get_label() == "in contact"
    assert span.get_alpha() == pl.CONTACT_SHADE["alpha"]
    assert pl.contact_intervals(T[:6], [0, 1, 1, 0, 1, 1]) == [(T[1], T[2]), (T[4], T[5])]
    assert pl.contact_intervals(T[:3], [0, 0, 0]) == []
    assert pl.contact_intervals(T[:3], [1, 1, 1]) == [(T[0], T[2])]
    _, ax2 = plt.subplots()
    pl.shade_contact(ax2, SimpleNamespace(contact_spans=[(0.0, 1.0), (2.0, 3.0)]))
    first, second = ax2.patches
    assert first.get_label() == "in contact" and not (second.get_label() or "").strip("_")
    assert [h.get_label() for h in ax2.get_legend_handles_labels()[0]] == ["in contact"]


def test_zoom_limits():
    assert pl._zoom_limits([1.0, 3.0]) == (pytest.approx(0.7), pytest.approx(3.3))
    assert pl._zoom_limits([1.0, np.nan, 2.0], pad=0.5) == (0.5, 2.5)
    assert pl._zoom_limits([np.nan]) is None and pl._zoom_limits([]) is None
    lo, hi = pl._zoom_limits([2.0, 2.0])
    assert lo < 2.0 < hi and hi - lo == pytest.approx(0.3e-9)


def test_joints_in_radians_and_their_errors_in_degrees(figures):
    fig = figures()["joints.png"]
    top, bottom = fig.axes[:2]
    log = _log()
    for j in range(6):
        np.testing.assert_allclose(_line(top, f"q{j + 1}").get_ydata(), log["state"][:, j])
        e = _line(bottom, f"e{j + 1}").get_ydata()
        np.testing.assert_allclose(e, np.degrees(0.01) * np.ones(N))
    dotted = [ln for ln in top.get_lines() if ln.get_linestyle() == ":"]
    assert len(dotted) == 6
    np.testing.assert_allclose(dotted[2].get_ydata(), log["q_d"][:, 2])
    assert top.get_ylabel() == "q (rad), q_d dotted" and bottom.get_ylabel() == "q_d − q (°)"
    assert top.get_title() == "joint angles (paper Figure 12)"
    assert len(top.patches) == len(bottom.patches) == 1


def test_tool_speed_against_the_feed_rate(figures):
    fig = figures()["tool_speed.png"]
    (ax,) = fig.axes
    speed = _line(ax, "tool speed")
    feed = SimulationConfig().trajectory.feed_rate
    np.testing.assert_allclose(speed.get_xdata(), T[1:])
    np.testing.assert_allclose(speed.get_ydata(), 0.01 / (N - 1) / 1e-3 * 1e3, rtol=1e-9)
    np.testing.assert_allclose(_line(ax, "feed rate").get_ydata(), feed * 1e3)
    assert ax.get_ylim() == (0.0, max(5 * feed * 1e3, 1))
    assert ax.get_title() == "tool speed (paper Figure 13), Scenario II, test 3, pid-nn"
    assert ax.get_ylabel() == "speed (mm/s)"


def test_phi_and_the_force_on_the_part_beside_the_reading(figures):
    fig = figures()["phi_force.png"]
    left, right = fig.axes[:2]
    log = _log()
    phi = deviation_angle_deg(log["z_WC"], log["task_frame"][:, 3:6])
    line = _line(left, "φ (tool axis to the tangent plane)")
    np.testing.assert_allclose(line.get_ydata(), phi)
    np.testing.assert_allclose(_line(left, "90° (normal to the surface)").get_ydata(), 90.0)
    lo, hi = left.get_ylim()
    k = log["contact_area"][:, 0] > 0
    values = np.r_[phi[k], 90.0]
    span = values.max() - values.min()
    assert lo == pytest.approx(values.min() - 0.15 * span)
    assert hi == pytest.approx(values.max() + 0.15 * span)
    np.testing.assert_allclose(_line(right, "contact force on the part").get_ydata(), 9.5)
    np.testing.assert_allclose(_line(right, "F/T sensor n·F").get_ydata(), 9.7)
    np.testing.assert_allclose(_line(right, "F/T |F| (eq. 9)").get_ydata(), 10.2)
    np.testing.assert_allclose(_line(right, "f_d").get_ydata(), 10.0)
    assert right.get_ylim() == (-2.0, 30.0)
    assert left.get_ylabel() == "φ (°)" and right.get_ylabel() == "force (N)"
    assert right.get_legend() is not None and left.get_legend() is not None


def test_without_the_contact_force_or_f_d_logged_the_reading_and_a_line(figures):
    log = _log()
    del log["contact_normal_force"], log["f_d"]
    log["contact_area"][:] = 0.0  # never touching: φ unzoomed
    fig = figures(log)["phi_force.png"]
    left, right = fig.axes[:2]
    np.testing.assert_allclose(_line(right, "normal force n·F").get_ydata(), 9.7)
    np.testing.assert_allclose(_line(right, "f_d").get_ydata(), 10.0)
    lo, hi = left.get_ylim()  # not zoomed: the whole of φ and the 90° line in view
    assert lo < 88.9 and hi > 90.0
    assert not left.patches


def test_torques(figures):
    fig = figures()["torques.png"]
    (ax,) = fig.axes
    for j in range(6):
        np.testing.assert_allclose(_line(ax, f"τ{j + 1}").get_ydata(), j + 1.0)
    assert ax.get_ylabel() == "τ (N·m)"
    assert ax.get_title() == "joint torques (paper Figure 15), Scenario II, test 3, pid-nn"


def test_the_nets_outputs_over_their_bounds(figures):
    fig = figures()["nn.png"]
    axes = np.array(fig.axes).reshape(2, 2)
    c = SimulationConfig().controller
    bound_q = np.asarray(c.nn_position.output_gain)
    lines = axes[1, 0].get_lines()
    outputs = [ln for ln in lines if ln.get_linestyle() == "-"]
    for j, ln in enumerate(outputs):
        np.testing.assert_allclose(ln.get_ydata(), [1.0, 2, 3, 4, 2.5, 5.0][j] / bound_q[j])
    dashed = [ln.get_ydata()[0] for ln in lines if ln.get_linestyle() == "--"]
    assert sorted(dashed) == [-NEAR_BOUND, NEAR_BOUND]
    force = [ln for ln in axes[1, 1].get_lines() if ln.get_linestyle() == "-"]
    np.testing.assert_allclose(force[0].get_ydata(), 9.5 / c.nn_force.output_gain[0])
    for a in axes[1]:
        assert a.get_ylim() == (-1.05, 1.05)
    np.testing.assert_allclose(axes[0, 0].get_lines()[0].get_ydata(), 3.0)
    np.testing.assert_allclose(axes[0, 1].get_lines()[0].get_ydata(), 2.0)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [f"J{j}" for j in range(1, 7)]
    assert legend.get_title().get_text() == "position nets"
    assert fig._suptitle.get_text().startswith(
        f"NN compensators: weight norms and outputs over their bound λ (dashed: ±{NEAR_BOUND:g}), "
    )
    assert [a.get_ylabel() for a in axes.ravel()] == [
        "‖w‖ position nets",
        "‖w‖ force net",
        "τ_nn,q / λ",
        "τ_nn,f / λ",
    ]


def test_the_3d_path_at_equal_scale_with_ticks_in_proportion(figures):
    fig = figures()["path_3d.png"]
    (ax,) = fig.axes
    log = _log()
    k = np.arange(50, 180)
    real = _line(ax, "real (contact point)")
    desired = _line(ax, "desired course")
    np.testing.assert_allclose(np.asarray(desired.get_data_3d()).T, log["task_frame"][k, 0:3] * 1e3)
    np.testing.assert_allclose(np.asarray(real.get_data_3d()).T, log["p_contact_W"] * 1e3)
    both = np.vstack([log["task_frame"][k, 0:3], log["p_contact_W"]]) * 1e3
    extent = np.maximum(np.ptp(both, axis=0), 1e-3)
    np.testing.assert_allclose(
        ax.get_box_aspect() / ax.get_box_aspect().max(), extent / extent.max(), rtol=1e-6
    )
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x (mm)", "y (mm)", "z (mm)")
    assert ax.get_title() == "Scenario II, test 3, pid-nn"
    bins = [axis.get_major_locator()._nbins for axis in (ax.xaxis, ax.yaxis, ax.zaxis)]
    share = extent / extent.max()
    assert bins == [max(1, int(round(6 * s))) for s in share]


def test_a_parts_figures_name_the_part_and_its_courses():
    handles = _handles("part", paths=("T03", "T04", "T03"))
    assert pl._run_label(handles) == "mould.stl, courses T03, T04, pid-nn"
    scenario_i = _handles("I")
    scenario_i.config.scenario.test = 1
    assert pl._run_label(scenario_i) == "Scenario I, test 1, pid-nn"


def test_a_figure_is_saved_and_closed(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    pl.save_figure(fig, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000
    assert not plt.fignum_exists(fig.number)


def test_every_time_axis_plots_against_the_runs_time_and_says_so(figures):
    kept = figures()
    time_axes = {
        "tracking_xyz.png": [6, 7, 8],  # the bottom row carries the label (shared x)
        "joints.png": [1],
        "tool_speed.png": [0],
        "phi_force.png": [0, 1],
        "torques.png": [0],
        "nn.png": [2, 3],
    }
    for name, labelled in time_axes.items():
        fig = kept[name]
        for k in labelled:
            assert fig.axes[k].get_xlabel() == "time (s)", (name, k)
        for ax in fig.axes:
            for line in ax.get_lines():
                x = np.asarray(line.get_xdata(), dtype=float)
                if len(x) > 2:  # a data line, not an axhline's two ends
                    assert x.min() >= T[0] - 1e-12 and x.max() <= T[-1] + 1e-12, name
                    assert np.all(np.isin(np.round(x, 9), np.round(T, 9))), name
    title = "Scenario II, test 3, pid-nn"
    for name in ("tracking_xyz.png", "phi_force.png", "joints.png"):
        assert kept[name]._suptitle.get_text() == title, name


def test_f_d_is_drawn_as_logged_with_its_unload(figures):
    log = _log()
    log["f_d"] = np.linspace(10.0, 1.0, N)[:, None]  # the unload ramp
    fig = figures(log)["phi_force.png"]
    np.testing.assert_allclose(_line(fig.axes[1], "f_d").get_ydata(), log["f_d"][:, 0])


def test_the_figures_folder_is_made_with_its_parents(monkeypatch, tmp_path):
    monkeypatch.setattr(pl, "save_figure", lambda fig, path: plt.close(fig))
    out = pl.run_figures(_log(), _handles(), tmp_path / "a" / "b" / "figures")
    assert out.is_dir()
