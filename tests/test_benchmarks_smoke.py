"""The benchmark scripts run (--quick) and print their tables: keeps them from rotting."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.mark.parametrize(
    ("script", "headers"),
    [
        ("lwpr_bench.py", ["operation", "µs/sample", "numpy act.", "Start-up", "memory:"]),
        ("lwpr_cross.py", ["nMSE med", "mean predictor", "kNN", "(c) cross in 25-D"]),
    ],
)
def test_benchmark_quick_runs(script, headers, tmp_path):
    out_json = tmp_path / "out.json"
    proc = subprocess.run(
        [sys.executable, str(BENCH / script), "--quick", "--json", str(out_json)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    for h in headers:
        assert h in proc.stdout, f"{h!r} missing from {script} output:\n{proc.stdout}"
    assert out_json.stat().st_size > 0
    # the JSON is written atomically: nothing but the file itself is left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


SHORT = Path(__file__).resolve().parent / "data" / "short.toml"


@pytest.mark.parametrize(
    ("args", "headers"),
    [
        (["reproduce_bench.py", "--config", str(SHORT), "--repeats", "1"],
         ["x real time", "PD + LWPR learning (FEL), compiled", "ratio to PD alone",
          "with one activation pass for both outputs", "the same predictions)"]),
        (["reproduce_bench.py", "--config", str(SHORT), "--spread", "2"],
         ["run 2: learning", "learning real-time factor over 2 runs", "of 2 at or above 200x"]),
        pytest.param(["reproduce_bench.py", "--config", str(SHORT), "--against",
                      str(BENCH.parent), "--rounds", "1"],
                     ["round 1: learning", "(this tree)", "paired ratio this / other over 1 rounds"],
                     marks=pytest.mark.slow),  # (four reproductions in fresh processes)
        (["compare_bench.py"], ["architecture", "hmm_mosaic3", "learn / PD alone"]),
    ],
)
def test_simulation_benchmarks_run(args, headers, tmp_path):
    proc = subprocess.run([sys.executable, str(BENCH / args[0]), *args[1:]], capture_output=True,
                          text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for h in headers:
        assert h in proc.stdout, f"{h!r} missing from {args[0]} output:\n{proc.stdout}"


def test_reference_comparison_runs_or_says_the_binding_is_missing(tmp_path):
    """lwpr_vs_reference.py --quick prints its table when the reference C library's binding is
    built, says so and exits 0 when it is not (it is a baseline, never a dependency)."""
    out_json = tmp_path / "out.json"
    proc = subprocess.run(
        [sys.executable, str(BENCH / "lwpr_vs_reference.py"), "--quick", "--json", str(out_json)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    if "reference binding not found" not in proc.stdout:
        for h in ("C library µs", "C / this", "cross2 | update()", "smooth8 | predict batch"):
            assert h in proc.stdout, f"{h!r} missing:\n{proc.stdout}"
    assert out_json.stat().st_size > 0
    missing = subprocess.run(
        [sys.executable, str(BENCH / "lwpr_vs_reference.py"), "--binding", str(tmp_path / "none")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert missing.returncode == 0, missing.stderr[-3000:]
    assert missing.stdout.startswith("reference binding not found: no folder "), missing.stdout
