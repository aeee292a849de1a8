"""``mot-bench train``: train the vMF re-ID encoder (thesis algorithm 1) or the ArcFace baseline on a fold.

Patches come from the fold's learning split (``reid_split``); the fold's gallery/query are scored after
every epoch (Rank-1 / mAP / mean direction). Writes ``DIR/model.pt``, ``DIR/config.json``,
``DIR/history.json`` (and ``DIR/resume.pt`` each epoch, for ``--resume``). The config records the full
command line that reproduces the run.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mot_bench.cli import train_detector, train_simclr
from mot_bench.cli.options import add_executor_options, executor_of
from mot_bench.cli.train_common import (
    check_per_identity, check_tracking_fold, dataset_meta, finish_command, report_trained,
)
from mot_bench.errors import ConfigError

# --model choices trained by another CLI module (its add_arguments(parser) and main(args)); vmf / arcface are here.
OTHER_TRAINERS: dict[str, Any] = {"simclr": train_simclr, "detector": train_detector}


def register(sub: argparse._SubParsersAction) -> None:
    from mot_bench.data.specs import DEFAULT_DATASET
    from mot_bench.reid.data import DEFAULT_PER_IDENTITY
    from mot_bench.reid import defaults

    small, wrn = defaults.DEFAULT_SCHEDULES["small"], defaults.DEFAULT_SCHEDULES["wrn50_2"]
    p = sub.add_parser(
        "train",
        help="train a re-ID encoder (vMF, ArcFace, SimCLR) or the learned pedestrian detector on a protocol fold",
        description="Train the patch encoder on the learning split of a long-term re-ID fold. Defaults per "
        f"backbone: small {small['epochs']} epochs, lr {small['lr']:g} x{small['lr_gamma']:g} every "
        f"{small['lr_step']}; wrn50_2 {wrn['epochs']} epochs, lr {wrn['lr']:g} x{wrn['lr_gamma']:g} every "
        f"{wrn['lr_step']} (thesis 6.2.1.3).",
    )
    p.add_argument("--model", choices=("vmf", "arcface", *OTHER_TRAINERS), default="vmf",
                   help="loss/head (default vmf); simclr: self-supervised, no labels (mot_bench.cli.train_simclr); "
                        "detector: the centre-heatmap pedestrian detector on a tracking fold (mot_bench.cli.train_detector)")
    p.add_argument("--dataset", default=DEFAULT_DATASET, metavar="SPEC", help=f"dataset spec (default {DEFAULT_DATASET})")
    p.add_argument("--fold", default="0", metavar="K|K,K|all",
                   help="fold(s) of --protocol (default 0): several train one after the other, or --workers / "
                        "--executor ray at once, each into DIR/fold<K> with its own one-fold command recorded")
    add_executor_options(p, "folds (with several --fold)")
    p.add_argument("--protocol", choices=("reid", "tracking", "ood"), default=None,
                   help="(--model detector: tracking only, its default) reid: learn on the re-ID fold's learning "
                        "tracklets, validate on its gallery/query "
                        "(default); tracking: learn on the tracking fold's learning videos, for a tracker's encoder "
                        "(no re-ID validation); ood: like reid but on the in-distribution identities of the fold's "
                        "70/30 OOD split only (thesis 6.2.2)")
    p.add_argument("--backbone", choices=defaults.BACKBONES, default="small", help="encoder backbone (default small)")
    p.add_argument("--epochs", type=int, default=None, metavar="N", help="epochs (default: the backbone's schedule)")
    p.add_argument("--batch-size", type=int, default=None, metavar="B", help="batch size (default 64; detector 16)")
    p.add_argument("--lr", type=float, default=None, help="Adam learning rate (default: the backbone's schedule)")
    p.add_argument("--lr-step", type=int, default=None, metavar="N", help="multiply the rate by --lr-gamma every N epochs")
    p.add_argument("--lr-gamma", type=float, default=None, help="learning-rate decay factor (default 0.5)")
    p.add_argument("--kappa", type=float, default=15.0, help="vMF concentration (default 15, thesis 5.3.2)")
    p.add_argument("--arcface-scale", type=float, default=30.0, help="ArcFace scale s (default 30)")
    p.add_argument("--arcface-margin", type=float, default=0.5, help="ArcFace angular margin m in radians (default 0.5)")
    p.add_argument("--embedding-dim", type=int, default=128, metavar="D", help="embedding dimension (default 128)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--threads", type=int, default=2, metavar="N",
                   help="torch CPU threads (default 2; fixed so runs are reproducible, recorded in the config)")
    p.add_argument("--device", default="cpu", help="cpu (default; deterministic, tested) or cuda (for wrn50_2)")
    p.add_argument("--per-identity", type=int, default=DEFAULT_PER_IDENTITY, metavar="N",
                   help=f"patches per identity and video, evenly spaced (default {DEFAULT_PER_IDENTITY})")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/train/<model>-<backbone>-fold<K>)")
    p.add_argument("--vos", action="store_true",
                   help="also train the VOS uncertainty head on virtual outliers (thesis 6.1, algorithm 2; --model vmf only)")
    p.add_argument("--vos-queue", type=int, default=defaults.VOS_QUEUE, metavar="N",
                   help=f"embeddings kept per identity for its Gaussian (default {defaults.VOS_QUEUE}; at most the "
                        "identity's number of training patches)")
    p.add_argument("--vos-samples", type=int, default=defaults.VOS_SAMPLES, metavar="N",
                   help=f"candidate outliers drawn per identity and iteration (default {defaults.VOS_SAMPLES})")
    p.add_argument("--vos-epsilon", type=float, default=None, metavar="E",
                   help="fraction of the candidates kept, the least likely (eq. 12; at least one per identity); default "
                        f"{defaults.VOS_EPSILON_TWO_DATASETS:g} with --protocol reid (thesis, two-dataset setting) and "
                        f"{defaults.VOS_EPSILON_ONE_DATASET:g} with --protocol ood (one-dataset setting)")
    p.add_argument("--vos-gamma", type=float, default=defaults.VOS_GAMMA, metavar="G",
                   help=f"weight of the novelty loss in eq. 16 (default {defaults.VOS_GAMMA:g})")
    p.add_argument("--vos-warmup", type=int, default=defaults.VOS_WARMUP, metavar="N",
                   help=f"epochs before outlier synthesis starts, which also waits for full queues (default {defaults.VOS_WARMUP})")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run in --out from its last epoch")
    p.add_argument("--no-validation", action="store_true", help="skip the per-epoch gallery/query scoring")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (epoch lines are still printed)")
    for trainer in OTHER_TRAINERS.values():
        trainer.add_arguments(p)
    p.set_defaults(func=main)


def canonical_command(args: argparse.Namespace, settings: Any, out: Path) -> str:
    """The full command line (every setting explicit) that reproduces this run."""
    parts = ["mot-bench", "train", "--model", settings.model, "--dataset", args.dataset,
             "--protocol", getattr(args, "protocol", "reid"), "--fold", str(args.fold),
             "--backbone", settings.backbone, "--epochs", str(settings.epochs), "--batch-size", str(settings.batch_size),
             "--lr", f"{settings.lr:g}", "--lr-step", str(settings.lr_step), "--lr-gamma", f"{settings.lr_gamma:g}",
             "--kappa", f"{settings.kappa:g}", "--embedding-dim", str(settings.embedding_dim),
             "--seed", str(settings.seed), "--threads", str(settings.threads), "--per-identity", str(args.per_identity)]
    if settings.model == "arcface":
        parts += ["--arcface-scale", f"{settings.arcface_scale:g}", "--arcface-margin", f"{settings.arcface_margin:g}"]
    if getattr(settings, "vos", False):
        parts += ["--vos", "--vos-queue", str(settings.vos_queue), "--vos-samples", str(settings.vos_samples),
                  "--vos-epsilon", f"{settings.vos_epsilon:g}", "--vos-gamma", f"{settings.vos_gamma:g}",
                  "--vos-warmup", str(settings.vos_warmup)]
    return finish_command(parts, settings, args, out)


def _vos_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The VOS fields of TrainSettings; --vos-epsilon defaults by protocol (thesis: 1e-4 two datasets, 1e-3 one)."""
    from mot_bench.reid import defaults

    if not getattr(args, "vos", False):
        return {}
    if args.model != "vmf":
        raise ConfigError(f"--vos needs --model vmf (VOS is built on the vMF head), got --model {args.model}")
    eps = args.vos_epsilon
    if eps is None:
        eps = defaults.VOS_EPSILON_ONE_DATASET if args.protocol == "ood" else defaults.VOS_EPSILON_TWO_DATASETS
    return {"vos": True, "vos_queue": args.vos_queue, "vos_samples": args.vos_samples, "vos_epsilon": eps,
            "vos_gamma": args.vos_gamma, "vos_warmup": args.vos_warmup}


