"""What a command may write to, written whole or not at all, and as strict JSON.

One rule for every output of the package (the commands' files, the files inside a run folder,
:meth:`motorlearn.lwpr.LWPR.save`):

- **An output file is written only where a regular file is, or nothing is**
  (:func:`check_output_file`). A symbolic link is followed: a link to a regular file (or to a
  new name) has its target written and is kept; a device, FIFO, socket or folder, or a link to
  one, is refused with :class:`~motorlearn.errors.OutputPathError` naming the option and the
  path. A command calls the check on its options before any work; the write checks again.
- **An output folder** (a run folder's ``--out``) is a folder or a new name
  (:func:`check_output_folder`); anything else, a link to anything else included, is refused
  with :class:`~motorlearn.errors.OutputFolderError`.
- **Atomic replacement** (:func:`atomic_write`): a temporary file ``.<name>.XXXX`` in the
  target's folder, fsync'ed, then ``os.replace`` onto the target and the folder fsync'ed; a
  failure at any point removes the temporary file and leaves the target as it was. A new file
  gets the mode an ordinary ``open`` gives (0666 less the umask), a replaced one keeps its mode.
- **Strict JSON** (:func:`dumps_json`, :func:`write_json`): no ``NaN`` or ``Infinity`` tokens,
  which most JSON parsers refuse. A number that is not finite is written as ``null``, and a
  top-level object then gets a ``"nulls"`` entry saying so once, with the count and the first
  paths (:data:`NULLS_KEY`).
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from motorlearn.errors import OutputFolderError, OutputPathError

__all__ = [
    "NULLS_KEY",
    "atomic_write",
    "atomic_write_text",
    "check_output_file",
    "check_output_folder",
    "dumps_json",
    "strict_json",
    "write_json",
]

NULLS_KEY = "nulls"
"""The top-level key of a JSON object that holds nulls standing for non-finite numbers."""

NULLS_MEANING = ("null stands for a number that is not finite: NaN (not measured, or undefined, "
                 "such as a mean over no trials) or an infinity")

_NULL_PATHS_SHOWN = 10


# ----------------------------------------------------------------------------- paths
def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _check_name(raw: str, option: str, what: str) -> None:
    if raw.strip() == "":
        raise OutputPathError(f"{option}: empty path; name the {what} to write")
    if "\0" in raw:
        raise OutputPathError(f"{option}: {raw!r} contains a NUL byte")


def check_output_file(path: str | os.PathLike, option: str = "--out",
                      writer: str = "motorlearn") -> Path:
    """The absolute path of the regular file a write to ``path`` replaces: ``path`` itself if
    it is a regular file or a new name, or the file a symbolic link leads to if that is one
    (the link is kept). Refuses with :class:`OutputPathError` ("``option``: ``path`` is a
    device; ``writer`` writes a regular file ...") a device, FIFO, socket or directory, a
    link to one, a path ending in ``/``, and a path below something that is not a folder.
    The folders leading to a new name need not exist (the caller makes them)."""
    raw = os.fspath(path)
    _check_name(raw, option, "file")
    if raw.endswith(os.sep):
        raise OutputPathError(f"{option}: {raw!r} ends with {os.sep!r} (a folder); name the "
                              "file to write")
    target = Path(os.path.realpath(os.path.abspath(raw)))
    linked = os.path.islink(raw)
    via = f" (the link leads to {str(target)!r})" if linked else ""
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputPathError(f"{option}: cannot use {raw!r}: {exc.strerror}") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputPathError(f"{option}: {raw!r} is {_kind(st.st_mode)}{via}; {writer} writes "
                              "a regular file (a new name or an existing file)")
    if st is None:
        ancestor = target.parent
        while True:
            try:
                ast = os.stat(ancestor)
                break
            except FileNotFoundError:
                ancestor = ancestor.parent
            except OSError as exc:
                raise OutputPathError(f"{option}: cannot use {raw!r}: {exc.strerror}") from None
        if not stat.S_ISDIR(ast.st_mode):
            raise OutputPathError(f"{option}: cannot write {raw!r}: {str(ancestor)!r} is "
                                  f"{_kind(ast.st_mode)}, not a folder")
    return target


def check_output_folder(path: str | os.PathLike, option: str = "--out") -> Path:
    """The absolute path of an output folder ``path`` (not resolved: a link to a folder stays
    a link) if it is a folder, a link to one, or a new name; else :class:`OutputFolderError`
    naming ``option`` and the path: empty, a NUL byte, a regular file, a device, FIFO or socket,
    or a link to any of them (or a dangling link). What a folder may already hold is the run
    folder's own check (:func:`motorlearn.experiments.rundir.check_out_path`)."""
    raw = os.fspath(path)
    try:
        _check_name(raw, option, "folder")
    except OutputPathError as exc:
        raise OutputFolderError(str(exc)) from None
    if os.path.lexists(raw):
        try:
            st = os.stat(raw)
        except OSError as exc:  # a dangling link, a loop of links, no permission
            raise OutputFolderError(f"{option}: cannot use {raw!r}: {exc.strerror}") from None
        if not stat.S_ISDIR(st.st_mode):
            kind = "a regular file" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)
            via = ", through a symbolic link" if os.path.islink(raw) else ""
            raise OutputFolderError(f"{option}: {raw!r} exists and is not a folder (it is "
                                    f"{kind}{via})")
    return Path(os.path.abspath(raw))


