"""Soft-max MOSAIC and HMM-MOSAIC: responsibilities, selective learning, the HMM recursion."""

from __future__ import annotations

import numpy as np
import pytest

from motorlearn.arm import TwoLinkArm
from motorlearn.control import JointPD
from motorlearn.environment import MassSpringDamper
from motorlearn.experiments.metrics import object_nmse
from motorlearn.learning.interface import InverseModel, Step
from motorlearn.loop import run_movement
from motorlearn.mosaic.hmm import hmm_forward, residual_log_emissions
from motorlearn.mosaic.hmm_mosaic import HMMMOSAIC
from motorlearn.mosaic.modules import (
    N_FEATURES,
    arm_base_parameters,
    desired_features,
    dynamic_features,
    environment_parameters,
    weighted_rls_update,
)
from motorlearn.mosaic.softmax import SoftmaxMOSAIC
from motorlearn.simulation.plant import Plant
from motorlearn.trajectory import DesiredTrajectory

ARM = TwoLinkArm()
REST = (0.0, 0.35)
OBJS = [MassSpringDamper(1, 2, 8, rest=REST), MassSpringDamper(5, 7, 4, rest=REST),
        MassSpringDamper(8, 3, 1, rest=REST)]
PD = JointPD(np.array([[20.0, 4.0], [4.0, 50.0]]), np.array([[2.0, 0.4], [0.4, 5.0]]))


