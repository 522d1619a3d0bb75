"""What the executor needs from a world: ticks, perception as a symbolic state, and a fall flag.

Two worlds fill in :class:`World`: :class:`~hanoi_tamp.execution.session_world.SessionWorld`
(MuJoCo physics through a :class:`~hanoi_tamp.backends.session.RobotSession`) and
:class:`~hanoi_tamp.execution.symbolic_world.SymbolicWorld` (a fast stand-in that applies
skill effects to a symbolic state, for tests and dry runs).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from hanoi_tamp.planning import SymbolicState
from hanoi_tamp.trace.schema import GroundTruthEvent, StateSampleRecord

Pose2D = tuple[float, float, float]


@dataclass(frozen=True)
class BoxView:
    """A perceived box: centre (world, m), yaw (rad), full edges (m)."""

    name: str
    pos: tuple[float, float, float]
    yaw: float
    size: tuple[float, float, float]
    visible: bool = True


@dataclass
class WorldView:
    """One perception of the world, as the executor decides from it.

    ``state`` is the symbolic state as perceived; ``locations`` gives the believed
    ``(x, y, yaw)`` of every location in it (towers, loose-box spots, the start).
    """

    time: float
    state: SymbolicState
    robot_pose: Pose2D
    locations: dict[str, Pose2D]
    boxes: dict[str, BoxView] = field(default_factory=dict)


class World(Protocol):
    """The executor's access to a robot and its surroundings.

    ``tick`` holds a skill's directive for one skill period (20 ms).  ``perceive``
    raises :class:`~hanoi_tamp.world.symbolic.PerceptionError` when what is seen
    does not make a complete state (the executor then waits and looks again).
    ``state_sample`` carries ground truth for the trace only; the executor passes it on unread.
    """

    name: str
    held_box: str | None
    """What the executor believes it grasped (set on Pickup success, cleared on Place)."""

    @property
    def time(self) -> float: ...

    def start(self) -> Any: ...

    def tick(self, directive: Any) -> Any: ...

    def observe(self) -> Any: ...

    def idle_directive(self) -> Any: ...

    def perceive(self) -> WorldView: ...

    def fallen(self) -> bool: ...

    def state_sample(self) -> StateSampleRecord:
        """Robot and box poses, believed and (for the trace only) true."""
        ...

    def events(self) -> list[GroundTruthEvent]: ...
