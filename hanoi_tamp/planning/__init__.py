"""The symbolic layer: PDDL problems, symbolic states and goals, planners, plans, validation."""

from hanoi_tamp.planning.domain_files import default_domain_path, example_problems
from hanoi_tamp.planning.plan import GroundAction, SymbolicPlan
from hanoi_tamp.planning.planners import (
    DEFAULT_PLANNER,
    Planner,
    PlanResult,
    get_planner,
    plan,
    planner_names,
)
from hanoi_tamp.planning.problem import PlanningProblem, load_problem, parse_problem_text
from hanoi_tamp.planning.state import (
    GoalSpec,
    SymbolicState,
    hanoi_problem,
    load_goal,
    load_state,
)
from hanoi_tamp.planning.validation import validate_plan

__all__ = [
    "DEFAULT_PLANNER",
    "GoalSpec",
    "GroundAction",
    "Planner",
    "PlanResult",
    "PlanningProblem",
    "SymbolicPlan",
    "SymbolicState",
    "default_domain_path",
    "example_problems",
    "get_planner",
    "hanoi_problem",
    "load_goal",
    "load_problem",
    "load_state",
    "parse_problem_text",
    "plan",
    "planner_names",
    "validate_plan",
]
