"""The top-down map: geometry lands where the scale says, overlays are drawn in their colours."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image

from services.sim.scene import Box, PlacedObject, Scene, SceneLayout
from services.sim.topdown import draw_topdown, save_png

SCALE = 50.0


def small_scene() -> Scene:
    t = 0.1
    boxes = (
        Box("Wall|n", "Wall", 0, 4, 4, 4 + t, 0, 2.5, 1.0),
        Box("Wall|s", "Wall", 0, -t, 4, 0, 0, 2.5, 1.0),
        Box("Wall|w", "Wall", -t, 0, 0, 4, 0, 2.5, 1.0),
        Box("Wall|e", "Wall", 4, 0, 4 + t, 4, 0, 2.5, 1.0),
        Box("Table|1", "DiningTable", 2.5, 2.5, 3.5, 3.5, 0, 0.75, 0.5, receptacle=True),
    )
    apple = PlacedObject("Apple|1", "Apple", 3.0, 0.83, 3.0, (0.1, 0.1, 0.1), "Table|1")
    return Scene(SceneLayout("Small", "Kitchen", (0, 0, 4, 4), 2.5, boxes), 0, (apple,))


def px(x: float, z: float) -> tuple[int, int]:
    """World to pixel for the 4x4 m room: 20 px margin, 0.15 m pad, north up."""
    return round(20 + (x + 0.15) * SCALE), round(20 + (4.15 - z) * SCALE)


def colour(img: Image.Image, x: float, z: float) -> tuple[int, int, int]:
    value = img.getpixel(px(x, z))
    assert isinstance(value, tuple)
    return (int(value[0]), int(value[1]), int(value[2]))


def near(img: Image.Image, x: float, z: float, radius: int = 2) -> list[tuple[int, int, int]]:
    """Colours in a small square around a world point: one-pixel lines may round either way."""
    cx, cy = px(x, z)
    out = []
    for dx in range(-radius, radius + 1):
        for dy in range(-radius, radius + 1):
            value = img.getpixel((cx + dx, cy + dy))
            assert isinstance(value, tuple)
            out.append((int(value[0]), int(value[1]), int(value[2])))
    return out


def test_geometry_and_overlays_are_where_they_belong() -> None:
    img = draw_topdown(
        small_scene(),
        agent=(1.0, 1.0, 90.0),
        path=[(0.5, 0.5), (1.0, 1.0)],
        candidates=[[(1.0, 1.0), (1.0, 2.5)], [(1.0, 1.0), (2.0, 1.8)]],
        scores=[0.1, 0.9],
        goal=(3.0, 0.8),
        scale_px_per_m=SCALE,
    )
    assert img.size == (round(4.3 * SCALE) + 40, round(4.3 * SCALE) + 40)
    rgb = img.convert("RGB")
    assert max(colour(rgb, 2.0, -0.05)) < 80  # the south wall is dark
    assert colour(rgb, 0.5, 3.0) != colour(rgb, 2.8, 2.8)  # floor and table differ
    assert any(c[2] > 150 and c[0] < 60 for c in near(rgb, 2.5, 3.0))  # receptacle outline
    # The best candidate (score 0.9) is the thick green one, the other one is blue.
    best = colour(rgb, 1.5, 1.4)
    assert best[1] > 120 and best[0] < 60
    assert any(c[2] > 150 and c[1] < 120 for c in near(rgb, 1.0, 2.0))
    assert not any(c[1] > 120 and c[0] < 60 for c in near(rgb, 1.0, 2.0))
    # The heading arrow points east (+x) from the agent.
    arrow = colour(rgb, 1.3, 1.0)
    assert arrow[0] > 180 and arrow[1] < 80
    # The apple is a dot at its position, the goal a cross.
    assert colour(rgb, 3.0, 3.0) != colour(rgb, 2.8, 2.8)
    goal = colour(rgb, 3.0, 0.8)
    assert goal[0] > 200 and goal[2] < 60


def test_layout_only_and_validation() -> None:
    layout = small_scene().layout
    img = draw_topdown(layout, scale_px_per_m=20)
    assert img.size == (round(4.3 * 20) + 40, round(4.3 * 20) + 40)
    with pytest.raises(ValueError, match="scores"):
        draw_topdown(layout, candidates=[[(0, 0), (1, 1)]], scores=[1.0, 2.0])


def test_save_png_writes_a_readable_file(tmp_path: Path) -> None:
    out = save_png(tmp_path / "maps" / "small.png", small_scene(), agent=(2.0, 2.0, 0.0))
    with Image.open(out) as img:
        assert img.format == "PNG"
        assert img.size[0] > 100
