"""Configuration-space grids: which configurations are free, what is connected, shortest paths.

The privileged experts plan here. The point robot's configuration space is the arena itself
(a 2-D grid over x, y); an N-link reacher's is the N-torus of joint angles (a periodic N-D grid).
A cell is free when the robot, grown by a clearance margin, touches no obstacle box. Shortest
paths are Dijkstra on the grid's lattice graph (scipy.sparse.csgraph), whose structure is built
once per grid shape and re-weighted per task.
"""
from __future__ import annotations

import functools
import itertools

import numpy as np
import scipy.ndimage
import scipy.sparse
import scipy.sparse.csgraph

from upn_trl.envs.geometry import arm_joint_positions, point_box_distance, segments_hit_boxes


def point_cell_centers(arena_half: float, cells: int) -> np.ndarray:
    """Cell-centre coordinates (metres) along one axis of the point robot's grid, ``[cells]``."""
    edges = np.linspace(-arena_half, arena_half, cells + 1)
    return 0.5 * (edges[1:] + edges[:-1])


def point_free_grid(
    centers: np.ndarray, half_sizes: np.ndarray, clearance: float, arena_half: float, cells: int
) -> np.ndarray:
    """Free cells of the point robot: bool ``[cells, cells]`` indexed ``[ix, iy]``.

    Args:
        centers, half_sizes: obstacle boxes ``[K, 2]``.
        clearance: robot radius plus safety margin (metres).
        arena_half: half the arena's inner side (walls at +-arena_half).
        cells: cells per axis.
    """
    axis = point_cell_centers(arena_half, cells)
    points = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1)
    free = (np.abs(points) <= arena_half - clearance).all(-1)
    if len(centers):
        free &= (point_box_distance(points, centers, half_sizes) > clearance).all(-1)
    return free


def arm_cell_angles(cells: int) -> np.ndarray:
    """Joint angle (radians) at each cell centre of one axis of the arm's grid, ``[cells]``."""
    return -np.pi + np.arange(cells) * (2 * np.pi / cells)


def arm_collision_free(
    qpos: np.ndarray, centers: np.ndarray, half_sizes: np.ndarray, link_lengths: np.ndarray,
    clearance: float,
) -> np.ndarray:
    """Whether arm configurations ``[..., N]`` keep every link ``clearance`` away from the boxes."""
    joints = arm_joint_positions(qpos, link_lengths)
    hit = segments_hit_boxes(joints[..., :-1, :], joints[..., 1:, :], centers, half_sizes, clearance)
    return ~hit.any(axis=(-1, -2))


def arm_free_grid(
    centers: np.ndarray, half_sizes: np.ndarray, link_lengths: np.ndarray, clearance: float,
    cells: int,
) -> np.ndarray:
    """Free cells of a planar N-link arm: bool ``[cells] * N`` indexed by joint-angle cells.

    Link k only depends on the first k + 1 angles, so it is tested on a (k + 1)-D grid and
    broadcast: the cost is dominated by the last link on the full grid.
    """
    num_links = len(link_lengths)
    angles = arm_cell_angles(cells)
    free = np.ones((cells,) * num_links, dtype=bool)
    start = np.zeros((2,))
    phi = np.zeros(())
    for k in range(num_links):
        phi = phi[..., None] + angles.reshape((1,) * k + (cells,))
        end = start[..., None, :] + link_lengths[k] * np.stack([np.cos(phi), np.sin(phi)], -1)
        # the link's start only depends on the first k angles: left unbroadcast, the box offsets
        # from it are computed once per start, not once per (start, angle k)
        hit = segments_hit_boxes(start[..., None, :], end, centers, half_sizes, clearance).any(-1)
        free &= ~hit.reshape(hit.shape + (1,) * (num_links - k - 1))
        start = end
    return free


def label_components(free: np.ndarray, periodic: bool) -> np.ndarray:
    """Connected components of the free cells (full connectivity), int ``free.shape``; 0 = blocked.

    With ``periodic`` the grid wraps around on every axis (joint angles), and components that
    meet across a boundary are merged.
    """
    structure = np.ones((3,) * free.ndim, dtype=bool)
    labels, count = scipy.ndimage.label(free, structure=structure)
    if not periodic or count == 0:
        return labels
    parent = np.arange(count + 1)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for axis in range(free.ndim):
        first = np.take(labels, 0, axis=axis)
        last = np.take(labels, -1, axis=axis)
        pairs = np.unique(np.stack([first[(first > 0) & (last > 0)], last[(first > 0) & (last > 0)]], -1), axis=0)
        for a, b in pairs:
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(i) for i in range(count + 1)])
    return roots[labels]


@functools.lru_cache(maxsize=8)
def _lattice(shape: tuple, periodic: bool, max_nonzero: int):
    """CSR lattice graph over a grid: neighbours differ by -1/0/+1 on at most ``max_nonzero`` axes."""
    num_nodes = int(np.prod(shape))
    index = np.indices(shape).reshape(len(shape), -1)
    rows, cols, weights = [], [], []
    for offset in itertools.product((-1, 0, 1), repeat=len(shape)):
        nonzero = sum(o != 0 for o in offset)
        if nonzero == 0 or nonzero > max_nonzero:
            continue
        target = index + np.array(offset)[:, None]
        if periodic:
            keep = np.ones(num_nodes, dtype=bool)
        else:
            keep = ((target >= 0) & (target < np.array(shape)[:, None])).all(0)
        dst = np.ravel_multi_index(tuple(target[:, keep]), shape, mode="wrap")
        rows.append(np.flatnonzero(keep))
        cols.append(dst)
        weights.append(np.full(keep.sum(), np.sqrt(nonzero)))
    graph = scipy.sparse.csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(num_nodes, num_nodes)
    )
    graph.sum_duplicates()
    row_of_entry = np.repeat(np.arange(num_nodes), np.diff(graph.indptr))
    return graph, row_of_entry


