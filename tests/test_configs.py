"""Every top-level training config composes and builds its planner."""

import pytest
from hydra import compose, initialize_config_dir

from upn_trl.builders import build_planner
from upn_trl.config_path import config_dir

TRAIN_CONFIGS = [
    "upn_point", "upn_point_vovg", "upn_reacher", "upn_reacher_vovg", "upn_point_limbs",
    "upn_point_paper", "upn_point_vovg_paper", "upn_reacher_paper", "upn_reacher_vovg_paper", "upn_point_limbs_paper",
]


@pytest.mark.parametrize("name", TRAIN_CONFIGS)
def test_config_composes_and_builds(name):
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name=name)
    planner = build_planner(cfg.model, cfg.planner, task=cfg.env.task, image_size=cfg.env.image_size)
    assert planner.model.action_dim == (2 if cfg.env.task.startswith("point") else 3)
    assert planner.planning_horizon == cfg.planner.planning_horizon
    if name.endswith("_paper"):  # the paper's sizes (supplementary tables)
        assert cfg.env.image_size == 84 and cfg.planner.optim_steps == 40
        assert cfg.trainer.batch_size == 128 and cfg.trainer.lr == 3e-4 and cfg.trainer.total_updates == 1_000_000
        assert cfg.planner.planning_horizon == (50 if "point" in name else 100)
        # and none of the CPU configs' deviations
        assert cfg.planner.init_scale == 1.0 and cfg.loss.first_action_weight == 1.0 and cfg.planner.goal_target == "absolute"
        assert cfg.trainer.ema_decay is None and cfg.trainer.hold_fraction == 0.0
        assert cfg.trainer.lr_schedule == "constant" and cfg.trainer.final_goal_fraction == 0.0
        assert cfg.model.joint_velocities and not cfg.model.pose_decoder
        assert cfg.loss.pose_weight == 0.0 and cfg.loss.rollout_pose_weight == 0.0 and cfg.loss.consistency_weight == 0.0
        assert cfg.loss.metric_weight == 0.0 and cfg.loss.metric_scale == "linear"


@pytest.mark.parametrize("logger", ["csv", "tensorboard", "wandb"])
def test_logger_is_one_config_line(logger, tmp_path, monkeypatch):
    from hydra.utils import instantiate

    monkeypatch.setenv("WANDB_MODE", "offline")
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name="upn_point", overrides=[f"logger={logger}", f"out_dir={tmp_path}"])
    log = instantiate(cfg.logger)
    log.log_scalar("train/loss_imitation", 0.5, step=0)


@pytest.mark.parametrize("model", ["ril", "ail", "vae"])
@pytest.mark.parametrize("name", ["upn_point", "upn_reacher", "upn_reacher_vovg_paper"])
def test_baseline_models_compose_and_build_from_any_training_config(name, model):
    """model=ril|ail|vae swaps out the UPN's recipe (upn_reacher's model=upn_pose_aux with it) for
    the baseline's own, and the loss builds from what is left."""
    from hydra.utils import instantiate

    from upn_trl.builders import build_policy
    from upn_trl.config_checks import validate_train_config

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name=name, overrides=[f"model={model}"])
    validate_train_config(cfg)
    policy = build_policy(cfg.model, cfg.planner, task=cfg.env.task, image_size=cfg.env.image_size)
    assert policy.short_name == model and policy.image_size == cfg.env.image_size
    assert "rollout_pose_weight" not in cfg.loss
    instantiate(cfg.loss, policy)


def test_the_reacher_recipe_reads_the_pose_without_velocities_and_trains_both_pose_read_outs():
    from hydra.utils import instantiate

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name="upn_reacher")
    planner = build_planner(cfg.model, cfg.planner, task=cfg.env.task, image_size=cfg.env.image_size)
    assert planner.model.projection.pose_dim == 6 and planner.model.pose_decoder is not None  # (cos q, sin q) of 3 hinges
    loss = instantiate(cfg.loss, planner)
    assert loss.pose_weight == 1.0 and loss.rollout_pose_weight == 1.0 and loss.first_action_weight == 50.0


@pytest.mark.parametrize("name", ["data_efficiency", "data_efficiency_full", "data_efficiency_full_equal_time",
                                  "data_efficiency_full_point_vovg", "data_efficiency_full_point_vovg_equal_time",
                                  "data_efficiency_paper", "planning_steps",
                                  "planning_steps_paper", "latent_map", "plan_fidelity"])
