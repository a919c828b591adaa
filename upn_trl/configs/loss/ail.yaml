# MSE between the AIL's unrolled actions and the expert's over each sample's horizon (masked).
_target_: upn_trl.objectives.AutoregressiveImitationLoss
first_action_weight: 1.0      # the first action's weight in the mean of the sequence's action errors (1: the paper's uniform mean; UPN's main job uses 4)
pose_weight: 0.0              # auxiliary: read the pose back from f(o_t) and f(o_g) (needs model.pose_decoder=true); 0: off (the paper's)
