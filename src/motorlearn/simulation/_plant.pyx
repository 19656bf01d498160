"""The plant's kernels (eqs. 2.1 and 3.1; see :mod:`motorlearn.simulation.plant`): C
functions (``_plant.pxd``) and their Python wrappers over float64 C-contiguous arrays."""

from motorlearn.arm._kernels cimport ArmTerms, arm_terms

import numpy as np


cdef void coupled_dynamics(const double *par, const double *M, const double *B,
                           const double *K, const double *rest, double tau0, double tau1,
                           double q1, double q2, double w1, double w2,
                           double *r) noexcept nogil:
    """Joint and hand accelerations of the coupled arm + environment at one state:
    r[0:10] = (θ̈₁, θ̈₂, p_x, p_y, v_x, v_y, a_x, a_y, F_x, F_y) in SI units."""
    cdef ArmTerms t
    arm_terms(par, q1, q2, w1, w2, &t)
    cdef double vx = t.j11 * w1 + t.j12 * w2
    cdef double vy = t.j21 * w1 + t.j22 * w2
    cdef double jdx = t.d11 * w1 + t.d12 * w2  # J̇ θ̇
    cdef double jdy = t.d21 * w1 + t.d22 * w2
    cdef double ex = t.px - rest[0]
    cdef double ey = t.py - rest[1]
    # environment force without the inertial term: M J̇θ̇ + B v + K (p − p₀)
    cdef double gx = M[0] * jdx + M[1] * jdy + B[0] * vx + B[1] * vy + K[0] * ex + K[1] * ey
    cdef double gy = M[2] * jdx + M[3] * jdy + B[2] * vx + B[3] * vy + K[2] * ex + K[3] * ey
    # MJ (2x2) then JᵀMJ
    cdef double mj11 = M[0] * t.j11 + M[1] * t.j21
    cdef double mj12 = M[0] * t.j12 + M[1] * t.j22
    cdef double mj21 = M[2] * t.j11 + M[3] * t.j21
    cdef double mj22 = M[2] * t.j12 + M[3] * t.j22
    cdef double a11 = t.i11 + t.j11 * mj11 + t.j21 * mj21
    cdef double a12 = t.i12 + t.j11 * mj12 + t.j21 * mj22
    cdef double a21 = t.i12 + t.j12 * mj11 + t.j22 * mj21
    cdef double a22 = t.i22 + t.j12 * mj12 + t.j22 * mj22
    cdef double b1 = tau0 - (t.c11 * w1 + t.c12 * w2) - (t.j11 * gx + t.j21 * gy)
    cdef double b2 = tau1 - (t.c21 * w1 + t.c22 * w2) - (t.j12 * gx + t.j22 * gy)
    cdef double det = a11 * a22 - a12 * a21
    cdef double qdd1 = (a22 * b1 - a12 * b2) / det
    cdef double qdd2 = (-a21 * b1 + a11 * b2) / det
    cdef double ax = t.j11 * qdd1 + t.j12 * qdd2 + jdx
    cdef double ay = t.j21 * qdd1 + t.j22 * qdd2 + jdy
    r[0] = qdd1
    r[1] = qdd2
    r[2] = t.px
    r[3] = t.py
    r[4] = vx
    r[5] = vy
    r[6] = ax
    r[7] = ay
    r[8] = M[0] * ax + M[1] * ay + gx - (M[0] * jdx + M[1] * jdy)
    r[9] = M[2] * ax + M[3] * ay + gy - (M[2] * jdx + M[3] * jdy)


