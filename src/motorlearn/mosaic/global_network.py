"""A global network: one multilayer perceptron over the same 8 inputs, trained by FEL.

The case of interference without local models (the paper's introduction): every weight takes
part in every prediction, so what is learned for one context is overwritten by the next.

Learner: a two-hidden-layer perceptron trained by minibatch Adam (Kingma & Ba 2015) on the
squared error with an L2 penalty, the algorithm of scikit-learn's ``MLPRegressor.partial_fit``
(same loss, initialisation and Adam constants), compiled with numba: ``partial_fit`` costs
~1.5 ms per call in Python overhead, which at one update every 8 control steps would make the
network 10× slower than the rest of the loop. Inputs and torques are normalised, (v − mid) /
half-range, by the ranges given (Table 2's by default; `motorlearn compare` passes LWPR's). Samples arrive one per control step and are strongly correlated, so
they go into a FIFO buffer of the last ``buffer_size`` samples; every ``update_every`` learning
steps one minibatch of ``batch_size`` samples drawn from that buffer makes one Adam step. The
short buffer decorrelates the minibatch within a movement but holds no earlier context: a
replay of all past data would be rehearsal, which is exactly what retention without
rehearsal excludes. The per-step prediction is a compiled forward pass over the network's
current weights. :meth:`GlobalNetworkInverseModel.to_sklearn` returns an equivalent fitted
``MLPRegressor`` (a test checks that both predict the same).

Compiled. Every step runs in two numba kernels, :func:`network_feedforward` and
:func:`network_learn`, over arrays the class owns; the Python methods call the same kernels and
the control loop calls them directly (:meth:`GlobalNetworkInverseModel.compiled_learner`). The
minibatch indices are drawn by the model's NumPy generator, one ``integers(0, n, batch_size)``
call per Adam step as ever, but ahead of time: ``DRAWS_AHEAD`` steps at a time, with the buffer
fill each future step will have (it depends only on the number of updates). When the queue is
empty the learn kernel returns ``LEARN_GROW`` with nothing changed, and the loop's ``grow()``
refills it.
"""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
from numba import njit, types

from motorlearn.learning.compiled import LEARN_GROW, LEARN_OK, CompiledLearner, step_row
from motorlearn.learning.interface import InverseModelBase, Step

TABLE2_INPUT_RANGES = np.array(
    [[-0.25, 0.25], [0.0, 0.6], [-2.0, 2.0], [-2.0, 2.0], [-3.0, 3.0], [-3.0, 3.0],
     [-10.0, 10.0], [-10.0, 10.0]]
)  # fmt: skip
"""Table 2: x, y [m], ẋ, ẏ [m/s], ẍ, ÿ [m/s²], F_x, F_y [N]."""
TABLE2_OUTPUT_RANGES = np.array([[-10.0, 10.0], [-10.0, 10.0]])
"""Table 2: τ_shoulder, τ_elbow [N·m]."""


@njit(cache=True)
def mlp2_forward(z, w1, b1, w2, b2, w3, b3, activation, out):
    """Two-hidden-layer perceptron: out = W3ᵀ g(W2ᵀ g(W1ᵀ z + b1) + b2) + b3, g = tanh (0) or
    ReLU (1), scikit-learn's weight layout (n_in, n_out)."""
    h1 = np.empty(w1.shape[1])
    for j in range(w1.shape[1]):
        s = b1[j]
        for i in range(w1.shape[0]):
            s += z[i] * w1[i, j]
        h1[j] = math.tanh(s) if activation == 0 else max(s, 0.0)
    h2 = np.empty(w2.shape[1])
    for j in range(w2.shape[1]):
        s = b2[j]
        for i in range(w2.shape[0]):
            s += h1[i] * w2[i, j]
        h2[j] = math.tanh(s) if activation == 0 else max(s, 0.0)
    for j in range(w3.shape[1]):
        s = b3[j]
        for i in range(w3.shape[0]):
            s += h2[i] * w3[i, j]
        out[j] = s


@njit(cache=True)
def _act(s, activation):
    return math.tanh(s) if activation == 0 else max(s, 0.0)


@njit(cache=True)
def _dact(a, activation):
    """Derivative of the activation expressed through its output a."""
    return 1.0 - a * a if activation == 0 else (1.0 if a > 0.0 else 0.0)


@njit(cache=True)
def _adam(p, g, m1, m2, lr_t):
    for i in range(p.shape[0]):
        m1[i] = 0.9 * m1[i] + 0.1 * g[i]
        m2[i] = 0.999 * m2[i] + 0.001 * g[i] * g[i]
        p[i] -= lr_t * m1[i] / (math.sqrt(m2[i]) + 1e-8)


