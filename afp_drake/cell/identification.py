"""Identification of the cell from what its sensors give (the fits of commissioning).

* `fit_tool_load`: the tool load the F/T sensor carries and the sensor's offsets, by
  linear least squares over K static poses in free air. With the sensor's tool model
  removing the nominal weight w_nom, the reading at pose k (gravity g_S,k in S at time t_k) is

      F_k = Δm g_S,k + b_F + d_F t_k,      M_k = Δh × g_S,k + b_M,

  linear in θ = [Δm, Δh (3), b_F (3), d_F (3), b_M (3)]: the load beyond the nominal
  (mass Δm, first moment of mass Δh = Σ m c about S), the force offset b_F and its drift
  d_F, the torque offset b_M. The identified tool is m = m_nom + Δm, c = (m_nom c_nom +
  Δh) / m.
* `fit_joint_friction`: per joint, from the residual torque r = τ − τ_model(q, v, v̇) at
  constant speeds (the drives' torque minus the rigid-body model's inverse dynamics),

      r(v) = F_v v + [F_c + (F_s − F_c) exp(−(v / v_s)²)] sign(v),

  linear in (F_v, F_c, F_s − F_c) for each v_s of a grid; the v_s of least residual wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from afp_drake.errors import AfpInputError

#: The unknowns of the tool-load fit, in θ's order.
TOOL_LOAD_UNKNOWNS = (
    ["dm"]
    + [f"dh_{a}" for a in "xyz"]
    + [f"bF_{a}" for a in "xyz"]
    + [f"dF_{a}" for a in "xyz"]
    + [f"bM_{a}" for a in "xyz"]
)


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def tool_load_regressor(g_S: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The (6K × 13) regressor of the tool-load fit for gravity g_S (K × 3, m/s², in S)
    and the times t (K, s) of the K readings."""
    g_S = np.atleast_2d(g_S)
    t = np.ravel(t)
    if len(t) != len(g_S):
        raise AfpInputError(f"tool-load regressor: {len(g_S)} gravity vectors, {len(t)} times")
    rows = []
    for g, tk in zip(g_S, t, strict=True):
        A = np.zeros((6, 13))
        A[:3, 0] = g
        A[:3, 4:7] = np.eye(3)
        A[:3, 7:10] = np.eye(3) * tk
        A[3:, 1:4] = -_skew(g)  # Δh × g = −g × Δh
        A[3:, 10:] = np.eye(3)
        rows.append(A)
    return np.vstack(rows)


def condition_number(A: np.ndarray) -> float:
    """The condition number of A with each column scaled to unit norm (units apart)."""
    norms = np.linalg.norm(A, axis=0)
    if (norms == 0).any():
        return math.inf
    return float(np.linalg.cond(A / norms))


@dataclass
class ToolLoadFit:
    mass: float  # kg, the tool on the sensor
    p_SToolcm: np.ndarray  # m, its centre of mass in S
    force_offset: np.ndarray  # N, b_F in S
    force_drift: np.ndarray  # N/s, d_F in S
    torque_offset: np.ndarray  # N·m, b_M in S
    condition: float  # of the column-scaled regressor
    residual_rms: np.ndarray  # [force N, torque N·m] RMS of the fit's residuals
    sigma: np.ndarray  # 1σ of θ from the residuals (TOOL_LOAD_UNKNOWNS order)


