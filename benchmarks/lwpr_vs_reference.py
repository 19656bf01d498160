"""This library's LWPR against the reference C library (lwpr 1.2.6), side by side in one process.

The oracle is the C library's own Python binding (built by
``shared/tools/lwpr-reference/build.sh`` into ``~/.cache/lwpr-reference/lwpr-ref``; another
folder with ``--binding DIR`` or ``LWPR_REFERENCE_BINDING``). It is a baseline only, never a
dependency: without it the script says so and exits 0.

Both libraries learn the same sample sequence with the same hyper-parameters, this library
under ``rules="reference"`` (the reference's rules, so that both end with the same RFs: the
table prints both counts), and both are called the same way: one Python call per sample
(``update(x, y)``, ``predict(x, cutoff)``), inputs as float64 rows. Rows:

- cross2 update: the LWPR paper's 2-D cross with the reference's MATLAB settings (init_D 25 I,
  init_alpha 250, w_gen 0.2, full D, meta), 500 points x 20 shuffled epochs from an empty
  model. Target: no slower than the C library (ratio C / this >= 1).
- smooth8 update: 8 inputs uniform on [-1.45, 1.45]^8, 2 outputs (``lwpr_bench.py``'s
  smooth8), init_D 3 I, diagonal D, no pruning (the reference's w_prune = 1); 12,000 samples
  grow ~3,500 RFs per output (``partial_fit`` here, ``update`` there; 50,000 grow ~6,800,
  where one update of the C library takes ~10 ms), then blocks of 1,000 further samples are
  timed in each (best block). This library runs the outputs in two threads when that pays (``update()`` decides by
  timing). Target: >= 2x faster.
- predict 1 x: one call per point of the 41 x 41 test grid on the trained cross model (cutoff
  0.001 in both). Target: within 1.5x of the C library (ratio >= 0.67).
- predict batch: this library's ``predict(X)`` on the whole grid, per sample, against the C
  library's per-sample loop. Target: >= 5x faster. Also on the smooth8 model (2,000 points).

Times are the best of ``--repeat`` (default 5) runs (of 4x as many for the cross's
predictions), the two libraries' runs interleaved; the ratio column is C time / this
library's time (> 1: this library is faster). The load average is printed before and after:
the machine is shared, so read the ratios, both sides measured in the same run.

Usage: python benchmarks/lwpr_vs_reference.py [--quick] [--json FILE] [--binding DIR]
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from _common import code_version, write_json
from motorlearn.lwpr import LWPR

DEFAULT_BINDING = os.path.join(os.path.expanduser("~"), ".cache", "lwpr-reference", "lwpr-ref")
MATLAB = dict(init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True)
SMOOTH8 = dict(init_D=3.0)
N_GROW8 = 12_000  # samples that grow the smooth8 model (~3,500 RFs per output)
CUTOFF = 0.001
# the targets: minimum ratio C time / this library's time
TARGETS = {
    ("cross2", "update()"): 1.0,
    ("smooth8", "update()"): 2.0,
    ("cross2", "predict 1 x"): 1 / 1.5,
    ("cross2", "predict batch"): 5.0,
    ("smooth8", "predict batch"): 5.0,
}


def load_binding(path: str) -> tuple[Any, str]:
    """The reference's Python module ``lwpr`` from folder ``path``, or (None, why not)."""
    if not os.path.isdir(path):
        return None, f"no folder {path}"
    sys.path.insert(0, path)
    try:
        mod = importlib.import_module("lwpr")
    except ImportError as exc:
        return None, f"import lwpr from {path} failed: {exc}"
    finally:
        sys.path.remove(path)
    if not hasattr(mod, "LWPR") or not os.path.abspath(mod.__file__).startswith(
        os.path.abspath(path)
    ):
        return None, f"{path} holds no reference binding (found {mod.__file__})"
    return mod, ""


def reference_model(lwpr_mod: Any, n_in: int, n_out: int, init_D: float,
                    init_alpha: float = 50.0, w_gen: float = 0.1, diag_only: bool = True,
                    meta: bool = False) -> Any:  # fmt: skip
    """The C library's model with the settings this library gets as keyword arguments."""
    m = lwpr_mod.LWPR(n_in, n_out)
    m.init_D = init_D * np.eye(n_in)
    m.init_alpha = init_alpha * np.ones((n_in, n_in))
    m.w_gen = w_gen
    m.diag_only = diag_only
    m.meta = meta
    m.w_prune = 1.0  # the C library's default (this library's is 0.9)
    return m


def ours(n_in: int, n_out: int, **kw: Any) -> LWPR:
    return LWPR(n_in, n_out, rules="reference", w_prune=1.0, **kw)


