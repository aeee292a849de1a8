"""The files of a checkpoint folder, for every model kind (re-ID encoders, the detector):

    model.pt       a plain state_dict, loaded with ``weights_only=True`` (:func:`torch_load`)
    config.json    what the weights are and how they were made; ``format`` and ``format_version`` say which kind
    history.json   the per-epoch record
    resume.pt      the per-epoch training state (weights, optimiser, scheduler, RNG) while training runs

Every file is written atomically (:mod:`mot_bench.io`); every problem reading one is a one-line
:class:`CheckpointError` naming the file. A model kind's own module (:mod:`mot_bench.reid.checkpoint`,
:mod:`mot_bench.centernet.checkpoint`) builds its network from the config and checks the weights against it.
"""
from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import torch

from mot_bench.errors import ConfigError, MotBenchError
from mot_bench.io import write_bytes_atomic

WEIGHTS = "model.pt"
CONFIG = "config.json"
HISTORY = "history.json"
RESUME = "resume.pt"
#: the ``format`` of every ``resume.pt`` (the value its first, re-ID-only version had: resume files of older runs
#: stay resumable)
STATE_FORMAT = "mot-bench-reid-checkpoint"
STATE_FORMAT_VERSION = 1


class CheckpointError(MotBenchError):
    """A checkpoint is missing, unreadable, of another kind or format version, or inconsistent."""


def refuse_interrupted_run(out_dir: Path) -> None:
    """A fresh run into a folder that holds an interrupted one would overwrite hours of per-epoch state at its
    first epoch: refused, so that only ``--resume`` (or the user deleting it) decides. A finished run (its
    ``model.pt`` written) may be trained again."""
    if (out_dir / RESUME).is_file() and not (out_dir / WEIGHTS).is_file():
        raise CheckpointError(f"{out_dir}: holds an interrupted run ({RESUME}, no {WEIGHTS}); continue it with "
                              f"--resume, or delete {out_dir / RESUME} (or give another --out) to start afresh")


def resolve_checkpoint_dir(path: str | Path) -> Path:
    """A checkpoint is named by its folder or by its ``model.pt``/``config.json`` file."""
    p = Path(path)
    if p.is_file() and p.name in (WEIGHTS, CONFIG):
        p = p.parent
    if not p.is_dir():
        raise CheckpointError(f"{p}: no such checkpoint folder (expected {WEIGHTS} and {CONFIG} in it)")
    return p


def read_format_config(path: Path, fmt: str, version: int, kind: str) -> dict[str, Any]:
    """A checkpoint's ``config.json`` (any kind: re-ID encoder, detector) checked for its format and version."""
    try:
        config = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{path}: unreadable checkpoint config ({type(exc).__name__}: {exc})") from None
    if not isinstance(config, dict) or config.get("format") != fmt:
        raise CheckpointError(f"{path}: not a mot-bench {kind} checkpoint config (format is not {fmt!r})")
    if config.get("format_version") != version:
        raise CheckpointError(
            f"{path}: checkpoint format version {config.get('format_version')!r} is not the supported {version}")
    return config


def torch_bytes(obj: Any) -> bytes:
    buffer = io.BytesIO()
    torch.save(obj, buffer)
    return buffer.getvalue()


def torch_load(path: Path) -> Any:
    if not path.is_file():
        raise CheckpointError(f"{path}: file is missing")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises RuntimeError, UnpicklingError, EOFError, ... on bad files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(f"{path}: unreadable torch file ({type(exc).__name__}: {first[:200]})") from None


def save_training_state(folder: str | Path, state: dict[str, Any]) -> None:
    write_bytes_atomic(Path(folder) / RESUME, torch_bytes(state))


def load_training_state(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / RESUME
    state = torch_load(path)
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT or "epoch" not in state:
        raise CheckpointError(f"{path}: not a mot-bench training state")
    if state.get("format_version") != STATE_FORMAT_VERSION:
        raise CheckpointError(f"{path}: training state format version {state.get('format_version')!r} is not "
                              f"{STATE_FORMAT_VERSION}")
    return state


def fold_checkpoints(root: str | Path) -> dict[int, Path] | None:
    """A folder of per-fold checkpoints (``fold<K>/config.json`` children) as {K: folder}; None for anything else."""
    root = Path(root)
    if not root.is_dir() or (root / CONFIG).is_file():
        return None
    found = {int(c.name[4:]): c for c in root.iterdir()
             if c.is_dir() and c.name.startswith("fold") and c.name[4:].isdigit() and (c / CONFIG).is_file()}
    return found or None


def select_folds(per_fold: dict[int, Path], folds: list[int], ref: str | Path) -> dict[int, Path]:
    """``{K: folder}`` of ``folds`` from :func:`fold_checkpoints`; one error naming every fold ``ref`` lacks."""
    missing = [k for k in folds if k not in per_fold]
    if missing:
        raise ConfigError(f"{ref}: no checkpoint for fold(s) {', '.join(map(str, missing))}")
    return {k: per_fold[k] for k in folds}
