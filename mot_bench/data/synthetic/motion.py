"""Where people walk: walkway traffic both ways, people crossing anywhere, groups, stops and standing chats.

Everything is planned on the ground in metres for the whole video before anything is drawn. People enter
from outside the camera's view (the spawn rectangle is the union of the view footprints plus a margin)
and leave it; arrivals are added where the number of people in view falls below the video's target.
Each appearance gets an identity filmed that day, never two at once; a person who left may come back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mot_bench.data.synthetic.camera import Camera
from mot_bench.data.synthetic.identities import Identity

STATE_COLUMNS = ("x", "y", "heading", "phase", "amp")
_GROUP_SIZES = ([1, 2, 3, 4], [0.5, 0.28, 0.14, 0.08])
_REENTRY_GAP_S = 2.0


@dataclass
class Agent:
    """One appearance of one identity: per-frame state (T, 5) with NaN where it is not in the scene."""

    pid: int
    states: np.ndarray
    group: int  # plan number (members of a group share it)
    kind: str  # "walkway", "free" or "standing"


class ViewModel:
    """Per-frame cameras as arrays, for fast 'is this ground point in view' tests."""

    def __init__(self, R: np.ndarray, C: np.ndarray, focal: float, width: int, height: int) -> None:
        self.R, self.C, self.focal, self.width, self.height = R, C, focal, width, height

    def camera(self, t: int) -> Camera:
        return Camera(self.focal, self.width, self.height, self.R[t], self.C[t])

    def in_view_at(self, xy: np.ndarray, t: int) -> np.ndarray:
        """(N,) whether people at the points ``xy`` (N, 2) would be seen in frame index ``t``."""
        n = len(xy)
        return self._seen(xy, np.repeat(self.R[t:t + 1], n, 0), np.repeat(self.C[t:t + 1], n, 0))

    def in_view(self, xy: np.ndarray, start: int = 0) -> np.ndarray:
        """(n,) whether the middle (0.9 m up) of a person at ``xy`` (n, 2) in frames ``start``, ``start + 1``,
        ... projects into the image, 3% in from its border (NaN positions are not seen). People counted
        this way are mostly inside the picture, so the people target is not met by half-cut figures."""
        return self._seen(xy, self.R[start:start + len(xy)], self.C[start:start + len(xy)])

    def _seen(self, xy: np.ndarray, R: np.ndarray, Cc: np.ndarray) -> np.ndarray:
        ok = np.isfinite(xy[:, 0])
        pts = np.column_stack([xy, np.full(len(xy), 0.9)]) - Cc
        pc = np.einsum("tij,tj->ti", R, np.nan_to_num(pts))
        zc = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.focal * pc[:, 0] / zc + self.width / 2
            v = self.focal * pc[:, 1] / zc + self.height / 2
        mx, my = 0.03 * self.width, 0.03 * self.height
        return ok & (zc > 0.3) & (u > mx) & (u < self.width - mx) & (v > my) & (v < self.height - my)


def _clip_line(p: np.ndarray, d: np.ndarray, rect: np.ndarray) -> tuple[float, float] | None:
    """Parameter range where p + s d lies inside rect (x0, y0, x1, y1)."""
    lo, hi = -np.inf, np.inf
    for k in range(2):
        if abs(d[k]) < 1e-9:
            if not rect[k] <= p[k] <= rect[k + 2]:
                return None
            continue
        a, b = (rect[k] - p[k]) / d[k], (rect[k + 2] - p[k]) / d[k]
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return (lo, hi) if hi - lo > 1.0 else None


def _resample(points: np.ndarray, step: float = 0.2) -> np.ndarray:
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0], np.cumsum(seg)])
    grid = np.arange(0, s[-1], step)
    return np.column_stack([np.interp(grid, s, points[:, 0]), np.interp(grid, s, points[:, 1])])


def _boundary_point(rng: np.random.Generator, rect: np.ndarray, side: int) -> np.ndarray:
    x0, y0, x1, y1 = rect
    u = rng.uniform(0.1, 0.9)
    return np.array([[x0 + u * (x1 - x0), y0], [x1, y0 + u * (y1 - y0)], [x0 + u * (x1 - x0), y1],
                     [x0, y0 + u * (y1 - y0)]][side])


def _free_path(rng: np.random.Generator, rect: np.ndarray) -> np.ndarray:
    side = int(rng.integers(4))
    other = (side + int(rng.integers(1, 4))) % 4
    a, b = _boundary_point(rng, rect, side), _boundary_point(rng, rect, other)
    centre = np.array([(rect[0] + rect[2]) / 2, (rect[1] + rect[3]) / 2])
    ctrl = centre + rng.normal(0, 0.25, 2) * (rect[2:] - rect[:2])
    t = np.linspace(0, 1, 60)[:, None]
    return _resample((1 - t) ** 2 * a + 2 * t * (1 - t) * ctrl + t**2 * b)


def _walkway_path(rng: np.random.Generator, walkway: np.ndarray, rect: np.ndarray) -> np.ndarray | None:
    cx, cy, ang, width = walkway[:4]
    d = np.array([np.cos(ang), np.sin(ang)])
    n = np.array([-d[1], d[0]])
    half = max(width / 2 - 0.4, 0.1)
    o1, o2 = rng.uniform(-half, half, 2)
    p = np.array([cx, cy]) + (o1 + o2) / 2 * n
    span = _clip_line(p, d, rect)
    if span is None:
        return None
    s = np.linspace(span[0], span[1], 40)
    lateral = np.linspace(o1, o2, 40) - (o1 + o2) / 2
    pts = p + s[:, None] * d + lateral[:, None] * n
    if rng.random() < 0.5:
        pts = pts[::-1]
    return _resample(pts)


def _speed_profile(rng: np.random.Generator, n: int, v0: float, fps: float, may_stop: bool) -> np.ndarray:
    """Speed per frame: ``v0``, with (30% of the time) one stop of 1-5 s entered and left over 0.6 s."""
    v = np.full(n, v0)
    if may_stop and rng.random() < 0.3:
        start = int(rng.uniform(0.1, 0.7) * n)
        length = int(rng.uniform(1.0, 5.0) * fps)
        ramp = int(0.6 * fps)
        idx = np.arange(n)
        down = np.clip((idx - start) / ramp, 0, 1)
        up = np.clip((idx - (start + length)) / ramp, 0, 1)
        v = v0 * np.clip(1 - down + up, 0, 1)
    return v


def _heading_from(xy: np.ndarray, fallback: float) -> np.ndarray:
    d = np.gradient(xy, axis=0)
    speed = np.hypot(d[:, 0], d[:, 1])
    h = np.arctan2(d[:, 1], d[:, 0])
    h = np.unwrap(h)
    last = fallback
    for i in range(len(h)):  # standing still: keep the last heading
        if speed[i] < 1e-4:
            h[i] = last
        last = h[i]
    k = np.ones(7) / 7
    pad = np.pad(h, 3, mode="edge")
    return np.convolve(pad, k, mode="valid")


def _push_out(xy: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Move positions out of object footprints (x, y, radius)."""
    for ox, oy, r in obstacles:
        d = xy - np.array([ox, oy])
        dist = np.hypot(d[:, 0], d[:, 1])
        inside = dist < r
        if inside.any():
            scale = r / np.maximum(dist[inside], 1e-6)
            xy[inside] = np.array([ox, oy]) + d[inside] * scale[:, None]
    return xy


