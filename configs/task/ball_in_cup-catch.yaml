# @package _global_
# ball_in_cup-catch: DMControl-GB action repeat
env:
  task: ball_in_cup-catch
  action_repeat: 4      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.008 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
