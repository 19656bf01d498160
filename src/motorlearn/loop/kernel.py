"""The one body of the control loop, run compiled or as plain Python.

:func:`movement_steps` is written once. The compiled path calls the numba function, which
receives the learner's two kernels (``CompiledLearner.feedforward`` / ``.learn``) as
first-class function pointers; the Python path calls the very same function's Python
original (``movement_steps.py_func``) with two Python callables that wrap the learner's
``feedforward`` / ``learn`` methods. Both run the same statements in the same order, so they
give bit-identical records, stop at the same step on a diverging plant, and change together.

Caching. numba keeps a kernel's on-disk cache keyed on the kernel's own source file, and a
kernel that calls another file's kernel directly holds a copy of that code, which goes stale
when the other file changes. So kernels call across files only through first-class function
pointers (numba's function type, keyed by signature): the learner's two kernels, the plant
step, the hand measurements and eq. 3.6 (their explicitly typed entry points
``plant_step_entry``, ``hand_measurements_entry``, ``pd_torque_entry``) reach this loop as
1-tuples of functions, and so do the arm's (``arm_terms_entry``, ``ik_entry``), which the
loop hands on to the plant's. The loop's cache then holds no copy of any other file's code, and one
cached machine code serves every learner whose state tuple has the same types. (The
alternative, compiling the loop per learner by a factory, cannot be cached on disk and costs a
compile in every process.)

Per step i (see :mod:`motorlearn.loop.run`): switch the environment if the schedule says so
(the hand measurements are re-evaluated at the current state and held torque, as the plant's
``environment`` setter does), record the state and the measurements, filter and delay the
force into x(t), τ_FB(t) (eq. 3.6), train on Step t-1 with τ̂_FF(t-1) + τ_FB(t) every
``period`` steps (eq. 2.5), τ̂_FF(t), check that τ(t) is finite, step the plant, check that
its state is finite.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types

from motorlearn.control.pd import pd_torque_entry
from motorlearn.learning.compiled import LEARN_GROW, LEARN_OK, STEP_DT, STEP_SIZE, CompiledLearner
from motorlearn.simulation.plant import ARM_KERNELS, hand_measurements_entry, plant_step_entry

__all__ = [
    "BAD_TORQUE",
    "DIVERGED",
    "DONE",
    "GROW",
    "NULL_LEARNER",
    "PLANT_KERNELS",
    "REFUSED",
    "movement_steps",
]

DONE = 0
"""Every step ran."""
GROW = 1
"""The learner must grow before the sample of step i-1 can be learned (nothing of step i
was applied; call again from i with the new state)."""
REFUSED = 2
"""The learner refused the sample of step i-1 (nothing changed)."""
DIVERGED = 3
"""The plant's state or measurements at the end of step i are not finite."""
BAD_TORQUE = 4
"""The torque of step i (τ̂_FF + τ_FB) is not finite; the plant was not stepped."""


