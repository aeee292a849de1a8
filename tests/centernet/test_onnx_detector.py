"""ONNX detectors: YOLOv5 / YOLOv8 decoding on tiny graphs with known outputs, letterbox mapping, layout and
parameter errors, and the exported centernet graph against PyTorch."""
from __future__ import annotations

import sys

import numpy as np
import pytest
import torch

onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
from onnx import TensorProto, helper, numpy_helper  # noqa: E402

from mot_bench.cli import main  # noqa: E402
from mot_bench.centernet.checkpoint import save_checkpoint  # noqa: E402
from mot_bench.centernet.model import CenterNetSmall  # noqa: E402
from mot_bench.centernet.onnx_export import export_onnx, probe_frame, runtime_difference  # noqa: E402
from mot_bench.detectors.centernet import CenterNetDetector  # noqa: E402
from mot_bench.detectors.onnx import OnnxDetector, letterbox  # noqa: E402
from mot_bench.errors import ConfigError, MotBenchError, PluginError  # noqa: E402


def _constant_model(path, output: np.ndarray, input_hw=(64, 64)) -> str:
    """An ONNX graph with an image input whose one output is ``output`` plus 0 x the input's mean."""
    value = numpy_helper.from_array(output.astype(np.float32), "value")
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["mean"], keepdims=0),
        helper.make_node("Mul", ["mean", "zero"], ["nothing"]),
        helper.make_node("Add", ["value", "nothing"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes, "constant", [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, *input_hw])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, list(output.shape))],
        initializer=[value, numpy_helper.from_array(np.zeros((), np.float32), "zero")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return str(path)


FRAME = np.zeros((32, 64, 3), np.uint8)  # letterboxed into 64x64: scale 1, 16 px of grey above and below


def test_letterbox_keeps_the_aspect_ratio_and_centres_the_frame():
    image, scale, (dx, dy) = letterbox(np.zeros((32, 64, 3), np.uint8), (64, 64))
    assert image.shape == (64, 64, 3) and scale == 1.0 and (dx, dy) == (0.0, 16.0)
    assert image[0, 0, 0] == 114 and image[16, 0, 0] == 0
    _, scale, (dx, dy) = letterbox(np.zeros((360, 640, 3), np.uint8), (640, 640))
    assert scale == 1.0 and dy == 140.0


def test_yolov5_rows_objectness_times_person_score_mapped_back_through_the_letterbox(tmp_path):
    # rows: cx cy w h objectness person other; N=4 > 5+C=7? no: make N=9 rows so the layout is unambiguous
    rows = np.zeros((1, 9, 7), np.float32)
    rows[0, 0] = [20, 26, 10, 8, 0.9, 0.8, 0.1]  # person: score 0.72
    rows[0, 1] = [40, 40, 12, 20, 1.0, 0.02, 0.99]  # another class: below min_score as a person
    rows[0, 2] = [21, 26, 10, 8, 0.9, 0.7, 0.0]  # near-duplicate of row 0: removed by NMS
    det = OnnxDetector(model=_constant_model(tmp_path / "v5.onnx", rows), min_score=0.05)
    assert det.layout == "yolov5" and det.input_hw == (64, 64)
    out = det.detect(1, FRAME)
    np.testing.assert_allclose(out, [[15.0, 6.0, 10.0, 8.0, 0.72]], atol=1e-5)


def test_yolov8_columns_person_score_without_objectness(tmp_path):
    cols = np.zeros((1, 6, 10), np.float32)  # 4 + 2 classes, 10 candidates
    cols[0, :, 0] = [32, 32, 16, 30, 0.6, 0.3]
    cols[0, :, 1] = [10, 30, 6, 12, 0.2, 0.9]  # person 0.2
    cols[0, :, 2] = [50, 30, 6, 12, 0.01, 0.9]  # below min_score
    det = OnnxDetector(model=_constant_model(tmp_path / "v8.onnx", cols), min_score=0.05)
    assert det.layout == "yolov8"
    out = det.detect(1, FRAME)
    np.testing.assert_allclose(out, [[24.0, 1.0, 16.0, 30.0, 0.6], [7.0, 8.0, 6.0, 12.0, 0.2]], atol=1e-5)
    # the second class as "person"
    other = OnnxDetector(model=str(tmp_path / "v8.onnx"), person_class=1, min_score=0.5).detect(1, FRAME)
    assert len(other) == 2 and np.allclose(sorted(other[:, 4]), [0.9, 0.9])


def test_layouts_that_match_nothing_name_the_shapes(tmp_path, capsys):
    square = _constant_model(tmp_path / "square.onnx", np.zeros((1, 7, 7), np.float32))
    with pytest.raises(MotBenchError, match=r"\[\[1, 7, 7\]\] match no known layout"):
        OnnxDetector(model=square)
    assert OnnxDetector(model=square, format="yolov5").layout == "yolov5"  # an explicit format decides
    flat = _constant_model(tmp_path / "flat.onnx", np.zeros((5,), np.float32))
    assert main(["detect", "--detector", "onnx", "--detector-param", f"model={flat}", "--dataset", "synthetic:tiny"]) == 2
    err = capsys.readouterr().err
    assert "[[5]] match no known layout" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("params, message", [
    ({"format": "yolo"}, "format='yolo'"),
    ({"input_size": 100}, "multiple of 32"),
    ({"person_class": -1}, "person_class"),
    ({"model": "/nonexistent.onnx"}, "no such ONNX file"),
    ({"model": ""}, "needs --detector-param model="),
])
def test_bad_parameters_are_one_line_errors(tmp_path, params, message):
    model = _constant_model(tmp_path / "v5.onnx", np.zeros((1, 9, 7), np.float32))
    with pytest.raises(MotBenchError, match=message):
        OnnxDetector(**{"model": model, **params})


def test_a_frame_of_the_wrong_shape_is_refused(tmp_path):
    det = OnnxDetector(model=_constant_model(tmp_path / "v5.onnx", np.zeros((1, 9, 7), np.float32)))
    with pytest.raises(ConfigError, match=r"shape \(H, W, 3\)"):
        det.detect(1, np.zeros((32, 64), np.uint8))


def test_missing_onnxruntime_names_the_extra(tmp_path, monkeypatch):
    model = _constant_model(tmp_path / "v5.onnx", np.zeros((1, 9, 7), np.float32))
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    with pytest.raises(PluginError, match=r"pip install 'mot-bench\[onnx\]'"):
        OnnxDetector(model=model)


def test_exported_detector_gives_the_pytorch_boxes(tmp_path):
    torch.manual_seed(3)
    net = CenterNetSmall().eval()
    with torch.no_grad():  # a spread-out heatmap, as a trained one has (an untrained one is ~0.1 everywhere: ties)
        net.heatmap[-1].weight.mul_(200.0)
    folder = tmp_path / "ckpt"
    save_checkpoint(folder, net.state_dict(), {"width": "small"})
    path = export_onnx(net, tmp_path / "det.onnx")
    ours = CenterNetDetector(model=str(folder))
    theirs = OnnxDetector(model=str(path))
    assert theirs.layout == "centernet"
    frame = probe_frame(1)
    assert runtime_difference(ours.predictor.model, theirs.session, frame)["box_px"] <= 0.01
    a, b = ours.detect(1, frame), theirs.detect(1, frame)
    assert a.shape == b.shape and len(a) > 0
    assert np.abs(a - b).max() <= 0.01


def test_export_cli_writes_a_checked_file_and_refuses_other_detectors(tmp_path, capsys, detector_fold0_only):
    torch.manual_seed(0)
    folder = tmp_path / "ckpt"
    save_checkpoint(folder, CenterNetSmall().state_dict(), {"width": "small"})
    out = tmp_path / "x.onnx"
    assert main(["export", "--detector-param", f"model={folder}", "--out", str(out)]) == 0
    assert out.is_file() and "boxes within" in capsys.readouterr().err
    assert main(["export", "--detector", "hog", "--out", str(tmp_path / "h.onnx")]) == 2
    assert "only the centernet detector" in capsys.readouterr().err
    assert main(["export", "--fold", "7", "--out", str(tmp_path / "f.onnx")]) == 2
    assert "no committed centernet detector for fold 7" in capsys.readouterr().err
    assert not (tmp_path / "f.onnx").exists()
