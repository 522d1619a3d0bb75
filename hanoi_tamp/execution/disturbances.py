"""Deliberate disturbances for tests and benchmarks: a knocked box, a blind camera, a push.

A disturbance listens to an episode's trace records and, once its moment has
come (the n-th start of a skill kind, plus a delay), acts on the backend once
and writes a note into the trace.  These are the only writes to the world
after reset besides the robot's own joint targets, and they stand for what
the world does to a robot (`hanoi_tamp.backends.mujoco_backend` applies them
as impulses over a few milliseconds, the camera drop-out in perception).  The
executor and the skills are not told; they see the consequences only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from hanoi_tamp.trace.schema import NoteRecord
from hanoi_tamp.world.perception import yaw_of_quat

if TYPE_CHECKING:
    from hanoi_tamp.backends.mujoco_backend import MujocoBackend

# m/s given to a knocked box: it slides about 0.5 m on the floor at friction 0.6
KNOCK_SPEED = 2.5


class Disturbance:
    """Acts once, ``delay`` s after the ``occurrence``-th start of a ``skill`` (a kind)."""

    def __init__(self, skill: str, occurrence: int, delay: float = 0.0):
        if occurrence < 1 or delay < 0:
            raise ValueError("a disturbance needs occurrence >= 1 and delay >= 0")
        self.skill, self.occurrence, self.delay = skill, occurrence, delay
        self.backend: MujocoBackend | None = None
        self._emit: Callable | None = None
        self._starts = 0
        self._due: float | None = None
        self.applied_at: float | None = None
        self.detail = ""

    def attach(self, backend: MujocoBackend, emit: Callable) -> None:
        """Called by the episode runner once the backend exists."""
        self.backend, self._emit = backend, emit

    def __call__(self, record) -> None:
        if self.applied_at is not None or self.backend is None:
            return
        if record.type == "skill_start" and record.kind == self.skill:
            self._starts += 1
            if self._starts == self.occurrence:
                self._due = record.time + self.delay
        if self._due is not None and record.time >= self._due - 1e-9:
            self.detail = self.apply(self.backend)
            self.applied_at = self.backend.time
            assert self._emit is not None
            self._emit(NoteRecord(time=self.applied_at, message=f"disturbance: {self.detail}"))

    def apply(self, backend: MujocoBackend) -> str:
        """Act on the world; a one-line description for the trace."""
        raise NotImplementedError

    def describe(self) -> dict:
        return {
            "kind": type(self).__name__,
            "skill": self.skill,
            "occurrence": self.occurrence,
            "delay": self.delay,
            "applied_at": self.applied_at,
            "detail": self.detail,
        }


class KnockBox(Disturbance):
    """Knock ``box`` off whatever it stands on, outward from the middle of the towers."""

    def __init__(self, box: str, skill: str, occurrence: int, delay: float = 0.0):
        super().__init__(skill, occurrence, delay)
        self.box = box

    def apply(self, backend: MujocoBackend) -> str:
        towers = np.array([[t.x, t.y] for t in backend.instance.towers])
        body = backend.index.box_bodies[self.box]
        where = backend.data.xpos[body][:2]
        outward = where - towers.mean(axis=0)
        outward /= max(float(np.linalg.norm(outward)), 1e-9)
        impulse = KNOCK_SPEED * float(backend.model.body_mass[body])
        backend.nudge_box(self.box, np.array([*(impulse * outward), 0.0]))
        return f"knocked {self.box} outward with {impulse:.1f} N·s"


class BlindCamera(Disturbance):
    """Every tag detection is missed for ``duration`` s (a camera drop-out)."""

    def __init__(self, duration: float, skill: str, occurrence: int, delay: float = 0.0):
        super().__init__(skill, occurrence, delay)
        self.duration = duration

    def apply(self, backend: MujocoBackend) -> str:
        backend.perception.blind(backend.time + self.duration)
        return f"camera blind for {self.duration:g} s"


class PushPelvis(Disturbance):
    """Push the pelvis with ``impulse`` N·s, ``angle`` rad from the robot's heading."""

    def __init__(
        self, impulse: float, angle: float, skill: str, occurrence: int, delay: float = 0.0
    ):
        super().__init__(skill, occurrence, delay)
        self.impulse, self.angle = impulse, angle

    def apply(self, backend: MujocoBackend) -> str:
        direction = yaw_of_quat(backend.data.xquat[backend.index.base_body]) + self.angle
        push = self.impulse * np.array([math.cos(direction), math.sin(direction), 0.0])
        backend.push(push)
        return f"pushed the pelvis {self.impulse:g} N·s at {math.degrees(self.angle):.0f}°"
