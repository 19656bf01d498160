"""Plugins: models and field types from other installed packages, found through entry points.

A package declares its classes in its ``pyproject.toml``::

    [project.entry-points."motorlearn.models"]
    rls = "my_package.rls:RLSInverseModel"

    [project.entry-points."motorlearn.environments"]
    spring = "my_package.fields:SpringField"

A model class declares what :class:`~motorlearn.learning.interface.InverseModelBase` lists
(name, label, level, ``step_cost_s``, ``parameters``, ...; ``contract_version``: the
:data:`motorlearn.__contract_version__` it was written for); the registry
(:mod:`motorlearn.experiments.architectures`) then offers it to ``compare``, ``phenomena``,
``run`` and ``sweep``. A field type is a class with ``field_type`` (its ``type`` in a
paradigm's ``[fields.NAME]``), ``parameters`` (:class:`~motorlearn.constraints.Param`) and
``from_spec(name, params) -> Environment``. A plugin that fails to load (its import raises, or
its declaration is refused) is reported once on stderr by name, with its error, and skipped:
the built-ins still work. :func:`errors` lists the failures.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

__all__ = ["ENVIRONMENT_GROUP", "MODEL_GROUP", "environment_types", "errors", "load_models"]

MODEL_GROUP = "motorlearn.models"
ENVIRONMENT_GROUP = "motorlearn.environments"

_ERRORS: dict[str, str] = {}
_ENVIRONMENTS: dict[str, type] | None = None


def errors() -> dict[str, str]:
    """``{"group:name": "ErrorType: message"}`` of every plugin that failed to load."""
    return dict(_ERRORS)


def _fail(group: str, name: str, exc: BaseException) -> None:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())[:500]
    _ERRORS[f"{group}:{name}"] = text
    print(f"motorlearn: plugin {name!r} ({group}) not loaded: {text}", file=sys.stderr)


def _entries(group: str) -> list[Any]:
    return sorted(entry_points(group=group), key=lambda ep: ep.name)


def load_models(add: Callable[[str, str, type], None]) -> None:
    """Load every entry point of :data:`MODEL_GROUP` and pass it to ``add(name, value, cls)``
    (the registry's: it reads the class's declaration and registers it); a failure of either
    is reported and the entry skipped."""
    for ep in _entries(MODEL_GROUP):
        try:
            cls = ep.load()
            if not isinstance(cls, type):
                raise TypeError(f"{ep.value} is not a class")
            add(ep.name, ep.value, cls)
        except Exception as exc:  # a broken plugin must not take the built-ins down
            _fail(MODEL_GROUP, ep.name, exc)


def environment_types() -> dict[str, type]:
    """The field types of :data:`ENVIRONMENT_GROUP`: ``{field_type: class}`` (loaded once)."""
    global _ENVIRONMENTS
    if _ENVIRONMENTS is not None:
        return _ENVIRONMENTS
    found: dict[str, type] = {}
    for ep in _entries(ENVIRONMENT_GROUP):
        try:
            cls = ep.load()
            kind = getattr(cls, "field_type", None)
            if kind != ep.name:
                raise ValueError(f"{ep.value}.field_type is {kind!r}; the entry point names "
                                 f"it {ep.name!r}")
            if not callable(getattr(cls, "from_spec", None)):
                raise ValueError(f"{ep.value}.from_spec: expected a classmethod "
                                 "from_spec(name, params) -> Environment")
            found[kind] = cls
        except Exception as exc:
            _fail(ENVIRONMENT_GROUP, ep.name, exc)
    _ENVIRONMENTS = found
    return found
