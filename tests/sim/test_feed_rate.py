"""Production feed: Scenario II Test 3 at 100 mm/s and 10 N on the nominal cell, the corner
of the process window (docs/results.md), judged on ContactResults (the contact patch and
the force the part feels)."""

from afp_drake.sim.resolve import resolve_config
from afp_drake.sim.simulation import AfpSimulation

#: s: the landing ends at 3.6 s; by 6 s the feed has ramped to 100 mm/s, where the roller
#: lagged the reference by 9.7 mm without the dynamics feed-forward.
DURATION = 6.5


def test_at_100_mm_s_pid_nn_lays_within_half_a_millimetre_and_5_percent():
    flags = {"scenario.duration": DURATION, "trajectory.feed_rate": 0.1}
    config = resolve_config("II", 3, "pid-nn", None, flags, ()).config
    assert config.controller.dynamics_feedforward  # the default this holds for
    s = AfpSimulation(config).run().summary
    # measured (6.5 s): see docs/results.md "The process window"
    assert s["rmse_xyz_m"] <= 0.5e-3
    assert s["force_rmse_pct"] <= 5.0
    assert s["landing_overshoot_pct"] <= 10.0
    assert s["contact_losses"] == 0
    assert s["torque_saturation_steps"] == 0
