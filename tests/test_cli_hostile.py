"""The newer commands against hostile input, each case run as a user runs it: a subprocess.

fit and every --out:
- ``--out`` of ``fit`` (a file) and of ``run`` and ``phenomena`` (a folder) pointing at a copy of
  a device node (made with ``mknod`` in a temporary folder, never the machine's own /dev), a FIFO,
  or a symbolic link to one: exit 2 with one line naming ``--out``, the path and what it is, and
  the node is still what it was. A link to a regular file has its target replaced, the link kept.
- ``fit --fix NAME=VALUE`` holds the parameter (the result changes, the parameter is reported
  as fixed); a parameter both in ``--params`` and ``--fix`` is refused.
- ``fit`` refuses degenerate or malformed data with one line naming the problem, and flags
  parameters that end at a bound or that no start of the search moved.
- The JSON files are strict (no NaN or Infinity tokens; a top-level ``nulls`` note instead).
- SIGTERM stops a run like Ctrl-C: exit 143, one line, the earlier run intact, no staging folder.

run and phenomena: breaks that act on the models with a notion of time, divergence as a
failure, sizes bounded before anything runs, bad input refused in one line (exit 2), and eq.
3.5's metric set per block; on tiny paradigms written to ``tmp_path``.

sweep: sizes bounded before anything is built, a scheduler that is not Dask refused within a
bounded time, a foreign or run folder refused untouched, the folder locked while a sweep
writes it, a killed sweep's temporary files removed, bad files and a repeated --set refused
with one line. The servers posing as schedulers run in this process on 127.0.0.1, in threads.
"""

from __future__ import annotations

import http.server
import json
import math
import os
import signal
import socket
import socketserver
import stat
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from motorlearn.errors import ConfigError
from motorlearn.experiments.rundir import FolderLock
from motorlearn.parallel import check_scheduler, default_workers, local_workers

# ============================== fit and --out
DATA = Path(__file__).parent / "data"
SHORT = DATA / "short.toml"


def cli(*args: object, timeout: float = 600, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``motorlearn ARGS`` in a subprocess (text output captured)."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "motorlearn.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env)


def strict_loads(text: str) -> object:
    """json.loads that refuses the NaN, Infinity and -Infinity tokens."""

    def refuse(token: str) -> object:
        raise ValueError(f"not strict JSON: the token {token}")

    return json.loads(text, parse_constant=refuse)


def one_line(err: str) -> str:
    assert err.count("\n") == 1 and err.endswith("\n"), err
    return err.strip()


# ----------------------------------------------------------------------------- nodes
def _device(path: Path, minor: int) -> Path:
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except PermissionError:
        pytest.skip("mknod needs root (CAP_MKNOD)")
    return path


def make_node(tmp_path: Path, kind: str) -> tuple[Path, Path]:
    """(the path to pass as --out, the node that must survive)."""
    if kind == "null device copy":
        node = _device(tmp_path / "null", 3)
        return node, node
    if kind == "full device copy":
        node = _device(tmp_path / "full", 7)
        return node, node
    if kind == "FIFO":
        node = tmp_path / "fifo"
        os.mkfifo(node)
        return node, node
    if kind == "link to a device copy":
        node = _device(tmp_path / "null", 3)
        link = tmp_path / "link"
        link.symlink_to(node)
        return link, node
    raise AssertionError(kind)


def assert_still(node: Path, kind: str) -> None:
    """The node is still a character device (or a FIFO), not a file written in its place."""
    mode = os.stat(node).st_mode
    assert stat.S_ISFIFO(mode) if kind == "FIFO" else stat.S_ISCHR(mode), oct(mode)


def fingerprint(path: Path) -> tuple[int, int, int, bool]:
    st = os.lstat(path)
    return st.st_mode, st.st_ino, st.st_rdev, path.is_symlink()


NODES = ["null device copy", "full device copy", "FIFO", "link to a device copy"]
KIND_WORD = {"null device copy": "a device", "full device copy": "a device", "FIFO": "a FIFO",
             "link to a device copy": "a device"}


# ----------------------------------------------------------------------------- curves
def write_curve(path: Path, rows: list[str], header: str = "perturbation,adaptation") -> Path:
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def curve(tmp_path_factory) -> Path:
    """A two-state curve on a short spontaneous-recovery paradigm (10 null, 50 field A, 6
    field B, 24 channel trials), with small noise."""
    from motorlearn.memory import TwoStateModel

    f = np.r_[np.zeros(10), np.ones(50), -np.ones(6), np.zeros(24)]
    ch = np.r_[np.zeros(66, bool), np.ones(24, bool)]
    y = TwoStateModel(0.9, 0.06, 0.99, 0.01).simulate(f, ch).adaptation
    y = y + np.random.default_rng(3).normal(0.0, 0.01, y.size)
    rows = [f"{'' if c else fi},{int(c)},{float(yi)!r}" for fi, c, yi in zip(f, ch, y, strict=True)]
    return write_curve(tmp_path_factory.mktemp("curve") / "curve.csv", rows,
                       "perturbation,channel,adaptation")


# ----------------------------------------------------------------------------- --out
@pytest.mark.parametrize("kind", NODES)
def test_fit_out_at_a_node_is_refused_before_fitting_and_the_node_survives(tmp_path, curve,
                                                                            kind):
    out, node = make_node(tmp_path, kind)
    before = {p.name: fingerprint(p) for p in tmp_path.iterdir()}
    r = cli("fit", "--model", "single_state", "--data", curve, "--out", out)
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert line.startswith(f"motorlearn fit: error: --out: {str(out)!r} is {KIND_WORD[kind]}")
    assert r.stdout == ""  # refused before the fit
    assert {p.name: fingerprint(p) for p in tmp_path.iterdir()} == before
    assert_still(node, kind)


def test_fit_out_through_a_link_to_a_file_replaces_the_file_and_keeps_the_link(tmp_path, curve):
    target = tmp_path / "target.json"
    target.write_text("an earlier fit\n")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    r = cli("fit", "--model", "single_state", "--data", curve, "--out", link)
    assert r.returncode == 0, r.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    res = strict_loads(target.read_text())
    assert res["model"] == "single_state" and set(res["params"]) == {"a", "b"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "target.json"]


