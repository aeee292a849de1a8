"""Encoders, the vMF and ArcFace heads, and mean-direction estimation (eq. 8)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from mot_bench.errors import ConfigError
from mot_bench.reid.losses import ArcFaceHead, VMFHead, build_head, estimate_mean_directions
from mot_bench.reid.models import PatchEncoder, ReidModel, WideResNet50_2, count_parameters, patches_to_tensor


def test_small_encoder_outputs_unit_128d_and_is_small():
    enc = PatchEncoder("small").eval()
    x = torch.rand(5, 3, 64, 48)
    with torch.no_grad():
        y = enc(x)
    assert y.shape == (5, 128)
    assert torch.allclose(y.norm(dim=1), torch.ones(5), atol=1e-5)
    assert count_parameters(enc) < 1_000_000


def test_wrn50_2_builds_and_runs_forward():
    torch.manual_seed(0)
    enc = PatchEncoder("wrn50_2").eval()
    # Wide ResNet-50-2 has 66.8M backbone parameters (torchvision's count without its classifier)
    assert 66_000_000 < count_parameters(enc.backbone) < 67_500_000
    assert enc.head[0].out_features == 4096 and enc.head[3].out_features == 128
    with torch.no_grad():
        y = enc(torch.rand(2, 3, 64, 48))
    assert y.shape == (2, 128) and torch.allclose(y.norm(dim=1), torch.ones(2), atol=1e-5)
    # bottleneck inner width is twice ResNet-50's: first block 3x3 conv has 128 channels
    first = enc.backbone.stages[0][0]
    assert isinstance(enc.backbone, WideResNet50_2) and first.conv2.in_channels == 128


def test_patches_to_tensor_scales_and_validates():
    p = np.full((2, 64, 48, 3), 255, dtype=np.uint8)
    p[0, 0, 0] = (0, 51, 255)
    t = patches_to_tensor(p)
    assert t.shape == (2, 3, 64, 48) and t.max() == 1.0
    assert t[0, :, 0, 0].tolist() == pytest.approx([0.0, 0.2, 1.0])
    with pytest.raises(ConfigError, match=r"shape \(N, 64, 48, 3\)"):
        patches_to_tensor(np.zeros((2, 48, 64, 3), dtype=np.uint8))
    with pytest.raises(ConfigError, match="uint8"):
        patches_to_tensor(np.zeros((2, 64, 48, 3), dtype=np.float32))


def test_unknown_backbone_and_kind():
    with pytest.raises(ConfigError, match="unknown backbone 'resnet'"):
        PatchEncoder("resnet")
    with pytest.raises(ConfigError, match="unknown model kind 'triplet'"):
        build_head("triplet", 3, 8)


def test_estimate_mean_directions_is_normalised_class_sum():
    emb = F.normalize(torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [-1.0, 0.0]]), dim=1)
    means = estimate_mean_directions(emb, torch.tensor([0, 0, 1, 2]), 3)
    s = 1 / math.sqrt(2)
    assert torch.allclose(means, torch.tensor([[s, s], [1.0, 0.0], [-1.0, 0.0]]))
    with pytest.raises(ValueError, match="class index 3 has no training sample"):
        estimate_mean_directions(emb, torch.tensor([0, 0, 1, 2]), 4)


def test_vmf_loss_is_eq7_and_means_are_not_parameters():
    torch.manual_seed(0)
    head = VMFHead(4, 3, kappa=15.0)
    assert list(head.parameters()) == [] and "means" in head.state_dict()
    head.set_means(F.normalize(torch.randn(4, 3), dim=1))
    x = F.normalize(torch.randn(6, 3), dim=1)
    y = torch.tensor([0, 1, 2, 3, 0, 1])
    logits = 15.0 * x @ head.means.t()
    expected = -(logits[torch.arange(6), y] - torch.logsumexp(logits, dim=1)).mean()
    assert torch.allclose(head(x, y), expected)


def test_arcface_adds_margin_to_target_angle_only():
    torch.manual_seed(0)
    head = ArcFaceHead(3, 4, scale=30.0, margin=0.5)
    x = F.normalize(torch.randn(5, 4), dim=1)
    x[4] = -F.normalize(head.weight.detach()[1], dim=0)  # theta = pi for its label: the fallback branch
    y = torch.tensor([0, 1, 2, 0, 1])
    with torch.no_grad():
        cos = head.cosine(x)
        logits = head.logits(x, y)
    theta = torch.acos(cos.clamp(-1, 1))
    assert float(theta[4, 1]) + 0.5 > math.pi
    for i in range(5):
        for j in range(3):
            if j == y[i]:
                t = float(theta[i, j])
                want = math.cos(t + 0.5) if t + 0.5 < math.pi else float(cos[i, j]) - math.sin(0.5) * 0.5
                assert float(logits[i, j]) == pytest.approx(30.0 * want, abs=1e-3)
            else:
                assert float(logits[i, j]) == pytest.approx(30.0 * float(cos[i, j]), abs=1e-5)
    with pytest.raises(ConfigError, match="margin"):
        ArcFaceHead(3, 4, margin=2.0)


def test_reid_model_needs_two_classes():
    with pytest.raises(ConfigError, match="at least 2 identities"):
        ReidModel("vmf", "small", 16, 1)
