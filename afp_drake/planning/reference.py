"""The timed Cartesian reference of the roller contact frame C (docs/design.md §4–5).

A reference is a sequence of segments, each a pose X_WC(t) over [t0, t1]:

* free motion (approach, transfer): straight line and slerp under a quintic time scaling
  (zero velocity and acceleration at both ends, so position, velocity and acceleration
  are continuous);
* descent / retract: along the surface normal, same time scaling;
* course: the tool on the surface at constant feed rate, with a smooth ramp from rest to
  the feed rate and back (quintic smooth-step in velocity) so q̇_d stays continuous;
* hold: a constant pose.

On the course the tool's z axis is the inward normal (φ = π/2) and its x axis the feed
direction (or its opposite: the roller is symmetric about its axle, and the LWA 4P's
±170° wrist reaches only one of the two for a given course; `CourseSegment.flip_yaw`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from itertools import pairwise

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from afp_drake.errors import AfpInputError
from afp_drake.planning.kinematics import R_WC_from_normal_tangent


class Phase(IntEnum):
    """What the tool is doing; logged and used for metrics (contact phase = COURSE)."""

    HOLD = 0
    APPROACH = 1
    DESCENT = 2
    COURSE = 3
    RETRACT = 4
    TRANSFER = 5
    #: At rest at a course's end, still pressing, while the force set-point ramps down
    #: (the controlled unload before the retract).
    UNLOAD = 6
    #: At rest on a course's start, the roller touched down on the surface: C's reference
    #: sinks to the compression while the force set-point ramps up (the controlled landing
    #: before the feed).
    LAND = 7
    #: The touch-down before a landing: the last few mm along the normal onto the course's
    #: start, force-guarded (contact detection armed, the set-point at the unload force).
    TOUCHDOWN = 8


def quintic(tau: np.ndarray | float):
    """Smooth step s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1] and its first two derivatives."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return s, ds, dds


