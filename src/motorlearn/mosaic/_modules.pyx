"""MOSAIC's module kernels (see :mod:`motorlearn.mosaic.modules`): the regressor Φ of arm +
linear object, the forward models' prediction errors, the modules' outputs and the
responsibility-weighted RLS step. The C functions are cimported from ``_modules.pxd``; the
``def`` functions are their Python entry points (C-contiguous float64 arrays)."""

from libc.math cimport INFINITY, acos, atan2, cos, fabs, pow, sin

import numpy as np

from motorlearn.arm._kernels cimport ArmTerms, arm_terms

cdef double MIN_WEIGHT_C = 1e-10


cdef void features_at(const ArmTerms *t, double q2, double qd1, double qd2, double qdd1,
                      double qdd2, double *out) noexcept nogil:
    """Φ (2, 17) from the arm's terms ``t`` at (θ, θ̇): Φ at several θ̈ from one evaluation."""
    cdef double c2 = cos(q2)
    cdef double s2 = sin(q2)
    cdef double *o0 = out
    cdef double *o1 = out + N_FEATURES
    # arm: tau = Y a, Y (2, 3)
    o0[0] = qdd1
    o0[1] = 2.0 * c2 * qdd1 + c2 * qdd2 - s2 * (2.0 * qd1 * qd2 + qd2 * qd2)
    o0[2] = qdd2
    o1[0] = 0.0
    o1[1] = c2 * qdd1 + s2 * qd1 * qd1
    o1[2] = qdd1 + qdd2
    cdef double vx = t.j11 * qd1 + t.j12 * qd2
    cdef double vy = t.j21 * qd1 + t.j22 * qd2
    cdef double ax = t.j11 * qdd1 + t.j12 * qdd2 + t.d11 * qd1 + t.d12 * qd2
    cdef double ay = t.j21 * qdd1 + t.j22 * qdd2 + t.d21 * qd1 + t.d22 * qd2
    # Jᵀ e_r, for r = x, y: column r of Jᵀ is row r of J
    cdef double jr0[2]
    cdef double jr1[2]
    cdef double sig[6]
    jr0[0] = t.j11  # J[r, 0] for r = x, y
    jr0[1] = t.j21
    jr1[0] = t.j12  # J[r, 1]
    jr1[1] = t.j22
    sig[0] = ax
    sig[1] = ay
    sig[2] = vx
    sig[3] = vy
    sig[4] = t.px
    sig[5] = t.py
    cdef int col = 3
    cdef int k, r, c
    for k in range(3):  # acceleration, velocity, position
        for r in range(2):
            for c in range(2):
                o0[col] = jr0[r] * sig[2 * k + c]
                o1[col] = jr1[r] * sig[2 * k + c]
                col += 1
    for r in range(2):
        o0[col] = jr0[r]
        o1[col] = jr1[r]
        col += 1


cdef void dynamic_features_c(const double *par, double q1, double q2, double qd1, double qd2,
                             double qdd1, double qdd2, double *out) noexcept nogil:
    """Φ (2, 17) of arm + linear environment at one joint state."""
    cdef ArmTerms t
    arm_terms(par, q1, q2, qd1, qd2, &t)
    features_at(&t, q2, qd1, qd2, qdd1, qdd2, out)


cdef inline void _zero(double *out, Py_ssize_t n) noexcept nogil:
    cdef Py_ssize_t i
    for i in range(n):
        out[i] = 0.0