def fit_tool_load(
    g_S: np.ndarray,
    wrench_S: np.ndarray,
    t: np.ndarray,
    nominal_mass: float,
    nominal_com: np.ndarray,
    max_condition: float = 100.0,
) -> ToolLoadFit:
    """Least squares of the tool load and the sensor's offsets (module doc) from K mean
    readings `wrench_S` (K × 6, [F; M] in S, nominal weight removed) at gravity `g_S`
    (K × 3) and times `t` (K). Raises AfpInputError if the poses cannot tell the unknowns
    apart (fewer than 4 poses, or a condition number above `max_condition`)."""
    wrench_S = np.atleast_2d(wrench_S)
    K = len(wrench_S)
    if K < 4:
        raise AfpInputError(
            f"tool-load identification: {K} poses; it needs at least 4 tool orientations "
            "(13 unknowns, 6 readings a pose; commission.load_poses)"
        )
    A = tool_load_regressor(g_S, t)
    y = np.ravel(wrench_S)
    cond = condition_number(A)
    if not np.isfinite(cond) or cond > max_condition:
        raise AfpInputError(
            f"tool-load identification: the poses' regressor has condition number {cond:.3g} "
            f"(> {max_condition:g}): the tool orientations do not tell load and offsets "
            "apart; turn the wrist further between poses (commission.load_wrist)"
        )
    theta = np.linalg.lstsq(A, y, None)[0]
    res = (y - A @ theta).reshape(K, 6)
    dof = max(1, A.shape[0] - A.shape[1])
    s2 = float(res.ravel() @ res.ravel()) / dof
    sigma = np.sqrt(np.diag(s2 * np.linalg.inv(A.T @ A)))
    mass = float(nominal_mass + theta[0])
    h = nominal_mass * np.asarray(nominal_com) + theta[1:4]
    return ToolLoadFit(
        mass=mass,
        p_SToolcm=h / mass,
        force_offset=theta[4:7],
        force_drift=theta[7:10],
        torque_offset=theta[10:],
        condition=cond,
        residual_rms=np.array(
            [np.sqrt(np.mean(res[:, :3] ** 2)), np.sqrt(np.mean(res[:, 3:] ** 2))]
        ),
        sigma=sigma,
    )


@dataclass
class FrictionFit:
    coulomb: np.ndarray  # F_c per joint, N·m
    static: np.ndarray  # F_s per joint, N·m
    viscous: np.ndarray  # F_v per joint, N·m·s/rad
    stribeck_velocity: np.ndarray  # v_s per joint, rad/s
    residual_rms: np.ndarray  # per joint, N·m


#: The grid of Stribeck velocities the friction fit tries (rad/s).
STRIBECK_GRID = np.geomspace(0.005, 0.3, 40)


def fit_joint_friction(v: np.ndarray, r: np.ndarray, min_speeds: int = 3) -> FrictionFit:
    """The friction model per joint (module doc) from mean velocities `v` and residual
    torques `r` (N × n, one row per constant-speed segment). Each joint needs at least
    `min_speeds` distinct speeds in each direction."""
    v = np.atleast_2d(v)
    r = np.atleast_2d(r)
    n = v.shape[1]
    out = {k: np.zeros(n) for k in ("coulomb", "static", "viscous", "stribeck_velocity", "rms")}
    for j in range(n):
        vj, rj = v[:, j], r[:, j]
        for name, count in (("positive", np.sum(vj > 0)), ("negative", np.sum(vj < 0))):
            if count < min_speeds:
                raise AfpInputError(
                    f"friction identification: joint {j + 1} ran at fewer than {min_speeds} "
                    f"{name} speeds; it needs {min_speeds} or more each way "
                    "(commission.friction_speeds)"
                )
        s = np.sign(vj)
        best = None
        for vs in STRIBECK_GRID:
            stribeck = np.exp(-((vj / vs) ** 2))
            if stribeck.max() < 0.05:  # the data cannot see a breakaway this narrow
                continue
            A = np.column_stack([vj, s, s * stribeck])
            x = np.linalg.lstsq(A, rj, None)[0]
            err = float(np.sqrt(np.mean((rj - A @ x) ** 2)))
            if x[2] >= 0 and (best is None or err < best[0]):
                best = (err, vs, x)
        if best is None:  # no breakaway above the sliding friction: a Coulomb + viscous fit
            A = np.column_stack([vj, s])
            x2 = np.linalg.lstsq(A, rj, None)[0]
            best = (float(np.sqrt(np.mean((rj - A @ x2) ** 2))), STRIBECK_GRID[0], [*x2, 0.0])
        err, vs, x = best
        out["viscous"][j], out["coulomb"][j] = x[0], x[1]
        out["static"][j] = x[1] + x[2]
        out["stribeck_velocity"][j] = vs
        out["rms"][j] = err
    return FrictionFit(
        coulomb=out["coulomb"],
        static=out["static"],
        viscous=out["viscous"],
        stribeck_velocity=out["stribeck_velocity"],
        residual_rms=out["rms"],
    )
