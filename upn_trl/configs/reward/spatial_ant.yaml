# The spatial baseline (reward/spatial.yaml) at the ant's scale: the ant's arena is 15 m across, so
# exp(-0.5 d) per metre keeps a gradient at its far side (exp(-0.5 * 10) = 0.007), as exp(-5 d) does
# on the reacher's 0.84 m workspace. sigma is not in the paper.
defaults:
  - spatial
  - _self_
transform:
  sigma: 0.5
