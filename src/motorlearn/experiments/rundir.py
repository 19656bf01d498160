"""Run folders that hold exactly one complete run, or are left untouched.

A run writes into ``--out`` (say ``runs/x``) like this:

1. **Checks, before anything is computed.** ``runs/x`` must be a new name, an empty folder, or
   a folder holding an earlier run (its ``manifest.json``, or only the output files the command
   writes); its parent must be a folder this process can create files in, on a filesystem with
   room for the run's files (``min_free_bytes``). Otherwise :class:`OutputFolderError` (the CLI
   exits 2). A disk that fills up during the run is an ``OSError`` at the write (exit 1), with
   ``runs/x`` untouched.
2. **Lock.** ``fcntl.flock`` on ``runs/.x.lock`` (beside the folder, kept between runs); the
   kernel releases it when the holder dies, however it dies. The holder writes its pid, host,
   command and start time into the file; a second run into the same folder is refused with
   :class:`OutputFolderBusy` naming them.
3. **Recovery** (under the lock): whatever an earlier run that was killed left beside the
   folder is repaired: a ``runs/x.old-<pid>`` with no ``runs/x`` is renamed back (a kill
   between the two renames of step 6), any other ``x.old-*`` and every ``x.staging-*`` is
   removed, and hidden temporary files (``.name.XXXX`` of an interrupted atomic write) inside
   ``runs/x`` are deleted.
4. **Staging.** The run writes every file into ``runs/x.staging-<pid>`` (same filesystem, so
   the final renames are cheap and cannot fail for lack of space); a probe file written there
   first proves the location writable.
5. **Manifest.** ``manifest.json``: every file with its size and SHA-256, the command, the seed,
   the SHA-256 of the canonical JSON of the configuration, and the code version (motorlearn's
   version and, from a git checkout, the commit). Files are fsync'ed before the swap.
6. **Swap.** A new ``runs/x`` is one ``rename``. An existing one is exchanged with the staging
   folder by ``renameat2(RENAME_EXCHANGE)`` (Linux): one atomic step, after which the staging
   name holds the old run and is removed. Where the kernel or filesystem does not offer the
   exchange, two renames (``x`` → ``x.old-<pid>``, staging → ``x``), and step 3 repairs a kill
   between them at the next run.

A reader therefore finds in ``runs/x`` the old complete run or the new complete run, never a
mix (with the two-rename fallback, for the instant between the renames, no folder at all). A
run that fails, is interrupted or is killed leaves ``runs/x`` as it was. That includes a
Ctrl-C whose ``KeyboardInterrupt`` a finaliser swallowed: the swap first calls
:func:`motorlearn.interrupts.raise_if_interrupted`.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import hashlib
import json
import os
import shutil
import socket
import stat
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from motorlearn.errors import OutputFolderBusy, OutputFolderError
from motorlearn.interrupts import raise_if_interrupted
from motorlearn.outputs import _fsync_dir, check_output_folder, dumps_json

__all__ = [
    "MANIFEST_NAME",
    "FolderLock",
    "RunFolder",
    "check_out_argument",
    "check_out_path",
    "code_version",
    "config_sha256",
    "file_sha256",
    "verify_manifest",
]

MANIFEST_NAME = "manifest.json"
_PROBE = ".motorlearn-write-probe"


# ----------------------------------------------------------------------------- small helpers
def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def config_sha256(config: Any) -> str:
    """Hex SHA-256 of the canonical JSON (sorted keys, no spaces) of a configuration dict."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=_plain)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _plain(o: Any) -> Any:
    if isinstance(o, tuple | set | frozenset):
        return list(o)
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def code_version() -> dict[str, Any]:
    """motorlearn's version and, when it runs from a git checkout, the commit (and whether the
    work tree had uncommitted changes)."""
    import subprocess

    from motorlearn import __version__

    out: dict[str, Any] = {"motorlearn": __version__, "git_commit": None}
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                                text=True, timeout=5, check=False).stdout.strip()
        if commit:
            out["git_commit"] = commit
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                   cwd=here, capture_output=True, text=True, timeout=5,
                                   check=False).stdout.strip()
            out["git_dirty"] = bool(dirty)
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def _is_temp_name(name: str, outputs: Iterable[str]) -> bool:
    """A hidden temporary file of an interrupted atomic write (``.<output>.XXXX...``)."""
    if name == _PROBE or (name.startswith(".lwpr-") and name.endswith(".tmp")):
        return True
    return name.startswith(".") and any(name.startswith(f".{o}.") for o in outputs)