def cross_task(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (500, 2))
    x1, x2 = X[:, 0], X[:, 1]
    y = np.maximum.reduce([np.exp(-10 * x1**2), np.exp(-50 * x2**2),
                           1.25 * np.exp(-5 * (x1**2 + x2**2))])  # fmt: skip
    y = y + 0.1 * rng.standard_normal(500)
    order = np.concatenate([rng.permutation(500) for _ in range(20)])
    g = np.linspace(-1, 1, 41)
    G = np.ascontiguousarray(np.array([[a, b] for a in g for b in g]))
    return np.ascontiguousarray(X[order]), np.ascontiguousarray(y[order, None]), G


def smooth8_task(seed: int, n: int, r: float = 1.45) -> tuple[np.ndarray, np.ndarray]:
    def f(X: np.ndarray) -> np.ndarray:
        return (np.sin(X[:, 0] + X[:, 1]) * np.cos(X[:, 2]) + 0.5 * np.tanh(X[:, 3] * X[:, 4])
                + 0.1 * X[:, 5:8].sum(axis=1))  # fmt: skip

    rng = np.random.default_rng(seed)
    X = rng.uniform(-r, r, (n, 8))
    Y = np.column_stack([f(X), f(X[:, ::-1])]) + 0.05 * rng.standard_normal((n, 2))
    return np.ascontiguousarray(X), np.ascontiguousarray(Y)


def best_of(fn: Callable[[int], Any], repeat: int) -> float:
    """Smallest wall time (s) of fn(i) over i < repeat."""
    best = np.inf
    for i in range(repeat):
        t0 = time.perf_counter()
        fn(i)
        best = min(best, time.perf_counter() - t0)
    return best


def once(fn: Callable[..., Any], *args: Any) -> float:
    """Wall time (s) of one call fn(*args)."""
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def stream(update: Callable[[np.ndarray, np.ndarray], Any], X: np.ndarray, Y: np.ndarray) -> None:
    for i in range(X.shape[0]):
        update(X[i], Y[i])


def predict_loop(predict: Callable[..., Any], X: np.ndarray) -> None:
    for i in range(X.shape[0]):
        predict(X[i], CUTOFF)


def rows_cross(ref_mod: Any, repeat: int, quick: bool) -> tuple[list[dict], dict]:
    X, Y, G = cross_task(0)
    if quick:
        X, Y = X[:1000], Y[:1000]
    n = X.shape[0]
    # update from an empty model: a fresh pair of models per repetition
    models: dict[str, list] = {"c": [], "ours": []}

    def run_c(i: int) -> None:
        m = reference_model(ref_mod, 2, 1, **MATLAB)
        models["c"].append(m)
        stream(m.update, X, Y)

    def run_ours(i: int) -> None:
        m = ours(2, 1, **MATLAB)
        models["ours"].append(m)
        stream(m.update, X, Y)

    # interleaved, so that a slow phase of the machine hits both
    t_c = t_o = np.inf
    for i in range(repeat):
        t_c = min(t_c, once(run_c, i))
        t_o = min(t_o, once(run_ours, i))
    mc, mo = models["c"][-1], models["ours"][-1]
    rfs = (int(mc.num_rfs[0]), int(mo.n_rfs[0]))
    t_pf = best_of(lambda i: ours(2, 1, **MATLAB).partial_fit(X, Y), repeat)
    # the predictions are cheap (~2 ms per pass): interleaved, best of 4x as many
    p1c = p1o = pbo = np.inf
    for _ in range(4 * repeat):
        p1c = min(p1c, once(predict_loop, mc.predict, G))
        p1o = min(p1o, once(predict_loop, lambda x, c: mo.predict(x, cutoff=c), G))
        pbo = min(pbo, once(lambda: mo.predict(G, cutoff=CUTOFF)))
    pc = np.array([mc.predict(x, CUTOFF)[0] for x in G])
    po = mo.predict(G, cutoff=CUTOFF)[:, 0]
    both = np.isfinite(po)
    agree = float(np.max(np.abs(pc[both] - po[both]))) if both.any() else float("nan")
    ng = G.shape[0]
    rows = [
        ("update()", t_c / n, t_o / n),
        ("partial_fit()", t_c / n, t_pf / n),
        ("predict 1 x", p1c / ng, p1o / ng),
        ("predict batch", p1c / ng, pbo / ng),
    ]
    return [_row("cross2", w, c, o, rfs) for w, c, o in rows], {"cross2 max |C - this|": agree}


