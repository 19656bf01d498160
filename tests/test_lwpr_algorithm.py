"""LWPR algorithm: kernels, derivatives, PLS, RF creation / pruning, forgetting, Jacobian,
confidence, kernels and options, quality on the cross, and the serial / parallel code paths
(Vijayakumar, D'Souza & Schaal 2005; reference library lwpr 1.2.x)."""

from __future__ import annotations

import numpy as np
import pytest

from motorlearn.lwpr import LWPR
from motorlearn.lwpr import _kernels as K
from motorlearn.lwpr import model as lwpr_model
from motorlearn.lwpr._layout import (
    F_ALPHA,
    F_B,
    F_LAM,
    N_FIELDS,
    field_bases,
    field_strides,
    field_view,
    mirror_base,
    rf_offsets,
    row_length,
)


def cross(X: np.ndarray) -> np.ndarray:
    """The cross function of the LWPR paper."""
    x1, x2 = X[:, 0], X[:, 1]
    return np.maximum.reduce(
        [np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))]
    )


def grid41() -> np.ndarray:
    g = np.linspace(-1.0, 1.0, 41)
    return np.array([[a, b] for a in g for b in g])


# ----------------------------------------------------------------------------- layout, kernels


@pytest.mark.parametrize("n", [1, 2, 5])
@pytest.mark.parametrize("cap", [1, 16, 33])
def test_field_layout_partitions_the_buffer(n: int, cap: int) -> None:
    """Every double of a row belongs to exactly one (RF, field, element); the kernels'
    (base, stride) addressing agrees with the Python views."""
    size = int(row_length(n, cap))
    idx = np.arange(size, dtype=np.float64)
    seen = np.zeros(size, dtype=int)
    bases, strides = field_bases(n, cap), field_strides(n)
    for f in range(N_FIELDS):
        v = field_view(idx, f, n, cap).astype(int)
        assert v.shape == (cap, int(rf_offsets(n)[f + 1] - rf_offsets(n)[f]))
        assert np.array_equal(v[:, 0], bases[f] + np.arange(cap) * strides[f])
        seen[v.ravel()] += 1
    # after the fields: the transposed copy of c and m_diag, 2 n per RF
    mb = int(mirror_base(n, cap))
    assert mb == cap * int(rf_offsets(n)[-1])
    assert mb == bases[K.F_MX] + cap * strides[K.F_MX]  # (where the kernels find it)
    seen[mb:] += 1
    assert size - mb == 2 * n * cap
    assert np.all(seen == 1)


@pytest.mark.parametrize("kind", [0, 1])
def test_kernel_weight_and_derivatives(kind: int) -> None:
    h = 1e-5
    for q in [0.0, 0.3, 1.7, 3.2, 6.0]:
        w, d1, d2 = K.kernel_weight(q, kind)
        assert w == pytest.approx(K.kernel_w(q, kind), abs=1e-15)
        if kind == 1 and q >= 4.0:
            assert (w, d1, d2) == (0.0, 0.0, 0.0)  # bisquare: compact support
            continue
        wp = K.kernel_weight(q + h, kind)[0]
        wm = K.kernel_weight(max(q - h, 0.0), kind)[0]
        fd1 = (wp - wm) / (q + h - max(q - h, 0.0))
        assert d1 == pytest.approx(fd1, rel=1e-5, abs=1e-9)
        if q > h:
            fd2 = (K.kernel_weight(q + h, kind)[1] - K.kernel_weight(q - h, kind)[1]) / (2 * h)
            assert d2 == pytest.approx(fd2, rel=1e-5, abs=1e-9)
    assert K.kernel_weight(np.nan, kind) == (0.0, 0.0, 0.0)
    assert K.kernel_weight(0.0, kind)[0] == 1.0


def _w_of_M(M: np.ndarray, dx: np.ndarray) -> float:
    return float(np.exp(-0.5 * np.sum((M @ dx) ** 2)))


def _J2_of_M(M: np.ndarray, gamma: float) -> float:
    return float(gamma * np.sum((M.T @ M) ** 2))


@pytest.mark.parametrize("diag_only", [True, False])
def test_dist_derivatives_against_finite_differences(diag_only: bool) -> None:
    rng = np.random.default_rng(3)
    n = 4
    M = np.triu(rng.normal(0, 0.7, (n, n))) + 2.0 * np.eye(n)
    if diag_only:
        M = np.diag(np.diag(M))
    D = M.T @ M
    dx = rng.normal(0, 0.4, n)
    gamma = 0.3
    w = _w_of_M(M, dx)
    dwdM, dJ2dM, ddw, ddJ2 = K.dist_derivatives(M, D, dx, -0.5 * w, 0.25 * w, gamma, diag_only,
                                                True)  # fmt: skip
    h = 1e-5
    for i in range(n):
        for j in range(n):
            active = (j == i) if diag_only else (j >= i)
            if not active:
                assert dwdM[i, j] == 0.0 and dJ2dM[i, j] == 0.0
                continue
            E = np.zeros((n, n))
            E[i, j] = h
            wp, wm = _w_of_M(M + E, dx), _w_of_M(M - E, dx)
            assert dwdM[i, j] == pytest.approx((wp - wm) / (2 * h), rel=1e-6, abs=1e-10)
            jp, jm = _J2_of_M(M + E, gamma), _J2_of_M(M - E, gamma)
            assert dJ2dM[i, j] == pytest.approx((jp - jm) / (2 * h), rel=1e-6, abs=1e-9)
            h2 = 1e-3  # second differences: a larger step (round-off ~ eps / h²)
            E2 = E * (h2 / h)
            wp, wm = _w_of_M(M + E2, dx), _w_of_M(M - E2, dx)
            assert ddw[i, j] == pytest.approx((wp - 2 * w + wm) / h2**2, rel=1e-4)
            jp, j0, jm = _J2_of_M(M + E2, gamma), _J2_of_M(M, gamma), _J2_of_M(M - E2, gamma)
            assert ddJ2[i, j] == pytest.approx((jp - 2 * j0 + jm) / h2**2, rel=1e-4)