def _traj(duration: float, seed: int) -> DesiredTrajectory:
    """Smooth sum-of-sines desired trajectory around the workspace centre."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration / 1e-3)) * 1e-3
    p = np.zeros((t.size, 2))
    v = np.zeros_like(p)
    a = np.zeros_like(p)
    for ax in range(2):
        for _ in range(3):
            w, amp, ph = rng.uniform(3, 8), rng.uniform(0.01, 0.03), rng.uniform(0, 2 * np.pi)
            p[:, ax] += amp * np.sin(w * t + ph)
            v[:, ax] += amp * w * np.cos(w * t + ph)
            a[:, ax] -= amp * w * w * np.sin(w * t + ph)
    return DesiredTrajectory(t, p + np.array(REST), v, a)


def _true_w(env) -> np.ndarray:
    return np.concatenate([arm_base_parameters(ARM.params_array()),
                           environment_parameters(env.M, env.B, env.K, env.rest)])


def _experts(cls=SoftmaxMOSAIC, order=(0, 1, 2), **kw) -> SoftmaxMOSAIC:
    """A model whose forward and inverse models are the exact arm + object i (module order)."""
    m = cls(ARM, len(order), seed=0, **kw)
    for k, i in enumerate(order):
        m.modules.theta_f[k] = _true_w(OBJS[i])
        m.modules.theta_i[k] = _true_w(OBJS[i])
    return m


def test_it_is_an_inverse_model():
    assert isinstance(SoftmaxMOSAIC(ARM, 3), InverseModel)
    assert isinstance(HMMMOSAIC(ARM, 3), InverseModel)


def test_features_reproduce_the_plant_inverse_dynamics():
    # Φ(θ, θ̇, θ̈) w_true equals the plant's torque for arm + object 2 at random states
    plant = Plant(ARM, OBJS[1], dt=1e-3)
    rng = np.random.default_rng(0)
    w = _true_w(OBJS[1])
    phi = np.empty((2, N_FEATURES))
    for _ in range(5):
        q = np.array([rng.uniform(0.3, 1.2), rng.uniform(0.8, 2.0)])
        qd, qdd = rng.normal(0, 1, 2), rng.normal(0, 5, 2)
        dynamic_features(ARM.params_array(), q[0], q[1], qd[0], qd[1], qdd[0], qdd[1], phi)
        np.testing.assert_allclose(phi @ w, plant.inverse_dynamics(q, qd, qdd), rtol=1e-9,
                                   atol=1e-9)


def test_desired_features_refuse_unreachable_positions():
    phi = np.ones((2, N_FEATURES))
    assert not desired_features(ARM.params_array(), 1,
                                np.array([5.0, 5, 0, 0, 0, 0, 0, 0]), phi)
    assert np.all(phi == 0)


@pytest.mark.parametrize("true_object", [0, 1, 2])
def test_responsibilities_sum_to_one_and_pick_the_best_forward_model(true_object):
    m = _experts(order=(2, 0, 1), sigma=0.05, sigma_mode="fixed", sigma_min=0.01)
    plant = Plant(ARM, OBJS[true_object], dt=1e-3)
    rec = run_movement(plant, _traj(1.0, 1), PD, m)
    lam = rec.diagnostics
    np.testing.assert_allclose(lam.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(lam >= 0)
    module = (2, 0, 1).index(true_object)
    assert np.mean(np.argmax(lam[5:], axis=1) == module) > 0.99
    # and the module it picks is the one with the smallest forward prediction error
    assert int(np.argmin(m.sq_err)) == module
    # with the exact inverse model selected, tracking is near perfect
    assert object_nmse(rec.a_d[20:], rec.a[20:]) < 1e-3


def test_a_module_with_zero_responsibility_does_not_change():
    # prior π = λ(t−1) (κ = 0) and λ starting at (1, 0): module 1's responsibility is exactly 0
    m = _experts(order=(0, 1), sigma=0.01, sigma_mode="fixed", sigma_min=0.01, prior_mixing=0.0)
    m.responsibilities[:] = (1.0, 0.0)
    before = [a.copy() for a in (m.modules.theta_f[1], m.modules.cov_f[1],
                                 m.modules.theta_i[1], m.modules.cov_i[1])]
    plant = Plant(ARM, OBJS[0], dt=1e-3)
    rec = run_movement(plant, _traj(0.5, 2), PD.scaled(4.0), m, learn=True)
    assert np.all(rec.diagnostics[:, 1] == 0.0)
    after = (m.modules.theta_f[1], m.modules.cov_f[1], m.modules.theta_i[1], m.modules.cov_i[1])
    for b, a in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)
    # while the responsible module did learn (its covariance shrank)
    assert np.trace(m.modules.cov_i[0]) < N_FEATURES * 1.0


def test_weighted_rls_with_zero_weight_is_a_no_op_and_weight_one_fits():
    rng = np.random.default_rng(0)
    w_true = rng.normal(0, 1, N_FEATURES)
    theta, cov = np.zeros(N_FEATURES), np.eye(N_FEATURES) * 100.0
    phi = rng.normal(0, 1, (2, N_FEATURES))
    weighted_rls_update(theta, cov, phi, phi @ w_true, 0.0, 0.99, 1e6)
    assert np.all(theta == 0) and np.all(cov == np.eye(N_FEATURES) * 100.0)
    for _ in range(200):
        phi = rng.normal(0, 1, (2, N_FEATURES))
        weighted_rls_update(theta, cov, phi, phi @ w_true, 1.0, 1.0, 1e6)
    np.testing.assert_allclose(theta, w_true, atol=1e-3)
    np.testing.assert_allclose(cov, cov.T)


def test_feedback_error_learning_of_one_module_reaches_the_inverse_dynamics():
    m = SoftmaxMOSAIC(ARM, 1, seed=0, prior_var_inverse=1.0)
    plant = Plant(ARM, OBJS[1], dt=1e-3)
    ev = _traj(2.0, 11)
    pd_alone = object_nmse(*(lambda r: (r.a_d, r.a))(run_movement(plant, ev, PD, None)))
    for k in range(3):
        run_movement(plant, _traj(4.0, 20 + k), PD.scaled(4.0), m, learn=True)
    rec = run_movement(plant, ev, PD, m)
    assert object_nmse(rec.a_d, rec.a) < 0.02 * pd_alone


def test_hmm_mosaic_responsibilities_are_the_hmm_filter_on_the_errors():
    m = _experts(HMMMOSAIC, sigma=0.3, init_stay=0.995, learn_sigma=False)
    plant = Plant(ARM, OBJS[0], dt=1e-3)
    errs = []
    orig = m.feedforward

    def spy(step: Step) -> np.ndarray:
        out = orig(step)
        errs.append(m.sq_err.copy())
        return out

    m.feedforward = spy  # type: ignore[method-assign]
    sched = [(0.0, OBJS[0]), (0.3, OBJS[2]), (0.6, OBJS[1])]
    # the per-step path, to see every step's errors (the compiled path gives the same record)
    rec = run_movement(plant, _traj(0.9, 3), PD, m, environment_schedule=sched,
                       compiled_ok=False)
    fresh = _experts(HMMMOSAIC, sigma=0.3, init_stay=0.995, learn_sigma=False)
    compiled = run_movement(plant, _traj(0.9, 3), PD, fresh, environment_schedule=sched)
    np.testing.assert_array_equal(compiled.diagnostics, rec.diagnostics)
    # steps 1.. have a transition; step 0's λ is the prior propagated from the uniform start
    log_b = residual_log_emissions(np.array(errs[1:]), 2, m.sigma2)
    pi1 = np.full(3, 1 / 3) @ m.transmat @ m.transmat
    alpha, _ = hmm_forward(log_b, np.log(pi1), np.log(m.transmat))
    np.testing.assert_allclose(rec.diagnostics[1:], np.exp(alpha), atol=1e-9)
    # it follows the switches: right module 50 ms after each change
    for t_sw, obj in ((0.3, 2), (0.6, 1)):
        assert np.argmax(rec.diagnostics[round(t_sw / 1e-3) + 50]) == obj


def test_hmm_mosaic_em_learns_how_often_the_objects_switch():
    m = _experts(HMMMOSAIC, sigma=0.05, sigma_min=0.01, init_stay=0.95, em_window=400,
                 count_decay=1.0, prior_strength=10.0)
    plant = Plant(ARM, OBJS[0], dt=1e-3)
    sched = [(0.4 * k, OBJS[k % 3]) for k in range(5)]
    run_movement(plant, _traj(2.0, 4), PD.scaled(4.0), m, learn=True, environment_schedule=sched)
    assert len(m.em_history) >= 4
    stay = np.diag(m.transmat)
    # dwell 400 steps: a_ii ≈ 1 − 1/400, far from the initial 0.95 (10 pseudo-counts)
    assert np.all(stay > 0.99) and np.all(stay < 0.9999)
    assert m.sigma < 0.05  # σ re-estimated from the (tiny) errors of the exact modules


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"n_modules": 0}, "n_modules"), ({"sigma": -1.0}, "sigma"),
     ({"sigma_mode": "adaptive"}, "sigma_mode"), ({"prior_mixing": 1.5}, "prior_mixing"),
     ({"forgetting_forward": 1.5}, "forgetting_forward")],
)
def test_bad_parameters_are_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SoftmaxMOSAIC(ARM, **kwargs)


def test_bad_hmm_parameters_are_refused():
    with pytest.raises(ValueError, match="init_stay"):
        HMMMOSAIC(ARM, 3, init_stay=1.0)
    with pytest.raises(ValueError, match="em_window"):
        HMMMOSAIC(ARM, 3, em_window=3)
    with pytest.raises(ValueError, match="arm"):
        SoftmaxMOSAIC("not an arm", 3)


def test_a_dead_module_is_recycled_into_the_context_it_was_missing():
    # module 1 starts absurd and never wins; module 0 knows object 1 (index 0) only and averages
    # objects 0 and 2 once both appear. Splitting module 0 into the dead one separates them.
    m = _experts(order=(0, 1), sigma=0.3, prior_mixing=0.02, forgetting_forward=0.9995,
                 revive_window=1000, revive_usage=0.1)
    m.modules.theta_f[1, 3:] *= 30.0
    plant = Plant(ARM, OBJS[0], dt=1e-3)
    for k in range(4):
        sched = [(0.5 * j, OBJS[0] if (j + k) % 2 == 0 else OBJS[2]) for j in range(6)]
        run_movement(plant, _traj(3.0, 40 + k), PD.scaled(4.0), m, learn=True,
                     environment_schedule=sched)
    assert m.revivals and m.revivals[0] == (1, 0)
    winners = []
    for obj in (0, 2):
        rec = run_movement(Plant(ARM, OBJS[obj], dt=1e-3), _traj(1.0, 50), PD, m)
        winners.append(int(np.argmax(rec.diagnostics.mean(axis=0))))
    assert winners[0] != winners[1]


def test_revival_is_off_by_default():
    m = _experts(order=(0, 1), sigma=0.3)
    m.modules.theta_f[1, 3:] *= 30.0
    plant = Plant(ARM, OBJS[0], dt=1e-3)
    run_movement(plant, _traj(2.5, 5), PD.scaled(4.0), m, learn=True)
    assert m.revivals == []


@pytest.mark.parametrize("cls", [SoftmaxMOSAIC, HMMMOSAIC])
def test_a_copied_model_runs_on_its_own_arrays(cls):
    import copy
    import pickle

    rng = np.random.default_rng(4)
    steps = [Step(x=np.array([0.02 * np.sin(t / 50), 0.35, *rng.normal(0, 0.1, 4), 0.0, 0.0]),
                  q=np.array([0.5, 1.5]) + 0.01 * t, qd=rng.normal(0, 0.1, 2),
                  tau_prev=rng.normal(0, 0.5, 2), dt=1e-3) for t in range(40)]
    m = cls(ARM, 3, seed=1)
    for s in steps[:20]:
        m.learn(s, m.feedforward(s) + 0.1)
    for make in (copy.deepcopy, lambda o: pickle.loads(pickle.dumps(o))):
        c = make(m)
        theta = m.modules.theta_i.copy()
        for s in steps[20:30]:
            np.testing.assert_array_equal(c.feedforward(s), m.feedforward(s))
        for s in steps[30:]:
            c.learn(s, c.feedforward(s) + 0.3)
        np.testing.assert_array_equal(m.modules.theta_i, theta)  # the copy learned alone
        assert not np.array_equal(c.modules.theta_i, theta)
