"""Compiled kernels of LWPR (Vijayakumar, D'Souza & Schaal 2005; Klanke et al. 2008).

C functions (``cdef ... noexcept nogil``) over the flat buffers described in
:mod:`motorlearn.lwpr._layout`, compiled when the package is built, and ``def`` wrappers over
numpy arrays for :mod:`motorlearn.lwpr.model`. Everything is in normalised units
(x / norm_in, y / norm_out) except the entry points ``update_kernel``, ``partial_fit_kernel``,
``predict_kernel``, ``predict_one_kernel`` and ``jacobian_kernel`` (and the C entry points
``lwpr_update``, ``lwpr_predict_one`` of ``_kernels.pxd``), which normalise their inputs and
de-normalise their outputs.

Parallelism: the ``*_par`` entry points run the outputs' sub-models (and the batch
prediction's blocks of rows) as separate tasks on a pool of Python threads, each task a
nogil C function (the GIL is released for its whole length). Not OpenMP: a pool of Python
threads is remade after a fork (the sweep's Dask workers fork; GNU OpenMP's is not), it
does not spin-wait on a loaded machine, and a wheel needs no OpenMP runtime. Every task
computes whole outputs or whole rows alone, so any split gives the serial results bit for bit.

Equation references "LWPR Table n" are to Vijayakumar et al. (2005); "ref." marks the
reference library (lwpr 1.2.x) where the paper leaves a detail open.
"""

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from libc.math cimport copysign, exp, fabs, isfinite, log, pow, sqrt, INFINITY, NAN
from libc.stdint cimport int64_t
from libc.stdlib cimport calloc, free, malloc
from cpython.ref cimport PyObject

from motorlearn.lwpr import _layout

# The module is optimised at -O3 (setup.py's flags otherwise: no fast-math, no FP
# contraction, so every operation still rounds as written and every reduction keeps its
# order), for its interprocedural constant propagation: the update specialised for the input
# dimensions of submodel_update's constant calls.
cdef extern from *:
    """
    #if defined(__GNUC__) && !defined(__clang__) && defined(__OPTIMIZE__)
    #pragma GCC optimize ("O3", "fp-contract=off")
    #endif
    """

# return codes of the entry points
OK = LWPR_OK
BAD_X = LWPR_BAD_X
BAD_Y = LWPR_BAD_Y
NEED_GROW = LWPR_NEED_GROW

cdef double SS2_FLOOR = 1e-200  # lower bound of SSs2 (guards β = SSYres/SSs2, P = SSXres/SSs2)
# caps the "enough data" thresholds 0.1/(1-λ), 0.5/(1-λ) at λ = 0.99999, the default final λ:
# under a forgetting schedule that stays at or below it (the default one does) they are the
# reference's; with λ = 1 (no forgetting), where the reference's never let an RF adapt D or
# add a projection, they are those of λ = 0.99999 (at 1e-4, λ = 0.9999, they changed the
# rule suite's long runs by up to 1%)
cdef double ONE_MINUS_LAMBDA_FLOOR = 1e-5
cdef double ONE_MINUS_H_FLOOR = 1e-4  # guards the leave-one-out factor 1/(1-h)
cdef double M_MAX = 1e50  # largest |M_ij| a metric step may produce (D = MᵀM stays finite)
# Largest accepted |x / norm_in| and |y / norm_out|: the PLS and gradient statistics hold
# products of up to four such values (e.g. r = Σ w² e_cv² s²), which must not overflow.
cdef double C_MAX_ABS = 1e50
MAX_ABS = C_MAX_ABS

# --------------------------------------------------------------------------- scratch layout
#
# ws: float64 scratch of one RF update, WS_MATS (n, n) matrices then WS_VECS (n,) vectors.
cdef enum:
    W_XRES = 0
    W_DWDM = 1
    W_DJ2 = 2
    W_DDW = 3
    W_DDJ2 = 4
    W_DJDM = 5
    WS_MATS = 6
    W_SOLD = 0
    W_ECV = 1
    W_YT = 2
    W_XMZ = 3
    W_Z = 4
    W_UNORM = 5
    W_OK = 6
    W_DX = 7
    W_ZP = 8
    W_LE = 9
    WS_VECS = 10

# The one-sample prediction's cache, at the end of each scratch row: the prediction of each RF
# (cap) and a tag (PC_SIZE): PC_VALID 1.0 while act[0] holds q_k of every RF at the xn in the
# row's xn (as :func:`_predict_one` leaves them), PC_K the number of RFs then, PC_CUTOFF the
# activation above which the RFs' predictions were stored. An update of the same sample (the
# control loop's feedback-error learning trains on the sample it predicted one step before)
# reads them instead of computing them again: the same values, so the same update bit for bit.
# PC_SHARED, read in output 0's tag only: whether every output's RFs have output 0's geometry
# (the same number of RFs and, bit for bit, the same centres and diag(M), as in the default
# configuration, where update_D is off and both outputs create their RFs on the same samples):
# 0 not known (set by every update and batch fit, and in a new scratch buffer), 1 they have, 2
# they have not. The one-sample prediction then computes the activations once for both outputs.
cdef enum:
    C_PC_VALID = 0
    C_PC_K = 1
    C_PC_CUTOFF = 2
    C_PC_SHARED = 3
    C_PC_SIZE = 4

PC_VALID = C_PC_VALID
PC_K = C_PC_K
PC_CUTOFF = C_PC_CUTOFF
PC_SHARED = C_PC_SHARED
PC_SIZE = C_PC_SIZE

PREDICT_BLOCK_ROWS = 64  # rows per parallel task of the batch prediction
cdef Py_ssize_t C_BLOCK_ROWS = 64


# --------------------------------------------------------------------------- layout

cdef struct Lay:
    # start in one fbuf row of field f of RF 0 and the distance between consecutive RFs
    # (_layout.field_bases, _layout.field_strides)
    Py_ssize_t fb[29]
    Py_ssize_t fs[29]


cdef inline void lay_init(Lay *L, Py_ssize_t n, Py_ssize_t cap) noexcept nogil:
    """_layout.field_bases(n, cap) and field_strides(n) into L."""
    cdef Py_ssize_t n2 = n * n
    cdef Py_ssize_t r0 = cap * (2 * n + n2)
    cdef Py_ssize_t v0 = r0 + n + 8 * n2
    cdef Py_ssize_t s0 = r0 + 11 * n + 8 * n2
    cdef Py_ssize_t r = 11 * n + 8 * n2 + 7
    cdef Py_ssize_t f
    L.fb[0] = 0
    L.fb[1] = r0
    L.fb[2] = cap * n
    L.fb[3] = 2 * cap * n
    for f in range(4, 12):
        L.fb[f] = r0 + n + (f - 4) * n2
    for f in range(12, 22):
        L.fb[f] = v0 + (f - 12) * n
    for f in range(22, 29):
        L.fb[f] = s0 + (f - 22)
    for f in range(29):
        L.fs[f] = r
    L.fs[0] = n
    L.fs[2] = n
    L.fs[3] = n2


cdef inline Py_ssize_t mirror_at(const Lay *L, Py_ssize_t cap) noexcept nogil:
    """Start of the transposed copy of c and m_diag in a row: where the records end
    (``_layout.mirror_base``, derived here from the field bases and strides)."""
    return L.fb[F_MX] + cap * L.fs[F_MX]


cdef inline Py_ssize_t field_size(Py_ssize_t f, Py_ssize_t n) noexcept nogil:
    if f < 3 or (12 <= f < 22):
        return n
    if f < 12:
        return n * n
    return 1


cdef inline Py_ssize_t cache_base(Py_ssize_t n, Py_ssize_t cap) noexcept nogil:
    """Start of the prediction cache in a scratch row: after xn (n), act (2, cap) and ws."""
    return n + 2 * cap + WS_MATS * n * n + WS_VECS * n


cdef inline Py_ssize_t scratch_len(Py_ssize_t n, Py_ssize_t cap) noexcept nogil:
    return cache_base(n, cap) + cap + C_PC_SIZE


cdef inline Py_ssize_t ws_len(Py_ssize_t n) noexcept nogil:
    return WS_MATS * n * n + WS_VECS * n


cdef inline Py_ssize_t wm(Py_ssize_t n, Py_ssize_t j) noexcept nogil:
    return j * n * n


cdef inline Py_ssize_t wv(Py_ssize_t n, Py_ssize_t j) noexcept nogil:
    return WS_MATS * n * n + j * n


cdef inline double pmax(double a, double b) noexcept nogil:
    """Python's max(a, b) (b if b > a else a)."""
    return b if b > a else a


cdef inline double pmin(double a, double b) noexcept nogil:
    """Python's min(a, b) (b if b < a else a)."""
    return b if b < a else a


def scratch_size(n, cap):
    """Length of one output's row of the model-owned scratch buffer (not state)."""
    return int(scratch_len(n, cap))


def _scratch(srow, n, cap):
    """Views of one scratch row: xn (n), act (2, cap), ws."""
    b = n + 2 * cap
    return srow[:n], srow[n:b].reshape((2, cap)), srow[b : cache_base(n, cap)]


def _prediction_cache(srow, n, cap):
    """Views of one scratch row's prediction cache: the RFs' predictions (cap) and the tag."""
    b = cache_base(n, cap)
    return srow[b : b + cap], srow[b + cap : b + cap + C_PC_SIZE]


def make_ws(n):
    """Scratch vector for one RF update."""
    return np.zeros(ws_len(n))


def _mirror_at(fb, fs, cap):
    """Start of the transposed copy of c and m_diag (see :func:`mirror_at`)."""
    return fb[F_MX] + cap * fs[F_MX]


cdef void lay_from(Lay *L, fb, fs):
    cdef Py_ssize_t f
    for f in range(N_FIELDS):
        L.fb[f] = fb[f]
        L.fs[f] = fs[f]


# --------------------------------------------------------------------------- kernel function

cdef inline double kernel_weight_c(double q, int kind, double *d1, double *d2) noexcept nogil:
    """Activation w(q) and its derivatives dw/dq, d²w/dq² (q = (x-c)ᵀD(x-c)).

    Gaussian w = exp(-q/2); bisquare w = (1 - q/4)² for q < 4, else 0 (LWPR sec. 2).
    A NaN q (only possible from overflowing inputs) gives w = 0.
    """
    cdef double e, w
    if not q == q:
        d1[0] = 0.0
        d2[0] = 0.0
        return 0.0
    if kind == KERNEL_BISQUARE:
        e = 1.0 - 0.25 * q
        if e <= 0.0:
            d1[0] = 0.0
            d2[0] = 0.0
            return 0.0
        d1[0] = -0.5 * e
        d2[0] = 0.125
        return e * e
    w = exp(-0.5 * q)
    d1[0] = -0.5 * w
    d2[0] = 0.25 * w
    return w


cdef inline double kernel_w_c(double q, int kind) noexcept nogil:
    """Activation w(q) only (see :func:`kernel_weight`); 0 for NaN q."""
    cdef double e, w
    if kind == KERNEL_BISQUARE:
        e = 1.0 - 0.25 * q
        return e * e if e > 0.0 else 0.0
    w = exp(-0.5 * q)
    return w if w == w else 0.0


cdef inline void kernel_dw_c(double q, double w, int kind, double *d1, double *d2) noexcept nogil:
    """dw/dq and d²w/dq² given q and w = kernel_w(q)."""
    cdef double e
    if kind == KERNEL_BISQUARE:
        e = 1.0 - 0.25 * q
        if e > 0.0:
            d1[0] = -0.5 * e
            d2[0] = 0.125
        else:
            d1[0] = 0.0
            d2[0] = 0.0
        return
    d1[0] = -0.5 * w
    d2[0] = 0.25 * w


def kernel_weight(double q, int kind):
    """(w, dw/dq, d²w/dq²) at q (see ``kernel_weight_c``)."""
    cdef double d1, d2
    cdef double w = kernel_weight_c(q, kind, &d1, &d2)
    return w, d1, d2


def kernel_w(double q, int kind):
    """Activation w(q); 0 for NaN q."""
    return kernel_w_c(q, kind)


def kernel_dw(double q, double w, int kind):
    """dw/dq and d²w/dq² given q and w = kernel_w(q)."""
    cdef double d1, d2
    kernel_dw_c(q, w, kind, &d1, &d2)
    return d1, d2


cdef inline double q_limit(double cut, int kind) noexcept nogil:
    """Largest q whose activation exceeds ``cut`` (avoids exp() for inactive RFs)."""
    if cut <= 0.0:
        return INFINITY
    if kind == KERNEL_BISQUARE:
        return 4.0 * (1.0 - sqrt(pmin(cut, 1.0)))
    return -2.0 * log(pmin(cut, 1.0))


# --------------------------------------------------------------------------- distances

cdef inline double rf_distance_c(const double *row, const Lay *L, Py_ssize_t k, const double *xn,
                                 Py_ssize_t n, bint diag_only) noexcept nogil:
    """q = |M (x - c)|² = (x-c)ᵀ D (x-c) of RF k; O(n) with diag_only, O(n²/2) otherwise."""
    cdef double q = 0.0
    cdef double t
    cdef Py_ssize_t i, j
    cdef Py_ssize_t bc = L.fb[F_C] + k * L.fs[F_C]
    cdef Py_ssize_t bg, bm
    if diag_only:
        bg = L.fb[F_MG] + k * L.fs[F_MG]
        for i in range(n):
            t = row[bg + i] * (xn[i] - row[bc + i])
            q += t * t
    else:
        bm = L.fb[F_M] + k * L.fs[F_M]
        for i in range(n):
            t = 0.0
            for j in range(i, n):
                t += row[bm + i * n + j] * (xn[j] - row[bc + j])
            q += t * t
    return q


# The activation pass of a diag_only model, in C: one loop over the RFs per input, which the
# compiler vectorises across RFs (the order of each RF's sum is unchanged, so the q are
# bit-identical to rf_distance_c's); compiled twice, for AVX2 and for any x86-64 (the
# processor's is chosen when the module is loaded), with FP contraction still off.
cdef extern from *:
    """
    #if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
    #define ML_CLONES __attribute__((target_clones("avx2", "default")))
    #else
    #define ML_CLONES
    #endif
    #if defined(__GNUC__) && !defined(__clang__)
    #define ML_VECTORISE __attribute__((optimize("tree-loop-vectorize", "vect-cost-model=dynamic", "fp-contract=off")))
    #else
    #define ML_VECTORISE
    #endif
    ML_CLONES ML_VECTORISE
    static void ml_diag_distances(const double *__restrict row, Py_ssize_t K,
                                  const double *__restrict xn, Py_ssize_t n,
                                  double *__restrict q, Py_ssize_t cap, Py_ssize_t mb)
    {
        const double *c0 = row + mb;
        const double *g0 = row + mb + n * cap;
        Py_ssize_t i, k;
        if (n == 0) return;
        {
            const double x0 = xn[0];
            for (k = 0; k < K; k++) {
                const double t = g0[k] * (x0 - c0[k]);
                q[k] = t * t;  /* (= 0.0 + t*t, the first step of rf_distance's sum) */
            }
        }
        for (i = 1; i < n; i++) {
            const double xi = xn[i];
            const double *ci = c0 + i * cap;
            const double *gi = g0 + i * cap;
            for (k = 0; k < K; k++) {
                const double t = gi[k] * (xi - ci[k]);
                q[k] += t * t;
            }
        }
    }
    """
    void ml_diag_distances(const double *row, Py_ssize_t K, const double *xn, Py_ssize_t n,
                           double *q, Py_ssize_t cap, Py_ssize_t mb) noexcept nogil


cdef inline void diag_distances(const double *row, Py_ssize_t K, const double *xn, Py_ssize_t n,
                                double *q, Py_ssize_t cap, Py_ssize_t mb) noexcept nogil:
    """q[k] = Σ_i (m_ii (x_i - c_ki))² for k < K (diag_only), each sum in :func:`rf_distance`'s
    order, from the transposed copy of c and m_diag (``_layout.mirror_base``, at mb)."""
    ml_diag_distances(row, K, xn, n, q, cap, mb)


