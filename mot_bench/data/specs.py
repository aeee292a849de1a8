"""Dataset specs (``synthetic``, ``synthetic:tiny``, ``pdestre:PATH``, ``mot:PATH``, ``visdrone:PATH``,
``video:PATH``, and every format registered in :mod:`mot_bench.data.formats`): one string on the command line
selects a format's loader and its argument.

Loaders are imported when used, so a spec only needs the code of its own kind. Extra keyword options go to
the loader (e.g. ``wh_order="hw"`` for P-DESTRE, ``cache_dir=`` for synthetic); an option the loader does not
accept is a :class:`~mot_bench.errors.ConfigError`.
"""
from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, Callable

import numpy as np

from mot_bench.data.formats import formats, get_format, resolve
from mot_bench.data.sequence import Dataset
from mot_bench.errors import ConfigError, DatasetFormatError

DEFAULT_DATASET = "synthetic"


def spec_forms() -> list[str]:
    """Every registered format's spec form, for messages and ``--help``."""
    return [f.spec_form for f in formats().values()]


def _valid() -> str:
    return "valid specs: " + ", ".join(spec_forms())


def parse_spec(spec: str) -> tuple[str, str]:
    """Split ``kind:argument`` by the format registry (:mod:`mot_bench.data.formats`); a format without a path
    (``synthetic``) takes its default argument when none is given, and only its valid arguments."""
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError(f"empty dataset spec; {_valid()}")
    kind, sep, arg = spec.strip().partition(":")
    kind, arg = kind.strip().lower(), arg.strip()
    fmt = get_format(kind)
    if fmt is None:
        raise ConfigError(f"unknown dataset kind {kind!r} in spec {spec!r}; {_valid()}")
    if not fmt.takes_path:
        arg = arg or (fmt.default_argument or "")
        valid = list(resolve(fmt.arguments, "the arguments of") if fmt.arguments else [])
        if valid and arg not in valid:
            raise ConfigError(f"unknown {kind} variant {arg!r} in spec {spec!r}; variants: {', '.join(valid)}")
        return kind, arg
    if not sep or not arg:
        raise ConfigError(f"dataset spec {spec!r} needs a path ({kind}:PATH); {_valid()}")
    return kind, arg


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
    """Load the dataset a spec names, with its format's traits; ``skip_bad`` lets a loader that takes it skip
    unreadable sequences."""
    kind, arg = parse_spec(spec)
    fmt = get_format(kind)
    assert fmt is not None  # parse_spec refused an unknown kind
    loader = resolve(fmt.loader, "the loader")
    argument: Any = arg
    if fmt.takes_path:
        argument = Path(arg).expanduser()
        if not argument.exists():
            raise DatasetFormatError(f"dataset path of spec {spec!r} does not exist", argument)
    if "skip_bad" in inspect.signature(loader).parameters:
        options = {"skip_bad": skip_bad, **options}
    dataset = _call(loader, kind, (argument,), options)
    if not dataset.spec:
        dataset.spec = spec
    dataset.traits = fmt.traits
    return dataset


def build_pending(spec: str) -> str | None:
    """The line to say before loading ``spec`` takes long because it builds its data first (the embedded benchmark,
    once), else None."""
    kind, variant = parse_spec(spec)
    if kind != "synthetic":
        return None
    from mot_bench.data.cache import default_cache_dir
    from mot_bench.data.synthetic.dataset import is_built

    if is_built(variant):
        return None
    return (f"building the embedded benchmark synthetic:{variant} into {default_cache_dir()} "
            "(first use only; the default benchmark takes minutes)")


_loaded: dict[tuple[str, bool], Dataset] = {}


def worker_dataset(spec: str, skip_bad: bool = False) -> Dataset:
    """The dataset of ``spec``, loaded once per process (a worker of :mod:`mot_bench.parallel` rebuilds it from its
    name; one forked from a driver that called :func:`share_dataset` inherits it)."""
    key = (spec, skip_bad)
    if key not in _loaded:
        _loaded[key] = load_dataset(spec, skip_bad=skip_bad)
    return _loaded[key]


def share_dataset(dataset: Dataset, spec: str | None = None, skip_bad: bool = False) -> None:
    """Make an already loaded dataset the one :func:`worker_dataset` returns (forked workers inherit it)."""
    _loaded[(spec or dataset.spec, skip_bad)] = dataset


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
