"""The classic Tower-of-Hanoi recursion as a planner, for Hanoi goals only.

It starts from any legal configuration (every tower in size order, hand
empty) and stacks all boxes, in size order, on one goal tower; with three
towers the result has the minimal number of moves.
"""

from __future__ import annotations

from unified_planning.model import FNode

from hanoi_tamp.errors import PlannerNotApplicableError
from hanoi_tamp.planning.plan import GroundAction
from hanoi_tamp.planning.planners import Planner
from hanoi_tamp.planning.problem import PlanningProblem
from hanoi_tamp.planning.state import SymbolicState

_HINT = "use --planner pyperplan or fast-downward for other goals"


def _goal_atoms(problem: PlanningProblem) -> list[str]:
    """Goal atoms as ``(pred arg ...)`` strings; anything but a conjunction of atoms is refused."""
    atoms: list[str] = []
    pending: list[FNode] = list(problem.up_problem.goals)
    while pending:
        node = pending.pop()
        if node.is_and():
            pending.extend(node.args)
        elif node.is_fluent_exp():
            args = " ".join(str(a) for a in node.args)
            atoms.append(f"({node.fluent().name} {args})".replace(" )", ")"))
        else:
            raise PlannerNotApplicableError(
                f"recursion handles conjunctions of atoms only, goal has {node}; {_HINT}"
            )
    return atoms


class RecursionPlanner(Planner):
    """Moves the largest misplaced box after clearing the smaller ones onto a spare tower."""

    name = "recursion"
    has_optimal = True  # minimal move count with three towers; it is the same plan
    optimal_suffix = ""

    def _search(
        self, problem: PlanningProblem, optimal: bool, timeout: float | None
    ) -> list[GroundAction]:
        # Instant and deterministic: no time limit to apply.
        state = SymbolicState.from_problem(problem)
        goal_tower, robot_goal = self._hanoi_goal(problem, state)
        if state.holding is not None:
            raise PlannerNotApplicableError(
                f"recursion needs an empty hand, the robot holds {state.holding}; {_HINT}"
            )
        if not state.obeys_size_order():
            raise PlannerNotApplicableError(
                f"recursion needs every tower in size order, {problem.source} is not; {_HINT}"
            )
        if len(state.towers) < 3:
            raise PlannerNotApplicableError(
                f"recursion needs at least three towers, {problem.source} has {len(state.towers)}"
            )
        return _HanoiMoves(state).solve(goal_tower, robot_goal)

    @staticmethod
    def _hanoi_goal(problem: PlanningProblem, state: SymbolicState) -> tuple[str, str | None]:
        """The goal tower (and the robot's goal location, if any) of a Hanoi goal."""
        atoms = _goal_atoms(problem)
        floor = [a for a in atoms if a.startswith("(on-floor ")]
        if len(floor) != 1 or floor[0].split()[1] != state.boxes[-1]:
            raise PlannerNotApplicableError(
                f"{problem.source} is not a Hanoi goal (all boxes stacked in size order on "
                f"one tower, largest {state.boxes[-1]} on the floor); {_HINT}"
            )
        goal_tower = floor[0].rstrip(")").split()[2]
        robots = [a.rstrip(")").split()[1] for a in atoms if a.startswith("(robot-at ")]
        robot_goal = robots[0] if robots else None
        final_towers = {loc: [] for loc in state.towers}
        final_towers[goal_tower] = list(reversed(state.boxes))
        final = SymbolicState(
            state.boxes, final_towers, robot_goal or goal_tower, None, state.other_locations
        )
        reachable = set(final.facts())
        extra = [a for a in atoms if a not in reachable]
        if extra:
            raise PlannerNotApplicableError(
                f"{problem.source} is not a Hanoi goal: {' '.join(extra)} does not hold with "
                f"all boxes at {goal_tower}; {_HINT}"
            )
        return goal_tower, robot_goal


class _HanoiMoves:
    """Book-keeping of stacks and robot place while the recursion emits actions."""

    def __init__(self, state: SymbolicState):
        self.boxes = state.boxes
        self.stacks = {loc: list(stack) for loc, stack in state.towers.items()}
        self.robot_at = state.robot_at
        self.actions: list[GroundAction] = []

    def solve(self, goal_tower: str, robot_goal: str | None) -> list[GroundAction]:
        self._gather(len(self.boxes) - 1, goal_tower)
        if robot_goal is not None:
            self._walk(robot_goal)
        return self.actions

    def _tower_of(self, box: str) -> str:
        return next(loc for loc, stack in self.stacks.items() if box in stack)

    def _gather(self, k: int, target: str) -> None:
        """Stack the k+1 smallest boxes on ``target``."""
        if k < 0:
            return
        box = self.boxes[k]
        source = self._tower_of(box)
        if source == target:
            self._gather(k - 1, target)
            return
        spare = next(loc for loc in self.stacks if loc not in (source, target))
        self._gather(k - 1, spare)
        self._move(box, source, target)
        self._gather(k - 1, target)

    def _walk(self, to: str) -> None:
        if self.robot_at != to:
            self.actions.append(GroundAction("locomotion", (self.robot_at, to)))
            self.robot_at = to

    def _move(self, box: str, source: str, target: str) -> None:
        self._walk(source)
        stack = self.stacks[source]
        assert stack[-1] == box, "the recursion only lifts top boxes"
        stack.pop()
        if stack:
            self.actions.append(GroundAction("unstack", (box, stack[-1], source)))
        else:
            self.actions.append(GroundAction("pickup", (box, source)))
        self._walk(target)
        below = self.stacks[target]
        if below:
            self.actions.append(GroundAction("stack", (box, below[-1], target)))
        else:
            self.actions.append(GroundAction("putdown", (box, target)))
        below.append(box)
