"""What one run hands to the user (sim/outputs.py): the summary's lines, commissioning's
lines, JSON without NaN, the saved config's part path, the replay page's controls, the
progress bar and the run folder's files."""

import io
import json
import math
import re
import threading
from types import SimpleNamespace

import numpy as np
import pytest

from afp_drake import PROJECT_ROOT
from afp_drake.sim import outputs as out
from afp_drake.sim.config import SimulationConfig


def _summary(**extra):
    return {
        "scenario": "II",
        "test": 3,
        "controller": "pid-nn",
        "sim_time_s": 12.5,
        "rmse_xyz_m": 8.7e-5,
        "force_mean_n": 9.98,
        "force_rmse_pct": 1.16,
        "settling_time_s": float("nan"),
        "torque_saturation_steps": 0,
        **extra,
    }


def test_the_summary_lines_scale_and_label_each_figure():
    lines = out.format_summary(_summary()).splitlines()
    assert lines == [
        "Scenario II test 3, pid-nn: 12.5 s simulated",
        f"  {'path RMSE in contact':28s} {0.087:10.4g} mm",
        f"  {'mean contact force':28s} {9.98:10.4g} N",
        f"  {'contact force RMSE':28s} {1.16:10.4g} % of f_d",
        f"  {'settling time':28s} {'not settled':>10s}",
        f"  {'saturated steps':28s} {0:10.4g}",
        f"  {'NN diverged':28s} {'no':>10s}",
    ]
    assert out.format_summary(_summary(nn_diverged=True)).endswith("yes")
    assert "NN diverged" not in out.format_summary(_summary(controller="pid-tuned"))


def test_a_figure_without_a_value_says_why():
    no_contact = out.format_summary(_summary(contact_phase_s=0.0, force_mean_n=float("nan")))
    assert f"  {'mean contact force':28s} {'n/a: no contact':>10s}" in no_contact.splitlines()
    some = out.format_summary(_summary(contact_phase_s=2.0, force_mean_n=float("nan")))
    assert f"  {'mean contact force':28s} {'n/a':>10s}" in some.splitlines()
    default = out.format_summary(_summary(force_mean_n=float("inf")))  # no phase given
    assert f"  {'mean contact force':28s} {'n/a':>10s}" in default.splitlines()
    missing = _summary()
    del missing["force_mean_n"]
    assert "mean contact force" not in out.format_summary(missing)


def test_the_summary_names_the_preset_overrides_courses_part_and_clearance():
    text = out.format_summary(
        _summary(
            preset="paper Scenario II",
            overrides=["controller.f_d=11", "cell.x=1"],
            courses=["T1", "T20"],
            course_aliases={"T1": "T24"},
            part={
                "stl": "/a/b/blade.stl",
                "p_WP": [0.512345, -0.1, 0.2],
                "rpy_WP_deg": [0, 0, 90],
                "placement": "auto",
            },
            skipped_courses=[{"message": "T5: unreachable"}],
            motion_clearance=[
                {"clearance_m": 0.012, "body": "link_6", "phase": "APPROACH", "course": "T1"},
                {"clearance_m": 0.0042, "body": "roller", "phase": "RETRACT", "course": "T20"},
            ],
        )
    ).splitlines()
    assert lines_between(text, 0, 7) == [
        "paper Scenario II: 12.5 s simulated",
        "  override: controller.f_d=11",
        "  override: cell.x=1",
        "  courses planned: T1 (T24), T20",
        "  part: blade.stl at p_WP [0.5123, -0.1, 0.2] m, yaw 90°, searched (--placement auto)",
        "  skipped: T5: unreachable",
        "  planned motion clear of the part by ≥ 4.2 mm (roller, retract of T20)",
    ]
    configured = out.format_summary(
        _summary(part={"stl": "p.stl", "p_WP": [0, 0, 0], "rpy_WP_deg": [0, 0, -12.5]})
    )
    assert "  part: p.stl at p_WP [0, 0, 0] m, yaw -12.5°, as configured" in configured
    assert "courses planned" not in out.format_summary(_summary(courses=[]))


def lines_between(lines, a, b):
    return lines[a:b]


