# The imitation loss (loss/imitation.yaml) as the CPU recipe weighs it (configs/upn_point.yaml).
defaults:
  - imitation
  - _self_
first_action_weight: 4.0      # the executed action weighs 4x in the mean (README, the main job's departures)
