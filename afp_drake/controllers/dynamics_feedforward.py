"""Feed-forward of the reference's rigid-body dynamics (docs/design.md §3.13): the torque the
controller's model needs to follow q_d(t) exactly, beside the paper's blocks, off by
default (`controller.dynamics_feedforward`).

    τ_ff(t) = M(q_d) q̈_d + C(q_d, q̇_d) q̇_d + D q̇_d

(gravity is left out: the mixer's g(q) already carries it, on the measured q). The paper's
PID has no term for the reference's acceleration and Coriolis torque nor for the joints'
damping at speed: at 100 mm/s joint 1 runs at 0.9 rad/s, where its damping alone asks for
14 N·m, which the PID and the position net then make up from the error they see (a lag along
the feed). The reference is planned before the run, so the feed-forward is computed before
it too, on the model only (never the plant), and played back by a `TrajectorySource`: the
loop pays nothing per step for it.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from afp_drake.controllers._common import joint_damping
from afp_drake.errors import AfpInputError

__all__ = [
    "SAMPLE_PERIOD",
    "dynamics_feedforward_source",
    "inverse_dynamics",
    "joint_damping",
    "reference_torque",
    "sample_times",
]

#: s, the longest interval between two samples of τ_ff (first-order hold between them);
#: every knot of q_d is a sample too. tests/controllers/test_dynamics_feedforward.py holds
#: the hold's error against the exact τ_ff.
SAMPLE_PERIOD = 0.005


def inverse_dynamics(
    model: MultibodyPlant, context, q: np.ndarray, v: np.ndarray, a: np.ndarray, damping
) -> np.ndarray:
    """M(q) a + C(q, v) v + D v of the model (no gravity), N·m."""
    model.SetPositions(context, q)
    model.SetVelocities(context, v)
    return model.CalcMassMatrix(context) @ a + model.CalcBiasTerm(context) + damping * v


def sample_times(q_d: PiecewisePolynomial, period: float = SAMPLE_PERIOD) -> np.ndarray:
    """The knots of q_d with the intervals between them cut to at most `period`."""
    if not (np.isfinite(period) and period > 0):
        raise AfpInputError(f"dynamics feed-forward: sample period {period!r} must be > 0 s")
    knots = np.asarray(q_d.get_segment_times(), dtype=float)
    if not np.isfinite(knots).all():
        raise AfpInputError(
            "dynamics feed-forward: q_d needs finite segment times (a planned trajectory, "
            "not a constant)"
        )
    pieces = [knots[:1]]
    for t0, t1 in zip(knots[:-1], knots[1:], strict=True):
        k = max(1, int(np.ceil((t1 - t0) / period - 1e-9)))
        pieces.append(np.linspace(t0, t1, k + 1)[1:])
    return np.concatenate(pieces)


def reference_torque(
    model: MultibodyPlant, q_d: PiecewisePolynomial, period: float = SAMPLE_PERIOD
) -> PiecewisePolynomial:
    """τ_ff(t) of the model along q_d, first-order hold over `sample_times`; past q_d's
    end, zero (the source holds q_d at rest there)."""
    n = model.num_velocities()
    if q_d.rows() != model.num_positions() or q_d.cols() != 1 or n != model.num_positions():
        raise AfpInputError(
            f"dynamics feed-forward: q_d has {q_d.rows()} rows; the model has "
            f"{model.num_positions()} positions and {n} velocities (a joint-space model needs "
            "them equal)"
        )
    times = sample_times(q_d, period)
    v_d = q_d.derivative(1)
    Q, V, A = (p.vector_values(times) for p in (q_d, v_d, q_d.derivative(2)))
    not_finite = ~np.isfinite(np.vstack([Q, V, A])).all(axis=0)  # per sample time
    if not_finite.any():
        k = int(np.flatnonzero(not_finite)[0])
        raise AfpInputError(
            f"dynamics feed-forward: q_d or its derivatives are not finite at t = {times[k]:g} s"
        )
    context = model.CreateDefaultContext()
    damping = joint_damping(model)
    tau = np.empty((n, len(times)))
    for k in range(len(times)):
        tau[:, k] = inverse_dynamics(model, context, Q[:, k], V[:, k], A[:, k], damping)
    # Past its end the q_d source holds q_d with q̇_d = 0 (TrajectorySource zeroes the
    # derivatives beyond the trajectory; a spline's q̈_d need not be zero at its end): the
    # torque that holds it at rest, zero without gravity, one period on.
    times, tau = np.append(times, times[-1] + period), np.column_stack([tau, np.zeros(n)])
    if not np.isfinite(tau).all():
        raise AfpInputError("dynamics feed-forward: the model gave a non-finite torque on q_d")
    return PiecewisePolynomial.FirstOrderHold(times, tau)


def dynamics_feedforward_source(
    model: MultibodyPlant, q_d: PiecewisePolynomial, period: float = SAMPLE_PERIOD
) -> TrajectorySource:
    """The block: a TrajectorySource of `reference_torque` (output port 0, τ_ff in N·m,
    the model's velocity order; held at its end value after q_d ends)."""
    return TrajectorySource(reference_torque(model, q_d, period))
