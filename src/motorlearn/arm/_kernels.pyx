"""The arm's kernels (eq. 2.1): C functions over the (10,) parameter array (see
``_kernels.pxd``), and Python wrappers over float64 arrays for :mod:`motorlearn.arm.two_link`."""

from libc.math cimport INFINITY, M_PI, NAN, acos, atan2, cos, fabs, sin

import numpy as np


cdef void arm_fk(const double *par, double q1, double q2, double *px,
                 double *py) noexcept nogil:
    """Hand position (px, py) [m] at joint angles q1, q2 [rad]."""
    cdef double c1 = cos(q1)
    cdef double s1 = sin(q1)
    cdef double c12 = cos(q1 + q2)
    cdef double s12 = sin(q1 + q2)
    px[0] = par[8] + par[0] * c1 + par[1] * c12
    py[0] = par[9] + par[0] * s1 + par[1] * s12


cdef void arm_jacobian(const double *par, double q1, double q2, double *j) noexcept nogil:
    """j[0:4] = (J11, J12, J21, J22) of the hand Jacobian ∂p/∂θ [m/rad]."""
    cdef double l1 = par[0]
    cdef double l2 = par[1]
    cdef double c1 = cos(q1)
    cdef double s1 = sin(q1)
    cdef double c12 = cos(q1 + q2)
    cdef double s12 = sin(q1 + q2)
    j[0] = -l1 * s1 - l2 * s12
    j[1] = -l2 * s12
    j[2] = l1 * c1 + l2 * c12
    j[3] = l2 * c12


cdef void arm_jacobian_dot(const double *par, double q1, double q2, double qd1, double qd2,
                           double *d) noexcept nogil:
    """d[0:4] = the entries of dJ/dt [m/(rad·s)] at q [rad] and qd [rad/s]."""
    cdef double l1 = par[0]
    cdef double l2 = par[1]
    cdef double c1 = cos(q1)
    cdef double s1 = sin(q1)
    cdef double c12 = cos(q1 + q2)
    cdef double s12 = sin(q1 + q2)
    cdef double w12 = qd1 + qd2
    d[0] = -l1 * c1 * qd1 - l2 * c12 * w12
    d[1] = -l2 * c12 * w12
    d[2] = -l1 * s1 * qd1 - l2 * s12 * w12
    d[3] = -l2 * s12 * w12


cdef void arm_inertia(const double *par, double q2, double *i) noexcept nogil:
    """i[0:3] = (I11, I12, I22) of the symmetric inertia matrix I(θ) [kg·m²] (eq. 2.1)."""
    cdef double l1 = par[0]
    cdef double lc1 = par[2]
    cdef double lc2 = par[3]
    cdef double m1 = par[4]
    cdef double m2 = par[5]
    cdef double a1 = par[6] + par[7] + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2)
    cdef double a2 = m2 * l1 * lc2
    cdef double a3 = par[7] + m2 * lc2 * lc2
    cdef double c2 = cos(q2)
    i[0] = a1 + 2.0 * a2 * c2
    i[1] = a3 + a2 * c2
    i[2] = a3


cdef void arm_coriolis(const double *par, double q2, double qd1, double qd2,
                       double *c) noexcept nogil:
    """c[0:4] = (C11, C12, C21, C22) of C(θ, θ̇) [kg·m²/s], C θ̇ the velocity torque of
    eq. 2.1 (İ − 2C skew-symmetric)."""
    cdef double h = par[5] * par[0] * par[3] * sin(q2)
    c[0] = -h * qd2
    c[1] = -h * (qd1 + qd2)
    c[2] = h * qd1
    c[3] = 0.0


