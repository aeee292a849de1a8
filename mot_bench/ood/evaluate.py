"""``mot-bench ood`` per fold: load the model, embed fit / ID / OOD patches, fit the scorer, score, measure.

Models per setting (a model must never have seen the samples it calls OOD, nor the ID samples it is scored on):
- two-dataset: the re-ID checkpoints ``vmf`` / ``vmf_vos`` / ``arcface`` (``mot_bench/models/<name>/fold<K>``),
  trained on re-ID fold K's learning tracklets;
- one-dataset: the OOD-protocol checkpoints (``mot_bench/models/ood/<name>/fold<K>``), trained on fold K's
  in-distribution identities only (``mot-bench train --protocol ood``). A re-ID checkpoint of the same data
  learned the held-out identities and is refused.
A checkpoint folder, its ``model.pt``, or a folder of ``fold<K>/`` checkpoints is accepted too.

The result is the ``ood.json`` dict that :mod:`mot_bench.report` reads (``method``, ``setting``, ``folds``)
plus the mean and std over folds of each metric.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mot_bench.errors import ConfigError, MotBenchError
from mot_bench.parallel import Executor
from mot_bench.ood.api import OODContext, build_scorer, check_requirements, checked_scores, fit_scorer
from mot_bench.ood.data import SETTINGS, OODData, fold_data, load_ood_folder, ood_source
from mot_bench.metrics.ranking import ood_metrics

if TYPE_CHECKING:
    from mot_bench.data.sequence import Dataset

METRIC_KEYS = ("AUC-PR", "AUROC", "AUPR-OUT", "FPR95")
DEFAULT_MODEL_NAMES = ("vmf", "vmf_vos", "arcface")
DEFAULT_MODEL = "vmf_vos"


def train_command(name: str, fold: int, setting: str) -> str:
    """The command that makes the default checkpoint ``name`` of ``fold`` for ``setting``."""
    one = setting == "one-dataset"
    model = "arcface" if name == "arcface" else "vmf"
    vos = " --vos" if name == "vmf_vos" else ""
    out = f"mot_bench/models/{'ood/' if one else ''}{name}/fold{fold}"
    return f"mot-bench train --model {model}{vos} --protocol {'ood' if one else 'reid'} --fold {fold} --out {out}"


def _default_checkpoint(name: str, fold: int, setting: str) -> Path:
    from mot_bench.reid.embed import default_checkpoint

    protocol = "ood" if setting == "one-dataset" else "reid"
    try:
        return Path(default_checkpoint(name, fold, protocol=protocol))
    except MotBenchError as exc:
        where = f"mot_bench/models/{'ood/' if protocol == 'ood' else ''}{name}/fold{fold}"
        raise ConfigError(f"no committed {name!r} checkpoint for {setting} fold {fold} ({where}: {exc}); "
                          f"make it with: {train_command(name, fold, setting)}") from None


def resolve_models(ref: str, setting: str, folds: list[int], dataset: "Dataset") -> dict[int, Path]:
    """The checkpoint folder of each fold, refusing checkpoints that saw the fold's evaluation data."""
    from mot_bench.reid.checkpoint import read_config
    from mot_bench.training.checkpoint import fold_checkpoints, resolve_checkpoint_dir, select_folds

    if ref in DEFAULT_MODEL_NAMES and not Path(ref).exists():
        return {k: _default_checkpoint(ref, k, setting) for k in folds}
    per_fold = fold_checkpoints(ref)
    if per_fold is not None:
        paths = select_folds(per_fold, folds, ref)
    else:
        path = resolve_checkpoint_dir(ref)
        paths = {k: path for k in folds}
    for k, path in paths.items():
        config = read_config(resolve_checkpoint_dir(path))
        if config.get("dataset") != dataset.spec:
            continue  # another dataset's model: nothing of this one was seen in training
        task = config.get("protocol_task", "reid")
        own = int(config.get("fold", 0))
        if task == "tracking":
            raise ConfigError(f"{path} was trained on the learning videos of a tracking fold, which overlap every "
                              "OOD fold's evaluation patches; use a re-ID or OOD-protocol checkpoint")
        if setting == "one-dataset" and task != "ood":
            raise ConfigError(f"{path} was trained on all identities of re-ID fold {own}, including the one-dataset "
                              f"OOD identities; train one with: {train_command('vmf_vos', k, setting)}")
        if own != k:
            raise ConfigError(f"{path} was trained on fold {own} of {dataset.spec}; fold {k}'s evaluation patches "
                              "overlap its training data (pass a folder of fold<K>/ checkpoints for several folds)")
        if setting == "one-dataset" and "ood_identities" in config:
            from mot_bench.data.splits import ood_split

            held_out = sorted(ood_split(dataset, k).ood_identities)
            if sorted(int(p) for p in config["ood_identities"]) != held_out:
                raise ConfigError(f"{path} held out identities {sorted(config['ood_identities'])[:5]}..., but OOD fold "
                                  f"{k} holds out {held_out[:5]}...: the split changed since it was trained")
    return paths


