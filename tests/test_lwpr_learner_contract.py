"""The LWPR inverse model's compiled learner (``learning/_lwpr_learner.pyx``) called through the
learner contract's addresses, as the control loop calls it, against the model's Python
``feedforward`` and ``learn``: the same torques and the same LWPR state bit for bit, through
LWPR's storage growing and a sample LWPR refuses."""

from __future__ import annotations

import numpy as np
import pytest
from motorlearn.learning._contract import call_feedforward, call_learn

from motorlearn.learning.compiled import LEARN_GROW, LEARN_OK, LEARN_REFUSED, step_row
from motorlearn.learning.interface import Step
from motorlearn.learning.lwpr_model import LWPRInverseModel
from motorlearn.learning.lwpr_no_force import LWPRNoForceInverseModel

RANGES = [[-0.2, 0.2], [0.3, 0.6], [-1.0, 1.0], [-1.0, 1.0], [-8.0, 8.0], [-8.0, 8.0],
          [-10.0, 10.0], [-10.0, 10.0]]  # fmt: skip
TORQUES = [[-6.0, 6.0], [-4.0, 4.0]]


def _steps(rng: np.random.Generator, n: int) -> list[Step]:
    lo, hi = np.array(RANGES).T
    x = lo + (hi - lo) * rng.uniform(0.1, 0.9, (n, 8))
    x[:, 6:] *= rng.integers(0, 2, (n, 1))  # half of them with no force: RFs at F = 0
    return [Step(x=x[t], q=rng.normal(size=2), qd=rng.normal(size=2),
                 tau_prev=rng.normal(size=2), dt=0.001) for t in range(n)]  # fmt: skip


def _target(step: Step, ff: np.ndarray) -> np.ndarray:
    """A pseudo-target τ_FF(t-1) + τ_FB(t): the feed-forward plus a smooth error [N m]."""
    x = step.x
    return ff + np.array([np.sin(3 * x[0]) + 0.1 * x[6], x[2] * x[3] - 0.05 * x[7]])


def _learn(handle, row: np.ndarray, target: np.ndarray):
    """call_learn as the loop does it: on LEARN_GROW, grow and learn again; (handle, code)."""
    code = call_learn(handle, row, target)
    if code == LEARN_GROW:
        handle = handle.grow()
        code = call_learn(handle, row, target)
    return handle, code


def _pair(cls, **kw):
    return (cls(RANGES, TORQUES, update_D=True, **kw), cls(RANGES, TORQUES, update_D=True, **kw))


@pytest.mark.parametrize("cls", [LWPRInverseModel, LWPRNoForceInverseModel])
def test_compiled_learner_equals_the_python_methods_bit_for_bit(cls) -> None:
    py, co = _pair(cls, initial_D=40.0)
    rng = np.random.default_rng(5)
    steps = _steps(rng, 500)
    for m in (py, co):
        m.start_session(np.array([s.x for s in steps[:100]]))
        m.start_movement()
    handle = co.compiled_learner()
    row = np.empty(15)
    prev_row = np.empty(15)
    out = np.empty(2)
    diag = np.empty(0)
    grown = 0
    prev: Step | None = None
    prev_ff = np.zeros(2)
    for t, step in enumerate(steps):
        ff = py.feedforward(step)
        assert call_feedforward(handle, step_row(step, row), out, diag) == LEARN_OK
        assert out.tobytes() == ff.tobytes(), t
        # the loop's order (learn the previous step after this step's prediction) for the
        # first half; then each step learned right after its own prediction (the prediction
        # cache of LWPR's update)
        if t < 250:
            if prev is None:
                prev, prev_ff = step, ff
                prev_row[:] = row
                continue
            learned, target, lrow = prev, _target(prev, prev_ff), prev_row
        else:
            learned, target, lrow = step, _target(step, ff), row
        py.learn(learned, target)
        code = call_learn(handle, lrow, target)
        if code == LEARN_GROW:
            grown += 1
            handle = handle.grow()
            code = call_learn(handle, lrow, target)
        assert code == LEARN_OK, t
        prev, prev_ff = step, ff
        prev_row[:] = row
    assert grown >= 1  # LWPR's storage grew during the run
    assert py.lwpr.state_bytes() == co.lwpr.state_bytes()
    assert py.lwpr.n_rfs == co.lwpr.n_rfs and min(py.lwpr.n_rfs) > 16


def test_a_refused_sample_changes_nothing_and_python_raises() -> None:
    py, co = _pair(LWPRInverseModel)
    rng = np.random.default_rng(6)
    steps = _steps(rng, 40)
    handle = co.compiled_learner()
    row = np.empty(15)
    out = np.empty(2)
    for step in steps:
        target = _target(step, py.feedforward(step))
        py.learn(step, target)
        call_feedforward(handle, step_row(step, row), out, np.empty(0))
        handle, code = _learn(handle, row, target)
        assert code == LEARN_OK
    before = co.lwpr.state_bytes()
    assert before == py.lwpr.state_bytes()
    huge = Step(x=np.r_[1e60, steps[0].x[1:]], q=steps[0].q, qd=steps[0].qd,
                tau_prev=steps[0].tau_prev, dt=0.001)  # fmt: skip
    for bad_step, bad_target in ((huge, np.zeros(2)), (steps[1], np.array([np.nan, 0.0])),
                                 (steps[2], np.array([0.0, 1e60]))):  # fmt: skip
        assert call_learn(handle, step_row(bad_step, row), bad_target) == LEARN_REFUSED
        assert co.lwpr.state_bytes() == before
        with pytest.raises(ValueError, match="must"):
            py.learn(bad_step, bad_target)
        assert py.lwpr.state_bytes() == before
    # and the learner goes on as the Python one does
    for step in steps[3:10]:
        target = _target(step, py.feedforward(step))
        py.learn(step, target)
        call_feedforward(handle, step_row(step, row), out, np.empty(0))
        handle, code = _learn(handle, row, target)
        assert code == LEARN_OK
    assert co.lwpr.state_bytes() == py.lwpr.state_bytes()


def test_the_handle_keeps_its_buffers_alive_and_a_grown_handle_is_new() -> None:
    _, co = _pair(LWPRInverseModel)
    h = co.compiled_learner()
    assert h.owner.buffers is co.lwpr.buffers and h.state == h.owner.address()
    cap = int(co.lwpr._ibuf[0, 3])
    h2 = h.grow()
    assert int(co.lwpr._ibuf[0, 3]) == 2 * cap
    assert h2.owner.buffers is co.lwpr.buffers and h2.state != 0
    assert h2.feedforward == h.feedforward and h2.learn == h.learn
