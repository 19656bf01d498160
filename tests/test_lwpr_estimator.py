"""LWPRRegressor: scikit-learn's estimator checks and the estimator's own contract."""

from __future__ import annotations

import pickle
import subprocess
import sys
from unittest import SkipTest

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils.estimator_checks import (
    check_estimators_data_not_an_array,
    estimator_checks_generator,
)

from motorlearn.lwpr import LWPR
from motorlearn.lwpr.estimator import LWPRRegressor

# Checks that cannot apply to this estimator (each excluded with its reason). Nothing
# else is excluded or marked as expected to fail; a check that raises SkipTest for any
# other reason fails the test.
INAPPLICABLE = {
    "check_array_api_input": (
        "LWPR's kernels are compiled C over numpy float64 arrays; the estimator does not "
        "declare array-API support, so there is no other namespace to check"
    ),
    "check_regressor_data_not_an_array": (
        "it checks NotAnArray and pandas objects; pandas is not a dependency, so the "
        "NotAnArray half is run directly in test_data_not_an_array"
    ),
}


def _check_name(check) -> str:
    func = getattr(check, "func", check)
    return func.__name__


def _sklearn_checks():
    params = []
    for estimator, check in estimator_checks_generator(
        LWPRRegressor(random_state=0), legacy=True, mark=None
    ):
        name = _check_name(check)
        if name in INAPPLICABLE:
            continue
        kw = getattr(check, "keywords", {}) or {}
        ident = name + ("" if not kw else "(" + ",".join(f"{k}={v}" for k, v in kw.items()) + ")")
        params.append(pytest.param(estimator, check, id=ident))
    return params


@pytest.mark.parametrize(("estimator", "check"), _sklearn_checks())
def test_sklearn_estimator_checks(estimator, check):
    try:
        check(estimator)
    except SkipTest as exc:  # a skip would hide a contract violation: fail instead
        pytest.fail(f"{_check_name(check)} was skipped: {exc}")


def test_data_not_an_array():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(60, 3))
    y = np.sin(3 * X[:, 0]) + X[:, 1]
    check_estimators_data_not_an_array(
        "LWPRRegressor", LWPRRegressor(random_state=0), X, y, "NotAnArray"
    )


# --------------------------------------------------------------------------- helpers
def _cross(x: np.ndarray) -> np.ndarray:
    x1, x2 = x[:, 0], x[:, 1]
    return np.maximum.reduce(
        [np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))]
    )


def _cross_data(seed: int, n: int = 500) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, size=(n, 2))
    return X, _cross(X) + rng.normal(0, 0.1, size=n)


def _grid() -> np.ndarray:
    g = np.linspace(-1, 1, 41)
    return np.array([[a, b] for a in g for b in g])


MATLAB = dict(init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True)


# --------------------------------------------------------------------------- behaviour
def test_learns_the_cross():
    """20 shuffled epochs with the reference MATLAB settings: nMSE on the 41x41 grid."""
    X, y = _cross_data(1)
    est = LWPRRegressor(**MATLAB, n_epochs=20, random_state=1).fit(X, y)
    Xt = _grid()
    yt = _cross(Xt)
    pred, filled = est.predict_with_mask(Xt)
    nmse = np.mean((pred - yt) ** 2) / np.var(yt)
    print(f"cross nMSE (1 seed, MATLAB settings) = {nmse:.4f}, RFs = {est.model_.n_rfs}")
    assert filled.mean() < 0.01
    assert nmse < 0.08
    assert est.score(Xt, yt) > 0.9
    assert est.n_samples_seen_ == 20 * 500
    assert est.model_.n_data == 20 * 500


