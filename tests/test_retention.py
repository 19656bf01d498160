"""The retention matrix, backward transfer, and the LWPR read-outs the interference diagnosis
uses (activations, local models, the session each RF was created in, forgetting by activation,
the update cutoff)."""

from __future__ import annotations

import numpy as np
import pytest

from motorlearn.experiments.retention import (
    SESSIONS,
    backward_transfer,
    retention_markdown,
    retention_matrix,
)
from motorlearn.lwpr import LWPR


def test_backward_transfer_by_hand():
    # errors: rows after session, columns task
    m = [[0.1, 1.0, 1.0, 2.0],
         [0.3, 0.2, 1.0, 2.0],
         [0.3, 0.2, 0.4, 2.0],
         [0.2, 0.3, 0.8, 1e-4]]
    b = backward_transfer(m)
    # final − just-trained over the three objects: (0.1 + 0.1 + 0.4) / 3
    assert b["difference"] == pytest.approx(0.2)
    assert b["ratio_by_task"] == pytest.approx([2.0, 1.5, 2.0])
    assert b["ratio"] == pytest.approx(5.5 / 3)
    # perfect retention: zero difference, ratio 1
    same = np.diag([0.1, 0.2, 0.4, 1.0])
    same[3, :3] = [0.1, 0.2, 0.4]
    assert backward_transfer(same)["difference"] == 0.0
    assert backward_transfer(same)["ratio"] == 1.0


def test_backward_transfer_refuses_a_non_square_matrix():
    with pytest.raises(ValueError, match="matrix"):
        backward_transfer(np.ones((3, 4)))
    with pytest.raises(ValueError, match="rows"):
        retention_matrix([[1.0, 2.0]], [1.0] * 4)


def test_retention_matrix_entry_and_table():
    rows = np.full((4, 4), 0.5)
    np.fill_diagonal(rows, 0.1)
    rm = retention_matrix(rows.tolist(), [1.0, 1.0, 1.0, 2.0])
    assert rm["rows"] == list(SESSIONS) and rm["columns"] == list(SESSIONS)
    assert rm["backward_transfer"]["difference"] == pytest.approx(0.4)
    md = retention_markdown(rm)
    assert "| object 1 | **0.1** | 0.5 | 0.5 | 0.5 |" in md
    assert "Lopez-Paz" in md and "+0.4" in md


def _linear_model(**kw) -> tuple[LWPR, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (400, 3))
    Y = np.column_stack([1.0 + X @ [2.0, -1.0, 0.5], -0.5 + X @ [0.0, 3.0, 1.0]])
    m = LWPR(3, 2, init_D=0.01, update_D=False, norm_in=[2.0, 1.0, 0.5], norm_out=[1.0, 4.0],
             **kw)
    for _ in range(3):
        m.partial_fit(X, Y)
    return m, X, Y