class _Schedule:
    """Which identity is busy when, so nobody is filmed twice at once."""

    def __init__(self, pool: list[Identity], gap: int) -> None:
        self.pool = pool
        self.busy: dict[int, list[tuple[int, int]]] = {p.pid: [] for p in pool}
        self.gap = gap

    def free(self, pid: int, a: int, b: int) -> bool:
        return all(b + self.gap < s or a > e + self.gap for s, e in self.busy[pid])

    def book(self, people: list[Identity], a: int, b: int) -> None:
        for p in people:
            self.busy[p.pid].append((a, b))

    def take(self, rng: np.random.Generator, g: int, a: int, b: int, lookalike: bool, book: bool = True) -> list[Identity]:
        free = [p for p in self.pool if self.free(p.pid, a, b)]
        chosen: list[Identity] = []
        if lookalike and g >= 2:
            groups: dict[int, list[Identity]] = {}
            for p in free:
                if p.lookalike_group is not None:
                    groups.setdefault(p.lookalike_group, []).append(p)
            options = [m for m in groups.values() if len(m) >= 2]
            if options:
                members = options[int(rng.integers(len(options)))]
                chosen = list(members[:g])
        rest = [p for p in free if p not in chosen]
        while len(chosen) < g and rest:
            w = np.array([0.25 if self.busy[p.pid] else 1.0 for p in rest])
            k = int(rng.choice(len(rest), p=w / w.sum()))
            chosen.append(rest.pop(k))
        if book:
            self.book(chosen, a, b)
        return chosen


