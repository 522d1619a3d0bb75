"""One planner interface, planners chosen by name.

``pyperplan`` and ``fast-downward`` run through unified-planning's engine
factory, in a child process with a fixed hash seed so that a problem always
gets the same plan (:mod:`hanoi_tamp.planning.engine_process`); ``recursion``
is the classic Tower-of-Hanoi recursion.  Every plan is validated before it
is returned.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable
from dataclasses import dataclass

from hanoi_tamp.errors import (
    PlannerUnavailableError,
    UnknownPlannerError,
    UnsolvableError,
)
from hanoi_tamp.planning.engine_process import EngineProcessError, shared_engine_process
from hanoi_tamp.planning.plan import GroundAction, SymbolicPlan
from hanoi_tamp.planning.problem import PlanningProblem
from hanoi_tamp.planning.validation import validate_plan

DEFAULT_PLANNER = "pyperplan"


@dataclass
class PlanResult:
    """A validated plan and how it was found."""

    plan: SymbolicPlan
    planner: str
    optimal: bool
    seconds: float


class Planner(abc.ABC):
    """Turns a :class:`PlanningProblem` into a validated :class:`SymbolicPlan`.

    Subclasses implement :meth:`_search`; :meth:`solve` adds the time limit,
    the locomotion clean-up and validation shared by all of them.
    """

    name: str = "planner"
    #: whether an optimal variant exists (``--optimal``)
    has_optimal: bool = False
    #: appended to the planner's name on optimal plans
    optimal_suffix: str = "-opt"

    def solve(
        self, problem: PlanningProblem, optimal: bool = False, timeout: float | None = None
    ) -> PlanResult:
        """Plan, clean up and validate; raise UnsolvableError when there is no plan."""
        start = time.perf_counter()
        actions = self._search(problem, optimal, timeout)
        if actions is None:
            raise UnsolvableError(
                f"{self.name} found no plan for {problem.source} within {timeout:g} s",
                status="timeout",
            )
        seconds = time.perf_counter() - start
        label = self.name + self.optimal_suffix if optimal else self.name
        plan = SymbolicPlan(actions, planner=label).simplify()
        validate_plan(problem, plan, source=f"<plan from {label}>")
        return PlanResult(plan, label, optimal, seconds)

    @abc.abstractmethod
    def _search(
        self, problem: PlanningProblem, optimal: bool, timeout: float | None
    ) -> list[GroundAction] | None:
        """The raw action sequence; None when ``timeout`` seconds passed first.

        Raises UnsolvableError when there is no plan."""


class UnifiedPlanningPlanner(Planner):
    """A planner behind unified-planning's ``OneshotPlanner(name=...)`` factory."""

    has_optimal = True

    def __init__(
        self,
        name: str,
        engine: str,
        optimal_engine: str,
        install_hint: str,
        params: dict[str, str] | None = None,
    ):
        self.name = name
        self._engine = engine
        self._optimal_engine = optimal_engine
        self._install_hint = install_hint
        self._params = params or {}

    def _search(
        self, problem: PlanningProblem, optimal: bool, timeout: float | None
    ) -> list[GroundAction] | None:
        engine = self._optimal_engine if optimal else self._engine
        request = {
            "engine": engine,
            "params": {} if optimal else self._params,
            "domain": problem.domain_path.read_text(),
            "problem": _problem_text(problem),
        }
        try:
            reply = shared_engine_process().request(request, timeout)
        except EngineProcessError as error:
            raise PlannerUnavailableError(f"planner {self.name!r} crashed ({error})") from None
        if reply is None:
            return None
        if reply["status"] == "unavailable":
            raise PlannerUnavailableError(
                f"planner {self.name!r} is not available ({reply['message']}); {self._install_hint}"
            )
        if reply["status"] == "unsolvable":
            status = reply["plan_status"]
            raise UnsolvableError(
                f"{engine} found no plan for {problem.source} (status: {status})", status=status
            )
        if reply["status"] != "ok":
            raise PlannerUnavailableError(f"planner {self.name!r} failed: {reply['message']}")
        return [GroundAction(name, tuple(args)) for name, args in reply["actions"]]


def _problem_text(problem: PlanningProblem) -> str:
    """The problem's PDDL text; written from the parsed problem when it came from none."""
    if problem.problem_text is not None:
        return problem.problem_text
    from unified_planning.io import PDDLWriter

    return PDDLWriter(problem.up_problem).get_problem()


def _recursion_planner() -> Planner:
    from hanoi_tamp.planning.recursion import RecursionPlanner

    return RecursionPlanner()


# Satisficing search configurations chosen on Hanoi 3..8 (benchmarks/planning_bench.py):
# the engines' defaults (pyperplan wA*+hadd, Fast Downward lama-first) return 17 moves
# instead of 15 for four boxes; these return minimal-move plans and are faster.
_FACTORIES: dict[str, Callable[[], Planner]] = {
    "pyperplan": lambda: UnifiedPlanningPlanner(
        "pyperplan",
        "pyperplan",
        "pyperplan-opt",
        "install it with: pip install up-pyperplan",
        params={"search": "wastar", "heuristic": "landmark"},
    ),
    "fast-downward": lambda: UnifiedPlanningPlanner(
        "fast-downward",
        "fast-downward",
        "fast-downward-opt",
        "install it with: pip install 'hanoi-tamp[fast-downward]'",
        params={"fast_downward_search_config": "eager_greedy([ff()])"},
    ),
    "recursion": _recursion_planner,
}


def planner_names() -> list[str]:
    return list(_FACTORIES)


def get_planner(name: str) -> Planner:
    """The planner registered under ``name``; UnknownPlannerError lists the valid names."""
    try:
        return _FACTORIES[name]()
    except KeyError:
        raise UnknownPlannerError(
            f"unknown planner {name!r}; valid planners: {', '.join(_FACTORIES)}"
        ) from None


def plan(
    problem: PlanningProblem,
    planner: str = DEFAULT_PLANNER,
    optimal: bool = False,
    timeout: float | None = None,
) -> PlanResult:
    """Solve ``problem`` with the named planner (the library's one-call entry point)."""
    return get_planner(planner).solve(problem, optimal=optimal, timeout=timeout)
