"""The one body of the control loop (see :mod:`motorlearn.loop.kernel`): compiled, calling the
plant, eq. 3.6 and the learner's two functions (the contract of ``learning/contract.h``) as C
functions. A learner written in Python joins through two trampoline functions whose state is
:class:`PythonLearner`: they take the GIL and call the model's methods."""

from cpython.exc cimport PyErr_Occurred
from libc.math cimport isfinite
from libc.stdint cimport int64_t

from motorlearn.control._pd cimport pd_torque
from motorlearn.learning.contract cimport (
    ML_ERROR, ML_LEARN_GROW, ML_OK, ML_STEP_DT, ML_STEP_SIZE, ml_feedforward_fn, ml_learn_fn,
)
from motorlearn.simulation._plant cimport hand_measurements, plant_step

import numpy as np

from motorlearn.learning.interface import Step

cdef enum:
    _DONE = 0
    _GROW = 1
    _REFUSED = 2
    _DIVERGED = 3
    _BAD_TORQUE = 4
    _LEARNER_ERROR = 5

DONE = _DONE
"""Every step ran."""
GROW = _GROW
"""The learner must grow before the sample of step i-1 can be learned (nothing of step i
was applied; call again from i with the new state)."""
REFUSED = _REFUSED
"""The learner refused the sample of step i-1 (nothing changed)."""
DIVERGED = _DIVERGED
"""The plant's state or measurements at the end of step i are not finite."""
BAD_TORQUE = _BAD_TORQUE
"""The torque of step i (τ̂_FF + τ_FB) is not finite; the plant was not stepped."""
LEARNER_ERROR = _LEARNER_ERROR
"""The learner's feedforward or learn of step i returned ML_ERROR (a Python learner keeps
its exception in :attr:`PythonLearner.error`)."""


cdef struct Movement:
    # the learner
    ml_feedforward_fn feedforward
    ml_learn_fn learn_fn
    void *lstate
    bint use_model
    bint learn
    long period
    # the force filter and delay
    double alpha
    long n_delay
    # the plant (state (4,), measurements (8,), held torque (2,), in/out)
    double *state
    double *meas
    double *tau_hold
    const double *par
    const double *env_M      # (E, 2, 2) per schedule entry
    const double *env_B
    const double *env_K
    const double *env_rest   # (E, 2)
    const int64_t *env_at    # (n,) entry active at each step
    long method_id
    long substeps
    double dt
    # the controller and the desired joint trajectory
    const double *Kp
    const double *Kd
    const double *q_d        # (n, 2)
    const double *qd_d
    # the loop's scratch
    double *x                # (n, 8) the model input (the record's)
    double *f_filt           # (n, 2)
    double *steps            # (2, ML_STEP_SIZE): row i % 2 is Step i
    double *prev_ff
    double *tau_prev
    double *target
    double *ff
    double *diag             # (k,) (a valid pointer when k = 0)
    Py_ssize_t k
    int64_t *n_updates
    # the records, (n, 2) each, rdiag (n, k)
    double *rq
    double *rqd
    double *rp
    double *rv
    double *ra
    double *rF
    double *rff
    double *rfb
    double *rdiag
    Py_ssize_t n


