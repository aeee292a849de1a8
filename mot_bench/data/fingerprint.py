"""Which people a model was trained on, and whether the data it is applied to has the same ones.

A re-ID model's class directions (its identities) name people of its training dataset. Applied to another
dataset whose ids are numbered alike (``synthetic`` vs ``synthetic:tiny``: both 1..N, different people), every
number that compares a prediction with "the identity" (mean-direction accuracy, tracking ReID-Acc, a VOS head's
"known person") is silently meaningless. So training records a dataset fingerprint in the checkpoint's
config (``config["fingerprint"]``) and evaluation compares it with the data at hand:

- ``kind``: the dataset kind (synthetic, pdestre, mot, ...);
- synthetic data: ``variant``, ``seed``, ``generator_version`` (they determine every generated person);
- every dataset: ``spec``, and ``identities`` / ``sequences``: short hashes of the sorted identity ids (when
  ids are global to the dataset) and of the sorted sequence names.

Detectors record the same fingerprint; for them only the *kind* of data matters (:func:`domain_mismatch`):
a model that learned from rendered frames is told when it meets real footage.

Checkpoints trained before fingerprints existed (the committed ones) have none: their fingerprint is derived
from the training config they do record (``dataset`` spec and ``dataset_meta``), never by retraining.
Two fingerprints differ when their kinds differ, or their identity hashes (when both have one), or their
synthetic generator settings, or (other data without identity hashes on both sides) their specs.
"""
from __future__ import annotations

import hashlib
import json
from typing import Any

from mot_bench.data.sequence import Dataset

FINGERPRINT_VERSION = 1
SYNTHETIC_KEYS = ("variant", "seed", "generator_version")


def _digest(items: list[Any]) -> str:
    return hashlib.sha1(json.dumps(items, sort_keys=True).encode()).hexdigest()[:16]


def dataset_fingerprint(dataset: Dataset) -> dict[str, Any]:
    """The fingerprint of a loaded dataset (reads annotations only; decodes no frame)."""
    from mot_bench.data.splits import identities_are_global

    fp: dict[str, Any] = {"version": FINGERPRINT_VERSION, "kind": dataset.kind, "spec": dataset.spec}
    if dataset.kind == "synthetic":
        fp.update({k: dataset.meta[k] for k in SYNTHETIC_KEYS if k in dataset.meta})
    fp["sequences"] = _digest(sorted(dataset.names()))
    if identities_are_global(dataset):
        ids: set[int] = set()
        for seq in dataset:
            if seq.gt is not None and len(seq.gt):
                ids.update(int(i) for i in seq.gt.ids[seq.gt.evaluated] if i >= 0)
        fp["identities"] = _digest(sorted(ids))
        fp["identity_count"] = len(ids)
    return fp


def _kind_of(spec: str) -> str:
    return spec.split(":", 1)[0] if ":" in spec else spec


def recorded_fingerprint(config: dict[str, Any]) -> dict[str, Any] | None:
    """A checkpoint's fingerprint: the recorded one, or one derived from its training config (None: unknown)."""
    if isinstance(config.get("fingerprint"), dict):
        return config["fingerprint"]
    spec = config.get("dataset")
    if not isinstance(spec, str) or not spec:
        return None
    kind = _kind_of(spec)
    fp: dict[str, Any] = {"version": FINGERPRINT_VERSION, "kind": kind, "spec": spec, "derived": True}
    if kind == "synthetic":
        meta = config.get("dataset_meta") or {}
        fp.update({k: meta[k] for k in SYNTHETIC_KEYS if k in meta})
        fp.setdefault("variant", spec.split(":", 1)[1] if ":" in spec else "default")
    return fp


def differences(trained: dict[str, Any], applied: dict[str, Any]) -> list[str]:
    """What differs between a model's fingerprint and the data's (empty: the same people); rules in the docstring."""
    def diff(keys: tuple[str, ...]) -> list[str]:
        return [f"{k} {trained[k]!r} vs {applied[k]!r}" for k in keys
                if k in trained and k in applied and trained[k] != applied[k]]

    if trained.get("kind") != applied.get("kind"):
        return [f"kind {trained.get('kind')!r} vs {applied.get('kind')!r}"]
    found = diff(("identities",))
    if applied.get("kind") == "synthetic":
        found += diff(SYNTHETIC_KEYS)
    elif not ("identities" in trained and "identities" in applied):
        found += diff(("spec",))
    return found


def model_mismatch(config: dict[str, Any], dataset: Dataset) -> str | None:
    """One phrase saying how the model's training data differs from ``dataset``, or None when they agree.

    A checkpoint with nothing recorded about its data (no ``dataset``, no fingerprint) is not judged (None).
    """
    return identity_mismatch(recorded_fingerprint(config), dataset)


def identity_mismatch(trained: dict[str, Any] | None, dataset: Dataset) -> str | None:
    """:func:`model_mismatch` for a fingerprint (a plug-in's ``training_fingerprint()``); None: same people or
    nothing known."""
    if trained is None:
        return None
    found = differences(trained, dataset_fingerprint(dataset))
    if not found:
        return None
    return (f"it was trained on {trained.get('spec', trained.get('kind'))} and is applied to {dataset.spec}, "
            f"whose people differ ({'; '.join(found)})")


def domain_mismatch(trained: dict[str, Any] | None, dataset: Dataset) -> str | None:
    """How the *kind* of data a model learned from differs from ``dataset``'s (None: same kind, or unknown).

    What a detector or an appearance model learned is what images look like, not who is in them: rendered
    frames of the embedded benchmark and real footage differ in everything a network sees, so applying one to
    the other is said, once, with the run's numbers (they stand, but read them as such)."""
    if not trained or trained.get("kind") in (None, dataset.kind):
        return None
    return (f"it learned from {trained.get('spec', trained.get('kind'))} ({trained.get('kind')} data) only and is "
            f"applied to {dataset.spec} ({dataset.kind} data)")
