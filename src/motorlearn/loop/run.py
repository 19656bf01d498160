"""The control loop of Fig. 1: PD feedback + learned feed-forward, trained by eq. 2.5.

Per control step t (period dt):

1. measure the state at t: joint angles q, velocities q̇, the hand's p, v and the interaction
   force F(t) the hand exerts on the environment (the plant's convention; eq. 2.1's "− JᵀF");
2. Step t: the model input x(t) = (p_d, v_d, a_d, F(t)) (desired Cartesian trajectory + measured
   force, physical units);
3. τ_FB(t) = K_p (θ_d − θ) + K_d (θ̇_d − θ̇) (eq. 3.6), θ_d from analytical inverse kinematics of
   the desired Cartesian trajectory;
4. when learning, the model is trained on Step t-1 with τ̂_FF(t-1) + τ_FB(t) (eq. 2.5), then
   τ̂_FF(t) = model.feedforward(Step t);
5. τ(t) = τ̂_FF(t) + τ_FB(t) is held over [t, t + dt) (zero-order hold) and the plant integrates.

The last step's sample is not trained (its τ_FB(t_N) would need the desired state after the
end of the trajectory). :class:`MovementRecord` holds
every signal; ``a`` is the mean hand acceleration over [t, t + dt), i.e. what τ(t) produced,
which is what tracking of a_d(t) is measured on.

Steps 1-5 are written once, compiled (:func:`motorlearn.loop.kernel.movement_steps`), and
call the learner through the C contract (:mod:`motorlearn.learning.compiled`). When the model
offers its compiled functions (``model.compiled_learner()``, a
:class:`~motorlearn.learning.compiled.CompiledLearner` of addresses), the movement runs
without the GIL; otherwise the same loop calls two trampolines that take the GIL and call the
model's ``feedforward`` / ``learn`` once per step (an exception the model raises stops the
movement and is raised again here). PD alone runs the same loop without a learner. Every path
gives bit-identical records, and stops with :class:`~motorlearn.errors.PlantDiverged` at the
first step whose torque or resulting plant state is not finite (the plant is then left where
the movement started).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Sequence
from typing import Any

import numpy as np

from motorlearn.environment.base import Environment
from motorlearn.errors import PlantDiverged
from motorlearn.interrupts import raise_if_interrupted
from motorlearn.learning.compiled import (
    STEP_DT,
    STEP_Q,
    STEP_QD,
    STEP_SIZE,
    STEP_TAU_PREV,
    STEP_X,
    CompiledLearner,
)
from motorlearn.learning.fel import FeedbackErrorLearning
from motorlearn.learning.interface import InverseModel, Step
from motorlearn.loop import kernel as _k
from motorlearn.loop.record import MovementRecord, desired_record
from motorlearn.trajectory.base import DesiredTrajectory

__all__ = ["MovementRecord", "run_movement"]

# The joint trajectory of a DesiredTrajectory (its arrays are read-only, so it cannot change)
# per arm geometry, kept while the trajectory lives: the protocols run each trajectory many
# times (inverse kinematics of a 20 s movement: ~1.7 ms, 1.6% of a learning movement)
_JOINT: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_JOINT_LOCK = threading.Lock()


def _joint_trajectory(arm: Any, trajectory: Any, p_d: np.ndarray, v_d: np.ndarray,
                      a_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q_d, q̇_d) of the desired Cartesian trajectory (``arm.joint_trajectory``), from the
    memo when ``trajectory`` is a DesiredTrajectory already run with this arm geometry."""
    if type(trajectory) is not DesiredTrajectory or not hasattr(arm, "params_array"):
        q_d, qd_d, _ = arm.joint_trajectory(p_d, v_d, a_d)
        return np.ascontiguousarray(q_d, dtype=float), np.ascontiguousarray(qd_d, dtype=float)
    key = (arm.params_array().tobytes(), int(arm.elbow_sign))
    with _JOINT_LOCK:
        hit = _JOINT.get(trajectory, {}).get(key)
    if hit is None:
        q_d, qd_d, _ = arm.joint_trajectory(p_d, v_d, a_d)
        # (kept writable: the kernels take C-contiguous float64 arrays; they only read them,
        # and no one else is given them)
        hit = (np.ascontiguousarray(q_d, dtype=float), np.ascontiguousarray(qd_d, dtype=float))
        with _JOINT_LOCK:
            _JOINT.setdefault(trajectory, {})[key] = hit
    return hit


