"""The kinds of job a sweep runs, by name: ``reproduce`` and ``compare``.

A job kind knows its configuration format (:meth:`JobKind.load_base`, :meth:`JobKind.build`)
and runs one configuration to its JSON-able results (:meth:`JobKind.run`): for ``reproduce``
the document ``motorlearn reproduce`` writes as ``results.json``, for ``compare`` the runs of
every architecture at the job's seed. :func:`execute` is the task the cluster runs: it never
raises for a job that fails; the failure, with its error, is the outcome.
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from motorlearn.errors import ConfigError

__all__ = ["JOB_KINDS", "JobKind", "JobOutcome", "execute", "jsonable"]


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON types (numpy scalars and arrays, tuples and dataclasses with
    ``to_dict()`` converted); floats keep every bit."""
    import numpy as np

    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    raise TypeError(f"not JSON-able: {type(obj).__name__}")


class JobKind(Protocol):
    """What a sweep needs of a kind of job."""

    name: str
    headline: tuple[str, ...]
    """Column-name prefixes of the metrics shown in summary.md and the figures."""

    def load_base(self, path: Path | None) -> dict[str, Any]:
        """The full raw configuration (every key) of ``path``, or of the default file."""
        ...

    def build(self, raw: dict[str, Any], seed: int) -> tuple[Any, dict[str, Any]]:
        """Validate ``raw`` at ``seed``: (configuration object, canonical full dict)."""
        ...

    def with_seed(self, config: Any, canonical: dict[str, Any],
                  seed: int) -> tuple[Any, dict[str, Any]]:
        """What :meth:`build` gives at ``seed`` for the ``config`` and ``canonical`` it gave at
        another seed (the seed is the only difference; nothing else is validated again)."""
        ...

    def run(self, config: Any) -> dict[str, Any]:
        """Run one configuration; its results as JSON types."""
        ...

    def check(self, config: Any, *, force: bool = False) -> Any:
        """Refuse an infeasible configuration as the command would before running it
        (raises :class:`~motorlearn.errors.InfeasibleConfig`); else its
        :class:`~motorlearn.experiments.feasibility.Estimate` (``run_s``, ``memory_bytes``)."""
        ...


class ReproduceKind:
    """``motorlearn reproduce``'s protocol; results = the ``results.json`` document."""

    name = "reproduce"
    headline = (
        "table3.object1.pd_im", "table3.object2.pd_im", "table3.object3.pd_im",
        "table3.object1.after_ff", "table3.object2.after_ff", "table3.object3.after_ff",
        "table3.force_field.pd_im", "reach.trained_max_perpendicular_m", "n_rfs.0",
    )

    def load_base(self, path: Path | None) -> dict[str, Any]:
        from motorlearn.experiments.config import config_to_dict, load_config

        return config_to_dict(load_config(path))

    def build(self, raw: dict[str, Any], seed: int) -> tuple[Any, dict[str, Any]]:
        from motorlearn.experiments.config import config_from_dict, config_to_dict

        cfg = config_from_dict({**raw, "seed": int(seed)})
        return cfg, config_to_dict(cfg)

    def with_seed(self, config: Any, canonical: dict[str, Any],
                  seed: int) -> tuple[Any, dict[str, Any]]:
        return config.with_seed(int(seed)), {**canonical, "seed": int(seed)}

    def check(self, config: Any, *, force: bool = False) -> Any:
        from motorlearn.experiments.feasibility import check_reproduce

        return check_reproduce(config, force=force)

    def run(self, config: Any) -> dict[str, Any]:
        from motorlearn.experiments.reproduce import reproduction_results

        _, public = reproduction_results(config, progress=False)
        # exactly what results.json holds: the same JSON encoding, read back
        return json.loads(json.dumps(jsonable(public)))


