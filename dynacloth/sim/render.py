"""Off-screen RGB rendering of a cloth world.

MuJoCo picks its OpenGL backend from the ``MUJOCO_GL`` environment variable when it is first imported;
``import dynacloth`` defaults it to ``egl`` on a machine without a display (Mesa's EGL works on CPU-only
machines). Set ``MUJOCO_GL=osmesa`` or ``glfw`` yourself, before importing, to override.

When the model has a cloth skin (:mod:`dynacloth.sim.cloth_skin`), frames show the smooth, textured skin
instead of the flex: the skin mesh is re-shaped from the node positions and re-uploaded before every
frame. Rendering only reads ``data``; it never steps or re-computes the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dynacloth.sim.cloth_skin import SKIN_GROUP, ClothSkin, SkinSpec
from dynacloth.sim.scene import CLOTH_NAME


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
        self._model = model
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.lookat[:] = view.lookat
        self._camera.distance = view.distance
        self._camera.azimuth = view.azimuth
        self._camera.elevation = view.elevation
        self._option = mujoco.MjvOption()
        self._skin = ClothSkin.find(model, SkinSpec(), CLOTH_NAME)
        if self._skin is not None:
            self._option.flexgroup[self._skin.flex_group] = 0
            self._option.geomgroup[SKIN_GROUP] = 1
            self._skin.install_texture(model)
            self._make_current()
            mujoco.mjr_uploadTexture(model, self._renderer._mjr_context, self._skin.texture_id)

    def _make_current(self) -> None:
        # mujoco.Renderer owns its GL context privately; uploads need it current like its own render().
        gl_context = self._renderer._gl_context
        if gl_context is not None:
            gl_context.make_current()

    def render(self, data: mujoco.MjData) -> np.ndarray:
        if self._skin is not None:
            self._skin.update(self._model, data)
            self._make_current()
            mujoco.mjr_uploadMesh(self._model, self._renderer._mjr_context, self._skin.mesh_id)
        self._renderer.update_scene(data, camera=self._camera, scene_option=self._option)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()
