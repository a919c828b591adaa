# @package _global_
# The paper's UPN (model/upn.yaml) with the paper's imitation loss: the uniform mean over the plan's
# steps (loss/imitation.yaml), not the CPU recipe's weighted one (loss/imitation_cpu.yaml). In the
# global package, like ril.yaml, so that it selects its loss, and so that `model=ril|ail|vae` on a
# *_paper config still swaps all of it out for that model's own.
defaults:
  - upn@model
  - override /loss: imitation
  - _self_
