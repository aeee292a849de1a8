"""Progress of a long command on stderr: a bar on a terminal, a periodic one-line status elsewhere (a log, CI).

Frames of cells (a run's sequences, a detector's, a training's epochs): a cell done in this process advances it
frame by frame, a cell done in a worker advances it by its length when its result comes back; either way a finished
cell counts its full length exactly once, so the count never passes the total. :func:`note` is the one-line
``mot-bench: note:`` every command prints.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, TextIO

INTERVAL_ENV = "MOT_BENCH_PROGRESS_INTERVAL"  # seconds between status lines off a terminal (default 10)


def default_interval() -> float:
    try:
        return max(float(os.environ.get(INTERVAL_ENV, "10")), 0.0)
    except ValueError:
        return 10.0


class Progress:
    """Frames and sequences done of ``total_frames`` / ``total_cells``.

    On a terminal (``stream.isatty()``) a tqdm bar; otherwise one line ``LABEL: 2/6 sequences, 796/2388 frames,
    31 s`` at most every ``interval`` seconds (default ``$MOT_BENCH_PROGRESS_INTERVAL`` or 10) and, when any was
    printed, a last one on :meth:`close` (a run shorter than the interval prints none: its stderr stays its
    messages). ``enabled=False`` prints nothing.
    """

    def __init__(self, total_frames: int, total_cells: int, label: str, enabled: bool = True,
                 stream: TextIO | None = None, interval: float | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.total_frames, self.total_cells, self.label = int(total_frames), int(total_cells), label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and self.total_cells > 0
        self.interval = default_interval() if interval is None else float(interval)
        self.clock = clock
        self.lines = 0
        self._printed: tuple[int, int] | None = None
        self.cells_done = 0
        self._finished_frames = 0  # full lengths of finished cells
        self._current = 0  # frames of the cell now playing in this process
        self._started = self._last = clock()
        self._bar: Any = None
        if self.enabled and _isatty(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(total=self.total_frames, unit="frame", desc=f"{label} ({total_cells} sequences)",
                             file=self.stream, leave=False)

    @property
    def frames_done(self) -> int:
        return min(self._finished_frames + self._current, self.total_frames)

    def frame(self) -> None:
        """One frame of the cell playing in this process."""
        self._current += 1
        self._show()

    def cell_done(self, length: int) -> None:
        """A cell finished (played here or in a worker, ok or failed): it counts its full ``length``."""
        self.cells_done += 1
        self._finished_frames += int(length)
        self._current = 0
        self._show()

    def close(self, final_line: bool = True) -> None:
        """End the bar, or print the last status line (not when ``final_line`` is False: after an error)."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif final_line and self.lines and self._printed != (self.cells_done, self.frames_done):
            self._line()
        self.enabled = False

    def _show(self) -> None:
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(self.frames_done - self._bar.n)
            return
        now = self.clock()
        if now - self._last >= self.interval:
            self._last = now
            self._line()

    def _line(self) -> None:
        self.lines += 1
        self._printed = (self.cells_done, self.frames_done)
        elapsed = self.clock() - self._started
        self.stream.write(f"{self.label}: {self.cells_done}/{self.total_cells} sequences, "
                          f"{self.frames_done}/{self.total_frames} frames, {elapsed:.0f} s\n")
        self.stream.flush()


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def note(message: str, stream: TextIO | None = None) -> None:
    """One line of run status on stderr (``mot-bench: note: reused 4 finished cells``), never on stdout.

    The prefix matches the CLI's ``mot-bench: warning:`` and ``mot-bench: error:`` lines, so a log reader can
    tell the three apart.
    """
    out = stream if stream is not None else sys.stderr
    out.write(f"mot-bench: note: {message}\n")
    out.flush()
