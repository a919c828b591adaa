"""Goal-reaching rewards as TorchRL transforms: latent distance (any frozen encoder), spatial distance,
Gymnasium's shaped pushing reward, and the humanoid's decaying "stay on your feet" bonus."""
from upn_trl.rewards.goal_reward import GoalReward
from upn_trl.rewards.latent_distance import REWARD_FORMS, LatentDistanceReward, reward_form
from upn_trl.rewards.spatial import SpatialDistanceReward
from upn_trl.rewards.shaped_push import ShapedPushReward
from upn_trl.rewards.encoders import latent_reward_from_checkpoint, load_feature_encoder
from upn_trl.rewards.upright import StayUprightCurriculum

__all__ = ["GoalReward", "LatentDistanceReward", "REWARD_FORMS", "ShapedPushReward", "SpatialDistanceReward",
           "StayUprightCurriculum", "latent_reward_from_checkpoint", "load_feature_encoder", "reward_form"]
