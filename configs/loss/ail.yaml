# MSE between the AIL's unrolled actions and the expert's over each sample's horizon (masked).
_target_: upn_trl.objectives.AutoregressiveImitationLoss
