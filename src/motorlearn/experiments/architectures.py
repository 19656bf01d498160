"""The registry of architectures: name → how to build the model, from the configuration.

An architecture is one :class:`Architecture` entry: its label, the configuration table that
holds its parameters (and the keys that table accepts), and a builder. What the comparison
measures of a model follows from capabilities the model declares itself
(``reports_responsibilities``: its diagnostics are module responsibilities; ``receptive_fields``: it
can name its most active receptive field; ``sees_force``: its feed-forward reads the measured
interaction force), so adding an architecture is one :func:`register` call: the comparison and
the phenomena scorecard both build their models here. Builders import their model lazily: the
registry costs nothing to import.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from motorlearn.errors import ConfigError
from motorlearn.learning.interface import InverseModel

__all__ = ["ARCHITECTURES", "Architecture", "UnknownArchitecture", "build", "get", "register"]


class UnknownArchitecture(ConfigError):
    """A name that is not in the registry (the message lists the known ones)."""


@dataclass(frozen=True)
class Architecture:
    """One architecture of the registry.

    name:
        Its key in configurations and results.
    label:
        How tables and figures name it; ``short`` for axis ticks.
    table:
        The configuration table of its parameters (``[mosaic]``), or None when it is built
        from the protocol's own sections (LWPR: ``[lwpr]``, ``[normalisation]``).
    keys:
        The keys that table accepts.
    builder:
        ``builder(protocol, params, seed) -> InverseModel``: protocol the
        :class:`~motorlearn.experiments.config.Config`, params the table's values.
    switching_after_sequential:
        Also run the switching test after the sequential protocol (the architecture is meant
        to infer the context on its own, as HMM-MOSAIC).
    model:
        ``"module:Class"`` of the model, whose constructor defaults give the types the
        table's values must have (None: no such check).
    check:
        Further checks of the table (raise ValueError naming the key), or None.
    aliases:
        Further names :func:`get` accepts (the scorecard's ``mosaic`` for ``mosaic3``); the
        first is the name the scorecard gives it.
    """

    name: str
    label: str
    short: str
    table: str | None
    keys: frozenset[str]
    builder: Callable[[Any, Mapping[str, Any], int], InverseModel]
    switching_after_sequential: bool = False
    model: str | None = None
    check: Callable[[Mapping[str, Any]], None] | None = None
    aliases: tuple[str, ...] = ()

    def model_class(self) -> type | None:
        """The model's class (imported on demand), or None."""
        if self.model is None:
            return None
        import importlib

        module, name = self.model.split(":")
        return getattr(importlib.import_module(module), name)


_REGISTRY: dict[str, Architecture] = {}


_ALIASES: dict[str, str] = {}


def register(arch: Architecture) -> Architecture:
    """Add an architecture (its name and aliases must be new)."""
    for n in (arch.name, *arch.aliases):
        if n in _REGISTRY or n in _ALIASES:
            raise ValueError(f"name: architecture {n!r} is already registered")
    _REGISTRY[arch.name] = arch
    for n in arch.aliases:
        _ALIASES[n] = arch.name
    return arch


def get(name: str) -> Architecture:
    """The registered architecture ``name`` (or alias); :class:`UnknownArchitecture` otherwise."""
    try:
        return _REGISTRY[_ALIASES.get(name, name)]
    except (KeyError, TypeError):
        known = ", ".join(f"{a.name} ({', '.join(a.aliases)})" if a.aliases else a.name
                          for a in _REGISTRY.values())
        raise UnknownArchitecture(f"architecture {name!r} is unknown (known: {known})") from None


def names() -> tuple[str, ...]:
    """The registered names, in registration order."""
    return tuple(_REGISTRY)


def build(name: str, protocol: Any, params: Mapping[str, Any], seed: int) -> InverseModel:
    """A fresh model of architecture ``name``."""
    return get(name).builder(protocol, params, seed)


# ------------------------------------------------------------------------------ the entries
def _arm(protocol: Any) -> Any:
    from motorlearn.arm import TwoLinkArm

    return TwoLinkArm(protocol.arm.preset, shoulder=protocol.arm.shoulder)


def _lwpr(protocol: Any, params: Mapping[str, Any], seed: int) -> InverseModel:
    from motorlearn.learning.lwpr_model import LWPRInverseModel

    return LWPRInverseModel.from_config(protocol)


def _lwpr_no_force(protocol: Any, params: Mapping[str, Any], seed: int) -> InverseModel:
    from motorlearn.learning.lwpr_no_force import LWPRNoForceInverseModel

    return LWPRNoForceInverseModel.from_config(protocol)


def _mosaic(n_modules: int) -> Callable[[Any, Mapping[str, Any], int], InverseModel]:
    def builder(protocol: Any, params: Mapping[str, Any], seed: int) -> InverseModel:
        from motorlearn.mosaic.softmax import SoftmaxMOSAIC

        return SoftmaxMOSAIC(_arm(protocol), n_modules, seed=seed, **params)

    return builder


def _hmm_mosaic(protocol: Any, params: Mapping[str, Any], seed: int) -> InverseModel:
    from motorlearn.mosaic.hmm_mosaic import HMMMOSAIC

    return HMMMOSAIC(_arm(protocol), 3, seed=seed, **params)


def _global_network(protocol: Any, params: Mapping[str, Any], seed: int) -> InverseModel:
    from motorlearn.mosaic.global_network import GlobalNetworkInverseModel

    nrm = protocol.normalisation  # the same ranges as LWPR's inputs and outputs
    p = dict(params)
    if "hidden" in p:
        p["hidden"] = tuple(p["hidden"])
    return GlobalNetworkInverseModel(seed=seed, input_ranges=nrm.input_ranges(),
                                     output_ranges=nrm.output_ranges(), **p)


MOSAIC_KEYS = frozenset({
    "sigma", "sigma_mode", "sigma_rate", "sigma_min", "prior_mixing", "arm_spread",
    "init_object_range", "prior_var_forward", "prior_var_inverse", "forgetting_forward",
    "forgetting_inverse", "max_trace", "revive_window", "revive_usage", "revive_spread",
})
HMM_MOSAIC_KEYS = (MOSAIC_KEYS - {"sigma_mode", "sigma_rate", "prior_mixing"}) | {
    "init_stay", "em_window", "em_iterations", "count_decay", "transmat_prior", "min_transition",
    "learn_sigma", "prior_strength",
}
GLOBAL_NETWORK_KEYS = frozenset({"hidden", "activation", "learning_rate", "batch_size",
                                 "buffer_size", "update_every", "l2"})

def _check_hidden(params: Mapping[str, Any]) -> None:
    h = params.get("hidden", [1])
    if (not isinstance(h, list | tuple) or not h
            or not all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in h)):
        raise ValueError(f"hidden: expected a list of positive layer widths, got {h!r}")