cdef bint desired_features_c(const double *par, double elbow_sign, const double *x,
                             double *out) noexcept nogil:
    """Φ on the desired joint trajectory from x = (p_d, v_d, a_d, F) (8,); False (and Φ = 0)
    if p_d is unreachable or singular."""
    cdef double l1 = par[0]
    cdef double l2 = par[1]
    cdef double dx = x[0] - par[8]
    cdef double dy = x[1] - par[9]
    cdef double c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    cdef ArmTerms t
    cdef double q1, q2, det, w1, w2, r1, r2, a1, a2
    if not (-1.0 < c2 and c2 < 1.0):
        _zero(out, 2 * N_FEATURES)
        return False
    q2 = elbow_sign * acos(c2)
    q1 = atan2(dy, dx) - atan2(l2 * sin(q2), l1 + l2 * cos(q2))
    arm_terms(par, q1, q2, 0.0, 0.0, &t)
    cdef double j11 = t.j11, j12 = t.j12, j21 = t.j21, j22 = t.j22
    det = j11 * j22 - j12 * j21
    if fabs(det) < 1e-9:
        _zero(out, 2 * N_FEATURES)
        return False
    w1 = (j22 * x[2] - j12 * x[3]) / det
    w2 = (-j21 * x[2] + j11 * x[3]) / det
    arm_terms(par, q1, q2, w1, w2, &t)
    r1 = x[4] - t.d11 * w1 - t.d12 * w2
    r2 = x[5] - t.d21 * w1 - t.d22 * w2
    a1 = (j22 * r1 - j12 * r2) / det
    a2 = (-j21 * r1 + j11 * r2) / det
    features_at(&t, q2, w1, w2, a1, a2, out)
    return True


cdef void forward_errors_c(const double *par, const double *q_prev, const double *qd_prev,
                           const double *q, const double *qd, const double *tau, double dt,
                           const double *theta_f, Py_ssize_t n_mod, double *sq_err,
                           double *phi_act) noexcept nogil:
    """sq_err (n_mod,) = |e_i|², e_i = J (θ̈ − θ̈̂_i) [m/s²], and phi_act (2, 17) = Φ at the
    interval's mid-point with the measured θ̈; a singular inertia estimate gives +inf."""
    cdef Py_ssize_t n_par = N_FEATURES
    cdef double qm1 = 0.5 * (q_prev[0] + q[0])
    cdef double qm2 = 0.5 * (q_prev[1] + q[1])
    cdef double wm1 = 0.5 * (qd_prev[0] + qd[0])
    cdef double wm2 = 0.5 * (qd_prev[1] + qd[1])
    cdef double acc1 = (qd[0] - qd_prev[0]) / dt
    cdef double acc2 = (qd[1] - qd_prev[1]) / dt
    cdef double phi0[2 * N_FEATURES]
    cdef double phi1[2 * N_FEATURES]
    cdef double phi2[2 * N_FEATURES]
    cdef ArmTerms t
    cdef Py_ssize_t i, k, r
    cdef double e0, e1, i00, i01, i10, i11, w, det, g0, g1, h0, h1
    arm_terms(par, qm1, qm2, wm1, wm2, &t)
    features_at(&t, qm2, wm1, wm2, 0.0, 0.0, phi0)
    features_at(&t, qm2, wm1, wm2, 1.0, 0.0, phi1)
    features_at(&t, qm2, wm1, wm2, 0.0, 1.0, phi2)
    for r in range(2):
        for k in range(n_par):
            phi1[r * n_par + k] -= phi0[r * n_par + k]
            phi2[r * n_par + k] -= phi0[r * n_par + k]
            phi_act[r * n_par + k] = (phi0[r * n_par + k] + acc1 * phi1[r * n_par + k]
                                      + acc2 * phi2[r * n_par + k])
    for i in range(n_mod):
        # equation error eps = Φ_act w − τ, inertia I = [Φ1 w, Φ2 w]
        e0 = -tau[0]
        e1 = -tau[1]
        i00 = 0.0
        i01 = 0.0
        i10 = 0.0
        i11 = 0.0
        for k in range(n_par):
            w = theta_f[i * n_par + k]
            e0 += phi_act[k] * w
            e1 += phi_act[n_par + k] * w
            i00 += phi1[k] * w
            i10 += phi1[n_par + k] * w
            i01 += phi2[k] * w
            i11 += phi2[n_par + k] * w
        det = i00 * i11 - i01 * i10
        if not (fabs(det) > 1e-12):
            sq_err[i] = INFINITY
            continue
        # θ̈ − θ̈̂ = I⁻¹ (Φ_act w − τ)
        g0 = (i11 * e0 - i01 * e1) / det
        g1 = (-i10 * e0 + i00 * e1) / det
        h0 = t.j11 * g0 + t.j12 * g1
        h1 = t.j21 * g0 + t.j22 * g1
        sq_err[i] = h0 * h0 + h1 * h1


