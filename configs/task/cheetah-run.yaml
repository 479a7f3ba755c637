# @package _global_
# cheetah-run: DMControl-GB action repeat
env:
  task: cheetah-run
  action_repeat: 4      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.042 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
