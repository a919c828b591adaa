# MSE between the plan and the expert's actions, through the planner (Algorithm 2).
_target_: upn_trl.objectives.ImitationLoss
