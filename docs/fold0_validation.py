"""What the validation scripts beside this file share: every number from the project's own commands, on fold 0's
validation split, with the committed fold-0 detector's boxes detected once and replayed.

``detector_validation.py`` and ``bytetrack_vmf_validation.py`` import it (a script's own folder is on its path).
"""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the committed detector of fold 0, whose boxes the learned board's choices are made on
CHECKPOINT = HERE.parent / "mot_bench" / "models" / "detector" / "centernet" / "fold0"
SPLIT = ["--split", "validation", "--fold", "0"]


def mot_bench(*args: str) -> str:
    """``mot-bench ARGS``' stdout; a failure ends the script with its last stderr line."""
    done = subprocess.run(["mot-bench", *args], capture_output=True, text=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        sys.exit(f"{Path(sys.argv[0]).stem}: mot-bench {' '.join(args)} failed (exit {done.returncode}): {last}")
    return done.stdout


def detect_boxes(work: Path) -> Path:
    """The checkpoint's boxes on the split, detected once, as det files replayable with ``--detector file``;
    detected again when the checkpoint changed (boxes of another checkpoint are never reused)."""
    out = work / "boxes"
    stamp = out / "checkpoint.sha256"
    digest = hashlib.sha256((CHECKPOINT / "model.pt").read_bytes()).hexdigest()
    if not (out / "metrics.json").is_file() or not stamp.is_file() or stamp.read_text() != digest:
        mot_bench("detect", "--detector", "centernet", "--detector-param", f"model={CHECKPOINT}", *SPLIT,
                  "--output", str(out), "--no-progress")
        stamp.write_text(digest)
    return out / "fold0"


def track(work: Path, name: str, *args: str) -> dict[str, float]:
    """``mot-bench run`` on the split into WORK/runs/NAME (a finished run of the same inputs is reused by the
    run's own cell keys); its combined metrics."""
    out = work / "runs" / name
    mot_bench("run", *SPLIT, *args, "--quiet", "--output", str(out))
    return json.loads((out / "metrics.json").read_text())["combined"]
