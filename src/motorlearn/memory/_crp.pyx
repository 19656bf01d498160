"""The Chinese-restaurant table counts of COIN (:func:`motorlearn.memory._coin_kernels.
crp_table_counts`): the one loop of the model that does not vectorise."""

from libc.stdint cimport int64_t

import numpy as np


cdef void _crp(const double[:, :, ::1] alpha, const int64_t[:, :, ::1] counts,
               const double[::1] u, int64_t[:, :, ::1] out) noexcept nogil:
    cdef Py_ssize_t i, j, k, pos = 0
    cdef int64_t n, m, l
    cdef double a
    for i in range(counts.shape[0]):
        for j in range(counts.shape[1]):
            for k in range(counts.shape[2]):
                n = counts[i, j, k]
                if n > 0:
                    a = alpha[i, j, k]
                    m = 1
                    for l in range(1, n):
                        if u[pos] * (a + l) < a:
                            m += 1
                        pos += 1
                    out[i, j, k] = m


def _crp_table_counts(alpha, counts, u):
    """Table counts (A, B, C) int64 after ``counts`` customers with concentrations ``alpha``
    (both (A, B, C), C-contiguous), consuming the uniforms ``u`` in order (one per customer
    after the first)."""
    cdef const double[:, :, ::1] av = alpha
    cdef const int64_t[:, :, ::1] cv = counts
    cdef const double[::1] uv = np.ascontiguousarray(u, dtype=np.float64)
    if np.shape(alpha) != np.shape(counts):
        raise ValueError(f"alpha and counts must have one shape, got {alpha.shape} and "
                         f"{counts.shape}")
    need = int(np.maximum(np.asarray(counts) - 1, 0).sum())
    if uv.shape[0] < need:
        raise ValueError(f"u: expected at least {need} uniforms, got {uv.shape[0]}")
    out = np.zeros(np.shape(counts), dtype=np.int64)
    cdef int64_t[:, :, ::1] ov = out
    _crp(av, cv, uv, ov)
    return out
