"""Running a sweep: validate every job, skip what a previous run finished (``resume``), check
the feasibility of the rest as ``motorlearn reproduce`` (``compare``) would and record the
infeasible ones as ``refused`` without running them, run the others on the Dask cluster, write
each row as its job finishes, then the summary.

Output folder: ``sweep.json`` (the sweep and its jobs), ``results.parquet`` (one row per job,
:mod:`motorlearn.sweep.table`), ``summary.json``, ``summary.md`` and the figures
(:mod:`motorlearn.sweep.report`).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motorlearn.errors import ConfigError, InfeasibleConfig
from motorlearn.experiments.files import atomic_write_text
from motorlearn.interrupts import raise_if_interrupted
from motorlearn.outputs import dumps_json
from motorlearn.parallel import DEFAULT_RETRIES, TaskError, dask_client, run_batches
from motorlearn.sweep.jobs import JobOutcome, execute
from motorlearn.sweep.report import headline_metrics, make_figures, missing_metrics, write_summary
from motorlearn.sweep.spec import Job, SweepSpec, expand, grid_value_column
from motorlearn.sweep.stats import summarise_rows
from motorlearn.sweep.table import ResultsTable, flatten, read_rows

__all__ = ["SweepRun", "job_row", "run_sweep"]

TABLE = "results.parquet"


@dataclass(frozen=True)
class SweepRun:
    """What a call of :func:`run_sweep` did."""

    n_jobs: int
    n_skipped: int
    n_run: int
    n_ok: int
    n_failed: int
    out: Path
    figures: tuple[str, ...]
    n_refused: int = 0
    """Jobs whose configuration is infeasible (``refused`` rows, not run)."""

    def to_dict(self) -> dict[str, Any]:
        return {"n_jobs": self.n_jobs, "n_skipped": self.n_skipped, "n_run": self.n_run,
                "n_ok": self.n_ok, "n_failed": self.n_failed, "n_refused": self.n_refused,
                "out": str(self.out), "figures": list(self.figures)}


def job_row(job: Job, outcome: JobOutcome) -> dict[str, Any]:
    """The table row of a finished job (see :mod:`motorlearn.sweep.table`)."""
    row: dict[str, Any] = {"seed": job.seed}
    row.update({k: grid_value_column(v) for k, v in job.point})
    row.update({"config_hash": job.config_hash, "code_version": outcome.code_version,
                "status": outcome.status, "error": outcome.error, "wall_s": outcome.wall_s,
                "worker": outcome.worker})
    for name, value in flatten(outcome.results or {}).items():
        if name in row:
            if row[name] == value:
                continue  # the results' own seed
            name = f"results.{name}"
        row[name] = value
    return row


def _lost_outcome(err: TaskError, code_version: str) -> JobOutcome:
    return JobOutcome("failed", f"worker lost: {err.error}", float("nan"), "", code_version, None)


def _manifest(spec: SweepSpec, jobs: list[Job], code_version: str) -> dict[str, Any]:
    return spec.to_dict() | {
        "code_version": code_version,
        "n_jobs": len(jobs),
        "base_config": spec.base,
        "jobs": [{"index": j.index, "point": dict(j.point), "seed": j.seed,
                  "config_hash": j.config_hash} for j in jobs],
    }


def _resumable(path: Path, jobs: list[Job], code_version: str) -> dict[int, dict[str, Any]]:
    """Rows of ``path`` to keep: by job index, those of this sweep's jobs; refuses a table
    holding rows of jobs that are not in this sweep."""
    by_hash = {j.config_hash: j for j in jobs}
    kept: dict[int, dict[str, Any]] = {}
    try:
        rows = read_rows(path)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise ConfigError(f"--resume: cannot read {str(path)!r}: {exc}") from None
    for r in rows:
        job = by_hash.get(r.get("config_hash"))
        if job is None:
            raise ConfigError(
                f"--resume: {str(path)!r} holds a job that is not in this sweep (seed "
                f"{r.get('seed')}, config_hash {r.get('config_hash')}); give another --out")
        kept[job.index] = r
    return kept


def _refusals(spec: SweepSpec, jobs: list[Job], skip: set[int],
              force: bool) -> dict[int, str]:
    """By job index, the one-line reason of every job (outside ``skip``) whose configuration
    the command refuses as infeasible (:class:`InfeasibleConfig`, the message ``motorlearn
    reproduce`` prints)."""
    refused = {}
    for job in jobs:
        if job.index in skip:
            continue
        try:
            spec.kind.check(job.config, force=force)
        except InfeasibleConfig as exc:
            refused[job.index] = " ".join(str(exc).split())
    return refused


def _all_refused(jobs: list[Job], refused: dict[int, str]) -> InfeasibleConfig:
    first = jobs[min(refused)]
    others = len(set(refused.values())) - 1
    return InfeasibleConfig(
        f"every job of the sweep is infeasible, nothing was run or written: "
        f"{first.label()}: {refused[first.index]}"
        + (f" (and {others} other reason(s))" if others else ""))


def run_sweep(spec: SweepSpec, out: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, progress: bool = True,
              retries: int = DEFAULT_RETRIES, processes: bool = True, figures: bool = True,
              force: bool = False,
              on_row: Callable[[Job, dict[str, Any], Any], None] | None = None) -> SweepRun:
    """Run ``spec`` into ``out`` (see the module). Every job is built and validated first
    (:class:`ConfigError` naming the key, nothing run). Then each job's feasibility is
    checked as the command checks it before running (``force`` as its ``--force``): an
    infeasible job is not run; its row has status ``refused`` and the one-line reason in
    ``error``. When every job is refused, :class:`InfeasibleConfig` is raised and nothing is
    written. With ``resume``, a job is skipped when the table has an ``ok`` row for it with
    the same config hash and code version; failed and refused jobs and rows of another code
    version are checked and run again and their rows replaced (a job still infeasible is
    refused again with the same reason). ``on_row(job, row, client)`` is called after each
    row is written. ``figures=False`` writes the summary without figures."""
    import pyarrow.parquet  # noqa: F401  (before any job: the first row is not kept waiting)

    from motorlearn.provenance import code_version

    jobs = expand(spec)
    out = Path(out)
    path = out / TABLE
    if path.exists() and not resume:
        raise ConfigError(f"--out: {str(out)!r} already holds {TABLE}; --resume continues that "
                          "sweep, or give another --out")
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {str(out)!r} is not a directory")
    version = code_version()
    grid_keys = [a.key for a in spec.grid]
    table = ResultsTable(path, ["seed", *grid_keys])
    if resume and path.exists():
        for i, r in _resumable(path, jobs, version).items():
            table.add(i, r)
    done = {i for i, r in table.rows.items()
            if r.get("status") == "ok" and r.get("code_version") == version}
    refused = _refusals(spec, jobs, done, force)
    if len(refused) == len(jobs):
        raise _all_refused(jobs, refused)
    for i, reason in refused.items():
        outcome = JobOutcome("refused", reason, float("nan"), "", version, None)
        table.add(i, job_row(jobs[i], outcome))
    pending = [j for j in jobs if j.index not in done and j.index not in refused]

    def start() -> Any:
        """The output folder, its manifest and the refused rows, once the cluster is there
        (a refused --scheduler leaves --out as it was)."""
        from tqdm.auto import tqdm

        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "sweep.json",
                          dumps_json(_manifest(spec, jobs, version), indent=1) + "\n")
        bar = tqdm(total=len(jobs), initial=len(done) + len(refused), desc=f"sweep {spec.job}",
                   unit="job", disable=not progress)
        if refused:
            table.write()
            for i, reason in refused.items():
                bar.write(f"sweep: refused (not run): {jobs[i].label()}: {reason}",
                          file=sys.stderr)
        return bar

    bar = None
    try:
        if not pending:
            bar = start()
        else:
            with dask_client(workers, scheduler, processes=processes) as client:
                _check_workers(client, version)
                bar = start()
                items = [(spec.job, j.config) for j in pending]
                for batch in run_batches(client, execute, items, retries=retries,
                                         name=f"sweep-{spec.job}"):
                    finished = []
                    for k, outcome in batch:
                        job = pending[k]
                        if isinstance(outcome, TaskError):
                            outcome = _lost_outcome(outcome, version)
                        row = job_row(job, outcome)
                        table.add(job.index, row)
                        finished.append((job, row))
                        if outcome.status != "ok":
                            bar.write(f"sweep: failed: {job.label()}: {outcome.error}",
                                      file=sys.stderr)
                    table.write()  # once for the jobs that finished together
                    raise_if_interrupted()  # a Ctrl-C a finaliser swallowed stops here
                    bar.update(len(finished))
                    if on_row is not None:
                        for job, row in finished:
                            on_row(job, row, client)
    finally:
        if bar is not None:
            bar.close()
    rows = [table.rows[i] for i in sorted(table.rows)]
    n_ok = sum(r.get("status") == "ok" for r in rows)
    n_refused = sum(r.get("status") == "refused" for r in rows)
    names = summarise(out, spec, rows, figures=figures)
    return SweepRun(len(jobs), len(done), len(pending), n_ok, len(rows) - n_ok - n_refused, out,
                    tuple(names), n_refused)


def summarise(out: Path, spec: SweepSpec, rows: list[dict[str, Any]], *,
              figures: bool = True) -> list[str]:
    """Write summary.json, summary.md and the figures from the rows; the figure names."""
    grid_keys = [a.key for a in spec.grid]
    points = summarise_rows(rows, grid_keys)
    n_ok = sum(r.get("status") == "ok" for r in rows)
    n_refused = sum(r.get("status") == "refused" for r in rows)
    meta = {
        "job": spec.job, "seeds": list(spec.seeds), "source": spec.source,
        "grid": {a.key: [grid_value_column(v) for v in a.values] for a in spec.grid},
        "n_jobs": len(rows), "n_points": len(points), "n_ok": n_ok,
        "n_failed": len(rows) - n_ok - n_refused, "n_refused": n_refused,
        "code_versions": sorted({str(r.get("code_version")) for r in rows}),
        "table": TABLE,
    }
    headline = headline_metrics(points, spec.metrics or spec.kind.headline)
    meta["missing_metrics"] = missing_metrics(points, spec.metrics)
    names = make_figures(out, {"meta": meta, "points": points}, headline) if grid_keys and figures else []
    meta["figures"] = names
    write_summary(out, {"meta": meta, "points": points}, headline)
    return names


def _check_workers(client: Any, version: str) -> None:
    from motorlearn.provenance import code_version

    try:
        theirs = set(client.run(code_version).values())
    except Exception:  # a worker that cannot answer is found out by the jobs themselves
        return
    other = sorted(theirs - {version})
    if other:
        print(f"motorlearn sweep: warning: workers run motorlearn {', '.join(other)}, this "
              f"client {version}; their rows will not be skipped by --resume here",
              file=sys.stderr)

