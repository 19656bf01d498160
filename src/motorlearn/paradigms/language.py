"""The paradigm language: a motor-adaptation experiment as data (TOML → validated dataclasses).

A paradigm is a sequence of blocks, each of N trials. Every key is validated once, here, before
anything runs; a refused value raises :class:`~motorlearn.errors.ConfigError` naming the key
(``block[2].probes.every``) and the value. The README documents the language with a complete
example; in short::

    name = "smith2006"                 # required: a name for reports
    title = "..."                      # optional: one line for reports
    seed = 2006                        # random orders and probe positions
    notes = "..."                      # optional: e.g. how trial counts were scaled
    inter_trial_interval = 2.0         # [s] onset to onset of consecutive trials: a break
                                       # of T seconds is round(T / interval) trials without
                                       # movement (models with decay; see Paradigm)

    [reach]                            # defaults of every block's reach (a block may override)
    start = [0.0, 0.45]                # [m] the start of every reach
    distance = 0.10                    # [m] of the centre-out targets
    targets = 8                        # K centre-out targets at first_deg + k·360/K degrees
    first_deg = 0.0                    # [deg from +x, counter-clockwise]
    directions_deg = [90.0]            # or: an explicit list of directions [deg]
    # target = [0.0, 0.55]             # or: one target [m] (then no distance / targets)
    order = "random"                   # "random": a fresh permutation per cycle; "given"
    movement_time = 0.6                # [s] minimum-jerk reach
    hold = 0.1                         # [s] at the target after the reach

    [channel]                          # the walls of force-channel (error-clamp) trials
    stiffness = 20000.0                # [N/m]
    damping = 250.0                    # [N s/m]

    [fields.A]                         # named environments (forces ON the hand)
    type = "viscous"                   # "viscous" (B), "curl" (b), "position" (K, rest),
    B = [[-10.1, -11.2], [-11.2, 11.1]]  # "object" (index 1-3 of Lonini et al.'s Table 1)

    [measures]
    reference_field = "A"              # the field of the ideal force in the adaptation index

    [[block]]
    name = "baseline"                  # required, unique
    trials = 40                        # required, >= 1
    environment = "null"               # "null" or a name from [fields]
    trial_type = "normal"              # "normal", "catch" (field off) or "channel"
    cue = 0.0                          # optional context cue input (models that take one)
    rest_before = 0.0                  # [s] a break before the block (models with decay)
    probes = { type = "catch", every = 8 }   # optional interspersed catch / channel trials:
                                             # every k-th trial, or fraction = f at random
                                             # positions; directions_deg = [...] for their reach
    contexts = [{ environment = "A", cue = 1.0 }, { environment = "B", cue = -1.0 }]
    context_order = "random"           # with contexts: "random" (balanced) or "alternate"

A block may override any [reach] key (``movement_time = 0.5``, ``directions_deg = [90]``).

``name`` is used as a file name (``runs/NAME``, ``fig_NAME.png``): letters, digits, ``_``,
``-`` and ``.``, starting with a letter or digit, at most :data:`MAX_NAME_LENGTH` characters.
Field strengths are bounded (:data:`MAX_FIELD_GAIN`); a value below the bound that the PD
loop cannot hold fails during the run as a divergence.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.errors import ConfigError, check_keys

__all__ = [
    "DEFAULT_INTER_TRIAL_INTERVAL",
    "FIELD_TYPES",
    "MAX_FIELD_GAIN",
    "MAX_HOLD",
    "MAX_NAME_LENGTH",
    "TRIAL_TYPES",
    "Block",
    "ChannelSpec",
    "Context",
    "FieldSpec",
    "Paradigm",
    "Probes",
    "ReachSpec",
    "load_paradigm",
    "paradigm_from_dict",
]

TRIAL_TYPES = ("normal", "catch", "channel")
"""normal: the block's environment; catch: the field is off in that trial, unannounced (null
environment); channel: stiff, damped walls along the reach line measure the lateral force."""

FIELD_TYPES = ("viscous", "curl", "position", "object")

NULL = "null"

DEFAULT_INTER_TRIAL_INTERVAL = 2.0
"""Onset-to-onset interval of consecutive trials [s]. (choice) No source read here states it
for these experiments; 2 s is a 0.6-s reach, the hold, the return to the start and the next
target's appearance. It converts a break (``rest_before``) into trials without movement."""

MAX_HOLD = 10.0
"""Longest hold at the target [s], as ``movement_time``'s bound: a trial is one reach."""

