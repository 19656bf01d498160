"""Compiled kernels of LWPR (Vijayakumar, D'Souza & Schaal 2005; Klanke et al. 2008).

Plain functions over the flat buffers described in :mod:`motorlearn.lwpr._layout`, compiled
with numba (``cache=True``); with ``NUMBA_DISABLE_JIT=1`` the same code runs as Python.
Everything is in normalised units (x / norm_in, y / norm_out) except the entry points
``update_kernel``, ``partial_fit_kernel``, ``predict_kernel`` and ``jacobian_kernel``, which
normalise their inputs and de-normalise their outputs.

Equation references "LWPR Table n" are to Vijayakumar et al. (2005); "ref." marks the
reference library (lwpr 1.2.x) where the paper leaves a detail open.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import carray, config, njit, prange, typeof, types
from numba.extending import intrinsic, overload

from ._layout import (
    F_ALPHA,
    F_B,
    F_BETA,
    F_BETA0,
    F_C,
    F_D,
    F_H,
    F_HM,
    F_LAM,
    F_M,
    F_MG,
    F_MX,
    F_ND,
    F_P,
    F_RR,
    F_S,
    F_SE2,
    F_SECV,
    F_SECVC,
    F_SS2,
    F_SSP,
    F_SSPC,
    F_SSX,
    F_SSY,
    F_SW,
    F_SWC,
    F_SXY,
    F_TRUST,
    F_U,
    HP_ADD_THRESHOLD,
    HP_BASE,
    HP_COLLAPSE_RATIO,
    HP_DIAG_ONLY,
    HP_FINAL_LAMBDA,
    HP_FORGET_BY_ACTIVATION,
    HP_INIT_LAMBDA,
    HP_INIT_S2,
    HP_KERNEL,
    HP_META,
    HP_META_RATE,
    HP_N_IN,
    HP_N_OUT,
    HP_PENALTY,
    HP_ROBUST,
    HP_RULES,
    HP_TAU_LAMBDA,
    HP_UPDATE_CUTOFF,
    HP_UPDATE_D,
    HP_W_GEN,
    HP_W_PRUNE,
    I_CAP,
    I_HEADER,
    I_NDATA,
    I_NPRUNED,
    I_NRFS,
    KERNEL_BISQUARE,
    N_FIELDS,
    field_bases,
    field_strides,
    rf_offsets,
)

JIT = not config.DISABLE_JIT
"""Whether the kernels are compiled (False with NUMBA_DISABLE_JIT=1: they run as Python, and
the entry points that take buffer addresses, which need compiled code, are not used)."""

# return codes of the entry points
OK = 0
BAD_X = 1
BAD_Y = 2
NEED_GROW = 3

SS2_FLOOR = 1e-200  # lower bound of SSs2 (guards β = SSYres/SSs2 and P = SSXres/SSs2)
# caps the "enough data" thresholds 0.1/(1-λ), 0.5/(1-λ) at λ = 0.99999, the default final λ:
# under a forgetting schedule that stays at or below it (the default one does) they are the
# reference's; with λ = 1 (no forgetting), where the reference's never let an RF adapt D or
# add a projection, they are those of λ = 0.99999 (at 1e-4, λ = 0.9999, they changed the
# rule suite's long runs by up to 1%)
ONE_MINUS_LAMBDA_FLOOR = 1e-5
ONE_MINUS_H_FLOOR = 1e-4  # guards the leave-one-out factor 1/(1-h)
M_MAX = 1e50  # largest |M_ij| a metric step may produce (D = MᵀM stays finite)
# Largest accepted |x / norm_in| and |y / norm_out|: the PLS and gradient statistics hold
# products of up to four such values (e.g. r = Σ w² e_cv² s²), which must not overflow.
MAX_ABS = 1e50


# --------------------------------------------------------------------------- input dimension
#
# The kernels of one update take the input dimension as ``nd``: either an int (one compiled
# version for every n) or a tuple of n zeros, whose length numba types as a compile-time
# constant. With a constant n the compiler unrolls the many short loops over inputs and
# folds the buffer offsets (cross task, n = 2: 2.5 -> 1.5 µs per sample); the arithmetic
# and its order are the same, so both give bit-identical results. ``specialised(n)`` makes
# the entry points for one n, compiled on first use and cached on disk like the others.


def dim(nd):
    """The input dimension n given as an int or as a tuple of n elements."""
    return nd if isinstance(nd, int) else len(nd)


@overload(dim, jit_options={"cache": True})
def _dim_overload(nd):
    if isinstance(nd, types.Integer):
        return lambda nd: nd
    if isinstance(nd, types.BaseTuple):
        n = len(nd)
        return lambda nd: n
    return None


# --------------------------------------------------------------------------- borrowed views
#
# numba counts references to arrays: every array a compiled function receives is increfed on
# entry and decrefed on exit (also when inlined), with an atomic operation on the array's
# meminfo. An RF update touches its 5 arrays that way about 7 times (cross task: ~15% of the
# time per sample). ``borrow(a)`` is a view of a C-contiguous array without a meminfo, whose
# reference counting is a null test; the kernels of one update run on such views of the
# model's buffers, which the entry point's own arguments keep alive for the whole call.


@intrinsic
def _data_pointer(typingctx, arr):
    """The data pointer of an array, as a typed pointer."""
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return sig, codegen


@intrinsic
def _f8_at(typingctx, addr):
    """The integer ``addr`` as a pointer to float64."""
    sig = types.CPointer(types.float64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


@intrinsic
def _i8_at(typingctx, addr):
    """The integer ``addr`` as a pointer to int64."""
    sig = types.CPointer(types.int64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


def borrow(a):
    """A view of the C-contiguous array ``a`` that is not reference counted (compiled
    code; in Python ``a`` itself). Valid while ``a`` is."""
    return a


@overload(borrow, jit_options={"cache": True})
def _borrow_overload(a):
    if isinstance(a, types.Array):
        if a.layout == "C":
            return lambda a: carray(_data_pointer(a), a.shape)
        return lambda a: a  # (not C-contiguous: left as it is)
    return None


def raw(a):
    """The data pointer of the C-contiguous array ``a`` (compiled code; in Python ``a``
    itself), for element access only: ``p[i]`` is ``a[i]`` of the flattened array with no
    wrap-around of negative indices (numba tests and adjusts every signed array index; the
    update and prediction kernels index their buffers with computed offsets, and reading
    them through the pointer made the cross task's update ~20% faster). Valid while ``a``
    is."""
    return a


@overload(raw, jit_options={"cache": True})
def _raw_overload(a):
    if isinstance(a, types.Array) and a.layout == "C":
        return lambda a: _data_pointer(a)
    return None


@njit(cache=True, inline="always")
def _borrow_all(a, b, c, d, e, f, g):
    return borrow(a), borrow(b), borrow(c), borrow(d), borrow(e), borrow(f), borrow(g)


# --------------------------------------------------------------------------- scratch layout
#
# ws: float64 scratch of one RF update, WS_MATS (n, n) matrices then WS_VECS (n,) vectors.
W_XRES, W_DWDM, W_DJ2, W_DDW, W_DDJ2, W_DJDM = range(6)
WS_MATS = 6
W_SOLD, W_ECV, W_YT, W_XMZ, W_Z, W_UNORM, W_OK, W_DX, W_ZP, W_LE = range(10)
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
PC_VALID, PC_K, PC_CUTOFF, PC_SHARED = range(4)
PC_SIZE = 4


@njit(cache=True, inline="always")
def _cache_base(n, cap):
    """Start of the prediction cache in a scratch row: after xn (n), act (2, cap) and ws."""
    return n + 2 * cap + WS_MATS * n * n + WS_VECS * n


@njit(cache=True, inline="always")
def _mark_cached(tag, K, cutoff):
    """Record in ``tag`` that the prediction cache holds q_k of all K RFs at the scratch's xn
    and ŷ_k of those above ``cutoff`` (``PC_VALID``)."""
    tag[PC_VALID] = 1.0
    tag[PC_K] = K
    tag[PC_CUTOFF] = cutoff


@njit(cache=True)
def scratch_size(n, cap):
    """Length of one output's row of the model-owned scratch buffer (not state)."""
    return _cache_base(n, cap) + cap + PC_SIZE


@njit(cache=True)
def _scratch(srow, n, cap):
    """Views of one scratch row: xn (n), act (2, cap), ws."""
    b = n + 2 * cap
    return srow[:n], srow[n:b].reshape((2, cap)), srow[b : _cache_base(n, cap)]


@njit(cache=True)
def _prediction_cache(srow, n, cap):
    """Views of one scratch row's prediction cache: the RFs' predictions (cap) and the tag."""
    b = _cache_base(n, cap)
    return srow[b : b + cap], srow[b + cap : b + cap + PC_SIZE]


@njit(cache=True)
def make_ws(n):
    """Scratch vector for one RF update."""
    return np.zeros(WS_MATS * n * n + WS_VECS * n)


@njit(cache=True, inline="always")
def _wm(n, j):
    return j * n * n


@njit(cache=True, inline="always")
def _wv(n, j):
    return WS_MATS * n * n + j * n


@njit(cache=True, inline="always")
def _hp_bases(n, n_out):
    """Start indices in hp of norm_in, norm_out, init_D, init_M, init_alpha."""
    a = HP_BASE
    b0 = a + n + n_out
    return a, a + n, b0, b0 + n * n, b0 + 2 * n * n


# --------------------------------------------------------------------------- kernel function


@njit(cache=True, inline="always")
def kernel_weight(q, kind):
    """Activation w(q) and its derivatives dw/dq, d²w/dq² (q = (x-c)ᵀD(x-c)).

    Gaussian w = exp(-q/2); bisquare w = (1 - q/4)² for q < 4, else 0 (LWPR sec. 2).
    A NaN q (only possible from overflowing inputs) gives w = 0.
    """
    if not q == q:  # NaN
        return 0.0, 0.0, 0.0
    if kind == KERNEL_BISQUARE:
        e = 1.0 - 0.25 * q
        if e <= 0.0:
            return 0.0, 0.0, 0.0
        return e * e, -0.5 * e, 0.125
    w = math.exp(-0.5 * q)
    return w, -0.5 * w, 0.25 * w


@njit(cache=True)
def kernel_w(q, kind):
    """Activation w(q) only (see :func:`kernel_weight`); 0 for NaN q."""
    if kind == KERNEL_BISQUARE:
        e = 1.0 - 0.25 * q
        return e * e if e > 0.0 else 0.0
    w = math.exp(-0.5 * q)
    return w if w == w else 0.0


@njit(cache=True)
def kernel_dw(q, w, kind):
    """dw/dq and d²w/dq² given q and w = kernel_w(q)."""
    if kind == KERNEL_BISQUARE:
        e = 1.0 - 0.25 * q
        return (-0.5 * e, 0.125) if e > 0.0 else (0.0, 0.0)
    return -0.5 * w, 0.25 * w


# Indices of the hot loops below are unsigned: numba wraps negative signed indices around
# (a test and an add per access, which also keeps the loops from being simplified); with
# np.uint64 indices there is nothing to wrap (cross task: the activation pass 2x faster).
U = np.uint64


@njit(cache=True, inline="always")
def rf_distance(row, fb, fs, k, xn, nd, diag_only):
    """q = |M (x - c)|² = (x-c)ᵀ D (x-c) of RF k; O(n) with diag_only, O(n²/2) otherwise."""
    n = dim(nd)
    un = U(n)
    uk = U(k)
    q = 0.0
    bc = U(fb[F_C]) + uk * U(fs[F_C])
    if diag_only:
        bg = U(fb[F_MG]) + uk * U(fs[F_MG])
        for i in range(n):
            ui = U(i)
            t = row[bg + ui] * (xn[ui] - row[bc + ui])
            q += t * t
    else:
        bm = U(fb[F_M]) + uk * U(fs[F_M])
        for i in range(n):
            ui = U(i)
            t = 0.0
            for j in range(i, n):
                uj = U(j)
                t += row[bm + ui * un + uj] * (xn[uj] - row[bc + uj])
            q += t * t
    return q


@njit(cache=True)
def active_distances(row, fb, fs, K, xn, nd, diag_only, qlim, q, idx, cap, want_min):
    """q[k] = (x-c_k)ᵀ D_k (x-c_k) for every k < K (:func:`rf_distance`'s arithmetic) and the
    RFs with q_k < qlim in index order, idx[j] for j < m; returns (m, smallest q_k) (with
    diag_only the smallest q_k only if ``want_min``, else inf). ``q`` holds K values.

    The activation pass of the prediction as a loop of its own (inlined into the loop body
    that also holds the RF's prediction and confidence, the compiler optimised it far less
    well: 8-D, diag_only, ~5,000 RFs: 30 ns per RF there, 9 ns with this loop); the list is
    built without a branch (every q is written, the count advances only for an active RF),
    so that the pass over the active RFs after it has no unpredictable branch either. With
    diag_only, :func:`_diag_distances` computes the q_k first.
    """
    qmin = np.inf
    if diag_only:
        _diag_distances(row, K, xn, nd, q, cap, _mirror_at(fb, fs, cap))
        pq = raw(q)
        pi = raw(idx)
        um = U(0)
        if want_min:
            for k in range(K):
                qk = q[k]
                qmin = qk if qk < qmin else qmin
        for k in range(U(K)):
            pi[um] = k
            um += U(1) if pq[k] < qlim else U(0)
        return int(um), qmin
    m = 0
    for k in range(K):
        qk = rf_distance(row, fb, fs, k, xn, nd, diag_only)
        q[k] = qk
        idx[m] = k
        m += 1 if qk < qlim else 0
        qmin = qk if qk < qmin else qmin
    return m, qmin


@njit(cache=True)
def _diag_distances(row, K, xn, nd, q, cap, mb):
    """q[k] = Σ_i (m_ii (x_i - c_ki))² for k < K (diag_only), each sum in :func:`rf_distance`'s
    order, from the transposed copy of c and m_diag (``_layout.mirror_base``): one loop over
    the RFs per input, which the compiler vectorises across RFs (the order of each RF's sum is
    unchanged, so the q are bit-identical). ``mb``: the copy's start (:func:`_mirror_at`)."""
    n = dim(nd)
    pr = raw(row)
    pq = raw(q)
    uK = U(K)
    ucap = U(cap)
    mb = U(mb)
    bg = mb + U(n) * ucap
    x0 = xn[0]
    for k in range(uK):
        t = pr[bg + k] * (x0 - pr[mb + k])
        pq[k] = t * t  # (= 0.0 + t², the first step of rf_distance's sum)
    for i in range(1, n):
        xi = xn[i]
        bci = mb + U(i) * ucap
        bgi = bg + U(i) * ucap
        for k in range(uK):
            t = pr[bgi + k] * (xi - pr[bci + k])
            pq[k] += t * t


@njit(cache=True, inline="always")
def _mirror_at(fb, fs, cap):
    """Start of the transposed copy of c and m_diag in a row: where the records end
    (``_layout.mirror_base``, derived here from the field bases and strides)."""
    return fb[F_MX] + cap * fs[F_MX]


@njit(cache=True, inline="always")
def mirror_sync(row, fb, fs, k, n, cap):
    """Copy RF k's centre and m_diag into the transposed copy (``_layout.mirror_base``); every
    kernel that writes either calls it."""
    mb = _mirror_at(fb, fs, cap)
    bc = fb[F_C] + k * fs[F_C]
    bg = fb[F_MG] + k * fs[F_MG]
    for i in range(n):
        row[mb + i * cap + k] = row[bc + i]
        row[mb + (n + i) * cap + k] = row[bg + i]


@njit(cache=True)
def mirror_rebuild(fbuf, ibuf, n):
    """The transposed copy of c and m_diag of every RF, from the fields (after the buffers were
    made or re-laid outside the kernels)."""
    for o in range(fbuf.shape[0]):
        cap = ibuf[o, I_CAP]
        fb = field_bases(n, cap)
        fs = field_strides(n)
        row = fbuf[o]
        for k in range(ibuf[o, I_NRFS]):
            mirror_sync(row, fb, fs, k, n, cap)


# --------------------------------------------------------------------------- derivatives


@njit(cache=True, inline="always")
def dist_derivatives_flat(row, bM, bD, ws, nd, dwdq, ddwdqdq, gamma, diag_only, meta):
    """Derivatives of w and of the penalty J₂ = γ Σ D_ij² with respect to the upper M.

    M and D of the RF are read from ``row`` at bM, bD (with diag_only bM points at diag(M)
    and D = M² is not read); dx = x - c from ws (W_DX); results
    go to the ws matrices W_DWDM, W_DJ2 (and W_DDW, W_DDJ2 with meta). q = |M dx|², so
    dq/dM_ij = 2 (M dx)_i dx_j, dw/dM_ij = dw/dq · dq/dM_ij and dJ₂/dM_ij = 4 γ (M D)_ij
    (LWPR sec. 3.2; D = MᵀM). Only the upper triangle (the diagonal with diag_only) is
    written, and only those entries are read by the update: the rest of the ws matrices is
    left as it is (zeroing all 4 n² entries per RF update cost ~15% of an 8-D update).
    """
    n = dim(nd)
    o1 = _wm(n, W_DWDM)
    o2 = _wm(n, W_DJ2)
    o3 = _wm(n, W_DDW)
    o4 = _wm(n, W_DDJ2)
    dx = _wv(n, W_DX)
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


@njit(cache=True)
def dist_derivatives(M, D, dx, dwdq, ddwdqdq, gamma, diag_only, meta):
    """Test-facing wrapper of :func:`dist_derivatives_flat` for one RF.

    M, D (n, n), dx = x - c (n,); returns dw/dM, dJ₂/dM, d²w/dM², d²J₂/dM² (n, n) each
    (element-wise second derivatives, as used by meta learning).
    """
    n = dx.shape[0]
    if diag_only:  # packed diagonal storage, as in the model's buffers
        Mp = np.zeros(n * n)
        Dp = np.zeros(n * n)
        for i in range(n):
            Mp[i] = M[i, i]
            Dp[i] = D[i, i]
        row = np.concatenate((Mp, Dp))
    else:
        row = np.concatenate((M.ravel(), D.ravel()))
    ws = make_ws(n)
    ws[_wv(n, W_DX) : _wv(n, W_DX) + n] = dx
    dist_derivatives_flat(row, 0, n * n, ws, n, dwdq, ddwdqdq, gamma, diag_only, meta)
    r = ws[: 6 * n * n].reshape((6, n, n))
    return r[W_DWDM].copy(), r[W_DJ2].copy(), r[W_DDW].copy(), r[W_DDJ2].copy()


# --------------------------------------------------------------------------- one RF


@njit(cache=True, inline="always")
def rf_predict(row, fb, fs, k, R, xn, nd, ws):
    """Prediction of RF k and Σ_r s_r²/SSs2_r at xn (normalised units), LWPR Table 3.

    The newest projection is left out while it has seen ≤ 2·n samples (ref.).
    """
    n = dim(nd)
    un = U(n)
    uk = U(k)
    z = U(_wv(n, W_ZP))
    bmx = U(fb[F_MX]) + uk * U(fs[F_MX])
    for i in range(n):
        ui = U(i)
        ws[z + ui] = xn[ui] - row[bmx + ui]
    bU = U(fb[F_U]) + uk * U(fs[F_U])
    bP = U(fb[F_P]) + uk * U(fs[F_P])
    bb = U(fb[F_BETA]) + uk * U(fs[F_BETA])
    bs2 = U(fb[F_SS2]) + uk * U(fs[F_SS2])
    yp = row[U(fb[F_BETA0]) + uk * U(fs[F_BETA0])]
    sp = 0.0
    Reff = R if row[U(fb[F_ND]) + uk * U(fs[F_ND]) + U(R - 1)] > 2.0 * n else R - 1
    for r in range(Reff):
        ur = U(r)
        s = 0.0
        for i in range(n):
            ui = U(i)
            s += row[bU + ur * un + ui] * ws[z + ui]
        yp += row[bb + ur] * s
        sp += s * s / row[bs2 + ur]
        if r < Reff - 1:
            for i in range(n):
                ui = U(i)
                ws[z + ui] -= row[bP + ur * un + ui] * s
    return yp, sp


@njit(cache=True)
def rf_init(row, irow, fb, fs, k, xn, yn, n, tmpl, hp):
    """Create RF k centred at xn with offset yn; D, M, α copied from RF ``tmpl`` if ≥ 0,
    else init_D, init_M, init_alpha (LWPR sec. 3.3; ref. lwpr_x_init_rf)."""
    n_out = int(hp[HP_N_OUT])
    _, _, hD, hM, hA = _hp_bases(n, n_out)
    init_lambda = hp[HP_INIT_LAMBDA]
    init_s2 = hp[HP_INIT_S2]
    R = 2 if n > 1 else 1
    # reference rules: a copy of RF tmpl starts with tmpl's number of projections and its
    # offset β₀, and with x̄ = 0 (ref. lwpr_aux_init_rf)
    ref = hp[HP_RULES] != 0.0
    if ref and tmpl >= 0:
        R = irow[I_HEADER + tmpl]
    irow[I_HEADER + k] = R
    diag_only = hp[HP_DIAG_ONLY] != 0.0
    bM = fb[F_M] + k * fs[F_M]
    bD = fb[F_D] + k * fs[F_D]
    bA = fb[F_ALPHA] + k * fs[F_ALPHA]
    bB = fb[F_B] + k * fs[F_B]
    for i in range(n):
        row[fb[F_C] + k * fs[F_C] + i] = xn[i]
        row[fb[F_MX] + k * fs[F_MX] + i] = 0.0 if ref else xn[i]
        for j in range(n):
            t = i * n + j
            if tmpl >= 0:  # same representation (packed or full): a raw copy
                row[bM + t] = row[fb[F_M] + tmpl * fs[F_M] + t]
                row[bD + t] = row[fb[F_D] + tmpl * fs[F_D] + t]
                row[bA + t] = row[fb[F_ALPHA] + tmpl * fs[F_ALPHA] + t]
            elif diag_only:  # α packed: element (i, i) at position i; M, D live in m_diag
                row[bM + t] = 0.0
                row[bD + t] = 0.0
                row[bA + t] = hp[hA + t * (n + 1)] if t < n else 0.0
            else:
                row[bM + t] = hp[hM + t]
                row[bD + t] = hp[hD + t]
                row[bA + t] = hp[hA + t]
            used = t < n if diag_only else j >= i
            row[bB + t] = math.log(row[bA + t] + 1e-10) if used else 0.0
            row[fb[F_HM] + k * fs[F_HM] + t] = 0.0
            e = 1.0 if (i == j and i < R) else 0.0
            row[fb[F_U] + k * fs[F_U] + t] = e
            row[fb[F_P] + k * fs[F_P] + t] = e
            row[fb[F_SXY] + k * fs[F_SXY] + t] = 0.0
            row[fb[F_SSX] + k * fs[F_SSX] + t] = 0.0
        if not diag_only:
            row[fb[F_MG] + k * fs[F_MG] + i] = row[bM + i * n + i]
        elif tmpl >= 0:
            row[fb[F_MG] + k * fs[F_MG] + i] = row[fb[F_MG] + tmpl * fs[F_MG] + i]
        else:
            row[fb[F_MG] + k * fs[F_MG] + i] = hp[hM + i * (n + 1)]
        act = i < R
        row[fb[F_BETA] + k * fs[F_BETA] + i] = 0.0
        row[fb[F_SS2] + k * fs[F_SS2] + i] = init_s2 if act else 0.0
        row[fb[F_SSY] + k * fs[F_SSY] + i] = 0.0
        row[fb[F_H] + k * fs[F_H] + i] = 0.0
        row[fb[F_RR] + k * fs[F_RR] + i] = 0.0
        row[fb[F_SW] + k * fs[F_SW] + i] = 1e-10 if act else 0.0
        row[fb[F_SECV] + k * fs[F_SECV] + i] = 0.0
        row[fb[F_ND] + k * fs[F_ND] + i] = 1e-10 if act else 0.0
        row[fb[F_LAM] + k * fs[F_LAM] + i] = init_lambda if act else 0.0
        row[fb[F_S] + k * fs[F_S] + i] = 0.0
    fB0 = fb[F_BETA0]
    row[fB0 + k * fs[F_BETA0]] = row[fB0 + tmpl * fs[F_BETA0]] if (ref and tmpl >= 0) else yn
    row[fb[F_SE2] + k * fs[F_SE2]] = 0.0
    row[fb[F_SSP] + k * fs[F_SSP]] = 0.0
    row[fb[F_TRUST] + k * fs[F_TRUST]] = 0.0
    row[fb[F_SECVC] + k * fs[F_SECVC]] = 0.0
    row[fb[F_SWC] + k * fs[F_SWC]] = 0.0
    row[fb[F_SSPC] + k * fs[F_SSPC]] = 0.0
    mirror_sync(row, fb, fs, k, n, irow[I_CAP])


@njit(cache=True)
def rf_move(row, irow, n, cap, src, dst):
    """Copy every field of RF ``src`` into slot ``dst`` (used by pruning)."""
    o = rf_offsets(n)
    fb = field_bases(n, cap)
    fs = field_strides(n)
    for f in range(N_FIELDS):
        size = o[f + 1] - o[f]
        a = fb[f]
        st = fs[f]
        for t in range(size):
            row[a + dst * st + t] = row[a + src * st + t]
    irow[I_HEADER + dst] = irow[I_HEADER + src]
    mirror_sync(row, fb, fs, dst, n, cap)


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
# (:func:`_metric_step_ref`: its derivative formulas differ from this library's in almost
# every term's order).


@njit(cache=True, inline="always")
def ref_dot(a, ia, sa, b, ib, sb, n):
    """Σ a[ia + sa·i]·b[ib + sb·i] in the order of the reference's lwpr_math_dot_product:
    blocks of four from the start, then the remaining elements from the last one down."""
    dp = 0.0
    nb = n - n % 4
    for i in range(nb):
        dp += b[ib + sb * i] * a[ia + sa * i]
    for i in range(n - 1, nb - 1, -1):
        dp += b[ib + sb * i] * a[ia + sa * i]
    return dp


@njit(cache=True, inline="always")
def rf_distance_ref(row, fb, fs, k, xn, nd, diag_only, ws):
    """q = Σ_j dx_j (D_j · dx) of RF k, as the reference computes it (dx = x - c in ws)."""
    n = dim(nd)
    bc = fb[F_C] + k * fs[F_C]
    dx = _wv(n, W_ZP)
    for i in range(n):
        ws[dx + i] = xn[i] - row[bc + i]
    q = 0.0
    if diag_only:
        bg = fb[F_MG] + k * fs[F_MG]
        for j in range(n):
            m = row[bg + j]
            q += ws[dx + j] * ((m * m) * ws[dx + j])
    else:
        bD = fb[F_D] + k * fs[F_D]
        for j in range(n):
            q += ws[dx + j] * ref_dot(row, bD + j * n, 1, ws, dx, 1, n)
    return q


# The two metric steps are compiled as functions of their own, not inlined into rf_update:
# with them inlined (rf_update is inlined at two sites of submodel_update), numba's IR
# inliner spent 42-50 s per input dimension on submodel_update, 10-12 s without; that was
# over half of a cold compile of the update. They run only with
# update_D on, once per RF update, against O(n²) work of their own, so the call costs nothing
# measurable; with update_D off (the inverse model) they are not reached at all.
@njit(cache=True)
def _metric_step(row, fb, fs, k, R, w, dwdq, ddwdqdq, e, e_cv, e_cv2, h, hw, W, E, tm, nd, hp,
                 ws, diag_only, meta):  # fmt: skip
    """This library's distance-metric step of :func:`rf_update` (LWPR Table 5): the
    leave-one-out gradient dJ/dM = dw/dM · dJ₁/dw + (w/W) dJ₂/dM, meta learning, the step
    limit and the memory traces; every division guarded. dx = x - c in ws (W_DX)."""
    n = dim(nd)
    bMG = fb[F_MG] + k * fs[F_MG]
    bM = fb[F_M] + k * fs[F_M]
    bD = fb[F_D] + k * fs[F_D]
    bAL = fb[F_ALPHA] + k * fs[F_ALPHA]
    bB = fb[F_B] + k * fs[F_B]
    bHM = fb[F_HM] + k * fs[F_HM]
    bS2 = fb[F_SS2] + k * fs[F_SS2]
    bH = fb[F_H] + k * fs[F_H]
    bRR = fb[F_RR] + k * fs[F_RR]
    bS = fb[F_S] + k * fs[F_S]
    wDW = _wm(n, W_DWDM)
    wDDW = _wm(n, W_DDW)
    wDDJ = _wm(n, W_DDJ2)
    wOK = _wv(n, W_OK)
    wJ2 = _wm(n, W_DJ2)
    wJ = _wm(n, W_DJDM)
    le = _wv(n, W_LE)
    gamma = hp[HP_PENALTY] / n
    sH = 0.0
    sR = 0.0
    sPse = 0.0
    for r in range(R):
        ps = ws[wOK + r] * row[bS + r] / row[bS2 + r]
        sH += 2.0 * ps * e * row[bH + r]
        sR += 2.0 * ps * ps * row[bRR + r]
        sPse += row[bS + r] * ps * e
    dJ1dw = -E / (W * W) + (e_cv2 - sH - sR) / W
    bMM = bMG if diag_only else bM  # diag_only: M is its diagonal, the m_diag field
    dist_derivatives_flat(row, bMM, bD, ws, nd, dwdq, ddwdqdq, gamma, diag_only, meta)
    wW = w / W
    maxM = 0.0
    finite = True
    # storage index of M, D, α, b, h element (i, j): i (packed diagonal) or i·n + j
    for i in range(n):
        j1 = n if not diag_only else i + 1
        for j in range(i, j1):
            g = ws[wDW + i * n + j] * dJ1dw + wW * ws[wJ2 + i * n + j]
            ws[wJ + i * n + j] = g
            if not math.isfinite(g):
                finite = False
            ts = i if diag_only else i * n + j
            maxM = max(maxM, abs(row[bMM + ts]))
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
                         - (e_cv2 - 2.0 * sH1) / (W * W) + E / (W * W * W))  # fmt: skip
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
                    aux = min(0.1, max(-0.1, aux))
                    bb = row[bB + ts] - aux
                    bb = min(10.0, max(-10.0, bb))
                    row[bB + ts] = bb
                    a = math.exp(bb)
                    row[bAL + ts] = a
                    f = 1.0 - a * dd * tm
                    if not f > 0.0:
                        f = 0.0
                    hnew = row[bHM + ts] * f - a * g * tm
                    row[bHM + ts] = hnew if math.isfinite(hnew) else 0.0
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
                elif abs(row[bMM + ts] - delta) > M_MAX:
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
                    t = 0.0
                    for l in range(0, i + 1):
                        t += row[bM + l * n + i] * row[bM + l * n + j]
                    row[bD + i * n + j] = t
                    row[bD + j * n + i] = t
    # memory traces (after the step, ref.)
    # 1/(1-h) as the reference (h > 1 makes it negative); only |1-h| < 1e-4 is
    # bounded, against a division by ~0. Bounding 1-h ≥ 1e-4 (this library's former
    # rule) changed which RFs grow in n dimensions, and lost with the reference's
    # pruning rule on the 8-D smooth task (benchmarks/README.md)
    one_h = 1.0 - h
    if abs(one_h) < ONE_MINUS_H_FLOOR:
        one_h = ONE_MINUS_H_FLOOR
    fH = w / one_h * e_cv * tm
    fR = w * w * e_cv2 / one_h * tm
    if math.isfinite(fH) and math.isfinite(fR):
        for r in range(R):
            if ws[wOK + r] != 0.0:
                lr = ws[le + r]
                sr = row[bS + r]
                row[bH + r] = lr * row[bH + r] + fH * sr
                row[bRR + r] = lr * row[bRR + r] + fR * sr * sr


