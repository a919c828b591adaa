"""The bank of limbed appearances of the point robot (Srinivas et al. 2018, Appendix "Point Robot to
Ant Transfer": the point robot UPN whose latent distance rewards the ant was trained on point robots
of 40 appearances "made of planar, non-actuated limbs", so that its encoder follows the robot's
centre whatever its shape).

An appearance is 0 to :data:`MAX_LIMBS` straight limbs, capsules from the centre of the robot's
disc outwards, each at its own angle and of its own length, all of one radius. The limbs are
visual only: they collide with nothing and weigh nothing (they are not even in the physics model,
:func:`~upn_trl.envs.simulator.physics_model`), and the point robot does not turn, so an
appearance's angles are the world's. The limbed tasks (``point_fovg_limbs``, ``point_vovg_limbs``,
:mod:`upn_trl.envs.tasks`) record each task's appearance as an index into the bank (the layout's
``robot_appearance``), so that a task's observation and goal image show one appearance and a
dataset's demos render again as they were collected.

The bank is drawn once from :data:`BANK_SEED` (the same everywhere):

* appearance 0 is the ant seen from above at its start pose: four legs in an X, at 45 degrees to
  the axes, reaching :data:`LIMB_REACH`;
* the other 39 have 0, 1, 2, 3, 4 limbs, eight appearances of each count but 4 (seven, plus the
  X), in a shuffled order; their angles are uniform with at least :data:`MIN_LIMB_GAP` between
  neighbours (no two limbs read as one), their lengths uniform, their radius uniform in
  :data:`LIMB_RADIUS_RANGE`.

Sizes. The ant's legs reach ``ANT_REACH / ARENA_SCALE`` = 0.081 point-metres from its torso's
centre (:mod:`upn_trl.envs.ant_tasks`), twice the point robot's radius (0.04): no limb, its
rounded end included, reaches farther (:data:`LIMB_REACH`), so the limbed robot is at most the
ant's size in the image. The ant's legs are 0.0053 point-metres thick in radius, 0.4 px at 84 px,
thinner than the OpenCV renderer can draw to size; the limbs are 0.009 to 0.015 (0.7 to 1.1 px at
84 px), the thinnest the renderer draws true to MuJoCo's at 84 px (``render.POLYGON_GROWTH_PX``).
Each limb sticks out of the disc by at least 0.018 m (1.4 px at 84 px).

Colour: :data:`~upn_trl.envs.scene.LIMB_COLOR`, the ant's legs' (its centre disc stays
``ROBOT_COLOR``, as the ant's torso does): the encoder is to look past exactly the legs it will see
on the ant. One colour for all appearances, not one each, so that what varies is the shape alone.

Examples:
    >>> bank = limb_bank()
    >>> len(bank), int(bank.count[0]), bool(bank.count.max() <= MAX_LIMBS)
    (40, 4, True)
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from upn_trl.envs import scene
from upn_trl.envs.ant_tasks import ANT_REACH, ARENA_SCALE

NUM_APPEARANCES = 40  #: the paper's number of point robot appearances
MAX_LIMBS = 4
BANK_SEED = 20180702  #: the bank's seed: changing it changes every limbed dataset's images
#: farthest a limb (its rounded end included) reaches from the robot's centre: the ant's legs'
LIMB_REACH = ANT_REACH / ARENA_SCALE
LIMB_RADIUS_RANGE = (0.009, 0.015)  #: metres (see the module docstring)
MIN_LIMB_LENGTH = 0.05  #: centre to a limb's end cap's centre: the limb ends >= 0.018 m beyond the disc
MIN_LIMB_GAP = 0.7  #: radians between neighbouring limbs
#: the ant's legs' directions at its start pose (Gymnasium's ant.xml), radians
ANT_LEG_ANGLES = (np.pi / 4, 3 * np.pi / 4, -3 * np.pi / 4, -np.pi / 4)
ANT_LIKE_RADIUS = 0.01  #: appearance 0's limbs: the ant's legs, thickened to a drawable width


@dataclasses.dataclass(frozen=True)
class LimbBank:
    """The appearances, as read-only arrays over the ``A`` appearances.

    Attributes:
        count: int64 ``[A]``, limbs of each appearance (its first ``count`` columns below).
        angle: float64 ``[A, MAX_LIMBS]``, each limb's direction in radians (world frame; 0 where
            there is no limb).
        length: float64 ``[A, MAX_LIMBS]``, metres from the robot's centre to the limb's end cap's
            centre (0 where there is no limb).
        radius: float64 ``[A]``, the limbs' capsule radius in metres.
    """

    count: np.ndarray
    angle: np.ndarray
    length: np.ndarray
    radius: np.ndarray

    def __len__(self) -> int:
        return len(self.count)

    @property
    def present(self) -> np.ndarray:
        """bool ``[A, MAX_LIMBS]``: which columns are limbs."""
        return np.arange(MAX_LIMBS) < self.count[:, None]


def _limb_angles(count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` directions with at least :data:`MIN_LIMB_GAP` between circular neighbours."""
    while True:
        angles = np.sort(rng.uniform(-np.pi, np.pi, count))
        gaps = np.diff(np.r_[angles, angles[:1] + 2 * np.pi])
        if count < 2 or gaps.min() >= MIN_LIMB_GAP:
            return angles