cdef inline void _substep(double *state, double tau0, double tau1, double h, const double *par,
                          const double *M, const double *B, const double *K,
                          const double *rest, long method) noexcept nogil:
    cdef double q1 = state[0]
    cdef double q2 = state[1]
    cdef double w1 = state[2]
    cdef double w2 = state[3]
    cdef double r[10]
    cdef double k1a, k1b, k2a, k2b, k3a, k3b, k4a, k4b
    cdef double q1b, q2b, w1b, w2b, q1c, q2c, w1c, w2c, q1d, q2d, w1d, w2d, w1n, w2n
    if method == 0:  # RK4
        coupled_dynamics(par, M, B, K, rest, tau0, tau1, q1, q2, w1, w2, r)
        k1a = r[0]
        k1b = r[1]
        q1b = q1 + 0.5 * h * w1
        q2b = q2 + 0.5 * h * w2
        w1b = w1 + 0.5 * h * k1a
        w2b = w2 + 0.5 * h * k1b
        coupled_dynamics(par, M, B, K, rest, tau0, tau1, q1b, q2b, w1b, w2b, r)
        k2a = r[0]
        k2b = r[1]
        q1c = q1 + 0.5 * h * w1b
        q2c = q2 + 0.5 * h * w2b
        w1c = w1 + 0.5 * h * k2a
        w2c = w2 + 0.5 * h * k2b
        coupled_dynamics(par, M, B, K, rest, tau0, tau1, q1c, q2c, w1c, w2c, r)
        k3a = r[0]
        k3b = r[1]
        q1d = q1 + h * w1c
        q2d = q2 + h * w2c
        w1d = w1 + h * k3a
        w2d = w2 + h * k3b
        coupled_dynamics(par, M, B, K, rest, tau0, tau1, q1d, q2d, w1d, w2d, r)
        k4a = r[0]
        k4b = r[1]
        state[0] = q1 + h / 6.0 * (w1 + 2.0 * w1b + 2.0 * w1c + w1d)
        state[1] = q2 + h / 6.0 * (w2 + 2.0 * w2b + 2.0 * w2c + w2d)
        state[2] = w1 + h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        state[3] = w2 + h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    elif method == 1:  # semi-implicit (symplectic) Euler
        coupled_dynamics(par, M, B, K, rest, tau0, tau1, q1, q2, w1, w2, r)
        w1n = w1 + h * r[0]
        w2n = w2 + h * r[1]
        state[0] = q1 + h * w1n
        state[1] = q2 + h * w2n
        state[2] = w1n
        state[3] = w2n
    else:  # explicit Euler
        coupled_dynamics(par, M, B, K, rest, tau0, tau1, q1, q2, w1, w2, r)
        state[0] = q1 + h * w1
        state[1] = q2 + h * w2
        state[2] = w1 + h * r[0]
        state[3] = w2 + h * r[1]


cdef void hand_measurements(const double *state, double tau0, double tau1, const double *par,
                            const double *M, const double *B, const double *K,
                            const double *rest, double *out) noexcept nogil:
    """Write [p, v, a, F] (8,) at ``state`` under torque (tau0, tau1) into ``out``."""
    cdef double r[10]
    cdef int i
    coupled_dynamics(par, M, B, K, rest, tau0, tau1, state[0], state[1], state[2], state[3], r)
    for i in range(8):
        out[i] = r[2 + i]


cdef void plant_step(double *state, const double *tau, double dt, const double *par,
                     const double *M, const double *B, const double *K, const double *rest,
                     long method_id, long substeps, double *out) noexcept nogil:
    """Advance ``state`` by dt [s] under the constant torque ``tau`` (2,) [N·m] in ``substeps``
    sub-steps of the integrator ``method_id`` and write the hand's [p, v, a, F] at the end of
    the step into ``out``."""
    cdef double h = dt / <double>substeps
    cdef double tau0 = tau[0]
    cdef double tau1 = tau[1]
    cdef long k
    for k in range(substeps):
        _substep(state, tau0, tau1, h, par, M, B, K, rest, method_id)
    hand_measurements(state, tau0, tau1, par, M, B, K, rest, out)


# ----------------------------------------------------------------------------------------------
# Python wrappers
# ----------------------------------------------------------------------------------------------
cdef inline void _check(str name, Py_ssize_t got, Py_ssize_t want) except *:
    if got != want:
        raise ValueError(f"{name}: expected {want} values, got {got}")