@njit(cache=True)
def _metric_step_ref(row, fb, fs, k, R, w, dwdq, ddwdqdq, e, e_cv, e_cv2, h, W, E, tm, nd, hp,
                     ws, diag_only, meta):  # fmt: skip
    """The reference's distance-metric step of :func:`rf_update` (lwpr_aux_update_distance_metric
    and lwpr_aux_dist_derivatives of lwpr 1.2.6, its arithmetic in its order: unguarded
    1/(1-h), the step limit on widening steps only). dx = x - c in ws (W_DX)."""
    n = dim(nd)
    bMG = fb[F_MG] + k * fs[F_MG]
    bM = fb[F_M] + k * fs[F_M]
    bD = fb[F_D] + k * fs[F_D]
    bAL = fb[F_ALPHA] + k * fs[F_ALPHA]
    bB = fb[F_B] + k * fs[F_B]
    bHM = fb[F_HM] + k * fs[F_HM]
    bS2 = fb[F_SS2] + k * fs[F_SS2]
    bH = fb[F_H] + k * fs[F_H]
    bRR = fb[F_RR] + k * fs[F_RR]
    bL = fb[F_LAM] + k * fs[F_LAM]
    bS = fb[F_S] + k * fs[F_S]
    wDW = _wm(n, W_DWDM)
    wDDW = _wm(n, W_DDW)
    wDDJ = _wm(n, W_DDJ2)
    wOK = _wv(n, W_OK)
    wJ = _wm(n, W_DJ2)  # dJ2/dM, then dJ/dM (as the reference reuses it)
    wDX = _wv(n, W_DX)
    wPS = _wv(n, W_SOLD)
    wPSE = _wv(n, W_YT)
    penalty = hp[HP_PENALTY] / n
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
            if abs(m) > maxM:
                maxM = abs(m)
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
                am = abs(row[bM + t])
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
                al = math.exp(bb)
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


