"""Kernels of the scaled log-space HMM (:mod:`motorlearn.mosaic.hmm`, which documents the
notation): the forward and backward recursions, the E-step and the Gaussian log emissions."""

import math

import numpy as np

from libc.math cimport INFINITY, exp, log

cdef double _LOG_2PI = math.log(2.0 * math.pi)


cdef double _logsumexp(const double *v, Py_ssize_t n) noexcept nogil:
    cdef double m = -INFINITY
    cdef double s = 0.0
    cdef Py_ssize_t k
    for k in range(n):
        if v[k] > m:
            m = v[k]
    if m == -INFINITY:
        return -INFINITY
    for k in range(n):
        s += exp(v[k] - m)
    return m + log(s)


cdef double _forward_step(const double *log_alpha_prev, const double *log_b_t,
                          const double[:, :] log_transmat, double *out, double *tmp,
                          Py_ssize_t n) noexcept nogil:
    cdef Py_ssize_t i, j
    cdef double log_c
    for i in range(n):
        for j in range(n):
            tmp[j] = log_alpha_prev[j] + log_transmat[j, i]
        out[i] = log_b_t[i] + _logsumexp(tmp, n)
    log_c = _logsumexp(out, n)
    for i in range(n):
        out[i] -= log_c
    return log_c


cdef void _hmm_forward(const double[:, ::1] log_b, const double[:] log_startprob,
                       const double[:, :] log_transmat, double[:, ::1] log_alpha,
                       double[::1] log_c, double *tmp) noexcept nogil:
    cdef Py_ssize_t t_len = log_b.shape[0]
    cdef Py_ssize_t n = log_b.shape[1]
    cdef Py_ssize_t i, t
    cdef double c0
    for i in range(n):
        log_alpha[0, i] = log_startprob[i] + log_b[0, i]
    c0 = _logsumexp(&log_alpha[0, 0], n)
    log_c[0] = c0
    for i in range(n):
        log_alpha[0, i] -= c0
    for t in range(1, t_len):
        log_c[t] = _forward_step(&log_alpha[t - 1, 0], &log_b[t, 0], log_transmat,
                                 &log_alpha[t, 0], tmp, n)


cdef void _hmm_backward(const double[:, ::1] log_b, const double[:, :] log_transmat,
                        const double[::1] log_c, double[:, ::1] log_beta,
                        double *tmp) noexcept nogil:
    cdef Py_ssize_t t_len = log_b.shape[0]
    cdef Py_ssize_t n = log_b.shape[1]
    cdef Py_ssize_t i, j, t
    for t in range(t_len - 2, -1, -1):
        for i in range(n):
            for j in range(n):
                tmp[j] = log_transmat[i, j] + log_b[t + 1, j] + log_beta[t + 1, j]
            log_beta[t, i] = _logsumexp(tmp, n) - log_c[t + 1]


def _check_log_b(log_b, log_transmat):
    log_b = np.ascontiguousarray(log_b, dtype=np.float64)
    if log_b.ndim != 2 or log_b.shape[0] < 1:
        raise ValueError(f"log_b must be (T >= 1, N), got shape {log_b.shape}")
    n = log_b.shape[1]
    if np.shape(log_transmat) != (n, n):
        raise ValueError(f"log_transmat must be ({n}, {n}), got shape {np.shape(log_transmat)}")
    return log_b


def forward_step(log_alpha_prev, log_b_t, log_transmat, out):
    """One step of the scaled forward recursion (online filtering).

    ``out[i] = log α̂_t(i)`` with α̂_t(i) ∝ b_t(i) Σ_j α̂_{t-1}(j) a_ji; returns log c_t.
    ``log_alpha_prev`` is the previous filtered log posterior (or log π for t = 1 with
    ``log_transmat`` the identity in log space). ``out`` may not alias ``log_alpha_prev``.
    """
    cdef const double[::1] prev = np.ascontiguousarray(log_alpha_prev, dtype=np.float64)
    cdef const double[::1] b = np.ascontiguousarray(log_b_t, dtype=np.float64)
    cdef const double[:, :] lt = np.asarray(log_transmat, dtype=np.float64)
    cdef double[::1] o = out
    cdef Py_ssize_t n = b.shape[0]
    if prev.shape[0] != n or o.shape[0] != n or lt.shape[0] != n or lt.shape[1] != n:
        raise ValueError("forward_step: inconsistent shapes")
    cdef double[::1] tmp = np.empty(n)
    return _forward_step(&prev[0], &b[0], lt, &o[0], &tmp[0], n)


def hmm_forward(log_b, log_startprob, log_transmat):
    """Scaled forward pass. Returns (log α̂ (T, N), log c (T,)); Σ log c = log-likelihood."""
    lb = _check_log_b(log_b, log_transmat)
    t_len, n = lb.shape
    log_alpha = np.empty((t_len, n))
    log_c = np.empty(t_len)
    cdef double[::1] tmp = np.empty(max(n, 1))
    _hmm_forward(lb, np.asarray(log_startprob, dtype=np.float64),
                 np.asarray(log_transmat, dtype=np.float64), log_alpha, log_c, &tmp[0])
    return log_alpha, log_c


