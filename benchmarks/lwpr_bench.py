"""Speed and memory of the LWPR core: µs per update / prediction, start-up time, memory.

Tasks
- cross: the 2-D cross of notes/lwpr.md, reference MATLAB settings (init_D = 25 I,
  init_alpha = 250, w_gen = 0.2, full D, meta), 500 points x 20 shuffled epochs.
- smooth8: 8 inputs uniform on [-r, r]^8 (r = --range8, default 1.45: chosen so that
  50,000 updates grow ~2,000 or more RFs per output), 2 smooth outputs of the same
  complexity: y1 = f(x1..x8), y2 = f(x8..x1) with
  f(x) = sin(x1 + x2) cos(x3) + 0.5 tanh(x4 x5) + 0.1 (x6 + x7 + x8)  (+ N(0, 0.05²) each),
  init_D = 3 I and otherwise library defaults, streamed for 50,000 updates; then the
  per-update cost is measured on the grown model (about 2,000 RFs per output is the
  regime of the C-library figure); each timed copy of it first takes 200 untimed updates
  (the first updates after a deep copy are slower).

Per task: µs per sample through update() (one Python call per sample) and through
partial_fit() (one call per batch), µs per prediction one sample at a time and in one
batch. Baselines measured in the same run so that ratios survive a noisy machine:
``numpy act.`` = a numpy-vectorised evaluation of the Gaussian activation of all K RFs
of all outputs for one input (diff = x - C; q = Σ diff D diff; exp), i.e. the first
pass of every update and prediction, written the way one would in plain numpy; and
``dot`` = one numpy matrix-vector product of the same size (K·n x n). Ratios < 1 mean
the LWPR call is cheaper than that plain-numpy pass.

Start-up: a fresh subprocess imports the package and makes the first
update/partial_fit/predict/predict_jacobian (serial and, on a large 2-output 8-D model,
the thread-parallel kernels): the wait of a new process (the core is compiled at install). Memory: tracemalloc peak while the 8-D
model grows, the size of its state_bytes(), and the process peak RSS.

The C library's figures (1.8 µs per update on cross, ~400 µs per update in 8-D with
~1,900 RFs per output) are quoted from notes/lwpr.md; it is not installable here.

Usage: python benchmarks/lwpr_bench.py [--quick] [--json FILE] [--range8 R] [--n8 N]
"""

from __future__ import annotations

import argparse
import copy
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

import motorlearn.lwpr.model as _model_module
from _common import code_version, write_json
from motorlearn.lwpr import LWPR

MATLAB = dict(init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True)
TARGETS_US = {  # the speed targets of the LWPR implementation
    ("cross", "update()"): 3.0,
    ("cross", "partial_fit()"): 1.5,
    ("smooth8", "update()"): 130.0,
    ("smooth8", "partial_fit()"): 130.0,
}
C_LIBRARY_US = {
    ("cross", "update()"): 1.8,
    ("cross", "predict 1 x"): 0.8,
    ("smooth8", "update()"): 400.0,
}  # quoted from notes/lwpr.md


