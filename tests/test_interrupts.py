"""A Ctrl-C is never lost, never lands inside llvmlite or numba's compiler lock, and inside
the rest of numba only after a grace period.

Python prints "Exception ignored" for an exception raised in ``__del__`` and carries on; a
real run met this in llvmlite's finalisers and went on to replace its output folder. An
interrupt raised while llvmlite was taking its lock left it held and the run hung for ever. These tests raise the interrupt inside a finaliser, inside a frame of a deferring
package and inside llvmlite's real lock on purpose."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time

import pytest

from motorlearn import cli, interrupts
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


def _spin_until_interrupted(limit_s: float = 10.0) -> float:
    """Run bytecode until a KeyboardInterrupt arrives; the seconds it took (fails after
    ``limit_s``)."""
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        while time.monotonic() - t0 < limit_s:
            pass
    return time.monotonic() - t0


@pytest.fixture
def no_retry(monkeypatch) -> None:
    """Retries far in the future, so a test sees only the checks."""
    monkeypatch.setattr(interrupts, "RETRY_S", 3600.0)


@pytest.fixture
def reported(monkeypatch) -> list[BaseException]:
    """The exceptions Python reports as "Exception ignored" (pytest's own hook replaced)."""
    seen: list[BaseException] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))
    return seen


def test_a_swallowed_interrupt_is_remembered_and_raised_at_the_check(reported, no_retry):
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


def test_a_swallowed_interrupt_is_raised_again_soon(reported):
    with catching_interrupts():
        swallow_an_interrupt()
        took = _spin_until_interrupted()
    assert took < 5.0  # (RETRY_S = 0.05 s; generous for a loaded machine)
    assert reported == []


def _in_a_frame_of(where: str, body):
    """``body()`` called from function ``where`` = "module:function"."""
    module, function = where.split(":")
    code = compile(f"def {function}(body):\n    return body()\n", f"<{module}>", "exec")
    namespace = {"__name__": module}
    exec(code, namespace)
    return namespace[function](body)


def _interrupt_and_spin(seconds: float, finished: list) -> None:
    os.kill(os.getpid(), signal.SIGINT)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        pass
    finished.append(True)


@pytest.mark.parametrize("module", ["numba.core._a_test_module:compile",
                                    "numba.core.compiler_lock:acquire",
                                    "numba.core.event:broadcast",
                                    "llvmlite.binding._a_test_module:call"])
def test_an_interrupt_inside_numba_or_llvmlite_waits_until_the_frame_returns(module):
    finished: list = []
    with catching_interrupts():
        try:  # 0.5 s: ~10 retries, inside the grace period
            _in_a_frame_of(module, lambda: _interrupt_and_spin(0.5, finished))
        except KeyboardInterrupt:
            pytest.fail(f"the interrupt was raised inside {module}")
        assert finished == [True] and interrupted()
        _spin_until_interrupted()  # raised once the frame has returned


@pytest.mark.parametrize(("module", "raised_inside"), [
    ("numba.core._a_test_module:compile", True),  # a long compilation: stopped after the grace
    # the wrapper that holds numba's compiler lock for a whole compilation: the same
    ("numba.core.compiler_lock:_acquire_compile_lock", True),
    ("numba.core.compiler_lock:acquire", False),  # never while taking or freeing the lock,
    ("numba.core.compiler_lock:__exit__", False),
    ("llvmlite.binding._a_test_module:call", False),  # nor inside llvmlite
])
def test_past_the_grace_an_interrupt_is_raised_inside_numba_but_not_its_locks(
        monkeypatch, module, raised_inside):
    monkeypatch.setattr(interrupts, "GRACE_S", 0.2)
    finished: list = []
    with catching_interrupts():
        t0 = time.monotonic()
        try:
            _in_a_frame_of(module, lambda: _interrupt_and_spin(1.5, finished))
            inside = False
        except KeyboardInterrupt:
            inside = True
        took = time.monotonic() - t0
        if not inside:
            _spin_until_interrupted()
    assert inside is raised_inside
    if raised_inside:
        assert 0.2 <= took < 1.5 and finished == []
    else:
        assert finished == [True]


