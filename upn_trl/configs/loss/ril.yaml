# MSE between the RIL's action and the expert's first action of the sampled sub-sequence.
_target_: upn_trl.objectives.ReactiveImitationLoss
pose_weight: 0.0              # auxiliary: read the pose back from f(o_t) and f(o_g) (needs model.pose_decoder=true); 0: off (the paper's)
