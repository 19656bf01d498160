"""Run folders are complete or untouched: staging, swap, manifest, lock, recovery; killed,
interrupted, concurrent and full-disk runs."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import motorlearn.experiments.rundir as rd
from motorlearn.cli import main
from motorlearn.errors import OutputFolderBusy, OutputFolderError
from motorlearn.experiments.rundir import RunFolder, verify_manifest

SHORT = Path(__file__).parent / "data" / "short.toml"
OUTPUTS = ("a.txt", "b.txt", "c.txt")


def write_run(target: Path, tag: str, names=OUTPUTS, exchange: bool = True) -> dict:
    """A complete run of fake files whose content is ``tag``."""
    folder = RunFolder(target, command="test", outputs=names)
    with folder as staging:
        for n in names:
            (staging / n).write_text(f"{tag} {n}\n" * 100)
        return folder.commit(seed=1, config={"tag": tag})


def run_tag(target: Path) -> str:
    """The tag of the one complete run in ``target`` (checks the manifest and no mixing)."""
    verify_manifest(target)
    tags = {(target / n).read_text().split()[0] for n in OUTPUTS if (target / n).exists()}
    assert len(tags) == 1, tags
    return tags.pop()


def siblings(target: Path) -> list[str]:
    return sorted(p.name for p in target.parent.iterdir() if p.name != target.name)


# --------------------------------------------------------------------------- the mechanism
def test_commit_writes_a_manifest_of_every_file(tmp_path):
    m = write_run(tmp_path / "out", "one")
    assert [f["name"] for f in m["files"]] == list(OUTPUTS)
    assert m["seed"] == 1 and len(m["config_sha256"]) == 64 and m["code_version"]["motorlearn"]
    on_disk = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert on_disk["files"] == m["files"]
    assert run_tag(tmp_path / "out") == "one"
    assert siblings(tmp_path / "out") == [".out.lock"]
    mode = (tmp_path / "out" / "a.txt").stat().st_mode & 0o777
    assert mode == 0o666 & ~_umask()


def _umask() -> int:
    u = os.umask(0)
    os.umask(u)
    return u


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2-exchange", "two-renames"])
def test_a_rerun_replaces_the_whole_folder(tmp_path, monkeypatch, exchange):
    if not exchange:
        monkeypatch.setattr(rd, "_exchange", lambda a, b: False)
    out = tmp_path / "out"
    write_run(out, "old", names=("a.txt", "b.txt", "c.txt", "stale.png"))
    folder = RunFolder(out, command="test", outputs=(*OUTPUTS, "stale.png"))
    with folder as staging:
        for n in OUTPUTS:
            (staging / n).write_text(f"new {n}\n")
        folder.commit(seed=2, config={})
    assert not (out / "stale.png").exists()  # an earlier run's figure does not survive
    assert run_tag(out) == "new"
    assert siblings(out) == [".out.lock"]


def test_a_symlinked_out_is_written_where_it_points(tmp_path):
    real = tmp_path / "disk" / "run"
    real.parent.mkdir()
    write_run(real, "old")
    link = tmp_path / "link"
    link.symlink_to(real)
    write_run(link, "new")
    assert link.is_symlink() and run_tag(link) == "new" and run_tag(real) == "new"
    assert siblings(real) == [".run.lock"]


def test_a_failing_run_leaves_the_folder_as_it_was(tmp_path):
    out = tmp_path / "out"
    write_run(out, "old")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(RuntimeError), RunFolder(out, command="test", outputs=OUTPUTS) as staging:
        (staging / "a.txt").write_text("new half")
        raise RuntimeError("fails half-way")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert siblings(out) == [".out.lock"]


def test_refusals(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputFolderError, match="exists and is not a folder"):
        RunFolder(tmp_path / "file", command="t")
    with pytest.raises(OutputFolderError, match="empty path"):
        RunFolder("", command="t")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(OutputFolderError, match=r"'notes\.txt', no manifest\.json"):
        RunFolder(tmp_path / "mine", command="t", outputs=OUTPUTS)
    # a folder holding only the command's outputs (a run written before manifests) is a run
    (tmp_path / "legacy").mkdir()
    (tmp_path / "legacy" / "a.txt").write_text("x")
    RunFolder(tmp_path / "legacy", command="t", outputs=OUTPUTS)


def test_the_lock_refuses_a_second_writer_naming_the_holder(tmp_path):
    out = tmp_path / "out"
    with RunFolder(out, command="reproduce", outputs=OUTPUTS):
        with pytest.raises(OutputFolderBusy, match=rf"pid {os.getpid()} on .*, motorlearn reproduce, started 20"):
            with RunFolder(out, command="reproduce", outputs=OUTPUTS):
                pass
    with RunFolder(out, command="reproduce", outputs=OUTPUTS):  # released: taken again
        pass


def test_recovery_repairs_what_a_killed_run_left(tmp_path):
    out = tmp_path / "out"
    write_run(out, "old")
    # killed between "out -> out.old-<pid>" and "staging -> out"; plus a stale staging folder,
    # a stale temporary file inside, and a user's folder that merely looks similar
    os.rename(out, tmp_path / "out.old-12345")
    (tmp_path / "out.staging-999").mkdir()
    (tmp_path / "out.staging-999" / "a.txt").write_text("new partial")
    (tmp_path / "out.old-backup").mkdir()
    with RunFolder(out, command="t", outputs=OUTPUTS):
        pass
    assert run_tag(out) == "old"
    assert siblings(out) == [".out.lock", "out.old-backup"]
    (out / ".a.txt.k2j4h1").write_bytes(b"")  # a 0-byte temporary of an interrupted write
    (out / ".lwpr-abc.tmp").write_bytes(b"")
    with RunFolder(out, command="t", outputs=OUTPUTS):
        pass
    assert run_tag(out) == "old"


def test_the_output_folder_is_checked_before_computing(tmp_path, monkeypatch, capsys):
    import motorlearn.experiments.protocol as protocol

    ran = []
    monkeypatch.setattr(protocol, "run_sequential_protocol", lambda *a, **k: ran.append(1))
    ro = tmp_path / "ro"
    ro.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)],
                             capture_output=True).returncode == 0
    try:
        target = ro / "out" if mounted else Path("/proc/motorlearn-out")
        assert main(["reproduce", "--config", str(SHORT), "--out", str(target), "--quiet"]) == 2
        err = capsys.readouterr().err
        print(f"unwritable --out: {'a read-only tmpfs' if mounted else '/proc'}")
        assert "--out: cannot" in err and err.count("\n") == 1
        assert not ran
    finally:
        if mounted:
            subprocess.run(["umount", str(ro)], check=False)


# --------------------------------------------------------------------------- SIGKILL
CHILD = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    import motorlearn.experiments.rundir as rd

    target, point, mode = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
    if mode == "two-renames":
        rd._exchange = lambda a, b: False
    die = lambda: os.kill(os.getpid(), signal.SIGKILL)
    in_swap = []
    real_swap, real_rename, real_rmtree = rd.RunFolder._swap, os.rename, rd._rmtree
    def swap(self):
        in_swap.append(1)
        if point == "before-swap":
            die()
        real_swap(self)
    def rename(a, b):
        if in_swap and point == "between-renames" and ".old-" in str(b):
            real_rename(a, b)
            die()
        real_rename(a, b)
    def rmtree(p):
        if in_swap and point == "after-swap":
            die()
        real_rmtree(p)
    rd.RunFolder._swap, rd.os.rename, rd._rmtree = swap, rename, rmtree
    folder = rd.RunFolder(target, command="test", outputs=("a.txt", "b.txt", "c.txt"))
    with folder as staging:
        for i, n in enumerate(("a.txt", "b.txt", "c.txt")):
            (staging / n).write_text(f"new {n}\\n" * 100)
            if point == "while-writing" and i == 1:
                die()
        folder.commit(seed=2, config={"tag": "new"})
""")


