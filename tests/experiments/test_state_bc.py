"""The privileged state behaviour-cloning diagnostic: its features, a tiny run, its bad input."""
import json

import numpy as np
import pytest

from experiment_support import tiny_experiment
from upn_trl.config_checks import ConfigError
from upn_trl.envs import get_task
from upn_trl.experiments import state_bc


def test_reacher_features_encode_angles_and_the_goal_relative_to_the_arm():
    spec = get_task("reacher3_fovg")
    q, dq, g = np.array([[0.1, 2 * np.pi + 0.2, -0.3]]), np.array([[1.0, 2.0, 3.0]]), np.array([0.5, 0.2, 0.3])
    features = state_bc.state_features(spec, q, dq, g)
    n = spec.num_links
    assert features.shape == (1, 3 * n + 2 * n + 2 * n)
    np.testing.assert_allclose(features[0, :n], np.cos(q[0]), rtol=1e-6)          # joint state first
    np.testing.assert_allclose(features[0, 2 * n:3 * n], dq[0])
    np.testing.assert_allclose(features[0, 3 * n:4 * n], np.cos(g), rtol=1e-6)     # the goal's pose
    np.testing.assert_allclose(features[0, 5 * n:6 * n], np.cos(g - q[0]), rtol=1e-5, atol=1e-6)   # (cos, sin)(g - q)
    np.testing.assert_allclose(features[0, 6 * n:], np.sin(g - q[0]), rtol=1e-5, atol=1e-6)
    raw = state_bc.state_features(spec, q, dq, g, angles="raw", relative=False)
    np.testing.assert_allclose(raw[0], np.concatenate([q[0], dq[0], g]), rtol=1e-6)
    # without the velocities: the pose, the goal's pose, the relative pose, and no dq anywhere
    pose_only = state_bc.state_features(spec, q, dq, g, velocities=False)
    np.testing.assert_allclose(pose_only, np.delete(features, np.s_[2 * n:3 * n], axis=1))
    raw_pose_only = state_bc.state_features(spec, q, dq, g, angles="raw", relative=False, velocities=False)
    np.testing.assert_allclose(raw_pose_only[0], np.concatenate([q[0], g]), rtol=1e-6)


def test_tiny_run_writes_results_and_repeats_with_the_seed(tmp_path):
    def once(out):
        cfg = tiny_experiment("state_bc", out, "task=point_fovg", "data.num_demos=16", "data.num_val_demos=2",
                              f"data.dir={tmp_path / 'data'}", "updates=30", "batch_size=32", "hidden=16",
                              "episodes=4", "max_episode_steps=10", "test_seeds=[0,1]")
        return state_bc.run(cfg)

    first, again = once(tmp_path / "a"), once(tmp_path / "b")
    saved = json.loads((tmp_path / "a" / "results.json").read_text())
    assert set(saved["test_seeds"]) == {"0", "1"} and 0.0 <= saved["success_rate"]["mean"] <= 1.0
    assert saved["pairs"] > 16 and saved["train_loss"][-1][0] == 29
    assert first["test_seeds"] == again["test_seeds"] and first["train_loss"] == again["train_loss"]


def test_bad_settings_are_one_config_error(tmp_path):
    with pytest.raises(ConfigError, match="angles must be one of sincos, raw"):
        state_bc.run(tiny_experiment("state_bc", tmp_path, "angles=degrees"))
    with pytest.raises(ConfigError, match="updates must be a positive integer"):
        state_bc.run(tiny_experiment("state_bc", tmp_path, "updates=0"))
