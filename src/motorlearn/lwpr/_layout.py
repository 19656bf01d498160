"""Memory layout of the LWPR state: a few flat buffers with field offsets.

All receptive fields (RFs) of all sub-models live in three arrays, so one update is one
compiled call with a handful of array arguments:

``fbuf`` float64 (n_out, row_length(n, cap))
    Per output one row. The fields read by the activation pass over *all* RFs (centre c,
    diag(M), M) are stored as structure of arrays: each a contiguous (cap, size) block,
    so that pass streams through contiguous memory (O(n) per RF with diag_only). All
    other fields of an RF form one contiguous record (array of structures), so updating
    an active RF touches a few adjacent cache lines instead of one page per field. Element
    t of field f of RF k is at ``field_bases(n, cap)[f] + k * field_strides(n)[f] + t``.
    After the fields, a transposed copy of c and diag(M) (``mirror_base``), kept equal to
    them by every kernel that writes either, for the vectorised activation pass.
``ibuf`` int64 (n_out, I_HEADER + cap)
    Header per output (n_rfs, n_pruned, n_data, cap) followed by the number of PLS
    projections of each RF.
``hp`` float64 (HP_BASE + n_out + n + 3 n²)
    Hyper-parameters, then norm_in (n), norm_out (n_out), init_D, init_M, init_alpha (n×n).

Capacity grows by doubling (amortised O(1) per RF); the canonical form used for
``state_bytes`` and files is independent of the capacity and of this in-memory layout:
per field the (n_rfs, size) block, fields in index order (``rf_offsets``).

Field meanings (n = n_in, R = number of projections ≤ n; per RF):

====== ======= =================================================================
index  shape   meaning (all in normalised input/output units)
====== ======= =================================================================
F_C    (n)     centre c
F_MX   (n)     weighted mean of the inputs x̄
F_MG   (n)     diagonal of M (copy, makes the diag_only activation one short pass)
F_M    (n,n)   upper-triangular Cholesky factor M of the distance metric, D = MᵀM
F_D    (n,n)   distance metric D
F_ALPHA(n,n)   learning rates of M
F_B    (n,n)   meta learning: b = ln α
F_HM   (n,n)   meta learning: memory term h
F_U    (n,n)   PLS projection directions, row r = u_r (unit norm)
F_P    (n,n)   PLS input regression (reduction) vectors, row r = p_r
F_SXY  (n,n)   Σ λ w z_r · target_r (unnormalised u_r)
F_SSX  (n,n)   Σ λ w s_r z_r
F_BETA (n)     regression coefficient per projection β_r
F_SS2  (n)     Σ λ w s_r²
F_SSY  (n)     Σ λ w s_r target_r
F_H    (n)     memory trace H of the leave-one-out gradient
F_RR   (n)     memory trace r of the leave-one-out gradient
F_SW   (n)     Σ λ w per projection
F_SECV (n)     Σ λ w e_cv,r² per projection
F_ND   (n)     discounted data count per projection
F_LAM  (n)     forgetting factor per projection
F_S    (n)     last projections s (after the update)
F_BETA0 (1)    offset β₀ (weighted mean of y)
F_SE2  (1)     Σ λ w e² (error after the update)
F_SSP  (1)     Σ λ w² Σ_r s_r²/SS_r (degrees of freedom for the confidence bound)
F_TRUST (1)    1.0 once the RF has seen more than 2·n samples
F_SECVC (1)    Σ λ w e_cv² of the prediction actually used (confidence bound)
F_SWC  (1)     Σ λ w (confidence bound)
F_SSPC (1)     Σ λ w² Σ_r s_r²/SS_r over the projections used (confidence bound)
====== ======= =================================================================

The last three are this library's: the reference computes the confidence bound from
sum_e_cv2 and SSp, which start accumulating only after ~0.1/(1-λ) samples and are reset
when a projection is added, so a young RF claims zero error variance (an over-confident
bound). These accumulate from the first sample and are never reset.
Rows r ≥ R of the per-projection fields are unused.
"""

