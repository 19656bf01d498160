"""A trial-level model on the arm: feed-forward = state × the field's ideal compensation, one
update per trial from the perturbation the trial experienced."""

import numpy as np
import pytest

from motorlearn.arm import TwoLinkArm
from motorlearn.control import JointPD
from motorlearn.environment import CurlField, NullField
from motorlearn.errors import ConfigError
from motorlearn.learning.interface import InverseModel
from motorlearn.loop import run_movement
from motorlearn.memory import COIN, SingleStateModel, TwoStateModel
from motorlearn.memory.arm import TrialLevelLearner
from motorlearn.simulation import Plant
from motorlearn.trajectory import minimum_jerk

ARM = TwoLinkArm("shadmehr1994")
DT = 2e-3
REACH = minimum_jerk((0.0, 0.35), (0.0, 0.55), 0.8, DT)
PD = JointPD.from_preset("lonini2009_stable")


def _env(f):
    return CurlField(B_c=40.0 * f) if f else NullField()


def _run(learner, f, channel=None, learn=True):
    channel = np.zeros(len(f), bool) if channel is None else channel
    recs = []
    for fi, ci in zip(f, channel, strict=True):
        learner.begin_trial(channel=bool(ci))
        recs.append(run_movement(Plant(ARM, _env(fi), dt=DT), REACH, PD, learner, learn=learn))
    learner.finish_trial()
    return recs


def test_the_arm_gives_the_model_the_applied_perturbation_and_the_same_states_as_simulate():
    f = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5, -1.0, -1.0, 0.0])
    ch = np.zeros(f.size, bool)
    ch[[4, 10]] = True
    learner = TrialLevelLearner(TwoStateModel(), ARM, CurlField(B_c=40.0))
    assert isinstance(learner, InverseModel)
    _run(learner, f, ch)
    measured = learner.measured
    np.testing.assert_allclose(measured[~ch], f[~ch], atol=1e-9)   # f̂ = s for F = s B v
    want = TwoStateModel().simulate(f, ch).adaptation               # e = 0 on channel trials
    np.testing.assert_allclose(learner.outputs, want, atol=1e-12)
    # on a channel-free curl trial the output x_n is the recorded diagnostic of every step
    assert [h["learned"] for h in learner.history] == [True] * f.size


def test_feedforward_is_state_times_the_ideal_compensation_and_cancels_the_field():
    def lateral(x_state, f, baseline):
        m = SingleStateModel(a=1.0, b=0.0)      # holds its state
        learner = TrialLevelLearner(m, ARM, CurlField(B_c=40.0), baseline=baseline)
        m.x[:] = x_state
        rec = _run(learner, [f])[0]
        # τ_FF = [I(θ_d) θ̈_d + C θ̇_d] + x Jᵀ(θ_d) B v_d at every step
        q_d, qd_d, qdd_d = ARM.joint_trajectory(rec.p_d, rec.v_d, rec.a_d)
        want = np.einsum("nji,nj->ni", ARM.jacobian(q_d), x_state * (rec.v_d @ CurlField(40.0).B.T))
        if baseline == "inverse_dynamics":
            want += (np.einsum("nij,nj->ni", ARM.inertia(q_d), qdd_d)
                     + np.einsum("nij,nj->ni", ARM.coriolis(q_d, qd_d), qd_d))
        np.testing.assert_allclose(rec.tau_ff, want, rtol=1e-8, atol=1e-9)
        return np.abs(rec.p[:, 0] - rec.p_d[:, 0]).max()

    for baseline in ("none", "inverse_dynamics"):
        null = lateral(0.0, 0.0, baseline)
        naive = lateral(0.0, 1.0, baseline)
        adapted = lateral(1.0, 1.0, baseline)
        half = lateral(0.5, 1.0, baseline)
        assert naive > 10 * null
        assert adapted < 0.1 * naive and adapted < 3 * null + 1e-3
        assert adapted < half < naive
        assert lateral(1.0, 0.0, baseline) > 5 * null   # the after-effect on a catch (null) trial
    # with the arm's inverse dynamics the practised baseline reach is straight
    assert lateral(0.0, 0.0, "inverse_dynamics") < 0.05 * lateral(0.0, 0.0, "none")
    with pytest.raises(ConfigError, match="baseline: expected 'inverse_dynamics' or 'none'"):
        TrialLevelLearner(TwoStateModel(), ARM, CurlField(), baseline="exact")


