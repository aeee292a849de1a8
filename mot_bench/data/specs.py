"""Dataset specs (``synthetic``, ``synthetic:tiny``, ``pdestre:PATH``, ``mot:PATH``, ``visdrone:PATH``,
``video:PATH``): one string on the command line selects a loader and its argument.

Loaders are imported when used, so a spec only needs the code of its own kind. Extra keyword options go to
the loader (e.g. ``wh_order="hw"`` for P-DESTRE, ``cache_dir=`` for synthetic); an option the loader does not
accept is a :class:`~mot_bench.errors.ConfigError`.
"""
from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any, Callable

import numpy as np

from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError, DatasetFormatError

DEFAULT_DATASET = "synthetic"
SPEC_FORMS = ("synthetic", "synthetic:tiny", "pdestre:PATH", "mot:PATH", "visdrone:PATH", "video:PATH")
SYNTHETIC_VARIANTS = ("default", "tiny")
# kind -> (module, loader function); every path loader takes (root, skip_bad=...) except video
_PATH_LOADERS = {
    "pdestre": ("mot_bench.data.pdestre", "load_pdestre"),
    "mot": ("mot_bench.data.mot", "load_mot"),
    "visdrone": ("mot_bench.data.visdrone", "load_visdrone"),
    "video": ("mot_bench.data.video", "load_video"),
}


def _valid() -> str:
    return "valid specs: " + ", ".join(SPEC_FORMS)


def parse_spec(spec: str) -> tuple[str, str]:
    """Split ``kind:argument``; ``synthetic`` alone means the default variant."""
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError(f"empty dataset spec; {_valid()}")
    kind, sep, arg = spec.strip().partition(":")
    kind = kind.strip().lower()
    if kind == "synthetic":
        variant = arg.strip() or "default"
        if variant not in SYNTHETIC_VARIANTS:
            raise ConfigError(f"unknown synthetic variant {variant!r} in spec {spec!r}; variants: {', '.join(SYNTHETIC_VARIANTS)}")
        return kind, variant
    if kind not in _PATH_LOADERS:
        raise ConfigError(f"unknown dataset kind {kind!r} in spec {spec!r}; {_valid()}")
    if not sep or not arg.strip():
        raise ConfigError(f"dataset spec {spec!r} needs a path ({kind}:PATH); {_valid()}")
    return kind, arg.strip()


def _loader(module: str, name: str) -> Callable[..., Dataset]:
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"the loader {module}.{name} is not available: {exc}") from None


def _call(loader: Callable[..., Dataset], kind: str, args: tuple[Any, ...], options: dict[str, Any]) -> Dataset:
    params = inspect.signature(loader).parameters
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        accepted = [n for n, p in params.items() if p.kind is not inspect.Parameter.POSITIONAL_ONLY][len(args):]
        bad = sorted(set(options) - set(accepted))
        if bad:
            raise ConfigError(
                f"option(s) {', '.join(bad)} not accepted by dataset kind {kind!r} "
                f"(accepted: {', '.join(accepted) or 'none'})"
            )
    return loader(*args, **options)


def load_dataset(spec: str = DEFAULT_DATASET, skip_bad: bool = False, **options: Any) -> Dataset:
    """Load the dataset a spec names; ``skip_bad`` lets path loaders skip unreadable sequences."""
    kind, arg = parse_spec(spec)
    if kind == "synthetic":
        loader = _loader("mot_bench.data.synthetic", "load_synthetic")
        dataset = _call(loader, kind, (arg,), options)
    else:
        path = Path(arg).expanduser()
        if not path.exists():
            raise DatasetFormatError(f"dataset path of spec {spec!r} does not exist", path)
        loader = _loader(*_PATH_LOADERS[kind])
        if kind == "video":
            dataset = _call(loader, kind, (path,), options)
        else:
            dataset = _call(loader, kind, (path,), {"skip_bad": skip_bad, **options})
    if not dataset.spec:
        dataset.spec = spec
    return dataset


def describe_dataset(dataset: Dataset) -> list[dict[str, Any]]:
    """One row per sequence for ``mot-bench data``: size, frames, GT boxes / identities, what is present.

    Reads annotations only; no frame is decoded.
    """
    from mot_bench.data.splits import sequence_day

    rows = []
    for seq in dataset:
        gt = seq.gt
        rows.append({
            "name": seq.name,
            "frames": int(seq.info.length),
            "width": int(seq.info.width),
            "height": int(seq.info.height),
            "fps": float(seq.info.fps),
            "day": sequence_day(seq),
            "gt_boxes": None if gt is None else int(np.count_nonzero(gt.evaluated)),
            "identities": None if gt is None else int(len(gt.identities())),
            "has_frames": bool(seq.has_frames),
            "has_detections": seq.detections is not None,
            "detections": None if seq.detections is None else len(seq.detections),
        })
    return rows


def dataset_totals(dataset: Dataset, rows: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Totals over :func:`describe_dataset` rows; identities are counted once when ids are global."""
    from mot_bench.data.splits import identities_are_global

    rows = describe_dataset(dataset) if rows is None else rows
    if identities_are_global(dataset):
        ids: set[int] = set()
        for seq in dataset:
            if seq.gt is not None:
                ids.update(int(i) for i in seq.gt.identities())
        n_ids = len(ids)
    else:
        n_ids = sum(r["identities"] or 0 for r in rows)
    return {
        "sequences": len(rows),
        "frames": sum(r["frames"] for r in rows),
        "gt_boxes": sum(r["gt_boxes"] or 0 for r in rows),
        "identities": n_ids,
        "with_frames": sum(1 for r in rows if r["has_frames"]),
        "with_detections": sum(1 for r in rows if r["has_detections"]),
        "skipped": len(dataset.skipped),
    }
