"""What every ``mot-bench train --model ...`` trainer shares: the checks of its fold arguments, the end of its
recorded command line, and its closing line. One copy here, so the trainers' checks cannot drift apart (they
had: the supervised trainer counted the tracking folds without the dataset's official splits).

A trainer module (``train_cmd`` for vmf / arcface, ``train_simclr``, ...) builds on this module and never on
another trainer.
"""
from __future__ import annotations

import argparse
import shlex
from pathlib import Path
from typing import Any

from mot_bench.errors import ConfigError


def check_per_identity(args: argparse.Namespace) -> None:
    if args.per_identity is not None and args.per_identity < 1:
        raise ConfigError(f"--per-identity must be >= 1, got {args.per_identity}")


def check_tracking_fold(fold: int, dataset: Any) -> None:
    """``--fold`` of ``--protocol tracking``: in range for ``dataset`` (whose official splits, if any, count)."""
    from mot_bench.data.splits import fold_count

    n = fold_count("tracking", dataset=dataset)
    if not 0 <= fold < n:
        raise ConfigError(f"--fold {fold}: out of range, tracking folds are 0..{n - 1}")


def dataset_meta(dataset: Any) -> dict[str, Any]:
    """The generator facts of a synthetic dataset that a checkpoint records (empty for real data)."""
    return dict(dataset.meta.get("generator") or {})


def finish_command(parts: list[str], settings: Any, args: argparse.Namespace, out: Path) -> str:
    """The options every ``mot-bench train`` model records the same way (device, validation, output)."""
    if settings.device != "cpu":
        parts += ["--device", settings.device]
    if args.no_validation:
        parts.append("--no-validation")
    parts += ["--out", str(out)]
    return shlex.join(parts)


def report_trained(config: dict[str, Any], out: Path) -> int:
    """The closing line of every ``mot-bench train`` model: where the weights went, time, validation."""
    val = config.get("validation") or {}
    summary = ", ".join(f"{k} {100 * v:.2f}%" for k, v in val.items() if v is not None)
    print(f"wrote {out / 'model.pt'} ({config['train_seconds']:.0f} s of training)"
          + (f"; validation {summary}" if summary else ""))
    return 0