REPORT = {
    "steps": ["tool_load", "part_registration", "joint_friction"],
    "sim_time_s": 31.44,
    "wall_time_s": 62.6,
    "tool_load": {"condition_number": 12.345},
    "part_registration": {
        "p_WP": [0.5, -0.1234567, 0.2],
        "rpy_WP_deg": [0.1, -0.23456, 90.0],
        "touches": [1, 2, 3, 4],
        "residual_rms_m": 2.34e-6,
    },
    "joint_friction": {},
    "identified": {
        "tool_mass": 1.23456,
        "p_SToolcm": [0.0, 0.001234, 0.0505],
        "ft_force_offset": [0.1234, -0.5, 1.0],
        "friction_coulomb": [4.123, 3.0, 2.0, 1.0, 0.5, 0.25],
        "friction_viscous": [1.111, 1.0, 1.0, 0.5, 0.5, 0.1],
    },
    "errors": {
        "tool_mass_kg": -0.00123,
        "tool_com_m": 0.000456,
        "ft_force_offset_n": 0.01234,
        "part_course_point_m": 0.0001234,
        "part_rotation_deg": 0.012345,
        "friction_coulomb_rel": [0.01, 0.05, float("nan")],
        "friction_viscous_rel": [float("nan")],
    },
}


def test_commissioning_lines():
    assert out.commission_lines(REPORT) == [
        "commissioning: tool_load, part_registration, joint_friction; 31.4 s simulated, 63 s wall",
        "  tool 1.2346 kg, COM [0.0, 1.23, 50.5] mm in S, F/T offset [0.123, -0.5, 1.0] N "
        "(condition number 12.3); error: mass -1.23 g, COM 0.456 mm, offset 0.0123 N",
        "  part at p_WP [500.0, -123.457, 200.0] mm, rpy [0.1, -0.2346, 90.0]° from 4 touches "
        "(fit RMS 2.3 µm); error: 0.123 mm at the worst course point, 0.0123°",
        "  friction: Coulomb [4.12, 3.0, 2.0, 1.0, 0.5, 0.25] N·m, viscous [1.11, 1.0, 1.0, "
        "0.5, 0.5, 0.1] N·m·s/rad; worst error: Coulomb 5 %, viscous n/a",
    ]
    bare = {"steps": [], "identified": {}, "errors": {}}
    assert out.commission_lines(bare) == ["commissioning: ; 0.0 s simulated, 0 s wall"]
    reg = dict(REPORT, steps=["part_registration"])
    del reg["tool_load"], reg["joint_friction"]
    reg["errors"] = {}
    (head, part) = out.commission_lines(reg)
    assert part.endswith("(fit RMS 2.3 µm)")
    summary = out.format_summary(_summary(commissioning=REPORT)).splitlines()
    assert summary[1] == "  " + out.commission_lines(REPORT)[0]
    assert summary[2] == "  " + out.commission_lines(REPORT)[1]


def test_worst_of_the_relative_errors():
    assert out._worst_pct([0.012, 0.5, 0.034]) == "50 %"  # relative errors, ≥ 0
    assert out._worst_pct([0.012, 0.034]) == "3.4 %"
    assert out._worst_pct([float("nan"), 0.2]) == "20 %"
    assert out._worst_pct([]) == "n/a"


def test_json_has_no_nan_and_no_numpy_types():
    value = {
        "a": np.float64(1.5),
        "b": [np.int64(3), float("nan"), (float("inf"), 2.0)],
        "c": {"d": np.bool_(True), "e": -float("inf")},
        "f": "text",
    }
    got = out.jsonable(value)
    assert got == {"a": 1.5, "b": [3, None, [None, 2.0]], "c": {"d": True, "e": None}, "f": "text"}
    assert type(got["a"]) is float and type(got["b"][0]) is int
    json.dumps(got, allow_nan=False)
    assert out.jsonable(2.5) == 2.5 and out.jsonable(math.nan) is None


def test_the_saved_config_names_a_part_so_that_it_reruns_from_anywhere(tmp_path, monkeypatch):
    bundled = SimulationConfig()
    assert out.portable_config(bundled) is bundled  # project-relative: as it is
    (tmp_path / "mine.stl").write_text("solid x\nendsolid x\n")
    monkeypatch.chdir(tmp_path)
    mine = SimulationConfig()
    mine.cell.part.stl = "mine.stl"
    saved = out.portable_config(mine)
    assert saved.cell.part.stl == str((tmp_path / "mine.stl").resolve())
    assert mine.cell.part.stl == "mine.stl"  # the run's own config is left alone
    absolute = SimulationConfig()
    absolute.cell.part.stl = str(tmp_path / "mine.stl")
    assert out.portable_config(absolute) is absolute
    assert (PROJECT_ROOT / SimulationConfig().cell.part.stl).exists()


def test_the_replay_page_opens_its_controls():
    page = out.replay_html(SimpleNamespace(StaticHtml=lambda: "<html><body>x</body></html>"))
    assert page.startswith("<html><body>x<script>")
    assert page.endswith("</script>\n</body></html>")
    assert "viewer.animator.folder.open()" in page
    bare = out.replay_html(SimpleNamespace(StaticHtml=lambda: "<p>x</p>"))
    assert bare.startswith("<p>x</p><script>") and bare.endswith("</script>\n")


