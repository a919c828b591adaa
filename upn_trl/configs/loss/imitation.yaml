# MSE between the plan and the expert's actions, through the planner (Algorithm 2).
_target_: upn_trl.objectives.ImitationLoss
first_action_weight: 1.0      # the executed action's weight in the mean of the plan's action errors (1: the paper's uniform mean)
pose_weight: 0.0              # auxiliary: read the robot's pose back from f(o_t) and f(o_g) (needs model.pose_decoder=true); 0: off (the paper's)
rollout_pose_weight: 0.0      # auxiliary: read the expert's next poses back from the dynamics' rollout under the expert's actions (needs model.pose_decoder=true); 0: off (the paper's)
consistency_weight: 0.0       # auxiliary: the dynamics under the expert's actions reach f(o_g) (TD-MPC2-style, stop-gradient target); 0: off (the paper's)
metric_weight: 0.0            # auxiliary: pairwise distances between f(o_t), f(o_g) of the batch's frames proportional to their poses' (keeps the latent reward graded far from the goal; needs model.pose_decoder=true); 0: off (the paper's)
metric_reference: pose        # what that term's distances follow: pose (the joint state's pose: joint space for the reacher) | position (the robot's success point: the reacher's end effector; planar tasks)
metric_scale: linear          # how that term compares a pair's distances: linear (their relative sizes; the batch's far pairs dominate) | log (their ratio; near pairs, close to a goal, count alike)