cdef void module_outputs_c(const double *theta, Py_ssize_t n_mod, const double *phi,
                           double *out) noexcept nogil:
    """out (n_mod, 2) = Φ w_i for every module i."""
    cdef Py_ssize_t i, k
    cdef double s0, s1
    for i in range(n_mod):
        s0 = 0.0
        s1 = 0.0
        for k in range(N_FEATURES):
            s0 += phi[k] * theta[i * N_FEATURES + k]
            s1 += phi[N_FEATURES + k] * theta[i * N_FEATURES + k]
        out[2 * i] = s0
        out[2 * i + 1] = s1


cdef void weighted_rls_update_c(double *theta, double *cov, const double *phi, const double *y,
                                double weight, double forgetting,
                                double max_trace) noexcept nogil:
    """Responsibility-weighted RLS step in place on theta (17,) and cov (17, 17) (see
    :func:`weighted_rls_update`)."""
    cdef Py_ssize_t n_par = N_FEATURES
    cdef Py_ssize_t a, b, k
    cdef double f, tr, cab, s00, s01, s10, s11, r0, r1, det, i00, i01, i10, i11, v
    cdef double g[2 * N_FEATURES]
    cdef double kg[2 * N_FEATURES]
    if not (weight >= MIN_WEIGHT_C):
        return
    if forgetting < 1.0:
        f = pow(forgetting, weight)
        tr = 0.0
        for k in range(n_par):
            tr += cov[k * n_par + k]
        if tr / f <= max_trace:
            for a in range(n_par):
                for b in range(n_par):
                    cov[a * n_par + b] /= f
    # G = cov Φᵀ (P, 2); S = Φ G + I / weight (2, 2)
    for a in range(2 * n_par):
        g[a] = 0.0
    for a in range(n_par):
        for b in range(n_par):
            cab = cov[a * n_par + b]
            g[2 * a] += cab * phi[b]
            g[2 * a + 1] += cab * phi[n_par + b]
    s00 = 1.0 / weight
    s11 = 1.0 / weight
    s01 = 0.0
    s10 = 0.0
    r0 = y[0]
    r1 = y[1]
    for k in range(n_par):
        s00 += phi[k] * g[2 * k]
        s01 += phi[k] * g[2 * k + 1]
        s10 += phi[n_par + k] * g[2 * k]
        s11 += phi[n_par + k] * g[2 * k + 1]
        r0 -= phi[k] * theta[k]
        r1 -= phi[n_par + k] * theta[k]
    det = s00 * s11 - s01 * s10
    if not (det > 0.0):
        return
    # K = G S⁻¹ (P, 2)
    i00 = s11 / det
    i01 = -s01 / det
    i10 = -s10 / det
    i11 = s00 / det
    for a in range(n_par):
        kg[2 * a] = g[2 * a] * i00 + g[2 * a + 1] * i10
        kg[2 * a + 1] = g[2 * a] * i01 + g[2 * a + 1] * i11
        theta[a] += kg[2 * a] * r0 + kg[2 * a + 1] * r1
    # cov -= K Gᵀ (symmetric)
    for a in range(n_par):
        for b in range(a, n_par):
            v = cov[a * n_par + b] - (kg[2 * a] * g[2 * b] + kg[2 * a + 1] * g[2 * b + 1])
            cov[a * n_par + b] = v
            cov[b * n_par + a] = v


# --------------------------------------------------------------------- Python entry points
cdef const double *_par(const double[::1] par) except NULL:
    if par.shape[0] != 10:
        raise ValueError(f"par: expected the arm's (10,) parameter array, got {par.shape[0]}")
    return &par[0]


cdef double *_phi(double[:, ::1] out) except NULL:
    if out.shape[0] != 2 or out.shape[1] != N_FEATURES:
        raise ValueError(f"out: expected shape (2, {N_FEATURES})")
    return &out[0, 0]


