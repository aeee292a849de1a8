"""``mot-bench train --model simclr``: the self-supervised encoder (SimCLR) on any dataset spec.

Where the unlabelled patches come from (``--patch-source``, default ``gt`` when the dataset has ground truth,
else ``detector``):
- ``gt``: the GT crops of the fold, labels dropped: ``--protocol reid`` the re-ID fold's learning split (its
  gallery/query are scored after each epoch, the only use of labels), ``--protocol tracking`` the tracking
  fold's learning videos;
- ``detector``: crops of a detector's boxes every ``--every`` frames (``--detector``, default ``hog`` for a
  dataset without GT such as ``video:PATH``, ``oracle`` otherwise). On a labelled dataset only the learning
  videos of tracking fold ``--fold`` are used (``--protocol tracking``); a ``video:`` dataset has no folds.
Options that only the supervised models read (``--kappa``, ``--arcface-*``, ``--vos*``) are refused here only
where they would silently change nothing important (``--vos``).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mot_bench.cli.train_common import (
    check_per_identity, check_tracking_fold, dataset_meta, finish_command, report_trained,
)
from mot_bench.errors import ConfigError

PATCH_SOURCES = ("gt", "detector")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The SimCLR-only options of ``mot-bench train``."""
    from mot_bench.reid.detected import DEFAULT_EVERY
    from mot_bench.reid import defaults

    g = p.add_argument_group("SimCLR (--model simclr)")
    g.add_argument("--temperature", type=float, default=defaults.SIMCLR_TEMPERATURE, metavar="T",
                   help=f"NT-Xent temperature (default {defaults.SIMCLR_TEMPERATURE:g}, SimCLR's CIFAR-10 setting; ImageNet used 0.1)")
    g.add_argument("--crop-min-scale", type=float, default=defaults.SIMCLR_CROP_MIN_SCALE, metavar="A",
                   help=f"smallest random-crop area, as a fraction of the patch (default {defaults.SIMCLR_CROP_MIN_SCALE:g}; SimCLR 0.08)")
    g.add_argument("--color-strength", type=float, default=defaults.SIMCLR_COLOR_STRENGTH, metavar="S",
                   help=f"colour-jitter strength s (default {defaults.SIMCLR_COLOR_STRENGTH:g}; SimCLR 0.5 CIFAR, 1.0 ImageNet)")
    g.add_argument("--no-blur", action="store_true", help="no random Gaussian blur (SimCLR drops it for CIFAR)")
    g.add_argument("--patch-source", choices=PATCH_SOURCES, default=None,
                   help="gt: the fold's GT crops without labels (default when the dataset has GT); detector: crops of "
                        "--detector's boxes (default for a dataset without GT, e.g. video:PATH)")
    g.add_argument("--detector", default=None, metavar="NAME",
                   help="detector for --patch-source detector (default hog without GT, oracle with GT); implies it")
    g.add_argument("--detector-param", action="append", default=[], metavar="NAME=VALUE", help="detector hyper-parameter")
    g.add_argument("--every", type=int, default=DEFAULT_EVERY, metavar="N",
                   help=f"detector patches: every N-th frame (default {DEFAULT_EVERY})")


def canonical_command(args: argparse.Namespace, settings: Any, source: str, detector: str | None, out: Path) -> str:
    """The full command line (every setting explicit) that reproduces this run."""
    parts = ["mot-bench", "train", "--model", "simclr", "--dataset", args.dataset,
             "--protocol", args.protocol, "--fold", str(args.fold), "--backbone", settings.backbone,
             "--epochs", str(settings.epochs), "--batch-size", str(settings.batch_size), "--lr", f"{settings.lr:g}",
             "--lr-step", str(settings.lr_step), "--lr-gamma", f"{settings.lr_gamma:g}",
             "--temperature", f"{settings.temperature:g}", "--crop-min-scale", f"{settings.crop_min_scale:g}",
             "--color-strength", f"{settings.color_strength:g}", "--embedding-dim", str(settings.embedding_dim),
             "--seed", str(settings.seed), "--threads", str(settings.threads), "--patch-source", source]
    if not settings.blur:
        parts.append("--no-blur")
    if source == "gt":
        parts += ["--per-identity", str(args.per_identity)]
    else:
        parts += ["--detector", str(detector), "--every", str(args.every)]
        for pair in args.detector_param:
            parts += ["--detector-param", pair]
    return finish_command(parts, settings, args, out)


