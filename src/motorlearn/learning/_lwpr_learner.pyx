"""The LWPR inverse model's two functions of the learner contract (``contract.h``), compiled:
:meth:`~motorlearn.learning.lwpr_model.LWPRInverseModel.feedforward` and ``learn`` with
Table 2's normalisation, calling LWPR's C entry points (``motorlearn/lwpr/_kernels.pxd``)
directly, in the same order of operations as the Python methods (bit for bit the same)."""

from libc.math cimport NAN

from motorlearn.learning.contract cimport ML_LEARN_GROW, ML_LEARN_REFUSED, ML_OK
from motorlearn.lwpr._kernels cimport (
    LWPR_NEED_GROW, LWPR_OK, LWPRBuffers, ModelBuffers, lwpr_predict_one, lwpr_update,
)


cdef struct LearnerState:
    LWPRBuffers lw           # the LWPR model's buffers
    const double *in_mid     # (8,) Table 2's input mid-points
    const double *in_scale   # (8,) 1 / half-range of the inputs
    const double *out_mid    # (2,) torque mid-points [N m]
    const double *out_half   # (2,) torque half-ranges [N m]
    double xn1[8]            # the normalised input of a prediction
    double y[2]              # its normalised output
    double xn[8]             # the normalised input of an update
    double yn[2]             # its normalised target
    double out[2]            # the update's prediction (unused)


cdef int _feedforward(void *state, const double *step, double *out,
                      double *diag) noexcept nogil:
    """τ̂_FF [N m] of ``LWPRInverseModel.feedforward``: the LWPR prediction at the normalised
    input (cutoff 0.001), 0 where no RF is trustworthy and active."""
    cdef LearnerState *s = <LearnerState *>state
    cdef Py_ssize_t j
    cdef double yj
    for j in range(8):
        s.xn1[j] = (step[j] - s.in_mid[j]) * s.in_scale[j]
    if not lwpr_predict_one(&s.lw, s.xn1, 0.001, s.y):
        s.y[0] = NAN
        s.y[1] = NAN
    for j in range(2):
        yj = s.y[j] if s.y[j] == s.y[j] else 0.0  # no RF active: τ̂_FF = 0, as feedforward()
        out[j] = yj * s.out_half[j] + s.out_mid[j]
    return ML_OK


cdef int _learn(void *state, const double *step, const double *target) noexcept nogil:
    """``LWPRInverseModel.learn``: one LWPR update with the normalised pseudo-target; ML_OK,
    ML_LEARN_GROW (LWPR is at capacity, nothing changed) or ML_LEARN_REFUSED (LWPR refused the
    sample, nothing changed)."""
    cdef LearnerState *s = <LearnerState *>state
    cdef Py_ssize_t j
    cdef int code
    for j in range(8):
        s.xn[j] = (step[j] - s.in_mid[j]) * s.in_scale[j]
    for j in range(2):
        s.yn[j] = (target[j] - s.out_mid[j]) / s.out_half[j]
    code = lwpr_update(&s.lw, s.xn, s.yn, s.out)
    if code == LWPR_OK:
        return ML_OK
    if code == LWPR_NEED_GROW:
        return ML_LEARN_GROW
    return ML_LEARN_REFUSED


cdef class LWPRLearnerState:
    """The state behind a compiled LWPR learner's handle: the struct the two functions read,
    and the arrays it points into (LWPR's buffers, Table 2's normalisation), kept alive here."""

    cdef LearnerState s
    cdef readonly ModelBuffers buffers
    cdef readonly object normalisation

    def __cinit__(self, ModelBuffers buffers, const double[::1] in_mid,
                  const double[::1] in_scale, const double[::1] out_mid,
                  const double[::1] out_half):
        if in_mid.shape[0] != 8 or in_scale.shape[0] != 8:
            raise ValueError("in_mid, in_scale: expected 8 values each")
        if out_mid.shape[0] != 2 or out_half.shape[0] != 2:
            raise ValueError("out_mid, out_half: expected 2 values each")
        if buffers.n_out != 2 or not 1 <= buffers.n_in <= 8:
            raise ValueError(f"the LWPR model must have 1-8 inputs and 2 outputs, got "
                             f"{buffers.n_in} and {buffers.n_out}")
        self.buffers = buffers
        self.normalisation = (in_mid, in_scale, out_mid, out_half)
        self.s.lw = buffers.b
        self.s.in_mid = &in_mid[0]
        self.s.in_scale = &in_scale[0]
        self.s.out_mid = &out_mid[0]
        self.s.out_half = &out_half[0]

    def address(self):
        """The ``void *state`` of the contract's two functions (valid while this object
        lives)."""
        return <size_t>&self.s


FEEDFORWARD_ADDRESS = <size_t>&_feedforward
"""Address of ``int feedforward(void *state, const double *step, double *out, double *diag)``."""
LEARN_ADDRESS = <size_t>&_learn
"""Address of ``int learn(void *state, const double *step, const double *target)``."""