cdef Py_ssize_t active_distances(const double *row, const Lay *L, Py_ssize_t K,
                                 const double *xn, Py_ssize_t n, bint diag_only, double qlim,
                                 double *q, double *idx, Py_ssize_t cap, bint want_min,
                                 double *qmin_out) noexcept nogil:
    """q[k] = (x-c_k)ᵀ D_k (x-c_k) for every k < K (:func:`rf_distance`'s arithmetic) and the
    RFs with q_k < qlim in index order, idx[j] for j < m; returns m and the smallest q_k in
    ``qmin_out`` (with diag_only only if ``want_min``, else inf). The list is built without a
    branch (every q is written, the count advances only for an active RF)."""
    cdef double qmin = INFINITY
    cdef double qk
    cdef Py_ssize_t k, m
    if diag_only:
        diag_distances(row, K, xn, n, q, cap, mirror_at(L, cap))
        if want_min:
            for k in range(K):
                qk = q[k]
                qmin = qk if qk < qmin else qmin
        m = 0
        for k in range(K):
            idx[m] = k
            m += 1 if q[k] < qlim else 0
        qmin_out[0] = qmin
        return m
    m = 0
    for k in range(K):
        qk = rf_distance_c(row, L, k, xn, n, diag_only)
        q[k] = qk
        idx[m] = k
        m += 1 if qk < qlim else 0
        qmin = qk if qk < qmin else qmin
    qmin_out[0] = qmin
    return m


def rf_distance(const double[::1] row, fb, fs, Py_ssize_t k, const double[::1] xn,
                Py_ssize_t n, bint diag_only):
    """q of RF k at xn (see ``rf_distance_c``); fb, fs: the field bases and strides."""
    cdef Lay L
    lay_from(&L, fb, fs)
    return rf_distance_c(&row[0], &L, k, &xn[0], n, diag_only)


def _diag_distances(const double[::1] row, Py_ssize_t K, const double[::1] xn, Py_ssize_t n,
                    double[::1] q, Py_ssize_t cap, Py_ssize_t mb):
    """q[k] for k < K from the transposed copy at mb (see ``diag_distances``)."""
    diag_distances(&row[0], K, &xn[0], n, &q[0], cap, mb)


# --------------------------------------------------------------------------- mirror

cdef inline void mirror_sync(double *row, const Lay *L, Py_ssize_t k, Py_ssize_t n,
                             Py_ssize_t cap) noexcept nogil:
    """Copy RF k's centre and m_diag into the transposed copy (``_layout.mirror_base``); every
    kernel that writes either calls it."""
    cdef Py_ssize_t mb = mirror_at(L, cap)
    cdef Py_ssize_t bc = L.fb[F_C] + k * L.fs[F_C]
    cdef Py_ssize_t bg = L.fb[F_MG] + k * L.fs[F_MG]
    cdef Py_ssize_t i
    for i in range(n):
        row[mb + i * cap + k] = row[bc + i]
        row[mb + (n + i) * cap + k] = row[bg + i]


def mirror_rebuild(double[:, ::1] fbuf, int64_t[:, ::1] ibuf, Py_ssize_t n):
    """The transposed copy of c and m_diag of every RF, from the fields (after the buffers were
    made or re-laid outside the kernels)."""
    cdef Lay L
    cdef Py_ssize_t o, k, cap
    for o in range(fbuf.shape[0]):
        cap = ibuf[o, I_CAP]
        lay_init(&L, n, cap)
        for k in range(ibuf[o, I_NRFS]):
            mirror_sync(&fbuf[o, 0], &L, k, n, cap)


# --------------------------------------------------------------------------- derivatives

cdef inline void dist_derivatives_flat(const double *row, Py_ssize_t bM, Py_ssize_t bD,
                                       double *ws, Py_ssize_t n, double dwdq, double ddwdqdq,
                                       double gamma, bint diag_only,
                                       bint meta) noexcept nogil:
    """Derivatives of w and of the penalty J₂ = γ Σ D_ij² with respect to the upper M.

    M and D of the RF are read from ``row`` at bM, bD (with diag_only bM points at diag(M)
    and D = M² is not read); dx = x - c from ws (W_DX); results go to the ws matrices W_DWDM,
    W_DJ2 (and W_DDW, W_DDJ2 with meta). q = |M dx|², so dq/dM_ij = 2 (M dx)_i dx_j,
    dw/dM_ij = dw/dq · dq/dM_ij and dJ₂/dM_ij = 4 γ (M D)_ij (LWPR sec. 3.2; D = MᵀM). Only
    the upper triangle (the diagonal with diag_only) is written, and only those entries are
    read by the update.
    """
    cdef Py_ssize_t o1 = wm(n, W_DWDM)
    cdef Py_ssize_t o2 = wm(n, W_DJ2)
    cdef Py_ssize_t o3 = wm(n, W_DDW)
    cdef Py_ssize_t o4 = wm(n, W_DDJ2)
    cdef Py_ssize_t dx = wv(n, W_DX)
    cdef Py_ssize_t i, j, l
    cdef double a, m, d, dq, v, sm2, md, mij
    if diag_only:
        for i in range(n):
            a = ws[dx + i] * ws[dx + i]
            m = row[bM + i]  # diag_only: bM points at diag(M) (the m_diag field)
            d = m * m
            dq = 2.0 * m * a
            ws[o1 + i * n + i] = dwdq * dq
            ws[o2 + i * n + i] = 4.0 * gamma * d * m
            if meta:
                ws[o3 + i * n + i] = ddwdqdq * dq * dq + 2.0 * dwdq * a
                ws[o4 + i * n + i] = 4.0 * gamma * (d + 2.0 * m * m)
    else:
        for i in range(n):
            v = 0.0
            sm2 = 0.0
            for l in range(i, n):
                v += row[bM + i * n + l] * ws[dx + l]
                sm2 += row[bM + i * n + l] * row[bM + i * n + l]
            for j in range(i, n):
                dq = 2.0 * v * ws[dx + j]
                ws[o1 + i * n + j] = dwdq * dq
                md = 0.0
                for l in range(i, n):
                    md += row[bM + i * n + l] * row[bD + l * n + j]
                ws[o2 + i * n + j] = 4.0 * gamma * md
                if meta:
                    mij = row[bM + i * n + j]
                    ws[o3 + i * n + j] = ddwdqdq * dq * dq + 2.0 * dwdq * ws[dx + j] * ws[dx + j]
                    ws[o4 + i * n + j] = 4.0 * gamma * (row[bD + j * n + j] + sm2 + mij * mij)


def dist_derivatives(M, D, dx, double dwdq, double ddwdqdq, double gamma, bint diag_only,
                     bint meta):
    """Test-facing wrapper of ``dist_derivatives_flat`` for one RF.

    M, D (n, n), dx = x - c (n,); returns dw/dM, dJ₂/dM, d²w/dM², d²J₂/dM² (n, n) each
    (element-wise second derivatives, as used by meta learning).
    """
    M = np.asarray(M, dtype=np.float64)
    D = np.asarray(D, dtype=np.float64)
    dx = np.asarray(dx, dtype=np.float64)
    cdef Py_ssize_t n = dx.shape[0]
    if diag_only:  # packed diagonal storage, as in the model's buffers
        Mp = np.zeros(n * n)
        Dp = np.zeros(n * n)
        for i in range(n):
            Mp[i] = M[i, i]
            Dp[i] = D[i, i]
        row_a = np.concatenate((Mp, Dp))
    else:
        row_a = np.concatenate((M.ravel(), D.ravel()))
    ws_a = make_ws(n)
    ws_a[wv(n, W_DX) : wv(n, W_DX) + n] = dx
    cdef double[::1] row = row_a
    cdef double[::1] ws = ws_a
    dist_derivatives_flat(&row[0], 0, n * n, &ws[0], n, dwdq, ddwdqdq, gamma, diag_only, meta)
    r = ws_a[: 6 * n * n].reshape((6, n, n))
    return r[W_DWDM].copy(), r[W_DJ2].copy(), r[W_DDW].copy(), r[W_DDJ2].copy()


# --------------------------------------------------------------------------- one RF

cdef inline double rf_predict(const double *row, const Lay *L, Py_ssize_t k, Py_ssize_t R,
                              const double *xn, Py_ssize_t n, double *ws,
                              double *sp_out) noexcept nogil:
    """Prediction of RF k and Σ_r s_r²/SSs2_r (in ``sp_out``) at xn (normalised units), LWPR
    Table 3. The newest projection is left out while it has seen ≤ 2·n samples (ref.)."""
    cdef Py_ssize_t z = wv(n, W_ZP)
    cdef Py_ssize_t bmx = L.fb[F_MX] + k * L.fs[F_MX]
    cdef Py_ssize_t i, r, Reff
    cdef double s, yp, sp
    for i in range(n):
        ws[z + i] = xn[i] - row[bmx + i]
    cdef Py_ssize_t bU = L.fb[F_U] + k * L.fs[F_U]
    cdef Py_ssize_t bP = L.fb[F_P] + k * L.fs[F_P]
    cdef Py_ssize_t bb = L.fb[F_BETA] + k * L.fs[F_BETA]
    cdef Py_ssize_t bs2 = L.fb[F_SS2] + k * L.fs[F_SS2]
    yp = row[L.fb[F_BETA0] + k * L.fs[F_BETA0]]
    sp = 0.0
    Reff = R if row[L.fb[F_ND] + k * L.fs[F_ND] + (R - 1)] > 2.0 * n else R - 1
    for r in range(Reff):
        s = 0.0
        for i in range(n):
            s += row[bU + r * n + i] * ws[z + i]
        yp += row[bb + r] * s
        sp += s * s / row[bs2 + r]
        if r < Reff - 1:
            for i in range(n):
                ws[z + i] -= row[bP + r * n + i] * s
    sp_out[0] = sp
    return yp


cdef void rf_init(double *row, int64_t *irow, const Lay *L, Py_ssize_t k, const double *xn,
                  double yn, Py_ssize_t n, Py_ssize_t tmpl, const double *hp) noexcept nogil:
    """Create RF k centred at xn with offset yn; D, M, α copied from RF ``tmpl`` if ≥ 0,
    else init_D, init_M, init_alpha (LWPR sec. 3.3; ref. lwpr_x_init_rf)."""
    cdef Py_ssize_t n_out = <Py_ssize_t>hp[HP_N_OUT]
    cdef Py_ssize_t hD = HP_BASE + n + n_out
    cdef Py_ssize_t hM = hD + n * n
    cdef Py_ssize_t hA = hD + 2 * n * n
    cdef double init_lambda = hp[HP_INIT_LAMBDA]
    cdef double init_s2 = hp[HP_INIT_S2]
    cdef Py_ssize_t R = 2 if n > 1 else 1
    cdef Py_ssize_t i, j, t
    cdef bint used, act
    cdef double e
    # reference rules: a copy of RF tmpl starts with tmpl's number of projections and its
    # offset β₀, and with x̄ = 0 (ref. lwpr_aux_init_rf)
    cdef bint ref = hp[HP_RULES] != 0.0
    if ref and tmpl >= 0:
        R = irow[I_HEADER + tmpl]
    irow[I_HEADER + k] = R
    cdef bint diag_only = hp[HP_DIAG_ONLY] != 0.0
    cdef Py_ssize_t bM = L.fb[F_M] + k * L.fs[F_M]
    cdef Py_ssize_t bD = L.fb[F_D] + k * L.fs[F_D]
    cdef Py_ssize_t bA = L.fb[F_ALPHA] + k * L.fs[F_ALPHA]
    cdef Py_ssize_t bB = L.fb[F_B] + k * L.fs[F_B]
    for i in range(n):
        row[L.fb[F_C] + k * L.fs[F_C] + i] = xn[i]
        row[L.fb[F_MX] + k * L.fs[F_MX] + i] = 0.0 if ref else xn[i]
        for j in range(n):
            t = i * n + j
            if tmpl >= 0:  # same representation (packed or full): a raw copy
                row[bM + t] = row[L.fb[F_M] + tmpl * L.fs[F_M] + t]
                row[bD + t] = row[L.fb[F_D] + tmpl * L.fs[F_D] + t]
                row[bA + t] = row[L.fb[F_ALPHA] + tmpl * L.fs[F_ALPHA] + t]
            elif diag_only:  # α packed: element (i, i) at position i; M, D live in m_diag
                row[bM + t] = 0.0
                row[bD + t] = 0.0
                row[bA + t] = hp[hA + t * (n + 1)] if t < n else 0.0
            else:
                row[bM + t] = hp[hM + t]
                row[bD + t] = hp[hD + t]
                row[bA + t] = hp[hA + t]
            used = t < n if diag_only else j >= i
            row[bB + t] = log(row[bA + t] + 1e-10) if used else 0.0
            row[L.fb[F_HM] + k * L.fs[F_HM] + t] = 0.0
            e = 1.0 if (i == j and i < R) else 0.0
            row[L.fb[F_U] + k * L.fs[F_U] + t] = e
            row[L.fb[F_P] + k * L.fs[F_P] + t] = e
            row[L.fb[F_SXY] + k * L.fs[F_SXY] + t] = 0.0
            row[L.fb[F_SSX] + k * L.fs[F_SSX] + t] = 0.0
        if not diag_only:
            row[L.fb[F_MG] + k * L.fs[F_MG] + i] = row[bM + i * n + i]
        elif tmpl >= 0:
            row[L.fb[F_MG] + k * L.fs[F_MG] + i] = row[L.fb[F_MG] + tmpl * L.fs[F_MG] + i]
        else:
            row[L.fb[F_MG] + k * L.fs[F_MG] + i] = hp[hM + i * (n + 1)]
        act = i < R
        row[L.fb[F_BETA] + k * L.fs[F_BETA] + i] = 0.0
        row[L.fb[F_SS2] + k * L.fs[F_SS2] + i] = init_s2 if act else 0.0
        row[L.fb[F_SSY] + k * L.fs[F_SSY] + i] = 0.0
        row[L.fb[F_H] + k * L.fs[F_H] + i] = 0.0
        row[L.fb[F_RR] + k * L.fs[F_RR] + i] = 0.0
        row[L.fb[F_SW] + k * L.fs[F_SW] + i] = 1e-10 if act else 0.0
        row[L.fb[F_SECV] + k * L.fs[F_SECV] + i] = 0.0
        row[L.fb[F_ND] + k * L.fs[F_ND] + i] = 1e-10 if act else 0.0
        row[L.fb[F_LAM] + k * L.fs[F_LAM] + i] = init_lambda if act else 0.0
        row[L.fb[F_S] + k * L.fs[F_S] + i] = 0.0
    cdef Py_ssize_t fB0 = L.fb[F_BETA0]
    row[fB0 + k * L.fs[F_BETA0]] = row[fB0 + tmpl * L.fs[F_BETA0]] if (ref and tmpl >= 0) else yn
    row[L.fb[F_SE2] + k * L.fs[F_SE2]] = 0.0
    row[L.fb[F_SSP] + k * L.fs[F_SSP]] = 0.0
    row[L.fb[F_TRUST] + k * L.fs[F_TRUST]] = 0.0
    row[L.fb[F_SECVC] + k * L.fs[F_SECVC]] = 0.0
    row[L.fb[F_SWC] + k * L.fs[F_SWC]] = 0.0
    row[L.fb[F_SSPC] + k * L.fs[F_SSPC]] = 0.0
    mirror_sync(row, L, k, n, irow[I_CAP])