def simulate(
    rng: np.random.Generator,
    n_frames: int,
    fps: float,
    view: ViewModel,
    rect: np.ndarray,
    walkways: np.ndarray,
    obstacles: np.ndarray,
    pool: list[Identity],
    target: int,
    standing_groups: int,
) -> list[Agent]:
    """Plan every appearance of the video; ``target`` is the wanted number of people in view."""
    T = n_frames
    dt = 1.0 / fps
    count = np.zeros(T)
    agents: list[Agent] = []
    sched = _Schedule(pool, int(_REENTRY_GAP_S * fps))
    by_pid = {p.pid: p for p in pool}
    plan_id = 0

    def finish(pid: int, xy: np.ndarray, heading: np.ndarray, speed: np.ndarray, kind: str, group: int) -> None:
        person = by_pid[pid]
        states = np.full((T, 5), np.nan, np.float32)
        ok = np.isfinite(xy[:, 0])
        cadence = speed / (person.stride * person.height)
        phase = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.cumsum(np.where(ok, cadence, 0.0)) * dt
        amp = np.clip(speed / 1.25, 0.0, 1.15)
        states[ok] = np.column_stack([xy[ok], heading[ok], phase[ok], amp[ok]])
        agents.append(Agent(pid, states, group, kind))
        count[:] += view.in_view(np.where(ok[:, None], xy, np.nan))

    # Standing groups: chatting circles that stay for the whole video.
    cam0 = view.camera(0)
    for _ in range(standing_groups):
        g = int(rng.integers(2, 5))
        pixel = np.array([[rng.uniform(0.2, 0.8) * view.width, rng.uniform(0.25, 0.8) * view.height]])
        centre = cam0.ground_point(pixel)[0]
        if not np.isfinite(centre).all():
            continue
        if len(obstacles) and np.min(np.hypot(*(obstacles[:, :2] - centre).T) - obstacles[:, 2]) < 1.0:
            continue
        members = sched.take(rng, g, 0, T - 1, lookalike=rng.random() < 0.3)
        radius = 0.35 + 0.12 * len(members)
        a0 = rng.uniform(0, 2 * np.pi)
        for k, person in enumerate(members):
            a = a0 + 2 * np.pi * k / max(len(members), 1) + rng.normal(0, 0.2)
            pos = centre + radius * np.array([np.cos(a), np.sin(a)])
            sway = 0.05 * np.sin(2 * np.pi * np.arange(T) / (fps * rng.uniform(3, 7)) + rng.uniform(0, 6))
            xy = np.repeat(pos[None], T, 0) + sway[:, None] * np.array([np.cos(a), np.sin(a)])
            heading = np.full(T, a + np.pi) + 0.25 * np.sin(2 * np.pi * np.arange(T) / (fps * rng.uniform(4, 9)))
            finish(person.pid, xy, heading, np.zeros(T), "standing", plan_id)
        plan_id += 1

    def walk(start: int, initial: bool) -> int:
        """Add one walking plan (a single person or a group) starting at frame ``start``; returns members."""
        nonlocal plan_id
        g = int(rng.choice(_GROUP_SIZES[0], p=_GROUP_SIZES[1]))
        path = None
        kind = "free"
        if len(walkways) and rng.random() < 0.7:
            path = _walkway_path(rng, walkways[int(rng.integers(len(walkways)))], rect)
            kind = "walkway"
        if path is None:
            path, kind = _free_path(rng, rect), "free"
        seg = np.hypot(*np.diff(path, axis=0).T)
        s_path = np.concatenate([[0], np.cumsum(seg)])
        length = s_path[-1]
        n_steps = T - start
        shape = _speed_profile(rng, n_steps, 1.0, fps, may_stop=True)
        skip = max(0, -start)
        a = max(start, 0)
        if initial:  # start somewhere on the path that the camera sees in the first frame
            seen = view.in_view_at(path, 0)
            if not seen.any():
                return 0
            s0 = float(s_path[rng.choice(np.flatnonzero(seen))])
        else:
            s0 = 0.0

        def timeline(v0: float) -> tuple[np.ndarray, np.ndarray, int]:
            prof = v0 * shape
            s = (s0 + np.concatenate([[0], np.cumsum(prof[:-1])]) * dt)[skip:]
            return s, prof[skip:], int((s <= length).sum())

        _, _, n_slow = timeline(0.7)  # the slowest walk the chosen people could make
        if n_slow < 2:
            return 0
        members = sched.take(rng, g, a, a + n_slow - 1, lookalike=rng.random() < 0.5, book=False)
        if not members:
            return 0
        v0 = min(by_pid[p.pid].speed for p in members) * rng.uniform(0.9, 1.05)
        s, prof, n_in = timeline(v0)
        if n_in < 2:
            return 0
        s_centre = np.interp(s[:n_in], s_path, np.arange(len(path)))
        if not view.in_view(np.column_stack([np.interp(s_centre, np.arange(len(path)), path[:, 0]),
                                             np.interp(s_centre, np.arange(len(path)), path[:, 1])]),
                            start=a).any():
            return 0  # nobody would ever see this walk: do not spend identities on it
        sched.book(members, a, a + n_in - 1)
        s_in = s[:n_in]
        cx = np.interp(s_in, s_path, path[:, 0])
        cy = np.interp(s_in, s_path, path[:, 1])
        tx = np.interp(np.minimum(s_in + 0.5, length), s_path, path[:, 0]) - np.interp(np.maximum(s_in - 0.5, 0), s_path, path[:, 0])
        ty = np.interp(np.minimum(s_in + 0.5, length), s_path, path[:, 1]) - np.interp(np.maximum(s_in - 0.5, 0), s_path, path[:, 1])
        norm = np.maximum(np.hypot(tx, ty), 1e-6)
        tx, ty = tx / norm, ty / norm
        spacing = rng.uniform(0.55, 0.75)
        for k, person in enumerate(members):
            lat = (k - (len(members) - 1) / 2) * spacing
            lon = rng.normal(0, 0.15) - (0.35 if len(members) == 4 and k in (0, 3) else 0.0)
            xy = np.full((T, 2), np.nan)
            seg_xy = np.column_stack([cx - ty * lat + tx * lon, cy + tx * lat + ty * lon])
            seg_xy = _push_out(seg_xy, obstacles)
            xy[a:a + n_in] = seg_xy
            heading = np.full(T, np.nan)
            heading[a:a + n_in] = _heading_from(seg_xy, float(np.arctan2(ty[0], tx[0])))
            speed = np.zeros(T)
            speed[a:a + n_in] = prof[:n_in]
            finish(person.pid, xy, heading, speed, kind, plan_id)
        plan_id += 1
        return len(members)

    # Initial population, then arrivals wherever the count falls short.
    tries = 0
    while count[0] < target and tries < 4 * target:
        walk(0, initial=True)
        tries += 1
    tries = 0
    while tries < 8 * target + 40:
        short = np.flatnonzero(count < target)
        if len(short) <= 0.1 * T:  # met in 90% of the frames
            break
        t_star = int(short[int(rng.integers(len(short)))])
        walk(t_star - int(rng.uniform(0.5, 3.0) * fps), initial=False)
        tries += 1
    return agents
