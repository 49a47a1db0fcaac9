"""Hand-made scenes with known geometry for simulator tests."""

from __future__ import annotations

from services.sim.scene import Box, PlacedObject, Scene, SceneLayout


def walls(w: float, d: float) -> list[Box]:
    t, h = 0.1, 2.6
    return [
        Box("Wall|W", "Wall", -t, -t, 0.0, d + t, 0.0, h, 1.0),
        Box("Wall|E", "Wall", w, -t, w + t, d + t, 0.0, h, 1.0),
        Box("Wall|S", "Wall", 0.0, -t, w, 0.0, 0.0, h, 1.0),
        Box("Wall|N", "Wall", 0.0, d, w, d + t, 0.0, h, 1.0),
    ]


def known_room() -> Scene:
    """A 5 x 5 m room: a table (0.5) in the middle, a fridge (1.0) east, a plant (0.2) west."""
    boxes = [
        *walls(5.0, 5.0),
        Box("DiningTable|T", "DiningTable", 2.0, 2.0, 3.0, 3.0, 0.0, 0.75, 0.5, receptacle=True),
        Box("Fridge|F", "Fridge", 4.3, 0.5, 5.0, 1.3, 0.0, 1.8, 1.0),
        Box("HousePlant|P", "HousePlant", 0.0, 4.0, 0.5, 4.5, 0.0, 0.9, 0.2),
    ]
    layout = SceneLayout("TestRoom", "Kitchen", (0.0, 0.0, 5.0, 5.0), 2.6, tuple(boxes))
    apple = PlacedObject("Apple|T", "Apple", 2.08, 0.79, 2.5, (0.08, 0.08, 0.08), "DiningTable|T")
    cup = PlacedObject("Cup|T", "Cup", 2.5, 0.8, 2.92, (0.1, 0.1, 0.1), "DiningTable|T")
    return Scene(layout, 0, (apple, cup))
