# The arm's kernels (eq. 2.1) as C functions, for the plant, the loop and the learners that
# cimport them: ``from motorlearn.arm._kernels cimport ArmTerms, arm_terms``. ``par`` is the
# (10,) parameter array of TwoLinkArm.params_array() (layout ARM_PARAM_LAYOUT); SI units.

cdef struct ArmTerms:
    double px, py                   # hand position [m]
    double j11, j12, j21, j22       # hand Jacobian ∂p/∂θ [m/rad]
    double d11, d12, d21, d22       # its time derivative J̇ [m/(rad·s)]
    double i11, i12, i22            # inertia matrix I(θ) (symmetric) [kg·m²]
    double c11, c12, c21, c22       # Coriolis/centripetal matrix C(θ, θ̇) [kg·m²/s]

cdef void arm_fk(const double *par, double q1, double q2, double *px,
                 double *py) noexcept nogil
cdef void arm_jacobian(const double *par, double q1, double q2, double *j) noexcept nogil
cdef void arm_jacobian_dot(const double *par, double q1, double q2, double qd1, double qd2,
                           double *d) noexcept nogil
cdef void arm_inertia(const double *par, double q2, double *i) noexcept nogil
cdef void arm_coriolis(const double *par, double q2, double qd1, double qd2,
                       double *c) noexcept nogil
cdef void arm_terms(const double *par, double q1, double q2, double qd1, double qd2,
                    ArmTerms *t) noexcept nogil
cdef bint arm_ik(const double *par, double px, double py, double elbow_sign, double *q1,
                 double *q2) noexcept nogil
cdef void ik_rows(const double *par, const double *p, Py_ssize_t n, double elbow_sign,
                  double *q) noexcept nogil
cdef Py_ssize_t joint_trajectory_rows(const double *par, const double *p, const double *v,
                                      const double *a, Py_ssize_t n, double elbow_sign,
                                      double *q, double *qd, double *qdd,
                                      double *min_s2) noexcept nogil
