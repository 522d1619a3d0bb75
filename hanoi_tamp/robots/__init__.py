"""Robot descriptions: which MJCF, which joints in which groups, frames, gains and limits."""

from hanoi_tamp.robots.spec import (
    BUILTIN_ROBOTS,
    DEFAULT_ROBOT,
    FrameSpec,
    JointSpec,
    RobotSpec,
    load_robot,
)

__all__ = ["BUILTIN_ROBOTS", "DEFAULT_ROBOT", "FrameSpec", "JointSpec", "RobotSpec", "load_robot"]
