"""One run's figures, like the paper's (Figures 10-24): path, tracking, joints, speed, φ,
force, torques, NN weights (the study's figures: studies/paper_figures.py)."""

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from afp_drake.planning.task_frame import TASK_FRAME_SLICES, on_course  # noqa: E402
from afp_drake.sim.metrics import NEAR_BOUND, deviation_angle_deg  # noqa: E402

AXES = ("x", "y", "z")
#: The contact phase's shading on every time axis.
CONTACT_SHADE = {"color": "tab:green", "alpha": 0.12, "lw": 0}


def contact_intervals(t: np.ndarray, touching: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) times of each stretch where the roller touches the part."""
    touching = np.asarray(touching, dtype=bool)
    edges = np.flatnonzero(np.diff(np.r_[0, touching.astype(int), 0]))
    starts, ends = edges[::2], edges[1::2]
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(starts, ends, strict=True)]


def shade_contact(ax, d) -> None:
    """Shades the contact phase (roller on the part) on a time axis, once in its legend."""
    for k, (a, b) in enumerate(d.contact_spans):
        ax.axvspan(a, b, label="in contact" if k == 0 else None, **CONTACT_SHADE)


def _zoom_limits(values: np.ndarray, pad: float = 0.15) -> tuple[float, float] | None:
    """y-limits that show `values` (finite ones) with a margin, or None if there are none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    span = max(hi - lo, 1e-9)
    return lo - pad * span, hi + pad * span


