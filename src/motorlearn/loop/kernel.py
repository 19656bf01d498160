"""The one body of the control loop, compiled (``loop/_loop.pyx``).

:func:`movement_steps` calls the plant step, the hand measurements and eq. 3.6 as C functions
(``simulation/_plant.pxd``, ``control/_pd.pxd``) and the learner through the two functions of
the learner contract (``learning/contract.h``): a compiled learner's own functions, with the
GIL released, or, for a learner written in Python, two trampolines whose state is a
:class:`PythonLearner` that take the GIL and call the model's ``feedforward`` / ``learn``
methods. Every learner runs the same statements in the same order, so the two paths give
bit-identical records and stop at the same step on a diverging plant. PD alone runs the same
body without a learner (:data:`NULL_LEARNER`).

Per step i (see :mod:`motorlearn.loop.run`): switch the environment if the schedule says so
(the hand measurements are re-evaluated at the current state and held torque, as the plant's
``environment`` setter does), record the state and the measurements, filter and delay the
force into x(t), τ_FB(t) (eq. 3.6), train on Step t-1 with τ̂_FF(t-1) + τ_FB(t) every
``period`` steps (eq. 2.5), τ̂_FF(t), check that τ(t) is finite, step the plant, check that
its state is finite.
"""

from __future__ import annotations

from motorlearn.learning.compiled import STEP_SIZE, CompiledLearner
from motorlearn.loop._loop import (
    BAD_TORQUE,
    DIVERGED,
    DONE,
    GROW,
    LEARNER_ERROR,
    NULL_FEEDFORWARD,
    NULL_LEARN,
    PY_FEEDFORWARD,
    PY_LEARN,
    REFUSED,
    PythonLearner,
    movement_steps,
    python_learner_address,
)

__all__ = [
    "BAD_TORQUE",
    "DIVERGED",
    "DONE",
    "GROW",
    "LEARNER_ERROR",
    "NULL_LEARNER",
    "REFUSED",
    "PythonLearner",
    "movement_steps",
    "python_learner_handle",
]


def _no_growth() -> CompiledLearner:
    raise RuntimeError("the null learner does not grow")


NULL_LEARNER = CompiledLearner(NULL_FEEDFORWARD, NULL_LEARN, 0, None, _no_growth)
"""The functions passed for PD alone (``use_model`` False: they are not called)."""


def python_learner_handle(model: object, n_diag: int) -> CompiledLearner:
    """The contract's handle of a learner written in Python: the two trampolines, whose state
    is a :class:`PythonLearner` around ``model`` (``n_diag`` its diagnostics per step); the
    handle's ``owner`` is that PythonLearner (its ``error`` holds an exception the model
    raised)."""
    owner = PythonLearner(model, n_diag)
    return CompiledLearner(PY_FEEDFORWARD, PY_LEARN, python_learner_address(owner), owner)


assert STEP_SIZE == 15
