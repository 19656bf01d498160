"""Benchmark of the reproduction: wall time of the full protocol and the loop's real-time factor.

    python benchmarks/reproduce_bench.py [--config FILE] [--repeats N]
    python benchmarks/reproduce_bench.py --seeds 2009,1,2,3,4,5 [--workers N]

Prints a table: the full `motorlearn reproduce` protocol (JIT cache warmed by a first short run),
and the simulation's real-time factor (simulated seconds per wall second) for one 20 s OU movement
with object 3 under PD alone, PD + LWPR without learning, and PD + LWPR learning (feedback-error
learning), each through the compiled path and the per-step Python path, with ratios to PD alone
measured in the same run; then the one-sample prediction on that movement's inputs, with the
model it trained and with the protocol's final one: the two outputs predicted with one
activation pass (their RFs share their geometry when update_D is off) against each output's
own pass, timed alternately in this process. Targets: the protocol <= 10 s warm
(`timing.wall_s`), the full reproduction with its figures <= 15 s; the protocol's learning
>= 200x real time.
With ``--seeds``, instead the claims at each seed (the seeds run in parallel on the sweep engine):

    python benchmarks/reproduce_bench.py --seeds 100,101,...

With ``--spread N``, instead the protocol N times over, as `motorlearn reproduce` runs it (warm),
and the spread of its learning real-time factor: each run's value, the range, the median and
how many reach 200x (on a shared machine one run says little about the next):

    python benchmarks/reproduce_bench.py --spread 20

With ``--against DIR``, instead `motorlearn reproduce` of this source tree and of another
checkout (DIR holds its ``src/``: e.g. ``git worktree add DIR COMMIT``) alternately, each in
a fresh process, ``--rounds`` times after one warm-up run of each; it prints each round's learning real-time factors and
protocol wall times and the spread of their paired ratios:

    python benchmarks/reproduce_bench.py --against /tmp/base --rounds 14

The seeds used to choose the configuration and the 20 held-out seeds, used for no choice, are
listed in benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from motorlearn.experiments.config import load_config
from motorlearn.experiments.protocol import build_setup, make_plant, run_sequential_protocol
from motorlearn.experiments.reproduce import EVALUATION_THREADS, run_reproduction
from motorlearn.learning.fel import FeedbackErrorLearning
from motorlearn.learning.lwpr_model import LWPRInverseModel
from motorlearn.loop import run_movement
from motorlearn.lwpr import _kernels as K


def _rtf(fn, sim_s: float, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return sim_s / best


def _predict_each(predict1, X, Y):
    """LWPR's one-sample prediction (``ModelBuffers.predict1``, the C entry point the loop's
    feed-forward calls) at every row of X into the row of Y (cutoff 0.001)."""
    for t in range(X.shape[0]):
        predict1(X[t], 0.001, Y[t])


def shared_pass_speedup(model: LWPRInverseModel, X: np.ndarray, rounds: int = 15
                        ) -> tuple[float, float, float]:
    """(speed-up, µs shared, µs alone): the best of ``rounds`` alternate timings of the
    one-sample prediction at the rows of X (normalised inputs), once with the outputs' shared
    activation pass and once with each output's own pass. The path is chosen by the flag in
    LWPR's scratch (``PC_SHARED``, internal: set here only to time the other path)."""
    bufs = model.lwpr.buffers
    ibuf, scr = bufs.ibuf, bufs.scr
    tag = K._prediction_cache(scr[0], model.lwpr.n_in, int(ibuf[0, K.I_CAP]))[1]
    best = {1.0: np.inf, 2.0: np.inf}
    Y = {f: np.empty((len(X), 2)) for f in best}
    for _ in range(rounds):
        for flag in best:
            tag[K.PC_SHARED] = 0.0 if flag == 1.0 else 2.0
            t0 = time.perf_counter()
            _predict_each(bufs.predict1, X, Y[flag])
            best[flag] = min(best[flag], time.perf_counter() - t0)
            assert tag[K.PC_SHARED] == flag, "the outputs' geometry is not shared"
    assert np.array_equal(Y[1.0], Y[2.0], equal_nan=True)  # the same predictions, bit for bit
    us = {f: 1e6 * b / len(X) for f, b in best.items()}
    return us[2.0] / us[1.0], us[1.0], us[2.0]


def _reproduce_timing(src: Path, out: Path, config: str | None) -> dict:
    """``timing`` of results.json from `motorlearn reproduce` run on the package in ``src`` (a
    ``src/`` folder) in a fresh process (the default configuration, or ``config``)."""
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, "-m", "motorlearn.cli", "reproduce", "--quiet", "--out", str(out)]
    if config is not None:
        cmd += ["--config", str(Path(config).resolve())]
    subprocess.run(cmd, env=env, cwd=out.parent, check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "results.json").read_text())["timing"]


