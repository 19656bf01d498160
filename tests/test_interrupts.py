"""Ctrl-C and SIGTERM set a flag, and the run stops at its next boundary: never lost, never
raised between two statements, the earlier output left as it was.

The signals are sent to this process itself; inside :func:`catching_interrupts` the handler
runs in the main thread at the next bytecode, and must raise nothing there."""

from __future__ import annotations

import argparse
import os
import signal
import time

import numpy as np
import pytest

from motorlearn import cli
from motorlearn.experiments.rundir import RunFolder
from motorlearn.interrupts import (
    Terminated,
    catching_interrupts,
    interrupted,
    raise_if_interrupted,
    run_ended,
)
from test_rundir import OUTPUTS, run_tag, write_run


def press_ctrl_c(sig: int = signal.SIGINT) -> None:
    """Send ``sig`` to this process and let its handler run (it runs at the next bytecode)."""
    os.kill(os.getpid(), sig)
    for _ in range(1000):
        pass


def test_the_handler_only_remembers_and_the_check_raises():
    with catching_interrupts():
        press_ctrl_c()  # no exception here: the code between two boundaries runs on
        assert interrupted()
        with pytest.raises(KeyboardInterrupt) as info:
            raise_if_interrupted()
        assert type(info.value) is KeyboardInterrupt
    assert not interrupted()
    raise_if_interrupted()  # outside the block: a no-op


def test_a_second_ctrl_c_raises_at_once():
    with catching_interrupts():
        press_ctrl_c()
        with pytest.raises(KeyboardInterrupt):
            press_ctrl_c()


def test_sigterm_is_raised_as_terminated():
    with catching_interrupts():
        press_ctrl_c(signal.SIGTERM)
        with pytest.raises(Terminated):
            raise_if_interrupted()


def test_without_the_block_python_handles_sigint_as_always():
    with pytest.raises(KeyboardInterrupt):
        press_ctrl_c()
    assert not interrupted()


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


def test_after_the_run_ended_a_signal_changes_nothing():
    before = signal.getsignal(signal.SIGINT)
    with catching_interrupts():
        run_ended()
        press_ctrl_c()
        press_ctrl_c()  # not even a second one raises now
        assert not interrupted()
    assert signal.getsignal(signal.SIGINT) is before


def test_every_movement_is_a_boundary():
    """A pending interrupt stops the next movement before it touches the plant."""
    from motorlearn.arm import TwoLinkArm
    from motorlearn.control import JointPD
    from motorlearn.environment import NullField
    from motorlearn.loop import run_movement
    from motorlearn.simulation import Plant
    from motorlearn.trajectory import minimum_jerk

    arm = TwoLinkArm("shadmehr1994")
    plant = Plant(arm, NullField(), dt=1e-3)
    reach = minimum_jerk((0.0, 0.35), (0.0, 0.45), 0.3, 1e-3)
    pd = JointPD.from_preset("lonini2009_stable")
    plant.reset(arm.inverse_kinematics(np.array([0.0, 0.35])), np.zeros(2))
    state = plant.state.copy()
    with catching_interrupts():
        run_movement(plant, reach, pd)
        press_ctrl_c()
        moved = plant.state.copy()
        with pytest.raises(KeyboardInterrupt):
            run_movement(plant, reach, pd)
        assert np.array_equal(plant.state, moved)
    assert not np.array_equal(moved, state)


def test_a_run_folder_is_not_swapped_after_an_interrupt(tmp_path):
    out = tmp_path / "out"
    write_run(out, "old")
    with catching_interrupts(), pytest.raises(KeyboardInterrupt):
        folder = RunFolder(out, command="test", outputs=OUTPUTS)
        with folder as staging:
            for n in OUTPUTS:
                (staging / n).write_text(f"new {n}\n" * 100)
            press_ctrl_c()
            folder.commit(seed=2, config={"tag": "new"})
    assert run_tag(out) == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "out"]


def _add_out(p: argparse.ArgumentParser) -> None:
    """The options of the test subcommands: an output folder."""
    p.add_argument("--out", required=True)


