# The privileged baseline for the humanoid: spatial_ant's exp(-0.5 d) of the centre of mass's
# distance to the goal, plus the same decaying "stay on your feet" bonus as upn_point_humanoid, so
# that the two rewards differ in their distance term alone.
defaults:
  - spatial_ant
  - _self_
name: spatial_humanoid
curriculum:
  _target_: upn_trl.rewards.StayUprightCurriculum
  bonus: 1.0                  # upn_point_humanoid's
  decay_frames: 1000000
