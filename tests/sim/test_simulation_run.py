"""One simulation as the library runs it (sim/simulation.py): a run from the start and
its continuation, reset, a gain changed in the Context and recorded, a failure part-way
keeping what was logged, the log assembled from the loggers, and the run folder."""

import json

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.sim import simulation as sm
from afp_drake.sim.log_signals import DIAGNOSTICS_EVERY
from afp_drake.sim.presets import preset
from afp_drake.sim.resolve import resolve_config


@pytest.fixture  # function scope: make mutate maps its mutants to each test that runs one
def sim():
    return sm.AfpSimulation(preset("II", 3, "pid-nn"))


def test_a_run_from_the_start_and_its_summary(sim):
    assert sim.end_time == sim.handles.trajectory.end_time and sim.build_time_s > 0
    r = sim.run(0.3)
    s = r.summary
    assert s["sim_time_s"] == pytest.approx(0.3) and s["completed"] and r.error is None
    assert (s["scenario"], s["test"], s["controller"]) == ("II", 3, "pid-nn")
    assert s["preset"] == "Scenario II Test 3 (5 N perturbation), pid-nn"
    assert s["overrides"] == []
    assert s["realtime_factor"] == pytest.approx(0.3 / s["wall_time_s"])
    assert 0 < s["cpu_time_s"] and s["build_time_s"] == sim.build_time_s
    assert s["courses"] == ["T36"] and s["course_aliases"] == {"T36": "T1"}
    assert s["initial_error_m"] == pytest.approx(0.167487, abs=2e-6)
    assert s["log_finite"] is True and "warnings" in s and "measured" in s
    t = r.log["t"]
    assert len(t) == 301 and t[0] == 0.0 and t[-1] == pytest.approx(0.3)
    for name, values in r.log.items():
        assert len(values) == len(t), name
    assert set(r.final_weights) == {"nn_position", "nn_force"}
    np.testing.assert_array_equal(
        r.final_weights["nn_position"], sim.system("nn_position").get_weights(sim.context)
    )
    assert r.handles is sim.handles


def test_a_run_goes_on_from_where_the_last_ended_and_reset_starts_again(sim):
    sim.run(0.2)
    second = sim.run(0.1)
    assert second.summary["sim_time_s"] == pytest.approx(0.3)
    assert second.log["t"][-1] == pytest.approx(0.3)  # the log holds the whole run
    plant = sim.handles.cell.plant
    pc = plant.GetMyContextFromRoot(sim.context)
    assert np.abs(plant.GetVelocities(pc)).max() > 1e-3  # moving
    sim.set_parameter("joint_pid", "kp", [90.0] * 6)
    sim.reset()
    assert sim.context.get_time() == 0.0
    np.testing.assert_array_equal(plant.GetPositions(pc), sim.handles.q0)
    np.testing.assert_array_equal(plant.GetVelocities(pc), np.zeros(6))
    assert sim.handles.loggers["tau"].FindLog(sim.context).num_samples() == 1  # at t = 0
    np.testing.assert_array_equal(sim.get_parameter("joint_pid", "kp"), [90.0] * 6)  # kept
    w0 = sim.system("nn_position").get_weights(sim.diagram.CreateDefaultContext())
    np.testing.assert_array_equal(sim.system("nn_position").get_weights(sim.context), w0)
    again = sim.run(0.1)
    assert again.summary["sim_time_s"] == pytest.approx(0.1)


