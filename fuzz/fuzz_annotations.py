"""atheris fuzz target: arbitrary bytes through every annotation parser; only DatasetFormatError may escape.

Run it (bounded):  python fuzz/fuzz_annotations.py -max_total_time=60 [-seed=1] [CORPUS_DIR]
Seed a corpus with one valid file per parser first:  python fuzz/fuzz_annotations.py --write-seeds CORPUS_DIR
The first input byte picks the parser; the rest is the file's content, written to one temporary file that
is reused for every input. Any other exception is a crash: libFuzzer saves the input as ``crash-<sha1>``
(reproduce with ``python fuzz/fuzz_annotations.py crash-<sha1>``) and it becomes a regression test in
tests/data/test_fuzz_parsers.py.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import atheris

with atheris.instrument_imports(include=["mot_bench"]):
    from mot_bench.data import mot, pdestre, visdrone
    from mot_bench.errors import DatasetFormatError

#: name -> parser called with the temporary file's path (all documented to raise DatasetFormatError only).
PARSERS: dict[str, Callable[[Path], Any]] = {
    "mot_gt_auto": lambda p: mot.read_mot_gt(p, "auto"),
    "mot_gt_mot15": lambda p: mot.read_mot_gt(p, "MOT15"),
    "mot_gt_mot17": lambda p: mot.read_mot_gt(p, "MOT17"),
    "mot_gt_mot20": lambda p: mot.read_mot_gt(p, "MOT20"),
    "mot_detections": mot.read_mot_detections,
    "mot_results": mot.read_mot_results,
    "mot_seqinfo": mot.read_seqinfo,
    "pdestre_wh": lambda p: pdestre.read_pdestre_annotation(p, "wh"),
    "pdestre_hw": lambda p: pdestre.read_pdestre_annotation(p, "hw"),
    "visdrone_annotation": visdrone.read_visdrone_annotation,
    "visdrone_results": visdrone.read_visdrone_results,
    "visdrone_results_pedestrian": lambda p: visdrone.read_visdrone_results(p, categories={-1, 1}),
}
NAMES = tuple(PARSERS)

_dir = Path(tempfile.mkdtemp(prefix="mot-bench-fuzz-"))
_file = _dir / "input.txt"


def parse_bytes(name: str, content: bytes) -> None:
    """Write ``content`` to the scratch file and parse it with ``PARSERS[name]``."""
    _file.write_bytes(content)
    try:
        PARSERS[name](_file)
    except DatasetFormatError as exc:
        # the documented error must name the file it is about
        if exc.path is None or Path(exc.path).name != _file.name:
            raise AssertionError(f"{name}: DatasetFormatError without the file's path: {exc}") from None


#: one valid file per parser family (the fuzzer mutates from these)
SEEDS: dict[str, bytes] = {
    "mot_gt_auto": b"1,1,10,20,30,40,1,1,0.5\n2,1,11.5,20,30,40,0,7,1\n2,2,1,2,3,4,1,1,1\n",
    "mot_gt_mot15": b"1,1,10,20,30,40,1,-1,-1,-1\n1,2,1e1,2,3,4,0,-1,-1,-1\n",
    "mot_detections": b"1,-1,10,20,30,40,0.9,-1,-1,-1\n1,-1,10,20,30,40,0.5\n",
    "mot_results": b"1,1,10,20,30,40,1,-1,-1,-1\n2,1,10,20,30,40\n",
    "mot_seqinfo": b"[Sequence]\nname=seq\nimDir=img1\nframeRate=30\nseqLength=10\nimWidth=64\nimHeight=48\n",
    "pdestre_wh": b"1,1,10,20,30,40,-1,-1,-1,-1,0,1,2,3,4,5,0,1,2,3,0,12,9,6,7\n"
                  b"2,-1,1,2,3,4,-1,-1,-1,-1,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0\n",
    "visdrone_annotation": b"1,1,10,20,30,40,1,1,0,0\n1,2,5,5,9,9,0,0,0,0\n1,3,5,5,9,9,1,2,1,2\n",
    "visdrone_results": b"1,1,10,20,30,40,0.9,1,-1,-1\n2,1,10.5,20,30,40,0.8,-1,-1,-1,\n",
}


def write_seeds(folder: str | Path) -> None:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, content in SEEDS.items():
        (folder / f"seed-{name}").write_bytes(bytes([NAMES.index(name)]) + content)


def test_one_input(data: bytes) -> None:
    if not data:
        return
    parse_bytes(NAMES[data[0] % len(NAMES)], data[1:])


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--write-seeds":
        write_seeds(sys.argv[2])
        return
    atheris.Setup(sys.argv, test_one_input)
    try:
        atheris.Fuzz()
    finally:
        try:
            _file.unlink()
            os.rmdir(_dir)
        except OSError:
            pass


if __name__ == "__main__":
    main()