PARADIGM = DATA.parent.parent / "src" / "motorlearn" / "configs" / "paradigms" / "smith2006.toml"


@pytest.mark.parametrize("command", ["run", "phenomena"])
@pytest.mark.parametrize("kind", NODES)
def test_run_folder_out_at_a_node_is_refused_and_the_node_survives(tmp_path, command, kind):
    out, node = make_node(tmp_path, kind)
    before = {p.name: fingerprint(p) for p in tmp_path.iterdir()}
    argv = ["run", PARADIGM, "--model", "two_state"] if command == "run" else [
        "phenomena", "--models", "two_state"]
    r = cli(*argv, "--out", out, "--quiet")
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert line.startswith(f"motorlearn {command}: error: --out: {str(out)!r} exists and is "
                           f"not a folder (it is {KIND_WORD[kind]}")
    assert {p.name: fingerprint(p) for p in tmp_path.iterdir()} == before
    assert_still(node, kind)


# ----------------------------------------------------------------------------- --fix
@pytest.mark.parametrize(("model", "name", "others"), [
    ("two_state", "a_fast", ("b_fast", "a_slow", "b_slow")),
    ("single_state", "a", ("b",)),
])
def test_fix_holds_the_parameter_and_reports_it_fixed(tmp_path, curve, model, name, others):
    free, fixed = tmp_path / "free.json", tmp_path / "fixed.json"
    r = cli("fit", "--model", model, "--data", curve, "--out", free)
    assert r.returncode == 0, r.stderr
    r_fixed = cli("fit", "--model", model, "--data", curve, "--fix", f"{name}=0.5",
                  "--out", fixed)
    assert r_fixed.returncode == 0, r_fixed.stderr
    a, b = strict_loads(free.read_text()), strict_loads(fixed.read_text())
    assert b["params"][name] == 0.5 and b["fixed"] == [name] and name not in b["fitted"]
    assert sorted(b["fitted"]) == sorted(others)
    assert a["params"][name] != pytest.approx(0.5, abs=0.05)  # the free fit is elsewhere
    assert a["log_likelihood"] > b["log_likelihood"]  # holding a parameter costs likelihood
    printed = [ln.split() for ln in r_fixed.stdout.splitlines() if ln.strip().startswith(name)]
    assert printed == [[name, "0.5", "fixed"]]


def test_a_parameter_both_fitted_and_fixed_is_refused(curve):
    r = cli("fit", "--model", "two_state", "--data", curve, "--params", "a_fast",
            "--fix", "a_fast=0.9")
    assert r.returncode == 2
    assert one_line(r.stderr) == ("motorlearn fit: error: --fix a_fast: is named in --params "
                                  "too; a parameter is either fitted or fixed")
    assert r.stdout == ""


# ----------------------------------------------------------------------------- degenerate data
DEGENERATE = [
    ("no variance", "perturbation,adaptation\n1,0.3\n1,0.3\n1,0.3\n",
     "adaptation: has no variance (every measured trial is 0.3)"),
    ("every trial a channel trial", "perturbation,channel,adaptation\n1,1,0.1\n1,1,0.2\n",
     "channel: every trial is a channel trial"),
    ("a row with a cell too many", "perturbation,adaptation\n1,0.1\n1,0.2,5\n1,0.3\n",
     "line 3 has 3 cells, the header has 2"),
    ("a row with a cell too few", "perturbation,adaptation\n1,0.1\n1\n1,0.3\n",
     "line 3 has 1 cell, the header has 2"),
    ("a column named twice", "perturbation,adaptation,adaptation\n1,0.1,0.1\n1,0.2,0.3\n",
     "names the column 'adaptation' twice"),
    ("a NaN perturbation", "perturbation,adaptation\n1,0.1\nnan,0.2\n1,0.3\n",
     "perturbation: row 3 is NaN"),
    ("1e308 in the curve", "perturbation,adaptation\n1,0.1\n1,1e308\n1,0.3\n",
     "adaptation: row 3 is 1e+308, beyond ±1e+06"),
    ("1e308 as a perturbation", "perturbation,adaptation\n1,0.1\n1e308,0.2\n1,0.3\n",
     "perturbation: row 3 is 1e+308, beyond ±1e+06"),
    ("a channel of yes", "perturbation,channel,adaptation\n1,0,0.1\n1,yes,0.2\n1,0,0.3\n",
     "channel: row 3 must be 0/1 or true/false, got 'yes'"),  # as 2 is (test_memory_fit)
    ("a Latin-1 file", "perturbation,adaptation\n1,0.1\n1,0.2 caf\xe9\n",
     "is not UTF-8 text (byte 0xe9 at offset"),
]


@pytest.mark.parametrize(("case", "content", "message"), DEGENERATE, ids=[c[0] for c in DEGENERATE])
def test_degenerate_data_are_refused_with_one_line(tmp_path, case, content, message):
    data = tmp_path / "data.csv"
    data.write_bytes(content.encode("latin-1" if "Latin-1" in case else "utf-8"))
    out = tmp_path / "fit.json"
    r = cli("fit", "--model", "two_state", "--data", data, "--out", out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    line = one_line(r.stderr)
    assert line.startswith("motorlearn fit: error: ") and message in line, line
    assert r.stdout == "" and not out.exists()


def test_a_negative_seed_is_refused(curve):
    r = cli("fit", "--model", "coin", "--data", curve, "--seed", "-1")
    assert r.returncode == 2
    assert one_line(r.stderr) == ("motorlearn fit: error: --seed: expected an integer in "
                                  "[0, 2**32), got -1")


def test_a_byte_order_mark_is_read_as_utf8(tmp_path, curve):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + curve.read_bytes())
    plain, marked = tmp_path / "plain.json", tmp_path / "marked.json"
    assert cli("fit", "--model", "single_state", "--data", curve, "--out", plain).returncode == 0
    r = cli("fit", "--model", "single_state", "--data", bom, "--out", marked)
    assert r.returncode == 0, r.stderr
    assert strict_loads(marked.read_text()) == strict_loads(plain.read_text())


