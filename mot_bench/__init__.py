"""mot-bench: a Gymnasium-style benchmark harness for pedestrian tracking, re-ID and OOD detection.

Importing the package registers its environments under the ``mot_bench/`` namespace.
"""
from __future__ import annotations

import os

# FFmpeg writes its own decoder complaints ("[mjpeg @ 0x...] overread 8") straight to stderr; a broken video is
# reported by mot_bench.data.video's DatasetFormatError instead, so that a CLI error stays one line. OpenCV reads
# this once, when its FFmpeg backend first opens or writes any file, so it is set on the package's import, before
# anything (a user's or a test's own cv2.VideoWriter included) can touch FFmpeg. Set it yourself to see FFmpeg.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

__version__ = "0.1.0"


def _register() -> None:
    from mot_bench.envs import register_envs

    register_envs()


_register()