cdef int _run(Movement *m, Py_ssize_t i0, Py_ssize_t *i_out) noexcept nogil:
    """Steps i0, i0+1, ... of the movement; returns the code (DONE, GROW, ...) and in
    ``i_out`` the step concerned (n when DONE)."""
    cdef double tau_fb[2]
    cdef double tau[2]
    cdef double v0, v1
    cdef double *row
    cdef Py_ssize_t i, k_src, e, j
    cdef int code
    cdef bint ok
    cdef Py_ssize_t n = m.n
    tau_fb[0] = tau_fb[1] = 0.0
    tau[0] = tau[1] = 0.0
    for i in range(i0, n):
        i_out[0] = i
        e = m.env_at[i]
        if i > 0 and e != m.env_at[i - 1]:
            hand_measurements(m.state, m.tau_hold[0], m.tau_hold[1], m.par, m.env_M + 4 * e,
                              m.env_B + 4 * e, m.env_K + 4 * e, m.env_rest + 2 * e, m.meas)
        for j in range(2):
            m.rq[2 * i + j] = m.state[j]
            m.rqd[2 * i + j] = m.state[2 + j]
            m.rp[2 * i + j] = m.meas[j]
            m.rv[2 * i + j] = m.meas[2 + j]
            m.rF[2 * i + j] = m.meas[6 + j]
            if i == 0 or m.alpha == 1.0:
                m.f_filt[2 * i + j] = m.meas[6 + j]
            else:
                m.f_filt[2 * i + j] = (m.f_filt[2 * (i - 1) + j]
                                       + m.alpha * (m.meas[6 + j] - m.f_filt[2 * (i - 1) + j]))
        k_src = i - m.n_delay
        if k_src < 0:
            k_src = 0
        m.x[8 * i + 6] = m.f_filt[2 * k_src]
        m.x[8 * i + 7] = m.f_filt[2 * k_src + 1]
        pd_torque(m.Kp, m.Kd, m.q_d + 2 * i, m.qd_d + 2 * i, m.state, m.state + 2, tau_fb)
        if m.use_model:
            if m.learn and i >= 1 and (i - 1) % m.period == 0:
                for j in range(2):
                    m.target[j] = m.prev_ff[j] + tau_fb[j]
                code = m.learn_fn(m.lstate, m.steps + ML_STEP_SIZE * ((i - 1) % 2), m.target)
                if code == ML_LEARN_GROW:
                    return _GROW
                if code == ML_ERROR:
                    return _LEARNER_ERROR
                if code != ML_OK:
                    return _REFUSED
                m.n_updates[0] += 1
            row = m.steps + ML_STEP_SIZE * (i % 2)
            for j in range(8):
                row[j] = m.x[8 * i + j]
            for j in range(4):
                row[8 + j] = m.state[j]
            row[12] = m.tau_prev[0]
            row[13] = m.tau_prev[1]
            row[ML_STEP_DT] = m.dt
            if m.feedforward(m.lstate, row, m.ff, m.diag) == ML_ERROR:
                return _LEARNER_ERROR
            for j in range(m.k):
                m.rdiag[m.k * i + j] = m.diag[j]
            for j in range(2):
                m.prev_ff[j] = m.ff[j]
                m.rff[2 * i + j] = m.ff[j]
                m.rfb[2 * i + j] = tau_fb[j]
                tau[j] = m.ff[j] + tau_fb[j]
        else:
            for j in range(2):
                m.rfb[2 * i + j] = tau_fb[j]
                tau[j] = tau_fb[j]
        if not (isfinite(tau[0]) and isfinite(tau[1])):
            return _BAD_TORQUE
        v0 = m.meas[2]
        v1 = m.meas[3]
        plant_step(m.state, tau, m.dt, m.par, m.env_M + 4 * e, m.env_B + 4 * e,
                   m.env_K + 4 * e, m.env_rest + 2 * e, m.method_id, m.substeps, m.meas)
        m.ra[2 * i] = (m.meas[2] - v0) / m.dt
        m.ra[2 * i + 1] = (m.meas[3] - v1) / m.dt
        for j in range(2):
            m.tau_hold[j] = tau[j]
            m.tau_prev[j] = tau[j]
        ok = True
        for j in range(4):
            ok = ok and isfinite(m.state[j])
        for j in range(8):
            ok = ok and isfinite(m.meas[j])
        if not ok:
            return _DIVERGED
    i_out[0] = n
    return _DONE


cdef inline double *_rows(double[:, ::1] a, Py_ssize_t n, Py_ssize_t width,
                          str name) except NULL:
    if a.shape[0] != n or a.shape[1] != width:
        raise ValueError(f"{name}: expected shape ({n}, {width}), got "
                         f"({a.shape[0]}, {a.shape[1]})")
    return &a[0, 0]


cdef inline double *_vec(double[::1] a, Py_ssize_t size, str name) except NULL:
    if a.shape[0] != size:
        raise ValueError(f"{name}: expected {size} values, got {a.shape[0]}")
    return &a[0]


