"""What a run logs while it runs, and the rest of its log rebuilt after it.

Logging costs per sample: a logger's publish event and, for an output that only a logger
reads, a Python callback. So the diagram logs (docs/design.md §6):

* at `config.log_period` (1 ms) only what the metrics read and what cannot be rebuilt:
  the plant state, the contact patch (one packed port), the F/T normal force, τ and the
  contact detector's `in_contact` (`METRIC_LOGS`);
* at the diagnostics period (`DIAGNOSTICS_EVERY` log periods, 10 ms) what only plots
  and notebooks read (`DIAGNOSTIC_LOGS`); after the run each is held (zero-order) on the
  1 ms time grid, so that every log array has one row per log sample as before. The
  nets' divergence flags are among them: a diverged channel stays diverged until a reset,
  so the flags' last sample, read from the final Context, tells whether a net diverged
  during the run as exactly as a 1 ms log (the metric `nn_diverged` reads no more);
* nothing for the signals that are functions of time or of logged signals: after the run,
  `rebuild` computes them for all samples at once (`REBUILT`): the desired task frame and
  q_d, v_d (of time), f_d (of the frame's unload ramp), the perturbation (of time, the
  logged `in_contact` and the unload ramp), the contact frame's position and tool axis
  (forward kinematics of the logged q), the number of saturated joints (of the logged τ
  and the effort limits: a joint counts where |τ| reached its limit, which the saturation
  alone produces unless the mix lands exactly on the limit), and the contact patch's
  four signals from its one packed log.

The log dict has the same keys and shapes as when everything was logged at 1 ms.
"""

from __future__ import annotations

import numpy as np

from afp_drake.planning.task_frame import TASK_FRAME_SLICES

#: The diagnostics period in log periods.
DIAGNOSTICS_EVERY = 10

#: Logged at the log period: (system, ((log name, port name), …)). "contact_patch" is the
#: ContactPatch's packed port, split by `rebuild` into its four signals.
METRIC_LOGS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("contact_patch", (("contact_patch", "patch"),)),
    ("ft_sensor", (("normal_force", "normal_force"),)),
    ("selection_mixer", (("tau", "tau"),)),
    ("contact_state", (("in_contact", "in_contact"),)),
)

#: Logged at the diagnostics period, held on the log's time grid after the run.
DIAGNOSTIC_LOGS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("ft_sensor", (("wrench_W", "wrench_W"), ("force_magnitude", "force_magnitude"))),
    ("joint_pid", (("tau_pid", "tau_pid"),)),
    ("force_pi", (("u_pi", "u_f"),)),
    ("selection_mixer", (("tau_unsaturated", "tau_unsaturated"),)),
    ("contact_state", (("contact_state", "contact_state"),)),
    # only with ply.log_compaction: the pressure across the tow band (CompactionProbe)
    ("compaction", (("compaction", "profile"),)),
    *(
        (
            label,
            (
                (f"{label}_tau", "tau_nn"),
                (f"{label}_weight_norm", "weight_norm"),
                (f"{label}_diverged", "diverged"),
            ),
        )
        for label in ("nn_position", "nn_force")
    ),
)

DIAGNOSTIC_NAMES = frozenset(name for _, names in DIAGNOSTIC_LOGS for name, _ in names)

#: Rebuilt after the run by `rebuild`.
REBUILT = (
    "q_d",
    "task_frame",
    "f_d",
    "f_pert_W",
    "p_WC",
    "z_WC",
    "saturated_joints",
    "p_contact_W",
    "contact_area",
    "contact_force_W",
    "contact_normal_force",
)

#: The packed contact patch: [p_contact_W (3), contact_area, contact_force_W (3), f_n].
PATCH_SLICES = {
    "p_contact_W": slice(0, 3),
    "contact_area": slice(3, 4),
    "contact_force_W": slice(4, 7),
    "contact_normal_force": slice(7, 8),
}


def held(t: np.ndarray, t_samples: np.ndarray, values: np.ndarray) -> np.ndarray:
    """values (rows at t_samples) held on the grid t: the last sample at or before each t
    (the first before the first sample)."""
    k = np.searchsorted(t_samples, t + 1e-9, side="right") - 1
    return values[np.clip(k, 0, len(t_samples) - 1)]


def rebuild(log: dict[str, np.ndarray], handles, context) -> dict[str, np.ndarray]:
    """Adds the `REBUILT` signals to `log` (which holds "t" and the logged signals, all on
    the same time grid), from the run's plan and the systems' parameters in `context`."""
    t = log["t"]
    systems = handles.systems
    frame = systems["task_frame_source"].values_at(t)
    log["task_frame"] = frame
    traj = handles.trajectory.q_d
    log["q_d"] = np.hstack([_trajectory_values(traj, t), _trajectory_values(traj.derivative(1), t)])
    unload = frame[:, TASK_FRAME_SLICES["unload"]][:, 0]
    c = handles.config.controller
    log["f_d"] = (c.f_d + (c.unload_force - c.f_d) * unload)[:, None]
    scale = 1.0 + (c.unload_force / c.f_d - 1.0) * unload
    log["f_pert_W"] = systems["perturbation"].force_W_series(
        context, t, log["in_contact"][:, 0], scale
    )
    log["p_WC"], log["z_WC"] = systems["contact_kinematics"].position_and_axis(
        log["state"][:, : handles.cell.plant.num_positions()]
    )
    limits = systems["selection_mixer"].get_parameter(context, "effort_limits")
    log["saturated_joints"] = np.count_nonzero(np.abs(log["tau"]) >= limits, axis=1)[
        :, None
    ].astype(float)
    for label in ("nn_position", "nn_force"):
        if f"{label}_diverged" in log and len(t):
            system = systems[label]
            own = system.GetMyContextFromRoot(context)
            log[f"{label}_diverged"][-1] = system.GetOutputPort("diverged").Eval(own)
    patch = log.pop("contact_patch")
    for name, cells in PATCH_SLICES.items():
        log[name] = patch[:, cells]
    return log


def _trajectory_values(trajectory, t: np.ndarray) -> np.ndarray:
    """A PiecewisePolynomial at the times t, one row per time (held beyond its ends, as
    TrajectorySource does)."""
    if not len(t):
        return np.zeros((0, trajectory.rows()))
    times = np.clip(t, trajectory.start_time(), trajectory.end_time())
    return np.asarray(trajectory.vector_values(times)).T