@njit(cache=True, inline="always")
def dot_in_order(a, ia, b, ib, n, ref):
    """Σ_i a[ia + i]·b[ib + i]: from the first element up, or (ref) in the order of the
    reference's lwpr_math_dot_product (:func:`ref_dot`)."""
    if ref:
        return ref_dot(a, ia, 1, b, ib, 1, n)
    t = 0.0
    for i in range(n):
        t += a[ia + i] * b[ib + i]
    return t


@njit(cache=True, inline="always")
def rf_update(row, irow, fb, fs, k, w, dwdq, ddwdqdq, xn, yn, nd, hp, ws, ref):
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
    n = dim(nd)
    bC = fb[F_C] + k * fs[F_C]
    bMX = fb[F_MX] + k * fs[F_MX]
    bU = fb[F_U] + k * fs[F_U]
    bP = fb[F_P] + k * fs[F_P]
    bSXY = fb[F_SXY] + k * fs[F_SXY]
    bSSX = fb[F_SSX] + k * fs[F_SSX]
    bBE = fb[F_BETA] + k * fs[F_BETA]
    bS2 = fb[F_SS2] + k * fs[F_SS2]
    bSY = fb[F_SSY] + k * fs[F_SSY]
    bH = fb[F_H] + k * fs[F_H]
    bRR = fb[F_RR] + k * fs[F_RR]
    bSW = fb[F_SW] + k * fs[F_SW]
    bEV = fb[F_SECV] + k * fs[F_SECV]
    bND = fb[F_ND] + k * fs[F_ND]
    bL = fb[F_LAM] + k * fs[F_LAM]
    bS = fb[F_S] + k * fs[F_S]
    iB0 = fb[F_BETA0] + k * fs[F_BETA0]
    iE2 = fb[F_SE2] + k * fs[F_SE2]
    iSP = fb[F_SSP] + k * fs[F_SSP]
    iTR = fb[F_TRUST] + k * fs[F_TRUST]
    wX = _wm(n, W_XRES)
    wSO = _wv(n, W_SOLD)  # projections with the old U, P; ref: then s/SSs2 per projection
    wEC = _wv(n, W_ECV)
    wYT = _wv(n, W_YT)  # regression targets; ref: then e·s/SSs2 per projection
    wXM = _wv(n, W_XMZ)
    wZ = _wv(n, W_Z)
    wUN = _wv(n, W_UNORM)
    wOK = _wv(n, W_OK)
    wDX = _wv(n, W_DX)
    le = _wv(n, W_LE)
    R = irow[I_HEADER + k]
    two_n = 2.0 * n
    # forgetting factor of this update per projection: λ (reference), or λ^w when forgetting
    # follows the activation (an RF then forgets in proportion to the data it is given)
    by_w = hp[HP_FORGET_BY_ACTIVATION] != 0.0 and not ref
    for r in range(R):
        ws[le + r] = math.pow(row[bL + r], w) if by_w else row[bL + r]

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
            lslow = math.pow(lslow, w)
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
                inv = 1.0 / math.sqrt(t)
                for i in range(n):
                    row[bU + r * n + i] = inv * row[bSXY + r * n + i]
    else:  # all or none
        all_ok = True
        for r in range(R):
            if not math.sqrt(ws[wUN + r]) > 1e-12:
                all_ok = False
        if all_ok:
            for r in range(R):
                inv = 1.0 / math.sqrt(ws[wUN + r])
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
        iEC = fb[F_SECVC] + k * fs[F_SECVC]
        iWC = fb[F_SWC] + k * fs[F_SWC]
        iPC = fb[F_SSPC] + k * fs[F_SSPC]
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
        one_l0 = max(one_l0, ONE_MINUS_LAMBDA_FLOOR)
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
        E = row[bEV + max(Reff, 1) - 1]
        ratio = row[iE2] / (E + 1e-10)
        ratio2 = ratio * ratio
        tm = ratio2 * ratio2  # transient multiplier (ref.)
        if ref:
            if tm > 1.0:
                tm = 1.0
        else:
            tm = min(1.0, tm)
        e_cv2 = e_cv * e_cv
        for i in range(n):
            ws[wDX + i] = xn[i] - row[bC + i]
        if ref:
            _metric_step_ref(row, fb, fs, k, R, w, dwdq, ddwdqdq, e, e_cv, e_cv2, h, W, E,
                             tm, nd, hp, ws, diag_only, meta)  # fmt: skip
        else:
            _metric_step(row, fb, fs, k, R, w, dwdq, ddwdqdq, e, e_cv, e_cv2, h, hw, W, E,
                         tm, nd, hp, ws, diag_only, meta)  # fmt: skip
        mirror_sync(row, fb, fs, k, n, irow[I_CAP])

    # ---- 4. add a projection (ref. lwpr_x_check_add_projection)
    if R < n:
        mse_r = row[bEV + R - 1] / row[bSW + R - 1] + 1e-10
        mse_r1 = row[bEV + R - 2] / row[bSW + R - 2] + 1e-10
        ndR = row[bND + R - 1]
        if ref:
            add = (mse_r < hp[HP_ADD_THRESHOLD] * mse_r1 and ndR > 0.99 * row[bND]
                   and ndR * (1.0 - row[bL + R - 1]) > 0.5)  # fmt: skip
        else:
            add = (mse_r / mse_r1 < hp[HP_ADD_THRESHOLD] and ndR / row[bND] > 0.99
                   and ndR * max(1.0 - row[bL + R - 1], ONE_MINUS_LAMBDA_FLOOR) > 0.5)  # fmt: skip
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
            ws[le + R] = math.pow(hp[HP_INIT_LAMBDA], w) if by_w else hp[HP_INIT_LAMBDA]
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
            row[bL + r] = hp[HP_FINAL_LAMBDA] - (hp[HP_FINAL_LAMBDA] - lr) * math.pow(tau, w)
        else:
            row[bL + r] = tau * lr + lf
    return yp + b0 if ref else 0.0


