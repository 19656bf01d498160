# MOSAIC's module kernels (motorlearn.mosaic.modules documents the regressor Φ (2, 17) and the
# weighted RLS) as C functions, for the learners that cimport them. Arrays are row-major:
# Φ (2, N_FEATURES), θ (n_mod, N_FEATURES), cov (N_FEATURES, N_FEATURES); par is the arm's (10,)
# parameter array; SI units.

from motorlearn.arm._kernels cimport ArmTerms

cdef enum:
    N_FEATURES = 17

cdef void features_at(const ArmTerms *t, double q2, double qd1, double qd2, double qdd1,
                      double qdd2, double *out) noexcept nogil
cdef void dynamic_features_c(const double *par, double q1, double q2, double qd1, double qd2,
                             double qdd1, double qdd2, double *out) noexcept nogil
cdef bint desired_features_c(const double *par, double elbow_sign, const double *x,
                             double *out) noexcept nogil
cdef void forward_errors_c(const double *par, const double *q_prev, const double *qd_prev,
                           const double *q, const double *qd, const double *tau, double dt,
                           const double *theta_f, Py_ssize_t n_mod, double *sq_err,
                           double *phi_act) noexcept nogil
cdef void module_outputs_c(const double *theta, Py_ssize_t n_mod, const double *phi,
                           double *out) noexcept nogil
cdef void weighted_rls_update_c(double *theta, double *cov, const double *phi, const double *y,
                                double weight, double forgetting,
                                double max_trace) noexcept nogil
