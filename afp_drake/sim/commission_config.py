"""How the cell is commissioned (`sim.commission`): the steps, the poses and speeds, the
drives' position loop. Part of the run's configuration (`commission:`)."""

from dataclasses import dataclass, field

import numpy as np

from afp_drake.errors import AfpInputError


@dataclass
class CommissionConfig:
    """Commissioning: the tool load and the F/T offsets from static poses in free air, the
    part's pose by touch, then the joints' friction from constant-speed moves
    (docs/commissioning.md)."""

    #: Commission before the run and lay with what it found (simulate --commission).
    enabled: bool = False
    tool_load: bool = True  # identify the tool load and the F/T sensor's offsets
    part_registration: bool = True  # find the part's pose by touch (after the tool load)
    joint_friction: bool = True  # identify the joints' friction
    #: The run that follows drives the identified friction as feed-forward
    #: (controller.friction_feedforward, beside the disturbance observer, which then
    #: corrects what the model misses; docs/results.md "Friction compensation").
    friction_feedforward: bool = True
    #: m: commissioning moves this high above the run's initial tool pose (free air).
    air_height: float = 0.15
    #: rad: how far the wrist joints J4, J5, J6 turn between the load poses.
    load_wrist: list[float] = field(default_factory=lambda: [1.2, 0.8, 1.5])
    load_poses: int = 10  # static poses of the load fit (the first is visited again last)
    move_time: float = 1.2  # s, each move between load poses
    hold_time: float = 0.8  # s at each pose; the last `average_time` of it is averaged
    average_time: float = 0.5  # s
    #: rad/s: the constant speeds of the friction moves, each run both ways.
    friction_speeds: list[float] = field(
        default_factory=lambda: [0.04, 0.07, 0.1, 0.15, 0.25, 0.4, 0.55]
    )
    friction_travel: float = 0.3  # rad, at most, of each constant-speed move
    probes_skin: int = 9  # touches on the courses' skin, the tool normal to it
    probes_face: int = 2  # touches on each face along the direction the skin sees least
    probe_speed: float = 0.005  # m/s, of the guarded moves
    probe_standoff: float = 0.012  # m, where a guarded move starts, off the expected touch
    probe_force: float = 2.5  # N: a guarded move stops when the F/T force exceeds this
    #: m: the least distance from the roller to the part any commissioning pose keeps.
    clearance: float = 0.04
    #: N·m/rad: the drives' position loop for the commissioning moves (JointPid), per joint.
    kp: list[float] = field(default_factory=lambda: [2000.0, 2000.0, 1500.0, 1000.0, 300.0, 300.0])
    #: N·m/(rad·s): its integral gain, per joint.
    ki: list[float] = field(default_factory=lambda: [4000.0, 4000.0, 3000.0, 2000.0, 600.0, 600.0])
    #: N·m·s/rad: its damping gain, per joint.
    kd: list[float] = field(default_factory=lambda: [100.0, 100.0, 80.0, 60.0, 15.0, 15.0])

    def validate(self, prefix: str = "commission") -> None:
        for name, lo, hi, unit in (
            ("air_height", 0.02, 0.5, "m"),
            ("move_time", 0.2, 10.0, "s"),
            ("hold_time", 0.1, 10.0, "s"),
            ("friction_travel", 0.05, 1.5, "rad"),
            ("clearance", 0.0, 0.3, "m"),
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and lo <= v <= hi):
                raise AfpInputError(f"{prefix}.{name} = {v!r} must be in [{lo:g}, {hi:g}] {unit}")
        for name, lo, hi, unit in (
            ("probe_speed", 0.0005, 0.05, "m/s"),
            ("probe_standoff", 0.002, 0.05, "m"),
            ("probe_force", 0.5, 50.0, "N"),
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and lo <= v <= hi):
                raise AfpInputError(f"{prefix}.{name} = {v!r} must be in [{lo:g}, {hi:g}] {unit}")
        if not (isinstance(self.probes_skin, int) and 3 <= self.probes_skin <= 30):
            raise AfpInputError(
                f"{prefix}.probes_skin = {self.probes_skin!r} must be an integer in [3, 30]"
            )
        if not (isinstance(self.probes_face, int) and 0 <= self.probes_face <= 6):
            raise AfpInputError(
                f"{prefix}.probes_face = {self.probes_face!r} must be an integer in [0, 6]"
            )
        if not (0.0 < self.average_time <= self.hold_time):
            raise AfpInputError(
                f"{prefix}.average_time = {self.average_time!r} must be in (0, hold_time = "
                f"{self.hold_time}] s"
            )
        if not (isinstance(self.load_poses, int) and 5 <= self.load_poses <= 20):
            raise AfpInputError(
                f"{prefix}.load_poses = {self.load_poses!r} must be an integer in [5, 20] "
                "(13 unknowns, 6 readings a pose, the first pose revisited for the drift)"
            )
        w = np.asarray(self.load_wrist, dtype=float)
        if w.shape != (3,) or not np.isfinite(w).all() or (np.abs(w) < 0.2).any():
            raise AfpInputError(
                f"{prefix}.load_wrist = {self.load_wrist} needs 3 angles (J4, J5, J6) of at "
                "least 0.2 rad: the tool must point several ways for the load fit"
            )
        s = np.asarray(self.friction_speeds, dtype=float)
        if len(s) < 3 or not np.isfinite(s).all() or (s <= 0).any() or (s > 1.2).any():
            raise AfpInputError(
                f"{prefix}.friction_speeds = {self.friction_speeds} needs 3 or more speeds "
                "in (0, 1.2] rad/s (each is run both ways)"
            )
        for name in ("kp", "ki", "kd"):
            v = getattr(self, name)
            if len(v) != 6 or not np.isfinite(v).all() or min(v) < 0:
                raise AfpInputError(f"{prefix}.{name} = {list(v)} must be 6 values ≥ 0")
