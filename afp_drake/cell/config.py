"""The cell's configuration as data: the roller, the part (its STL, placement and pose
error), the plant's time step and contact model, the disturbances the plant carries; each
config validated with one error naming the field (`validate_cell_config`)."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from afp_drake import PROJECT_ROOT
from afp_drake.cell.disturbances import JointFrictionConfig, PayloadConfig
from afp_drake.cell.workpiece import PartPlacement
from afp_drake.errors import AfpInputError

CONTACT_MODELS = ("hydroelastic_with_fallback", "hydroelastic", "point")
CONTACT_APPROXIMATIONS = ("lagged", "sap", "similar", "tamsi")


@dataclass
class RollerConfig:
    """The compaction roller: a compliant hydroelastic cylinder, axle along C's y.

    Defaults: Ø50 × 30 mm, a 50-60 Shore A elastomer (E ≈ 2 MPa). The resolution hint
    sets the size of the roller's tetrahedral pressure mesh and drives the contact cost
    (see benchmarks/contact_step.py).
    """

    radius: float = 0.025  # m
    width: float = 0.030  # m
    hydroelastic_modulus: float = 2.0e6  # Pa
    hunt_crossley_dissipation: float = 5.0  # s/m
    mu_static: float = 0.3  # Coulomb friction, static
    mu_dynamic: float = 0.3  # Coulomb friction, sliding (the roller slides along the course)
    resolution_hint: float = 0.010  # m


@dataclass
class PartPoseError:
    """Where the part really is against its nominal pose `placement` (the courses are
    planned on the nominal pose; the plant holds the part here): a shift dp_W of P's
    origin in world (m) and a rotation drpy_deg (roll, pitch, yaw in W, degrees) about P's
    origin, X_WPa = [R(drpy) R_WP, p_WP + dp_W]. Zero by default."""

    dp_W: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # m
    drpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # degrees

    def is_zero(self) -> bool:
        return not any(self.dp_W) and not any(self.drpy_deg)

    def applied_to(self, X_WP: RigidTransform) -> RigidTransform:
        """The part's pose as placed, X_WPa, from the nominal X_WP."""
        R = RollPitchYaw(np.radians(self.drpy_deg)).ToRotationMatrix()
        return RigidTransform(R @ X_WP.rotation(), X_WP.translation() + np.asarray(self.dp_W))


@dataclass
class PartConfig:
    """The part laid on: an STL (binary or ASCII) at the pose `placement` (X_WP).

    An empty `stl` means no part; a relative path is taken from the project root.
    `units` is "auto" (millimetres if the largest extent exceeds 20), "m" or "mm".
    """

    stl: str = ""  # the part's STL; relative: a file of the project, else of the cwd
    units: str = "auto"  # "auto" (mm if the largest extent exceeds 20), "m" or "mm"
    placement: PartPlacement = field(default_factory=PartPlacement)  # X_WP
    #: Decimate the contact (and visual) mesh to at most this many triangles; 0 keeps the
    #: file's. Tool paths always use the full mesh.
    collision_faces: int = 0
    mu_static: float = 0.3  # Coulomb friction, static
    mu_dynamic: float = 0.3  # Coulomb friction, sliding
    hunt_crossley_dissipation: float = 5.0  # s/m
    name: str = "part"  # the part's model instance name
    #: The part as placed in the plant against `placement` (the planning's pose).
    pose_error: PartPoseError = field(default_factory=PartPoseError)
    #: Pa. 0 (default): a rigid part. > 0: the part gives (a layup on a soft core): its
    #: layup side (faces looking up, +z_P) is a compliant-hydroelastic layer of this
    #: modulus and `compliant_layer_thickness` under the surface (mesh_io.layer_vtk_for_drake;
    #: Drake's compliant hydroelastic Mesh needs a volume mesh, and a surface mesh would be
    #: replaced by its convex hull, 0.2-0.3 mm off the bundled blade's courses).
    hydroelastic_modulus: float = 0.0
    compliant_layer_thickness: float = 0.010  # m, the compliant layer's depth


