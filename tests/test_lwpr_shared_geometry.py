"""Two outputs whose RFs share their geometry are predicted with one activation pass: bit for
bit what each output's own pass gives, in the prediction, in the prediction cache and in the
updates after it; outputs whose geometry differs, or a model that has changed since the
check, are predicted each alone."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from motorlearn.lwpr import LWPR
from motorlearn.lwpr import _kernels as K
from test_lwpr_prediction_cache import _tag
from test_lwpr_state import _data

# update_D off, as the inverse model's default: both outputs create their RFs on the same
# samples with the same metric, so their geometry stays one
SHARED = dict(update_D=False, init_D=[6.0, 9.0, 4.0], w_gen=0.2)


def _same(fbuf: np.ndarray, ibuf: np.ndarray, n: int) -> bool:
    cap = int(ibuf[0, K.I_CAP])
    return bool(K._same_geometry(fbuf, ibuf, n, K.field_bases(n, cap), K.field_strides(n)))


def _cache(m: LWPR, o: int) -> tuple[np.ndarray, ...]:
    """What an update reads of a prediction: xn, q_k of every RF, the RFs' predictions, the tag
    (output 0's PC_SHARED is the shared-geometry flag itself, left out)."""
    n, cap, k = m.n_in, int(m._ibuf[o, K.I_CAP]), int(m._ibuf[o, K.I_NRFS])
    xn, act, _ = K._scratch(m._scr[o], n, cap)
    ypc, tag = K._prediction_cache(m._scr[o], n, cap)
    return xn.copy(), act[0, :k].copy(), ypc.copy(), tag[: K.PC_SHARED].copy()


def _predict_and_learn_both_ways(shared: LWPR, X: np.ndarray, Y: np.ndarray) -> None:
    """Predict then learn each sample with the shared pass and, on a copy, with each output's
    own pass: the predictions, caches and updates are the same, bit for bit."""
    alone = copy.deepcopy(shared)
    used = 0
    for t in range(len(X)):
        x, y = X[t], Y[t]
        cutoff = 0.3 if t % 5 == 0 else 0.001  # (above update_cutoff: q_k reused, ŷ_k not)
        _tag(alone, 0)[K.PC_SHARED] = 2.0  # each output's own pass
        y_s = shared.predict(x, cutoff=cutoff)
        y_a = alone.predict(x, cutoff=cutoff)
        np.testing.assert_array_equal(y_s, y_a)
        used += _tag(shared, 0)[K.PC_SHARED] == 1.0
        for o in range(2):
            for a, b in zip(_cache(shared, o), _cache(alone, o), strict=True):
                np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(shared.update(x, y), alone.update(x, y))
        assert _tag(shared, 0)[K.PC_SHARED] == 0.0  # the update may have changed the RFs
    assert shared.state_bytes() == alone.state_bytes()
    assert used == len(X)  # the geometry stayed one all along


@pytest.mark.parametrize("kernel", ["gaussian", "bisquare"])
def test_a_shared_geometry_predicts_and_learns_as_each_output_alone(kernel: str) -> None:
    X, Y = _data(4, 900)
    shared = LWPR(3, 2, kernel=kernel, **SHARED)
    shared.partial_fit(X[:150], Y[:150])
    _predict_and_learn_both_ways(shared, X[150:], Y[150:])
    assert min(shared.n_rfs) > 10  # and RFs were added on the way


@pytest.mark.parametrize("first", [0, 1])
def test_outputs_with_different_projections_are_predicted_as_each_alone(first: int) -> None:
    """One output needs a third PLS projection (a plane in three inputs), the other does not
    (a function of one input): RFs whose outputs use different numbers of projections, the
    more in output 0 or in output 1."""
    rng = np.random.default_rng(4)
    X = rng.uniform(-1.0, 1.0, (2000, 3))
    Y = np.column_stack([X @ [1.0, -0.8, 0.9] + 0.3 * np.sin(3.0 * X[:, 0]),
                         np.sin(2.0 * X[:, 0])]) + 0.01 * rng.standard_normal((2000, 2))
    Y = Y if first == 0 else Y[:, ::-1].copy()
    shared = LWPR(3, 2, update_D=False, init_D=4.0, w_gen=0.2)
    shared.partial_fit(X[:1500], Y[:1500])
    more = shared.rfs(first).n_proj > shared.rfs(1 - first).n_proj
    assert more.sum() >= 5
    _predict_and_learn_both_ways(shared, X[1500:], Y[1500:])


def test_outputs_whose_geometry_differs_are_predicted_each_alone() -> None:
    """With update_D each output adapts its own metrics: the check finds them different, and
    the one-sample prediction is the batch prediction's (which has no shared pass). Told
    they were shared, it would be wrong: the comparison above could see it."""
    X, Y = _data(5, 600)
    m = LWPR(3, 2, init_D=[6.0, 9.0, 4.0], w_gen=0.2)  # update_D on (the default)
    m.partial_fit(X[:500], Y[:500])
    assert not _same(m._fbuf, m._ibuf, 3)
    wrong = 0
    for x in X[500:]:
        y1 = m.predict(x)
        assert _tag(m, 0)[K.PC_SHARED] == 2.0
        np.testing.assert_array_equal(y1, m.predict(x[None])[0])
        _tag(m, 0)[K.PC_SHARED] = 1.0
        wrong += not np.array_equal(m.predict(x), y1, equal_nan=True)
        _tag(m, 0)[K.PC_SHARED] = 0.0
    assert wrong > 50


def test_the_geometry_check_sees_every_centre_and_metric_entry() -> None:
    m = LWPR(3, 2, **SHARED)
    X, Y = _data(6, 300)
    m.partial_fit(X, Y)
    n, cap, k = 3, int(m._ibuf[0, K.I_CAP]), int(m._ibuf[0, K.I_NRFS])
    assert _same(m._fbuf, m._ibuf, n)
    mb = K._mirror_at(K.field_bases(n, cap), K.field_strides(n), cap)
    for i in range(2 * n):  # each centre coordinate, then each diag(M) entry
        for j in (0, k - 1):
            fbuf = m._fbuf.copy()
            fbuf[1, mb + i * cap + j] = np.nextafter(fbuf[1, mb + i * cap + j], np.inf)
            assert not _same(fbuf, m._ibuf, n)
            fbuf[1, mb + i * cap + j] = np.nan
            assert not _same(fbuf, m._ibuf, n)
    fbuf = m._fbuf.copy()
    fbuf[1, mb + k] = 5.0  # beyond the RFs: not geometry
    assert _same(fbuf, m._ibuf, n)
    ibuf = m._ibuf.copy()
    ibuf[1, K.I_NRFS] -= 1
    assert not _same(m._fbuf, ibuf, n)


def test_the_flag_starts_unknown_after_a_fit_a_copy_or_a_relayout() -> None:
    X, Y = _data(7, 300)
    m = LWPR(3, 2, **SHARED)
    m.partial_fit(X[:100], Y[:100])
    m.predict(X[100])
    assert _tag(m, 0)[K.PC_SHARED] == 1.0
    assert _tag(copy.deepcopy(m), 0)[K.PC_SHARED] == 0.0
    assert _tag(pickle.loads(pickle.dumps(m)), 0)[K.PC_SHARED] == 0.0
    m.partial_fit(X[100:110], Y[100:110])
    assert _tag(m, 0)[K.PC_SHARED] == 0.0
    m.predict(X[110])
    m._grow()
    assert _tag(m, 0)[K.PC_SHARED] == 0.0
    one = LWPR(3, 1, **SHARED)  # one output: nothing to share
    one.partial_fit(X[:100], Y[:100, :1])
    one.predict(X[100])
    assert _tag(one, 0)[K.PC_SHARED] == 0.0
