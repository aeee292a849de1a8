"""A video's world state, as stored in its scene file, and what is drawn at each frame.

The renderer (colour frames) and the annotator (boxes, visibility) both ask :meth:`SceneModel.items`
for the frame's drawing items, so the annotations describe exactly the pixels that get drawn.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from mot_bench.data.synthetic.camera import Camera, ViewBatch, rotation
from mot_bench.data.synthetic.figure import N_SLOTS, Item, PartTable, People, people_items
from mot_bench.data.synthetic.scene import ObjectModel

#: Arrays every scene file holds (see build.py for how they are made).
SCENE_KEYS = (
    "width", "height", "focal", "fps", "cam_x", "cam_y", "cam_z", "cam_yaw", "cam_pitch", "cam_roll",
    "agent_pids", "agent_states", "agent_height", "agent_build", "agent_arm", "agent_leg", "agent_styles",
    "agent_colours", "gains", "objects", "texture_region", "texture_px_per_m", "noise_seed", "noise_sigma",
    "loc_ground_kind", "loc_base_rgb", "loc_walkways", "loc_walkway_rgb", "loc_lawns", "loc_texture_seed",
)


def load_scene(path: str | Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


class SceneModel:
    """Cameras, people and objects of one video, frame index ``t`` counted from 0."""

    def __init__(self, scene: Mapping[str, np.ndarray]) -> None:
        self.scene = scene
        self.width, self.height = int(scene["width"]), int(scene["height"])
        self.focal = float(scene["focal"])
        self.fps = float(scene["fps"])
        self.R = rotation(scene["cam_yaw"], scene["cam_pitch"], scene["cam_roll"])
        self.C = np.stack([scene["cam_x"], scene["cam_y"], scene["cam_z"]], -1)
        self.n_frames = len(self.C)
        self.states = np.asarray(scene["agent_states"], np.float64)  # (A, T, 5)
        self.pids = np.asarray(scene["agent_pids"], np.int64)
        self.gains = np.asarray(scene["gains"], np.float64)
        self.colours = np.asarray(scene["agent_colours"], np.float64).reshape(-1, N_SLOTS, 3) * self.gains
        self.present = np.isfinite(self.states[:, :, 0]) if len(self.pids) else np.zeros((0, self.n_frames), bool)
        self.objects = ObjectModel(np.asarray(scene["objects"]).reshape(-1, 9), self.gains)
        self.table = PartTable.of(self._agents(np.arange(len(self.pids)), np.zeros(len(self.pids), np.int64)))

    def camera(self, t: int) -> Camera:
        return Camera(self.focal, self.width, self.height, self.R[t], self.C[t])

    def people(self, t0: int, t1: int | None = None) -> People:
        """Everybody present in frame indices ``t0 .. t1 - 1`` (default: just ``t0``); ``frame`` holds each
        row's position in that range."""
        t1 = t0 + 1 if t1 is None else t1
        idx, tt = np.nonzero(self.present[:, t0:t1])
        return self._agents(idx, t0 + tt, tt)

    def _agents(self, idx: np.ndarray, t: np.ndarray, frame: np.ndarray | None = None) -> People:
        st = np.nan_to_num(self.states[idx, t]) if len(idx) else np.zeros((0, 5))
        s = self.scene
        return People(
            pos=st[:, :2], heading=st[:, 2], phase=st[:, 3], amp=st[:, 4],
            height=np.asarray(s["agent_height"], float)[idx], build=np.asarray(s["agent_build"], float)[idx],
            arm_swing=np.asarray(s["agent_arm"], float)[idx], leg_swing=np.asarray(s["agent_leg"], float)[idx],
            styles=np.asarray(s["agent_styles"]).reshape(-1, 5)[idx], colours=self.colours[idx], pids=self.pids[idx],
            index=idx, frame=frame,
        )

    def views(self, t0: int, t1: int) -> ViewBatch:
        return ViewBatch(self.focal, self.width, self.height, self.R[t0:t1], self.C[t0:t1])

    def items(self, t: int, people: bool = True, objects: bool = True) -> list[Item]:
        """Drawing items of frame index ``t`` (unsorted; each carries its depth)."""
        return self.items_batch(t, t + 1, people, objects)[0]

    def items_batch(self, t0: int, t1: int, people: bool = True, objects: bool = True) -> list[list[Item]]:
        """Per frame index in ``t0 .. t1 - 1``, its drawing items: one numpy pass for the whole range."""
        views = self.views(t0, t1)
        out: list[list[Item]] = self.objects.items_batch(views) if objects else [[] for _ in range(t1 - t0)]
        if people:
            p = self.people(t0, t1)
            for item in people_items(p, views.take(p.frame), table=self.table):
                out[item.frame].append(item)
        return out
