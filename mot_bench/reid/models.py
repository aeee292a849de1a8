"""Patch encoders: a backbone and a fully connected head mapping a 64x48 RGB patch onto the unit sphere.

Two backbones:
- ``small``: four conv/BN/ReLU stages with max pooling and horizontal-stripe pooling (upper/lower body
  keep separate features), ~0.44M parameters; trains in minutes on two CPU cores. Head [256, D].
- ``wrn50_2``: Wide ResNet-50-2 (bottleneck blocks with twice the inner width, layers [3, 4, 6, 3]),
  written here so the project needs no torchvision; with the thesis' [4096, D] head (thesis 5.1.2).

Inputs are float tensors (N, 3, 64, 48) scaled to [0, 1] (thesis 5.3.2: divide by 255); see
:func:`patches_to_tensor`. Outputs are L2-normalised embeddings (N, D).
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from mot_bench.errors import ConfigError
from mot_bench.reid.defaults import BACKBONES

PATCH_HEIGHT = 64
PATCH_WIDTH = 48
EMBED_BATCH = 256


def patches_to_tensor(patches: np.ndarray) -> torch.Tensor:
    """uint8 RGB patches (N, 64, 48, 3) -> float tensor (N, 3, 64, 48) in [0, 1]."""
    arr = np.asarray(patches)
    if arr.ndim != 4 or arr.shape[1:] != (PATCH_HEIGHT, PATCH_WIDTH, 3):
        raise ConfigError(
            f"patches must have shape (N, {PATCH_HEIGHT}, {PATCH_WIDTH}, 3), got {tuple(arr.shape)}"
        )
    if arr.dtype != np.uint8:
        raise ConfigError(f"patches must be uint8 RGB, got dtype {arr.dtype}")
    return torch.from_numpy(np.ascontiguousarray(arr)).permute(0, 3, 1, 2).float().div_(255.0)


def _conv_bn_relu(c_in: int, c_out: int) -> list[nn.Module]:
    return [nn.Conv2d(c_in, c_out, 3, padding=1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True)]


class SmallBackbone(nn.Module):
    """A small CNN for CPU training: 64x48 -> (128 x 8 x 6) -> 4 horizontal stripes x 128 = 512 features."""

    out_features = 512

    def __init__(self, widths: tuple[int, int, int] = (32, 64, 128), stripes: int = 4) -> None:
        super().__init__()
        a, b, c = widths
        self.features = nn.Sequential(
            *_conv_bn_relu(3, a), nn.MaxPool2d(2),
            *_conv_bn_relu(a, b), *_conv_bn_relu(b, b), nn.MaxPool2d(2),
            *_conv_bn_relu(b, c), *_conv_bn_relu(c, c), nn.MaxPool2d(2),
        )
        # Stripe pooling keeps where on the body a colour or texture is (head/torso/legs/feet).
        self.pool = nn.AdaptiveAvgPool2d((stripes, 1))
        self.out_features = c * stripes

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.flatten(self.pool(self.features(x)), 1)


class Bottleneck(nn.Module):
    """ResNet bottleneck (1x1, 3x3, 1x1) with inner width ``planes * width_factor``; expansion 4."""

    expansion = 4

    def __init__(self, c_in: int, planes: int, stride: int = 1, width_factor: int = 2) -> None:
        super().__init__()
        width = planes * width_factor
        c_out = planes * self.expansion
        self.conv1 = nn.Conv2d(c_in, width, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.conv2 = nn.Conv2d(width, width, 3, stride=stride, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(width)
        self.conv3 = nn.Conv2d(width, c_out, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(c_out)
        self.downsample: nn.Module | None = None
        if stride != 1 or c_in != c_out:
            self.downsample = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride=stride, bias=False), nn.BatchNorm2d(c_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = F.relu(self.bn1(self.conv1(x)), inplace=True)
        out = F.relu(self.bn2(self.conv2(out)), inplace=True)
        out = self.bn3(self.conv3(out))
        return F.relu(out + identity, inplace=True)


class WideResNet50_2(nn.Module):
    """Wide ResNet-50-2 (Zagoruyko & Komodakis; torchvision's layout): 2048 pooled features."""

    out_features = 2048

    def __init__(self, layers: tuple[int, int, int, int] = (3, 4, 6, 3), width_factor: int = 2) -> None:
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(3, 64, 7, stride=2, padding=3, bias=False), nn.BatchNorm2d(64), nn.ReLU(inplace=True),
            nn.MaxPool2d(3, stride=2, padding=1),
        )
        stages: list[nn.Module] = []
        c_in = 64
        for i, (planes, blocks) in enumerate(zip((64, 128, 256, 512), layers)):
            stride = 1 if i == 0 else 2
            stage = []
            for j in range(blocks):
                stage.append(Bottleneck(c_in, planes, stride if j == 0 else 1, width_factor))
                c_in = planes * Bottleneck.expansion
            stages.append(nn.Sequential(*stage))
        self.stages = nn.Sequential(*stages)
        self.pool = nn.AdaptiveAvgPool2d(1)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        for m in self.modules():  # zero-init the last BN of each block: each block starts as identity
            if isinstance(m, Bottleneck):
                nn.init.zeros_(m.bn3.weight)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.flatten(self.pool(self.stages(self.stem(x))), 1)


