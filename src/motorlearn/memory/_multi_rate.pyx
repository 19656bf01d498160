"""The kernel of the linear state-space models (:mod:`motorlearn.memory.state_space`): k
parallel states sharing one error, over n trials."""

import numpy as np


cdef void _multi_rate(const double[:] A, const double[:] B, double[::1] x,
                      const double[:] f, const unsigned char[::1] channel,
                      double[:, :] out_states, double[:] out_error,
                      double[::1] out) noexcept nogil:
    cdef Py_ssize_t k = A.shape[0]
    cdef Py_ssize_t n = f.shape[0]
    cdef Py_ssize_t i, j
    cdef double y, e
    for i in range(n):
        y = 0.0
        for j in range(k):
            out_states[i, j] = x[j]
            y += x[j]
        out[i] = y
        e = 0.0 if channel[i] else f[i] - y
        out_error[i] = e
        for j in range(k):
            x[j] = A[j] * x[j] + B[j] * e


def multi_rate_kernel(A, B, x0, f, channel, out_states, out_error):
    """Run k parallel states over n trials; returns the motor output (n,) before each trial.

    A, B (k,) retention and learning rates; x0 (k,) initial states; f (n,) perturbation;
    channel (n,) bool; out_states (n, k) the states before each trial; out_error (n,) e_n.
    """
    cdef double[::1] x = np.array(x0, dtype=np.float64)
    cdef const double[:] fv = np.asarray(f, dtype=np.float64)
    cdef const unsigned char[::1] ch = np.ascontiguousarray(channel, dtype=bool).view(np.uint8)
    cdef double[:, :] st = out_states
    cdef double[:] er = out_error
    if (A.shape[0] != B.shape[0] or x.shape[0] < A.shape[0] or ch.shape[0] < fv.shape[0]
            or st.shape[0] < fv.shape[0] or (fv.shape[0] > 0 and st.shape[1] < A.shape[0])
            or er.shape[0] < fv.shape[0]):
        raise ValueError("multi_rate_kernel: inconsistent shapes")
    out = np.empty(fv.shape[0])
    _multi_rate(np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64), x, fv, ch,
                st, er, out)
    return out
