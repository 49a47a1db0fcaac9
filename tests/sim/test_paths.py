"""Free-space grid, geodesic fields and shortest action counts on hand-made layouts."""

from __future__ import annotations

import numpy as np
import pytest

from services.common.actions import ACTION_INDEX, Action
from services.sim.dynamics import BatchState, Statics, step
from services.sim.paths import (
    FreeSpaceGrid,
    geodesic_field,
    shortest_action_count,
    shortest_path_length_m,
)
from services.sim.physics import first_blocker
from services.sim.scene import AGENT_RADIUS_M, Box, Scene, SceneLayout
from services.sim.scenes import load_layout


def _room(w: float, d: float, *inner: tuple[float, float, float, float]) -> SceneLayout:
    t = 0.1
    walls = [
        (-t, -t, w + t, 0.0),
        (-t, d, w + t, d + t),
        (-t, 0.0, 0.0, d),
        (w, 0.0, w + t, d),
    ]
    boxes = tuple(
        Box(f"Wall|{i}", "Wall", x0, z0, x1, z1, 0.0, 2.6, 1.0)
        for i, (x0, z0, x1, z1) in enumerate(walls)
    ) + tuple(
        Box(f"Block|{i}", "CounterTop", x0, z0, x1, z1, 0.0, 0.9, 1.0)
        for i, (x0, z0, x1, z1) in enumerate(inner)
    )
    return SceneLayout("test", "Kitchen", (0.0, 0.0, w, d), 2.6, boxes)


EMPTY = _room(3.0, 3.0)
# A block fills the room but for a 0.5 m-wide L-shaped corridor along the south and east walls.
CORRIDOR = _room(3.0, 3.0, (0.0, 0.5, 2.5, 3.0))
# A wall from the west wall to x = 2.0 leaves a 1 m doorway on the east side.
DOORWAY = _room(3.0, 3.0, (0.0, 1.45, 2.0, 1.55))
# A wall across the whole room: the far half cannot be reached.
SPLIT = _room(3.0, 3.0, (0.0, 1.5, 3.0, 1.6))


def test_grid_marks_cells_within_the_radius_of_a_box_as_blocked() -> None:
    grid = FreeSpaceGrid.from_layout(EMPTY)
    assert grid.shape == (60, 60)
    centres = grid.centres()
    expect = first_blocker(centres.reshape(-1, 2), EMPTY.blocking_array, AGENT_RADIUS_M) < 0
    assert np.array_equal(grid.free.ravel(), expect)
    assert not grid.free[3, 30] and grid.free[4, 30]  # centres 0.175 and 0.225 from a wall


def test_straight_ahead_two_metres_is_eight_moves() -> None:
    assert shortest_action_count(EMPTY, (1.5, 0.4), 0.0, (1.5, 2.9)) == 8


def test_goal_behind_needs_twelve_rotations_first() -> None:
    assert shortest_action_count(EMPTY, (1.5, 0.4), 180.0, (1.5, 2.9)) == 12 + 8


def test_start_in_the_goal_region_needs_nothing() -> None:
    assert shortest_action_count(EMPTY, (1.5, 1.5), 0.0, (1.5, 1.9)) == 0


def test_corridor_detour_count() -> None:
    # East along the south corridor: x 0.25 -> 2.75 is 10 moves (9 reach only 2.5, and the
    # centre must be at x >= 2.7 to turn up the east corridor); 90 degrees of turning is 6
    # rotations; north z 0.25 -> 2.25 (0.5 m short of the goal) is 8 moves. 24 in all.
    assert shortest_action_count(CORRIDOR, (0.25, 0.25), 90.0, (2.75, 2.75)) == 24


def test_wall_forces_a_detour_through_the_doorway() -> None:
    start, goal = (0.5, 0.5), (0.5, 2.5)
    straight = shortest_action_count(EMPTY, start, 0.0, goal)
    assert straight == 6  # 2.0 m, less the 0.5 m radius, is six moves in the empty room
    # Round the wall's end: tangents of 1.764 m from the start and from the goal to the 0.2 m
    # circles about its corners (2.0, 1.45) and (2.0, 1.55), 0.1 m between them, an arc of
    # 128.4 degrees, less the 0.5 m radius: 3.576 m. The turns add some 180 degrees.
    geo = shortest_path_length_m(DOORWAY, start, goal)
    assert geo == pytest.approx(2 * 1.764 + 0.1 + 0.2 * np.deg2rad(128.4) - 0.5, abs=0.1)
    n = shortest_action_count(DOORWAY, start, 0.0, goal)
    assert n is not None
    assert geo / 0.25 + 8 <= n <= geo / 0.25 + 16


