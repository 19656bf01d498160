"""Bad input to the LWPR core: a ValueError naming the parameter and the value, and no change.

Every refused call must leave ``state_bytes()`` identical (LWPR_API.md). Accepted
conversions: float32, ints and Python lists are converted to float64.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from motorlearn.lwpr import LWPR


def _trained(n_in: int = 2, n_out: int = 1, n: int = 300, seed: int = 0, **kw) -> LWPR:
    rng = np.random.default_rng(seed)
    m = LWPR(n_in, n_out, **kw)
    X = rng.uniform(-1, 1, size=(n, n_in))
    Y = np.column_stack([np.sin(2 * X[:, 0]) + j * X[:, -1] for j in range(n_out)])
    m.partial_fit(X, Y)
    return m


@pytest.fixture
def model() -> LWPR:
    return _trained()


def _names(msg: str, name: str) -> bool:
    """Does the message name the parameter (as a whole word, case-insensitive)?"""
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", msg, re.I) is not None


def _refused(model: LWPR, call, name: str, *value_words: str) -> str:
    before = model.state_bytes()
    with pytest.raises(ValueError) as info:
        call()
    msg = str(info.value)
    assert _names(msg, name), f"message does not name {name!r}: {msg!r}"
    for word in value_words:
        assert word.lower() in msg.lower(), f"message does not show value {word!r}: {msg!r}"
    assert model.state_bytes() == before, "a refused call changed the model"
    return msg


# ------------------------------------------------------------------ NaN / inf in data
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_update_rejects_non_finite_x_and_y(model, bad):
    word = "nan" if np.isnan(bad) else "inf"
    _refused(model, lambda: model.update(np.array([0.1, bad]), np.array([0.5])), "x", word)
    _refused(model, lambda: model.update(np.array([0.1, 0.2]), np.array([bad])), "y", word)
    _refused(model, lambda: model.update(np.array([0.1, 0.2]), bad), "y", word)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_partial_fit_rejects_non_finite_anywhere_in_the_batch(model, bad):
    """A bad value in the LAST row must leave the model untouched (validate before updating)."""
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, size=(100, 2))
    Y = np.sin(X[:, :1])
    Xb = X.copy()
    Xb[-1, 1] = bad
    _refused(model, lambda: model.partial_fit(Xb, Y), "X")
    Yb = Y.copy()
    Yb[-1, 0] = bad
    _refused(model, lambda: model.partial_fit(X, Yb), "Y")


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_predict_and_jacobian_reject_non_finite(model, bad):
    _refused(model, lambda: model.predict(np.array([bad, 0.0])), "X")
    _refused(model, lambda: model.predict(np.array([[0.0, 0.0], [bad, 0.0]])), "X")
    _refused(model, lambda: model.predict_jacobian(np.array([0.0, bad])), "x")


# ------------------------------------------------------------------ shapes and lengths
def test_update_wrong_lengths(model):
    _refused(model, lambda: model.update(np.zeros(3), np.zeros(1)), "x", "3")
    _refused(model, lambda: model.update(np.zeros(1), np.zeros(1)), "x", "1")
    _refused(model, lambda: model.update(np.zeros(2), np.zeros(2)), "y", "2")
    _refused(model, lambda: model.update(np.zeros((2, 2)), np.zeros(1)), "x")
    _refused(model, lambda: model.update(np.zeros(0), np.zeros(1)), "x")


def test_update_scalar_y_needs_single_output():
    m = _trained(n_out=2)
    _refused(m, lambda: m.update(np.zeros(2), 1.0), "y")


def test_partial_fit_wrong_shapes(model):
    X = np.zeros((10, 2))
    _refused(model, lambda: model.partial_fit(np.zeros((10, 3)), np.zeros(10)), "X", "3")
    _refused(model, lambda: model.partial_fit(X, np.zeros(9)), "Y", "9")
    _refused(model, lambda: model.partial_fit(X, np.zeros((10, 2))), "Y", "2")
    _refused(model, lambda: model.partial_fit(np.zeros((10, 2, 1)), np.zeros(10)), "X")


def test_predict_wrong_shapes(model):
    _refused(model, lambda: model.predict(np.zeros(3)), "X", "3")
    _refused(model, lambda: model.predict(np.zeros((4, 3))), "X", "3")
    _refused(model, lambda: model.predict(np.zeros((4, 2, 1))), "X")
    _refused(model, lambda: model.predict_jacobian(np.zeros(5)), "x", "5")


@pytest.mark.parametrize("cutoff", [-0.1, np.nan, 1.5])
def test_predict_bad_cutoff(model, cutoff):
    _refused(model, lambda: model.predict(np.zeros(2), cutoff=cutoff), "cutoff", str(cutoff))


# ------------------------------------------------------------------ non-numeric
@pytest.mark.parametrize(
    "bad",
    [
        ["a", "b"],
        np.array(["0.1", "0.2"]),
        np.array([object(), object()], dtype=object),
        np.array([1 + 2j, 0.5]),
        None,
        "x",
    ],
    ids=["str-list", "str-array", "object-array", "complex", "None", "str"],
)
def test_non_numeric_input(model, bad):
    _refused(model, lambda: model.update(bad, np.array([0.5])), "x")
    _refused(model, lambda: model.update(np.zeros(2), bad), "y")
    _refused(model, lambda: model.predict(bad), "X")


def test_non_numeric_batch(model):
    X = np.array([["a", "b"]] * 3)
    _refused(model, lambda: model.partial_fit(X, np.zeros(3)), "X")
    _refused(model, lambda: model.partial_fit(np.zeros((3, 2)), ["a", "b", "c"]), "Y")


# ------------------------------------------------------------------ constructor
@pytest.mark.parametrize(
    ("args", "name", "word"),
    [
        ((0, 1), "n_in", "0"),
        ((-2, 1), "n_in", "-2"),
        ((2.5, 1), "n_in", "2.5"),
        ((2, 0), "n_out", "0"),
        (("2", 1), "n_in", "2"),
    ],
)
def test_bad_dimensions(args, name, word):
    with pytest.raises(ValueError) as info:
        LWPR(*args)
    assert _names(str(info.value), name) and word in str(info.value)


BAD_HYPER = [
    ("w_gen", -0.1, "-0.1"),
    ("w_gen", 1.5, "1.5"),
    ("w_gen", np.nan, "nan"),
    ("w_gen", "abc", "abc"),
    ("w_gen", None, "None"),
    ("w_prune", -0.5, "-0.5"),
    ("w_prune", np.nan, "nan"),
    ("init_lambda", 0.0, "0"),
    ("init_lambda", 1.5, "1.5"),
    ("init_lambda", -0.2, "-0.2"),
    ("final_lambda", 0.0, "0"),
    ("final_lambda", 1.0001, "1.0001"),
    ("tau_lambda", -1.0, "-1"),
    ("tau_lambda", 2.0, "2"),
    ("tau_lambda", np.nan, "nan"),
    ("init_D", -25.0, "-25"),
    ("init_D", 0.0, "0"),
    ("init_D", np.nan, "nan"),
    ("init_D", np.array([[1.0, 2.0], [2.0, 1.0]]), "init_D"),  # eigenvalues 3, -1
    ("init_D", np.array([[1.0, 0.5], [0.0, 1.0]]), "init_D"),  # not symmetric
    ("init_D", np.array([1.0, -1.0]), "-1"),  # diagonal with a negative entry
    ("init_D", np.ones(3), "init_D"),  # wrong length
    ("init_D", np.eye(3), "init_D"),  # wrong shape
    ("init_D", "big", "big"),
    ("init_alpha", -50.0, "-50"),
    ("init_alpha", 0.0, "0"),
    ("init_alpha", np.ones((3, 3)), "init_alpha"),
    ("init_alpha", np.array([[1.0, -1.0], [1.0, 1.0]]), "-1"),
    ("kernel", "cauchy", "cauchy"),
    ("kernel", 3, "3"),
    ("meta_rate", -1.0, "-1"),
    ("meta_rate", np.inf, "inf"),
    ("penalty", -1e-6, "-1e-06"),
    ("init_S2", -1.0, "-1"),
    ("add_threshold", -0.5, "-0.5"),
    ("collapse_ratio", -0.01, "-0.01"),
    ("collapse_ratio", 1.0, "1"),
    ("collapse_ratio", np.nan, "nan"),
    ("norm_in", 0.0, "0"),
    ("norm_in", -1.0, "-1"),
    ("norm_in", np.ones(3), "norm_in"),
    ("norm_out", 0.0, "0"),
    ("norm_out", np.nan, "nan"),
]


@pytest.mark.parametrize(("name", "value", "word"), BAD_HYPER)
def test_bad_hyper_parameter_in_constructor(name, value, word):
    with pytest.raises(ValueError) as info:
        LWPR(2, 1, **{name: value})
    msg = str(info.value)
    assert _names(msg, name), msg
    assert word.lower() in msg.lower(), msg


@pytest.mark.parametrize(("name", "value", "word"), BAD_HYPER)
def test_bad_hyper_parameter_set_between_updates(model, name, value, word):
    """Setting a bad value raises, keeps the old value and leaves the state identical."""
    old = getattr(model, name)
    old_copy = np.array(old, copy=True) if isinstance(old, np.ndarray) else old
    settable = name in {"init_D", "init_alpha", "w_gen", "w_prune", "meta_rate", "penalty"}
    before = model.state_bytes()
    try:
        setattr(model, name, value)
    except ValueError as exc:
        msg = str(exc)
        assert _names(msg, name), msg
        assert word.lower() in msg.lower(), msg
    except AttributeError:
        # a read-only hyper-parameter is acceptable, except for those the API makes settable
        assert not settable, f"{name} must be settable between updates"
    else:
        pytest.fail(f"setting {name}={value!r} was accepted")
    assert model.state_bytes() == before
    now = getattr(model, name)
    if isinstance(old_copy, np.ndarray):
        np.testing.assert_array_equal(now, old_copy)
    else:
        assert now == old_copy or (now != now and old_copy != old_copy)


def test_good_settable_values_are_accepted_and_validated_the_same(model):
    model.init_D = np.diag([10.0, 40.0])
    np.testing.assert_allclose(np.asarray(model.init_D), np.diag([10.0, 40.0]))
    model.init_D = 30.0
    model.init_alpha = 100.0
    model.w_gen = 0.3
    assert model.w_gen == 0.3


def test_new_init_d_applies_to_new_rfs_only(model):
    """The paper re-initialises D each session: RFs created afterwards get the new D."""
    k0 = model.n_rfs[0]
    D_old = np.array(model.rfs(0).D, copy=True)
    model.init_D = np.diag([7.0, 9.0])
    model.update(np.array([30.0, 30.0]), np.array([1.0]))  # far away: a new RF
    rf = model.rfs(0)
    assert model.n_rfs[0] == k0 + 1
    np.testing.assert_array_equal(rf.D[:k0], D_old)
    np.testing.assert_allclose(rf.D[k0], np.diag([7.0, 9.0]), rtol=1e-12)


# ------------------------------------------------------------------ accepted conversions
def test_float32_lists_and_ints_are_converted_to_float64():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, size=(60, 2)).astype(np.float32)
    y = np.sin(X[:, 0]).astype(np.float32)
    a, b, c = LWPR(2, 1), LWPR(2, 1), LWPR(2, 1)
    for xi, yi in zip(X, y, strict=True):
        pa = a.update(xi, yi)
        pb = b.update(xi.astype(np.float64).tolist(), [float(yi)])
        assert pa.dtype == np.float64
        np.testing.assert_array_equal(pa, pb)
    c.partial_fit(X.tolist(), y.astype(np.float64).tolist())
    assert a.state_bytes() == b.state_bytes() == c.state_bytes()
    assert a.predict(X[:3]).dtype == np.float64
    np.testing.assert_array_equal(a.predict(X[:3]), a.predict(X[:3].astype(np.float64)))
    # ints
    d = LWPR(2, 1)
    d.update([1, 0], 2)
    e = LWPR(2, 1)
    e.update(np.array([1.0, 0.0]), np.array([2.0]))
    assert d.state_bytes() == e.state_bytes()


def test_partial_fit_returns_the_same_as_update_loop():
    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, size=(200, 2))
    y = np.sin(3 * X[:, 0]) * X[:, 1]
    a, b = LWPR(2, 1), LWPR(2, 1)
    pa = np.array([a.update(xi, yi) for xi, yi in zip(X, y, strict=True)])
    pb = b.partial_fit(X, y)
    assert pb.shape == (200, 1)
    np.testing.assert_array_equal(pa, pb)
    assert a.state_bytes() == b.state_bytes()


def test_strided_fortran_big_endian_and_read_only_inputs():
    """Non-contiguous, Fortran-ordered, big-endian and read-only arrays give the same model."""
    rng = np.random.default_rng(5)
    base = rng.uniform(-1, 1, size=(120, 4))
    X = np.ascontiguousarray(base[:, :2])
    y = np.sin(3 * X[:, 0]) + X[:, 1]
    ref = LWPR(2, 1)
    ref.partial_fit(X, y)
    ro = X.copy()
    ro.flags.writeable = False
    variants = {
        "strided": (base[:, :2], y),
        "strided-rows": (np.repeat(X, 2, axis=0)[::2], np.repeat(y, 2)[::2]),
        "fortran": (np.asfortranarray(X), y),
        "big-endian": (X.astype(">f8"), y.astype(">f8")),
        "read-only": (ro, y),
    }
    for name, (Xv, yv) in variants.items():
        m = LWPR(2, 1)
        m.partial_fit(Xv, yv)
        assert m.state_bytes() == ref.state_bytes(), name
        u = LWPR(2, 1)
        for i in range(Xv.shape[0]):
            u.update(Xv[i], yv[i : i + 1])
        assert u.state_bytes() == ref.state_bytes(), name
        np.testing.assert_array_equal(m.predict(Xv), ref.predict(X), err_msg=name)
