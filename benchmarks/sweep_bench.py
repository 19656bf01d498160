"""Throughput of `motorlearn sweep` on Dask: 8 reproduction jobs on 2 workers against 1 worker.

    python benchmarks/sweep_bench.py [--config FILE] [--jobs 8] [--quick] [--json FILE]

For 1 and 2 worker processes (a LocalCluster each, started and warmed before timing: every
worker has imported motorlearn and its compiled core), the same sweep of ``--jobs`` seeds
is run with :func:`motorlearn.sweep.run_sweep` (rows written as jobs finish, summary without
figures). Printed: the makespan (call to last row), the jobs' own time (sum of each job's
``wall_s``, measured inside the task), the throughput (jobs/s) and its ratio to 1 worker, and
the scheduling overhead on 1 worker, (makespan - sum of job times) / sum of job times: what
Dask, the result transfer and the table writes add to the jobs; also without the start-up
(validating the jobs, connecting to the cluster, the first dispatch), which is paid once. Targets on this 2-core
machine: throughput ratio >= 1.8, scheduling overhead < 2 % of the job time. The load average
is printed beside the table; the ratios mean something only on an idle machine.

Default job: the full reproduction (configs/lonini2009.toml, about 10-20 s each); ``--quick``
uses tests/data/short.toml (under a second; for the smoke test, not for the targets).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from _common import code_version, write_json
from motorlearn.sweep import build_spec, dask_client, run_sweep
from motorlearn.sweep.jobs import execute

SHORT = Path(__file__).resolve().parents[1] / "tests" / "data" / "short.toml"


def _warm(client, config) -> None:
    """Run one job on every worker (imports, the compiled core loaded), untimed."""
    workers = list(client.scheduler_info()["workers"])
    futs = [client.submit(execute, "reproduce", config, workers=[w], pure=False,
                          allow_other_workers=False) for w in workers]
    for f in futs:
        assert f.result().status == "ok"


def measure(spec, n_workers: int) -> dict:
    with dask_client(n_workers) as client:
        warm_cfg = spec.kind.build(spec.base, 10_000)[0]
        _warm(client, warm_cfg)
        last = []
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            run = run_sweep(spec, out, scheduler=client.scheduler.address, progress=False,
                            figures=False, on_row=lambda job, row, c: last.append(
                                (time.perf_counter(), row["wall_s"], row["status"])))
            assert run.n_ok == len(spec.seeds), "every benchmark job must succeed"
    makespan = last[-1][0] - t0
    busy = sum(w for _, w, _ in last)
    # start-up: validating the jobs, connecting, the first dispatch (once per sweep)
    startup = last[0][0] - t0 - last[0][1]
    return {"workers": n_workers, "jobs": len(last), "makespan_s": makespan, "job_time_s": busy,
            "startup_s": startup, "throughput_jobs_per_s": len(last) / makespan,
            "overhead": (makespan * n_workers - busy) / busy,
            "overhead_after_startup": (makespan * n_workers - busy - startup * n_workers) / busy}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None, help="reproduction configuration of every job")
    ap.add_argument("--jobs", type=int, default=8)
    ap.add_argument("--quick", action="store_true", help="tests/data/short.toml, 4 jobs")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    config = str(SHORT) if args.quick and args.config is None else args.config
    n = 4 if args.quick else args.jobs
    spec = build_spec(config, seeds=f"0:{n}")
    load_before = os.getloadavg()
    rows = [measure(spec, w) for w in (1, 2)]
    load_after = os.getloadavg()
    base = rows[0]["throughput_jobs_per_s"]
    print(f"code {code_version()}; {n} jobs of {config or 'configs/lonini2009.toml'}; "
          f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f} "
          f"({os.cpu_count()} cores)")
    print()
    print("| workers | makespan [s] | job time [s] | start-up [s] | jobs/s | throughput / 1 worker "
          "| not in a job / job time | the same after start-up |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['workers']} | {r['makespan_s']:.2f} | {r['job_time_s']:.2f} | "
              f"{r['startup_s']:.2f} | {r['throughput_jobs_per_s']:.3f} | "
              f"{r['throughput_jobs_per_s'] / base:.2f} | {100 * r['overhead']:.2f} % | "
              f"{100 * r['overhead_after_startup']:.2f} % |")
    ratio = rows[1]["throughput_jobs_per_s"] / base
    print()
    print(f"throughput ratio 2 workers / 1 worker: {ratio:.2f} (target >= 1.8)")
    print(f"scheduling overhead on 1 worker: {100 * rows[0]['overhead']:.2f} % of the job time "
          f"(target < 2 %); {100 * rows[0]['overhead_after_startup']:.2f} % without the start-up "
          f"of {rows[0]['startup_s']:.2f} s")
    print("on 2 workers the last column also holds the tail: a worker idle while the other "
          "finishes the last job, and the two jobs sharing the machine's memory bandwidth")
    if args.json:
        write_json(args.json, {"code": code_version(), "load_before": load_before,
                               "load_after": load_after, "rows": rows, "ratio": ratio})


if __name__ == "__main__":
    main()
