"""Fast batched top-down rendering of planar scenes with OpenCV anti-aliased primitives.

This is what the networks see. Images are drawn at ``image_size`` directly (no resizing) with
sub-pixel coordinates (``shift`` bits) and ``cv2.LINE_AA``, from simulator states and task
layouts; MuJoCo's own renderer (:mod:`upn_trl.envs.mujoco_render`) is the reference it is tested
against. Geometry and colours come from :mod:`upn_trl.envs.scene`.
"""
from __future__ import annotations

import functools

import cv2
import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs import scene
from upn_trl.envs.geometry import arm_joint_positions
from upn_trl.envs.layouts import layout_arrays
from upn_trl.envs.limbs import layout_appearance, limb_tips
from upn_trl.envs.tasks import TaskSpec, get_task

BACKENDS = ("opencv", "mujoco")
#: smallest image the UPN encoder accepts (four stride-2 convolutions need >= 44 px)
MIN_IMAGE_SIZE = 44
SHIFT = 4  #: fractional bits of the sub-pixel coordinates OpenCV draws with
_ONE = 1 << SHIFT
#: OpenCV's anti-aliased fills cover more than the exact outline (measured: polygons ~0.68 px
#: per side, discs ~0.55 px of radius, but with a wider ramp: 0.3 px puts their half-coverage
#: contour on the exact one); shapes are drawn that much smaller to match MuJoCo's rasterisation
POLYGON_GROWTH_PX = 0.68
DISC_GROWTH_PX = 0.3
#: the same for a limbed robot's limbs (:mod:`upn_trl.envs.limbs`), 1.3 to 4.4 px in radius at 160 to
#: 320 px: on shapes this thin the ramps of both sides overlap and OpenCV grows them more (measured
#: against MuJoCo on the limb bank: the constants above drew the limbs' area 10-20% too large)
LIMB_GROWTH_PX = 0.8
LIMB_CAP_GROWTH_PX = 0.7


def check_image_size(image_size: int) -> int:
    """Validate ``image_size`` (pixels per side)."""
    if not isinstance(image_size, (int, np.integer)) or image_size < MIN_IMAGE_SIZE:
        raise ValueError(f"image_size must be an integer >= {MIN_IMAGE_SIZE} (the UPN encoder's minimum), got {image_size!r}")
    return int(image_size)


def check_backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"unknown renderer backend {backend!r}; expected one of {BACKENDS}")
    return backend


def world_to_pixel(xy: np.ndarray, image_size: int) -> np.ndarray:
    """Metres ``[..., 2]`` to continuous OpenCV pixel coordinates (pixel centres at integers)."""
    scale = image_size / (2 * scene.VIEW_HALF)
    u = (xy[..., 0] + scene.VIEW_HALF) * scale - 0.5
    v = (scene.VIEW_HALF - xy[..., 1]) * scale - 0.5
    return np.stack([u, v], -1)


def to_fixed_point(values: np.ndarray) -> np.ndarray:
    """Pixel coordinates or lengths as OpenCV's sub-pixel integers (``SHIFT`` fractional bits)."""
    return np.round(values * _ONE).astype(np.int64)


def _box_corners(center: np.ndarray, half: np.ndarray) -> np.ndarray:
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    return center[..., None, :] + signs * half[..., None, :]


@functools.lru_cache(maxsize=16)
def _background(image_size: int) -> np.ndarray:
    image = np.empty((image_size, image_size, 3), dtype=np.uint8)
    image[:] = scene.BACKGROUND_COLOR
    a, t = scene.ARENA_HALF, scene.WALL_THICKNESS
    walls = [((0, a + t / 2), (a + t, t / 2)), ((0, -a - t / 2), (a + t, t / 2)),
             ((a + t / 2, 0), (t / 2, a)), ((-a - t / 2, 0), (t / 2, a))]
    for c, h in walls:
        shrink = POLYGON_GROWTH_PX * 2 * scene.VIEW_HALF / image_size
        corners = to_fixed_point(world_to_pixel(_box_corners(np.array(c, float), np.array(h, float) - shrink), image_size))
        cv2.fillConvexPoly(image, corners.astype(np.int32), scene.WALL_COLOR, cv2.LINE_AA, SHIFT)
    image.setflags(write=False)
    return image


def capsule_polygons(joints: np.ndarray, radius: float) -> np.ndarray:
    """Rectangles around consecutive joint pairs ``[..., N+1, 2]`` -> ``[..., N, 4, 2]``."""
    start, end = joints[..., :-1, :], joints[..., 1:, :]
    direction = end - start
    normal = np.stack([-direction[..., 1], direction[..., 0]], -1)
    normal = normal / np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-9) * radius
    return np.stack([start + normal, end + normal, end - normal, start - normal], -2)