# --------------------------------------------------------------------------- one sub-model


@njit(cache=True, inline="always")
def q_limit(cut, kind):
    """Largest q whose activation exceeds ``cut`` (avoids exp() for inactive RFs)."""
    if cut <= 0.0:
        return np.inf
    if kind == KERNEL_BISQUARE:
        return 4.0 * (1.0 - math.sqrt(min(cut, 1.0)))
    return -2.0 * math.log(min(cut, 1.0))


@njit(cache=True)
def submodel_update(row, irow, hp, xn, yn, nd, act, ws, cached, ypc, yp_cached):
    """One update of a sub-model (one output); returns (prediction, max activation).

    Every RF with w > update_cutoff is updated, in index order (:func:`rf_update`); a new RF
    when no w exceeds w_gen; when the two most active RFs both exceed w_prune, the wider one
    (smaller trace of D) is removed. The prediction is Σ w ŷ_k / Σ w over the trustworthy
    RFs: ŷ_k made before the update (this library's rules) or after the RF's regression step
    (rules="reference", ref. lwpr_aux_update_one_T and lwpr_aux_update_one_add_prune, where
    the distance is computed from D and pruning is skipped when an RF was added).
    ``act`` is scratch (2, cap): q and index of the RFs that can be active. ``cached``: act[0]
    already holds q_k of every RF at xn (the prediction cache, see ``PC_VALID``; this
    library's rules only), and with ``yp_cached`` ``ypc`` holds ŷ_k of every trustworthy RF
    with w > update_cutoff: they are read instead of computed (the same values).
    The caller guarantees n_rfs < cap (room for one new RF).
    """
    ref = hp[HP_RULES] != 0.0
    n = dim(nd)
    K = irow[I_NRFS]
    cap = irow[I_CAP]
    fb = field_bases(n, cap)
    fs = field_strides(n)
    diag_only = hp[HP_DIAG_ONLY] != 0.0
    kind = int(hp[HP_KERNEL])
    cut = hp[HP_UPDATE_CUTOFF]
    robust = 0.0 if ref else hp[HP_ROBUST]
    qlim = q_limit(cut, kind)
    # activations: the kernel is monotone in q, so best / second best follow from q. The
    # RFs that can be active (q < qlim) are listed in index order in act[0] (q) and act[1]
    # (k), so that the loops after this one visit them only (8-D, ~2,500 RFs per output:
    # ~75 of them).
    best = -1
    qbest = np.inf
    second = -1
    q2 = np.inf
    m = 0
    aq = raw(act[0])
    ak = raw(act[1])
    for k in range(K):
        if cached:  # (aq[k] is read before any aq[m], m <= k, is written)
            q = aq[k]
        elif ref:  # ref: from D, in the reference's order
            q = rf_distance_ref(row, fb, fs, k, xn, nd, diag_only, ws)
        else:
            q = rf_distance(row, fb, fs, k, xn, nd, diag_only)
        if not q == q:
            q = np.inf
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
    wbest = kernel_w(qbest, kind) if best >= 0 else 0.0
    w2 = kernel_w(q2, kind) if second >= 0 else 0.0
    ysum = 0.0
    wsum = 0.0
    ftr = fb[F_TRUST]
    for j in range(m):  # in index order, as the reference
        q = aq[j]
        k = int(ak[j])
        w = kernel_w(q, kind)
        if not w > cut:
            continue
        d1, d2 = kernel_dw(q, w, kind)
        if ref:
            yp_k = rf_update(row, irow, fb, fs, k, w, d1, d2, xn, yn, nd, hp, ws, True)
            if row[ftr + k * fs[F_TRUST]] != 0.0:
                ysum += w * yp_k
                wsum += w
            continue
        if row[ftr + k * fs[F_TRUST]] != 0.0:
            if yp_cached:
                yp_k = ypc[k]
            else:
                yp_k, _ = rf_predict(row, fb, fs, k, irow[I_HEADER + k], xn, nd, ws)
            ysum += w * yp_k
            wsum += w
            if robust > 0.0:
                # robust update (this library's): a residual beyond robust times the
                # RF's own error scale σ_k (σ_k² = Σ w e_cv² / Σ w, the confidence
                # statistics) scales the sample's weight by (robust σ_k / |r|)², so
                # that its contribution w r² to the error statistics that drive the
                # metric and the regression is at most robust² σ_k² w (a redescending
                # weight, as Cauchy/Tukey M-estimators; Huber 1981)
                swc = row[fb[F_SWC] + k * fs[F_SWC]]
                if swc > 0.0:
                    lim2 = robust * robust * row[fb[F_SECVC] + k * fs[F_SECVC]] / swc
                    r = yn - yp_k
                    if lim2 > 0.0 and r * r > lim2:
                        rho = lim2 / (r * r)
                        w *= rho
                        d1 *= rho
                        d2 *= rho
        rf_update(row, irow, fb, fs, k, w, d1, d2, xn, yn, nd, hp, ws, False)
    pred = ysum / wsum if wsum > 0.0 else np.nan
    # Remove the RFs this update has collapsed (this library's rule, off by default; the
    # reference has none). The leave-one-out gradient of M_ii is proportional to M_ii, so
    # M_ii -> 0 is an absorbing state: an RF centred on a thin ridge can widen along it
    # without bound (cross task, seed 4: M22 from 3.6 to 7e-71), and its activation then
    # exceeds w_gen over the whole strip, so no RF is ever created there again. Removed, the
    # region gets new RFs by the w_gen rule. Descending k, so moving the last RF into a
    # freed slot never skips a candidate; counted in n_pruned.
    ratio = 0.0 if ref else hp[HP_COLLAPSE_RATIO]
    if ratio > 0.0 and hp[HP_UPDATE_D] != 0.0:
        _, _, _, hM, _ = _hp_bases(n, int(hp[HP_N_OUT]))
        for j in range(m - 1, -1, -1):
            k = int(ak[j])
            if not kernel_w(aq[j], kind) > cut:
                continue  # not updated
            collapsed = False
            for i in range(n):
                if abs(row[fb[F_MG] + k * fs[F_MG] + i]) < ratio * abs(hp[hM + i * (n + 1)]):
                    collapsed = True
            if not collapsed:
                continue
            last = K - 1
            if k != last:
                rf_move(row, irow, n, cap, last, k)
            K = last
            irow[I_NRFS] = K
            irow[I_NPRUNED] += 1
            if best == k:  # the second best takes its place
                best, wbest, second, w2 = second, w2, -1, 0.0
            elif second == k:
                second, w2 = -1, 0.0
            if best == last:
                best = k
            if second == last:
                second = k
    # add an RF (LWPR sec. 3.3)
    w_gen = hp[HP_W_GEN]
    added = not wbest > w_gen
    if added:
        tmpl = best if (best >= 0 and wbest > 0.1 * w_gen and row[ftr + best * fs[F_TRUST]] != 0.0) else -1
        rf_init(row, irow, fb, fs, K, xn, yn, n, tmpl, hp)
        K += 1
        irow[I_NRFS] = K
    # prune: of two RFs both active above w_prune remove the wider one (smaller trace D);
    # ref: not in an update that added an RF
    if second >= 0 and w2 > hp[HP_W_PRUNE] and not (ref and added):
        tr1 = 0.0
        tr2 = 0.0
        for i in range(n):
            if diag_only:  # D = diag(m_diag²)
                m1 = row[fb[F_MG] + second * fs[F_MG] + i]
                m2 = row[fb[F_MG] + best * fs[F_MG] + i]
                tr1 += m1 * m1
                tr2 += m2 * m2
            else:
                tr1 += row[fb[F_D] + second * fs[F_D] + i * (n + 1)]
                tr2 += row[fb[F_D] + best * fs[F_D] + i * (n + 1)]
        # (ref.) the wider RF (smaller trace of D) is removed: removing the narrower, as
        # the reference's documentation describes, cost 2.2x nMSE on the 25-D cross
        j = best if tr2 < tr1 else second
        if j != K - 1:
            rf_move(row, irow, n, cap, K - 1, j)
        K -= 1
        irow[I_NRFS] = K
        irow[I_NPRUNED] += 1
    irow[I_NDATA] += 1
    return pred, wbest


