"""The compiled half of the learner contract: a learner's two C functions, for the loop.

A learner that implements :class:`~motorlearn.learning.interface.InverseModel` may also offer
``compiled_learner() -> CompiledLearner | None``. The control loop (``motorlearn.loop``) then
runs the whole movement in compiled code and calls the learner's two functions once per step,
exactly where the Python path calls ``feedforward`` and ``learn``; the loop knows nothing of
the learner's memory, only this contract.

The contract is C (``motorlearn/learning/contract.h``, version :data:`CONTRACT_VERSION`)::

    int feedforward(void *state, const double *step, double *out, double *diag)
    int learn(void *state, const double *step, const double *target)

``step`` is :data:`STEP_SIZE` doubles in the layout below (physical units); ``out`` τ̂_FF(t)
[N·m] (n_out values); ``diag`` the per-step diagnostics (k = len(model.diagnostics()));
``target`` the pseudo-target τ̂_FF(t-1) + τ_FB(t) (eq. 2.5) [N·m]. ``feedforward`` returns
``OK`` (0); ``learn`` returns ``OK``, ``LEARN_GROW`` (nothing changed: the loop calls
:attr:`CompiledLearner.grow` and then ``learn`` again with the new handle) or
``LEARN_REFUSED`` (nothing changed: the loop replays the sample through the Python ``learn``,
which raises the learner's own error); either returns ``ERROR`` (-1) with a Python exception
set. They are called without the GIL.

Any compiled code can implement it: Cython (``<size_t>&fn``), C through ctypes, or a numba
``@cfunc`` (its ``.address``). :func:`motorlearn.learning._contract.call_feedforward` and
``call_learn`` call a handle's functions directly, as the loop does.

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
    "CONTRACT_VERSION",
    "ERROR",
    "LEARN_GROW",
    "LEARN_OK",
    "LEARN_REFUSED",
    "STEP_DT",
    "STEP_Q",
    "STEP_QD",
    "STEP_SIZE",
    "STEP_TAU_PREV",
    "STEP_X",
    "CompiledLearner",
    "cached_kernels",
    "finite_step_row",
    "step_row",
]

CONTRACT_VERSION = 1
LEARN_OK = 0
LEARN_GROW = 1
LEARN_REFUSED = 2
ERROR = -1

STEP_X = slice(0, 8)
STEP_Q = slice(8, 10)
STEP_QD = slice(10, 12)
STEP_TAU_PREV = slice(12, 14)
STEP_DT = 14
STEP_SIZE = 15


class CompiledLearner(NamedTuple):
    """A learner's handle for the compiled loop (see the module docstring)."""

    feedforward: int
    """Address of ``int feedforward(void *state, const double *step, double *out, double *diag)``."""
    learn: int
    """Address of ``int learn(void *state, const double *step, const double *target)``."""
    state: int
    """The ``void *`` passed to both (owned by ``owner``)."""
    owner: Any
    """Keeps the memory behind ``state`` alive while the handle is in use."""
    grow: Callable[[], CompiledLearner] | None = None
    """After ``LEARN_GROW``: enlarge the learner's storage and return the new handle."""


def step_row(step: Step, out: np.ndarray) -> np.ndarray:
    """``step`` written into ``out`` ((STEP_SIZE,) float64) in the layout above, for a learner
    whose Python methods call its own kernels."""
    out[STEP_X] = step.x
    out[STEP_Q] = step.q
    out[STEP_QD] = step.qd
    out[STEP_TAU_PREV] = step.tau_prev
    out[STEP_DT] = step.dt
    return out


def finite_step_row(step: Step, out: np.ndarray) -> np.ndarray:
    """:func:`step_row`, refusing a step with a non-finite value (ValueError naming the field)
    before the learner reads it: the Python methods' guard of the learner's state."""
    import numpy as np

    step_row(step, out)
    if not np.isfinite(out).all():
        bad = int(np.argmax(~np.isfinite(out)))
        field = ("x" if bad < STEP_Q.start else "q" if bad < STEP_QD.start else "qd"
                 if bad < STEP_TAU_PREV.start else "tau_prev" if bad < STEP_DT else "dt")
        raise ValueError(f"step.{field} must be finite, got {out[bad]!r} at row index {bad}")
    return out


def cached_kernels(model: Any, factory: Callable[..., Any]) -> Any:
    """``factory(*model.kernel_state())``: the compiled functions' state over the model's arrays,
    kept in ``model._kernels_cache`` and built again when an array of the state was replaced."""
    state = model.kernel_state()
    k = model._kernels_cache
    if k is None or any(a is not b for a, b in zip(state, k.arrays, strict=True)):
        k = model._kernels_cache = factory(*state)
    return k