# ----------------------------------------------------------------------------- one RF: PLS = WLS


def test_single_rf_pls_equals_weighted_least_squares() -> None:
    """One RF, D fixed, n_proj = n_in: the local model equals the weighted least-squares fit
    of y on [1, x] with weights w_t λ^(N-1-t) (activation × forgetting).

    Incremental PLS agrees with the batch fit up to the sampling fluctuation of its
    directions u_r, p_r inside the memory window (statistics of past samples were taken with
    slightly different projections): about 1e-2 here, for outputs of magnitude ~2, also on
    noiseless data. With λ = 1 the transient of the first directions is never forgotten and
    the error decays only like 1/N, so a constant λ < 1 is used.
    """
    rng = np.random.default_rng(0)
    N, lam = 20000, 0.995
    X = rng.uniform(-1, 1, (N, 2))
    y = 0.3 + 1.5 * X[:, 0] - 0.7 * X[:, 1] + 0.4 * X[:, 0] * X[:, 1] + 0.05 * rng.normal(size=N)
    m = LWPR(2, 1, init_D=0.5, update_D=False, init_lambda=lam, final_lambda=lam, w_gen=0.1)
    m.partial_fit(X, y)
    assert m.n_rfs == (1,)
    rf = m.rfs(0)
    assert rf.n_proj[0] == 2
    c, D = rf.centers[0], rf.D[0]
    dX = X[1:] - c  # the first sample only created the RF
    w = np.exp(-0.5 * np.einsum("ni,ij,nj->n", dX, D, dX)) * lam ** np.arange(N - 2, -1, -1)
    A = np.hstack([np.ones((N - 1, 1)), X[1:]])
    sw = np.sqrt(w)
    coef = np.linalg.lstsq(A * sw[:, None], y[1:] * sw, rcond=None)[0]
    Xt = rng.uniform(-1, 1, (200, 2))
    wls = coef[0] + Xt @ coef[1:]
    pred = m.predict(Xt, cutoff=0.0)[:, 0]
    assert np.max(np.abs(pred - wls)) < 0.02
    _, J = m.predict_jacobian(np.zeros(2), cutoff=0.0)
    assert J[0] == pytest.approx(coef[1:], abs=0.02)  # one RF: J = the local slope
    # the activation used by the model is the kernel of the stored metric
    _, wmax = m.predict(Xt[:5], return_max_w=True)
    dT = Xt[:5] - c
    assert wmax[:, 0] == pytest.approx(np.exp(-0.5 * np.einsum("ni,ij,nj->n", dT, D, dT)))


# ----------------------------------------------------------------------------- projections


def test_projection_addition_rule() -> None:
    """A projection is added when the cv error ratio is below add_threshold, once enough
    data reached the newest projection, and never beyond n_in (ref. check_add_projection)."""
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (3000, 3))
    y = np.sin(X.sum(axis=1))
    kw = dict(init_D=0.2, update_D=False)
    eager = LWPR(3, 1, add_threshold=1e9, **kw)
    eager.partial_fit(X[:400], y[:400])
    assert eager.rfs(0).n_proj[0] == 2  # too little data: n_data·(1-λ) ≤ 0.5
    eager.partial_fit(X[400:], y[400:])
    assert eager.n_rfs == (1,)
    assert eager.rfs(0).n_proj[0] == 3  # = n_in, the maximum
    never = LWPR(3, 1, add_threshold=1e-12, **kw)
    never.partial_fit(X, y)
    assert never.rfs(0).n_proj[0] == 2
    one = LWPR(1, 1, **kw)
    one.partial_fit(X[:500, :1], y[:500])
    assert one.rfs(0).n_proj[0] == 1  # n_in = 1: a single projection
    # the added projection contributes: with it a 3-D linear target is fitted (up to the
    # fluctuation of the incremental directions, see the WLS test)
    lin = LWPR(3, 1, add_threshold=1e9, init_lambda=0.995, final_lambda=0.995, **kw)
    A = rng.uniform(-1, 1, (20000, 3)) * [1.0, 0.3, 3.0]
    lin.partial_fit(A, A @ np.array([1.0, -2.0, 0.5]))
    assert lin.rfs(0).n_proj[0] == 3
    At = rng.uniform(-1, 1, (50, 3)) * [1.0, 0.3, 3.0]
    assert np.max(np.abs(lin.predict(At, cutoff=0.0)[:, 0] - At @ [1.0, -2.0, 0.5])) < 0.02


# ----------------------------------------------------------------------------- RF creation


