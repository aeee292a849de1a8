"""Person detectors exported to ONNX, run through ONNX Runtime (the optional extra ``mot-bench[onnx]``).

Output layouts (``format``; ``auto`` picks by the output shapes):
- ``centernet``: this project's detector from ``mot-bench export`` (three outputs: heatmap, size, offset at
  stride 4); the frame is zero-padded to a multiple of 16 and decoded exactly as the PyTorch detector does.
- ``yolov5``: one output (1, N, 5 + C), rows ``cx, cy, w, h, objectness, class scores...``; score =
  objectness x the person class's score (YOLOv5's own rule).
- ``yolov8``: one output (1, 4 + C, N) (YOLOv8 / YOLO11 exports), columns ``cx, cy, w, h, class scores...``;
  score = the person class's score (no objectness).
YOLO inputs are letterboxed as Ultralytics does: the frame scaled to fit ``input_size`` (the model's own input
size when its shape is fixed) keeping its aspect ratio, the rest padded with grey 114, RGB / 255; boxes are mapped
back to frame pixels. Boxes below ``min_score`` are dropped and the rest go through ``cv2.dnn.NMSBoxes``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mot_bench.data.sequence import Sequence
from mot_bench.detectors.base import Detector
from mot_bench.threads import ThreadPolicy
from mot_bench.errors import ConfigError, MotBenchError, PluginError

FORMATS = ("auto", "centernet", "yolov5", "yolov8")
LETTERBOX_GREY = 114


class OnnxModelError(MotBenchError):
    """An ONNX file that is missing, unreadable, or whose outputs match no known layout."""


def _session(path: str, policy: ThreadPolicy) -> Any:
    """The policy's session of ``path``; a missing onnxruntime, file or unreadable model is one line."""
    try:
        import onnxruntime  # noqa: F401 - the one-line error when it is missing
    except ImportError:
        raise PluginError("the onnx detector needs onnxruntime: pip install 'mot-bench[onnx]'") from None
    file = Path(path)
    if not path:
        raise ConfigError("the onnx detector needs --detector-param model=FILE.onnx")
    if not file.is_file():
        raise OnnxModelError(f"{file}: no such ONNX file")
    try:
        return policy.onnx_session(str(file))
    except Exception as exc:  # noqa: BLE001 - onnxruntime raises its own exception types for unreadable files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise OnnxModelError(f"{file}: not a readable ONNX model ({first[:200]})") from None


def _dims(shape: Any) -> list[Any]:
    return [d if isinstance(d, int) else None for d in shape]


def detect_layout(output_shapes: list[list[Any]]) -> str:
    """``centernet``, ``yolov5`` or ``yolov8`` from the outputs' shapes (None = dynamic); OnnxModelError otherwise."""
    shapes = [_dims(s) for s in output_shapes]
    if len(shapes) == 3 and all(len(s) == 4 for s in shapes) and [s[1] for s in shapes] == [1, 2, 2]:
        return "centernet"
    if len(shapes) >= 1 and len(shapes[0]) == 3 and shapes[0][0] in (1, None):
        _, a, b = shapes[0]
        if a is not None and b is not None and a != b:
            return "yolov5" if a > b else "yolov8"
    raise OnnxModelError(f"ONNX outputs {output_shapes} match no known layout (centernet: 3 outputs (B,1|2|2,H,W); "
                      "yolov5: (1, N, 5+C); yolov8: (1, 4+C, N)); give --detector-param format=yolov5|yolov8")


def letterbox(frame: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, float, tuple[float, float]]:
    """``frame`` scaled to fit ``size`` (h, w) keeping its aspect ratio, centred on grey: (image, scale, (dx, dy))."""
    import cv2  # on use: listing the detectors (mot-bench list) needs no OpenCV

    h, w = frame.shape[:2]
    th, tw = size
    scale = min(th / h, tw / w)
    nh, nw = max(int(round(h * scale)), 1), max(int(round(w * scale)), 1)
    resized = cv2.resize(frame, (nw, nh), interpolation=cv2.INTER_LINEAR)
    out = np.full((th, tw, 3), LETTERBOX_GREY, dtype=np.uint8)
    dy, dx = (th - nh) // 2, (tw - nw) // 2
    out[dy:dy + nh, dx:dx + nw] = resized
    return out, scale, (float(dx), float(dy))