@njit(cache=True, nogil=True)
def movement_steps(i0, ff_kernel, learn_kernel, lstate, plant_kernels, use_model, learn, period,
                   alpha, n_delay,
                   state, meas, tau_hold, par, env_M, env_B, env_K, env_rest, env_at,
                   method_id, substeps, dt, Kp, Kd, q_d, qd_d, x, f_filt, steps, prev_ff,
                   tau_prev, target, ff, diag_scratch, n_updates,
                   rq, rqd, rp, rv, ra, rF, rff, rfb, rdiag):  # fmt: skip
    """Steps i0, i0+1, ... of one movement; returns (i, code) with code one of DONE (i = n),
    GROW, REFUSED, DIVERGED or BAD_TORQUE (i = the step concerned).

    ``ff_kernel`` = (feedforward,), ``learn_kernel`` = (learn,) (1-tuples: numba types a
    1-tuple of a function with an explicit signature as a first-class function, whose
    compiled code is cached) and ``lstate`` the learner's state; ``plant_kernels`` =
    ((plant step,), (hand measurements,), (eq. 3.6,), the arm's entry points) as first-class
    functions (1-tuples, as above; a tuple of three functions would be typed by their
    identities, which numba cannot keep in its cache index) (:data:`PLANT_KERNELS`); the loop
    hands the arm's entry points on to the plant's; ``use_model``
    False runs PD alone. ``state`` (4,), ``meas`` (8,) and ``tau_hold`` (2,) are the plant's
    state, hand measurements and held torque, advanced in place; ``env_*`` are stacked per
    schedule entry, ``env_at`` (n,) the entry active at each step. ``steps`` (2, STEP_SIZE)
    holds Step t and Step t-1 (row i % 2 is Step i); ``prev_ff``, ``tau_prev`` (2,) carry
    τ̂_FF(t-1) and τ(t-1) across calls, ``n_updates`` (1,) counts the samples learned.
    """
    n = x.shape[0]
    tau_fb = np.zeros(2)
    tau = np.zeros(2)
    feedforward = ff_kernel[0]
    learn_k = learn_kernel[0]
    plant_step = plant_kernels[0][0]
    hand_measurements = plant_kernels[1][0]
    pd_torque = plant_kernels[2][0]
    arm = plant_kernels[3]
    for i in range(i0, n):
        e = env_at[i]
        if i > 0 and e != env_at[i - 1]:
            hand_measurements(arm, state, tau_hold[0], tau_hold[1], par, env_M[e], env_B[e],
                              env_K[e], env_rest[e], meas)  # fmt: skip
        for j in range(2):
            rq[i, j] = state[j]
            rqd[i, j] = state[2 + j]
            rp[i, j] = meas[j]
            rv[i, j] = meas[2 + j]
            rF[i, j] = meas[6 + j]
            if i == 0 or alpha == 1.0:
                f_filt[i, j] = meas[6 + j]
            else:
                f_filt[i, j] = f_filt[i - 1, j] + alpha * (meas[6 + j] - f_filt[i - 1, j])
        k_src = i - n_delay
        if k_src < 0:
            k_src = 0
        x[i, 6] = f_filt[k_src, 0]
        x[i, 7] = f_filt[k_src, 1]
        pd_torque(Kp, Kd, q_d[i], qd_d[i], state[0:2], state[2:4], tau_fb)
        if use_model:
            if learn and i >= 1 and (i - 1) % period == 0:
                for j in range(2):
                    target[j] = prev_ff[j] + tau_fb[j]
                code = learn_k(lstate, steps[(i - 1) % 2], target)
                if code == LEARN_GROW:
                    return i, GROW
                if code != LEARN_OK:
                    return i, REFUSED
                n_updates[0] += 1
            row = steps[i % 2]
            for j in range(8):
                row[j] = x[i, j]
            for j in range(4):
                row[8 + j] = state[j]
            row[12] = tau_prev[0]
            row[13] = tau_prev[1]
            row[STEP_DT] = dt
            feedforward(lstate, row, ff, diag_scratch)
            for j in range(diag_scratch.shape[0]):
                rdiag[i, j] = diag_scratch[j]
            for j in range(2):
                prev_ff[j] = ff[j]
                rff[i, j] = ff[j]
                rfb[i, j] = tau_fb[j]
                tau[j] = ff[j] + tau_fb[j]
        else:
            for j in range(2):
                rfb[i, j] = tau_fb[j]
                tau[j] = tau_fb[j]
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1])):
            return i, BAD_TORQUE
        v0 = meas[2]
        v1 = meas[3]
        plant_step(arm, state, tau, dt, par, env_M[e], env_B[e], env_K[e], env_rest[e], method_id,
                   substeps, meas)  # fmt: skip
        ra[i, 0] = (meas[2] - v0) / dt
        ra[i, 1] = (meas[3] - v1) / dt
        for j in range(2):
            tau_hold[j] = tau[j]
            tau_prev[j] = tau[j]
        ok = True
        for j in range(4):
            ok = ok and math.isfinite(state[j])
        for j in range(8):
            ok = ok and math.isfinite(meas[j])
        if not ok:
            return i, DIVERGED
    return n, DONE


_NULL_STATE = types.Tuple((types.float64[::1],))


@njit(types.none(_NULL_STATE, types.float64[::1], types.float64[::1], types.float64[::1]),
      cache=True)  # fmt: skip
def _null_feedforward(state, step, out, diag):
    """No model: τ̂_FF = 0 (never called: the loop runs PD alone with use_model False)."""
    out[0] = 0.0
    out[1] = 0.0


@njit(types.int64(_NULL_STATE, types.float64[::1], types.float64[::1]), cache=True)
def _null_learn(state, step, target):
    """No model: nothing to learn."""
    return LEARN_OK


def _no_growth() -> tuple:
    raise RuntimeError("the null learner does not grow")


NULL_LEARNER = CompiledLearner(_null_feedforward, _null_learn, (np.zeros(0),), _no_growth)
"""The kernels passed for PD alone (``use_model`` False: they are not called)."""

PLANT_KERNELS = ((plant_step_entry,), (hand_measurements_entry,), (pd_torque_entry,), ARM_KERNELS)
"""The plant step, the hand measurements and eq. 3.6, passed to the loop as first-class
functions (their explicitly typed entry points), and the arm's entry points, which the loop
hands on to the plant's."""

assert STEP_SIZE == 15
