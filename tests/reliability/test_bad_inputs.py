"""Bad configs and inputs: one ``error:`` line naming the key or file, exit status 2, for every CLI."""
from __future__ import annotations

import shutil

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf import OmegaConf

from reliability_support import TINY, call_main, compose_train, run_clis
from upn_trl.builders import build_planner
from upn_trl.checkpoint import save_checkpoint
from upn_trl.cli import one_line
from upn_trl.config_checks import ConfigError, validate_collect_config, validate_evaluate_config, validate_train_config
from upn_trl.collect import main as collect_main
from upn_trl.config_path import CONFIG_DIR, config_dir
from upn_trl.evaluate import main as evaluate_main
from upn_trl.experiments.data_efficiency import main as data_efficiency_main
from upn_trl.experiments.latent_map import main as latent_map_main
from upn_trl.experiments.planning_steps import main as planning_steps_main
from upn_trl.report import main as report_main
from upn_trl.train import main as train_main
from upn_trl.train_rl import main as train_rl_main


def _compose(name, *overrides):
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose(name, overrides=list(overrides))


# ---------------------------------------------------------------- the checks, in process (fast)

@pytest.mark.parametrize("name", sorted(p.stem for p in CONFIG_DIR.glob("upn_*.yaml")))
def test_shipped_train_configs_pass(name):
    validate_train_config(_compose(name))


@pytest.mark.parametrize("name", sorted(p.stem for p in CONFIG_DIR.glob("collect_*.yaml")))
def test_shipped_collect_configs_pass(name):
    validate_collect_config(_compose(name))


def test_shipped_evaluate_config_passes():
    validate_evaluate_config(_compose("evaluate", "checkpoint=outputs/x/checkpoints/best"))


@pytest.mark.parametrize(
    "override, message",
    [
        ("planner.planning_horizon=0", "planner.planning_horizon=0: must be >= 1"),
        ("planner.optim_steps=0", "planner.optim_steps=0: must be >= 1"),
        ("planner.planning_horizon=51", "planner.planning_horizon=51: longer than an episode of point_fovg (50 steps, "
                                        "the demonstrations' length)"),
        ("planner.step_sizes=[0.5,-0.25]", "planner.step_sizes=[0.5, -0.25]: expected a non-empty list of positive"),
        ("planner.step_sizes=[]", "planner.step_sizes=[]: expected a non-empty list"),
        ("planner.huber_delta=0", "planner.huber_delta=0: must be > 0"),
        ("planner.impl=slow", "planner.impl='slow': must be one of"),
        ("planner.goal_target=nearest", "planner.goal_target='nearest': must be one of 'absolute', 'relative'"),
        ("planner.learn_step_sizes=2", "planner.learn_step_sizes=2: expected true or false"),
        ("env.image_size=43", "env.image_size=43: must be >= 44"),
        ("env.image_size=64.0", "env.image_size=64.0; Value '64.0' of type 'float' could not be converted to Integer"),
        ("env.task=point_xyz", "env.task='point_xyz': unknown task; known tasks: point_fovg"),
        ("env.renderer=vulkan", "env.renderer='vulkan': must be one of 'opencv', 'mujoco'"),
        ("trainer.batch_size=0", "trainer.batch_size=0: must be >= 1"),
        ("trainer.batch_size=abc", "trainer.batch_size=abc; Value 'abc' of type 'str' could not be converted to Integer"),
        ("trainer.batch_size=true", "trainer.batch_size=true; Value 'True' of type 'bool' could not be converted to Integer"),
        ("trainer.lr=-1e-3", "trainer.lr=-0.001: must be > 0"),
        ("trainer.lr=fast", "trainer.lr=fast; Value 'fast' of type 'str' could not be converted to Float"),
        ("trainer.lr=inf", "trainer.lr=inf: must be a finite number"),
        ("trainer.lr=nan", "trainer.lr=nan: must be a finite number"),
        ("trainer.lr=1e39", "trainer.lr=1e+39: overflows float32"),
        ("loss.first_action_weight=1e39", "loss.first_action_weight=1e+39: overflows float32"),
        ("loss.metric_scale=cubic", "loss.metric_scale='cubic': must be one of 'linear', 'log'"),
        ("planner.huber_delta=-inf", "planner.huber_delta=-inf: must be a finite number"),
        ("trainer.max_grad_norm=0", "trainer.max_grad_norm=0.0: must be > 0"),
        ("trainer.final_goal_fraction=1.5", "trainer.final_goal_fraction=1.5: must be <= 1"),
        ("trainer.val_every=0", "trainer.val_every=0: must be >= 1"),
        ("trainer.max_skipped_updates=0", "trainer.max_skipped_updates=0: must be >= 1"),
        ("data.num_demos=0", "data.num_demos=0: must be >= 1"),
        ("data.num_val_demos=0", "data.num_val_demos=0: must be >= 1"),
        ("eval.episodes=0", "eval.episodes=0: must be >= 1"),
        ("seed=-1", "seed=-1: must be >= 0"),
        ("+trainer.lr_decay=0.5", "trainer.lr_decay: unknown key"),
        ("+extra=1", "extra: unknown key"),
        ("~trainer.max_skipped_updates", "~trainer.max_skipped_updates; TrainerConfig (DictConfig) does not support deletion"),
        ("trainer.bacth_size=8", "Could not override 'trainer.bacth_size'"),
    ],
)
def test_train_config_errors_name_the_key(override, message):
    """A value the schema's type refuses fails while Hydra composes; a range, while validating."""
    with pytest.raises((ConfigError, HydraException)) as info:
        validate_train_config(compose_train(override))
    line = one_line(info.value)
    assert line.removeprefix("Error merging override ").startswith(message), line


