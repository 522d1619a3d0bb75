"""Stable names for loose-box spots across perceptions.

Perception names a loose box's place after the box (``spot-b3``) and forgets
it when the box is lifted; a plan may still use it (set a box down there
again).  :class:`SpotMemory` keeps every spot seen in the episode by position:
a spot perceived within ``radius`` of a remembered one takes its name, and a
remembered spot with nothing on it stays in the state as an empty location.
"""

from __future__ import annotations

import math

from hanoi_tamp.execution.world import Pose2D, WorldView
from hanoi_tamp.planning import SymbolicState
from hanoi_tamp.world.symbolic import SPOT_PREFIX


class SpotMemory:
    def __init__(self, radius: float = 0.3):
        self.radius = radius
        self.spots: dict[str, Pose2D] = {}

    def apply(self, view: WorldView) -> None:
        """Rename ``view``'s spots to remembered names and add the remembered empty ones."""
        state = view.state
        perceived = [loc for loc in state.towers if loc.startswith(SPOT_PREFIX)]
        renames: dict[str, str] = {}
        taken: set[str] = set()
        for spot in perceived:
            pose = view.locations.get(spot)
            if pose is None:
                continue
            match = min(
                (
                    name
                    for name, p in self.spots.items()
                    if name not in taken and math.dist(p[:2], pose[:2]) <= self.radius
                ),
                key=lambda name: math.dist(self.spots[name][:2], pose[:2]),
                default=None,
            )
            if match is None:
                match = spot
                suffix = 2
                while match in self.spots or match in taken:
                    match = f"{spot}-{suffix}"
                    suffix += 1
                self.spots[match] = pose
            taken.add(match)
            renames[spot] = match
        towers: dict[str, list[str]] = {}
        for loc, stack in state.towers.items():
            towers[renames.get(loc, loc)] = list(stack)
        locations = {renames.get(k, k): v for k, v in view.locations.items()}
        for name, pose in self.spots.items():
            if name not in towers:
                towers[name] = []
                locations[name] = pose
        robot_at = renames.get(state.robot_at, state.robot_at)
        others = [loc for loc in state.other_locations if loc not in towers]
        view.state = SymbolicState(list(state.boxes), towers, robot_at, state.holding, others)
        view.locations = locations