def test_parameters_at_a_bound_or_never_moved_are_flagged(tmp_path):
    # measured only before any error was experienced: the output is 0 whatever a and b are
    unmoved = write_curve(tmp_path / "unmoved.csv", ["0,0.1", "0,0.2", "1,", "1,"])
    # the whole field learned in one trial: b at its upper bound 1
    bound = write_curve(tmp_path / "bound.csv", ["1,0", "1,1", "1,1", "1,1", "1,1"])
    r = cli("fit", "--model", "single_state", "--data", unmoved, "--out", tmp_path / "u.json")
    assert r.returncode == 0, r.stderr
    assert strict_loads((tmp_path / "u.json").read_text())["flags"] == {
        "a": ["did_not_move"], "b": ["did_not_move"]}
    assert "fitted (did not move)" in r.stdout
    r = cli("fit", "--model", "single_state", "--data", bound, "--out", tmp_path / "b.json")
    assert r.returncode == 0, r.stderr
    res = strict_loads((tmp_path / "b.json").read_text())
    assert res["params"]["b"] == pytest.approx(1.0) and "at_upper_bound" in res["flags"]["b"]
    assert "fitted (at upper bound)" in r.stdout


# ----------------------------------------------------------------------------- strict JSON
TINY = """
name = "tiny"
seed = 1
[reach]
directions_deg = [90.0]
movement_time = 0.4
hold = 0.0
[fields.F]
type = "curl"
b = 10.0
[measures]
reference_field = "F"
[[block]]
name = "learn"
trials = 6
environment = "F"
probes = { type = "channel", every = 3 }
"""


