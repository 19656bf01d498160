"""The registry of architectures: name → how to build the model, from the configuration.

Everything the tools need of a model is declared on its class
(:class:`~motorlearn.learning.interface.InverseModelBase`: ``name``, ``label``, ``short``,
``level``, ``step_cost_s``, ``table``, ``parameters``, ``aliases``, the capabilities
``reports_responsibilities``, ``receptive_fields`` and ``sees_force``, and the builder
``from_protocol``); :func:`declared` reads it into an :class:`Architecture` entry and refuses
an incomplete one. Adding a built-in model is its own file plus one line of :data:`BUILTINS`;
a model of another package is found through the entry-point group ``motorlearn.models``
(:mod:`motorlearn.plugins`). The registry is filled on first use: importing it costs nothing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from motorlearn.errors import ConfigError, check_keys
from motorlearn.learning.interface import InverseModel

__all__ = ["BUILTINS", "Architecture", "UnknownArchitecture", "build",
           "builtin_names", "check_params", "declared", "get", "names", "register"]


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
    step_cost_s: float | None = None
    """Wall time of one control step [s] for the run-time estimate (None: not declared)."""
    level: str = "arm"
    cls: type | None = None
    """The declaring class, when the entry was read from one (:func:`declared`)."""

    def model_class(self) -> type | None:
        """The model's class (imported on demand), or None."""
        if self.cls is not None:
            return self.cls
        if self.model is None:
            return None
        import importlib

        module, name = self.model.split(":")
        return getattr(importlib.import_module(module), name)


_REGISTRY: dict[str, Architecture] = {}


_ALIASES: dict[str, str] = {}

BUILTINS: tuple[str, ...] = (
    "motorlearn.learning.lwpr_model:LWPRInverseModel",
    "motorlearn.learning.lwpr_no_force:LWPRNoForceInverseModel",
    "motorlearn.mosaic.softmax:SoftmaxMOSAIC",
    "motorlearn.mosaic.softmax:SoftmaxMOSAIC4",
    "motorlearn.mosaic.hmm_mosaic:HMMMOSAIC",
    "motorlearn.mosaic.global_network:GlobalNetworkInverseModel",
)
"""The built-in models, ``"module:Class"``, in the comparison's order."""

_loaded = False


