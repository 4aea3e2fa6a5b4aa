"""What one run hands to the user: its result folder (docs/outputs.md), the summary's
lines on the terminal, the replay page, a progress bar.

    write_run_folder(result, out)   # log.npz, figures/, replay.html, summary.json
    print(format_summary(result.summary))
"""

import copy
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import StartMeshcat
from tqdm import tqdm

from afp_drake import PROJECT_ROOT
from afp_drake.cell.config import part_stl_path
from afp_drake.controllers.config import uses_nn
from afp_drake.sim.as_laid import write_as_laid
from afp_drake.sim.config import SimulationConfig
from afp_drake.sim.plots import run_figures

#: Opens Meshcat's control panel when the page loads, with the Animations folder (play,
#: pause, time) open and the long Scene tree closed, so the controls are in view.
_OPEN_CONTROLS = """<script>
(function openControls(tries) {
  if (typeof viewer === "undefined" || !viewer.gui || !viewer.animator) {
    if (tries < 200) setTimeout(function () { openControls(tries + 1); }, 50);
    return;
  }
  viewer.gui.open();
  viewer.animator.folder.open();
  var scene = viewer.gui.__folders && viewer.gui.__folders["Scene"];
  if (scene) scene.close();
})(0);
</script>
"""


def replay_html(meshcat) -> str:
    """The recording as one self-contained HTML page, its animation controls shown."""
    page = meshcat.StaticHtml()
    head, sep, tail = page.rpartition("</body>")
    return head + _OPEN_CONTROLS + sep + tail if sep else page + _OPEN_CONTROLS


def portable_config(config: SimulationConfig) -> SimulationConfig:
    """The config to save: a part found in the current directory gets its absolute path,
    so that the saved file reruns from anywhere (the bundled blade stays project-relative)."""
    stl = Path(config.cell.part.stl)
    resolved = part_stl_path(config.cell.part)
    if stl.is_absolute() or resolved == PROJECT_ROOT / stl:
        return config
    saved = copy.deepcopy(config)
    saved.cell.part.stl = str(resolved.resolve())
    return saved


def start_meshcat(announce: bool):
    """A Meshcat server for the recording; its live URL said once, as what it is."""
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)  # Drake's own INFO line reads like the result
    try:
        meshcat = StartMeshcat()
    finally:
        drake_log.setLevel(level)
    if announce:
        print(
            f"live view while it runs: {meshcat.web_url()} (the replay is saved as replay.html)",
            file=sys.stderr,
        )
    return meshcat


def jsonable(value):
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


#: The nets' weights at a run's end (a later run starts from them: controller.initial_weights).
WEIGHTS = "weights.npz"

SUMMARY_LINES = (
    ("rmse_xyz_m", "path RMSE in contact", 1e3, "mm"),
    ("rmse_xyz_all_m", "path RMSE, whole run", 1e3, "mm"),
    ("force_mean_n", "mean contact force", 1.0, "N"),
    ("force_rmse_pct", "contact force RMSE", 1.0, "% of f_d"),
    ("force_peak_n", "peak contact force", 1.0, "N"),
    ("force_overshoot_pct", "contact force overshoot", 1.0, "% of f_d"),
    ("pre_course_peak_n", "peak force before the landing", 1.0, "N"),
    ("landing_overshoot_max_pct", "landing overshoot, largest", 1.0, "% of f_d"),
    ("landing_settling_s", "first landing's settling (±5 % f_d)", 1.0, "s"),
    ("sensor_force_mean_n", "mean F/T normal force", 1.0, "N"),
    ("sensor_force_rmse_pct", "F/T force RMSE", 1.0, "% of f_d"),
    ("phi_rms_deg", "tool angle |φ − 90°| RMS", 1.0, "°"),
    ("settling_time_s", "settling time", 1.0, "s"),
    ("torque_saturation_steps", "saturated steps", 1.0, ""),
    ("contact_losses", "contact losses", 1.0, ""),
    ("realtime_factor", "realtime factor", 1.0, ""),
)


def format_summary(summary: dict) -> str:
    label = summary.get("preset") or (
        f"Scenario {summary.get('scenario')} test {summary.get('test')}, "
        f"{summary.get('controller')}"
    )
    lines = [f"{label}: {summary.get('sim_time_s', 0):.4g} s simulated"]
    for line in summary.get("overrides", []):
        lines.append(f"  override: {line}")
    aliases = summary.get("course_aliases", {})
    if summary.get("courses"):
        named = [f"{c} ({aliases[c]})" if c in aliases else c for c in summary["courses"]]
        lines.append(f"  courses planned: {', '.join(named)}")
    part = summary.get("part")
    if part:
        how = "searched (--placement auto)" if part.get("placement") == "auto" else "as configured"
        lines.append(
            f"  part: {Path(part['stl']).name} at p_WP {np.round(part['p_WP'], 4).tolist()} m, "
            f"yaw {part['rpy_WP_deg'][2]:g}°, {how}"
        )
    if summary.get("commissioning"):
        lines += ["  " + line for line in commission_lines(summary["commissioning"])]
    for skipped in summary.get("skipped_courses", []):
        lines.append(f"  skipped: {skipped['message']}")
    if summary.get("motion_clearance"):
        least = min(summary["motion_clearance"], key=lambda r: r["clearance_m"])
        lines.append(
            f"  planned motion clear of the part by ≥ {least['clearance_m'] * 1e3:.1f} mm "
            f"({least['body']}, {least['phase'].lower()} of {least['course']})"
        )
    no_contact = summary.get("contact_phase_s", 1.0) == 0.0
    for key, label, scale, unit in SUMMARY_LINES:
        v = summary.get(key)
        if v is None:
            continue
        if isinstance(v, float) and not np.isfinite(v):
            if key == "settling_time_s":
                why = "not settled"
            else:
                why = "n/a: no contact" if no_contact else "n/a"
            lines.append(f"  {label:28s} {why:>10s}")
        else:
            lines.append(f"  {label:28s} {v * scale:10.4g} {unit}".rstrip())
    if uses_nn(summary.get("controller", "")):
        diverged = "yes" if summary.get("nn_diverged") else "no"
        lines.append(f"  {'NN diverged':28s} {diverged:>10s}")
    return "\n".join(lines)


