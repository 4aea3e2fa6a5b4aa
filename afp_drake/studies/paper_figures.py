"""The figures of the paper's study (`afp-drake reproduce`): the RMSE bars of Scenario II
(paper Figure 25) and PID/PI against PID/PI + NN on the same axes per test (Figures 19–24),
from the runs' summaries and logs."""

from pathlib import Path

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from afp_drake.planning.task_frame import TASK_FRAME_SLICES, on_course  # noqa: E402
from afp_drake.sim.plots import AXES, save_figure

#: The paper's PID+NN path RMSE without perturbation (its §5.3: 0.02573 cm).
PAPER_PID_NN_RMSE_MM = 0.2573


#: Figure labels and colours of the controller presets, in the order figures show them.
CONTROLLER_LABEL = {
    "pid": "PID/PI",
    "pid-nn": "PID/PI + NN",
    "pid-tuned": "PID/PI tuned",
    "pid-tuned-nn": "PID/PI tuned + NN",
}


CONTROLLER_COLOR = {
    "pid": "tab:orange",
    "pid-nn": "tab:blue",
    "pid-tuned": "tab:brown",
    "pid-tuned-nn": "tab:cyan",
}


def rmse_bars(rows: list[dict], path: str | Path) -> Path:
    """Figure 25: RMSE of PID vs PID+NN for Scenario II tests 1-3."""
    tests = sorted({r["test"] for r in rows if r["scenario"] == "II"})
    present = {r["controller"] for r in rows}
    controllers = [c for c in CONTROLLER_LABEL if c in present] or ["pid", "pid-nn"]
    colors = {1: "tab:green", 2: "tab:orange", 3: "tab:red"}
    fig, ax = plt.subplots(figsize=(3.5 + 1.75 * len(controllers), 4))
    width = 0.25
    for k, test in enumerate(tests):
        values = []
        for ctrl in controllers:
            match = [
                r
                for r in rows
                if r["scenario"] == "II" and r["test"] == test and r["controller"] == ctrl
            ]
            values.append(match[0]["rmse_xyz_m"] * 1e3 if match else np.nan)
        x = np.arange(len(controllers)) + (k - 1) * width
        bars = ax.bar(x, values, width, color=colors.get(test), label=f"Test {test}")
        ax.bar_label(bars, fmt="%.3g", fontsize=8)
    ax.set_xticks(np.arange(len(controllers)), [CONTROLLER_LABEL[c] for c in controllers])
    ax.set_ylabel("RMSE_xyz in contact (mm)")
    finite = [
        r["rmse_xyz_m"] * 1e3
        for r in rows
        if isinstance(r.get("rmse_xyz_m"), float) and np.isfinite(r["rmse_xyz_m"])
    ]
    if finite:  # log scale from the decade below the smallest bar, so that every bar shows
        ax.set_yscale("log")
        low = 10.0 ** (np.floor(np.log10(min(finite))) - 1.0)
        ax.set_ylim(low, 10.0 ** np.ceil(np.log10(max(max(finite), PAPER_PID_NN_RMSE_MM))))
    else:  # no run reached contact (e.g. a run shorter than the approach): say so
        ax.text(
            0.5,
            0.5,
            "no run reached contact:\nno RMSE in contact",
            ha="center",
            va="center",
            transform=ax.transAxes,
        )
    ax.axhline(PAPER_PID_NN_RMSE_MM, color="k", ls="--", lw=0.8, label="paper, PID+NN (0.257 mm)")
    ax.set_title("Scenario II: path RMSE (paper Figure 25)")
    ax.legend(loc="upper right")
    save_figure(fig, Path(path))
    return Path(path)


def comparison_figures(rows: list[dict], out_dir: str | Path) -> list[Path]:
    """Per Scenario II test, PID/PI and PID/PI + NN on the same axes (paper Figures 19–24):
    path error, per-axis error in contact, and the contact force. From the runs' logs."""
    out = Path(out_dir)
    written = []
    for test in sorted({r["test"] for r in rows if r.get("scenario") == "II"}):
        logs = {}
        for r in rows:
            folder = Path(r.get("folder", ""))
            if (
                r.get("scenario") == "II"
                and r["test"] == test
                and r["controller"] in CONTROLLER_LABEL
                and (folder / "log.npz").exists()
            ):
                logs[r["controller"]] = dict(np.load(folder / "log.npz"))
        if not logs:
            continue
        fig, axes = plt.subplots(2, 3, figsize=(16, 7))
        colors = CONTROLLER_COLOR
        for ctrl, log in logs.items():
            t = log["t"]
            p_d = log["task_frame"][:, TASK_FRAME_SLICES["p_WC_desired"]]
            e = (p_d - log["p_contact_W"]) * 1e3
            touching = (log["contact_area"][:, 0] > 0) & on_course(
                log["task_frame"][:, TASK_FRAME_SLICES["phase"]][:, 0]
            )
            label = CONTROLLER_LABEL.get(ctrl, ctrl)
            c = colors.get(ctrl)
            axes[0, 0].semilogy(
                t, np.maximum(np.linalg.norm(e, axis=1), 1e-4), color=c, lw=0.8, label=label
            )
            for i, name in enumerate(AXES):
                ax = axes[0, 1] if i == 0 else axes[0, 2] if i == 1 else axes[1, 0]
                ax.plot(t[touching], e[touching, i], ".", ms=0.5, color=c, label=label)
                ax.set_title(f"e_{name} = desired − actual, in contact (mm)")
            f = log.get("contact_normal_force", log["normal_force"])[:, 0]
            axes[1, 1].plot(t, f, color=c, lw=0.8, label=f"{label}: contact force")
            axes[1, 2].plot(t, log["normal_force"][:, 0] - f, color=c, lw=0.8, label=label)
        if "f_d" in next(iter(logs.values())):
            log = next(iter(logs.values()))
            axes[1, 1].plot(log["t"], log["f_d"][:, 0], "k--", lw=0.8, label="f_d")
        axes[0, 0].set_title("|path error| at the contact patch (mm)")
        axes[1, 1].set_title("force on the part (N)")
        axes[1, 2].set_title("F/T reading − force on the part (N)")
        for ax in axes.flat:
            ax.set_xlabel("time (s)")
            ax.legend(fontsize=7, loc="upper right", markerscale=10)
        fig.suptitle(f"Scenario II Test {test}: PID/PI against PID/PI + NN, same gains")
        path = out / f"compare_test{test}.png"
        save_figure(fig, path)
        written.append(path)
    return written
