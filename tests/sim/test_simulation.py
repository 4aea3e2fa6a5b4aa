"""The AFP diagram closed loop: short runs in the quick suite, the paper's full
scenarios marked slow (`make test-slow`)."""

import json

import numpy as np
import pytest

from afp_drake import PROJECT_ROOT
from afp_drake.cell.config import part_stl_path
from afp_drake.cli import main
from afp_drake.errors import AfpInputError
from afp_drake.planning.task_frame import TASK_FRAME_SLICES, on_course
from afp_drake.sim.config import validate_config
from afp_drake.sim.config_io import save_config
from afp_drake.sim.outputs import format_summary
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import load_config
from afp_drake.sim.simulation import run_simulation


def short_scenario(controller: str, duration: float, amplitude: float = 0.0):
    """Scenario I's start (4.357 mm above T1's start), T1 only, for `duration` s."""
    config = preset("I", 1, controller)
    config.scenario.courses = ["T1"]
    config.scenario.duration = duration
    config.scenario.perturbation.amplitude = amplitude
    config.scenario.perturbation.t_on = 0.5
    return config


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("short")
    return run_simulation(short_scenario("pid-nn", 4.0), out, progress=False), out


def test_closed_loop_reaches_contact_and_force_converges_to_f_d(short_run):
    result, _ = short_run
    s, log = result.summary, result.log
    assert s["completed"] and s["log_finite"] and not s["nn_diverged"]
    assert s["first_contact_s"] < 2.5, "the roller touches the blade (4.4 mm below) soon"
    t, f = log["t"], log["normal_force"][:, 0]
    late = f[t > 3.5]
    early = f[(t > s["first_contact_s"]) & (t < s["first_contact_s"] + 0.5)]
    assert abs(late.mean() - 10.0) < 1.0, f"normal force settles near f_d: {late.mean():.2f} N"
    assert abs(late.mean() - 10.0) < abs(early.mean() - 10.0), "and converges towards it"
    assert late.std() < 0.5


def test_run_writes_its_files_and_a_rerunnable_config(short_run):
    result, out = short_run
    for name in ("config.yaml", "log.npz", "summary.json"):
        assert (out / name).exists()
    assert (out / "figures" / "phi_force.png").exists()
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "rmse_xyz_m",
        "rmse_axis_m",
        "rmse_xyz_all_m",
        "force_rmse_n",
        "force_rmse_pct",
        "force_mean_n",
        "phi_rms_deg",
        "settling_time_s",
        "torque_saturation_steps",
        "contact_losses",
        "nn_diverged",
        "sim_time_s",
        "wall_time_s",
        "realtime_factor",
    ):
        assert key in summary, key
    assert len(summary["rmse_axis_m"]) == 3
    reloaded = load_config(out / "config.yaml")
    assert reloaded == short_scenario("pid-nn", 4.0)


@pytest.fixture(scope="module")
def perturbed(tmp_path_factory):
    """Scenario I's start on T1 with Test 3's 5 N disturbance from 0.5 s, 6 s: PID, and
    PID+NN with the disturbance on the arm side of the sensor (the default); and PID+NN
    with a 10 N one beyond the sensor (its normal component then averages ~2 N over the
    steady window, where 1 − sin(0.2 t) is small)."""
    runs = {}
    for name, controller, site, amplitude in (
        ("pid", "pid", "arm", 5.0),
        ("pid-nn", "pid-nn", "arm", 5.0),
        ("pid-nn head", "pid-nn", "head", 10.0),
    ):
        config = short_scenario(controller, 6.0, amplitude=amplitude)
        config.scenario.perturbation.site = site
        # The paper's blocks: what the NN compensators add to the PID/PI (the disturbance
        # observer cancels most of this disturbance for both; the dynamics feed-forward
        # takes the reference's own dynamics off both).
        config.controller.disturbance_observer = False
        config.controller.dynamics_feedforward = False
        out = tmp_path_factory.mktemp(name.replace(" ", "_"))
        runs[name] = run_simulation(config, out, progress=False, figures=False)
    return runs


def test_pid_nn_beats_pid_on_a_short_perturbed_segment(perturbed):
    """Judged in contact, where the tow is laid: the path at the patch and the force on
    the part (ContactResults), both clearly lower with the online NN compensation."""
    pid, nn = perturbed["pid"].summary, perturbed["pid-nn"].summary
    for s in (pid, nn):
        assert s["log_finite"] and s["contact_phase_s"] > 2.0, "both lay tow for 2 s or more"
    assert nn["rmse_xyz_m"] < 0.5 * pid["rmse_xyz_m"], (nn["rmse_xyz_m"], pid["rmse_xyz_m"])
    assert nn["force_rmse_pct"] < 0.7 * pid["force_rmse_pct"]
    assert nn["contact_losses"] == 0


