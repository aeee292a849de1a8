"""Training the centre-heatmap detector on a tracking fold's learning videos, validated every epoch.

Runs on the loop every trainer shares (:func:`mot_bench.training.loop.fit`), as the re-ID ones do: torch seeded
and deterministic kernels on a fixed thread count (recorded; another thread count may give other weights),
every random draw from a generator seeded by (seed, epoch, sample), and after every epoch ``resume.pt``
(weights, optimiser, scheduler, RNG, history) + ``history.json``, so ``--resume`` after Ctrl-C or a kill
finishes with the weights an uninterrupted run gets. The epoch with the best validation AP@0.5 is kept
(``best.pt`` while training, ``model.pt`` at the end), as the thesis keeps its best YOLO epoch.

Schedule: Adam (CenterNet trains with Adam), lr 2e-3 from scratch (CenterNet's 1.25e-4 at batch 32 is for
ImageNet-initialised backbones; on fold 0, 1e-3 gave 23 % validation AP after 2 epochs), x0.1 after epoch 36 of 48
(CenterNet drops it 10x at about 2/3 and 6/7 of training), all float32. 48 epochs, not the first 24: fold 0's test
AP@0.5 went from 76.7 % to 81.05 %, and every fold's validation AP rose by 4.5-7.6 points; that costs about an hour
a fold at 1 thread on 2 shared CPU cores (see README "Detection").
"""
from __future__ import annotations

import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from mot_bench.data.sequence import Dataset
from mot_bench.centernet import data as D
from mot_bench.centernet.resolution import parse_input_size, to_working
from mot_bench.centernet.settings import RESUME_KEYS, DetectorSettings
from mot_bench.centernet.checkpoint import BEST, FORMAT, FORMAT_VERSION, load_weights, save_checkpoint, save_weights
from mot_bench.training.ema import WeightAverage
from mot_bench.metrics.detection import frames_ap
from mot_bench.centernet.loss import detection_loss
from mot_bench.centernet.model import STRIDE, CenterNetSmall
from mot_bench.centernet.predict import Predictor
from mot_bench.centernet.targets import BatchTargets, encode
from mot_bench.errors import ConfigError
from mot_bench.io import write_json_atomic
from mot_bench.provenance import library_versions
from mot_bench.training.checkpoint import HISTORY
from mot_bench.training.loop import Log, Training, TrainResult, epoch_generator, fit, resolve_device, stderr_log