def decode_yolo(output: np.ndarray, layout: str, person_class: int, min_score: float) -> np.ndarray:
    """(1, N, 5+C) or (1, 4+C, N) -> (M, 5) ``x y w h score`` in network-input pixels, score >= ``min_score``."""
    out = np.asarray(output, dtype=np.float64)
    if out.ndim != 3 or out.shape[0] != 1:
        raise ConfigError(f"YOLO output of shape {tuple(out.shape)}: expected (1, N, 5+C) or (1, 4+C, N)")
    rows = out[0] if layout == "yolov5" else out[0].T
    first_class = 5 if layout == "yolov5" else 4
    if rows.shape[1] <= first_class + person_class:
        raise ConfigError(f"{layout} output of shape {tuple(out.shape)} has {rows.shape[1] - first_class} classes; "
                          f"person_class {person_class} is out of range")
    score = rows[:, first_class + person_class]
    if layout == "yolov5":
        score = score * rows[:, 4]
    keep = score >= min_score
    r, s = rows[keep], score[keep]
    return np.column_stack([r[:, 0] - r[:, 2] / 2, r[:, 1] - r[:, 3] / 2, r[:, 2], r[:, 3], s])


#: the ONNX metadata key holding a checkpoint's training-data fingerprint (JSON), written by ``mot-bench export``
FINGERPRINT_KEY = "mot_bench_fingerprint"
#: the working resolution (:mod:`mot_bench.centernet.resolution`) ``mot-bench export`` records for a centernet model
INPUT_SIZE_KEY = "mot_bench_input_size"