cdef void rf_move(double *row, int64_t *irow, Py_ssize_t n, Py_ssize_t cap, Py_ssize_t src,
                  Py_ssize_t dst) noexcept nogil:
    """Copy every field of RF ``src`` into slot ``dst`` (used by pruning)."""
    cdef Lay L
    lay_init(&L, n, cap)
    cdef Py_ssize_t f, t, size, a, st
    for f in range(N_FIELDS):
        size = field_size(f, n)
        a = L.fb[f]
        st = L.fs[f]
        for t in range(size):
            row[a + dst * st + t] = row[a + src * st + t]
    irow[I_HEADER + dst] = irow[I_HEADER + src]
    mirror_sync(row, &L, dst, n, cap)


# --------------------------------------------------------------------------- reference rules
#
# rules="reference": the update of the reference library (lwpr 1.2.6, lwpr_aux.c) with its
# arithmetic in its order, so that a model reproduces the C library's to the last bits
# where the compilers agree: its dot products (blocks of four, then the remainder from the
# last element down), its distance (x-c)ᵀD(x-c) from D, not from M, its means with one
# reciprocal, sum_w counted in the regression step, its unguarded 1/(1-h), its step limit
# on positive steps only (α halved, b left), its projection test, pruning of the wider RF
# (smaller trace of D), new RFs copying the template's projections and β₀, and the
# prediction returned by update() made after the regression step of each RF. One kernel
# (:func:`rf_update`, :func:`submodel_update`) serves both rule sets; ``ref`` selects the
# reference's arithmetic where it differs, and its distance-metric step is its own
# (:func:`metric_step_ref`: its derivative formulas differ from this library's in almost
# every term's order).

cdef inline double ref_dot(const double *a, Py_ssize_t ia, Py_ssize_t sa, const double *b,
                           Py_ssize_t ib, Py_ssize_t sb, Py_ssize_t n) noexcept nogil:
    """Σ a[ia + sa·i]·b[ib + sb·i] in the order of the reference's lwpr_math_dot_product:
    blocks of four from the start, then the remaining elements from the last one down."""
    cdef double dp = 0.0
    cdef Py_ssize_t nb = n - n % 4
    cdef Py_ssize_t i
    for i in range(nb):
        dp += b[ib + sb * i] * a[ia + sa * i]
    i = n - 1
    while i > nb - 1:
        dp += b[ib + sb * i] * a[ia + sa * i]
        i -= 1
    return dp


cdef inline double rf_distance_ref(const double *row, const Lay *L, Py_ssize_t k,
                                   const double *xn, Py_ssize_t n, bint diag_only,
                                   double *ws) noexcept nogil:
    """q = Σ_j dx_j (D_j · dx) of RF k, as the reference computes it (dx = x - c in ws)."""
    cdef Py_ssize_t bc = L.fb[F_C] + k * L.fs[F_C]
    cdef Py_ssize_t dx = wv(n, W_ZP)
    cdef Py_ssize_t i, j, bg, bD
    cdef double q, m
    for i in range(n):
        ws[dx + i] = xn[i] - row[bc + i]
    q = 0.0
    if diag_only:
        bg = L.fb[F_MG] + k * L.fs[F_MG]
        for j in range(n):
            m = row[bg + j]
            q += ws[dx + j] * ((m * m) * ws[dx + j])
    else:
        bD = L.fb[F_D] + k * L.fs[F_D]
        for j in range(n):
            q += ws[dx + j] * ref_dot(row, bD + j * n, 1, ws, dx, 1, n)
    return q


cdef void metric_step(double *row, const Lay *L, Py_ssize_t k, Py_ssize_t R, double w,
                      double dwdq, double ddwdqdq, double e, double e_cv, double e_cv2,
                      double h, double hw, double W, double E, double tm, Py_ssize_t n,
                      const double *hp, double *ws, bint diag_only, bint meta) noexcept nogil:
    """This library's distance-metric step of :func:`rf_update` (LWPR Table 5): the
    leave-one-out gradient dJ/dM = dw/dM · dJ₁/dw + (w/W) dJ₂/dM, meta learning, the step
    limit and the memory traces; every division guarded. dx = x - c in ws (W_DX)."""
    cdef Py_ssize_t bMG = L.fb[F_MG] + k * L.fs[F_MG]
    cdef Py_ssize_t bM = L.fb[F_M] + k * L.fs[F_M]
    cdef Py_ssize_t bD = L.fb[F_D] + k * L.fs[F_D]
    cdef Py_ssize_t bAL = L.fb[F_ALPHA] + k * L.fs[F_ALPHA]
    cdef Py_ssize_t bB = L.fb[F_B] + k * L.fs[F_B]
    cdef Py_ssize_t bHM = L.fb[F_HM] + k * L.fs[F_HM]
    cdef Py_ssize_t bS2 = L.fb[F_SS2] + k * L.fs[F_SS2]
    cdef Py_ssize_t bH = L.fb[F_H] + k * L.fs[F_H]
    cdef Py_ssize_t bRR = L.fb[F_RR] + k * L.fs[F_RR]
    cdef Py_ssize_t bS = L.fb[F_S] + k * L.fs[F_S]
    cdef Py_ssize_t wDW = wm(n, W_DWDM)
    cdef Py_ssize_t wDDW = wm(n, W_DDW)
    cdef Py_ssize_t wDDJ = wm(n, W_DDJ2)
    cdef Py_ssize_t wOK = wv(n, W_OK)
    cdef Py_ssize_t wJ2 = wm(n, W_DJ2)
    cdef Py_ssize_t wJ = wm(n, W_DJDM)
    cdef Py_ssize_t le = wv(n, W_LE)
    cdef double gamma = hp[HP_PENALTY] / n
    cdef double sH = 0.0
    cdef double sR = 0.0
    cdef double sPse = 0.0
    cdef double ps, dJ1dw, wW, maxM, g, sHm, sH1, pse, dJ1J1dwdw, meta_rate, dwm, dd, aux
    cdef double bb, a, f, hnew, lim, delta, t_, one_h, fH, fR, lr, sr
    cdef Py_ssize_t r, i, j, j1, ts, t, l, bMM
    cdef bint finite
    for r in range(R):
        ps = ws[wOK + r] * row[bS + r] / row[bS2 + r]
        sH += 2.0 * ps * e * row[bH + r]
        sR += 2.0 * ps * ps * row[bRR + r]
        sPse += row[bS + r] * ps * e
    dJ1dw = -E / (W * W) + (e_cv2 - sH - sR) / W
    bMM = bMG if diag_only else bM  # diag_only: M is its diagonal, the m_diag field
    dist_derivatives_flat(row, bMM, bD, ws, n, dwdq, ddwdqdq, gamma, diag_only, meta)
    wW = w / W
    maxM = 0.0
    finite = True
    # storage index of M, D, α, b, h element (i, j): i (packed diagonal) or i·n + j
    for i in range(n):
        j1 = n if not diag_only else i + 1
        for j in range(i, j1):
            g = ws[wDW + i * n + j] * dJ1dw + wW * ws[wJ2 + i * n + j]
            ws[wJ + i * n + j] = g
            if not isfinite(g):
                finite = False
            ts = i if diag_only else i * n + j
            maxM = pmax(maxM, fabs(row[bMM + ts]))
    if finite and tm > 0.0:
        if meta:
            sHm = 0.0
            sH1 = 0.0
            for r in range(R):
                ps = ws[wOK + r] * row[bS + r] / row[bS2 + r]
                pse = ps * e
                sHm += (-pse / W - 2.0 * ps * sPse) * row[bH + r]
                sH1 += pse * row[bH + r]
            dJ1J1dwdw = (-e_cv2 / (W * W) - 2.0 / W * sHm + 2.0 / W * e * e * hw
                         - (e_cv2 - 2.0 * sH1) / (W * W) + E / (W * W * W))
            meta_rate = hp[HP_META_RATE]
            for i in range(n):
                j1 = n if not diag_only else i + 1
                for j in range(i, j1):
                    t = i * n + j
                    ts = i if diag_only else t
                    g = ws[wJ + t]
                    dwm = ws[wDW + t]
                    dd = ws[wDDW + t] * dJ1dw + dwm * dwm * dJ1J1dwdw + wW * ws[wDDJ + t]
                    aux = meta_rate * tm * g * row[bHM + ts]
                    aux = pmin(0.1, pmax(-0.1, aux))
                    bb = row[bB + ts] - aux
                    bb = pmin(10.0, pmax(-10.0, bb))
                    row[bB + ts] = bb
                    a = exp(bb)
                    row[bAL + ts] = a
                    f = 1.0 - a * dd * tm
                    if not f > 0.0:
                        f = 0.0
                    hnew = row[bHM + ts] * f - a * g * tm
                    row[bHM + ts] = hnew if isfinite(hnew) else 0.0
        lim = 0.1 * maxM
        for i in range(n):
            j1 = n if not diag_only else i + 1
            for j in range(i, j1):
                ts = i if diag_only else i * n + j
                delta = row[bAL + ts] * ws[wJ + i * n + j] * tm
                if delta > lim:
                    # step limit (ref.): a widening step above 0.1·max|M| halves the
                    # learning rate and is skipped; b = ln α is left as it is. Limiting
                    # steps of either sign, and setting b with the halving, were this
                    # library's departures: on the rule suite they made RFs shrink too
                    # slowly in n dimensions (8-D smooth task: nMSE 0.12 against the
                    # reference rules' 0.067; benchmarks/README.md)
                    row[bAL + ts] *= 0.5
                elif fabs(row[bMM + ts] - delta) > M_MAX:
                    # this library's guard, not the reference's: a shrinking step that
                    # would take |M_ij| beyond M_MAX (an RF narrower than 1e-50 in
                    # normalised units, only reached from hostile targets) is skipped
                    # and α halved, so that D = MᵀM cannot overflow
                    row[bAL + ts] *= 0.5
                else:
                    row[bMM + ts] -= delta
        if not diag_only:
            for i in range(n):
                row[bMG + i] = row[bM + i * n + i]
                for j in range(i, n):
                    t_ = 0.0
                    for l in range(0, i + 1):
                        t_ += row[bM + l * n + i] * row[bM + l * n + j]
                    row[bD + i * n + j] = t_
                    row[bD + j * n + i] = t_
    # memory traces (after the step, ref.)
    # 1/(1-h) as the reference (h > 1 makes it negative); only |1-h| < 1e-4 is
    # bounded, against a division by ~0. Bounding 1-h ≥ 1e-4 (this library's former
    # rule) changed which RFs grow in n dimensions, and lost with the reference's
    # pruning rule on the 8-D smooth task (benchmarks/README.md)
    one_h = 1.0 - h
    if fabs(one_h) < ONE_MINUS_H_FLOOR:
        one_h = ONE_MINUS_H_FLOOR
    fH = w / one_h * e_cv * tm
    fR = w * w * e_cv2 / one_h * tm
    if isfinite(fH) and isfinite(fR):
        for r in range(R):
            if ws[wOK + r] != 0.0:
                lr = ws[le + r]
                sr = row[bS + r]
                row[bH + r] = lr * row[bH + r] + fH * sr
                row[bRR + r] = lr * row[bRR + r] + fR * sr * sr


cdef void metric_step_ref(double *row, const Lay *L, Py_ssize_t k, Py_ssize_t R, double w,
                          double dwdq, double ddwdqdq, double e, double e_cv, double e_cv2,
                          double h, double W, double E, double tm, Py_ssize_t n,
                          const double *hp, double *ws, bint diag_only,
                          bint meta) noexcept nogil:
    """The reference's distance-metric step of :func:`rf_update` (lwpr_aux_update_distance_metric
    and lwpr_aux_dist_derivatives of lwpr 1.2.6, its arithmetic in its order: unguarded
    1/(1-h), the step limit on widening steps only). dx = x - c in ws (W_DX)."""
    cdef Py_ssize_t bMG = L.fb[F_MG] + k * L.fs[F_MG]
    cdef Py_ssize_t bM = L.fb[F_M] + k * L.fs[F_M]
    cdef Py_ssize_t bD = L.fb[F_D] + k * L.fs[F_D]
    cdef Py_ssize_t bAL = L.fb[F_ALPHA] + k * L.fs[F_ALPHA]
    cdef Py_ssize_t bB = L.fb[F_B] + k * L.fs[F_B]
    cdef Py_ssize_t bHM = L.fb[F_HM] + k * L.fs[F_HM]
    cdef Py_ssize_t bS2 = L.fb[F_SS2] + k * L.fs[F_SS2]
    cdef Py_ssize_t bH = L.fb[F_H] + k * L.fs[F_H]
    cdef Py_ssize_t bRR = L.fb[F_RR] + k * L.fs[F_RR]
    cdef Py_ssize_t bL = L.fb[F_LAM] + k * L.fs[F_LAM]
    cdef Py_ssize_t bS = L.fb[F_S] + k * L.fs[F_S]
    cdef Py_ssize_t wDW = wm(n, W_DWDM)
    cdef Py_ssize_t wDDW = wm(n, W_DDW)
    cdef Py_ssize_t wDDJ = wm(n, W_DDJ2)
    cdef Py_ssize_t wOK = wv(n, W_OK)
    cdef Py_ssize_t wJ = wm(n, W_DJ2)  # dJ2/dM, then dJ/dM (as the reference reuses it)
    cdef Py_ssize_t wDX = wv(n, W_DX)
    cdef Py_ssize_t wPS = wv(n, W_SOLD)
    cdef Py_ssize_t wPSE = wv(n, W_YT)
    cdef double penalty = hp[HP_PENALTY] / n
    cdef double e2, dJ1dw, ps, pse, wW, maxM, dxj, m, d, aux, dq, s_aux, s_aux1, m_ai, dxc
    cdef double am, sPse, dd1, meta_rate, g, dwm, ddJ, bb, al, delta, lim, v, lam, sj
    cdef Py_ssize_t j, a, c, i, t, c1
    penalty += penalty
    e2 = e * e
    dJ1dw = -E / W + e_cv2
    for j in range(R):
        if ws[wOK + j] != 0.0:
            ps = row[bS + j] / row[bS2 + j]
            pse = e * ps
            ws[wPS + j] = ps
            ws[wPSE + j] = pse
            dJ1dw -= 2.0 * pse * row[bH + j] + 2.0 * ps * ps * row[bRR + j]
        else:
            ws[wPS + j] = 0.0
            ws[wPSE + j] = 0.0
    dJ1dw /= W
    wW = w / W
    # derivatives (lwpr_aux_dist_derivatives), dJ/dM = wW·dJ2/dM + dJ1/dw·dw/dM
    maxM = 0.0
    if diag_only:
        for j in range(n):
            dxj = ws[wDX + j]
            m = row[bMG + j]
            d = m * m
            aux = 2.0 * m
            dq = dxj * dxj * aux
            ws[wDW + j] = dq * dwdq
            if meta:
                ws[wDDW + j] = ddwdqdq * dq * dq + 2.0 * dwdq * dxj * dxj
                ws[wDDJ + j] = penalty * (2.0 * d + aux * aux)
            ws[wJ + j] = wW * (penalty * d * aux) + ws[wDW + j] * dJ1dw
            if fabs(m) > maxM:
                maxM = fabs(m)
    else:
        for a in range(n):
            for c in range(a, n):
                dq = 0.0
                s_aux = 0.0
                s_aux1 = 0.0
                for i in range(a, n):
                    m_ai = row[bM + a * n + i]
                    dq += ws[wDX + i] * m_ai
                    s_aux += row[bD + i * n + c] * m_ai
                    if i == c:
                        s_aux1 += 2.0 * m_ai * m_ai
                    else:
                        s_aux1 += m_ai * m_ai
                t = a * n + c
                dxc = ws[wDX + c]
                dq *= 2.0 * dxc
                ws[wDW + t] = dq * dwdq
                if meta:
                    ws[wDDW + t] = ddwdqdq * dq * dq + 2.0 * dwdq * dxc * dxc
                    ws[wDDJ + t] = 2.0 * penalty * (row[bD + c * n + c] + s_aux1)
                ws[wJ + t] = wW * (2.0 * penalty * s_aux) + dJ1dw * ws[wDW + t]
                am = fabs(row[bM + t])
                if am > maxM:
                    maxM = am
    if meta:
        sPse = 0.0
        for j in range(R):
            sPse += row[bS + j] * ws[wPSE + j]
        dd1 = 2.0 * (e2 * h / w - e_cv2 / W) + E / (W * W)
        for j in range(R):
            dd1 += 4.0 * (ws[wPSE + j] / W + ws[wPS + j] * sPse) * row[bH + j]
        dd1 /= W
        meta_rate = hp[HP_META_RATE]
        for a in range(n):
            c1 = a + 1 if diag_only else n
            for c in range(a, c1):
                t = a if diag_only else a * n + c
                g = ws[wJ + t]
                dwm = ws[wDW + t]
                ddJ = wW * ws[wDDJ + t] + ws[wDDW + t] * dJ1dw + dwm * dwm * dd1
                aux = meta_rate * tm * g * row[bHM + t]
                if aux > 0.1:
                    aux = 0.1
                elif aux < -0.1:
                    aux = -0.1
                bb = row[bB + t] - aux
                if bb > 10.0:
                    bb = 10.0
                elif bb < -10.0:
                    bb = -10.0
                row[bB + t] = bb
                al = exp(bb)
                row[bAL + t] = al
                aux = 1.0 - al * ddJ * tm
                if aux < 0.0:
                    aux = 0.0
                row[bHM + t] = row[bHM + t] * aux - al * tm * g
    lim = 0.1 * maxM
    for a in range(n):
        c1 = a + 1 if diag_only else n
        for c in range(a, c1):
            t = a if diag_only else a * n + c
            delta = row[bAL + t] * tm * ws[wJ + t]
            if delta > lim:
                row[bAL + t] *= 0.5
            elif diag_only:
                row[bMG + a] -= delta
            else:
                row[bM + t] -= delta
    if not diag_only:
        for c in range(n):
            row[bMG + c] = row[bM + c * n + c]
            for i in range(c, n):
                v = ref_dot(row, bM + i, n, row, bM + c, n, c + 1)
                row[bD + i * n + c] = v
                row[bD + c * n + i] = v
    for j in range(R):
        if ws[wOK + j] != 0.0:
            lam = row[bL + j]
            sj = row[bS + j]
            row[bH + j] = lam * row[bH + j] + (w / (1.0 - h)) * sj * e_cv * tm
            row[bRR + j] = lam * row[bRR + j] + (w * w * e_cv2 / (1.0 - h)) * sj * sj * tm