# --------------------------------------------------------------------------- entry points


@njit(cache=True)
def _validate_sample(hp, x, y, n, n_out):
    a_in, a_out, _, _, _ = _hp_bases(n, n_out)
    for i in range(n):
        if not abs(x[i] / hp[a_in + i]) <= MAX_ABS:  # also catches NaN
            return BAD_X
    for o in range(n_out):
        if not abs(y[o] / hp[a_out + o]) <= MAX_ABS:
            return BAD_Y
    return OK


@njit(cache=True)
def _update_one_output(o, fbuf, ibuf, hp, x, y, out, scr, nd, n_out):
    n = dim(nd)
    a_in, a_out, _, _, _ = _hp_bases(n, n_out)
    cap = ibuf[o, I_CAP]
    xn, act, ws = _scratch(scr[o], n, cap)
    ypc, tag = _prediction_cache(scr[o], n, cap)
    # the prediction cache holds this very sample (see PC_VALID): bit for bit the same xn (the
    # sign of a zero too) and as many RFs
    cached = (tag[PC_VALID] == 1.0 and tag[PC_K] == ibuf[o, I_NRFS]
              and hp[HP_RULES] == 0.0)  # fmt: skip
    for i in range(n):
        v = x[i] / hp[a_in + i]
        if not (v == xn[i] and math.copysign(1.0, v) == math.copysign(1.0, xn[i])):
            cached = False
        xn[i] = v
    yp_cached = cached and tag[PC_CUTOFF] <= hp[HP_UPDATE_CUTOFF]
    tag[PC_VALID] = 0.0  # (the update overwrites act)
    yn = y[o] / hp[a_out + o]
    pred, _ = submodel_update(raw(fbuf[o]), raw(ibuf[o]), raw(hp), raw(xn), yn, nd, act,
                              raw(ws), cached, raw(ypc), yp_cached)  # fmt: skip
    out[o] = pred * hp[a_out + o]


@njit(cache=True)
def _update_precheck(ibuf, hp, x, y, n, n_out):
    """OK, or why an update must not start: BAD_X / BAD_Y (non-finite sample) or NEED_GROW
    (some sub-model is at capacity). Nothing is changed either way."""
    code = _validate_sample(hp, x, y, n, n_out)
    if code != OK:
        return code
    for o in range(n_out):
        if ibuf[o, I_NRFS] >= ibuf[o, I_CAP]:
            return NEED_GROW
    return OK


@njit(cache=True, inline="always")
def _buffers_at(fa, ia, ha, sa, fl, nd):
    """The model's buffers (fbuf, ibuf, hp, scr) from their data addresses and fbuf's row
    length fl (see :func:`buffer_addresses`), as arrays without reference counting."""
    n = dim(nd)
    hp = _f8_at(ha)
    n_out = int(hp[HP_N_OUT])
    ib = _i8_at(ia)
    cap = ib[I_CAP]
    fbuf = carray(_f8_at(fa), (n_out, fl))
    ibuf = carray(ib, (n_out, I_HEADER + cap))
    hpa = carray(hp, (HP_BASE + n + n_out + 3 * n * n,))
    scr = carray(_f8_at(sa), (n_out, scratch_size(n, cap)))
    return fbuf, ibuf, hpa, scr


def buffer_addresses(fbuf, ibuf, hp, scr) -> np.ndarray:
    """The data addresses of a model's C-contiguous buffers and fbuf's row length, as an
    int64 array (5,) whose own address the one-sample entry points ``update_at`` and
    ``predict_one_at`` take (a numba call unboxes an array in ~50 ns, an integer in ~10):
    valid while these arrays are the model's and the returned array is alive."""
    for a in (fbuf, ibuf, hp, scr):
        if not a.flags.c_contiguous:
            raise ValueError("the model's buffers must be C-contiguous")
    return np.array([fbuf.ctypes.data, ibuf.ctypes.data, hp.ctypes.data, scr.ctypes.data,
                     fbuf.shape[1]], dtype=np.int64)  # fmt: skip


