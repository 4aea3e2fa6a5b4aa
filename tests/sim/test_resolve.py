"""One rule for every run: the preset named by scenario and test supplies every field, a
config file overrides what it sets, flags override the file, --set overrides last; a
run's label is what it runs, and its differences from the preset are listed."""

import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from afp_drake.cli import main
from afp_drake.errors import AfpInputError
from afp_drake.sim.config import TEST_AMPLITUDE_N
from afp_drake.sim.config_io import save_config
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import load_config, resolve_config


def test_a_file_with_only_a_test_runs_that_test(write):
    r = resolve_config(config_file=write("t3.yaml", "scenario: {test: 3}\n"))
    assert (r.scenario, r.test) == ("II", 3)
    assert r.config.scenario.perturbation.amplitude == TEST_AMPLITUDE_N[3] == 5.0
    assert r.overrides == [] and "Test 3" in r.label


def test_a_file_naming_scenario_I_gets_scenario_I_start_and_courses(write):
    r = resolve_config(config_file=write("s1.yaml", "scenario: {name: I}\n"))
    reference = preset("I")
    assert r.config.scenario.courses == ["T1", "T2", "T3", "T4", "T5", "T6"]
    assert r.config.scenario.initial_offset == reference.scenario.initial_offset
    assert r.config.scenario.perturbation.amplitude == 0.0
    assert r.label.startswith("Scenario I ")


def test_scenario_flag_with_a_gains_file_is_that_scenario_with_those_gains(write):
    gains = write("gains.yaml", "controller:\n  pid:\n    kp: [80, 80, 40, 40, 40, 40]\n")
    r = resolve_config(scenario="I", config_file=gains)
    assert r.config.scenario.name == "I" and len(r.config.scenario.courses) == 6
    assert r.config.controller.pid.kp == [80.0, 80.0, 40.0, 40.0, 40.0, 40.0]
    assert r.config.controller.pid.ki == preset("I").controller.pid.ki  # the rest: preset's
    assert r.overrides == [f"controller.pid.kp = {r.config.controller.pid.kp} ({gains})"]


def test_scenario_I_has_no_test_3():
    with pytest.raises(AfpInputError, match="Scenario I has one test"):
        resolve_config(scenario="I", test=3)


def test_the_same_default_on_every_path(write):
    plain = resolve_config().config
    gains_only = resolve_config(config_file=write("g.yaml", "controller: {f_d: 10.0}\n")).config
    assert plain == gains_only == preset() == load_config(write("g2.yaml", "log_period: 0.001\n"))
    assert (plain.scenario.name, plain.scenario.test) == ("II", 3)


def test_set_overrides_a_vector_and_a_scalar_last(write):
    f = write("f.yaml", "controller: {f_d: 11.0}\n")
    r = resolve_config(
        config_file=f,
        flags={"scenario.duration": 2.0},
        sets=["controller.f_d=12", "controller.pid.kd=[20, 20, 20, 20, 20, 20]"],
    )
    assert r.config.controller.f_d == 12.0
    assert r.config.controller.pid.kd == [20.0] * 6
    assert r.config.scenario.duration == 2.0
    assert "controller.f_d = 12.0 (--set)" in r.overrides
    assert "scenario.duration = 2.0 (--duration)" in r.overrides


@pytest.mark.parametrize(
    "item, message",
    [
        ("controller.pidx=1", "'pidx' is not a field of controller; valid: type"),
        ("controller.f_d=ten", "controller.f_d = 'ten' must be a number"),
        ("controller.pid.kp=[1, 2]", "controller.pid.kp = .* must be 6 values"),
        ("controller.f_d", "write dotted.key=VALUE"),
        ("controller.pid.kp.x=1", "controller.pid.kp has no fields"),
    ],
)
def test_a_bad_set_names_the_key(item, message):
    with pytest.raises(AfpInputError, match=message):
        resolve_config(sets=[item])


def test_a_vector_size_error_of_a_file_names_the_file(write):
    bad = write("bad.yaml", "controller:\n  pid:\n    kp: [1, 2, 3]\n")
    with pytest.raises(AfpInputError, match=r"bad\.yaml: controller\.pid\.kp"):
        resolve_config(config_file=bad)


