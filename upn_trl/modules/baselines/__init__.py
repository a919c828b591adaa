"""The paper's comparisons on UPN's encoder: the reactive (RIL) and autoregressive (AIL) imitation
policies and the VAE, each a TensorDict module."""

from upn_trl.modules.baselines.ail import AutoregressiveImitationPolicy
from upn_trl.modules.baselines.goal_features import GoalConditionedFeatures
from upn_trl.modules.baselines.ril import ReactiveImitationPolicy
from upn_trl.modules.baselines.vae import VAE, ConvDecoder

__all__ = ["VAE", "AutoregressiveImitationPolicy", "ConvDecoder", "GoalConditionedFeatures", "ReactiveImitationPolicy"]