@njit(cache=True, inline="always")
def _model_at(pa, nd):
    """The model's buffers (fbuf, ibuf, hp, scr) from the address of its
    :func:`buffer_addresses` array."""
    p = _i8_at(pa)
    return _buffers_at(p[0], p[1], p[2], p[3], p[4], nd)


@njit(cache=True)
def _update_serial(fbuf, ibuf, hp, x, y, out, scr, nd):
    fbuf, ibuf, hp, x, y, out, scr = _borrow_all(fbuf, ibuf, hp, x, y, out, scr)
    n = dim(nd)
    n_out = int(hp[HP_N_OUT])
    code = _update_precheck(ibuf, hp, x, y, n, n_out)
    if code != OK:
        return code
    _forget_shared_geometry(ibuf, scr, n)
    for o in range(n_out):
        _update_one_output(o, fbuf, ibuf, hp, x, y, out, scr, nd, n_out)
    return OK


@njit(cache=True, parallel=True)
def _update_parallel(fbuf, ibuf, hp, x, y, out, scr, nd):
    fbuf, ibuf, hp, x, y, out, scr = _borrow_all(fbuf, ibuf, hp, x, y, out, scr)
    n = dim(nd)
    n_out = int(hp[HP_N_OUT])
    code = _update_precheck(ibuf, hp, x, y, n, n_out)
    if code != OK:
        return code
    _forget_shared_geometry(ibuf, scr, n)
    for o in prange(n_out):
        _update_one_output(o, fbuf, ibuf, hp, x, y, out, scr, nd, n_out)
    return OK


@njit(cache=True)
def update_kernel(fbuf, ibuf, hp, x, y, out, scr):
    """One sample (x (n,), y (n_out,)) in physical units; writes the pre-update prediction.

    Returns OK, BAD_X / BAD_Y (non-finite input, nothing changed) or NEED_GROW (some
    sub-model is at capacity, nothing changed: grow and call again). ``scr`` is the
    model's scratch buffer (n_out, scratch_size(n, cap)). One compiled version for every
    n; ``specialised(n).update`` is the same with n a compile-time constant.
    """
    return _update_serial(fbuf, ibuf, hp, x, y, out, scr, int(hp[HP_N_IN]))


@njit(cache=True)
def update_kernel_par(fbuf, ibuf, hp, x, y, out, scr):
    """As :func:`update_kernel`, the sub-models of the outputs in parallel threads."""
    return _update_parallel(fbuf, ibuf, hp, x, y, out, scr, int(hp[HP_N_IN]))


@njit(cache=True)
def validate_batch(hp, X, Y):
    """-1 if all rows are finite (also after normalisation), else the first bad row index
    encoded as 2·i (bad X) or 2·i+1 (bad Y)."""
    n = int(hp[HP_N_IN])
    n_out = int(hp[HP_N_OUT])
    for t in range(X.shape[0]):
        code = _validate_sample(hp, X[t], Y[t], n, n_out)
        if code == BAD_X:
            return 2 * t
        if code == BAD_Y:
            return 2 * t + 1
    return -1


@njit(cache=True)
def _fit_one_output(o, fbuf, ibuf, hp, X, Y, out, progress, scr, nd, n_out):
    n = dim(nd)
    a_in, a_out, _, _, _ = _hp_bases(n, n_out)
    cap = ibuf[o, I_CAP]
    row = raw(fbuf[o])
    irow = raw(ibuf[o])
    xn_, act, ws_ = _scratch(scr[o], n, cap)
    ypc, tag = _prediction_cache(scr[o], n, cap)
    tag[PC_VALID] = 0.0  # (the updates overwrite act)
    # False, as a run-time bool: a literal False would make numba compile submodel_update a
    # second time for this call (~85 s of a cold cache), instead of sharing the update's
    miss = tag[PC_VALID] == 1.0
    xn = raw(xn_)
    ws = raw(ws_)
    hpp = raw(hp)
    N = X.shape[0]
    t = progress[o]
    while t < N and irow[I_NRFS] < cap:
        for i in range(n):
            xn[i] = X[t, i] / hp[a_in + i]
        yn = Y[t, o] / hp[a_out + o]
        pred, _ = submodel_update(row, irow, hpp, xn, yn, nd, act, ws, miss, raw(ypc), miss)
        out[t, o] = pred * hp[a_out + o]
        t += 1
    progress[o] = t


@njit(cache=True)
def _fit_serial(fbuf, ibuf, hp, X, Y, out, progress, scr, nd):
    fbuf, ibuf, hp, X, Y, out, scr = _borrow_all(fbuf, ibuf, hp, X, Y, out, scr)
    n_out = int(hp[HP_N_OUT])
    _forget_shared_geometry(ibuf, scr, dim(nd))
    for o in range(n_out):
        _fit_one_output(o, fbuf, ibuf, hp, X, Y, out, progress, scr, nd, n_out)


@njit(cache=True, parallel=True)
def _fit_parallel(fbuf, ibuf, hp, X, Y, out, progress, scr, nd):
    fbuf, ibuf, hp, X, Y, out, scr = _borrow_all(fbuf, ibuf, hp, X, Y, out, scr)
    n_out = int(hp[HP_N_OUT])
    _forget_shared_geometry(ibuf, scr, dim(nd))
    for o in prange(n_out):
        _fit_one_output(o, fbuf, ibuf, hp, X, Y, out, progress, scr, nd, n_out)


@njit(cache=True)
def partial_fit_kernel(fbuf, ibuf, hp, X, Y, out, progress, scr):
    """Stream the rows of X (N, n), Y (N, n_out) (already validated) through the model.

    Each sub-model advances from ``progress[o]`` until done or at capacity; the caller
    grows the buffers and calls again until all ``progress == N``.
    """
    _fit_serial(fbuf, ibuf, hp, X, Y, out, progress, scr, int(hp[HP_N_IN]))


@njit(cache=True)
def partial_fit_kernel_par(fbuf, ibuf, hp, X, Y, out, progress, scr):
    """As :func:`partial_fit_kernel`, each output's sub-model in its own thread."""
    _fit_parallel(fbuf, ibuf, hp, X, Y, out, progress, scr, int(hp[HP_N_IN]))


_f8_1 = types.float64[::1]
_f8_2 = types.float64[:, ::1]
UPDATE_SIGNATURE = types.int64(_f8_2, types.int64[:, ::1], _f8_1, _f8_1, _f8_1, _f8_1, _f8_2)
"""Signature of :func:`update_entry`: :func:`update_kernel` on C-contiguous arrays,
compiled eagerly so that other files' kernels can call it as a first-class function (numba
caches a kernel with copies of the kernels it calls directly, keyed on its own file only:
through the pointer, LWPR's code stays in this file's cache, invalidated with this file)."""
PREDICT_SIGNATURE = types.none(_f8_2, types.int64[:, ::1], _f8_1, _f8_2, types.float64,
                               types.float64, _f8_2, _f8_2, _f8_2, types.boolean)  # fmt: skip
"""Signature of :func:`predict_entry`."""
PREDICT_ONE_SIGNATURE = types.boolean(_f8_2, types.int64[:, ::1], _f8_1, _f8_1, types.float64,
                                      _f8_1, _f8_2)  # fmt: skip
"""Signature of :func:`predict_one_entry`: ``(fbuf, ibuf, hp, x, cutoff, y, scr) -> ok``."""


@njit(cache=True)
def _predict_rows(row, irow, xn_all, o, nd, cutoff, kind, diag_only, Y, CONF, MAXW, want_conf,
                  t0, t1):  # fmt: skip
    """Rows t0 <= t < t1 of output o (normalised units; ``_predict_finish`` scales them)."""
    n = dim(nd)
    K = irow[I_NRFS]
    fb = field_bases(n, irow[I_CAP])
    fs = field_strides(n)
    ws_ = make_ws(n)
    qk_ = np.empty(K)
    ik_ = np.empty(K, dtype=np.int64)
    kc = K if want_conf else 0  # (the confidence's per-RF terms)
    yk_ = np.empty(kc)
    wk_ = np.empty(kc)
    sk_ = np.empty(kc)
    # borrowed views (see ``borrow``): a row view xn_all[t] then costs no reference counting
    row, irow, xn_all, Y, CONF, MAXW, ws = _borrow_all(row, irow, xn_all, Y, CONF, MAXW, ws_)
    qk, ik, yk, wk, sk, _, _ = _borrow_all(qk_, ik_, yk_, wk_, sk_, ws_, ws_)
    ftr = fb[F_TRUST]
    qlim = q_limit(cutoff, kind)
    for t in range(t0, t1):
        xn = xn_all[t]
        CONF[t, o] = 0.0
        wsum = 0.0
        ysum = 0.0
        m = 0
        na, qmin = active_distances(row, fb, fs, K, xn, nd, diag_only, qlim, qk, ik,
                                     irow[I_CAP], True)  # fmt: skip
        for j in range(na):
            k = ik[j]
            w = kernel_w(qk[k], kind)
            if w > cutoff and row[ftr + k * fs[F_TRUST]] != 0.0:
                R = irow[I_HEADER + k]
                yp, sp = rf_predict(row, fb, fs, k, R, xn, nd, ws)
                ysum += w * yp
                wsum += w
                if want_conf:
                    swc = row[fb[F_SWC] + k * fs[F_SWC]]
                    dof = swc - row[fb[F_SSPC] + k * fs[F_SSPC]]
                    if not dof > 1e-10 * swc:
                        dof = 1e-10 * swc + 1e-300
                    yk[m] = yp
                    wk[m] = w
                    sk[m] = row[fb[F_SECVC] + k * fs[F_SECVC]] / dof * (1.0 + w * sp)
                    m += 1
        MAXW[t, o] = kernel_w(qmin, kind)
        if wsum > 0.0:
            yhat = ysum / wsum
            Y[t, o] = yhat
            if want_conf:
                acc = 0.0
                for j in range(m):
                    d = yk[j] - yhat
                    acc += wk[j] * sk[j] + wk[j] * d * d
                CONF[t, o] = math.sqrt(acc) / wsum
        else:
            Y[t, o] = np.nan
            CONF[t, o] = np.inf


