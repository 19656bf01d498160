"""The global network: compiled prediction = scikit-learn's, FEL plumbing, interference."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from motorlearn.learning.interface import InverseModel, Step
from motorlearn.mosaic.global_network import GlobalNetworkInverseModel


def _step(x: np.ndarray) -> Step:
    return Step(x=x, q=np.zeros(2), qd=np.zeros(2), tau_prev=np.zeros(2), dt=1e-3)


def _inputs(rng: np.random.Generator, n: int, force: float) -> np.ndarray:
    """Kinematic inputs in Table 2's ranges and a constant interaction force F_x [N]."""
    x = np.empty((n, 8))
    x[:, 0] = rng.uniform(-0.1, 0.1, n)
    x[:, 1] = rng.uniform(0.25, 0.45, n)
    x[:, 2:4] = rng.uniform(-0.5, 0.5, (n, 2))
    x[:, 4:6] = rng.uniform(-2.0, 2.0, (n, 2))
    x[:, 6] = force
    x[:, 7] = 0.0
    return x


def _torque(x: np.ndarray, mass: float) -> np.ndarray:
    """A toy 'object' torque: smooth in the kinematics, scaled by the object's mass [N·m]."""
    return np.stack([mass * 0.3 * x[:, 4] + 2.0 * np.sin(6 * x[:, 0]),
                     mass * 0.3 * x[:, 5] - 1.5 * x[:, 2]], axis=1)


def _train(model: GlobalNetworkInverseModel, x: np.ndarray, y: np.ndarray) -> None:
    for xi, yi in zip(x, y, strict=True):
        model.learn(_step(xi), yi)


def _mse(model: GlobalNetworkInverseModel, x: np.ndarray, y: np.ndarray) -> float:
    pred = np.array([model.feedforward(_step(xi)) for xi in x])
    return float(np.mean((pred - y) ** 2))


def test_it_is_an_inverse_model_and_starts_at_zero():
    m = GlobalNetworkInverseModel(seed=0)
    assert isinstance(m, InverseModel)
    np.testing.assert_array_equal(m.feedforward(_step(np.zeros(8))), np.zeros(2))
    assert m.size() == 8 * 64 + 64 + 64 * 64 + 64 + 64 * 2 + 2


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_compiled_prediction_equals_scikit_learn(activation):
    rng = np.random.default_rng(0)
    m = GlobalNetworkInverseModel((16, 8), activation=activation, seed=1, update_every=1)
    x = _inputs(rng, 200, 3.0)
    _train(m, x, _torque(x, 2.0))
    z = (x[:5] - m._in_mid) / m._in_half
    ref = m.to_sklearn().predict(z) * m._out_half + m._out_mid
    ours = np.array([m.feedforward(_step(xi)) for xi in x[:5]])
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-12)


def test_adam_steps_equal_scikit_learn_partial_fit():
    from sklearn.neural_network._stochastic_optimizers import AdamOptimizer

    g = GlobalNetworkInverseModel((16, 8), seed=0, l2=1e-3, learning_rate=1e-2)
    net = g.to_sklearn()
    net.set_params(batch_size=40, shuffle=False, learning_rate_init=1e-2, alpha=1e-3)
    net.coefs_ = [w.copy() for w in g.weights[0::2]]
    net.intercepts_ = [b.copy() for b in g.weights[1::2]]
    net._optimizer = AdamOptimizer(net.coefs_ + net.intercepts_, 1e-2)  # fresh Adam state
    rng = np.random.default_rng(1)
    for _ in range(5):
        z, y = rng.uniform(-1, 1, (40, 8)), rng.uniform(-1, 1, (40, 2))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            net.partial_fit(z, y)
        g.fit_minibatch(z, y)
    for ref, ours in zip(net.coefs_ + net.intercepts_, g.weights[0::2] + g.weights[1::2],
                         strict=True):
        np.testing.assert_allclose(ours, ref, atol=1e-13)


def test_interference_learning_a_second_context_overwrites_the_first():
    # Context A (light object, F_x = +5 N) then context B (heavy object, F_x = −5 N): the force
    # input separates them, yet one set of shared weights learns both and B overwrites A.
    rng = np.random.default_rng(2)
    m = GlobalNetworkInverseModel((32, 32), seed=3, learning_rate=3e-3, update_every=2,
                                  buffer_size=500)
    xa, xb = _inputs(rng, 6000, 5.0), _inputs(rng, 6000, -5.0)
    ya, yb = _torque(xa, 1.0), _torque(xb, 8.0)
    ta, tb = _inputs(rng, 500, 5.0), _inputs(rng, 500, -5.0)
    _train(m, xa, ya)
    err_a_learned = _mse(m, ta, _torque(ta, 1.0))
    var_a = float(np.var(_torque(ta, 1.0)))
    assert err_a_learned < 0.05 * var_a  # A was learned
    _train(m, xb, yb)
    err_a_after_b = _mse(m, ta, _torque(ta, 1.0))
    assert _mse(m, tb, _torque(tb, 8.0)) < 0.05 * float(np.var(_torque(tb, 8.0)))
    assert err_a_after_b > 5.0 * err_a_learned  # ... and forgotten


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="hidden"):
        GlobalNetworkInverseModel((8,))
    with pytest.raises(ValueError, match="batch_size"):
        GlobalNetworkInverseModel(batch_size=100, buffer_size=10)
    with pytest.raises(ValueError, match="activation"):
        GlobalNetworkInverseModel(activation="sigmoid")
    with pytest.raises(ValueError, match="input_ranges"):
        GlobalNetworkInverseModel(input_ranges=np.zeros((8, 2)))


def test_a_copied_network_learns_on_its_own_arrays():
    import copy
    import pickle

    rng = np.random.default_rng(5)
    x = _inputs(rng, 300, 1.0)
    m = GlobalNetworkInverseModel((8, 8), seed=2, update_every=1, batch_size=4, buffer_size=50)
    _train(m, x[:100], _torque(x[:100], 1.0))
    for make in (copy.deepcopy, lambda o: pickle.loads(pickle.dumps(o))):
        c = make(m)
        w = [a.copy() for a in m.weights]
        _train(c, x[100:], _torque(x[100:], 3.0))
        for a, b in zip(m.weights, w, strict=True):
            np.testing.assert_array_equal(a, b)  # the copy learned alone
        assert not np.array_equal(c.weights[0], w[0])
