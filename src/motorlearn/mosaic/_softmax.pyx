"""Soft-max MOSAIC's and HMM-MOSAIC's two functions of the C learner contract
(``motorlearn/learning/contract.h``; :mod:`motorlearn.mosaic.softmax` documents the algorithm
and the state): one step of the responsibilities and the blended command, and one
responsibility-weighted update of every module.

The online σ² estimate's Σ λ_i |e_i|² is a BLAS ddot (SciPy's, as ``scipy.linalg.cython_blas``
exports it), the dot product of a compiled ``np.dot``.
"""

from cpython.pycapsule cimport PyCapsule_GetName, PyCapsule_GetPointer
from libc.math cimport INFINITY, exp, isfinite, log
from libc.stdint cimport int64_t

import numpy as np

from motorlearn.learning.compiled import CompiledLearner

from motorlearn.learning.contract cimport ML_LEARN_GROW, ML_OK
from motorlearn.mosaic._modules cimport (
    N_FEATURES,
    desired_features_c,
    forward_errors_c,
    module_outputs_c,
    weighted_rls_update_c,
)

ctypedef double (*ddot_t)(int *n, double *dx, int *incx, double *dy, int *incy) noexcept nogil


cdef void *_blas(str name) except NULL:
    import scipy.linalg.cython_blas as cython_blas

    cap = cython_blas.__pyx_capi__[name]
    return PyCapsule_GetPointer(cap, PyCapsule_GetName(cap))


cdef ddot_t _ddot = NULL

# the float and integer parameters (the layout of ``SoftmaxMOSAIC._fpar`` / ``._ipar``,
# declared here once: cpdef, so that softmax.py imports the same values)
cpdef enum:
    F_KAPPA = 0
    F_SIGMA2 = 1
    F_SIGMA_RATE = 2
    F_SIGMA_MIN2 = 3
    F_FORGET_F = 4
    F_FORGET_I = 5
    F_MAX_TRACE = 6
    N_F = 7

cpdef enum:
    I_ELBOW = 0
    I_USE_HMM = 1
    I_SIGMA_ONLINE = 2
    I_HAS_PREV = 3
    I_FWD_PENDING = 4
    I_FWD_VALID = 5
    I_REVIVE_WINDOW = 6
    I_N_SEEN = 7
    I_NEXT_CHECK = 8
    I_N_RECENT = 9
    I_N_BUFFERED = 10
    I_EM_WINDOW = 11
    I_PREPARED = 12
    N_I = 13


cdef struct MosaicState:
    Py_ssize_t n              # modules N
    const double *par         # the arm's (10,) parameters
    double *theta_f           # forward models (N, 17), their RLS covariances (N, 17, 17)
    double *cov_f
    double *theta_i           # inverse models (N, 17), covariances (N, 17, 17)
    double *cov_i
    double *log_transmat      # HMM-MOSAIC's log A (N, N)
    double *lam               # responsibilities λ (N,) (HMM-MOSAIC: the filtered α)
    double *sq_err            # forward errors |e_i|² of the last interval (N,)
    double *phi_act           # Φ at the last interval's mid-point (2, 17)
    double *phi_d             # Φ on the desired trajectory (2, 17)
    double *u                 # module commands (N, 2)
    double *tau               # blended command (2,)
    double *q_prev            # θ, θ̇ of the previous step (2,), (2,)
    double *qd_prev
    double *tau_act           # the torque of the pending transition (2,)
    double *phi_tmp           # Φ scratch of the update (2, 17)
    double *fpar              # float parameters (N_F,)
    int64_t *ipar             # integer flags and counters (N_I,)
    double *mass              # lifetime responsibility mass (N,)
    double *werr              # the window's weighted errors (N,)
    double *recent            # HMM-MOSAIC's errors since the last update (em_window, N)
    double *buffer            # its Baum-Welch window (em_window, N)
    double *log_prior         # scratch (N,), (N,)
    double *tmp