def draw_arena(layouts: dict[str, np.ndarray], image_size: int) -> np.ndarray:
    """The scenes without their robot: floor, walls, distractors, goal marker and obstacles.

    Args:
        layouts: batched layout arrays (see :func:`~upn_trl.envs.layouts.layout_arrays`), ``[N, ...]``.
        image_size: pixels per side.

    Returns:
        uint8 ``[N, H, W, 3]`` (RGB), for a robot to be drawn on.
    """
    n = layouts["goal_position"].shape[0]
    scale = image_size / (2 * scene.VIEW_HALF)
    shrink = POLYGON_GROWTH_PX / scale  # metres
    px = functools.partial(world_to_pixel, image_size=image_size)
    images = np.empty((n, image_size, image_size, 3), dtype=np.uint8)
    images[:] = _background(image_size)

    distractor_xy = to_fixed_point(px(layouts["distractor_position"])).tolist()
    distractor_r = to_fixed_point(layouts["distractor_radius"] * scale - DISC_GROWTH_PX).tolist()
    distractor_c = layouts["distractor_color"].tolist()
    goal_xy = to_fixed_point(px(layouts["goal_position"])).tolist()
    goal_c = layouts["goal_color"].tolist()
    goal_r = int(to_fixed_point(np.float64(scene.GOAL_MARKER_RADIUS * scale - DISC_GROWTH_PX)))
    obstacles = to_fixed_point(px(_box_corners(layouts["obstacle_center"].astype(np.float64),
                                               layouts["obstacle_half_size"].astype(np.float64) - shrink)))
    obstacles = obstacles.astype(np.int32)
    aa, shift = cv2.LINE_AA, SHIFT
    for b in range(n):
        image = images[b]
        for xy, r, c in zip(distractor_xy[b], distractor_r[b], distractor_c[b]):
            cv2.circle(image, xy, r, c, -1, aa, shift)
        cv2.circle(image, goal_xy[b], goal_r, goal_c[b], -1, aa, shift)
        for corners in obstacles[b]:
            cv2.fillConvexPoly(image, corners, scene.OBSTACLE_COLOR, aa, shift)
    return images


def draw_limbs(images: np.ndarray, appearance: np.ndarray, center: np.ndarray, image_size: int) -> None:
    """Paint limbed point robots' limbs (:mod:`upn_trl.envs.limbs`) into ``images`` in place, each
    a capsule from the robot's centre (where its disc will cover it) to its tip.

    Args:
        images: uint8 ``[N, H, W, 3]``.
        appearance: int ``[N]``, each robot's index into the limb bank.
        center: ``[N, 2]``, the robots' centres (metres).
        image_size: pixels per side.
    """
    scale = image_size / (2 * scene.VIEW_HALF)
    px = functools.partial(world_to_pixel, image_size=image_size)
    tips, present, radius = limb_tips(appearance, center)
    # a limb thinner than OpenCV's anti-aliasing grows it is drawn at zero size, the thinnest line
    # OpenCV draws (as the ant's legs are, :mod:`upn_trl.envs.ant_render`): below 84 px
    half_width = np.maximum(radius * scale - LIMB_GROWTH_PX, 0.0) / scale
    cap_r = to_fixed_point(np.maximum(radius * scale - LIMB_CAP_GROWTH_PX, 0.0)).tolist()
    tip_xy = to_fixed_point(px(tips)).tolist()
    aa, shift = cv2.LINE_AA, SHIFT
    for b, image in enumerate(images):
        for k in np.flatnonzero(present[b]):
            polygon = capsule_polygons(np.stack([center[b], tips[b, k]]), half_width[b])[0]
            cv2.fillConvexPoly(image, to_fixed_point(px(polygon)).astype(np.int32), scene.LIMB_COLOR, aa, shift)
            cv2.circle(image, tip_xy[b][k], cap_r[b], scene.LIMB_COLOR, -1, aa, shift)


def point_robot_discs(center: np.ndarray, image_size: int) -> tuple[list, int]:
    """Where and how large OpenCV draws point robots at ``center [N, 2]`` (point metres): their
    fixed-point pixel centres and radius, for ``cv2.circle(..., shift=SHIFT)``."""
    scale = image_size / (2 * scene.VIEW_HALF)
    xy = to_fixed_point(world_to_pixel(np.asarray(center, np.float64), image_size)).tolist()
    return xy, int(to_fixed_point(np.float64(scene.POINT_RADIUS * scale - DISC_GROWTH_PX)))


