"""The detector trainer's settings, torch-free so that building the command-line parser stays fast.

Defaults are the schedule of the committed checkpoints; where each comes from: :mod:`mot_bench.centernet.train`
and README "Detection".
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping


from mot_bench.training.schedule import Schedule, raise_first_failure, schedule_checks

PAD_MULTIPLE = 16  # as mot_bench.centernet.model.PAD_MULTIPLE (crops are multiples of the deepest stride)
WIDTHS = ("small",)  # the keys of mot_bench.centernet.model.WIDTHS

# Settings that must agree between an interrupted run and its --resume (epochs may grow).
RESUME_KEYS = ("width", "batch_size", "lr", "lr_step", "lr_gamma", "weight_decay", "seed", "frame_step",
               "crop_height", "crop_width", "val_step", "augment", "precision", "ema", "dataset", "fold", "learning",
               "validation", "input_size")
PRECISIONS = ("bf16", "fp32")


@dataclass
class DetectorSettings(Schedule):
    """Everything that decides the trained weights (and the validation that picks the kept epoch): the shared
    schedule (48 epochs, lr x0.1 after epoch 36, batch 16) and the detector's own fields."""

    SCHEDULE_DEFAULTS: ClassVar[Mapping[str, Any]] = {"epochs": 48, "batch_size": 16, "lr": 2e-3, "lr_step": 36,
                                                      "lr_gamma": 0.1}

    width: str = "small"
    frame_step: int = 7
    crop_height: int = 256
    crop_width: int = 384
    val_step: int = 10
    augment: bool = True
    precision: str = "fp32"
    ema: bool = True
    input_size: str = "640x360"  # the working resolution (mot_bench.centernet.resolution): WxH or native

    def check(self) -> "DetectorSettings":
        raise_first_failure([
            (self.width in WIDTHS, f"--width must be one of {', '.join(WIDTHS)}, got {self.width!r}"),
            *schedule_checks(self, "batch norm"),  # the schedule checks every trainer shares (mot_bench.training.schedule)
            (self.frame_step >= 1, f"--frame-step must be >= 1, got {self.frame_step}"),
            (self.precision in PRECISIONS, f"--precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}"),
            (self.val_step >= 1, f"--val-step must be >= 1, got {self.val_step}"),
            (self.crop_height >= PAD_MULTIPLE and self.crop_height % PAD_MULTIPLE == 0
             and self.crop_width >= PAD_MULTIPLE and self.crop_width % PAD_MULTIPLE == 0,
             f"--crop must be HxW multiples of {PAD_MULTIPLE}, got {self.crop_height}x{self.crop_width}"),
        ])
        from mot_bench.centernet.resolution import parse_input_size  # cv2 only: the parser stays torch-free

        parse_input_size(self.input_size, "--input-size")
        return self