def _load() -> None:
    """Register the built-ins, then the plugins (once)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    import importlib

    for ref in BUILTINS:
        module, cls = ref.split(":")
        register(declared(getattr(importlib.import_module(module), cls), model=ref))
    from motorlearn.plugins import load_models

    load_models(_add_plugin)


def _add_plugin(name: str, value: str, cls: type) -> None:
    """Register the model class of entry point ``name = value`` (ValueError: refused)."""
    arch = declared(cls, model=value)
    if arch.name != name:
        raise ValueError(f"{value}.name is {arch.name!r}; the entry point names it {name!r}")
    if arch.level != "arm":
        raise ValueError(f"{value}.level: only arm-level plugins are supported, "
                         f"got {arch.level!r}")
    register(arch)


def declared(cls: type, model: str | None = None) -> Architecture:
    """The :class:`Architecture` entry that ``cls`` declares; ValueError naming the missing
    or bad declaration (``Class.step_cost_s: ...``)."""
    from motorlearn.learning.compiled import CONTRACT_VERSION

    where = getattr(cls, "__qualname__", repr(cls))

    def need(attr: str, ok: Callable[[Any], bool], what: str) -> Any:
        v = getattr(cls, attr, None)
        if not ok(v):
            raise ValueError(f"{where}.{attr}: expected {what}, got {v!r}")
        return v

    name = need("name", lambda v: isinstance(v, str) and v.isidentifier(),
                "the model's name (an identifier)")
    label = need("label", lambda v: isinstance(v, str) and bool(v), "a non-empty label")
    level = need("level", lambda v: v in ("arm", "trial"), '"arm" or "trial"')
    cost = need("step_cost_s", lambda v: isinstance(v, int | float) and not isinstance(v, bool)
                and math.isfinite(v) and v > 0,
                "the wall time of one control step in seconds (> 0; the run-time estimate "
                "reads it)")
    version = getattr(cls, "contract_version", None)
    if version is not None and version != CONTRACT_VERSION:
        raise ValueError(f"{where}.contract_version: written for learner contract version "
                         f"{version!r}; this motorlearn implements version {CONTRACT_VERSION}")
    params = tuple(getattr(cls, "parameters", ()) or ())
    for p in params:
        if not isinstance(getattr(p, "name", None), str):
            raise ValueError(f"{where}.parameters: expected motorlearn.constraints.Param "
                             f"entries, got {p!r}")
    table = getattr(cls, "table", None)
    if table is None and params:
        table = name
    if not callable(getattr(cls, "from_protocol", None)):
        raise ValueError(f"{where}.from_protocol: expected a classmethod "
                         "from_protocol(protocol, params, seed) -> model")
    check = _param_check(params) if any(p.constraint is not None for p in params) else None
    return Architecture(
        name, label, getattr(cls, "short", "") or label, table,
        frozenset(p.name for p in params), cls.from_protocol,
        switching_after_sequential=bool(getattr(cls, "switching_after_sequential", False)),
        model=model, check=check, aliases=tuple(getattr(cls, "aliases", ())),
        step_cost_s=float(cost), level=level, cls=cls)


def _param_check(params: tuple[Any, ...]) -> Callable[[Mapping[str, Any]], None]:
    by_name = {p.name: p for p in params}

    def check(table: Mapping[str, Any]) -> None:
        for k, v in table.items():
            by_name[k].check(v)

    return check


def check_params(arch: Architecture, table: Mapping[str, Any]) -> dict[str, Any]:
    """The values of ``arch``'s configuration table, checked: unknown keys refused (the known
    ones listed), each value of the type of its default (the declared one, else the
    constructor's: a number, an integer, true/false, a string, a list), then against the
    declared constraints. ValueError naming ``table.key`` and the value; the constructor
    checks the rest when the model is built."""
    import inspect

    name = arch.table or arch.name
    check_keys(name, table, arch.keys, error=ValueError)
    cls = arch.model_class()
    declared_defaults = {p.name: p.default for p in getattr(cls, "parameters", ())
                         if getattr(p, "default", None) is not None}
    signature: dict[str, inspect.Parameter] = {}
    for c in reversed(cls.__mro__ if cls is not None else ()):  # a subclass's default wins
        init = c.__dict__.get("__init__")
        if init is not None:
            signature.update(inspect.signature(init).parameters)
    for key, v in table.items():
        default = declared_defaults.get(key, signature[key].default if key in signature
                                        else inspect.Parameter.empty)
        if isinstance(default, bool):
            ok, kind = isinstance(v, bool), "true or false"
        elif isinstance(default, int):
            ok, kind = isinstance(v, int) and not isinstance(v, bool), "an integer"
        elif isinstance(default, float):
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            kind = "a finite number"
        elif isinstance(default, str):
            ok, kind = isinstance(v, str), "a string"
        elif isinstance(default, tuple | list):
            ok, kind = isinstance(v, list | tuple), "a list"
        else:
            continue
        if not ok:
            raise ValueError(f"{name}.{key}: expected {kind}, got {v!r}")
    out = dict(table)
    if arch.check is not None:
        try:
            arch.check(out)
        except ValueError as exc:
            raise ValueError(f"{name}.{exc}") from None
    return out


def register(arch: Architecture | type) -> Architecture:
    """Add an architecture, given as its entry or as a model class that declares one (its
    name and aliases must be new)."""
    if isinstance(arch, type):
        arch = declared(arch)
    for n in (arch.name, *arch.aliases):
        if n in _REGISTRY or n in _ALIASES:
            raise ValueError(f"name: architecture {n!r} is already registered")
    _REGISTRY[arch.name] = arch
    for n in arch.aliases:
        _ALIASES[n] = arch.name
    return arch


def get(name: str) -> Architecture:
    """The registered architecture ``name`` (or alias); :class:`UnknownArchitecture` otherwise."""
    _load()
    try:
        return _REGISTRY[_ALIASES.get(name, name)]
    except (KeyError, TypeError):
        known = ", ".join(f"{a.name} ({', '.join(a.aliases)})" if a.aliases else a.name
                          for a in _REGISTRY.values())
        raise UnknownArchitecture(f"architecture {name!r} is unknown (known: {known})") from None


def names() -> tuple[str, ...]:
    """The registered names, in registration order (the built-ins, then the plugins)."""
    _load()
    return tuple(_REGISTRY)


def builtin_names() -> tuple[str, ...]:
    """The built-in architectures' names, in order (the comparison's default list)."""
    _load()
    return tuple(a.name for a in _REGISTRY.values() if a.model in BUILTINS)


def build(name: str, protocol: Any, params: Mapping[str, Any], seed: int) -> InverseModel:
    """A fresh model of architecture ``name``."""
    return get(name).builder(protocol, params, seed)


def __getattr__(name: str) -> Any:
    if name == "ARCHITECTURES":
        return builtin_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