def test_without_learning_the_state_is_not_updated_and_coin_runs_on_the_arm():
    learner = TrialLevelLearner(TwoStateModel(), ARM, CurlField(B_c=40.0))
    _run(learner, [1.0, 1.0], learn=False)
    assert np.all(learner.outputs == 0.0) and np.allclose(learner.measured, 1.0)
    coin = TrialLevelLearner(COIN(particles=20), ARM, CurlField(B_c=40.0), seed=1)
    _run(coin, [0.0] + [1.0] * 6)
    out = coin.outputs
    assert out[-1] > out[1] + 0.1 and coin.size() >= 1


def test_bad_arguments_are_refused():
    with pytest.raises(ConfigError, match="model: expected a trial-level model"):
        TrialLevelLearner(object(), ARM, CurlField())
    with pytest.raises(ConfigError, match="field: expected an Environment"):
        TrialLevelLearner(TwoStateModel(), ARM, "curl")


def test_the_compiled_movement_gives_the_per_step_record():
    recs = {}
    for compiled in (True, False):
        learner = TrialLevelLearner(TwoStateModel(), ARM, CurlField(B_c=40.0))
        out = []
        for fi in (1.0, 1.0, 0.0):
            plant = Plant(ARM, _env(fi), dt=DT)
            out.append(run_movement(plant, REACH, PD, learner, learn=True, compiled_ok=compiled,
                                    force_filter_tau=0.01, force_delay=0.004))
        learner.finish_trial()
        recs[compiled] = (out, learner.outputs, learner.measured)
    (a, oa, ma), (b, ob, mb) = recs[True], recs[False]
    np.testing.assert_allclose(oa, ob, rtol=1e-12)
    np.testing.assert_allclose(ma, mb, rtol=1e-10, atol=1e-12)
    for ra, rb in zip(a, b, strict=True):
        for name in ("q", "qd", "p", "v", "a", "F", "tau_ff", "tau_fb", "x", "diagnostics"):
            np.testing.assert_allclose(getattr(ra, name), getattr(rb, name), rtol=1e-9,
                                       atol=1e-9, err_msg=name)


def test_build_arm_learner_by_name():
    from motorlearn.memory.arm import build_arm_learner

    for name in ("single_state", "two_state", "coin"):
        learner = build_arm_learner(name, ARM, CurlField(40.0), seed=0)
        assert isinstance(learner, InverseModel) and learner.model.name == name
    assert build_arm_learner("two_state", ARM, CurlField(40.0), a_fast=0.9).model.params["a_fast"] == 0.9
    with pytest.raises(ConfigError, match="model: unknown trial-level model 'x'"):
        build_arm_learner("x", ARM, CurlField(40.0))


def test_the_reference_field_can_come_from_the_session_inputs():
    field = CurlField(B_c=40.0)
    force = field.force(REACH.position, REACH.velocity, np.zeros_like(REACH.velocity))
    inputs = np.column_stack([REACH.position, REACH.velocity, REACH.acceleration, force])
    learner = TrialLevelLearner(TwoStateModel(), ARM)           # no field given
    learner.start_session(inputs)
    # a straight reach excites only part of B: the estimate is exact along the session's movements
    zeros = np.zeros_like(REACH.velocity)
    np.testing.assert_allclose(learner.field.force(REACH.position, REACH.velocity, zeros), force,
                               atol=1e-8)
    np.testing.assert_allclose(learner.field.K, 0.0, atol=1e-8)
    f = [0.0, 1.0, 1.0, -1.0]
    _run(learner, f)
    given = TrialLevelLearner(TwoStateModel(), ARM, field)
    _run(given, f)
    np.testing.assert_allclose(learner.outputs, given.outputs, atol=1e-9)
    np.testing.assert_allclose(learner.measured, f, atol=1e-7)
    bad = inputs.copy()
    bad[:, 6] = bad[:, 3] ** 3 * 1e3                              # not linear in the state
    with pytest.raises(ConfigError, match="inputs: the session's force is not linear"):
        TrialLevelLearner(TwoStateModel(), ARM).start_session(bad)
    with pytest.raises(ConfigError, match=r"inputs: expected a finite \(N >= 5, 8\) array"):
        TrialLevelLearner(TwoStateModel(), ARM).start_session(np.zeros((3, 8)))