def against(other: Path, rounds: int, config: str | None = None) -> None:
    """This tree's `motorlearn reproduce` alternated with the one of the checkout ``other``,
    ``rounds`` times after a warm-up run of each (the JIT caches), and the paired ratios."""
    here = Path(__file__).resolve().parents[1] / "src"
    there = other.resolve() / "src"
    if not (there / "motorlearn" / "cli.py").is_file():
        raise SystemExit(f"--against: {other} holds no src/motorlearn/cli.py")
    rtf = {"this": [], "other": []}
    wall = {"this": [], "other": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(rounds + 1):
            for name, src in (("other", there), ("this", here)):
                t = _reproduce_timing(src, Path(tmp) / f"{name}-{i}", config)
                if i == 0:
                    continue  # warm-up
                rtf[name].append(t["real_time_factor"]["learning"])
                wall[name].append(t["wall_s"])
            if i:
                print(f"round {i}: learning {rtf['other'][-1]:.0f}x ({other}) and "
                      f"{rtf['this'][-1]:.0f}x (this tree), protocol {wall['other'][-1]:.2f} s "
                      f"and {wall['this'][-1]:.2f} s", flush=True)
    r = np.array(rtf["this"]) / np.array(rtf["other"])
    w = np.array(wall["other"]) / np.array(wall["this"])
    print(f"load average (1 min): {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for name in ("other", "this"):
        v = np.array(rtf[name])
        print(f"learning real-time factor, {name}: {v.min():.0f}-{v.max():.0f}x, median "
              f"{np.median(v):.0f}x")
    print(f"paired ratio this / other over {rounds} rounds: learning {r.min():.2f}-{r.max():.2f}x, "
          f"median {np.median(r):.2f}x; protocol wall other / this {w.min():.2f}-{w.max():.2f}x, "
          f"median {np.median(w):.2f}x")


def claims_table(cfg, seeds: list[int], workers: int | None = None) -> None:
    """The reproduction's claims measured at each seed, as a markdown table, with the number of
    seeds at which each claim holds and the RF count against the paper's 80; the seeds run as
    jobs on the sweep engine (a local Dask cluster of ``workers`` processes, default one per
    core)."""
    from motorlearn.sweep import TaskError, dask_client, run_unordered
    from motorlearn.sweep.jobs import execute

    cols = None
    rows = {}
    with dask_client(workers) as client:
        items = [("reproduce", cfg.with_seed(seed)) for seed in seeds]
        for i, out in run_unordered(client, execute, items, name="reproduce-seed"):
            if isinstance(out, TaskError) or out.status != "ok":
                raise SystemExit(f"seed {seeds[i]} failed: {getattr(out, 'error', out)}")
            claims = out.results["claims"]
            cols = list(claims)
            rows[i] = (seeds[i], claims, out.results["n_rfs"], out.wall_s)
            print(f"seed {seeds[i]} done in {out.wall_s:.1f} s", flush=True)
    rows = [rows[i] for i in sorted(rows)]
    print()
    print("| seed | " + " | ".join(cols) + " | RFs (× paper's 80) | wall [s] |")
    print("|---" * (len(cols) + 3) + "|")
    for seed, claims, n_rfs, wall in rows:
        cells = []
        for k in cols:
            v = float(claims[k]["value"])
            mark = "" if claims[k]["ok"] else " ✗"
            cells.append(f"{v:.3g}" + mark)
        print(f"| {seed} | " + " | ".join(cells) + f" | {max(n_rfs)} (×{max(n_rfs) / 80:.1f}) "
              f"| {wall:.1f} |")
    held = " | ".join(str(sum(r[1][k]["ok"] for r in rows)) for k in cols)
    print(f"| holds at | {held} | | |")
    n_ok = sum(all(c["ok"] for c in r[1].values()) for r in rows)
    print(f"\nseeds with every claim holding: {n_ok}/{len(rows)}")


def spread(cfg, runs: int) -> None:
    """The protocol ``runs`` times (warm JIT cache, evaluations on their thread as
    `motorlearn reproduce` runs them): its learning real-time factor and wall time per run, and
    their range and median."""
    rtf, wall = [], []
    for i in range(runs):
        res = run_sequential_protocol(cfg, LWPRInverseModel.from_config, progress=False,
                                      threads=EVALUATION_THREADS)
        rtf.append(res.timing.real_time_factor["learning"])
        wall.append(res.timing.wall_s)
        print(f"run {i + 1}: learning {rtf[-1]:.0f}x real time, protocol {wall[-1]:.2f} s",
              flush=True)
    r = np.array(rtf)
    print(f"load average (1 min): {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"learning real-time factor over {runs} runs: {r.min():.0f}-{r.max():.0f}x, median "
          f"{np.median(r):.0f}x, {int(np.sum(r >= 200.0))} of {runs} at or above 200x; protocol "
          f"wall {min(wall):.2f}-{max(wall):.2f} s, median {np.median(wall):.2f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seeds", default=None,
                    help="comma-separated seeds: print the claims table at each seed instead")
    ap.add_argument("--workers", type=int, default=None,
                    help="with --seeds: worker processes (default: one per core)")
    ap.add_argument("--spread", type=int, default=None, metavar="N",
                    help="run the protocol N times and print the spread of its learning "
                    "real-time factor instead")
    ap.add_argument("--against", default=None, metavar="DIR",
                    help="a checkout of another commit: alternate its `motorlearn reproduce` "
                    "with this tree's and print the paired ratios instead")
    ap.add_argument("--rounds", type=int, default=14, metavar="N",
                    help="with --against: rounds of the two runs (default 14)")
    args = ap.parse_args()
    if args.spread is not None and args.spread < 1:
        ap.error(f"--spread must be a positive number of runs, got {args.spread}")
    if args.rounds < 1:
        ap.error(f"--rounds must be a positive number of rounds, got {args.rounds}")
    if args.against is not None:
        against(Path(args.against), args.rounds, args.config)
        return
    cfg = load_config(args.config)
    if args.seeds:
        claims_table(cfg, [int(s) for s in args.seeds.split(",")], args.workers)
        return

    # warm the JIT cache with a tiny protocol
    import dataclasses

    tiny = dataclasses.replace(
        cfg,
        objects=dataclasses.replace(cfg.objects, train_duration=0.5, eval_duration=0.5,
                                    n_epochs=1, figure_window=(0.0, 0.4)),
        force_field=dataclasses.replace(cfg.force_field, n_epochs=1),
    )
    run_sequential_protocol(tiny, LWPRInverseModel.from_config, progress=False)
    if args.spread is not None:
        spread(cfg, args.spread)
        return

    t0 = time.perf_counter()
    serial = run_sequential_protocol(cfg, LWPRInverseModel.from_config, progress=False,
                                     threads=0)
    in_order = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = run_sequential_protocol(cfg, LWPRInverseModel.from_config, progress=False,
                                  threads=EVALUATION_THREADS)
    protocol = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_reproduction(cfg, tmp, progress=False)
        full = time.perf_counter() - t0

    # loop real-time factors on one movement with a model trained on object 3
    st = build_setup(cfg)
    plant = make_plant(cfg, st.arm, st.objects[2])
    tr = st.train[2]
    sim_s = len(tr) * cfg.simulation.dt
    ctrl = st.base.scaled(cfg.controller.object_gain_scale[2])
    model = LWPRInverseModel.from_config(cfg)
    model.start_session(run_movement(plant, tr, ctrl).x)
    fel = FeedbackErrorLearning(model, update_period=cfg.fel.update_period)
    run_movement(plant, tr, ctrl, model, learn=True, fel=fel)

    def learning(compiled: bool):
        def f():
            m = copy.deepcopy(model)
            run_movement(plant, tr, ctrl, m, learn=True,
                         fel=FeedbackErrorLearning(m, update_period=cfg.fel.update_period),
                         compiled_ok=compiled)
        return f

    rows = [
        ("PD alone (Python loop)", _rtf(lambda: run_movement(plant, tr, ctrl), sim_s, args.repeats)),
        ("PD + LWPR, no learning, compiled",
         _rtf(lambda: run_movement(plant, tr, ctrl, model, compiled_ok=True), sim_s, args.repeats)),
        ("PD + LWPR, no learning, Python loop",
         _rtf(lambda: run_movement(plant, tr, ctrl, model, compiled_ok=False), sim_s, args.repeats)),
        ("PD + LWPR learning (FEL), compiled", _rtf(learning(True), sim_s, args.repeats)),
        ("PD + LWPR learning (FEL), Python loop", _rtf(learning(False), sim_s, args.repeats)),
    ]
    base = rows[0][1]
    X = model.normalise_inputs(run_movement(plant, tr, ctrl, model).x)
    shared = [(int(m.lwpr.n_rfs[0]), *shared_pass_speedup(m, X)) for m in (model, res.model)]
    print(f"load average (1 min): {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"protocol as `motorlearn reproduce` runs it (evaluation threads: "
          f"{EVALUATION_THREADS}; warm JIT cache): {protocol:.1f} s wall (target <= 10 s); its "
          f"learning real-time factor {res.timing.real_time_factor['learning']:.0f}x "
          f"(target >= 200x)")
    print(f"protocol with every movement in order in one thread: {in_order:.1f} s wall; "
          f"learning {serial.timing.real_time_factor['learning']:.0f}x")
    print(f"full reproduction with its figures and report: {full:.1f} s wall (target <= 15 s)")
    print(f"RFs at the end: {res.n_rfs}; movement for the loop benchmark: {sim_s:.0f} s, "
          f"object 3, {int(model.lwpr.n_rfs[0])} RFs per output")
    print()
    print(f"| {'loop':40s} | {'x real time':>11s} | {'ratio to PD alone':>17s} |")
    print(f"|{'-' * 42}|{'-' * 13}|{'-' * 19}|")
    for name, r in rows:
        print(f"| {name:40s} | {r:11.1f} | {r / base:17.3f} |")
    print()
    for k, gain, us_shared, us_alone in shared:
        print(f"one-sample prediction, {k} RFs per output: {us_shared:.2f} µs with one activation "
              f"pass for both outputs, {us_alone:.2f} µs with each output's own pass ({gain:.2f}x; "
              f"the same predictions)")


if __name__ == "__main__":
    main()