@njit(cache=True)
def mlp2_adam_step(z, y, w1, b1, w2, b2, w3, b3, m, v, t, lr, alpha, activation):
    """One Adam step on the minibatch (z (B, 8), y (B, 2)), scikit-learn's ``MLPRegressor``
    update: output deltas ŷ − y, gradients (aᵀδ + α W) / B (L2 on the weights only).
    Parameters are updated in place; ``m`` and ``v`` (P,) hold the first and second Adam
    moments of all P parameters in the order W1, b1, W2, b2, W3, b3 (row-major); t is the
    1-based step count. β1 = 0.9, β2 = 0.999, ε = 1e-8 (Kingma & Ba 2015)."""
    nb = z.shape[0]
    n_in, h1n = w1.shape
    h2n = w2.shape[1]
    no = w3.shape[1]
    a1 = np.empty((nb, h1n))
    a2 = np.empty((nb, h2n))
    d3 = np.empty((nb, no))
    for n in range(nb):
        for j in range(h1n):
            s = b1[j]
            for i in range(n_in):
                s += z[n, i] * w1[i, j]
            a1[n, j] = math.tanh(s) if activation == 0 else max(s, 0.0)
        for j in range(h2n):
            s = b2[j]
            for i in range(h1n):
                s += a1[n, i] * w2[i, j]
            a2[n, j] = math.tanh(s) if activation == 0 else max(s, 0.0)
        for j in range(no):
            s = b3[j]
            for i in range(h2n):
                s += a2[n, i] * w3[i, j]
            d3[n, j] = s - y[n, j]
    d2 = np.zeros((nb, h2n))
    d1 = np.zeros((nb, h1n))
    for n in range(nb):
        for i in range(h2n):
            s = 0.0
            for j in range(no):
                s += d3[n, j] * w3[i, j]
            a = a2[n, i]
            d2[n, i] = s * ((1.0 - a * a) if activation == 0 else (1.0 if a > 0.0 else 0.0))
        for i in range(h1n):
            s = 0.0
            for j in range(h2n):
                s += d2[n, j] * w2[i, j]
            a = a1[n, i]
            d1[n, i] = s * ((1.0 - a * a) if activation == 0 else (1.0 if a > 0.0 else 0.0))
    g_w1 = (np.ascontiguousarray(z.T) @ d1 + alpha * w1) / nb
    g_b1 = d1.sum(axis=0) / nb
    g_w2 = (np.ascontiguousarray(a1.T) @ d2 + alpha * w2) / nb
    g_b2 = d2.sum(axis=0) / nb
    g_w3 = (np.ascontiguousarray(a2.T) @ d3 + alpha * w3) / nb
    g_b3 = d3.sum(axis=0) / nb
    lr_t = lr * math.sqrt(1.0 - 0.999**t) / (1.0 - 0.9**t)
    o = 0
    k = w1.size
    _adam(w1.reshape(k), g_w1.reshape(k), m[o:o + k], v[o:o + k], lr_t)
    o += k
    k = b1.size
    _adam(b1, g_b1, m[o:o + k], v[o:o + k], lr_t)
    o += k
    k = w2.size
    _adam(w2.reshape(k), g_w2.reshape(k), m[o:o + k], v[o:o + k], lr_t)
    o += k
    k = b2.size
    _adam(b2, g_b2, m[o:o + k], v[o:o + k], lr_t)
    o += k
    k = w3.size
    _adam(w3.reshape(k), g_w3.reshape(k), m[o:o + k], v[o:o + k], lr_t)
    o += k
    k = b3.size
    _adam(b3, g_b3, m[o:o + k], v[o:o + k], lr_t)


# --------------------------------------------------------------------------- compiled learner
DRAWS_AHEAD = 64
"""Adam steps whose minibatch indices are drawn at a time."""
# integer state: the FIFO's fill and head, learning steps since the last Adam step, Adam steps
# so far, the activation, buffer_size, update_every, batch_size, the next queue row, its rows
(G_N_BUF, G_HEAD, G_SINCE, G_N_UPDATES, G_ACT, G_BUFFER_SIZE, G_UPDATE_EVERY, G_BATCH,
 G_QUEUE_POS, G_QUEUE_LEN) = range(10)