@dataclass
class FoldEmbeddings:
    """One fold's embeddings: fit (with identities), in-distribution test and OOD test, float64 unit rows."""

    fit: np.ndarray
    fit_labels: np.ndarray
    id_eval: np.ndarray
    ood_eval: np.ndarray


def embed_fold(encoder: Any, data: OODData) -> FoldEmbeddings:
    """Embed the fold's patches once (several scorers can then share them)."""
    def emb(p: Any) -> np.ndarray:
        return np.asarray(encoder.embed(p.patches), dtype=np.float64)

    return FoldEmbeddings(emb(data.fit), data.fit.pids, emb(data.id_eval), emb(data.ood_eval))


#: embeddings of recent (checkpoint, fold data) pairs: the leaderboard scores six scorers on the same embeddings
_EMBEDDINGS: dict[tuple, FoldEmbeddings] = {}
_EMBEDDINGS_KEPT = 10  # five folds x two settings


def _embedding_key(checkpoint: Path, data: OODData) -> tuple:
    weights = Path(checkpoint) / "model.pt" if Path(checkpoint).is_dir() else Path(checkpoint)
    stat = weights.stat()
    return (str(weights.resolve()), stat.st_mtime_ns, stat.st_size, data.fingerprint())


def _remember(key: tuple, emb: FoldEmbeddings) -> None:
    while len(_EMBEDDINGS) >= _EMBEDDINGS_KEPT:
        _EMBEDDINGS.pop(next(iter(_EMBEDDINGS)))
    _EMBEDDINGS[key] = emb


def score_embeddings(scorer_name: str, params: list[str] | None, encoder: Any, emb: FoldEmbeddings,
                     threshold: float | None, model_name: str = "") -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """Fit a fresh scorer on the fit embeddings and score ID + OOD: (ood.json fold row, scores, is_id)."""
    scorer, _ = build_scorer(scorer_name, params)
    context = OODContext(emb.fit, emb.fit_labels, encoder, model_name)
    fit_scorer(scorer, scorer_name, context)
    x = np.concatenate([emb.id_eval, emb.ood_eval])
    is_id = np.r_[np.ones(len(emb.id_eval), dtype=bool), np.zeros(len(emb.ood_eval), dtype=bool)]
    scores = checked_scores(scorer, scorer_name, x, context)
    return ood_metrics(scores, is_id, threshold), scores, is_id


def _mean_std(values: list[float]) -> tuple[float, float]:
    mu = float(np.mean(values))
    sd = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return mu, (sd if math.isfinite(sd) else 0.0)


def score_fold(scorer: str, params: list[str] | None, checkpoint: Path, data: OODData, threshold: float | None,
               device: str, emb: FoldEmbeddings | None) -> tuple[dict[str, Any], np.ndarray, np.ndarray, FoldEmbeddings]:
    """One fold (one job of ``--workers``): embed unless ``emb`` is given, fit, score; returns the embeddings too."""
    from mot_bench.reid.embed import load_encoder

    encoder = load_encoder(checkpoint, device=device)
    # what the model lacks fails now, not after embedding every patch of the fold
    probe = OODContext(np.zeros((len(data.fit), encoder.embedding_dim)), data.fit.pids, encoder, str(checkpoint))
    check_requirements(build_scorer(scorer, params)[0], scorer, probe)
    if emb is None:
        emb = embed_fold(encoder, data)
    row, scores, is_id = score_embeddings(scorer, params, encoder, emb, threshold, str(checkpoint))
    kind = f"{encoder.kind}+vos" if getattr(encoder, "has_vos", False) else encoder.kind
    row.update(checkpoint=str(checkpoint), model=kind, ood_source=data.ood_source, fit_patches=len(data.fit))
    return row, scores, is_id, emb


def _check_models_fit(paths: dict[int, Path], dataset: "Dataset", setting: str) -> None:
    """A model that learnt other people than ``dataset``'s (:mod:`mot_bench.data.fingerprint`): a warning in the
    two-dataset setting (ID = this dataset's people, none of them seen in training), an error in the one-dataset
    setting, whose ID / OOD split means "identities the model learnt / held out", which then means nothing."""
    from mot_bench.data.checks import warn
    from mot_bench.reid.checkpoint import read_config
    from mot_bench.training.checkpoint import resolve_checkpoint_dir
    from mot_bench.data.fingerprint import model_mismatch

    for k, path in paths.items():
        mismatch = model_mismatch(read_config(resolve_checkpoint_dir(path)), dataset)
        if mismatch and setting == "one-dataset":
            raise ConfigError(f"--model {path}: {mismatch}; the one-dataset setting holds out identities the model "
                              "was trained without, so train one on this dataset: mot-bench train --model vmf --vos --protocol ood "
                              f"--fold {k} --dataset {dataset.spec} --out DIR")
        if mismatch:
            warn(f"{path}: {mismatch}; its head's notion of in-distribution is its own training people, so "
                 "head-based scores (vos, msp, energy, maxcos) say how unlike those this dataset's people are")