MAX_FIELD_GAIN = 1e15
"""Bound of |B|, |b|, |K| [N·s/m, N/m] of a field and of the channel's stiffness and damping.
(choice) Far above any field a manipulandum renders (tens of N·s/m, thousands of N/m) and
far below where the plant's float64 arithmetic overflows at the arm's speeds; values between
are accepted, and a loop they destabilise fails during the run (a divergence, exit 1)."""

MAX_POSITION = 10.0
"""Bound of |x|, |y| of a spring's rest position [m] (the arm reaches well under 1 m)."""

MAX_NAME_LENGTH = 100
"""Longest paradigm name: with ``fig_`` and ``.png`` it stays a valid file name."""

_NAME = re.compile(r"[^\W_][\w.-]*")


# ----------------------------------------------------------------------------- the data
@dataclass(frozen=True)
class FieldSpec:
    """A named environment, as labs write it (force ON the hand).

    type: ``viscous`` F = B ṗ (``B`` 2×2 [N·s/m]); ``curl`` F = [[0, b], [−b, 0]] ṗ
    (``b`` [N·s/m], > 0 clockwise, Lonini et al. eq. 3.2); ``position`` F = K (p − rest)
    (``K`` 2×2 [N/m], ``rest`` [m]); ``object`` one of the three hand-held objects of Lonini et
    al. (2009) Table 1 (``index`` 1-3, spring at ``rest``).
    """

    name: str
    type: str
    B: tuple[tuple[float, float], tuple[float, float]] | None = None
    b: float | None = None
    K: tuple[tuple[float, float], tuple[float, float]] | None = None
    rest: tuple[float, float] | None = None
    index: int | None = None
    params: tuple[tuple[str, Any], ...] | None = None
    """A plugin field type's parameters (:func:`motorlearn.plugins.environment_types`)."""

    def build(self) -> Any:
        """The :class:`~motorlearn.environment.Environment`."""
        from motorlearn.environment import OBJECTS, CurlField, PositionField, ViscousField

        if self.params is not None:
            from motorlearn.plugins import environment_types

            return environment_types()[self.type].from_spec(self.name, dict(self.params))
        if self.type == "viscous":
            return ViscousField(self.B, name=self.name)
        if self.type == "curl":
            return CurlField(self.b)
        if self.type == "position":
            return PositionField(self.K, self.rest, name=self.name)
        obj = OBJECTS[int(self.index)]  # type: ignore[arg-type]
        return obj.with_rest(self.rest) if self.rest is not None else obj

    def to_dict(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if v is not None}


@dataclass(frozen=True)
class ReachSpec:
    """Where and how fast a block's trials reach (SI units, angles in degrees)."""

    start: tuple[float, float] = (0.0, 0.45)
    """Start of every reach [m] (shoulder at the origin, y forward). (choice) 45 cm in front
    of the shoulder, the centre of the 8-target layout of Shadmehr & Mussa-Ivaldi (1994)."""
    distance: float = 0.10
    """Distance of the centre-out targets [m] (Shadmehr & Mussa-Ivaldi 1994: 10 cm)."""
    directions_deg: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
    """Target directions [deg from +x, counter-clockwise]."""
    target: tuple[float, float] | None = None
    """One target [m] instead of the centre-out directions."""
    order: str = "random"
    """``random``: each cycle through the targets is a fresh random permutation; ``given``."""
    movement_time: float = 0.6
    """Duration of the minimum-jerk reach [s]. (choice) 0.6 s, a typical 10-cm reach time in
    these experiments (the paper's 20-cm reach takes 1.2 s)."""
    hold: float = 0.1
    """Time at the target after the reach [s], part of the trial's movement."""

    def targets(self) -> list[tuple[np.ndarray, float]]:
        """[(target (2,) [m], direction [deg])] in the given order."""
        s = np.array(self.start)
        if self.target is not None:
            t = np.array(self.target)
            d = t - s
            return [(t, math.degrees(math.atan2(d[1], d[0])))]
        out = []
        for a in self.directions_deg:
            r = math.radians(a)
            out.append((s + self.distance * np.array([math.cos(r), math.sin(r)]), float(a)))
        return out


@dataclass(frozen=True)
class ChannelSpec:
    """The force channel's walls (Scheidt et al. 2000): stiffness [N/m], damping [N·s/m].
    (choice) stiff enough to hold the simulated hand within 1 mm of the line; see
    :class:`motorlearn.environment.ForceChannel`."""

    stiffness: float = 20000.0
    damping: float = 250.0