cdef bint _feedforward_step(MosaicState *s, const double *step) noexcept nogil:
    """Forward errors, prior, responsibilities λ (in place), module commands u and the blended
    command; True when a transition was observed (sq_err and phi_act are valid)."""
    cdef Py_ssize_t n = s.n
    cdef Py_ssize_t i, j
    cdef double m, sm, pi
    cdef double kappa = s.fpar[F_KAPPA]
    cdef double sigma2 = s.fpar[F_SIGMA2]
    cdef double *lam = s.lam
    cdef double *log_prior = s.log_prior
    cdef double *tmp = s.tmp
    cdef bint observed = False
    if s.ipar[I_USE_HMM] != 0:
        # predicted state distribution: Σ_j α_{t-1}(j) a_ji   (lam holds α_{t-1})
        for i in range(n):
            m = -INFINITY
            for j in range(n):
                tmp[j] = log(lam[j]) + s.log_transmat[j * n + i] if lam[j] > 0 else -INFINITY
                if tmp[j] > m:
                    m = tmp[j]
            sm = 0.0
            for j in range(n):
                sm += exp(tmp[j] - m)
            log_prior[i] = m + log(sm)
    else:
        for i in range(n):
            pi = (1.0 - kappa) * lam[i] + kappa / n
            log_prior[i] = log(pi) if pi > 0 else -INFINITY
    if s.ipar[I_HAS_PREV] != 0:
        forward_errors_c(s.par, s.q_prev, s.qd_prev, step + 8, step + 10, step + 12, step[14],
                         s.theta_f, n, s.sq_err, s.phi_act)
        observed = True
        for i in range(n):
            log_prior[i] -= 0.5 * s.sq_err[i] / sigma2
    m = -INFINITY
    for i in range(n):
        if log_prior[i] > m:
            m = log_prior[i]
    if m == -INFINITY:  # every module infinitely wrong: fall back to a uniform responsibility
        for i in range(n):
            lam[i] = 1.0 / n
    else:
        sm = 0.0
        for i in range(n):
            lam[i] = exp(log_prior[i] - m)
            sm += lam[i]
        for i in range(n):
            lam[i] /= sm
    desired_features_c(s.par, <double>s.ipar[I_ELBOW], step, s.phi_d)
    module_outputs_c(s.theta_i, n, s.phi_d, s.u)
    s.tau[0] = 0.0
    s.tau[1] = 0.0
    for i in range(n):
        s.tau[0] += lam[i] * s.u[2 * i]
        s.tau[1] += lam[i] * s.u[2 * i + 1]
    return observed


cdef int _mosaic_feedforward(void *state, const double *step, double *out,
                             double *diag) noexcept nogil:
    """τ̂_FF(t) = Σ λ_i τ̂_i [N·m] into ``out`` and λ into ``diag``: the forward errors of the
    last interval, the responsibilities, the transition to learn from; HMM-MOSAIC also keeps
    the errors for Baum-Welch."""
    cdef MosaicState *s = <MosaicState *>state
    cdef int64_t *ipar = s.ipar
    cdef Py_ssize_t n = s.n
    cdef Py_ssize_t i
    cdef int64_t valid
    if _feedforward_step(s, step):
        s.tau_act[0] = step[12]
        s.tau_act[1] = step[13]
        ipar[I_FWD_PENDING] = 1
        valid = 1
        for i in range(n):
            if not isfinite(s.sq_err[i]):
                valid = 0
        ipar[I_FWD_VALID] = valid
    if ipar[I_USE_HMM] != 0 and ipar[I_FWD_PENDING] != 0 and ipar[I_FWD_VALID] != 0:
        if ipar[I_N_RECENT] == ipar[I_EM_WINDOW]:  # only evaluations run this long unlearned
            ipar[I_N_RECENT] = 0
        for i in range(n):
            s.recent[ipar[I_N_RECENT] * n + i] = s.sq_err[i]
        ipar[I_N_RECENT] += 1
    s.q_prev[0] = step[8]
    s.q_prev[1] = step[9]
    s.qd_prev[0] = step[10]
    s.qd_prev[1] = step[11]
    ipar[I_HAS_PREV] = 1
    out[0] = s.tau[0]
    out[1] = s.tau[1]
    for i in range(n):
        diag[i] = s.lam[i]
    return ML_OK


cdef bint _needs_python(const int64_t *ipar) noexcept nogil:
    """True when the next update must run a part in Python first
    (``SoftmaxMOSAIC.prepare_learn``): HMM-MOSAIC's Baum-Welch window fills up, or the
    dead-module check is due."""
    if ipar[I_USE_HMM] != 0 and ipar[I_N_BUFFERED] + ipar[I_N_RECENT] >= ipar[I_EM_WINDOW]:
        return True
    cdef bint pending = ipar[I_FWD_PENDING] != 0 and ipar[I_FWD_VALID] != 0
    return (pending and ipar[I_REVIVE_WINDOW] > 0
            and ipar[I_N_SEEN] + 1 >= ipar[I_NEXT_CHECK])


