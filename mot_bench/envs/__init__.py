"""Gymnasium environments, registered under the ``mot_bench/`` namespace when ``mot_bench`` is imported.

Versioned ids: a change that alters scores bumps the version (``-v0`` -> ``-v1``), as Gymnasium does.
``gymnasium.make("mot_bench:mot_bench/Tracking-v0")`` imports mot_bench and so registers them too.
Registration names entry points as strings, and this package imports neither Gymnasium nor the environment
module, so importing it (e.g. for :mod:`mot_bench.data.actions`, the action check the scorer shares) stays cheap.
"""
from __future__ import annotations

from typing import Any

ENV_IDS = {
    "mot_bench/Tracking-v0": "Multi-object tracking, frames and detections per step, reward sums to MOTA - 1.",
    "mot_bench/TrackingNoFrames-v0": "As Tracking-v0 without frames in the observation (no decoding).",
}


def register_envs() -> None:
    """Register every mot-bench environment with Gymnasium (idempotent; the ids and arguments are ``mot_bench._ENVS``)."""
    from mot_bench import _register_envs

    _register_envs()


def __getattr__(name: str) -> Any:
    if name == "TrackingEnv":  # imported on first use
        from mot_bench.envs.tracking import TrackingEnv

        return TrackingEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ENV_IDS", "TrackingEnv", "register_envs"]