def _ood_fold_patches(dataset: Any, fold: int, per_identity: int) -> Any:
    """Re-ID fold patches restricted to the in-distribution identities of ``ood_split`` (OOD ones never seen)."""
    from mot_bench.data.splits import ood_split
    from mot_bench.reid.data import FoldPatches, dataset_patches, patch_cache_key

    split = ood_split(dataset, fold)
    patches, path = dataset_patches(dataset, per_identity=per_identity)
    parts = {name: patches.select(split.mask(patches.pids, patches.day, name)) for name in ("learning", "gallery", "query")}
    for name in ("learning", "query"):
        if len(parts[name]) == 0:
            raise ConfigError(f"OOD split of re-ID fold {fold} of {dataset.spec!r} has no in-distribution {name} patches")
    return FoldPatches(parts["learning"], parts["gallery"], parts["query"], split, path,  # type: ignore[arg-type]
                       patch_cache_key(dataset, 1, per_identity))


def main(args: argparse.Namespace) -> int:
    """One fold, or several (``--fold 0,2`` / ``all``): one job per fold on the executor, each the one-fold run
    into ``DIR/fold<K>`` (the weights are the one-fold command's); the exit code is the worst fold's."""
    from mot_bench.data.specs import load_dataset
    from mot_bench.data.splits import fold_count
    from mot_bench.protocol import fold_list

    executor = executor_of(args)  # bad executor options: one line before anything loads
    task = "tracking" if args.model == "detector" else (args.protocol or "reid")
    if task == "ood":
        task = "reid"  # OOD models are trained per re-ID fold
    folds = fold_list(str(args.fold), fold_count(task, dataset=load_dataset(args.dataset)))
    if len(folds) == 1:
        return train_one(argparse.Namespace(**{**vars(args), "fold": folds[0]}))
    options = {k: v for k, v in vars(args).items() if k != "func"}
    options.update(several=True, no_progress=args.no_progress or executor.parallel)  # one bar per worker interleaves
    gpus = 1 if str(args.device).startswith("cuda") else 0
    codes = list(executor.map(train_fold_job, [(options, k) for k in folds], cpus=int(args.threads), gpus=gpus))
    return max(codes)


