# @package _global_
# finger-spin: DMControl-GB action repeat
env:
  task: finger-spin
  action_repeat: 2      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.064 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
