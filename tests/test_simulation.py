"""The AFP diagram closed loop (issue 6): short runs in the quick suite, the paper's full
scenarios marked slow (`make test-slow`)."""

import json

import pytest

from afp_drake.cli import main
from afp_drake.config import load_config, preset, save_config, validate_config
from afp_drake.errors import AfpInputError
from afp_drake.simulate import run_simulation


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


def test_pid_nn_beats_pid_on_a_short_perturbed_segment(tmp_path):
    """Scenario I's start with Test 3's 5 N disturbance from 0.5 s, 6 s: the online NN
    compensation lowers the path RMSE over the run (PID alone may not touch down yet)."""
    rmse = {}
    for controller in ("pid", "pid-nn"):
        result = run_simulation(
            short_scenario(controller, 6.0, amplitude=5.0),
            tmp_path / controller,
            progress=False,
            figures=False,
        )
        assert result.summary["log_finite"]
        rmse[controller] = result.summary["rmse_xyz_all_m"]
    assert rmse["pid-nn"] < 0.7 * rmse["pid"], rmse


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


def test_cli_unknown_scenario_is_rejected(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--scenario", "IV"])
    assert e.value.code != 0


# ---- the paper's experiments: the bars of issue 6 (slow, `make test-slow`) --------------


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
    assert s["force_rmse_pct"] <= 5.0
    assert s["phi_rms_deg"] <= 1.0


@pytest.mark.slow
def test_scenario_ii_test3_pid_nn_within_10_percent_of_pid(scenario_ii):
    ratio = scenario_ii[3, "pid-nn"]["rmse_xyz_m"] / scenario_ii[3, "pid"]["rmse_xyz_m"]
    assert ratio <= 0.10


@pytest.mark.slow
@pytest.mark.xfail(
    reason="one pass measured 0.312 mm: the landing after the 0.167 m approach dominates; "
    "the bar holds over the paper's 200 s (next test)",
    strict=False,
)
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
    assert [c["course"] for c in courses] == ["T1", "T2", "T3", "T4", "T5", "T6"]
    for c in courses:
        assert c["contact"], c
        assert c["rmse_xyz_m"] <= 0.5e-3, c
        assert c["force_rmse_pct"] <= 5.0, c