def test_experiment_configs_compose_and_pass_their_checks(name):
    from upn_trl import config_checks

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name=f"experiments/{name}")
    runner = "data_efficiency" if name.startswith("data_efficiency") else name.removesuffix("_paper")
    getattr(config_checks, f"validate_{runner}_config")(cfg)
    if name == "data_efficiency_full":  # each task's main-job budget, equal for every method, on fixed threads
        from upn_trl.experiments import data_efficiency

        for task, updates in (("point_fovg", 9000), ("point_vovg", 12000)):
            cells = {m: data_efficiency.method_cell(cfg, task, m, 300, 1)[1] for m in ("upn", "ril", "ail")}
            assert {m: c.trainer.total_updates for m, c in cells.items()} == dict.fromkeys(cells, updates)
            assert all(c.trainer.num_threads == cfg.num_threads and not c.trainer.adapt_threads for c in cells.values())
            assert cells["ail"].loss.first_action_weight == cells["upn"].loss.first_action_weight == 4.0
    if name == "data_efficiency_full_point_vovg":  # data_efficiency_full's point VOVG cells, in a folder of their own
        from upn_trl.experiments import data_efficiency

        assert list(cfg.tasks) == ["point_vovg"] and cfg.out_dir.endswith("/data_efficiency_full_point_vovg")
        _, upn = data_efficiency.method_cell(cfg, "point_vovg", "upn", 3000, 0)
        assert upn.trainer.total_updates == 12000 and upn.env.task == "point_vovg"
    if name == "data_efficiency_full_equal_time":  # the baselines get UPN's training time in updates
        from upn_trl.experiments import data_efficiency

        cells = {m: data_efficiency.method_cell(cfg, "point_fovg", m, 300, 1)[1] for m in ("upn", "ril", "ail")}
        assert [cells[m].trainer.total_updates for m in ("upn", "ril", "ail")] == [9000, 18700, 16250]
    if name == "data_efficiency_full_point_vovg_equal_time":  # the same on point VOVG, its UPN cells shared with the equal-updates grid
        from upn_trl.experiments import data_efficiency

        cells = {m: data_efficiency.method_cell(cfg, "point_vovg", m, 1000, 0) for m in ("upn", "ril", "ail")}
        assert [cells[m][1].trainer.total_updates for m in ("upn", "ril", "ail")] == [12000, 22100, 22900]
        with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
            equal_updates = compose(config_name="experiments/data_efficiency_full_point_vovg")
        assert cells["upn"][0].key == data_efficiency.method_cell(equal_updates, "point_vovg", "upn", 1000, 0)[0].key
        assert cells["ril"][0].key != data_efficiency.method_cell(equal_updates, "point_vovg", "ril", 1000, 0)[0].key
    if name.endswith("_paper"):  # the paper's sizes (supplementary, "Hyperparameters for Imitation Learning Tasks")
        from upn_trl.experiments import data_efficiency, planning_steps

        if name.startswith("data"):
            assert {task: max(sizes) for task, sizes in cfg.num_demos.items()} == {
                "point_fovg": 10000, "point_vovg": 20000, "reacher3_fovg": 20000, "reacher3_vovg": 40000}
            _, upn = data_efficiency.method_cell(cfg, "reacher3_vovg", "upn", 40000, 0)
            _, ril = data_efficiency.method_cell(cfg, "reacher3_vovg", "ril", 40000, 0)
            assert ril.trainer.curriculum_updates == 0 and upn.trainer.curriculum_updates == 300_000
        else:
            assert cfg.task == "reacher3_vovg" and list(cfg.num_demos) == [20000, 40000] and 160 in cfg.test_plan_steps
            upn = planning_steps.cell_train_config(cfg, 20000, 0, "x")
        assert upn.trainer.total_updates == 1_000_000 and upn.trainer.batch_size == 128 and upn.env.image_size == 84
        assert upn.planner.optim_steps == 40 and upn.planner.planning_horizon == 100


def test_report_config_composes_and_passes_its_checks():
    from upn_trl.config_checks import validate_report_config

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name="report")
    validate_report_config(cfg)
    assert list(cfg.sections) == ["data_efficiency", "data_efficiency_equal_updates", "data_efficiency_full",
                                  "data_efficiency_full_point_vovg", "data_efficiency_full_point_vovg_equal_time", "planning_steps", "plan_fidelity",
                                  "latent_map",
                                  "transfer_probe", "transfer_rl", "transfer_push", "transfer_push_long", "transfer_reacher5", "transfer_humanoid", "push_probe",
                                  "rl_table"]
