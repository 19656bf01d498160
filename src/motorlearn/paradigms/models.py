"""The models the scorecard runs: the architectures of the registry, and the trial-level models.

Two kinds of entry, each declared once where the model lives:

* **arm-level** — every architecture of :mod:`motorlearn.experiments.architectures`, by its name
  or alias (``mosaic`` is the registry's ``mosaic3``, ``hmm_mosaic`` its ``hmm_mosaic3``): an
  :class:`~motorlearn.learning.interface.InverseModel` of arm + environment learned step by
  step, built by the registry's builder from the comparison's configuration
  (``configs/compare.toml``, read once into :class:`ModelSettings`), so that every architecture
  is the one `motorlearn compare` runs. Its label is the registry entry's; whether it sees the
  interaction force is the model's own capability (``sees_force``). Registering an
  architecture adds it here.
* **trial-level** — a memory model of :mod:`motorlearn.memory` (single-state, two-state, COIN;
  their published default parameters, label declared on the class), which the runner puts on
  the arm (:mod:`motorlearn.paradigms.trial_level`).

Their feedback-error-learning update period comes from the scorecard configuration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from motorlearn.errors import ConfigError

__all__ = ["ModelInfo", "ModelSettings", "UnknownModel", "build_model", "describe",
           "model_names"]


class UnknownModel(ConfigError):
    """A model name that is neither an architecture of the registry nor a trial-level model."""


@dataclass(frozen=True)
class ModelSettings:
    """What the builders read: the comparison configuration (hyper-parameters of every
    architecture and the arm, controller and normalisation of the protocol)."""

    compare: Any  # motorlearn.experiments.compare.CompareConfig

    @classmethod
    def load(cls, path: Any = None) -> ModelSettings:
        from motorlearn.experiments.compare import load_compare_config

        return cls(load_compare_config(path))


@dataclass(frozen=True)
class ModelInfo:
    """What the scorecard reports of a model: its label, level and whether it sees the force."""

    name: str
    label: str
    level: str
    """``arm`` (an architecture of the registry) or ``trial`` (a memory model on the arm)."""
    sees_force: bool
    """arm: the model's feed-forward reads the measured interaction force; trial: always
    True (the trial's measured force is the model's error signal, once per trial)."""


def _trial_level() -> dict[str, Any]:
    from motorlearn.memory import MODELS

    return MODELS


def model_names() -> list[str]:
    """Every name the scorecard accepts: the registry's architectures (by their scorecard
    name: the first alias, else the name), then the trial-level models."""
    from motorlearn.experiments import architectures as registry

    arm = []
    for n in registry.names():
        a = registry.get(n)
        arm.append(a.aliases[0] if a.aliases else a.name)
    return arm + list(_trial_level())


def describe(name: str) -> ModelInfo:
    """The :class:`ModelInfo` of ``name``; :class:`UnknownModel` (listing the known names)."""
    from motorlearn.experiments import architectures as registry

    trial = _trial_level()
    if name in trial:
        return ModelInfo(name, trial[name].label, "trial", True)
    try:
        a = registry.get(name)
    except registry.UnknownArchitecture:
        raise UnknownModel(f"model: unknown model {name!r} (known: {', '.join(model_names())})"
                           ) from None
    cls = a.model_class()
    return ModelInfo(name, a.label, "arm", bool(getattr(cls, "sees_force", False)))


def build_model(name: str, settings: ModelSettings, seed: int) -> Any:
    """A fresh model ``name`` (see :func:`model_names`)."""
    info = describe(name)
    if info.level == "trial":
        from motorlearn.memory import build_model as build_memory

        return build_memory(name)  # the published default parameters
    from motorlearn.experiments.compare import make_model

    return make_model(name, settings.compare, seed)
