"""Every heavy command on real Ray gives a local run's bytes (issue #32): a two-node cluster made on this machine
(``ray start --head`` and a second ``ray start --address`` node, stopped by the fixture), a worker killed mid-job,
Ctrl-C of the driver, and the local Ray that mot-bench starts itself, which nothing outside the machine can reach."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from paths import TESTS

pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'mot-bench[ray]'")
pytestmark = pytest.mark.slow  # the only cluster check, about 90 s: `python -m pytest -m slow` (CI runs it)

TINY = "synthetic:tiny"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
       "RAY_USAGE_STATS_ENABLED": "0"}


def mot_bench(*args: str, timeout: float = 600, check: bool = True) -> subprocess.CompletedProcess:
    """The console command, as a user runs it (a process of its own)."""
    proc = subprocess.run([sys.executable, "-m", "mot_bench", *args], capture_output=True, text=True, timeout=timeout,
                          env=ENV, check=False)
    if check:
        # the head too: a Ray abort prints its cause first, then a long C++ stack
        assert proc.returncode == 0, proc.stderr[:1500] + "\n...\n" + proc.stderr[-1500:]
    return proc


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _ray(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "ray.scripts.scripts", *args], env=ENV, capture_output=True, timeout=180,
                   check=True)


@pytest.fixture(scope="module")
def cluster():
    """A head and a second node on this machine, one CPU each, bounded in time; stopped after the module."""
    port = _free_port()
    address = f"127.0.0.1:{port}"
    try:
        _ray("start", "--head", "--port", str(port), "--num-cpus", "1", "--node-ip-address", "127.0.0.1",
             "--include-dashboard", "false", "--disable-usage-stats")
        _ray("start", "--address", address, "--num-cpus", "1", "--node-ip-address", "127.0.0.1",
             "--disable-usage-stats")
        probe = ("import ray, time\nray.init(address=%r, log_to_driver=False)\n"
                 "for _ in range(60):\n    if len([n for n in ray.nodes() if n['Alive']]) == 2: break\n"
                 "    time.sleep(1)\nprint(len([n for n in ray.nodes() if n['Alive']]))\n") % address
        nodes = subprocess.run([sys.executable, "-c", probe], env=ENV, capture_output=True, text=True, timeout=120)
        assert nodes.stdout.strip().splitlines()[-1] == "2", nodes.stderr[-1000:]
        yield address
    finally:
        subprocess.run([sys.executable, "-m", "ray.scripts.scripts", "stop", "--force"], env=ENV, capture_output=True,
                       timeout=120, check=False)


def _files(folder: Path, pattern: str = "*.txt") -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob(pattern))}


def _numbers(out: str) -> dict:
    data = json.loads(out)
    data.pop("speed", None)  # frames per second: the machine's
    return data


def test_run_detect_train_reid_and_leaderboard_on_the_cluster_give_the_local_bytes(cluster, tmp_path):
    ray = ("--executor", "ray", "--address", cluster)
    # run: every cell of synthetic:tiny's fold 0
    local = mot_bench("run", "--tracker", "sort", "--dataset", TINY, "--split", "all", "-o", str(tmp_path / "l"),
                      "--json", "-q")
    remote = mot_bench("run", "--tracker", "sort", "--dataset", TINY, "--split", "all", "-o", str(tmp_path / "r"),
                       "--json", "-q", *ray)
    assert _numbers(remote.stdout) == _numbers(local.stdout) and _files(tmp_path / "r") == _files(tmp_path / "l")
    assert len(_files(tmp_path / "l")) == 6
    # detect: two folds, one job per sequence
    mot_bench("detect", "--detector", "oracle", "--dataset", TINY, "--fold", "0,1", "-o", str(tmp_path / "dl"), "-q")
    mot_bench("detect", "--detector", "oracle", "--dataset", TINY, "--fold", "0,1", "-o", str(tmp_path / "dr"), "-q", *ray)
    assert _files(tmp_path / "dr") == _files(tmp_path / "dl") and len(_files(tmp_path / "dl")) == 2
    # train: two re-ID folds, one job each, at one thread: the same weights
    train = ("train", "--model", "vmf", "--dataset", TINY, "--fold", "0,1", "--epochs", "1", "--threads", "1",
             "--no-progress", "--no-validation")
    mot_bench(*train, "--out", str(tmp_path / "tl"))
    mot_bench(*train, "--out", str(tmp_path / "tr"), *ray)
    assert _files(tmp_path / "tr", "model.pt") == _files(tmp_path / "tl", "model.pt")
    assert sorted(_files(tmp_path / "tl", "model.pt")) == ["fold0/model.pt", "fold1/model.pt"]
    # reid: both folds of those checkpoints
    reid = ("reid", "--model", str(tmp_path / "tl"), "--dataset", TINY, "--fold", "0,1", "--json")
    assert json.loads(mot_bench(*reid, *ray).stdout) == json.loads(mot_bench(*reid).stdout)
    # leaderboard --check of a board made locally
    board = tmp_path / "board"
    board.mkdir()
    (board / "methods.json").write_text(json.dumps({"benchmark": TINY, "tasks": {
        "tracking": [{"method": "SORT", "tracker": "sort", "detector": "oracle", "folds": "0,1", "check_folds": [0, 1]}],
        "detection": [{"method": "Oracle", "detector": "oracle", "folds": "0,1", "check_folds": [1]}]}}))
    mot_bench("leaderboard", "--leaderboard", str(board), "--update")
    checked = mot_bench("leaderboard", "--leaderboard", str(board), "--check", *ray)
    assert "leaderboard check passed" in checked.stdout


def test_a_worker_killed_mid_job_is_run_again_to_the_same_tracks(cluster, tmp_path):
    """SIGKILL of the process playing a cell (on the cluster, and in a local pool): the cell runs again elsewhere;
    the result files equal an undisturbed run's and nothing half-written is left."""
    undisturbed = tmp_path / "ref"
    mot_bench("run", "--tracker", "cluster_plugins:KillOnce", "--dataset", TINY, "--split", "all", "-o",
              str(undisturbed), "-q")
    for name, executor in (("ray", ("--executor", "ray", "--address", cluster)), ("pool", ("--workers", "2"))):
        marker = tmp_path / f"killed-{name}"
        out = tmp_path / name
        proc = mot_bench("run", "--tracker", "cluster_plugins:KillOnce", "--param", f"marker={marker}", "--dataset",
                         TINY, "--split", "all", "-o", str(out), "-q", *executor, check=False)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert marker.is_file(), "no worker was killed: nothing was tested"
        assert _files(out) == _files(undisturbed)
        assert not [p for p in out.rglob("*") if p.name.startswith(".") and p.name.endswith(".tmp")]


