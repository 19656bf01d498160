"""Ctrl-C that is never lost, and never lands inside llvmlite or numba's compiler lock.

Python's own SIGINT handler raises ``KeyboardInterrupt`` wherever the main thread happens to
be. Two places make that harmful in a real run:

- **Inside numba or llvmlite.** Their locks and caches are not safe against an exception
  raised at an arbitrary bytecode. llvmlite runs numba's callbacks (Python code) after it has
  acquired its lock and before it releases it; an interrupt there leaves the lock held by the
  main thread, which then waits in its cleanup for the evaluation threads, which wait for
  that lock: the run hangs for ever. Of 92 runs interrupted just after taking their folder's
  lock (numba is loading the kernels from its cache then), one hung and two crashed with a
  segmentation fault; another such run ended in a ``KeyError`` from numba naming a kernel's
  argument types. With the handler below, 100 of 100 exited 130 (and 160 of 160 with an earlier
  form of it that waited inside all of numba).
- **Inside a finaliser** (a ``__del__`` or a weakref callback; numba's and llvmlite's objects
  have them). The interpreter prints "Exception ignored" and the program carries on as if
  nothing had been pressed: a run the user stopped would go on and replace its output folder.

:func:`catching_interrupts` (used by the command line) installs a handler that *remembers*
the interrupt and raises ``KeyboardInterrupt`` only where it is safe. With a frame of
:data:`ALWAYS_DEFERRING` (llvmlite's binding, the taking and freeing of numba's compiler
lock) on the main thread's stack, it sends itself the signal again every :data:`RETRY_S`
seconds until the main thread has left them. Inside the rest of numba it waits the same way,
but for at most :data:`GRACE_S` seconds, so that a cold compilation (up to two minutes) is
still stopped within seconds; the run ends then, its evaluation threads finishing their
movement first. A compiled kernel runs without the interpreter, so an interrupt takes effect
when it returns. A ``KeyboardInterrupt`` that a finaliser swallowed is not reported as
"Exception ignored" but raised again the same way. As a last guard, a run folder calls
:func:`raise_if_interrupted` before it swaps the new run in, and the command line reports any
error raised after a remembered interrupt as the interrupt. Outside
:func:`catching_interrupts` (a library call, a notebook) nothing changes and
:func:`raise_if_interrupted` is a no-op.

SIGTERM (``kill``, a job scheduler's stop, a closed session) is handled the same way, so that
a run stopped so leaves its output folder as it was and removes its staging folder: it raises
:class:`Terminated`, a ``KeyboardInterrupt``, which the command line reports with exit 143.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from types import FrameType
from typing import Any

__all__ = ["ALWAYS_DEFERRING", "DEFERRING", "GRACE_S", "RETRY_S", "Terminated",
           "catching_interrupts", "interrupted", "interruption", "raise_if_interrupted",
           "run_ended"]

ALWAYS_DEFERRING: dict[str, tuple[str, ...] | None] = {
    "llvmlite.binding": None,
    "numba.core.event": None,
    "numba.core.compiler_lock": ("acquire", "release", "__enter__", "__exit__"),
}
"""Code an interrupt always waits to leave: module (and its submodules) → the functions in
it (None: all). llvmlite's binding to LLVM (its lock, its objects' finalisers), the events
numba's callbacks send from inside that lock, and the taking and freeing of numba's compiler
lock (not the wrapper that holds it during a whole compilation)."""

DEFERRING = ("numba",)
"""Modules an interrupt waits to leave for at most :data:`GRACE_S` seconds: the rest of numba,
whose caches an interrupt can leave inconsistent but whose compilations can take a minute."""

GRACE_S = 2.0
"""Seconds an interrupt waits inside :data:`DEFERRING` before it is raised there."""

RETRY_S = 0.05
"""Seconds between attempts to deliver a deferred (or swallowed) interrupt."""

_state: dict[str, Any] = {"pending": False, "active": False, "timer": None, "since": None,
                          "signal": None}
# guards "active" and "timer" against the retry thread; reentrant, since a SIGINT can run the
# handler in the main thread while that thread holds it
_lock = threading.RLock()


class Terminated(KeyboardInterrupt):
    """The run was stopped by SIGTERM (handled as a Ctrl-C, reported with exit 143)."""


def interruption() -> KeyboardInterrupt:
    """The exception that stands for the signal that arrived: :class:`Terminated` for SIGTERM,
    ``KeyboardInterrupt`` for SIGINT (and when none did)."""
    return Terminated() if _state["signal"] == signal.SIGTERM else KeyboardInterrupt()


def _in(name: str, modules: Iterable[str]) -> str | None:
    """The entry of ``modules`` that module ``name`` is or is inside, or None."""
    return next((m for m in modules if name == m or name.startswith(m + ".")), None)


def _always_deferring(frame: FrameType, name: str) -> bool:
    module = _in(name, ALWAYS_DEFERRING)
    if module is None:
        return False
    functions = ALWAYS_DEFERRING[module]
    return functions is None or frame.f_code.co_name in functions


def _deferring_frames(frame: FrameType | None) -> tuple[bool, bool]:
    """(a frame of :data:`ALWAYS_DEFERRING`, a frame of :data:`DEFERRING`) on the stack
    ending at ``frame``."""
    always = deferring = False
    while frame is not None and not always:
        name = frame.f_globals.get("__name__")
        if isinstance(name, str):
            always = _always_deferring(frame, name)
            deferring = deferring or _in(name, DEFERRING) is not None
        frame = frame.f_back
    return always, deferring


def _resend() -> None:
    with _lock:
        _state["timer"] = None
        if _state["active"]:
            os.kill(os.getpid(), _state["signal"] or signal.SIGINT)


def _retry_later() -> None:
    """Deliver the interrupt again in :data:`RETRY_S` seconds (one retry outstanding)."""
    with _lock:
        if _state["active"] and _state["timer"] is None:
            timer = threading.Timer(RETRY_S, _resend)
            timer.daemon = True
            _state["timer"] = timer
            timer.start()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    if not _state["active"]:  # (a retry delivered as the block ends: already handled)
        return
    _state["pending"] = True
    if _state["signal"] is None:
        _state["signal"] = signum
    always, deferring = _deferring_frames(frame)
    now = time.monotonic()
    if _state["since"] is None:
        _state["since"] = now
    if always or (deferring and now - _state["since"] < GRACE_S):
        _retry_later()
        return
    _state["since"] = None
    raise interruption()


def interrupted() -> bool:
    """Whether a SIGINT or SIGTERM arrived while :func:`catching_interrupts` was active."""
    return _state["pending"]


def run_ended() -> None:
    """The run inside :func:`catching_interrupts` has ended (returned or raised): from now
    until the block ends, SIGINT is ignored and no retry is sent, so none lands in the report
    of how it ended. :func:`interrupted` still tells whether one arrived."""
    with _lock:
        _state["active"] = False
        timer, _state["timer"] = _state["timer"], None
    if timer is not None:
        timer.cancel()


def raise_if_interrupted() -> None:
    """Raise :func:`interruption` if a SIGINT or SIGTERM arrived (even one whose exception a
    finaliser swallowed, or one still waiting to leave numba); otherwise nothing."""
    if _state["pending"]:
        raise interruption()


@contextlib.contextmanager
def catching_interrupts() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM are remembered, kept out of numba and llvmlite,
    and raised again if a finaliser swallows them (see the module docstring).

    Only the main thread can install signal handlers; elsewhere the block changes nothing. A
    signal the process ignores stays ignored (a job a shell script started in the background
    ignores SIGINT: the interrupt is not the process's to take)."""
    handled = [] if threading.current_thread() is not threading.main_thread() else [
        s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not signal.SIG_IGN]
    if not handled:
        yield
        return
    _state["pending"] = False
    _state["since"] = None
    _state["signal"] = None
    _state["active"] = True
    previous_handlers = {s: signal.signal(s, _on_sigint) for s in handled}
    previous_hook = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and _state["pending"]:
            _retry_later()  # raised again once out of the finaliser
            return
        previous_hook(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        run_ended()
        # (signal.signal runs any signal already delivered first, with the handler above,
        # which ignores it now that the block is inactive)
        for s, previous in previous_handlers.items():
            signal.signal(s, previous)
        sys.unraisablehook = previous_hook
        _state["pending"] = False
        _state["signal"] = None