def test_rf_creation_follows_w_gen_and_copies_the_most_active_metric() -> None:
    m = LWPR(1, 1, init_D=25.0, update_D=False, w_gen=0.1)
    for _ in range(10):
        m.update([0.0], 1.0)  # RF 0 at 0, trustworthy after > 2 samples
    assert m.n_rfs == (1,)
    assert bool(m.rfs(0).trustworthy[0])
    m.init_D = 100.0  # affects only RFs created from now on
    assert m.rfs(0).D[0, 0, 0] == 25.0
    # w = exp(-12.5 dx²) = 0.05: below w_gen, above 0.1·w_gen → copy D of RF 0
    dx = np.sqrt(-np.log(0.05) / 12.5)
    m.update([dx], 1.0)
    assert m.n_rfs == (2,)
    assert m.rfs(0).centers[1, 0] == pytest.approx(dx)
    assert m.rfs(0).D[1, 0, 0] == 25.0
    # w = exp(-12.5·0.49²)·... well below 0.1·w_gen for both RFs → init_D
    m.update([-1.5], 0.0)
    assert m.n_rfs == (3,)
    assert m.rfs(0).D[2, 0, 0] == 100.0
    # activation above w_gen: no new RF
    m.update([0.05], 1.0)
    assert m.n_rfs == (3,)
    # an untrustworthy nearest RF is not copied: RF 2 has seen 0 updates
    m.init_D = 64.0
    m.update([-1.5 + np.sqrt(-np.log(0.05) / 50.0)], 0.0)
    assert m.n_rfs == (4,)
    assert m.rfs(0).D[3, 0, 0] == 64.0


# ----------------------------------------------------------------------------- pruning


@pytest.mark.parametrize("narrow_first", [False, True])
def test_pruning_removes_the_wider_of_two_overlapping_rfs(narrow_first: bool) -> None:
    """As the reference's C code (its documentation says the narrower one; on the rule suite
    removing the narrower cost 2.2x nMSE on the 25-D cross, benchmarks/README.md)."""
    d1, d2 = (40.0, 25.0) if narrow_first else (25.0, 40.0)
    m = LWPR(1, 1, init_D=d1, update_D=False, w_gen=0.95, w_prune=0.85)
    m.update([0.0], 1.0)
    m.init_D = d2
    m.update([0.1], 1.0)  # w = exp(-0.5·d1·0.01) < w_gen: second RF at 0.1 with D = d2
    assert m.n_rfs == (2,) and m.n_pruned == (0,)
    m.update([0.05], 1.0)  # both activations > w_prune
    assert m.n_rfs == (1,) and m.n_pruned == (1,)
    rf = m.rfs(0)
    assert rf.D[0, 0, 0] == pytest.approx(40.0, rel=1e-14)  # the narrower RF survives
    assert rf.centers[0, 0] == (0.0 if narrow_first else 0.1)
    off = LWPR(1, 1, init_D=d1, update_D=False, w_gen=0.95, w_prune=1.0)
    for x in (0.0, 0.1, 0.05):
        off.update([x], 1.0)
    assert off.n_rfs == (2,) and off.n_pruned == (0,)  # w_prune = 1: the C code's "never"


@pytest.mark.parametrize("update_D", [True, False])
def test_an_rf_whose_metric_collapsed_is_removed(update_D: bool) -> None:
    """With distance-metric adaptation on, an RF that an update leaves with some |M_ii|
    below collapse_ratio (0.01) of init_D's pivot is removed (M_ii -> 0 is absorbing for the
    leave-one-out gradient); other RFs, and models with update_D off, are left alone."""
    from motorlearn.lwpr._layout import F_C, F_MG

    assert LWPR(2).collapse_ratio == 0.0  # off by default (rule suite)
    m = LWPR(2, 1, init_D=25.0, w_gen=0.2, update_D=update_D, collapse_ratio=0.01)
    for x in ([0.0, 0.0], [0.6, 0.0], [0.0, 0.6]):
        m.update(x, 1.0)
    assert m.n_rfs == (3,)
    cap = int(m._ibuf[0, 3])
    mg = field_view(m._fbuf[0], F_MG, 2, cap)
    centres = field_view(m._fbuf[0], F_C, 2, cap)[:3].copy()
    mg[0, 1] = 0.9 * 0.01 * 5.0  # RF 0 now infinitely wide along x2, or nearly
    mg[2, 0] = 1.1 * 0.01 * 5.0  # RF 2 just above the limit
    m.update([0.0, 0.0], 1.0)  # updates RF 0 (w = 1) and RF 2 (w > 0.001)
    rf = m.rfs(0)
    c = np.array(rf.centers)
    mgs = np.sqrt(np.array(rf.D)[:, [0, 1], [0, 1]])
    kept2 = int(np.flatnonzero(np.all(c == centres[2], axis=1))[0])
    assert mgs[kept2, 0] == pytest.approx(1.1 * 0.01 * 5.0)  # RF 2 kept
    if update_D:
        # RF 0 removed; no other RF covers (0, 0) above w_gen, so a fresh one is made there
        assert m.n_rfs == (3,) and m.n_pruned == (1,)
        k0 = int(np.flatnonzero(np.all(c == centres[0], axis=1))[0])
        assert mgs[k0].tolist() == [5.0, 5.0] and np.array(rf.n_data)[k0] < 1.0
    else:
        assert m.n_rfs == (3,) and m.n_pruned == (0,)
        assert mgs[0, 1] == pytest.approx(0.9 * 0.01 * 5.0)


