"""Every architecture × seed in processes, the outputs, and ``motorlearn compare``."""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from motorlearn.errors import RunFailed
from motorlearn.experiments.compare.config import (
    CompareConfig,
    CompareConfigError,
    load_compare_config,
    make_model,
)
from motorlearn.experiments.compare.figures import make_figures
from motorlearn.experiments.compare.protocols import run_job
from motorlearn.experiments.compare.report import write_markdown
from motorlearn.experiments.compare.summary import summarise
from motorlearn.experiments.files import atomic_write_text
from motorlearn.experiments.reproduce import versions
from motorlearn.outputs import dumps_json

__all__ = ["COMPARE_OUTPUTS", "collect_failures", "failures_message", "run_compare",
           "run_from_cli"]


def _git_commit() -> str | None:
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def run_compare(cfg: CompareConfig, out: str | Path, *, quiet: bool = False) -> dict[str, Any]:
    """Run every architecture × seed (in ``cfg.processes`` processes) and write the outputs."""
    from motorlearn.experiments.config import config_to_dict

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    first = int(cfg.protocol.seed)
    seeds = [first + i for i in range(cfg.seeds)]
    blob = {"cfg": cfg, "first_seed": first}
    jobs = [(a, s, blob) for s in seeds for a in cfg.architectures]
    t0 = time.perf_counter()
    runs: list[dict[str, Any]] = []
    from tqdm.auto import tqdm

    bar = tqdm(total=len(jobs), desc="compare", unit="run", disable=quiet)
    if cfg.processes > 1 and len(jobs) > 1:
        # the parallel engine of motorlearn (Dask; the sweep's): one worker process per run
        from motorlearn.parallel import dask_client, run_unordered

        with dask_client(min(cfg.processes, len(jobs))) as client:
            for _, r in run_unordered(client, run_job, [(j,) for j in jobs], retries=0,
                                      name="compare", reraise=True):
                runs.append(r)
                bar.update(1)
    else:
        for j in jobs:
            runs.append(run_job(j))
            bar.update(1)
    bar.close()
    runs.sort(key=lambda r: (cfg.architectures.index(r["architecture"]), r["seed"]))
    wall = time.perf_counter() - t0
    summary = summarise(runs, cfg)
    meta = {"seeds": seeds, "processes": cfg.processes, "wall_s": wall, "versions": versions(),
            "git_commit": _git_commit(), "load_average_1min": os.getloadavg()[0],
            "config_source": cfg.source,
            "protocol_config": config_to_dict(cfg.protocol),
            "compare_config": {"interleaved": vars(cfg.interleaved) | {"dwell": list(cfg.interleaved.dwell)},
                               "switching": vars(cfg.switching) | {"dwell": list(cfg.switching.dwell)},
                               **{table: {k: list(v) if isinstance(v, tuple) else v
                                          for k, v in values.items()}
                                  for table, values in cfg.params.items()},
                               "architectures": list(cfg.architectures)}}
    failures = collect_failures(runs)
    meta["n_runs"] = 2 * len(runs)  # each architecture × seed runs both protocols
    meta["figures"] = make_figures(runs, summary, out)
    result = {"meta": meta, "summary": summary, "failures": failures, "runs": runs}
    atomic_write_text(out / "comparison.json", dumps_json(result, indent=1, default=_json_default))
    atomic_write_text(out / "comparison.md", write_markdown(summary, cfg, meta, failures))
    return result


def collect_failures(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Every protocol run that failed: architecture, seed, protocol and why."""
    return [{"architecture": r["architecture"], "seed": r["seed"], "protocol": kind,
             "reason": r[kind]["failed"]}
            for r in runs for kind in ("sequential", "interleaved") if "failed" in r[kind]]


def failures_message(failures: list[dict[str, Any]], n_runs: int, out: str) -> str:
    """One paragraph for the command line: how many failed, which, why, where to read more."""
    shown = [f"{f['architecture']} seed {f['seed']} ({f['protocol']}): {f['reason']}"
             for f in failures[:4]]
    more = f"; and {len(failures) - 4} more" if len(failures) > 4 else ""
    return (f"{len(failures)} of {n_runs} protocol runs failed: {'; '.join(shown)}{more}. "
            f"The results, with every failure, are in {out} (comparison.md, comparison.json).")


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


COMPARE_OUTPUTS = ("comparison.json", "comparison.md", "fig_retention.png",
                   "fig_responsibilities.png", "fig_learning_curves.png")


def with_architectures(cfg: Any, text: str, key: str) -> Any:
    """``cfg`` running the comma-separated architectures of ``text`` instead of its own list;
    CompareConfigError naming ``key`` (an unknown or repeated name, a refused model)."""
    from motorlearn.experiments import architectures as registry

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise CompareConfigError(f"{key}: expected a comma-separated list of names, got {text!r}")
    for n in names:
        if n not in registry.names():
            raise CompareConfigError(
                f"{key}: unknown {n!r} (known: {', '.join(registry.names())})")
        if names.count(n) > 1:
            raise CompareConfigError(f"{key}: {n!r} is listed {names.count(n)} times")
    cfg = dataclasses.replace(cfg, architectures=tuple(names))
    for n in names:
        try:
            make_model(n, cfg, 0)
        except (ValueError, TypeError) as exc:
            raise CompareConfigError(f"{registry.get(n).table or 'protocol.lwpr'}: {exc}"
                                     ) from None
    return cfg


def run_from_cli(args: Any) -> int:
    """Entry point of `motorlearn compare` (args.config, args.out, args.seeds, args.quiet,
    args.force). Configuration, feasibility and output folder are checked before anything
    runs; the outputs are written into a staging folder and swapped in complete. Errors
    propagate to :func:`motorlearn.cli.main`."""
    from motorlearn.experiments.config import config_to_dict
    from motorlearn.experiments.feasibility import check_compare
    from motorlearn.experiments.rundir import RunFolder

    cfg = load_compare_config(args.config)
    if args.seeds is not None:
        if args.seeds < 1:
            raise CompareConfigError(f"--seeds: expected a positive integer, got {args.seeds}")
        cfg = dataclasses.replace(cfg, seeds=int(args.seeds))
    if getattr(args, "architectures", None) is not None:
        cfg = with_architectures(cfg, args.architectures, "--architectures")
    estimate = check_compare(cfg, force=bool(getattr(args, "force", False)))
    # the files take under 1 MiB at 2 seeds; the JSON grows with the seeds
    folder = RunFolder(args.out, command="compare", outputs=COMPARE_OUTPUTS,
                       min_free_bytes=(4 + cfg.seeds // 4) * 2**20)
    with folder as staging:
        if not args.quiet:
            print(f"motorlearn compare: {estimate.summary()}; writing {args.out}",
                  file=sys.stderr)
        res = run_compare(cfg, staging, quiet=bool(args.quiet))
        folder.commit(seed=int(cfg.protocol.seed),
                      config={"protocol": config_to_dict(cfg.protocol),
                              "compare": res["meta"]["compare_config"], "seeds": cfg.seeds},
                      extra={"estimate": estimate.to_dict()})
    if res["failures"]:  # the folder holds the record of the failures; the exit code says so
        raise RunFailed(failures_message(res["failures"], res["meta"]["n_runs"], str(args.out)))
    if not args.quiet:
        print(f"wrote {Path(args.out) / 'comparison.json'} and comparison.md "
              f"({res['meta']['wall_s']:.0f} s)")
    return 0
