"""`motorlearn sweep` against hostile input, each case a `motorlearn` process: sizes bounded
before anything is built, a scheduler that is not Dask refused within a bounded time, a
foreign or run folder refused untouched, the folder locked while a sweep writes it, a killed
sweep's temporary files removed, bad files and a repeated --set refused with one line.

The servers posing as schedulers run in this process on 127.0.0.1, in threads."""

from __future__ import annotations

import http.server
import os
import signal
import socket
import socketserver
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from motorlearn.errors import ConfigError
from motorlearn.experiments.rundir import FolderLock
from motorlearn.parallel import check_scheduler, default_workers, local_workers

ROOT = Path(__file__).resolve().parents[1]
TINY = Path(__file__).parent / "data" / "sweep_tiny.toml"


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
    """Seconds `motorlearn sweep --help` takes here: importing the package (numba's kernels
    loaded from its cache); a bound of "N s" is N s beyond it (counted twice, for the load of
    a shared machine)."""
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
    code, _, err, _ = _motorlearn("sweep", "--config", str(TINY), "--seeds", "0:1",
                                  "--scheduler", servers[kind], "--out", str(out),
                                  timeout=startup + within)
    _one_line_error(code, err, "--scheduler", servers[kind], named)
    assert "internal error" not in err and "memory" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a lock file


def test_a_scheduler_that_is_not_an_address_is_one_line_and_exit_2(tmp_path, startup):
    code, _, err, _ = _motorlearn("sweep", "--config", str(TINY), "--seeds", "0:1",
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
    code, _, err, _ = _motorlearn("sweep", "--config", str(TINY), "--seeds", "0:1",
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
        code, _, err, _ = _motorlearn("sweep", "--config", str(TINY), "--seeds", "0:1",
                                      "--out", str(out), "--resume", timeout=startup + 60)
    _one_line_error(code, err, "--out", "being written by another run",
                    f"pid {os.getpid()}", "motorlearn sweep --seeds 0:1")
    assert _listing(out) == {"sweep.json": b"{}\n"}


@pytest.mark.slow
def test_a_running_sweep_refuses_a_second_one_on_its_folder(tmp_path, startup):
    out = tmp_path / "o"
    first = subprocess.Popen(
        [sys.executable, "-m", "motorlearn.cli", "sweep", "--config", str(TINY), "--seeds",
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
        code, _, err, _ = _motorlearn("sweep", "--config", str(TINY), "--seeds", "0:200",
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
    code, _, err, _ = _motorlearn("sweep", "--config", str(TINY), "--seeds", "0:1",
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
    code, _, err, _ = _motorlearn("sweep", "--config", str(TINY), "--seeds", "0:1",
                                  "--set", "lwpr.h=0.3,0.5", "--set", "lwpr.h=0.8",
                                  "--out", str(out), timeout=startup + 30)
    _one_line_error(code, err, "--set", "lwpr.h", "twice")
    assert not out.exists()
