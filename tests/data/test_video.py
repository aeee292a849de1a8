"""Frame sources: video files (cv2.VideoCapture) and numbered image folders; the ``video:PATH`` dataset."""
from __future__ import annotations

import multiprocessing
import pickle
from pathlib import Path

import cv2
import numpy as np
import pytest

from mot_bench.data.sequence import FrameSource
from mot_bench.data.video import ImageFolderFrames, VideoFrames, load_video
from mot_bench.errors import DatasetFormatError
from paths import SHARED_DATA

SHARED = SHARED_DATA
PETS_VIDEO = SHARED / "mot15" / "PETS09-S2L1" / "vtest.avi"

W, H, N = 64, 48, 30


def _frame_bgr(k: int) -> np.ndarray:
    """Frame k: blue channel high, green encodes k (MJPG is lossy, so values are far apart)."""
    img = np.zeros((H, W, 3), np.uint8)
    img[..., 0] = 200  # B
    img[..., 1] = (k * 8) % 256  # G
    return img


def _write_video(path: Path, n: int = N, fourcc: str = "MJPG", fps: float = 12.0) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (W, H))
    assert writer.isOpened()
    for k in range(1, n + 1):
        writer.write(_frame_bgr(k))
    writer.release()
    return path


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_video(tmp_path_factory.mktemp("video") / "clip.avi")


def test_video_properties_and_rgb_order(video: Path) -> None:
    v = VideoFrames(video)
    assert isinstance(v, FrameSource)
    assert (len(v), v.width, v.height) == (N, W, H)
    assert v.fps == pytest.approx(12.0)
    f = v[1]
    assert f.dtype == np.uint8 and f.shape == (H, W, 3)
    # written as BGR with blue high: RGB must have channel 2 high, channel 0 low
    assert f[..., 2].mean() > 180 and f[..., 0].mean() < 20


def test_video_frames_are_the_written_ones_in_order(video: Path) -> None:
    v = VideoFrames(video)
    greens = [float(v[k][..., 1].mean()) for k in range(1, N + 1)]
    assert np.allclose(greens, [(k * 8) % 256 for k in range(1, N + 1)], atol=4)


def test_random_access_equals_sequential(video: Path) -> None:
    v = VideoFrames(video)
    sequential = list(v)
    assert len(sequential) == N
    other = VideoFrames(video)
    for k in [20, 3, 3, 4, 9, 30, 1, 15, 16, 28]:  # backward, repeat, short forward, long forward jumps
        assert np.array_equal(other[k], sequential[k - 1]), k


def test_long_jumps_seek_or_grab_to_the_same_frames(tmp_path: Path) -> None:
    path = _write_video(tmp_path / "long.avi", n=200)
    sequential = list(VideoFrames(path))
    jumpy = VideoFrames(path)
    for k in [1, 120, 121, 10, 90, 190, 60, 61, 200, 100, 170, 180]:  # forward jumps beyond the grab window, and back
        assert np.array_equal(jumpy[k], sequential[k - 1]), k
    assert jumpy._seek_cost is not None and jumpy._frame_cost is not None


def test_threads_share_one_source(video: Path) -> None:
    from concurrent.futures import ThreadPoolExecutor

    v = VideoFrames(video)
    want = list(VideoFrames(video))
    order = [k for k in range(1, N + 1)] * 3
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda k: v[k], order))
    assert all(np.array_equal(g, want[k - 1]) for g, k in zip(got, order))


def test_returned_frames_are_independent(video: Path) -> None:
    v = VideoFrames(video)
    a = v[5]
    a[:] = 0
    assert v[5].max() > 0  # the cached decode was not modified through the returned array


def test_out_of_range_frame(video: Path) -> None:
    v = VideoFrames(video)
    with pytest.raises(IndexError, match="out of range 1..30"):
        v[0]
    with pytest.raises(IndexError):
        v[N + 1]


def test_scan_count_matches_header(video: Path) -> None:
    v = VideoFrames(video, count="scan")
    assert len(v) == N and v.length_verified
    assert VideoFrames(video).verify() == N