def test_a_gain_set_in_the_context_is_checked_and_recorded(sim):
    sim.set_parameter("joint_pid", "kd", [20.0] * 6)
    assert sim.config.controller.pid.kd == [20.0] * 6 and sim.handles.config is sim.config
    sim.set_parameter("contact_state", "dwell", [3])
    assert sim.config.controller.contact_dwell == 3
    r = sim.run(0.05)
    assert (
        "controller.pid.kd = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0] (set_parameter)"
        in (r.summary["overrides"])
    )
    assert "controller.contact_dwell = 3 (set_parameter)" in r.summary["overrides"]
    with pytest.raises(AfpInputError) as e:
        sim.set_parameter("joint_pid", "kp", [-1.0] * 6)
    assert str(e.value).startswith("set_parameter('joint_pid', 'kp'): controller.pid.kp")
    np.testing.assert_array_equal(sim.get_parameter("joint_pid", "kp"), preset().controller.pid.kp)
    with pytest.raises(Exception, match="kp"):
        sim.set_parameter("joint_pid", "kq", [1.0] * 6)  # names the valid ones
    limits = sim.get_parameter("selection_mixer", "effort_limits") * 0.9
    sim.set_parameter("selection_mixer", "effort_limits", limits)  # not a config field
    np.testing.assert_allclose(sim.get_parameter("selection_mixer", "effort_limits"), limits)
    assert sim.run(0.01).summary["overrides"][-1].endswith("(set_parameter)")


def test_a_parameter_value_as_its_field_holds_it():
    assert sm._as_field_value("controller.f_d", [12.0]) == 12.0
    assert sm._as_field_value("controller.f_d", 12) == 12.0
    assert type(sm._as_field_value("controller.contact_dwell", [3.0])) is int
    assert sm._as_field_value("controller.contact_dwell", 2.5) == 2.5
    assert sm._as_field_value("controller.pid.kp", [1, 2, 3, 4, 5, 6]) == [1.0, 2, 3, 4, 5, 6]
    assert sm._as_field_value("controller.pid.kp", 7) == 7.0
    with pytest.raises(AfpInputError) as e:
        sm._as_field_value("controller.f_d", [1.0, 2.0])
    assert str(e.value) == "set_parameter: controller.f_d is one number, got [1.0, 2.0]"
    assert ("joint_pid", "kp") in sm.PARAMETER_FIELDS
    assert sm.PARAMETER_FIELDS[("nn_force", "leakage")] == "controller.nn_force.leakage"
    assert sm.PARAMETER_FIELDS[("perturbation", "t_on")] == "scenario.perturbation.t_on"
    assert (
        sm.PARAMETER_FIELDS[("force_pi", "integral_limit")] == "controller.force_pi.integral_limit"
    )


def test_a_failure_part_way_keeps_what_was_logged(sim, monkeypatch):
    class Failing:
        """The simulator, failing past 0.3 s."""

        def __init__(self, simulator):
            self._simulator = simulator

        def AdvanceTo(self, t):  # noqa: N802 (Drake's name)
            if t > 0.3:
                raise RuntimeError("solver gave up")
            return self._simulator.AdvanceTo(t)

    monkeypatch.setattr(sim, "simulator", Failing(sim.simulator))
    r = sim.run(1.0)
    assert r.error is not None and r.summary["error"] == "RuntimeError: solver gave up"
    assert r.summary["completed"] is False
    assert r.log["t"][-1] == pytest.approx(0.25)  # advanced in 0.25 s steps
    assert r.summary["sim_time_s"] == pytest.approx(0.25)


def test_the_log_is_the_loggers_cut_to_one_length_with_the_slow_ones_held(sim):
    sim.run(0.1)
    log = sm.collect_log(sim.handles, sim.context)
    n = len(log["t"])
    assert n == 101
    slow = sim.handles.loggers["tau_pid"].FindLog(sim.context)
    times, values = slow.sample_times(), slow.data().T
    np.testing.assert_allclose(np.diff(times), DIAGNOSTICS_EVERY * sim.config.log_period)
    k = 37  # 37 ms: the 30 ms sample held
    np.testing.assert_array_equal(log["tau_pid"][k], values[3])
    np.testing.assert_array_equal(log["tau_pid"][40], values[4])
    assert all(len(v) == n for v in log.values())
    assert "contact_patch" not in log and "p_contact_W" in log  # rebuilt


