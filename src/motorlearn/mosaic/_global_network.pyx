"""Kernels of the global network (:mod:`motorlearn.mosaic.global_network`): the two-hidden-layer
perceptron's forward pass, its minibatch Adam step, and the learner's two functions of the C
contract (``motorlearn/learning/contract.h``).

The minibatch gradients' matrix products are BLAS calls (dgemm, or dgemv/ddot where a factor
is a vector), made through SciPy's BLAS (``scipy.linalg.cython_blas``, found on first use),
with the operands in the order and layout of a row-major product ``out = x @ y``:
column-major ``dgemm('n', 'n', n, m, k, 1, y, n, x, k, 0, out, n)``.
"""

from cpython.pycapsule cimport PyCapsule_GetName, PyCapsule_GetPointer
from libc.math cimport pow, sqrt, tanh
from libc.stdint cimport int64_t

import numpy as np

from motorlearn.learning.compiled import CompiledLearner

from motorlearn.learning.contract cimport ML_LEARN_GROW, ML_OK

ctypedef void (*dgemm_t)(char *transa, char *transb, int *m, int *n, int *k, double *alpha,
                         double *a, int *lda, double *b, int *ldb, double *beta, double *c,
                         int *ldc) noexcept nogil
ctypedef void (*dgemv_t)(char *trans, int *m, int *n, double *alpha, double *a, int *lda,
                         double *x, int *incx, double *beta, double *y,
                         int *incy) noexcept nogil
ctypedef double (*ddot_t)(int *n, double *dx, int *incx, double *dy, int *incy) noexcept nogil

cdef dgemm_t _dgemm = NULL
cdef dgemv_t _dgemv = NULL
cdef ddot_t _ddot = NULL


cdef void *_blas(str name) except NULL:
    import scipy.linalg.cython_blas as cython_blas

    cap = cython_blas.__pyx_capi__[name]
    return PyCapsule_GetPointer(cap, PyCapsule_GetName(cap))


cdef int _load_blas() except -1:
    """SciPy's BLAS functions, found on first use (importing SciPy's linalg takes a while)."""
    global _dgemm, _dgemv, _ddot
    if _dgemm == NULL:
        _dgemv = <dgemv_t>_blas("dgemv")
        _ddot = <ddot_t>_blas("ddot")
        _dgemm = <dgemm_t>_blas("dgemm")
    return 0

# the integer state (the layout of ``GlobalNetworkInverseModel._ipar``, declared here once:
# cpdef, so that global_network.py imports the same values)
cpdef enum:
    G_N_BUF = 0
    G_HEAD = 1
    G_SINCE = 2
    G_N_UPDATES = 3
    G_ACT = 4
    G_BUFFER_SIZE = 5
    G_UPDATE_EVERY = 6
    G_BATCH = 7
    G_QUEUE_POS = 8
    G_QUEUE_LEN = 9
    N_G = 10


cdef struct Net:
    # the parameters, scikit-learn's layout: w1 (n_in, h1), b1 (h1,), w2 (h1, h2), b2 (h2,),
    # w3 (h2, n_out), b3 (n_out,); Adam's moments m, v over all of them in that order
    double *w1
    double *b1
    double *w2
    double *b2
    double *w3
    double *b3
    double *m
    double *v
    Py_ssize_t n_in
    Py_ssize_t h1n
    Py_ssize_t h2n
    Py_ssize_t no
    # scratch of a minibatch of up to ``rows`` samples: activations a1 (rows, h1), a2, output
    # deltas d3 (rows, n_out), hidden deltas d2, d1, the transposed factors z (n_in, rows),
    # a1ᵀ, a2ᵀ, the gradients (like the parameters), one sample's hidden layers h1, h2
    Py_ssize_t rows
    double *a1
    double *a2
    double *d3
    double *d2
    double *d1
    double *zt
    double *a1t
    double *a2t
    double *g_w1
    double *g_b1
    double *g_w2
    double *g_b2
    double *g_w3
    double *g_b3
    double *h1
    double *h2


cdef inline double _act(double s, long activation) noexcept nogil:
    # tanh (0) or ReLU (1): max(s, 0.0) as Python's max picks (0.0 only when 0.0 > s)
    if activation == 0:
        return tanh(s)
    return 0.0 if 0.0 > s else s


