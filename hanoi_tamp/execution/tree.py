"""The plan as a py_trees behaviour tree: one subtree per ground action, then the goal check.

::

    plan (sequence, memory)
    ├── 1 (locomotion origin l1)         (sequence, memory)
    │   ├── preconditions                 perceive; the action's preconditions hold?
    │   ├── ground                        perceived poses and sizes → skill parameters
    │   ├── run goto                      start the skill, one step per tick (RUNNING)
    │   └── effects                       perceive; is the expected state seen?
    ├── 2 (unstack b1 b2 l1) ...
    └── goal                              perceive; does the goal hold?

Each tick of the tree advances the world by at most one skill period (20 ms).
A condition node that does not hold yet keeps the robot still (the last skill's
holding directive) and looks again each tick, up to its wait; the skill node
fails a skill that runs past its timeout.  A failing node writes its cause to
the blackboard key ``failure`` and the whole tree fails, for the executor to
replan.  Nodes read and write declared blackboard keys only: ``before`` (the
perceived state before the action), ``call`` (the grounded skill call) and
``failure``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import py_trees
from py_trees.common import Access, Status

from hanoi_tamp.execution.checks import apply_action, effect_failure, precondition_failure
from hanoi_tamp.execution.errors import GroundingError
from hanoi_tamp.execution.grounding import ground
from hanoi_tamp.planning import GroundAction, SymbolicPlan

if TYPE_CHECKING:
    from hanoi_tamp.execution.executor import ExecutionContext

_namespaces = itertools.count()


@dataclass(frozen=True)
class Failure:
    """Why the tree failed: the stage, the action (1-based index in its plan) and a reason."""

    stage: str
    reason: str
    index: int | None = None
    action: GroundAction | None = None


def new_namespace() -> str:
    """A blackboard namespace of its own for each executor (storage is process-wide)."""
    return f"episode{next(_namespaces)}"


class _Node(py_trees.behaviour.Behaviour):
    """A behaviour with the executor's context and blackboard keys declared up front."""

    keys: tuple[tuple[str, Access], ...] = ()

    def __init__(self, name: str, ctx: ExecutionContext | None, namespace: str):
        super().__init__(name)
        self.ctx = ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=namespace)
        for key, access in self.keys:
            self.bb.register_key(key=key, access=access)

    def fail(self, stage: str, reason: str, index=None, action=None) -> Status:
        self.bb.failure = Failure(stage, reason, index, action)
        self.feedback_message = reason
        return Status.FAILURE


class _AwaitCondition(_Node):
    """Perceive each tick until ``problem(view)`` is None, keeping still, up to ``wait`` s."""

    stage = "condition"

    def initialise(self) -> None:
        self._since = self.ctx.world.time

    def problem(self, view) -> str | None:  # pragma: no cover - overridden
        raise NotImplementedError

    def on_success(self, view) -> None:
        pass

    def update(self) -> Status:
        view, perception_problem = self.ctx.try_perceive()
        reason = perception_problem if view is None else self.problem(view)
        if reason is None:
            self.on_success(view)
            return Status.SUCCESS
        if self.ctx.world.time - self._since >= self.wait():
            stage = "perception" if view is None else self.stage
            return self.fail(stage, reason, *self.failing())
        self.feedback_message = f"waiting: {reason}"
        self.ctx.idle()
        return Status.RUNNING

    def wait(self) -> float:
        return self.ctx.config.condition_wait

    def failing(self) -> tuple:
        return (None, None)


class CheckPreconditions(_AwaitCondition):
    stage = "precondition"
    keys = (("before", Access.WRITE), ("failure", Access.WRITE))

    def __init__(self, ctx, namespace, index: int, action: GroundAction, plan_number: int):
        super().__init__("preconditions", ctx, namespace)
        self.index, self.action, self.plan_number = index, action, plan_number

    def initialise(self) -> None:
        super().initialise()
        self.ctx.action_started(self.plan_number, self.index, self.action)

    def problem(self, view) -> str | None:
        return precondition_failure(self.action, view.state, self.ctx.goal.smaller or None)

    def on_success(self, view) -> None:
        self.bb.before = view.state

    def failing(self) -> tuple:
        return (self.index, self.action)


class Ground(_Node):
    keys = (("call", Access.WRITE), ("failure", Access.WRITE))

    def __init__(self, ctx, namespace, index: int, action: GroundAction, rest: list[GroundAction]):
        super().__init__("ground", ctx, namespace)
        self.index, self.action, self.rest = index, action, rest

    def update(self) -> Status:
        try:
            call = ground(self.action, self.ctx.view, self.rest, self.ctx.standoff)
        except GroundingError as error:
            return self.fail("grounding", str(error), self.index, self.action)
        if call.kind not in self.ctx.skills:
            return self.fail("grounding", f"no {call.kind} skill in the skill set", self.index)
        self.bb.call = call
        self.feedback_message = f"{call.kind} {call.params}"
        return Status.SUCCESS


