"""Start-up benchmark: what a new user waits for, from a fresh clone and a fresh venv.

    python benchmarks/startup_bench.py [--tests] [--json FILE] [--keep DIR]

Each run clones this repository's committed HEAD into a temporary folder, makes a new virtual
environment there and measures, printing one table (ratios from this same run):

- **install**: ``pip install -e .`` on the clean clone (the compiled core is built here);
- **a new process**: ``import motorlearn.lwpr``, an LWPR, its first 200 updates and its first
  batch prediction, timed inside a fresh interpreter, and the process's whole wall time;
- **first command against its rerun**: ``motorlearn reproduce``, ``motorlearn compare --seeds
  1``, ``motorlearn phenomena --models lwpr,two_state --paradigms savings`` and ``motorlearn fit``
  on a curve written by the two-state model, each run first after the install and then again;
- **bad configuration**: ``[lwpr] w_prune = 1.5`` refused (exit 2) by ``motorlearn reproduce``;
- with ``--tests``: the README's test command on the clone, in a venv of its own (``pip install
  -e ".[test]"``, then ``python -m pytest``).

Targets: install ≤ 3 min; the new process ≤ 1 s; every first command ≤ 1.5× its rerun; the bad
configuration refused in < 2 s; the tests ≤ 4 min with their install.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

NEW_PROCESS = r"""
import time
t0 = time.perf_counter()
import numpy as np
from motorlearn.lwpr import LWPR
t_import = time.perf_counter()
rng = np.random.default_rng(0)
X = rng.uniform(-1, 1, size=(200, 2))
y = np.sin(3 * X[:, 0]) * np.cos(2 * X[:, 1])
model = LWPR(2, 1, init_D=25.0, init_alpha=250.0, w_gen=0.2)
t_new = time.perf_counter()
for i in range(200):
    model.update(X[i], y[i])