def native_bfloat16() -> bool:
    """Whether oneDNN runs bfloat16 natively on this CPU (AVX512-BF16 or AMX). Without it, bf16 autocast is
    emulated: on an AVX2-only AMD EPYC a batch-16 step took 11.6 s in bf16 against 0.94 s in float32 (BENCHMARKS.md)."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # a private probe: a build without it gets no warning, not a crash
        return True


def bf16_warning(s: DetectorSettings, device: torch.device) -> str | None:
    """The line to print when the settings ask for bf16 on a CPU that can only emulate it (not switched silently:
    float32 trains other weights)."""
    if s.precision != "bf16" or device.type != "cpu" or native_bfloat16():
        return None
    return ("mot-bench: warning: this CPU has no native bfloat16 (AVX512-BF16 / AMX), so --precision bf16 runs "
            "emulated, about 10x slower than --precision fp32 (the default) here")


def batch_targets(dataset: Dataset, refs: list[D.FrameRef], frames: list[np.ndarray], indices: list[int],
                  s: DetectorSettings, epoch: int, scales: list[float] | None = None) -> tuple[torch.Tensor, BatchTargets]:
    """Images (B, 3, h, w), channels-last (oneDNN's fast layout for CPU convolutions), and their targets;
    ``frames[i]`` is the decoded frame of ``refs[i]`` at the working size, ``scales[i]`` its scale (default 1)."""
    images, targets = [], []
    for i in indices:
        ref = refs[i]
        seq = dataset[ref.sequence]
        rng = D.sample_generator(s.seed, epoch, i)
        boxes = D.gt_boxes(seq, ref.frame)
        if scales is not None and scales[i] != 1.0:
            boxes = boxes * scales[i]
        crop, boxes = D.augmented_crop(frames[i], boxes, (s.crop_height, s.crop_width), rng, s.augment)
        images.append(crop)
        targets.append(encode(boxes, crop.shape[:2]))
    x = torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).to(torch.float32).div_(255.0)
    return x.contiguous(memory_format=torch.channels_last), BatchTargets.collate(targets)


class Validation:
    """The fold's validation frames (every ``val_step``-th annotated frame), rendered once and kept."""

    def __init__(self, dataset: Dataset, names: list[str], step: int, input_size: tuple[int, int] | None = None) -> None:
        self.dataset, self.input_size = dataset, input_size
        self.frames = {n: D.annotated_frames(dataset[n], step) for n in names}
        self._images: dict[str, list[np.ndarray]] = {}
        self._scales: dict[str, float] = {}

    def __len__(self) -> int:
        return sum(len(v) for v in self.frames.values())

    def ap(self, model: CenterNetSmall) -> dict[str, Any]:
        """AP@0.5 in the frames' own pixels. The frames are kept at the working size (scaled once, not every epoch,
        and a 4K validation set takes what a 640x360 one does); the predictor then runs them as they are."""
        if not self._images:
            for name, numbers in self.frames.items():
                scaled = [to_working(self.dataset[name].frame(f), self.input_size) for f in numbers]
                self._images[name] = [image for image, _ in scaled]
                self._scales[name] = scaled[0][1] if scaled else 1.0
        return frames_ap(self.dataset, self.frames, Predictor(model), images=self._images, scales=self._scales)


def train_detector(s: DetectorSettings, dataset: Dataset, learning: list[str], validation: list[str] | None,
                   out_dir: str | Path, resume: bool = False, extra_config: dict[str, Any] | None = None,
                   progress: bool = True, log: Log = stderr_log) -> TrainResult:
    """Train on :func:`mot_bench.training.loop.fit` (the loop, determinism, ``resume.pt`` + ``history.json`` every
    epoch, the exact resume); this trainer adds the detector's epoch, its EMA weights (carried in ``resume.pt``),
    ``best.pt`` whenever the validation AP is the best so far, and ``model.pt`` (best epoch) + ``config.json``."""
    s.check()
    out_dir = Path(out_dir)
    if not learning:
        raise ConfigError("the fold has no learning videos")
    for name in learning + (validation or []):
        if dataset[name].gt is None:
            raise ConfigError(f"sequence {name!r} has no ground truth; the detector trains on annotated videos")
    config: dict[str, Any] = {
        **asdict(s), **(extra_config or {}), "learning": list(learning), "validation": list(validation or []),
        "stride": STRIDE, "versions": library_versions(),
        "schedule": "Adam; lr x lr_gamma every lr_step epochs (StepLR)",
    }
    working = parse_input_size(s.input_size)
    val = Validation(dataset, list(validation), s.val_step, working) if validation else None
    warning = bf16_warning(s, resolve_device(s.device))
    if warning:
        log(warning)

    built: list[Training] = []

    def build(device: torch.device) -> Training:
        model = CenterNetSmall(s.width).to(device).to(memory_format=torch.channels_last)
        optimizer = torch.optim.Adam(model.parameters(), lr=s.lr, weight_decay=s.weight_decay)
        scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=s.lr_step, gamma=s.lr_gamma)
        built.append(Training(model, optimizer, scheduler, {"ema": WeightAverage(model)} if s.ema else {}))
        return built[0]

    def kept() -> torch.nn.Module:
        """The weights validated and kept: the EMA's when there is one."""
        ema = built[0].extra.get("ema")
        return ema.model if ema is not None else built[0].model

    def run_epoch(training: Training, epoch: int) -> dict[str, Any]:
        return _run_epoch(training.model, training.optimizer, training.scheduler, s, dataset, learning, epoch, val,
                          progress, log, training.extra.get("ema"))

    def keep_best(training: Training, history: list[dict[str, Any]]) -> None:
        if val is not None and history[-1]["AP"] >= max(h["AP"] for h in history):  # ties: the later epoch
            save_weights(out_dir / BEST, kept())

    finished: list[TrainResult] = []

    def finish(out_dir: Path, model: torch.nn.Module, config: dict[str, Any], history: list[dict[str, Any]]) -> None:
        finished.append(_finish(out_dir, kept(), config, history, val is not None))

    fit(out_dir, config, build, run_epoch, epochs=s.epochs, seed=s.seed, threads=s.threads, device=s.device,
        resume=resume, resume_keys=RESUME_KEYS, defaults={}, finish=finish, after_epoch=keep_best, log=log)
    return finished[0]


