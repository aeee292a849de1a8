"""mot-bench: a Gymnasium-style benchmark harness for pedestrian tracking, re-ID and OOD detection.

Importing the package registers its environments under the ``mot_bench/`` namespace.
"""
from __future__ import annotations

__version__ = "0.1.0"


def _register() -> None:
    from mot_bench.envs import register_envs

    register_envs()


_register()
