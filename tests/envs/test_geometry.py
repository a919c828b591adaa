"""segments_hit_boxes against the textbook slab test it replaced (same floating-point operations)."""
import numpy as np
import pytest

from upn_trl.envs.cspace import arm_free_grid
from upn_trl.envs.geometry import segments_hit_boxes


def reference_segments_hit_boxes(start, end, centers, half_sizes, inflate):
    """The slab test on ``[..., K, 2]`` arrays, both axes at once."""
    p0 = start[..., None, :]
    d = (end - start)[..., None, :]
    lo = centers - half_sizes - inflate
    hi = centers + half_sizes + inflate
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (lo - p0) * inv
        t2 = (hi - p0) * inv
    parallel = np.abs(d) < 1e-12
    inside = (p0 >= lo) & (p0 <= hi)
    tmin_axis = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    tmax_axis = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    tmin = np.maximum(tmin_axis.max(-1), 0.0)
    tmax = np.minimum(tmax_axis.min(-1), 1.0)
    return tmax >= tmin


@pytest.mark.parametrize("dtypes", [(np.float64, np.float64), (np.float32, np.float32), (np.float32, np.float64)])
def test_matches_the_reference_on_grazing_parallel_and_degenerate_segments(dtypes):
    segment_dtype, box_dtype = dtypes
    rng = np.random.default_rng(0)
    for _ in range(100):
        n, k = rng.integers(1, 40), rng.integers(1, 5)
        # coordinates on a 0.1 m lattice, so that segments graze box faces, run along them, are
        # axis-parallel or have zero length
        start = np.round(rng.uniform(-1, 1, (n, 2)), 1).astype(segment_dtype)
        end = np.round(rng.uniform(-1, 1, (n, 2)), 1).astype(segment_dtype)
        end[: n // 4] = start[: n // 4]
        end[n // 4: n // 2, 0] = start[n // 4: n // 2, 0]
        centers = np.round(rng.uniform(-0.5, 0.5, (k, 2)), 1).astype(box_dtype)
        halves = np.round(rng.uniform(0.1, 0.3, (k, 2)), 1).astype(box_dtype)
        inflate = float(rng.choice([0.0, -0.015, 0.02]))
        got = segments_hit_boxes(start, end, centers, halves, inflate)
        assert got.shape == (n, k)
        np.testing.assert_array_equal(got, reference_segments_hit_boxes(start, end, centers, halves, inflate))


def test_matches_the_reference_with_boxes_per_segment():
    rng = np.random.default_rng(1)
    start, end = rng.uniform(-1, 1, (2, 6, 50, 2))
    centers = np.broadcast_to(rng.uniform(-0.5, 0.5, (6, 1, 3, 2)), (6, 50, 3, 2))
    halves = rng.uniform(0.05, 0.2, (3, 2))
    np.testing.assert_array_equal(segments_hit_boxes(start, end, centers, halves, 0.01),
                                  reference_segments_hit_boxes(start, end, centers, halves, 0.01))


def test_a_segment_through_a_box_hits_it_and_one_beside_it_does_not():
    centers, halves = np.array([[0.0, 0.0]]), np.array([[0.1, 0.1]])
    start = np.array([[-1.0, 0.0], [-1.0, 0.5], [-1.0, 0.5]])
    end = np.array([[1.0, 0.0], [1.0, 0.5], [1.0, -0.5]])
    assert segments_hit_boxes(start, end, centers, halves, 0.0)[:, 0].tolist() == [True, False, True]
    # grown by 0.45 m the box reaches the second segment's line
    assert segments_hit_boxes(start, end, centers, halves, 0.45)[:, 0].tolist() == [True, True, True]


def test_the_arm_grid_is_the_one_the_reference_gives(monkeypatch):
    centers = np.array([[0.3, 0.2], [-0.25, -0.3]])
    halves = np.array([[0.05, 0.12], [0.1, 0.04]])
    lengths = np.array([0.2, 0.18, 0.16])
    fast = arm_free_grid(centers, halves, lengths, 0.03, 24)
    monkeypatch.setattr("upn_trl.envs.cspace.segments_hit_boxes", reference_segments_hit_boxes)
    np.testing.assert_array_equal(fast, arm_free_grid(centers, halves, lengths, 0.03, 24))
    assert 0 < fast.mean() < 1
