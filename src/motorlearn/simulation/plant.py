"""The plant: the two-link arm coupled to a linear environment at the hand.

Equations (Lonini et al. 2009, eqs. 2.1 and 3.1). With the hand p = f(θ), ṗ = J θ̇,
p̈ = J θ̈ + J̇ θ̇ and the environment F = M p̈ + B ṗ + K (p − p₀) (force by the hand),

    I(θ) θ̈ + C(θ, θ̇) θ̇ = τ − Jᵀ F
⇔  (I(θ) + JᵀMJ) θ̈ = τ − C θ̇ − Jᵀ (M J̇ θ̇ + B ṗ + K (p − p₀)),

solved exactly (a 2×2 linear system) at every evaluation of the dynamics: the object's mass
couples into the arm's inertia; no force is taken from a previous step.

Compiled kernel (numba), called once per control step by the control loop (``motorlearn.loop``)::

    plant_step(arm, state, tau, dt, arm_params, env_M, env_B, env_K, env_rest,
               method_id, substeps, out) -> None

    arm         the arm's entry points (motorlearn.arm.two_link.ARM_KERNELS), first-class
                functions: the arm's terms of eq. 2.1 come from arm/two_link.py's cache.
    state       (4,) float64, in/out: [θ₁, θ₂, θ̇₁, θ̇₂] [rad, rad/s]; overwritten with the
                state at t + dt.
    tau         (2,) float64: joint torques [N·m] (shoulder, elbow), held constant over dt.
    dt          float: step [s].
    arm_params  (10,) float64: TwoLinkArm.params_array() (layout ARM_PARAM_LAYOUT).
    env_M, env_B, env_K  (2, 2) float64: the environment's matrices [kg, N·s/m, N/m].
    env_rest    (2,) float64: spring rest point p₀ [m].
    method_id   int: integrator id (motorlearn.simulation.integrators.METHODS).
    substeps    int ≥ 1: sub-steps of dt/substeps per step.
    out         (8,) float64, out: [p_x, p_y, v_x, v_y, a_x, a_y, F_x, F_y] at t + dt: hand
                position [m], velocity [m/s], acceleration [m/s²] and interaction force [N]
                (force by the hand on the environment) evaluated at the new state with the
                same torque τ (the torque still applied at the end of the zero-order hold).

Under NUMBA_DISABLE_JIT=1 the same functions run as plain Python.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, types

from motorlearn.arm.two_link import ARM_KERNELS, ARM_KERNELS_TYPE, TwoLinkArm
from motorlearn.environment.base import Environment
from motorlearn.errors import PlantDiverged
from motorlearn.simulation.integrators import METHODS
from motorlearn.simulation.integrators import method_id as _method_id

OUT_LAYOUT: tuple[str, ...] = ("p_x", "p_y", "v_x", "v_y", "a_x", "a_y", "F_x", "F_y")
"""Order of the entries of ``out`` written by :func:`plant_step`."""


@njit(cache=True)
def coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, q1, q2, w1, w2):
    """Joint and hand accelerations of the coupled arm + environment at one state.

    ``arm`` is the arm's entry points (:data:`motorlearn.arm.two_link.ARM_KERNELS`, first-class
    functions). Returns (θ̈₁, θ̈₂, p_x, p_y, v_x, v_y, a_x, a_y, F_x, F_y) in SI units."""
    (px, py, j11, j12, j21, j22, d11, d12, d21, d22, i11, i12, i22,
     c11, c12, c21, c22) = arm[0][0](par, q1, q2, w1, w2)  # fmt: skip
    vx = j11 * w1 + j12 * w2
    vy = j21 * w1 + j22 * w2
    jdx = d11 * w1 + d12 * w2  # J̇ θ̇
    jdy = d21 * w1 + d22 * w2
    ex = px - rest[0]
    ey = py - rest[1]
    # environment force without the inertial term: M J̇θ̇ + B v + K (p − p₀)
    gx = M[0, 0] * jdx + M[0, 1] * jdy + B[0, 0] * vx + B[0, 1] * vy + K[0, 0] * ex + K[0, 1] * ey
    gy = M[1, 0] * jdx + M[1, 1] * jdy + B[1, 0] * vx + B[1, 1] * vy + K[1, 0] * ex + K[1, 1] * ey
    # MJ (2x2) then JᵀMJ
    mj11 = M[0, 0] * j11 + M[0, 1] * j21
    mj12 = M[0, 0] * j12 + M[0, 1] * j22
    mj21 = M[1, 0] * j11 + M[1, 1] * j21
    mj22 = M[1, 0] * j12 + M[1, 1] * j22
    a11 = i11 + j11 * mj11 + j21 * mj21
    a12 = i12 + j11 * mj12 + j21 * mj22
    a21 = i12 + j12 * mj11 + j22 * mj21
    a22 = i22 + j12 * mj12 + j22 * mj22
    b1 = tau0 - (c11 * w1 + c12 * w2) - (j11 * gx + j21 * gy)
    b2 = tau1 - (c21 * w1 + c22 * w2) - (j12 * gx + j22 * gy)
    det = a11 * a22 - a12 * a21
    qdd1 = (a22 * b1 - a12 * b2) / det
    qdd2 = (-a21 * b1 + a11 * b2) / det
    ax = j11 * qdd1 + j12 * qdd2 + jdx
    ay = j21 * qdd1 + j22 * qdd2 + jdy
    fx = M[0, 0] * ax + M[0, 1] * ay + gx - (M[0, 0] * jdx + M[0, 1] * jdy)
    fy = M[1, 0] * ax + M[1, 1] * ay + gy - (M[1, 0] * jdx + M[1, 1] * jdy)
    return qdd1, qdd2, px, py, vx, vy, ax, ay, fx, fy


@njit(cache=True)
def _substep(arm, state, tau0, tau1, h, par, M, B, K, rest, method):
    q1 = state[0]
    q2 = state[1]
    w1 = state[2]
    w2 = state[3]
    if method == 0:  # RK4
        k1a, k1b = coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, q1, q2, w1, w2)[:2]
        q1b = q1 + 0.5 * h * w1
        q2b = q2 + 0.5 * h * w2
        w1b = w1 + 0.5 * h * k1a
        w2b = w2 + 0.5 * h * k1b
        k2a, k2b = coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, q1b, q2b, w1b, w2b)[:2]
        q1c = q1 + 0.5 * h * w1b
        q2c = q2 + 0.5 * h * w2b
        w1c = w1 + 0.5 * h * k2a
        w2c = w2 + 0.5 * h * k2b
        k3a, k3b = coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, q1c, q2c, w1c, w2c)[:2]
        q1d = q1 + h * w1c
        q2d = q2 + h * w2c
        w1d = w1 + h * k3a
        w2d = w2 + h * k3b
        k4a, k4b = coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, q1d, q2d, w1d, w2d)[:2]
        state[0] = q1 + h / 6.0 * (w1 + 2.0 * w1b + 2.0 * w1c + w1d)
        state[1] = q2 + h / 6.0 * (w2 + 2.0 * w2b + 2.0 * w2c + w2d)
        state[2] = w1 + h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        state[3] = w2 + h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    elif method == 1:  # semi-implicit (symplectic) Euler
        a1, a2 = coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, q1, q2, w1, w2)[:2]
        w1n = w1 + h * a1
        w2n = w2 + h * a2
        state[0] = q1 + h * w1n
        state[1] = q2 + h * w2n
        state[2] = w1n
        state[3] = w2n
    else:  # explicit Euler
        a1, a2 = coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, q1, q2, w1, w2)[:2]
        state[0] = q1 + h * w1
        state[1] = q2 + h * w2
        state[2] = w1 + h * a1
        state[3] = w2 + h * a2


@njit(cache=True)
def hand_measurements(arm, state, tau0, tau1, par, M, B, K, rest, out):
    """Write [p, v, a, F] (8,) at ``state`` under torque (tau0, tau1) into ``out``."""
    r = coupled_dynamics(arm, par, M, B, K, rest, tau0, tau1, state[0], state[1], state[2],
                         state[3])  # fmt: skip
    for i in range(8):
        out[i] = r[2 + i]


@njit(cache=True)
def plant_step(arm, state, tau, dt, arm_params, env_M, env_B, env_K, env_rest, method_id, substeps,
               out):  # fmt: skip
    """Advance ``state`` by dt under the constant torque ``tau`` and write the hand's
    [p, v, a, F] at the end of the step into ``out`` (see the module docstring)."""
    h = dt / substeps
    tau0 = tau[0]
    tau1 = tau[1]
    for _ in range(substeps):
        _substep(arm, state, tau0, tau1, h, arm_params, env_M, env_B, env_K, env_rest, method_id)
    hand_measurements(arm, state, tau0, tau1, arm_params, env_M, env_B, env_K, env_rest, out)


_f8_1 = types.float64[::1]
_f8_2 = types.float64[:, ::1]
PLANT_STEP_SIGNATURE = types.none(ARM_KERNELS_TYPE, _f8_1, _f8_1, types.float64, _f8_1, _f8_2, _f8_2, _f8_2, _f8_1,
                                  types.int64, types.int64, _f8_1)  # fmt: skip
HAND_MEASUREMENTS_SIGNATURE = types.none(ARM_KERNELS_TYPE, _f8_1, types.float64, types.float64, _f8_1, _f8_2,
                                         _f8_2, _f8_2, _f8_1, _f8_1)  # fmt: skip


@njit(PLANT_STEP_SIGNATURE, cache=True)
def plant_step_entry(arm, state, tau, dt, arm_params, env_M, env_B, env_K, env_rest, method_id,
                     substeps, out):  # fmt: skip
    """:func:`plant_step` with an explicit signature (C-contiguous float64 arrays, int64 ids):
    the entry point other files' kernels call, as a first-class function. numba caches a
    kernel with copies of the kernels it calls directly, keyed on its own file only; called
    through this pointer, the plant's code stays in this file's cache, which numba
    invalidates when this file changes. ``arm`` is the arm's entry points
    (:data:`~motorlearn.arm.two_link.ARM_KERNELS`), reached the same way."""
    plant_step(arm, state, tau, dt, arm_params, env_M, env_B, env_K, env_rest, method_id, substeps,
               out)  # fmt: skip


@njit(HAND_MEASUREMENTS_SIGNATURE, cache=True)
def hand_measurements_entry(arm, state, tau0, tau1, par, M, B, K, rest, out):
    """:func:`hand_measurements` with an explicit signature (see :func:`plant_step_entry`)."""
    hand_measurements(arm, state, tau0, tau1, par, M, B, K, rest, out)


@njit(cache=True)
def _clock_after(t, dt, n_steps):
    """t + dt added n_steps times, one addition at a time: the clock of n_steps calls of
    ``Plant.step`` with their rounding [s]."""
    for _ in range(n_steps):
        t += dt
    return t


@njit(cache=True)
def plant_rollout(
    arm, state, taus, dt, arm_params, env_M, env_B, env_K, env_rest, method_id, substeps, states_out, out
):
    """Open-loop rollout: apply taus[k] (N, 2) over step k; states_out (N, 4) and out (N, 8)
    receive the state and [p, v, a, F] at the end of each step. ``state`` is advanced."""
    for k in range(taus.shape[0]):
        plant_step(
            arm,
            state,
            taus[k],
            dt,
            arm_params,
            env_M,
            env_B,
            env_K,
            env_rest,
            method_id,
            substeps,
            out[k],
        )
        for i in range(4):
            states_out[k, i] = state[i]


@njit(cache=True)
def forward_dynamics_batch(arm, par, M, B, K, rest, q, qd, tau):
    """θ̈ (N, 2) of the coupled plant at states (q, qd) under torques tau, each (N, 2)."""
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        r = coupled_dynamics(
            arm, par, M, B, K, rest, tau[i, 0], tau[i, 1], q[i, 0], q[i, 1], qd[i, 0], qd[i, 1]
        )
        out[i, 0] = r[0]
        out[i, 1] = r[1]
    return out


@njit(cache=True)
def inverse_dynamics_batch(arm, par, M, B, K, rest, q, qd, qdd):
    """Torques τ (N, 2) [N·m] that produce θ̈ = qdd at (q, qd) on the coupled plant:
    τ = I θ̈ + C θ̇ + Jᵀ F with F = M p̈ + B ṗ + K (p − p₀), p̈ = J θ̈ + J̇ θ̇."""
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        q1 = q[i, 0]
        q2 = q[i, 1]
        w1 = qd[i, 0]
        w2 = qd[i, 1]
        a1 = qdd[i, 0]
        a2 = qdd[i, 1]
        (px, py, j11, j12, j21, j22, d11, d12, d21, d22, i11, i12, i22,
         c11, c12, c21, c22) = arm[0][0](par, q1, q2, w1, w2)  # fmt: skip
        vx = j11 * w1 + j12 * w2
        vy = j21 * w1 + j22 * w2
        ax = j11 * a1 + j12 * a2 + d11 * w1 + d12 * w2
        ay = j21 * a1 + j22 * a2 + d21 * w1 + d22 * w2
        ex = px - rest[0]
        ey = py - rest[1]
        fx = M[0, 0] * ax + M[0, 1] * ay + B[0, 0] * vx + B[0, 1] * vy + K[0, 0] * ex + K[0, 1] * ey
        fy = M[1, 0] * ax + M[1, 1] * ay + B[1, 0] * vx + B[1, 1] * vy + K[1, 0] * ex + K[1, 1] * ey
        out[i, 0] = i11 * a1 + i12 * a2 + c11 * w1 + c12 * w2 + j11 * fx + j21 * fy
        out[i, 1] = i12 * a1 + i22 * a2 + c21 * w1 + c22 * w2 + j12 * fx + j22 * fy
    return out


def _pair(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (2,) float array, got {value!r}") from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite (2,) array, got {value!r}")
    return arr


class Plant:
    """Arm + environment, integrated with a fixed step (eqs. 2.1, 3.1; see the module docstring).

    Parameters
    ----------
    arm:
        The :class:`~motorlearn.arm.TwoLinkArm`.
    environment:
        The :class:`~motorlearn.environment.Environment` at the hand (F = force by the hand).
    dt:
        Control step [s] (default 1 ms); the torque is held constant over it.
    method:
        Integrator, one of ``integrators.METHODS`` (default ``"rk4"``).
    substeps:
        Integration sub-steps per control step (default 1).

    After :meth:`reset` the arm is at rest at the given state; ``hand_*`` and
    ``interaction_force`` are then evaluated with zero torque.
    """

    def __init__(
        self,
        arm: TwoLinkArm,
        environment: Environment,
        dt: float = 1e-3,
        method: str = "rk4",
        substeps: int = 1,
    ) -> None:
        if not isinstance(arm, TwoLinkArm):
            raise ValueError(f"arm must be a TwoLinkArm, got {arm!r}")
        if not isinstance(environment, Environment):
            raise ValueError(f"environment must be an Environment, got {environment!r}")
        try:
            dtf = float(dt)
        except (TypeError, ValueError):
            raise ValueError(f"dt must be a number [s], got {dt!r}") from None
        if not math.isfinite(dtf) or dtf <= 0.0:
            raise ValueError(f"dt must be finite and > 0 [s], got {dt!r}")
        mid = _method_id(method)
        if (
            isinstance(substeps, bool)
            or not isinstance(substeps, (int, np.integer))
            or substeps < 1
        ):
            raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.arm = arm
        self.dt = dtf
        self.method = method
        self.method_id = mid
        self.substeps = int(substeps)
        # contiguous float64 arrays for the kernels (kept in sync by the ``environment`` setter)
        self.arm_params = arm.params_array()
        self.env_M = np.zeros((2, 2))
        self.env_B = np.zeros((2, 2))
        self.env_K = np.zeros((2, 2))
        self.env_rest = np.zeros(2)
        self._environment = environment
        self._load_environment(environment)
        self._state = np.zeros(4)
        self._out = np.zeros(8)
        self._tau = np.zeros(2)
        self._time = 0.0
        self.reset(arm.inverse_kinematics(self._default_hand()), (0.0, 0.0))

    def _default_hand(self) -> np.ndarray:
        rmin, rmax = self.arm.reach_limits
        return self.arm.shoulder + np.array([0.0, 0.5 * (rmin + rmax)])

    # -- environment -----------------------------------------------------------------------
    @property
    def environment(self) -> Environment:
        """The environment at the hand. Assigning a new one (e.g. switching objects between
        movements) updates the kernel arrays ``env_M, env_B, env_K, env_rest`` in place and
        re-evaluates the hand measurements at the current state and torque."""
        return self._environment

    @environment.setter
    def environment(self, env: Environment) -> None:
        if not isinstance(env, Environment):
            raise ValueError(f"environment must be an Environment, got {env!r}")
        self._environment = env
        self._load_environment(env)
        hand_measurements(
            ARM_KERNELS,
            self._state,
            self._tau[0],
            self._tau[1],
            self.arm_params,
            self.env_M,
            self.env_B,
            self.env_K,
            self.env_rest,
            self._out,
        )

    def _load_environment(self, env: Environment) -> None:
        self.env_M[...] = env.M
        self.env_B[...] = env.B
        self.env_K[...] = env.K
        self.env_rest[...] = env.rest

    # -- state -----------------------------------------------------------------------------
    def reset(self, q: Any, qd: Any = (0.0, 0.0), time: float = 0.0) -> None:
        """Set joint angles q [rad], velocities qd [rad/s] and the clock [s]."""
        qq = _pair("q", q)
        ww = _pair("qd", qd)
        t = float(time)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {time!r}")
        self._state[:2] = qq
        self._state[2:] = ww
        self._time = t
        self._tau[:] = 0.0
        hand_measurements(
            ARM_KERNELS,
            self._state,
            0.0,
            0.0,
            self.arm_params,
            self.env_M,
            self.env_B,
            self.env_K,
            self.env_rest,
            self._out,
        )

    def advance(self, state: np.ndarray, measurements: np.ndarray, tau: np.ndarray,
                n_steps: int) -> None:
        """Take over the result of ``n_steps`` steps integrated outside :meth:`step` (by a
        compiled movement kernel calling :func:`plant_step`): the joint state (4,)
        [rad, rad/s], the hand measurements (8,) in ``OUT_LAYOUT`` under the last torque, and
        that torque (2,) [N·m]. Afterwards the plant is exactly as if :meth:`step` had been
        called ``n_steps`` times."""
        st = np.asarray(state, dtype=np.float64)
        me = np.asarray(measurements, dtype=np.float64)
        ta = np.asarray(tau, dtype=np.float64)
        if st.shape != (4,) or me.shape != (8,) or ta.shape != (2,):
            raise ValueError(
                f"advance: expected state (4,), measurements (8,), tau (2,), got "
                f"{st.shape}, {me.shape}, {ta.shape}")
        if not (np.all(np.isfinite(st)) and np.all(np.isfinite(me)) and np.all(np.isfinite(ta))):
            raise ValueError("advance: state, measurements and tau must be finite")
        if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 0:
            raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
        self._state[:] = st
        self._out[:] = me
        self._tau[:] = ta
        self._time = _clock_after(self._time, self.dt, n_steps)

    def step(self, tau: Any) -> None:
        """Advance by dt with the joint torques tau [N·m] (2,) held constant (zero-order hold).

        Raises :class:`~motorlearn.errors.PlantDiverged` (and changes nothing) when the state
        after the step would not be finite."""
        try:
            t = np.asarray(tau, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"tau must be a finite (2,) array [N·m], got {tau!r}") from None
        if t.shape != (2,) or not (math.isfinite(t[0]) and math.isfinite(t[1])):
            raise ValueError(f"tau must be a finite (2,) array [N·m], got {tau!r}")
        state = self._state.copy()
        out = self._out.copy()
        plant_step(
            ARM_KERNELS,
            state,
            t,
            self.dt,
            self.arm_params,
            self.env_M,
            self.env_B,
            self.env_K,
            self.env_rest,
            self.method_id,
            self.substeps,
            out,
        )
        if not (np.all(np.isfinite(state)) and np.all(np.isfinite(out))):
            raise PlantDiverged(
                f"the plant's state became non-finite in the step from t = {self._time:.6g} s "
                f"under tau = {t.tolist()} N·m (the plant is left before that step)",
                time=self._time,
            )
        self._state[:] = state
        self._out[:] = out
        self._tau[:] = t
        self._time += self.dt

    @property
    def state(self) -> np.ndarray:
        """(4,) copy of [θ₁, θ₂, θ̇₁, θ̇₂] [rad, rad/s]."""
        return self._state.copy()

    @property
    def q(self) -> np.ndarray:
        """(2,) copy of the joint angles [rad]."""
        return self._state[:2].copy()

    @property
    def qd(self) -> np.ndarray:
        """(2,) copy of the joint velocities [rad/s]."""
        return self._state[2:].copy()

    @property
    def torque(self) -> np.ndarray:
        """(2,) copy of the torque held over the last step [N·m] (0 after :meth:`reset`)."""
        return self._tau.copy()

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._time

    @property
    def hand_position(self) -> np.ndarray:
        """(2,) hand position at the end of the last step [m]."""
        return self._out[0:2].copy()

    @property
    def hand_velocity(self) -> np.ndarray:
        """(2,) hand velocity at the end of the last step [m/s]."""
        return self._out[2:4].copy()

    @property
    def hand_acceleration(self) -> np.ndarray:
        """(2,) hand acceleration at the end of the last step under its torque [m/s²]."""
        return self._out[4:6].copy()

    @property
    def interaction_force(self) -> np.ndarray:
        """(2,) F = M p̈ + B ṗ + K (p − p₀) at the end of the last step [N]: the force the hand
        exerts on the environment, "the force measured at the hand at that step"."""
        return self._out[6:8].copy()

    # -- physics helpers -------------------------------------------------------------------
    def energy(self) -> float:
        """Total mechanical energy [J]: the arm's kinetic energy ½ θ̇ᵀ I θ̇ plus the
        environment's ½ ṗᵀMṗ + ½ (p − p₀)ᵀK_s(p − p₀). Conserved with τ = 0 when the symmetric
        part of B is zero (no friction; curl fields do no work)."""
        q = self._state[:2]
        w = self._state[2:]
        ke = 0.5 * float(w @ self.arm.inertia(q) @ w)
        return ke + float(self.environment.energy(self._out[0:2], self._out[2:4]))

    def forward_dynamics(self, q: Any, qd: Any, tau: Any) -> np.ndarray:
        """Joint accelerations θ̈ [rad/s²] of the coupled plant, (2,) or (N, 2)."""
        (qq, ww, tt), single = TwoLinkArm._batch_alike(q=q, qd=qd, tau=tau)
        out = forward_dynamics_batch(
            ARM_KERNELS, self.arm_params, self.env_M, self.env_B, self.env_K, self.env_rest, qq, ww, tt
        )
        return out[0] if single else out

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """Exact inverse dynamics of arm + environment: the torques [N·m] giving θ̈ = qdd
        [rad/s²] at (q [rad], qd [rad/s]); (2,) or (N, 2). The target an ideal inverse model
        learns."""
        (qq, ww, aa), single = TwoLinkArm._batch_alike(q=q, qd=qd, qdd=qdd)
        out = inverse_dynamics_batch(
            ARM_KERNELS, self.arm_params, self.env_M, self.env_B, self.env_K, self.env_rest, qq, ww, aa
        )
        return out[0] if single else out

    def rollout(self, taus: Any) -> tuple[np.ndarray, np.ndarray]:
        """Apply the torques taus (N, 2) [N·m] open-loop from the current state; returns
        (states (N, 4), measurements (N, 8) in OUT_LAYOUT) at the end of each step."""
        tt = np.ascontiguousarray(taus, dtype=np.float64)
        if tt.ndim != 2 or tt.shape[1] != 2 or not np.all(np.isfinite(tt)):
            raise ValueError(f"taus must be a finite (N, 2) array, got shape {tt.shape}")
        states = np.empty((tt.shape[0], 4))
        out = np.empty((tt.shape[0], 8))
        if tt.shape[0] == 0:
            return states, out
        plant_rollout(
            ARM_KERNELS,
            self._state,
            tt,
            self.dt,
            self.arm_params,
            self.env_M,
            self.env_B,
            self.env_K,
            self.env_rest,
            self.method_id,
            self.substeps,
            states,
            out,
        )
        self._out[:] = out[-1]
        self._tau[:] = tt[-1]
        self._time += self.dt * tt.shape[0]
        return states, out

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable configuration."""
        return {
            "type": "Plant",
            "arm": self.arm.to_dict(),
            "environment": self.environment.to_dict(),
            "dt": self.dt,
            "method": self.method,
            "substeps": self.substeps,
        }


__all__ = [
    "ARM_KERNELS",
    "METHODS",
    "OUT_LAYOUT",
    "Plant",
    "coupled_dynamics",
    "forward_dynamics_batch",
    "hand_measurements",
    "hand_measurements_entry",
    "inverse_dynamics_batch",
    "plant_rollout",
    "plant_step",
    "plant_step_entry",
]
