"""What a real cell does to the controller beyond the paper's wrench (docs/design.md §2.8):
joint friction, tow tension and an unmodelled payload, each off by default.

* `JointFriction`: Coulomb + Stribeck friction of the joints, a smooth (tanh) model, as a
  system adding joint torques τ_f(v) to the plant's applied generalized force;
* `TowTension`: the tow's pull on the head at the nip, along the course, backwards;
* `JointFrictionConfig`, `PayloadConfig`, `TowTensionConfig`: their settings (the payload
  itself is a body that `plant.add_afp_cell` welds to the head, unknown to the controller's
  model: gravity compensation and the F/T sensor's tool model).

The part off its nominal pose (`plant.PartPoseError`), the compliant part
(`PartConfig.hydroelastic_modulus`), the F/T sensor's bias (`FtSensorConfig`) and the
feed rate (`TrajectoryConfig.feed_rate`) are fields of the blocks they change.
"""

# No `from __future__ import annotations`: Drake's YAML loader reads the config classes'
# field types at run time.
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from afp_drake.errors import AfpInputError


def _finite_list(name: str, values, n: int, nonnegative: bool = False) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.shape != (n,) or not np.isfinite(a).all() or (nonnegative and (a < 0).any()):
        sign = " ≥ 0" if nonnegative else ""
        raise AfpInputError(f"{name} = {list(values)} must be {n} finite values{sign}")
    return a


@dataclass
class JointFrictionConfig:
    """Joint friction beyond the model's viscous damping (`cell.joint_damping`), per joint:

        τ_f(v) = −[τ_c + (τ_s − τ_c) exp(−(v / v_s)²)] tanh(v / v_ε)

    coulomb: τ_c, sliding (Coulomb) friction, N·m, 6 values; empty: no friction (default).
    static: τ_s, breakaway (static) friction, N·m, 6 values ≥ τ_c; empty: τ_s = τ_c.
    stribeck_velocity: v_s, where friction falls from τ_s to τ_c, rad/s.
    smoothing_velocity: v_ε of the tanh that replaces sign(v), rad/s. The plant is discrete
        and the torque is explicit (from the last step's v): the slope τ_s/v_ε near v = 0
        must stay well below I/t_s (0.2 kg·m² reflected at J5/J6, t_s 1 ms: 200 N·m·s/rad).
    """

    coulomb: list[float] = field(default_factory=list)  # N·m
    static: list[float] = field(default_factory=list)  # N·m
    stribeck_velocity: float = 0.05  # rad/s
    smoothing_velocity: float = 0.02  # rad/s

    def enabled(self) -> bool:
        return bool(self.coulomb) and any(c > 0 for c in self.coulomb)

    def validate(self, prefix: str = "cell.joint_friction") -> None:
        for name in ("stribeck_velocity", "smoothing_velocity"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 1e-4 <= v <= 10.0):
                raise AfpInputError(f"{prefix}.{name} = {v!r} must be in [1e-4, 10] rad/s")
        if not self.coulomb:
            if self.static:
                raise AfpInputError(f"{prefix}.static is set but {prefix}.coulomb is empty")
            return
        tau_c = _finite_list(f"{prefix}.coulomb", self.coulomb, 6, nonnegative=True)
        if self.static:
            tau_s = _finite_list(f"{prefix}.static", self.static, 6, nonnegative=True)
            if (tau_s < tau_c).any():
                raise AfpInputError(
                    f"{prefix}.static = {self.static} must be ≥ coulomb = {self.coulomb} "
                    "joint by joint (breakaway friction is at least the sliding friction)"
                )


@dataclass
class PayloadConfig:
    """A payload on the head that the controller's model does not know (cables, the tow in
    the head, a cutter): the plant carries it; gravity compensation g(q) and the F/T
    sensor's tool model (weight and inertia it subtracts) are the nominal head's.

    mass: kg (0: none, the default).
    p_HPcm: its centre of mass in the head frame H (= the F/T sensor frame S; z along the
        tool axis towards the roller), m.
    radius: the payload is a solid sphere of this radius (its rotational inertia), m.
    """

    mass: float = 0.0  # kg
    p_HPcm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.06])  # m, in H
    radius: float = 0.02  # m

    def validate(self, prefix: str = "cell.payload") -> None:
        if not (np.isfinite(self.mass) and 0.0 <= self.mass <= 5.0):
            raise AfpInputError(f"{prefix}.mass = {self.mass!r} must be in [0, 5] kg")
        p = _finite_list(f"{prefix}.p_HPcm", self.p_HPcm, 3)
        if np.linalg.norm(p) > 0.3:
            raise AfpInputError(
                f"{prefix}.p_HPcm = {self.p_HPcm} is {np.linalg.norm(p):.3g} m from the sensor "
                "face; a payload on the head is within 0.3 m of it"
            )
        if not (np.isfinite(self.radius) and 0.0 < self.radius <= 0.1):
            raise AfpInputError(f"{prefix}.radius = {self.radius!r} must be in (0, 0.1] m")


