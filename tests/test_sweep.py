"""`motorlearn sweep` on a real Dask LocalCluster of 2 worker processes: a 2 × 3 grid × 3 seeds
of a very short reproduction. A killed worker, an interrupted client (SIGKILL, then Ctrl-C)
and a failing job each still give one row per job with the values of an undisturbed run; a
bad grid is refused before anything runs; a sweep row equals `motorlearn reproduce`."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from motorlearn.cli import main
from motorlearn.experiments.config import config_from_dict, load_config
from motorlearn.interrupts import catching_interrupts
from motorlearn.sweep import build_spec, dask_client, expand, run_sweep
from motorlearn.sweep.jobs import ReproduceKind, execute
from motorlearn.sweep.spec import parse_seeds, parse_set, parse_values
from motorlearn.sweep.stats import bootstrap_ci, wilson_interval
from motorlearn.sweep.table import flatten
from test_interrupts import press_ctrl_c

ROOT = Path(__file__).resolve().parents[1]
TINY = Path(__file__).parent / "data" / "sweep_tiny.toml"
SETS = ["fel.update_period=10,12", "lwpr.h=0.3,0.5,0.8"]
SEEDS = "0:3"
N_JOBS = 18
# columns that legitimately differ between two runs of the same jobs
VARYING = ("wall_s", "worker", "timing.")


def _spec():
    return build_spec(TINY, seeds=SEEDS, sets=SETS)


def _table(out: Path) -> list[dict]:
    return pq.read_table(out / "results.parquet").to_pylist()


def _stable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith(VARYING)} for r in rows]


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 single-threaded worker processes on 127.0.0.1 (one job run in this
    process first, as a check that the tiny configuration runs)."""
    assert execute("reproduce", load_config(TINY)).status == "ok"
    with dask_client(2) as client:
        yield client.scheduler.address


@pytest.fixture(scope="module")
def reference(cluster, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_reference")
    run = run_sweep(_spec(), out, scheduler=cluster, progress=False)
    assert (run.n_jobs, run.n_ok, run.n_failed) == (N_JOBS, N_JOBS, 0)
    return out, _table(out)


def test_table_has_one_row_per_job_and_the_named_columns(reference):
    out, rows = reference
    assert len(rows) == N_JOBS
    assert [(r["fel.update_period"], r["lwpr.h"], r["seed"]) for r in rows] == [
        (p, w, s) for p in (10, 12) for w in (0.3, 0.5, 0.8) for s in (0, 1, 2)]
    assert len({r["config_hash"] for r in rows}) == N_JOBS
    names = list(rows[0])
    assert names[:3] == ["seed", "fel.update_period", "lwpr.h"]
    for col in ("config_hash", "code_version", "status", "error", "wall_s", "worker",
                "table3.object1.pd_im", "table3.force_field.pd_im", "claims.object1_pd_im_ratio.ok",
                "n_rfs.0", "config.fel.update_period"):
        assert col in names, col
    for r in rows:
        assert r["status"] == "ok" and r["error"] is None and r["wall_s"] > 0
        assert r["worker"].startswith("tcp://127.0.0.1:")
        # the grid reached the job: its own configuration holds the swept values
        assert r["config.fel.update_period"] == r["fel.update_period"]
        assert r["config.lwpr.h"] == r["lwpr.h"] and r["config.seed"] == r["seed"]
    # different seeds, different results; the grid changes results at every seed
    for i in range(0, N_JOBS, 3):
        assert len({r["table3.object1.pd_im"] for r in rows[i:i + 3]}) == 3
    for seed in (0, 1, 2):
        assert len({r["table3.object1.pd_im"] for r in rows if r["seed"] == seed}) > 1
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["points"]) == 6
    p0 = summary["points"][0]
    vals = [r["table3.object1.pd_im"] for r in rows[:3]]
    d = p0["metrics"]["table3.object1.pd_im"]
    assert d["n"] == 3 and d["mean"] == pytest.approx(sum(vals) / 3)
    assert d["median"] == sorted(vals)[1] and min(vals) <= d["ci95"][0] <= d["ci95"][1] <= max(vals)
    held = sum(r["claims.object1_pd_im_ratio.ok"] for r in rows[:3])
    c = p0["claims"]["object1_pd_im_ratio"]
    assert (c["held"], c["n"]) == (held, 3)
    assert c["wilson95"] == pytest.approx(list(wilson_interval(held, 3)))
    md = (out / "summary.md").read_text()
    assert "table3.object1.pd_im" in md and "fel.update_period=10, lwpr.h=0.3" in md
    for name in ("fig_fel.update_period.png", "fig_lwpr.h.png"):
        assert (out / name).stat().st_size > 10_000


