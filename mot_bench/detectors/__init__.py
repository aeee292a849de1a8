"""Detection sources: where the detections an environment emits come from (plug-ins, like trackers)."""
from mot_bench.detectors.base import Detector, sequence_rng

__all__ = ["Detector", "sequence_rng"]
