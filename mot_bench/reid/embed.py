"""The inference API trackers call: load an encoder once, then ``embed(patches) -> (N, D)`` per frame.

    from mot_bench.reid import load_encoder
    enc = load_encoder("vmf")              # committed default (fold 0), or a checkpoint folder / model.pt
    emb = enc.embed(patches)               # uint8 (N, 64, 48, 3) RGB -> float32 (N, 128), unit rows
    enc.mean_directions                    # (C, 128) learned vMF means (None for ArcFace)
    enc.logits(emb)                        # (N, C) float64 classifier logits (MSP / energy OOD scores)
    enc.has_vos, enc.id_logit(emb)         # VOS models ("vmf_vos"): (N,) uncertainty logit, higher = ID
    enc.identities                         # (C,) identity of each mean direction
    pids, cos = enc.nearest_identity(emb)  # eq. 13
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from mot_bench.errors import ConfigError
from mot_bench.reid.checkpoint import load_model
from mot_bench.training.checkpoint import CheckpointError
from mot_bench.threads import ThreadPolicy
from mot_bench.reid.models import EMBED_BATCH, ReidModel, embed_patches, patches_to_tensor
from mot_bench.training.loop import resolve_device

#: patches per network call of :meth:`ReidEncoder.embed`: a fixed split of every batch, so its results never depend
#: on the thread count (torch's kernels split a batch's work by it); 8 was the fastest of 4-10 for 18 patches on 2
#: threads and on 1 (measured: 18 patches in 23 ms on 2 threads, 39 ms on 1, against 29 / 46 ms as one batch)
CHUNK = 8

__all__ = ["CHUNK", "EMBED_BATCH", "ReidEncoder", "embed_patches", "load_encoder"]
DEFAULT_MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
DEFAULT_NAMES = ("vmf", "arcface", "vmf_vos", "simclr")  # vmf_vos: vMF trained with VOS (thesis 6.1), has id_logit; simclr: no labels
PROTOCOLS = ("reid", "ood")  # reid: models/<name>/fold<K>; ood: models/ood/<name>/fold<K> (one-dataset setting)


def default_checkpoint(name: str, fold: int = 0, protocol: str = "reid") -> Path:
    """The committed checkpoint folder: ``mot_bench/models/<name>/fold<k>`` (protocol ``reid``: trained on the
    re-ID fold's learning split) or ``mot_bench/models/ood/<name>/fold<k>`` (protocol ``ood``: trained on the
    in-distribution identities of ``ood_split`` only)."""
    if name not in DEFAULT_NAMES:
        raise ConfigError(f"unknown default model {name!r}; choose one of {', '.join(DEFAULT_NAMES)} or give a checkpoint path")
    if protocol not in PROTOCOLS:
        raise ConfigError(f"unknown checkpoint protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)}")
    root = DEFAULT_MODELS_DIR if protocol == "reid" else DEFAULT_MODELS_DIR / "ood"
    folder = root / name / f"fold{fold}"
    if not (folder / "model.pt").is_file():
        raise CheckpointError(f"{folder}: no committed {name} checkpoint ({protocol} protocol) for fold {fold}")
    return folder


def resolve_model_ref(ref: str | Path, fold: int = 0, protocol: str = "reid") -> Path:
    """A default name (``vmf`` / ``arcface`` / ``vmf_vos`` / ``simclr``) -> the committed fold checkpoint; anything else is a path."""
    if isinstance(ref, str) and ref in DEFAULT_NAMES and not Path(ref).exists():
        return default_checkpoint(ref, fold, protocol)
    return Path(ref)


class ReidEncoder:
    """A loaded re-ID model for inference. Cheap to call per frame; not thread-safe across threads."""

    def __init__(self, model: ReidModel, config: dict[str, Any], path: Path | None = None,
                 device: str = "cpu") -> None:
        self.model = model.eval().to(resolve_device(device))
        self.config = config
        self.path = path
        self.kind: str = config["model"]
        self.identities = np.asarray(config.get("identities", []), dtype=np.int64)  # empty for simclr
        self.embedding_dim = int(config["embedding_dim"])
        #: how many threads :meth:`embed` uses (default: the free cores; set ``ThreadPolicy(n)`` for a fixed n)
        self.threads = ThreadPolicy(0)

    @property
    def weights_file(self) -> Path | None:
        """The ``model.pt`` these weights came from (what a run's cell key digests), None when built in memory."""
        if self.path is None:
            return None
        return self.path / "model.pt" if Path(self.path).is_dir() else Path(self.path)

    def training_fingerprint(self) -> dict[str, Any] | None:
        """The fingerprint of the data this model learned from (:mod:`mot_bench.data.fingerprint`)."""
        from mot_bench.data.fingerprint import recorded_fingerprint

        return recorded_fingerprint(self.config)

    def embed(self, patches: np.ndarray) -> np.ndarray:
        """uint8 RGB patches (N, 64, 48, 3) -> float32 unit embeddings (N, D). N may be 0.

        The patches go through the network in chunks of :data:`CHUNK`, on as many threads as :attr:`threads`
        gives (:meth:`mot_bench.threads.ThreadPolicy.map`): the same bits whatever the machine's load."""
        arr = np.asarray(patches)
        patches_to_tensor(arr[:0])  # the shape checks, for an empty batch too
        if arr.shape[0] == 0:
            return np.zeros((0, self.embedding_dim), dtype=np.float32)
        chunks = [arr[i:i + CHUNK] for i in range(0, arr.shape[0], CHUNK)]
        return np.concatenate(self.threads.map(self._embed_chunk, chunks))

    def _embed_chunk(self, chunk: np.ndarray) -> np.ndarray:
        return embed_patches(self.model.encoder, chunk, CHUNK).numpy()

    @property
    def mean_directions(self) -> np.ndarray | None:
        """The learned vMF mean directions (C, D) (class i is ``identities[i]``); None for ArcFace."""
        if self.kind != "vmf":
            return None
        return self.model.directions().detach().cpu().numpy().copy()

    @property
    def class_directions(self) -> np.ndarray:
        """Per-class directions of either head: vMF means or ArcFace's normalised class weights."""
        self._require_identities()
        return self.model.directions().detach().cpu().numpy().copy()

    def _require_identities(self) -> None:
        if self.kind == "simclr":
            raise ConfigError(f"{self.path or 'this model'}: simclr encoder has no identities (trained without labels)")

    def logits(self, embeddings: np.ndarray) -> np.ndarray:
        """(N, D) embeddings -> (N, C) float64 classifier logits of the head, for MSP / energy OOD scores.

        vMF: ``kappa * mu_c^T x``; ArcFace: ``s * cos(theta_c)`` (no margin: that is a training-time term).
        """
        from mot_bench.reid.vos import numpy_embeddings

        self._require_identities()
        x = numpy_embeddings(embeddings, self.embedding_dim)
        head = self.model.head
        scale = float(head.kappa) if self.kind == "vmf" else float(head.scale)
        return scale * (x @ self.class_directions.astype(np.float64).T)

    @property
    def has_vos(self) -> bool:
        """Whether the model was trained with VOS and so has the uncertainty head behind :meth:`id_logit`."""
        return getattr(self.model, "vos_head", None) is not None

    def id_logit(self, embeddings: np.ndarray) -> np.ndarray:
        """(N, D) embeddings -> (N,) float64 logit of the VOS uncertainty head; HIGHER = more in-distribution
        (thesis eq. 17: ID when above a threshold T)."""
        if not self.has_vos:
            raise ConfigError(f"{self.path or 'this model'}: the checkpoint has no VOS head (train it with --vos) for id_logit")
        logits = torch.from_numpy(self.logits(embeddings))
        with torch.no_grad():
            out = self.model.vos_head.id_logit(logits.to(next(self.model.parameters()).device))
        return out.cpu().numpy().astype(np.float64)

    def nearest_identity(self, embeddings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 13: the identity of the nearest class direction and its cosine similarity, per row."""
        sims = np.asarray(embeddings, dtype=np.float64) @ self.class_directions.astype(np.float64).T
        best = np.argmax(sims, axis=1)
        return self.identities[best], sims[np.arange(sims.shape[0]), best]


def load_encoder(ref: str | Path, fold: int = 0, expected_kind: str | None = None, device: str = "cpu",
                 protocol: str = "reid") -> ReidEncoder:
    """Load a checkpoint folder, its ``model.pt``, or a default name (``vmf``/``arcface``/``vmf_vos``, fold
    ``fold``; ``protocol="ood"`` for the one-dataset OOD models under ``mot_bench/models/ood/``)."""
    path = resolve_model_ref(ref, fold, protocol)
    model, config = load_model(path, expected_kind)
    return ReidEncoder(model, config, path, device)
