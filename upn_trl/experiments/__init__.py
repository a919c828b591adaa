"""The paper's experiments as resumable grids of cells: ``python -m upn_trl.experiments.<name>``.

* :mod:`~upn_trl.experiments.data_efficiency`: success vs number of demonstrations (UPN, RIL, AIL, expert);
* :mod:`~upn_trl.experiments.planning_steps`: success vs test-time planning steps for a UPN trained with 40;
* :mod:`~upn_trl.experiments.latent_map`: the latent distance to random final poses, on the arena;
* :mod:`~upn_trl.experiments.plan_fidelity`: what a UPN's plans promise in latent space against what the robot reaches, per number of planning updates;
* :mod:`~upn_trl.experiments.transfer_probe`: whether a point robot's encoder reads the ant (transfer across robots);
* :mod:`~upn_trl.experiments.transfer_rl`: PPO on a transferred reward over training seeds (the ant);
* :mod:`~upn_trl.experiments.rl_table`: PPO on latent-distance rewards, the hard-reacher table.

Each writes one JSON file per finished cell (:mod:`~upn_trl.experiments.grid`), then ``results.json``
and PNG plots in its ``out_dir``; ``python -m upn_trl.report`` gathers them.
"""
