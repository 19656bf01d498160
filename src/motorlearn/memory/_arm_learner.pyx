"""The trial-level learner's per-step arithmetic (:mod:`motorlearn.memory.arm`) as C, and its
two functions of the learner contract (``learning/contract.h``) for the control loop."""

from motorlearn.arm._kernels cimport ArmTerms, arm_ik, arm_terms
from motorlearn.learning.contract cimport ML_OK

import numpy as np


cdef void trial_step(const double *par, double elbow_sign, const double *x, const double *q,
                     const double *qd, const double *M, const double *B, const double *K,
                     const double *rest, double output, double baseline, double *out,
                     double *num, double *den) noexcept nogil:
    """One control step of TrialLevelLearner: τ̂_FF into ``out`` (2,) and (F · F_ref,
    |F_ref|²) of the regression into ``num``, ``den``, F_ref at the actual hand state; x (8,)
    the model input (p_d, v_d, a_d, F), q, qd actual joint angles and velocities, M, B, K
    (2, 2) and rest (2,) the reference field, output x_n, baseline 1.0 adds the arm's own
    inverse dynamics along the desired movement."""
    cdef ArmTerms t
    cdef double q1, q2, gx, gy, det, w1, w2, rx, ry, a1, a2
    arm_terms(par, q[0], q[1], 0.0, 0.0, &t)
    cdef double vx = t.j11 * qd[0] + t.j12 * qd[1]
    cdef double vy = t.j21 * qd[0] + t.j22 * qd[1]
    cdef double ax = x[4]
    cdef double ay = x[5]
    cdef double dx = t.px - rest[0]
    cdef double dy = t.py - rest[1]
    cdef double fx = M[0] * ax + M[1] * ay + B[0] * vx + B[1] * vy + K[0] * dx + K[1] * dy
    cdef double fy = M[2] * ax + M[3] * ay + B[2] * vx + B[3] * vy + K[2] * dx + K[3] * dy
    num[0] = x[6] * fx + x[7] * fy
    den[0] = fx * fx + fy * fy
    out[0] = 0.0
    out[1] = 0.0
    if output == 0.0 and baseline == 0.0:
        return
    if not arm_ik(par, x[0], x[1], elbow_sign, &q1, &q2):
        return  # unreachable desired position: no feed-forward
    arm_terms(par, q1, q2, 0.0, 0.0, &t)
    cdef double d11 = t.j11
    cdef double d12 = t.j12
    cdef double d21 = t.j21
    cdef double d22 = t.j22
    if output != 0.0:
        dx = x[0] - rest[0]
        dy = x[1] - rest[1]
        gx = M[0] * ax + M[1] * ay + B[0] * x[2] + B[1] * x[3] + K[0] * dx + K[1] * dy
        gy = M[2] * ax + M[3] * ay + B[2] * x[2] + B[3] * x[3] + K[2] * dx + K[3] * dy
        out[0] = output * (d11 * gx + d21 * gy)
        out[1] = output * (d12 * gx + d22 * gy)
    if baseline != 0.0:
        det = d11 * d22 - d12 * d21
        w1 = (d22 * x[2] - d12 * x[3]) / det            # θ̇_d = J⁻¹ v_d
        w2 = (-d21 * x[2] + d11 * x[3]) / det
        arm_terms(par, q1, q2, w1, w2, &t)
        rx = ax - (t.d11 * w1 + t.d12 * w2)
        ry = ay - (t.d21 * w1 + t.d22 * w2)
        a1 = (d22 * rx - d12 * ry) / det                # θ̈_d = J⁻¹ (a_d − J̇ θ̇_d)
        a2 = (-d21 * rx + d11 * ry) / det
        out[0] += t.i11 * a1 + t.i12 * a2 + t.c11 * w1 + t.c12 * w2
        out[1] += t.i12 * a1 + t.i22 * a2 + t.c21 * w1 + t.c22 * w2


