"""Articulated pedestrians as 3D primitives, projected to 2D drawing operations.

A figure is a set of capsules (limbs, feet, bags, long hair), spheres (head, hair, hat) and vertical
elliptical cylinders (torso, skirt), posed by a walking cycle (leg swing with knee flex, opposite arm
swing, body bob from keeping the lower foot on the ground). Projecting the 3D primitives, rather than
drawing a sprite, gives correct foreshortening for every gimbal pitch, from a street camera to straight
down. Parts are drawn far-to-near within a figure; figures and scene objects far-to-near in the frame.

The same operations draw colour (the renderer) and masks (boxes and visibility at build time), so GT
boxes are exactly the extent of the pixels a figure covers.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mot_bench.data.synthetic.camera import ViewBatch

SHIFT = 4  # fixed-point fractional bits passed to OpenCV drawing (1/16 pixel)
ONE = 1 << SHIFT
CAPSULE, CIRCLE, POLY = 0, 1, 2

# Colour slots of the per-person base colour table (A, N_SLOTS, 3).
SKIN, HAIR, UPPER, LOWER, SHOES, ACC, HEADWEAR = range(7)
N_SLOTS = 7

# Named 3D points of a figure (local coordinates are computed in _local_points).
_P = {name: i for i, name in enumerate([
    "hipL", "hipR", "kneeL", "kneeR", "ankleL", "ankleR", "heelL", "heelR", "toeL", "toeR",
    "shL", "shR", "elL", "elR", "haL", "haR", "head", "hair", "hair2", "longTop", "longBot", "tailTop",
    "tailBot", "hat", "brim", "scarfL", "scarfR", "packTop", "packBot", "bagTop", "bagBot", "handbag", "hood",
])}
N_POINTS = len(_P)
N_RING = 8  # points per ellipse of a cylinder
_RING = np.linspace(0, 2 * np.pi, N_RING, endpoint=False)


#: One drawing operation in fixed-point pixel coordinates: ``(kind, colour, geom)`` with geom
#: CAPSULE ``(x1, y1, x2, y2, thickness_px)``, CIRCLE ``(cx, cy, r)``, POLY ``int32 points (k, 1, 2)``.
#: Plain tuples: a frame holds hundreds and a dataclass per op costs more than drawing it.
Op = tuple


@dataclass
class Item:
    """Something drawn in one piece: a person (``pid`` > 0) or a scene object (``pid`` = 0)."""

    depth: float
    ops: list[Op]
    bounds: tuple[int, int, int, int]  # x0, y0, x1, y1 in whole pixels, a superset of the covered pixels
    pid: int = 0
    index: int = -1  # agent index for people, object index for objects
    frame: int = 0  # position of its frame in a batch of frames


def draw_ops(img: np.ndarray, ops: list[Op], offset: tuple[int, int] = (0, 0), value: object = None) -> None:
    """Draw ``ops`` into ``img``; with ``value`` every op uses that colour (masks); ``offset`` (whole
    pixels) is subtracted from every coordinate so a figure can be drawn into a crop."""
    ox, oy = offset[0] * ONE, offset[1] * ONE
    line, circle, poly = cv2.line, cv2.circle, cv2.fillConvexPoly
    shift = np.array([ox, oy], dtype=np.int32)
    for kind, colour, g in ops:
        if value is not None:
            colour = value
        if kind == CAPSULE:
            line(img, (g[0] - ox, g[1] - oy), (g[2] - ox, g[3] - oy), colour, g[4], cv2.LINE_8, SHIFT)
        elif kind == CIRCLE:
            circle(img, (g[0] - ox, g[1] - oy), g[2], colour, -1, cv2.LINE_8, SHIFT)
        else:
            poly(img, g - shift if (ox or oy) else g, colour, cv2.LINE_8, SHIFT)


@dataclass
class People:
    """Per-person inputs of one frame (arrays of length P)."""

    pos: np.ndarray  # (P, 2) ground position, metres
    heading: np.ndarray  # (P,) radians
    phase: np.ndarray  # (P,) gait phase, radians
    amp: np.ndarray  # (P,) 0 standing .. ~1.1 brisk walk
    height: np.ndarray
    build: np.ndarray
    arm_swing: np.ndarray
    leg_swing: np.ndarray
    styles: np.ndarray  # (P, 5) int: hairstyle, upper, lower, accessory, head
    colours: np.ndarray  # (P, N_SLOTS, 3) float, lit base colours
    pids: np.ndarray  # (P,)
    index: np.ndarray  # (P,) agent index
    frame: np.ndarray | None = None  # (P,) position of each row's frame in a batch (None: one frame)


# Points fixed relative to the body: (name, forward, left, up) as fractions of the height; "lean" is added
# to the forward coordinate of all of them.
_STATIC = [
    ("head", 0.015, 0.0, 0.915), ("hair", -0.004, 0.0, 0.925), ("hair2", -0.035, 0.0, 0.885),
    ("longTop", -0.04, 0.0, 0.9), ("longBot", -0.055, 0.0, 0.79), ("tailTop", -0.06, 0.0, 0.925),
    ("tailBot", -0.085, 0.0, 0.86), ("hat", 0.015, 0.0, 0.945), ("brim", 0.075, 0.0, 0.935),
    ("scarfL", 0.0, 0.055, 0.855), ("scarfR", 0.0, -0.055, 0.855), ("hood", -0.06, 0.0, 0.86),
]
_STATIC_IDX = np.array([_P[s[0]] for s in _STATIC])
_STATIC_COEF = np.array([s[1:] for s in _STATIC])
_SIDES = np.array([1.0, -1.0])  # left, right
_RING_SPECS = np.array([  # forward lean factor, up, sagittal semi-axis, lateral semi-axis (x H)
    (0.0, 0.51, 0.068, 0.105), (1.0, 0.81, 0.075, 0.118), (0.0, 0.55, 0.075, 0.11), (0.0, 0.29, 0.12, 0.135),
])
_RING_COS, _RING_SIN = np.cos(_RING), np.sin(_RING)


def _local_points(p: People) -> tuple[np.ndarray, np.ndarray]:
    """Local (forward, left, up) coordinates of the named points (P, N_POINTS, 3) and of the ring points
    (P, 4, N_RING, 3): torso bottom, torso top, skirt top, skirt bottom."""
    n = len(p.height)
    H, B, a = p.height[:, None], p.build[:, None], p.amp[:, None]
    ph = p.phase[:, None]
    out = np.empty((n, N_POINTS, 3))
    sides = _SIDES[None, :]
    # Legs, both sides at once (P, 2): thigh swing, knee flex in the swing phase, foot kept level.
    sin_ph, cos_ph = np.sin(ph), np.cos(ph)
    thigh = p.leg_swing[:, None] * a * sin_ph * sides
    flex = a * (0.12 + 0.85 * np.maximum(0.0, cos_ph * sides))
    shin = thigh - flex
    l_leg = 0.245 * H
    hip_z = 0.53 * H
    knee_f, knee_z = l_leg * np.sin(thigh), hip_z - l_leg * np.cos(thigh)
    ank_f, ank_z = knee_f + l_leg * np.sin(shin), knee_z - l_leg * np.cos(shin)
    lat = sides * 0.085 * H * B
    zeros = np.zeros_like(knee_f)
    for (name_l, name_r), (fw, up) in (
        (("hipL", "hipR"), (zeros, hip_z + zeros)), (("kneeL", "kneeR"), (knee_f, knee_z)),
        (("ankleL", "ankleR"), (ank_f, ank_z)), (("heelL", "heelR"), (ank_f - 0.03 * H, ank_z - 0.015 * H)),
        (("toeL", "toeR"), (ank_f + 0.1 * H, ank_z - 0.03 * H)),
    ):
        idx = [_P[name_l], _P[name_r]]
        out[:, idx, 0], out[:, idx, 1], out[:, idx, 2] = fw, lat, up
    lift = 0.045 * H[:, 0] - ank_z.min(axis=1)  # keep the lower foot on the ground
    lean = 0.03 * H * np.minimum(a, 1.0)
    # Arms swing against the legs of their side; the elbow bends more on the forward swing.
    al = -sides * p.arm_swing[:, None] * a * sin_ph
    bend = 0.2 + 0.35 * a * np.maximum(0.0, np.sin(al))
    sh_z = 0.82 * H + zeros
    lat_a = sides * 0.118 * H * B
    el_f, el_z = lean + 0.19 * H * np.sin(al), sh_z - 0.19 * H * np.cos(al)
    ha_f, ha_z = el_f + 0.165 * H * np.sin(al + bend), el_z - 0.165 * H * np.cos(al + bend)
    for (name_l, name_r), (fw, lt, up) in (
        (("shL", "shR"), (lean + zeros, lat_a, sh_z)), (("elL", "elR"), (el_f, lat_a * 1.12, el_z)),
        (("haL", "haR"), (ha_f, lat_a * 1.1, ha_z)),
    ):
        idx = [_P[name_l], _P[name_r]]
        out[:, idx, 0], out[:, idx, 1], out[:, idx, 2] = fw, lt, up
    out[:, _STATIC_IDX] = _STATIC_COEF[None] * H[:, :, None]
    out[:, _STATIC_IDX, 0] += lean
    hb = 0.085 * H[:, 0] * B[:, 0]
    bag_lat = 0.135 * H[:, 0] * B[:, 0]
    for name, fw, lt, up in (
        ("packTop", lean[:, 0] - hb, 0.0, 0.77 * H[:, 0]), ("packBot", 0.5 * lean[:, 0] - hb, 0.0, 0.6 * H[:, 0]),
        ("bagTop", 0.02 * H[:, 0], bag_lat, 0.56 * H[:, 0]), ("bagBot", 0.03 * H[:, 0], bag_lat, 0.49 * H[:, 0]),
    ):
        out[:, _P[name], 0], out[:, _P[name], 1], out[:, _P[name], 2] = fw, lt, up
    out[:, _P["handbag"]] = out[:, _P["haR"]]
    out[:, _P["handbag"], 2] -= 0.06 * H[:, 0]
    out[:, :, 2] += lift[:, None]

    spec = _RING_SPECS
    rings = np.empty((n, 4, N_RING, 3))
    rings[..., 0] = (lean[:, :, None] * spec[None, :, 0, None]) + (spec[None, :, 2, None] * (H * B)[:, :, None]) * _RING_COS
    rings[..., 1] = (spec[None, :, 3, None] * (H * B)[:, :, None]) * _RING_SIN
    rings[..., 2] = (spec[None, :, 1, None] * H[:, :, None] + lift[:, None, None])
    return out, rings


def _to_world(p: People, local: np.ndarray) -> np.ndarray:
    """Local (forward, left, up) points (P, ..., 3) -> world (P, ..., 3)."""
    c, s = np.cos(p.heading), np.sin(p.heading)
    shape = (len(c),) + (1,) * (local.ndim - 2)
    c, s = c.reshape(shape), s.reshape(shape)
    x = p.pos[:, 0].reshape(shape) + local[..., 0] * c - local[..., 1] * s
    y = p.pos[:, 1].reshape(shape) + local[..., 0] * s + local[..., 1] * c
    return np.stack([x, y, local[..., 2]], -1)


# Part table: name, kind, points (capsule: 2, circle: 1, poly: ring ids), radius factor (x H), build scales it
_CAPS = [
    ("thighL", "hipL", "kneeL", 0.05, True), ("thighR", "hipR", "kneeR", 0.05, True),
    ("shinL", "kneeL", "ankleL", 0.04, True), ("shinR", "kneeR", "ankleR", 0.04, True),
    ("footL", "heelL", "toeL", 0.024, False), ("footR", "heelR", "toeR", 0.024, False),
    ("uparmL", "shL", "elL", 0.032, True), ("uparmR", "shR", "elR", 0.032, True),
    ("forearmL", "elL", "haL", 0.026, True), ("forearmR", "elR", "haR", 0.026, True),
    ("long", "longTop", "longBot", 0.048, False), ("tail", "tailTop", "tailBot", 0.022, False),
    ("brim", "hat", "brim", 0.03, False), ("scarf", "scarfL", "scarfR", 0.036, False),
    ("pack", "packTop", "packBot", 0.07, True), ("bag", "bagTop", "bagBot", 0.05, False),
    ("handbag", "haR", "handbag", 0.032, False),
]
_CIRC = [("head", "head", 0.06), ("hair", "hair", 0.064), ("hair2", "hair2", 0.055), ("hat", "hat", 0.062),
         ("hood", "hood", 0.05)]
_POLY = [("torso", (0, 1)), ("top", (1,)), ("skirt", (2, 3))]


def _part_colours(p: People) -> dict[str, np.ndarray]:
    """(P, 3) colour of every part from the base colours, the clothing types and simple shading."""
    col = p.colours
    hair_style, upper, lower, acc, head = (p.styles[:, i] for i in range(5))
    skin, hair, up, low = col[:, SKIN], col[:, HAIR], col[:, UPPER], col[:, LOWER]
    bare_forearm = (upper == 0) | (upper == 4)
    bare_upper_arm = upper == 4
    bare_shin = lower != 0
    out = {
        "thighL": low * 0.92, "shinL": np.where(bare_shin[:, None], skin * 0.9, low * 0.84),
        "footL": col[:, SHOES], "uparmL": np.where(bare_upper_arm[:, None], skin, up * 0.88),
        "forearmL": np.where(bare_forearm[:, None], skin * 0.95, up * 0.84),
        "long": hair * 0.9, "tail": hair, "brim": col[:, HEADWEAR] * 0.85, "scarf": col[:, HEADWEAR],
        "pack": col[:, ACC], "bag": col[:, ACC] * 0.95, "handbag": col[:, ACC],
        "head": skin, "hair": hair, "hair2": hair * 0.92, "hat": col[:, HEADWEAR], "hood": up * 0.8,
        "torso": up * 0.94, "top": np.minimum(up * 1.12 + 12, 255), "skirt": low,
    }
    for base in ("thigh", "shin", "foot", "uparm", "forearm"):
        out[base + "R"] = out[base + "L"] * 0.93  # the right side is a little less lit
    return out


def _part_active(p: People) -> dict[str, np.ndarray]:
    hair_style, upper, lower, acc, head = (p.styles[:, i] for i in range(5))
    yes = np.ones(len(hair_style), bool)
    return {
        "thighL": lower != 2, "thighR": lower != 2, "long": hair_style == 3, "tail": hair_style == 4,
        "hair": hair_style >= 1, "hair2": (hair_style == 2) | (hair_style == 3), "hat": head == 0, "brim": head == 0,
        "scarf": head == 1, "hood": upper == 3, "pack": acc == 1, "bag": acc == 2, "handbag": acc == 3,
        "skirt": lower == 2,
    } | {name: yes for name in ("shinL", "shinR", "footL", "footR", "uparmL", "uparmR", "forearmL", "forearmR",
                                "head", "torso", "top")}


_CAP_A = np.array([_P[c[1]] for c in _CAPS])
_CAP_B = np.array([_P[c[2]] for c in _CAPS])
_CAP_RF = np.array([c[3] for c in _CAPS])
_CAP_SCALE = np.array([c[4] for c in _CAPS])
_CIRC_C = np.array([_P[c[1]] for c in _CIRC])
_CIRC_RF = np.array([c[2] for c in _CIRC])
_PART_NAMES = [c[0] for c in _CAPS] + [c[0] for c in _CIRC] + [c[0] for c in _POLY]
_N_CAPS, _N_CIRC = len(_CAPS), len(_CIRC)
_KINDS = [CAPSULE] * _N_CAPS + [CIRCLE] * _N_CIRC + [POLY] * len(_POLY)


def _cull(p: People, cam: ViewBatch) -> np.ndarray:
    """Indices of people whose figure may touch the image (a cheap test on feet and head points)."""
    feet = np.column_stack([p.pos, np.zeros(len(p.pos))])
    head = np.column_stack([p.pos, p.height])
    uv_f, z_f = cam.project(feet)
    uv_h, z_h = cam.project(head)
    z = np.minimum(z_f, z_h)
    r = cam.focal * 0.7 / np.maximum(z, 0.05)
    lo = np.minimum(uv_f, uv_h) - r[:, None]
    hi = np.maximum(uv_f, uv_h) + r[:, None]
    ok = (z > 0.3) & (hi[:, 0] >= 0) & (hi[:, 1] >= 0) & (lo[:, 0] < cam.width) & (lo[:, 1] < cam.height)
    return np.flatnonzero(ok)


def _subset(p: People, idx: np.ndarray) -> People:
    return People(**{k: None if getattr(p, k) is None else getattr(p, k)[idx] for k in People.__dataclass_fields__})


@dataclass
class PartTable:
    """Per agent, the colour of every part and whether it is drawn (fixed for a whole video)."""

    colours: list[list[tuple[int, int, int]]]
    active: list[list[bool]]

    @classmethod
    def of(cls, p: People) -> "PartTable":
        colours = _part_colours(p)
        active = _part_active(p)
        cols = np.clip(np.stack([colours[name] for name in _PART_NAMES], 1), 0, 255).astype(np.int64)
        act = np.stack([active[name] for name in _PART_NAMES], 1)
        return cls([[tuple(c) for c in row] for row in cols.tolist()], act.tolist())


def people_items(p: People, cams: ViewBatch, margin: int = 4, table: PartTable | None = None) -> list[Item]:
    """Drawing items of the people in ``p`` (row ``i`` seen by camera ``i`` of ``cams``; only those in
    front of the camera and near the image), each with its depth, a pixel bounding box that contains
    everything it draws and its frame position ``p.frame[i]``. ``table`` (indexed by ``p.index``) saves
    recomputing part colours every frame."""
    if len(p.height) == 0:
        return []
    keep_idx = _cull(p, cams)
    if len(keep_idx) < len(p.height):
        p = _subset(p, keep_idx)
        cams = cams.take(keep_idx)
    cam = cams
    n = len(p.height)
    if n == 0:
        return []
    local, rings = _local_points(p)
    world = _to_world(p, local)
    ring_w = _to_world(p, rings)
    uv, z = cam.project(world)
    ring_uv, ring_z = cam.project(ring_w.reshape(n, -1, 3))
    ring_uv, ring_z = ring_uv.reshape(n, 4, N_RING, 2), ring_z.reshape(n, 4, N_RING)
    _, depth = cam.project(np.column_stack([p.pos, 0.6 * p.height]))
    f = cam.focal
    H, B = p.height, p.build

    # Capsules (P, n_caps, 5): x1, y1, x2, y2 (fixed point), thickness (pixels).
    zm = np.maximum((z[:, _CAP_A] + z[:, _CAP_B]) / 2, 0.05)
    r = f * _CAP_RF[None] * H[:, None] * np.where(_CAP_SCALE[None], B[:, None], 1.0) / zm
    caps = np.concatenate([np.rint(uv[:, _CAP_A] * ONE), np.rint(uv[:, _CAP_B] * ONE),
                           np.maximum(1, np.rint(2 * r))[..., None]], -1).astype(np.int64)
    # Circles (P, n_circ, 3): centre and radius, fixed point.
    zc = np.maximum(z[:, _CIRC_C], 0.05)
    rc = np.maximum(np.rint(f * _CIRC_RF[None] * H[:, None] / zc * ONE), ONE // 2)
    circ = np.concatenate([np.rint(uv[:, _CIRC_C] * ONE), rc[..., None]], -1).astype(np.int64)
    # Cylinders: torso (rings 0, 1), shoulder tops (ring 1), skirt (rings 2, 3).
    ring_fixed = np.rint(ring_uv * ONE).astype(np.int32)
    polys = [ring_fixed[:, [0, 1]].reshape(n, -1, 2), ring_fixed[:, 1], ring_fixed[:, [2, 3]].reshape(n, -1, 2)]
    zp = np.stack([ring_z[:, [0, 1]].reshape(n, -1).mean(1), ring_z[:, 1].mean(1), ring_z[:, [2, 3]].reshape(n, -1).mean(1)], 1)

    depths = np.concatenate([zm, zc, zp], 1)
    order = np.argsort(-depths, axis=1, kind="stable")
    if table is None:
        table = PartTable.of(p)
        rows = list(range(n))
    else:
        rows = p.index.tolist()

    # Pixel bounds: every projected point plus the largest radius (head, pack) plus a margin.
    all_uv = np.concatenate([uv, ring_uv.reshape(n, -1, 2)], 1)
    zmin = np.maximum(np.minimum(z.min(1), ring_z.reshape(n, -1).min(1)), 0.05)
    rad = f * 0.09 * H * np.maximum(B, 1.0) / zmin
    lo = (np.floor(all_uv.min(1) - rad[:, None]) - margin).astype(np.int64).tolist()
    hi = (np.ceil(all_uv.max(1) + rad[:, None]) + margin).astype(np.int64).tolist()

    # Python lists from here: per-element numpy indexing would dominate the frame time.
    caps_l, circ_l = caps.tolist(), circ.tolist()
    order_l = order.tolist()
    keep = ((depth > 0.3) & (zmin > 0.06)).tolist()
    pids, index, depth_l = p.pids.tolist(), p.index.tolist(), depth.tolist()
    frame_l = p.frame.tolist() if p.frame is not None else [0] * n
    hull = cv2.convexHull
    n_caps, n_cc = _N_CAPS, _N_CAPS + _N_CIRC
    items: list[Item] = []
    for i in range(n):
        if not keep[i]:
            continue
        (x0, y0), (x1, y1) = lo[i], hi[i]
        if x1 < 0 or y1 < 0 or x0 >= cam.width or y0 >= cam.height:
            continue
        ops: list[Op] = []
        act_i, col_i = table.active[rows[i]], table.colours[rows[i]]
        caps_i, circ_i = caps_l[i], circ_l[i]
        for j in order_l[i]:
            if not act_i[j]:
                continue
            if j < n_caps:
                ops.append((CAPSULE, col_i[j], caps_i[j]))
            elif j < n_cc:
                ops.append((CIRCLE, col_i[j], circ_i[j - n_caps]))
            else:
                ops.append((POLY, col_i[j], hull(polys[j - n_cc][i])))
        items.append(Item(depth_l[i], ops, (x0, y0, x1, y1), pids[i], index[i], frame_l[i]))
    return items