cdef void arm_terms(const double *par, double q1, double q2, double qd1, double qd2,
                    ArmTerms *t) noexcept nogil:
    """Every term of eq. 2.1 at one state, into ``t``: what :func:`arm_fk`,
    :func:`arm_jacobian`, :func:`arm_jacobian_dot`, :func:`arm_inertia` and
    :func:`arm_coriolis` compute, with the same operations, each sine and cosine once."""
    cdef double l1 = par[0]
    cdef double l2 = par[1]
    cdef double lc1 = par[2]
    cdef double lc2 = par[3]
    cdef double m1 = par[4]
    cdef double m2 = par[5]
    cdef double c1 = cos(q1)
    cdef double s1 = sin(q1)
    cdef double c12 = cos(q1 + q2)
    cdef double s12 = sin(q1 + q2)
    cdef double c2 = cos(q2)
    cdef double w12 = qd1 + qd2
    cdef double a1 = par[6] + par[7] + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2)
    cdef double a2 = m2 * l1 * lc2
    cdef double a3 = par[7] + m2 * lc2 * lc2
    cdef double h = par[5] * par[0] * par[3] * sin(q2)
    t.px = par[8] + par[0] * c1 + par[1] * c12
    t.py = par[9] + par[0] * s1 + par[1] * s12
    t.j11 = -l1 * s1 - l2 * s12
    t.j12 = -l2 * s12
    t.j21 = l1 * c1 + l2 * c12
    t.j22 = l2 * c12
    t.d11 = -l1 * c1 * qd1 - l2 * c12 * w12
    t.d12 = -l2 * c12 * w12
    t.d21 = -l1 * s1 * qd1 - l2 * s12 * w12
    t.d22 = -l2 * s12 * w12
    t.i11 = a1 + 2.0 * a2 * c2
    t.i12 = a3 + a2 * c2
    t.i22 = a3
    t.c11 = -h * qd2
    t.c12 = -h * (qd1 + qd2)
    t.c21 = h * qd1
    t.c22 = 0.0


cdef bint arm_ik(const double *par, double px, double py, double elbow_sign, double *q1,
                 double *q2) noexcept nogil:
    """Analytical inverse kinematics of the hand position (px, py) [m] into q1, q2 [rad]
    (θ₁ ∈ (−π, π], the elbow solution of ``elbow_sign`` ±1); False (q1, q2 NaN) if the
    position is unreachable."""
    cdef double l1 = par[0]
    cdef double l2 = par[1]
    cdef double dx = px - par[8]
    cdef double dy = py - par[9]
    cdef double c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    cdef double a1, a2
    if c2 > 1.0 + 1e-12 or c2 < -1.0 - 1e-12 or not (c2 == c2):
        q1[0] = <double>NAN
        q2[0] = <double>NAN
        return False
    if c2 < -1.0:
        c2 = -1.0
    if c2 > 1.0:
        c2 = 1.0
    a2 = elbow_sign * acos(c2)
    a1 = atan2(dy, dx) - atan2(l2 * sin(a2), l1 + l2 * cos(a2))
    if a1 > M_PI:
        a1 -= 2.0 * M_PI
    elif a1 <= -M_PI:
        a1 += 2.0 * M_PI
    q1[0] = a1
    q2[0] = a2
    return True


cdef void ik_rows(const double *par, const double *p, Py_ssize_t n, double elbow_sign,
                  double *q) noexcept nogil:
    """Inverse kinematics of n hand positions p (n, 2) into q (n, 2); unreachable rows NaN."""
    cdef Py_ssize_t i
    for i in range(n):
        arm_ik(par, p[2 * i], p[2 * i + 1], elbow_sign, &q[2 * i], &q[2 * i + 1])


cdef Py_ssize_t joint_trajectory_rows(const double *par, const double *p, const double *v,
                                      const double *a, Py_ssize_t n, double elbow_sign,
                                      double *q, double *qd, double *qdd,
                                      double *min_s2) noexcept nogil:
    """Desired joint trajectory of a Cartesian one, each (n, 2): q = IK(p), qd = J⁻¹v,
    qdd = J⁻¹(a − J̇ qd). Returns the first unreachable row (−1 if none; the rows before it
    are written) and the minimum |sin θ₂| met in ``min_s2``."""
    cdef Py_ssize_t i
    cdef double q1, q2, s2, det, w1, w2, r1, r2
    cdef double j[4]
    cdef double d[4]
    min_s2[0] = INFINITY
    for i in range(n):
        if not arm_ik(par, p[2 * i], p[2 * i + 1], elbow_sign, &q1, &q2):
            return i
        s2 = fabs(sin(q2))
        if s2 < min_s2[0]:
            min_s2[0] = s2
        arm_jacobian(par, q1, q2, j)
        det = j[0] * j[3] - j[1] * j[2]
        w1 = (j[3] * v[2 * i] - j[1] * v[2 * i + 1]) / det
        w2 = (-j[2] * v[2 * i] + j[0] * v[2 * i + 1]) / det
        arm_jacobian_dot(par, q1, q2, w1, w2, d)
        r1 = a[2 * i] - d[0] * w1 - d[1] * w2
        r2 = a[2 * i + 1] - d[2] * w1 - d[3] * w2
        q[2 * i] = q1
        q[2 * i + 1] = q2
        qd[2 * i] = w1
        qd[2 * i + 1] = w2
        qdd[2 * i] = (j[3] * r1 - j[1] * r2) / det
        qdd[2 * i + 1] = (-j[2] * r1 + j[0] * r2) / det
    return -1


