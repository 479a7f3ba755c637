# @package _global_
# cartpole-balance: DMControl-GB action repeat
env:
  task: cartpole-balance
  action_repeat: 8      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.014 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
