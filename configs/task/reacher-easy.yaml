# @package _global_
# reacher-easy: DMControl-GB action repeat
env:
  task: reacher-easy
  action_repeat: 4      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.012 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
