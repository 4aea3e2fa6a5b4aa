"""The landing (docs/design.md §5.5): in every scenario and approach mode the roller first
touches the part at the course's start, force-guarded, and the force settles onto f_d
without a large overshoot; judged on ContactResults (the force the part feels)."""

import pytest

from afp_drake.sim.resolve import resolve_config
from afp_drake.sim.simulation import AfpSimulation, run_simulation

#: (scenario, test, approach, simulated s: past the first course's start + 1 s)
CASES = [("I", 1, "paper", 3.5), ("II", 3, "paper", 5.0), ("II", 3, "planned", 8.5)]


def _landed(scenario, test, approach, duration, cell="ideal"):
    flags = {"scenario.duration": duration, "scenario.approach": approach}
    config = resolve_config(scenario, test, "pid-nn", None, flags, (), cell=cell).config
    return AfpSimulation(config).run().summary


@pytest.mark.parametrize(("scenario", "test", "approach", "duration"), CASES)
def test_the_roller_lands_on_the_course_start_and_settles(scenario, test, approach, duration):
    s = _landed(scenario, test, approach, duration)
    # measured: 0 N before the landing everywhere; overshoot 0–4 %
    assert s["pre_course_peak_n"] <= 0.5
    assert s["landing_overshoot_pct"] <= 10.0
    assert s["landing_peak_n"] >= 0.95 * 10.0  # it did press to f_d in the window
    assert s["landing_settling_s"] < 1.5
    assert s["contact_losses"] == 0


def test_on_the_real_cell_too():
    flags = {"scenario.duration": 5.0}
    config = resolve_config("II", 3, "pid-nn", None, flags, (), cell="real").config
    s = run_simulation(config).summary
    # the run laid on what commissioning found
    assert s["commissioning"]["steps"] == ["tool_load", "part_registration", "joint_friction"]
    assert s["pre_course_peak_n"] <= 0.5
    assert s["landing_overshoot_pct"] <= 10.0
    assert s["contact_losses"] == 0