def save_figure(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")  # keeps legends outside the axes
    plt.close(fig)


@dataclass
class _RunSignals:
    """What every run figure reads, worked out once from the log."""

    t: np.ndarray
    p_d: np.ndarray  # desired contact point, world (m)
    n_d: np.ndarray  # desired normal, world
    course: np.ndarray  # on a course (bool)
    p: np.ndarray  # contact point (patch centroid), world (m)
    f_d: float
    n: int  # joints
    label: str
    touching: np.ndarray  # the roller touches the part (contact patch present)
    contact_spans: list  # (start, end) of each contact stretch, s


def run_figures(log: dict, handles, out_dir: str | Path) -> Path:
    """Writes the run's figures into out_dir; returns it."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frame = log["task_frame"]
    touching = log["contact_area"][:, 0] > 0
    d = _RunSignals(
        t=log["t"],
        p_d=frame[:, TASK_FRAME_SLICES["p_WC_desired"]],
        n_d=frame[:, TASK_FRAME_SLICES["normal_W"]],
        course=on_course(frame[:, TASK_FRAME_SLICES["phase"]][:, 0]),
        p=log["p_contact_W"],
        f_d=handles.config.controller.f_d,
        n=handles.cell.plant.num_positions(),
        label=_run_label(handles),
        touching=touching,
        contact_spans=contact_intervals(log["t"], touching),
    )
    for figure in (
        _figure_path_3d,
        _figure_tracking,
        _figure_joints,
        _figure_tool_speed,
        _figure_phi_force,
        _figure_torques,
        _figure_nn,
    ):
        figure(d, log, handles, out)
    return out


def _figure_path_3d(d: _RunSignals, log: dict, handles, out: Path) -> None:
    """3-D path, real vs desired (paper Figures 10, 16, 19, 22), equal axes."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    desired, real = d.p_d[d.course] * 1e3, d.p * 1e3
    ax.plot(*real.T, color="tab:green", lw=0.8, label="real (contact point)")
    # The desired course on top, thick and dashed: sub-millimetre errors would hide it.
    ax.plot(*desired.T, color="tab:red", ls="--", lw=2.2, label="desired course", zorder=5)
    both = np.vstack([desired, real]) if len(desired) else real
    extent = np.maximum(np.ptp(both, axis=0), 1e-3)
    ax.set_box_aspect(extent)  # equal scale on x, y, z
    # Ticks in proportion to each axis's length: a narrow axis gets one or two, not a smear.
    for axis, share in zip((ax.xaxis, ax.yaxis, ax.zaxis), extent / extent.max(), strict=True):
        axis.set_major_locator(MaxNLocator(nbins=max(1, int(round(6 * share))), min_n_ticks=1))
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(d.label)
    ax.legend(loc="upper right")
    save_figure(fig, out / "path_3d.png")


def _figure_tracking(d: _RunSignals, log: dict, handles, out: Path) -> None:
    """Per-axis tracking and error e = desired − actual (Figures 11, 17, 20, 23): the whole
    run, and the contact phase zoomed in, where sub-millimetre errors show."""
    fig, axes = plt.subplots(3, 3, figsize=(15, 7.5), sharex="col")
    zoom = d.touching & d.course
    for i, name in enumerate(AXES):
        e = (d.p_d[:, i] - d.p[:, i]) * 1e3
        axes[i, 0].plot(d.t, d.p_d[:, i] * 1e3, "r--", label="desired")
        axes[i, 0].plot(d.t, d.p[:, i] * 1e3, "g-", lw=0.8, label="real")
        axes[i, 0].set_ylabel(f"{name} (mm)")
        axes[i, 1].plot(d.t, e, "b-", lw=0.8)
        axes[i, 1].set_ylabel(f"e_{name} (mm)")
        axes[i, 2].plot(d.t[zoom], e[zoom], "b.", ms=0.6)
        axes[i, 2].set_ylabel(f"e_{name} in contact (mm)")
        limits = _zoom_limits(e[zoom])
        if limits:
            axes[i, 2].set_ylim(*limits)
        for ax in axes[i]:
            shade_contact(ax, d)
    axes[0, 0].legend(loc="upper right")
    axes[0, 0].set_title("contact point")
    axes[0, 1].set_title("error, desired − actual")
    axes[0, 2].set_title("error in contact (zoom)")
    for a in axes[-1]:
        a.set_xlabel("time (s)")
    fig.suptitle(d.label)
    save_figure(fig, out / "tracking_xyz.png")


def _figure_joints(d: _RunSignals, log: dict, handles, out: Path) -> None:
    """Joints (Figure 12)."""
    q, q_d = log["state"][:, : d.n], log["q_d"][:, : d.n]
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j in range(d.n):
        axes[0].plot(d.t, q[:, j], label=f"q{j + 1}")
        axes[0].plot(d.t, q_d[:, j], "k:", lw=0.8)
        axes[1].plot(d.t, np.degrees(q_d[:, j] - q[:, j]), label=f"e{j + 1}")
    axes[0].set_ylabel("q (rad), q_d dotted")
    axes[1].set_ylabel("q_d − q (°)")
    axes[1].set_xlabel("time (s)")
    # Legends outside the axes: inside, they hid a trace (q6 on the default run).
    axes[0].legend(ncol=1, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[1].legend(ncol=1, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[0].set_title("joint angles (paper Figure 12)")
    for ax in axes:
        shade_contact(ax, d)
    fig.suptitle(d.label)
    save_figure(fig, out / "joints.png")


def _figure_tool_speed(d: _RunSignals, log: dict, handles, out: Path) -> None:
    """Tool speed (Figure 13)."""
    dt = np.diff(d.t)
    speed = np.linalg.norm(np.diff(log["p_WC"], axis=0), axis=1) / np.where(dt > 0, dt, np.nan)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(d.t[1:], speed * 1e3, lw=0.8, label="tool speed")
    ax.axhline(handles.config.trajectory.feed_rate * 1e3, color="r", ls="--", label="feed rate")
    ax.set_ylim(0, max(5 * handles.config.trajectory.feed_rate * 1e3, 1))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (mm/s)")
    ax.legend(loc="upper right")
    ax.set_title(f"tool speed (paper Figure 13), {d.label}")
    save_figure(fig, out / "tool_speed.png")


def _figure_phi_force(d: _RunSignals, log: dict, handles, out: Path) -> None:
    """φ and the force on the part beside the F/T reading and f_d (Figures 14, 18, 21,
    24), the contact phase shaded."""
    phi = deviation_angle_deg(log["z_WC"], d.n_d)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    axes[0].plot(d.t, phi, lw=0.8, label="φ (tool axis to the tangent plane)")
    axes[0].axhline(90.0, color="r", ls="--", label="90° (normal to the surface)")
    limits = _zoom_limits(np.r_[phi[d.touching], 90.0]) if d.touching.any() else None
    if limits:
        axes[0].set_ylim(*limits)  # the range of φ where the tow is laid
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("φ (°)")
    # The force on the part (ContactResults) first; the F/T reading beside it.
    if "contact_normal_force" in log:
        axes[1].plot(d.t, log["contact_normal_force"][:, 0], label="contact force on the part")
        axes[1].plot(d.t, log["normal_force"][:, 0], lw=0.7, alpha=0.7, label="F/T sensor n·F")
    else:
        axes[1].plot(d.t, log["normal_force"][:, 0], label="normal force n·F")
    axes[1].plot(d.t, log["force_magnitude"][:, 0], lw=0.5, alpha=0.5, label="F/T |F| (eq. 9)")
    if "f_d" in log:
        axes[1].plot(d.t, log["f_d"][:, 0], color="r", ls="--", label="f_d")
    else:
        axes[1].axhline(d.f_d, color="r", ls="--", label="f_d")
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("force (N)")
    axes[1].set_ylim(-2, 3 * d.f_d)
    for ax in axes:
        shade_contact(ax, d)
        ax.legend(loc="lower right", fontsize=8)
    fig.suptitle(d.label)
    save_figure(fig, out / "phi_force.png")


def _figure_torques(d: _RunSignals, log: dict, handles, out: Path) -> None:
    """Torques (Figure 15)."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for j in range(d.n):
        ax.plot(d.t, log["tau"][:, j], lw=0.8, label=f"τ{j + 1}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("τ (N·m)")
    ax.legend(ncol=1, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(f"joint torques (paper Figure 15), {d.label}")
    save_figure(fig, out / "torques.png")


def _figure_nn(d: _RunSignals, log: dict, handles, out: Path) -> None:
    """NN compensators: weight norms and outputs (pid-nn runs only)."""
    if "nn_position_weight_norm" not in log:
        return
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    axes[0, 0].plot(d.t, log["nn_position_weight_norm"])
    axes[0, 0].set_ylabel("‖w‖ position nets")
    c = handles.config.controller
    bound_q = np.asarray(c.nn_position.output_gain, dtype=float)
    lines = axes[1, 0].plot(d.t, log["nn_position_tau"] / bound_q)
    axes[1, 0].set_ylabel("τ_nn,q / λ")
    for a in (axes[1, 0], axes[1, 1]):  # where the sigmoid's gradient has all but gone
        for level in (-NEAR_BOUND, NEAR_BOUND):
            a.axhline(level, color="0.4", lw=0.8, ls="--")
        a.set_ylim(-1.05, 1.05)
    fig.legend(
        lines,
        [f"J{j + 1}" for j in range(len(lines))],
        title="position nets",
        loc="upper center",
        ncol=len(lines),
        fontsize=8,
        bbox_to_anchor=(0.5, 0.0),  # below the axes, clear of the traces
    )
    axes[0, 1].plot(d.t, log["nn_force_weight_norm"])
    axes[0, 1].set_ylabel("‖w‖ force net")
    bound_f = np.asarray(c.nn_force.output_gain, dtype=float)
    axes[1, 1].plot(d.t, log["nn_force_tau"] / bound_f)
    axes[1, 1].set_ylabel("τ_nn,f / λ")
    for a in axes[-1]:
        a.set_xlabel("time (s)")
    fig.suptitle(
        f"NN compensators: weight norms and outputs over their bound λ (dashed: ±{NEAR_BOUND:g}), "
        f"{d.label}"
    )
    save_figure(fig, out / "nn.png")


def _run_label(handles) -> str:
    """The figures' title: the scenario and test, or the part and its courses."""
    c = handles.config
    if c.scenario.name == "part":
        names = ", ".join(dict.fromkeys(p.name for p in handles.paths))
        return f"{Path(c.cell.part.stl).name}, courses {names}, {c.controller.type}"
    return f"Scenario {c.scenario.name}, test {c.scenario.test}, {c.controller.type}"
