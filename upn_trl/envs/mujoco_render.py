"""MuJoCo's own renderer as the reference backend for planar scenes.

Headless rendering needs ``MUJOCO_GL`` set before ``mujoco`` is first imported; importing
:mod:`upn_trl.envs` sets it to ``egl`` unless it is already set. One compiled model and one
``mujoco.Renderer`` per (task, image size) are kept; for each scene the layout-dependent parts
(obstacle and distractor geoms, goal marker, their materials' colours) are written into the
model before rendering from the orthographic ``top`` camera, and so are a limbed task's limbs
(:func:`~upn_trl.envs.mjcf.build_render_model`: the rendering model has every limb slot, and
hides the ones a scene's appearance lacks). Measured tens to ~a thousand
frames/s on CPU (software OpenGL), i.e. a reference, not a data pipeline.
"""
from __future__ import annotations

import mujoco
import numpy as np

from upn_trl.envs import scene
from upn_trl.envs.limbs import MAX_LIMBS, layout_appearance
from upn_trl.envs.mjcf import CAMERA_NAME, build_render_model, limb_geom_poses
from upn_trl.envs.tasks import TaskSpec

_RENDERERS: dict[tuple[str, int], tuple] = {}


def _renderer(spec: TaskSpec, layouts: dict[str, np.ndarray], image_size: int):
    key = (spec.name, image_size)
    if key not in _RENDERERS:
        first = {k: v[0] for k, v in layouts.items()}
        model = build_render_model(spec, first)
        _RENDERERS[key] = (model, mujoco.MjData(model), mujoco.Renderer(model, image_size, image_size))
    return _RENDERERS[key]


def _write_layout(spec: TaskSpec, model: mujoco.MjModel, layout: dict[str, np.ndarray]) -> None:
    h = scene.OBSTACLE_HEIGHT / 2
    for i, (c, s) in enumerate(zip(layout["obstacle_center"], layout["obstacle_half_size"])):
        geom = model.geom(f"obstacle_{i}")
        geom.pos[:] = (c[0], c[1], h)
        geom.size[:] = (s[0], s[1], h)
        geom.rbound[:] = np.linalg.norm([s[0], s[1], h])
    for i, (p, r, color) in enumerate(zip(layout["distractor_position"], layout["distractor_radius"],
                                          layout["distractor_color"])):
        geom = model.geom(f"distractor_{i}")
        geom.pos[:2] = p
        geom.size[0] = r
        geom.rbound[:] = np.hypot(r, scene.FLAT_HALF_HEIGHT)
        model.material(f"distractor_{i}").rgba[:3] = np.asarray(color) / 255.0
    model.geom("goal_marker").pos[:2] = layout["goal_position"]
    model.material("goal").rgba[:3] = np.asarray(layout["goal_color"]) / 255.0
    if spec.limbs:
        poses = limb_geom_poses(layout["robot_appearance"])
        for k in range(MAX_LIMBS):
            geom = model.geom(f"limb_{k}")
            for field in ("pos", "quat", "size", "rbound", "group"):
                getattr(geom, field)[:] = poses[field][k]


def render_mujoco(spec: TaskSpec, layouts: dict[str, np.ndarray], qpos: np.ndarray, image_size: int) -> np.ndarray:
    """Render a batch with MuJoCo; same arguments and output as :func:`upn_trl.envs.render.render_opencv`."""
    if spec.limbs:
        layout_appearance(layouts, spec.name)  # a layout without one fails here, by name
    model, data, renderer = _renderer(spec, layouts, image_size)
    images = np.empty((qpos.shape[0], image_size, image_size, 3), dtype=np.uint8)
    for b in range(qpos.shape[0]):
        _write_layout(spec, model, {k: v[b] for k, v in layouts.items()})
        data.qpos[:] = qpos[b]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=CAMERA_NAME)
        images[b] = renderer.render()
    return images