@pytest.fixture
def no_monitor(monkeypatch):
    """tqdm without its monitor thread and with a lock of this process only: `make mutate`
    runs tests in forked processes, which would share tqdm's multiprocessing lock (one
    killed while holding it hangs the next) and inherit a thread that may hold it."""
    monkeypatch.setattr(out.tqdm, "monitor_interval", 0)
    monkeypatch.setattr(out.tqdm, "_lock", threading.RLock(), raising=False)


def test_the_progress_bar_counts_simulated_seconds_and_the_realtime_factor(monkeypatch, no_monitor):
    stream = io.StringIO()
    monkeypatch.setattr(out.sys, "stderr", stream)
    bar = out.Progress(10.0, enabled=True)
    assert bar.bar.total == 10.0 and not bar.bar.disable
    bar.update(2.5)
    bar.update(4.0)
    assert bar.bar.n == pytest.approx(4.0) and bar.done == 4.0
    assert "realtime factor" in bar.bar.postfix
    rate = float(bar.bar.postfix.split()[-1])
    assert rate > 0
    bar.close()
    assert "/10.0 s simulated" in stream.getvalue()
    quiet = out.Progress(3.0, enabled=False)
    assert quiet.bar.disable
    quiet.close()


def test_the_progress_bar_redraws_a_terminal_and_writes_a_log_file_sparsely(
    monkeypatch, no_monitor
):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(out.sys, "stderr", Tty())
    assert out.Progress(1.0, enabled=True).bar.mininterval == 0.5
    monkeypatch.setattr(out.sys, "stderr", io.StringIO())
    assert out.Progress(1.0, enabled=True).bar.mininterval == 30.0


def _result(log=None, weights=None):
    log = log if log is not None else {"t": np.array([0.0]), "q": np.zeros((1, 6))}
    return SimpleNamespace(
        log=log,
        summary={"force_mean_n": float("nan"), "x": np.float64(2.0)},
        handles=SimpleNamespace(visualizer=None),
        final_weights=weights or {},
        files={},
    )


def test_the_run_folder_holds_what_was_asked(tmp_path):
    r = _result(weights={"joint_nn": np.ones(3)})
    out.write_run_folder(r, tmp_path, keep_log=True, figures=True, meshcat=object())
    assert set(r.files) == {"log", "weights", "summary"}  # one sample: no figures
    assert json.loads((tmp_path / "summary.json").read_text()) == {"force_mean_n": None, "x": 2.0}
    with np.load(tmp_path / "log.npz") as z:
        np.testing.assert_array_equal(z["q"], np.zeros((1, 6)))
    with np.load(tmp_path / out.WEIGHTS) as z:
        np.testing.assert_array_equal(z["joint_nn"], np.ones(3))
    lean = _result()
    out.write_run_folder(lean, tmp_path / ".", keep_log=False, figures=False)
    assert set(lean.files) == {"summary"}
    assert (tmp_path / "summary.json").read_text().endswith("}\n")


def test_a_replay_is_written_when_the_run_had_a_visualizer(tmp_path):
    r = _result()
    r.handles.visualizer = object()
    meshcat = SimpleNamespace(StaticHtml=lambda: "<body></body>")
    out.write_run_folder(r, tmp_path, keep_log=False, figures=False, meshcat=meshcat)
    assert r.files["replay"] == str(tmp_path / "replay.html")
    assert "viewer.gui.open()" in (tmp_path / "replay.html").read_text()


