"""Checkpoints: ``model.pt`` (a plain state_dict, loaded with ``weights_only=True``) + ``config.json``.

The JSON config says what the weights are (model kind, backbone, embedding dimension, kappa, the
identity list: class index i is identity ``identities[i]``), how they were made (dataset spec, fold,
seed, thread count, schedule, the command line, library versions) and what they scored (validation).
The vMF mean directions are the buffer ``head.means`` of the state dict; a VOS model (config ``"vos": true``)
also holds its uncertainty head under ``vos_head.*``.

The folder's files and their readers are the training framework's (:mod:`mot_bench.training.checkpoint`;
``resume.pt`` lets an interrupted run continue to the same final weights). ``probe.json`` holds the embeddings of 8 fixed
procedural patches, so a later change of architecture or preprocessing that breaks the weights shows.

Model construction from a config is :mod:`mot_bench.reid.build` (this module only reads and writes files and
checks that they agree with the architecture).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from mot_bench.errors import MotBenchError
from mot_bench.io import write_bytes_atomic, write_json_atomic
from mot_bench.training.checkpoint import (
    CONFIG, HISTORY, WEIGHTS, CheckpointError, read_format_config, resolve_checkpoint_dir, torch_bytes,
    torch_load,
)
from mot_bench.reid.build import build_model
from mot_bench.reid.losses import MODEL_KINDS
from mot_bench.reid.models import ReidModel, embed_patches
from mot_bench.reid.simclr_model import KIND as SIMCLR_KIND  # encoder + projector, no identities
from mot_bench.reid.toy import toy_patches

FORMAT = "mot-bench-reid-checkpoint"
FORMAT_VERSION = 1
PROBE = "probe.json"
VOS_PREFIX = "vos_head."  # state-dict keys of the VOS uncertainty head (mot_bench.reid.vos.VosHead)
CHECKPOINT_KINDS = MODEL_KINDS + (SIMCLR_KIND,)
PROBE_TOY = {"n_ids": 4, "per_id": 2, "n_cams": 2, "seed": 1234}  # mot_bench.reid.toy.toy_patches arguments


def read_config(folder: Path) -> dict[str, Any]:
    path = folder / CONFIG
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint config is missing")
    config = read_format_config(path, FORMAT, FORMAT_VERSION, "re-ID")
    unlabelled = config.get("model") == SIMCLR_KIND  # trained without labels: no identity list
    for key in ("model", "backbone", "embedding_dim") + (() if unlabelled else ("identities",)):
        if key not in config:
            raise CheckpointError(f"{path}: checkpoint config lacks {key!r}")
    if config["model"] not in CHECKPOINT_KINDS:
        raise CheckpointError(f"{path}: model kind {config['model']!r} is not one of {', '.join(CHECKPOINT_KINDS)}")
    return config


def save_model(folder: str | Path, model: ReidModel, config: dict[str, Any]) -> None:
    """Write ``model.pt`` then ``config.json``, each atomically."""
    folder = Path(folder)
    config = {**config, "format": FORMAT, "format_version": FORMAT_VERSION, "model": model.kind}
    write_bytes_atomic(folder / WEIGHTS, torch_bytes({k: v.cpu() for k, v in model.state_dict().items()}))
    write_json_atomic(folder / CONFIG, config)


def load_model(path: str | Path, expected_kind: str | None = None) -> tuple[ReidModel, dict[str, Any]]:
    """Load a checkpoint folder into an eval-mode model; check kind, format version and tensor shapes."""
    folder = resolve_checkpoint_dir(path)
    config = read_config(folder)
    if expected_kind is not None and config["model"] != expected_kind:
        raise CheckpointError(f"{folder}: checkpoint holds a {config['model']!r} model, not {expected_kind!r}")
    state = torch_load(folder / WEIGHTS)
    if not isinstance(state, dict):
        raise CheckpointError(f"{folder / WEIGHTS}: not a state dict")
    try:
        model = build_model(config)
    except MotBenchError as exc:
        raise CheckpointError(f"{folder / CONFIG}: {exc}") from None
    expected = model.state_dict()
    vos_keys = sorted(k for k in state if str(k).startswith(VOS_PREFIX))
    if model.has_vos and not vos_keys:
        raise CheckpointError(f"{folder / WEIGHTS}: the config says the model has a VOS head but the weights hold none ({VOS_PREFIX}*)")
    if vos_keys and not model.has_vos:
        raise CheckpointError(f"{folder / WEIGHTS}: the weights hold a VOS head ({VOS_PREFIX}*) but the config does not say vos")
    missing = sorted(set(expected) - set(state))
    extra = sorted(set(state) - set(expected))
    if missing or extra:
        what = f"missing {missing[:3]}" if missing else f"unexpected {extra[:3]}"
        raise CheckpointError(f"{folder / WEIGHTS}: weights do not match the config's architecture ({what})")
    for key, tensor in expected.items():
        if not isinstance(state[key], torch.Tensor) or state[key].shape != tensor.shape:
            got = getattr(state[key], "shape", type(state[key]).__name__)
            raise CheckpointError(f"{folder / WEIGHTS}: {key} has shape {tuple(got)}, config implies {tuple(tensor.shape)}")
    model.load_state_dict(state)
    model.eval()
    return model, config


def probe_embeddings(model: ReidModel) -> list[list[float]]:
    """Embeddings of 8 fixed procedural patches: a fingerprint that the weights still load into the same model."""
    emb = embed_patches(model.encoder, toy_patches(**PROBE_TOY).patches)
    return [[round(float(v), 7) for v in row] for row in emb.tolist()]


def write_probe(folder: str | Path, model: ReidModel) -> None:
    write_json_atomic(Path(folder) / PROBE, {"toy_patches": PROBE_TOY, "embeddings": probe_embeddings(model)})


#: what a checkpoint's ``config["validation"]`` keeps of the last epoch's record
VALIDATION_KEYS = ("mAP", "Rank-1", "Rank-20", "MeanDirection")


def finish_training(out_dir: Path, model: ReidModel, config: dict[str, Any], history: list[dict[str, Any]]) -> None:
    """An encoder's final files (``finish`` of :func:`mot_bench.training.loop.fit`): the last epoch's validation and
    the training time recorded in ``config``, then model, probe and history."""
    if history:
        last = history[-1]
        config["validation"] = {k: last.get(k) for k in VALIDATION_KEYS if k in last}
    config["train_seconds"] = float(sum(h["seconds"] for h in history))
    save_model(out_dir, model, config)
    write_probe(out_dir, model)
    write_json_atomic(out_dir / HISTORY, history)