N_G = 10
_f8_1 = types.float64[::1]
_f8_2 = types.float64[:, ::1]
# w1, b1, w2, b2, w3, b3, Adam m, v, FIFO z (buffer_size, 8), y (buffer_size, 2), index queue
# (DRAWS_AHEAD, batch_size), minibatch scratch z (batch_size, 8), y (batch_size, 2), input
# mid, half-range, output mid, half-range, scratch z (8,), y (2,), (learning_rate, l2), ints
NETWORK_STATE = types.Tuple((_f8_2, _f8_1, _f8_2, _f8_1, _f8_2, _f8_1, _f8_1, _f8_1, _f8_2, _f8_2,
                             types.int64[:, ::1], _f8_2, _f8_2, _f8_1, _f8_1, _f8_1, _f8_1, _f8_1,
                             _f8_1, _f8_1, types.int64[::1]))  # fmt: skip


@njit(types.none(NETWORK_STATE, _f8_1, _f8_1, _f8_1), cache=True)
def network_feedforward(state, step, out, diag):
    """τ̂_FF(t) [N·m] for a Step in the compiled layout: the network on the normalised input
    (0 before the first Adam step: the untrained network contributes no torque)."""
    (w1, b1, w2, b2, w3, b3, _m, _v, _zbuf, _ybuf, _queue, _zb, _yb, in_mid, in_half, out_mid,
     out_half, z, y, _fpar, ipar) = state
    for i in range(8):
        z[i] = (step[i] - in_mid[i]) / in_half[i]
    if ipar[G_N_UPDATES] == 0:
        y[0] = 0.0
        y[1] = 0.0
    else:
        mlp2_forward(z, w1, b1, w2, b2, w3, b3, ipar[G_ACT], y)
    for j in range(2):
        out[j] = y[j] * out_half[j] + out_mid[j]


@njit(cache=True)
def network_needs_draws(ipar):
    """True when the next learning step makes an Adam step and the index queue is empty."""
    n_buf = min(ipar[G_N_BUF] + 1, ipar[G_BUFFER_SIZE])
    due = ipar[G_SINCE] + 1 >= ipar[G_UPDATE_EVERY] and n_buf >= ipar[G_BATCH]
    return due and ipar[G_QUEUE_POS] >= ipar[G_QUEUE_LEN]


@njit(types.int64(NETWORK_STATE, _f8_1, _f8_1), cache=True)
def network_learn(state, step, target):
    """Buffer (x(t-1), τ̂_FF(t-1) + τ_FB(t)) normalised; every ``update_every`` calls one Adam
    step on the minibatch of the next queued indices. LEARN_GROW (nothing changed) when the
    queue must be refilled first."""
    (w1, b1, w2, b2, w3, b3, m, v, zbuf, ybuf, queue, zb, yb, in_mid, in_half, out_mid,
     out_half, _z, _y, fpar, ipar) = state
    if network_needs_draws(ipar):
        return LEARN_GROW
    i = ipar[G_HEAD]
    for k in range(8):
        zbuf[i, k] = (step[k] - in_mid[k]) / in_half[k]
    for k in range(2):
        ybuf[i, k] = (target[k] - out_mid[k]) / out_half[k]
    ipar[G_HEAD] = (i + 1) % ipar[G_BUFFER_SIZE]
    ipar[G_N_BUF] = min(ipar[G_N_BUF] + 1, ipar[G_BUFFER_SIZE])
    ipar[G_SINCE] += 1
    if ipar[G_SINCE] >= ipar[G_UPDATE_EVERY] and ipar[G_N_BUF] >= ipar[G_BATCH]:
        ipar[G_SINCE] = 0
        row = queue[ipar[G_QUEUE_POS]]
        ipar[G_QUEUE_POS] += 1
        for r in range(row.shape[0]):
            zb[r, :] = zbuf[row[r], :]
            yb[r, :] = ybuf[row[r], :]
        ipar[G_N_UPDATES] += 1
        mlp2_adam_step(zb, yb, w1, b1, w2, b2, w3, b3, m, v, ipar[G_N_UPDATES], fpar[0],
                       fpar[1], ipar[G_ACT])
    return LEARN_OK


