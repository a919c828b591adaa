"""The expert's configuration-space lattice: edges whose midpoint is blocked are not taken."""
import numpy as np
import pytest

from upn_trl.envs.cspace import arm_free_grid, periodic_edge_midpoints_free, shortest_path


def test_a_blocked_midpoint_sends_the_path_the_other_way_round():
    # a ring of 4 free cells; at twice the resolution, the point halfway from cell 0 to cell 1 is blocked
    free = np.ones(4, dtype=bool)
    fine = np.ones(8, dtype=bool)
    fine[1] = False
    edge_free = periodic_edge_midpoints_free(fine, 4)
    assert edge_free.sum() == edge_free.size - 2  # 0 -> 1 and 1 -> 0
    assert shortest_path(free, np.array([0]), np.array([1]), periodic=True)[:, 0].tolist() == [0, 1]
    around = shortest_path(free, np.array([0]), np.array([1]), periodic=True, edge_free=edge_free)
    assert around[:, 0].tolist() == [0, 3, 2, 1]
    fine[5] = False  # halfway from 2 to 3: now the cells are disconnected
    assert shortest_path(free, np.array([0]), np.array([1]), periodic=True,
                         edge_free=periodic_edge_midpoints_free(fine, 4)) is None


def test_midpoints_of_diagonal_steps_and_across_the_wrap():
    cells = 4
    fine = np.ones((8, 8), dtype=bool)
    fine[7, 1] = False  # halfway between cell (3, 0) and cell (0, 1): across the wrap on axis 0
    edge_free = periodic_edge_midpoints_free(fine, cells, max_nonzero=2)
    free = np.ones((cells, cells), dtype=bool)
    path = shortest_path(free, np.array([3, 0]), np.array([0, 1]), periodic=True, edge_free=edge_free)
    assert len(path) == 3  # two straight steps instead of the blocked diagonal one
    assert len(shortest_path(free, np.array([3, 0]), np.array([0, 1]), periodic=True)) == 2


def test_the_fine_grid_must_have_twice_the_cells():
    with pytest.raises(ValueError, match=r"fine_free must have shape \[8, 8\]"):
        periodic_edge_midpoints_free(np.ones((6, 6), dtype=bool), 4)
    with pytest.raises(ValueError, match="one entry per lattice edge"):
        shortest_path(np.ones(4, dtype=bool), np.array([0]), np.array([1]), periodic=True, edge_free=np.ones(3, dtype=bool))


def test_the_arm_grid_at_twice_the_cells_holds_the_coarse_grid_at_even_indices():
    centers, halves = np.array([[0.22, 0.1], [-0.15, -0.2]]), np.array([[0.065, 0.06], [0.07, 0.05]])
    links = np.full(3, 0.42 / 3)
    coarse = arm_free_grid(centers, halves, links, 0.02, 10)
    fine = arm_free_grid(centers, halves, links, 0.02, 20)
    assert (fine[::2, ::2, ::2] == coarse).mean() > 0.99  # the same angles, up to float rounding on boundaries