def hmm_backward(log_b, log_transmat, log_c):
    """Scaled backward pass with the forward normalisers: log β̂ (T, N), β̂_T = 1."""
    lb = _check_log_b(log_b, log_transmat)
    t_len, n = lb.shape
    log_beta = np.zeros((t_len, n))
    cdef double[::1] tmp = np.empty(max(n, 1))
    _hmm_backward(lb, np.asarray(log_transmat, dtype=np.float64),
                  np.ascontiguousarray(log_c, dtype=np.float64), log_beta, &tmp[0])
    return log_beta


cdef void _expectations(const double[:, ::1] log_b, const double[:, :] log_transmat,
                        const double[:, ::1] log_alpha, const double[:, ::1] log_beta,
                        const double[::1] log_c, double[:, ::1] gamma,
                        double[:, ::1] xi_sum) noexcept nogil:
    cdef Py_ssize_t t_len = log_b.shape[0]
    cdef Py_ssize_t n = log_b.shape[1]
    cdef Py_ssize_t i, j, t
    cdef double s
    for t in range(t_len):
        s = 0.0
        for i in range(n):
            gamma[t, i] = exp(log_alpha[t, i] + log_beta[t, i])
            s += gamma[t, i]
        for i in range(n):  # exact in theory; renormalise against rounding
            gamma[t, i] /= s
    for t in range(t_len - 1):
        for i in range(n):
            for j in range(n):
                xi_sum[i, j] += exp(
                    log_alpha[t, i]
                    + log_transmat[i, j]
                    + log_b[t + 1, j]
                    + log_beta[t + 1, j]
                    - log_c[t + 1]
                )


def hmm_expectations(log_b, log_startprob, log_transmat):
    """E-step for one sequence: (γ (T, N), Σ_t ξ_t (N, N), log-likelihood, filtered α̂ (T, N))."""
    lb = _check_log_b(log_b, log_transmat)
    t_len, n = lb.shape
    lt = np.asarray(log_transmat, dtype=np.float64)
    log_alpha, log_c = hmm_forward(lb, log_startprob, lt)
    log_beta = hmm_backward(lb, lt, log_c)
    gamma = np.empty((t_len, n))
    xi_sum = np.zeros((n, n))
    _expectations(lb, lt, log_alpha, log_beta, log_c, gamma, xi_sum)
    cdef double loglik = 0.0
    cdef const double[::1] lc = log_c
    cdef const double[:, ::1] la = log_alpha
    alpha = np.empty((t_len, n))
    cdef double[:, ::1] av = alpha
    cdef Py_ssize_t t, i
    for t in range(t_len):
        loglik += lc[t]
    for t in range(t_len):  # C's exp, element by element
        for i in range(n):
            av[t, i] = exp(la[t, i])
    return gamma, xi_sum, loglik, alpha


def spherical_log_emissions(x, means, variances):
    """log N(x_t; μ_i, σ_i² I) for x (T, d), means (N, d), variances (N,): (T, N)."""
    cdef const double[:, :] xv = np.asarray(x, dtype=np.float64)
    cdef const double[:, :] mv = np.asarray(means, dtype=np.float64)
    cdef const double[:] vv = np.asarray(variances, dtype=np.float64)
    cdef Py_ssize_t t_len = xv.shape[0]
    cdef Py_ssize_t d = xv.shape[1]
    cdef Py_ssize_t n = mv.shape[0]
    if mv.shape[1] != d or vv.shape[0] < n:
        raise ValueError("spherical_log_emissions: inconsistent shapes")
    out = np.empty((t_len, n))
    cdef double[:, ::1] ov = out
    cdef Py_ssize_t i, t, k
    cdef double norm, s, e
    with nogil:
        for i in range(n):
            norm = -0.5 * d * (_LOG_2PI + log(vv[i]))
            for t in range(t_len):
                s = 0.0
                for k in range(d):
                    e = xv[t, k] - mv[i, k]
                    s += e * e
                ov[t, i] = norm - 0.5 * s / vv[i]
    return out


def residual_log_emissions(sq_err, long dim, double variance):
    """log N(e_i(t); 0, σ² I_dim) from squared prediction errors sq_err (T, N) = |e_i(t)|²."""
    cdef const double[:, :] sq = np.asarray(sq_err, dtype=np.float64)
    cdef Py_ssize_t t_len = sq.shape[0]
    cdef Py_ssize_t n = sq.shape[1]
    out = np.empty((t_len, n))
    cdef double[:, ::1] ov = out
    cdef double norm = -0.5 * dim * (_LOG_2PI + log(variance))
    cdef Py_ssize_t i, t
    with nogil:
        for t in range(t_len):
            for i in range(n):
                ov[t, i] = norm - 0.5 * sq[t, i] / variance
    return out
