"""Training the re-ID encoder: the vMF learning algorithm (thesis algorithm 1) and the ArcFace baseline.

vMF, algorithm 1: (a) estimate every identity's mean direction from the embeddings of *all* its
training patches (eq. 8; eval mode, no augmentation) -- the first time from the untrained network --
then (b) train the CNN for one epoch with those means fixed (eq. 7, Adam); repeat. The means are
re-estimated after every epoch, so the saved means always belong to the saved weights.
ArcFace trains its class weights by gradient with the same backbone, batches and schedule.
With ``vos`` (vMF only; thesis algorithm 2, :mod:`mot_bench.reid.vos`) every iteration of (b) also pushes the
batch's embeddings into per-identity queues and, after the warm-up, adds gamma x the novelty loss of virtual
outliers sampled from the queues' Gaussians (eq. 16); the queues are part of ``resume.pt``.

Determinism, epochs, files and resume are the loop shared with SimCLR (:mod:`mot_bench.training.loop`):
``torch.manual_seed(seed)`` before the model is built, deterministic algorithms on, a fixed thread count
(recorded in the config; results may differ with another thread count), and one ``torch.Generator`` per epoch
seeded from (seed, epoch) for shuffling and augmentation. ``resume.pt`` (after every epoch) holds weights,
optimiser, scheduler and RNG states (and the VOS queues): a resumed run ends with the same weights as an
uninterrupted one.

Schedules (``DEFAULT_SCHEDULES``): ``wrn50_2`` follows thesis 6.2.1.3 (50 epochs, batch 64, Adam,
lr 0.2 halved every 25 epochs -- as written; an unusually large Adam rate, override with --lr);
``small`` uses Adam lr 1e-3 halved every 4 epochs for 12 epochs: on the synthetic benchmark (8.3k
patches, 60 identities) the vMF training loss flattens by epoch ~10 at a constant 1e-3 (chosen from the
training loss only, not from validation scores); about 1 min per epoch on 2 free CPU cores.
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
from mot_bench.reid import vos as vos_lib
from mot_bench.reid.augment import augment_batch
from mot_bench.provenance import library_versions
from mot_bench.reid.checkpoint import FORMAT, FORMAT_VERSION, finish_training
from mot_bench.reid.defaults import BACKBONES, DEFAULT_SCHEDULES
from mot_bench.reid.evaluate import PatchesLike, evaluate_model, format_percent
from mot_bench.training.loop import Log, TrainResult, Training, epoch_generator, fit, stderr_log, train_epoch
from mot_bench.reid.losses import MODEL_KINDS, estimate_mean_directions
from mot_bench.reid.models import ReidModel, embed_patches, patches_to_tensor
from mot_bench.training.schedule import Schedule, embedding_check, fill_schedule, raise_first_failure, schedule_checks

# Settings that must agree between an interrupted run and its --resume (epochs may grow).
_RESUME_KEYS = ("model", "backbone", "embedding_dim", "kappa", "arcface_scale", "arcface_margin", "batch_size",
                "lr", "lr_step", "lr_gamma", "weight_decay", "seed", "flip", "jitter", "identities", "dataset", "fold",
                "per_identity", "num_train_patches", "vos", "vos_queue", "vos_samples", "vos_epsilon", "vos_gamma",
                "vos_warmup", "vos_head_lr_factor")


@dataclass
class TrainSettings(Schedule):
    """Everything that decides the trained weights: the shared schedule (batch 64; ``None`` epochs and learning rates
    take the backbone's) and the encoder's own fields."""

    SCHEDULE_DEFAULTS: ClassVar[Mapping[str, Any]] = {"batch_size": 64}

    model: str = "vmf"
    backbone: str = "small"
    embedding_dim: int = 128
    kappa: float = 15.0
    arcface_scale: float = 30.0
    arcface_margin: float = 0.5
    flip: bool = True
    jitter: float = 0.2
    # Virtual Outlier Synthesis (thesis 6.1, algorithm 2; mot_bench.reid.vos), vMF only.
    vos: bool = False
    vos_queue: int = vos_lib.DEFAULT_QUEUE
    vos_samples: int = vos_lib.DEFAULT_SAMPLES
    vos_epsilon: float = vos_lib.DEFAULT_EPSILON_TWO_DATASETS
    vos_gamma: float = vos_lib.DEFAULT_GAMMA
    vos_warmup: int = vos_lib.DEFAULT_WARMUP
    vos_head_lr_factor: float = vos_lib.DEFAULT_HEAD_LR_FACTOR

    def resolved(self) -> "TrainSettings":
        """Validate and fill ``None`` fields from ``DEFAULT_SCHEDULES``."""
        if self.model not in MODEL_KINDS:
            raise ConfigError(f"--model must be one of {', '.join(MODEL_KINDS)}, got {self.model!r}")
        if self.backbone not in BACKBONES:
            raise ConfigError(f"--backbone must be one of {', '.join(BACKBONES)}, got {self.backbone!r}")
        out = fill_schedule(self, DEFAULT_SCHEDULES[self.backbone])
        checks = schedule_checks(out, "batch norm") + [
            embedding_check(out),
            (out.kappa > 0, f"--kappa must be positive, got {out.kappa}"),
            (0 <= out.jitter < 1, f"jitter must be in [0, 1), got {out.jitter}"),
        ]
        if out.vos:
            checks += [
                (out.model == "vmf", f"--vos needs --model vmf (VOS is built on the vMF head), got --model {out.model}"),
                (out.vos_queue >= 2, f"--vos-queue must be >= 2 (a covariance needs 2 samples), got {out.vos_queue}"),
                (out.vos_samples >= 1, f"--vos-samples must be >= 1, got {out.vos_samples}"),
                (0 < out.vos_epsilon < 1, f"--vos-epsilon must be in (0, 1), got {out.vos_epsilon}"),
                (out.vos_gamma > 0 and math.isfinite(out.vos_gamma), f"--vos-gamma must be a positive number, got {out.vos_gamma}"),
                (out.vos_warmup >= 0, f"--vos-warmup must be >= 0 epochs, got {out.vos_warmup}"),
                (out.vos_head_lr_factor > 0, f"vos_head_lr_factor must be positive, got {out.vos_head_lr_factor}"),
            ]
        raise_first_failure(checks)
        return out


def class_labels(pids: np.ndarray) -> tuple[list[int], np.ndarray]:
    """Sorted identity list (class index -> pid) and the class index of each sample."""
    pids = np.asarray(pids).reshape(-1)
    identities, labels = np.unique(pids, return_inverse=True)
    return [int(p) for p in identities], labels.astype(np.int64)


def _refresh_means(model: ReidModel, x_all: np.ndarray, labels: torch.Tensor) -> float:
    """Eq. 8 with the current network; returns how far the means moved (1 - mean cosine)."""
    emb = embed_patches(model.encoder, x_all)
    new = estimate_mean_directions(emb, labels, model.head.means.shape[0])
    shift = float(1.0 - (new * model.head.means.cpu()).sum(dim=1).mean())
    model.head.set_means(new)
    return shift


def train_model(
    settings: TrainSettings,
    train: PatchesLike,
    out_dir: str | Path,
    validation: tuple[PatchesLike, PatchesLike] | None = None,
    resume: bool = False,
    extra_config: dict[str, Any] | None = None,
    progress: bool = True,
    log: Log = stderr_log,
) -> TrainResult:
    """Train, writing ``resume.pt`` + ``history.json`` each epoch and ``model.pt`` + ``config.json`` at the end."""
    s = settings.resolved()
    out_dir = Path(out_dir)
    identities, labels_np = class_labels(train.pids)
    if len(identities) < 2:
        raise ConfigError(f"the learning split has {len(identities)} identity; training needs at least 2")
    x_all = np.asarray(train.patches)
    patches_to_tensor(x_all[:1])  # shape / dtype check before any work
    labels = torch.from_numpy(labels_np)
    config: dict[str, Any] = {
        **asdict(s), **(extra_config or {}), "identities": identities, "num_train_patches": int(len(labels_np)),
        "versions": library_versions(), "format": FORMAT, "format_version": FORMAT_VERSION,
        "schedule": "Adam; lr x lr_gamma every lr_step epochs (StepLR)",
    }

    def build(device: torch.device) -> Training:
        model = ReidModel(s.model, s.backbone, s.embedding_dim, len(identities), s.kappa, s.arcface_scale,
                          s.arcface_margin, vos=s.vos).to(device)
        optimizer = torch.optim.Adam(_param_groups(model, s), lr=s.lr, weight_decay=s.weight_decay)
        scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=s.lr_step, gamma=s.lr_gamma)
        extra = ({"vos_queues": vos_lib.ClassQueues.for_labels(labels, s.vos_queue, s.embedding_dim, len(identities),
                                                                device)} if s.vos else {})
        return Training(model, optimizer, scheduler, extra)

    def first_epoch(training: Training) -> None:
        if s.model == "vmf":
            _refresh_means(training.model, x_all, labels)  # algorithm 1, step (a) at epoch 0: untrained network

    def run_epoch(training: Training, epoch: int) -> dict[str, Any]:
        return _run_epoch(training, s, epoch, x_all, labels, validation, identities, progress, log)

    return fit(out_dir, config, build, run_epoch, epochs=s.epochs, seed=s.seed, threads=s.threads, device=s.device,
               resume=resume, resume_keys=_RESUME_KEYS, defaults=asdict(TrainSettings()), finish=finish_training,
               first_epoch=first_epoch, log=log)


def _param_groups(model: ReidModel, s: TrainSettings) -> Any:
    """All parameters at --lr; with VOS the uncertainty head's logistic layer at ``vos_head_lr_factor`` x --lr
    (it must follow the scale of -E as the encoder contracts; see vos.py)."""
    if model.vos_head is None:
        return model.parameters()
    logistic = list(model.vos_head.logistic.parameters())
    fast = {id(p) for p in logistic}
    return [{"params": [p for p in model.parameters() if id(p) not in fast]},
            {"params": logistic, "lr": s.lr * s.vos_head_lr_factor}]


def _run_epoch(training: Training, s: TrainSettings, epoch: int, x_all: np.ndarray, labels: torch.Tensor,
               validation: tuple[PatchesLike, PatchesLike] | None, identities: list[int], progress: bool,
               log: Log) -> dict[str, Any]:
    """One epoch of step (b) with fixed means (with VOS: algorithm 2 (b)), then step (a) for the next epoch,
    then validation."""
    t0 = time.perf_counter()
    gen = epoch_generator(s.seed, epoch)
    queues = training.extra.get("vos_queues")
    vos_gen = vos_lib.synthesis_generator(s.seed, epoch)
    vos_stats = vos_lib.EpochStats()
    keep = vos_lib.kept_per_identity(s.vos_epsilon, s.vos_samples) if queues is not None else 0
    model = training.model
    device = next(model.parameters()).device

    def batch_loss(idx: torch.Tensor) -> torch.Tensor:
        x = augment_batch(patches_to_tensor(x_all[idx.numpy()]), gen, s.flip, s.jitter)  # on CPU: seeded draws
        if queues is None:
            return model.loss(x.to(device), labels[idx].to(device))
        return vos_lib.vos_step_loss(model, x.to(device), labels[idx].to(device), queues, epoch >= s.vos_warmup,
                                     s.vos_samples, keep, s.vos_gamma, vos_gen, vos_stats)

    record = train_epoch(training, epoch=epoch, epochs=s.epochs, n=len(labels), batch_size=s.batch_size,
                         generator=gen, batch_loss=batch_loss, progress=progress)
    if s.model == "vmf":
        record["mean_shift"] = _refresh_means(model, x_all, labels)
    line = f"epoch {epoch + 1}/{s.epochs} loss {record['loss']:.4f}"
    if queues is not None:
        record.update(vos_stats.record())
        if record["vos_novelty_loss"] is not None:
            line += (f" (vMF {record['vmf_loss']:.4f}, novelty {record['vos_novelty_loss']:.4f}, head accuracy ID "
                     f"{format_percent(record['vos_id_accuracy'])} outliers {format_percent(record['vos_outlier_accuracy'])})")
        else:
            line += " (VOS warm-up: no synthesis yet)"
    if validation is not None:
        scores = evaluate_model(model, np.asarray(identities), validation[0], validation[1])
        record.update(scores)
        line += (f"  val mAP {format_percent(scores['mAP'])} Rank-1 {format_percent(scores['Rank-1'])}"
                 f" Rank-20 {format_percent(scores['Rank-20'])} MeanDirection {format_percent(scores['MeanDirection'])}")
    record["seconds"] = time.perf_counter() - t0
    log(line + f"  ({record['seconds']:.1f} s)")
    return record
