"""The shared training loop (mot_bench.training.loop) trains exactly what the trainers trained before it existed.

The digests below are the SHA-256 of the state dicts (keys sorted, raw tensor bytes) and the per-epoch losses of
2-epoch trainings on procedural patches, recorded with the trainers as they were before the loop was shared
(commit c559c79: train.py and simclr.py each with its own loop). Every trainer and its resumed run must
reproduce them bit for bit. They are tied to the pinned CPU build of torch (``torch==2.13.0``): another build
may round differently, so the test skips there rather than fail. They are also tied to the kernels torch picks for
the CPU: recorded where ``torch.backends.cpu.get_cpu_capability()`` is "AVX512"; an AVX2-only CPU (seen here: an AMD
EPYC) gives other digests for all four trainings, so the test skips there too.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import torch

from mot_bench.reid.simclr import SimCLRSettings, train_simclr
from mot_bench.reid.toy import toy_patches
from mot_bench.reid.train import TrainSettings, train_model

RECORDED_CPU_CAPABILITY = "AVX512"
pytestmark = [
    pytest.mark.skipif(not torch.__version__.startswith("2.13.0"),
                       reason=f"digests recorded with torch 2.13.0 CPU, this is {torch.__version__}"),
    pytest.mark.skipif(torch.backends.cpu.get_cpu_capability() != RECORDED_CPU_CAPABILITY,
                       reason=f"digests recorded on a CPU where torch uses its {RECORDED_CPU_CAPABILITY} kernels, "
                              f"this one uses {torch.backends.cpu.get_cpu_capability()}"),
]

QUIET = {"progress": False, "log": lambda m: None}
BASE = dict(epochs=2, batch_size=8, lr=2e-3, seed=3, threads=1, embedding_dim=16)
SUPERVISED = {
    "vmf": ({}, "c32362c358317690d3f240302667e45b9c924d2df3a0afa367c1ca634c4d2d0f",
            [1.3651819825172424, 1.1934709548950195]),
    "arcface": ({"model": "arcface"}, "336102e2818fc66b64e9a7a135667dea14b0056fa84f8ba79bcfe6ef2c22fa1f",
                [12.222678065299988, 3.850332736968994]),
    "vmf_vos": ({"vos": True, "vos_queue": 4, "vos_samples": 100, "vos_epsilon": 0.02, "vos_warmup": 1},
                "44b93e1ffcf6770b21af21afce2945422b7cc38e8d7da96940b06a56aac9e643",
                [1.3651819825172424, 1.6078678965568542]),
}
SIMCLR = ("e8a623eab1fb30e925dfd26c47ea97c62151a647d8dbc7cca7264ee378b53ab1", [2.599706768989563, 2.5113799571990967])


def digest(state: dict[str, torch.Tensor]) -> str:
    h = hashlib.sha256()
    for key in sorted(state):
        h.update(key.encode())
        h.update(state[key].detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def toy():
    data = toy_patches(n_ids=4, per_id=12, n_cams=3, seed=1)
    return data.select(data.cams == 0), data.select(data.cams == 1), data.select(data.cams == 2)


@pytest.mark.parametrize("name", sorted(SUPERVISED))
def test_supervised_training_is_bit_identical_to_before_the_shared_loop(tmp_path: Path, toy, name: str) -> None:
    learn, gallery, query = toy
    extra, expected, losses = SUPERVISED[name]
    result = train_model(TrainSettings(**{**BASE, **extra}), learn, tmp_path / "full", (gallery, query), **QUIET)
    assert digest(result.model.state_dict()) == expected
    assert [h["loss"] for h in result.history] == losses
    train_model(TrainSettings(**{**BASE, **extra, "epochs": 1}), learn, tmp_path / "part", **QUIET)
    resumed = train_model(TrainSettings(**{**BASE, **extra}), learn, tmp_path / "part", resume=True, **QUIET)
    assert digest(resumed.model.state_dict()) == expected


def test_simclr_training_is_bit_identical_to_before_the_shared_loop(tmp_path: Path, toy) -> None:
    learn, gallery, query = toy
    expected, losses = SIMCLR
    result = train_simclr(SimCLRSettings(**BASE), learn.patches, tmp_path / "full", (gallery, query), **QUIET)
    assert digest(result.model.state_dict()) == expected
    assert [h["loss"] for h in result.history] == losses
    train_simclr(SimCLRSettings(**{**BASE, "epochs": 1}), learn.patches, tmp_path / "part", **QUIET)
    resumed = train_simclr(SimCLRSettings(**BASE), learn.patches, tmp_path / "part", resume=True, **QUIET)
    assert digest(resumed.model.state_dict()) == expected