def test_local_models_reproduce_the_prediction_of_a_single_rf():
    """One very wide RF per output: its local model (slopes, mean, offset, in the units of x and
    y) is the whole prediction, and comes near the linear function's slopes (PLS with fewer
    projections than inputs is a biased regression)."""
    m, _, _ = _linear_model()
    assert m.n_rfs == (1, 1)
    Xt = np.random.default_rng(1).uniform(-1, 1, (20, 3))
    pred = m.predict(Xt)
    truth = [[2.0, -1.0, 0.5], [0.0, 3.0, 1.0]]
    for o in range(2):
        b, mx, b0 = m.local_models(o)
        np.testing.assert_allclose(b0 + (Xt - mx) @ b[0], pred[:, o], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(b[0], truth[o], atol=0.2)


def test_activations_are_eq_2_2_with_the_rfs_metric():
    m = LWPR(2, 1, init_D=[4.0, 1.0], update_D=False, w_gen=0.5, norm_in=[2.0, 1.0])
    rng = np.random.default_rng(2)
    X = rng.uniform(-2, 2, (200, 2))
    m.partial_fit(X, np.sin(X[:, 0]))
    r = m.rfs(0)
    x = np.array([[0.3, -0.4], [1.5, 0.9]])
    w = m.activations(x, 0)
    assert w.shape == (2, r.centers.shape[0])
    xn = x / np.array([2.0, 1.0])
    d = xn[:, None, :] - r.centers[None]
    q = np.einsum("tki,kij,tkj->tk", d, r.D, d)
    np.testing.assert_allclose(w, np.exp(-0.5 * q), rtol=1e-12)
    with pytest.raises(ValueError, match="X"):
        m.activations(np.zeros((2, 3)))


def test_update_cutoff_is_a_validated_hyper_parameter():
    m = LWPR(2, 1)
    assert m.update_cutoff == 0.001  # the reference's fixed value
    for bad in (-0.1, 1.0, float("nan"), "x"):
        with pytest.raises(ValueError, match="update_cutoff"):
            LWPR(2, 1, update_cutoff=bad)
    assert LWPR(2, 1, update_cutoff=0.2).get_params()["update_cutoff"] == 0.2


def test_update_cutoff_keeps_far_rfs_unchanged():
    """RF A at 0 (y = 1) and RF B at 3 (y = −1); samples at x = 2.2 activate A at 0.089 and B at
    0.73. With the reference's cutoff (0.001) A learns them too; with a cutoff of 0.1 it is
    left exactly as it was."""
    for cutoff, touched in ((0.001, True), (0.1, False)):
        m = LWPR(1, 1, init_D=1.0, update_D=False, w_gen=0.3, update_cutoff=cutoff)
        for x in np.linspace(-0.05, 0.05, 40):
            m.update([x], [1.0])
        for x in np.linspace(2.95, 3.05, 40):
            m.update([x], [-1.0])
        assert m.n_rfs == (2,)
        before = (m.rfs(0).n_data[0], m.local_models(0)[2][0])
        for _ in range(200):
            m.update([2.2], [-1.0])
        assert m.n_rfs == (2,)
        after = (m.rfs(0).n_data[0], m.local_models(0)[2][0])
        assert (after != before) == touched


def test_forget_by_activation_protects_an_rf_that_new_data_barely_reach():
    """An RF trained on 200 samples near 0, then given 2,000 samples at x = 2.8, where its
    activation is 0.02: with the reference's forgetting (λ per update) the weighted mean of
    its inputs moves all the way to 2.8 (its own data forgotten, though it received only 40
    samples' worth of weight); with forgetting by activation (λ^w) it stays nearer its own."""
    means = {}
    for by_w in (False, True):
        m = LWPR(1, 1, init_D=1.0, update_D=False, w_gen=0.01, init_lambda=0.99,
                 forget_by_activation=by_w)
        for x in np.linspace(-0.05, 0.05, 200):
            m.update([x], [1.0])
        for _ in range(2000):
            m.update([2.8], [-1.0])  # w = exp(-0.5 · 2.8²) ≈ 0.02 for the RF at 0
        assert m.n_rfs == (1,)
        means[by_w] = float(m.local_models(0)[1][0, 0])
    assert means[False] > 2.79
    assert means[True] < 1.0
    assert LWPR(1, 1, forget_by_activation=True).get_params()["forget_by_activation"] is True
    with pytest.raises(ValueError, match="forget_by_activation"):
        LWPR(1, 1, forget_by_activation="yes")


def test_forget_by_activation_off_is_the_reference_forgetting():
    """With every activation 1 (one RF, data at its centre) both rules discount alike."""
    a = LWPR(1, 1, init_D=1e-6, update_D=False)
    b = LWPR(1, 1, init_D=1e-6, update_D=False, forget_by_activation=True)
    for x in np.zeros(50):
        a.update([x], [2.0])
        b.update([x], [2.0])
    assert a.predict([[0.0]])[0, 0] == pytest.approx(b.predict([[0.0]])[0, 0], rel=1e-12)


def test_rf_sessions_label_each_rf_by_the_session_that_created_it():
    from motorlearn.learning.lwpr_model import LWPRInverseModel

    ranges = [[-1.0, 1.0]] * 8
    m = LWPRInverseModel(ranges, [[-1.0, 1.0]] * 2, update_D=False)
    rng = np.random.default_rng(3)
    sizes = []
    for s in range(3):
        X = rng.normal(0.3 * s - 0.3, 0.05, (300, 8))
        m.start_session(X)
        for x in X[:60]:
            m.lwpr.update(m.normalise_inputs(x), np.array([0.1 * s, -0.1 * s]))
        sizes.append(m.n_rfs()[0])
    lab = m.rf_sessions(0)
    assert lab.shape == (m.n_rfs()[0],)
    counts = [int(np.sum(lab == s)) for s in range(3)]
    assert counts == [sizes[0], sizes[1] - sizes[0], sizes[2] - sizes[1]]
    assert all(c > 0 for c in counts)


def _session(rng: np.random.Generator, force_sd: float, n: int = 400) -> np.ndarray:
    """(n, 8) physical inputs: the desired state spread as in an object session, the force
    inputs with standard deviation ``force_sd`` [N]."""
    x = rng.normal(0.0, 0.1, (n, 8))
    x[:, 6:8] = rng.normal(0.0, force_sd, (n, 2))
    return x


def _force_model(**kw):
    from motorlearn.learning.lwpr_model import LWPRInverseModel

    ranges = [[-1.0, 1.0]] * 6 + [[-18.0, 18.0]] * 2
    return LWPRInverseModel(ranges, [[-10.0, 10.0]] * 2, update_D=False, **kw)


def test_force_metric_session_is_eq_3_5_as_printed():
    rng = np.random.default_rng(0)
    m = _force_model()
    light, heavy = _session(rng, 0.6), _session(rng, 3.0)
    m.start_session(light)
    m.start_session(heavy)
    var = np.asarray(m.session_variances)
    expect = np.maximum(m.normalise_inputs(heavy).var(axis=0), m.variance_floor)
    np.testing.assert_allclose(var[1], expect, rtol=1e-12)
    np.testing.assert_allclose(m.lwpr.init_D if np.ndim(m.lwpr.init_D) == 1
                               else np.diag(m.lwpr.init_D), m.h / expect, rtol=1e-12)
    # the heavy session's RFs are about 5x wider in F than the light one's
    assert np.all(np.sqrt(var[1, 6:8] / var[0, 6:8]) > 4.0)


def test_force_metric_narrowest_keeps_later_rfs_as_narrow_in_force_as_the_first():
    rng = np.random.default_rng(1)
    m = _force_model(force_metric="narrowest")
    light, heavy = _session(rng, 0.6), _session(rng, 3.0)
    m.start_session(light)
    m.start_session(heavy)
    var = np.asarray(m.session_variances)
    # force inputs: the light session's variance; the desired-state inputs: the heavy one's own
    np.testing.assert_allclose(var[1, 6:8], var[0, 6:8], rtol=1e-12)
    np.testing.assert_allclose(var[1, :6], m.normalise_inputs(heavy).var(axis=0)[:6], rtol=1e-12)
    # a light session after a heavy one keeps its own (narrower) variance
    m2 = _force_model(force_metric="narrowest")
    m2.start_session(heavy)
    m2.start_session(light)
    v2 = np.asarray(m2.session_variances)
    np.testing.assert_allclose(v2[1, 6:8], m2.normalise_inputs(light).var(axis=0)[6:8], rtol=1e-12)
    # and the heavy session's RFs answer less on the light session's inputs
    share = {}
    for rule in ("session", "narrowest"):
        mm = _force_model(force_metric=rule)
        mm.start_session(light)
        for x in light[:100]:
            mm.lwpr.update(mm.normalise_inputs(x), np.zeros(2))
        mm.start_session(heavy)
        for x in heavy[:200]:
            mm.lwpr.update(mm.normalise_inputs(x), np.zeros(2))
        w = mm.lwpr.activations(mm.normalise_inputs(light[100:]), 0)
        later = mm.rf_sessions(0) == 1
        share[rule] = float(np.mean(w[:, later].sum(1) / w.sum(1)))
    assert share["narrowest"] < 0.5 * share["session"]


def test_force_sigma_max_caps_the_force_inputs_sigma_only():
    rng = np.random.default_rng(2)
    heavy = _session(rng, 3.0)
    m = _force_model(force_sigma_max=1.2)
    d = m.session_metric(heavy)
    free = _force_model().session_metric(heavy)
    np.testing.assert_allclose(d[:6], free[:6], rtol=1e-12)
    np.testing.assert_allclose(m.h / d[6:8], (1.2 / 18.0) ** 2, rtol=1e-12)
    # a session whose force spread is below the cap is unchanged
    light = _session(rng, 0.6)
    np.testing.assert_allclose(m.session_metric(light), _force_model().session_metric(light))
    # the variance floor still bounds it below
    tiny = _force_model(force_sigma_max=1e-6, variance_floor=1e-3).session_metric(heavy)
    np.testing.assert_allclose(m.h / tiny[6:8], 1e-3, rtol=1e-12)


@pytest.mark.parametrize("key, bad", [("force_metric", "widest"), ("force_metric", 1),
                                      ("force_sigma_max", -1.0), ("force_sigma_max", float("nan")),
                                      ("force_sigma_max", "2")])
def test_force_options_refuse_bad_values_naming_the_key(key, bad):
    with pytest.raises(ValueError, match=key):
        _force_model(**{key: bad})


@pytest.mark.parametrize("key, bad", [("force_metric", "widest"), ("force_sigma_max", -2.0)])
def test_force_options_are_config_keys_refused_by_name(key, bad):
    from motorlearn.errors import ConfigError
    from motorlearn.experiments.config import config_from_dict

    with pytest.raises(ConfigError, match=rf"lwpr\.{key}"):
        config_from_dict({"lwpr": {key: bad}})


def test_add_threshold_is_a_config_key_passed_to_lwpr():
    from motorlearn.errors import ConfigError
    from motorlearn.experiments.config import config_from_dict
    from motorlearn.learning.lwpr_model import LWPRInverseModel

    cfg = config_from_dict({"lwpr": {"add_threshold": 0.95}})
    assert LWPRInverseModel.from_config(cfg).lwpr.get_params()["add_threshold"] == 0.95
    assert LWPRInverseModel.from_config(config_from_dict({})).lwpr.get_params()[
        "add_threshold"] == 0.5  # the reference's
    for bad in (0.0, -1.0, "0.9"):
        with pytest.raises(ConfigError, match=r"lwpr\.add_threshold"):
            config_from_dict({"lwpr": {"add_threshold": bad}})


def test_the_ablation_without_force_reads_every_lwpr_key_of_the_config():
    from motorlearn.experiments.config import config_from_dict
    from motorlearn.learning.lwpr_no_force import LWPRNoForceInverseModel

    cfg = config_from_dict({"lwpr": {"update_cutoff": 0.1, "forget_by_activation": True,
                                     "add_threshold": 0.9, "force_metric": "narrowest"}})
    p = LWPRNoForceInverseModel.from_config(cfg).lwpr.get_params()
    assert (p["update_cutoff"], p["forget_by_activation"], p["add_threshold"]) == (0.1, True, 0.9)