cdef inline double _dact(double a, long activation) noexcept nogil:
    """Derivative of the activation expressed through its output a."""
    if activation == 0:
        return 1.0 - a * a
    return 1.0 if a > 0.0 else 0.0


cdef double _int_power(double a, int64_t b) noexcept nogil:
    """a ** b for an integer b by repeated squaring (as a compiled float ** int is evaluated),
    C's pow beyond 2**16."""
    cdef double r = 1.0
    cdef bint invert = b < 0
    cdef int64_t e = -b if invert else b
    if e > 0x10000:
        return pow(a, <double>b)
    while e != 0:
        if e & 1:
            r *= a
        e >>= 1
        a *= a
    if invert:
        return 1.0 / r
    return r


cdef void _matmul(double *x, Py_ssize_t m, Py_ssize_t k, double *y, Py_ssize_t n,
                  double *out) noexcept nogil:
    """out (m, n) = x (m, k) @ y (k, n), all row-major, through BLAS: dot for (1, k)(k, 1),
    gemv where one factor is a vector, else gemm."""
    cdef int im = <int>m, ik = <int>k, i_n = <int>n, one = 1
    cdef double alpha = 1.0, beta = 0.0
    cdef char nt = b'n', tr = b't'
    cdef Py_ssize_t i
    if k == 0 or m == 0 or n == 0:
        for i in range(m * n):
            out[i] = 0.0
    elif n == 1 and m == 1:
        out[0] = _ddot(&ik, x, &one, y, &one)
    elif n == 1:
        _dgemv(&tr, &ik, &im, &alpha, x, &ik, y, &one, &beta, out, &one)
    elif m == 1:
        _dgemv(&nt, &i_n, &ik, &alpha, y, &i_n, x, &one, &beta, out, &one)
    else:
        _dgemm(&nt, &nt, &i_n, &im, &ik, &alpha, y, &i_n, x, &ik, &beta, out, &i_n)


cdef void _forward(Net *net, const double *z, long activation, double *out) noexcept nogil:
    """out = W3ᵀ g(W2ᵀ g(W1ᵀ z + b1) + b2) + b3 for one normalised input z."""
    cdef Py_ssize_t i, j
    cdef double s
    for j in range(net.h1n):
        s = net.b1[j]
        for i in range(net.n_in):
            s += z[i] * net.w1[i * net.h1n + j]
        net.h1[j] = _act(s, activation)
    for j in range(net.h2n):
        s = net.b2[j]
        for i in range(net.h1n):
            s += net.h1[i] * net.w2[i * net.h2n + j]
        net.h2[j] = _act(s, activation)
    for j in range(net.no):
        s = net.b3[j]
        for i in range(net.h2n):
            s += net.h2[i] * net.w3[i * net.no + j]
        out[j] = s


cdef void _adam(double *p, const double *g, double *m1, double *m2, Py_ssize_t n,
                double lr_t) noexcept nogil:
    cdef Py_ssize_t i
    for i in range(n):
        m1[i] = 0.9 * m1[i] + 0.1 * g[i]
        m2[i] = 0.999 * m2[i] + 0.001 * g[i] * g[i]
        p[i] -= lr_t * m1[i] / (sqrt(m2[i]) + 1e-8)


cdef void _weight_gradient(double *xt, Py_ssize_t rows, Py_ssize_t cols, Py_ssize_t nb,
                           double *delta, const double *w, double alpha,
                           double *g) noexcept nogil:
    """g (rows, cols) = (xᵀ δ + α W) / B."""
    cdef Py_ssize_t i
    _matmul(xt, rows, nb, delta, cols, g)
    for i in range(rows * cols):
        g[i] = (g[i] + alpha * w[i]) / nb


cdef void _bias_gradient(const double *delta, Py_ssize_t nb, Py_ssize_t cols,
                         double *g) noexcept nogil:
    """g (cols,) = Σ_n δ[n] / B (summed over the samples in order)."""
    cdef Py_ssize_t n, j
    for j in range(cols):
        g[j] = 0.0
    for n in range(nb):
        for j in range(cols):
            g[j] += delta[n * cols + j]
    for j in range(cols):
        g[j] = g[j] / nb


