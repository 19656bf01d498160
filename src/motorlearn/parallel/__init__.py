"""The one parallel engine of motorlearn, Dask distributed: a client on a local or an existing
cluster, and the loop that runs jobs on it (:mod:`motorlearn.parallel.engine`). Used by
``motorlearn sweep``, ``motorlearn compare`` and the benchmarks; it knows nothing of what the
jobs compute."""

from motorlearn.parallel.engine import (
    ALLOWED_FAILURES,
    DEFAULT_RETRIES,
    SCHEDULER_TIMEOUT_S,
    TaskError,
    check_scheduler,
    dask_client,
    default_workers,
    local_workers,
    run_batches,
    run_unordered,
)

__all__ = [
    "ALLOWED_FAILURES",
    "DEFAULT_RETRIES",
    "SCHEDULER_TIMEOUT_S",
    "TaskError",
    "check_scheduler",
    "dask_client",
    "default_workers",
    "local_workers",
    "run_batches",
    "run_unordered",
]
