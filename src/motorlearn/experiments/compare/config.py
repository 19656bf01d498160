"""The schema of compare.toml: the protocol, seeds, the interleaved protocol, the switching
test and the architectures' parameter tables (declared by the registry); refusals name the key."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from motorlearn.errors import ConfigError, check_keys
from motorlearn.experiments import architectures as registry
from motorlearn.experiments.architectures import ARCHITECTURES

__all__ = [
    "DEFAULT_COMPARE_CONFIG",
    "CompareConfig",
    "CompareConfigError",
    "InterleavedConfig",
    "SwitchingConfig",
    "compare_config_from_dict",
    "load_compare_config",
    "make_model",
]

DEFAULT_COMPARE_CONFIG = Path(str(resources.files("motorlearn") / "configs" / "compare.toml"))
"""The shipped comparison configuration (package data)."""


class CompareConfigError(ConfigError):
    """A refused comparison configuration (the message names the key)."""


# ----------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class InterleavedConfig:
    """Interleaved protocol: ``n_movements`` OU movements of ``duration`` s with the object
    switching after dwell times uniform in ``dwell`` [s]; PD gains × ``gain_scale`` while
    training (the paper's object-3 factor: one gain for all objects since they switch within a
    movement); evaluation with the base gains on ``eval_duration`` s per object.
    ``segmented``: run each training movement as consecutive single-object pieces with the
    plant state carried over (``run_movement(..., reset=False)``) instead of one call with an
    ``environment_schedule``: physically the same movement, but a model's compiled movement
    kernel (LWPR's) applies to every piece; costs one untrained sample and one forward-model
    transition per change. ``update_period``: the feedback-error-learning update period of each
    architecture during interleaved training (an architecture left out uses the sequential
    protocol's ``fel.update_period``); a learner hyper-parameter: LWPR, which fits its newest
    samples almost exactly, diverges when trained at every step (see the reproduction's
    report), while MOSAIC's responsibility-weighted RLS modules are stable at every step and
    need those updates to specialise on objects that switch every 0.3-0.8 s."""

    n_movements: int = 9
    duration: float = 10.0
    dwell: tuple[float, float] = (0.3, 0.8)
    gain_scale: float = 4.0
    eval_duration: float = 5.0
    segmented: bool = True
    update_period: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class SwitchingConfig:
    """Switching test: one ``duration`` s movement, changes after dwell times in ``dwell`` [s];
    errors and selection measured over ``window`` s after each change."""

    duration: float = 8.0
    dwell: tuple[float, float] = (0.4, 0.8)
    window: float = 0.2


@dataclass(frozen=True)
class CompareConfig:
    """Everything `motorlearn compare` runs (see configs/compare.toml)."""

    protocol: Any  # motorlearn.experiments.config.Config
    seeds: int = 5
    processes: int = 2
    architectures: tuple[str, ...] = ARCHITECTURES
    interleaved: InterleavedConfig = field(default_factory=InterleavedConfig)
    switching: SwitchingConfig = field(default_factory=SwitchingConfig)
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    """The architectures' parameter tables by table name (``[mosaic]``, ...; see the registry)."""
    source: str = ""

    @property
    def mosaic(self) -> dict[str, Any]:
        """The ``[mosaic]`` table."""
        return self.params.get("mosaic", {})

    @property
    def hmm_mosaic(self) -> dict[str, Any]:
        """The ``[hmm_mosaic]`` table."""
        return self.params.get("hmm_mosaic", {})

    @property
    def global_network(self) -> dict[str, Any]:
        """The ``[global_network]`` table."""
        return self.params.get("global_network", {})


def _pos(name: str, v: Any, integer: bool = False) -> Any:
    ok = isinstance(v, int) if integer else isinstance(v, int | float)
    if isinstance(v, bool) or not ok or not (v > 0 and math.isfinite(v)):
        kind = "a positive integer" if integer else "a positive number"
        raise CompareConfigError(f"{name}: expected {kind}, got {v!r}")
    return v if integer else float(v)


def _interval(name: str, v: Any) -> tuple[float, float]:
    if (not isinstance(v, list | tuple) or len(v) != 2
            or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
            or not (0 < v[0] <= v[1])):
        raise CompareConfigError(f"{name}: expected [lo, hi] with 0 < lo <= hi, got {v!r}")
    return float(v[0]), float(v[1])


def _table(name: str, data: dict[str, Any], known: set[str]) -> dict[str, Any]:
    t = data.get(name, {})
    if not isinstance(t, dict):
        raise CompareConfigError(f"{name}: expected a table [{name}], got {t!r}")
    check_keys(name, t, known, error=CompareConfigError)
    return t


def compare_config_from_dict(data: dict[str, Any], source: str = "") -> CompareConfig:
    """Validate a comparison configuration (missing keys take defaults); raises
    :class:`CompareConfigError` naming the key."""
    from motorlearn.experiments.config import config_from_dict

    if not isinstance(data, dict):
        raise CompareConfigError(f"configuration: expected a table, got {data!r}")
    tables = {a.table for a in map(registry.get, registry.names()) if a.table is not None}
    known = {"seeds", "processes", "architectures", "protocol", "interleaved", "switching",
             *tables}
    check_keys("", data, known, error=CompareConfigError)
    ptable = data.get("protocol", {})
    if not isinstance(ptable, dict):
        raise CompareConfigError(f"protocol: expected a table [protocol], got {ptable!r}")
    try:
        protocol = config_from_dict(ptable)
    except ConfigError as exc:
        raise CompareConfigError(f"protocol.{exc}") from None
    seeds = _pos("seeds", data.get("seeds", 5), integer=True)
    processes = _pos("processes", data.get("processes", 2), integer=True)
    archs = data.get("architectures", list(ARCHITECTURES))
    if not isinstance(archs, list | tuple) or not archs:
        raise CompareConfigError(f"architectures: expected a non-empty list, got {archs!r}")
    for a in archs:
        if a not in registry.names():
            raise CompareConfigError(
                f"architectures: unknown {a!r} (known: {', '.join(registry.names())})")
    dup = sorted({a for a in archs if archs.count(a) > 1})
    if dup:
        raise CompareConfigError(
            f"architectures: {dup[0]!r} is listed {archs.count(dup[0])} times; each architecture "
            "once (its seeds would be counted twice)")
    it = _table("interleaved", data, {"n_movements", "duration", "dwell", "gain_scale",
                                      "eval_duration", "segmented", "update_period"})
    periods = it.get("update_period", {})
    if not isinstance(periods, dict):
        raise CompareConfigError(f"interleaved.update_period: expected a table, got {periods!r}")
    for a, v in periods.items():
        if a not in registry.names():
            raise CompareConfigError(
                f"interleaved.update_period.{a}: unknown architecture "
                f"(known: {', '.join(registry.names())})")
        _pos(f"interleaved.update_period.{a}", v, integer=True)
    d = InterleavedConfig()
    inter = InterleavedConfig(
        n_movements=_pos("interleaved.n_movements", it.get("n_movements", d.n_movements), True),
        duration=_pos("interleaved.duration", it.get("duration", d.duration)),
        dwell=_interval("interleaved.dwell", it.get("dwell", list(d.dwell))),
        gain_scale=_pos("interleaved.gain_scale", it.get("gain_scale", d.gain_scale)),
        eval_duration=_pos("interleaved.eval_duration", it.get("eval_duration", d.eval_duration)),
        segmented=it.get("segmented", d.segmented),
        update_period=dict(periods),
    )
    if not isinstance(inter.segmented, bool):
        raise CompareConfigError(f"interleaved.segmented: expected true/false, got {inter.segmented!r}")
    st = _table("switching", data, {"duration", "dwell", "window"})
    ds = SwitchingConfig()
    sw = SwitchingConfig(
        duration=_pos("switching.duration", st.get("duration", ds.duration)),
        dwell=_interval("switching.dwell", st.get("dwell", list(ds.dwell))),
        window=_pos("switching.window", st.get("window", ds.window)),
    )
    if sw.window > sw.dwell[0]:
        raise CompareConfigError(
            f"switching.window: {sw.window} s exceeds the shortest dwell {sw.dwell[0]} s")
    if sw.duration < 2 * sw.dwell[1]:
        raise CompareConfigError(f"switching.duration: {sw.duration} s is shorter than two dwells")
    params: dict[str, dict[str, Any]] = {}
    for name in registry.names():
        a = registry.get(name)
        if a.table is not None:
            table = data.get(a.table, {})
            if not isinstance(table, dict):
                raise CompareConfigError(f"{a.table}: expected a table [{a.table}], got {table!r}")
            try:
                params[a.table] = registry.check_params(a, table)
            except ValueError as exc:
                raise CompareConfigError(str(exc)) from None
    cfg = CompareConfig(protocol=protocol, seeds=seeds, processes=processes,
                        architectures=tuple(archs), interleaved=inter, switching=sw,
                        params=params, source=source)
    # build every model once: its constructor refuses bad parameters (ValueError naming
    # them) up front
    for a in cfg.architectures:
        try:
            make_model(a, cfg, 0)
        except (ValueError, TypeError) as exc:
            table = registry.get(a).table or "protocol.lwpr"
            raise CompareConfigError(f"{table}: {exc}") from None
    return cfg


def load_compare_config(path: str | Path | None = None) -> CompareConfig:
    """Read configs/compare.toml (or ``path``) and validate it."""
    from motorlearn.experiments.config import read_toml

    p = DEFAULT_COMPARE_CONFIG if path is None else Path(path)
    try:
        data = read_toml(p)
    except ConfigError as exc:
        raise CompareConfigError(str(exc)) from None
    return compare_config_from_dict(data, source=str(p))


def make_model(arch: str, cfg: CompareConfig, seed: int) -> Any:
    """A fresh model of architecture ``arch`` (a name of the registry), with its parameters
    from ``cfg``."""
    a = registry.get(arch)
    return a.builder(cfg.protocol, cfg.params.get(a.table, {}) if a.table else {}, seed)