def test_fit_is_reset_plus_shuffled_epochs_on_the_core():
    """fit = new LWPR + n_epochs partial_fit passes in default_rng(seed).permutation order."""
    X, y = _cross_data(2, n=150)
    est = LWPRRegressor(n_epochs=3, random_state=7).fit(X, y)
    rng = np.random.default_rng(7)
    core = LWPR(2, 1)
    for _ in range(3):
        order = rng.permutation(len(X))
        core.partial_fit(X[order], y[order])
    assert est.model_.state_bytes() == core.state_bytes()
    Xt = _grid()[::7]
    np.testing.assert_array_equal(est.model_.predict(Xt), core.predict(Xt))


def test_fit_resets_and_partial_fit_continues():
    X1, y1 = _cross_data(3, n=120)
    X2, y2 = _cross_data(4, n=120)
    a = LWPRRegressor(random_state=0).fit(X1, y1).fit(X2, y2)
    b = LWPRRegressor(random_state=0).fit(X2, y2)
    assert a.model_.state_bytes() == b.model_.state_bytes()

    c = LWPRRegressor().partial_fit(X1, y1).partial_fit(X2, y2)
    core = LWPR(2, 1)
    core.partial_fit(X1, y1)
    core.partial_fit(X2, y2)
    assert c.model_.state_bytes() == core.state_bytes()
    assert c.n_samples_seen_ == 240
    np.testing.assert_allclose(c.y_mean_, [np.concatenate([y1, y2]).mean()], rtol=1e-12)


def test_random_state_reproducible():
    X, y = _cross_data(5, n=200)
    Xt = _grid()[::5]
    p1 = LWPRRegressor(n_epochs=2, random_state=11).fit(X, y).predict(Xt)
    p2 = LWPRRegressor(n_epochs=2, random_state=11).fit(X, y).predict(Xt)
    p3 = LWPRRegressor(n_epochs=2, random_state=12).fit(X, y).predict(Xt)
    np.testing.assert_array_equal(p1, p2)
    assert not np.array_equal(p1, p3)


def test_output_shapes():
    X, y = _cross_data(6, n=100)
    Xt = _grid()[:10]
    est = LWPRRegressor(random_state=0)
    assert est.fit(X, y).predict(Xt).shape == (10,)
    assert est.fit(X, y[:, None]).predict(Xt).shape == (10, 1)
    Y2 = np.column_stack([y, -y])
    est.fit(X, Y2)
    assert est.predict(Xt).shape == (10, 2)
    assert est.n_outputs_ == 2
    assert est.model_.n_rfs == tuple(est.model_.n_rfs) and len(est.model_.n_rfs) == 2
    with pytest.raises(ValueError, match="outputs"):
        est.partial_fit(X, y[:, None])