cdef inline double dot_in_order(const double *a, Py_ssize_t ia, const double *b, Py_ssize_t ib,
                                Py_ssize_t n, bint ref) noexcept nogil:
    """Σ_i a[ia + i]·b[ib + i]: from the first element up, or (ref) in the order of the
    reference's lwpr_math_dot_product (:func:`ref_dot`)."""
    cdef double t
    cdef Py_ssize_t i
    if ref:
        return ref_dot(a, ia, 1, b, ib, 1, n)
    t = 0.0
    for i in range(n):
        t += a[ia + i] * b[ib + i]
    return t


cdef double rf_update(double *row, int64_t *irow, const Lay *L, Py_ssize_t k, double w,
                      double dwdq, double ddwdqdq, const double *xn, double yn, Py_ssize_t n,
                      const double *hp, double *ws, bint ref) noexcept nogil:
    """Update RF k with (xn, yn) at activation w (LWPR Tables 3-5 and sec. 3).

    1. weighted means x̄, β₀; 2. incremental PLS with forgetting (λ per projection);
    3. leave-one-out distance-metric gradient step on M (optionally meta learning);
    4. projection addition; 5. forgetting schedule λ ← τλ + λ_f(1-τ).

    ``ref`` (rules="reference"): the reference's update (lwpr 1.2.6: lwpr_aux_update_means,
    _update_regression, _update_distance_metric, _check_add_projection and the counts of
    _update_one_T) with its arithmetic in its order, returning the RF's prediction after its
    regression step (normalised units). Otherwise this library's rules: every division is
    guarded so that no valid input can make the state non-finite, the confidence statistics
    are kept from the RF's first sample, the "enough data" thresholds are capped at
    λ = 0.99999 and forgetting may follow the activation; returns 0. The two differ only where
    the comments say "ref" below.
    """
    cdef Py_ssize_t bC = L.fb[F_C] + k * L.fs[F_C]
    cdef Py_ssize_t bMX = L.fb[F_MX] + k * L.fs[F_MX]
    cdef Py_ssize_t bU = L.fb[F_U] + k * L.fs[F_U]
    cdef Py_ssize_t bP = L.fb[F_P] + k * L.fs[F_P]
    cdef Py_ssize_t bSXY = L.fb[F_SXY] + k * L.fs[F_SXY]
    cdef Py_ssize_t bSSX = L.fb[F_SSX] + k * L.fs[F_SSX]
    cdef Py_ssize_t bBE = L.fb[F_BETA] + k * L.fs[F_BETA]
    cdef Py_ssize_t bS2 = L.fb[F_SS2] + k * L.fs[F_SS2]
    cdef Py_ssize_t bSY = L.fb[F_SSY] + k * L.fs[F_SSY]
    cdef Py_ssize_t bH = L.fb[F_H] + k * L.fs[F_H]
    cdef Py_ssize_t bRR = L.fb[F_RR] + k * L.fs[F_RR]
    cdef Py_ssize_t bSW = L.fb[F_SW] + k * L.fs[F_SW]
    cdef Py_ssize_t bEV = L.fb[F_SECV] + k * L.fs[F_SECV]
    cdef Py_ssize_t bND = L.fb[F_ND] + k * L.fs[F_ND]
    cdef Py_ssize_t bL = L.fb[F_LAM] + k * L.fs[F_LAM]
    cdef Py_ssize_t bS = L.fb[F_S] + k * L.fs[F_S]
    cdef Py_ssize_t iB0 = L.fb[F_BETA0] + k * L.fs[F_BETA0]
    cdef Py_ssize_t iE2 = L.fb[F_SE2] + k * L.fs[F_SE2]
    cdef Py_ssize_t iSP = L.fb[F_SSP] + k * L.fs[F_SSP]
    cdef Py_ssize_t iTR = L.fb[F_TRUST] + k * L.fs[F_TRUST]
    cdef Py_ssize_t wX = wm(n, W_XRES)
    cdef Py_ssize_t wSO = wv(n, W_SOLD)  # projections with the old U, P; ref: then s/SSs2
    cdef Py_ssize_t wEC = wv(n, W_ECV)
    cdef Py_ssize_t wYT = wv(n, W_YT)  # regression targets; ref: then e·s/SSs2
    cdef Py_ssize_t wXM = wv(n, W_XMZ)
    cdef Py_ssize_t wZ = wv(n, W_Z)
    cdef Py_ssize_t wUN = wv(n, W_UNORM)
    cdef Py_ssize_t wOK = wv(n, W_OK)
    cdef Py_ssize_t wDX = wv(n, W_DX)
    cdef Py_ssize_t le = wv(n, W_LE)
    cdef Py_ssize_t R = irow[I_HEADER + k]
    cdef double two_n = 2.0 * n
    cdef Py_ssize_t r, i, Reff, iEC, iWC, iPC
    cdef double swl, inv, v, b0, ymz, acc, sp_, t, bs, e_eff, lslow, wy, sp, sp_eff, lr, so
    cdef double ws_, sy, sx, l0, yp, e, one_l0, ec, e_cv, hw, h, W, E, ratio, ratio2, tm
    cdef double e_cv2, den, mse_r, mse_r1, ndR, tau, lf
    cdef bint all_ok, enough0, okr, add, diag_only, meta
    # forgetting factor of this update per projection: λ (reference), or λ^w when forgetting
    # follows the activation (an RF then forgets in proportion to the data it is given)
    cdef bint by_w = hp[HP_FORGET_BY_ACTIVATION] != 0.0 and not ref
    for r in range(R):
        ws[le + r] = pow(row[bL + r], w) if by_w else row[bL + r]

    # ---- 1. means (LWPR Table 3, step 1; ref. lwpr_aux_update_means)
    swl = row[bSW] * ws[le]
    if ref:  # ref: one reciprocal
        inv = 1.0 / (swl + w)
        for i in range(n):
            v = (swl * row[bMX + i] + w * xn[i]) * inv
            row[bMX + i] = v
            ws[wXM + i] = xn[i] - v
        b0 = (swl * row[iB0] + w * yn) * inv
    else:
        den = swl + w
        for i in range(n):
            v = (swl * row[bMX + i] + w * xn[i]) / den
            row[bMX + i] = v
            ws[wXM + i] = xn[i] - v
        b0 = (swl * row[iB0] + w * yn) / den
    row[iB0] = b0
    ymz = yn - b0

    # ---- 2. PLS regression (LWPR Table 3, step 2); projections with the old U, P
    for i in range(n):
        ws[wX + i] = ws[wXM + i]
    acc = 0.0
    for r in range(R):
        if r > 0:
            sp_ = ws[wSO + r - 1]
            for i in range(n):
                ws[wX + r * n + i] = ws[wX + (r - 1) * n + i] - row[bP + (r - 1) * n + i] * sp_
        t = dot_in_order(row, bU + r * n, ws, wX + r * n, n, ref)
        ws[wSO + r] = t
        bs = row[bBE + r] * t
        if ref:
            acc = bs if r == 0 else bs + acc
        else:
            acc += bs
        ws[wEC + r] = ymz - acc  # cross-validated residuals (β before the update)
    if ref:  # ref: sum_w is counted here (this library: with the other counts, step 5)
        for r in range(R):
            row[bSW + r] = row[bSW + r] * ws[le + r] + w
    Reff = R if row[bND + R - 1] > two_n else R - 1  # projections used by the prediction
    if Reff > 0:
        e_eff = ws[wEC + Reff - 1]
    else:
        e_eff = 0.0 if ref else ymz
    ws[wYT] = ymz
    for r in range(1, R):
        ws[wYT + r] = ws[wEC + r - 1]
    for r in range(R):
        lslow = 0.9 + 0.1 * row[bL + r]  # slower forgetting of the directions (ref.)
        if by_w:
            lslow = pow(lslow, w)
        wy = w * ws[wYT + r]
        t = 0.0
        for i in range(n):
            v = lslow * row[bSXY + r * n + i] + wy * ws[wX + r * n + i]
            row[bSXY + r * n + i] = v
            t += v * v
        ws[wUN + r] = t
    if ref:  # ref: each direction normalised unless (nearly) zero
        for r in range(R):
            t = ws[wUN + r]
            if t > 1e-24:
                inv = 1.0 / sqrt(t)
                for i in range(n):
                    row[bU + r * n + i] = inv * row[bSXY + r * n + i]
    else:  # all or none
        all_ok = True
        for r in range(R):
            if not sqrt(ws[wUN + r]) > 1e-12:
                all_ok = False
        if all_ok:
            for r in range(R):
                inv = 1.0 / sqrt(ws[wUN + r])
                for i in range(n):
                    row[bU + r * n + i] = row[bSXY + r * n + i] * inv
    sp = 0.0
    sp_eff = 0.0
    for r in range(R):
        lr = ws[le + r]
        so = ws[wSO + r]
        v = lr * row[bS2 + r] + w * so * so
        if not ref and not v > SS2_FLOOR:
            v = SS2_FLOOR
        row[bS2 + r] = v
        inv = 1.0 / v
        ws_ = w * so
        if ref:
            sy = lr * row[bSY + r] + ws[wYT + r] * ws_
        else:
            sy = lr * row[bSY + r] + w * ws[wYT + r] * so
        row[bSY + r] = sy
        row[bBE + r] = sy * inv
        for i in range(n):
            sx = lr * row[bSSX + r * n + i] + ws_ * ws[wX + r * n + i]
            row[bSSX + r * n + i] = sx
            row[bP + r * n + i] = sx * inv
        if ref:
            sp += ws_ * ws_ * inv
        else:
            sp += so * so * inv
            if r < Reff:
                sp_eff += so * so * inv
    if ref:
        row[iSP] = ws[le + R - 1] * row[iSP] + sp
    else:
        row[iSP] = ws[le + R - 1] * row[iSP] + w * w * sp
        # the confidence statistics, from the RF's first sample (this library's)
        l0 = ws[le]
        iEC = L.fb[F_SECVC] + k * L.fs[F_SECVC]
        iWC = L.fb[F_SWC] + k * L.fs[F_SWC]
        iPC = L.fb[F_SSPC] + k * L.fs[F_SSPC]
        row[iEC] = l0 * row[iEC] + w * e_eff * e_eff
        row[iWC] = l0 * row[iWC] + w
        row[iPC] = l0 * row[iPC] + w * w * sp_eff
    # new projections after the update (ref. lwpr_aux_compute_projection)
    for i in range(n):
        ws[wZ + i] = ws[wXM + i]
    for r in range(R):
        t = dot_in_order(row, bU + r * n, ws, wZ, n, ref)
        row[bS + r] = t
        if r < R - 1:
            for i in range(n):
                ws[wZ + i] -= row[bP + r * n + i] * t
    yp = 0.0
    for r in range(Reff):  # the newest projection does not contribute yet (ref.)
        yp += row[bBE + r] * row[bS + r]
    e = ymz - yp
    one_l0 = 1.0 - row[bL]
    if not ref:
        one_l0 = pmax(one_l0, ONE_MINUS_LAMBDA_FLOOR)
    enough0 = row[bND] * one_l0 > 0.1
    if enough0:
        for r in range(R):
            ec = ws[wEC + r]
            row[bEV + r] = ws[le + r] * row[bEV + r] + w * ec * ec
        row[iE2] = ws[le + R - 1] * row[iE2] + w * e * e
    e_cv = e_eff  # cv error of the projections in use (ref.)
    if row[bND] > two_n:  # (ref.: a count of the first projection; stays set)
        row[iTR] = 1.0

    # ---- 3. distance metric (LWPR Table 5; ref. lwpr_aux_update_distance_metric)
    if hp[HP_UPDATE_D] != 0.0 and enough0:
        diag_only = hp[HP_DIAG_ONLY] != 0.0
        meta = hp[HP_META] != 0.0
        hw = 0.0
        for r in range(R):
            okr = row[bND + r] * one_l0 > 0.1  # with λ of the first projection (ref.)
            ws[wOK + r] = 1.0 if okr else 0.0
            if okr:
                hw += row[bS + r] * row[bS + r] / row[bS2 + r]
        h = w * hw
        W = row[bSW] if ref else row[bSW] * ws[le] + w
        E = row[bEV + (Reff if Reff > 1 else 1) - 1]
        ratio = row[iE2] / (E + 1e-10)
        ratio2 = ratio * ratio
        tm = ratio2 * ratio2  # transient multiplier (ref.)
        if ref:
            if tm > 1.0:
                tm = 1.0
        else:
            tm = pmin(1.0, tm)
        e_cv2 = e_cv * e_cv
        for i in range(n):
            ws[wDX + i] = xn[i] - row[bC + i]
        if ref:
            metric_step_ref(row, L, k, R, w, dwdq, ddwdqdq, e, e_cv, e_cv2, h, W, E, tm, n, hp,
                            ws, diag_only, meta)
        else:
            metric_step(row, L, k, R, w, dwdq, ddwdqdq, e, e_cv, e_cv2, h, hw, W, E, tm, n,
                        hp, ws, diag_only, meta)
        mirror_sync(row, L, k, n, irow[I_CAP])

    # ---- 4. add a projection (ref. lwpr_x_check_add_projection)
    if R < n:
        mse_r = row[bEV + R - 1] / row[bSW + R - 1] + 1e-10
        mse_r1 = row[bEV + R - 2] / row[bSW + R - 2] + 1e-10
        ndR = row[bND + R - 1]
        if ref:
            add = (mse_r < hp[HP_ADD_THRESHOLD] * mse_r1 and ndR > 0.99 * row[bND]
                   and ndR * (1.0 - row[bL + R - 1]) > 0.5)
        else:
            add = (mse_r / mse_r1 < hp[HP_ADD_THRESHOLD] and ndR / row[bND] > 0.99
                   and ndR * pmax(1.0 - row[bL + R - 1], ONE_MINUS_LAMBDA_FLOOR) > 0.5)
        if add:
            row[bBE + R] = 0.0
            for i in range(n):
                row[bSXY + R * n + i] = 0.0
                row[bSSX + R * n + i] = 0.0
                row[bU + R * n + i] = 1.0 if i == R else 0.0
                row[bP + R * n + i] = 1.0 if i == R else 0.0
            row[bS2 + R] = hp[HP_INIT_S2]
            row[bSY + R] = 0.0
            row[bH + R] = 0.0
            row[bRR + R] = 0.0
            row[bSW + R] = 1e-10
            row[bEV + R] = 0.0
            row[bND + R] = 0.0
            row[bL + R] = hp[HP_INIT_LAMBDA]
            ws[le + R] = pow(hp[HP_INIT_LAMBDA], w) if by_w else hp[HP_INIT_LAMBDA]
            row[bS + R] = 0.0
            row[iSP] = 0.0
            R += 1
            irow[I_HEADER + k] = R

    # ---- 5. counts and forgetting schedule
    tau = hp[HP_TAU_LAMBDA]
    lf = hp[HP_FINAL_LAMBDA] * (1.0 - tau)
    for r in range(R):
        lr = row[bL + r]
        if not ref:
            row[bSW + r] = row[bSW + r] * ws[le + r] + w
        row[bND + r] = row[bND + r] * ws[le + r] + 1.0
        if by_w:  # the schedule advances by the data given: λ_f − λ ← τ^w (λ_f − λ)
            row[bL + r] = hp[HP_FINAL_LAMBDA] - (hp[HP_FINAL_LAMBDA] - lr) * pow(tau, w)
        else:
            row[bL + r] = tau * lr + lf
    return yp + b0 if ref else 0.0


