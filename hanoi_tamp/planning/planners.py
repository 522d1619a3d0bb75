"""One planner interface, planners chosen by name.

``pyperplan`` and ``fast-downward`` run through unified-planning's engine
factory; ``recursion`` is the classic Tower-of-Hanoi recursion.  Every plan
is validated before it is returned.
"""

from __future__ import annotations

import abc
import multiprocessing
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

from unified_planning.engines import PlanGenerationResultStatus
from unified_planning.shortcuts import OneshotPlanner

from hanoi_tamp.errors import (
    PlannerUnavailableError,
    UnknownPlannerError,
    UnsolvableError,
)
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

    def solve(
        self, problem: PlanningProblem, optimal: bool = False, timeout: float | None = None
    ) -> PlanResult:
        """Plan, clean up and validate; raise UnsolvableError when there is no plan."""
        start = time.perf_counter()
        if timeout is None:
            actions = self._search(problem, optimal)
        else:
            actions = _run_with_timeout(lambda: self._search(problem, optimal), timeout)
            if actions is None:
                raise UnsolvableError(
                    f"{self.name} found no plan for {problem.source} within {timeout:g} s",
                    status="timeout",
                )
        seconds = time.perf_counter() - start
        label = f"{self.name}-opt" if optimal else self.name
        plan = SymbolicPlan(actions, planner=label).simplify()
        validate_plan(problem, plan, source=f"<plan from {label}>")
        return PlanResult(plan, label, optimal, seconds)

    @abc.abstractmethod
    def _search(self, problem: PlanningProblem, optimal: bool) -> list[GroundAction]:
        """Return the raw action sequence or raise UnsolvableError."""


def _run_with_timeout(
    search: Callable[[], list[GroundAction]], timeout: float
) -> list[GroundAction] | None:
    """Run ``search`` in a forked child so a planner without a time limit can be stopped."""
    context = multiprocessing.get_context("fork")
    parent_end, child_end = context.Pipe(duplex=False)

    def child() -> None:
        try:
            child_end.send(("ok", search()))
        except BaseException as error:  # re-raised in the parent
            child_end.send(("error", error))

    process = context.Process(target=child, daemon=True)
    process.start()
    try:
        if not parent_end.poll(timeout):
            return None
        kind, value = parent_end.recv()
    finally:
        if process.is_alive():
            process.kill()
        process.join()
    if kind == "error":
        raise value
    return value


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

    def _search(self, problem: PlanningProblem, optimal: bool) -> list[GroundAction]:
        engine = self._optimal_engine if optimal else self._engine
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                params = {} if optimal else self._params
                planner = OneshotPlanner(name=engine, params=params)
            except Exception as error:
                raise PlannerUnavailableError(
                    f"planner {self.name!r} is not available ({error}); {self._install_hint}"
                ) from None
            with planner:
                result = planner.solve(problem.up_problem)
        if (
            result.status
            not in (
                PlanGenerationResultStatus.SOLVED_SATISFICING,
                PlanGenerationResultStatus.SOLVED_OPTIMALLY,
            )
            or result.plan is None
        ):
            status = result.status.name.lower()
            raise UnsolvableError(
                f"{engine} found no plan for {problem.source} (status: {status})", status=status
            )
        return SymbolicPlan.from_up(result.plan).actions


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