class PatchEncoder(nn.Module):
    """Backbone + FC head -> L2-normalised embedding on the unit sphere S^(D-1)."""

    def __init__(self, backbone: str = "small", embedding_dim: int = 128) -> None:
        super().__init__()
        if backbone == "small":
            self.backbone: nn.Module = SmallBackbone()
            hidden = 256
        elif backbone == "wrn50_2":
            self.backbone = WideResNet50_2()
            hidden = 4096  # thesis 5.1.2: header of two FC layers [4096, 128]
        else:
            raise ConfigError(f"unknown backbone {backbone!r}; choose one of {', '.join(BACKBONES)}")
        if embedding_dim < 2:
            raise ConfigError(f"embedding dimension must be at least 2, got {embedding_dim}")
        self.backbone_name = backbone
        self.embedding_dim = int(embedding_dim)
        self.head = nn.Sequential(
            nn.Linear(self.backbone.out_features, hidden),
            nn.BatchNorm1d(hidden),
            nn.ReLU(inplace=True),
            nn.Linear(hidden, self.embedding_dim),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.head(self.backbone(x)), dim=1)


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


class ReidModel(nn.Module):
    """An encoder with its training head (vMF means or ArcFace weights) and optionally the VOS head."""

    def __init__(self, kind: str, backbone: str, embedding_dim: int, num_classes: int, kappa: float = 15.0,
                 arcface_scale: float = 30.0, arcface_margin: float = 0.5, vos: bool = False) -> None:
        super().__init__()
        from mot_bench.reid.losses import build_head

        if num_classes < 2:
            raise ConfigError(f"training needs at least 2 identities, got {num_classes}")
        self.kind = kind
        self.encoder = PatchEncoder(backbone, embedding_dim)
        self.head = build_head(kind, num_classes, embedding_dim, kappa, arcface_scale, arcface_margin)
        # The VOS uncertainty head (thesis 6.1) is built last so the encoder and head draw the same
        # initial weights as a plain run with the same seed.
        self.vos_head: nn.Module | None = None
        if vos:
            from mot_bench.reid.vos import VosHead

            self.vos_head = VosHead(num_classes)

    @property
    def has_vos(self) -> bool:
        return self.vos_head is not None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.encoder(x)

    def loss(self, x: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(x), labels)

    def directions(self) -> torch.Tensor:
        """Per-class directions (C, D): vMF mean directions or ArcFace's normalised class weights."""
        return self.head.directions()


def embed_patches(encoder: PatchEncoder, patches: np.ndarray, batch_size: int = EMBED_BATCH) -> torch.Tensor:
    """Embed uint8 patches (N, 64, 48, 3) in eval mode, in fixed-size batches: (N, D) float32 CPU tensor."""
    arr = np.asarray(patches)
    device = next(encoder.parameters()).device
    was_training = encoder.training
    encoder.eval()
    out = []
    try:
        with torch.no_grad():
            for start in range(0, arr.shape[0], batch_size):
                out.append(encoder(patches_to_tensor(arr[start:start + batch_size]).to(device)).cpu())
    finally:
        encoder.train(was_training)
    if not out:
        patches_to_tensor(arr)  # validates the shape of an empty batch too
        return torch.zeros(0, int(encoder.embedding_dim))
    return torch.cat(out)
