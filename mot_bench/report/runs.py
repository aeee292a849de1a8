"""Reading run folders for a report: strict about the files' shapes, so a bad folder fails in one line.

A run folder is what ``mot-bench run`` writes (``config.json`` + ``metrics.json``), optionally with the
re-ID (``reid.json``) and OOD (``ood.json``) results described in :mod:`mot_bench.report`. A folder holding
only re-ID or OOD results (``config.json`` + ``reid.json`` / ``ood.json``, no ``metrics.json``) is accepted too.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mot_bench.protocol import Cell
from mot_bench.run.layout import CONFIG, METRICS, cell_records, result_path
from mot_bench.errors import DatasetFormatError

REID, OOD = "reid.json", "ood.json"
#: run settings that must agree for numbers to be comparable (a difference is warned about in the report)
COMPARED_SETTINGS = ("dataset", "protocol", "split", "folds", "metrics_version")


@dataclass
class Run:
    """One run folder's parsed files; ``label`` names the method in tables, legends and the GIF."""

    path: Path
    config: dict[str, Any]
    metrics: dict[str, Any] | None = None
    reid: dict[str, Any] | None = None
    ood: dict[str, Any] | None = None
    label: str = ""

    @property
    def settings(self) -> dict[str, Any]:
        """The ``run`` block of config.json (tracker, params, detector, dataset, protocol, split, folds, ...)."""
        run = self.config.get("run")
        return run if isinstance(run, dict) else {}

    @property
    def dataset(self) -> str | None:
        value = self.settings.get("dataset")
        return None if value is None else str(value)

    @property
    def sequences(self) -> dict[str, dict[str, Any]]:
        """Per-cell metrics keyed ``fold<K>/<seq>`` (or ``<seq>`` for datasets without folds), in run order."""
        return (self.metrics or {}).get("sequences") or {}

    @property
    def failed(self) -> dict[str, str]:
        return (self.metrics or {}).get("failed") or {}

    @property
    def fold_count(self) -> int:
        return int((self.metrics or {}).get("fold_count") or 0)

    @property
    def played(self) -> list[str]:
        """Cell keys with a result file: scored cells in run order, then ok cells without metrics (no GT)."""
        keys = list(self.sequences)
        for path in cell_records(self.path):
            try:
                cell = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, json.JSONDecodeError):
                continue  # a per-cell record is optional here; metrics.json is the authority
            if isinstance(cell, dict) and cell.get("status") == "ok" and isinstance(cell.get("sequence"), str):
                keys.append(Cell(cell.get("fold"), cell["sequence"]).key)
        return [k for k in dict.fromkeys(keys) if self.result_file(k).is_file()]

    def fold_values(self, key: str) -> list[float]:
        """``key`` of each fold's combined metrics (the points behind the mean ± std), undefined ones left out."""
        folds = (self.metrics or {}).get("folds") or {}
        return [float(m[key]) for m in folds.values() if _is_number(m.get(key))]

    def result_file(self, cell_key: str) -> Path:
        """MOTChallenge result file of a cell: ``DIR/fold<K>/<seq>.txt`` or ``DIR/<seq>.txt``."""
        return result_path(self.path, Cell.from_key(cell_key))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _read_json(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DatasetFormatError(f"cannot read: {exc.strerror or exc}", path) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DatasetFormatError(f"corrupt JSON: {exc.msg} (column {exc.colno})", path, exc.lineno) from None


def _object(value: Any, path: Path, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise DatasetFormatError(f"{what} must be a JSON object, got {type(value).__name__}", path)
    return value


def _check_metrics(data: Any, path: Path) -> dict[str, Any]:
    data = _object(data, path, "metrics.json")
    for key in ("sequences", "folds", "failed", "combined", "combined_std"):
        if key in data and data[key] is not None and not isinstance(data[key], dict):
            raise DatasetFormatError(f"'{key}' must be an object, got {type(data[key]).__name__}", path)
    for section in ("sequences", "folds"):
        for name, row in (data.get(section) or {}).items():
            if not isinstance(row, dict):
                raise DatasetFormatError(f"'{section}.{name}' must be an object of metrics", path)
    return data


def _number_list(value: Any, path: Path, where: str, unit: bool = True) -> list[float]:
    if not isinstance(value, list) or not value or not all(_is_number(v) for v in value):
        raise DatasetFormatError(f"'{where}' must be a non-empty list of finite numbers", path)
    if unit and not all(0.0 <= v <= 1.0 for v in value):
        raise DatasetFormatError(f"'{where}' values must lie in [0, 1]", path)
    return [float(v) for v in value]


def _check_folds(data: Any, path: Path, name: str) -> dict[str, Any]:
    data = _object(data, path, name)
    folds = data.get("folds")
    if not isinstance(folds, dict) or not folds:
        raise DatasetFormatError("'folds' must be a non-empty object {fold: results}", path)
    for fold, row in folds.items():
        _object(row, path, f"'folds.{fold}'")
    return data


def _check_reid(data: Any, path: Path) -> dict[str, Any]:
    data = _check_folds(data, path, "reid.json")
    for fold, row in data["folds"].items():
        for key in ("mAP", "Rank-1", "Rank-20", "MeanDirection"):
            if row.get(key) is not None and not _is_number(row[key]):
                raise DatasetFormatError(f"'folds.{fold}.{key}' must be a number or null", path)
        if "cmc" in row:
            cmc = _number_list(row["cmc"], path, f"folds.{fold}.cmc")
            if any(b < a - 1e-9 for a, b in zip(cmc, cmc[1:])):
                raise DatasetFormatError(f"'folds.{fold}.cmc' must be non-decreasing (a cumulative curve)", path)
    return data


def _check_ood(data: Any, path: Path) -> dict[str, Any]:
    data = _check_folds(data, path, "ood.json")
    for fold, row in data["folds"].items():
        if row.get("AUC-PR") is not None and not _is_number(row["AUC-PR"]):
            raise DatasetFormatError(f"'folds.{fold}.AUC-PR' must be a number or null", path)
        if ("precision" in row) != ("recall" in row):
            raise DatasetFormatError(f"'folds.{fold}' needs both 'precision' and 'recall' or neither", path)
        if "precision" in row:
            p = _number_list(row["precision"], path, f"folds.{fold}.precision")
            r = _number_list(row["recall"], path, f"folds.{fold}.recall")
            if len(p) != len(r):
                raise DatasetFormatError(
                    f"'folds.{fold}': precision has {len(p)} points but recall has {len(r)}", path)
        if "confusion" in row:
            c = row["confusion"]
            ok = (isinstance(c, list) and len(c) == 2 and all(isinstance(r, list) and len(r) == 2 for r in c)
                  and all(_is_number(v) and v >= 0 for r in c for v in r))
            if not ok:
                raise DatasetFormatError(
                    f"'folds.{fold}.confusion' must be [[tn, fp], [fn, tp]] of non-negative counts", path)
        if row.get("threshold") is not None and not _is_number(row["threshold"]):
            raise DatasetFormatError(f"'folds.{fold}.threshold' must be a number", path)
    return data


def load_run(path: str | Path) -> Run:
    """Parse one run folder; a missing folder or file, corrupt JSON or a wrong shape is a DatasetFormatError."""
    path = Path(path)
    if not path.is_dir():
        raise DatasetFormatError("not a folder (expected a run folder written by 'mot-bench run')", path)
    if not (path / CONFIG).is_file():
        raise DatasetFormatError(f"no {CONFIG}: not a run folder written by 'mot-bench run'", path)
    config = _object(_read_json(path / CONFIG), path / CONFIG, CONFIG)
    run = Run(path, config)
    if (path / REID).is_file():
        run.reid = _check_reid(_read_json(path / REID), path / REID)
    if (path / OOD).is_file():
        run.ood = _check_ood(_read_json(path / OOD), path / OOD)
    if (path / METRICS).is_file():
        run.metrics = _check_metrics(_read_json(path / METRICS), path / METRICS)
    elif run.reid is None and run.ood is None:
        raise DatasetFormatError(f"no {METRICS} (nor {REID} / {OOD}): the run did not finish or this is not a "
                                 "run folder", path)
    return run


def _base_label(run: Run) -> str:
    for source in (run.reid, run.ood):
        if source and isinstance(source.get("method"), str) and source["method"].strip():
            if run.metrics is None:
                return source["method"].strip()
    tracker = run.settings.get("tracker")
    return str(tracker) if tracker else run.path.resolve().name


def load_runs(paths: list[str | Path]) -> list[Run]:
    """Parse every folder and give each a unique label (tracker name; the folder name added on a clash)."""
    if not paths:
        raise DatasetFormatError("no run folders given")
    runs = [load_run(p) for p in paths]
    bases = [_base_label(r) for r in runs]
    for run, base in zip(runs, bases):
        run.label = base if bases.count(base) == 1 else f"{base} ({run.path.resolve().name})"
    labels = [r.label for r in runs]
    for i, run in enumerate(runs):
        if labels.count(run.label) > 1:
            run.label = f"{run.label} #{i + 1}"
    return runs


def comparability_warnings(runs: list[Run]) -> list[str]:
    """One line per run setting that differs between the runs (their numbers are then not comparable)."""
    warnings = []
    for key in COMPARED_SETTINGS:
        values = {r.label: r.settings.get(key) for r in runs if r.metrics is not None}
        if len({json.dumps(v, sort_keys=True, default=str) for v in values.values()}) > 1:
            listed = ", ".join(f"{label}: {_show(v)}" for label, v in values.items())
            warnings.append(f"runs differ in {key} ({listed}); their numbers are not directly comparable")
    return warnings


def _show(value: Any) -> str:
    if isinstance(value, list) and len(value) > 4:
        return f"{value[0]}..{value[-1]} ({len(value)})"
    return "none" if value is None else str(value)


def scored_cells(run: Run) -> set[str]:
    """The cells (``fold<K>/<seq>``) a tracking run scored: the sequences behind its combined numbers."""
    return set(run.sequences)


def sequence_set_difference(runs: list[Run]) -> list[str]:
    """Why the scored runs' numbers cover different sequences (empty when they all scored the same ones).

    Two runs are comparable only over the same sequences of the same dataset: the lines name the differing
    datasets, how many sequences each run scored, how many every run scored, and which ones each run lacks.
    """
    scored = [r for r in runs if r.metrics is not None and r.sequences]
    if len(scored) < 2:
        return []
    lines = []
    datasets = {r.label: r.dataset for r in scored}
    if len(set(datasets.values())) > 1:
        lines.append("datasets differ (" + ", ".join(f"{k}: {_show(v)}" for k, v in datasets.items()) + ")")
    sets = {r.label: scored_cells(r) for r in scored}
    every, union = set.intersection(*sets.values()), set.union(*sets.values())
    if every != union:
        lines.append("sequences scored: " + ", ".join(f"{label} {len(cells)}" for label, cells in sets.items())
                     + f"; by every run: {len(every)}")
        lines += [f"{label} lacks {len(union - cells)} ({_few(sorted(union - cells))})"
                  for label, cells in sets.items() if union - cells]
    return lines


def _few(keys: list[str], shown: int = 3) -> str:
    return ", ".join(keys[:shown]) + (f", ... ({len(keys) - shown} more)" if len(keys) > shown else "")
