"""Eq. 3.6, τ_FB = K_p (q_d − q) + K_d (qd_d − qd), as a C function (``_pd.pxd``) and its
Python wrapper."""


cdef void pd_torque(const double *Kp, const double *Kd, const double *q_d, const double *qd_d,
                    const double *q, const double *qd, double *out) noexcept nogil:
    """Write τ_FB = K_p (q_d − q) + K_d (qd_d − qd) (eq. 3.6) [N·m] into ``out`` (2,)."""
    cdef double e0 = q_d[0] - q[0]
    cdef double e1 = q_d[1] - q[1]
    cdef double f0 = qd_d[0] - qd[0]
    cdef double f1 = qd_d[1] - qd[1]
    out[0] = Kp[0] * e0 + Kp[1] * e1 + Kd[0] * f0 + Kd[1] * f1
    out[1] = Kp[2] * e0 + Kp[3] * e1 + Kd[2] * f0 + Kd[3] * f1


def py_pd_torque(const double[:, ::1] Kp, const double[:, ::1] Kd, const double[::1] q_d,
                 const double[::1] qd_d, const double[::1] q, const double[::1] qd,
                 double[::1] out):
    """Write τ_FB = K_p (q_d − q) + K_d (qd_d − qd) (eq. 3.6) [N·m] into ``out`` (2,);
    Kp, Kd (2, 2), the others (2,) float64."""
    if Kp.shape[0] != 2 or Kp.shape[1] != 2 or Kd.shape[0] != 2 or Kd.shape[1] != 2:
        raise ValueError("Kp, Kd: expected (2, 2) arrays")
    for name, v in (("q_d", q_d), ("qd_d", qd_d), ("q", q), ("qd", qd), ("out", out)):
        if v.shape[0] != 2:
            raise ValueError(f"{name}: expected shape (2,), got ({v.shape[0]},)")
    pd_torque(&Kp[0, 0], &Kd[0, 0], &q_d[0], &qd_d[0], &q[0], &qd[0], &out[0])
