"""Ctrl-C and SIGTERM: remembered by a flag, acted on at the run's own boundaries.

As CPython's signal documentation recommends ("Note on Signal Handlers and Exceptions"), the
handler :func:`catching_interrupts` installs (the command line does) only sets a flag. The
code checks it with :func:`raise_if_interrupted` at the boundaries it already has: the start
of every movement (:func:`motorlearn.loop.run_movement`, so every trial, epoch and evaluation),
every batch of a sweep's jobs, every evaluation of a fit's objective, and the commit of a run
folder, which is never swapped in after an interrupt. So an interrupted run stops within one
movement (a 20 s movement runs in about 0.1 s), never between two statements that must go
together, and leaves its earlier output as it was. A compiled movement runs without the GIL;
the handler runs when the main thread next executes Python.

A second Ctrl-C (or SIGTERM) while the first is still pending raises at once, wherever the main
thread is: the way out of a stretch of code that has no boundary.

SIGTERM (``kill``, a job scheduler's stop, a closed session) is handled like Ctrl-C and raised
as :class:`Terminated`, a ``KeyboardInterrupt``, which the command line reports with exit 143
(130 for Ctrl-C). Outside :func:`catching_interrupts` (a library call, a notebook) nothing
changes and :func:`raise_if_interrupted` is a no-op.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any

__all__ = ["Terminated", "catching_interrupts", "interrupted", "interruption",
           "raise_if_interrupted", "run_ended"]

_state: dict[str, Any] = {"pending": False, "active": False, "signal": None}


class Terminated(KeyboardInterrupt):
    """The run was stopped by SIGTERM (handled as a Ctrl-C, reported with exit 143)."""


def interruption() -> KeyboardInterrupt:
    """The exception that stands for the signal that arrived: :class:`Terminated` for SIGTERM,
    ``KeyboardInterrupt`` for SIGINT (and when none did)."""
    return Terminated() if _state["signal"] == signal.SIGTERM else KeyboardInterrupt()


def _on_signal(signum: int, frame: FrameType | None) -> None:
    if not _state["active"]:  # (the run has ended: how it ended is being reported)
        return
    if _state["pending"]:  # asked twice: stop here
        raise interruption()
    _state["pending"] = True
    _state["signal"] = signum


def interrupted() -> bool:
    """Whether a SIGINT or SIGTERM arrived while :func:`catching_interrupts` was active."""
    return _state["pending"]


def run_ended() -> None:
    """The run inside :func:`catching_interrupts` has ended (returned or raised): from now
    until the block ends, a signal changes nothing, so none lands in the report of how it
    ended. :func:`interrupted` still tells whether one arrived."""
    _state["active"] = False


def raise_if_interrupted() -> None:
    """Raise :func:`interruption` if a SIGINT or SIGTERM arrived; otherwise nothing."""
    if _state["pending"]:
        raise interruption()


@contextlib.contextmanager
def catching_interrupts() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM set the flag that :func:`raise_if_interrupted`
    checks (see the module docstring).

    Only the main thread can install signal handlers; elsewhere the block changes nothing. A
    signal the process ignores stays ignored (a job a shell script started in the background
    ignores SIGINT: the interrupt is not the process's to take)."""
    handled = [] if threading.current_thread() is not threading.main_thread() else [
        s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not signal.SIG_IGN]
    if not handled:
        yield
        return
    _state.update(pending=False, signal=None, active=True)
    previous = {s: signal.signal(s, _on_signal) for s in handled}
    try:
        yield
    finally:
        run_ended()
        for s, handler in previous.items():
            signal.signal(s, handler)
        _state.update(pending=False, signal=None)
