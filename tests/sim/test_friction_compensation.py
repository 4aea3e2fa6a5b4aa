"""Friction compensation in the AFP cell: the disturbance observer's estimate against the
joint friction the plant really carries (the plant's truth read only to judge it)."""

import numpy as np
import pytest

from afp_drake.sim.resolve import resolve_config, with_values
from afp_drake.sim.simulation import AfpSimulation
from afp_drake.studies.robustness import CASES


@pytest.fixture(scope="module")
def observed():
    """Scenario II Test 1, PID+NN with the observer, the study's joint friction: the
    estimate r and the true friction torque every 20 ms for 7 s (the approach to 2 s, the
    descent and landing, and the course from 3.7 s)."""
    base = resolve_config("II", 1, "pid-nn", None, {"scenario.duration": 7.0}, ()).config
    fields = {**CASES["joint_friction"][1], "controller.disturbance_observer": True}
    sim = AfpSimulation(with_values(base, fields, "test"))
    observer, friction = sim.system("disturbance_observer"), sim.system("joint_friction")
    rows = []
    for t in np.arange(0.02, 7.0 + 1e-9, 0.02):
        sim.simulator.AdvanceTo(t)
        r = observer.GetOutputPort("tau_dist").Eval(observer.GetMyContextFromRoot(sim.context))
        f = friction.get_output_port().Eval(friction.GetMyContextFromRoot(sim.context))
        rows.append(np.concatenate([[t], r, f]))
    return np.array(rows)


def test_on_the_course_the_estimate_is_the_joint_friction(observed):
    t, r, f = observed[:, 0], observed[:, 1:7], observed[:, 7:]
    course = t > 5.0  # 1.3 s into the feed ramp
    rms_f = np.sqrt((f[course] ** 2).mean(axis=0))
    rms_error = np.sqrt(((r[course] - f[course]) ** 2).mean(axis=0))
    assert (rms_f > 1.0).all()  # every joint slides
    # measured: 0.001–0.007 N·m against 2.2–7.3 N·m
    assert (rms_error < 0.02 * rms_f).all(), (rms_error, rms_f)


def test_in_free_motion_it_lags_by_its_bandwidth(observed):
    t, r, f = observed[:, 0], observed[:, 1:7], observed[:, 7:]
    approach = t < 2.0
    rms_f = np.sqrt((f[approach] ** 2).mean(axis=0))
    rms_error = np.sqrt(((r[approach] - f[approach]) ** 2).mean(axis=0))
    # measured: 7–25 % of the friction through the 30 rad/s low-pass
    assert (rms_error < 0.3 * rms_f).all(), (rms_error, rms_f)
    assert (rms_error > 0.02 * rms_f).any()  # not the plant's truth passed through