@njit(cache=True)
def all_finite(X):
    """True if every entry of X is finite."""
    for v in X.ravel():
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _predict_prepare(hp, X, nd):
    n = dim(nd)
    n_out = int(hp[HP_N_OUT])
    a_in, _, _, _, _ = _hp_bases(n, n_out)
    N = X.shape[0]
    xn = np.empty((N, n))
    for t in range(N):
        for i in range(n):
            xn[t, i] = X[t, i] / hp[a_in + i]
    return n_out, xn


@njit(cache=True)
def _predict_finish(hp, Y, CONF, fill, N, n, n_out):
    _, a_out, _, _, _ = _hp_bases(n, n_out)
    for t in range(N):
        for o in range(n_out):
            if Y[t, o] == Y[t, o]:
                Y[t, o] *= hp[a_out + o]
                CONF[t, o] *= hp[a_out + o]
            else:
                Y[t, o] = fill
                CONF[t, o] = np.inf


@njit(cache=True)
def _predict_serial(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf, nd):
    n_out, xn = _predict_prepare(hp, X, nd)
    kind = int(hp[HP_KERNEL])
    diag_only = hp[HP_DIAG_ONLY] != 0.0
    N = X.shape[0]
    for o in range(n_out):
        _predict_rows(fbuf[o], ibuf[o], xn, o, nd, cutoff, kind, diag_only, Y, CONF, MAXW,
                      want_conf, 0, N)  # fmt: skip
    _predict_finish(hp, Y, CONF, fill, N, dim(nd), n_out)


PREDICT_BLOCK_ROWS = 64  # rows per parallel task of the batch prediction


@njit(cache=True, parallel=True)
def _predict_parallel(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf, nd):
    n_out, xn = _predict_prepare(hp, X, nd)
    kind = int(hp[HP_KERNEL])
    diag_only = hp[HP_DIAG_ONLY] != 0.0
    N = X.shape[0]
    n_blocks = (N + PREDICT_BLOCK_ROWS - 1) // PREDICT_BLOCK_ROWS
    for bi in prange(n_blocks * n_out):  # every row is computed alone: any split is exact
        o = bi % n_out
        b = bi // n_out
        t0 = b * PREDICT_BLOCK_ROWS
        t1 = min(N, t0 + PREDICT_BLOCK_ROWS)
        _predict_rows(fbuf[o], ibuf[o], xn, o, nd, cutoff, kind, diag_only, Y, CONF, MAXW,
                      want_conf, t0, t1)  # fmt: skip
    _predict_finish(hp, Y, CONF, fill, N, dim(nd), n_out)


@njit(cache=True)
def predict_kernel(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf):
    """Predictions Y (N, n_out), confidence CONF and maximum activation MAXW for X (N, n).

    ŷ = Σ w_k ŷ_k / Σ w_k over trustworthy RFs with w_k > cutoff; where there is none, Y is
    ``fill`` and CONF is +inf. conf = sqrt(Σ w σ_k² + Σ w (ŷ_k - ŷ)²) / Σ w with
    σ_k² = sum_e_cv2 / (sum_w - SSp) · (1 + w Σ s²/SSs2) (ref. lwpr 1.2), with the
    statistics accumulated from an RF's first sample (F_SECVC, F_SWC, F_SSPC, see
    ``_layout``). ``specialised(n).predict`` is the same with n a compile-time constant.
    """
    _predict_serial(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf, int(hp[HP_N_IN]))


@njit(cache=True)
def predict_kernel_par(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf):
    """As :func:`predict_kernel`, blocks of rows (and the outputs) in parallel threads."""
    _predict_parallel(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf,
                      int(hp[HP_N_IN]))  # fmt: skip


@njit(cache=True)
def _same_geometry(fbuf, ibuf, n, fb, fs):
    """Whether output 1's RFs are output 0's in number, capacity, centres and diag(M), bit for
    bit (compared in the transposed copy that the activation pass reads, ``_mirror_at``; a NaN
    compares unequal); n_out = 2, ``fb``, ``fs``: output 0's record layout."""
    K = ibuf[0, I_NRFS]
    cap = ibuf[0, I_CAP]
    if ibuf[1, I_NRFS] != K or ibuf[1, I_CAP] != cap:
        return False
    mb = U(_mirror_at(fb, fs, cap))
    r0 = raw(fbuf[0])
    r1 = raw(fbuf[1])
    for i in range(2 * n):  # c, then diag(M), each (cap,)
        b = mb + U(i) * U(cap)
        differ = 0
        for k in range(U(K)):
            differ += 0 if r0[b + k] == r1[b + k] else 1
        if differ != 0:
            return False
    return True


@njit(cache=True)
def _geometry_shared(fbuf, ibuf, scr, n, fb, fs):
    """:func:`_same_geometry`, remembered in output 0's tag (``PC_SHARED``) until the next update
    or batch fit (n_out = 2)."""
    _, tag = _prediction_cache(scr[0], n, ibuf[0, I_CAP])
    if tag[PC_SHARED] == 0.0:
        tag[PC_SHARED] = 1.0 if _same_geometry(fbuf, ibuf, n, fb, fs) else 2.0
    return tag[PC_SHARED] == 1.0


@njit(cache=True, inline="always")
def _forget_shared_geometry(ibuf, scr, n):
    """Clear ``PC_SHARED``: an update or a fit may change the RFs' geometry."""
    _, tag = _prediction_cache(scr[0], n, ibuf[0, I_CAP])
    tag[PC_SHARED] = 0.0


@njit(cache=True)
def _predict_one_pair(fbuf, ibuf, hp, x, cutoff, y, scr, nd, kind, fb, fs):
    """:func:`_predict_one` for two outputs whose RFs share their geometry (``PC_SHARED``):
    one activation pass, whose q_k are copied to output 1's cache, and one pass over the
    active RFs that predicts both outputs (two independent chains of arithmetic, which the
    processor overlaps). Each output's sums run in index order, as in :func:`_predict_one`, so
    the results and both caches are bit for bit the same. The activation pass is about a
    third of a prediction, the RFs' predictions the rest (8 inputs, 172 RFs: 1.19x). ``fb``,
    ``fs``: the record layout, one for both outputs."""
    n = dim(nd)
    a_in, a_out, _, _, _ = _hp_bases(n, 2)
    K = ibuf[0, I_NRFS]
    cap = ibuf[0, I_CAP]
    ftr = fb[F_TRUST]
    row0 = fbuf[0]
    row1 = fbuf[1]
    irow0 = ibuf[0]
    irow1 = ibuf[1]
    xn0, act0, ws0 = _scratch(scr[0], n, cap)
    xn1, act1, ws1 = _scratch(scr[1], n, cap)
    ypc0, tag0 = _prediction_cache(scr[0], n, cap)
    ypc1, tag1 = _prediction_cache(scr[1], n, cap)
    for i in range(n):
        v = x[i] / hp[a_in + i]
        xn0[i] = v
        xn1[i] = v
    na, _ = active_distances(row0, fb, fs, K, xn0, nd, True, q_limit(cutoff, kind), act0[0],
                             act0[1], cap, False)  # fmt: skip
    for k in range(K):
        act1[0, k] = act0[0, k]
    ysum0 = 0.0
    wsum0 = 0.0
    ysum1 = 0.0
    wsum1 = 0.0
    for j in range(na):
        k = int(act0[1, j])
        w = kernel_w(act0[0, k], kind)
        if w > cutoff:
            if row0[ftr + k * fs[F_TRUST]] != 0.0:
                yp, _ = rf_predict(row0, fb, fs, k, irow0[I_HEADER + k], xn0, nd, ws0)
                ypc0[k] = yp
                ysum0 += w * yp
                wsum0 += w
            if row1[ftr + k * fs[F_TRUST]] != 0.0:
                yp, _ = rf_predict(row1, fb, fs, k, irow1[I_HEADER + k], xn1, nd, ws1)
                ypc1[k] = yp
                ysum1 += w * yp
                wsum1 += w
    _mark_cached(tag0, K, cutoff)
    _mark_cached(tag1, K, cutoff)
    y[0] = (ysum0 / wsum0) * hp[a_out] if wsum0 > 0.0 else np.nan
    y[1] = (ysum1 / wsum1) * hp[a_out + 1] if wsum1 > 0.0 else np.nan


@njit(cache=True)
def _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, nd):
    """The prediction y (n_out,) at one input x (n,): the arithmetic of :func:`predict_kernel`
    (fill NaN, no confidence) with no allocation (the activations go to the model's scratch,
    where they stay as the prediction cache, ``PC_VALID``, for an update of the same x).
    False, nothing written, if x is not finite."""
    fbuf, ibuf, hp, x, y, scr, _ = _borrow_all(fbuf, ibuf, hp, x, y, scr, scr)
    n = dim(nd)
    n_out = int(hp[HP_N_OUT])
    a_in, a_out, _, _, _ = _hp_bases(n, n_out)
    for i in range(n):
        if not math.isfinite(x[i]):
            return False
    kind = int(hp[HP_KERNEL])
    diag_only = hp[HP_DIAG_ONLY] != 0.0
    if n_out == 2 and diag_only:
        fb = field_bases(n, ibuf[0, I_CAP])
        fs = field_strides(n)
        if _geometry_shared(fbuf, ibuf, scr, n, fb, fs):
            _predict_one_pair(fbuf, ibuf, hp, x, cutoff, y, scr, nd, kind, fb, fs)
            return True
    qlim = q_limit(cutoff, kind)
    for o in range(n_out):
        row = fbuf[o]
        irow = ibuf[o]
        cap = irow[I_CAP]
        K = irow[I_NRFS]
        xn, act, ws = _scratch(scr[o], n, cap)
        for i in range(n):
            xn[i] = x[i] / hp[a_in + i]
        fb = field_bases(n, cap)
        fs = field_strides(n)
        ftr = fb[F_TRUST]
        ypc, tag = _prediction_cache(scr[o], n, cap)
        na, _ = active_distances(row, fb, fs, K, xn, nd, diag_only, qlim, act[0], act[1], cap,
                                 False)  # fmt: skip
        wsum = 0.0
        ysum = 0.0
        for j in range(na):
            k = int(act[1, j])
            w = kernel_w(act[0, k], kind)
            if w > cutoff and row[ftr + k * fs[F_TRUST]] != 0.0:
                yp, _ = rf_predict(row, fb, fs, k, irow[I_HEADER + k], xn, nd, ws)
                ypc[k] = yp
                ysum += w * yp
                wsum += w
        _mark_cached(tag, K, cutoff)
        if wsum > 0.0:
            y[o] = (ysum / wsum) * hp[a_out + o]
        else:
            y[o] = np.nan
    return True