class GlobalNetworkInverseModel(InverseModelBase):
    """MLP inverse model (8 → 2) trained by feedback-error learning (eq. 2.5).

    Parameters
    ----------
    hidden:
        two hidden-layer widths.
    activation:
        "tanh" or "relu".
    learning_rate:
        Adam's initial step size.
    batch_size, buffer_size, update_every:
        minibatch size, FIFO length [samples], learning steps between Adam steps.
    l2:
        scikit-learn's ``alpha`` (L2 penalty).
    seed:
        seeds the weights' initialisation and the minibatch draws.
    input_ranges, output_ranges:
        (8, 2) and (2, 2) normalisation ranges (default Table 2).
    """

    sees_force = True

    def __init__(
        self,
        hidden: tuple[int, int] = (64, 64),
        *,
        activation: str = "tanh",
        learning_rate: float = 1e-3,
        batch_size: int = 32,
        buffer_size: int = 1000,
        update_every: int = 8,
        l2: float = 1e-4,
        seed: int = 0,
        input_ranges: np.ndarray = TABLE2_INPUT_RANGES,
        output_ranges: np.ndarray = TABLE2_OUTPUT_RANGES,
    ) -> None:
        if len(hidden) != 2 or any(int(h) < 1 for h in hidden):
            raise ValueError(f"hidden must be two positive widths, got {hidden!r}")
        if activation not in ("tanh", "relu"):
            raise ValueError(f"activation must be 'tanh' or 'relu', got {activation!r}")
        for name, val in (("batch_size", batch_size), ("buffer_size", buffer_size),
                          ("update_every", update_every)):
            if not (isinstance(val, int) and val >= 1):
                raise ValueError(f"{name} must be a positive integer, got {val!r}")
        if batch_size > buffer_size:
            raise ValueError(f"batch_size={batch_size} exceeds buffer_size={buffer_size}")
        if not (learning_rate > 0 and np.isfinite(learning_rate)):
            raise ValueError(f"learning_rate must be positive, got {learning_rate!r}")
        if not (l2 >= 0 and np.isfinite(l2)):
            raise ValueError(f"l2 must be >= 0, got {l2!r}")
        ir = np.asarray(input_ranges, dtype=np.float64)
        orr = np.asarray(output_ranges, dtype=np.float64)
        if ir.shape != (8, 2) or np.any(ir[:, 1] <= ir[:, 0]):
            raise ValueError(f"input_ranges must be (8, 2) with lo < hi, got {ir!r}")
        if orr.shape != (2, 2) or np.any(orr[:, 1] <= orr[:, 0]):
            raise ValueError(f"output_ranges must be (2, 2) with lo < hi, got {orr!r}")
        self.hidden = (int(hidden[0]), int(hidden[1]))
        self.activation = activation
        self.learning_rate = float(learning_rate)
        self.l2 = float(l2)
        self.batch_size = batch_size
        self.buffer_size = buffer_size
        self.update_every = update_every
        self._in_mid = ir.mean(axis=1)
        self._in_half = 0.5 * (ir[:, 1] - ir[:, 0])
        self._out_mid = orr.mean(axis=1)
        self._out_half = 0.5 * (orr[:, 1] - orr[:, 0])
        self._rng = np.random.default_rng(seed)
        # Glorot-uniform initialisation, as scikit-learn's MLP (bound √(6 / (fan_in + fan_out)))
        sizes = (8, *self.hidden, 2)
        self.weights: list[np.ndarray] = []
        for fan_in, fan_out in itertools.pairwise(sizes):
            bound = math.sqrt(6.0 / (fan_in + fan_out))
            self.weights.append(self._rng.uniform(-bound, bound, (fan_in, fan_out)))
            self.weights.append(self._rng.uniform(-bound, bound, fan_out))
        n_par = sum(w.size for w in self.weights)
        self._m = np.zeros(n_par)
        self._v = np.zeros(n_par)
        self._zbuf = np.zeros((buffer_size, 8))
        self._ybuf = np.zeros((buffer_size, 2))
        self._queue = np.zeros((DRAWS_AHEAD, batch_size), dtype=np.int64)
        self._zb = np.zeros((batch_size, 8))
        self._yb = np.zeros((batch_size, 2))
        self._fpar = np.array([self.learning_rate, self.l2])
        self._ipar = np.zeros(N_G, dtype=np.int64)
        self._ipar[G_ACT] = 0 if activation == "tanh" else 1
        self._ipar[G_BUFFER_SIZE] = buffer_size
        self._ipar[G_UPDATE_EVERY] = update_every
        self._ipar[G_BATCH] = batch_size
        self._z = np.zeros(8)
        self._out = np.zeros(2)
        self._row = np.zeros(15)
        self._ff = np.zeros(2)
        self._act_id = int(self._ipar[G_ACT])

    @property
    def n_updates(self) -> int:
        """Adam steps so far."""
        return int(self._ipar[G_N_UPDATES])

    @n_updates.setter
    def n_updates(self, value: int) -> None:
        self._ipar[G_N_UPDATES] = int(value)

    def predict_normalised(self, z: np.ndarray) -> np.ndarray:
        """Network output for a normalised input (8,) (zeros before the first update: the
        untrained network contributes no torque, like an empty LWPR)."""
        if self.n_updates == 0:
            return np.zeros(2)
        w1, b1, w2, b2, w3, b3 = self.weights
        mlp2_forward(z, w1, b1, w2, b2, w3, b3, self._act_id, self._out)
        return self._out.copy()

    def kernel_state(self) -> tuple:
        """The arrays of :func:`network_feedforward` and :func:`network_learn` (the layout
        beside them); this model's own, updated in place."""
        return (*self.weights, self._m, self._v, self._zbuf, self._ybuf, self._queue, self._zb,
                self._yb, self._in_mid, self._in_half, self._out_mid, self._out_half, self._z,
                self._out, self._fpar, self._ipar)

    def compiled_learner(self) -> CompiledLearner:
        """This model's kernels for the control loop's compiled path
        (:mod:`motorlearn.learning.compiled`); ``grow`` refills the index queue."""

        def grow() -> tuple:
            self._draw_indices()
            return self.kernel_state()

        return CompiledLearner(network_feedforward, network_learn, self.kernel_state(), grow)

    def _draw_indices(self) -> None:
        """The minibatch indices of the next DRAWS_AHEAD Adam steps, each drawn as
        ``integers(0, n, batch_size)`` with the FIFO fill n that step will have."""
        ip = self._ipar
        n_buf, since = int(ip[G_N_BUF]), int(ip[G_SINCE])
        for r in range(DRAWS_AHEAD):
            while True:
                n_buf = min(n_buf + 1, self.buffer_size)
                since += 1
                if since >= self.update_every and n_buf >= self.batch_size:
                    since = 0
                    break
            self._queue[r] = self._rng.integers(0, n_buf, self.batch_size)
        ip[G_QUEUE_POS] = 0
        ip[G_QUEUE_LEN] = DRAWS_AHEAD

    def feedforward(self, step: Step) -> np.ndarray:
        """τ̂_FF(t) [N·m]."""
        network_feedforward(self.kernel_state(), step_row(step, self._row), self._ff, _NO_DIAG)
        return self._ff.copy()

    def learn(self, step: Step, target: np.ndarray) -> None:
        """Buffer (x(t-1), τ̂_FF(t-1) + τ_FB(t)); one Adam step every ``update_every`` calls
        on a minibatch drawn from the buffer."""
        if network_needs_draws(self._ipar):
            self._draw_indices()
        network_learn(self.kernel_state(), step_row(step, self._row),
                      np.ascontiguousarray(target, dtype=np.float64))

    def fit_minibatch(self, z: np.ndarray, y: np.ndarray) -> None:
        """One Adam step on normalised arrays z (B, 8), y (B, 2) (for tests and offline use)."""
        self.n_updates += 1
        w1, b1, w2, b2, w3, b3 = self.weights
        mlp2_adam_step(np.ascontiguousarray(z, dtype=np.float64),
                       np.ascontiguousarray(y, dtype=np.float64), w1, b1, w2, b2, w3, b3,
                       self._m, self._v, self.n_updates, self.learning_rate, self.l2,
                       self._act_id)

    def to_sklearn(self) -> object:
        """An ``MLPRegressor`` holding the same weights (normalised inputs and outputs)."""
        from sklearn.neural_network import MLPRegressor

        net = MLPRegressor(hidden_layer_sizes=self.hidden, activation=self.activation,
                           alpha=self.l2, learning_rate_init=self.learning_rate, max_iter=1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            net.partial_fit(np.zeros((2, 8)), np.zeros((2, 2)))
        net.coefs_ = [w.copy() for w in self.weights[0::2]]
        net.intercepts_ = [b.copy() for b in self.weights[1::2]]
        return net

    def size(self) -> int:
        """Number of weights and biases."""
        return int(sum(w.size for w in self.weights))

    def config(self) -> dict[str, object]:
        """JSON-serialisable description."""
        return {
            "architecture": type(self).__name__, "hidden": list(self.hidden),
            "activation": self.activation, "learning_rate": self.learning_rate,
            "l2": self.l2, "batch_size": self.batch_size, "buffer_size": self.buffer_size,
            "update_every": self.update_every, "n_parameters": self.size(),
        }  # fmt: skip


_NO_DIAG = np.zeros(0)