def test_cues_reach_coin_through_set_cue_and_begin_trial():
    learner = TrialLevelLearner(COIN(particles=10), ARM, CurlField(40.0), seed=0)
    for cue, f in [(1, 1.0), (2, -1.0), (1, 1.0)]:
        learner.set_cue(cue)
        learner.begin_trial(channel=False)                        # keeps the cue set before
        run_movement(Plant(ARM, _env(f), dt=DT), REACH, PD, learner, learn=True)
    learner.finish_trial()
    assert [h["cue"] for h in learner.history] == [1, 2, 1]
    assert learner.model.Q == 2


def test_the_compiled_kernels_compute_what_the_python_methods_do():
    """The learner's two contract functions, called through their addresses as the loop
    calls them, compute what its Python methods do, on the same accumulators."""
    from motorlearn.learning._contract import call_feedforward, call_learn

    from motorlearn.learning.interface import Step

    m = SingleStateModel(a=1.0, b=0.0)
    learner = TrialLevelLearner(m, ARM, CurlField(B_c=40.0))
    m.x[:] = 0.7
    rec = _run(learner, [1.0])[0]
    learner.start_movement()
    acc_py = []
    ff_py = [learner.feedforward(Step(x=rec.x[i], q=rec.q[i], qd=rec.qd[i], tau_prev=np.zeros(2),
                                      dt=DT)) for i in range(len(rec))]
    acc_py = learner._acc.copy()
    learner.start_movement()
    handle = learner.compiled_learner()
    out, diag = np.empty(2), np.empty(1)
    for i in range(len(rec)):
        row = np.concatenate([rec.x[i], rec.q[i], rec.qd[i], np.zeros(2), [DT]])
        assert call_feedforward(handle, row, out, diag) == 0
        np.testing.assert_array_equal(out, ff_py[i])
        assert diag[0] == 0.7
    np.testing.assert_array_equal(learner._acc, acc_py)
    assert acc_py[4] == 0.0 and call_learn(handle, row, np.zeros(2)) == 0 and learner._acc[4] == 1.0


def test_on_the_phenomena_runner_the_arm_states_are_the_paradigm_arrays_states():
    """smith2006 (shrunk) through the scorecard's runner and its model table: the two-state
    model on the arm has exactly the states of TwoStateModel.simulate on the paradigm written as
    arrays (+1 in A, −1 in B, channel trials masked), since f̂ = the applied field strength."""
    import dataclasses

    from motorlearn.paradigms.language import load_paradigm
    from motorlearn.paradigms.models import ModelSettings, build_model
    from motorlearn.paradigms.runner import run_paradigm
    from motorlearn.paradigms.scorecard import PARADIGM_DIR
    from motorlearn.paradigms.trials import expand

    par = load_paradigm(PARADIGM_DIR / "smith2006.toml")
    blocks = tuple(dataclasses.replace(b, trials=min(b.trials, 12)) for b in par.blocks)
    par = dataclasses.replace(par, blocks=blocks)
    from motorlearn.paradigms.runner import RunSettings, _environments

    settings = RunSettings()
    # what the runner does with the table's raw model, done here to keep hold of the learner
    raw = build_model("two_state", ModelSettings.load(), 0)
    model = TrialLevelLearner(raw, TwoLinkArm(settings.arm_preset), _environments(par)["A"],
                              seed=0)
    run = run_paradigm(par, model, settings=settings, name="two_state", seed=0)
    specs = expand(par, 0)
    sign = {"null": 0.0, "A": 1.0, "B": -1.0}
    f = np.array([0.0 if s.kind == "catch" else sign[s.field] for s in specs])
    ch = np.array([s.kind == "channel" for s in specs])
    want = TwoStateModel().simulate(f, ch).adaptation
    model.finish_trial()
    np.testing.assert_allclose(model.outputs, want, atol=1e-6)
    assert len(run.trials) == len(specs) and ch.any()
