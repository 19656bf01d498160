"""A Ctrl-C is never lost, even when the ``KeyboardInterrupt`` lands in a finaliser.

Python prints "Exception ignored" for an exception raised in ``__del__`` and carries on; a
real run met this in llvmlite's finalisers and went on to replace its output folder. These
tests raise the interrupt inside a finaliser on purpose."""

from __future__ import annotations

import argparse
import os
import signal
import sys

import pytest

from motorlearn import cli
from motorlearn.experiments.rundir import RunFolder
from motorlearn.interrupts import catching_interrupts, interrupted, raise_if_interrupted
from test_rundir import OUTPUTS, run_tag, write_run


class _InterruptedFinaliser:
    """An object whose ``__del__`` receives the SIGINT (and so swallows its exception; had
    the handler run only after ``__del__``, the exception would escape ``del``)."""

    def __del__(self) -> None:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10_000):  # bytecode for the handler to run in
            pass


def swallow_an_interrupt() -> None:
    obj = _InterruptedFinaliser()
    del obj  # the KeyboardInterrupt is raised and swallowed inside __del__


@pytest.fixture
def reported(monkeypatch) -> list[BaseException]:
    """The exceptions Python reports as "Exception ignored" (pytest's own hook replaced)."""
    seen: list[BaseException] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))
    return seen


def test_a_swallowed_interrupt_is_remembered_and_raised_at_the_check(reported):
    before, hook = signal.getsignal(signal.SIGINT), sys.unraisablehook
    with catching_interrupts():
        assert not interrupted()
        raise_if_interrupted()  # nothing pending: no-op
        swallow_an_interrupt()  # no exception escapes the finaliser...
        assert interrupted()  # ...but it is remembered
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
    assert reported == []  # the "Exception ignored" report is silenced
    assert signal.getsignal(signal.SIGINT) is before  # the handler and the hook are restored
    assert sys.unraisablehook is hook
    assert not interrupted()
    raise_if_interrupted()  # outside the block: no-op


def test_without_the_handler_the_interrupt_is_lost(reported):
    """What the fix is for: Python's own handler loses it (and reports it as ignored)."""
    swallow_an_interrupt()
    assert not interrupted()
    raise_if_interrupted()
    assert [type(e) for e in reported] == [KeyboardInterrupt]


def test_other_unraisable_exceptions_are_still_reported(reported):
    class Broken:
        def __del__(self) -> None:
            raise RuntimeError("broken finaliser")

    with catching_interrupts():
        b = Broken()
        del b
    assert [str(e) for e in reported] == ["broken finaliser"]


def test_a_run_folder_is_not_swapped_after_a_swallowed_interrupt(tmp_path):
    out = tmp_path / "out"
    write_run(out, "old")
    with catching_interrupts(), pytest.raises(KeyboardInterrupt):
        folder = RunFolder(out, command="test", outputs=OUTPUTS)
        with folder as staging:
            for n in OUTPUTS:
                (staging / n).write_text(f"new {n}\n" * 100)
            swallow_an_interrupt()
            folder.commit(seed=2, config={"tag": "new"})
    assert run_tag(out) == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "out"]


def test_the_command_line_exits_130_with_one_line(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    write_run(out, "old")

    def add(p: argparse.ArgumentParser) -> None:
        p.add_argument("--out", required=True)

    def run(args: argparse.Namespace) -> int:
        folder = RunFolder(args.out, command="demo", outputs=OUTPUTS)
        with folder as staging:
            for n in OUTPUTS:
                (staging / n).write_text(f"new {n}\n" * 100)
            swallow_an_interrupt()
            folder.commit(seed=2, config={"tag": "new"})
        return 0

    monkeypatch.setitem(cli.SUBCOMMANDS, "demo", cli.Subcommand("demo", "a test", add, run))
    assert cli.main(["demo", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err == "motorlearn demo: interrupted; the output folder was left as it was\n"
    assert run_tag(out) == "old"


def test_an_error_after_a_swallowed_interrupt_is_reported_as_the_interrupt(tmp_path, monkeypatch,
                                                                           capsys):
    """An interrupt inside numba's compiler was swallowed there and surfaced as a KeyError
    from its next lookup: the command line reports what the user did (130), not a bug (1)."""
    out = tmp_path / "out"
    write_run(out, "old")

    def add(p: argparse.ArgumentParser) -> None:
        p.add_argument("--out", required=True)

    def run(args: argparse.Namespace) -> int:
        with RunFolder(args.out, command="demo", outputs=OUTPUTS) as staging:
            (staging / OUTPUTS[0]).write_text("new\n")
            swallow_an_interrupt()
            raise KeyError("(array(float64, 1d, C), float64)")

    monkeypatch.setitem(cli.SUBCOMMANDS, "demo", cli.Subcommand("demo", "a test", add, run))
    assert cli.main(["demo", "--out", str(out)]) == 130
    assert capsys.readouterr().err == ("motorlearn demo: interrupted; the output folder was left "
                                       "as it was\n")
    assert cli.main(["demo", "--out", str(out), "--debug"]) == 130
    err = capsys.readouterr().err
    assert "Traceback" in err and "KeyError" in err  # --debug shows what was raised
    assert err.endswith("motorlearn demo: interrupted; the output folder was left as it was\n")
    assert run_tag(out) == "old"
    # without an interrupt the same error is a bug (exit 1)
    monkeypatch.setattr(sys.modules[__name__], "swallow_an_interrupt", lambda: None)
    assert cli.main(["demo", "--out", str(out)]) == 1
    assert "internal error: KeyError" in capsys.readouterr().err


def test_fit_keeps_its_old_file_after_a_swallowed_interrupt(tmp_path, monkeypatch, capsys):
    """``motorlearn fit --out FILE`` writes its one file atomically, after the check."""
    import motorlearn.memory.fitting as fitting

    data = tmp_path / "curve.csv"
    data.write_text("perturbation,adaptation\n" + "".join(f"1,{0.1 * i}\n" for i in range(8)))
    out = tmp_path / "fit.json"
    out.write_text("old\n")
    real_fit = fitting.fit

    def fit_then_interrupted(*a, **kw):
        result = real_fit(*a, **kw)
        swallow_an_interrupt()
        return result

    monkeypatch.setattr(fitting, "fit", fit_then_interrupted)
    argv = ["fit", "--model", "two_state", "--data", str(data), "--out", str(out)]
    assert cli.main(argv) == 130
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.csv", "fit.json"]
    monkeypatch.setattr(fitting, "fit", real_fit)
    assert cli.main(argv) == 0
    assert '"model": "two_state"' in out.read_text()