def _schedule(environment_schedule: Sequence[tuple[float, Any]] | None, t: np.ndarray):
    """(switch step indices, environments) of a validated schedule."""
    if environment_schedule is None:
        return np.zeros(0, dtype=np.int64), []
    times, envs = [], []
    prev = -np.inf
    for i, item in enumerate(environment_schedule):
        try:
            ts, env = item
            ts = float(ts)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"environment_schedule[{i}]: expected (t_start_s, Environment), got {item!r}"
            ) from exc
        if not np.isfinite(ts) or ts < prev:
            raise ValueError(
                f"environment_schedule[{i}]: start times must be finite and non-decreasing, "
                f"got {ts!r}"
            )
        if not isinstance(env, Environment):
            raise ValueError(
                f"environment_schedule[{i}]: expected an Environment, got {type(env).__name__}"
            )
        prev = ts
        times.append(ts)
        envs.append(env)
    dt = float(t[1] - t[0]) if t.shape[0] > 1 else 1.0
    idx = np.array([int(np.ceil((ts - t[0]) / dt - 1e-9)) for ts in times], dtype=np.int64)
    return np.maximum(idx, 0), envs


def run_movement(
    plant: Any,
    trajectory: Any,
    controller: Any,
    model: InverseModel | None = None,
    *,
    learn: bool = False,
    environment_schedule: Sequence[tuple[float, Any]] | None = None,
    fel: FeedbackErrorLearning | None = None,
    reset: bool = True,
    force_filter_tau: float = 0.0,
    force_delay: float = 0.0,
    compiled_ok: bool = True,
) -> MovementRecord:
    """Run one movement along ``trajectory`` under PD (+ ``model``) control; see the module doc.

    Parameters
    ----------
    plant:
        ``motorlearn.simulation.Plant``; its ``dt`` must equal the trajectory's step.
    trajectory:
        ``motorlearn.trajectory.DesiredTrajectory`` (t, position, velocity, acceleration).
    controller:
        ``motorlearn.control.JointPD`` (eq. 3.6).
    model:
        An :class:`~motorlearn.learning.interface.InverseModel`, or None for PD alone.
    learn:
        Train the model by feedback-error learning (eq. 2.5).
    environment_schedule:
        ``[(t_start_s, Environment), ...]``: ``plant.environment`` is replaced at the first
        step whose time is ≥ t_start (objects switching mid-movement). ``env_index`` records the
        active entry (0 before the first switch if the first start time is later than t[0]).
    fel:
        A :class:`FeedbackErrorLearning` around ``model`` (created when None): its
        ``update_period`` sets how often a sample is learned, its ``n_updates`` counts them.
    reset:
        Start the plant at the desired initial joint state (q_d(0), q̇_d(0)).
    force_filter_tau:
        Time constant [s] of a first-order low-pass filter of the measured force before it
        enters the model input (a force sensor's filter), F_f(t) = F_f(t-1) + α (F(t) −
        F_f(t-1)), α = 1 − exp(−dt/τ), F_f(0) = F(0). 0 (default) feeds the raw force.
        ``F`` in the record is always the raw force, ``x[:, 6:8]`` the filtered one.
    force_delay:
        Sensory delay [s] of the force input: the model sees the (filtered) force measured
        round(delay/dt) steps earlier (the first measurement before that). 0 by default.
    compiled_ok:
        Let a model that offers ``compiled_learner()`` run through its compiled functions
        (bit-identical); False calls its Python methods (the tests compare the two).

    Raises
    ------
    PlantDiverged
        The torque of a step, or the plant's state after it, is not finite (``step``, ``time``
        name the step; the plant is left at the movement's initial state).
    TypeError
        ``model.compiled_learner()`` returned something else than a CompiledLearner of
        integer addresses.

    An exception raised by the model's methods, or set by its compiled functions with
    ``ERROR``, stops the movement and is raised here (the plant is left as for PlantDiverged).
    """
    raise_if_interrupted()  # a Ctrl-C stops the run between movements
    if learn and model is None:
        raise ValueError("learn: learning needs a model, got model=None")
    tau_f = float(force_filter_tau)
    if not (np.isfinite(tau_f) and tau_f >= 0.0):
        raise ValueError(f"force_filter_tau: must be a finite number >= 0 [s], got {force_filter_tau!r}")
    p_d = np.ascontiguousarray(trajectory.position, dtype=float)
    v_d = np.ascontiguousarray(trajectory.velocity, dtype=float)
    a_d = np.ascontiguousarray(trajectory.acceleration, dtype=float)
    t = np.ascontiguousarray(trajectory.t, dtype=float)
    n = t.shape[0]
    if n < 2:
        raise ValueError(f"trajectory: needs at least 2 samples, got {n}")
    dt = float(plant.dt)
    traj_dt = float(t[1] - t[0])
    if abs(traj_dt - dt) > 1e-9 * max(dt, 1.0):
        raise ValueError(f"trajectory: step {traj_dt!r} s differs from plant.dt {dt!r} s")
    if fel is not None and model is not None and fel.model is not model:
        raise ValueError("fel: wraps a different model than `model`")
    switch_idx, envs = _schedule(environment_schedule, t)
    delay_f = float(force_delay)
    if not (np.isfinite(delay_f) and delay_f >= 0.0):
        raise ValueError(f"force_delay: must be a finite number >= 0 [s], got {force_delay!r}")

    q_d, qd_d = _joint_trajectory(plant.arm, trajectory, p_d, v_d, a_d)
    if len(envs) and switch_idx[0] == 0:
        plant.environment = envs[0]
    if reset:
        plant.reset(q_d[0], qd_d[0])

    alpha = float(1.0 - np.exp(-dt / tau_f)) if tau_f > 0.0 else 1.0
    n_delay = round(delay_f / dt)
    k = 0 if model is None else int(np.asarray(model.diagnostics()).shape[0])
    rec = desired_record(t, p_d, v_d, a_d, q_d, qd_d, k)

    # the environments of the movement, stacked (entry 0: the plant's current one)
    env_at = _env_per_step(switch_idx, n)
    rec.env_index[:] = np.maximum(env_at, 0)
    stack = [plant.environment, *envs]
    env_at = np.ascontiguousarray(env_at + 1, dtype=np.int64)  # -1 (before any) -> entry 0
    env_M = np.ascontiguousarray([e.M for e in stack], dtype=float)
    env_B = np.ascontiguousarray([e.B for e in stack], dtype=float)
    env_K = np.ascontiguousarray([e.K for e in stack], dtype=float)
    env_rest = np.ascontiguousarray([e.rest for e in stack], dtype=float)

    if model is not None:
        if fel is None:
            fel = FeedbackErrorLearning(model, learn=learn)
        else:
            fel.learn = bool(learn)
        fel.start_movement()
    handle = _k.NULL_LEARNER
    python_learner = None
    if model is not None:
        compiled = model.compiled_learner() if compiled_ok and hasattr(model, "compiled_learner") else None
        if compiled is None:
            handle = _k.python_learner_handle(model, k)
            python_learner = handle.owner
        elif _addresses(compiled):
            handle = compiled
        else:
            raise TypeError(f"model: compiled_learner() returned {compiled!r}, not a "
                            "CompiledLearner of integer addresses")

    state = np.ascontiguousarray(plant.state, dtype=float)
    meas = np.concatenate([plant.hand_position, plant.hand_velocity,
                           plant.hand_acceleration, plant.interaction_force])
    tau_hold = np.ascontiguousarray(plant.torque, dtype=float)
    Kp = np.ascontiguousarray(controller.Kp, dtype=float)
    Kd = np.ascontiguousarray(controller.Kd, dtype=float)
    arm_params = np.ascontiguousarray(plant.arm_params, dtype=float)
    period = int(fel.update_period) if fel is not None else 1
    f_filt = np.zeros((n, 2))
    steps = np.zeros((2, STEP_SIZE))
    prev_ff = np.zeros(2)
    tau_prev = np.zeros(2)
    target = np.zeros(2)
    ff = np.zeros(2)
    diag = np.zeros(k)
    n_updates = np.zeros(1, dtype=np.int64)
    i = 0
    while True:
        i, code = _k.movement_steps(
            i, handle, model is not None, bool(learn), period, alpha, n_delay,
            state, meas, tau_hold, arm_params, env_M, env_B, env_K, env_rest, env_at,
            int(plant.method_id), int(plant.substeps), dt, Kp, Kd, q_d, qd_d, rec.x, f_filt,
            steps, prev_ff, tau_prev, target, ff, diag, n_updates, rec.q, rec.qd, rec.p,
            rec.v, rec.a, rec.F, rec.tau_ff, rec.tau_fb, rec.diagnostics,
            release_gil=python_learner is None,
        )
        if code == _k.GROW:
            handle = handle.grow()  # type: ignore[misc]
            if not _addresses(handle):
                raise TypeError(f"the learner's grow() returned {handle!r}, not a CompiledLearner "
                                "with integer addresses")
            continue
        break
    if code == _k.LEARNER_ERROR:
        if python_learner is not None and python_learner.error is not None:
            err, python_learner.error = python_learner.error, None
            raise err
        raise RuntimeError(f"the learner's compiled feedforward or learn failed at step {i}")
    if fel is not None:
        fel.n_updates += int(n_updates[0])
    if code == _k.REFUSED:
        # the learner's kernel refused the sample and changed nothing: its Python method
        # raises the learner's own error for it
        model.learn(_step_from_row(steps[(i - 1) % 2]), target.copy())  # type: ignore[union-attr]
        raise RuntimeError(f"the learner's kernel refused the sample of step {i - 1}, but its "
                           "learn() accepted it")
    if code in (_k.DIVERGED, _k.BAD_TORQUE):
        what = ("the plant's state" if code == _k.DIVERGED else
                f"the torque (τ̂_FF = {rec.tau_ff[i].tolist()}, τ_FB = {rec.tau_fb[i].tolist()} N·m)")
        raise PlantDiverged(f"{what} became non-finite at step {i} (t = {t[i]:.6g} s): the "
                            "closed loop diverged", step=i, time=float(t[i]))
    if model is not None:
        fel.finish()  # type: ignore[union-attr]
    if len(envs) and env_at[-1] > 0:
        plant.environment = envs[int(env_at[-1]) - 1]
    plant.advance(state, meas, tau_hold, n)
    return rec


def _addresses(handle: Any) -> bool:
    """Whether ``handle`` is a CompiledLearner whose functions and state are addresses (ints)."""
    return (isinstance(handle, CompiledLearner)
            and all(isinstance(a, int) and not isinstance(a, bool)
                    for a in (handle.feedforward, handle.learn, handle.state)))


def _step_from_row(row: np.ndarray) -> Step:
    """A :class:`Step` (copies) from a row in the compiled layout."""
    return Step(x=row[STEP_X].copy(), q=row[STEP_Q].copy(), qd=row[STEP_QD].copy(),
                tau_prev=row[STEP_TAU_PREV].copy(), dt=float(row[STEP_DT]))


def _env_per_step(switch_idx: np.ndarray, n: int) -> np.ndarray:
    """Index of the schedule entry active at each step (-1 before the first switch)."""
    env_at = np.full(n, -1, dtype=np.int64)
    for j, i0 in enumerate(switch_idx):
        env_at[min(int(i0), n):] = j
    return env_at
