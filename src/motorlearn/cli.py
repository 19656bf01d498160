"""Command-line interface: ``motorlearn <subcommand>``.

One error path for every subcommand. A subcommand is a :class:`Subcommand` in
:data:`SUBCOMMANDS`: a function adding its arguments and a function running it, which returns
an exit code (0) or raises a named error; :func:`main` turns each error into the same output
and exit code for all of them:

=================================================  ====  ==========================================
raised                                             exit  printed on stderr
=================================================  ====  ==========================================
usage error (argparse), ``ConfigError`` (also      2     one line naming the key or path and the
``InfeasibleConfig``), ``OutputPathError`` (also         value; nothing was run or written
``OutputFolderError``)
``PlantDiverged``, ``RunFailed``, ``OSError``      1     one paragraph with the cause; ``--out``
(a full disk), ``MemoryError``                           is left as it was
any other exception (a bug)                        1     one paragraph; the traceback with
                                                         ``--debug``
``KeyboardInterrupt`` (Ctrl-C, SIGINT)             130   one line; ``--out`` is left as it was
``Terminated`` (SIGTERM)                           143   one line; ``--out`` is left as it was
=================================================  ====  ==========================================

Exit 1 also ends a run whose output was written but part of which failed: ``compare`` raises
``RunFailed`` after writing its folder (``comparison.json`` lists the failed runs), and
``sweep`` returns 1 when some jobs failed or were refused as infeasible (their rows say why).
The README's table of exit codes gives the meaning of each code for each subcommand.

A Ctrl-C or SIGTERM sets a flag that the run checks at its boundaries (every movement, every
batch of jobs, every evaluation of a fit, the commit of a run folder; :mod:`motorlearn.interrupts`),
so it is never lost and never breaks a run between two statements that belong together; any
error raised after it is reported as the interrupt (exit 130, or 143 for SIGTERM), since the
user asked the run to stop.

``--debug`` adds the traceback to any of them. A closed or failing standard output or error
(``>&-``, a closed pipe, ``/dev/full``) never gives a traceback: output that cannot be written
is dropped, and a run that could not print its summary exits 1 (its files are complete).
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import sys
import textwrap
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from motorlearn.errors import (
    ConfigError,
    MotorlearnError,
    OutputPathError,
    PlantDiverged,
    RunFailed,
)
from motorlearn.interrupts import (
    Terminated,
    catching_interrupts,
    interrupted,
    interruption,
    run_ended,
)

__all__ = ["SUBCOMMANDS", "Subcommand", "UsageError", "build_parser", "classify", "main"]

PROG = "motorlearn"


class UsageError(Exception):
    """A command line argparse refused (the message is argparse's, one line)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse's hook: raise instead of exiting
        raise UsageError(f"{self.prog}: error: {message} (see {self.prog} --help)")


@dataclass(frozen=True)
class Subcommand:
    """One ``motorlearn <name>``: ``add_arguments(parser)`` declares its options, ``run(args)``
    runs it and returns the exit code (0) or raises a named error (see the module docstring)."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int | None]


# ----------------------------------------------------------------------------- subcommands
def _add_run_options(p: argparse.ArgumentParser, out: str) -> None:
    """The options reproduce and compare share: configuration, run folder, progress, limits."""
    p.add_argument("--config", type=str, default=None, help="TOML configuration file")
    p.add_argument("--out", type=str, default=out, help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--force", action="store_true",
                   help="run a configuration above the count or run-time limits anyway")


def _add_reproduce(p: argparse.ArgumentParser) -> None:
    _add_run_options(p, "runs/lonini2009")
    p.add_argument("--seed", type=int, default=None, help="random seed (overrides the config)")


def _lazy(module: str, name: str) -> Callable[[Any], Any]:
    """``module.name(arg)``, imported at the call: a subcommand's code is imported only when
    that subcommand runs (or, for its options, when the parser is built)."""

    def call(arg: Any) -> Any:
        return getattr(importlib.import_module(module), name)(arg)

    call.__name__ = f"{module}.{name}"
    return call


def _add_compare(p: argparse.ArgumentParser) -> None:
    _add_run_options(p, "runs/compare")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (overrides the config)")
    p.add_argument("--architectures", type=str, default=None,
                   help="comma-separated architectures (overrides the config's list; plugins "
                   "of the motorlearn.models entry points included)")


SUBCOMMANDS: dict[str, Subcommand] = {
    s.name: s for s in (
        Subcommand("reproduce", "reproduce Lonini et al. (2009): Table 3 and Figures 2-5",
                   _add_reproduce, _lazy("motorlearn.experiments.reproduce", "run_from_cli")),
        Subcommand("compare", "compare LWPR with MOSAIC, HMM-MOSAIC and a global network on "
                   "the same arm", _add_compare,
                   _lazy("motorlearn.experiments.compare", "run_from_cli")),
        Subcommand("sweep", "run a job over seeds and a grid of parameters on a Dask cluster, "
                   "with statistics", _lazy("motorlearn.sweep.cli", "add_arguments"),
                   _lazy("motorlearn.sweep.cli", "run_from_cli")),
        Subcommand("fit", "fit a trial-level memory model (single_state, two_state, coin) to a "
                   "per-trial curve by maximum likelihood",
                   _lazy("motorlearn.memory.cli", "add_fit_arguments"),
                   _lazy("motorlearn.memory.cli", "run_fit")),
        Subcommand("phenomena", "run every architecture on the classic adaptation paradigms; "
                   "write a scorecard",
                   _lazy("motorlearn.paradigms.cli", "add_phenomena_arguments"),
                   _lazy("motorlearn.paradigms.cli", "run_phenomena")),
        Subcommand("run", "run one paradigm file on one model, with its measures",
                   _lazy("motorlearn.paradigms.cli", "add_run_arguments"),
                   _lazy("motorlearn.paradigms.cli", "run_run")),
    )
}
"""Every subcommand, by name. Adding one is adding an entry here."""


def build_parser() -> argparse.ArgumentParser:
    from motorlearn import __version__

    parser = _Parser(
        prog=PROG,
        description="Simulate acquisition and retention of internal models of arm dynamics.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{" + ",".join(SUBCOMMANDS) + "}")
    for s in SUBCOMMANDS.values():
        p = sub.add_parser(s.name, help=s.help)
        s.add_arguments(p)
        p.add_argument("--debug", action="store_true",
                       help="print the traceback of an error (for reporting bugs)")
    return parser


# ----------------------------------------------------------------------------- streams
class _Tolerant(io.TextIOBase):
    """A text stream that drops what it cannot write (a closed pipe, a full device) and
    remembers the first error, instead of raising it in the middle of a run."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.failed: BaseException | None = None

    def write(self, s: str) -> int:
        if self.failed is None:
            try:
                self._stream.write(s)
            except (OSError, ValueError) as exc:
                self.failed = exc
        return len(s)

    def flush(self) -> None:
        if self.failed is None:
            try:
                self._stream.flush()
            except (OSError, ValueError) as exc:
                self.failed = exc

    def writable(self) -> bool:
        return True

    def isatty(self) -> bool:
        try:
            return bool(self._stream.isatty())
        except (OSError, ValueError, AttributeError):
            return False

    @property
    def encoding(self) -> str:  # type: ignore[override]
        return getattr(self._stream, "encoding", None) or "utf-8"

    def fileno(self) -> int:
        return self._stream.fileno()


def _ensure_std_fds() -> None:
    """Give a closed fd 0, 1 or 2 /dev/null, so that no file the run opens lands on it and
    nothing written to it fails."""
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            try:
                new = os.open(os.devnull, os.O_RDWR)
            except OSError:
                continue
            if new != fd:
                os.dup2(new, fd)
                os.close(new)
    if sys.stdout is None:
        sys.stdout = open(1, "w", closefd=False)
    if sys.stderr is None:
        sys.stderr = open(2, "w", closefd=False)


def _silence_fd(fd: int) -> None:
    """After a write error, point fd at /dev/null so that the interpreter's final flush of
    what is still buffered does not print an "Exception ignored" message."""
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, fd)
        os.close(null)
    except OSError:
        pass


