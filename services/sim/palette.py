"""Deterministic flat colours: one per objectType, plus fixed ones for the room's structure.

Colours come from a hash of the type name (not Python's salted ``hash``), so a frame rendered
today and one rendered in another process are identical, and a detector fine-tuned on our frames
sees the same colour for "Apple" in every scene. Structure colours are fixed and kept apart from
the hashed range (which is bright and saturated) so that walls, floor and ceiling never collide
with an object's colour.
"""

from __future__ import annotations

import colorsys
import hashlib
from typing import Final

Rgb = tuple[int, int, int]

WALL_RGB: Final[Rgb] = (150, 146, 138)
FLOOR_RGB: Final[Rgb] = (96, 78, 60)
CEILING_RGB: Final[Rgb] = (222, 222, 226)

_STRUCTURE: Final[dict[str, Rgb]] = {
    "Wall": WALL_RGB,
    "Floor": FLOOR_RGB,
    "Ceiling": CEILING_RGB,
}

# Multipliers by face orientation: the same box reads as a solid because its faces differ.
SHADE_TOP: Final = 1.0
SHADE_SIDE_X: Final = 0.82  # faces whose normal is +-x
SHADE_SIDE_Z: Final = 0.66  # faces whose normal is +-z
SHADE_BOTTOM: Final = 0.5

# Top-down map colours by collision severity class (services.sim.scene.SEVERITY_*).
SEVERITY_RGB: Final[dict[float, Rgb]] = {
    1.0: (70, 70, 78),  # walls, heavy fixtures
    0.5: (196, 140, 84),  # furniture
    0.2: (140, 190, 130),  # small or soft things
}


def type_rgb(object_type: str) -> Rgb:
    """The colour of an objectType: fixed for structure, hashed (saturated, bright) otherwise."""
    fixed = _STRUCTURE.get(object_type)
    if fixed is not None:
        return fixed
    digest = hashlib.blake2b(object_type.encode("utf-8"), digest_size=4).digest()
    hue = int.from_bytes(digest[:2], "big") / 65536.0
    sat = 0.55 + 0.4 * digest[2] / 255.0
    val = 0.7 + 0.3 * digest[3] / 255.0
    r, g, b = colorsys.hsv_to_rgb(hue, sat, val)
    return (round(r * 255), round(g * 255), round(b * 255))


def shaded(rgb: Rgb, factor: float) -> Rgb:
    """Scale a colour by a shading factor, clamped to 0..255."""
    return (
        min(255, round(rgb[0] * factor)),
        min(255, round(rgb[1] * factor)),
        min(255, round(rgb[2] * factor)),
    )


def severity_rgb(severity: float) -> Rgb:
    """The top-down colour of a severity class (nearest class for unusual values)."""
    nearest = min(SEVERITY_RGB, key=lambda s: abs(s - severity))
    return SEVERITY_RGB[nearest]