@dataclass
class IdentifiedCell:
    """What commissioning identified (`afp-drake commission`, `sim.commission`), which the
    controller's models use in place of the nominal ones; every field empty or 0 (the
    default) keeps the nominal model. The plant itself never reads these."""

    #: kg: the tool the F/T sensor carries (head, roller and any load), which replaces the
    #: nominal head in gravity compensation and in the sensor's weight removal; 0: nominal.
    tool_mass: float = 0.0
    p_SToolcm: list[float] = field(default_factory=list)  # m, the tool's COM in S
    ft_force_offset: list[float] = field(default_factory=list)  # N in S, taken off the reading
    ft_force_drift: list[float] = field(default_factory=list)  # N/s in S, taken off × t
    ft_torque_offset: list[float] = field(default_factory=list)  # N·m in S, taken off
    #: Joint friction as identified, per joint (6 values each; for the controllers):
    #: τ_f = F_v v + [F_c + (F_s − F_c) exp(−(v/v_s)²)] sign(v).
    friction_coulomb: list[float] = field(default_factory=list)  # F_c, N·m
    friction_static: list[float] = field(default_factory=list)  # F_s, N·m
    friction_viscous: list[float] = field(default_factory=list)  # F_v, N·m·s/rad
    friction_stribeck_velocity: list[float] = field(default_factory=list)  # v_s, rad/s
    #: The part's pose X_WP as registered by touch, which the courses are planned on in
    #: place of `cell.part.placement` (empty: the placement).
    part_p_WP: list[float] = field(default_factory=list)  # m
    part_rpy_WP_deg: list[float] = field(default_factory=list)  # degrees

    def has_part_pose(self) -> bool:
        return bool(self.part_p_WP)

    def has_tool(self) -> bool:
        return self.tool_mass > 0

    def has_tare(self) -> bool:
        return any(self.ft_force_offset) or any(self.ft_force_drift) or any(self.ft_torque_offset)

    def tare_at(self, t: float) -> np.ndarray:
        """The wrench [F; M] (S) the sensor's reading is corrected by at time t."""
        w = np.zeros(6)
        if self.ft_force_offset:
            w[:3] += self.ft_force_offset
        if self.ft_force_drift:
            w[:3] += np.asarray(self.ft_force_drift) * t
        if self.ft_torque_offset:
            w[3:] += self.ft_torque_offset
        return w

    def validate(self, prefix: str = "cell.identified") -> None:
        m = self.tool_mass
        if not (np.isfinite(m) and 0.0 <= m <= 10.0):
            raise AfpInputError(f"{prefix}.tool_mass = {m!r} must be in [0, 10] kg (0: nominal)")
        if m > 0 and len(self.p_SToolcm) != 3:
            raise AfpInputError(
                f"{prefix}.p_SToolcm = {self.p_SToolcm} needs 3 values with tool_mass > 0"
            )
        if bool(self.part_p_WP) != bool(self.part_rpy_WP_deg):
            raise AfpInputError(
                f"{prefix}.part_p_WP and part_rpy_WP_deg go together (got {self.part_p_WP} "
                f"and {self.part_rpy_WP_deg})"
            )
        for name, n, top in (
            ("p_SToolcm", 3, 0.5),
            ("ft_force_offset", 3, 50.0),
            ("ft_force_drift", 3, 1.0),
            ("ft_torque_offset", 3, 5.0),
            ("friction_coulomb", 6, 100.0),
            ("friction_static", 6, 100.0),
            ("friction_viscous", 6, 500.0),
            ("friction_stribeck_velocity", 6, 10.0),
            ("part_p_WP", 3, 10.0),
            ("part_rpy_WP_deg", 3, 360.0),
        ):
            v = getattr(self, name)
            if v and (len(v) != n or not np.isfinite(v).all() or np.abs(v).max() > top):
                raise AfpInputError(
                    f"{prefix}.{name} = {list(v)} must be empty or {n} finite values "
                    f"within ±{top:g}"
                )


@dataclass
class CellConfig:
    """Plant settings and what the cell holds."""

    time_step: float = 1e-3  # s
    contact_model: str = "hydroelastic_with_fallback"  # MultibodyPlantConfig.contact_model
    #: MultibodyPlantConfig.discrete_contact_approximation: "lagged", "similar" or "sap"
    discrete_contact_approximation: str = "lagged"
    with_head: bool = True  # mount the AFP head (F/T sensor, head, roller) on the flange
    roller: RollerConfig = field(default_factory=RollerConfig)
    part: PartConfig = field(default_factory=PartConfig)
    #: Joint viscous damping (N·m·s/rad), 6 values; empty keeps the model's identified values.
    joint_damping: list[float] = field(default_factory=list)
    #: Coulomb + Stribeck joint friction, added as joint torques (off: coulomb empty).
    joint_friction: JointFrictionConfig = field(default_factory=JointFrictionConfig)
    #: A payload on the head that the controller's models do not know (off: mass 0).
    payload: PayloadConfig = field(default_factory=PayloadConfig)
    #: What commissioning identified, for the controller's models (empty: nominal).
    identified: IdentifiedCell = field(default_factory=IdentifiedCell)


def _positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0.0):
        raise AfpInputError(f"{name} = {value!r} must be a positive finite number")


