"""GDP as a TorchRL MPC planner."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.modules.planners import MPCPlannerBase

from upn_trl.modules.planners.fast import gdp_plan_fast, gdp_plan_fused
from upn_trl.modules.planners.fast.gdp_fast import fused_kernels_or_none
from upn_trl.modules.planners.gdp import GOAL_TARGETS, gdp_plan, horizon_mask, planning_goal, planning_loss, rollout_latent
from upn_trl.modules.planners.latent_env import LatentPlanningEnv
from upn_trl.modules.planners.step_sizes import MODEL_ATTRIBUTE, learned_step_sizes
from upn_trl.modules.upn import UPN

#: Implementations of Algorithm 1 selectable by ``GDPPlannerModule(impl=...)`` (``planner.impl``).
PLAN_IMPLS = {"reference": gdp_plan, "fast": gdp_plan_fast, "fused": gdp_plan_fused}

#: GDP arguments that ``python -m upn_trl.evaluate`` overrides by a top-level key of the same name
#: (null: the planner's own value); a planner without the argument refuses the key.
EVALUATE_OVERRIDES = ("impl", "restarts", "plan_bound")

#: GDP arguments a model is trained for: ``python -m upn_trl.evaluate planner=gdp`` takes them from the
#: checkpoint's planner, not from the planner config it names.
TRAINED_KEYS = ("goal_target", "learn_step_sizes")


class GDPPlannerModule(MPCPlannerBase):
    """Gradient-descent planner of UPN (Algorithm 1) as an :class:`MPCPlannerBase`.

    ``forward(tensordict)`` reads ``pixels``, ``goal_pixels`` and ``joint_state``, plans
    ``planning_horizon`` actions with ``optim_steps`` gradient updates in the UPN latent space,
    writes the first action to ``action`` (MPC: execute it, then re-plan) and the whole plan to
    ``plan``. With ``warm_start=True`` a ``plan`` already in the tensordict (from the previous
    step of an ``env.rollout``) is shifted by one step and used as the initial plan.

    The functional core :meth:`plan` works on latents and accepts any dynamics module, so it is
    also what :class:`~upn_trl.objectives.ImitationLoss` differentiates through: the planner is a
    :class:`~upn_trl.modules.planners.protocol.Planner` (``model``, ``huber_delta``, ``plan``).

    Argument names follow TorchRL's ``CEMPlanner`` (``planning_horizon``, ``optim_steps``,
    ``action_key``) so that ``planner=cem`` is a one-line swap.

    Args:
        model (UPN): the latent model planned with: encoder, projection and dynamics (the module
            training changes and a checkpoint stores).
        planning_horizon (int): T, the plan length (50 point robot, 100 reacher in the paper).
        optim_steps (int): n_p, plan updates (40).
        step_sizes: α schedule (0.5 for the first update, 0.25 after); with ``learn_step_sizes``,
            where the learned schedule starts.
        huber_delta (float): 0.85.
        grad_clip (float): clip-by-value limit on the plan gradient (25).
        warm_start (bool): initialise from the previous plan shifted by one step.
        impl (str): how Algorithm 1 runs, all tested equal: ``"reference"``
            (:func:`~upn_trl.modules.planners.gdp.gdp_plan`, autograd, the readable transcription),
            ``"fast"`` (:func:`~upn_trl.modules.planners.fast.gdp_plan_fast`: a hand-written inner
            gradient as torch ops, on any device: the GPU path) or ``"fused"``
            (:func:`~upn_trl.modules.planners.fast.gdp_plan_fused`: the same as fused C kernels,
            the fastest on a CPU; CPU tensors only (others: a ValueError). The kernels are built
            here with the system C compiler, once per machine; without one, ``fused`` warns once
            and runs ``fast``'s torch ops).
        init_scale (float): initial plans are ``U(-init_scale, init_scale)``; the paper's is 1.
        restarts (int): plans optimised side by side from different initial plans when acting
            (:meth:`full_plan`; training plans once); the one whose rollout ends nearest the goal
            latent is executed. The first starts as above, the others from
            ``U(-restart_scale, restart_scale)``. 1: the paper's single plan.
        restart_scale (float): the spread of the other restarts' initial plans.
        plan_bound (float or None): clamp the plan to ``[-plan_bound, plan_bound]`` after each update
            (projected gradient descent; 1.0 is the envs' action box). None: the paper's unconstrained
            updates, whose out-of-box actions the env clips when it executes them.
        goal_target (str): what L_plan compares the plan's last latent with (:meth:`planning_goal`):
            ``"absolute"``, the goal image's encoding f(o_g) (the paper's); ``"relative"``,
            :func:`~upn_trl.modules.planners.gdp.relative_goal`, whose minimum at the goal is to
            keep still. A model is trained for one; plan with the one it was trained with.
        learn_step_sizes (bool): learn the ``step_sizes`` schedule with the model (Meta-SGD; the
            paper's is fixed): the planner plans with the model's
            :class:`~upn_trl.modules.planners.step_sizes.PlanStepSizes` (``model.plan_step_sizes``,
            added from ``step_sizes`` where the model has none), so the schedule is trained, saved
            and loaded with the weights. One value per entry of ``step_sizes``: list eight for one
            per update of an 8-update plan.
        action_key, plan_key, pixels_key, goal_pixels_key, joint_state_key: tensordict keys.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> model = UPN(image_size=48, joint_state_dim=4, action_dim=2)
        >>> planner = GDPPlannerModule(model, planning_horizon=5, optim_steps=3)
        >>> td = TensorDict({"pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
        ...                  "goal_pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
        ...                  "joint_state": torch.zeros(2, 4)}, [2])
        >>> planner(td)["action"].shape
        torch.Size([2, 2])
    """

    short_name = "gdp"  # result keys and file names (``upn_trl.builders.planner_name``)

    def __init__(
        self,
        model: UPN,
        planning_horizon: int = 50,
        optim_steps: int = 40,
        step_sizes: Sequence[float] = (0.5, 0.25),
        huber_delta: float = 0.85,
        grad_clip: float = 25.0,
        warm_start: bool = False,
        impl: str = "reference",
        init_scale: float = 1.0,
        restarts: int = 1,
        restart_scale: float = 1.0,
        plan_bound: float | None = None,
        goal_target: str = "absolute",
        learn_step_sizes: bool = False,
        action_key: str = "action",
        plan_key: str = "plan",
        pixels_key: str = "pixels",
        goal_pixels_key: str = "goal_pixels",
        joint_state_key: str = "joint_state",
    ):
        if planning_horizon < 1:
            raise ValueError(f"planning_horizon must be >= 1, got {planning_horizon}")
        if optim_steps < 0:
            raise ValueError(f"optim_steps must be >= 0, got {optim_steps}")
        if not step_sizes or any(s <= 0 for s in step_sizes):
            raise ValueError(f"step_sizes must be a non-empty list of positive numbers, got {list(step_sizes)}")
        if init_scale < 0:
            raise ValueError(f"init_scale must be >= 0, got {init_scale}")
        if restarts < 1:
            raise ValueError(f"restarts must be >= 1, got {restarts}")
        if restart_scale < 0:
            raise ValueError(f"restart_scale must be >= 0, got {restart_scale}")
        if plan_bound is not None and plan_bound <= 0:
            raise ValueError(f"plan_bound must be > 0 or None, got {plan_bound}")
        if goal_target not in GOAL_TARGETS:
            raise ValueError(f"goal_target must be one of {list(GOAL_TARGETS)}, got {goal_target!r}")
        if impl not in PLAN_IMPLS:
            raise ValueError(f"planner impl must be one of {sorted(PLAN_IMPLS)}, got {impl!r}")
        if impl == "fused":
            fused_kernels_or_none()  # built (or found in the cache) now, not inside the first plan
        # the latent model as MPCPlannerBase's env (its action spec projects the first action), on
        # the model's device
        env = LatentPlanningEnv(model.dynamics, model.latent_dim, model.action_dim, huber_delta)
        super().__init__(env, action_key=action_key)
        self.model = model
        self.planning_horizon = planning_horizon
        self.optim_steps = optim_steps
        self.step_sizes = tuple(float(s) for s in step_sizes)
        self.huber_delta = huber_delta
        self.grad_clip = grad_clip
        self.warm_start = warm_start
        self.impl = impl
        self.init_scale = float(init_scale)
        self.restarts = int(restarts)
        self.restart_scale = float(restart_scale)
        self.plan_bound = None if plan_bound is None else float(plan_bound)
        self.goal_target = goal_target
        self.learn_step_sizes = bool(learn_step_sizes)
        if self.learn_step_sizes:
            learned_step_sizes(model, self.step_sizes)
        self.plan_key = plan_key
        self.pixels_key, self.goal_pixels_key, self.joint_state_key = pixels_key, goal_pixels_key, joint_state_key
        # MPCPlannerBase reads the latent env's observation keys; GDP reads images.
        self.in_keys = [pixels_key, goal_pixels_key, joint_state_key]
        self.out_keys = [action_key, plan_key]

    def to(self, *args, **kwargs):
        """``nn.Module.to``, and the latent env's specs and state along with the weights: module
        moves do not call a child env's own ``to``, so without this the env's action spec (which
        projects the first action) would stay on the device the planner was built on."""
        device = torch._C._nn._parse_to(*args, **kwargs)[0]
        super().to(*args, **kwargs)
        if device is not None:
            self.env.to(device)
        return self

    def initial_plan(self, batch_size: int, plan_length: int, *, like: torch.Tensor, generator=None,
                     scale: float | None = None) -> torch.Tensor:
        """The paper's element-wise ``U(-1, 1)`` initial plan, ``[B, T, A]``, scaled by ``scale``
        (default ``init_scale``; 0: every plan starts at zero actions)."""
        shape = (batch_size, plan_length, self.model.action_dim)
        scale = self.init_scale if scale is None else scale
        return (torch.rand(shape, generator=generator, device=like.device, dtype=like.dtype) * 2 - 1) * scale

    def schedule(self, *, differentiable: bool = False):
        """The step sizes the plan updates take: the fixed ``step_sizes``, or the model's learned
        ones (``learn_step_sizes``), as a tensor the outer loss differentiates through when
        ``differentiable`` (training), as numbers otherwise (acting)."""
        if not self.learn_step_sizes:
            return self.step_sizes
        sizes = getattr(self.model, MODEL_ATTRIBUTE)()
        return sizes if differentiable else tuple(sizes.tolist())

    def planning_goal(self, x0: torch.Tensor, x_goal: torch.Tensor, start_features: torch.Tensor, *,
                      horizon: int | torch.Tensor, plan_length: int | None = None) -> torch.Tensor:
        """The latent :meth:`plan` is to reach, ``[B, D]``, from the start latent ``x0``, the goal
        image's encoding ``x_goal`` and the current image's ``start_features`` (f(o_t), before the
        embodiment projection): ``x_goal`` itself (``goal_target="absolute"``) or
        :func:`~upn_trl.modules.planners.gdp.relative_goal` over ``horizon`` (``plan_length``: T,
        default the largest horizon). Training and acting both pass it to :meth:`plan`."""
        return planning_goal(self.goal_target, self.model.dynamics, x0, x_goal, start_features,
                             horizon=horizon, action_dim=self.model.action_dim, plan_length=plan_length)

    def plan(
        self,
        x0: torch.Tensor,
        x_goal: torch.Tensor,
        *,
        horizon: int | torch.Tensor,
        num_steps: int | None = None,
        init_plan: torch.Tensor | None = None,
        create_graph: bool = False,
        plan_length: int | None = None,
        return_losses: bool = False,
    ):
        """Plans from latent ``x0`` [B, D] to ``x_goal`` [B, D] (see :func:`gdp_plan`).

        Args:
            horizon: int, or LongTensor [B] of per-sample horizons (the paper's dynamic horizon).
            num_steps: plan updates; ``optim_steps`` by default.
            init_plan: ``[B, T, A]``; ``U(-1, 1)`` by default.
            create_graph: differentiate through the planning (training).
            plan_length: T when ``init_plan`` is not given (default: the largest horizon).

        Returns:
            ``[B, T, A]`` (and ``[num_steps, B]`` planning losses with ``return_losses``).
        """
        if init_plan is None:
            if plan_length is None:
                plan_length = int(torch.as_tensor(horizon).max())
            init_plan = self.initial_plan(x0.shape[0], plan_length, like=x0)
        return PLAN_IMPLS[self.impl](
            self.model.dynamics,
            x0,
            x_goal,
            init_plan,
            horizon=horizon,
            num_steps=self.optim_steps if num_steps is None else num_steps,
            step_sizes=self.schedule(differentiable=create_graph),
            huber_delta=self.huber_delta,
            grad_clip=self.grad_clip,
            create_graph=create_graph,
            return_losses=return_losses,
            plan_bound=self.plan_bound,
        )

    def _warm_start_plan(self, tensordict: TensorDictBase, batch_size: int, like: torch.Tensor):
        previous = tensordict.get(self.plan_key, None) if self.warm_start else None
        if previous is None or previous.shape[-2] != self.planning_horizon:
            return None
        previous = previous.reshape(batch_size, self.planning_horizon, -1).to(like)
        fresh_last = self.initial_plan(batch_size, 1, like=like)
        return torch.cat([previous[:, 1:], fresh_last], dim=1)

    def full_plan(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Encodes the observations of ``tensordict`` and returns the whole plan ``[*B, T, A]``."""
        batch_shape = tensordict.get(self.pixels_key).shape[:-3]
        with torch.no_grad():
            x0, x_goal, features = self.model.encode_with_features(*(tensordict.get(key) for key in self.in_keys))
            x0, x_goal, features = (x.reshape(-1, x.shape[-1]) for x in (x0, x_goal, features))
            x_goal = self.planning_goal(x0, x_goal, features, horizon=self.planning_horizon)
        init_plan = self._warm_start_plan(tensordict, x0.shape[0], x0)
        if self.restarts > 1:
            plan = self._plan_with_restarts(x0, x_goal, init_plan)
        else:
            plan = self.plan(x0, x_goal, horizon=self.planning_horizon, init_plan=init_plan,
                             plan_length=self.planning_horizon)
        return plan.reshape(*batch_shape, self.planning_horizon, -1)

    def _plan_with_restarts(self, x0: torch.Tensor, x_goal: torch.Tensor, init_plan: torch.Tensor | None) -> torch.Tensor:
        """Plans ``restarts`` times side by side (one batch) and keeps, per sample, the plan whose
        rollout ends nearest ``x_goal``: gradient descent from one initial plan can stall in front
        of an obstacle, where another reaches around it."""
        batch, horizon, k = x0.shape[0], self.planning_horizon, self.restarts
        first = init_plan if init_plan is not None else self.initial_plan(batch, horizon, like=x0)
        others = self.initial_plan(batch * (k - 1), horizon, like=x0, scale=self.restart_scale)
        init_plans = torch.cat([first, others])  # restart-major: row r * B + b
        x0_all, goal_all = x0.repeat(k, 1), x_goal.repeat(k, 1)
        plans = self.plan(x0_all, goal_all, horizon=horizon, init_plan=init_plans)
        with torch.no_grad():
            mask = horizon_mask(horizon, horizon, batch * k, device=x0.device)
            losses = planning_loss(rollout_latent(self.model.dynamics, x0_all, plans, mask), goal_all, self.huber_delta)
        best = losses.reshape(k, batch).argmin(0)
        return plans.reshape(k, batch, horizon, -1)[best, torch.arange(batch, device=x0.device)]

    def planning(self, tensordict: TensorDictBase) -> torch.Tensor:
        plan = self.full_plan(tensordict)
        tensordict.set(self.plan_key, plan)
        return plan[..., 0, :]

    def forward(self, tensordict: TensorDictBase, tensordict_out: TensorDictBase | None = None, **kwargs):
        action = self.action_spec.project(self.planning(tensordict))
        tensordict.set(self.action_key, action)
        return tensordict