def _close_progress_bars() -> None:
    """Close the progress bars a failed run left open, so that the message starts on a clean
    line (and no bar is redrawn after it when the interpreter exits)."""
    tqdm = sys.modules.get("tqdm.std")
    bars = getattr(getattr(tqdm, "tqdm", None), "_instances", None)
    for bar in list(bars or ()):
        try:
            bar.close()
        except Exception:  # a bar that cannot close must not hide the error
            pass


def _say(stream: Any, text: str) -> None:
    try:
        stream.write(text + "\n")
        stream.flush()
    except (OSError, ValueError):
        pass


# ----------------------------------------------------------------------------- the error path
def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _paragraph(text: str) -> str:
    return textwrap.fill(" ".join(text.split()), width=96, break_on_hyphens=False)


def _describe_os_error(exc: OSError) -> str:
    what = exc.strerror or type(exc).__name__
    where = f" ({exc.filename})" if exc.filename else ""
    return f"{what}{where}"


def classify(exc: BaseException, command: str) -> tuple[int, str]:
    """The exit code and the message of an error that ended ``command`` (the table of the
    module docstring)."""
    if isinstance(exc, UsageError):
        return 2, _one_line(exc)
    if isinstance(exc, ConfigError | OutputPathError):
        return 2, f"{command}: error: {_one_line(exc)}"
    if isinstance(exc, Terminated):
        return 143, f"{command}: terminated (SIGTERM); the output folder was left as it was"
    if isinstance(exc, KeyboardInterrupt):
        return 130, f"{command}: interrupted; the output folder was left as it was"
    if isinstance(exc, SystemExit):
        return (exc.code if isinstance(exc.code, int) else 1), ""
    if isinstance(exc, PlantDiverged):
        text = (f"{command}: the run failed: the simulated arm diverged: {exc}. The PD loop "
                "passed the stability check before the run, so the learned feed-forward "
                "(or the object switching) drove it unstable; smaller gains or a longer "
                "update period may help. The output folder was left as it was.")
    elif isinstance(exc, RunFailed):
        text = f"{command}: {exc}"
    elif isinstance(exc, MemoryError):
        text = (f"{command}: the run failed: out of memory (the estimate made before the run "
                "was too low, or other processes took the memory). The output folder was left "
                "as it was.")
    elif isinstance(exc, OSError):
        text = (f"{command}: the run failed: {_describe_os_error(exc)}. Nothing of this run was "
                "kept and the output folder was left as it was (a run is written beside it and "
                "swapped in only when complete).")
    elif isinstance(exc, MotorlearnError):
        text = f"{command}: the run failed: {type(exc).__name__}: {exc}"
    else:
        return 1, _paragraph(
            f"{command}: internal error: {type(exc).__name__}: {exc}. This is a bug in "
            "motorlearn; rerun with --debug for the traceback and report it. The output "
            "folder was left as it was.")
    return 1, _paragraph(text)