cdef void _adam_step(Net *net, const double *z, const double *y, Py_ssize_t nb, int64_t t,
                     double lr, double alpha, long activation) noexcept nogil:
    """One Adam step on the minibatch (z (B, n_in), y (B, n_out)), scikit-learn's
    ``MLPRegressor`` update (see :func:`mlp2_adam_step`); B ≤ net.rows."""
    cdef Py_ssize_t n_in = net.n_in, h1n = net.h1n, h2n = net.h2n, no = net.no
    cdef Py_ssize_t n, i, j, o
    cdef double s, a, lr_t
    for n in range(nb):
        for j in range(h1n):
            s = net.b1[j]
            for i in range(n_in):
                s += z[n * n_in + i] * net.w1[i * h1n + j]
            net.a1[n * h1n + j] = _act(s, activation)
        for j in range(h2n):
            s = net.b2[j]
            for i in range(h1n):
                s += net.a1[n * h1n + i] * net.w2[i * h2n + j]
            net.a2[n * h2n + j] = _act(s, activation)
        for j in range(no):
            s = net.b3[j]
            for i in range(h2n):
                s += net.a2[n * h2n + i] * net.w3[i * no + j]
            net.d3[n * no + j] = s - y[n * no + j]
    for n in range(nb):
        for i in range(h2n):
            s = 0.0
            for j in range(no):
                s += net.d3[n * no + j] * net.w3[i * no + j]
            a = net.a2[n * h2n + i]
            net.d2[n * h2n + i] = s * _dact(a, activation)
        for i in range(h1n):
            s = 0.0
            for j in range(h2n):
                s += net.d2[n * h2n + j] * net.w2[i * h2n + j]
            a = net.a1[n * h1n + i]
            net.d1[n * h1n + i] = s * _dact(a, activation)
    for n in range(nb):  # the transposed factors, row-major
        for i in range(n_in):
            net.zt[i * nb + n] = z[n * n_in + i]
        for i in range(h1n):
            net.a1t[i * nb + n] = net.a1[n * h1n + i]
        for i in range(h2n):
            net.a2t[i * nb + n] = net.a2[n * h2n + i]
    _weight_gradient(net.zt, n_in, h1n, nb, net.d1, net.w1, alpha, net.g_w1)
    _bias_gradient(net.d1, nb, h1n, net.g_b1)
    _weight_gradient(net.a1t, h1n, h2n, nb, net.d2, net.w2, alpha, net.g_w2)
    _bias_gradient(net.d2, nb, h2n, net.g_b2)
    _weight_gradient(net.a2t, h2n, no, nb, net.d3, net.w3, alpha, net.g_w3)
    _bias_gradient(net.d3, nb, no, net.g_b3)
    lr_t = lr * sqrt(1.0 - _int_power(0.999, t)) / (1.0 - _int_power(0.9, t))
    o = 0
    _adam(net.w1, net.g_w1, net.m + o, net.v + o, n_in * h1n, lr_t)
    o += n_in * h1n
    _adam(net.b1, net.g_b1, net.m + o, net.v + o, h1n, lr_t)
    o += h1n
    _adam(net.w2, net.g_w2, net.m + o, net.v + o, h1n * h2n, lr_t)
    o += h1n * h2n
    _adam(net.b2, net.g_b2, net.m + o, net.v + o, h2n, lr_t)
    o += h2n
    _adam(net.w3, net.g_w3, net.m + o, net.v + o, h2n * no, lr_t)
    o += h2n * no
    _adam(net.b3, net.g_b3, net.m + o, net.v + o, no, lr_t)


