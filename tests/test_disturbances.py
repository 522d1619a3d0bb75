"""Deliberate disturbances: when they act, that they act once, and what they need."""

from types import SimpleNamespace

import pytest

from hanoi_tamp.errors import BadInputError
from hanoi_tamp.execution import EpisodeGoal, run_episode
from hanoi_tamp.execution.disturbances import BlindCamera, Disturbance
from hanoi_tamp.planning import hanoi_problem
from hanoi_tamp.world.instance import sample_instance


class Recording(Disturbance):
    def apply(self, backend):
        backend.acted.append(backend.time)
        return "acted"


def skill_start(time, kind):
    return SimpleNamespace(type="skill_start", kind=kind, time=time)


def state(time):
    return SimpleNamespace(type="state", time=time)


def test_a_disturbance_acts_once_at_its_delay_after_the_nth_start_of_its_skill():
    backend = SimpleNamespace(time=0.0, acted=[])
    notes = []
    disturbance = Recording("pickup", occurrence=2, delay=1.0)
    disturbance.attach(backend, notes.append)
    for record in [
        skill_start(1.0, "pickup"),  # the first start: not due
        state(1.5),
        skill_start(2.0, "goto"),  # another skill: not counted
        skill_start(3.0, "pickup"),  # the second: due at 4.0
        state(3.5),
        state(4.0),
        state(4.5),
        skill_start(5.0, "pickup"),
    ]:
        backend.time = record.time
        disturbance(record)
    assert backend.acted == [4.0]
    assert disturbance.applied_at == 4.0
    assert [n.message for n in notes] == ["disturbance: acted"]


def test_a_blind_camera_blinds_perception_for_its_duration():
    blinded = []
    backend = SimpleNamespace(time=7.0, perception=SimpleNamespace(blind=blinded.append))
    disturbance = BlindCamera(2.0, skill="pickup", occurrence=1)
    disturbance.attach(backend, lambda note: None)
    disturbance(skill_start(7.0, "pickup"))
    assert blinded == [9.0] and disturbance.detail == "camera blind for 2 s"


def test_disturbances_need_the_physics_world():
    with pytest.raises(BadInputError, match="physics world"):
        run_episode(
            sample_instance(0),
            EpisodeGoal.from_problem(hanoi_problem(3)),
            world="symbolic",
            disturbances=[Recording("pickup", 1)],
        )
    with pytest.raises(ValueError):
        Recording("pickup", occurrence=0)