cdef int _mosaic_learn(void *state, const double *step, const double *target) noexcept nogil:
    """One update on step t-1 towards the FEL target (eq. 2.5) [N·m]: HMM-MOSAIC's errors into
    the Baum-Welch window, the bookkeeping of the learned transition (lifetime responsibility,
    online σ²), then every module in proportion to its responsibility (forward models on the
    pending transition, inverse models on the desired features). ML_LEARN_GROW, with nothing
    changed, when a part must run in Python first."""
    cdef MosaicState *s = <MosaicState *>state
    cdef int64_t *ipar = s.ipar
    cdef double *fpar = s.fpar
    cdef Py_ssize_t n = s.n
    cdef Py_ssize_t i, k
    cdef int n_int = <int>n, one = 1
    cdef double e2, s2
    cdef Py_ssize_t p2 = N_FEATURES * N_FEATURES
    cdef bint pending = ipar[I_FWD_PENDING] != 0 and ipar[I_FWD_VALID] != 0
    if ipar[I_PREPARED] == 0:
        if _needs_python(ipar):
            return ML_LEARN_GROW
        if ipar[I_USE_HMM] != 0:  # the window does not fill up here (_needs_python)
            for k in range(ipar[I_N_RECENT]):
                for i in range(n):
                    s.buffer[ipar[I_N_BUFFERED] * n + i] = s.recent[k * n + i]
                ipar[I_N_BUFFERED] += 1
            ipar[I_N_RECENT] = 0
        if pending:
            if ipar[I_REVIVE_WINDOW] > 0:  # no check is due here (_needs_python)
                for i in range(n):
                    s.mass[i] += s.lam[i]
                    s.werr[i] += s.lam[i] * s.sq_err[i]
                ipar[I_N_SEEN] += 1
            if ipar[I_SIGMA_ONLINE] != 0:
                e2 = _ddot(&n_int, s.lam, &one, s.sq_err, &one) / 2.0
                s2 = (1.0 - fpar[F_SIGMA_RATE]) * fpar[F_SIGMA2] + fpar[F_SIGMA_RATE] * e2
                fpar[F_SIGMA2] = fpar[F_SIGMA_MIN2] if fpar[F_SIGMA_MIN2] > s2 else s2
    ipar[I_PREPARED] = 0
    if pending:
        for i in range(n):
            weighted_rls_update_c(s.theta_f + i * N_FEATURES, s.cov_f + i * p2, s.phi_act,
                                  s.tau_act, s.lam[i], fpar[F_FORGET_F], fpar[F_MAX_TRACE])
    if desired_features_c(s.par, <double>ipar[I_ELBOW], step, s.phi_tmp):
        for i in range(n):
            weighted_rls_update_c(s.theta_i + i * N_FEATURES, s.cov_i + i * p2, s.phi_tmp,
                                  target, s.lam[i], fpar[F_FORGET_I], fpar[F_MAX_TRACE])
    ipar[I_FWD_PENDING] = 0
    return ML_OK


cdef double *_ptr(arr, shape, str name) except NULL:
    """The data pointer of a writeable C-contiguous float64 array of ``shape`` (the array is
    kept alive by the caller)."""
    if not (isinstance(arr, np.ndarray) and arr.dtype == np.float64
            and arr.flags.c_contiguous and arr.flags.writeable):
        raise ValueError(f"{name}: expected a writeable C-contiguous float64 array")
    if arr.shape != tuple(shape):
        raise ValueError(f"{name}: expected shape {tuple(shape)}, got {arr.shape}")
    return <double *><size_t>arr.ctypes.data


