"""Off-screen RGB rendering of a cloth world.

MuJoCo picks its OpenGL backend from the ``MUJOCO_GL`` environment variable when it is first imported;
``import dynacloth`` defaults it to ``egl`` on a machine without a display (Mesa's EGL works on CPU-only
machines). Set ``MUJOCO_GL=osmesa`` or ``glfw`` yourself, before importing, to override.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class CameraView:
    """A free camera looking at a point."""

    lookat: tuple[float, float, float] = (0.0, 0.0, 0.0)
    distance: float = 1.0
    azimuth: float = 90.0
    elevation: float = -35.0


class WorldRenderer:
    """Renders RGB frames of ``model``/``data`` from a fixed free camera."""

    def __init__(self, model: mujoco.MjModel, view: CameraView, height: int = 480, width: int = 640) -> None:
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as error:  # the GL stack raises various types
            raise RuntimeError(
                f"could not create an OpenGL context for rendering ({error}). On a headless Linux machine "
                "install Mesa's EGL (Debian: apt-get install libegl1 libgl1-mesa-dri) and keep "
                "MUJOCO_GL=egl, or use MUJOCO_GL=osmesa with libosmesa6."
            ) from error
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.lookat[:] = view.lookat
        self._camera.distance = view.distance
        self._camera.azimuth = view.azimuth
        self._camera.elevation = view.elevation

    def render(self, data: mujoco.MjData) -> np.ndarray:
        self._renderer.update_scene(data, camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()