def movement_steps(Py_ssize_t i0, handle, bint use_model, bint learn, long period,
                   double alpha, long n_delay, double[::1] state, double[::1] meas,
                   double[::1] tau_hold, const double[::1] par, const double[:, :, ::1] env_M,
                   const double[:, :, ::1] env_B, const double[:, :, ::1] env_K,
                   const double[:, ::1] env_rest, const int64_t[::1] env_at, long method_id,
                   long substeps, double dt, const double[:, ::1] Kp, const double[:, ::1] Kd,
                   const double[:, ::1] q_d, const double[:, ::1] qd_d, double[:, ::1] x,
                   double[:, ::1] f_filt, double[:, ::1] steps, double[::1] prev_ff,
                   double[::1] tau_prev, double[::1] target, double[::1] ff,
                   double[::1] diag, int64_t[::1] n_updates, double[:, ::1] rq,
                   double[:, ::1] rqd, double[:, ::1] rp, double[:, ::1] rv,
                   double[:, ::1] ra, double[:, ::1] rF, double[:, ::1] rff,
                   double[:, ::1] rfb, double[:, ::1] rdiag, bint release_gil=True):
    """Steps i0, i0+1, ... of one movement; returns (i, code) with code one of DONE (i = n),
    GROW, REFUSED, DIVERGED, BAD_TORQUE or LEARNER_ERROR (i = the step concerned).

    ``handle`` is the learner's :class:`~motorlearn.learning.compiled.CompiledLearner`
    (integer addresses; called only when ``use_model``). ``state`` (4,), ``meas`` (8,) and
    ``tau_hold`` (2,) are the plant's state, hand measurements and held torque, advanced in
    place; ``env_*`` are stacked per schedule entry, ``env_at`` (n,) the entry active at each
    step. ``steps`` (2, STEP_SIZE) holds Step t and Step t-1 (row i % 2 is Step i);
    ``prev_ff``, ``tau_prev`` (2,) carry τ̂_FF(t-1) and τ(t-1) across calls, ``n_updates``
    (1,) counts the samples learned. The loop runs without the GIL when ``release_gil``."""
    cdef Movement m
    cdef Py_ssize_t n = x.shape[0], E = env_M.shape[0], k = diag.shape[0], i = i0, e
    cdef double no_diag = 0.0
    cdef int code
    if i0 < 0 or i0 > n:
        raise ValueError(f"i0: expected 0 <= i0 <= {n}, got {i0}")
    if x.shape[1] != 8:
        raise ValueError(f"x: expected shape ({n}, 8), got ({n}, {x.shape[1]})")
    if (env_B.shape[0] != E or env_K.shape[0] != E or env_rest.shape[0] != E
            or env_M.shape[1] * env_M.shape[2] != 4 or env_B.shape[1] * env_B.shape[2] != 4
            or env_K.shape[1] * env_K.shape[2] != 4 or env_rest.shape[1] != 2):
        raise ValueError("env_M, env_B, env_K (E, 2, 2) and env_rest (E, 2): shapes differ")
    if env_at.shape[0] != n:
        raise ValueError(f"env_at: expected {n} values, got {env_at.shape[0]}")
    for i in range(n):
        if env_at[i] < 0 or env_at[i] >= E:
            raise ValueError(f"env_at[{i}] = {env_at[i]} is not an entry of the {E} stacked")
    i = i0
    if substeps < 1:
        raise ValueError(f"substeps: expected an integer >= 1, got {substeps}")
    if use_model and learn and period < 1:
        raise ValueError(f"period: expected an integer >= 1, got {period}")
    if par.shape[0] != 10:
        raise ValueError(f"par: expected 10 values, got {par.shape[0]}")
    if Kp.shape[0] * Kp.shape[1] != 4 or Kd.shape[0] * Kd.shape[1] != 4:
        raise ValueError("Kp, Kd: expected (2, 2) arrays")
    if use_model:
        m.feedforward = <ml_feedforward_fn><size_t>handle.feedforward
        m.learn_fn = <ml_learn_fn><size_t>handle.learn
        m.lstate = <void *><size_t>handle.state
    else:
        m.feedforward = NULL
        m.learn_fn = NULL
        m.lstate = NULL
    m.use_model = use_model
    m.learn = learn
    m.period = period
    m.alpha = alpha
    m.n_delay = n_delay
    m.state = _vec(state, 4, "state")
    m.meas = _vec(meas, 8, "meas")
    m.tau_hold = _vec(tau_hold, 2, "tau_hold")
    m.par = &par[0]
    m.env_M = &env_M[0, 0, 0]
    m.env_B = &env_B[0, 0, 0]
    m.env_K = &env_K[0, 0, 0]
    m.env_rest = &env_rest[0, 0]
    m.env_at = &env_at[0]
    m.method_id = method_id
    m.substeps = substeps
    m.dt = dt
    m.Kp = &Kp[0, 0]
    m.Kd = &Kd[0, 0]
    if q_d.shape[0] != n or q_d.shape[1] != 2 or qd_d.shape[0] != n or qd_d.shape[1] != 2:
        raise ValueError(f"q_d, qd_d: expected shape ({n}, 2)")
    m.q_d = &q_d[0, 0]
    m.qd_d = &qd_d[0, 0]
    m.x = &x[0, 0]
    m.f_filt = _rows(f_filt, n, 2, "f_filt")
    m.steps = _rows(steps, 2, ML_STEP_SIZE, "steps")
    m.prev_ff = _vec(prev_ff, 2, "prev_ff")
    m.tau_prev = _vec(tau_prev, 2, "tau_prev")
    m.target = _vec(target, 2, "target")
    m.ff = _vec(ff, 2, "ff")
    m.diag = &diag[0] if k > 0 else &no_diag
    m.k = k
    if n_updates.shape[0] != 1:
        raise ValueError(f"n_updates: expected 1 value, got {n_updates.shape[0]}")
    m.n_updates = &n_updates[0]
    m.rq = _rows(rq, n, 2, "rq")
    m.rqd = _rows(rqd, n, 2, "rqd")
    m.rp = _rows(rp, n, 2, "rp")
    m.rv = _rows(rv, n, 2, "rv")
    m.ra = _rows(ra, n, 2, "ra")
    m.rF = _rows(rF, n, 2, "rF")
    m.rff = _rows(rff, n, 2, "rff")
    m.rfb = _rows(rfb, n, 2, "rfb")
    if rdiag.shape[0] != n or rdiag.shape[1] != k:
        raise ValueError(f"rdiag: expected shape ({n}, {k}), got "
                         f"({rdiag.shape[0]}, {rdiag.shape[1]})")
    m.rdiag = &rdiag[0, 0] if k > 0 else NULL
    m.n = n
    if release_gil:
        with nogil:
            code = _run(&m, i0, &i)
    else:
        code = _run(&m, i0, &i)
    if code == _LEARNER_ERROR and PyErr_Occurred():
        _reraise()  # the exception a compiled learner set with its ML_ERROR
    return int(i), code