# ----------------------------------------------------------------------------------------------
# Python wrappers (float64 C-contiguous arrays; par (10,), states (N, 2))
# ----------------------------------------------------------------------------------------------
cdef inline void _check_par(const double[::1] par) except *:
    if par.shape[0] != 10:
        raise ValueError(f"par: expected the (10,) arm parameters, got {par.shape[0]} values")


cdef inline void _check_rows(str name, const double[:, ::1] x, Py_ssize_t n) except *:
    if x.shape[0] != n or x.shape[1] != 2:
        raise ValueError(f"{name}: expected shape ({n}, 2), got ({x.shape[0]}, {x.shape[1]})")


def py_arm_fk(const double[::1] par, double q1, double q2):
    """Hand position (x, y) [m] at joint angles q1, q2 [rad]."""
    _check_par(par)
    cdef double px, py
    arm_fk(&par[0], q1, q2, &px, &py)
    return px, py


def py_arm_jacobian(const double[::1] par, double q1, double q2):
    """(J11, J12, J21, J22) of the hand Jacobian ∂p/∂θ [m/rad]."""
    _check_par(par)
    cdef double j[4]
    arm_jacobian(&par[0], q1, q2, j)
    return j[0], j[1], j[2], j[3]


def py_arm_jacobian_dot(const double[::1] par, double q1, double q2, double qd1, double qd2):
    """The entries of dJ/dt [m/(rad·s)] at q [rad], qd [rad/s]."""
    _check_par(par)
    cdef double d[4]
    arm_jacobian_dot(&par[0], q1, q2, qd1, qd2, d)
    return d[0], d[1], d[2], d[3]


def py_arm_inertia(const double[::1] par, double q2):
    """(I11, I12, I22) of the inertia matrix I(θ) [kg·m²]."""
    _check_par(par)
    cdef double m[3]
    arm_inertia(&par[0], q2, m)
    return m[0], m[1], m[2]


def py_arm_coriolis(const double[::1] par, double q2, double qd1, double qd2):
    """(C11, C12, C21, C22) of C(θ, θ̇) [kg·m²/s]."""
    _check_par(par)
    cdef double c[4]
    arm_coriolis(&par[0], q2, qd1, qd2, c)
    return c[0], c[1], c[2], c[3]


def py_arm_terms(const double[::1] par, double q1, double q2, double qd1, double qd2):
    """Every term of eq. 2.1 at one state: (p_x, p_y, J11, J12, J21, J22, J̇11, J̇12, J̇21,
    J̇22, I11, I12, I22, C11, C12, C21, C22)."""
    _check_par(par)
    cdef ArmTerms t
    arm_terms(&par[0], q1, q2, qd1, qd2, &t)
    return (t.px, t.py, t.j11, t.j12, t.j21, t.j22, t.d11, t.d12, t.d21, t.d22, t.i11, t.i12,
            t.i22, t.c11, t.c12, t.c21, t.c22)


def fk_batch(const double[::1] par, const double[:, ::1] q):
    """Hand positions (N, 2) [m] at joint angles q (N, 2) [rad]."""
    _check_par(par)
    _check_rows("q", q, q.shape[0])
    cdef Py_ssize_t i, n = q.shape[0]
    out = np.empty((n, 2))
    cdef double[:, ::1] o = out
    for i in range(n):
        arm_fk(&par[0], q[i, 0], q[i, 1], &o[i, 0], &o[i, 1])
    return out


