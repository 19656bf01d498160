"""Running a sweep: validate every job, skip what a previous run finished (``resume``), check
the feasibility of the rest as ``motorlearn reproduce`` (``compare``) would and record the
infeasible ones as ``refused`` without running them, run the others on the Dask cluster, write
each row as its job finishes, then the summary.

Output folder: ``sweep.json`` (the sweep and its jobs), ``results.parquet`` (one row per job,
:mod:`motorlearn.sweep.table`), ``summary.json``, ``summary.md`` and the figures
(:mod:`motorlearn.sweep.report`). A folder holding anything else (a reproduce run folder, whose
``manifest.json`` would no longer match it, or someone's files) is refused. The sweep holds the
folder's lock (:class:`~motorlearn.experiments.rundir.FolderLock`, as a run folder's) from
before it reads ``results.parquet`` until its summary is written, so a second sweep (a
concurrent ``--resume``) into the folder is refused instead of running the same jobs; under
the lock it first deletes the temporary files (``.results.parquet.XXXX.parquet``, ...) that a
killed sweep's atomic writes left.

Sizes, before anything runs: the number of jobs (:data:`~motorlearn.sweep.spec.MAX_JOBS`, with
the run time estimated from the first grid point), each grid point's feasibility (checked once
per point, at its first seed: only the desired trajectories' draw depends on the seed), and the
sweep's estimated run time on its workers (:data:`MAX_RUN_HOURS`). The local cluster has at most
one worker per core and per job.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motorlearn.errors import ConfigError, InfeasibleConfig, OutputFolderError
from motorlearn.experiments.feasibility import MAX_RUN_HOURS, format_duration
from motorlearn.experiments.files import atomic_write_text
from motorlearn.experiments.rundir import MANIFEST_NAME, FolderLock, check_out_argument
from motorlearn.interrupts import raise_if_interrupted
from motorlearn.outputs import dumps_json
from motorlearn.parallel import (
    DEFAULT_RETRIES,
    TaskError,
    check_scheduler,
    dask_client,
    local_workers,
    run_batches,
)
from motorlearn.sweep.jobs import JobOutcome, execute
from motorlearn.sweep.report import headline_metrics, make_figures, missing_metrics, write_summary
from motorlearn.sweep.spec import (
    MAX_JOBS,
    MAX_JOBS_HARD,
    Job,
    SweepSpec,
    build_point,
    expand,
    grid_points,
    grid_value_column,
    n_jobs,
)
from motorlearn.sweep.stats import summarise_rows
from motorlearn.sweep.table import ResultsTable, flatten, read_rows

__all__ = ["SWEEP_FILES", "SweepRun", "check_sweep_folder", "job_row", "run_sweep"]

TABLE = "results.parquet"
SWEEP_FILES = ("sweep.json", TABLE, "summary.json", "summary.md")
"""The files a sweep writes into its folder, besides its figures (``fig_<key>.png``)."""
_FIGURE = re.compile(r"fig_[A-Za-z0-9_.+-]+\.png")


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


def _is_sweep_file(name: str) -> bool:
    return name in SWEEP_FILES or _FIGURE.fullmatch(name) is not None


def _is_temporary(name: str) -> bool:
    """A temporary file of an atomic write of a sweep's file: ``.<file>.XXXX[suffix]``."""
    if any(name.startswith(f".{f}.") for f in SWEEP_FILES):
        return True
    return re.fullmatch(r"\.fig_[A-Za-z0-9_.+-]+\.png\..+", name) is not None