class CoursePath:
    """A course as a continuous curve on the surface: natural cubic splines (straight
    at their ends) of position and normal over arc length (from the planner's resampled
    points), in world.

    Args:
        points_W (N×3), normals_W (N×3, out of the part): the course in world.
        name: e.g. "T01".
    """

    def __init__(self, points_W: np.ndarray, normals_W: np.ndarray, name: str = "course"):
        p = np.asarray(points_W, dtype=float)
        n = np.asarray(normals_W, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or n.shape != p.shape:
            raise AfpInputError(
                f"course {name}: points and normals must both be N×3 (got {p.shape}, {n.shape})"
            )
        if len(p) < 2:
            raise AfpInputError(f"course {name}: needs at least 2 points (got {len(p)})")
        if not (np.isfinite(p).all() and np.isfinite(n).all()):
            raise AfpInputError(f"course {name}: non-finite point or normal")
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        keep = np.concatenate([[True], steps > 1e-9])
        p, n = p[keep], n[keep]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        self.name = name
        self.length = float(s[-1])
        self.s_knots = s
        self.points_W = p
        self.normals_W = n / np.linalg.norm(n, axis=1, keepdims=True)
        self._p = CubicSpline(s, p, bc_type="natural")  # along axis 0
        self._n = CubicSpline(s, self.normals_W, bc_type="natural")
        self._dp = self._p.derivative()

    def reversed(self) -> CoursePath:
        return CoursePath(self.points_W[::-1], self.normals_W[::-1], self.name)

    def trimmed(self, margin: float) -> CoursePath:
        """The course without `margin` (m) at each end (the roller, Ø50 × 30 mm, cannot lay
        tow right up to a part edge without hanging over it)."""
        if margin <= 0:
            return self
        if 2 * margin >= self.length:
            raise AfpInputError(
                f"course {self.name}: {self.length * 1e3:.1f} mm long, too short to trim "
                f"{margin * 1e3:.1f} mm off each end"
            )
        inner = self.s_knots[(self.s_knots > margin) & (self.s_knots < self.length - margin)]
        s = np.concatenate([[margin], inner, [self.length - margin]])
        p, n, _ = self.at(s)
        return CoursePath(p, n, self.name)

    def at(self, s: np.ndarray | float):
        """(p, n, t) at arc length s: position, unit outward normal, unit feed tangent."""
        s = np.clip(s, 0.0, self.length)
        p = self._p(s)
        n = self._n(s)
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        t = self._dp(s)
        t = t - np.sum(t * n, axis=-1, keepdims=True) * n
        t = t / np.linalg.norm(t, axis=-1, keepdims=True)
        return p, n, t


def tool_rotation(n_W: np.ndarray, t_W: np.ndarray, flip_yaw: bool) -> RotationMatrix:
    return R_WC_from_normal_tangent(n_W, -t_W if flip_yaw else t_W)


@dataclass
class Segment:
    """A piece of the reference over [t0, t1]."""

    t0: float
    t1: float
    phase: Phase
    course_index: int = -1

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def pose(self, t: float) -> RigidTransform:  # pragma: no cover - abstract
        raise NotImplementedError

    def velocity(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def contact_point(self, t: float) -> np.ndarray:
        """Where the roller should touch the part (on a course), else where C should be."""
        return self.pose(t).translation()

    def sample(self, times: np.ndarray):  # pragma: no cover - abstract
        """Vectorised poses at `times`: (p_WC (N×3), R_WC (N×3×3), contact point (N×3))."""
        raise NotImplementedError


@dataclass
class FreeMotionSegment(Segment):
    """Straight line from X_a to X_b with slerp, under quintic time scaling."""

    X_a: RigidTransform = None
    X_b: RigidTransform = None

    def _tau(self, t):
        # a zero-duration move is at its end at every time (one value per time sampled)
        return (t - self.t0) / self.duration if self.duration > 0 else np.full(np.shape(t), 1.0)

    def pose(self, t: float) -> RigidTransform:
        s, _, _ = quintic(self._tau(t))
        p = (1 - s) * self.X_a.translation() + s * self.X_b.translation()
        qa = self.X_a.rotation().ToQuaternion()
        qb = self.X_b.rotation().ToQuaternion()
        q = qa.slerp(float(s), qb)
        return RigidTransform(RotationMatrix(q), p)

    def velocity(self, t: float) -> np.ndarray:
        _, ds, _ = quintic(self._tau(t))
        return (self.X_b.translation() - self.X_a.translation()) * ds / max(self.duration, 1e-12)

    def sample(self, times: np.ndarray):
        s, _, _ = quintic(self._tau(np.asarray(times, dtype=float)))
        s = np.atleast_1d(s)
        pa, pb = self.X_a.translation(), self.X_b.translation()
        p = (1 - s)[:, None] * pa + s[:, None] * pb
        rotations = Rotation.from_matrix(
            [self.X_a.rotation().matrix(), self.X_b.rotation().matrix()]
        )
        R = Slerp([0.0, 1.0], rotations)(np.clip(s, 0.0, 1.0)).as_matrix()
        return p, R, p.copy()


@dataclass
class HoldSegment(Segment):
    X: RigidTransform = None

    def pose(self, t: float) -> RigidTransform:
        return self.X

    def velocity(self, t: float) -> np.ndarray:
        return np.zeros(3)

    def sample(self, times: np.ndarray):
        n = len(times)
        p = np.tile(self.X.translation(), (n, 1))
        return p, np.tile(self.X.rotation().matrix(), (n, 1, 1)), p.copy()


@dataclass
class CourseSegment(Segment):
    """The tool on the course at feed rate v, ramping in and out over `ramp` seconds.

    C's reference sits `depth` inside the part along the normal: the compliant roller's
    compression at the desired force, so that pressing at f_d the position error along the
    normal is zero (the force controller sets the depth, the position controller must not
    fight it). The contact point itself stays on the surface.
    """

    path: CoursePath = None
    feed_rate: float = 0.01
    ramp: float = 0.3
    flip_yaw: bool = False
    depth: float = 0.0

    @staticmethod
    def ramp_for(length: float, feed_rate: float, ramp: float) -> float:
        """The ramp a course of `length` takes: `ramp`, or L/v on a course shorter than
        v·ramp (the two ramps then meet at mid-course, where the tool just reaches the
        feed rate; a longer ramp would make s(t) jump back there)."""
        return min(ramp, length / feed_rate)

    @staticmethod
    def duration_for(length: float, feed_rate: float, ramp: float) -> float:
        # Each ramp covers v·ramp/2 in `ramp` seconds: total = L/v + ramp.
        return length / feed_rate + CourseSegment.ramp_for(length, feed_rate, ramp)

    @property
    def feed_ramp(self) -> float:
        """The ramp this course takes (s), `ramp_for` its length."""
        return self.ramp_for(self.path.length, self.feed_rate, self.ramp)

    def arc_length(self, t: np.ndarray | float):
        """s(t) and ṡ(t): smooth-step velocity ramps at both ends, constant in between."""
        v, T, tr = self.feed_rate, self.duration, self.feed_ramp
        tau = np.asarray(t) - self.t0

        def ramp_dist(x):  # ∫₀ˣ v·smoothstep(u/tr) du
            u = np.clip(x / tr, 0.0, 1.0)
            return v * tr * (u**6 - 3 * u**5 + 2.5 * u**4) + v * np.maximum(x - tr, 0.0)

        s = np.where(
            tau <= T / 2, ramp_dist(tau), self.path.length - ramp_dist(np.maximum(T - tau, 0.0))
        )
        # (before the start and after the end: 0 and L, at rest; quintic holds its ends)
        sdot = v * np.minimum(quintic(tau / tr)[0], quintic((T - tau) / tr)[0])
        return s, sdot

    def pose(self, t: float) -> RigidTransform:
        s, _ = self.arc_length(t)
        p, n, tan = self.path.at(float(s))
        return RigidTransform(tool_rotation(n, tan, self.flip_yaw), p - self.depth * n)

    def contact_point(self, t: float) -> np.ndarray:
        s, _ = self.arc_length(t)
        return self.path.at(float(s))[0]

    def velocity(self, t: float) -> np.ndarray:
        s, sdot = self.arc_length(t)
        _, _, tan = self.path.at(float(s))
        return tan * float(sdot)

    def sample(self, times: np.ndarray):
        s, _ = self.arc_length(times)
        p, n, tan = self.path.at(np.atleast_1d(s))  # tan: unit, perpendicular to n
        z = -n
        x = -tan if self.flip_yaw else tan
        y = np.cross(z, x)
        R = np.stack([x, y, z], axis=2)  # columns x, y, z
        return p - self.depth * n, R, p


class CartesianReference:
    """A timed sequence of segments for the contact frame C."""

    def __init__(self, segments: list[Segment]):
        if not segments:
            raise AfpInputError("a reference needs at least one segment")
        for a, b in pairwise(segments):
            if abs(a.t1 - b.t0) > 1e-9:
                raise AfpInputError("reference segments must be contiguous in time")
        self.segments = segments
        self._t0 = np.array([s.t0 for s in segments])

    @property
    def start_time(self) -> float:
        return self.segments[0].t0

    @property
    def end_time(self) -> float:
        return self.segments[-1].t1

    def segment_indices(self, times) -> np.ndarray:
        """Index of the segment each time falls in (the first before the start, the last
        after the end)."""
        # (at most the last: no segment starts after every time)
        return np.maximum(np.searchsorted(self._t0, times, side="right") - 1, 0)

    def segment_at(self, t: float) -> Segment:
        return self.segments[int(self.segment_indices(t))]

    def pose(self, t: float) -> RigidTransform:
        return self.segment_at(t).pose(min(max(t, self.start_time), self.end_time))

    def velocity(self, t: float) -> np.ndarray:
        return self.segment_at(t).velocity(min(max(t, self.start_time), self.end_time))

    def phase(self, t: float) -> Phase:
        return self.segment_at(t).phase

    def course_segments(self) -> list[CourseSegment]:
        return [s for s in self.segments if isinstance(s, CourseSegment)]


def free_motion_duration(
    X_a: RigidTransform,
    X_b: RigidTransform,
    max_speed: float,
    max_angular_speed: float,
    min_duration: float,
) -> float:
    """Quintic scaling peaks at 1.875× the mean speed: size the time to stay under limits."""
    d = np.linalg.norm(X_b.translation() - X_a.translation())
    angle = X_a.rotation().InvertAndCompose(X_b.rotation()).ToAngleAxis().angle()
    return float(max(min_duration, 1.875 * d / max_speed, 1.875 * angle / max_angular_speed))
