"""The F/T sensor's per-sample arithmetic as one compiled kernel (numba, cached on disk).

`ForceTorqueSensor` (ft_sensor.py) reads the plant's reaction wrench, pose, velocity and
acceleration of the head, calls `ft_measurement` once a sample, and its four outputs are
slices of the result. The numpy methods of the sensor (`_ideal` and the output calcs)
are the reference the tests compare this kernel with (tests/cell/test_ft_kernel.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Layout of the result: wrench_S [F; M] (6), R_WS row-major (9), wrench_W (6), |F|, f_n.
WRENCH_S, R_WS, WRENCH_W, MAGNITUDE, NORMAL = slice(0, 6), slice(6, 15), slice(15, 21), 21, 22
SIZE = 23


@njit(cache=True)
def _mat_vec(R, x):
    out = np.empty(3)
    for i in range(3):
        out[i] = R[i, 0] * x[0] + R[i, 1] * x[1] + R[i, 2] * x[2]
    return out


@njit(cache=True)
def _mat_t_vec(R, x):
    out = np.empty(3)
    for i in range(3):
        out[i] = R[0, i] * x[0] + R[1, i] * x[1] + R[2, i] * x[2]
    return out


@njit(cache=True)
def _cross(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def ft_measurement(
    coeffs, R_WB, R_BS, weight_W, p_SCm, inertia, w_W, A_W, M, mc, normal_W, has_normal
):
    """The ideal compensated contact wrench on the tool and the sensor's outputs.

    coeffs: the weld's reaction [M_r; F_r] at S in S; R_WB: the head body's orientation;
    R_BS: S in the body; weight_W = m_tool g_W; p_SCm: the tool's COM in S; with
    `inertia`: w_W the body's angular velocity and A_W its spatial acceleration
    [α; a] in W, M the tool's spatial inertia about So in S ([rot; trans] rows/cols),
    mc = m_tool p_SCm. normal_W: the desired outward normal (has_normal False: −z of S).
    All-zero reactions (before the plant's first step) read as no contact.
    """
    out = np.zeros(SIZE)
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = R_WB[i, 0] * R_BS[0, j] + R_WB[i, 1] * R_BS[1, j] + R_WB[i, 2] * R_BS[2, j]
            out[6 + 3 * i + j] = R[i, j]
    loaded = False
    for k in range(6):
        if coeffs[k] != 0.0:
            loaded = True
    if loaded:
        w_S = _mat_t_vec(R, weight_W)
        moment = _cross(p_SCm, w_S)
        for k in range(3):
            out[k] = -coeffs[3 + k] - w_S[k]
            out[3 + k] = -coeffs[k] - moment[k]
        if inertia:
            w = _mat_t_vec(R, w_W)
            A_S = np.empty(6)
            A_S[:3] = _mat_t_vec(R, A_W[:3])
            A_S[3:] = _mat_t_vec(R, A_W[3:])
            MA = np.empty(6)
            for i in range(6):
                s = 0.0
                for j in range(6):
                    s += M[i, j] * A_S[j]
                MA[i] = s
            centripetal = _cross(w, _cross(w, mc))
            gyroscopic = _cross(w, _mat_vec(M[:3, :3], w))
            for k in range(3):
                out[k] += MA[3 + k] + centripetal[k]
                out[3 + k] += MA[k] + gyroscopic[k]
    F_W = _mat_vec(R, out[0:3])
    out[15:18] = F_W
    out[18:21] = _mat_vec(R, out[3:6])
    out[21] = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    if has_normal:
        n = normal_W
    else:
        n = np.array([-R[0, 2], -R[1, 2], -R[2, 2]])
    out[22] = n[0] * F_W[0] + n[1] * F_W[1] + n[2] * F_W[2]
    return out
