"""LWPR: locally weighted projection regression (Vijayakumar, D'Souza & Schaal 2005).

A thin Python shell over the compiled kernels in :mod:`motorlearn.lwpr._kernels`; the
whole state lives in three flat buffers (see :mod:`motorlearn.lwpr._layout`).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _kernels as K
from . import io as lio
from . import reference_files as rfio
from ._layout import (
    F_ALPHA,
    F_BETA,
    F_BETA0,
    F_C,
    F_D,
    F_M,
    F_MG,
    F_MX,
    F_ND,
    F_P,
    F_TRUST,
    F_U,
    FIELD_KINDS,
    HP_ADD_THRESHOLD,
    HP_COLLAPSE_RATIO,
    HP_DIAG_ONLY,
    HP_FINAL_LAMBDA,
    HP_FORGET_BY_ACTIVATION,
    HP_INIT_LAMBDA,
    HP_INIT_S2,
    HP_KERNEL,
    HP_META,
    HP_META_RATE,
    HP_N_IN,
    HP_N_OUT,
    HP_PENALTY,
    HP_ROBUST,
    HP_RULES,
    HP_TAU_LAMBDA,
    HP_UPDATE_CUTOFF,
    HP_UPDATE_D,
    HP_W_GEN,
    HP_W_PRUNE,
    I_CAP,
    I_HEADER,
    I_NDATA,
    I_NPRUNED,
    I_NRFS,
    N_FIELDS,
    PACKED_DIAG_FIELDS,
    RULES_NAMES,
    field_view,
    hp_size,
    hp_slices,
    row_length,
)
from .parameters import (
    DEFAULTS,
    KERNEL_NAMES,
    PARAMETERS,
    check_bool,
    check_init_alpha,
    check_init_D,
    check_int,
    check_kernel,
    check_parameter,
    check_positive_vector,
    check_real,
    check_rules,
    check_X,
    check_x,
    check_Y,
    check_y,
)

INITIAL_CAPACITY = 16
_FLOAT64 = np.dtype(np.float64)  # the native-order float64 dtype (a singleton)
_UNIT_STRIDE = (_FLOAT64.itemsize,)
_empty = np.empty
_NAN = np.nan  # predict()'s default fill_value (its fast path tests for this object)
# Use one thread per output when the work of a call exceeds these (RFs × n_in² of output 0,
# times the batch length for partial_fit). partial_fit forks once per batch, each thread
# streaming the whole batch through one output's sub-model. update() handles one sample: a
# fork/join per sample pays on an idle machine (8-D, 2 × ~2,500 RFs; measured by
# benchmarks/lwpr_bench.py) but costs milliseconds on a loaded one (a descheduled thread holds up the join). So above
# PARALLEL_UPDATE_WORK update() measures: every UPDATE_TRIAL_EVERY calls it makes
# UPDATE_TRIAL_CALLS calls each way, times the second half of each, and until the next
# trial runs in parallel only if that median is below UPDATE_PARALLEL_GAIN times the serial
# one (the parallel time varies more with the machine's load; both give bit-identical
# results). PARALLEL_UPDATE_ADAPTIVE = False: always parallel there.
PARALLEL_UPDATE_WORK = 100_000
PARALLEL_UPDATE_ADAPTIVE = True
UPDATE_TRIAL_EVERY = 2048
UPDATE_TRIAL_CALLS = 48
UPDATE_PARALLEL_GAIN = 0.85
PARALLEL_BATCH_WORK = 2_000_000
# batch prediction in parallel blocks of rows above this many (rows × RFs × n_in)
PARALLEL_PREDICT_WORK = 2_000_000


@dataclass(frozen=True)
class ReceptiveFields:
    """Read-only views of the RFs of one sub-model (one output).

    Centres and distance metrics are in the model's normalised input space
    (x / norm_in). The arrays are read-only (flags.writeable is False) views into the
    model's buffers at the time of the call (D, M, alpha of a diag_only model are
    read-only dense copies, since their diagonal is stored packed); take a fresh
    ``model.rfs(o)`` after updating.
    """

    centers: np.ndarray  # (K, n_in) RF centres c
    D: np.ndarray  # (K, n_in, n_in) distance metrics D = MᵀM
    M: np.ndarray  # (K, n_in, n_in) upper-triangular Cholesky factors
    alpha: np.ndarray  # (K, n_in, n_in) learning rates of M
    n_proj: np.ndarray  # (K,) number of PLS projections
    n_data: np.ndarray  # (K,) discounted number of samples seen (first projection)
    beta0: np.ndarray  # (K,) offsets (normalised output units)
    trustworthy: np.ndarray  # (K,) bool


UPDATE_OK = K.OK
"""Return code of an update kernel: the sample was learned."""
UPDATE_NEED_GROW = K.NEED_GROW
"""Return code of an update kernel: some sub-model is at capacity, nothing changed; grow and
update again (other codes: the sample was refused, nothing changed)."""


def _real_parameter(idx: int, name: str, doc: str) -> property:
    """A real hyper-parameter stored in ``_hp[idx]``, checked against its declared constraint."""
    return property(lambda self: float(self._hp[idx]),
                    lambda self, v: self._set_param(idx, name, v),
                    doc=f"{doc}, in {PARAMETERS[name].constraint}.")  # fmt: skip


class LWPR:
    """Locally weighted projection regression with one sub-model per output.

    Parameters (names and defaults of the reference library, lwpr 1.2.x)
    ----------
    n_in, n_out:
        input and output dimensions.
    init_D:
        initial distance metric of new RFs in normalised input units [1/unit²]: scalar
        (s·I), (n_in,) diagonal or (n_in, n_in) symmetric positive definite. Settable
        between updates (affects RFs created afterwards).
    init_alpha:
        initial learning rate of the distance metric: scalar or (n_in, n_in) > 0.
    w_gen:
        a new RF is created when no RF is activated more than w_gen, in [0, 1].
    w_prune:
        if two RFs are both activated above w_prune the wider one (smaller trace D) is
        removed, as the reference's C code does (its documentation and MATLAB version
        remove the narrower one, which cost 2.2x nMSE on the 25-D cross of the rule
        suite, benchmarks/README.md). Default 0.9 (the documentation's; the C code's 1.0
        disables pruning). In (0, 1]; 1.0 switches pruning off.
    diag_only:
        keep D diagonal (activation O(n_in) per RF). Fixed at construction.
    update_D:
        adapt D by the leave-one-out gradient.
    meta, meta_rate:
        meta learning of the learning rates (incremental delta-bar-delta on ln α).
    penalty:
        γ of the smoothness penalty (γ / n_in) Σ D_ij² (≥ 0).
    init_lambda, final_lambda, tau_lambda:
        forgetting schedule λ ← τ λ + λ_final (1 - τ), each in (0, 1].
    init_S2:
        initial value of the PLS variance statistics (> 0).
    add_threshold:
        a projection is added when the residual error ratio falls below it (> 0).
    rules:
        "motorlearn" (default): this library's rules, with the departures from the
        reference listed below. "reference": the rules of the reference library (lwpr
        1.2.6) with its arithmetic in its order, so that a model trained on the same
        sequence with the same hyper-parameters has the same RFs and predictions (checked
        against golden files of the C library); collapse_ratio, robust and
        forget_by_activation are not applied,
        and update() returns the reference's prediction (each RF's after its regression
        step). Fixed at construction.
    robust:
        this library's: residual threshold (in units of the RF's own error scale) beyond
        which a sample's weight in an RF's update is reduced; 0 switches it off.
    collapse_ratio:
        this library's, not the reference's: with update_D, an RF that an update leaves
        with some |M_ii| below collapse_ratio times the same pivot of init_D's Cholesky
        factor (wider than 1/collapse_ratio times an init_D RF along some direction) is
        removed and counted in n_pruned. M_ii -> 0 is absorbing for the leave-one-out
        gradient (it is proportional to M_ii), and such a strip, active above w_gen along
        its length, keeps RFs from being created there (cross task, seed 4: nMSE 0.11 ->
        0.033). In [0, 1); 0 (the default, the reference's behaviour) switches the rule
        off: on the rule suite 0.01 lost 7% nMSE on the 7-DOF inverse dynamics, where an
        RF that learned to ignore an input is what the rule removes.
    forget_by_activation:
        this library's, not the reference's: forget in proportion to the activation. An
        update at activation w discounts the RF's statistics by λ^w instead of λ, and the
        forgetting schedule advances by w (λ_final − λ ← τ^w (λ_final − λ)), so that an RF's
        memory spans about 1/(1−λ) samples of *its own* data whatever their weight. With the
        reference's rule every update discounts by λ, so an RF that data of another context
        reach at w ≈ 0.01 forgets everything it learned within a few hundred updates while
        learning almost nothing new (the idea of directional forgetting in recursive least
        squares: discount only where new information arrives). Default False. Not applied
        under rules="reference".
    update_cutoff:
        an RF is updated by a sample only when its activation exceeds update_cutoff, in
        [0, 1) (the reference fixes it at 0.001). A larger cutoff keeps RFs from being
        retrained, and their forgetting factor from being applied, by data far from their
        centre (data of another context, in sequential learning).
    kernel:
        "gaussian" (w = exp(-q/2)) or "bisquare" (w = (1 - q/4)², q < 4). Fixed.
    norm_in, norm_out:
        scalar or per-dimension normalisation (x / norm_in, y / norm_out) in the units of
        x and y. Fixed at construction. Learned samples must satisfy |x / norm_in| ≤ 1e50
        and |y / norm_out| ≤ 1e50 (larger values would overflow the float64 statistics);
        others raise ValueError and change nothing.

    This library's rules (``rules="motorlearn"``) depart from the reference's where that
    did not lose on the seven-task rule suite (benchmarks/README.md; documented in
    ``motorlearn.lwpr._kernels``): the confidence statistics start with an RF's first
    sample (a young RF does not claim zero error variance), the
    "enough data" thresholds 0.1/(1-λ), 0.5/(1-λ) are capped at λ = 0.99999, the default
    final λ (so that λ = 1, no forgetting, still adapts D and adds projections; below it the
    reference's thresholds), every division is guarded,
    and update() returns the prediction made before the update. Departures that lose on
    the suite (``benchmarks/lwpr_rules_suite.py``) are not made, since they change how RFs
    shrink and multiply in n dimensions: a step limit on steps of either sign (with
    b = ln α set at the halving), pruning the narrower RF, 1 - h bounded below by 1e-4; the
    collapsed-RF rule is an option, off by default (collapse_ratio = 0).
    """

    def __init__(self, n_in: int, n_out: int = 1, *, init_D: Any = DEFAULTS["init_D"],
                 init_alpha: Any = DEFAULTS["init_alpha"], w_gen: float = DEFAULTS["w_gen"],
                 w_prune: float = DEFAULTS["w_prune"], diag_only: bool = DEFAULTS["diag_only"],
                 update_D: bool = DEFAULTS["update_D"], meta: bool = DEFAULTS["meta"],
                 meta_rate: float = DEFAULTS["meta_rate"], penalty: float = DEFAULTS["penalty"],
                 init_lambda: float = DEFAULTS["init_lambda"],
                 final_lambda: float = DEFAULTS["final_lambda"],
                 tau_lambda: float = DEFAULTS["tau_lambda"], init_S2: float = DEFAULTS["init_S2"],
                 add_threshold: float = DEFAULTS["add_threshold"],
                 collapse_ratio: float = DEFAULTS["collapse_ratio"],
                 update_cutoff: float = DEFAULTS["update_cutoff"],
                 forget_by_activation: bool = DEFAULTS["forget_by_activation"],
                 rules: str = DEFAULTS["rules"], robust: float = DEFAULTS["robust"],
                 kernel: str = DEFAULTS["kernel"], norm_in: Any = DEFAULTS["norm_in"],
                 norm_out: Any = DEFAULTS["norm_out"]) -> None:  # fmt: skip
        n_in = check_int("n_in", n_in)
        n_out = check_int("n_out", n_out)
        diag = check_parameter("diag_only", diag_only)
        hp = np.zeros(hp_size(n_in, n_out))
        sl = hp_slices(n_in, n_out)
        hp[HP_N_IN] = n_in
        hp[HP_N_OUT] = n_out
        hp[HP_DIAG_ONLY] = float(diag)
        hp[HP_KERNEL] = check_kernel(kernel)
        hp[HP_RULES] = check_rules(rules)
        hp[sl["norm_in"]] = check_positive_vector("norm_in", norm_in, n_in)
        hp[sl["norm_out"]] = check_positive_vector("norm_out", norm_out, n_out)
        self._n_in = n_in
        self._n_out = n_out
        self._hp = hp
        self._sl = sl
        values = {
            "init_D": init_D, "init_alpha": init_alpha, "w_gen": w_gen, "w_prune": w_prune,
            "update_D": update_D, "meta": meta, "meta_rate": meta_rate, "penalty": penalty,
            "init_lambda": init_lambda, "final_lambda": final_lambda,
            "tau_lambda": tau_lambda, "init_S2": init_S2, "add_threshold": add_threshold,
            "collapse_ratio": collapse_ratio, "robust": robust, "update_cutoff": update_cutoff,
            "forget_by_activation": forget_by_activation,
        }  # fmt: skip
        for name, value in values.items():
            setattr(self, name, value)
        self._alloc(INITIAL_CAPACITY)

    # ------------------------------------------------------------------ storage

    def _alloc(self, cap: int) -> None:
        self._fbuf = np.zeros((self._n_out, int(row_length(self._n_in, cap))))
        self._ibuf = np.zeros((self._n_out, I_HEADER + cap), dtype=np.int64)
        self._ibuf[:, I_CAP] = cap
        self._alloc_scratch()
        self._init_runtime()

    def _alloc_scratch(self) -> None:
        """Scratch of the kernels (activations, work vectors): owned here so that an
        update allocates nothing; not part of the state."""
        cap = int(self._ibuf[0, I_CAP])
        # (the fields' transposed copy of c and m_diag, made again after every re-layout)
        K.mirror_rebuild(self._fbuf, self._ibuf, self._n_in)
        self._scr = np.zeros((self._n_out, int(K.scratch_size(self._n_in, cap))))
        self._ybuf = np.zeros(1)
        # the buffers as the C kernels take them, for the one-sample fast paths and the
        # compiled learners (every change of fbuf, ibuf or hp is followed by this call)
        self._bufs = K.ModelBuffers(self._fbuf, self._ibuf, self._hp, self._scr)
        self._update1 = self._bufs.update1
        self._predict1 = self._bufs.predict1

    def _init_runtime(self) -> None:
        """What a model holds besides its state and buffers (not saved, not copied)."""
        self._entry = K.entry_points(self._n_in)  # compiled update kernels for this n_in
        self._x_shape = (self._n_in,)
        self._y_shape = (self._n_out,)
        self._trial_i = 0  # position in the serial / parallel update() trial cycle
        self._trial_s: list[list[float]] = [[], []]  # per-call seconds, serial / parallel
        self._trial_par = False

    @property
    def buffers(self) -> K.ModelBuffers:
        """The model's buffers as the C entry points of ``motorlearn.lwpr._kernels`` take them
        (``_kernels.pxd``: ``lwpr_update``, ``lwpr_predict_one`` on ``LWPRBuffers``), for
        compiled code that drives the model sample by sample. Valid until the model grows
        (:meth:`update` at capacity, :meth:`partial_fit`, loading a state): take it again
        after each."""
        return self._bufs

    def _grow(self) -> None:
        """Double the capacity (amortised O(1) per RF), copying every field."""
        n = self._n_in
        cap = int(self._ibuf[0, I_CAP])
        new = 2 * cap
        fbuf = np.zeros((self._n_out, int(row_length(n, new))))
        for o in range(self._n_out):
            for f in range(N_FIELDS):
                field_view(fbuf[o], f, n, new)[:cap] = field_view(self._fbuf[o], f, n, cap)
        ibuf = np.zeros((self._n_out, I_HEADER + new), dtype=np.int64)
        ibuf[:, : I_HEADER + cap] = self._ibuf
        ibuf[:, I_CAP] = new
        self._fbuf = fbuf
        self._ibuf = ibuf
        self._alloc_scratch()

    def _field(self, o: int, f: int) -> np.ndarray:
        """Read-only view of field f of the RFs of output o: (K,), (K, n) or (K, n, n)."""
        n = self._n_in
        cap = int(self._ibuf[o, I_CAP])
        K = int(self._ibuf[o, I_NRFS])
        v = field_view(self._fbuf[o], f, n, cap)[:K]
        kind = FIELD_KINDS[f]
        if f in PACKED_DIAG_FIELDS and self._hp[HP_DIAG_ONLY] != 0.0:
            # diag_only: α, b, h hold their diagonal packed; M and D are diag(m_diag) and
            # diag(m_diag²) (their own storage is unused): expand to dense copies
            if f in (F_M, F_D):
                v = field_view(self._fbuf[o], F_MG, n, cap)[:K]
                v = v * v if f == F_D else v.copy()
            dense = np.zeros((K, n, n))
            idx = np.arange(n)
            dense[:, idx, idx] = v[:, :n]
            v = dense
        else:
            v = v[:, 0] if kind == 0 else (v if kind == 1 else v.reshape(K, n, n))
        v.flags.writeable = False
        return v

    def _use_parallel(self, work_factor: int, threshold: int) -> bool:
        """One thread per output when the work of a call (RFs of output 0 × n_in² ×
        work_factor) exceeds ``threshold``: the sub-models are independent."""
        if self._n_out < 2:
            return False
        return int(self._ibuf[0, I_NRFS]) * self._n_in * self._n_in * work_factor >= threshold

    # ------------------------------------------------------------------ learning

    def update(self, x: Any, y: Any) -> np.ndarray:
        """Learn one sample; returns the prediction (n_out,) made BEFORE the update.

        x (n_in,), y (n_out,) (a scalar when n_out == 1), in physical units. The
        prediction is NaN for an output where no trustworthy RF was active (> 0.001).
        """
        # fast path while the update runs serially: the kernel takes x and y as they are if
        # they are native float64 vectors of the right lengths (checked in C, else it does
        # nothing) and refuses (changing nothing) a sample that is not finite or a model at
        # capacity: the checked path below then converts, raises or grows, and calls it again
        if self._n_out == 1 or self._bufs.work() < PARALLEL_UPDATE_WORK:
            out = _empty(self._n_out)
            if self._update1(x, y, out) == 0:
                return out
        return self._update_checked(x, y)

    def _update_checked(self, x: Any, y: Any) -> np.ndarray:
        """:meth:`update` for any input: converted and checked, grown when at capacity."""
        # a native float64 C-contiguous vector of the right length is passed to the kernel
        # as it is; anything else goes through the full conversion and checks
        if not (type(x) is np.ndarray and x.dtype is _FLOAT64 and x.shape == self._x_shape
                and x.strides == _UNIT_STRIDE):  # fmt: skip
            x = check_x(x, self._n_in)
        ty = type(y)
        if (ty is float or ty is np.float64) and self._n_out == 1:
            ybuf = self._ybuf  # a scalar target (read by the kernel only during this call)
            ybuf[0] = y
            y = ybuf
        elif not (ty is np.ndarray and y.dtype is _FLOAT64 and y.shape == self._y_shape
                  and y.strides == _UNIT_STRIDE):  # fmt: skip
            y = check_y(y, self._n_out)
        out = np.empty(self._n_out)
        timed = -1
        kern: Any = None  # None: the model's one-sample update (ModelBuffers.update1)
        if self._n_out > 1 and self._use_parallel(1, PARALLEL_UPDATE_WORK):
            kern, timed = self._parallel_update_choice()
        while True:
            if kern is None:
                code = self._update1(x, y, out)
                if code == K.NOT_VECTORS:  # (not expected after the checks above)
                    kern = self._entry.update
                    continue
            elif timed < 0:
                code = kern(self._fbuf, self._ibuf, self._hp, x, y, out, self._scr)
            else:
                t0 = time.perf_counter()
                code = kern(self._fbuf, self._ibuf, self._hp, x, y, out, self._scr)
                self._trial_s[timed].append(time.perf_counter() - t0)
            if code == K.OK:
                return out
            if code == K.NEED_GROW:
                self._grow()
                continue
            if code == K.BAD_X:
                check_x(x, self._n_in)  # raises for non-finite values
                raise ValueError(
                    f"x must satisfy |x / norm_in| <= {K.MAX_ABS:g} (larger values overflow "
                    f"the learning statistics; rescale with norm_in), got {x!r}"
                )
            check_y(y, self._n_out)
            raise ValueError(
                f"y must satisfy |y / norm_out| <= {K.MAX_ABS:g} (larger values overflow "
                f"the learning statistics; rescale with norm_out), got {y!r}"
            )

    def _parallel_update_choice(self) -> tuple[Any, int]:
        """The update kernel for this call (serial or one thread per output) and the slot
        its time is added to (0 serial, 1 parallel; -1 outside a trial): see
        PARALLEL_UPDATE_ADAPTIVE."""
        if not PARALLEL_UPDATE_ADAPTIVE:
            return self._entry.update_par, -1
        i = self._trial_i
        self._trial_i = i + 1 if i + 1 < UPDATE_TRIAL_EVERY else 0
        n = UPDATE_TRIAL_CALLS
        if i >= 2 * n:
            if i == 2 * n:  # the trial is over: decide for the calls up to the next one
                # (medians: a call held up by the scheduler must not decide)
                ser, par = (float(np.median(t)) if t else np.inf for t in self._trial_s)
                self._trial_par = par < UPDATE_PARALLEL_GAIN * ser
            return (self._entry.update_par if self._trial_par else self._entry.update), -1
        if i == 0:
            self._trial_s = [[], []]
        par = i >= n
        # the first half of each block is not timed (threads waking up, caches)
        timed = int(par) if i % n >= n // 2 else -1
        return (self._entry.update_par if par else self._entry.update), timed

    def partial_fit(self, X: Any, Y: Any) -> np.ndarray:
        """Learn the rows of X (N, n_in), Y (N, n_out) (or (N,) when n_out == 1) in order.

        Same result as N calls to :meth:`update` (the loop runs in compiled code);
        returns the pre-update predictions (N, n_out).
        """
        X = check_X(X, self._n_in)
        N = X.shape[0]
        Y = check_Y(Y, self._n_out, N)
        bad = int(K.validate_batch(self._hp, X, Y))
        if bad >= 0:
            name, norm = ("Y", "norm_out") if bad % 2 else ("X", "norm_in")
            raise ValueError(
                f"{name} must satisfy |{name} / {norm}| <= {K.MAX_ABS:g} (larger values "
                f"overflow the learning statistics; rescale with {norm}), row {bad // 2} is "
                f"{(Y if bad % 2 else X)[bad // 2].tolist()!r}"
            )
        out = np.empty((N, self._n_out))
        progress = np.zeros(self._n_out, dtype=np.int64)
        while True:
            work = max(N, 1)
            kern = (self._entry.partial_fit_par if self._use_parallel(work, PARALLEL_BATCH_WORK)
                    else self._entry.partial_fit)  # fmt: skip
            kern(self._fbuf, self._ibuf, self._hp, X, Y, out, progress, self._scr)
            if int(progress.min()) >= N:
                return out
            self._grow()

    # ------------------------------------------------------------------ prediction

    def predict(self, X: Any, *, cutoff: float = 0.001, return_conf: bool = False,
                return_max_w: bool = False, fill_value: float = _NAN) -> Any:  # fmt: skip
        """Predict for one sample (n_in,) → (n_out,) or a batch (N, n_in) → (N, n_out).

        Only trustworthy RFs with activation > cutoff contribute; where there is none the
        prediction is ``fill_value`` (NaN by default) and conf is +inf. With
        ``return_conf`` also the confidence bound (same shape, units of y), with
        ``return_max_w`` the maximum activation per output.
        """
        # fast path for one sample: a float cutoff in [0, 1] and the other options at their
        # defaults go straight to the compiled one-sample kernel, which takes X if it is a
        # native float64 vector of the right length (checked in C, else it does nothing) and
        # refuses non-finite x (the checks below then raise as for any input)
        if (type(cutoff) is float and 0.0 <= cutoff <= 1.0 and return_conf is False
                and return_max_w is False and fill_value is _NAN):  # fmt: skip
            y = _empty(self._n_out)
            if self._predict1(X, cutoff, y) == 1:
                return y
        if not (type(cutoff) is float and 0.0 <= cutoff <= 1.0):
            cutoff = check_real("cutoff", cutoff, low=0.0, high=1.0, low_open=False)
        if type(fill_value) is not float:
            if isinstance(fill_value, bool | np.bool_) or not isinstance(
                fill_value, int | float | np.floating | np.integer
            ):
                raise ValueError(f"fill_value must be a real number, got {fill_value!r}")
            fill_value = float(fill_value)
        want_conf = return_conf if type(return_conf) is bool else check_bool(
            "return_conf", return_conf
        )
        want_w = return_max_w if type(return_max_w) is bool else check_bool(
            "return_max_w", return_max_w
        )
        n = self._n_in
        if (type(X) is np.ndarray and X.dtype == np.float64 and X.flags.c_contiguous
                and X.ndim <= 2 and X.shape[-1] == n and X.ndim > 0):  # fmt: skip
            single = X.ndim == 1
            Xa = X.reshape(1, n) if single else X
            if not K.all_finite(Xa):
                Xa = check_X(Xa, n)  # raises, naming X and the row
        else:
            a = X if isinstance(X, np.ndarray) else np.asarray(X)
            single = a.ndim == 1
            Xa = check_x(X, n, "X").reshape(1, -1) if single else check_X(X, n)
        N = Xa.shape[0]
        buf = np.empty((3, N, self._n_out))
        Y, C, W = buf[0], buf[1], buf[2]
        if N * int(self._ibuf[0, I_NRFS]) * n >= PARALLEL_PREDICT_WORK:
            kern = self._entry.predict_par
        else:
            kern = self._entry.predict
        kern(self._fbuf, self._ibuf, self._hp, Xa, cutoff, fill_value, Y, C, W, want_conf)
        if single:
            Y, C, W = Y[0], C[0], W[0]
        res: tuple = (Y,)
        if want_conf:
            res += (C,)
        if want_w:
            res += (W,)
        return res[0] if len(res) == 1 else res

    def predict_jacobian(self, x: Any, *, cutoff: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
        """Prediction y (n_out,) and Jacobian J = dŷ/dx (n_out, n_in) at x, in the units of
        x and y (analytic: derivative of the normalised weighted mean incl. dw/dx).
        NaN where no trustworthy RF is active above the cutoff."""
        cutoff = check_real("cutoff", cutoff, low=0.0, high=1.0, low_open=False)
        xa = check_x(x, self._n_in)
        y = np.empty(self._n_out)
        J = np.empty((self._n_out, self._n_in))
        K.jacobian_kernel(self._fbuf, self._ibuf, self._hp, xa, cutoff, y, J)
        return y, J

    # ------------------------------------------------------------------ read-only state

    @property
    def n_in(self) -> int:
        """Input dimension."""
        return self._n_in

    @property
    def n_out(self) -> int:
        """Output dimension."""
        return self._n_out

    @property
    def n_rfs(self) -> tuple[int, ...]:
        """Number of RFs per output."""
        return tuple(int(v) for v in self._ibuf[:, I_NRFS])

    @property
    def n_pruned(self) -> tuple[int, ...]:
        """Number of RFs pruned so far, per output."""
        return tuple(int(v) for v in self._ibuf[:, I_NPRUNED])

    @property
    def n_data(self) -> int:
        """Number of samples learned."""
        return int(self._ibuf[0, I_NDATA])

    def activations(self, X: Any, output: int = 0) -> np.ndarray:
        """Activation w_k(x) of every RF of sub-model ``output`` at each row of X (N, n_in),
        in the units of x: (N, K) (eq. 2.2 with the RFs' current D)."""
        Xa = check_X(X, self._n_in) / self.norm_in
        r = self.rfs(output)
        m = np.sqrt(np.einsum("kii->ki", r.D)) if self.diag_only else None
        q = np.empty((Xa.shape[0], r.centers.shape[0]))
        # rows in blocks, so that the (rows, K, n_in) differences stay in cache
        step = max(1, 2**16 // max(1, r.centers.size))
        for a in range(0, Xa.shape[0], step):
            d = Xa[a : a + step, None, :] - r.centers[None]
            if m is not None:
                q[a : a + step] = ((d * m[None]) ** 2).sum(-1)
            else:
                q[a : a + step] = np.einsum("tki,kij,tkj->tk", d, r.D, d)
        if self.kernel == "gaussian":
            return np.exp(-0.5 * q)
        return np.where(q < 4.0, (1.0 - 0.25 * q) ** 2, 0.0)

    def local_models(self, output: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The linear model of every RF of sub-model ``output`` as the prediction uses it,
        ŷ_k(x) = β₀_k + b_kᵀ (x − x̄_k), in the units of x and y: (slopes b (K, n_in), means
        x̄ (K, n_in), offsets β₀ (K,)). The PLS regression (LWPR Table 3) unrolled: projection r
        contributes β_r u_rᵀ z_r with z_{r+1} = z_r − p_r (u_rᵀ z_r), z_1 = x − x̄; the newest
        projection is left out while it has seen ≤ 2 n_in samples, as in the prediction."""
        r = self.rfs(output)
        o = int(output)
        U, P, B = self._field(o, F_U), self._field(o, F_P), self._field(o, F_BETA)
        nd = self._field(o, F_ND)
        n = self._n_in
        K = U.shape[0]
        slopes = np.zeros((K, n))
        for k in range(K):
            R = int(r.n_proj[k])
            reff = R if nd[k, R - 1] > 2.0 * n else R - 1
            A = np.eye(n)
            for j in range(reff):
                a = U[k, j] @ A
                slopes[k] += B[k, j] * a
                A = A - np.outer(P[k, j], a)
        ni, no = self.norm_in, self.norm_out[o]
        return slopes * no / ni[None, :], self._field(o, F_MX) * ni[None, :], r.beta0 * no

    def rfs(self, output: int = 0) -> ReceptiveFields:
        """Read-only views of the RFs of sub-model ``output`` (normalised input space)."""
        if isinstance(output, bool | np.bool_) or not isinstance(output, int | np.integer) or not (
            0 <= int(output) < self._n_out
        ):
            raise ValueError(f"output must be an integer in [0, {self._n_out}), got {output!r}")
        o = int(output)
        Kk = int(self._ibuf[o, I_NRFS])
        n_proj = self._ibuf[o, I_HEADER : I_HEADER + Kk]
        n_proj.flags.writeable = False
        nd = self._field(o, F_ND)[:, 0]
        trust = self._field(o, F_TRUST) != 0.0
        trust.flags.writeable = False
        return ReceptiveFields(
            centers=self._field(o, F_C), D=self._field(o, F_D), M=self._field(o, F_M),
            alpha=self._field(o, F_ALPHA), n_proj=n_proj, n_data=nd,
            beta0=self._field(o, F_BETA0), trustworthy=trust,
        )  # fmt: skip

    # ------------------------------------------------------------------ hyper-parameters

    @property
    def init_D(self) -> np.ndarray:
        """Initial distance metric (n_in, n_in) of new RFs (normalised input units)."""
        return self._hp[self._sl["init_D"]].reshape(self._n_in, self._n_in).copy()

    @init_D.setter
    def init_D(self, value: Any) -> None:
        D, M = check_init_D(value, self._n_in, bool(self._hp[HP_DIAG_ONLY]))
        self._hp[self._sl["init_D"]] = D.ravel()
        self._hp[self._sl["init_M"]] = M.ravel()

    @property
    def init_M(self) -> np.ndarray:
        """Upper-triangular Cholesky factor of init_D (read-only)."""
        return self._hp[self._sl["init_M"]].reshape(self._n_in, self._n_in).copy()

    @property
    def init_alpha(self) -> np.ndarray:
        """Initial learning rates (n_in, n_in) of new RFs."""
        return self._hp[self._sl["init_alpha"]].reshape(self._n_in, self._n_in).copy()

    @init_alpha.setter
    def init_alpha(self, value: Any) -> None:
        self._hp[self._sl["init_alpha"]] = check_init_alpha(value, self._n_in).ravel()

    @property
    def norm_in(self) -> np.ndarray:
        """Input normalisation (n_in,) (fixed at construction)."""
        return self._hp[self._sl["norm_in"]].copy()

    @property
    def norm_out(self) -> np.ndarray:
        """Output normalisation (n_out,) (fixed at construction)."""
        return self._hp[self._sl["norm_out"]].copy()

    @property
    def diag_only(self) -> bool:
        """Whether D is kept diagonal (fixed at construction)."""
        return bool(self._hp[HP_DIAG_ONLY])

    @property
    def kernel(self) -> str:
        """'gaussian' or 'bisquare' (fixed at construction)."""
        return KERNEL_NAMES[int(self._hp[HP_KERNEL])]

    def _set_param(self, idx: int, name: str, value: Any) -> None:
        self._hp[idx] = check_parameter(name, value)

    w_gen = _real_parameter(HP_W_GEN, "w_gen", "Activation below which a new RF is created")
    w_prune = _real_parameter(HP_W_PRUNE, "w_prune",
                              "Activation of two RFs above which the narrower is pruned")
    penalty = _real_parameter(HP_PENALTY, "penalty", "Smoothness penalty γ (used as γ / n_in)")
    meta_rate = _real_parameter(HP_META_RATE, "meta_rate", "Meta learning rate")
    init_lambda = _real_parameter(HP_INIT_LAMBDA, "init_lambda",
                                  "Initial forgetting factor of new projections")
    final_lambda = _real_parameter(HP_FINAL_LAMBDA, "final_lambda", "Final forgetting factor")
    tau_lambda = _real_parameter(HP_TAU_LAMBDA, "tau_lambda",
                                 "Annealing rate of the forgetting factor")
    init_S2 = _real_parameter(HP_INIT_S2, "init_S2",
                              "Initial PLS variance statistic SSs2 of new projections")
    add_threshold = _real_parameter(HP_ADD_THRESHOLD, "add_threshold",
                                    "Error ratio below which a projection is added")
    update_cutoff = _real_parameter(HP_UPDATE_CUTOFF, "update_cutoff",
                                    "Activation an RF must exceed to be updated by a sample")
    collapse_ratio = _real_parameter(HP_COLLAPSE_RATIO, "collapse_ratio",
                                     "|M_ii| / init pivot below which an RF is removed")
    robust = _real_parameter(HP_ROBUST, "robust",
                             "Residual threshold of the robust update (RF error scales), 0 = off")

    @property
    def rules(self) -> str:
        """'motorlearn' or 'reference' (fixed at construction)."""
        return RULES_NAMES[int(self._hp[HP_RULES])]

    @property
    def update_D(self) -> bool:
        """Whether distance metrics are adapted."""
        return bool(self._hp[HP_UPDATE_D])

    @update_D.setter
    def update_D(self, value: Any) -> None:
        self._hp[HP_UPDATE_D] = float(check_parameter("update_D", value))

    @property
    def forget_by_activation(self) -> bool:
        """Discount by λ^w (activation w) instead of λ per update."""
        return bool(self._hp[HP_FORGET_BY_ACTIVATION])

    @forget_by_activation.setter
    def forget_by_activation(self, value: Any) -> None:
        self._hp[HP_FORGET_BY_ACTIVATION] = float(check_parameter("forget_by_activation", value))

    @property
    def meta(self) -> bool:
        """Whether meta learning of the learning rates is on."""
        return bool(self._hp[HP_META])

    @meta.setter
    def meta(self, value: Any) -> None:
        self._hp[HP_META] = float(check_parameter("meta", value))

    def get_params(self) -> dict[str, Any]:
        """All hyper-parameters (:data:`PARAMETERS`) as constructor keyword arguments
        (JSON-friendly)."""
        out = {}
        for name in PARAMETERS:
            v = getattr(self, name)
            out[name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    def __repr__(self) -> str:
        return f"LWPR(n_in={self._n_in}, n_out={self._n_out}, n_rfs={self.n_rfs})"

    # ------------------------------------------------------------------ state, files

    def state_bytes(self) -> bytes:
        """Canonical serialisation of the whole state (hyper-parameters and all RFs)."""
        fl, il = lio.compact_arrays(self._fbuf, self._ibuf, self._n_in)
        return lio.state_bytes_from(self._n_in, self._n_out, self._hp, fl, il)

    def __getstate__(self) -> dict[str, Any]:
        return lio.to_state_dict(self._n_in, self._n_out, self._hp, self._fbuf, self._ibuf)

    def __setstate__(self, state: dict[str, Any]) -> None:
        n_in, n_out, hp, fl, il = lio.from_state_dict(state)
        self._restore(n_in, n_out, hp, fl, il)

    def _restore(self, n_in: int, n_out: int, hp: np.ndarray, fl: list, il: list) -> None:
        self._n_in = n_in
        self._n_out = n_out
        self._hp = hp
        self._sl = hp_slices(n_in, n_out)
        kmax = max(int(i[I_NRFS]) for i in il)
        cap = INITIAL_CAPACITY
        while cap <= kmax:
            cap *= 2
        self._fbuf, self._ibuf = lio.expand_arrays(fl, il, n_in, cap)
        self._alloc_scratch()
        self._init_runtime()

    def save(self, path: str | os.PathLike) -> None:
        """Write the model to ``path`` (.npz, versioned, lossless, checksummed, atomic)."""
        lio.save_npz(path, self.__getstate__())

    @classmethod
    def load(cls, path: str | os.PathLike) -> LWPR:
        """Read a model written by :meth:`save`; LWPRFormatError for an invalid file."""
        n_in, n_out, hp, fl, il = lio.load_npz(path)
        obj = cls.__new__(cls)
        obj._restore(n_in, n_out, hp, fl, il)
        return obj

    # ------------------------------------------------------------------ reference's files

    @classmethod
    def _from_reference(cls, ref: Any, rules: str, source: str) -> LWPR:
        n_in, n_out, hp, fl, il = rfio.to_state(ref, check_rules(rules))
        try:
            # init_M is the Cholesky factor of init_D here (as the reference computes it
            # when init_D is set); an XML file prints both rounded, so take the exact one
            sl = hp_slices(n_in, n_out)
            D = hp[sl["init_D"]].reshape(n_in, n_in)
            _, M = check_init_D(D, n_in, bool(hp[HP_DIAG_ONLY]))
            M_file = hp[sl["init_M"]].reshape(n_in, n_in)
            if not np.allclose(M, M_file, rtol=1e-5, atol=1e-6 * float(np.abs(M).max())):
                raise ValueError("init_M is not the Cholesky factor of init_D")
            hp[sl["init_M"]] = M.ravel()
            lio.validate_content(n_in, n_out, hp, fl, il)
        except ValueError as exc:
            raise lio.LWPRFormatError(f"{source}: invalid LWPR model content: {exc}") from exc
        obj = cls.__new__(cls)
        obj._restore(n_in, n_out, hp, fl, il)
        return obj

    @classmethod
    def from_reference_xml(cls, path: str | os.PathLike, *, rules: str = "reference") -> LWPR:
        """A model read from an XML file of the reference library (lwpr_write_xml).

        Predicts as the reference does from the same file (its values are printed with
        about 7 significant digits). ``rules`` (default the reference's) is what further
        updates follow. LWPRFormatError for a file that is not such a model.
        """
        return cls._from_reference(rfio.read_xml(path), rules, os.fspath(path))

    @classmethod
    def from_reference_binary(cls, path: str | os.PathLike, *,
                              rules: str = "reference") -> LWPR:  # fmt: skip
        """A model read from a binary file of the reference library (lwpr_write_binary,
        x86-64 byte order), lossless. LWPRFormatError for a file that is not one."""
        return cls._from_reference(rfio.read_binary(path), rules, os.fspath(path))

    def _reference_view(self) -> Any:
        fl, il = lio.compact_arrays(self._fbuf, self._ibuf, self._n_in)
        return rfio.from_state(self._n_in, self._n_out, self._hp, fl, il)

    def to_reference_xml(self, path: str | os.PathLike) -> None:
        """Write the model as an XML file of the reference library, which its
        ``lwpr_read_xml`` loads (lossy: ~7 significant digits, the reference's format)."""
        rfio.write_xml(self._reference_view(), path)

    def to_reference_binary(self, path: str | os.PathLike) -> None:
        """Write the model as a binary file of the reference library (lossless)."""
        rfio.write_binary(self._reference_view(), path)