def test_the_summary_reads_the_nets_bounds_and_says_when_the_log_is_not_finite(sim):
    course = sim.handles.trajectory.reference.course_segments()[0]
    r = sim.run(course.t0 + 0.3)  # onto the course
    log = dict(r.log)
    s = sm.summarize_log(log, sim.handles)
    assert s["log_finite"] is True
    assert len(s["nn_force_near_bound_pct"]) == 1 and len(s["nn_position_near_bound_pct"]) == 6
    # the share of the contact phase (on the course from its first touch) within 10 % of λ
    on = np.round(log["task_frame"][:, 15]) == 3
    first = np.flatnonzero(on & (log["contact_area"][:, 0] > 0))[0]
    phase = on & (np.arange(len(on)) >= first)
    assert phase.sum() > 100
    c = sim.config.controller
    for net, lam in (
        ("nn_position", c.nn_position.output_gain),
        ("nn_force", c.nn_force.output_gain),
    ):
        ratio = np.abs(log[f"{net}_tau"][phase]) / np.asarray(lam)
        np.testing.assert_allclose(
            s[f"{net}_near_bound_pct"], 100.0 * np.mean(ratio >= 0.9, axis=0), atol=1e-9
        )
    assert s["nn_position_weight_norm_max"] == pytest.approx(log["nn_position_weight_norm"].max())
    log["tau"] = log["tau"].copy()
    log["tau"][5, 0] = np.nan
    assert sm.summarize_log(log, sim.handles)["log_finite"] is False


def test_run_simulation_writes_the_folder_and_names_the_overrides(tmp_path):
    resolved = resolve_config(sets=["scenario.duration=0.2", "controller.f_d=11"])
    result = sm.run_simulation(
        resolved.config, tmp_path / "run", figures=False, progress=False, resolved=resolved
    )
    out = tmp_path / "run"
    assert result.out_dir == out
    assert result.files["config"] == str(out / "config.yaml")
    assert (out / "config.yaml").read_text().startswith("# preset: Scenario II Test 3")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["overrides"] == resolved.overrides
    assert "controller.f_d = 11.0 (--set)" in summary["overrides"]
    assert summary["preset"] == resolved.label
    assert (out / "log.npz").exists() and (out / "weights.npz").exists()


def test_run_simulation_raises_the_runs_error_after_saving(tmp_path, monkeypatch):
    def broken(self, duration=None, progress=False, replay=False):
        r = sm.RunResult(summary={"x": 1.0}, log={"t": np.zeros(1)}, handles=self.handles)
        r.error = KeyboardInterrupt()
        return r

    monkeypatch.setattr(sm.AfpSimulation, "run", broken)
    with pytest.raises(KeyboardInterrupt):
        sm.run_simulation(preset(), tmp_path, figures=False, progress=False, keep_log=False)
    assert json.loads((tmp_path / "summary.json").read_text())["x"] == 1.0
    assert not (tmp_path / "log.npz").exists()


def test_a_parts_run_names_its_part_placement_and_skipped_courses(tmp_path):
    from afp_drake.paths import shapes

    stl = shapes.curved_sheet(tmp_path / "plate.stl", amplitude=0.0, size=(0.08, 0.05))
    resolved = resolve_config(
        scenario="part",
        flags={"cell.part.stl": str(stl), "scenario.duration": 0.05},
        flag_names={"cell.part.stl": "--part"},
    )
    result = sm.run_simulation(
        resolved.config, tmp_path / "run", figures=False, progress=False, resolved=resolved
    )
    s = result.summary
    part = s["part"]
    assert part["stl"] == str(stl) and part["units"] == resolved.config.cell.part.units
    assert part["units_read"] == "m"
    assert part["placement"] == "auto"
    search = part["placement_search"]
    assert search["courses_ok"] == 2 and search["candidates"] > 0 and search["wall_time_s"] > 0
    assert part["p_WP"] == result.handles.config.cell.part.placement.p_WP
    assert s["skipped_courses"] == []
    assert any(line.endswith("(--placement auto)") for line in s["overrides"])
    assert any(line.endswith("(--part)") for line in s["overrides"])
    assert s["motion_clearance_m"] == min(r["clearance_m"] for r in s["motion_clearance"])
    assert s["arm_clearance_m"] == min(r["arm_clearance_m"] for r in s["motion_clearance"])
    fixed = sm.course_summary(result.handles)
    assert fixed["courses"] == s["courses"]