def _numbered(name: str, prefix: str) -> bool:
    """``name`` is ``prefix`` followed by a pid (what this module creates; nothing else)."""
    return name.startswith(prefix) and name[len(prefix):].isdigit()


# ----------------------------------------------------------------------------- checks
def check_out_argument(out: str | os.PathLike) -> None:
    """The checks every subcommand's ``--out`` gets (the CLI applies them to all):
    :func:`motorlearn.outputs.check_output_folder` (not empty, no NUL byte, a folder, a link to
    one or a new name; not a file, device, FIFO, socket or a link to one)."""
    check_output_folder(out, "--out")


def _stat_or_none(path: Path, raw: str) -> os.stat_result | None:
    """``os.stat(path)``, None if it does not exist; OutputFolderError naming ``--out`` ``raw``
    if it cannot be read."""
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise OutputFolderError(f"--out: cannot use {raw!r}: {exc.strerror}") from None


def check_out_path(out: str | os.PathLike, outputs: Iterable[str] = ()) -> Path:
    """The absolute path of ``--out`` if a run may be written there; else
    :class:`OutputFolderError` naming the path and why. ``outputs``: the file names the
    command writes (a folder holding only those is an earlier run without a manifest)."""
    raw = os.fspath(out)
    check_out_argument(raw)
    path = Path(os.path.abspath(raw))
    if path.is_symlink():  # write where the link points; the link keeps pointing there
        path = Path(os.path.realpath(path))
    if path.parent == path:
        raise OutputFolderError(f"--out: {raw!r} is the filesystem root; name a folder below it")
    st = _stat_or_none(path, raw)
    if st is not None:
        if not stat.S_ISDIR(st.st_mode):
            raise OutputFolderError(f"--out: {raw!r} exists and is not a folder")
        _check_replaceable(path, raw, set(outputs))
    parent = path.parent
    pst = _stat_or_none(parent, raw)
    if pst is not None and not stat.S_ISDIR(pst.st_mode):
        raise OutputFolderError(f"--out: {str(parent)!r} (the parent of {raw!r}) is not a folder")
    return path


def _check_replaceable(path: Path, raw: str, outputs: set[str]) -> None:
    try:
        names = os.listdir(path)
    except OSError as exc:
        raise OutputFolderError(f"--out: cannot list {raw!r}: {exc.strerror}") from None
    if not names or MANIFEST_NAME in names:
        return
    foreign = sorted(n for n in names if n not in outputs and not _is_temp_name(n, outputs))
    if foreign:
        raise OutputFolderError(
            f"--out: {raw!r} is a folder that does not hold a motorlearn run (it contains "
            f"{foreign[0]!r}, no {MANIFEST_NAME}); a run replaces its folder whole, so name a "
            "new or empty folder")


# ----------------------------------------------------------------------------- the swap
RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux renameat2 RENAME_EXCHANGE). False when the kernel,
    the C library or the filesystem does not offer it."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _rmtree(path: Path) -> None:
    if path.is_symlink() or path.is_file():
        with contextlib.suppress(OSError):
            path.unlink()
        return
    shutil.rmtree(path, ignore_errors=True)


