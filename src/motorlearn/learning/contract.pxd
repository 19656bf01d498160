# Cython view of contract.h: the learner contract the control loop calls (see contract.h).

cdef extern from "contract.h":
    enum:
        ML_CONTRACT_VERSION
        ML_STEP_SIZE
        ML_STEP_X
        ML_STEP_Q
        ML_STEP_QD
        ML_STEP_TAU_PREV
        ML_STEP_DT
        ML_OK
        ML_LEARN_GROW
        ML_LEARN_REFUSED
        ML_ERROR
    ctypedef int (*ml_feedforward_fn)(void *state, const double *step, double *out,
                                      double *diag) noexcept nogil
    ctypedef int (*ml_learn_fn)(void *state, const double *step,
                                const double *target) noexcept nogil