def trial_learner_step(const double[::1] par, double elbow_sign, const double[::1] x,
                       const double[::1] q, const double[::1] qd, const double[:, ::1] M,
                       const double[:, ::1] B, const double[:, ::1] K, const double[::1] rest,
                       double output, double baseline, double[::1] out):
    """One control step of :class:`~motorlearn.memory.arm.TrialLevelLearner`: writes τ̂_FF
    into ``out`` (2,) and returns (F · F_ref, |F_ref|²) of the regression (see
    :func:`trial_step`); par the arm's (10,) parameters."""
    if (par.shape[0] != 10 or x.shape[0] != 8 or q.shape[0] != 2 or qd.shape[0] != 2
            or M.shape[0] * M.shape[1] != 4 or B.shape[0] * B.shape[1] != 4
            or K.shape[0] * K.shape[1] != 4 or rest.shape[0] != 2 or out.shape[0] != 2):
        raise ValueError("trial_learner_step: expected par (10,), x (8,), q, qd (2,), "
                         "M, B, K (2, 2), rest (2,), out (2,)")
    cdef double num, den
    trial_step(&par[0], elbow_sign, &x[0], &q[0], &qd[0], &M[0, 0], &B[0, 0], &K[0, 0],
               &rest[0], output, baseline, &out[0], &num, &den)
    return num, den


cdef struct TrialState:
    const double *par   # (10,) the arm's parameters
    const double *M     # (2, 2) the reference field
    const double *B
    const double *K
    const double *rest  # (2,)
    double *acc         # (7,) the learner's accumulators (TrialLevelLearner._acc)


cdef class TrialLearnerState:
    """The state behind a TrialLevelLearner's compiled functions: pointers to the arrays it
    holds (the arm's parameters, the reference field, the learner's accumulators ``acc``
    (7,) = [elbow sign, x_n, Σ F·F_ref, Σ |F_ref|², learned, steps, baseline])."""

    cdef TrialState s
    cdef object _keep

    def __init__(self, const double[::1] par, const double[:, ::1] M, const double[:, ::1] B,
                 const double[:, ::1] K, const double[::1] rest, double[::1] acc):
        if (par.shape[0] != 10 or M.shape[0] * M.shape[1] != 4 or B.shape[0] * B.shape[1] != 4
                or K.shape[0] * K.shape[1] != 4 or rest.shape[0] != 2 or acc.shape[0] != 7):
            raise ValueError("TrialLearnerState: expected par (10,), M, B, K (2, 2), rest (2,), "
                             "acc (7,)")
        self._keep = (par, M, B, K, rest, acc)
        self.s.par = &par[0]
        self.s.M = &M[0, 0]
        self.s.B = &B[0, 0]
        self.s.K = &K[0, 0]
        self.s.rest = &rest[0]
        self.s.acc = &acc[0]

    @property
    def address(self):
        """The ``void *`` state of :data:`FEEDFORWARD` and :data:`LEARN`."""
        return <size_t>&self.s


cdef int _feedforward(void *state, const double *step, double *out,
                      double *diag) noexcept nogil:
    """TrialLevelLearner.feedforward for a Step row: τ̂_FF into ``out``, the regression sums
    into the accumulators, x_n into diag[0]."""
    cdef TrialState *s = <TrialState *>state
    cdef double num, den
    trial_step(s.par, s.acc[0], step, step + 8, step + 10, s.M, s.B, s.K, s.rest, s.acc[1],
               s.acc[6], out, &num, &den)
    s.acc[2] += num
    s.acc[3] += den
    s.acc[5] += 1.0
    diag[0] = s.acc[1]
    return ML_OK


cdef int _learn(void *state, const double *step, const double *target) noexcept nogil:
    """TrialLevelLearner.learn: marks the movement as a training movement."""
    (<TrialState *>state).acc[4] = 1.0
    return ML_OK


FEEDFORWARD = <size_t>&_feedforward
LEARN = <size_t>&_learn