def test_collapsed_rf_removal_fixes_the_cross_ridge_at_seed_4() -> None:
    """Cross task, MATLAB settings, benchmark seed 4: under this library's former rules one
    RF on the x2 = 0 ridge widened along x2 until M22 = 7e-71 (test nMSE 0.11); the rule
    (collapse_ratio = 0.01, now opt-in) keeps every M_ii above 1% of init_D's pivot."""
    rng = np.random.default_rng(4)
    X = rng.uniform(-1.0, 1.0, size=(500, 2))
    y = cross(X) + 0.1 * rng.standard_normal(500)
    order_rng = np.random.default_rng(10_004)
    m = LWPR(2, 1, init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True,
             collapse_ratio=0.01)  # fmt: skip
    for _ in range(20):
        o = order_rng.permutation(500)
        m.partial_fit(X[o], y[o])
    G = grid41()
    p = m.predict(G)[:, 0]
    nmse = np.mean((p - cross(G)) ** 2) / np.var(cross(G))
    assert nmse < 0.04
    mg = np.abs(np.array(m.rfs(0).M)[:, [0, 1], [0, 1]])
    assert mg.min() >= 0.01 * 5.0
    off = LWPR(2, 1, init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True,
               collapse_ratio=0.0)  # fmt: skip
    order_rng = np.random.default_rng(10_004)
    for _ in range(20):
        o = order_rng.permutation(500)
        off.partial_fit(X[o], y[o])
    p = off.predict(G)[:, 0]
    # with the reference's step limit and pruning (the default rules since the rule suite)
    # the ridge RF no longer collapses at this seed, rule or no rule
    assert np.mean((p - cross(G)) ** 2) / np.var(cross(G)) < 0.04


def test_default_w_prune_is_the_documented_0_9() -> None:
    assert LWPR(2, 1).w_prune == 0.9


# ----------------------------------------------------------------------------- forgetting


def test_forgetting_schedule_and_discounted_counts() -> None:
    l0, lf, tau = 0.9, 0.999, 0.99
    m = LWPR(1, 1, init_D=1.0, update_D=False, init_lambda=l0, final_lambda=lf,
             tau_lambda=tau)  # fmt: skip
    T = 300
    m.partial_fit(np.full((T + 1, 1), 0.2), np.zeros(T + 1))
    lam = m._field(0, F_LAM)[0, 0]
    expected = lf + (l0 - lf) * tau**T  # closed form of λ ← τλ + λ_f(1 - τ)
    assert lam == pytest.approx(expected, rel=1e-12)
    nd, la = 1e-10, l0
    for _ in range(T):
        nd = nd * la + 1.0
        la = tau * la + lf * (1 - tau)
    assert m.rfs(0).n_data[0] == pytest.approx(nd, rel=1e-12)


def test_forgetting_lets_the_local_model_track_a_changed_target() -> None:
    X = np.full((1, 1), 0.3)

    def run(lam: float) -> float:
        m = LWPR(1, 1, init_D=1.0, update_D=False, init_lambda=lam, final_lambda=lam)
        m.partial_fit(np.full((2000, 1), 0.3), np.ones(2000))
        m.partial_fit(np.full((200, 1), 0.3), -np.ones(200))
        return float(m.predict(X)[0, 0])

    assert run(0.95) < -0.99  # fast forgetting: the new target
    assert run(1.0) == pytest.approx((1999 - 200) / 2199, abs=1e-3)  # no forgetting: the mean


# ----------------------------------------------------------------------------- prediction


def test_update_returns_the_prediction_before_the_update() -> None:
    rng = np.random.default_rng(4)
    m = LWPR(2, 2, init_D=4.0)
    X = rng.uniform(-1, 1, (400, 2))
    Y = np.c_[np.sin(2 * X[:, 0]), X[:, 1] ** 2]
    first = m.update(X[0], Y[0])
    assert np.all(np.isnan(first))  # no RF yet: a clear signal, not 0
    for x, y in zip(X[1:], Y[1:], strict=True):
        before = m.predict(x)
        got = m.update(x, y)
        assert np.array_equal(got, before, equal_nan=True)
    assert np.all(np.isfinite(m.predict(X[:20])))


def test_partial_fit_equals_repeated_update_across_growth() -> None:
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (1500, 3))
    Y = np.c_[np.sin(3 * X[:, 0]) * X[:, 1], np.cos(2 * X[:, 2])]
    a = LWPR(3, 2, init_D=30.0, meta=True)
    b = LWPR(3, 2, init_D=30.0, meta=True)
    pa = np.array([a.update(x, y) for x, y in zip(X, Y, strict=True)])
    pb = b.partial_fit(X, Y)
    assert max(a.n_rfs) > 2 * lwpr_model.INITIAL_CAPACITY  # the buffers grew several times
    assert np.array_equal(pa, pb, equal_nan=True)
    assert a.state_bytes() == b.state_bytes()


def test_no_trustworthy_rf_gives_fill_value_and_infinite_conf() -> None:
    m = LWPR(2, 1)
    m.update([0.0, 0.0], 1.0)
    y, conf, w = m.predict(np.zeros(2), return_conf=True, return_max_w=True)
    assert np.isnan(y[0]) and np.isinf(conf[0]) and w[0] == 1.0
    assert m.predict(np.zeros(2), fill_value=0.0)[0] == 0.0
    y, J = m.predict_jacobian(np.zeros(2))
    assert np.isnan(y[0]) and np.all(np.isnan(J))