def _steady(log, t0=3.0):
    """The samples of steady contact after t0 (contact patch present)."""
    return (log["t"] > t0) & (log["contact_area"][:, 0] > 0)


def test_with_the_disturbance_on_the_arm_side_the_sensor_reads_the_contact_force(perturbed):
    log = perturbed["pid-nn"].log
    k = _steady(log)
    contact = log["contact_normal_force"][k, 0]  # from ContactResults
    sensor = log["normal_force"][k, 0]
    assert abs(sensor.mean() - contact.mean()) < 0.2
    assert abs(contact.mean() - 10.0) < 0.5, "and the part feels f_d"


def test_beyond_the_sensor_the_disturbance_separates_the_two(perturbed):
    """site: head, the sensor reads contact + disturbance: their difference is the
    disturbance's component along the normal, and the part no longer feels f_d."""
    log = perturbed["pid-nn head"].log
    k = _steady(log)
    normal = log["task_frame"][k][:, TASK_FRAME_SLICES["normal_W"]]
    f_pert_n = np.sum(log["f_pert_W"][k] * normal, axis=1)
    gap = log["normal_force"][k, 0] - log["contact_normal_force"][k, 0]
    assert abs(f_pert_n.mean()) > 1.5, "the disturbance has a normal component worth testing"
    assert abs(gap.mean() - f_pert_n.mean()) < 0.2
    assert abs(log["contact_normal_force"][k, 0].mean() - 10.0) > 1.5


def test_the_summarys_force_figures_are_the_logged_contact_force(perturbed):
    result = perturbed["pid-nn"]
    s, log = result.summary, result.log
    # The contact phase by hand: from the first physical contact on the course to the
    # course's end (on_course from the reference's phase).
    phase_id = log["task_frame"][:, TASK_FRAME_SLICES["phase"]][:, 0]
    on = on_course(phase_id)
    touching = log["contact_area"][:, 0] > 0
    first = np.flatnonzero(on & touching)[0]
    window = np.zeros(len(on), dtype=bool)
    window[first : np.flatnonzero(on)[-1] + 1] = True
    window &= on
    f = log["contact_normal_force"][window, 0]
    f_d = result.handles.config.controller.f_d
    assert s["force_mean_n"] == pytest.approx(f.mean(), rel=1e-9)
    assert s["force_rmse_n"] == pytest.approx(np.sqrt(np.mean((f - f_d) ** 2)), rel=1e-9)
    assert s["force_rmse_pct"] == pytest.approx(100 * s["force_rmse_n"] / f_d, rel=1e-12)
    sensor = log["normal_force"][window, 0]
    assert s["sensor_force_mean_n"] == pytest.approx(sensor.mean(), rel=1e-9)


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda c: setattr(c.controller.pid, "kp", [70.0] * 5), "controller.pid.kp"),
        (lambda c: setattr(c.controller.pid, "kd", [-30.0] * 6), "controller.pid.kd"),
        (lambda c: setattr(c.controller, "type", "mpc"), "controller.type"),
        (lambda c: setattr(c.scenario, "name", "III"), "scenario.name"),
        (lambda c: setattr(c.cell.part, "stl", "/nope/blade.stl"), "cell.part.stl"),
        (
            lambda c: setattr(c.controller.nn_position, "output_gain", [1.0] * 7),
            "controller.nn_position.output_gain",
        ),
        (lambda c: setattr(c.scenario, "courses", ["T9"]), "scenario.courses"),
    ],
)
def test_bad_configuration_fails_before_the_simulation_with_one_message(change, field):
    config = preset("II", 1, "pid-nn")
    change(config)
    with pytest.raises(AfpInputError, match=field.replace(".", r"\.")):
        validate_config(config)