class CompareKind:
    """``motorlearn compare`` at one seed: every architecture of the configuration, each
    through the sequential protocol, the interleaved protocol and the switching test. Results:
    ``{architecture: its run}`` (``lwpr.sequential.table3.object1.after_ff``) and ``claims``,
    the comparison's checks at this seed (``claims.mosaic3_within_2x_lwpr_interleaved.ok``).
    Grid keys are the comparison's (``protocol.fel.update_period``, ``interleaved.dwell``)."""

    name = "compare"
    headline = tuple(
        f"{arch}.{key}" for arch in ("lwpr", "mosaic3", "hmm_mosaic3", "global_network")
        for key in ("sequential.table3.object1.after_ff", "sequential.table3.force_field.pd_im",
                    "interleaved.object3.pd_im"))

    def load_base(self, path: Path | None) -> dict[str, Any]:
        from motorlearn.experiments import compare
        from motorlearn.experiments.config import read_toml

        p = Path(compare.DEFAULT_COMPARE_CONFIG) if path is None else Path(path)
        if path is None and not p.is_file():
            data: dict[str, Any] = {}
        else:
            data = read_toml(p, what="--config")
        self.build(data, 0)  # refuse a bad base configuration before any grid point
        return data

    def build(self, raw: dict[str, Any], seed: int) -> tuple[Any, dict[str, Any]]:
        import dataclasses

        from motorlearn.experiments import compare

        protocol = raw.get("protocol", {})
        data = {**raw, "seeds": 1, "processes": 1,
                "protocol": {**(protocol if isinstance(protocol, dict) else {}), "seed": int(seed)}}
        try:
            cfg = compare.compare_config_from_dict(data)
        except ConfigError:
            raise
        except ValueError as exc:  # the comparison's own configuration error
            raise ConfigError(str(exc)) from None
        canonical = {f.name: jsonable(dataclasses.asdict(cfg)[f.name] if dataclasses.is_dataclass(
            getattr(cfg, f.name)) else getattr(cfg, f.name))
            for f in dataclasses.fields(cfg) if f.name not in ("source", "processes")}
        return cfg, canonical

    def with_seed(self, config: Any, canonical: dict[str, Any],
                  seed: int) -> tuple[Any, dict[str, Any]]:
        import dataclasses

        protocol = config.protocol.with_seed(int(seed))
        return (dataclasses.replace(config, protocol=protocol),
                {**canonical, "protocol": {**canonical["protocol"], "seed": int(seed)}})

    def check(self, config: Any, *, force: bool = False) -> Any:
        from motorlearn.experiments.feasibility import check_compare

        return check_compare(config, force=force)

    def run(self, config: Any) -> dict[str, Any]:
        from motorlearn.experiments import compare

        seed = int(config.protocol.seed)
        blob = {"cfg": config, "first_seed": -1}  # no traces: they only feed compare's figures
        runs = [compare.run_job((arch, seed, blob)) for arch in config.architectures]
        out: dict[str, Any] = {r["architecture"]: {k: v for k, v in r.items()
                                                   if k not in ("architecture", "seed")}
                               for r in runs}
        checks = compare.summarise(runs, config)["checks"]
        claims = {}
        for name, c in checks.items():
            if "seeds_where_it_holds" in c:
                claims[name] = {"ok": bool(c["seeds_where_it_holds"] == c["n_seeds"] == 1)}
            elif "holds_on_mean" in c:
                claims[name] = {"ok": bool(c["holds_on_mean"])}
        out["claims"] = claims
        return json.loads(json.dumps(jsonable(out)))


JOB_KINDS: dict[str, JobKind] = {"reproduce": ReproduceKind(), "compare": CompareKind()}


# ----------------------------------------------------------------------------- the task


@dataclass(frozen=True)
class JobOutcome:
    """What a job's task returns: its status, error, timing, worker and results."""

    status: str
    """``ok``, ``failed``, or ``refused`` (infeasible: not run, see
    :func:`motorlearn.sweep.run.run_sweep`)."""
    error: str | None
    wall_s: float
    worker: str
    code_version: str
    results: dict[str, Any] | None

    def to_dict(self) -> dict[str, Any]:
        return {"status": self.status, "error": self.error, "wall_s": self.wall_s,
                "worker": self.worker, "code_version": self.code_version,
                "results": self.results}


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def one_line(exc: BaseException, limit: int = 500) -> str:
    """``Type: message`` on one line, at most ``limit`` characters."""
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def execute(kind: str, config: Any) -> JobOutcome:
    """Run one job; a job that raises is a ``failed`` outcome carrying its error (the task
    itself does not raise, so the cluster does not retry it)."""
    from motorlearn.provenance import code_version

    t0 = time.perf_counter()
    try:
        results = JOB_KINDS[kind].run(config)
        status, error = "ok", None
    except Exception as exc:  # a job's failure is a result of the sweep
        results, status, error = None, "failed", one_line(exc)
    wall = time.perf_counter() - t0
    return JobOutcome(status, error, wall if math.isfinite(wall) else 0.0, _worker_name(),
                      code_version(), results)


def check_kind(name: str) -> JobKind:
    if name not in JOB_KINDS:
        raise ConfigError(f"--job: expected one of {', '.join(JOB_KINDS)}, got {name!r}")
    return JOB_KINDS[name]
