"""The one parallel engine of motorlearn: Dask distributed.

:func:`dask_client` gives a client on an existing cluster (``scheduler="tcp://host:8786"``) or
on a :class:`distributed.LocalCluster` of this machine's cores that it starts and stops: one
single-threaded worker process per core, bound to 127.0.0.1, no dashboard, LWPR's parallel
kernels limited to one thread per worker (the workers are the parallelism). :func:`run_unordered` submits one task
per item and yields each outcome as it finishes.

Lost workers: a worker process that dies mid-task (killed, out of memory) has its task rerun on
another worker by the scheduler, up to ``distributed.scheduler.allowed-failures`` times
(:data:`ALLOWED_FAILURES` on the clusters started here; an external scheduler keeps its own
setting, Dask's default 3); beyond that the outcome is a :class:`TaskError`. ``retries`` on
submit reruns a task that raised; the sweep's task catches its job's exceptions itself, so a
failing job is recorded once, not retried.

An existing scheduler is checked before the client connects (:func:`check_scheduler`): a
``tcp://`` address must answer Dask's handshake and say it is a scheduler within
:data:`SCHEDULER_TIMEOUT_S`, so that a closed port, a service that is not Dask (whose bytes
distributed would read as a frame length) or a server that never answers is one
:class:`~motorlearn.errors.ConfigError` line instead of a hang.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import socket
import struct
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from motorlearn.errors import ConfigError
from motorlearn.interrupts import raise_if_interrupted

ALLOWED_FAILURES = 3
"""Worker deaths a task may cause before it is declared lost (Dask's default)."""
DEFAULT_RETRIES = 2

POLL_S = 0.05
"""Seconds between two looks at the jobs' progress (and at a pending Ctrl-C) while they run."""
"""Reruns of a task that raised (submit's ``retries``)."""
SCHEDULER_TIMEOUT_S = 5.0
"""Time an existing scheduler has to accept the connection and answer who it is [s]."""
_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_HANDSHAKE_MAX_BYTES = 1 << 16
"""Dask's comm handshake (compression, Python version, pickle protocol) is about 100 bytes."""


@dataclass(frozen=True)
class TaskError:
    """A task that produced no result: it raised, or its workers died too often."""

    error: str


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def local_workers(requested: int | None, n_jobs: int) -> tuple[int, str | None]:
    """Worker processes of a local cluster for ``n_jobs`` jobs: ``requested`` (default: the
    cores, :func:`default_workers`), at most the cores and at most ``n_jobs`` (at least 1);
    and a one-line note when ``requested`` was capped at the cores, else None."""
    cores = default_workers()
    n = cores if requested is None else int(requested)
    note = None
    if n > cores:
        note = (f"--workers {n}: capped at this machine's {cores} core(s) (more worker "
                "processes than cores only compete for them)")
        n = cores
    return max(1, min(n, n_jobs)), note


def _scheduler_error(address: str, why: str) -> ConfigError:
    return ConfigError(f"--scheduler: {address!r} is not a Dask scheduler: {why}")


def _resolve(host: str, port: int, address: str, deadline: float) -> list[Any]:
    """getaddrinfo, given up at ``deadline`` (a name lookup has no timeout of its own)."""
    found: list[Any] = []
    failed: list[BaseException] = []

    def lookup() -> None:
        try:
            found.extend(socket.getaddrinfo(host, port, type=socket.SOCK_STREAM))
        except OSError as exc:
            failed.append(exc)

    t = threading.Thread(target=lookup, daemon=True)
    t.start()
    t.join(max(0.0, deadline - time.monotonic()))
    if t.is_alive():
        raise _scheduler_error(address, f"the name {host!r} did not resolve within "
                                        f"{SCHEDULER_TIMEOUT_S:g} s")
    if failed or not found:
        why = (getattr(failed[0], "strerror", None) or failed[0]) if failed else "no address"
        raise ConfigError(f"--scheduler: cannot resolve the host {host!r} of {address!r}: {why}")
    return found


def _recv_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionResetError("closed")
        buf += chunk
    return bytes(buf)


def _read_handshake(host: str, port: int, address: str, deadline: float) -> None:
    """Connect and read the handshake a Dask comm sends first: an 8-byte little-endian length,
    then that many bytes of frames (a frame count, the frames' lengths, msgpack)."""
    sock: socket.socket | None = None
    failure: OSError | None = None
    for family, kind, proto, _, sockaddr in _resolve(host, port, address, deadline):
        sock = socket.socket(family, kind, proto)
        sock.settimeout(max(0.01, deadline - time.monotonic()))
        try:
            sock.connect(sockaddr)
            break
        except TimeoutError:
            sock.close()
            raise ConfigError(f"--scheduler: cannot connect to {address!r}: no answer within "
                              f"{SCHEDULER_TIMEOUT_S:g} s") from None
        except OSError as exc:  # the name's next address (IPv4 after IPv6), else refused
            sock.close()
            sock = None
            failure = exc
    if sock is None:
        raise ConfigError(f"--scheduler: cannot connect to {address!r}: "
                          f"{getattr(failure, 'strerror', None) or failure}")
    try:
        try:
            head = _recv_exactly(sock, 8, deadline)
            (length,) = struct.unpack("<Q", head)
            if not 16 <= length <= _HANDSHAKE_MAX_BYTES:
                raise _scheduler_error(address, f"it answered {head!r}, not Dask's handshake")
            body = _recv_exactly(sock, length, deadline)
        except TimeoutError:
            raise _scheduler_error(address, f"it accepted the connection but sent no Dask "
                                            f"handshake within {SCHEDULER_TIMEOUT_S:g} s") from None
        except OSError as exc:
            raise _scheduler_error(address, f"it closed the connection without a Dask "
                                            f"handshake ({exc.strerror or exc})") from None
        (n_frames,) = struct.unpack_from("<Q", body)
        if not 1 <= n_frames <= 16 or b"pickle-protocol" not in body:
            raise _scheduler_error(address, f"it answered {head + body[:24]!r}, not Dask's "
                                            "handshake")
    finally:
        sock.close()


def _identity(address: str, deadline: float) -> dict[str, Any]:
    """The ``identity`` of the Dask server at ``address`` (its type: Scheduler, Worker, ...),
    asked through distributed's own comm in a thread of its own (the caller may be inside an
    event loop), given up at ``deadline``."""
    from distributed.comm import connect

    async def ask() -> Any:
        left = max(0.01, deadline - time.monotonic())
        comm = await asyncio.wait_for(connect(address, timeout=left), left)
        try:
            await asyncio.wait_for(comm.write({"op": "identity", "reply": True}),
                                   max(0.01, deadline - time.monotonic()))
            return await asyncio.wait_for(comm.read(), max(0.01, deadline - time.monotonic()))
        finally:
            comm.abort()

    out: list[Any] = []

    def run() -> None:
        try:
            out.append(asyncio.run(ask()))
        except BaseException as exc:  # reported below, in the caller's thread
            out.append(exc)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(max(0.0, deadline - time.monotonic()) + 1.0)
    if t.is_alive() or not out:
        raise _scheduler_error(address, f"it did not say who it is within "
                                        f"{SCHEDULER_TIMEOUT_S:g} s")
    if isinstance(out[0], BaseException):
        exc = out[0]
        raise _scheduler_error(address, " ".join(f"{type(exc).__name__}: {exc}".split())[:300])
    if not isinstance(out[0], dict):
        raise _scheduler_error(address, f"it answered {out[0]!r:.100} to identity")
    return out[0]


def check_scheduler(address: str, timeout: float = SCHEDULER_TIMEOUT_S) -> dict[str, Any]:
    """Refuse, within about ``timeout`` seconds, an address that is not a Dask scheduler
    (:class:`ConfigError`, one line naming it and why); return the scheduler's identity
    (``n_workers``, ...). A ``tcp://`` address (or a bare ``host:port``) gets Dask's handshake
    read first with plain sockets, so that what is not Dask is never handed to distributed's
    reader, then asked for its identity; other schemes (``tls://``, ...) need the security
    settings the client is given, so only their address is checked here (empty identity)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    deadline = time.monotonic() + float(timeout)
    try:
        scheme, loc = parse_address(address)
        host, port = parse_host_port(loc)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"--scheduler: expected an address such as tcp://HOST:8786, got "
                          f"{address!r} ({exc})") from None
    if scheme not in _SCHEMES:
        raise ConfigError(f"--scheduler: {address!r} has the scheme {scheme!r}; a Dask "
                          f"scheduler's address is tcp://HOST:PORT (or {', '.join(_SCHEMES[1:])})")
    if not host or not 0 < int(port) < 65536:
        raise ConfigError(f"--scheduler: expected an address such as tcp://HOST:8786 (a host "
                          f"and a port 1-65535), got {address!r}")
    if scheme != "tcp":
        return {}
    _read_handshake(host, int(port), address, deadline)
    ident = _identity(address, deadline)
    if ident.get("type") != "Scheduler":
        raise _scheduler_error(address, f"it is a Dask {ident.get('type', 'server')!s:.40}, "
                                        "not a scheduler")
    return ident


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, *,
                processes: bool = True) -> Iterator[Any]:
    """A :class:`distributed.Client`: on ``scheduler`` when given, else on a local cluster of
    ``workers`` (default: :func:`default_workers`) single-threaded workers, processes unless
    ``processes=False`` (threads of this process: no start-up cost, for one worker). The local
    cluster is closed on exit, also on Ctrl-C."""
    import dask
    from distributed import Client, LocalCluster

    if workers is not None and workers < 1:
        raise ConfigError(f"--workers: expected a positive integer, got {workers}")
    if scheduler is not None:
        check_scheduler(scheduler)
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"--scheduler: cannot connect to {scheduler!r}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else int(workers)
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
        kwargs: dict[str, Any] = {}
        if processes:
            # LWPR's threads inside each worker would compete with the other workers
            kwargs["env"] = {"MOTORLEARN_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
            kwargs["death_timeout"] = "30s"  # orphaned workers exit if this process is killed
            kwargs["preload"] = ["motorlearn.parallel._worker"]  # Ctrl-C is the client's
        # no dashboard; the scheduler's HTTP endpoint (health, metrics) on a free local port,
        # so that several clusters on one machine do not compete for 8787
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes,
                               host="127.0.0.1", dashboard_address=None,
                               scheduler_kwargs={"dashboard": False,
                                                 "dashboard_address": "127.0.0.1:0"},
                               silence_logs=logging.ERROR, **kwargs)
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()


def run_unordered(client: Any, fn: Callable[..., Any], items: Sequence[tuple[Any, ...]], *,
                  retries: int = DEFAULT_RETRIES, name: str = "job",
                  reraise: bool = False) -> Iterator[tuple[int, Any]]:
    """Run ``fn(*item)`` for every item on the cluster; yield ``(index, result)`` as each
    finishes, ``result`` a :class:`TaskError` for a task that raised (after ``retries``) or
    whose workers kept dying. With ``reraise``, a task's exception is raised here instead
    (its own type; :class:`~motorlearn.errors.RunFailed` for a lost task). Closing the
    iterator (or Ctrl-C) cancels what has not finished."""
    for batch in run_batches(client, fn, items, retries=retries, name=name, reraise=reraise):
        yield from batch


def run_batches(client: Any, fn: Callable[..., Any], items: Sequence[tuple[Any, ...]], *,
                retries: int = DEFAULT_RETRIES, name: str = "job",
                reraise: bool = False) -> Iterator[list[tuple[int, Any]]]:
    """As :func:`run_unordered`, but yields the outcomes that finished together as one list
    (so that a consumer writing a file after each finds fewer writes when jobs are short)."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    futures = [client.submit(fn, *item, key=f"{name}-{i}-{token}", pure=False, retries=retries)
               for i, item in enumerate(items)]
    index = {f.key: i for i, f in enumerate(futures)}
    pending = as_completed(futures)
    try:
        while not pending.is_empty():
            done = pending.next_batch(block=False)
            if not done:  # (a Ctrl-C is acted on while the jobs run, not at the next one's end)
                raise_if_interrupted()
                time.sleep(POLL_S)
                continue
            batch = []
            for fut in done:
                if fut.status == "finished":
                    out = fut.result()
                else:
                    exc = fut.exception()
                    text = " ".join(f"{type(exc).__name__}: {exc}".split())[:500]
                    if reraise:
                        from distributed import KilledWorker

                        from motorlearn.errors import RunFailed

                        if isinstance(exc, KilledWorker):
                            raise RunFailed(f"{name} {index[fut.key]}: its worker processes "
                                            f"died {ALLOWED_FAILURES + 1} times: {text}")
                        raise exc
                    out = TaskError(text)
                fut.release()
                batch.append((index[fut.key], out))
            yield batch
    finally:
        with contextlib.suppress(Exception):
            client.cancel([f for f in futures if not f.done()])
