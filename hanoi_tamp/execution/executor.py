"""The executor: plan, run the plan's behaviour tree, and replan from perception when it fails.

Example::

    world = SymbolicWorld.from_instance(sample_instance(seed=0))
    goal = EpisodeGoal.from_problem(hanoi_problem(3))
    result = Executor(world, goal, symbolic_skills(world)).run()
    result.success, result.reason, result.moves_completed

Every decision is taken on what the world's perception reports; ground truth
reaches only the trace (state samples and monitor events).  A failed
precondition, grounding, skill, timeout, effect or goal check makes the
executor let the scene settle, perceive again, rebuild the problem from what it
sees with the same goal, replan with the chosen planner and run the new tree,
up to ``max_replans`` times.  A fall ends the episode at once.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import Status
from pydantic import BaseModel

from hanoi_tamp.errors import PlannerNotApplicableError, UnsolvableError
from hanoi_tamp.execution.goal import EpisodeGoal
from hanoi_tamp.execution.grounding import SkillCall, SkillSet, Standoff, simple_standoff
from hanoi_tamp.execution.spots import SpotMemory
from hanoi_tamp.execution.tree import Failure, _Node, build_tree, new_namespace
from hanoi_tamp.execution.world import World, WorldView
from hanoi_tamp.planning import DEFAULT_PLANNER, GroundAction, SymbolicPlan, plan, validate_plan
from hanoi_tamp.planning.plan import SET_DOWN_ACTIONS
from hanoi_tamp.planning.state import ROBOT_START
from hanoi_tamp.trace.schema import (
    ActionEndRecord,
    ActionStartRecord,
    BtStatusRecord,
    EpisodeResult,
    EventRecord,
    NoteRecord,
    PlanRecord,
    Replan,
    ReplanRecord,
    SkillEndRecord,
    SkillInvocation,
    SkillStartRecord,
    StateSnapshot,
    SummaryRecord,
)
from hanoi_tamp.world.symbolic import PerceptionError
from wbc.errors import DirectiveError

log = logging.getLogger(__name__)

Listener = Callable[[BaseModel], None]

DEFAULT_SKILL_TIMEOUTS = {"goto": 120.0, "goto_with_box": 150.0, "pickup": 60.0, "place": 60.0}
"""s of simulated time before a skill that has not finished counts as stalled."""


LOOK_AROUND = GroundAction("locomotion", ("here", "look"))
"""The executor's own turn to look for boxes: a GoTo that is no step of the plan."""


@dataclass
class ExecutionConfig:
    """Knobs of the executor (simulated seconds unless noted)."""

    planner: str = DEFAULT_PLANNER
    max_replans: int = 8
    """Replans per episode.  A 3-box Hanoi runs 28 skills, and a box set down a few cm
    off target or a grip that slipped each costs one (traced, Hanoi seed 1007: a budget
    of 3 ended the episode standing, after two off-target places and a slipped grip)."""
    condition_wait: float = 1.0
    """How long a precondition may take to be perceived before it counts as failed."""
    effect_wait: float = 2.0
    """How long an action's effects (or the goal) may take to be perceived."""
    perception_wait: float = 3.0
    """How long to wait for a complete percept (every box seen and placed)."""
    replan_settle: float = 0.5
    """Standing still before re-perceiving for a replan, so boxes come to rest."""
    look_down_time: float = 2.0
    """Looking down at the feet (a dropped box) before turning to look around."""
    skill_timeouts: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_SKILL_TIMEOUTS))
    max_sim_time: float = 1800.0
    sample_dt: float = 0.5
    """Period of the trace's state samples."""
    planner_timeout: float | None = None
    optimal_up_to_boxes: int = 4
    """Plans with the fewest actions for problems with at most this many boxes.

    A satisficing replan after a dropped box took 4 to 6 moves where 3 do, and
    every move is a pickup and a place the robot can fall in; pyperplan's
    optimal search takes 0.4 s for that problem and 1.6 s for 4-box Hanoi."""
    at_radius: float = 0.4
    """m; within this of the last GoTo target the robot counts as at that location."""


