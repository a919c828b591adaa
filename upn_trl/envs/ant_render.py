"""Top-down images of the ant in the point robot's arena, in the point robot's image convention.

Two backends, as for the planar tasks (:mod:`upn_trl.envs.render`):

* ``"opencv"`` (fast, what the networks see): the arena as the point tasks draw it
  (:func:`~upn_trl.envs.render.draw_arena`), then the ant's geoms projected onto the floor and
  scaled by ``1 / ARENA_SCALE``: its torso sphere as a disc, each leg capsule as the disc-swept
  segment between its projected end points (the exact outline of a capsule seen orthographically).
  Geoms are painted from the lowest top to the highest, as the camera above sees them.
  A task with ``torso_marker`` (``ant_fovg``, ``ant_vovg``, ``ant_long``) then paints the point
  robot's disc over the torso (:data:`~upn_trl.envs.ant_tasks.TORSO_MARKER_RADIUS`).
* ``"mujoco"`` (reference): MuJoCo's renderer on the task's own model
  (:mod:`upn_trl.envs.ant_mjcf`) from its orthographic ``top`` camera; the torso marker is a
  visual-only disc on a mocap body, moved over the torso before each frame. Headless, it needs
  ``MUJOCO_GL`` (``egl``) set before mujoco is imported, as importing :mod:`upn_trl.envs` does.

Both take configurations ``qpos [N, 15]`` in the ant's metres and place the geoms by MuJoCo's
forward kinematics.
"""
from __future__ import annotations

import functools
from collections import OrderedDict

import cv2
import mujoco
import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs import scene
from upn_trl.envs.ant_mjcf import build_ant_model, gymnasium_ant_model
from upn_trl.envs.ant_tasks import ARENA_SCALE, ANT_NQ, AntTaskSpec, get_ant_task
from upn_trl.envs.layouts import layout_arrays
from upn_trl.envs.mjcf import CAMERA_NAME
from upn_trl.envs.render import (
    DISC_GROWTH_PX,
    POLYGON_GROWTH_PX,
    SHIFT,
    capsule_polygons,
    check_backend,
    check_image_size,
    draw_arena,
    point_robot_discs,
    to_fixed_point,
    world_to_pixel,
)


def ant_geoms(model: mujoco.MjModel, qpos: np.ndarray) -> dict[str, np.ndarray]:
    """Where the ant's geoms are at each configuration (MuJoCo's kinematics), in metres.

    Args:
        model: a compiled ant model (:func:`~upn_trl.envs.ant_mjcf.build_ant_model`).
        qpos: ``[N, 15]``.

    Returns:
        ``sphere_center [N, 1, 3]`` and ``sphere_radius [1]`` (the torso), ``capsule_ends
        [N, 12, 2, 3]`` and ``capsule_radius [12]`` (the legs).
    """
    ant = np.flatnonzero(model.geom_bodyid > 0)
    spheres = ant[model.geom_type[ant] == mujoco.mjtGeom.mjGEOM_SPHERE]
    capsules = ant[model.geom_type[ant] == mujoco.mjtGeom.mjGEOM_CAPSULE]
    data = mujoco.MjData(model)
    centers = np.empty((len(qpos), len(spheres), 3))
    ends = np.empty((len(qpos), len(capsules), 2, 3))
    for n, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        centers[n] = data.geom_xpos[spheres]
        axis = data.geom_xmat[capsules].reshape(-1, 3, 3)[:, :, 2] * model.geom_size[capsules, 1:2]
        ends[n] = np.stack([data.geom_xpos[capsules] - axis, data.geom_xpos[capsules] + axis], 1)
    return {"sphere_center": centers, "sphere_radius": model.geom_size[spheres, 0].copy(),
            "capsule_ends": ends, "capsule_radius": model.geom_size[capsules, 0].copy()}


def render_ant_opencv(layouts: dict[str, np.ndarray], geoms: dict[str, np.ndarray], image_size: int,
                      torso_xy: np.ndarray | None = None) -> np.ndarray:
    """Render a batch with OpenCV.

    Args:
        layouts: batched layout arrays ``[N, ...]`` (point robot's units).
        geoms: :func:`ant_geoms` of the ``N`` configurations. A configuration that is not finite
            (a blown-up simulation) draws the arena alone.
        image_size: pixels per side.
        torso_xy: ``[N, 2]`` torso positions (the ant's metres) to draw the torso marker at, above
            everything, as the point robot's disc is drawn; ``None``: no marker.

    Returns:
        uint8 ``[N, H, W, 3]`` (RGB).
    """
    images = draw_arena(layouts, image_size)
    scale = image_size / (2 * scene.VIEW_HALF) / ARENA_SCALE  # pixels per metre of the ant's arena
    px = functools.partial(world_to_pixel, image_size=image_size)
    centers, ends = geoms["sphere_center"], geoms["capsule_ends"]
    # the legs (0.08 m) are under a pixel wide at 84 px: a shape thinner than OpenCV's anti-aliasing
    # grows it is drawn at zero size, the thinnest line OpenCV draws
    sphere_r = to_fixed_point(np.maximum(geoms["sphere_radius"] * scale - DISC_GROWTH_PX, 0.0)).tolist()
    capsule_r = to_fixed_point(np.maximum(geoms["capsule_radius"] * scale - DISC_GROWTH_PX, 0.0)).tolist()
    capsule_half_width = np.maximum(geoms["capsule_radius"] * scale - POLYGON_GROWTH_PX, 0.0) / (scale * ARENA_SCALE)
    # what the camera above sees last is what is highest: order by each geom's top
    tops = np.concatenate([centers[..., 2] + geoms["sphere_radius"],
                           ends[..., 2].max(-1) + geoms["capsule_radius"]], -1)
    if torso_xy is not None:  # the torso marker is the point robot's disc at the torso's place
        marker_xy, marker_r = point_robot_discs(np.nan_to_num(torso_xy) / ARENA_SCALE, image_size)
    aa, shift = cv2.LINE_AA, SHIFT
    for n, image in enumerate(images):
        if not (np.isfinite(centers[n]).all() and np.isfinite(ends[n]).all()):
            continue
        sphere_xy = to_fixed_point(px(centers[n, :, :2] / ARENA_SCALE)).tolist()
        capsule_xy = ends[n, :, :, :2] / ARENA_SCALE
        ends_px = to_fixed_point(px(capsule_xy)).tolist()
        for k in np.argsort(tops[n], kind="stable"):
            if k < len(sphere_xy):
                cv2.circle(image, sphere_xy[k], sphere_r[k], scene.ROBOT_COLOR, -1, aa, shift)
                continue
            k -= len(sphere_xy)
            polygon = capsule_polygons(capsule_xy[k], capsule_half_width[k])[0]
            cv2.fillConvexPoly(image, to_fixed_point(px(polygon)).astype(np.int32), scene.ANT_LEG_COLOR, aa, shift)
            for end in ends_px[k]:
                cv2.circle(image, end, capsule_r[k], scene.ANT_LEG_COLOR, -1, aa, shift)
        if torso_xy is not None:
            cv2.circle(image, marker_xy[n], marker_r, scene.ROBOT_COLOR, -1, aa, shift)
    return images