def test_a_sweep_row_equals_motorlearn_reproduce_bit_for_bit(reference, tmp_path):
    from motorlearn.experiments.reproduce import config_toml

    _, rows = reference
    row = rows[13]  # fel.update_period = 12, lwpr.h = 0.5, seed 1
    job = expand(_spec())[13]
    assert (row["seed"], row["config_hash"]) == (job.seed, job.config_hash)
    cfg_file = tmp_path / "job.toml"
    cfg_file.write_text(config_toml(job.config))
    assert main(["reproduce", "--config", str(cfg_file), "--out", str(tmp_path / "r"),
                 "--quiet"]) == 0
    flat = flatten(json.loads((tmp_path / "r" / "results.json").read_text()))
    metrics = {k: v for k, v in flat.items() if not k.startswith(("timing.", "versions."))}
    assert len(metrics) > 100
    for k, v in metrics.items():
        assert row[k] == v, k  # bit for bit: no tolerance
        assert type(row[k]) is type(v) or isinstance(v, int), k


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_gives_the_same_complete_table(cluster, reference, tmp_path):
    killed = []

    def kill_once(job, row, client):
        if killed:
            return
        # the worker that just finished a job has started its next one: kill it mid-job
        pids = client.run(os.getpid)
        victim = row["worker"]
        time.sleep(0.05)
        assert client.processing().get(victim), "the worker has a job to lose"
        os.kill(pids[victim], signal.SIGKILL)
        killed.append(victim)

    run = run_sweep(_spec(), tmp_path, scheduler=cluster, progress=False, on_row=kill_once,
                    figures=False)
    assert killed
    rows = _table(tmp_path)
    assert (run.n_jobs, run.n_ok, len(rows)) == (N_JOBS, N_JOBS, N_JOBS)
    assert _stable(rows) == _stable(reference[1])


def test_a_ctrl_c_stops_the_sweep_with_the_finished_rows_kept(cluster, tmp_path):
    """The interrupt arrives after the first finished job: the handler only remembers it, and
    the sweep stops while the next jobs run (KeyboardInterrupt) with the finished rows kept,
    instead of running on."""
    pressed = []

    def interrupt_once(job, row, client):
        if not pressed:
            press_ctrl_c()  # no exception reaches the sweep here...
            pressed.append(job.index)

    with catching_interrupts(), pytest.raises(KeyboardInterrupt):
        run_sweep(_spec(), tmp_path, scheduler=cluster, progress=False, on_row=interrupt_once,
                  figures=False)
    assert pressed  # ...but it stopped the sweep
    assert 1 <= len(_table(tmp_path)) < N_JOBS


