"""The lean log's helpers (afp_drake/sim/log_signals.py); that the rebuilt log equals the
one logged every 1 ms is tests/sim/test_summary_equivalence.py."""

import numpy as np

from afp_drake.sim.log_signals import held


def test_held_takes_the_last_sample_at_or_before_each_time():
    t = np.arange(0, 25) * 1e-3  # the 1 ms grid
    t_slow = np.array([0.0, 0.01, 0.02])  # a 10 ms log
    values = np.array([[1.0], [2.0], [3.0]])
    got = held(t, t_slow, values)[:, 0]
    assert got.tolist() == [1.0] * 10 + [2.0] * 10 + [3.0] * 5
    # Before the first sample: the first; rounding a hair below a sample time: that sample.
    assert held(np.array([-1.0, 0.01 - 1e-12]), t_slow, values)[:, 0].tolist() == [1.0, 2.0]
