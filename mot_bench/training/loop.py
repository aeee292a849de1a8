"""The training loop every trainer shares: vMF / ArcFace (:mod:`mot_bench.reid.train`), SimCLR
(:mod:`mot_bench.reid.simclr`) and the detector (:mod:`mot_bench.centernet.train`: its own epoch, EMA weights and
best-epoch file on this loop).

A trainer supplies what differs (how to build its model and optimiser, the loss of one batch, what to do after
an epoch, how its final files are written); this module owns what must not differ between them, because it decides
the weights and the files:

- determinism: ``torch.manual_seed(seed)`` before the model is built, deterministic algorithms, a fixed thread
  count, and one ``torch.Generator`` per epoch seeded from (seed, epoch) for shuffling and augmentation;
- the epoch: shuffled batches (the ragged last batch dropped: batch norm needs > 1 sample), Adam step per batch,
  one scheduler step per epoch, a divergence check;
- the files: ``resume.pt`` + ``history.json`` after every epoch (:mod:`mot_bench.training.checkpoint`), the
  trainer's ``finish`` at the end (``model.pt``, ``config.json``, ...), and the exact resume of an interrupted run.
"""
from __future__ import annotations

import json
import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

import torch
from torch import nn
from tqdm import tqdm

from mot_bench.errors import ConfigError
from mot_bench.io import write_json_atomic
from mot_bench.training.checkpoint import (
    HISTORY, RESUME, STATE_FORMAT, STATE_FORMAT_VERSION, CheckpointError, load_training_state, refuse_interrupted_run,
    save_training_state,
)

Log = Callable[[str], None]


@dataclass
class TrainResult:
    """What a trainer returns: the trained model (eval mode), its config (as written) and the per-epoch history."""

    model: nn.Module
    config: dict[str, Any]
    history: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Training:
    """The state one run trains: model, optimiser, scheduler, plus ``extra`` objects with ``state_dict`` /
    ``load_state_dict`` (e.g. the VOS queues) that ``resume.pt`` must carry too."""

    model: nn.Module
    optimizer: torch.optim.Optimizer
    scheduler: Any
    extra: dict[str, Any] = field(default_factory=dict)


def stderr_log(message: str) -> None:
    tqdm.write(message, file=sys.stderr)


@contextmanager
def deterministic(seed: int, threads: int, device: str = "cpu") -> Iterator[None]:
    """Seed torch, force deterministic kernels and fix the thread count; restore the old settings after."""
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    if device.startswith("cuda"):
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")  # deterministic cuBLAS (PyTorch docs)
    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(old_det)
        torch.set_num_threads(old_threads)


def epoch_generator(seed: int, epoch: int) -> torch.Generator:
    """The generator for shuffling + augmentation of one epoch: depends on (seed, epoch) only."""
    return torch.Generator().manual_seed(int(seed) * 1_000_003 + int(epoch))


def shuffled_batches(n: int, batch_size: int, generator: torch.Generator) -> list[torch.Tensor]:
    """A random permutation of ``range(n)`` in batches; the ragged last batch is dropped (batch norm needs > 1)."""
    perm = torch.randperm(n, generator=generator)
    if n <= batch_size:
        return [perm]
    usable = n - n % batch_size
    return list(perm[:usable].split(batch_size))


def fit(
    out_dir: Path,
    config: dict[str, Any],
    build: Callable[[torch.device], Training],
    run_epoch: Callable[[Training, int], dict[str, Any]],
    *,
    epochs: int,
    seed: int,
    threads: int,
    device: str,
    resume: bool,
    resume_keys: tuple[str, ...],
    defaults: Mapping[str, Any],
    finish: Callable[[Path, nn.Module, dict[str, Any], list[dict[str, Any]]], None],
    first_epoch: Callable[[Training], None] | None = None,
    after_epoch: Callable[[Training, list[dict[str, Any]]], None] | None = None,
    log: Log = stderr_log,
) -> TrainResult:
    """Build (seeded), resume or start (``first_epoch``: work before epoch 1 of a fresh run), then
    ``run_epoch(training, epoch)`` for each remaining epoch, then ``after_epoch(training, history)`` (e.g. keep the
    best epoch's weights: the history includes the epochs a resumed run restored), saving ``resume.pt`` after each;
    then the trainer's final files: ``finish(out_dir, model, config, history)``.

    ``resume_keys`` are the settings an interrupted run and its resume must agree on (``defaults`` gives the
    value of a key that an older ``resume.pt`` predates).
    """
    history: list[dict[str, Any]] = []
    if not resume:
        refuse_interrupted_run(out_dir)
    with deterministic(seed, threads, device):
        training = build(resolve_device(device))
        start_epoch = 0
        if resume:
            start_epoch, history = restore(out_dir, config, training, resume_keys, defaults)
            log(f"resuming {out_dir / RESUME} after epoch {start_epoch}")
        elif first_epoch is not None:
            first_epoch(training)
        for epoch in range(start_epoch, epochs):
            history.append(run_epoch(training, epoch))
            if after_epoch is not None:
                after_epoch(training, history)
            save_epoch_state(out_dir, config, training, epoch, history, resume_keys)
    finish(out_dir, training.model, config, history)
    return TrainResult(training.model, config, history)


