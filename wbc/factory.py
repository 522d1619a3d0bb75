"""The one place controllers are made: ``make_controller(robot_spec, kind=...)``.

Skills, the CLI and benchmarks get their WholeBodyController here, by name,
so the implementation behind a name can change without touching them.
"""

from __future__ import annotations

from wbc.controller import WholeBodyController
from wbc.errors import WBCInputError

CONTROLLERS = {
    "model-based": "footsteps, CoM plan, balance feedback and a whole-body QP (wbc.model_based)",
    "hold": "holds the standing pose and ignores the directive; for harness tests only",
}


class UnknownControllerError(WBCInputError):
    """A controller name that is not registered."""


class ControllerUnavailableError(WBCInputError):
    """A registered controller whose implementation cannot be imported here."""


def make_controller(
    robot_spec, control_dt: float = 0.01, kind: str = "model-based"
) -> WholeBodyController:
    """A new controller for ``robot_spec`` running every ``control_dt`` seconds.

    Example::

        controller = make_controller(load_robot("g1"), backend.control_dt)
        targets = controller.reset(backend.reset())
    """
    if kind == "model-based":
        try:
            from wbc.model_based import ModelBasedWBC
        except ModuleNotFoundError as error:
            if error.name != "wbc.model_based":
                raise  # a dependency of the controller is missing: a real bug, show it
            raise ControllerUnavailableError(
                "controller 'model-based' is not available: wbc/model_based.py is missing"
            ) from None
        return ModelBasedWBC(robot_spec, control_dt=control_dt)
    if kind == "hold":
        from wbc.testing import HoldPoseController

        return HoldPoseController(robot_spec, control_dt=control_dt)
    raise UnknownControllerError(f"unknown controller {kind!r}; valid: {', '.join(CONTROLLERS)}")