def _run(argv: list[str], err: Any) -> int:
    debug = "--debug" in argv
    command = PROG
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:  # --help, --version
            return exc.code if isinstance(exc.code, int) else 0
        command = f"{PROG} {args.command}"
        if isinstance(getattr(args, "out", None), str):  # every subcommand's --out
            from motorlearn.experiments.rundir import check_out_argument

            check_out_argument(args.out)
        code = SUBCOMMANDS[args.command].run(args)
        run_ended()
        return 0 if code is None else int(code)
    except BaseException as exc:  # the one place errors become exit codes
        run_ended()  # (no later signal changes the report below)
        _close_progress_bars()
        # Any error raised after a Ctrl-C is reported as the interrupt: the user asked the run
        # to stop, and what breaks on its way out is not a bug to report. --debug still shows
        # the traceback of what was raised.
        code, text = classify(interruption() if interrupted() else exc, command)
        if debug:
            _say(err, "".join(traceback.format_exception(exc)).rstrip())
        elif code == 1 and "--debug" not in text:
            text = _paragraph(text + " (--debug shows the traceback.)")
        if text:
            _say(err, text)
        return code


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``motorlearn`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    _ensure_std_fds()
    real_out, real_err = sys.stdout, sys.stderr
    out, err = _Tolerant(real_out), _Tolerant(real_err)
    sys.stdout, sys.stderr = out, err
    try:
        with catching_interrupts():
            code = _run(argv, err)
        out.flush()
        err.flush()
    finally:
        sys.stdout, sys.stderr = real_out, real_err
    if err.failed is not None:
        _silence_fd(2)
    if out.failed is not None:
        _silence_fd(1)
        if code == 0:
            if err.failed is None:
                _say(real_err, f"{PROG}: error: cannot write to standard output "
                               f"({_one_line(out.failed)})")
            code = 1
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
