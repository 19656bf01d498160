"""The Ornstein-Uhlenbeck recursions of :mod:`motorlearn.trajectory.ornstein_uhlenbeck` (eq. 3.3)."""


def ou_recursion(double[:, ::1] x, double phi, double s, double mu, const double[:, ::1] noise):
    """x[k+1] = mu + phi (x[k] − mu) + s noise[k] in place, x (n, d), noise (n−1, d)."""
    cdef Py_ssize_t n = x.shape[0], d = x.shape[1], k, j
    if n > 1 and (noise.shape[0] < n - 1 or noise.shape[1] != d):
        raise ValueError(f"noise: expected shape ({n - 1}, {d}), got "
                         f"({noise.shape[0]}, {noise.shape[1]})")
    with nogil:
        for k in range(n - 1):
            for j in range(d):
                x[k + 1, j] = mu + phi * (x[k, j] - mu) + s * noise[k, j]


def tethered_segment(double[::1] state, Py_ssize_t n, double dt, double phi, double s,
                     double mu, double kp, double kv, double cx, double cy,
                     const double[:, ::1] noise, double[:, ::1] pos, double[:, ::1] vel,
                     double[:, ::1] acc):
    """Extend a tethered OU trajectory by n samples from ``state`` = [a_OU,x, a_OU,y, v_x, v_y,
    p_x, p_y] (the last accepted sample). Writes pos, vel, acc (n, 2) and the new state into
    ``state``. noise (n, 2) standard normals."""
    if state.shape[0] != 6:
        raise ValueError(f"state: expected 6 values, got {state.shape[0]}")
    for name, a in (("noise", noise), ("pos", pos), ("vel", vel), ("acc", acc)):
        if a.shape[0] < n or a.shape[1] != 2:
            raise ValueError(f"{name}: expected shape ({n}, 2), got ({a.shape[0]}, {a.shape[1]})")
    cdef double ax_ou = state[0]
    cdef double ay_ou = state[1]
    cdef double vx = state[2]
    cdef double vy = state[3]
    cdef double px = state[4]
    cdef double py = state[5]
    cdef double a_x, a_y
    cdef Py_ssize_t k
    with nogil:
        for k in range(n):
            # acceleration of the previous sample (ZOH over the step), then advance
            a_x = ax_ou - kp * (px - cx) - kv * vx
            a_y = ay_ou - kp * (py - cy) - kv * vy
            px = px + vx * dt + 0.5 * a_x * dt * dt
            py = py + vy * dt + 0.5 * a_y * dt * dt
            vx = vx + a_x * dt
            vy = vy + a_y * dt
            ax_ou = mu + phi * (ax_ou - mu) + s * noise[k, 0]
            ay_ou = mu + phi * (ay_ou - mu) + s * noise[k, 1]
            pos[k, 0] = px
            pos[k, 1] = py
            vel[k, 0] = vx
            vel[k, 1] = vy
            acc[k, 0] = ax_ou - kp * (px - cx) - kv * vx
            acc[k, 1] = ay_ou - kp * (py - cy) - kv * vy
    state[0] = ax_ou
    state[1] = ay_ou
    state[2] = vx
    state[3] = vy
    state[4] = px
    state[5] = py
