# python -m upn_trl.report                      -> report/README.md and its PNGs
# Each section: a function (results: str, figures_dir: Path) -> upn_trl.experiments.verdicts.Section, in this order
# (each experiment module has its own report_section).
# Add one with +sections.<name>={_target_: ..., results: ...}; drop one with ~sections.<name>.
defaults:
  - report_schema                        # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - override hydra/job_logging: stdout   # no job log file (see hydra: below)
  - _self_
out_dir: report
keep: []          # sections copied from the last build (out_dir/sections.json) instead of rebuilt from their results, e.g. keep=[rl_table] when only other experiments reran here
sections:
  data_efficiency:
    _target_: upn_trl.experiments.data_efficiency.report_section
    results: outputs/experiments/data_efficiency/results.json
  data_efficiency_equal_updates:   # one column of it at 6,300 updates for every method
    _target_: upn_trl.experiments.data_efficiency.report_section
    results: outputs/experiments/data_efficiency_equal_updates/results.json
    title: "Imitation at equal updates: 6,300 each, 3,000 demos"
    figure: data_efficiency_equal_updates.png
    condition: at 6,300 updates each
    command: python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_equal_updates
    growth_claim: false
  data_efficiency_full:   # the grid at each task's full training budget, two training seeds
    _target_: upn_trl.experiments.data_efficiency.report_section
    results: outputs/experiments/data_efficiency_full/results.json
    title: "Imitation at the full training budget: the main job's 9,000 updates (its budget then) for every method, two training seeds"
    figure: data_efficiency_full.png
    condition: at the main job's budget
    command: python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_full
  data_efficiency_full_point_vovg:   # the same grid on point VOVG, at its main job's 12,000 updates
    _target_: upn_trl.experiments.data_efficiency.report_section
    results: outputs/experiments/data_efficiency_full_point_vovg/results.json
    title: "Imitation at the full training budget on point VOVG: the main job's 12,000 updates for every method, two training seeds"
    figure: data_efficiency_full_point_vovg.png
    condition: at point VOVG's main-job budget
    command: python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_full_point_vovg
  data_efficiency_full_point_vovg_equal_time:   # the same on point VOVG at equal wall time: RIL and AIL train for UPN's 12,000 updates' time
    _target_: upn_trl.experiments.data_efficiency.report_section
    results: outputs/experiments/data_efficiency_full_point_vovg_equal_time/results.json
    title: "Imitation at equal wall time on point VOVG: RIL and AIL train for as long as UPN's 12,000 updates take, two training seeds"
    figure: data_efficiency_full_point_vovg_equal_time.png
    condition: at equal wall time on point VOVG
    command: python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_full_point_vovg_equal_time
  planning_steps:
    _target_: upn_trl.experiments.planning_steps.report_section
    results: outputs/experiments/planning_steps/results.json
  plan_fidelity:        # why the reacher UPN's MPC falls at 160 planning updates: each run of experiments/plan_fidelity.yaml (its name: the folder)
    _target_: upn_trl.experiments.plan_fidelity.report_section
    results: outputs/experiments/plan_fidelity/results.json
    label: "tip-metric UPN (the RL table's encoder), fixed goal"
    runs:
      "the same, fixed goal, from the goal": outputs/experiments/plan_fidelity_from_goal/results.json
      "the same, varying goals": outputs/experiments/plan_fidelity_vg/results.json
      "the same, varying goals, from the goal": outputs/experiments/plan_fidelity_vg_from_goal/results.json
      "with the consistency term (loss.consistency_weight=0.3), fixed goal": outputs/experiments/plan_fidelity_consistency/results.json
      "with the consistency term, fixed goal, from the goal": outputs/experiments/plan_fidelity_consistency_from_goal/results.json
      "relative goal (planner.goal_target=relative), fixed goal": outputs/experiments/plan_fidelity_relative/results.json
      "relative goal, fixed goal, from the goal": outputs/experiments/plan_fidelity_relative_from_goal/results.json
      "relative goal, varying goals": outputs/experiments/plan_fidelity_relative_vg/results.json
      "relative goal, varying goals, from the goal": outputs/experiments/plan_fidelity_relative_vg_from_goal/results.json
      "relative goal, step sizes learned with the model (planner.learn_step_sizes=true), fixed goal": outputs/experiments/plan_fidelity_learned_steps/results.json
      "relative goal, learned step sizes, fixed goal, from the goal": outputs/experiments/plan_fidelity_learned_steps_from_goal/results.json
      "relative goal, learned step sizes, varying goals": outputs/experiments/plan_fidelity_learned_steps_vg/results.json
      "relative goal, learned step sizes, varying goals, from the goal": outputs/experiments/plan_fidelity_learned_steps_vg_from_goal/results.json
  latent_map:
    _target_: upn_trl.experiments.latent_map.report_section
    results: outputs/experiments/latent_map/results.json
  transfer_probe:
    _target_: upn_trl.experiments.transfer_probe.report_section
    results: outputs/experiments/transfer_probe/results.json
  transfer_rl:          # PPO on the ant over training seeds (experiments/transfer_ant.yaml)
    _target_: upn_trl.experiments.transfer_rl.report_section
    results: outputs/experiments/transfer_ant/results.json
  transfer_push:        # PPO pushing on the poke UPN's reward, the VAE's and the shaped one (experiments/transfer_push.yaml)
    _target_: upn_trl.experiments.transfer_rl.report_section
    results: outputs/experiments/transfer_push/results.json
    title: "3D control from a non-orthographic view: poking -> pushing"
    command: python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_push
    figure: transfer_push.png
    reference_row: shaped
    paper: &push_paper >-    # (the YAML anchor is read once, when the file loads: transfer_push_long reuses it)
      UPN-RL, rewarded by the poke UPN's latent distance and seeing only the current image, "approaches
      the performance of the shaped reward function in terms of task success" (Sec. 5.5, its pushing
      figure; 1e8 PPO steps, success within 0.08 m); no number is given in the text.
  transfer_push_long:   # the same rows at 1,500,000 PPO steps a cell (experiments/transfer_push_long.yaml)
    _target_: upn_trl.experiments.transfer_rl.report_section
    results: outputs/experiments/transfer_push_long/results.json
    title: "3D control from a non-orthographic view: poking -> pushing at 1,500,000 PPO steps"
    command: python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_push_long
    figure: transfer_push_long.png
    reference_row: shaped
    paper: *push_paper
  transfer_reacher5:    # PPO on the 5-link reacher rewarded by multi-robot encoders (experiments/transfer_reacher5.yaml)
    _target_: upn_trl.experiments.transfer_rl.report_section
    results: outputs/experiments/transfer_reacher5/results.json
    title: "Transfer across robots: 3- and 4-link reachers -> 5-link reacher"
    command: python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_reacher5
    figure: transfer_reacher5.png
    paper: >-
      "RL with rewards from the UPN representation is significantly more successful compared to other
      feature spaces (VAE, AIL, and RIL)", and the spatial reward "also performs poorly" (Sec. 5.2, its
      transfer figure; UPN on 20,000 demonstrations of each of the 3- and 4-link reachers; success within
      0.05 m); no number is given in the text.
  transfer_humanoid:    # PPO on the humanoid rewarded by the point robot's UPN (experiments/transfer_humanoid.yaml)
    _target_: upn_trl.experiments.transfer_rl.report_section
    results: outputs/experiments/transfer_humanoid/results.json
    title: "Transfer from the point robot to a humanoid"
    command: python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_humanoid
    figure: transfer_humanoid.png
    reference_row: spatial_humanoid
    paper: >-
      with the point robot UPN's reward (0.6 e^-H + 0.4 e^-2.5H of the point robot re-drawn at the humanoid's
      centre of mass) and a decaying bonus for staying on its feet, the humanoid "locomote[s] around obstacles
      and reach[es] the green goal" (Sec. 5.4, its humanoid figure and video; 1e9 PPO steps); no number is
      given, and no other reward is compared.
  push_probe:           # the poke encoders' rewards along scripted pushes, beside the shaped one
    _target_: upn_trl.experiments.push_probe.report_section
    results: outputs/experiments/push_probe/results.json
  rl_table:
    _target_: upn_trl.experiments.rl_table_report.report_section
    results: outputs/rl_table/results.json      # python -m upn_trl.experiments.rl_table

# No run folder (the report goes to out_dir): no .hydra/ record and no job log file in the working
# directory (the job's logging still reaches the console).
hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