def nearest_free_cell(free: np.ndarray, cell: np.ndarray, periodic: bool) -> np.ndarray | None:
    """The free cell closest (in cells) to ``cell``; ``cell`` itself when free; None if none is."""
    cell = np.asarray(cell)
    if free[tuple(cell)]:
        return cell
    candidates = np.argwhere(free)
    if len(candidates) == 0:
        return None
    delta = np.abs(candidates - cell)
    if periodic:
        delta = np.minimum(delta, np.array(free.shape) - delta)
    return candidates[np.argmin((delta ** 2).sum(-1))]


def periodic_edge_midpoints_free(fine_free: np.ndarray, cells: int, max_nonzero: int = 3) -> np.ndarray:
    """Whether each edge of the periodic lattice over ``[cells] * D`` has its midpoint free.

    Args:
        fine_free: bool grid ``[2 * cells] * D`` at twice the resolution, on the same axes (fine
            cell ``2 k`` is coarse cell ``k``; fine cell ``2 k + 1`` lies halfway to ``k + 1``),
            e.g. :func:`arm_free_grid` with ``2 * cells``.
        cells: coarse cells per axis.
        max_nonzero: as in :func:`shortest_path`.

    Returns:
        bool ``[E]``, one per stored entry of the lattice's CSR graph, in its order: what
        :func:`shortest_path` takes as ``edge_free``.
    """
    shape = (cells,) * fine_free.ndim
    if fine_free.shape != tuple(2 * c for c in shape):
        raise ValueError(f"fine_free must have shape {[2 * c for c in shape]}, got {list(fine_free.shape)}")
    return fine_free.ravel()[_edge_midpoint_index(cells, fine_free.ndim, min(max_nonzero, fine_free.ndim))]


@functools.lru_cache(maxsize=4)
def _edge_midpoint_index(cells: int, ndim: int, max_nonzero: int) -> np.ndarray:
    """Flat index into the grid at twice the resolution of each periodic lattice edge's midpoint,
    ``[E]`` in the CSR entries' order (the same for every layout, so kept)."""
    shape = (cells,) * ndim
    graph, row_of_entry = _lattice(shape, True, max_nonzero)
    rows = np.stack(np.unravel_index(row_of_entry, shape))
    cols = np.stack(np.unravel_index(graph.indices, shape))
    step = np.mod(cols - rows + 1, cells) - 1  # -1, 0 or +1 on each axis, across the wrap too
    return np.ravel_multi_index(tuple(np.mod(2 * rows + step, 2 * cells)), (2 * cells,) * ndim)


def shortest_path(
    free: np.ndarray, start: np.ndarray, goal: np.ndarray, periodic: bool, max_nonzero: int = 3,
    edge_free: np.ndarray | None = None,
) -> np.ndarray | None:
    """Shortest lattice path between two cells through free cells (Dijkstra).

    Args:
        free: bool grid.
        start, goal: integer cell indices ``[D]``; snapped to the nearest free cell if blocked.
        periodic: whether the grid wraps around (joint angles).
        max_nonzero: neighbours differ on at most this many axes (3^D - 1 neighbours when
            ``max_nonzero >= D``); lower it to keep high-dimensional lattices small.
        edge_free: optional bool per lattice edge (:func:`periodic_edge_midpoints_free`): an edge
            whose entry is False is not taken even when both its cells are free. On a coarse grid
            a step between two free cells can sweep the robot through an obstacle.

    Returns:
        int array ``[P, D]`` of cells from start to goal, or None when they are disconnected.
    """
    start = nearest_free_cell(free, start, periodic)
    goal = nearest_free_cell(free, goal, periodic)
    if start is None or goal is None:
        return None
    graph, row_of_entry = _lattice(free.shape, periodic, min(max_nonzero, free.ndim))
    flat = free.ravel()
    usable = flat[row_of_entry] & flat[graph.indices]
    if edge_free is not None:
        if edge_free.shape != usable.shape:
            raise ValueError(f"edge_free must hold one entry per lattice edge ({usable.size}), got {edge_free.size}")
        usable &= edge_free
    weighted = graph.copy()
    weighted.data = np.where(usable, graph.data, np.inf)
    goal_node = np.ravel_multi_index(tuple(goal), free.shape)
    start_node = np.ravel_multi_index(tuple(start), free.shape)
    # Distances *to* the goal: run from the goal on the (symmetric) lattice and follow predecessors.
    dist, pred = scipy.sparse.csgraph.dijkstra(
        weighted, directed=True, indices=goal_node, return_predecessors=True
    )
    if not np.isfinite(dist[start_node]):
        return None
    nodes = [start_node]
    while nodes[-1] != goal_node:
        nodes.append(pred[nodes[-1]])
    return np.stack(np.unravel_index(np.array(nodes), free.shape), -1)
