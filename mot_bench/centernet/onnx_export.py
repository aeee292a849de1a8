"""Exporting the learned detector to ONNX (``mot-bench export``) and checking the export against PyTorch.

The graph takes ``images`` (B, 3, H, W) float RGB in [0, 1] with H, W multiples of 16 (dynamic) and returns the
raw heads ``heatmap`` (B, 1, H/4, W/4) logits, ``size`` and ``offset`` (B, 2, H/4, W/4); decoding (peaks, NMS)
stays outside the graph, the same code for both runtimes (:mod:`mot_bench.centernet.decode`), so the ``onnx``
detector with ``format=centernet`` gives the PyTorch detector's boxes. Written with PyTorch's TorchScript-based
exporter (opset 17), which needs no extra package.
"""
from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np
import torch

from mot_bench.centernet.model import CenterNetSmall
from mot_bench.io import write_bytes_atomic

INPUT = "images"
OUTPUTS = ("heatmap", "size", "offset")
OPSET = 17
PROBE_HW = (368, 640)  # a 640x360 frame after padding to a multiple of 16


def export_onnx(model: CenterNetSmall, path: str | Path, metadata: dict[str, str] | None = None) -> Path:
    """Write ``model`` (eval mode) as ONNX to ``path``, atomically, with ``metadata`` as the model's metadata
    properties (e.g. :data:`mot_bench.detectors.onnx.FINGERPRINT_KEY`). Needs the ``onnx`` package (``pip install 'mot-bench[onnx]'``)."""
    try:
        import onnx
    except ImportError:
        from mot_bench.errors import ConfigError

        raise ConfigError("export needs the onnx package: pip install 'mot-bench[onnx]'") from None
    model = model.eval()
    buffer = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(model, (torch.zeros(1, 3, *PROBE_HW),), buffer, dynamo=False, input_names=[INPUT],
                          output_names=list(OUTPUTS), opset_version=OPSET,
                          dynamic_axes={INPUT: {0: "batch", 2: "height", 3: "width"},
                                        **{o: {0: "batch", 2: "h4", 3: "w4"} for o in OUTPUTS}})
    graph = onnx.load_from_string(buffer.getvalue())
    for key, value in sorted((metadata or {}).items()):
        graph.metadata_props.add(key=key, value=value)
    path = Path(path)
    write_bytes_atomic(path, graph.SerializeToString())
    return path


def probe_frame(seed: int = 0) -> np.ndarray:
    """A fixed 640x360 RGB frame of smooth blobs (the export check's input)."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, size=(23, 40, 3), dtype=np.uint8)
    import cv2

    return cv2.resize(small, (640, 360), interpolation=cv2.INTER_CUBIC)


def runtime_difference(model: CenterNetSmall, session: object, frame: np.ndarray) -> dict[str, float]:
    """Largest differences between PyTorch and an ONNX Runtime ``session`` of ``model`` on ``frame``: of the box
    every output cell decodes to (``box_px``, pixels) and of the heatmap probability (``score``)."""
    from mot_bench.centernet.decode import dense_boxes
    from mot_bench.centernet.predict import frames_to_tensor

    x = frames_to_tensor([frame])
    with torch.inference_mode():
        heat, size, offset = model.eval()(x)
    o_heat, o_size, o_offset = (torch.from_numpy(a) for a in session.run(None, {INPUT: x.numpy()}))  # type: ignore[attr-defined]
    box = (dense_boxes(size, offset) - dense_boxes(o_size, o_offset)).abs().max()
    score = (torch.sigmoid(heat) - torch.sigmoid(o_heat)).abs().max()
    return {"box_px": float(box), "score": float(score)}
