"""Rendering set-up: the headless OpenGL default, the viewer's display check, a framed camera, and an
offscreen renderer that is closed before the interpreter tears its modules down.

MuJoCo picks its OpenGL backend once, from ``MUJOCO_GL``, when it is imported; with the variable unset it
picks GLFW, which needs a display. Where there is no display and ``MUJOCO_GL`` chose nothing,
:func:`ensure_offscreen_gl` switches MuJoCo's offscreen context to OSMesa at the first rgb_array frame,
so that only a process that renders loads the OSMesa stack (about 60 MB of resident memory; perf's peak
memory and every training worker would carry it otherwise). This module imports MuJoCo only inside the
functions that draw, so that importing the package stays light.
"""

from __future__ import annotations

import os
import sys
import weakref
from typing import Any

import numpy as np

HEADLESS_GL = "osmesa"   # software rendering: needs only libosmesa6, which the set-up scripts install
FRAME_SIZE = (480, 640)  # (height, width) of rgb_array frames
# The camera looks down from the master's side, level with the handles: both patient arms, both
# handles and both robots show; from the front the robots hide the arms (000 Fig. 2's layout).
CAMERA_AZIMUTH = 90.0    # deg: looking along +y, from the master's (the patient's right) side
CAMERA_ELEVATION = -50.0  # deg below the horizon
CAMERA_MARGIN = 1.25     # the framed points fill 1/1.25 of the frame's half-width or half-height: the robots move


def display_available() -> bool:
    """Whether a window can open: always on macOS and Windows, with X11 or Wayland on Linux."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_human_rendering() -> None:
    """render_mode="human" opens MuJoCo's GLFW viewer window: refuse before GLFW fails inside C, which
    ends the process with only "ERROR: could not initialize GLFW"."""
    if not display_available():
        raise RuntimeError("render_mode='human' needs a display to open MuJoCo's viewer window; none found "
                           "(DISPLAY and WAYLAND_DISPLAY are unset). Use render_mode='rgb_array' for frames "
                           "(rendered headless with MUJOCO_GL=osmesa or egl), or run where a display exists")


def checked_render_mode(render_mode: str | None, render_modes: list[str]) -> str | None:
    """The env's ``render_mode``, checked: one of ``render_modes`` or None; "human" needs a display."""
    if render_mode not in (None, *render_modes):
        raise ValueError(f"render_mode {render_mode!r} is not one of {render_modes}")
    if render_mode == "human":
        check_human_rendering()
    return render_mode


def hand_paths(reference_path: np.ndarray, mirror: Any, intended: np.ndarray | None) -> np.ndarray:
    """Where the hands go (world frame), for the camera to keep in view (a flexion raises the hands
    0.47 m): both hands' reference and, once an episode is drawn, the patient's ``intended`` paths."""
    paths = [reference_path, mirror.to_slave(reference_path)]
    if intended is not None:
        paths.append(intended.reshape(-1, 3))
    return np.concatenate(paths)


def ensure_offscreen_gl() -> None:
    """rgb_array frames need an OpenGL context. Without a display, where MuJoCo chose GLFW (``MUJOCO_GL``
    unset), point MuJoCo's offscreen context at OSMesa (``mujoco.osmesa``, which sets PyOpenGL's platform);
    refuse with the fix where PyOpenGL is already set up for another platform, as OSMesa cannot then load."""
    from mujoco.rendering.classic import gl_context  # the module mujoco.Renderer takes its context from

    backend = getattr(gl_context, "GLContext", None)
    if display_available() or (backend is not None and backend.__module__.startswith(("mujoco.osmesa",
                                                                                       "mujoco.egl"))):
        return
    platform = os.environ.get("PYOPENGL_PLATFORM")
    if "OpenGL" in sys.modules and platform != HEADLESS_GL:
        raise RuntimeError("render_mode='rgb_array' found no OpenGL backend: there is no display (DISPLAY and "
                           "WAYLAND_DISPLAY are unset), MuJoCo chose GLFW (MUJOCO_GL unset), and PyOpenGL was "
                           f"already imported for platform {platform or 'its default'!r}, so OSMesa cannot load. "
                           "Set MUJOCO_GL=osmesa (or egl) in the environment before Python starts")
    from mujoco.osmesa import GLContext

    gl_context.GLContext = GLContext


def framed_camera(model: Any, data: Any, aspect: float, also: np.ndarray | None = None,
                  azimuth: float = CAMERA_AZIMUTH, elevation: float = CAMERA_ELEVATION) -> Any:
    """A free camera looking from ``azimuth``, ``elevation`` (deg) that centres the scene as it stands in
    ``data`` (every geom's bounding box: robots, handles, the patient's arms, torso, head, seat and
    table) and the points ``also`` (n, 3), world frame, and is as close as keeps them all in the frame
    (``aspect`` = width / height)."""
    import mujoco

    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.azimuth, camera.elevation = azimuth, elevation
    forward, right, up = _camera_axes(azimuth, elevation)
    points = geom_box_corners(model, data)
    if also is not None:
        points = np.concatenate([points, also])
    # Centre the points' extent across the view, then back off until the nearest one fits.
    across = np.stack([points @ right, points @ up], axis=1)
    middle = (across.min(axis=0) + across.max(axis=0)) / 2
    centre = points.mean(axis=0)
    centre += (middle[0] - centre @ right) * right + (middle[1] - centre @ up) * up
    tan_half_v = np.tan(np.radians(model.vis.global_.fovy) / 2)
    half_extent = np.abs(across - middle) * CAMERA_MARGIN / np.array([aspect * tan_half_v, tan_half_v])
    depth = (points - centre) @ forward   # beyond the centre, seen from the camera
    camera.lookat[:] = centre
    camera.distance = float(np.max(half_extent.max(axis=1) - depth))
    return camera


def geom_box_corners(model: Any, data: Any) -> np.ndarray:
    """The 8 world-frame corners of each geom's bounding box (``model.geom_aabb``, geom frame), (8 n, 3)."""
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T   # (8, 3)
    centre, half = model.geom_aabb[:, :3], model.geom_aabb[:, 3:]
    local = centre[:, None] + signs[None] * half[:, None]                        # (n, 8, 3)
    rotation = data.geom_xmat.reshape(-1, 3, 3)
    return (np.einsum("nij,nkj->nki", rotation, local) + data.geom_xpos[:, None]).reshape(-1, 3)


def _camera_axes(azimuth_deg: float, elevation_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The free camera's forward, right and up unit vectors (MuJoCo's mjv_cameraInModel convention)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    right = np.array([np.sin(az), -np.cos(az), 0.0])
    return forward, right, np.cross(right, forward)


class OffscreenRenderer:
    """mujoco.Renderer with the framed camera; closed at ``close()``, at garbage collection or at exit.

    The closing is a ``weakref.finalize``, which Python runs at exit before it tears modules down: an
    unclosed ``mujoco.Renderer`` is otherwise freed during the teardown, when the OSMesa bindings are
    gone, and prints "Exception ignored ... 'NoneType' object has no attribute 'OSMesaGetCurrentContext'".
    """

    def __init__(self, model: Any, data: Any, also: np.ndarray | None = None) -> None:
        """The camera frames the scene in ``data`` and the points ``also`` (framed_camera), once."""
        import mujoco

        ensure_offscreen_gl()
        height, width = FRAME_SIZE
        self._renderer = mujoco.Renderer(model, height, width)
        self._close = weakref.finalize(self, self._renderer.close)
        self.camera = framed_camera(model, data, width / height, also)

    def render(self, data: Any) -> np.ndarray:
        self._renderer.update_scene(data, camera=self.camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._close()