def test_a_conflict_is_reported_not_hidden(write):
    f = write("c.yaml", "scenario: {test: 1, perturbation: {amplitude: 2.0}}\n")
    r = resolve_config(test=3, config_file=f)
    assert r.test == 3
    assert any("--test 3 overrides" in c for c in r.conflicts)
    assert any("perturbation is 2 N, not Test 3's 5 N" in c for c in r.conflicts)
    assert any(o.startswith("scenario.perturbation.amplitude = 2.0") for o in r.overrides)


def test_a_saved_config_reruns_exactly(tmp_path, write):
    r = resolve_config(scenario="I", controller="pid", sets=["controller.f_d=9"])
    save_config(r.config, tmp_path / "config.yaml")
    again = resolve_config(config_file=tmp_path / "config.yaml")
    assert again.config == r.config and again.label == r.label


def test_cli_prints_the_preset_and_the_overrides(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "afp_drake", "simulate", "--scenario", "I", "--duration", "0.3"]
    cmd += ["--allow-empty"]  # 0.3 s: no contact yet, which is not what this test is about
    cmd += ["--set", "controller.f_d=9", "--no-replay", "--quiet", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Scenario I (T1–T6, no perturbation), pid-nn" in done.stdout
    assert "override: controller.f_d = 9.0 (--set)" in done.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["preset"].startswith("Scenario I") and summary["controller"] == "pid-nn"
    assert "controller.f_d = 9.0 (--set)" in summary["overrides"]
    saved = (out / "config.yaml").read_text()
    assert (
        saved.startswith("# preset: Scenario I")
        and load_config(out / "config.yaml").controller.f_d == 9.0
    )


def test_a_plain_simulator_starts_at_the_runs_initial_state_and_reaches_contact():
    from afp_drake.sim.diagram import build_afp_diagram

    diagram, handles = build_afp_diagram(preset("I", controller="pid-nn"))
    simulator = Simulator(diagram)  # no set_initial_state: the default context is the start
    context = simulator.get_context()
    plant = handles.cell.plant
    np.testing.assert_array_equal(
        plant.GetPositions(plant.GetMyContextFromRoot(context)), handles.q0
    )
    simulator.AdvanceTo(3.0)
    in_contact = handles.loggers["in_contact"].FindLog(context).data()[0]
    assert in_contact.max() > 0.5, "no contact within 3 s"


def test_config_show_is_the_resolved_config_with_every_field_commented(write):
    from pydrake.common.yaml import yaml_load_typed

    from afp_drake.sim.config import SimulationConfig
    from afp_drake.sim.schema import undocumented

    assert undocumented(SimulationConfig) == []
    gains = write("gains.yaml", "controller: {f_d: 11.0}\n")
    cmd = [sys.executable, "-m", "afp_drake", "config", "show", "--scenario", "I"]
    cmd += ["--config", str(gains), "--set", "controller.pid.kd=[20, 20, 20, 20, 20, 20]"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)
    text = done.stdout
    assert text.startswith("# preset: Scenario I")
    shown = yaml_load_typed(schema=SimulationConfig, data=text)
    expected = resolve_config(
        scenario="I", config_file=gains, sets=["controller.pid.kd=[20, 20, 20, 20, 20, 20]"]
    ).config
    assert shown == expected
    fields = [ln for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    for i, line in enumerate(text.splitlines()):
        if line in fields and not line.rstrip().endswith(":"):  # a value: a comment above it
            assert text.splitlines()[i - 1].strip().startswith("#"), line
    assert "f_d: 11.0  # changed" in text and "(default: 10.0)" in text


def test_a_number_for_a_list_of_numbers_sets_every_entry():
    r = resolve_config(sets=["controller.pid.ki=50", "controller.force_pi.kp=2"])
    assert r.config.controller.pid.ki == [50.0] * 6
    assert r.config.controller.force_pi.kp == [2.0]


@pytest.mark.parametrize("item", ["scenario.test=1", "controller.type=pid", "scenario.name=I"])
def test_set_cannot_relabel_the_preset(item):
    with pytest.raises(AfpInputError, match="names the preset"):
        resolve_config(sets=[item])


@pytest.mark.parametrize("value, message", [('"two"', "must be a number"), ("2.7", "integer")])
def test_a_wrongly_typed_test_in_a_file_is_one_clear_line(write, value, message):
    with pytest.raises(AfpInputError, match=f"scenario.test = .*{message}"):
        resolve_config(config_file=write("t.yaml", f"scenario:\n  test: {value}\n"))


def test_scenario_flag_over_a_saved_scenario_II_config_takes_scenario_I_and_says_so(tmp_path):
    save_config(resolve_config(scenario="II", test=3).config, tmp_path / "ii.yaml")
    r = resolve_config(scenario="I", config_file=tmp_path / "ii.yaml")
    assert (r.scenario, r.test) == ("I", 1)
    assert any("--scenario I overrides" in c for c in r.conflicts)
    assert any("scenario.courses" in o for o in r.overrides)  # the file's T1 only, listed


@pytest.mark.parametrize(
    "controller, nn",
    [("pid", False), ("pid-nn", True), ("pid-tuned", False), ("pid-tuned-nn", True)],
)
def test_each_controller_preset_builds_what_it_names(controller, nn):
    from afp_drake.controllers.config import TUNED_PID_GAINS
    from afp_drake.sim.diagram import build_afp_diagram

    config = preset("II", 3, controller)
    tuned = controller.startswith("pid-tuned")
    expected_kp = TUNED_PID_GAINS["kp"] if tuned else [70.0, 70.0, 40.0, 40.0, 40.0, 40.0]
    assert config.controller.pid.kp == expected_kp
    assert config.controller.pid.ki == (TUNED_PID_GAINS["ki"] if tuned else [0.5] * 6)
    # the force PI and the NN settings are the paper preset's in every variant
    assert config.controller.force_pi == preset("II", 3, "pid").controller.force_pi
    diagram, handles = build_afp_diagram(config)
    names = {s.get_name() for s in diagram.GetSystems()}
    assert ({"nn_position", "nn_force"} <= names) is nn
    assert bool({"nn_position", "nn_force"} & names) is nn  # both or neither
    # the gains the diagram runs with are the preset's
    pid = handles.systems["joint_pid"]
    context = pid.GetMyContextFromRoot(diagram.CreateDefaultContext())
    np.testing.assert_array_equal(pid._params(context).kp, expected_kp)
    r = resolve_config(controller=controller)
    assert r.config.controller.type == controller and r.label.endswith(controller)


def test_a_blade_course_named_like_a_paper_label_is_told_apart(tmp_path, capsys):
    """T03 is the bundled blade's third course, the paper's T3 is T24: a note says so, and
    Scenario II's start, unreachable from T03, names the course, the offset and the fix."""
    resolved = resolve_config("I", None, None, None, {"scenario.courses": ["T03", "T1"]})
    assert resolved.conflicts == [
        "scenario.courses: T03 is the bundled blade's course T03, not the paper's T3 (which "
        "is T24); write T3 for the paper's"
    ]
    assert resolve_config("I", None, None, None, {"scenario.courses": ["T3"]}).conflicts == []
    code = main(["simulate", "--scenario", "II", "--courses", "T03", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert "course T03" in err and "scenario.initial_offset = [0.0, -0.1, 0.134357] m" in err
    assert "not the paper's T3 (which is T24)" in err and "scenario.approach=planned" in err


def test_the_real_cell_sets_every_disturbance_and_commissioning_and_set_still_wins():
    from afp_drake.sim.presets import CELLS, REAL_CELL_DISTURBANCES, cell_fields

    resolved = resolve_config("II", 3, "pid-nn", None, {}, ("cell.payload.mass=0.2",), cell="real")
    c = resolved.config
    assert c.commission.enabled
    assert c.cell.joint_friction.coulomb == [7.1, 5.1, 6.8, 6.9, 2.1, 2.3]
    assert c.ft_sensor.noise_force_std == 0.05 and c.scenario.tow_tension.tension == 4.0
    assert c.cell.part.pose_error.dp_W == [0.002, -0.002, 0.001]
    assert c.cell.payload.mass == 0.2  # --set overrides the cell
    assert "cell.joint_friction.coulomb = [7.1, 5.1, 6.8, 6.9, 2.1, 2.3] (--cell real)" in (
        resolved.overrides
    )
    assert set(REAL_CELL_DISTURBANCES) == {
        "ft_noise",
        "ft_bias",
        "part_pose",
        "payload",
        "joint_friction",
        "tow_tension",
    }
    ideal = resolve_config("II", 3, "pid-nn", None, {}, ()).config
    assert ideal == resolve_config("II", 3, "pid-nn", None, {}, (), cell="ideal").config
    assert not ideal.commission.enabled and CELLS["ideal"] == {}
    with pytest.raises(AfpInputError, match="^--cell 'lab' is unknown; use one of ideal, real$"):
        cell_fields("lab")