def render_opencv(spec: TaskSpec, layouts: dict[str, np.ndarray], qpos: np.ndarray, image_size: int,
                  arena: np.ndarray | None = None) -> np.ndarray:
    """Render a batch with OpenCV.

    Args:
        spec: task distribution.
        layouts: batched layout arrays (see :func:`~upn_trl.envs.layouts.layout_arrays`), ``[N, ...]``.
        qpos: ``[N, nq]`` configurations to draw the robot at.
        image_size: pixels per side.
        arena: :func:`draw_arena`'s images of these layouts, for a caller that draws the same
            scenes at many states (an env between resets): copied, not drawn on. ``None``: drawn here.

    Returns:
        uint8 ``[N, H, W, 3]`` (RGB).
    """
    n = qpos.shape[0]
    scale = image_size / (2 * scene.VIEW_HALF)
    shrink = POLYGON_GROWTH_PX / scale  # metres
    px = functools.partial(world_to_pixel, image_size=image_size)
    images = draw_arena(layouts, image_size) if arena is None else arena.copy()
    if spec.limbs:  # under the disc
        draw_limbs(images, layout_appearance(layouts, spec.name), qpos[:, :2], image_size)
    if spec.robot == "point":
        robot_xy, robot_r = point_robot_discs(qpos[:, :2], image_size)
    else:
        joints = arm_joint_positions(qpos, spec.link_lengths)
        joints_px = px(joints)
        joint_xy = to_fixed_point(joints_px).tolist()
        links = to_fixed_point(px(capsule_polygons(joints, scene.LINK_RADIUS - shrink))).astype(np.int32)
        link_r = int(to_fixed_point(np.float64(scene.LINK_RADIUS * scale - DISC_GROWTH_PX)))
        base_r = int(to_fixed_point(np.float64(scene.BASE_RADIUS * scale - DISC_GROWTH_PX)))
        tip_r = int(to_fixed_point(np.float64(scene.TIP_RADIUS * scale - DISC_GROWTH_PX)))

    aa, shift = cv2.LINE_AA, SHIFT
    for b in range(n):
        image = images[b]
        if spec.robot == "point":
            cv2.circle(image, robot_xy[b], robot_r, scene.ROBOT_COLOR, -1, aa, shift)
        else:
            cv2.circle(image, joint_xy[b][0], base_r, scene.ROBOT_COLOR, -1, aa, shift)
            for k, corners in enumerate(links[b]):
                cv2.fillConvexPoly(image, corners, scene.ROBOT_COLOR, aa, shift)
                cv2.circle(image, joint_xy[b][k], link_r, scene.ROBOT_COLOR, -1, aa, shift)
            cv2.circle(image, joint_xy[b][-1], tip_r, scene.TIP_COLOR, -1, aa, shift)
    return images


def render_scenes(
    task: str | TaskSpec,
    layouts: TensorDict,
    qpos: torch.Tensor,
    image_size: int = 84,
    backend: str = "opencv",
    arena: np.ndarray | None = None,
) -> torch.Tensor:
    """Top-down images of tasks with the robot at ``qpos``.

    Args:
        task: task name or spec.
        layouts: TensorDict ``[N]`` from :func:`~upn_trl.envs.layouts.sample_layouts`.
        qpos: ``[N, nq]`` robot configurations. The goal image of a task is
            ``render_scenes(task, layouts, layouts["goal_qpos"])``.
        image_size: pixels per side (>= 44).
        backend: ``"opencv"`` (fast, what the networks see) or ``"mujoco"`` (reference).
        arena: the OpenCV backend's :func:`draw_arena` images of ``layouts``, drawn once by a
            caller that renders the same layouts at many states (``None``: drawn here).

    Returns:
        uint8 tensor ``[N, 3, H, W]`` on CPU, stored channels-last (NHWC): the renderers' own
        layout and the one the encoder's convolutions read, so neither side copies it.

    Examples:
        >>> from upn_trl.envs.layouts import sample_layouts
        >>> layouts = sample_layouts("point_fovg", "test", 3, seed=0)
        >>> render_scenes("point_fovg", layouts, layouts["init_qpos"], image_size=64).shape
        torch.Size([3, 3, 64, 64])
    """
    spec = get_task(task)
    image_size = check_image_size(image_size)
    check_backend(backend)
    qpos = qpos.detach().cpu().numpy().astype(np.float64) if torch.is_tensor(qpos) else np.asarray(qpos, np.float64)
    if qpos.shape != (layouts.shape[0], spec.nq):
        raise ValueError(f"qpos must have shape [{layouts.shape[0]}, {spec.nq}], got {list(qpos.shape)}")
    arrays = layout_arrays(layouts)
    if backend == "opencv":
        images = render_opencv(spec, arrays, qpos, image_size, arena)
    elif arena is not None:
        raise ValueError("arena: only the opencv backend draws on a pre-drawn arena")
    else:
        from upn_trl.envs.mujoco_render import render_mujoco  # needs an OpenGL context

        images = render_mujoco(spec, arrays, qpos, image_size)
    return torch.from_numpy(images).permute(0, 3, 1, 2)
