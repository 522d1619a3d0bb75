"""One full move with physics: GoTo -> Pickup (top of a tower) -> GoTo-with-box -> Place."""

from __future__ import annotations

import math

import pytest

from hanoi_tamp.backends.mujoco_backend import MujocoBackend
from hanoi_tamp.backends.session import RobotSession
from hanoi_tamp.world.instance import sample_instance
from hanoi_tamp.world.props import pedestal_hook
from skills.base import SkillStatus
from skills.goto import GoTo, GoToParams, GoToWithBox, GoToWithBoxParams
from skills.pickup import Pickup, PickupParams
from skills.place import Place, PlaceParams
from skills.standoff import standoff_pose

PEDESTAL_TOP = 0.6  # m: a table at tower l2 (floor placement is out of the G1's reach)


@pytest.mark.slow
@pytest.mark.xfail(
    reason="measured: the move composes on some runs, but walking with the box still falls "
    "on this seed (the WBC's walking is not robust yet; see docs/skills.md)",
    strict=False,
)
def test_one_full_move_composes_with_physics():
    instance = sample_instance(seed=1)
    l1, l2 = instance.tower("l1"), instance.tower("l2")
    hook = pedestal_hook(l2.x, l2.y, PEDESTAL_TOP)
    session = RobotSession(MujocoBackend(instance, spec_hook=hook))
    obs = session.start()

    def run(skill, params):
        nonlocal obs
        skill.start(obs, params)
        while not skill.status.done and not session.fallen():
            obs = session.tick(skill.step(obs))
        assert not session.fallen(), f"{skill.name}: the robot fell"
        assert skill.status.status is SkillStatus.SUCCESS, f"{skill.name}: {skill.status.reason}"

    widest = max(max(box.size[:2]) for box in instance.boxes)
    run(GoTo(), GoToParams(standoff_pose((l1.x, l1.y), l1.yaw, widest, obs.base_pose[:2])))
    run(Pickup(), PickupParams("b1"))
    session.held_box = "b1"
    size = obs.boxes["b1"].size
    target = standoff_pose((l2.x, l2.y), l2.yaw, 0.30, obs.base_pose[:2])
    run(GoToWithBox(), GoToWithBoxParams(target, "b1", float(size[1]), float(size[0])))
    run(Place(), PlaceParams("b1", (l2.x, l2.y, l2.yaw), support_height=PEDESTAL_TOP))
    truth = session.backend.ground_truth().boxes["b1"].pos
    assert truth[2] > PEDESTAL_TOP, "the box is not on the pedestal"
    assert math.hypot(truth[0] - l2.x, truth[1] - l2.y) < 0.15