def test_cli_bad_config_exits_non_zero_with_one_line(tmp_path, capsys):
    config = preset("II", 1, "pid")
    config.controller.force_pi.ki = [-0.2]
    path = tmp_path / "bad.yaml"
    save_config(config, path)
    code = main(["simulate", "--config", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "controller.force_pi.ki" in err[0]
    assert not (tmp_path / "out" / "log.npz").exists()


def test_cli_unknown_scenario_is_rejected_in_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--scenario", "IV"])
    assert e.value.code != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scenario" in err[0] and "'II'" in err[0], err


@pytest.mark.parametrize(
    "text, expected",
    [
        ("controller: {f_d: ten}\n", "controller.f_d = 'ten' must be a number"),
        ("", "empty config file"),
        ("controller: {f_d: [1, 2\n", "not valid YAML"),
        ("scenario: {test: 2.5}\n", "scenario.test = 2.5 must be an integer"),
        ("controller: {pid: {kp: [70, a]}}\n", "controller.pid.kp"),
        ("controller: 3\n", "controller must be a mapping"),
        ("- 1\n- 2\n", "top level must be a mapping"),
        ("scenario: {courses: T1}\n", "scenario.courses = 'T1' must be a list of names"),
        ("controler: {f_d: 12}\n", "controler is not a field of the top level (did you mean"),
        ("controller: {fd: 12}\n", "controller.fd is not a field of controller (did you mean"),
    ],
)
def test_cli_malformed_config_file_is_named_in_one_line(tmp_path, capsys, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code = main(["simulate", "--config", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and expected in err[0] and str(path) in err[0], err


@pytest.mark.parametrize("duration", ["-1", "inf", "nan", "1e9"])
def test_cli_bad_duration_fails_at_once(tmp_path, capsys, duration):
    # 1e9 s used to plan millions of passes before anything was said (memory grew, no end).
    code = main(["simulate", "--duration", duration, "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "duration" in err[0], err
    assert not (tmp_path / "o").exists()


def test_cli_output_that_cannot_be_written_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    code = main(["simulate", "--out", str(blocker), "--quiet", "--no-replay"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and str(blocker) in err[0], err


def test_relative_part_path_is_found_from_the_current_directory(tmp_path, monkeypatch):
    config = preset("II", 1, "pid")
    bundled = part_stl_path(config.cell.part)
    (tmp_path / "my_part.stl").write_bytes(bundled.read_bytes())
    # A file of the same relative path as the bundled blade does not shadow it.
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "blade_section.stl").write_text("solid shadow\nendsolid shadow\n")
    monkeypatch.chdir(tmp_path)
    assert part_stl_path(config.cell.part) == bundled
    config.cell.part.stl = "my_part.stl"
    assert part_stl_path(config.cell.part) == tmp_path / "my_part.stl"
    validate_config(config)
    config.cell.part.stl = "missing.stl"
    with pytest.raises(AfpInputError, match="and the current directory"):
        validate_config(config)


def test_numbers_written_as_yaml_1_1_text_still_load(tmp_path):
    # PyYAML reads 1e-3 as text; Drake's loader reads it as a number, and so must we.
    path = tmp_path / "ok.yaml"
    path.write_text("log_period: 1e-3\ncontroller: {f_d: 1e1, contact_dwell: 10.0}\n")
    config = load_config(path)
    assert config.log_period == 1e-3 and config.controller.f_d == 10.0
    assert config.controller.contact_dwell == 10


def test_binary_config_file_is_one_line(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_bytes(bytes(range(128, 256)))
    code = main(["simulate", "--config", str(path), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "not a text file" in err[0], err


def test_summary_without_contact_says_so_instead_of_nan():
    summary = {
        "rmse_xyz_m": float("nan"),
        "force_rmse_pct": float("nan"),
        "settling_time_s": float("nan"),
        "contact_phase_s": 0.0,
        "nn_diverged": False,
    }
    text = format_summary(summary)
    assert "nan" not in text and "no contact" in text and "not settled" in text, text


# ---- the paper's experiments: its bars (slow, `make test-slow`) --------------


@pytest.fixture(scope="module")
def scenario_ii(tmp_path_factory):
    out = tmp_path_factory.mktemp("scenario_ii")
    runs = {}
    for test in (1, 2, 3):
        for controller in ("pid", "pid-nn"):
            runs[test, controller] = run_simulation(
                preset("II", test, controller),
                out / f"t{test}_{controller}",
                progress=False,
                figures=False,
            ).summary
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("test", [1, 2, 3])
def test_scenario_ii_pid_nn_force_orientation_and_soundness(scenario_ii, test):
    s = scenario_ii[test, "pid-nn"]
    assert s["log_finite"] and not s["nn_diverged"]
    assert s["force_rmse_pct"] <= 5.0  # the contact force (ContactResults), docs/design.md §2
    assert s["phi_rms_deg"] <= 1.0
    assert s["contact_losses"] == 0
    assert s["force_peak_n"] <= 13.0  # 1.3 f_d after the landing, lift-off included
    assert s["force_overshoot_pct"] <= 30.0


@pytest.mark.slow
def test_scenario_ii_test3_pid_nn_within_10_percent_of_pid(scenario_ii):
    ratio = scenario_ii[3, "pid-nn"]["rmse_xyz_m"] / scenario_ii[3, "pid"]["rmse_xyz_m"]
    assert ratio <= 0.10


@pytest.mark.slow
def test_scenario_ii_test1_pid_nn_rmse_one_pass(scenario_ii):
    assert scenario_ii[1, "pid-nn"]["rmse_xyz_m"] <= 0.26e-3


@pytest.mark.slow
def test_scenario_ii_test1_pid_nn_rmse_over_the_papers_200_s(tmp_path):
    config = preset("II", 1, "pid-nn")
    config.scenario.duration = 200.0
    s = run_simulation(config, tmp_path, progress=False, figures=False).summary
    assert s["rmse_xyz_m"] <= 0.26e-3
    assert s["force_rmse_pct"] <= 5.0


@pytest.mark.slow
def test_scenario_i_each_course(tmp_path):
    s = run_simulation(preset("I", 1, "pid-nn"), tmp_path, progress=False, figures=False).summary
    courses = s["per_course"]
    assert [c["course"] for c in courses] == ["T36", "T30", "T24", "T18", "T12", "T06"]
    assert [c["alias"] for c in courses] == ["T1", "T2", "T3", "T4", "T5", "T6"]
    for c in courses:
        assert c["contact"], c
        assert c["rmse_xyz_m"] <= 0.5e-3, c
        assert c["force_rmse_pct"] <= 5.0, c
        assert c["force_peak_n"] <= 13.0, c


def test_contact_force_from_contact_results_is_logged_beside_the_sensor(short_run):
    result, _ = short_run
    s, log = result.summary, result.log
    t = log["t"]
    f_c = log["contact_normal_force"][:, 0]
    f_s = log["normal_force"][:, 0]
    late = t > 3.5
    # No disturbance: the sensor (tool weight and inertia removed) reads the contact force.
    assert abs(f_c[late].mean() - 10.0) < 1.0
    assert abs(f_c[late].mean() - f_s[late].mean()) < 0.05
    # The part pushes the roller out of the part (along +n), and nothing in free air.
    assert (log["contact_force_W"][late] @ [0.0, 0.0, 1.0] > 0).all()
    assert (f_c[log["contact_area"][:, 0] == 0] == 0).all()
    for key in ("force_peak_n", "sensor_force_rmse_pct", "sensor_force_mean_n"):
        assert key in s and s[key] == s[key], key


def test_perturbation_site_is_the_arm_side_of_the_sensor_by_default():
    from pydrake.systems.framework import DiagramBuilder

    from afp_drake.cell.plant import add_afp_cell
    from afp_drake.sim.diagram import perturbation_site

    config = preset("II", 3, "pid-nn")
    assert config.scenario.perturbation.site == "arm"
    cell = add_afp_cell(DiagramBuilder(), config.cell)
    body, p = perturbation_site(cell, "arm")
    assert body.index() == cell.ft_weld.parent_body().index()
    assert body.name() == "ft_sensor"
    plant = cell.plant
    context = plant.CreateDefaultContext()
    X_WB = plant.EvalBodyPoseInWorld(context, body)
    X_WC = plant.CalcRelativeTransform(context, plant.world_frame(), cell.contact_frame)
    assert np.allclose(X_WB @ p, X_WC.translation(), atol=1e-12)  # C, fixed in that body
    head, p_h = perturbation_site(cell, "head")
    assert head.name() == "afp_head"
    assert np.allclose(plant.EvalBodyPoseInWorld(context, head) @ p_h, X_WC.translation())
    config.scenario.perturbation.site = "roller"
    with pytest.raises(AfpInputError, match="perturbation.site"):
        validate_config(config)


def test_docs_outputs_name_every_log_key_summary_field_and_figure(short_run):

    result, out = short_run
    readme = (PROJECT_ROOT / "docs" / "outputs.md").read_text()
    outputs = readme.split("## Outputs", 1)[1].split("\n## ", 1)[0]
    for key in result.log:
        assert f"`{key}`" in outputs, f"log key {key} is not in docs/outputs.md"
    for key in result.summary:
        assert f"`{key}`" in outputs, f"summary field {key} is not in docs/outputs.md"
    for key in result.summary["per_course"][0]:
        assert f"`{key}`" in outputs, f"per-course field {key}"
    for png in (out / "figures").glob("*.png"):
        assert f"`{png.name}`" in outputs, f"figure {png.name}"
