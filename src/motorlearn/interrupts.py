"""Ctrl-C that is never lost.

Python's own SIGINT handler raises ``KeyboardInterrupt`` wherever the main thread happens to
be. If that is inside a finaliser (a ``__del__`` or a weakref callback; numba's and
llvmlite's objects have them, so it happens in a real run), the interpreter prints
"Exception ignored" and the program carries on as if nothing had been pressed: a run the user
stopped would go on and replace its output folder.

:func:`catching_interrupts` (used by the command line) installs a handler that first
*remembers* the interrupt and then raises as before. A run folder calls
:func:`raise_if_interrupted` before it swaps the new run in, so a remembered interrupt stops
the run there, whatever swallowed the exception. While the handler is installed, a
``KeyboardInterrupt`` swallowed by a finaliser prints nothing (it is raised again at the next
check), so the command line still prints its one line; it also reports any error raised
after a remembered interrupt as the interrupt. Outside :func:`catching_interrupts`
(a library call, a notebook) nothing changes and :func:`raise_if_interrupted` is a no-op.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["catching_interrupts", "interrupted", "raise_if_interrupted"]

_state = {"pending": False}


def _on_sigint(signum: int, frame: Any) -> None:
    _state["pending"] = True
    raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether a SIGINT arrived while :func:`catching_interrupts` was active."""
    return _state["pending"]


def raise_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if a SIGINT arrived (even one whose exception a finaliser
    swallowed); otherwise nothing."""
    if _state["pending"]:
        raise KeyboardInterrupt


@contextlib.contextmanager
def catching_interrupts() -> Iterator[None]:
    """Within the block, SIGINT is remembered as well as raised (see the module docstring).

    Only the main thread can install signal handlers; elsewhere the block changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous_handler = signal.signal(signal.SIGINT, _on_sigint)
    previous_hook = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and _state["pending"]:
            return  # remembered; raised again at the next check
        previous_hook(unraisable)

    sys.unraisablehook = hook
    _state["pending"] = False
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous_handler)
        sys.unraisablehook = previous_hook
        _state["pending"] = False