def test_fallback_is_training_mean_not_zero():
    """Far from every RF (and before any RF is trustworthy) predict gives y_mean_."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(200, 2))
    y = 5.0 + X[:, 0]
    est = LWPRRegressor(random_state=0).fit(X, y)
    far = np.array([[40.0, 40.0], [-50.0, 10.0]])
    pred, filled = est.predict_with_mask(far)
    assert filled.all()
    np.testing.assert_allclose(pred, y.mean(), rtol=1e-12)
    # the core itself signals NaN there (never a silent 0)
    assert np.isnan(est.model_.predict(far)).all()
    # inside the data the model predicts, and not the mean
    pred_in, filled_in = est.predict_with_mask(np.array([[0.5, 0.0], [-0.5, 0.0]]))
    assert not filled_in.any()
    assert abs(pred_in[0] - pred_in[1]) > 0.5

    # a single sample: nothing is trustworthy, everything is the mean
    one = LWPRRegressor().fit([[0.1, 0.2]], [3.0])
    np.testing.assert_array_equal(one.predict([[0.1, 0.2], [9.0, 9.0]]), [3.0, 3.0])


def test_constructor_stores_parameters_as_given():
    D = np.diag([10.0, 20.0])
    est = LWPRRegressor(init_D=D, w_gen=-3.0, n_epochs=0)  # no validation in __init__
    assert est.init_D is D
    assert est.get_params()["w_gen"] == -3.0
    cl = clone(LWPRRegressor(init_D=D, kernel="bisquare"))
    assert cl.kernel == "bisquare"
    np.testing.assert_array_equal(cl.init_D, D)


@pytest.mark.parametrize(
    ("params", "name"),
    [
        ({"w_gen": -0.1}, "w_gen"),
        ({"init_lambda": 1.5}, "init_lambda"),
        ({"kernel": "cauchy"}, "kernel"),
        ({"init_D": np.array([[1.0, 2.0], [2.0, 1.0]])}, "init_D"),
        ({"n_epochs": 0}, "n_epochs"),
        ({"n_epochs": 2.5}, "n_epochs"),
        ({"cutoff": -1.0}, "cutoff"),
        ({"random_state": "abc"}, "random_state"),
    ],
)
def test_bad_hyper_parameters_raise_at_fit(params, name):
    X, y = _cross_data(0, n=30)
    est = LWPRRegressor(**params)
    with pytest.raises(ValueError, match=name):
        est.fit(X, y)
    assert not hasattr(est, "model_")


def test_float32_and_lists_match_float64():
    X, y = _cross_data(8, n=100)
    X32 = X.astype(np.float32)
    y32 = y.astype(np.float32)
    a = LWPRRegressor(random_state=0).fit(X32, y32)
    b = LWPRRegressor(random_state=0).fit(X32.astype(np.float64), y32.astype(np.float64))
    c = LWPRRegressor(random_state=0).fit(X32.astype(np.float64).tolist(), y32.tolist())
    assert a.model_.state_bytes() == b.model_.state_bytes() == c.model_.state_bytes()
    assert a.predict(X32).dtype == np.float64


def test_pickle_round_trip_continues_identically():
    X, y = _cross_data(9, n=200)
    est = LWPRRegressor(n_epochs=2, random_state=0).fit(X, y)
    est2 = pickle.loads(pickle.dumps(est))
    Xt = _grid()[::3]
    np.testing.assert_array_equal(est.predict(Xt), est2.predict(Xt))
    est.partial_fit(X[:50], y[:50])
    est2.partial_fit(X[:50], y[:50])
    np.testing.assert_array_equal(est.predict(Xt), est2.predict(Xt))


def test_lazy_import_and_core_does_not_import_sklearn():
    import motorlearn.lwpr as lw

    assert lw.LWPRRegressor is LWPRRegressor
    code = "import sys; import motorlearn.lwpr as m; m.LWPR(2, 1); print('sklearn' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "False"


def test_defaults_are_the_core_defaults():
    import inspect

    from motorlearn.lwpr.parameters import DEFAULTS

    sig = inspect.signature(LWPRRegressor)
    for name, value in DEFAULTS.items():
        assert sig.parameters[name].default == value, name
    core = LWPR(2, 1)
    est = LWPRRegressor().fit(np.zeros((3, 2)), np.zeros(3))
    for name in ("w_gen", "w_prune", "penalty", "meta_rate", "kernel"):
        assert getattr(est.model_, name) == getattr(core, name)


def test_return_std_is_the_core_confidence_and_inf_where_filled():
    X, y = _cross_data(10, n=300)
    est = LWPRRegressor(n_epochs=3, random_state=0).fit(X, y)
    Xq = np.vstack([_grid()[::50], [[30.0, 30.0]]])
    pred, std = est.predict(Xq, return_std=True)
    core_pred, core_conf = est.model_.predict(Xq, return_conf=True)
    np.testing.assert_array_equal(pred[:-1], core_pred[:-1, 0])
    np.testing.assert_array_equal(std[:-1], core_conf[:-1, 0])
    assert np.all(np.isfinite(std[:-1])) and np.all(std[:-1] > 0)
    assert pred[-1] == est.y_mean_[0] and np.isposinf(std[-1])
    np.testing.assert_array_equal(est.predict(Xq), pred)