# --------------------------------------------------------------------------- one sub-model

cdef double submodel_update(double *row, int64_t *irow, const double *hp, const double *xn,
                            double yn, Py_ssize_t n, double *aq, double *ak, double *ws,
                            bint cached, const double *ypc, bint yp_cached) noexcept nogil:
    """:func:`submodel_update_n`, with n a constant for the arm's inverse models (8 inputs,
    6 without the force) and for 2 inputs (the cross task of benchmarks/lwpr_vs_reference.py):
    the compiler then specialises the update for that n (unrolled loops over the inputs,
    folded offsets; the same arithmetic in the same order)."""
    if n == 8:
        return submodel_update_n(row, irow, hp, xn, yn, 8, aq, ak, ws, cached, ypc, yp_cached)
    if n == 6:
        return submodel_update_n(row, irow, hp, xn, yn, 6, aq, ak, ws, cached, ypc, yp_cached)
    if n == 2:
        return submodel_update_n(row, irow, hp, xn, yn, 2, aq, ak, ws, cached, ypc, yp_cached)
    return submodel_update_n(row, irow, hp, xn, yn, n, aq, ak, ws, cached, ypc, yp_cached)


cdef inline double submodel_update_n(double *row, int64_t *irow, const double *hp,
                                     const double *xn, double yn, Py_ssize_t n, double *aq,
                                     double *ak, double *ws, bint cached, const double *ypc,
                                     bint yp_cached) noexcept nogil:
    """One update of a sub-model (one output); returns the prediction.

    Every RF with w > update_cutoff is updated, in index order (:func:`rf_update`); a new RF
    when no w exceeds w_gen; when the two most active RFs both exceed w_prune, the wider one
    (smaller trace of D) is removed. The prediction is Σ w ŷ_k / Σ w over the trustworthy
    RFs: ŷ_k made before the update (this library's rules) or after the RF's regression step
    (rules="reference", ref. lwpr_aux_update_one_T and lwpr_aux_update_one_add_prune, where
    the distance is computed from D and pruning is skipped when an RF was added).
    ``aq``, ``ak`` (cap each) are scratch: q and index of the RFs that can be active.
    ``cached``: aq already holds q_k of every RF at xn (the prediction cache, see
    ``PC_VALID``; this library's rules only), and with ``yp_cached`` ``ypc`` holds ŷ_k of
    every trustworthy RF with w > update_cutoff: they are read instead of computed (the same
    values). The caller guarantees n_rfs < cap (room for one new RF).
    """
    cdef bint ref = hp[HP_RULES] != 0.0
    cdef Py_ssize_t K = irow[I_NRFS]
    cdef Py_ssize_t cap = irow[I_CAP]
    cdef Lay L
    lay_init(&L, n, cap)
    cdef bint diag_only = hp[HP_DIAG_ONLY] != 0.0
    cdef int kind = <int>hp[HP_KERNEL]
    cdef double cut = hp[HP_UPDATE_CUTOFF]
    cdef double robust = 0.0 if ref else hp[HP_ROBUST]
    cdef double qlim = q_limit(cut, kind)
    # activations: the kernel is monotone in q, so best / second best follow from q. The
    # RFs that can be active (q < qlim) are listed in index order in aq (q) and ak (k), so
    # that the loops after this one visit them only.
    cdef Py_ssize_t best = -1
    cdef double qbest = INFINITY
    cdef Py_ssize_t second = -1
    cdef double q2 = INFINITY
    cdef Py_ssize_t m = 0
    cdef Py_ssize_t k, j, i, last, tmpl, hM
    cdef double q, wbest, w2, ysum, wsum, w, d1, d2, yp_k, swc, lim2, r, rho, pred, ratio
    cdef double w_gen, tr1, tr2, m1, m2, sp_unused
    cdef Py_ssize_t ftr
    cdef bint collapsed, added
    for k in range(K):
        if cached:  # (aq[k] is read before any aq[m], m <= k, is written)
            q = aq[k]
        elif ref:  # ref: from D, in the reference's order
            q = rf_distance_ref(row, &L, k, xn, n, diag_only, ws)
        else:
            q = rf_distance_c(row, &L, k, xn, n, diag_only)
        if not q == q:
            q = INFINITY
        aq[m] = q  # (the list of candidates grows without a branch)
        ak[m] = k
        m += 1 if q < qlim else 0
        if q < qbest:
            second = best
            q2 = qbest
            best = k
            qbest = q
        elif q < q2:
            second = k
            q2 = q
    wbest = kernel_w_c(qbest, kind) if best >= 0 else 0.0
    w2 = kernel_w_c(q2, kind) if second >= 0 else 0.0
    ysum = 0.0
    wsum = 0.0
    ftr = L.fb[F_TRUST]
    for j in range(m):  # in index order, as the reference
        q = aq[j]
        k = <Py_ssize_t>ak[j]
        w = kernel_w_c(q, kind)
        if not w > cut:
            continue
        kernel_dw_c(q, w, kind, &d1, &d2)
        if ref:
            yp_k = rf_update(row, irow, &L, k, w, d1, d2, xn, yn, n, hp, ws, True)
            if row[ftr + k * L.fs[F_TRUST]] != 0.0:
                ysum += w * yp_k
                wsum += w
            continue
        if row[ftr + k * L.fs[F_TRUST]] != 0.0:
            if yp_cached:
                yp_k = ypc[k]
            else:
                yp_k = rf_predict(row, &L, k, irow[I_HEADER + k], xn, n, ws, &sp_unused)
            ysum += w * yp_k
            wsum += w
            if robust > 0.0:
                # robust update (this library's): a residual beyond robust times the
                # RF's own error scale σ_k (σ_k² = Σ w e_cv² / Σ w, the confidence
                # statistics) scales the sample's weight by (robust σ_k / |r|)², so
                # that its contribution w r² to the error statistics that drive the
                # metric and the regression is at most robust² σ_k² w (a redescending
                # weight, as Cauchy/Tukey M-estimators; Huber 1981)
                swc = row[L.fb[F_SWC] + k * L.fs[F_SWC]]
                if swc > 0.0:
                    lim2 = robust * robust * row[L.fb[F_SECVC] + k * L.fs[F_SECVC]] / swc
                    r = yn - yp_k
                    if lim2 > 0.0 and r * r > lim2:
                        rho = lim2 / (r * r)
                        w *= rho
                        d1 *= rho
                        d2 *= rho
        rf_update(row, irow, &L, k, w, d1, d2, xn, yn, n, hp, ws, False)
    pred = ysum / wsum if wsum > 0.0 else NAN
    # Remove the RFs this update has collapsed (this library's rule, off by default; the
    # reference has none). The leave-one-out gradient of M_ii is proportional to M_ii, so
    # M_ii -> 0 is an absorbing state: an RF centred on a thin ridge can widen along it
    # without bound (cross task, seed 4: M22 from 3.6 to 7e-71), and its activation then
    # exceeds w_gen over the whole strip, so no RF is ever created there again. Removed, the
    # region gets new RFs by the w_gen rule. Descending k, so moving the last RF into a
    # freed slot never skips a candidate; counted in n_pruned.
    ratio = 0.0 if ref else hp[HP_COLLAPSE_RATIO]
    if ratio > 0.0 and hp[HP_UPDATE_D] != 0.0:
        hM = HP_BASE + n + <Py_ssize_t>hp[HP_N_OUT] + n * n
        j = m - 1
        while j > -1:
            k = <Py_ssize_t>ak[j]
            if not kernel_w_c(aq[j], kind) > cut:
                j -= 1
                continue  # not updated
            collapsed = False
            for i in range(n):
                if fabs(row[L.fb[F_MG] + k * L.fs[F_MG] + i]) < ratio * fabs(hp[hM + i * (n + 1)]):
                    collapsed = True
            if not collapsed:
                j -= 1
                continue
            last = K - 1
            if k != last:
                rf_move(row, irow, n, cap, last, k)
            K = last
            irow[I_NRFS] = K
            irow[I_NPRUNED] += 1
            if best == k:  # the second best takes its place
                best = second
                wbest = w2
                second = -1
                w2 = 0.0
            elif second == k:
                second = -1
                w2 = 0.0
            if best == last:
                best = k
            if second == last:
                second = k
            j -= 1
    # add an RF (LWPR sec. 3.3)
    w_gen = hp[HP_W_GEN]
    added = not wbest > w_gen
    if added:
        tmpl = best if (best >= 0 and wbest > 0.1 * w_gen and row[ftr + best * L.fs[F_TRUST]] != 0.0) else -1
        rf_init(row, irow, &L, K, xn, yn, n, tmpl, hp)
        K += 1
        irow[I_NRFS] = K
    # prune: of two RFs both active above w_prune remove the wider one (smaller trace D);
    # ref: not in an update that added an RF
    if second >= 0 and w2 > hp[HP_W_PRUNE] and not (ref and added):
        tr1 = 0.0
        tr2 = 0.0
        for i in range(n):
            if diag_only:  # D = diag(m_diag²)
                m1 = row[L.fb[F_MG] + second * L.fs[F_MG] + i]
                m2 = row[L.fb[F_MG] + best * L.fs[F_MG] + i]
                tr1 += m1 * m1
                tr2 += m2 * m2
            else:
                tr1 += row[L.fb[F_D] + second * L.fs[F_D] + i * (n + 1)]
                tr2 += row[L.fb[F_D] + best * L.fs[F_D] + i * (n + 1)]
        # (ref.) the wider RF (smaller trace of D) is removed: removing the narrower, as
        # the reference's documentation describes, cost 2.2x nMSE on the 25-D cross
        j = best if tr2 < tr1 else second
        if j != K - 1:
            rf_move(row, irow, n, cap, K - 1, j)
        K -= 1
        irow[I_NRFS] = K
        irow[I_NPRUNED] += 1
    irow[I_NDATA] += 1
    return pred


# --------------------------------------------------------------------------- entry points

cdef inline int validate_sample(const double *hp, const double *x, const double *y,
                                Py_ssize_t n, Py_ssize_t n_out) noexcept nogil:
    cdef Py_ssize_t a_in = HP_BASE
    cdef Py_ssize_t a_out = HP_BASE + n
    cdef Py_ssize_t i, o
    for i in range(n):
        if not fabs(x[i] / hp[a_in + i]) <= C_MAX_ABS:  # also catches NaN
            return LWPR_BAD_X
    for o in range(n_out):
        if not fabs(y[o] / hp[a_out + o]) <= C_MAX_ABS:
            return LWPR_BAD_Y
    return LWPR_OK


cdef inline void forget_shared_geometry(const LWPRBuffers *m, Py_ssize_t n) noexcept nogil:
    """Clear ``PC_SHARED``: an update or a fit may change the RFs' geometry."""
    cdef Py_ssize_t cap = m.ibuf[I_CAP]
    m.scr[cache_base(n, cap) + cap + C_PC_SHARED] = 0.0


cdef inline int update_precheck(const LWPRBuffers *m, const double *x, const double *y,
                                Py_ssize_t n, Py_ssize_t n_out) noexcept nogil:
    """OK, or why an update must not start: BAD_X / BAD_Y (non-finite sample) or NEED_GROW
    (some sub-model is at capacity). Nothing is changed either way."""
    cdef int code = validate_sample(m.hp, x, y, n, n_out)
    cdef Py_ssize_t o
    cdef Py_ssize_t il = I_HEADER + m.ibuf[I_CAP]
    if code != LWPR_OK:
        return code
    for o in range(n_out):
        if m.ibuf[o * il + I_NRFS] >= m.ibuf[o * il + I_CAP]:
            return LWPR_NEED_GROW
    return LWPR_OK


cdef void update_one_output(const LWPRBuffers *m, Py_ssize_t o, const double *x,
                            const double *y, double *out, Py_ssize_t n,
                            Py_ssize_t n_out) noexcept nogil:
    cdef const double *hp = m.hp
    cdef Py_ssize_t a_in = HP_BASE
    cdef Py_ssize_t a_out = HP_BASE + n
    cdef Py_ssize_t cap0 = m.ibuf[I_CAP]
    cdef int64_t *irow = m.ibuf + o * (I_HEADER + cap0)
    cdef Py_ssize_t cap = irow[I_CAP]
    cdef double *srow = m.scr + o * scratch_len(n, cap)
    cdef double *xn = srow
    cdef double *act = srow + n
    cdef double *ws = srow + n + 2 * cap
    cdef double *ypc = srow + cache_base(n, cap)
    cdef double *tag = ypc + cap
    cdef Py_ssize_t i
    cdef double v, yn, pred
    # the prediction cache holds this very sample (see PC_VALID): bit for bit the same xn (the
    # sign of a zero too) and as many RFs
    cdef bint cached = (tag[C_PC_VALID] == 1.0 and tag[C_PC_K] == irow[I_NRFS]
                        and hp[HP_RULES] == 0.0)
    for i in range(n):
        v = x[i] / hp[a_in + i]
        if not (v == xn[i] and copysign(1.0, v) == copysign(1.0, xn[i])):
            cached = False
        xn[i] = v
    cdef bint yp_cached = cached and tag[C_PC_CUTOFF] <= hp[HP_UPDATE_CUTOFF]
    tag[C_PC_VALID] = 0.0  # (the update overwrites act)
    yn = y[o] / hp[a_out + o]
    pred = submodel_update(m.fbuf + o * m.fl, irow, hp, xn, yn, n, act, act + cap, ws, cached,
                           ypc, yp_cached)
    out[o] = pred * hp[a_out + o]


