"""Commissioning's settings: every check at both ends of its range, with its words."""

import dataclasses

import numpy as np
import pytest

from afp_drake.errors import AfpInputError
from afp_drake.sim.commission_config import CommissionConfig

RANGES = (
    ("air_height", 0.02, 0.5, "m"),
    ("move_time", 0.2, 10.0, "s"),
    ("hold_time", 0.1, 10.0, "s"),
    ("friction_travel", 0.05, 1.5, "rad"),
    ("clearance", 0.0, 0.3, "m"),
    ("probe_speed", 0.0005, 0.05, "m/s"),
    ("probe_standoff", 0.002, 0.05, "m"),
    ("probe_force", 0.5, 50.0, "N"),
)


def refused(prefix="commission", **fields) -> str:
    with pytest.raises(AfpInputError) as e:
        config = dataclasses.replace(CommissionConfig(), **fields)
        config.validate() if prefix == "commission" else config.validate(prefix)  # the default
    return str(e.value)


def ok(**fields):
    dataclasses.replace(CommissionConfig(), **fields).validate()


def test_the_defaults_are_valid():
    CommissionConfig().validate()
    assert CommissionConfig().enabled is False


@pytest.mark.parametrize("name, lo, hi, unit", RANGES)
def test_each_range_at_both_ends(name, lo, hi, unit):
    extra = {"average_time": 0.05} if name == "hold_time" else {}
    ok(**{name: lo}, **extra)
    ok(**{name: hi}, **extra)
    for bad in (lo - max(abs(lo) * 0.01, 1e-6), hi * 1.01, float("nan")):
        assert refused(**{name: bad}, **extra) == (
            f"commission.{name} = {bad!r} must be in [{lo:g}, {hi:g}] {unit}"
        )


def test_counts_and_times():
    for probes in (3, 30):
        ok(probes_skin=probes)
    for bad in (2, 31, 9.0):
        assert refused(probes_skin=bad) == (
            f"commission.probes_skin = {bad!r} must be an integer in [3, 30]"
        )
    for probes in (0, 6):
        ok(probes_face=probes)
    for bad in (-1, 7, 2.0):
        assert refused(probes_face=bad) == (
            f"commission.probes_face = {bad!r} must be an integer in [0, 6]"
        )
    ok(average_time=0.8)  # equal to the hold
    for bad in (0.0, 0.81):
        assert refused(average_time=bad) == (
            f"commission.average_time = {bad!r} must be in (0, hold_time = 0.8] s"
        )
    for poses in (5, 20):
        ok(load_poses=poses)
    for bad in (4, 21, 10.0):
        assert refused(load_poses=bad) == (
            f"commission.load_poses = {bad!r} must be an integer in [5, 20] (13 unknowns, 6 "
            "readings a pose, the first pose revisited for the drift)"
        )


def test_poses_speeds_and_the_position_loop():
    ok(load_wrist=[0.2, -0.2, 0.2])
    for bad in ([1.2, 0.8], [1.2, 0.19, 1.5], [1.2, np.nan, 1.5]):
        assert refused(load_wrist=bad) == (
            f"commission.load_wrist = {bad} needs 3 angles (J4, J5, J6) of at least 0.2 rad: "
            "the tool must point several ways for the load fit"
        )
    ok(friction_speeds=[0.01, 0.5, 1.2])
    for bad in ([0.1, 0.2], [0.0, 0.1, 0.2], [0.1, 0.2, 1.21], [0.1, np.inf, 0.2]):
        assert refused(friction_speeds=bad) == (
            f"commission.friction_speeds = {bad} needs 3 or more speeds in (0, 1.2] rad/s "
            "(each is run both ways)"
        )
    for name in ("kp", "ki", "kd"):
        ok(**{name: [0.0] * 6})
        for bad in ([1.0] * 5, [1.0] * 5 + [-1.0], [1.0] * 5 + [np.nan]):
            assert refused(**{name: bad}) == f"commission.{name} = {bad} must be 6 values ≥ 0"
    assert refused("x", kp=[1.0]).startswith("x.kp = [1.0]")