@dataclass
class TowTensionConfig:
    """The tow's tension: the tow laid on the part pulls the head back at the nip, along
    the course (against the feed), while the roller lays (in contact, fading with f_d in
    the unload as the perturbation does):

        T(t) = tension + amplitude · sin(2π · frequency · t)   (N, clipped at ≥ 0)

    tension: mean tension, N (0: none, the default). amplitude: its variation, N (a spool's
    eccentricity, the tensioner's ripple). frequency: Hz.
    site: "head" (the tow runs through the head, beyond the F/T sensor, which reads it) or
        "arm" (a creel on the arm side of the sensor).
    """

    tension: float = 0.0  # N
    amplitude: float = 0.0  # N
    frequency: float = 0.0  # Hz
    site: str = "head"

    def enabled(self) -> bool:
        return self.tension > 0 or self.amplitude > 0

    def validate(self, prefix: str = "scenario.tow_tension") -> None:
        for name, top in (("tension", 100.0), ("amplitude", 100.0), ("frequency", 100.0)):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= top):
                unit = "Hz" if name == "frequency" else "N"
                raise AfpInputError(f"{prefix}.{name} = {v!r} must be in [0, {top:g}] {unit}")
        if self.site not in ("head", "arm"):
            raise AfpInputError(f"{prefix}.site = {self.site!r}; use 'head' or 'arm'")


class JointFriction(LeafSystem):
    """Coulomb + Stribeck joint friction (JointFrictionConfig), smooth in v.

    Input ports:
        v (n): the plant's generalized velocities, rad/s.
    Output ports:
        tau_friction (n): τ_f(v), N·m, for the plant's applied_generalized_force input.
    Parameters (fixed at construction): τ_c, τ_s (n, N·m, in the plant's velocity order),
        v_s, v_ε (rad/s). No state: the torque is a function of the input.
    """

    def __init__(self, coulomb, static=None, stribeck_velocity=0.05, smoothing_velocity=0.02):
        super().__init__()
        self._tau_c = np.asarray(coulomb, dtype=float)
        n = len(self._tau_c)
        self._tau_s = self._tau_c.copy() if static is None else np.asarray(static, dtype=float)
        if self._tau_s.shape != (n,):
            raise AfpInputError(f"JointFriction: static needs {n} values, got {list(static)}")
        self._v_s = float(stribeck_velocity)
        self._v_eps = float(smoothing_velocity)
        self._v = self.DeclareVectorInputPort("v", n)
        self.DeclareVectorOutputPort("tau_friction", n, self._calc_tau)

    def torque(self, v: np.ndarray) -> np.ndarray:
        """τ_f at the velocities v (n, or rows of n), N·m."""
        v = np.asarray(v, dtype=float)
        level = self._tau_c + (self._tau_s - self._tau_c) * np.exp(-((v / self._v_s) ** 2))
        return -level * np.tanh(v / self._v_eps)

    def _calc_tau(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.torque(self._v.Eval(context)))


class TowTension(LeafSystem):
    """The tow's pull on a body at the nip, −T(t)·t_W (TowTensionConfig).

    Input ports:
        R_WT (9): the desired task frame, row-major; its x axis is the feed direction t_W.
        enabled (1): the tension acts while > 0.5 (the AFP diagram: in contact).
        scale (1): multiplies T, clipped to [0, 1] (the AFP diagram: f_d's unload ramp).
    Output ports:
        applied_spatial_force (abstract, list[ExternallyAppliedSpatialForce]): one entry
            on `body_index` at p_BoBq_B (the roller contact point C).
        f_tow_W (3, N): the force in world, for logging and tests.
    """

    def __init__(
        self,
        tension: float,
        amplitude: float = 0.0,
        frequency: float = 0.0,
        *,
        body_index: BodyIndex | int,
        p_BoBq_B,
    ):
        super().__init__()
        self._tension, self._amplitude = float(tension), float(amplitude)
        self._omega = 2.0 * math.pi * float(frequency)
        self._force = ExternallyAppliedSpatialForce()
        self._force.body_index = BodyIndex(int(body_index))
        self._force.p_BoBq_B = np.asarray(p_BoBq_B, dtype=float)
        self._R = self.DeclareVectorInputPort("R_WT", 9)
        self._enabled = self.DeclareVectorInputPort("enabled", 1)
        self._scale = self.DeclareVectorInputPort("scale", 1)
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: Value[list[ExternallyAppliedSpatialForce]]([]),
            self._calc_applied,
        )
        self.DeclareVectorOutputPort("f_tow_W", 3, self._calc_f)

    def magnitude(self, t: float) -> float:
        """T(t), N."""
        return max(0.0, self._tension + self._amplitude * math.sin(self._omega * t))

    def force_W(self, context: Context) -> np.ndarray:
        if self._enabled.Eval(context)[0] <= 0.5:
            return np.zeros(3)
        R = self._R.Eval(context)
        t_W = np.array([R[0], R[3], R[6]])  # T's x axis, the feed direction
        scale = min(max(float(self._scale.Eval(context)[0]), 0.0), 1.0)
        return -self.magnitude(context.get_time()) * scale * t_W

    def _calc_f(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.force_W(context))

    def _calc_applied(self, context: Context, output) -> None:
        self._force.F_Bq_W = SpatialForce(tau=np.zeros(3), f=self.force_W(context))
        output.set_value([self._force])