cdef int lwpr_update(const LWPRBuffers *m, const double *x, const double *y,
                     double *out) noexcept nogil:
    """One sample (x (n_in,), y (n_out,)) in physical units; writes the pre-update prediction
    to out (n_out,). Returns LWPR_OK, LWPR_BAD_X / LWPR_BAD_Y (too large or non-finite
    input, nothing changed) or LWPR_NEED_GROW (some sub-model is at capacity, nothing
    changed: grow and call again)."""
    cdef Py_ssize_t n = <Py_ssize_t>m.hp[HP_N_IN]
    cdef Py_ssize_t n_out = <Py_ssize_t>m.hp[HP_N_OUT]
    cdef int code = update_precheck(m, x, y, n, n_out)
    cdef Py_ssize_t o
    if code != LWPR_OK:
        return code
    forget_shared_geometry(m, n)
    for o in range(n_out):
        update_one_output(m, o, x, y, out, n, n_out)
    return LWPR_OK


cdef void fit_one_output(const LWPRBuffers *m, Py_ssize_t o, const double *X, const double *Y,
                         double *out, int64_t *progress, Py_ssize_t N, Py_ssize_t n,
                         Py_ssize_t n_out) noexcept nogil:
    cdef const double *hp = m.hp
    cdef Py_ssize_t a_in = HP_BASE
    cdef Py_ssize_t a_out = HP_BASE + n
    cdef Py_ssize_t cap0 = m.ibuf[I_CAP]
    cdef int64_t *irow = m.ibuf + o * (I_HEADER + cap0)
    cdef Py_ssize_t cap = irow[I_CAP]
    cdef double *row = m.fbuf + o * m.fl
    cdef double *srow = m.scr + o * scratch_len(n, cap)
    cdef double *xn = srow
    cdef double *act = srow + n
    cdef double *ws = srow + n + 2 * cap
    cdef double *ypc = srow + cache_base(n, cap)
    cdef double *tag = ypc + cap
    cdef Py_ssize_t t, i
    cdef double yn, pred
    tag[C_PC_VALID] = 0.0  # (the updates overwrite act)
    t = progress[o]
    while t < N and irow[I_NRFS] < cap:
        for i in range(n):
            xn[i] = X[t * n + i] / hp[a_in + i]
        yn = Y[t * n_out + o] / hp[a_out + o]
        pred = submodel_update(row, irow, hp, xn, yn, n, act, act + cap, ws, False, ypc, False)
        out[t * n_out + o] = pred * hp[a_out + o]
        t += 1
    progress[o] = t


cdef void predict_rows(const double *row, const int64_t *irow, const double *xn_all,
                       Py_ssize_t o, Py_ssize_t n, Py_ssize_t n_out, double cutoff, int kind,
                       bint diag_only, double *Y, double *CONF, double *MAXW, bint want_conf,
                       Py_ssize_t t0, Py_ssize_t t1, double *work) noexcept nogil:
    """Rows t0 <= t < t1 of output o (normalised units; ``predict_finish`` scales them).
    ``work``: scratch of ``predict_work_len(n, K)`` doubles. (n a constant for the arm's
    inverse models, as in :func:`submodel_update`.)"""
    if n == 8:
        predict_rows_n(row, irow, xn_all, o, 8, n_out, cutoff, kind, diag_only, Y, CONF, MAXW,
                       want_conf, t0, t1, work)
    elif n == 6:
        predict_rows_n(row, irow, xn_all, o, 6, n_out, cutoff, kind, diag_only, Y, CONF, MAXW,
                       want_conf, t0, t1, work)
    elif n == 2:
        predict_rows_n(row, irow, xn_all, o, 2, n_out, cutoff, kind, diag_only, Y, CONF, MAXW,
                       want_conf, t0, t1, work)
    else:
        predict_rows_n(row, irow, xn_all, o, n, n_out, cutoff, kind, diag_only, Y, CONF, MAXW,
                       want_conf, t0, t1, work)


cdef inline void predict_rows_n(const double *row, const int64_t *irow, const double *xn_all,
                                Py_ssize_t o, Py_ssize_t n, Py_ssize_t n_out, double cutoff,
                                int kind, bint diag_only, double *Y, double *CONF, double *MAXW,
                                bint want_conf, Py_ssize_t t0, Py_ssize_t t1,
                                double *work) noexcept nogil:
    cdef Py_ssize_t K = irow[I_NRFS]
    cdef Py_ssize_t cap = irow[I_CAP]
    cdef Lay L
    lay_init(&L, n, cap)
    cdef double *ws = work
    cdef double *qk = ws + ws_len(n)
    cdef double *ik = qk + K
    cdef double *yk = ik + K
    cdef double *wk = yk + K
    cdef double *sk = wk + K
    cdef Py_ssize_t ftr = L.fb[F_TRUST]
    cdef double qlim = q_limit(cutoff, kind)
    cdef Py_ssize_t t, j, k, m, na, R
    cdef const double *xn
    cdef double wsum, ysum, qmin, w, yp, sp, swc, dof, yhat, acc, d
    for t in range(t0, t1):
        xn = xn_all + t * n
        CONF[t * n_out + o] = 0.0
        wsum = 0.0
        ysum = 0.0
        m = 0
        na = active_distances(row, &L, K, xn, n, diag_only, qlim, qk, ik, cap, True, &qmin)
        for j in range(na):
            k = <Py_ssize_t>ik[j]
            w = kernel_w_c(qk[k], kind)
            if w > cutoff and row[ftr + k * L.fs[F_TRUST]] != 0.0:
                R = irow[I_HEADER + k]
                yp = rf_predict(row, &L, k, R, xn, n, ws, &sp)
                ysum += w * yp
                wsum += w
                if want_conf:
                    swc = row[L.fb[F_SWC] + k * L.fs[F_SWC]]
                    dof = swc - row[L.fb[F_SSPC] + k * L.fs[F_SSPC]]
                    if not dof > 1e-10 * swc:
                        dof = 1e-10 * swc + 1e-300
                    yk[m] = yp
                    wk[m] = w
                    sk[m] = row[L.fb[F_SECVC] + k * L.fs[F_SECVC]] / dof * (1.0 + w * sp)
                    m += 1
        MAXW[t * n_out + o] = kernel_w_c(qmin, kind)
        if wsum > 0.0:
            yhat = ysum / wsum
            Y[t * n_out + o] = yhat
            if want_conf:
                acc = 0.0
                for j in range(m):
                    d = yk[j] - yhat
                    acc += wk[j] * sk[j] + wk[j] * d * d
                CONF[t * n_out + o] = sqrt(acc) / wsum
        else:
            Y[t * n_out + o] = NAN
            CONF[t * n_out + o] = INFINITY


cdef inline Py_ssize_t predict_work_len(Py_ssize_t n, Py_ssize_t K) noexcept nogil:
    return ws_len(n) + 5 * K + 1


cdef void predict_finish(const double *hp, double *Y, double *CONF, double fill, Py_ssize_t N,
                         Py_ssize_t n, Py_ssize_t n_out) noexcept nogil:
    cdef Py_ssize_t a_out = HP_BASE + n
    cdef Py_ssize_t t, o, i
    for t in range(N):
        for o in range(n_out):
            i = t * n_out + o
            if Y[i] == Y[i]:
                Y[i] *= hp[a_out + o]
                CONF[i] *= hp[a_out + o]
            else:
                Y[i] = fill
                CONF[i] = INFINITY


cdef bint same_geometry(const LWPRBuffers *m, Py_ssize_t n) noexcept nogil:
    """Whether output 1's RFs are output 0's in number, capacity, centres and diag(M), bit for
    bit (compared in the transposed copy that the activation pass reads, ``mirror_at``; a NaN
    compares unequal); n_out = 2."""
    cdef Py_ssize_t cap = m.ibuf[I_CAP]
    cdef Py_ssize_t il = I_HEADER + cap
    cdef Py_ssize_t K = m.ibuf[I_NRFS]
    cdef Lay L
    cdef Py_ssize_t mb, i, b, k, differ
    cdef const double *r0 = m.fbuf
    cdef const double *r1 = m.fbuf + m.fl
    if m.ibuf[il + I_NRFS] != K or m.ibuf[il + I_CAP] != cap:
        return False
    lay_init(&L, n, cap)
    mb = mirror_at(&L, cap)
    for i in range(2 * n):  # c, then diag(M), each (cap,)
        b = mb + i * cap
        differ = 0
        for k in range(K):
            differ += 0 if r0[b + k] == r1[b + k] else 1
        if differ != 0:
            return False
    return True


cdef inline bint geometry_shared(const LWPRBuffers *m, Py_ssize_t n) noexcept nogil:
    """:func:`same_geometry`, remembered in output 0's tag (``PC_SHARED``) until the next
    update or batch fit (n_out = 2)."""
    cdef Py_ssize_t cap = m.ibuf[I_CAP]
    cdef double *tag = m.scr + cache_base(n, cap) + cap
    if tag[C_PC_SHARED] == 0.0:
        tag[C_PC_SHARED] = 1.0 if same_geometry(m, n) else 2.0
    return tag[C_PC_SHARED] == 1.0


cdef inline void mark_cached(double *tag, Py_ssize_t K, double cutoff) noexcept nogil:
    """Record in ``tag`` that the prediction cache holds q_k of all K RFs at the scratch's xn
    and ŷ_k of those above ``cutoff`` (``PC_VALID``)."""
    tag[C_PC_VALID] = 1.0
    tag[C_PC_K] = K
    tag[C_PC_CUTOFF] = cutoff


cdef void predict_one_pair(const LWPRBuffers *m, const double *x, double cutoff, double *y,
                           Py_ssize_t n, int kind) noexcept nogil:
    """:func:`predict_one` for two outputs whose RFs share their geometry (``PC_SHARED``):
    one activation pass, whose q_k are copied to output 1's cache, and one pass over the
    active RFs that predicts both outputs (two independent chains of arithmetic, which the
    processor overlaps). Each output's sums run in index order, as in :func:`predict_one`, so
    the results and both caches are bit for bit the same."""
    cdef const double *hp = m.hp
    cdef Py_ssize_t a_in = HP_BASE
    cdef Py_ssize_t a_out = HP_BASE + n
    cdef Py_ssize_t cap = m.ibuf[I_CAP]
    cdef Py_ssize_t il = I_HEADER + cap
    cdef const int64_t *irow0 = m.ibuf
    cdef const int64_t *irow1 = m.ibuf + il
    cdef Py_ssize_t K = irow0[I_NRFS]
    cdef Lay L
    lay_init(&L, n, cap)
    cdef Py_ssize_t ftr = L.fb[F_TRUST]
    cdef const double *row0 = m.fbuf
    cdef const double *row1 = m.fbuf + m.fl
    cdef Py_ssize_t sl = scratch_len(n, cap)
    cdef double *s0 = m.scr
    cdef double *s1 = m.scr + sl
    cdef double *xn0 = s0
    cdef double *xn1 = s1
    cdef double *act0 = s0 + n
    cdef double *act1 = s1 + n
    cdef double *ws0 = s0 + n + 2 * cap
    cdef double *ws1 = s1 + n + 2 * cap
    cdef double *ypc0 = s0 + cache_base(n, cap)
    cdef double *ypc1 = s1 + cache_base(n, cap)
    cdef double *tag0 = ypc0 + cap
    cdef double *tag1 = ypc1 + cap
    cdef Py_ssize_t i, k, j, na
    cdef double v, qmin, ysum0, wsum0, ysum1, wsum1, w, yp, sp
    for i in range(n):
        v = x[i] / hp[a_in + i]
        xn0[i] = v
        xn1[i] = v
    na = active_distances(row0, &L, K, xn0, n, True, q_limit(cutoff, kind), act0, act0 + cap,
                          cap, False, &qmin)
    for k in range(K):
        act1[k] = act0[k]
    ysum0 = 0.0
    wsum0 = 0.0
    ysum1 = 0.0
    wsum1 = 0.0
    for j in range(na):
        k = <Py_ssize_t>act0[cap + j]
        w = kernel_w_c(act0[k], kind)
        if w > cutoff:
            if row0[ftr + k * L.fs[F_TRUST]] != 0.0:
                yp = rf_predict(row0, &L, k, irow0[I_HEADER + k], xn0, n, ws0, &sp)
                ypc0[k] = yp
                ysum0 += w * yp
                wsum0 += w
            if row1[ftr + k * L.fs[F_TRUST]] != 0.0:
                yp = rf_predict(row1, &L, k, irow1[I_HEADER + k], xn1, n, ws1, &sp)
                ypc1[k] = yp
                ysum1 += w * yp
                wsum1 += w
    mark_cached(tag0, K, cutoff)
    mark_cached(tag1, K, cutoff)
    y[0] = (ysum0 / wsum0) * hp[a_out] if wsum0 > 0.0 else NAN
    y[1] = (ysum1 / wsum1) * hp[a_out + 1] if wsum1 > 0.0 else NAN


cdef bint lwpr_predict_one(const LWPRBuffers *m, const double *x, double cutoff,
                           double *y) noexcept nogil:
    """The prediction y (n_out,) at one input x (n_in,) in physical units: the arithmetic of
    the batch prediction (fill NaN, no confidence) with no allocation (the activations go to
    the model's scratch, where they stay as the prediction cache, ``PC_VALID``, for an update
    of the same x). False, nothing written, if x is not finite. It uses the model's scratch,
    as an update does: not for two calls at once on one model. (n a constant for the arm's
    inverse models, as in :func:`submodel_update`.)"""
    cdef Py_ssize_t n = <Py_ssize_t>m.hp[HP_N_IN]
    if n == 8:
        return predict_one_n(m, x, cutoff, y, 8)
    if n == 6:
        return predict_one_n(m, x, cutoff, y, 6)
    if n == 2:
        return predict_one_n(m, x, cutoff, y, 2)
    return predict_one_n(m, x, cutoff, y, n)


cdef inline bint predict_one_n(const LWPRBuffers *m, const double *x, double cutoff, double *y,
                               Py_ssize_t n) noexcept nogil:
    cdef const double *hp = m.hp
    cdef Py_ssize_t n_out = <Py_ssize_t>hp[HP_N_OUT]
    cdef Py_ssize_t a_in = HP_BASE
    cdef Py_ssize_t a_out = HP_BASE + n
    cdef Py_ssize_t i, o, j, k, na, cap, K
    cdef int kind = <int>hp[HP_KERNEL]
    cdef bint diag_only = hp[HP_DIAG_ONLY] != 0.0
    cdef double qlim, wsum, ysum, w, yp, sp, qmin
    cdef Lay L
    cdef const double *row
    cdef const int64_t *irow
    cdef double *srow
    cdef double *xn
    cdef double *act
    cdef double *ws
    cdef double *ypc
    cdef double *tag
    cdef Py_ssize_t ftr, il
    for i in range(n):
        if not isfinite(x[i]):
            return False
    if n_out == 2 and diag_only:
        if geometry_shared(m, n):
            predict_one_pair(m, x, cutoff, y, n, kind)
            return True
    qlim = q_limit(cutoff, kind)
    il = I_HEADER + m.ibuf[I_CAP]
    for o in range(n_out):
        row = m.fbuf + o * m.fl
        irow = m.ibuf + o * il
        cap = irow[I_CAP]
        K = irow[I_NRFS]
        srow = m.scr + o * scratch_len(n, cap)
        xn = srow
        act = srow + n
        ws = srow + n + 2 * cap
        for i in range(n):
            xn[i] = x[i] / hp[a_in + i]
        lay_init(&L, n, cap)
        ftr = L.fb[F_TRUST]
        ypc = srow + cache_base(n, cap)
        tag = ypc + cap
        na = active_distances(row, &L, K, xn, n, diag_only, qlim, act, act + cap, cap, False,
                              &qmin)
        wsum = 0.0
        ysum = 0.0
        for j in range(na):
            k = <Py_ssize_t>act[cap + j]
            w = kernel_w_c(act[k], kind)
            if w > cutoff and row[ftr + k * L.fs[F_TRUST]] != 0.0:
                yp = rf_predict(row, &L, k, irow[I_HEADER + k], xn, n, ws, &sp)
                ypc[k] = yp
                ysum += w * yp
                wsum += w
        mark_cached(tag, K, cutoff)
        if wsum > 0.0:
            y[o] = (ysum / wsum) * hp[a_out + o]
        else:
            y[o] = NAN
    return True


