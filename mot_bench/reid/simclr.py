"""SimCLR training (Chen et al. 2020; thesis 2.6): a patch encoder learned from unlabelled patches by contrast.

The model, the seeded two-view augmentation and the NT-Xent loss are :mod:`mot_bench.reid.simclr_model`
(re-exported here); the epochs, determinism, files and resume are the shared loop of :mod:`mot_bench.training.loop`,
so a SimCLR run is seeded, checkpointed and resumed exactly as a vMF / ArcFace one. Each batch of N patches gives
2N views (two draws of the augmentation from the epoch's generator, in that order).

Temperature: default 0.5, SimCLR's setting for CIFAR-10 (small images, batch 512); its ImageNet default is
0.1 with batch 4096. Optimiser: Adam with the step schedule of the supervised trainer (not LARS), see
``DEFAULT_SCHEDULE``.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar, Mapping

import numpy as np
import torch

from mot_bench.errors import ConfigError
from mot_bench.provenance import library_versions
from mot_bench.reid.checkpoint import FORMAT, FORMAT_VERSION, finish_training
from mot_bench.reid.defaults import BACKBONES, SIMCLR_COLOR_STRENGTH, SIMCLR_CROP_MIN_SCALE
from mot_bench.reid.defaults import SIMCLR_SCHEDULE as DEFAULT_SCHEDULE
from mot_bench.reid.defaults import SIMCLR_TEMPERATURE as DEFAULT_TEMPERATURE
from mot_bench.reid.evaluate import evaluate_model, format_percent
from mot_bench.training.loop import Log, TrainResult, Training, epoch_generator, fit, stderr_log, train_epoch
from mot_bench.reid.models import patches_to_tensor
from mot_bench.training.schedule import Schedule, embedding_check, fill_schedule, raise_first_failure, schedule_checks
from mot_bench.reid.simclr_model import (
    BLUR_P, BLUR_SIGMA_224, CROP_RATIO, FLIP_P, GREY_P, GREY_WEIGHTS, JITTER_P, KIND, NO_IDENTITIES, AugmentSettings,
    ProjectionHead, SimCLRModel, _color_jitter, _gaussian_blur, _jitter_op, _resized_crop_and_flip, nt_xent,
    simclr_augment,
)

# The SimCLR API under one name: training (here) and the model side (re-exported from simclr_model).
__all__ = [
    "BLUR_P", "BLUR_SIGMA_224", "CROP_RATIO", "DEFAULT_SCHEDULE", "DEFAULT_TEMPERATURE", "FLIP_P", "GREY_P",
    "GREY_WEIGHTS", "JITTER_P", "KIND", "NO_IDENTITIES", "RESUME_KEYS", "AugmentSettings", "ProjectionHead",
    "SimCLRModel", "SimCLRSettings", "_color_jitter", "_gaussian_blur", "_jitter_op", "_resized_crop_and_flip",
    "nt_xent", "simclr_augment", "train_simclr",
]


# ----------------------------------------------------------------------------------------------- training
@dataclass
class SimCLRSettings(Schedule):
    """Everything that decides the trained weights: the shared schedule (batch 128; ``None`` epochs and learning
    rates take ``DEFAULT_SCHEDULE``) and SimCLR's own fields."""

    SCHEDULE_DEFAULTS: ClassVar[Mapping[str, Any]] = {"batch_size": 128}

    backbone: str = "small"
    embedding_dim: int = 128
    projection_dim: int = 128
    projection_hidden: int = 256
    temperature: float = DEFAULT_TEMPERATURE
    crop_min_scale: float = SIMCLR_CROP_MIN_SCALE
    color_strength: float = SIMCLR_COLOR_STRENGTH
    blur: bool = True
    model: str = KIND

    def resolved(self) -> "SimCLRSettings":
        """Validate and fill ``None`` fields from ``DEFAULT_SCHEDULE``."""
        if self.backbone not in BACKBONES:
            raise ConfigError(f"--backbone must be one of {', '.join(BACKBONES)}, got {self.backbone!r}")
        out = fill_schedule(self, DEFAULT_SCHEDULE)
        checks = schedule_checks(out, "each patch needs negatives") + [
            embedding_check(out),
            (out.model == KIND, f"SimCLRSettings.model must be {KIND!r}"),
            (out.temperature > 0 and math.isfinite(out.temperature), f"--temperature must be positive, got {out.temperature}"),
        ]
        raise_first_failure(checks)
        out.augment()
        return out

    def augment(self) -> AugmentSettings:
        return AugmentSettings(self.crop_min_scale, self.color_strength, self.blur).check()


