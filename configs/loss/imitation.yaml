# MSE between the plan and the expert's actions, through the planner (Algorithm 2).
_target_: upn_trl.objectives.ImitationLoss
first_action_weight: 1.0    # weight of the executed (first) action in the mean; 1 = the paper's uniform mean
