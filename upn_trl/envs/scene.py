"""What the planar scenes are made of: arena geometry, object sizes and colours.

Both renderers (OpenCV, :mod:`upn_trl.envs.render`; MuJoCo, :mod:`upn_trl.envs.mujoco_render`)
and the MJCF builder (:mod:`upn_trl.envs.mjcf`) read these, so the two images agree.

The camera looks straight down (orthographic) at the square ``[-VIEW_HALF, VIEW_HALF]^2``;
image row 0 is the top edge (``y = +VIEW_HALF``), column 0 the left edge (``x = -VIEW_HALF``).
Draw order from bottom to top, which is also the height order in MuJoCo: floor, distractors,
goal marker, walls and obstacles, robot (links, then the end-effector tip; a limbed point robot's
limbs, then its centre disc, :mod:`upn_trl.envs.limbs`). The limbs are visual only and may lie over
a wall or an obstacle, so they are drawn above both, as the rest of the robot is.
"""
from __future__ import annotations

ARENA_HALF = 0.5  #: walls' inner faces at x, y = +-ARENA_HALF (a 1 m x 1 m arena)
WALL_THICKNESS = 0.05
VIEW_HALF = ARENA_HALF + WALL_THICKNESS  #: the image shows the arena and its walls

POINT_RADIUS = 0.04  #: the point robot is a sphere
LINK_RADIUS = 0.018  #: reacher links are capsules
TIP_RADIUS = 0.025  #: the reacher's end-effector is a sphere at the end of the last link
BASE_RADIUS = 0.03  #: the reacher's base disc
REACH = 0.42  #: total length of the reacher's links, split evenly
GOAL_MARKER_RADIUS = 0.035

# Heights (MuJoCo z) that realise the draw order in the top-down camera.
BODY_Z = 0.05  #: point robot centre and reacher link axis
OBSTACLE_HEIGHT = 0.1  #: walls and obstacle boxes span z in [0, OBSTACLE_HEIGHT]
DISTRACTOR_Z = 0.001
GOAL_MARKER_Z = 0.003
FLAT_HALF_HEIGHT = 0.001  #: distractors and the goal marker are flat discs
#: a limbed point robot's limb axes (MuJoCo's rendering model only): above the obstacles' tops,
#: where the camera sees a limb that lies over one; the limbs' capsules are <= 0.015 m thick in radius
LIMB_Z = OBSTACLE_HEIGHT + 0.02
#: a limbed point robot's centre: a flat disc above its limbs (its sphere lies below them)
ROBOT_DISC_Z = LIMB_Z + 0.02

# Colours, RGB uint8.
BACKGROUND_COLOR = (240, 240, 240)
WALL_COLOR = (110, 130, 175)
OBSTACLE_COLOR = (45, 45, 45)
ROBOT_COLOR = (30, 90, 220)
TIP_COLOR = (250, 120, 0)
#: the ant's legs keep Gymnasium's ant colour (rgba 0.8 0.6 0.4); its torso is ``ROBOT_COLOR``, the
#: point robot's, the one shape the point robot's encoder has learnt to follow
ANT_LEG_COLOR = (204, 153, 102)
#: a limbed point robot's limbs (:mod:`upn_trl.envs.limbs`) are the ant's legs' colour: what its
#: encoder learns to look past is what it will see on the ant
LIMB_COLOR = ANT_LEG_COLOR
#: goal marker and distractor colours: each task draws its goal colour from here and its
#: distractors from the rest
PALETTE = (
    (220, 30, 30),
    (30, 170, 60),
    (200, 40, 200),
    (230, 200, 20),
    (20, 200, 200),
    (140, 80, 30),
)
