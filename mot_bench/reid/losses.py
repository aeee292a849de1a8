"""Classification heads on the unit sphere: the vMF head (thesis eq. 7, 8) and the ArcFace baseline.

vMF (thesis 2.5.2, from Zhe et al. 2019): every identity c is a von Mises-Fisher distribution with mean
direction mu_c and one shared, fixed concentration kappa. The loss is the cross-entropy of
softmax_c(kappa * mu_c^T x) (eq. 7). The means are *not* learned by gradient: they are a buffer that
:func:`estimate_mean_directions` refreshes from all training embeddings (eq. 8) between epochs
(algorithm 1), so they live in the state dict.

ArcFace (Deng et al. 2019): learned class weights W (normalised), logits s * cos(theta_y + m) for the
true class and s * cos(theta_j) for the others. Standard setting s=30, m=0.5 (the value used by most
re-ID ports of ArcFace; the face-recognition paper used s=64), with the usual fallback
cos(theta) - m sin(m) when theta + m > pi so that the target logit stays monotonic.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from mot_bench.errors import ConfigError

MODEL_KINDS = ("vmf", "arcface")


def estimate_mean_directions(embeddings: torch.Tensor, labels: torch.Tensor, num_classes: int) -> torch.Tensor:
    """Eq. 8: mu_c = sum of class c's embeddings / its norm. Every class needs at least one sample."""
    if embeddings.ndim != 2 or labels.shape != embeddings.shape[:1]:
        raise ValueError("embeddings must be (N, D) and labels (N,)")
    sums = torch.zeros(num_classes, embeddings.shape[1], dtype=embeddings.dtype)
    sums.index_add_(0, labels.long(), embeddings)
    counts = torch.bincount(labels.long(), minlength=num_classes)
    if bool((counts == 0).any()):
        missing = int(torch.nonzero(counts == 0)[0, 0])
        raise ValueError(f"class index {missing} has no training sample; its mean direction is undefined")
    return F.normalize(sums, dim=1)


class VMFHead(nn.Module):
    """Eq. 7 with fixed kappa; ``means`` (C, D) is a buffer updated by eq. 8, never by the optimiser."""

    def __init__(self, num_classes: int, embedding_dim: int, kappa: float = 15.0) -> None:
        super().__init__()
        if not kappa > 0:
            raise ConfigError(f"--kappa must be positive, got {kappa}")
        self.kappa = float(kappa)
        self.register_buffer("means", F.normalize(torch.ones(num_classes, embedding_dim), dim=1))

    def set_means(self, means: torch.Tensor) -> None:
        self.means.copy_(means)

    def logits(self, x: torch.Tensor) -> torch.Tensor:
        return self.kappa * x @ self.means.t()

    def forward(self, x: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return F.cross_entropy(self.logits(x), labels)

    def directions(self) -> torch.Tensor:
        """The learned mean directions (C, D), unit norm."""
        return self.means


class ArcFaceHead(nn.Module):
    """Additive angular margin softmax: s * cos(theta_y + m) for the label, s * cos(theta_j) otherwise."""

    def __init__(self, num_classes: int, embedding_dim: int, scale: float = 30.0, margin: float = 0.5) -> None:
        super().__init__()
        if not scale > 0:
            raise ConfigError(f"--arcface-scale must be positive, got {scale}")
        if not 0 <= margin < math.pi / 2:
            raise ConfigError(f"--arcface-margin must be in [0, pi/2), got {margin}")
        self.scale = float(scale)
        self.margin = float(margin)
        self.weight = nn.Parameter(torch.empty(num_classes, embedding_dim))
        nn.init.xavier_uniform_(self.weight)
        self._cos_m, self._sin_m = math.cos(margin), math.sin(margin)
        self._th = math.cos(math.pi - margin)
        self._mm = math.sin(math.pi - margin) * margin

    def cosine(self, x: torch.Tensor) -> torch.Tensor:
        return x @ F.normalize(self.weight, dim=1).t()

    def logits(self, x: torch.Tensor, labels: torch.Tensor | None = None) -> torch.Tensor:
        cos = self.cosine(x)
        if labels is None:
            return self.scale * cos
        sin = torch.sqrt((1.0 - cos * cos).clamp(min=1e-7))
        phi = cos * self._cos_m - sin * self._sin_m
        phi = torch.where(cos > self._th, phi, cos - self._mm)
        one_hot = F.one_hot(labels.long(), cos.shape[1]).to(cos.dtype)
        return self.scale * (one_hot * phi + (1.0 - one_hot) * cos)

    def forward(self, x: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return F.cross_entropy(self.logits(x, labels), labels)

    def directions(self) -> torch.Tensor:
        """The normalised class weights (C, D), ArcFace's analogue of mean directions."""
        return F.normalize(self.weight.detach(), dim=1)


def build_head(kind: str, num_classes: int, embedding_dim: int, kappa: float = 15.0,
               arcface_scale: float = 30.0, arcface_margin: float = 0.5) -> nn.Module:
    if kind == "vmf":
        return VMFHead(num_classes, embedding_dim, kappa)
    if kind == "arcface":
        return ArcFaceHead(num_classes, embedding_dim, arcface_scale, arcface_margin)
    raise ConfigError(f"unknown model kind {kind!r}; choose one of {', '.join(MODEL_KINDS)}")
