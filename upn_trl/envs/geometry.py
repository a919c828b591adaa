"""Planar geometry shared by task sampling, the C-space planner and the controllers.

Everything here is vectorised numpy on metres and radians: forward kinematics and the Jacobian
of a planar serial arm whose base sits at the origin, and collision tests of points and
segments against axis-aligned boxes.
"""
from __future__ import annotations

import numpy as np


def arm_joint_positions(qpos: np.ndarray, link_lengths: np.ndarray) -> np.ndarray:
    """Positions of the base, every joint and the end-effector of a planar arm.

    Args:
        qpos: joint angles, shape ``[..., N]`` (relative angles, hinge axes along +z).
        link_lengths: shape ``[N]``.

    Returns:
        array of shape ``[..., N + 1, 2]``; index 0 is the base (the origin), index N the
        end-effector.
    """
    qpos = np.asarray(qpos, dtype=np.float64)
    phi = np.cumsum(qpos, axis=-1)
    steps = np.stack([np.cos(phi), np.sin(phi)], axis=-1) * np.asarray(link_lengths)[:, None]
    points = np.cumsum(steps, axis=-2)
    base = np.zeros(points.shape[:-2] + (1, 2))
    return np.concatenate([base, points], axis=-2)


def arm_end_effector(qpos: np.ndarray, link_lengths: np.ndarray) -> np.ndarray:
    """End-effector position ``[..., 2]`` of a planar arm (see :func:`arm_joint_positions`)."""
    return arm_joint_positions(qpos, link_lengths)[..., -1, :]


def arm_jacobian(qpos: np.ndarray, link_lengths: np.ndarray) -> np.ndarray:
    """Jacobian ``d ee / d qpos`` of the planar arm, shape ``[..., 2, N]``."""
    qpos = np.asarray(qpos, dtype=np.float64)
    phi = np.cumsum(qpos, axis=-1)
    lengths = np.asarray(link_lengths)
    dx = -lengths * np.sin(phi)
    dy = lengths * np.cos(phi)
    # column j sums the contributions of links j..N-1
    jx = np.flip(np.cumsum(np.flip(dx, -1), -1), -1)
    jy = np.flip(np.cumsum(np.flip(dy, -1), -1), -1)
    return np.stack([jx, jy], axis=-2)


def point_box_distance(points: np.ndarray, centers: np.ndarray, half_sizes: np.ndarray) -> np.ndarray:
    """Euclidean distance from points to axis-aligned boxes (0 inside).

    Args:
        points: ``[..., 2]``.
        centers, half_sizes: ``[K, 2]`` (or broadcastable to ``[..., K, 2]``).

    Returns:
        ``[..., K]``.
    """
    delta = np.abs(points[..., None, :] - centers) - half_sizes
    return np.linalg.norm(np.maximum(delta, 0.0), axis=-1)


def segments_hit_boxes(
    start: np.ndarray, end: np.ndarray, centers: np.ndarray, half_sizes: np.ndarray, inflate: float
) -> np.ndarray:
    """Whether segments intersect axis-aligned boxes grown by ``inflate`` on every side.

    A slab test; growing the box (rather than taking the exact Minkowski sum with a disc) is
    slightly conservative at the corners, which is what a planner wants.

    Args:
        start, end: segment end points, ``[..., 2]``.
        centers, half_sizes: ``[K, 2]`` (or broadcastable to ``[..., K, 2]``).
        inflate: metres added to every half size.

    Returns:
        bool ``[..., K]``.
    """
    lo = centers - half_sizes - inflate
    hi = centers + half_sizes + inflate
    # One axis at a time, in place: the same floating-point operations as the textbook form on
    # [..., K, 2] arrays (tests/envs/test_geometry.py keeps it as the reference), 4-5x faster on
    # the C-space grids, where reducing over a last axis of size 2 and the temporaries dominated.
    tmin = tmax = None
    for axis in (0, 1):
        p0 = start[..., axis, None]
        d = end[..., axis, None] - p0
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t1 = (lo[..., axis] - p0) * inv
            t2 = (hi[..., axis] - p0) * inv
        near = np.minimum(t1, t2)  # where the segment's line enters the slab, in units of d
        far = np.maximum(t1, t2, out=t1)  # and leaves it
        parallel = np.abs(d) < 1e-12
        if parallel.any():  # a segment parallel to the slab is inside it everywhere or nowhere
            inside = (p0 >= lo[..., axis]) & (p0 <= hi[..., axis])
            parallel = np.broadcast_to(parallel, near.shape)
            near = np.where(parallel, np.where(inside, -np.inf, np.inf), near)
            far = np.where(parallel, np.where(inside, np.inf, -np.inf), far)
        if tmin is None:
            tmin, tmax = near, far
        else:
            np.maximum(tmin, near, out=tmin)
            np.minimum(tmax, far, out=tmax)
    np.maximum(tmin, 0.0, out=tmin)
    np.minimum(tmax, 1.0, out=tmax)
    return tmax >= tmin
