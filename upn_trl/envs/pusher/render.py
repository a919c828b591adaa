"""The pushing scene as the perspective camera sees it, drawn by MuJoCo's own renderer.

The planar tasks' OpenCV shortcut draws top-down discs and boxes; a perspective view of a 3D arm
needs a real renderer. One ``mujoco.Renderer`` (and a scratch ``MjData``) per image size is kept
in this process; each frame sets the state, places the bodies, camera and light, and renders. Headless, this is
MuJoCo's EGL backend (``MUJOCO_GL=egl``, set by importing :mod:`upn_trl`): software OpenGL here,
a few hundred frames/s at 48 px (measured in the README's "3D control" section), far more on a GPU.
The demo sampler therefore renders a poke dataset once, not per batch (:mod:`upn_trl.data.sampler`).
"""
from __future__ import annotations

import mujoco
import numpy as np
import torch

from upn_trl.envs.pusher.scene import CAMERA_NAME, push_model

_RENDERERS: dict[int, tuple[mujoco.MjData, mujoco.Renderer]] = {}


def _renderer(image_size: int) -> tuple[mujoco.MjData, mujoco.Renderer]:
    if image_size not in _RENDERERS:
        model = push_model()
        _RENDERERS[image_size] = (mujoco.MjData(model), mujoco.Renderer(model, image_size, image_size))
    return _RENDERERS[image_size]


def render_push_scenes(qpos: np.ndarray, image_size: int) -> torch.Tensor:
    """uint8 ``[B, 3, H, W]``: the scenes of the states ``qpos [B, 13]`` from the perspective camera."""
    model = push_model()
    data, renderer = _renderer(image_size)
    qpos = np.asarray(qpos, dtype=np.float64).reshape(-1, model.nq)
    images = np.empty((qpos.shape[0], image_size, image_size, 3), dtype=np.uint8)
    for b in range(qpos.shape[0]):
        data.qpos[:] = qpos[b]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)  # the camera's and light's poses: mj_kinematics leaves them
        renderer.update_scene(data, camera=CAMERA_NAME)
        images[b] = renderer.render()
    return torch.from_numpy(images).permute(0, 3, 1, 2).contiguous()
