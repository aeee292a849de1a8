"""``mot-bench ood --plot DIR``: the PR curves of every fold and the ID/OOD confusion matrix (thesis figure 15).

Drawn by the report's figure functions (:mod:`mot_bench.plotting`), so ``mot-bench ood --plot`` and
``mot-bench report`` show the same pictures.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mot_bench.io import write_bytes_atomic


def write_plots(out: dict[str, Any], folder: str | Path) -> list[Path]:
    """``ood_pr.png`` (one line per fold) and ``ood_confusion.png`` (summed over folds) into ``folder``."""
    from mot_bench import plotting as plots

    folder = Path(folder)
    folds = out["folds"]
    label = f"{out['scorer']} ({out['setting']})"
    id_share = float(np.mean([r["n_id"] / (r["n_id"] + r["n_ood"]) for r in folds.values()]))
    pr = plots.pr_curves([label], [[plots.PRFold(r["recall"], r["precision"], r["AUC-PR"]) for r in folds.values()]],
                         chance=id_share)
    matrix = np.sum([np.asarray(r["confusion"], dtype=float) for r in folds.values()], axis=0)
    if len(folds) == 1:
        row = next(iter(folds.values()))
        note = f"threshold {row['threshold']:.4g} ({row['threshold_rule']})"
    else:
        note = f"summed over {len(folds)} folds"
    confusion = plots.confusion_matrices([label], [matrix], [note])
    paths = [folder / "ood_pr.png", folder / "ood_confusion.png"]
    write_bytes_atomic(paths[0], pr)
    write_bytes_atomic(paths[1], confusion)
    return paths