cdef int _reraise() except -1:
    """Propagate the Python exception that is set."""
    return -1


# ----------------------------------------------------------------------------------------------
# PD alone: the null learner
# ----------------------------------------------------------------------------------------------
cdef int _null_feedforward(void *state, const double *step, double *out,
                           double *diag) noexcept nogil:
    """No model: τ̂_FF = 0 (the loop runs PD alone and does not call it)."""
    out[0] = 0.0
    out[1] = 0.0
    return ML_OK


cdef int _null_learn(void *state, const double *step, const double *target) noexcept nogil:
    """No model: nothing to learn."""
    return ML_OK


NULL_FEEDFORWARD = <size_t>&_null_feedforward
NULL_LEARN = <size_t>&_null_learn


# ----------------------------------------------------------------------------------------------
# A learner written in Python: the two trampolines and their state
# ----------------------------------------------------------------------------------------------
cdef class PythonLearner:
    """The state of the two trampolines (:data:`PY_FEEDFORWARD`, :data:`PY_LEARN`) that serve
    the loop's calls with a learner's Python methods.

    ``feedforward`` builds the :class:`~motorlearn.learning.interface.Step` the model sees
    from the step row (copies); ``learn`` passes the model that same Step object back (the
    previous step's), as :class:`~motorlearn.learning.fel.FeedbackErrorLearning` does. An
    exception raised by the model is kept in :attr:`error` (the call returns ML_ERROR)."""

    cdef public object model
    cdef public object last
    cdef public object error
    cdef Py_ssize_t n_diag

    def __init__(self, model, Py_ssize_t n_diag):
        self.model = model
        self.last = None
        self.error = None
        self.n_diag = n_diag

    cdef int feedforward(self, const double *step, double *out, double *diag) noexcept:
        cdef Py_ssize_t j
        try:
            row = np.empty(ML_STEP_SIZE)
            for j in range(ML_STEP_SIZE):
                row[j] = step[j]
            st = Step(x=row[0:8].copy(), q=row[8:10].copy(), qd=row[10:12].copy(),
                      tau_prev=row[12:14].copy(), dt=float(row[ML_STEP_DT]))
            self.last = st
            np.asarray(<double[:2]>out)[:] = np.asarray(self.model.feedforward(st), dtype=float)
            if self.n_diag:
                np.asarray(<double[:self.n_diag]>diag)[:] = self.model.diagnostics()
            return ML_OK
        except BaseException as exc:
            self.error = exc
            return ML_ERROR

    cdef int learn(self, const double *target) noexcept:
        try:
            self.model.learn(self.last, np.array([target[0], target[1]]))
            return ML_OK
        except BaseException as exc:
            self.error = exc
            return ML_ERROR


cdef int _py_feedforward(void *state, const double *step, double *out,
                         double *diag) noexcept nogil:
    with gil:
        return (<PythonLearner>state).feedforward(step, out, diag)


cdef int _py_learn(void *state, const double *step, const double *target) noexcept nogil:
    with gil:
        return (<PythonLearner>state).learn(target)


PY_FEEDFORWARD = <size_t>&_py_feedforward
PY_LEARN = <size_t>&_py_learn


def python_learner_address(PythonLearner learner):
    """The ``void *`` state of the trampolines: the address of ``learner`` (kept alive by the
    caller)."""
    return <size_t><void *>learner