@pytest.mark.parametrize(("diag_only", "kernel"), [(True, "gaussian"), (False, "gaussian"),
                                                   (True, "bisquare"), (False, "bisquare")])  # fmt: skip
def test_jacobian_against_finite_differences(diag_only: bool, kernel: str) -> None:
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, (3000, 3))
    Y = np.c_[np.sin(2 * X[:, 0]) + X[:, 1] * X[:, 2], np.exp(-(X[:, 0] ** 2) - X[:, 2] ** 2)]
    m = LWPR(3, 2, init_D=6.0 if kernel == "bisquare" else 10.0, diag_only=diag_only,
             kernel=kernel, norm_in=[1.0, 2.0, 0.5], norm_out=[1.0, 3.0])  # fmt: skip
    m.partial_fit(X, Y)
    h = 1e-6
    for x in rng.uniform(-0.8, 0.8, (5, 3)):
        y, J = m.predict_jacobian(x, cutoff=0.0)
        assert np.allclose(y, m.predict(x, cutoff=0.0), rtol=1e-12, atol=1e-12)
        fd = np.empty_like(J)
        for i in range(3):
            e = np.zeros(3)
            e[i] = h
            fd[:, i] = (m.predict(x + e, cutoff=0.0) - m.predict(x - e, cutoff=0.0)) / (2 * h)
        assert np.allclose(J, fd, rtol=1e-5, atol=1e-6), (J, fd)


def test_confidence_widens_away_from_data_and_narrows_with_more_data() -> None:
    rng = np.random.default_rng(7)

    def train(n: int) -> LWPR:
        m = LWPR(1, 1, init_D=10.0)
        X = rng.uniform(0, 1, (n, 1))
        m.partial_fit(X, np.sin(3 * X[:, 0]) + 0.1 * rng.normal(size=n))
        return m

    m = train(3000)
    xs = np.linspace(1.0, 1.2, 9)[:, None]  # leaving the data
    _, conf = m.predict(xs, return_conf=True)
    assert np.all(np.isfinite(conf)) and np.all(np.diff(conf[:, 0]) > 0)
    _, c_in = m.predict(np.array([[0.5]]), return_conf=True)
    assert c_in[0, 0] < conf[0, 0]
    few = np.median([train(40).predict(np.array([[0.5]]), return_conf=True)[1][0, 0]
                     for _ in range(5)])  # fmt: skip
    many = np.median([train(4000).predict(np.array([[0.5]]), return_conf=True)[1][0, 0]
                      for _ in range(5)])  # fmt: skip
    assert few > many > 0.05  # ~ the noise level (0.1) with plenty of data


# ----------------------------------------------------------------------------- options


def test_bisquare_kernel_has_compact_support_and_learns() -> None:
    rng = np.random.default_rng(8)
    X = rng.uniform(-1, 1, (3000, 1))
    m = LWPR(1, 1, kernel="bisquare", init_D=10.0)
    m.partial_fit(X, np.sin(3 * X[:, 0]))
    Xt = np.linspace(-0.9, 0.9, 50)[:, None]
    assert np.sqrt(np.mean((m.predict(Xt)[:, 0] - np.sin(3 * Xt[:, 0])) ** 2)) < 0.08
    y, w = m.predict(np.array([20.0]), return_max_w=True)
    assert w[0] == 0.0 and np.isnan(y[0])  # exactly zero activation outside q < 4


def test_full_distance_metric_adapts_off_diagonal_and_stays_positive_definite() -> None:
    rng = np.random.default_rng(9)
    X = rng.uniform(-1, 1, (6000, 2))
    y = np.sin(4 * (X[:, 0] + X[:, 1]))  # varies along the diagonal only
    m = LWPR(2, 1, diag_only=False, init_D=4.0, init_alpha=100.0)
    m.partial_fit(X, y)
    rf = m.rfs(0)
    assert np.max(np.abs(rf.D[:, 0, 1])) > 0.5  # off-diagonal terms were learned
    assert np.allclose(rf.D, np.transpose(rf.D, (0, 2, 1)))
    assert np.allclose(rf.D, np.einsum("kli,klj->kij", rf.M, rf.M))  # D = MᵀM
    assert np.all(np.tril(rf.M, -1) == 0.0)
    assert np.all(np.linalg.eigvalsh(rf.D) > 0)
    diag = LWPR(2, 1, diag_only=True, init_D=4.0)
    diag.partial_fit(X, y)
    Dd = diag.rfs(0).D
    assert np.all(Dd[:, 0, 1] == 0.0) and np.all(Dd[:, 1, 0] == 0.0)


