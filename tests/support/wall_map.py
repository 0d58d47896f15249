"""The walled map several folders' tests plan on (tests/conftest.py loads it
as the ``wall_scene`` fixtures): 20 x 12, the border walled, a wall at x = 9
from y = 0 to 8, so the only way through is the gap at y = 9, 10; one query
(2, 2) -> (17, 9). In the LLM-A* environment format."""

WALL_START, WALL_GOAL = (2, 2), (17, 9)

WALL_ENV = {
    "range_x": [0, 20],
    "range_y": [0, 12],
    "horizontal_barriers": [],
    "vertical_barriers": [[9, 0, 8]],
    "start": list(WALL_START),
    "goal": list(WALL_GOAL),
}
