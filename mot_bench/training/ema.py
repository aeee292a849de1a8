"""An exponential moving average of the detector's weights and batch-norm statistics, validated and kept
instead of the raw weights (YOLOv5's ``ModelEMA``: every parameter and buffer averaged after each optimiser
step, the decay ramped up over the first steps so the random start is forgotten).

Why: trained from scratch with Adam at lr 2e-3, the raw weights' validation AP swung between 2 % and 59 % from
one epoch to the next in fold 0's and fold 1's first epochs, so "the best epoch" was a lottery. The decay here
(0.998, ramp 100 steps; about 500 steps = 9 epochs of the default schedule of 58 steps an epoch) is ours, sized
for a 1,400-step training; YOLOv5's 0.9999 / 2,000 steps are for hundreds of thousands of steps.
"""
from __future__ import annotations

import copy
import math
from typing import Any

import torch
from torch import nn

DECAY = 0.998
RAMP_STEPS = 100.0


class WeightAverage:
    """``update(model)`` after every step; ``model`` is the averaged copy (eval mode, no gradients)."""

    def __init__(self, model: nn.Module, decay: float = DECAY, ramp_steps: float = RAMP_STEPS) -> None:
        self.model = copy.deepcopy(model).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.decay, self.ramp_steps, self.updates = float(decay), float(ramp_steps), 0

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1.0 - math.exp(-self.updates / self.ramp_steps))
        current = model.state_dict()
        for name, avg in self.model.state_dict().items():
            value = current[name].detach()
            if avg.dtype.is_floating_point:
                avg.mul_(d).add_(value, alpha=1.0 - d)
            else:  # batch norm's step counter
                avg.copy_(value)

    def state_dict(self) -> dict[str, Any]:
        return {"updates": self.updates, "model": self.model.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.model.load_state_dict(state["model"])
        self.updates = int(state["updates"])