cdef inline void _check_env(const double[::1] par, const double[:, ::1] M,
                            const double[:, ::1] B, const double[:, ::1] K,
                            const double[::1] rest) except *:
    _check("arm_params", par.shape[0], 10)
    _check("env_M", M.shape[0] * M.shape[1], 4)
    _check("env_B", B.shape[0] * B.shape[1], 4)
    _check("env_K", K.shape[0] * K.shape[1], 4)
    _check("env_rest", rest.shape[0], 2)


def py_plant_step(double[::1] state, const double[::1] tau, double dt,
                  const double[::1] arm_params, const double[:, ::1] env_M,
                  const double[:, ::1] env_B, const double[:, ::1] env_K,
                  const double[::1] env_rest, long method_id, long substeps,
                  double[::1] out):
    """Advance ``state`` (4,) by dt under the constant torque ``tau`` (2,) and write the
    hand's [p, v, a, F] at the end of the step into ``out`` (8,) (see the module docstring of
    :mod:`motorlearn.simulation.plant`)."""
    _check_env(arm_params, env_M, env_B, env_K, env_rest)
    _check("state", state.shape[0], 4)
    _check("tau", tau.shape[0], 2)
    _check("out", out.shape[0], 8)
    if substeps < 1:
        raise ValueError(f"substeps: expected an integer >= 1, got {substeps}")
    plant_step(&state[0], &tau[0], dt, &arm_params[0], &env_M[0, 0], &env_B[0, 0],
               &env_K[0, 0], &env_rest[0], method_id, substeps, &out[0])


def py_hand_measurements(const double[::1] state, double tau0, double tau1,
                         const double[::1] par, const double[:, ::1] M, const double[:, ::1] B,
                         const double[:, ::1] K, const double[::1] rest, double[::1] out):
    """Write [p, v, a, F] (8,) at ``state`` (4,) under torque (tau0, tau1) into ``out``."""
    _check_env(par, M, B, K, rest)
    _check("state", state.shape[0], 4)
    _check("out", out.shape[0], 8)
    hand_measurements(&state[0], tau0, tau1, &par[0], &M[0, 0], &B[0, 0], &K[0, 0], &rest[0],
                      &out[0])


def py_coupled_dynamics(const double[::1] par, const double[:, ::1] M, const double[:, ::1] B,
                        const double[:, ::1] K, const double[::1] rest, double tau0,
                        double tau1, double q1, double q2, double w1, double w2):
    """(θ̈₁, θ̈₂, p_x, p_y, v_x, v_y, a_x, a_y, F_x, F_y) of the coupled plant at one state."""
    _check_env(par, M, B, K, rest)
    cdef double r[10]
    coupled_dynamics(&par[0], &M[0, 0], &B[0, 0], &K[0, 0], &rest[0], tau0, tau1, q1, q2, w1,
                     w2, r)
    return tuple([r[i] for i in range(10)])


def plant_rollout(double[::1] state, const double[:, ::1] taus, double dt,
                  const double[::1] arm_params, const double[:, ::1] env_M,
                  const double[:, ::1] env_B, const double[:, ::1] env_K,
                  const double[::1] env_rest, long method_id, long substeps,
                  double[:, ::1] states_out, double[:, ::1] out):
    """Open-loop rollout: apply taus[k] (N, 2) over step k; states_out (N, 4) and out (N, 8)
    receive the state and [p, v, a, F] at the end of each step. ``state`` is advanced."""
    _check_env(arm_params, env_M, env_B, env_K, env_rest)
    _check("state", state.shape[0], 4)
    cdef Py_ssize_t n = taus.shape[0], k
    cdef int i
    _check("taus", taus.shape[1], 2)
    _check("states_out", states_out.shape[0] * states_out.shape[1], 4 * n)
    _check("out", out.shape[0] * out.shape[1], 8 * n)
    if substeps < 1:
        raise ValueError(f"substeps: expected an integer >= 1, got {substeps}")
    with nogil:
        for k in range(n):
            plant_step(&state[0], &taus[k, 0], dt, &arm_params[0], &env_M[0, 0], &env_B[0, 0],
                       &env_K[0, 0], &env_rest[0], method_id, substeps, &out[k, 0])
            for i in range(4):
                states_out[k, i] = state[i]


