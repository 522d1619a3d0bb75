"""Symbolic plans: ground actions, the public plan JSON format, a text form, UP conversion."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unified_planning.plans import ActionInstance, SequentialPlan

from hanoi_tamp.errors import PlanFileError
from hanoi_tamp.planning.problem import PlanningProblem

ACTION_NAMES = ("locomotion", "pickup", "unstack", "putdown", "stack")
LIFT_ACTIONS = ("pickup", "unstack")
SET_DOWN_ACTIONS = ("putdown", "stack")


def _undoes(lift: GroundAction, set_down: GroundAction) -> bool:
    """True when ``set_down`` puts the box back exactly where ``lift`` took it from."""
    if lift.name == "pickup":
        return set_down.name == "putdown" and set_down.args == lift.args
    return set_down.name == "stack" and set_down.args == lift.args


def _next_non_walk(actions: list[GroundAction], i: int) -> int | None:
    j = i + 1
    while j < len(actions) and actions[j].name == "locomotion":
        j += 1
    return j if j < len(actions) else None


_TEXT_LINE = re.compile(r"^\s*(?:\d+[.:]?\s*)?\(\s*([^()]+?)\s*\)\s*(?:;.*)?$")


@dataclass(frozen=True)
class GroundAction:
    """One action of the domain with its arguments, e.g. ``unstack(b1, b2, l1)``."""

    name: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"({' '.join((self.name, *self.args))})"

    @property
    def is_move_start(self) -> bool:
        """Lifting a box starts one Hanoi move."""
        return self.name in LIFT_ACTIONS


@dataclass
class SymbolicPlan:
    """A sequence of ground actions, with the planner that made it.

    Reads and writes the public Humanoid Hanoi plan JSON
    ``{"plan": [{"locomotion": ["l1", "l3"]}, ...], "cost": N}`` and a text
    form with one ``(action arg ...)`` per line.
    """

    actions: list[GroundAction]
    planner: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def cost(self) -> int:
        """Unit action cost, as in the public plan files."""
        return len(self.actions)

    @property
    def moves(self) -> int:
        """Box moves (each a lift followed by a set-down)."""
        return sum(a.is_move_start for a in self.actions)

    # --- the public JSON format -------------------------------------------
    def to_json_dict(self) -> dict[str, Any]:
        return {"plan": [{a.name: list(a.args)} for a in self.actions], "cost": self.cost}

    def to_json(self) -> str:
        return json.dumps(self.to_json_dict(), indent=1)

    @classmethod
    def from_json_dict(cls, data: Any, source: str = "<plan>") -> SymbolicPlan:
        if not isinstance(data, dict) or not isinstance(data.get("plan"), list):
            raise PlanFileError(
                f'{source}: expected an object with a "plan" list, e.g. '
                '{"plan": [{"locomotion": ["l1", "l3"]}], "cost": 1}'
            )
        actions = []
        for index, step in enumerate(data["plan"]):
            if not (isinstance(step, dict) and len(step) == 1):
                raise PlanFileError(
                    f"{source}: plan[{index}] must be one {{action: [args]}} pair, got {step!r}"
                )
            ((name, args),) = step.items()
            if not (isinstance(args, list) and all(isinstance(a, str) for a in args)):
                raise PlanFileError(f"{source}: plan[{index}] ({name}) args must be a string list")
            actions.append(GroundAction(name, tuple(args)))
        return cls(actions)

    # --- the text form ----------------------------------------------------
    def to_text(self) -> str:
        width = len(str(len(self.actions)))
        header = f"; {len(self.actions)} actions, {self.moves} moves, cost {self.cost}"
        if self.planner:
            header += f", planner {self.planner}"
        lines = [header]
        move = 0
        for index, action in enumerate(self.actions, start=1):
            note = ""
            if action.is_move_start:
                move += 1
                note = f"  ; move {move}"
            lines.append(f"{index:>{width}}  {action}{note}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_text(cls, text: str, source: str = "<plan>") -> SymbolicPlan:
        actions = []
        for lineno, line in enumerate(text.splitlines(), start=1):
            if not line.strip() or line.lstrip().startswith(";"):
                continue
            match = _TEXT_LINE.match(line)
            if not match:
                raise PlanFileError(
                    f"{source}:{lineno}: expected '(action arg ...)', got {line.strip()!r}"
                )
            name, *args = match.group(1).split()
            actions.append(GroundAction(name.lower(), tuple(args)))
        return cls(actions)

    # --- files ------------------------------------------------------------
    @classmethod
    def load(cls, path: Path | str) -> SymbolicPlan:
        """Read a plan file: JSON (public format) if it parses as JSON, else the text form."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as error:
            raise PlanFileError(f"cannot read plan file {path}: {error.strerror}") from None
        if text.lstrip().startswith(("{", "[")):
            try:
                data = json.loads(text)
            except json.JSONDecodeError as error:
                raise PlanFileError(f"{path}:{error.lineno}: not valid JSON: {error.msg}") from None
            return cls.from_json_dict(data, str(path))
        return cls.from_text(text, str(path))

    def save(self, path: Path | str) -> None:
        """Write JSON for a ``.json`` path, the text form otherwise."""
        path = Path(path)
        path.write_text(self.to_json() + "\n" if path.suffix == ".json" else self.to_text())

    # --- unified-planning -------------------------------------------------
    def to_up(self, problem: PlanningProblem, source: str = "<plan>") -> SequentialPlan:
        """The plan as UP action instances; unknown actions/objects/arity raise PlanFileError."""
        up_problem = problem.up_problem
        action_names = [a.name for a in up_problem.actions]
        object_names = {o.name for o in up_problem.all_objects}
        instances = []
        for index, action in enumerate(self.actions):
            if action.name not in action_names:
                raise PlanFileError(
                    f"{source}: step {index + 1}: unknown action {action.name!r}; "
                    f"valid: {', '.join(action_names)}"
                )
            up_action = up_problem.action(action.name)
            if len(action.args) != len(up_action.parameters):
                raise PlanFileError(
                    f"{source}: step {index + 1}: {action.name} takes "
                    f"{len(up_action.parameters)} arguments, got {len(action.args)}"
                )
            unknown = [a for a in action.args if a not in object_names]
            if unknown:
                raise PlanFileError(
                    f"{source}: step {index + 1}: unknown objects {unknown}; "
                    f"valid: {', '.join(sorted(object_names))}"
                )
            params = [up_problem.object(a) for a in action.args]
            instances.append(ActionInstance(up_action, params))
        return SequentialPlan(instances)

    @classmethod
    def from_up(cls, plan: SequentialPlan, planner: str | None = None) -> SymbolicPlan:
        actions = [
            GroundAction(a.action.name, tuple(str(p) for p in a.actual_parameters))
            for a in plan.actions
        ]
        return cls(actions, planner=planner)

    def simplify(self) -> SymbolicPlan:
        """Remove the detours satisficing planners leave; the result is validated by the caller.

        Two rewrites, applied until nothing changes: consecutive walks become
        one (:meth:`merge_locomotion`), and a box lifted again right after it
        was set down (only walking in between) is carried straight to its
        second destination, or left alone if that is where it came from.
        Both are sound here because nothing else changes in between.
        """
        plan = self.merge_locomotion()
        while True:
            shorter = plan._merge_repeated_moves().merge_locomotion()
            if len(shorter) == len(plan):
                return plan
            plan = shorter

    def _merge_repeated_moves(self) -> SymbolicPlan:
        """One rewrite step: drop a round trip, or join a box's two consecutive moves."""
        actions = list(self.actions)
        for i, action in enumerate(actions):
            j = _next_non_walk(actions, i)
            if j is None:
                continue
            if action.is_move_start and _undoes(action, actions[j]):
                # Lifted and set back where it was: drop both, keep the walks.
                del actions[j]
                del actions[i]
                return SymbolicPlan(actions, self.planner, dict(self.metadata))
            if (
                action.name in SET_DOWN_ACTIONS
                and actions[j].is_move_start
                and actions[j].args[0] == action.args[0]
            ):
                # Set down at B and lifted again at B: carry it on instead.  The walks
                # in between lead from B back to B, so they go too.
                del actions[i : j + 1]
                return SymbolicPlan(actions, self.planner, dict(self.metadata))
        return self

    def merge_locomotion(self) -> SymbolicPlan:
        """Join consecutive walks (a→b, b→c becomes a→c) and drop walks that stay in place.

        Sound for this domain: locomotion only changes where the robot is.
        Satisficing planners often wander; the robot should not.
        """
        merged: list[GroundAction] = []
        for action in self.actions:
            if action.name == "locomotion" and merged and merged[-1].name == "locomotion":
                start = merged.pop().args[0]
                action = GroundAction("locomotion", (start, action.args[1]))
            merged.append(action)
        kept = [a for a in merged if not (a.name == "locomotion" and a.args[0] == a.args[1])]
        return SymbolicPlan(kept, self.planner, dict(self.metadata))
