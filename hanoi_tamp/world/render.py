"""Offscreen rendering of a scene to PNG images and MP4 videos, headless (EGL).

``hanoi_tamp`` sets ``MUJOCO_GL=egl`` unless the user chose otherwise; on
this project's machines EGL (Mesa) renders without a display while osmesa
and glfw do not.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np

from hanoi_tamp.errors import BadInputError

CAMERAS = ("overview", "follow", "head")


class SceneRenderer:
    """Renders frames of one model from a named camera.

    Example::

        with SceneRenderer(model, camera="overview") as renderer:
            renderer.save_png(data, "scene.png")
    """

    def __init__(self, model: mujoco.MjModel, camera: str = "overview", width=960, height=544):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise BadInputError(f"unknown camera {camera!r}; valid: {', '.join(CAMERAS)}")
        self.camera = camera
        self._renderer = mujoco.Renderer(model, height, width)

    def frame(self, data: mujoco.MjData) -> np.ndarray:
        self._renderer.update_scene(data, camera=self.camera)
        return self._renderer.render()

    def save_png(self, data: mujoco.MjData, path: Path | str) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        imageio.imwrite(path, self.frame(data))
        return path

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class VideoRecorder:
    """Appends rendered frames to an MP4 (H.264 through imageio-ffmpeg) at a fixed frame rate."""

    def __init__(self, model: mujoco.MjModel, path: Path | str, fps: int = 30, camera="follow"):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = fps
        self.renderer = SceneRenderer(model, camera)
        self._writer = imageio.get_writer(self.path, fps=fps, macro_block_size=8)
        self._next_time = 0.0
        self.frames = 0

    def maybe_capture(self, data: mujoco.MjData) -> None:
        """Capture a frame if the simulation clock has reached the next frame time."""
        if data.time + 1e-9 >= self._next_time:
            self._writer.append_data(self.renderer.frame(data))
            self.frames += 1
            # Advance by whole frame periods, so playback speed matches simulated time.
            while self._next_time <= data.time + 1e-9:
                self._next_time += 1.0 / self.fps

    def close(self) -> None:
        self._writer.close()
        self.renderer.close()

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
