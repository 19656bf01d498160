"""The learner contract as compiled into the core (see ``contract.h``): its constants, and a
direct call of a compiled learner's two functions through their addresses (what the loop
does once per step), for tests and for a user checking their own compiled learner."""

from motorlearn.learning.contract cimport (
    ML_CONTRACT_VERSION, ML_ERROR, ML_LEARN_GROW, ML_LEARN_REFUSED, ML_OK, ML_STEP_SIZE,
    ml_feedforward_fn, ml_learn_fn,
)

CONTRACT_VERSION = ML_CONTRACT_VERSION
STEP_SIZE = ML_STEP_SIZE
OK = ML_OK
LEARN_GROW = ML_LEARN_GROW
LEARN_REFUSED = ML_LEARN_REFUSED
ERROR = ML_ERROR


def call_feedforward(handle, const double[::1] step, double[::1] out, double[::1] diag):
    """``handle.feedforward(handle.state, step, out, diag)``; returns its code."""
    if step.shape[0] != ML_STEP_SIZE:
        raise ValueError(f"step: expected {ML_STEP_SIZE} values, got {step.shape[0]}")
    cdef ml_feedforward_fn f = <ml_feedforward_fn><size_t>handle.feedforward
    cdef void *state = <void *><size_t>handle.state
    cdef double dummy = 0.0
    cdef double *d = &diag[0] if diag.shape[0] > 0 else &dummy
    cdef int code
    with nogil:
        code = f(state, &step[0], &out[0], d)
    if code == ML_ERROR:
        raise RuntimeError("the learner's feedforward failed")
    return code


def call_learn(handle, const double[::1] step, const double[::1] target):
    """``handle.learn(handle.state, step, target)``; returns its code."""
    if step.shape[0] != ML_STEP_SIZE:
        raise ValueError(f"step: expected {ML_STEP_SIZE} values, got {step.shape[0]}")
    cdef ml_learn_fn f = <ml_learn_fn><size_t>handle.learn
    cdef void *state = <void *><size_t>handle.state
    cdef int code
    with nogil:
        code = f(state, &step[0], &target[0])
    if code == ML_ERROR:
        raise RuntimeError("the learner's learn failed")
    return code