# ----------------------------------------------------------------------------- writing
def _umask() -> int:
    """The process umask, read without changing it where Linux tells it (thread-safe)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: str | os.PathLike, write: Callable[[str], None], *, suffix: str = "",
                 option: str = "path", writer: str = "motorlearn") -> Path:
    """Call ``write(tmp_path)`` for a temporary file beside the target of ``path`` (see
    :func:`check_output_file`, with ``option`` and ``writer`` for its message), fsync it and
    move it onto the target. On any error the temporary file is removed and the target is left
    as it was. Returns the target."""
    target = check_output_file(path, option, writer)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix, dir=target.parent)
    try:
        os.fchmod(fd, mode)
        os.close(fd)
        fd = -1
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        os.fsync(fd)
        os.close(fd)
        fd = -1
        os.replace(tmp, target)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_dir(target.parent)
    return target


def atomic_write_text(path: str | os.PathLike, text: str, *, option: str = "path",
                      writer: str = "motorlearn") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write`)."""

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)

    return atomic_write(path, write, option=option, writer=writer)


# ----------------------------------------------------------------------------- strict JSON
def strict_json(obj: Any, default: Callable[[Any], Any] | None = None) -> tuple[Any, list[str]]:
    """``obj`` as plain JSON values (dicts, lists, str, int, float, bool, None), with NumPy
    scalars and arrays converted and every non-finite number replaced by None; and the paths
    (``summary.x[3]``) of those Nones. ``default(o)`` converts any other object (as in
    ``json.dumps``); without it such an object is a TypeError."""
    nulls: list[str] = []
    where: list[str] = []

    def path() -> str:
        return "".join(where).lstrip(".") or "(top level)"

    def conv(o: Any) -> Any:
        if o is None or isinstance(o, str | bool):
            return o
        if isinstance(o, float):
            if math.isfinite(o):
                return float(o)
            nulls.append(path())
            return None
        if isinstance(o, int):
            return int(o)
        if isinstance(o, dict):
            out = {}
            for k, v in o.items():
                where.append(f".{k}")
                out[k] = conv(v)
                where.pop()
            return out
        if isinstance(o, list | tuple):
            out_list = []
            for i, v in enumerate(o):
                where.append(f"[{i}]")
                out_list.append(conv(v))
                where.pop()
            return out_list
        tolist = getattr(o, "tolist", None)  # NumPy scalars and arrays
        if tolist is not None and type(o).__module__ == "numpy":
            return conv(tolist())
        if default is not None:
            return conv(default(o))
        raise TypeError(f"not JSON-serialisable: {type(o).__name__} at {path()}")

    return conv(obj), nulls


def dumps_json(obj: Any, *, indent: int | None = None, sort_keys: bool = False,
               separators: tuple[str, str] | None = None,
               default: Callable[[Any], Any] | None = None) -> str:
    """Strict JSON text of ``obj`` (see :func:`strict_json`); a top-level object holding
    nulls for non-finite numbers gets :data:`NULLS_KEY`: the meaning, the count and the first
    paths. Otherwise the text is ``json.dumps``'s with the same arguments."""
    plain, nulls = strict_json(obj, default)
    if nulls and isinstance(plain, dict):
        if NULLS_KEY in plain:
            raise ValueError(f"the object already has a key {NULLS_KEY!r}")
        plain[NULLS_KEY] = {"meaning": NULLS_MEANING, "count": len(nulls),
                            "first": nulls[:_NULL_PATHS_SHOWN]}
    return json.dumps(plain, indent=indent, sort_keys=sort_keys, separators=separators,
                      allow_nan=False)


def write_json(path: str | os.PathLike, obj: Any, *, indent: int | None = 1,
               default: Callable[[Any], Any] | None = None, option: str = "path",
               writer: str = "motorlearn") -> Path:
    """Write ``obj`` to ``path`` as strict JSON (:func:`dumps_json`, a final newline),
    atomically (:func:`atomic_write`). Returns the file written."""
    return atomic_write_text(path, dumps_json(obj, indent=indent, default=default) + "\n",
                             option=option, writer=writer)
