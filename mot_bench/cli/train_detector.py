"""``mot-bench train --model detector``: the centre-heatmap pedestrian detector on a tracking fold.

Learns on the fold's learning videos (every ``--frame-step``-th annotated frame, one augmented crop each),
scores AP@0.5 on every ``--val-step``-th frame of its validation videos after each epoch and keeps the best
epoch. Writes ``DIR/model.pt``, ``DIR/config.json`` (with the command that reproduces it), ``DIR/history.json``
and, during training, ``DIR/resume.pt`` + ``DIR/best.pt`` (for ``--resume``). See mot_bench.centernet.train.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mot_bench.errors import ConfigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The detector-only options of ``mot-bench train``."""
    from mot_bench.centernet.settings import DetectorSettings

    d = DetectorSettings()
    g = p.add_argument_group("detector (--model detector)")
    g.add_argument("--frame-step", type=int, default=d.frame_step, metavar="N",
                   help=f"train on every N-th annotated frame of the learning videos, offset by the epoch (default {d.frame_step})")
    g.add_argument("--crop", default=f"{d.crop_height}x{d.crop_width}", metavar="HxW",
                   help=f"training crop in pixels, multiples of 16 (default {d.crop_height}x{d.crop_width})")
    g.add_argument("--input-size", default=d.input_size, metavar="WxH",
                   help="working resolution: every frame scaled, aspect kept, to fit WxH before training and when "
                        f"detecting (the checkpoint records it), or native (default {d.input_size}, the embedded "
                        "benchmark's frame size)")
    g.add_argument("--val-step", type=int, default=d.val_step, metavar="N",
                   help=f"validate on every N-th annotated frame of the validation videos (default {d.val_step})")
    g.add_argument("--no-augment", action="store_true", help="no scale / flip / colour augmentation (centre crops)")
    g.add_argument("--no-ema", action="store_true",
                   help="validate and keep the raw weights, not their moving average (mot_bench.training.ema)")
    g.add_argument("--precision", choices=("bf16", "fp32"), default=d.precision,
                   help="forward pass under bfloat16 autocast (about 3x faster on CPUs with AVX-512 BF16/AMX; the "
                        f"loss and the weights stay float32) or all float32 (default {d.precision})")


def _parse_crop(text: str) -> tuple[int, int]:
    try:
        h, w = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--crop must be HxW in pixels (e.g. 256x384), got {text!r}") from None
    return h, w


def settings_from_args(args: argparse.Namespace) -> Any:
    from mot_bench.centernet.settings import DetectorSettings

    h, w = _parse_crop(args.crop)
    return DetectorSettings(  # the schedule options left out (None) take the detector's SCHEDULE_DEFAULTS
        epochs=args.epochs, batch_size=args.batch_size, lr=args.lr, lr_step=args.lr_step, lr_gamma=args.lr_gamma,
        seed=args.seed, threads=args.threads, device=args.device, frame_step=args.frame_step, crop_height=h,
        crop_width=w, val_step=args.val_step, augment=not args.no_augment, precision=args.precision,
        ema=not args.no_ema, input_size=args.input_size,
    ).check()


def canonical_command(args: argparse.Namespace, s: Any, out: Path) -> str:
    from mot_bench.cli.train_common import finish_command

    parts = ["mot-bench", "train", "--model", "detector", "--dataset", args.dataset, "--fold", str(args.fold),
             "--epochs", str(s.epochs), "--batch-size", str(s.batch_size), "--lr", f"{s.lr:g}",
             "--lr-step", str(s.lr_step), "--lr-gamma", f"{s.lr_gamma:g}", "--seed", str(s.seed),
             "--threads", str(s.threads), "--frame-step", str(s.frame_step), "--crop", f"{s.crop_height}x{s.crop_width}",
             "--val-step", str(s.val_step), "--precision", s.precision, "--input-size", s.input_size]
    if not s.augment:
        parts.append("--no-augment")
    if not s.ema:
        parts.append("--no-ema")
    return finish_command(parts, s, args, out)


def main(args: argparse.Namespace) -> int:
    """Train one tracking fold (``args.fold``); several folds are ``mot-bench train``'s jobs."""
    from mot_bench.data.specs import worker_dataset

    if args.protocol not in (None, "tracking"):
        raise ConfigError(f"--model detector trains on a tracking fold; --protocol {args.protocol} does not apply")
    if getattr(args, "vos", False):
        raise ConfigError("--vos needs --model vmf (VOS is built on the vMF head), got --model detector")
    settings_from_args(args)  # bad settings fail before the dataset loads
    return train_fold(vars(args), int(args.fold), worker_dataset(args.dataset))


def _fold_out(args: dict[str, Any], fold: int) -> Path:
    """``--out DIR`` (``mot-bench train`` gives each of several folds ``DIR/fold<K>``); default
    ``runs/train/detector-fold<K>``."""
    return Path(args["out"]) if args.get("out") else Path("runs") / "train" / f"detector-fold{fold}"


def train_fold(options: dict[str, Any], fold: int, dataset: Any) -> int:
    """Train tracking fold ``fold``; lines of several folds start with ``fold K:``."""
    from mot_bench.cli.train_common import check_tracking_fold, dataset_meta, report_trained
    from mot_bench.data.splits import tracking_split
    from mot_bench.centernet.train import train_detector

    args = argparse.Namespace(**{**options, "fold": fold})
    prefix = f"fold {fold}: " if options.get("several") else ""
    s = settings_from_args(args)
    out = _fold_out(options, fold)
    check_tracking_fold(fold, dataset)  # the one check every trainer uses (official split files count)
    split = tracking_split(dataset, fold)
    validation = [] if args.no_validation else list(split.validation)
    print(f"{prefix}tracking fold {fold} of {dataset.spec}: {len(split.learning)} learning videos, "
          f"{len(validation)} validation videos", file=sys.stderr)
    meta = dataset_meta(dataset)
    extra = {"model": "detector", "dataset": dataset.spec, "fold": int(fold), "protocol_task": "tracking",
             "split_protocol": split.protocol, "command": canonical_command(args, s, out), "dataset_meta": meta}

    def log(line: str) -> None:
        from tqdm import tqdm

        tqdm.write(prefix + line, file=sys.stderr)

    result = train_detector(s, dataset, list(split.learning), validation, out, resume=args.resume,
                            extra_config=extra, progress=not args.no_progress, log=log)
    if prefix:
        print(prefix, end="")
    return report_trained(result.config, out)