def best_of(fn: Callable[[], Any], repeat: int) -> float:
    """Smallest wall time (s) of ``repeat`` calls of fn (min is the least noisy estimator)."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def cross_data(seed: int, n: int = 500) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, 2))
    x1, x2 = X[:, 0], X[:, 1]
    y = np.maximum.reduce(
        [np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))]
    )
    return X, y + 0.1 * rng.standard_normal(n)


def _f8(X: np.ndarray) -> np.ndarray:
    return (
        np.sin(X[:, 0] + X[:, 1]) * np.cos(X[:, 2])
        + 0.5 * np.tanh(X[:, 3] * X[:, 4])
        + 0.1 * X[:, 5:8].sum(axis=1)
    )


def smooth8(rng: np.random.Generator, n: int, r: float) -> tuple[np.ndarray, np.ndarray]:
    """8 inputs uniform on [-r, r]^8; y1 = f(x), y2 = f(x reversed), + N(0, 0.05²)."""
    X = rng.uniform(-r, r, size=(n, 8))
    Y = np.column_stack([_f8(X), _f8(X[:, ::-1])])
    return X, Y + 0.05 * rng.standard_normal((n, 2))


def rf_arrays(model: LWPR) -> tuple[np.ndarray, np.ndarray]:
    """Centres (K, n) and metrics (K, n, n) of all RFs of all outputs, as plain arrays."""
    cs, ds = [], []
    for o in range(len(model.n_rfs)):
        rf = model.rfs(o)
        cs.append(np.array(rf.centers))
        ds.append(np.array(rf.D))
    return np.concatenate(cs), np.concatenate(ds)


def numpy_activation(C: np.ndarray, D: np.ndarray, x: np.ndarray) -> np.ndarray:
    diff = x - C
    q = np.einsum("ki,kij,kj->k", diff, D, diff)
    return np.exp(-0.5 * q)


def time_model(
    task: str,
    model: LWPR,
    X: np.ndarray,
    Y: np.ndarray,
    Xq: np.ndarray,
    repeat: int,
    warm: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[dict[str, Any]]:
    """Per-sample costs: learning (X, Y) on copies of ``model``, then predicting Xq with the
    trained copy (the model passed in is left as it was). With ``warm`` = (Xw, Yw), every
    copy first learns those samples, untimed (see ``main``)."""
    n = X.shape[0]
    rows: list[dict[str, Any]] = []

    def loop_update(m: LWPR) -> None:
        for i in range(n):
            m.update(X[i], Y[i])

    def fresh_copies() -> list[LWPR]:
        out = [copy.deepcopy(model) for _ in range(repeat)]
        if warm is not None:
            for m in out:
                for i in range(warm[0].shape[0]):
                    m.update(warm[0][i], warm[1][i])
        return out

    copies = fresh_copies()
    it = iter(copies)
    t_up = best_of(lambda: loop_update(next(it)), repeat) / n
    copies = fresh_copies()
    it = iter(copies)
    t_pf = best_of(lambda: next(it).partial_fit(X, Y), repeat) / n
    trained = copies[-1]
    nq = Xq.shape[0]

    def loop_predict() -> None:
        for i in range(nq):
            trained.predict(Xq[i])

    t_p1 = best_of(loop_predict, repeat) / nq
    t_pb = best_of(lambda: trained.predict(Xq), repeat) / nq
    C, D = rf_arrays(trained)
    x0 = Xq[0]
    reps = 200
    t_act = best_of(lambda: [numpy_activation(C, D, x0) for _ in range(reps)], repeat) / reps
    A = D.reshape(-1, D.shape[-1])
    t_dot = best_of(lambda: [A @ x0 for _ in range(reps)], repeat) / reps
    k = tuple(int(v) for v in trained.n_rfs)
    for what, t in (
        ("update()", t_up),
        ("partial_fit()", t_pf),
        ("predict 1 x", t_p1),
        ("predict batch", t_pb),
    ):
        rows.append(
            dict(
                task=task,
                what=what,
                us=1e6 * t,
                rfs=k,
                numpy_act_us=1e6 * t_act,
                dot_us=1e6 * t_dot,
                target_us=TARGETS_US.get((task, what)),
                c_library_us=C_LIBRARY_US.get((task, what)),
            )
        )
    return rows


def warm_up() -> None:
    """Compile every kernel the timings use (serial and parallel variants), outside them.

    The core switches to thread-parallel kernels (one thread per output) when a model
    with >= 2 outputs is large; a 2-output model with a narrow init_D grows ~1 RF per
    sample, which crosses those switches.
    """
    rng = np.random.default_rng(99)
    for n_in, n_out, n, kw in ((2, 1, 60, MATLAB), (2, 2, 60, {}), (8, 2, 400, {"init_D": 400.0})):
        m = LWPR(n_in, n_out, **kw)
        X = rng.uniform(-1, 1, size=(n, n_in))
        Y = np.column_stack([np.sin(X[:, 0])] * n_out)
        m.partial_fit(X, Y)
        m.partial_fit(X[:100], Y[:100])
        for i in range(5):
            m.update(X[i], Y[i])
        m.predict(X[0])
        m.predict(X)
        m.predict(np.repeat(X, 2, axis=0))
        m.predict(X[0], return_conf=True)
        m.predict_jacobian(X[0])


STARTUP_SCRIPT = r"""
import time
t0 = time.perf_counter()
import numpy as np
from motorlearn.lwpr import LWPR
t_import = time.perf_counter() - t0
rng = np.random.default_rng(0)
for n_in, n, kw in ((2, 50, dict()), (2, 50, dict(diag_only=False, meta=True)),
                    (2, 50, dict(kernel="bisquare")), (8, 400, dict(init_D=400.0))):
    m = LWPR(n_in, 2, **kw)
    X = rng.uniform(-1, 1, size=(n, n_in)); Y = np.column_stack([X[:, 0], X[:, 1] ** 2])
    m.update(X[0], Y[0]); m.partial_fit(X, Y); m.update(X[1], Y[1])
    m.predict(X[0]); m.predict(X); m.predict(np.repeat(X, 2, axis=0))
    m.predict(X, return_conf=True); m.predict_jacobian(X[0])