def test_ctrl_c_of_the_driver_leaves_a_resumable_folder(cluster, tmp_path):
    out = tmp_path / "run"
    args = [sys.executable, "-m", "mot_bench", "run", "--tracker", "sort", "--dataset", TINY, "--fold", "all",
            "-o", str(out), "-q", "--executor", "ray", "--address", cluster]
    proc = subprocess.Popen(args, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list((out / "cells").glob("*.json"))) < 2 and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (0, 130), err[-1000:]
    resumed = mot_bench(*args[3:], "--json")
    fresh = mot_bench("run", "--tracker", "sort", "--dataset", TINY, "--fold", "all", "-o", str(tmp_path / "fresh"),
                      "-q", "--json")
    assert _numbers(resumed.stdout) == _numbers(fresh.stdout) and _files(out) == _files(tmp_path / "fresh")


def test_the_local_ray_of_mot_bench_is_reachable_from_this_machine_only(tmp_path):
    """A command with --executor ray and no --address runs in a network namespace with only the loopback interface:
    the cell's worker process (started by that Ray) sees no other interface."""
    from mot_bench.parallel import private_network_command

    if private_network_command(["--version"]) is None:
        pytest.skip("no unprivileged network namespace here (unshare --net)")
    seen = tmp_path / "interfaces.txt"
    mot_bench("run", "--tracker", "cluster_plugins:Interfaces", "--param", f"out={seen}", "--dataset", TINY,
              "--executor", "ray", "--workers", "1", "-o", str(tmp_path / "o"), "-q")
    assert seen.read_text().split() == ["lo"]
