"""Scoring a re-ID checkpoint on re-ID folds: what ``mot-bench reid`` prints and the leaderboard's ``reid`` task
(:mod:`mot_bench.reid.board`) records. Library code, so that the leaderboard never imports the CLI.

Per fold: embed gallery and query (``reid_split``: different days), rank the gallery for each query, report mAP,
Rank-1, Rank-20 and the mean-direction accuracy (eq. 13; vMF only), then the mean and std over folds. A checkpoint
is only scored on the fold it was trained on when the dataset is the same (any other fold's gallery/query overlaps
its training data).
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from mot_bench.errors import ConfigError
from mot_bench.parallel import Executor
from mot_bench.partial import failure, guarded, mark

if TYPE_CHECKING:
    from mot_bench.data.sequence import Dataset


def _fold_dirs(ref: str) -> dict[int, Path] | None:
    """Per-fold checkpoints: a default name or a folder with fold<K>/config.json children."""
    from mot_bench.reid.embed import DEFAULT_MODELS_DIR, DEFAULT_NAMES

    root = Path(ref)
    if ref in DEFAULT_NAMES and not root.exists():
        root = DEFAULT_MODELS_DIR / ref
        if not root.is_dir():
            raise ConfigError(f"no committed {ref!r} checkpoints in {root}")
    from mot_bench.training.checkpoint import fold_checkpoints

    return fold_checkpoints(root)


def parse_folds(text: str | None, count: int, default: list[int]) -> list[int]:
    from mot_bench.protocol import fold_list

    return fold_list(text, count, default)


def score_fold(dataset_spec: str, fold: int, checkpoint: Path, per_identity: int | None, device: str,
               own_identities: bool = True) -> dict[str, Any]:
    """One fold's scores (one job of ``--workers``); ``_embeddings`` keeps the query embeddings for ``--plot``.

    ``own_identities`` False (the model learnt other people: :mod:`mot_bench.data.fingerprint`): no
    mean-direction accuracy, which would compare queries with other people's identity directions.
    """
    from mot_bench.data.specs import worker_dataset
    from mot_bench.reid.data import DEFAULT_PER_IDENTITY, fold_patches
    from mot_bench.reid.embed import load_encoder
    from mot_bench.reid.evaluate import same_day_scores, score_embeddings

    dataset = worker_dataset(dataset_spec)
    encoder = load_encoder(checkpoint, device=device)
    n = per_identity or encoder.config.get("per_identity") or DEFAULT_PER_IDENTITY
    parts = fold_patches(dataset, fold, per_identity=n)
    if len(parts.gallery) == 0:
        raise ConfigError(f"re-ID fold {fold} of {dataset.spec!r} has an empty gallery")
    g, q = encoder.embed(parts.gallery.patches), encoder.embed(parts.query.patches)
    means = encoder.mean_directions if own_identities else None
    scores = score_embeddings(g, parts.gallery.pids, parts.gallery.cams, q, parts.query.pids, parts.query.cams,
                              means, encoder.identities if means is not None else None)
    scores["same_day"] = same_day_scores(q, parts.query.pids, parts.query.cams)
    return {"fold": fold, "checkpoint": str(checkpoint), "model": encoder.kind, **scores,
            "_embeddings": (q, parts.query.pids)}


def _check_models_fit(paths: dict[int, Path], dataset: "Dataset") -> dict[int, bool]:
    """Per fold: whether its model learnt this dataset's people; a warning for each one that did not."""
    from mot_bench.data.checks import warn
    from mot_bench.reid.checkpoint import read_config
    from mot_bench.training.checkpoint import resolve_checkpoint_dir
    from mot_bench.data.fingerprint import model_mismatch

    own: dict[int, bool] = {}
    for k, path in paths.items():
        mismatch = model_mismatch(read_config(resolve_checkpoint_dir(path)), dataset)
        own[k] = mismatch is None
        if mismatch:
            warn(f"{path}: {mismatch}; mean-direction accuracy (eq. 13) would compare queries with other people's "
                 "identity directions and is not reported (\"—\"); mAP and Rank-k measure transfer to unseen people")
    return own


def evaluate_folds(ref: str, dataset_spec: "str | Dataset", fold_text: str | None = None,
                   per_identity: int | None = None, device: str = "cpu", executor: Executor | None = None,
                   keep_going: bool = False) -> dict[str, Any]:
    """Score ``ref`` on the requested folds of a dataset (spec or loaded); the dict ``reid --json`` prints.

    ``executor`` scores folds as parallel jobs (a local pool or Ray); the numbers equal the sequential ones. A failing
    fold raises, or with ``keep_going`` is listed in ``failed`` (means over the others, ``partial`` true).
    """
    from mot_bench.data.specs import load_dataset
    from mot_bench.data.splits import fold_count
    from mot_bench.data.specs import share_dataset
    from mot_bench.reid.checkpoint import read_config
    from mot_bench.training.checkpoint import resolve_checkpoint_dir, select_folds
    from mot_bench.reid.evaluate import METRIC_KEYS, summarise_folds

    executor = executor or Executor()
    dataset = load_dataset(dataset_spec) if isinstance(dataset_spec, str) else dataset_spec
    count = fold_count("reid", dataset=dataset)
    per_fold = _fold_dirs(ref)
    if per_fold is not None:
        folds = parse_folds(fold_text, count, sorted(k for k in per_fold if k < count))
        paths = select_folds(per_fold, folds, ref)
    else:
        path = resolve_checkpoint_dir(ref)
        config = read_config(path)
        same_data = config.get("dataset") == dataset.spec
        # An ood-protocol checkpoint learnt on a subset of the re-ID fold's learning split: no leak either.
        if same_data and config.get("protocol_task", "reid") not in ("reid", "ood"):
            raise ConfigError(f"{path} was trained on the learning videos of a {config['protocol_task']} fold, which "
                              "overlap every re-ID fold's gallery/query; score a re-ID checkpoint instead")
        own = int(config.get("fold", 0))
        folds = parse_folds(fold_text, count, [own] if same_data else [0])
        leaks = [k for k in folds if same_data and k != own]
        if leaks:
            raise ConfigError(f"{path} was trained on fold {own} of {dataset.spec}; fold {leaks[0]}'s gallery/query "
                              "overlap its training data (pass a folder of fold<K>/ checkpoints for several folds)")
        paths = {k: path for k in folds}
    own = _check_models_fit(paths, dataset)
    share_dataset(dataset)
    jobs = [(dataset.spec, k, paths[k], per_identity, device, own[k]) for k in folds]
    results: list[dict[str, Any]] = []
    failed: list[dict[str, Any]] = []
    if keep_going:
        for k, (result, reason) in zip(folds, executor.map(guarded, [(score_fold, *job) for job in jobs]), strict=True):
            if result is None:
                failed.append(failure("fold", k, str(reason)))
            else:
                results.append(result)
    else:
        results = list(executor.map(score_fold, jobs))
    summary = summarise_folds(results)
    out: dict[str, Any] = {"dataset": dataset.spec, "model": ref, "folds": [
        {key: value for key, value in r.items() if not key.startswith("_")} for r in results]}
    for key in METRIC_KEYS:
        out[key] = summary[key]["mean"]
    out["std"] = {key: summary[key]["std"] for key in METRIC_KEYS}
    mark(out, failed)
    out["_results"] = results
    return out
