"""hanoi-tamp: PDDL-planned box rearrangement for humanoids, executed through one shared WBC."""

import os

# Headless rendering: EGL (Mesa) works on machines without a display; osmesa
# and glfw do not here.  MuJoCo reads this when it first creates a GL context.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