def _run_epoch(model: CenterNetSmall, optimizer: torch.optim.Optimizer, scheduler: Any, s: DetectorSettings,
               dataset: Dataset, learning: list[str], epoch: int, val: Validation | None, progress: bool,
               log: Log, ema: WeightAverage | None = None) -> dict[str, Any]:
    t0 = time.perf_counter()
    refs = D.frame_refs(dataset, learning, s.frame_step, epoch)
    frames, scales = D.decode_in_order(dataset, refs, parse_input_size(s.input_size))
    perm = torch.randperm(len(refs), generator=epoch_generator(s.seed, epoch)).tolist()
    batches = [perm[i:i + s.batch_size] for i in range(0, len(perm), s.batch_size)]
    if len(batches) > 1 and len(batches[-1]) < 2:
        batches.pop()  # batch norm needs two samples
    lr = float(optimizer.param_groups[0]["lr"])
    device = next(model.parameters()).device
    model.train()
    sums = {"loss": 0.0, "heatmap": 0.0, "box": 0.0}
    bar = tqdm(batches, desc=f"epoch {epoch + 1}/{s.epochs}", unit="batch", file=sys.stderr, disable=not progress,
               leave=False)
    for n, idx in enumerate(bar, 1):
        x, targets = batch_targets(dataset, refs, frames, idx, s, epoch, scales)
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=s.precision == "bf16"):
            out = model(x.to(device))
        loss, parts = detection_loss(*out, targets.to(device))  # in float32 (the loss casts the outputs)
        if not torch.isfinite(loss):
            raise ConfigError(f"training diverged at epoch {epoch + 1} (loss {float(loss)}); lower --lr")
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        if ema is not None:
            ema.update(model)
        sums["loss"] += loss.item()
        for k, v in parts.items():
            sums[k] += v
        bar.set_postfix(loss=f"{sums['loss'] / n:.3f}")
    scheduler.step()
    record: dict[str, Any] = {"epoch": epoch + 1, "lr": lr, "frames": len(refs),
                              **{k: v / max(len(batches), 1) for k, v in sums.items()}}
    record["train_seconds"] = time.perf_counter() - t0
    line = (f"epoch {epoch + 1}/{s.epochs} loss {record['loss']:.4f} (heatmap {record['heatmap']:.4f}, "
            f"box {record['box']:.3f})")
    if val is not None:
        t1 = time.perf_counter()
        scores = val.ap(ema.model if ema is not None else model)
        record.update({"AP": scores["AP"], "Precision": scores["Precision"], "Recall": scores["Recall"]})
        record["val_seconds"] = time.perf_counter() - t1
        line += f"  val AP@0.5 {100 * scores['AP']:.2f}%"
        model.train()
    record["seconds"] = time.perf_counter() - t0
    log(line + f"  ({record['seconds']:.0f} s)")
    return record


def _finish(out_dir: Path, model: torch.nn.Module, config: dict[str, Any], history: list[dict[str, Any]],
            validated: bool) -> TrainResult:
    """``model.pt`` = the best validation epoch (the last one without validation) + ``config.json``."""
    config["train_seconds"] = float(sum(h["seconds"] for h in history))
    if validated and history:
        best = max(history, key=lambda h: (h["AP"], h["epoch"]))
        config["best_epoch"] = int(best["epoch"])
        config["validation"] = {"AP": best["AP"], "Precision": best["Precision"], "Recall": best["Recall"]}
        weights = load_weights(out_dir / BEST)
        model.load_state_dict(weights)
    else:
        config["best_epoch"] = len(history)
        weights = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    save_checkpoint(out_dir, weights, config)
    write_json_atomic(out_dir / HISTORY, history)
    return TrainResult(model.eval(), {**config, "format": FORMAT, "format_version": FORMAT_VERSION}, history)
