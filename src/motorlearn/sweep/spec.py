"""A sweep: a job kind, a base configuration, seeds and a grid of parameter values.

A sweep is given on the command line (``--config FILE --seeds A:B --set key=v1,v2``) or as a
TOML file with a ``[sweep]`` table::

    [sweep]
    job = "reproduce"                 # or "compare"
    seeds = "0:20"                    # half-open: 0, 1, ..., 19 (or a list: [1, 5, 9])
    config = "my_experiment.toml"     # optional, relative to this file (default: the job's own)

    [sweep.grid]
    "fel.update_period" = [8, 10, 14]
    "normalisation.fx+normalisation.fy" = [[-10.0, 10.0], [-18.0, 18.0]]

Other top-level tables of a sweep file override the base configuration (same keys as the
job's configuration). A grid key is a dotted key of the job's configuration; several keys
joined by ``+`` are set together to each value (a force range on both axes). Every
(grid point, seed) pair is a :class:`Job`; :func:`expand` builds and validates the job's
configuration of every pair before any job runs and refuses the sweep with a
:class:`~motorlearn.errors.ConfigError` naming the key. A grid point's configuration is built
and validated once, at its first seed; its other seeds differ from it only in the seed.

Sizes: a sweep of more than :data:`MAX_JOBS` jobs is refused unless ``--force``, and one of
more than :data:`MAX_JOBS_HARD` whatever (:func:`n_jobs` counts them without building any).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motorlearn.errors import ConfigError, check_keys
from motorlearn.sweep.jobs import JOB_KINDS, JobKind

__all__ = [
    "MAX_JOBS",
    "MAX_JOBS_HARD",
    "GridAxis",
    "Job",
    "SweepSpec",
    "build_spec",
    "config_hash",
    "expand",
    "n_jobs",
    "parse_seeds",
    "parse_set",
    "parse_values",
]


MAX_JOBS = 10_000
"""Jobs (grid points × seeds) above which a sweep is refused unless ``--force``."""
MAX_JOBS_HARD = 100_000
"""Jobs above which a sweep is refused whatever: every job's row is held in memory and
``results.parquet`` is rewritten whole as jobs finish, and ``sweep.json`` lists every job."""


@dataclass(frozen=True)
class GridAxis:
    """One swept parameter: its name as written, the dotted keys it sets, and its values."""

    key: str
    paths: tuple[str, ...]
    values: tuple[Any, ...]


@dataclass(frozen=True)
class SweepSpec:
    """What to run: the job kind, the seeds, the grid and the base configuration (a raw dict
    in the job's configuration format, every key present)."""

    job: str
    seeds: tuple[int, ...]
    grid: tuple[GridAxis, ...]
    base: dict[str, Any]
    source: str
    metrics: tuple[str, ...] = ()
    """Metrics of summary.md and the figures (column names; empty: the job kind's headline)."""

    @property
    def kind(self) -> JobKind:
        return JOB_KINDS[self.job]

    def to_dict(self) -> dict[str, Any]:
        return {"job": self.job, "seeds": list(self.seeds), "source": self.source,
                "grid": {a.key: list(a.values) for a in self.grid}, "metrics": list(self.metrics)}


@dataclass(frozen=True)
class Job:
    """One (grid point, seed) pair with its built, validated configuration."""

    index: int
    point: tuple[tuple[str, Any], ...]
    seed: int
    config: Any
    config_hash: str

    def label(self) -> str:
        return ", ".join([*(f"{k}={_text(v)}" for k, v in self.point), f"seed={self.seed}"])


def _text(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, str) else v


# ----------------------------------------------------------------------------- parsing


def parse_seeds(spec: Any, name: str = "--seeds") -> tuple[int, ...]:
    """``"A:B"`` → A, A+1, ..., B-1 (half-open, as Python's range); ``"3,7,9"`` or a list of
    integers → those seeds. Refuses an empty range, negative and repeated seeds."""
    if isinstance(spec, list | tuple):
        seeds = list(spec)
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
            raise ConfigError(f"{name}: expected integers, got {spec!r}")
    elif isinstance(spec, str):
        text = spec.strip()
        try:
            if ":" in text:
                a, b = (int(x) for x in text.split(":", 1))
                seeds = range(a, b)  # counted before it is listed
            else:
                seeds = [int(x) for x in text.split(",")]
        except ValueError:
            raise ConfigError(f"{name}: expected A:B (A included, B not) or a comma-separated "
                              f"list of integers, got {spec!r}") from None
    else:
        raise ConfigError(f"{name}: expected \"A:B\" or a list of integers, got {spec!r}")
    count = max(0, seeds.stop - seeds.start) if isinstance(seeds, range) else len(seeds)
    if count > MAX_JOBS_HARD:
        raise ConfigError(f"{name}: {spec!r} is {count:,} seeds; a sweep holds at most "
                          f"{MAX_JOBS_HARD:,} jobs (split the seeds over several sweeps)")
    if not seeds:
        raise ConfigError(f"{name}: no seeds in {spec!r} (A:B runs A, ..., B-1: B must exceed A)")
    if min(seeds) < 0:
        raise ConfigError(f"{name}: seeds must be >= 0, got {min(seeds)}")
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"{name}: repeated seed in {spec!r}")
    return tuple(seeds)


