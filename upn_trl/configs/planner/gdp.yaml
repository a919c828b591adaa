# Gradient-descent planner (Algorithm 1). Paper: 40 updates, horizon 50 (point) / 100 (reacher).
_target_: upn_trl.modules.GDPPlannerModule
planning_horizon: 16          # T: longest sub-sequence trained on, and the MPC plan length
optim_steps: 8                # n_p
step_sizes: [0.5, 0.25]       # 0.5 for the first update, 0.25 after
huber_delta: 0.85
grad_clip: 25.0
warm_start: false
init_scale: 1.0               # initial plan U(-init_scale, init_scale), the paper's U(-1, 1)
restarts: 1                   # when acting (MPC), plans from this many initial plans side by side, the one ending nearest the goal executed; training plans once
restart_scale: 1.0            # the other restarts' initial plans: U(-restart_scale, restart_scale)
# plan_bound (not set: the paper's unconstrained updates, the env clipping what it executes): +planner.plan_bound=1.0 clamps the plan to the action box after each update (projected gradient descent); at test time: python -m upn_trl.evaluate ... plan_bound=1.0
goal_target: absolute         # L_plan's goal: absolute, f(o_g) (the paper's) | relative, f(o_g) - f(o_t) + the rollout of zero actions, so that keeping still at the goal is L_plan's minimum (upn_trl/modules/planners/gdp.py: relative_goal)
learn_step_sizes: false       # true: step_sizes is where a schedule learned with the model starts (Meta-SGD: the outer loss trains each α_i; one per entry, so list optim_steps of them for one per update), saved in the checkpoint (upn_trl/modules/planners/step_sizes.py); the paper's are fixed
impl: fused                   # fused (hand-written inner gradient as C kernels: CPU, the fastest there) | fast (the same as torch ops: any device, the GPU path) | reference (autograd, Algorithm 1 as written); all tested equal
