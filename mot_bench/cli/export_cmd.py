"""``mot-bench export``: the learned detector of a fold as an ONNX file for ``--detector onnx``.

After writing, the file is run through ONNX Runtime on a fixed probe frame and the box every output cell decodes
to is compared with PyTorch's (all cells, so the check does not depend on which peaks pass a threshold): a
difference above 0.01 px removes the file and exits non-zero.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mot_bench.errors import ConfigError, MotBenchError

MAX_BOX_DIFFERENCE_PX = 0.01


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export",
        help="export a fold's learned detector to ONNX (for --detector onnx)",
        description="Write the centernet detector of tracking fold K (the committed checkpoint, or "
        "--detector-param model=DIR) as an ONNX graph (input images (B,3,H,W) RGB in [0,1], H and W multiples of 16; "
        "outputs heatmap, size, offset at stride 4), then check it against PyTorch on a probe frame "
        f"(the box of every output cell within {MAX_BOX_DIFFERENCE_PX} px; needs onnxruntime, "
        "pip install 'mot-bench[onnx]').",
    )
    p.add_argument("--detector", default="centernet", help="the detector to export (only centernet has a network)")
    p.add_argument("--detector-param", action="append", default=[], metavar="NAME=VALUE",
                   help="detector hyper-parameter, e.g. model=DIR for a checkpoint of your own")
    p.add_argument("--fold", type=int, default=0, metavar="K", help="tracking fold of the committed checkpoint (default 0)")
    p.add_argument("--out", required=True, metavar="FILE.onnx", help="output file")
    p.add_argument("--no-check", action="store_true", help="skip the ONNX Runtime comparison")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from mot_bench import plugins
    from mot_bench.centernet.onnx_export import export_onnx, probe_frame
    from mot_bench.centernet.resolution import format_input_size
    from mot_bench.detectors.centernet import CenterNetDetector
    from mot_bench.detectors.onnx import FINGERPRINT_KEY, INPUT_SIZE_KEY

    cls = plugins.resolve("detectors", args.detector).load()
    if not (isinstance(cls, type) and issubclass(cls, CenterNetDetector)):
        raise ConfigError(f"--detector {args.detector}: only the centernet detector has a network to export")
    det, _ = plugins.build("detectors", args.detector, list(args.detector_param), fold=args.fold)
    out = Path(args.out)
    if out.suffix.lower() != ".onnx":
        raise ConfigError(f"--out {out}: the file name must end in .onnx")
    fingerprint = det.training_fingerprint()
    metadata = {INPUT_SIZE_KEY: format_input_size(det.predictor.input_size)}  # the working resolution travels along
    if fingerprint is not None:
        metadata[FINGERPRINT_KEY] = json.dumps(fingerprint, sort_keys=True)
    export_onnx(det.predictor.model, out, metadata)
    if not args.no_check:
        from mot_bench.centernet.onnx_export import runtime_difference
        from mot_bench.detectors.onnx import OnnxDetector

        try:
            onnx_det = OnnxDetector(model=str(out), format="centernet")
        except MotBenchError:
            out.unlink(missing_ok=True)
            raise
        diff = runtime_difference(det.predictor.model, onnx_det.session, probe_frame())
        if not diff["box_px"] <= MAX_BOX_DIFFERENCE_PX:
            out.unlink(missing_ok=True)
            raise ConfigError(f"{out}: ONNX Runtime's boxes differ from PyTorch's by {diff['box_px']:.4g} px on the "
                              "probe frame; file removed")
        print(f"checked against PyTorch on a probe frame: boxes within {diff['box_px']:.2g} px, heatmap within "
              f"{diff['score']:.2g}", file=sys.stderr)
    print(f"wrote {out} (detector {det.path})")
    return 0
