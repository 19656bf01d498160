"""The newer commands against hostile input, each case run as a user runs it: a subprocess.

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
"""

from __future__ import annotations

import json
import math
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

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