def jacobian_batch(const double[::1] par, const double[:, ::1] q):
    """Hand Jacobians (N, 2, 2) [m/rad] at q (N, 2) [rad]."""
    _check_par(par)
    _check_rows("q", q, q.shape[0])
    cdef Py_ssize_t i, n = q.shape[0]
    out = np.empty((n, 2, 2))
    cdef double[:, :, ::1] o = out
    for i in range(n):
        arm_jacobian(&par[0], q[i, 0], q[i, 1], &o[i, 0, 0])
    return out


def jacobian_dot_batch(const double[::1] par, const double[:, ::1] q, const double[:, ::1] qd):
    """dJ/dt (N, 2, 2) [m/(rad·s)] at q [rad], qd [rad/s], each (N, 2)."""
    _check_par(par)
    _check_rows("q", q, q.shape[0])
    _check_rows("qd", qd, q.shape[0])
    cdef Py_ssize_t i, n = q.shape[0]
    out = np.empty((n, 2, 2))
    cdef double[:, :, ::1] o = out
    for i in range(n):
        arm_jacobian_dot(&par[0], q[i, 0], q[i, 1], qd[i, 0], qd[i, 1], &o[i, 0, 0])
    return out


def inertia_batch(const double[::1] par, const double[:, ::1] q):
    """Inertia matrices I(θ) (N, 2, 2) [kg·m²] at q (N, 2) [rad]."""
    _check_par(par)
    _check_rows("q", q, q.shape[0])
    cdef Py_ssize_t i, n = q.shape[0]
    cdef double m[3]
    out = np.empty((n, 2, 2))
    cdef double[:, :, ::1] o = out
    for i in range(n):
        arm_inertia(&par[0], q[i, 1], m)
        o[i, 0, 0] = m[0]
        o[i, 0, 1] = m[1]
        o[i, 1, 0] = m[1]
        o[i, 1, 1] = m[2]
    return out


def coriolis_batch(const double[::1] par, const double[:, ::1] q, const double[:, ::1] qd):
    """Coriolis matrices C(θ, θ̇) (N, 2, 2) [kg·m²/s] at q [rad], qd [rad/s]."""
    _check_par(par)
    _check_rows("q", q, q.shape[0])
    _check_rows("qd", qd, q.shape[0])
    cdef Py_ssize_t i, n = q.shape[0]
    out = np.empty((n, 2, 2))
    cdef double[:, :, ::1] o = out
    for i in range(n):
        arm_coriolis(&par[0], q[i, 1], qd[i, 0], qd[i, 1], &o[i, 0, 0])
    return out


def ik_batch(const double[::1] par, const double[:, ::1] p, double elbow_sign):
    """Analytical inverse kinematics (N, 2) [rad] of hand positions p (N, 2) [m]; rows that
    are unreachable are NaN."""
    _check_par(par)
    _check_rows("p", p, p.shape[0])
    cdef Py_ssize_t n = p.shape[0]
    out = np.empty((n, 2))
    cdef double[:, ::1] o = out
    if n:
        ik_rows(&par[0], &p[0, 0], n, elbow_sign, &o[0, 0])
    return out


def joint_trajectory_kernel(const double[::1] par, const double[:, ::1] p,
                            const double[:, ::1] v, const double[:, ::1] a, double elbow_sign,
                            double[:, ::1] q, double[:, ::1] qd, double[:, ::1] qdd):
    """Desired joint trajectory from a Cartesian one: q = IK(p), qd = J⁻¹v,
    qdd = J⁻¹(a − J̇ qd). Writes q, qd, qdd (N, 2); returns the index of the first
    unreachable row (or −1) and the minimum |sin θ₂| met (distance from the singularity)."""
    _check_par(par)
    cdef Py_ssize_t n = p.shape[0]
    for name, x in (("p", p), ("v", v), ("a", a), ("q", q), ("qd", qd), ("qdd", qdd)):
        _check_rows(name, x, n)
    cdef double min_s2 = INFINITY
    cdef Py_ssize_t bad = -1
    if n:
        bad = joint_trajectory_rows(&par[0], &p[0, 0], &v[0, 0], &a[0, 0], n, elbow_sign,
                                    &q[0, 0], &qd[0, 0], &qdd[0, 0], &min_s2)
    return int(bad), min_s2
