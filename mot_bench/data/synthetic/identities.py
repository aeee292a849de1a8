"""Identities: persistent body traits plus clothing chosen per day, and look-alike groups.

Body traits (height, build, skin tone, hair colour and style, gait) never change; clothing is drawn anew
for each day an identity is filmed (sometimes a favourite outfit comes back), so long-term re-ID cannot
lean on clothing. Look-alike groups are different people who wear the same colours on every day they are
filmed (team shirts, uniforms), so appearance alone cannot separate them.

Attribute codes follow the P-DESTRE columns; where PROTOCOL.md does not confirm a code's meaning the
synthetic model uses its own labels, listed in :data:`SYNTHETIC_CODES`.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

#: The synthetic generator's own labels per attribute code (only gender and hairstyle 0/4 and head
#: accessory 0/1 coincide with codes that PROTOCOL.md confirms for the real data).
SYNTHETIC_CODES: dict[str, dict[int, str]] = {
    "gender": {0: "male", 1: "female"},
    "hairstyle": {0: "bald", 1: "short", 2: "medium", 3: "long", 4: "horse tail"},
    "head_accessories": {0: "hat", 1: "scarf", 4: "none"},
    "upper_body": {0: "t-shirt", 1: "long-sleeve shirt", 2: "jacket", 3: "hoodie", 4: "sleeveless top"},
    "lower_body": {0: "trousers", 1: "shorts", 2: "skirt"},
    "feet": {0: "shoes", 1: "sneakers", 2: "boots"},
    "accessories": {0: "none", 1: "backpack", 2: "shoulder bag", 3: "handbag"},
}

SKIN = np.array([[246, 214, 186], [236, 188, 150], [214, 160, 118], [184, 124, 86], [136, 88, 58], [92, 60, 42]], float)
HAIR = np.array([[28, 24, 24], [58, 40, 30], [102, 70, 44], [196, 164, 106], [150, 72, 40], [168, 166, 162]], float)
HAIR_P = np.array([0.35, 0.25, 0.15, 0.1, 0.05, 0.1])
CLOTH = np.array([
    [236, 236, 232], [30, 30, 34], [120, 120, 124], [34, 44, 92], [46, 94, 178], [130, 170, 214], [186, 36, 40],
    [110, 30, 42], [40, 120, 60], [96, 100, 50], [176, 156, 106], [214, 198, 170], [110, 76, 50], [232, 200, 60],
    [232, 120, 40], [230, 150, 180], [110, 60, 140], [30, 130, 136], [70, 96, 140], [200, 60, 120],
], float)
LOWER = np.array([[52, 72, 110], [30, 30, 34], [92, 92, 96], [170, 150, 104], [210, 196, 168], [34, 40, 70],
                  [96, 66, 46], [74, 100, 150], [228, 228, 224]], float)
SHOES = np.array([[236, 236, 236], [26, 26, 28], [96, 62, 40], [120, 120, 124], [180, 40, 40]], float)
BAGS = np.array([[26, 26, 30], [96, 62, 40], [34, 44, 92], [170, 40, 40], [110, 110, 114], [50, 100, 60]], float)
#: Street-level (OOD) acquisition: a colder season, darker and more muted clothes.
CLOTH_STREET = np.array([
    [30, 30, 34], [60, 60, 66], [96, 96, 100], [40, 46, 70], [70, 50, 40], [100, 86, 60], [60, 72, 56],
    [120, 40, 40], [150, 150, 150], [90, 110, 140], [200, 196, 186], [140, 110, 80],
], float)


@dataclass
class Clothing:
    """What one identity wears on one day (types are codes of :data:`SYNTHETIC_CODES`)."""

    upper: int
    upper_rgb: tuple[int, int, int]
    lower: int
    lower_rgb: tuple[int, int, int]
    feet: int
    feet_rgb: tuple[int, int, int]
    accessory: int
    accessory_rgb: tuple[int, int, int]
    head: int
    head_rgb: tuple[int, int, int]

    def as_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@dataclass
class Identity:
    """One person: body traits that never change, and clothing per day filmed."""

    pid: int
    gender: int
    height: float  # metres
    build: float  # width scale, 1 = average
    skin_rgb: tuple[int, int, int]
    hair_rgb: tuple[int, int, int]
    hairstyle: int
    speed: float  # preferred walking speed, m/s
    stride: float  # gait cycle length / height
    arm_swing: float  # radians
    leg_swing: float  # radians
    clothing: dict[str, Clothing] = field(default_factory=dict)  # day -> clothing
    lookalike_group: int | None = None

    @property
    def days(self) -> tuple[str, ...]:
        return tuple(sorted(self.clothing, key=_day_key))

    def traits(self) -> dict[str, Any]:
        return {
            "gender": self.gender, "height_m": round(self.height, 3), "build": round(self.build, 3),
            "skin_rgb": list(self.skin_rgb), "hair_rgb": list(self.hair_rgb), "hairstyle": self.hairstyle,
            "speed_mps": round(self.speed, 3), "stride": round(self.stride, 3), "arm_swing": round(self.arm_swing, 3),
            "leg_swing": round(self.leg_swing, 3), "lookalike_group": self.lookalike_group,
        }

    def attributes(self, day: str) -> dict[str, int]:
        """P-DESTRE attribute codes of this identity on ``day``."""
        c = self.clothing[day]
        return {
            "gender": self.gender, "hairstyle": self.hairstyle, "head_accessories": c.head, "upper_body": c.upper,
            "lower_body": c.lower, "feet": c.feet, "accessories": c.accessory,
        }


def _day_key(day: str) -> tuple[int, ...]:
    parts = day.split("-")
    return tuple(int(p) for p in reversed(parts)) if all(p.isdigit() for p in parts) else (0,)


def _rgb(palette: np.ndarray, rng: np.random.Generator, jitter: float = 10.0) -> tuple[int, int, int]:
    base = palette[rng.integers(len(palette))]
    return tuple(int(v) for v in np.clip(base + rng.normal(0, jitter, 3), 0, 255))  # type: ignore[return-value]


def _clothing(rng: np.random.Generator, gender: int, street: bool) -> Clothing:
    palette = CLOTH_STREET if street else CLOTH
    if street:
        upper = int(rng.choice([1, 2, 3], p=[0.25, 0.5, 0.25]))
    else:
        upper = int(rng.choice([0, 1, 2, 3, 4], p=[0.42, 0.2, 0.16, 0.14, 0.08]))
    lower_p = [0.8, 0.15, 0.05] if gender == 0 else [0.55, 0.2, 0.25]
    if street:
        lower_p = [0.9, 0.0, 0.1]
    lower = int(rng.choice([0, 1, 2], p=lower_p))
    accessory = int(rng.choice([0, 1, 2, 3], p=[0.45, 0.3, 0.15, 0.1]))
    head = int(rng.choice([0, 1, 4], p=[0.12, 0.06 if not street else 0.2, 0.82 if not street else 0.68]))
    return Clothing(
        upper=upper, upper_rgb=_rgb(palette, rng), lower=lower, lower_rgb=_rgb(LOWER if not street else palette, rng),
        feet=int(rng.choice([0, 1, 2], p=[0.4, 0.5, 0.1])), feet_rgb=_rgb(SHOES, rng, 6),
        accessory=accessory, accessory_rgb=_rgb(BAGS, rng, 8), head=head, head_rgb=_rgb(palette, rng),
    )


def make_identities(
    rng: np.random.Generator,
    n: int,
    days: list[str],
    pid_start: int = 1,
    street: bool = False,
    lookalike_fraction: float = 0.2,
    days_p: float = 0.65,
) -> list[Identity]:
    """``n`` identities, each filmed on a random non-empty subset of ``days`` (each day with probability
    ``days_p``), with new clothing per day (15% reuse the previous outfit), and ``lookalike_fraction`` of
    them in look-alike groups of 2-3 that share clothing colours on every day."""
    people: list[Identity] = []
    for i in range(n):
        gender = int(rng.random() < 0.45)
        height = float(np.clip(rng.normal(1.62 if gender else 1.76, 0.065), 1.45, 1.98))
        if gender:
            hairstyle = int(rng.choice([1, 2, 3, 4], p=[0.15, 0.3, 0.3, 0.25]))
        else:
            hairstyle = int(rng.choice([0, 1, 2, 3], p=[0.08, 0.72, 0.15, 0.05]))
        hair = HAIR[rng.choice(len(HAIR), p=HAIR_P)] + rng.normal(0, 6, 3)
        skin = SKIN[rng.integers(len(SKIN))] + rng.normal(0, 6, 3)
        person = Identity(
            pid=pid_start + i, gender=gender, height=height, build=float(np.clip(rng.normal(1.0, 0.09), 0.8, 1.25)),
            skin_rgb=tuple(int(v) for v in np.clip(skin, 0, 255)),  # type: ignore[arg-type]
            hair_rgb=tuple(int(v) for v in np.clip(hair, 0, 255)),  # type: ignore[arg-type]
            hairstyle=hairstyle, speed=float(np.clip(rng.normal(1.25, 0.15), 0.85, 1.7)),
            stride=float(rng.uniform(0.78, 0.92)), arm_swing=float(rng.uniform(0.2, 0.5)),
            leg_swing=float(rng.uniform(0.36, 0.5)),
        )
        present = [d for d in days if rng.random() < days_p]
        if not present:
            present = [days[int(rng.integers(len(days)))]]
        previous: Clothing | None = None
        for day in present:
            if previous is not None and rng.random() < 0.15:
                person.clothing[day] = previous
            else:
                person.clothing[day] = _clothing(rng, gender, street)
            previous = person.clothing[day]
        people.append(person)

    # Look-alike groups: copy the leader's clothing onto the followers for every day.
    order = rng.permutation(n)
    n_alike = int(round(lookalike_fraction * n))
    group, pos = 0, 0
    while pos + 1 < n_alike:
        size = min(int(rng.integers(2, 4)), n_alike - pos)
        if size < 2:
            break
        members = [people[j] for j in order[pos:pos + size]]
        leader = members[0]
        for member in members:
            member.lookalike_group = group
        for member in members[1:]:
            for day in list(member.clothing):
                if day not in leader.clothing:  # look-alikes are filmed together: the leader joins that day
                    leader.clothing[day] = _clothing(rng, leader.gender, street)
                same = leader.clothing[day]
                if member.gender == 0 and same.lower == 2:
                    same = replace(same, lower=0)  # same colours; no skirt
                member.clothing[day] = same
        group += 1
        pos += size
    return people