def _demo(tmp_path, monkeypatch, sig: int = signal.SIGINT):
    out = tmp_path / "out"
    write_run(out, "old")

    def run(args: argparse.Namespace) -> int:
        folder = RunFolder(args.out, command="demo", outputs=OUTPUTS)
        with folder as staging:
            for n in OUTPUTS:
                (staging / n).write_text(f"new {n}\n" * 100)
            press_ctrl_c(sig)
            folder.commit(seed=2, config={"tag": "new"})
        return 0

    monkeypatch.setitem(cli.SUBCOMMANDS, "demo", cli.Subcommand("demo", "a test", _add_out, run))
    return out


def test_the_command_line_exits_130_with_one_line(tmp_path, monkeypatch, capsys):
    out = _demo(tmp_path, monkeypatch)
    assert cli.main(["demo", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err == "motorlearn demo: interrupted; the output folder was left as it was\n"
    assert run_tag(out) == "old"


def test_sigterm_exits_143_with_the_folder_left_as_it_was(tmp_path, monkeypatch, capsys):
    out = _demo(tmp_path, monkeypatch, signal.SIGTERM)
    assert cli.main(["demo", "--out", str(out)]) == 143
    assert capsys.readouterr().err.count("\n") == 1
    assert run_tag(out) == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "out"]


def test_an_error_after_an_interrupt_is_reported_as_the_interrupt(tmp_path, monkeypatch, capsys):
    """What breaks on the way out of an interrupted run is not a bug to report: the command
    line reports what the user did (130), not a bug (1)."""
    out = tmp_path / "out"
    write_run(out, "old")
    press = [press_ctrl_c]

    def run(args: argparse.Namespace) -> int:
        with RunFolder(args.out, command="demo", outputs=OUTPUTS) as staging:
            (staging / OUTPUTS[0]).write_text("new\n")
            press[0]()
            raise KeyError("something")

    monkeypatch.setitem(cli.SUBCOMMANDS, "demo", cli.Subcommand("demo", "a test", _add_out, run))
    assert cli.main(["demo", "--out", str(out)]) == 130
    assert capsys.readouterr().err == ("motorlearn demo: interrupted; the output folder was left "
                                       "as it was\n")
    assert cli.main(["demo", "--out", str(out), "--debug"]) == 130
    err = capsys.readouterr().err
    assert "Traceback" in err and "KeyError" in err  # --debug shows what was raised
    assert err.endswith("motorlearn demo: interrupted; the output folder was left as it was\n")
    assert run_tag(out) == "old"
    press[0] = lambda: None  # without an interrupt the same error is a bug (exit 1)
    assert cli.main(["demo", "--out", str(out)]) == 1
    assert "internal error: KeyError" in capsys.readouterr().err


def test_a_fit_stops_at_its_next_evaluation_and_keeps_its_old_file(tmp_path, monkeypatch,
                                                                   capsys):
    """``motorlearn fit --out FILE``: every evaluation of the objective is a boundary."""
    import motorlearn.memory.fitting as fitting

    data = tmp_path / "curve.csv"
    data.write_text("perturbation,adaptation\n" + "".join(f"1,{0.1 * i}\n" for i in range(8)))
    out = tmp_path / "fit.json"
    out.write_text("old\n")
    calls = []
    real_kernel = fitting.multi_rate_kernel

    def kernel_then_interrupted(*a, **kw):
        calls.append(1)
        if len(calls) == 3:
            press_ctrl_c()
        return real_kernel(*a, **kw)

    monkeypatch.setattr(fitting, "multi_rate_kernel", kernel_then_interrupted)
    argv = ["fit", "--model", "two_state", "--data", str(data), "--out", str(out)]
    assert cli.main(argv) == 130
    assert 3 <= len(calls) < 10  # it stopped at the next evaluation, not at the fit's end
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.csv", "fit.json"]
    monkeypatch.setattr(fitting, "multi_rate_kernel", real_kernel)
    assert cli.main(argv) == 0
    assert '"model": "two_state"' in out.read_text()
