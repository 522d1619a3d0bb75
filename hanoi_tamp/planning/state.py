"""Symbolic world states and goals, and the PDDL problems built from them.

A :class:`SymbolicState` is the form perception produces: which boxes stand
in which tower (bottom first), where the robot is, what it holds, and the
boxes' size order.  Together with a :class:`GoalSpec` (or PDDL goal text)
it becomes a PDDL problem over the shipped domain.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from hanoi_tamp.config_files import read_model_file
from hanoi_tamp.errors import BadInputError
from hanoi_tamp.planning.problem import PlanningProblem, parse_problem_text

ROBOT_START = "origin"  # the robot's start, away from every tower (the benchmark's setting)


def box_names(n: int) -> list[str]:
    """``b1..bN``, smallest first, as in the public plan format."""
    return [f"b{i}" for i in range(1, n + 1)]


def tower_names(n: int = 3) -> list[str]:
    """``l1..lN``."""
    return [f"l{i}" for i in range(1, n + 1)]


@dataclass
class SymbolicState:
    """Boxes in towers, the robot's place and grip, and the size order.

    ``boxes`` lists every box smallest first; a box may be stacked on any box
    after it in that list.  ``towers`` maps every tower location to its stack,
    bottom first (an empty list for an empty tower).  ``other_locations`` are
    places the robot can walk to that never hold boxes (its start).
    """

    boxes: list[str]
    towers: dict[str, list[str]]
    robot_at: str
    holding: str | None = None
    other_locations: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.check()

    @property
    def locations(self) -> list[str]:
        return list(self.towers) + [loc for loc in self.other_locations if loc not in self.towers]

    def check(self) -> None:
        """Raise :class:`BadInputError` if the state is not self-consistent."""
        seen: list[str] = [b for stack in self.towers.values() for b in stack]
        if self.holding is not None:
            seen.append(self.holding)
        unknown = sorted(set(seen) - set(self.boxes))
        if unknown:
            raise BadInputError(f"state names unknown boxes {unknown}; known boxes: {self.boxes}")
        duplicated = sorted({b for b in seen if seen.count(b) > 1})
        if duplicated:
            raise BadInputError(f"boxes {duplicated} appear in more than one place in the state")
        missing = sorted(set(self.boxes) - set(seen))
        if missing:
            raise BadInputError(f"state does not say where boxes {missing} are")
        if self.robot_at not in self.locations:
            raise BadInputError(
                f"robot location {self.robot_at!r} is not a location; known: {self.locations}"
            )

    def size_rank(self, box: str) -> int:
        return self.boxes.index(box)

    def tower_of(self, box: str) -> str | None:
        for loc, stack in self.towers.items():
            if box in stack:
                return loc
        return None

    def obeys_size_order(self) -> bool:
        """True when no box stands on a smaller one (the Hanoi rule)."""
        return all(
            self.size_rank(upper) < self.size_rank(lower)
            for stack in self.towers.values()
            for lower, upper in zip(stack, stack[1:])
        )

    def facts(self) -> list[str]:
        """The initial-state facts of the domain, as PDDL atoms."""
        facts = [f"(robot-at {self.robot_at})"]
        facts.append(f"(holding {self.holding})" if self.holding else "(hand-empty)")
        for loc, stack in self.towers.items():
            if not stack:
                facts.append(f"(empty {loc})")
                continue
            facts.append(f"(on-floor {stack[0]} {loc})")
            facts.extend(f"(on {upper} {lower})" for lower, upper in zip(stack, stack[1:]))
            facts.extend(f"(box-at {box} {loc})" for box in stack)
            facts.append(f"(clear {stack[-1]})")
        for i, small in enumerate(self.boxes):
            facts.extend(f"(smaller {small} {large})" for large in self.boxes[i + 1 :])
        return facts

    def to_pddl(self, goal: GoalSpec | str, name: str = "rearrangement") -> str:
        """A PDDL problem over the shipped domain; ``goal`` is a GoalSpec or PDDL goal text."""
        goal_text = goal.to_pddl(self) if isinstance(goal, GoalSpec) else goal.strip()
        objects = " ".join(self.boxes) + " - box\n    " + " ".join(self.locations) + " - location"
        init = "\n    ".join(self.facts())
        return (
            f"(define (problem {name})\n  (:domain box-rearrangement)\n"
            f"  (:objects\n    {objects})\n  (:init\n    {init})\n  (:goal {goal_text}))\n"
        )

    def to_problem(self, goal: GoalSpec | str, name: str = "rearrangement") -> PlanningProblem:
        """Parse :meth:`to_pddl` into a planning problem (errors in goal text name ``<name>``)."""
        return parse_problem_text(self.to_pddl(goal, name), f"<{name}>")

    @classmethod
    def hanoi(cls, n: int, start: str = "l1", robot_at: str = ROBOT_START) -> SymbolicState:
        """All ``n`` boxes stacked at ``start`` (largest at the bottom), three towers."""
        if n < 1:
            raise BadInputError(f"a Hanoi problem needs at least one box, got {n}")
        towers = {loc: [] for loc in tower_names(3)}
        if start not in towers:
            raise BadInputError(f"start tower {start!r} is not one of {list(towers)}")
        towers[start] = list(reversed(box_names(n)))
        others = [] if robot_at in towers else [robot_at]
        return cls(box_names(n), towers, robot_at, None, others)

    @classmethod
    def from_problem(cls, problem: PlanningProblem) -> SymbolicState:
        """Read the initial state of a problem over the shipped domain back into this form."""
        up_problem = problem.up_problem
        true_atoms = [
            (fluent.fluent().name, [str(a) for a in fluent.args])
            for fluent, value in up_problem.initial_values.items()
            if value.is_true()
        ]
        by_name: dict[str, list[list[str]]] = {}
        for name, args in true_atoms:
            by_name.setdefault(name, []).append(args)
        objects_of = {
            t.name: [o.name for o in up_problem.objects(t)] for t in up_problem.user_types
        }
        boxes = objects_of.get("box", [])
        locations = objects_of.get("location", [])
        larger_count = {b: 0 for b in boxes}
        for small, _large in by_name.get("smaller", []):
            larger_count[small] += 1
        boxes_by_size = sorted(boxes, key=lambda b: -larger_count[b])
        on = {upper: lower for upper, lower in by_name.get("on", [])}
        towers: dict[str, list[str]] = {}
        for box, loc in by_name.get("on-floor", []):
            stack = [box]
            above = {lower: upper for upper, lower in on.items()}
            while stack[-1] in above:
                stack.append(above[stack[-1]])
            towers[loc] = stack
        for (loc,) in by_name.get("empty", []):
            towers.setdefault(loc, [])
        robot = [args[0] for args in by_name.get("robot-at", [])]
        if len(robot) != 1:
            raise BadInputError(f"{problem.source}: the robot must be at exactly one location")
        held = [args[0] for args in by_name.get("holding", [])]
        others = [loc for loc in locations if loc not in towers]
        return cls(boxes_by_size, towers, robot[0], held[0] if held else None, others)


class GoalSpec(BaseModel):
    """A goal as towers to build: per location, the boxes bottom first.

    Locations not named are unconstrained.  ``robot_at`` optionally asks the
    robot to end at a location.  As YAML::

        towers:
          l3: [b3, b2, b1]
    """

    model_config = ConfigDict(extra="forbid")

    towers: dict[str, list[str]] = Field(default_factory=dict)
    robot_at: str | None = None

    @classmethod
    def hanoi(cls, n: int, goal: str = "l3") -> GoalSpec:
        """All ``n`` boxes at ``goal``, largest at the bottom."""
        return cls(towers={goal: list(reversed(box_names(n)))})

    def to_pddl(self, state: SymbolicState) -> str:
        """The goal as PDDL text, checked against the objects of ``state``."""
        atoms: list[str] = []
        for loc, stack in self.towers.items():
            if loc not in state.towers:
                raise BadInputError(
                    f"goal names unknown tower location {loc!r}; towers: {list(state.towers)}"
                )
            unknown = [b for b in stack if b not in state.boxes]
            if unknown:
                raise BadInputError(f"goal names unknown boxes {unknown}; boxes: {state.boxes}")
            if stack:
                atoms.append(f"(on-floor {stack[0]} {loc})")
            else:
                atoms.append(f"(empty {loc})")
            atoms.extend(f"(on {upper} {lower})" for lower, upper in zip(stack, stack[1:]))
        if self.robot_at is not None:
            if self.robot_at not in state.locations:
                raise BadInputError(
                    f"goal robot location {self.robot_at!r} unknown; known: {state.locations}"
                )
            atoms.append(f"(robot-at {self.robot_at})")
        if not atoms:
            raise BadInputError("the goal is empty: name at least one tower or robot_at")
        return "(and " + " ".join(atoms) + ")"


def hanoi_problem(
    n: int, goal: str = "l3", start: str = "l1", robot_at: str = ROBOT_START
) -> PlanningProblem:
    """The ``n``-box Tower-of-Hanoi problem: all boxes from ``start`` to ``goal``."""
    state = SymbolicState.hanoi(n, start=start, robot_at=robot_at)
    if goal == start:
        raise BadInputError(f"goal tower {goal!r} is the start tower; choose another of l1..l3")
    return state.to_problem(GoalSpec.hanoi(n, goal), name=f"hanoi-{n}")


class StateFile(BaseModel):
    """A symbolic state as a JSON/YAML file (the fields of :class:`SymbolicState`)."""

    model_config = ConfigDict(extra="forbid")

    boxes: list[str] = Field(description="every box, smallest first")
    towers: dict[str, list[str]] = Field(description="per tower location, boxes bottom first")
    robot_at: str
    holding: str | None = None
    other_locations: list[str] = Field(default_factory=list)


def load_state(path: Path | str) -> SymbolicState:
    """Read a :class:`SymbolicState` from a JSON/YAML file."""
    example = "{boxes: [b1, b2], towers: {l1: [b2, b1], l2: []}, robot_at: l1}"
    data = read_model_file(path, StateFile, "state", example)
    return SymbolicState(**data.model_dump())


def load_goal(path: Path | str) -> GoalSpec:
    """Read a :class:`GoalSpec` from a JSON/YAML file."""
    return read_model_file(path, GoalSpec, "goal", "{towers: {l3: [b3, b2, b1]}, robot_at: l1}")