cdef class _NetArrays:
    """The arrays behind a :c:type:`Net`: the parameters (owned by the model) and scratch."""

    cdef Net net
    cdef readonly tuple arrays
    cdef list _scratch

    def __init__(self, w1, b1, w2, b2, w3, b3, m, v, Py_ssize_t rows):
        _load_blas()
        cdef double[:, ::1] w1v = w1, w2v = w2, w3v = w3
        cdef double[::1] b1v = b1, b2v = b2, b3v = b3, mv = m, vv = v
        cdef Py_ssize_t n_in = w1v.shape[0], h1n = w1v.shape[1], h2n = w2v.shape[1]
        cdef Py_ssize_t no = w3v.shape[1]
        if (w2v.shape[0] != h1n or w3v.shape[0] != h2n or b1v.shape[0] != h1n
                or b2v.shape[0] != h2n or b3v.shape[0] != no):
            raise ValueError("the network's weights and biases do not fit together")
        n_par = n_in * h1n + h1n + h1n * h2n + h2n + h2n * no + no
        if mv.shape[0] != n_par or vv.shape[0] != n_par:
            raise ValueError(f"Adam moments: expected {n_par} values, got {mv.shape[0]}")
        self.arrays = (w1, b1, w2, b2, w3, b3, m, v)
        self.net.w1 = &w1v[0, 0]
        self.net.b1 = &b1v[0]
        self.net.w2 = &w2v[0, 0]
        self.net.b2 = &b2v[0]
        self.net.w3 = &w3v[0, 0]
        self.net.b3 = &b3v[0]
        self.net.m = &mv[0]
        self.net.v = &vv[0]
        self.net.n_in, self.net.h1n, self.net.h2n, self.net.no = n_in, h1n, h2n, no
        self.net.rows = rows
        self._scratch = []
        self.net.a1 = self._new(rows * h1n)
        self.net.a2 = self._new(rows * h2n)
        self.net.d3 = self._new(rows * no)
        self.net.d2 = self._new(rows * h2n)
        self.net.d1 = self._new(rows * h1n)
        self.net.zt = self._new(rows * n_in)
        self.net.a1t = self._new(rows * h1n)
        self.net.a2t = self._new(rows * h2n)
        self.net.g_w1 = self._new(n_in * h1n)
        self.net.g_b1 = self._new(h1n)
        self.net.g_w2 = self._new(h1n * h2n)
        self.net.g_b2 = self._new(h2n)
        self.net.g_w3 = self._new(h2n * no)
        self.net.g_b3 = self._new(no)
        self.net.h1 = self._new(h1n)
        self.net.h2 = self._new(h2n)

    cdef double *_new(self, Py_ssize_t n) except NULL:
        cdef double[::1] a = np.zeros(max(n, 1))
        self._scratch.append(a)
        return &a[0]


def mlp2_forward(z, w1, b1, w2, b2, w3, b3, long activation, out):
    """Two-hidden-layer perceptron: out = W3ᵀ g(W2ᵀ g(W1ᵀ z + b1) + b2) + b3, g = tanh (0) or
    ReLU (1), scikit-learn's weight layout (n_in, n_out)."""
    n_par = _n_par(w1, b1, w2, b2, w3, b3)
    cdef _NetArrays a = _NetArrays(w1, b1, w2, b2, w3, b3, np.zeros(n_par), np.zeros(n_par), 0)
    cdef const double[::1] zv = np.ascontiguousarray(z, dtype=np.float64)
    cdef double[::1] ov = out
    if zv.shape[0] != a.net.n_in or ov.shape[0] != a.net.no:
        raise ValueError("mlp2_forward: z or out does not fit the weights")
    _forward(&a.net, &zv[0], activation, &ov[0])


def _n_par(w1, b1, w2, b2, w3, b3):
    return w1.size + b1.size + w2.size + b2.size + w3.size + b3.size


def mlp2_adam_step(z, y, w1, b1, w2, b2, w3, b3, m, v, int64_t t, double lr, double alpha,
                   long activation):
    """One Adam step on the minibatch (z (B, 8), y (B, 2)), scikit-learn's ``MLPRegressor``
    update: output deltas ŷ − y, gradients (aᵀδ + α W) / B (L2 on the weights only).
    Parameters are updated in place; ``m`` and ``v`` (P,) hold the first and second Adam
    moments of all P parameters in the order W1, b1, W2, b2, W3, b3 (row-major); t is the
    1-based step count. β1 = 0.9, β2 = 0.999, ε = 1e-8 (Kingma & Ba 2015)."""
    cdef const double[:, ::1] zv = np.ascontiguousarray(z, dtype=np.float64)
    cdef const double[:, ::1] yv = np.ascontiguousarray(y, dtype=np.float64)
    cdef Py_ssize_t nb = zv.shape[0]
    cdef _NetArrays a = _NetArrays(w1, b1, w2, b2, w3, b3, m, v, nb)
    if zv.shape[1] != a.net.n_in or yv.shape[0] != nb or yv.shape[1] != a.net.no or nb < 1:
        raise ValueError("mlp2_adam_step: z or y does not fit the weights")
    _adam_step(&a.net, &zv[0, 0], &yv[0, 0], nb, t, lr, alpha, activation)