#: compiled models with their renderer, one per (layout, image size), most recently used last
_RENDERERS: OrderedDict[tuple, tuple] = OrderedDict()
_RENDERER_CACHE_SIZE = 8


def _renderer(layout: dict[str, np.ndarray], image_size: int, torso_marker: bool):
    key = (image_size, torso_marker, *(np.ascontiguousarray(value).tobytes() for _, value in sorted(layout.items())))
    if key not in _RENDERERS:
        model = build_ant_model(layout, torso_marker=torso_marker)
        _RENDERERS[key] = (model, mujoco.MjData(model), mujoco.Renderer(model, image_size, image_size))
        if len(_RENDERERS) > _RENDERER_CACHE_SIZE:
            _RENDERERS.popitem(last=False)[1][2].close()
    _RENDERERS.move_to_end(key)
    return _RENDERERS[key]


def render_ant_mujoco(layouts: dict[str, np.ndarray], qpos: np.ndarray, image_size: int,
                      torso_marker: bool = False) -> np.ndarray:
    """Render a batch with MuJoCo, each scene on a model of its own layout; same arguments and output
    as :func:`render_ant_opencv`, with ``qpos [N, 15]`` instead of the geoms, and ``torso_marker``
    (the marker drawn over the torso's ``qpos[:2]``) instead of ``torso_xy``."""
    images = np.empty((qpos.shape[0], image_size, image_size, 3), dtype=np.uint8)
    for n in range(qpos.shape[0]):
        model, data, renderer = _renderer({k: v[n] for k, v in layouts.items()}, image_size, torso_marker)
        data.qpos[:] = qpos[n]
        if torso_marker:
            data.mocap_pos[0, :2] = qpos[n, :2]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=CAMERA_NAME)
        images[n] = renderer.render()
    return images


def render_ant_scenes(task: str | AntTaskSpec, layouts: TensorDict, qpos, image_size: int = 84,
                      backend: str = "opencv") -> torch.Tensor:
    """Top-down images of ant tasks with the ant at ``qpos``.

    Args:
        task: ant task name or spec.
        layouts: TensorDict ``[N]`` of ant layouts (``sample_layouts(spec.layout_spec, ...)``).
        qpos: ``[N, 15]`` ant configurations (metres of the ant's arena).
        image_size: pixels per side (>= 44).
        backend: ``"opencv"`` (fast, what the networks see) or ``"mujoco"`` (reference).

    Returns:
        uint8 tensor ``[N, 3, H, W]`` on CPU.

    Examples:
        >>> from upn_trl.envs.layouts import sample_layouts
        >>> spec = get_ant_task("ant_fovg")
        >>> layouts = sample_layouts(spec.layout_spec, "test", 2, seed=0)
        >>> qpos = np.tile(np.r_[0.0, 0.0, 0.55, 1.0, np.zeros(11)], (2, 1))
        >>> render_ant_scenes(spec, layouts, qpos, image_size=64).shape
        torch.Size([2, 3, 64, 64])
    """
    spec = get_ant_task(task)  # an unknown name fails here
    image_size = check_image_size(image_size)
    check_backend(backend)
    qpos = qpos.detach().cpu().numpy().astype(np.float64) if torch.is_tensor(qpos) else np.asarray(qpos, np.float64)
    if qpos.shape != (layouts.shape[0], ANT_NQ):
        raise ValueError(f"qpos must have shape [{layouts.shape[0]}, {ANT_NQ}], got {list(qpos.shape)}")
    arrays = layout_arrays(layouts)
    if backend == "opencv":
        model = gymnasium_ant_model()  # the ant's geoms do not depend on the arena
        images = render_ant_opencv(arrays, ant_geoms(model, qpos), image_size,
                                   qpos[:, :2] if spec.torso_marker else None)
    else:
        images = render_ant_mujoco(arrays, qpos, image_size, spec.torso_marker)
    return torch.from_numpy(images).permute(0, 3, 1, 2).contiguous()
