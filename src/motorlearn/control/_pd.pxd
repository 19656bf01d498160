# Eq. 3.6 as a C function, for the control loop: ``from motorlearn.control._pd cimport pd_torque``.
# Kp, Kd (2, 2) row-major [N·m/rad, N·m·s/rad]; q_d, qd_d, q, qd (2,) [rad, rad/s]; out (2,) [N·m].

cdef void pd_torque(const double *Kp, const double *Kd, const double *q_d, const double *qd_d,
                    const double *q, const double *qd, double *out) noexcept nogil