class Progress:
    """The progress bar of a run on stderr (tqdm): simulated seconds against the run's end,
    and the realtime factor."""

    def __init__(self, total: float, enabled: bool):
        self.bar = tqdm(
            total=round(total, 3),
            unit="s sim",
            disable=not enabled,
            file=sys.stderr,
            bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}{postfix}]",
            # a log file (no terminal) gets a line every 30 s, a terminal a redraw
            mininterval=0.5 if sys.stderr.isatty() else 30.0,
        )
        self.t0, self.done = time.perf_counter(), 0.0

    def update(self, t: float) -> None:
        self.bar.update(round(t - self.done, 6))
        self.done = t
        wall = time.perf_counter() - self.t0
        self.bar.set_postfix_str(f"realtime factor {t / wall:4.2f}" if wall > 0 else "")

    def close(self) -> None:
        self.bar.close()


def write_run_folder(result, out: Path, keep_log=True, figures=True, meshcat=None) -> None:
    """Writes the run's log.npz (if `keep_log`), as_laid.npz (with ply.log_compaction),
    weights.npz (the nets' weights at the end, with nets), figures/ (if `figures`),
    replay.html (of
    `meshcat`'s recording, if given) and summary.json into `out`; records each in
    `result.files`."""
    log, summary, handles = result.log, result.summary, result.handles
    if keep_log:
        np.savez_compressed(out / "log.npz", **log)
        result.files["log"] = str(out / "log.npz")
    if "compaction" in log:  # ply.log_compaction: what the course laid (sim/as_laid.py)
        laid = write_as_laid(log, handles, out)
        if laid is not None:
            result.files["as_laid"] = str(laid)
    if result.final_weights:  # what a later run can start from (controller.initial_weights)
        np.savez(out / WEIGHTS, **result.final_weights)
        result.files["weights"] = str(out / WEIGHTS)
    if figures and len(log["t"]) > 1:
        result.files["figures"] = str(run_figures(log, handles, out / "figures"))
    if meshcat is not None and handles.visualizer is not None:
        html = out / "replay.html"
        html.write_text(replay_html(meshcat))
        result.files["replay"] = str(html)
    (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
    result.files["summary"] = str(out / "summary.json")


def _worst_pct(values) -> str:
    a = np.asarray(values, dtype=float)
    return f"{np.nanmax(a) * 100:.2g} %" if np.isfinite(a).any() else "n/a"


def commission_lines(report: dict) -> list[str]:
    """What commissioning found, for the terminal and the run's summary.txt."""
    e = report.get("errors", {})
    ident = report.get("identified", {})
    lines = [
        f"commissioning: {', '.join(report.get('steps', []))}; "
        f"{report.get('sim_time_s', 0.0):.1f} s simulated, "
        f"{report.get('wall_time_s', 0.0):.0f} s wall"
    ]
    if "tool_load" in report:
        com_mm = np.round(np.asarray(ident["p_SToolcm"]) * 1e3, 2).tolist()
        offset = np.round(ident["ft_force_offset"], 3).tolist()
        lines.append(
            f"  tool {ident['tool_mass']:.4f} kg, COM {com_mm} mm in S, F/T offset {offset} N "
            f"(condition number {report['tool_load']['condition_number']:.3g}); error: mass "
            f"{e['tool_mass_kg'] * 1e3:+.2f} g, COM {e['tool_com_m'] * 1e3:.3f} mm, "
            f"offset {e['ft_force_offset_n']:.4f} N"
        )
    if "part_registration" in report:
        reg = report["part_registration"]
        p = np.round(np.asarray(reg["p_WP"]) * 1e3, 3).tolist()
        rpy = np.round(reg["rpy_WP_deg"], 4).tolist()
        line = (
            f"  part at p_WP {p} mm, rpy {rpy}° from {len(reg['touches'])} touches (fit RMS "
            f"{reg['residual_rms_m'] * 1e6:.1f} µm)"
        )
        if "part_course_point_m" in e:
            line += (
                f"; error: {e['part_course_point_m'] * 1e3:.3f} mm at the worst course point, "
                f"{e['part_rotation_deg']:.4f}°"
            )
        lines.append(line)
    if "joint_friction" in report:
        coulomb = np.round(ident["friction_coulomb"], 2).tolist()
        viscous = np.round(ident["friction_viscous"], 2).tolist()
        lines.append(
            f"  friction: Coulomb {coulomb} N·m, viscous {viscous} N·m·s/rad; worst error: "
            f"Coulomb {_worst_pct(e.get('friction_coulomb_rel', []))}, "
            f"viscous {_worst_pct(e.get('friction_viscous_rel', []))}"
        )
    return lines