# Settings that must agree between an interrupted run and its --resume (epochs may grow).
RESUME_KEYS = ("model", "backbone", "embedding_dim", "projection_dim", "projection_hidden", "temperature",
               "crop_min_scale", "color_strength", "blur", "batch_size", "lr", "lr_step", "lr_gamma", "weight_decay",
               "seed", "dataset", "fold", "protocol_task", "patch_source", "per_identity", "num_train_patches")


def train_simclr(
    settings: SimCLRSettings,
    patches: np.ndarray,
    out_dir: str | Path,
    validation: tuple[Any, Any] | None = None,
    resume: bool = False,
    extra_config: dict[str, Any] | None = None,
    progress: bool = True,
    log: Log = stderr_log,
) -> TrainResult:
    """Train on unlabelled uint8 patches (N, 64, 48, 3); same files as the supervised trainer (no identities).

    ``validation`` (gallery, query) PatchSets, when given, are scored after every epoch (labels are used
    only there).
    """
    s = settings.resolved()
    out_dir = Path(out_dir)
    x_all = np.asarray(patches)
    patches_to_tensor(x_all[:1])  # shape / dtype check before any work
    if len(x_all) < 2:
        raise ConfigError(f"SimCLR needs at least 2 training patches, got {len(x_all)}")
    config: dict[str, Any] = {
        **asdict(s), **(extra_config or {}), "num_train_patches": int(len(x_all)),
        "versions": library_versions(), "format": FORMAT, "format_version": FORMAT_VERSION,
        "schedule": "Adam; lr x lr_gamma every lr_step epochs (StepLR)", "loss": "NT-Xent",
    }

    def build(device: torch.device) -> Training:
        model = SimCLRModel(s.backbone, s.embedding_dim, s.projection_dim, s.projection_hidden).to(device)
        optimizer = torch.optim.Adam(model.parameters(), lr=s.lr, weight_decay=s.weight_decay)
        scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=s.lr_step, gamma=s.lr_gamma)
        return Training(model, optimizer, scheduler)

    def run_epoch(training: Training, epoch: int) -> dict[str, Any]:
        return _run_epoch(training, s, epoch, x_all, validation, progress, log)

    return fit(out_dir, config, build, run_epoch, epochs=s.epochs, seed=s.seed, threads=s.threads, device=s.device,
               resume=resume, resume_keys=RESUME_KEYS, defaults=asdict(SimCLRSettings()), finish=finish_training,
               log=log)


def _run_epoch(training: Training, s: SimCLRSettings, epoch: int, x_all: np.ndarray,
               validation: tuple[Any, Any] | None, progress: bool, log: Log) -> dict[str, Any]:
    """One pass over the patches in shuffled batches of N -> 2N views; then optional validation."""
    t0 = time.perf_counter()
    gen = epoch_generator(s.seed, epoch)
    aug = s.augment()
    model = training.model
    device = next(model.parameters()).device

    def batch_loss(idx: torch.Tensor) -> torch.Tensor:
        x = patches_to_tensor(x_all[idx.numpy()])
        v1, v2 = simclr_augment(x, gen, aug), simclr_augment(x, gen, aug)  # on CPU: seeded draws
        return model.loss(v1.to(device), v2.to(device), s.temperature)

    record = train_epoch(training, epoch=epoch, epochs=s.epochs, n=len(x_all), batch_size=s.batch_size,
                         generator=gen, batch_loss=batch_loss, progress=progress)
    line = f"epoch {epoch + 1}/{s.epochs} loss {record['loss']:.4f}"
    if validation is not None:
        scores = evaluate_model(model, np.zeros(0, dtype=np.int64), validation[0], validation[1])
        record.update(scores)
        line += (f"  val mAP {format_percent(scores['mAP'])} Rank-1 {format_percent(scores['Rank-1'])}"
                 f" Rank-20 {format_percent(scores['Rank-20'])}")
    record["seconds"] = time.perf_counter() - t0
    log(line + f"  ({record['seconds']:.1f} s)")
    return record