@dataclass(frozen=True)
class Probes:
    """Interspersed catch or channel trials in a block: every ``every``-th trial, or a
    ``fraction`` of the trials at random positions (never the first trial of the block);
    ``directions_deg`` gives the probes their own reach directions (else the block's)."""

    type: str
    every: int | None = None
    fraction: float | None = None
    directions_deg: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Context:
    """One of a block's contexts: its environment and its cue."""

    environment: str = NULL
    cue: float | None = None


@dataclass(frozen=True)
class Block:
    """N trials with one reach specification, one trial type and one or more contexts."""

    name: str
    trials: int
    reach: ReachSpec
    contexts: tuple[Context, ...]
    context_order: str = "random"
    trial_type: str = "normal"
    rest_before: float = 0.0
    probes: Probes | None = None


@dataclass(frozen=True)
class Paradigm:
    """A validated paradigm (see the module docstring); build it with :func:`load_paradigm`."""

    name: str
    blocks: tuple[Block, ...]
    fields: dict[str, FieldSpec]
    channel: ChannelSpec = field(default_factory=ChannelSpec)
    title: str = ""
    seed: int = 0
    notes: str = ""
    reference_field: str | None = None
    source: str = ""
    inter_trial_interval: float = DEFAULT_INTER_TRIAL_INTERVAL
    """Onset-to-onset interval of consecutive trials [s] (:data:`DEFAULT_INTER_TRIAL_INTERVAL`):
    a break of T seconds before a block is round(T / interval) trials without movement for the
    models that decay with time (:meth:`rest_trials`)."""
    reach: ReachSpec = field(default_factory=ReachSpec)
    """The ``[reach]`` table: the defaults every block's reach was built from."""

    def rest_trials(self, seconds: float) -> int:
        """A break of ``seconds`` as a number of trials without movement, round(T / interval),
        at most 2**53 (beyond it every state of a model with decay has long vanished)."""
        n = seconds / self.inter_trial_interval
        return int(min(round(n), 2**53)) if math.isfinite(n) else 2**53

    @property
    def n_trials(self) -> int:
        return sum(b.trials for b in self.blocks)

    def block(self, name: str) -> Block:
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(f"paradigm {self.name!r} has no block {name!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable description (what a run records of its paradigm)."""
        return {
            "name": self.name, "title": self.title, "seed": self.seed, "notes": self.notes,
            "n_trials": self.n_trials, "reference_field": self.reference_field,
            "inter_trial_interval": self.inter_trial_interval,
            "channel": self.channel.__dict__,
            "fields": {k: v.to_dict() for k, v in self.fields.items()},
            "blocks": [{"name": b.name, "trials": b.trials, "trial_type": b.trial_type,
                        "contexts": [c.__dict__ for c in b.contexts],
                        "rest_before": b.rest_before,
                        "probes": None if b.probes is None else b.probes.__dict__,
                        "reach": {**b.reach.__dict__}} for b in self.blocks],
        }


# ----------------------------------------------------------------------------- validation
def _fail(key: str, msg: str, value: Any) -> ConfigError:
    return ConfigError(f"{key}: {msg}, got {value!r}")


def _table(key: str, v: Any, known: set[str]) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise _fail(key, "expected a table", v)
    check_keys(key, v, known)
    return v


def _number(key: str, v: Any, *, low: float | None = None, strict: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _fail(key, "expected a finite number", v)
    if low is not None and (v <= low if strict else v < low):
        raise _fail(key, f"must be {'>' if strict else '>='} {low:g}", v)
    return float(v)


def _int(key: str, v: Any, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise _fail(key, f"expected an integer >= {low}", v)
    return int(v)


def _str(key: str, v: Any, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(v, str) or not v:
        raise _fail(key, "expected a non-empty string", v)
    if choices is not None and v not in choices:
        raise _fail(key, f"expected one of {', '.join(choices)}", v)
    return v


def _pair(key: str, v: Any) -> tuple[float, float]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise _fail(key, "expected [x, y]", v)
    return (_number(f"{key}[0]", v[0]), _number(f"{key}[1]", v[1]))


def _matrix(key: str, v: Any) -> tuple[tuple[float, float], tuple[float, float]]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise _fail(key, "expected a 2x2 matrix [[a, b], [c, d]]", v)
    return (_pair(f"{key}[0]", v[0]), _pair(f"{key}[1]", v[1]))


def _bounded(key: str, v: float, bound: float) -> float:
    if abs(v) > bound:
        raise _fail(key, f"must be within ±{bound:g}", v)
    return v


def _bounded_pair(key: str, v: Any, bound: float) -> tuple[float, float]:
    x, y = _pair(key, v)
    return (_bounded(f"{key}[0]", x, bound), _bounded(f"{key}[1]", y, bound))


def _bounded_matrix(key: str, v: Any, bound: float) -> tuple[tuple[float, float],
                                                            tuple[float, float]]:
    m = _matrix(key, v)
    return (_bounded_pair(f"{key}[0]", m[0], bound), _bounded_pair(f"{key}[1]", m[1], bound))


def _directions(key: str, v: Any) -> tuple[float, ...]:
    if not isinstance(v, list | tuple) or not v:
        raise _fail(key, "expected a non-empty list of directions [deg]", v)
    return tuple(_number(f"{key}[{i}]", a) for i, a in enumerate(v))


_REACH_KEYS = {"start", "distance", "targets", "first_deg", "directions_deg", "target", "order",
               "movement_time", "hold"}


def _reach(key: str, data: dict[str, Any], base: ReachSpec) -> ReachSpec:
    """A ReachSpec from the reach keys present in ``data`` over ``base``."""
    kw: dict[str, Any] = {}
    if "start" in data:
        kw["start"] = _pair(f"{key}.start", data["start"])
    if "distance" in data:
        kw["distance"] = _number(f"{key}.distance", data["distance"], low=0.0, strict=True)
    if "target" in data:
        for other in ("targets", "directions_deg", "distance", "first_deg"):
            if other in data:
                raise ConfigError(f"{key}.target: give either a target or centre-out targets "
                                  f"({other}), not both")
        kw["target"] = _pair(f"{key}.target", data["target"])
    elif "directions_deg" in data:
        if "targets" in data or "first_deg" in data:
            raise ConfigError(f"{key}.directions_deg: give either directions_deg or targets "
                              "(with first_deg), not both")
        kw["directions_deg"] = _directions(f"{key}.directions_deg", data["directions_deg"])
        kw["target"] = None
    elif "targets" in data or "first_deg" in data:
        k = _int(f"{key}.targets", data.get("targets", len(base.directions_deg)), 1)
        a0 = _number(f"{key}.first_deg", data.get("first_deg", 0.0))
        kw["directions_deg"] = tuple(a0 + 360.0 * i / k for i in range(k))
        kw["target"] = None
    if "order" in data:
        kw["order"] = _str(f"{key}.order", data["order"], ("random", "given"))
    if "movement_time" in data:
        kw["movement_time"] = _number(f"{key}.movement_time", data["movement_time"], low=0.05)
        if kw["movement_time"] > 10.0:
            raise _fail(f"{key}.movement_time", "must be <= 10 s", data["movement_time"])
    if "hold" in data:
        kw["hold"] = _number(f"{key}.hold", data["hold"], low=0.0)
        if kw["hold"] > MAX_HOLD:
            raise _fail(f"{key}.hold", f"must be <= {MAX_HOLD:g} s (the time at the target "
                        "after one reach)", data["hold"])
    merged = {**base.__dict__, **kw}
    spec = ReachSpec(**merged)
    if spec.target is not None and np.allclose(spec.target, spec.start):
        raise _fail(f"{key}.target", "must differ from the start", list(spec.target))
    return spec


def _plugin_field(key: str, name: str, data: Any, cls: type) -> FieldSpec:
    """A field of a plugin type: its declared parameters (defaults filled in, each checked
    by its constraint)."""
    declared = {p.name: p for p in getattr(cls, "parameters", ())}
    d = _table(key, data, {"type", *declared})
    values = []
    for k, p in declared.items():
        if k not in d and p.default is None:
            raise ConfigError(f"{key}.{k}: required for a {d['type']} field")
        try:
            values.append((k, p.check(d[k], f"{key}.") if k in d else p.default))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    return FieldSpec(name=name, type=d["type"], params=tuple(values))


def _field(key: str, name: str, data: Any) -> FieldSpec:
    from motorlearn.plugins import environment_types

    plugins = environment_types()
    if isinstance(data, dict) and data.get("type") in plugins and data["type"] not in FIELD_TYPES:
        return _plugin_field(key, name, data, plugins[data["type"]])
    d = _table(key, data, {"type", "B", "b", "K", "rest", "index"})
    kind = _str(f"{key}.type", d.get("type"), (*FIELD_TYPES, *plugins))
    need = {"viscous": {"B"}, "curl": {"b"}, "position": {"K", "rest"}, "object": {"index"}}[kind]
    allowed = need | ({"rest"} if kind == "object" else set())
    for k in need:
        if k not in d:
            raise ConfigError(f"{key}.{k}: required for a {kind} field")
    check_keys(key, d, allowed | {"type"}, what=f"key of a {kind} field")
    spec = FieldSpec(
        name=name, type=kind,
        B=_bounded_matrix(f"{key}.B", d["B"], MAX_FIELD_GAIN) if "B" in d else None,
        b=_bounded(f"{key}.b", _number(f"{key}.b", d["b"]), MAX_FIELD_GAIN)
        if "b" in d else None,
        K=_bounded_matrix(f"{key}.K", d["K"], MAX_FIELD_GAIN) if "K" in d else None,
        rest=_bounded_pair(f"{key}.rest", d["rest"], MAX_POSITION) if "rest" in d else None,
        index=_int(f"{key}.index", d["index"], 1) if "index" in d else None,
    )
    if spec.index is not None and spec.index > 3:
        raise _fail(f"{key}.index", "expected 1, 2 or 3 (Lonini et al. 2009, Table 1)", spec.index)
    return spec


def _env_name(key: str, v: Any, fields: dict[str, FieldSpec]) -> str:
    name = _str(key, v)
    if name != NULL and name not in fields:
        known = ", ".join([NULL, *sorted(fields)])
        raise _fail(key, f"unknown environment (known: {known})", v)
    return name


_BLOCK_KEYS = {"name", "trials", "environment", "trial_type", "cue", "rest_before", "probes",
               "contexts", "context_order"} | _REACH_KEYS


def _block(i: int, data: Any, base: ReachSpec, fields: dict[str, FieldSpec]) -> Block:
    key = f"block[{i}]"
    d = _table(key, data, _BLOCK_KEYS)
    if "name" not in d:
        raise ConfigError(f"{key}.name: required")
    if "trials" not in d:
        raise ConfigError(f"{key}.trials: required")
    name = _str(f"{key}.name", d["name"])
    trials = _int(f"{key}.trials", d["trials"], 1)
    reach = _reach(key, d, base)
    trial_type = _str(f"{key}.trial_type", d.get("trial_type", "normal"), TRIAL_TYPES)
    rest = _number(f"{key}.rest_before", d.get("rest_before", 0.0), low=0.0)
    if "contexts" in d:
        if "environment" in d or "cue" in d:
            raise ConfigError(f"{key}.contexts: give either contexts or environment/cue, not both")
        raw = d["contexts"]
        if not isinstance(raw, list) or len(raw) < 1:
            raise _fail(f"{key}.contexts", "expected a non-empty list of tables", raw)
        contexts = []
        for j, c in enumerate(raw):
            ck = f"{key}.contexts[{j}]"
            cd = _table(ck, c, {"environment", "cue"})
            contexts.append(Context(
                environment=_env_name(f"{ck}.environment", cd.get("environment", NULL), fields),
                cue=_number(f"{ck}.cue", cd["cue"]) if "cue" in cd else None))
        ctx = tuple(contexts)
    else:
        ctx = (Context(environment=_env_name(f"{key}.environment", d.get("environment", NULL),
                                             fields),
                       cue=_number(f"{key}.cue", d["cue"]) if "cue" in d else None),)
    order = _str(f"{key}.context_order", d.get("context_order", "random"), ("random", "alternate"))
    probes = None
    if "probes" in d:
        pk = f"{key}.probes"
        pd_ = _table(pk, d["probes"], {"type", "every", "fraction", "directions_deg"})
        ptype = _str(f"{pk}.type", pd_.get("type"), ("catch", "channel"))
        if ("every" in pd_) == ("fraction" in pd_):
            raise ConfigError(f"{pk}: give exactly one of every or fraction")
        every = _int(f"{pk}.every", pd_["every"], 2) if "every" in pd_ else None
        frac = None
        if "fraction" in pd_:
            frac = _number(f"{pk}.fraction", pd_["fraction"], low=0.0, strict=True)
            if frac >= 1.0:
                raise _fail(f"{pk}.fraction", "must be < 1", pd_["fraction"])
        dirs = _directions(f"{pk}.directions_deg", pd_["directions_deg"]) \
            if "directions_deg" in pd_ else None
        if dirs is not None and reach.target is not None:
            raise ConfigError(f"{pk}.directions_deg: the block reaches one target; probe "
                              "directions need centre-out targets")
        if trial_type != "normal":
            raise ConfigError(f"{pk}: probes need trial_type = \"normal\", got {trial_type!r}")
        probes = Probes(ptype, every, frac, dirs)
    return Block(name=name, trials=trials, reach=reach, contexts=ctx, context_order=order,
                 trial_type=trial_type, rest_before=rest, probes=probes)


_TOP_KEYS = {"name", "title", "seed", "notes", "reach", "channel", "fields", "measures", "block",
             "inter_trial_interval"}


def _name(v: Any) -> str:
    name = _str("name", v)
    if len(name) > MAX_NAME_LENGTH or not _NAME.fullmatch(name):
        raise _fail("name", "must be usable as a file name (letters, digits, '_', '-' and '.', "
                    f"starting with a letter or digit, at most {MAX_NAME_LENGTH} characters)",
                    v)
    return name


def paradigm_from_dict(data: dict[str, Any], source: str = "") -> Paradigm:
    """Validate a parsed paradigm file (see the module docstring); ConfigError names the key."""
    d = _table("paradigm", data, _TOP_KEYS)
    if "name" not in d:
        raise ConfigError("name: required (a name for the paradigm)")
    name = _name(d["name"])
    seed = _int("seed", d.get("seed", 0), 0)
    iti = _number("inter_trial_interval",
                  d.get("inter_trial_interval", DEFAULT_INTER_TRIAL_INTERVAL), low=0.0,
                  strict=True)
    reach = _reach("reach", _table("reach", d.get("reach", {}), _REACH_KEYS), ReachSpec())
    ch = _table("channel", d.get("channel", {}), {"stiffness", "damping"})
    channel = ChannelSpec(
        stiffness=_bounded("channel.stiffness", _number(
            "channel.stiffness", ch.get("stiffness", 20000.0), low=0.0, strict=True),
            MAX_FIELD_GAIN),
        damping=_bounded("channel.damping", _number(
            "channel.damping", ch.get("damping", 250.0), low=0.0), MAX_FIELD_GAIN))
    fraw = d.get("fields", {})
    if not isinstance(fraw, dict):
        raise _fail("fields", "expected a table of named fields", fraw)
    fields: dict[str, FieldSpec] = {}
    for fname, fd in fraw.items():
        if fname == NULL:
            raise ConfigError(f"fields.{NULL}: reserved name (the null field needs no entry)")
        fields[fname] = _field(f"fields.{fname}", fname, fd)
    meas = _table("measures", d.get("measures", {}), {"reference_field"})
    ref = None
    if "reference_field" in meas:
        ref = _str("measures.reference_field", meas["reference_field"])
        if ref not in fields:
            raise _fail("measures.reference_field", "expected a name from [fields]", ref)
    raw_blocks = d.get("block")
    if not isinstance(raw_blocks, list) or not raw_blocks:
        raise ConfigError("block: a paradigm needs at least one [[block]]")
    blocks = tuple(_block(i, b, reach, fields) for i, b in enumerate(raw_blocks))
    seen: set[str] = set()
    for i, b in enumerate(blocks):
        if b.name in seen:
            raise _fail(f"block[{i}].name", "duplicate block name", b.name)
        seen.add(b.name)
    cued = [b for b in blocks if any(c.cue is not None for c in b.contexts)]
    if cued:
        for i, b in enumerate(blocks):
            if any(c.cue is None for c in b.contexts):
                raise ConfigError(f"block[{i}].cue: every trial needs a cue once any block has "
                                  f"one (block {cued[0].name!r} does); give this block a cue too")
    uses_channel = any(b.trial_type == "channel" or (b.probes and b.probes.type == "channel")
                       for b in blocks)
    if uses_channel and ref is None:
        named = [c.environment for b in blocks for c in b.contexts if c.environment != NULL]
        if not named:
            raise ConfigError("measures.reference_field: channel trials need a field whose "
                              "ideal force they are compared with")
        ref = named[0]
    return Paradigm(name=name, blocks=blocks, fields=fields, channel=channel,
                    title=str(d.get("title", "")), seed=seed, notes=str(d.get("notes", "")),
                    reference_field=ref, source=source, inter_trial_interval=iti, reach=reach)


def load_paradigm(path: str | Path) -> Paradigm:
    """Read and validate a paradigm TOML file (UTF-8, without a byte-order mark)."""
    from motorlearn.experiments.config import read_toml

    return paradigm_from_dict(read_toml(path, what="paradigm"), source=str(path))