# --------------------------------------------------------------------------- Python entry points

# The one-sample methods of ModelBuffers read a numpy vector's data pointer, length, stride,
# dtype and flags from the array object itself (the leading fields of numpy's PyArrayObject,
# the same in numpy 1.x and 2.x; checked at import against numpy's own answers, and if they
# differ every call takes NOT_VECTORS): a typed memoryview costs ~0.1 µs per argument, a
# third of a one-sample prediction.
cdef extern from *:
    """
    typedef struct {
        PyObject_HEAD
        char *data;
        int nd;
        Py_ssize_t *dimensions;
        Py_ssize_t *strides;
        PyObject *base;
        PyObject *descr;
        int flags;
    } ml_ndarray_head;
    """
    ctypedef struct ml_ndarray_head:
        char *data
        int nd
        Py_ssize_t *dimensions
        Py_ssize_t *strides
        PyObject *descr
        int flags

cdef enum:
    NPY_ALIGNED = 0x0100
    NPY_WRITEABLE = 0x0400
    C_NOT_VECTORS = -1

NOT_VECTORS = C_NOT_VECTORS
cdef object _NDARRAY = np.ndarray
cdef object _F8 = np.dtype(np.float64)
cdef bint _HEAD_OK = False


cdef inline double *f8_vector(object a, Py_ssize_t n, bint writeable) noexcept:
    """The data of ``a`` if it is a numpy array (exactly) of native float64, 1-D of length n,
    aligned, with unit stride (any stride when n == 1), writeable if asked; else NULL."""
    cdef ml_ndarray_head *h
    if not _HEAD_OK or type(a) is not _NDARRAY:
        return NULL
    h = <ml_ndarray_head *><PyObject *>a
    if h.nd != 1 or h.dimensions[0] != n or h.descr != <PyObject *>_F8:
        return NULL
    if (n > 1 and h.strides[0] != 8) or not (h.flags & NPY_ALIGNED):
        return NULL
    if writeable and not (h.flags & NPY_WRITEABLE):
        return NULL
    return <double *>h.data


def _check_array_head():
    """Whether ml_ndarray_head reads numpy's arrays as numpy describes them."""
    global _HEAD_OK
    a = np.arange(5.0)
    r = np.arange(3.0)
    r.flags.writeable = False
    s = np.arange(6.0)[::2]
    cdef ml_ndarray_head *h = <ml_ndarray_head *><PyObject *>a
    ok = (h.data == <char *><size_t>a.ctypes.data and h.nd == 1 and h.dimensions[0] == 5
          and h.strides[0] == 8 and h.descr == <PyObject *>_F8)
    _HEAD_OK = ok
    ok = ok and f8_vector(a, 5, True) != NULL and f8_vector(r, 3, True) == NULL
    ok = ok and f8_vector(r, 3, False) != NULL and f8_vector(s, 3, False) == NULL
    ok = ok and f8_vector(a.astype(">f8"), 5, False) == NULL and f8_vector(a, 4, False) == NULL
    ok = ok and f8_vector(a.reshape(1, 5), 5, False) == NULL and f8_vector([1.0], 1, False) == NULL
    _HEAD_OK = ok
    return ok


_check_array_head()


cdef class ModelBuffers:
    """A model's buffers (fbuf, ibuf, hp, scr) as the ``LWPRBuffers`` struct the C entry points
    take, holding the arrays (so that the struct's pointers stay valid while this object
    lives), with the one-sample update and prediction as methods (the model's fast paths)."""

    def __cinit__(self, fbuf, ibuf, hp, scr):
        cdef double[:, ::1] f = fbuf
        cdef int64_t[:, ::1] i = ibuf
        cdef double[::1] h = hp
        cdef double[:, ::1] s = scr
        if h.shape[0] <= HP_BASE:
            raise ValueError(f"hp: expected more than {HP_BASE} values, got {h.shape[0]}")
        n = int(h[HP_N_IN])
        n_out = int(h[HP_N_OUT])
        if i.shape[0] != n_out or i.shape[1] <= I_HEADER:
            raise ValueError(f"ibuf: expected ({n_out}, > {I_HEADER}), got {i.shape}")
        cap = int(i[0, I_CAP])
        if (h.shape[0] != _layout.hp_size(n, n_out) or f.shape[0] != n_out
                or f.shape[1] != _layout.row_length(n, cap) or i.shape[1] != I_HEADER + cap
                or s.shape[0] != n_out or s.shape[1] != scratch_len(n, cap)):
            raise ValueError("fbuf, ibuf, hp, scr: not the buffers of one model")
        for o in range(n_out):
            if i[o, I_CAP] != cap or not 0 <= i[o, I_NRFS] <= cap:
                raise ValueError(f"ibuf: output {o} has another capacity or too many RFs")
        self.b.fbuf = &f[0, 0]
        self.b.ibuf = &i[0, 0]
        self.b.hp = &h[0]
        self.b.scr = &s[0, 0]
        self.b.fl = f.shape[1]
        self.fbuf = fbuf
        self.ibuf = ibuf
        self.hp = hp
        self.scr = scr

    @property
    def n_in(self):
        return int(self.b.hp[HP_N_IN])

    @property
    def n_out(self):
        return int(self.b.hp[HP_N_OUT])

    def update1(self, x, y, out):
        """``lwpr_update`` of x (n_in,), y (n_out,) into out (n_out,): its code, or NOT_VECTORS
        (nothing done) unless all three are native float64 numpy vectors of those lengths
        with unit stride (out writeable)."""
        cdef Py_ssize_t n = <Py_ssize_t>self.b.hp[HP_N_IN]
        cdef Py_ssize_t n_out = <Py_ssize_t>self.b.hp[HP_N_OUT]
        cdef const double *px = f8_vector(x, n, False)
        cdef const double *py = f8_vector(y, n_out, False)
        cdef double *po = f8_vector(out, n_out, True)
        if px == NULL or py == NULL or po == NULL:
            return C_NOT_VECTORS
        return lwpr_update(&self.b, px, py, po)

    def predict1(self, x, double cutoff, y):
        """``lwpr_predict_one`` of x (n_in,) into y (n_out,): 1, 0 if x is not finite (nothing
        written), or NOT_VECTORS (nothing done) unless x and y are native float64 numpy
        vectors of those lengths with unit stride (y writeable)."""
        cdef const double *px = f8_vector(x, <Py_ssize_t>self.b.hp[HP_N_IN], False)
        cdef double *py = f8_vector(y, <Py_ssize_t>self.b.hp[HP_N_OUT], True)
        if px == NULL or py == NULL:
            return C_NOT_VECTORS
        return 1 if lwpr_predict_one(&self.b, px, cutoff, py) else 0

    def work(self):
        """RFs of output 0 × n_in²: the work of one update (the model's parallel threshold)."""
        cdef Py_ssize_t n = <Py_ssize_t>self.b.hp[HP_N_IN]
        return self.b.ibuf[I_NRFS] * n * n

    def address(self):
        """The address of the ``LWPRBuffers`` struct (valid while this object lives)."""
        return <size_t>&self.b


# A pool of threads for the parallel entry points (made on first use, made again in a forked
# child, where the parent's threads do not exist). MOTORLEARN_NUM_THREADS (an integer >= 1)
# bounds the threads a call uses, the caller's included (default: the processors this process
# may run on); 1 runs every task in the calling thread, as a single-threaded worker wants.
_POOL = None
_POOL_PID = None
_POOL_LOCK = threading.Lock()


def max_threads():
    """The threads a parallel entry point may use (MOTORLEARN_NUM_THREADS, else the processors
    this process may run on)."""
    v = os.environ.get("MOTORLEARN_NUM_THREADS", "")
    if v:
        try:
            k = int(v)
        except ValueError:
            k = 0
        if k < 1:
            raise ValueError(f"MOTORLEARN_NUM_THREADS must be an integer >= 1, got {v!r}")
        return k
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _pool():
    global _POOL, _POOL_PID
    with _POOL_LOCK:
        if _POOL is None or _POOL_PID != os.getpid():
            _POOL = ThreadPoolExecutor(max_workers=max(1, max_threads() - 1),
                                       thread_name_prefix="lwpr")
            _POOL_PID = os.getpid()
        return _POOL


def _run_tasks(fn, args):
    """fn(*a) for every a in args: the first in this thread and the others on the pool (each
    releases the GIL for its work), or all in this thread when only one may be used; returns
    when all are done."""
    if len(args) == 1 or max_threads() == 1:
        for a in args:
            fn(*a)
        return
    pool = _pool()
    futures = [pool.submit(fn, *a) for a in args[1:]]
    try:
        fn(*args[0])
    finally:
        for f in futures:
            f.result()


cdef class _Job:
    """The arguments of one parallel call, for its tasks (arrays held, pointers taken)."""
    cdef LWPRBuffers b
    cdef ModelBuffers mb
    cdef const double *x
    cdef const double *y
    cdef double *out
    cdef int64_t *progress
    cdef Py_ssize_t N, n, n_out
    cdef object keep

    def update_output(self, Py_ssize_t o):
        with nogil:
            update_one_output(&self.b, o, self.x, self.y, self.out, self.n, self.n_out)

    def fit_output(self, Py_ssize_t o):
        with nogil:
            fit_one_output(&self.b, o, self.x, self.y, self.out, self.progress, self.N, self.n,
                           self.n_out)


def update_kernel(fbuf, ibuf, hp, const double[::1] x, const double[::1] y, double[::1] out,
                  scr):
    """One sample (x (n,), y (n_out,)) in physical units; writes the pre-update prediction.

    Returns OK, BAD_X / BAD_Y (non-finite input, nothing changed) or NEED_GROW (some
    sub-model is at capacity, nothing changed: grow and call again). ``scr`` is the
    model's scratch buffer (n_out, scratch_size(n, cap)).
    """
    cdef ModelBuffers mb = ModelBuffers(fbuf, ibuf, hp, scr)
    if x.shape[0] != mb.n_in or y.shape[0] != mb.n_out or out.shape[0] != mb.n_out:
        raise ValueError("update_kernel: x, y, out of the wrong lengths")
    return lwpr_update(&mb.b, &x[0], &y[0], &out[0])


def update_kernel_par(fbuf, ibuf, hp, const double[::1] x, const double[::1] y,
                      double[::1] out, scr):
    """As :func:`update_kernel`, the sub-models of the outputs in parallel threads."""
    cdef ModelBuffers mb = ModelBuffers(fbuf, ibuf, hp, scr)
    cdef Py_ssize_t n = mb.n_in
    cdef Py_ssize_t n_out = mb.n_out
    if x.shape[0] != n or y.shape[0] != n_out or out.shape[0] != n_out:
        raise ValueError("update_kernel_par: x, y, out of the wrong lengths")
    cdef int code
    with nogil:
        code = update_precheck(&mb.b, &x[0], &y[0], n, n_out)
        if code == LWPR_OK:
            forget_shared_geometry(&mb.b, n)
    if code != LWPR_OK:
        return code
    cdef _Job job = _Job()
    job.b = mb.b
    job.mb = mb
    job.x = &x[0]
    job.y = &y[0]
    job.out = &out[0]
    job.n = n
    job.n_out = n_out
    _run_tasks(job.update_output, [(o,) for o in range(n_out)])
    return LWPR_OK


def validate_batch(const double[::1] hp, const double[:, ::1] X, const double[:, ::1] Y):
    """-1 if all rows are finite (also after normalisation), else the first bad row index
    encoded as 2·i (bad X) or 2·i+1 (bad Y)."""
    cdef Py_ssize_t n = <Py_ssize_t>hp[HP_N_IN]
    cdef Py_ssize_t n_out = <Py_ssize_t>hp[HP_N_OUT]
    cdef Py_ssize_t t
    cdef int code
    if X.shape[0] != Y.shape[0] or X.shape[1] != n or Y.shape[1] != n_out:
        raise ValueError("validate_batch: X, Y of the wrong shapes")
    for t in range(X.shape[0]):
        code = validate_sample(&hp[0], &X[t, 0], &Y[t, 0], n, n_out)
        if code == LWPR_BAD_X:
            return 2 * t
        if code == LWPR_BAD_Y:
            return 2 * t + 1
    return -1


cdef _Job _fit_job(fbuf, ibuf, hp, const double[:, ::1] X, const double[:, ::1] Y,
                   double[:, ::1] out, int64_t[::1] progress, scr):
    cdef ModelBuffers mb = ModelBuffers(fbuf, ibuf, hp, scr)
    cdef Py_ssize_t n = mb.n_in
    cdef Py_ssize_t n_out = mb.n_out
    cdef Py_ssize_t N = X.shape[0]
    if (X.shape[1] != n or Y.shape[0] != N or Y.shape[1] != n_out or out.shape[0] != N
            or out.shape[1] != n_out or progress.shape[0] != n_out):
        raise ValueError("partial_fit_kernel: X, Y, out, progress of the wrong shapes")
    cdef _Job job = _Job()
    job.b = mb.b
    job.mb = mb
    job.x = &X[0, 0] if N > 0 else NULL
    job.y = &Y[0, 0] if N > 0 else NULL
    job.out = &out[0, 0] if N > 0 else NULL
    job.progress = &progress[0]
    job.N = N
    job.n = n
    job.n_out = n_out
    job.keep = (X, Y, out, progress)
    forget_shared_geometry(&mb.b, n)
    return job


def partial_fit_kernel(fbuf, ibuf, hp, X, Y, out, progress, scr):
    """Stream the rows of X (N, n), Y (N, n_out) (already validated) through the model.

    Each sub-model advances from ``progress[o]`` until done or at capacity; the caller
    grows the buffers and calls again until all ``progress == N``.
    """
    cdef _Job job = _fit_job(fbuf, ibuf, hp, X, Y, out, progress, scr)
    cdef Py_ssize_t o
    with nogil:
        for o in range(job.n_out):
            fit_one_output(&job.b, o, job.x, job.y, job.out, job.progress, job.N, job.n,
                           job.n_out)


def partial_fit_kernel_par(fbuf, ibuf, hp, X, Y, out, progress, scr):
    """As :func:`partial_fit_kernel`, each output's sub-model in its own thread."""
    cdef _Job job = _fit_job(fbuf, ibuf, hp, X, Y, out, progress, scr)
    _run_tasks(job.fit_output, [(o,) for o in range(job.n_out)])


def all_finite(const double[:, ::1] X):
    """True if every entry of X is finite."""
    cdef Py_ssize_t t, i
    for t in range(X.shape[0]):
        for i in range(X.shape[1]):
            if not isfinite(X[t, i]):
                return False
    return True


