"""The plant: the two-link arm coupled to a linear environment at the hand.

Equations (Lonini et al. 2009, eqs. 2.1 and 3.1). With the hand p = f(θ), ṗ = J θ̇,
p̈ = J θ̈ + J̇ θ̇ and the environment F = M p̈ + B ṗ + K (p − p₀) (force by the hand),

    I(θ) θ̈ + C(θ, θ̇) θ̇ = τ − Jᵀ F
⇔  (I(θ) + JᵀMJ) θ̈ = τ − C θ̇ − Jᵀ (M J̇ θ̇ + B ṗ + K (p − p₀)),

solved exactly (a 2×2 linear system) at every evaluation of the dynamics: the object's mass
couples into the arm's inertia; no force is taken from a previous step.

Compiled kernel (C, ``simulation/_plant.pyx``; the control loop ``motorlearn.loop`` cimports
it from ``_plant.pxd`` and calls it once per control step; :func:`plant_step` is its Python
wrapper)::

    plant_step(state, tau, dt, arm_params, env_M, env_B, env_K, env_rest,
               method_id, substeps, out) -> None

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
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from motorlearn.arm.two_link import TwoLinkArm
from motorlearn.environment.base import Environment
from motorlearn.errors import PlantDiverged
from motorlearn.simulation._plant import clock_after as _clock_after
from motorlearn.simulation._plant import (
    forward_dynamics_batch,
    inverse_dynamics_batch,
    plant_rollout,
)
from motorlearn.simulation._plant import py_coupled_dynamics as coupled_dynamics
from motorlearn.simulation._plant import py_hand_measurements as hand_measurements
from motorlearn.simulation._plant import py_plant_step as plant_step
from motorlearn.simulation.integrators import METHODS
from motorlearn.simulation.integrators import method_id as _method_id

OUT_LAYOUT: tuple[str, ...] = ("p_x", "p_y", "v_x", "v_y", "a_x", "a_y", "F_x", "F_y")
"""Order of the entries of ``out`` written by :func:`plant_step`."""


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
            t = np.ascontiguousarray(tau, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"tau must be a finite (2,) array [N·m], got {tau!r}") from None
        if t.shape != (2,) or not (math.isfinite(t[0]) and math.isfinite(t[1])):
            raise ValueError(f"tau must be a finite (2,) array [N·m], got {tau!r}")
        state = self._state.copy()
        out = self._out.copy()
        plant_step(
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
            self.arm_params, self.env_M, self.env_B, self.env_K, self.env_rest, qq, ww, tt
        )
        return out[0] if single else out

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """Exact inverse dynamics of arm + environment: the torques [N·m] giving θ̈ = qdd
        [rad/s²] at (q [rad], qd [rad/s]); (2,) or (N, 2). The target an ideal inverse model
        learns."""
        (qq, ww, aa), single = TwoLinkArm._batch_alike(q=q, qd=qd, qdd=qdd)
        out = inverse_dynamics_batch(
            self.arm_params, self.env_M, self.env_B, self.env_K, self.env_rest, qq, ww, aa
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
    "METHODS",
    "OUT_LAYOUT",
    "Plant",
    "coupled_dynamics",
    "forward_dynamics_batch",
    "hand_measurements",
    "inverse_dynamics_batch",
    "plant_rollout",
    "plant_step",
]