def test_meta_learning_adapts_the_learning_rates() -> None:
    rng = np.random.default_rng(10)
    X = rng.uniform(-1, 1, (4000, 2))
    y = cross(X)
    m = LWPR(2, 1, meta=True, init_alpha=250.0, diag_only=False)
    m.partial_fit(X, y)
    al = m._field(0, F_ALPHA)
    up = al[:, np.triu_indices(2)[0], np.triu_indices(2)[1]]
    assert np.all(np.isfinite(up)) and np.all(up > 0) and np.all(up <= np.exp(10) + 1e-6)
    assert np.any(np.abs(up - 250.0) > 1.0)
    # the step limit halves α and leaves b (ref.): with meta learning α = exp(b) at the
    # next meta step, so α stays within the clip range of b
    big = LWPR(2, 1, meta=True, init_alpha=1e5, diag_only=False)  # steps hit the limit
    big.partial_fit(X[:1500], y[:1500])
    iu = np.triu_indices(2)
    a = big._field(0, F_ALPHA)[:, iu[0], iu[1]]
    b = big._field(0, F_B)[:, iu[0], iu[1]]
    assert np.all(np.isfinite(a)) and np.all(a > 0) and np.all(np.isfinite(b))
    assert np.any(a < 1e5 / 1.9)  # α was halved somewhere
    assert np.any(~np.isclose(a, np.exp(b), rtol=1e-9))  # and b was left as it was
    no = LWPR(2, 1, meta=False, init_alpha=250.0, diag_only=False)
    no.partial_fit(X, y)
    up0 = no._field(0, F_ALPHA)[:, np.triu_indices(2)[0], np.triu_indices(2)[1]]
    assert np.all(up0 <= 250.0)  # without meta learning α only ever halves (step limit)


def test_update_D_false_keeps_every_metric_at_init_D() -> None:
    rng = np.random.default_rng(11)
    X = rng.uniform(-1, 1, (2000, 2))
    m = LWPR(2, 1, update_D=False, init_D=[9.0, 16.0])
    m.partial_fit(X, cross(X))
    assert np.all(m.rfs(0).D == np.diag([9.0, 16.0]))


def test_hyper_parameter_setters_validate_and_refuse_without_change() -> None:
    m = LWPR(2, 1)
    m.partial_fit(np.random.default_rng(0).uniform(-1, 1, (50, 2)), np.zeros(50))
    before = m.state_bytes()
    for name, bad in [("w_gen", -0.1), ("w_prune", 0.0), ("init_lambda", 1.5),
                      ("init_D", [[1.0, 2.0], [2.0, 1.0]]), ("init_alpha", -1.0),
                      ("meta", "yes"), ("penalty", float("nan"))]:  # fmt: skip
        with pytest.raises(ValueError, match=name):
            setattr(m, name, bad)
    assert m.state_bytes() == before
    m.w_gen = 0.3
    assert m.w_gen == 0.3 and m.state_bytes() != before


# ----------------------------------------------------------------------------- quality


def _cross_run(seed: int, **kw) -> tuple[float, int]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (500, 2))
    y = cross(X) + 0.1 * rng.normal(size=500)
    m = LWPR(2, 1, **kw)
    for _ in range(20):
        idx = rng.permutation(500)
        m.partial_fit(X[idx], y[idx])
    G = grid41()
    yt = cross(G)
    pred = m.predict(G, fill_value=0.0)[:, 0]
    return float(np.mean((pred - yt) ** 2) / np.var(yt)), m.n_rfs[0]


def test_cross_with_the_reference_matlab_settings() -> None:
    """Reference (C library, 5 seeds): nMSE median 0.040 (0.027-0.047) with 41 RFs."""
    res = [_cross_run(s, init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True)
           for s in (0, 1, 2)]  # fmt: skip
    assert np.median([r[0] for r in res]) < 0.047
    for nmse, n_rfs in res:
        assert nmse < 0.08
        assert 30 <= n_rfs <= 55


def test_cross_with_the_library_defaults() -> None:
    """Reference defaults: nMSE 0.10 with 22 RFs."""
    nmse, n_rfs = _cross_run(2)
    assert nmse < 0.13
    assert 15 <= n_rfs <= 30


# ----------------------------------------------------------------------------- code paths