cdef class _PredictJob:
    """One batch prediction: the model, the normalised rows and the outputs."""
    cdef LWPRBuffers b
    cdef ModelBuffers mb
    cdef double *xn
    cdef double *Y
    cdef double *CONF
    cdef double *MAXW
    cdef double cutoff
    cdef bint want_conf, diag_only
    cdef int kind
    cdef Py_ssize_t N, n, n_out, n_blocks
    cdef object keep

    def __dealloc__(self):
        free(self.xn)

    cdef void rows(self, Py_ssize_t o, Py_ssize_t t0, Py_ssize_t t1,
                   double *work) noexcept nogil:
        cdef Py_ssize_t il = I_HEADER + self.b.ibuf[I_CAP]
        predict_rows(self.b.fbuf + o * self.b.fl, self.b.ibuf + o * il, self.xn, o, self.n,
                     self.n_out, self.cutoff, self.kind, self.diag_only, self.Y, self.CONF,
                     self.MAXW, self.want_conf, t0, t1, work)

    cdef Py_ssize_t work_len(self) noexcept nogil:
        cdef Py_ssize_t il = I_HEADER + self.b.ibuf[I_CAP]
        cdef Py_ssize_t o, K = 0
        for o in range(self.n_out):
            if self.b.ibuf[o * il + I_NRFS] > K:
                K = self.b.ibuf[o * il + I_NRFS]
        return predict_work_len(self.n, K)

    def run_serial(self):
        cdef double *work
        cdef Py_ssize_t o
        with nogil:
            work = <double *>calloc(self.work_len(), sizeof(double))
            if work != NULL:
                for o in range(self.n_out):
                    self.rows(o, 0, self.N, work)
                free(work)
        if work == NULL:
            raise MemoryError()

    def run_blocks(self, Py_ssize_t b0, Py_ssize_t b1):
        """Blocks b0 <= bi < b1 of (PREDICT_BLOCK_ROWS rows, one output): every row is
        computed alone, so any split is exact."""
        cdef double *work
        cdef Py_ssize_t bi, o, b, t0, t1
        with nogil:
            work = <double *>calloc(self.work_len(), sizeof(double))
            if work != NULL:
                for bi in range(b0, b1):
                    o = bi % self.n_out
                    b = bi // self.n_out
                    t0 = b * C_BLOCK_ROWS
                    t1 = t0 + C_BLOCK_ROWS
                    if t1 > self.N:
                        t1 = self.N
                    self.rows(o, t0, t1, work)
                free(work)
        if work == NULL:
            raise MemoryError()

    def finish(self, double fill):
        with nogil:
            predict_finish(self.b.hp, self.Y, self.CONF, fill, self.N, self.n, self.n_out)


cdef _PredictJob _predict_job(fbuf, ibuf, hp, const double[:, ::1] X, double cutoff,
                              double[:, ::1] Y, double[:, ::1] CONF, double[:, ::1] MAXW,
                              bint want_conf):
    cdef ModelBuffers mb = ModelBuffers(fbuf, ibuf, hp, scr_dummy(fbuf, ibuf, hp))
    cdef Py_ssize_t n = mb.n_in
    cdef Py_ssize_t n_out = mb.n_out
    cdef Py_ssize_t N = X.shape[0]
    cdef Py_ssize_t t, i
    if (X.shape[1] != n or Y.shape[0] != N or Y.shape[1] != n_out or CONF.shape[0] != N
            or CONF.shape[1] != n_out or MAXW.shape[0] != N or MAXW.shape[1] != n_out):
        raise ValueError("predict_kernel: X, Y, CONF, MAXW of the wrong shapes")
    cdef _PredictJob job = _PredictJob()
    job.b = mb.b
    job.mb = mb
    job.N = N
    job.n = n
    job.n_out = n_out
    job.cutoff = cutoff
    job.want_conf = want_conf
    job.kind = <int>mb.b.hp[HP_KERNEL]
    job.diag_only = mb.b.hp[HP_DIAG_ONLY] != 0.0
    job.keep = (Y, CONF, MAXW)
    job.xn = <double *>malloc((N * n + 1) * sizeof(double))
    if job.xn == NULL:
        raise MemoryError()
    for t in range(N):
        for i in range(n):
            job.xn[t * n + i] = X[t, i] / mb.b.hp[HP_BASE + i]
    if N > 0:
        job.Y = &Y[0, 0]
        job.CONF = &CONF[0, 0]
        job.MAXW = &MAXW[0, 0]
    job.n_blocks = (N + C_BLOCK_ROWS - 1) // C_BLOCK_ROWS
    return job


cdef object scr_dummy(fbuf, ibuf, hp):
    """A scratch buffer of the right shape for ModelBuffers' check (the batch prediction uses
    its own scratch, not the model's)."""
    n = int(hp[HP_N_IN])
    cap = int(ibuf[0, I_CAP])
    return np.empty((ibuf.shape[0], scratch_len(n, cap)))


def predict_kernel(fbuf, ibuf, hp, X, double cutoff, double fill, Y, CONF, MAXW,
                   bint want_conf):
    """Predictions Y (N, n_out), confidence CONF and maximum activation MAXW for X (N, n).

    ŷ = Σ w_k ŷ_k / Σ w_k over trustworthy RFs with w_k > cutoff; where there is none, Y is
    ``fill`` and CONF is +inf. conf = sqrt(Σ w σ_k² + Σ w (ŷ_k - ŷ)²) / Σ w with
    σ_k² = sum_e_cv2 / (sum_w - SSp) · (1 + w Σ s²/SSs2) (ref. lwpr 1.2), with the
    statistics accumulated from an RF's first sample (F_SECVC, F_SWC, F_SSPC, see
    ``_layout``).
    """
    cdef _PredictJob job = _predict_job(fbuf, ibuf, hp, X, cutoff, Y, CONF, MAXW, want_conf)
    if job.N > 0:
        job.run_serial()
        job.finish(fill)


def predict_kernel_par(fbuf, ibuf, hp, X, double cutoff, double fill, Y, CONF, MAXW,
                       bint want_conf):
    """As :func:`predict_kernel`, blocks of rows (and the outputs) in parallel threads."""
    cdef _PredictJob job = _predict_job(fbuf, ibuf, hp, X, cutoff, Y, CONF, MAXW, want_conf)
    if job.N == 0:
        return
    cdef Py_ssize_t total = job.n_blocks * job.n_out
    cdef Py_ssize_t n_tasks = min(total, 4 * max_threads())
    bounds = [(total * j // n_tasks, total * (j + 1) // n_tasks) for j in range(n_tasks)]
    _run_tasks(job.run_blocks, bounds)
    job.finish(fill)


def predict_one_kernel(fbuf, ibuf, hp, const double[::1] x, double cutoff, double[::1] y, scr):
    """One sample's prediction (see ``lwpr_predict_one``): False, nothing written, if x is
    not finite."""
    cdef ModelBuffers mb = ModelBuffers(fbuf, ibuf, hp, scr)
    if x.shape[0] != mb.n_in or y.shape[0] != mb.n_out:
        raise ValueError("predict_one_kernel: x, y of the wrong lengths")
    return lwpr_predict_one(&mb.b, &x[0], cutoff, &y[0])


def _same_geometry(fbuf, ibuf, Py_ssize_t n, fb=None, fs=None):
    """Whether output 1's RFs have output 0's geometry, bit for bit (see ``same_geometry``)."""
    cdef double[:, ::1] f = fbuf
    cdef int64_t[:, ::1] i = ibuf
    cdef LWPRBuffers b
    b.fbuf = &f[0, 0]
    b.ibuf = &i[0, 0]
    b.fl = f.shape[1]
    return same_geometry(&b, n)


def jacobian_kernel(const double[:, ::1] fbuf, const int64_t[:, ::1] ibuf,
                    const double[::1] hp, const double[::1] x, double cutoff, double[::1] Yout,
                    double[:, ::1] J):
    """Prediction Yout (n_out,) and Jacobian J = dŷ/dx (n_out, n) at x, in input units.

    ŷ = Σ w_k ŷ_k / W, so dŷ/dx = Σ_k [w_k dŷ_k/dx + (ŷ_k - ŷ) dw_k/dx] / W with
    dw_k/dx = (dw/dq) · 2 D_k (x - c_k) and dŷ_k/dx the slope of the local PLS model
    (back-propagated through the projection chain). NaN where no RF is trustworthy and
    active above the cutoff.
    """
    cdef Py_ssize_t n = <Py_ssize_t>hp[HP_N_IN]
    cdef Py_ssize_t n_out = <Py_ssize_t>hp[HP_N_OUT]
    if (x.shape[0] != n or Yout.shape[0] != n_out or J.shape[0] != n_out or J.shape[1] != n
            or fbuf.shape[0] != n_out or ibuf.shape[0] != n_out):
        raise ValueError("jacobian_kernel: arguments of the wrong shapes")
    cdef Py_ssize_t a_in = HP_BASE
    cdef Py_ssize_t a_out = HP_BASE + n
    cdef int kind = <int>hp[HP_KERNEL]
    cdef bint diag_only = hp[HP_DIAG_ONLY] != 0.0
    cdef double *buf = <double *>malloc((5 * n + 1) * sizeof(double))
    if buf == NULL:
        raise MemoryError()
    cdef double *xn = buf
    cdef double *z = buf + n
    cdef double *adj = buf + 2 * n
    cdef double *sg = buf + 3 * n
    cdef double *sdw = buf + 4 * n
    cdef Lay L
    cdef const double *row
    cdef Py_ssize_t o, i, j, k, K, R, Reff, r, bU, bP, bb, bD, bc
    cdef double wsum, ysum, q, w, dwdq, d2, yp, t, pv, sbar, mi, dw, yhat
    with nogil:
        for i in range(n):
            xn[i] = x[i] / hp[a_in + i]
        for o in range(n_out):
            row = &fbuf[o, 0]
            lay_init(&L, n, ibuf[o, I_CAP])
            K = ibuf[o, I_NRFS]
            wsum = 0.0
            ysum = 0.0
            for i in range(n):
                sg[i] = 0.0  # Σ w dŷ_k/dx + ŷ_k dw_k/dx
                sdw[i] = 0.0  # Σ dw_k/dx
            for k in range(K):
                q = rf_distance_c(row, &L, k, xn, n, diag_only)
                w = kernel_weight_c(q, kind, &dwdq, &d2)
                if not (w > cutoff and row[L.fb[F_TRUST] + k * L.fs[F_TRUST]] != 0.0):
                    continue
                R = ibuf[o, I_HEADER + k]
                bU = L.fb[F_U] + k * L.fs[F_U]
                bP = L.fb[F_P] + k * L.fs[F_P]
                bb = L.fb[F_BETA] + k * L.fs[F_BETA]
                for i in range(n):
                    z[i] = xn[i] - row[L.fb[F_MX] + k * L.fs[F_MX] + i]
                Reff = R if row[L.fb[F_ND] + k * L.fs[F_ND] + R - 1] > 2.0 * n else R - 1
                yp = row[L.fb[F_BETA0] + k * L.fs[F_BETA0]]
                for r in range(Reff):
                    t = 0.0
                    for i in range(n):
                        t += row[bU + r * n + i] * z[i]
                    yp += row[bb + r] * t
                    for i in range(n):
                        z[i] -= row[bP + r * n + i] * t
                # backward pass: adj = dŷ_k/dz (z_{r+1} = z_r - p_r s_r, s_r = u_r·z_r)
                for i in range(n):
                    adj[i] = 0.0
                r = Reff - 1
                while r > -1:
                    pv = 0.0
                    for i in range(n):
                        pv += row[bP + r * n + i] * adj[i]
                    sbar = row[bb + r] - pv
                    for i in range(n):
                        adj[i] += sbar * row[bU + r * n + i]
                    r -= 1
                bD = L.fb[F_D] + k * L.fs[F_D]
                bc = L.fb[F_C] + k * L.fs[F_C]
                for i in range(n):
                    if diag_only:
                        mi = row[L.fb[F_MG] + k * L.fs[F_MG] + i]
                        t = mi * mi * (xn[i] - row[bc + i])
                    else:
                        t = 0.0
                        for j in range(n):
                            t += row[bD + i * n + j] * (xn[j] - row[bc + j])
                    dw = dwdq * 2.0 * t
                    sg[i] += w * adj[i] + yp * dw
                    sdw[i] += dw
                ysum += w * yp
                wsum += w
            if wsum > 0.0:
                yhat = ysum / wsum
                Yout[o] = yhat * hp[a_out + o]
                for i in range(n):
                    J[o, i] = (sg[i] - yhat * sdw[i]) / wsum * hp[a_out + o] / hp[a_in + i]
            else:
                Yout[o] = NAN
                for i in range(n):
                    J[o, i] = NAN
        free(buf)


class Kernels:
    """The entry points a model calls (one set for every input dimension)."""

    update = staticmethod(update_kernel)
    update_par = staticmethod(update_kernel_par)
    partial_fit = staticmethod(partial_fit_kernel)
    partial_fit_par = staticmethod(partial_fit_kernel_par)
    predict = staticmethod(predict_kernel)
    predict_par = staticmethod(predict_kernel_par)


def entry_points(n):
    """The entry points a model with n inputs uses."""
    return Kernels


# --------------------------------------------------------------------------- layout constants
#
# The C enums of _kernels.pxd are _layout's constants: exported under their Python names,
# and checked against _layout when this module is imported.

_C_CONSTANTS = {
    "F_C": F_C, "F_MX": F_MX, "F_MG": F_MG, "F_M": F_M, "F_D": F_D, "F_ALPHA": F_ALPHA,
    "F_B": F_B, "F_HM": F_HM, "F_U": F_U, "F_P": F_P, "F_SXY": F_SXY, "F_SSX": F_SSX,
    "F_BETA": F_BETA, "F_SS2": F_SS2, "F_SSY": F_SSY, "F_H": F_H, "F_RR": F_RR, "F_SW": F_SW,
    "F_SECV": F_SECV, "F_ND": F_ND, "F_LAM": F_LAM, "F_S": F_S, "F_BETA0": F_BETA0,
    "F_SE2": F_SE2, "F_SSP": F_SSP, "F_TRUST": F_TRUST, "F_SECVC": F_SECVC, "F_SWC": F_SWC,
    "F_SSPC": F_SSPC, "N_FIELDS": N_FIELDS,
    "I_NRFS": I_NRFS, "I_NPRUNED": I_NPRUNED, "I_NDATA": I_NDATA, "I_CAP": I_CAP,
    "I_HEADER": I_HEADER,
    "HP_W_GEN": HP_W_GEN, "HP_W_PRUNE": HP_W_PRUNE, "HP_PENALTY": HP_PENALTY,
    "HP_INIT_LAMBDA": HP_INIT_LAMBDA, "HP_FINAL_LAMBDA": HP_FINAL_LAMBDA,
    "HP_TAU_LAMBDA": HP_TAU_LAMBDA, "HP_INIT_S2": HP_INIT_S2,
    "HP_ADD_THRESHOLD": HP_ADD_THRESHOLD, "HP_META_RATE": HP_META_RATE, "HP_META": HP_META,
    "HP_UPDATE_D": HP_UPDATE_D, "HP_DIAG_ONLY": HP_DIAG_ONLY, "HP_KERNEL": HP_KERNEL,
    "HP_N_IN": HP_N_IN, "HP_N_OUT": HP_N_OUT, "HP_UPDATE_CUTOFF": HP_UPDATE_CUTOFF,
    "HP_COLLAPSE_RATIO": HP_COLLAPSE_RATIO, "HP_RULES": HP_RULES, "HP_ROBUST": HP_ROBUST,
    "HP_FORGET_BY_ACTIVATION": HP_FORGET_BY_ACTIVATION, "HP_BASE": HP_BASE,
    "KERNEL_GAUSSIAN": KERNEL_GAUSSIAN, "KERNEL_BISQUARE": KERNEL_BISQUARE,
}


def _check_constants():
    bad = [k for k, v in _C_CONSTANTS.items() if getattr(_layout, k) != v]
    for f in range(N_FIELDS):
        if field_size(f, 3) != {0: 1, 1: 3, 2: 9}[_layout.FIELD_KINDS[f]]:
            bad.append(f"FIELD_KINDS[{f}]")
    cdef Lay L
    for n, cap in ((1, 1), (3, 16), (8, 33)):
        lay_init(&L, n, cap)
        if (tuple(L.fb[f] for f in range(N_FIELDS)) != tuple(_layout.field_bases(n, cap))
                or tuple(L.fs[f] for f in range(N_FIELDS)) != tuple(_layout.field_strides(n))):
            bad.append(f"field_bases/field_strides (n={n}, cap={cap})")
        if mirror_at(&L, cap) != _layout.mirror_base(n, cap):
            bad.append("mirror_base")
    if bad:
        raise ImportError("motorlearn.lwpr._kernels was built with another layout than "
                          f"motorlearn.lwpr._layout's: {', '.join(bad)} (rebuild the package)")


_check_constants()
globals().update(_C_CONSTANTS)
field_bases = _layout.field_bases
field_strides = _layout.field_strides
rf_offsets = _layout.rf_offsets