@pytest.mark.parametrize(
    "override, message",
    [
        ("episodes=0", "episodes=0: must be >= 1"),
        ("plan_steps=-1", "plan_steps=-1: must be >= 0"),
        ("restarts=0", "restarts=0: must be >= 1"),
        ("plan_bound=0", "plan_bound=0.0: must be > 0"),
        ("split=dev", "split='dev': must be one of 'train', 'val', 'test'"),
        ("baselines=maybe", "baselines=maybe; Value 'maybe' is not a valid bool"),
        ("+plan_step=3", "plan_step: unknown key"),
    ],
)
def test_evaluate_config_errors_name_the_key(override, message):
    with pytest.raises((ConfigError, HydraException)) as info:
        validate_evaluate_config(_compose("evaluate", "checkpoint=x", override))
    assert one_line(info.value).removeprefix("Error merging override ").startswith(message), one_line(info.value)


@pytest.mark.parametrize(
    "overrides, message",
    [
        (("planner=cem", "planner.top_k=300"), "planner.top_k=300: must be <= planner.num_candidates (256)"),
        (("planner=mppi", "planner.optim_steps=0"), "planner.optim_steps=0: must be >= 1"),
        (("planner=cem", "impl=fast"), "impl=fast: the chosen planner (upn_trl.modules.planners.latent_cem_policy) "
                                       "takes no impl"),
        (("planner=gdp", "planner.impl=slow"), "planner.impl='slow': must be one of"),
        (("planner=cem", "planner.goal_target=nearest"), "planner.goal_target='nearest': must be one of"),
        (("planner=mppi", "restarts=4"), "restarts=4: the chosen planner (upn_trl.modules.planners.latent_mppi_policy) "
                                         "takes no restarts"),
        (("planner=cem", "plan_bound=1.0"), "plan_bound=1.0: the chosen planner (upn_trl.modules.planners.latent_cem_policy) "
                                            "takes no plan_bound"),
    ],
)
def test_evaluate_planner_errors_name_the_key(overrides, message):
    with pytest.raises(ConfigError) as info:
        validate_evaluate_config(_compose("evaluate", "checkpoint=x", *overrides))
    assert str(info.value).startswith(message)


def test_evaluate_planner_choice():
    with pytest.raises(HydraException, match=r"Could not find 'planner/random'"):
        _compose("evaluate", "checkpoint=x", "planner=random")


def test_a_planner_for_test_time_only_is_refused_for_training():
    with pytest.raises(ConfigError, match=r"^planner._target_='upn_trl.modules.planners.latent_cem_policy': training "
                                          r"differentiates through a planner's plan"):
        validate_train_config(compose_train("planner=cem"))


def test_evaluate_needs_a_checkpoint():
    with pytest.raises(ConfigError, match=r"^checkpoint: missing mandatory value"):
        validate_evaluate_config(_compose("evaluate"))


@pytest.mark.parametrize(
    "override, message",
    [
        ("num_demos=0", "num_demos=0: must be >= 1"),
        ("num_val_demos=-1", "num_val_demos=-1: must be >= 0"),
        ("chunk_size=0", "chunk_size=0: must be >= 1"),
        ("task=ant", "task='ant': unknown task"),
    ],
)
def test_collect_config_errors_name_the_key(override, message):
    with pytest.raises(ConfigError) as info:
        validate_collect_config(_compose("collect_point_fovg", override))
    assert str(info.value).startswith(message)


# ---------------------------------------------------------------- through the CLIs