class EpisodeEnded(Exception):
    """Raised inside a tick to end the episode (a fall, the time limit, perception lost)."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclass
class RunningSkill:
    skill: Any
    call: SkillCall
    start: float
    timeout: float
    invocation: int


def snapshot(view: WorldView | None) -> StateSnapshot | None:
    if view is None:
        return None
    state = view.state
    return StateSnapshot(
        towers={k: list(v) for k, v in state.towers.items()},
        holding=state.holding,
        robot_at=state.robot_at,
    )


def _jsonable(params: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in params.items()}


class ExecutionContext:
    """What the tree's nodes share: the world, the skills, the latest view, the bookkeeping."""

    def __init__(
        self,
        world: World,
        goal: EpisodeGoal,
        skills: SkillSet,
        config: ExecutionConfig,
        standoff: Standoff,
        emit: Listener,
    ):
        self.world, self.goal, self.skills = world, goal, skills
        self.config, self.standoff, self.emit = config, standoff, emit
        self.obs: Any = None
        self.view: WorldView | None = None
        self.last_skill: Any = None
        self.running: RunningSkill | None = None
        self.invocations: list[SkillInvocation] = []
        self.moves_completed = 0
        self.actions_completed = 0
        self.plan: SymbolicPlan = SymbolicPlan([])
        self._at: tuple[str, tuple[float, float, float]] | None = None
        self._next_sample = 0.0
        self._events_seen = 0
        self.events: list = []
        self.spots = SpotMemory()

    # --- time -------------------------------------------------------------
    def tick(self, directive: Any) -> None:
        self.obs = self.world.tick(directive)
        self.after_tick()

    def step_skill(self, skill: Any) -> None:
        """One skill period of ``skill``; a directive the controller refuses fails the skill."""
        try:
            self.tick(skill.step(self.obs))
        except DirectiveError as error:
            # The controller checks a directive before it acts on it, so nothing has moved:
            # the skill fails with the reason and its holding directive goes instead.
            skill.fail(f"the controller refused its directive: {error}")
            self.tick(skill.step(self.obs))

    def idle(self) -> None:
        """One skill period standing still (holding a box if the last skill holds one)."""
        skill = self.last_skill
        self.tick(skill.step(self.obs) if skill is not None else self.world.idle_directive())

    def after_tick(self) -> None:
        now = self.world.time
        if now + 1e-9 >= self._next_sample:
            self.sample()
            self._next_sample = now + self.config.sample_dt
        if self.world.fallen():
            self.sample()
            raise EpisodeEnded("the robot fell")
        if now > self.config.max_sim_time:
            raise EpisodeEnded(f"simulated time limit of {self.config.max_sim_time:g} s reached")

    def sample(self) -> None:
        self.emit(self.world.state_sample())
        events = self.world.events()
        for event in events[self._events_seen :]:
            self.events.append(event)
            self.emit(EventRecord(time=event.time, kind=event.kind, detail=event.detail))
        self._events_seen = len(events)

    # --- perception -------------------------------------------------------
    def try_perceive(self) -> tuple[WorldView | None, str | None]:
        """The current view, or None and why perception is not usable now."""
        try:
            view = self.world.perceive()
        except PerceptionError as error:
            return None, f"perception: {error}"
        self.spots.apply(view)
        view.state = self.goal.complete(view.state)
        # The robot is at a place only while it stands near where a walk there ended;
        # perception's nearest tower within 1.2 m is not enough to pick or place (traced:
        # a GoTo stopped 48 cm short, the replans had the robot at the tower, and eight
        # Pickups failed there without a step).
        view.state.robot_at = ROBOT_START
        if self._at is not None:
            loc, target = self._at
            x, y, _ = view.robot_pose
            near = math.hypot(x - target[0], y - target[1]) <= self.config.at_radius
            if near and loc in view.state.locations:
                view.state.robot_at = loc
        self.view = view
        return view, None

    def wait_for_view(self, look_around: bool = True) -> WorldView:
        """A complete view: wait for one, then (if the world offers) turn to look for boxes."""
        since = self.world.time
        while True:
            view, problem = self.try_perceive()
            if view is not None:
                return view
            if self.world.time - since >= self.config.perception_wait:
                if look_around:
                    view = self.look_around()
                    if view is not None:
                        return view
                    # Say what is still missing after looking, not what was before it
                    _, problem = self.try_perceive()
                raise EpisodeEnded(problem)
            self.idle()

    def look_around(self) -> WorldView | None:
        """Turn in place towards each place the world suggests until the view is complete."""
        look_down = getattr(self.world, "look_down_directive", None)
        if look_down is not None:
            # A dropped box usually lies at the feet, below the camera's view.
            for _ in range(int(round(self.config.look_down_time / 0.02))):
                self.tick(look_down())
            view, _ = self.try_perceive()
            if view is not None:
                return view
        targets = getattr(self.world, "look_targets", None)
        if targets is None or "goto" not in self.skills:
            return None
        for target in targets():
            action = LOOK_AROUND
            running = self.start_skill(SkillCall("goto", {"target": target}, action))
            while not running.skill.status.done:
                if self.world.time - running.start >= running.timeout:
                    self.end_skill(running, "timeout", "looking around")
                    return None
                self.step_skill(running.skill)
            outcome = running.skill.status
            self.end_skill(running, outcome.status.value, outcome.reason)
            for _ in range(int(round(self.config.replan_settle / 0.02))):
                self.idle()
            view, _ = self.try_perceive()
            if view is not None:
                return view
        return None

    # --- skills -----------------------------------------------------------
    def start_skill(self, call: SkillCall) -> RunningSkill:
        spec = self.skills[call.kind]
        skill = spec.make()
        skill.start(self.obs, spec.params(**call.params))
        self.last_skill = skill
        if call.action.name == "locomotion":
            self._at = None
        invocation = len(self.invocations) + 1
        timeout = self.config.skill_timeouts.get(call.kind, max(DEFAULT_SKILL_TIMEOUTS.values()))
        self.running = RunningSkill(skill, call, self.world.time, timeout, invocation)
        self.emit(
            SkillStartRecord(
                time=self.world.time,
                invocation=invocation,
                kind=call.kind,
                action=str(call.action),
                params=_jsonable(call.params),
            )
        )
        return self.running

    def end_skill(self, running: RunningSkill, outcome: str, reason: str = "") -> None:
        now = self.world.time
        call = running.call
        if outcome == "success":
            if call.grasps:
                self.world.held_box = call.grasps
            if call.releases:
                self.world.held_box = None
            if call.action.name == "locomotion":
                self._at = (call.action.args[1], tuple(call.params["target"]))
        elif call.releases and getattr(running.skill, "released", False):
            # A Place that let go and then failed (its check found the box off target):
            # the hands are empty, whatever the check said (traced: the replan still
            # believed the box held and two more Places failed at once on empty hands).
            self.world.held_box = None
        elif outcome == "timeout":
            self.last_skill = None  # a stalled skill must not keep acting while the robot waits
        if outcome != "success" and (call.grasps or call.releases):
            # Walk up again before the next try: a Pickup that failed from where it stood
            # (out of the hands' range, box not in view) fails the same way there again.
            self._at = None
        self.invocations.append(
            SkillInvocation(
                kind=call.kind,
                action=str(call.action),
                params=_jsonable(call.params),
                outcome=outcome,
                reason=reason,
                start=running.start,
                end=now,
            )
        )
        self.emit(
            SkillEndRecord(
                time=now,
                invocation=running.invocation,
                kind=call.kind,
                action=str(call.action),
                outcome=outcome,
                reason=reason,
                start=running.start,
                duration=now - running.start,
            )
        )
        self.running = None

    # --- actions ----------------------------------------------------------
    def moves_left(self, index: int) -> int:
        return sum(a.name in SET_DOWN_ACTIONS for a in self.plan.actions[index - 1 :])

    def action_started(self, plan_number: int, index: int, action: GroundAction) -> None:
        total = self.moves_completed + self.moves_left(index)
        self.emit(
            ActionStartRecord(
                time=self.world.time,
                plan=plan_number,
                index=index,
                total=len(self.plan),
                action=str(action),
                move=min(self.moves_completed + 1, max(total, 1)),
                moves_total=total,
            )
        )

    def action_succeeded(self, plan_number, index, action: GroundAction, view) -> None:
        self.actions_completed += 1
        if action.name in SET_DOWN_ACTIONS:
            self.moves_completed += 1
        self.emit(
            ActionEndRecord(
                time=self.world.time,
                plan=plan_number,
                index=index,
                action=str(action),
                outcome="success",
                state=snapshot(view),
            )
        )