from __future__ import annotations

import numpy as np

F_C, F_MX, F_MG, F_M, F_D, F_ALPHA, F_B, F_HM, F_U, F_P, F_SXY, F_SSX = range(12)
F_BETA, F_SS2, F_SSY, F_H, F_RR, F_SW, F_SECV, F_ND, F_LAM, F_S = range(12, 22)
F_BETA0, F_SE2, F_SSP, F_TRUST, F_SECVC, F_SWC, F_SSPC = range(22, 29)
N_FIELDS = 29

# the kind of each field: 1 = (n,), 2 = (n, n), 0 = scalar
FIELD_KINDS = (1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0)
FIELD_NAMES = (
    "c", "mean_x", "m_diag", "M", "D", "alpha", "b", "h", "U", "P", "SXresYres", "SSXres",
    "beta", "SSs2", "SSYres", "H", "r", "sum_w", "sum_e_cv2", "n_data", "lambda", "s",
    "beta0", "sum_e2", "SSp", "trustworthy", "sum_e_cv2_conf", "sum_w_conf", "SSp_conf",
)  # fmt: skip

# ibuf header
I_NRFS, I_NPRUNED, I_NDATA, I_CAP = 0, 1, 2, 3
I_HEADER = 4

# hp layout
HP_W_GEN = 0
HP_W_PRUNE = 1
HP_PENALTY = 2
HP_INIT_LAMBDA = 3
HP_FINAL_LAMBDA = 4
HP_TAU_LAMBDA = 5
HP_INIT_S2 = 6
HP_ADD_THRESHOLD = 7
HP_META_RATE = 8
HP_META = 9
HP_UPDATE_D = 10
HP_DIAG_ONLY = 11
HP_KERNEL = 12
HP_N_IN = 13
HP_N_OUT = 14
HP_UPDATE_CUTOFF = 15
HP_COLLAPSE_RATIO = 16
# 0: this library's rules, 1: the reference library's (lwpr 1.2.6) rules, bit for bit
HP_RULES = 17
# robust update: residual threshold in units of the RF's own error scale (0 = off)
HP_ROBUST = 18
# forgetting by activation: discount by λ^w instead of λ (0 = the reference's)
HP_FORGET_BY_ACTIVATION = 19
HP_BASE = 20

RULES = {"motorlearn": 0, "reference": 1}
RULES_NAMES = {0: "motorlearn", 1: "reference"}

KERNEL_GAUSSIAN = 0
KERNEL_BISQUARE = 1


def rf_offsets(n: int) -> np.ndarray:
    """Cumulative field sizes per RF (field f has size offs[f+1] - offs[f]); the last entry
    is the number of doubles per RF. Defines the canonical (file) order of the fields."""
    offs = np.zeros(N_FIELDS + 1, dtype=np.int64)
    n2 = n * n
    for f in range(N_FIELDS):
        kind = FIELD_KINDS[f]
        size = 1 if kind == 0 else (n if kind == 1 else n2)
        offs[f + 1] = offs[f] + size
    return offs


def hp_size(n_in: int, n_out: int) -> int:
    """Length of the hyper-parameter array."""
    return HP_BASE + n_in + n_out + 3 * n_in * n_in


def hp_slices(n_in: int, n_out: int) -> dict[str, slice]:
    """Slices of the array-valued entries of ``hp``."""
    a = HP_BASE
    n2 = n_in * n_in
    return {
        "norm_in": slice(a, a + n_in),
        "norm_out": slice(a + n_in, a + n_in + n_out),
        "init_D": slice(a + n_in + n_out, a + n_in + n_out + n2),
        "init_M": slice(a + n_in + n_out + n2, a + n_in + n_out + 2 * n2),
        "init_alpha": slice(a + n_in + n_out + 2 * n2, a + n_in + n_out + 3 * n2),
    }


