# MSE between the plan and the expert's actions, through the planner (Algorithm 2).
_target_: upn_trl.objectives.ImitationLoss
first_action_weight: ${oc.select:trainer.first_action_weight,1.0}   # the executed action's weight in the mean (1: the paper's uniform mean); set by the trainer recipe
