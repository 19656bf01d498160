"""``motorlearn sweep``: the command line of a sweep."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from motorlearn.errors import ConfigError

__all__ = ["add_arguments", "run_from_cli"]

EXAMPLES = """\
examples:
  motorlearn sweep --seeds 0:20
  motorlearn sweep --config configs/lonini2009.toml --seeds 0:10 \\
      --set fel.field_update_period=14,18,22 --set lwpr.w_gen=0.05,0.1,0.2
  motorlearn sweep --config configs/sweeps/retention.toml --out runs/retention
  motorlearn sweep --config configs/sweeps/retention.toml --out runs/retention --resume
  motorlearn sweep --seeds 0:100 --scheduler tcp://head-node:8786
"""


DESCRIPTION = ("Run every (grid point, seed) pair of a job on Dask distributed (a local\n"
               "cluster of this machine's cores unless --scheduler is given); write\n"
               "results.parquet as jobs finish, then summary.md, summary.json and figures.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``motorlearn sweep``."""
    p.description = DESCRIPTION
    p.epilog = EXAMPLES
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("--config", default=None,
                   help="a sweep file (with a [sweep] table: job, seeds, grid) or the job's "
                        "configuration file (default: the job's own)")
    p.add_argument("--seeds", default=None,
                   help="A:B runs seeds A, A+1, ..., B-1 (B excluded, as Python's range); or a "
                        "comma-separated list")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=V1,V2",
                   help="sweep a configuration key over these values (TOML literals; repeatable; "
                        "KEY1+KEY2=... sets both keys to each value)")
    p.add_argument("--metric", dest="metrics", action="append", default=[], metavar="COLUMN",
                   help="a metric of summary.md and the figures, e.g. table3.object1.after_ff "
                        "(repeatable; default: the job's headline metrics)")
    p.add_argument("--job", choices=("reproduce", "compare"), default=None,
                   help="what each job runs (default: the sweep file's, else reproduce)")
    p.add_argument("--out", default="runs/sweep", help="output directory")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local cluster (default and most: this "
                        "machine's cores; never more than the jobs)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use an existing Dask cluster, e.g. tcp://10.0.0.1:8786 (it must "
                        "answer as a Dask scheduler within 5 s)")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in --out: skip jobs with an ok row of the same "
                        "config hash and code version")
    p.add_argument("--force", action="store_true",
                   help="run grid points whose estimated run time or counts exceed the limits "
                        "(as reproduce --force), and sweeps of more than 10,000 jobs or 24 h "
                        "(estimated); unstable or too large points, and sweeps of more than "
                        "100,000 jobs, are refused whatever")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run_from_cli(args: Any) -> int:
    """Entry point of ``motorlearn sweep``: 0 when every job succeeded, 1 when some failed or
    were refused as infeasible (not run), 130 when interrupted (143 on SIGTERM; the finished rows
    are kept).
    A refused sweep (a bad key or value, or every job infeasible) raises ConfigError (exit 2
    through the command line's error path, nothing run or written)."""
    from motorlearn.sweep.run import run_sweep
    from motorlearn.sweep.spec import build_spec

    try:
        if args.workers is not None and args.workers < 1:
            raise ConfigError(f"--workers: expected a positive integer, got {args.workers}")
        if args.workers is not None and args.scheduler is not None:
            raise ConfigError(f"--workers: sizes the local cluster; with --scheduler "
                              f"{args.scheduler} the cluster has its own workers")
        spec = build_spec(args.config, seeds=args.seeds, sets=args.sets, job=args.job,
                          metrics=args.metrics)
        result = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                           resume=args.resume, progress=not args.quiet,
                           force=bool(getattr(args, "force", False)))
    except KeyboardInterrupt as exc:
        from motorlearn.interrupts import Terminated

        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        print(f"motorlearn sweep: {what}; the finished jobs are in {args.out}/results.parquet"
              f" (continue with --resume)", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    if not args.quiet:
        print(f"motorlearn sweep: {result.n_jobs} jobs ({result.n_skipped} already done, "
              f"{result.n_run} run): {result.n_ok} ok, {result.n_failed} failed"
              + (f", {result.n_refused} refused as infeasible" if result.n_refused else "")
              + f"; wrote "
              f"{args.out}/results.parquet, summary.md, summary.json"
              + (f" and {len(result.figures)} figure(s)" if result.figures else ""))
    return 0 if result.n_failed == 0 and result.n_refused == 0 else 1