def _has_gt(dataset: Any) -> bool:
    return any(seq.gt is not None and len(seq.gt) > 0 for seq in dataset)


def main(args: argparse.Namespace) -> int:
    from mot_bench import plugins
    from mot_bench.data.specs import load_dataset
    from mot_bench.data.splits import tracking_split
    from mot_bench.reid.data import fold_patches, tracking_fold_learning
    from mot_bench.reid.detected import detector_patches
    from mot_bench.reid.simclr import SimCLRSettings, train_simclr

    if getattr(args, "vos", False):
        raise ConfigError("--vos needs --model vmf (VOS is built on the vMF head), got --model simclr")
    if args.protocol not in ("reid", "tracking"):
        raise ConfigError(f"--protocol {args.protocol} is for the supervised models; simclr uses reid or tracking")
    check_per_identity(args)
    settings = SimCLRSettings(
        backbone=args.backbone, embedding_dim=args.embedding_dim, temperature=args.temperature,
        crop_min_scale=args.crop_min_scale, color_strength=args.color_strength, blur=not args.no_blur,
        epochs=args.epochs, batch_size=args.batch_size, lr=args.lr, lr_step=args.lr_step, lr_gamma=args.lr_gamma,
        seed=args.seed, threads=args.threads, device=args.device,
    ).resolved()
    out = Path(args.out) if args.out else Path("runs") / "train" / f"simclr-{settings.backbone}-fold{args.fold}"
    dataset = load_dataset(args.dataset)
    labelled = _has_gt(dataset)
    source = args.patch_source or ("gt" if labelled and args.detector is None else "detector")
    detector_name = None
    from mot_bench.data.fingerprint import dataset_fingerprint

    extra: dict[str, Any] = {"dataset": dataset.spec, "protocol_task": args.protocol, "patch_source": source,
                             "dataset_meta": dataset_meta(dataset), "fingerprint": dataset_fingerprint(dataset)}
    validation = None
    if source == "gt":
        if not labelled:
            raise ConfigError(f"--patch-source gt: {dataset.spec!r} has no ground truth; use --patch-source detector")
        extra.update(fold=int(args.fold), per_identity=args.per_identity)
        if args.protocol == "tracking":
            check_tracking_fold(args.fold, dataset)
            learning = tracking_fold_learning(dataset, args.fold, per_identity=args.per_identity)
            extra["patch_counts"] = {"learning": len(learning)}
            where = f"tracking fold {args.fold} of {dataset.spec}: {len(learning)} GT patches of the learning videos"
        else:
            fold = fold_patches(dataset, args.fold, per_identity=args.per_identity)
            learning = fold.learning
            counts = fold.counts()
            extra.update(patch_counts=counts, split_protocol=fold.split.protocol, patch_fingerprint=fold.fingerprint)
            if not args.no_validation and counts["gallery"] > 0:
                validation = (fold.gallery, fold.query)
            where = (f"re-ID fold {args.fold} of {dataset.spec}: {counts['learning']} learning patches, "
                     f"{counts['gallery']} gallery, {counts['query']} query")
    else:
        detector_name = args.detector or ("oracle" if labelled else "hog")
        detector, params = plugins.build("detectors", detector_name, args.detector_param)
        videos = None
        if labelled:
            if args.protocol != "tracking":
                raise ConfigError("detector patches of a labelled dataset come from the learning videos of a tracking "
                                  "fold: add --protocol tracking (a re-ID fold splits tracklets, not videos)")
            videos = tracking_split(dataset, args.fold).learning
            extra["fold"] = int(args.fold)
        learning = detector_patches(dataset, detector, args.every, seed=args.seed, sequences=videos,
                                    log=lambda m: print(m, file=sys.stderr))
        extra.update(detector=detector_name, detector_params=params, every=int(args.every),
                     patch_counts={"learning": len(learning)})
        where = f"{dataset.spec}: {len(learning)} {detector_name} detector patches (every {args.every} frames)"
    print(f"{where} (no labels used for training)", file=sys.stderr)
    extra["command"] = canonical_command(args, settings, source, detector_name, out)
    result = train_simclr(settings, learning.patches, out, validation, resume=args.resume, extra_config=extra,
                          progress=not args.no_progress)
    return report_trained(result.config, out)