class RunSkill(_Node):
    keys = (("call", Access.READ), ("failure", Access.WRITE))

    def __init__(self, ctx, namespace, index: int, action: GroundAction, kind: str):
        super().__init__(f"run {kind}", ctx, namespace)
        self.index, self.action = index, action

    def initialise(self) -> None:
        self._running = None

    def update(self) -> Status:
        ctx = self.ctx
        if self._running is None:
            self._running = ctx.start_skill(self.bb.call)
        running = self._running
        if not running.skill.status.done:
            if ctx.world.time - running.start >= running.timeout:
                ctx.end_skill(running, "timeout", f"no result after {running.timeout:g} s")
                reason = f"{running.call.kind} timed out after {running.timeout:g} s"
                return self.fail("timeout", reason, self.index, self.action)
            ctx.step_skill(running.skill)
        outcome = running.skill.status
        if not outcome.done:
            return Status.RUNNING
        if outcome.status.value == "success":
            ctx.end_skill(running, "success", outcome.reason)
            return Status.SUCCESS
        ctx.end_skill(running, "failure", outcome.reason)
        reason = f"{running.call.kind} failed: {outcome.reason or 'no reason given'}"
        return self.fail("skill", reason, self.index, self.action)


class VerifyEffects(_AwaitCondition):
    stage = "effect"
    keys = (("before", Access.READ), ("failure", Access.WRITE))

    def __init__(self, ctx, namespace, index: int, action: GroundAction, plan_number: int):
        super().__init__("effects", ctx, namespace)
        self.index, self.action, self.plan_number = index, action, plan_number

    def initialise(self) -> None:
        super().initialise()
        self._expected = apply_action(self.action, self.bb.before)

    def problem(self, view) -> str | None:
        return effect_failure(self._expected, view.state, self.action)

    def on_success(self, view) -> None:
        self.ctx.action_succeeded(self.plan_number, self.index, self.action, view)

    def wait(self) -> float:
        return self.ctx.config.effect_wait

    def failing(self) -> tuple:
        return (self.index, self.action)


class VerifyGoal(_AwaitCondition):
    stage = "goal"
    keys = (("failure", Access.WRITE),)

    def __init__(self, ctx, namespace):
        super().__init__("goal", ctx, namespace)

    def problem(self, view) -> str | None:
        if self.ctx.goal.holds(view.state):
            return None
        return f"goal {self.ctx.goal.pddl} does not hold in the perceived state"

    def wait(self) -> float:
        return self.ctx.config.effect_wait


def skill_kind_of(action: GroundAction) -> str:
    """The skill an action grounds to, for naming nodes before anything is perceived."""
    return {
        "locomotion": "goto",
        "pickup": "pickup",
        "unstack": "pickup",
        "putdown": "place",
        "stack": "place",
    }.get(action.name, action.name)


def build_tree(
    plan: SymbolicPlan,
    ctx: ExecutionContext | None = None,
    namespace: str | None = None,
    plan_number: int = 0,
) -> py_trees.behaviour.Behaviour:
    """The behaviour tree that runs ``plan`` and then checks the goal.

    ``ctx`` may be None to build a tree only for display (``hanoi-tamp bt show``).
    """
    namespace = namespace or new_namespace()
    root = py_trees.composites.Sequence("plan", memory=True)
    for index, action in enumerate(plan.actions, start=1):
        rest = plan.actions[index:]
        subtree = py_trees.composites.Sequence(f"{index} {action}", memory=True)
        subtree.add_children(
            [
                CheckPreconditions(ctx, namespace, index, action, plan_number),
                Ground(ctx, namespace, index, action, rest),
                RunSkill(ctx, namespace, index, action, skill_kind_of(action)),
                VerifyEffects(ctx, namespace, index, action, plan_number),
            ]
        )
        root.add_child(subtree)
    root.add_child(VerifyGoal(ctx, namespace))
    return root


def tree_text(root: py_trees.behaviour.Behaviour, status: bool = False) -> str:
    """The tree as indented text (unicode box drawing)."""
    return py_trees.display.unicode_tree(root, show_status=status)


def tree_dot(root: py_trees.behaviour.Behaviour) -> str:
    """The tree in Graphviz's dot language (needs no Graphviz programs)."""
    return py_trees.display.dot_tree(root).to_string()