def check_sweep_folder(out: str | Path, resume: bool = False) -> Path:
    """The absolute path of ``out`` if a sweep may write there: a new name, or a folder holding
    nothing but a sweep's files (and, without ``resume``, no ``results.parquet``). Else
    :class:`OutputFolderError` (or :class:`ConfigError` for a table without ``--resume``)
    naming the folder and what it holds. Writes nothing."""
    raw = os.fspath(out)
    check_out_argument(raw)
    path = Path(os.path.realpath(raw))
    if not os.path.lexists(path):
        return path
    try:
        names = sorted(os.listdir(path))
    except OSError as exc:
        raise OutputFolderError(f"--out: cannot list {raw!r}: {exc.strerror}") from None
    if MANIFEST_NAME in names:
        raise OutputFolderError(
            f"--out: {raw!r} holds a motorlearn run ({MANIFEST_NAME}); a sweep's files would "
            "make its manifest wrong: give a new or empty folder")
    foreign = [n for n in names if not _is_temporary(n)
               and not (_is_sweep_file(n) and (path / n).is_file())]
    if foreign:
        raise OutputFolderError(
            f"--out: {raw!r} holds files that are not a sweep's ({foreign[0]!r}"
            + (f" and {len(foreign) - 1} more" if len(foreign) > 1 else "")
            + f"); a sweep writes only {', '.join(SWEEP_FILES)} and fig_*.png: give a new or "
            "empty folder")
    if TABLE in names and not resume:
        raise ConfigError(f"--out: {raw!r} already holds {TABLE}; --resume continues that "
                          "sweep, or give another --out")
    return path


def _remove_temporaries(out: Path) -> None:
    """Delete what a killed sweep's atomic writes left in ``out`` (under the lock)."""
    try:
        names = os.listdir(out)
    except OSError:
        return
    for n in names:
        if _is_temporary(n) and (out / n).is_file():
            try:
                (out / n).unlink()
            except FileNotFoundError:
                pass


def _run_s(estimate: Any) -> float:
    """An estimate's run time [s]; 0 for a job kind whose check gives none."""
    return float(getattr(estimate, "run_s", 0.0))


def _first_point_run_s(spec: SweepSpec) -> float | None:
    """The estimated run time [s] of one job of the first grid point (None if infeasible)."""
    point, raw = next(grid_points(spec))
    cfg, _ = build_point(spec, point, raw, spec.seeds[0])
    try:
        return _run_s(spec.kind.check(cfg, force=True))
    except InfeasibleConfig:
        return None


def _size_key(spec: SweepSpec) -> str:
    """The option that makes the sweep large: its seeds, or its grid."""
    n_points = n_jobs(spec) // len(spec.seeds)
    return "--seeds" if len(spec.seeds) >= n_points else "--set"


def _check_size(spec: SweepSpec, workers: int, force: bool) -> None:
    """Refuse, before building any job, a sweep of more than MAX_JOBS jobs (unless ``force``)
    or MAX_JOBS_HARD (whatever), with the run time estimated from its first grid point."""
    n = n_jobs(spec)
    if n <= MAX_JOBS or (force and n <= MAX_JOBS_HARD):
        return
    what = f"{n:,} jobs ({len(spec.seeds):,} seeds × {n // len(spec.seeds):,} grid point(s))"
    each = _first_point_run_s(spec)
    when = ("" if each is None else f"; estimated at least {format_duration(each * n / workers)} "
            f"on {workers} worker(s)")
    if n > MAX_JOBS_HARD:
        raise InfeasibleConfig(
            f"{_size_key(spec)}: {what}, more than a sweep holds ({MAX_JOBS_HARD:,}: every "
            f"row is held in memory and {TABLE} is rewritten as jobs finish){when}; split it "
            "into several sweeps")
    raise InfeasibleConfig(f"{_size_key(spec)}: {what}, above the limit of {MAX_JOBS:,}{when}; "
                           "--force runs it anyway")


def _feasibility(spec: SweepSpec, jobs: list[Job], force: bool) -> tuple[dict[int, str],
                                                                         dict[int, float]]:
    """By job index: the one-line reason of every job whose configuration the command refuses
    as infeasible (:class:`InfeasibleConfig`, the message ``motorlearn reproduce`` prints), and
    the estimated run time [s] of every other job. Checked once per grid point, at its first
    seed (its jobs differ only in the seed)."""
    refused: dict[int, str] = {}
    run_s: dict[int, float] = {}
    per_point = len(spec.seeds)
    for start in range(0, len(jobs), per_point):
        point = jobs[start:start + per_point]
        try:
            each = _run_s(spec.kind.check(point[0].config, force=force))
        except InfeasibleConfig as exc:
            reason = " ".join(str(exc).split())
            refused.update((j.index, reason) for j in point)
        else:
            run_s.update((j.index, each) for j in point)
    return refused, run_s


