"""Joint friction compensation from the identified friction model (docs/commissioning.md):
beside the paper's blocks, off by default (`controller.friction_feedforward`), evaluated at
the desired or the measured joint velocity (`controller.friction_velocity`)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from afp_drake.errors import AfpInputError


class FrictionFeedforward(LeafSystem):
    """τ_ff = F_v v + [F_c + (F_s − F_c) exp(−(v / v_s)²)] tanh(v / v_ε), per joint:
    the friction the identified model (`cell.identified.friction_*`) expects at the joint
    velocity v, added to the drives' torque; tanh replaces sign(v) so that the torque is
    smooth through a reversal (v_ε: `controller.friction_smoothing_velocity`).

    Input ports:
        v (n, rad/s): the joint velocities the model is evaluated at: the desired q̇_d
            (a feed-forward) or the encoders' q̇ (`controller.friction_velocity`).
    Output ports:
        tau_ff (n, N·m): the feed-forward torque.
    No state; the model's parameters are fixed at construction.
    """

    def __init__(self, coulomb, static, viscous, stribeck_velocity, smoothing_velocity=0.02):
        super().__init__()
        self._c = np.array(coulomb, float)
        n = len(self._c)
        self._s = np.array(static, float)
        self._v = np.array(viscous, float)
        self._vs = np.array(stribeck_velocity, float)
        for name, a in (("static", self._s), ("viscous", self._v), ("stribeck_velocity", self._vs)):
            if a.shape != (n,) or not np.isfinite(a).all():
                raise AfpInputError(f"FrictionFeedforward: {name} needs {n} finite values")
        if (self._vs <= 0).any() or not smoothing_velocity > 0:
            raise AfpInputError("FrictionFeedforward: the velocities v_s and v_ε must be > 0")
        self._eps = float(smoothing_velocity)
        self._v_in = self.DeclareVectorInputPort("v", n)
        self.DeclareVectorOutputPort("tau_ff", n, self._calc)

    def torque(self, v: np.ndarray) -> np.ndarray:
        v = np.array(v, float)
        level = self._c + (self._s - self._c) * np.exp(-((v / self._vs) ** 2))
        return self._v * v + level * np.tanh(v / self._eps)

    def _calc(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.torque(self._v_in.Eval(context)))


def from_identified(
    identified, smoothing_velocity: float, arm_joints, known_damping=None
) -> FrictionFeedforward:
    """The block from `cell.identified` (joint order: ARM_JOINTS, mapped to the plant's
    velocity order through `arm_joints`); an error if nothing was identified.

    known_damping (n, plant's velocity order): a viscous damping another feed-forward
    already supplies (the dynamics feed-forward's D q̇_d), left out of the identified
    viscous term so that it is fed forward once."""
    if not identified.friction_coulomb:
        raise AfpInputError(
            "controller.friction_feedforward needs the identified friction "
            "(cell.identified.friction_*: afp-drake commission, or simulate --commission)"
        )
    n = len(arm_joints)
    order = [j.velocity_start() for j in arm_joints]
    values = {}
    for name in ("coulomb", "static", "viscous", "stribeck_velocity"):
        a = np.zeros(n)
        a[order] = getattr(identified, f"friction_{name}")
        values[name] = a
    if known_damping is not None:
        values["viscous"] = values["viscous"] - np.asarray(known_damping, dtype=float)
    return FrictionFeedforward(**values, smoothing_velocity=smoothing_velocity)
