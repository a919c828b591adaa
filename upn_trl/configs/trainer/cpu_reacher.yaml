# trainer=cpu with the reacher's update budget (configs/upn_reacher.yaml): what fits the issue's 30
# minutes at 2 threads, the collection of 10,000 demos included. A group of its own, so that
# upn_reacher_paper's `override trainer: paper` replaces it whole.
defaults:
  - cpu
  - _self_
total_updates: 14500
