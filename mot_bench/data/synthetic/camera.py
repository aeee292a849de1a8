"""Pinhole camera over a ground plane, and the drone motion that moves it.

World: metres, X east, Y north, Z up, ground at Z = 0. Camera axes: x right, y down, z forward (OpenCV).
A pose is a rotation ``R`` (world -> camera rows: right, down, forward) and a centre ``C``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def rotation(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """World->camera rotations (..., 3, 3) for a camera heading ``yaw`` (radians from +X), looking
    ``pitch`` below the horizon (pi/2 = straight down), rolled by ``roll`` about its optical axis."""
    yaw, pitch, roll = np.broadcast_arrays(np.asarray(yaw, float), np.asarray(pitch, float), np.asarray(roll, float))
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    fwd = np.stack([cp * cy, cp * sy, -sp], axis=-1)
    right = np.stack([sy, -cy, np.zeros_like(yaw)], axis=-1)
    down = np.cross(fwd, right)
    cr, sr = np.cos(roll)[..., None], np.sin(roll)[..., None]
    right_r = cr * right + sr * down
    down_r = -sr * right + cr * down
    return np.stack([right_r, down_r, fwd], axis=-2)


@dataclass
class Camera:
    """One pose of a pinhole camera with square pixels and the principal point at the image centre."""

    focal: float
    width: int
    height: int
    R: np.ndarray  # (3, 3) world -> camera
    C: np.ndarray  # (3,) centre in world metres

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.focal, 0, self.width / 2], [0, self.focal, self.height / 2], [0, 0, 1.0]])

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> camera coordinates (..., 3)."""
        return (np.asarray(points, float) - self.C) @ self.R.T

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (..., 3) -> pixel coordinates (..., 2) and depth z (...) along the optical axis.
        Depth is clamped at 1 cm so points behind the camera never divide by zero (callers cull them)."""
        pc = self.to_camera(points)
        z = np.maximum(pc[..., 2], 0.01)
        uv = np.stack([self.focal * pc[..., 0] / z + self.width / 2, self.focal * pc[..., 1] / z + self.height / 2], -1)
        return uv, pc[..., 2]

    def ground_homography(self) -> np.ndarray:
        """3x3 map from ground (X, Y, 1) to homogeneous pixels."""
        t = -self.R @ self.C
        return self.K @ np.column_stack([self.R[:, 0], self.R[:, 1], t])

    def ground_point(self, uv: np.ndarray) -> np.ndarray:
        """Where the rays through pixels (..., 2) meet the ground, (..., 2); rays above the horizon give NaN."""
        uv = np.asarray(uv, float)
        rays_c = np.stack([(uv[..., 0] - self.width / 2) / self.focal, (uv[..., 1] - self.height / 2) / self.focal,
                           np.ones(uv.shape[:-1])], -1)
        rays_w = rays_c @ self.R  # camera -> world direction
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -self.C[2] / rays_w[..., 2]
        s = np.where(s > 0, s, np.nan)
        return self.C[:2] + s[..., None] * rays_w[..., :2]

    def footprint(self) -> np.ndarray:
        """Ground polygon (4, 2) seen by the image corners."""
        corners = np.array([[0, 0], [self.width, 0], [self.width, self.height], [0, self.height]], float)
        return self.ground_point(corners)


def focal_for_hfov(width: int, hfov_deg: float) -> float:
    return width / 2 / np.tan(np.radians(hfov_deg) / 2)


def _smooth_noise(rng: np.random.Generator, n: int, scale: float, tau: float) -> np.ndarray:
    """AR(1) noise with standard deviation ``scale`` and correlation time ``tau`` frames."""
    a = np.exp(-1.0 / max(tau, 1e-6))
    eps = rng.normal(0.0, scale * np.sqrt(1 - a * a), n)
    out = np.empty(n)
    x = rng.normal(0.0, scale)
    for i in range(n):
        x = a * x + eps[i]
        out[i] = x
    return out


def drone_trajectory(
    rng: np.random.Generator, n_frames: int, altitude: float, pitch: float, yaw: float, fps: float
) -> dict[str, np.ndarray]:
    """Per-frame camera parameters of a hovering drone: slow drift (a few low-frequency sines, sometimes
    a slow translation) plus gimbal jitter, so the image moves even where nobody walks.

    Returns arrays of length ``n_frames``: x, y, z (metres), yaw, pitch, roll (radians).
    """
    t = np.arange(n_frames) / fps
    out = {}
    speed = rng.uniform(0.0, 0.35) if rng.random() < 0.5 else 0.0  # slow fly-over in half the videos
    heading = rng.uniform(0, 2 * np.pi)
    for key, amp in (("x", 0.6), ("y", 0.6), ("z", 0.12)):
        drift = np.zeros(n_frames)
        for _ in range(3):
            period = rng.uniform(4.0, 20.0)
            drift += rng.uniform(0.2, 1.0) * amp / 2 * np.sin(2 * np.pi * t / period + rng.uniform(0, 2 * np.pi))
        drift += _smooth_noise(rng, n_frames, 0.02 if key != "z" else 0.01, 3.0)  # buffeting
        out[key] = drift
    out["x"] = out["x"] + speed * t * np.cos(heading)
    out["y"] = out["y"] + speed * t * np.sin(heading)
    out["z"] = out["z"] + altitude
    yaw_drift = np.radians(rng.uniform(1.0, 4.0)) * np.sin(2 * np.pi * t / rng.uniform(8, 25) + rng.uniform(0, 6.3))
    pitch_drift = np.radians(rng.uniform(0.5, 2.0)) * np.sin(2 * np.pi * t / rng.uniform(6, 20) + rng.uniform(0, 6.3))
    jitter = np.radians(rng.uniform(0.08, 0.25))
    out["yaw"] = yaw + yaw_drift + _smooth_noise(rng, n_frames, jitter, 2.0)
    out["pitch"] = np.minimum(pitch + pitch_drift + _smooth_noise(rng, n_frames, jitter, 2.0), np.radians(90.0))
    out["roll"] = _smooth_noise(rng, n_frames, np.radians(0.6), 30.0) + _smooth_noise(rng, n_frames, jitter, 2.0)
    return out


def cameras_from_trajectory(traj: dict[str, np.ndarray], focal: float, width: int, height: int) -> list[Camera]:
    R = rotation(traj["yaw"], traj["pitch"], traj["roll"])
    C = np.stack([traj["x"], traj["y"], traj["z"]], -1)
    return [Camera(focal, width, height, R[i], C[i]) for i in range(len(C))]


@dataclass
class ViewBatch:
    """Cameras paired with rows of points: row ``i`` of every array is seen by camera ``R[i], C[i]``
    (or all by one camera when ``R`` is (1, 3, 3)). Lets one numpy pass serve many frames."""

    focal: float
    width: int
    height: int
    R: np.ndarray  # (P or 1, 3, 3)
    C: np.ndarray  # (P or 1, 3)

    @classmethod
    def single(cls, cam: Camera) -> "ViewBatch":
        return cls(cam.focal, cam.width, cam.height, cam.R[None], cam.C[None])

    def take(self, idx: np.ndarray) -> "ViewBatch":
        if len(self.R) == 1:
            return self
        return ViewBatch(self.focal, self.width, self.height, self.R[idx], self.C[idx])

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points (P, K, 3) or (P, 3) -> pixels (P, K, 2) or (P, 2) and depth; depth clamped at 1 cm."""
        pts = np.asarray(points, float)
        flat = pts.ndim == 2
        if flat:
            pts = pts[:, None]
        pc = (pts - self.C[:, None, :]) @ self.R.transpose(0, 2, 1)
        z = np.maximum(pc[..., 2], 0.01)
        uv = np.stack([self.focal * pc[..., 0] / z + self.width / 2, self.focal * pc[..., 1] / z + self.height / 2], -1)
        if flat:
            return uv[:, 0], pc[:, 0, 2]
        return uv, pc[..., 2]