def train_epoch(training: Training, *, epoch: int, epochs: int, n: int, batch_size: int, generator: torch.Generator,
                batch_loss: Callable[[torch.Tensor], torch.Tensor], progress: bool) -> dict[str, Any]:
    """One pass over ``n`` samples in shuffled batches: ``batch_loss(indices)``, backward, step; then one scheduler
    step and eval mode. Returns the record ``{"epoch", "loss" (sample-weighted mean), "lr" (of the epoch)}``."""
    model, optimizer = training.model, training.optimizer
    batches = shuffled_batches(n, batch_size, generator)
    lr = float(optimizer.param_groups[0]["lr"])
    model.train()
    total, seen = 0.0, 0
    bar = tqdm(batches, desc=f"epoch {epoch + 1}/{epochs}", unit="batch", file=sys.stderr,
               disable=not progress, leave=False)
    for idx in bar:
        loss = batch_loss(idx)
        if not torch.isfinite(loss):
            raise ConfigError(f"training diverged at epoch {epoch + 1} (loss {float(loss)}); lower --lr")
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        total += loss.item() * len(idx)
        seen += len(idx)
        bar.set_postfix(loss=f"{total / seen:.4f}")
    training.scheduler.step()
    model.eval()
    return {"epoch": epoch + 1, "loss": total / max(seen, 1), "lr": lr}


def save_epoch_state(out_dir: Path, config: dict[str, Any], training: Training, epoch: int,
                     history: list[dict[str, Any]], resume_keys: tuple[str, ...]) -> None:
    """After epoch ``epoch`` (0-based): ``resume.pt`` (weights, optimiser, scheduler, RNG, the ``extra`` states)
    and ``history.json``."""
    save_training_state(out_dir, {
        **{name: obj.state_dict() for name, obj in training.extra.items()},
        "format": STATE_FORMAT, "format_version": STATE_FORMAT_VERSION, "epoch": epoch + 1,
        "settings": {k: config.get(k) for k in resume_keys}, "model": training.model.state_dict(),
        "optimizer": training.optimizer.state_dict(), "scheduler": training.scheduler.state_dict(),
        "torch_rng": torch.get_rng_state(), "history_json": json.dumps(history, sort_keys=True),
    })
    write_json_atomic(out_dir / HISTORY, history)


def restore(out_dir: Path, config: dict[str, Any], training: Training, resume_keys: tuple[str, ...],
            defaults: Mapping[str, Any]) -> tuple[int, list[dict[str, Any]]]:
    """Load ``resume.pt`` into ``training`` after checking it was made with the same settings; returns the
    number of epochs done and the history so far."""
    if not (out_dir / RESUME).is_file():
        raise CheckpointError(f"{out_dir / RESUME}: nothing to resume (no per-epoch state); run without --resume")
    state = load_training_state(out_dir)
    saved = state.get("settings", {})
    for key in resume_keys:
        if key.startswith("vos_") and not config.get("vos") and not saved.get("vos"):
            continue  # the VOS parameters of a run without VOS change nothing
        # A key the saved state predates (e.g. the VOS settings) had its default value then.
        if saved.get(key, defaults.get(key)) != config.get(key):
            raise CheckpointError(
                f"{out_dir / RESUME}: cannot resume, {key} was {_short(saved.get(key))} and is now {_short(config.get(key))}"
            )
    if int(state["epoch"]) > int(config["epochs"]):
        raise CheckpointError(f"{out_dir / RESUME}: already trained {state['epoch']} epochs, more than --epochs {config['epochs']}")
    try:
        training.model.load_state_dict(state["model"])
        training.optimizer.load_state_dict(state["optimizer"])
        training.scheduler.load_state_dict(state["scheduler"])
        torch.set_rng_state(state["torch_rng"])
        history = json.loads(state["history_json"])
        for name, obj in training.extra.items():
            obj.load_state_dict(state[name])
    except (KeyError, RuntimeError, ValueError, TypeError) as exc:
        raise CheckpointError(f"{out_dir / RESUME}: inconsistent training state ({type(exc).__name__})") from None
    return int(state["epoch"]), history


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def resolve_device(device: str) -> torch.device:
    """``cpu`` or ``cuda[:k]``, checked: a one-line error when CUDA is asked for and absent."""
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError):
        raise ConfigError(f"--device {device!r} is not a torch device (use cpu or cuda)") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"--device {device}: CUDA is not available in this torch build / machine")
    if dev.type not in ("cpu", "cuda"):
        raise ConfigError(f"--device {device!r}: only cpu and cuda are supported")
    return dev