def _split_top_level(text: str) -> list[str]:
    """Split at commas outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            cur.append(ch)
            if ch == quote:
                quote = ""
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur).strip())
    return parts


def parse_values(text: str, key: str) -> tuple[Any, ...]:
    """``"8,10,14"`` → (8, 10, 14); each value is a TOML literal (``0.5``, ``true``,
    ``[-18, 18]``, ``"rk4"``), a bare word is a string (``rk4``)."""
    out = []
    for part in _split_top_level(text):
        if not part:
            raise ConfigError(f"{key}: empty value in {text!r}")
        try:
            out.append(tomllib.loads(f"v = {part}")["v"])
        except tomllib.TOMLDecodeError:
            if any(c in part for c in "[]{}\"'="):
                raise ConfigError(f"{key}: {part!r} is not a TOML value") from None
            out.append(part)
    return tuple(out)


def parse_set(text: str) -> GridAxis:
    """``--set section.key=v1,v2,...`` → a grid axis."""
    if "=" not in text:
        raise ConfigError(f"--set: expected section.key=v1,v2,..., got {text!r}")
    key, values = text.split("=", 1)
    key = key.strip()
    return _axis(key, parse_values(values, key))


def _axis(key: str, values: Any) -> GridAxis:
    paths = tuple(p.strip() for p in key.split("+"))
    for p in paths:
        if not p or any(not part for part in p.split(".")):
            raise ConfigError(f"{key}: not a dotted configuration key")
        if p == "seed":
            raise ConfigError("seed: the seeds are set by --seeds (or [sweep] seeds), not the grid")
    if not isinstance(values, list | tuple) or not values:
        raise ConfigError(f"{key}: expected a non-empty list of values, got {values!r}")
    canon = [json.dumps(v, sort_keys=True) for v in values]
    if len(set(canon)) != len(canon):
        raise ConfigError(f"{key}: repeated value in {list(values)!r}")
    return GridAxis(key, paths, tuple(values))


def _read_toml(path: str | Path, name: str = "--config") -> dict[str, Any]:
    from motorlearn.experiments.config import read_toml

    return read_toml(path, what=name)


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def build_spec(config: str | Path | None = None, *, seeds: str | None = None,
               sets: list[str] | tuple[str, ...] = (), job: str | None = None,
               metrics: list[str] | tuple[str, ...] = ()) -> SweepSpec:
    """The sweep of the command line. ``config`` is a sweep file (with ``[sweep]``) or a plain
    configuration of the job; ``seeds``, ``job``, ``sets`` and ``metrics`` override the sweep
    file's."""
    table: dict[str, Any] = {}
    overrides: dict[str, Any] = {}
    base_path: Path | None = None
    source = "the job's default configuration"
    if config is not None:
        data = _read_toml(config)
        if "sweep" in data:
            table = data.pop("sweep")
            if not isinstance(table, dict):
                raise ConfigError("sweep: expected a table [sweep]")
            known = {"job", "seeds", "config", "grid", "metrics"}
            check_keys("sweep", table, known)
            overrides = data
            if "config" in table:
                if not isinstance(table["config"], str):
                    raise ConfigError(f"sweep.config: expected a file name, got {table['config']!r}")
                base_path = Path(config).parent / table["config"]
            source = str(config)
        else:
            base_path = Path(config)
            source = str(config)
    job = job if job is not None else table.get("job", "reproduce")
    if job not in JOB_KINDS:
        name = "--job" if "job" not in table else "sweep.job"
        raise ConfigError(f"{name}: expected one of {', '.join(JOB_KINDS)}, got {job!r}")
    kind = JOB_KINDS[job]
    base = kind.load_base(base_path)
    if overrides:
        base = _merge(base, overrides)
    if seeds is not None:
        seed_tuple = parse_seeds(seeds)
    elif "seeds" in table:
        seed_tuple = parse_seeds(table["seeds"], "sweep.seeds")
    else:
        raise ConfigError("--seeds: no seeds given (e.g. --seeds 0:20, or seeds = \"0:20\" in [sweep])")
    grid_table = table.get("grid", {})
    if not isinstance(grid_table, dict):
        raise ConfigError(f"sweep.grid: expected a table, got {grid_table!r}")
    axes: dict[str, GridAxis] = {k: _axis(k, v) for k, v in grid_table.items()}
    given: dict[str, str] = {}
    for text in sets:
        a = parse_set(text)
        if a.key in given:
            raise ConfigError(f"--set: {a.key} given twice ({given[a.key]!r} and {text!r}); "
                              "give all its values in one --set")
        given[a.key] = text
        axes[a.key] = a  # a --set replaces the sweep file's values of its key
    seen: dict[str, str] = {}
    for a in axes.values():
        for p in a.paths:
            if p in seen:
                raise ConfigError(f"{p}: swept twice (in {seen[p]!r} and {a.key!r})")
            seen[p] = a.key
    chosen = list(metrics) if metrics else table.get("metrics", [])
    if not isinstance(chosen, list) or not all(isinstance(m, str) and m for m in chosen):
        raise ConfigError(f"sweep.metrics: expected a list of column names, got {chosen!r}")
    return SweepSpec(job, seed_tuple, tuple(axes.values()), base, source, tuple(chosen))


