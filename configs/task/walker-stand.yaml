# @package _global_
# walker-stand: DMControl-GB action repeat
env:
  task: walker-stand
  action_repeat: 4      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.071 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
