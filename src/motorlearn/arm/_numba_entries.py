"""The arm's terms of eq. 2.1 as numba first-class functions, for the kernels still written in
numba (MOSAIC's modules until they cimport ``motorlearn.arm._kernels``): the transcription of
``_kernels.pyx``'s ``arm_terms`` and ``ik_rows``, same operations in the same order."""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit, types


@njit(cache=True, inline="always")
def _arm_terms(par, q1, q2, qd1, qd2):
    l1 = par[0]
    l2 = par[1]
    c1 = math.cos(q1)
    s1 = math.sin(q1)
    c12 = math.cos(q1 + q2)
    s12 = math.sin(q1 + q2)
    px = par[8] + par[0] * c1 + par[1] * c12
    py = par[9] + par[0] * s1 + par[1] * s12
    w12 = qd1 + qd2
    lc1 = par[2]
    lc2 = par[3]
    m1 = par[4]
    m2 = par[5]
    a1 = par[6] + par[7] + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2)
    a2 = m2 * l1 * lc2
    a3 = par[7] + m2 * lc2 * lc2
    c2 = math.cos(q2)
    h = par[5] * par[0] * par[3] * math.sin(q2)
    return (px, py, -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12,
            -l1 * c1 * qd1 - l2 * c12 * w12, -l2 * c12 * w12,
            -l1 * s1 * qd1 - l2 * s12 * w12, -l2 * s12 * w12,
            a1 + 2.0 * a2 * c2, a3 + a2 * c2, a3,
            -h * qd2, -h * (qd1 + qd2), h * qd1, 0.0)  # fmt: skip


@njit(cache=True)
def _ik_batch(par, p, elbow_sign):
    l1 = par[0]
    l2 = par[1]
    out = np.empty((p.shape[0], 2))
    for i in range(p.shape[0]):
        dx = p[i, 0] - par[8]
        dy = p[i, 1] - par[9]
        c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if c2 > 1.0 + 1e-12 or c2 < -1.0 - 1e-12 or not (c2 == c2):
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            continue
        c2 = min(1.0, max(-1.0, c2))
        q2 = elbow_sign * math.acos(c2)
        q1 = math.atan2(dy, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        if q1 > math.pi:
            q1 -= 2.0 * math.pi
        elif q1 <= -math.pi:
            q1 += 2.0 * math.pi
        out[i, 0] = q1
        out[i, 1] = q2
    return out


_f8 = types.float64
ARM_TERMS_SIGNATURE = types.UniTuple(_f8, 17)(types.float64[::1], _f8, _f8, _f8, _f8)
IK_SIGNATURE = types.float64[:, ::1](types.float64[::1], types.float64[:, ::1], _f8)


@njit(ARM_TERMS_SIGNATURE, cache=True)
def arm_terms_entry(par, q1, q2, qd1, qd2):
    """Every term of eq. 2.1 at one state (``_kernels.arm_terms``), as a first-class function."""
    return _arm_terms(par, q1, q2, qd1, qd2)


@njit(IK_SIGNATURE, cache=True)
def ik_entry(par, p, elbow_sign):
    """Inverse kinematics (``_kernels.ik_batch``), as a first-class function."""
    return _ik_batch(par, p, elbow_sign)


ARM_KERNELS = ((arm_terms_entry,), (ik_entry,))
"""The arm's entry points as numba first-class functions (1-tuples)."""

warnings.filterwarnings("ignore", message="First-class function type", module="numba")
ARM_KERNELS_TYPE = types.Tuple((types.UniTuple(types.FunctionType(ARM_TERMS_SIGNATURE), 1),
                                types.UniTuple(types.FunctionType(IK_SIGNATURE), 1)))  # fmt: skip
"""numba's type of :data:`ARM_KERNELS`."""