def dynamic_features(const double[::1] par, double q1, double q2, double qd1, double qd2,
                     double qdd1, double qdd2, double[:, ::1] out):
    """Regressor Φ (2, 17) of arm + linear environment at one joint state into ``out``;
    ``par`` is the arm's (10,) parameter array (only the kinematic entries are read)."""
    dynamic_features_c(_par(par), q1, q2, qd1, qd2, qdd1, qdd2, _phi(out))


def desired_features(const double[::1] par, long elbow_sign, const double[::1] x,
                     double[:, ::1] out):
    """Φ on the desired joint trajectory from the model input x = (p_d, v_d, a_d, F) (8,):
    analytical IK, θ̇_d = J⁻¹ v_d, θ̈_d = J⁻¹ (a_d − J̇ θ̇_d). Returns False (and Φ = 0) if p_d
    is unreachable or singular."""
    if x.shape[0] < 6:
        raise ValueError(f"x: expected the model input (8,), got {x.shape[0]} values")
    return bool(desired_features_c(_par(par), <double>elbow_sign, &x[0], _phi(out)))


def forward_errors(const double[::1] par, const double[::1] q_prev, const double[::1] qd_prev,
                   const double[::1] q, const double[::1] qd, const double[::1] tau, double dt,
                   const double[:, ::1] theta_f, double[::1] sq_err, double[:, ::1] phi_act):
    """Forward-model prediction errors of all modules for the interval [t-1, t): sq_err (N,)
    = |e_i|² with e_i = J (θ̈ − θ̈̂_i) [m/s²], and phi_act (2, 17) = Φ at the interval's
    mid-point with the measured θ̈. A module whose inertia estimate is singular gets an
    infinite error."""
    if (q_prev.shape[0] < 2 or qd_prev.shape[0] < 2 or q.shape[0] < 2 or qd.shape[0] < 2
            or tau.shape[0] < 2 or theta_f.shape[1] != N_FEATURES
            or sq_err.shape[0] < theta_f.shape[0]):
        raise ValueError("forward_errors: inconsistent shapes")
    forward_errors_c(_par(par), &q_prev[0], &qd_prev[0], &q[0], &qd[0], &tau[0], dt,
                     &theta_f[0, 0], theta_f.shape[0], &sq_err[0], _phi(phi_act))


def module_outputs(const double[:, ::1] theta, const double[:, ::1] phi, double[:, ::1] out):
    """out (N, 2) = Φ w_i for every module i."""
    if (theta.shape[1] != N_FEATURES or phi.shape[0] != 2 or phi.shape[1] != N_FEATURES
            or out.shape[0] < theta.shape[0] or out.shape[1] != 2):
        raise ValueError("module_outputs: inconsistent shapes")
    module_outputs_c(&theta[0, 0], theta.shape[0], &phi[0, 0], &out[0, 0])


def weighted_rls_update(double[::1] theta, double[:, ::1] cov, const double[:, ::1] phi,
                        const double[::1] y, double weight, double forgetting,
                        double max_trace):
    """Responsibility-weighted recursive least squares, two outputs sharing one parameter
    vector: minimises Σ_t ρ^(Σ_{s>t} λ_s) λ_t |y_t − Φ_t w|² (Ljung & Söderström 1983 with
    per-sample weights; forgetting is applied in proportion to the weight, so a module that is
    not responsible neither learns nor forgets). In place on theta (17,) and cov (17, 17).
    A weight below ``MIN_WEIGHT`` (1e-10) leaves both untouched (its effect would be below
    rounding, and 1/weight would overflow). The covariance trace is capped at ``max_trace``
    against wind-up in poorly excited directions."""
    if (theta.shape[0] != N_FEATURES or cov.shape[0] != N_FEATURES
            or cov.shape[1] != N_FEATURES or phi.shape[0] != 2 or phi.shape[1] != N_FEATURES
            or y.shape[0] < 2):
        raise ValueError(f"weighted_rls_update: expected theta ({N_FEATURES},), cov "
                         f"({N_FEATURES}, {N_FEATURES}), phi (2, {N_FEATURES}), y (2,)")
    weighted_rls_update_c(&theta[0], &cov[0, 0], &phi[0, 0], &y[0], weight, forgetting,
                          max_trace)