# ------------------------------------------------------------------------- compiled learner
cdef struct NetworkState:
    Net *net
    double *zbuf       # FIFO of normalised inputs (buffer_size, n_in)
    double *ybuf       # ... and targets (buffer_size, n_out)
    int64_t *queue     # minibatch indices of the next Adam steps (DRAWS_AHEAD, batch_size)
    double *zb         # the minibatch (batch_size, n_in)
    double *yb         # (batch_size, n_out)
    double *in_mid     # input normalisation: mid (n_in,) and half-range (n_in,)
    double *in_half
    double *out_mid    # output normalisation (n_out,)
    double *out_half
    double *z          # one normalised input (n_in,)
    double *y          # one normalised output (n_out,)
    double *fpar       # (learning_rate, l2)
    int64_t *ipar      # the integer state (G_*)


cdef bint _needs_draws(const int64_t *ipar) noexcept nogil:
    """True when the next learning step makes an Adam step and the index queue is empty."""
    cdef int64_t n_buf = ipar[G_N_BUF] + 1
    if ipar[G_BUFFER_SIZE] < n_buf:
        n_buf = ipar[G_BUFFER_SIZE]
    cdef bint due = ipar[G_SINCE] + 1 >= ipar[G_UPDATE_EVERY] and n_buf >= ipar[G_BATCH]
    return due and ipar[G_QUEUE_POS] >= ipar[G_QUEUE_LEN]


cdef int _network_feedforward(void *state, const double *step, double *out,
                              double *diag) noexcept nogil:
    """τ̂_FF(t) [N·m] for a step of the contract: the network on the normalised input (0
    before the first Adam step: the untrained network contributes no torque)."""
    cdef NetworkState *s = <NetworkState *>state
    cdef Py_ssize_t i, j
    for i in range(s.net.n_in):
        s.z[i] = (step[i] - s.in_mid[i]) / s.in_half[i]
    if s.ipar[G_N_UPDATES] == 0:
        for j in range(s.net.no):
            s.y[j] = 0.0
    else:
        _forward(s.net, s.z, <long>s.ipar[G_ACT], s.y)
    for j in range(s.net.no):
        out[j] = s.y[j] * s.out_half[j] + s.out_mid[j]
    return ML_OK


cdef int _network_learn(void *state, const double *step, const double *target) noexcept nogil:
    """Buffer (x(t-1), τ̂_FF(t-1) + τ_FB(t)) normalised; every ``update_every`` calls one Adam
    step on the minibatch of the next queued indices. ML_LEARN_GROW (nothing changed) when
    the queue must be refilled first."""
    cdef NetworkState *s = <NetworkState *>state
    cdef int64_t *ipar = s.ipar
    cdef Py_ssize_t n_in = s.net.n_in, no = s.net.no, batch = ipar[G_BATCH]
    cdef Py_ssize_t i, k, r, src
    cdef int64_t *row
    if _needs_draws(ipar):
        return ML_LEARN_GROW
    i = ipar[G_HEAD]
    for k in range(n_in):
        s.zbuf[i * n_in + k] = (step[k] - s.in_mid[k]) / s.in_half[k]
    for k in range(no):
        s.ybuf[i * no + k] = (target[k] - s.out_mid[k]) / s.out_half[k]
    ipar[G_HEAD] = (i + 1) % ipar[G_BUFFER_SIZE]
    if ipar[G_N_BUF] + 1 < ipar[G_BUFFER_SIZE]:
        ipar[G_N_BUF] = ipar[G_N_BUF] + 1
    else:
        ipar[G_N_BUF] = ipar[G_BUFFER_SIZE]
    ipar[G_SINCE] += 1
    if ipar[G_SINCE] >= ipar[G_UPDATE_EVERY] and ipar[G_N_BUF] >= ipar[G_BATCH]:
        ipar[G_SINCE] = 0
        row = s.queue + ipar[G_QUEUE_POS] * batch
        ipar[G_QUEUE_POS] += 1
        for r in range(batch):
            src = row[r]
            for k in range(n_in):
                s.zb[r * n_in + k] = s.zbuf[src * n_in + k]
            for k in range(no):
                s.yb[r * no + k] = s.ybuf[src * no + k]
        ipar[G_N_UPDATES] += 1
        _adam_step(s.net, s.zb, s.yb, batch, ipar[G_N_UPDATES], s.fpar[0], s.fpar[1],
                   <long>ipar[G_ACT])
    return ML_OK