def test_figures_and_the_as_laid_course_are_written_when_there_is_something(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(
        out, "run_figures", lambda log, handles, folder: calls.append(folder) or folder
    )
    laid = []
    monkeypatch.setattr(
        out, "write_as_laid", lambda log, handles, folder: laid.append(folder) or folder / "a"
    )
    two = {"t": np.array([0.0, 0.001]), "compaction": np.zeros((2, 3))}
    r = _result(log=two)
    out.write_run_folder(r, tmp_path, keep_log=False, figures=True)
    assert calls == [tmp_path / "figures"] and r.files["figures"] == str(tmp_path / "figures")
    assert laid == [tmp_path] and r.files["as_laid"] == str(tmp_path / "a")
    monkeypatch.setattr(out, "write_as_laid", lambda *a: None)  # nothing laid
    r = _result(log=two)
    out.write_run_folder(r, tmp_path, keep_log=False, figures=False)
    assert "as_laid" not in r.files and "figures" not in r.files


def test_meshcat_starts_quietly_and_says_its_url_once(capsys):
    import logging

    drake = logging.getLogger("drake")
    before = drake.level
    records = []

    class Keep(logging.Handler):
        def emit(self, record):
            records.append(record)

    keep = Keep()
    drake.addHandler(keep)
    try:
        meshcat = out.start_meshcat(announce=True)
    finally:
        drake.removeHandler(keep)
    assert [r.getMessage() for r in records if r.levelno < logging.WARNING] == []
    err = capsys.readouterr().err
    assert err.startswith(f"live view while it runs: {meshcat.web_url()} (the replay")
    assert drake.level == before
    out.start_meshcat(announce=False)
    assert capsys.readouterr().err == ""


def test_a_summary_without_its_optional_fields():
    text = out.format_summary({"scenario": "II", "test": 1, "courses": ["T1"]})
    assert text.splitlines() == ["Scenario II test 1, None: 0 s simulated", "  courses planned: T1"]
    assert out.format_summary({"preset": "p", "force_mean_n": float("nan")}).splitlines() == [
        "p: 0 s simulated",
        f"  {'mean contact force':28s} {'n/a':>10s}",  # no contact phase given: not "no contact"
    ]


def test_the_figures_are_scaled_to_their_units():
    report = dict(REPORT)
    report["part_registration"] = dict(REPORT["part_registration"], residual_rms_m=2.3499999e-6)
    report["errors"] = dict(REPORT["errors"], tool_mass_kg=-0.001235, tool_com_m=0.0004565)
    lines = out.commission_lines(report)
    assert "error: mass -1.23 g, COM 0.456 mm," in lines[1]
    assert "(fit RMS 2.3 µm)" in lines[2]
    clear = [{"clearance_m": 0.00425, "body": "roller", "phase": "APPROACH", "course": "T1"}]
    assert "clear of the part by ≥ 4.2 mm" in out.format_summary(_summary(motion_clearance=clear))


def test_commissioning_lines_without_their_optional_fields():
    assert out.commission_lines({}) == ["commissioning: ; 0.0 s simulated, 0 s wall"]
    friction = {
        "joint_friction": {},
        "identified": {"friction_coulomb": [1.0], "friction_viscous": [0.5]},
    }
    (_, line) = out.commission_lines(friction)
    assert line.endswith("worst error: Coulomb n/a, viscous n/a")
    friction["errors"] = {"friction_viscous_rel": [0.25]}
    assert out.commission_lines(friction)[1].endswith("Coulomb n/a, viscous 25 %")
    assert out._worst_pct([1, 2]) == "2e+02 %"  # integers too


def test_the_replay_controls_go_before_the_last_body_end():
    page = out.replay_html(SimpleNamespace(StaticHtml=lambda: "<body>a</body><body>b</body>"))
    assert page.startswith("<body>a</body><body>b<script>")


def test_the_progress_bar_line_and_its_rounding(monkeypatch, no_monitor):
    stream = io.StringIO()
    monkeypatch.setattr(out.sys, "stderr", stream)
    bar = out.Progress(10.00049, enabled=True)
    assert bar.bar.total == 10.0
    bar.update(0.1234567)
    assert bar.bar.n == 0.123457
    bar.update(2.3)
    bar.update(4.6)
    assert bar.bar.n == pytest.approx(4.6)
    bar.bar.refresh()
    line = stream.getvalue().replace("\r", "\n").strip().splitlines()[-1]
    assert re.fullmatch(
        r"\s*\d+%\|.*\| 4\.6/10\.0 s simulated \[00:0\d, realtime factor +[\d.]+\]", line
    ), line
    bar.close()


def test_a_zero_wall_time_gives_no_rate(monkeypatch, no_monitor):
    monkeypatch.setattr(out.sys, "stderr", io.StringIO())
    monkeypatch.setattr(out.time, "perf_counter", lambda: 5.0)
    bar = out.Progress(1.0, enabled=True)
    bar.update(0.5)
    assert bar.bar.postfix in ("", None)
    bar.close()


def test_the_run_folder_by_default_and_what_each_writer_gets(tmp_path, monkeypatch):
    got = []
    monkeypatch.setattr(
        out, "run_figures", lambda log, handles, folder: got.append((log, handles)) or folder
    )
    monkeypatch.setattr(
        out, "write_as_laid", lambda log, handles, folder: got.append((log, handles)) or None
    )
    two = {"t": np.array([0.0, 0.001]), "compaction": np.zeros((2, 3))}
    r = _result(log=two, weights={"w": np.zeros(2)})
    out.write_run_folder(r, tmp_path)
    assert got == [(two, r.handles), (two, r.handles)]
    assert r.files == {
        "log": str(tmp_path / "log.npz"),
        "weights": str(tmp_path / out.WEIGHTS),
        "figures": str(tmp_path / "figures"),
        "summary": str(tmp_path / "summary.json"),
    }
    assert (tmp_path / "summary.json").read_text() == '{\n  "force_mean_n": null,\n  "x": 2.0\n}\n'