@njit(cache=True)
def predict_one_kernel(fbuf, ibuf, hp, x, cutoff, y, scr):
    """One sample's prediction (see :func:`_predict_one`), n given at run time."""
    return _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, int(hp[HP_N_IN]))


@njit(cache=True)
def update_at_kernel(pa, x, y, out):
    """:func:`update_kernel` on the model whose :func:`buffer_addresses` array is at pa."""
    fbuf, ibuf, hp, scr = _model_at(pa, int(_f8_at(_i8_at(pa)[2])[HP_N_IN]))
    return _update_serial(fbuf, ibuf, hp, x, y, out, scr, int(hp[HP_N_IN]))


@njit(cache=True)
def predict_one_at_kernel(pa, x, cutoff, y):
    """:func:`predict_one_kernel` on the model whose :func:`buffer_addresses` array is at pa."""
    fbuf, ibuf, hp, scr = _model_at(pa, int(_f8_at(_i8_at(pa)[2])[HP_N_IN]))
    return _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, int(hp[HP_N_IN]))


class Specialised:
    """The entry points for one input dimension n, n a compile-time constant.

    Same signatures and results as :func:`update_kernel`, :func:`update_kernel_par`,
    :func:`partial_fit_kernel`, :func:`partial_fit_kernel_par`, :func:`predict_kernel`,
    :func:`predict_kernel_par` and :func:`predict_one_kernel`.
    """

    def __init__(self, n: int) -> None:
        nd = (0,) * n  # a closure constant: numba types it as a tuple of length n

        @njit(cache=True)
        def update(fbuf, ibuf, hp, x, y, out, scr):
            return _update_serial(fbuf, ibuf, hp, x, y, out, scr, nd)

        @njit(cache=True)
        def update_par(fbuf, ibuf, hp, x, y, out, scr):
            return _update_parallel(fbuf, ibuf, hp, x, y, out, scr, nd)

        @njit(cache=True)
        def partial_fit(fbuf, ibuf, hp, X, Y, out, progress, scr):
            _fit_serial(fbuf, ibuf, hp, X, Y, out, progress, scr, nd)

        @njit(cache=True)
        def partial_fit_par(fbuf, ibuf, hp, X, Y, out, progress, scr):
            _fit_parallel(fbuf, ibuf, hp, X, Y, out, progress, scr, nd)

        @njit(cache=True)
        def predict(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf):
            _predict_serial(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf, nd)

        @njit(cache=True)
        def predict_par(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf):
            _predict_parallel(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf, nd)

        @njit(cache=True)
        def predict_one(fbuf, ibuf, hp, x, cutoff, y, scr):
            return _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, nd)

        @njit(cache=True)
        def update_at(pa, x, y, out):
            fbuf, ibuf, hp, scr = _model_at(pa, nd)
            return _update_serial(fbuf, ibuf, hp, x, y, out, scr, nd)

        @njit(cache=True)
        def predict_one_at(pa, x, cutoff, y):
            fbuf, ibuf, hp, scr = _model_at(pa, nd)
            return _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, nd)

        self.n = n
        self.update = update
        self.update_par = update_par
        self.partial_fit = partial_fit
        self.partial_fit_par = partial_fit_par
        self.predict = predict
        self.predict_par = predict_par
        self.predict_one = predict_one
        self.update_at = update_at
        self.predict_one_at = predict_one_at


def compiled_entry(disp, args: tuple):
    """The compiled function of dispatcher ``disp`` for the types of ``args`` (compiled or
    loaded from the cache on first use), callable without the dispatcher's type resolution
    (~0.15 µs of a one-sample call). The caller must pass arguments of exactly those types
    (it is not checked: the model's own buffers and native float64 C-contiguous vectors it
    checked). With NUMBA_DISABLE_JIT=1, ``disp`` itself."""
    if not hasattr(disp, "overloads"):
        return disp
    sig = tuple(typeof(a) for a in args)
    if sig not in disp.overloads:
        disp.compile(sig)
    return disp.overloads[sig].entry_point


@functools.cache
def specialised(n: int) -> Specialised:
    """The entry points specialised for input dimension n (made once per process)."""
    return Specialised(n)


class Generic:
    """The update entry points compiled once for every n (the attributes of Specialised)."""

    n = None
    update = update_kernel
    update_par = update_kernel_par
    partial_fit = partial_fit_kernel
    partial_fit_par = partial_fit_kernel_par
    predict = predict_kernel
    predict_par = predict_kernel_par
    predict_one = predict_one_kernel
    update_at = update_at_kernel
    predict_one_at = predict_one_at_kernel


# Input dimensions up to this get their own compiled update (one compile per n, then cached
# on disk); above it the unrolled loops gain little and the generic version is used.
SPECIALISED_MAX_N = 8


def entry_points(n: int) -> Specialised | type[Generic]:
    """The update entry points a model with n inputs uses."""
    return specialised(n) if n <= SPECIALISED_MAX_N else Generic


@njit(cache=True)
def jacobian_kernel(fbuf, ibuf, hp, x, cutoff, Yout, J):
    """Prediction Yout (n_out,) and Jacobian J = dŷ/dx (n_out, n) at x, in input units.

    ŷ = Σ w_k ŷ_k / W, so dŷ/dx = Σ_k [w_k dŷ_k/dx + (ŷ_k - ŷ) dw_k/dx] / W with
    dw_k/dx = (dw/dq) · 2 D_k (x - c_k) and dŷ_k/dx the slope of the local PLS model
    (back-propagated through the projection chain). NaN where no RF is trustworthy and
    active above the cutoff.
    """
    n = int(hp[HP_N_IN])
    n_out = int(hp[HP_N_OUT])
    a_in, a_out, _, _, _ = _hp_bases(n, n_out)
    kind = int(hp[HP_KERNEL])
    diag_only = hp[HP_DIAG_ONLY] != 0.0
    xn = np.empty(n)
    for i in range(n):
        xn[i] = x[i] / hp[a_in + i]
    z = np.empty(n)
    adj = np.empty(n)
    sg = np.empty(n)
    sdw = np.empty(n)
    for o in range(n_out):
        row = fbuf[o]
        irow = ibuf[o]
        fb = field_bases(n, irow[I_CAP])
        fs = field_strides(n)
        K = irow[I_NRFS]
        wsum = 0.0
        ysum = 0.0
        for i in range(n):
            sg[i] = 0.0  # Σ w dŷ_k/dx + ŷ_k dw_k/dx
            sdw[i] = 0.0  # Σ dw_k/dx
        for k in range(K):
            q = rf_distance(row, fb, fs, k, xn, n, diag_only)
            w, dwdq, _ = kernel_weight(q, kind)
            if not (w > cutoff and row[fb[F_TRUST] + k * fs[F_TRUST]] != 0.0):
                continue
            R = irow[I_HEADER + k]
            bU = fb[F_U] + k * fs[F_U]
            bP = fb[F_P] + k * fs[F_P]
            bb = fb[F_BETA] + k * fs[F_BETA]
            for i in range(n):
                z[i] = xn[i] - row[fb[F_MX] + k * fs[F_MX] + i]
            Reff = R if row[fb[F_ND] + k * fs[F_ND] + R - 1] > 2.0 * n else R - 1
            yp = row[fb[F_BETA0] + k * fs[F_BETA0]]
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
            for r in range(Reff - 1, -1, -1):
                pv = 0.0
                for i in range(n):
                    pv += row[bP + r * n + i] * adj[i]
                sbar = row[bb + r] - pv
                for i in range(n):
                    adj[i] += sbar * row[bU + r * n + i]
            bD = fb[F_D] + k * fs[F_D]
            bc = fb[F_C] + k * fs[F_C]
            for i in range(n):
                if diag_only:
                    mi = row[fb[F_MG] + k * fs[F_MG] + i]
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
            Yout[o] = np.nan
            for i in range(n):
                J[o, i] = np.nan


@njit(PREDICT_SIGNATURE, cache=True)
def predict_entry(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf):
    """:func:`predict_kernel` with an explicit signature, for other files' kernels to call as a
    first-class function (see ``UPDATE_SIGNATURE``)."""
    predict_kernel(fbuf, ibuf, hp, X, cutoff, fill, Y, CONF, MAXW, want_conf)


# The input dimensions of the arm's inverse models (q_d, q̇_d, q̈_d and the force F: 8; without
# F: 6), for which the loop's entries below run code with n a compile-time constant (the
# protocol's learning ~20% faster); other n run the generic code. The entries branch on n read
# from hp inside one function: closures specialised per n under one explicit signature were
# mixed up by numba between models of two input dimensions in one process (a fresh clone's
# suite: the 8-input reproduction ran the 6-input ablation's code).
_N8 = (0, 0, 0, 0, 0, 0, 0, 0)
_N6 = (0, 0, 0, 0, 0, 0)


@njit(PREDICT_ONE_SIGNATURE, cache=True)
def predict_one_entry(fbuf, ibuf, hp, x, cutoff, y, scr):
    """``predict_one(fbuf, ibuf, hp, x, cutoff, y, scr) -> ok``: one sample's prediction as
    :func:`predict_kernel` computes it (NaN where no RF is active; False and nothing written
    for a non-finite x) without allocating, compiled with ``PREDICT_ONE_SIGNATURE`` for other
    files' kernels to call as a first-class function. It uses the model's scratch, as an
    update does: not for two calls at once on one model. One function for every n_in (see
    ``_N8``)."""
    n = int(hp[HP_N_IN])
    if n == 8:
        return _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, _N8)
    if n == 6:
        return _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, _N6)
    return _predict_one(fbuf, ibuf, hp, x, cutoff, y, scr, n)


@njit(UPDATE_SIGNATURE, cache=True)
def update_entry(fbuf, ibuf, hp, x, y, out, scr):
    """:func:`update_kernel` with ``UPDATE_SIGNATURE``, for other files' kernels to call as a
    first-class function. One function for every n_in (see ``_N8``)."""
    n = int(hp[HP_N_IN])
    if n == 8:
        return _update_serial(fbuf, ibuf, hp, x, y, out, scr, _N8)
    if n == 6:
        return _update_serial(fbuf, ibuf, hp, x, y, out, scr, _N6)
    return _update_serial(fbuf, ibuf, hp, x, y, out, scr, n)