@pytest.fixture(scope="module")
def broken(tiny_data, tmp_path_factory):
    """A dataset with one flipped byte and a checkpoint with one truncated file."""
    root = tmp_path_factory.mktemp("bad_inputs")
    corrupt_data = root / "corrupt_data"
    shutil.copytree(tiny_data, corrupt_data)
    damaged_data = corrupt_data / "train" / "action.memmap"
    data = bytearray(damaged_data.read_bytes())
    data[len(data) // 2] ^= 0xFF
    damaged_data.write_bytes(bytes(data))

    ckpt = root / "checkpoints" / "best"
    model = {"_target_": "upn_trl.modules.UPN", "latent_dim": 16, "action_embed_dim": 8, "bias_transform_dim": 4}
    planner_cfg = {"_target_": "upn_trl.modules.GDPPlannerModule", "planning_horizon": 3, "optim_steps": 1}
    planner = build_planner(OmegaConf.create(model), OmegaConf.create(planner_cfg), task="point_fovg", image_size=48)
    save_checkpoint(ckpt, planner, {"task": "point_fovg", "image_size": 48, "max_episode_steps": 4,
                                    "model": model, "planner": planner_cfg})
    damaged_ckpt = max(ckpt.rglob("*.memmap"), key=lambda p: p.stat().st_size)
    damaged_ckpt.write_bytes(damaged_ckpt.read_bytes()[:-4])
    return {"root": root, "data": corrupt_data, "damaged_data": damaged_data, "ckpt": ckpt,
            "damaged_ckpt": damaged_ckpt, "missing": root / "nope"}


def _call(main, *argv, monkeypatch, capsys):
    return call_main(main, *argv, monkeypatch=monkeypatch, capsys=capsys)


_CASES = {
    "train: unknown key": (train_main, ("trainer.bacth_size=8",), "trainer.bacth_size"),
    "train: unknown group option": (train_main, ("trainer=gpu",), "trainer"),
    "train: malformed override": (train_main, ("trainer.batch_size=[",), "no viable alternative"),
    "train: wrong type": (train_main, ("trainer.batch_size=abc",), "trainer.batch_size=abc; Value 'abc' of type 'str' "
                                                                   "could not be converted to Integer"),
    "train: impossible value": (train_main, ("planner.planning_horizon=0",), "planner.planning_horizon=0: must be >= 1"),
    "train: negative step size": (train_main, ("planner.step_sizes=[0.5,-1]",), "planner.step_sizes=[0.5, -1]"),
    "train: image too small": (train_main, ("env.image_size=32",), "env.image_size=32: must be >= 44"),
    "train: unknown task": (train_main, ("env.task=point_xyz",), "env.task='point_xyz': unknown task"),
    "train: zero batch": (train_main, ("trainer.batch_size=0",), "trainer.batch_size=0: must be >= 1"),
    "train: infinite lr": (train_main, ("trainer.lr=inf",), "trainer.lr=inf: must be a finite number"),
    "train_rl: infinite lr": (train_rl_main, ("ppo.lr=inf",), "ppo.lr=inf: must be a finite number"),
    "train: bad _target_": (train_main, ("model._target_=nope.UPN",), "model._target_='nope.UPN': cannot be imported"),
    "train: corrupt dataset": (train_main, ("{tiny}", "data.dir={data}"), "{damaged_data}: sha256"),
    "evaluate: no checkpoint given": (evaluate_main, (), "checkpoint: missing mandatory value"),
    "evaluate: missing checkpoint": (evaluate_main, ("checkpoint={missing}",), "checkpoint not found: {missing}"),
    "evaluate: corrupt checkpoint": (evaluate_main, ("checkpoint={ckpt}", "episodes=1", "baselines=false"),
                                     "{damaged_ckpt}: "),
    "evaluate: zero episodes": (evaluate_main, ("checkpoint={ckpt}", "episodes=0"), "episodes=0: must be >= 1"),
    "evaluate: wrong type": (evaluate_main, ("checkpoint={ckpt}", "plan_steps=many"), "plan_steps=many; Value 'many' of "
                                                                                    "type 'str' could not be converted to Integer"),
    "collect: negative demos": (collect_main, ("num_demos=-5",), "num_demos=-5: must be >= 1"),
    "collect: unknown task": (collect_main, ("task=ant",), "task='ant': unknown task"),
    "collect: unknown key": (collect_main, ("num_demo=5",), "num_demo"),
    "collect: existing out_dir": (collect_main, ("out_dir={data}",), "{data}"),
    "data_efficiency: a model without a policy": (data_efficiency_main, ("methods=[vae]",), "methods: 'vae' has no policy"),
    "data_efficiency: unknown task": (data_efficiency_main, ("tasks=[ant]",), "tasks: unknown task 'ant'"),
    "data_efficiency: a size for a task missing": (data_efficiency_main, ("tasks=[point_fovg,reacher4_fovg]",),
                                                   "num_demos.reacher4_fovg: missing"),
    "data_efficiency: a typo in the training values": (data_efficiency_main, ("+train.trainer.bacth_size=8",),
                                                       "trainer.bacth_size: not a key of the training config"),
    "data_efficiency: a runner key in the training values": (data_efficiency_main, ("+train.seed=3",),
                                                             "train.seed: set by the experiment runner"),
    "data_efficiency: a curriculum that would reach RIL": (data_efficiency_main, ("+train.trainer.curriculum_updates=5",),
                                                           "train.trainer.curriculum_updates: would replace RIL's uniform"),
    "planning_steps: zero planning steps": (planning_steps_main, ("test_plan_steps=[0,40]",),
                                            "test_plan_steps=[0, 40]: expected a non-empty list of integers >= 1"),
    "planning_steps: unknown training config": (planning_steps_main, ("train_config=upn_ant",), "train_config='upn_ant'"),
    "latent_map: missing checkpoint": (latent_map_main, ("checkpoints=[{missing}]",), "checkpoint not found: {missing}"),
    "latent_map: corrupt checkpoint": (latent_map_main, ("checkpoints=[{ckpt}]",), "{damaged_ckpt}: "),
    "report: a section that cannot be imported": (report_main, ("sections.latent_map._target_=nope.section",),
                                                  "sections.latent_map._target_='nope.section': cannot be imported"),
}


@pytest.mark.parametrize("case", list(_CASES))
def test_cli_input_error_is_one_line_with_status_2(case, broken, tmp_path, monkeypatch, capsys):
    main, argv, needle = _CASES[case]
    monkeypatch.chdir(tmp_path)
    names = {**broken, "tiny": " ".join(TINY)}
    argv = [a.format(**names) for a in argv]
    argv = [piece for a in argv for piece in (a.split(" ") if a == names["tiny"] else [a])]
    if main is not evaluate_main:
        argv.append(f"out_dir={tmp_path / 'out'}") if not any(a.startswith("out_dir=") for a in argv) else None
    code, _, err = _call(main, *argv, monkeypatch=monkeypatch, capsys=capsys)
    lines = err.strip().splitlines()
    assert code == 2, err[-3000:]
    assert len(lines) == 1 and lines[0].startswith("error: "), err[-3000:]
    assert needle.format(**names) in lines[0]


@pytest.mark.parametrize("main", [train_main, train_rl_main, data_efficiency_main, latent_map_main])
def test_an_empty_out_dir_writes_nothing_into_the_working_directory(main, tmp_path, monkeypatch, capsys):
    """``out_dir=''`` would be Hydra's run folder, the working directory: refused before Hydra writes
    its ``.hydra/`` record and job log there."""
    monkeypatch.chdir(tmp_path)
    code, _, err = _call(main, "out_dir=''", monkeypatch=monkeypatch, capsys=capsys)
    assert code == 2 and err == "error: out_dir='': expected a non-empty string (the run's folder; an empty one would be " \
                                "the working directory)\n"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("main, groups", [
    (train_main, ("env", "model", "planner", "loss", "trainer", "logger")),
    (evaluate_main, ("env", "planner")),
    (collect_main, ("env",)),
    (train_rl_main, ("env", "reward", "agent", "loss", "ppo", "logger")),
    (data_efficiency_main, ("trainer", "model")),
    (planning_steps_main, ("trainer", "model")),
    (latent_map_main, ("experiments",)),
    (report_main, ("experiments",)),
])
def test_help_lists_the_config_groups(main, groups, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, out, _ = _call(main, "--help", monkeypatch=monkeypatch, capsys=capsys)
    assert code == 0
    assert "== Configuration groups ==" in out
    for group in groups:
        assert f"\n{group}: " in out


def test_real_processes_exit_2_with_one_line(broken):
    """The same through ``python -m`` (the in-process tests above cover the cases)."""
    root = broken["root"]
    results = run_clis({
        "train": ("upn_trl.train", "planner.planning_horizon=0", f"out_dir={root / 'out'}"),
        "train (Hydra's own error)": ("upn_trl.train", "trainer.bacth_size=8", f"out_dir={root / 'out'}"),
        "evaluate": ("upn_trl.evaluate", f"checkpoint={broken['missing']}"),
        "collect": ("upn_trl.collect", "num_demos=-5", f"out_dir={root / 'demos'}"),
    }, cwd=root)
    for name, result in results.items():
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), (name, result.stderr[-3000:])