cdef class MosaicKernels:
    """MOSAIC's state for its two contract functions: pointers into the model's own arrays
    (kept alive here, in ``arrays``, in the order of ``SoftmaxMOSAIC.kernel_state()``) and
    scratch."""

    cdef MosaicState s
    cdef readonly tuple arrays
    cdef object _scratch

    def __init__(self, par, theta_f, cov_f, theta_i, cov_i, log_transmat, lam, sq_err,
                 phi_act, phi_d, u, tau, q_prev, qd_prev, tau_act, phi_tmp, fpar, ipar, mass,
                 werr, recent, buffer):
        global _ddot
        if _ddot == NULL:  # SciPy's BLAS, found on first use (importing it takes a while)
            _ddot = <ddot_t>_blas("ddot")
        n = theta_f.shape[0]
        p = N_FEATURES
        if not (isinstance(ipar, np.ndarray) and ipar.dtype == np.int64
                and ipar.flags.c_contiguous and ipar.shape == (N_I,)):
            raise ValueError(f"ipar: expected a C-contiguous int64 array of shape ({N_I},)")
        if recent.shape[0] < ipar[I_EM_WINDOW] or buffer.shape[0] < ipar[I_EM_WINDOW]:
            raise ValueError("recent, buffer: shorter than em_window")
        self.arrays = (par, theta_f, cov_f, theta_i, cov_i, log_transmat, lam, sq_err,
                       phi_act, phi_d, u, tau, q_prev, qd_prev, tau_act, phi_tmp, fpar, ipar,
                       mass, werr, recent, buffer)
        self.s.n = n
        self.s.par = _ptr(par, (10,), "par")
        self.s.theta_f = _ptr(theta_f, (n, p), "theta_f")
        self.s.cov_f = _ptr(cov_f, (n, p, p), "cov_f")
        self.s.theta_i = _ptr(theta_i, (n, p), "theta_i")
        self.s.cov_i = _ptr(cov_i, (n, p, p), "cov_i")
        self.s.log_transmat = _ptr(log_transmat, (n, n), "log_transmat")
        self.s.lam = _ptr(lam, (n,), "responsibilities")
        self.s.sq_err = _ptr(sq_err, (n,), "sq_err")
        self.s.phi_act = _ptr(phi_act, (2, p), "phi_act")
        self.s.phi_d = _ptr(phi_d, (2, p), "phi_d")
        self.s.u = _ptr(u, (n, 2), "module_commands")
        self.s.tau = _ptr(tau, (2,), "tau")
        self.s.q_prev = _ptr(q_prev, (2,), "q_prev")
        self.s.qd_prev = _ptr(qd_prev, (2,), "qd_prev")
        self.s.tau_act = _ptr(tau_act, (2,), "tau_act")
        self.s.phi_tmp = _ptr(phi_tmp, (2, p), "phi_tmp")
        self.s.fpar = _ptr(fpar, (N_F,), "fpar")
        self.s.ipar = <int64_t *><size_t>ipar.ctypes.data
        self.s.mass = _ptr(mass, (n,), "mass")
        self.s.werr = _ptr(werr, (n,), "werr")
        self.s.recent = _ptr(recent, (recent.shape[0], n), "recent")
        self.s.buffer = _ptr(buffer, (buffer.shape[0], n), "buffer")
        self._scratch = np.zeros((2, max(n, 1)))
        self.s.log_prior = _ptr(self._scratch[0], (max(n, 1),), "scratch")
        self.s.tmp = _ptr(self._scratch[1], (max(n, 1),), "scratch")

    def feedforward(self, const double[::1] step, double[::1] out, double[::1] diag):
        """The contract's feedforward on a step row (15,) into ``out`` (2,), λ into ``diag``."""
        if step.shape[0] != 15 or out.shape[0] < 2 or diag.shape[0] < self.s.n:
            raise ValueError("step, out or diag: wrong size")
        _mosaic_feedforward(&self.s, &step[0], &out[0], &diag[0])

    def learn(self, const double[::1] step, const double[::1] target):
        """The contract's learn on a step row (15,) and target (2,); returns its code."""
        if step.shape[0] != 15 or target.shape[0] < 2:
            raise ValueError("step or target: wrong size")
        return _mosaic_learn(&self.s, &step[0], &target[0])

    def needs_python(self):
        """True when the next update must run a part in Python first."""
        return _needs_python(self.s.ipar)

    def handle(self, grow):
        """The :class:`~motorlearn.learning.compiled.CompiledLearner` of these functions."""
        return CompiledLearner(<size_t>&_mosaic_feedforward, <size_t>&_mosaic_learn,
                               <size_t>&self.s, self, grow)