print(f"{t_import:.4f} {time.perf_counter() - t0:.4f}")
"""


def startup_times() -> tuple[float, float]:
    out = subprocess.run(
        [sys.executable, "-c", STARTUP_SCRIPT],
        capture_output=True,
        text=True,
        check=True,
        timeout=900,
    )
    t_import, t_total = (float(v) for v in out.stdout.split()[-2:])
    return t_import, t_total


def print_table(rows: list[dict[str, Any]]) -> None:
    header = (
        f"{'task':8s} {'operation':16s} {'µs/sample':>10s} {'RFs/output':>11s} "
        f"{'ns/RF':>6s} {'numpy act. µs':>13s} {'x numpy act.':>12s} {'dot µs':>8s} "
        f"{'target µs':>9s} {'ok':>3s} {'C lib µs*':>9s}"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        tgt = r["target_us"]
        ok = "-" if tgt is None else ("yes" if r["us"] <= tgt else "NO")
        c = "-" if r["c_library_us"] is None else f"{r['c_library_us']:.1f}"
        rfs = "/".join(str(v) for v in r["rfs"])
        ns_rf = 1e3 * r["us"] / max(1, sum(r["rfs"]))
        print(
            f"{r['task']:8s} {r['what']:16s} {r['us']:10.2f} {rfs:>11s} {ns_rf:6.1f} "
            f"{r['numpy_act_us']:13.2f} {r['us'] / r['numpy_act_us']:12.2f} "
            f"{r['dot_us']:8.2f} {'-' if tgt is None else f'{tgt:.1f}':>9s} {ok:>3s} {c:>9s}"
        )
    print("* quoted from notes/lwpr.md (C library, same kind of 2-core machine; not run here)")
    print("1T: the core's thread-parallel kernels switched off (one thread for all outputs)")
    print(
        "ns/RF: µs/sample divided by the RFs of all outputs (C library in 8-D: ~400 µs / "
        "(2 x 1,900 RFs) ~ 105 ns/RF)"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (CI smoke test)")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    ap.add_argument("--range8", type=float, default=1.45, help="8-D inputs uniform on [-r, r]")
    ap.add_argument("--n8", type=int, default=50_000, help="8-D updates streamed before timing")
    args = ap.parse_args(argv)
    quick = args.quick
    repeat = 1 if quick else 5
    results: dict[str, Any] = {"quick": quick}

    t0 = time.perf_counter()
    warm_up()  # compile cost is measured separately below, in fresh subprocesses
    warm_s = time.perf_counter() - t0

    # ---- cross
    X, y = cross_data(0)
    rng = np.random.default_rng(0)
    epochs = 2 if quick else 20
    order = np.concatenate([rng.permutation(500) for _ in range(epochs)])
    Xs, ys = X[order], y[order]
    g = np.linspace(-1, 1, 41)
    grid = np.array([[a, b] for a in g for b in g])
    rows = time_model("cross", LWPR(2, 1, **MATLAB), Xs, ys, grid, repeat)

    # ---- 8-D
    n8 = 3_000 if quick else args.n8
    rng8 = np.random.default_rng(8)
    model8 = LWPR(8, 2, init_D=3.0)
    tracemalloc.start()
    t0 = time.perf_counter()
    chunk = 5_000
    growth = []
    for start in range(0, n8, chunk):
        Xc, Yc = smooth8(rng8, min(chunk, n8 - start), args.range8)
        model8.partial_fit(Xc, Yc)
        growth.append((start + Xc.shape[0], tuple(int(v) for v in model8.n_rfs)))
    stream_s = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    n_time = 100 if quick else 1_000
    X8, Y8 = smooth8(rng8, n_time, args.range8)
    # Each timed copy of the grown model first takes 200 updates, untimed: the first few
    # hundred updates of a freshly deep-copied model run slower than the following ones,
    # which is the copy's cost, not the steady streaming cost the task asks for.
    warm8 = smooth8(np.random.default_rng(88), 200, args.range8)
    rows += time_model("smooth8", model8, X8, Y8, X8[: min(n_time, 500)], repeat, warm8)
    # the same with the core's thread-parallel switch disabled (one thread): does it pay?
    switches = ("PARALLEL_UPDATE_WORK", "PARALLEL_BATCH_WORK", "PARALLEL_PREDICT_WORK")
    saved = {k: getattr(_model_module, k) for k in switches if hasattr(_model_module, k)}
    if saved:
        try:
            for k in saved:
                setattr(_model_module, k, 2**62)
            serial = time_model("smooth8", model8, X8, Y8, X8[: min(n_time, 500)], repeat, warm8)
        finally:
            for k, v in saved.items():
                setattr(_model_module, k, v)
        for r in serial:
            r["what"] += " 1T"
            r["target_us"] = None
        rows += serial

    print(
        f"LWPR speed benchmark ({'--quick' if quick else 'full'}; best of {repeat}; "
        f"cross: {epochs} epochs x 500, timed from an empty model; smooth8: timed on the "
        f"model after {n8} streamed updates and 200 untimed ones per copy, {n_time} more "
        f"samples)"
    )
    version = code_version()
    results["code_version"] = version
    print(f"code: motorlearn {version}")
    load = os.getloadavg()
    print(
        f"machine: {os.cpu_count()} CPUs, load average {load[0]:.2f} / {load[1]:.2f} / "
        f"{load[2]:.2f} (1/5/15 min) at the end of the timings"
    )
    print_table(rows)
    results["rows"] = rows
    results["loadavg"] = load
    print(
        "\nsmooth8 growth (updates: RFs per output): "
        + ", ".join(f"{n}: {k[0]}/{k[1]}" for n, k in growth[:: max(1, len(growth) // 5)])
    )
    print(
        f"smooth8 streaming of {n8} updates took {stream_s:.1f} s "
        f"({1e6 * stream_s / n8:.1f} µs/update averaged over the growth, under tracemalloc)"
    )
    state_mb = len(model8.state_bytes()) / 2**20
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"memory: tracemalloc peak while growing smooth8 = {peak / 2**20:.1f} MiB, "
        f"its state_bytes() = {state_mb:.1f} MiB, process peak RSS = {rss_mb:.0f} MiB"
    )
    results.update(
        growth=growth,
        stream_s=stream_s,
        tracemalloc_peak_mib=peak / 2**20,
        state_mib=state_mb,
        peak_rss_mib=rss_mb,
    )

    # ---- start-up of a new process
    print(
        "\nStart-up (fresh subprocess: import + first update/partial_fit/predict/jacobian, "
        "4 configurations)"
    )
    print(f"(in this process: the first call of every entry point took {warm_s:.2f} s)")
    print(f"{'':24s} {'import s':>9s} {'total s':>8s}")
    ti, tt = startup_times()
    print(f"{'new process':24s} {ti:9.2f} {tt:8.2f}")
    results["startup"] = {"import_s": ti, "total_s": tt}
    if args.json:
        write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