class OnnxDetector(Detector):
    """A person detector exported to ONNX (YOLOv5, YOLOv8 / YOLO11, or this project's own), run by ONNX Runtime.

    Parameters:
        model: path of the .onnx file (required).
        format: auto (default: from the output shapes), centernet, yolov5 or yolov8.
        input_size: YOLO letterbox size in pixels when the model's input size is dynamic (default 640, the
            Ultralytics export default). A ``centernet`` export runs at the working resolution ``mot-bench export``
            recorded in it (frames scaled to fit, boxes mapped back, as the PyTorch detector), native without one.
        person_class: class index of "person" (default 0, as in COCO-trained YOLO models).
        min_score: drop boxes scoring below this (default 0.05, for the whole AP curve; trackers threshold again).
        nms_iou: IoU of cv2.dnn.NMSBoxes (default 0.6 for centernet, as the PyTorch detector; 0.45 for YOLO,
            Ultralytics' default; 1 = no NMS).
        threads: frames run at once where the harness hands over several (default 0: as many as cores are free;
            N: always N), each on an ONNX Runtime session of one intra-op thread without spinning, as the centernet
            detector and for the same reasons: the boxes are the same bits whatever this count or the load.
    """

    needs_frames = True

    def __init__(self, model: str = "", format: str = "auto", input_size: int = 640, person_class: int = 0,
                 min_score: float = 0.05, nms_iou: float | None = None, threads: int = 0) -> None:
        if format not in FORMATS:
            raise ConfigError(f"format={format!r}: expected one of {', '.join(FORMATS)}")
        if input_size < 32 or input_size % 32:
            raise ConfigError(f"input_size must be a multiple of 32 (YOLO's stride), got {input_size}")
        if person_class < 0:
            raise ConfigError(f"person_class must be >= 0, got {person_class}")
        if not 0.0 <= min_score <= 1.0:
            raise ConfigError(f"min_score must be in [0, 1], got {min_score}")
        self.model_path = model
        self.policy = ThreadPolicy(threads)  # frames at once (detect_frames)
        self.session = _session(model, ThreadPolicy(1))  # one intra-op thread: the same bits always
        inputs = self.session.get_inputs()
        if len(inputs) != 1:
            raise ConfigError(f"{model}: expected one image input, the model has {len(inputs)}")
        self.input_name = inputs[0].name
        shapes = [list(o.shape) for o in self.session.get_outputs()]
        found = detect_layout(shapes) if format == "auto" else format
        if format != "auto" and format != "centernet" and (len(shapes) < 1 or len(shapes[0]) != 3):
            raise OnnxModelError(f"{model}: format={format} needs a (1, N, 5+C) / (1, 4+C, N) output, found {shapes}")
        if format == "centernet" and detect_layout_or_none(shapes) != "centernet":
            raise OnnxModelError(f"{model}: format=centernet needs three outputs (B,1|2|2,H,W), found {shapes}")
        self.layout = found
        self.working_size = None  # a centernet export's working resolution, from its metadata
        if found == "centernet":
            from mot_bench.centernet.resolution import parse_input_size

            recorded = self.session.get_modelmeta().custom_metadata_map.get(INPUT_SIZE_KEY)
            self.working_size = parse_input_size(recorded, f"{model}'s {INPUT_SIZE_KEY}") if recorded else None
        in_shape = _dims(inputs[0].shape)
        fixed = len(in_shape) == 4 and in_shape[2] is not None and in_shape[3] is not None
        self.input_hw = (in_shape[2], in_shape[3]) if fixed else (int(input_size), int(input_size))
        self.person_class = int(person_class)
        self.min_score = float(min_score)
        self.nms_iou = float(nms_iou) if nms_iou is not None else (0.6 if found == "centernet" else 0.45)
        if not 0.0 < self.nms_iou <= 1.0:
            raise ConfigError(f"nms_iou must be in (0, 1] (1 = no NMS), got {self.nms_iou}")

    def training_fingerprint(self) -> dict[str, Any] | None:
        """The training-data fingerprint ``mot-bench export`` writes into the model's metadata (None for an export
        of another origin: a YOLO model says nothing of its data)."""
        import json

        raw = self.session.get_modelmeta().custom_metadata_map.get(FINGERPRINT_KEY)
        try:
            found = json.loads(raw) if raw else None
        except ValueError:
            return None
        return found if isinstance(found, dict) else None

    def reset(self, sequence: Sequence, seed: int = 0) -> None:
        super().reset(sequence, seed)

    def detect(self, frame_number: int, frame: np.ndarray | None) -> np.ndarray:
        if frame is None:
            raise ConfigError("the onnx detector needs frames")
        return self._detect_one(frame)

    def detect_frames(self, frame_numbers: list[int], frames: list[np.ndarray | None]) -> list[np.ndarray]:
        """Several frames on the policy's free cores at once (one session of one intra-op thread; ONNX Runtime's
        ``run`` may be called from several threads): what ``detect`` gives for each."""
        if any(frame is None for frame in frames):
            raise ConfigError("the onnx detector needs frames")
        return self.policy.map(self._detect_one, frames)  # type: ignore[arg-type]

    def _detect_one(self, frame: np.ndarray) -> np.ndarray:
        from mot_bench.centernet.decode import nms
        from mot_bench.centernet.predict import check_frames, frames_to_tensor

        if self.layout == "centernet":
            import torch

            from mot_bench.centernet.decode import peaks

            from mot_bench.centernet.resolution import boxes_to_frame, to_working

            check_frames([frame])  # before any resize
            working, scale = to_working(frame, self.working_size)
            x = frames_to_tensor([working]).numpy()
            heat, size, offset = self.session.run(None, {self.input_name: x})
            dets = peaks(torch.from_numpy(heat), torch.from_numpy(size), torch.from_numpy(offset),
                         min_score=self.min_score)[0]
            return boxes_to_frame(nms(dets, self.nms_iou), scale)
        check_frames([frame])  # the same input checks (RGB uint8 (H, W, 3))
        image, scale, (dx, dy) = letterbox(frame, self.input_hw)
        x = np.ascontiguousarray(image.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0
        output = self.session.run(None, {self.input_name: x})[0]
        dets = decode_yolo(output, self.layout, self.person_class, self.min_score)
        dets[:, 0] = (dets[:, 0] - dx) / scale
        dets[:, 1] = (dets[:, 1] - dy) / scale
        dets[:, 2:4] /= scale
        dets = dets[np.argsort(-dets[:, 4], kind="stable")]
        return nms(dets, self.nms_iou)


def detect_layout_or_none(shapes: list[list[Any]]) -> str | None:
    try:
        return detect_layout(shapes)
    except OnnxModelError:
        return None