def test_run_json_is_strict_and_says_why_it_holds_nulls(tmp_path):
    src = tmp_path / "tiny.toml"
    src.write_text(TINY)
    out = tmp_path / "out"
    r = cli("run", src, "--model", "two_state", "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    for name in ("run.json", "manifest.json"):
        strict_loads((out / name).read_text())
    data = strict_loads((out / "run.json").read_text())
    # the adaptation index is measured on channel trials only: null, said once at the top
    assert data["nulls"]["count"] > 0 and "not finite" in data["nulls"]["meaning"]
    first = data["nulls"]["first"][0]
    assert first.startswith("run.trials[")
    assert [t["adaptation_index"] is None for t in data["run"]["trials"]].count(False) == 2


def test_dumps_json_writes_null_for_non_finite_numbers_and_is_plain_json_otherwise():
    from motorlearn.outputs import NULLS_KEY, dumps_json

    doc = {"a": math.nan, "b": [1.5, np.float32(2.5), np.array([np.inf, 1.0])], "c": np.int64(3)}
    text = dumps_json(doc, indent=1)
    back = strict_loads(text)
    assert back["a"] is None and back["b"] == [1.5, 2.5, [None, 1.0]] and back["c"] == 3
    assert back[NULLS_KEY]["count"] == 2 and back[NULLS_KEY]["first"] == ["a", "b[2][0]"]
    finite = {"x": [0.1, 1e-300, 3], "y": {"z": "s", "t": None, "u": True}}
    assert dumps_json(finite, indent=2) == json.dumps(finite, indent=2)  # results.json as before


# ----------------------------------------------------------------------------- SIGTERM
def test_sigterm_leaves_the_earlier_run_and_no_staging_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text('{"old": true}\n')
    lock = tmp_path / ".out.lock"
    proc = subprocess.Popen([sys.executable, "-m", "motorlearn.cli", "reproduce", "--config",
                             str(SHORT), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    t0 = time.monotonic()
    while not (lock.exists() and lock.read_text().startswith(f"pid {proc.pid} ")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < 300
        time.sleep(0.05)
    time.sleep(0.5)  # computing inside the staging folder
    assert [p.name for p in tmp_path.iterdir() if ".staging-" in p.name]
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert err == ("motorlearn reproduce: terminated (SIGTERM); the output folder was left as "
                   "it was\n")
    assert [p.name for p in out.iterdir()] == ["results.json"]
    assert (out / "results.json").read_text() == '{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "out"]


# ============================== run and phenomena
CLI = "import sys; from motorlearn.cli import main; sys.exit(main())"

# the measures of short blocks average empty selections (what is tested here is the rule)
pytestmark = pytest.mark.filterwarnings("ignore:Mean of empty slice", "ignore:invalid value")


def motorlearn(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``motorlearn ARGS`` in a fresh process (stdout, stderr as text)."""
    return subprocess.run([sys.executable, "-c", CLI, *args], capture_output=True, text=True,
                          timeout=timeout, env={**__import__("os").environ, "MPLBACKEND": "Agg"})


def paradigm(name: str = "p", *, field: str = 'type = "curl"\nb = 15.0', reach: str = "",
             top: str = "", blocks: str | None = None, channel: str = "") -> str:
    """A paradigm file: one reach straight ahead, 0.3 s, no hold; field A; blocks."""
    if blocks is None:
        blocks = _blocks(("base", 2, "null", ""), ("A", 6, "A", ""),
                         ("washout", 3, "null", "rest_before = 0.0"))
    return (f'name = "{name}"\nseed = 1\n{top}\n[reach]\ndirections_deg = [90.0]\n'
            f"movement_time = 0.3\nhold = 0.0\n{reach}\n{channel}\n[fields.A]\n{field}\n"
            f"{blocks}")


def _blocks(*rows: tuple[str, int, str, str]) -> str:
    return "".join(f'[[block]]\nname = "{n}"\ntrials = {k}\nenvironment = "{e}"\n{x}\n'
                   for n, k, e, x in rows)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _washout(out: Path) -> list[float]:
    run = json.loads((out / "run.json").read_text())["run"]
    return [t["pe_pv"] for t in run["trials"] if t["block"] == "washout"]


# ----------------------------------------------------------------------------- breaks
@pytest.mark.parametrize("model", ["two_state", "coin"])
def test_a_600_s_break_changes_the_washout_of_the_models_with_decay(tmp_path, model):
    washouts = {}
    for rest in (0.0, 600.0):
        src = tmp_path / f"rest{rest:.0f}.toml"
        src.write_text(paradigm().replace("rest_before = 0.0", f"rest_before = {rest}"))
        out = tmp_path / f"out{rest:.0f}"
        r = motorlearn("run", str(src), "--model", model, "--out", str(out), "--quiet")
        assert r.returncode == 0, r.stderr
        washouts[rest] = _washout(out)
    # after the break less of the field is compensated: the after-effect is smaller
    assert abs(washouts[600.0][0]) < 0.5 * abs(washouts[0.0][0]), washouts
    summary = json.loads((tmp_path / "out600" / "run.json").read_text())["summary"]
    assert summary["breaks"] == [{"block": "washout", "seconds": 600.0,
                                  "trials_without_movement": 300, "applied": True}]
    assert summary["notes"] == []


def test_a_model_without_time_says_it_ignored_the_break(tmp_path):
    src = tmp_path / "p.toml"
    src.write_text(paradigm(blocks=_blocks(("base", 1, "null", ""),
                                           ("washout", 1, "null", "rest_before = 60.0"))))
    out = tmp_path / "o"
    r = motorlearn("run", str(src), "--model", "lwpr", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    note = "rest_before: ignored by lwpr (no notion of time)"
    summary = json.loads((out / "run.json").read_text())["summary"]
    assert len(summary["notes"]) == 1 and summary["notes"][0].startswith(note)
    assert summary["breaks"][0]["applied"] is False
    assert note in (out / "summary.md").read_text()


def test_a_break_is_round_T_over_the_interval_error_clamp_trials_for_two_state():
    """The rule against the two-state equations at the arm: a 61-s break at a 2-s interval
    (30.5 → 30 trials) leaves the washout exactly where 30 channel trials (e = 0, x ← A x
    each) leave it."""
    from motorlearn.memory import TwoStateModel
    from motorlearn.paradigms import paradigm_from_dict, run_paradigm

    def run(extra: list[dict]) -> np.ndarray:
        par = paradigm_from_dict({
            "name": "p", "inter_trial_interval": 2.0, "fields": {"A": {"type": "curl", "b": 15.0}},
            "reach": {"directions_deg": [90.0], "movement_time": 0.3, "hold": 0.0},
            "block": [{"name": "A", "trials": 6, "environment": "A"}, *extra,
                      {"name": "washout", "trials": 3, "environment": "null",
                       "rest_before": 61.0 if not extra else 0.0}]})
        return run_paradigm(par, TwoStateModel(), name="two_state").series("pe_pv",
                                                                           block="washout")

    rested = run([])
    clamped = run([{"name": "clamp", "trials": 30, "environment": "A", "trial_type": "channel"}])
    no_break = run([{"name": "clamp", "trials": 1, "environment": "null",
                     "trial_type": "channel"}])
    np.testing.assert_allclose(rested, clamped, rtol=1e-9, atol=1e-12)
    assert not np.allclose(rested, no_break, rtol=1e-3)


def test_state_space_rest_is_the_closed_form_decay():
    from motorlearn.memory import SingleStateModel, TwoStateModel

    m = TwoStateModel()
    for _ in range(20):
        m.update(1.0)
    x0 = m.x.copy()
    m.rest(37)
    np.testing.assert_allclose(m.x, [0.92**37 * x0[0], 0.996**37 * x0[1]], rtol=1e-12)
    s = SingleStateModel(a=0.9, b=0.1)
    s.update(1.0)
    s.rest(0)
    assert s.x[0] == 0.1
    s.rest(2**53)
    assert s.x[0] == 0.0
    with pytest.raises(ValueError, match="trials"):
        s.rest(-1)


def test_coin_rest_follows_the_generative_model_and_tends_to_the_stationary_context():
    """The states: n steps of x ← a x + d (+ noise) on the filtered distributions, iterated
    here step by step. The context: n steps of the transition matrix among the instantiated
    contexts; for a long break, the stationary distribution (the authors' stationary_trials,
    solved here as they do: (Tᵀ − I) p = 0 with Σ p = 1)."""
    from motorlearn.memory import COIN

    m = COIN(particles=20)
    m.reset(3)
    for f in [0.0] * 10 + [1.0] * 30 + [-1.0] * 10:
        m.predict()
        m.update(f)
    mu, var = m.state_filtered_mean.copy(), m.state_filtered_var.copy()
    a, d, sq2 = m.retention, m.drift, m.params["sigma_process_noise"] ** 2
    T, C, ctx = m.T.copy(), m.C.copy(), m.context.copy()
    before = m.predict()
    m.rest(25)
    for _ in range(25):
        mu, var = a * mu + d, a**2 * var + sq2
    np.testing.assert_allclose(m.state_filtered_mean, mu, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(m.state_filtered_var, var, rtol=1e-9, atol=1e-15)
    assert abs(m.predict() - before) > 1e-3
    end = m.rest(10**6)
    for p in range(20):
        c = int(C[p])
        Tp = T[p, :c, :c] / T[p, :c, :c].sum(axis=1, keepdims=True)
        A = np.vstack([Tp.T - np.eye(c), np.ones(c)])
        stationary = np.linalg.lstsq(A, np.r_[np.zeros(c), 1.0], rcond=None)[0]
        np.testing.assert_allclose(end[p, :c], stationary, atol=1e-9)
        assert np.all(end[p, c:] == 0.0)
    assert ctx.shape == m.context.shape and np.all(m.context < C)


# ----------------------------------------------------------------------------- divergence
@pytest.mark.parametrize(("case", "field", "channel", "trial_type"), [
    ("curl", 'type = "curl"\nb = 1e6', "", ""),
    ("position", 'type = "position"\nK = [[1e6, 0.0], [0.0, 1e6]]\nrest = [0.0, 0.5]', "", ""),
    ("channel", 'type = "curl"\nb = 15.0', "[channel]\nstiffness = 1e12", 'trial_type = "channel"'),
])
def test_divergence_exits_1_and_leaves_the_earlier_run(tmp_path, case, field, channel,
                                                       trial_type):
    out = tmp_path / "o"
    good = tmp_path / "good.toml"
    good.write_text(paradigm(blocks=_blocks(("base", 1, "A", ""))))
    r = motorlearn("run", str(good), "--model", "two_state", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    before = _snapshot(out)
    bad = tmp_path / "bad.toml"
    bad.write_text(paradigm("bad", field=field, channel=channel,
                            blocks=_blocks(("A", 2, "A", trial_type))))
    r = motorlearn("run", str(bad), "--model", "two_state", "--out", str(out), "--quiet")
    assert r.returncode == 1, r.stderr
    assert "the simulated arm diverged: two_state on bad, trial 0 (block 'A'" in " ".join(
        r.stderr.split())
    assert "internal error" not in r.stderr
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".o.lock", "bad.toml", "good.toml",
                                                          "o"]


def test_phenomena_exits_1_when_a_job_diverges_and_writes_nothing(tmp_path):
    """The command line in a subprocess whose built-in smith2006 has a curl of 1e6 N·s/m."""
    out = tmp_path / "ph"
    out.mkdir()
    (out / "scorecard.md").write_text("an earlier run")
    script = (
        "import sys; import motorlearn.paradigms.scorecard as sc\n"
        "from motorlearn.paradigms import paradigm_from_dict\n"
        "sc.builtin_paradigm = lambda name: paradigm_from_dict({'name': name, 'fields': "
        "{'A': {'type': 'curl', 'b': 1e6}}, 'block': [{'name': 'A', 'trials': 2, "
        "'environment': 'A'}]})\n"
        "from motorlearn.cli import main; sys.exit(main())\n")
    r = subprocess.run([sys.executable, "-c", script, "phenomena", "--models", "two_state",
                        "--paradigms", "smith2006", "--workers", "1", "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    assert "the simulated arm diverged: two_state on smith2006, trial 0" in " ".join(
        r.stderr.split())
    assert "internal error" not in r.stderr
    assert _snapshot(out) == {"scorecard.md": b"an earlier run"}


# ----------------------------------------------------------------------------- sizes
@pytest.mark.parametrize("trials", ["10000000", "100000000000000000000"])
def test_huge_trial_counts_are_refused_before_anything_runs(tmp_path, trials):
    src = tmp_path / "p.toml"
    src.write_text(paradigm(blocks=_blocks(("A", 1, "A", "")).replace("trials = 1",
                                                                        f"trials = {trials}")))
    r = motorlearn("run", str(src), "--model", "two_state", "--out", str(tmp_path / "o"),
                   "--quiet", timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("motorlearn run: error: block[0].trials: the run needs about ")
    assert r.stderr.count("\n") == 1 and "of memory" in r.stderr
    assert not (tmp_path / "o").exists()


def test_many_one_trial_blocks_are_validated_in_linear_time_and_refused(tmp_path):
    """120,000 one-trial blocks: validated (duplicate names found with a set, not a scan of
    the earlier ones) and refused above the trial limit well within the timeout."""
    src = tmp_path / "p.toml"
    src.write_text(paradigm(blocks="".join(
        f'[[block]]\nname = "b{i}"\ntrials = 1\nenvironment = "A"\n'
        for i in range(120_000))))
    r = motorlearn("run", str(src), "--model", "two_state", "--out", str(tmp_path / "o"),
                   "--quiet", timeout=120)
    assert r.returncode == 2, r.stderr
    assert "trials in all, above the limit of 100,000" in r.stderr
    assert r.stderr.count("\n") == 1


def test_check_paradigm_estimates_memory_and_time_linearly():
    from motorlearn.errors import InfeasibleConfig
    from motorlearn.experiments.feasibility import PARADIGM_TRIAL_BYTES, check_paradigm
    from motorlearn.paradigms import paradigm_from_dict

    def par(n: int):
        return paradigm_from_dict({"name": "p", "block": [{"name": "b", "trials": n}]})

    small, big = check_paradigm(par(100), model="lwpr"), check_paradigm(par(10_000), model="lwpr")
    assert big.memory_bytes - small.memory_bytes == pytest.approx(9_900 * PARADIGM_TRIAL_BYTES)
    assert big.run_s == pytest.approx(100 * small.run_s)
    with pytest.raises(InfeasibleConfig, match=r"^block\[0\].trials: .*--force"):
        check_paradigm(par(200_000), model="lwpr")
    assert check_paradigm(par(200_000), model="lwpr", force=True).run_s > 0
    with pytest.raises(InfeasibleConfig, match=r"^block\[0\].trials: the run needs about"):
        check_paradigm(par(200_000), model="lwpr", force=True, available=1e9)


# ----------------------------------------------------------------------------- bad input
BAD = {
    "hold": (lambda t: t.replace("hold = 0.0", "hold = 1e9"), "reach.hold: must be <= 10 s"),
    "huge_b": (lambda t: t.replace("b = 15.0", "b = 1e300"), "fields.A.b: must be within"),
    "start": (lambda t: t.replace("hold = 0.0", "hold = 0.0\nstart = [0.0, 2.0]"),
              "reach.start: [0.0, 2.0] is outside the arm's workspace"),
    "distance": (lambda t: t.replace("hold = 0.0", "hold = 0.0\ndistance = 1.5"),
                 "reach.distance: the reach from [0.0, 0.45] to [0.0, 1.95] leaves the arm's "
                 "workspace"),
    "block_start": (lambda t: t.replace('name = "A"\n', 'name = "A"\nstart = [0.9, 0.0]\n'),
                    "block[1].start: [0.9, 0.0] is outside the arm's workspace"),
    "slash": (lambda t: t.replace('name = "p"', 'name = "runs/../p"'),
              "name: must be usable as a file name"),
    "dot": (lambda t: t.replace('name = "p"', 'name = ".."'), "name: must be usable as a file"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_paradigm_values_are_refused_in_one_line(tmp_path, case):
    edit, message = BAD[case]
    src = tmp_path / "p.toml"
    src.write_text(edit(paradigm()))
    r = motorlearn("run", str(src), "--model", "two_state", "--out", str(tmp_path / "o"),
                   "--quiet")
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"motorlearn run: error: {message}"), r.stderr
    assert r.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


ENCODINGS = {
    "latin1": ("café".encode("latin-1"), "is not UTF-8 text (byte 0xe9 at offset 11)"),
    "bom": (b"\xef\xbb\xbf", "starts with a byte-order mark (BOM)"),
}


@pytest.mark.parametrize("encoding", sorted(ENCODINGS))
@pytest.mark.parametrize("where", ["run", "run --config", "phenomena --config"])
def test_files_that_are_not_plain_utf8_are_refused_naming_the_file(tmp_path, encoding, where):
    raw, message = ENCODINGS[encoding]
    src = tmp_path / "p.toml"
    src.write_text(paradigm())
    bad = tmp_path / "bad.toml"
    if encoding == "bom":
        bad.write_bytes(raw + (src.read_bytes() if where == "run" else b"seed = 0\n"))
    else:
        bad.write_bytes(b'name = "' + raw + b'"\n')
    out = str(tmp_path / "o")
    args = {"run": ["run", str(bad)], "run --config": ["run", str(src), "--config", str(bad)],
            "phenomena --config": ["phenomena", "--models", "two_state", "--paradigms",
                                   "smith2006", "--config", str(bad)]}[where]
    r = motorlearn(*args, "--model" if where.startswith("run") else "--workers",
                   "two_state" if where.startswith("run") else "1", "--out", out, "--quiet")
    assert r.returncode == 2, r.stderr
    what = "paradigm" if where == "run" else "scorecard"
    assert r.stderr.startswith(f"motorlearn {where.split()[0]}: error: {what}: '{bad}' "
                               f"{message}"), r.stderr
    assert r.stderr.count("\n") == 1
    assert not Path(out).exists()


def test_bad_scorecard_simulation_values_are_refused(tmp_path):
    from motorlearn.errors import ConfigError
    from motorlearn.paradigms.scorecard import load_scorecard_config

    for text, key in (("[simulation]\ndt = 0.0", "simulation.dt"),
                      ("[simulation]\narm = 'octopus'", "simulation.arm"),
                      ("session = 'day'", "session")):
        cfg = tmp_path / "sc.toml"
        cfg.write_text(text + "\n")
        with pytest.raises(ConfigError, match=rf"^{key}: "):
            load_scorecard_config(cfg)


# ----------------------------------------------------------------------------- scorecard.md
def test_savings_without_a_criterion_reached_is_said_in_words():
    from motorlearn.paradigms.scorecard import markdown

    m = {"trials_to_criterion_first": None, "trials_to_criterion_second": None,
         "rate_ratio": 0.96}
    card = {"models": {"two_state": {"savings": {"measured": m, "reproduced": False}}}}
    meta = {"command": "c", "seconds": 1.0, "workers": 1, "load": "1", "seed": 0,
            "models": ["two_state"], "paradigms": ["savings"]}
    text = markdown(card, ["savings"], meta)
    assert "None" not in text
    assert "| no (neither reaches criterion, rate x0.96) |" in text
    m.update(trials_to_criterion_first=None, trials_to_criterion_second=25)
    assert "no (never -> 25 trials, rate x0.96)" in markdown(card, ["savings"], meta)


# ----------------------------------------------------------------------------- eq. 3.5
def test_per_block_metric_gives_the_same_baseline_whatever_later_blocks_define():
    """The baseline of a paradigm with and without later blocks that define and use a field
    (and reach elsewhere): the same errors, trial for trial, when eq. 3.5's metric is set per
    block; different when it is set once from the whole paradigm."""
    from motorlearn.paradigms import RunSettings, paradigm_from_dict, run_paradigm
    from motorlearn.paradigms.models import ModelSettings, build_model

    base = {"name": "baseline", "trials": 4, "environment": "null"}
    alone = {"name": "p", "reach": {"targets": 4, "movement_time": 0.4, "hold": 0.0},
             "block": [base]}
    later = {**alone, "fields": {"A": {"type": "curl", "b": 15.0}},
             "block": [base, {"name": "A", "trials": 2, "environment": "A",
                              "directions_deg": [90.0], "distance": 0.2}]}
    settings = ModelSettings.load(None)
    errors = {}
    for session in ("block", "paradigm"):
        for name, data in (("alone", alone), ("later", later)):
            run = run_paradigm(paradigm_from_dict(data), build_model("lwpr", settings, 0),
                               settings=RunSettings(session=session), name="lwpr")
            errors[session, name] = run.series("pe_pv", block="baseline")
    np.testing.assert_array_equal(errors["block", "alone"], errors["block", "later"])
    assert not np.allclose(errors["paradigm", "alone"], errors["paradigm", "later"])


# ============================== sweep
ROOT = Path(__file__).resolve().parents[1]
SWEEP_TINY = Path(__file__).parent / "data" / "sweep_tiny.toml"


def _motorlearn(*args: str, timeout: float) -> tuple[int, str, str, float]:
    """Run ``motorlearn *args`` in its own process group; (exit code, stdout, stderr, wall
    seconds). A process still running after ``timeout`` s is killed and the test fails."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "motorlearn.cli", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"motorlearn {' '.join(args)} still ran after {timeout:.0f} s")
    return proc.returncode, out, err, time.monotonic() - t0


@pytest.fixture(scope="module")
def startup() -> float:
    """Seconds `motorlearn sweep --help` takes here (starting Python, importing the package); a
    bound of "N s" is N s beyond it (counted twice, for the load of a shared machine)."""
    code, _, _, wall = _motorlearn("sweep", "--help", timeout=300)
    assert code == 0
    return 2 * wall


def _one_line_error(code: int, err: str, *named: str) -> None:
    assert code == 2, err
    assert err.startswith("motorlearn sweep: error: ") and err.count("\n") == 1, err
    for n in named:
        assert n in err, err


def _listing(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# ----------------------------------------------------------------------------- sizes


def test_a_hundred_thousand_seeds_are_refused_with_an_estimate_within_5_s(tmp_path, startup):
    out = tmp_path / "o"
    code, _, err, _ = _motorlearn("sweep", "--seeds", "0:100000", "--out", str(out),
                                  timeout=startup + 5)
    _one_line_error(code, err, "--seeds", "100,000 jobs", "estimated", "--force")
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_seeds_beyond_what_a_sweep_holds_are_refused_without_being_listed(tmp_path, startup):
    # 10^30 seeds: listing them would never end
    code, _, err, _ = _motorlearn("sweep", "--seeds", "0:" + "1" + "0" * 30, "--force",
                                  "--out", str(tmp_path / "o"), timeout=startup + 5)
    _one_line_error(code, err, "--seeds", "at most 100,000")


def test_a_sweep_estimated_above_24_h_on_its_workers_is_refused(tmp_path, startup):
    # 1,000 object epochs: about 15 min per job (estimated, at least); 200 jobs on one worker
    out = tmp_path / "o"
    code, _, err, _ = _motorlearn("sweep", "--seeds", "0:200", "--set", "objects.n_epochs=1000",
                                  "--workers", "1", "--out", str(out), timeout=startup + 30)
    _one_line_error(code, err, "--seeds", "200 jobs", "on 1 worker", "more than 24 h",
                    "--force")
    assert list(tmp_path.iterdir()) == []


def test_workers_are_capped_at_the_cores_and_the_jobs():
    cores = default_workers()
    n, note = local_workers(1000, 1)
    assert n == 1 and note is not None and "1000" in note and f"{cores} core" in note
    assert local_workers(None, 1000) == (cores, None)
    assert local_workers(1, 5) == (1, None)
    assert local_workers(None, 1)[0] == 1


# ----------------------------------------------------------------------------- --scheduler


class _Banner(socketserver.BaseRequestHandler):
    """A service that speaks first, as SSH does: its first 8 bytes read as a frame length are
    about 3 EiB."""

    def handle(self) -> None:
        self.request.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")
        self.request.settimeout(20)
        try:
            while self.request.recv(4096):
                pass
        except OSError:
            pass


class _Http(http.server.BaseHTTPRequestHandler):
    def do_GET(self) -> None:
        self.send_response(200)
        self.end_headers()
        self.wfile.write(b"hello\n")

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture(scope="module")
def servers() -> Iterator[dict[str, str]]:
    """Addresses on 127.0.0.1: a closed port, an HTTP server, a service with a banner."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        closed = s.getsockname()[1]
    started = []
    for server in (http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Http),
                   socketserver.ThreadingTCPServer(("127.0.0.1", 0), _Banner)):
        server.daemon_threads = True
        threading.Thread(target=server.serve_forever, daemon=True).start()
        started.append(server)
    http_srv, banner = started
    yield {"closed port": f"tcp://127.0.0.1:{closed}",
           "http server": f"tcp://127.0.0.1:{http_srv.server_address[1]}",
           "ssh-like banner": f"127.0.0.1:{banner.server_address[1]}"}
    for server in started:
        server.shutdown()
        server.server_close()


@pytest.mark.parametrize(("kind", "named", "within"), [
    ("closed port", "Connection refused", 5.0),   # refused by the kernel: at once
    ("http server", "no Dask handshake", 15.0),   # accepts, then waits for a request
    ("ssh-like banner", "not Dask's handshake", 15.0),
])
def test_a_scheduler_that_is_not_dask_is_one_line_and_exit_2(kind, named, within, servers,
                                                             tmp_path, startup):
    out = tmp_path / "o"
    code, _, err, _ = _motorlearn("sweep", "--config", str(SWEEP_TINY), "--seeds", "0:1",
                                  "--scheduler", servers[kind], "--out", str(out),
                                  timeout=startup + within)
    _one_line_error(code, err, "--scheduler", servers[kind], named)
    assert "internal error" not in err and "memory" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a lock file


def test_a_scheduler_that_is_not_an_address_is_one_line_and_exit_2(tmp_path, startup):
    code, _, err, _ = _motorlearn("sweep", "--config", str(SWEEP_TINY), "--seeds", "0:1",
                                  "--scheduler", "notanaddress", "--out", str(tmp_path / "o"),
                                  timeout=startup + 15)
    _one_line_error(code, err, "--scheduler", "'notanaddress'")


def test_a_real_scheduler_passes_the_check_and_reports_its_workers():
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None,
                      scheduler_kwargs={"dashboard": False,
                                        "dashboard_address": "127.0.0.1:0"}) as cluster:
        ident = check_scheduler(cluster.scheduler_address)
        assert ident["type"] == "Scheduler" and ident["n_workers"] == 0
        bare = cluster.scheduler_address.removeprefix("tcp://")
        assert check_scheduler(bare)["address"] == cluster.scheduler_address
        port = bare.rsplit(":", 1)[1]
        assert check_scheduler(f"tcp://localhost:{port}")["type"] == "Scheduler"
    with pytest.raises(ConfigError, match="--scheduler"):
        check_scheduler("http://127.0.0.1:80")


# ----------------------------------------------------------------------------- --out


@pytest.mark.parametrize("files", [
    {"notes.txt": b"mine\n"},
    # a `motorlearn reproduce` run folder: its manifest would no longer match it
    {"manifest.json": b"{}\n", "results.json": b"{}\n", "summary.md": b"# run\n"},
])
def test_a_folder_that_is_not_a_sweeps_is_refused_untouched(files, tmp_path, startup):
    out = tmp_path / "o"
    out.mkdir()
    for name, data in files.items():
        (out / name).write_bytes(data)
    code, _, err, _ = _motorlearn("sweep", "--config", str(SWEEP_TINY), "--seeds", "0:1",
                                  "--out", str(out), timeout=startup + 60)
    _one_line_error(code, err, "--out", str(out), sorted(files)[0])
    assert _listing(out) == files
    assert [p.name for p in tmp_path.iterdir()] == ["o"]


def test_a_sweep_being_written_refuses_a_concurrent_resume(tmp_path, startup):
    out = tmp_path / "o"
    out.mkdir()
    (out / "sweep.json").write_text("{}\n")
    # this process holds the folder's lock, as a running sweep does
    with FolderLock(out, str(out), "sweep --seeds 0:1"):
        code, _, err, _ = _motorlearn("sweep", "--config", str(SWEEP_TINY), "--seeds", "0:1",
                                      "--out", str(out), "--resume", timeout=startup + 60)
    _one_line_error(code, err, "--out", "being written by another run",
                    f"pid {os.getpid()}", "motorlearn sweep --seeds 0:1")
    assert _listing(out) == {"sweep.json": b"{}\n"}


@pytest.mark.slow
def test_a_running_sweep_refuses_a_second_one_on_its_folder(tmp_path, startup):
    out = tmp_path / "o"
    first = subprocess.Popen(
        [sys.executable, "-m", "motorlearn.cli", "sweep", "--config", str(SWEEP_TINY), "--seeds",
         "0:200", "--workers", "1", "--out", str(out), "--quiet"], cwd=ROOT,
        env={**os.environ, "MPLBACKEND": "Agg"}, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        lock = tmp_path / ".o.lock"
        t0 = time.monotonic()
        while not (lock.exists() and lock.read_text().startswith("pid")):
            assert first.poll() is None, first.communicate()
            assert time.monotonic() - t0 < startup + 120, "the first sweep took no lock"
            time.sleep(0.1)
        code, _, err, _ = _motorlearn("sweep", "--config", str(SWEEP_TINY), "--seeds", "0:200",
                                      "--out", str(out), "--resume", timeout=startup + 60)
        assert first.poll() is None  # the first still runs
        _one_line_error(code, err, "being written by another run", f"pid {first.pid}")
    finally:
        os.killpg(first.pid, signal.SIGINT)
        first.communicate(timeout=60)


@pytest.fixture(scope="module")
def resumed_after_a_kill(tmp_path_factory) -> tuple[Path, int, str]:
    """A folder as a sweep killed while writing results.parquet leaves it (its sweep.json and
    the temporary file of the interrupted write), resumed with --workers 1000."""
    out = tmp_path_factory.mktemp("killed") / "o"
    out.mkdir()
    (out / "sweep.json").write_text("{}\n")
    (out / ".results.parquet.k1ll3d.parquet").write_bytes(b"PAR1 half a table")
    code, _, err, _ = _motorlearn("sweep", "--config", str(SWEEP_TINY), "--seeds", "0:1",
                                  "--workers", "1000", "--out", str(out), "--resume", "--quiet",
                                  timeout=300)
    return out, code, err


def test_workers_above_the_cores_are_capped_with_a_note(resumed_after_a_kill):
    _, code, err = resumed_after_a_kill
    assert code == 0, err
    notes = [line for line in err.splitlines() if "--workers 1000: capped at" in line]
    assert len(notes) == 1 and f"{default_workers()} core" in notes[0], err


def test_a_killed_sweeps_temporary_file_is_removed_by_the_next(resumed_after_a_kill):
    out, code, err = resumed_after_a_kill
    assert code == 0, err
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert pq.read_metadata(out / "results.parquet").num_rows == 1


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(("content", "named"), [
    (b"[sweep]\nseeds = \"0:2\"\n# caf\xe9\n", "not UTF-8"),   # Latin-1, a sweep file
    (b"seed = 1\n[objects]\nn_epochs = 1 # \xff\n", "not UTF-8"),   # the job's own file
    (b"\xef\xbb\xbf[sweep]\nseeds = \"0:2\"\n", "byte-order mark"),
])
def test_a_config_that_is_not_utf8_toml_is_one_line_and_exit_2(content, named, tmp_path, startup):
    cfg = tmp_path / "bad.toml"
    cfg.write_bytes(content)
    out = tmp_path / "o"
    code, _, err, _ = _motorlearn("sweep", "--config", str(cfg), "--seeds", "0:1",
                                  "--out", str(out), timeout=startup + 30)
    _one_line_error(code, err, "--config", str(cfg), named)
    assert not out.exists()


def test_a_bom_in_a_sweep_files_base_config_is_one_line_and_exit_2(tmp_path, startup):
    (tmp_path / "base.toml").write_bytes(b"\xef\xbb\xbfseed = 1\n")
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[sweep]\nseeds = "0:1"\nconfig = "base.toml"\n')
    code, _, err, _ = _motorlearn("sweep", "--config", str(sweep), "--out", str(tmp_path / "o"),
                                  timeout=startup + 30)
    _one_line_error(code, err, "base.toml", "byte-order mark")


def test_a_compare_config_that_is_not_utf8_is_one_line_and_exit_2(tmp_path, startup):
    cfg = tmp_path / "bad.toml"
    cfg.write_bytes(b"seeds = 1\n# \xff\xfe\n")
    code, _, err, _ = _motorlearn("sweep", "--job", "compare", "--config", str(cfg), "--seeds",
                                  "0:1", "--out", str(tmp_path / "o"), timeout=startup + 30)
    _one_line_error(code, err, "--config", "not UTF-8")


def test_a_repeated_set_key_is_refused_naming_it(tmp_path, startup):
    out = tmp_path / "o"
    code, _, err, _ = _motorlearn("sweep", "--config", str(SWEEP_TINY), "--seeds", "0:1",
                                  "--set", "lwpr.h=0.3,0.5", "--set", "lwpr.h=0.8",
                                  "--out", str(out), timeout=startup + 30)
    _one_line_error(code, err, "--set", "lwpr.h", "twice")
    assert not out.exists()


def test_phenomena_workers_are_capped_at_the_cores_and_the_jobs(monkeypatch, capsys):
    """``phenomena --workers 1000`` starts at most one worker process per core and per job."""
    import contextlib

    from motorlearn import parallel
    from motorlearn.paradigms import scorecard

    started = []

    @contextlib.contextmanager
    def fake_client(workers, scheduler=None):
        started.append(workers)
        raise RuntimeError("stop here")
        yield

    monkeypatch.setattr(parallel, "dask_client", fake_client)
    jobs = [("two_state", None, None)] * 3
    with pytest.raises(RuntimeError, match="stop here"):
        scorecard.run_jobs(jobs, 1000)
    assert started == [min(default_workers(), 3)]
    assert "--workers 1000: capped" in capsys.readouterr().err