def train_fold_job(options: dict[str, Any], fold: int) -> int:
    """One fold of a several-fold ``train`` (a job of :mod:`mot_bench.parallel`): its own folder ``DIR/fold<K>``."""
    out = str(Path(options["out"]) / f"fold{fold}") if options.get("out") else None
    return train_one(argparse.Namespace(**{**options, "fold": fold, "out": out}))


def train_one(args: argparse.Namespace) -> int:
    """Train one fold (``args.fold``, a number) of any ``--model``."""
    from mot_bench.data.specs import load_dataset
    from mot_bench.reid.data import fold_patches
    from mot_bench.reid.train import TrainSettings, train_model

    if args.model == "detector":
        from mot_bench.cli import train_detector

        return train_detector.main(args)
    args.protocol = args.protocol or "reid"
    args.batch_size = 64 if args.batch_size is None else args.batch_size
    vos_fields = _vos_settings(args)  # first: --vos with another --model is an error, not silently ignored
    if args.model in OTHER_TRAINERS:
        return int(OTHER_TRAINERS[args.model].main(args))
    check_per_identity(args)
    settings = TrainSettings(
        model=args.model, backbone=args.backbone, embedding_dim=args.embedding_dim, kappa=args.kappa,
        arcface_scale=args.arcface_scale, arcface_margin=args.arcface_margin, epochs=args.epochs,
        batch_size=args.batch_size, lr=args.lr, lr_step=args.lr_step, lr_gamma=args.lr_gamma,
        seed=args.seed, threads=args.threads, device=args.device, **vos_fields,
    ).resolved()
    name = f"{settings.model}{'-vos' if settings.vos else ''}-{settings.backbone}-fold{args.fold}"
    out = Path(args.out) if args.out else Path("runs") / "train" / (f"ood-{name}" if args.protocol == "ood" else name)
    dataset = load_dataset(args.dataset)
    meta = dataset_meta(dataset)
    if args.protocol == "tracking":
        from mot_bench.reid.data import tracking_fold_learning

        check_tracking_fold(args.fold, dataset)
        learning = tracking_fold_learning(dataset, args.fold, per_identity=args.per_identity)
        print(f"tracking fold {args.fold} of {dataset.spec}: {len(learning)} learning patches of "
              f"{len(set(learning.pids.tolist()))} identities from the learning videos", file=sys.stderr)
        validation = None
        extra = {"dataset": dataset.spec, "fold": int(args.fold), "protocol_task": "tracking",
                 "per_identity": args.per_identity, "command": canonical_command(args, settings, out),
                 "patch_counts": {"learning": len(learning)}, "dataset_meta": meta}
    else:
        fold = (_ood_fold_patches(dataset, args.fold, args.per_identity) if args.protocol == "ood"
                else fold_patches(dataset, args.fold, per_identity=args.per_identity))
        counts = fold.counts()
        print(f"{'OOD split (ID identities) of ' if args.protocol == 'ood' else ''}"
              f"re-ID fold {args.fold} of {dataset.spec}: {counts['learning']} learning patches of "
              f"{len(set(fold.learning.pids.tolist()))} identities, {counts['gallery']} gallery, {counts['query']} query",
              file=sys.stderr)
        learning = fold.learning
        validation = None if args.no_validation or counts["gallery"] == 0 else (fold.gallery, fold.query)
        extra = {"dataset": dataset.spec, "fold": int(args.fold), "protocol_task": args.protocol,
                 "per_identity": args.per_identity, "command": canonical_command(args, settings, out),
                 "patch_counts": counts, "split_protocol": fold.split.protocol,
                 "patch_fingerprint": fold.fingerprint, "dataset_meta": meta}
        if args.protocol == "ood":  # the held-out identities, so OOD evaluation can check it never saw them
            extra["ood_identities"] = [int(p) for p in fold.split.ood_identities]
    from mot_bench.data.fingerprint import dataset_fingerprint

    extra["fingerprint"] = dataset_fingerprint(dataset)  # which people it learns: checked where it is applied
    result = train_model(settings, learning, out, validation, resume=args.resume, extra_config=extra,
                         progress=not args.no_progress)
    return report_trained(result.config, out)