def test_unreachable_goal_is_none() -> None:
    assert shortest_action_count(SPLIT, (1.5, 0.5), 0.0, (1.5, 2.5)) is None
    assert shortest_path_length_m(SPLIT, (1.5, 0.5), (1.5, 2.5)) == np.inf


def test_start_inside_a_box_is_none() -> None:
    assert shortest_action_count(CORRIDOR, (1.0, 1.5), 0.0, (2.75, 2.75)) is None


def test_bfs_count_is_achievable_with_the_simulator() -> None:
    # Following the straight plan with dynamics.step reaches the goal in exactly that count.
    scene = Scene(EMPTY, 0)
    statics = Statics.from_scene(scene)
    state = BatchState(
        np.array([[1.5, 0.4]]), np.array([0.0]), np.zeros(1), np.array([-1]), np.zeros((1, 0, 3))
    )
    move = np.array([ACTION_INDEX[Action.MOVE_AHEAD]])
    for _ in range(8):
        state, res = step(statics, state, move, np.zeros((1, 2)))
        assert res.success.all()
    assert np.hypot(*(state.xz[0] - [1.5, 2.9])) <= 0.5 + 1e-9


@pytest.mark.parametrize(
    ("start", "goal"),
    [((0.4, 0.3), (2.6, 2.2)), ((2.7, 0.5), (0.6, 2.6)), ((1.0, 2.5), (2.5, 0.3))],
)
def test_geodesic_across_an_empty_room_is_euclidean_minus_radius(
    start: tuple[float, float], goal: tuple[float, float]
) -> None:
    expected = np.hypot(goal[0] - start[0], goal[1] - start[1]) - 0.5
    assert shortest_path_length_m(EMPTY, start, goal) == pytest.approx(expected, abs=0.05)


def test_geodesic_follows_the_corridor() -> None:
    # The start's cell centre is (0.275, 0.275). The shortest path runs east along z = 0.3
    # (2.225 m), round the block's corner on the 0.2 m circle (a quarter arc, 0.314 m), then
    # north along x = 2.7 to the disc at z = 2.75 - sqrt(0.25 - 0.05^2) (1.752 m): 4.29 m.
    d = shortest_path_length_m(CORRIDOR, (0.25, 0.25), (2.75, 2.75))
    assert d == pytest.approx(2.225 + 0.2 * np.pi / 2 + 1.7525, abs=0.1)


def test_field_lookups_are_vectorised_and_inf_outside() -> None:
    field = geodesic_field(CORRIDOR, np.array([2.75, 2.75]))
    pts = np.array([[[0.25, 0.25], [2.75, 2.6]], [[1.0, 1.5], [-1.0, 0.3]]])
    d = field.at(pts)
    assert d.shape == (2, 2)
    assert np.isfinite(d[0, 0]) and d[0, 1] == 0.0
    assert d[1, 0] == np.inf and d[1, 1] == np.inf  # inside the block; off the grid


def test_field_decreases_along_its_route_and_the_route_is_free() -> None:
    layout = load_layout("FloorPlan205")
    field = geodesic_field(layout, np.array([3.0, -3.0]))
    grid = field.grid
    start = grid.centres()[grid.free][0]
    route = field.route(start)
    assert route.shape[0] > 2
    vals = field.at(route[1:-1])
    assert np.all(np.diff(vals) < 1e-9)
    assert np.all(first_blocker(route[1:], layout.blocking_array, AGENT_RADIUS_M - 1e-6) < 0)
    assert np.hypot(*(route[-1] - [3.0, -3.0])) <= 0.5 + 1e-6


def test_real_layout_action_count_is_consistent_with_geodesic() -> None:
    layout = load_layout("FloorPlan201")
    grid = FreeSpaceGrid.from_layout(layout)
    cells = grid.centres()[grid.free]
    rng = np.random.default_rng(0)
    goal = cells[rng.integers(len(cells))]
    field = geodesic_field(layout, goal)
    for s in cells[rng.integers(len(cells), size=3)]:
        n = shortest_action_count(layout, s, 0.0, goal)
        geo = float(field.at(s[None])[0])
        assert n is not None
        # at least the moves the geodesic needs, at most those plus a full set of turns and
        # a detour allowance
        assert geo / 0.25 - 1 <= n <= geo / 0.25 * 1.3 + 12 + 6
