"""Trackers for the cluster tests (tests/test_cluster.py), importable by Ray's worker processes (PYTHONPATH)."""
from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np


class KillOnce:
    """Echoes the detections; the first process to reach frame 5 of any sequence kills itself (SIGKILL) after
    leaving ``marker``, as a worker lost mid-job: the job must be run again elsewhere, to the same tracks."""

    def __init__(self, marker: str = "") -> None:
        self.marker = marker

    def reset(self, info):
        self.frame = 0

    def update(self, detections, frame):
        self.frame += 1
        if self.frame == 5 and self.marker and not Path(self.marker).exists():
            Path(self.marker).write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        keep = detections[detections[:, 4] >= 0.3]
        return np.column_stack([np.arange(1, len(keep) + 1), keep[:, :4]])


class Interfaces:
    """Writes the network interfaces its process can see into ``out`` (one name per line), then tracks nothing."""

    def __init__(self, out: str = "") -> None:
        self.out = out

    def reset(self, info):
        lines = Path("/proc/net/dev").read_text().splitlines()[2:]
        Path(self.out).write_text("\n".join(line.split(":")[0].strip() for line in lines) + "\n")

    def update(self, detections, frame):
        return np.zeros((0, 5))
