"""The fast OpenCV renderer against MuJoCo's own renderer on the same states.

MuJoCo renders headless through EGL here (``MUJOCO_GL=egl``, set before mujoco is imported;
importing upn_trl.envs sets the same default). Agreement is checked per object colour: the
pixels at least half covered by that colour (projection onto the background-to-colour line)
must have centroids within 1 pixel and IoU >= 0.8. Discs that touch another object are skipped
(anti-aliased blends of two object colours are ambiguous to classify). At 84 px the smallest
discs (goal marker, 2.7 px radius) are too small for IoU to be meaningful, so this renders at
160 px; the geometry and colour code is the same at every size.
"""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

from upn_trl.envs import get_task, render_scenes, sample_layouts, scene  # noqa: E402
from upn_trl.envs.geometry import arm_joint_positions, point_box_distance  # noqa: E402

SIZE = 160
BACKGROUND = np.array(scene.BACKGROUND_COLOR, dtype=np.float64)


def classify(image: np.ndarray, colors: np.ndarray) -> np.ndarray:
    """Label ``[H, W]``: index of the colour whose background blend explains the pixel, or -1."""
    direction = colors - BACKGROUND
    offset = image.astype(np.float64) - BACKGROUND
    alpha = offset @ direction.T / (direction ** 2).sum(-1)
    residual = np.linalg.norm(offset[..., None, :] - alpha[..., None] * direction, axis=-1)
    residual = np.where((alpha >= 0.5) & (alpha <= 1.3), residual, np.inf)
    return np.where(np.isfinite(residual.min(-1)), residual.argmin(-1), -1)


def _segment_distance(point, start, end):
    d = end - start
    t = np.clip(((point - start) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0, 1)
    return np.linalg.norm(start + t[..., None] * d - point, axis=-1)


def isolated_discs(spec, layout, qpos, margin=0.02):
    """The goal marker / distractors that touch no other object: name -> (centre, window radius)."""
    discs = [("goal", layout["goal_position"], scene.GOAL_MARKER_RADIUS)]
    discs += [(f"distractor_{i}", p, r) for i, (p, r) in
              enumerate(zip(layout["distractor_position"], layout["distractor_radius"]))]
    isolated = {}
    for name, center, radius in discs:
        reach = radius + margin
        if point_box_distance(center, layout["obstacle_center"], layout["obstacle_half_size"]).min() < reach:
            continue
        if np.abs(center).max() + reach > scene.ARENA_HALF:
            continue
        if any(np.linalg.norm(center - c) < reach + r for n, c, r in discs if n != name):
            continue
        if spec.robot == "point":
            if np.linalg.norm(center - qpos) < reach + scene.POINT_RADIUS:
                continue
        else:
            joints = arm_joint_positions(qpos, spec.link_lengths)
            if _segment_distance(center, joints[:-1], joints[1:]).min() < reach + scene.TIP_RADIUS:
                continue
            if np.linalg.norm(center) < reach + scene.BASE_RADIUS:
                continue
        isolated[name] = (center, radius + margin)
    return isolated


def window(center, radius):
    """Pixels within ``radius`` metres of ``center``: bool ``[SIZE, SIZE]``."""
    axis = (np.arange(SIZE) + 0.5) / SIZE * 2 * scene.VIEW_HALF - scene.VIEW_HALF
    x, y = np.meshgrid(axis, -axis)
    return np.hypot(x - center[0], y - center[1]) < radius


def robot_window(spec, qpos, margin=0.03):
    """Pixels near the robot (its body plus ``margin`` metres)."""
    axis = (np.arange(SIZE) + 0.5) / SIZE * 2 * scene.VIEW_HALF - scene.VIEW_HALF
    x, y = np.meshgrid(axis, -axis)
    pixels = np.stack([x, y], -1)
    if spec.robot == "point":
        return np.linalg.norm(pixels - qpos, axis=-1) < scene.POINT_RADIUS + margin
    joints = arm_joint_positions(qpos, spec.link_lengths)
    distance = _segment_distance(pixels[..., None, :], joints[:-1], joints[1:]).min(-1)
    return distance < scene.BASE_RADIUS + margin


@pytest.mark.parametrize("task", ["point_vovg", "reacher3_vovg"])
def test_opencv_matches_mujoco(task):
    spec = get_task(task)
    layouts = sample_layouts(task, "test", 6, seed=0)
    fast = render_scenes(task, layouts, layouts["init_qpos"], SIZE, backend="opencv").permute(0, 2, 3, 1).numpy()
    reference = render_scenes(task, layouts, layouts["init_qpos"], SIZE, backend="mujoco").permute(0, 2, 3, 1).numpy()
    assert fast.shape == reference.shape == (6, SIZE, SIZE, 3)
    checked = 0
    for i in range(6):
        layout = {k: v[i].numpy().astype(np.float64) for k, v in layouts.items()}
        qpos = layout["init_qpos"]
        objects = {"wall": scene.WALL_COLOR, "obstacle": scene.OBSTACLE_COLOR, "robot": scene.ROBOT_COLOR,
                   "goal": layout["goal_color"]}
        if spec.robot == "reacher":
            objects["tip"] = scene.TIP_COLOR
        objects.update({f"distractor_{k}": c for k, c in enumerate(layout["distractor_color"])})
        colors = np.array(list(objects.values()), dtype=np.float64)
        labels_fast, labels_ref = classify(fast[i], colors), classify(reference[i], colors)
        discs = isolated_discs(spec, layout, qpos)
        for j, name in enumerate(objects):
            if name not in ("wall", "obstacle", "robot") and name not in discs:
                continue
            a, b = labels_fast == j, labels_ref == j
            if name in discs:  # look at the disc only, not at stray blends elsewhere
                near = window(*discs[name])
                a, b = a & near, b & near
            if name == "robot":
                near = robot_window(spec, qpos)
                a, b = a & near, b & near
            assert a.sum() > 0 and b.sum() > 0, (task, i, name)
            iou = (a & b).sum() / (a | b).sum()
            shift = np.abs(np.argwhere(a).mean(0) - np.argwhere(b).mean(0)).max()
            assert iou >= 0.8, (task, i, name, iou)
            assert shift <= 1.0, (task, i, name, shift)
            checked += 1
    assert checked >= 6 * 3 + 4  # walls, obstacles and robot everywhere, plus some discs


def test_renderers_see_the_robot_move():
    layouts = sample_layouts("point_fovg", "test", 2, seed=0)
    for backend in ("opencv", "mujoco"):
        start = render_scenes("point_fovg", layouts, layouts["init_qpos"], 64, backend=backend)
        goal = render_scenes("point_fovg", layouts, layouts["goal_qpos"], 64, backend=backend)
        assert start.dtype == torch.uint8 and start.shape == (2, 3, 64, 64)
        assert (start != goal).any(1).sum() > 20