def test_parallel_kernels_equal_serial(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(12)
    X = rng.uniform(-1, 1, (600, 3))
    Y = np.c_[np.sin(3 * X[:, 0]), X[:, 1] * X[:, 2]]
    ser = LWPR(3, 2, init_D=20.0)
    ps = ser.partial_fit(X, Y)
    us = np.array([ser.update(x, y) for x, y in zip(X[:50], Y[:50], strict=True)])
    monkeypatch.setattr(lwpr_model, "PARALLEL_UPDATE_WORK", 0)
    monkeypatch.setattr(lwpr_model, "PARALLEL_UPDATE_ADAPTIVE", False)
    monkeypatch.setattr(lwpr_model, "PARALLEL_BATCH_WORK", 0)
    monkeypatch.setattr(lwpr_model, "PARALLEL_PREDICT_WORK", 0)
    par = LWPR(3, 2, init_D=20.0)
    pp = par.partial_fit(X, Y)
    up = np.array([par.update(x, y) for x, y in zip(X[:50], Y[:50], strict=True)])
    assert np.array_equal(ps, pp, equal_nan=True) and np.array_equal(us, up, equal_nan=True)
    assert ser.state_bytes() == par.state_bytes()
    a = ser.predict(X, return_conf=True, return_max_w=True)
    b = par.predict(X, return_conf=True, return_max_w=True)
    for u, v in zip(a, b, strict=True):
        assert np.array_equal(u, v)


def test_parallel_kernels_use_the_thread_pool_within_the_thread_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The parallel entry points run tasks on worker threads; MOTORLEARN_NUM_THREADS=1 runs
    them all in the calling thread (a single-threaded worker), a bad value is refused."""
    import threading

    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (200, 3))
    Y = np.c_[np.sin(3 * X[:, 0]), X[:, 1]]
    m = LWPR(3, 2, init_D=20.0)
    m.partial_fit(X, Y)
    out = np.empty((3, X.shape[0], 2))
    seen: set[str] = set()
    real = K._run_tasks

    def spy(fn, args):
        def task(*a):
            seen.add(threading.current_thread().name)
            return fn(*a)

        return real(task, args)

    monkeypatch.setattr(K, "_run_tasks", spy)
    monkeypatch.setenv("MOTORLEARN_NUM_THREADS", "2")
    K.predict_kernel_par(m._fbuf, m._ibuf, m._hp, X, 0.001, np.nan, *out, True)
    assert threading.current_thread().name in seen and any(t.startswith("lwpr") for t in seen)
    seen.clear()
    monkeypatch.setenv("MOTORLEARN_NUM_THREADS", "1")
    K.predict_kernel_par(m._fbuf, m._ibuf, m._hp, X, 0.001, np.nan, *out, True)
    assert seen == {threading.current_thread().name}
    monkeypatch.setenv("MOTORLEARN_NUM_THREADS", "zero")
    with pytest.raises(ValueError, match="MOTORLEARN_NUM_THREADS must be an integer >= 1"):
        K.predict_kernel_par(m._fbuf, m._ibuf, m._hp, X, 0.001, np.nan, *out, True)


def test_adaptive_parallel_update_times_both_ways_and_changes_nothing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Above PARALLEL_UPDATE_WORK, update() times serial and parallel calls in each trial and
    keeps the faster; whichever it runs, the model is the same as a serial one."""
    rng = np.random.default_rng(21)
    X = rng.uniform(-1, 1, (300, 3))
    Y = np.c_[np.sin(3 * X[:, 0]), X[:, 1] * X[:, 2]]
    ser = LWPR(3, 2, init_D=20.0)
    us = np.array([ser.update(x, y) for x, y in zip(X, Y, strict=True)])
    monkeypatch.setattr(lwpr_model, "PARALLEL_UPDATE_WORK", 0)
    monkeypatch.setattr(lwpr_model, "UPDATE_TRIAL_EVERY", 50)
    monkeypatch.setattr(lwpr_model, "UPDATE_TRIAL_CALLS", 8)
    ada = LWPR(3, 2, init_D=20.0)
    calls = {"serial": 0, "parallel": 0}
    real = ada._entry

    class Counting:
        @staticmethod
        def update(*a):
            calls["serial"] += 1
            return real.update(*a)

        @staticmethod
        def update_par(*a):
            calls["parallel"] += 1
            return real.update_par(*a)

    ada._entry = Counting
    ua = np.array([ada.update(x, y) for x, y in zip(X, Y, strict=True)])
    assert np.array_equal(us, ua, equal_nan=True)
    assert ser.state_bytes() == ada.state_bytes()
    # 6 trials of 8 + 8 calls; between trials the faster way: both ways ran at least 48 times
    assert calls["serial"] >= 48 and calls["parallel"] >= 48
    assert calls["serial"] + calls["parallel"] >= 300
    # the last trial timed the second half of each block of 8
    assert len(ada._trial_s[0]) == 4 and len(ada._trial_s[1]) == 4
    assert min(ada._trial_s[0]) > 0.0 and min(ada._trial_s[1]) > 0.0


@pytest.mark.parametrize(
    ("n", "n_out", "kw"),
    [(2, 1, dict(diag_only=False, meta=True)), (3, 2, dict(kernel="bisquare")),
     (9, 1, dict(init_D=1.0))],
)  # fmt: skip
def test_one_sample_prediction_is_the_batch_row(n: int, n_out: int, kw: dict) -> None:
    """predict(x) for one native float64 vector (the compiled one-sample path), the batch
    predict, the batch kernel and the parallel one agree to the last bit, also where no RF is
    active (NaN) and at other cutoffs."""
    rng = np.random.default_rng(23)
    X = rng.uniform(-1, 1, (300, n))
    Y = np.column_stack([np.sin(3 * X[:, 0]) + o * X.sum(axis=1) for o in range(n_out)])
    m = LWPR(n, n_out, **{"init_D": 20.0, **kw})
    m.partial_fit(X, Y)
    Xq = np.vstack([rng.uniform(-1.2, 1.2, (60, n)), np.full((1, n), 50.0)])
    for cutoff in (0.001, 0.2, 0.0):
        batch = m.predict(Xq, cutoff=cutoff)
        one = np.array([m.predict(Xq[i], cutoff=cutoff) for i in range(Xq.shape[0])])
        assert np.array_equal(one.reshape(batch.shape), batch, equal_nan=True)
        assert np.isnan(batch[-1]).all() and np.isfinite(batch[:-1]).any()
        out = np.empty((3, Xq.shape[0], n_out))
        for kern in (K.predict_kernel, K.predict_kernel_par):
            kern(m._fbuf, m._ibuf, m._hp, Xq, cutoff, np.nan, out[0], out[1], out[2], False)
            assert np.array_equal(out[0], batch.reshape(out[0].shape), equal_nan=True)
    # the fast path leaves the other forms of input to the checked path: same numbers
    x = Xq[3]
    assert np.array_equal(m.predict(x), m.predict(list(x)))
    assert np.array_equal(m.predict(x), m.predict(x.astype(">f8")))
    assert np.array_equal(m.predict(x), m.predict(np.repeat(x, 2)[::2]))
    assert np.array_equal(m.predict(x, fill_value=float("nan")), m.predict(x))


@pytest.mark.parametrize(
    "opts",
    [
        dict(diag_only=True, update_D=True, w_prune=0.3, w_gen=0.4, collapse_ratio=0.3,
             init_D=60.0),
        dict(diag_only=True, update_D=True, meta=True, rules="reference", w_prune=0.5,
             w_gen=0.5, init_D=25.0),
        dict(diag_only=False, update_D=True, meta=True, w_prune=0.5, w_gen=0.5, init_D=25.0),
        dict(diag_only=True, update_D=False, w_prune=1.0),
    ],
    ids=["diag-prune-collapse", "diag-reference", "full", "diag-fixed"],
)
def test_transposed_copy_of_centres_and_metric_follows_every_change(opts) -> None:
    """The row's transposed copy of c and m_diag (read by the vectorised activation pass)
    equals the fields of every RF after updates that create, adapt, prune, collapse and move
    RFs and after growth, a copy and a save/load round trip; the predictions of a diag_only
    model equal those of the per-RF distance pass."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (1500, 2))
    Y = cross(X)
    m = LWPR(2, 1, **opts)
    for i in range(len(X)):
        m.update(X[i], np.array([Y[i]]))
    assert m.n_rfs[0] > lwpr_model.INITIAL_CAPACITY  # (grown at least once)
    if opts["w_prune"] < 1.0:
        assert m.n_pruned[0] > 0  # (RFs were moved into freed slots)

    def check(model):
        n = 2
        for o in range(model._n_out):
            cap = int(model._ibuf[o, K.I_CAP])
            k = int(model._ibuf[o, K.I_NRFS])
            row = model._fbuf[o]
            mb = int(mirror_base(n, cap))
            c = field_view(row, K.F_C, n, cap)[:k]
            g = field_view(row, K.F_MG, n, cap)[:k]
            mirror = row[mb:].reshape(2 * n, cap)[:, :k]
            np.testing.assert_array_equal(mirror[:n], c.T)
            np.testing.assert_array_equal(mirror[n:], g.T)

    check(m)
    import copy
    check(copy.deepcopy(m))
    if opts["diag_only"]:
        # the vectorised pass gives rf_distance's q, bit for bit
        n, cap = 2, int(m._ibuf[0, K.I_CAP])
        k = int(m._ibuf[0, K.I_NRFS])
        row = m._fbuf[0]
        fb, fs = field_bases(n, cap), field_strides(n)
        for xn in rng.uniform(-1.2, 1.2, (20, 2)):
            q = np.empty(k)
            K._diag_distances(row, k, xn, n, q, cap, int(mirror_base(n, cap)))
            ref = np.array([K.rf_distance(row, fb, fs, j, xn, n, True) for j in range(k)])
            np.testing.assert_array_equal(q, ref)


def test_without_forgetting_the_default_rules_still_adapt() -> None:
    """λ = 1 (no forgetting): the reference's "enough data" test n·(1 - λ) > 0.1 never passes,
    so its RFs keep init_D for ever; this library's threshold, capped at λ = 0.99999, lets
    them adapt D after ~10⁴ samples of an RF. Below that λ the two rule sets' thresholds are
    the same."""
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (60000, 2))
    Y = np.sin(3 * X[:, 0]) * X[:, 1] + 0.5 * X[:, 0] ** 2
    opts = dict(init_D=4.0, w_gen=0.2, init_lambda=1.0, final_lambda=1.0, update_D=True)
    ours = LWPR(2, 1, **opts)
    ref = LWPR(2, 1, rules="reference", **opts)
    ours.partial_fit(X, Y)
    ref.partial_fit(X, Y)
    d_ref = ref.rfs(0).D
    assert np.all(d_ref == d_ref[0]) and np.allclose(d_ref[0], 4.0 * np.eye(2))
    assert not np.allclose(ours.rfs(0).D, 4.0 * np.eye(2))  # metrics adapted


def test_one_sample_methods_take_only_native_float64_vectors() -> None:
    """ModelBuffers.update1 / predict1 read the vectors' memory directly when they are native
    float64 numpy vectors of the right lengths (numpy's array layout checked at import) and
    do nothing (NOT_VECTORS) for anything else; the model's checked path then converts."""
    assert K._check_array_head()
    m = LWPR(2, 2, init_D=20.0)
    b = m.buffers
    x, y, out = np.array([0.1, 0.2]), np.array([1.0, 2.0]), np.empty(2)
    ro = out.copy()
    ro.flags.writeable = False
    before = m.state_bytes()
    for args in ((list(x), y, out), (x.astype(">f8"), y, out), (x[:1], y, out),
                 (np.repeat(x, 2)[::2], y, out), (x, y.astype(np.float32), out), (x, y, ro),
                 (x.reshape(1, 2), y, out)):  # fmt: skip
        assert b.update1(*args) == K.NOT_VECTORS
        if args[0] is not x or args[2] is not out:
            assert b.predict1(args[0], 0.001, args[2]) == K.NOT_VECTORS
    assert m.state_bytes() == before
    for t in range(40):  # (until the RF at x is trustworthy)
        assert b.update1(x + 0.01 * np.sin(t), y, out) == K.OK
    assert m.n_data == 40
    assert b.predict1(np.array([np.nan, 0.0]), 0.001, out) == 0
    assert b.predict1(x, 0.001, out) == 1 and np.isfinite(out).all()
    assert np.array_equal(out, m.predict(list(x)))
