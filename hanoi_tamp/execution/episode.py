"""One episode end to end: instance → world (physics or symbolic) → executor → result and trace.

:func:`run_episode` is what ``hanoi-tamp run`` calls and what a benchmark
harness calls per seed.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

from pydantic import BaseModel

from hanoi_tamp.errors import BadInputError, HanoiTampError
from hanoi_tamp.execution.disturbances import Disturbance
from hanoi_tamp.execution.executor import ExecutionConfig, Executor, Listener
from hanoi_tamp.execution.goal import EpisodeGoal
from hanoi_tamp.execution.grounding import physics_skills, physics_standoff, simple_standoff
from hanoi_tamp.execution.symbolic_world import Fault, SymbolicWorld, symbolic_skills
from hanoi_tamp.planning import SymbolicPlan
from hanoi_tamp.trace.schema import EpisodeResult, ErrorRecord, HeaderRecord
from hanoi_tamp.trace.writer import TraceWriter
from hanoi_tamp.world.contact_solver import DEFAULT_CONTACT_SOLVER, get_contact_solver
from hanoi_tamp.world.instance import HanoiInstance

WORLDS = ("mujoco", "symbolic")
_PACKAGES = ("hanoi-tamp", "mujoco", "numpy", "py-trees", "pydantic", "unified-planning")


def package_versions() -> dict[str, str]:
    versions = {"python": sys.version.split()[0]}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def header_for(
    instance: HanoiInstance,
    goal: EpisodeGoal,
    config: ExecutionConfig,
    world: str,
    command=None,
    contact_solver: str | None = None,
) -> HeaderRecord:
    locations = {t.name: (t.x, t.y, t.yaw) for t in instance.towers}
    locations["origin"] = tuple(instance.robot_start)
    return HeaderRecord(
        world=world,
        seed=instance.seed,
        robot=instance.robot,
        planner=config.planner,
        goal_source=goal.source,
        goal_pddl=goal.pddl,
        max_replans=config.max_replans,
        instance=instance.model_dump(mode="json"),
        locations=locations,
        package_versions=package_versions(),
        command=command,
        contact_solver=contact_solver if world == "mujoco" else None,
    )


def run_episode(
    instance: HanoiInstance,
    goal: EpisodeGoal,
    config: ExecutionConfig | None = None,
    world: str = "mujoco",
    plan_given: SymbolicPlan | None = None,
    trace: Path | str | None = None,
    video: Path | str | None = None,
    listeners: Iterable[Listener] = (),
    faults: list[Fault] | None = None,
    command: list[str] | None = None,
    disturbances: Iterable[Disturbance] = (),
    contact_solver: str = DEFAULT_CONTACT_SOLVER,
) -> EpisodeResult:
    """Run one episode; the trace (if asked for) is written line by line as it happens.

    ``disturbances`` (physics only; see :mod:`hanoi_tamp.execution.disturbances`)
    act on the world when their moment comes, for tests and benchmarks.  ``contact_solver``
    names the physics' way of keeping held boxes from creeping (``CONTACT_SOLVERS``)."""
    config = config or ExecutionConfig()
    if world not in WORLDS:
        raise BadInputError(f"unknown world {world!r}; valid: {', '.join(WORLDS)}")
    all_listeners = list(listeners)
    disturbances = list(disturbances)
    if disturbances and world != "mujoco":
        raise BadInputError("disturbances act on the physics world; use world='mujoco'")
    get_contact_solver(contact_solver)  # an unknown name fails here, before the trace
    writer = TraceWriter(trace) if trace is not None else None
    if writer is not None:
        all_listeners.insert(0, writer)

    def emit(record: BaseModel) -> None:
        for listener in all_listeners:
            listener(record)

    recorder = None
    try:
        emit(header_for(instance, goal, config, world, command, contact_solver))
        if world == "symbolic":
            sim = SymbolicWorld.from_instance(instance, faults)
            skills, standoff = symbolic_skills(sim), simple_standoff
        else:
            skills, standoff = physics_skills(), physics_standoff()
            from hanoi_tamp.backends.mujoco_backend import MujocoBackend
            from hanoi_tamp.backends.session import RobotSession
            from hanoi_tamp.execution.session_world import SessionWorld

            backend = MujocoBackend(instance, contact_solver=contact_solver)
            for disturbance in disturbances:
                disturbance.attach(backend, emit)
                all_listeners.append(disturbance)
            if video is not None:
                from hanoi_tamp.world.render import VideoRecorder

                recorder = VideoRecorder(backend.model, video)
            sim = SessionWorld(RobotSession(backend), recorder)
        executor = Executor(sim, goal, skills, config, standoff, all_listeners, plan_given)
        return executor.run()
    except HanoiTampError as error:
        emit(ErrorRecord(message=str(error), exit_code=error.exit_code))
        raise
    finally:
        if recorder is not None:
            recorder.close()
        if writer is not None:
            writer.close()