def _subprocess_sweep(out: Path, *extra: str) -> subprocess.Popen:
    """`motorlearn sweep` in its own session (process group), as from a terminal."""
    args = [sys.executable, "-m", "motorlearn.cli", "sweep", "--config", str(TINY),
            "--seeds", SEEDS, *(x for s in SETS for x in ("--set", s)), "--out", str(out),
            "--quiet", *extra]
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def _rows_when(out: Path, proc: subprocess.Popen, at_least: int, timeout: float = 60.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if (out / "results.parquet").exists():
            n = pq.read_metadata(out / "results.parquet").num_rows
            if n >= at_least:
                return n
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("no rows appeared")


@pytest.mark.slow
def test_an_interrupted_sweep_resumed_gives_the_same_table(cluster, reference, tmp_path):
    # the client of an existing cluster killed outright
    proc = _subprocess_sweep(tmp_path, "--scheduler", cluster)
    _rows_when(tmp_path, proc, 3)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    first = _table(tmp_path)
    assert 3 <= len(first) < N_JOBS
    # Ctrl-C on the resumed sweep, running its own local cluster: the terminal's SIGINT
    # reaches the whole process group (the workers too); exit 130, one line, rows kept
    proc = _subprocess_sweep(tmp_path, "--workers", "2", "--resume")
    _rows_when(tmp_path, proc, len(first) + 2)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err and err.count("\n") == 1, err
    second = _table(tmp_path)
    assert len(first) < len(second) < N_JOBS
    # resumed to the end: the same table as an uninterrupted sweep, one row per job
    run = run_sweep(_spec(), tmp_path, scheduler=cluster, resume=True, progress=False,
                    figures=False)
    assert run.n_skipped == len(second) and run.n_run == N_JOBS - len(second)
    rows = _table(tmp_path)
    assert len(rows) == N_JOBS
    assert _stable(rows) == _stable(reference[1])
    # the jobs finished before the interruptions were skipped, not run again
    kept = {r["config_hash"]: r["wall_s"] for r in second}
    assert all(r["wall_s"] == kept[r["config_hash"]] for r in rows if r["config_hash"] in kept)


def test_a_failing_job_is_recorded_as_failed_and_the_sweep_goes_on(cluster, tmp_path, capsys,
                                                                   monkeypatch):
    # B_c = 10^4 N·s/m drives the arm under PD alone out of the finite numbers; the sweep
    # refuses it as infeasible before running (the next tests), so the check is switched off
    # here to reach the workers with a job that raises
    monkeypatch.setattr(ReproduceKind, "check", lambda self, config, force=False: None)
    code = main(["sweep", "--config", str(TINY), "--seeds", "0:2", "--set",
                 "force_field.B_c=40.0,1e4", "--out", str(tmp_path), "--scheduler", cluster,
                 "--quiet"])
    assert code == 1
    rows = _table(tmp_path)
    assert [(r["force_field.B_c"], r["seed"], r["status"]) for r in rows] == [
        (40.0, 0, "ok"), (40.0, 1, "ok"), (1e4, 0, "failed"), (1e4, 1, "failed")]
    for r in rows[2:]:
        assert r["error"] and "\n" not in r["error"]
        assert r["table3.object1.pd_im"] is None
    assert all(r["error"] is None and math.isfinite(r["table3.object1.pd_im"]) for r in rows[:2])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [p["n_failed"] for p in summary["points"]] == [0, 2]
    assert "Failed jobs" in (tmp_path / "summary.md").read_text()


def _reproduce_refusal(tmp_path: Path, capsys, B_c: float) -> str:
    """What ``motorlearn reproduce`` prints when it refuses the tiny configuration with B_c."""
    cfg = tmp_path / f"B_c_{B_c:g}.toml"
    cfg.write_text(TINY.read_text().replace("[force_field]\n", f"[force_field]\nB_c = {B_c!r}\n"))
    capsys.readouterr()
    assert main(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("motorlearn reproduce: error: force_field.B_c") and err.count("\n") == 1
    return err.removeprefix("motorlearn reproduce: error: ").strip()


def test_an_infeasible_point_is_refused_unrun_and_the_others_run(cluster, tmp_path, capsys):
    # B_c = 10^4 N·s/m: the sampled PD loop is unstable, motorlearn reproduce refuses it
    reason = _reproduce_refusal(tmp_path, capsys, 1e4)
    out = tmp_path / "sweep"
    spec = build_spec(TINY, seeds="0:2", sets=["force_field.B_c=40.0,1e4"])
    ran = []
    run = run_sweep(spec, out, scheduler=cluster, progress=False, figures=False,
                    on_row=lambda job, row, client: ran.append(job.label()))
    assert sorted(ran) == ["force_field.B_c=40.0, seed=0", "force_field.B_c=40.0, seed=1"]
    assert (run.n_jobs, run.n_run, run.n_ok, run.n_failed, run.n_refused) == (4, 2, 2, 0, 2)
    rows = _table(out)
    assert [(r["force_field.B_c"], r["seed"], r["status"]) for r in rows] == [
        (40.0, 0, "ok"), (40.0, 1, "ok"), (1e4, 0, "refused"), (1e4, 1, "refused")]
    for r in rows[2:]:
        assert r["error"] == reason  # the very line reproduce prints
        assert r["worker"] == "" and math.isnan(r["wall_s"]) and r["table3.object1.pd_im"] is None
        assert r["config_hash"] == next(j.config_hash for j in expand(spec)
                                        if j.seed == r["seed"] and dict(j.point)["force_field.B_c"] == 1e4)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["meta"]["n_refused"] == 2 and summary["meta"]["n_failed"] == 0
    assert [(p["n_ok"], p["n_failed"], p["n_refused"]) for p in summary["points"]] == [
        (2, 0, 0), (0, 0, 2)]
    md = (out / "summary.md").read_text()
    assert "## Refused grid points" in md and reason in md and "Failed jobs" not in md

    # --resume re-checks the refused jobs: still refused, with the same reason; nothing runs
    # (no cluster is started: no job is left to run); the command exits 1
    capsys.readouterr()
    code = main(["sweep", "--config", str(TINY), "--seeds", "0:2", "--set",
                 "force_field.B_c=40.0,1e4", "--out", str(out), "--resume"])
    assert code == 1
    printed = capsys.readouterr()
    assert "(2 already done, 0 run): 2 ok, 0 failed, 2 refused" in printed.out
    assert printed.err.count("refused (not run): force_field.B_c=10000.0, seed=") == 2
    assert _stable(_table(out)) == _stable(rows)


def test_a_sweep_whose_every_job_is_infeasible_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    # no --scheduler: a cluster would be started only if a job were left to run
    code = main(["sweep", "--config", str(TINY), "--seeds", "0:2", "--set",
                 "force_field.B_c=3e3,1e4", "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "every job of the sweep is infeasible" in err
    assert "force_field.B_c=3000.0, seed=0: force_field.B_c: the PD loop diverges" in err
    assert list(out.iterdir()) == []
    assert [p.name for p in tmp_path.iterdir()] == ["o"]  # not even a lock file beside it


@pytest.mark.parametrize(("argv", "named"), [
    (["--set", "fel.update_perod=10,12"], "fel.update_perod"),
    (["--set", "fel.update_period=10,0"], "fel.update_period"),
    (["--set", "lwpr.w_gen=0.1,high"], "lwpr.w_gen"),
    (["--set", "nosuchsection.key=1"], "nosuchsection"),
    (["--set", "seed=1,2"], "seed"),
    (["--set", "fel.update_period=10,10"], "fel.update_period"),
    (["--seeds", "5:5"], "--seeds"),
    (["--seeds", "a:b"], "--seeds"),
])
def test_a_bad_sweep_is_refused_naming_the_key_before_any_job(argv, named, tmp_path, capsys):
    out = tmp_path / "o"
    args = ["sweep", "--config", str(TINY), "--seeds", "0:2", "--out", str(out), *argv]
    if argv[0] == "--seeds":
        args = ["sweep", "--config", str(TINY), "--out", str(out), *argv]
    if argv[0] == "--job":
        args = ["sweep", "--seeds", "0:2", "--out", str(out), *argv]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert named in err and err.count("\n") == 1, err
    assert not out.exists()  # refused before anything ran or was written


def test_a_second_sweep_into_the_same_folder_needs_resume(reference, capsys):
    out, _ = reference
    before = (out / "results.parquet").stat().st_mtime_ns
    assert main(["sweep", "--config", str(TINY), "--seeds", SEEDS, "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    # a resume that would drop finished rows of another sweep is refused too
    assert main(["sweep", "--config", str(TINY), "--seeds", "0:2", "--out", str(out),
                 "--resume"]) == 2
    assert "not in this sweep" in capsys.readouterr().err
    assert (out / "results.parquet").stat().st_mtime_ns == before


def test_a_finished_sweep_resumed_runs_nothing(reference, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference[0], out)
    # no scheduler given: a cluster would be started only if a job were left to run
    run = run_sweep(_spec(), out, resume=True, progress=False, figures=False)
    assert (run.n_skipped, run.n_run) == (N_JOBS, 0)
    assert _table(out) == reference[1]


# ----------------------------------------------------------------------------- pure parts


def test_seeds_are_half_open_and_values_are_toml_literals():
    assert parse_seeds("3:6") == (3, 4, 5)
    assert parse_seeds("7,2") == (7, 2)
    assert parse_values("8,10", "k") == (8, 10)
    assert parse_values("[-18, 18],[-10.0,10.0]", "k") == ([-18, 18], [-10.0, 10.0])
    assert parse_values('rk4,"semi_implicit_euler",true,1e-3', "k") == (
        "rk4", "semi_implicit_euler", True, 1e-3)
    axis = parse_set("normalisation.fx+normalisation.fy=[-10,10],[-30,30]")
    assert axis.paths == ("normalisation.fx", "normalisation.fy")
    spec = build_spec(TINY, seeds="0:2", sets=["normalisation.fx+normalisation.fy=[-10,10],[-30,30]"])
    jobs = expand(spec)
    assert len(jobs) == 4
    assert jobs[2].config.normalisation.fx == jobs[2].config.normalisation.fy == (-30.0, 30.0)
    assert jobs[2].config == config_from_dict({**spec.base, "seed": 0,
                                               "normalisation": {**spec.base["normalisation"],
                                                                 "fx": [-30, 30], "fy": [-30, 30]}})


def test_config_hash_is_stable_and_sees_every_key():
    a, b = expand(_spec()), expand(_spec())
    assert [j.config_hash for j in a] == [j.config_hash for j in b]
    c = expand(build_spec(TINY, seeds=SEEDS, sets=[*SETS, "simulation.force_delay=0.001"]))
    assert not {j.config_hash for j in a} & {j.config_hash for j in c}


@pytest.mark.parametrize(("config", "job"), [(TINY, "reproduce"),
                                           (ROOT / "tests/data/compare_tiny.toml", "compare")])
def test_a_points_other_seeds_are_the_jobs_a_full_build_gives(config, job):
    # expand builds a grid point once and replaces the seed: the same configurations and
    # config hashes (which --resume matches) as building every job
    from motorlearn.sweep.jobs import JOB_KINDS
    from motorlearn.sweep.spec import config_hash

    spec = build_spec(config, seeds="3,0,11", job=job)
    jobs = expand(spec)
    assert [j.seed for j in jobs] == [3, 0, 11]
    for j in jobs:
        cfg, canonical = JOB_KINDS[job].build(spec.base, j.seed)
        assert j.config == cfg and j.config_hash == config_hash(job, canonical)


def test_wilson_interval_against_its_formula_and_known_values():
    # 8 of 10: (0.4902, 0.9433); 81 of 263: (0.2553, 0.3662) (Newcombe 1998, method 3)
    lo, hi = wilson_interval(8, 10)
    assert (round(lo, 4), round(hi, 4)) == (0.4902, 0.9433)
    lo, hi = wilson_interval(81, 263)
    assert (round(lo, 4), round(hi, 4)) == (0.2553, 0.3662)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_ci_is_deterministic_and_covers_the_mean():
    import numpy as np

    x = np.random.default_rng(1).normal(3.0, 2.0, 400)
    lo, hi = bootstrap_ci(x)
    assert bootstrap_ci(x) == (lo, hi)
    se = x.std(ddof=1) / math.sqrt(x.size)
    # large n: the percentile interval approaches mean ± 1.96 standard errors
    assert lo == pytest.approx(x.mean() - 1.96 * se, abs=0.1 * se * 1.96)
    assert hi == pytest.approx(x.mean() + 1.96 * se, abs=0.1 * se * 1.96)
    assert all(math.isnan(v) for v in bootstrap_ci([1.0]))


def test_flatten_names_scalars_by_dotted_path():
    flat = flatten({"a": {"b": 1.5, "c": [1, 2], "d": "x", "e": None}, "t": list(range(100)),
                    "s": ["p", "q"]})
    assert flat == {"a.b": 1.5, "a.c.0": 1, "a.c.1": 2, "a.d": "x", "a.e": None}


def test_the_shipped_sweep_files_are_valid():
    files = sorted((ROOT / "configs" / "sweeps").glob("*.toml"))
    assert files
    for f in files:
        spec = build_spec(f)
        assert spec.job == "reproduce" and len(spec.seeds) >= 10
        assert len(expand(spec)) == len(spec.seeds) * math.prod(len(a.values) for a in spec.grid)


def test_chosen_metrics_lead_the_summary_and_a_missing_one_is_named(reference, tmp_path):
    from motorlearn.sweep.run import summarise

    spec = build_spec(TINY, seeds=SEEDS, sets=SETS,
                      metrics=["claims.object1_retention_ratio.value", "table3.objekt1.pd"])
    rows = [{k: v for k, v in r.items() if v is not None} for r in reference[1]]
    summarise(tmp_path, spec, rows, figures=False)
    md = (tmp_path / "summary.md").read_text()
    assert "### `claims.object1_retention_ratio.value`" in md
    assert "### `table3.object1.pd_im`" not in md  # the job's headline replaced
    assert "No job produced `table3.objekt1.pd`" in md


def test_a_sweep_whose_jobs_all_failed_still_has_a_summary(tmp_path):
    from motorlearn.sweep.run import summarise

    spec = build_spec(TINY, seeds="0:2", sets=["force_field.B_c=1e4,2e4"])
    rows = [{"seed": j.seed, "force_field.B_c": dict(j.point)["force_field.B_c"],
             "config_hash": j.config_hash, "status": "failed", "error": "PlantDiverged: x"}
            for j in expand(spec)]
    assert summarise(tmp_path, spec, rows) == []
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [p["n_failed"] for p in summary["points"]] == [2, 2]
    assert "PlantDiverged: x" in (tmp_path / "summary.md").read_text()


def _strip_times(obj):
    if isinstance(obj, dict):
        return {k: _strip_times(v) for k, v in obj.items() if "wall_s" not in k and k != "timing"}
    if isinstance(obj, list):
        return [_strip_times(v) for v in obj]
    return obj


@pytest.mark.slow
def test_compare_runs_on_the_engine_with_the_numbers_of_a_serial_run(tmp_path):
    """`motorlearn compare` with 2 processes runs on the sweep's Dask engine; its runs equal
    the same runs made one after the other in this process."""
    import dataclasses

    from motorlearn.experiments.compare import load_compare_config, run_compare, run_job

    cfg = load_compare_config(Path(__file__).parent / "data" / "compare_tiny.toml")
    cfg = dataclasses.replace(cfg, processes=2)
    res = run_compare(cfg, tmp_path, quiet=True)
    blob = {"cfg": cfg, "first_seed": int(cfg.protocol.seed)}
    serial = [run_job((a, int(cfg.protocol.seed), blob)) for a in cfg.architectures]
    assert len(res["runs"]) == len(serial) == 2
    assert _strip_times(json.loads(json.dumps(res["runs"], default=_jsonable))) == _strip_times(
        json.loads(json.dumps(serial, default=_jsonable)))


def _jsonable(o):
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)