cdef class NetworkKernels:
    """The global network's state for its two contract functions: pointers into the model's
    own arrays (kept alive here, in ``arrays``, in the order of
    ``GlobalNetworkInverseModel.kernel_state()``) and scratch."""

    cdef NetworkState s
    cdef _NetArrays _net
    cdef readonly tuple arrays

    def __init__(self, w1, b1, w2, b2, w3, b3, m, v, zbuf, ybuf, queue, zb, yb, in_mid,
                 in_half, out_mid, out_half, z, y, fpar, ipar):
        cdef int64_t[::1] ip = ipar
        cdef int64_t[:, ::1] qv = queue
        cdef double[:, ::1] zbufv = zbuf, ybufv = ybuf, zbv = zb, ybv = yb
        cdef double[::1] imv = in_mid, ihv = in_half, omv = out_mid, ohv = out_half
        cdef double[::1] zv = z, yv = y, fv = fpar
        if ip.shape[0] != 10 or fv.shape[0] != 2:
            raise ValueError("the network's integer or float parameters have the wrong size")
        batch = ip[G_BATCH]
        self._net = _NetArrays(w1, b1, w2, b2, w3, b3, m, v, batch)
        n_in, no = self._net.net.n_in, self._net.net.no
        if (zbufv.shape[0] != ip[G_BUFFER_SIZE] or zbufv.shape[1] != n_in
                or ybufv.shape[0] != ip[G_BUFFER_SIZE] or ybufv.shape[1] != no
                or qv.shape[1] != batch or zbv.shape[0] != batch or zbv.shape[1] != n_in
                or ybv.shape[0] != batch or ybv.shape[1] != no or imv.shape[0] != n_in
                or ihv.shape[0] != n_in or omv.shape[0] != no or ohv.shape[0] != no
                or zv.shape[0] != n_in or yv.shape[0] != no or ip[G_QUEUE_LEN] > qv.shape[0]):
            raise ValueError("the network's buffers do not fit its sizes")
        self.arrays = (w1, b1, w2, b2, w3, b3, m, v, zbuf, ybuf, queue, zb, yb, in_mid,
                       in_half, out_mid, out_half, z, y, fpar, ipar)
        self.s.net = &self._net.net
        self.s.zbuf = &zbufv[0, 0]
        self.s.ybuf = &ybufv[0, 0]
        self.s.queue = &qv[0, 0]
        self.s.zb = &zbv[0, 0]
        self.s.yb = &ybv[0, 0]
        self.s.in_mid = &imv[0]
        self.s.in_half = &ihv[0]
        self.s.out_mid = &omv[0]
        self.s.out_half = &ohv[0]
        self.s.z = &zv[0]
        self.s.y = &yv[0]
        self.s.fpar = &fv[0]
        self.s.ipar = &ip[0]

    def feedforward(self, const double[::1] step, double[::1] out):
        """The contract's feedforward on a step row (15,) into ``out`` (2,)."""
        if step.shape[0] < self.s.net.n_in or out.shape[0] < self.s.net.no:
            raise ValueError("step or out too short")
        _network_feedforward(&self.s, &step[0], &out[0], NULL)

    def learn(self, const double[::1] step, const double[::1] target):
        """The contract's learn on a step row (15,) and target (2,); returns its code."""
        if step.shape[0] < self.s.net.n_in or target.shape[0] < self.s.net.no:
            raise ValueError("step or target too short")
        return _network_learn(&self.s, &step[0], &target[0])

    def forward(self, const double[::1] z, double[::1] out):
        """The network's output for a normalised input ``z`` into ``out``."""
        if z.shape[0] != self.s.net.n_in or out.shape[0] != self.s.net.no:
            raise ValueError("z or out does not fit the network")
        _forward(self.s.net, &z[0], <long>self.s.ipar[G_ACT], &out[0])

    def needs_draws(self):
        """True when the next learning step needs new minibatch indices."""
        return _needs_draws(self.s.ipar)

    def handle(self, grow):
        """The :class:`~motorlearn.learning.compiled.CompiledLearner` of these functions."""
        return CompiledLearner(<size_t>&_network_feedforward, <size_t>&_network_learn,
                               <size_t>&self.s, self, grow)