class Executor:
    """Runs one episode towards ``goal`` in ``world`` with ``skills``; :meth:`run` gives the result.

    ``plan_given`` is executed as given (after checking it against the perceived
    state) instead of planning first; replans still use ``config.planner``.
    ``listeners`` receive every trace record as it happens (a
    :class:`~hanoi_tamp.trace.TraceWriter`, a progress display).
    """

    def __init__(
        self,
        world: World,
        goal: EpisodeGoal,
        skills: SkillSet,
        config: ExecutionConfig | None = None,
        standoff: Standoff = simple_standoff,
        listeners: Iterable[Listener] = (),
        plan_given: SymbolicPlan | None = None,
    ):
        self.config = config or ExecutionConfig()
        self.listeners = list(listeners)
        self.plan_given = plan_given
        self.ctx = ExecutionContext(world, goal, skills, self.config, standoff, self.emit)
        self.namespace = new_namespace()
        self.replans: list[Replan] = []
        self.plans = 0
        self.root: py_trees.behaviour.Behaviour | None = None
        self._status: dict[Any, Status] = {}

    @property
    def world(self) -> World:
        return self.ctx.world

    @property
    def goal(self) -> EpisodeGoal:
        return self.ctx.goal

    def emit(self, record: BaseModel) -> None:
        for listener in self.listeners:
            listener(record)

    # --- the episode --------------------------------------------------------
    def run(self) -> EpisodeResult:
        wall_start = time.perf_counter()
        ctx = self.ctx
        ctx.obs = self.world.start()
        try:
            view = ctx.wait_for_view()
            self.goal.check_against(view.state)
            self._note_init_difference(view)
            self._install(self._first_plan(view))
            result = self._loop()
        except EpisodeEnded as end:
            if ctx.running is not None:
                # Where in the skill it ended (a fall in a Pickup's approach or in its lift).
                phase = getattr(ctx.running.skill, "phase_label", "")
                reason = f"{end.reason} in phase {phase}" if phase else end.reason
                ctx.end_skill(ctx.running, "aborted", reason)
            result = self._result(False, end.reason)
        finally:
            if ctx.running is not None:
                ctx.end_skill(ctx.running, "aborted", "episode ended")
            self._discard_tree(clear=True)
        result.wall_time = time.perf_counter() - wall_start
        self.emit(SummaryRecord(time=self.world.time, result=result))
        return result

    def _loop(self) -> EpisodeResult:
        while True:
            self.root.tick_once()
            self._emit_status_changes()
            status = self.root.status
            if status == Status.RUNNING:
                continue
            if status == Status.SUCCESS:
                return self._result(True, "goal reached")
            failure = self._failure()
            if failure.index is not None:
                self.emit(
                    ActionEndRecord(
                        time=self.world.time,
                        plan=self.plans - 1,
                        index=failure.index,
                        action=str(failure.action),
                        outcome="failure",
                        stage=failure.stage,
                        reason=failure.reason,
                        state=snapshot(self.ctx.view),
                    )
                )
            if len(self.replans) >= self.config.max_replans:
                return self._result(
                    False,
                    f"replan budget exhausted ({self.config.max_replans} replans); "
                    f"last failure: {failure.stage}: {failure.reason}",
                )
            self._replan(failure)

    def _failure(self) -> Failure:
        client = py_trees.blackboard.Client(name="executor", namespace=self.namespace)
        client.register_key(key="failure", access=py_trees.common.Access.READ)
        try:
            return client.failure
        except KeyError:
            return Failure("tree", "the behaviour tree failed without a recorded cause")
        finally:
            client.unregister(clear=False)

    def _first_plan(self, view: WorldView) -> SymbolicPlan:
        if self.plan_given is None:
            return self._plan(view, "initial")
        problem = self.goal.problem_for(view.state, name="perceived-start")
        source = self.plan_given.metadata.get("source", "<given plan>")
        validate_plan(problem, self.plan_given, source=f"{source} (against the perceived state)")
        self._record_plan(self.plan_given, "given", self.plan_given.planner or "given", 0.0)
        return self.plan_given

    def _plan(self, view: WorldView, reason: str) -> SymbolicPlan:
        if self.goal.holds(view.state):
            found = SymbolicPlan([], planner="none")
            self._record_plan(found, reason, "none (goal already holds)", 0.0)
            return found
        problem = self.goal.problem_for(view.state)
        planner = self.config.planner
        optimal = len(view.state.boxes) <= self.config.optimal_up_to_boxes
        timeout = self.config.planner_timeout
        try:
            result = plan(problem, planner=planner, optimal=optimal, timeout=timeout)
        except PlannerNotApplicableError as error:
            if reason == "initial" or planner == DEFAULT_PLANNER:
                raise
            self.emit(
                NoteRecord(
                    time=self.world.time,
                    message=f"{planner} does not apply ({error}); using {DEFAULT_PLANNER}",
                )
            )
            result = plan(problem, planner=DEFAULT_PLANNER, optimal=optimal, timeout=timeout)
        self._record_plan(result.plan, reason, result.planner, result.seconds)
        return result.plan

    def _record_plan(self, found: SymbolicPlan, reason: str, planner: str, seconds: float) -> None:
        self.emit(
            PlanRecord(
                time=self.world.time,
                number=self.plans,
                reason=reason,
                planner=planner,
                actions=found.to_json_dict()["plan"],
                moves=found.moves,
                seconds=seconds,
            )
        )
        self.plans += 1

    def _replan(self, failure: Failure) -> None:
        ctx = self.ctx
        self.replans.append(
            Replan(
                time=self.world.time,
                cause=failure.stage,
                action=str(failure.action) if failure.action else None,
                detail=failure.reason,
            )
        )
        self.emit(
            ReplanRecord(
                time=self.world.time,
                number=len(self.replans),
                cause=failure.stage,
                action=str(failure.action) if failure.action else None,
                detail=failure.reason,
            )
        )
        log.info("replan %d after %s: %s", len(self.replans), failure.stage, failure.reason)
        settle_until = self.world.time + self.config.replan_settle
        while self.world.time < settle_until - 1e-9:
            ctx.idle()
        view = ctx.wait_for_view()
        try:
            new_plan = self._plan(view, "replan")
        except UnsolvableError as error:
            raise EpisodeEnded(f"no plan from the perceived state: {error}") from None
        self._install(new_plan)

    def _install(self, new_plan: SymbolicPlan) -> None:
        self._discard_tree()
        self.ctx.plan = new_plan
        self.root = build_tree(new_plan, self.ctx, self.namespace, plan_number=self.plans - 1)
        self._status = {}
        self._position = {child.id: i for i, child in enumerate(self.root.children)}
        self._cursor = 0

    def _discard_tree(self, clear: bool = False) -> None:
        if self.root is None:
            return
        for node in self.root.iterate():
            if isinstance(node, _Node):
                node.bb.unregister(clear=clear)
        self.root = None

    def _emit_status_changes(self) -> None:
        """Record the nodes whose status changed on this tick.

        Only the root and the subtrees from the last one ticked up to the current
        one can have changed (the root is a sequence with memory).
        """
        root = self.root
        children = root.children
        current = root.current_child
        last = self._position.get(current.id, len(children) - 1) if current else len(children) - 1
        nodes = [root]
        for subtree in children[self._cursor : last + 1]:
            nodes.append(subtree)
            nodes.extend(subtree.children)
        self._cursor = last
        now = self.world.time
        for node in nodes:
            before = self._status.get(node.id, Status.INVALID)
            if node.status != before:
                name = node.name if node.parent is None else f"{node.parent.name} / {node.name}"
                self.emit(
                    BtStatusRecord(
                        time=now, node=name, status=node.status.value, previous=before.value
                    )
                )
                self._status[node.id] = node.status

    def _note_init_difference(self, view: WorldView) -> None:
        init = self.goal.init_state
        if init is None:
            return
        seen = {k: v for k, v in view.state.towers.items() if v}
        declared = {k: v for k, v in init.towers.items() if v}
        if seen != declared:
            self.emit(
                NoteRecord(
                    time=self.world.time,
                    message=f"{self.goal.source}: the problem's :init differs from the perceived "
                    "scene; planning from what is perceived",
                )
            )

    def _result(self, success: bool, reason: str) -> EpisodeResult:
        ctx = self.ctx
        ctx.sample()
        view, _ = ctx.try_perceive()
        return EpisodeResult(
            success=success,
            reason=reason,
            moves_completed=ctx.moves_completed,
            actions_completed=ctx.actions_completed,
            skills=list(ctx.invocations),
            replans=list(self.replans),
            plans=self.plans,
            sim_time=self.world.time,
            final_state=snapshot(view or ctx.view),
            events=list(ctx.events),
        )