def test_an_interrupt_in_llvmlites_lock_callback_leaves_the_lock_free(monkeypatch):
    """llvmlite acquires its lock, then runs the registered callbacks (numba's timers among
    them); an exception from a callback skips the release. With Python's handler the lock is
    left held by the main thread (a run's evaluation threads then wait for it for ever); with
    the handler, the interrupt comes after the llvmlite call, with the lock released."""
    from llvmlite import binding as llvm
    from llvmlite.binding import ffi

    def acquired() -> None:
        if armed:
            armed.clear()
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(100_000):  # bytecode for the handler to run in
                pass

    def released() -> None:
        pass

    def lock_is_free() -> bool:
        got = []

        def probe() -> None:
            ok = ffi.lib._lock._lock.acquire(timeout=2.0)
            if ok:
                ffi.lib._lock._lock.release()
            got.append(ok)

        t = threading.Thread(target=probe)
        t.start()
        t.join()
        return got[0]

    monkeypatch.setattr(interrupts, "GRACE_S", 0.0)  # llvmlite is deferred whatever the grace
    ffi.register_lock_callback(acquired, released)
    try:
        armed = [True]  # without the handler: the interrupt escapes the callback
        with pytest.raises(KeyboardInterrupt):
            llvm.get_process_triple()
        assert not lock_is_free()
        ffi.lib._lock._lock.release()  # (mend what Python's handler broke)
        assert lock_is_free()

        armed = [True]
        with catching_interrupts():
            try:
                triple = llvm.get_process_triple()  # completes
            except KeyboardInterrupt:
                ffi.lib._lock._lock.release()
                pytest.fail("the interrupt was raised inside llvmlite's lock callback")
            assert triple and interrupted()
            _spin_until_interrupted()
        assert lock_is_free()
    finally:
        ffi.unregister_lock_callback(acquired, released)


def test_an_ignored_sigint_stays_ignored():
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with catching_interrupts():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)
            assert not interrupted()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)


class _TimedLock:
    """The module's lock, refusing to wait more than 2 s (a deadlock fails, not hangs)."""

    def __init__(self, lock) -> None:
        self._lock = lock

    def __enter__(self) -> None:
        if not self._lock.acquire(timeout=2.0):
            raise RuntimeError("the interrupt handler waited for a lock its thread holds")

    def __exit__(self, *exc) -> None:
        self._lock.release()


def test_a_sigint_while_the_main_thread_holds_the_lock_does_not_deadlock(monkeypatch):
    """The handler runs in the main thread, which may be inside the module's own lock (a
    second Ctrl-C while the first is being deferred)."""
    monkeypatch.setattr(interrupts, "_lock", _TimedLock(interrupts._lock))

    def body() -> None:
        with interrupts._lock:
            _interrupt_and_spin(0.2, [])

    with catching_interrupts():
        _in_a_frame_of("numba.core._a_test_module:compile", body)
        _spin_until_interrupted()


def test_no_interrupt_is_retried_after_the_run_ended_or_the_block():
    before = signal.getsignal(signal.SIGINT)
    with catching_interrupts():
        swallow_an_interrupt()
        interrupts.run_ended()
        try:
            time.sleep(0.3)  # retries would have arrived
        except KeyboardInterrupt:
            pytest.fail("an interrupt was retried after the run ended")
        assert interrupted()
    time.sleep(0.3)
    assert signal.getsignal(signal.SIGINT) is before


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


def test_a_run_folder_is_not_swapped_after_a_swallowed_interrupt(tmp_path, no_retry):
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


def _add_out(p: argparse.ArgumentParser) -> None:
    """The options of the test subcommands: an output folder."""
    p.add_argument("--out", required=True)


def test_the_command_line_exits_130_with_one_line(tmp_path, monkeypatch, capsys, no_retry):
    out = tmp_path / "out"
    write_run(out, "old")

    def run(args: argparse.Namespace) -> int:
        folder = RunFolder(args.out, command="demo", outputs=OUTPUTS)
        with folder as staging:
            for n in OUTPUTS:
                (staging / n).write_text(f"new {n}\n" * 100)
            swallow_an_interrupt()
            folder.commit(seed=2, config={"tag": "new"})
        return 0

    monkeypatch.setitem(cli.SUBCOMMANDS, "demo", cli.Subcommand("demo", "a test", _add_out, run))
    assert cli.main(["demo", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err == "motorlearn demo: interrupted; the output folder was left as it was\n"
    assert run_tag(out) == "old"


def test_an_error_after_a_swallowed_interrupt_is_reported_as_the_interrupt(tmp_path, monkeypatch,
                                                                           capsys):
    """A run interrupted inside numba once ended in a KeyError from numba: the command line
    reports what the user did (130), not a bug (1)."""
    out = tmp_path / "out"
    write_run(out, "old")

    def run(args: argparse.Namespace) -> int:
        with RunFolder(args.out, command="demo", outputs=OUTPUTS) as staging:
            (staging / OUTPUTS[0]).write_text("new\n")
            swallow_an_interrupt()
            raise KeyError("(array(float64, 1d, C), float64)")

    monkeypatch.setitem(cli.SUBCOMMANDS, "demo", cli.Subcommand("demo", "a test", _add_out, run))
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


def test_fit_keeps_its_old_file_after_a_swallowed_interrupt(tmp_path, monkeypatch, capsys,
                                                             no_retry):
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
