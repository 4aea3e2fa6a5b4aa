"""A hyperelastic finite-element model of the compaction roller pressed on a rigid flat
(felupe), to check Drake's hydroelastic roller against (docs/compaction_check.md).

The roller's cross-section in plane strain: an elastomer annulus (outer radius R, bonded to
a rigid core of radius r_core) of a nearly incompressible Neo-Hookean solid (E, ν), its
core pushed down by δ onto a rigid frictionless plane (felupe's `ContactRigidPlane`,
penalty-based). Per unit width the model gives the force, the contact length (between the
surface nodes the plane pushes and their first neighbours it does not, halfway) and the
pressure along it (each node's force over its share of the deformed surface); times the
roller's width, the force. Plane strain leaves the
width out: the pressure is the same across it, the roller's free ends' bulging is not
modelled.

Quadrilaterals, refined towards the outer surface radially and towards the contact
circumferentially; units mm, N, MPa inside, SI outside. Checked against the 2-D Hertz
solution of a cylinder on a rigid plane (tests/cell/test_roller_fe.py) and for mesh
convergence (docs/compaction_check.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import felupe as fem
import numpy as np

from afp_drake.errors import AfpInputError


@dataclass(frozen=True)
class FeRoller:
    """The roller of the FE model (SI units)."""

    radius: float  # m, the elastomer's outer radius
    core_radius: float  # m, the rigid core's radius (the elastomer is bonded to it)
    width: float  # m
    youngs_modulus: float  # Pa
    poisson_ratio: float = 0.475

    def validate(self) -> None:
        if not (0 < self.core_radius < self.radius and self.width > 0):
            raise AfpInputError(
                f"FE roller: need 0 < core_radius ({self.core_radius}) < radius "
                f"({self.radius}) and width ({self.width}) > 0 m"
            )
        if not (self.youngs_modulus > 0 and 0 <= self.poisson_ratio < 0.5):
            raise AfpInputError(
                f"FE roller: need E > 0 (got {self.youngs_modulus} Pa) and 0 ≤ ν < 0.5 "
                f"(got {self.poisson_ratio})"
            )


@dataclass
class FeCurve:
    """The FE press, increment by increment (SI units; forces for the roller's width)."""

    delta: np.ndarray  # m, the core's travel past the first touch
    force: np.ndarray  # N
    contact_length: np.ndarray  # m, along the rolling direction
    peak_pressure: np.ndarray  # Pa
    mean_pressure: np.ndarray  # Pa, force / (contact length × width)
    #: per increment: the pressed surface nodes' positions along the rolling direction
    #: (m) and their pressure (Pa)
    profiles: list[tuple[np.ndarray, np.ndarray]]
    max_penetration: float  # m, of the penalty contact at the last increment

    def at_force(self, force: float) -> dict:
        """Every figure interpolated at `force` (N); an error past the curve's end."""
        if not (self.force[0] <= force <= self.force[-1]):
            raise AfpInputError(
                f"the FE press reached {self.force[-1]:.3g} N; {force:g} N is past it "
                "(a larger delta_max)"
            )
        return {
            name: float(np.interp(force, self.force, getattr(self, name)))
            for name in ("delta", "contact_length", "peak_pressure", "mean_pressure")
        } | {"force": float(force)}

    def stiffness_at(self, force: float) -> float:
        """dF/dδ at `force` (N/m), from the increments either side."""
        k = np.gradient(self.force, self.delta)
        return float(np.interp(force, self.force, k))


def _annulus(R: float, r: float, n_r: int, n_t: int) -> fem.Mesh:
    """Quadrilaterals of the annulus, refined radially towards R and circumferentially
    towards the bottom (θ = −90°, where the plane touches)."""
    rr = r + (R - r) * (1.0 - (1.0 - np.linspace(0.0, 1.0, n_r + 1)) ** 1.5)
    s = np.linspace(-1.0, 1.0, n_t + 1)[:-1]
    theta = -np.pi / 2 + np.pi * (0.25 * s + 0.75 * s**3)
    points = np.array([[ri * np.cos(t), ri * np.sin(t)] for ri in rr for t in theta])
    i, j = np.meshgrid(np.arange(n_r), np.arange(n_t), indexing="ij")
    a = (i * n_t + j).ravel()
    b = (i * n_t + (j + 1) % n_t).ravel()
    c = ((i + 1) * n_t + (j + 1) % n_t).ravel()
    d = ((i + 1) * n_t + j).ravel()
    return fem.Mesh(points, np.c_[a, d, c, b], "quad")  # counter-clockwise


def press_fe(
    roller: FeRoller,
    delta_max: float,
    increments: int = 20,
    n_r: int = 16,
    n_t: int = 320,
    penalty: float = 100.0,
) -> FeCurve:
    """Pushes the roller's core `delta_max` (m) down onto the plane in `increments`."""
    roller.validate()
    R, r = roller.radius * 1e3, roller.core_radius * 1e3  # mm
    E = roller.youngs_modulus * 1e-6  # MPa
    nu = roller.poisson_ratio
    mesh = _annulus(R, r, n_r, n_t)
    # The plane's reference point, off the roller (only its height matters).
    mesh.update(points=np.vstack([mesh.points, [3.0 * R, -R]]), cells=mesh.cells)
    n = mesh.npoints
    u = fem.FieldPlaneStrain(fem.RegionQuad(mesh), dim=2)
    field = fem.FieldContainer([u])
    mu, bulk = E / (2 * (1 + nu)), E / (3 * (1 - 2 * nu))
    solid = fem.SolidBody(fem.NeoHooke(mu=mu, bulk=bulk), field)
    radius = np.hypot(*mesh.points.T)
    outer = np.flatnonzero((np.abs(radius - R) < 1e-9 * R) & (mesh.points[:, 1] < -0.2 * R))
    core = np.abs(radius - r) < 1e-9 * R
    core[-1] = False
    plane = np.zeros(n, dtype=bool)
    plane[-1] = True
    contact = fem.ContactRigidPlane(
        field, outer, n - 1, normal=[0.0, 1.0], multiplier=penalty, items=[solid]
    )
    boundaries = {
        "core_x": fem.Boundary(u, mask=core, skip=(0, 1)),
        "core_y": fem.Boundary(u, mask=core, skip=(1, 0)),
        "plane": fem.Boundary(u, mask=plane),
    }
    travel = np.linspace(0.0, -delta_max * 1e3, increments + 1)
    rows = []

    def record(i, j, substep):
        f = np.asarray(solid.results.force.toarray()).reshape(-1, 2)
        x = mesh.points + u.values
        # At equilibrium the solid's internal force at a constrained node is the external
        # force there: the plane's push at the surface nodes (+y), the core's at the core.
        push = f[outer, 1]  # N/mm
        order = np.argsort(x[outer, 0])
        xs, fs = x[outer, 0][order], push[order]
        pressed = fs > 1e-6 * max(float(fs.max()), 1e-30)
        share = np.gradient(xs)  # each node's share of the surface (mm)
        p = np.where(pressed, fs / np.maximum(share, 1e-12), 0.0)  # MPa
        length = 0.0
        if pressed.sum() > 1:  # the edges halfway to the first nodes not pressed
            k = np.flatnonzero(pressed)
            lo = 0.5 * (xs[max(k[0] - 1, 0)] + xs[k[0]])
            hi = 0.5 * (xs[k[-1]] + xs[min(k[-1] + 1, len(xs) - 1)])
            length = float(hi - lo)
        force = float(-f[core, 1].sum())  # N/mm, what the core presses with
        rows.append((-travel[j], force, length, float(p.max()), xs[pressed], p[pressed]))
        record.penetration = float(max(0.0, -(x[outer, 1] + R).min()))

    record.penetration = 0.0
    step = fem.Step([solid, contact], ramp={boundaries["core_y"]: travel}, boundaries=boundaries)
    # felupe's plugins: called after each converged increment
    fem.Job(
        [step],
        plugins=[lambda context, state: record(state.stepnumber, state.substepnumber, None)],
    ).evaluate(tol=1e-8, verbose=0)
    delta, force, length, peak, xs, ps = (list(c) for c in zip(*rows, strict=True))
    w = roller.width * 1e3
    force = np.array(force) * w
    length = np.array(length)
    mean = np.divide(force, length * w, out=np.zeros_like(force), where=length > 0)
    return FeCurve(
        delta=np.array(delta) * 1e-3,
        force=force,
        contact_length=length * 1e-3,
        peak_pressure=np.array(peak) * 1e6,
        mean_pressure=mean * 1e6,
        profiles=[(np.asarray(x) * 1e-3, np.asarray(p) * 1e6) for x, p in zip(xs, ps, strict=True)],
        max_penetration=record.penetration * 1e-3,
    )
