"""Plan validation with unified-planning's sequential plan validator."""

from __future__ import annotations

import warnings

from unified_planning.engines import ValidationResultStatus
from unified_planning.shortcuts import PlanValidator

from hanoi_tamp.errors import InvalidPlanError
from hanoi_tamp.planning.plan import SymbolicPlan
from hanoi_tamp.planning.problem import PlanningProblem

VALIDATOR_NAME = "sequential_plan_validator"


def validate_plan(problem: PlanningProblem, plan: SymbolicPlan, source: str = "<plan>") -> None:
    """Raise :class:`InvalidPlanError` unless ``plan`` reaches the goal of ``problem``.

    Malformed plans (unknown actions or objects) raise PlanFileError first.
    """
    up_plan = plan.to_up(problem, source)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with PlanValidator(name=VALIDATOR_NAME) as validator:
            result = validator.validate(problem.up_problem, up_plan)
    if result.status == ValidationResultStatus.VALID:
        return
    if result.inapplicable_action is not None:
        step = next(
            (i for i, a in enumerate(up_plan.actions, 1) if a is result.inapplicable_action), None
        )
        where = f"step {step} " if step else ""
        raise InvalidPlanError(
            f"{source}: {where}{result.inapplicable_action} is not applicable "
            f"(its preconditions do not hold there) in problem {problem.source}"
        )
    reason = result.reason.name.lower().replace("_", " ") if result.reason else "invalid"
    raise InvalidPlanError(f"{source}: plan does not validate for {problem.source}: {reason}")