@pytest.mark.parametrize(("point", "mode", "after"), [
    ("while-writing", "exchange", "old"),
    ("before-swap", "exchange", "old"),
    ("after-swap", "exchange", "new"),
    ("between-renames", "two-renames", "old"),
    ("after-swap", "two-renames", "new"),
])
def test_sigkill_during_a_rerun_leaves_one_complete_run(tmp_path, point, mode, after):
    out = tmp_path / "out"
    write_run(out, "old")
    r = subprocess.run([sys.executable, "-c", CHILD, str(out), point, mode], capture_output=True)
    assert r.returncode == -signal.SIGKILL, r.stderr.decode()
    if out.exists():  # a reader finds one complete run (the old or the new), never a mix
        assert run_tag(out) in ("old", "new")
    else:  # only between the two renames of the fallback: the old run sits beside it
        assert point == "between-renames"
    with RunFolder(out, command="t", outputs=OUTPUTS):  # the next run's recovery
        pass
    assert run_tag(out) == after
    assert siblings(out) == [".out.lock"]


def _cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "motorlearn.cli", *args],
                            stdout=kw.pop("stdout", subprocess.PIPE),
                            stderr=subprocess.PIPE, **kw)


def _wait_for_lock(lock: Path, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not (lock.exists() and lock.read_text().startswith(f"pid {proc.pid} ")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout
        time.sleep(0.05)


def test_real_runs_killed_concurrent_and_interrupted(tmp_path):
    """The real command line: SIGKILL mid-run leaves the earlier run intact; of two runs into
    one folder the second is refused naming the first; Ctrl-C of the first exits 130 and
    leaves the earlier run intact."""
    out = tmp_path / "out"
    write_run(out, "old", names=("results.json",))
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    argv = ("reproduce", "--config", str(SHORT), "--out", str(out), "--quiet")
    lock = tmp_path / ".out.lock"

    killed = _cli(*argv)
    _wait_for_lock(lock, killed)
    time.sleep(0.5)  # computing inside the staging folder
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old

    first = _cli(*argv)
    _wait_for_lock(lock, first)
    first.send_signal(signal.SIGSTOP)  # holds the lock while the second one tries
    try:
        second = _cli(*argv)
        _, err2 = second.communicate(timeout=120)
        assert second.returncode == 2
        assert f"is being written by another run (pid {first.pid} on " in err2.decode()
        assert err2.decode().count("\n") == 1
        first.send_signal(signal.SIGINT)  # delivered when it continues
    finally:
        first.send_signal(signal.SIGCONT)
    _, err = first.communicate(timeout=120)
    assert first.returncode == 130, err
    assert err.decode().strip() == ("motorlearn reproduce: interrupted; the output folder was "
                                    "left as it was")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old
    assert siblings(out) == [".out.lock"]  # the killed run's staging folder is gone too


@pytest.mark.slow
def test_real_runs_interrupted_just_after_their_lock_all_exit_130(tmp_path):
    """Interrupted 0 to 0.1 s after taking the lock (loading, configuring, the first
    movements): every run exits 130 with the earlier run intact, none hangs."""
    out = tmp_path / "out"
    write_run(out, "old", names=("results.json",))
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    argv = ("reproduce", "--config", str(SHORT), "--out", str(out), "--quiet")
    for i in range(25):
        proc = _cli(*argv)
        _wait_for_lock(tmp_path / ".out.lock", proc)
        time.sleep(0.004 * i)  # 0 to 0.1 s after the lock
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            pytest.fail(f"run {i} hung after its Ctrl-C")
        assert proc.returncode == 130, (i, err)
        assert {p.name: p.read_bytes() for p in out.iterdir()} == old


# --------------------------------------------------------------------------- full disk
@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs (or, where it cannot be mounted, None: the tests simulate ENOSPC)."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mnt)],
                             capture_output=True).returncode == 0
    yield mnt if mounted else None
    if mounted:
        subprocess.run(["umount", str(mnt)], check=False)


def _fill(mnt: Path, leave: int) -> None:
    st = os.statvfs(mnt)
    with open(mnt / "filler", "ab") as f:
        f.write(b"\0" * max(0, st.f_bavail * st.f_frsize - leave))


def test_a_full_disk_is_refused_before_computing(small_disk, tmp_path, monkeypatch, capsys):
    import motorlearn.experiments.protocol as protocol

    monkeypatch.setattr(protocol, "run_sequential_protocol", lambda *a, **k: 1 / 0)
    root = small_disk or tmp_path
    out = root / "out"
    write_run(out, "old", names=("results.json", "table3.md"))
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    if small_disk:
        _fill(small_disk, 200 * 1024)
    else:
        monkeypatch.setattr(rd.RunFolder, "_check_space", lambda self: (_ for _ in ()).throw(
            OutputFolderError("--out: only 0.20 MiB free on the filesystem of 'out'")))
    assert main(["reproduce", "--config", str(SHORT), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "MiB free on the filesystem of" in err and err.count("\n") == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old
    print(f"nearly full disk: {'a 4 MiB tmpfs' if small_disk else 'simulated'}")


def test_a_disk_filling_up_during_the_run_loses_nothing(small_disk, tmp_path, monkeypatch,
                                                         capsys):
    import motorlearn.experiments.figures as figures

    root = small_disk or tmp_path
    out = root / "out"
    write_run(out, "old", names=("results.json", "table3.md"))
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    real = figures.make_figures

    def fill_then_draw(*a, **k):  # another process fills the disk while the run computes
        if small_disk:
            _fill(small_disk, 60 * 1024)
            return real(*a, **k)
        raise OSError(errno.ENOSPC, "No space left on device", str(a[1]))

    monkeypatch.setattr(figures, "make_figures", fill_then_draw)
    code = main(["reproduce", "--config", str(SHORT), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    print(f"disk filling up: {'a 4 MiB tmpfs, filled' if small_disk else 'simulated ENOSPC'}")
    assert code == 1, err
    assert "No space left on device" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old
    assert sorted(n for n in os.listdir(root) if n not in ("filler", "mnt")) == [".out.lock", "out"]


# --------------------------------------------------------------------------- closed streams
def _closed(fds):
    return lambda: [os.close(fd) for fd in fds]


STREAM_CASES = [
    ("stdout closed", ["--help"], None, subprocess.PIPE, (1,), 0, ""),
    ("stdout is /dev/full", ["--help"], "/dev/full", subprocess.PIPE, (), 1,
     "motorlearn: error: cannot write to standard output ([Errno 28] No space left on device)"),
    ("stdout is a pipe nobody reads", ["--help"], "pipe", subprocess.PIPE, (), 1,
     "motorlearn: error: cannot write to standard output ([Errno 32] Broken pipe)"),
    ("stderr closed, refusal", ["reproduce", "--out", ""], subprocess.PIPE, None, (2,), 2, None),
    ("stderr is /dev/full, refusal", ["reproduce", "--out", ""], subprocess.PIPE, "/dev/full",
     (), 2, None),
    ("both closed, refusal", ["reproduce", "--seed", "x"], None, None, (1, 2), 2, None),
]


@pytest.mark.parametrize(("case", "argv", "stdout", "stderr", "close", "code", "message"),
                         STREAM_CASES, ids=[c[0] for c in STREAM_CASES])
def test_closed_streams(case, argv, stdout, stderr, close, code, message):
    opened = []

    def stream(spec):
        if spec == "/dev/full":
            opened.append(open("/dev/full", "wb"))
            return opened[-1]
        if spec == "pipe":
            r, w = os.pipe()
            os.close(r)  # the reader is gone before anything is written
            opened.append(os.fdopen(w, "wb"))
            return opened[-1]
        return spec

    try:
        p = subprocess.run([sys.executable, "-m", "motorlearn.cli", *argv], stdout=stream(stdout),
                           stderr=stream(stderr), preexec_fn=_closed(close), timeout=120)
    finally:
        for f in opened:
            f.close()
    assert p.returncode == code, (case, p.stderr)
    err = (p.stderr or b"").decode()
    out = (p.stdout or b"").decode()
    assert "Traceback" not in err + out and "Exception ignored" not in err + out
    if message is not None:
        assert err.strip() == message
    assert out == ""  # nothing of the error lands on stdout
