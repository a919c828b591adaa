"""The "stay on your feet" curriculum of the paper's humanoid (Sec. 5.4, after Bansal et al. 2017,
"Emergent Complexity via Multi-Agent Competition"): a bonus for every step the robot is still up,
decaying to nothing over the first part of training, added to the reward the policy learns from.

The paper: terminating episodes on falls was not enough for the humanoid, which then learnt to lean
on the side walls to stay up instead of following the UPN's reward; a decaying bonus for staying on
its feet, combined with that reward, gave shortest-path locomotion. The bonus is a function of how
far training has come, which only the learner knows, so this transform is applied by
``upn_trl.train_rl`` to each collected batch (``reward.curriculum``), as a replay buffer applies its
transforms, after the env's own transforms wrote the latent reward.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.envs import Transform


class StayUprightCurriculum(Transform):
    """``r <- r + w(n) * bonus * (1 - terminated)`` on a batch's ``("next", reward)``, with
    ``w(n) = max(0, 1 - n / decay_frames)`` after ``n`` env steps of training (:meth:`set_frames`).

    Args:
        bonus: the bonus per step the robot is up, at the start of training.
        decay_frames: env steps of training over which the bonus falls linearly to 0.
        reward_key, terminated_key: the batch's keys (the env's step outputs are under ``"next"``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> batch = TensorDict({"next": {"reward": torch.zeros(3, 1), "terminated": torch.tensor([[False], [True], [False]])}}, [3])
        >>> curriculum = StayUprightCurriculum(bonus=2.0, decay_frames=100)
        >>> curriculum.set_frames(50)
        >>> curriculum(batch)["next", "reward"].squeeze(-1).tolist()
        [1.0, 0.0, 1.0]
    """

    def __init__(self, bonus: float = 1.0, decay_frames: int = 1_000_000, *,
                 reward_key: NestedKey = ("next", "reward"), terminated_key: NestedKey = ("next", "terminated")):
        super().__init__(in_keys=[reward_key, terminated_key], out_keys=[reward_key])
        if not bonus >= 0:
            raise ValueError(f"bonus={bonus}: must be >= 0")
        if int(decay_frames) < 1:
            raise ValueError(f"decay_frames={decay_frames}: must be >= 1")
        self.bonus, self.decay_frames = float(bonus), int(decay_frames)
        self.reward_key, self.terminated_key = reward_key, terminated_key
        self.frames = 0

    def set_frames(self, frames: int) -> None:
        """Training has collected ``frames`` env steps before the batch this transform is applied to next."""
        self.frames = int(frames)

    @property
    def weight(self) -> float:
        """``w(n)``: 1 at the start of training, 0 from ``decay_frames`` on."""
        return max(0.0, 1.0 - self.frames / self.decay_frames)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        reward = tensordict.get(self.reward_key)
        up = (~tensordict.get(self.terminated_key)).to(reward.dtype)
        tensordict.set(self.reward_key, reward + self.weight * self.bonus * up)
        return tensordict

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError("StayUprightCurriculum is applied to collected batches by the learner "
                           "(reward.curriculum), not inside an env: its weight follows training's progress")
