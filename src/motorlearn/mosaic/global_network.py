"""A global network: one multilayer perceptron over the same 8 inputs, trained by FEL.

The case of interference without local models (the paper's introduction): every weight takes
part in every prediction, so what is learned for one context is overwritten by the next.

Learner: a two-hidden-layer perceptron trained by minibatch Adam (Kingma & Ba 2015) on the
squared error with an L2 penalty, the algorithm of scikit-learn's ``MLPRegressor.partial_fit``
(same loss, initialisation and Adam constants), compiled (``_global_network.pyx``): ``partial_fit`` costs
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

Compiled. Every step runs in the learner's two functions of the C contract
(``motorlearn/learning/contract.h``), over arrays the class owns; the Python methods call the
same functions and the control loop calls them through their addresses
(:meth:`GlobalNetworkInverseModel.compiled_learner`). The minibatch gradients' matrix products
go through BLAS (SciPy's, as ``scipy.linalg.cython_blas`` exports it). The
minibatch indices are drawn by the model's NumPy generator, one ``integers(0, n, batch_size)``
call per Adam step as ever, but ahead of time: ``DRAWS_AHEAD`` steps at a time, with the buffer
fill each future step will have (it depends only on the number of updates). When the queue is
empty the learn function returns ``LEARN_GROW`` with nothing changed, and the loop's ``grow()``
refills it.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from motorlearn.constraints import Param, Widths
from motorlearn.learning.compiled import CompiledLearner, cached_kernels, finite_step_row, step_row
from motorlearn.learning.interface import InverseModelBase, Step
from motorlearn.mosaic._global_network import (  # G_*: the integer state's layout
    G_ACT,
    G_BATCH,
    G_BUFFER_SIZE,
    G_N_BUF,
    G_N_UPDATES,
    G_QUEUE_LEN,
    G_QUEUE_POS,
    G_SINCE,
    G_UPDATE_EVERY,
    N_G,
    NetworkKernels,
    mlp2_adam_step,
    mlp2_forward,
)

__all__ = ["DRAWS_AHEAD", "TABLE2_INPUT_RANGES", "TABLE2_OUTPUT_RANGES",
           "GlobalNetworkInverseModel", "mlp2_adam_step", "mlp2_forward"]

TABLE2_INPUT_RANGES = np.array(
    [[-0.25, 0.25], [0.0, 0.6], [-2.0, 2.0], [-2.0, 2.0], [-3.0, 3.0], [-3.0, 3.0],
     [-10.0, 10.0], [-10.0, 10.0]]
)  # fmt: skip
"""Table 2: x, y [m], ẋ, ẏ [m/s], ẍ, ÿ [m/s²], F_x, F_y [N]."""
TABLE2_OUTPUT_RANGES = np.array([[-10.0, 10.0], [-10.0, 10.0]])
"""Table 2: τ_shoulder, τ_elbow [N·m]."""


# --------------------------------------------------------------------------- compiled learner
DRAWS_AHEAD = 64
"""Adam steps whose minibatch indices are drawn at a time."""
# integer state (G_*, ``_global_network.pyx``'s layout): the FIFO's fill and head, learning
# steps since the last Adam step, Adam steps so far, the activation, buffer_size, update_every,
# batch_size, the next queue row, its rows
# the arrays of the learner's state (:meth:`GlobalNetworkInverseModel.kernel_state`): w1, b1, w2,
# b2, w3, b3, Adam m, v, FIFO z (buffer_size, 8), y (buffer_size, 2), index queue
# (DRAWS_AHEAD, batch_size) int64, minibatch scratch z (batch_size, 8), y (batch_size, 2), input
# mid, half-range, output mid, half-range, scratch z (8,), y (2,), (learning_rate, l2), ints
# (int64, the G_* layout above, which _global_network.pyx repeats)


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
    name = "global_network"
    label = "global network (MLP)"
    short = "global network"
    step_cost_s = 40e-6
    parameters = (
        Param("hidden", constraint=Widths(), doc="the two hidden-layer widths"),
        Param("activation", doc='"tanh" or "relu"'),
        Param("learning_rate", doc="Adam's initial step size"),
        Param("batch_size", unit="samples", doc="minibatch size"),
        Param("buffer_size", unit="samples", doc="FIFO length"),
        Param("update_every", unit="learning steps", doc="learning steps between Adam steps"),
        Param("l2", doc="L2 penalty (scikit-learn's alpha)"),
    )

    @classmethod
    def from_protocol(cls, protocol: Any, params: Mapping[str, Any], seed: int) -> Any:
        """The network on LWPR's normalisation ranges (the protocol's ``[normalisation]``)."""
        nrm = protocol.normalisation
        p = dict(params)
        if "hidden" in p:
            p["hidden"] = tuple(p["hidden"])
        return cls(seed=seed, input_ranges=nrm.input_ranges(),
                   output_ranges=nrm.output_ranges(), **p)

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
        self._kernels_cache: NetworkKernels | None = None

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
        self._kernels().forward(np.ascontiguousarray(z, dtype=np.float64), self._out)
        return self._out.copy()

    def kernel_state(self) -> tuple:
        """The arrays of the compiled learner's state (the layout beside ``N_G``); this model's
        own, updated in place."""
        return (*self.weights, self._m, self._v, self._zbuf, self._ybuf, self._queue, self._zb,
                self._yb, self._in_mid, self._in_half, self._out_mid, self._out_half, self._z,
                self._out, self._fpar, self._ipar)

    def _kernels(self) -> NetworkKernels:
        """The compiled functions' state over :meth:`kernel_state` (rebuilt if an array was
        replaced)."""
        return cached_kernels(self, NetworkKernels)

    def compiled_learner(self) -> CompiledLearner:
        """This model's two functions of the C contract (:mod:`motorlearn.learning.compiled`),
        the ones :meth:`feedforward` and :meth:`learn` call; ``grow`` refills the index
        queue."""

        def grow() -> CompiledLearner:
            self._draw_indices()
            return self.compiled_learner()

        return self._kernels().handle(grow)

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
        self._kernels().feedforward(finite_step_row(step, self._row), self._ff)
        return self._ff.copy()

    def learn(self, step: Step, target: np.ndarray) -> None:
        """Buffer (x(t-1), τ̂_FF(t-1) + τ_FB(t)); one Adam step every ``update_every`` calls
        on a minibatch drawn from the buffer."""
        finite_step_row(step, self._row)
        k = self._kernels()
        if k.needs_draws():
            self._draw_indices()
        k.learn(step_row(step, self._row), np.ascontiguousarray(target, dtype=np.float64))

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

    def __getstate__(self) -> dict[str, object]:
        """Copied and pickled without the compiled functions' state, which points into this
        model's arrays (a copy builds its own on first use)."""
        state = self.__dict__.copy()
        state["_kernels_cache"] = None
        return state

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

