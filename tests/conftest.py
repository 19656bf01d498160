"""What every test process needs, whatever started it."""

from __future__ import annotations

import signal


def pytest_configure(config) -> None:
    """SIGINT handled as from a terminal. A shell script that starts the tests in the
    background hands them SIGINT ignored; Python then installs no handler of its own, the
    command line leaves an ignored SIGINT ignored, and so do the command lines the tests start
    (an ignored signal stays ignored across exec). The interrupt tests need what a terminal
    gives."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
