"""mot-bench: a Gymnasium-style benchmark harness for pedestrian tracking, re-ID and OOD detection."""
from __future__ import annotations

__version__ = "0.1.0"