def forward_dynamics_batch(const double[::1] par, const double[:, ::1] M,
                           const double[:, ::1] B, const double[:, ::1] K,
                           const double[::1] rest, const double[:, ::1] q,
                           const double[:, ::1] qd, const double[:, ::1] tau):
    """θ̈ (N, 2) of the coupled plant at states (q, qd) under torques tau, each (N, 2)."""
    _check_env(par, M, B, K, rest)
    cdef Py_ssize_t n = q.shape[0], i
    _check("qd", qd.shape[0], n)
    _check("tau", tau.shape[0], n)
    out = np.empty((n, 2))
    cdef double[:, ::1] o = out
    cdef double r[10]
    for i in range(n):
        coupled_dynamics(&par[0], &M[0, 0], &B[0, 0], &K[0, 0], &rest[0], tau[i, 0], tau[i, 1],
                         q[i, 0], q[i, 1], qd[i, 0], qd[i, 1], r)
        o[i, 0] = r[0]
        o[i, 1] = r[1]
    return out


cdef void inverse_dynamics(const double *par, const double *M, const double *B,
                           const double *K, const double *rest, double q1, double q2,
                           double w1, double w2, double a1, double a2,
                           double *out) noexcept nogil:
    """Torques τ (2,) [N·m] that produce θ̈ = (a1, a2) at (q, qd) on the coupled plant."""
    cdef ArmTerms t
    arm_terms(par, q1, q2, w1, w2, &t)
    cdef double vx = t.j11 * w1 + t.j12 * w2
    cdef double vy = t.j21 * w1 + t.j22 * w2
    cdef double ax = t.j11 * a1 + t.j12 * a2 + t.d11 * w1 + t.d12 * w2
    cdef double ay = t.j21 * a1 + t.j22 * a2 + t.d21 * w1 + t.d22 * w2
    cdef double ex = t.px - rest[0]
    cdef double ey = t.py - rest[1]
    cdef double fx = M[0] * ax + M[1] * ay + B[0] * vx + B[1] * vy + K[0] * ex + K[1] * ey
    cdef double fy = M[2] * ax + M[3] * ay + B[2] * vx + B[3] * vy + K[2] * ex + K[3] * ey
    out[0] = t.i11 * a1 + t.i12 * a2 + t.c11 * w1 + t.c12 * w2 + t.j11 * fx + t.j21 * fy
    out[1] = t.i12 * a1 + t.i22 * a2 + t.c21 * w1 + t.c22 * w2 + t.j12 * fx + t.j22 * fy


def inverse_dynamics_batch(const double[::1] par, const double[:, ::1] M,
                           const double[:, ::1] B, const double[:, ::1] K,
                           const double[::1] rest, const double[:, ::1] q,
                           const double[:, ::1] qd, const double[:, ::1] qdd):
    """Torques τ (N, 2) [N·m] that produce θ̈ = qdd at (q, qd) on the coupled plant:
    τ = I θ̈ + C θ̇ + Jᵀ F with F = M p̈ + B ṗ + K (p − p₀), p̈ = J θ̈ + J̇ θ̇."""
    _check_env(par, M, B, K, rest)
    cdef Py_ssize_t n = q.shape[0], i
    _check("qd", qd.shape[0], n)
    _check("qdd", qdd.shape[0], n)
    out = np.empty((n, 2))
    cdef double[:, ::1] o = out
    for i in range(n):
        inverse_dynamics(&par[0], &M[0, 0], &B[0, 0], &K[0, 0], &rest[0], q[i, 0], q[i, 1],
                         qd[i, 0], qd[i, 1], qdd[i, 0], qdd[i, 1], &o[i, 0])
    return out


def clock_after(double t, double dt, long n_steps):
    """t + dt added n_steps times, one addition at a time: the clock of n_steps calls of
    ``Plant.step`` with their rounding [s]."""
    cdef long k
    for k in range(n_steps):
        t += dt
    return t
