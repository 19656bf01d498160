"""scikit-learn estimator over the LWPR core (Vijayakumar, D'Souza & Schaal 2005).

`LWPRRegressor` is a thin shell: it validates the data once at the public boundary
(scikit-learn's ``validate_data``), owns one :class:`motorlearn.lwpr.LWPR` model in
``model_`` and forwards every hyper-parameter to it unchanged. The LWPR core itself
never imports scikit-learn; ``motorlearn.lwpr.LWPRRegressor`` reaches this module
lazily.

Where no receptive field (RF) is trustworthy and active above ``cutoff`` for a query,
the core returns NaN (a clear signal, never a silent 0). scikit-learn requires finite
predictions, so this estimator fills such entries with the mean of the training
targets seen so far (``y_mean_``, one value per output; the prediction of the
best constant model); ``predict_with_mask`` also returns which entries were filled.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from .parameters import PARAMETERS

try:  # scikit-learn >= 1.6
    from sklearn.utils.validation import validate_data as _validate_data
except ImportError:  # pragma: no cover - older scikit-learn

    def _validate_data(estimator: Any, *args: Any, **kwargs: Any) -> Any:
        return estimator._validate_data(*args, **kwargs)


__all__ = ["LWPRRegressor"]

# The LWPR hyper-parameters forwarded unchanged to the core: the declared table (the
# constructor below spells them out, as scikit-learn's get_params needs; a test checks that
# its names and defaults are the table's).
_CORE_PARAMS = tuple(PARAMETERS)


def _make_rng(random_state: Any) -> np.random.Generator:
    """A numpy Generator from None, an int, a Generator or a legacy RandomState."""
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, np.random.RandomState):
        # scikit-learn passes RandomState instances; draw a seed from it.
        return np.random.default_rng(int(random_state.randint(0, 2**31 - 1)))
    if random_state is None or isinstance(random_state, numbers.Integral):
        if random_state is not None and int(random_state) < 0:
            raise ValueError(f"random_state must be a non-negative int, got {random_state!r}")
        return np.random.default_rng(random_state)
    raise ValueError(
        f"random_state must be None, an int, a numpy Generator or RandomState, got {random_state!r}"
    )


class LWPRRegressor(RegressorMixin, BaseEstimator):
    """Locally Weighted Projection Regression as a scikit-learn regressor.

    Parameters
    ----------
    init_D, init_alpha, w_gen, w_prune, diag_only, update_D, meta, meta_rate, penalty,
    init_lambda, final_lambda, tau_lambda, init_S2, add_threshold, collapse_ratio, rules,
    robust, update_cutoff, forget_by_activation, kernel, norm_in, norm_out
        The LWPR hyper-parameters, same names, meanings and defaults as
        :class:`motorlearn.lwpr.LWPR` (see that class).
        They are stored as given and validated by the core at ``fit``.
    n_epochs : int, default 1
        Passes over the training set made by :meth:`fit` (the LWPR cross benchmark uses 20).
    shuffle : bool, default True
        Shuffle the samples before every epoch of :meth:`fit` (not in :meth:`partial_fit`,
        which presents the samples in the order given, as an online learner sees them).
    random_state : None, int, numpy Generator or RandomState
        Seed of the shuffling (a numpy Generator is used internally).
    cutoff : float, default 0.001
        Minimum activation for an RF to contribute to a prediction.

    Attributes
    ----------
    model_ : LWPR
        The fitted core model.
    n_features_in_ : int
        Number of input features seen at fit.
    n_outputs_ : int
        Number of outputs (1 for a 1-D ``y``).
    y_mean_ : ndarray (n_outputs_,)
        Mean of all training targets seen; the prediction where no RF is trustworthy.
    n_samples_seen_ : int
        Number of updates made (samples x epochs).
    """

    def __init__(
        self,
        *,
        init_D: Any = 25.0,
        init_alpha: Any = 50.0,
        w_gen: float = 0.1,
        w_prune: float = 0.9,
        diag_only: bool = True,
        update_D: bool = True,
        meta: bool = False,
        meta_rate: float = 250.0,
        penalty: float = 1e-6,
        init_lambda: float = 0.999,
        final_lambda: float = 0.99999,
        tau_lambda: float = 0.9999,
        init_S2: float = 1e-10,
        add_threshold: float = 0.5,
        collapse_ratio: float = 0.0,
        rules: str = "motorlearn",
        robust: float = 0.0,
        update_cutoff: float = 0.001,
        forget_by_activation: bool = False,
        kernel: str = "gaussian",
        norm_in: Any = 1.0,
        norm_out: Any = 1.0,
        n_epochs: int = 1,
        shuffle: bool = True,
        random_state: Any = None,
        cutoff: float = 0.001,
    ) -> None:
        self.init_D = init_D
        self.init_alpha = init_alpha
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.diag_only = diag_only
        self.update_D = update_D
        self.meta = meta
        self.meta_rate = meta_rate
        self.penalty = penalty
        self.init_lambda = init_lambda
        self.final_lambda = final_lambda
        self.tau_lambda = tau_lambda
        self.init_S2 = init_S2
        self.add_threshold = add_threshold
        self.collapse_ratio = collapse_ratio
        self.rules = rules
        self.robust = robust
        self.update_cutoff = update_cutoff
        self.forget_by_activation = forget_by_activation
        self.kernel = kernel
        self.norm_in = norm_in
        self.norm_out = norm_out
        self.n_epochs = n_epochs
        self.shuffle = shuffle
        self.random_state = random_state
        self.cutoff = cutoff

    # ------------------------------------------------------------------ helpers
    def _core_kwargs(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in _CORE_PARAMS}

    def _check_own_params(self) -> None:
        n_epochs = self.n_epochs
        if (
            isinstance(n_epochs, bool)
            or not isinstance(n_epochs, numbers.Integral)
            or int(n_epochs) < 1
        ):
            raise ValueError(f"n_epochs must be an int >= 1, got {n_epochs!r}")
        if not isinstance(self.shuffle, (bool, np.bool_)):
            raise ValueError(f"shuffle must be a bool, got {self.shuffle!r}")
        cutoff = self.cutoff
        if (
            isinstance(cutoff, bool)
            or not isinstance(cutoff, numbers.Real)
            or not np.isfinite(cutoff)
            or not 0.0 <= float(cutoff) < 1.0
        ):
            raise ValueError(f"cutoff must be a real number in [0, 1), got {cutoff!r}")

    @staticmethod
    def _as_2d_targets(y: np.ndarray) -> np.ndarray:
        return y.reshape(-1, 1) if y.ndim == 1 else y

    def _new_model(self, n_in: int, n_out: int) -> Any:
        from motorlearn.lwpr import LWPR  # lazy: the core package does not import us

        return LWPR(n_in, n_out, **self._core_kwargs())

    def _train(self, X: np.ndarray, Y: np.ndarray, order: np.ndarray | None) -> None:
        if order is not None:
            X, Y = X[order], Y[order]
        X = np.ascontiguousarray(X, dtype=np.float64)
        Y = np.ascontiguousarray(Y, dtype=np.float64)
        self.model_.partial_fit(X, Y)
        self.n_samples_seen_ += X.shape[0]

    def _update_target_mean(self, Y: np.ndarray) -> None:
        n_old = self._n_targets_seen_
        n_new = Y.shape[0]
        total = n_old + n_new
        self.y_mean_ = (self.y_mean_ * n_old + Y.sum(axis=0)) / total
        self._n_targets_seen_ = total

    # ------------------------------------------------------------------ API
    def fit(self, X: Any, y: Any) -> LWPRRegressor:
        """Reset, then train ``n_epochs`` passes over (X, y) (shuffled if ``shuffle``).

        X: (n_samples, n_features); y: (n_samples,) or (n_samples, n_outputs).
        """
        self._check_own_params()
        X, y = _validate_data(
            self, X, y, dtype=np.float64, y_numeric=True, multi_output=True, reset=True
        )
        y = np.asarray(y, dtype=np.float64)
        Y = self._as_2d_targets(y)
        model = self._new_model(X.shape[1], Y.shape[1])  # validates the hyper-parameters
        rng = _make_rng(self.random_state)
        self.model_ = model
        self.n_outputs_ = Y.shape[1]
        self._y_1d = y.ndim == 1
        self.y_mean_ = np.zeros(Y.shape[1])
        self._n_targets_seen_ = 0
        self.n_samples_seen_ = 0
        self._update_target_mean(Y)
        n = X.shape[0]
        for _ in range(int(self.n_epochs)):
            order = rng.permutation(n) if self.shuffle else None
            self._train(X, Y, order)
        return self

    def partial_fit(self, X: Any, y: Any) -> LWPRRegressor:
        """One pass over (X, y) in the given order, continuing the current model."""
        first = not hasattr(self, "model_")
        if first:
            self._check_own_params()
        X, y = _validate_data(
            self, X, y, dtype=np.float64, y_numeric=True, multi_output=True, reset=first
        )
        y = np.asarray(y, dtype=np.float64)
        Y = self._as_2d_targets(y)
        if first:
            self.model_ = self._new_model(X.shape[1], Y.shape[1])
            self.n_outputs_ = Y.shape[1]
            self._y_1d = y.ndim == 1
            self.y_mean_ = np.zeros(Y.shape[1])
            self._n_targets_seen_ = 0
            self.n_samples_seen_ = 0
        elif Y.shape[1] != self.n_outputs_:
            raise ValueError(
                f"y has {Y.shape[1]} outputs, but {type(self).__name__} was fitted with "
                f"{self.n_outputs_} outputs"
            )
        self._train(X, Y, None)
        self._update_target_mean(Y)
        return self

    def _predict(self, X: Any, want_conf: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        check_is_fitted(self, "model_")
        X = _validate_data(self, X, dtype=np.float64, reset=False)
        X = np.ascontiguousarray(X, dtype=np.float64)
        res = self.model_.predict(
            X, cutoff=float(self.cutoff), fill_value=np.nan, return_conf=want_conf
        )
        Yhat, conf = res if want_conf else (res, None)
        Yhat = np.asarray(Yhat, dtype=np.float64).reshape(X.shape[0], self.n_outputs_)
        missing = ~np.isfinite(Yhat)
        if missing.any():
            Yhat = np.where(missing, self.y_mean_[np.newaxis, :], Yhat)
        if conf is None:
            conf = np.full_like(Yhat, np.nan)
        else:
            conf = np.where(missing, np.inf, np.asarray(conf).reshape(Yhat.shape))
        if self._y_1d:
            return Yhat[:, 0], missing[:, 0], conf[:, 0]
        return Yhat, missing, conf

    def predict_with_mask(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        """Predictions and a boolean mask of the entries filled with ``y_mean_``.

        The mask is True where no trustworthy RF was active above ``cutoff``.
        """
        Yhat, missing, _ = self._predict(X, False)
        return Yhat, missing

    def predict(self, X: Any, return_std: bool = False) -> Any:
        """Predictions (n_samples,) for a 1-D training y, else (n_samples, n_outputs).

        Entries where no RF is trustworthy are the training-target mean ``y_mean_``.
        With ``return_std`` also LWPR's confidence bound (same shape, units of y: the
        predictive standard deviation of a new observation), +inf at the filled entries.
        """
        Yhat, _, conf = self._predict(X, bool(return_std))
        return (Yhat, conf) if return_std else Yhat

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        # check_regressors_train asks for R^2 > 0.5 after ONE pass over 200 samples in
        # 10 standardised dimensions with one informative feature. LWPR's defaults
        # (init_D = 25 I) are local kernels of width ~0.2 in input units: in 10-D each
        # sample spawns its own RF and none becomes trustworthy (> 2 n_in samples), so
        # the predictions fall back to the target mean (R^2 ~ 0). The learner works
        # (tests/test_lwpr_estimator.py checks R^2 on the cross task), the default
        # setting is just not a global linear model.
        tags.regressor_tags.poor_score = True
        return tags