@functools.lru_cache(maxsize=1)
def limb_bank() -> LimbBank:
    """The :data:`NUM_APPEARANCES` appearances, drawn from :data:`BANK_SEED` (see the module docstring)."""
    rng = np.random.default_rng(BANK_SEED)
    counts = np.r_[MAX_LIMBS, rng.permutation(np.arange(NUM_APPEARANCES - 1) % (MAX_LIMBS + 1))]
    angle = np.zeros((NUM_APPEARANCES, MAX_LIMBS))
    length = np.zeros((NUM_APPEARANCES, MAX_LIMBS))
    radius = np.empty(NUM_APPEARANCES)
    radius[0] = ANT_LIKE_RADIUS
    angle[0] = ANT_LEG_ANGLES
    length[0] = LIMB_REACH - ANT_LIKE_RADIUS
    for a in range(1, NUM_APPEARANCES):
        n = int(counts[a])
        radius[a] = rng.uniform(*LIMB_RADIUS_RANGE)
        angle[a, :n] = _limb_angles(n, rng)
        length[a, :n] = rng.uniform(MIN_LIMB_LENGTH, LIMB_REACH - radius[a], n)
    arrays = [counts.astype(np.int64), angle, length, radius]
    for array in arrays:
        array.setflags(write=False)
    return LimbBank(*arrays)


def check_appearance(appearance) -> np.ndarray:
    """``appearance`` (indices into the bank, any shape) as int64, or a ``ValueError`` naming the
    first index outside ``[0, NUM_APPEARANCES)``."""
    index = np.asarray(appearance)
    if not np.issubdtype(index.dtype, np.integer):
        raise ValueError(f"robot_appearance must hold integer indices into the limb bank, got dtype {index.dtype}")
    bad = index[(index < 0) | (index >= NUM_APPEARANCES)]
    if bad.size:
        raise ValueError(f"robot_appearance must be in [0, {NUM_APPEARANCES}), got {int(bad.flat[0])}")
    return index.astype(np.int64)


def layout_appearance(layouts: dict[str, np.ndarray], task: str) -> np.ndarray:
    """The ``robot_appearance`` of a limbed task's layouts (any batch shape), checked; ``task`` names
    the task in the error a layout without one raises."""
    if "robot_appearance" not in layouts:
        raise ValueError(f"{task} draws limbed robots: its layouts need 'robot_appearance' "
                         f"(sample_layouts({task!r}, ...) gives it), got keys {sorted(layouts)}")
    return check_appearance(layouts["robot_appearance"])


def limb_tips(appearance, center: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the limbs of robots at ``center`` end.

    Args:
        appearance: int ``[N]``, each robot's index into :func:`limb_bank`.
        center: ``[N, 2]``, the robots' centres (metres); each limb runs from there to its tip.

    Returns:
        ``tips [N, MAX_LIMBS, 2]`` (centres of the end caps, metres), ``present`` bool
        ``[N, MAX_LIMBS]`` (which are limbs) and ``radius [N]``.

    Examples:
        >>> tips, present, radius = limb_tips([0], np.zeros((1, 2)))
        >>> bool(present.all()), round(float(np.linalg.norm(tips[0, 0]) + radius[0]), 4) == round(LIMB_REACH, 4)
        (True, True)
    """
    bank, index = limb_bank(), check_appearance(appearance)
    direction = np.stack([np.cos(bank.angle[index]), np.sin(bank.angle[index])], -1)
    tips = np.asarray(center, np.float64)[:, None, :] + bank.length[index][..., None] * direction
    return tips, bank.present[index], bank.radius[index]
