"""PPO on goal-reaching rewards, the pieces ``upn_trl.train_rl`` runs: the env and collector
(:mod:`.envs`), the update and its schedule (:mod:`.ppo`), the evaluation on test tasks
(:mod:`.evaluation`)."""
from upn_trl.rl.envs import POLICY_GOAL_KEYS, build_collector, build_reward, collecting, make_rl_env, policy_input_dims
from upn_trl.rl.evaluation import evaluate_policy, first_episode_end
from upn_trl.rl.ppo import anneal, episode_metrics, ppo_update

__all__ = ["POLICY_GOAL_KEYS", "anneal", "build_collector", "build_reward", "collecting", "episode_metrics", "evaluate_policy",
           "first_episode_end", "make_rl_env", "policy_input_dims", "ppo_update"]