def validate_cell_config(config: CellConfig) -> None:
    """Checks the cell settings; raises AfpInputError naming the field."""
    _positive("cell.time_step", config.time_step)
    if config.contact_model not in CONTACT_MODELS:
        raise AfpInputError(
            f"cell.contact_model = {config.contact_model!r}; use one of {', '.join(CONTACT_MODELS)}"
        )
    if config.discrete_contact_approximation not in CONTACT_APPROXIMATIONS:
        raise AfpInputError(
            f"cell.discrete_contact_approximation = {config.discrete_contact_approximation!r}; "
            f"use one of {', '.join(CONTACT_APPROXIMATIONS)}"
        )
    r = config.roller
    for name in ("radius", "width", "hydroelastic_modulus", "resolution_hint"):
        _positive(f"cell.roller.{name}", getattr(r, name))
    for name in ("hunt_crossley_dissipation", "mu_static", "mu_dynamic"):
        value = getattr(r, name)
        if not (np.isfinite(value) and value >= 0.0):
            raise AfpInputError(f"cell.roller.{name} = {value!r} must be ≥ 0")
    if r.mu_dynamic > r.mu_static:
        raise AfpInputError(
            f"cell.roller.mu_dynamic = {r.mu_dynamic} exceeds mu_static = {r.mu_static}"
        )
    pl = config.part.placement
    if (
        len(pl.p_WP) != 3
        or len(pl.rpy_WP_deg) != 3
        or not np.isfinite(pl.p_WP + pl.rpy_WP_deg).all()
    ):
        raise AfpInputError(
            f"cell.part.placement: p_WP and rpy_WP_deg need 3 finite values each "
            f"(got {pl.p_WP} and {pl.rpy_WP_deg})"
        )
    e = config.part.pose_error
    if (
        len(e.dp_W) != 3
        or len(e.drpy_deg) != 3
        or not np.isfinite(list(e.dp_W) + list(e.drpy_deg)).all()
        or np.abs(e.dp_W).max() > 0.05
        or np.abs(e.drpy_deg).max() > 5.0
    ):
        raise AfpInputError(
            f"cell.part.pose_error: dp_W needs 3 values in [-0.05, 0.05] m and drpy_deg 3 "
            f"in [-5, 5]° (a part off its nominal pose, not another placement; got {e.dp_W} "
            f"and {e.drpy_deg})"
        )
    modulus = config.part.hydroelastic_modulus
    if not (np.isfinite(modulus) and (modulus == 0.0 or 1e4 <= modulus <= 1e11)):
        raise AfpInputError(
            f"cell.part.hydroelastic_modulus = {modulus!r} must be 0 (rigid) or in [1e4, 1e11] Pa"
        )
    t = config.part.compliant_layer_thickness
    if not (np.isfinite(t) and 0.001 <= t <= 0.05):
        raise AfpInputError(
            f"cell.part.compliant_layer_thickness = {t!r} must be in [0.001, 0.05] m"
        )
    config.joint_friction.validate()
    config.payload.validate()
    config.identified.validate()
    if config.payload.mass > 0 and not config.with_head:
        raise AfpInputError("cell.payload.mass > 0 needs the head (cell.with_head: true)")
    if config.joint_damping and (
        len(config.joint_damping) != 6 or any(d < 0 for d in config.joint_damping)
    ):
        raise AfpInputError(
            f"cell.joint_damping = {config.joint_damping} must be empty or 6 values ≥ 0"
        )


def part_stl_path(part: PartConfig) -> Path:
    """The part file. A relative path names a file of the project (the bundled
    `data/blade_section.stl`, which every saved config refers to) if the project has one
    there, else a file in the current directory."""
    path = Path(part.stl).expanduser()
    if path.is_absolute():
        return path
    bundled = PROJECT_ROOT / path
    return bundled if bundled.exists() else Path.cwd() / path


def missing_part_message(part: PartConfig, field_name: str = "cell.part.stl") -> str:
    """What `part_stl_path` looked for, for a file that is not there."""
    path = Path(part.stl).expanduser()
    if path.is_absolute():
        return f"{field_name}: {path}: file not found"
    return (
        f"{field_name}: {part.stl}: file not found (looked in the project root "
        f"{PROJECT_ROOT} and the current directory {Path.cwd()})"
    )


def planning_pose(config: CellConfig) -> RigidTransform:
    """The part's pose the courses are planned on: as registered by touch
    (`cell.identified.part_p_WP`) if it was, else its placement."""
    ident = config.identified
    if ident.has_part_pose():
        R = RollPitchYaw(np.radians(ident.part_rpy_WP_deg)).ToRotationMatrix()
        return RigidTransform(R, np.asarray(ident.part_p_WP, dtype=float))
    return config.part.placement.X_WP()