def _check_run_time(spec: SweepSpec, run_s: dict[int, float], skip: set[int], workers: int,
                    force: bool) -> None:
    """Refuse (unless ``force``) a sweep whose jobs outside ``skip`` are estimated to take more
    than MAX_RUN_HOURS on ``workers`` workers."""
    total = sum(t for i, t in run_s.items() if i not in skip) / workers
    if not force and total > MAX_RUN_HOURS * 3600:
        n = sum(i not in skip for i in run_s)
        raise InfeasibleConfig(
            f"{_size_key(spec)}: the sweep's {n:,} jobs would take about "
            f"{format_duration(total)} on {workers} worker(s) (estimated, at least; more than "
            f"{MAX_RUN_HOURS:g} h); --force runs it anyway")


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
    row is written. ``figures=False`` writes the summary without figures.

    Before anything runs or is written (see the module): ``out`` is checked
    (:func:`check_sweep_folder`), ``scheduler`` is checked to be a Dask scheduler
    (:func:`~motorlearn.parallel.check_scheduler`), and the sweep's size and run time are
    bounded. Then the folder's lock is taken (:class:`OutputFolderBusy` when another sweep
    holds it) and held until the summary is written."""
    import pyarrow.parquet  # noqa: F401  (before any job: the first row is not kept waiting)

    out = Path(out)
    target = check_sweep_folder(out, resume)
    if scheduler is not None:
        n_workers = max(1, int(check_scheduler(scheduler).get("n_workers") or 0))
    else:
        n_workers = local_workers(workers, n_jobs(spec))[0]
    _check_size(spec, n_workers, force)
    jobs = expand(spec)
    refused, run_s = _feasibility(spec, jobs, force)
    if not (resume and (out / TABLE).exists()):  # nothing to skip: refuse before the lock
        if len(refused) == len(jobs):
            raise _all_refused(jobs, refused)
        _check_run_time(spec, run_s, set(), n_workers, force)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFolderError(
            f"--out: cannot create {str(target.parent)!r}: {exc.strerror}") from None
    with FolderLock(target, os.fspath(out), "sweep"):
        _remove_temporaries(target)
        check_sweep_folder(out, resume)  # again: another sweep may have written it meanwhile
        return _run_locked(spec, out, jobs, refused, run_s, n_workers, workers=workers,
                           scheduler=scheduler, resume=resume, progress=progress,
                           retries=retries, processes=processes, figures=figures, force=force,
                           on_row=on_row)


def _run_locked(spec: SweepSpec, out: Path, jobs: list[Job], infeasible: dict[int, str],
                run_s: dict[int, float], n_workers: int, *, workers: int | None,
                scheduler: str | None, resume: bool, progress: bool, retries: int,
                processes: bool, figures: bool, force: bool,
                on_row: Callable[[Job, dict[str, Any], Any], None] | None) -> SweepRun:
    """The part of :func:`run_sweep` that runs under the folder's lock."""
    from motorlearn.provenance import code_version

    path = out / TABLE
    version = code_version()
    grid_keys = [a.key for a in spec.grid]
    table = ResultsTable(path, ["seed", *grid_keys])
    resumed = resume and path.exists()
    if resumed:
        for i, r in _resumable(path, jobs, version).items():
            table.add(i, r)
    done = {i for i, r in table.rows.items()
            if r.get("status") == "ok" and r.get("code_version") == version}
    if resumed:
        _check_run_time(spec, run_s, done, n_workers, force)
    refused = {i: reason for i, reason in infeasible.items() if i not in done}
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
            if scheduler is None:
                workers, note = local_workers(workers, len(pending))
                if note:
                    print(f"motorlearn sweep: {note}", file=sys.stderr)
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

