# MSE between the RIL's action and the expert's first action of the sampled sub-sequence.
_target_: upn_trl.objectives.ReactiveImitationLoss