_SOFTMAX = "motorlearn.mosaic.softmax:SoftmaxMOSAIC"
register(Architecture("lwpr", "LWPR (force input)", "LWPR", None, frozenset(), _lwpr,
                      model="motorlearn.learning.lwpr_model:LWPRInverseModel"))
register(Architecture("lwpr_no_force", "LWPR without force input", "LWPR-noF", None, frozenset(),
                      _lwpr_no_force,
                      model="motorlearn.learning.lwpr_no_force:LWPRNoForceInverseModel"))
register(Architecture("mosaic3", "MOSAIC, 3 modules", "MOSAIC", "mosaic", MOSAIC_KEYS,
                      _mosaic(3), model=_SOFTMAX, aliases=("mosaic",)))
register(Architecture("mosaic4", "MOSAIC, 4 modules (1 spare)", "MOSAIC4", "mosaic", MOSAIC_KEYS,
                      _mosaic(4), model=_SOFTMAX))
register(Architecture("hmm_mosaic3", "HMM-MOSAIC, 3 modules", "HMM-MOSAIC", "hmm_mosaic",
                      HMM_MOSAIC_KEYS, _hmm_mosaic, switching_after_sequential=True,
                      model="motorlearn.mosaic.hmm_mosaic:HMMMOSAIC", aliases=("hmm_mosaic",)))
register(Architecture("global_network", "global network (MLP)", "global network",
                      "global_network", GLOBAL_NETWORK_KEYS, _global_network,
                      model="motorlearn.mosaic.global_network:GlobalNetworkInverseModel",
                      check=_check_hidden))

ARCHITECTURES: tuple[str, ...] = names()
"""The architectures registered here, in order (the comparison's default list)."""