def evaluate(scorer: str, dataset_spec: "str | Dataset", model: str = DEFAULT_MODEL, setting: str = "two-dataset",
             fold_text: str | None = None, params: list[str] | None = None, ood_data: str | None = None,
             threshold: float | None = None, per_identity: int | None = None, device: str = "cpu",
             executor: Executor | None = None, keep_going: bool = False) -> dict[str, Any]:
    """Every requested fold; returns the ood.json dict plus means/std and private ``_scores`` for plots.

    A fold that fails raises; with ``keep_going`` it is listed in ``failed`` (``{"fold": K, "reason": ...}``),
    the means cover the other folds and ``partial`` is true (means None when every fold failed).

    ``executor`` embeds and scores folds as parallel jobs, a local pool or Ray (the numbers equal the sequential ones);
    embeddings already made in this process for the same checkpoint and patches are reused, not redone.
    """
    from mot_bench.data.specs import load_dataset
    from mot_bench.data.splits import fold_count
    from mot_bench.protocol import fold_list
    from mot_bench.reid.checkpoint import read_config
    from mot_bench.training.checkpoint import resolve_checkpoint_dir

    if setting not in SETTINGS:
        raise ConfigError(f"--setting {setting!r}: expected one of {', '.join(SETTINGS)}")
    if setting == "one-dataset" and ood_data:
        raise ConfigError("--ood-data is for the two-dataset setting; the one-dataset setting holds out "
                          "identities of the dataset itself")
    if threshold is not None and not math.isfinite(threshold):
        raise ConfigError(f"--threshold must be a finite number, got {threshold}")
    executor = executor or Executor()
    _, effective = build_scorer(scorer, params)  # bad names / parameters fail before any data is loaded
    dataset = load_dataset(dataset_spec) if isinstance(dataset_spec, str) else dataset_spec
    folds = fold_list(fold_text, fold_count("ood" if setting == "one-dataset" else "reid", dataset=dataset), [0])
    paths = resolve_models(model, setting, folds, dataset)
    _check_models_fit(paths, dataset, setting)
    ood_patches = load_ood_folder(ood_source(dataset, ood_data)) if setting == "two-dataset" else None
    from mot_bench.partial import failure, guarded, mark, reason_of

    jobs, keys, job_folds = [], [], []
    failed: list[dict[str, Any]] = []
    for k in folds:
        try:
            n = per_identity or read_config(resolve_checkpoint_dir(paths[k])).get("per_identity")
            data = fold_data(dataset, k, setting, ood_data, n, ood_patches)
        except Exception as exc:
            if not keep_going:
                raise
            failed.append(failure("fold", k, reason_of(exc)))
            continue
        keys.append(_embedding_key(paths[k], data))
        job_folds.append(k)
        jobs.append((scorer, params, paths[k], data, threshold, device, _EMBEDDINGS.get(keys[-1])))
    rows: dict[str, dict[str, Any]] = {}
    raw: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    done = (executor.map(guarded, [(score_fold, *job) for job in jobs]) if keep_going
            else ((r, None) for r in executor.map(score_fold, jobs)))
    for k, key, (result, reason) in zip(job_folds, keys, done):
        if result is None:
            failed.append(failure("fold", k, str(reason)))
            continue
        row, scores, is_id, emb = result
        _remember(key, emb)
        rows[str(k)] = row
        raw[k] = (scores, is_id)
    failed.sort(key=lambda f: folds.index(f["fold"]))
    out: dict[str, Any] = {"method": scorer, "scorer": scorer, "params": effective, "model": model,
                           "setting": setting, "dataset": dataset.spec, "folds": rows}
    out["std"] = {}
    for key in METRIC_KEYS:
        out[key], out["std"][key] = _mean_std([r[key] for r in rows.values()]) if rows else (None, None)
    mark(out, failed)
    out["_scores"] = raw
    return out


def ood_json(out: dict[str, Any]) -> dict[str, Any]:
    """The dict written as ``ood.json`` (no private keys)."""
    return {k: v for k, v in out.items() if not k.startswith("_")}


def format_report(out: dict[str, Any]) -> str:
    """A plain-text table: one row per fold (and mean / std for several folds), metrics in percent."""
    header = ["fold", "model", *METRIC_KEYS, "ID", "OOD", "threshold"]
    rows = [[k, r["model"], *(f"{100 * r[m]:.2f}" for m in METRIC_KEYS), str(r["n_id"]), str(r["n_ood"]),
             f"{r['threshold']:.4g}"] for k, r in out["folds"].items()]
    if (len(out["folds"]) > 1 or out.get("partial")) and out["folds"]:
        label = "partial mean" if out.get("partial") else "mean"  # a partial mean covers the folds that finished
        rows.append([label, "", *(f"{100 * out[m]:.2f}" for m in METRIC_KEYS), "", "", ""])
        rows.append(["std", "", *(f"{100 * out['std'][m]:.2f}" for m in METRIC_KEYS), "", "", ""])
    widths = [max(len(row[i]) for row in [header] + rows) for i in range(len(header))]
    lines = [f"OOD detection on {out['dataset']} ({out['setting']}) with scorer {out['scorer']} and model "
             f"{out['model']}; ID positive, FPR95 = share of OOD accepted at 95% ID accepted"]
    for j, row in enumerate([header] + rows):
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))).rstrip())
        if j == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
