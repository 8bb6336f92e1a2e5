"""The early classifier the early-recognition benchmark runs beside kroco_ros (issue 22):
tslearn's NonMyopicEarlyClassifier (Dachraoui, Bondu and Cornuejols 2015), pinned in
requirements-bench.txt (`make bench-deps`).

It sees the same 50 Hz grid the prefix model's features are measured on: each window's
frame-free channels (channels.py, standardised with the training set's statistics).
Training windows are padded at their end to the longest one with what a finished contact
shows (no motion, no force: raw zeros), never stretched to a common length (stretching
would tell every prefix the whole window's duration). A prefix of n grid steps is read by
tslearn's classifier for n steps (its `classifiers_[n]`, a 1-NN on the first n steps):
the peer's answer to "what is this, so far?". Its own early decision (non-myopic: stop
when no later time is expected to cost less, a misclassification costing 1 and each step
`cost_time_parameter`) is run on each whole held-out window, never past its end: that
gives the peer's earliness, the share of the window it waited for, and the accuracy of
what it then said.
"""

from __future__ import annotations

import numpy as np

from .channels import N_CHANNELS, ChannelScaler, window_channels


class NearestWindow:
    """tslearn's default base classifier, a 1-nearest-neighbour by Euclidean distance on
    the first t steps, in plain numpy (tslearn's own computes the same, ten times slower
    here: 230 s per fold on 640 windows of up to 1006 steps)."""

    def get_params(self, deep: bool = True) -> dict:  # what sklearn's clone needs
        return {}

    def set_params(self, **params) -> NearestWindow:
        return self

    def fit(self, X, y) -> NearestWindow:
        self.X_ = np.asarray(X, dtype=np.float64).reshape(len(X), -1)
        self.sq_ = np.einsum('ij,ij->i', self.X_, self.X_)
        self.y_ = np.asarray(y)
        self.classes_ = np.unique(self.y_)
        return self

    def predict(self, X) -> np.ndarray:
        Q = np.asarray(X, dtype=np.float64).reshape(len(X), -1)
        d = self.sq_[None, :] - 2.0 * Q @ self.X_.T
        return self.y_[np.argmin(d, axis=1)]

    def predict_proba(self, X) -> np.ndarray:
        return (self.predict(X)[:, None] == self.classes_[None, :]).astype(float)


class TslearnEarly:
    def __init__(
        self,
        n_clusters: int = 8,
        lamb: float = 1000.0,
        cost_time_parameter: float = 1e-3,
        random_state: int = 0,
    ):
        self.n_clusters = n_clusters
        self.lamb = lamb
        self.cost_time_parameter = cost_time_parameter
        self.random_state = random_state

    def _scaled(self, w) -> np.ndarray:
        return self.scaler_.transform(window_channels(w))

    def fit(self, windows, y) -> TslearnEarly:
        from tslearn.early_classification import NonMyopicEarlyClassifier

        series = [window_channels(w) for w in windows]
        self.scaler_ = ChannelScaler().fit(series)
        self.length_ = max(len(s) for s in series)
        pad = self.scaler_.transform(np.zeros((1, N_CHANNELS)))[0]
        X = np.tile(pad, (len(series), self.length_, 1))
        for i, s in enumerate(series):
            X[i, : len(s)] = self.scaler_.transform(s)
        # tslearn splits the windows in halves stratified by cluster: a cluster of one
        # window (a long outlier) cannot be split, so fewer clusters until none is alone.
        for k in range(self.n_clusters, 0, -1):
            try:
                self.peer_ = NonMyopicEarlyClassifier(
                    n_clusters=k,
                    base_classifier=NearestWindow(),
                    lamb=self.lamb,
                    cost_time_parameter=self.cost_time_parameter,
                    random_state=self.random_state,
                ).fit(X, np.asarray(y))
                break
            except ValueError:
                if k == 1:
                    raise
        self.clusters_ = k
        # tslearn's expected future cost, sum_k P(c_k|x) sum_y P(y|c_k) sum_yhat
        # P_t(yhat|y,c_k) [y != yhat] + cost(t): the part that does not depend on x, once.
        self.future_ = np.einsum('tkyh,yk->tk', self.peer_.pyhatyck_, self.peer_.pyck_)
        return self

    def predict_prefix(self, w) -> str | None:
        """The peer's label of a prefix (a window's samples so far), None when it has no
        step on the grid."""
        try:
            x = self._scaled(w)
        except ValueError:
            return None
        n = min(len(x), self.length_)
        if n < 1:
            return None
        return str(self.peer_.classifiers_[n].predict(x[None, :n])[0])

    def _costs(self, x: np.ndarray) -> np.ndarray:
        t = len(x)
        with np.errstate(over='ignore'):  # tslearn's sigmoid of lamb * delta saturates
            probs = self.peer_.get_cluster_probas(x)
        m = self.peer_.min_t
        return self.future_[t - m :] @ probs + self.cost_time_parameter * np.arange(
            t, self.length_ + 1
        )

    def early(self, w) -> tuple[str | None, float]:
        """(label, share of the window seen) of the peer's own early decision on a whole
        window: at the first step where waiting is not expected to pay, or at its end."""
        try:
            x = self._scaled(w)
        except ValueError:
            return None, 1.0
        n = min(len(x), self.length_)
        t = n
        for k in range(self.peer_.min_t, n + 1):
            if np.argmin(self._costs(x[:k])) == 0:
                t = k
                break
        return str(self.peer_.classifiers_[t].predict(x[None, :t])[0]), t / len(x)

    def check_costs(self, w) -> float:
        """Largest difference between this module's expected costs and tslearn's own
        (private) _expected_costs on a prefix of `w`: 0 to rounding."""
        x = self._scaled(w)[: self.length_]
        k = max(1, len(x) // 2)
        return float(np.max(np.abs(self._costs(x[:k]) - self.peer_._expected_costs(x[:k]))))
