"""The contract between the simulation loop and any learned inverse model.

The loop (``motorlearn.loop``) knows nothing of how a model learns; a model
knows nothing of the arm beyond what one :class:`Step` tells it. LWPR (the
paper's architecture), soft-max MOSAIC, HMM-MOSAIC and the global network all
implement :class:`InverseModel`, and the loop drives them identically. A model may
also offer ``compiled_learner()`` (:mod:`motorlearn.learning.compiled`): the same two
calls as C functions, which the loop then calls without the GIL.

Timing, as in feedback-error learning (Lonini et al. 2009, eq. 2.5): at step t
the loop builds ``Step`` t, asks ``feedforward(step_t)`` for τ̂_FF(t), applies
τ(t) = τ̂_FF(t) + τ_FB(t), and, when learning, calls
``learn(step_{t-1}, τ̂_FF(t-1) + τ_FB(t))`` once τ_FB(t) is known.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True, slots=True)
class Step:
    """What a learner may observe at one control step t.

    Attributes
    ----------
    x:
        (8,) the model input in physical units, in the paper's order: desired hand
        position x, y [m], velocity ẋ, ẏ [m/s], acceleration ẍ, ÿ [m/s²], and the
        interaction force F_x, F_y [N] measured at the hand at this step.
        Normalisation (Table 2) is the model's business, not the loop's.
    q:
        (2,) actual joint angles (shoulder, elbow) at t [rad].
    qd:
        (2,) actual joint velocities at t [rad/s].
    tau_prev:
        (2,) total torque applied over the previous control interval [t-1, t) [N·m]
        (zeros at the first step of a movement).
    dt:
        control interval [s].
    """

    x: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau_prev: np.ndarray
    dt: float


@runtime_checkable
class InverseModel(Protocol):
    """A learned inverse model driven by the simulation loop.

    Every method takes and returns physical units: torques in N·m, the input ``x``
    as described in :class:`Step`.
    """

    n_in: int
    n_out: int

    def start_session(self, inputs: np.ndarray) -> None:
        """Called once before a training session, with that session's (N, n_in) inputs
        (recorded under PD control alone). LWPR re-initialises D from them (eq. 3.5);
        a model that needs nothing may ignore it."""
        ...

    def start_movement(self) -> None:
        """Called before the first step of every movement: the next step has no
        predecessor (forget any per-step memory such as the previous state)."""
        ...

    def feedforward(self, step: Step) -> np.ndarray:
        """τ̂_FF(t): (n_out,) feed-forward torque for this step [N·m]."""
        ...

    def learn(self, step: Step, target: np.ndarray) -> None:
        """Train on ``step`` (the previous step, t-1) with the feedback-error pseudo-target
        τ̂_FF(t-1) + τ_FB(t) (eq. 2.5), (n_out,) [N·m]."""
        ...

    def size(self) -> int:
        """Model size for reports: receptive fields summed over outputs, or modules."""
        ...

    def diagnostics(self) -> np.ndarray:
        """Per-step vector the loop records (may be empty); see :class:`InverseModelBase`."""
        ...


class InverseModelBase:
    """Convenience base: no-op session and movement hooks, empty diagnostics, and the
    declarations the tools read from the class (the registry,
    :mod:`motorlearn.experiments.architectures`, refuses a class whose declaration is
    incomplete).

    Subclasses implement :meth:`feedforward`, :meth:`learn` and :meth:`size`, and declare
    :attr:`name`, :attr:`label`, :attr:`step_cost_s` and their :attr:`parameters`.
    """

    n_in: int = 8
    n_out: int = 2
    name: ClassVar[str] = ""
    """Its key in configurations, on the command line and in results."""
    label: ClassVar[str] = ""
    """How tables and figures name it."""
    short: ClassVar[str] = ""
    """Its label on axis ticks (default: :attr:`label`)."""
    level: ClassVar[str] = "arm"
    """``"arm"``: learned step by step on the arm (the loop drives it); ``"trial"``: updated
    once per trial."""
    step_cost_s: ClassVar[float | None] = None
    """Wall time of one control step (feedforward + learn, compiled where offered) [s], for
    the run-time estimate (:mod:`motorlearn.experiments.feasibility`); required."""
    table: ClassVar[str | None] = None
    """The configuration table of its parameters (``[mosaic]``); default: :attr:`name`."""
    parameters: ClassVar[tuple[Any, ...]] = ()
    """Its parameters, each a :class:`motorlearn.constraints.Param`: the keys its table and
    ``--set TABLE.key=...`` accept, checked by the declared constraint."""
    aliases: ClassVar[tuple[str, ...]] = ()
    """Further names the registry accepts; the first is the one the phenomena scorecard
    gives it."""
    switching_after_sequential: ClassVar[bool] = False
    """Also run the comparison's switching test after the sequential protocol (the model
    infers the context on its own)."""
    contract_version: ClassVar[int | None] = None
    """The learner contract's version (:data:`motorlearn.__contract_version__`) the model was
    written for; None: the current one. The registry refuses a model of another version."""
    reports_responsibilities: bool = False
    """Capability: :meth:`diagnostics` are the responsibilities of the model's modules (they
    sum to 1; the comparison reads module selection from them)."""
    receptive_fields: bool = False
    """Capability: the model names its most active receptive field for inputs,
    ``most_active_rf(x (N, n_in)) -> (N,) int`` (the comparison reads RF ownership from it)."""
    sees_force: bool = False
    """Capability: :meth:`feedforward` reads the measured interaction force ``Step.x[6:8]`` (the
    paper's key input; the phenomena scorecard reports which architectures have it)."""

    @classmethod
    def from_protocol(cls, protocol: Any, params: Mapping[str, Any], seed: int) -> Any:
        """A fresh model from the run's protocol (a
        :class:`~motorlearn.experiments.config.Config`: arm, normalisation, ``[lwpr]``),
        ``params`` the values of its table and ``seed``. Default: ``cls(**params)``, with
        ``seed=seed`` when the constructor takes one."""
        import inspect

        kwargs = dict(params)
        if "seed" in inspect.signature(cls).parameters:
            kwargs["seed"] = seed
        return cls(**kwargs)

    def start_session(self, inputs: np.ndarray) -> None:
        """No session preparation by default."""

    def start_movement(self) -> None:
        """No per-movement memory by default."""

    def diagnostics(self) -> np.ndarray:
        """A small vector recorded by the loop at every step when non-empty: e.g. the
        responsibilities of MOSAIC's modules, or LWPR's most active RF per output. The loop
        records it for every architecture alike; it is never interpreted by the loop."""
        return _EMPTY

    def feedforward(self, step: Step) -> np.ndarray:
        raise NotImplementedError

    def learn(self, step: Step, target: np.ndarray) -> None:
        raise NotImplementedError

    def size(self) -> int:
        raise NotImplementedError


_EMPTY = np.zeros(0)
