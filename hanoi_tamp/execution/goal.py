"""The goal of an episode, kept apart from any initial state so it can be re-planned from.

An :class:`EpisodeGoal` remembers the goal formula and the size rule
(``smaller`` facts) of the problem the user gave.  Every plan of the episode,
the first and each replan, solves the goal from the state as perceived, with
that rule: perception measures box sizes, but which box may stand on which is
the user's rule (the reverse-tower example allows any order).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from unified_planning.model import FNode

from hanoi_tamp.errors import BadInputError
from hanoi_tamp.planning import PlanningProblem, SymbolicState, parse_problem_text
from hanoi_tamp.planning.state import ROBOT_START


def _atom(node: FNode) -> str:
    args = " ".join(str(a) for a in node.args)
    return f"({node.fluent().name} {args})" if args else f"({node.fluent().name})"


def _to_pddl(node: FNode) -> str:
    """A goal formula as PDDL text (the shipped domain's goals: and/or/not over atoms)."""
    if node.is_and():
        return "(and " + " ".join(_to_pddl(a) for a in node.args) + ")"
    if node.is_or():
        return "(or " + " ".join(_to_pddl(a) for a in node.args) + ")"
    if node.is_not():
        return f"(not {_to_pddl(node.arg(0))})"
    if node.is_fluent_exp():
        return _atom(node)
    if node.is_bool_constant():
        return "(and)" if node.is_true() else "(or)"
    raise BadInputError(f"goal formula {node} uses a construct the executor cannot check")


def _holds(node: FNode, facts: set[str]) -> bool:
    if node.is_and():
        return all(_holds(a, facts) for a in node.args)
    if node.is_or():
        return any(_holds(a, facts) for a in node.args)
    if node.is_not():
        return not _holds(node.arg(0), facts)
    if node.is_fluent_exp():
        return _atom(node) in facts
    if node.is_bool_constant():
        return node.is_true()
    raise BadInputError(f"goal formula {node} uses a construct the executor cannot check")


@dataclass
class EpisodeGoal:
    """A goal formula plus the size rule and the objects it speaks about.

    Example::

        goal = EpisodeGoal.from_problem(hanoi_problem(3))
        problem = goal.problem_for(perceived_state)   # plan from what is seen
        goal.holds(perceived_state)                   # False until the tower stands at l3
    """

    source: str
    formulas: list[FNode]
    boxes: list[str]
    locations: list[str]
    smaller: set[tuple[str, str]]
    domain_path: Path
    init_state: SymbolicState | None = None
    """The problem's own initial state, for comparing with what is perceived."""
    _counter: list[int] = field(default_factory=lambda: [0], repr=False)

    @classmethod
    def from_problem(cls, problem: PlanningProblem) -> EpisodeGoal:
        up = problem.up_problem
        objects = {t.name: [o.name for o in up.objects(t)] for t in up.user_types}
        smaller = {
            (str(f.args[0]), str(f.args[1]))
            for f, value in up.initial_values.items()
            if value.is_true() and f.fluent().name == "smaller"
        }
        try:
            init = SymbolicState.from_problem(problem)
        except BadInputError:
            init = None
        return cls(
            source=problem.source,
            formulas=list(up.goals),
            boxes=objects.get("box", []),
            locations=objects.get("location", []),
            smaller=smaller,
            domain_path=problem.domain_path,
            init_state=init,
        )

    @property
    def pddl(self) -> str:
        parts = [_to_pddl(f) for f in self.formulas]
        return parts[0] if len(parts) == 1 else "(and " + " ".join(parts) + ")"

    def extra_locations(self, state: SymbolicState) -> list[str]:
        """Locations of the problem that the perceived state lacks (the robot's start, ...)."""
        extra = [loc for loc in self.locations if loc not in state.locations]
        if ROBOT_START not in extra and ROBOT_START not in state.locations:
            extra.append(ROBOT_START)
        return extra

    def complete(self, state: SymbolicState) -> SymbolicState:
        """``state`` with the goal's non-tower locations added (so the goal's names exist)."""
        extra = self.extra_locations(state)
        if not extra:
            return state
        return SymbolicState(
            list(state.boxes),
            {k: list(v) for k, v in state.towers.items()},
            state.robot_at,
            state.holding,
            list(state.other_locations) + extra,
        )

    def check_against(self, state: SymbolicState) -> None:
        """Raise BadInputError if the goal names boxes or towers the perceived scene lacks."""
        missing_boxes = sorted(set(self.boxes) - set(state.boxes))
        if missing_boxes:
            raise BadInputError(
                f"{self.source}: boxes {missing_boxes} are not in the scene; "
                f"the scene has {state.boxes}"
            )
        towers_in_goal = {str(a) for f in self.formulas for a in _location_args(f)}
        unknown = sorted(towers_in_goal - set(self.complete(state).locations))
        if unknown:
            raise BadInputError(
                f"{self.source}: locations {unknown} are not in the scene; "
                f"the scene has {list(state.towers)}"
            )

    def facts(self, state: SymbolicState) -> list[str]:
        """Init facts of ``state`` with this goal's size rule instead of the perceived order."""
        facts = [f for f in state.facts() if not f.startswith("(smaller ")]
        present = set(state.boxes)
        facts += [f"(smaller {a} {b})" for a, b in sorted(self.smaller) if {a, b} <= present]
        return facts

    def holds(self, state: SymbolicState) -> bool:
        """True when the goal formula is true in ``state``."""
        facts = set(self.facts(self.complete(state)))
        return all(_holds(f, facts) for f in self.formulas)

    def problem_for(self, state: SymbolicState, name: str | None = None) -> PlanningProblem:
        """The PDDL problem: reach this goal from ``state``."""
        state = self.complete(state)
        self._counter[0] += 1
        name = name or f"replan-{self._counter[0]}"
        objects = " ".join(state.boxes) + " - box\n    " + " ".join(state.locations) + " - location"
        init = "\n    ".join(self.facts(state))
        text = (
            f"(define (problem {name})\n  (:domain box-rearrangement)\n"
            f"  (:objects\n    {objects})\n  (:init\n    {init})\n  (:goal {self.pddl}))\n"
        )
        return parse_problem_text(text, f"<{name} from {self.source}>", self.domain_path)


def _location_args(node: FNode) -> list:
    if node.is_fluent_exp():
        return [a for a in node.args if str(a.type) == "location"]
    return [x for a in node.args for x in _location_args(a)]