def test_pickle_drops_the_capture(video: Path) -> None:
    v = VideoFrames(video)
    first = v[7]
    w = pickle.loads(pickle.dumps(v))
    assert w._cap is None
    assert np.array_equal(w[7], first)


def _green_of(args: tuple[VideoFrames, int]) -> float:
    source, k = args
    return float(source[k][..., 1].mean())


def test_usable_in_forked_workers(video: Path) -> None:
    v = VideoFrames(video)
    v[3]  # parent holds an open capture
    with multiprocessing.get_context("fork").Pool(2) as pool:
        got = pool.map(_green_of, [(v, k) for k in (2, 10, 25)])
    assert np.allclose(got, [16, 80, 200], atol=4)
    assert float(v[4][..., 1].mean()) == pytest.approx(32, abs=4)  # the parent still reads fine


def test_truncated_video_names_the_frame(video: Path, tmp_path: Path) -> None:
    data = video.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    v = VideoFrames(cut)  # the AVI header still claims 30 frames
    assert len(v) == N
    with pytest.raises(DatasetFormatError, match=r"frame \d+ cannot be decoded .*truncated") as err:
        for _ in v:
            pass
    assert err.value.path == str(cut)
    assert VideoFrames(cut).verify() < N  # scanning fixes the count


def test_mp4v_video(tmp_path: Path) -> None:
    v = VideoFrames(_write_video(tmp_path / "clip.mp4", n=10, fourcc="mp4v"))
    assert len(v) == 10
    assert np.array_equal(v[8], list(v)[7])


@pytest.mark.parametrize(
    "content, problem",
    [(None, "does not exist"), (b"", "cannot open video|no decodable"), (b"not a video at all" * 50, "cannot open video|no decodable")],
)
def test_bad_video_files(tmp_path: Path, content: bytes | None, problem: str) -> None:
    path = tmp_path / "bad.mp4"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(DatasetFormatError, match=problem) as err:
        VideoFrames(path)
    assert str(path) in str(err.value)


def test_folder_is_not_a_video(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="not a video file"):
        VideoFrames(tmp_path)


# -- image folders ---------------------------------------------------------------------------------------------
def _write_images(folder: Path, n: int, name: str = "{k}.png") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(1, n + 1):
        assert cv2.imwrite(str(folder / name.format(k=k)), _frame_bgr(k))
    return folder


def test_image_folder_numeric_order(tmp_path: Path) -> None:
    folder = _write_images(tmp_path / "imgs", 12)  # 1.png .. 12.png: lexical order would put 10 before 2
    frames = ImageFolderFrames(folder)
    assert isinstance(frames, FrameSource)
    assert (len(frames), frames.width, frames.height) == (12, W, H)
    assert [int(frames[k][0, 0, 1]) for k in range(1, 13)] == [k * 8 for k in range(1, 13)]
    assert frames[1][0, 0, 2] == 200  # RGB: blue is the last channel


def test_image_folder_mot_names_and_pattern(tmp_path: Path) -> None:
    folder = _write_images(tmp_path / "img1", 3, "{k:06d}.jpg")
    (folder / "notes.txt").write_text("x")
    assert cv2.imwrite(str(folder / "000004.png"), _frame_bgr(4))
    assert len(ImageFolderFrames(folder)) == 4
    assert len(ImageFolderFrames(folder, pattern="*.jpg")) == 3


