# TorchRL's CEMPlanner on a trained UPN's latent model, for test time only (it has no gradient to
# train through): python -m upn_trl.evaluate checkpoint=<ckpt> planner=cem
# Keys left null take the checkpoint's own planner's value (the horizon and Huber delta it was
# trained with; optim_steps: its updates, or plan_steps=).
_target_: upn_trl.modules.planners.latent_cem_policy
planning_horizon: null        # T
optim_steps: null             # CEM iterations
num_candidates: 256           # action sequences sampled per iteration
top_k: 32                     # the best ones the next distribution is fitted to
huber_delta: null             # of the reward -Huber(latent, goal latent), the distance GDP minimises
goal_target: absolute         # the goal latent of that reward: absolute, f(o_g) | relative (gdp.yaml's); a checkpoint trained with goal_target=... always plans to its own
