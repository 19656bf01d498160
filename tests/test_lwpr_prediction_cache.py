"""The one-sample prediction's cache: an update of the sample just predicted reuses the
prediction's distances and RF predictions, and is bit for bit the update without them, in the
state tests' configurations and the reference rules, whatever happens between the prediction
and the update."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from motorlearn.lwpr import LWPR
from motorlearn.lwpr import _kernels as K
from test_lwpr_state import CONFIGS as STATE_CONFIGS
from test_lwpr_state import _data

CONFIGS = {**STATE_CONFIGS, "reference-rules": dict(rules="reference", init_D=[4.0, 9.0, 2.0])}


def _tag(m: LWPR, o: int) -> np.ndarray:
    cap = int(m._ibuf[o, K.I_CAP])
    return K._prediction_cache(m._scr[o], m.n_in, cap)[1]


@pytest.mark.parametrize("cfg", sorted(CONFIGS))
def test_update_after_its_prediction_equals_the_update_alone(cfg: str) -> None:
    X, Y = _data(1, 700)
    cached = LWPR(3, 2, **CONFIGS[cfg])
    cached.partial_fit(X[:200], Y[:200])
    plain = copy.deepcopy(cached)
    rng = np.random.default_rng(2)
    for t in range(200, len(X)):
        x, y = X[t], Y[t]
        step = t % 7
        if step == 0:  # the loop's case: predict, then learn the same sample
            cached.predict(x)
        elif step == 1:  # a cutoff above update_cutoff: the distances only are reused
            cached.predict(x, cutoff=0.3)
        elif step == 2:  # the prediction of another sample: nothing is reused
            cached.predict(x + rng.normal(0.0, 0.05, 3))
        elif step == 3:  # a batch update in between: nothing is reused
            cached.predict(x)
            cached.partial_fit(X[t - 1 : t], Y[t - 1 : t])
            plain.partial_fit(X[t - 1 : t], Y[t - 1 : t])
        elif step == 4:  # update_cutoff lowered below the prediction's cutoff
            cached.predict(x, cutoff=0.01)
            cached.update_cutoff = plain.update_cutoff = 0.005
        elif step == 5:  # the sign of a zero input differs between prediction and update
            x = x.copy()
            x[1] = 0.0
            xp = x.copy()
            xp[1] = -0.0
            cached.predict(xp)
        if step in (0, 1):  # the prediction left the cache for this update
            assert all(_tag(cached, o)[K.PC_VALID] == 1.0 for o in range(2))
        out_c = cached.update(x, y)
        out_p = plain.update(x, y)
        assert all(_tag(cached, o)[K.PC_VALID] == 0.0 for o in range(2))
        np.testing.assert_array_equal(out_c, out_p)
        if step == 4:
            cached.update_cutoff = plain.update_cutoff = 0.001
    assert cached.state_bytes() == plain.state_bytes()
    assert cached.n_rfs == plain.n_rfs and min(cached.n_rfs) > 5  # RFs were added on the way


def test_a_relayout_or_a_copy_starts_with_an_empty_prediction_cache() -> None:
    """Growing the capacity, copying or loading the model starts from an empty cache."""
    X, Y = _data(3, 300)
    m = LWPR(3, 2, init_D=[50.0, 50.0, 50.0])
    m.partial_fit(X[:10], Y[:10])
    m.predict(X[10])
    assert _tag(m, 0)[K.PC_VALID] == 1.0
    assert _tag(copy.deepcopy(m), 0)[K.PC_VALID] == 0.0
    assert _tag(pickle.loads(pickle.dumps(m)), 0)[K.PC_VALID] == 0.0
    cap = int(m._ibuf[0, K.I_CAP])
    m._grow()
    assert int(m._ibuf[0, K.I_CAP]) == 2 * cap and _tag(m, 0)[K.PC_VALID] == 0.0