def test_image_folder_errors(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist"):
        ImageFolderFrames(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "readme.txt").write_text("no images")
    with pytest.raises(DatasetFormatError, match="no image files"):
        ImageFolderFrames(tmp_path / "empty")
    folder = _write_images(tmp_path / "broken", 3)
    (folder / "4.png").write_bytes(b"garbage, not a png")
    frames = ImageFolderFrames(folder)
    with pytest.raises(DatasetFormatError, match=r"frame 4") as err:
        frames[4]
    assert err.value.path.endswith("4.png")
    big = np.zeros((H * 2, W, 3), np.uint8)
    assert cv2.imwrite(str(folder / "4.png"), big)
    with pytest.raises(DatasetFormatError, match=r"frame 4\) is 64x96 but the first image is 64x48"):
        ImageFolderFrames(folder)[4]


def test_image_folder_unreadable_first_image(tmp_path: Path) -> None:
    folder = tmp_path / "bad"
    folder.mkdir()
    (folder / "000001.jpg").write_bytes(b"\xff\xd8 truncated")
    with pytest.raises(DatasetFormatError, match="cannot read image"):
        ImageFolderFrames(folder)


# -- load_video --------------------------------------------------------------------------------------------------
def test_load_video_file(video: Path) -> None:
    ds = load_video(video)
    assert ds.kind == "video" and ds.spec == f"video:{video}" and len(ds) == 1
    seq = ds["clip"]
    assert seq.gt is None and seq.detections is None and seq.has_frames
    assert (seq.info.length, seq.info.width, seq.info.height, seq.info.fps) == (N, W, H, pytest.approx(12.0))
    assert seq.info.dataset == "video"
    assert seq.frame(N).shape == (H, W, 3)


def test_load_video_image_folder(tmp_path: Path) -> None:
    folder = _write_images(tmp_path / "walk" / "img1", 5, "{k:06d}.jpg")
    ds = load_video(folder)
    assert ds.names() == ["walk"]  # named after the MOTChallenge sequence folder, not img1
    assert ds["walk"].info.length == 5 and ds["walk"].info.fps == 30.0
    assert load_video(folder, fps=7)["walk"].info.fps == 7.0


def test_load_video_missing(tmp_path: Path) -> None:
    with pytest.raises(DatasetFormatError, match="does not exist"):
        load_video(tmp_path / "missing.mp4")


@pytest.mark.skipif(not PETS_VIDEO.is_file(), reason="shared MOT15 data not available")
def test_real_pets_video() -> None:
    ds = load_video(PETS_VIDEO)
    seq = ds["vtest"]
    assert (seq.info.length, seq.info.width, seq.info.height) == (795, 768, 576)
    frames = seq.frames
    assert isinstance(frames, VideoFrames)
    head = [frames[k] for k in range(1, 6)]
    assert all(f.shape == (576, 768, 3) and f.dtype == np.uint8 for f in head)
    assert not np.array_equal(head[0], head[4])  # people move
    late = frames[700]
    again = VideoFrames(PETS_VIDEO)
    for k in range(695, 701):  # read forward from a seek
        got = again[k]
    assert np.array_equal(got, late)
    assert np.array_equal(frames[3], head[2])  # backward seek is exact
    assert frames[795].shape == (576, 768, 3)


def test_ffmpeg_stays_quiet_when_cv2_wrote_a_video_before_mot_bench_read_one(tmp_path: Path) -> None:
    """OpenCV reads FFmpeg's log level once, at its first FFmpeg use: importing the package must be enough."""
    import os
    import subprocess
    import sys

    script = (
        "import sys, cv2, numpy as np, mot_bench\n"  # the package only, not mot_bench.data.video
        f"w = cv2.VideoWriter({str(tmp_path / 'ok.avi')!r}, cv2.VideoWriter_fourcc(*'MJPG'), 10.0, (32, 24))\n"
        "w.write(np.zeros((24, 32, 3), np.uint8)); w.release()\n"
        "from mot_bench.cli import main\n"
        f"sys.exit(main(['run', '--tracker', 'iou', '--detector', 'hog', '--dataset', 'video:{tmp_path / 'bad.mp4'}',"
        f" '--output', {str(tmp_path / 'out')!r}]))\n"
    )
    (tmp_path / "bad.mp4").write_bytes(bytes(range(256)) * 64)
    env = {k: v for k, v in os.environ.items() if k != "OPENCV_FFMPEG_LOGLEVEL"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and "bad.mp4: cannot open video" in lines[0], lines
