"""Bundled OOD scorers (registered through the ``mot_bench.ood_scorers`` entry points in pyproject.toml).

Every scorer maps unit embeddings (N, D) to (N,) float64 scores, HIGHER = more in-distribution.

- ``vos``: the VOS uncertainty head's logit (thesis eq. 17 thresholds it; Du et al., ICLR 2022).
- ``msp``: maximum softmax probability of the classifier logits (Hendrycks & Gimpel, ICLR 2017).
- ``energy``: negative free energy T * logsumexp(logits / T) (Liu et al., NeurIPS 2020).
- ``maxcos``: maximum cosine to the per-identity directions (the vMF mean directions, eq. 13).
- ``mahalanobis``: max over identities of minus the Mahalanobis distance to the class mean under one shared
  covariance, both fitted on the training embeddings (Lee et al., NeurIPS 2018).
- ``knn``: cosine similarity to the k-th nearest training embedding on the sphere (Sun et al., ICML 2022;
  equivalent to minus the k-th Euclidean distance of normalised features; k = 50 as in the paper's CIFAR-10
  runs).
"""
from __future__ import annotations

import numpy as np

from mot_bench.errors import ConfigError
from mot_bench.ood.api import OODContext, OODScorer

_CHUNK = 1024  # rows of test embeddings per similarity block (memory: CHUNK x N float64)


def _unit(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)


def _logsumexp(z: np.ndarray) -> np.ndarray:
    top = z.max(axis=1, keepdims=True)
    return (top + np.log(np.exp(z - top).sum(axis=1, keepdims=True)))[:, 0]


class VOSScorer(OODScorer):
    """VOS uncertainty head logit (eq. 17: ID when above a threshold); needs a model trained with --vos."""

    requires = frozenset({"vos"})

    def score(self, embeddings: np.ndarray, context: OODContext) -> np.ndarray:
        return context.id_logit(embeddings)


class _TemperatureScorer(OODScorer):
    """A scorer of the classifier logits at a softmax temperature T > 0."""

    requires = frozenset({"logits"})

    def __init__(self, temperature: float = 1.0) -> None:
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        self.temperature = float(temperature)


class MSPScorer(_TemperatureScorer):
    """Maximum softmax probability of the classifier logits (softmax at temperature T)."""

    def score(self, embeddings: np.ndarray, context: OODContext) -> np.ndarray:
        z = context.logits(embeddings) / self.temperature
        return np.exp(z.max(axis=1) - _logsumexp(z))


class EnergyScorer(_TemperatureScorer):
    """Negative energy T * logsumexp(logits / T) of the classifier logits."""

    def score(self, embeddings: np.ndarray, context: OODContext) -> np.ndarray:
        return self.temperature * _logsumexp(context.logits(embeddings) / self.temperature)


class MaxCosScorer(OODScorer):
    """Maximum cosine to the identities' directions: the model's (vMF means / ArcFace weights) or the fit data's."""

    def __init__(self, directions: str = "model") -> None:
        if directions not in ("model", "fit"):
            raise ValueError(f"directions must be 'model' (the head's) or 'fit' (eq. 8 on the fit data), "
                             f"got {directions!r}")
        self.directions = directions
        self.requires = frozenset({"directions"} if directions == "model" else {"labels"})
        self._mu: np.ndarray | None = None

    def fit(self, context: OODContext) -> None:
        if self.directions == "model":
            self._mu = _unit(context.class_directions())
            return
        labels = context.train_labels
        classes = np.unique(labels)
        sums = np.stack([context.train_embeddings[labels == c].sum(axis=0) for c in classes])
        self._mu = _unit(sums)  # eq. 8: normalised sum of each identity's embeddings

    def score(self, embeddings: np.ndarray, context: OODContext) -> np.ndarray:
        if self._mu is None:
            raise ConfigError("maxcos: score() before fit()")
        return (_unit(embeddings) @ self._mu.T).max(axis=1)


class MahalanobisScorer(OODScorer):
    """Minus the smallest Mahalanobis distance to an identity mean (shared covariance, fitted on training data)."""

    requires = frozenset({"labels"})

    def __init__(self, ridge: float = 1e-6) -> None:
        if not ridge >= 0:
            raise ValueError(f"ridge must be >= 0, got {ridge}")
        self.ridge = float(ridge)
        self._means: np.ndarray | None = None
        self._precision: np.ndarray | None = None

    def fit(self, context: OODContext) -> None:
        x, labels = context.train_embeddings, context.train_labels
        classes = np.unique(labels)
        means = np.stack([x[labels == c].mean(axis=0) for c in classes])
        centred = x - means[np.searchsorted(classes, labels)]
        cov = centred.T @ centred / x.shape[0]  # the shared (tied) covariance of Lee et al.
        # ridge relative to the mean variance: keeps the precision finite when N < D or features are degenerate
        cov += self.ridge * max(float(np.trace(cov)) / cov.shape[0], 1e-12) * np.eye(cov.shape[0])
        self._means = means
        self._precision = np.linalg.pinv(cov, hermitian=True)

    def score(self, embeddings: np.ndarray, context: OODContext) -> np.ndarray:
        if self._means is None or self._precision is None:
            raise ConfigError("mahalanobis: score() before fit()")
        x = np.asarray(embeddings, dtype=np.float64)
        p, mu = self._precision, self._means
        # d2[i, c] = x_i^T P x_i - 2 x_i^T P mu_c + mu_c^T P mu_c
        xp = x @ p
        d2 = (xp * x).sum(axis=1)[:, None] - 2.0 * xp @ mu.T + ((mu @ p) * mu).sum(axis=1)[None, :]
        return -np.maximum(d2, 0.0).min(axis=1)


class KNNScorer(OODScorer):
    """Cosine similarity to the k-th nearest training embedding on the unit sphere (k capped at the fit size)."""

    requires = frozenset()

    def __init__(self, k: int = 50) -> None:
        if k < 1:
            raise ValueError(f"k must be >= 1, got {k}")
        self.k = int(k)
        self._bank: np.ndarray | None = None
        self.k_used = self.k

    def fit(self, context: OODContext) -> None:
        self._bank = _unit(context.train_embeddings)
        if self._bank.shape[0] == 0:
            raise ConfigError("knn: the fit data has no embeddings")
        self.k_used = min(self.k, self._bank.shape[0])

    def score(self, embeddings: np.ndarray, context: OODContext) -> np.ndarray:
        if self._bank is None:
            raise ConfigError("knn: score() before fit()")
        x = _unit(embeddings)
        out = np.empty(x.shape[0], dtype=np.float64)
        kth = self.k_used - 1
        for start in range(0, x.shape[0], _CHUNK):
            sims = x[start:start + _CHUNK] @ self._bank.T
            # the k-th largest similarity = the (N - k)-th smallest
            out[start:start + _CHUNK] = np.partition(sims, sims.shape[1] - 1 - kth, axis=1)[:, sims.shape[1] - 1 - kth]
        return out