t_upd = time.perf_counter()
model.predict(X)
t_pred = time.perf_counter()
print(t_import - t0, t_new - t_import, t_upd - t_new, t_pred - t_upd, t_pred - t0)
"""

BAD_CONFIG = "[lwpr]\nw_prune = 1.5\n"


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 3600.0
         ) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    return time.perf_counter() - t0, proc


def _check(proc: subprocess.CompletedProcess, what: str, expect: int = 0) -> None:
    if proc.returncode != expect:
        sys.exit(f"startup_bench: {what} exited {proc.returncode} (expected {expect}):\n"
                 f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")


def _curve(path: Path, python: Path, cwd: Path, env: dict[str, str]) -> None:
    """A per-trial curve of the two-state model (Smith et al. 2006's parameters) with noise."""
    code = (
        "import numpy as np\n"
        "from motorlearn.memory import TwoStateModel\n"
        "f = np.r_[np.zeros(30), np.ones(120), np.zeros(60)]\n"
        "a = TwoStateModel(0.92, 0.03, 0.996, 0.004).simulate(f).adaptation\n"
        "a = a + np.random.default_rng(0).normal(0, 0.02, a.shape)\n"
        f"with open({str(path)!r}, 'w') as fh:\n"
        "    fh.write('perturbation,adaptation\\n')\n"
        "    for fi, ai in zip(f, a):\n"
        "        fh.write(f'{fi},{ai}\\n')\n"
    )
    _, proc = _run([str(python), "-c", code], cwd, env)
    _check(proc, "writing the curve")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tests", action="store_true", help="also time the README's test command")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    ap.add_argument("--keep", type=Path, default=None,
                    help="make the clone and venv in this (new) folder and keep them")
    args = ap.parse_args(argv)

    base = Path(tempfile.mkdtemp(prefix="ml-startup-")) if args.keep is None else args.keep
    base.mkdir(parents=True, exist_ok=True)
    clone, venv, work = base / "clone", base / "venv", base / "work"
    work.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    rows: list[tuple[str, float, str]] = []
    figures: dict[str, float] = {}
    try:
        _, proc = _run(["git", "clone", "-q", str(ROOT), str(clone)], base, env)
        _check(proc, "git clone")
        _, proc = _run([sys.executable, "-m", "venv", str(venv)], base, env)
        _check(proc, "venv")
        py, ml = venv / "bin" / "python", venv / "bin" / "motorlearn"
        t, proc = _run([str(py), "-m", "pip", "install", "-q", "-e", "."], clone, env)
        _check(proc, "pip install -e .")
        figures["install_s"] = t
        rows.append(("pip install -e . (clean clone)", t, "<= 180 s"))

        t, proc = _run([str(py), "-c", NEW_PROCESS], work, env)
        _check(proc, "the new process")
        t_imp, t_new, t_upd, t_pred, t_all = (float(v) for v in proc.stdout.split())
        figures.update(new_process_s=t_all, new_process_wall_s=t, import_s=t_imp,
                       updates_s=t_upd, predict_s=t_pred)
        rows.append(("import motorlearn.lwpr", t_imp, ""))
        rows.append(("LWPR(...) + 200 updates", t_new + t_upd, ""))
        rows.append(("first batch prediction", t_pred, ""))
        rows.append(("  all of it, in the process", t_all, "<= 1 s"))
        rows.append(("  the process's wall time", t, ""))

        _curve(work / "curve.csv", py, work, env)
        commands = {
            "reproduce": ["reproduce", "--quiet"],
            "compare --seeds 1": ["compare", "--seeds", "1", "--quiet"],
            "phenomena lwpr,two_state savings": ["phenomena", "--models", "lwpr,two_state",
                                                 "--paradigms", "savings", "--quiet"],
            "fit two_state": ["fit", "--model", "two_state", "--data", "curve.csv"],
        }
        for i, (name, sub) in enumerate(commands.items()):
            times = []
            for k in range(2):
                out = ["--out", str(work / f"{sub[0]}{i}-{k}" if sub[0] != "fit"
                                    else work / f"fit{k}.json")]
                t, proc = _run([str(ml), *sub, *out], work, env)
                _check(proc, f"motorlearn {name}")
                times.append(t)
            key = sub[0]
            figures[f"{key}_first_s"], figures[f"{key}_rerun_s"] = times
            figures[f"{key}_ratio"] = times[0] / times[1]
            rows.append((f"motorlearn {name}: first", times[0], ""))
            rows.append((f"  rerun (ratio first/rerun {times[0] / times[1]:.2f})", times[1],
                         "<= 1.5x"))

        (work / "bad.toml").write_text(BAD_CONFIG)
        t, proc = _run([str(ml), "reproduce", "--config", "bad.toml", "--out",
                        str(work / "bad")], work, env)
        _check(proc, "the bad configuration", expect=2)
        figures["bad_config_s"] = t
        rows.append((f"bad config refused ({proc.stderr.strip()[:40]}...)", t, "< 2 s"))

        if args.tests:  # the README's test command: its own fresh venv on the clean clone
            tests_venv = base / "venv-tests"
            t_venv, proc = _run([sys.executable, "-m", "venv", str(tests_venv)], base, env)
            _check(proc, "venv")
            tpy = tests_venv / "bin" / "python"
            t_inst, proc = _run([str(tpy), "-m", "pip", "install", "-q", "-e", ".[test]"],
                                clone, env)
            _check(proc, 'pip install -e ".[test]"')
            t_inst += t_venv
            t_test, proc = _run([str(tpy), "-m", "pytest", "-q", "-p", "no:cacheprovider"],
                                clone, env)
            _check(proc, "pytest")
            figures.update(tests_install_s=t_inst, tests_s=t_test)
            rows.append(('venv + pip install -e ".[test]"', t_inst, ""))
            rows.append(("python -m pytest (default run)", t_test, ""))
            rows.append(("  the two together", t_inst + t_test, "<= 240 s"))
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)

    width = max(len(r[0]) for r in rows)
    print(f"{'what':<{width}}  {'seconds':>9}  target")
    for name, t, target in rows:
        print(f"{name:<{width}}  {t:9.2f}  {target}")
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