# Fields read by the activation pass over all RFs: stored as structure of arrays (each a
# contiguous (cap, size) block). All other fields of an RF form one contiguous record, so the
# update of an active RF touches a few adjacent cache lines instead of one per field.
SOA_FIELDS = (F_C, F_MG, F_M)
# With diag_only, α, b and h hold only their diagonal, packed into the first n slots
# (element (i, i) at position i, the rest 0), and M = diag(m_diag), D = diag(m_diag²) are
# kept only in m_diag (their own storage stays 0): an RF update touches one cache line per
# metric field instead of n.
PACKED_DIAG_FIELDS = (F_M, F_D, F_ALPHA, F_B, F_HM)


def rec_size(n: int) -> int:
    """Doubles per RF record (all fields except SOA_FIELDS)."""
    return 11 * n + 8 * n * n + 7


def mirror_base(n: int, cap: int) -> int:
    """Start in one fbuf row of the transposed copy of every RF's centre c and m_diag that
    follows the fields: c[k, i] at ``base + i·cap + k``, m_diag[k, i] at
    ``base + (n + i)·cap + k`` (k < cap). Not a field (not in files or ``state_bytes``): the
    kernels keep it equal to F_C and F_MG of RFs k < n_rfs (:func:`row_length`)."""
    return cap * (13 * n + 9 * n * n + 7)


def row_length(n: int, cap: int) -> int:
    """Doubles in one fbuf row of capacity cap: the fields (``rf_offsets(n)[-1]`` per RF) and
    the transposed copy of c and m_diag (2·n per RF, :func:`mirror_base`), which makes the
    activation pass of a diag_only prediction a loop over RFs per input, which the compiler
    vectorises (``benchmarks/reproduce_bench.py`` times the one-sample prediction)."""
    return cap * (15 * n + 9 * n * n + 7)


def field_bases(n: int, cap: int) -> tuple:
    """Start index in one fbuf row of field f of RF 0; with :func:`field_strides`, element
    t of field f of RF k is at ``bases[f] + k * strides[f] + t`` (t in row-major order for
    (n, n) fields). A tuple of ints, so kernels pass it without reference counting."""
    n2 = n * n
    r0 = cap * (2 * n + n2)
    v0 = r0 + n + 8 * n2
    s0 = r0 + 11 * n + 8 * n2
    return (
        0, r0, cap * n, 2 * cap * n,
        r0 + n, r0 + n + n2, r0 + n + 2 * n2, r0 + n + 3 * n2, r0 + n + 4 * n2,
        r0 + n + 5 * n2, r0 + n + 6 * n2, r0 + n + 7 * n2,
        v0, v0 + n, v0 + 2 * n, v0 + 3 * n, v0 + 4 * n, v0 + 5 * n, v0 + 6 * n, v0 + 7 * n,
        v0 + 8 * n, v0 + 9 * n,
        s0, s0 + 1, s0 + 2, s0 + 3, s0 + 4, s0 + 5, s0 + 6,
    )  # fmt: skip


def field_strides(n: int) -> tuple:
    """Distance between the same field of consecutive RFs (see :func:`field_bases`)."""
    r = 11 * n + 8 * n * n + 7
    n2 = n * n
    return (
        n, r, n, n2, r, r, r, r, r, r, r, r,
        r, r, r, r, r, r, r, r, r, r,
        r, r, r, r, r, r, r,
    )  # fmt: skip


def field_view(row: np.ndarray, f: int, n: int, cap: int) -> np.ndarray:
    """(cap, size_f) view of field f in one fbuf row (strided for record fields)."""
    kind = FIELD_KINDS[f]
    size = 1 if kind == 0 else (n if kind == 1 else n * n)
    base = int(field_bases(n, cap)[f])
    stride = int(field_strides(n)[f])
    if f in SOA_FIELDS:
        return row[base : base + cap * size].reshape(cap, size)
    r0 = cap * (2 * n + n * n)
    off = base - r0
    rec = row[r0 : r0 + cap * stride].reshape(cap, stride)
    return rec[:, off : off + size]
