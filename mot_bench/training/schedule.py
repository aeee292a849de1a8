"""The optimiser schedule every trainer shares, in one place: its fields (:class:`Schedule`), their defaults and
their checks.

The vMF / ArcFace (:class:`mot_bench.reid.train.TrainSettings`), SimCLR (:class:`mot_bench.reid.simclr.SimCLRSettings`)
and detector (:class:`mot_bench.centernet.settings.DetectorSettings`) settings are each a :class:`Schedule` plus the
fields of their own model: checkpoints record every field by name, so the shared ones are declared once here and
each trainer gives only its defaults (``SCHEDULE_DEFAULTS``; an encoder's epochs and learning rates also follow its
backbone, :func:`fill_schedule`), and the three cannot drift apart in what they accept.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Mapping, TypeVar

from mot_bench.errors import ConfigError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

SCHEDULE_FIELDS = ("epochs", "lr", "lr_step", "lr_gamma")

S = TypeVar("S", bound="DataclassInstance")


@dataclass
class Schedule:
    """Adam's epochs, batch, step schedule and weight decay, the seed, the thread count and the device: what every
    trainer's settings share. A field left None takes the trainer's ``SCHEDULE_DEFAULTS`` (then, for an encoder,
    its backbone's schedule in ``resolved()``)."""

    epochs: int | None = None
    batch_size: int | None = None
    lr: float | None = None
    lr_step: int | None = None
    lr_gamma: float | None = None
    weight_decay: float = 0.0
    seed: int = 0
    threads: int = 2
    device: str = "cpu"

    SCHEDULE_DEFAULTS: ClassVar[Mapping[str, Any]] = {}

    def __post_init__(self) -> None:
        for name, value in self.SCHEDULE_DEFAULTS.items():
            if getattr(self, name) is None:
                setattr(self, name, value)


def fill_schedule(settings: S, schedule: Mapping[str, Any]) -> S:
    """A copy of ``settings`` with each unset (None) schedule field taken from ``schedule``."""
    unset = {name: schedule[name] for name in SCHEDULE_FIELDS if getattr(settings, name) is None}
    return dataclasses.replace(settings, **unset)


def schedule_checks(settings: Any, batch_reason: str) -> list[tuple[bool, str]]:
    """(ok, message) for the fields every trainer has; ``batch_reason`` says why a batch needs two patches."""
    s = settings
    return [
        (s.epochs >= 1, f"--epochs must be >= 1, got {s.epochs}"),
        (s.batch_size >= 2, f"--batch-size must be >= 2 ({batch_reason}), got {s.batch_size}"),
        (s.lr > 0 and math.isfinite(s.lr), f"--lr must be a positive number, got {s.lr}"),
        (s.lr_step >= 1, f"--lr-step must be >= 1, got {s.lr_step}"),
        (0 < s.lr_gamma <= 1, f"--lr-gamma must be in (0, 1], got {s.lr_gamma}"),
        (s.threads >= 1, f"--threads must be >= 1, got {s.threads}"),
    ]


def embedding_check(settings: Any) -> tuple[bool, str]:
    """The encoders' (vMF/ArcFace, SimCLR) embedding size; the detector has none."""
    return settings.embedding_dim >= 2, f"--embedding-dim must be >= 2, got {settings.embedding_dim}"


def raise_first_failure(checks: list[tuple[bool, str]]) -> None:
    """A ConfigError with the first failed check's message (checks are ordered as the options are)."""
    for ok, message in checks:
        if not ok:
            raise ConfigError(message)