# ----------------------------------------------------------------------------- jobs


def _set_path(raw: dict[str, Any], path: str, value: Any) -> None:
    parts = path.split(".")
    node = raw
    for i, part in enumerate(parts[:-1]):
        nxt = node.get(part) if isinstance(node, dict) else None
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise ConfigError(f"{'.'.join(parts[: i + 1])}: not a table, cannot set {path}")
        node = nxt
    node[parts[-1]] = copy.deepcopy(value)


def config_hash(job: str, canonical: dict[str, Any]) -> str:
    """A stable hash of a job: its kind and full configuration (seed included), as canonical
    JSON (sorted keys, no spaces, floats as Python's shortest round-trip repr)."""
    text = json.dumps({"job": job, "config": canonical}, sort_keys=True, separators=(",", ":"),
                      allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def n_jobs(spec: SweepSpec) -> int:
    """The number of jobs of ``spec`` (grid points × seeds), without building any."""
    return len(spec.seeds) * math.prod(len(a.values) for a in spec.grid)


def grid_points(spec: SweepSpec) -> Iterator[tuple[tuple[tuple[str, Any], ...], dict[str, Any]]]:
    """Each grid point, in the order of the grid's product: ``((key, value), ...)`` and the
    raw configuration with its values set."""
    for values in itertools.product(*(a.values for a in spec.grid)):
        point = tuple((a.key, v) for a, v in zip(spec.grid, values, strict=True))
        raw = copy.deepcopy(spec.base)
        for a, v in zip(spec.grid, values, strict=True):
            for p in a.paths:
                _set_path(raw, p, v)
        yield point, raw


def build_point(spec: SweepSpec, point: tuple[tuple[str, Any], ...], raw: dict[str, Any],
                seed: int) -> tuple[Any, dict[str, Any]]:
    """The validated configuration of a grid point at ``seed`` (:meth:`JobKind.build`); a
    refusal names the grid point."""
    try:
        return spec.kind.build(raw, seed)
    except ConfigError as exc:
        where = ", ".join(f"{k}={_text(v)}" for k, v in point)
        raise ConfigError(f"{exc}" + (f" (grid point {where})" if where else "")) from None


def expand(spec: SweepSpec) -> list[Job]:
    """Every (grid point, seed) pair as a :class:`Job`, each configuration built and validated
    (once per grid point, at its first seed; the other seeds replace only the seed).

    Raises :class:`ConfigError` naming the key (and the grid point) on the first refusal,
    before anything runs. Grid points in the order of the grid's product, seeds innermost.
    """
    kind = spec.kind
    jobs: list[Job] = []
    hashes: dict[str, str] = {}
    for point, raw in grid_points(spec):
        first: tuple[Any, dict[str, Any]] | None = None
        for seed in spec.seeds:
            if first is None:
                cfg, canonical = first = build_point(spec, point, raw, seed)
            else:
                cfg, canonical = kind.with_seed(*first, seed)
            h = config_hash(spec.job, canonical)
            job = Job(len(jobs), point, seed, cfg, h)
            if h in hashes:
                raise ConfigError(f"grid: {job.label()} and {hashes[h]} are the same "
                                  "configuration (a swept key that changes nothing?)")
            hashes[h] = job.label()
            jobs.append(job)
    return jobs


def grid_value_column(v: Any) -> Any:
    """A grid value as a table cell: scalars as they are, lists as JSON text."""
    if isinstance(v, bool | int | str) or (isinstance(v, float) and math.isfinite(v)):
        return v
    return json.dumps(v)