# ----------------------------------------------------------------------------- the lock
class FolderLock:
    """The lock of an output folder ``target``: ``fcntl.flock`` on ``.<name>.lock`` beside it
    (kept between runs; the kernel releases it when the holder dies, however it dies). The
    holder writes its pid, host, command and start time into the file; a second holder is
    refused with :class:`OutputFolderBusy` naming them. ``raw``: ``--out`` as given (for
    messages). A context manager: ``with FolderLock(path, raw, "sweep"): ...``."""

    def __init__(self, target: Path, raw: str, command: str) -> None:
        self.path = Path(target).parent / f".{Path(target).name}.lock"
        self.raw = raw
        self.command = command
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock, or raise OutputFolderBusy naming its holder."""
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise OutputFolderError(
                f"--out: cannot create the lock file {str(self.path)!r}: {exc.strerror}"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = ""
            with contextlib.suppress(OSError):
                holder = os.pread(fd, 4096, 0).decode("utf-8", "replace").strip()
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise OutputFolderBusy(
                    f"--out: {self.raw!r} is being written by another run "
                    f"({holder or 'holder unknown'}); wait for it or choose another folder"
                ) from None
            raise OutputFolderError(
                f"--out: cannot lock {str(self.path)!r}: {exc.strerror}") from None
        info = (f"pid {os.getpid()} on {socket.gethostname()}, motorlearn {self.command}, "
                f"started {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}")
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (info + "\n").encode(), 0)
        except OSError as exc:
            os.close(fd)
            raise OutputFolderError(
                f"--out: cannot write the lock file {str(self.path)!r}: {exc.strerror}"
            ) from None
        self._fd = fd

    def release(self) -> None:
        """Release the lock (the file stays)."""
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, 0)
            os.close(self._fd)  # closing releases the flock
            self._fd = None

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


# ----------------------------------------------------------------------------- the run folder
class RunFolder:
    """Context manager around one run's output folder (see the module docstring).

    ``with RunFolder(out, command="reproduce", outputs=FILES) as staging:`` checks ``out``,
    takes the lock, repairs what a killed run left, and gives the staging folder to write
    into; :meth:`commit` writes the manifest and swaps the staging folder in. Leaving the
    block without a commit (an error, Ctrl-C) removes the staging folder and leaves ``out``
    as it was. The lock is released on leaving."""

    def __init__(self, out: str | os.PathLike, *, command: str, outputs: Iterable[str] = (),
                 min_free_bytes: int = 0) -> None:
        self.outputs = tuple(outputs)
        self.min_free_bytes = int(min_free_bytes)
        self.target = check_out_path(out, self.outputs)
        self.raw = os.fspath(out)
        self.command = command
        self.staging = self.target.parent / f"{self.target.name}.staging-{os.getpid()}"
        self._lock = FolderLock(self.target, self.raw, command)
        self.lock_path = self._lock.path
        self.committed = False
        self.manifest: dict[str, Any] | None = None

    # -- entering ------------------------------------------------------------------------
    def __enter__(self) -> Path:
        parent = self.target.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputFolderError(
                f"--out: cannot create {str(parent)!r}: {exc.strerror}") from None
        self._acquire_lock()
        try:
            self._recover()
            # re-check under the lock: another run may have changed the folder meanwhile
            check_out_path(self.target, self.outputs)
            try:
                self.staging.mkdir()
                probe = self.staging / _PROBE
                with open(probe, "wb") as f:
                    f.write(b"motorlearn\n")
                    f.flush()
                    os.fsync(f.fileno())
                probe.unlink()
            except OSError as exc:
                raise OutputFolderError(
                    f"--out: cannot write into {str(parent)!r} (for {self.raw!r}): "
                    f"{exc.strerror}") from None
            self._check_space()
        except BaseException:
            _rmtree(self.staging)
            self._release_lock()
            raise
        return self.staging

    def _check_space(self) -> None:
        """Refuse, before computing, a filesystem without room for the run's files."""
        if self.min_free_bytes <= 0:
            return
        try:
            st = os.statvfs(self.staging)
        except OSError:
            return
        free = st.f_bavail * st.f_frsize
        if free < self.min_free_bytes:
            raise OutputFolderError(
                f"--out: only {free / 2**20:.2f} MiB free on the filesystem of {self.raw!r}; "
                f"the run writes about {self.min_free_bytes / 2**20:.0f} MiB")

    def _acquire_lock(self) -> None:
        self._lock.acquire()

    def _release_lock(self) -> None:
        self._lock.release()

    def _recover(self) -> None:
        """Repair what a killed run left beside and inside the target (under the lock)."""
        parent, name = self.target.parent, self.target.name
        try:
            siblings = sorted(os.listdir(parent))
        except OSError:
            return
        olds = [parent / n for n in siblings if _numbered(n, f"{name}.old-")]
        for n in siblings:
            if _numbered(n, f"{name}.staging-"):
                _rmtree(parent / n)
        if olds and not self.target.exists():
            # killed between "x → x.old" and "staging → x": the old run is the complete one
            os.rename(olds.pop(0), self.target)
        for o in olds:
            _rmtree(o)
        if self.target.is_dir():
            for n in os.listdir(self.target):
                p = self.target / n
                if _is_temp_name(n, self.outputs) and p.is_file():
                    with contextlib.suppress(OSError):
                        p.unlink()
        _fsync_dir(parent)

    # -- committing ----------------------------------------------------------------------
    def commit(self, *, seed: int | None, config: Any, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        """Write ``manifest.json`` into the staging folder and swap it in for the target.

        ``config``: the configuration as a JSON-able dict (hashed, not copied). Returns the
        manifest."""
        files = []
        for p in sorted(self.staging.iterdir()):
            if _is_temp_name(p.name, self.outputs):
                p.unlink()
                continue
            if not p.is_file():
                continue
            with open(p, "rb") as f:
                os.fsync(f.fileno())
            files.append({"name": p.name, "size": p.stat().st_size, "sha256": file_sha256(p)})
        manifest = {
            "command": f"motorlearn {self.command}",
            "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "seed": seed,
            "config_sha256": config_sha256(config),
            "code_version": code_version(),
            "files": files,
            **(extra or {}),
        }
        from motorlearn.experiments.files import atomic_write_text

        atomic_write_text(self.staging / MANIFEST_NAME, dumps_json(manifest, indent=1) + "\n")
        with open(self.staging / MANIFEST_NAME, "rb") as f:
            os.fsync(f.fileno())
        _fsync_dir(self.staging)
        raise_if_interrupted()  # a Ctrl-C swallowed by a finaliser still stops the run here
        self._swap()
        self.committed = True
        self.manifest = manifest
        return manifest

    def _swap(self) -> None:
        target, staging = self.target, self.staging
        if not target.exists():
            os.rename(staging, target)
        elif _exchange(staging, target):
            _fsync_dir(target.parent)
            _rmtree(staging)  # now the old run
        else:
            old = target.parent / f"{target.name}.old-{os.getpid()}"
            os.rename(target, old)
            os.rename(staging, target)
            _fsync_dir(target.parent)
            _rmtree(old)
        _fsync_dir(target.parent)

    # -- leaving -------------------------------------------------------------------------
    def __exit__(self, *exc: object) -> None:
        try:
            if not self.committed:
                _rmtree(self.staging)
        finally:
            self._release_lock()


def verify_manifest(folder: str | os.PathLike) -> dict[str, Any]:
    """Read ``folder/manifest.json`` and check that the folder holds exactly its files, with
    their sizes and SHA-256. Returns the manifest; ``ValueError`` naming the first mismatch."""
    folder = Path(folder)
    manifest = json.loads((folder / MANIFEST_NAME).read_text(encoding="utf-8"))
    listed = {f["name"]: f for f in manifest["files"]}
    present = {p.name for p in folder.iterdir()} - {MANIFEST_NAME}
    if present != set(listed):
        raise ValueError(f"{folder}: files {sorted(present)} differ from the manifest's "
                         f"{sorted(listed)}")
    for name, f in listed.items():
        p = folder / name
        if p.stat().st_size != f["size"] or file_sha256(p) != f["sha256"]:
            raise ValueError(f"{folder}: {name} differs from the manifest")
    return manifest
