"""The compiled half of the learner contract: a learner's kernels, for the loop's compiled path.

A learner that implements :class:`~motorlearn.learning.interface.InverseModel` may also offer
``compiled_learner() -> CompiledLearner | None``. The control loop (``motorlearn.loop``) then
runs the whole movement in one numba kernel that calls the learner's two kernels once per
step, exactly where the Python path calls ``feedforward`` and ``learn``; the loop knows
nothing of the learner's buffers, only this contract.

Kernel signatures (numba functions compiled with an explicit signature, so that the loop
receives them as first-class function pointers)::

    feedforward(state, step, out, diag) -> None
        step  (STEP_SIZE,) float64: Step t in the layout below (physical units);
        out   (n_out,) float64, out: τ̂_FF(t) [N·m];
        diag  (k,) float64, out: the per-step diagnostics (k = len(model.diagnostics())).
    learn(state, step, target) -> int
        step    (STEP_SIZE,) float64: Step t-1;
        target  (n_out,) float64: the pseudo-target τ̂_FF(t-1) + τ_FB(t) (eq. 2.5) [N·m];
        returns LEARN_OK, LEARN_GROW (nothing changed: call ``grow`` and the loop calls
        ``learn`` again) or any other value (the sample is refused and nothing changed: the
        loop replays the call through the Python ``learn``, which raises the learner's own
        error).

``state`` is a tuple of arrays owned by the learner (the same object is passed to both
kernels); ``grow()`` enlarges the learner's storage and returns the new state tuple.

Step layout (``STEP_*`` slices): x (8) = desired hand position, velocity, acceleration and the
measured force, q (2), q̇ (2), the torque applied over the previous interval (2), dt (1) —
the fields of :class:`~motorlearn.learning.interface.Step`, in that order.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    import numpy as np

    from motorlearn.learning.interface import Step

__all__ = [
    "LEARN_GROW",
    "LEARN_OK",
    "STEP_DT",
    "STEP_Q",
    "STEP_QD",
    "STEP_SIZE",
    "STEP_TAU_PREV",
    "STEP_X",
    "CompiledLearner",
    "step_row",
]

LEARN_OK = 0
LEARN_GROW = 1

STEP_X = slice(0, 8)
STEP_Q = slice(8, 10)
STEP_QD = slice(10, 12)
STEP_TAU_PREV = slice(12, 14)
STEP_DT = 14
STEP_SIZE = 15


class CompiledLearner(NamedTuple):
    """A learner's public kernel handle (see the module docstring for the signatures)."""

    feedforward: Any
    """numba kernel ``feedforward(state, step, out, diag) -> None``."""
    learn: Any
    """numba kernel ``learn(state, step, target) -> int``."""
    state: tuple
    """The arrays both kernels work on (owned by the learner)."""
    grow: Callable[[], tuple]
    """Enlarge the learner's storage; returns the new ``state``."""


def step_row(step: Step, out: np.ndarray) -> np.ndarray:
    """``step`` written into ``out`` ((STEP_SIZE,) float64) in the layout above, for a learner
    whose Python methods call its own kernels."""
    out[STEP_X] = step.x
    out[STEP_Q] = step.q
    out[STEP_QD] = step.qd
    out[STEP_TAU_PREV] = step.tau_prev
    out[STEP_DT] = step.dt
    return out