def rows_smooth8(ref_mod: Any, repeat: int, quick: bool) -> tuple[list[dict], dict]:
    n_grow, n_time = (1_000, 100) if quick else (N_GROW8, 1_000)
    X, Y = smooth8_task(1, n_grow + repeat * n_time + 2_000)
    mc = reference_model(ref_mod, 8, 2, **SMOOTH8)
    mo = ours(8, 2, **SMOOTH8)
    stream(mc.update, X[:n_grow], Y[:n_grow])
    mo.partial_fit(X[:n_grow], Y[:n_grow])
    # untimed: lets update() settle its serial / parallel choice on the grown model
    w0 = n_grow + repeat * n_time
    for m in (mc, mo):
        stream(m.update, X[w0 : w0 + 400], Y[w0 : w0 + 400])
    t_c = t_o = np.inf
    for i in range(repeat):  # the same blocks, in order, for both
        a = n_grow + i * n_time
        Xb, Yb = X[a : a + n_time], Y[a : a + n_time]
        t_c = min(t_c, once(stream, mc.update, Xb, Yb))
        t_o = min(t_o, once(stream, mo.update, Xb, Yb))
    rfs = (tuple(int(v) for v in mc.num_rfs), tuple(mo.n_rfs))
    Xq = X[w0 + 400 : w0 + 2_000] if not quick else X[w0 + 400 : w0 + 800]
    p1c = best_of(lambda i: predict_loop(mc.predict, Xq), max(1, repeat // 2))
    pbo = best_of(lambda i: mo.predict(Xq, cutoff=CUTOFF), repeat)
    pc = np.array([mc.predict(x, CUTOFF) for x in Xq])
    po = mo.predict(Xq, cutoff=CUTOFF)
    both = np.isfinite(po)
    agree = float(np.max(np.abs(pc[both] - po[both]))) if both.any() else float("nan")
    nq = Xq.shape[0]
    rows = [
        ("update()", t_c / n_time, t_o / n_time),
        ("predict batch", p1c / nq, pbo / nq),
    ]
    return [_row("smooth8", w, c, o, rfs) for w, c, o in rows], {"smooth8 max |C - this|": agree}


def _row(task: str, what: str, c: float, o: float, rfs: Any) -> dict[str, Any]:
    target = TARGETS.get((task, what))
    ratio = c / o
    return dict(task=task, what=what, c_us=1e6 * c, ours_us=1e6 * o, ratio=ratio, rfs=rfs,
                target=target, met=None if target is None else bool(ratio >= target))  # fmt: skip


def print_table(rows: list[dict]) -> None:
    print("| task | operation | C library µs | this library µs | C / this | target | "
          "RFs (C, this) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        tgt = "" if r["target"] is None else f"≥ {r['target']:.2f} {'✓' if r['met'] else '✗'}"
        print(f"| {r['task']} | {r['what']} | {r['c_us']:.3g} | {r['ours_us']:.3g} | "
              f"{r['ratio']:.2f} | {tgt} | {r['rfs']} |")  # fmt: skip


def warm_up() -> None:
    """Compile (or load from the cache) every kernel the timings use, outside them."""
    X, Y, G = cross_task(5)
    m = ours(2, 1, **MATLAB)
    stream(m.update, X[:300], Y[:300])
    m.partial_fit(X[:50], Y[:50])
    m.predict(G[0], cutoff=CUTOFF)
    m.predict(G, cutoff=CUTOFF)
    X8, Y8 = smooth8_task(7, 600)
    m8 = ours(8, 2, init_D=400.0)
    m8.partial_fit(X8[:500], Y8[:500])
    stream(m8.update, X8[500:], Y8[500:])
    m8.predict(X8, cutoff=CUTOFF)
    m8.predict(np.tile(X8, (10, 1)), cutoff=CUTOFF)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="short streams (a smoke run)")
    ap.add_argument("--repeat", type=int, default=None, help="best of this many (default 5)")
    ap.add_argument("--binding", default=os.environ.get("LWPR_REFERENCE_BINDING", DEFAULT_BINDING),
                    help="folder holding the reference's Python module lwpr")  # fmt: skip
    ap.add_argument("--json", default=None, help="also write the numbers to this file")
    args = ap.parse_args(argv)
    ref_mod, why = load_binding(args.binding)
    if ref_mod is None:
        print(f"reference binding not found: {why}; nothing measured (build it with "
              "shared/tools/lwpr-reference/build.sh, or pass --binding DIR)")
        if args.json:
            write_json(args.json, dict(code=code_version(), binding=None, reason=why))
        return 0
    repeat = args.repeat or (2 if args.quick else 5)
    load0 = os.getloadavg()
    warm_up()
    rows, agree = rows_cross(ref_mod, repeat, args.quick)
    r8, a8 = rows_smooth8(ref_mod, repeat, args.quick)
    rows += r8
    agree.update(a8)
    load1 = os.getloadavg()
    print(f"code {code_version()}; reference binding {ref_mod.__file__}")
    print(f"load average before {load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f}, after "
          f"{load1[0]:.2f} / {load1[1]:.2f} / {load1[2]:.2f} (2 cores); best of {repeat}")
    print_table(rows)
    print("largest |prediction C - this library| on the test points: "
          + ", ".join(f"{k} {v:.2g}" for k, v in agree.items()))
    if args.json:
        write_json(args.json, dict(code=code_version(), binding=ref_mod.__file__, load=[load0, load1],
                                   repeat=repeat, rows=rows, agreement=agree))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
