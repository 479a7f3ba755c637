# @package _global_
# cartpole-swingup: DMControl-GB action repeat
env:
  task: cartpole-swingup
  action_repeat: 8      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.014 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
