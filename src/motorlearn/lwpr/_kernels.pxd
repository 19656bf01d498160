# C view of LWPR's compiled kernels (motorlearn/lwpr/_kernels.pyx), for other Cython modules
# (e.g. the LWPR inverse-model learner) that drive a model sample by sample without Python.
#
# The layout constants are those of motorlearn/lwpr/_layout.py (checked when _kernels is
# imported: an import fails if the two differ).

from libc.stdint cimport int64_t

cdef enum:
    # fields of one RF (_layout.F_*)
    F_C = 0
    F_MX = 1
    F_MG = 2
    F_M = 3
    F_D = 4
    F_ALPHA = 5
    F_B = 6
    F_HM = 7
    F_U = 8
    F_P = 9
    F_SXY = 10
    F_SSX = 11
    F_BETA = 12
    F_SS2 = 13
    F_SSY = 14
    F_H = 15
    F_RR = 16
    F_SW = 17
    F_SECV = 18
    F_ND = 19
    F_LAM = 20
    F_S = 21
    F_BETA0 = 22
    F_SE2 = 23
    F_SSP = 24
    F_TRUST = 25
    F_SECVC = 26
    F_SWC = 27
    F_SSPC = 28
    N_FIELDS = 29
    # ibuf header (_layout.I_*)
    I_NRFS = 0
    I_NPRUNED = 1
    I_NDATA = 2
    I_CAP = 3
    I_HEADER = 4
    # hp layout (_layout.HP_*)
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
    HP_RULES = 17
    HP_ROBUST = 18
    HP_FORGET_BY_ACTIVATION = 19
    HP_BASE = 20
    KERNEL_GAUSSIAN = 0
    KERNEL_BISQUARE = 1
    # return codes of the update
    LWPR_OK = 0
    LWPR_BAD_X = 1
    LWPR_BAD_Y = 2
    LWPR_NEED_GROW = 3


cdef struct LWPRBuffers:
    # a model's C-contiguous buffers (fbuf (n_out, fl), ibuf (n_out, I_HEADER + cap),
    # hp, scr (n_out, scratch_size(n_in, cap))), owned by the LWPR object
    double *fbuf
    int64_t *ibuf
    double *hp
    double *scr
    Py_ssize_t fl


cdef int lwpr_update(const LWPRBuffers *m, const double *x, const double *y,
                     double *out) noexcept nogil
cdef bint lwpr_predict_one(const LWPRBuffers *m, const double *x, double cutoff,
                           double *y) noexcept nogil


cdef class ModelBuffers:
    """A model's buffers as an LWPRBuffers struct, keeping the arrays alive."""
    cdef LWPRBuffers b
    cdef readonly object fbuf, ibuf, hp, scr
